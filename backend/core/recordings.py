"""Recordings made from the console: one at a time, server-made names, a free-space guard.

The real-time process writes the file (``recording_start`` / ``recording_stop`` commands);
this side picks the name, keeps the list in the state store, streams downloads and deletes.
A client never names a path: an id is the UTC start time (``20261217T124400Z``, ``-2`` on a
clash), checked against :data:`backend.models.RECORDING_ID_PATTERN` and looked up in the
store, and the file is ``<recordings_dir>/<id>.sqlite``.

Status: ``recording`` while the real-time process writes it, ``complete`` after a stop
(asked for, or the real-time process's own on low disk space), ``interrupted`` when the
writer went away without one (the real-time process died). An interrupted file stays readable up
to its last commit (the writer commits twice a second, WAL).
"""

from __future__ import annotations

import logging
import re
import shutil
import sqlite3
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from ..models import RECORDING_ID_PATTERN
from .events import EventLog
from .state_store import RecordingRecord, StateStore, utc_now

log = logging.getLogger(__name__)

_ID = re.compile(RECORDING_ID_PATTERN)
START_GRACE_S = 3.0
"""A just-started recording is not judged interrupted from a status older than its start."""


class RecordingRefused(Exception):
    """The request cannot be done now; ``status`` is the HTTP status it maps to."""

    def __init__(self, status: int, message: str) -> None:
        super().__init__(message)
        self.status = status


@dataclass(frozen=True)
class RecordingInfo:
    record: RecordingRecord
    size_bytes: int | None
    duration_s: float | None
    scanners: tuple[str, ...]

    def as_dict(self) -> dict[str, Any]:
        r = self.record
        return {"id": r.id, "name": r.name, "note": r.note, "start_utc": r.start_utc,
                "duration_s": self.duration_s, "size_bytes": self.size_bytes,
                "scanners": list(self.scanners), "status": r.status}


def _file_summary(path: Path) -> tuple[tuple[str, ...], float | None]:
    """Scanners and duration of a closed recording, read from the file itself."""
    try:
        db = sqlite3.connect(f"file:{path}?mode=ro", uri=True)
        try:
            scanners = tuple(r[0] for r in db.execute(
                "SELECT DISTINCT scanner FROM laser_scans ORDER BY scanner"))
            spans = [db.execute(f"SELECT MIN(t), MAX(t) FROM {table}").fetchone()
                     for table in ("laser_scans", "imu_samples")]
        finally:
            db.close()
    except sqlite3.Error as err:
        log.warning("cannot read recording %s: %s", path, err)
        return (), None
    starts = [a for a, _ in spans if a is not None]
    ends = [b for _, b in spans if b is not None]
    return scanners, (max(ends) - min(starts)) if starts and ends else None


def _checkpoint(path: Path) -> None:
    """Fold a dead writer's WAL into the file, so that a download holds everything."""
    try:
        db = sqlite3.connect(path, timeout=2.0)
        try:
            db.execute("PRAGMA wal_checkpoint(TRUNCATE)")
        finally:
            db.close()
    except sqlite3.Error as err:
        log.warning("cannot checkpoint %s: %s", path, err)


