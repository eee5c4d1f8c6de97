"""Recording compatibility: v1 files written the old way, optional tables/columns, the events table.

Every file here is a real SQLite database built with plain SQL as an older (or newer) writer
would have left it, not through :class:`RecordingWriter`.
"""

from __future__ import annotations

import json
import sqlite3

import numpy as np
import pytest

from lru_core.recording import RecordingError, RecordingReader
from lru_core.sources import RecordingSource
from lru_core.types import default_rig

# The schema as the first v1 contract described it: no rssi, no raw_telegrams, no events.
FIRST_CONTRACT_SQL = """
CREATE TABLE meta (key TEXT PRIMARY KEY, value TEXT);
CREATE TABLE laser_scans (
    id INTEGER PRIMARY KEY, t REAL NOT NULL, scanner TEXT NOT NULL,
    start_angle_deg REAL NOT NULL, step_deg REAL NOT NULL, scan_rate_hz REAL NOT NULL,
    ranges BLOB NOT NULL);
CREATE TABLE imu_samples (
    id INTEGER PRIMARY KEY, t REAL NOT NULL, imu TEXT NOT NULL,
    ax REAL, ay REAL, az REAL, gx REAL, gy REAL, gz REAL);
"""

EVENTS_SQL = (
    "CREATE TABLE IF NOT EXISTS events (t REAL NOT NULL, utc TEXT NOT NULL, kind TEXT NOT NULL, "
    "actor TEXT, message TEXT NOT NULL, data TEXT)"
)


def _old_recording(path, *, schema: str = FIRST_CONTRACT_SQL, scans: int = 4, imu: int = 10):
    db = sqlite3.connect(path)
    db.executescript(schema)
    db.executemany(
        "INSERT INTO meta VALUES (?, ?)",
        [("format", "lru-recording"), ("version", "1"), ("rig", default_rig().to_json())],
    )
    for k in range(scans):
        ranges = np.full(381, 5.0 + k, dtype="<f4")
        db.execute(
            "INSERT INTO laser_scans (t, scanner, start_angle_deg, step_deg, scan_rate_hz, ranges) "
            "VALUES (?, ?, ?, ?, ?, ?)",
            (0.04 * k, "horizontal", -95.0, 0.5, 25.0, ranges.tobytes()),
        )
    for k in range(imu):
        db.execute(
            "INSERT INTO imu_samples (t, imu, ax, ay, az, gx, gy, gz) "
            "VALUES (?, ?, ?, ?, ?, ?, ?, ?)",
            (0.01 * k, "imu", 0.0, 0.0, 9.81, 0.0, 0.0, 0.01),
        )
    db.commit()
    return db


def test_first_contract_recording_without_rssi_reads(tmp_path):
    path = tmp_path / "old.sqlite"
    _old_recording(path).close()
    with RecordingReader(path) as reader:
        scans = list(reader.iter_scans())
        assert [s.rssi for s in scans] == [None] * 4
        np.testing.assert_array_equal(scans[2].ranges, np.full(381, 7.0, dtype=np.float32))
        imu = list(reader.iter_imu())
        assert len(imu) == 10 and all(s.euler is None for s in imu)
        assert len(list(reader.iter_samples())) == 14
        assert reader.truth() is None and reader.poses() is None
        assert list(reader.iter_poses()) == [] and list(reader.iter_raw()) == []
        assert reader.events() == []
        assert reader.counts() == {"imu_samples": 10, "laser_scans": 4, "meta": 3}
    source = RecordingSource(path)  # what `lru replay` opens
    assert sum(1 for _ in source) == 14


def test_missing_required_column_is_named_not_corrupt(tmp_path):
    path = tmp_path / "noranges.sqlite"
    schema = FIRST_CONTRACT_SQL.replace(",\n    ranges BLOB NOT NULL", "")
    db = sqlite3.connect(path)
    db.executescript(schema)
    db.executemany(
        "INSERT INTO meta VALUES (?, ?)",
        [("format", "lru-recording"), ("version", "1"), ("rig", default_rig().to_json())],
    )
    db.commit()
    db.close()
    with pytest.raises(RecordingError, match="laser_scans has no column 'ranges'") as err:
        RecordingReader(path)
    assert "corrupt" not in str(err.value)


def test_missing_column_of_an_optional_table_is_named_when_read(tmp_path):
    path = tmp_path / "badposes.sqlite"
    db = _old_recording(path)
    db.execute("CREATE TABLE poses (t REAL NOT NULL, x REAL, y REAL, z REAL, roll REAL)")
    db.commit()
    db.close()
    with RecordingReader(path) as reader:  # the sensor data stays replayable
        assert len(list(reader.iter_scans())) == 4
        with pytest.raises(RecordingError, match=r"poses has no column 'pitch', 'yaw'"):
            reader.poses()


