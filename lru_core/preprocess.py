"""Stage 1: from a raw scan to levelled, de-skewed, boxed 2-D points (thesis 4.2).

Per beam: polar → S (eq. 4.1–4.2) → B through the mount → de-skew to the scan's first-beam
time → rotate by the estimated attitude (levelling, :mod:`lru_core.projection`) → keep the
plane's two components → the scanner's include and exclude boxes, each fixed to the vessel
or to the target (:class:`~lru_core.config.preprocess.ScanBox`), and optionally the dynamic
box round the landmark map (thesis 4.2.2). One compiled pass over the beams.

De-skew: beam i is measured ``dt_i`` after the first beam, from a body that has moved by
``v·dt_i`` (v in L) and turned by ``ω·dt_i`` (ω in B). The same static point seen from the
body at the first-beam time is ``p_B + (ω × p_B)·dt_i`` rotated to L, plus ``v·dt_i``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from functools import lru_cache

import numba
import numpy as np
from numpy.typing import ArrayLike, NDArray

from .config.preprocess import PreprocessConfig, ScanBox
from .frames import beam_angles, beam_time_offsets, rpy_to_matrix
from .projection import PLANE_AXES, Projection
from .types import LaserScan, Mount


@dataclass(frozen=True)
class PreprocessedScan:
    """The points of one scan that enter landmark detection, in the scanner's levelled plane."""

    t: float
    """First-beam time, s; all points are de-skewed to it."""
    scanner: str
    """Scanner name."""
    projection: Projection
    """Plane: "xy" (second axis y) or "xz" (second axis z)."""
    points: NDArray[np.float64]
    """(N, 2) levelled plane coordinates relative to B's origin, axes of L, m; beam order."""
    points_levelled_3d: NDArray[np.float64]
    """(N, 3) the same points as ``R_LB p_B`` (de-skewed), before projection, m."""
    beam_index: NDArray[np.int64]
    """(N,) index of each point's beam in the raw scan (ascending)."""
    rpy: NDArray[np.float64]
    """(3,) attitude used for levelling, rad."""
    position: NDArray[np.float64]
    """(3,) predicted position of B in L used for the dynamic box, m."""
    n_beams: int
    """Beams in the raw scan."""
    n_echo: int
    """Beams with an echo within the range limits."""
    dropped_points: NDArray[np.float64]
    """(n_beams, 2) by beam index, the plane coordinates of each echo within the range limits
    that the boxes dropped, NaN elsewhere: what the box cut away still hides what lies
    behind it (landmark detection bridges it as any occluder)."""

    @property
    def count(self) -> int:
        return int(self.points.shape[0])

    @property
    def n_dropped(self) -> int:
        """Echoes within the range limits that the boxes dropped."""
        return self.n_echo - self.count


@dataclass(frozen=True)
class BoxSet:
    """A scanner's boxes as the kernel reads them; build once per change, share freely."""

    boxes: tuple[ScanBox, ...]
    bounds: NDArray[np.float64]
    """(K, 4) ``(first_min, first_max, second_min, second_max)``, m."""
    include: NDArray[np.bool_]
    """(K,) True for include boxes, False for exclude ("blanking") boxes."""
    target: NDArray[np.bool_]
    """(K,) True for boxes fixed in L, False for boxes fixed to the vessel."""

    @classmethod
    def of(cls, boxes: Sequence[ScanBox]) -> "BoxSet":
        boxes = tuple(boxes)
        arrays = (
            np.array([b.as_tuple() for b in boxes], dtype=np.float64).reshape(-1, 4),
            np.array([b.kind == "include" for b in boxes], dtype=np.bool_),
            np.array([b.frame == "target" for b in boxes], dtype=np.bool_),
        )
        for a in arrays:
            a.setflags(write=False)
        return cls(boxes, *arrays)


@lru_cache(maxsize=64)
def _box_set(boxes: tuple[ScanBox, ...]) -> BoxSet:
    return BoxSet.of(boxes)


