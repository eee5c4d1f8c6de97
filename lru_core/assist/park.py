"""Park assist for the captain: where to hold the vessel so every joint sits nearest mid-range.

The vessel can choose surge, sway and heading; heave, roll and pitch are the sea's. Over the
mean pose of the recent motion (waves averaged out), :func:`park_assist` solves

    min over (Δx, Δy, Δψ):  Σ_j ((q_j − mid_j) / half_range_j)²  +  ε² (Δx² + Δy² + (ℓ Δψ)²)

with q = IK(pose + offsets). Telescope and luff trade off through the one horizontal
distance; slew can be cured by sway or by heading, and the small ε term (ℓ = 10 m) picks the
least movement among equally good places. The answer is the target pose and the offsets to
it, in L and in the vessel's own surge (ahead) / sway (to port) axes.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import least_squares

from ..frames import rot_z
from .gangway import GangwayModel, inverse_kinematics, inverse_kinematics_batch

_EPSILON = 1e-3
_LEVER_M = 10.0
_STEP = np.array([1e-5, 1e-5, 1e-6])


@dataclass(frozen=True)
class ParkAdvice:
    target_position_l: NDArray[np.float64]
    """Where B's origin should be, in L (x, y; z stays the sea's), m."""
    target_yaw: float
    """Heading to hold, rad (yaw in L)."""
    offset_l: NDArray[np.float64]
    """(Δx, Δy) to move in L, m."""
    surge_m: float
    """Move this far ahead (B's x, + toward the target)."""
    sway_m: float
    """Move this far to port (B's y)."""
    yaw_rad: float
    """Turn this much (+ counter-clockwise)."""
    joints_now: NDArray[np.float64]
    joints_parked: NDArray[np.float64]
    """(4,) required joints at the mean pose now and at the target pose."""
    distance_now_m: float
    distance_parked_m: float
    """Pivot-to-landing-point distance now and at the target pose."""


def _normalised(model: GangwayModel, q: NDArray[np.float64]) -> NDArray[np.float64]:
    return (q - model.mid) / (0.5 * model.span)


def park_assist(
    model: GangwayModel, mean_position_l: ArrayLike, mean_rpy: ArrayLike, point_l: ArrayLike
) -> ParkAdvice:
    """The best place to hold the vessel for ``point_l`` (see the module docstring)."""
    p0 = np.asarray(mean_position_l, dtype=float)
    rpy0 = np.asarray(mean_rpy, dtype=float)
    point = np.asarray(point_l, dtype=float)

    def pose(x: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        return p0 + np.array([x[0], x[1], 0.0]), rpy0 + np.array([0.0, 0.0, x[2]])

    def residuals_batch(xs: NDArray[np.float64]) -> NDArray[np.float64]:
        positions = p0 + np.column_stack([xs[:, 0], xs[:, 1], np.zeros(len(xs))])
        rpys = rpy0 + np.column_stack([np.zeros((len(xs), 2)), xs[:, 2]])
        q = inverse_kinematics_batch(model, positions, rpys, point)
        reg = _EPSILON * np.column_stack([xs[:, 0], xs[:, 1], _LEVER_M * xs[:, 2]])
        return np.hstack([_normalised(model, q), reg])

    def residual(x: NDArray[np.float64]) -> NDArray[np.float64]:
        return residuals_batch(x[None, :])[0]

    def jacobian(x: NDArray[np.float64]) -> NDArray[np.float64]:
        # Central differences in one batched IK call instead of scipy's one call per column.
        steps = np.diag(_STEP)
        r = residuals_batch(np.vstack([x + steps, x - steps]))
        return ((r[:3] - r[3:]) / (2.0 * _STEP[:, None])).T

    fit = least_squares(residual, np.zeros(3), jac=jacobian, method="lm")
    dx, dy, dyaw = fit.x
    position, rpy = pose(fit.x)
    q_now = inverse_kinematics(model, p0, rpy0, point)
    q_parked = inverse_kinematics(model, position, rpy, point)
    ahead = rot_z(-rpy0[2])[:2, :2] @ np.array([dx, dy])
    return ParkAdvice(
        target_position_l=position[:2].copy(),
        target_yaw=float(rpy[2]),
        offset_l=np.array([dx, dy]),
        surge_m=float(ahead[0]),
        sway_m=float(ahead[1]),
        yaw_rad=float(dyaw),
        joints_now=q_now,
        joints_parked=q_parked,
        distance_now_m=float(q_now[0]),
        distance_parked_m=float(q_parked[0]),
    )
