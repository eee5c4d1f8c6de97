"""Each joint's expected extreme over the next ``warn_s``, from the recent motion.

Two predictors, chosen by ``assist.predictor``:

* ``envelope``: the lowest and highest value of the last ``envelope_window_s`` (a few wave
  periods), taken as the range the next ``warn_s`` will cover;
* ``envelope_trend``: a straight line fitted to the same window carries the slow part (a
  drift) ``warn_s`` ahead, and the wave envelope (the extremes of the residual about that
  line) is added on both sides. For a steady sea it equals the envelope up to the fit's
  slope noise; for a drift it warns ``warn_s`` earlier.

``scripts/bench_assist_prediction.py`` measures both on the assist scenarios and the
JONSWAP sea: how often the true extreme over the next ``warn_s`` falls outside the predicted
range, by how much the range overstates, and the amber lead before red.

:class:`PoseHistory` keeps the vessel poses (not the joints) so that a new landing point gets
a full prediction at once: the joints of the whole window are recomputed from the poses.
"""

from __future__ import annotations

from collections import deque

import numpy as np
from numpy.typing import NDArray

PREDICTORS = ("envelope", "envelope_trend")


def predict_extremes(
    t: NDArray[np.float64],
    values: NDArray[np.float64],
    t_now: float,
    horizon_s: float,
    method: str = "envelope_trend",
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Expected (low, high) of each column of ``values`` (N, J) over [t_now, t_now + horizon].

    ``t`` (N,) are the sample times of the recent window (the newest last).
    """
    values = np.atleast_2d(np.asarray(values, dtype=float))
    if method not in PREDICTORS:
        raise ValueError(f"unknown predictor {method!r}; use one of {PREDICTORS}")
    if method == "envelope" or values.shape[0] < 3:
        return values.min(axis=0), values.max(axis=0)
    tau = np.asarray(t, dtype=float) - t_now
    design = np.stack([np.ones_like(tau), tau], axis=1)
    # Least squares q ≈ a + b·τ per joint (τ = 0 now): a = the level now, b = the drift rate.
    coef, *_ = np.linalg.lstsq(design, values, rcond=None)
    level_now, slope = coef[0], coef[1]
    residual = values - design @ coef
    level_end = level_now + slope * horizon_s
    low = np.minimum(level_now, level_end) + residual.min(axis=0)
    high = np.maximum(level_now, level_end) + residual.max(axis=0)
    return low, high


class PoseHistory:
    """Vessel poses (t, x, y, z, roll, pitch, yaw) at a fixed rate over a sliding window."""

    def __init__(self, window_s: float, rate_hz: float) -> None:
        self.window_s = float(window_s)
        self.period_s = 1.0 / float(rate_hz)
        self._rows: deque[NDArray[np.float64]] = deque(maxlen=int(window_s * rate_hz) + 2)
        self._next_t = -np.inf

    def add(self, t: float, position: NDArray[np.float64], rpy: NDArray[np.float64]) -> bool:
        """Keep the pose if a history period has passed since the last kept one."""
        if t < self._next_t:
            return False
        self._rows.append(np.concatenate([[t], position, rpy]))
        self._next_t = t + self.period_s
        return True

    def clear(self) -> None:
        self._rows.clear()
        self._next_t = -np.inf

    def __len__(self) -> int:
        return len(self._rows)

    @property
    def span_s(self) -> float:
        """Seconds between the oldest and the newest kept pose."""
        return float(self._rows[-1][0] - self._rows[0][0]) if len(self._rows) > 1 else 0.0

    def arrays(self) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """(t (N,), position (N, 3), rpy (N, 3)) of the window."""
        if not self._rows:
            return np.zeros(0), np.zeros((0, 3)), np.zeros((0, 3))
        data = np.asarray(self._rows)
        data = data[data[:, 0] >= data[-1, 0] - self.window_s]
        return data[:, 0], data[:, 1:4], data[:, 4:7]
