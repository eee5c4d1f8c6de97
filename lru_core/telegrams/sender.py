"""Sends the configured motion telegrams over UDP, one set per pose (or at a fixed rate).

TSS1 needs accelerations that a :class:`~lru_core.types.Pose` does not carry; they are the
finite difference of the velocities of consecutive poses handed to :meth:`send` (L frame:
vertical = d(vz)/dt, positive up; horizontal = |d(vx, vy)/dt|), zero for the first pose.
With an output gate (anything with a boolean ``enabled``; the console's
:class:`~lru_core.live.gate.OutputGate`) each telegram is encoded with the gate's state at
send time: TSS1 lower-case status and JSON ``output_enabled: false`` while it is off;
``$PSXN,23`` has no validity field. Without a gate every telegram is valid.

A failing ``sendto`` (e.g. no route, ICMP port unreachable) is counted, never raised: the
pose output must keep going to the other targets.
"""

from __future__ import annotations

import socket
from collections.abc import Callable
from dataclasses import dataclass, field
from types import TracebackType

import numpy as np

from ..config.telegrams import TelegramConfig
from ..types import Pose
from .errors import TelegramEncodeError
from .json_state import encode_json_state
from .psxn import encode_psxn23
from .tss1 import encode_tss1


@dataclass
class TelegramSenderStats:
    """Counters of a :class:`TelegramSender`."""

    poses: int = 0
    """Poses handed to :meth:`TelegramSender.send`."""
    rounds: int = 0
    """Poses for which telegrams were sent (after rate limiting)."""
    sent: dict[str, int] = field(default_factory=dict)
    """Datagrams sent per ``kind@host:port``."""
    errors: int = 0
    """Failed ``sendto`` calls."""
    encode_errors: int = 0
    """Telegrams not sent because the pose was not finite (JSON still goes, with nulls)."""
    last_error: str = ""


class TelegramSender:
    """Encodes each pose into the configured telegram kinds and sends them to their targets."""

    def __init__(self, config: TelegramConfig, *, gate: object | None = None) -> None:
        self.config = config
        self.gate = gate
        self.stats = TelegramSenderStats()
        self._sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._seq = 0
        self._valid = True
        self._last_sent_t: float | None = None
        self._prev: tuple[float, np.ndarray] | None = None
        self._accel = (0.0, 0.0)
        self.last_seq: int | None = None
        """Sequence number of the last round sent (the JSON telegram's ``seq``)."""
        self.last_valid = True
        """Whether the last round was sent valid (gate on, or no gate)."""
        self._encoders: dict[str, Callable[[Pose], bytes]] = {
            "tss1": lambda pose: encode_tss1(pose, *self._accel, valid=self._valid),
            "psxn": encode_psxn23,
            "json": lambda pose: encode_json_state(pose, self._seq, output_enabled=self._valid),
        }
        self._targets = [
            (t.kind, (t.host, t.port), f"{t.kind}@{t.host}:{t.port}") for t in config.targets
        ]
        for *_, name in self._targets:
            self.stats.sent[name] = 0

    def send(self, pose: Pose) -> int:
        """Send the telegrams for ``pose`` if due; returns the number of datagrams sent."""
        st = self.stats
        st.poses += 1
        self._update_accel(pose)
        if not self._due(pose.t):
            return 0
        self._last_sent_t = pose.t
        self._valid = self.gate is None or bool(self.gate.enabled)  # type: ignore[attr-defined]
        st.rounds += 1
        encoded: dict[str, bytes] = {}
        count = 0
        for kind, address, name in self._targets:
            if kind not in encoded:
                try:
                    encoded[kind] = self._encoders[kind](pose)
                except TelegramEncodeError as err:
                    st.encode_errors += 1
                    st.last_error = str(err)
                    encoded[kind] = b""
            if not encoded[kind]:
                continue
            try:
                self._sock.sendto(encoded[kind], address)
            except OSError as err:
                st.errors += 1
                st.last_error = f"{name}: {err}"
                continue
            st.sent[name] += 1
            count += 1
        self.last_seq = self._seq
        self.last_valid = self._valid
        self._seq += 1
        return count

    def _due(self, t: float) -> bool:
        rate = self.config.rate_hz
        if rate is None or self._last_sent_t is None:
            return True
        # a small tolerance so that 100 Hz poses are not thinned by float rounding
        return t - self._last_sent_t >= (1.0 - 1e-3) / rate

    def _update_accel(self, pose: Pose) -> None:
        velocity = np.asarray(pose.velocity, dtype=float)
        if self._prev is not None:
            t_prev, v_prev = self._prev
            dt = pose.t - t_prev
            if dt > 0:
                a = (velocity - v_prev) / dt
                if np.all(np.isfinite(a)):
                    self._accel = (float(np.hypot(a[0], a[1])), float(a[2]))
        self._prev = (pose.t, velocity)

    def close(self) -> None:
        self._sock.close()

    def __enter__(self) -> "TelegramSender":
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()
