// Start a trial: every choice comes from the service (robots, courses, methods, models); the
// API's own validation is the source of truth, and each of its errors is shown by its field.

import { ApiError, api } from "../api.js";
import { RobotPanel } from "../robot-panel.js";
import { h, toast } from "../util.js";

const HISTORY = [
  ["full", "every image (the paper)"],
  ["last-5", "newest 5 images"],
  ["budget:20000", "images within a token budget"],
];

// the request's field that names the robot, and the names the API may give its errors under
const ROBOT_FIELD = "robot";
const ROBOT_ERRORS = new Set(["robot", "backend"]);

/** "emulator (real robot)", "lab-a · emulator (real robot)": a robot named after its kind
 *  shows the name alone. */
function robotLabel(entry) {
  const kind = entry.kind || entry.name;
  const what = `${entry.name}${kind !== entry.name ? ` · ${kind}` : ""}${entry.physical ? " (real robot)" : ""}`;
  return entry.available ? what : `${what} — not installed`;
}

function field(name, label, control, hint = "", wide = false) {
  return h(
    "div",
    { class: `field${wide ? " wide" : ""}`, dataset: { field: name } },
    h("label", { for: `in-${name}` }, label),
    control,
    hint ? h("div", { class: "hint", id: `hint-${name}` }, hint) : null,
    h("div", { class: "error", id: `err-${name}`, role: "alert" }),
  );
}

