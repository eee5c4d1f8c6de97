// Motion statistics: significant height (4σ over 10 min; for heave this is the significant
// heave Hs of a stationary sea), maximum amplitude over 1, 10 and 30 min (largest |value| in
// the window, from the reference like the readouts, so longer windows never show less), and
// the dominant period (peak of a Hann-windowed periodogram over the last 5 min, periods
// 2..40 s; none when the peak is a trend at the longest period or does not stand out).
//
// The 100 Hz stream is averaged into 10 Hz bins for a 30 min history (18,000 values per axis).

import { AXES } from "./axes.js";

const BIN_S = 0.1;
const HISTORY = 30 * 60 * 10;

export class MotionStats {
  constructor() {
    this.bins = Object.fromEntries(AXES.map((a) => [a.key, new Float64Array(HISTORY)]));
    this.head = 0;
    this.count = 0;
    this.binT = null;
    this.acc = Object.fromEntries(AXES.map((a) => [a.key, 0]));
    this.accN = 0;
  }

  push(state) {
    const t = state.t;
    if (typeof t !== "number") return;
    if (this.binT === null || t < this.binT - 1.0) { this.reset(); this.binT = t; }
    while (t >= this.binT + BIN_S) {
      this._closeBin();
      this.binT += BIN_S;
      if (t - this.binT > 5.0) this.binT = t; // a gap: do not fill minutes of empty bins
    }
    let ok = true;
    for (const a of AXES) if (typeof state[a.field] !== "number") ok = false;
    if (!ok) return;
    for (const a of AXES) this.acc[a.key] += state[a.field] * a.scale;
    this.accN += 1;
  }

  reset() {
    this.head = 0; this.count = 0; this.accN = 0;
    for (const a of AXES) this.acc[a.key] = 0;
  }

  _closeBin() {
    if (this.accN === 0) return;
    for (const a of AXES) {
      this.bins[a.key][this.head] = this.acc[a.key] / this.accN;
      this.acc[a.key] = 0;
    }
    this.accN = 0;
    this.head = (this.head + 1) % HISTORY;
    if (this.count < HISTORY) this.count += 1;
  }

  /** The last n bins of an axis, oldest first (a copy). */
  last(key, n) {
    n = Math.min(n, this.count);
    const out = new Float64Array(n);
    const src = this.bins[key];
    for (let i = 0; i < n; i++) out[i] = src[(this.head - n + i + HISTORY) % HISTORY];
    return out;
  }

  /** Per axis: {fourSigma, max1, max10, max30, period, spanS}; null where the history is too short. */
  summary() {
    const res = {};
    const spanS = this.count * BIN_S;
    for (const a of AXES) {
      const w10 = this.last(a.key, 6000);
      res[a.key] = {
        spanS,
        fourSigma: w10.length >= 300 ? 4 * std(w10) : null,
        max1: spanS >= 10 ? maxAbs(this.last(a.key, 600)) : null,
        max10: spanS >= 10 ? maxAbs(w10) : null,
        max30: spanS >= 10 ? maxAbs(this.last(a.key, HISTORY)) : null,
        period: spanS >= 60 ? dominantPeriod(this.last(a.key, 3000), BIN_S) : null,
      };
    }
    return res;
  }
}

export function std(xs) {
  const n = xs.length;
  if (n < 2) return 0;
  let m = 0;
  for (let i = 0; i < n; i++) m += xs[i];
  m /= n;
  let s = 0;
  for (let i = 0; i < n; i++) s += (xs[i] - m) ** 2;
  return Math.sqrt(s / (n - 1));
}

export function maxAbs(xs) {
  const n = xs.length;
  if (n === 0) return null;
  let best = 0;
  for (let i = 0; i < n; i++) best = Math.max(best, Math.abs(xs[i]));
  return best;
}

/** Period (s) of the periodogram's peak between 2 and 40 s, or null for a flat signal. */
export function dominantPeriod(xs, dt) {
  // Down-sample to 2 Hz: the periods of interest are >= 2 s.
  const step = Math.max(1, Math.round(0.5 / dt));
  const n = Math.floor(xs.length / step);
  if (n < 32) return null;
  const y = new Float64Array(n);
  for (let i = 0; i < n; i++) {
    let s = 0;
    for (let k = 0; k < step; k++) s += xs[i * step + k];
    y[i] = s / step;
  }
  let mean = 0;
  for (let i = 0; i < n; i++) mean += y[i];
  mean /= n;
  const v = new Float64Array(n); // Hann-windowed, mean removed: once, not per frequency
  for (let i = 0; i < n; i++) v[i] = (y[i] - mean) * (0.5 - 0.5 * Math.cos((2 * Math.PI * i) / (n - 1)));
  const d = step * dt;
  const fMin = 1 / 40, fMax = 1 / 2;
  let bestP = 0, bestF = null, total = 0, bins = 0;
  for (let f = fMin; f <= fMax; f += 1 / (n * d * 2)) {
    // e^{-iφk} by rotation (c, s) ← (c, s)·(cos Δ, sin Δ): two trig calls per frequency
    const dc = Math.cos(2 * Math.PI * f * d), ds = Math.sin(2 * Math.PI * f * d);
    let re = 0, im = 0, c = 1, sn = 0;
    for (let i = 0; i < n; i++) {
      re += v[i] * c;
      im -= v[i] * sn;
      const c2 = c * dc - sn * ds;
      sn = sn * dc + c * ds;
      c = c2;
    }
    const p = re * re + im * im;
    total += p; bins += 1;
    if (p > bestP) { bestP = p; bestF = f; }
  }
  // A peak that does not stand out (noise only) has no dominant period.
  if (bestF === null || bestP < 4 * (total / bins) || bestP === 0) return null;
  if (bestF <= fMin + 1e-12) return null; // a trend, not a period
  return 1 / bestF;
}
