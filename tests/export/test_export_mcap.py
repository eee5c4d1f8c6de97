"""``lru export-mcap``: the MCAP file read back with the ``mcap`` reader, against the recording.

Recordings are real SQLite files (written by RecordingWriter, the events table by plain SQL as
CONTRACT §2 defines it, old and damaged files by hand); the MCAP side is decoded with the
``mcap`` reader and its protobuf decoder from the schemas stored in the file.
"""

from __future__ import annotations

import json
import sqlite3
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory

from lru_core.cli import main
from lru_core.export import export_mcap
from lru_core.frames import rpy_to_matrix
from lru_core.recording import RecordingReader, RecordingWriter
from lru_core.types import ImuSample, LaserScan, Mount, Pose, PoseStatus, Rig
from tests.helpers.lms511_capture import LMS511

REPO = Path(__file__).resolve().parents[2]
EVENTS_SQL = (
    "CREATE TABLE IF NOT EXISTS events (t REAL NOT NULL, utc TEXT NOT NULL, kind TEXT NOT NULL, "
    "actor TEXT, message TEXT NOT NULL, data TEXT)"
)


def _rig() -> Rig:
    """A rig with offsets and rotations everywhere, so a wrong composition shows."""
    return Rig(
        scanners={
            "horizontal": Mount(
                position=np.array([0.3, -0.1, 0.2]),
                rpy=np.deg2rad([1.0, -2.0, 3.0]),
                model="LMS511",
            ),
            "vertical": Mount(
                position=np.array([0.25, 0.15, 0.6]),
                rpy=np.deg2rad([90.0, 4.0, -5.0]),
                model="LMS511",
            ),
        },
        imus={
            "imu": Mount(position=np.array([0.0, 0.05, -0.1]), rpy=np.deg2rad([0.0, 0.0, 180.0]))
        },
    )


def _write_recording(path: Path, duration_s: float = 2.0, seed: int = 4) -> Path:
    rng = np.random.default_rng(seed)
    with RecordingWriter(path, _rig()) as w:
        t0 = 1234.5678901  # a monotonic clock does not start at zero
        for k in range(int(duration_s * 25)):
            for j, scanner in enumerate(("horizontal", "vertical")):
                n = 1141
                ranges = rng.uniform(0.5, 40.0, n).astype(np.float32)
                ranges[rng.random(n) < 0.1] = 0.0
                w.write_scan(
                    LaserScan(
                        t=t0 + 0.04 * k + 0.013 * j,
                        scanner=scanner,
                        start_angle_rad=np.deg2rad(-95.0),
                        step_rad=np.deg2rad(1 / 6),
                        scan_rate_hz=25.0,
                        ranges=ranges,
                        rssi=rng.integers(0, 65535, n).astype(np.uint16) if j == 0 else None,
                    )
                )
        for k in range(int(duration_s * 100)):
            w.write_imu(
                ImuSample(
                    t=t0 + 0.01 * k + 0.0003,
                    imu="imu",
                    accel=rng.normal([0, 0, 9.81], 0.1),
                    gyro=rng.normal(0, 0.05, 3),
                    euler=rng.uniform(-0.3, 0.3, 3) if k % 2 else None,
                )
            )
        for k in range(int(duration_s * 50)):
            cov = np.diag(rng.uniform(1e-6, 1e-3, 6))
            w.write_pose(
                Pose(
                    t=t0 + 0.02 * k + 0.0071,
                    position=rng.normal(0, 2.0, 3),
                    rpy=rng.uniform([-0.5, -0.5, -3.0], [0.5, 0.5, 3.0]),
                    velocity=rng.normal(0, 0.3, 3),
                    angular_rate=np.zeros(3),
                    covariance=cov,
                    status=PoseStatus.OK if k % 7 else PoseStatus.DEGRADED,
                )
            )
        truth_t = t0 + 0.01 * np.arange(int(duration_s * 100))
        w.write_truth_track(
            truth_t, rng.normal(0, 1, (truth_t.size, 3)), rng.uniform(-0.2, 0.2, (truth_t.size, 3))
        )
    db = sqlite3.connect(path)
    db.execute(EVENTS_SQL)
    db.executemany(
        "INSERT INTO events VALUES (?, ?, ?, ?, ?, ?)",
        [
            (
                t0 + 0.5,
                "2026-12-17T10:00:00+00:00",
                "gate",
                "rt",
                "output enabled",
                json.dumps({"enabled": True}),
            ),
            (t0 + 1.25, "2026-12-17T10:00:01+00:00", "note", "alice", "crane moving", None),
        ],
    )
    db.commit()
    db.close()
    return path


