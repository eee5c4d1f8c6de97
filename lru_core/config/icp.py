"""Configuration of scan matching (thesis 4.4.1 and table 4.1)."""

from __future__ import annotations

from typing import Literal

from pydantic import Field

from ._base import StrictModel


class IcpConfig(StrictModel):
    """Settings for scan matching."""

    matching: Literal["landmark_map", "thesis"] = Field(
        "landmark_map",
        description=(
            "'landmark_map': associate landmarks with the level-frame map and fit the current "
            "inliers to the map geometry (point-to-landmark). 'thesis': no association, ICP "
            "of all landmark inliers against the reference scan's inliers (section 4.4.1)."
        ),
    )
    point_method: Literal["point_to_point", "point_to_line"] = Field(
        "point_to_point",
        description="Residual used when matching against reference points (thesis mode).",
    )
    max_iterations: int = Field(100, ge=1, description="ICP iteration limit (maxIter).")
    min_iterations: int = Field(1, ge=0, description="ICP minimum iterations (minIter).")
    mse_tolerance_m2: float = Field(
        1e-5, gt=0.0, description="Stop when the mean squared residual is below this (ε), m²."
    )
    min_update_m: float = Field(
        1e-6, gt=0.0, description="Stop when the translation update is below this, m."
    )
    min_update_deg: float = Field(
        1e-5, gt=0.0, description="Stop when the rotation update is below this, deg."
    )
    max_correspondence_m: float = Field(
        0.3, gt=0.0, description="Pairs / point-landmark residuals beyond this are ignored, m."
    )
    robust_loss: Literal["huber", "cauchy", "none"] = Field(
        "huber", description="Robust weight function of the residuals."
    )
    robust_scale_m: float = Field(
        0.015, gt=0.0, description="Scale of the robust weight (Huber k / Cauchy c), m."
    )
    landmark_iterations: int = Field(
        15, ge=1, description="Gauss–Newton iteration limit of the point-to-landmark fit."
    )
    noise_floor_m: float = Field(
        0.004,
        gt=0.0,
        description=(
            "Lower bound on the residual σ used for the covariance (avoids overconfidence), m."
        ),
    )
    landmark_bias_sigma_m: float = Field(
        0.01,
        ge=0.0,
        description=(
            "σ of a range bias shared by all points of one landmark, m (the LMS511's systematic "
            "error, ±25–35 mm on the data sheet, is smooth over a landmark's beams, and the "
            "reference map carries one too). Added to the covariance of the point-to-landmark "
            "fit; 0 = independent points only."
        ),
    )
    landmark_bias_correlation_m: float = Field(
        1.5,
        ge=0.0,
        description=(
            "Distance over which two landmarks' range biases decorrelate (e^-1), m, measured "
            "as the scanner sees them: range, and bearing × observability_length_m. The "
            "systematic error is smooth in range and beam angle, so legs at one range share "
            "most of it and their mean is not 1/√N better than one leg; 0 = independent "
            "landmarks."
        ),
    )
    map_landmark_uncertainty: Literal["none", "xz", "both"] = Field(
        "xz",
        description=(
            "Which scanners' fits count each map landmark's own uncertainty in their "
            "covariance (an arc's radius, a line's angle and offset, as the detections it "
            "was made from had them): 'xz' the vertical scanner, 'both', or 'none' (the map "
            "as exact). In x–z the heave comes from short lines (slab undersides, "
            "landmarks.xz_line) whose angle a few points pin down badly; taken as exact, "
            "their rows read that angle as pitch (pitch p95 > 0.1° on 10 of 80 random runs "
            "instead of 4). 'both' cost sway on the random population (seed 1 median y p95 "
            "1.42 -> 1.70 cm) (README, issue 11)."
        ),
    )
    line_bias_slope: Literal["none", "xz", "both"] = Field(
        "both",
        description=(
            "Which scanners' fits count the slope of the range bias along each line "
            "(landmark_bias_sigma_m varying over landmark_bias_correlation_m turns a line) "
            "in their covariance: 'xz' the vertical scanner only, 'both', or 'none'. In x–z it "
            "brings the worst pitch p95 of seed 1's population from 0.26° to 0.09°. In x–y a "
            "wall seen in pieces between posts turns the yaw by 0.1–0.15° as pieces come and "
            "go, against a claimed 0.02°: with the slope counted seed 1's jacket 19 sea 1 "
            "goes from 56 % to 90 % within ±2σ (README, issue 11, session 14)."
        ),
    )
    xz_vertical_lines: Literal["ignore", "derolled", "direction", "full"] = Field(
        "ignore",
        description=(
            "Vertical scanner (x–z plane), near-vertical lines (where the plane cuts a pillar "
            "or a wall): only structures along L's y project exactly into x–z. Where the "
            "plane cuts a pillar or a wall not square to x moves with sway and heading (a "
            "false x), and under roll such a cut tilts (a false pitch: tan α·tan roll, 0.9° "
            "for a wall 10° off square at 5° roll). 'ignore': not used in the fit; "
            "'derolled': pitch from the direction of those lying on a surface the horizontal "
            "map knows, their points first corrected for the roll (landmarks.vertical_cuts); "
            "on the random population it cost pitch (worst p95 0.094 -> 0.130° and "
            "0.071 -> 0.246°) and heave on jackets (README, issue 11, session 15); "
            "'direction': pitch from their direction only (a free offset each); 'full': "
            "as any landmark (right only for walls square to x)."
        ),
    )
    observability_length_m: float = Field(
        10.0,
        gt=0.0,
        description=(
            "Length that converts the rotation to metres when judging which directions the "
            "scene constrains (a typical target range), m."
        ),
    )
    max_direction_sigma_m: float = Field(
        0.05,
        gt=0.0,
        description=(
            "A direction of (x, second axis, rotation × observability_length) is reported only "
            "if its standard deviation is below this; weaker directions are dropped, m."
        ),
    )
    systematic_sigma_m: float = Field(
        0.004,
        ge=0.0,
        description=(
            "Translation σ added to every scan fit's covariance, m. The fit's own covariance "
            "shrinks with 1/√N, but the LMS511's systematic range error (±25 mm spec, slowly "
            "varying with range and angle) does not average out over the points of one scan; "
            "without this floor two scanners' few-mm disagreement fails the chi-square gate."
        ),
    )
    systematic_sigma_deg: float = Field(
        0.02,
        ge=0.0,
        description="Rotation σ added to every scan fit's covariance (same reason), deg.",
    )
    min_points: int = Field(
        6, ge=3, description="Fewer matched points than this give no measurement."
    )
