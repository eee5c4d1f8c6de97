"""Landing and park assist (``[assist]``): the gangway model, the warning horizon, sea state.

The joint ranges are the thesis's L-Type V4 ranges (section 2.1): telescope 6.5–11.5 m, luff
−30…+30°, slew −45…+45°, roll −20…+20°. The mounting geometry and the rate limits are not in
the thesis; their defaults are **assumed** (marked so in each field) and must be set for a
real installation. Angles are degrees here (the config edge); :mod:`lru_core.assist` converts
them once when it builds its model.
"""

from __future__ import annotations

import math
from typing import Literal

from pydantic import Field, field_validator, model_validator

from ._base import StrictModel

Vector3 = tuple[float, float, float]
Range = tuple[float, float]


def _finite(values: tuple[float, ...], key: str) -> None:
    if not all(math.isfinite(v) for v in values):
        raise ValueError(f"{key} must be finite numbers, got {values}")


class AssistGangwayConfig(StrictModel):
    """The gangway as the assist sees it: where it stands on the vessel and how far it moves.

    Kinematics (see :mod:`lru_core.assist.gangway`): the slew axis is B's z axis through
    ``slew_axis_position_m``; the luff pivot sits ``luff_pivot_height_m`` above that point on
    the axis; the tip is the pivot plus ``telescope`` along the boom, which points along B's x
    when slew and luff are zero (luff + = tip up, slew + = tip to the left, counter-clockwise
    seen from above); roll turns the walkway about the boom.
    """

    slew_axis_position_m: Vector3 = Field(
        (-1.0, 0.0, -1.0),
        description="Foot of the slew axis in B (m). Assumed: 1 m behind and below the LRU.",
    )
    luff_pivot_height_m: float = Field(
        2.0, ge=0.0, le=20.0,
        description="Height of the luff pivot above the slew axis foot, m. Assumed.",
    )
    telescope_m: Range = Field(
        (6.5, 11.5), description="Telescope length limits, m (thesis 2.1, L-Type V4)."
    )
    luff_deg: Range = Field((-30.0, 30.0), description="Luff angle limits, ° (thesis 2.1).")
    slew_deg: Range = Field((-45.0, 45.0), description="Slew angle limits, ° (thesis 2.1).")
    roll_deg: Range = Field((-20.0, 20.0), description="Roll angle limits, ° (thesis 2.1).")
    telescope_rate_m_s: float = Field(
        1.0, gt=0.0, le=10.0, description="Fastest telescope motion, m/s. Assumed."
    )
    luff_rate_deg_s: float = Field(
        15.0, gt=0.0, le=180.0, description="Fastest luff motion, °/s. Assumed."
    )
    slew_rate_deg_s: float = Field(
        15.0, gt=0.0, le=180.0, description="Fastest slew motion, °/s. Assumed."
    )
    roll_rate_deg_s: float = Field(
        10.0, gt=0.0, le=180.0, description="Fastest roll motion, °/s. Assumed."
    )
    telescope_amber_m: float | None = Field(
        None, ge=0.0, description="Amber zone inside each telescope limit, m (None: 10 % of range)."
    )
    luff_amber_deg: float | None = Field(
        None, ge=0.0, description="Amber zone inside each luff limit, ° (None: 10 % of range)."
    )
    slew_amber_deg: float | None = Field(
        None, ge=0.0, description="Amber zone inside each slew limit, ° (None: 10 % of range)."
    )
    roll_amber_deg: float | None = Field(
        None, ge=0.0, description="Amber zone inside each roll limit, ° (None: 10 % of range)."
    )

    @field_validator("slew_axis_position_m")
    @classmethod
    def _finite_position(cls, v: Vector3) -> Vector3:
        _finite(v, "slew_axis_position_m")
        if max(abs(c) for c in v) > 100.0:
            raise ValueError("slew_axis_position_m must lie within 100 m of the LRU")
        return v

    @model_validator(mode="after")
    def _ordered_ranges(self) -> "AssistGangwayConfig":
        bounds = {
            "telescope_m": (0.1, 100.0),
            "luff_deg": (-90.0, 90.0),
            "slew_deg": (-180.0, 180.0),
            "roll_deg": (-90.0, 90.0),
        }
        for key, (lo_ok, hi_ok) in bounds.items():
            lo, hi = getattr(self, key)
            _finite((lo, hi), key)
            if not lo < hi:
                raise ValueError(f"{key} must be [low, high] with low < high, got {[lo, hi]}")
            if lo < lo_ok or hi > hi_ok:
                raise ValueError(f"{key} must lie within [{lo_ok}, {hi_ok}], got {[lo, hi]}")
            joint = key.split("_")[0]
            amber_key = f"{joint}_amber_{key.split('_')[1]}"
            amber = getattr(self, amber_key)
            if amber is not None and not amber < (hi - lo) / 2.0:
                raise ValueError(
                    f"{amber_key} must be below half the {key} range ({(hi - lo) / 2.0}), "
                    f"got {amber}"
                )
        return self

    def amber(self, joint: Literal["telescope", "luff", "slew", "roll"]) -> float:
        """The amber zone of a joint in config units (m or °), the default filled in."""
        unit = "m" if joint == "telescope" else "deg"
        value = getattr(self, f"{joint}_amber_{unit}")
        if value is not None:
            return float(value)
        lo, hi = getattr(self, f"{joint}_{unit}")
        return 0.1 * (hi - lo)


class AssistConfig(StrictModel):
    """Landing and park assist, run in the console for each output (not in the real-time path)."""

    gangway: AssistGangwayConfig = AssistGangwayConfig()
    warn_s: float = Field(
        10.0, gt=0.0, le=120.0,
        description="Warning horizon: each joint's expected extreme over this many seconds, s.",
    )
    predictor: Literal["envelope", "envelope_trend"] = Field(
        "envelope_trend",
        description=(
            "'envelope': the extremes of the last envelope_window_s; 'envelope_trend': the "
            "same wave envelope around a straight-line trend carried warn_s ahead "
            "(scripts/bench_assist_prediction.py compares them)."
        ),
    )
    envelope_window_s: float = Field(
        30.0, ge=5.0, le=600.0,
        description="Recent motion the prediction looks at (a few wave periods), s.",
    )
    history_rate_hz: float = Field(
        10.0, ge=1.0, le=50.0, description="Rate the pose history for the prediction is kept, Hz."
    )
    uncertainty_sigmas: float = Field(
        2.0, ge=0.0, le=6.0,
        description="The predicted extremes widen by this many σ of the joint (pose covariance).",
    )
    clear_hold_s: float = Field(
        3.0, ge=0.0, le=60.0,
        description="A joint's state falls back (red → amber → green) only after this long clear, s.",
    )
    snap_radius_m: float = Field(
        1.0, gt=0.0, le=10.0,
        description="A landing point snaps to the nearest landmark within this distance, m.",
    )
    sea_window_s: float = Field(
        1200.0, ge=60.0, le=3 * 3600.0,
        description="Window of the sea state (Hs = 4σ of heave, Tp, max roll/pitch), s.",
    )
    sea_sample_rate_hz: float = Field(
        4.0, ge=1.0, le=20.0, description="Rate heave is sampled at for the sea state, Hz."
    )
    summary_period_s: float = Field(
        1.0, ge=0.05, le=60.0,
        description="Park advice and sea state are recomputed this often, s (they move slowly).",
    )
    gangway_report_timeout_s: float = Field(
        2.0, gt=0.0, le=60.0,
        description="A reported gangway state older than this is shown as stale, s.",
    )
