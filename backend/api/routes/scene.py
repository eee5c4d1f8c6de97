"""GET /scene: where the panel finds the 3-D view (viser runs its own server)."""

from __future__ import annotations

from fastapi import APIRouter

from ...models import Scene
from ..deps import ContextDep, ViewerDep

router = APIRouter(tags=["scene"])


@router.get("/scene", response_model=Scene)
def get_scene(ctx: ContextDep, _who: ViewerDep) -> Scene:
    return Scene(viser_port=ctx.viser_port)
