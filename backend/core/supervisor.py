"""Keeps one real-time process alive and the console attached to it.

The :class:`Supervisor` thread loops over three states:

* **attached** — connected to ``DIR/realtime.sock``; the channel's reader thread sees the
  connection end the moment the real-time process dies (the kernel closes its sockets), and
  the supervisor reports the link LOST at once;
* **looking** — no connection: if a real-time process is alive (it holds
  ``DIR/realtime.lock``; it may still be warming up) keep trying to connect; if none is,
  spawn one, with back-off after failures (``backoff_min_s`` doubling up to
  ``backoff_max_s``, reset once a process stayed attached for ``healthy_after_s``);
* **stopped** — :meth:`stop` was called.

A spawned process runs in a session of its own (``start_new_session``), with its output in
``DIR/realtime.log``: it survives the web process's SIGKILL, and a console started later
re-attaches to it instead of starting a second one (the lock makes a second one refuse).
"""

from __future__ import annotations

import asyncio
import fcntl
import logging
import os
import subprocess
import threading
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from .channel import ChannelClient
from .realtime import LOCK_NAME, LOG_NAME, SOCKET_NAME

log = logging.getLogger(__name__)

_RETRY_S = 0.05
"""Pause between connection attempts while a real-time process warms up, s."""


def realtime_alive(state_dir: Path) -> bool:
    """Whether a real-time process holds the folder's lock."""
    path = Path(state_dir) / LOCK_NAME
    if not path.exists():
        return False
    with open(path, "a+") as fh:
        try:
            fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            return True
        fcntl.flock(fh, fcntl.LOCK_UN)
        return False


