// Six strip charts over the last 60 s (vendored uPlot, global `uPlot`).
//
// Samples arrive at 100 Hz and go into ring buffers written twice (at i and i + N), so the
// last `count` samples are always one contiguous subarray: no copy per frame. The charts
// redraw in an animation frame, never per message, and only once the new samples move the
// trace by at least one pixel column (60 s over ~600 px: 0.1 s): a redraw for less draws
// the same pixels, at six charts' cost.
//
// A stall is never drawn as data: a break (NaN in the ring, null for uPlot, whose spanGaps
// is off) goes in wherever the pose time jumps by more than GAP_PERIODS expected periods (a
// forward seek, an LRU that sent nothing), wherever the page itself saw the stream stop (a
// reconnect, a paused replay, a reference reset after a seek or a loop: markGap()), for every
// sample whose pose is INITIALISING or LOST, and for every sample of an axis the output
// flags as not measured.

import { AXES } from "./axes.js";

const WINDOW_S = 60;
const CAPACITY = 8192; // > 60 s at 100 Hz, with room for a faster stream
const GAP_PERIODS = 5; // a jump of more than 5 expected sample periods is a gap, not a line
const NO_MEASUREMENT = new Set(["INITIALISING", "LOST"]); // pose statuses drawn as a gap
const GAP_MIN_S = 0.05; // ... and of at least this (the 100 Hz stream's jitter stays below)

class Ring {
  constructor(n) {
    this.n = n;
    this.buf = new Float64Array(2 * n);
    this.head = 0; // next write index in [0, n)
    this.count = 0;
  }
  push(v) {
    this.buf[this.head] = v;
    this.buf[this.head + this.n] = v;
    this.head = (this.head + 1) % this.n;
    if (this.count < this.n) this.count += 1;
  }
  view() {
    const start = (this.head - this.count + this.n) % this.n;
    return this.buf.subarray(start, start + this.count);
  }
  clear() { this.head = 0; this.count = 0; }
}

function cssVar(name) {
  return getComputedStyle(document.documentElement).getPropertyValue(name).trim();
}

export class StripCharts {
  /** @param {HTMLElement} root */
  constructor(root) {
    this.root = root;
    this.t = new Ring(CAPACITY);
    this.series = Object.fromEntries(AXES.map((a) => [a.key, new Ring(CAPACITY)]));
    this.dirty = false;
    this.lastT = null;
    this.period = null; // running estimate of the sample period, s
    this.gapPending = false;
    this.lastValid = true;
    this.gaps = 0; // breaks put in so far (tests and the benchmark read it)
    this.gapTimes = []; // the last breaks: {t (pose time, s), why}
    this.drawnT = null; // lastT at the last redraw; null: redraw at the next frame
    this.redraws = 0;
    this.plots = [];
    this.boxes = [];
    for (const axis of AXES) {
      const box = document.createElement("div");
      box.className = "chart";
      box.dataset.testid = `chart-${axis.id}`;
      box.setAttribute("data-testid", `chart-${axis.id}`);
      const title = document.createElement("span");
      title.className = "chart-title";
      title.textContent = `${axis.name} (${axis.unit})`;
      box.appendChild(title);
      root.appendChild(box);
      this.boxes.push({ box, axis });
    }
    this.build();
    new ResizeObserver(() => this.resize()).observe(root);
  }

  build() {
    for (const p of this.plots) p.destroy();
    this.plots = [];
    const stroke = cssVar("--chart-line");
    const grid = cssVar("--chart-grid");
    const axisColor = cssVar("--chart-axis");
    for (const { box, axis } of this.boxes) {
      const rect = box.getBoundingClientRect();
      const opts = {
        width: Math.max(100, Math.floor(rect.width)),
        height: Math.max(40, Math.floor(rect.height)),
        legend: { show: false },
        cursor: { show: false },
        select: { show: false },
        pxAlign: 0,
        scales: {
          x: { time: false, range: () => this.xRange() },
          y: { range: (u, min, max) => yRange(min, max, axis.minSpan) },
        },
        axes: [
          {
            stroke: axisColor, grid: { stroke: grid, width: 1 }, ticks: { show: false }, size: 18,
            font: "12px system-ui, sans-serif",
            values: (u, splits) => splits.map((v) => (this.lastT === null ? "" : `${Math.round(v - this.lastT)} s`)),
          },
          {
            stroke: axisColor, grid: { stroke: grid, width: 1 }, ticks: { show: false }, size: 50,
            font: "12px system-ui, sans-serif",
          },
        ],
        series: [{}, { stroke, width: 1.5, points: { show: false } }],
      };
      const data = [this.t.view(), this.series[axis.key].view()];
      this.plots.push(new uPlot(opts, data, box));
    }
  }

  xRange() {
    const hi = this.lastT === null ? 0 : this.lastT;
    return [hi - WINDOW_S, hi];
  }

  resize() {
    this.plots.forEach((p, i) => {
      const r = this.boxes[i].box.getBoundingClientRect();
      p.setSize({ width: Math.max(100, Math.floor(r.width)), height: Math.max(40, Math.floor(r.height)) });
    });
  }

