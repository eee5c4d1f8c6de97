"""GET /health: 200 while the web service lives (whatever the real-time side does)."""

from __future__ import annotations

from fastapi import APIRouter

from ...models import Health
from ..deps import ContextDep

router = APIRouter(tags=["health"])


@router.get("/health", response_model=Health)
async def health(ctx: ContextDep) -> Health:
    return Health(link=ctx.session.link if ctx.session is not None else "STARTING")
