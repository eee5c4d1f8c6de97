// Six strip charts over the last 60 s (vendored uPlot, global `uPlot`).
//
// Samples arrive at 100 Hz and go into ring buffers written twice (at i and i + N), so the
// last `count` samples are always one contiguous subarray: no copy per frame. The charts
// redraw once per animation frame when something new arrived, never per message.

import { AXES } from "./axes.js";

const WINDOW_S = 60;
const CAPACITY = 8192; // > 60 s at 100 Hz, with room for a faster stream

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
            values: (u, splits) => splits.map((v) => (this.lastT === null ? "" : `${Math.round(v - this.lastT)}`)),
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

  /** One lru.state frame (SI + degrees) → display units. */
  push(state) {
    const t = state.t;
    if (typeof t !== "number") return;
    if (this.lastT !== null && t < this.lastT - 1.0) this.clear(); // source restarted or seeked back
    this.t.push(t);
    for (const a of AXES) {
      const v = state[a.field];
      this.series[a.key].push(typeof v === "number" ? v * a.scale : NaN);
    }
    this.lastT = t;
    this.dirty = true;
  }

  clear() {
    this.t.clear();
    for (const r of Object.values(this.series)) r.clear();
    this.lastT = null;
  }

  /** Called from requestAnimationFrame: redraw only when new samples arrived. */
  draw() {
    if (!this.dirty) return false;
    this.dirty = false;
    const xs = this.t.view();
    this.plots.forEach((p, i) => p.setData([xs, this.series[this.boxes[i].axis.key].view()], true));
    return true;
  }
}

function yRange(min, max, minSpan) {
  if (!Number.isFinite(min) || !Number.isFinite(max)) return [-minSpan / 2, minSpan / 2];
  const mid = (min + max) / 2;
  const half = Math.max((max - min) * 0.55, minSpan / 2);
  return [mid - half, mid + half];
}
