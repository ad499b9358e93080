// The robot panel: each backend's health checks (green / amber / red) with their figures, live
// from the robot channel (WS /ws/robots); falls back to GET /api/robots while the socket is down.
// The start page asks it which checks block a start; the live page shows its episode's robot.

import { api, getToken } from "./api.js";
import { h } from "./util.js";

const MAX_BACKOFF_MS = 4000;
const STATUS_WORD = { ok: "ok", warn: "check", fail: "blocked", unknown: "unknown" };
const SOURCE_WORD = {
  episode: "live from the trial",
  probe: "probed (idle command only)",
  starting: "pre-flight running…",
  idle: "not connected",
  ready: "",
  error: "cannot build",
  suspended: "not probed after an e-stop",
};

function fmt(value, digits = 0, unit = "") {
  return value === null || value === undefined || Number.isNaN(value) ? "—" : `${Number(value).toFixed(digits)}${unit}`;
}

function figures(report) {
  const link = report.link;
  const cam = report.camera;
  const out = [];
  if (link) {
    out.push(["battery", `${fmt(link.battery_soc, 0, " %")} · ${fmt(link.battery_voltage, 1, " V")}`]);
    out.push(["roll / pitch", `${fmt(link.roll_deg, 1, "°")} / ${fmt(link.pitch_deg, 1, "°")}`]);
    out.push(["packets", `${fmt(link.command_rate_hz)} Hz out · ${fmt(link.state_rate_hz)} Hz in`]);
    out.push(["state age", fmt(link.state_age === null ? null : link.state_age * 1000, 0, " ms")]);
    out.push(["mode", link.mode_name ?? "—"]);
  }
  if (cam) {
    out.push(["camera", `${fmt(cam.fps, 1, " fps")} · ${cam.width ?? "?"}×${cam.height ?? "?"} · ${cam.depth ? "colour + depth" : cam.depth === false ? "colour only" : "—"}`]);
    out.push(["frame age", fmt(cam.frame_age === null ? null : cam.frame_age * 1000, 0, " ms")]);
  }
  return out;
}

const PILL = { fail: "bad", warn: "warn", ok: "ok" };

/** One robot's card: name, its worst status, where the reading comes from, each check with its
 *  message and, for a physical robot, the link's and camera's figures. `head` (nodes after the
 *  name) and `foot` (nodes under the figures) are what a page adds: the robots page its kind,
 *  trial and STOP. */
export function healthCard(report, { head = null, foot = null } = {}) {
  const status = report.status;
  const source = SOURCE_WORD[report.source] ?? report.source;
  return h("div", { class: `robot-card ${status}`, dataset: { backend: report.name, status } },
    h("div", { class: "robot-head" },
      h("strong", { class: "robot-name" }, report.name),
      head,
      h("span", { class: `pill ${PILL[status] || "muted"}`, dataset: { role: "status" } }, STATUS_WORD[status] || status),
      h("span", { class: "grow" }),
      h("span", { class: "faint" }, source)),
    h("ul", { class: "checks-list" }, report.checks.map((c) =>
      h("li", { class: `check ${c.status}`, dataset: { check: c.name, status: c.status } },
        h("span", { class: `dot ${c.status}`, title: c.status }),
        h("span", { class: "check-name" }, c.name),
        h("span", { class: "check-msg" }, c.message)))),
    report.physical ? h("dl", { class: "figures" }, figures(report).flatMap(([k, v]) => [h("dt", {}, k), h("dd", { class: "num" }, v)])) : null,
    foot,
  );
}

export class RobotPanel {
  /** options: {only: backend name to show (else all), probe, method, onUpdate(reports),
   *  onAlert(alert), decorate(report) -> {head, foot} (what a page adds to each card), id, class} */
  constructor(container, options = {}) {
    this.container = container;
    this.only = options.only || null;
    this.probe = options.probe || null; // the backend to connect to while idle (start page)
    this.method = options.method || null;
    this.onUpdate = options.onUpdate || (() => {});
    this.onAlert = options.onAlert || (() => {});
    this.decorate = options.decorate || (() => ({})); // report -> {head, foot}: a page's own parts
    this.reports = [];
    this.ws = null;
    this.closed = false;
    this.attempt = 0;
    this.timer = 0;
    this.root = h("div", { class: options.class || "robot-panel", id: options.id || "robot-panel" }, h("div", { class: "faint" }, "reading robot health…"));
    container.append(this.root);
  }

  url() {
    const scheme = location.protocol === "https:" ? "wss:" : "ws:";
    const params = new URLSearchParams();
    if (this.method) params.set("method", this.method);
    if (this.probe) params.set("probe", this.probe);
    const query = params.toString();
    return `${scheme}//${location.host}/ws/robots${query ? `?${query}` : ""}`;
  }

  connect() {
    if (this.closed) return;
    const ws = new WebSocket(this.url());
    this.ws = ws;
    ws.onopen = () => {
      this.attempt = 0;
      // probing an idle robot talks to it: the service wants the token for that
      const token = getToken();
      if (this.probe && token) ws.send(JSON.stringify({ type: "auth", token }));
    };
    ws.onmessage = (message) => {
      let msg;
      try {
        msg = JSON.parse(message.data);
      } catch {
        return;
      }
      if (msg.type === "robots") this.update(msg.robots);
      else if (msg.type === "robot_alert") this.onAlert(msg);
    };
    ws.onclose = () => {
      if (ws !== this.ws || this.closed) return;
      this.ws = null;
      this.attempt += 1;
      this.poll();
      const delay = Math.min(MAX_BACKOFF_MS, 250 * 2 ** Math.min(this.attempt - 1, 4));
      this.timer = setTimeout(() => this.connect(), delay);
    };
  }

  async poll() {
    const query = this.method ? `?method=${encodeURIComponent(this.method)}` : "";
    if (!this.probe) return; // GET probes every robot: only a page that probes falls back to it
    try {
      this.update(await api(`/api/robots${query}`));
    } catch {
      /* the socket's reconnect brings it back */
    }
  }

  /** Judge depth for another method (the start page's choice): reconnect with it. */
  setMethod(method) {
    if (method === this.method && (this.ws || this.timer)) return;
    this.method = method;
    this.reconnect();
  }

  setOnly(name) {
    this.only = name;
    this.render();
  }

  /** Ask the service to probe `name` while no trial runs on it (reconnects with it). */
  setProbe(name) {
    if (name === this.probe) return;
    this.probe = name;
    this.reconnect();
  }

  reconnect() {
    if (this.ws) {
      const ws = this.ws;
      this.ws = null;
      ws.close(1000, "options changed");
    }
    clearTimeout(this.timer);
    this.timer = 0;
    this.connect();
  }

  report(name) {
    return this.reports.find((r) => r.name === name) || null;
  }

  /** Why a trial cannot start on `name` now (the pre-flight's red checks); [] when none. */
  blockers(name) {
    const report = this.report(name);
    return report ? report.blockers : [];
  }

  update(reports) {
    this.reports = reports;
    this.render();
    this.onUpdate(reports);
  }

  render() {
    const shown = this.reports.filter((r) => !this.only || r.name === this.only);
    if (!shown.length) return;
    this.root.replaceChildren(...shown.map((r) => this.card(r)));
  }

  card(report) {
    return healthCard(report, this.decorate(report));
  }

  close() {
    this.closed = true;
    clearTimeout(this.timer);
    if (this.ws) {
      const ws = this.ws;
      this.ws = null;
      ws.close(1000, "page closed");
    }
  }
}
