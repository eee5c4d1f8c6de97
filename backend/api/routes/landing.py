"""GET /landing, PUT|DELETE /landing/point (operator), POST /gangway/state (control).

``GET /landing`` is the landing assist's newest solution (:mod:`lru_core.assist`): the
landing point, per joint (telescope m, luff, slew, roll °) the required value, rate, σ,
limits, amber zone, margin, predicted extremes over ``warn_s``, state and reasons; the
verdict with its reasons and instant events; park assist (target pose, surge/sway/yaw
offsets); the sea state; the gangway's reported joints against the required ones. The same
object streams on ``/stream?channels=landing`` (``type`` ``lru.landing``) at 10 Hz.

``PUT /landing/point`` ``{x, y, z, snap}`` sets the landing point in L (m); with ``snap``
(default) it moves to the nearest landmark within ``assist.snap_radius_m`` and stays on it as
the map is refined. It is stored in the console state, logged as an event and written to the
active recording. ``POST /gangway/state`` lets the gangway control report its actual joints
and mode (stowed, manoeuvring, landed).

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


@router.post("/gangway/state")
def post_gangway_state(body: GangwayStateIn, who: ControlDep, ctx: ContextDep) -> dict[str, Any]:
    joints = np.array([body.telescope_m, math.radians(body.luff_deg),
                       math.radians(body.slew_deg), math.radians(body.roll_deg)])
    _service(ctx).report_gangway(joints, body.mode, who.actor)
    return {"accepted": True, "mode": body.mode}
