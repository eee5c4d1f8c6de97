// LRU operator console: wires the stream, the status bar, readouts, charts, statistics,
// the 3-D view and the side panels together. No build step: plain ES modules.

import { get, post } from "./api.js";
import { AXES, formatSigned } from "./axes.js";
import { Auth } from "./auth.js";
import { BoxEditor, normaliseBoxes } from "./boxes.js";
import { StripCharts } from "./charts.js";
import { EventLog } from "./events.js";
import { Recordings } from "./recordings.js";
import { MotionStats } from "./stats.js";
import { Stream } from "./stream.js";

const READOUT_MS = 100; // numbers change 10 times a second: readable, not flickering

const log = new EventLog();
const auth = new Auth({ log });
const boxes = new BoxEditor({ auth, log });
const recordings = new Recordings({ auth, log });
const charts = new StripCharts(document.getElementById("charts"));
const stats = new MotionStats();

let latestPose = null;
let latestStatus = null;
let lastReadoutAt = 0;
let lastStatusWord = null;
let viserPort = null;

// ---- palette (remembered) ----
const paletteSel = document.getElementById("palette");
paletteSel.value = document.documentElement.dataset.palette;
paletteSel.addEventListener("change", () => {
  document.documentElement.dataset.palette = paletteSel.value;
  try { localStorage.setItem("lru.palette", paletteSel.value); } catch (e) { /* not remembered */ }
  charts.build();
  boxes.renderCanvas();
});

// ---- tabs ----
for (const btn of document.querySelectorAll(".tabs button")) {
  btn.addEventListener("click", () => {
    for (const b of document.querySelectorAll(".tabs button")) b.classList.toggle("active", b === btn);
    for (const p of document.querySelectorAll(".tab-panel")) p.classList.toggle("active", p.dataset.panel === btn.dataset.tab);
    if (btn.dataset.tab === "boxes") boxes.refreshPoints();
  });
}

// ---- readouts: sign convention on hover, "not measured" where the output says so ----
const readouts = AXES.map((a) => {
  const box = document.querySelector(`.readout[data-axis="${a.id}"]`);
  box.title = a.sign;
  box.setAttribute("data-testid", `readout-box-${a.id}`);
  return { a, box, value: document.getElementById(`readout-${a.id}`), text: null, measured: null };
});

// An axis no sensor measures lately (lru.state `axes[name].measured === false`: heave with no
// horizontal structure in the vertical scan, z/roll/pitch in laser-only mode) carries a coast
// or a default, not a measurement: it reads "not measured", greyed, never a confident number.
function renderReadouts() {
  if (!latestPose) return;
  const axes = latestPose.axes || {};
  for (const r of readouts) {
    const measured = !(axes[r.a.id] && axes[r.a.id].measured === false);
    const v = latestPose[r.a.field];
    const text = measured ? formatSigned(typeof v === "number" ? v * r.a.scale : NaN, r.a.digits) : "not measured";
    if (text !== r.text) { r.value.textContent = text; r.text = text; } // no DOM write when unchanged
    // The axis's own status (the pose's, at best DEGRADED where unmeasured): LOST and
    // INITIALISING numbers are drawn grey, not as a measurement.
    const st = (axes[r.a.id] && axes[r.a.id].status) || latestPose.status || "UNKNOWN";
    if (r.box.dataset.axisStatus !== st) r.box.dataset.axisStatus = st;
    if (measured !== r.measured) {
      r.measured = measured;
      r.box.dataset.measured = String(measured);
      r.box.classList.toggle("unmeasured", !measured);
      r.box.title = measured ? r.a.sign
        : `${r.a.name} is NOT MEASURED: no sensor constrains it lately, so the LRU outputs no value for it.\n${r.a.sign}`;
      if (lastStatusWord !== null) {
        log.local("axes", `${r.a.name} ${measured ? "measured again" : "not measured"}`, measured ? "info" : "warning");
      }
    }
  }
}

