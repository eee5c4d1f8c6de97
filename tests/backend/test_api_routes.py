"""The REST contract v1 against the real app and real-time process (simulator ``default``):
each route's fields, boxes (validated, applied, persisted, exported, logged), the output gate,
recordings end to end (the file appears, downloads, and ``lru replay`` reads it), replay
control, the event log."""

from __future__ import annotations

import sqlite3
import subprocess
import tomllib

from tests.helpers.console import API, LRU, wait_for, wait_status_ok

from backend.api.routes.ready import readiness
from backend.core.state_store import StateStore
from lru_core.config import config_from_toml
from lru_core.recording import RecordingReader

STATUS_FIELDS = {"status", "sensors", "contamination", "reconnects", "bad_frames",
                 "imu_dropped", "output_enabled", "recording", "source", "points", "link"}
POSE_FIELDS = {"type", "version", "seq", "t", "status", "x", "y", "z", "roll_deg", "pitch_deg",
               "yaw_deg", "vx", "vy", "vz", "wx_deg_s", "wy_deg_s", "wz_deg_s", "covariance",
               "output_enabled"}
BOX = {"kind": "include", "frame": "vessel", "x_min_m": 6.5, "x_max_m": 20.0,
       "second_min_m": -15.0, "second_max_m": 15.0}


def test_health_status_and_pose_carry_the_contract_fields(console):
    c, h = console.client, console.headers("viewer")
    assert c.get(f"{API}/health").json() == {"status": "alive", "link": "ATTACHED"}
    status = c.get(f"{API}/status", headers=h).json()
    assert STATUS_FIELDS <= set(status), STATUS_FIELDS - set(status)
    assert status["source"] == "simulate" and status["link"] == "ATTACHED"
    assert set(status["sensors"]) >= {"horizontal", "vertical"}
    for sensor in status["sensors"].values():
        assert {"rate_hz", "latency_p50_ms", "latency_p99_ms", "down"} <= set(sensor)
    status = wait_for(lambda: len((s := console.status())["points"]) == 2 and s, 30.0,
                      "points counts of both scanners")
    assert set(status["points"]) == {"horizontal", "vertical"}
    assert all({"kept", "dropped"} <= set(p) for p in status["points"].values())
    pose = c.get(f"{API}/pose", headers=h).json()
    assert POSE_FIELDS <= set(pose) and pose["type"] == "lru.state" and pose["version"] == 1
    assert len(pose["covariance"]) == 6 and "t_arrival_monotonic" not in pose
    later = wait_for(lambda: (p := c.get(f"{API}/pose", headers=h).json())["seq"] > pose["seq"]
                     and p, 10.0, "a newer pose")
    assert later["t"] >= pose["t"]  # a scan-updated pose may repeat its instant


def test_ready_is_200_only_when_ok_and_gives_reasons_otherwise(console):
    c = console.client
    r = c.get(f"{API}/ready")
    body = r.json()
    assert (r.status_code == 200) == body["ready"] and (body["reasons"] == []) == body["ready"]
    # the rules, on the status dicts the real-time process sends
    ok = {"link": "ATTACHED", "status": "OK", "sensors": {"imu": {"down": False}}}
    assert readiness(ok).ready
    down = {**ok, "sensors": {"imu": {"down": True}}}
    assert readiness(down).reasons == ["sensor imu is down"]
    lost = {"link": "LOST", "status": "LOST", "sensors": {}}
    assert not readiness(lost).ready and "link is LOST" in readiness(lost).reasons[0]
    wait_status_ok(console.status, 90.0)
    wait_for(lambda: c.get(f"{API}/ready").status_code == 200, 30.0, "/ready 200")


def test_boxes_are_validated_applied_persisted_exported_and_logged(console):
    c, op = console.client, console.headers("operator")
    before = c.get(f"{API}/boxes", headers=console.headers("viewer")).json()["scanners"]
    assert set(before) == {"horizontal", "vertical"}
    since = c.get(f"{API}/events", headers=op).json()["last_id"] or 0
    boxes = [{**BOX, "name": "deck"},
             {**BOX, "kind": "exclude", "x_min_m": 8.0, "x_max_m": 9.0, "second_min_m": -1.0,
              "second_max_m": 1.0, "name": "crane"}]
    r = c.put(f"{API}/boxes", json={"scanner": "horizontal", "boxes": boxes}, headers=op)
    assert r.status_code == 200, r.text
    got = r.json()["scanners"]["horizontal"]
    assert [b["name"] for b in got] == ["deck", "crane"] and got[1]["kind"] == "exclude"
    assert r.json()["scanners"]["vertical"] == before["vertical"]
    # persisted in console.sqlite
    store = StateStore(console.ctx.settings.state_dir)
    assert [b["name"] for b in store.boxes()["horizontal"]] == ["deck", "crane"]
    store.close()
    # applied by the real-time process: the scene reports them
    def scene_boxes() -> list | None:
        scene = console.ctx.session.latest_scene()  # None until the first scene frame
        if scene is None:
            return None
        return [b.get("name") for b in scene.boxes.get("horizontal", [])]

    wait_for(lambda: scene_boxes() == ["deck", "crane"], 30.0, "the scene to report the boxes")
    # logged as an event with the actor
    events = wait_for(lambda: [e for e in c.get(f"{API}/events?since={since}", headers=op)
                               .json()["events"] if e["kind"] == "boxes"], 10.0, "a boxes event")
    assert events[-1]["actor"] == "test-operator"
    # exported as TOML in the config format
    text = c.get(f"{API}/boxes/export", headers=op).text
    config = config_from_toml(text, source="export")
    assert [b.name for b in config.pipeline.preprocess.boxes_for("horizontal")] == ["deck",
                                                                                     "crane"]
    assert "scanners" in tomllib.loads(text)["pipeline"]["preprocess"]
    # put the default back for the other tests
    assert c.put(f"{API}/boxes", json={"scanner": "horizontal", "boxes": before["horizontal"]},
                 headers=op).status_code == 200


