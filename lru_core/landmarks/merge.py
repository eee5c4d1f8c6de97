"""One physical line is one landmark: grow detected lines over their collinear pieces and
merge the pieces RANSAC found separately.

A long wall behind a row of posts or legs comes back in pieces, each ~30 points with its own
angle error (σ ≈ 0.5°). Matched piece by piece, which piece lands on which map line changes
every scan and the laser yaw gets that scatter as noise. So after the line searches:

1. **Grow.** Every accepted line takes the points no landmark has claimed that lie on it
   (within ``inlier_distance_m``), in contiguous runs of at least ``min_piece_points`` beams,
   no farther than ``gap_m`` along the line from what it already holds; then it is refit over
   the union. This finds the pieces the ``max_count`` searches never got to.
2. **Merge.** Two lines whose normals agree within ``angle_sigmas`` of their own angle
   uncertainty (at least ``angle_floor_deg``, at most ``angle_deg``), whose pieces sit within
   ``piece_offset_m`` of the line fitted over both, and whose extents are at most ``gap_m`` apart
   along it, become one line, refit over the union of their points (total least squares),
   if that fit's RMS still passes ``max_rms_m``.

The extent of a merged line is the span of its points; the gaps between pieces stay gaps in
the points (a point in a shadow is simply not there). Works on inlier index lists, so the
caller rebuilds its result rows from the returned groups.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ..config.landmarks import LandmarkConfig
from .geometry import collinear_angle_tolerance, normal_angle


def _tls(p: NDArray[np.float64]) -> tuple[NDArray[np.float64], float, float]:
    """Unit normal (d ≥ 0), offset and RMS of the total-least-squares line through ``p``."""
    m = p.mean(axis=0)
    q = p - m
    cov = q.T @ q
    w, v = np.linalg.eigh(cov)
    n = v[:, 0]
    d = float(n @ m)
    if d < 0.0:
        n, d = -n, -d
    rms = float(np.sqrt(max(w[0], 0.0) / p.shape[0]))
    return n, d, rms


def _runs(candidates: NDArray[np.int64], beam: NDArray[np.int64], pts: NDArray[np.float64],
          max_gap_points: int, max_gap_m: float) -> list[NDArray[np.int64]]:
    """``candidates`` (ascending point indices) split into contiguous runs: neighbours at most
    ``max_gap_points`` beams and ``max_gap_m`` apart."""
    if candidates.shape[0] == 0:
        return []
    b = beam[candidates]
    step = np.hypot(*np.diff(pts[candidates], axis=0).T)
    breaks = (np.diff(b) - 1 > max_gap_points) | (step > max_gap_m)
    return np.split(candidates, np.flatnonzero(breaks) + 1)


def grow_line(
    group: NDArray[np.int64], pts: NDArray[np.float64], beam: NDArray[np.int64],
    free: NDArray[np.bool_], cfg: LandmarkConfig,
) -> NDArray[np.int64]:
    """``group`` plus the free collinear runs near it (see the module doc); ``free`` (N,) is
    updated in place (taken points become False)."""
    mcfg = cfg.line_merge
    th = cfg.line.inlier_distance_m
    for _ in range(4):  # each pass may reach the next piece within gap_m
        n, d, _ = _tls(pts[group])
        t = np.array([n[1], -n[0]])
        s = pts[group] @ t
        lo, hi = s.min() - mcfg.gap_m, s.max() + mcfg.gap_m
        cand = np.flatnonzero(free)
        if cand.shape[0] == 0:
            break
        q = pts[cand]
        sc = q @ t
        near = (np.abs(q @ n - d) < th) & (sc >= lo) & (sc <= hi)
        runs = [
            r for r in _runs(cand[near], beam, pts, cfg.max_gap_points, cfg.max_gap_m)
            if r.shape[0] >= mcfg.min_piece_points
        ]
        if not runs:
            break
        add = np.concatenate(runs)
        trial = np.union1d(group, add)
        if _tls(pts[trial])[2] > cfg.line.max_rms_m:
            break
        group = trial
        free[add] = False
    return group


def _angle_variance(p: NDArray[np.float64], rms: float, sigma_floor: float) -> float:
    """Variance of a TLS line's normal angle from its points' spread along it, rad²."""
    q = p - p.mean(axis=0)
    spread = float(np.sum(np.square(q @ np.linalg.eigh(q.T @ q)[1][:, 1])))
    return max(rms, sigma_floor) ** 2 / max(spread, 1e-12)


def _mergeable(a: NDArray[np.int64], b: NDArray[np.int64], pts: NDArray[np.float64],
               cfg: LandmarkConfig) -> bool:
    mcfg = cfg.line_merge
    na, _, rms_a = _tls(pts[a])
    nb, _, rms_b = _tls(pts[b])
    # The normals must agree within their own uncertainty (two walls of a room meeting at
    # 1.4° are two lines, however close), floored and capped in degrees.
    variance = (_angle_variance(pts[a], rms_a, cfg.noise_sigma_m)
                + _angle_variance(pts[b], rms_b, cfg.noise_sigma_m))
    tolerance = collinear_angle_tolerance(variance, sigmas=mcfg.angle_sigmas,
                                          floor_deg=mcfg.angle_floor_deg, cap_deg=mcfg.angle_deg)
    if normal_angle(na, nb) > tolerance:
        return False
    union = np.union1d(a, b)
    n, d, rms = _tls(pts[union])
    if rms > cfg.line.max_rms_m:
        return False
    # Each piece as a whole must sit on the joint line, not just its points within th.
    if max(abs(float(np.mean(pts[g] @ n)) - d) for g in (a, b)) > mcfg.piece_offset_m:
        return False
    t = np.array([n[1], -n[0]])
    sa, sb = pts[a] @ t, pts[b] @ t
    gap = max(sa.min(), sb.min()) - min(sa.max(), sb.max())
    return gap <= mcfg.gap_m


def merge_lines(
    groups: list[NDArray[np.int64]], pts: NDArray[np.float64], beam: NDArray[np.int64],
    free: NDArray[np.bool_], cfg: LandmarkConfig,
) -> list[NDArray[np.int64]]:
    """Grow every line group over its free collinear pieces, then merge collinear groups
    (see the module doc). Returns the new groups (ascending point indices each), in the
    order of their first group; ``free`` (N,) loses the points taken."""
    if not cfg.line_merge.in_detection or not groups:
        return groups
    out = [grow_line(np.sort(g), pts, beam, free, cfg) for g in groups]
    merged = True
    while merged and len(out) > 1:
        merged = False
        for i in range(len(out)):
            for j in range(i + 1, len(out)):
                if _mergeable(out[i], out[j], pts, cfg):
                    out[i] = grow_line(np.union1d(out[i], out[j]), pts, beam, free, cfg)
                    del out[j]
                    merged = True
                    break
            if merged:
                break
    return out
