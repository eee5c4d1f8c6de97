"""RANSAC line and arc detection (thesis 4.3, algorithms 2 and 3, table 4.1 defaults).

Differences from the thesis, each for a reason:

* A hypothesis is scored by the inliers of the *contiguous run* it explains, walking out
  from its sample point in beam order and stopping after ``max_gap_points`` misses or a
  spatial gap of ``max_gap_m``. So two collinear wall pieces either side of a person are
  two segments, a pillar is never joined with a distant point that happens to lie on its
  circle, and the mixed-pixel ghosts between a pillar's edge and the wall behind it end the
  run instead of entering the fit.
* The second and third sample points are drawn near the first in beam order ("local"
  sampling; the thesis's uniform sampling stays available): a 12-point pillar among 600 points
  is then hit by a good triple in a few dozen hypotheses instead of tens of thousands.
* As in the thesis's algorithm 3, every hypothesis that beats the best valid one is refit by
  least squares (:mod:`.fit`), its inliers re-selected with the refit model, and the bounds
  checked (radius, length, RMS, chord, convexity toward the scanner, and for arcs free space
  beyond both ends: rays that meet the circle return from it, the first ray past its
  silhouette passes behind it); the valid candidate with most inliers wins. So a person
  scoring higher than a pillar does not hide the pillar.
  A run that failed is not refit again at the same size, and an arc search stops early once
  a valid arc covers ≥ 85 % of the beams such a pillar can return.
* Adaptive stopping (issue 11): an attempt runs the standard bound
  ``N = log(1 − p) / log(1 − P)`` of hypotheses, not always ``iterations`` (the cap), where
  ``P`` is the chance that one hypothesis samples only inliers of a landmark as large as the
  best valid one so far (before any: ``min_inliers`` points) among the candidates.
* Predicted landmarks first (issue 11): the map's landmarks, moved into the scan by the
  prediction, are refit on the points they explain, with the same refit and checks as a
  hypothesis, and claim them; the random search then looks only at what is left, so
  unexplained clutter no longer costs a full search per landmark it does not hold.

All hypotheses of one search are scored in one compiled loop; random numbers come from the
:class:`numpy.random.Generator` passed in, so the result is deterministic for a seed.
"""

from __future__ import annotations


from functools import lru_cache
from typing import NamedTuple

import numba
import numpy as np
from numpy.typing import NDArray

from ..config.landmarks import ArcRansacConfig, LandmarkConfig, LineRansacConfig
from .fit import _circle_fit, _line_and_corner_ee, _line_tls
from .geometry import (
    CX, CY, KIND_ARC, KIND_LINE, NX, NY, OFFSET, RADIUS, ROW_SIZE, S_MAX, S_MIN, TX, TY,
)
from .merge import merge_lines
from .types import ArcLandmark, LandmarkSet, LineLandmark

# Result rows: [0:7] the geometry row (:mod:`.geometry`), then the rms and per kind —
# line: start (2), end (2), covariance of (α, d) (2×2); arc: chord, covariance (3×3).
_RMS = ROW_SIZE
_LINE_START = _RMS + 1
_LINE_END = _LINE_START + 2
_LINE_COV = _LINE_END + 2
_LINE_ROW = _LINE_COV + 4
_ARC_CHORD = _RMS + 1
_ARC_COV = _ARC_CHORD + 1
_ARC_ROW = _ARC_COV + 9
# Walk-and-refit rounds of an arc hypothesis: two, and more while its run still grows (a
# monopile's pieces between the tubes of its boat landing join one refit at a time).
_ARC_REFITS = 5
# Walk-and-refit rounds that grow a line run into the pillar it may be a piece of.
_ARC_PIECE_GROWTHS = 6


class SearchParams(NamedTuple):
    """Everything one RANSAC search of one kind reads from the config, by name (a numba
    named tuple, built once per config by :func:`search_params`). The other kind's bounds
    are zero."""

    kind: int
    """``KIND_LINE`` or ``KIND_ARC`` (:mod:`.geometry`)."""
    iterations: int
    """Hypotheses per attempt."""
    max_count: int
    """Landmarks of this kind searched per scan, one attempt each."""
    inlier_distance_m: float
    min_inliers: int
    max_rms_m: float
    sample_window_points: int
    local_sampling: bool
    max_gap_points: int
    max_gap_m: float
    noise_sigma_m: float
    """The sensor noise that floors a refit's σ, m."""
    keep_failed: bool
    """Runs that failed stay failed for the next attempt. Arcs: taking an accepted arc's
    inliers away only shortens the runs that touched it, which cannot make them pass. Lines:
    a run that was too long may pass once a line inside it is taken."""
    min_length_m: float
    max_length_m: float
    min_radius_m: float
    max_radius_m: float
    radius_slack_m: float
    """A three-point hypothesis may miss the radius bounds by this much, m."""
    min_chord_fraction: float
    free_space_check: bool
    min_curvature_significance: float
    """Arcs must beat one line by this many noise variances; lines that a circle within the
    radius bounds beats by as much are arc pieces (lines read it from the arc config)."""
    corner_variance_ratio: float
    wide_sample_window_points: int
    """Every fourth arc hypothesis samples its partners this far out (0 for lines)."""
    stop_confidence: float
    """Adaptive stopping (:func:`_hypotheses_needed`); 0: every attempt runs ``iterations``."""
    bridge_occlusions: bool
    """Arc walks go on behind nearer points (lines read it from the arc config, for the
    arc-piece test)."""


class View(NamedTuple):
    """Per scan: the scanner's position in the points' frame, m, its beam step, rad (0: no
    early stop), and by beam the echoes the boxes dropped."""

    x: float
    y: float
    beam_step_rad: float
    dropped: NDArray[np.float64]
    """(n_beams, 2) by beam index, where an echo the boxes dropped lies in the points' frame
    (NaN: none, or kept): a landing tube the box cut away still hides what is behind it."""


_NO_DROPPED = np.full((0, 2), np.nan)
_NO_VIEW = View(0.0, 0.0, 0.0, _NO_DROPPED)


