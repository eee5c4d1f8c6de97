"""Configuration of the laser-only mode: a recording or rig without an IMU (issue 11)."""

from __future__ import annotations

from pydantic import Field

from ._base import StrictModel


class LaserOnlyConfig(StrictModel):
    """The thesis's single-LRF case: the horizontal scanner alone gives x, y and yaw; a
    constant-velocity Kalman filter (white acceleration) carries them between scans, and one
pose is output per scan. z, roll
    and pitch are not measured: they are output as 0 with a σ that grows as a random walk,
    and flagged unmeasured. Vertical scanners are not used (without an IMU nothing levels
    them)."""

    acceleration_sigma_m_s2: float = Field(
        0.5, gt=0.0,
        description="Spectral density of the white acceleration driving x and y, as "
        "σ over one second, m/s² (a vessel's wave-frequency accelerations).",
    )
    angular_acceleration_sigma_deg_s2: float = Field(
        2.0, gt=0.0,
        description="The same for yaw, deg/s².",
    )
    unmeasured_rate_sigma_m: float = Field(
        0.5, gt=0.0,
        description="Random-walk σ of the unmeasured z: how fast its σ grows, m/√s.",
    )
    unmeasured_rate_sigma_deg: float = Field(
        2.0, gt=0.0, description="Random-walk σ of roll and pitch, deg/√s.",
    )
    initial_velocity_sigma_m_s: float = Field(
        0.5, gt=0.0, description="σ of the velocity at the first scan, m/s.",
    )
    initial_yaw_rate_sigma_deg_s: float = Field(
        2.0, gt=0.0, description="σ of the yaw rate at the first scan, deg/s.",
    )
