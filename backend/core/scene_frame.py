"""What the 3-D scene shows at one instant: each scanner's returns and detections, in L.

Plain frozen dataclasses with float32 arrays, built in the real-time process at
``console.scene.rate_hz`` and carried over the channel; the viser scene (``backend.scene``)
only draws them. Every position is in the level frame L of :mod:`lru_core.frames` (fixed to
the target), placed with the pose in ``state``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

POINT_DROPPED = 0
"""``point_class``: a return outside the scanner's boxes."""
POINT_KEPT = 1
"""``point_class``: a return inside the boxes (entered landmark detection)."""
POINT_LANDMARK = 2
"""``point_class``: an inlier of a detected landmark."""


def _f32(shape: tuple[int, ...]) -> np.ndarray:
    return np.zeros(shape, dtype=np.float32)


@dataclass(frozen=True)
class ScannerScene:
    """One scanner's latest scan as the scene draws it."""

    scanner: str
    t: float
    """First-beam time of the scan, s (the LRU's monotonic clock, like the state's ``t``)."""
    points_l: np.ndarray = field(default_factory=lambda: _f32((0, 3)))
    """(N, 3) float32: every return within the range limits, in L, m."""
    point_class: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.uint8))
    """(N,) uint8: :data:`POINT_DROPPED`, :data:`POINT_KEPT` or :data:`POINT_LANDMARK`."""
    lines_l: np.ndarray = field(default_factory=lambda: _f32((0, 2, 3)))
    """(K, 2, 3) float32: the ends of each detected line segment, in L, m."""
    arcs_l: np.ndarray = field(default_factory=lambda: _f32((0, 7)))
    """(M, 7) float32: each detected arc's centre (x, y, z), radius, plane normal (x, y, z)."""
    kept: int = 0
    """Returns inside the boxes."""
    dropped: int = 0
    """Returns outside the boxes."""


@dataclass(frozen=True)
class SceneFrame:
    """One scene update."""

    t: float
    """Time of the pose the points were placed with, s."""
    state: dict[str, Any]
    """That pose as the JSON telegram's dict (``lru.state`` v1)."""
    scanners: dict[str, ScannerScene]
    map_lines_l: np.ndarray = field(default_factory=lambda: _f32((0, 2, 3)))
    """(K, 2, 3) float32: the landmark map's line segments, in L, m."""
    map_arcs_l: np.ndarray = field(default_factory=lambda: _f32((0, 7)))
    """(M, 7) float32: the map's arcs, as in :attr:`ScannerScene.arcs_l`."""
    boxes: dict[str, list[dict[str, Any]]] = field(default_factory=dict)
    """The boxes in force per scanner, as ``ScanBox`` dicts."""


# -- building (in the real-time process) ------------------------------------------------------


def _to_l(points_b: np.ndarray, position: np.ndarray, r_lb: np.ndarray) -> np.ndarray:
    return (np.asarray(points_b, dtype=np.float64) @ r_lb.T + position).astype(np.float32)


def scanner_scene(
    scan: Any,
    result: Any,
    pose: Any,
    mount: Any,
    boxes: Any,
    *,
    projection: str,
    min_range_m: float,
    max_range_m: float,
) -> ScannerScene:
    """One scanner's scene from its raw scan, its matching report and the pose.

    Args:
        scan: The :class:`~lru_core.types.LaserScan`.
        result: Its :class:`~lru_core.scan_matching.ScanMatchResult`, or None (no filter yet).
        pose: The :class:`~lru_core.types.Pose` the points are placed with.
        mount: The scanner's :class:`~lru_core.types.Mount` in B.
        boxes: The scanner's boxes (a sequence of ``ScanBox``).
        projection: The scanner's plane, "xy" or "xz".
        min_range_m: Range limits of the preprocessing, m: returns outside are no points.
        max_range_m: See ``min_range_m``.

    The kept points are the pipeline's own (de-skewed, levelled: ``points_levelled_3d``),
    coloured as landmark inliers by its detection labels; the dropped ones are the other
    returns, placed without de-skew and classified by the same box rule
    (:func:`lru_core.preprocess.points_in_boxes`).
    """
    from lru_core.frames import beam_angles, rpy_to_matrix
    from lru_core.preprocess import BoxSet, points_in_boxes
    from lru_core.projection import PLANE_AXES

    position = np.asarray(pose.position, dtype=np.float64)
    rpy = np.asarray(pose.rpy, dtype=np.float64)
    r_lb = rpy_to_matrix(rpy[0], rpy[1], rpy[2])
    a, b = PLANE_AXES[projection]
    ranges = np.asarray(scan.ranges, dtype=np.float64)
    angles = beam_angles(float(scan.start_angle_rad), float(scan.step_rad), ranges.shape[0])
    echo = (ranges > min_range_m) & (ranges < max_range_m)
    r, th = ranges[echo], angles[echo]
    p_s = np.column_stack([r * np.cos(th), r * np.sin(th), np.zeros_like(r)])
    p_lev = (p_s @ mount.rotation.T + mount.position) @ r_lb.T
    heading = float(rpy[2]) if projection == "xy" else 0.0
    kept_mask = points_in_boxes(p_lev[:, [a, b]], BoxSet.of(tuple(boxes)), heading,
                                (position[a], position[b]))
    dropped_l = (p_lev[~kept_mask] + position).astype(np.float32)
    parts_l = [dropped_l]
    parts_c = [np.full(dropped_l.shape[0], POINT_DROPPED, dtype=np.uint8)]
    lines = np.zeros((0, 2, 3), dtype=np.float32)
    arcs = np.zeros((0, 7), dtype=np.float32)
    kept = int(kept_mask.sum())
    dropped = int(dropped_l.shape[0])
    if result is not None:
        kept = int(getattr(result, "points_kept", result.points_levelled_3d.shape[0]))
        dropped = int(getattr(result, "points_dropped", dropped))
        kept_l = (np.asarray(result.points_levelled_3d) + position).astype(np.float32)
        labels = np.asarray(result.detections.labels)
        classes = np.where(labels >= 0, POINT_LANDMARK, POINT_KEPT).astype(np.uint8)
        parts_l.append(kept_l)
        parts_c.append(classes[: kept_l.shape[0]])
        normal = np.zeros(3)
        normal[3 - a - b] = 1.0
        line_rows, arc_rows = [], []
        for lm in result.landmarks:
            ends = _to_l(lm.points_body, position, r_lb)
            if lm.radius > 0.0:
                arc_rows.append([*ends[0], lm.radius, *normal])
            else:
                line_rows.append(ends)
        if line_rows:
            lines = np.asarray(line_rows, dtype=np.float32).reshape(-1, 2, 3)
        if arc_rows:
            arcs = np.asarray(arc_rows, dtype=np.float32)
    return ScannerScene(
        scanner=scan.scanner, t=float(scan.t),
        points_l=np.concatenate(parts_l).reshape(-1, 3),
        point_class=np.concatenate(parts_c),
        lines_l=lines, arcs_l=arcs, kept=kept, dropped=dropped,
    )