@lru_cache(maxsize=16)
def search_params(cfg: LandmarkConfig) -> tuple[SearchParams, SearchParams]:
    """The (line, arc) search parameters of ``cfg`` (cached: configs are frozen)."""
    lc, ac = cfg.line, cfg.arc
    unused: dict[str, float | bool] = {
        "min_length_m": 0.0, "max_length_m": 0.0, "min_radius_m": 0.0, "max_radius_m": 0.0,
        "radius_slack_m": 0.0, "min_chord_fraction": 0.0, "free_space_check": False,
        "min_curvature_significance": 0.0, "corner_variance_ratio": 0.0,
        "wide_sample_window_points": 0,
    }

    def params(
        kind: int, c: LineRansacConfig | ArcRansacConfig, **bounds: float | bool
    ) -> SearchParams:
        return SearchParams(
            kind=kind,
            iterations=int(c.iterations),
            max_count=int(c.max_count),
            inlier_distance_m=float(c.inlier_distance_m),
            min_inliers=int(c.min_inliers),
            max_rms_m=float(c.max_rms_m),
            sample_window_points=int(c.sample_window_points),
            local_sampling=cfg.sampling == "local",
            max_gap_points=int(cfg.max_gap_points),
            max_gap_m=float(cfg.max_gap_m),
            noise_sigma_m=float(cfg.noise_sigma_m),
            keep_failed=kind == KIND_ARC,
            stop_confidence=float(cfg.stop_confidence),
            bridge_occlusions=bool(ac.bridge_occlusions),
            **{**unused, **bounds},
        )

    line = params(
        KIND_LINE, lc, min_length_m=float(lc.min_length_m), max_length_m=float(lc.max_length_m),
        max_radius_m=float(ac.max_radius_m),
        min_curvature_significance=float(ac.min_curvature_significance),
        corner_variance_ratio=float(ac.corner_variance_ratio),
    )
    arc = params(
        KIND_ARC, ac,
        min_radius_m=float(ac.min_radius_m),
        max_radius_m=float(ac.max_radius_m),
        radius_slack_m=float(ac.hypothesis_radius_slack_m),
        min_chord_fraction=float(ac.min_chord_fraction),
        free_space_check=bool(ac.free_space_check),
        min_curvature_significance=float(ac.min_curvature_significance),
        corner_variance_ratio=float(ac.corner_variance_ratio),
        wide_sample_window_points=int(ac.wide_sample_window_points),
    )
    return line, arc


@numba.njit(cache=True, inline="always")
def _residual(pts, i, kind, p0, p1, p2):  # pragma: no cover - compiled
    if kind == KIND_LINE:
        return abs(p0 * pts[i, 0] + p1 * pts[i, 1] - p2)
    dx = pts[i, 0] - p0
    dy = pts[i, 1] - p1
    return abs(np.sqrt(dx * dx + dy * dy) - p2)


@numba.njit(cache=True, inline="always")
def _ray_past_centre(px, py, cx, cy, vx, vy):  # pragma: no cover - compiled
    """The ray from the scanner at (vx, vy) through an echo at (px, py), against a circle
    centred at (cx, cy) → (range of the echo, unit ray (ux, uy), the centre's distance along
    the ray and its distance from it). The ray meets a circle of radius r where
    ``along − √(r² − perp²)``, if ``perp < r``."""
    ux = px - vx
    uy = py - vy
    rng = np.sqrt(ux * ux + uy * uy)
    if rng > 0.0:
        ux /= rng
        uy /= rng
    wx = cx - vx
    wy = cy - vy
    return rng, ux, uy, wx * ux + wy * uy, abs(wx * uy - wy * ux)


@numba.njit(cache=True, inline="always")
def _hidden_by_nearer(px, py, cx, cy, r, view, margin):  # pragma: no cover - compiled
    """An echo at (px, py) lies on a ray that meets the circle, more than ``margin`` in front
    of it: something nearer hides the circle along that beam (a landing tube before a
    monopile)."""
    rng, _, _, along, perp = _ray_past_centre(px, py, cx, cy, view.x, view.y)
    if rng <= 0.0:
        return False
    if perp >= r:
        return False  # beyond the silhouette: the circle would not be seen there anyway
    return rng < along - np.sqrt(r * r - perp * perp) - margin


@numba.njit(cache=True, inline="always")
def _dropped_bridges(view, b, cx, cy, r, th):  # pragma: no cover - compiled
    """Beam ``b`` returned an echo the boxes dropped, and it hides the circle (more than
    3·``th`` in front) or lies on it (within ``th``: the box cuts the circle, as the near
    edge cuts a landing tube the vessel surges towards). Either way the beam is no miss; the
    echo itself is never fitted."""
    if b >= view.dropped.shape[0] or not np.isfinite(view.dropped[b, 0]):
        return False
    px = view.dropped[b, 0]
    py = view.dropped[b, 1]
    if abs(np.sqrt((px - cx) ** 2 + (py - cy) ** 2) - r) < th:
        return True
    return _hidden_by_nearer(px, py, cx, cy, r, view, 3.0 * th)


@numba.njit(cache=True, inline="always")
def _walk_one_way(pts, beam, usable, kind, p0, p1, p2, seed, step, th, prm,
                  view):  # pragma: no cover - compiled
    """Walk from ``seed`` in beam order (``step`` = +1 or −1) while points stay inliers,
    within ``max_gap_points`` missing/outlier beams and ``max_gap_m`` of the last one;
    returns the last inlier's index and how many inliers were passed. An arc walk with
    ``bridge_occlusions`` goes on behind points hidden by something nearer (they are no
    misses, and the inlier after them may lie any distance on)."""
    max_miss = prm.max_gap_points
    gap2 = prm.max_gap_m * prm.max_gap_m
    bridge = kind == KIND_ARC and prm.bridge_occlusions
    n = pts.shape[0]
    end = seed
    last = seed
    count = 0
    miss = 0
    bridged = False
    i = seed + step
    while 0 <= i < n:
        if not bridge:
            miss += (beam[i] - beam[i - step]) * step - 1
        else:
            for b in range(beam[i - step] + step, beam[i], step):
                # A beam without a point: no echo (a miss), or one the boxes dropped, which
                # may hide the circle as a kept one would, or lie on it.
                if _dropped_bridges(view, b, p0, p1, p2, th):
                    bridged = True
                    miss = 0
                else:
                    miss += 1
        if miss > max_miss:
            break
        if usable[i] and _residual(pts, i, kind, p0, p1, p2) < th:
            dx = pts[i, 0] - pts[last, 0]
            dy = pts[i, 1] - pts[last, 1]
            if dx * dx + dy * dy > gap2 and not bridged:
                break
            count += 1
            last = i
            end = i
            miss = 0
            bridged = False
        elif bridge and _hidden_by_nearer(pts[i, 0], pts[i, 1], p0, p1, p2, view, 3.0 * th):
            # The occluder's edge explains the mixed pixels just before it.
            bridged = True
            miss = 0
        else:
            miss += 1
            if miss > max_miss:
                break
        i += step
    return end, count