// ---- status bar ----
const STATUS_RANK = { OK: 0, INITIALISING: 1, DEGRADED: 2, LOST: 3 };
function worstStatus(...words) {
  const known = words.filter((w) => w in STATUS_RANK);
  if (!known.length) return "UNKNOWN";
  return known.reduce((a, b) => (STATUS_RANK[b] > STATUS_RANK[a] ? b : a));
}
const statusEl = document.getElementById("status");
function renderStatus() {
  const s = latestStatus || {};
  // The worse of the pose's status and the real-time process's (which also weighs the sensors).
  const shown = s.link === "LOST" ? "LOST" : worstStatus((latestPose && latestPose.status), s.status);
  statusEl.dataset.status = shown;
  statusEl.querySelector(".status-word").textContent = shown === "UNKNOWN" ? "—" : shown;
  if (lastStatusWord !== null && lastStatusWord !== shown) {
    log.local("status", `${lastStatusWord} → ${shown}`, shown === "LOST" ? "alarm" : shown === "OK" ? "info" : "warning");
  }
  lastStatusWord = shown;

  const sensors = document.getElementById("sensors");
  const entries = Object.entries(s.sensors || {});
  sensors.innerHTML = "";
  for (const [name, st] of entries) {
    const d = document.createElement("div");
    d.className = "sensor" + (st.down ? " down" : "");
    d.setAttribute("data-testid", `sensor-${name}`);
    const rate = typeof st.rate_hz === "number" ? `${st.rate_hz.toFixed(st.rate_hz < 20 ? 1 : 0)} Hz` : "—";
    const lat = typeof st.latency_p50_ms === "number" ? `${st.latency_p50_ms.toFixed(1)} ms` : "";
    d.title = `${name}: rate ${rate}, latency p50 ${lat || "—"}, p99 ${typeof st.latency_p99_ms === "number" ? st.latency_p99_ms.toFixed(1) + " ms" : "—"}${st.down ? ", DOWN" : ""}`;
    const n = document.createElement("span"); n.className = "sname"; n.textContent = name;
    const v = document.createElement("span"); v.className = "value";
    v.textContent = st.down ? `DOWN ${rate === "—" ? "" : rate}` : `${rate} ${lat}`;
    d.append(n, v);
    sensors.appendChild(d);
  }

  const pts = document.getElementById("points");
  const p = s.points || {};
  pts.innerHTML = Object.entries(p).sort(([a], [b]) => a.localeCompare(b))
    .map(([k, v]) => `<span data-testid="points-${k}" data-kept="${v.kept}" data-dropped="${v.dropped}">${k} ${v.kept} / ${v.dropped}</span>`)
    .join("<br>");

  const gate = document.getElementById("gate-state");
  const on = latestPose && typeof latestPose.output_enabled === "boolean" ? latestPose.output_enabled : s.output_enabled;
  gate.dataset.on = String(!!on);
  gate.textContent = on === undefined ? "—" : on ? "ON" : "OFF";
  const toggle = document.getElementById("gate-toggle");
  toggle.textContent = on ? "disable" : "enable";
  auth.setReason("gate-toggle", !on && shown !== "OK" ? `the output can be enabled only while the status is OK (now ${shown})` : "");

  recordings.setActive(s.recording === undefined ? recordings.active : s.recording);
  renderReplay(s);
  renderBanner();
}

document.getElementById("gate-toggle").addEventListener("click", async () => {
  const on = document.getElementById("gate-state").dataset.on === "true";
  try {
    await post("/output", { enabled: !on });
  } catch (e) {
    log.local("gate", `refused: ${e.message}`, "warning");
  }
});

