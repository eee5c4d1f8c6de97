"""Request guards that run before any route: the body limit (413) and the Origin check (403).

Both are plain ASGI middleware (no per-request task or body buffering), so they cost the
gangway control's poller nothing measurable and they also see WebSocket upgrades.
"""

from __future__ import annotations

import json
from collections.abc import Iterable

from starlette.types import ASGIApp, Message, Receive, Scope, Send

STATE_CHANGING = frozenset({"POST", "PUT", "PATCH", "DELETE"})


async def _send_json(send: Send, status: int, detail: str) -> None:
    body = json.dumps({"detail": detail}).encode()
    await send({"type": "http.response.start", "status": status,
                "headers": [(b"content-type", b"application/json"),
                            (b"content-length", str(len(body)).encode())]})
    await send({"type": "http.response.body", "body": body})


class BodyLimitMiddleware:
    """Refuse request bodies over ``max_bytes`` with 413, by Content-Length or as they stream.

    A chunked body that grows too large is answered with 413 at once; the app then sees the
    client disconnect, and whatever it still sends is dropped."""

    def __init__(self, app: ASGIApp, *, max_bytes: int) -> None:
        self.app = app
        self.max_bytes = max_bytes

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        headers = dict(scope["headers"])
        try:
            declared = int(headers.get(b"content-length", b"0"))
        except ValueError:
            declared = 0
        if declared > self.max_bytes:
            await _send_json(send, 413, f"request body over {self.max_bytes} bytes")
            return
        received = 0
        started = refused = False

        async def limited_receive() -> Message:
            nonlocal received, refused
            if refused:
                return {"type": "http.disconnect"}
            message = await receive()
            if message["type"] == "http.request":
                received += len(message.get("body", b""))
                if received > self.max_bytes:
                    refused = True
                    if not started:
                        await _send_json(send, 413, f"request body over {self.max_bytes} bytes")
                    return {"type": "http.disconnect"}
            return message

        async def tracking_send(message: Message) -> None:
            nonlocal started
            if refused:
                return
            started = started or message["type"] == "http.response.start"
            await send(message)

        try:
            await self.app(scope, limited_receive, tracking_send)
        except Exception:
            if not refused:
                raise


def _origin_of(scope: Scope) -> str | None:
    for key, value in scope["headers"]:
        if key == b"origin":
            return value.decode("latin-1")
    return None


def _own_origins(scope: Scope) -> set[str]:
    """The origins the page would have if it was served by us under the Host it asked for."""
    host = next((v.decode("latin-1") for k, v in scope["headers"] if k == b"host"), None)
    if host is None:
        return set()
    secure = scope.get("scheme") in ("https", "wss")
    return {f"{'https' if secure else 'http'}://{host}"}


class OriginCheckMiddleware:
    """State-changing requests and WebSocket upgrades from a browser page of another origin
    get 403 (a cross-site request forgery or a hostile page on the vessel LAN).

    Requests without ``Origin`` are not from a browser page (browsers always send it on
    cross-origin POST/PUT/DELETE and on WebSocket upgrades) and pass: tokens guard those.
    """

    def __init__(self, app: ASGIApp, *, allowed_origins: Iterable[str] = ()) -> None:
        self.app = app
        self.allowed = frozenset(allowed_origins)

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        checked = scope["type"] == "websocket" or (
            scope["type"] == "http" and scope["method"] in STATE_CHANGING
        )
        origin = _origin_of(scope) if checked else None
        if origin is None or origin in self.allowed or origin in _own_origins(scope):
            await self.app(scope, receive, send)
            return
        if scope["type"] == "websocket":
            await receive()  # websocket.connect
            await send({"type": "websocket.close", "code": 1008,
                        "reason": f"origin {origin} not allowed"})
            return
        await _send_json(send, 403, f"origin {origin!r} is not allowed to change state; "
                         "add it to console.auth.allowed_origins if it should be")
