"""Helpers of the console tests (imported by conftest.py and the tests).
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import httpx
from fastapi.testclient import TestClient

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


def wait_attached(get_status, timeout_s: float = ATTACH_TIMEOUT_S) -> dict:
    """Until the real-time process is attached and has sent its first output."""
    def ok():
        status = get_status()
        return status if status.get("link") == "ATTACHED" and status.get("status") not in (
            None, "LOST") and status.get("sensors") else None
    return wait_for(ok, timeout_s, "an attached real-time process with outputs")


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


# --- a real uvicorn subprocess -------------------------------------------------------------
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


