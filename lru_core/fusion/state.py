"""State layouts of the fusion filters, named once (robot_localization's ``StateMembers`` style).

Kalman-filter names used throughout :mod:`lru_core.fusion` (filterpy style):

* ``x`` — state vector (n,). For the error-state filter this is the 15-D *error* state
  ``δx``; its nominal counterpart is :class:`NominalState`.
* ``P`` — (n, n) covariance of ``x``.
* ``F`` — (n, n) state transition over one step (the discrete Jacobian of the motion model).
* ``Q`` — (n, n) process noise covariance added per step.
* ``H`` — (k, n) measurement Jacobian (``z ≈ H @ x + v``).
* ``R`` — (k, k) measurement noise covariance (the ``R`` of a
  :class:`lru_core.types.PoseMeasurement`, or the thesis's ``ζ² H Hᵀ``).
* ``z`` — (k,) measurement.
* ``y`` — (k,) innovation (residual) ``z − h(x)``, angles wrapped to (−π, π].
* ``S`` — (k, k) innovation covariance ``H P Hᵀ + R``.
* ``K`` — (n, k) Kalman gain ``P Hᵀ S⁻¹``.

Error state of the default ESKF (:class:`ErrorIdx`, ``STATE_SIZE = 15``), all in SI units:

========  =====  ==========================================================================
block     index  meaning
========  =====  ==========================================================================
δp        0–2    position error of B's origin in L, m
δv        3–5    velocity error in L, m/s
δθ        6–8    attitude error in L (global small angle: ``R_true = Exp(δθ) @ R_nominal``), rad
δb_g      9–11   gyro bias error in the IMU-aligned body frame B, rad/s
δb_a      12–14  accelerometer bias error in B, m/s²
========  =====  ==========================================================================

Per-scanner slots (:meth:`lru_core.fusion.eskf.Eskf.anchor_map`): each scanner whose landmark
map has been built appends ``SLOT_SIZE = 12`` components after the 15 above, slot ``k`` at
``ANCHOR_START + 12 k``, both in pose-component space ``(x, y, z, roll, pitch, yaw)`` (m, rad):

* ``+0…5`` the map anchor — the error of the prior pose the map was built from, constant after
  its creation;
* ``+6…11`` the laser bias — that scanner's systematic error as a pose (a first-order
  Gauss–Markov process over the distance its landmarks move in its scan plane, zero when the
  map is built).

State of the thesis baseline (:class:`WienerIdx`, eq. 4.28): ``[x, ẋ, y, ẏ, z, ż, θ_roll]``.

State of the laser-only filter (:class:`LaserOnlyIdx`): ``[x, ẋ, y, ẏ, ψ, ψ̇, z, φ, θ]``.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray


class ErrorIdx(enum.IntEnum):
    """Index of each component of the ESKF's 15-D error state."""

    PX = 0
    PY = 1
    PZ = 2
    VX = 3
    VY = 4
    VZ = 5
    THX = 6
    THY = 7
    THZ = 8
    BGX = 9
    BGY = 10
    BGZ = 11
    BAX = 12
    BAY = 13
    BAZ = 14


STATE_SIZE = 15
"""Dimension of the ESKF error state without map anchors."""

ANCHOR_START = STATE_SIZE
"""Index of the first map-anchor component (anchors follow the 15 core components)."""

ANCHOR_SIZE = 6
"""Components per map anchor: x, y, z, roll, pitch, yaw (pose-component space)."""

LASER_BIAS_OFFSET = ANCHOR_SIZE
"""Offset of a slot's laser-bias components (same pose-component space) from the slot start."""

SLOT_SIZE = 2 * ANCHOR_SIZE
"""Error components per scanner slot: the map anchor, then the laser bias."""


def anchor_block(slot: int) -> slice:
    """Error components of scanner slot ``slot``'s map anchor."""
    start = ANCHOR_START + SLOT_SIZE * slot
    return slice(start, start + ANCHOR_SIZE)


def laser_bias_block(slot: int) -> slice:
    """Error components of scanner slot ``slot``'s laser bias."""
    start = ANCHOR_START + SLOT_SIZE * slot + LASER_BIAS_OFFSET
    return slice(start, start + ANCHOR_SIZE)

