// Robots: every robot the service holds, one card each — its health (robot-panel's card, live
// from the robot channel), the trial running on it with a STOP for that trial alone, and for the
// simulator the episodes it runs. The header's STOP still stops everything (POST /api/stop-all).

import { api, getToken } from "../api.js";
import { RobotPanel } from "../robot-panel.js";
import { onActive, onStop, refreshActive, stopEpisode } from "../shell.js";
import { ACTIVE, badge, fmtNum, h, toast } from "../util.js";

const SIM_LISTED = 6; // simulated episodes linked on the sim card; the rest are counted

/** The robot an episode runs on: `robot` where the service names it, else its backend. */
function robotOf(episode) {
  return episode.robot || episode.backend;
}

/** What kind of robot a report is: the service's `backend` (the registry's kind) or the
 *  `/api/backends` entry's `kind`; a robot named after its kind is that kind. */
function kindOf(report, backends) {
  const entry = backends.get(report.name);
  return report.backend || (entry && entry.kind) || report.name;
}

function where(episode) {
  return episode.course || episode.location || "—";
}

export function mount(view) {
  let alive = true;
  let backends = new Map(); // name -> /api/backends entry
  let active = []; // the shell's running episodes
  const known = new Map(); // episode id -> the newest copy seen (active list, a read, a stop)
  const asked = new Set(); // episode ids read once because a report named them
  const trials = new Map(); // robot name -> its persistent trial box (buttons survive re-renders)
  const status = h("span", { class: "muted", id: "robots-status" });
  const probe = h("input", { type: "checkbox", id: "robots-probe" });
  const probeLabel = h("label", { class: "inline", title: "Connects to each idle real robot and streams the idle command only; needs the token" },
    probe, " read idle robots");
  const grid = h("div", { class: "body" });

  view.append(
    h("div", { class: "page-head" },
      h("h1", {}, "Robots"),
      status,
      h("span", { class: "grow" }),
      probeLabel,
      h("a", { class: "button primary", href: "#/start" }, "Start a trial")),
    h("section", { class: "panel" }, grid),
  );

  /** The trial running on a real robot: the one its report names, else a running episode on
   *  it (the report is up to a sample old), each as its newest copy. */
  function trialOf(report) {
    if (report.episode_id) {
      const episode = known.get(report.episode_id);
      if (episode && ACTIVE.has(episode.state)) return episode;
      if (!episode) read(report.episode_id);
    }
    const listed = active.find((e) => robotOf(e) === report.name);
    const newest = listed && known.get(listed.id);
    return newest && ACTIVE.has(newest.state) ? newest : null;
  }

  async function read(id) {
    if (asked.has(id)) return;
    asked.add(id);
    refreshActive(); // the header's count and STOP scope learn of it too
    try {
      // the episode without its steps: none comes after step 1 000 000 (the query's maximum)
      const episode = await api(`/api/episodes/${encodeURIComponent(id)}?since=1000000`);
      remember(episode);
      if (alive) redraw();
    } catch {
      /* the active list brings it, or the next report drops it */
    }
  }

  /** Keep the newest copy of an episode; a terminal state is final, so an older list that
   *  still has it running does not bring it back. */
  function remember(episode) {
    const had = known.get(episode.id);
    if (had && !ACTIVE.has(had.state) && ACTIVE.has(episode.state)) return;
    known.set(episode.id, episode);
  }

  async function stop(box) {
    const id = box.dataset.episode;
    if (!id) return;
    const button = box.querySelector("button.stop-card");
    button.disabled = true;
    button.textContent = "Stopping…";
    const ended = await stopEpisode(id);
    if (ended) remember(ended);
    button.disabled = false;
    button.textContent = "STOP";
    if (alive) redraw();
  }

  /** The card's trial box, kept per robot with its STOP button, so that neither a new sample
   *  nor the trial's progress swaps the button from under a click; the text beside it is
   *  rebuilt when what it says changes. */
  function trialBox(report) {
    let box = trials.get(report.name);
    if (!box) {
      const info = h("div", { class: "trial-info" });
      const button = h("button", { class: "stop-card hidden", type: "button", onclick: () => stop(box) }, "STOP");
      box = h("div", { class: "robot-trial", dataset: { robot: report.name } }, info, button);
      trials.set(report.name, box);
    }
    const [info, button] = box.children;
    const content = report.physical ? physicalTrial(report) : simTrials(report);
    if (info.dataset.key !== content.key) {
      info.dataset.key = content.key;
      info.replaceChildren(...content.nodes);
    }
    const running = content.episode && ACTIVE.has(content.episode.state) ? content.episode.id : "";
    box.dataset.episode = running;
    button.classList.toggle("hidden", !running);
    button.title = running ? `Stop ${running.slice(0, 8)} on ${report.name}: the robot stands still at once` : "";
    return box;
  }

  function physicalTrial(report) {
    const episode = trialOf(report);
    if (!episode) {
      const start = h("a", { href: `#/start?robot=${encodeURIComponent(report.name)}` }, "start a trial");
      return { key: "idle", episode: null, nodes: [h("span", { class: "faint" }, "no trial · "), start] };
    }
    const live = h("a", { class: "trial-link", href: `#/episodes/${episode.id}` }, episode.id.slice(0, 8));
    const progress = `${fmtNum(episode.skill_seconds, 1)} / ${fmtNum(episode.budget_s, 0)} s`;
    const nodes = [h("div", { class: "row" },
      badge(episode.state), live, h("span", {}, where(episode)), h("span", { class: "faint" }, `${episode.method} · ${progress}`))];
    if (report.method && report.method !== episode.method) {
      // the channel judges every robot for one method (the service's default here); the
      // trial's own view (its live page) judges its robot for the trial's method
      nodes.push(h("div", { class: "faint judged" }, `checks judged for ${report.method}; the trial's page judges them for ${episode.method}`));
    }
    return { key: `${episode.id}:${episode.state}:${progress}:${report.method}`, episode, nodes };
  }

  function simTrials(report) {
    const mine = active.filter((e) => robotOf(e) === report.name);
    const count = h("span", { class: "sim-count", dataset: { count: String(mine.length) } },
      mine.length === 1 ? "1 simulated episode running" : `${mine.length} simulated episodes running`);
    const links = mine.slice(0, SIM_LISTED).map((e) =>
      h("a", { href: `#/episodes/${e.id}`, title: `${e.state} · ${e.method}` }, `${where(e)} ${e.id.slice(0, 8)}`));
    const more = mine.length > SIM_LISTED ? h("span", { class: "faint" }, `+${mine.length - SIM_LISTED} more`) : null;
    const key = mine.map((e) => `${e.id}:${e.state}`).join(",") || "none";
    return { key, episode: null, nodes: [h("div", { class: "row" }, count, links, more)] };
  }

  const panel = new RobotPanel(grid, {
    id: "robots-grid",
    class: "robot-grid",
    decorate: (report) => ({
      head: h("span", { class: "pill muted robot-kind", title: report.physical ? "real robot" : "simulated" }, kindOf(report, backends)),
      foot: trialBox(report),
    }),
    onUpdate: () => summary(),
  });

  function redraw() {
    panel.render();
    summary();
  }

  function summary() {
    const reports = panel.reports;
    const busy = reports.filter((r) => r.physical && trialOf(r)).length;
    const sims = active.filter((e) => reports.some((r) => !r.physical && r.name === robotOf(e))).length;
    status.textContent = `${reports.length} robots · ${busy} real in a trial · ${sims} simulated running`;
  }

  probe.addEventListener("change", () => {
    if (probe.checked && !getToken()) {
      toast("Reading an idle robot talks to it: set the token first (top bar).", "bad");
      probe.checked = false;
      return;
    }
    const physical = panel.reports.filter((r) => r.physical && r.available).map((r) => r.name);
    panel.setProbe(probe.checked ? physical.join(",") : "");
  });

  const offActive = onActive((episodes) => {
    active = episodes;
    for (const e of episodes) remember(e);
    redraw();
  });
  const offStop = onStop((episode) => {
    remember(episode);
    redraw();
  });

  api("/api/backends")
    .then((entries) => {
      backends = new Map(entries.map((e) => [e.name, e]));
      if (alive) redraw();
    })
    .catch(() => {});
  panel.connect();
  refreshActive();
  return () => {
    alive = false;
    offActive();
    offStop();
    panel.close();
  };
}
