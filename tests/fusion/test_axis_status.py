"""Per-axis status (issue 11): an axis no sensor measures is flagged, DEGRADED on its own,
and its σ grows honestly, while the measured axes stay OK and are sent."""

from __future__ import annotations

import json

import numpy as np
import pytest

from lru_core.config import load_config
from lru_core.evaluation.metrics import error_report
from lru_core.fusion.axes import measured_axes
from lru_core.runner.replay import pose_csv_row, replay
from lru_core.sim import simulate
from lru_core.sim.scenario import scenario_from_dict
from lru_core.sources import InMemorySource
from lru_core.telegrams.json_state import decode_json_state, encode_json_state
from lru_core.telegrams.tss1 import encode_tss1, parse_tss1
from lru_core.types import Pose, PoseAxis, PoseMeasurement, PoseStatus

X, Y, Z, ROLL, PITCH, YAW = PoseAxis


def _rows(*rows, sigma=0.002):
    h = np.array(rows, dtype=float)
    return PoseMeasurement(1.0, "s", np.zeros(len(rows)), h, np.eye(len(rows)) * sigma**2)


def test_measured_axes_come_from_the_information_not_from_which_columns_are_set():
    unit = np.eye(6)
    assert measured_axes(_rows(unit[X], unit[Y], unit[YAW]), 0.05, 0.005) == (X, Y, YAW)
    # A wall at 30°: only x cos α + y sin α (and yaw). Neither x nor y alone.
    oblique = np.cos(0.5) * unit[X] + np.sin(0.5) * unit[Y]
    assert measured_axes(_rows(oblique, unit[YAW]), 0.05, 0.005) == (YAW,)
    # Two walls at different angles pin both down again.
    other = np.cos(-0.7) * unit[X] + np.sin(-0.7) * unit[Y]
    assert measured_axes(_rows(oblique, other), 0.05, 0.005) == (X, Y)
    # A row too weak to count.
    assert measured_axes(_rows(unit[Z], sigma=0.2), 0.05, 0.005) == ()


def test_an_axis_held_only_in_combination_gets_the_measured_bound_as_its_sigma():
    # Without gravity's roll and pitch counted (gravity_sigma_deg None), as before session 13.
    from lru_core.config.axes import AxesConfig
    from lru_core.fusion.axes import AxisTracker

    cfg = AxesConfig(gravity_sigma_deg=None)
    tracker = AxisTracker(cfg)
    tracker.reset_reference(0.0)
    unit = np.eye(6)
    cov = np.diag([1e-6, 1e-6, 4e-6, 1e-7, 1e-7, 1e-7])
    cov[2, 4] = cov[4, 2] = 0.4 * np.sqrt(4e-6 * 1e-7)  # heave correlated with pitch
    # x, y and yaw measured at 10 Hz; heave only with pitch (a surface 8 m away: z + 8 pitch)
    for k in range(30):
        m = _rows(unit[X], unit[Y], unit[YAW], unit[Z] + 8.0 * unit[PITCH], sigma=0.002)
        tracker.observe(PoseMeasurement(0.1 * k, "s", m.z, m.H, m.R))
    unmeasured = tracker.unmeasured(3.0)
    assert Z in unmeasured and X not in unmeasured
    wide = tracker.widen(cov, unmeasured, 3.0)
    sigma = np.sqrt(np.diag(wide))
    assert sigma[Z] == pytest.approx(cfg.measured_sigma_m)
    assert np.allclose(sigma[[X, Y, YAW]], np.sqrt(np.diag(cov))[[X, Y, YAW]])
    corr = wide[Z, PITCH] / (sigma[Z] * sigma[PITCH])
    assert corr == pytest.approx(0.4) and np.all(np.linalg.eigvalsh(wide) > 0)
    # A coast (no laser for longer than unmeasured_after_s): the axes the laser measured
    # until it stopped keep the filter's own (growing) σ; heave, unmeasured before, keeps
    # the bound instead of dropping to the filter's confident number.
    coasting = tracker.widen(cov, tracker.unmeasured(9.0), 9.0)
    assert np.allclose(np.diag(coasting)[[X, Y, YAW]], np.diag(cov)[[X, Y, YAW]])
    assert np.sqrt(coasting[Z, Z]) == pytest.approx(cfg.measured_sigma_m)
    # Every axis measured until the laser stopped: nothing is raised.
    measured_all = AxisTracker(AxesConfig())
    measured_all.reset_reference(0.0)
    for k in range(30):
        m = _rows(*unit, sigma=0.002)
        measured_all.observe(PoseMeasurement(0.1 * k, "s", m.z, m.H, m.R))
    assert measured_all.widen(cov, measured_all.unmeasured(9.0), 9.0) is cov


