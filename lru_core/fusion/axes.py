"""Which output axes the sensors measure: the per-axis half of the status (issue 11).

A laser measurement ``z = H pose + v, v ~ N(0, R)`` carries the information ``Hᵀ R⁻¹ H``
about the six pose axes. An axis is measured by it when that information pins the axis
down on its own: its marginal variance ``[(Hᵀ R⁻¹ H + ε I)⁻¹]_aa`` is below the bound of
``fusion.axes``. The tiny ``ε`` keeps the inverse finite and makes an axis that only
appears in combination with another (a wall seen at an angle gives only ``x cos α + y sin α``)
come out unmeasured, as it must. The scan matcher already drops the directions its fit does
not constrain (:func:`lru_core.scan_matching.measurement_from_fit`), so a vertical scanner
that sees nothing horizontal sends no heave row at all.

Roll and pitch are also measured by gravity whenever the filter integrates an IMU. A
translation axis whose σ has grown past the LOST bound counts as unmeasured however recently
it was measured (a heave no scan ever gave, at the start, grows past it within a second).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence

import numpy as np

from ..config.axes import AxesConfig
from ..types import PoseAxis, PoseMeasurement

_EPSILON = 1e-8
"""Information added to every axis before inverting, 1/(m² or rad²): σ ≈ 10 km or rad."""

TRANSLATION_AXES = (PoseAxis.X, PoseAxis.Y, PoseAxis.Z)
GRAVITY_AXES = (PoseAxis.ROLL, PoseAxis.PITCH)


def measured_axes(
    m: PoseMeasurement, max_sigma_m: float, max_sigma_rad: float
) -> tuple[PoseAxis, ...]:
    """The axes ``m`` alone constrains to within the bounds (module docstring)."""
    try:
        whitened = np.linalg.solve(np.asarray(m.R, dtype=float), np.asarray(m.H, dtype=float))
    except np.linalg.LinAlgError:
        return ()
    info = np.asarray(m.H, dtype=float).T @ whitened
    cov = np.linalg.inv(0.5 * (info + info.T) + _EPSILON * np.eye(6))
    bound = np.array([max_sigma_m] * 3 + [max_sigma_rad] * 3) ** 2
    return tuple(PoseAxis(a) for a in range(6) if cov[a, a] <= bound[a])


class AxisTracker:
    """When each axis was last measured, and so which ones are unmeasured now."""

    def __init__(
        self,
        cfg: AxesConfig,
        gravity_axes: Iterable[PoseAxis] = GRAVITY_AXES,
        lost_sigma_m: float = math.inf,
    ) -> None:
        self.cfg = cfg
        self.lost_sigma_m = lost_sigma_m
        self.gravity_axes = frozenset(int(a) for a in gravity_axes)
        """Axes an IMU measures for as long as the filter runs (roll and pitch on gravity)."""
        self._max_sigma_rad = math.radians(cfg.measured_sigma_deg)
        self._last = np.full(6, -math.inf)

    def reset_reference(self, t: float) -> None:
        """From the reference on, every axis has ``unmeasured_after_s`` to be measured."""
        self._last[:] = t

    def observe(self, m: PoseMeasurement) -> None:
        """An accepted laser measurement at ``m.t``."""
        axes = list(measured_axes(m, self.cfg.measured_sigma_m, self._max_sigma_rad))
        if axes:
            self._last[axes] = np.maximum(self._last[axes], m.t)

    def unmeasured(
        self, t: float, position_sigmas: Sequence[float] | None = None
    ) -> frozenset[int]:
        """The :class:`PoseAxis` values not measured within ``unmeasured_after_s`` of ``t``,
        and the translation axes whose σ (``position_sigmas``, x, y, z, m) is beyond the LOST
        bound."""
        stale = t - self._last > self.cfg.unmeasured_after_s
        if position_sigmas is not None:
            stale[: len(TRANSLATION_AXES)] |= np.asarray(position_sigmas) > self.lost_sigma_m
        return frozenset(a for a in range(6) if stale[a] and a not in self.gravity_axes)
