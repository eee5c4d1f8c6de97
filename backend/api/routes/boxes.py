"""GET /boxes, PUT /boxes {scanner, boxes}, GET /boxes/export (TOML in the config format).

A change is validated (ScanBox: finite, ordered, 0.3 to 80 m, at most 16, one include at
least), sent to the real-time process (applied atomically at that scanner's next scan),
stored in console.sqlite (restored at every start of the real-time process) and logged as an
event by the real-time process (into the active recording too)."""

from __future__ import annotations

from typing import Any

from fastapi import APIRouter, HTTPException
from fastapi.responses import PlainTextResponse

from lru_core.config.preprocess import boxes_to_toml

from ...core.session import CommandError
from ...models import BoxesIn, BoxesOut
from ..deps import ContextDep, OperatorDep, ViewerDep

router = APIRouter(prefix="/boxes", tags=["boxes"])


def current_boxes(ctx: Any) -> dict[str, list[dict[str, Any]]]:
    """The boxes in force per scanner: as the real-time process reports them, with the
    operator's stored lists on top (they are what it was told)."""
    boxes: dict[str, list[dict[str, Any]]] = {}
    scene = ctx.session.latest_scene() if ctx.session is not None else None
    if scene is not None:
        boxes.update({k: list(v) for k, v in scene.boxes.items()})
    for scanner in ctx.known_scanners():
        boxes.setdefault(scanner, ctx.default_boxes(scanner))
    boxes.update(ctx.store.boxes())
    return dict(sorted(boxes.items()))


@router.get("", response_model=BoxesOut)
def get_boxes(ctx: ContextDep, _who: ViewerDep) -> Any:
    return {"scanners": current_boxes(ctx)}


@router.get("/export", response_class=PlainTextResponse,
            responses={200: {"content": {"application/toml": {}}}})
def export_boxes(ctx: ContextDep, _who: ViewerDep) -> PlainTextResponse:
    from lru_core.config.preprocess import ScanBox

    mapping = {s: [ScanBox.model_validate(b) for b in bs] for s, bs in current_boxes(ctx).items()}
    return PlainTextResponse(boxes_to_toml(mapping), media_type="application/toml",
                             headers={"Content-Disposition": 'attachment; filename="boxes.toml"'})


@router.put("", response_model=BoxesOut,
            responses={409: {"description": "the real-time process refused or is not attached"}})
def put_boxes(body: BoxesIn, who: OperatorDep, ctx: ContextDep) -> Any:
    scanners = ctx.known_scanners()
    if scanners and body.scanner not in scanners:
        raise HTTPException(422, [{"loc": ["body", "scanner"], "type": "value_error",
                                   "msg": f"unknown scanner {body.scanner!r}; the rig has "
                                   f"{', '.join(sorted(scanners))}"}])
    if ctx.session is None:
        raise HTTPException(503, "the console is starting")
    boxes = [b.model_dump(mode="json") for b in body.boxes]
    try:
        ctx.session.command("boxes", scanner=body.scanner, boxes=boxes, actor=who.actor)
    except CommandError as err:
        raise HTTPException(409, f"boxes of {body.scanner} not applied: {err}") from None
    ctx.store.set_boxes(body.scanner, boxes, actor=who.actor)  # the RT process logged it
    return {"scanners": current_boxes(ctx)}
