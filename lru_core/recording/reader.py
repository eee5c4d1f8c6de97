"""Read a v1 recording: sensor samples in time order, truth, poses, raw telegrams."""

from __future__ import annotations

import heapq
import json
import sqlite3
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from ..closing import ClosedOnExit
from ..types import ImuSample, LaserScan, Rig, SensorSample
from .format import FORMAT_NAME, FORMAT_VERSION, REQUIRED_TABLES, RecordingError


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
    def iter_scans(self) -> Iterator[LaserScan]:
        rows = self._query(
            "SELECT id, t, scanner, start_angle_deg, step_deg, scan_rate_hz, ranges, rssi "
            "FROM laser_scans ORDER BY t, id"
        )
        for row_id, t, scanner, start, step, rate, ranges, rssi in rows:
            yield self._decode_scan(row_id, t, scanner, start, step, rate, ranges, rssi)

    def iter_imu(self) -> Iterator[ImuSample]:
        rows = self._query(
            "SELECT id, t, imu, ax, ay, az, gx, gy, gz, roll, pitch, yaw "
            "FROM imu_samples ORDER BY t, id"
        )
        for row_id, t, imu, *values in rows:
            if any(v is None for v in values[:6]):
                raise RecordingError(f"{self.path}: imu_samples row {row_id} lacks accel/gyro")
            euler = values[6:]
            yield ImuSample(
                t=float(t),
                imu=imu,
                accel=np.array(values[0:3], dtype=float),
                gyro=np.array(values[3:6], dtype=float),
                euler=None if any(v is None for v in euler) else np.deg2rad(euler),
            )

    def iter_samples(self) -> Iterator[SensorSample]:
        """All scans and IMU samples in time order; at equal t the IMU sample comes first."""
        keyed_imu = ((s.t, 0, s) for s in self.iter_imu())
        keyed_scans = ((s.t, 1, s) for s in self.iter_scans())
        for _, _, sample in heapq.merge(keyed_imu, keyed_scans, key=lambda k: (k[0], k[1])):
            yield sample

    # -- tracks --------------------------------------------------------------------------
    def truth(self) -> TruthTrack | None:
        return self._track("truth")

    def poses(self) -> TruthTrack | None:
        return self._track("poses")

    def iter_raw(self, source: str | None = None) -> Iterator[tuple[float, str, bytes]]:
        if "raw_telegrams" not in self.tables:
            return
        if source is None:
            rows = self._query("SELECT t, source, data FROM raw_telegrams ORDER BY t, id")
        else:
            rows = self._query(
                "SELECT t, source, data FROM raw_telegrams WHERE source = ? ORDER BY t, id",
                (source,),
            )
        for t, src, data in rows:
            yield float(t), src, bytes(data)

    def counts(self) -> dict[str, int]:
        return {name: self._count(name) for name in sorted(self.tables)}

    # -- internals -----------------------------------------------------------------------
    def _track(self, table: str) -> TruthTrack | None:
        if table not in self.tables:
            return None
        rows = list(self._query(f"SELECT t, x, y, z, roll, pitch, yaw FROM {table} ORDER BY t"))
        if not rows:
            return None
        data = np.asarray(rows, dtype=float)
        return TruthTrack(t=data[:, 0], position=data[:, 1:4], rpy=np.deg2rad(data[:, 4:7]))

    def _count(self, table: str) -> int:
        return int(next(iter(self._query(f"SELECT COUNT(*) FROM {table}")))[0])

    def _query(self, sql: str, params: tuple = ()) -> Iterator[tuple]:
        try:
            cursor = self._db.execute(sql, params)
            while True:
                batch = cursor.fetchmany(512)
                if not batch:
                    return
                yield from batch
        except sqlite3.DatabaseError as err:
            raise RecordingError(f"{self.path} is corrupt or unreadable: {err}") from None

    def _decode_scan(
        self,
        row_id: int,
        t: float,
        scanner: str,
        start_deg: float,
        step_deg: float,
        rate: float,
        ranges: bytes,
        rssi: bytes | None,
    ) -> LaserScan:
        if not isinstance(ranges, bytes) or len(ranges) % 4 != 0:
            raise RecordingError(
                f"{self.path}: laser_scans row {row_id} has a ranges blob that is not float32"
            )
        r = np.frombuffer(ranges, dtype="<f4").astype(np.float32)
        rssi_arr = None
        if rssi is not None:
            if len(rssi) != 2 * r.shape[0]:
                raise RecordingError(f"{self.path}: laser_scans row {row_id} has a bad rssi blob")
            rssi_arr = np.frombuffer(rssi, dtype="<u2").astype(np.uint16)
        try:
            return LaserScan(
                t=float(t),
                scanner=scanner,
                start_angle_rad=float(np.deg2rad(start_deg)),
                step_rad=float(np.deg2rad(step_deg)),
                scan_rate_hz=float(rate),
                ranges=r,
                rssi=rssi_arr,
            )
        except ValueError as err:
            raise RecordingError(f"{self.path}: laser_scans row {row_id}: {err}") from None
