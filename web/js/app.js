// The console: hash router, the always-visible STOP (button, Space, Esc; what it stops is
// shell.js's), the token dialog, and the service/active-episode status in the top bar.

import { getToken, setToken, setUnauthorizedHandler } from "./api.js";
import { refreshActive, renderStopScope, setFocusEpisode, stopNow } from "./shell.js";
import { isTyping, parseHash } from "./util.js";

const pages = {
  episodes: () => import("./pages/episodes.js"),
  start: () => import("./pages/start.js"),
  robots: () => import("./pages/robots.js"),
  live: () => import("./pages/live.js"),
  replay: () => import("./pages/replay.js"),
  results: () => import("./pages/results.js"),
};

const router = { cleanup: null, ticket: 0 }; // the mounted page's cleanup; the latest navigation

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
  const ticket = ++router.ticket;
  if (router.cleanup) {
    try {
      router.cleanup();
    } catch (exc) {
      console.error(exc);
    }
    router.cleanup = null;
  }
  setFocusEpisode(null);
  for (const link of document.querySelectorAll("[data-nav]")) {
    const nav = link.dataset.nav;
    link.classList.toggle("active", nav === route.page || (nav === "episodes" && ["live", "replay"].includes(route.page)));
  }
  const view = document.getElementById("view");
  view.replaceChildren();
  const module = await pages[route.page]();
  if (ticket !== router.ticket) return;
  view.dataset.page = route.page;
  router.cleanup = module.mount(view, route) || null;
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