class Recordings:
    """The recordings folder and its list."""

    def __init__(self, store: StateStore, events: EventLog, folder: Path, *,
                 min_free_gb: float, command: Callable[..., dict]) -> None:
        self.store = store
        self.events = events
        self.folder = Path(folder)
        self.folder.mkdir(parents=True, exist_ok=True)
        self.min_free_gb = min_free_gb
        self._command = command
        self._lock = threading.Lock()
        self._started_at: dict[str, float] = {}

    # queries ------------------------------------------------------------------------------
    def free_gb(self) -> float:
        return shutil.disk_usage(self.folder).free / 1e9

    def active(self) -> RecordingRecord | None:
        return next((r for r in self.store.recordings() if r.status == "recording"), None)

    def path_of(self, rec: RecordingRecord) -> Path:
        return self.folder / rec.file

    def get(self, rec_id: str) -> RecordingRecord:
        if not _ID.fullmatch(rec_id):
            raise RecordingRefused(404, f"no recording {rec_id!r}")
        rec = self.store.recording(rec_id)
        if rec is None:
            raise RecordingRefused(404, f"no recording {rec_id!r}")
        return rec

    def info(self, rec: RecordingRecord) -> RecordingInfo:
        path = self.path_of(rec)
        try:
            size = path.stat().st_size + sum(
                p.stat().st_size for p in (Path(f"{path}-wal"),) if p.exists())
        except OSError:
            size = None
        duration = rec.duration_s
        if rec.status == "recording":
            start = datetime.fromisoformat(rec.start_utc)
            duration = (datetime.now(UTC) - start).total_seconds()
        return RecordingInfo(rec, size, duration, rec.scanners or ())

    def list(self) -> list[RecordingInfo]:
        return [self.info(r) for r in self.store.recordings()]

    # actions ------------------------------------------------------------------------------
    def _new_id(self) -> str:
        base = datetime.now(UTC).strftime("%Y%m%dT%H%M%SZ")
        rec_id, n = base, 1
        while self.store.recording(rec_id) or (self.folder / f"{rec_id}.sqlite").exists():
            n += 1
            rec_id = f"{base}-{n}"
        return rec_id

    def start(self, *, name: str | None, note: str | None, actor: str | None) -> RecordingInfo:
        with self._lock:
            if (current := self.active()) is not None:
                raise RecordingRefused(409, f"recording {current.id} is running; stop it first")
            free = self.free_gb()
            if free < self.min_free_gb:
                raise RecordingRefused(
                    507, f"{free:.2f} GB free in {self.folder}, below console.min_free_gb "
                    f"({self.min_free_gb:g} GB)")
            rec_id = self._new_id()
            path = self.folder / f"{rec_id}.sqlite"
            try:
                self._command("recording_start", path=str(path.resolve()), name=name, note=note,
                              actor=actor)
            except Exception as err:
                raise RecordingRefused(409, f"the real-time process refused: {err}") from None
            rec = RecordingRecord(id=rec_id, file=path.name, name=name, note=note,
                                  start_utc=utc_now(), stop_utc=None, status="recording",
                                  actor=actor)
            self.store.add_recording(rec)
            self._started_at[rec_id] = time.monotonic()
        return self.info(rec)  # the real-time process logged the start (with name and note)

    def stop(self, rec_id: str, *, actor: str | None, reason: str | None = None) -> RecordingInfo:
        with self._lock:
            rec = self.get(rec_id)
            if rec.status != "recording":
                raise RecordingRefused(409, f"recording {rec_id} is not running ({rec.status})")
            status = "complete"
            try:  # the real-time process logs the stop, into the file too
                self._command("recording_stop", actor=actor, reason=reason or "requested")
            except Exception as err:
                log.warning("recording_stop: %s", err)
                status = "interrupted"
            self._finish(rec, status)
        return self.info(self.get(rec_id))

    def delete(self, rec_id: str, *, actor: str | None) -> None:
        with self._lock:
            rec = self.get(rec_id)
            if rec.status == "recording":
                raise RecordingRefused(409, f"recording {rec_id} is running; stop it first")
            path = self.path_of(rec)
            for p in (path, Path(f"{path}-wal"), Path(f"{path}-shm")):
                p.unlink(missing_ok=True)
            self.store.delete_recording(rec_id)
        self.events.record("recording", f"recording {rec_id} deleted", actor=actor,
                           data={"id": rec_id}, to_recording=False)

    def _finish(self, rec: RecordingRecord, status: str) -> None:
        path = self.path_of(rec)
        if status == "interrupted":
            _checkpoint(path)
        scanners, duration = _file_summary(path)
        self.store.finish_recording(rec.id, status, scanners=scanners, duration_s=duration)
        self._started_at.pop(rec.id, None)

    # watching -----------------------------------------------------------------------------
    def reconcile(self, rt_status: dict[str, Any] | None) -> None:
        """Close the entry of a recording the real-time process no longer writes (called
        with each fresh status while attached): ``complete`` when it closed the file (it
        stops by itself on low disk space), ``interrupted`` when the writer died (its WAL
        is still there: SQLite removes it on a clean close)."""
        if rt_status is None:
            return
        active_path = rt_status.get("recording")
        active_id = Path(active_path).stem if active_path else None
        with self._lock:
            rec = self.active()
            if rec is None or rec.id == active_id:
                return
            started = self._started_at.get(rec.id)
            if started is not None and time.monotonic() - started < START_GRACE_S:
                return
            clean = not Path(f"{self.path_of(rec)}-wal").exists()
            self._finish(rec, "complete" if clean else "interrupted")
        if not clean:
            self.events.record("recording", f"recording {rec.id} interrupted: the real-time "
                               "process stopped writing it", actor=None,
                               data={"id": rec.id, "interrupted": True},
                               to_recording=False)
