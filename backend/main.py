"""The console web process: ``create_app(settings)`` and its lifespan.

The lifespan owns the :class:`~backend.core.session.ConsoleSession` (which attaches to, or
spawns, the real-time process), the stream hub, the 3-D scene (if ``backend.scene`` provides
``start_scene``) and a watch task: it restores the stored boxes into every new real-time
process and closes the list entry of a recording whose writer stopped (the real-time process
itself stops a recording on low disk space, so that works with this process dead too). Nothing here is on the telegram path: the real-time process sends
telegrams whether this process is slow, busy or dead.
"""

from __future__ import annotations

import asyncio
import contextlib
import importlib
import logging
import sys
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager
from pathlib import Path
from typing import Any

import math

from fastapi import FastAPI, Request
from fastapi.encoders import jsonable_encoder
from fastapi.exceptions import RequestValidationError
from fastapi.openapi.docs import get_swagger_ui_html
from fastapi.responses import HTMLResponse, JSONResponse
from fastapi.staticfiles import StaticFiles
from starlette.concurrency import run_in_threadpool

from .api.isolation import OriginIsolationMiddleware
from .api.main import api_router
from .api.security import BodyLimitMiddleware, OriginCheckMiddleware
from .api.stream import StreamHub
from .core.auth import LoginLimiter, is_loopback
from .core.context import ConsoleContext
from .core.events import EventLog
from .core.recordings import Recordings
from .core.settings import ConsoleSettings
from .core.state_store import StateStore

log = logging.getLogger(__name__)

FRONTEND_DIR = Path(__file__).resolve().parents[1] / "frontend"
WATCH_PERIOD_S = 0.25


class ConsoleStartError(RuntimeError):
    """The console must not start as configured; the message says what to do."""


def _check_bind(settings: ConsoleSettings, store: StateStore) -> None:
    host = settings.bind_host
    if not is_loopback(host) and not store.has_tokens():
        hint = f" --config {settings.config_path}" if settings.config_path else ""
        raise ConsoleStartError(
            f"refusing to serve on {host} (reachable from the network) without any API token "
            f"in {store.path}: add one first, e.g.\n"
            f"    lru console token add bridge --role control{hint}\n"
            "or bind to 127.0.0.1 (the default)."
        )


def _session_command(ctx: ConsoleContext):
    def command(name: str, /, **args: Any) -> dict:
        if ctx.session is None:
            raise RuntimeError("the real-time process is not attached")
        return ctx.session.command(name, **args)

    return command


def _restore_boxes(ctx: ConsoleContext) -> None:
    for scanner, boxes in ctx.store.boxes().items():
        try:
            ctx.session.command("boxes", scanner=scanner, boxes=boxes)
        except Exception as err:
            log.warning("stored boxes of %s not restored: %s", scanner, err)
            ctx.events.record("boxes", f"stored boxes of {scanner} not restored: {err}",
                              actor=None, to_recording=False)


async def _watch(ctx: ConsoleContext) -> None:
    """Restore boxes into each new real-time process; keep the recordings list honest."""
    last_pid: int | None = None
    last_link: str | None = None
    while True:
        await asyncio.sleep(WATCH_PERIOD_S)
        session = ctx.session
        try:
            link = session.link
            if link != last_link:
                if last_link is not None:
                    ctx.events.record("link", f"real-time process link {last_link} -> {link}",
                                      actor=None, data={"from": last_link, "to": link},
                                      to_recording=False)
                last_link = link
            if link != "ATTACHED":
                continue
            status = session.status()
            pid = status.get("rt_pid")
            if pid is not None and pid != last_pid:
                await run_in_threadpool(_restore_boxes, ctx)
                last_pid = pid
            await run_in_threadpool(ctx.recordings.reconcile, status)
        except asyncio.CancelledError:
            raise
        except Exception:
            log.exception("console watch step failed")


def _start_scene(ctx: ConsoleContext, app: FastAPI) -> None:
    try:
        scene_module = importlib.import_module("backend.scene")
    except ModuleNotFoundError:
        return
    start_scene = getattr(scene_module, "start_scene", None)
    if start_scene is None:
        return
    ctx.scene = start_scene(app.state)
    port = getattr(ctx.scene, "port", None)
    if port is None and hasattr(ctx.scene, "get_port"):
        port = ctx.scene.get_port()
    ctx.viser_port = port


def _stop_scene(ctx: ConsoleContext) -> None:
    if ctx.scene is not None and hasattr(ctx.scene, "stop"):
        with contextlib.suppress(Exception):
            ctx.scene.stop()


