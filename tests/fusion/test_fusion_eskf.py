"""The default ESKF on synthetic IMU + laser data with known truth (seeded)."""

from __future__ import annotations

import numpy as np
import pytest

from lru_core.config import ConfigError, config_from_dict
from lru_core.config.fusion import FusionConfig, GateConfig, TiltUpdateConfig
from lru_core.frames import rpy_to_matrix
from lru_core.fusion import Eskf, MotionFilter, ThesisWienerKf, make_filter
from lru_core.fusion.state import POS, STATE_SIZE, ErrorIdx
from lru_core.fusion.synthetic import (
    ImuErrorModel,
    horizontal_and_vertical,
    run_filter,
    sine_trajectory,
    synth_imu,
    synth_measurements,
    truth_pose,
)
from lru_core.types import ImuSample, Mount, PoseAxis, PoseMeasurement, PoseStatus, default_rig

SEED = 7
T_REF = 0.05
BIASED = ImuErrorModel(
    accel_bias=(0.015, -0.02, 0.04), gyro_bias=tuple(np.deg2rad((0.2, -0.15, 0.1)))
)


def _sine_run(
    cfg: FusionConfig | None = None,
    duration: float = 20.0,
    latency: float = 0.03,
    seed: int = SEED,
    errors: ImuErrorModel = BIASED,
    flt: MotionFilter | None = None,
    with_euler: bool = False,
):
    rng = np.random.default_rng(seed)
    traj = sine_trajectory()
    t = np.arange(0.0, duration, 0.01)
    imu = synth_imu(traj, t, rng, errors, with_euler=with_euler)
    meas = horizontal_and_vertical(traj, duration, rng, t0=T_REF)
    flt = flt or Eskf(cfg or FusionConfig())
    run = run_filter(flt, imu, meas, latency_s=latency)
    truth = truth_pose(traj, run.t, T_REF)
    return flt, run, truth


def test_sine_of_fig_4_18_converges_within_1s_and_p95_below_2cm_after_3s() -> None:
    flt, run, truth = _sine_run()
    err = np.abs(run.position - truth[:, :3])
    after_1s = run.t > 1.0
    after_3s = run.t > 3.0
    assert err[after_1s].max() < 0.05
    p95 = np.percentile(err[after_3s], 95, axis=0)
    assert np.all(p95 < 0.02), p95
    assert np.all(err[after_3s].max(axis=0) < 0.05)
    # Laser pitch/yaw rows keep those angles tight too.
    ang = np.abs(np.rad2deg(run.rpy - truth[:, 3:]))[after_3s]
    assert np.percentile(ang[:, 1:], 95) < 0.1
    assert run.status[-1] is PoseStatus.OK
    assert flt.stats.total_rejected == 0
    assert flt.stats.replayed_samples > 0  # late measurements went through the history


def test_late_measurements_are_applied_at_their_own_time() -> None:
    """Delivering each scan 31 ms late (history + re-propagation) ends in the same state as
    delivering it on time."""
    finals = []
    for latency in (0.0, 0.031):
        rng = np.random.default_rng(SEED)
        traj = sine_trajectory()
        imu = synth_imu(traj, np.arange(0.0, 6.0, 0.01), rng, BIASED)
        meas = horizontal_and_vertical(traj, 5.9, rng, t0=0.053)  # off the IMU grid
        flt = Eskf(FusionConfig())
        run_filter(flt, imu, meas, latency_s=latency)
        assert flt.stats.total_accepted == len(meas)
        finals.append((flt.nominal, flt.P, flt.stats.replayed_samples))
    (x0, P0, replayed0), (x1, P1, replayed1) = finals
    assert replayed0 == 0 and replayed1 > 500
    np.testing.assert_allclose(x1.p, x0.p, atol=1e-10)
    np.testing.assert_allclose(x1.v, x0.v, atol=1e-10)
    np.testing.assert_allclose(x1.R, x0.R, atol=1e-10)
    np.testing.assert_allclose(P1, P0, rtol=1e-8, atol=1e-14)


