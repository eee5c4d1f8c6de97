"""Default fusion filter: a 15-state error-state Kalman filter (ESKF) at the IMU rate, plus six
map-anchor and six laser-bias states per scanner.

Nominal state (:class:`~.state.NominalState`): position p and velocity v of B's origin in L,
attitude R_LB, gyro bias b_g and accelerometer bias b_a (both in B). The error state is the
15-D ``δx = [δp, δv, δθ, δb_g, δb_a]`` of :mod:`.state`, with a *global* attitude error
``R_true = Exp(δθ) R``.

Propagation, per IMU step of length dt (inputs: the mean of the previous and the current
sample, i.e. trapezoidal; specific force f and rate ω already rotated from the IMU into B,
:class:`~.interface.ImuFrameAdapter`)::

    a_L = R (f − b_a) + g_L,    g_L = (0, 0, −9.80665)
    p ← p + v dt + ½ a_L dt²,   v ← v + a_L dt,   R ← R Exp((ω − b_g) dt)
    δv̇ = −[R (f − b_a)]× δθ − R δb_a − R n_a,      δθ̇ = −R δb_g − R n_g

Gravity observes tilt through this coupling: a roll error δθ_x tilts the specific force,
which appears as a horizontal acceleration error g·δθ_x, which integrates into a position
residual at the next laser update. That is how roll becomes accurate although no scanner
measures it. A horizontal accelerometer bias, however, looks the same as a tilt while the
attitude is constant (0.02 m/s² ≙ 0.12°); rolling/pitching motion and the laser pitch/yaw rows
separate them, but only over tens of seconds. So when the IMU sends on-chip Euler angles,
their roll/pitch are used as a measurement (``euler_update``, on by default): the filter
passes its own roll/pitch through the chip's first-order lag before comparing, gates the
innovation (chi-square) and estimates the chip's actual error from accepted innovations
(adaptive R, never below ``sigma_deg``). An explicit accelerometer tilt update is optional
(``tilt_update``, off by default: wave accelerations bias it).

Laser updates take a :class:`lru_core.types.PoseMeasurement` ``z ≈ H_pose · pose`` with
``pose = (p, roll, pitch, yaw(R))`` and use ``H = H_pose · J`` where ``J = ∂pose/∂δx``: the
identity on δp and ``∂rpy/∂δθ`` (:func:`._so3.rpy_from_global_error_jacobian`) on δθ.
The update is the textbook one, with these names in the code::

    y = z − H_pose · pose              innovation (angle rows wrapped)
    S = H P Hᵀ + R                     innovation covariance
    NIS = yᵀ S⁻¹ y                     gated against χ²(p, k) (``fusion.gate``)
    K = P Hᵀ S⁻¹,   δx = K y
    P ← (I − K H) P (I − K H)ᵀ + K R Kᵀ    Joseph form (stays symmetric positive definite)

After each update the error is injected into the nominal state and P is transformed by the
reset Jacobian ``G = I + [½ δθ]×`` on the attitude block.

Map anchors (stochastic cloning): each scanner's landmark map is built once, from the
filter's prior at that scan (the reference scanner at the reference instant, the other one a
few tens of ms later, when the velocity and the tilt are still uncertain). Whatever error the
prior had then is frozen into that map. ``anchor_map(source, t)`` therefore appends that
scanner's anchor ``a = pose_true(t) − prior(t)`` to the error state (six pose components:
nominal ``pose(x(t)) − prior``, error ``J δx(t)`` *with its full cross-covariance*, so that
it is learned as the velocity and attitude errors it is correlated with become known). The
anchors are constant (F = I, no process noise; only their cross-covariance with the 15 core
states is propagated) and that scanner's measurements become ``z = H (pose − a) + v``. The
output is the body pose (no anchor). The clone is made at ``t`` itself through the history
(a replay re-creates it from the replayed state, against the same recorded prior); after a
re-localisation the anchors are kept with their own covariance (the maps did not change).
``fusion.map_anchors = false`` turns it off.

Laser bias (``fusion.laser_bias``): the LMS511's systematic range error depends on where a
landmark sits in range and beam angle, so a scan's pose is off by an amount that follows the
vessel's motion relative to the target and stays while the view holds still. White noise would
be averaged over many scans as if independent and pass to the output (a 0.1° yaw bias is 2 cm
of sway at 10 m). So each slot also carries six bias states b and its measurements read
``z = H (pose − a − b) + v``, with only the white part ``R − R_systematic`` as v. b is zero
where the map was built; each time the scanner's view (its measurement's own z, angles times
``rotation_length_m``) has moved ``motion_step_m`` it steps as a first-order Gauss–Markov
process over that distance s, ``b ← φ b``, ``P_bb ← φ² P_bb + (1 − φ²)(1 − e^(−d/L)) Σ``
(φ = e^(−s/L), d the view's distance from the map's, Σ the measurement's ``R_systematic`` in
pose components). The IMU then carries the motion over the bias's correlation length L while
the laser keeps the long-term pose; b is bounded by Σ, so nothing drifts. Because b steps
along the path, a view that swings back and forth re-draws it although the same view gives
the same error, so the output's variance per axis is kept at least ``(1 − e^(−d/L)) Σ``
(``laser_bias.output_floor``; only σ, not the pose). Until the pose is
OK the whole R is used as white noise (de-skew and levelling with an unknown prior make an
error only the full R covers).

Time: a measurement stamped before the last IMU sample is applied at its own time: the filter
keeps ``delay_buffer_s`` of history (state, P and the IMU inputs), restores the state before
the measurement, applies it and re-propagates. A measurement slightly after the last IMU
sample is applied after extrapolating with the last IMU values.

Status and recovery: see :class:`~.interface.StatusTracker`. When updates return after a
coast (DEGRADED or LOST), the state snaps to them, but the *output* does not: for
``output_smoothing_window_s`` every correction is folded into an output offset (position and
attitude, ``offset = previous output − new state``) that decays with
``output_smoothing_time_constant_s``. In normal operation the offset is zero, so accuracy is
unaffected. If the filter is LOST, the next measurement bypasses the gate and the position
and velocity covariance are re-inflated so that it can re-localise.

Consistency and re-acquisition (:mod:`.consistency`, ``fusion.recovery``): every gated
update is recorded per scanner and per measured direction (NIS per row). When one scanner's
updates fail the gate ``rejections_in_a_row`` times in a row, or a ``rejected_share`` of them
within ``window_s``, while the rejected residuals agree with one another (the state drifted,
the scanner did not), that scanner's next measurement re-opens position, velocity, yaw and
the z gyro bias (roll, pitch, their gyro biases and the accelerometer bias as well when roll
or pitch rows were inconsistent), loosens its map anchor, and is applied ungated — also
while another scanner keeps the status OK, which is when the coast's re-localisation never
runs. Each recovery, this one or the coast's, is a :class:`~.consistency.FusionEvent` with a
reason code, carried by the measurement's :class:`~.interface.UpdateReport`.

The gate: with the laser-bias states the update uses only the white part of R, but the
chi-square gate compares the innovation with ``S + R_systematic``
(``gate.systematic_in_gate``): the bias state is trusted only as far as the view has moved,
and the scans scatter about the state by the whole R. The map itself is one scan, so that
scan's R (in pose components) is added to its anchor at the scanner's first measurement
(``map_noise_in_anchor``, on by default: see its description): its error is frozen
into the map and never averages out.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..config.fusion import FusionConfig
from ..frames import GRAVITY_M_S2, matrix_to_rpy, rot_z, rpy_to_matrix, skew, wrap_angle
from ..types import ImuSample, Mount, Pose, PoseMeasurement, PoseStatus
from ._kernels import kalman_update, pose_covariance, rotate_attitude_error, split_systematic
from ._kernels import propagate as _propagate_kernel
from ._so3 import exp_so3, log_so3, orthonormalise, rpy_from_global_error_jacobian
from .axes import raise_variances
from .consistency import (
    AXIS_NAMES,
    REASON_COAST,
    REASON_LOST,
    ConsistencyMonitor,
    FusionEvent,
    SourceConsistency,
)
from .kalman import chi2_threshold
from .interface import (
    FilterBookkeeping,
    FilterStats,
    ImuFrameAdapter,
    LaserGate,
    StatusTracker,
    UpdateReport,
    deg,
    unusable_measurement,
)
from .state import (
    ACCEL_BIAS,
    ANCHOR_SIZE,
    ANCHOR_START,
    ATT,
    GYRO_BIAS,
    LASER_BIAS_OFFSET,
    POS,
    SLOT_SIZE,
    STATE_SIZE,
    VEL,
    ErrorIdx,
    NominalState,
    anchor_block,
    laser_bias_block,
)

_G_L = np.array([0.0, 0.0, -GRAVITY_M_S2])
_EZ_SKEW = skew([0.0, 0.0, 1.0])
_ORTHONORMALISE_EVERY = 200


@dataclass
class _Event:
    """One step in the history: the state after it and what produced it."""

    t: float
    f: NDArray[np.float64]
    """Specific force in B used from the previous event to this one, m/s²."""
    w: NDArray[np.float64]
    """Angular rate in B used from the previous event to this one, rad/s."""
    held_f: NDArray[np.float64]
    """The last raw IMU sample's specific force at this event (extrapolation input), m/s²."""
    held_w: NDArray[np.float64]
    """The last raw IMU sample's rate at this event, rad/s."""
    x: NominalState
    P: NDArray[np.float64]
    measurement: PoseMeasurement | None = None
    tilt_f: NDArray[np.float64] | None = None
    tilt_w: NDArray[np.float64] | None = None
    action: Callable[[], None] | None = None
    euler: tuple[NDArray[np.float64], NDArray[np.float64]] | None = None
    """(innovation, Jacobian rows) of an on-chip Euler update applied after this step."""