export function mount(view, route) {
  const wanted = route && route.query ? route.query.get("robot") : null; // #/start?robot=NAME
  const els = {
    robot: h("select", { id: "in-robot", name: "robot" }),
    course: h("select", { id: "in-course", name: "course" }),
    location: h("input", { id: "in-location", name: "location", placeholder: "e.g. lab corridor, couch run" }),
    method: h("select", { id: "in-method", name: "method" }),
    model: h("input", { id: "in-model", name: "model", list: "models", autocomplete: "off", spellcheck: "false", placeholder: "provider:model, e.g. openai:gpt-4o" }),
    history: h("input", { id: "in-history", name: "history", list: "histories", autocomplete: "off", placeholder: "full" }),
    budget_s: h("input", { id: "in-budget_s", name: "budget_s", type: "number", step: "any", inputmode: "decimal", placeholder: "100" }),
    seed: h("input", { id: "in-seed", name: "seed", type: "number", step: "any", inputmode: "numeric", placeholder: "random" }),
    task: h("input", { id: "in-task", name: "task", placeholder: "the red chew toy" }),
    skill_table: h("input", { id: "in-skill_table", name: "skill_table", placeholder: "paper" }),
    override: h("input", { id: "in-override", name: "override", type: "checkbox" }),
    realtime: h("input", { id: "in-realtime", name: "realtime", type: "checkbox", checked: true }),
  };
  const models = h("datalist", { id: "models" });
  const histories = h("datalist", { id: "histories" }, HISTORY.map(([v, t]) => h("option", { value: v }, t)));
  const general = h("div", { class: "banner bad hidden", id: "form-error", role: "alert" });
  const submit = h("button", { class: "primary", type: "submit", id: "start-submit" }, "Start trial");
  const blocked = h("div", { class: "banner bad hidden", id: "start-blockers", role: "status" });
  const robotBody = h("div", { class: "body" });
  let sending = false;
  const methodHint = h("span");
  const modelHint = h("span");
  let backends = [];
  let methods = [];
  let courses = new Map(); // name -> /api/courses entry (title, source, origin)

  const form = h(
    "form",
    { class: "form", novalidate: true, id: "start-form", onsubmit: (e) => { e.preventDefault(); send(); } },
    field("robot", "Robot", els.robot, "sim runs a MuJoCo course; a real robot (or its emulator) runs where it stands"),
    h("div", { class: "field", id: "where" }),
    field("method", "Method", els.method, methodHint, false),
    field("model", "Model", els.model, modelHint),
    field("history", "History policy", els.history, "full · last-K (e.g. last-5) · budget:TOKENS"),
    field("budget_s", "Budget (skill seconds)", els.budget_s, "executed skill time before a timeout (paper: 100 s)"),
    field("seed", "Seed", els.seed, "places the course and seeds the planner; empty = random"),
    field("skill_table", "Skill table", els.skill_table, "preset of skill → command (paper Appendix)"),
    field("task", "Task", els.task, "the goal object the robot must reach", true),
    h("div", { class: "field wide" }, h("div", { class: "checks" },
      h("label", {}, els.override, "Override mode — I approve or replace each skill"),
      h("label", { id: "realtime-label" }, els.realtime, "Real-time pace (sim; off runs as fast as it can)"),
    )),
    h("div", { class: "field wide" }, h("div", { class: "row" }, submit, h("a", { href: "#/episodes", class: "button ghost" }, "Cancel"))),
  );
  const courseField = field("course", "Course", els.course, "");
  const locationField = field("location", "Location", els.location, "where the real robot runs (free text)");

  view.append(
    h("div", { class: "page-head" }, h("h1", {}, "Start a trial")),
    general,
    blocked,
    h("div", { class: "start-grid" },
      h("div", { class: "panel" }, h("div", { class: "body" }, form)),
      h("section", { class: "panel", id: "robot-health" }, h("header", {}, h("h2", {}, "Robot health")), robotBody)),
    models,
    histories,
  );

  function clearErrors() {
    general.classList.add("hidden");
    for (const el of form.querySelectorAll(".field.invalid")) el.classList.remove("invalid");
    for (const el of view.querySelectorAll(".error")) el.textContent = "";
  }

  function showErrors(exc) {
    const unplaced = [];
    for (const [named, message] of Object.entries(exc.fields || {})) {
      const name = ROBOT_ERRORS.has(named) ? "robot" : named;
      const box = view.querySelector(`#err-${CSS.escape(name)}`);
      if (box && box.offsetParent !== null) {
        box.textContent = message;
        box.closest(".field").classList.add("invalid");
      } else unplaced.push(`${name}: ${message}`);
    }
    if (!Object.keys(exc.fields || {}).length || unplaced.length) {
      const preflight = exc.status === 409 && exc.message.includes("pre-flight");
      const prefix = exc.status === 409 && !preflight ? "The robot is busy: " : exc.status === 401 ? "Not allowed: " : "";
      general.textContent = prefix + (unplaced.length ? unplaced.join("; ") : exc.message);
      general.classList.remove("hidden");
    }
    const first = view.querySelector(".field.invalid input, .field.invalid select");
    if (first) first.focus();
  }

  function body() {
    const backend = backends.find((b) => b.name === els.robot.value);
    const sim = backend && !backend.physical;
    const out = { [ROBOT_FIELD]: els.robot.value || undefined, method: els.method.value || undefined };
    if (sim) out.course = els.course.value || undefined;
    else if (els.location.value.trim()) out.location = els.location.value.trim();
    for (const name of ["model", "history", "task", "skill_table"]) {
      const value = els[name].value.trim();
      if (value && !els[name].disabled) out[name] = value;
    }
    // Numbers go as typed; a value the browser cannot read as a number is sent as text so the
    // API names the problem next to the field.
    for (const name of ["budget_s", "seed"]) {
      const input = els[name];
      if (input.validity.badInput) out[name] = "not a number";
      else if (input.value !== "") out[name] = Number(input.value);
    }
    out.override = els.override.checked;
    if (sim) out.realtime = els.realtime.checked;
    return out;
  }

  async function send() {
    clearErrors();
    sending = true;
    submit.disabled = true;
    submit.textContent = "Starting…";
    try {
      const episode = await api("/api/episodes", { method: "POST", body: body() });
      toast(`Started ${episode.id.slice(0, 8)} on ${episode.course || episode.location || episode.backend}`, "ok");
      location.hash = `#/episodes/${episode.id}`;
    } catch (exc) {
      if (exc instanceof ApiError) showErrors(exc);
      else throw exc;
    } finally {
      sending = false;
      submit.textContent = "Start trial";
      syncStart();
    }
  }

  // The robot panel shows the chosen robot; its red checks are the pre-flight's: Start waits.
  const robots = new RobotPanel(robotBody, { onUpdate: () => syncStart() });
  function syncStart() {
    const reasons = robots.blockers(els.robot.value);
    submit.disabled = sending || reasons.length > 0;
    submit.title = reasons.length ? `Blocked by the pre-flight: ${reasons.join("; ")}` : "";
    blocked.classList.toggle("hidden", !reasons.length);
    blocked.replaceChildren(...(reasons.length ? [h("strong", {}, `Start is blocked on ${els.robot.value}: `), reasons.join("; ")] : []));
  }

  function syncBackend() {
    const backend = backends.find((b) => b.name === els.robot.value);
    robots.setOnly(els.robot.value);
    robots.setProbe(backend && backend.physical ? backend.name : "");
    syncStart();
    const where = form.querySelector("#where");
    const physical = backend ? backend.physical : false;
    where.replaceWith(physical ? locationField : courseField);
    (physical ? locationField : courseField).id = "where";
    els.course.replaceChildren(...(backend ? backend.courses : []).map((c) => h("option", { value: c }, courseLabel(c))));
    view.querySelector("#realtime-label").classList.toggle("hidden", physical);
    syncCourse();
  }

  // "indoor-1", "my-room · your file", "gen1-indoor-1000 · generated (seed 1000)"
  function courseLabel(name) {
    const info = courses.get(name);
    if (!info) return name;
    const origin = info.origin || {};
    if (origin.kind === "generated") return `${name} · generated (seed ${origin.seed})`;
    return info.source === "shipped" ? name : `${name} · your file`;
  }

  function syncCourse() {
    const backend = backends.find((b) => b.name === els.robot.value);
    const hint = courseField.querySelector(".hint") || h("div", { class: "hint", id: "hint-course" });
    const info = courses.get(els.course.value);
    const count = backend && backend.courses.length ? `${backend.courses.length} courses` : "";
    hint.textContent = info ? `${info.title} — ${count}` : count;
    if (!courseField.querySelector(".hint")) courseField.insertBefore(hint, courseField.querySelector(".error"));
  }

  function syncMethod() {
    const method = methods.find((m) => m.name === els.method.value);
    robots.setMethod(els.method.value || null);
    methodHint.textContent = method ? method.description : "";
    const needs = method && method.uses_model;
    els.model.disabled = !needs;
    modelHint.textContent = needs
      ? models.children.length ? "this method asks a model" : "this method asks a model; none is configured (VLMPC_MODELS__SPECS) — type a spec"
      : "not used by this method";
  }

  async function load() {
    try {
      const [b, m, md, c] = await Promise.all([api("/api/backends"), api("/api/methods"), api("/api/models"), api("/api/courses")]);
      backends = b;
      courses = new Map(c.map((x) => [x.name, x]));
      methods = m;
      els.robot.replaceChildren(...b.map((x) => h("option", { value: x.name, disabled: !x.available }, robotLabel(x))));
      const first = b.find((x) => x.name === wanted && x.available) || b.find((x) => x.name === "sim" && x.available) || b.find((x) => x.available);
      els.robot.value = (first || {}).name || "";
      els.method.replaceChildren(...m.map((x) => h("option", { value: x.name, selected: x.default }, `${x.name}${x.uses_model ? "" : " · no model"}`)));
      models.replaceChildren(...md.map((x) => h("option", { value: x.spec }, x.default ? "default" : "")));
      const preset = md.find((x) => x.default);
      if (preset) els.model.value = preset.spec;
      syncBackend();
      syncMethod();
    } catch (exc) {
      general.textContent = `Could not read the service's options: ${exc.message}`;
      general.classList.remove("hidden");
    }
  }

  els.robot.addEventListener("change", syncBackend);
  els.method.addEventListener("change", syncMethod);
  els.course.addEventListener("change", syncCourse);
  load();
  return () => robots.close();
}
