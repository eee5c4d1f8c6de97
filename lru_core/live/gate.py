"""The output gate (SceneScan / DNV practice): telegrams are marked valid only while it is on.

Rules, enforced here and nowhere else:

* it starts off (``console.output.enabled_at_start``);
* switching it on is refused unless the live status is OK;
* it switches itself off when the status has been out of OK for longer than
  ``console.output.drop_after_s``, and when the reference is reset;
* every change is reported to ``on_change(enabled, reason, actor)`` (the session turns it
  into an event).

While it is off the telegrams still go out, marked not valid where the format has a field
for it: TSS1 lower-case status letter, JSON ``output_enabled: false``; ``$PSXN,23`` has no
validity field and is unchanged. A run built without a gate (``lru run``) sends every
telegram valid, as before the console existed.

The pipeline thread calls :meth:`observe` with each output's status and from the runner's
health tick (so a silent LRU also drops the gate); :meth:`request` may come from any thread.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable

OK = "OK"

OnChange = Callable[[bool, str, "str | None"], None]


class GateRefused(Exception):
    """Switching the gate on was refused; the message says why."""


class OutputGate:
    """See the module docstring."""

    def __init__(
        self,
        *,
        enabled: bool = False,
        drop_after_s: float = 2.0,
        on_change: OnChange | None = None,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        if not drop_after_s >= 0:
            raise ValueError("drop_after_s must be ≥ 0")
        self._enabled = bool(enabled)
        self.drop_after_s = drop_after_s
        self.on_change = on_change
        self._clock = clock
        self._lock = threading.Lock()
        self._status: str | None = None
        self._not_ok_since: float | None = None
        self.changes = 0

    @classmethod
    def from_config(cls, output_config: object, **kwargs: object) -> "OutputGate":
        """From ``console.output`` (:class:`~lru_core.config.console.ConsoleOutputConfig`)."""
        return cls(enabled=output_config.enabled_at_start,  # type: ignore[attr-defined]
                   drop_after_s=output_config.drop_after_s, **kwargs)  # type: ignore[attr-defined]

    @property
    def enabled(self) -> bool:
        """True while telegrams are marked valid (read without a lock: one bool)."""
        return self._enabled

    @property
    def status(self) -> str | None:
        """The last live status observed."""
        return self._status

    def observe(self, status: str, now: float | None = None) -> None:
        """The live status at ``now`` (s, the gate's clock)."""
        now = self._clock() if now is None else now
        change = None
        with self._lock:
            self._status = status
            if status == OK:
                self._not_ok_since = None
                return
            if self._not_ok_since is None:
                self._not_ok_since = now
            if self._enabled and now - self._not_ok_since >= self.drop_after_s:
                self._enabled = False
                change = (f"status {status} for {now - self._not_ok_since:.1f} s "
                          f"(limit {self.drop_after_s:g} s)")
        if change is not None:
            self._changed(False, change, "system")

    def request(self, enabled: bool, *, actor: str | None = None) -> bool:
        """Switch on or off; returns whether the state changed. Raises :class:`GateRefused`
        when switching on while the status is not OK."""
        with self._lock:
            if enabled and self._status != OK:
                raise GateRefused(
                    f"output stays off: the status is {self._status or 'not known yet'}, "
                    "the gate opens only while it is OK"
                )
            if self._enabled == bool(enabled):
                return False
            self._enabled = bool(enabled)
        self._changed(bool(enabled), "requested", actor)
        return True

    def force_off(self, reason: str, *, actor: str | None = "system") -> bool:
        """Switch off for ``reason`` (e.g. a reference reset); returns whether it was on."""
        with self._lock:
            if not self._enabled:
                return False
            self._enabled = False
        self._changed(False, reason, actor)
        return True

    def _changed(self, enabled: bool, reason: str, actor: str | None) -> None:
        self.changes += 1
        if self.on_change is not None:
            self.on_change(enabled, reason, actor)
