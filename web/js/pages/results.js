// Results: the paper's Table 1 (average and median time to reach the goal, success %, per course
// and method) and charts. The service has no evaluation-results endpoint yet, so the table is
// computed here from finished episodes, grouped by course × method; the page says so.
// Time per trial follows the paper: a failed trial counts as the full budget.

import { api, servicePaths } from "../api.js";
import { h } from "../util.js";

const COUNTED = new Set(["succeeded", "timed_out", "failed"]);
const PAGE = 500;
const MAX_EPISODES = 5000;
const METHOD_ORDER = ["random", "no-history", "no-multistep", "vlm-pc", "vlm-pc+ic", "offline"];
const PALETTE = ["#8891a3", "#b48cff", "#f5a524", "#4cc2ff", "#3ecf8e", "#ff7a59", "#2bb3a3", "#e5e58a"];
const SVG = "http://www.w3.org/2000/svg";

function s(tag, attrs = {}, ...children) {
  const el = document.createElementNS(SVG, tag);
  for (const [k, v] of Object.entries(attrs)) el.setAttribute(k, String(v));
  for (const c of children) el.append(c instanceof Node ? c : document.createTextNode(String(c)));
  return el;
}

function median(values) {
  const v = [...values].sort((a, b) => a - b);
  if (!v.length) return null;
  const mid = Math.floor(v.length / 2);
  return v.length % 2 ? v[mid] : (v[mid - 1] + v[mid]) / 2;
}

function methodRank(m) {
  const i = METHOD_ORDER.indexOf(m);
  return i < 0 ? METHOD_ORDER.length : i;
}

/** {courses, methods, cells: Map("course|method" -> stats), excluded} from episodes. */
export function summarise(episodes) {
  const groups = new Map();
  let excluded = 0;
  for (const e of episodes) {
    if (!COUNTED.has(e.state)) {
      if (!["created", "running", "paused"].includes(e.state)) excluded += 1;
      continue;
    }
    const where = e.course || e.location || e.backend;
    const method = e.model && e.method !== "offline" && e.method !== "random" ? `${e.method} · ${e.model}` : e.method;
    const key = `${where}|${method}`;
    if (!groups.has(key)) groups.set(key, { where, method, times: [], successes: 0, n: 0 });
    const g = groups.get(key);
    g.n += 1;
    if (e.success) g.successes += 1;
    g.times.push(e.success ? e.skill_seconds : e.budget_s);
  }
  const cells = new Map();
  for (const [key, g] of groups) {
    cells.set(key, {
      ...g,
      avg: g.times.reduce((a, b) => a + b, 0) / g.times.length,
      median: median(g.times),
      success: (100 * g.successes) / g.n,
    });
  }
  const courses = [...new Set([...groups.values()].map((g) => g.where))].sort();
  const methods = [...new Set([...groups.values()].map((g) => g.method))].sort((a, b) => methodRank(a.split(" · ")[0]) - methodRank(b.split(" · ")[0]) || a.localeCompare(b));
  return { courses, methods, cells, excluded };
}

function table({ courses, methods, cells }) {
  const best = new Map();
  for (const c of courses) {
    const col = methods.map((m) => cells.get(`${c}|${m}`)).filter(Boolean);
    best.set(`${c}|avg`, Math.min(...col.map((x) => x.avg)));
    best.set(`${c}|median`, Math.min(...col.map((x) => x.median)));
    best.set(`${c}|success`, Math.max(...col.map((x) => x.success)));
  }
  const cell = (c, m, k, fmt) => {
    const x = cells.get(`${c}|${m}`);
    if (!x) return h("td", { class: `num faint${k === "avg" ? " group" : ""}` }, "—");
    const isBest = x[k] === best.get(`${c}|${k}`) && methods.length > 1;
    return h("td", { class: `num${isBest ? " best" : ""}${k === "avg" ? " group" : ""}`, title: `${x.n} trials, ${x.successes} succeeded` }, fmt(x[k]));
  };
  return h("table", { class: "results-table", id: "results-table" },
    h("thead", {},
      h("tr", {}, h("th", { rowspan: 2 }, "Method"), courses.map((c) => h("th", { colspan: 4, class: "group" }, c))),
      h("tr", {}, courses.map(() => [h("th", { class: "group" }, "Avg (s) ↓"), h("th", {}, "Median (s) ↓"), h("th", {}, "Success (%)"), h("th", {}, "n")]))),
    h("tbody", {}, methods.map((m) => h("tr", { dataset: { method: m } }, h("td", {}, m), courses.map((c) => [
      cell(c, m, "avg", (v) => v.toFixed(1)),
      cell(c, m, "median", (v) => v.toFixed(1)),
      cell(c, m, "success", (v) => v.toFixed(0)),
      h("td", { class: "num faint" }, cells.get(`${c}|${m}`)?.n ?? ""),
    ])))));
}

