"""The console's replay source: the real-time process feeds a recording through the live path
(telegrams, status, channel) and obeys the replay command: pause, seek, speed."""

from __future__ import annotations

import time

import pytest

from backend.core.session import CommandError, ConsoleSession, SourceSpec
from lru_core.sim import simulate, write_recording

from tests.helpers.realtime import UdpSink, console_config, wait_for


def test_replay_source_plays_pauses_and_seeks_over_the_channel(tmp_path) -> None:
    recording = tmp_path / "sim.sqlite"
    write_recording(simulate("default", 8.0, seed=2), recording)
    sink = UdpSink()
    session = ConsoleSession(console_config({"json": sink}),
                             source=SourceSpec("replay", recording=recording, loop=True),
                             state_dir=tmp_path / "state")
    outputs: list = []
    session.add_listener(lambda kind, p: outputs.append(p) if kind == "output" else None)
    session.start()
    try:
        assert session.wait_attached(180.0)
        assert session.hello()["source"] == "replay"
        assert wait_for(lambda: len(outputs) > 100, 30.0), "no outputs from the replay"
        status = session.status()
        assert status["source"] == "replay" and status["replay"]["duration_s"] > 7.0
        assert set(status["sensors"]) == {"horizontal", "vertical", "imu"}

        paused = session.command("replay", action="pause")
        assert paused["paused"] is True

        def quiet_for(seconds: float) -> bool:
            before = len(outputs)
            time.sleep(seconds)
            return len(outputs) == before

        # What was on its way (a loaded machine queues a backlog) leaves, then nothing.
        assert wait_for(lambda: quiet_for(0.5), 20.0, step=0.0), "outputs never stopped"
        n = len(outputs)
        assert quiet_for(1.0)  # paused: no samples, no poses
        sought = session.command("replay", action="seek", t=5.0)
        assert sought["t"] == pytest.approx(5.0)
        played = session.command("replay", action="play", speed=2.0)
        assert played["paused"] is False and played["speed"] == 2.0
        assert wait_for(lambda: len(outputs) > n + 50, 20.0), "no outputs after play"
        t = [p["t"] for p in outputs]
        assert all(b > a - 1e-9 for a, b in zip(t, t[1:]))  # pose times never go back
        with pytest.raises(CommandError, match="speed"):
            session.command("replay", action="play", speed=0.0)
        with pytest.raises(CommandError, match="play, pause or seek"):
            session.command("replay", action="rewind")
        assert len(sink.data) > 100  # the same telegrams as live
    finally:
        session.stop()
        sink.close()
