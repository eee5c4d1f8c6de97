"""WebSocket fan-out of ``/api/v1/stream``: one latest-only slot per client and channel.

The session calls :meth:`StreamHub.on_channel` for every output (100 Hz), status, scene
frame and event, on the event loop that sends the stream: the console's session reads the
channel there. Payloads from other threads (scene frames encoded by a worker, events) are
handed to the loop: a queue, and one ``call_soon_threadsafe`` per run of payloads it has not
taken yet (not per payload, not per client). On the loop each client's slot for that
channel is overwritten and the client's sender task woken. A client that reads slowly is
still awaiting its previous ``send`` when newer frames arrive; they replace each other in
its slot (counted as dropped), so it gets the latest frame next and never holds up anyone
else. The real-time process never sees any of it.

A frame is encoded to JSON once and the same text goes to every client: pose frames as they
arrive, scene frames (thousands of points) in a worker thread, off the event loop; other
frames by the first client that sends them.

Frames (``type``): ``lru.state`` (channel ``pose``, the JSON telegram's object plus
``output_enabled`` and ``t_arrival_monotonic``), ``lru.status`` (``status``),
``lru.scans`` (``scans``: points in L as integer millimetres, ``points_l_mm``, with their
class 0 dropped / 1 kept / 2 landmark inlier) and ``lru.detections`` (``detections``: line
segments and arcs in L, m, and the landmark map), both at the scene rate,
``lru.event`` (``events``) and ``lru.landing`` (``landing``: the landing assist's solution,
10 Hz, see :mod:`backend.api.routes.landing`).
"""

from __future__ import annotations

import asyncio
import logging
import threading
import time
from collections import deque
from concurrent.futures import ThreadPoolExecutor
from collections.abc import Callable
from typing import Any

import numpy as np
import orjson

from ..core.channel import running_loop

log = logging.getLogger(__name__)

CHANNELS = ("pose", "status", "scans", "detections", "events", "landing")
DEFAULT_CHANNELS = ("pose",)
_LATENCY_WINDOW = 20_000
BURST = 8
"""Frames of a queued channel an idle client may have waiting (see StreamClient)."""
_QUEUED = frozenset({"pose", "events"})
# Status and events first: small, and a slow client should still see them.
_SEND_ORDER = ("status", "events", "landing", "pose", "detections", "scans")


_ORJSON_OPTIONS = orjson.OPT_SERIALIZE_NUMPY | orjson.OPT_NON_STR_KEYS


def _json_default(value: Any) -> Any:
    if isinstance(value, np.ndarray):  # one orjson takes no view of: not contiguous, f16...
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    raise TypeError(f"{type(value).__name__} is not JSON serialisable")


class Frame:
    """One message for every subscribed client; encoded once, on first use."""

    __slots__ = ("channel", "payload", "t_arrival", "t_telegram", "_text")

    def __init__(self, channel: str, payload: dict[str, Any], t_arrival: float | None = None,
                 t_telegram: float | None = None):
        self.channel = channel
        self.payload = payload
        self.t_arrival = t_arrival
        self.t_telegram = t_telegram
        """When the real-time process sent this output's telegram (monotonic, s)."""
        self._text: str | None = None

    def text(self) -> str:
        """Compact JSON; non-finite floats become null, as in the JSON telegram. orjson:
        the stream encodes 100 poses a second and scene frames of thousands of integers
        while holding the GIL the sending loop needs; here a pose took 4.4 µs against
        ``json``'s 24 µs, and 1,600 scan points 0.09 ms against 1.35 ms."""
        if self._text is None:
            self._text = orjson.dumps(self.payload, default=_json_default,
                                      option=_ORJSON_OPTIONS).decode()
        return self._text


def _scans_frame(scene: Any) -> dict[str, Any]:
    # Millimetre integers: JSON of ints is ~6x faster to make than of rounded floats, and
    # a 1,600-point frame is 10 ms of float formatting on this machine.
    return {
        "type": "lru.scans", "t": scene.t,
        "scanners": {
            name: {"t": s.t,
                   "points_l_mm": np.rint(np.asarray(s.points_l) * 1000.0).astype(np.int32),
                   "point_class": s.point_class, "kept": s.kept, "dropped": s.dropped}
            for name, s in scene.scanners.items()
        },
    }


def _detections_frame(scene: Any) -> dict[str, Any]:
    return {
        "type": "lru.detections", "t": scene.t,
        "scanners": {name: {"t": s.t, "lines_l": s.lines_l, "arcs_l": s.arcs_l}
                     for name, s in scene.scanners.items()},
        "map_lines_l": scene.map_lines_l, "map_arcs_l": scene.map_arcs_l,
        "boxes": scene.boxes,
    }


