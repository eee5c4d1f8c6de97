"""Configuration of RANSAC line and arc detection (thesis 4.3, table 4.1)."""

from __future__ import annotations

from typing import Literal

from pydantic import Field, model_validator

from ._base import StrictModel


class LineRansacConfig(StrictModel):
    """RANSAC line settings (thesis table 4.1: iterNum 30, thDist 0.02 m, thInl 25,
    maxLength 2 m)."""

    iterations: int = Field(
        30, ge=1, le=100000, description="Hypotheses per line search (iterNum)."
    )
    inlier_distance_m: float = Field(
        0.02, gt=0.0, description="Max perpendicular distance of an inlier (thDist), m."
    )
    min_inliers: int = Field(
        20,
        ge=2,
        description=(
            "Minimum inliers of a line (thInl). The thesis used 25; a deck seen at grazing "
            "incidence returns about that many points over 4 m, so with 25 it flickered in and "
            "out of the detections and left heave unmeasured for seconds (sled ss4). 20 keeps "
            "it; min_length_m and max_rms_m still reject short or ragged runs."
        ),
    )
    max_length_m: float = Field(
        40.0,
        gt=0.0,
        description=(
            "Longest accepted line after the refit, m. The thesis used 2 m; our measurement "
            "uses walls and deck edges (the vertical scanner sees decks several metres long), "
            "so the default only rejects lines longer than the bounding box."
        ),
    )
    min_length_m: float = Field(0.3, ge=0.0, description="Shortest accepted line after refit, m.")
    max_count: int = Field(3, ge=0, le=50, description="Lines searched per scan (nlines).")
    max_rms_m: float = Field(
        0.014, gt=0.0, description="Largest RMS distance of the inliers to the refit line, m."
    )
    sample_window_points: int = Field(
        24, ge=1, description="Local sampling: the 2nd point is within this many points of the 1st."
    )


class LineMergeConfig(StrictModel):
    """One physical line is one landmark. Map lines that are collinear by their own
    uncertainty are always merged (:meth:`lru_core.association.LandmarkMap.update`); with
    ``in_detection``, detected lines also grow over the free collinear pieces of their wall
    and are merged before matching (:mod:`lru_core.landmarks.merge`). One set of tolerances
    serves both."""

    in_detection: bool = Field(
        False,
        description=(
            "Also grow and merge collinear line pieces in detection. Off by default: on, "
            "every case is still met, but the population's accuracy is mixed (better medians "
            "on one seed, worse on another, the same worst runs), the sled cases' p95 rises, "
            "and the laser update takes twice as long; see the README (Map maintenance)."
        ),
    )
    angle_deg: float = Field(
        2.0,
        gt=0.0,
        le=30.0,
        description=(
            "Largest difference of two lines' normals to merge them, deg (a cap on the "
            "statistical tolerance below). Pieces of ~30 points have σ ≈ 0.5° each; the "
            "offsets and the joint fit decide the rest."
        ),
    )
    angle_sigmas: float = Field(
        3.0,
        gt=0.0,
        description=(
            "Two lines' normals must also agree within this many standard deviations of "
            "their angle difference (from each line's covariance, or a piece's residuals and "
            "length), but never tighter than angle_floor_deg: two well-measured walls meeting "
            "at 1.4° stay two lines."
        ),
    )
    angle_floor_deg: float = Field(
        0.3, gt=0.0, description="Smallest angle tolerance of a merge, deg."
    )
    gap_m: float = Field(
        4.0,
        ge=0.0,
        description=(
            "Largest gap along the line between two lines (or a line and a free piece it "
            "grows over), m: a 1 m leg 4 m in front of a wall casts a ~3 m shadow on it."
        ),
    )
    end_offset_m: float = Field(
        0.03,
        gt=0.0,
        description="Largest distance of any end of two map lines from their joint line, m.",
    )
    piece_offset_m: float = Field(
        0.02,
        gt=0.0,
        description=(
            "In detection: largest mean distance of a piece's points from the joint line, m."
        ),
    )
    min_piece_points: int = Field(
        8,
        ge=2,
        description=(
            "In detection: a free run must have this many points on the line to be taken into "
            "it (a pillar or post crossing the line leaves only one or two)."
        ),
    )


