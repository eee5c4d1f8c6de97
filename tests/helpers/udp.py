"""A UDP telegram target on 127.0.0.1 that records what arrives, for the live and console
tests."""

from __future__ import annotations

import json
import socket
import threading
import time


class UdpSink:
    """A UDP socket on 127.0.0.1 collecting (monotonic arrival time, datagram) in a thread."""

    def __init__(self) -> None:
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.settimeout(0.1)
        self.port = self.sock.getsockname()[1]
        self.data: list[tuple[float, bytes]] = []
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _run(self) -> None:
        while not self._stop.is_set():
            try:
                datagram = self.sock.recv(65536)
            except TimeoutError:
                continue
            except OSError:
                return
            # Stamped after recv returns: a stamp taken before it (in the same expression)
            # is when the wait began, up to one socket timeout before the datagram came.
            self.data.append((time.monotonic(), datagram))

    def datagrams(self) -> list[bytes]:
        return [d for _, d in list(self.data)]

    def since(self, t0: float) -> list[bytes]:
        return [d for t, d in list(self.data) if t >= t0]

    def between(self, t0: float, t1: float) -> list[bytes]:
        return [d for t, d in list(self.data) if t0 <= t < t1]

    def count_json_between(self, t0: float, t1: float) -> int:
        """JSON telegrams (with a ``seq``) that arrived in [t0, t1)."""
        count = 0
        for d in self.between(t0, t1):
            try:
                json.loads(d)["seq"]
            except (ValueError, KeyError, TypeError):
                continue
            count += 1
        return count

    def close(self) -> list[bytes]:
        """Stop listening; what arrived."""
        self._stop.set()
        self._thread.join(2.0)
        self.sock.close()
        return self.datagrams()