class StreamClient:
    """One WebSocket: its channels, its decimation and its latest-only slots.

    While the client is in the middle of a ``send`` (it is slow, or its TCP window is full),
    a new frame replaces the one waiting in its slot: it gets the latest next, never a
    backlog. While it is idle, frames that arrive before its task runs (an IMU pose and a
    scan-updated pose a millisecond apart reach the event loop in one iteration) queue up to
    :data:`BURST`, so a client that keeps up gets every output and every event."""

    def __init__(self, hub: "StreamHub", channels: frozenset[str], rate_hz: float | None,
                 send: Callable[[str], Any]) -> None:
        self.hub = hub
        self.channels = channels
        self.min_interval_s = 1.0 / rate_hz if rate_hz else 0.0
        self._send = send
        self._slots: dict[str, deque[Frame]] = {c: deque() for c in _SEND_ORDER}
        self._wake = asyncio.Event()
        self._sending = False
        self._last_pose_t: float | None = None
        self.sent = 0
        self.dropped = 0

    def offer(self, frame: Frame) -> None:
        if frame.channel not in self.channels:
            return
        if frame.channel == "pose" and self.min_interval_s:
            t = frame.payload.get("t")
            # Decimate on the pose's own clock; 5 ms of slack keeps a 100 Hz stream asked
            # for at 50 Hz from skipping to 33 Hz on jitter.
            if (t is not None and self._last_pose_t is not None
                    and t - self._last_pose_t < self.min_interval_s - 0.005):
                return
            if t is not None:
                self._last_pose_t = t
        slot = self._slots[frame.channel]
        limit = BURST if frame.channel in _QUEUED and not self._sending else 1
        if len(slot) >= limit:
            slot.pop()
            self.dropped += 1
        slot.append(frame)
        self._wake.set()

    def _next(self) -> Frame | None:
        for channel in _SEND_ORDER:
            slot = self._slots[channel]
            if slot:
                return slot.popleft()
        return None

    async def run(self) -> None:
        """Send frames as they come until the socket fails."""
        while True:
            await self._wake.wait()
            self._wake.clear()
            while (frame := self._next()) is not None:
                self._sending = True
                try:
                    await self._send(frame.text())
                finally:
                    self._sending = False
                self.sent += 1
                if frame.t_arrival is not None:
                    now = time.monotonic()
                    self.hub.latencies.add(now - frame.t_arrival)
                    if frame.t_telegram is not None:
                        self.hub.web_latencies.add(now - frame.t_telegram)