class ArcRansacConfig(StrictModel):
    """RANSAC arc (pillar) settings. Thesis table 4.1: iterNum 200, thDist 0.005 m, thInl 6,
    radius 0.15–0.20 m."""

    iterations: int = Field(
        200, ge=1, le=100000, description="Hypotheses per arc search (iterNum)."
    )
    inlier_distance_m: float = Field(
        0.03,
        gt=0.0,
        description=(
            "Max radial distance of an inlier (thDist), m. The thesis used 0.005 m, which is "
            "below the LMS511's ~7 mm range noise plus 1 mm quantisation: most true pillar "
            "points would be rejected. Real targets return 7–12 mm of noise (dull or wet "
            "steel, long range) plus the systematic pattern; at 0.02 m a 12 mm scanner's "
            "walk along a monopile broke every few beams and the arc was never found. 0.03 m "
            "≈ 2.5σ of the noisiest; people and ghosts are rejected by the radius, RMS, chord, "
            "curvature and convexity checks instead (config/thesis.toml keeps 0.02 m)."
        ),
    )
    min_inliers: int = Field(6, ge=3, description="Minimum inliers of an arc (thInl).")
    min_radius_m: float = Field(
        0.1,
        gt=0.0,
        description=(
            "Smallest pillar radius (minRadius), m. The thesis's rig had 0.15–0.20 m pillars "
            "(config/thesis.toml keeps that band); offshore legs, tubes and monopiles span "
            "0.1–5 m, and each landmark's radius is estimated and kept in the map instead."
        ),
    )
    max_radius_m: float = Field(
        5.0, gt=0.0, description="Largest pillar radius (maxRadius), m: a 10 m monopile."
    )
    max_count: int = Field(
        6,
        ge=0,
        le=50,
        description=(
            "Arcs searched per scan (narcs). The thesis's 3 (config/thesis.toml) let a scene "
            "with more pillars find a different three each scan, so pillars flickered in and "
            "out of the match; 6 covers a jacket's legs. A search that finds nothing ends them."
        ),
    )
    hypothesis_radius_slack_m: float = Field(
        0.08,
        ge=0.0,
        description=(
            "A 3-point hypothesis is scored if its radius lies within the bounds widened by "
            "this much (3-point radii are noisy); the refit must lie within the true bounds, m."
        ),
    )
    max_rms_m: float = Field(
        0.02,
        gt=0.0,
        description=(
            "Largest RMS radial residual of the refit circle, m: above the 7–12 mm noise of "
            "real targets (config/thesis.toml keeps 0.012 m)."
        ),
    )
    min_chord_fraction: float = Field(
        0.6,
        ge=0.0,
        le=1.0,
        description=(
            "Angular coverage: the extreme inliers must span at least this fraction of the "
            "chord the scanner can see of the fitted circle (≈ the diameter for a small "
            "pillar, less for a monopile close by). A leg (r ≈ 7 cm) fitted with a "
            "pillar-sized radius fails this."
        ),
    )
    min_curvature_significance: float = Field(
        25.0,
        ge=0.0,
        description=(
            "The circle must explain the inliers better than one straight line by this many "
            "noise variances ((SSE_line − SSE_circle) / σ²): a flat box face or a piece of "
            "wall is no pillar, however well a 5 m circle fits it. A line piece that a circle "
            "within the radius bounds explains this much better is left to the arc search."
        ),
    )
    corner_variance_ratio: float = Field(
        0.5,
        ge=0.0,
        le=1.0,
        description=(
            "Not a corner: if two lines meeting at one inlier leave a residual variance below "
            "this fraction of the circle's, the run is a box corner, not a pillar."
        ),
    )
    wide_sample_window_points: int = Field(
        60,
        ge=1,
        description=(
            "Every fourth hypothesis draws its 2nd and 3rd points within this many points "
            "instead of sample_window_points: three points a few beams apart on a monopile "
            "several metres across fix no radius."
        ),
    )
    free_space_check: bool = Field(
        True,
        description=(
            "Beyond both ends of an arc, every beam whose ray meets the fitted circle must "
            "return from it and the first ray past its silhouette must pass behind it; between "
            "its ends no ray may pass through it and return from behind. Rejects legs (two "
            "side by side fit one torso-sized circle, with the wall showing between them), "
            "torsos and, with bridge_occlusions off, partly hidden pillars."
        ),
    )
    sample_window_points: int = Field(
        6,
        ge=1,
        description=(
            "Local sampling: the 2nd and 3rd points are within this many points either side "
            "of the 1st (a 0.2 m pillar at 6.5 m spans ~21 beams)."
        ),
    )
    bridge_occlusions: bool = Field(
        True,
        description=(
            "An arc's run goes on behind beams that return from something nearer than the "
            "circle (landing tubes before a monopile, a post before a leg): those beams are "
            "no misses and leave no gap. Off, each piece between two occluders is its own "
            "run, too short a part of the circle to pass min_chord_fraction, and a monopile "
            "behind its boat landing is no landmark at all. On, the same holds at the run's "
            "ends (a tube hiding a monopile's rim leaves the free-space check to the beams "
            "past it), and a beam whose echo the boxes dropped is no miss if that echo lies on "
            "the circle (the box's near edge cutting a tube's front)."
        ),
    )

    @model_validator(mode="after")
    def _radius_order(self) -> "ArcRansacConfig":
        if not self.min_radius_m < self.max_radius_m:
            raise ValueError("min_radius_m must be smaller than max_radius_m")
        return self


