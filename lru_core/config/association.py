"""Configuration of landmark tracking in the level-frame map (thesis 7.2, recommendation 2)."""

from __future__ import annotations

from pydantic import Field

from ._base import StrictModel


class AssociationConfig(StrictModel):
    """Settings for landmark tracking in the level-frame map."""

    arc_gate_m: float = Field(
        0.3, gt=0.0, description="Max distance between predicted and detected pillar centres, m."
    )
    arc_radius_gate_m: float = Field(
        0.03,
        gt=0.0,
        description=(
            "Max difference of map and detected pillar radius, m, for small pillars; larger "
            "ones allow arc_radius_gate_fraction of their radius (a partly seen monopile's "
            "radius is less certain than a whole leg's)."
        ),
    )
    arc_radius_gate_fraction: float = Field(
        0.05,
        ge=0.0,
        le=1.0,
        description=(
            "Max radius difference as a fraction of the map radius (see above). At 0.1 a "
            "transition piece 0.24 m wider than its 3.65 m monopile, cut by the scan plane "
            "as the vessel rolls, matched the monopile's map circle and moved the pose by "
            "its radius difference; seen whole (arc.bridge_occlusions) a monopile's fitted "
            "radius varies by ~1 % between scans."
        ),
    )
    arc_radius_window_scans: int = Field(
        100,
        ge=1,
        description=(
            "Each map pillar's detected radius is tracked as a running mean and scatter over "
            "up to this many scans (then exponential), for the consistency check below; the "
            "matched circle keeps the centre and radius it was made with, scans."
        ),
    )
    arc_radius_max_sd_fraction: float = Field(
        0.05,
        gt=0.0,
        description=(
            "A pillar whose detected radius scatters over scans by more than this fraction "
            "of its radius (and more than arc_radius_gate_m / 2), after promote_after_scans "
            "sightings, is dropped: a corner or a clutter arc changes its fitted radius with "
            "the view, a pillar does not."
        ),
    )
    line_angle_gate_deg: float = Field(
        5.0, gt=0.0, le=90.0, description="Max difference of line normal angles, deg."
    )
    line_offset_gate_m: float = Field(
        0.3, gt=0.0, description="Max difference of line offsets from the origin, m."
    )
    line_extent_margin_m: float = Field(
        0.5,
        ge=0.0,
        description=(
            "A detected segment must overlap the map segment's extent grown by this much; "
            "points beyond it are not matched to the line, m."
        ),
    )
    member_end_gate_m: float = Field(
        1.0, gt=0.0, le=5.0,
        description="A detected member end (``landmarks.member_ends``) matches the map's end "
        "of the same member when it lies this close along the member, m; a line seen this "
        "far past a map end shows that end was none, and it is dropped.",
    )
    promote_after_scans: int = Field(
        10,
        ge=1,
        description=(
            "A new landmark joins the map after this many consistent sightings with a "
            "converged pose."
        ),
    )
    candidate_gate_m: float = Field(
        0.05,
        gt=0.0,
        description="Max scatter of a candidate's sightings to count as consistent, m.",
    )
    allow_new_landmarks: bool = Field(
        True, description="Add landmarks first seen after the reference scan to the map."
    )
    max_landmarks: int = Field(32, ge=1, description="Upper bound on the map size per scanner.")
    rebuild_after_s: float = Field(
        2.0,
        ge=0.0,
        description=(
            "A map that none of the scans' detections have matched for this long (every "
            "scan 'no_match' although it detected landmarks) is wrong, e.g. built from one "
            "pillar clipped by the box, with a wrong radius; it is rebuilt from the next scan "
            "at the filter's prior, which the filter's map anchor then tracks (an event, "
            "reason map_rebuilt). Without a match new landmarks never join the map, so such a "
            "map stays wrong for good. 0: never, s."
        ),
    )
    max_mean_residual_m: float = Field(
        0.03,
        gt=0.0,
        description=(
            "A landmark whose points sit on average farther than this from its map geometry "
            "after the fit, in `drop_after_scans` consecutive converged scans with at least "
            "3 landmarks, is dropped from the map (it moved, or is not the structure it seemed: "
            "e.g. a vertical pillar cut by the vertical scanner's plane), m."
        ),
    )
    drop_after_scans: int = Field(
        5, ge=1, description="Consecutive inconsistent scans before a landmark is dropped."
    )
    refine_shape: bool = Field(
        False,
        description=(
            "Horizontal scanner: after each converged, accepted match, move every associated "
            "landmark's geometry (pillar centre, line offset and angle) toward its observation "
            "with a running-mean gain, after removing the corrections' common rigid part, so "
            "the map's position and heading in L (its gauge) stay fixed and only its internal "
            "shape averages over viewing poses (less of the reference scan's range-error "
            "pattern in the yaw)."
        ),
    )
    refine_window_scans: int = Field(
        250,
        ge=1,
        description=(
            "Shape refinement gain is 1/min(n + 1, this) after n sightings: a running mean "
            "over up to this many scans, then an exponential one, scans."
        ),
    )