def map_geometry_l(
    kinds: np.ndarray, geometry: np.ndarray, *, projection: str, height_m: float
) -> tuple[np.ndarray, np.ndarray]:
    """A scanner's landmark map (``LandmarkMap.arrays()``: rows in L's plane axes) as line
    segments (K, 2, 3) and arcs (M, 7) in L, at ``height_m`` along the plane's third axis."""
    from lru_core.icp import KIND_LINE
    from lru_core.projection import PLANE_AXES

    a, b = PLANE_AXES[projection]
    third = 3 - a - b
    g = np.asarray(geometry, dtype=np.float64).reshape(-1, 7)
    is_line = np.asarray(kinds) == KIND_LINE
    lg, cg = g[is_line], g[~is_line]
    lines = np.zeros((lg.shape[0], 2, 3))
    for end, s in ((0, lg[:, 5]), (1, lg[:, 6])):
        lines[:, end, a] = lg[:, 2] * lg[:, 0] + s * lg[:, 3]
        lines[:, end, b] = lg[:, 2] * lg[:, 1] + s * lg[:, 4]
        lines[:, end, third] = height_m
    arcs = np.zeros((cg.shape[0], 7))
    arcs[:, a], arcs[:, b], arcs[:, third] = cg[:, 0], cg[:, 1], height_m
    arcs[:, 3] = cg[:, 2]
    arcs[:, 4 + third] = 1.0
    return lines.astype(np.float32), arcs.astype(np.float32)


# -- over the channel ---------------------------------------------------------------------------


def scene_to_body(frame: SceneFrame) -> dict[str, Any]:
    """A JSON-able dict with numpy arrays (the channel carries those as raw bytes)."""
    return {
        "t": frame.t,
        "state": frame.state,
        "scanners": {
            name: {"scanner": s.scanner, "t": s.t, "points_l": s.points_l,
                   "point_class": s.point_class, "lines_l": s.lines_l, "arcs_l": s.arcs_l,
                   "kept": s.kept, "dropped": s.dropped}
            for name, s in frame.scanners.items()
        },
        "map_lines_l": frame.map_lines_l,
        "map_arcs_l": frame.map_arcs_l,
        "boxes": frame.boxes,
    }


def scene_from_body(body: dict[str, Any]) -> SceneFrame:
    """Inverse of :func:`scene_to_body` (arrays checked for shape and dtype)."""

    def arr(value: Any, dtype: Any, tail: tuple[int, ...]) -> np.ndarray:
        out = np.asarray(value, dtype=dtype)
        if out.ndim != 1 + len(tail) or out.shape[1:] != tail:
            raise ValueError(f"scene array of shape {out.shape}, expected (N, *{tail})")
        return out

    scanners = {
        name: ScannerScene(
            scanner=s["scanner"], t=float(s["t"]),
            points_l=arr(s["points_l"], np.float32, (3,)),
            point_class=arr(s["point_class"], np.uint8, ()),
            lines_l=arr(s["lines_l"], np.float32, (2, 3)),
            arcs_l=arr(s["arcs_l"], np.float32, (7,)),
            kept=int(s["kept"]), dropped=int(s["dropped"]),
        )
        for name, s in body["scanners"].items()
    }
    return SceneFrame(
        t=float(body["t"]), state=dict(body["state"]), scanners=scanners,
        map_lines_l=arr(body["map_lines_l"], np.float32, (2, 3)),
        map_arcs_l=arr(body["map_arcs_l"], np.float32, (7,)),
        boxes={k: list(v) for k, v in body["boxes"].items()},
    )
