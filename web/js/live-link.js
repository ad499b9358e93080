// One episode's WebSocket: snapshot, then JSON events; a `frame` event is followed by one binary
// JPEG message. Reconnects with back-off when the link drops (a new snapshot fills the gap) and
// stops for good when the server closes normally (the episode ended) or the episode is unknown.

const CLOSE_NORMAL = 1000;
const CLOSE_UNKNOWN = 4404;
const MAX_BACKOFF_MS = 4000;

export class LiveLink {
  /**
   * handlers: snapshot(msg), event(evt), frame(header, blob), status(state, detail)
   * where state is "connecting" | "open" | "lost" | "ended" | "gone".
   */
  constructor(episodeId, handlers) {
    this.id = episodeId;
    this.handlers = handlers;
    this.ws = null;
    this.closed = false;
    this.attempt = 0;
    this.header = null;
    this.seq = 0;
    this.timer = null;
    this.stats = { messages: 0, frames: 0, reconnects: 0 };
  }

  url() {
    const scheme = location.protocol === "https:" ? "wss:" : "ws:";
    return `${scheme}//${location.host}/ws/episodes/${encodeURIComponent(this.id)}`;
  }

  connect() {
    if (this.closed) return;
    this.handlers.status(this.attempt ? "lost" : "connecting", this.attempt ? "reconnecting…" : "");
    const ws = new WebSocket(this.url());
    ws.binaryType = "blob";
    this.ws = ws;
    ws.onopen = () => {
      this.attempt = 0;
    };
    ws.onmessage = (message) => this.receive(message.data);
    ws.onclose = (event) => this.closedBy(ws, event);
  }

  receive(data) {
    this.stats.messages += 1;
    if (typeof data !== "string") {
      const header = this.header;
      this.header = null;
      if (header) {
        this.stats.frames += 1;
        this.handlers.frame(header, data);
      }
      return;
    }
    let msg;
    try {
      msg = JSON.parse(data);
    } catch {
      return;
    }
    if (msg.type === "snapshot") {
      this.seq = msg.seq || 0;
      this.handlers.status("open", "");
      this.handlers.snapshot(msg);
      return;
    }
    if (typeof msg.seq === "number") {
      if (msg.seq <= this.seq) return; // already in the snapshot
      this.seq = msg.seq;
    }
    if (msg.type === "frame") {
      this.header = msg;
      return;
    }
    this.handlers.event(msg);
  }

  closedBy(ws, event) {
    if (ws !== this.ws) return;
    this.ws = null;
    this.header = null;
    if (this.closed) return;
    if (event.code === CLOSE_NORMAL) {
      this.closed = true;
      this.handlers.status("ended", event.reason || "episode ended");
      return;
    }
    if (event.code === CLOSE_UNKNOWN) {
      this.closed = true;
      this.handlers.status("gone", event.reason || "unknown episode");
      return;
    }
    this.attempt += 1;
    this.stats.reconnects += 1;
    const delay = Math.min(MAX_BACKOFF_MS, 250 * 2 ** Math.min(this.attempt - 1, 4));
    this.handlers.status("lost", `link lost (${event.code || "network"}); retrying in ${(delay / 1000).toFixed(1)} s`);
    this.timer = setTimeout(() => this.connect(), delay);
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
