"""The panel in a renderer process of its own, apart from the 3-D view's iframe.

The panel (this server's origin) and viser's client (the same host on another port) are one
*site*, so a browser puts them in one renderer process, on one main thread: without a GPU,
every WebGL frame of the 3-D view then stalls the panel's readouts and charts. On SwiftShader
the panel's rAF p95 was 4230 ms that way and is 16.8 ms with this header (README, "Browser page
frame time"). ``Origin-Agent-Cluster: ?1`` asks for the panel's agent cluster to be keyed by
origin (port included): Chromium then gives the panel its own process, and the view's WebGL
work no longer runs on the panel's main thread.
"""

from __future__ import annotations

from starlette.types import ASGIApp, Message, Receive, Scope, Send

ORIGIN_AGENT_CLUSTER = (b"origin-agent-cluster", b"?1")


class OriginIsolationMiddleware:
    """Adds ``Origin-Agent-Cluster: ?1`` to every HTTP response (a plain ASGI middleware)."""

    def __init__(self, app: ASGIApp) -> None:
        self.app = app

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return

        async def send_with_header(message: Message) -> None:
            if message["type"] == "http.response.start":
                message["headers"] = [*message.get("headers", ()), ORIGIN_AGENT_CLUSTER]
            await send(message)

        await self.app(scope, receive, send_with_header)
