"""Consistency of each scanner's laser updates, and when a gate lock-out calls for
re-acquisition (issue 11).

Per scanner (``source``) and per measured direction (the pose axis a measurement row mostly
measures: x, y, z, roll, pitch or yaw), the monitor keeps the last ``window_s`` of gated
updates: accepted or not, the NIS per row ``yᵢ² / Sᵢᵢ`` and the innovation ``yᵢ`` itself.
A consistent filter has a mean NIS per row near 1; far above 1 on one scanner's direction
says that direction is mis-modelled (or the state is off in it).

A *lock-out* is when one scanner's updates fail the gate too often (``rejections_in_a_row``
in a row, or a ``rejected_share`` of its updates within ``window_s``) **while its rejected
residuals agree with one another**: per direction, their scatter about a quadratic trend in
time is within ``agreement_sigmas`` of that row's R. Random outliers (a person, a wrong
association) scatter and are left to the gate; residuals that move together say that the
state drifted, not the scanner, and the filter then re-opens the affected states and
re-acquires (:meth:`lru_core.fusion.eskf.Eskf._reacquire`). Each re-acquisition is a
:class:`FusionEvent` with a reason code.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..config.fusion import RecoveryConfig

AXIS_NAMES = ("x", "y", "z", "roll", "pitch", "yaw")

REASON_IN_A_ROW = "rejected_in_a_row"
"""Reason code: ``rejections_in_a_row`` gate rejections in a row from one scanner."""
REASON_SHARE = "rejected_share"
"""Reason code: over ``rejected_share`` of one scanner's updates rejected within the window."""
REASON_COAST = "coast_drift"
"""Reason code: while coasting, the coasted state drifted past the gate (re-localise)."""
REASON_LOST = "lost"
"""Reason code: the status was LOST; the next measurement re-localises."""
REASON_MAP_REBUILT = "map_rebuilt"
"""Reason code: nothing matched one scanner's map for ``association.rebuild_after_s``; it is
rebuilt from that scanner's next scan at the filter's prior."""


@dataclass(frozen=True)
class FusionEvent:
    """Something the filter did on its own that the output should say (a recovery)."""

    t: float
    """Time of the measurement that triggered it, s."""
    kind: str
    """``"recovery"``."""
    reason: str
    """Reason code: :data:`REASON_IN_A_ROW`, :data:`REASON_SHARE`, :data:`REASON_COAST`,
    :data:`REASON_LOST`, :data:`REASON_MAP_REBUILT`."""
    source: str
    """The scanner whose measurements were locked out."""
    message: str
    """One line for the operator."""
    data: dict[str, Any] = field(default_factory=dict)
    """Details: the re-opened states, the rejected counts, per-axis NIS."""

    def as_dict(self) -> dict[str, Any]:
        return {"t": self.t, "kind": self.kind, "reason": self.reason, "source": self.source,
                "message": self.message, "data": dict(self.data)}


@dataclass(frozen=True)
class _Record:
    t: float
    accepted: bool
    axes: tuple[int, ...]
    """Per row, the pose axis it mostly measures."""
    nis_rows: NDArray[np.float64]
    """Per row ``yᵢ² / Sᵢᵢ``."""
    y: NDArray[np.float64]
    r_sigma: NDArray[np.float64]
    """Per row ``√Rᵢᵢ`` of the whole R."""


@dataclass(frozen=True)
class SourceConsistency:
    """One scanner's update statistics over the window."""

    updates: int
    rejected: int
    rejected_in_a_row: int
    mean_nis_per_row: float
    """Mean of ``yᵢ² / Sᵢᵢ`` over every row of every gated update in the window (≈ 1)."""
    per_axis_nis: dict[str, float]
    """The same per measured direction (axis name → mean)."""

    @property
    def rejected_share(self) -> float:
        return self.rejected / self.updates if self.updates else 0.0


def row_axes(H: NDArray[np.float64]) -> tuple[int, ...]:
    """Per row of a pose-space Jacobian (k, 6), the axis with the largest weight (angle rows
    weighted by 10 m, so that a row of ``y + 10 m · yaw`` counts as yaw)."""
    weights = np.abs(np.asarray(H, dtype=float)) * np.array([1.0, 1.0, 1.0, 10.0, 10.0, 10.0])
    return tuple(int(a) for a in np.argmax(weights, axis=1))


