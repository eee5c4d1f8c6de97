"""Recording format v1: round trips, ordering, WAL durability and clear errors."""

from __future__ import annotations

import sqlite3
import subprocess
import sys

import numpy as np
import pytest

from lru_core.recording import RecordingError, RecordingReader, RecordingWriter
from lru_core.types import ImuSample, LaserScan, Pose, PoseStatus, default_rig


def _scan(t: float, scanner: str = "horizontal", n: int = 1141) -> LaserScan:
    rng = np.random.default_rng(int(t * 1000))
    ranges = rng.uniform(0.5, 20.0, n).astype(np.float32)
    ranges[::7] = 0.0
    return LaserScan(
        t=t,
        scanner=scanner,
        start_angle_rad=np.deg2rad(-95.0),
        step_rad=np.deg2rad(1.0 / 6.0),
        scan_rate_hz=25.0,
        ranges=ranges,
        rssi=rng.integers(0, 255, n).astype(np.uint16),
    )


def _imu(t: float, euler: bool = True) -> ImuSample:
    return ImuSample(
        t=t,
        imu="imu",
        accel=np.array([0.1, -0.2, 9.81]),
        gyro=np.array([0.01, 0.02, -0.03]),
        euler=np.deg2rad([1.0, 2.0, 3.0]) if euler else None,
    )


def test_round_trip_preserves_samples_and_rig(tmp_path):
    path = tmp_path / "rec.sqlite"
    scans = [_scan(0.04 * k, "horizontal" if k % 2 else "vertical") for k in range(6)]
    imus = [_imu(0.01 * k, euler=k % 3 != 0) for k in range(25)]
    with RecordingWriter(path, default_rig(), config_toml="[pipeline]\n") as w:
        for s in scans:
            w.write_scan(s, raw=b"\x02\x02\x02\x02raw")
        for s in imus:
            w.write_imu(s)
        w.write_truth(0.0, [1.0, 2.0, 3.0], np.deg2rad([4.0, 5.0, 6.0]))
    r = RecordingReader(path)
    assert r.rig.to_json() == default_rig().to_json()
    assert r.config_toml == "[pipeline]\n"
    got_scans = list(r.iter_scans())
    assert len(got_scans) == 6
    for a, b in zip(sorted(scans, key=lambda s: s.t), got_scans):
        assert a.scanner == b.scanner and a.t == b.t
        np.testing.assert_array_equal(a.ranges, b.ranges)
        np.testing.assert_array_equal(a.rssi, b.rssi)
        assert b.start_angle_rad == pytest.approx(a.start_angle_rad, abs=1e-12)
    got_imu = list(r.iter_imu())
    assert [s.euler is None for s in got_imu] == [k % 3 == 0 for k in range(25)]
    np.testing.assert_allclose(got_imu[1].euler, np.deg2rad([1.0, 2.0, 3.0]))
    truth = r.truth()
    np.testing.assert_allclose(truth.rpy[0], np.deg2rad([4.0, 5.0, 6.0]))
    assert len(list(r.iter_raw())) == 6


def test_samples_stream_in_time_order_imu_first_on_ties(tmp_path):
    path = tmp_path / "rec.sqlite"
    with RecordingWriter(path, default_rig()) as w:
        w.write_scan(_scan(0.04))
        w.write_imu(_imu(0.05))
        w.write_imu(_imu(0.04))
        w.write_imu(_imu(0.0))
    kinds = [(type(s).__name__, s.t) for s in RecordingReader(path).iter_samples()]
    assert kinds == [("ImuSample", 0.0), ("ImuSample", 0.04), ("LaserScan", 0.04), ("ImuSample", 0.05)]


def test_poses_round_trip(tmp_path):
    path = tmp_path / "rec.sqlite"
    pose = Pose(
        t=1.5,
        position=np.array([0.1, 0.2, 0.3]),
        rpy=np.deg2rad([1.0, -2.0, 3.0]),
        velocity=np.zeros(3),
        angular_rate=np.zeros(3),
        covariance=np.eye(6) * 1e-4,
        status=PoseStatus.OK,
    )
    with RecordingWriter(path, default_rig()) as w:
        w.write_pose(pose)
    poses = RecordingReader(path).poses()
    np.testing.assert_allclose(poses.position[0], [0.1, 0.2, 0.3])
    np.testing.assert_allclose(np.rad2deg(poses.rpy[0]), [1.0, -2.0, 3.0])


