"""Everything one console web process holds, built by ``create_app`` and reached by routes
through :mod:`backend.api.deps`."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .auth import LoginLimiter, is_loopback
from .events import EventLog
from .recordings import Recordings
from .settings import ConsoleSettings
from .state_store import StateStore


@dataclass
class ConsoleContext:
    settings: ConsoleSettings
    store: StateStore
    events: EventLog
    limiter: LoginLimiter
    recordings: Recordings = None  # type: ignore[assignment]  # built right after, needs ctx
    session: Any = None        # backend.core.session.ConsoleSession, once the lifespan started
    hub: Any = None            # backend.api.stream.StreamHub
    scene: Any = None          # what backend.scene.start_scene returned, if it exists
    viser_port: int | None = None
    extras: dict[str, Any] = field(default_factory=dict)  # for other routers (h9/h10)

    @property
    def anonymous_read(self) -> bool:
        """Reads need no token on a loopback bind or when the config says so."""
        return is_loopback(self.settings.bind_host) or self.settings.config.console.auth.anonymous_read

    def known_scanners(self) -> set[str]:
        """Scanner names the real-time process reports (points per scanner, scene)."""
        names: set[str] = set()
        if self.session is None:
            return names
        try:
            status = self.session.status() or {}
            names.update(status.get("points", {}) or {})
            names.update(name for name, sensor in (status.get("sensors") or {}).items()
                         if isinstance(sensor, dict) and sensor.get("kind") == "scanner")
            scene = self.session.latest_scene()
            if scene is not None:
                names.update(scene.scanners)
        except Exception:
            pass
        return names

    def default_boxes(self, scanner: str) -> list[dict[str, Any]]:
        """The config's boxes for a scanner (its own list, else the common one)."""
        boxes = self.settings.config.pipeline.preprocess.boxes_for(scanner)
        return [b.model_dump(mode="json") for b in boxes]

    def status(self) -> dict[str, Any]:
        """The RT status with this side's additions (link, stream), recording as an id."""
        session = self.session
        status: dict[str, Any] = dict(session.status()) if session is not None else {}
        status["link"] = session.link if session is not None else "STARTING"
        recording = status.get("recording")
        if recording:
            status["recording"] = Path(str(recording)).stem
        if self.hub is not None:
            status["stream"] = self.hub.stats()
        return status
