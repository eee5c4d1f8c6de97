// The landing assist panel: the verdict (large), joint bars with limits, amber zones and the
// predicted range, park assist on a bird's-eye view, the sea state, the landing point form.
//
// Data: its own WebSocket /api/v1/stream?channels=landing (lru.landing frames, 10 Hz; the
// backend's solution as GET /api/v1/landing gives it). No frame for STALE_MS greys the panel
// out and says so: an old verdict is never shown as the current one.

import { get, post, put, del } from "./api.js";

const STALE_MS = 1500;
const PICK_POLL_MS = 400;
const BACKOFF_MS = [250, 500, 1000, 2000, 3000];
const JOINTS = ["telescope", "luff", "slew", "roll"];
const el = (id) => document.getElementById(id);

function fmt(v, unit) {
  if (v === null || v === undefined || !Number.isFinite(v)) return "—";
  return unit === "m" ? v.toFixed(2) : v.toFixed(1);
}

function pct(v, lo, hi) {
  return Math.max(0, Math.min(100, (100 * (v - lo)) / (hi - lo)));
}

/** One joint's bar: track = the limits, shaded amber zones inside each end, the predicted
 * range as a band, the required value as a marker, the reported actual as a thin line. */
function drawJoint(node, j) {
  node.dataset.state = j.state;
  node.dataset.rawState = j.raw_state;
  const lo = j.lower, hi = j.upper, zone = j.amber_zone;
  const span = hi - lo;
  // Show a little beyond the limits so a value outside them is still on the bar.
  const a = lo - 0.15 * span, b = hi + 0.15 * span;
  const p = (v) => pct(v, a, b);
  const predLo = j.predicted_low ?? j.value, predHi = j.predicted_high ?? j.value;
  node.innerHTML = `
    <div class="joint-head"><span class="name">${j.name}</span>
      <span class="joint-value">${fmt(j.value, j.unit)} ${j.unit === "m" ? "m" : "°"}</span>
      <span class="joint-margin" title="distance to the nearer limit">margin ${fmt(j.margin, j.unit)}</span></div>
    <div class="bar" title="limits ${fmt(lo, j.unit)} … ${fmt(hi, j.unit)}; amber zone ${fmt(zone, j.unit)} inside each; band: predicted range over the warning horizon">
      <div class="bar-out" style="left:0;width:${p(lo)}%"></div>
      <div class="bar-out" style="left:${p(hi)}%;right:0"></div>
      <div class="bar-amber" style="left:${p(lo)}%;width:${p(lo + zone) - p(lo)}%"></div>
      <div class="bar-amber" style="left:${p(hi - zone)}%;width:${p(hi) - p(hi - zone)}%"></div>
      <div class="bar-predicted" data-testid="joint-${j.name}-predicted" style="left:${p(predLo)}%;width:${Math.max(0.5, p(predHi) - p(predLo))}%"></div>
      <div class="bar-value" data-testid="joint-${j.name}-value" style="left:${p(j.value ?? lo)}%"></div>
      ${j.actual !== null && j.actual !== undefined ? `<div class="bar-actual" style="left:${p(j.actual)}%" title="reported by the gangway: ${fmt(j.actual, j.unit)}"></div>` : ""}
    </div>
    <div class="joint-foot"><span>${fmt(lo, j.unit)}</span><span>predicted ${fmt(predLo, j.unit)} … ${fmt(predHi, j.unit)}</span><span>${fmt(hi, j.unit)}</span></div>`;
}

/** Bird's-eye view in the vessel's frame (bow = B's +x = up): the vessel now, the place to
 * hold (dashed), the arrow from one to the other, the landing point. */
