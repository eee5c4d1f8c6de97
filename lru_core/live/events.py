"""Events of a live run: gate changes, recordings, box changes, reference resets, notes.

Each :class:`LiveEvent` goes to the active recording's ``events`` table (CONTRACT §2) and to
every listener (the console's channel). ``t`` is on the run's sample clock (the time base of
the recorded samples, s), ``utc`` the wall-clock time it happened.
"""

from __future__ import annotations

import datetime as _dt
import logging
import threading
from collections.abc import Callable
from dataclasses import asdict, dataclass
from typing import Any

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class LiveEvent:
    """One event (see the module docstring)."""

    t: float
    """On the run's sample clock, s."""
    utc: str
    """ISO-8601 with offset."""
    kind: str
    """``gate``, ``recording``, ``boxes``, ``reference``, ``replay``, ``note``, ``status``,
    ``fusion`` (a recovery of the filter, its reason code in ``data``)..."""
    message: str
    """For the operator, one line."""
    actor: str | None = None
    """Who did it (a token's name, ``system`` for the LRU itself), if known."""
    data: dict[str, Any] | None = None
    """Details, JSON-able."""

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)


def utc_now() -> str:
    return _dt.datetime.now(_dt.UTC).isoformat(timespec="milliseconds")


class EventBus:
    """Stamps events and hands them to the recording and to listeners (any thread).

    ``clock`` gives the run's sample-clock time; ``record(event)`` writes to the active
    recording (the :class:`~lru_core.live.recorder.RecorderSwitch`). A listener that raises
    is logged and kept: an event must never stop the LRU.
    """

    def __init__(self, clock: Callable[[], float], record: Callable[[LiveEvent], None] | None
                 = None) -> None:
        self._clock = clock
        self._record = record
        self._listeners: list[Callable[[LiveEvent], None]] = []
        self._lock = threading.Lock()
        self.count = 0

    def add_listener(self, fn: Callable[[LiveEvent], None]) -> Callable[[], None]:
        with self._lock:
            self._listeners.append(fn)

        def remove() -> None:
            with self._lock:
                if fn in self._listeners:
                    self._listeners.remove(fn)

        return remove

    def emit(self, kind: str, message: str, *, actor: str | None = None,
             data: dict[str, Any] | None = None) -> LiveEvent:
        event = LiveEvent(float(self._clock()), utc_now(), kind, message, actor, data)
        self.count += 1
        if self._record is not None:
            self._record(event)
        with self._lock:
            listeners = list(self._listeners)
        for fn in listeners:
            try:
                fn(event)
            except Exception:  # noqa: BLE001 - see the class docstring
                log.exception("event listener failed on %s", kind)
        return event