@pytest.fixture(scope="module")
def recording(tmp_path_factory) -> Path:
    return _write_recording(tmp_path_factory.mktemp("rec") / "rec.sqlite")


@pytest.fixture(scope="module")
def exported(recording, tmp_path_factory):
    out = tmp_path_factory.mktemp("mcap") / "rec.mcap"
    summary = export_mcap(recording, out)
    return summary, read_mcap(out)


def read_mcap(path: Path) -> dict[str, list[tuple[int, object]]]:
    """Every message per topic as (log time ns, decoded message), in file order."""
    factory = DecoderFactory()
    decoders = {}
    out: dict[str, list[tuple[int, object]]] = {}
    with open(path, "rb") as fh:
        reader = make_reader(fh)
        for schema, channel, message in reader.iter_messages(log_time_order=True):
            if channel.message_encoding == "json":
                decoded = json.loads(message.data)
            else:
                if schema.id not in decoders:
                    decoders[schema.id] = factory.decoder_for(channel.message_encoding, schema)
                decoded = decoders[schema.id](message.data)
            out.setdefault(channel.topic, []).append((message.log_time, decoded))
    return out


def _rows(path: Path, sql: str) -> list[tuple]:
    with sqlite3.connect(path) as db:
        return db.execute(sql).fetchall()


def _quat_matrix(q) -> np.ndarray:
    x, y, z, w = q.x, q.y, q.z, q.w
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def _vec(v) -> np.ndarray:
    return np.array([v.x, v.y, v.z])


def test_message_counts_per_topic_equal_the_recording_rows(recording, exported):
    summary, topics = exported
    scans = dict(_rows(recording, "SELECT scanner, COUNT(*) FROM laser_scans GROUP BY scanner"))
    (imu,), (poses,), (truth,), (events,) = (
        _rows(recording, f"SELECT COUNT(*) FROM {t}")[0]
        for t in ("imu_samples", "poses", "truth", "events")
    )
    counts = {topic: len(msgs) for topic, msgs in topics.items()}
    static = [m for _, m in topics["/tf"] if m.parent_frame_id == "body"]
    assert static and len(static) % 3 == 0  # two scanners and the IMU, repeated
    assert counts == {
        "/scan/horizontal": scans["horizontal"],
        "/scan/vertical": scans["vertical"],
        "/imu": imu,
        "/pose": poses,
        "/status": poses,
        "/tf": poses + len(static),
        "/truth": truth,
        "/events": events,
    }
    assert (
        summary.messages == counts and summary.problems == [] and summary.pose_source == "recording"
    )


def test_log_times_round_trip_to_the_microsecond(recording, exported):
    _, topics = exported
    sources = {
        "/scan/horizontal": "SELECT t FROM laser_scans WHERE scanner = 'horizontal' ORDER BY t",
        "/scan/vertical": "SELECT t FROM laser_scans WHERE scanner = 'vertical' ORDER BY t",
        "/imu": "SELECT t FROM imu_samples ORDER BY t",
        "/pose": "SELECT t FROM poses ORDER BY t",
        "/status": "SELECT t FROM poses ORDER BY t",
        "/truth": "SELECT t FROM truth ORDER BY t",
        "/events": "SELECT t FROM events ORDER BY t",
    }
    for topic, sql in sources.items():
        recorded = np.array([t for (t,) in _rows(recording, sql)])
        logged = np.array([ns for ns, _ in topics[topic]], dtype=np.int64)
        assert logged.shape == recorded.shape, topic
        np.testing.assert_allclose(logged / 1e9, recorded, rtol=0, atol=1e-6, err_msg=topic)
        # The header stamp is the same instant as the log time.
        if topic.startswith("/scan") or topic in ("/pose", "/truth"):
            stamps = [m.timestamp.seconds * 10**9 + m.timestamp.nanos for _, m in topics[topic]]
        else:
            stamps = [
                m["timestamp"]["sec"] * 10**9 + m["timestamp"]["nsec"] for _, m in topics[topic]
            ]
        assert stamps == logged.tolist(), topic