function drawPark(canvas, body) {
  const ctx = canvas.getContext("2d");
  const css = getComputedStyle(document.documentElement);
  const w = canvas.width, h = canvas.height;
  ctx.fillStyle = css.getPropertyValue("--canvas-bg") || "#111";
  ctx.fillRect(0, 0, w, h);
  const park = body.park;
  const point = body.landing_point;
  if (!park || !point) return;
  const fg = css.getPropertyValue("--fg") || "#aaa";
  const accent = css.getPropertyValue("--accent") || "#48f";
  // Vessel frame: x ahead drawn up, y (port) drawn left; 1 px = scale m.
  const scale = Math.min(w, h) / 16;
  const ox = w / 2, oy = h - 30;
  const toPx = (ahead, port) => [ox - port * scale, oy - ahead * scale];
  const hull = (ahead, port, dyaw, dashed) => {
    ctx.save();
    const [x, y] = toPx(ahead, port);
    ctx.translate(x, y);
    ctx.rotate(-dyaw);
    ctx.setLineDash(dashed ? [5, 4] : []);
    ctx.strokeStyle = dashed ? accent : fg;
    ctx.lineWidth = 2;
    ctx.beginPath();  // stern at the origin (the gangway end), bow behind it
    ctx.moveTo(-2.5 * scale, 0);
    ctx.lineTo(2.5 * scale, 0);
    ctx.lineTo(2.5 * scale, 6 * scale);
    ctx.lineTo(0, 9 * scale);
    ctx.lineTo(-2.5 * scale, 6 * scale);
    ctx.closePath();
    ctx.stroke();
    ctx.restore();
  };
  // The vessel faces away from the target (stern to the platform): draw it below its origin.
  ctx.save();
  ctx.translate(0, 0);
  hull(0, 0, 0, false);
  hull(park.surge_m, park.sway_m, (park.yaw_deg * Math.PI) / 180, true);
  ctx.restore();
  // Arrow of the move.
  const [x0, y0] = toPx(0, 0);
  const [x1, y1] = toPx(park.surge_m, park.sway_m);
  ctx.strokeStyle = accent; ctx.fillStyle = accent; ctx.lineWidth = 3; ctx.setLineDash([]);
  ctx.beginPath(); ctx.moveTo(x0, y0); ctx.lineTo(x1, y1); ctx.stroke();
  const ang = Math.atan2(y1 - y0, x1 - x0);
  if (Math.hypot(x1 - x0, y1 - y0) > 4) {
    ctx.beginPath();
    ctx.moveTo(x1, y1);
    ctx.lineTo(x1 - 10 * Math.cos(ang - 0.4), y1 - 10 * Math.sin(ang - 0.4));
    ctx.lineTo(x1 - 10 * Math.cos(ang + 0.4), y1 - 10 * Math.sin(ang + 0.4));
    ctx.closePath(); ctx.fill();
  }
  // The landing point, straight ahead at its horizontal distance.
  const dist = body.horizontal_distance_m ?? 0;
  const [px, py] = toPx(Math.min(dist, 14), 0);
  ctx.fillStyle = "#d040b0";
  ctx.beginPath(); ctx.arc(px, Math.max(8, py), 5, 0, 2 * Math.PI); ctx.fill();
  ctx.fillStyle = fg; ctx.font = "12px sans-serif";
  ctx.fillText(`landing point ${fmt(dist, "m")} m`, Math.min(px + 8, w - 130), Math.max(12, py + 4));
}

function parkText(park) {
  if (!park) return "park assist: waiting for the motion";
  const ahead = park.surge_m, port = park.sway_m, yaw = park.yaw_deg;
  const along = `${Math.abs(ahead).toFixed(2)} m ${ahead >= 0 ? "toward the platform" : "away from it"}`;
  const side = `${Math.abs(port).toFixed(2)} m to ${port >= 0 ? "port" : "starboard"}`;
  const turn = `turn ${Math.abs(yaw).toFixed(1)}° to ${yaw >= 0 ? "port" : "starboard"}`;
  return `hold: ${along}, ${side}, ${turn}; the telescope would be ${fmt(park.distance_parked_m, "m")} m (now ${fmt(park.distance_now_m, "m")} m)`;
}

function seaText(sea) {
  if (!sea || sea.hs_m === null) return "sea state: collecting heave";
  const win = `${Math.round(sea.window_s / 60)} of ${Math.round(sea.target_window_s / 60)} min`;
  const shorter = (sea.windows || []).map((w) => `${Math.round(w.window_s / 60)} min ${fmt(w.hs_m, "m")} m`).join(", ");
  return `Hs ${fmt(sea.hs_m, "m")} m (${win}${sea.filled ? "" : ", filling"}${shorter ? "; " + shorter : ""}) · Tp ${sea.tp_s === null ? "—" : sea.tp_s.toFixed(1) + " s"} · max roll ${fmt(sea.max_roll_deg)}° · max pitch ${fmt(sea.max_pitch_deg)}°`;
}

export class LandingPanel {
  constructor() {
    this.latest = null;
    this.lastAt = -Infinity;
    this.ws = null;
    this.attempt = 0;
    this.history = [];  // (verdict, joint states) transitions, for tests and the operator
    el("landing-set").addEventListener("click", () => this.setPoint());
    el("landing-clear").addEventListener("click", () => this.clearPoint());
    el("landing-pick").addEventListener("click", () => this.togglePick());
    this.pick = null;  // GET /landing/pick, while this page follows an armed pick
    setInterval(() => this.watch(), 250);
    this.connect();
  }

  connect() {
    const proto = location.protocol === "https:" ? "wss:" : "ws:";
    const ws = new WebSocket(`${proto}//${location.host}/api/v1/stream?channels=landing`);
    this.ws = ws;
    ws.onopen = () => { this.attempt = 0; };
    ws.onmessage = (ev) => {
      try { this.show(JSON.parse(ev.data)); } catch (e) { /* a bad frame: skip it */ }
    };
    ws.onclose = () => {
      if (this.ws !== ws) return;
      this.ws = null;
      const delay = BACKOFF_MS[Math.min(this.attempt++, BACKOFF_MS.length - 1)];
      setTimeout(() => this.connect(), delay);
    };
  }

