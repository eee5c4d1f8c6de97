"""The console's real-time process: the live path in a process of its own, serving the channel.

    python -m backend.core.realtime --state-dir DIR [--config FILE]
        (--simulate SCENARIO | --replay REC [--speed X] [--loop] | --live)

It runs a :class:`~lru_core.live.session.LiveSession` (sensors → pipeline → telegrams →
recorder, exactly what ``lru run`` runs) with the output gate of ``console.output``, and
serves :mod:`.channel` on ``DIR/realtime.sock`` (0600). ``DIR/realtime.lock`` is held
(flock) for the process's lifetime: a second real-time process on the same folder refuses
to start, and a console knows from it whether one is alive. Spawned by the
:class:`~backend.core.supervisor.Supervisor` in a session of its own, it outlives the web
process; its output goes to ``DIR/realtime.log``.

Why the telegrams never wait for the console. The pipeline and output threads only append
to a bounded queue (:class:`Publisher`, one C-level put) and, after each scan, swap a
reference into a per-scanner slot. The publisher thread does the rest, and as little of it
as it can, since every bit of interpreter work here is taken from the pipeline thread under
the GIL: latency statistics, the status (~5 Hz), each output as 49 raw floats
(:mod:`.output_frame`: no ``lru.state`` dict, no JSON) and, at ``console.scene.rate_hz``,
the raw scene (:func:`~.scene_frame.raw_scanner_body`: the console places the points in
L); with no console attached it builds no frame at all. Each console then has its own
sender thread and bounded queue (:class:`~backend.core.channel.ChannelServer`). The
process also runs ahead of the web process on the CPU (``console.realtime_nice`` and,
when configured, live or simulated, ``SCHED_FIFO``: :mod:`.priority`). A slow or dead
console loses frames; the live path never notices. Commands run on one command thread,
each answered by an ``ack``; what they do to the pipeline runs on the pipeline thread
between samples (:class:`~lru_core.live.control.LiveControl`). So does the status
snapshot, 5 times a second (tens of µs): the runner's rates and latency windows are the
pipeline thread's own.
"""

from __future__ import annotations

import argparse
import fcntl
import logging
import math
import os
import queue
import shutil
import signal
import sys
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

from lru_core.live.control import CommandRefused
from lru_core.live.events import LiveEvent, utc_now
from lru_core.live.status import LatencyStats, RateMeter

from .channel import PROTOCOL_VERSION, ChannelServer, encode_frame
from .output_frame import output_body
from .priority import fifo_threads, renice_threads
from .scene_frame import raw_scanner_body

log = logging.getLogger("backend.core.realtime")

SOCKET_NAME = "realtime.sock"
LOCK_NAME = "realtime.lock"
LOG_NAME = "realtime.log"
STATUS_PERIOD_S = 0.2
"""Status frames every 0.2 s (~5 Hz)."""
OUTPUT_BACKLOG = 2048
"""Outputs waiting for the publisher before new ones are dropped (~20 s at 100 Hz)."""
EXIT_ALREADY_RUNNING = 3
_ASK = object()


def _finite_or_none(value: float | None) -> float | None:
    if value is None:
        return None
    v = float(value)
    return v if math.isfinite(v) else None


class _ScanSlot:
    """The latest scan of one scanner as the scene needs it (written by the pipeline thread,
    read by the publisher: one reference swap, no lock)."""

    __slots__ = ("arrival", "result", "pose", "map_kinds", "map_geometry", "seq")

    def __init__(self, arrival: Any, result: Any, pose: Any, map_arrays: Any, seq: int) -> None:
        self.arrival, self.result, self.pose, self.seq = arrival, result, pose, seq
        self.map_kinds, self.map_geometry = map_arrays


