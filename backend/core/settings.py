"""What ``create_app`` is built from: the validated config, the source and the bind address."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from lru_core.config import LruConfig


@dataclass(frozen=True)
class ConsoleSettings:
    """Settings of one console web process.

    Args:
        config: the validated LRU configuration (``[console]`` included).
        source: a ``backend.core.session.SourceSpec`` (simulate, replay or live).
        config_path: the TOML file ``config`` came from, handed to the real-time process.
        host: the bind address (decides whether reads are anonymous: loopback only).
        port: the bound port.
        stop_realtime_on_exit: stop the real-time process when the web process stops normally
            (False leaves it running for another console to attach to).
    """

    config: LruConfig
    source: Any
    config_path: str | None = None
    host: str | None = None
    port: int | None = None
    stop_realtime_on_exit: bool = True

    @property
    def bind_host(self) -> str:
        return self.host if self.host is not None else self.config.console.host

    @property
    def bind_port(self) -> int:
        return self.port if self.port is not None else self.config.console.port

    @property
    def state_dir(self) -> Path:
        return Path(self.config.console.state_dir)

    @property
    def recordings_dir(self) -> Path:
        return Path(self.config.console.recordings_dir)
