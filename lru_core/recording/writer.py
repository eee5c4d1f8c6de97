"""Write a v1 recording. Safe against being killed: WAL mode, commits at least once a second."""

from __future__ import annotations

import datetime as _dt
import json
import sqlite3
import threading
from pathlib import Path
from types import TracebackType

import numpy as np
from numpy.typing import ArrayLike

from ..types import ImuSample, LaserScan, Pose, Rig
from .format import FORMAT_NAME, FORMAT_VERSION, SCHEMA_SQL, RecordingError

EVENTS_SQL = """
CREATE TABLE IF NOT EXISTS events (
    t REAL NOT NULL, utc TEXT NOT NULL, kind TEXT NOT NULL,
    actor TEXT, message TEXT NOT NULL, data TEXT)
"""
"""The optional ``events`` table (CONTRACT §2: operator actions, gate changes, notes), created
by the first event, so a file without events is unchanged and every file stays v1. ``t`` on
the recording's clock, s; ``utc`` ISO-8601; ``data`` JSON text or NULL."""


class RecordingWriter:
    """Append sensor samples, raw telegrams, truth and poses to a recording file.

    Thread-safe: a live runner may write from several threads. A background timer commits
    pending rows every ``commit_interval_s`` so that a killed process loses at most that much.
    """

    def __init__(
        self,
        path: str | Path,
        rig: Rig,
        config_toml: str | None = None,
        extra_meta: dict[str, str] | None = None,
        commit_interval_s: float = 0.5,
        overwrite: bool = True,
    ) -> None:
        self.path = Path(path)
        if overwrite:
            for suffix in ("", "-wal", "-shm"):
                Path(str(self.path) + suffix).unlink(missing_ok=True)
        try:
            self._db = sqlite3.connect(self.path, check_same_thread=False, isolation_level=None)
            self._db.execute("PRAGMA journal_mode=WAL")
            self._db.execute("PRAGMA synchronous=NORMAL")
            self._db.executescript(SCHEMA_SQL)
        except sqlite3.Error as err:
            raise RecordingError(f"cannot create recording {self.path}: {err}") from None
        self._lock = threading.Lock()
        self._events_table = False
        self._pending = False
        self._closed = False
        self._db.execute("BEGIN")
        meta = {
            "format": FORMAT_NAME,
            "version": str(FORMAT_VERSION),
            "rig": rig.to_json(),
            "created_utc": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
        }
        if config_toml is not None:
            meta["config"] = config_toml
        meta.update(extra_meta or {})
        self._db.executemany("INSERT OR REPLACE INTO meta VALUES (?, ?)", meta.items())
        self._commit_locked()
        self._stop = threading.Event()
        self._interval = commit_interval_s
        self._timer = threading.Thread(target=self._commit_loop, name="recording-commit", daemon=True)
        self._timer.start()

    # -- writing -------------------------------------------------------------------------
    def set_meta(self, key: str, value: str) -> None:
        self._execute("INSERT OR REPLACE INTO meta VALUES (?, ?)", (key, value))

    def write_scan(self, scan: LaserScan, raw: bytes | None = None) -> None:
        rssi = None if scan.rssi is None else np.asarray(scan.rssi, dtype="<u2").tobytes()
        self._execute(
            "INSERT INTO laser_scans (t, scanner, start_angle_deg, step_deg, scan_rate_hz, "
            "ranges, rssi) VALUES (?, ?, ?, ?, ?, ?, ?)",
            (
                float(scan.t),
                scan.scanner,
                float(np.rad2deg(scan.start_angle_rad)),
                float(np.rad2deg(scan.step_rad)),
                float(scan.scan_rate_hz),
                np.asarray(scan.ranges, dtype="<f4").tobytes(),
                rssi,
            ),
        )
        if raw is not None:
            self.write_raw(scan.t, scan.scanner, raw)

    def write_imu(self, sample: ImuSample, raw: bytes | None = None) -> None:
        euler = (None, None, None) if sample.euler is None else tuple(np.rad2deg(sample.euler))
        self._execute(
            "INSERT INTO imu_samples (t, imu, ax, ay, az, gx, gy, gz, roll, pitch, yaw) "
            "VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)",
            (
                float(sample.t),
                sample.imu,
                *map(float, sample.accel),
                *map(float, sample.gyro),
                *(None if v is None else float(v) for v in euler),
            ),
        )
        if raw is not None:
            self.write_raw(sample.t, sample.imu, raw)

    def write_raw(self, t: float, source: str, data: bytes) -> None:
        self._execute(
            "INSERT INTO raw_telegrams (t, source, data) VALUES (?, ?, ?)",
            (float(t), source, bytes(data)),
        )

    def write_truth(self, t: float, position: ArrayLike, rpy: ArrayLike) -> None:
        self._execute(
            "INSERT INTO truth VALUES (?, ?, ?, ?, ?, ?, ?)",
            (float(t), *map(float, position), *map(float, np.rad2deg(rpy))),
        )

    def write_truth_track(self, t: ArrayLike, position: ArrayLike, rpy: ArrayLike) -> None:
        """Vectorised :meth:`write_truth` for a whole (N,) / (N, 3) / (N, 3) track."""
        rows = np.column_stack([np.asarray(t), np.asarray(position), np.rad2deg(rpy)])
        self._executemany("INSERT INTO truth VALUES (?, ?, ?, ?, ?, ?, ?)", rows.tolist())

    def write_pose(self, pose: Pose) -> None:
        self._execute(
            "INSERT INTO poses VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)",
            (
                *pose.as_row_deg(),
                *map(float, pose.velocity),
                pose.status.value,
                np.asarray(pose.covariance, dtype="<f8").tobytes(),
            ),
        )

    def add_event(
        self,
        t: float,
        kind: str,
        message: str,
        *,
        actor: str | None = None,
        data: object = None,
        utc: str | None = None,
    ) -> None:
        """One row of the optional ``events`` table (operator actions, gate changes, notes).

        ``t`` is on the recording's clock (s); ``utc`` defaults to now (ISO-8601); ``data``
        is JSON text, anything :func:`json.dumps` takes, or None. The table is created on first use, so a file without events
        is byte-for-byte what it was; either way it stays format v1.
        """
        if not kind or not isinstance(message, str):
            raise RecordingError("an event needs a kind and a message")
        if data is not None and not isinstance(data, str):
            try:
                data = json.dumps(data, separators=(",", ":"), allow_nan=False)
            except (TypeError, ValueError) as err:
                raise RecordingError(f"event data is not JSON: {err}") from None
        if utc is None:
            utc = _dt.datetime.now(_dt.UTC).isoformat(timespec="milliseconds")
        with self._lock:
            if self._closed:
                raise RecordingError(f"recording {self.path} is closed")
            if not self._events_table:
                self._db.execute(EVENTS_SQL)
                self._events_table = True
            self._db.execute(
                "INSERT INTO events (t, utc, kind, actor, message, data) VALUES (?, ?, ?, ?, ?, ?)",
                (float(t), utc, kind, actor, message, data),
            )
            self._pending = True

    # -- lifecycle -----------------------------------------------------------------------
    def commit(self) -> None:
        with self._lock:
            self._commit_locked()

    def close(self) -> None:
        if self._closed:
            return
        self._stop.set()
        self._timer.join(timeout=2.0)
        with self._lock:
            self._commit_locked(begin_next=False)
            self._closed = True
            self._db.close()

    def __enter__(self) -> "RecordingWriter":
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()

    # -- internals -----------------------------------------------------------------------
    def _execute(self, sql: str, params: tuple) -> None:
        with self._lock:
            if self._closed:
                raise RecordingError(f"recording {self.path} is closed")
            self._db.execute(sql, params)
            self._pending = True

    def _executemany(self, sql: str, rows: list) -> None:
        with self._lock:
            if self._closed:
                raise RecordingError(f"recording {self.path} is closed")
            self._db.executemany(sql, rows)
            self._pending = True

    def _commit_locked(self, begin_next: bool = True) -> None:
        if self._db.in_transaction:
            self._db.execute("COMMIT")
        self._pending = False
        if begin_next:
            self._db.execute("BEGIN")

    def _commit_loop(self) -> None:
        while not self._stop.wait(self._interval):
            with self._lock:
                if self._pending and not self._closed:
                    self._commit_locked()


def replace_poses(path: str | Path, poses: "list[Pose]") -> None:
    """Store a pipeline run's poses in an existing recording, replacing earlier ones.

    Sensor rows are never touched; only the ``poses`` table is rewritten.
    """
    from .reader import RecordingReader

    RecordingReader(path).close()  # validates format, version and tables first
    try:
        db = sqlite3.connect(path, isolation_level=None)
        db.executescript(SCHEMA_SQL)
        db.execute("BEGIN")
        db.execute("DELETE FROM poses")
        db.executemany(
            "INSERT INTO poses VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)",
            [
                (
                    *p.as_row_deg(),
                    *map(float, p.velocity),
                    p.status.value,
                    np.asarray(p.covariance, dtype="<f8").tobytes(),
                )
                for p in poses
            ],
        )
        db.execute("COMMIT")
        db.close()
    except sqlite3.Error as err:
        raise RecordingError(f"cannot write poses into {path}: {err}") from None
