"""Snapping a landing point to the nearest landmark of the map, so it stays on the structure.

The map holds line segments (K, 2, 3) and arcs (M, 7: centre xyz, radius, axis xyz) in L,
as the console's scene frame carries them. An arc is the cross-section of a cylinder (a leg,
a boat-landing tube); the point snaps to that cylinder's surface at the point's own height
along the axis, so a point marked high on a tube stays there. A line snaps to its nearest
point. Only landmarks within ``max_distance_m`` count; otherwise the point stays as typed.
The console re-snaps the operator's requested point whenever the map changes.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray


@dataclass(frozen=True)
class SnapResult:
    point: NDArray[np.float64]
    """The snapped point in L, m."""
    landmark: str
    """``"line K"`` or ``"arc M"``: index into the map's lines or arcs."""
    distance_m: float
    """How far the requested point moved."""


def nearest_on_segments(point: NDArray[np.float64], lines: NDArray[np.float64]) -> NDArray:
    """Nearest point (K, 3) on each segment (K, 2, 3) to ``point``."""
    a, b = lines[:, 0, :], lines[:, 1, :]
    ab = b - a
    length2 = np.einsum("ij,ij->i", ab, ab)
    s = np.einsum("ij,ij->i", point - a, ab) / np.where(length2 > 0, length2, 1.0)
    return a + np.clip(s, 0.0, 1.0)[:, None] * ab


def nearest_on_cylinders(point: NDArray[np.float64], arcs: NDArray[np.float64]) -> NDArray:
    """Nearest point (M, 3) on each arc's cylinder (axis = the arc's normal) to ``point``."""
    centre, radius = arcs[:, 0:3], arcs[:, 3]
    axis = arcs[:, 4:7] / np.maximum(np.linalg.norm(arcs[:, 4:7], axis=1, keepdims=True), 1e-12)
    rel = point - centre
    along = np.einsum("ij,ij->i", rel, axis)[:, None] * axis
    radial = rel - along
    norm = np.linalg.norm(radial, axis=1, keepdims=True)
    # A point on the axis itself has no nearest side; take the side facing the vessel (−x).
    fallback = np.tile([-1.0, 0.0, 0.0], (len(arcs), 1))
    direction = np.where(norm > 1e-9, radial / np.maximum(norm, 1e-12), fallback)
    return centre + along + radius[:, None] * direction


def snap_to_landmark(
    point: ArrayLike,
    lines: ArrayLike | None,
    arcs: ArrayLike | None,
    max_distance_m: float,
) -> SnapResult | None:
    """The nearest landmark point within ``max_distance_m`` of ``point``, or None."""
    q = np.asarray(point, dtype=float).reshape(3)
    candidates: list[tuple[float, NDArray[np.float64], str]] = []
    if lines is not None and len(lines):
        on_lines = nearest_on_segments(q, np.asarray(lines, dtype=float).reshape(-1, 2, 3))
        d = np.linalg.norm(on_lines - q, axis=1)
        k = int(np.argmin(d))
        candidates.append((float(d[k]), on_lines[k], f"line {k}"))
    if arcs is not None and len(arcs):
        on_arcs = nearest_on_cylinders(q, np.asarray(arcs, dtype=float).reshape(-1, 7))
        d = np.linalg.norm(on_arcs - q, axis=1)
        k = int(np.argmin(d))
        candidates.append((float(d[k]), on_arcs[k], f"arc {k}"))
    if not candidates:
        return None
    distance, snapped, name = min(candidates, key=lambda c: c[0])
    if distance > max_distance_m:
        return None
    return SnapResult(point=snapped, landmark=name, distance_m=distance)