// ---- replay controls ----
function sourceKind(s) {
  const src = s.source;
  return typeof src === "string" ? src : src && src.kind;
}
function renderReplay(s) {
  const isReplay = sourceKind(s) === "replay";
  document.getElementById("tab-replay").hidden = !isReplay;
  document.getElementById("replay-note").textContent = isReplay ? "" : "The source is not a recording.";
  const why = isReplay ? "" : "replay controls work only when the source is a recording";
  for (const id of ["replay-play", "replay-pause", "replay-speed", "replay-seek"]) auth.setReason(id, why);
  const r = s.replay || (typeof s.source === "object" ? s.source : null) || {};
  const seek = document.getElementById("replay-seek");
  const speedSel = document.getElementById("replay-speed");
  if (typeof r.speed === "number" && document.activeElement !== speedSel &&
      [...speedSel.options].some((o) => Number(o.value) === r.speed)) speedSel.value = String(r.speed);
  if (typeof r.duration_s === "number") seek.max = String(r.duration_s);
  let t = typeof r.t === "number" ? r.t : typeof r.position_s === "number" ? r.position_s : null;
  if (t === null && isReplay && latestPose && typeof latestPose.t === "number") t = latestPose.t;
  if (t !== null && document.activeElement !== seek) seek.value = String(t);
  document.getElementById("replay-time").textContent = t !== null ? `${t.toFixed(1)}${typeof r.duration_s === "number" ? ` / ${r.duration_s.toFixed(0)}` : ""} s${r.paused ? " (paused)" : ""}` : "—";
}
async function replay(action, extra = {}) {
  const msg = document.getElementById("replay-message");
  msg.textContent = "";
  try {
    await post("/replay", { action, ...extra });
  } catch (e) {
    msg.textContent = `refused: ${e.message}`;
    msg.classList.add("error");
  }
}
document.getElementById("replay-play").addEventListener("click", () => replay("play", { speed: Number(document.getElementById("replay-speed").value) }));
document.getElementById("replay-pause").addEventListener("click", () => replay("pause"));
document.getElementById("replay-speed").addEventListener("change", (e) => replay("play", { speed: Number(e.target.value) }));
document.getElementById("replay-seek").addEventListener("change", (e) => replay("seek", { t: Number(e.target.value) }));

// ---- 3-D view ----
// ?scene=0 leaves the 3-D view out (a slow laptop without a GPU, or tests that do not look at it).
const pageParams = new URLSearchParams(location.search);
const sceneWanted = pageParams.get("scene") !== "0";
// viser's client adapts its canvas resolution to its frame rate (on a slow machine it flips
// between two sizes, reallocating the canvas each time). ?scene_dpr=1 (or any ratio) fixes it
// instead, for A/B runs of scripts/bench_browser.py; the default stays viser's own, since no
// run here has shown the fixed one faster.
const sceneDpr = pageParams.get("scene_dpr") || "auto";
function sceneUrl(port) {
  const q = sceneDpr === "auto" ? "" : `?fixedDpr=${encodeURIComponent(sceneDpr)}`;
  return `${location.protocol}//${location.hostname}:${port}/${q}`;
}
// WebGL drawn by the CPU (no GPU, or it is switched off): viser's own notice of it covers a
// third of the small 3-D view and never closes (the scene server removes it), so the page
// says it here, in one corner, once.
function softwareRenderer() {
  const gl = document.createElement("canvas").getContext("webgl2") || document.createElement("canvas").getContext("webgl");
  if (!gl) return null;
  const info = gl.getExtension("WEBGL_debug_renderer_info");
  const renderer = info ? String(gl.getParameter(info.UNMASKED_RENDERER_WEBGL)) : "";
  const lose = gl.getExtension("WEBGL_lose_context");
  if (lose) lose.loseContext(); // not kept: this page draws no WebGL itself
  return /swiftshader|llvmpipe|softpipe|software/i.test(renderer) ? renderer : null;
}
function showSoftwareRenderer() {
  const renderer = softwareRenderer();
  const badge = document.getElementById("scene-software");
  badge.hidden = renderer === null;
  if (renderer !== null) {
    badge.title = `The 3-D view is drawn in software, not on a GPU (${renderer}): it costs CPU and may be slow. ?scene=0 leaves it out.`;
  }
}
async function loadScene() {
  const frame = document.getElementById("scene-frame");
  const note = document.getElementById("scene-note");
  // The landing pick needs a 3-D view to click in.
  const noPick = (why) => auth.setReason("landing-pick", why);
  if (!sceneWanted) {
    note.hidden = false; note.textContent = "3-D view off (?scene=0)";
    noPick("the 3-D view is off on this page (?scene=0): type the point");
    return;
  }
  if (viserPort === null) showSoftwareRenderer();
  try {
    const s = await get("/scene");
    const port = s.viser_port;
    if (!port) {
      note.hidden = false; note.textContent = s.message || "3-D view not running";
      noPick("the 3-D view is not running: type the point");
      return;
    }
    noPick("");
    note.hidden = true;
    if (port !== viserPort) {
      viserPort = port;
      frame.src = sceneUrl(port);
    }
  } catch (e) {
    note.hidden = false;
    note.textContent = `3-D view unavailable: ${e.message}`;
  }
}

