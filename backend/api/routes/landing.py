"""GET /landing, PUT|DELETE /landing/point and POST /landing/pick (operator), POST
/gangway/state (control).

``GET /landing`` is the landing assist's newest solution (:mod:`lru_core.assist`): the
landing point, per joint (telescope m, luff, slew, roll °) the required value, rate, σ,
limits, amber zone, margin, predicted extremes over ``warn_s``, state and reasons; the
verdict with its reasons and instant events; park assist (target pose, surge/sway/yaw
offsets); the sea state; the gangway's reported joints against the required ones. The same
object streams on ``/stream?channels=landing`` (``type`` ``lru.landing``) at 10 Hz.

``PUT /landing/point`` ``{x, y, z, snap}`` sets the landing point in L (m); with ``snap``
(default) it moves to the nearest landmark within ``assist.snap_radius_m`` and stays on it as
the map is refined. It is stored in the console state, logged as an event and written to the
active recording. ``POST /landing/pick`` ``{armed: true}`` arms the 3-D view: its next click
on the structure sets the point (the scan point or landmark nearest the click's ray, then
snapped as above), as the operator who armed it; it disarms after that click or
:data:`~backend.scene.server.PICK_TIMEOUT_S` (``{armed: false}`` cancels). ``GET
/landing/pick`` is its status, which the panel shows. ``POST /gangway/state`` lets the
gangway control report its actual joints and mode (stowed, manoeuvring, landed).

The service is started by this router's lifespan (FastAPI merges it into the app's, after
the session exists).
"""

from __future__ import annotations

import math
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager
from typing import Any, Literal

import numpy as np
from fastapi import APIRouter, FastAPI, HTTPException
from pydantic import BaseModel, ConfigDict, Field
from starlette.concurrency import run_in_threadpool

from ...assist import LandingService
from ..deps import ContextDep, ControlDep, OperatorDep, ViewerDep

MAX_COORDINATE_M = 200.0


@asynccontextmanager
async def lifespan(app: FastAPI) -> AsyncIterator[None]:
    ctx = app.state.console
    service = LandingService(ctx)
    await run_in_threadpool(service.start)
    ctx.extras["landing"] = service
    # The 3-D view's click sets the point through the same function as PUT /landing/point.
    ctx.extras["set_landing_point"] = lambda point, actor: service.set_point(point, actor)
    try:
        yield
    finally:
        ctx.extras.pop("set_landing_point", None)
        ctx.extras.pop("landing", None)
        await run_in_threadpool(service.stop)


router = APIRouter(tags=["landing"], lifespan=lifespan)


class LandingPointIn(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)

    x: float = Field(ge=-MAX_COORDINATE_M, le=MAX_COORDINATE_M, description="L x, m")
    y: float = Field(ge=-MAX_COORDINATE_M, le=MAX_COORDINATE_M, description="L y, m")
    z: float = Field(ge=-MAX_COORDINATE_M, le=MAX_COORDINATE_M, description="L z, m")
    snap: bool = Field(True, description="Snap to the nearest landmark within snap_radius_m.")


class GangwayStateIn(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)

    telescope_m: float = Field(ge=0.0, le=100.0)
    luff_deg: float = Field(ge=-90.0, le=90.0)
    slew_deg: float = Field(ge=-180.0, le=180.0)
    roll_deg: float = Field(ge=-90.0, le=90.0)
    mode: Literal["stowed", "manoeuvring", "landed"]


class LandingPickIn(BaseModel):
    model_config = ConfigDict(extra="forbid")

    armed: bool = Field(description="true: the next click in the 3-D view sets the point; "
                                    "false: cancel.")


def _scene(ctx: Any) -> Any:
    scene = ctx.scene
    if scene is None or not hasattr(scene, "arm_landing_pick"):
        raise HTTPException(409, "the 3-D view is not running in this console: type the point")
    return scene


def _service(ctx: Any) -> LandingService:
    service = ctx.extras.get("landing")
    if service is None:
        raise HTTPException(503, "the landing assist is starting")
    return service


@router.get("/landing")
def get_landing(ctx: ContextDep, _who: ViewerDep) -> dict[str, Any]:
    return _service(ctx).latest()


@router.put("/landing/point")
def put_landing_point(body: LandingPointIn, who: OperatorDep, ctx: ContextDep) -> dict[str, Any]:
    record = _service(ctx).set_point((body.x, body.y, body.z), who.actor, snap=body.snap)
    return {"point": record}


@router.delete("/landing/point", status_code=204)
def delete_landing_point(who: OperatorDep, ctx: ContextDep) -> None:
    _service(ctx).clear_point(who.actor)


@router.get("/landing/pick")
def get_landing_pick(ctx: ContextDep, _who: ViewerDep) -> dict[str, Any]:
    return _scene(ctx).landing_pick_status()


@router.post("/landing/pick", responses={409: {"description": "no 3-D view in this console"}})
def post_landing_pick(body: LandingPickIn, who: OperatorDep, ctx: ContextDep) -> dict[str, Any]:
    scene = _scene(ctx)
    _service(ctx)  # the click must have somewhere to go
    if body.armed:
        status = scene.arm_landing_pick(who.actor)
        ctx.events.record(
            "landing_pick", f"landing pick armed: the next click in the 3-D view sets the "
            f"landing point (for {status['timeout_s']:.0f} s)", actor=who.actor,
            data={"armed": True, "timeout_s": status["timeout_s"]})
        return status
    was_armed = scene.landing_pick_status()["armed"]
    status = scene.disarm_landing_pick("cancelled")
    if was_armed:
        ctx.events.record("landing_pick", "landing pick cancelled", actor=who.actor,
                          data={"armed": False})
    return status


@router.post("/gangway/state")
def post_gangway_state(body: GangwayStateIn, who: ControlDep, ctx: ContextDep) -> dict[str, Any]:
    joints = np.array([body.telescope_m, math.radians(body.luff_deg),
                       math.radians(body.slew_deg), math.radians(body.roll_deg)])
    _service(ctx).report_gangway(joints, body.mode, who.actor)
    return {"accepted": True, "mode": body.mode}