class ConsistencyMonitor:
    """Per-scanner windows of gated updates (module docstring)."""

    def __init__(self, cfg: RecoveryConfig) -> None:
        self.cfg = cfg
        self._records: dict[str, deque[_Record]] = {}
        self._in_a_row: dict[str, int] = {}
        self._run: dict[str, list[_Record]] = {}
        self._last_recovery: dict[str, float] = {}

    def reset(self) -> None:
        self._records.clear()
        self._in_a_row.clear()
        self._run.clear()
        self._last_recovery.clear()

    def record(
        self, source: str, t: float, accepted: bool, y: NDArray[np.float64],
        S: NDArray[np.float64], H: NDArray[np.float64], R: NDArray[np.float64],
    ) -> None:
        """One gated update of ``source`` (``H`` in pose space, ``R`` the whole R)."""
        s_diag = np.clip(np.diag(S), 1e-30, None)
        rec = _Record(float(t), bool(accepted), row_axes(H), y * y / s_diag, np.array(y),
                      np.sqrt(np.clip(np.diag(R), 0.0, None)))
        window = self._records.setdefault(source, deque())
        window.append(rec)
        while window and window[0].t < t - self.cfg.window_s:
            window.popleft()
        if accepted:
            self._in_a_row[source] = 0
            self._run[source] = []
        else:
            self._in_a_row[source] = self._in_a_row.get(source, 0) + 1
            run = self._run.setdefault(source, [])
            run.append(rec)
            del run[: max(0, len(run) - 4 * self.cfg.rejections_in_a_row)]

    def lockout(self, source: str, t: float) -> str | None:
        """The reason code if ``source`` is locked out now (module docstring), else None."""
        c = self.cfg
        if not c.enabled or t - self._last_recovery.get(source, -math.inf) < c.hold_off_s:
            return None
        window = self._records.get(source, ())
        reason = None
        if self._in_a_row.get(source, 0) >= c.rejections_in_a_row:
            reason = REASON_IN_A_ROW
        elif len(window) >= c.min_updates_in_window:
            rejected = sum(not r.accepted for r in window)
            if rejected >= c.rejected_share * len(window):
                reason = REASON_SHARE
        if reason is None:
            return None
        rejected_records = (
            self._run.get(source, []) if reason == REASON_IN_A_ROW
            else [r for r in window if not r.accepted]
        )
        return reason if self._agree(rejected_records) else None

    def _agree(self, records: list[_Record]) -> bool:
        """Whether the residuals of ``records`` agree with one another, per direction."""
        if len(records) < 5:
            return False
        by_axis: dict[int, tuple[list[float], list[float], list[float]]] = {}
        for r in records:
            for axis, y, sigma in zip(r.axes, r.y, r.r_sigma):
                ts, ys, ss = by_axis.setdefault(axis, ([], [], []))
                ts.append(r.t)
                ys.append(float(y))
                ss.append(float(sigma))
        checked = 0
        for ts, ys, ss in by_axis.values():
            if len(ts) < 5:
                continue
            t = np.asarray(ts) - ts[0]
            degree = 2 if len(ts) >= 8 else 1
            coeffs = np.polyfit(t, ys, degree)
            scatter = float(np.sqrt(np.mean((np.polyval(coeffs, t) - np.asarray(ys)) ** 2)))
            if scatter > self.cfg.agreement_sigmas * float(np.median(ss)):
                return False
            checked += 1
        return checked > 0

    def inconsistent_axes(self, source: str) -> tuple[int, ...]:
        """The directions whose rejected rows' mean NIS is above 4 (2 σ on average) in the
        current run."""
        records = self._run.get(source) or [r for r in self._records.get(source, ())
                                            if not r.accepted]
        sums: dict[int, list[float]] = {}
        for r in records:
            for axis, nis in zip(r.axes, r.nis_rows):
                sums.setdefault(axis, []).append(float(nis))
        return tuple(sorted(a for a, v in sums.items() if np.mean(v) > 4.0))

    def recovered(self, source: str, t: float) -> None:
        """``source`` re-acquired at ``t``: its run starts over, the hold-off begins."""
        self._last_recovery[source] = float(t)
        self._in_a_row[source] = 0
        self._run[source] = []
        self._records.pop(source, None)

    def in_a_row(self, source: str) -> int:
        return self._in_a_row.get(source, 0)

    def summary(self) -> dict[str, SourceConsistency]:
        """Each scanner's statistics over its current window."""
        out = {}
        for source, window in self._records.items():
            rows: dict[int, list[float]] = {}
            for r in window:
                for axis, nis in zip(r.axes, r.nis_rows):
                    rows.setdefault(axis, []).append(float(nis))
            every = [v for values in rows.values() for v in values]
            out[source] = SourceConsistency(
                updates=len(window),
                rejected=sum(not r.accepted for r in window),
                rejected_in_a_row=self._in_a_row.get(source, 0),
                mean_nis_per_row=float(np.mean(every)) if every else math.nan,
                per_axis_nis={AXIS_NAMES[a]: float(np.mean(v)) for a, v in sorted(rows.items())},
            )
        return out
