"""What ``lru run`` does: a :class:`~lru_core.live.session.LiveSession` run in the foreground.

:func:`run_live` adds the command line's extra telegram targets, builds the session (rig,
pipeline, sensors or emulators, sender, recorder, runner; see :mod:`.session`), installs the
Ctrl-C / SIGTERM handlers, runs until a signal or the duration, and leaves the session,
which tears everything down in reverse order.
"""

from __future__ import annotations

import signal
import threading
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any, TextIO

from ..config import LruConfig, config_from_dict
from .runner import LiveReport, LiveRunner
from .session import LiveSession, LiveSetupError, warm_up

__all__ = ["LiveSetupError", "parse_target", "run_live", "warm_up", "with_targets"]


def parse_target(text: str) -> dict[str, Any]:
    """``KIND@HOST:PORT`` → a ``drivers.telegrams.targets`` entry."""
    try:
        kind, address = text.split("@", 1)
        host, port = address.rsplit(":", 1)
        return {"kind": kind.strip().lower(), "host": host.strip(), "port": int(port)}
    except ValueError:
        raise LiveSetupError(
            f"telegram target {text!r} must look like KIND@HOST:PORT, e.g. json@127.0.0.1:6000"
        ) from None


def with_targets(config: LruConfig, targets: Sequence[str]) -> LruConfig:
    """``config`` with extra telegram targets (validated like a config file)."""
    if not targets:
        return config
    data = config.model_dump(mode="json")
    data["drivers"]["telegrams"]["targets"] = list(data["drivers"]["telegrams"]["targets"]) + [
        parse_target(t) for t in targets
    ]
    return config_from_dict(data, source="--target")


def run_live(
    config: LruConfig,
    *,
    record: str | Path | None = None,
    simulate: str | Path | None = None,
    duration_s: float | None = None,
    targets: Sequence[str] = (),
    seed: int | None = None,
    in_process: bool = False,
    status_stream: TextIO | None = None,
    config_path: str | None = None,
    keep_latencies: bool = True,
    on_ready: Callable[[LiveRunner, Any], None] | None = None,
    install_signal_handlers: bool = True,
    imu_faults: Any = None,
) -> LiveReport:
    """Run the live LRU (see the module docstring). ``on_ready(runner, emulators)`` is called
    once everything is built, just before the loop starts (tests and benchmarks hook in);
    ``imu_faults`` (:class:`~lru_core.drivers.imu_udp.ImuUdpFaults`) makes the emulated IMU
    link lossy when simulating."""
    config = with_targets(config, targets)
    session = LiveSession(
        config, record=record, simulate=simulate, duration_s=duration_s, seed=seed,
        in_process=in_process, status_stream=status_stream, keep_latencies=keep_latencies,
        imu_faults=imu_faults,
    )
    with session:
        assert session.runner is not None
        if on_ready is not None:
            on_ready(session.runner, session.emulators)
        restore = _install_signals(session.runner) if install_signal_handlers else (lambda: None)
        try:
            return session.run(duration_s)
        finally:
            restore()


def _install_signals(runner: LiveRunner) -> Callable[[], None]:
    """SIGINT/SIGTERM stop the runner gracefully (only possible from the main thread)."""
    if threading.current_thread() is not threading.main_thread():
        return lambda: None
    previous = {}

    def handler(signum: int, _frame: object) -> None:
        if runner.stopping:  # second Ctrl-C: give up on the graceful path
            raise KeyboardInterrupt
        runner.stop()

    for sig in (signal.SIGINT, signal.SIGTERM):
        previous[sig] = signal.signal(sig, handler)

    def restore() -> None:
        for sig, old in previous.items():
            signal.signal(sig, old)

    return restore
