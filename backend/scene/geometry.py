"""Pure geometry for the 3-D scene: ray picking, arc circles, box placement, outlines.

No viser here, so every function is testable on plain arrays. Frames as in
:mod:`lru_core.frames`: L is the level frame fixed to the target, B the LRU body frame.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np
from numpy.typing import NDArray

from lru_core.frames import rpy_to_matrix

BOX_THICKNESS_M = 1.0
"""Extent of a (2-D) scan box across its scanner's plane when drawn in 3-D, m."""


def nearest_to_ray(
    points: NDArray[np.floating], origin: Any, direction: Any, *, max_distance_m: float = 0.5
) -> int | None:
    """Index of the point closest to a ray (in front of its origin), or None.

    Args:
        points: (N, 3) candidate points, m.
        origin: (3,) ray origin, m, same frame.
        direction: (3,) ray direction (any length).
        max_distance_m: points farther than this from the ray are never picked.
    """
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    if pts.shape[0] == 0:
        return None
    o = np.asarray(origin, dtype=np.float64)
    d = np.asarray(direction, dtype=np.float64)
    norm = float(np.linalg.norm(d))
    if not math.isfinite(norm) or norm == 0.0:
        return None
    d = d / norm
    rel = pts - o
    along = rel @ d
    perp = np.linalg.norm(rel - along[:, None] * d, axis=1)
    perp[along <= 0.0] = np.inf  # behind the camera
    i = int(np.argmin(perp))
    return i if perp[i] <= max_distance_m else None


def circle_segments(arcs: NDArray[np.floating], *, n: int = 32) -> NDArray[np.float32]:
    """(M·n, 2, 3) line segments drawing each arc row (centre xyz, radius, normal xyz) as a
    full circle at its fitted radius."""
    arcs = np.asarray(arcs, dtype=np.float64).reshape(-1, 7)
    centre, radius, normal = arcs[:, :3], arcs[:, 3:4], arcs[:, 4:7].copy()
    length = np.linalg.norm(normal, axis=1, keepdims=True)
    normal = np.divide(normal, length, out=np.tile([0.0, 0.0, 1.0], (len(arcs), 1)),
                       where=length > 0)
    # Any vector off the normal spans the circle's plane with it; x unless nearly parallel.
    helper = np.zeros_like(normal)
    helper[np.abs(normal[:, 0]) < 0.9, 0] = 1.0
    helper[np.abs(normal[:, 0]) >= 0.9, 1] = 1.0
    u = np.cross(normal, helper)
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    v = np.cross(normal, u)
    ang = np.linspace(0.0, 2.0 * math.pi, n + 1)
    ring = (centre[:, None, :] + radius[:, None, :]
            * (np.cos(ang)[None, :, None] * u[:, None, :]
               + np.sin(ang)[None, :, None] * v[:, None, :]))  # (M, n+1, 3)
    out = np.empty((len(arcs), n, 2, 3), dtype=np.float32)
    out[:, :, 0] = ring[:, :-1]
    out[:, :, 1] = ring[:, 1:]
    return out.reshape(-1, 2, 3)


def wxyz_from_rpy(roll: float, pitch: float, yaw: float) -> NDArray[np.float64]:
    """Quaternion (w, x, y, z) of the ZYX Euler angles (rad), R = Rz(yaw) Ry(pitch) Rx(roll)."""
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    return np.array([
        cr * cp * cy + sr * sp * sy,
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
    ])


def state_pose(state: Mapping[str, Any] | None) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """(position of B in L (3,), rpy in rad (3,)) from an ``lru.state`` dict; zeros when
    missing or not finite. L's origin is B's reference position, so x, y, z are B in L."""
    if not state:
        return np.zeros(3), np.zeros(3)

    def num(key: str) -> float:
        v = state.get(key)
        return float(v) if isinstance(v, (int, float)) and math.isfinite(v) else 0.0

    pos = np.array([num("x"), num("y"), num("z")])
    rpy = np.deg2rad([num("roll_deg"), num("pitch_deg"), num("yaw_deg")])
    return pos, rpy


def second_axis(scanner: str, projection: str | None = None) -> str:
    """'y' for a scanner whose levelled plane is xy (horizontal), 'z' for xz (vertical)."""
    if projection in ("xy", "xz"):
        return projection[1]
    return "z" if scanner.lower().startswith("vert") else "y"


