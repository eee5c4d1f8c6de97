"""The console's own state: one SQLite file (``console.sqlite`` in ``console.state_dir``).

WAL mode, so the web layer reads while it writes and a crash loses at most the transaction in
flight. It holds what must survive a restart of the console:

* ``boxes``      — the operator's bounding boxes per scanner (restored into the real-time
  process at start);
* ``tokens``     — API tokens: name, role and a salted hash (the token itself is never stored);
* ``sessions``   — browser logins: a hash of the cookie value, its role and its expiry;
* ``events``     — the audit and event log (operator actions, gate changes, alarms);
* ``recordings`` — the recordings made from the console and their status;
* ``settings``   — small JSON values by key (e.g. the landing point).

One connection guarded by a lock: the writes are small and rare, and SQLite serialises writers
anyway. Times are UTC ISO-8601 strings (``utc_now()``), sortable as text.
"""

from __future__ import annotations

import json
import sqlite3
import threading
from collections.abc import Iterator, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

STATE_FILE = "console.sqlite"
SCHEMA_VERSION = 1

_SCHEMA = """
CREATE TABLE IF NOT EXISTS settings (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS boxes (
    scanner TEXT PRIMARY KEY, boxes TEXT NOT NULL, utc TEXT NOT NULL, actor TEXT);
CREATE TABLE IF NOT EXISTS tokens (
    id TEXT PRIMARY KEY, name TEXT NOT NULL UNIQUE, role TEXT NOT NULL, salt BLOB NOT NULL,
    hash BLOB NOT NULL, created_utc TEXT NOT NULL, last_used_utc TEXT);
CREATE TABLE IF NOT EXISTS sessions (
    hash BLOB PRIMARY KEY, token_id TEXT NOT NULL, role TEXT NOT NULL, actor TEXT NOT NULL,
    expires_utc TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS events (
    id INTEGER PRIMARY KEY AUTOINCREMENT, utc TEXT NOT NULL, kind TEXT NOT NULL, actor TEXT,
    message TEXT NOT NULL, data TEXT);
CREATE TABLE IF NOT EXISTS recordings (
    id TEXT PRIMARY KEY, file TEXT NOT NULL, name TEXT, note TEXT, start_utc TEXT NOT NULL,
    stop_utc TEXT, status TEXT NOT NULL, actor TEXT, scanners TEXT, duration_s REAL);
"""


def utc_now() -> str:
    """Now, UTC, ISO-8601 with microseconds (sorts as text)."""
    return datetime.now(UTC).isoformat(timespec="microseconds")


@dataclass(frozen=True)
class TokenRecord:
    id: str
    name: str
    role: str
    salt: bytes
    hash: bytes
    created_utc: str
    last_used_utc: str | None


@dataclass(frozen=True)
class SessionRecord:
    token_id: str
    role: str
    actor: str
    expires_utc: str


@dataclass(frozen=True)
class EventRecord:
    id: int
    utc: str
    kind: str
    actor: str | None
    message: str
    data: Any

    @property
    def level(self) -> str:
        return event_level(self.kind, self.data)

    def as_dict(self) -> dict[str, Any]:
        return {"id": self.id, "utc": self.utc, "kind": self.kind, "actor": self.actor,
                "message": self.message, "data": self.data, "level": self.level}


EVENT_LEVELS = ("info", "warning", "alarm")


def event_level(kind: str, data: Any) -> str:
    """``alarm`` for what changes what the gangway control may rely on (every output gate
    change, the real-time link lost, a recording stopped by low disk space or cut off),
    ``warning`` for what an operator should look at (a refused gate switch, a failed
    login, a filter recovery, a reference reset), else ``info``. Derived from the kind and
    the data each emitter gives, so that events stored before levels existed get one too."""
    d = data if isinstance(data, dict) else {}
    if kind == "gate":
        return "warning" if "refused" in d else "alarm"
    if kind == "link":
        return "alarm" if d.get("to") == "LOST" else "info"
    if kind == "recording" and (d.get("interrupted")
                                or str(d.get("reason", "")).startswith("low disk")):
        return "alarm"
    if kind in ("fusion", "reference") or (kind == "login" and d.get("failed")):
        return "warning"
    return "info"


@dataclass(frozen=True)
class RecordingRecord:
    id: str
    file: str
    name: str | None
    note: str | None
    start_utc: str
    stop_utc: str | None
    status: str  # "recording" | "complete" | "interrupted"
    actor: str | None
    scanners: tuple[str, ...] | None = None  # read from the file once it is closed
    duration_s: float | None = None