class Supervisor:
    """See the module docstring.

    Args:
        argv: The real-time process's command line (``[python, -m, backend.core.realtime,
            --state-dir, DIR, ...]``).
        state_dir: Its state folder (socket, lock, log).
        on_frame: ``fn(kind, body)`` for every channel frame (channel reader thread, or the
            event loop's: see ``loop``).
        on_link: ``fn(link)`` with "STARTING", "ATTACHED" or "LOST" on every change.
        env: Environment of the spawned process (default: this one's).
        loop: Read the channel on this event loop (see :class:`ChannelClient`); frames
            and the "ATTACHED" that a hello brings then arrive on its thread.
    """

    def __init__(
        self,
        argv: Sequence[str],
        state_dir: str | Path,
        *,
        on_frame: Callable[[str, Any], None],
        on_link: Callable[[str], None],
        backoff_min_s: float = 0.5,
        backoff_max_s: float = 10.0,
        healthy_after_s: float = 10.0,
        env: dict[str, str] | None = None,
        cwd: str | Path | None = None,
        loop: asyncio.AbstractEventLoop | None = None,
    ) -> None:
        self.argv = list(argv)
        self.state_dir = Path(state_dir)
        self.socket_path = self.state_dir / SOCKET_NAME
        self.on_frame = on_frame
        self.on_link = on_link
        self.backoff_min_s = backoff_min_s
        self.backoff_max_s = backoff_max_s
        self.healthy_after_s = healthy_after_s
        self.env = env
        self.cwd = cwd
        self.loop = loop
        self.process: subprocess.Popen | None = None
        """The real-time process this supervisor spawned last (None if it attached to one
        started by someone else)."""
        self.spawns = 0
        """Real-time processes this supervisor started."""
        self.restarts = 0
        """Real-time processes started to replace one that ended: every spawn after this
        supervisor had a process, whether it spawned that one or attached to it (a console
        re-attached after its own restart, then the real-time process died: 1)."""
        self.attaches = 0
        """Connections that came up (each new real-time process, each re-attach)."""
        self.last_exit_code: int | None = None
        """Exit code of the last real-time process we spawned that ended (None: none did)."""
        self.client: ChannelClient | None = None
        self._closed = threading.Event()
        self._stop = threading.Event()
        self._wake = threading.Event()
        self._failures = 0
        self._thread = threading.Thread(target=self._run, name="rt-supervisor", daemon=True)

    def start(self) -> None:
        self.state_dir.mkdir(parents=True, exist_ok=True)
        self._thread.start()

    def stop(self) -> None:
        """Stop supervising (the real-time process keeps running: see ConsoleSession.stop)."""
        self._stop.set()
        self._wake.set()
        client = self.client
        if client is not None:
            client.close()
        if self._thread.is_alive() and self._thread is not threading.current_thread():
            self._thread.join(5.0)

    def wait_process_exit(self, timeout_s: float, pid: int | None = None) -> bool:
        """Until the real-time process has exited (our child: reaped; else ``pid``, the one
        we attached to, is gone) and no process holds the lock, or ``timeout_s``; True if
        it did."""
        deadline = time.monotonic() + timeout_s
        ours = self.process is not None and (pid is None or pid == self.process.pid)
        if ours:
            try:
                self.process.wait(max(0.0, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                return False
        while time.monotonic() < deadline:
            if not realtime_alive(self.state_dir) and (ours or pid is None or not _exists(pid)):
                return True
            time.sleep(0.05)
        return False

    # -- the loop -----------------------------------------------------------------------------
    def _run(self) -> None:
        next_spawn = 0.0
        while not self._stop.is_set():
            client = self._try_connect()
            if client is not None:
                attached_at = time.monotonic()
                self._closed.wait()  # until the connection ends
                if self._stop.is_set():
                    return
                self.on_link("LOST")
                if time.monotonic() - attached_at >= self.healthy_after_s:
                    self._failures = 0
                continue
            if self._child_alive() or realtime_alive(self.state_dir):
                self._stop.wait(_RETRY_S)  # starting up: its socket comes after the warm-up
                continue
            now = time.monotonic()
            if now < next_spawn:
                self._stop.wait(min(next_spawn - now, 0.1))
                continue
            self._spawn()
            delay = min(self.backoff_max_s, self.backoff_min_s * 2 ** self._failures)
            self._failures += 1
            next_spawn = time.monotonic() + delay

    def _child_alive(self) -> bool:
        if self.process is None:
            return False
        code = self.process.poll()
        if code is None:
            return True
        self.last_exit_code = code
        return False

    def last_log_lines(self, n: int = 3) -> list[str]:
        """The end of ``DIR/realtime.log`` (why a real-time process would not start)."""
        try:
            with open(self.state_dir / LOG_NAME, "rb") as fh:
                fh.seek(0, os.SEEK_END)
                fh.seek(max(0, fh.tell() - 4096))
                lines = fh.read().decode("utf-8", "replace").splitlines()
        except OSError:
            return []
        return [line for line in lines if line.strip()][-n:]

    def _try_connect(self) -> ChannelClient | None:
        if not self.socket_path.exists():
            return None
        self._closed.clear()
        try:
            client = ChannelClient(self.socket_path, on_frame=self._frame,
                                   on_close=self._closed.set, connect_timeout_s=0.5,
                                   loop=self.loop)
        except OSError:
            return None
        self.client = client
        return client

    def _frame(self, kind: str, body: Any) -> None:
        if kind == "hello":
            self.attaches += 1
            self.on_frame(kind, body)
            self.on_link("ATTACHED")
            return
        self.on_frame(kind, body)

    def _spawn(self) -> None:
        log_path = self.state_dir / LOG_NAME
        with open(log_path, "ab") as log_file:
            stamp = time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())
            log_file.write(f"--- {stamp} starting: {' '.join(self.argv)}\n".encode())
            log_file.flush()
            self.process = subprocess.Popen(
                self.argv, stdin=subprocess.DEVNULL, stdout=log_file, stderr=subprocess.STDOUT,
                start_new_session=True, close_fds=True, env=self.env,
                cwd=None if self.cwd is None else str(self.cwd),
            )
        if self.spawns or self.attaches:
            self.restarts += 1
        self.spawns += 1
        log.info("started the real-time process (pid %d): %s", self.process.pid,
                 " ".join(self.argv))

    @property
    def native_id(self) -> int | None:
        """The supervisor thread's native id (the thread that spawns real-time processes)."""
        return self._thread.native_id

    @property
    def pid(self) -> int | None:
        return None if self.process is None else self.process.pid


def _exists(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def default_env() -> dict[str, str]:
    """This process's environment (the real-time process imports the same packages)."""
    return dict(os.environ)
