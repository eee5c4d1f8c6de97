"""Measurements of the live output shared by the benchmarks (bench_live_latency.py,
bench_console.py): a UDP telegram receiver in its own process with kernel receive
timestamps, output jitter from what it received, sequence gaps and percentile text.

Import from a script in this folder as ``from live_measure import ...``.
"""

from __future__ import annotations

import json
import multiprocessing as mp
import socket
import struct
import time
from collections.abc import Sequence

import numpy as np

_SO_TIMESTAMPNS = getattr(socket, "SO_TIMESTAMPNS", 35)  # Linux value; Python lacks the name
_SCM_TIMESTAMPNS = _SO_TIMESTAMPNS
IMU_PERIOD_S = 0.010

Received = list[tuple[float, bytes]]
"""(receive time on this machine's monotonic clock, datagram) in arrival order."""


def _receiver(port_out, stop) -> None:
    """Collects datagrams with the kernel's receive timestamp (SO_TIMESTAMPNS), so that the
    receiver's own scheduling delays do not count as output jitter."""
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 22)
    kernel_stamps = True
    try:
        sock.setsockopt(socket.SOL_SOCKET, _SO_TIMESTAMPNS, 1)
    except OSError:
        kernel_stamps = False
    sock.bind(("127.0.0.1", 0))
    sock.settimeout(0.2)
    port_out.send(sock.getsockname()[1])
    got: Received = []
    while not stop.is_set():
        try:
            data, ancillary, _flags, _addr = sock.recvmsg(65536, 64)
        except TimeoutError:
            continue
        t = time.monotonic()
        for level, kind, payload in ancillary:
            if kernel_stamps and level == socket.SOL_SOCKET and kind == _SCM_TIMESTAMPNS:
                sec, nsec = struct.unpack("qq", payload[:16])
                # CLOCK_REALTIME from the kernel; map onto monotonic via the current offset
                t = sec + nsec * 1e-9 - (time.time() - time.monotonic())
        got.append((t, data))
    port_out.send(got)


class TelegramReceiver:
    """A UDP receiver on 127.0.0.1 in a child process; ``stop()`` returns what it got."""

    def __init__(self) -> None:
        ctx = mp.get_context("spawn")
        self._parent, child = ctx.Pipe()
        self._stop = ctx.Event()
        self._proc = ctx.Process(target=_receiver, args=(child, self._stop), daemon=True)
        self._proc.start()
        self.port: int = self._parent.recv()

    @property
    def target(self) -> str:
        return f"json@127.0.0.1:{self.port}"

    def stop(self) -> Received:
        self._stop.set()
        got = self._parent.recv()
        self._proc.join(5.0)
        return got


def decode_json_telegrams(received: Received) -> list[tuple[float, dict]]:
    out = []
    for t_rx, data in received:
        try:
            obj = json.loads(data)
        except ValueError:
            continue
        if isinstance(obj, dict) and obj.get("type") == "lru.state":
            out.append((t_rx, obj))
    return out


def single_period_jitter(received: Received, *, t_from: float = -np.inf,
                         period_s: float = IMU_PERIOD_S) -> np.ndarray:
    """|interval − period| between consecutive JSON telegrams whose pose times are one IMU
    period apart, received after ``t_from`` (s, monotonic). Needs nothing from inside the
    LRU, so it measures ``lru run`` and the console's real-time process alike; intervals
    around a scan-updated pose sent early are included (counted as jitter, in both)."""
    telegrams = [(t, obj) for t, obj in decode_json_telegrams(received) if t >= t_from]
    if len(telegrams) < 2:
        return np.zeros(0)
    t_rx = np.array([t for t, _ in telegrams])
    t_pose = np.array([np.nan if obj.get("t") is None else obj["t"] for _, obj in telegrams])
    steps = np.round(np.diff(t_pose) / period_s)
    return np.abs(np.diff(t_rx)[steps == 1] - period_s)


def sequence_gaps(received: Received) -> int:
    """Missing JSON ``seq`` numbers (a restart of the sender resets seq: not counted)."""
    seqs = [obj["seq"] for _, obj in decode_json_telegrams(received)]
    gaps = 0
    for a, b in zip(seqs, seqs[1:]):
        if b > a + 1:
            gaps += b - a - 1
    return gaps


def percentiles(values_s: Sequence[float] | np.ndarray) -> str:
    values = np.asarray(values_s, dtype=float)
    if values.size == 0:
        return "n/a (no samples)"
    p50, p99 = np.percentile(values, [50, 99]) * 1e3
    return (f"p50 {p50:6.3f} ms  p99 {p99:6.3f} ms  max {values.max() * 1e3:7.3f} ms  "
            f"(n={values.size})")


def p99_ms(values_s: Sequence[float] | np.ndarray) -> float | None:
    values = np.asarray(values_s, dtype=float)
    return float(np.percentile(values, 99) * 1e3) if values.size else None