def test_heave_held_with_gravitys_pitch_is_measured_with_that_sigma_but_not_from_ends():
    # A slab 8 m ahead gives z + 8 pitch; with pitch known to gravity_sigma_deg (0.1°) that
    # pins heave to √(σ² + (8 m · 0.1°)²) = 1.4 cm: measured, and its σ at least that. The
    # same row from the tops of vertical members alone (their error is the beam step's
    # quantisation, which no averaging removes) leaves heave unmeasured, and so does a
    # tracker without gravity (laser-only: roll and pitch unknown).
    import math

    from lru_core.config.axes import AxesConfig
    from lru_core.fusion.axes import AxisTracker

    cfg = AxesConfig()
    unit = np.eye(6)
    cov = np.diag([1e-6, 1e-6, 4e-6, 1e-7, 1e-7, 1e-7])

    def track(member_ends_only=False, **kwargs):
        tracker = AxisTracker(cfg, **kwargs)
        tracker.reset_reference(0.0)
        for k in range(30):
            m = _rows(unit[X], unit[Y], unit[YAW], unit[Z] + 8.0 * unit[PITCH], sigma=0.002)
            tracker.observe(PoseMeasurement(0.1 * k, "s", m.z, m.H, m.R,
                                            member_ends_only=member_ends_only))
        return tracker

    held = track()
    assert Z not in held.unmeasured(3.0)
    sigma_z = math.sqrt(held.widen(cov, held.unmeasured(3.0), 3.0)[Z, Z])
    assert sigma_z == pytest.approx(math.hypot(0.002, 8.0 * math.radians(0.1)), rel=1e-3)
    # A filter already surer than that keeps the floor; one less sure keeps its own σ.
    loose = np.diag([1e-6, 1e-6, 0.03**2, 1e-7, 1e-7, 1e-7])
    assert held.widen(loose, held.unmeasured(3.0), 3.0)[Z, Z] == loose[Z, Z]
    # Measured on its own later: the floor goes.
    m = _rows(unit[Z], sigma=0.002)
    held.observe(PoseMeasurement(3.1, "s", m.z, m.H, m.R))
    assert held.widen(cov, held.unmeasured(3.1), 3.1)[Z, Z] == cov[Z, Z]

    ends = track(member_ends_only=True)
    assert Z in ends.unmeasured(3.0)
    assert math.sqrt(ends.widen(cov, ends.unmeasured(3.0), 3.0)[Z, Z]) == pytest.approx(
        cfg.measured_sigma_m)
    laser_only = track(gravity_axes=())
    assert Z in laser_only.unmeasured(3.0)


def _pose(status=PoseStatus.OK, unmeasured=frozenset()):
    return Pose(2.0, np.array([0.1, -0.2, 0.3]), np.deg2rad([1.0, -2.0, 3.0]), np.zeros(3),
                np.zeros(3), np.eye(6) * 1e-4, status, unmeasured=frozenset(unmeasured))


