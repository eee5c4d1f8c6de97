"""Laser-only mode (issue 11): a recording without an IMU (a real LMS511 capture) replays
with the horizontal scanner alone — x, y and yaw, the other axes flagged unmeasured — and
`lru replay` says which mode it used."""

from __future__ import annotations

import csv

import numpy as np
import pytest

from lru_core.cli import main
from lru_core.config import PipelineConfig, load_config
from lru_core.evaluation.metrics import error_report
from lru_core.pipeline import LruPipeline
from lru_core.runner.replay import replay
from lru_core.sim import simulate
from lru_core.sources import InMemorySource
from lru_core.types import LaserScan, PoseAxis, PoseStatus, Rig, default_rig
from tests.helpers.lms511_capture import LMS511, ROOM_CONFIG



def test_mode_follows_the_rig_and_the_setting():
    rig = default_rig()
    no_imu = Rig(scanners=rig.scanners, imus={})
    assert LruPipeline(PipelineConfig(), rig).mode == "imu+laser"
    assert LruPipeline(PipelineConfig(), no_imu).mode == "laser-only"
    forced = PipelineConfig(mode="laser_only")
    assert LruPipeline(forced, rig).mode == "laser-only"


@pytest.fixture(scope="module")
def capture_recording(tmp_path_factory):
    if not LMS511.exists():
        pytest.skip("../shared/data/sick not present")
    out = tmp_path_factory.mktemp("lms511") / "lms511.sqlite"
    assert main(["import-capture", str(LMS511), "--out", str(out)]) == 0
    return out


def _rows(path):
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def test_real_capture_replays_laser_only_x_y_yaw(capture_recording, tmp_path, capsys):
    config = tmp_path / "lab.toml"
    config.write_text(ROOM_CONFIG)
    out = tmp_path / "poses.csv"
    capsys.readouterr()
    assert main(["replay", str(capture_recording), "--out", str(out), "--config",
                 str(config)]) == 0
    printed = capsys.readouterr().out
    assert "mode: laser-only" in printed and "x, y and yaw" in printed
    rows = _rows(out)
    assert len(rows) == 136  # one pose per scan
    settled = [r for r in rows if r["status"] == "OK"]
    assert len(settled) > 100 and rows[-1]["status"] == "OK"
    for r in settled:
        assert r["unmeasured"] == "z roll pitch"
        assert float(r["z"]) == float(r["roll"]) == float(r["pitch"]) == 0.0
    # The scanner stood still: x, y and yaw stay put, within their σ.
    for axis, limit in (("x", 0.005), ("y", 0.005), ("yaw", 0.2)):
        values = np.array([float(r[axis]) for r in settled])
        sigma = np.array([float(r[f"sigma_{axis}"]) for r in settled])
        assert np.abs(values).max() < limit, axis
        assert np.all(np.abs(values) < 3 * sigma), axis
    # What is not measured says so by its σ too: it grows with time.
    sigma_z = np.array([float(r["sigma_z"]) for r in settled])
    assert np.all(np.diff(sigma_z) > 0) and sigma_z[-1] > 0.5
    assert float(settled[-1]["sigma_x"]) < 0.01


def test_default_boxes_on_the_room_capture_say_why_nothing_is_measured(
    capture_recording, tmp_path, capsys
):
    out = tmp_path / "poses.csv"
    main(["replay", str(capture_recording), "--out", str(out)])
    captured = capsys.readouterr()
    assert "mode: laser-only" in captured.out
    assert "bounding boxes dropped every point" in captured.err
    assert all(r["status"] != "OK" for r in _rows(out))


def test_simulated_sea_without_the_imu_keeps_x_y_yaw_within_a_few_cm():
    """The same scans with the IMU removed: the horizontal scanner alone, unlevelled under
    the sea's roll and pitch, still gives x, y and yaw to a few cm / tenths of a degree."""
    run = simulate("jonswap", 8.0, seed=3)
    scans = [s for s in run.iter_samples() if isinstance(s, LaserScan)]
    source = InMemorySource(Rig(scanners=run.rig.scanners, imus={}), scans)
    result = replay(source, load_config().pipeline)
    assert result.mode == "laser-only"
    horizontal = sum(s.scanner == "horizontal" for s in scans)
    assert len(result.poses) == horizontal  # one pose per horizontal scan
    settled = [p for p in result.poses if p.status is PoseStatus.OK]
    assert len(settled) > 0.8 * len(result.poses)
    assert all(p.unmeasured == {PoseAxis.Z, PoseAxis.ROLL, PoseAxis.PITCH} for p in settled)
    t, position, rpy = result.arrays()
    report = error_report(t, position, rpy, run.truth.rereferenced(result.reference_t),
                          warmup_s=1.0)
    assert report.axes["x"].p95 < 0.01 and report.axes["y"].p95 < 0.04, report.axes
    assert report.axes["yaw"].p95 < 0.3, report.axes["yaw"]  # degrees
