"""The console on a replay source (``lru console --replay``): POST /replay pauses, seeks and
sets the speed of the real-time process's paced replay, operator role."""

from __future__ import annotations

import subprocess

from tests.helpers.console import API, LRU, wait_attached, wait_for, write_config
from fastapi.testclient import TestClient

from backend.core.auth import create_token
from backend.core.session import SourceSpec
from backend.core.settings import ConsoleSettings
from backend.core.state_store import StateStore
from backend.main import create_app
from lru_core.config import load_config


def test_replay_control_on_a_replay_source(tmp_path):
    rec = tmp_path / "rec.sqlite"
    made = subprocess.run([LRU, "simulate", "--scenario", "default", "--duration", "8",
                           "--seed", "3", "--out", str(rec)], capture_output=True, text=True,
                          timeout=240)
    assert made.returncode == 0, made.stderr[-2000:]
    config_path = write_config(tmp_path / "home")
    config = load_config(config_path)
    store = StateStore(config.console.state_dir)
    op = {"Authorization": f"Bearer {create_token(store, 'op', 'operator')}"}
    viewer = {"Authorization": f"Bearer {create_token(store, 'v', 'viewer')}"}
    store.close()
    settings = ConsoleSettings(config=config, source=SourceSpec(kind="replay", recording=rec,
                               loop=True), config_path=str(config_path), host="127.0.0.1")
    with TestClient(create_app(settings)) as c:
        status = wait_attached(lambda: c.get(f"{API}/status").json())
        assert status["source"] == "replay"
        assert c.post(f"{API}/replay", json={"action": "pause"}, headers=viewer
                      ).status_code == 403
        paused = c.post(f"{API}/replay", json={"action": "pause"}, headers=op)
        assert paused.status_code == 200, paused.text
        assert paused.json()["paused"] is True
        seek = c.post(f"{API}/replay", json={"action": "seek", "t": 2.0, "speed": 2.0},
                      headers=op).json()
        assert abs(seek["t"] - 2.0) < 0.05 and seek["speed"] == 2.0
        played = c.post(f"{API}/replay", json={"action": "play"}, headers=op).json()
        assert played["paused"] is False
        bad = c.post(f"{API}/replay", json={"action": "seek", "t": -1.0}, headers=op)
        assert bad.status_code == 422 and bad.json()["detail"][0]["loc"][-1] == "t"
        def replay_events() -> list[dict]:
            return [e for e in c.get(f"{API}/events").json()["events"] if e["kind"] == "replay"]

        # The real-time process logs each action; its events reach the store a moment later.
        wait_for(lambda: len(replay_events()) >= 3, 10.0, "the three replay events")
        assert {e["actor"] for e in replay_events()} == {"op"}
