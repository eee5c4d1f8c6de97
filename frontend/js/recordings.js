// Recordings: start and stop (with name and note), elapsed time and size of the running
// one, and the list with downloads. One recording at a time; the server names the files.

import { get, post } from "./api.js";

export function formatBytes(n) {
  if (typeof n !== "number" || !Number.isFinite(n)) return "—";
  if (n < 1024) return `${n} B`;
  if (n < 1024 ** 2) return `${(n / 1024).toFixed(1)} kB`;
  if (n < 1024 ** 3) return `${(n / 1024 ** 2).toFixed(1)} MB`;
  return `${(n / 1024 ** 3).toFixed(2)} GB`;
}

export function formatDuration(s) {
  if (typeof s !== "number" || !Number.isFinite(s)) return "—";
  s = Math.max(0, Math.round(s));
  const h = Math.floor(s / 3600), m = Math.floor((s % 3600) / 60), sec = s % 60;
  const mm = String(m).padStart(2, "0"), ss = String(sec).padStart(2, "0");
  return h ? `${h}:${mm}:${ss}` : `${mm}:${ss}`;
}

const field = (r, ...names) => { for (const n of names) if (r[n] !== undefined && r[n] !== null) return r[n]; return null; };

export class Recordings {
  constructor({ auth, log }) {
    this.auth = auth;
    this.log = log;
    this.active = null; // id of the running recording, from /status
    this.items = [];
    this.el = {
      start: document.getElementById("record-start"),
      stop: document.getElementById("record-stop"),
      name: document.getElementById("record-name"),
      note: document.getElementById("record-note"),
      elapsed: document.getElementById("record-elapsed"),
      size: document.getElementById("record-size"),
      list: document.getElementById("recordings-list"),
      message: document.getElementById("record-message"),
    };
    this.el.start.addEventListener("click", () => this.start());
    this.el.stop.addEventListener("click", () => this.stop());
    this.updateReasons();
    setInterval(() => this.refresh(), 2000);
  }

  /** The status frame's `recording` (id or null). */
  setActive(id) {
    const was = this.active;
    this.active = id === undefined ? null : id;
    if (was !== this.active) { this.updateReasons(); this.refresh(); }
  }

  updateReasons() {
    this.auth.setReason("record-start", this.active ? "a recording is already running: stop it first" : "");
    this.auth.setReason("record-stop", this.active ? "" : "no recording is running");
  }

  async start() {
    this.message("");
    const body = {};
    if (this.el.name.value.trim()) body.name = this.el.name.value.trim();
    if (this.el.note.value.trim()) body.note = this.el.note.value.trim();
    try {
      const r = await post("/recordings", body);
      this.setActive(field(r, "id") || "?");
      this.el.note.value = "";
      this.refresh();
    } catch (e) {
      this.message(`not started: ${e.message}`, true);
    }
  }

  async stop() {
    this.message("");
    const id = this.active;
    if (!id) return;
    try {
      await post(`/recordings/${encodeURIComponent(id)}/stop`);
      this.setActive(null);
    } catch (e) {
      this.message(`not stopped: ${e.message}`, true);
    }
    this.refresh();
  }

  message(text, isError = false) {
    this.el.message.textContent = text;
    this.el.message.classList.toggle("error", isError);
  }

  async refresh() {
    let data;
    try { data = await get("/recordings"); } catch (e) { return; }
    this.items = Array.isArray(data) ? data : data.recordings || data.items || [];
    this.render();
  }

  render() {
    const running = this.items.find((r) => r.id === this.active || r.status === "recording");
    if (running) {
      this.el.elapsed.textContent = `● ${formatDuration(field(running, "duration_s", "duration"))}`;
      this.el.size.textContent = formatBytes(field(running, "size_bytes", "size"));
    } else {
      this.el.elapsed.textContent = this.active ? "● recording" : "not recording";
      this.el.size.textContent = "";
    }
    // Rows are rebuilt only when their content changed: a link under the pointer stays put.
    const tb = this.el.list;
    const old = new Map([...tb.children].map((tr) => [tr.dataset.sig, tr]));
    const rows = [];
    for (const r of this.items) {
      const sig = JSON.stringify(r);
      if (old.has(sig)) { rows.push(old.get(sig)); continue; }
      const tr = document.createElement("tr");
      tr.dataset.sig = sig;
      tr.dataset.id = r.id;
      tr.setAttribute("data-testid", `recording-${r.id}`);
      const start = field(r, "start_utc", "started_utc", "start");
      const cells = [
        r.name || r.id,
        start ? String(start).replace("T", " ").replace(/\.\d+/, "").replace("+00:00", "").replace("Z", "") : "—",
        formatDuration(field(r, "duration_s", "duration")),
        formatBytes(field(r, "size_bytes", "size")),
        r.status || "",
      ];
      for (const c of cells) {
        const td = document.createElement("td");
        td.textContent = c;
        tr.appendChild(td);
      }
      const note = field(r, "note");
      if (note) {
        const n = document.createElement("div");
        n.className = "note";
        n.textContent = note;
        tr.firstChild.appendChild(n);
      }
      const td = document.createElement("td");
      if (r.status !== "recording") {
        const a = document.createElement("a");
        a.href = `/api/v1/recordings/${encodeURIComponent(r.id)}/download`;
        a.textContent = "download";
        a.setAttribute("download", "");
        a.setAttribute("data-testid", `recording-download-${r.id}`);
        td.appendChild(a);
      }
      tr.appendChild(td);
      rows.push(tr);
    }
    rows.forEach((tr, i) => { if (tb.children[i] !== tr) tb.insertBefore(tr, tb.children[i] || null); });
    while (tb.children.length > rows.length) tb.lastChild.remove();
  }
}
