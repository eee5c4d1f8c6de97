"""Shipped scenarios, scenario-file errors, determinism, obstructions and recordings."""

from __future__ import annotations

import dataclasses
import math
import sqlite3

from pathlib import Path

import numpy as np
import pytest

from lru_core.recording import RecordingReader
from lru_core.sim import (
    ScenarioError,
    available_platforms,
    available_scenarios,
    load_scenario,
    scenario_from_dict,
    simulate,
    write_recording,
)
from lru_core.types import ImuSample, LaserScan

SHIPPED = [
    "default", "thesis_sines", "jonswap", "person", "occlusion", "crane", "seapath",
    "wind_turbine",
    *(f"sled_{m}" for m in ("ss1", "s1", "ss2", "s2", "ss3", "s3", "ss4", "s4")),
]


def test_everything_promised_is_shipped():
    assert set(SHIPPED) <= set(available_scenarios())
    assert {"thesis_sim", "thesis_test", "jacket", "wind_turbine"} <= set(available_platforms())


def _points_in_box(scan: LaserScan, rpy_at_scan) -> int:
    """Returns in the default bounding box x ∈ [6.5, 13], |y| ≤ 15 of the scan plane."""
    p = scan.points_xyz()
    ok = (scan.ranges > 0) & (p[:, 0] >= 6.5) & (p[:, 0] <= 13.0) & (np.abs(p[:, 1]) <= 15.0)
    return int(ok.sum())


@pytest.mark.parametrize("name", SHIPPED)
def test_both_scanners_keep_seeing_the_target(name):
    seapath_log = Path(__file__).resolve().parents[3] / "shared" / "data" / "ship_motion"
    if name == "seapath" and not seapath_log.is_dir():
        pytest.skip("../shared/data/ship_motion not present")
    run = simulate(name, duration_s=12.0, seed=1)
    for scanner in ("horizontal", "vertical"):
        scans = [s for s in run.scans if s.scanner == scanner]
        assert len(scans) == 300
        counts = np.array([_points_in_box(s, None) for s in scans])
        assert counts.min() >= 20, f"{name}/{scanner}: a scan with only {counts.min()} points"
    assert len(run.imu) == 1200


def test_truth_is_zero_at_the_reference_instant_and_matches_the_track():
    run = simulate("default", duration_s=5.0, seed=2)
    assert run.reference_time == run.scans[0].t
    pos, rpy = run.truth_at([run.reference_time])
    np.testing.assert_allclose(pos[0], 0.0, atol=1e-12)
    assert rpy[0, 2] == pytest.approx(0.0, abs=1e-12)
    assert abs(rpy[0, 0]) > 0  # roll stays absolute
    assert np.all(np.diff(run.truth.t) == pytest.approx(0.01))
    p2, r2 = run.truth.interpolate(np.array([1.234]))
    q2, s2 = run.truth_at([1.234])
    np.testing.assert_allclose(p2, q2, atol=1e-4)
    np.testing.assert_allclose(r2, s2, atol=1e-5)


def test_iter_samples_is_time_ordered_and_complete():
    run = simulate("sled_s2", duration_s=2.0, seed=0)
    samples = list(run.iter_samples())
    assert len(samples) == len(run.scans) + len(run.imu)
    times = [s.t for s in samples]
    assert times == sorted(times)
    assert any(isinstance(s, ImuSample) for s in samples[:5])


def test_same_seed_same_run_and_batches_do_not_matter():
    a = simulate("person", duration_s=3.0, seed=11)
    b = simulate("person", duration_s=3.0, seed=11)
    scenario = load_scenario("person")
    small_batches = scenario.sim.model_copy(update={"scan_batch": 7})
    small = simulate(dataclasses.replace(scenario, sim=small_batches), duration_s=3.0, seed=11)
    c = simulate("person", duration_s=3.0, seed=12)
    for other in (b, small):
        assert [s.t for s in a.scans] == [s.t for s in other.scans]
        for x, y in zip(a.scans, other.scans):
            np.testing.assert_array_equal(x.ranges, y.ranges)
        np.testing.assert_array_equal([s.accel for s in a.imu], [s.accel for s in other.imu])
    assert any(not np.array_equal(x.ranges, y.ranges) for x, y in zip(a.scans, c.scans))


