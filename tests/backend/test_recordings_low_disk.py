"""A recording stops by itself, with an event, when free space falls below
console.min_free_gb: here a real-time process whose limit is above the disk's free space
(the web side's start guard is lowered for the test, as if space ran out after the start)."""

from __future__ import annotations

import shutil

from tests.helpers.console import API, wait_attached, wait_for, write_config
from fastapi.testclient import TestClient

from backend.core.auth import create_token
from backend.core.session import SourceSpec
from backend.core.settings import ConsoleSettings
from backend.core.state_store import StateStore
from backend.main import create_app
from lru_core.config import load_config


def test_a_recording_stops_itself_on_low_disk_space_with_an_event(tmp_path):
    free_gb = shutil.disk_usage(tmp_path).free / 1e9
    config_path = write_config(tmp_path).resolve()
    text = config_path.read_text().replace("min_free_gb = 0.0", f"min_free_gb = {free_gb + 500:.1f}")
    config_path.write_text(text)
    config = load_config(config_path)
    store = StateStore(config.console.state_dir)
    token = create_token(store, "op", "operator")
    store.close()
    settings = ConsoleSettings(config=config, source=SourceSpec(kind="simulate",
                               scenario="default"), config_path=str(config_path),
                               host="127.0.0.1", port=8000)
    app = create_app(settings)
    h = {"Authorization": f"Bearer {token}"}
    with TestClient(app) as c:
        wait_attached(lambda: c.get(f"{API}/status").json())
        assert c.post(f"{API}/recordings", json={}, headers=h).status_code == 507
        app.state.console.recordings.min_free_gb = 0.0  # space "ran out" after the start
        r = c.post(f"{API}/recordings", json={"name": "short"}, headers=h)
        assert r.status_code == 201, r.text
        rec_id = r.json()["id"]
        item = wait_for(lambda: next((x for x in c.get(f"{API}/recordings").json()["recordings"]
                                      if x["id"] == rec_id and x["status"] != "recording"),
                                     None), 30.0, "the recording to stop itself")
        assert item["status"] == "complete"
        events = c.get(f"{API}/events").json()["events"]
        assert any(e["kind"] == "recording" and "low disk space" in e["message"]
                   for e in events), [e["message"] for e in events]
