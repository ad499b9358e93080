// Live episode: one panel module per part of the page (web/js/live/), all rendering from one
// state object (live/state.js). This page builds them, lays them out, and turns what the live
// link, REST and the controls report into state changes and the renders that follow. Controls
// go over REST, so they work while the socket is down.

import { api, control } from "../api.js";
import { goalBanner } from "../goal-banner.js";
import { LiveLink } from "../live-link.js";
import { budgetPanel } from "../live/budget.js";
import { chasePanel } from "../live/chase.js";
import { controlsPanel } from "../live/controls.js";
import { eventLogPanel } from "../live/event-log.js";
import { pageHeader } from "../live/header.js";
import { mapPanel } from "../live/map.js";
import { planPanel } from "../live/plan.js";
import { reasoningPanel } from "../live/reasoning.js";
import { liveState, takeRecordedReply } from "../live/state.js";
import { timelinePanel } from "../live/timeline.js";
import { videoPanel } from "../live/video.js";
import { RobotPanel } from "../robot-panel.js";
import { onStop, setFocusEpisode } from "../shell.js";
import { TERMINAL, h, panel, progressWord, toast } from "../util.js";

const POLL_WHILE_DOWN_MS = 2000;
const TICK_MS = 250; // the countdown and the budget move while a skill runs

