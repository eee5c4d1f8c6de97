"""GET /status: the real-time status (sensors, contamination, counters, gate, recording,
source, points kept and dropped per scanner) plus the link and the stream's own figures."""

from __future__ import annotations

from typing import Any

from fastapi import APIRouter

from ...models import Status
from ..deps import ContextDep, ViewerDep

router = APIRouter(tags=["status"])


@router.get("/status", response_model=Status)
def get_status(ctx: ContextDep, _who: ViewerDep) -> Any:
    return ctx.status()
