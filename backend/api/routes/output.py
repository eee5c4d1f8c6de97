"""POST /output {enabled}: the output gate (control role). The real-time process enforces
the rules: on only while the status is OK; off by itself after console.output.drop_after_s out
of OK or on a reference reset. Each change is an event."""

from __future__ import annotations

from fastapi import APIRouter, HTTPException

from ...core.session import CommandError
from ...models import OutputIn, OutputOut
from ..deps import ContextDep, ControlDep, SessionDep

router = APIRouter(tags=["output"])


@router.post("/output", response_model=OutputOut,
             responses={409: {"description": "refused (status not OK, or no link)"}})
def set_output(body: OutputIn, who: ControlDep, session: SessionDep,
               ctx: ContextDep) -> OutputOut:
    word = "on" if body.enabled else "off"
    try:
        session.command("output", enabled=body.enabled, actor=who.actor)
    except CommandError as err:
        ctx.events.record("gate", f"output gate {word} refused: {err}", actor=who.actor,
                          data={"enabled": body.enabled, "refused": str(err)},
                          to_recording=False)
        raise HTTPException(409, f"output gate not switched {word}: {err}") from None
    return OutputOut(output_enabled=body.enabled)
