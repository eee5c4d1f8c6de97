"""Configuration of the motion-extraction pipeline, one model per stage."""

from __future__ import annotations

from typing import Literal

from pydantic import Field, field_validator

from ._base import StrictModel
from .association import AssociationConfig
from .fusion import FusionConfig
from .icp import IcpConfig
from .landmarks import LandmarkConfig
from .preprocess import PreprocessConfig


class OutputConfig(StrictModel):
    """How often poses leave the pipeline."""

    rate_hz: float = Field(
        0.0,
        description="Pose output rate, Hz. 0 = one pose per IMU sample (100 Hz with the "
        "BNO055); otherwise at least 50 Hz (thesis table 2.2), decimated from the IMU rate.",
    )
    init_imu_window_s: float = Field(
        0.2,
        gt=0.0,
        le=5.0,
        description="Seconds of IMU samples averaged to initialise roll and pitch, s.",
    )

    @field_validator("rate_hz")
    @classmethod
    def _at_least_50_hz(cls, value: float) -> float:
        if value != 0.0 and value < 50.0:
            raise ValueError("must be 0 (every IMU sample) or >= 50 Hz")
        return value


class PipelineConfig(StrictModel):
    """All pipeline stages, in the order a scan passes through them."""

    preprocess: PreprocessConfig = PreprocessConfig()
    landmarks: LandmarkConfig = LandmarkConfig()
    association: AssociationConfig = AssociationConfig()
    icp: IcpConfig = IcpConfig()
    fusion: FusionConfig = FusionConfig()
    output: OutputConfig = OutputConfig()
    mode: Literal["auto", "imu", "laser_only"] = Field(
        "auto",
        description="'imu': IMU and laser fused (the default filter); 'laser_only': the "
        "horizontal scanner alone, x, y and yaw, the other axes unmeasured (the thesis's "
        "single-LRF case, fusion.laser_only); 'auto': laser-only when the rig or the "
        "recording has no IMU.",
    )