def test_scan_ranges_equal_the_recorded_bytes(recording, exported):
    _, topics = exported
    for scanner in ("horizontal", "vertical"):
        rows = _rows(
            recording,
            "SELECT start_angle_deg, step_deg, ranges, rssi FROM laser_scans "
            f"WHERE scanner = '{scanner}' ORDER BY t",
        )
        for (start, step, ranges, rssi), (_, msg) in zip(rows, topics[f"/scan/{scanner}"]):
            assert msg.frame_id == scanner
            assert np.asarray(msg.ranges, dtype="<f4").tobytes() == ranges
            if rssi is None:
                assert len(msg.intensities) == 0
            else:
                assert np.asarray(msg.intensities, dtype="<u2").tobytes() == rssi
            n = len(ranges) // 4
            assert msg.start_angle == pytest.approx(np.deg2rad(start), abs=1e-12)
            assert (msg.end_angle - msg.start_angle) / (n - 1) == pytest.approx(
                np.deg2rad(step), abs=1e-12
            )


def test_transforms_compose_to_the_recorded_pose(recording, exported):
    _, topics = exported
    rig = _rig()
    poses = _rows(recording, "SELECT t, x, y, z, roll, pitch, yaw FROM poses ORDER BY t")
    level_body = [m for _, m in topics["/tf"] if m.parent_frame_id == "level"]
    body_sensor = {m.child_frame_id: m for _, m in topics["/tf"] if m.parent_frame_id == "body"}
    assert set(body_sensor) == {"horizontal", "vertical", "imu"}
    assert all(m.child_frame_id == "body" for m in level_body)
    for (t, x, y, z, *rpy_deg), tf, (_, pose) in zip(poses, level_body, topics["/pose"]):
        r_lb = rpy_to_matrix(*np.deg2rad(rpy_deg))
        np.testing.assert_allclose(_quat_matrix(tf.rotation), r_lb, atol=1e-12)
        np.testing.assert_allclose(_vec(tf.translation), [x, y, z], atol=1e-12)
        assert pose.frame_id == "level"
        np.testing.assert_allclose(_quat_matrix(pose.pose.orientation), r_lb, atol=1e-12)
        np.testing.assert_allclose(_vec(pose.pose.position), [x, y, z], atol=1e-12)
        # level → body → sensor puts each sensor where the rig and the pose say.
        for name, mount in {**rig.scanners, **rig.imus}.items():
            s = body_sensor[name]
            r_ls = _quat_matrix(tf.rotation) @ _quat_matrix(s.rotation)
            p_ls = _vec(tf.translation) + _quat_matrix(tf.rotation) @ _vec(s.translation)
            np.testing.assert_allclose(r_ls, r_lb @ mount.rotation, atol=1e-12)
            np.testing.assert_allclose(
                p_ls, np.array([x, y, z]) + r_lb @ mount.position, atol=1e-12
            )


def test_status_imu_events_and_truth_carry_the_recorded_values(recording, exported):
    _, topics = exported
    with RecordingReader(recording) as reader:
        poses = list(reader.iter_poses())
        imu = list(reader.iter_imu())
        events = reader.events()
        truth = reader.truth()
    for pose, (_, status) in zip(poses, topics["/status"]):
        assert status["status"] == pose.status
        np.testing.assert_allclose(np.reshape(status["covariance"], (6, 6)), pose.covariance)
        np.testing.assert_allclose(status["sigma"]["yaw"], np.sqrt(pose.covariance[5, 5]))
        np.testing.assert_allclose(
            [status["rpy_deg"][a] for a in ("roll", "pitch", "yaw")], np.rad2deg(pose.rpy)
        )
        assert status["velocity"]["z"] == pose.velocity[2]
    assert {s["status"] for _, s in topics["/status"]} == {"OK", "DEGRADED"}
    for sample, (_, msg) in zip(imu, topics["/imu"]):
        assert msg["frame_id"] == "imu"
        assert [msg["specific_force"][a] for a in "xyz"] == sample.accel.tolist()
        assert [msg["angular_rate"][a] for a in "xyz"] == sample.gyro.tolist()
        if sample.euler is None:
            assert msg["euler"] is None
        else:
            np.testing.assert_allclose(
                [msg["euler"][a] for a in ("roll", "pitch", "yaw")], sample.euler
            )
    assert [(e["kind"], e["actor"], e["message"], e["data"]) for _, e in topics["/events"]] == [
        (e.kind, e.actor, e.message, e.data) for e in events
    ]
    assert topics["/events"][0][1]["data"] == {"enabled": True}
    for k in (0, 57, len(truth.t) - 1):
        msg = topics["/truth"][k][1]
        np.testing.assert_allclose(_vec(msg.pose.position), truth.position[k], atol=1e-12)
        np.testing.assert_allclose(
            _quat_matrix(msg.pose.orientation), rpy_to_matrix(*truth.rpy[k]), atol=1e-12
        )