// ---- stream ----
const banner = document.getElementById("connection-banner");
function renderBanner() {
  if (banner.hidden) return;
  const why = stream.why || "connection lost";
  const paused = latestStatus && latestStatus.replay && latestStatus.replay.paused;
  const text = why === "no data from the LRU" && paused ? "replay paused: no new data" : why;
  if (banner.textContent !== text) banner.textContent = text;
}
const linkEl = document.getElementById("link");
let wasOpen = false;
const stream = new Stream({
  onPose(state) {
    latestPose = state;
    charts.push(state);
    stats.push(state);
  },
  onStatus(status) {
    latestStatus = status;
    renderStatus();
    if (status.boxes) boxes.setSaved(normaliseBoxes(status.boxes));
  },
  onEvent(ev) {
    log.add(ev);
    // A reference reset (a replay's seek or loop, an operator's re-reference): the motion
    // jumps there, and the charts must not draw a line across it.
    if (ev.kind === "reference") charts.markGap("reference reset");
  },
  onLive(live, why) {
    document.body.classList.toggle("stale", !live);
    if (!live) charts.markGap(); // the next sample starts a new line: a stall is not data
    banner.hidden = live;
    renderBanner();
  },
  onSocket(open, code) {
    if (!open && code === 1008) auth.refresh(); // refused upgrade: an expired login?
    linkEl.dataset.state = open ? "open" : "closed";
    linkEl.querySelector(".link-text").textContent = open ? "backend" : "no backend";
    linkEl.title = open ? "connected to the console backend" : "not connected to the console backend (reconnecting)";
    if (open && !wasOpen) {
      log.local("connection", "connected to the console backend");
      // After a backend restart: viser may have moved, the login may have expired.
      loadScene();
      auth.refresh();
      boxes.load();
      pollStatus();
    } else if (!open && wasOpen) {
      log.local("connection", "connection to the console backend lost", "alarm");
    }
    wasOpen = open;
  },
}, { channels: "pose,status,events" });

async function pollStatus() {
  try {
    latestStatus = await get("/status");
    renderStatus();
  } catch (e) { /* the stream's watchdog shows the loss */ }
}
setInterval(() => { if (stream.ws && !stream.live) pollStatus(); }, 1000);

// ---- statistics table ----
function renderStats() {
  const sum = stats.summary();
  const fmt = (v, d) => (v === null || v === undefined ? "—" : v.toFixed(d));
  const body = document.getElementById("stats-body");
  body.innerHTML = "";
  const axes = (latestPose && latestPose.axes) || {};
  for (const a of AXES) {
    const r = sum[a.key];
    const tr = document.createElement("tr");
    tr.setAttribute("data-testid", `stats-${a.id}`);
    const measured = !(axes[a.id] && axes[a.id].measured === false);
    tr.dataset.measured = String(measured);
    const cells = measured
      ? [`${a.name} (${a.unit})`, fmt(r.fourSigma, a.digits), fmt(r.max1, a.digits), fmt(r.max10, a.digits), fmt(r.max30, a.digits),
        r.period === null ? "—" : `${r.period.toFixed(1)} s`]
      : [`${a.name} (${a.unit})`, "not measured", "", "", "", ""];
    cells.forEach((c, i) => {
      const td = document.createElement("td");
      td.textContent = c;
      if (i === 1 && a.id === "z") td.title = "significant heave Hs = 4σ of heave over the last 10 min";
      tr.appendChild(td);
    });
    body.appendChild(tr);
  }
}
setInterval(renderStats, 2000);
renderStats();

// ---- display loop ----
// Frame times are kept for the performance benchmark (window.__lruFrameTimes).
window.__lruFrameTimes = [];
let lastFrame = null;
function frame(now) {
  if (lastFrame !== null) {
    const ft = window.__lruFrameTimes;
    ft.push(now - lastFrame);
    if (ft.length > 2000) ft.splice(0, ft.length - 2000);
  }
  lastFrame = now;
  if (stream.live) {
    charts.draw();
    if (now - lastReadoutAt >= READOUT_MS) {
      lastReadoutAt = now;
      renderReadouts();
    }
  }
  requestAnimationFrame(frame);
}
requestAnimationFrame(frame);

auth.set(null, null);
stream.connect();
window.__lru = { stream, charts, stats, boxes, recordings, auth, log };
