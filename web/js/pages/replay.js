// Replay: any episode step by step. For each step: the exact frame the planner saw (the stored
// decision frame), the model's full reply, the parsed decision and the pose. Scrub with the
// slider or keys (← → step, PgUp/PgDn ±10, Home/End, P play/pause); play at a chosen speed.

import { api } from "../api.js";
import { MapView } from "../map.js";
import { setFocusEpisode } from "../shell.js";
import { Timeline, legend } from "../timeline.js";
import { badge, fmtNum, fmtS, h, isTyping, progressWord, skillColor, skillColorHex } from "../util.js";

const SPEEDS = [0.5, 1, 2, 4, 8];
// Downloads from GET /api/episodes/{id}/export (docs/evaluation.md: what each holds).
const EXPORTS = [["mp4", "MP4"], ["rrd", "Rerun"], ["mcap", "MCAP"]];
const PREFETCH = 3;

function fmtPose(p) {
  if (!p) return "—";
  return `x ${p.x.toFixed(2)}  y ${p.y.toFixed(2)}  yaw ${((p.yaw * 180) / Math.PI).toFixed(0)}°`;
}

export function mount(view, route) {
  const id = route.id;
  let episode = null;
  let steps = [];
  let index = 0;
  let playing = false;
  let playTimer = 0;
  let alive = true;
  const details = new Map(); // step index -> Promise of the step detail
  const images = new Map(); // step index -> Image (prefetched)

  const title = h("h1", {}, `Replay ${id.slice(0, 8)}`);
  const stateEl = h("span");
  const metaEl = h("span", { class: "muted" });
  const notice = h("div", { class: "banner hidden", id: "replay-notice" });
  const frame = h("img", { id: "replay-frame", alt: "the frame the planner saw" });
  const noFrame = h("div", { class: "no-signal hidden", id: "replay-noframe" }, "no frame stored for this step");
  const stepLabel = h("span", { class: "tag", id: "replay-step-label" }, "—");
  const slider = h("input", { type: "range", id: "replay-slider", min: 0, max: 0, value: 0, step: 1, "aria-label": "Step" });
  const counter = h("span", { class: "num", id: "replay-counter" }, "0 / 0");
  const playBtn = h("button", { type: "button", id: "replay-play", title: "P" }, "▶ Play");
  const speedSel = h("select", { id: "replay-speed", style: "width:auto" }, SPEEDS.map((s) => h("option", { value: s, selected: s === 2 }, `${s}×`)));
  const decisionEl = h("dl", { class: "kv", id: "replay-decision" });
  const poseEl = h("dl", { class: "kv", id: "replay-pose" });
  const replyEl = h("pre", { class: "reply", id: "replay-reply" }, "");
  const callsEl = h("div", { class: "muted", id: "replay-calls" });
  const planEl = h("ol", { class: "plan recorded", id: "replay-plan" });
  const mapCanvas = h("canvas", { class: "map-canvas", id: "replay-map" });
  const timelineBody = h("div", { class: "body flush" });
  const timeline = new Timeline(timelineBody, { onSelect: (i) => go(i) });
  const map = new MapView(mapCanvas);

  const button = (text, fn, attrs = {}) => h("button", { type: "button", onclick: fn, ...attrs }, text);
  const panel = (name, body, extra = null) => h("section", { class: "panel" }, h("header", {}, h("h2", {}, name), h("span", { class: "grow" }), extra), body);

  view.append(
    h("div", { class: "page-head" }, h("a", { href: "#/episodes" }, "← Episodes"), title, stateEl, metaEl, h("span", { class: "grow" }),
      h("span", { class: "muted" }, "Export"),
      ...EXPORTS.map(([format, label]) =>
        h("a", { class: "button ghost", href: `/api/episodes/${id}/export?format=${format}`, download: "", id: `export-${format}`, title: `Download as ${label}` }, label)),
      h("a", { class: "button ghost", href: `#/episodes/${id}`, id: "open-live" }, "Live view")),
    notice,
    h("div", { class: "replay" },
      h("div", { style: "display:flex;flex-direction:column;gap:10px;min-width:0" },
        panel("Frame the planner saw", h("div", { class: "body flush" },
          h("div", { class: "video-wrap" }, frame, noFrame, h("div", { class: "overlay tl" }, stepLabel)),
          h("div", { class: "scrub" },
            button("«", () => go(0), { title: "Home", "aria-label": "first step" }),
            button("◀", () => go(index - 1), { title: "←", "aria-label": "previous step", id: "replay-prev" }),
            slider,
            button("▶", () => go(index + 1), { title: "→", "aria-label": "next step", id: "replay-next" }),
            button("»", () => go(steps.length - 1), { title: "End", "aria-label": "last step" }),
            counter, playBtn, speedSel))),
        panel("Timeline", timelineBody, legend()),
        panel("Map", h("div", { class: "body flush" }, mapCanvas), h("span", { class: "faint", id: "replay-map-note" }, "")),
      ),
      h("div", { style: "display:flex;flex-direction:column;gap:10px;min-width:0" },
        panel("Decision", h("div", { class: "body" }, decisionEl)),
        panel("Plan", h("div", { class: "body" }, planEl)),
        panel("Model reply (full)", h("div", { class: "body", style: "display:flex;flex-direction:column;gap:6px" }, callsEl, replyEl)),
        panel("Pose", h("div", { class: "body" }, poseEl)),
      ),
    ),
  );

  function detail(i) {
    if (!details.has(i)) {
      details.set(i, api(`/api/episodes/${encodeURIComponent(id)}/steps/${i}`).catch((exc) => {
        details.delete(i);
        throw exc;
      }));
    }
    return details.get(i);
  }

  function prefetch(i) {
    for (let k = i + 1; k <= Math.min(steps.length - 1, i + PREFETCH); k++) {
      const s = steps[k];
      if (s.frame_url && !images.has(k)) {
        const img = new Image();
        img.src = s.frame_url;
        images.set(k, img);
      }
      detail(k).catch(() => {});
    }
  }

  function kv(el, rows) {
    el.replaceChildren(...rows.flatMap(([k, v]) => [h("dt", {}, k), h("dd", {}, v)]));
  }

  async function show(i) {
    const s = steps[i];
    if (!s) return;
    index = i;
    slider.value = String(i);
    counter.textContent = `${i} / ${steps.length - 1}`;
    stepLabel.textContent = `step ${i}`;
    timeline.select(i);
    if (s.frame_url) {
      frame.classList.remove("hidden");
      noFrame.classList.add("hidden");
      if (frame.getAttribute("src") !== s.frame_url) frame.src = s.frame_url;
    } else {
      frame.classList.add("hidden");
      noFrame.classList.remove("hidden");
    }
    frame.dataset.step = String(i);
    const motion = s.skill ? `${s.skill} ${s.magnitude}` : "no motion";
    kv(decisionEl, [
      ["executed", h("span", { style: `color:${skillColor(s.skill)}` }, motion)],
      ["proposed", s.proposed_skill ? `${s.proposed_skill} ${s.proposed_magnitude}` : "—"],
      ["source", s.source],
      ["progress", h("span", { class: `progress-word ${progressWord(s.progress)}`, style: "font-size:13px" }, progressWord(s.progress))],
      ["decide", fmtS(s.decide_seconds, 3)],
      ["skill time", fmtS(s.skill_seconds, 2)],
      ["moved", s.moved === null ? "unknown" : s.moved ? "yes" : "no"],
      ["stopped", s.goal_seen ? "yes, the goal detector saw the toy within reach" : s.stopped ? "yes" : "no"],
      ["goal", s.goal_reached ? "reached" : "no"],
      ["applied", s.applied ? `vx ${s.applied.vx} · yaw ${s.applied.yaw_speed} · gait ${s.applied.gait} · h ${s.applied.body_height} · ${s.applied.duration} s` : "—"],
      ["tokens", s.usage ? `${fmtNum(s.usage.prompt_tokens || 0)} in / ${fmtNum(s.usage.completion_tokens || 0)} out` : "—"],
      ...(s.error ? [["error", h("span", { style: "color:var(--bad)" }, s.error)]] : []),
    ]);
    kv(poseEl, [["before", fmtPose(s.pose_before)], ["after", fmtPose(s.pose_after)]]);
    const plan = Array.isArray(s.plan) ? s.plan : [];
    planEl.replaceChildren(...(plan.length
      ? plan.map(([sk, m], k) => h("li", { class: k === 0 ? "executing" : "", style: `border-left-color:${skillColor(sk)}` }, h("span", { class: "faint" }, `${k + 1}.`), `${sk} ${m}`))
      : [h("li", { class: "faint", style: "border-left-color:transparent" }, "no multi-step plan")]));
    map.setHighlight({ index: i, pose: s.pose_before || s.pose_after });
    replyEl.textContent = "loading…";
    try {
      const d = await detail(i);
      if (index !== i || !alive) return;
      const raw = (d.raw_reply || []).filter((r) => typeof r === "string");
      replyEl.textContent = raw.length ? raw.join("\n\n──────── re-ask ────────\n\n") : d.reasoning || "(no model reply: this method does not make one)";
      replyEl.dataset.step = String(i);
      callsEl.textContent = d.model_calls.length
        ? d.model_calls.map((c) => `attempt ${c.attempt}: ${c.model || "offline"} · ${fmtS(c.latency_s, 3)}${c.error ? ` · ${c.error}` : ""}`).join("   ")
        : "no model call";
    } catch (exc) {
      replyEl.textContent = `could not load the step: ${exc.message}`;
    }
    prefetch(i);
    const query = `?step=${i}`;
    if (!location.hash.endsWith(query)) history.replaceState(null, "", `#/episodes/${id}/replay${query}`);
  }

  function go(i) {
    if (!steps.length) return;
    show(Math.max(0, Math.min(steps.length - 1, i)));
  }

  function setPlaying(on) {
    playing = on && steps.length > 1;
    playBtn.textContent = playing ? "❚❚ Pause" : "▶ Play";
    playBtn.classList.toggle("active", playing);
    clearTimeout(playTimer);
    if (playing) schedule();
  }

  function schedule() {
    const s = steps[index];
    const speed = Number(speedSel.value) || 1;
    // Real pace: each step lasts its wall time (decision + skill), divided by the speed.
    const seconds = Math.min(8, Math.max(0.1, (s ? s.wall_seconds || s.skill_seconds || 1 : 1) / speed));
    playTimer = setTimeout(() => {
      if (!alive || !playing) return;
      if (index >= steps.length - 1) return setPlaying(false);
      go(index + 1);
      schedule();
    }, seconds * 1000);
  }

  function onKey(e) {
    if (isTyping(e.target) && e.target !== slider) return;
    const keys = { ArrowLeft: -1, ArrowRight: 1, PageUp: -10, PageDown: 10 };
    if (e.key in keys) {
      e.preventDefault();
      go(index + keys[e.key]);
    } else if (e.key === "Home") {
      e.preventDefault();
      go(0);
    } else if (e.key === "End") {
      e.preventDefault();
      go(steps.length - 1);
    } else if (e.key === "p" || e.key === "P") {
      setPlaying(!playing);
    }
  }

  slider.addEventListener("input", () => go(Number(slider.value)));
  playBtn.addEventListener("click", () => setPlaying(!playing));
  document.addEventListener("keydown", onKey);

  async function load() {
    try {
      episode = await api(`/api/episodes/${encodeURIComponent(id)}`);
    } catch (exc) {
      notice.className = "banner bad";
      notice.textContent = exc.status === 404 ? `No episode ${id}.` : `Could not load: ${exc.message}`;
      return;
    }
    if (!alive) return;
    setFocusEpisode(episode);
    steps = episode.steps || [];
    stateEl.replaceChildren(badge(episode.state));
    metaEl.textContent = [episode.course || episode.location || episode.backend, episode.method, episode.model,
      `${fmtS(episode.skill_seconds)} / ${fmtNum(episode.budget_s)} s`, episode.end_reason].filter(Boolean).join(" · ");
    if (["created", "running", "paused"].includes(episode.state)) {
      notice.className = "banner warn";
      notice.replaceChildren("This episode is still running; replay shows the steps recorded so far. ", h("a", { href: `#/episodes/${id}` }, "Watch it live →"));
    }
    for (const s of steps) timeline.setStep(s);
    const trajectory = steps.flatMap((s) => [s.pose_before, s.pose_after].filter(Boolean));
    map.setTrajectory(trajectory);
    map.setMarkers(steps.filter((s) => s.pose_before).map((s) => ({ index: s.index, x: s.pose_before.x, y: s.pose_before.y, color: skillColorHex(s.skill) })));
    if (episode.course) {
      api(`/api/courses/${encodeURIComponent(episode.course)}${episode.seed !== null ? `?seed=${episode.seed}` : ""}`)
        .then((c) => {
          map.setCourse(c.data);
          view.querySelector("#replay-map-note").textContent = c.data.title || episode.course;
        })
        .catch(() => {});
    }
    slider.max = String(Math.max(0, steps.length - 1));
    if (!steps.length) {
      notice.className = "banner";
      notice.textContent = "This episode has no recorded steps.";
      counter.textContent = "0 / 0";
      return;
    }
    const wanted = Number(route.query.get("step"));
    go(Number.isInteger(wanted) && wanted >= 0 ? wanted : 0);
  }

  load();
  window.vlmpc.replay = { id, go: (i) => go(i), get index() { return index; } };
  return () => {
    alive = false;
    clearTimeout(playTimer);
    document.removeEventListener("keydown", onKey);
    map.dispose();
    delete window.vlmpc.replay;
  };
}