def test_imu_schema_states_its_units(exported, tmp_path):
    summary, _ = exported
    with open(summary.path, "rb") as fh:
        schemas = {s.name: s for s in make_reader(fh).get_summary().schemas.values()}
    assert {"foxglove.LaserScan", "foxglove.PoseInFrame", "foxglove.FrameTransform"} <= set(schemas)
    imu = json.loads(schemas["lru.ImuSample"].data)
    assert schemas["lru.ImuSample"].encoding == "jsonschema"
    for unit in ("m/s^2", "rad/s", "rad"):
        assert unit in imu["description"]


def test_window_exports_only_the_rows_inside(recording, tmp_path):
    out = tmp_path / "window.mcap"
    summary = export_mcap(recording, out, t_from=0.5, t_to=1.2)
    with RecordingReader(recording) as reader:
        t0 = reader.time_span()[0]
    topics = read_mcap(out)
    for topic, table in (
        ("/imu", "imu_samples"),
        ("/pose", "poses"),
        ("/events", "events"),
        ("/truth", "truth"),
    ):
        (n,) = _rows_window(recording, table, t0 + 0.5, t0 + 1.2)
        assert len(topics[topic]) == n, topic
        assert all(t0 + 0.5 - 1e-6 <= ns / 1e9 <= t0 + 1.2 + 1e-6 for ns, _ in topics[topic])
    assert summary.t_start == pytest.approx(t0 + 0.5) and summary.t_end == pytest.approx(t0 + 1.2)


def _rows_window(path: Path, table: str, t_min: float, t_max: float) -> tuple[int]:
    with sqlite3.connect(path) as db:
        return db.execute(
            f"SELECT COUNT(*) FROM {table} WHERE t >= ? AND t <= ?", (t_min, t_max)
        ).fetchone()


def test_damaged_rows_are_skipped_and_named(tmp_path):
    path = _write_recording(tmp_path / "bad.sqlite", duration_s=1.0)
    db = sqlite3.connect(path)
    db.execute("UPDATE laser_scans SET ranges = x'0102' WHERE id = 3")
    db.execute("UPDATE imu_samples SET t = 'soon' WHERE id = 10")
    db.execute("UPDATE poses SET covariance = x'00' WHERE rowid = 5")
    db.commit()
    db.close()
    out = tmp_path / "bad.mcap"
    summary = export_mcap(path, out)
    topics = read_mcap(out)
    assert summary.problem_count == len(summary.problems) == 3
    text = "\n".join(summary.problems)
    assert "laser_scans row 3" in text and "imu_samples row 10" in text and "poses row 5" in text
    assert len(topics["/scan/horizontal"]) + len(topics["/scan/vertical"]) == 49
    assert len(topics["/imu"]) == 99 and len(topics["/pose"]) == 49


