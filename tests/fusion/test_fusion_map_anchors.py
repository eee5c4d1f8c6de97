"""ESKF map anchors: a scanner whose map is built from the prior 30 ms after the reference."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from lru_core.config.fusion import FusionConfig
from lru_core.frames import wrap_angle
from lru_core.fusion import Eskf, ThesisWienerKf
from lru_core.fusion.state import ANCHOR_START, SLOT_SIZE, STATE_SIZE
from lru_core.fusion.synthetic import ImuErrorModel, sine_trajectory, synth_imu, truth_pose
from lru_core.types import PoseAxis, PoseMeasurement

SEED = 11
T_REF = 0.1
DELAY_S = 0.03
EULER_FROM_S = 0.5
TILT = float(np.deg2rad(0.2))
RATE_HZ = 25.0
SIGMA_M = 0.005
SIGMA_RAD = float(np.deg2rad(0.03))


def _rows(axes: list[PoseAxis], sigma: list[float]) -> tuple[np.ndarray, np.ndarray]:
    H = np.zeros((len(axes), 6))
    H[np.arange(len(axes)), axes] = 1.0
    return H, np.diag(np.asarray(sigma) ** 2)


def _run(anchors: bool, duration: float = 12.0, delay_s: float = DELAY_S, latency_s: float = 0.0):
    """Horizontal scanner (x, y, yaw) is the reference at T_REF; the vertical one (x, z, pitch)
    builds its map ``delay_s`` later from the filter's prior, so its measurements carry the
    prior's error then (true − prior at that instant) as a constant offset: the unknown
    velocity × ``delay_s`` and the initial pitch error TILT."""
    rng = np.random.default_rng(SEED)
    traj = sine_trajectory(
        amplitude_m=(0.3, 0.4, 0.5), frequency_hz=(0.15, 0.2, 0.25), phase_rad=(0.5, 1.0, 0.0),
        pitch_amplitude_rad=float(np.deg2rad(2.0)), pitch_frequency_hz=0.12,
        roll_amplitude_rad=float(np.deg2rad(1.5)), roll_frequency_hz=0.09,
    )
    t_imu = np.arange(0.0, duration, 0.01)
    imu = synth_imu(traj, t_imu, rng, ImuErrorModel(euler_lag_s=0.08), with_euler=True)
    # The on-chip angles arrive only from EULER_FROM_S on (the chip's fusion settling); until
    # then the level comes from a first reading that is off by TILT in pitch. So the pitch
    # error is ≈ TILT when the vertical map is built and the filter learns the true pitch
    # afterwards.
    euler0 = traj.rpy(t_imu[:1])[0] + np.array([0.0, TILT, 0.0])
    imu = [s if s.t >= EULER_FROM_S else replace(s, euler=None) for s in imu]
    # These synthetic measurements are truth + white noise: the "map" has no error of its
    # own, so the anchor holds only the prior's (no map noise in it).
    flt = Eskf(FusionConfig(map_anchors=anchors, map_noise_in_anchor=False))
    flt.initialise(imu[0].t, imu[0], euler=euler0)

    h_H, h_R = _rows([PoseAxis.X, PoseAxis.Y, PoseAxis.YAW], [SIGMA_M, SIGMA_M, SIGMA_RAD])
    v_H, v_R = _rows([PoseAxis.X, PoseAxis.Z, PoseAxis.PITCH], [SIGMA_M, SIGMA_M, SIGMA_RAD])
    t_h = np.arange(T_REF, duration, 1.0 / RATE_HZ)
    t_v = np.arange(T_REF + delay_s, duration, 1.0 / RATE_HZ)
    truth_h = truth_pose(traj, t_h, T_REF)
    truth_v = truth_pose(traj, t_v, T_REF)
    events = sorted([(t, "horizontal", i) for i, t in enumerate(t_h)]
                    + [(t, "vertical", i) for i, t in enumerate(t_v)])
    offset = None
    j = 0
    ts, pos, rpy = [], [], []
    for sample in imu[1:]:
        while j < len(events) and events[j][0] + latency_s <= sample.t - 1e-12:
            t, source, i = events[j]
            j += 1
            if source == "horizontal":
                if i == 0:
                    flt.set_reference(t)
                    flt.anchor_map(source, t)
                z = truth_h[i, [0, 1, 5]] + rng.normal(size=3) * [SIGMA_M, SIGMA_M, SIGMA_RAD]
                flt.update(PoseMeasurement(t=t, source=source, z=z, H=h_H, R=h_R,
                                           angular_rows=(2,)))
                continue
            if offset is None:  # the vertical map is built now, from the prior
                prior = flt.pose(t)
                offset = truth_v[0] - np.concatenate([prior.position, prior.rpy])
                offset[3:] = wrap_angle(offset[3:])
                flt.anchor_map(source, t)
            z = (truth_v[i] - offset)[[0, 2, 4]] + rng.normal(size=3) * [
                SIGMA_M, SIGMA_M, SIGMA_RAD]
            flt.update(PoseMeasurement(t=t, source=source, z=z, H=v_H, R=v_R, angular_rows=(2,)))
        flt.predict_to(sample)
        pose = flt.pose(sample.t)
        ts.append(pose.t)
        pos.append(pose.position)
        rpy.append(pose.rpy)
    t_out = np.array(ts)
    truth = truth_pose(traj, t_out, T_REF)
    err_p = np.array(pos) - truth[:, :3]
    err_a = wrap_angle(np.array(rpy) - truth[:, 3:])
    return flt, t_out, err_p, err_a, offset


def test_map_built_30ms_late_biases_z_and_pitch_without_anchors_not_with() -> None:
    _, t, err_p, err_a, offset = _run(anchors=False)
    # The vertical map inherits a real error: cm-level position (unknown velocity × 30 ms)
    # and a pitch tilt.
    assert abs(offset[2]) > 0.005 and abs(np.rad2deg(offset[4])) > 0.15, offset
    late = t > 3.0
    bias_z = float(np.mean(err_p[late, 2]))
    bias_pitch = float(np.rad2deg(np.mean(err_a[late, 1])))
    # Without anchors the offset stays in the output as a constant bias.
    assert abs(bias_z) > 0.005, bias_z
    assert abs(bias_pitch) > 0.1, bias_pitch

    flt, t, err_p, err_a, offset = _run(anchors=True)
    late = t > 3.0
    p95 = np.percentile(np.abs(err_p[late]), 95, axis=0)
    p95_deg = np.rad2deg(np.percentile(np.abs(err_a[late]), 95, axis=0))
    assert np.all(p95 < 0.005), p95
    assert p95_deg[1] < 0.03, p95_deg
    assert abs(float(np.mean(err_p[late, 2]))) < 0.0015
    # The anchor learned the map's error (pose space: true − prior).
    slot = flt.anchor_slots["vertical"]
    anchor = flt.nominal.anchors[slot]
    assert anchor[2] == pytest.approx(offset[2], abs=0.002)
    assert np.rad2deg(anchor[4]) == pytest.approx(np.rad2deg(offset[4]), abs=0.02)


def test_anchors_survive_late_measurement_replay() -> None:
    # Measurements delivered 40 ms late: the vertical map's clone is taken by rewinding the
    # history, and every later replay re-creates it from the replayed state.
    flt, t, err_p, err_a, _ = _run(anchors=True, latency_s=0.04, duration=8.0)
    late = t > 3.0
    assert np.all(np.percentile(np.abs(err_p[late]), 95, axis=0) < 0.005)
    assert np.rad2deg(np.percentile(np.abs(err_a[late, 1]), 95)) < 0.03
    assert flt.P.shape == (STATE_SIZE + 2 * SLOT_SIZE, STATE_SIZE + 2 * SLOT_SIZE)


def test_anchor_clone_copies_covariance_and_cross_covariance() -> None:
    rng = np.random.default_rng(SEED)
    imu = synth_imu(sine_trajectory(), np.arange(0.0, 0.2, 0.01), rng)
    flt = Eskf()
    flt.initialise(imu[0].t, imu[0])
    for s in imu[1:10]:
        flt.predict_to(s)
    flt.set_reference(flt.t)
    for s in imu[10:15]:
        flt.predict_to(s)
    P_before = flt.P
    flt.anchor_map("vertical", flt.t)
    P = flt.P
    a = slice(ANCHOR_START, ANCHOR_START + 6)
    assert P.shape == (STATE_SIZE + SLOT_SIZE, STATE_SIZE + SLOT_SIZE)
    np.testing.assert_allclose(P[:STATE_SIZE, :STATE_SIZE], P_before)
    # Position components: an exact copy of δp, including its correlation with δv.
    np.testing.assert_allclose(P[a, a][:3, :3], P_before[:3, :3])
    np.testing.assert_allclose(P[a, :STATE_SIZE][:3], P_before[:3])
    assert np.all(flt.nominal.anchors == 0.0)
    # Re-anchoring the same source replaces its block instead of adding one.
    for s in imu[15:]:
        flt.predict_to(s)
    flt.anchor_map("vertical", flt.t)
    assert flt.P.shape == (STATE_SIZE + SLOT_SIZE, STATE_SIZE + SLOT_SIZE)


def test_thesis_baseline_anchor_map_is_a_no_op() -> None:
    rng = np.random.default_rng(SEED)
    imu = synth_imu(sine_trajectory(), np.arange(0.0, 0.1, 0.01), rng)
    flt = ThesisWienerKf()
    flt.initialise(imu[0].t, imu[0])
    flt.set_reference(imu[0].t)
    before = flt.pose()
    flt.anchor_map("vertical", imu[0].t)
    after = flt.pose()
    np.testing.assert_array_equal(before.position, after.position)


def _gentle_sine_filter(duration_s: float):
    """A gentle sine motion, its IMU samples and a default ESKF initialised on the first."""
    rng = np.random.default_rng(SEED)
    traj = sine_trajectory(amplitude_m=(0.2, 0.2, 0.3), frequency_hz=(0.15, 0.2, 0.25))
    imu = synth_imu(traj, np.arange(0.0, duration_s, 0.01), rng, ImuErrorModel())
    flt = Eskf(FusionConfig())
    flt.initialise(imu[0].t, imu[0])
    return traj, imu, flt


def test_a_measurement_replayed_before_its_maps_anchor_is_taken_without_it() -> None:
    # The vertical scanner's map is anchored at 2.00 s (its slot is booked then); a
    # measurement of it stamped 1.98 s arrives late, so the history is replayed from before
    # the anchor existed. With the laser bias and its output floor on, that update has no
    # anchor, bias or map view to use and must leave them alone (it raised an IndexError).
    traj, imu, flt = _gentle_sine_filter(2.2)
    h_H, h_R = _rows([PoseAxis.X, PoseAxis.Y, PoseAxis.YAW], [SIGMA_M, SIGMA_M, SIGMA_RAD])
    v_H, v_R = _rows([PoseAxis.X, PoseAxis.Z, PoseAxis.PITCH], [SIGMA_M, SIGMA_M, SIGMA_RAD])
    systematic = np.diag([0.003, 0.003, 0.0005]) ** 2

    def measured(t, source, H, R, axes):
        z = truth_pose(traj, np.array([t]), T_REF)[0, axes]
        return PoseMeasurement(t=t, source=source, z=z, H=H, R=R + systematic,
                               R_systematic=systematic, angular_rows=(2,))

    reports = []
    for k, sample in enumerate(imu[1:], start=1):
        flt.predict_to(sample)
        t = round(sample.t, 2)
        if t == T_REF:
            flt.set_reference(T_REF)
            flt.anchor_map("horizontal", T_REF)
        if t >= T_REF and k % 4 == 0:
            flt.update(measured(t, "horizontal", h_H, h_R, [0, 1, 5]))
        if t == 2.0:
            flt.anchor_map("vertical", 2.0)
        if t == 2.02:
            reports.append(flt.update(measured(1.98, "vertical", v_H, v_R, [0, 2, 4])))
        if t > 2.02 and k % 4 == 2:
            reports.append(flt.update(measured(t, "vertical", v_H, v_R, [0, 2, 4])))
    assert reports and all(r.reason in ("ok", "chi2") for r in reports)
    assert flt.P.shape == (STATE_SIZE + 2 * SLOT_SIZE, STATE_SIZE + 2 * SLOT_SIZE)


def test_scan_offset_is_the_anchor_a_map_built_off_the_pose_sits_at() -> None:
    # A map built at a prior 0.5 m, 0.3 m and 0.2° off the filter's pose sits off by its
    # anchor: what a scan of it measures is pose − anchor, which the scanner's prior must
    # predict (a scanner without a map: zeros).
    _, imu, flt = _gentle_sine_filter(0.5)
    for sample in imu[1:]:
        flt.predict_to(sample)
    pose = flt.pose()
    off = np.array([0.5, 0.0, 0.3, 0.0, np.deg2rad(0.2), 0.0])
    flt.anchor_map("vertical", pose.t, np.concatenate([pose.position, pose.rpy]) - off)
    np.testing.assert_allclose(flt.scan_offset("vertical", pose.t), off, atol=1e-9)
    np.testing.assert_array_equal(flt.scan_offset("horizontal", pose.t), np.zeros(6))
    assert np.all(ThesisWienerKf(FusionConfig()).scan_offset("vertical", 0.0) == 0.0)
