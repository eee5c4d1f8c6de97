"""Laser-only filter: the thesis's single-LRF case, for recordings and rigs without an IMU.

A horizontal scanner alone measures x, y and yaw. Between its scans a linear Kalman filter
(:class:`filterpy.kalman.KalmanFilter`) carries them with a constant-velocity model driven
by white acceleration; z, roll and pitch, which nothing measures, are random walks that
stay at 0 while their σ grows, and the status marks them unmeasured
(:class:`~.axes.AxisTracker` with no gravity axes). State :class:`~.state.LaserOnlyIdx`::

    x = [x, ẋ, y, ẏ, ψ, ψ̇, z, φ, θ]
    F = blockdiag([[1, dt], [0, 1]] × 3, I₃)
    Q = blockdiag(q_a Q_c(dt) × 2, q_ψ Q_c(dt), q_z dt, q_φ dt, q_φ dt),
        Q_c(dt) = [[dt³/3, dt²/2], [dt²/2, dt]]   (continuous white acceleration)
    z = H_pose T x + v,  v ~ N(0, R)            (T picks the pose components of x)

The update is filterpy's (Joseph form), gated with the same chi-square gate as the ESKF;
the innovation's angle rows are wrapped first. Measurements are applied at their own time
when it is not before the state's (the scans arrive in order); an older one is stale.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from filterpy.common import Q_continuous_white_noise
from filterpy.kalman import KalmanFilter
from numpy.typing import NDArray

from ..config.fusion import FusionConfig
from ..frames import wrap_angle
from ..types import ImuSample, Pose, PoseAxis, PoseMeasurement, PoseStatus
from .interface import (
    FilterBookkeeping, FilterStats, LaserGate, StatusTracker, UpdateReport, deg,
    unusable_measurement,
)
from .state import LASER_ONLY_POSE, LASER_ONLY_STATE_SIZE, LaserOnlyIdx

_PAIRS = ((LaserOnlyIdx.X, LaserOnlyIdx.VX), (LaserOnlyIdx.Y, LaserOnlyIdx.VY),
          (LaserOnlyIdx.YAW, LaserOnlyIdx.YAW_RATE))


class LaserOnlyKf(FilterBookkeeping):
    """The laser-only filter (module docstring); implements
    :class:`~.interface.MotionFilter` with the scans, not an IMU, driving its time."""

    applies_updates_at_their_time = True

    def __init__(self, cfg: FusionConfig | None = None) -> None:
        self.cfg = cfg or FusionConfig()
        c = self.cfg.laser_only
        self._gate = LaserGate(self.cfg.gate)
        self._tracker = StatusTracker(
            self.cfg, gravity_axes=(),
            unobservable_axes=(PoseAxis.Z, PoseAxis.ROLL, PoseAxis.PITCH),
        )
        self._stats = FilterStats()
        self._q_translation = c.acceleration_sigma_m_s2**2
        self._q_yaw = deg(c.angular_acceleration_sigma_deg_s2) ** 2
        self._q_z = c.unmeasured_rate_sigma_m**2
        self._q_tilt = deg(c.unmeasured_rate_sigma_deg) ** 2
        self._kf = KalmanFilter(dim_x=LASER_ONLY_STATE_SIZE, dim_z=3)
        self._T = np.zeros((6, LASER_ONLY_STATE_SIZE))
        self._T[np.arange(6), list(LASER_ONLY_POSE)] = 1.0
        self._t = math.nan
        self._initialised = False
        self._reference_pose: Pose | None = None
        self._rejections_in_a_row = 0

    # ------------------------------------------------------------------ set-up
    def initialise(
        self,
        t: float,
        imu_samples: ImuSample | Sequence[ImuSample] = (),
        euler: NDArray[np.float64] | None = None,
    ) -> None:
        """Start at ``t`` at rest in the reference pose; IMU samples, if any, are ignored."""
        c = self.cfg.laser_only
        P = np.zeros((LASER_ONLY_STATE_SIZE, LASER_ONLY_STATE_SIZE))
        for i in (LaserOnlyIdx.X, LaserOnlyIdx.Y, LaserOnlyIdx.Z):
            P[i, i] = 1.0
        P[LaserOnlyIdx.VX, LaserOnlyIdx.VX] = P[LaserOnlyIdx.VY, LaserOnlyIdx.VY] = (
            c.initial_velocity_sigma_m_s**2
        )
        P[LaserOnlyIdx.YAW, LaserOnlyIdx.YAW] = deg(self.cfg.reference_yaw_sigma_deg) ** 2
        P[LaserOnlyIdx.YAW_RATE, LaserOnlyIdx.YAW_RATE] = deg(c.initial_yaw_rate_sigma_deg_s) ** 2
        P[LaserOnlyIdx.ROLL, LaserOnlyIdx.ROLL] = P[LaserOnlyIdx.PITCH, LaserOnlyIdx.PITCH] = (
            deg(self.cfg.initial_tilt_sigma_deg) ** 2
        )
        self._kf.x = np.zeros((LASER_ONLY_STATE_SIZE, 1))
        self._kf.P = P
        self._t = float(t)
        self._initialised = True

    def set_reference(self, t: float) -> None:
        """Position and yaw are zero at the first scan (the reference)."""
        if not self._initialised:
            raise RuntimeError("set_reference before initialise")
        self.predict_to_time(float(t))
        self._tracker.reset_reference(float(t))
        x, P = self._kf.x, self._kf.P
        for i in (LaserOnlyIdx.X, LaserOnlyIdx.Y, LaserOnlyIdx.YAW, LaserOnlyIdx.Z):
            x[i] = 0.0
            P[i, :] = 0.0
            P[:, i] = 0.0
        sigma = self.cfg.reference_position_sigma_m
        P[LaserOnlyIdx.X, LaserOnlyIdx.X] = P[LaserOnlyIdx.Y, LaserOnlyIdx.Y] = sigma**2
        P[LaserOnlyIdx.Z, LaserOnlyIdx.Z] = sigma**2
        P[LaserOnlyIdx.YAW, LaserOnlyIdx.YAW] = deg(self.cfg.reference_yaw_sigma_deg) ** 2
        self._reference_pose = self.pose(t)

    def anchor_map(
        self, source: str, t: float, prior_pose: NDArray[np.float64] | None = None
    ) -> None:
        """Maps are not anchored here: the one scanner's map is the reference itself."""

    def scan_offset(self, source: str, t: float) -> NDArray[np.float64]:
        return np.zeros(6)

    # ------------------------------------------------------------------ prediction
    def predict_to(self, imu: ImuSample) -> None:
        """Only the sample's time is used (no IMU is modelled)."""
        if not self._initialised:
            self.initialise(imu.t)
            return
        self.predict_to_time(float(imu.t))

    def predict_to_time(self, t: float) -> None:
        """Propagate the state to ``t`` (no-op for ``t`` at or before the state time)."""
        dt = t - self._t
        if not dt > 0.0:
            return
        n = LASER_ONLY_STATE_SIZE
        F = np.eye(n)
        Q = np.zeros((n, n))
        q = (self._q_translation, self._q_translation, self._q_yaw)
        for (i, j), density in zip(_PAIRS, q):
            F[i, j] = dt
            Q[np.ix_((i, j), (i, j))] = Q_continuous_white_noise(2, dt, density)
        Q[LaserOnlyIdx.Z, LaserOnlyIdx.Z] = self._q_z * dt
        Q[LaserOnlyIdx.ROLL, LaserOnlyIdx.ROLL] = Q[LaserOnlyIdx.PITCH, LaserOnlyIdx.PITCH] = (
            self._q_tilt * dt
        )
        # x = F x, P = F P Fᵀ + Q
        self._kf.predict(F=F, Q=Q)
        self._t = t

    # ------------------------------------------------------------------ laser update
    def _update(self, m: PoseMeasurement) -> UpdateReport:
        reason = self._rejection_reason(m)
        if reason is not None:
            return UpdateReport(t=m.t, source=m.source, accepted=False, reason=reason)
        self.predict_to_time(m.t)
        lost = self.status is PoseStatus.LOST or (
            self._tracker.coasting(self._t)
            and self._rejections_in_a_row >= self.cfg.relocalise_after_rejections
        )
        if lost:
            self._relocalise()
        kf = self._kf
        H = np.asarray(m.H, dtype=float) @ self._T  # rows on the state
        R = np.asarray(m.R, dtype=float)
        # y = z − H x, angle rows wrapped; S = H P Hᵀ + R; NIS = yᵀ S⁻¹ y
        y = m.z - (H @ kf.x).ravel()
        if m.angular_rows:
            rows = list(m.angular_rows)
            y[rows] = wrap_angle(y[rows])
        S = H @ kf.P @ H.T + R
        try:
            nis = float(y @ np.linalg.solve(S, y))
        except np.linalg.LinAlgError:
            return UpdateReport(t=m.t, source=m.source, accepted=False, reason="bad_value")
        passed, threshold = self._gate.chi2_passes(m.source, nis, m.z.shape[0])
        report = UpdateReport(
            t=m.t, source=m.source, accepted=passed or lost,
            reason="ok" if passed or lost else "chi2", mahalanobis_sq=nis,
            threshold=threshold, rows=m.z.shape[0], y=y, S=S,
        )
        if not report.accepted:
            self._rejections_in_a_row += 1
            return report
        # K = P Hᵀ S⁻¹, x = x + K y, P = (I − K H) P (I − K H)ᵀ + K R Kᵀ (filterpy, Joseph
        # form), fed the wrapped innovation as z = H x + y.
        kf.update((H @ kf.x).ravel()[:, None] + y[:, None], R=R, H=H)
        self._rejections_in_a_row = 0
        self._tracker.accepted(m.t)
        return report

    def _rejection_reason(self, m: PoseMeasurement) -> str | None:
        reason = unusable_measurement(m, initialised=self._initialised,
                                      reference_t=self._tracker.reference_t)
        if reason is not None:
            return reason
        if m.t < self._t - 1e-9:
            return "stale"
        return None

    def _relocalise(self) -> None:
        """Re-open x, y and their velocities (after LOST or a locked-out gate)."""
        P = self._kf.P
        c = self.cfg.laser_only
        for i, var in ((LaserOnlyIdx.X, 1.0), (LaserOnlyIdx.Y, 1.0),
                       (LaserOnlyIdx.VX, c.initial_velocity_sigma_m_s**2),
                       (LaserOnlyIdx.VY, c.initial_velocity_sigma_m_s**2)):
            P[i, :] = 0.0
            P[:, i] = 0.0
            P[i, i] = var

    # ------------------------------------------------------------------ output
    def _position_sigma(self) -> float:
        return float(np.max(self._position_sigmas()))

    def _position_sigmas(self) -> NDArray[np.float64]:
        if not self._initialised:
            return np.full(3, math.inf)
        idx = [LaserOnlyIdx.X, LaserOnlyIdx.Y, LaserOnlyIdx.Z]
        return np.sqrt(np.diag(self._kf.P)[idx])

    def pose(self, t: float | None = None) -> Pose:
        """The output at ``t`` (default: the state time), extrapolated at constant velocity
        for at most ``max_extrapolation_s``."""
        if not self._initialised:
            return Pose(
                t=math.nan if t is None else float(t), position=np.zeros(3), rpy=np.zeros(3),
                velocity=np.zeros(3), angular_rate=np.zeros(3), covariance=np.eye(6),
                status=PoseStatus.INITIALISING,
            )
        t = self._t if t is None else float(t)
        dt = min(max(t - self._t, 0.0), self.cfg.max_extrapolation_s)
        x = self._kf.x.ravel()
        pose = self._T @ x
        for i, j in _PAIRS:
            pose[list(LASER_ONLY_POSE).index(i)] += x[j] * dt
        pose[5] = wrap_angle(pose[5])
        cov = self._T @ self._kf.P @ self._T.T
        status, unmeasured = self._tracker.judge(t, self._position_sigmas())
        return Pose(
            t=t,
            position=pose[:3].copy(),
            rpy=pose[3:].copy(),
            velocity=np.array([x[LaserOnlyIdx.VX], x[LaserOnlyIdx.VY], 0.0]),
            angular_rate=np.array([0.0, 0.0, x[LaserOnlyIdx.YAW_RATE]]),
            covariance=self._tracker.axes.widen(0.5 * (cov + cov.T), unmeasured, t),
            status=status,
            unmeasured=unmeasured,
        )
