"""The gangway's kinematics: vessel pose + landing point → telescope, luff, slew, roll.

Joint vector layout, named once: :data:`JOINTS` = (telescope m, luff rad, slew rad, roll rad).

Geometry (config :class:`~lru_core.config.assist.AssistGangwayConfig`), all in B:

* the slew axis is parallel to B's z through ``slew_axis_b``; the luff pivot ``pivot_b`` lies
  ``luff_pivot_height_m`` above it on that axis, so slew turns the boom about the pivot;
* the boom direction is ``u = (cos luff·cos slew, cos luff·sin slew, sin luff)`` (luff + =
  tip up, slew + = counter-clockwise seen from above, i.e. tip to B's left);
* the tip is ``pivot_b + telescope·u``; in L, ``tip_L = p + R_LB @ tip_B``;
* the walkway frame is ``R_LG = R_LB @ Rz(slew) @ Ry(−luff) @ Rx(roll)``; the required roll
  is the one that levels the walkway across (its y axis horizontal in L), the tip's roll.

Inverse kinematics is closed-form, so it is exact up to floating point; the round trip is
tested with hypothesis over the whole envelope. Rates and joint covariance come from the
Jacobian with respect to the pose (x, y, z, roll, pitch, yaw), taken by central differences
over one batched IK call.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..config.assist import AssistGangwayConfig
from ..frames import rot_y, rot_z, rpy_to_matrix, rpy_to_matrix_batch

JOINTS = ("telescope", "luff", "slew", "roll")
"""Order of every joint vector in :mod:`lru_core.assist` (SI: m, rad, rad, rad)."""
JOINT_UNITS = ("m", "deg", "deg", "deg")
"""Units of each joint at the edges (JSON, UI): degrees for angles."""
TELESCOPE, LUFF, SLEW, ROLL = range(4)


@dataclass(frozen=True)
class GangwayModel:
    """The gangway in SI: pivot in B, limits, rate limits and amber zones per joint."""

    slew_axis_b: NDArray[np.float64]
    pivot_b: NDArray[np.float64]
    lower: NDArray[np.float64]
    upper: NDArray[np.float64]
    rate_limit: NDArray[np.float64]
    amber: NDArray[np.float64]

    @classmethod
    def from_config(cls, cfg: AssistGangwayConfig) -> "GangwayModel":
        axis = np.asarray(cfg.slew_axis_position_m, dtype=float)
        lo, hi = [], []
        for joint in JOINTS:
            unit = "m" if joint == "telescope" else "deg"
            a, b = getattr(cfg, f"{joint}_{unit}")
            lo.append(a)
            hi.append(b)
        to_si = np.array([1.0, np.pi / 180.0, np.pi / 180.0, np.pi / 180.0])
        rates = np.array(
            [cfg.telescope_rate_m_s, cfg.luff_rate_deg_s, cfg.slew_rate_deg_s, cfg.roll_rate_deg_s]
        )
        amber = np.array([cfg.amber(j) for j in JOINTS])  # type: ignore[arg-type]
        return cls(
            slew_axis_b=axis,
            pivot_b=axis + np.array([0.0, 0.0, cfg.luff_pivot_height_m]),
            lower=np.asarray(lo) * to_si,
            upper=np.asarray(hi) * to_si,
            rate_limit=rates * to_si,
            amber=amber * to_si,
        )

    @property
    def mid(self) -> NDArray[np.float64]:
        return 0.5 * (self.lower + self.upper)

    @property
    def span(self) -> NDArray[np.float64]:
        return self.upper - self.lower


def inverse_kinematics_batch(
    model: GangwayModel,
    position_l: ArrayLike,
    rpy: ArrayLike,
    point_l: ArrayLike,
) -> NDArray[np.float64]:
    """Joints (N, 4) that put the tip on ``point_l`` for N vessel poses (N, 3) + (N, 3) rad."""
    p = np.atleast_2d(np.asarray(position_l, dtype=float))
    r_lb = rpy_to_matrix_batch(np.atleast_2d(np.asarray(rpy, dtype=float)))
    q = np.asarray(point_l, dtype=float)
    # d_B = R_LBᵀ (q − p) − pivot: the landing point seen from the luff pivot, in B.
    d = np.einsum("nji,nj->ni", r_lb, q - p) - model.pivot_b
    horizontal = np.hypot(d[:, 0], d[:, 1])
    telescope = np.linalg.norm(d, axis=1)
    slew = np.arctan2(d[:, 1], d[:, 0])
    luff = np.arctan2(d[:, 2], horizontal)
    # Walkway frame before its roll: R0 = R_LB Rz(slew) Ry(−luff); only its last row matters.
    cs, ss = np.cos(slew), np.sin(slew)
    cl, sl = np.cos(luff), np.sin(luff)
    r2 = r_lb[:, 2, :]  # third row of R_LB: where B's axes point vertically
    # Column 1 of Rz(slew)Ry(−luff) is (−sin slew, cos slew, 0); column 2 is
    # (−cos slew·sin luff, −sin slew·sin luff, cos luff).
    r0_21 = -r2[:, 0] * ss + r2[:, 1] * cs
    r0_22 = -r2[:, 0] * cs * sl - r2[:, 1] * ss * sl + r2[:, 2] * cl
    # Roll φ levels the walkway's y axis: R0[2,1]·cos φ + R0[2,2]·sin φ = 0, walkway z up.
    roll = np.arctan2(-r0_21, r0_22)
    return np.stack([telescope, luff, slew, roll], axis=1)


def inverse_kinematics(
    model: GangwayModel, position_l: ArrayLike, rpy: ArrayLike, point_l: ArrayLike
) -> NDArray[np.float64]:
    """Joints (4,) for one vessel pose: see :func:`inverse_kinematics_batch`."""
    return inverse_kinematics_batch(model, [position_l], [rpy], point_l)[0]


def walkway_rotation(
    rpy: ArrayLike, joints: ArrayLike
) -> NDArray[np.float64]:
    """R_LG (3, 3): the walkway frame (x along the boom, y across, z up) in L."""
    _, luff, slew, roll = np.asarray(joints, dtype=float)
    r_lb = rpy_to_matrix(*np.asarray(rpy, dtype=float))
    c, s = np.cos(roll), np.sin(roll)
    r_roll = np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])
    return r_lb @ rot_z(slew) @ rot_y(-luff) @ r_roll


def forward_kinematics(
    model: GangwayModel, position_l: ArrayLike, rpy: ArrayLike, joints: ArrayLike
) -> NDArray[np.float64]:
    """The tip in L (3,) for a vessel pose and joint values."""
    telescope, luff, slew, _ = np.asarray(joints, dtype=float)
    u = np.array([np.cos(luff) * np.cos(slew), np.cos(luff) * np.sin(slew), np.sin(luff)])
    r_lb = rpy_to_matrix(*np.asarray(rpy, dtype=float))
    return np.asarray(position_l, dtype=float) + r_lb @ (model.pivot_b + telescope * u)


def walkway_cross_slope(rpy: ArrayLike, joints: ArrayLike) -> float:
    """Angle of the walkway's y axis to the horizontal, rad (0 when the roll is right)."""
    y_axis = walkway_rotation(rpy, joints)[:, 1]
    return float(np.arcsin(np.clip(y_axis[2], -1.0, 1.0)))


