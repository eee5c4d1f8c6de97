"""Recording rows as Foxglove messages: the well-known schemas where one fits, JSON otherwise.

Pure conversions, no I/O. Frames follow :mod:`lru_core.frames`: ``level`` is L (fixed to the
target, z up), ``body`` is B, each scanner's frame is named after the scanner (x boresight,
beams counter-clockwise about z, which is what ``foxglove.LaserScan`` assumes) and the IMU's
frame after the IMU. Times are integer nanoseconds on the recording's clock.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
import orjson
from foxglove.messages import (
    Color,
    CylinderPrimitive,
    Duration,
    FrameTransform,
    KeyValuePair,
    LaserScan,
    LinePrimitive,
    LinePrimitiveLineType,
    Point3,
    Pose,
    PoseInFrame,
    Quaternion,
    SceneEntity,
    SceneUpdate,
    Timestamp,
    Vector3,
)
from numpy.typing import ArrayLike, NDArray

from ..frames import rpy_to_matrix
from ..recording import RecordedEvent, RecordedPose
from ..types import ImuSample, Mount
from ..types import LaserScan as RecordedScan

LEVEL_FRAME = "level"
BODY_FRAME = "body"
POSE_AXES = ("x", "y", "z", "roll", "pitch", "yaw")
_RPY = ("roll", "pitch", "yaw")

_IDENTITY = Pose(
    position=Vector3(x=0.0, y=0.0, z=0.0), orientation=Quaternion(x=0.0, y=0.0, z=0.0, w=1.0)
)


def to_ns(t: float) -> int:
    """Seconds on the recording's clock to integer nanoseconds (nearest)."""
    return int(round(t * 1e9))  # noqa: RUF046 (numpy floats round to numpy floats)


