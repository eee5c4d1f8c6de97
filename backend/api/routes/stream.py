"""WS /stream?channels=pose,status,scans,detections,events&rate_hz=: live frames.

``lru.state`` frames at the output rate (100 Hz) unless ``rate_hz`` decimates them. Auth as
for reads (token by ``Authorization`` header, ``?token=`` or the login cookie); the Origin of
the upgrade is checked by the middleware. Bad credentials refuse the upgrade (HTTP 403); bad
parameters close the socket with 1008 and a reason naming the parameter; too many clients close it with 1013 (try again later)."""

from __future__ import annotations

import asyncio
import contextlib
import math

from fastapi import APIRouter, HTTPException, WebSocket, WebSocketDisconnect

from ...core.auth import Role
from ..deps import check_role, principal_of
from ..stream import CHANNELS, DEFAULT_CHANNELS, StreamClient

router = APIRouter(tags=["stream"])


def _parse(ws: WebSocket) -> tuple[frozenset[str], float | None]:
    raw = ws.query_params.get("channels")
    channels = frozenset(c.strip() for c in raw.split(",") if c.strip()) if raw else frozenset(
        DEFAULT_CHANNELS)
    unknown = channels - set(CHANNELS)
    if unknown or not channels:
        raise ValueError(f"channels: unknown {', '.join(sorted(unknown)) or '(empty)'}; "
                         f"choose from {','.join(CHANNELS)}")
    rate = ws.query_params.get("rate_hz")
    rate_hz = None
    if rate is not None:
        try:
            rate_hz = float(rate)
        except ValueError:
            raise ValueError("rate_hz: must be a number of Hz") from None
        if not (math.isfinite(rate_hz) and 0.0 < rate_hz <= 1000.0):
            raise ValueError("rate_hz: must be > 0 and <= 1000")
    return channels, rate_hz


@router.websocket("/stream")
async def stream(ws: WebSocket) -> None:
    ctx = ws.app.state.console
    try:
        check_role(principal_of(ws, ctx), Role.viewer, ctx)
    except HTTPException as err:
        await ws.close(code=1008, reason=str(err.detail)[:120])
        return
    try:
        channels, rate_hz = _parse(ws)
    except ValueError as err:
        await ws.accept()  # accepted first, so the client reads the reason
        await ws.close(code=1008, reason=str(err)[:120])
        return
    hub = ctx.hub
    await ws.accept()
    if hub is None or hub.full():
        await ws.close(code=1013, reason="too many stream clients; try again later")
        return
    client = StreamClient(hub, channels, rate_hz, ws.send_text)
    hub.add(client)
    sender = asyncio.create_task(client.run())
    try:
        # The client sends nothing we need; reading notices its going away at once.
        receiver = asyncio.create_task(_drain(ws))
        done, _ = await asyncio.wait({sender, receiver}, return_when=asyncio.FIRST_COMPLETED)
        for task in (sender, receiver):
            task.cancel()
        await asyncio.gather(sender, receiver, return_exceptions=True)
    finally:
        hub.remove(client)
        with contextlib.suppress(Exception):
            await ws.close()


async def _drain(ws: WebSocket) -> None:
    with contextlib.suppress(WebSocketDisconnect):
        while True:
            message = await ws.receive()
            if message["type"] == "websocket.disconnect":
                return