def test_a_value_of_the_wrong_type_names_table_row_and_column(tmp_path):
    path = tmp_path / "badvalue.sqlite"
    db = _old_recording(path)
    db.execute("UPDATE laser_scans SET scan_rate_hz = 'fast' WHERE id = 3")
    db.commit()
    db.close()
    with RecordingReader(path) as reader:
        with pytest.raises(RecordingError, match="laser_scans row 3 has scan_rate_hz = 'fast'"):
            list(reader.iter_scans())
        skipped: list[RecordingError] = []
        assert len(list(reader.iter_scans(on_bad_row=skipped.append))) == 3
        assert len(skipped) == 1 and "row 3" in str(skipped[0])


def test_euler_columns_and_rssi_present_but_null_read_as_absent(tmp_path):
    path = tmp_path / "nulls.sqlite"
    schema = FIRST_CONTRACT_SQL.replace("BLOB NOT NULL)", "BLOB NOT NULL, rssi BLOB)")
    schema = schema.replace("gz REAL)", "gz REAL, roll REAL, pitch REAL, yaw REAL)")
    _old_recording(path, schema=schema).close()
    with RecordingReader(path) as reader:
        assert all(s.rssi is None for s in reader.iter_scans())
        assert all(s.euler is None for s in reader.iter_imu())


def test_events_table_reads_in_time_order_with_json_data(tmp_path):
    path = tmp_path / "events.sqlite"
    db = _old_recording(path)
    db.execute(EVENTS_SQL)
    rows = [
        (2.0, "2026-12-17T10:00:02+00:00", "gate", "rt", "output on", json.dumps({"on": True})),
        (1.0, "2026-12-17T10:00:01+00:00", "note", "alice", "crane moving", None),
        (3.0, "2026-12-17T10:00:03+00:00", "boxes", None, "boxes changed", "not json"),
    ]
    db.executemany("INSERT INTO events VALUES (?, ?, ?, ?, ?, ?)", rows)
    db.commit()
    db.close()
    with RecordingReader(path) as reader:
        events = reader.events()
    assert [e.kind for e in events] == ["note", "gate", "boxes"]
    assert events[0].actor == "alice" and events[0].data is None
    assert events[1].data == {"on": True} and events[1].utc == "2026-12-17T10:00:02+00:00"
    assert events[2].actor is None and events[2].data == "not json"
    assert events[2].message == "boxes changed" and events[2].t == 3.0


def test_poses_extra_columns_pass_through(tmp_path):
    """A later writer may add columns (per-axis flags); the reader hands them on."""
    path = tmp_path / "axes.sqlite"
    db = _old_recording(path)
    db.execute(
        "CREATE TABLE poses (t REAL NOT NULL, x REAL, y REAL, z REAL, roll REAL, pitch REAL, "
        "yaw REAL, vx REAL, vy REAL, vz REAL, status TEXT, covariance BLOB, axes TEXT)"
    )
    cov = (np.eye(6) * 1e-4).astype("<f8").tobytes()
    axes = json.dumps({"z": "DEGRADED", "x": "OK"})
    db.execute(
        "INSERT INTO poses VALUES (1.0, 0.1, 0.2, 0.3, 1.0, 2.0, 3.0, 0, 0, 0, 'OK', ?, ?)",
        (cov, axes),
    )
    db.commit()
    db.close()
    with RecordingReader(path) as reader:
        (pose,) = list(reader.iter_poses())
    assert pose.status == "OK" and pose.extra == {"axes": {"z": "DEGRADED", "x": "OK"}}
    np.testing.assert_allclose(pose.covariance, np.eye(6) * 1e-4)
    np.testing.assert_allclose(np.rad2deg(pose.rpy), [1.0, 2.0, 3.0])


def test_unreadable_pages_are_read_around_when_asked(tmp_path):
    """One overwritten leaf page of laser_scans: without a handler the read fails naming the
    file; with one, every other scan comes back, in time order and byte-identical."""
    path = tmp_path / "damaged.sqlite"
    _old_recording(path, scans=60, imu=0).close()
    db = sqlite3.connect(path)
    intact = dict(db.execute("SELECT t, ranges FROM laser_scans"))
    try:
        leaves = [
            page
            for (page,) in db.execute(
                "SELECT pageno FROM dbstat WHERE name = 'laser_scans' AND pagetype = 'leaf' "
                "ORDER BY pageno"
            )
        ]
        page_size = db.execute("PRAGMA page_size").fetchone()[0]
    except sqlite3.OperationalError:
        pytest.skip("this SQLite has no dbstat table")
    finally:
        db.close()
    data = bytearray(path.read_bytes())
    victim = leaves[len(leaves) // 2]
    data[(victim - 1) * page_size : victim * page_size] = b"\x5a" * page_size
    path.write_bytes(bytes(data))
    with RecordingReader(path) as reader:
        with pytest.raises(RecordingError, match="corrupt or unreadable"):
            list(reader.iter_scans())
        problems: list[RecordingError] = []
        scans = list(reader.iter_scans(on_bad_row=problems.append))
    assert len(intact) - 4 <= len(scans) < len(intact)
    assert [s.t for s in scans] == sorted(s.t for s in scans)
    for scan in scans:
        assert scan.ranges.astype("<f4").tobytes() == intact[scan.t]
    assert any("unreadable, skipped" in str(p) for p in problems)
