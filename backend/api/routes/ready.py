"""GET /ready: 200 only while the real-time process is attached, every sensor is up and the
status is OK; 503 with the reasons otherwise (what the gangway control waits for)."""

from __future__ import annotations

from typing import Any

from fastapi import APIRouter
from fastapi.responses import JSONResponse

from ...models import Ready
from ..deps import ContextDep

router = APIRouter(tags=["health"])


def readiness(status: dict[str, Any]) -> Ready:
    reasons: list[str] = []
    if status.get("link") != "ATTACHED":
        reasons.append(f"real-time process link is {status.get('link')}")
    pose_status = status.get("status")
    if pose_status != "OK":
        reasons.append(f"status is {pose_status or 'unknown (no output yet)'}")
    sensors = status.get("sensors") or {}
    if status.get("link") == "ATTACHED" and not sensors:
        reasons.append("no sensor reports yet")
    for name, sensor in sorted(sensors.items()):
        if isinstance(sensor, dict) and sensor.get("down"):
            reasons.append(f"sensor {name} is down")
    return Ready(ready=not reasons, status=pose_status, reasons=reasons)


@router.get("/ready", response_model=Ready, responses={503: {"model": Ready}})
def ready(ctx: ContextDep) -> Any:
    result = readiness(ctx.status())
    if result.ready:
        return result
    return JSONResponse(result.model_dump(), status_code=503)