def test_roll_converges_below_0_1_deg_from_position_only_updates() -> None:
    rng = np.random.default_rng(SEED)
    duration = 30.0
    traj = sine_trajectory(
        amplitude_m=(0.2, 0.5, 0.3), frequency_hz=(0.13, 0.15, 0.17),
        roll_amplitude_rad=np.deg2rad(10.0), roll_frequency_hz=0.1,
    )
    t = np.arange(0.0, duration, 0.01)
    errors = ImuErrorModel(accel_bias=(0.01, -0.01, 0.02),
                           gyro_bias=tuple(np.deg2rad((0.2, -0.1, 0.1))))
    imu = synth_imu(traj, t, rng, errors)
    tm = np.arange(T_REF, duration, 0.04)
    meas = synth_measurements(traj, tm, T_REF, rng, [PoseAxis.X, PoseAxis.Y, PoseAxis.Z],
                              [0.01] * 3, "horizontal")
    flt = Eskf(FusionConfig())
    run = run_filter(flt, imu, meas)
    truth = truth_pose(traj, run.t, T_REF)
    roll_err = np.abs(np.rad2deg(run.rpy[:, 0] - truth[:, 3]))
    late = run.t > 10.0
    assert np.percentile(roll_err[late], 95) < 0.1
    # The filter's own roll σ is honest: errors mostly within 3σ.
    sigma = np.rad2deg(run.sigma[:, 3])
    assert np.mean(roll_err[late] < 3.0 * sigma[late]) > 0.95
    # No scanner measures roll: it came through the gravity coupling (it started 10° off
    # the true rate and the first sample gave only a rough level).
    assert roll_err[:50].max() > 0.1


def test_constant_biases_are_learned() -> None:
    gyro_bias = np.deg2rad([0.3, -0.2, 0.15])
    accel_bias = np.array([0.04, 0.0, -0.06])
    errors = ImuErrorModel(accel_bias=tuple(accel_bias), gyro_bias=tuple(gyro_bias))
    flt, run, _ = _sine_run(duration=30.0, errors=errors, latency=0.0)
    assert isinstance(flt, Eskf)
    b = flt.nominal
    np.testing.assert_allclose(np.rad2deg(b.b_g), np.rad2deg(gyro_bias), atol=0.03)
    # z is observed directly by heave; x through the laser pitch rows.
    assert b.b_a[2] == pytest.approx(accel_bias[2], abs=0.01)
    assert b.b_a[0] == pytest.approx(accel_bias[0], abs=0.01)
    # The estimate moved from zero towards the truth over the run (learned, not given).
    assert run.bias_g is not None and np.allclose(run.bias_g[0], 0.0, atol=1e-3)


def _settled_filter(cfg: FusionConfig | None = None) -> tuple[Eskf, list[PoseMeasurement]]:
    rng = np.random.default_rng(SEED)
    traj = sine_trajectory()
    duration = 8.0
    t = np.arange(0.0, duration, 0.01)
    imu = synth_imu(traj, t, rng, BIASED)
    meas = horizontal_and_vertical(traj, duration, rng, t0=T_REF)
    flt = Eskf(cfg or FusionConfig())
    run_filter(flt, imu, meas, latency_s=0.0)
    return flt, meas


def _next_measurement(flt: Eskf, offset: np.ndarray, source: str = "horizontal") -> PoseMeasurement:
    """A measurement at the filter's time whose value is the estimate plus ``offset``."""
    pose = flt.pose()
    H = np.zeros((2, 6))
    H[0, PoseAxis.X] = H[1, PoseAxis.Y] = 1.0
    z = pose.position[:2] + offset
    return PoseMeasurement(t=flt.t, source=source, z=z, H=H, R=np.eye(2) * 0.01**2)


def test_chi2_gate_rejects_a_20cm_outlier_and_accepts_normal_measurements() -> None:
    flt, _ = _settled_filter()
    accepted_before = flt.stats.total_accepted
    x_before = flt.nominal.p.copy()
    report = flt.update(_next_measurement(flt, np.array([0.20, 0.0])))
    assert not report.accepted and report.reason == "chi2"
    assert report.mahalanobis_sq > report.threshold
    np.testing.assert_array_equal(flt.nominal.p, x_before)
    good = flt.update(_next_measurement(flt, np.array([0.008, -0.006])))
    assert good.accepted and good.mahalanobis_sq < good.threshold
    assert flt.stats.total_accepted == accepted_before + 1
    assert flt.stats.rejected_by_reason == {"chi2": 1}