def test_killed_writer_leaves_a_readable_file(tmp_path):
    """A writer killed without close() keeps everything committed by its timer."""
    path = tmp_path / "killed.sqlite"
    code = f"""
import os, time, numpy as np
from lru_core.recording import RecordingWriter
from lru_core.types import ImuSample, default_rig
w = RecordingWriter({str(path)!r}, default_rig(), commit_interval_s=0.1)
for k in range(50):
    w.write_imu(ImuSample(t=k * 0.01, imu="imu", accel=np.zeros(3), gyro=np.zeros(3)))
time.sleep(0.5)
os._exit(9)
"""
    proc = subprocess.run([sys.executable, "-c", code], timeout=60)
    assert proc.returncode == 9
    assert len(list(RecordingReader(path).iter_imu())) == 50


def test_readable_while_being_written(tmp_path):
    path = tmp_path / "live.sqlite"
    w = RecordingWriter(path, default_rig())
    w.write_imu(_imu(0.0))
    w.commit()
    assert len(list(RecordingReader(path).iter_imu())) == 1
    w.write_imu(_imu(0.01))
    w.commit()
    assert len(list(RecordingReader(path).iter_imu())) == 2
    w.close()


def test_missing_file_is_a_clear_error(tmp_path):
    with pytest.raises(RecordingError, match="does not exist"):
        RecordingReader(tmp_path / "nope.sqlite")


def test_not_sqlite_is_a_clear_error(tmp_path):
    path = tmp_path / "junk.sqlite"
    path.write_bytes(b"this is not a database" * 100)
    with pytest.raises(RecordingError, match="not a readable SQLite"):
        RecordingReader(path)


def test_unknown_version_is_a_clear_error(tmp_path):
    path = tmp_path / "v2.sqlite"
    with RecordingWriter(path, default_rig()):
        pass
    db = sqlite3.connect(path)
    db.execute("UPDATE meta SET value='2' WHERE key='version'")
    db.commit()
    db.close()
    with pytest.raises(RecordingError, match="version '2'"):
        RecordingReader(path)


def test_missing_table_is_a_clear_error(tmp_path):
    path = tmp_path / "notable.sqlite"
    with RecordingWriter(path, default_rig()):
        pass
    db = sqlite3.connect(path)
    db.execute("DROP TABLE laser_scans")
    db.commit()
    db.close()
    with pytest.raises(RecordingError, match="missing table.*laser_scans"):
        RecordingReader(path)


def test_corrupt_blob_is_a_clear_error(tmp_path):
    path = tmp_path / "blob.sqlite"
    with RecordingWriter(path, default_rig()) as w:
        w.write_scan(_scan(0.0))
    db = sqlite3.connect(path)
    db.execute("UPDATE laser_scans SET ranges = x'010203'")
    db.commit()
    db.close()
    with pytest.raises(RecordingError, match="row 1 has a ranges blob"):
        list(RecordingReader(path).iter_scans())


def test_foreign_sqlite_is_not_taken_for_a_recording(tmp_path):
    path = tmp_path / "foreign.sqlite"
    db = sqlite3.connect(path)
    db.execute("CREATE TABLE meta (key TEXT PRIMARY KEY, value TEXT)")
    db.execute("INSERT INTO meta VALUES ('format', 'something-else')")
    db.commit()
    db.close()
    with pytest.raises(RecordingError, match="not an LRU recording"):
        RecordingReader(path)


def test_events_table_appears_with_the_first_event_and_the_file_stays_v1(tmp_path):
    plain, with_events = tmp_path / "plain.sqlite", tmp_path / "events.sqlite"
    with RecordingWriter(plain, default_rig()) as w:
        w.write_imu(_imu(0.0))
    with RecordingWriter(with_events, default_rig()) as w:
        w.write_imu(_imu(0.0))
        w.add_event(0.5, "gate", "output enabled", actor="control", data={"enabled": True})
        w.add_event(0.7, "note", "crane moving", utc="2026-01-01T00:00:00+00:00")
        with pytest.raises(RecordingError):
            w.add_event(0.8, "note", "bad", data={"x": float("nan")})
    for path, tables in ((plain, set()), (with_events, {"events"})):
        with RecordingReader(path) as reader:
            assert reader.meta["version"] == "1"
            assert {"events"} & reader.tables == tables
    db = sqlite3.connect(with_events)
    rows = db.execute("SELECT t, utc, kind, actor, message, data FROM events ORDER BY t").fetchall()
    db.close()
    assert rows[0][2:] == ("gate", "control", "output enabled", '{"enabled":true}')
    assert rows[1] == (0.7, "2026-01-01T00:00:00+00:00", "note", None, "crane moving", None)