def timestamp(ns: int) -> Timestamp:
    return Timestamp(sec=ns // 1_000_000_000, nsec=ns % 1_000_000_000)


def json_timestamp(ns: int) -> dict[str, int]:
    """The ``{sec, nsec}`` object Foxglove's JSON messages use for time."""
    return {"sec": ns // 1_000_000_000, "nsec": ns % 1_000_000_000}


def rpy_to_quaternion(rpy: ArrayLike) -> tuple[float, float, float, float]:
    """ZYX roll, pitch, yaw (rad) as the quaternion (x, y, z, w) of Rz(yaw) Ry(pitch) Rx(roll)."""
    roll, pitch, yaw = (0.5 * float(a) for a in np.asarray(rpy, dtype=float))
    cr, sr = math.cos(roll), math.sin(roll)
    cp, sp = math.cos(pitch), math.sin(pitch)
    cy, sy = math.cos(yaw), math.sin(yaw)
    return (
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
        cr * cp * cy + sr * sp * sy,
    )


def rpy_to_quaternions(rpy: ArrayLike) -> NDArray[np.float64]:
    """Vectorised :func:`rpy_to_quaternion`: (N, 3) rad → (N, 4) x, y, z, w."""
    half = 0.5 * np.asarray(rpy, dtype=float).reshape(-1, 3)
    (cr, cp, cy), (sr, sp, sy) = np.cos(half).T, np.sin(half).T
    return np.column_stack(
        (
            sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy,
            cr * cp * cy + sr * sp * sy,
        )
    )


def _quaternion(rpy: ArrayLike) -> Quaternion:
    x, y, z, w = rpy_to_quaternion(rpy)
    return Quaternion(x=x, y=y, z=z, w=w)


def _vector(v: ArrayLike) -> Vector3:
    x, y, z = (float(c) for c in np.asarray(v, dtype=float))
    return Vector3(x=x, y=y, z=z)


def _named(names: Sequence[str], values: NDArray[np.float64]) -> dict[str, float]:
    return dict(zip(names, values.tolist()))


def _xyz(v: NDArray[np.float64]) -> dict[str, float]:
    return _named("xyz", v)


def encode_json(message: dict[str, Any]) -> bytes:
    """A JSON message as compact bytes. orjson: about 20× faster than the standard library on
    these float-heavy messages, numpy arrays taken as they are, and NaN or infinity (which
    JSON lacks) written as null."""
    return orjson.dumps(message, option=orjson.OPT_SERIALIZE_NUMPY)


# -- well-known schemas ------------------------------------------------------------------
def laser_scan(scan: RecordedScan, ns: int) -> LaserScan:
    """A scan in its own frame; ranges exactly as recorded (float32 → double), 0 = no echo."""
    n = scan.count
    return LaserScan(
        timestamp=timestamp(ns),
        frame_id=scan.scanner,
        pose=_IDENTITY,
        start_angle=scan.start_angle_rad,
        end_angle=scan.start_angle_rad + scan.step_rad * max(n - 1, 0),
        ranges=scan.ranges.tolist(),
        intensities=None if scan.rssi is None else scan.rssi.tolist(),
    )


def pose_in_level(ns: int, position: ArrayLike, rpy: ArrayLike) -> PoseInFrame:
    """An output pose (B's origin and attitude in L) as ``foxglove.PoseInFrame``."""
    return pose_messages(ns, position, rpy)[1]


def level_to_body(ns: int, position: ArrayLike, rpy: ArrayLike) -> FrameTransform:
    """``level → body`` from an output pose: B's origin in L and R_LB."""
    return pose_messages(ns, position, rpy)[0]


def pose_messages(
    ns: int, position: ArrayLike, rpy: ArrayLike
) -> tuple[FrameTransform, PoseInFrame]:
    """The ``level → body`` transform and the ``PoseInFrame`` of one output pose."""
    return pose_messages_q(ns, np.asarray(position, float).tolist(), rpy_to_quaternion(rpy))


def pose_messages_q(
    ns: int, position: Sequence[float], quaternion: Sequence[float]
) -> tuple[FrameTransform, PoseInFrame]:
    """:func:`pose_messages` from the position (m) and the quaternion (x, y, z, w) of R_LB."""
    stamp = timestamp(ns)
    translation = Vector3(x=position[0], y=position[1], z=position[2])
    qx, qy, qz, qw = quaternion
    rotation = Quaternion(x=qx, y=qy, z=qz, w=qw)
    return (
        FrameTransform(
            timestamp=stamp,
            parent_frame_id=LEVEL_FRAME,
            child_frame_id=BODY_FRAME,
            translation=translation,
            rotation=rotation,
        ),
        PoseInFrame(
            timestamp=stamp,
            frame_id=LEVEL_FRAME,
            pose=Pose(position=translation, orientation=rotation),
        ),
    )


def body_to_sensor(ns: int, sensor: str, mount: Mount) -> FrameTransform:
    """``body → sensor`` from the rig: ``p_B = R_BS p_S + t_BS``."""
    return FrameTransform(
        timestamp=timestamp(ns),
        parent_frame_id=BODY_FRAME,
        child_frame_id=sensor,
        translation=_vector(mount.position),
        rotation=_quaternion(mount.rpy),
    )


# -- JSON topics -------------------------------------------------------------------------
_TIME_SCHEMA = {
    "type": "object",
    "description": "Time on the recording's clock (monotonic), as sec + nsec",
    "properties": {"sec": {"type": "integer"}, "nsec": {"type": "integer"}},
}


def _vector_schema(description: str, names: Sequence[str] = ("x", "y", "z")) -> dict[str, Any]:
    return {
        "type": "object",
        "description": description,
        "properties": {n: {"type": ["number", "null"]} for n in names},
    }


IMU_SCHEMA_NAME = "lru.ImuSample"
IMU_SCHEMA: dict[str, Any] = {
    "title": IMU_SCHEMA_NAME,
    "description": (
        "One IMU sample in the IMU frame (frame_id). SI units: specific_force in m/s^2 with "
        "gravity included (about +9.81 on z when level at rest), angular_rate in rad/s, "
        "euler (the IMU's on-chip roll, pitch, yaw; ZYX) in rad, or null when the IMU sent none."
    ),
    "type": "object",
    "properties": {
        "timestamp": _TIME_SCHEMA,
        "frame_id": {"type": "string", "description": "IMU name in the rig"},
        "specific_force": _vector_schema("Specific force, m/s^2, gravity included"),
        "angular_rate": _vector_schema("Angular rate, rad/s"),
        "euler": {
            "oneOf": [
                _vector_schema("On-chip Euler angles, rad", ("roll", "pitch", "yaw")),
                {"type": "null"},
            ]
        },
    },
}


def imu_json(sample: ImuSample, ns: int) -> dict[str, Any]:
    euler = None if sample.euler is None else _named(_RPY, sample.euler)
    return {
        "timestamp": json_timestamp(ns),
        "frame_id": sample.imu,
        "specific_force": _xyz(sample.accel),
        "angular_rate": _xyz(sample.gyro),
        "euler": euler,
    }


STATUS_SCHEMA_NAME = "lru.PoseStatus"
STATUS_SCHEMA: dict[str, Any] = {
    "title": STATUS_SCHEMA_NAME,
    "description": (
        "The LRU output's health with each pose: status (INITIALISING, OK, DEGRADED, LOST), "
        "position in m and attitude in degrees (for plots; /pose has it as a quaternion) in "
        "the level frame, "
        "velocity in m/s, one-sigma per axis (m, rad), the 6x6 covariance row-major over "
        "x, y, z, roll, pitch, yaw (m^2, rad^2), and flags: any further columns the recording "
        "has for the pose (per-axis status, for instance), as recorded."
    ),
    "type": "object",
    "properties": {
        "timestamp": _TIME_SCHEMA,
        "status": {"type": ["string", "null"]},
        "position": _vector_schema("Surge, sway, heave, m"),
        "rpy_deg": _vector_schema("Roll, pitch, yaw, degrees (for plots)", _RPY),
        "velocity": {"oneOf": [_vector_schema("Velocity in level, m/s"), {"type": "null"}]},
        "sigma": {
            "oneOf": [_vector_schema("One sigma per axis, m and rad", POSE_AXES), {"type": "null"}]
        },
        "covariance": {
            "oneOf": [
                {
                    "type": "array",
                    "items": {"type": ["number", "null"]},
                    "minItems": 36,
                    "maxItems": 36,
                },
                {"type": "null"},
            ]
        },
        "flags": {"type": "object", "description": "Further pose columns, as recorded"},
    },
}


def status_json(pose: RecordedPose, ns: int) -> dict[str, Any]:
    sigma = covariance = None
    if pose.covariance is not None:
        covariance = pose.covariance.ravel()
        # max() keeps NaN (written as null) and clips round-off below zero.
        variances = covariance[::7].tolist()
        sigma = {axis: math.sqrt(max(v, 0.0)) for axis, v in zip(POSE_AXES, variances)}
    return {
        "timestamp": json_timestamp(ns),
        "status": pose.status,
        "position": _xyz(pose.position),
        "rpy_deg": _named(_RPY, np.degrees(pose.rpy)),
        "velocity": None if pose.velocity is None else _xyz(pose.velocity),
        "sigma": sigma,
        "covariance": covariance,
        "flags": dict(pose.extra),
    }


EVENT_SCHEMA_NAME = "lru.Event"
EVENT_SCHEMA: dict[str, Any] = {
    "title": EVENT_SCHEMA_NAME,
    "description": (
        "One row of the recording's events table: operator actions and state changes "
        "(kind boxes, gate, landing_point, note, status...), t in s on the recording's clock, "
        "utc ISO-8601, data the row's JSON (or its text when it is not JSON)."
    ),
    "type": "object",
    "properties": {
        "timestamp": _TIME_SCHEMA,
        "t": {"type": "number", "description": "s, recording clock"},
        "utc": {"type": ["string", "null"]},
        "kind": {"type": "string"},
        "actor": {"type": ["string", "null"]},
        "message": {"type": "string"},
        "data": {},
    },
}


def event_json(event: RecordedEvent, ns: int) -> dict[str, Any]:
    return {
        "timestamp": json_timestamp(ns),
        "t": event.t,
        "utc": event.utc,
        "kind": event.kind,
        "actor": event.actor,
        "message": event.message,
        "data": event.data,
    }


# -- detections --------------------------------------------------------------------------
_MATCHED = Color(r=0.2, g=0.85, b=0.3, a=0.9)
_UNMATCHED = Color(r=1.0, g=0.6, b=0.1, a=0.9)
PILLAR_DISPLAY_HEIGHT_M = 2.0
"""Length of the cylinder drawn for an arc: a scan sees a slice, the length is for the eye."""
LINE_THICKNESS_M = 0.05


def _z_to_axis(axis: NDArray[np.float64]) -> Quaternion:
    """The rotation taking z onto the unit vector ``axis`` (a cylinder's orientation)."""
    a = axis / np.linalg.norm(axis)
    w = 1.0 + a[2]
    if w < 1e-9:  # axis is −z: half a turn about x
        return Quaternion(x=1.0, y=0.0, z=0.0, w=0.0)
    q = np.array([-a[1], a[0], 0.0, w])
    q /= np.linalg.norm(q)
    return Quaternion(x=float(q[0]), y=float(q[1]), z=float(q[2]), w=float(q[3]))


def landmarks_update(
    ns: int,
    scanner: str,
    views: Sequence[Any],
    rpy_used: ArrayLike,
    plane_normal_level: ArrayLike,
    lifetime_s: float,
) -> SceneUpdate:
    """One scan's detected landmarks as a ``foxglove.SceneUpdate`` in ``body``.

    Each scanner is one entity that the next scan replaces: lines as line primitives, arcs as
    cylinders whose axis is the levelled plane's normal (``plane_normal_level``, in L) expressed
    in B. Matched landmarks are green, unmatched orange.

    Args:
        ns: The scan's time, ns.
        scanner: Scanner name (the entity id).
        views: The scan's :class:`lru_core.scan_matching.LandmarkView` objects.
        rpy_used: Attitude the scan was levelled with, rad.
        plane_normal_level: Unit normal of the levelled plane in L.
        lifetime_s: How long the entity stays without a newer scan.
    """
    axis_body = rpy_to_matrix(*np.asarray(rpy_used, dtype=float)).T @ np.asarray(
        plane_normal_level, dtype=float
    )
    orientation = _z_to_axis(axis_body)
    lines, cylinders, meta = [], [], []
    for view in views:
        colour = _MATCHED if view.map_id >= 0 else _UNMATCHED
        pts = np.asarray(view.points_body, dtype=float)
        if view.kind.value == "arc":
            diameter = 2.0 * float(view.radius)
            cylinders.append(
                CylinderPrimitive(
                    pose=Pose(position=_vector(pts[0]), orientation=orientation),
                    size=Vector3(x=diameter, y=diameter, z=PILLAR_DISPLAY_HEIGHT_M),
                    bottom_scale=1.0,
                    top_scale=1.0,
                    color=colour,
                )
            )
        else:
            lines.append(
                LinePrimitive(
                    type=LinePrimitiveLineType.LineList,
                    pose=_IDENTITY,
                    thickness=LINE_THICKNESS_M,
                    scale_invariant=False,
                    points=[Point3(x=float(p[0]), y=float(p[1]), z=float(p[2])) for p in pts],
                    color=colour,
                )
            )
        meta.append(f"{view.kind.value}:{view.map_id}")
    life_ns = to_ns(lifetime_s)
    entity = SceneEntity(
        timestamp=timestamp(ns),
        frame_id=BODY_FRAME,
        id=f"landmarks/{scanner}",
        lifetime=Duration(sec=life_ns // 1_000_000_000, nsec=life_ns % 1_000_000_000),
        frame_locked=False,
        metadata=[KeyValuePair(key="map_ids", value=" ".join(meta))],
        lines=lines,
        cylinders=cylinders,
    )
    return SceneUpdate(entities=[entity])