function barChart({ courses, methods, cells }, key, label, max) {
  const W = 560;
  const H = 220;
  const pad = { l: 36, r: 8, t: 10, b: 40 };
  const gw = (W - pad.l - pad.r) / Math.max(1, courses.length);
  const bw = Math.min(36, Math.max(3, (gw - 10) / Math.max(1, methods.length)));
  const y = (v) => pad.t + (H - pad.t - pad.b) * (1 - v / max);
  const svg = s("svg", { viewBox: `0 0 ${W} ${H}`, width: "100%", role: "img", "aria-label": label });
  for (let t = 0; t <= 4; t++) {
    const v = (max * t) / 4;
    svg.append(s("line", { x1: pad.l, x2: W - pad.r, y1: y(v), y2: y(v), stroke: "#1d222c" }), s("text", { x: pad.l - 4, y: y(v) + 3, "text-anchor": "end" }, v.toFixed(0)));
  }
  courses.forEach((c, ci) => {
    const x0 = pad.l + ci * gw + 5 + (gw - 10 - bw * methods.length) / 2;
    methods.forEach((m, mi) => {
      const cell = cells.get(`${c}|${m}`);
      if (!cell) return;
      const v = cell[key];
      const rect = s("rect", { x: x0 + mi * bw, y: y(v), width: bw - 2, height: Math.max(0, y(0) - y(v)), fill: PALETTE[mi % PALETTE.length], rx: 1 });
      rect.append(s("title", {}, `${m} on ${c}: ${v.toFixed(1)}`));
      svg.append(rect);
    });
    svg.append(s("text", { x: x0 + (bw * methods.length) / 2, y: H - pad.b + 14, "text-anchor": "middle" }, c));
  });
  return svg;
}

function chartLegend(methods) {
  return h("div", { class: "legend", style: "padding:0 10px 8px" }, methods.map((m, i) => h("span", {}, h("i", { style: `background:${PALETTE[i % PALETTE.length]}` }), m)));
}

export function mount(view) {
  let alive = true;
  const banner = h("div", { class: "banner warn", id: "results-source" }, "Loading episodes…");
  const body = h("div", { id: "results-body" });
  view.append(h("div", { class: "page-head" }, h("h1", {}, "Results"), h("span", { class: "muted" }, "as the paper's Table 1: time to reach the goal (a failure counts as the full budget) and success rate")), banner, body);

  async function load() {
    const paths = await servicePaths();
    const evalPath = paths.find((p) => /^\/api\/(evaluations?|results)\b/.test(p));
    const episodes = [];
    for (let offset = 0; offset < MAX_EPISODES; offset += PAGE) {
      const page = await api(`/api/episodes?limit=${PAGE}&offset=${offset}`);
      episodes.push(...page.episodes);
      if (page.episodes.length < PAGE) break;
    }
    if (!alive) return;
    const summary = summarise(episodes);
    const counted = [...summary.cells.values()].reduce((a, c) => a + c.n, 0);
    banner.replaceChildren(
      h("strong", {}, "Computed from finished episodes, grouped by course × method. "),
      evalPath
        ? `The service offers ${evalPath}, which this page does not read yet. `
        : "The service has no evaluation-results API yet, so these are all finished trials in the database, not a curated sweep. ",
      `${counted} trials counted (succeeded, timed out, failed)${summary.excluded ? `; ${summary.excluded} stopped or interrupted left out` : ""}.`,
    );
    if (!summary.cells.size) {
      body.replaceChildren(h("div", { class: "panel" }, h("div", { class: "empty" }, "No finished trials yet. ", h("a", { href: "#/start" }, "Start one"), ".")));
      return;
    }
    body.replaceChildren(
      h("section", { class: "panel" }, h("header", {}, h("h2", {}, "Per course and method")), h("div", { class: "body flush table-wrap" }, table(summary))),
      h("div", { class: "charts" },
        h("section", { class: "panel" }, h("header", {}, h("h2", {}, "Success (%)")), h("div", { class: "body" }, barChart(summary, "success", "success rate", 100)), chartLegend(summary.methods)),
        h("section", { class: "panel" }, h("header", {}, h("h2", {}, "Average time (s) ↓")), h("div", { class: "body" },
          barChart(summary, "avg", "average time", Math.ceil(Math.max(10, ...[...summary.cells.values()].map((c) => c.avg)) / 20) * 20)), chartLegend(summary.methods))),
    );
  }

  load().catch((exc) => {
    banner.className = "banner bad";
    banner.textContent = `Could not load results: ${exc.message}`;
  });
  return () => {
    alive = false;
  };
}