def test_per_source_sigma_override_tightens_the_gate() -> None:
    cfg = FusionConfig(gate=GateConfig(per_source={"strict": {"sigma": 0.5}}))
    flt, _ = _settled_filter(cfg)
    offset = np.array([0.015, 0.0])
    assert flt.update(_next_measurement(flt, offset, "horizontal")).accepted
    report = flt.update(_next_measurement(flt, offset, "strict"))
    assert not report.accepted and report.threshold == pytest.approx(0.25)


def test_fixed_7cm_rule_option() -> None:
    flt, meas = _settled_filter(FusionConfig(gate=GateConfig(mode="fixed_7cm")))
    last = [m for m in meas if m.source == "horizontal"][-1]

    def shifted(dx: float, dt: float) -> PoseMeasurement:
        return PoseMeasurement(t=last.t + dt, source="horizontal", z=last.z + [dx, 0.0, 0.0],
                               H=last.H, R=last.R, angular_rows=last.angular_rows)

    jump = flt.update(shifted(0.10, 0.02))
    assert not jump.accepted and jump.reason == "fixed_jump"
    small = flt.update(shifted(0.02, 0.03))
    assert small.accepted
    assert flt.stats.rejected_by_reason == {"fixed_jump": 1}


def test_coasting_degrades_grows_covariance_and_recovers_without_a_jump() -> None:
    rng = np.random.default_rng(SEED)
    traj = sine_trajectory()
    duration = 12.0
    t = np.arange(0.0, duration, 0.01)
    imu = synth_imu(traj, t, rng, BIASED)
    meas = [m for m in horizontal_and_vertical(traj, duration, rng, t0=T_REF)
            if not 5.0 <= m.t < 7.0]
    flt = Eskf(FusionConfig())
    run = run_filter(flt, imu, meas)
    truth = truth_pose(traj, run.t, T_REF)
    status = np.array([s.value for s in run.status])
    gap = (run.t > 5.3) & (run.t < 7.0)
    assert np.all(status[gap] == PoseStatus.DEGRADED.value)
    assert np.all(status[(run.t > 4.0) & (run.t < 5.0)] == PoseStatus.OK.value)
    assert status[-1] == PoseStatus.OK.value
    # Covariance grows monotonically while coasting.
    sigma_x = run.sigma[gap, PoseAxis.X]
    assert np.all(np.diff(sigma_x) > 0)
    assert sigma_x[-1] > 2.0 * sigma_x[0]
    # The output does not jump on recovery: consecutive output steps track the true motion.
    err = run.position - truth[:, :3]
    window = (run.t > 6.9) & (run.t < 9.0)
    step_err = np.abs(np.diff(err[window], axis=0)).max()
    step_out = np.abs(np.diff(run.position[window], axis=0)).max()
    true_step = np.abs(np.diff(truth[window, :3], axis=0)).max()
    assert step_err < 0.01
    assert step_out < 0.01 + true_step
    # And the output converges back to the truth.
    assert np.abs(err[run.t > 10.0]).max() < 0.03


def test_without_output_smoothing_the_recovery_jumps() -> None:
    """The smoothing is what removes the jump (control experiment for the test above)."""
    rng = np.random.default_rng(SEED)
    traj = sine_trajectory()
    duration = 9.0
    t = np.arange(0.0, duration, 0.01)
    errors = ImuErrorModel(accel_bias=(0.0, 0.0, 0.0), gyro_bias=(0.0, 0.0, 0.0))
    imu = synth_imu(traj, t, rng, errors)
    meas = [m for m in horizontal_and_vertical(traj, duration, rng, t0=T_REF)
            if not 4.0 <= m.t < 6.0]
    # An accelerometer bias that appears during the coast makes the drift visible.
    biased = [
        ImuSample(s.t, s.imu, s.accel + (np.array([0.05, 0.05, 0.0]) if s.t > 4.0 else 0.0),
                  s.gyro)
        for s in imu
    ]
    steps = {}
    for tau in (0.0, 0.5):
        flt = Eskf(FusionConfig(output_smoothing_time_constant_s=tau))
        run = run_filter(flt, biased, meas)
        truth = truth_pose(traj, run.t, T_REF)
        err = run.position - truth[:, :3]
        window = (run.t > 5.9) & (run.t < 8.0)
        steps[tau] = np.abs(np.diff(err[window], axis=0)).max()
    assert steps[0.0] > 0.02
    assert steps[0.5] < 0.006


