// STOP and what it means: the episodes running on the service, the episode the current page is
// about (its focus), and who hears about stops. The app shell and the pages import this module;
// it imports neither, so no page reaches back into app.js.

import { api, control } from "./api.js";
import { ACTIVE, toast } from "./util.js";

const shell = {
  active: [], // active episodes, newest first: [{id, state, ...}]
  focus: null, // the episode the current page is about: {id, state}
  stopListeners: new Set(),
  activeListeners: new Set(),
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

/** Pages hear the running episodes each time the shell reads them (every 2.5 s, and after a
 *  stop), so a page that shows them needs no poll of its own. */
export function onActive(listener) {
  shell.activeListeners.add(listener);
  return () => shell.activeListeners.delete(listener);
}

function stopTargets() {
  if (shell.focus && ACTIVE.has(shell.focus.state)) return [shell.focus.id];
  return shell.active.map((e) => e.id);
}

export function renderStopScope() {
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

/** STOP for one episode, wherever it is shown (a robot's card): POST …/stop, the same toast
 *  and listeners as the header's STOP; the episode as the service answered, or null. */
export async function stopEpisode(id) {
  const t0 = performance.now();
  let episode = null;
  try {
    episode = await control(id, "stop");
    stopped(episode, "stop", t0);
  } catch (exc) {
    toast(`STOP ${id.slice(0, 8)} failed: ${exc.message}`, exc.status === 409 ? "" : "bad");
  }
  refreshActive();
  return episode;
}

/** The running episodes, as the service knows them; the top bar's status follows. */
export async function refreshActive() {
  try {
    const data = await api("/api/episodes?limit=50");
    shell.active = data.episodes.filter((e) => ACTIVE.has(e.state));
    if (shell.focus) {
      const seen = data.episodes.find((e) => e.id === shell.focus.id);
      if (seen && !ACTIVE.has(seen.state)) shell.focus.state = seen.state;
    }
    setServer(true);
    for (const listener of shell.activeListeners) listener(shell.active);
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