class Publisher:
    """Everything between the live path and the channel (see the module docstring)."""

    def __init__(self, session: Any, server_factory: Any, *, scene_rate_hz: float,
                 min_free_gb: float = 0.0, priority: dict[str, Any] | None = None) -> None:
        self.session = session
        self.priority = priority
        """What :func:`~backend.core.priority.renice_threads` did (hello and status)."""
        self.scene_period_s = 1.0 / scene_rate_hz
        self.min_free_gb = min_free_gb
        self._outputs: queue.SimpleQueue[tuple] = queue.SimpleQueue()
        self.outputs_dropped = 0
        self._seq = 0
        self._slots: dict[str, _ScanSlot] = {}
        self._slot_seq = 0
        self._next_map_copy: dict[str, float] = {}
        self._stop = threading.Event()
        self._latency: dict[str, LatencyStats] = {}
        self._out_rate = RateMeter()
        self.outputs_published = 0
        self.started_utc = utc_now()
        self._started = time.monotonic()
        self._commands = ThreadPoolExecutor(max_workers=1, thread_name_prefix="rt-command")
        self._scene_sent_seq: dict[str, int] = {}
        self._boxes_dumped: dict[str, tuple[Any, list[dict[str, Any]]]] = {}
        self.server: ChannelServer = server_factory(self._on_command, self._hello)
        self._thread = threading.Thread(target=self._run, name="rt-publisher", daemon=True)

    def start(self) -> None:
        self.session.events.add_listener(self._on_event)
        self._thread.start()

    def close(self) -> None:
        self._stop.set()
        self._thread.join(2.0)
        self._commands.shutdown(wait=False, cancel_futures=True)
        self.server.close()

    # -- live path side (keep these to a few attribute reads and one put) ---------------------
    def on_output(self, arrival: Any, pose: Any) -> None:
        """After a pose's telegrams left (output or pipeline thread, under the send lock)."""
        if self._outputs.qsize() >= OUTPUT_BACKLOG:
            self.outputs_dropped += 1
            return
        sender = self.session.sender
        if sender is not None and sender.last_seq is not None:
            seq, valid = sender.last_seq, sender.last_valid
        else:
            gate = self.session.gate
            seq, valid = None, gate is None or gate.enabled
        self._outputs.put(("output", pose, arrival, time.monotonic(), seq, valid))

    def on_scan(self, arrival: Any, result: Any, pose: Any) -> None:
        """After each scan's step (pipeline thread)."""
        name = arrival.sample.scanner
        now = arrival.arrival_t
        old = self._slots.get(name)
        map_arrays: Any = (None, None) if old is None else (old.map_kinds, old.map_geometry)
        if now >= self._next_map_copy.get(name, 0.0):
            # The map is the pipeline's mutable state: copy it here, at the scene rate.
            matcher = self.session.runner.pipeline.matchers.get(name)
            if matcher is not None:
                kinds, geom = matcher.map.arrays()
                map_arrays = (kinds.copy(), geom.copy())
            self._next_map_copy[name] = now + self.scene_period_s
        self._slot_seq += 1
        self._slots[name] = _ScanSlot(arrival, result, pose, map_arrays, self._slot_seq)

    # -- publisher thread ---------------------------------------------------------------------
    def _run(self) -> None:
        next_status = time.monotonic()
        next_scene = time.monotonic() + self.scene_period_s
        while not self._stop.is_set():
            now = time.monotonic()
            if now >= next_status:
                self._safe(self._request_status)
                next_status = max(next_status + STATUS_PERIOD_S, now)
            if now >= next_scene:
                self._safe(self._publish_scene)
                next_scene = max(next_scene + self.scene_period_s, now)
            try:
                item = self._outputs.get(timeout=max(1e-3, min(next_status, next_scene) - now))
            except queue.Empty:
                continue
            self._safe(self._publish_item, item)
            while True:  # a backlog goes out in one go
                try:
                    item = self._outputs.get_nowait()
                except queue.Empty:
                    break
                self._safe(self._publish_item, item)

    def _safe(self, fn: Any, *args: Any) -> None:
        try:
            fn(*args)
        except Exception:  # noqa: BLE001 - the publisher must outlive any one bad frame
            log.exception("publisher: %s failed", getattr(fn, "__name__", fn))

    def _next_seq(self, seq: int | None) -> int:
        if seq is None:  # no telegram target: the console numbers the outputs itself
            seq = self._seq
        self._seq = seq + 1
        return seq

    def _publish_item(self, item: tuple) -> None:
        if item[0] == "event":
            self.server.broadcast(encode_frame("event", item[1].as_dict()))
        elif item[0] == "status":
            future = item[1]
            snap = None if future.cancelled() or future.exception() else future.result()
            self._publish_status(snap)
        else:
            self._publish_output(*item[1:])

    def _request_status(self) -> None:
        # The snapshot is taken on the pipeline thread between two samples; the publisher
        # does not wait for it (outputs keep flowing), the status goes out when it is there.
        runner = self.session.runner
        future = runner.submit(runner.snapshot)
        future.add_done_callback(lambda f: self._outputs.put(("status", f)))

    def _publish_output(self, pose: Any, arrival: Any, sent_t: float, seq: int | None,
                        valid: bool) -> None:
        sample = arrival.sample
        name = getattr(sample, "scanner", None) or getattr(sample, "imu", "?")
        stats = self._latency.get(name)
        if stats is None:
            stats = self._latency[name] = LatencyStats(2000)
        stats.add(sent_t - arrival.arrival_t)
        self._out_rate.tick(sent_t)
        self.outputs_published += 1
        if not self.server.clients:
            self._next_seq(seq)
            return  # nobody listens: no frame to build
        body = output_body(pose, seq=self._next_seq(seq), valid=valid,
                           t_arrival=arrival.arrival_t, t_sent=sent_t, trigger=name)
        self.server.broadcast(encode_frame("output", body))

    def _publish_scene(self) -> None:
        """The raw scene (see :mod:`.scene_frame`): the console places the points."""
        slots = dict(self._slots)
        if not slots or all(self._scene_sent_seq.get(n) == s.seq for n, s in slots.items()):
            return  # nothing new since the last frame
        if not self.server.clients:
            return
        session = self.session
        pipeline = session.runner.pipeline
        pcfg = session.config.pipeline.preprocess
        newest = max(slots.values(), key=lambda s: s.seq)
        if newest.pose is None:
            return
        scanners = {}
        for name, slot in slots.items():
            matcher = pipeline.matchers[name]
            scanners[name] = raw_scanner_body(
                slot.arrival.sample, slot.result, session.rig.scanners[name],
                self._box_dicts(name, pipeline.boxes(name)), projection=matcher.projection,
                map_kinds=slot.map_kinds, map_geometry=slot.map_geometry)
            self._scene_sent_seq[name] = slot.seq
        body = output_body(newest.pose, seq=self._seq, valid=bool(
            session.gate is None or session.gate.enabled), t_arrival=newest.arrival.arrival_t,
            t_sent=newest.arrival.arrival_t, trigger=newest.arrival.sample.scanner)
        body.update(scanners=scanners, min_range_m=pcfg.min_range_m,
                    max_range_m=pcfg.max_range_m)
        self.server.broadcast(encode_frame("scene", body))

    def _box_dicts(self, name: str, boxes: Any) -> list[dict[str, Any]]:
        # The pipeline swaps in a new tuple when the boxes change: dump each tuple once.
        cached = self._boxes_dumped.get(name)
        if cached is None or cached[0] is not boxes:
            cached = self._boxes_dumped[name] = (boxes, [b.model_dump(mode="json")
                                                          for b in boxes])
        return cached[1]

    def status(self, snap: Any = _ASK) -> dict[str, Any]:
        """The status dict (CONTRACT §3), without the console's ``link`` and ``restarts``;
        ``snap`` is the runner's snapshot (default: asked for, waiting up to 0.5 s)."""
        session = self.session
        runner = session.runner
        if snap is _ASK:
            try:
                snap = runner.submit(runner.snapshot).result(0.5)
            except Exception:  # noqa: BLE001 - a busy or stopping pipeline: what we have
                snap = None
        now = time.monotonic()
        health = {s.name: s.health() for s in session.sensors}
        down = set(snap.down) if snap is not None else set()
        sensors: dict[str, Any] = {}
        contamination: dict[str, Any] = {}
        for s in session.sensors:
            h = health[s.name]
            if snap is not None:
                rate = (snap.scan_rates_hz.get(s.name, 0.0) if h.kind == "scanner"
                        else snap.imu_rate_hz)
            else:
                rate = 0.0
            lat = self._latency.get(s.name)
            sensors[s.name] = {
                "kind": h.kind,
                "rate_hz": _finite_or_none(rate),
                "latency_p50_ms": _finite_or_none(lat.percentile_ms(50)) if lat else None,
                "latency_p99_ms": _finite_or_none(lat.percentile_ms(99)) if lat else None,
                "down": s.name in down,
                "connected": h.connected,
                "samples": h.samples,
                "bad_frames": h.bad_frames,
                "lost": h.lost,
                "reconnects": h.reconnects,
                "detail": h.detail,
            }
            client = getattr(s, "client", None)
            if h.kind == "scanner":
                level = None
                if client is not None:
                    try:
                        level = client.health().contamination_name()
                    except Exception:  # noqa: BLE001 - optional information
                        level = None
                contamination[s.name] = level
        points = {}
        for name, slot in dict(self._slots).items():
            if slot.result is not None:
                points[name] = {"kept": int(getattr(slot.result, "points_kept", 0)),
                                "dropped": int(getattr(slot.result, "points_dropped", 0))}
        control = session.control
        active = session.recorder.active
        gate = session.gate
        return {
            "status": snap.status if snap is not None else runner.live_status(),
            "sensors": sensors,
            "contamination": contamination,
            "reconnects": sum(h.reconnects for h in health.values() if h.kind == "scanner"),
            "bad_frames": sum(h.bad_frames for h in health.values()),
            "imu_dropped": sum(h.lost for h in health.values() if h.kind == "imu"),
            "output_enabled": bool(gate is None or gate.enabled),
            "recording": None if active is None else Path(active.path).stem,
            "recording_path": None if active is None else str(active.path),
            "recording_info": control.recording_info if control is not None else None,
            "source": session.source,
            "replay": session.replay.state() if session.replay is not None else None,
            "points": points,
            "rt_pid": os.getpid(),
            "uptime_s": now - self._started,
            "output_rate_hz": _finite_or_none(self._out_rate.rate_hz(now)),
            "outputs_published": self.outputs_published,
            "outputs_dropped": self.outputs_dropped,
            "latency_p50_ms": _finite_or_none(snap.latency_p50_ms) if snap else None,
            "latency_p99_ms": _finite_or_none(snap.latency_p99_ms) if snap else None,
            "channel_clients": self.server.clients,
            "channel_dropped": self.server.dropped(),
            "hub_discarded": session.hub.discarded,
            "priority": {"realtime": self.priority},
        }

    def _publish_status(self, snap: Any) -> None:
        status = self.status(snap)
        self._guard_disk(status)
        self.server.broadcast(encode_frame("status", status))

    def _guard_disk(self, status: dict[str, Any]) -> None:
        path = status.get("recording_path")
        if not path or self.min_free_gb <= 0:
            return
        try:
            free_gb = shutil.disk_usage(Path(path).parent).free / 1e9
        except OSError:
            return
        if free_gb < self.min_free_gb:
            self._commands.submit(self._stop_low_disk, free_gb)

    def _stop_low_disk(self, free_gb: float) -> None:
        try:
            self.session.control.stop_recording(
                actor="system", reason=f"low disk space: {free_gb:.2f} GB free, "
                f"limit {self.min_free_gb:g} GB")
        except CommandRefused:
            pass  # already stopped

    def _on_event(self, event: LiveEvent) -> None:
        # Gate events come from the pipeline thread: encode them on the publisher's.
        self._outputs.put(("event", event))

    # -- commands -----------------------------------------------------------------------------
    def _hello(self) -> dict[str, Any]:
        session = self.session
        return {
            "protocol": PROTOCOL_VERSION,
            "rt_pid": os.getpid(),
            "source": session.source,
            "scenario": None if session.simulate is None else str(session.simulate),
            "recording": None if session.replay_path is None else str(session.replay_path),
            "started_utc": self.started_utc,
            "scanners": list(session.rig.scanners),
            "priority": self.priority,
        }

    def _on_command(self, reply: Any, body: Any) -> None:
        if not isinstance(body, dict) or "id" not in body:
            return
        self._commands.submit(self._execute, reply, body)

    def _execute(self, reply: Any, body: dict[str, Any]) -> None:
        command_id = body.get("id")
        name = body.get("name")
        args = body.get("args") or {}
        try:
            if not isinstance(args, dict):
                raise CommandRefused("command args must be an object")
            result = self.dispatch(str(name), args)
            reply("ack", {"id": command_id, "ok": True, "result": result})
        except CommandRefused as err:
            reply("ack", {"id": command_id, "ok": False, "error": str(err)})
        except Exception as err:  # noqa: BLE001 - reported to the caller, the process lives
            log.exception("command %s failed", name)
            reply("ack", {"id": command_id, "ok": False,
                          "error": f"{name} failed: {type(err).__name__}: {err}"})

    def dispatch(self, name: str, args: dict[str, Any]) -> Any:
        control = self.session.control
        actor = args.get("actor")

        def arg(key: str, default: Any = None) -> Any:
            return args.get(key, default)

        if name == "output":
            if not isinstance(arg("enabled"), bool):
                raise CommandRefused("output needs enabled: true or false")
            return control.set_output(arg("enabled"), actor=actor)
        if name == "recording_start":
            if not isinstance(arg("path"), str) or not arg("path"):
                raise CommandRefused("recording_start needs a path")
            return control.start_recording(arg("path"), name=arg("name"), note=arg("note"),
                                           actor=actor)
        if name == "recording_stop":
            return control.stop_recording(actor=actor)
        if name == "event":
            return control.add_event(arg("kind"), arg("message"), actor=actor, data=arg("data"))
        if name == "boxes":
            if not isinstance(arg("scanner"), str) or not isinstance(arg("boxes"), list):
                raise CommandRefused("boxes needs scanner (str) and boxes (list)")
            return control.set_boxes(arg("scanner"), arg("boxes"), actor=actor)
        if name == "replay":
            return control.replay(str(arg("action")), t=arg("t"), speed=arg("speed"),
                                  actor=actor)
        if name == "reset_reference":
            return control.reset_reference(actor=actor)
        if name == "status":
            return self.status()
        if name == "shutdown":
            self.session.stop()
            return {"stopping": True}
        raise CommandRefused(f"unknown command {name!r}")


