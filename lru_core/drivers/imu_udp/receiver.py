"""UDP transport for ``$LRIMU``: a receiving thread in front of :class:`LrImuStreamDecoder`.

Why a thread and not asyncio: the arrival time is the only local reference for the sender's
clock, so it must be taken the moment the kernel hands the datagram over. A dedicated thread
blocked in ``recvfrom`` (which releases the GIL) wakes up immediately, whatever the pipeline
is computing; in an event loop the timestamp would wait for whichever coroutine holds the
loop. The rest of the live path is synchronous numpy code, which a thread-safe queue joins
without an event loop.
"""

from __future__ import annotations

import queue
import socket
import threading
import time
from collections.abc import Callable

from ...types import ImuSample
from ._udp_thread import UdpThread
from .decoder import ImuUdpStats, LrImuStreamDecoder

_RECV_BUFFER = 2048


class ImuUdpReceiver(UdpThread):
    """Listens on ``host:port`` and turns ``$LRIMU`` datagrams into :class:`ImuSample`.

    Samples go to ``on_sample`` (called on the receiver thread) if given, else into a
    bounded queue read with :meth:`get` / :meth:`drain` (the oldest is dropped when full,
    counted in :attr:`queue_overflows`). ``on_datagram(arrival, bytes)`` sees every raw
    datagram first, for recording.
    """

    _thread_name = "imu-udp-rx"

    def __init__(
        self,
        host: str = "0.0.0.0",
        port: int = 5600,
        imu: str = "imu",
        *,
        decoder: LrImuStreamDecoder | None = None,
        on_sample: Callable[[ImuSample], None] | None = None,
        on_datagram: Callable[[float, bytes], None] | None = None,
        queue_size: int = 1000,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.decoder = decoder or LrImuStreamDecoder(imu)
        self._on_sample = on_sample
        self._on_datagram = on_datagram
        self._clock = clock
        self._queue: queue.Queue[ImuSample] = queue.Queue(maxsize=queue_size)
        self._lock = threading.Lock()
        self.queue_overflows = 0
        self.callback_errors = 0
        super().__init__()
        self._sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            self._sock.bind((host, port))
        except OSError as err:
            self._sock.close()
            raise OSError(err.errno, f"cannot listen for $LRIMU on {host}:{port}: {err}") from None
        self._sock.settimeout(0.1)

    @property
    def address(self) -> tuple[str, int]:
        """The bound (host, port); the actual port when 0 was asked for."""
        host, port = self._sock.getsockname()[:2]
        return str(host), int(port)

    def stats(self) -> ImuUdpStats:
        with self._lock:
            return self.decoder.stats()

    def get(self, timeout: float | None = None) -> ImuSample | None:
        """The next sample, or None after ``timeout`` seconds."""
        try:
            return self._queue.get(timeout=timeout)
        except queue.Empty:
            return None

    def drain(self) -> list[ImuSample]:
        """All samples queued so far, oldest first."""
        out: list[ImuSample] = []
        while True:
            try:
                out.append(self._queue.get_nowait())
            except queue.Empty:
                return out

    def _run(self) -> None:
        sock = self._sock
        while not self._stop.is_set():
            try:
                data, _ = sock.recvfrom(_RECV_BUFFER)
            except TimeoutError:
                continue
            except OSError:
                if self._stop.is_set():
                    return
                continue  # e.g. ICMP errors surfacing on the socket; keep listening
            arrival = self._clock()
            if self._on_datagram is not None:
                self._call(self._on_datagram, arrival, data)
            with self._lock:
                samples = self.decoder.feed(data, arrival)
            for sample in samples:
                if self._on_sample is not None:
                    self._call(self._on_sample, sample)
                else:
                    self._put(sample)

    def _put(self, sample: ImuSample) -> None:
        while True:
            try:
                self._queue.put_nowait(sample)
                return
            except queue.Full:
                try:
                    self._queue.get_nowait()
                    self.queue_overflows += 1
                except queue.Empty:
                    pass

    def _call(self, fn: Callable[..., None], *args: object) -> None:
        try:
            fn(*args)
        except Exception:  # a consumer bug must not kill the receiver thread
            self.callback_errors += 1