def test_lost_after_a_long_coast_and_relocalises() -> None:
    rng = np.random.default_rng(SEED)
    traj = sine_trajectory()
    duration = 16.0
    t = np.arange(0.0, duration, 0.01)
    imu = synth_imu(traj, t, rng, BIASED)
    meas = [m for m in horizontal_and_vertical(traj, duration, rng, t0=T_REF)
            if not 4.0 <= m.t < 10.0]
    flt = Eskf(FusionConfig(lost_after_s=3.0))
    run = run_filter(flt, imu, meas)
    truth = truth_pose(traj, run.t, T_REF)
    status = [s for s, tt in zip(run.status, run.t, strict=True) if 7.5 < tt < 10.0]
    assert set(status) == {PoseStatus.LOST}
    assert run.status[-1] is PoseStatus.OK
    assert np.abs(run.position - truth[:, :3])[run.t > 14.0].max() < 0.03


def test_single_row_measurement_updates_only_its_direction() -> None:
    rng = np.random.default_rng(SEED)
    flt = Eskf(FusionConfig())
    still = [ImuSample(0.01 * k, "imu", np.array([0.0, 0.0, 9.80665]) + rng.normal(size=3) * 0.01,
                       rng.normal(size=3) * 1e-3) for k in range(50)]
    flt.initialise(still[0].t, still[0])
    flt.set_reference(0.0)
    for s in still[1:]:
        flt.predict_to(s)
    P_before = flt.P
    p_before = flt.nominal.p.copy()
    H = np.zeros((1, 6))
    H[0, PoseAxis.Y] = 1.0
    report = flt.update(PoseMeasurement(t=flt.t, source="wall", z=np.array([0.003]), H=H,
                                        R=np.array([[0.002**2]])))
    assert report.accepted and report.rows == 1
    P_after = flt.P
    p_after = flt.nominal.p
    assert p_after[1] - p_before[1] > 0.001
    assert abs(p_after[0] - p_before[0]) < 1e-6 and abs(p_after[2] - p_before[2]) < 1e-6
    assert P_after[ErrorIdx.PY, ErrorIdx.PY] < 0.5 * P_before[ErrorIdx.PY, ErrorIdx.PY]
    for axis in (ErrorIdx.PX, ErrorIdx.PZ):
        assert P_after[axis, axis] == pytest.approx(P_before[axis, axis], rel=1e-6)


def test_rotated_imu_mount_gives_the_same_estimate() -> None:
    rng_a = np.random.default_rng(SEED)
    traj = sine_trajectory()
    duration = 6.0
    t = np.arange(0.0, duration, 0.01)
    imu_b = synth_imu(traj, t, rng_a, BIASED)
    meas = horizontal_and_vertical(traj, duration, np.random.default_rng(1), t0=T_REF)
    mount = Mount(rpy=np.deg2rad([180.0, 0.0, 90.0]))
    R_BI = mount.rotation
    # Express the same samples in the IMU frame: f_I = R_BIᵀ f_B.
    imu_i = [ImuSample(s.t, s.imu, R_BI.T @ s.accel, R_BI.T @ s.gyro) for s in imu_b]
    run_b = run_filter(Eskf(FusionConfig()), imu_b, meas)
    run_i = run_filter(Eskf(FusionConfig(), imu_mount=mount), imu_i, meas)
    np.testing.assert_allclose(run_i.position, run_b.position, atol=1e-9)
    np.testing.assert_allclose(run_i.rpy, run_b.rpy, atol=1e-9)


