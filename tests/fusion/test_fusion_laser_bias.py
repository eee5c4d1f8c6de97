"""ESKF laser-bias states: a scanner's systematic error that follows the motion (a Gauss–Markov
process over the distance its landmarks move) instead of white noise."""

from __future__ import annotations

import numpy as np

from lru_core.config.fusion import FusionConfig, LaserBiasConfig
from lru_core.fusion import Eskf
from lru_core.fusion.state import laser_bias_block
from lru_core.fusion.synthetic import (
    ImuErrorModel,
    run_filter,
    sine_trajectory,
    synth_imu,
    truth_pose,
)
from lru_core.types import PoseAxis, PoseMeasurement

SEED = 5
RATE_HZ = 25.0
WHITE_M = 0.002
WHITE_RAD = float(np.deg2rad(0.01))
SYSTEMATIC_M = 0.01
SYSTEMATIC_RAD = float(np.deg2rad(0.05))
AXES = {"horizontal": [PoseAxis.X, PoseAxis.Y, PoseAxis.YAW],
        "vertical": [PoseAxis.X, PoseAxis.Z, PoseAxis.PITCH]}


def _systematic_error(pose: np.ndarray, axes: list[PoseAxis], phase: float) -> np.ndarray:
    """A smooth, repeatable function of where the scanner sees its landmarks from (like a
    range-error pattern): up to 2 cm on each translation row, varying over metres of motion
    along the axes this scanner measures; zero at the reference; the angle row unbiased."""
    def pattern(p: np.ndarray) -> np.ndarray:
        a, b = p[axes[0]], p[axes[1]]
        return 0.02 * np.array([np.sin(1.5 * b + 2.0 * a + phase),
                                np.sin(1.2 * b - 3.0 * a + 2.0 * phase), 0.0])
    return pattern(pose) - pattern(np.zeros(6))


def _measurements(traj, t0: float, duration: float, rng) -> list[PoseMeasurement]:
    out = []
    for k, (source, axes) in enumerate(AXES.items()):
        t = np.arange(t0 + 0.5 * k / RATE_HZ, duration, 1.0 / RATE_HZ)
        truth = truth_pose(traj, t, t0)
        H = np.zeros((3, 6))
        H[np.arange(3), axes] = 1.0
        R_white = np.diag([WHITE_M**2, WHITE_M**2, WHITE_RAD**2])
        R_sys = np.diag([SYSTEMATIC_M**2, SYSTEMATIC_M**2, SYSTEMATIC_RAD**2])
        for i in range(len(t)):
            bias = _systematic_error(truth[i], axes, phase=1.0 + k)
            z = truth[i, axes] + bias + rng.normal(size=3) * np.sqrt(np.diag(R_white))
            out.append(PoseMeasurement(float(t[i]), source, z, H.copy(), R_white + R_sys, (2,),
                                       R_sys.copy()))
    out.sort(key=lambda m: m.t)
    return out


def _run(bias_enabled: bool, amplitude=(0.0, 1.0, 0.8), duration=40.0, output_floor=True,
         frequency_hz=(0.1, 0.12, 0.17)):
    rng = np.random.default_rng(SEED)
    traj = sine_trajectory(amplitude_m=amplitude, frequency_hz=frequency_hz,
                           phase_rad=(0.0, 0.4, 1.1))
    t_imu = np.arange(0.0, duration, 0.01)
    imu = synth_imu(traj, t_imu, rng, ImuErrorModel())
    # Synthetic measurements relative to an exact map (zero error where it was built): no
    # map noise in the anchor.
    flt = Eskf(FusionConfig(
        laser_bias=LaserBiasConfig(enabled=bias_enabled, output_floor=output_floor),
        map_noise_in_anchor=False))
    t0 = 0.2
    measurements = _measurements(traj, t0, duration, rng)
    bias_var = {}

    def sample_bias_variances(sample):
        if round(sample.t, 2) in (3.0, duration - 0.5):
            bias_var[round(sample.t, 2)] = _bias_variances(flt)

    run = run_filter(flt, imu, measurements, anchor_maps=True, on_sample=sample_bias_variances)
    after = run.t > 5.0
    errors = run.position[after] - truth_pose(traj, run.t[after], t0)[:, :3]
    _run.sigma = run.sigma[after, :3]
    return flt, np.abs(errors), bias_var


