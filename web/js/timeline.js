// The strip of steps: one block per step, width by skill seconds, colour by skill, the progress
// flag (✓ made progress / ✗ none / · unknown). Blocks are added and updated in place, so an
// episode of hundreds of steps costs one element per step and no re-layout of the others.

import { h, progressWord, skillColor } from "./util.js";

const PX_PER_SECOND = 7;
const MIN_WIDTH = 18;

const MARK = { yes: "✓", no: "✗", unknown: "·" };

export class Timeline {
  constructor(container, { onSelect } = {}) {
    this.el = h("div", { class: "timeline", role: "list", "aria-label": "Steps" });
    container.append(this.el);
    this.blocks = new Map();
    this.onSelect = onSelect;
    this.selected = null;
  }

  block(index) {
    let el = this.blocks.get(index);
    if (!el) {
      el = h("div", { class: "tl-step pending", role: "listitem", dataset: { index: String(index) } });
      el.addEventListener("click", () => this.onSelect && this.onSelect(index));
      // Keep blocks in index order even when a late step arrives.
      const after = [...this.blocks.keys()].filter((k) => k > index).sort((a, b) => a - b)[0];
      if (after !== undefined) this.el.insertBefore(el, this.blocks.get(after));
      else this.el.append(el);
      this.blocks.set(index, el);
    }
    return el;
  }

  /** A finished (recorded) step, as the REST API returns it. */
  setStep(step) {
    const el = this.block(step.index);
    el.classList.remove("pending", "current");
    el.classList.toggle("err", Boolean(step.error));
    const seconds = step.skill_seconds || 0;
    el.style.width = `${Math.max(MIN_WIDTH, seconds * PX_PER_SECOND)}px`;
    el.style.background = skillColor(step.skill);
    const word = progressWord(step.progress);
    const label = step.skill ? `${step.skill[0]}${(step.magnitude || " ")[0]}` : "—";
    el.replaceChildren(h("span", {}, label), h("span", { class: "pm" }, MARK[word]));
    el.title = [
      `step ${step.index}: ${step.skill ? `${step.skill} ${step.magnitude}` : "no motion"}`,
      `${seconds.toFixed(1)} s skill, progress ${word}`,
      step.goal_seen ? "cut short: the goal detector saw the toy within reach" : "",
      step.source !== "planner" ? `operator: ${step.source}` : "",
      step.error ? `error: ${step.error}` : "",
    ].filter(Boolean).join("\n");
  }

  /** The step in flight: decided (skill known) or still thinking. */
  setCurrent(index, skill, magnitude, duration) {
    for (const el of this.el.querySelectorAll(".current")) el.classList.remove("current");
    const el = this.block(index);
    el.classList.add("current");
    if (skill) {
      el.classList.remove("pending");
      el.style.background = skillColor(skill);
      el.style.width = `${Math.max(MIN_WIDTH, (duration || 1) * PX_PER_SECOND)}px`;
      el.replaceChildren(h("span", {}, `${skill[0]}${(magnitude || " ")[0]}`), h("span", { class: "pm" }, "…"));
      el.title = `step ${index}: ${skill} ${magnitude} (executing)`;
    } else {
      el.style.width = `${MIN_WIDTH}px`;
      el.title = `step ${index}: deciding`;
    }
    this.el.scrollLeft = this.el.scrollWidth;
  }

  clearCurrent() {
    for (const el of this.el.querySelectorAll(".current")) el.classList.remove("current");
    for (const [index, el] of this.blocks) {
      if (el.classList.contains("pending")) {
        el.remove();
        this.blocks.delete(index);
      }
    }
  }

  select(index) {
    if (this.selected !== null) this.blocks.get(this.selected)?.classList.remove("selected");
    this.selected = index;
    const el = this.blocks.get(index);
    if (el) {
      el.classList.add("selected");
      el.scrollIntoView({ block: "nearest", inline: "nearest" });
    }
  }
}

export function legend() {
  return h(
    "div",
    { class: "legend" },
    ["Walk", "Crawl", "Climb", "Left", "Right", "Backward"].map((s) =>
      h("span", {}, h("i", { style: `background:${skillColor(s)}` }), s),
    ),
    h("span", {}, "✓ progress  ✗ none"),
  );
}