def test_imu_time_handling() -> None:
    flt = Eskf(FusionConfig())
    f0 = np.array([0.0, 0.0, 9.80665])
    flt.initialise(0.0, ImuSample(0.0, "imu", f0, np.zeros(3)))
    flt.predict_to(ImuSample(0.01, "imu", f0, np.zeros(3)))
    flt.predict_to(ImuSample(0.01, "imu", f0, np.zeros(3)))  # duplicate time
    flt.predict_to(ImuSample(0.005, "imu", f0, np.zeros(3)))  # backwards
    assert flt.stats.imu_rejected == 2 and flt.t == pytest.approx(0.01)
    P_before = flt.P
    flt.predict_to(ImuSample(1.5, "imu", f0, np.zeros(3)))  # 1.49 s gap
    assert flt.stats.imu_gaps == 1 and flt.t == pytest.approx(1.5)
    assert flt.P[ErrorIdx.VX, ErrorIdx.VX] > P_before[ErrorIdx.VX, ErrorIdx.VX]
    # A measurement far in the future or before the reference is refused, not applied.
    H = np.eye(6)[:1]
    m = PoseMeasurement(t=1.5, source="h", z=np.zeros(1), H=H, R=np.eye(1) * 1e-4)
    assert flt.update(m).reason == "no_reference"
    flt.set_reference(1.5)
    future = PoseMeasurement(t=2.0, source="h", z=np.zeros(1), H=H, R=np.eye(1) * 1e-4)
    assert flt.update(future).reason == "future"
    stale = PoseMeasurement(t=1.0, source="h", z=np.zeros(1), H=H, R=np.eye(1) * 1e-4)
    assert flt.update(stale).reason in {"stale", "no_reference"}


def test_status_is_initialising_until_the_reference_and_updates() -> None:
    flt = Eskf(FusionConfig())
    assert flt.pose(0.0).status is PoseStatus.INITIALISING
    f0 = np.array([0.0, 0.0, 9.80665])
    flt.initialise(0.0, ImuSample(0.0, "imu", f0, np.zeros(3)))
    assert flt.status is PoseStatus.INITIALISING
    flt.set_reference(0.0)
    assert flt.status is PoseStatus.INITIALISING  # no update accepted yet


def test_initial_level_from_accelerometer_and_from_euler() -> None:
    roll, pitch = np.deg2rad(4.0), np.deg2rad(-3.0)
    R = rpy_to_matrix(roll, pitch, 0.7)
    f = R.T @ np.array([0.0, 0.0, 9.80665])
    flt = Eskf(FusionConfig())
    flt.initialise(0.0, [ImuSample(0.01 * k, "imu", f, np.zeros(3)) for k in range(10)])
    np.testing.assert_allclose(flt.pose().rpy, [roll, pitch, 0.0], atol=1e-9)
    flt.initialise(0.0, ImuSample(0.0, "imu", np.array([0.0, 0.0, 9.8]), np.zeros(3)),
                   euler=np.array([roll, pitch, 1.0]))
    np.testing.assert_allclose(flt.pose().rpy, [roll, pitch, 0.0], atol=1e-9)


def test_accelerometer_tilt_update_levels_a_still_platform() -> None:
    rng = np.random.default_rng(SEED)
    roll = np.deg2rad(2.0)
    f_true = rpy_to_matrix(roll, 0.0, 0.0).T @ np.array([0.0, 0.0, 9.80665])
    samples = [ImuSample(0.01 * k, "imu", f_true + rng.normal(size=3) * 0.01,
                         rng.normal(size=3) * 1e-3) for k in range(300)]
    for enabled in (False, True):
        flt = Eskf(FusionConfig(tilt_update=TiltUpdateConfig(enabled=enabled)))
        # Start 2° off: level as if the platform were flat.
        flt.initialise(0.0, ImuSample(0.0, "imu", np.array([0.0, 0.0, 9.80665]), np.zeros(3)))
        for s in samples[1:]:
            flt.predict_to(s)
        err = abs(np.rad2deg(flt.pose().rpy[0] - roll))
        if enabled:
            assert err < 0.2 and flt.stats.tilt_updates > 0
        else:
            assert err > 1.5 and flt.stats.tilt_updates == 0


