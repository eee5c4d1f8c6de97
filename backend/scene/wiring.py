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


class _Principals:
    """Who unlocked the 3-D view: actor name → the backend's Principal (for the routes)."""

    def __init__(self, ctx: Any) -> None:
        self.ctx = ctx
        self.by_actor: dict[str, Any] = {}

    def authorize(self, token: str) -> str | None:
        from backend.core.auth import Role, verify_token

        who = verify_token(self.ctx.store, token)
        if who is None or not who.at_least(Role.operator):
            return None
        self.by_actor[who.actor] = who
        return who.actor


def _refusal(err: Exception) -> str:
    """The sentence of an HTTPException or a validation error, as the panel shows it."""
    detail = getattr(err, "detail", None)
    if isinstance(detail, str):
        return detail
    errors = detail if isinstance(detail, list) else getattr(err, "errors", lambda: None)()
    if isinstance(errors, list):
        return "; ".join(
            ".".join(str(p) for p in e.get("loc", ()) if p != "body") + ": " + str(e.get("msg"))
            for e in errors
        )
    return str(err)


def _write_boxes(ctx: Any, principals: _Principals):
    def write(scanner: str, boxes: list[dict[str, Any]], actor: str) -> Any:
        # The very function PUT /api/v1/boxes runs: same validation, command, store, event.
        from backend.api.routes.boxes import put_boxes
        from backend.models import BoxesIn

        try:
            body = BoxesIn(scanner=scanner, boxes=boxes)
            return put_boxes(body, who=principals.by_actor[actor], ctx=ctx)
        except Exception as err:
            raise ValueError(_refusal(err)) from None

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


def start_scene(app_state: Any) -> ConsoleScene:
    """Start the viser scene for the console (``app.state``, whose ``console`` is the
    ConsoleContext, or the context itself) and subscribe it to the session.

    Sets ``ctx.scene`` and ``ctx.viser_port``; the lifespan calls ``ctx.scene.stop()``.
    """
    ctx = getattr(app_state, "console", app_state)
    principals = _Principals(ctx)
    config = ctx.settings.config
    scene_cfg: ConsoleSceneConfig = config.console.scene
    scene = ConsoleScene(
        scene_cfg,
        host=ctx.settings.bind_host,
        callbacks=SceneCallbacks(
            write_boxes=_write_boxes(ctx, principals),
            set_landing_point=_set_landing_point(ctx),
            authorize=principals.authorize,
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
