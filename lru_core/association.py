"""Stage 3: a small landmark map in the level frame and scan-to-map association.

Thesis 7.2, recommendation 2: match only landmarks present in both the map and the current
scan. The map holds pillars (circles) and wall / deck segments (lines) in the scanner's
levelled plane of L (x–y for the horizontal scanner, x–z for the vertical one). Each scan's
detections are moved into L with the prediction, then paired with map landmarks by gated
nearest neighbour on their parameters (circle: centre + radius; line: normal angle + offset
+ overlapping extent), one-to-one, cheapest pair first. A pillar hidden by a person or a
crane, or one that leaves the box, simply has no pair: the matching never sees it, so it
cannot pull the result (no centroid shift).

Detections without a pair become candidates; a candidate that is seen consistently (its
sightings within ``candidate_gate_m`` of their mean) in ``promote_after_scans`` scans with
a converged pose joins the map. A walking person drifts out of the gate and never does.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np
from numpy.typing import NDArray

from .config.association import AssociationConfig
from .config.landmarks import LineMergeConfig
from .end_matching import MapEnds
from .landmarks.geometry import (
    CX, CY, KIND_ARC, KIND_LINE, NX, NY, OFFSET, RADIUS, ROW_SIZE, S_MAX, S_MIN, TX, TY,
    CENTRE, NORMAL, TANGENT, collinear_angle_tolerance, kind_code, line_point, normal_angle,
    segment_ends,
)
from .landmarks.types import LandmarkKind, LandmarkSet


@dataclass
class MapLandmark:
    """One landmark of the map, in L's plane axes (mutable map state)."""

    id: int
    """Stable id within this scanner's map."""
    kind: LandmarkKind
    geometry: NDArray[np.float64]
    """(7,) circle ``[c_a, c_b, r, 0, 0, 0, 0]`` or line ``[n_a, n_b, d, t_a, t_b, s_min,
    s_max]`` (unit normal, offset, tangent, extent along the tangent), m."""
    covariance: NDArray[np.float64]
    """Parameter covariance at creation: (3, 3) circle (c, r) or (2, 2) line (α, d)."""
    from_reference: bool
    """True for landmarks of the reference scan."""
    hits: int = 0
    """Scans in which it was associated."""
    misses: int = 0
    """Scans since the reference in which it was not associated."""
    last_seen_t: float = float("nan")
    """Time of the last association, s."""
    inconsistent: int = 0
    """Consecutive converged scans in which its points sat off its geometry."""
    refinements: int = 1
    """Sightings averaged into its geometry by shape refinement (its creation counts)."""
    points: float = 0.0
    """Lines: how many points the line was built from (weights a merge of two map lines)."""
    radius_sightings: int = 1
    """Arcs: detected radii averaged into its radius (its creation counts)."""
    radius_mean: float = float("nan")
    """Arcs: running mean of the detected radius, m (its consistency over scans; the matched
    radius stays the one in ``geometry``)."""
    radius_m2: float = 0.0
    """Arcs: sum of squared deviations of the detected radii (Welford), m²."""
    derolled: bool = False
    """x–z lines: made of near-vertical lines corrected for the roll (:mod:`.landmarks.cuts`),
    so its direction measures pitch."""

    @property
    def radius_sd(self) -> float:
        """Arcs: scatter of the detected radius over scans, m (nan before 2 sightings)."""
        n = self.radius_sightings
        return float(np.sqrt(self.radius_m2 / (n - 1))) if n > 1 else float("nan")


@dataclass(frozen=True)
class Association:
    """Pairs of detections and map landmarks for one scan."""

    pairs: tuple[tuple[int, int], ...]
    """(detection index into ``LandmarkSet.all``, map index into ``LandmarkMap.landmarks``)."""
    unmatched: tuple[int, ...]
    """Detections without a map landmark."""
    missed: tuple[int, ...]
    """Map indices without a detection in this scan."""
    line_options: tuple[tuple[int, tuple[int, ...]], ...] = ()
    """Paired line detections that several map lines pass the gates for: (detection, map
    lines, its pair first). One detected line can span several map lines, e.g. a wall whose
    pieces the scanner's range-error pattern offsets from each other; each of its points then
    belongs to the nearest of them (:meth:`LandmarkMap.assign_line_points`)."""