def pivot_in_l(model: GangwayModel, position_l: ArrayLike, rpy: ArrayLike) -> NDArray[np.float64]:
    """The luff pivot in L (3,)."""
    return np.asarray(position_l, float) + rpy_to_matrix(*np.asarray(rpy, float)) @ model.pivot_b


def euler_rates(rpy: ArrayLike, body_rate: ArrayLike) -> NDArray[np.float64]:
    """ZYX Euler angle rates (3,) rad/s from the body angular rate ω_B (3,) rad/s.

    Inverse of ω_B = (ṙ − ẏ sin p, ṗ cos r + ẏ sin r cos p, −ṗ sin r + ẏ cos r cos p).
    """
    roll, pitch, _ = np.asarray(rpy, dtype=float)
    wx, wy, wz = np.asarray(body_rate, dtype=float)
    sr, cr = np.sin(roll), np.cos(roll)
    cp = max(np.cos(pitch), 1e-9)
    yaw_rate = (wy * sr + wz * cr) / cp
    return np.array([wx + yaw_rate * np.sin(pitch), wy * cr - wz * sr, yaw_rate])


@dataclass(frozen=True)
class JointSolution:
    """Required joints for one pose with their rates and standard deviations (SI)."""

    joints: NDArray[np.float64]
    """(4,) telescope m, luff, slew, roll rad."""
    rates: NDArray[np.float64]
    """(4,) m/s and rad/s, from the pose velocities."""
    sigma: NDArray[np.float64]
    """(4,) 1σ from the pose covariance (nan where the covariance is not finite)."""
    jacobian: NDArray[np.float64]
    """(4, 6) ∂joints/∂(x, y, z, roll, pitch, yaw)."""


_STEP = np.array([1e-4, 1e-4, 1e-4, 1e-5, 1e-5, 1e-5])
"""Central-difference steps, m and rad: the truncation error is below 1e-8 of the joint."""


def solve(
    model: GangwayModel,
    position_l: ArrayLike,
    rpy: ArrayLike,
    point_l: ArrayLike,
    *,
    velocity_l: ArrayLike = (0.0, 0.0, 0.0),
    body_rate: ArrayLike = (0.0, 0.0, 0.0),
    covariance: ArrayLike | None = None,
) -> JointSolution:
    """IK at one pose plus rates (J·ẋ) and the joint covariance (J·P·Jᵀ) in one batch."""
    x0 = np.concatenate([np.asarray(position_l, float), np.asarray(rpy, float)])
    offsets = np.vstack([np.zeros(6), np.diag(_STEP), -np.diag(_STEP)])
    poses = x0 + offsets
    q = inverse_kinematics_batch(model, poses[:, :3], poses[:, 3:], point_l)
    dq = q[1:7] - q[7:13]
    # Angles near ±π would wrap between the two sides; none of the limits comes close.
    dq[:, 1:] = (dq[:, 1:] + np.pi) % (2.0 * np.pi) - np.pi
    jac = (dq / (2.0 * _STEP[:, None])).T  # (4, 6)
    state_rate = np.concatenate(
        [np.asarray(velocity_l, float), euler_rates(x0[3:], body_rate)]
    )
    rates = jac @ state_rate
    sigma = np.full(4, np.nan)
    if covariance is not None:
        p = np.asarray(covariance, dtype=float)
        if p.shape == (6, 6) and np.isfinite(p).all():
            sigma = np.sqrt(np.clip(np.diag(jac @ p @ jac.T), 0.0, None))
    return JointSolution(joints=q[0], rates=rates, sigma=sigma, jacobian=jac)
