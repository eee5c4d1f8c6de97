"""The console's state file: WAL, every table survives a reopen (a restart), threads."""

from __future__ import annotations

import sqlite3
import threading

import pytest

from backend.core.state_store import RecordingRecord, StateStore, utc_now


def test_state_survives_a_restart_and_is_wal(tmp_path):
    store = StateStore(tmp_path)
    box = {"kind": "include", "frame": "vessel", "x_min_m": 6.5, "x_max_m": 20.0,
           "second_min_m": -15.0, "second_max_m": 15.0, "name": None}
    store.set_boxes("port", [box], actor="alice")
    store.add_token(token_id="abc", name="bridge", role="control", salt=b"s", hash=b"h")
    first = store.add_event("note", "hello", actor="alice", data={"n": 1})
    store.set_landing_point({"x": 1.0, "y": 2.0, "z": 3.0})
    store.add_recording(RecordingRecord("20260101T000000Z", "20260101T000000Z.sqlite", "n",
                                        None, utc_now(), None, "recording", "alice"))
    store.close()

    again = StateStore(tmp_path)
    assert again.boxes() == {"port": [box]}
    assert [(t.name, t.role) for t in again.tokens()] == [("bridge", "control")]
    assert again.events() == [first]
    assert again.landing_point() == {"x": 1.0, "y": 2.0, "z": 3.0}
    assert [(r.id, r.status) for r in again.recordings()] == [("20260101T000000Z", "recording")]
    mode = sqlite3.connect(again.path).execute("PRAGMA journal_mode").fetchone()[0]
    assert mode == "wal"


def test_events_since_id_and_time(tmp_path):
    store = StateStore(tmp_path)
    ids = [store.add_event("note", f"e{i}", actor=None).id for i in range(5)]
    assert [e.message for e in store.events(since_id=ids[2])] == ["e3", "e4"]
    cut = store.events()[1].utc
    assert [e.message for e in store.events(since_utc=cut)] == ["e2", "e3", "e4"]
    assert [e.message for e in store.events(limit=2)] == ["e3", "e4"]  # the latest two
    assert [e.message for e in store.events(since_id=ids[0], limit=2)] == ["e1", "e2"]


def test_concurrent_writers_lose_nothing(tmp_path):
    store = StateStore(tmp_path)

    def write(k: int) -> None:
        for i in range(50):
            store.add_event("note", f"{k}-{i}", actor=str(k))

    threads = [threading.Thread(target=write, args=(k,)) for k in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert len(store.events(limit=1000)) == 200


def test_revoking_a_token_ends_its_browser_sessions(tmp_path):
    store = StateStore(tmp_path)
    store.add_token(token_id="t1", name="a", role="viewer", salt=b"s", hash=b"h")
    store.add_session(hash=b"x", token_id="t1", role="viewer", actor="a",
                      expires_utc="2999-01-01T00:00:00+00:00")
    assert store.session(b"x") is not None
    assert store.revoke_token("a") and not store.revoke_token("a")
    assert store.session(b"x") is None and not store.has_tokens()


@pytest.mark.parametrize(("kind", "data", "level"), [
    ("gate", {"enabled": False, "reason": "status not OK for 2.0 s"}, "alarm"),
    ("gate", {"enabled": True, "refused": "status is DEGRADED"}, "warning"),
    ("link", {"from": "ATTACHED", "to": "LOST"}, "alarm"),
    ("link", {"from": "LOST", "to": "ATTACHED"}, "info"),
    ("recording", {"path": "a.sqlite", "reason": "low disk space: 0.40 GB free"}, "alarm"),
    ("recording", {"id": "x", "interrupted": True}, "alarm"),
    ("recording", {"path": "a.sqlite", "reason": "operator"}, "info"),
    ("login", {"client": "10.0.0.9", "failed": True}, "warning"),
    ("login", None, "info"),
    ("fusion", {"reason": "rejected_in_a_row"}, "warning"),
    ("note", "not a dict", "info"),
])
def test_event_levels_follow_kind_and_data_also_for_events_read_back(tmp_path, kind, data,
                                                                       level):
    store = StateStore(tmp_path)
    store.add_event(kind, "m", actor=None, data=data)
    (event,) = StateStore(tmp_path).events()
    assert event.level == level and event.as_dict()["level"] == level