@numba.njit(cache=True)
def transform_geometry(geom, kinds, tx, ty, phi):  # pragma: no cover - compiled
    """Geometry rows moved by ``q = Rot2(phi) u + t`` (lines keep d ≥ 0)."""
    c = np.cos(phi)
    s = np.sin(phi)
    out = np.zeros_like(geom)
    for k in range(geom.shape[0]):
        g = geom[k]
        if kinds[k] == KIND_ARC:
            out[k, CX] = c * g[CX] - s * g[CY] + tx
            out[k, CY] = s * g[CX] + c * g[CY] + ty
            out[k, RADIUS] = g[RADIUS]
            continue
        nx = c * g[NX] - s * g[NY]
        ny = s * g[NX] + c * g[NY]
        d = g[OFFSET] + nx * tx + ny * ty
        # Segment ends, moved.
        ax, ay = line_point(g, g[S_MIN])
        bx, by = line_point(g, g[S_MAX])
        ax, ay = c * ax - s * ay + tx, s * ax + c * ay + ty
        bx, by = c * bx - s * by + tx, s * bx + c * by + ty
        if d < 0.0:
            nx = -nx
            ny = -ny
            d = -d
        t0 = ny
        t1 = -nx
        sa = t0 * ax + t1 * ay
        sb = t0 * bx + t1 * by
        out[k, NX] = nx
        out[k, NY] = ny
        out[k, OFFSET] = d
        out[k, TX] = t0
        out[k, TY] = t1
        out[k, S_MIN] = min(sa, sb)
        out[k, S_MAX] = max(sa, sb)
    return out


@numba.njit(cache=True)
def _cost_matrix(rows, kinds, mgeom, mkinds, arc_gate, radius_gate, radius_fraction, cos_gate,
                 angle_gate, offset_gate, margin):  # pragma: no cover - compiled
    """Normalised association costs (D, K); inf outside the gates, ≤ 1 is a candidate pair.
    Lines add up to 0.5 for poor overlap of their extents. The radius gate is
    ``max(radius_gate, radius_fraction · r_map)``."""
    nd = rows.shape[0]
    nm = mgeom.shape[0]
    cost = np.full((nd, nm), np.inf)
    for i in range(nd):
        r = rows[i]
        for j in range(nm):
            if kinds[i] != mkinds[j]:
                continue
            g = mgeom[j]
            if kinds[i] == KIND_ARC:
                if abs(r[RADIUS] - g[RADIUS]) > max(radius_gate, radius_fraction * g[RADIUS]):
                    continue
                d2 = (r[CX] - g[CX]) ** 2 + (r[CY] - g[CY]) ** 2
                cost[i, j] = d2 / (arc_gate * arc_gate)
                continue
            cos_a = r[NX] * g[NX] + r[NY] * g[NY]
            if cos_a < cos_gate:
                continue
            d_off = r[OFFSET] - g[OFFSET]
            if abs(d_off) > offset_gate:
                continue
            # The detection's extent along the map line.
            ex0, ey0 = line_point(r, r[S_MIN])
            ex1, ey1 = line_point(r, r[S_MAX])
            s0 = g[TX] * ex0 + g[TY] * ey0
            s1 = g[TX] * ex1 + g[TY] * ey1
            lo = min(s0, s1)
            hi = max(s0, s1)
            if hi < g[S_MIN] - margin or lo > g[S_MAX] + margin:
                continue
            ang = np.arccos(min(1.0, cos_a)) / angle_gate
            # Collinear pieces of one wall tie on angle and offset: prefer the best overlap.
            overlap = min(hi, g[S_MAX]) - max(lo, g[S_MIN])
            shorter = max(min(hi - lo, g[S_MAX] - g[S_MIN]), 1e-9)
            miss = 1.0 - max(0.0, min(1.0, overlap / shorter))
            cost[i, j] = ang * ang + (d_off / offset_gate) ** 2 + 0.5 * miss
    return cost


