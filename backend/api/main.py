"""The REST and WebSocket contract v1: every router under ``/api/v1``.

Add a resource by adding its module to :data:`ROUTERS` (the scene and assist routers of the
panel go here too)."""

from __future__ import annotations

from fastapi import APIRouter

from .routes import (
    auth, boxes, events, health, landing, output, pose, ready, recordings, reference, replay,
    scene, scene_points, status, stream,
)

API_PREFIX = "/api/v1"

ROUTERS = [
    health.router, ready.router, status.router, pose.router, stream.router, boxes.router,
    output.router, recordings.router, replay.router, events.router, auth.router, scene.router,
    reference.router, scene_points.router, landing.router,
]

api_router = APIRouter(prefix=API_PREFIX)
for _router in ROUTERS:
    api_router.include_router(_router)
