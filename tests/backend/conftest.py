"""Fixtures of the console tests: a real console on the real real-time process.

* ``console``: one app per test module (a console left running would load the machine
  under every later test of the worker; `make test` keeps a module on one worker), bound (on paper) to 0.0.0.0 so
  that reads need a token, started with ``with TestClient(app)`` so the lifespan runs: it
  spawns a real real-time process on the ``default`` simulator. ``client`` is its TestClient,
  ``tokens`` one token per role.
* ``attach_app(host=...)``: a second app on the same state folder; its session attaches to
  the running real-time process instead of starting another (and leaves it running).
* ``ConsoleServer``: ``lru console`` as a real uvicorn subprocess on 127.0.0.1 for the
  WebSocket, crash and load tests, with a UDP JSON telegram receiver.
"""

from __future__ import annotations

from collections.abc import Iterator

import pytest
from tests.helpers.udp import UdpSink
from tests.helpers.console import (
    Console, ConsoleServer, end_process, wait_for, wait_attached, write_config,
)
from fastapi.testclient import TestClient

from backend.core.auth import create_token
from backend.core.session import SourceSpec
from backend.core.settings import ConsoleSettings
from backend.core.state_store import StateStore
from backend.main import create_app
from lru_core.config import load_config


@pytest.fixture(scope="module")
def console(tmp_path_factory) -> Iterator[Console]:
    home = tmp_path_factory.mktemp("console")
    config_path = write_config(home)
    config = load_config(config_path)
    store = StateStore(config.console.state_dir)
    tokens = {role: create_token(store, f"test-{role}", role)
              for role in ("viewer", "operator", "control")}
    store.close()
    settings = ConsoleSettings(config=config, source=SourceSpec(kind="simulate",
                               scenario="default"), config_path=str(config_path),
                               host="0.0.0.0", port=8000)
    app = create_app(settings)
    with TestClient(app) as client:
        c = Console(app, client, tokens, home, config_path)
        wait_attached(c.status)
        yield c


@pytest.fixture
def client(console) -> TestClient:
    return console.client


@pytest.fixture
def tokens(console) -> dict[str, str]:
    return console.tokens


@pytest.fixture
def attach_app(console):
    """``attach_app(host)`` → a TestClient (lifespan running) of a second app on the same
    state folder, attached to the running real-time process."""
    opened: list[TestClient] = []

    def make(host: str = "127.0.0.1", **changes) -> TestClient:
        config = load_config(console.config_path)
        settings = ConsoleSettings(config=config, source=SourceSpec(kind="simulate",
                                   scenario="default"), config_path=str(console.config_path),
                                   host=host, port=8000, stop_realtime_on_exit=False,
                                   **changes)
        c = TestClient(create_app(settings))
        c.__enter__()
        opened.append(c)
        session = c.app.state.console.session
        wait_for(lambda: session.link == "ATTACHED" and session.latest_state() is not None,
                 30.0, "attached, with a first output")
        return c

    yield make
    for c in opened:
        c.__exit__(None, None, None)


@pytest.fixture(scope="module")
def server(tmp_path_factory) -> Iterator[tuple[ConsoleServer, UdpSink]]:
    """A console subprocess on loopback (anonymous reads) with a UDP JSON telegram target."""
    telegrams = UdpSink()
    home = tmp_path_factory.mktemp("server")
    config_path = write_config(home, extra=f"""
[[drivers.telegrams.targets]]
kind = "json"
host = "127.0.0.1"
port = {telegrams.port}
""")
    srv = ConsoleServer(config_path, "--simulate", "default").start()
    try:
        srv.rt_pids.add(wait_attached(srv.status)["rt_pid"])
        yield srv, telegrams
    finally:
        srv.rt_pids.add(srv.status().get("rt_pid"))
        srv.stop()
        for pid in srv.rt_pids:  # one a test's SIGKILL of the console left behind
            end_process(pid)
        telegrams.close()