class XzLineConfig(StrictModel):
    """Line settings of the vertical scanner's x–z plane where they differ from ``line``
    (None: as ``line``), for heave from what real structures offer (issue 11). There the
    horizontal surfaces are slab edges and undersides seen steeply from below or above: at
    20° grazing the beams land ~3× as far apart as on a face seen square, so a 0.8 m
    underside at 11 m is 7–8 points, and the longer near-vertical lines of legs, boxes and
    walls, which the fit ignores (``icp.xz_vertical_lines``), take the line slots first.
    The horizontal scanner keeps ``line``'s values: short lines there are railings, posts
    and people, and relaxing them there cost sway on the random population."""

    min_inliers: int | None = Field(
        6, ge=2, description="Minimum inliers of a line in x–z (None: line.min_inliers)."
    )
    max_count: int | None = Field(
        6, ge=0, le=50, description="Lines searched per x–z scan (None: line.max_count)."
    )


class MemberEndConfig(StrictModel):
    """Where a near-vertical member in the vertical scanner's plane truly ends: a leg's top,
    a wall's upper edge (:mod:`lru_core.landmarks.ends`). Such an end is a height, and on a
    jacket whose slabs hide behind a leg the only one (issue 11)."""

    enabled: bool = Field(
        True, description="Find the ends of near-vertical members in x–z and fit heave to them."
    )
    max_tilt_deg: float = Field(
        12.0, ge=0.0, le=45.0,
        description="How far from vertical a member may lean, deg.",
    )
    open_beams: int = Field(
        2, ge=1, le=10,
        description="Beams past a run's last point that must see open space (no echo in "
        "range, or one behind the member's extension) for it to be an end.",
    )
    run_points: int = Field(
        10, ge=4, le=100,
        description="Points of a run's terminal piece, which must be straight and "
        "near-vertical for the run's last point to be a member's end.",
    )
    max_step_m: float = Field(
        0.2, gt=0.0, le=2.0,
        description="Neighbouring points farther apart than this end a run, m.",
    )
    straightness_m: float = Field(
        0.02, gt=0.0, le=0.2,
        description="Largest RMS of a terminal piece about its line, m.",
    )
    continuation_m: float = Field(
        0.05, gt=0.0, le=0.5,
        description="An echo past the end this close to the member's extension continues "
        "it (a gap, the next piece, what the box cut away), m.",
    )


class VerticalCutConfig(StrictModel):
    """Where the vertical scanner's plane cuts a vertical surface that the horizontal map
    knows (a monopile's face, a leg, a wall): a roll swings the plane sideways along the
    surface, and a surface not square to the plane's x then tilts the cut by tan α · tan roll
    (:mod:`lru_core.landmarks.cuts`). The horizontal map gives the surface at each point's
    sideways position, so the points are moved back to where the unrolled plane would have
    cut, and the line's direction measures pitch (``icp.xz_vertical_lines = "derolled"``,
    opt-in)."""

    tolerance_m: float = Field(
        0.10, gt=0.0, le=1.0,
        description="How far a point may lie off the surface the horizontal map predicts at "
        "its position and still be on it, m (a leaning leg leaves it with height).",
    )
    min_fraction: float = Field(
        0.9, gt=0.0, le=1.0,
        description="Share of a line's points that must lie on one surface for the line to "
        "be corrected; other near-vertical lines stay out of the fit.",
    )
    max_surface_angle_deg: float = Field(
        60.0, gt=0.0, lt=90.0,
        description="Steepest surface, against square to the plane's x, that is corrected "
        "(its slope, and the slope's error, grow as tan α), deg.",
    )
    max_tilt_sigma_deg: float = Field(
        0.05, gt=0.0, le=5.0,
        description="Largest σ of the tilt a correction may leave (the surface slope's error "
        "times the plane's lean): the fit weighs a line by its points, not by that σ, so a "
        "thin tube crossed off its centre would pull the pitch, deg.",
    )
    wait_for_horizontal_s: float = Field(
        0.5, ge=0.0, le=10.0,
        description="How long a vertical scanner's first map waits for a horizontal one to "
        "correct its lines with (a map made before it has no line that measures pitch), s.",
    )
    position_sigma_floor_m: float = Field(
        0.02, ge=0.0, le=1.0,
        description="Least σ of where the plane crosses a round member, beside the prior's "
        "sway σ: the map's centre and the two scanners' mounts, m.",
    )


