"""What every fusion filter offers the orchestrator, plus the parts they share.

The orchestrator builds a filter with :func:`lru_core.fusion.make_filter` and drives it:

1. ``initialise(t, imu_samples, euler=None)`` once, from the first IMU sample(s);
2. ``predict_to(imu)`` for every IMU sample (the filter runs at the IMU rate);
3. ``set_reference(t)`` at the first laser scan (position and yaw are zeroed there), and
   ``anchor_map(scanner, t)`` whenever a scanner's landmark map has just been built;
4. ``update(measurement)`` for every :class:`lru_core.types.PoseMeasurement`;
5. ``pose(t)`` after each IMU sample for the output, ``status`` and ``stats`` for health.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

import numpy as np
from numpy.typing import NDArray

from ..config.fusion import FusionConfig, GateConfig
from ..frames import rpy_to_matrix
from ..types import ImuSample, Mount, Pose, PoseAxis, PoseMeasurement, PoseStatus
from .axes import GRAVITY_AXES, AxisTracker, as_floats
from .consistency import FusionEvent
from .kalman import chi2_threshold, sigma_threshold


@dataclass(frozen=True)
class UpdateReport:
    """What happened to one laser measurement."""

    t: float
    """Measurement time, s."""
    source: str
    """Scanner name."""
    accepted: bool
    """True if the measurement changed the state."""
    reason: str
    """``"ok"``, or why it was rejected: ``"chi2"``, ``"fixed_jump"``, ``"stale"``,
    ``"future"``, ``"no_reference"``, ``"not_initialised"``, ``"no_rows"``, ``"bad_value"``."""
    mahalanobis_sq: float = float("nan")
    """Innovation yᵀ S⁻¹ y (nan when not computed)."""
    threshold: float = float("nan")
    """Mahalanobis² threshold that applied (nan for non-chi² gates)."""
    rows: int = 0
    """Rows of the measurement that were used."""
    y: NDArray[np.float64] | None = None
    """(k,) innovation, m / rad (None when not computed)."""
    S: NDArray[np.float64] | None = None
    """(k, k) innovation covariance the gate used (None when not computed)."""
    event: FusionEvent | None = None
    """The recovery this measurement carried out (re-acquisition after a gate lock-out, or
    re-localisation after a coast), with its reason code; None normally."""


@dataclass
class FilterStats:
    """Running counters of a filter (mutable, owned by the filter; read-only for callers)."""

    imu_samples: int = 0
    """IMU samples integrated."""
    imu_rejected: int = 0
    """IMU samples dropped (dt ≤ 0, non-finite)."""
    imu_gaps: int = 0
    """IMU gaps longer than ``max_imu_gap_s`` coasted over."""
    accepted: dict[str, int] = field(default_factory=dict)
    """Accepted laser updates per source."""
    rejected: dict[str, int] = field(default_factory=dict)
    """Rejected laser updates per source."""
    rejected_by_reason: dict[str, int] = field(default_factory=dict)
    """Rejections per reason (see :attr:`UpdateReport.reason`)."""
    replayed_samples: int = 0
    """IMU steps re-propagated to apply late measurements at their own time."""
    tilt_updates: int = 0
    """Accelerometer tilt updates applied (ESKF option)."""
    euler_updates: int = 0
    """On-chip Euler roll/pitch updates applied (ESKF)."""
    euler_rejected: int = 0
    """On-chip Euler updates refused by their gate (ESKF)."""
    recoveries: dict[str, int] = field(default_factory=dict)
    """Recoveries per reason code (:class:`~.consistency.FusionEvent`)."""

    @property
    def total_accepted(self) -> int:
        return sum(self.accepted.values())

    @property
    def total_rejected(self) -> int:
        return sum(self.rejected.values())

    def count(self, report: UpdateReport) -> None:
        book = self.accepted if report.accepted else self.rejected
        book[report.source] = book.get(report.source, 0) + 1
        if not report.accepted:
            self.rejected_by_reason[report.reason] = (
                self.rejected_by_reason.get(report.reason, 0) + 1
            )


@runtime_checkable
class MotionFilter(Protocol):
    """The interface the orchestrator uses; :class:`~.eskf.Eskf` and
    :class:`~.wiener_kf.ThesisWienerKf` implement it."""

    applies_updates_at_their_time: bool
    """True if an update is applied at the measurement's own time (the filter integrates up
    to it, or rewinds its history); False if at the state time, as the thesis's filter did."""

    def initialise(
        self,
        t: float,
        imu_samples: ImuSample | Sequence[ImuSample],
        euler: NDArray[np.float64] | None = None,
    ) -> None: ...

    def set_reference(self, t: float) -> None: ...

    def anchor_map(
        self, source: str, t: float, prior_pose: NDArray[np.float64] | None = None
    ) -> None:
        """Scanner ``source`` built its landmark map at ``t`` from the prior ``prior_pose``
        (default ``pose(t)``); call before that scanner's first update."""
        ...

    def scan_offset(self, source: str, t: float) -> NDArray[np.float64]:
        """(6,) ``pose(t)`` minus the pose a scan of ``source``'s map is expected to measure
        at ``t`` (x, y, z, roll, pitch, yaw; m, rad): the map's anchor and the scans' bias
        as the filter now estimates them, and the part of a correction the output still
        blends in. Zeros for a filter with neither."""
        ...

    @property
    def t(self) -> float:
        """Time of the filter state (the last IMU sample integrated), s."""
        ...

    def predict_to(self, imu: ImuSample) -> None: ...

    def update(self, measurement: PoseMeasurement) -> UpdateReport: ...

    def pose(self, t: float | None = None) -> Pose: ...

    @property
    def initialised(self) -> bool: ...

    @property
    def status(self) -> PoseStatus: ...

    @property
    def stats(self) -> FilterStats: ...


