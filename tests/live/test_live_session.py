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