def test_pose_output_contract() -> None:
    flt, _ = _settled_filter()
    pose = flt.pose()
    assert pose.position.shape == (3,) and pose.rpy.shape == (3,)
    assert pose.velocity.shape == (3,) and pose.angular_rate.shape == (3,)
    assert pose.covariance.shape == (6, 6)
    np.testing.assert_allclose(pose.covariance, pose.covariance.T)
    assert np.all(np.linalg.eigvalsh(pose.covariance) > 0)
    # Position block of the pose covariance is the filter's δp block.
    np.testing.assert_allclose(pose.covariance[:3, :3], flt.P[POS, POS])
    assert flt.P.shape == (STATE_SIZE, STATE_SIZE)
    assert flt.reference_pose is not None


def test_make_filter_switches_by_config_and_takes_the_rig_mount() -> None:
    rig = default_rig()
    assert isinstance(make_filter(FusionConfig(), rig), Eskf)
    assert isinstance(make_filter(FusionConfig(filter="thesis_wiener"), rig), ThesisWienerKf)
    assert isinstance(make_filter(), MotionFilter)
    with pytest.raises(ValueError, match="imu_name"):
        make_filter(FusionConfig(imu_name="nope"), rig)


def test_bad_fusion_config_names_the_key() -> None:
    with pytest.raises(ConfigError, match="pipeline.fusion.gate.chi2_probability"):
        config_from_dict({"pipeline": {"fusion": {"gate": {"chi2_probability": 1.5}}}})
    with pytest.raises(ConfigError, match="filter"):
        config_from_dict({"pipeline": {"fusion": {"filter": "ukf"}}})


def _rolling_run(cfg: FusionConfig, errors: ImuErrorModel, duration: float = 15.0):
    rng = np.random.default_rng(SEED)
    traj = sine_trajectory(
        amplitude_m=(0.2, 0.5, 0.3), frequency_hz=(0.13, 0.15, 0.17),
        roll_amplitude_rad=np.deg2rad(10.0), roll_frequency_hz=0.1,
    )
    imu = synth_imu(traj, np.arange(0.0, duration, 0.01), rng, errors, with_euler=True)
    meas = horizontal_and_vertical(traj, duration, rng, t0=T_REF)
    flt = Eskf(cfg)
    run = run_filter(flt, imu, meas, latency_s=0.03)
    truth = truth_pose(traj, run.t, T_REF)
    return flt, run, np.abs(np.rad2deg(run.rpy[:, 0] - truth[:, 3]))


def test_on_chip_euler_update_settles_roll_despite_a_sideways_accelerometer_bias() -> None:
    """A 0.05 m/s² sway bias looks like 0.3° of roll to the laser coupling; the lagged
    on-chip angles resolve it within seconds."""
    errors = ImuErrorModel(accel_bias=(0.0, 0.05, 0.0), euler_lag_s=0.08,
                           euler_sigma=np.deg2rad(0.05))
    off = FusionConfig(euler_update={"enabled": False})
    flt_off, run_off, err_off = _rolling_run(off, errors)
    flt_on, run_on, err_on = _rolling_run(FusionConfig(), errors)
    after = run_on.t > 3.0
    assert np.percentile(err_on[after], 95) < 0.1
    assert np.percentile(err_off[after], 95) > 0.15
    assert flt_on.stats.euler_updates > 200 and flt_off.stats.euler_updates == 0
    # With roll pinned, the sway bias becomes observable.
    assert flt_on.nominal.b_a[1] == pytest.approx(0.05, abs=0.015)


def test_disturbed_on_chip_angles_are_gated_out() -> None:
    """A 5° error in the on-chip roll from 6 s on (e.g. a magnetic disturbance) is refused."""
    rng = np.random.default_rng(SEED)
    duration = 12.0
    traj = sine_trajectory()
    imu = synth_imu(traj, np.arange(0.0, duration, 0.01), rng, BIASED, with_euler=True)
    bad = [
        ImuSample(s.t, s.imu, s.accel, s.gyro,
                  s.euler + (np.array([np.deg2rad(5.0), 0.0, 0.0]) if s.t > 6.0 else 0.0))
        for s in imu
    ]
    meas = horizontal_and_vertical(traj, duration, rng, t0=T_REF)
    cfg = FusionConfig(euler_update={"lag_s": 0.0})
    flt = Eskf(cfg)
    run = run_filter(flt, bad, meas)
    truth = truth_pose(traj, run.t, T_REF)
    err = np.abs(np.rad2deg(run.rpy[:, 0] - truth[:, 3]))
    assert flt.stats.euler_rejected > 50
    assert err[run.t > 6.0].max() < 0.3


