"""Shared by scripts/screenshots.py and scripts/bench_browser.py: run an ``lru console`` on
127.0.0.1 in a subprocess (its own state folder) and open its page in Debian's chromium.

Not a test fixture (tests/browser has its own harness); a tool the two scripts share.
"""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import time
import urllib.request
from contextlib import contextmanager
from pathlib import Path

CHROMIUM = "/usr/bin/chromium"
CHROMIUM_ARGS = [
    "--headless=new", "--no-sandbox",
    "--use-gl=angle", "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
    # Only WebGL goes through SwiftShader: compositing and 2-D canvases (the strip charts)
    # through its software GL cost ~10x per frame (p50 150 ms instead of 17 ms here).
    "--disable-gpu-compositing", "--disable-accelerated-2d-canvas",
    "--disable-background-networking", "--disable-component-update", "--disable-sync",
    "--no-first-run", "--disable-extensions", "--mute-audio",
]
LRU = Path(sys.executable).with_name("lru")


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _get(url: str) -> dict:
    with urllib.request.urlopen(url, timeout=2.0) as r:  # noqa: S310 - 127.0.0.1 only
        return json.loads(r.read())


@contextmanager
def console_process(workdir: Path, source: list[str], *, timeout_s: float = 180.0):
    """Yields ``(base URL, operator token)`` once the real-time link is attached and poses
    flow."""
    workdir.mkdir(parents=True, exist_ok=True)
    token = make_token(workdir / "state")
    port = _free_port()
    cfg = workdir / "console.toml"
    cfg.write_text(
        "[console]\n"
        f'state_dir = "{workdir / "state"}"\n'
        f'recordings_dir = "{workdir / "recordings"}"\n'
        "min_free_gb = 0.0\n"
        "[console.scene]\nport = 0\nrate_hz = 5.0\n"
    )
    log = (workdir / "console.log").open("ab")
    proc = subprocess.Popen(
        [str(LRU), "console", "--config", str(cfg), *source, "--host", "127.0.0.1",
         "--port", str(port)],
        cwd=workdir, stdout=log, stderr=subprocess.STDOUT, start_new_session=True,
    )
    url = f"http://127.0.0.1:{port}"
    try:
        deadline = time.monotonic() + timeout_s
        while True:
            if proc.poll() is not None:
                raise RuntimeError(f"console exited; see {workdir / 'console.log'}")
            try:
                st = _get(f"{url}/api/v1/status")
                if st.get("link") == "ATTACHED" and st.get("status"):
                    _get(f"{url}/api/v1/pose")
                    break
            except OSError:
                pass
            if time.monotonic() > deadline:
                raise RuntimeError(f"console not live in {timeout_s} s")
            time.sleep(0.3)
        yield url, token
    finally:
        if proc.poll() is None:
            proc.send_signal(signal.SIGTERM)  # its lifespan stops the real-time process
            try:
                proc.wait(timeout=20)
            except subprocess.TimeoutExpired:
                os.killpg(proc.pid, signal.SIGKILL)
        log.close()


def make_token(state_dir: Path, name: str = "screenshots", role: str = "operator") -> str:
    from backend.core.auth import create_token
    from backend.core.state_store import StateStore

    store = StateStore(state_dir)
    try:
        return create_token(store, name, role)
    finally:
        store.close()