def points_in_boxes(
    points: ArrayLike, boxes: BoxSet, heading: float = 0.0, plane_pos: ArrayLike = (0.0, 0.0)
) -> NDArray[np.bool_]:
    """(N,) which levelled plane points (N, 2) the boxes keep: inside an include box and in
    no exclude box. ``heading`` (rad) is the yaw undone for vessel-fixed boxes (horizontal
    scanner; 0 for a vertical one); ``plane_pos`` (2,) is B's position in L's plane axes,
    added for target-fixed boxes. The same rule as the preprocessing kernel, for display."""
    p = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    c, s = np.cos(heading), np.sin(heading)
    vessel = np.column_stack([c * p[:, 0] + s * p[:, 1], -s * p[:, 0] + c * p[:, 1]])
    fixed = p + np.asarray(plane_pos, dtype=np.float64).reshape(2)
    included = np.zeros(p.shape[0], dtype=bool)
    excluded = np.zeros(p.shape[0], dtype=bool)
    for k in range(boxes.bounds.shape[0]):
        q = fixed if boxes.target[k] else vessel
        lo_a, hi_a, lo_b, hi_b = boxes.bounds[k]
        inside = (q[:, 0] >= lo_a) & (q[:, 0] <= hi_a) & (q[:, 1] >= lo_b) & (q[:, 1] <= hi_b)
        if boxes.include[k]:
            included |= inside
        else:
            excluded |= inside
    return included & ~excluded


