"""POST /reference/reset: take a new reference (position and heading zero from now on). The
output gate goes off (the real-time process's rule) and it is an event. Control role: it
changes what the telegrams mean."""

from __future__ import annotations

from typing import Any

from fastapi import APIRouter, HTTPException

from ...core.session import CommandError
from ...models import CommandResult
from ..deps import ControlDep, SessionDep

router = APIRouter(prefix="/reference", tags=["reference"])


@router.post("/reset", response_model=CommandResult,
             responses={409: {"description": "refused or not attached"}})
def reset_reference(who: ControlDep, session: SessionDep) -> Any:
    try:
        result = session.command("reset_reference", actor=who.actor)
    except CommandError as err:
        raise HTTPException(409, f"reference not reset: {err}") from None
    return {"ok": True, **(result or {})}