@numba.njit(cache=True)
def _walk(pts, beam, usable, kind, p0, p1, p2, seed, th, prm, view):  # pragma: no cover
    """Extent (lo, hi) and inlier count of the run around ``seed`` of inliers within
    ``th`` (:func:`_walk_one_way`)."""
    hi, n_up = _walk_one_way(pts, beam, usable, kind, p0, p1, p2, seed, 1, th, prm, view)
    lo, n_down = _walk_one_way(pts, beam, usable, kind, p0, p1, p2, seed, -1, th, prm, view)
    return lo, hi, 1 + n_up + n_down


@numba.njit(cache=True)
def _run_inliers(pts, usable, kind, p0, p1, p2, lo, hi, th):  # pragma: no cover - compiled
    out = np.empty(hi - lo + 1, dtype=np.int64)
    k = 0
    for i in range(lo, hi + 1):
        if usable[i] and _residual(pts, i, kind, p0, p1, p2) < th:
            out[k] = i
            k += 1
    return out[:k]


@numba.njit(cache=True)
def _best_seed(pts, idx, kind, p0, p1, p2):  # pragma: no cover - compiled
    """The inlier closest to the model among the middle half of the run."""
    n = idx.shape[0]
    best = idx[n // 2]
    best_e = 1e300
    for k in range(n // 4, max(n - n // 4, n // 4 + 1)):
        e = _residual(pts, idx[k], kind, p0, p1, p2)
        if e < best_e:
            best_e = e
            best = idx[k]
    return best


@numba.njit(cache=True)
def _candidates(avail):  # pragma: no cover - compiled
    n = avail.shape[0]
    out = np.empty(n, dtype=np.int64)
    m = 0
    for i in range(n):
        if avail[i]:
            out[m] = i
            m += 1
    return out[:m]


@numba.njit(cache=True, inline="always")
def _partner(a, m, u, sign, window, local):  # pragma: no cover - compiled
    """Second sample index: within ``window`` of ``a`` in beam order (local) or anywhere."""
    if not local:
        return min(int(u * m), m - 1)
    off = 1 + int(u * window)
    b = a + sign * off
    if b >= m or b < 0:
        b = a - sign * off
    return min(max(b, 0), m - 1)



@numba.njit(cache=True, inline="always")
def _line_hypothesis(pts, cand, m, u, prm):  # pragma: no cover - compiled
    """The line through a sample point and a partner → (ok, seed, nx, ny, d)."""
    a = min(int(u[0] * m), m - 1)
    sign = 1 if u[2] < 0.5 else -1
    b = _partner(a, m, u[1], sign, prm.sample_window_points, prm.local_sampling)
    if b == a:
        return False, 0, 0.0, 0.0, 0.0
    i = cand[a]
    j = cand[b]
    dx = pts[j, 0] - pts[i, 0]
    dy = pts[j, 1] - pts[i, 1]
    ln = np.sqrt(dx * dx + dy * dy)
    if ln < 1e-6:
        return False, 0, 0.0, 0.0, 0.0
    nx = -dy / ln
    ny = dx / ln
    return True, i, nx, ny, nx * pts[i, 0] + ny * pts[i, 1]


@numba.njit(cache=True)
def _refine_line(pts, beam, usable, nx, ny, d, seed, prm, view):  # pragma: no cover - compiled
    """Refit a line hypothesis on its run, re-select, refit; validate. → (ok, row, idx)."""
    th = prm.inlier_distance_m
    lo, hi, cnt = _walk(pts, beam, usable, KIND_LINE, nx, ny, d, seed, th, prm, view)
    idx = _run_inliers(pts, usable, KIND_LINE, nx, ny, d, lo, hi, th)
    res = _line_tls(pts, idx, prm.noise_sigma_m)
    for _ in range(2):
        s = _best_seed(pts, idx, KIND_LINE, res[0], res[1], res[2])
        lo, hi, cnt = _walk(pts, beam, usable, KIND_LINE, res[0], res[1], res[2], s, th, prm, view)
        idx = _run_inliers(pts, usable, KIND_LINE, res[0], res[1], res[2], lo, hi, th)
        if idx.shape[0] < 2:
            return False, _line_row(res), idx
        res = _line_tls(pts, idx, prm.noise_sigma_m)
    length = res[8] - res[7]
    ok = (
        idx.shape[0] >= prm.min_inliers
        and prm.min_length_m <= length <= prm.max_length_m
        and res[6] <= prm.max_rms_m
    )
    if ok and prm.min_curvature_significance > 0.0:
        ok = not _arc_piece(pts, beam, usable, idx, prm, view)
    return ok, _line_row(res), idx


@numba.njit(cache=True)
def _arc_piece(pts, beam, usable, idx, prm, view):  # pragma: no cover - compiled
    """A line run that is a piece of a large pillar (a monopile's side is straight within
    2 cm over ~1 m), not a wall: the circle fitted to it, grown along the pillar's side,
    explains those points clearly better than one line and has a radius of at most twice
    the largest pillar's. Growing (walk within twice the inlier distance, refit, a few
    times) matters: a 0.7 m piece of a 4 m monopile fits a 10–17 m circle, which keeps
    the pillar's points only a little beyond the piece's ends, and each refit over more of
    the side bends it closer to the pillar. What a wall can bend it into (a wall the
    scanner bows, grown into the next at a corner) is no pillar: concave, or a corner."""
    sigma_floor = prm.noise_sigma_m
    grow = 2.0 * prm.inlier_distance_m
    cx, cy, r, c_rms, cov, ok = _circle_fit(pts, idx, 3, 0.02, sigma_floor)
    run = idx
    for _ in range(_ARC_PIECE_GROWTHS):
        if not ok:
            return False
        s = _best_seed(pts, run, KIND_ARC, cx, cy, r)
        lo, hi, cnt = _walk(pts, beam, usable, KIND_ARC, cx, cy, r, s, grow, prm, view)
        grown = _run_inliers(pts, usable, KIND_ARC, cx, cy, r, lo, hi, grow)
        if grown.shape[0] <= run.shape[0]:
            break
        run = grown
        cx, cy, r, c_rms, cov, ok = _circle_fit(pts, run, 3, 0.02, sigma_floor)
    if not ok or r > 2.0 * prm.max_radius_m:  # a 1 m piece fixes its radius only roughly
        return False
    if not _shows_convex_side(pts, run, cx, cy, r, view):
        return False  # e.g. a wall bowed by the scanner's range error, grown into a corner
    n = run.shape[0]
    ee_line, ee_corner = _line_and_corner_ee(pts, run, n)
    ee_circle = c_rms * c_rms * n
    sigma2 = max(ee_circle / max(n - 3, 1), sigma_floor * sigma_floor)
    if (ee_line - ee_circle) / sigma2 < prm.min_curvature_significance:
        return False
    # Grown around a room's or a box's corner, a circle beats one line too; two lines
    # meeting there beat the circle, and the line stays a line.
    return not _is_corner(n, ee_corner, ee_circle, prm)


@numba.njit(cache=True)
def _line_row(res):  # pragma: no cover - compiled
    """The result row of a TLS fit ``(nx, ny, d, var_α, var_d, cov_αd, rms, s0, s1)``:
    normal, offset, direction, along-line extent, rms, start, end, covariance of (α, d)."""
    nx, ny, d, var_a, var_d, cov_ad, rms, s0, s1 = res
    row = np.zeros(_LINE_ROW)
    row[NX] = nx
    row[NY] = ny
    row[OFFSET] = d
    row[TX] = ny
    row[TY] = -nx
    row[S_MIN] = s0
    row[S_MAX] = s1
    row[_RMS] = rms
    row[_LINE_START] = d * nx + s0 * ny
    row[_LINE_START + 1] = d * ny - s0 * nx
    row[_LINE_END] = d * nx + s1 * ny
    row[_LINE_END + 1] = d * ny - s1 * nx
    row[_LINE_COV] = var_a
    row[_LINE_COV + 1] = cov_ad
    row[_LINE_COV + 2] = cov_ad
    row[_LINE_COV + 3] = var_d
    return row


@numba.njit(cache=True, inline="always")
def _circle3(pts, i, j, k):  # pragma: no cover - compiled
    """Circle through three points (eq. 4.8–4.10), computed relative to the first."""
    ax = pts[i, 0]
    ay = pts[i, 1]
    bx = pts[j, 0] - ax
    by = pts[j, 1] - ay
    cx = pts[k, 0] - ax
    cy = pts[k, 1] - ay
    d = 2.0 * (bx * cy - by * cx)
    if abs(d) < 1e-12:
        return 0.0, 0.0, -1.0
    b2 = bx * bx + by * by
    c2 = cx * cx + cy * cy
    ux = (cy * b2 - by * c2) / d
    uy = (bx * c2 - cx * b2) / d
    r0 = np.sqrt(ux * ux + uy * uy)
    r1 = np.sqrt((ux - bx) ** 2 + (uy - by) ** 2)
    r2 = np.sqrt((ux - cx) ** 2 + (uy - cy) ** 2)
    return ux + ax, uy + ay, (r0 + r1 + r2) / 3.0


@numba.njit(cache=True)
def _free_space_ok(pts, beam, end, step, cx, cy, r, vx, vy, th,
                   bridge):  # pragma: no cover - compiled
    """Beyond one end of an arc run, beams must agree with a solid circle: a beam whose ray
    meets the circle must return from it (within 3·th; a grazing ray may return a mixed pixel
    from behind), and the first beam that misses it must come from behind it. A leg, a torso
    continuing past the fitted silhouette, or a pillar partly hidden by something in front
    all fail. With ``bridge`` (``arc.bridge_occlusions``) something clearly in front is an
    occluder, as it is inside the run: it hides the rest of the rim, and the beams past it
    are checked instead. A monopile whose last visible beam meets a landing tube is a
    pillar; the chord check still asks for enough of it."""
    n = pts.shape[0]
    i = end
    checked = 0
    while checked < 4:
        j = i + step
        if j < 0 or j >= n:
            return True
        if abs(beam[j] - beam[i]) > 2:
            return True  # no echo / out of the box beyond: nothing contradicts a pillar
        rng, ux, uy, along, perp = _ray_past_centre(pts[j, 0], pts[j, 1], cx, cy, vx, vy)
        if perp < r:
            hit = along - np.sqrt(r * r - perp * perp)
            if rng < hit - 3.0 * th:
                if not bridge:
                    return False  # something in front: occluded, not a clean arc
                i = j
                continue
            # Lateral spacing of neighbouring rays at this range: the grazing zone.
            qx = pts[i, 0] - vx
            qy = pts[i, 1] - vy
            lateral = abs(qx * uy - qy * ux)
            if rng > hit + 3.0 * th and perp < r - 2.0 * th - 1.5 * lateral:
                return False  # the ray passes through where the pillar would be
            # On the circle, or a grazing ray's mixed pixel: look further.
        else:
            if bridge and rng < along - r - 3.0 * th:
                return True  # the occluder goes on past the silhouette: nothing to see
            return rng > along + 0.5 * r  # background, well behind the pillar
        checked += 1
        i = j
    return True


@numba.njit(cache=True)
def _nothing_seen_through(pts, idx, cx, cy, r, vx, vy, th):  # pragma: no cover - compiled
    """Between an arc's first and last inlier no beam may pass through the circle and return
    from behind it: a solid pillar hides what is behind it. Two legs side by side fit one
    circle of a torso's size, but the wall shows between them. Points in front (a landing
    tube before a monopile) are occlusion and allowed; grazing rays near the rim may return
    a mixed pixel from behind and are left alone."""
    k = 0
    for j in range(idx[0] + 1, idx[idx.shape[0] - 1]):
        while idx[k] < j:
            k += 1
        if idx[k] == j:
            continue
        rng, _, _, along, perp = _ray_past_centre(pts[j, 0], pts[j, 1], cx, cy, vx, vy)
        if perp >= r - 2.0 * th:
            continue
        hit = along - np.sqrt(r * r - perp * perp)
        if rng > hit + 3.0 * th:
            return False
    return True


@numba.njit(cache=True, inline="always")
def _arc_hypothesis(pts, cand, m, u, prm, view, h):  # pragma: no cover - compiled
    """The circle through a sample point and two partners, if its radius is near the bounds
    and it shows its convex side → (ok, seed, cx, cy, r). Hypothesis ``h`` samples wide
    every fourth time (large arcs)."""
    a = min(int(u[0] * m), m - 1)
    window = prm.wide_sample_window_points if h % 4 == 3 else prm.sample_window_points
    b = _partner(a, m, u[1], 1, window, prm.local_sampling)
    c = _partner(a, m, u[2], -1, window, prm.local_sampling)
    if b == a or c == a or b == c:
        return False, 0, 0.0, 0.0, 0.0
    i = cand[a]
    cx, cy, r = _circle3(pts, i, cand[b], cand[c])
    if r < prm.min_radius_m - prm.radius_slack_m or r > prm.max_radius_m + prm.radius_slack_m:
        return False, 0, 0.0, 0.0, 0.0
    # A pillar shows its convex side: the centre lies beyond the sampled point.
    vx = view.x
    vy = view.y
    if (cx - vx) ** 2 + (cy - vy) ** 2 <= (pts[i, 0] - vx) ** 2 + (pts[i, 1] - vy) ** 2:
        return False, 0, 0.0, 0.0, 0.0
    return True, i, cx, cy, r


@numba.njit(cache=True)
def _refine_arc(pts, beam, usable, cx, cy, r, seed, prm, view):  # pragma: no cover - compiled
    """Refit a circle hypothesis on its run, re-select, refit; validate. → (ok, row, idx)."""
    th = prm.inlier_distance_m
    min_points = max(prm.min_inliers, 3)
    vx = view.x
    vy = view.y
    lo, hi, cnt = _walk(pts, beam, usable, KIND_ARC, cx, cy, r, seed, th, prm, view)
    idx = _run_inliers(pts, usable, KIND_ARC, cx, cy, r, lo, hi, th)
    rms = 0.0
    cov = np.zeros((3, 3))
    for k in range(_ARC_REFITS):
        if idx.shape[0] < min_points:
            return False, _arc_row(cx, cy, r, rms, 0.0, cov), idx
        cx, cy, r, rms, cov, ok = _circle_fit(pts, idx, 5, th, prm.noise_sigma_m)
        # Most failed hypotheses are near-straight runs whose fitted circle is far too large;
        # re-selecting its inliers does not shrink it to a pillar, so stop at once.
        if not ok or r > 2.0 * prm.max_radius_m:
            return False, _arc_row(cx, cy, r, rms, 0.0, cov), idx
        s = _best_seed(pts, idx, KIND_ARC, cx, cy, r)
        lo, hi, cnt = _walk(pts, beam, usable, KIND_ARC, cx, cy, r, s, th, prm, view)
        grown = _run_inliers(pts, usable, KIND_ARC, cx, cy, r, lo, hi, th)
        settled = k >= 1 and grown.shape[0] <= idx.shape[0]
        idx = grown
        if settled:
            break
    if idx.shape[0] < min_points:
        return False, _arc_row(cx, cy, r, rms, 0.0, cov), idx
    cx, cy, r, rms, cov, ok = _circle_fit(pts, idx, 5, th, prm.noise_sigma_m)
    f = idx[0]
    g = idx[idx.shape[0] - 1]
    chord = np.sqrt((pts[g, 0] - pts[f, 0]) ** 2 + (pts[g, 1] - pts[f, 1]) ** 2)
    centre_range = np.sqrt((cx - vx) ** 2 + (cy - vy) ** 2)
    # The part of a circle a scanner at centre_range can see spans this chord (≈ 2r far off).
    visible = 2.0 * r * np.sqrt(max(1.0 - (r / max(centre_range, r)) ** 2, 0.0))
    ok = (
        ok
        and prm.min_radius_m <= r <= prm.max_radius_m
        and rms <= prm.max_rms_m
        and chord >= prm.min_chord_fraction * visible
        and _shows_convex_side(pts, idx, cx, cy, r, view)
    )
    if ok:
        ok = _looks_round(pts, idx, rms, prm)
    if ok and prm.free_space_check:
        ok = (
            _free_space_ok(pts, beam, f, -1, cx, cy, r, vx, vy, th, prm.bridge_occlusions)
            and _free_space_ok(pts, beam, g, 1, cx, cy, r, vx, vy, th, prm.bridge_occlusions)
            and _nothing_seen_through(pts, idx, cx, cy, r, vx, vy, th)
        )
    return ok, _arc_row(cx, cy, r, rms, chord, cov), idx


@numba.njit(cache=True)
def _shows_convex_side(pts, idx, cx, cy, r, view):  # pragma: no cover - compiled
    """A pillar shows the scanner its convex side: the scanner is outside the circle and
    its centre lies beyond its points."""
    centre_range = np.sqrt((cx - view.x) ** 2 + (cy - view.y) ** 2)
    if centre_range <= r:
        return False
    mean_range = 0.0
    for k in range(idx.shape[0]):
        mean_range += np.sqrt((pts[idx[k], 0] - view.x) ** 2 + (pts[idx[k], 1] - view.y) ** 2)
    return centre_range > mean_range / idx.shape[0]


@numba.njit(cache=True)
def _looks_round(pts, idx, rms, prm):  # pragma: no cover - compiled
    """An arc must be curved beyond the noise (its circle explains the points clearly better
    than one line: a flat box face is no pillar) and not a corner (two lines meeting at one
    point must not explain them clearly better than the circle)."""
    n = idx.shape[0]
    ee_circle = rms * rms * n
    ee_line, ee_corner = _line_and_corner_ee(pts, idx, 3)
    sigma2 = max(ee_circle / max(n - 3, 1), prm.noise_sigma_m * prm.noise_sigma_m)
    if (ee_line - ee_circle) / sigma2 < prm.min_curvature_significance:
        return False
    return not _is_corner(n, ee_corner, ee_circle, prm)


@numba.njit(cache=True, inline="always")
def _is_corner(n, ee_corner, ee_circle, prm):  # pragma: no cover - compiled
    """Two lines meeting at one of the ``n`` points leave clearly less residual variance
    than the circle (``corner_variance_ratio``): a box corner, not a pillar."""
    return n >= 8 and ee_corner / max(n - 4, 1) < prm.corner_variance_ratio * ee_circle / (n - 3)


@numba.njit(cache=True)
def _arc_row(cx, cy, r, rms, chord, cov):  # pragma: no cover - compiled
    """The result row of a circle fit: centre, radius, (zeros), rms, chord, covariance."""
    row = np.zeros(_ARC_ROW)
    row[CX] = cx
    row[CY] = cy
    row[RADIUS] = r
    row[_RMS] = rms
    row[_ARC_CHORD] = chord
    for p in range(3):
        for q in range(3):
            row[_ARC_COV + 3 * p + q] = cov[p, q]
    return row


@numba.njit(cache=True)
def _covers_pillar(row, count, view):  # pragma: no cover - compiled
    """True once an arc's run covers nearly all beams a pillar of its size can return at its
    range: no later hypothesis can explain it better, so the search may stop."""
    if view.beam_step_rad <= 0.0:
        return False
    rho = np.sqrt((row[CX] - view.x) ** 2 + (row[CY] - view.y) ** 2)
    r = row[RADIUS]
    return rho > r and count >= 0.85 * 2.0 * np.arcsin(r / rho) / view.beam_step_rad


@numba.njit(cache=True)
def _claim_inliers(avail, labels, idx, label):  # pragma: no cover - compiled
    """An accepted landmark's inliers leave the pool and carry its label."""
    for k in range(idx.shape[0]):
        avail[idx[k]] = False
        labels[idx[k]] = label


@numba.njit(cache=True)
def _local_success(run, window, two_sided):  # pragma: no cover - compiled
    """Probability that local sampling draws its partner(s) inside a contiguous run of
    ``run`` points, given a first point drawn uniformly in it: the partner lies 1..``window``
    away on one side (a line: either side at random) or one on each side (an arc)."""
    if run < 2:
        return 0.0
    total = 0.0
    for j in range(run):
        above = min(run - 1 - j, window) / window
        below = min(j, window) / window
        total += above * below if two_sided else 0.5 * (above + below)
    return total / run


@numba.njit(cache=True)
def _hypotheses_needed(run, m, prm):  # pragma: no cover - compiled
    """The standard RANSAC bound ``N = log(1 − p) / log(1 − P)``: hypotheses after which a
    landmark of ``run`` of the ``m`` candidate points has been sampled with probability
    ``p = prm.stop_confidence``. ``P`` is the chance that one hypothesis samples only its
    inliers: ``w^s`` for uniform sampling (``w = run / m``, ``s`` = 2 or 3 points), and for
    local sampling ``w`` times the chance that the partners fall in the run too."""
    if prm.stop_confidence <= 0.0 or m <= 0:
        return prm.iterations
    w = min(run / m, 1.0)
    is_line = prm.kind == KIND_LINE
    if prm.local_sampling:
        good = w * _local_success(run, prm.sample_window_points, not is_line)
    else:
        good = w ** (2 if is_line else 3)
    if good >= 1.0:
        return 1
    if good <= 0.0:
        return prm.iterations
    needed = np.log(1.0 - prm.stop_confidence) / np.log(1.0 - good)
    return int(min(np.ceil(needed), prm.iterations))


def hypotheses_needed(run: int, candidates: int, cfg: LandmarkConfig, kind: str) -> int:
    """Hypotheses an attempt runs once its best valid ``kind`` (``"line"``/``"arc"``)
    landmark has ``run`` inliers among ``candidates`` points (:func:`_hypotheses_needed`)."""
    line, arc = search_params(cfg)
    return int(_hypotheses_needed(int(run), int(candidates), line if kind == "line" else arc))


@numba.njit(cache=True)
def _explained(pts, avail, kind, g, th, margin):  # pragma: no cover - compiled
    """Available points within ``th`` of geometry row ``g`` (a line: inside its extent
    widened by ``margin``), in beam order."""
    n = pts.shape[0]
    out = np.empty(n, dtype=np.int64)
    k = 0
    for i in range(n):
        if not avail[i]:
            continue
        if kind == KIND_LINE:
            along = g[TX] * pts[i, 0] + g[TY] * pts[i, 1]
            if along < g[S_MIN] - margin or along > g[S_MAX] + margin:
                continue
            e = abs(g[NX] * pts[i, 0] + g[NY] * pts[i, 1] - g[OFFSET])
        else:
            dx = pts[i, 0] - g[CX]
            dy = pts[i, 1] - g[CY]
            e = abs(np.sqrt(dx * dx + dy * dy) - g[RADIUS])
        if e < th:
            out[k] = i
            k += 1
    return out[:k]


@numba.njit(cache=True)
def _claim_predicted(pts, beam, avail, prm, view, labels, label_base, predicted, margin,
                     out):  # pragma: no cover - compiled
    """Each ``predicted`` geometry row refit on the points it explains, as a hypothesis
    would be; valid ones go to ``out`` and claim their inliers. → how many."""
    is_line = prm.kind == KIND_LINE
    min_points = max(prm.min_inliers, 2 if is_line else 3)
    found = 0
    for k in range(predicted.shape[0]):
        if found >= prm.max_count:
            break
        g = predicted[k]
        idx = _explained(pts, avail, prm.kind, g, prm.inlier_distance_m, margin)
        if idx.shape[0] < min_points:
            continue
        p0, p1, p2 = (g[NX], g[NY], g[OFFSET]) if is_line else (g[CX], g[CY], g[RADIUS])
        seed = _best_seed(pts, idx, prm.kind, p0, p1, p2)
        if is_line:
            ok, row, idx = _refine_line(pts, beam, avail, p0, p1, p2, seed, prm, view)
        else:
            ok, row, idx = _refine_arc(pts, beam, avail, p0, p1, p2, seed, prm, view)
        if ok:
            out[found] = row
            _claim_inliers(avail, labels, idx, label_base + found)
            found += 1
    return found


@numba.njit(cache=True)
def _search(pts, beam, avail, rand, prm, view, labels, label_base, predicted,
            margin):  # pragma: no cover
    """Up to ``prm.max_count`` landmarks of ``prm.kind``. First each ``predicted`` geometry
    row (map landmarks of this kind in the points' frame) is refit on the points it explains
    and, if valid, claimed. Then one random attempt per remaining landmark: score hypotheses
    on their contiguous runs, refit those that beat the best valid one, keep the valid one
    with most inliers and claim its inliers; an attempt stops at the adaptive bound
    (:func:`_hypotheses_needed`) or after ``prm.iterations``. → result rows."""
    n = pts.shape[0]
    is_line = prm.kind == KIND_LINE
    width = _LINE_ROW if is_line else _ARC_ROW
    min_points = max(prm.min_inliers, 2 if is_line else 3)
    th = prm.inlier_distance_m
    out = np.zeros((prm.max_count, width))
    usable = np.empty(n, dtype=np.bool_)
    failed = np.zeros(n, dtype=np.int64)
    found = _claim_predicted(pts, beam, avail, prm, view, labels, label_base, predicted,
                             margin, out)
    for s in range(prm.max_count - found):
        if found >= prm.max_count:
            break
        cand = _candidates(avail)
        m = cand.shape[0]
        if m < min_points:
            break
        for i in range(n):
            usable[i] = avail[i]
            if not prm.keep_failed:
                failed[i] = 0
        best = 0
        best_row = np.zeros(width)
        best_idx = np.empty(0, dtype=np.int64)
        # Nothing found yet: a landmark needs at least min_points of the m candidates.
        needed = _hypotheses_needed(min_points, m, prm)
        for h in range(prm.iterations):
            if h >= needed:
                break
            if is_line:
                ok, i, p0, p1, p2 = _line_hypothesis(pts, cand, m, rand[s, h], prm)
            else:
                ok, i, p0, p1, p2 = _arc_hypothesis(pts, cand, m, rand[s, h], prm, view, h)
            if not ok:
                continue
            lo, hi, cnt = _walk(pts, beam, usable, prm.kind, p0, p1, p2, i, th, prm, view)
            # Thesis algorithm 2/3: a hypothesis with enough inliers is refit and checked; the
            # valid one with most inliers wins. Runs that already failed at this size are skipped.
            if cnt < prm.min_inliers or cnt <= best or cnt <= failed[i]:
                continue
            if is_line:
                ok, row, idx = _refine_line(pts, beam, usable, p0, p1, p2, i, prm, view)
            else:
                ok, row, idx = _refine_arc(pts, beam, usable, p0, p1, p2, i, prm, view)
            if not ok:
                for k in range(lo, hi + 1):
                    failed[k] = max(failed[k], cnt)
                continue
            if idx.shape[0] > best:
                best = idx.shape[0]
                best_row = row
                best_idx = idx
                if not is_line and _covers_pillar(row, best, view):
                    break
                needed = _hypotheses_needed(best, m, prm)
        if best == 0:
            break
        out[found] = best_row
        _claim_inliers(avail, labels, best_idx, label_base + found)
        found += 1
    return out[:found]


_NO_PREDICTION = np.zeros((0, ROW_SIZE))


def _rows(points, beam_index, prm, rng, avail, lab, label_base, view=_NO_VIEW,
          predicted=_NO_PREDICTION, margin=0.0):
    """Result rows of one kind's search (no random numbers drawn when nothing can be found)."""
    width = _LINE_ROW if prm.kind == KIND_LINE else _ARC_ROW
    if prm.max_count == 0 or points.shape[0] < (2 if prm.kind == KIND_LINE else 3):
        return np.zeros((0, width))
    rand = rng.random((prm.max_count, prm.iterations, 3))
    return _search(points, beam_index, avail, rand, prm, view, lab, label_base,
                   np.ascontiguousarray(predicted, dtype=np.float64), float(margin))


@numba.njit(cache=True)
def _withhold_explained(pts, avail, geom, th, margin):  # pragma: no cover - compiled
    """Points the predicted lines ``geom`` explain leave the pool (unlabelled)."""
    for k in range(geom.shape[0]):
        idx = _explained(pts, avail, KIND_LINE, geom[k], th, margin)
        for i in idx:
            avail[i] = False


def _view(viewpoint, beam_step_rad, dropped=None) -> View:
    vx, vy = (0.0, 0.0) if viewpoint is None else (float(viewpoint[0]), float(viewpoint[1]))
    cut = _NO_DROPPED if dropped is None else np.ascontiguousarray(dropped, dtype=np.float64)
    return View(vx, vy, abs(float(beam_step_rad)) if beam_step_rad else 0.0, cut)


@numba.njit(cache=True)
def _group_by_label(labels, n_groups):  # pragma: no cover - compiled
    """Point indices grouped by label (ascending within a group) and group start offsets."""
    counts = np.zeros(n_groups + 1, dtype=np.int64)
    for lab in labels:
        if 0 <= lab < n_groups:
            counts[lab + 1] += 1
    starts = np.cumsum(counts)
    fill = starts[:-1].copy()
    order = np.empty(starts[-1], dtype=np.int64)
    for i in range(labels.shape[0]):
        lab = labels[i]
        if 0 <= lab < n_groups:
            order[fill[lab]] = i
            fill[lab] += 1
    return order, starts


def _inlier_lists(lab, label_base, count):
    if count == 0:
        return []
    order, starts = _group_by_label(lab - label_base, count)
    return [order[starts[k] : starts[k + 1]] for k in range(count)]


def _lines_from_rows(res, lab, label_base) -> tuple[LineLandmark, ...]:
    return tuple(
        LineLandmark(
            normal=row[NX : NY + 1],
            offset=float(row[OFFSET]),
            start=row[_LINE_START : _LINE_START + 2],
            end=row[_LINE_END : _LINE_END + 2],
            covariance=row[_LINE_COV : _LINE_COV + 4].reshape(2, 2),
            rms=float(row[_RMS]),
            inliers=inl,
        )
        for row, inl in zip(res, _inlier_lists(lab, label_base, res.shape[0]))
    )


def _arcs_from_rows(res, lab, label_base) -> tuple[ArcLandmark, ...]:
    return tuple(
        ArcLandmark(
            centre=row[CX : CY + 1],
            radius=float(row[RADIUS]),
            covariance=row[_ARC_COV : _ARC_COV + 9].reshape(3, 3),
            rms=float(row[_RMS]),
            chord=float(row[_ARC_CHORD]),
            inliers=inl,
        )
        for row, inl in zip(res, _inlier_lists(lab, label_base, res.shape[0]))
    )


def _geometry(line_rows, arc_rows) -> tuple[NDArray[np.int64], NDArray[np.float64]]:
    nl = line_rows.shape[0]
    geom = np.concatenate((line_rows[:, :ROW_SIZE], arc_rows[:, :ROW_SIZE]))
    kinds = np.full(geom.shape[0], KIND_ARC, dtype=np.int64)
    kinds[:nl] = KIND_LINE
    return kinds, geom


def _detect(points, beam_index, prm, rng, available, labels, label_base, view=_NO_VIEW):
    """One kind's search on caller-owned (or fresh) availability and label arrays."""
    pts = np.ascontiguousarray(points, dtype=np.float64)
    n = pts.shape[0]
    avail = np.ones(n, dtype=np.bool_) if available is None else available
    lab = np.full(n, -1, dtype=np.int64) if labels is None else labels
    beam = np.ascontiguousarray(beam_index, dtype=np.int64)
    return _rows(pts, beam, prm, rng, avail, lab, label_base, view), lab


def _merged_lines(pts, beam, line_rows, labels, avail, cfg):
    """Line rows after growing and merging collinear pieces (:mod:`.merge`); ``labels`` and
    ``avail`` follow."""
    nl = line_rows.shape[0]
    if nl == 0 or not cfg.line_merge.in_detection:
        return line_rows
    groups = merge_lines(_inlier_lists(labels, 0, nl), pts, beam, avail, cfg)
    if len(groups) == nl and all(g.shape[0] == k for g, k in
                                 zip(groups, np.bincount(labels[labels >= 0], minlength=nl))):
        return line_rows  # nothing grew or merged: keep the searches' rows as they are
    rows = np.zeros((len(groups), _LINE_ROW))
    labels[labels >= 0] = -1
    for k, g in enumerate(groups):
        rows[k] = _line_row(_line_tls(pts, g, float(cfg.noise_sigma_m)))
        labels[g] = k
        avail[g] = False
    return rows


def detect_lines(
    points: NDArray[np.float64],
    beam_index: NDArray[np.int64],
    cfg: LandmarkConfig,
    rng: np.random.Generator,
    available: NDArray[np.bool_] | None = None,
    labels: NDArray[np.int64] | None = None,
    label_base: int = 0,
) -> tuple[LineLandmark, ...]:
    """RANSAC line segments among ``points`` (N, 2) in beam order.

    ``available`` (N,) bool is updated in place: inliers of accepted lines become False.
    ``labels`` (N,), if given, receives ``label_base + k`` for inliers of line k.
    """
    line_params, _ = search_params(cfg)
    rows, lab = _detect(points, beam_index, line_params, rng, available, labels, label_base)
    return _lines_from_rows(rows, lab, label_base)


def detect_arcs(
    points: NDArray[np.float64],
    beam_index: NDArray[np.int64],
    cfg: LandmarkConfig,
    rng: np.random.Generator,
    available: NDArray[np.bool_] | None = None,
    labels: NDArray[np.int64] | None = None,
    label_base: int = 0,
    viewpoint: NDArray[np.float64] | None = None,
    beam_step_rad: float | None = None,
) -> tuple[ArcLandmark, ...]:
    """RANSAC pillar arcs among ``points`` (N, 2) in beam order.

    ``viewpoint`` (2,) is the scanner's position in the points' frame (default: origin); a
    pillar must show its convex side to it. ``beam_step_rad``, if given, lets a search stop as
    soon as a hypothesis covers ≥ 85 % of the beams such a pillar returns.
    ``available``/``labels`` as in :func:`detect_lines`.
    """
    _, arc_params = search_params(cfg)
    rows, lab = _detect(points, beam_index, arc_params, rng, available, labels, label_base,
                        _view(viewpoint, beam_step_rad))
    return _arcs_from_rows(rows, lab, label_base)


def detect_landmarks(
    points: NDArray[np.float64],
    beam_index: NDArray[np.int64],
    cfg: LandmarkConfig,
    rng: np.random.Generator,
    viewpoint: NDArray[np.float64] | None = None,
    beam_step_rad: float | None = None,
    predicted: tuple[NDArray[np.int64], NDArray[np.float64]] | None = None,
    extent_margin_m: float = 0.5,
    dropped_points: NDArray[np.float64] | None = None,
) -> LandmarkSet:
    """Lines first, then arcs on the remaining points (thesis 4.3).

    ``points`` (N, 2) and ``beam_index`` (N,) ascending, as in
    :class:`lru_core.preprocess.PreprocessedScan`; see :func:`detect_arcs` for the rest.
    ``predicted`` ``(kinds (K,), geometry (K, 7))``: the map's landmarks in the points'
    frame (the prediction). With ``cfg.claim_predicted`` each is refit on the points it
    explains (a line: within its extent ± ``extent_margin_m``) before the random search,
    which then only looks for what they leave (``LandmarkConfig.claim_predicted``).
    ``dropped_points`` (n_beams, 2), by beam, the echoes the boxes dropped (NaN where none):
    with ``arc.bridge_occlusions`` an arc's run goes on behind those nearer than it too.
    """
    pts = np.ascontiguousarray(points, dtype=np.float64)
    beam = np.ascontiguousarray(beam_index, dtype=np.int64)
    n = pts.shape[0]
    avail = np.ones(n, dtype=np.bool_)
    labels = np.full(n, -1, dtype=np.int64)
    line_params, arc_params = search_params(cfg)
    lines_predicted = arcs_predicted = _NO_PREDICTION
    if predicted is not None and cfg.claim_predicted and len(predicted[0]):
        kinds = np.asarray(predicted[0])
        geometry = np.asarray(predicted[1], dtype=np.float64)
        lines_predicted = geometry[kinds == KIND_LINE]
        arcs_predicted = geometry[kinds == KIND_ARC]
    margin = float(extent_margin_m)
    view = _view(viewpoint, beam_step_rad, dropped_points)
    line_rows = _rows(pts, beam, line_params, rng, avail, labels, 0, view,
                      predicted=lines_predicted, margin=margin)
    line_rows = _merged_lines(pts, beam, line_rows, labels, avail, cfg)
    nl = line_rows.shape[0]
    if lines_predicted.shape[0]:
        _withhold_explained(pts, avail, np.ascontiguousarray(lines_predicted),
                            line_params.inlier_distance_m, margin)
    arc_rows = _rows(pts, beam, arc_params, rng, avail, labels, nl, view,
                     predicted=arcs_predicted)
    kinds, geom = _geometry(line_rows, arc_rows)
    return LandmarkSet(
        lines=_lines_from_rows(line_rows, labels, 0),
        arcs=_arcs_from_rows(arc_rows, labels, nl),
        labels=labels,
        kinds=kinds,
        geometry=geom,
    )