def test_one_scanner_back_after_a_gap_does_not_jump_the_output() -> None:
    # The vertical scanner (the only one measuring heave) is away for 1.5 s while the
    # horizontal one keeps the filter OK; an accelerometer z bias appearing meanwhile makes
    # heave drift. Its return snaps the state back; the output blends that in.
    rng = np.random.default_rng(SEED)
    traj = sine_trajectory()
    duration = 9.0
    t = np.arange(0.0, duration, 0.01)
    errors = ImuErrorModel(accel_bias=(0.0, 0.0, 0.0), gyro_bias=(0.0, 0.0, 0.0))
    imu = [
        ImuSample(s.t, s.imu, s.accel + (np.array([0.0, 0.0, 0.06]) if s.t > 4.0 else 0.0),
                  s.gyro)
        for s in synth_imu(traj, t, rng, errors)
    ]
    meas = [m for m in horizontal_and_vertical(traj, duration, rng, t0=T_REF)
            if not (m.source == "vertical" and 4.0 <= m.t < 5.5)]
    steps = {}
    for tau in (0.0, 0.5):
        run = run_filter(Eskf(FusionConfig(output_smoothing_time_constant_s=tau)), imu, meas)
        status = np.array([s.value for s in run.status])
        assert np.all(status[(run.t > 4.0) & (run.t < 5.5)] == PoseStatus.OK.value)
        err = run.position - truth_pose(traj, run.t, T_REF)[:, :3]
        window = (run.t > 5.4) & (run.t < 7.5)
        steps[tau] = np.abs(np.diff(err[window, 2])).max()
        assert np.abs(err[run.t > 8.0, 2]).max() < 0.02  # and it converges back (σ 1 cm)
    assert steps[0.0] > 0.03  # the heave snap the output would show
    assert steps[0.5] < 0.006


def test_on_time_and_late_delivery_agree_with_euler_angles_and_output_smoothing() -> None:
    # On time, a measurement falls inside the next IMU step and the filter integrates up to
    # it first; late, it is applied by a history rewind. With on-chip Euler angles (their lag
    # filter steps by the IMU interval, not by the piece up to a measurement) and a scanner
    # gap that opens the output smoothing (whose correction must not take in the motion up
    # to the measurement), both must end in the same output and track roll alike.
    traj = sine_trajectory(
        amplitude_m=(0.2, 0.5, 1.0), frequency_hz=(0.13, 0.15, 0.17),
        roll_amplitude_rad=np.deg2rad(10.0), roll_frequency_hz=0.1,
    )
    duration = 9.0
    errors = ImuErrorModel(euler_lag_s=0.08, euler_sigma=np.deg2rad(0.05))
    finals, roll_p95 = [], []
    for latency in (0.0, 0.031):
        rng = np.random.default_rng(SEED)
        imu = synth_imu(traj, np.arange(0.0, duration, 0.01), rng, errors, with_euler=True)
        meas = [m for m in horizontal_and_vertical(traj, duration, rng, t0=0.053)
                if not (m.source == "vertical" and 4.0 <= m.t < 5.5)]
        flt = Eskf(FusionConfig())
        run = run_filter(flt, imu, meas, latency_s=latency)
        truth = truth_pose(traj, run.t, T_REF)
        roll_err = np.abs(np.rad2deg(run.rpy[:, 0] - truth[:, 3]))[run.t > 3.0]
        roll_p95.append(np.percentile(roll_err, 95))
        finals.append(flt.pose())
    on_time, late = finals
    assert np.abs(late.position - on_time.position).max() < 5e-4
    assert np.abs(np.rad2deg(late.rpy - on_time.rpy)).max() < 0.01
    assert abs(roll_p95[1] - roll_p95[0]) < 0.002, roll_p95
