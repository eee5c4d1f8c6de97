"""The v1 schema as SQL, shared by the writer and the reader's checks."""

from __future__ import annotations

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
"""Tables a v1 reader needs; ``truth``, ``poses`` and ``raw_telegrams`` are optional."""