class StreamHub:
    """All stream clients of one app; fed from the session's channel reader thread."""

    def __init__(self, *, max_clients: int, status_rate_hz: float,
                 status: Callable[[], dict[str, Any]]) -> None:
        self.max_clients = max_clients
        self.status_period_s = 1.0 / status_rate_hz
        self._status = status
        self.clients: set[StreamClient] = set()
        self.latencies = LatencyWindow(_LATENCY_WINDOW)
        """Sensor arrival → frame sent, s."""
        self.web_latencies = LatencyWindow(_LATENCY_WINDOW)
        """Telegram sent (real-time process) → frame sent: the web path's share, s."""
        self.frames_sent_closed = 0
        self.frames_dropped_closed = 0
        self._loop: asyncio.AbstractEventLoop | None = None
        self._status_task: asyncio.Task | None = None
        self._scene_worker = ThreadPoolExecutor(1, thread_name_prefix="stream-scene")
        self._scene_busy = threading.Lock()
        self._handoff: deque[tuple[str, Any]] = deque()
        self._handoff_lock = threading.Lock()
        self._handoff_pending = False

    # lifecycle ----------------------------------------------------------------------------
    def start(self, loop: asyncio.AbstractEventLoop) -> None:
        self._loop = loop
        self._status_task = loop.create_task(self._status_loop())

    async def stop(self) -> None:
        self._loop = None
        self._scene_worker.shutdown(wait=False, cancel_futures=True)
        if self._status_task is not None:
            self._status_task.cancel()
            await asyncio.gather(self._status_task, return_exceptions=True)

    # feeding (any thread) ------------------------------------------------------------------
    def on_channel(self, kind: str, payload: Any) -> None:
        """Session listener (the channel's thread: the loop, or a reader thread): publish,
        waiting for nothing."""
        loop = self._loop
        if loop is None or not self.clients:
            return
        if kind == "scene":
            self._encode_scene_later(payload)
            return
        if kind == "output":
            # Encoded here, once for every client.
            frame = Frame("pose", payload, payload.get("t_arrival_monotonic"),
                          payload.get("t_sent_monotonic"))
            frame.text()
            kind, payload = "frames", [frame]
        self._hand_over(loop, kind, payload)

    def _hand_over(self, loop: asyncio.AbstractEventLoop, kind: str, payload: Any) -> None:
        """Publish now when called on the loop (the session reads the channel there);
        from another thread, queue for the loop: only the first of a run of payloads wakes
        it (a busy loop takes a burst in one callback, not one wake-up per frame)."""
        if running_loop() is loop:
            self._publish(kind, payload)
            return
        with self._handoff_lock:
            self._handoff.append((kind, payload))
            if self._handoff_pending:
                return
            self._handoff_pending = True
        try:
            loop.call_soon_threadsafe(self._drain_handoff)
        except RuntimeError:  # loop closed during shutdown
            with self._handoff_lock:
                self._handoff.clear()
                self._handoff_pending = False

    def _drain_handoff(self) -> None:
        with self._handoff_lock:
            items = list(self._handoff)
            self._handoff.clear()
            self._handoff_pending = False
        for kind, payload in items:
            self._publish(kind, payload)

    def on_event(self, event: Any) -> None:
        """Event log subscriber (any thread)."""
        loop = self._loop
        if loop is not None and self.clients:
            self._hand_over(loop, "event", event.as_dict())

    def _encode_scene_later(self, scene: Any) -> None:
        """Scene frames are large: build and encode them off the event loop, in one worker;
        a scene that arrives while the previous one is still being encoded is skipped."""
        if not any(c.channels & {"scans", "detections"} for c in list(self.clients)):
            return
        if self._scene_busy.locked():
            return
        self._scene_busy.acquire()
        self._scene_worker.submit(self._encode_scene, scene)

    def _encode_scene(self, scene: Any) -> None:
        try:
            frames = [Frame("scans", _scans_frame(scene)),
                      Frame("detections", _detections_frame(scene))]
            for frame in frames:
                frame.text()
            loop = self._loop
            if loop is not None:
                self._hand_over(loop, "scene_frames", frames)
        except Exception:
            log.exception("scene frame for the stream failed")
        finally:
            self._scene_busy.release()

    # on the loop ---------------------------------------------------------------------------
    def _publish(self, kind: str, payload: Any) -> None:
        if kind in ("frames", "scene_frames"):
            frames = payload
        elif kind == "event":
            frames = [Frame("events", {"type": "lru.event", **payload})]
        elif kind == "landing":  # the landing assist's solution (backend.assist), 10 Hz
            frames = [Frame("landing", {"type": "lru.landing", **payload})]
        else:
            return  # status frames come from _status_loop at their own rate
        for client in list(self.clients):
            for frame in frames:
                client.offer(frame)

    async def _status_loop(self) -> None:
        while True:
            await asyncio.sleep(self.status_period_s)
            if not any("status" in c.channels for c in self.clients):
                continue
            try:
                status = self._status()
            except Exception:
                log.exception("status for the stream failed")
                continue
            frame = Frame("status", {"type": "lru.status", **status})
            for client in list(self.clients):
                client.offer(frame)

    # clients ------------------------------------------------------------------------------
    def full(self) -> bool:
        return len(self.clients) >= self.max_clients

    def add(self, client: StreamClient) -> None:
        self.clients.add(client)

    def remove(self, client: StreamClient) -> None:
        if client in self.clients:
            self.clients.discard(client)
            self.frames_sent_closed += client.sent
            self.frames_dropped_closed += client.dropped

    def stats(self) -> dict[str, Any]:
        p50, p99 = self.latencies.percentiles_ms()
        web_p50, web_p99 = self.web_latencies.percentiles_ms()
        return {
            "clients": len(self.clients),
            "frames_sent": self.frames_sent_closed + sum(c.sent for c in self.clients),
            "frames_dropped": self.frames_dropped_closed + sum(c.dropped for c in self.clients),
            "latency_p50_ms": p50,
            "latency_p99_ms": p99,
            "web_latency_p50_ms": web_p50,
            "web_latency_p99_ms": web_p99,
        }


class LatencyWindow:
    """The last ``size`` latencies in a preallocated array (a ring).

    ``/status`` asks for their percentiles on every poll, from a thread that holds the GIL
    while it runs: converting a deque of 20,000 floats first took longer than the
    percentiles, and the event loop sending the stream waited for both."""

    def __init__(self, size: int) -> None:
        self._values = np.zeros(size)
        self._next = 0
        self._count = 0

    def add(self, seconds: float) -> None:
        self._values[self._next] = seconds
        self._next = (self._next + 1) % self._values.size
        self._count = min(self._count + 1, self._values.size)

    def percentiles_ms(self) -> tuple[float | None, float | None]:
        """p50 and p99 in ms (None before the first value)."""
        if not self._count:
            return None, None
        p50, p99 = np.percentile(self._values[:self._count], [50, 99]) * 1e3
        return float(p50), float(p99)