def test_the_output_gate_needs_control_and_status_ok(console):
    c, ctl = console.client, console.headers("control")
    wait_status_ok(console.status, 90.0)

    def switch(enabled: bool):
        r = c.post(f"{API}/output", json={"enabled": enabled}, headers=ctl)
        return r if r.status_code == 200 else None

    # the status may drop out of OK for a moment on a loaded machine: then 409, retry
    r = wait_for(lambda: switch(True), 30.0, "the gate to switch on")
    assert r.json() == {"output_enabled": True}
    wait_for(lambda: console.status()["output_enabled"], 5.0, "status output_enabled")
    wait_for(lambda: c.get(f"{API}/pose", headers=ctl).json()["output_enabled"] is True, 5.0,
             "poses marked valid")
    assert switch(False).json() == {"output_enabled": False}
    wait_for(lambda: c.get(f"{API}/pose", headers=ctl).json()["output_enabled"] is False, 5.0,
             "poses marked not valid")
    gate = wait_for(lambda: [e for e in c.get(f"{API}/events", headers=ctl).json()["events"]
                             if e["kind"] == "gate" and e["actor"] == "test-control"], 10.0,
                    "gate events")
    assert len(gate) >= 2
    # every gate change is an alarm; a refused switch only a warning
    assert {e["level"] for e in gate if "refused" not in (e["data"] or {})} == {"alarm"}
    refused = [e for e in gate if "refused" in (e["data"] or {})]
    assert all(e["level"] == "warning" for e in refused)
    # a reference reset switches the gate off by itself (control only)
    assert c.post(f"{API}/reference/reset", headers=console.headers("operator")
                  ).status_code == 403
    wait_status_ok(console.status, 90.0)
    wait_for(lambda: switch(True), 30.0, "the gate to switch on again")
    r = c.post(f"{API}/reference/reset", headers=ctl)
    assert r.status_code == 200, r.text
    wait_for(lambda: console.status()["output_enabled"] is False, 5.0, "gate off after a reset")


def test_replay_control_is_refused_for_a_simulated_source(console):
    r = console.client.post(f"{API}/replay", json={"action": "pause"},
                            headers=console.headers("operator"))
    assert r.status_code == 409 and "replay" in r.json()["detail"]
    r = console.client.post(f"{API}/replay", json={"action": "seek"},
                            headers=console.headers("operator"))
    assert r.status_code == 422


def test_events_since_an_id_or_a_time_and_notes(console):
    c, op = console.client, console.headers("operator")
    first = c.post(f"{API}/events", json={"message": "crew on deck"}, headers=op)
    assert first.status_code == 201 and first.json()["actor"] == "test-operator"
    second = c.post(f"{API}/events", json={"message": "second", "data": {"n": 2}}, headers=op)
    got = c.get(f"{API}/events?since={first.json()['id']}", headers=op).json()
    assert second.json()["id"] in [e["id"] for e in got["events"]]
    assert first.json()["id"] not in [e["id"] for e in got["events"]]
    assert got["last_id"] >= second.json()["id"]
    by_time = c.get(f"{API}/events", params={"since": first.json()["utc"]}, headers=op).json()
    assert first.json()["id"] not in [e["id"] for e in by_time["events"]]
    assert second.json()["id"] in [e["id"] for e in by_time["events"]]
    assert c.get(f"{API}/events?since=yesterday", headers=op).status_code == 422
    # a note is not stored twice when its copy comes back from the real-time process
    import time

    time.sleep(0.5)
    notes = [e for e in c.get(f"{API}/events", headers=op).json()["events"]
             if e["message"] == "crew on deck"]
    assert len(notes) == 1