def test_recording_round_trip_is_deterministic(tmp_path):
    paths = [tmp_path / "a.sqlite", tmp_path / "b.sqlite"]
    for p in paths:
        write_recording(simulate("crane", duration_s=2.0, seed=5), p)

    def content(p):
        with sqlite3.connect(p) as db:
            return [db.execute(f"SELECT * FROM {t} ORDER BY id").fetchall()
                    for t in ("laser_scans", "imu_samples")] + [
                db.execute("SELECT * FROM truth ORDER BY t").fetchall()]

    assert content(paths[0]) == content(paths[1])
    run = simulate("crane", duration_s=2.0, seed=5)
    reader = RecordingReader(paths[0])
    assert set(reader.rig.scanners) == {"horizontal", "vertical"}
    samples = list(reader.iter_samples())
    scans = [s for s in samples if isinstance(s, LaserScan)]
    assert len(scans) == len(run.scans)
    np.testing.assert_array_equal(scans[7].ranges, run.scans[7].ranges)
    assert scans[7].step_rad == pytest.approx(math.radians(1 / 6))
    truth = reader.truth()
    np.testing.assert_allclose(truth.position, run.truth.position, atol=1e-9)
    assert reader.meta["scenario"] == "crane" and reader.meta["seed"] == "5"


def _hits_of(run, scanner, predicate):
    return [s for s in run.scans if s.scanner == scanner and predicate(s)]


def test_hidden_landmark_disappears_for_its_window():
    data = {
        "platform": {"primitives": [
            {"type": "cylinder", "name": "pillar", "center_m": [8.0, 0.0, 0.0], "radius_m": 0.2,
             "length_m": 4.0}]},
        "motion": {"type": "static"},
        "obstructions": [{"type": "hide", "primitives": ["pillar"], "start_s": 1.0, "end_s": 2.0}],
        "lms511": {"dropout_probability": 0.0, "spray_probability": 0.0},
    }
    run = simulate(scenario_from_dict(data), duration_s=3.0, seed=0)
    for s in (x for x in run.scans if x.scanner == "horizontal"):
        mid = s.t + s.duration / 2
        seen = np.count_nonzero(s.ranges) > 0
        assert seen == (not 1.0 <= mid <= 2.0), mid


def test_hide_of_unknown_primitive_names_it():
    data = {"platform": "thesis_test", "motion": {"type": "static"},
            "obstructions": [{"type": "hide", "primitives": ["nope"], "start_s": 1, "end_s": 2}]}
    with pytest.raises(ScenarioError, match=r"obstructions\.0\.primitives.*nope"):
        scenario_from_dict(data, "x.toml")


def test_walking_person_crosses_both_scan_planes():
    run = simulate("person", duration_s=16.0, seed=0)
    base = simulate("sled_s4", duration_s=16.0, seed=0)
    for scanner in ("horizontal", "vertical"):
        near = []
        for s, b in zip(run.scans, base.scans):
            if s.scanner != scanner:
                continue
            # Returns nearer than the target that the no-person run lacks: the person.
            closer = (s.ranges > 0) & ((b.ranges == 0) | (s.ranges < b.ranges - 0.3))
            near.append(int(closer.sum()))
        near = np.array(near)
        assert np.sum(near > 10) > 10, scanner  # seen in many scans …
        assert np.sum(near <= 2) > 10, scanner  # … but not all the time


def test_crane_block_passes_through_the_view():
    run = simulate("crane", duration_s=32.0, seed=0)
    base_data = load_scenario("crane")
    quiet = dataclasses.replace(base_data, obstructions=type(base_data.obstructions)())
    base = simulate(quiet, duration_s=32.0, seed=0)
    changed = [float(np.mean(np.abs(s.ranges - b.ranges) > 0.3))
               for s, b in zip(run.scans, base.scans) if s.scanner == "horizontal"]
    assert max(changed[:100]) < 0.01  # before t = 5 s the block is not there
    assert max(changed) > 0.02


def _bad(tmp_path, text):
    p = tmp_path / "bad.toml"
    p.write_text(text)
    with pytest.raises(ScenarioError) as info:
        load_scenario(p)
    return str(info.value)


