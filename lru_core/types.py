"""Typed data that crosses module boundaries: sensor samples, mounts, the rig, the pose.

Frames, units and time follow :mod:`lru_core.frames`: SI units, radians, float seconds on the
shared monotonic clock. Degrees only appear in the JSON/TOML converters at the edge.
"""

from __future__ import annotations

import enum
import json
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .frames import beam_angles, beam_time_offsets, polar_to_scanner_xyz, rpy_to_matrix


@dataclass(frozen=True)
class LaserScan:
    """One 2-D laser scan in its scanner frame S."""

    t: float
    """Time of the first beam, s (shared monotonic clock)."""
    scanner: str
    """Name of the scanner in the rig, e.g. ``"horizontal"``."""
    start_angle_rad: float
    """Scanner-frame angle of beam 0, rad (0 = boresight, positive counter-clockwise)."""
    step_rad: float
    """Angular step between beams, rad."""
    scan_rate_hz: float
    """Mirror rotation frequency, Hz (one scan per turn)."""
    ranges: NDArray[np.float32]
    """(N,) ranges, m; 0 means no echo."""
    rssi: NDArray[np.uint16] | None = None
    """(N,) remission values in device units, if the scanner sent them."""

    def __post_init__(self) -> None:
        if self.ranges.ndim != 1:
            raise ValueError(f"LaserScan.ranges must be 1-D, got shape {self.ranges.shape}")
        if self.scan_rate_hz <= 0:
            raise ValueError(f"LaserScan.scan_rate_hz must be > 0, got {self.scan_rate_hz}")
        if self.rssi is not None and self.rssi.shape != self.ranges.shape:
            raise ValueError("LaserScan.rssi must have the same shape as ranges")

    @property
    def count(self) -> int:
        return int(self.ranges.shape[0])

    @property
    def angles(self) -> NDArray[np.float64]:
        """(N,) beam angles, rad."""
        return beam_angles(self.start_angle_rad, self.step_rad, self.count)

    @property
    def beam_times(self) -> NDArray[np.float64]:
        """(N,) absolute beam times, s."""
        return self.t + beam_time_offsets(self.step_rad, self.count, self.scan_rate_hz)

    @property
    def duration(self) -> float:
        """Seconds from the first to the last beam."""
        return float(beam_time_offsets(self.step_rad, self.count, self.scan_rate_hz)[-1])

    def points_xyz(self) -> NDArray[np.float64]:
        """(N, 3) points in S for every beam, including no-echo beams at the origin."""
        return polar_to_scanner_xyz(self.ranges, self.angles)


@dataclass(frozen=True)
class ImuSample:
    """One IMU sample in the IMU frame."""

    t: float
    """Sample time, s (shared monotonic clock)."""
    imu: str
    """Name of the IMU in the rig."""
    accel: NDArray[np.float64]
    """(3,) specific force, m/s², gravity included (+9.81 on z when level at rest)."""
    gyro: NDArray[np.float64]
    """(3,) angular rate, rad/s."""
    euler: NDArray[np.float64] | None = None
    """(3,) optional on-chip roll, pitch, yaw, rad."""

    def __post_init__(self) -> None:
        if np.shape(self.accel) != (3,) or np.shape(self.gyro) != (3,):
            raise ValueError("ImuSample.accel and gyro must have shape (3,)")
        if self.euler is not None and np.shape(self.euler) != (3,):
            raise ValueError("ImuSample.euler must have shape (3,) or be None")


SensorSample = LaserScan | ImuSample


@dataclass(frozen=True)
class Mount:
    """Where a sensor sits in the body frame B: ``p_B = rotation @ p_S + position``."""

    position: NDArray[np.float64] = field(default_factory=lambda: np.zeros(3))
    """(3,) sensor origin in B, m."""
    rpy: NDArray[np.float64] = field(default_factory=lambda: np.zeros(3))
    """(3,) roll, pitch, yaw of the sensor in B, rad (ZYX)."""
    model: str = ""
    """Sensor model, e.g. ``"LMS511"`` or ``"BNO055"``."""

    @property
    def rotation(self) -> NDArray[np.float64]:
        """R_BS, (3, 3)."""
        return rpy_to_matrix(*self.rpy)

    def to_json(self) -> dict[str, Any]:
        return {
            "position_m": [float(v) for v in self.position],
            "rpy_deg": [float(v) for v in np.rad2deg(self.rpy)],
            "model": self.model,
        }

    @classmethod
    def from_json(cls, data: dict[str, Any]) -> "Mount":
        position = np.asarray(data.get("position_m", [0.0, 0.0, 0.0]), dtype=float)
        rpy = np.deg2rad(np.asarray(data.get("rpy_deg", [0.0, 0.0, 0.0]), dtype=float))
        if position.shape != (3,) or rpy.shape != (3,):
            raise ValueError("a mount needs position_m and rpy_deg with three numbers each")
        return cls(position=position, rpy=rpy, model=str(data.get("model", "")))


@dataclass(frozen=True)
class Rig:
    """All sensors of one LRU and their mounts in B."""

    scanners: dict[str, Mount]
    imus: dict[str, Mount]

    def to_json(self) -> str:
        return json.dumps(
            {
                "scanners": {k: m.to_json() for k, m in self.scanners.items()},
                "imus": {k: m.to_json() for k, m in self.imus.items()},
            },
            sort_keys=True,
        )

    @classmethod
    def from_json(cls, text: str) -> "Rig":
        data = json.loads(text)
        if not isinstance(data, dict) or "scanners" not in data:
            raise ValueError("rig JSON must be an object with a 'scanners' member")
        return cls(
            scanners={k: Mount.from_json(v) for k, v in data["scanners"].items()},
            imus={k: Mount.from_json(v) for k, v in data.get("imus", {}).items()},
        )