@lru_cache(maxsize=16)
def _beam_tables(
    start: float, step: float, count: int, rate: float
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    angles = beam_angles(start, step, count)
    tables = (np.cos(angles), np.sin(angles), beam_time_offsets(step, count, rate))
    for t in tables:
        t.setflags(write=False)
    return tables


@numba.njit(cache=True, fastmath=False)
def _preprocess_kernel(  # noqa: PLR0913
    ranges, cos_t, sin_t, dt, r_bs, t_bs, r_lb, velocity, omega, deskew, axis_b,
    box_bounds, box_include, box_target, box_cos, box_sin, dyn_box, use_dyn, plane_pos,
    min_range, max_range,
):  # pragma: no cover - compiled
    n = ranges.shape[0]
    pts = np.empty((n, 2))
    lev = np.empty((n, 3))
    idx = np.empty(n, dtype=np.int64)
    dropped = np.full((n, 2), np.nan)
    k = 0
    n_echo = 0
    for i in range(n):
        r = float(ranges[i])
        if not (r > min_range and r < max_range):
            continue
        n_echo += 1
        sx = r * cos_t[i]
        sy = r * sin_t[i]
        bx = r_bs[0, 0] * sx + r_bs[0, 1] * sy + t_bs[0]
        by = r_bs[1, 0] * sx + r_bs[1, 1] * sy + t_bs[1]
        bz = r_bs[2, 0] * sx + r_bs[2, 1] * sy + t_bs[2]
        if deskew:
            d = dt[i]
            cx = omega[1] * bz - omega[2] * by
            cy = omega[2] * bx - omega[0] * bz
            cz = omega[0] * by - omega[1] * bx
            bx += cx * d
            by += cy * d
            bz += cz * d
        lx = r_lb[0, 0] * bx + r_lb[0, 1] * by + r_lb[0, 2] * bz
        ly = r_lb[1, 0] * bx + r_lb[1, 1] * by + r_lb[1, 2] * bz
        lz = r_lb[2, 0] * bx + r_lb[2, 1] * by + r_lb[2, 2] * bz
        if deskew:
            d = dt[i]
            lx += velocity[0] * d
            ly += velocity[1] * d
            lz += velocity[2] * d
        pa = lx
        pb = ly if axis_b == 1 else lz
        # Vessel-fixed boxes: undo the heading before testing; target-fixed ones: in L.
        xa = box_cos * pa + box_sin * pb
        xb = -box_sin * pa + box_cos * pb
        ga = pa + plane_pos[0]
        gb = pb + plane_pos[1]
        included = False
        excluded = False
        for j in range(box_bounds.shape[0]):
            u = ga if box_target[j] else xa
            w = gb if box_target[j] else xb
            if (box_bounds[j, 0] <= u <= box_bounds[j, 1]
                    and box_bounds[j, 2] <= w <= box_bounds[j, 3]):
                if box_include[j]:
                    included = True
                else:
                    excluded = True
                    break
        if excluded or not included or (
            use_dyn and (ga < dyn_box[0] or ga > dyn_box[1] or gb < dyn_box[2] or gb > dyn_box[3])
        ):
            dropped[i, 0] = pa
            dropped[i, 1] = pb
            continue
        pts[k, 0] = pa
        pts[k, 1] = pb
        lev[k, 0] = lx
        lev[k, 1] = ly
        lev[k, 2] = lz
        idx[k] = i
        k += 1
    return pts[:k], lev[:k], idx[:k], n_echo, dropped


_EVERY_ECHO = BoxSet(
    (), np.array([[-np.inf, np.inf, -np.inf, np.inf]]), np.array([True]), np.array([False])
)
"""Keeps every echo within the range limits (for display: what the boxes dropped too)."""


def classify_scan_points(
    scan: LaserScan,
    mount: Mount,
    cfg: PreprocessConfig,
    projection: Projection,
    boxes: BoxSet | Sequence[ScanBox],
    attitude_rpy: ArrayLike | None = None,
    position: ArrayLike | None = None,
    velocity: ArrayLike | None = None,
    angular_rate: ArrayLike | None = None,
) -> tuple[PreprocessedScan, NDArray[np.bool_]]:
    """Every echo within the range limits, levelled and de-skewed like
    :func:`preprocess_scan`'s, and (N,) whether ``boxes`` keep each one (the console's
    kept / dropped points). The dynamic box is not applied."""
    pre = preprocess_scan(
        scan, mount, cfg.model_copy(update={"dynamic_box": False}), projection, attitude_rpy,
        position, velocity, angular_rate, boxes=_EVERY_ECHO,
    )
    box_set = boxes if isinstance(boxes, BoxSet) else _box_set(tuple(boxes))
    a, b = PLANE_AXES[projection]
    heading = pre.rpy[2] if projection == "xy" else 0.0
    keep = points_in_boxes(pre.points, box_set, heading, (pre.position[a], pre.position[b]))
    return pre, keep


def _vec3(v: ArrayLike | None) -> NDArray[np.float64]:
    if v is None:
        return np.zeros(3)
    out = np.asarray(v, dtype=np.float64)
    if out.shape != (3,):
        raise ValueError(f"expected a (3,) vector, got shape {out.shape}")
    return out if out.flags.writeable else out.copy()


def preprocess_scan(
    scan: LaserScan,
    mount: Mount,
    cfg: PreprocessConfig,
    projection: Projection,
    attitude_rpy: ArrayLike | None = None,
    position: ArrayLike | None = None,
    velocity: ArrayLike | None = None,
    angular_rate: ArrayLike | None = None,
    dynamic_box: tuple[float, float, float, float] | None = None,
    rotation_mount: NDArray[np.float64] | None = None,
    boxes: BoxSet | Sequence[ScanBox] | None = None,
) -> PreprocessedScan:
    """Levelled, de-skewed, boxed points of ``scan``.

    ``attitude_rpy`` (rad), ``position`` (m, L), ``velocity`` (m/s, L) and ``angular_rate``
    (rad/s, B) are the filter's estimates at ``scan.t``. ``dynamic_box`` is
    ``(a_min, a_max, b_min, b_max)`` in L's plane axes (m), applied when
    ``cfg.dynamic_box`` is on. ``rotation_mount`` may pass a cached ``mount.rotation``.
    None means zero for each estimate. ``boxes`` replaces the configured boxes of the scanner
    (``cfg.boxes_for(scan.scanner)``), e.g. the operator's.
    """
    rpy = _vec3(attitude_rpy)
    if not cfg.level:
        rpy = np.zeros(3)
    cos_t, sin_t, dt = _beam_tables(
        float(scan.start_angle_rad), float(scan.step_rad), scan.count, float(scan.scan_rate_hz)
    )
    r_bs = mount.rotation if rotation_mount is None else rotation_mount
    r_lb = rpy_to_matrix(rpy[0], rpy[1], rpy[2])
    axis_b = PLANE_AXES[projection][1]
    heading = rpy[2] if projection == "xy" else 0.0
    a, b = PLANE_AXES[projection]
    pos = _vec3(position)
    use_dyn = bool(cfg.dynamic_box and dynamic_box is not None)
    if boxes is None:
        boxes = cfg.boxes_for(scan.scanner)
    box_set = boxes if isinstance(boxes, BoxSet) else _box_set(tuple(boxes))
    pts, lev, idx, n_echo, dropped = _preprocess_kernel(
        scan.ranges,
        cos_t,
        sin_t,
        dt,
        r_bs,
        mount.position,
        r_lb,
        _vec3(velocity),
        _vec3(angular_rate),
        cfg.deskew,
        axis_b,
        box_set.bounds,
        box_set.include,
        box_set.target,
        np.cos(heading),
        np.sin(heading),
        np.array(dynamic_box if use_dyn else (0.0, 0.0, 0.0, 0.0), dtype=float),
        use_dyn,
        np.array([pos[a], pos[b]]),
        cfg.min_range_m,
        cfg.max_range_m,
    )
    return PreprocessedScan(
        t=scan.t,
        scanner=scan.scanner,
        projection=projection,
        points=pts,
        points_levelled_3d=lev,
        beam_index=idx,
        rpy=rpy,
        position=pos,
        n_beams=scan.count,
        n_echo=int(n_echo),
        dropped_points=dropped,
    )