def box_placement(
    box: Mapping[str, Any], axis: str, pos_b: NDArray[np.float64], yaw: float
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """(centre in L, dimensions, wxyz) of a ScanBox drawn as a 3-D box.

    A "vessel" box lives in the scanner's levelled plane relative to B's origin, with the
    heading removed for a horizontal scanner (lru_core.preprocess); a "target" box is fixed
    in L. Across the plane the box is :data:`BOX_THICKNESS_M` thick, centred on B's origin.
    """
    a0, a1 = float(box["x_min_m"]), float(box["x_max_m"])
    b0, b1 = float(box["second_min_m"]), float(box["second_max_m"])
    ca, cb = (a0 + a1) / 2, (b0 + b1) / 2
    if axis == "y":
        local = np.array([ca, cb, 0.0])
        dims = np.array([a1 - a0, b1 - b0, BOX_THICKNESS_M])
    else:
        local = np.array([ca, 0.0, cb])
        dims = np.array([a1 - a0, BOX_THICKNESS_M, b1 - b0])
    if box.get("frame", "vessel") == "target":
        centre = local.copy()
        if axis == "y":
            centre[2] = pos_b[2]
        else:
            centre[1] = pos_b[1]
        return centre, dims, np.array([1.0, 0.0, 0.0, 0.0])
    heading = yaw if axis == "y" else 0.0
    centre = pos_b + rpy_to_matrix(0.0, 0.0, heading) @ local
    return centre, dims, wxyz_from_rpy(0.0, 0.0, heading)


def box_moved_to(
    box: Mapping[str, Any], axis: str, centre_l: Any, pos_b: NDArray[np.float64], yaw: float
) -> dict[str, Any]:
    """The ScanBox dict of ``box`` with its centre moved to ``centre_l`` (in L), size kept:
    the inverse of :func:`box_placement` for a gizmo drag. Values rounded to 1 cm."""
    c = np.asarray(centre_l, dtype=np.float64)
    if box.get("frame", "vessel") == "target":
        local = c
    else:
        heading = yaw if axis == "y" else 0.0
        local = rpy_to_matrix(0.0, 0.0, heading).T @ (c - pos_b)
    ca = float(local[0])
    cb = float(local[1] if axis == "y" else local[2])
    half_a = (float(box["x_max_m"]) - float(box["x_min_m"])) / 2
    half_b = (float(box["second_max_m"]) - float(box["second_min_m"])) / 2
    out = dict(box)
    out.update(
        x_min_m=round(ca - half_a, 2), x_max_m=round(ca + half_a, 2),
        second_min_m=round(cb - half_b, 2), second_max_m=round(cb + half_b, 2),
    )
    return out


def stern_outline(*, beam_m: float = 8.0, length_m: float = 12.0, lru_setback_m: float = 0.6,
                  deck_height_m: float = -1.5) -> NDArray[np.float32]:
    """(K, 2, 3) segments of a simple stern-first vessel outline in B: the transom across
    the beam just ahead of the LRU (toward the target, +x) and the two sides running aft."""
    x_t = lru_setback_m
    half = beam_m / 2
    z = deck_height_m
    corners = [
        (x_t - length_m, half), (x_t - 0.6, half), (x_t, half - 0.6), (x_t, -half + 0.6),
        (x_t - 0.6, -half), (x_t - length_m, -half),
    ]
    pts = np.array([(x, y, z) for x, y in corners], dtype=np.float32)
    return np.stack([pts[:-1], pts[1:]], axis=1)


def plane_coordinates(
    points_l: NDArray[np.floating], axis: str, pos_b: NDArray[np.float64], yaw: float
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """A scanner's points in the two box frames, as (N, 2) arrays of (x, second):
    "vessel" (relative to B's origin, heading removed for a horizontal scanner, as
    lru_core.preprocess tests its boxes) and "target" (L itself)."""
    p = np.asarray(points_l, dtype=np.float64).reshape(-1, 3)
    k = 1 if axis == "y" else 2
    target = p[:, [0, k]]
    d = p - pos_b
    if axis == "y":
        c, s = math.cos(yaw), math.sin(yaw)
        vessel = np.stack([c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1]], axis=1)
    else:
        vessel = d[:, [0, 2]]
    return vessel, target