  watch() {
    const stale = performance.now() - this.lastAt > STALE_MS;
    el("landing").classList.toggle("stale", stale);
    if (stale) {
      const v = el("landing-verdict");
      v.dataset.verdict = "";
      v.dataset.state = "unknown";
      v.textContent = this.latest ? "no data from the landing assist" : "—";
    }
  }

  show(body) {
    if (body.type !== "lru.landing") return;
    this.latest = body;
    this.lastAt = performance.now();
    const v = el("landing-verdict");
    v.textContent = body.verdict;
    v.dataset.verdict = body.verdict;
    v.dataset.state = body.state;
    el("landing-reasons").innerHTML = (body.reasons || []).slice(0, 6)
      .map((r) => `<li>${r.replace(/</g, "&lt;")}</li>`).join("");
    const states = {}, raw = {};
    for (const j of body.joints || []) {
      states[j.name] = j.state;
      raw[j.name] = j.raw_state;
      const node = el(`joint-${j.name}`);
      if (node) drawJoint(node, j);
    }
    if (!(body.joints || []).length) {
      for (const name of JOINTS) {
        const node = el(`joint-${name}`);
        node.dataset.state = "unknown";
        node.innerHTML = `<div class="joint-head"><span class="name">${name}</span><span class="joint-value">—</span></div>`;
      }
    }
    // An instant event (status not OK, gate off, no output) is part of the change: a red
    // with one named is allowed without amber first, a red from a drift never is.
    // The key leaves the numbers out: "no pose output for 1.5 s", "… 2.0 s" is one change.
    const instant = body.instant_events || [];
    const key = body.verdict + JSON.stringify(states) + JSON.stringify(raw) +
      JSON.stringify(instant.map((e) => e.replace(/[0-9.]+/g, "#")));
    const last = this.history[this.history.length - 1];
    if (!last || last.key !== key) {
      this.history.push({ key, t: body.t, verdict: body.verdict, states, raw, instant });
      if (this.history.length > 500) this.history.shift();
    }
    const pt = body.point;
    el("landing-point").textContent = pt
      ? `landing point x ${pt.point[0].toFixed(2)}, y ${pt.point[1].toFixed(2)}, z ${pt.point[2].toFixed(2)} m (L)` +
        (pt.landmark ? `, on ${pt.landmark} (snapped ${pt.snap_distance_m.toFixed(2)} m)` : "") +
        (pt.actor ? ` — set by ${pt.actor}` : "")
      : "no landing point: press \"pick in 3-D view\" and click the structure, or type it";
    drawPark(el("park-assist"), body);
    el("park-text").textContent = parkText(body.park);
    el("sea-state").textContent = seaText(body.sea_state);
    const g = body.gangway;
    el("gangway-actual").textContent = g
      ? `gangway ${g.mode}${g.stale ? " (report stale)" : ""}: tip ${fmt(g.tip_distance_m, "m")} m from the point (${fmt(g.tip_along_boom_m, "m")} m along the boom)`
      : "";
  }

  async setPoint() {
    const msg = el("landing-message");
    const x = parseFloat(el("landing-x").value), y = parseFloat(el("landing-y").value),
      z = parseFloat(el("landing-z").value);
    if (![x, y, z].every(Number.isFinite)) {
      msg.textContent = "type x, y and z in metres (L)";
      return;
    }
    try {
      await put("/landing/point", { x, y, z, snap: el("landing-snap").checked });
      msg.textContent = "";
    } catch (e) {
      msg.textContent = e.message;
    }
  }

  /** Arm the 3-D view (its next click sets the point), or cancel an armed pick. */
  async togglePick() {
    const armed = !!(this.pick && this.pick.armed);
    try {
      this.showPick(await post("/landing/pick", { armed: !armed }));
    } catch (e) {
      el("landing-pick-status").textContent = e.message;
      return;
    }
    if (!armed) this.followPick();
  }

  /** Poll the pick's status until it is over (a click, the timeout, a cancel elsewhere). */
  async followPick() {
    if (this.following) return;
    this.following = true;
    try {
      while (this.pick && this.pick.armed) {
        await new Promise((r) => setTimeout(r, PICK_POLL_MS));
        try { this.showPick(await get("/landing/pick")); } catch (e) { /* next time */ }
      }
    } finally {
      this.following = false;
    }
  }

  showPick(status) {
    this.pick = status;
    const node = el("landing-pick-status");
    node.dataset.armed = status.armed ? "true" : "false";
    el("landing-pick").textContent = status.armed ? "cancel pick" : "pick in 3-D view";
    node.textContent = status.armed
      ? `${status.message}… (${Math.ceil(status.remaining_s)} s left)`
      : status.message === "not armed" ? "" : status.message;
  }

  async clearPoint() {
    try {
      await del("/landing/point");
      el("landing-message").textContent = "";
    } catch (e) {
      el("landing-message").textContent = e.message;
    }
  }
}

const panel = new LandingPanel();
window.__lru = Object.assign(window.__lru || {}, { landing: panel });
