// Event log: the backend's audit and event log (GET /api/v1/events?since=, and "event"
// frames on the stream) plus what this page itself saw (connection, status changes).

import { get } from "./api.js";

const MAX_ITEMS = 300;
const WARN_KINDS = new Set(["warning", "status"]);

export class EventLog {
  constructor() {
    this.list = document.getElementById("event-log");
    this.since = null;
    this.seen = new Set();
    // Alarms that came while this page was open, newest last, until acknowledged. The
    // history the first poll brings is only listed: it happened before anyone was watching.
    this.primed = false;
    this.unacknowledged = [];
    this.alarm = document.getElementById("alarm-banner");
    document.getElementById("alarm-ack").addEventListener("click", () => this.acknowledge());
    setInterval(() => this.poll(), 1000);
  }

  async poll() {
    let data;
    const q = this.since === null ? "" : `?since=${encodeURIComponent(this.since)}`;
    try { data = await get(`/events${q}`); } catch (e) { return; }
    const items = Array.isArray(data) ? data : data.events || [];
    for (const ev of items) this.add(ev);
    this.primed = true;
  }

  acknowledge() {
    if (!this.unacknowledged.length) return;
    this.local("alarm", `${this.unacknowledged.length} alarm(s) acknowledged`);
    this.unacknowledged = [];
    this.renderAlarm();
  }

  renderAlarm() {
    const n = this.unacknowledged.length;
    this.alarm.hidden = n === 0;
    if (!n) return;
    const last = this.unacknowledged[n - 1];
    this.alarm.querySelector(".alarm-text").textContent =
      `${String(last.utc || "").slice(11, 19)} ${last.message || last.kind}`;
    this.alarm.querySelector(".alarm-more").textContent = n > 1 ? `(+${n - 1} more)` : "";
  }

  /** One backend event: {id, utc, kind, actor, message, data, level}. */
  add(ev) {
    // Only stored events (with an id) are shown: the real-time process's own event frames
    // reach the stream raw too, and come back stored, with an id, a moment later.
    if (typeof ev.id !== "number") return;
    const key = `id:${ev.id}`;
    if (this.seen.has(key)) return;
    this.seen.add(key);
    if (this.since === null || ev.id > this.since) this.since = ev.id;
    this.render(ev.utc || new Date().toISOString(), ev.kind || "event", ev.message || "", ev.actor, ev.level);
    if (ev.level === "alarm" && this.primed) {
      this.unacknowledged.push(ev);
      this.renderAlarm();
    }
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