@numba.njit(cache=True)
def _refined_geometry(geom, obs, arc, gains, weight, eye):  # pragma: no cover - compiled
    """Map rows ``geom`` (K, 7) stepped toward ``obs`` (K, 7) by ``gains`` (K,), minus the
    steps' common rigid motion as a point-to-landmark fit reads it (see
    :meth:`LandmarkMap.refine_shape`). Each landmark stands for 3 virtual points of weight
    ``weight/3``: a line's at its observed extent's middle and ±half/√3 (the spread of evenly
    spaced points), a pillar's on its side facing ``eye`` at 0 and ±45° (cos-weighted beam
    density).

    One long kernel on purpose: the virtual points, their normal equations and the
    corrected rows share per-landmark scratch that separate compiled calls would pass
    back and forth."""
    nk = geom.shape[0]
    np_ = 3 * nk
    px = np.empty(np_)
    py = np.empty(np_)
    nx = np.empty(np_)
    ny = np.empty(np_)
    w = np.empty(np_)
    step = np.zeros((nk, 2))  # arc: centre step; line: (Δd, Δα)
    offs = (-np.pi / 4, 0.0, np.pi / 4)
    for k in range(nk):
        g = geom[k]
        o = obs[k]
        if arc[k]:
            ux = g[0] - eye[0]
            uy = g[1] - eye[1]
            norm = max(np.hypot(ux, uy), 1e-9)
            ux /= norm
            uy /= norm
            for m in range(3):
                c = np.cos(offs[m])
                s = np.sin(offs[m])
                ax = -(c * ux - s * uy)
                ay = -(s * ux + c * uy)
                px[3 * k + m] = g[0] + g[2] * ax
                py[3 * k + m] = g[1] + g[2] * ay
                nx[3 * k + m] = ax
                ny[3 * k + m] = ay
            step[k, 0] = gains[k] * (o[0] - g[0])
            step[k, 1] = gains[k] * (o[1] - g[1])
        else:
            lo = max(o[S_MIN], g[S_MIN])
            hi = min(o[S_MAX], g[S_MAX])
            if hi <= lo:
                lo = g[S_MIN]
                hi = g[S_MAX]
            mid = 0.5 * (lo + hi)
            half = 0.5 * (hi - lo) / np.sqrt(3.0)
            for m in range(3):
                sm = mid + (m - 1) * half
                px[3 * k + m], py[3 * k + m] = line_point(g, sm)
                nx[3 * k + m] = g[0]
                ny[3 * k + m] = g[1]
            d_angle = np.arctan2(g[0] * o[1] - g[1] * o[0], g[0] * o[0] + g[1] * o[1])
            step[k, 0] = gains[k] * (o[2] - g[2])
            step[k, 1] = gains[k] * d_angle
        for m in range(3):
            w[3 * k + m] = weight[k] / 3.0
    wsum = w.sum()
    cx = (w * px).sum() / wsum
    cy = (w * py).sum() / wsum
    # Weighted normal equations of n·(t + φ J(p − c)) = displacement along n.
    ata = np.zeros((3, 3))
    atb = np.zeros(3)
    row = np.empty(3)
    for k in range(nk):
        g = geom[k]
        for m in range(3):
            i = 3 * k + m
            if arc[k]:
                r = nx[i] * step[k, 0] + ny[i] * step[k, 1]
            else:
                r = step[k, 0] - step[k, 1] * (-g[1] * px[i] + g[0] * py[i])
            row[0] = nx[i]
            row[1] = ny[i]
            row[2] = ny[i] * (px[i] - cx) - nx[i] * (py[i] - cy)
            for a in range(3):
                atb[a] += w[i] * row[a] * r
                for b in range(3):
                    ata[a, b] += w[i] * row[a] * row[b]
    rigid = np.linalg.pinv(ata, rcond=1e-9) @ atb
    tx = rigid[0]
    ty = rigid[1]
    phi = rigid[2]
    out = geom.copy()
    for k in range(nk):
        g = geom[k]
        if arc[k]:
            out[k, 0] = g[0] + step[k, 0] - tx + phi * (g[1] - cy)
            out[k, 1] = g[1] + step[k, 1] - ty - phi * (g[0] - cx)
            continue
        d_step = step[k, 0] - (g[0] * tx + g[1] * ty) - phi * (-g[1] * cx + g[0] * cy)
        turn = step[k, 1] - phi
        c = np.cos(turn)
        s = np.sin(turn)
        n0 = c * g[0] - s * g[1]
        n1 = s * g[0] + c * g[1]
        t0 = n1
        t1 = -n0
        ax, ay = line_point(g, g[S_MIN])
        bx, by = line_point(g, g[S_MAX])
        sa = ax * t0 + ay * t1
        sb = bx * t0 + by * t1
        out[k, 0] = n0
        out[k, 1] = n1
        out[k, 2] = g[2] + d_step
        out[k, 3] = t0
        out[k, 4] = t1
        out[k, 5] = min(sa, sb)
        out[k, 6] = max(sa, sb)
    return out


@dataclass(eq=False)  # compared by identity: the array fields have no truth value
class _Candidate:
    kind: LandmarkKind
    geometry: NDArray[np.float64]
    covariance: NDArray[np.float64]
    count: int = 1
    last_scan: int = 0
    points: float = 0.0
    """Lines: points of its latest sighting."""
    derolled: bool = False
    """Made of roll-corrected x–z lines (every sighting was)."""


def _joint_line(la: MapLandmark, lb: MapLandmark) -> NDArray[np.float64]:
    """Line geometry fitted over the moments of two map lines' points, each line standing
    for its point count spread evenly over its extent; the extent spans both."""
    weights, means, scatter = [], [], np.zeros((2, 2))
    for lm in (la, lb):
        g = lm.geometry
        w = max(lm.points, 2.0)
        mid = 0.5 * (g[S_MIN] + g[S_MAX])
        length = g[S_MAX] - g[S_MIN]
        weights.append(w)
        means.append(g[OFFSET] * g[NORMAL] + mid * g[TANGENT])
        scatter += w * length**2 / 12.0 * np.outer(g[TANGENT], g[TANGENT])
    centre = (weights[0] * means[0] + weights[1] * means[1]) / sum(weights)
    for w, m in zip(weights, means):
        scatter += w * np.outer(m - centre, m - centre)
    n = np.linalg.eigh(scatter)[1][:, 0]
    d = float(n @ centre)
    if d < 0.0:
        n, d = -n, -d
    t = np.array([n[1], -n[0]])
    s = [float(t @ e) for lm in (la, lb) for e in segment_ends(lm.geometry)]
    return np.array([n[0], n[1], d, t[0], t[1], min(s), max(s)])


