"""GET /scene/points?scanner=: a scanner's latest points in its box frames, for the panel's
box editor (the top view it draws boxes on). Part of the 3-D scene (issue 9)."""

from __future__ import annotations

from typing import Annotated, Any

import numpy as np
from fastapi import APIRouter, HTTPException, Query

from ...scene import geometry
from ...scene.wiring import scene_projections
from ..deps import ContextDep, ViewerDep

router = APIRouter(tags=["scene"])

MAX_POINTS = 1500


@router.get("/scene/points")
def scene_points(
    ctx: ContextDep,
    _who: ViewerDep,
    scanner: Annotated[str, Query(min_length=1, max_length=64)],
) -> dict[str, Any]:
    """``{scanner, t, second_axis, vessel: [[x, second]...], target: [...], point_class}``
    (m, rounded to 1 cm; at most 1500 points, evenly thinned)."""
    frame = ctx.session.latest_scene() if ctx.session is not None else None
    if frame is None:
        return {"scanner": scanner, "t": None, "second_axis": geometry.second_axis(scanner),
                "vessel": [], "target": [], "point_class": []}
    sc = frame.scanners.get(scanner)
    if sc is None:
        raise HTTPException(404, f"no scanner {scanner!r} in the scene; it has "
                            f"{', '.join(sorted(frame.scanners)) or 'none'}")
    axis = geometry.second_axis(scanner, scene_projections(ctx.settings.config).get(scanner))
    pos, rpy = geometry.state_pose(frame.state)
    pts = np.asarray(sc.points_l, dtype=np.float64).reshape(-1, 3)
    cls = np.asarray(sc.point_class, dtype=np.uint8).reshape(-1)
    if pts.shape[0] > MAX_POINTS:
        idx = np.linspace(0, pts.shape[0] - 1, MAX_POINTS).astype(int)
        pts, cls = pts[idx], cls[idx]
    vessel, target = geometry.plane_coordinates(pts, axis, pos, float(rpy[2]))
    return {
        "scanner": scanner, "t": sc.t, "second_axis": axis,
        "vessel": np.round(vessel, 2).tolist(), "target": np.round(target, 2).tolist(),
        "point_class": cls.tolist(),
    }
