"""Read a v1 recording: sensor samples in time order, truth, poses, raw telegrams, events.

The reader is lenient about what it may lack and strict about what it reads: an optional
table that is absent reads as empty, an optional column that is absent reads as NULL (the
first v1 description had no ``rssi``), and a required column that is missing, or a value of
the wrong type, is a :class:`RecordingError` naming the table, column and row.

Iterators take an optional ``on_bad_row`` callback: without it the first bad row raises; with
it, each bad row's error goes to the callback and the row is skipped, so a tool can take what
is readable from a damaged file and say what it left out.
"""

from __future__ import annotations

import heapq
import json
import math
import sqlite3
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..closing import ClosedOnExit
from ..types import ImuSample, LaserScan, Rig, SensorSample
from .format import FORMAT_NAME, FORMAT_VERSION, REQUIRED_TABLES, TABLE_COLUMNS, RecordingError

BadRowHandler = Callable[[RecordingError], None]
"""Receives the error of a row that cannot be decoded; the row is then skipped."""


@dataclass(frozen=True)
class TruthTrack:
    """A pose track (truth or pipeline output) in output-pose terms."""

    t: NDArray[np.float64]
    """(N,) times, s, increasing."""
    position: NDArray[np.float64]
    """(N, 3) x, y, z, m."""
    rpy: NDArray[np.float64]
    """(N, 3) roll, pitch, yaw, rad."""

    def rereferenced(self, t_ref: float) -> "TruthTrack":
        """The same track with its reference instant moved to ``t_ref``.

        Position and yaw become zero at ``t_ref``; positions are rotated into the level frame
        whose x is B's heading at ``t_ref``; roll and pitch (to the horizon) are unchanged.
        """
        (p0,), (rpy0,) = self.interpolate(np.array([t_ref]))
        c, s = np.cos(rpy0[2]), np.sin(rpy0[2])
        rot_back = np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]])
        rpy = self.rpy.copy()
        rpy[:, 2] = np.angle(np.exp(1j * (rpy[:, 2] - rpy0[2])))
        return TruthTrack(t=self.t, position=(self.position - p0) @ rot_back.T, rpy=rpy)

    def interpolate(self, t: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Linear interpolation of position and (unwrapped) angles at times ``t``."""
        pos = np.column_stack([np.interp(t, self.t, self.position[:, i]) for i in range(3)])
        unwrapped = np.unwrap(self.rpy, axis=0)
        rpy = np.column_stack([np.interp(t, self.t, unwrapped[:, i]) for i in range(3)])
        return pos, rpy


@dataclass(frozen=True)
class RecordedPose:
    """One row of the ``poses`` table: the pipeline's output as it was recorded."""

    t: float
    """Time, s."""
    position: NDArray[np.float64]
    """(3,) x, y, z, m."""
    rpy: NDArray[np.float64]
    """(3,) roll, pitch, yaw, rad."""
    velocity: NDArray[np.float64] | None = None
    """(3,) velocity in L, m/s, where recorded."""
    status: str | None = None
    """The pose status (a :class:`lru_core.types.PoseStatus` value), where recorded."""
    covariance: NDArray[np.float64] | None = None
    """(6, 6) covariance of x, y, z, roll, pitch, yaw in m² / rad², where recorded."""
    extra: dict[str, Any] = field(default_factory=dict)
    """Columns a later writer added (per-axis flags, for instance), as SQLite returned them;
    text that holds JSON is decoded."""


@dataclass(frozen=True)
class RecordedEvent:
    """One row of the optional ``events`` table (operator actions, gate changes, notes)."""

    t: float
    """Time on the recording's clock, s."""
    utc: str | None
    """Wall-clock time, ISO-8601, where recorded."""
    kind: str
    """``boxes``, ``gate``, ``landing_point``, ``note``, ``status``..."""
    actor: str | None
    """Who did it (a user name, or the real-time process), where recorded."""
    message: str
    """One line for a person."""
    data: Any = None
    """The JSON ``data`` decoded; the text itself when it is not JSON; None when NULL."""


class RecordingReader(ClosedOnExit):
    """Open a recording for reading; every problem becomes a :class:`RecordingError`."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        if not self.path.is_file():
            raise RecordingError(f"recording {self.path} does not exist")
        try:
            self._db = sqlite3.connect(f"file:{self.path}?mode=ro", uri=True)
            tables = {
                row[0]
                for row in self._db.execute("SELECT name FROM sqlite_master WHERE type='table'")
            }
        except sqlite3.DatabaseError as err:
            raise RecordingError(f"{self.path} is not a readable SQLite recording: {err}") from None
        self.tables = frozenset(tables)
        if "meta" not in tables:
            raise RecordingError(f"{self.path} is not an LRU recording: it has no meta table")
        self.meta = dict(self._db.execute("SELECT key, value FROM meta"))
        if self.meta.get("format") != FORMAT_NAME:
            raise RecordingError(
                f"{self.path} is not an LRU recording: meta.format is "
                f"{self.meta.get('format')!r}, expected {FORMAT_NAME!r}"
            )
        if self.meta.get("version") != str(FORMAT_VERSION):
            raise RecordingError(
                f"{self.path} has recording format version {self.meta.get('version')!r}; "
                f"this LRU reads version {FORMAT_VERSION}"
            )
        missing = [t for t in REQUIRED_TABLES if t not in tables]
        if missing:
            raise RecordingError(f"{self.path} is missing table(s): {', '.join(missing)}")
        try:
            self.columns: dict[str, tuple[str, ...]] = {
                table: tuple(row[1] for row in self._db.execute(f'PRAGMA table_info("{table}")'))
                for table in TABLE_COLUMNS
                if table in tables
            }
        except sqlite3.DatabaseError as err:
            raise RecordingError(f"{self.path} is corrupt or unreadable: {err}") from None
        for table in REQUIRED_TABLES:
            if table in TABLE_COLUMNS:
                self._check_columns(table)
        try:
            self.rig = Rig.from_json(self.meta["rig"])
        except KeyError:
            raise RecordingError(f"{self.path} has no rig in its meta table") from None
        except (ValueError, TypeError, AttributeError, json.JSONDecodeError) as err:
            raise RecordingError(f"{self.path} has an invalid meta.rig: {err}") from None

    @property
    def config_toml(self) -> str | None:
        return self.meta.get("config")

    @property
    def has_truth(self) -> bool:
        return "truth" in self.tables and self._count("truth") > 0

    def close(self) -> None:
        self._db.close()

    # -- sensor stream -------------------------------------------------------------------
    def iter_scans(
        self,
        on_bad_row: BadRowHandler | None = None,
        t_min: float | None = None,
        t_max: float | None = None,
    ) -> Iterator[LaserScan]:
        """Laser scans in time order (those with ``t_min <= t <= t_max`` when given)."""
        rows = self._select(
            "laser_scans",
            ("t", "scanner", "start_angle_deg", "step_deg", "scan_rate_hz", "ranges", "rssi"),
            t_min=t_min,
            t_max=t_max,
            on_bad_row=on_bad_row,
        )
        for row_id, *values in rows:
            try:
                yield self._decode_scan(row_id, *values)
            except RecordingError as err:
                self._bad_row(err, on_bad_row)

    def iter_imu(
        self,
        on_bad_row: BadRowHandler | None = None,
        t_min: float | None = None,
        t_max: float | None = None,
    ) -> Iterator[ImuSample]:
        """IMU samples in time order (those with ``t_min <= t <= t_max`` when given)."""
        columns = ("t", "imu", "ax", "ay", "az", "gx", "gy", "gz", "roll", "pitch", "yaw")
        rows = self._select("imu_samples", columns, t_min=t_min, t_max=t_max, on_bad_row=on_bad_row)
        for row_id, *values in rows:
            try:
                yield self._decode_imu(row_id, *values)
            except RecordingError as err:
                self._bad_row(err, on_bad_row)

    def iter_samples(self) -> Iterator[SensorSample]:
        """All scans and IMU samples in time order; at equal t the IMU sample comes first."""
        keyed_imu = ((s.t, 0, s) for s in self.iter_imu())
        keyed_scans = ((s.t, 1, s) for s in self.iter_scans())
        for _, _, sample in heapq.merge(keyed_imu, keyed_scans, key=lambda k: (k[0], k[1])):
            yield sample

    # -- tracks --------------------------------------------------------------------------
    def truth(self, on_bad_row: BadRowHandler | None = None) -> TruthTrack | None:
        return self._track("truth", on_bad_row)

    def poses(self) -> TruthTrack | None:
        return self._track("poses")

    def iter_poses(
        self,
        on_bad_row: BadRowHandler | None = None,
        t_min: float | None = None,
        t_max: float | None = None,
    ) -> Iterator[RecordedPose]:
        """The ``poses`` rows in time order, with status, covariance and any extra columns."""
        if "poses" not in self.tables:
            return
        known = ("t", "x", "y", "z", "roll", "pitch", "yaw", "vx", "vy", "vz", "status",
                 "covariance")
        extra = tuple(c for c in self.columns["poses"] if c not in known and c != "id")
        rows = self._select(
            "poses", known + extra, t_min=t_min, t_max=t_max, on_bad_row=on_bad_row
        )
        for row_id, *values in rows:
            try:
                extras = dict(zip(extra, values[len(known) :]))
                yield self._decode_pose(row_id, values[: len(known)], extras)
            except RecordingError as err:
                self._bad_row(err, on_bad_row)

    def events(
        self,
        on_bad_row: BadRowHandler | None = None,
        t_min: float | None = None,
        t_max: float | None = None,
    ) -> list[RecordedEvent]:
        """The optional ``events`` table in time order; empty when the table is missing."""
        if "events" not in self.tables:
            return []
        out = []
        columns = ("t", "utc", "kind", "actor", "message", "data")
        rows = self._select("events", columns, t_min=t_min, t_max=t_max, on_bad_row=on_bad_row)
        for row_id, t, utc, kind, actor, message, data in rows:
            try:
                out.append(
                    RecordedEvent(
                        t=self._number("events", row_id, "t", t),
                        utc=self._text("events", row_id, "utc", utc, nullable=True),
                        kind=self._text("events", row_id, "kind", kind),
                        actor=self._text("events", row_id, "actor", actor, nullable=True),
                        message=self._text("events", row_id, "message", message),
                        data=_maybe_json(data),
                    )
                )
            except RecordingError as err:
                self._bad_row(err, on_bad_row)
        return out

    def iter_raw(
        self, source: str | None = None, on_bad_row: BadRowHandler | None = None
    ) -> Iterator[tuple[float, str, bytes]]:
        if "raw_telegrams" not in self.tables:
            return
        where = "" if source is None else "source = ?"
        params = () if source is None else (source,)
        for row_id, t, src, data in self._select(
            "raw_telegrams", ("t", "source", "data"), where=where, params=params,
            on_bad_row=on_bad_row,
        ):
            try:
                yield (
                    self._number("raw_telegrams", row_id, "t", t),
                    self._text("raw_telegrams", row_id, "source", src),
                    self._blob("raw_telegrams", row_id, "data", data),
                )
            except RecordingError as err:
                self._bad_row(err, on_bad_row)

    def time_span(self) -> tuple[float, float] | None:
        """First and last sensor sample time (scans and IMU), s; None without samples."""
        ends = []
        for table in ("laser_scans", "imu_samples"):
            if table in self.tables:
                ends.extend(next(iter(self._query(f"SELECT MIN(t), MAX(t) FROM {table}"))))
        ends = [float(v) for v in ends if isinstance(v, (int, float))]
        return (min(ends), max(ends)) if ends else None

    def count(self, table: str) -> int:
        """Rows in ``table``; 0 when the recording has no such table."""
        return self._count(table) if table in self.tables else 0

    def counts(self) -> dict[str, int]:
        return {name: self._count(name) for name in sorted(self.tables)}

    # -- internals -----------------------------------------------------------------------
    def _check_columns(self, table: str) -> None:
        """Raise naming every required column ``table`` lacks."""
        have = set(self.columns.get(table, ()))
        missing = [c for c in TABLE_COLUMNS[table].required if c not in have]
        if missing:
            names = ", ".join(repr(c) for c in missing)
            raise RecordingError(
                f"{self.path}: table {table} has no column {names}, which a v1 reader needs "
                f"(it has {', '.join(self.columns.get(table, ())) or 'no columns'})"
            )

    def _select(
        self,
        table: str,
        columns: tuple[str, ...],
        where: str = "",
        params: tuple = (),
        t_min: float | None = None,
        t_max: float | None = None,
        on_bad_row: BadRowHandler | None = None,
    ) -> Iterator[tuple]:
        """``rowid``, then ``columns`` of ``table`` in time order; absent optional ones NULL.

        ``columns`` start with ``t``. With ``on_bad_row``, unreadable pages do not end the
        table: see :meth:`_read_around_damage`.
        """
        self._check_columns(table)
        have = set(self.columns[table])
        exprs = ", ".join(f'"{c}"' if c in have else f"NULL AS {c}" for c in columns)
        conditions = [where] if where else []
        if t_min is not None:
            conditions.append("t >= ?")
            params = (*params, float(t_min))
        if t_max is not None:
            conditions.append("t <= ?")
            params = (*params, float(t_max))
        clause = f" WHERE {' AND '.join(conditions)}" if conditions else ""
        select = f"SELECT rowid, {exprs} FROM {table}"
        ordered = self._query(f"{select}{clause} ORDER BY t, rowid", params)
        if on_bad_row is None:
            return ordered
        return self._read_around_damage(table, ordered, select, conditions, params, on_bad_row)

    def _read_around_damage(
        self,
        table: str,
        ordered: Iterator[tuple],
        select: str,
        conditions: list[str],
        params: tuple,
        on_bad_row: BadRowHandler,
    ) -> Iterator[tuple]:
        """Rows in time order; when a page cannot be read, the rest of the table in file
        order, stepping over the unreadable rows and re-sorting in a window of
        :data:`REORDER_WINDOW` rows (the writer appends in time order, nearly)."""
        handed: tuple[float, int] | None = None  # (t, rowid) of the last row handed on
        untimed: set[int] = set()  # rows handed on whose t is not a number
        try:
            for row in ordered:
                if type(row[1]) in _NUMBER_TYPES:
                    handed = (row[1], row[0])
                else:
                    untimed.add(row[0])
                yield row
            return
        except RecordingError as err:
            on_bad_row(RecordingError(f"{err} (in {table}; reading on around the damage)"))
        before_damage = handed
        sql = f"{select} WHERE {' AND '.join(['rowid > ?', *conditions])} ORDER BY rowid"
        window: list[tuple[float, int, tuple]] = []
        after = 0  # rowid of the last row read in file order (the writer's start at 1)

        def release(key_row: tuple[float, int, tuple]) -> tuple | None:
            nonlocal handed
            key = key_row[:2]
            if handed is not None and key < handed:
                on_bad_row(
                    RecordingError(
                        f"{self.path}: {table} row {key[1]} is out of time order beyond the "
                        f"{REORDER_WINDOW}-row window after the damage, skipped"
                    )
                )
                return None
            handed = key
            return key_row[2]

        while True:
            try:
                for row in self._query(sql, (after, *params), batch=1):
                    after = row[0]
                    if type(row[1]) not in _NUMBER_TYPES:
                        if row[0] not in untimed:
                            yield row  # the decoder names the bad value
                        continue
                    if before_damage is not None and (row[1], row[0]) <= before_damage:
                        continue  # handed on before the damage
                    heapq.heappush(window, (row[1], row[0], row))
                    if len(window) > REORDER_WINDOW:
                        out = release(heapq.heappop(window))
                        if out is not None:
                            yield out
                break
            except RecordingError:
                resumed = self._skip_damage(sql, after, params)
                if resumed is None:
                    on_bad_row(
                        RecordingError(
                            f"{self.path}: {table} rows after rowid {after} are unreadable, "
                            "skipped"
                        )
                    )
                    break
                on_bad_row(
                    RecordingError(
                        f"{self.path}: {table} rows with rowid {after + 1} to {resumed} are "
                        "unreadable, skipped"
                    )
                )
                after = resumed
        while window:
            out = release(heapq.heappop(window))
            if out is not None:
                yield out

    def _skip_damage(self, sql: str, after: int, params: tuple) -> int | None:
        """The rowid to read on after from, past the unreadable rows after ``after`` (probing
        ever further), or None when nothing further can be read."""
        step = 1
        for _ in range(62):  # rowids are 64-bit
            start = after + step
            try:
                if self._db.execute(sql, (start, *params)).fetchone() is None:
                    return None  # nothing readable beyond the damage
                return start
            except sqlite3.DatabaseError:
                step *= 2
        return None

    def _bad_row(self, err: RecordingError, on_bad_row: BadRowHandler | None) -> None:
        if on_bad_row is None:
            raise err
        on_bad_row(err)

    def _number(self, table: str, row_id: int, column: str, value: Any) -> float:
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            return float(value)
        raise RecordingError(
            f"{self.path}: {table} row {row_id} has {column} = {_show(value)}, expected a number"
        )

    def _text(
        self, table: str, row_id: int, column: str, value: Any, nullable: bool = False
    ) -> str | None:
        if isinstance(value, str) or (nullable and value is None):
            return value
        raise RecordingError(
            f"{self.path}: {table} row {row_id} has {column} = {_show(value)}, expected text"
        )

    def _blob(self, table: str, row_id: int, column: str, value: Any) -> bytes:
        if isinstance(value, bytes):
            return value
        raise RecordingError(
            f"{self.path}: {table} row {row_id} has {column} = {_show(value)}, expected a blob"
        )

    def _track(self, table: str, on_bad_row: BadRowHandler | None = None) -> TruthTrack | None:
        if table not in self.tables:
            return None
        columns = ("t", "x", "y", "z", "roll", "pitch", "yaw")
        rows = list(self._select(table, columns, on_bad_row=on_bad_row))
        if not rows:
            return None
        try:
            data = np.asarray(rows, dtype=float)[:, 1:]
        except (TypeError, ValueError):
            for row_id, *values in rows:  # find the culprit for the message
                for column, value in zip(columns, values):
                    self._number(table, row_id, column, value)
            raise
        return TruthTrack(t=data[:, 0], position=data[:, 1:4], rpy=np.deg2rad(data[:, 4:7]))

    def _count(self, table: str) -> int:
        return int(next(iter(self._query(f'SELECT COUNT(*) FROM "{table}"')))[0])

    def _query(self, sql: str, params: tuple = (), batch: int = 512) -> Iterator[tuple]:
        """Rows of ``sql``; ``batch`` 1 where a failure must not take the rows before it."""
        try:
            cursor = self._db.execute(sql, params)
            while True:
                rows = cursor.fetchmany(batch)
                if not rows:
                    return
                yield from rows
        except sqlite3.DatabaseError as err:
            raise RecordingError(f"{self.path} is corrupt or unreadable: {err}") from None

    def _decode_scan(
        self,
        row_id: int,
        t: Any,
        scanner: Any,
        start_deg: Any,
        step_deg: Any,
        rate: Any,
        ranges: Any,
        rssi: Any,
    ) -> LaserScan:
        table = "laser_scans"
        t = self._number(table, row_id, "t", t)
        scanner = self._text(table, row_id, "scanner", scanner)
        start_deg = self._number(table, row_id, "start_angle_deg", start_deg)
        step_deg = self._number(table, row_id, "step_deg", step_deg)
        rate = self._number(table, row_id, "scan_rate_hz", rate)
        if not isinstance(ranges, bytes) or len(ranges) % 4 != 0:
            raise RecordingError(
                f"{self.path}: laser_scans row {row_id} has a ranges blob that is not float32"
            )
        r = np.frombuffer(ranges, dtype="<f4").astype(np.float32)
        rssi_arr = None
        if rssi is not None:
            if not isinstance(rssi, bytes) or len(rssi) != 2 * r.shape[0]:
                raise RecordingError(
                    f"{self.path}: laser_scans row {row_id} has an rssi blob that is not "
                    f"{r.shape[0]} uint16 values"
                )
            rssi_arr = np.frombuffer(rssi, dtype="<u2").astype(np.uint16)
        try:
            return LaserScan(
                t=t,
                scanner=scanner,
                start_angle_rad=float(np.deg2rad(start_deg)),
                step_rad=float(np.deg2rad(step_deg)),
                scan_rate_hz=rate,
                ranges=r,
                rssi=rssi_arr,
            )
        except ValueError as err:
            raise RecordingError(f"{self.path}: laser_scans row {row_id}: {err}") from None

    def _decode_imu(self, row_id: int, t: Any, imu: Any, *values: Any) -> ImuSample:
        table = "imu_samples"
        if None in values[:6]:
            raise RecordingError(f"{self.path}: imu_samples row {row_id} lacks accel/gyro")
        numbers = self._numbers(table, row_id, _IMU_NUMBERS, (t, *values[:6]))
        motion = np.array(numbers[1:7], dtype=float)
        euler = values[6:]
        euler_rad = None
        if None not in euler:
            euler_rad = np.radians(np.array(self._numbers(table, row_id, _IMU_NUMBERS[7:], euler)))
        return ImuSample(
            t=float(numbers[0]),
            imu=imu if type(imu) is str else self._text(table, row_id, "imu", imu),
            accel=motion[:3],
            gyro=motion[3:],
            euler=euler_rad,
        )

    def _decode_pose(self, row_id: int, values: list[Any], extra: dict[str, Any]) -> RecordedPose:
        table = "poses"
        *_, vx, vy, vz, status, covariance = values
        t, x, y, z, roll, pitch, yaw = self._numbers(table, row_id, _POSE_NUMBERS, values[:7])
        velocity = None
        if None not in (vx, vy, vz):
            speeds = self._numbers(table, row_id, _POSE_NUMBERS[7:], (vx, vy, vz))
            velocity = np.array(speeds, dtype=float)
        cov = None
        if covariance is not None:
            if not isinstance(covariance, bytes) or len(covariance) != 36 * 8:
                raise RecordingError(
                    f"{self.path}: poses row {row_id} has a covariance blob that is not "
                    "6×6 float64"
                )
            cov = np.frombuffer(covariance, dtype="<f8").reshape(6, 6).astype(float)
        return RecordedPose(
            t=float(t),
            position=np.array((x, y, z), dtype=float),
            rpy=np.array((math.radians(roll), math.radians(pitch), math.radians(yaw))),
            velocity=velocity,
            status=self._text(table, row_id, "status", status, nullable=True),
            covariance=cov,
            extra={k: _maybe_json(v) for k, v in extra.items()} if extra else {},
        )

    def _numbers(
        self, table: str, row_id: int, columns: tuple[str, ...], values: tuple | list
    ) -> tuple | list:
        """``values`` when all are numbers (the common case, checked cheaply), else the error
        naming the first column that is not."""
        if _NUMBER_TYPES.issuperset(map(type, values)):
            return values
        return [self._number(table, row_id, c, v) for c, v in zip(columns, values)]


_NUMBER_TYPES = frozenset((float, int))
REORDER_WINDOW = 256
"""Rows re-sorted by time when a damaged table is read on in file order."""
_IMU_NUMBERS = ("t", "ax", "ay", "az", "gx", "gy", "gz", "roll", "pitch", "yaw")
_POSE_NUMBERS = ("t", "x", "y", "z", "roll", "pitch", "yaw", "vx", "vy", "vz")


def _maybe_json(value: Any) -> Any:
    """Text holding JSON decoded; anything else as it is."""
    if isinstance(value, str):
        try:
            return json.loads(value)
        except json.JSONDecodeError:
            return value
    return value


def _show(value: Any) -> str:
    """A short, safe rendering of a bad value for an error message."""
    if isinstance(value, bytes):
        return f"a {len(value)}-byte blob"
    text = repr(value)
    return text if len(text) <= 40 else text[:37] + "..."
