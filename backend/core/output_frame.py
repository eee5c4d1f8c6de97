"""One output over the channel: the pose as 49 raw float64s, turned into ``lru.state`` by the
console.

The real-time process sends every output (100 Hz). Building the ``lru.state`` dict (degrees,
a 6×6 covariance of checked floats, per-axis status) and encoding it as JSON is work for
the Python interpreter, and in the real-time process every microsecond of it is taken from
the pipeline thread under the GIL. So the real-time side only packs the pose's numbers into
one array (:func:`output_body`; the channel carries it as raw bytes, no JSON) and the
console builds the dict with the JSON telegram's own :func:`~lru_core.telegrams.json_state`
(:func:`state_from_body`), so ``/pose`` and ``/stream`` stay exactly the telegram's fields.

Layout of ``pose`` (float64): ``t``, position (3), rpy (3, rad), velocity (3), angular rate
(3, rad/s), covariance (36, row-major).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from lru_core.telegrams import json_state
from lru_core.types import Pose, PoseStatus

POSE_FLOATS = 49


def output_body(pose: Pose, *, seq: int, valid: bool, t_arrival: float, t_sent: float,
                trigger: str) -> dict[str, Any]:
    """The channel body of one output (real-time side: a few array copies)."""
    vec = np.empty(POSE_FLOATS)
    vec[0] = pose.t
    vec[1:4] = pose.position
    vec[4:7] = pose.rpy
    vec[7:10] = pose.velocity
    vec[10:13] = pose.angular_rate
    vec[13:] = np.asarray(pose.covariance).reshape(36)
    return {
        "pose": vec, "status": PoseStatus(pose.status).value,
        "unmeasured": sorted(int(a) for a in pose.unmeasured),
        "seq": int(seq), "valid": bool(valid), "trigger": trigger,
        "t_arrival_monotonic": float(t_arrival), "t_sent_monotonic": float(t_sent),
    }


def pose_from_body(body: dict[str, Any]) -> Pose:
    vec = np.asarray(body["pose"], dtype=np.float64)
    if vec.shape != (POSE_FLOATS,):
        raise ValueError(f"output pose of shape {vec.shape}, expected ({POSE_FLOATS},)")
    return Pose(
        t=float(vec[0]), position=vec[1:4].copy(), rpy=vec[4:7].copy(),
        velocity=vec[7:10].copy(), angular_rate=vec[10:13].copy(),
        covariance=vec[13:].reshape(6, 6).copy(), status=PoseStatus(body["status"]),
        unmeasured=frozenset(int(a) for a in body.get("unmeasured", ())),
    )


def state_from_body(body: dict[str, Any]) -> dict[str, Any]:
    """The ``lru.state`` v1 dict of the JSON telegram with this output's seq and gate, plus
    ``t_arrival_monotonic`` and ``t_sent_monotonic`` (sensor arrival and telegram send, the
    LRU's monotonic clock) and ``trigger``: the sensor whose sample produced it (a scanner:
    a scan-updated pose, sent at once; the IMU: a pose on the IMU cadence)."""
    state = json_state(pose_from_body(body), int(body["seq"]),
                       output_enabled=bool(body["valid"]))
    state["t_arrival_monotonic"] = float(body["t_arrival_monotonic"])
    state["t_sent_monotonic"] = float(body["t_sent_monotonic"])
    state["trigger"] = str(body.get("trigger", ""))
    return state
