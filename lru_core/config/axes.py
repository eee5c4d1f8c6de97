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
        0.05, gt=0.0,
        description="Largest σ of x, y or z from one accepted laser measurement for that axis "
        "to count as measured, m (the same bound as icp.max_direction_sigma_m).",
    )
    measured_sigma_deg: float = Field(
        0.3, gt=0.0,
        description="Largest σ of roll, pitch or yaw from one accepted laser measurement for "
        "that axis to count as measured, deg (icp.max_direction_sigma_m over "
        "icp.observability_length_m ≈ 0.29°).",
    )
    unmeasured_after_s: float = Field(
        1.0, gt=0.0,
        description="An axis no accepted measurement has constrained for this long (since "
        "the reference, at the start) is unmeasured, s.",
    )
