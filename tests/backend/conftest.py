"""Fixtures of the console tests: a real console on the real real-time process.

* ``console``: one app per test session (per xdist worker), bound (on paper) to 0.0.0.0 so
  that reads need a token, started with ``with TestClient(app)`` so the lifespan runs: it
  spawns a real real-time process on the ``default`` simulator. ``client`` is its TestClient,
  ``tokens`` one token per role.
* ``attach_app(host=...)``: a second app on the same state folder; its session attaches to
  the running real-time process instead of starting another (and leaves it running).
* ``ConsoleServer``: ``lru console`` as a real uvicorn subprocess on 127.0.0.1 for the
  WebSocket, crash and load tests, with a UDP JSON telegram receiver.
"""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import httpx
import pytest
from fastapi.testclient import TestClient

from backend.core.auth import create_token
from backend.core.session import SourceSpec
from backend.core.settings import ConsoleSettings
from backend.core.state_store import StateStore
from backend.main import create_app
from lru_core.config import load_config

REPO = Path(__file__).resolve().parents[2]
LRU = str(Path(sys.executable).with_name("lru"))
API = "/api/v1"
ATTACH_TIMEOUT_S = 120.0  # a cold real-time process compiles its kernels first
TEST_ORIGIN = "http://panel.vessel.lan:8000"


def write_config(home: Path, extra: str = "") -> Path:
    home.mkdir(parents=True, exist_ok=True)
    path = home / "console.toml"
    path.write_text(f"""
[console]
state_dir = "{home / 'state'}"
recordings_dir = "{home / 'recordings'}"
min_free_gb = 0.0

[console.auth]
session_ttl_s = 1.5
login_attempts_per_minute = 3
allowed_origins = ["{TEST_ORIGIN}"]
{extra}
""", encoding="utf-8")
    return path


def bearer(token: str) -> dict[str, str]:
    return {"Authorization": f"Bearer {token}"}


def wait_for(predicate, timeout_s: float, what: str, period_s: float = 0.1):
    deadline = time.monotonic() + timeout_s
    last = None
    while time.monotonic() < deadline:
        last = predicate()
        if last:
            return last
        time.sleep(period_s)
    raise AssertionError(f"timed out after {timeout_s:.0f} s waiting for {what} (last {last!r})")


def wait_status_ok(get_status, timeout_s: float = ATTACH_TIMEOUT_S) -> dict:
    """Until the real-time process is attached and its output is OK."""
    def ok():
        status = get_status()
        return status if status.get("link") == "ATTACHED" and status.get("status") == "OK" \
            else None
    return wait_for(ok, timeout_s, "status OK on an attached real-time process")


class Console:
    def __init__(self, app, client: TestClient, tokens: dict[str, str], home: Path,
                 config_path: Path) -> None:
        self.app = app
        self.client = client
        self.tokens = tokens
        self.home = home
        self.config_path = config_path

    @property
    def ctx(self):
        return self.app.state.console

    def headers(self, role: str) -> dict[str, str]:
        return bearer(self.tokens[role])

    def status(self) -> dict:
        return self.client.get(f"{API}/status", headers=self.headers("viewer")).json()


@pytest.fixture(scope="session")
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
        wait_status_ok(c.status)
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
        wait_for(lambda: c.app.state.console.session.link == "ATTACHED", 30.0, "attach")
        return c

    yield make
    for c in opened:
        c.__exit__(None, None, None)


# --- a real uvicorn subprocess -------------------------------------------------------------
class UdpTelegrams:
    """A JSON telegram target on 127.0.0.1 that records (monotonic receive time, seq)."""

    def __init__(self) -> None:
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.settimeout(0.2)
        self.port = self.sock.getsockname()[1]
        self.received: list[tuple[float, int]] = []
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _run(self) -> None:
        while not self._stop.is_set():
            try:
                data = self.sock.recv(65536)
            except TimeoutError:
                continue
            except OSError:
                return
            try:
                self.received.append((time.monotonic(), json.loads(data)["seq"]))
            except (ValueError, KeyError):
                pass

    def count_between(self, t0: float, t1: float) -> int:
        return sum(t0 <= t < t1 for t, _ in list(self.received))

    def close(self) -> None:
        self._stop.set()
        self._thread.join(2.0)
        self.sock.close()


