"""Stage 5: the per-scan front end — preprocess, landmarks, association, matching, and the
conversion of the 2-D fit into a :class:`lru_core.types.PoseMeasurement`.

One :class:`ScanMatcher` per scanner owns that scanner's landmark map and random generator::

    prior = ScanPrior(t, position, rpy, velocity, angular_rate, converged)
    result = matcher.process(scan, prior)          # → ScanMatchResult
    if result.measurement is not None:
        filter.update(result.measurement)

The first scan with landmarks becomes the reference: its pose is (0, 0, 0, roll, pitch, 0)
(or the prior's pose if ``prior.reference_from_prior``), and its levelled landmarks are the
map in L. Later scans are levelled with the prior's attitude, associated with the map using
the prior's position, and fitted point-to-landmark starting from the prior (φ = 0).

Observability: the 3×3 information of (first axis, second axis, angle) is decomposed in
coordinates where the angle is scaled to metres by ``observability_length_m``. Directions
whose standard deviation exceeds ``max_direction_sigma_m`` are dropped and reported: the
measurement then has fewer rows (``z' = Eᵀz, H' = EᵀH, R' = diag(1/λ)``), never a value the
scene did not give. One wall gives its normal translation and the rotation; one pillar gives
the translation only.
"""

from __future__ import annotations

import time
import zlib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from functools import cached_property
from typing import Any, Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial import cKDTree

from .association import Association, LandmarkMap, transform_geometry
from .end_matching import NO_END_ROWS
from .config.pipeline import PipelineConfig
from .config.preprocess import ScanBox, validate_boxes
from .frames import matrix_to_rpy, rpy_to_matrix, wrap_angle
from .fusion import exp_so3
from .icp import IcpResult, align, align_to_landmarks, sym_eig3
from .landmarks.geometry import (
    CENTRE, KIND_ARC, KIND_LINE, NORMAL, NX, NY, OFFSET, RADIUS, S_MAX, S_MIN, TANGENT, kind_of,
    segment_ends,
)
from .landmarks.cuts import VerticalSurfaces, deroll_vertical_lines
from .landmarks.ends import member_ends
from .landmarks.ransac import detect_landmarks
from .landmarks.types import LandmarkKind, LandmarkSet
from .preprocess import BoxSet, PreprocessedScan, preprocess_scan
from .projection import (
    PLANE_AXES,
    Projection,
    level_points,
    plane_position,
    plane_to_pose,
    projection_for_mount,
    scanner_origin_in_plane,
)
from .types import LaserScan, PoseMeasurement, Rig


def _vec3(v: ArrayLike | None) -> NDArray[np.float64]:
    return np.zeros(3) if v is None else np.asarray(v, dtype=np.float64).reshape(3)


@dataclass(frozen=True)
class ScanPrior:
    """The filter's estimate at the scan's first-beam time (frames of :mod:`lru_core.frames`)."""

    t: float
    """Time, s."""
    position: NDArray[np.float64]
    """(3,) B's origin in L, m."""
    rpy: NDArray[np.float64]
    """(3,) roll, pitch, yaw, rad."""
    velocity: NDArray[np.float64] = field(default_factory=lambda: np.zeros(3))
    """(3,) velocity in L, m/s (de-skew)."""
    angular_rate: NDArray[np.float64] = field(default_factory=lambda: np.zeros(3))
    """(3,) body rate in B, rad/s (de-skew)."""
    converged: bool = False
    """The filter trusts its pose (gates adding new landmarks to the map)."""
    reference_from_prior: bool = False
    """If this scan becomes the reference, place it at the prior's pose instead of
    (0, 0, 0, roll, pitch, 0) (for a second scanner whose reference comes later)."""
    position_sigma: NDArray[np.float64] = field(default_factory=lambda: np.zeros(3))
    """(3,) σ of ``position``, m (how far the map's member ends may have moved)."""
    surfaces: VerticalSurfaces | None = None
    """For a vertical scanner: the horizontal maps' landmarks as vertical surfaces, relative
    to B's origin at this prior, in the axes the scan is levelled with (None: no horizontal
    map yet). Its near-vertical lines are corrected for the roll with them."""


@dataclass(frozen=True)
class StageTimings:
    """Wall-clock seconds per stage of one :meth:`ScanMatcher.process` call."""

    preprocess: float
    landmarks: float
    association: float
    matching: float
    total: float


class StageTimer:
    """Wall-clock laps of one scan's stages: ``lap(stage)`` ends ``stage`` (it began where
    the previous lap ended); a stage that never ran took 0 s."""

    def __init__(self) -> None:
        self._start = self._last = time.perf_counter()
        self._laps: dict[str, float] = {}

    def lap(self, stage: str) -> None:
        now = time.perf_counter()
        self._laps[stage] = now - self._last
        self._last = now

    def timings(self) -> StageTimings:
        laps = self._laps
        return StageTimings(
            preprocess=laps.get("preprocess", 0.0),
            landmarks=laps.get("landmarks", 0.0),
            association=laps.get("association", 0.0),
            matching=laps.get("matching", 0.0),
            total=time.perf_counter() - self._start,
        )


@dataclass(frozen=True)
class LandmarkView:
    """A detected landmark for display and logging."""

    map_id: int
    """Id of the associated map landmark, or −1."""
    kind: LandmarkKind
    geometry_level: NDArray[np.float64]
    """(7,) geometry row in L's plane axes at the matched pose (see :class:`MapLandmark`)."""
    points_body: NDArray[np.float64]
    """Arc: (1, 3) centre; line: (2, 3) start and end; in B at the scan's height, m."""
    radius: float = 0.0
    """Arc radius, m (0 for lines)."""