def test_per_axis_status_in_the_json_telegram_tss1_and_csv():
    pose = _pose(unmeasured={Z})
    assert pose.axis_status(Z) is PoseStatus.DEGRADED and pose.axis_status(X) is PoseStatus.OK
    obj = json.loads(encode_json_state(pose, 3))
    assert obj["status"] == "OK"
    assert obj["axes"]["z"] == {"status": "DEGRADED", "measured": False}
    assert all(obj["axes"][a] == {"status": "OK", "measured": True}
               for a in ("x", "y", "roll", "pitch", "yaw"))
    assert decode_json_state(encode_json_state(pose, 3))[1].unmeasured == {Z}
    # TSS1 carries heave, roll and pitch: its one letter is theirs (unaided heave: U).
    assert parse_tss1(encode_tss1(pose))["status"] == "U"
    assert parse_tss1(encode_tss1(_pose(unmeasured={YAW})))["status"] == "F"
    assert parse_tss1(encode_tss1(_pose(PoseStatus.LOST, {Z})))["status"] == "u"
    assert pose_csv_row(_pose(unmeasured={Z, ROLL, PITCH}))[-1] == "z roll pitch"
    assert pose_csv_row(_pose())[-1] == ""
    # An older sender without "axes" decodes as every axis measured.
    del obj["axes"]
    assert decode_json_state(json.dumps(obj))[1].unmeasured == frozenset()


def _pillar(name, x, y):
    return {"name": name, "type": "cylinder", "center_m": [x, y, 0.0], "axis": "z",
            "radius_m": 0.18, "length_m": 12.0}


@pytest.fixture(scope="module")
def no_heave_run():
    """Pillars and a wall for the horizontal scanner; in the vertical plane only that wall
    (a vertical line, which says nothing about heave) and two thin slabs seen edge-on
    (a few points each, no line): heave is unobservable."""
    primitives = [
        _pillar("a", 8.0, -2.5), _pillar("b", 9.5, 1.5), _pillar("c", 11.0, 3.5),
        _pillar("d", 10.0, -5.0),
        # Reaching past the box (z ±15 m): a wall whose top edge the vertical scanner saw
        # would give heave by that edge (lru_core.landmarks.ends).
        {"name": "wall", "type": "plane", "center_m": [12.5, 0.0, 0.0],
         "normal": [1.0, 0.0, 0.0], "size_m": [20.0, 40.0]},
        {"name": "slab_high", "type": "box", "center_m": [9.0, 0.0, 2.5],
         "size_m": [0.25, 6.0, 0.03]},
        {"name": "slab_low", "type": "box", "center_m": [10.0, 0.0, -2.5],
         "size_m": [0.25, 6.0, 0.03]},
    ]
    scenario = scenario_from_dict({
        "name": "no_heave", "description": "heave unobservable", "duration_s": 7.0,
        "platform": {"name": "no_heave", "description": "pillars, wall, thin slabs",
                     "primitives": primitives},
        "motion": {"type": "jonswap", "hs_m": 1.0, "tz_s": 6.0, "drift": False, "seed": 3},
    })
    run = simulate(scenario, 7.0, seed=5)
    scanned = {}

    def count(_, out):
        if out.scan_result is not None:
            key = (out.scan_result.scanner, out.scan_result.status)
            scanned[key] = scanned.get(key, 0) + 1

    result = replay(InMemorySource(run.rig, list(run.iter_samples())), load_config().pipeline,
                    on_output=count)
    return run, result, scanned


def test_unobservable_heave_is_flagged_and_its_sigma_grows_the_other_axes_stay_ok(no_heave_run):
    run, result, scanned = no_heave_run
    # The scene really gives the vertical scanner nothing to fit.
    assert scanned.get(("vertical", "ok"), 0) == 0 and scanned[("horizontal", "ok")] > 100
    poses = [p for p in result.poses if p.t - result.reference_t > 1.5]
    assert len(poses) > 400
    for p in poses:
        assert p.status is PoseStatus.OK, p.t  # not LOST for all
        assert p.unmeasured == {Z}
        assert p.axis_status(Z) is PoseStatus.DEGRADED
        assert all(p.axis_status(a) is PoseStatus.OK for a in (X, Y, ROLL, PITCH, YAW))
    sz = np.array([np.sqrt(p.covariance[Z, Z]) for p in poses])
    sxy = np.array([np.sqrt(max(p.covariance[X, X], p.covariance[Y, Y])) for p in poses])
    assert np.all(np.diff(sz) >= 0) and sz[-1] > 2 * sz[0] and sz[-1] > 1.0  # honest, growing
    assert sxy.max() < 0.01
    # The measured axes are as accurate as usual; heave's error stays within its σ.
    t, position, rpy = result.arrays()
    report = error_report(t, position, rpy, run.truth.rereferenced(result.reference_t),
                          warmup_s=1.5)
    for axis in ("x", "y"):
        assert report.axes[axis].p95 < 0.02, (axis, report.axes[axis])
    assert report.axes["roll"].p95 < 0.1
    truth_z = run.truth.rereferenced(result.reference_t)
    z_err = np.abs(np.array([p.position[Z] for p in poses])
                   - np.interp([p.t for p in poses], truth_z.t, truth_z.position[:, 2]))
    assert np.all(z_err < 3 * sz)