class ConsoleServer:
    """``lru console`` in a subprocess on 127.0.0.1 (port chosen by the OS)."""

    def __init__(self, config_path: Path, *args: str) -> None:
        self.config_path = config_path
        self.args = args
        self.proc: subprocess.Popen | None = None
        self.url = ""
        self.rt_pids: set[int | None] = set()

    def start(self, timeout_s: float = 30.0) -> "ConsoleServer":
        self.log_path = self.config_path.with_name(f"console-{time.monotonic_ns()}.log")
        self._log = open(self.log_path, "w")
        self.proc = subprocess.Popen(
            [LRU, "console", "--config", str(self.config_path), "--host", "127.0.0.1",
             "--port", "0", *self.args],
            stdout=subprocess.PIPE, stderr=self._log, text=True, cwd=REPO,
            env={**os.environ, "PYTHONUNBUFFERED": "1"},
        )
        line = self.proc.stdout.readline()
        if not line.startswith("LRU console: "):
            self.proc.kill()
            self.proc.wait(5.0)
            raise AssertionError(f"lru console did not start: {line!r} "
                                 f"{self.log_path.read_text()[-2000:]}")
        self.url = line.split()[2].rstrip("/")
        wait_for(lambda: self._health(), timeout_s, "GET /health")
        return self

    def _health(self) -> bool:
        try:
            return httpx.get(f"{self.url}{API}/health", timeout=1.0).status_code == 200
        except httpx.HTTPError:
            return False

    def get(self, path: str, **kw) -> httpx.Response:
        return httpx.get(f"{self.url}{API}{path}", timeout=5.0, **kw)

    def status(self) -> dict:
        try:
            return self.get("/status").json()
        except httpx.HTTPError:
            return {}

    @property
    def ws_url(self) -> str:
        return self.url.replace("http://", "ws://", 1) + API + "/stream"

    def kill(self) -> None:
        if self.proc is not None and self.proc.poll() is None:
            self.proc.send_signal(signal.SIGKILL)
            self.proc.wait(10.0)

    def stop(self) -> None:
        if self.proc is not None and self.proc.poll() is None:
            self.proc.send_signal(signal.SIGINT)
            try:
                self.proc.wait(20.0)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(5.0)


def end_process(pid: int | None) -> None:
    """End a real-time process a test left running (by the pid /status gave), if alive."""
    if not pid:
        return
    try:
        os.kill(pid, signal.SIGTERM)
    except ProcessLookupError:
        return
    deadline = time.monotonic() + 10.0
    while time.monotonic() < deadline:
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            return
        time.sleep(0.1)
    os.kill(pid, signal.SIGKILL)


@pytest.fixture(scope="module")
def server(tmp_path_factory) -> Iterator[tuple[ConsoleServer, UdpTelegrams]]:
    """A console subprocess on loopback (anonymous reads) with a UDP JSON telegram target."""
    telegrams = UdpTelegrams()
    home = tmp_path_factory.mktemp("server")
    config_path = write_config(home, extra=f"""
[[drivers.telegrams.targets]]
kind = "json"
host = "127.0.0.1"
port = {telegrams.port}
""")
    srv = ConsoleServer(config_path, "--simulate", "default").start()
    try:
        srv.rt_pids.add(wait_status_ok(srv.status)["rt_pid"])
        yield srv, telegrams
    finally:
        srv.rt_pids.add(srv.status().get("rt_pid"))
        srv.stop()
        for pid in srv.rt_pids:  # one a test's SIGKILL of the console left behind
            end_process(pid)
        telegrams.close()