@dataclass(frozen=True)
class ScanMatchResult:
    """Everything one scan produced."""

    t: float
    """First-beam time, s."""
    scanner: str
    projection: Projection
    measurement: PoseMeasurement | None
    """The laser measurement for the filter, or None (see ``status``)."""
    is_reference: bool
    """This scan set up the reference map."""
    status: str
    """"ok", "reference", "no_reference" (no landmarks yet), "no_match" or "too_few_points"."""
    detections: LandmarkSet
    """Landmarks in the levelled plane relative to B (indices into ``points_levelled``)."""
    map_ids: tuple[int, ...]
    """Per detection (order of ``detections.all``): id of its map landmark, or −1."""
    points_levelled: NDArray[np.float64]
    """(N, 2) the preprocessed points, levelled plane relative to B, m."""
    points_levelled_3d: NDArray[np.float64]
    """(N, 3) the same points as ``R_LB p_B`` before projection, m."""
    rpy_used: NDArray[np.float64]
    """(3,) attitude used for levelling, rad."""
    alignment: IcpResult | None
    """The 2-D fit (t, φ) and its covariance, if one ran."""
    residual_m: float
    """RMS residual of the fit, m (nan without a fit)."""
    n_inliers: int
    """Points that entered the fit."""
    landmarks_used: int
    """Landmarks present in both the map and this scan."""
    dropped_directions: NDArray[np.float64]
    """(d, 6) unit pose-space directions (x, y, z, roll, pitch, yaw; angle scaled by
    ``observability_length_m``) the scene did not constrain; (0, 6) if none."""
    timings: StageTimings
    points_kept: int = 0
    """Echoes within the range limits that the boxes kept (they entered detection)."""
    points_dropped: int = 0
    """Echoes within the range limits that the boxes dropped."""
    map_t: float | None = None
    """For the reference scan: the mean beam time of the landmark points the map was built
    from, s (the instant the map describes; see :meth:`ScanMatcher.process`)."""
    map_prior_pose: NDArray[np.float64] | None = None
    """For the reference scan: (6,) the pose (x, y, z, roll, pitch, yaw; m, rad) at ``map_t``
    the map was built with — the prior extrapolated as the de-skew did."""
    map_discarded: bool = False
    """Nothing matched this scanner's map for ``association.rebuild_after_s``: it was
    discarded after this scan, and the next scan with landmarks builds a new one."""

    @cached_property
    def landmarks(self) -> tuple[LandmarkView, ...]:
        """Detections in L (at the matched pose; without a fit, in the levelled plane
        relative to B) and in B, for display. Computed on first access, outside the timed
        stages."""
        return _landmark_views(self)


_NO_DIRS = np.zeros((0, 6))
_NO_DIRS.setflags(write=False)


def measurement_from_fit(
    fit: IcpResult,
    projection: Projection,
    rpy_est: NDArray[np.float64],
    t: float,
    source: str,
    *,
    observability_length_m: float,
    max_direction_sigma_m: float,
    systematic_sigma: NDArray[np.float64] | None = None,
) -> tuple[PoseMeasurement | None, NDArray[np.float64]]:
    """PoseMeasurement of a 2-D fit, keeping only well-constrained directions.

    ``systematic_sigma`` (3,) — σ of (t1, t2, φ) in m, m, rad — is added to the covariance of
    the kept directions (the sensor's systematic error, which the fit cannot see); which
    directions are kept is decided on the fit's own information. That term and the fit's
    landmark-bias part (:attr:`IcpResult.bias_covariance`) are reported as the measurement's
    ``R_systematic``.
    Returns the measurement (None if nothing is constrained) and the dropped directions.
    """
    sys_cov = (
        np.diag(np.square(systematic_sigma)) if systematic_sigma is not None else np.zeros((3, 3))
    )
    fit_bias = fit.bias_covariance if fit.bias_covariance is not None else np.zeros((3, 3))
    z3, h3, a = plane_to_pose(projection, fit.translation, fit.angle, rpy_est)
    info = a @ fit.information @ a
    scale = np.array([1.0, 1.0, observability_length_m])
    info_s = info / scale[:, None] / scale[None, :]
    lam, vec = sym_eig3(np.ascontiguousarray(info_s))
    keep = lam >= 1.0 / max_direction_sigma_m**2
    dropped = vec[:, ~keep].T
    dropped6 = dropped @ h3 if dropped.shape[0] else _NO_DIRS
    systematic = a @ (fit_bias + sys_cov) @ a
    if keep.all():
        cov = a @ (fit.covariance + sys_cov) @ a
        return PoseMeasurement(
            t, source, z3, h3, 0.5 * (cov + cov.T), (2,), 0.5 * (systematic + systematic.T)
        ), dropped6
    if not keep.any():
        return None, dropped6
    e = vec[:, keep]
    rows_z = e.T @ (scale * z3)
    rows_h = e.T @ (scale[:, None] * h3)
    scaled_sys = (scale[:, None] * (a @ sys_cov @ a)) * scale[None, :]
    var = 1.0 / lam[keep] + np.einsum("ik,ij,jk->k", e, scaled_sys, e)
    rows_sys = e.T @ ((scale[:, None] * systematic) * scale[None, :]) @ e
    angular = []
    for k in range(e.shape[1]):
        # A purely rotational row is expressed as the angle itself (rad), so fusion can wrap it.
        if abs(e[2, k]) > 0.999:
            f = 1.0 / (observability_length_m * e[2, k])
            rows_z[k] *= f
            rows_h[k] *= f
            var[k] *= f * f
            rows_sys[k, :] *= f
            rows_sys[:, k] *= f
            angular.append(k)
    rows_sys = 0.5 * (rows_sys + rows_sys.T)
    return PoseMeasurement(
        t, source, rows_z, rows_h, np.diag(var), tuple(angular), rows_sys
    ), dropped6