def test_corrupt_pages_export_what_is_readable(tmp_path, capsys):
    """A run of overwritten pages mid-file: the scans on the other pages are still exported,
    each one byte-identical to the undamaged recording and in time order; the command says
    which rows it could not read."""
    path = _write_recording(tmp_path / "cut.sqlite", duration_s=2.0)
    intact = {
        round(t, 9): ranges
        for t, ranges in _rows(path, "SELECT t, ranges FROM laser_scans ORDER BY t")
    }
    data = bytearray(path.read_bytes())
    pages = len(data) // 4096
    for page in range(pages * 2 // 5, pages // 2):  # a run of pages overwritten, mid-file
        data[page * 4096 : (page + 1) * 4096] = b"\xa5" * 4096
    path.write_bytes(bytes(data))
    out = tmp_path / "cut.mcap"
    assert main(["export-mcap", str(path), "--out", str(out)]) == 0
    err = capsys.readouterr().err
    assert "exported what was readable" in err and "unreadable, skipped" in err
    topics = read_mcap(out)
    scans = topics["/scan/horizontal"] + topics["/scan/vertical"]
    assert len(intact) // 2 < len(scans) < len(intact)  # most, not all, scans survived
    for ns, msg in scans:
        assert np.asarray(msg.ranges, dtype="<f4").tobytes() == intact[round(ns / 1e9, 9)]
    for msgs in topics.values():
        times = [ns for ns, _ in msgs]
        assert times == sorted(times)
    assert len(topics["/imu"]) > 0 and len(topics["/pose"]) > 0


def test_not_a_recording_is_a_clear_error(tmp_path, capsys):
    junk = tmp_path / "junk.sqlite"
    junk.write_bytes(b"not a database" * 100)
    assert main(["export-mcap", str(junk), "--out", str(tmp_path / "x.mcap")]) == 2
    assert "not a readable SQLite recording" in capsys.readouterr().err
    assert not (tmp_path / "x.mcap").exists() and not (tmp_path / "x.mcap.partial").exists()


def test_first_contract_recording_without_rssi_or_poses_exports(tmp_path):
    path = tmp_path / "old.sqlite"
    db = sqlite3.connect(path)
    db.executescript(
        "CREATE TABLE meta (key TEXT PRIMARY KEY, value TEXT);"
        "CREATE TABLE laser_scans (id INTEGER PRIMARY KEY, t REAL NOT NULL, scanner TEXT NOT NULL,"
        " start_angle_deg REAL NOT NULL, step_deg REAL NOT NULL, scan_rate_hz REAL NOT NULL,"
        " ranges BLOB NOT NULL);"
        "CREATE TABLE imu_samples (id INTEGER PRIMARY KEY, t REAL NOT NULL, imu TEXT NOT NULL,"
        " ax REAL, ay REAL, az REAL, gx REAL, gy REAL, gz REAL);"
    )
    db.executemany(
        "INSERT INTO meta VALUES (?, ?)",
        [("format", "lru-recording"), ("version", "1"), ("rig", _rig().to_json())],
    )
    for k in range(5):
        db.execute(
            "INSERT INTO laser_scans (t, scanner, start_angle_deg, step_deg, scan_rate_hz, ranges)"
            " VALUES (?, 'horizontal', -95, 0.5, 25, ?)",
            (0.04 * k, np.full(381, 3.0, "<f4").tobytes()),
        )
    db.commit()
    db.close()
    summary = export_mcap(path, tmp_path / "old.mcap")
    topics = read_mcap(tmp_path / "old.mcap")
    assert summary.messages["/scan/horizontal"] == 5 and summary.pose_source == "none"
    assert "/pose" not in topics and "/imu" not in topics
    assert all(len(m.intensities) == 0 for _, m in topics["/scan/horizontal"])


@pytest.mark.skipif(not LMS511.exists(), reason="../shared/data/sick not present")
def test_real_lms511_capture_exports(tmp_path, capsys):
    rec = tmp_path / "lms511.sqlite"
    assert main(["import-capture", str(LMS511), "--out", str(rec)]) == 0
    out = tmp_path / "lms511.mcap"
    assert main(["export-mcap", str(rec), "--out", str(out)]) == 0
    assert "/scan/horizontal 136" in capsys.readouterr().out
    topics = read_mcap(out)
    rows = _rows(rec, "SELECT t, ranges, rssi FROM laser_scans ORDER BY t")
    assert len(topics["/scan/horizontal"]) == len(rows) == 136
    for (t, ranges, rssi), (ns, msg) in zip(rows, topics["/scan/horizontal"]):
        assert abs(ns / 1e9 - t) < 1e-6
        assert np.asarray(msg.ranges, dtype="<f4").tobytes() == ranges
        assert rssi is not None and np.asarray(msg.intensities, dtype="<u2").tobytes() == rssi
        assert len(msg.ranges) == 1141 and msg.frame_id == "horizontal"
    assert {m.child_frame_id for _, m in topics["/tf"]} == {"horizontal"}


def test_layout_shows_the_exported_topics(exported):
    layout = json.loads((REPO / "config" / "foxglove-layout.json").read_text())
    _, topics = exported
    panels = layout["configById"]
    kinds = {panel_id.split("!")[0] for panel_id in panels}
    assert {"3D", "Plot", "RawMessages"} <= kinds
    plotted = [p["value"] for cfg in panels.values() for p in cfg.get("paths", [])]
    assert len(plotted) == 6
    status = topics["/status"][0][1]
    for path in plotted:  # each plotted field exists in the exported messages
        topic, *fields = path.split(".")
        value = status if topic == "/status" else None
        for f in fields:
            value = value[f]
        assert isinstance(value, float), path
    raw = [cfg["topicPath"] for cfg in panels.values() if "topicPath" in cfg]
    assert "/status" in raw
    three_d = next(cfg for pid, cfg in panels.items() if pid.startswith("3D!"))
    assert {"/scan/horizontal", "/scan/vertical", "/landmarks", "/pose"} <= set(three_d["topics"])
    assert three_d["followTf"] == "level"

    def leaves(node):
        return [node] if isinstance(node, str) else leaves(node["first"]) + leaves(node["second"])

    assert sorted(leaves(layout["layout"])) == sorted(panels)


def _axis(q) -> np.ndarray:
    return _quat_matrix(q)[:, 2]


def test_detections_rerun_adds_landmarks_and_poses(tmp_path):
    """--detections on a simulated run (no poses recorded): the re-run's poses and, per scan,
    lines as line primitives and pillars as cylinders standing along the levelled plane's
    normal, in body, where the target is."""
    from lru_core.sim import simulate, write_recording

    rec = write_recording(simulate("default", duration_s=2.0, seed=3), tmp_path / "sim.sqlite")
    out = tmp_path / "sim.mcap"
    summary = export_mcap(rec, out, detections=True)
    topics = read_mcap(out)
    assert summary.pose_source == "re-run" and len(topics["/pose"]) == len(topics["/status"]) > 50
    scan_times = {
        ns for topic, msgs in topics.items() if topic.startswith("/scan/") for ns, _ in msgs
    }
    updates = topics["/landmarks"]
    assert len(scan_times) * 0.8 <= len(updates) <= len(scan_times)
    lines = cylinders = 0
    for ns, update in updates:
        assert ns in scan_times
        (entity,) = update.entities
        scanner = entity.id.removeprefix("landmarks/")
        assert scanner in ("horizontal", "vertical") and entity.frame_id == "body"
        for line in entity.lines:
            lines += 1
            ends = np.array([_vec(p) for p in line.points])
            assert ends.shape == (2, 3) and 4.0 < ends[:, 0].mean() < 25.0
        for cyl in entity.cylinders:
            cylinders += 1
            assert 0.2 < cyl.size.x == cyl.size.y < 2.0  # twice the simulated pillar radius
            normal = [0.0, 0.0, 1.0] if scanner == "horizontal" else [0.0, 1.0, 0.0]
            assert abs(_axis(cyl.pose.orientation) @ normal) > np.cos(np.deg2rad(10.0))
            assert 4.0 < cyl.pose.position.x < 25.0
    assert lines > 0 and cylinders > 0


@pytest.mark.skipif(not hasattr(Pose, "axes"), reason="per-axis status (issue 11) not merged")
def test_rerun_poses_carry_the_per_axis_flags():
    from lru_core.export.mcap_export import _axis_flags
    from lru_core.types import PoseAxis

    pose = Pose(
        t=0.0,
        position=np.zeros(3),
        rpy=np.zeros(3),
        velocity=np.zeros(3),
        angular_rate=np.zeros(3),
        covariance=np.eye(6),
        status=PoseStatus.OK,
        unmeasured=frozenset({int(PoseAxis.Z)}),
    )
    axes = _axis_flags(pose)["axes"]
    assert axes["z"] == {"status": "DEGRADED", "measured": False}
    assert axes["x"] == {"status": "OK", "measured": True}
