"""``start_scene``: build the :class:`ConsoleScene` for a console app and plug it in.

Called by ``create_app``'s lifespan with the app's :class:`backend.core.context.ConsoleContext`
once the session exists. It subscribes the scene to the session's "scene" frames and gives the
3-D view the same write paths the REST routes use, as the actor whose operator token unlocked
the view.
"""

from __future__ import annotations

import logging
from typing import Any

from lru_core.config.console import ConsoleSceneConfig

from .server import ConsoleScene, SceneCallbacks

log = logging.getLogger(__name__)


def _authorize(ctx: Any):
    def authorize(token: str) -> str | None:
        from backend.core.auth import Role, verify_token

        who = verify_token(ctx.store, token)
        return who.actor if who is not None and who.at_least(Role.operator) else None

    return authorize


def _write_boxes(ctx: Any):
    def write(scanner: str, boxes: list[dict[str, Any]], actor: str) -> Any:
        from backend.core import boxes as boxes_core

        return boxes_core.apply_boxes(ctx, scanner, boxes, actor=actor)

    return write


def _set_landing_point(ctx: Any):
    def set_point(point: tuple[float, float, float], actor: str) -> Any:
        setter = ctx.extras.get("set_landing_point") if hasattr(ctx, "extras") else None
        if setter is not None:  # the landing assist's own store, when it is wired in
            return setter(point, actor)
        x, y, z = point
        ctx.events.record(
            "landing_point", f"landing point set at x {x:.2f}, y {y:.2f}, z {z:.2f} m (L)",
            actor=actor, data={"point_l": list(point)},
        )
        return None

    return set_point


def scene_projections(config: Any) -> dict[str, str]:
    """Scanner name → levelled plane ("xy"/"xz") where the config fixes it."""
    out: dict[str, str] = {}
    try:
        for name, sc in config.pipeline.preprocess.scanners.items():
            if getattr(sc, "projection", "auto") in ("xy", "xz"):
                out[name] = sc.projection
    except AttributeError:
        pass
    return out


def start_scene(ctx: Any) -> ConsoleScene:
    """Start the viser scene for the console context ``ctx`` and subscribe it to the session.

    Sets ``ctx.scene`` and ``ctx.viser_port``; the lifespan calls ``ctx.scene.stop()``.
    """
    config = ctx.settings.config
    scene_cfg: ConsoleSceneConfig = config.console.scene
    scene = ConsoleScene(
        scene_cfg,
        host=ctx.settings.bind_host,
        callbacks=SceneCallbacks(
            write_boxes=_write_boxes(ctx),
            set_landing_point=_set_landing_point(ctx),
            authorize=_authorize(ctx),
        ),
        projections=scene_projections(config),
    )
    scene.start()
    if ctx.session is not None:
        unsubscribe = ctx.session.add_listener(scene.listener)
        ctx.extras["scene_unsubscribe"] = unsubscribe
    ctx.scene = scene
    ctx.viser_port = scene.port
    log.info("3-D scene on port %s", scene.port)
    return scene