class ImuFrameAdapter:
    """Turns samples in the IMU frame into specific force and rate at B's origin in B.

    ``f_B = R_BI f_I − ω × (ω × r)`` and ``ω_B = R_BI ω_I`` with ``r`` the IMU position in B.
    The angular-acceleration term ``ω̇ × r`` is ignored (differentiating the gyro is too
    noisy), so keep the IMU near B's origin; with the default rig (IMU at the origin) the
    lever-arm step is skipped entirely.
    """

    def __init__(self, mount: Mount | None) -> None:
        mount = mount or Mount()
        self.R_BI = mount.rotation
        self.lever_arm = np.asarray(mount.position, dtype=float)
        self._identity = bool(np.allclose(self.R_BI, np.eye(3), atol=1e-12))
        self.identity = self._identity
        """True when the IMU is aligned with B (no rotation applied)."""
        self._has_lever = bool(np.any(self.lever_arm != 0.0))

    def body(self, imu: ImuSample) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """``(f_B, ω_B)`` at B's origin: m/s², rad/s."""
        f = np.asarray(imu.accel, dtype=float)
        w = np.asarray(imu.gyro, dtype=float)
        if not self._identity:
            f = self.R_BI @ f
            w = self.R_BI @ w
        if self._has_lever:
            f = f - np.cross(w, np.cross(w, self.lever_arm))
        return f, w

    def body_attitude_from_euler(self, euler: NDArray[np.float64]) -> NDArray[np.float64]:
        """R_WB from on-chip Euler angles (roll, pitch, yaw of the IMU in its world frame)."""
        R_WI = rpy_to_matrix(*np.asarray(euler, dtype=float))
        return R_WI @ self.R_BI.T


def unusable_measurement(
    m: PoseMeasurement, *, initialised: bool, reference_t: float | None
) -> str | None:
    """Why no filter can apply ``m`` at all (an :attr:`UpdateReport.reason`), else None: the
    checks every filter makes before its own (timing) rules."""
    if not initialised:
        return "not_initialised"
    if reference_t is None or m.t < reference_t - 1e-9:
        return "no_reference"
    if m.z.shape[0] == 0:
        return "no_rows"
    if not (np.isfinite(m.z).all() and np.isfinite(m.H).all() and np.isfinite(m.R).all()):
        return "bad_value"
    return None


def translation_rows(measurement: PoseMeasurement) -> dict[int, int]:
    """``{PoseAxis: row}`` for rows that measure exactly one of x, y, z (unit Jacobian row)."""
    out: dict[int, int] = {}
    for row, h in enumerate(measurement.H):
        nz = np.flatnonzero(np.abs(h) > 1e-12)
        if nz.size == 1 and nz[0] <= PoseAxis.Z and abs(h[nz[0]] - 1.0) < 1e-9:
            out[int(nz[0])] = row
    return out


def unit_row(measurement: PoseMeasurement, axis: PoseAxis) -> int | None:
    """Row of ``measurement`` that measures exactly ``axis``, if any."""
    for row, h in enumerate(measurement.H):
        nz = np.flatnonzero(np.abs(h) > 1e-12)
        if nz.size == 1 and nz[0] == axis and abs(h[axis] - 1.0) < 1e-9:
            return row
    return None