class ScanMatcher:
    """Stateful per-scanner front end: owns the landmark map, the reference and the RNG.

    How a scan is matched is a strategy chosen once from ``icp.matching``: a
    :class:`MapMatcher` (associate with the map, fit point-to-landmark) or a
    :class:`ThesisMatcher` (ICP against the reference scan's landmarks, thesis 4.4.1)."""

    def __init__(self, cfg: PipelineConfig, rig: Rig, scanner: str) -> None:
        if scanner not in rig.scanners:
            raise KeyError(f"scanner {scanner!r} is not in the rig ({sorted(rig.scanners)})")
        self.cfg = cfg
        self.scanner = scanner
        self.mount = rig.scanners[scanner]
        self.projection: Projection = projection_for_mount(
            self.mount, cfg.preprocess.projection_for(scanner)
        )
        self._rotation_mount = self.mount.rotation
        self._box_set = BoxSet.of(cfg.preprocess.boxes_for(scanner))
        self._landmark_cfg = cfg.landmarks.for_plane(self.projection)
        self.rng = np.random.default_rng([cfg.landmarks.seed, zlib.crc32(scanner.encode())])
        self._thesis = cfg.icp.matching == "thesis"
        self._systematic_sigma = np.array(
            [cfg.icp.systematic_sigma_m, cfg.icp.systematic_sigma_m,
             np.deg2rad(cfg.icp.systematic_sigma_deg)]
        )
        self.reset()

    @property
    def has_reference(self) -> bool:
        return self.reference_t is not None

    @property
    def boxes(self) -> tuple[ScanBox, ...]:
        """The include and exclude boxes the next scan is cut with."""
        return self._box_set.boxes

    def set_boxes(self, boxes: Sequence[ScanBox | Mapping[str, Any]]) -> None:
        """Replace this scanner's boxes (validated; :class:`ConfigError` names the key).

        One reference assignment: a scan already in :meth:`process` keeps the set it read at
        its start, the next scan uses the new one, whichever thread calls this."""
        self._box_set = BoxSet.of(validate_boxes(boxes, key=f"boxes.{self.scanner}"))

    def reset(self) -> None:
        """Forget the reference and the map."""
        self.map = LandmarkMap(self.cfg.association, self.cfg.landmarks.line_merge)
        self.reference_t: float | None = None
        self._unmatched_since: float | None = None
        self._matching: Matching = (
            ThesisMatcher(self.cfg) if self._thesis
            else MapMatcher(self.cfg, self.projection, self.map)
        )

    def shift_reference(self, delta: ArrayLike) -> None:
        """Re-anchor this scanner's map by ``delta`` (2,) m in its plane axes of L (x–y or x–z).

        For a scanner whose reference was placed at the filter's prior
        (``reference_from_prior``): once the filter knows the velocity at that instant, the
        prior's error there (≈ v·Δt since the first reference) can be removed in one step.
        """
        d = np.asarray(delta, dtype=float).reshape(2)
        self.map.shift(d)
        self._matching.shift(d)

    # -----------------------------------------------------------------------------------
    def process(self, scan: LaserScan, prior: ScanPrior) -> ScanMatchResult:
        """Run all stages on ``scan`` with the filter's ``prior`` at ``scan.t``."""
        timer = StageTimer()
        if scan.scanner != self.scanner:
            raise ValueError(f"scan from {scan.scanner!r} given to the {self.scanner!r} matcher")
        is_reference = not self.has_reference
        box_set = self._box_set  # read once: a concurrent set_boxes waits for the next scan
        position, rpy = self._scan_pose(prior, is_reference)
        pre = self._preprocess(scan, prior, position, rpy, is_reference, box_set)
        timer.lap("preprocess")
        viewpoint = scanner_origin_in_plane(self.mount, rpy, self.projection)
        seed_t = plane_position(position, self.projection)
        dets = detect_landmarks(
            pre.points, pre.beam_index, self._landmark_cfg, self.rng, viewpoint, scan.step_rad,
            predicted=None if is_reference else self._predicted_map(seed_t),
            extent_margin_m=self.cfg.association.line_extent_margin_m,
            dropped_points=pre.dropped_points,
        )
        if self._finds_member_ends and (is_reference or self._needs_member_ends(scan.t)):
            dets = replace(dets, ends=member_ends(
                pre.points, pre.beam_index, viewpoint, self.cfg.landmarks.member_ends,
                n_beams=pre.n_beams, max_range_m=self.cfg.preprocess.max_range_m,
                dropped_points=pre.dropped_points,
            ))
        if self.derolls_vertical_lines and prior.surfaces is not None:
            cut = deroll_vertical_lines(
                dets, pre.points, pre.points_levelled_3d, prior.surfaces,
                self.cfg.landmarks.vertical_cuts,
                scanner_y_m=float(level_points(self.mount.position[None, :], rpy, "xy")[0, 1]),
                sway_sigma_m=float(prior.position_sigma[1]),
                noise_sigma_m=self.cfg.landmarks.noise_sigma_m,
            )
            dets, pre = cut.detections, replace(pre, points=cut.points)
        timer.lap("landmarks")
        beam_dt = abs(scan.step_rad) / (2.0 * np.pi * scan.scan_rate_hz)
        map_t = map_prior = None
        if is_reference:
            if not dets.all:
                return self._result(pre, dets, rpy, timer, status="no_reference")
            self._set_reference(pre, dets, seed_t, scan.t)
            # The map describes the instant its landmark points were seen, on average.
            offset = beam_dt * float(np.mean(pre.beam_index[dets.labels >= 0]))
            map_t = scan.t + offset
            map_prior = _pose_after(position, rpy, prior, offset)
        assoc = self._matching.associate(dets, seed_t)
        timer.lap("association")
        fit, status, mean_beam = self._matching.fit(
            pre, dets, assoc, seed_t, plane_position(prior.position_sigma, self.projection))
        measurement, dropped = None, _NO_DIRS
        if fit is not None:
            measurement, dropped = self._measurement(fit, scan.t, rpy)
            if measurement is not None and self._matching.ends_only:
                measurement = replace(measurement, member_ends_only=True)
            if measurement is None:
                status = "no_match"
            elif map_t is not None:
                # The scan the map is made of is measured at the map's own instant: stamped
                # before it, the filter would apply it before the map's anchor exists, as an
                # absolute fix at the prior (a vertical map built 0.25 s after the start fixed
                # heave there, ~0.5 cm off, with a σ of a few mm).
                measurement = _restamp(measurement, position, rpy, prior, map_t - scan.t)
            elif mean_beam is not None:
                measurement = _restamp(measurement, position, rpy, prior, beam_dt * mean_beam)
        timer.lap("matching")
        ids = self._map_ids(dets, assoc)  # before the update may drop landmarks
        if assoc is not None and fit is not None and not is_reference:
            self.map.update(
                dets, assoc, fit.translation, fit.angle, scan.t,
                converged=prior.converged, mean_residuals=fit.landmark_residuals,
                refine=self._refines_shape and measurement is not None and fit.converged,
            )
        if is_reference and status == "ok":
            status = "reference"
        discarded = not is_reference and self._map_is_lost(status, dets, scan.t)
        if discarded:
            self.reset()
        return self._result(pre, dets, rpy, timer, status=status, measurement=measurement,
                            is_reference=is_reference, ids=ids, fit=fit, dropped=dropped,
                            map_t=map_t, map_prior_pose=map_prior, map_discarded=discarded)

    def _map_is_lost(self, status: str, dets: LandmarkSet, t: float) -> bool:
        """True once no scan has matched the map for ``association.rebuild_after_s`` since
        one first detected landmarks it did not match, and this one did again. A scan that
        detected nothing says nothing about the map either way."""
        limit = self.cfg.association.rebuild_after_s
        if status != "no_match" or limit <= 0.0:
            self._unmatched_since = None
            return False
        if not dets.all:
            return False
        if self._unmatched_since is None:
            self._unmatched_since = t
        return t - self._unmatched_since >= limit

    # -----------------------------------------------------------------------------------
    def _predicted_map(
        self, seed_t: NDArray[np.float64]
    ) -> tuple[NDArray[np.int64], NDArray[np.float64]] | None:
        """The map's landmarks where the prediction puts them in the levelled scan (its
        points are in L's axes, relative to the predicted position ``seed_t``), for the
        detector to claim the points they explain first; None in thesis matching (no map)."""
        if self._thesis or not self.map.landmarks:
            return None
        kinds, geom = self.map.arrays()
        return kinds, transform_geometry(geom, kinds, -float(seed_t[0]), -float(seed_t[1]), 0.0)

    @property
    def derolls_vertical_lines(self) -> bool:
        """Whether this scanner's near-vertical lines are corrected for the roll by the
        horizontal map (``ScanPrior.surfaces``); only the map fit uses them."""
        return (self.projection == "xz" and self.cfg.icp.xz_vertical_lines == "derolled"
                and not self._thesis)

    @property
    def _finds_member_ends(self) -> bool:
        # Heave from the ends of vertical members: only in x–z, and only with a map to keep
        # them in.
        return (self.projection == "xz" and self.cfg.landmarks.member_ends.enabled
                and not self._thesis)

    def _needs_member_ends(self, t: float) -> bool:
        # After the reference (whose ends the map keeps), only while the map has shown no
        # height for unmeasured_after_s: an end's error is the beam spacing at a grazing
        # top, which moves slowly with the heave. Beside slab and deck lines, even only in
        # the scans that missed those, they cost heave on the random population (seed 1:
        # 21 → 18 and 20 runs meeting every target). A tube the legs hide but for a glimpse
        # now and then does not hold heave.
        return bool(self.map.ends.ends) and not _height_seen_since(
            self.map, t - self.cfg.fusion.axes.unmeasured_after_s)

    @property
    def _refines_shape(self) -> bool:
        # Shape refinement only for the horizontal scanner: in x–z the near-vertical lines the
        # fit ignores move with sway and heading, and refining the rest did not help heave.
        return self.cfg.association.refine_shape and self.projection == "xy"

    def _scan_pose(
        self, prior: ScanPrior, is_reference: bool
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """The (position, rpy) the scan is levelled and seeded with: the prior's, or for a
        reference scan the origin with the prior's roll and pitch (unless
        ``reference_from_prior``)."""
        rpy = _vec3(prior.rpy).copy()
        position = _vec3(prior.position)
        if is_reference and not prior.reference_from_prior:
            rpy[2] = 0.0
            position = np.zeros(3)
        return position, rpy

    def _preprocess(
        self,
        scan: LaserScan,
        prior: ScanPrior,
        position: NDArray[np.float64],
        rpy: NDArray[np.float64],
        is_reference: bool,
        box_set: BoxSet,
    ) -> PreprocessedScan:
        pcfg = self.cfg.preprocess
        dyn = (
            self.map.extent(pcfg.dynamic_box_margin_m)
            if pcfg.dynamic_box and not is_reference
            else None
        )
        return preprocess_scan(
            scan, self.mount, pcfg, self.projection, rpy, position,
            prior.velocity, prior.angular_rate,
            dynamic_box=dyn, rotation_mount=self._rotation_mount, boxes=box_set,
        )

    def _set_reference(self, pre: PreprocessedScan, dets: LandmarkSet, seed_t, t: float) -> None:
        self.reference_t = t
        self.map.initialise(dets, seed_t, 0.0)
        self._matching.set_reference(pre, dets, seed_t)

    def _measurement(
        self, fit: IcpResult, t: float, rpy: NDArray[np.float64]
    ) -> tuple[PoseMeasurement | None, NDArray[np.float64]]:
        icfg = self.cfg.icp
        return measurement_from_fit(
            fit, self.projection, rpy, t, self.scanner,
            observability_length_m=icfg.observability_length_m,
            max_direction_sigma_m=icfg.max_direction_sigma_m,
            systematic_sigma=self._systematic_sigma,
        )

    def _map_ids(self, dets: LandmarkSet, assoc: Association | None) -> list[int]:
        """Per detection: the id of its map landmark, or −1."""
        ids = [-1] * len(dets.kinds)
        for i, j in assoc.pairs if assoc is not None else ():
            ids[i] = self.map.landmarks[j].id
        return ids

    def _result(
        self,
        pre: PreprocessedScan,
        dets: LandmarkSet,
        rpy: NDArray[np.float64],
        timer: StageTimer,
        *,
        status: str,
        measurement: PoseMeasurement | None = None,
        is_reference: bool = False,
        ids: list[int] | None = None,
        fit: IcpResult | None = None,
        dropped: NDArray[np.float64] = _NO_DIRS,
        map_t: float | None = None,
        map_prior_pose: NDArray[np.float64] | None = None,
        map_discarded: bool = False,
    ) -> ScanMatchResult:
        # A scan that made the map is its reference whatever its own fit said (an x–z scan of
        # vertical lines only has nothing to fit): the filter anchors the map at it.
        is_reference = is_reference and status != "no_reference"
        return ScanMatchResult(
            t=pre.t,
            scanner=self.scanner,
            projection=self.projection,
            measurement=measurement,
            is_reference=is_reference,
            status=status,
            detections=dets,
            map_ids=tuple(ids if ids is not None else [-1] * len(dets.kinds)),
            points_levelled=pre.points,
            points_levelled_3d=pre.points_levelled_3d,
            rpy_used=rpy,
            alignment=fit,
            residual_m=fit.rmse if fit is not None else float("nan"),
            n_inliers=fit.n_inliers if fit is not None else 0,
            landmarks_used=fit.landmarks_used if fit is not None else 0,
            dropped_directions=dropped,
            points_kept=pre.count,
            points_dropped=pre.n_dropped,
            timings=timer.timings(),
            map_t=map_t if is_reference else None,
            map_prior_pose=map_prior_pose if is_reference else None,
            map_discarded=map_discarded,
        )


class Matching(Protocol):
    """How a :class:`ScanMatcher` turns one scan's detections into a 2-D fit."""

    ends_only: bool
    """Whether the last :meth:`fit` was the tops of vertical members alone."""

    def set_reference(self, pre: PreprocessedScan, dets: LandmarkSet, seed_t) -> None:
        """The reference scan (its detections at ``seed_t`` in L's plane)."""

    def shift(self, delta: NDArray[np.float64]) -> None:
        """The reference moved by ``delta`` (2,) m (see :meth:`ScanMatcher.shift_reference`)."""

    def associate(self, dets: LandmarkSet, seed_t) -> Association | None:
        """Detections paired with map landmarks at the predicted pose (None: no pairing)."""

    def fit(
        self, pre: PreprocessedScan, dets: LandmarkSet, assoc: Association | None, seed_t,
        seed_sigma: NDArray[np.float64] | None = None,
    ) -> tuple[IcpResult | None, str, float | None]:
        """The fit (or None), its status and the mean beam index of its points (None: the
        fit is stamped at the first beam); ``seed_sigma`` (2,) is the σ of ``seed_t``."""


class MapMatcher:
    """Default matching: associate detections with the landmark map at the predicted pose,
    then fit the scan's points to their map landmarks (:func:`lru_core.icp.align_to_landmarks`)."""

    def __init__(self, cfg: PipelineConfig, projection: Projection, landmark_map: LandmarkMap):
        self.cfg = cfg
        self.projection = projection
        self.map = landmark_map
        self.ends_only = False
        mode = cfg.icp.map_landmark_uncertainty
        self._map_uncertainty = mode == "both" or mode == projection
        slope = cfg.icp.line_bias_slope
        self._bias_slope = slope == "both" or slope == projection

    def set_reference(self, pre: PreprocessedScan, dets: LandmarkSet, seed_t) -> None:
        """Nothing beyond the map, which the :class:`ScanMatcher` initialises."""

    def shift(self, delta: NDArray[np.float64]) -> None:
        """Nothing beyond the map, which the :class:`ScanMatcher` shifts."""

    def associate(self, dets: LandmarkSet, seed_t) -> Association:
        assoc, _ = self.map.associate(dets, seed_t, 0.0)
        return assoc

    def fit(
        self, pre: PreprocessedScan, dets: LandmarkSet, assoc: Association | None, seed_t,
        seed_sigma: NDArray[np.float64] | None = None,
    ) -> tuple[IcpResult | None, str, float | None]:
        """The point-to-landmark fit, its status and the mean beam index of its points."""
        self.ends_only = False
        if assoc is None or not assoc.pairs:
            return None, "no_match", None
        lut = np.full(len(dets.all) + 1, -1, dtype=np.int64)
        for i, j in assoc.pairs:
            lut[i] = j
        point_map = lut[dets.labels]  # labels == −1 picks lut[−1] == −1
        point_map = self.map.assign_line_points(pre.points, dets.labels, point_map, assoc,
                                                seed_t)
        kinds, geom = self.map.arrays()
        free = None
        tilt = None
        mode = self.cfg.icp.xz_vertical_lines
        if self.projection == "xz" and mode != "full":
            # Vertical lines in x–z: normal closer to x than to z (see the config field).
            vertical = (kinds == KIND_LINE) & (np.abs(geom[:, NX]) > np.abs(geom[:, NY]))
            used = np.zeros_like(vertical)
            if mode == "direction":
                used = vertical
            elif mode == "derolled":
                # Only where both the map line and this scan's piece were corrected for roll.
                used = vertical & np.array([lm.derolled for lm in self.map.landmarks], bool)
                point_derolled = np.zeros(len(dets.all) + 1, dtype=bool)
                if dets.derolled is not None:
                    point_derolled[:-1] = dets.derolled
                unused = ~point_derolled[dets.labels]
                point_map = np.where(unused & vertical[np.maximum(point_map, 0)], -1, point_map)
                tilt = _tilt_variance_by_map_landmark(dets, assoc, kinds.shape[0])
            dropped = (point_map >= 0) & (vertical & ~used)[np.maximum(point_map, 0)]
            point_map = np.where(dropped, -1, point_map)
            free = used if used.any() else None
        sel = point_map >= 0
        # The scan carries member ends only where the map shows no height otherwise
        # (ScanMatcher._needs_member_ends), and they count only where no line holds the fit.
        ends = self.map.ends.match(dets, pre.points, seed_t, seed_sigma)
        if int(np.count_nonzero(sel)) >= self.cfg.icp.min_points:
            ends = NO_END_ROWS
        elif not ends.count:
            return None, "too_few_points", None
        else:
            # A member's end alone is a measurement of its direction; a few stray line
            # points beside it are not.
            sel[:] = False
        shape = (self.map.shape_covariances() if self._map_uncertainty
                 else np.zeros((kinds.shape[0], 3)))
        if tilt is not None:
            shape[:, 0] += tilt
        points, index = pre.points[sel], point_map[sel]
        if ends.count:
            caps = kinds.shape[0] + np.arange(ends.count)
            points, index = np.vstack([points, ends.points]), np.concatenate([index, caps])
            kinds = np.concatenate([kinds, np.full(ends.count, KIND_LINE)])
            geom = np.vstack([geom, ends.geometry])
            free = None if free is None else np.concatenate([free, np.zeros(ends.count, bool)])
            shape = np.vstack([shape, np.column_stack(
                [np.zeros(ends.count), ends.variances, np.zeros(ends.count)])])
        fit = align_to_landmarks(
            points, index, kinds, geom, (seed_t, 0.0), self.cfg.icp,
            self.cfg.association.line_extent_margin_m, free, shape, self._bias_slope,
        )
        beams = np.concatenate([pre.beam_index[sel], ends.beams])
        self.ends_only = bool(ends.count)
        return fit, "ok", float(np.mean(beams))


def _tilt_variance_by_map_landmark(
    dets: LandmarkSet, assoc: Association, n_map: int
) -> NDArray[np.float64]:
    """(K,) per map landmark, the angle variance this scan's roll correction adds to the
    pieces matched to it (:mod:`lru_core.landmarks.cuts`): a systematic tilt of each piece."""
    out = np.zeros(n_map)
    if dets.tilt_variance is None:
        return out
    for i, j in assoc.pairs:
        out[j] += dets.tilt_variance[i]
    return out


def _height_seen_since(landmark_map: LandmarkMap, since: float) -> bool:
    """Whether an x–z map has a landmark that measures height (an arc, or a line whose
    normal is nearer vertical than horizontal) that a scan matched at ``since`` or later."""
    for lm in landmark_map.landmarks:
        g = lm.geometry
        if lm.kind is LandmarkKind.LINE and abs(g[NY]) < abs(g[NX]):
            continue
        if lm.last_seen_t >= since:  # False for nan: not matched since the map was made
            return True
    return False


class ThesisMatcher:
    """Thesis section 4.4.1 / algorithm 5: ICP of all inliers against the reference scan's
    landmarks, seeded with the prediction. It owns that reference (:class:`_ThesisReference`,
    made from the reference scan's detections)."""

    ends_only = False  # the thesis has no member ends

    def __init__(self, cfg: PipelineConfig) -> None:
        self.cfg = cfg
        self._reference: _ThesisReference | None = None
        self._anchor: NDArray[np.float64] | None = None
        """Where the reference's first inlier is now (it follows :meth:`shift`)."""

    def set_reference(self, pre: PreprocessedScan, dets: LandmarkSet, seed_t) -> None:
        inliers = dets.labels >= 0
        points = pre.points[inliers] + seed_t
        self._anchor = points[0].copy() if points.shape[0] else None
        self._reference = (
            _thesis_reference(pre, dets, points[0] - pre.points[inliers][0], points[0])
            if points.shape[0] >= 3 else None
        )

    def shift(self, delta: NDArray[np.float64]) -> None:
        if self._anchor is not None:
            self._anchor = self._anchor + delta

    def associate(self, dets: LandmarkSet, seed_t) -> None:
        """The thesis matching pairs nothing: ICP finds the nearest reference points."""
        return None

    def fit(
        self, pre: PreprocessedScan, dets: LandmarkSet, assoc: Association | None, seed_t,
        seed_sigma: NDArray[np.float64] | None = None,
    ) -> tuple[IcpResult | None, str, float | None]:
        """With the 7 cm rule on, a result that lands ``fixed_jump_m`` or more from the
        prediction on an axis is recomputed with only the lines (if the number of arcs differs
        from the reference) or only the arcs (if the number of lines differs); the fallback
        is kept only if it passes. Whether a failing result is used is the filter's decision
        (same comparison, see ThesisWienerKf). The fit is stamped at the first beam."""
        ref = self._moved_reference()
        inl = dets.labels >= 0
        if ref is None or np.count_nonzero(inl) < self.cfg.icp.min_points:
            return None, "too_few_points", None
        fit = align(pre.points[inl], ref.points, (seed_t, 0.0), self.cfg.icp,
                    target_normals=ref.normals, target_tree=ref.tree)
        jump = self.cfg.fusion.gate.fixed_jump_m
        if self.cfg.fusion.thesis.gate_mode != "fixed_7cm" or _thesis_passes(fit, seed_t, jump):
            return fit, "ok", None
        kind = _thesis_fallback_kind(dets, ref)
        if kind is None:
            return fit, "ok", None
        sel = inl.copy()
        sel[inl] = dets.kinds[dets.labels[inl]] == kind
        ref_sel = ref.kinds == kind
        if min(np.count_nonzero(sel), np.count_nonzero(ref_sel)) < self.cfg.icp.min_points:
            return fit, "ok", None
        retry = align(pre.points[sel], ref.points[ref_sel], (seed_t, 0.0), self.cfg.icp,
                      target_normals=ref.normals[ref_sel])
        return (retry, "ok", None) if _thesis_passes(retry, seed_t, jump) else (fit, "ok", None)

    def _moved_reference(self) -> _ThesisReference | None:
        """The reference, moved to follow :meth:`shift` since it was last used."""
        ref = self._reference
        if ref is None or self._anchor is None:
            return ref
        shift = self._anchor - ref.anchor
        if np.any(shift != 0.0):
            moved = ref.points + shift
            ref = replace(ref, anchor=self._anchor.copy(), points=moved, tree=cKDTree(moved))
            self._reference = ref
        return ref


def _pose_after(
    position: NDArray[np.float64], rpy: NDArray[np.float64], prior: ScanPrior, dt: float
) -> NDArray[np.float64]:
    """(6,) the pose ``dt`` s after the scan's first beam as the de-skew assumed it: position
    moved by ``v·dt`` (L), attitude turned by ``ω·dt`` (B)."""
    rate = _vec3(prior.angular_rate) * dt
    turned = rpy_to_matrix(*rpy) @ exp_so3(rate)
    return np.concatenate([position + _vec3(prior.velocity) * dt, matrix_to_rpy(turned)])


def _restamp(
    m: PoseMeasurement,
    position: NDArray[np.float64],
    rpy: NDArray[np.float64],
    prior: ScanPrior,
    dt: float,
) -> PoseMeasurement:
    """The measurement as one of the pose at ``m.t + dt``, the mean beam time of its points.

    De-skew moved every point to the first-beam time with the prior's velocity, so a fit
    stamped there carries ``(v_true − v_prior)·dt`` of velocity error — several cm at start-up,
    when the velocity is not known yet (and frozen into the reference map). Moved by the same
    prior to the time its landmarks were actually seen, it measures the pose there instead,
    and the filter's own dynamics take care of the velocity.
    """
    if dt == 0.0:
        return m
    shift = _pose_after(position, rpy, prior, dt) - np.concatenate([position, rpy])
    shift[3:] = wrap_angle(shift[3:])
    return replace(m, t=m.t + dt, z=m.z + m.H @ shift)


def _landmark_views(res: ScanMatchResult) -> tuple[LandmarkView, ...]:
    dets = res.detections
    nd = dets.kinds.shape[0]
    if nd == 0:
        return ()
    a, b = PLANE_AXES[res.projection]
    third = 3 - a - b
    lab = dets.labels
    sel = lab >= 0
    counts = np.bincount(lab[sel], minlength=nd)
    heights = np.bincount(lab[sel], weights=res.points_levelled_3d[sel, third], minlength=nd)
    heights = heights / np.maximum(counts, 1)
    g = dets.geometry
    is_arc = dets.kinds[:, None] == KIND_ARC
    # Arc: centre (twice); line: the two segment ends; in the levelled plane.
    start, end = segment_ends(g)
    p0 = np.where(is_arc, g[:, CENTRE], start)
    p1 = np.where(is_arc, g[:, CENTRE], end)
    lev = np.empty((nd, 2, 3))
    lev[:, 0, a], lev[:, 0, b] = p0[:, 0], p0[:, 1]
    lev[:, 1, a], lev[:, 1, b] = p1[:, 0], p1[:, 1]
    lev[:, :, third] = heights[:, None]
    rpy = res.rpy_used
    body = lev @ rpy_to_matrix(rpy[0], rpy[1], rpy[2])  # rows · R_LB = (R_LBᵀ p)ᵀ
    if res.alignment is not None:
        tr, ang = res.alignment.translation, res.alignment.angle
    else:
        tr, ang = np.zeros(2), 0.0
    rows = transform_geometry(g, dets.kinds, float(tr[0]), float(tr[1]), float(ang))
    out = []
    for i in range(nd):
        kind = kind_of(dets.kinds[i])
        arc = kind is LandmarkKind.ARC
        out.append(
            LandmarkView(
                map_id=res.map_ids[i],
                kind=kind,
                geometry_level=rows[i],
                points_body=body[i, :1] if arc else body[i],
                radius=float(g[i, RADIUS]) if arc else 0.0,
            )
        )
    return tuple(out)


_THESIS_LINE_SAMPLE_M = 0.002
"""Spacing of the points that stand for a reference landmark in thesis matching, m. The raw
inliers are ~3 cm apart at 10 m: point-to-point ICP then snaps the scan to that grid along a
wall or round a pillar (a local minimum every sample spacing that the other landmarks cannot
pull it out of). The thesis avoided long walls (maxLength 2 m); 2 mm samples of the refit
line or circle keep walls usable while the matching stays point-to-point."""


@dataclass(frozen=True)
class _ThesisReference:
    """The reference scan's landmarks as the thesis matching uses them."""

    anchor: NDArray[np.float64]
    """(2,) where the reference scan's first inlier was when these points were placed."""
    points: NDArray[np.float64]
    """(M, 2) 2 mm samples of each refit line / circle over its inliers' extent, in the plane
    of L, m."""
    normals: NDArray[np.float64]
    """(M, 2) unit normals of the landmark at each point."""
    kinds: NDArray[np.int64]
    """(M,) each point's landmark kind code (:mod:`lru_core.landmarks.geometry`)."""
    tree: cKDTree
    n_lines: int
    n_arcs: int


def _kind_counts(kinds: NDArray[np.int64]) -> tuple[int, int]:
    """(lines, arcs) among landmark kinds."""
    n_lines = int(np.count_nonzero(kinds == KIND_LINE))
    return n_lines, int(kinds.shape[0]) - n_lines


def _thesis_reference(
    pre: PreprocessedScan,
    dets: LandmarkSet,
    offset: NDArray[np.float64],
    anchor: NDArray[np.float64],
) -> _ThesisReference:
    """The reference scan's detections as samples, moved by ``offset`` (2,) into L's plane."""
    pts, nrm, kinds = [], [], []
    g = dets.geometry
    for i in range(g.shape[0]):
        if dets.kinds[i] == KIND_LINE:
            row = g[i]
            s = np.arange(row[S_MIN], row[S_MAX] + 0.5 * _THESIS_LINE_SAMPLE_M,
                          _THESIS_LINE_SAMPLE_M)
            p = row[OFFSET] * row[NORMAL] + s[:, None] * row[TANGENT]
            n = np.broadcast_to(row[NORMAL], p.shape)
        else:  # the refit circle over the inliers' angular span
            centre, radius = g[i, CENTRE], g[i, RADIUS]
            d = pre.points[dets.labels == i] - centre
            mid = np.arctan2(d[:, 1].sum(), d[:, 0].sum())
            rel = np.angle(np.exp(1j * (np.arctan2(d[:, 1], d[:, 0]) - mid)))
            ang = mid + np.arange(rel.min(), rel.max() + 1e-12, _THESIS_LINE_SAMPLE_M / radius)
            n = np.column_stack([np.cos(ang), np.sin(ang)])
            p = centre + radius * n
        pts.append(p + offset)
        nrm.append(n)
        kinds.append(np.full(p.shape[0], dets.kinds[i], dtype=np.int64))
    points = np.concatenate(pts)
    n_lines, n_arcs = _kind_counts(dets.kinds)
    return _ThesisReference(
        anchor=anchor.copy(), points=points,
        normals=np.ascontiguousarray(np.concatenate(nrm)), kinds=np.concatenate(kinds),
        tree=cKDTree(points), n_lines=n_lines, n_arcs=n_arcs,
    )


def _thesis_passes(fit: IcpResult, seed_t: NDArray[np.float64], jump_m: float) -> bool:
    """The 7 cm rule: every translation component within ``jump_m`` of the prediction."""
    return bool(np.all(np.abs(fit.translation - seed_t) < jump_m))


def _thesis_fallback_kind(dets: LandmarkSet, ref: _ThesisReference) -> int | None:
    """Algorithm 5's fallback: only lines if the arc count differs from the reference, only
    arcs if the line count differs; None if both or neither differ (keep the result)."""
    n_lines, n_arcs = _kind_counts(dets.kinds)
    lines_differ, arcs_differ = n_lines != ref.n_lines, n_arcs != ref.n_arcs
    if arcs_differ and not lines_differ:
        return KIND_LINE
    if lines_differ and not arcs_differ:
        return KIND_ARC
    return None