def default_rig() -> Rig:
    """The default LRU: horizontal scanner at the origin, vertical one rolled +90° about x."""
    return Rig(
        scanners={
            "horizontal": Mount(model="LMS511"),
            "vertical": Mount(rpy=np.array([np.pi / 2, 0.0, 0.0]), model="LMS511"),
        },
        imus={"imu": Mount(model="BNO055")},
    )


class PoseStatus(str, enum.Enum):
    """Health of the pose output."""

    INITIALISING = "INITIALISING"
    """No reference yet, or the filter has not converged."""
    OK = "OK"
    """Laser updates arrive and pass the gate."""
    DEGRADED = "DEGRADED"
    """Coasting on the IMU: laser updates stopped or were rejected; covariance grows."""
    LOST = "LOST"
    """Coasted too long to be trusted."""


@dataclass(frozen=True)
class Pose:
    """The LRU output at one instant, per the frames contract in :mod:`lru_core.frames`."""

    t: float
    """Time, s."""
    position: NDArray[np.float64]
    """(3,) surge, sway, heave, m: B's origin in L minus its reference position."""
    rpy: NDArray[np.float64]
    """(3,) roll, pitch (to the horizon) and yaw (heading change), rad."""
    velocity: NDArray[np.float64]
    """(3,) velocity of B's origin in L, m/s."""
    angular_rate: NDArray[np.float64]
    """(3,) body angular rate, rad/s (bias-corrected)."""
    covariance: NDArray[np.float64]
    """(6, 6) covariance of (x, y, z, roll, pitch, yaw), m² / rad²."""
    status: PoseStatus
    """Health of the measured axes (see :meth:`axis_status` for each axis)."""
    unmeasured: frozenset[int] = frozenset()
    """:class:`PoseAxis` values that no sensor has measured lately (no laser information in
    that direction, or no IMU for roll/pitch): their value is a coast or a default and
    their σ in ``covariance`` grows; they are at best DEGRADED."""

    def axis_status(self, axis: int) -> PoseStatus:
        """The status of one :class:`PoseAxis`: the pose's, but DEGRADED where unmeasured."""
        if axis in self.unmeasured and self.status in (PoseStatus.OK, PoseStatus.DEGRADED):
            return PoseStatus.DEGRADED
        return PoseStatus(self.status)

    def axes(self) -> dict[str, tuple[PoseStatus, bool]]:
        """``{axis name: (status, measured)}`` in :data:`AXIS_NAMES` order."""
        return {
            name: (self.axis_status(i), i not in self.unmeasured)
            for i, name in enumerate(AXIS_NAMES)
        }

    def as_row_deg(self) -> list[float]:
        """``[t, x, y, z, roll_deg, pitch_deg, yaw_deg]`` for CSV and telegram edges."""
        return [self.t, *map(float, self.position), *map(float, np.rad2deg(self.rpy))]


class PoseAxis(enum.IntEnum):
    """Index of each pose component in measurement Jacobians and the (6, 6) pose covariance."""

    X = 0
    Y = 1
    Z = 2
    ROLL = 3
    PITCH = 4
    YAW = 5


AXIS_NAMES = ("x", "y", "z", "roll", "pitch", "yaw")
"""Names of the :class:`PoseAxis` values, in order (telegrams, CSV, console)."""


@dataclass(frozen=True)
class PoseMeasurement:
    """A linear measurement of the pose from one laser scan: ``z ≈ H @ pose + v, v ~ N(0, R)``.

    ``pose`` is (x, y, z, roll, pitch, yaw) in the output-pose terms of :mod:`lru_core.frames`
    (m, rad), indexed by :class:`PoseAxis`. Only directions the scene constrains appear: a
    one-wall scene yields fewer rows than a pillar field, never an invented value.
    """

    t: float
    """Time the measurement refers to, s (the scan's first-beam time after de-skew)."""
    source: str
    """Scanner name."""
    z: NDArray[np.float64]
    """(k,) measured values, m / rad."""
    H: NDArray[np.float64]
    """(k, 6) Jacobian onto the pose."""
    R: NDArray[np.float64]
    """(k, k) measurement covariance."""
    angular_rows: tuple[int, ...] = ()
    """Rows of ``z`` that are angles (residuals there are wrapped to (−π, π])."""
    R_systematic: NDArray[np.float64] | None = None
    """(k, k) the part of ``R`` that is the sensor's systematic error: the same from one scan
    to the next while the scene sits still in the scanner's view (None: all of R is white).
    A filter may model it as a correlated bias instead of independent noise."""
    member_ends_only: bool = False
    """True when the fit behind it was the tops of vertical members alone
    (:mod:`lru_core.end_matching`): a height whose error is the beam spacing's quantisation,
    fixed in the map's end and slow in the scan's, which the filter cannot average away. The
    per-axis status then does not count heave it holds only with gravity's pitch."""

    def __post_init__(self) -> None:
        k = self.z.shape[0]
        if self.H.shape != (k, 6) or self.R.shape != (k, k):
            raise ValueError(
                f"PoseMeasurement shapes disagree: z {self.z.shape}, H {self.H.shape}, "
                f"R {self.R.shape}"
            )
        if self.R_systematic is not None and self.R_systematic.shape != (k, k):
            raise ValueError(
                f"PoseMeasurement R_systematic is {self.R_systematic.shape}, expected {(k, k)}"
            )