POS = slice(ErrorIdx.PX, ErrorIdx.PZ + 1)
VEL = slice(ErrorIdx.VX, ErrorIdx.VZ + 1)
ATT = slice(ErrorIdx.THX, ErrorIdx.THZ + 1)
GYRO_BIAS = slice(ErrorIdx.BGX, ErrorIdx.BGZ + 1)
ACCEL_BIAS = slice(ErrorIdx.BAX, ErrorIdx.BAZ + 1)


class WienerIdx(enum.IntEnum):
    """Index of each component of the thesis filter's state (eq. 4.28)."""

    X = 0
    VX = 1
    Y = 2
    VY = 3
    Z = 4
    VZ = 5
    ROLL = 6


WIENER_STATE_SIZE = 7
"""Dimension of the thesis filter's state."""

WIENER_POSITIONS = (WienerIdx.X, WienerIdx.Y, WienerIdx.Z)
WIENER_VELOCITIES = (WienerIdx.VX, WienerIdx.VY, WienerIdx.VZ)


class LaserOnlyIdx(enum.IntEnum):
    """Index of each component of the laser-only filter's state
    (:mod:`lru_core.fusion.laser_only`): constant-velocity x, y, yaw, and the unmeasured
    z, roll, pitch as random walks."""

    X = 0
    VX = 1
    Y = 2
    VY = 3
    YAW = 4
    YAW_RATE = 5
    Z = 6
    ROLL = 7
    PITCH = 8


LASER_ONLY_STATE_SIZE = 9
"""Dimension of the laser-only filter's state."""

LASER_ONLY_POSE = (
    LaserOnlyIdx.X, LaserOnlyIdx.Y, LaserOnlyIdx.Z,
    LaserOnlyIdx.ROLL, LaserOnlyIdx.PITCH, LaserOnlyIdx.YAW,
)
"""The state component of each :class:`~lru_core.types.PoseAxis`, in pose order."""


@dataclass
class NominalState:
    """The ESKF's nominal (large-signal) state. Mutable: owned by one filter instance."""

    p: NDArray[np.float64]
    """(3,) position of B's origin in L, m."""
    v: NDArray[np.float64]
    """(3,) velocity of B's origin in L, m/s."""
    R: NDArray[np.float64]
    """(3, 3) attitude R_LB (maps vectors in B to L)."""
    b_g: NDArray[np.float64]
    """(3,) gyro bias in B, rad/s."""
    b_a: NDArray[np.float64]
    """(3,) accelerometer bias in B, m/s²."""
    anchors: NDArray[np.float64] = field(default_factory=lambda: np.zeros((0, 6)))
    """(m, 6) nominal map anchors, one row per anchored scanner: the pose components
    (x, y, z m, roll, pitch, yaw rad) to subtract from the body pose to predict that scanner's
    measurements (``z = H (pose − anchor − laser_bias)``)."""
    laser_bias: NDArray[np.float64] = field(default_factory=lambda: np.zeros((0, 6)))
    """(m, 6) nominal laser bias per slot (same components as ``anchors``)."""
    bias_pose: NDArray[np.float64] = field(default_factory=lambda: np.zeros((0, 6)))
    """(m, 6) where each slot's scanner saw its landmarks from (its measurements' view, moved
    by ``H⁺ (z − H view)`` at each step) when its laser bias last stepped (the Gauss–Markov
    process runs over the motion since then)."""
    map_view: NDArray[np.float64] = field(default_factory=lambda: np.zeros((0, 6)))
    """(m, 6) where each slot's scanner saw its landmarks from when its map was built (the
    bias is zero there and can grow only with the distance from it)."""

    @classmethod
    def zero(cls) -> "NominalState":
        return cls(np.zeros(3), np.zeros(3), np.eye(3), np.zeros(3), np.zeros(3))

    def copy(self) -> "NominalState":
        return NominalState(
            self.p.copy(), self.v.copy(), self.R.copy(), self.b_g.copy(), self.b_a.copy(),
            self.anchors.copy(), self.laser_bias.copy(), self.bias_pose.copy(),
            self.map_view.copy(),
        )
