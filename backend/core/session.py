"""ConsoleSession: the one object the web layer talks to for everything real-time.

It starts (or re-attaches to) the real-time process through the
:class:`~backend.core.supervisor.Supervisor`, keeps the latest output, status and scene
frame from the channel, hands every frame to listeners, and sends commands, each answered
by the real-time process's acknowledgement. Nothing here is on the real-time path: the web
process may be slow, stopped or killed and the telegrams go on.

The real-time process gets exactly this session's configuration: it is written to
``state_dir/realtime.toml`` (the validated config, as TOML) and passed with ``--config``.
"""

from __future__ import annotations

import asyncio
import itertools
import logging
import os
import sys
import threading
import time
from collections import deque
from collections.abc import Callable
from concurrent.futures import Future
from concurrent.futures import TimeoutError as FutureTimeout
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

from lru_core.config import LruConfig, config_to_toml
from lru_core.telegrams import json_state

from .channel import running_loop
from .output_frame import pose_from_body, state_from_body
from .priority import renice_threads
from .realtime import SOCKET_NAME
from .scene_frame import SceneFrame, scene_from_raw
from .supervisor import Supervisor, default_env, realtime_alive

log = logging.getLogger(__name__)

Link = Literal["STARTING", "ATTACHED", "LOST"]
REPO_ROOT = Path(__file__).resolve().parents[2]
RECENT_EVENTS = 1000
"""Events kept for :meth:`ConsoleSession.recent_events`."""
STALE_AFTER_S = 2.0
"""An attached real-time process that sent no frame for this long (it sends status at
~5 Hz whatever its sensors do) is reported LOST until frames come again, s: it is alive but
hung, which the supervisor cannot repair by a restart."""


class CommandError(Exception):
    """A command the real-time process refused, or that was not acknowledged in time."""


@dataclass(frozen=True)
class SourceSpec:
    """Where the real-time process's samples come from.

    Args:
        kind: "simulate" (a scenario's emulated sensors), "replay" (a recording fed in real
            time) or "live" (the real sensors).
        scenario: The scenario name or path, for "simulate".
        recording: The recording, for "replay".
        speed: Replay speed, × real time.
        loop: Replay: start again at the end.
    """

    kind: Literal["simulate", "replay", "live"]
    scenario: str | None = None
    recording: Path | None = None
    speed: float = 1.0
    loop: bool = False

    def __post_init__(self) -> None:
        if self.kind == "simulate" and not self.scenario:
            raise ValueError("a simulate source needs a scenario")
        if self.kind == "replay" and self.recording is None:
            raise ValueError("a replay source needs a recording")
        if self.kind not in ("simulate", "replay", "live"):
            raise ValueError(f"source kind {self.kind!r} is not simulate, replay or live")
        if not 0.0 < self.speed <= 100.0:
            raise ValueError("replay speed must be in (0, 100]")

    def argv(self) -> list[str]:
        """The real-time process's source arguments."""
        if self.kind == "simulate":
            return ["--simulate", str(self.scenario)]
        if self.kind == "replay":
            return ["--replay", str(self.recording), "--speed", repr(float(self.speed))] + (
                ["--loop"] if self.loop else [])
        return ["--live"]


