"""Which output axes the sensors measure: the per-axis half of the status (issue 11).

A laser measurement ``z = H pose + v, v ~ N(0, R)`` carries the information ``Hᵀ R⁻¹ H``
about the six pose axes. An axis is measured by it when that information pins the axis
down on its own: its marginal variance ``[(Hᵀ R⁻¹ H + ε I)⁻¹]_aa`` is below the bound of
``fusion.axes``. The tiny ``ε`` keeps the inverse finite and makes an axis that only
appears in combination with another (a wall seen at an angle gives only ``x cos α + y sin α``)
come out unmeasured, as it must. The scan matcher already drops the directions its fit does
not constrain (:func:`lru_core.scan_matching.measurement_from_fit`), so a vertical scanner
that sees nothing horizontal sends no heave row at all.

Roll and pitch are also measured by gravity whenever the filter integrates an IMU. A
translation axis whose σ has grown past the LOST bound counts as unmeasured however recently
it was measured (a heave no scan ever gave, at the start, grows past it within a second).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence

import numba
import numpy as np
from numpy.typing import NDArray

from ..config.axes import AxesConfig
from ..types import PoseAxis, PoseMeasurement

_EPSILON = 1e-8
"""Information added to every axis before inverting, 1/(m² or rad²): σ ≈ 10 km or rad."""

TRANSLATION_AXES = (PoseAxis.X, PoseAxis.Y, PoseAxis.Z)
GRAVITY_AXES = (PoseAxis.ROLL, PoseAxis.PITCH)


def measured_axes(
    m: PoseMeasurement, max_sigma_m: float, max_sigma_rad: float
) -> tuple[PoseAxis, ...]:
    """The axes ``m`` alone constrains to within the bounds (module docstring)."""
    H = np.ascontiguousarray(m.H, dtype=np.float64)
    R = np.ascontiguousarray(m.R, dtype=np.float64)
    if H.ndim != 2 or H.shape[0] == 0 or H.shape[1] != 6 or R.shape != (H.shape[0],) * 2:
        return ()
    try:
        var = _marginal_variances(H, R)
    except np.linalg.LinAlgError:
        return ()
    bounds = (max_sigma_m**2,) * 3 + (max_sigma_rad**2,) * 3
    return tuple(PoseAxis(a) for a in range(6) if var[a] <= bounds[a])


@numba.njit(cache=True)
def _marginal_variances(H, R):  # pragma: no cover - compiled
    """``diag((Hᵀ R⁻¹ H + ε I)⁻¹)``: one compiled call instead of a handful of numpy ones on
    6×6 matrices, which cost more than the algebra (this runs for every accepted scan)."""
    whitened = np.linalg.solve(R, H)
    info = H.T @ whitened
    sym = 0.5 * (info + info.T) + _EPSILON * np.eye(6)
    return np.diag(np.linalg.inv(sym)).copy()


_AXIS_SETS = tuple(frozenset(a for a in range(6) if mask >> a & 1) for mask in range(64))
"""The frozenset of axes for every 6-bit mask, made once: the status asks at every output."""


def _mask(axes: Iterable[int]) -> int:
    return sum(1 << int(a) for a in set(int(a) for a in axes))


class AxisTracker:
    """When each axis was last measured, and so which ones are unmeasured now.

    Plain floats and bit masks rather than numpy: :meth:`unmeasured` runs for every output
    pose (100 Hz plus every scan), where numpy's per-call cost on six elements was most of the
    status's time. The comparisons are the same IEEE operations, so the flags are too."""

    def __init__(
        self,
        cfg: AxesConfig,
        gravity_axes: Iterable[PoseAxis] = GRAVITY_AXES,
        lost_sigma_m: float = math.inf,
        unobservable_axes: Iterable[PoseAxis] = (),
        heading_drift_rad_s: float = 0.0,
        heave_drift_m_s2: float = 0.0,
    ) -> None:
        self.cfg = cfg
        self.lost_sigma_m = float(lost_sigma_m)
        self.unobservable_axes = frozenset(int(a) for a in unobservable_axes)
        """Axes this filter has no way to measure (laser-only: z, roll, pitch): unmeasured
        from the start, without the grace period after the reference."""
        self.gravity_axes = frozenset(int(a) for a in gravity_axes)
        """Axes an IMU measures for as long as the filter runs (roll and pitch on gravity)."""
        self._max_sigma_rad = math.radians(cfg.measured_sigma_deg)
        self._after_s = float(cfg.unmeasured_after_s)
        self._last = [-math.inf] * 6
        self._last_any = -math.inf
        self._floors = (cfg.measured_sigma_m,) * 3 + (self._max_sigma_rad,) * 3
        lever = float(cfg.heading_lever_m)
        self._drift = (lever * heading_drift_rad_s,) * 2 + (0.0, 0.0, 0.0, heading_drift_rad_s)
        """Per axis, how fast an unmeasured one's floor grows (m/s, rad/s): heading and what
        it moves over the lever; heave, roll and pitch stay on gravity."""
        self._heave_drift = float(heave_drift_m_s2)
        """How an unmeasured heave's floor grows once no laser row has touched it, not even
        as a combination: ½ b t², b the accelerometer-bias prior (m/s²)."""
        self._touched = [-math.inf] * 6
        """When an accepted laser row last had each axis in it (combinations too)."""
        self._always = _mask(self.unobservable_axes)
        self._never = _mask(self.gravity_axes)

    def reset_reference(self, t: float) -> None:
        """From the reference on, every axis has ``unmeasured_after_s`` to be measured."""
        self._last = [float(t)] * 6
        self._touched = [float(t)] * 6

    def observe(self, m: PoseMeasurement) -> None:
        """An accepted laser measurement at ``m.t``."""
        t = float(m.t)
        self._last_any = max(self._last_any, t)
        for a in measured_axes(m, self.cfg.measured_sigma_m, self._max_sigma_rad):
            if t > self._last[a]:
                self._last[a] = t
        touched = np.any(np.abs(np.asarray(m.H, dtype=np.float64)) > 1e-9, axis=0)
        for a in np.flatnonzero(touched[:6]).tolist():
            if t > self._touched[a]:
                self._touched[a] = t

    def widen(self, covariance: NDArray[np.float64], unmeasured: frozenset[int],
              t: float) -> NDArray[np.float64]:
        """``covariance`` (6×6) with the σ of every axis that is unmeasured *while the laser
        measures the others* raised to at least the bound that would have counted it
        measured (``measured_sigma_m`` / ``_deg``).

        Such an axis is held only through a combination: heave from ``z + range · pitch``
        of a surface 8 m away, with the pitch from gravity. Its σ then says millimetres
        while its error is the pitch's times the range (the thesis sled cases: 0.5 cm of
        heave at σ 0.2 cm), and "not measured" must not come with a confident number. In
        a coast (no laser at all) the filter's own growing σ is the honest one for the axes
        the laser measured until it stopped; an axis already unmeasured before keeps the
        bound (its σ must not drop because the other sensors died too). Yaw, x and y drift
        with the heading: their bound grows with the time since they were last measured.
        Heave keeps its bound while a combination holds it; once no laser row has had it in
        it at all (a leg's top the rolling plane misses for seconds), it drifts on the
        accelerometer bias: its bound grows by ½ b t².
        Row and column are scaled together: correlations and positive definiteness stay."""
        if not unmeasured:
            return covariance
        coast_from = self._last_any - self._after_s
        coasting = float(t) - self._last_any > self._after_s
        floors = [0.0] * 6
        for a in unmeasured:
            if coasting and self._last[a] >= coast_from:
                continue
            age = max(float(t) - self._last[a], 0.0) if math.isfinite(self._last[a]) else 0.0
            drift = self._drift[a] * age
            if a == PoseAxis.Z and self._heave_drift > 0.0:
                held = self._touched[a]  # a measured axis is touched too
                untouched = max(float(t) - held, 0.0) if math.isfinite(held) else 0.0
                drift = 0.5 * self._heave_drift * untouched * untouched
            floors[a] = self._floors[a] * self._floors[a] + drift * drift
        return raise_variances(covariance, floors)

    def unmeasured(
        self, t: float, position_sigmas: Sequence[float] | None = None
    ) -> frozenset[int]:
        """The :class:`PoseAxis` values not measured within ``unmeasured_after_s`` of ``t``,
        and the translation axes whose σ (``position_sigmas``, x, y, z, m) is beyond the LOST
        bound."""
        t = float(t)
        after = self._after_s
        last = self._last
        mask = self._always
        for a in range(6):
            if t - last[a] > after:
                mask |= 1 << a
        if position_sigmas is not None:
            lost = self.lost_sigma_m
            for a, sigma in enumerate(as_floats(position_sigmas)[: len(TRANSLATION_AXES)]):
                if sigma > lost:
                    mask |= 1 << a
        return _AXIS_SETS[mask & ~self._never & 63]


def raise_variances(
    covariance: NDArray[np.float64], floors: Sequence[float]
) -> NDArray[np.float64]:
    """``covariance`` (6×6) with every diagonal element raised to at least ``floors`` (6,),
    row and column scaled together so that the correlations and positive definiteness stay;
    ``covariance`` itself when nothing is raised. Plain floats and a copy only when needed:
    this runs on every output."""
    raised = None
    for a in range(6):
        floor = float(floors[a])
        variance = float(covariance[a, a])
        if variance >= floor:
            continue
        if raised is None:
            raised = covariance.copy()
        if variance > 0.0:
            scale = math.sqrt(floor / variance)
            raised[a, :] *= scale  # (a, a) gets scale², the cross terms scale
            raised[:, a] *= scale
        else:
            raised[a, a] = floor
    return covariance if raised is None else raised


def as_floats(values: Sequence[float]) -> list[float]:
    """``values`` as a list of Python floats (an array's ``tolist`` is the cheap way)."""
    if isinstance(values, np.ndarray):
        return values.ravel().tolist()
    return [float(v) for v in values]
