"""Crash survival: the real-time process outlives the web process, and the console notices
the real-time process's death at once and brings it back.

One test, in order: a child python process holds a ConsoleSession that spawned the
real-time process; the child is SIGKILLed, the telegrams go on; a new ConsoleSession here
re-attaches to the same real-time process; stopped (SIGSTOP) it is LOST until it goes on;
SIGKILLed, the link is LOST within 0.5 s, the supervisor restarts it and the session
re-attaches.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from backend.core.session import CommandError, ConsoleSession, SourceSpec
from lru_core.config import config_to_toml

from tests.helpers.realtime import UdpSink, console_config, wait_for

REPO = Path(__file__).resolve().parents[3]

CHILD = textwrap.dedent("""
    import sys, time
    from lru_core.config import load_config
    from backend.core.session import ConsoleSession, SourceSpec
    session = ConsoleSession(load_config(sys.argv[1]), source=SourceSpec("simulate",
                             scenario="default"), state_dir=sys.argv[2])
    session.start()
    if not session.wait_attached(180.0):
        sys.exit(1)
    print("ATTACHED", session.hello()["rt_pid"], flush=True)
    time.sleep(600)
""")


@pytest.mark.skipif(sys.platform != "linux", reason="SIGKILL and Unix-socket semantics")
def test_realtime_survives_the_console_and_the_console_survives_the_realtime(tmp_path) -> None:
    state_dir = tmp_path / "state"
    sink = UdpSink()
    config = console_config({"json": sink})
    config_file = tmp_path / "console.toml"
    config_file.write_text(config_to_toml(config), encoding="utf-8")
    child = subprocess.Popen([sys.executable, "-c", CHILD, str(config_file), str(state_dir)],
                             cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL,
                             text=True)
    rt_pid = None
    session = None
    try:
        line = child.stdout.readline()
        assert line.startswith("ATTACHED"), f"the child console did not attach: {line!r}"
        rt_pid = int(line.split()[1])

        # 1. The web process dies: the telegrams go on.
        child.kill()
        child.wait(10.0)
        t_killed = time.monotonic()
        time.sleep(1.0)
        after = [json.loads(d) for d in sink.since(t_killed + 0.2)]
        assert len(after) >= 50, "telegrams stopped with the console"
        seqs = [s["seq"] for s in after]
        assert seqs == list(range(seqs[0], seqs[0] + len(seqs)))
        os.kill(rt_pid, 0)  # still alive

        # 2. A new console re-attaches to it instead of starting a second one.
        session = ConsoleSession(config, source=SourceSpec("simulate", scenario="default"),
                                 state_dir=state_dir)
        links: list[tuple[float, str]] = []
        session.add_listener(
            lambda kind, p: links.append((time.monotonic(), p)) if kind == "link" else None)
        session.start()
        assert session.wait_attached(30.0)
        assert session.hello()["rt_pid"] == rt_pid and session.supervisor.spawns == 0
        assert wait_for(lambda: session.latest_state() is not None, 5.0)
        assert session.command("event", kind="note", message="re-attached")["t"] > 0

        # 3. A hung real-time process (stopped, its socket open) is LOST until it goes on.
        os.kill(rt_pid, signal.SIGSTOP)
        try:
            assert wait_for(lambda: session.link == "LOST", 5.0), "a hung process looked fine"
        finally:
            os.kill(rt_pid, signal.SIGCONT)
        assert session.wait_attached(10.0) and session.hello()["rt_pid"] == rt_pid
        assert session.supervisor.spawns == 0  # alive: nothing to restart

        # 4. The real-time process dies: LOST within 0.5 s, restarted, re-attached.
        os.kill(rt_pid, signal.SIGKILL)
        t_kill = time.monotonic()
        assert wait_for(lambda: session.link == "LOST", 2.0, step=0.005)
        lost_after = next(t for t, link in links if link == "LOST") - t_kill
        assert lost_after < 0.5, f"link LOST only {lost_after:.3f} s after the kill"
        assert session.status()["link"] == "LOST" and session.status()["status"] == "LOST"
        with pytest.raises(CommandError, match="not attached"):
            session.command("output", enabled=True)
        assert session.wait_attached(180.0), "the supervisor did not bring it back"
        new_pid = session.hello()["rt_pid"]
        # It re-attached to a process it did not spawn; replacing that one is a restart.
        assert new_pid != rt_pid and session.status()["restarts"] == 1
        assert session.supervisor.spawns == 1
        t_back = time.monotonic()
        assert wait_for(lambda: len(sink.since(t_back)) > 20, 30.0), "no telegrams after restart"
        rt_pid = new_pid
    finally:
        if child.poll() is None:
            child.kill()
        if session is not None:
            session.stop()
        if rt_pid is not None:
            try:
                os.kill(rt_pid, 0)
            except ProcessLookupError:
                rt_pid = None
        sink.close()
    assert rt_pid is None, "stop() left the real-time process running"