@dataclass(frozen=True)
class _BiasTerms:
    """A measurement's split into white noise and the systematic part the bias state carries."""

    R_white: NDArray[np.float64]
    """(k, k) R without its systematic part."""
    pose_cov: NDArray[np.float64]
    """(6, 6) the systematic part in pose components (the bias state's steady state)."""
    H_pinv: NDArray[np.float64]
    """(6, k) ``Hᵀ (H Hᵀ)⁻¹``."""
    row_weight: NDArray[np.float64]
    """(k,) metres per unit of each row (``rotation_length_m`` for angle rows, else 1)."""


@dataclass(frozen=True)
class _UpdateOutcome:
    """What one laser update computed and decided (module docstring, "Laser updates")."""

    y: NDArray[np.float64]
    """(k,) innovation ``z − H pose``, m / rad."""
    S: NDArray[np.float64]
    """(k, k) innovation covariance ``H P Hᵀ + R``."""
    K: NDArray[np.float64] | None
    """(n, k) Kalman gain ``P Hᵀ S⁻¹`` (None when S is singular)."""
    nis: float
    """Normalised innovation squared ``yᵀ S⁻¹ y`` (nan when S is singular)."""
    accepted: bool
    """True if the update was applied to the state."""
    threshold: float = math.nan
    """The chi-square gate's NIS threshold (nan when not gated)."""

    def report(self, m: PoseMeasurement, event: FusionEvent | None = None) -> UpdateReport:
        return UpdateReport(
            t=m.t, source=m.source, accepted=self.accepted,
            reason="ok" if self.accepted else "chi2", mahalanobis_sq=float(self.nis),
            threshold=float(self.threshold), rows=m.z.shape[0], y=self.y, S=self.S,
            event=event,
        )


class _LaserUpdate:
    """One laser measurement as a history action. The first run decides it (re-localise
    first if asked, then gate and apply); a later measurement's rewind re-runs it, and then
    it is re-applied, ungated, only if it was accepted (after the same re-localisation, so
    that a rewind re-opens the covariance it was applied with)."""

    def __init__(
        self,
        apply: Callable[..., _UpdateOutcome],
        m: PoseMeasurement,
        *,
        bias: _BiasTerms | None,
        gate: bool,
        relocalise: Callable[[], None] | None,
        prepare: Callable[[], None] | None = None,
    ) -> None:
        self._apply = apply
        self._m = m
        self._bias = bias
        self._gate = gate
        self._relocalise = relocalise
        self._prepare = prepare
        self.outcome: _UpdateOutcome | None = None

    def __call__(self) -> None:
        if self._prepare is not None:
            self._prepare()
        if self.outcome is None:
            if self._relocalise is not None:
                self._relocalise()
            self.outcome = self._apply(self._m, gate=self._gate, bias=self._bias)
        elif self.outcome.accepted:
            if self._relocalise is not None:
                self._relocalise()
            self._apply(self._m, gate=False, bias=self._bias)


