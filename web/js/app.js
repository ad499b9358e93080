// The console shell: hash router, the always-visible STOP (button, Space, Esc), the token
// dialog, and the service/active-episode status in the top bar.

import { api, control, getToken, setToken, setUnauthorizedHandler } from "./api.js";
import { ACTIVE, isTyping, parseHash, toast } from "./util.js";

const pages = {
  episodes: () => import("./pages/episodes.js"),
  start: () => import("./pages/start.js"),
  live: () => import("./pages/live.js"),
  replay: () => import("./pages/replay.js"),
  results: () => import("./pages/results.js"),
};

const shell = {
  active: [], // active episodes, newest first: [{id, state, ...}]
  focus: null, // the episode the current page is about: {id, state}
  stopListeners: new Set(),
  cleanup: null,
  route: 0,
};
window.vlmpc = shell; // for operators poking at the console and for the browser tests

/** A page tells the shell which episode STOP means while it is shown. */
export function setFocusEpisode(episode) {
  shell.focus = episode ? { id: episode.id, state: episode.state } : null;
  renderStopScope();
}

/** Pages hear about stops (to show the result at once). */
export function onStop(listener) {
  shell.stopListeners.add(listener);
  return () => shell.stopListeners.delete(listener);
}

function stopTargets() {
  if (shell.focus && ACTIVE.has(shell.focus.state)) return [shell.focus.id];
  return shell.active.map((e) => e.id);
}

function renderStopScope() {
  const scope = document.getElementById("stop-scope");
  const targets = stopTargets();
  if (shell.focus && ACTIVE.has(shell.focus.state)) scope.textContent = "this episode";
  else if (targets.length) scope.textContent = targets.length === 1 ? "1 running" : `all ${targets.length} running`;
  else scope.textContent = "nothing running";
  const count = document.getElementById("active-count");
  count.textContent = shell.active.length ? `${shell.active.length} running` : "idle";
  count.className = `pill ${shell.active.length ? "warn" : "muted"}`;
}

function stopped(episode, kind, t0) {
  const ms = Math.round(performance.now() - t0);
  toast(`${kind === "estop" ? "E-stopped" : "Stopped"} ${episode.id.slice(0, 8)} (${ms} ms): ${episode.state}`, "ok");
  for (const listener of shell.stopListeners) listener(episode);
}

/** STOP: the episode in view gets POST …/stop (or …/estop); anywhere else POST /api/stop-all
 *  stops every running episode, as the service knows them (the page's list may be seconds old).
 *  Both are REST calls, so they work with the socket down. */
export async function stopNow(kind = "stop") {
  const t0 = performance.now();
  const focused = shell.focus && ACTIVE.has(shell.focus.state) ? shell.focus.id : null;
  try {
    if (focused) {
      stopped(await control(focused, kind), kind, t0);
    } else {
      const result = await api("/api/stop-all", { method: "POST" });
      if (!result.stopped.length) toast("Nothing is running.");
      for (const episode of result.stopped) stopped(episode, "stop", t0);
    }
  } catch (exc) {
    if (focused && exc.status === 409) toast(`${focused.slice(0, 8)}: ${exc.message}`);
    else toast(`STOP${focused ? ` ${focused.slice(0, 8)}` : ""} failed: ${exc.message}`, "bad");
  }
  refreshActive();
}

async function refreshActive() {
  try {
    const data = await api("/api/episodes?limit=50");
    shell.active = data.episodes.filter((e) => ACTIVE.has(e.state));
    if (shell.focus) {
      const seen = data.episodes.find((e) => e.id === shell.focus.id);
      if (seen && !ACTIVE.has(seen.state)) shell.focus.state = seen.state;
    }
    setServer(true);
  } catch (exc) {
    setServer(false, exc.message);
  }
  renderStopScope();
}

function setServer(ok, why = "") {
  const el = document.getElementById("server-status");
  el.className = `pill ${ok ? "ok" : "bad"}`;
  el.textContent = ok ? "service ok" : "service unreachable";
  el.title = ok ? "REST API answers" : why;
}

// ---------------------------------------------------------------- token dialog
function askToken(reason) {
  const dialog = document.getElementById("token-dialog");
  const input = document.getElementById("token-input");
  const lead = dialog.querySelector("p");
  if (reason) lead.dataset.reason = reason;
  input.value = "";
  dialog.returnValue = "";
  return new Promise((resolve) => {
    dialog.addEventListener(
      "close",
      () => {
        const ok = dialog.returnValue === "ok" && input.value.trim() !== "";
        if (ok) setToken(input.value.trim());
        renderToken();
        resolve(ok);
      },
      { once: true },
    );
    dialog.showModal();
    input.focus();
  });
}

function renderToken() {
  const button = document.getElementById("token-button");
  const has = Boolean(getToken());
  button.textContent = has ? "token ✓" : "token needed";
  button.classList.toggle("danger", !has);
}

// ---------------------------------------------------------------- router
function resolve() {
  const { parts, query } = parseHash();
  if (parts[0] === "episodes" && parts[1]) {
    return { page: parts[2] === "replay" ? "replay" : "live", id: parts[1], query };
  }
  if (pages[parts[0]]) return { page: parts[0], query };
  return { page: "episodes", query };
}

async function navigate() {
  const route = resolve();
  const ticket = ++shell.route;
  if (shell.cleanup) {
    try {
      shell.cleanup();
    } catch (exc) {
      console.error(exc);
    }
    shell.cleanup = null;
  }
  setFocusEpisode(null);
  for (const link of document.querySelectorAll("[data-nav]")) {
    const nav = link.dataset.nav;
    link.classList.toggle("active", nav === route.page || (nav === "episodes" && ["live", "replay"].includes(route.page)));
  }
  const view = document.getElementById("view");
  view.replaceChildren();
  const module = await pages[route.page]();
  if (ticket !== shell.route) return;
  view.dataset.page = route.page;
  shell.cleanup = module.mount(view, route) || null;
}

function onKey(event) {
  if (event.defaultPrevented || event.repeat) return;
  if (document.getElementById("token-dialog").open) return;
  const esc = event.key === "Escape";
  const space = event.key === " " && !isTyping(event.target);
  if (esc || space) {
    event.preventDefault();
    stopNow();
  }
}

function start() {
  setUnauthorizedHandler(() => askToken("the service refused the token"));
  document.getElementById("stop-global").addEventListener("click", () => stopNow());
  document.getElementById("token-button").addEventListener("click", () => askToken());
  document.addEventListener("keydown", onKey, true);
  // A focused button would also "click" on Space's keyup; Space means STOP here.
  document.addEventListener("keyup", (e) => e.key === " " && !isTyping(e.target) && e.preventDefault(), true);
  window.addEventListener("hashchange", navigate);
  renderToken();
  renderStopScope();
  refreshActive();
  setInterval(refreshActive, 2500);
  navigate();
}

start();
