"""POST /replay {action: play|pause|seek, t, speed}: control of a replay source (operator)."""

from __future__ import annotations

from typing import Any

from fastapi import APIRouter, HTTPException

from ...core.session import CommandError
from ...models import CommandResult, ReplayIn
from ..deps import ContextDep, OperatorDep, SessionDep

router = APIRouter(tags=["replay"])


@router.post("/replay", response_model=CommandResult,
             responses={409: {"description": "the source is not a replay, or refused"}})
def control_replay(body: ReplayIn, who: OperatorDep, session: SessionDep,
                   ctx: ContextDep) -> Any:
    kind = getattr(ctx.settings.source, "kind", None)
    if kind != "replay":
        raise HTTPException(409, f"the console runs a {kind} source; replay control needs "
                            "lru console --replay REC.sqlite")
    try:
        result = session.command("replay", action=body.action, t=body.t, speed=body.speed,
                                 actor=who.actor)
    except CommandError as err:
        raise HTTPException(409, f"replay {body.action} refused: {err}") from None
    return {"ok": True, **(result or {})}
