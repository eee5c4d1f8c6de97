// The WebSocket /api/v1/stream with reconnection by back-off and a staleness watchdog.
//
// The page is "live" only while the socket is open AND pose frames keep coming: the stream
// runs at 100 Hz, so STALE_AFTER_MS without one means the values on screen are old. The
// watchdog ticks every 100 ms, so the page greys out within 0.5 s of the stream stopping.

const STALE_AFTER_MS = 350;
const BACKOFF_MS = [250, 500, 1000, 2000, 3000];

export class Stream {
  /**
   * @param {object} handlers
   * @param {(msg: object) => void} handlers.onPose     lru.state frame
   * @param {(msg: object) => void} handlers.onStatus   status frame
   * @param {(msg: object) => void} handlers.onEvent    event frame
   * @param {(live: boolean, why: string) => void} handlers.onLive  live/stale transitions
   * @param {(open: boolean) => void} handlers.onSocket  socket open/closed
   */
  constructor(handlers, { channels = "pose,status" } = {}) {
    this.h = handlers;
    this.channels = channels;
    this.ws = null;
    this.attempt = 0;
    this.lastPoseAt = -Infinity;
    this.live = false;
    this.why = "connecting";
    this.frames = 0;
    this._timer = null;
    setInterval(() => this._watch(), 100);
  }

  url() {
    const proto = location.protocol === "https:" ? "wss:" : "ws:";
    return `${proto}//${location.host}/api/v1/stream?channels=${encodeURIComponent(this.channels)}`;
  }

  connect() {
    clearTimeout(this._timer);
    let ws;
    try {
      ws = new WebSocket(this.url());
    } catch (e) {
      this._retry();
      return;
    }
    this.ws = ws;
    ws.onopen = () => {
      this.attempt = 0;
      this.h.onSocket(true);
    };
    ws.onmessage = (ev) => this._message(ev.data);
    ws.onerror = () => { /* onclose follows and retries */ };
    ws.onclose = (ev) => {
      if (this.ws !== ws) return;
      this.ws = null;
      this.h.onSocket(false, ev.code, ev.reason);
      this._setLive(false, "connection lost");
      this._retry();
    };
  }

  _retry() {
    const delay = BACKOFF_MS[Math.min(this.attempt, BACKOFF_MS.length - 1)];
    this.attempt += 1;
    this._timer = setTimeout(() => this.connect(), delay);
  }

  _message(data) {
    let msg;
    try { msg = JSON.parse(data); } catch (e) { return; }
    const kind = classify(msg);
    // Frames are flat objects tagged by "type" (backend/api/stream.py).
    if (kind === "pose") {
      this.lastPoseAt = performance.now();
      this.frames += 1;
      this.h.onPose(msg);
    } else if (kind === "status") {
      this.h.onStatus(msg);
    } else if (kind === "event") {
      this.h.onEvent(msg);
    }
  }

  _watch() {
    // A late tick means this page's main thread was busy: frames may be queued unread, so
    // judge staleness on the next tick instead of raising a false alarm.
    const now = performance.now();
    const late = this._lastWatch !== undefined && now - this._lastWatch > 250;
    this._lastWatch = now;
    const open = this.ws !== null && this.ws.readyState === WebSocket.OPEN;
    if (!open) {
      this._setLive(false, this.attempt > 0 || this.lastPoseAt > -Infinity ? "connection lost" : "connecting");
    } else if (now - this.lastPoseAt > STALE_AFTER_MS && !late) {
      this._setLive(false, "no data from the LRU");
    } else {
      this._setLive(true, "");
    }
  }

  _setLive(live, why) {
    if (live === this.live && why === this.why) return;
    this.live = live;
    this.why = why;
    this.h.onLive(live, why);
  }
}

/** "pose" | "status" | "event" | "other" for a stream frame. */
export function classify(msg) {
  if (!msg || typeof msg !== "object") return "other";
  const t = msg.type || msg.channel || msg.kind;
  if (t === "lru.state" || t === "pose") return "pose";
  if (t === "lru.status" || t === "status") return "status";
  if (t === "lru.event" || t === "event") return "event";
  if ("roll_deg" in msg && "z" in msg) return "pose";
  return "other";
}
