"""A stand-in for the Raspberry Pi: sends ``$LRIMU`` datagrams from any ImuSample iterator.

Feed it the simulator's or a recording's IMU samples; it sends each one at its sample time
in real time (or ``speed`` times faster) from a background thread, as the Pi would, with its
own sender clock (``local monotonic + sender_clock_offset_s``) in ``t_s``. Faults for
testing the receiver, drawn from a seeded RNG:

* ``drop_probability``: the datagram is not sent (its ``seq`` is used up, as on a lossy link);
* ``reorder_probability``: the datagram is held back and sent right after the next one;
* ``garbage_probability``: an *extra* junk datagram is sent before this one — random bytes or
  a copy of the line with one character changed (bad checksum);
* ``clock_jump_at_s`` / ``clock_jump_s``: from that many seconds after start, the sender
  clock is stepped by ``clock_jump_s``.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass

import numpy as np

from ...types import ImuSample
from ._udp_thread import UdpThread
from .protocol import encode_lrimu


@dataclass(frozen=True)
class ImuUdpFaults:
    """Fault injection for :class:`ImuUdpEmulator` (all off by default)."""

    drop_probability: float = 0.0
    reorder_probability: float = 0.0
    garbage_probability: float = 0.0
    clock_jump_at_s: float | None = None
    """Seconds after the first sample at which the sender clock steps (None: never)."""
    clock_jump_s: float = 0.0
    """Size of that step, s (negative: the clock goes back)."""


@dataclass
class EmulatorCounts:
    """What the emulator did (compare with the receiver's counters)."""

    samples: int = 0
    sent: int = 0
    dropped: int = 0
    reordered: int = 0
    """Datagrams sent right after a newer one."""
    garbage: int = 0
    send_errors: int = 0


class ImuUdpEmulator(UdpThread):
    """Sends ``samples`` to ``host:port`` as ``$LRIMU`` datagrams at their sample times."""

    _thread_name = "imu-udp-emu"

    def __init__(
        self,
        samples: Iterable[ImuSample],
        host: str = "127.0.0.1",
        port: int = 5600,
        *,
        faults: ImuUdpFaults | None = None,
        sender_clock_offset_s: float = 0.0,
        speed: float = 1.0,
        seed: int = 0,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        if speed <= 0:
            raise ValueError("speed must be > 0")
        super().__init__()
        self._samples = samples
        self.target = (host, port)
        self.faults = faults or ImuUdpFaults()
        self.sender_clock_offset_s = sender_clock_offset_s
        self.speed = speed
        self._rng = np.random.default_rng(seed)
        self._clock = clock
        self.counts = EmulatorCounts()
        self.finished = threading.Event()
        """Set when every sample was sent (or on stop)."""

    def wait(self, timeout: float | None = None) -> bool:
        """Block until all samples were sent; False on timeout."""
        return self.finished.wait(timeout)

    def _send(self, data: bytes) -> None:
        try:
            self._sock.sendto(data, self.target)
            self.counts.sent += 1
        except OSError:
            self.counts.send_errors += 1

    def _garbage(self, line: bytes) -> bytes:
        if self._rng.random() < 0.5:
            return self._rng.integers(0, 256, int(self._rng.integers(1, 120))).astype(
                np.uint8
            ).tobytes()
        corrupted = bytearray(line)
        i = int(self._rng.integers(1, max(2, line.find(b"*"))))
        corrupted[i] = ord("7") if corrupted[i] != ord("7") else ord("3")
        return bytes(corrupted)

    def _run(self) -> None:
        f = self.faults
        c = self.counts
        held: bytes | None = None
        t_first: float | None = None
        t0 = 0.0
        try:
            for seq, sample in enumerate(self._samples):
                if self._stop.is_set():
                    return
                if t_first is None:
                    t_first = sample.t
                    t0 = self._clock() + 0.005
                elapsed = (sample.t - t_first) / self.speed
                due = t0 + elapsed
                delay = due - self._clock()
                if delay > 0 and self._stop.wait(delay):
                    return
                c.samples += 1
                sender_t = due + self.sender_clock_offset_s
                if f.clock_jump_at_s is not None and elapsed >= f.clock_jump_at_s:
                    sender_t += f.clock_jump_s
                euler = None if sample.euler is None else np.rad2deg(sample.euler)
                line = encode_lrimu(seq, sender_t, sample.accel, sample.gyro, euler)
                if f.garbage_probability and self._rng.random() < f.garbage_probability:
                    c.garbage += 1
                    self._send(self._garbage(line))
                if f.drop_probability and self._rng.random() < f.drop_probability:
                    c.dropped += 1
                    continue
                if held is None and f.reorder_probability and (
                    self._rng.random() < f.reorder_probability
                ):
                    held = line
                    continue
                self._send(line)
                if held is not None:
                    self._send(held)
                    c.reordered += 1
                    held = None
            if held is not None:
                self._send(held)
        finally:
            self.finished.set()