class LandmarkConfig(StrictModel):
    """Settings for RANSAC line and arc detection (thesis table 4.1)."""

    seed: int = Field(0, ge=0, description="Seed of the RANSAC random generator (deterministic).")
    line: LineRansacConfig = Field(LineRansacConfig(), description="RANSAC line settings.")
    arc: ArcRansacConfig = Field(ArcRansacConfig(), description="RANSAC arc settings.")
    xz_line: XzLineConfig = Field(
        XzLineConfig(), description="Line settings of the vertical scanner's x–z plane."
    )
    line_merge: LineMergeConfig = Field(
        LineMergeConfig(),
        description="Merging collinear lines: in the map always, in detection if asked.",
    )
    member_ends: MemberEndConfig = Field(
        MemberEndConfig(), description="The ends of vertical members in the x–z plane."
    )
    vertical_cuts: VerticalCutConfig = Field(
        VerticalCutConfig(),
        description="Near-vertical x–z lines corrected for the roll by the horizontal map.",
    )
    sampling: Literal["local", "uniform"] = Field(
        "local",
        description=(
            "'local': the 2nd/3rd sample points are drawn within `sample_window_points` of the "
            "first in beam order (`line/arc.sample_window_points`; a pillar is ~12 of ~600 "
            "points, so uniform triples almost never land on one); 'uniform': the thesis's "
            "sampling over all points."
        ),
    )
    max_gap_points: int = Field(
        2,
        ge=0,
        description=(
            "A landmark's inliers must be contiguous in beam order: at most this many "
            "consecutive non-inlier or missing beams inside one landmark."
        ),
    )
    max_gap_m: float = Field(
        0.4, gt=0.0, description="Largest spatial gap between neighbouring inliers, m."
    )
    noise_sigma_m: float = Field(
        0.007, gt=0.0, description="Expected range noise (LMS511 ~7 mm), floor for covariances, m."
    )
    stop_confidence: float = Field(
        0.99,
        ge=0.0,
        lt=1.0,
        description=(
            "Adaptive RANSAC stopping: an attempt stops once a landmark at least as large as "
            "its best valid one would have been sampled with this probability, "
            "N = log(1 - p) / log(1 - P) with P the chance that one hypothesis samples only "
            "its inliers (w^s uniform, w times the partner's chance local; w = best inliers / "
            "candidate points). `line/arc.iterations` stay the cap. 0: always run them all."
        ),
    )
    claim_predicted: bool = Field(
        False,
        description=(
            "Before the random search, each map landmark predicted into the scan is refit on "
            "the points it explains (the same refit and checks as a RANSAC hypothesis), and "
            "those points are claimed; the search then runs on what is left. Points a "
            "predicted line explains are not arc candidates even when its refit fails. Off by "
            "default: the refit starts from the predicted geometry, so a prior ~2 cm off "
            "(the inlier distance) leaves a pillar's run too short to pass, and with "
            "arc.max_count taken by the others the search then finds an unmapped pillar "
            "instead (tests/core/test_association.py, hidden pillar). Starting the refit "
            "from a fit of the explained points is the next step."
        ),
    )

    def for_plane(self, projection: str) -> "LandmarkConfig":
        """The settings a scanner projecting into ``projection`` ('xy' or 'xz') detects
        with: in x–z, ``line`` with ``xz_line``'s values."""
        overrides = self.xz_line.model_dump(exclude_none=True)
        if projection != "xz" or not overrides:
            return self
        return self.model_copy(update={"line": self.line.model_copy(update=overrides)})