def test_recordings_end_to_end(console, tmp_path):
    c, op, viewer = console.client, console.headers("operator"), console.headers("viewer")
    r = c.post(f"{API}/recordings", json={"name": "approach 1", "note": "stern first"},
               headers=op)
    assert r.status_code == 201, r.text
    rec = r.json()
    assert rec["status"] == "recording" and rec["name"] == "approach 1"
    rec_id = rec["id"]
    path = console.ctx.recordings.folder / f"{rec_id}.sqlite"
    assert path.is_file()  # server-made name, in console.recordings_dir
    # one at a time; no download or delete while it runs
    assert c.post(f"{API}/recordings", json={}, headers=op).status_code == 409
    assert c.delete(f"{API}/recordings/{rec_id}", headers=op).status_code == 409
    assert c.get(f"{API}/recordings/{rec_id}/download", headers=viewer).status_code == 409
    wait_for(lambda: console.status()["recording"] == rec_id, 5.0, "status.recording")
    # an operator action during the recording goes into its events table
    c.post(f"{API}/events", json={"message": "gangway landed"}, headers=op)
    wait_for(lambda: path.stat().st_size > 100_000 or None, 20.0, "data in the recording")
    r = c.post(f"{API}/recordings/{rec_id}/stop", headers=op)
    assert r.status_code == 200 and r.json()["status"] == "complete", r.text
    listed = {x["id"]: x for x in c.get(f"{API}/recordings", headers=viewer).json()["recordings"]}
    item = listed[rec_id]
    assert item["status"] == "complete" and item["duration_s"] > 0
    assert item["size_bytes"] > 0 and set(item["scanners"]) == {"horizontal", "vertical"}
    assert item["start_utc"].endswith("+00:00")
    # the download streams the file
    with c.stream("GET", f"{API}/recordings/{rec_id}/download", headers=viewer) as resp:
        assert resp.status_code == 200
        assert f"lru-{rec_id}.sqlite" in resp.headers["content-disposition"]
        data = b"".join(resp.iter_bytes())
    assert data.startswith(b"SQLite format 3")
    copy = tmp_path / "copy.sqlite"
    copy.write_bytes(data)
    with RecordingReader(copy) as reader:
        assert reader.counts()["laser_scans"] > 0
    kinds = {row[0]: row[1] for row in sqlite3.connect(copy).execute(
        "SELECT message, actor FROM events")}
    assert kinds.get("gangway landed") == "test-operator", kinds
    # lru replay reads it
    out = tmp_path / "poses.csv"
    run = subprocess.run([LRU, "replay", str(copy), "--out", str(out)], capture_output=True,
                         text=True, timeout=240)
    assert run.returncode == 0, run.stderr[-2000:]
    assert len(out.read_text().splitlines()) > 10
    # delete: the file goes, the entry goes
    assert c.delete(f"{API}/recordings/{rec_id}", headers=op).status_code == 204
    assert not path.exists()
    assert rec_id not in [x["id"] for x in c.get(f"{API}/recordings", headers=viewer).json()[
        "recordings"]]
    assert c.get(f"{API}/recordings/{rec_id}/download", headers=viewer).status_code == 404


def test_a_recording_does_not_start_below_min_free_gb(console):
    recordings = console.ctx.recordings
    saved = recordings.min_free_gb
    recordings.min_free_gb = recordings.free_gb() + 1000.0
    try:
        r = console.client.post(f"{API}/recordings", json={}, headers=console.headers("operator"))
        assert r.status_code == 507 and "min_free_gb" in r.json()["detail"]
    finally:
        recordings.min_free_gb = saved


def test_scene_docs_and_the_panel_are_served(console):
    c = console.client
    scene = c.get(f"{API}/scene", headers=console.headers("viewer")).json()
    assert set(scene) == {"viser_port"}
    docs = c.get("/api/docs")
    assert docs.status_code == 200 and "/api/docs/assets/swagger-ui-bundle.js" in docs.text
    assert "cdn" not in docs.text.lower()
    assert c.get("/api/docs/assets/swagger-ui-bundle.js").status_code == 200
    paths = c.get("/api/openapi.json").json()["paths"]
    for p in ("/health", "/ready", "/status", "/pose", "/boxes", "/output", "/recordings",
              "/recordings/{rec_id}/stop", "/recordings/{rec_id}/download",
              "/recordings/{rec_id}", "/replay", "/events", "/auth/login", "/auth/logout"):
        assert f"{API}{p}" in paths, p
    from backend.main import FRONTEND_DIR

    r = c.get("/")
    assert (FRONTEND_DIR / "index.html").exists()
    assert r.status_code == 200 and "<html" in r.text.lower()
    # The panel asks for a process of its own, apart from viser's same-site iframe.
    assert r.headers["origin-agent-cluster"] == "?1"
    assert c.get(f"{API}/health").headers["origin-agent-cluster"] == "?1"
