"""A small synthetic IMU + laser-pose generator for the fusion unit tests and the sine eval.

Not the project simulator (that renders scans); this only produces what the fusion stage
consumes: :class:`~lru_core.types.ImuSample` from an analytic trajectory (gravity, white
noise, constant biases, quantisation) and :class:`~lru_core.types.PoseMeasurement` rows
with white noise, plus :func:`run_filter`, which feeds a filter in delivery order the way an
orchestrator would.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from ..frames import GRAVITY_M_S2, matrix_to_rpy, rpy_to_matrix_batch, rot_z, wrap_angle
from ..types import ImuSample, PoseAxis, PoseMeasurement, PoseStatus
from ._so3 import log_so3
from .interface import MotionFilter, UpdateReport

TrajectoryFn = Callable[[NDArray[np.float64]], NDArray[np.float64]]

TABLE_5_1_ACCEL_SIGMA = (0.0065, 0.0131, 0.0476)
"""Thesis table 5.1 accelerometer white noise per sample at 100 Hz, m/s²."""
TABLE_5_1_GYRO_SIGMA_RAD_S = float(np.deg2rad(0.0732))
"""Thesis table 5.1 roll-rate noise, read as deg/s, in rad/s."""
BNO055_ACCEL_LSB = 0.01
"""BNO055 accelerometer resolution, m/s² (100 LSB per m/s²)."""
BNO055_GYRO_LSB = float(np.deg2rad(1.0 / 16.0))
"""BNO055 gyro resolution, rad/s (16 LSB per deg/s)."""


@dataclass(frozen=True)
class Trajectory:
    """Analytic motion of B in L: ``position(t)`` (N, 3) m and ``rpy(t)`` (N, 3) rad."""

    position: TrajectoryFn
    rpy: TrajectoryFn


def sine_trajectory(
    amplitude_m: Sequence[float] = (0.69, 0.0, 0.0),
    frequency_hz: Sequence[float] = (0.2, 0.2, 0.2),
    roll_amplitude_rad: float = 0.0,
    roll_frequency_hz: float = 0.1,
    pitch_amplitude_rad: float = 0.0,
    pitch_frequency_hz: float = 0.1,
    yaw_amplitude_rad: float = 0.0,
    yaw_frequency_hz: float = 0.1,
    phase_rad: Sequence[float] = (0.0, 0.0, 0.0),
) -> Trajectory:
    """Sines per axis; the default is the thesis fig. 4.18 surge sine (0.69 m, 0.2 Hz)."""
    amp = np.asarray(amplitude_m, dtype=float)
    freq = np.asarray(frequency_hz, dtype=float)
    phase = np.asarray(phase_rad, dtype=float)
    ang_amp = np.array([roll_amplitude_rad, pitch_amplitude_rad, yaw_amplitude_rad])
    ang_freq = np.array([roll_frequency_hz, pitch_frequency_hz, yaw_frequency_hz])

    def position(t: NDArray[np.float64]) -> NDArray[np.float64]:
        t = np.asarray(t, dtype=float)[:, None]
        return amp * np.sin(2.0 * np.pi * freq * t + phase)

    def rpy(t: NDArray[np.float64]) -> NDArray[np.float64]:
        t = np.asarray(t, dtype=float)[:, None]
        return ang_amp * np.sin(2.0 * np.pi * ang_freq * t)

    return Trajectory(position, rpy)


@dataclass(frozen=True)
class ImuErrorModel:
    """Errors added to the ideal IMU output (defaults: table 5.1 + BNO055 resolution)."""

    accel_sigma: Sequence[float] = TABLE_5_1_ACCEL_SIGMA
    """(3,) white noise per sample, m/s²."""
    gyro_sigma: float = TABLE_5_1_GYRO_SIGMA_RAD_S
    """White noise per sample, rad/s."""
    accel_bias: Sequence[float] = (0.0, 0.0, 0.0)
    """(3,) constant accelerometer bias, m/s²."""
    gyro_bias: Sequence[float] = (0.0, 0.0, 0.0)
    """(3,) constant gyro bias, rad/s."""
    accel_lsb: float = BNO055_ACCEL_LSB
    """Accelerometer quantisation step, m/s² (0 = none)."""
    gyro_lsb: float = BNO055_GYRO_LSB
    """Gyro quantisation step, rad/s (0 = none)."""
    euler_lag_s: float = 0.0
    """First-order lag of the on-chip Euler angles, s (the chip's fusion delay)."""
    euler_sigma: float = 0.0
    """White noise on the on-chip Euler angles, rad."""
    euler_bias: Sequence[float] = (0.0, 0.0, 0.0)
    """(3,) constant error of the on-chip Euler angles, rad."""


def ideal_imu(
    traj: Trajectory, t: NDArray[np.float64], h: float = 1e-3
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Error-free specific force (N, 3) m/s², body rate (N, 3) rad/s and R_LB (N, 3, 3)."""
    p_m, p_0, p_p = traj.position(t - h), traj.position(t), traj.position(t + h)
    a_L = (p_p - 2.0 * p_0 + p_m) / (h * h)
    R = rpy_to_matrix_batch(traj.rpy(t))
    R_m = rpy_to_matrix_batch(traj.rpy(t - h))
    R_p = rpy_to_matrix_batch(traj.rpy(t + h))
    g_L = np.array([0.0, 0.0, -GRAVITY_M_S2])
    f_B = np.einsum("nji,nj->ni", R, a_L - g_L)
    w_B = np.array([log_so3(R_m[i].T @ R_p[i]) for i in range(len(t))]) / (2.0 * h)
    return f_B, w_B, R


def synth_imu(
    traj: Trajectory,
    t: NDArray[np.float64],
    rng: np.random.Generator,
    errors: ImuErrorModel = ImuErrorModel(),
    imu: str = "imu",
    with_euler: bool = False,
) -> list[ImuSample]:
    """IMU samples at times ``t`` with the errors of ``errors``."""
    f_B, w_B, R = ideal_imu(traj, t)
    n = len(t)
    f = f_B + np.asarray(errors.accel_bias) + rng.normal(size=(n, 3)) * np.asarray(
        errors.accel_sigma
    )
    w = w_B + np.asarray(errors.gyro_bias) + rng.normal(size=(n, 3)) * errors.gyro_sigma
    if errors.accel_lsb > 0:
        f = np.round(f / errors.accel_lsb) * errors.accel_lsb
    if errors.gyro_lsb > 0:
        w = np.round(w / errors.gyro_lsb) * errors.gyro_lsb
    rpy = traj.rpy(t)
    if with_euler:
        if errors.euler_lag_s > 0:
            lagged = rpy.copy()
            alpha = 1.0 - np.exp(-np.diff(t) / errors.euler_lag_s)
            for i in range(1, n):
                lagged[i] = lagged[i - 1] + alpha[i - 1] * (rpy[i] - lagged[i - 1])
            rpy = lagged
        rpy = rpy + np.asarray(errors.euler_bias) + rng.normal(size=(n, 3)) * errors.euler_sigma
    return [
        ImuSample(
            t=float(t[i]), imu=imu, accel=f[i], gyro=w[i],
            euler=rpy[i].copy() if with_euler else None,
        )
        for i in range(n)
    ]


def truth_pose(traj: Trajectory, t: NDArray[np.float64], t_ref: float) -> NDArray[np.float64]:
    """(N, 6) true output pose: position and yaw relative to ``t_ref``, roll/pitch absolute."""
    p_ref = traj.position(np.array([t_ref]))[0]
    yaw_ref = float(traj.rpy(np.array([t_ref]))[0, 2])
    Rz = rot_z(-yaw_ref)
    pos = (traj.position(t) - p_ref) @ Rz.T
    R = rpy_to_matrix_batch(traj.rpy(t))
    rpy = np.array([matrix_to_rpy(Rz @ Ri) for Ri in R])
    return np.concatenate([pos, rpy], axis=1)


def synth_measurements(
    traj: Trajectory,
    t: NDArray[np.float64],
    t_ref: float,
    rng: np.random.Generator,
    axes: Sequence[PoseAxis],
    sigma: Sequence[float],
    source: str,
) -> list[PoseMeasurement]:
    """Pose measurements of the given axes with white noise σ (m / rad) per row."""
    truth = truth_pose(traj, t, t_ref)
    k = len(axes)
    H = np.zeros((k, 6))
    H[np.arange(k), list(axes)] = 1.0
    sig = np.asarray(sigma, dtype=float)
    R = np.diag(sig**2)
    angular = tuple(i for i, a in enumerate(axes) if a >= PoseAxis.ROLL)
    out = []
    for i in range(len(t)):
        z = truth[i, list(axes)] + rng.normal(size=k) * sig
        if angular:
            z[list(angular)] = wrap_angle(z[list(angular)])
        out.append(PoseMeasurement(t=float(t[i]), source=source, z=z, H=H.copy(), R=R.copy(),
                                   angular_rows=angular))
    return out


def horizontal_and_vertical(
    traj: Trajectory,
    duration_s: float,
    rng: np.random.Generator,
    rate_hz: float = 25.0,
    position_sigma_m: float = 0.01,
    angle_sigma_rad: float = float(np.deg2rad(0.05)),
    with_angles: bool = True,
    t0: float = 0.0,
) -> list[PoseMeasurement]:
    """The usual pair: horizontal (x, y, yaw) and vertical (x, z, pitch) at ``rate_hz`` each,
    the vertical one half a period later; the reference is the first horizontal scan at t0."""
    t_h = t0 + np.arange(0.0, duration_s, 1.0 / rate_hz)
    t_v = t_h + 0.5 / rate_hz
    h_axes = [PoseAxis.X, PoseAxis.Y] + ([PoseAxis.YAW] if with_angles else [])
    v_axes = [PoseAxis.X, PoseAxis.Z] + ([PoseAxis.PITCH] if with_angles else [])
    h_sig = [position_sigma_m] * 2 + ([angle_sigma_rad] if with_angles else [])
    v_sig = [position_sigma_m] * 2 + ([angle_sigma_rad] if with_angles else [])
    out = synth_measurements(traj, t_h, t0, rng, h_axes, h_sig, "horizontal")
    out += synth_measurements(traj, t_v, t0, rng, v_axes, v_sig, "vertical")
    out.sort(key=lambda m: m.t)
    return out


@dataclass
class FilterRun:
    """Outputs of :func:`run_filter`, one row per IMU sample."""

    t: NDArray[np.float64]
    position: NDArray[np.float64]
    rpy: NDArray[np.float64]
    sigma: NDArray[np.float64]
    """(N, 6) output standard deviations (sqrt of the covariance diagonal)."""
    status: list[PoseStatus]
    reports: list[UpdateReport] = field(default_factory=list)
    bias_g: NDArray[np.float64] | None = None
    bias_a: NDArray[np.float64] | None = None


def run_filter(
    flt: MotionFilter,
    imu: Sequence[ImuSample],
    measurements: Sequence[PoseMeasurement],
    latency_s: float = 0.0,
    init_samples: int = 1,
    *,
    anchor_maps: bool = False,
    on_update: Callable[[PoseMeasurement, UpdateReport, PoseStatus], None] | None = None,
    on_sample: Callable[[ImuSample], None] | None = None,
) -> FilterRun:
    """Feed ``flt`` in delivery order: each measurement is delivered ``latency_s`` after its
    own time (after the IMU samples up to then); the first one sets the reference.

    Args:
        anchor_maps: Anchor each source's map (``flt.anchor_map``) at its first measurement,
            as the pipeline does when a scanner builds its map.
        on_update: Called after every update with the measurement, its report and the
            filter's status just before it.
        on_sample: Called after every IMU sample has been predicted to.
    """
    flt.initialise(imu[init_samples - 1].t, imu[:init_samples])
    pending = sorted(measurements, key=lambda m: m.t)
    j = 0
    reference_set = False
    anchored: set[str] = set()
    ts, ps, rs, ss, st, bg, ba = [], [], [], [], [], [], []
    reports: list[UpdateReport] = []
    for sample in imu[init_samples:]:
        while j < len(pending) and pending[j].t + latency_s <= sample.t - 1e-12:
            m = pending[j]
            if not reference_set:
                flt.set_reference(m.t)
                reference_set = True
            if anchor_maps and m.source not in anchored:
                flt.anchor_map(m.source, m.t)  # type: ignore[attr-defined]
                anchored.add(m.source)
            status_before = flt.status
            report = flt.update(m)
            reports.append(report)
            if on_update is not None:
                on_update(m, report, status_before)
            j += 1
        flt.predict_to(sample)
        if on_sample is not None:
            on_sample(sample)
        pose = flt.pose(sample.t)
        ts.append(pose.t)
        ps.append(pose.position)
        rs.append(pose.rpy)
        ss.append(np.sqrt(np.clip(np.diag(pose.covariance), 0.0, None)))
        st.append(pose.status)
        nominal = getattr(flt, "nominal", None)
        if nominal is not None:
            bg.append(nominal.b_g)
            ba.append(nominal.b_a)
    return FilterRun(
        t=np.array(ts), position=np.array(ps), rpy=np.array(rs), sigma=np.array(ss), status=st,
        reports=reports, bias_g=np.array(bg) if bg else None, bias_a=np.array(ba) if ba else None,
    )
