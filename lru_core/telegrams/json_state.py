"""JSON state datagram: the full pose, velocities, covariance and status as one UTF-8 object.

Unlike TSS1 and ``$PSXN,23`` this keeps **our** frames and signs (:mod:`lru_core.frames`):
L is the level frame fixed to the target, B the LRU body frame (x toward the target, y left,
z up), ZYX Euler angles. Keys::

    {"type": "lru.state", "version": 1, "seq": 17, "t": 12.34, "status": "OK",
     "x": .., "y": .., "z": ..,                   # m, B's origin in L minus its reference
     "roll_deg": .., "pitch_deg": .., "yaw_deg": ..,  # ZYX, deg; roll + = B's y side up,
                                                  # pitch + = nose (B +x) DOWN, yaw + = ccw
     "vx": .., "vy": .., "vz": ..,                # m/s, velocity of B's origin in L (vz + up)
     "wx_deg_s": .., "wy_deg_s": .., "wz_deg_s": ..,  # body angular rate, deg/s
     "covariance": [[..6..] x 6],                 # of (x, y, z, roll, pitch, yaw) in SI:
                                                  # m², m·rad, rad² (not degrees)
     "axes": {"x": {"status": "OK", "measured": true}, ..., "z": {"status": "DEGRADED",
              "measured": false}, ...},           # per axis (x, y, z, roll, pitch, yaw)
     "output_enabled": true}                      # the console's output gate; false: do
                                                  # not use (always true for `lru run`)

``status`` is the pose's, judged on its measured axes; ``axes`` gives each axis its own: an
axis no sensor measures lately (e.g. heave when the vertical scanner sees nothing
horizontal, or z, roll and pitch in laser-only mode) has ``measured: false``, is at best
DEGRADED, and its covariance grows, so a display can say "heave not measured" instead of
showing a confident number. A datagram without ``axes`` (older senders) decodes as every
axis measured.

``t`` is the pose time on the LRU's monotonic clock, s. Non-finite numbers are sent as
``null``.
"""

from __future__ import annotations

import json
import math
from typing import Any

import numpy as np

from ..types import AXIS_NAMES, Pose, PoseStatus

JSON_TYPE = "lru.state"
JSON_VERSION = 1


class JsonStateError(ValueError):
    """A datagram that is not a valid ``lru.state`` object."""


def _finite(value: float) -> float | None:
    v = float(value)
    return v if math.isfinite(v) else None


def json_state(pose: Pose, seq: int, *, output_enabled: bool = True) -> dict[str, Any]:
    """The state object (see module docstring) as a dict."""
    roll, pitch, yaw = np.rad2deg(pose.rpy)
    wx, wy, wz = np.rad2deg(pose.angular_rate)
    return {
        "type": JSON_TYPE,
        "version": JSON_VERSION,
        "seq": int(seq),
        "t": _finite(pose.t),
        "status": PoseStatus(pose.status).value,
        "x": _finite(pose.position[0]),
        "y": _finite(pose.position[1]),
        "z": _finite(pose.position[2]),
        "roll_deg": _finite(roll),
        "pitch_deg": _finite(pitch),
        "yaw_deg": _finite(yaw),
        "vx": _finite(pose.velocity[0]),
        "vy": _finite(pose.velocity[1]),
        "vz": _finite(pose.velocity[2]),
        "wx_deg_s": _finite(wx),
        "wy_deg_s": _finite(wy),
        "wz_deg_s": _finite(wz),
        "covariance": [[_finite(v) for v in row] for row in np.asarray(pose.covariance)],
        "axes": {
            name: {"status": status.value, "measured": measured}
            for name, (status, measured) in pose.axes().items()
        },
        "output_enabled": bool(output_enabled),
    }


def encode_json_state(pose: Pose, seq: int, *, output_enabled: bool = True) -> bytes:
    """Compact UTF-8 JSON of :func:`json_state`."""
    return json.dumps(json_state(pose, seq, output_enabled=output_enabled),
                      separators=(",", ":"), allow_nan=False).encode()


def decode_json_state(data: bytes | str) -> tuple[int, Pose]:
    """Inverse of :func:`encode_json_state`: ``(seq, pose)``; ``null`` becomes nan."""
    try:
        obj = json.loads(data)
    except ValueError as err:
        raise JsonStateError(f"bad {JSON_TYPE} datagram: {err}") from None
    return pose_from_json_state(obj)


def pose_from_json_state(obj: Any) -> tuple[int, Pose]:
    """Inverse of :func:`json_state`: ``(seq, pose)`` of the decoded object; ``null`` becomes
    nan. JsonStateError if it is not one."""
    try:
        if not isinstance(obj, dict) or obj.get("type") != JSON_TYPE:
            raise JsonStateError(f"not a {JSON_TYPE} object")

        def num(key: str) -> float:
            v = obj[key]
            return math.nan if v is None else float(v)

        cov = np.array(
            [[math.nan if v is None else float(v) for v in row] for row in obj["covariance"]]
        )
        if cov.shape != (6, 6):
            raise JsonStateError(f"covariance must be 6×6, got {cov.shape}")
        axes = obj.get("axes") or {}
        if not isinstance(axes, dict):
            raise JsonStateError("axes must be an object")
        unmeasured = frozenset(
            i for i, name in enumerate(AXIS_NAMES)
            if isinstance(axes.get(name), dict) and axes[name].get("measured") is False
        )
        pose = Pose(
            t=num("t"),
            position=np.array([num("x"), num("y"), num("z")]),
            rpy=np.deg2rad([num("roll_deg"), num("pitch_deg"), num("yaw_deg")]),
            velocity=np.array([num("vx"), num("vy"), num("vz")]),
            angular_rate=np.deg2rad([num("wx_deg_s"), num("wy_deg_s"), num("wz_deg_s")]),
            covariance=cov,
            status=PoseStatus(obj["status"]),
            unmeasured=unmeasured,
        )
        return int(obj["seq"]), pose
    except JsonStateError:
        raise
    except (ValueError, KeyError, TypeError) as err:
        raise JsonStateError(f"bad {JSON_TYPE} datagram: {err}") from None
