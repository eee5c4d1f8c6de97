"""Sea state from the LRU's own output: Hs = 4σ of heave, Tp from the heave spectrum, max roll
and pitch, over ``assist.sea_window_s`` (default 20 min).

Heave is sampled at ``sea_sample_rate_hz`` (the newest pose at each tick; only poses with
status OK count, so a gap is spliced rather than filled with a held value). While the window
fills, the figures are over what there is, and the shorter standard windows (1, 5 and 10
min) are given as well, each marked with the seconds it really spans.

Tp: Welch's averaged periodogram (:func:`scipy.signal.welch`, Hann, 50 % overlap, linear
detrend) over segments of up to 256 s, i.e. a resolution of 1/256 Hz; the peak bin is refined
by a parabola through the log-PSD of it and its neighbours. Hs: 4·σ of the linearly
detrended heave (a slow tide or a pose drift is not sea).
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np
from scipy.signal import welch

SHORT_WINDOWS_S = (60.0, 300.0, 600.0)
_MIN_TP_SPAN_S = 60.0
_MAX_SEGMENT_S = 256.0


@dataclass(frozen=True)
class SeaState:
    hs_m: float | None
    tp_s: float | None
    max_roll_rad: float | None
    max_pitch_rad: float | None
    window_s: float
    """Seconds the figures really span."""
    target_window_s: float
    filled: bool
    hs_by_window: dict[float, tuple[float, float]]
    """Standard window (s) → (Hs m, seconds spanned) for the shorter windows that have data."""

    def to_json(self) -> dict:
        def deg(v: float | None) -> float | None:
            return None if v is None else float(np.rad2deg(v))

        return {
            "hs_m": self.hs_m,
            "tp_s": self.tp_s,
            "max_roll_deg": deg(self.max_roll_rad),
            "max_pitch_deg": deg(self.max_pitch_rad),
            "window_s": self.window_s,
            "target_window_s": self.target_window_s,
            "filled": self.filled,
            "windows": [
                {"window_s": w, "hs_m": hs, "spanned_s": span}
                for w, (hs, span) in sorted(self.hs_by_window.items())
            ],
        }


def significant_height(heave: np.ndarray) -> float:
    """4σ of the linearly detrended series, m."""
    n = heave.shape[0]
    if n < 4:
        return float("nan")
    x = np.arange(n, dtype=float)
    coef = np.polyfit(x, heave, 1)
    return float(4.0 * np.std(heave - np.polyval(coef, x)))


def peak_period(heave: np.ndarray, rate_hz: float) -> float:
    """Tp, s, from the peak of the Welch PSD (refined on the log-PSD by a parabola)."""
    n = heave.shape[0]
    # Up to 256 s segments, at least two of them once there is enough data to average.
    segment = int(min(_MAX_SEGMENT_S * rate_hz, max(n // 2, min(n, 64))))
    f, psd = welch(heave, fs=rate_hz, nperseg=segment, detrend="linear")
    # Skip the zero and the first bin: a residual trend lives there, not a wave.
    k = int(np.argmax(psd[2:])) + 2
    if 0 < k < len(psd) - 1 and np.all(psd[k - 1 : k + 2] > 0):
        a, b, c = np.log(psd[k - 1 : k + 2])
        denom = a - 2.0 * b + c
        shift = 0.5 * (a - c) / denom if denom < 0 else 0.0
        f_peak = f[k] + np.clip(shift, -0.5, 0.5) * (f[1] - f[0])
    else:
        f_peak = f[k]
    return float(1.0 / f_peak) if f_peak > 0 else float("nan")


class SeaStateEstimator:
    """Collects heave, roll and pitch at a fixed rate and reports the sea state."""

    def __init__(self, window_s: float = 1200.0, rate_hz: float = 4.0) -> None:
        self.window_s = float(window_s)
        self.rate_hz = float(rate_hz)
        size = int(round(window_s * rate_hz))
        self._heave: deque[float] = deque(maxlen=size)
        self._roll: deque[float] = deque(maxlen=size)
        self._pitch: deque[float] = deque(maxlen=size)
        self._next_t = -np.inf

    def add(self, t: float, heave_m: float, roll_rad: float, pitch_rad: float) -> None:
        """One pose (status OK only). Kept when a sample period has passed."""
        if t < self._next_t or not np.isfinite([heave_m, roll_rad, pitch_rad]).all():
            return
        # Advance on the tick grid so a 50 Hz output gives exactly rate_hz samples.
        period = 1.0 / self.rate_hz
        self._next_t = self._next_t + period if self._next_t + period > t else t + period
        self._heave.append(heave_m)
        self._roll.append(roll_rad)
        self._pitch.append(pitch_rad)

    def clear(self) -> None:
        self._heave.clear()
        self._roll.clear()
        self._pitch.clear()
        self._next_t = -np.inf

    @property
    def span_s(self) -> float:
        return len(self._heave) / self.rate_hz

    def estimate(self) -> SeaState:
        heave = np.asarray(self._heave, dtype=float)
        n = heave.shape[0]
        span = n / self.rate_hz
        if n < 4:
            return SeaState(None, None, None, None, span, self.window_s, False, {})
        hs = significant_height(heave)
        tp = peak_period(heave, self.rate_hz) if span >= _MIN_TP_SPAN_S else None
        shorter: dict[float, tuple[float, float]] = {}
        for w in SHORT_WINDOWS_S:
            if w >= self.window_s:
                continue
            m = min(n, int(round(w * self.rate_hz)))
            shorter[w] = (significant_height(heave[-m:]), m / self.rate_hz)
        return SeaState(
            hs_m=hs,
            tp_s=tp,
            max_roll_rad=float(np.max(np.abs(self._roll))),
            max_pitch_rad=float(np.max(np.abs(self._pitch))),
            window_s=span,
            target_window_s=self.window_s,
            filled=span >= self.window_s - 1.0 / self.rate_hz,
            hs_by_window=shorter,
        )
