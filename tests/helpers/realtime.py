"""Shared pieces of the real-time process tests: UDP telegram sinks and a console config."""

from __future__ import annotations

import socket
import threading
import time

from lru_core.config import config_from_dict


class UdpSink:
    """A UDP socket on 127.0.0.1 collecting (arrival time, datagram) in a thread."""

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
                self.data.append((time.monotonic(), self.sock.recv(65536)))
            except TimeoutError:
                continue
            except OSError:
                return

    def since(self, t0: float) -> list[bytes]:
        return [d for t, d in list(self.data) if t >= t0]

    def close(self) -> None:
        self._stop.set()
        self._thread.join(2.0)
        self.sock.close()


def console_config(sinks: dict[str, UdpSink], *, drop_after_s: float = 0.5):
    """Defaults, telegrams to ``sinks`` (kind → sink) and fast scanner reconnects."""
    return config_from_dict({
        "drivers": {
            "telegrams": {"targets": [{"kind": k, "port": s.port} for k, s in sinks.items()]},
        },
        "console": {"output": {"drop_after_s": drop_after_s}},
    })


def wait_for(predicate, timeout: float = 30.0, step: float = 0.02) -> bool:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(step)
    return False