class Eskf(FilterBookkeeping):
    """Error-state Kalman filter; implements :class:`~.interface.MotionFilter`."""

    applies_updates_at_their_time = True

    def __init__(self, cfg: FusionConfig | None = None, imu_mount: Mount | None = None) -> None:
        self.cfg = cfg or FusionConfig()
        c = self.cfg
        self._imu = ImuFrameAdapter(imu_mount)
        self._gate = LaserGate(c.gate)
        self._tracker = StatusTracker(c)
        self._stats = FilterStats()

        # Per-second noise densities (σ² per sample at the reference rate → σ² · s).
        ref_dt = 1.0 / c.imu_noise_reference_rate_hz
        acc = np.asarray(c.accel_noise_sigma_m_s2) * c.imu_noise_scale
        acc_var = acc**2 + c.accel_quantisation_m_s2**2 / 12.0
        gyro = np.deg2rad(np.asarray(c.gyro_noise_sigma_deg_s)) * c.imu_noise_scale
        gyro_var = gyro**2 + np.deg2rad(c.gyro_quantisation_deg_s) ** 2 / 12.0
        self._acc_psd = acc_var * ref_dt
        self._gyro_psd = gyro_var * ref_dt
        self._bg_rw_var = deg(c.gyro_bias_random_walk_deg_s_sqrt_s) ** 2
        self._ba_rw_var = c.accel_bias_random_walk_m_s2_sqrt_s**2

        self._F = np.eye(STATE_SIZE)
        self._I = np.eye(STATE_SIZE)
        self._J_pose = np.zeros((6, STATE_SIZE))
        self._J_pose[0:3, POS] = np.eye(3)

        self._x = NominalState.zero()
        self._P = np.eye(STATE_SIZE)
        self._t = math.nan
        self._imu_t = math.nan
        """Time of the last IMU sample integrated (the state may have moved on to a
        measurement's time since), s."""
        self._f_last = np.array([0.0, 0.0, GRAVITY_M_S2])
        self._w_last = np.zeros(3)
        self._initialised = False
        self._steps = 0
        self._history: deque[_Event] = deque()
        self._tilt_counter = 0
        self._rejections_in_a_row = 0
        self._lagged_rp: NDArray[np.float64] | None = None
        self._euler_counter = 0
        self._euler_threshold = chi2_threshold(c.euler_update.chi2_probability, 2)
        self._H_euler = np.zeros((2, STATE_SIZE))
        self._euler_var_floor = deg(c.euler_update.sigma_deg) ** 2
        self._euler_var_est = np.full(2, 4.0 * self._euler_var_floor)
        self._R_euler = np.diag(self._euler_var_est)

        self._offset_p = np.zeros(3)
        self._offset_theta = np.zeros(3)
        self._offset_t = -math.inf
        self._recover_until = -math.inf
        self._reference_pose: Pose | None = None
        self._anchor_slots: dict[str, int] = {}
        self._source_accepted_t: dict[str, float] = {}
        self._bias_on = c.laser_bias.enabled and c.map_anchors
        self._monitor = ConsistencyMonitor(c.recovery)
        self._reacquire_due: dict[str, str] = {}
        """Scanner → reason code: its next measurement re-acquires (a lock-out was seen)."""
        self._events: deque[FusionEvent] = deque(maxlen=256)
        self._map_noise_added: set[int] = set()
        """Slots whose anchor already holds its map's own scan noise (``map_noise_in_anchor``)."""
        self._bias_floors: dict[int, list[float]] = {}
        """Slot → its laser bias's variance per pose axis at its last view."""
        self._bias_floor: list[float] | None = None
        """The output's variance floor per axis from all slots (``laser_bias.output_floor``)."""

    # ------------------------------------------------------------------ properties
    @property
    def nominal(self) -> NominalState:
        """A copy of the nominal state (for diagnostics and tests)."""
        return self._x.copy()

    @property
    def P(self) -> NDArray[np.float64]:
        """A copy of the (15 + 12 m, 15 + 12 m) error covariance (m scanner slots)."""
        return self._P.copy()

    @property
    def events(self) -> tuple[FusionEvent, ...]:
        """The latest recoveries (at most 256), oldest first; each also travels in the
        :class:`~.interface.UpdateReport` of the measurement that carried it out."""
        return tuple(self._events)

    def consistency(self) -> dict[str, SourceConsistency]:
        """Per scanner, the NIS and rejection statistics of its gated updates over the
        recovery window (per measured direction too)."""
        return self._monitor.summary()

    @property
    def anchor_slots(self) -> dict[str, int]:
        """Scanner name → slot (its anchor starts at 15 + 12 · slot, its laser bias 6 later)."""
        return dict(self._anchor_slots)

    # ------------------------------------------------------------------ set-up
    def initialise(
        self,
        t: float,
        imu_samples: ImuSample | Sequence[ImuSample],
        euler: NDArray[np.float64] | None = None,
    ) -> None:
        """Level from the averaged accelerometer (or the on-chip Euler angles), yaw 0,
        position 0, velocity 0 (σ ``initial_velocity_sigma_m_s``), biases 0."""
        samples = [imu_samples] if isinstance(imu_samples, ImuSample) else list(imu_samples)
        if not samples:
            raise ValueError("initialise needs at least one IMU sample")
        c = self.cfg
        body = [self._imu.body(s) for s in samples]
        if euler is None and samples[-1].euler is not None:
            euler = samples[-1].euler
        if euler is not None:
            rpy = matrix_to_rpy(self._imu.body_attitude_from_euler(np.asarray(euler)))
            roll, pitch = float(rpy[0]), float(rpy[1])
            tilt_sigma = deg(c.initial_tilt_sigma_euler_deg)
        else:
            f = np.mean([b[0] for b in body], axis=0)
            roll = math.atan2(f[1], f[2])
            pitch = math.atan2(-f[0], math.hypot(f[1], f[2]))
            tilt_sigma = deg(c.initial_tilt_sigma_deg)
        self._x = NominalState.zero()
        self._x.R = rot_z(0.0) @ rpy_to_matrix(roll, pitch, 0.0)
        P = np.zeros((STATE_SIZE, STATE_SIZE))
        P[POS, POS] = np.eye(3) * 1.0
        P[VEL, VEL] = np.eye(3) * c.initial_velocity_sigma_m_s**2
        P[ATT, ATT] = np.diag([tilt_sigma**2, tilt_sigma**2, deg(c.reference_yaw_sigma_deg) ** 2])
        P[GYRO_BIAS, GYRO_BIAS] = np.eye(3) * deg(c.initial_gyro_bias_sigma_deg_s) ** 2
        P[ACCEL_BIAS, ACCEL_BIAS] = np.eye(3) * c.initial_accel_bias_sigma_m_s2**2
        self._P = P
        self._anchor_slots.clear()
        self._map_noise_added.clear()
        self._bias_floors.clear()
        self._bias_floor = None
        self._sync_size()
        self._t = self._imu_t = float(t)
        self._f_last, self._w_last = body[-1]
        self._initialised = True
        self._history.clear()
        self._push_event(self._f_last, self._w_last)

    def set_reference(self, t: float) -> None:
        """The first laser scan's time: position and yaw become zero there (at ``t`` itself if
        it lies in the history, else at the current state)."""
        if not self._initialised:
            raise RuntimeError("set_reference before initialise")
        self._tracker.reset_reference(float(t))
        if not self._at_time(float(t), self._reset_to_reference):
            # Older than the history: zero at the current state instead.
            self._reset_to_reference()
            self._push_event(self._f_last, self._w_last, action=self._reset_to_reference)
        self._offset_p[:] = 0.0
        self._offset_theta[:] = 0.0
        self._recover_until = -math.inf
        self._source_accepted_t.clear()
        self._monitor.reset()
        self._reacquire_due.clear()
        self._reference_pose = self._pose_at(self._t, extrapolate=0.0)

    def _reset_to_reference(self) -> None:
        c = self.cfg
        yaw = float(matrix_to_rpy(self._x.R)[2])
        Rz = rot_z(-yaw)
        self._x.R = orthonormalise(Rz @ self._x.R)
        self._x.p[:] = 0.0
        self._x.v[:] = 0.0
        T = np.eye(self._P.shape[0])
        T[ATT, ATT] = Rz
        P = T @ self._P @ T.T
        for block in (POS, VEL):
            P[block, :] = 0.0
            P[:, block] = 0.0
        P[ErrorIdx.THZ, :] = 0.0
        P[:, ErrorIdx.THZ] = 0.0
        P[POS, POS] = np.eye(3) * c.reference_position_sigma_m**2
        P[VEL, VEL] = np.eye(3) * c.initial_velocity_sigma_m_s**2
        P[ErrorIdx.THZ, ErrorIdx.THZ] = deg(c.reference_yaw_sigma_deg) ** 2
        self._P = P

    # ------------------------------------------------------------------ prediction
    def predict_to(self, imu: ImuSample) -> None:
        """Integrate from the current state time to ``imu.t`` (auto-initialises on the first
        sample). dt ≤ 0 and non-finite samples are dropped; a gap over ``max_imu_gap_s`` is
        coasted at constant velocity with the covariance grown over the gap."""
        if not self._initialised:
            self.initialise(imu.t, imu)
            return
        if not (np.isfinite(imu.accel).all() and np.isfinite(imu.gyro).all()):
            self._stats.imu_rejected += 1
            return
        dt = float(imu.t) - self._t
        if not dt > 0.0:
            self._stats.imu_rejected += 1
            return
        f, w = self._imu.body(imu)
        if dt > self.cfg.max_imu_gap_s:
            self._stats.imu_gaps += 1
            self._coast_gap(dt)
            self._t = self._imu_t = float(imu.t)
            self._f_last, self._w_last = f, w
            self._push_event(f, w, gap=True)
            return
        f_mid = 0.5 * (f + self._f_last)
        w_mid = 0.5 * (w + self._w_last)
        self._propagate(dt, f_mid, w_mid)
        sample_interval = float(imu.t) - self._imu_t
        self._t = self._imu_t = float(imu.t)
        self._f_last, self._w_last = f, w
        self._stats.imu_samples += 1
        tilt_f = tilt_w = None
        if self.cfg.tilt_update.enabled:
            self._tilt_counter += 1
            if self._tilt_counter >= self.cfg.tilt_update.every_n_samples:
                self._tilt_counter = 0
                if self._tilt_update(f, w):
                    tilt_f, tilt_w = f, w
        euler = None
        if imu.euler is not None and self.cfg.euler_update.enabled:
            euler = self._euler_step(imu.euler, sample_interval)
        self._push_event(f_mid, w_mid, tilt_f=tilt_f, tilt_w=tilt_w, euler=euler)

    def _propagate(self, dt: float, f: NDArray[np.float64], w: NDArray[np.float64]) -> None:
        x = self._x
        _propagate_kernel(
            x.p, x.v, x.R, x.b_g, x.b_a, self._P, self._F, f, w, dt,
            self._acc_psd, self._gyro_psd, self._bg_rw_var, self._ba_rw_var,
        )
        self._steps += 1
        if self._steps % _ORTHONORMALISE_EVERY == 0:
            x.R = orthonormalise(x.R)

    def _coast_gap(self, dt: float) -> None:
        """No IMU data over ``dt``: constant velocity and attitude, covariance grown as if the
        acceleration were unknown with σ = ``initial_velocity_sigma_m_s`` per second."""
        x = self._x
        x.p += x.v * dt
        n = self._P.shape[0]
        F = np.eye(n)
        F[0, 3] = F[1, 4] = F[2, 5] = dt
        Q = np.zeros((n, n))
        q = self.cfg.initial_velocity_sigma_m_s**2
        Q[VEL, VEL] = np.eye(3) * q
        Q[POS, POS] = np.eye(3) * q * dt * dt / 3.0
        Q[ATT, ATT] = np.eye(3) * (self._gyro_psd.max() + self._bg_rw_var) * dt
        self._P = F @ self._P @ F.T + Q

    # ------------------------------------------------------------------ history
    def _push_event(
        self,
        f: NDArray[np.float64],
        w: NDArray[np.float64],
        *,
        gap: bool = False,
        measurement: PoseMeasurement | None = None,
        tilt_f: NDArray[np.float64] | None = None,
        tilt_w: NDArray[np.float64] | None = None,
        action: Callable[[], None] | None = None,
        euler: tuple[NDArray[np.float64], NDArray[np.float64]] | None = None,
    ) -> None:
        if gap:
            self._history.clear()
        self._history.append(
            _Event(self._t, f, w, self._f_last, self._w_last, self._x.copy(), self._P.copy(),
                   measurement, tilt_f, tilt_w, action, euler)
        )
        horizon = self._t - self.cfg.delay_buffer_s
        while len(self._history) > 1 and self._history[1].t <= horizon:
            self._history.popleft()

    def _at_time(self, t: float, action: Callable[[], None]) -> bool:
        """Run ``action`` on the state at time ``t``: extrapolate (t ≥ now) or rewind, act and
        re-propagate through the later history. False if ``t`` is older than the history."""
        if t >= self._t:
            if t > self._t:
                self._propagate(t - self._t, self._f_last, self._w_last)
                self._t = t
            action()
            self._push_event(self._f_last, self._w_last, action=action)
            return True
        history = self._history
        index = None
        for i in range(len(history) - 1, -1, -1):
            if history[i].t <= t:
                index = i
                break
        if index is None:
            return False
        base = history[index]
        later = [history[j] for j in range(index + 1, len(history))]
        for _ in range(len(later)):
            history.pop()
        self._x = base.x.copy()
        self._P = base.P.copy()
        self._sync_size()
        self._t = base.t
        # The part of the step before t uses the sample held at the base event, exactly as if
        # the measurement had arrived on time (then the rest of the step is re-run as before).
        f, w = base.held_f, base.held_w
        if t > self._t:
            self._propagate(t - self._t, f, w)
            self._t = t
        action()
        history.append(
            _Event(t, f, w, f, w, self._x.copy(), self._P.copy(), action=action)
        )
        for event in later:
            if event.t > self._t:
                self._propagate(event.t - self._t, event.f, event.w)
                self._stats.replayed_samples += 1
                self._t = event.t
            if event.action is not None:
                event.action()
            if event.tilt_f is not None and event.tilt_w is not None:
                self._tilt_update(event.tilt_f, event.tilt_w, count=False)
            if event.euler is not None:
                self._euler_apply(*event.euler)
            event.x = self._x.copy()
            event.P = self._P.copy()
            history.append(event)
        return True

    # ------------------------------------------------------------------ map anchors
    def anchor_map(
        self, source: str, t: float, prior_pose: NDArray[np.float64] | None = None
    ) -> None:
        """Scanner ``source`` built its landmark map at ``t`` from the prior ``pose(t)``: clone
        the error of that prior into a map anchor (see the module docstring).

        Call it right after the map is built and before that scanner's first update (the
        prior is re-read here, so the state must not have changed in between). The clone is
        taken from the state at ``t`` itself (history rewind and replay, like a late
        measurement); ``t`` older than the history clones the current state. A second call for
        the same source (its map was rebuilt) replaces that source's anchor.

        ``prior_pose`` (6,) (x, y, z, roll, pitch, yaw; m, rad): the pose the map was built
        with at ``t``, when the caller knows it (e.g. the scan's prior moved to the mean beam
        time of the map's landmarks); default ``pose(t)``.
        """
        if not self._initialised or not self.cfg.map_anchors:
            return
        if prior_pose is None:
            prior = self.pose(float(t))
            prior_pose = np.concatenate([prior.position, prior.rpy])
        else:
            prior_pose = np.asarray(prior_pose, dtype=float).reshape(6).copy()
        slot = self._anchor_slots.setdefault(source, len(self._anchor_slots))
        self._map_noise_added.discard(slot)

        def action() -> None:
            self._clone_anchor(slot, prior_pose)

        if not self._at_time(float(t), action):
            action()
            self._push_event(self._f_last, self._w_last, action=action)

    def scan_offset(self, source: str, t: float) -> NDArray[np.float64]:
        """(6,) the measurement model's ``pose − a − b`` (``source``'s anchor and laser bias,
        zero before its map is anchored) taken from the state, where the output adds the
        part of the last correction it still blends in: the output's blend plus ``a + b``."""
        offset = np.zeros(6)
        decay = self._offset_decay(float(t)) if self._initialised else 0.0
        if decay > 0.0:
            offset[:3] = decay * self._offset_p
            # Small-angle: the blend is a rotation of at most the last correction's size.
            offset[3:] = decay * self._offset_theta
        slot = self._anchor_slots.get(source)
        x = self._x
        if slot is not None and slot < x.anchors.shape[0]:
            offset += x.anchors[slot] + x.laser_bias[slot]
        return offset

    def _clone_anchor(self, slot: int, prior_pose: NDArray[np.float64]) -> None:
        """Anchor = true pose − ``prior_pose`` at the current state: nominal part
        ``pose(x) − prior_pose``, error part ``J δx`` with its full cross-covariance."""
        x = self._x
        rpy = matrix_to_rpy(x.R)
        nominal = np.concatenate([x.p, rpy]) - prior_pose
        nominal[3:] = wrap_angle(nominal[3:])
        count = x.anchors.shape[0]
        if slot >= count:
            # Grow; slots between (anchored later in time, but created earlier in a replay's
            # order) stay inert placeholders — zero value, zero covariance — until their clone.
            n = self._P.shape[0]
            grow = SLOT_SIZE * (slot + 1 - count)
            grown = np.zeros((n + grow, n + grow))
            grown[:n, :n] = self._P
            self._P = grown
            rows = np.zeros((slot + 1 - count, ANCHOR_SIZE))
            x.anchors = np.vstack([x.anchors, rows])
            x.laser_bias = np.vstack([x.laser_bias, rows])
            x.bias_pose = np.vstack([x.bias_pose, rows])
            x.map_view = np.vstack([x.map_view, rows])
            self._sync_size()
        J = np.zeros_like(self._J_pose)
        J[0:3, POS] = np.eye(3)
        J[3:6, ATT] = rpy_from_global_error_jacobian(rpy)
        P = self._P
        bias = laser_bias_block(slot)
        # The map is this scan: its bias relative to the map is zero, exactly.
        P[bias, :] = 0.0
        P[:, bias] = 0.0
        PJt = P @ J.T
        block = anchor_block(slot)
        P[block, :] = PJt.T
        P[:, block] = PJt
        P[block, block] = J @ PJt
        x.anchors[slot] = nominal
        x.laser_bias[slot] = 0.0
        # The map's own view: its first measurement reads ≈ 0 there (a prior-placed map reads
        # its prior pose; the first step then comes one motion_step_m later at most).
        x.bias_pose[slot] = np.concatenate([x.p, rpy]) - nominal
        x.map_view[slot] = x.bias_pose[slot]

    def _sync_size(self) -> None:
        """Resize the scratch matrices to the error state's current size."""
        n = self._P.shape[0]
        if self._I.shape[0] == n:
            return
        self._I = np.eye(n)
        self._J_pose = np.zeros((6, n))
        self._J_pose[0:3, POS] = np.eye(3)
        self._H_euler = np.zeros((2, n))

    # ------------------------------------------------------------------ laser update
    def _update(self, m: PoseMeasurement) -> UpdateReport:
        reason = self._rejection_reason(m)
        if reason is not None:
            return _rejected(m, reason)
        if m.t > self._t:
            # Integrate up to the measurement first (with the held sample, as a late one is
            # rewound to), so that the correction below compares the state at one instant
            # rather than including the motion in between.
            self._propagate(m.t - self._t, self._f_last, self._w_last)
            self._t = m.t
            self._push_event(self._f_last, self._w_last)
        now = self._t
        coasting = self._tracker.coasting(now)
        # Re-localise once per coast: after LOST, or when the coasted state drifted past its
        # own covariance so that the gate would lock the measurements out for good.
        lost = coasting and (
            self.status is PoseStatus.LOST
            or self._rejections_in_a_row >= self.cfg.relocalise_after_rejections
        )
        if self._gate.mode == "fixed_7cm" and not lost and not self._gate.fixed_jump_passes(m):
            return _rejected(m, "fixed_jump", rows=m.z.shape[0])

        # A lock-out seen on this scanner's previous measurements (consistency monitor):
        # re-open the states it points at and apply this one ungated.
        reason: str | None = None
        relocalise: Callable[[], None] | None = None
        reopened: tuple[str, ...] = ()
        axes: tuple[int, ...] = ()
        if lost:
            reason = REASON_LOST if self.status is PoseStatus.LOST else REASON_COAST
            relocalise = self._relocalise
            reopened = ("position", "velocity", "accel_bias")
        elif m.source in self._reacquire_due:
            reason = self._reacquire_due.pop(m.source)
            axes = self._monitor.inconsistent_axes(m.source)
            reopened = self._reacquired_states(m.source, axes)

            def relocalise() -> None:
                self._reacquire(m.source, axes)

        before_p, before_R = self._output_state(now)
        state_p_before = self._x.p.copy()
        update = _LaserUpdate(
            self._apply, m, bias=self._bias_terms(m),
            gate=self._gate.mode == "chi2" and relocalise is None,
            relocalise=relocalise, prepare=self._map_noise_action(m),
        )
        if not self._at_time(m.t, update):
            return _rejected(m, "stale")
        outcome = update.outcome
        assert outcome is not None  # _at_time ran the update once
        if math.isfinite(outcome.threshold):
            self._monitor.record(m.source, m.t, outcome.accepted, outcome.y, outcome.S, m.H,
                                 m.R)
        event = None
        if reason is not None and outcome.accepted:
            event = self._recovery_event(m, reason, reopened, axes)
        report = outcome.report(m, event)
        if not outcome.accepted:
            # Rejected: the state is unchanged but the history now holds a no-op event.
            self._rejections_in_a_row += 1
            due = self._monitor.lockout(m.source, m.t)
            if due is not None:
                self._reacquire_due[m.source] = due
            return report
        self._rejections_in_a_row = 0
        self._tracker.accepted(m.t)
        self._smooth_output(m, now, coasting or event is not None, before_p, before_R,
                            state_p_before)
        return report

    def _map_noise_action(self, m: PoseMeasurement) -> Callable[[], None] | None:
        """At a slot's first measurement: add the map's own noise to its anchor.

        The map is one scan, so that scan's error (white noise and the systematic range
        error of that view, ``R`` in pose components, ``H⁺ R H⁺ᵀ``) is frozen into the map
        and never averages out; the anchor's clone holds only the prior's error. Without it
        the filter averages every later scan as if the map were exact, and the output's σ
        shrinks below that frozen offset (issue 11: a steady 0.5 cm heave error with
        σ_z ≈ 0.1 cm on the sleds). None when nothing is to be added."""
        if not self.cfg.map_noise_in_anchor:
            return None
        slot = self._anchor_slots.get(m.source)
        if slot is None or slot in self._map_noise_added or slot >= self._x.anchors.shape[0]:
            return None
        self._map_noise_added.add(slot)
        H_pinv = np.linalg.pinv(np.asarray(m.H, dtype=float))
        frozen = H_pinv @ np.asarray(m.R, dtype=float) @ H_pinv.T
        frozen = 0.5 * (frozen + frozen.T)
        block = anchor_block(slot)

        def add() -> None:
            # A rewind may restore a state from before the clone (no slot yet): nothing to add.
            if slot < self._x.anchors.shape[0]:
                self._P[block, block] += frozen

        return add

    def _recovery_event(
        self, m: PoseMeasurement, reason: str, reopened: tuple[str, ...],
        axes: tuple[int, ...] = (),
    ) -> FusionEvent:
        """Book a recovery that ``m`` carried out (module docstring, "Status and recovery")."""
        before = self._monitor.summary().get(m.source)
        rejected = self._monitor.in_a_row(m.source)
        self._monitor.recovered(m.source, m.t)
        self._stats.recoveries[reason] = self._stats.recoveries.get(reason, 0) + 1
        data: dict[str, object] = {
            "reopened": list(reopened), "rejected_in_a_row": rejected,
            "inconsistent_axes": [AXIS_NAMES[a] for a in axes],
        }
        if before is not None:
            data["rejected_share"] = round(before.rejected_share, 3)
            data["nis_per_axis"] = {a: round(v, 2) for a, v in before.per_axis_nis.items()}
        event = FusionEvent(
            t=float(m.t), kind="recovery", reason=reason, source=m.source,
            message=f"{m.source}: re-acquired ({reason}), re-opened {', '.join(reopened)}",
            data=data,
        )
        self._events.append(event)
        return event

    def _rejection_reason(self, m: PoseMeasurement) -> str | None:
        """Why ``m`` cannot be applied at all (see :attr:`UpdateReport.reason`), else None."""
        reason = unusable_measurement(m, initialised=self._initialised,
                                      reference_t=self._tracker.reference_t)
        if reason is not None:
            return reason
        if m.t > self._t + self.cfg.max_extrapolation_s:
            return "future"
        if m.t < self._t - self.cfg.delay_buffer_s - 1e-9 or (
            m.t < self._t and self._history and m.t < self._history[0].t
        ):
            return "stale"
        return None

    def _smooth_output(
        self,
        m: PoseMeasurement,
        now: float,
        after_coast: bool,
        before_p: NDArray[np.float64],
        before_R: NDArray[np.float64],
        state_p_before: NDArray[np.float64],
    ) -> None:
        """After an accepted ``m``: when updates return from a coast, fold the state's snap
        into the output offset instead of showing it (module docstring, "Status and
        recovery")."""
        # One scanner back after a gap (the other kept the filter OK): the axes only it
        # measures (heave, pitch for the vertical one) coasted on the IMU meanwhile and snap
        # back now, which the output must not show as a jump either.
        source_returned = (
            m.t - self._source_accepted_t.get(m.source, m.t) > self.cfg.degraded_after_s
        )
        self._source_accepted_t[m.source] = max(m.t, self._source_accepted_t.get(m.source, m.t))
        if after_coast or source_returned:
            self._recover_until = now + self.cfg.output_smoothing_window_s
        if self.cfg.output_smoothing_time_constant_s <= 0 or now > self._recover_until:
            return
        correction = float(np.abs(self._x.p - state_p_before).max())
        if correction > self.cfg.output_smoothing_extend_above_m:
            # Still re-converging after the coast: keep absorbing.
            self._recover_until = max(self._recover_until, now + self.cfg.output_smoothing_window_s)
        self._absorb_correction(now, before_p, before_R)

    def _bias_terms(self, m: PoseMeasurement) -> _BiasTerms | None:
        """What the laser-bias model needs from ``m``, computed once per measurement (a late
        measurement is re-applied on every rewind). None (the whole R as white noise) until
        the pose is OK: before that the scans are de-skewed and levelled with a prior whose
        velocity and tilt are still unknown, an error that is neither white nor the sensor's
        pattern and that only the full R covers."""
        if not self._bias_on or m.R_systematic is None or self.status is not PoseStatus.OK:
            return None
        white, pose_cov, H_pinv = split_systematic(
            np.ascontiguousarray(m.H, dtype=np.float64),
            np.ascontiguousarray(m.R, dtype=np.float64),
            np.ascontiguousarray(m.R_systematic, dtype=np.float64),
        )
        row_weight = np.ones(m.z.shape[0])
        row_weight[list(m.angular_rows)] = self.cfg.laser_bias.rotation_length_m
        return _BiasTerms(np.ascontiguousarray(white), pose_cov, H_pinv, row_weight)

    def _apply(
        self, m: PoseMeasurement, *, gate: bool, bias: _BiasTerms | None = None
    ) -> _UpdateOutcome:
        """Error-state update with measurement ``m`` at the current state (module docstring,
        "Laser updates"); the state changes only if the outcome is accepted."""
        x = self._x
        rpy = matrix_to_rpy(x.R)
        pose = np.concatenate([x.p, rpy])
        # J = ∂pose/∂δx: the identity on δp, ∂rpy/∂δθ on δθ.
        J = self._J_pose
        J[3:6, ATT] = rpy_from_global_error_jacobian(rpy)
        P = self._P
        R = np.ascontiguousarray(m.R, dtype=np.float64)
        slot = self._anchor_slots.get(m.source)
        # In a history replay, a map anchored after the measurement's time has no slot yet.
        anchored = slot is not None and slot < x.anchors.shape[0]
        step = None
        if anchored:
            # The scanner's map is off by its anchor and its scans by their bias:
            # z = H (pose − a − b), ∂z/∂δa = ∂z/∂δb = −H.
            pose = pose - x.anchors[slot] - x.laser_bias[slot]
            J = J.copy()
            J[:, anchor_block(slot)] = -np.eye(ANCHOR_SIZE)
            if bias is not None:
                J[:, laser_bias_block(slot)] = -np.eye(ANCHOR_SIZE)
                step = self._decorrelated_bias(slot, m, bias)
                if step is not None:
                    P = step[1]
                R = bias.R_white
        # y = z − H·pose (angle rows wrapped to ±π)
        y = m.z - m.H @ pose
        if m.angular_rows:
            rows = list(m.angular_rows)
            y[rows] = wrap_angle(y[rows])
        # H = H_pose · J (the measurement rows on the error state)
        H = np.ascontiguousarray(m.H @ J)
        # S = HPHᵀ + R,  K = PHᵀS⁻¹,  NIS = yᵀS⁻¹y,  δx = K y,
        # P = (I − KH) P (I − KH)ᵀ + K R Kᵀ (Joseph form), all in one compiled call.
        dx, P_new, S, K, nis, ok = kalman_update(P, H, R, np.ascontiguousarray(y))
        if not ok:  # S singular: nothing else is meaningful
            return _UpdateOutcome(y=y, S=S, K=None, nis=math.nan, accepted=False)
        threshold = math.nan
        if gate:
            if bias is not None and self.cfg.gate.systematic_in_gate:
                # Gate with the R the scatter has: S_gate = S + (R − R_white), NIS = yᵀS_gate⁻¹y
                S = S + (m.R - R)
                nis = float(y @ np.linalg.solve(S, y))
            # accept if NIS ≤ χ²(p, k)
            passed, threshold = self._gate.chi2_passes(m.source, nis, m.z.shape[0])
            if not passed:
                return _UpdateOutcome(y=y, S=S, K=K, nis=nis, threshold=threshold, accepted=False)
        self._P = P_new
        if bias is not None and anchored and self.cfg.laser_bias.output_floor:
            self._note_bias_floor(slot, m, bias)
        if step is not None:
            # b ← φ b, and the view the next step is measured from moves on.
            x.laser_bias[slot] *= step[0]
            x.bias_pose[slot] += step[2]
        # x ← x ⊕ δx, then P ← G P Gᵀ with the reset Jacobian G = I + [½ δθ]×.
        self._inject(dx)
        return _UpdateOutcome(y=y, S=S, K=K, nis=nis, threshold=threshold, accepted=True)

    def _note_bias_floor(self, slot: int, m: PoseMeasurement, bias: _BiasTerms) -> None:
        """The laser bias's variance at ``m``'s view, ``(1 − e^(−d/L)) Σ`` (d the view's
        distance from the map's), per axis, as a floor under the output's covariance
        (``laser_bias.output_floor``).

        The bias state steps along the view's *path*, so a vessel moving back and forth
        decorrelates it on every swing, and the filter averages what is one bias at one
        view (the same view gives the same error) as if it were fresh noise. On the
        jacket the surge error grew to 0.7 cm as the vessel drifted 0.8 m while σ_x said
        0.2 cm. Stepping along the distance instead made the filter believe a constant
        bias and was worse (README). What the IMU cannot separate from the pose, the slow
        part of the bias, is at least this floor."""
        length = self.cfg.laser_bias.correlation_length_m
        grown = 1.0 - math.exp(-self._view_distance(slot, m, bias) / length)
        self._bias_floors[slot] = (grown * np.diag(bias.pose_cov)).tolist()
        # Per axis, the scanners that see it combine as information (marginals: a floor,
        # not a second filter; six floats, not a 6×6 inverse, on every update).
        floor = []
        for a in range(6):
            information = sum(1.0 / f[a] for f in self._bias_floors.values() if f[a] > 0.0)
            floor.append(1.0 / information if information > 0.0 else 0.0)
        self._bias_floor = floor

    def _view_distance(self, slot: int, m: PoseMeasurement, bias: _BiasTerms) -> float:
        """How far ``m``'s view is from where the slot's map was built, m (angles times
        ``rotation_length_m``)."""
        return float(np.linalg.norm(bias.row_weight * _view_offset(m, self._x.map_view[slot])))

    def _decorrelated_bias(
        self, slot: int, m: PoseMeasurement, bias: _BiasTerms
    ) -> tuple[float, NDArray[np.float64], NDArray[np.float64]] | None:
        """The Gauss–Markov step of a slot's laser bias once the scanner's view has moved
        ``motion_step_m`` since its last step: ``b ← φ b``, ``P_bb ← φ² P_bb + (1 − φ²) g Σ``
        with φ = e^(−s/L) for the step s, and g = 1 − e^(−d/L) for the distance d of the view
        from the map's: the bias is zero where the map was built and can only grow with the
        distance from there, up to Σ, the measurement's ``R_systematic`` in pose components.
        Distances are along the measurement's rows (angles times ``rotation_length_m``).

        The view is what the measurement says (where the scanner sees its landmarks from), not
        the filter's own corrections, and its noise does not add up below the step. Returns φ,
        the covariance to update (a copy: a rejected measurement leaves the state as it was)
        and the step of the slot's view; None if the view has not moved far enough."""
        x = self._x
        moved = _view_offset(m, x.bias_pose[slot])
        s = float(np.linalg.norm(bias.row_weight * moved))
        if s < self.cfg.laser_bias.motion_step_m:
            return None
        length = self.cfg.laser_bias.correlation_length_m
        d = self._view_distance(slot, m, bias)
        phi = math.exp(-s / length)
        P = self._P.copy()
        block = laser_bias_block(slot)
        P[block, :] *= phi
        P[:, block] *= phi
        P[block, block] += (1.0 - phi * phi) * (1.0 - math.exp(-d / length)) * bias.pose_cov
        return phi, P, bias.H_pinv @ moved

    def _inject(self, dx: NDArray[np.float64]) -> None:
        x = self._x
        x.p += dx[POS]
        x.v += dx[VEL]
        dtheta = dx[ATT]
        x.R = exp_so3(dtheta) @ x.R
        x.b_g += dx[GYRO_BIAS]
        x.b_a += dx[ACCEL_BIAS]
        if x.anchors.shape[0]:
            slots = dx[ANCHOR_START:].reshape(-1, SLOT_SIZE)
            x.anchors += slots[:, :ANCHOR_SIZE]
            x.laser_bias += slots[:, LASER_BIAS_OFFSET:]
        rotate_attitude_error(self._P, np.ascontiguousarray(dtheta))

    def _relocalise(self) -> None:
        """After LOST (or a coast that drifted past the gate): forget the position, velocity and
        accelerometer-bias correlations and re-open their covariance."""
        c = self.cfg
        P = self._P
        for block, var in (
            (POS, 1.0),
            (VEL, c.initial_velocity_sigma_m_s**2),
            (ACCEL_BIAS, c.initial_accel_bias_sigma_m_s2**2),
        ):
            P[block, :] = 0.0
            P[:, block] = 0.0
            P[block, block] = np.eye(3) * var

    def _reacquire(self, source: str, axes: tuple[int, ...]) -> None:
        """After a gate lock-out of ``source`` (:mod:`.consistency`) that another scanner
        kept from becoming a coast: re-open position and velocity, the yaw and the z gyro
        bias (and roll, pitch with their gyro and the accelerometer biases when the locked-out
        rows include roll or pitch: ``axes``), and loosen ``source``'s map anchor. Each
        re-opened state forgets its correlations; a bias gets a σ that covers its learned
        value as well as the prior (the learned value is what is suspect).

        The velocity grows only by what the accelerometer bias prior builds over the
        monitor's window, ``b · window_s``, not back to the start-up σ: an IMU does not lose
        the velocity in a lock-out of seconds, and re-opened to 1 m/s it took its value from
        the next two noisy position fixes 40 ms apart (seed 2's platform 3 sea 1: 0.6 m/s,
        then a second lock-out and 1 m of position error before the map was rebuilt)."""
        c = self.cfg
        r = c.recovery
        x = self._x
        P = self._P
        bg_prior = deg(c.initial_gyro_bias_sigma_deg_s)
        velocity_growth = (c.initial_accel_bias_sigma_m_s2 * r.window_s) ** 2
        reopen: list[tuple[int, float]] = [
            *((int(i), r.position_sigma_m**2) for i in range(POS.start, POS.stop)),
            *((int(i), float(P[i, i]) + velocity_growth) for i in range(VEL.start, VEL.stop)),
        ]
        gravity_axes = 3 in axes or 4 in axes
        angles = (0, 1, 2) if gravity_axes else (2,)
        for k in angles:
            reopen.append((ATT.start + k, deg(r.attitude_sigma_deg) ** 2))
            reopen.append((GYRO_BIAS.start + k, bg_prior**2 + float(x.b_g[k]) ** 2))
        if gravity_axes:
            ba_prior = c.initial_accel_bias_sigma_m_s2
            for k in range(3):
                reopen.append((ACCEL_BIAS.start + k, ba_prior**2 + float(x.b_a[k]) ** 2))
        for i, var in reopen:
            P[i, :] = 0.0
            P[:, i] = 0.0
            P[i, i] = var
        slot = self._anchor_slots.get(source)
        if slot is not None and slot < x.anchors.shape[0]:
            block = anchor_block(slot)
            loosen = np.array([r.anchor_sigma_m] * 3 + [deg(r.anchor_sigma_deg)] * 3) ** 2
            P[block, block] += np.diag(loosen)

    def _reacquired_states(self, source: str, axes: tuple[int, ...]) -> tuple[str, ...]:
        """Names of what :meth:`_reacquire` re-opens, for the event."""
        gravity_axes = 3 in axes or 4 in axes
        names = ["position", "velocity"]
        names += ["attitude", "gyro_bias", "accel_bias"] if gravity_axes else ["yaw",
                                                                               "gyro_bias_z"]
        if source in self._anchor_slots:
            names.append(f"anchor:{source}")
        return tuple(names)

    def _euler_step(
        self, euler: NDArray[np.float64], dt: float
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]] | None:
        """On-chip roll/pitch as a measurement of the lagged attitude.

        The chip reports its attitude through a first-order lag (``lag_s``), so the filter
        lags its own roll/pitch the same way and compares those; the difference is the lagged
        attitude error, taken as the current one (attitude errors change slowly).
        """
        c = self.cfg.euler_update
        R = self._x.R
        own = np.array([math.atan2(R[2, 1], R[2, 2]), math.asin(max(-1.0, min(1.0, -R[2, 0])))])
        if self._lagged_rp is None:
            self._lagged_rp = own
        elif c.lag_s > 0:
            alpha = 1.0 - math.exp(-dt / c.lag_s)
            self._lagged_rp += alpha * (own - self._lagged_rp)
        else:
            self._lagged_rp = own
        self._euler_counter += 1
        if self._euler_counter < c.every_n_samples:
            return None
        self._euler_counter = 0
        if self._imu.identity:
            measured = np.asarray(euler[:2], dtype=float)
        else:
            measured = matrix_to_rpy(self._imu.body_attitude_from_euler(np.asarray(euler)))[:2]
        own_rpy = matrix_to_rpy(R)
        y = wrap_angle(measured - self._lagged_rp)
        J = rpy_from_global_error_jacobian(own_rpy)[:2]
        if not self._euler_apply(y, J, gate=True):
            self._stats.euler_rejected += 1
            return None
        self._stats.euler_updates += 1
        return y, J

    def _euler_apply(
        self, y: NDArray[np.float64], J: NDArray[np.float64], gate: bool = False
    ) -> bool:
        H = self._H_euler
        H[:, ATT] = J
        c = self.cfg.euler_update
        R = self._R_euler
        # y given; S = HPHᵀ + R, K = PHᵀS⁻¹, Joseph-form P, δx = K y (see _apply)
        dx, P_new, S, _, nis, ok = kalman_update(self._P, H, R, np.ascontiguousarray(y))
        if not ok:
            return False
        if gate:
            if nis > self._euler_threshold:
                return False
            if c.adaptive:
                # Innovation-based estimate of the on-chip error, E[y²] = H P Hᵀ + R, from
                # accepted innovations only (a disturbance must not open its own gate).
                sample = np.maximum(y * y - (np.diag(S) - np.diag(R)), 0.0)
                self._euler_var_est += (sample - self._euler_var_est) / c.adaptive_updates
                self._R_euler = np.diag(np.maximum(self._euler_var_est, self._euler_var_floor))
        self._P = P_new
        self._inject(dx)
        # The lagged copy moves with the state's correction, else the same error is re-fed.
        if self._lagged_rp is not None:
            self._lagged_rp += J @ dx[ATT]
        return True

    def _tilt_update(
        self, f: NDArray[np.float64], w: NDArray[np.float64], count: bool = True
    ) -> bool:
        """Accelerometer as gravity direction: ``f = g Rᵀ e_z + b_a + n`` when quiet."""
        c = self.cfg.tilt_update
        deviation = abs(float(np.linalg.norm(f)) - GRAVITY_M_S2)
        if deviation > c.max_specific_force_error_m_s2 or np.linalg.norm(w) > deg(c.max_rate_deg_s):
            return False
        x = self._x
        # y = z − h(x), h(x) = g Rᵀ e_z + b_a
        h = GRAVITY_M_S2 * x.R[2, :] + x.b_a
        y = f - h
        # H = ∂h/∂δx: g Rᵀ [e_z]× on δθ, I on δb_a
        H = np.zeros((3, self._P.shape[0]))
        H[:, ATT] = GRAVITY_M_S2 * (x.R.T @ _EZ_SKEW)
        H[:, ACCEL_BIAS] = np.eye(3)
        sigma = GRAVITY_M_S2 * deg(c.sigma_deg) * (1.0 + c.adaptive_gain * deviation / GRAVITY_M_S2)
        R = np.eye(3) * sigma**2
        PHt = self._P @ H.T
        # S = HPHᵀ + R
        S = H @ PHt + R
        # K = PHᵀS⁻¹
        K = np.linalg.solve(S, PHt.T).T
        # P = (I − KH) P (I − KH)ᵀ + K R Kᵀ (Joseph form)
        IKH = self._I - K @ H
        P = IKH @ self._P @ IKH.T + K @ R @ K.T
        self._P = 0.5 * (P + P.T)
        # x ← x ⊕ K y
        self._inject(K @ y)
        if count:
            self._stats.tilt_updates += 1
        return True

    # ------------------------------------------------------------------ output
    def _offset_decay(self, t: float) -> float:
        tau = self.cfg.output_smoothing_time_constant_s
        if tau <= 0 or not math.isfinite(self._offset_t):
            return 0.0
        return math.exp(-max(t - self._offset_t, 0.0) / tau)

    def _output_state(self, t: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Output position and attitude at the current state time (with the offset)."""
        decay = self._offset_decay(t)
        p = self._x.p + decay * self._offset_p
        R = exp_so3(decay * self._offset_theta) @ self._x.R if decay > 0 else self._x.R.copy()
        return p, R

    def _absorb_correction(
        self, t: float, before_p: NDArray[np.float64], before_R: NDArray[np.float64]
    ) -> None:
        self._offset_p = before_p - self._x.p
        self._offset_theta = log_so3(before_R @ self._x.R.T)
        self._offset_t = t

    def _position_sigma(self) -> float:
        if not self._initialised:
            return math.inf
        return float(math.sqrt(max(self._P[0, 0], self._P[1, 1], self._P[2, 2])))

    def _position_sigmas(self) -> tuple[float, float, float]:
        if not self._initialised:
            return (math.inf, math.inf, math.inf)
        P = self._P
        return (math.sqrt(P[0, 0]), math.sqrt(P[1, 1]), math.sqrt(P[2, 2]))

    def pose(self, t: float | None = None) -> Pose:
        """The output at ``t`` (default: the last IMU sample). Within ``max_extrapolation_s``
        after the state time it extrapolates at constant velocity and rate."""
        if not self._initialised:
            return Pose(
                t=float("nan") if t is None else float(t), position=np.zeros(3), rpy=np.zeros(3),
                velocity=np.zeros(3), angular_rate=np.zeros(3),
                covariance=np.eye(6), status=PoseStatus.INITIALISING,
            )
        t = self._t if t is None else float(t)
        dt = min(max(t - self._t, 0.0), self.cfg.max_extrapolation_s)
        return self._pose_at(t, dt)

    def _pose_at(self, t: float, extrapolate: float) -> Pose:
        x = self._x
        rate = self._w_last - x.b_g
        decay = self._offset_decay(t)
        p = x.p + x.v * extrapolate + decay * self._offset_p
        R = x.R if extrapolate == 0.0 else x.R @ exp_so3(rate * extrapolate)
        if decay > 0.0:
            R = exp_so3(decay * self._offset_theta) @ R
        rpy = matrix_to_rpy(R)
        # The output pose depends on the core states only (position and attitude error).
        cov = pose_covariance(self._P, rpy_from_global_error_jacobian(rpy))
        if self._bias_floor is not None:
            cov = raise_variances(cov, self._bias_floor)
        status, unmeasured = self._tracker.judge(t, self._position_sigmas())
        return Pose(
            t=t, position=p, rpy=rpy, velocity=x.v.copy(), angular_rate=rate,
            covariance=self._tracker.axes.widen(cov, unmeasured, t),
            status=status, unmeasured=unmeasured,
        )


def _view_offset(m: PoseMeasurement, view: NDArray[np.float64]) -> NDArray[np.float64]:
    """How far ``m``'s view is from the pose-component ``view`` along its rows: ``z − H view``
    (k,), angle rows wrapped."""
    offset = m.z - m.H @ view
    if m.angular_rows:
        rows = list(m.angular_rows)
        offset[rows] = wrap_angle(offset[rows])
    return offset


def _rejected(m: PoseMeasurement, reason: str, *, rows: int = 0) -> UpdateReport:
    return UpdateReport(t=m.t, source=m.source, accepted=False, reason=reason, rows=rows)
