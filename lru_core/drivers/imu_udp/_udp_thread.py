"""A UDP socket served by one daemon thread: the start/stop/context-manager part that the
$LRIMU emulator (sender) and receiver share."""

from __future__ import annotations

import socket
import threading
from typing import Self

from ...closing import StoppedOnExit


class UdpThread(StoppedOnExit):
    """Owns ``_sock`` (a UDP socket) and runs ``_run`` on a daemon thread between
    :meth:`start` and :meth:`stop`; ``_run`` returns once ``_stop`` is set."""

    _thread_name = "udp"

    def __init__(self) -> None:
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)

    def start(self) -> Self:
        if self._thread is None:
            self._thread = threading.Thread(target=self._run, name=self._thread_name, daemon=True)
            self._thread.start()
        return self

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=2.0)
            self._thread = None
        self._sock.close()

    def _run(self) -> None:
        raise NotImplementedError
