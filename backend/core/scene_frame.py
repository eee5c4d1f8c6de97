"""What the 3-D scene shows at one instant: each scanner's returns and detections, in L.

Plain frozen dataclasses with float32 arrays. The real-time process sends the raw
ingredients at ``console.scene.rate_hz`` (:func:`raw_scanner_body`: the scan's ranges, the
pipeline's kept points and landmarks, the map; raw bytes on the channel) and the console
places them in L (:func:`scene_from_raw`), so that the geometry's interpreter time is not
taken from the real-time process's pipeline thread; the viser scene (``backend.scene``)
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


# -- building (in the console, from the raw scene) -------------------------------------------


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


# -- the raw scene: what the real-time process sends, built into a SceneFrame by the console ----


class _Obj:
    """Attribute access over a dict (the raw scene's stand-ins for scan, result, mount)."""

    def __init__(self, **fields: Any) -> None:
        self.__dict__.update(fields)


def raw_scanner_body(scan: Any, result: Any, mount: Any, boxes: list[dict[str, Any]], *,
                     projection: str, map_kinds: Any, map_geometry: Any) -> dict[str, Any]:
    """One scanner's share of a raw scene (real-time side: references and a few small
    copies; the points are placed in L by the console, :func:`scene_from_raw`)."""
    body: dict[str, Any] = {
        "scanner": scan.scanner, "t": float(scan.t), "ranges": np.asarray(scan.ranges),
        "start_angle_rad": float(scan.start_angle_rad), "step_rad": float(scan.step_rad),
        "mount_position": np.asarray(mount.position, dtype=np.float64),
        "mount_rotation": np.asarray(mount.rotation, dtype=np.float64),
        "boxes": boxes, "projection": projection, "result": None,
        "map_kinds": map_kinds, "map_geometry": map_geometry,
    }
    if result is not None:
        views = result.landmarks
        ends = np.zeros((len(views), 2, 3))
        radius = np.zeros(len(views))
        for i, lm in enumerate(views):
            pts = np.asarray(lm.points_body, dtype=np.float64).reshape(-1, 3)
            ends[i, : pts.shape[0]] = pts[:2]
            radius[i] = lm.radius
        body["result"] = {
            "points_levelled_3d": np.asarray(result.points_levelled_3d, dtype=np.float64),
            "labels": np.asarray(result.detections.labels),
            "points_kept": int(result.points_kept), "points_dropped": int(result.points_dropped),
            "landmark_ends": ends, "landmark_radius": radius,
        }
    return body


_BOX_CACHE: dict[str, tuple] = {}


def _scan_boxes(dicts: list[dict[str, Any]]) -> tuple:
    import json

    from lru_core.config.preprocess import ScanBox

    key = json.dumps(dicts, sort_keys=True)
    boxes = _BOX_CACHE.get(key)
    if boxes is None:
        if len(_BOX_CACHE) > 64:
            _BOX_CACHE.clear()
        boxes = _BOX_CACHE[key] = tuple(ScanBox.model_validate(d) for d in dicts)
    return boxes


def scene_from_raw(body: dict[str, Any]) -> SceneFrame:
    """The :class:`SceneFrame` of a raw scene (console side): ``body`` has ``state`` (the
    pose's ``lru.state`` dict), ``pose`` (a :class:`~lru_core.types.Pose` the points are
    placed with), the range limits and ``scanners`` of :func:`raw_scanner_body` dicts."""
    from lru_core.projection import PLANE_AXES

    pose = body["pose"]
    scanners: dict[str, ScannerScene] = {}
    map_lines, map_arcs = [], []
    boxes: dict[str, list[dict[str, Any]]] = {}
    for name, raw in body["scanners"].items():
        boxes[name] = list(raw["boxes"])
        projection = raw["projection"]
        result = None
        if raw["result"] is not None:
            r = raw["result"]
            views = tuple(
                _Obj(points_body=ends[:1] if rad > 0.0 else ends, radius=float(rad))
                for ends, rad in zip(np.asarray(r["landmark_ends"]).reshape(-1, 2, 3),
                                     np.asarray(r["landmark_radius"]).reshape(-1)))
            result = _Obj(points_levelled_3d=np.asarray(r["points_levelled_3d"]).reshape(-1, 3),
                          detections=_Obj(labels=np.asarray(r["labels"])),
                          points_kept=int(r["points_kept"]),
                          points_dropped=int(r["points_dropped"]), landmarks=views)
        scan = _Obj(scanner=str(raw["scanner"]), t=float(raw["t"]),
                    ranges=np.asarray(raw["ranges"]),
                    start_angle_rad=float(raw["start_angle_rad"]),
                    step_rad=float(raw["step_rad"]))
        mount = _Obj(position=np.asarray(raw["mount_position"], dtype=np.float64),
                     rotation=np.asarray(raw["mount_rotation"], dtype=np.float64))
        scene = scanner_scene(scan, result, pose, mount, _scan_boxes(raw["boxes"]),
                              projection=projection, min_range_m=float(body["min_range_m"]),
                              max_range_m=float(body["max_range_m"]))
        scanners[name] = scene
        kinds = raw.get("map_kinds")
        if kinds is not None and len(kinds):
            kept = scene.points_l[scene.point_class > 0]
            a, b = PLANE_AXES[projection]
            third = 3 - a - b
            height = float(kept[:, third].mean()) if kept.size else float(
                pose.position[third])
            lines, arcs = map_geometry_l(kinds, raw["map_geometry"], projection=projection,
                                         height_m=height)
            map_lines.append(lines)
            map_arcs.append(arcs)
    return SceneFrame(
        t=float(pose.t), state=body["state"], scanners=scanners,
        map_lines_l=np.concatenate(map_lines) if map_lines else _f32((0, 2, 3)),
        map_arcs_l=np.concatenate(map_arcs) if map_arcs else _f32((0, 7)),
        boxes=boxes,
    )