def test_an_unmeasured_heave_keeps_its_bound_while_a_combination_holds_it_then_drifts():
    # A leg's top 11.6 m ahead gives heave only as z − 11.6 m · pitch (pitch on gravity): z
    # stays unmeasured at the constant bound. Once the rolling plane misses the top and no
    # row has z in it, heave drifts on the accelerometer bias: ½ b t² since the last row.
    from lru_core.config.axes import AxesConfig
    from lru_core.fusion.axes import AxisTracker

    cfg = AxesConfig()
    bias = 0.05
    tracker = AxisTracker(cfg, heave_drift_m_s2=bias)
    tracker.reset_reference(0.0)
    unit = np.eye(6)
    for k in range(40):
        m = _rows(unit[X], unit[Z] - 11.6 * unit[PITCH], sigma=0.02)
        tracker.observe(PoseMeasurement(0.1 * k, "s", m.z, m.H, m.R, member_ends_only=True))
    cov = np.diag([1e-6, 1e-6, 1e-6, 1e-7, 1e-7, 1e-7])

    def heave_sigma(t):
        return float(np.sqrt(tracker.widen(cov, tracker.unmeasured(t), t)[Z, Z]))

    assert Z in tracker.unmeasured(3.95)
    assert heave_sigma(3.95) == pytest.approx(cfg.measured_sigma_m)
    # The last row with z in it was at 3.9 s; x alone from then on.
    for k in range(40, 80):
        m = _rows(unit[X])
        tracker.observe(PoseMeasurement(0.1 * k, "s", m.z, m.H, m.R))
    assert heave_sigma(7.9) == pytest.approx(np.hypot(cfg.measured_sigma_m, 0.5 * bias * 16.0))


def test_an_unmeasured_heading_and_what_it_moves_drift_but_gravity_axes_do_not():
    # One pillar: x measured, y and yaw only as one combination (y + 10 m · yaw), heave not at
    # all. Without the laser on it the heading drifts by the gyro bias: yaw's floor grows by
    # the bias prior per second since yaw was last measured, y's by that times the lever;
    # heave (held through pitch, on gravity) keeps the constant bound.
    from lru_core.config.axes import AxesConfig
    from lru_core.fusion.axes import AxisTracker

    cfg = AxesConfig()
    drift = np.deg2rad(0.15)
    tracker = AxisTracker(cfg, heading_drift_rad_s=drift)
    tracker.reset_reference(0.0)
    unit = np.eye(6)
    for k in range(200):
        m = _rows(unit[X], unit[Y] + 10.0 * unit[YAW], sigma=0.002)
        tracker.observe(PoseMeasurement(0.1 * k, "s", m.z, m.H, m.R))
    cov = np.diag([1e-6, 1e-6, 1e-6, 1e-7, 1e-7, 1e-7])
    sigma = np.sqrt(np.diag(tracker.widen(cov, tracker.unmeasured(20.0), 20.0)))
    assert {Y, Z, YAW} <= tracker.unmeasured(20.0) and X not in tracker.unmeasured(20.0)
    bound_rad = np.deg2rad(cfg.measured_sigma_deg)
    assert sigma[YAW] == pytest.approx(np.hypot(bound_rad, drift * 20.0))
    assert sigma[Y] == pytest.approx(np.hypot(cfg.measured_sigma_m,
                                              cfg.heading_lever_m * drift * 20.0))
    assert sigma[Z] == pytest.approx(cfg.measured_sigma_m)
    assert sigma[X] == pytest.approx(1e-3)
