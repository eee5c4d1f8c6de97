"""The v1 schema as SQL, shared by the writer and the reader's checks."""

from __future__ import annotations

from dataclasses import dataclass

FORMAT_NAME = "lru-recording"
FORMAT_VERSION = 1


class RecordingError(Exception):
    """A recording cannot be read or written; the message says what is wrong."""


SCHEMA_SQL = """
CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT);
CREATE TABLE IF NOT EXISTS laser_scans (
    id INTEGER PRIMARY KEY, t REAL NOT NULL, scanner TEXT NOT NULL,
    start_angle_deg REAL NOT NULL, step_deg REAL NOT NULL, scan_rate_hz REAL NOT NULL,
    ranges BLOB NOT NULL, rssi BLOB);
CREATE INDEX IF NOT EXISTS laser_scans_t ON laser_scans (t);
CREATE TABLE IF NOT EXISTS imu_samples (
    id INTEGER PRIMARY KEY, t REAL NOT NULL, imu TEXT NOT NULL,
    ax REAL, ay REAL, az REAL, gx REAL, gy REAL, gz REAL,
    roll REAL, pitch REAL, yaw REAL);
CREATE INDEX IF NOT EXISTS imu_samples_t ON imu_samples (t);
CREATE TABLE IF NOT EXISTS truth (
    t REAL NOT NULL, x REAL, y REAL, z REAL, roll REAL, pitch REAL, yaw REAL);
CREATE INDEX IF NOT EXISTS truth_t ON truth (t);
CREATE TABLE IF NOT EXISTS poses (
    t REAL NOT NULL, x REAL, y REAL, z REAL, roll REAL, pitch REAL, yaw REAL,
    vx REAL, vy REAL, vz REAL, status TEXT, covariance BLOB);
CREATE INDEX IF NOT EXISTS poses_t ON poses (t);
CREATE TABLE IF NOT EXISTS raw_telegrams (
    id INTEGER PRIMARY KEY, t REAL NOT NULL, source TEXT NOT NULL, data BLOB NOT NULL);
CREATE INDEX IF NOT EXISTS raw_telegrams_t ON raw_telegrams (t);
"""

REQUIRED_TABLES = ("meta", "laser_scans", "imu_samples")
"""Tables a v1 reader needs; ``truth``, ``poses``, ``raw_telegrams`` and ``events`` are
optional (an absent one reads as empty)."""


@dataclass(frozen=True)
class TableColumns:
    """The columns a reader needs in one table, and those it can do without."""

    required: tuple[str, ...]
    optional: tuple[str, ...] = ()


TABLE_COLUMNS: dict[str, TableColumns] = {
    "laser_scans": TableColumns(
        required=("t", "scanner", "start_angle_deg", "step_deg", "scan_rate_hz", "ranges"),
        # The first v1 description had no rssi column; scanners without remission leave it NULL.
        optional=("rssi",),
    ),
    "imu_samples": TableColumns(
        required=("t", "imu", "ax", "ay", "az", "gx", "gy", "gz"),
        optional=("roll", "pitch", "yaw"),
    ),
    "truth": TableColumns(required=("t", "x", "y", "z", "roll", "pitch", "yaw")),
    "poses": TableColumns(
        required=("t", "x", "y", "z", "roll", "pitch", "yaw"),
        optional=("vx", "vy", "vz", "status", "covariance"),
    ),
    "raw_telegrams": TableColumns(required=("t", "source", "data")),
    "events": TableColumns(
        required=("t", "kind", "message"),
        optional=("utc", "actor", "data"),
    ),
}
"""What the reader selects from each table. A missing optional column reads as NULL; a missing
required column is an error naming it. Columns a later writer adds are ignored, except in
``poses``, whose extra columns (per-axis flags, for instance) are passed on as they are."""