_RECORDING_COLUMNS = "id, file, name, note, start_utc, stop_utc, status, actor, scanners, duration_s"


def _recording(row: tuple) -> RecordingRecord:
    *head, scanners, duration = row
    return RecordingRecord(*head, scanners=None if scanners is None else tuple(json.loads(scanners)),
                           duration_s=duration)


class StateStore:
    """The console's state file. Thread-safe; every method is one transaction."""

    def __init__(self, state_dir: str | Path) -> None:
        self.dir = Path(state_dir)
        self.dir.mkdir(parents=True, exist_ok=True)
        self.path = self.dir / STATE_FILE
        self._lock = threading.Lock()
        self._db = sqlite3.connect(self.path, check_same_thread=False, isolation_level=None)
        self._db.execute("PRAGMA journal_mode=WAL")
        self._db.execute("PRAGMA synchronous=NORMAL")  # WAL + NORMAL: durable up to a power cut
        self._db.execute("PRAGMA busy_timeout=5000")  # the token CLI may write while we run
        self._db.executescript(_SCHEMA)  # each statement is idempotent (IF NOT EXISTS)
        with self._transaction() as db:
            db.execute("INSERT OR IGNORE INTO settings VALUES ('schema_version', ?)",
                       (json.dumps(SCHEMA_VERSION),))

    def close(self) -> None:
        with self._lock:
            self._db.close()

    @contextmanager
    def _transaction(self) -> Iterator[sqlite3.Connection]:
        with self._lock:
            self._db.execute("BEGIN IMMEDIATE")
            try:
                yield self._db
            except BaseException:
                self._db.execute("ROLLBACK")
                raise
            self._db.execute("COMMIT")

    def _query(self, sql: str, params: Sequence[Any] = ()) -> list[tuple]:
        with self._lock:
            return self._db.execute(sql, params).fetchall()

    # settings -----------------------------------------------------------------------------
    def get_setting(self, key: str, default: Any = None) -> Any:
        rows = self._query("SELECT value FROM settings WHERE key = ?", (key,))
        return json.loads(rows[0][0]) if rows else default

    def set_setting(self, key: str, value: Any) -> None:
        with self._transaction() as db:
            db.execute("INSERT OR REPLACE INTO settings VALUES (?, ?)", (key, json.dumps(value)))

    def landing_point(self) -> Any:
        return self.get_setting("landing_point")

    def set_landing_point(self, value: Any) -> None:
        self.set_setting("landing_point", value)

    # boxes --------------------------------------------------------------------------------
    def boxes(self) -> dict[str, list[dict[str, Any]]]:
        """The stored box lists per scanner (ScanBox dicts)."""
        return {s: json.loads(b) for s, b in self._query("SELECT scanner, boxes FROM boxes")}

    def set_boxes(self, scanner: str, boxes: Sequence[Mapping[str, Any]], *,
                  actor: str | None) -> None:
        with self._transaction() as db:
            db.execute("INSERT OR REPLACE INTO boxes VALUES (?, ?, ?, ?)",
                       (scanner, json.dumps([dict(b) for b in boxes]), utc_now(), actor))

    # tokens -------------------------------------------------------------------------------
    def add_token(self, *, token_id: str, name: str, role: str, salt: bytes, hash: bytes) -> None:
        with self._transaction() as db:
            if db.execute("SELECT 1 FROM tokens WHERE name = ?", (name,)).fetchone():
                raise ValueError(f"a token named {name!r} exists already (revoke it first)")
            db.execute("INSERT INTO tokens VALUES (?, ?, ?, ?, ?, ?, NULL)",
                       (token_id, name, role, salt, hash, utc_now()))

    def tokens(self) -> list[TokenRecord]:
        return [TokenRecord(*row) for row in self._query(
            "SELECT id, name, role, salt, hash, created_utc, last_used_utc FROM tokens "
            "ORDER BY created_utc")]

    def token(self, token_id: str) -> TokenRecord | None:
        rows = self._query("SELECT id, name, role, salt, hash, created_utc, last_used_utc "
                           "FROM tokens WHERE id = ?", (token_id,))
        return TokenRecord(*rows[0]) if rows else None

    def token_used(self, token_id: str) -> None:
        with self._transaction() as db:
            db.execute("UPDATE tokens SET last_used_utc = ? WHERE id = ?", (utc_now(), token_id))

    def revoke_token(self, name: str) -> bool:
        """Delete the token and every browser session logged in with it."""
        with self._transaction() as db:
            row = db.execute("SELECT id FROM tokens WHERE name = ?", (name,)).fetchone()
            if row is None:
                return False
            db.execute("DELETE FROM sessions WHERE token_id = ?", (row[0],))
            db.execute("DELETE FROM tokens WHERE id = ?", (row[0],))
            return True

    def has_tokens(self) -> bool:
        return bool(self._query("SELECT 1 FROM tokens LIMIT 1"))

    # browser sessions ---------------------------------------------------------------------
    def add_session(self, *, hash: bytes, token_id: str, role: str, actor: str,
                    expires_utc: str) -> None:
        with self._transaction() as db:
            db.execute("DELETE FROM sessions WHERE expires_utc < ?", (utc_now(),))
            db.execute("INSERT INTO sessions VALUES (?, ?, ?, ?, ?)",
                       (hash, token_id, role, actor, expires_utc))

    def session(self, hash: bytes) -> SessionRecord | None:
        rows = self._query("SELECT token_id, role, actor, expires_utc FROM sessions "
                           "WHERE hash = ?", (hash,))
        return SessionRecord(*rows[0]) if rows else None

    def delete_session(self, hash: bytes) -> None:
        with self._transaction() as db:
            db.execute("DELETE FROM sessions WHERE hash = ?", (hash,))

    # events -------------------------------------------------------------------------------
    def add_event(self, kind: str, message: str, *, actor: str | None = None,
                  data: Any = None, utc: str | None = None) -> EventRecord:
        utc = utc or utc_now()
        text = None if data is None else json.dumps(data)
        with self._transaction() as db:
            cur = db.execute("INSERT INTO events (utc, kind, actor, message, data) "
                             "VALUES (?, ?, ?, ?, ?)", (utc, kind, actor, message, text))
            return EventRecord(int(cur.lastrowid), utc, kind, actor, message, data)

    def events(self, *, since_id: int | None = None, since_utc: str | None = None,
               limit: int = 1000) -> list[EventRecord]:
        """Events after the id ``since_id`` or after the time ``since_utc`` (the first
        ``limit`` of them), else the latest ``limit``; oldest first."""
        sql, params = "SELECT id, utc, kind, actor, message, data FROM events", []
        if since_id is not None:
            sql, params = sql + " WHERE id > ?", [since_id]
        elif since_utc is not None:
            sql, params = sql + " WHERE utc > ?", [since_utc]
        if since_id is None and since_utc is None:
            rows = self._query(sql + " ORDER BY id DESC LIMIT ?", [limit])[::-1]
        else:
            rows = self._query(sql + " ORDER BY id LIMIT ?", [*params, limit])
        return [EventRecord(i, u, k, a, m, None if d is None else json.loads(d))
                for i, u, k, a, m, d in rows]

    # recordings ---------------------------------------------------------------------------
    def add_recording(self, rec: RecordingRecord) -> None:
        with self._transaction() as db:
            db.execute(f"INSERT INTO recordings ({_RECORDING_COLUMNS}) "
                       "VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?)",
                       (rec.id, rec.file, rec.name, rec.note, rec.start_utc, rec.stop_utc,
                        rec.status, rec.actor,
                        None if rec.scanners is None else json.dumps(list(rec.scanners)),
                        rec.duration_s))

    def finish_recording(self, rec_id: str, status: str, *, stop_utc: str | None = None,
                         scanners: Sequence[str] | None = None,
                         duration_s: float | None = None) -> None:
        with self._transaction() as db:
            db.execute("UPDATE recordings SET status = ?, stop_utc = COALESCE(stop_utc, ?), "
                       "scanners = ?, duration_s = ? WHERE id = ?",
                       (status, stop_utc or utc_now(),
                        None if scanners is None else json.dumps(list(scanners)), duration_s,
                        rec_id))

    def recordings(self) -> list[RecordingRecord]:
        return [_recording(row) for row in self._query(
            f"SELECT {_RECORDING_COLUMNS} FROM recordings ORDER BY start_utc DESC")]

    def recording(self, rec_id: str) -> RecordingRecord | None:
        rows = self._query(f"SELECT {_RECORDING_COLUMNS} FROM recordings WHERE id = ?",
                           (rec_id,))
        return _recording(rows[0]) if rows else None

    def delete_recording(self, rec_id: str) -> None:
        with self._transaction() as db:
            db.execute("DELETE FROM recordings WHERE id = ?", (rec_id,))
