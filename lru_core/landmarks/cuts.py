"""Near-vertical lines of the vertical scanner, corrected for the roll by the horizontal map.

The vertical scanner's plane is x–z only while the vessel is level. Rolled by φ, the plane
leans sideways: a point at height h above the scanner lies h · tan φ off to the side. Where
the plane cuts a vertical surface that is not square to x (a monopile off its centre line, a
leg, a wall at an angle α), the surface's x changes along that sideways offset, so the cut
tilts by tan α · tan φ in x–z. That is a false pitch: 0.9° for a wall 10° off square at 5°
roll, far beyond what heave at 10 m can take (``icp.xz_vertical_lines``).

The horizontal scanner's map knows the surface: a wall's line, a member's circle, in L's
x–y. Each levelled point keeps its sideways coordinate y (``PreprocessedScan
.points_levelled_3d``), so the surface's x at the point's own y is known, and the point moves
by what the surface does between its y and the scanner's. The corrected line is
vertical where the member is, and its direction measures pitch. A line whose points do not
lie on one known surface (a leaning leg, a member the horizontal scanner does not see) is
left as it was, and the fit leaves it out.

The correction's error is the surface slope's error times the sideways lean of the points
(dy/dz): for a round member of radius r crossed at u off its centre, slope = u / √(r² − u²)
and d slope / du = r² / (r² − u²)^{3/2}, u known to the sway σ. Its square is the line's
tilt variance, added to the line's angle variance.

Opt-in (``icp.xz_vertical_lines = "derolled"``): on the random population it cost pitch and,
on jackets, heave, for reasons not yet understood (README, issue 11, session 15).

Pure functions over arrays; no I/O.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from ..config.landmarks import VerticalCutConfig
from .fit import FitError, fit_line
from .geometry import CX, CY, KIND_ARC, NX, NY, OFFSET, RADIUS
from .types import LandmarkSet, LineLandmark


@dataclass(frozen=True)
class VerticalSurfaces:
    """The horizontal maps' landmarks as vertical surfaces, in L's x–y axes relative to B's
    origin (the frame of ``PreprocessedScan.points_levelled_3d``'s x and y)."""

    kinds: NDArray[np.int64]
    """(K,) kind codes (:mod:`.geometry`)."""
    geometry: NDArray[np.float64]
    """(K, 7) geometry rows in x–y."""

    @property
    def count(self) -> int:
        return int(self.kinds.shape[0])


@dataclass(frozen=True)
class CutCorrection:
    """What :func:`deroll_vertical_lines` did to one scan."""

    detections: LandmarkSet
    """The detections, the corrected lines refitted; ``derolled`` and ``tilt_variance`` say
    which."""
    points: NDArray[np.float64]
    """(N, 2) the scan's plane points with the corrected lines' points moved."""


def surface_x(
    kind: int, row: NDArray[np.float64], y: NDArray[np.float64], max_angle_rad: float
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.bool_]]:
    """Where a vertical surface lies in x at sideways positions ``y`` (N,), facing B's origin.

    Returns ``(x, slope, valid)``: x (N,) m, slope dx/dy (N,), and whether the surface there
    is within ``max_angle_rad`` of square to x. A line ``n·q = d`` gives x = (d − n_y y)/n_x;
    a circle its near face x = c_x ∓ √(r² − (y − c_y)²)."""
    y = np.asarray(y, dtype=float)
    if kind == KIND_ARC:
        u = y - row[CY]
        r = row[RADIUS]
        valid = np.abs(u) < r * np.sin(max_angle_rad)
        root = np.sqrt(np.clip(r * r - u * u, 1e-12, None))
        side = 1.0 if row[CX] >= 0.0 else -1.0
        return row[CX] - side * root, side * u / root, valid
    nx, ny = row[NX], row[NY]
    if abs(nx) < np.cos(max_angle_rad):
        return np.full(y.shape, np.nan), np.zeros(y.shape), np.zeros(y.shape, dtype=bool)
    return (row[OFFSET] - ny * y) / nx, np.full(y.shape, -ny / nx), np.ones(y.shape, dtype=bool)


def slope_sigma(kind: int, row: NDArray[np.float64], y: NDArray[np.float64],
                position_sigma_m: float) -> float:
    """σ of a round member's surface slope at ``y`` when where the plane crosses it is known to
    ``position_sigma_m`` (mean over the points); 0 for a wall, whose slope is its angle."""
    if kind != KIND_ARC:
        return 0.0
    r = row[RADIUS]
    u2 = np.minimum((np.asarray(y, dtype=float) - row[CY]) ** 2, 0.99 * r * r)
    return float(np.mean(r * r / (r * r - u2) ** 1.5)) * position_sigma_m


