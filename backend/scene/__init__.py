"""The console's viser 3-D scene (issue 9): nodes, their updates and edits from the view.

``start_scene(app_state)`` is what the app's lifespan calls; it returns the running
:class:`ConsoleScene` (``.port`` for ``GET /api/v1/scene``, ``.stop()`` at shutdown).
"""

from __future__ import annotations

from .gangway import GangwayView
from .server import ConsoleScene, SceneCallbacks
from .wiring import start_scene

__all__ = ["ConsoleScene", "GangwayView", "SceneCallbacks", "start_scene"]
