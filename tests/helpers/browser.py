"""Browser tests: a REAL console (``lru console`` in a uvicorn subprocess on 127.0.0.1, on the
simulator) driven by Debian's chromium through Playwright.

The harness (console process, page probe, helpers); the fixtures are in conftest.py.
"""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import time
import urllib.error
import urllib.request
from pathlib import Path
from urllib.parse import urlparse


CHROMIUM = "/usr/bin/chromium"
CHROMIUM_ARGS = [
    "--headless=new", "--no-sandbox",
    # WebGL without a GPU (viser's client): SwiftShader through ANGLE.
    "--use-gl=angle", "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
    # Only WebGL goes through SwiftShader: compositing and 2-D canvases (the strip charts)
    # through its software GL cost ~10x per frame (p50 150 ms instead of 17 ms here).
    "--disable-gpu-compositing", "--disable-accelerated-2d-canvas",
    "--disable-background-networking", "--disable-component-update", "--disable-sync",
    "--no-first-run", "--disable-extensions", "--mute-audio",
]
ROOT = Path(__file__).resolve().parents[2]
LRU = Path(sys.executable).with_name("lru")
OPERATOR = "bridge-operator"

def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def http_json(url: str, *, timeout: float = 2.0) -> object:
    with urllib.request.urlopen(url, timeout=timeout) as r:  # noqa: S310 - 127.0.0.1 only
        return json.loads(r.read())


class Console:
    """One console web process (and through it one real-time process) on 127.0.0.1."""

    def __init__(self, workdir: Path, *, source: list[str] | None = None,
                 scene_rate_hz: float = 5.0, extra_config: str = "") -> None:
        self.workdir = workdir
        self.port = free_port()
        self.url = f"http://127.0.0.1:{self.port}"
        self.source = source or ["--simulate", "default"]
        self.state_dir = workdir / "state"
        self.recordings_dir = workdir / "recordings"
        self.config = workdir / "console.toml"
        self.config.write_text(
            "[console]\n"
            f'state_dir = "{self.state_dir}"\n'
            f'recordings_dir = "{self.recordings_dir}"\n'
            "min_free_gb = 0.0\n"
            "[console.scene]\n"
            "port = 0\n"
            f"rate_hz = {scene_rate_hz}\n"
            + extra_config
        )
        self.proc: subprocess.Popen | None = None
        self.rt_pids: set[int] = set()
        self.token = self.make_token(OPERATOR, "operator")
        self.log = workdir / "console.log"

    def make_token(self, name: str, role: str) -> str:
        """A new token in the console's state file (before or while it runs)."""
        from backend.core.auth import create_token
        from backend.core.state_store import StateStore

        store = StateStore(self.state_dir)
        try:
            return create_token(store, name, role)
        finally:
            store.close()

    def start(self, *, timeout_s: float = 240.0) -> None:
        cmd = [str(LRU), "console", "--config", str(self.config), *self.source,
               "--host", "127.0.0.1", "--port", str(self.port)]
        self.proc = subprocess.Popen(
            cmd, cwd=self.workdir, stdout=self.log.open("ab"), stderr=subprocess.STDOUT,
            start_new_session=True,
        )
        self.wait_live(timeout_s=timeout_s)

    def wait_live(self, *, timeout_s: float = 60.0) -> dict:
        """Until the service answers, the real-time link is attached and a pose exists."""
        deadline = time.monotonic() + timeout_s
        last: object = None
        while time.monotonic() < deadline:
            if self.proc is not None and self.proc.poll() is not None:
                raise RuntimeError(f"console exited: {self.log.read_text()[-3000:]}")
            try:
                st = http_json(f"{self.url}/api/v1/status")
                last = st
                if isinstance(st, dict) and st.get("rt_pid"):
                    self.rt_pids.add(int(st["rt_pid"]))
                if isinstance(st, dict) and st.get("link") == "ATTACHED":
                    http_json(f"{self.url}/api/v1/pose")
                    return st
            except (urllib.error.URLError, OSError, ValueError):
                pass
            time.sleep(0.2)
        raise RuntimeError(f"console not live in {timeout_s} s: {last}\n"
                           f"{self.log.read_text()[-3000:]}")

    def kill_web(self) -> None:
        """SIGKILL the web process only (the real-time process lives on)."""
        assert self.proc is not None
        os.kill(self.proc.pid, signal.SIGKILL)
        self.proc.wait(timeout=10)
        self.proc = None

    def stop(self) -> None:
        if self.proc is not None and self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)  # the lifespan stops the real-time process
            try:
                self.proc.wait(timeout=15)
            except subprocess.TimeoutExpired:
                os.killpg(self.proc.pid, signal.SIGKILL)
                self.proc.wait(timeout=5)
        self.proc = None
        # The real-time processes this console started, if one outlived it.
        deadline = time.monotonic() + 5.0
        for pid in self.rt_pids:
            while time.monotonic() < deadline and _alive(pid):
                time.sleep(0.1)
            if _alive(pid):
                os.kill(pid, signal.SIGKILL)


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    try:  # a zombie of ours is not alive
        with open(f"/proc/{pid}/stat") as f:
            return f.read().split()[2] != "Z"
    except OSError:
        return False


class PageProbe:
    """What a page did: console errors and requests that left 127.0.0.1."""

    def __init__(self) -> None:
        self.errors: list[str] = []
        self.foreign: list[str] = []
        self.sockets: list[str] = []
        """Every WebSocket URL the page (and its frames) opened."""

    def check(self) -> None:
        assert self.foreign == [], f"requests off 127.0.0.1: {self.foreign}"
        assert self.errors == [], f"console errors: {self.errors}"


def open_page(browser, url: str, *, viewport=(1280, 800), ignore_errors: tuple[str, ...] = (),
              palette: str | None = None):
    """A fresh context and page on ``url`` with the offline guard and the error probe."""
    context = browser.new_context(viewport={"width": viewport[0], "height": viewport[1]},
                                  accept_downloads=True)
    # Deadlines, not timings: on a loaded 2-core machine SwiftShader makes the page slow.
    context.set_default_timeout(90000)
    if palette is not None:
        context.add_init_script(f"localStorage.setItem('lru.palette', '{palette}')")
    probe = PageProbe()

    def guard(route):
        host = urlparse(route.request.url).hostname
        if route.request.url.startswith(("data:", "blob:", "about:")) or host == "127.0.0.1":
            route.continue_()
        else:
            probe.foreign.append(route.request.url)
            route.abort()

    context.route("**/*", guard)
    page = context.new_page()

    def on_console(msg):
        if msg.type == "error" and not any(s in msg.text for s in ignore_errors):
            probe.errors.append(msg.text)

    page.on("console", on_console)
    page.on("pageerror", lambda exc: probe.errors.append(f"pageerror: {exc}"))
    page.on("websocket", lambda ws: probe.sockets.append(ws.url))
    page.goto(url)
    return context, page, probe


def wait_until(fn, timeout_s: float = 5.0, step_s: float = 0.05):
    """fn() until truthy; its last value (falsy when it timed out)."""
    deadline = time.monotonic() + timeout_s
    v = fn()
    while not v and time.monotonic() < deadline:
        time.sleep(step_s)
        v = fn()
    return v


def login(page, token: str, role: str = "operator") -> None:
    page.get_by_test_id("login-token").fill(token)
    page.get_by_test_id("login-submit").click()
    page.wait_for_function(
        "(role) => document.querySelector('[data-testid=login-state]').dataset.role === role",
        arg=role, timeout=20000)