def _is_near_vertical(line: LineLandmark) -> bool:
    return abs(float(line.normal[0])) > abs(float(line.normal[1]))


def deroll_vertical_lines(
    detections: LandmarkSet,
    points: NDArray[np.float64],
    points_3d: NDArray[np.float64],
    surfaces: VerticalSurfaces,
    cfg: VerticalCutConfig,
    *,
    scanner_y_m: float,
    sway_sigma_m: float,
    noise_sigma_m: float,
) -> CutCorrection:
    """Correct each near-vertical x–z line lying on one of ``surfaces`` for the roll.

    Args:
        detections: One x–z scan's detections (plane coordinates (x, z) relative to B).
        points: (N, 2) that scan's plane points.
        points_3d: (N, 3) the same points levelled, before projection (x, y, z).
        surfaces: The horizontal maps' landmarks in x–y relative to B's origin.
        cfg: Tolerances.
        scanner_y_m: The scanner's own sideways position (levelled, relative to B): each
            point moves to where the surface is at this y, the same for every piece of one
            surface, so that pieces a fit joins into one map line stay on one line.
        sway_sigma_m: σ of the prior's sway (where the plane crosses a round member).
        noise_sigma_m: Range noise, the floor of the refitted lines' covariance.
    """
    n_det = len(detections.all)
    derolled = np.zeros(n_det, dtype=bool)
    tilt_variance = np.zeros(n_det)
    if surfaces.count == 0 or not detections.lines:
        return CutCorrection(replace(detections, derolled=derolled, tilt_variance=tilt_variance),
                             points)
    max_angle = np.deg2rad(cfg.max_surface_angle_deg)
    position_sigma = float(np.hypot(sway_sigma_m, cfg.position_sigma_floor_m))
    max_tilt_variance = np.deg2rad(cfg.max_tilt_sigma_deg) ** 2
    out_points = points.copy()
    labels = detections.labels.copy()
    geometry = detections.geometry.copy()
    lines = list(detections.lines)
    for i, line in enumerate(detections.lines):
        if not _is_near_vertical(line) or line.inliers.shape[0] < 3:
            continue
        idx = line.inliers
        x, y, z = points[idx, 0], points_3d[idx, 1], points_3d[idx, 2]
        best = None
        for k in range(surfaces.count):
            xs, _, valid = surface_x(int(surfaces.kinds[k]), surfaces.geometry[k], y, max_angle)
            on = valid & (np.abs(x - np.where(valid, xs, 0.0)) < cfg.tolerance_m)
            count = int(np.count_nonzero(on))
            if best is None or count > best[0]:
                best = (count, k, xs, valid)
        if best is None or best[0] < cfg.min_fraction * idx.shape[0]:
            continue
        _, k, xs, valid = best
        kind, row = int(surfaces.kinds[k]), surfaces.geometry[k]
        x_ref, _, ref_ok = surface_x(kind, row, np.array([scanner_y_m]), max_angle)
        if not ref_ok[0]:
            continue
        lean = _lean(z[valid], y[valid])
        var = (slope_sigma(kind, row, y[valid], position_sigma) * lean) ** 2
        if var > max_tilt_variance:
            continue
        keep = idx[valid]
        moved = x[valid] - (xs[valid] - x_ref[0])
        try:
            fit = fit_line(np.column_stack([moved, points[keep, 1]]), noise_sigma_m)
        except FitError:
            continue
        out_points[keep, 0] = moved
        labels[idx[~valid]] = -1
        cov = fit.covariance.copy()
        cov[0, 0] += var
        lines[i] = LineLandmark(normal=fit.normal, offset=fit.offset, start=fit.start,
                                end=fit.end, covariance=cov, rms=fit.rms, inliers=keep)
        geometry[i] = _line_row(lines[i])
        derolled[i] = True
        tilt_variance[i] = var
    corrected = replace(detections, lines=tuple(lines), labels=labels, geometry=geometry,
                        derolled=derolled, tilt_variance=tilt_variance)
    return CutCorrection(corrected, out_points)


def _lean(z: NDArray[np.float64], y: NDArray[np.float64]) -> float:
    """|dy/dz| of the points: how far the rolled plane leans sideways per metre of height."""
    dz = z - z.mean()
    ss = float(dz @ dz)
    return abs(float(dz @ (y - y.mean())) / ss) if ss > 0.0 else 0.0


def _line_row(line: LineLandmark) -> NDArray[np.float64]:
    n = line.normal
    t = np.array([n[1], -n[0]])
    return np.array([n[0], n[1], line.offset, t[0], t[1], float(t @ line.start),
                     float(t @ line.end)])