class LaserGate:
    """Per-source outlier rejection: chi-square on the innovation, or the thesis 7 cm rule."""

    def __init__(self, cfg: GateConfig, mode: str | None = None) -> None:
        self.cfg = cfg
        self.mode = mode or cfg.mode
        self._last_translation: dict[str, dict[int, float]] = {}
        self._consecutive_rejects: dict[str, int] = {}
        self._thresholds: dict[tuple[str, int], float] = {}

    def threshold(self, source: str, dof: int) -> float:
        """Mahalanobis² threshold for ``dof`` rows from ``source``."""
        key = (source, dof)
        cached = self._thresholds.get(key)
        if cached is not None:
            return cached
        override = self.cfg.per_source.get(source)
        sigma = self.cfg.sigma
        probability = self.cfg.chi2_probability
        if override is not None:
            if override.sigma is not None:
                sigma = override.sigma
            elif override.chi2_probability is not None:
                probability = override.chi2_probability
                sigma = None
        value = sigma_threshold(sigma) if sigma is not None else chi2_threshold(probability, dof)
        self._thresholds[key] = value
        return value

    def chi2_passes(self, source: str, d2: float, dof: int) -> tuple[bool, float]:
        if self.mode != "chi2":
            return True, float("nan")
        threshold = self.threshold(source, dof)
        return bool(d2 <= threshold), threshold

    def fixed_jump_passes(self, measurement: PoseMeasurement) -> bool:
        """Thesis rule: reject if any translation component moved ≥ ``fixed_jump_m`` since
        the source's last accepted result. Call only in mode ``fixed_7cm``; it keeps state."""
        rows = translation_rows(measurement)
        current = {axis: float(measurement.z[row]) for axis, row in rows.items()}
        previous = self._last_translation.get(measurement.source)
        if previous is not None:
            common = [a for a in current if a in previous]
            jump = max((abs(current[a] - previous[a]) for a in common), default=0.0)
            rejects = self._consecutive_rejects.get(measurement.source, 0)
            if jump >= self.cfg.fixed_jump_m and rejects < self.cfg.fixed_max_consecutive_rejects:
                self._consecutive_rejects[measurement.source] = rejects + 1
                return False
        self._consecutive_rejects[measurement.source] = 0
        self._last_translation[measurement.source] = current
        return True


class StatusTracker:
    """INITIALISING → OK → DEGRADED → LOST from update timing and the position σ of the
    measured axes, and which axes are measured (:class:`~.axes.AxisTracker`): an unmeasured
    axis is flagged and DEGRADED on its own instead of taking the whole pose to LOST."""

    def __init__(
        self,
        cfg: FusionConfig,
        ok_position_sigma_m: float | None = None,
        gravity_axes: Iterable[PoseAxis] = GRAVITY_AXES,
        unobservable_axes: Iterable[PoseAxis] = (),
    ) -> None:
        self.cfg = cfg
        self.ok_position_sigma_m = (
            cfg.ok_position_sigma_m if ok_position_sigma_m is None else ok_position_sigma_m
        )
        self.reference_t: float | None = None
        self.last_accept_t: float | None = None
        self.accepted_since_reference = 0
        self.reached_ok = False
        gravity = tuple(gravity_axes)
        self.axes = AxisTracker(
            cfg.axes, gravity, cfg.lost_position_sigma_m, unobservable_axes,
            heading_drift_rad_s=math.radians(cfg.initial_gyro_bias_sigma_deg_s),
            # Without an IMU (no gravity axes) nothing integrates an accelerometer bias.
            heave_drift_m_s2=cfg.initial_accel_bias_sigma_m_s2 if gravity else 0.0,
        )

    def reset_reference(self, t: float) -> None:
        self.reference_t = t
        self.last_accept_t = t
        self.accepted_since_reference = 0
        self.reached_ok = False
        self.axes.reset_reference(t)

    def observe(self, measurement: PoseMeasurement) -> None:
        """An accepted measurement: which axes it measured."""
        self.axes.observe(measurement)

    def measured_position_sigma(self, t: float, sigmas: float | Sequence[float]) -> float:
        """The largest σ among the measured translation axes (``sigmas``: σ of x, y, z, m);
        all three while none is measured. A float is taken as it is."""
        return self._measured_position_sigma(t, sigmas, None)

    def _measured_position_sigma(
        self, t: float, sigmas: float | Sequence[float], unmeasured: frozenset[int] | None
    ) -> float:
        if isinstance(sigmas, (int, float)):
            return float(sigmas)
        values = as_floats(sigmas)
        if len(values) != 3:
            return _max(values)
        if unmeasured is None:
            unmeasured = self.axes.unmeasured(t, values)
        measured = [values[a] for a in range(3) if a not in unmeasured]
        return _max(measured if measured else values)

    def accepted(self, t: float) -> None:
        if self.last_accept_t is None or t > self.last_accept_t:
            self.last_accept_t = t
        self.accepted_since_reference += 1

    def coasting(self, t: float) -> bool:
        """True if no update was accepted for longer than ``degraded_after_s``."""
        if self.last_accept_t is None:
            return False
        return t - self.last_accept_t > self.cfg.degraded_after_s

    def status(self, t: float, position_sigma_m: float | Sequence[float]) -> PoseStatus:
        """``position_sigma_m``: the position σ, or σ of (x, y, z) to judge the measured
        axes only."""
        return self._status(t, position_sigma_m, None)

    def judge(
        self, t: float, position_sigmas: float | Sequence[float]
    ) -> tuple[PoseStatus, frozenset[int]]:
        """:meth:`status` and the unmeasured axes (:meth:`AxisTracker.unmeasured`) at ``t``
        in one go, for an output pose: the axes are worked out once for both. A float
        ``position_sigmas`` (a filter without per-axis σ) judges no σ per axis."""
        per_axis = None if isinstance(position_sigmas, (int, float)) else as_floats(position_sigmas)
        unmeasured = self.axes.unmeasured(
            t, per_axis if per_axis is not None and len(per_axis) == 3 else None
        )
        return self._status(t, position_sigmas, unmeasured), unmeasured

    def _status(
        self,
        t: float,
        position_sigma_m: float | Sequence[float],
        unmeasured: frozenset[int] | None,
    ) -> PoseStatus:
        if self.reference_t is None or self.last_accept_t is None:
            return PoseStatus.INITIALISING
        position_sigma_m = self._measured_position_sigma(t, position_sigma_m, unmeasured)
        since = t - self.last_accept_t
        if since > self.cfg.lost_after_s or position_sigma_m > self.cfg.lost_position_sigma_m:
            return PoseStatus.LOST
        if not self.reached_ok:
            if (
                self.accepted_since_reference >= self.cfg.ok_min_updates
                and position_sigma_m <= self.ok_position_sigma_m
            ):
                self.reached_ok = True
            else:
                return PoseStatus.INITIALISING
        if since > self.cfg.degraded_after_s:
            return PoseStatus.DEGRADED
        return PoseStatus.OK


