"""The audit and event log: every operator action and every real-time event, in one place.

Two sources, one log:

* the real-time process emits an event for everything it does, commanded or not (gate
  changes and auto-off, recording start and stop, box changes, reference resets, replay
  control), with the actor the command named, and writes it to the active recording. Those
  arrive on the channel reader thread, which must not block: they are queued and stored by a
  worker thread. Routes that command these actions therefore log nothing themselves;
* actions of the web layer (notes, the landing point, logins, deletions, link changes) are
  stored here with the actor's token name and, with ``to_recording``, sent into the active
  recording through the session's ``event`` command. That copy comes back on the channel
  marked with ``console_event_id`` and is not stored twice.

Subscribers (the WebSocket ``events`` channel) get each stored event.
"""

from __future__ import annotations

import logging
import queue
import threading
from collections.abc import Callable
from typing import Any

from .state_store import EventRecord, StateStore

log = logging.getLogger(__name__)


class EventLog:
    def __init__(self, store: StateStore) -> None:
        self.store = store
        self.session: Any = None  # set once the ConsoleSession exists
        self._subscribers: list[Callable[[EventRecord], None]] = []
        self._queue: queue.SimpleQueue[tuple[str, str, str | None, Any] | None] = (
            queue.SimpleQueue())
        self._worker = threading.Thread(target=self._drain, name="event-log", daemon=True)
        self._worker.start()

    def subscribe(self, fn: Callable[[EventRecord], None]) -> Callable[[], None]:
        self._subscribers.append(fn)
        return lambda: self._subscribers.remove(fn) if fn in self._subscribers else None

    def record(self, kind: str, message: str, *, actor: str | None, data: Any = None,
               to_recording: bool = True) -> EventRecord:
        """A web-layer action: stored, published, and written to the active recording."""
        event = self.store.add_event(kind, message, actor=actor, data=data)
        self._publish(event)
        if to_recording and self.session is not None:
            try:
                self.session.command("event", kind=kind, message=message, actor=actor,
                                     data={**(data or {}), "console_event_id": event.id})
            except Exception as err:  # the action happened; a missing copy must not undo it
                log.warning("event %s not written to the recording: %s", kind, err)
        return event

    def from_realtime(self, payload: Any) -> None:
        """Channel listener for ``event`` payloads (reader thread: queue only)."""
        if isinstance(payload, dict):
            data = payload.get("data")
            if isinstance(data, dict) and "console_event_id" in data:
                return  # our own event, stored already
            self._queue.put((str(payload.get("kind", "status")),
                             str(payload.get("message", "")),
                             payload.get("actor") or "realtime", payload.get("data")))

    def close(self) -> None:
        self._queue.put(None)
        self._worker.join(2.0)

    def _drain(self) -> None:
        while (item := self._queue.get()) is not None:
            kind, message, actor, data = item
            try:
                self._publish(self.store.add_event(kind, message, actor=actor, data=data))
            except Exception:
                log.exception("could not store a real-time event")

    def _publish(self, event: EventRecord) -> None:
        for fn in list(self._subscribers):
            try:
                fn(event)
            except Exception:
                log.exception("event subscriber failed")
