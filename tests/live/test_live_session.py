"""LiveSession: builds the live path part by part and closes what it built, newest first,
also when building fails half-way; a recording can be attached and detached while it runs."""

from __future__ import annotations

import socket
import sqlite3
import threading
import time

import pytest

from lru_core.config import config_from_dict
from lru_core.live.session import LiveSession, LiveSetupError
from lru_core.recording import RecordingReader


def _port_open(port: int) -> bool:
    with socket.socket() as s:
        s.settimeout(0.2)
        return s.connect_ex(("127.0.0.1", port)) == 0


def test_a_failure_half_way_closes_what_was_built() -> None:
    cfg = config_from_dict({"drivers": {"live": {"scanners": ["nonexistent"]}}})
    session = LiveSession(cfg, simulate="default", duration_s=5.0, in_process=True)
    with pytest.raises(LiveSetupError, match="nonexistent"):
        session.__enter__()
    # The emulators were started before the scanner names were checked: they are gone again.
    ports = session.emulators.scanner_ports
    assert ports and not any(_port_open(p) for p in ports.values())
    assert session.runner is None


def test_a_recording_attached_mid_run_is_a_valid_file_with_its_events(tmp_path) -> None:
    cfg = config_from_dict({"drivers": {"live": {"status_period_s": 0.0}}})
    path = tmp_path / "mid.sqlite"
    with LiveSession(cfg, simulate="default", duration_s=6.0, in_process=True) as session:
        def record_a_while() -> None:
            time.sleep(1.5)
            recorder = session.new_recorder(path, extra_meta={"name": "mid-run"})
            session.recorder.attach(recorder)
            recorder.event(0.0, "note", "started mid-run", actor="test", data={"k": 1})
            time.sleep(1.5)
            session.recorder.detach().close()

        helper = threading.Thread(target=record_a_while, daemon=True)
        helper.start()
        report = session.run(4.0)
        helper.join(5.0)
    assert report.imu_samples > 200
    with RecordingReader(path) as reader:
        counts = reader.counts()
        assert reader.meta["name"] == "mid-run" and reader.meta["source"] == "live-simulated"
        assert "config" in reader.meta and set(reader.rig.scanners) == {"horizontal", "vertical"}
        assert 100 <= counts["imu_samples"] <= 200  # 1.5 s of 100 Hz, not the whole run
        assert counts["laser_scans"] >= 40 and counts["poses"] > 0
        assert sum(1 for _ in reader.iter_samples()) == counts["imu_samples"] + counts["laser_scans"]
    db = sqlite3.connect(path)
    rows = db.execute("SELECT t, kind, actor, message, data, utc FROM events").fetchall()
    db.close()
    assert [r[1:5] for r in rows] == [("note", "test", "started mid-run", '{"k":1}')]
    assert rows[0][5].endswith("+00:00")


def test_a_reference_reset_keeps_the_boxes_set_at_run_time() -> None:
    from lru_core.config.preprocess import ScanBox
    from lru_core.live.gate import OutputGate
    from lru_core.live.hub import SampleHub
    from lru_core.live.runner import LiveRunner
    from lru_core.types import default_rig

    cfg = config_from_dict({})
    rig = default_rig()
    gate = OutputGate()
    gate.observe("OK", 0.0)
    runner = LiveRunner(cfg, rig, SampleHub(), [], gate=gate)
    name = next(iter(rig.scanners))
    boxes = [ScanBox(kind="include", frame="vessel", x_min_m=7.0, x_max_m=15.0,
                     second_min_m=-5.0, second_max_m=5.0),
             ScanBox(kind="exclude", frame="target", x_min_m=8.0, x_max_m=9.0,
                     second_min_m=-1.0, second_max_m=1.0)]
    runner.pipeline.set_boxes(name, boxes)
    old = runner.pipeline
    future = runner.submit(runner.reset_pipeline)
    runner._drain_commands()  # what the loop does between two samples
    assert future.done() and future.exception() is None
    assert runner.pipeline is not old and tuple(runner.pipeline.boxes(name)) == tuple(boxes)
    assert gate.status == "INITIALISING"  # no OK left over from the old reference


def test_a_stop_asked_during_the_build_never_starts_the_sensors() -> None:
    session = LiveSession(config_from_dict({}), simulate="default", duration_s=3.0,
                          in_process=True)
    session.stop()  # e.g. SIGTERM while the pipeline warms up
    with session:
        report = session.run(30.0)
        assert session.emulators.emulator("horizontal").request_names() == []
    assert report.outputs_sent == 0 and report.imu_samples == 0