export function mount(view, route) {
  const id = route.id;
  const st = liveState(id);
  let alive = true;
  let pollTimer = 0;
  let robots = null;

  const header = pageHeader(st, POLL_WHILE_DOWN_MS / 1000);
  const goal = goalBanner(id);
  const video = videoPanel();
  const timeline = timelinePanel(st);
  const map = mapPanel(st);
  const chase = chasePanel(st);
  const controls = controlsPanel(st, run);
  const plan = planPanel(st);
  const reasoning = reasoningPanel(st);
  const budget = budgetPanel(st);
  const events = eventLogPanel();
  const robotBody = h("div", { class: "body" });
  const views = [map, chase]; // both draw the course and the robot's poses
  const log = events.log;

  view.append(
    header.head,
    header.linkBanner,
    header.robotBanner,
    goal.element,
    header.endBanner,
    h("div", { class: "live-grid" },
      h("div", { class: "main-col" },
        video.element,
        timeline.element,
        h("div", { class: "views p-views" }, map.element, chase.element)),
      h("div", { class: "side" },
        controls.element,
        plan.element,
        reasoning.element,
        budget.element,
        panel("Robot", robotBody, null, "p-robot"),
        events.element),
    ),
  );

  // ------------------------------------------------------------ state → panels
  function setReasoning(step, text, thinking = false) {
    st.reasoning = { step, text, thinking };
    reasoning.render();
  }

  function setBudget(b) {
    if (!b || b.budget_s === undefined) return;
    st.budget = b;
    budget.renderBudget();
  }

  function renderEpisode() {
    const e = st.episode;
    if (!e) return;
    setFocusEpisode(e);
    header.render();
    controls.render();
    setBudget({ skill_seconds: e.skill_seconds, budget_s: e.budget_s, wall_seconds: e.wall_seconds, model_seconds: e.model_seconds, steps: e.step_count });
    if (TERMINAL.has(e.state)) {
      st.current = null;
      timeline.clearCurrent();
      plan.render();
    }
  }

  function addStep(step) {
    st.steps.set(step.index, step);
    timeline.setStep(step);
    if (step.pose_after) map.addPose(step.pose_after);
    map.render();
    budget.renderModelStats();
  }

  // ------------------------------------------------------------ the socket
  function onSnapshot(msg) {
    const e = msg.episode;
    st.episode = e;
    if (!robots) {
      robots = new RobotPanel(robotBody, { only: e.robot || e.backend, id: "live-robot-panel" });
      robots.setMethod(e.method);
    }
    st.steps.clear();
    const trajectory = [];
    for (const s of e.steps || []) {
      st.steps.set(s.index, s);
      timeline.setStep(s);
      if (s.pose_before) trajectory.push(s.pose_before);
      if (s.pose_after) trajectory.push(s.pose_after);
    }
    for (const v of views) v.setTrajectory(trajectory);
    map.render();
    const last = (e.steps || [])[e.steps.length - 1];
    if (last && !st.reply) {
      takeRecordedReply(st, last);
      reasoning.render();
    }
    applyCurrent(msg.current);
    renderEpisode();
    budget.renderModelStats();
    plan.render();
    loadCourse(e);
    chase.poll();
    log(`snapshot: ${e.state}, ${(e.steps || []).length} steps${msg.current ? `, step ${msg.current.step} ${msg.current.phase.replace("_", " ")}` : ""}`);
  }

  /** The step in flight as the service reports it (snapshot or poll): shown at once. */
  function applyCurrent(cur) {
    goal.show(cur?.goal ?? null); // a proposal published before this viewer subscribed
    if (!cur || (st.reply && st.reply.step > cur.step)) return;
    if (cur.reply) {
      st.thinking = null;
      st.reply = { step: cur.step, ...cur.reply };
      setReasoning(cur.step, cur.reply.reasoning || (cur.reply.raw || []).join("\n"));
    } else if (cur.phase === "deciding") {
      st.thinking = { step: cur.step, model: cur.model || cur.method };
      setReasoning(cur.step, `Asking ${cur.model || cur.method}…`, true);
    }
    if (cur.decision) st.decision = { step: cur.step, ...cur.decision };
    const skill = cur.skill && !cur.skill.finished ? cur.skill : null;
    if (skill) {
      st.current = { index: cur.step, skill: skill.skill, magnitude: skill.magnitude, duration: skill.duration, t0: performance.now() - skill.elapsed_s * 1000 };
      timeline.setCurrent(cur.step, skill.skill, skill.magnitude, skill.duration);
    } else if (cur.decision) {
      st.current = { index: cur.step, skill: cur.decision.skill, magnitude: cur.decision.magnitude, duration: 0, t0: 0 };
      timeline.setCurrent(cur.step, cur.decision.skill, cur.decision.magnitude, 0);
    } else {
      timeline.setCurrent(cur.step);
    }
    if (cur.pending && st.episode) st.episode.pending = cur.pending;
  }

  function onEvent(evt) {
    goal.onEvent(evt);
    switch (evt.type) {
      case "episode_state":
        st.episode = { ...st.episode, state: evt.state, end_reason: evt.reason ?? st.episode?.end_reason, success: evt.success };
        if (evt.state === "paused" || evt.state === "running") st.episode.pause_requested = evt.state === "paused";
        log(`state → ${evt.state}${evt.reason ? ` (${evt.reason})` : ""}`);
        if (TERMINAL.has(evt.state)) refresh();
        renderEpisode();
        chase.poll();
        break;
      case "model_request":
        st.thinking = { step: evt.step, model: evt.model || evt.method };
        setReasoning(evt.step, `Asking ${evt.model || evt.method}…`, true);
        plan.render();
        timeline.setCurrent(evt.step);
        break;
      case "model_reply":
        st.thinking = null;
        st.reply = evt;
        setReasoning(evt.step, evt.reasoning || (evt.raw || []).join("\n"), false);
        if (evt.error) log(`step ${evt.step}: model error: ${evt.error}`, true);
        budget.renderModelStats();
        plan.render();
        break;
      case "decision":
        st.thinking = null;
        st.decision = evt;
        st.current = { index: evt.step, skill: evt.skill, magnitude: evt.magnitude, duration: 0, t0: 0 };
        timeline.setCurrent(evt.step, evt.skill, evt.magnitude, 0);
        log(`step ${evt.step}: ${evt.skill ? `${evt.skill} ${evt.magnitude}` : "no motion"} · progress ${progressWord(evt.progress)}${evt.source !== "planner" ? ` · ${evt.source}` : ""}${evt.error ? ` · ${evt.error}` : ""}`, Boolean(evt.error));
        if (st.episode) st.episode.pending = null;
        controls.renderProposal();
        plan.render();
        break;
      case "approval_request":
        if (st.episode) st.episode.pending = { step: evt.step, skill: evt.skill, magnitude: evt.magnitude };
        controls.renderProposal();
        plan.render();
        log(`step ${evt.step}: waiting for the operator (proposal ${evt.skill || "none"} ${evt.magnitude || ""})`);
        break;
      case "skill_started":
        st.current = { index: evt.step, skill: evt.skill, magnitude: evt.magnitude, duration: evt.duration, t0: performance.now() };
        timeline.setCurrent(evt.step, evt.skill, evt.magnitude, evt.duration);
        plan.render();
        break;
      case "skill_finished":
        if (evt.goal_seen) log(`step ${evt.step}: ${evt.skill} ${evt.magnitude} cut short after ${evt.seconds.toFixed(1)} s: the goal detector saw the toy within reach`);
        else if (evt.stopped) log(`step ${evt.step}: skill stopped after ${evt.seconds.toFixed(1)} s`);
        if (evt.goal_reached) log(`step ${evt.step}: goal reached`);
        st.current = null;
        plan.render();
        break;
      case "pose":
        for (const v of views) v.addPose(evt);
        break;
      case "budget":
        setBudget(evt);
        if (st.episode) Object.assign(st.episode, { skill_seconds: evt.skill_seconds, wall_seconds: evt.wall_seconds, model_seconds: evt.model_seconds, step_count: evt.steps });
        break;
      case "step":
        addStep(evt.data);
        if (!st.reply || st.reply.step < evt.data.index) {
          // Joined mid-step (the snapshot holds recorded steps only): the record has the reply.
          takeRecordedReply(st, evt.data);
          reasoning.render();
          plan.render();
        }
        break;
      case "robot_alert":
        header.showRobotAlert(evt);
        log(`robot ${evt.check}: ${evt.message}`, true);
        break;
      case "error":
        log(`${evt.fatal ? "FATAL " : ""}error${evt.step !== null && evt.step !== undefined ? ` (step ${evt.step})` : ""}: ${evt.message}`, true);
        break;
      default:
        break;
    }
  }

  function onFrame(frameHeader, blob) {
    video.push(frameHeader, blob);
    if (frameHeader.pose) chase.addPose(frameHeader.pose);
  }

  function onLinkStatus(state, detail) {
    st.linkState = state;
    header.renderLink(detail);
    if (state === "lost") {
      log(`live link lost: ${detail}`, true);
      startPolling();
    } else if (state === "open") {
      stopPolling();
    } else if (state === "ended") {
      stopPolling();
      refresh();
    }
  }

  // ------------------------------------------------------------ REST
  async function refresh() {
    // Only the steps this page has not seen: the service sends those after step `since`.
    const since = st.steps.size ? Math.max(...st.steps.keys()) : -1;
    try {
      const e = await api(`/api/episodes/${encodeURIComponent(id)}?since=${since}`);
      if (!alive) return;
      st.episode = e;
      for (const s of e.steps || []) addStep(s);
      if (st.linkState !== "open") applyCurrent(e.current);
      renderEpisode();
      plan.render();
      loadCourse(e);
    } catch (exc) {
      if (exc.status === 404) onLinkStatus("gone", exc.message);
    }
  }

  function startPolling() {
    if (pollTimer) return;
    const tick = async () => {
      await refresh();
      if (alive && pollTimer) pollTimer = setTimeout(tick, POLL_WHILE_DOWN_MS);
    };
    pollTimer = setTimeout(tick, 0);
  }

  function stopPolling() {
    clearTimeout(pollTimer);
    pollTimer = 0;
  }

  async function loadCourse(e) {
    if (st.course !== null || !e) return;
    st.course = false;
    if (!e.course) {
      map.setNote("odometry only (no course map)");
      return;
    }
    try {
      const data = await api(`/api/courses/${encodeURIComponent(e.course)}${e.seed !== null && e.seed !== undefined ? `?seed=${e.seed}` : ""}`);
      st.course = data.data;
      for (const v of views) v.setCourse(data.data);
      map.setNote(data.data.title || e.course);
    } catch (exc) {
      map.setNote(`no map: ${exc.message}`);
    }
  }

  // ------------------------------------------------------------ controls
  /** A control's reply (or a stop from the shell) becomes the episode shown. */
  function apply(result) {
    if (!result || !alive || result.id !== id) return;
    const next = { ...st.episode, ...result };
    // A control's reply can be older than the socket's latest state event (the runner moves on
    // while the reply is sent): with the link up, only an ended state from REST overrides it.
    if (st.linkState === "open" && st.episode && !TERMINAL.has(result.state)) next.state = st.episode.state;
    st.episode = next;
    renderEpisode();
  }

  async function run(command, body, label = command) {
    try {
      const result = await control(id, command, body);
      apply(result);
      log(`${label}: ok (${result.state})`);
    } catch (exc) {
      log(`${label} failed: ${exc.message}`, true);
      toast(`${label}: ${exc.message}`, "bad");
    }
  }
  const unStop = onStop(apply);

  // ------------------------------------------------------------ go
  const link = new LiveLink(id, { snapshot: onSnapshot, event: onEvent, frame: onFrame, status: onLinkStatus });
  link.connect();
  const ticker = setInterval(() => {
    if (st.current && st.current.t0) {
      plan.render();
      budget.renderBudget();
    }
  }, TICK_MS);
  window.vlmpc.live = { id, frames: video.stats, link: link.stats, state: st };

  return () => {
    alive = false;
    link.close();
    video.dispose();
    for (const v of views) v.dispose();
    stopPolling();
    clearInterval(ticker);
    controls.dispose();
    unStop();
    if (robots) robots.close();
    delete window.vlmpc.live;
  };
}
