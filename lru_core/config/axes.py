"""Configuration of the per-axis status: when an output axis counts as measured (issue 11)."""

from __future__ import annotations

from pydantic import Field

from ._base import StrictModel


class AxesConfig(StrictModel):
    """An axis (x, y, z, roll, pitch, yaw) is *measured* while accepted laser measurements
    constrain it on their own (its marginal σ from one measurement's information
    ``Hᵀ R⁻¹ H`` is below the bound; a direction the fit dropped, or a combination such as
    x + y alone, does not count), or, for roll and pitch, while an IMU levels the filter on
    gravity. An unmeasured axis is flagged in the output, is at best DEGRADED, and does not
    count towards the pose's status."""

    measured_sigma_m: float = Field(
        0.1, gt=0.0,
        description="Largest σ of x, y or z from one accepted laser measurement for that axis "
        "to count as measured, m. The fit has already dropped the directions weaker than "
        "icp.max_direction_sigma_m (0.05 m); this bound, twice that, only decides which axes "
        "the kept rows pin down on their own.",
    )
    measured_sigma_deg: float = Field(
        1.0, gt=0.0,
        description="Largest σ of roll, pitch or yaw from one accepted laser measurement for "
        "that axis to count as measured, deg (a scan of walls 1.5 m away gives ~0.35°; "
        "the default scenes 0.01–0.05°).",
    )
    gravity_sigma_deg: float | None = Field(
        0.1, gt=0.0,
        description="How well gravity levels roll and pitch while an IMU runs, deg (the "
        "random population's worst roll/pitch p95 is 0.06–0.09°). A translation axis that "
        "one measurement holds only in combination with roll or pitch (heave from z + range "
        "· pitch of a surface 8 m away) counts as measured when its σ, with roll and pitch "
        "known to this and the axes the laser measures on their own to their bound, is "
        "within measured_sigma_m; its output σ is then at least that σ. Not from the tops "
        "of vertical members alone (PoseMeasurement.member_ends_only). None: such an axis "
        "is unmeasured.",
    )
    unmeasured_after_s: float = Field(
        1.0, gt=0.0,
        description="An axis no accepted measurement has constrained for this long (since "
        "the reference, at the start) is unmeasured, s.",
    )
    heading_lever_m: float = Field(
        10.0, gt=0.0,
        description="Without the laser, heading is what drifts (roll and pitch stay on "
        "gravity): an unmeasured yaw's σ floor grows by the gyro-bias prior "
        "(fusion.initial_gyro_bias_sigma_deg_s) per second since it was last measured, and "
        "an unmeasured x or y's by that times this lever, the range of a typical target, m. "
        "A map of one pillar leaves sway and yaw one unmeasured combination, and the "
        "filter's own σ for it said 1° while yaw drifted 3.8°.",
    )
