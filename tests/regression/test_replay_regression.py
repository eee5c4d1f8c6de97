"""End-to-end: simulate → record → replay. Determinism, causality, accuracy, clear CLI errors."""

from __future__ import annotations

import csv

import numpy as np
import pytest

from lru_core.cli import build_parser, main
from lru_core.config import load_config
from lru_core.evaluation.metrics import error_report
from lru_core.recording import RecordingReader
from lru_core.runner.replay import replay
from lru_core.sim import simulate, write_recording
from lru_core.sources import InMemorySource, RecordingSource


@pytest.fixture(scope="module")
def recording(tmp_path_factory):
    path = tmp_path_factory.mktemp("rec") / "jonswap.sqlite"
    write_recording(simulate("jonswap", 12.0, seed=7), path)
    return path


def test_replay_is_byte_identical_and_writes_the_documented_columns(recording, tmp_path):
    a, b = tmp_path / "a.csv", tmp_path / "b.csv"
    assert main(["replay", str(recording), "--out", str(a)]) == 0
    assert main(["replay", str(recording), "--out", str(b)]) == 0
    assert a.read_bytes() == b.read_bytes()
    with open(a, newline="") as fh:
        rows = list(csv.reader(fh))
    assert rows[0][:7] == ["t", "x", "y", "z", "roll", "pitch", "yaw"]
    times = np.array([float(r[0]) for r in rows[1:]])
    assert np.all(np.diff(times) > 0)
    # one pose per IMU sample (100 Hz) once initialised
    assert 95 < (len(times) - 1) / (times[-1] - times[0]) < 105


def test_replay_meets_the_accuracy_targets_on_a_simulated_sea(recording):
    source = RecordingSource(recording)
    result = replay(source, load_config().pipeline)
    t, position, rpy = result.arrays()
    report = error_report(t, position, rpy, source.truth.rereferenced(result.reference_t))
    for axis in ("x", "y", "z"):
        assert report.axes[axis].p95 < 0.02, (axis, report.axes[axis])
        assert report.axes[axis].max < 0.05, (axis, report.axes[axis])
    assert report.axes["roll"].p95 < 0.1
    assert report.max_jump_m < 0.05


def test_replay_is_causal(recording):
    """Poses computed from a truncated stream equal those of the full stream up to the cut."""
    samples = list(RecordingSource(recording))
    rig = RecordingReader(recording).rig
    cut = samples[0].t + 6.0
    full = replay(InMemorySource(rig, samples), load_config().pipeline).arrays()
    part = replay(InMemorySource(rig, [s for s in samples if s.t <= cut]), load_config().pipeline)
    t_part, p_part, r_part = part.arrays()
    n = t_part.size
    assert n > 400
    np.testing.assert_array_equal(full[0][:n], t_part)
    np.testing.assert_array_equal(full[1][:n], p_part)
    np.testing.assert_array_equal(full[2][:n], r_part)


def test_write_poses_stores_them_in_the_recording(recording, tmp_path):
    copy = tmp_path / "copy.sqlite"
    copy.write_bytes(recording.read_bytes())
    assert main(["replay", str(copy), "--out", str(tmp_path / "p.csv"), "--write-poses"]) == 0
    poses = RecordingReader(copy).poses()
    assert poses is not None and poses.t.size > 1000
    assert len(list(RecordingReader(copy).iter_scans())) == len(list(RecordingReader(recording).iter_scans()))


def test_replay_of_a_corrupt_recording_is_a_clear_error(tmp_path, capsys):
    bad = tmp_path / "bad.sqlite"
    bad.write_bytes(b"garbage" * 1000)
    assert main(["replay", str(bad), "--out", str(tmp_path / "p.csv")]) == 2
    assert "not a readable SQLite" in capsys.readouterr().err


def test_replay_with_a_bad_config_names_the_key(recording, tmp_path, capsys):
    cfg = tmp_path / "bad.toml"
    cfg.write_text("[pipeline.output]\nrate_hz = 10\n")
    assert main(["replay", str(recording), "--out", str(tmp_path / "p.csv"), "--config", str(cfg)]) == 2
    assert "pipeline.output.rate_hz" in capsys.readouterr().err