  /** One lru.state frame (SI + degrees) → display units; an axis whose `axes[name].measured`
   * is false is drawn as a gap, not as a confident line. */
  push(state) {
    const t = state.t;
    if (typeof t !== "number") return;
    if (this.lastT !== null && t < this.lastT - 1.0) this.clear(); // source restarted or seeked back
    if (this.lastT !== null) {
      const dt = t - this.lastT;
      const jumped = this.period !== null && dt > Math.max(GAP_MIN_S, GAP_PERIODS * this.period);
      if (this.gapPending || jumped) {
        this.putGap((this.lastT + Math.max(t, this.lastT)) / 2, this.gapPending || "time jump");
      }
      else if (dt > 0) this.period = this.period === null ? dt : 0.95 * this.period + 0.05 * dt;
    }
    this.gapPending = false;
    this.t.push(t);
    // No reference yet (after a start, a seek, a loop) or no valid measurement: nothing to draw.
    const valid = !NO_MEASUREMENT.has(state.status);
    if (!valid && this.lastValid) this.counted(t, state.status);
    this.lastValid = valid;
    const axes = state.axes || {};
    for (const a of AXES) {
      const v = state[a.field];
      const measured = valid && !(axes[a.id] && axes[a.id].measured === false);
      this.series[a.key].push(typeof v === "number" && measured ? v * a.scale : NaN);
    }
    this.lastT = t;
    this.dirty = true;
  }

  /** The stream stopped (socket closed, no frames for a while): the next sample starts a
   * new line. */
  markGap(why = "stall") {
    if (this.lastT !== null && !this.gapPending) this.gapPending = why;
  }

  putGap(t, why) {
    this.t.push(t);
    for (const r of Object.values(this.series)) r.push(NaN);
    this.counted(t, why);
  }

  counted(t, why) {
    this.drawnT = null;
    this.gaps += 1;
    this.gapTimes.push({ t, why });
    if (this.gapTimes.length > 32) this.gapTimes.shift();
  }

  clear() {
    this.t.clear();
    for (const r of Object.values(this.series)) r.clear();
    this.lastT = null;
    this.period = null;
    this.gapPending = false;
    this.drawnT = null;
  }

  /** The data the chart of `axisId` was last given: [x, y] as plain arrays (null = gap). */
  shown(axisId) {
    const i = this.boxes.findIndex((b) => b.axis.id === axisId);
    const d = i < 0 ? null : this.plots[i].data;
    return d ? [Array.from(d[0]), Array.from(d[1])] : null;
  }

  /** Called from requestAnimationFrame: redraw only when the new samples move the trace by
   * a pixel column or more (or after a gap or a clear). Each chart gets a min/max envelope of
   * at most two points per pixel column (6,000 samples over 60 s would be ~15 per column):
   * the same picture, a fraction of the drawing work. */
  draw() {
    if (!this.dirty || !this.plots.length) return false;
    const columns = Math.max(50, Math.floor(this.plots[0].bbox.width / devicePixelRatio));
    if (this.drawnT !== null && this.lastT - this.drawnT < WINDOW_S / columns) return false;
    this.dirty = false;
    this.drawnT = this.lastT;
    this.redraws += 1;
    const xs = this.t.view();
    this.plots.forEach((p, i) => {
      const ys = this.series[this.boxes[i].axis.key].view();
      p.setData(envelope(xs, ys, Math.max(50, Math.floor(p.bbox.width / devicePixelRatio))), true);
    });
    return true;
  }
}

function yRange(min, max, minSpan) {
  if (!Number.isFinite(min) || !Number.isFinite(max)) return [-minSpan / 2, minSpan / 2];
  const mid = (min + max) / 2;
  const half = Math.max((max - min) * 0.55, minSpan / 2);
  return [mid - half, mid + half];
}

/** [x, y] with at most 3·columns points: per column of the 60 s window its first-in-time
 * minimum and maximum and its first gap (a non-finite y, given to uPlot as null), in time
 * order. Short series come back whole, non-finite values as null. Plain arrays: a typed
 * array cannot hold the nulls that break uPlot's line. */
export function envelope(xs, ys, columns) {
  const n = xs.length;
  if (n <= 2 * columns) {
    const oy = new Array(n);
    for (let i = 0; i < n; i++) oy[i] = Number.isFinite(ys[i]) ? ys[i] : null;
    return [xs, oy];
  }
  const hi = xs[n - 1], lo = hi - WINDOW_S, w = (hi - lo) / columns;
  const ox = [], oy = [];
  const emit = (j) => { ox.push(xs[j]); oy.push(Number.isFinite(ys[j]) ? ys[j] : null); };
  let i = 0;
  while (i < n && xs[i] < lo) i++;
  for (let c = 0; c < columns && i < n; c++) {
    const end = lo + (c + 1) * w;
    let iMin = -1, iMax = -1, iGap = -1;
    for (; i < n && (xs[i] < end || c === columns - 1); i++) {
      const v = ys[i];
      if (!Number.isFinite(v)) { if (iGap < 0) iGap = i; continue; }
      if (iMin < 0 || v < ys[iMin]) iMin = i;
      if (iMax < 0 || v > ys[iMax]) iMax = i;
    }
    const a = Math.min(iMin, iMax), b = Math.max(iMin, iMax); // a < 0: no finite sample
    if (iGap >= 0 && (a < 0 || iGap < a)) emit(iGap);
    if (a >= 0) emit(a);
    if (iGap > a && iGap < b && a >= 0) emit(iGap);
    if (b !== a) emit(b);
    if (iGap > b && a >= 0) emit(iGap);
  }
  return [ox, oy];
}