def test_bad_scenario_files_name_file_and_key(tmp_path):
    ok = 'platform = "jacket"\n[motion]\ntype = "static"\n'
    msg = _bad(tmp_path, ok + "colour = 3\n")
    assert "bad.toml" in msg and "colour" in msg
    msg = _bad(tmp_path, ok.replace('"static"', '"jonswap"\nhs_m = -1'))
    assert "motion.jonswap.hs_m" in msg
    msg = _bad(tmp_path, 'platform = "jacket"\n[motion]\ntype = "warp"\n')
    assert "motion" in msg
    msg = _bad(tmp_path, ok + "[lms511]\nrange_noise_m = 'big'\n")
    assert "lms511.range_noise_m" in msg
    msg = _bad(tmp_path, ok + "[rig.scanners.vertical.lms511]\nresolution_deg = 0.3\n")
    assert "rig.scanners.vertical.lms511.resolution_deg" in msg
    msg = _bad(tmp_path, ok + "[imu]\nrate_hz = 0\n")
    assert "imu.rate_hz" in msg
    msg = _bad(tmp_path, 'platform = "atlantis"\n[motion]\ntype = "static"\n')
    assert "atlantis" in msg and "jacket" in msg
    msg = _bad(tmp_path, ok + "[[obstructions]]\ntype = \"person\"\nfloor_z_m = 0\n")
    assert "obstructions.0.person.path_xy_m" in msg
    msg = _bad(tmp_path, "platform = \n")
    assert "not valid TOML" in msg
    msg = _bad(tmp_path, ok + "[motion.x]\n")
    assert "motion" in msg


def test_bad_platform_files_name_file_and_key(tmp_path):
    p = tmp_path / "plat.toml"
    p.write_text('[[primitives]]\ntype = "cylinder"\ncenter_m = [1, 2, 3]\nradius_m = 0.2\n')
    data = {"platform": str(p), "motion": {"type": "static"}}
    with pytest.raises(ScenarioError, match=r"plat\.toml[\s\S]*primitives\.0\.cylinder\.length_m"):
        scenario_from_dict(data)
    p.write_text('[[primitives]]\ntype = "sphere"\ncenter_m = [1, 2, 3]\n')
    with pytest.raises(ScenarioError, match=r"primitives\.0"):
        scenario_from_dict(data)


def test_unknown_scenario_lists_the_known_ones():
    with pytest.raises(ScenarioError, match="unknown scenario 'nope'.*default"):
        load_scenario("nope")


def test_cli_simulate_writes_a_recording(tmp_path, capsys):
    from lru_core.cli import main

    out = tmp_path / "run.sqlite"
    assert main(["simulate", "--scenario", "sled_ss1", "--duration", "1", "--seed", "3",
                 "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "50 scans" in text and "100 IMU samples" in text and "real time" in text
    assert RecordingReader(out).truth() is not None
    assert main(["simulate", "--scenario", "nope", "--out", str(out)]) == 2
    assert "unknown scenario" in capsys.readouterr().err


def test_windows_continue_one_run():
    whole = simulate("person", duration_s=4.0, seed=9)
    parts = [simulate("person", duration_s=d, seed=9, start_s=s0, reference_time=0.0)
             for s0, d in ((0.0, 1.37), (1.37, 2.63))]
    scans = [s for p in parts for s in p.scans]
    assert [(s.t, s.scanner) for s in scans] == [(s.t, s.scanner) for s in whole.scans]
    for a, b in zip(scans, whole.scans):
        np.testing.assert_array_equal(a.ranges, b.ranges)
    imu = [s for p in parts for s in p.imu]
    assert [s.t for s in imu] == [s.t for s in whole.imu]
    np.testing.assert_array_equal([s.accel for s in imu], [s.accel for s in whole.imu])
    np.testing.assert_array_equal([s.gyro for s in imu], [s.gyro for s in whole.imu])
    euler_diff = np.abs(np.array([s.euler for s in imu]) - [s.euler for s in whole.imu])
    assert euler_diff.max() <= math.radians(1 / 16) + 1e-12
    truth_t = np.concatenate([p.truth.t for p in parts])
    np.testing.assert_allclose(truth_t, whole.truth.t, atol=1e-12)


def test_sim_config_defaults_are_overridden_by_the_scenario(tmp_path):
    from lru_core.config.sim import SimConfig, SimLms511Config

    defaults = SimConfig(lms511=SimLms511Config(range_noise_m=0.02, dropout_probability=0.1))
    p = tmp_path / "s.toml"
    p.write_text(
        'platform = "jacket"\n[motion]\ntype = "static"\n[lms511]\nrange_noise_m = 0.001\n'
    )
    scenario = load_scenario(p, defaults)
    cfg = scenario.scanners["horizontal"].cfg
    assert cfg.range_noise_m == 0.001 and cfg.dropout_probability == 0.1
    assert load_scenario(p).scanners["vertical"].cfg.dropout_probability == 0.001