def _bias_variances(flt: Eskf) -> np.ndarray:
    P = flt.P
    out = []
    for slot in flt.anchor_slots.values():
        out.append(np.diag(P)[laser_bias_block(slot)])
    return np.array(out)


def test_motion_dependent_laser_error_is_carried_by_the_imu_not_the_output():
    # The laser's error repeats with where the vessel is (a systematic pattern, 2 cm), which
    # white measurement noise would average as if independent and pass straight through.
    _, err_white, _ = _run(bias_enabled=False)
    _, err_bias, var = _run(bias_enabled=True)
    p95_white = np.percentile(err_white, 95, axis=0)
    p95_bias = np.percentile(err_bias, 95, axis=0)
    assert p95_white[:2].min() > 0.015  # the pattern reaches the output without the bias states
    assert np.all(p95_bias[:2] < 0.75 * p95_white[:2]), (p95_bias, p95_white)
    assert p95_bias[2] < 0.95 * p95_white[2], (p95_bias, p95_white)
    # Moving, the bias variance has grown from zero towards R_systematic (in pose components),
    # as far as the distance from where the map was built allows.
    assert 0.1 * SYSTEMATIC_M**2 < var[39.5][0, PoseAxis.Y] < SYSTEMATIC_M**2


def test_bias_does_not_grow_while_the_scene_holds_still():
    # The map is the first scan, so its bias relative to the map is zero; without motion it has
    # no reason to change (the estimate's jitter is not motion): the laser keeps its weight.
    _, err, var = _run(bias_enabled=True, amplitude=(0.0, 0.0, 0.0), duration=20.0)
    assert np.all(var[19.5] <= var[3.0] + 1e-15)  # updates only ever shrink it
    assert var[19.5].max() < 0.5 * SYSTEMATIC_M**2
    assert np.percentile(err, 95) < 0.003


def test_a_rejected_measurement_leaves_the_bias_untouched():
    flt, _, _ = _run(bias_enabled=True, duration=8.0)
    before_P = flt.P
    before_bias = flt.nominal.laser_bias.copy()
    pose = flt.pose()
    H = np.zeros((3, 6))
    H[np.arange(3), AXES["horizontal"]] = 1.0
    z = np.array([pose.position[0] + 1.0, pose.position[1], pose.rpy[2]])  # a 1 m outlier
    R = np.eye(3) * 1e-4
    report = flt.update(PoseMeasurement(flt.t, "horizontal", z, H, R, (2,), 0.5 * R))
    assert not report.accepted and report.reason == "chi2"
    np.testing.assert_array_equal(flt.nominal.laser_bias, before_bias)
    np.testing.assert_array_equal(flt.P, before_P)


def test_the_output_sigma_covers_the_bias_that_the_swinging_view_keeps_returning_to():
    # Slow swings of 1 m: the bias state steps along the path and is re-drawn on every
    # swing, yet the same view gives the same error. The filter averages it as fresh noise
    # and its own σ falls below the error; the floor (the bias's variance at the view's
    # distance from the map's) covers it. Only σ changes, not the pose.
    slow = (0.02, 0.025, 0.03)
    _, err_plain, _ = _run(bias_enabled=True, output_floor=False, frequency_hz=slow)
    sigma_plain = _run.sigma
    _, err_floor, _ = _run(bias_enabled=True, output_floor=True, frequency_hz=slow)
    sigma_floor = _run.sigma
    np.testing.assert_array_equal(err_plain, err_floor)
    assert np.all(sigma_floor >= sigma_plain - 1e-15)
    y = 1  # the axis both the pattern and the swing move
    within_plain = np.mean(err_plain[:, y] <= 2 * sigma_plain[:, y])
    within_floor = np.mean(err_floor[:, y] <= 2 * sigma_floor[:, y])
    assert within_plain < 0.9, within_plain
    assert within_floor >= 0.95, within_floor
    # Still a number a gangway can use: well below the systematic bound.
    assert np.median(sigma_floor[:, y]) < SYSTEMATIC_M