class ConsoleSession:
    """See the module docstring and CONTRACT §3.

    Args:
        config: The validated configuration (``console.state_dir`` is where the socket,
            the lock and the log go unless ``state_dir`` says otherwise).
        source: Where the samples come from.
        config_path: The file ``config`` was read from, if any (shown in the hello; the
            real-time process gets ``config`` itself).
        state_dir: Overrides ``config.console.state_dir``.
        python: The interpreter of the real-time process.
        extra_args: Appended to its command line (e.g. ``["--seed", "3"]``).
        loop: The web process's event loop: the channel is read there, so listeners are
            called on its thread and must not block (see :class:`.channel.ChannelClient`);
            :meth:`command` then refuses to run on it. None: a reader thread.
    """

    def __init__(
        self,
        config: LruConfig,
        *,
        source: SourceSpec,
        config_path: str | None = None,
        state_dir: str | Path | None = None,
        python: str = sys.executable,
        extra_args: tuple[str, ...] = (),
        loop: asyncio.AbstractEventLoop | None = None,
    ) -> None:
        self.config = config
        self.source = source
        self.config_path = config_path
        self.state_dir = Path(state_dir if state_dir is not None else config.console.state_dir)
        self.python = python
        self.extra_args = tuple(extra_args)
        self.loop = loop
        self._link: Link = "STARTING"
        self._lock = threading.Lock()
        self._state: dict[str, Any] | None = None
        self._status: dict[str, Any] | None = None
        self._scene: SceneFrame | None = None
        self._hello: dict[str, Any] | None = None
        self._events: deque[dict[str, Any]] = deque(maxlen=RECENT_EVENTS)
        self._listeners: list[Callable[[str, Any], None]] = []
        self._pending: dict[int, Future] = {}
        self._ids = itertools.count(1)
        self._attached = threading.Event()
        self._link_lost_t: float | None = None
        self._last_frame_t = 0.0
        self._stale = False
        self._watchdog_stop = threading.Event()
        self.supervisor: Supervisor | None = None
        self.web_priority: dict[str, Any] | None = None
        """What lowering this process's priority did (None: not needed, or not yet)."""
        self._raw_scene: Any = None
        self.scenes_skipped = 0
        """Raw scenes replaced by a newer one before they were built."""
        self._scene_thread: threading.Thread | None = None
        self._scene_wake = threading.Event()

    # -- lifecycle ----------------------------------------------------------------------------
    @property
    def socket_path(self) -> Path:
        return self.state_dir / SOCKET_NAME

    def realtime_argv(self) -> list[str]:
        config_file = self.state_dir / "realtime.toml"
        return [self.python, "-m", "backend.core.realtime", "--state-dir", str(self.state_dir),
                "--config", str(config_file), *self.source.argv(), *self.extra_args]

    def start(self) -> None:
        """Attach to the live real-time process of ``state_dir``, or spawn one (returns at
        once; :attr:`link` says when it is attached, :meth:`wait_attached` waits)."""
        if self.supervisor is not None:
            return
        self.state_dir.mkdir(parents=True, exist_ok=True)
        if not realtime_alive(self.state_dir):
            # Only a process we start reads it: one already running keeps its own config.
            (self.state_dir / "realtime.toml").write_text(config_to_toml(self.config),
                                                         encoding="utf-8")
        env = default_env()
        # The same working directory as this process, so relative paths in the config and
        # in commands mean the same file on both sides; the repo on the path for `-m`.
        env["PYTHONPATH"] = os.pathsep.join(
            p for p in (str(REPO_ROOT), env.get("PYTHONPATH", "")) if p)
        self.supervisor = Supervisor(
            self.realtime_argv(), self.state_dir, on_frame=self._on_frame,
            on_link=self._on_link, env=env, loop=self.loop,
        )
        self.supervisor.start()
        self._watchdog_stop.clear()
        threading.Thread(target=self._watchdog, name="console-watchdog", daemon=True).start()

    def wait_attached(self, timeout_s: float = 60.0) -> bool:
        """Until the link is ATTACHED (True) or ``timeout_s`` passed (False)."""
        return self._attached.wait(timeout_s)

    def stop(self, *, stop_realtime: bool = True) -> None:
        """Detach; with ``stop_realtime`` also stop the real-time process (it finishes its
        recording and stops the sensors), else leave it running for the next console."""
        sup = self.supervisor
        if sup is None:
            return
        if stop_realtime and self._link == "ATTACHED":
            try:
                self.command("shutdown", timeout_s=5.0)
            except CommandError as err:
                log.warning("the real-time process did not take the shutdown: %s", err)
        self._watchdog_stop.set()
        sup.stop()
        if stop_realtime:
            pid = self._hello.get("rt_pid") if self._hello else None
            if not sup.wait_process_exit(15.0, pid) and sup.process is not None:
                sup.process.terminate()
                sup.wait_process_exit(5.0, pid)
        self._fail_pending("the console session stopped")
        self.supervisor = None
        self._on_link("LOST")

    # -- what the web layer reads -------------------------------------------------------------
    @property
    def link(self) -> Link:
        return self._link

    def latest_state(self) -> dict[str, Any] | None:
        """The last output as the JSON telegram's dict (``lru.state`` v1)."""
        return self._state

    def latest_scene(self) -> SceneFrame | None:
        return self._scene

    def hello(self) -> dict[str, Any] | None:
        """What the real-time process said when the link came up (pid, source, start)."""
        return self._hello

    def status(self) -> dict[str, Any]:
        """The real-time status (CONTRACT §3) with ``link``, ``restarts`` and ``rt_pid``;
        while not attached only those and ``status`` "LOST"/"STARTING" are certain."""
        with self._lock:
            status = dict(self._status) if self._status is not None else {}
        sup = self.supervisor
        link = self._link
        status["link"] = link
        status["restarts"] = sup.restarts if sup is not None else 0
        if self._hello is not None:
            status["rt_pid"] = self._hello.get("rt_pid")
        status.setdefault("rt_pid", None)
        if link != "ATTACHED":
            if sup is not None and sup.last_exit_code not in (None, 0):
                status["rt_error"] = (f"the real-time process exited with code "
                                      f"{sup.last_exit_code}: "
                                      + " | ".join(sup.last_log_lines(1)))
            status["status"] = "LOST" if link == "LOST" else "INITIALISING"
            status["output_enabled"] = False if link == "LOST" else status.get(
                "output_enabled", False)
        status.setdefault("source", self.source.kind)
        realtime = (status.get("priority") or {}).get("realtime")
        if realtime is None and self._hello is not None:
            realtime = self._hello.get("priority")
        status["priority"] = {"realtime": realtime, "web": self.web_priority}
        return status

    def recent_events(self) -> list[dict[str, Any]]:
        """The last :data:`RECENT_EVENTS` events seen on the channel, oldest first."""
        with self._lock:
            return list(self._events)

    def add_listener(self, fn: Callable[[str, Any], None]) -> Callable[[], None]:
        """``fn(kind, payload)`` on the thread that reads the channel (the event loop's,
        given ``loop``) for "output" (the ``lru.state`` dict), "status" and "event", on
        the scene thread for "scene" (a :class:`SceneFrame`), and "link" with the new
        link; must not block. Returns the unsubscribe function."""
        with self._lock:
            self._listeners.append(fn)

        def remove() -> None:
            with self._lock:
                if fn in self._listeners:
                    self._listeners.remove(fn)

        return remove

    # -- commands -----------------------------------------------------------------------------
    def command(self, name: str, /, timeout_s: float = 2.0, **args: Any) -> dict[str, Any]:
        """Send a command and wait for its acknowledgement (see CONTRACT §3 for the names
        and arguments); raises :class:`CommandError` on refusal, timeout or a lost link."""
        if self.loop is not None and running_loop() is self.loop:
            # Its acknowledgement is read on this very loop: waiting here would hang.
            raise CommandError(f"{name}: commands are sent from a worker thread, not the "
                               "event loop that reads the channel")
        sup = self.supervisor
        client = sup.client if sup is not None else None
        if client is None or self._link != "ATTACHED":
            raise CommandError(f"the real-time process is not attached (link {self._link})")
        command_id = next(self._ids)
        future: Future = Future()
        with self._lock:
            self._pending[command_id] = future
        try:
            client.send("command", {"id": command_id, "name": name, "args": args})
            body = future.result(timeout_s)
        except FutureTimeout:
            raise CommandError(f"{name}: no acknowledgement within {timeout_s:g} s") from None
        except OSError as err:
            raise CommandError(f"{name}: the channel failed: {err}") from None
        finally:
            with self._lock:
                self._pending.pop(command_id, None)
        if not body.get("ok"):
            raise CommandError(str(body.get("error") or f"{name} was refused"))
        result = body.get("result")
        return result if isinstance(result, dict) else {"result": result}

    # -- channel callbacks --------------------------------------------------------------------
    def _watchdog(self) -> None:
        while not self._watchdog_stop.wait(0.1):
            if (self._link == "ATTACHED"
                    and time.monotonic() - self._last_frame_t > STALE_AFTER_S):
                self._stale = True
                log.warning("no frame from the real-time process for %.1f s", STALE_AFTER_S)
                self._on_link("LOST")

    def _on_link(self, link: Link) -> None:
        if link == "ATTACHED":
            self._last_frame_t = time.monotonic()
        if link != "LOST":
            self._stale = False
        self._link = link
        if link == "ATTACHED":
            self._attached.set()
        else:
            self._attached.clear()
            self._link_lost_t = time.monotonic()
            self._fail_pending(f"link {link}")
        self._notify("link", link)

    def _on_frame(self, kind: str, body: Any) -> None:
        self._last_frame_t = time.monotonic()
        if self._stale and kind != "hello":
            self._stale = False
            self._on_link("ATTACHED")  # a hung real-time process came back
        if kind == "output":
            try:
                body = state_from_body(body)
            except (KeyError, TypeError, ValueError) as err:
                log.warning("bad output frame: %s", err)
                return
            self._state = body
        elif kind == "status":
            with self._lock:
                self._status = body
        elif kind == "scene":
            self._build_scene_later(body)
            return
        elif kind == "event":
            with self._lock:
                self._events.append(body)
        elif kind == "ack":
            with self._lock:
                future = self._pending.get(body.get("id"))
            if future is not None and not future.done():
                future.set_result(body)
            return
        elif kind == "hello":
            self._hello = body
            self._lower_web_priority(body.get("priority"))
            return
        else:
            return
        self._notify(kind, body)

    def _build_scene_later(self, raw: Any) -> None:
        """Raw scenes are placed in L on a thread of their own (a millisecond or so of
        numpy), not on the channel thread the outputs come by; latest only: one that
        arrives while the previous is being built replaces the one waiting."""
        with self._lock:
            waiting, self._raw_scene = self._raw_scene, raw
            if self._scene_thread is None or not self._scene_thread.is_alive():
                self._scene_thread = threading.Thread(target=self._scene_loop,
                                                      name="console-scene", daemon=True)
                self._scene_thread.start()
        if waiting is not None:
            self.scenes_skipped += 1
        self._scene_wake.set()

    def _scene_loop(self) -> None:
        lowered = self.web_priority
        if lowered and lowered.get("applied"):
            # Perhaps started from a spared channel thread: web work, lowered like the rest.
            renice_threads(lowered["requested"], only=threading.get_native_id())
        while not self._watchdog_stop.is_set():
            if not self._scene_wake.wait(1.0):
                continue
            self._scene_wake.clear()
            with self._lock:
                raw, self._raw_scene = self._raw_scene, None
            if raw is None:
                continue
            try:
                pose = pose_from_body(raw)
                raw["pose"] = pose
                raw["state"] = json_state(pose, int(raw["seq"]),
                                          output_enabled=bool(raw["valid"]))
                frame = scene_from_raw(raw)
            except Exception as err:  # noqa: BLE001 - a bad frame must not end the thread
                log.warning("bad scene frame: %s: %s", type(err).__name__, err)
                continue
            self._scene = frame
            self._notify("scene", frame)

    def _lower_web_priority(self, realtime: dict[str, Any] | None) -> None:
        """If the real-time process could not raise its priority, lower ours (once; see
        :mod:`.priority`), sparing the supervisor's thread, so that a real-time process
        spawned later starts at the default niceness, and a channel reader thread of its
        own. The event loop, when it reads the channel, is lowered like the rest: it also
        serves REST, and the real-time process comes first."""
        fallback = self.config.console.web_nice_fallback
        if (self.web_priority is not None or fallback is None or not realtime
                or realtime.get("requested") is None or realtime.get("applied")):
            return
        sup = self.supervisor
        spare = {threading.get_native_id()} if self.loop is None else set()
        if sup is not None and sup.native_id is not None:
            spare.add(sup.native_id)
        self.web_priority = renice_threads(fallback, exclude=spare).as_dict()
        log.warning("the real-time process runs at the default priority (%s); the web "
                    "process lowered its own: %s", realtime.get("detail"),
                    self.web_priority["detail"])

    def _notify(self, kind: str, payload: Any) -> None:
        with self._lock:
            listeners = list(self._listeners)
        for fn in listeners:
            try:
                fn(kind, payload)
            except Exception:  # noqa: BLE001 - one bad listener must not starve the others
                log.exception("console listener failed on %s", kind)

    def _fail_pending(self, reason: str) -> None:
        with self._lock:
            pending = list(self._pending.values())
        for future in pending:
            if not future.done():
                future.set_result({"ok": False, "error": reason})
