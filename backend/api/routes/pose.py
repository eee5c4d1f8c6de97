"""GET /pose: the latest output, in the JSON telegram's fields (lru.state v1)."""

from __future__ import annotations

from typing import Any

from fastapi import APIRouter, HTTPException

from ...models import Pose
from ..deps import SessionDep, ViewerDep

router = APIRouter(tags=["pose"])


@router.get("/pose", response_model=Pose, responses={503: {"description": "no output yet"}})
def get_pose(session: SessionDep, _who: ViewerDep) -> Any:
    state = session.latest_state()
    if state is None:
        raise HTTPException(503, f"no output yet (link {session.link})")
    return {k: v for k, v in state.items() if k != "t_arrival_monotonic"}
