// Event log: the backend's audit and event log (GET /api/v1/events?since=, and "event"
// frames on the stream) plus what this page itself saw (connection, status changes).

import { get } from "./api.js";

const MAX_ITEMS = 300;
const WARN_KINDS = new Set(["warning", "gate", "status", "disk"]);

export class EventLog {
  constructor() {
    this.list = document.getElementById("event-log");
    this.since = null;
    this.seen = new Set();
    setInterval(() => this.poll(), 1000);
  }

  async poll() {
    let data;
    const q = this.since === null ? "" : `?since=${encodeURIComponent(this.since)}`;
    try { data = await get(`/events${q}`); } catch (e) { return; }
    const items = Array.isArray(data) ? data : data.events || [];
    for (const ev of items) this.add(ev);
  }

  /** One backend event: {t | id, utc, kind, actor, message, data}. */
  add(ev) {
    // Only stored events (with an id) are shown: the real-time process's own event frames
    // reach the stream raw too, and come back stored, with an id, a moment later.
    if (typeof ev.id !== "number") return;
    const key = `id:${ev.id}`;
    if (this.seen.has(key)) return;
    this.seen.add(key);
    if (this.since === null || ev.id > this.since) this.since = ev.id;
    this.render(ev.utc || new Date().toISOString(), ev.kind || "event", ev.message || "", ev.actor, ev.level);
  }

  /** Something this page saw itself. */
  local(kind, message, level) {
    this.render(new Date().toISOString(), kind, message, "console page", level);
  }

  render(utc, kind, message, actor, level) {
    const li = document.createElement("li");
    li.dataset.kind = kind;
    li.dataset.level = level || (WARN_KINDS.has(kind) ? "warning" : "info");
    const time = document.createElement("span");
    time.className = "ev-time";
    time.textContent = String(utc).slice(11, 19);
    time.title = String(utc);
    const k = document.createElement("span");
    k.className = "ev-kind";
    k.textContent = kind;
    const m = document.createElement("span");
    m.className = "ev-message";
    m.textContent = message;
    li.append(time, k, m);
    if (actor) {
      const a = document.createElement("span");
      a.className = "ev-actor";
      a.textContent = `— ${actor}`;
      li.appendChild(a);
    }
    this.list.prepend(li);
    while (this.list.children.length > MAX_ITEMS) this.list.lastChild.remove();
  }
}
