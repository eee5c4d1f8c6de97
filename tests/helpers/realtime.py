"""Shared pieces of the real-time process tests: UDP telegram sinks and a console config."""

from __future__ import annotations

import time

from lru_core.config import config_from_dict
from tests.helpers.udp import UdpSink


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
