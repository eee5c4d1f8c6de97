"""Recordings: one SQLite file per session, format v1.

Schema (all times float seconds on the shared monotonic clock; lengths m; angle columns in
degrees, since a recording is an edge that people and other tools read):

``meta(key TEXT PRIMARY KEY, value TEXT)``
    ``format`` = ``lru-recording``, ``version`` = ``1``, ``rig`` (JSON, see
    :meth:`lru_core.types.Rig.to_json`), optional ``config`` (TOML of the settings in effect),
    ``created_utc`` and free-form extras.
``laser_scans(id INTEGER PRIMARY KEY, t REAL NOT NULL, scanner TEXT NOT NULL,``
``start_angle_deg REAL NOT NULL, step_deg REAL NOT NULL, scan_rate_hz REAL NOT NULL,``
``ranges BLOB NOT NULL, rssi BLOB)``
    ``t`` is the first beam's time; angles are scanner-frame (0 = boresight, CCW positive);
    ``ranges`` little-endian float32 metres, 0 = no echo; ``rssi`` little-endian uint16 or NULL.
``imu_samples(id INTEGER PRIMARY KEY, t REAL NOT NULL, imu TEXT NOT NULL, ax, ay, az,``
``gx, gy, gz, roll, pitch, yaw)``
    specific force m/s² (gravity included), rate rad/s, optional on-chip Euler in degrees
    (NULL when absent).
``truth(t, x, y, z, roll, pitch, yaw)``
    simulated recordings only: the output pose (m, degrees).
``poses(t, x, y, z, roll, pitch, yaw, vx, vy, vz, status, covariance)``
    the pipeline's output (m, degrees, m/s; covariance little-endian float64 6×6 blob over
    x, y, z, roll, pitch, yaw in m² / rad²).
``raw_telegrams(id INTEGER PRIMARY KEY, t REAL NOT NULL, source TEXT NOT NULL, data BLOB NOT NULL)``
    the bytes as they arrived from a sensor, so a parser fix can be replayed.
``events(t REAL NOT NULL, utc TEXT NOT NULL, kind TEXT NOT NULL, actor TEXT,``
``message TEXT NOT NULL, data TEXT)``
    optional: operator actions and state changes (``boxes``, ``gate``, ``landing_point``,
    ``note``, ``status``...), ``data`` JSON text or NULL.

``truth``, ``poses``, ``raw_telegrams`` and ``events`` are optional tables, ``rssi`` and the
IMU's Euler columns optional columns: the reader takes a file without them (the first v1
description had no ``rssi``) and names any required column that is missing
(:data:`lru_core.recording.format.TABLE_COLUMNS`).

Every table is indexed on ``t``. The file is in WAL mode: readable while being written, and a
killed writer leaves a valid file holding everything committed; the writer commits at least
once a second.
"""

from .format import FORMAT_NAME, FORMAT_VERSION, RecordingError
from .reader import RecordedEvent, RecordedPose, RecordingReader, TruthTrack
from .writer import RecordingWriter, replace_poses

__all__ = [
    "FORMAT_NAME",
    "FORMAT_VERSION",
    "RecordingError",
    "RecordedEvent",
    "RecordedPose",
    "RecordingReader",
    "RecordingWriter",
    "TruthTrack",
    "replace_poses",
]
