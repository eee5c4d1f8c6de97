"""Which output axes the sensors measure: the per-axis half of the status (issue 11).

A laser measurement ``z = H pose + v, v ~ N(0, R)`` carries the information ``Hᵀ R⁻¹ H``
about the six pose axes. An axis is measured by it when that information pins the axis
down on its own: its marginal variance ``[(Hᵀ R⁻¹ H + ε I)⁻¹]_aa`` is below the bound of
``fusion.axes``. The tiny ``ε`` keeps the inverse finite and makes an axis that only
appears in combination with another (a wall seen at an angle gives only ``x cos α + y sin α``)
come out unmeasured, as it must. The scan matcher already drops the directions its fit does
not constrain (:func:`lru_core.scan_matching.measurement_from_fit`), so a vertical scanner
that sees nothing horizontal sends no heave row at all.

Roll and pitch are also measured by gravity whenever the filter integrates an IMU. So a
translation axis that a measurement holds only together with them (heave from
``z + range · pitch`` of a slab) is measured too when, with roll and pitch known to
``axes.gravity_sigma_deg`` and the laser-measured axes to their bound, its marginal σ is
within the bound; that σ is then its output σ's floor. Not from the tops of vertical members
alone (:attr:`~lru_core.types.PoseMeasurement.member_ends_only`): their error is a
quantisation the filter cannot average away. A translation axis whose σ has grown past the
LOST bound counts as unmeasured however recently it was measured (a heave no scan ever gave,
at the start, grows past it within a second).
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
    m: PoseMeasurement, max_sigma_m: float, max_sigma_rad: float,
    prior_information: Sequence[float] | None = None,
) -> tuple[PoseAxis, ...]:
    """The axes ``m`` alone constrains to within the bounds (module docstring), or with
    ``prior_information`` (6,) (1/σ² per axis, e.g. roll and pitch from gravity) added."""
    var = marginal_variances(m, prior_information)
    if var is None:
        return ()
    bounds = (max_sigma_m**2,) * 3 + (max_sigma_rad**2,) * 3
    return tuple(PoseAxis(a) for a in range(6) if var[a] <= bounds[a])


def marginal_variances(
    m: PoseMeasurement, prior_information: Sequence[float] | None = None
) -> NDArray[np.float64] | None:
    """``diag((Hᵀ R⁻¹ H + diag(prior) + ε I)⁻¹)`` (6,) of ``m``; None for a malformed one."""
    H = np.ascontiguousarray(m.H, dtype=np.float64)
    R = np.ascontiguousarray(m.R, dtype=np.float64)
    if H.ndim != 2 or H.shape[0] == 0 or H.shape[1] != 6 or R.shape != (H.shape[0],) * 2:
        return None
    prior = np.zeros(6) if prior_information is None else np.asarray(
        prior_information, dtype=np.float64)
    try:
        return _marginal_variances(H, R, prior)
    except np.linalg.LinAlgError:
        return None


@numba.njit(cache=True)
def _marginal_variances(H, R, prior):  # pragma: no cover - compiled
    """``diag((Hᵀ R⁻¹ H + diag(prior) + ε I)⁻¹)``: one compiled call instead of a handful of
    numpy ones on 6×6 matrices, which cost more than the algebra (this runs for every
    accepted scan)."""
    whitened = np.linalg.solve(R, H)
    info = H.T @ whitened
    sym = 0.5 * (info + info.T) + _EPSILON * np.eye(6) + np.diag(prior)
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
        gravity_sigma = cfg.gravity_sigma_deg
        self._gravity_prior: list[float] | None = None
        """Information (1/rad²) gravity gives roll and pitch, for the axes a measurement
        holds only in combination with them (``axes.gravity_sigma_deg``); None: none."""
        if gravity_sigma is not None and self.gravity_axes:
            information = 1.0 / math.radians(gravity_sigma) ** 2
            self._gravity_prior = [information if a in self.gravity_axes else 0.0
                                   for a in range(6)]
        self._held_variance = [0.0] * 6
        """Per translation axis, the variance of the last measurement that held it only
        through a combination (0: the last one measured it on its own): the output σ's
        floor while it is measured that way."""

    def reset_reference(self, t: float) -> None:
        """From the reference on, every axis has ``unmeasured_after_s`` to be measured."""
        self._last = [float(t)] * 6
        self._touched = [float(t)] * 6
        self._held_variance = [0.0] * 6

    def observe(self, m: PoseMeasurement) -> None:
        """An accepted laser measurement at ``m.t``."""
        t = float(m.t)
        self._last_any = max(self._last_any, t)
        alone = measured_axes(m, self.cfg.measured_sigma_m, self._max_sigma_rad)
        for a in alone:
            if t > self._last[a]:
                self._last[a] = t
                self._held_variance[a] = 0.0
        touched = np.flatnonzero(
            np.any(np.abs(np.asarray(m.H, dtype=np.float64)) > 1e-9, axis=0)[:6]).tolist()
        for a in touched:
            if t > self._touched[a]:
                self._touched[a] = t
        # Only a translation the rows have in them, and not measured on its own, can be
        # held through a combination (the horizontal scanner's rows have no z at all).
        candidates = [a for a in TRANSLATION_AXES if a in touched and a not in alone]
        if candidates and self._gravity_prior is not None and not m.member_ends_only:
            self._observe_held(m, t, candidates)

    def _observe_held(self, m: PoseMeasurement, t: float, candidates: list[PoseAxis]) -> None:
        """The ``candidates`` (translation axes) ``m`` pins down only with what else is
        known: roll and pitch from gravity (``axes.gravity_sigma_deg``), and the axes the
        laser measures on their own now, each to its bound (a slab 8 m ahead reads
        z − 8 pitch + 0.005 x, with x from the horizontal scanner). Those are measured,
        with that variance as their σ floor."""
        assert self._gravity_prior is not None
        bound = self.cfg.measured_sigma_m ** 2
        known = list(self._gravity_prior)
        for b in range(6):
            if known[b] == 0.0 and t - self._last[b] <= self._after_s:
                known[b] = 1.0 / (self._floors[b] * self._floors[b])
        for a in candidates:
            prior = known.copy()
            prior[a] = 0.0  # the axis itself must come from this measurement
            var = marginal_variances(m, prior)
            if var is not None and var[a] <= bound:
                if t > self._last[a]:
                    self._last[a] = t
                self._held_variance[a] = float(var[a])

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
        A translation axis measured only through a combination with gravity's roll and
        pitch (``axes.gravity_sigma_deg``) is not unmeasured; its σ is at least that of the
        measurement that held it.
        Row and column are scaled together: correlations and positive definiteness stay."""
        held = self._held_variance
        if not unmeasured and held[0] == held[1] == held[2] == 0.0:
            return covariance
        coast_from = self._last_any - self._after_s
        coasting = float(t) - self._last_any > self._after_s
        floors = [held[0], held[1], held[2], 0.0, 0.0, 0.0]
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