_CANDIDATE_COST = 1.5
"""A detection and a map landmark whose normalised cost (:func:`_cost_matrix`: up to 1 within
the gates, plus up to 0.5 for a line's poor overlap) is at most this are a candidate pair; a
line detection within it of several map lines spans them."""


class LandmarkMap:
    """The per-scanner landmark map in L and its association logic.

    ``line_merge`` holds the tolerances by which two map lines are one physical line (the
    same ones detection merges with when ``landmarks.line_merge.in_detection``)."""

    def __init__(self, cfg: AssociationConfig,
                 line_merge: LineMergeConfig | None = None) -> None:
        self.cfg = cfg
        self.line_merge = line_merge or LineMergeConfig()
        self.landmarks: list[MapLandmark] = []
        self._candidates: list[_Candidate] = []
        self._next_id = 0
        self._scan_count = 0
        self._arrays: tuple[NDArray[np.int64], NDArray[np.float64]] | None = None
        self._cos_gate = np.cos(np.deg2rad(cfg.line_angle_gate_deg))
        self.ends = MapEnds(cfg)
        """The ends of vertical members (x–z), matched apart from the landmarks."""

    # -- building ----------------------------------------------------------------------
    def _add(
        self, kind, geometry, covariance, from_reference: bool, points: float = 0.0,
        derolled: bool = False,
    ) -> MapLandmark:
        lm = MapLandmark(self._next_id, kind, geometry, covariance, from_reference,
                         points=points, derolled=derolled)
        if kind is LandmarkKind.ARC:
            lm.radius_mean = float(geometry[RADIUS])
        self._next_id += 1
        self.landmarks.append(lm)
        self._arrays = None
        return lm

    def initialise(
        self, detections: LandmarkSet, translation: NDArray[np.float64], angle: float = 0.0
    ) -> None:
        """Make the reference map from one scan's detections at pose (translation, angle)."""
        self.landmarks.clear()
        self._candidates.clear()
        self._arrays = None
        rows = transform_geometry(
            detections.geometry, detections.kinds, float(translation[0]), float(translation[1]),
            float(angle),
        )
        for i, (det, row) in enumerate(zip(detections.all, rows)):
            self._add(det.kind, row.copy(), det.covariance, True, float(len(det.inliers)),
                      detections.is_derolled(i))
        self._merge_lines()
        self.ends.initialise(detections, translation, angle)

    def shift(self, delta: NDArray[np.float64]) -> None:
        """Move every landmark (and candidate) by ``delta`` (2,) in L's plane axes, m."""
        d = np.asarray(delta, dtype=float).reshape(2)
        for item in [*self.landmarks, *self._candidates]:
            g = item.geometry.copy()
            if item.kind is LandmarkKind.ARC:
                g[CENTRE] += d
            else:
                g[OFFSET] += float(g[NORMAL] @ d)
                along = float(g[TANGENT] @ d)
                g[S_MIN] += along
                g[S_MAX] += along
            item.geometry = g
        self.ends.shift(d)
        self._arrays = None

    def arrays(self) -> tuple[NDArray[np.int64], NDArray[np.float64]]:
        """``(kinds (K,), geometry (K, 7))`` for :func:`lru_core.icp.align_to_landmarks`."""
        if self._arrays is None:
            kinds = np.array([kind_code(lm.kind) for lm in self.landmarks], dtype=np.int64)
            geom = (
                np.stack([lm.geometry for lm in self.landmarks])
                if self.landmarks
                else np.zeros((0, ROW_SIZE))
            )
            self._arrays = (kinds, geom)
        return self._arrays

    def shape_covariances(self) -> NDArray[np.float64]:
        """(K, 3) how uncertain each landmark's own geometry is (the ``shape_covariance`` of
        :func:`lru_core.icp.align_to_landmarks`). An arc keeps the radius it was made with,
        whose error is that detection's: ``[σ_r², 0, 0]``, σ_r its fit's or the scatter of
        the radii detected since, whichever is larger. A line keeps its (angle, offset):
        ``[σ_α², σ_d², σ_αd]`` of the detections it was made from. A short line seen
        steeply (a slab underside in x–z) is then not read as an exact pitch."""
        out = np.zeros((len(self.landmarks), 3))
        for k, lm in enumerate(self.landmarks):
            c = lm.covariance
            if lm.kind is LandmarkKind.ARC:
                scatter = lm.radius_sd
                out[k, 0] = max(float(c[2, 2]),
                                scatter * scatter if np.isfinite(scatter) else 0.0)
            else:
                out[k] = (c[0, 0], c[1, 1], c[0, 1])
        return out

    def extent(self, margin: float) -> tuple[float, float, float, float] | None:
        """Bounding box ``(a_min, a_max, b_min, b_max)`` of the map grown by ``margin``, m."""
        if not self.landmarks:
            return None
        pts = []
        for lm in self.landmarks:
            g = lm.geometry
            if lm.kind is LandmarkKind.ARC:
                pts += [g[CENTRE] - g[RADIUS], g[CENTRE] + g[RADIUS]]
            else:
                pts += list(segment_ends(g))
        p = np.array(pts)
        lo, hi = p.min(axis=0) - margin, p.max(axis=0) + margin
        return (float(lo[0]), float(hi[0]), float(lo[1]), float(hi[1]))

    # -- association -------------------------------------------------------------------
    def associate(
        self, detections: LandmarkSet, translation: NDArray[np.float64], angle: float = 0.0
    ) -> tuple[Association, NDArray[np.float64]]:
        """Pair detections (levelled plane) with map landmarks, using the predicted pose
        ``q = Rot2(angle) u + translation``. Also returns the detections' predicted (D, 7)
        geometry rows in L."""
        cfg = self.cfg
        rows = transform_geometry(
            detections.geometry, detections.kinds, float(translation[0]), float(translation[1]),
            float(angle),
        )
        nd = rows.shape[0]
        kinds, geom = self.arrays()
        pairs: list[tuple[int, int]] = []
        if nd and geom.shape[0]:
            cost = _cost_matrix(
                rows, detections.kinds, geom, kinds, cfg.arc_gate_m, cfg.arc_radius_gate_m,
                cfg.arc_radius_gate_fraction, self._cos_gate,
                np.deg2rad(cfg.line_angle_gate_deg), cfg.line_offset_gate_m,
                cfg.line_extent_margin_m,
            )
            ii, jj = np.nonzero(cost <= _CANDIDATE_COST)
            order = np.argsort(cost[ii, jj], kind="stable")
            options = [(int(ii[k]), int(jj[k])) for k in order]
            used_det: set[int] = set()
            used_map: set[int] = set()
            for i, j in options:
                if i in used_det or j in used_map:
                    continue
                pairs.append((i, j))
                used_det.add(i)
                used_map.add(j)
            # A second visible piece of a wall already paired may share its map line.
            for i, j in options:
                if i not in used_det and detections.kinds[i] == KIND_LINE:
                    pairs.append((i, j))
                    used_det.add(i)
            line_options = self._line_options(pairs, detections.kinds, kinds, cost)
        else:
            line_options = ()
        paired_det = {i for i, _ in pairs}
        paired_map = {j for _, j in pairs}
        unmatched = tuple(i for i in range(nd) if i not in paired_det)
        missed = tuple(j for j in range(len(self.landmarks)) if j not in paired_map)
        return Association(tuple(pairs), unmatched, missed, line_options), rows

    @staticmethod
    def _line_options(pairs, det_kinds, map_kinds, cost) -> tuple[tuple[int, tuple[int, ...]], ...]:
        """:attr:`Association.line_options`: per paired line detection, its pair and every
        other map line within the same candidate cost as the pairing."""
        out = []
        for i, j in pairs:
            if det_kinds[i] != KIND_LINE:
                continue
            others = [int(k) for k in np.flatnonzero(cost[i] <= _CANDIDATE_COST)
                      if k != j and map_kinds[k] == KIND_LINE]
            if others:
                out.append((i, (j, *others)))
        return tuple(out)

    def assign_line_points(
        self,
        points: NDArray[np.float64],
        labels: NDArray[np.int64],
        point_map: NDArray[np.int64],
        association: Association,
        translation: NDArray[np.float64],
    ) -> NDArray[np.int64]:
        """``point_map`` (N,) with each point of a detection in ``association.line_options``
        given to the nearest of its map lines (perpendicular distance, plus the distance
        beyond the line's extent and margin) at the predicted translation; a new array."""
        if not association.line_options:
            return point_map
        out = point_map.copy()
        _, geom = self.arrays()
        margin = self.cfg.line_extent_margin_m
        for i, js in association.line_options:
            idx = np.flatnonzero(labels == i)
            if idx.shape[0] == 0:
                continue
            q = points[idx] + np.asarray(translation, dtype=float).reshape(1, 2)
            g = geom[list(js)]
            across = np.abs(q @ g[:, NORMAL].T - g[:, OFFSET])
            along = q @ g[:, TANGENT].T
            beyond = np.maximum(g[:, S_MIN] - margin - along, 0.0) + np.maximum(
                along - g[:, S_MAX] - margin, 0.0)
            out[idx] = np.asarray(js)[np.argmin(across + beyond, axis=1)]
        return out

    # -- maintenance -------------------------------------------------------------------
    def update(
        self,
        detections: LandmarkSet,
        association: Association,
        translation: NDArray[np.float64],
        angle: float,
        t: float,
        *,
        converged: bool,
        mean_residuals: NDArray[np.float64] | None = None,
        refine: bool = True,
    ) -> None:
        """Book-keeping after a match at pose (translation, angle): hit/miss counts, line
        extents, dropping landmarks that stay inconsistent (``mean_residuals`` (K,) per map
        landmark, m, from the fit), and candidates for new landmarks (only with a converged
        pose). With ``refine_shape``, a converged match also refines the map's shape
        (:meth:`refine_shape`) unless ``refine`` is False (a fit not used by the filter)."""
        self._scan_count += 1
        rows = transform_geometry(
            detections.geometry, detections.kinds, float(translation[0]), float(translation[1]),
            float(angle),
        )
        if self.cfg.refine_shape and converged and refine:
            labels = detections.labels
            counts = np.bincount(labels[labels >= 0], minlength=rows.shape[0]).astype(float)
            self.refine_shape(rows, association.pairs, counts, np.asarray(translation))
        seen, extent_grew = self._book_pairs(association, rows, t, converged)
        self._book_missed(association, mean_residuals, t, seen)
        if converged and mean_residuals is not None and len(seen) >= 3:
            self._drop_inconsistent(seen, mean_residuals)
        if converged:
            self._drop_unstable_radii()
        if extent_grew:
            # Two pieces of one wall become mergeable when their extents grow to meet, not
            # only when a new line is added.
            self._merge_lines()
        if not self.cfg.allow_new_landmarks:
            return
        if not converged:
            for c in self._candidates:
                c.count = 0
            return
        dets = detections.all
        for i in association.unmatched:
            self._observe_candidate(dets[i], rows[i].copy(), detections.is_derolled(i))
        self._candidates = [c for c in self._candidates if self._scan_count - c.last_scan <= 2]
        for c in list(self._candidates):
            room = len(self.landmarks) < self.cfg.max_landmarks
            if c.count >= self.cfg.promote_after_scans and room:
                self._candidates.remove(c)
                if not self._duplicates_map(c):
                    self._add(c.kind, c.geometry, c.covariance, False, c.points, c.derolled)
                    self._merge_lines()

    def refine_shape(
        self,
        rows: NDArray[np.float64],
        pairs: tuple[tuple[int, int], ...],
        counts: NDArray[np.float64] | None = None,
        origin: NDArray[np.float64] | None = None,
    ) -> None:
        """Average the map's shape toward one scan's detections ``rows`` (D, 7), already in L
        at the fitted pose, keeping its gauge.

        Each paired landmark's correction (arc centre; line angle and offset) is scaled by
        its running-mean gain ``1/min(n + 1, refine_window_scans)``. The common 2-D rigid
        motion of those steps is then removed, so the map's position and heading in L — which
        define x, y and yaw — do not move, only the landmarks' relative geometry does. The
        rigid part is the one a point-to-landmark fit would read from the steps: each
        landmark stands for ``counts`` (D,) points (1 if None), a line's spread along its
        observed extent, a pillar's over its side facing ``origin`` (2,) (the scanner in L).
        A second piece of an already paired wall is ignored.
        """
        first: dict[int, int] = {}
        for i, j in pairs:
            first.setdefault(j, i)
        if len(first) < 2:
            return
        window = self.cfg.refine_window_scans
        js = list(first)
        lms = [self.landmarks[j] for j in js]
        gains = np.array([1.0 / min(lm.refinements + 1, window) for lm in lms])
        geom = np.stack([lm.geometry for lm in lms])
        obs = rows[[first[j] for j in js]]
        weight = (
            np.ones(len(js)) if counts is None
            else np.maximum(np.asarray(counts, dtype=float)[[first[j] for j in js]], 1.0)
        )
        eye = np.zeros(2) if origin is None else np.asarray(origin, dtype=float).reshape(2)
        arc = np.array([lm.kind is LandmarkKind.ARC for lm in lms])
        new = _refined_geometry(geom, obs, arc, gains, weight, eye)
        for k, lm in enumerate(lms):
            lm.geometry = new[k]
            lm.refinements += 1
        self._arrays = None

    def _book_pairs(
        self, association: Association, rows: NDArray[np.float64], t: float, converged: bool
    ) -> tuple[set[int], bool]:
        """Hits, radii and line extents of the paired map landmarks; returns the map indices
        seen and whether a line's extent grew."""
        seen: set[int] = set()
        radius_seen: set[int] = set()
        # A detection over several map lines (its points split among them) says nothing about
        # where any one of them ends: it would stretch its pair over its neighbours.
        spanning = {i for i, _ in association.line_options}
        extent_grew = False
        for i, j in association.pairs:
            lm = self.landmarks[j]
            if j not in seen:
                self._mark_seen(j, t, seen)
            if converged and lm.kind is LandmarkKind.ARC and j not in radius_seen:
                radius_seen.add(j)
                self._observe_radius(lm, float(rows[i][RADIUS]))
            if converged and lm.kind is LandmarkKind.LINE and i not in spanning:
                row = rows[i]
                g = lm.geometry
                s = [float(g[TX] * e[0] + g[TY] * e[1]) for e in segment_ends(row)]
                if min(s) < g[S_MIN] or max(s) > g[S_MAX]:
                    g = g.copy()
                    g[S_MIN], g[S_MAX] = min(g[S_MIN], min(s)), max(g[S_MAX], max(s))
                    lm.geometry = g
                    self._arrays = None
                    extent_grew = True
        return seen, extent_grew

    def _book_missed(
        self, association: Association, mean_residuals: NDArray[np.float64] | None, t: float,
        seen: set[int],
    ) -> None:
        """Misses of the unpaired map landmarks, except a line that a spanning detection's
        points fitted: that one was seen (added to ``seen``)."""
        for j in association.missed:
            if self._got_split_points(j, association, mean_residuals):
                self._mark_seen(j, t, seen)
            else:
                self.landmarks[j].misses += 1

    def _mark_seen(self, j: int, t: float, seen: set[int]) -> None:
        """Map landmark ``j`` was seen in the scan at ``t``: one more hit."""
        lm = self.landmarks[j]
        lm.hits += 1
        lm.last_seen_t = t
        seen.add(j)

    @staticmethod
    def _got_split_points(
        j: int, association: Association, mean_residuals: NDArray[np.float64] | None
    ) -> bool:
        """Map landmark ``j``, unpaired, is one of a spanning detection's lines
        (:attr:`Association.line_options`) and the fit used points on it (its mean residual
        is a number)."""
        if mean_residuals is None or j >= mean_residuals.shape[0]:
            return False
        if not any(j in js for _, js in association.line_options):
            return False
        return bool(np.isfinite(mean_residuals[j]))

    def _observe_radius(self, lm: MapLandmark, radius: float) -> None:
        """One more detected radius of map pillar ``lm``: its running mean (window
        ``arc_radius_window_scans``, then exponential) and its scatter (Welford, over every
        sighting) for the consistency check (:meth:`_drop_unstable_radii`).

        The matched geometry keeps the centre and radius fitted together when the landmark
        was made: a circle fitted to one side fixes that surface far better than either.
        Moving the radius to the running mean moved that surface and biased the pose (sines
        case: sway p95 1.66 → 4.06 cm); moving the centre along the ray with it kept the
        surface but still cost the sines case under other range-error patterns (3 → 0 of 4
        met, sway p95 1.66 → 2.08 cm)."""
        lm.radius_sightings += 1
        n = lm.radius_sightings
        gain = 1.0 / min(n, self.cfg.arc_radius_window_scans)
        delta = radius - lm.radius_mean
        lm.radius_mean += gain * delta
        lm.radius_m2 += delta * (radius - lm.radius_mean)

    def _drop_unstable_radii(self) -> None:
        """Pillars whose radius is not stable over scans are not pillars (see
        ``arc_radius_max_sd_fraction``); never below two landmarks."""
        cfg = self.cfg
        keep = []
        for lm in self.landmarks:
            unstable = (
                lm.kind is LandmarkKind.ARC
                and lm.radius_sightings >= cfg.promote_after_scans
                and lm.radius_sd > max(0.5 * cfg.arc_radius_gate_m,
                                       cfg.arc_radius_max_sd_fraction * lm.radius_mean)
            )
            if not unstable:
                keep.append(lm)
        if len(keep) < len(self.landmarks) and len(keep) >= 2:
            self.landmarks = keep
            self._arrays = None

    def _merge_lines(self) -> None:
        """Map lines that are one physical line (``landmarks.line_merge``) become one, fitted over
        the moments of both lines' points (each line stands for its point count spread
        evenly over its extent); it keeps the older id."""
        merged = True
        while merged:
            merged = False
            lines = [k for k, lm in enumerate(self.landmarks) if lm.kind is LandmarkKind.LINE]
            for a_pos, a in enumerate(lines):
                for b in lines[a_pos + 1:]:
                    joint = self._collinear_join(self.landmarks[a], self.landmarks[b])
                    if joint is not None:
                        self._replace_by_join(a, b, joint)
                        merged = True
                        break
                if merged:
                    break

    def _collinear_join(self, la: MapLandmark, lb: MapLandmark) -> NDArray[np.float64] | None:
        """The geometry of ``la`` and ``lb`` fitted as one line, or None when they are not
        one physical line: their normals differ by more than their own angle uncertainty
        allows, an end of either lies off the joint line, or the gap between them is too
        long."""
        merge = self.line_merge
        if la.derolled != lb.derolled:
            # One's direction carries the roll's false tilt and the other's does not.
            return None
        ga, gb = la.geometry, lb.geometry
        # Two walls of a room meeting at 1.4°, each well measured, are two lines however
        # close their offsets: the angle tolerance is statistical, floored and capped.
        variance = la.covariance[0, 0] + lb.covariance[0, 0]
        if normal_angle(ga[NORMAL], gb[NORMAL]) > self._angle_tolerance(variance):
            return None
        # No test on the offsets d themselves: measured from the origin, they differ by the
        # angle error times the lever along the wall (12.95 vs 13.04 m for two pieces 25 m
        # along a wall, tilted ±0.1°); the ends-on-the-joint-line test below decides.
        sb = sorted(float(ga[TANGENT] @ e) for e in segment_ends(gb))
        if max(sb[0], ga[S_MIN]) - min(sb[1], ga[S_MAX]) > merge.gap_m:
            return None
        joint = _joint_line(la, lb)
        n, d = joint[NORMAL], joint[OFFSET]
        ends = [e for g in (ga, gb) for e in segment_ends(g)]
        if max(abs(float(n @ e) - d) for e in ends) > merge.end_offset_m:
            return None
        # The joint line must also run along each piece: two parallel, well-measured pieces
        # 5 cm apart would otherwise be bridged by a line tilted between them.
        for lm in (la, lb):
            tolerance = self._angle_tolerance(lm.covariance[0, 0])
            if normal_angle(joint[NORMAL], lm.geometry[NORMAL]) > tolerance:
                return None
        return joint

    def _angle_tolerance(self, variance: float) -> float:
        """``angle_sigmas`` σ of an angle with ``variance`` (rad²), floored and capped by
        ``angle_floor_deg`` and ``angle_deg`` (``landmarks.line_merge``), rad."""
        merge = self.line_merge
        return collinear_angle_tolerance(variance, sigmas=merge.angle_sigmas,
                                         floor_deg=merge.angle_floor_deg,
                                         cap_deg=merge.angle_deg)

    def _replace_by_join(self, a: int, b: int, joint: NDArray[np.float64]) -> None:
        la, lb = self.landmarks[a], self.landmarks[b]
        keep, gone = (la, lb) if la.id < lb.id else (lb, la)
        keep.geometry = joint
        # Information adds (conservative: the longer baseline of the union is not credited).
        keep.covariance = np.linalg.inv(np.linalg.inv(la.covariance)
                                        + np.linalg.inv(lb.covariance))
        keep.points = max(la.points, 2.0) + max(lb.points, 2.0)
        keep.from_reference = la.from_reference or lb.from_reference
        keep.hits = max(la.hits, lb.hits)
        self.landmarks.remove(gone)
        self._arrays = None

    def _drop_inconsistent(self, seen: set[int], mean_residuals: NDArray[np.float64]) -> None:
        drop = []
        for j in seen:
            lm = self.landmarks[j]
            r = mean_residuals[j] if j < mean_residuals.shape[0] else np.nan
            if np.isfinite(r) and abs(r) > self.cfg.max_mean_residual_m:
                lm.inconsistent += 1
                if lm.inconsistent >= self.cfg.drop_after_scans:
                    drop.append(j)
            else:
                lm.inconsistent = 0
        # Never drop below two landmarks: the rest must still carry the fit.
        if drop and len(self.landmarks) - len(drop) >= 2:
            keep = set(range(len(self.landmarks))) - set(drop)
            self.landmarks = [self.landmarks[j] for j in sorted(keep)]
            self._arrays = None

    def _observe_candidate(self, det, row: NDArray[np.float64], derolled: bool) -> None:
        gate = self.cfg.candidate_gate_m
        for c in self._candidates:
            if c.kind is not det.kind or c.last_scan == self._scan_count:
                continue
            g = c.geometry
            if det.kind is LandmarkKind.ARC:
                close = (
                    np.hypot(row[CX] - g[CX], row[CY] - g[CY]) < gate
                    and abs(row[RADIUS] - g[RADIUS])
                    < max(gate, self.cfg.arc_radius_gate_fraction * g[RADIUS])
                )
            else:
                close = (
                    row[NORMAL] @ g[NORMAL] > self._cos_gate
                    and abs(row[OFFSET] - g[OFFSET]) < gate
                )
            if close:
                w = 1.0 / (c.count + 1)
                new = g.copy()
                new[:3] = (1 - w) * g[:3] + w * row[:3]
                if det.kind is LandmarkKind.LINE:
                    n = new[NORMAL] / np.hypot(*new[NORMAL])
                    new[NORMAL] = n
                    new[TANGENT] = (n[1], -n[0])
                    new[S_MIN], new[S_MAX] = min(g[S_MIN], row[S_MIN]), max(g[S_MAX], row[S_MAX])
                c.geometry = new
                c.count += 1
                c.last_scan = self._scan_count
                c.points = float(len(det.inliers))
                c.derolled = c.derolled and derolled
                return
        self._candidates.append(
            _Candidate(det.kind, row, det.covariance, 1, self._scan_count, float(len(det.inliers)),
                       derolled)
        )

    def _duplicates_map(self, c: _Candidate) -> bool:
        kinds, geom = self.arrays()
        if geom.shape[0] == 0:
            return False
        cfg = self.cfg
        kind = np.array([kind_code(c.kind)])
        cost = _cost_matrix(
            c.geometry[None, :], kind, geom, kinds, 2 * cfg.arc_gate_m, 2 * cfg.arc_radius_gate_m,
            2 * cfg.arc_radius_gate_fraction, self._cos_gate,
            np.deg2rad(cfg.line_angle_gate_deg), 2 * cfg.line_offset_gate_m,
            cfg.line_extent_margin_m,
        )
        return bool(np.any(cost <= 1.0))