@asynccontextmanager
async def lifespan(app: FastAPI) -> AsyncIterator[None]:
    from .core.session import ConsoleSession

    ctx: ConsoleContext = app.state.console
    settings = ctx.settings
    previous_switch_interval = sys.getswitchinterval()
    sys.setswitchinterval(settings.config.console.gil_switch_interval_s)
    ctx.session = ConsoleSession(settings.config, source=settings.source,
                                 config_path=settings.config_path,
                                 loop=asyncio.get_running_loop())
    ctx.events.session = ctx.session
    await run_in_threadpool(ctx.session.start)
    hub = StreamHub(max_clients=settings.config.console.stream.max_clients,
                    status_rate_hz=settings.config.console.stream.status_rate_hz,
                    status=ctx.status)
    hub.start(asyncio.get_running_loop())
    ctx.hub = hub
    unsubscribe = [
        ctx.session.add_listener(hub.on_channel),
        ctx.session.add_listener(
            lambda kind, payload: ctx.events.from_realtime(payload) if kind == "event" else None),
        ctx.events.subscribe(hub.on_event),
    ]
    await run_in_threadpool(_start_scene, ctx, app)
    watch = asyncio.create_task(_watch(ctx))
    try:
        yield
    finally:
        watch.cancel()
        await asyncio.gather(watch, return_exceptions=True)
        for fn in unsubscribe:
            with contextlib.suppress(Exception):
                fn()
        await hub.stop()
        await run_in_threadpool(_stop_scene, ctx)
        await run_in_threadpool(ctx.session.stop,
                                stop_realtime=settings.stop_realtime_on_exit)
        ctx.events.session = None
        ctx.events.close()
        ctx.store.close()
        sys.setswitchinterval(previous_switch_interval)


def _offline_docs(app: FastAPI) -> None:
    """Swagger UI from the installed swagger-ui-bundle: a vessel LAN has no CDN."""
    import swagger_ui_bundle

    app.mount("/api/docs/assets", StaticFiles(directory=swagger_ui_bundle.swagger_ui_path),
              name="swagger-assets")

    @app.get("/api/docs", include_in_schema=False)
    async def docs() -> HTMLResponse:
        return get_swagger_ui_html(
            openapi_url=app.openapi_url or "/api/openapi.json", title="LRU console API v1",
            swagger_js_url="/api/docs/assets/swagger-ui-bundle.js",
            swagger_css_url="/api/docs/assets/swagger-ui.css",
            swagger_favicon_url="/api/docs/assets/favicon-32x32.png",
        )


def _json_safe(value: Any) -> Any:
    """Non-finite floats as their names: JSON has no NaN, and the 422 echoes the input."""
    if isinstance(value, float) and not math.isfinite(value):
        return str(value)
    if isinstance(value, dict):
        return {k: _json_safe(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_json_safe(v) for v in value]
    return value


async def _validation_error(_request: Request, exc: Exception) -> JSONResponse:
    """FastAPI's 422, naming the field, also when the body held NaN or Infinity (which
    Python's JSON reader accepts and the default handler then fails to encode: a 500)."""
    assert isinstance(exc, RequestValidationError)
    return JSONResponse(status_code=422,
                        content={"detail": _json_safe(jsonable_encoder(exc.errors()))})


def create_app(settings: ConsoleSettings) -> FastAPI:
    """The console app (the lifespan starts the session when the server starts).

    Raises :class:`ConsoleStartError` for a network bind without any token."""
    cfg = settings.config.console
    store = StateStore(settings.state_dir)
    try:
        _check_bind(settings, store)
    except ConsoleStartError:
        store.close()
        raise
    events = EventLog(store)
    ctx = ConsoleContext(settings=settings, store=store, events=events,
                         limiter=LoginLimiter(cfg.auth.login_attempts_per_minute))
    ctx.recordings = Recordings(store, events, settings.recordings_dir,
                                min_free_gb=cfg.min_free_gb, command=_session_command(ctx))
    app = FastAPI(
        title="LRU console", version="1",
        summary="LiDAR Reference Unit: REST and WebSocket contract v1",
        docs_url=None, redoc_url=None, openapi_url="/api/openapi.json", lifespan=lifespan,
    )
    app.state.console = ctx
    app.add_exception_handler(RequestValidationError, _validation_error)
    _offline_docs(app)
    app.include_router(api_router)
    app.add_middleware(OriginCheckMiddleware, allowed_origins=cfg.auth.allowed_origins)
    app.add_middleware(BodyLimitMiddleware, max_bytes=cfg.max_body_bytes)
    app.add_middleware(OriginIsolationMiddleware)
    if FRONTEND_DIR.is_dir():
        app.mount("/", StaticFiles(directory=FRONTEND_DIR, html=True), name="frontend")
    return app