def test_output_rate_decimates_to_the_configured_rate(recording, tmp_path):
    cfg = tmp_path / "rate.toml"
    cfg.write_text("[pipeline.output]\nrate_hz = 50\n")
    result = replay(RecordingSource(recording), load_config(cfg).pipeline)
    t = np.array([p.t for p in result.poses])
    assert 48 < (t.size - 1) / (t[-1] - t[0]) < 52


def test_thesis_configuration_runs(recording):
    # Its first 4 s (the thesis matching is several times slower than ours): every IMU
    # sample after the start-up gives a pose.
    source = RecordingSource(recording)
    first = [s for s in source if s.t < 4.0]
    result = replay(InMemorySource(source.rig, first), load_config("config/thesis.toml").pipeline)
    assert len(result.poses) > 300
    assert np.all(np.diff([p.t for p in result.poses]) > 0)


@pytest.mark.parametrize(
    "command", ["simulate", "replay", "evaluate", "bench", "import-capture", "run"]
)
def test_every_subcommand_has_help(command, capsys):
    with pytest.raises(SystemExit) as exc:
        build_parser().parse_args([command, "--help"])
    assert exc.value.code == 0
    assert "usage" in capsys.readouterr().out


def test_every_output_carries_the_latest_landmarks_in_the_body_frame(recording):
    from lru_core.pipeline import LruPipeline
    from lru_core.types import ImuSample

    source = RecordingSource(recording)
    pipeline = LruPipeline(load_config().pipeline, source.rig)
    outputs = [pipeline.step(s) for _, s in zip(range(400), source)]
    imu_outputs = [o for o, s in zip(outputs, RecordingSource(recording)) if isinstance(s, ImuSample)]
    late = imu_outputs[-1]
    assert set(late.latest_scans) == {"horizontal", "vertical"}
    landmarks = late.landmarks()
    assert landmarks, "the jacket shows landmarks to both scanners"
    # in B, the jacket's landmarks lie ahead of the LRU (x toward the target)
    assert all(6.0 < lm.points_body[0, 0] < 14.0 for lm in landmarks)


def test_replay_of_a_recording_without_imu_samples_runs_laser_only_and_says_so(
    tmp_path, capsys
):
    """Its rig lists an IMU that recorded nothing: replayed laser-only, one pose per
    horizontal scan, z/roll/pitch flagged unmeasured (was: no poses, "needs the IMU")."""
    from lru_core.types import LaserScan, default_rig
    from lru_core.recording import RecordingWriter

    path = tmp_path / "laser_only.sqlite"
    with RecordingWriter(path, default_rig()) as w:
        for k in range(5):
            w.write_scan(LaserScan(t=0.04 * k, scanner="horizontal", start_angle_rad=-1.658,
                                   step_rad=np.deg2rad(1 / 6), scan_rate_hz=25.0,
                                   ranges=np.full(1141, 9.0, dtype=np.float32)))
    out = tmp_path / "p.csv"
    assert main(["replay", str(path), "--out", str(out)]) == 0
    assert "mode: laser-only" in capsys.readouterr().out
    with open(out, newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == 5
    assert all(set(r["unmeasured"].split()) >= {"z", "roll", "pitch"} for r in rows)


def test_bench_times_every_matched_scan_and_runs_the_peer_icp(recording):
    from lru_core.evaluation.bench import STAGES, bench, format_bench

    source = RecordingSource(recording)
    result = bench(source, load_config().pipeline, warmup_scans=20, peer_every=5)
    scans = RecordingReader(recording).counts()["laser_scans"]
    n = len(result.laser_update_ms)
    # every scan after the warm-up is timed (each scanner's reference scan is not)
    assert scans - 20 - 2 <= n <= scans - 20
    assert all(len(result.stage_ms[s]) == n for s in STAGES)
    assert all(u > 0 for u in result.laser_update_ms)
    # a laser update includes its stages
    assert np.median(result.laser_update_ms) >= np.median(result.stage_ms["total"])
    assert len(result.imu_step_us) > 0.9 * 100 * 12.0 - n
    assert n // 5 - 2 <= len(result.peer_icp_ms) == len(result.ours_icp_ms) <= n // 5 + 2
    assert np.median(result.icp_disagreement_mm) < 50.0
    text = format_bench(result, "test")
    assert "laser update" in text and "ratio peer/ours" in text