# -- the process --------------------------------------------------------------------------------


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m backend.core.realtime",
                                description="The LRU console's real-time process.")
    p.add_argument("--state-dir", required=True, help="folder of the socket, lock and log")
    p.add_argument("--config", help="TOML overriding the built-in defaults")
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument("--simulate", metavar="SCENARIO", help="emulated sensors of a scenario")
    src.add_argument("--replay", metavar="REC.sqlite", help="a recording fed in real time")
    src.add_argument("--live", action="store_true", help="the real sensors")
    p.add_argument("--speed", type=float, default=1.0, help="replay speed, × real time")
    p.add_argument("--loop", action="store_true", help="replay: start again at the end")
    p.add_argument("--seed", type=int, help="simulator seed (default: live.simulate.seed)")
    p.add_argument("--in-process", action="store_true",
                   help="with --simulate: the emulators in this process")
    return p


def _hold_lock(state_dir: Path) -> Any:
    """The lock file, held for the process's lifetime; None if another process holds it."""
    fh = open(state_dir / LOCK_NAME, "a+")  # noqa: SIM115 - held until exit
    try:
        fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        fh.close()
        return None
    fh.seek(0)
    fh.truncate()
    fh.write(f"{os.getpid()}\n")
    fh.flush()
    return fh


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    logging.basicConfig(level=logging.WARNING,
                        format="%(asctime)s %(levelname)s %(name)s: %(message)s")
    from lru_core.config import ConfigError, load_config
    from lru_core.live.emulated import EmulatorError
    from lru_core.live.gate import OutputGate
    from lru_core.live.session import LiveSession, LiveSetupError
    from lru_core.recording import RecordingError
    from lru_core.sim import ScenarioError

    state_dir = Path(args.state_dir)
    state_dir.mkdir(parents=True, exist_ok=True)
    lock = _hold_lock(state_dir)
    if lock is None:
        print(f"realtime: another real-time process holds {state_dir / LOCK_NAME}",
              file=sys.stderr)
        return EXIT_ALREADY_RUNNING
    try:
        config = load_config(args.config)
    except ConfigError as err:
        print(f"realtime: {err}", file=sys.stderr)
        return 2
    gate = OutputGate.from_config(config.console.output)
    holder: dict[str, Publisher] = {}
    session = LiveSession(
        config,
        simulate=args.simulate,
        replay=args.replay,
        replay_speed=args.speed,
        replay_loop=args.loop,
        seed=args.seed,
        in_process=args.in_process,
        keep_latencies=False,  # runs for days: percentiles over a window only
        gate=gate,
        on_output=lambda arrival, pose: holder["p"].on_output(arrival, pose),
        on_scan=lambda arrival, result, pose: holder["p"].on_scan(arrival, result, pose),
    )
    for sig in (signal.SIGTERM, signal.SIGINT):
        signal.signal(sig, lambda *_: session.stop())
    signal.signal(signal.SIGHUP, signal.SIG_IGN)
    try:
        with session:
            # All threads so far are the live path's (sensors, recorder); the pipeline
            # thread is this one, and the publisher's and channel's threads inherit it.
            priority = renice_threads(config.console.realtime_nice)
            # A replay is CPU-bound: never under SCHED_FIFO, over the web process.
            fifo = config.console.realtime_fifo_priority if args.replay is None else None
            priority = fifo_threads(fifo, priority)
            if ((config.console.realtime_nice is not None and not priority.applied)
                    or (fifo is not None and priority.fifo is None)):
                log.warning("real-time priority: %s", priority.detail)
            publisher = Publisher(
                session,
                lambda on_command, hello: ChannelServer(state_dir / SOCKET_NAME,
                                                        on_command=on_command, hello=hello),
                scene_rate_hz=config.console.scene.rate_hz,
                min_free_gb=config.console.min_free_gb,
                priority=priority.as_dict(),
            )
            holder["p"] = publisher
            publisher.start()
            try:
                session.run(None)
            finally:
                publisher.close()
    except (LiveSetupError, EmulatorError, RecordingError, ScenarioError, OSError) as err:
        print(f"realtime: cannot start: {err}", file=sys.stderr, flush=True)
        return 2
    except Exception as err:  # noqa: BLE001 - logged with the reason, the supervisor restarts
        log.exception("real-time process failed: %s", err)
        return 1
    finally:
        lock.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
