// Episodes: newest first, filters (state, method, course, robot) kept in the hash, refreshed
// every few seconds; a row opens the live view (running) or the replay (finished).

import { api } from "../api.js";
import { ACTIVE, badge, fmtAgo, fmtClock, fmtNum, h } from "../util.js";

const PAGE = 50;
const REFRESH_MS = 3000;
const STATES = ["", "created", "running", "paused", "succeeded", "timed_out", "stopped", "failed", "interrupted"];

function outcome(e) {
  if (ACTIVE.has(e.state)) return h("span", { class: "muted" }, e.pause_requested ? "pausing…" : "in progress");
  const text = e.success ? "success" : e.end_reason || e.state;
  return h("span", { class: e.success ? "" : "muted", title: e.end_reason || "" }, text);
}

function row(e) {
  const href = ACTIVE.has(e.state) ? `#/episodes/${e.id}` : `#/episodes/${e.id}/replay`;
  return h(
    "tr",
    { dataset: { id: e.id, state: e.state }, onclick: () => (location.hash = href) },
    h("td", {}, badge(e.state), e.override ? h("span", { class: "faint", title: "override mode" }, " ⦿") : null),
    h("td", {}, outcome(e)),
    h("td", {}, e.course || e.location || "—", h("span", { class: "faint", title: `a ${e.backend}` }, ` ${e.robot || e.backend}`)),
    h("td", {}, e.method),
    h("td", { class: "mono" }, e.model || h("span", { class: "faint" }, "—")),
    h("td", { class: "num" }, `${fmtNum(e.skill_seconds, 1)} / ${fmtNum(e.budget_s, 0)} s`),
    h("td", { class: "num" }, String(e.step_count)),
    h("td", { title: fmtClock(e.started_at || e.created_at) }, fmtAgo(e.started_at || e.created_at)),
    h("td", {}, h("a", { href, onclick: (ev) => ev.stopPropagation() }, ACTIVE.has(e.state) ? "live" : "replay")),
  );
}

function select(name, label, options, value) {
  return h(
    "div",
    { class: "field" },
    h("label", { for: `f-${name}` }, label),
    h(
      "select",
      { id: `f-${name}`, name },
      options.map(([v, text]) => h("option", { value: v, selected: v === value }, text)),
    ),
  );
}

export function mount(view, route) {
  const query = route.query;
  const filters = Object.fromEntries(["state", "method", "course", "robot"].map((k) => [k, query.get(k) || ""]));
  let limit = PAGE;
  let timer = 0;
  let alive = true;
  const tbody = h("tbody");
  const status = h("span", { class: "muted" });
  const more = h("button", { class: "ghost", type: "button", onclick: () => { limit += PAGE; load(); } }, "Load more");
  const form = h("form", { class: "filters", onsubmit: (e) => e.preventDefault() });

  view.append(
    h(
      "div",
      { class: "page-head" },
      h("h1", {}, "Episodes"),
      status,
      h("span", { class: "grow" }),
      h("a", { class: "button primary", href: "#/start", id: "new-trial" }, "Start a trial"),
    ),
    h("div", { class: "panel" }, h("header", {}, form), h(
      "div",
      { class: "body flush table-wrap" },
      h(
        "table",
        { id: "episodes-table" },
        h("thead", {}, h("tr", {}, ["Status", "Outcome", "Course / location", "Method", "Model", "Skill time", "Steps", "Started", ""].map((t, i) => h("th", { class: i === 5 || i === 6 ? "num" : "" }, t)))),
        tbody,
      ),
    ), h("div", { class: "row end", style: "padding:8px" }, more)),
  );

  async function buildFilters() {
    const [methods, backends] = await Promise.all([
      api("/api/methods").catch(() => []),
      api("/api/backends").catch(() => []),
    ]);
    const courses = [...new Set(backends.flatMap((b) => b.courses))];
    form.replaceChildren(
      select("state", "Status", STATES.map((s) => [s, s ? s.replace("_", " ") : "any"]), filters.state),
      select("method", "Method", [["", "any"], ...methods.map((m) => [m.name, m.name])], filters.method),
      select("course", "Course", [["", "any"], ...courses.map((c) => [c, c])], filters.course),
      select("robot", "Robot", [["", "any"], ...backends.map((b) => [b.name, b.name])], filters.robot),
    );
    form.addEventListener("change", (e) => {
      filters[e.target.name] = e.target.value;
      const params = new URLSearchParams(Object.entries(filters).filter(([, v]) => v));
      history.replaceState(null, "", `#/episodes${params.toString() ? `?${params}` : ""}`);
      limit = PAGE;
      load();
    });
  }

  async function load() {
    clearTimeout(timer);
    const params = new URLSearchParams(Object.entries(filters).filter(([, v]) => v));
    params.set("limit", String(limit));
    try {
      const data = await api(`/api/episodes?${params}`);
      if (!alive) return;
      tbody.replaceChildren(...data.episodes.map(row));
      if (!data.episodes.length) {
        tbody.append(h("tr", {}, h("td", { colspan: 9, class: "empty" }, Object.values(filters).some(Boolean)
          ? "No episode matches these filters."
          : h("span", {}, "No episodes yet. ", h("a", { href: "#/start" }, "Start a trial"), " to see one here."))));
      }
      more.classList.toggle("hidden", data.episodes.length < limit);
      const running = data.episodes.filter((e) => ACTIVE.has(e.state)).length;
      status.textContent = `${data.episodes.length} shown${running ? ` · ${running} running` : ""} · updated ${new Date().toLocaleTimeString()}`;
    } catch (exc) {
      status.textContent = `could not load: ${exc.message}`;
    }
    if (alive) timer = setTimeout(load, REFRESH_MS);
  }

  buildFilters();
  load();
  return () => {
    alive = false;
    clearTimeout(timer);
  };
}