def _max(values: list[float]) -> float:
    """``max`` that, like numpy's, returns nan when any value is nan."""
    return math.nan if any(v != v for v in values) else max(values)


def deg(value: float) -> float:
    """Degrees (config) to radians, named for readability at the conversion points."""
    return float(np.deg2rad(value))


class FilterBookkeeping:
    """What every filter keeps the same way: initialised flag, counters, state time, the
    reference pose, the status and the counting ``update`` wrapper. A filter sets
    ``_initialised``, ``_stats``, ``_t``, ``_reference_pose`` and ``_tracker``, and implements
    ``_update`` and ``_position_sigma``."""

    _initialised: bool
    _stats: FilterStats
    _t: float
    _reference_pose: Pose | None
    _tracker: StatusTracker

    @property
    def initialised(self) -> bool:
        return self._initialised

    @property
    def stats(self) -> FilterStats:
        return self._stats

    @property
    def t(self) -> float:
        """Time of the current state (the last IMU sample integrated), s."""
        return self._t

    @property
    def reference_pose(self) -> Pose | None:
        """The output at the reference instant (absolute roll/pitch), once set."""
        return self._reference_pose

    @property
    def status(self) -> PoseStatus:
        return self._tracker.status(self._t, self._position_sigmas())

    def unmeasured(self, t: float | None = None) -> frozenset[int]:
        """The :class:`~lru_core.types.PoseAxis` values not measured at ``t`` (default: now)."""
        sigmas = self._position_sigmas()
        return self._tracker.axes.unmeasured(
            self._t if t is None else float(t), sigmas if np.size(sigmas) == 3 else None
        )

    def update(self, measurement: PoseMeasurement) -> UpdateReport:
        """Gate and apply one laser measurement; every report is counted in ``stats``, and
        an accepted one tells the status which axes it measured."""
        report = self._update(measurement)
        self._stats.count(report)
        if report.accepted:
            self._tracker.observe(measurement)
        return report

    def _update(self, measurement: PoseMeasurement) -> UpdateReport:
        raise NotImplementedError

    def _position_sigma(self) -> float:
        raise NotImplementedError

    def _position_sigmas(self) -> float | Sequence[float]:
        """σ of (x, y, z), m, so the status can judge the measured axes only; a filter
        without per-axis σ returns its one position σ."""
        return self._position_sigma()
