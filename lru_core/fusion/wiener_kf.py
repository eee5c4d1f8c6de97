"""The thesis baseline: a linear Kalman filter on a Wiener-process model (eq. 4.28–4.32).

State ``[x, ẋ, y, ẏ, z, ż, θ_roll]`` (:class:`~.state.WienerIdx`), control
``u = [ẍ, ÿ, z̈, θ̇]``: the IMU specific force rotated to level and heading and with gravity
removed, and the roll rate (the gyro's x axis, as in the thesis). Per axis::

    A = [[1, dt], [0, 1]],   B = [dt²/2, dt]ᵀ,   Q = γ² B Bᵀ        (γ = accNoiseMag)
    H = [1, 0],              R = ζ² H Hᵀ = ζ²                      (ζ = lrfNoiseMag)

and for roll ``A = 1, B = dt, Q = γ_roll² dt²``. Laser updates use the x, y, z rows of a
:class:`~lru_core.types.PoseMeasurement` (its own R is ignored, as in the thesis); roll is
updated from the on-chip Euler roll when the IMU sends one.

Not filtered (passed through, documented deviations from a full 6-DoF filter):

* the accelerations are levelled with the on-chip roll/pitch if present, else with the
  filter's gyro-integrated roll and the latest laser pitch;
* pitch in the output is the on-chip Euler pitch if present, else the latest laser pitch;
* yaw is the latest laser yaw if any, else the on-chip yaw change since the reference.

Measurements are applied when they arrive (no delay compensation, as in the thesis). The gate
defaults to the thesis's fixed 7 cm rule (``thesis.gate_mode``).

The filter is filterpy's :class:`filterpy.kalman.KalmanFilter` (``predict`` with the control
input, ``update`` in Joseph form): a textbook linear KF is what that class is, so this module
only builds A, B, Q, H and R. A gated update is tentative: the filter is updated, and put
back to its prior when the gate rejects the result.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from ..config.fusion import FusionConfig
from ..frames import GRAVITY_M_S2, matrix_to_rpy, rpy_to_matrix, wrap_angle
from ..types import ImuSample, Mount, Pose, PoseAxis, PoseMeasurement, PoseStatus
from .interface import (
    FilterBookkeeping,
    FilterStats,
    ImuFrameAdapter,
    LaserGate,
    StatusTracker,
    UpdateReport,
    deg,
    translation_rows,
    unit_row,
)
from .state import WIENER_POSITIONS, WIENER_STATE_SIZE, WIENER_VELOCITIES, WienerIdx

_G_L = np.array([0.0, 0.0, -GRAVITY_M_S2])


class _Biquad:
    """Causal 2nd-order Butterworth low-pass, one per axis (direct form II transposed)."""

    def __init__(self, cutoff_hz: float, rate_hz: float, channels: int) -> None:
        k = math.tan(math.pi * min(cutoff_hz, 0.49 * rate_hz) / rate_hz)
        q = 1.0 / math.sqrt(2.0)
        norm = 1.0 / (1.0 + k / q + k * k)
        self.b = np.array([k * k * norm, 2.0 * k * k * norm, k * k * norm])
        self.a = np.array([2.0 * (k * k - 1.0) * norm, (1.0 - k / q + k * k) * norm])
        self.z1 = np.zeros(channels)
        self.z2 = np.zeros(channels)
        self.primed = False

    def __call__(self, x: NDArray[np.float64]) -> NDArray[np.float64]:
        if not self.primed:  # start from steady state so gravity does not ring
            self.z1 = x * (1.0 - self.b[0])
            self.z2 = x * (self.b[2] - self.a[1])
            self.primed = True
        y = self.b[0] * x + self.z1
        self.z1 = self.b[1] * x - self.a[0] * y + self.z2
        self.z2 = self.b[2] * x - self.a[1] * y
        return y


class ThesisWienerKf(FilterBookkeeping):
    """The thesis filter; implements :class:`~.interface.MotionFilter`."""

    applies_updates_at_their_time = False

    def __init__(self, cfg: FusionConfig | None = None, imu_mount: Mount | None = None) -> None:
        self.cfg = cfg or FusionConfig()
        tc = self.cfg.thesis
        self._imu = ImuFrameAdapter(imu_mount)
        self._gate = LaserGate(self.cfg.gate, mode=tc.gate_mode)
        # ζ sets this filter's position σ, so "converged" is judged against ζ, not the ESKF's
        # tighter bound.
        self._tracker = StatusTracker(
            self.cfg, ok_position_sigma_m=max(self.cfg.ok_position_sigma_m, tc.lrf_noise_mag_m)
        )
        self._stats = FilterStats()
        self._gamma2 = tc.acc_noise_mag_m_s2**2
        self._zeta2 = tc.lrf_noise_mag_m**2
        self._gamma_roll2 = deg(tc.roll_rate_noise_deg_s) ** 2
        self._roll_r = np.array([[deg(tc.roll_euler_noise_deg) ** 2]])
        self._pass_var = deg(tc.pass_through_sigma_deg) ** 2
        self._low_pass = (
            _Biquad(tc.low_pass_cutoff_hz, self.cfg.imu_noise_reference_rate_hz, 3)
            if tc.low_pass else None
        )
        self._A = np.eye(WIENER_STATE_SIZE)
        self._B = np.zeros((WIENER_STATE_SIZE, 4))
        self._Q = np.zeros((WIENER_STATE_SIZE, WIENER_STATE_SIZE))
        self._H_roll = np.zeros((1, WIENER_STATE_SIZE))
        self._H_roll[0, WienerIdx.ROLL] = 1.0
        # Imported here: filterpy.kalman loads scipy.stats (~0.7 s), which only this
        # (comparison) filter should pay for.
        from filterpy.kalman import KalmanFilter

        self._kf = KalmanFilter(dim_x=WIENER_STATE_SIZE, dim_z=3, dim_u=4)
        self._kf.x = np.zeros(WIENER_STATE_SIZE)
        self._kf.P = np.eye(WIENER_STATE_SIZE)
        # A, B and Q are rebuilt in place for each IMU interval.
        self._kf.F, self._kf.B, self._kf.Q = self._A, self._B, self._Q
        self._t = math.nan
        self._initialised = False
        self._pitch = 0.0
        self._yaw = 0.0
        self._yaw_ref_euler = 0.0
        self._euler_yaw: float | None = None
        self._laser_yaw: float | None = None
        self._rate = np.zeros(3)
        self._reference_pose: Pose | None = None
        self._jump_rejects: dict[str, int] = {}
        self._rule_from_t = math.inf

    @property
    def _x(self) -> NDArray[np.float64]:
        """(7,) state, :class:`~.state.WienerIdx` (the filterpy filter's ``x``)."""
        return self._kf.x

    @_x.setter
    def _x(self, value: NDArray[np.float64]) -> None:
        self._kf.x = value

    @property
    def _P(self) -> NDArray[np.float64]:
        """(7, 7) covariance (the filterpy filter's ``P``)."""
        return self._kf.P

    @_P.setter
    def _P(self, value: NDArray[np.float64]) -> None:
        self._kf.P = value

    def initialise(
        self,
        t: float,
        imu_samples: ImuSample | Sequence[ImuSample],
        euler: NDArray[np.float64] | None = None,
    ) -> None:
        samples = [imu_samples] if isinstance(imu_samples, ImuSample) else list(imu_samples)
        if not samples:
            raise ValueError("initialise needs at least one IMU sample")
        if euler is None and samples[-1].euler is not None:
            euler = samples[-1].euler
        if euler is not None:
            rpy = matrix_to_rpy(self._imu.body_attitude_from_euler(np.asarray(euler)))
            roll, pitch = float(rpy[0]), float(rpy[1])
            self._euler_yaw = float(rpy[2])
        else:
            f = np.mean([self._imu.body(s)[0] for s in samples], axis=0)
            roll = math.atan2(f[1], f[2])
            pitch = math.atan2(-f[0], math.hypot(f[1], f[2]))
        self._x = np.zeros(WIENER_STATE_SIZE)
        self._x[WienerIdx.ROLL] = roll
        self._pitch = pitch
        P = np.zeros((WIENER_STATE_SIZE, WIENER_STATE_SIZE))
        for i in WIENER_POSITIONS:
            P[i, i] = 1.0
        for i in WIENER_VELOCITIES:
            P[i, i] = self.cfg.initial_velocity_sigma_m_s**2
        P[WienerIdx.ROLL, WienerIdx.ROLL] = deg(self.cfg.initial_tilt_sigma_deg) ** 2
        self._P = P
        self._t = float(t)
        self._initialised = True

    def set_reference(self, t: float) -> None:
        if not self._initialised:
            raise RuntimeError("set_reference before initialise")
        self._tracker.reset_reference(float(t))
        for i in WIENER_POSITIONS:
            self._x[i] = 0.0
            self._P[i, :] = 0.0
            self._P[:, i] = 0.0
            self._P[i, i] = self.cfg.reference_position_sigma_m**2
        self._yaw_ref_euler = self._euler_yaw if self._euler_yaw is not None else 0.0
        self._rule_from_t = float(t) + self.cfg.thesis.fixed_jump_warmup_s
        self._yaw = 0.0
        self._reference_pose = self.pose()

    def anchor_map(
        self, source: str, t: float, prior_pose: NDArray[np.float64] | None = None
    ) -> None:
        """No-op: the thesis filter has no map anchors (kept as the thesis had it)."""

    def scan_offset(self, source: str, t: float) -> NDArray[np.float64]:
        return np.zeros(6)

    def predict_to(self, imu: ImuSample) -> None:
        if not self._initialised:
            self.initialise(imu.t, imu)
            return
        dt = float(imu.t) - self._t
        if not dt > 0.0 or not (np.all(np.isfinite(imu.accel)) and np.all(np.isfinite(imu.gyro))):
            self._stats.imu_rejected += 1
            return
        if dt > self.cfg.max_imu_gap_s:
            self._stats.imu_gaps += 1
        f, w = self._imu.body(imu)
        if self._low_pass is not None:
            f = self._low_pass(f)
        euler_rpy = None
        if imu.euler is not None:
            euler_rpy = matrix_to_rpy(self._imu.body_attitude_from_euler(np.asarray(imu.euler)))
            self._pitch = float(euler_rpy[1])
            self._euler_yaw = float(euler_rpy[2])
            if self._laser_yaw is None:
                self._yaw = float(wrap_angle(self._euler_yaw - self._yaw_ref_euler))
        roll = float(euler_rpy[0]) if euler_rpy is not None else float(self._x[WienerIdx.ROLL])
        a_L = rpy_to_matrix(roll, self._pitch, self._yaw) @ f + _G_L
        u = np.array([a_L[0], a_L[1], a_L[2], w[0]])
        A, B, Q = self._A, self._B, self._Q
        half_dt2 = 0.5 * dt * dt
        for axis, (ip, iv) in enumerate(zip(WIENER_POSITIONS, WIENER_VELOCITIES, strict=True)):
            A[ip, iv] = dt
            B[ip, axis] = half_dt2
            B[iv, axis] = dt
        B[WienerIdx.ROLL, 3] = dt
        # Q = γ² B Bᵀ for the translations, γ_roll² B Bᵀ for roll (eq. 4.32).
        Q[:6, :6] = self._gamma2 * (B[:6, :3] @ B[:6, :3].T)
        Q[WienerIdx.ROLL, WienerIdx.ROLL] = self._gamma_roll2 * dt * dt
        self._kf.predict(u=u)  # x⁻ = A x + B u,  P⁻ = A P Aᵀ + Q  (eq. 4.30)
        self._t = float(imu.t)
        self._rate = w
        self._stats.imu_samples += 1
        if euler_rpy is not None:
            # The measurement as the prediction plus the wrapped residual, so that the
            # update's y = z − H x is the wrapped angle difference.
            roll = float(self._x[WienerIdx.ROLL])
            z_roll = np.array([roll + float(wrap_angle(euler_rpy[0] - roll))])
            self._kf.update(z_roll, R=self._roll_r, H=self._H_roll)

    def _update(self, m: PoseMeasurement) -> UpdateReport:
        def reject(reason: str, **kw: object) -> UpdateReport:
            return UpdateReport(  # type: ignore[arg-type]
                t=m.t, source=m.source, accepted=False, reason=reason, **kw
            )

        if not self._initialised:
            return reject("not_initialised")
        if self._tracker.reference_t is None or m.t < self._tracker.reference_t - 1e-9:
            return reject("no_reference")
        if not (np.all(np.isfinite(m.z)) and np.all(np.isfinite(m.H))):
            return reject("bad_value")
        pitch_row = unit_row(m, PoseAxis.PITCH)
        yaw_row = unit_row(m, PoseAxis.YAW)
        rows = translation_rows(m)
        if not rows:
            self._pass_through(m, pitch_row, yaw_row)
            return reject("no_rows")
        lost = self.status is PoseStatus.LOST
        k = len(rows)
        H = np.zeros((k, WIENER_STATE_SIZE))
        z = np.empty(k)
        for r, (axis, row) in enumerate(sorted(rows.items())):
            H[r, WIENER_POSITIONS[axis]] = 1.0
            z[r] = m.z[row]
        R = self._zeta2 * np.eye(k)  # ζ² H Hᵀ restricted to the measured rows
        y = z - H @ self._x
        if self._gate.mode == "fixed_7cm" and not lost and not self._fixed_jump_passes(m, y):
            return reject("fixed_jump", rows=k, y=y)
        prior_x, prior_P = self._kf.x.copy(), self._kf.P.copy()
        # K = P Hᵀ S⁻¹,  x⁺ = x + K y,  P⁺ = (I − K H) P (I − K H)ᵀ + K R Kᵀ  (eq. 4.31)
        self._kf.update(z, R=R, H=H)
        d2 = float(self._kf.mahalanobis) ** 2
        S = np.array(self._kf.S)
        passed, threshold = self._gate.chi2_passes(m.source, d2, k)
        if not passed and not lost:
            self._kf.x, self._kf.P = prior_x, prior_P
            return reject("chi2", mahalanobis_sq=d2, threshold=threshold, rows=k, y=y, S=S)
        self._pass_through(m, pitch_row, yaw_row)
        self._tracker.accepted(m.t)
        return UpdateReport(t=m.t, source=m.source, accepted=True, reason="ok",
                            mahalanobis_sq=d2, threshold=threshold, rows=k, y=y, S=S)

    def _fixed_jump_passes(self, m: PoseMeasurement, y: NDArray[np.float64]) -> bool:
        """The thesis 7 cm rule (see ``ThesisKfConfig.fixed_jump_reference``); a re-seed
        re-opens the position and velocity covariance so the next result is taken in full."""
        tc = self.cfg.thesis
        if tc.fixed_jump_reference == "last_accepted":
            return self._gate.fixed_jump_passes(m)
        if m.t < self._rule_from_t:
            return True
        if float(np.max(np.abs(y), initial=0.0)) < self.cfg.gate.fixed_jump_m:
            self._jump_rejects[m.source] = 0
            return True
        rejects = self._jump_rejects.get(m.source, 0) + 1
        if rejects <= self.cfg.gate.fixed_max_consecutive_rejects:
            self._jump_rejects[m.source] = rejects
            return False
        self._jump_rejects[m.source] = 0
        self._rule_from_t = m.t + tc.fixed_jump_warmup_s
        for i in WIENER_POSITIONS:
            self._P[i, :] = self._P[:, i] = 0.0
            self._P[i, i] = 1.0
        for i in WIENER_VELOCITIES:
            self._P[i, :] = self._P[:, i] = 0.0
            self._P[i, i] = self.cfg.initial_velocity_sigma_m_s**2
        return True

    def _pass_through(self, m: PoseMeasurement, pitch_row: int | None, yaw_row: int | None) -> None:
        if pitch_row is not None and self._euler_yaw is None:
            self._pitch = float(m.z[pitch_row])
        if yaw_row is not None:
            self._laser_yaw = float(m.z[yaw_row])
            self._yaw = self._laser_yaw

    def _position_sigma(self) -> float:
        if not self._initialised:
            return math.inf
        return float(math.sqrt(max(self._P[i, i] for i in WIENER_POSITIONS)))

    def pose(self, t: float | None = None) -> Pose:
        t = self._t if t is None else float(t)
        if not self._initialised:
            return Pose(t=t, position=np.zeros(3), rpy=np.zeros(3), velocity=np.zeros(3),
                        angular_rate=np.zeros(3), covariance=np.eye(6),
                        status=PoseStatus.INITIALISING)
        x, P = self._x, self._P
        idx = [*WIENER_POSITIONS, WienerIdx.ROLL]
        cov = np.zeros((6, 6))
        cov[:4, :4] = P[np.ix_(idx, idx)]
        cov[4, 4] = cov[5, 5] = self._pass_var
        status, unmeasured = self._tracker.judge(t, self._position_sigma())
        return Pose(
            t=t,
            position=x[list(WIENER_POSITIONS)].copy(),
            rpy=np.array([x[WienerIdx.ROLL], self._pitch, self._yaw]),
            velocity=x[list(WIENER_VELOCITIES)].copy(),
            angular_rate=self._rate.copy(),
            covariance=self._tracker.axes.widen(cov, unmeasured, t),
            status=status,
            unmeasured=unmeasured,
        )
