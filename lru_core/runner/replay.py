"""Replay a source through the pipeline as fast as the machine allows, deterministically.

Causal by construction: samples are fed in time order and each output is produced when its
sample arrives, so it can only depend on data stamped at or before its time.
"""

from __future__ import annotations

import csv
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from ..config import PipelineConfig
from ..fusion.consistency import FusionEvent
from ..pipeline import LruPipeline, PipelineOutput, uses_laser_only, warm_up_pipeline
from ..sources import SampleSource
from ..types import AXIS_NAMES, LaserScan, Pose, SensorSample

CSV_COLUMNS = [
    "t", "x", "y", "z", "roll", "pitch", "yaw",
    "vx", "vy", "vz", "sigma_x", "sigma_y", "sigma_z",
    "sigma_roll", "sigma_pitch", "sigma_yaw", "status", "unmeasured",
]
"""Columns of the pose CSV: s, m, deg, m/s, m, deg, status name, and the axes not measured
(names separated by spaces, e.g. ``z roll pitch``; empty when all are)."""


@dataclass
class ReplayResult:
    """Poses emitted by a replay and the compute time of every laser update."""

    poses: list[Pose] = field(default_factory=list)
    laser_update_s: list[float] = field(default_factory=list)
    """Wall-clock seconds the pipeline spent on each laser scan (the step only, plus the IMU
    step that applied its filter update), one per scan in order."""
    imu_step_s: list[float] = field(default_factory=list)
    """Wall-clock seconds of each IMU step that applied no laser update."""
    wall_time_s: float = 0.0
    """Seconds the replay loop took (steady state: after the warm-up)."""
    warm_up_s: float = 0.0
    """Seconds spent before the loop loading compiled kernels (paid once per process)."""
    data_duration_s: float = 0.0
    reference_t: float | None = None
    """The reference instant the pipeline chose (its first usable scan), s."""
    mode: str = "imu+laser"
    """The pipeline's mode: ``"imu+laser"`` or ``"laser-only"`` (:attr:`LruPipeline.mode`)."""
    points_kept: int = 0
    """Scan points the boxes kept, over the whole replay."""
    points_dropped: int = 0
    """Scan points (echoes within the range limits) the boxes dropped."""
    events: list[FusionEvent] = field(default_factory=list)
    """The filter's recoveries, in order (each with its reason code)."""

    @property
    def real_time_factor(self) -> float:
        return self.data_duration_s / self.wall_time_s if self.wall_time_s > 0 else float("inf")

    def arrays(self) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """(t (N,), position (N,3) m, rpy (N,3) rad) of the emitted poses."""
        if not self.poses:
            return np.zeros(0), np.zeros((0, 3)), np.zeros((0, 3))
        return (
            np.array([p.t for p in self.poses]),
            np.array([p.position for p in self.poses]),
            np.array([p.rpy for p in self.poses]),
        )


def replay(
    source: SampleSource,
    config: PipelineConfig,
    on_output: Callable[[SensorSample, PipelineOutput], None] | None = None,
) -> ReplayResult:
    """Feed every sample of ``source`` through a fresh pipeline and collect its poses;
    ``on_output(sample, output)`` sees each step's output (outside the timed step).

    The mode follows ``config.mode`` (:func:`~lru_core.pipeline.uses_laser_only`); with
    "auto", a recording without IMU samples replays laser-only even if its rig lists an IMU.
    """
    warm_started = time.perf_counter()
    counts = getattr(source, "counts", None)
    has_imu_data = counts().get("imu_samples", 0) > 0 if callable(counts) else True
    laser_only = uses_laser_only(config, source.rig, has_imu_data)
    warm_up_pipeline(config, source.rig)
    pipeline = LruPipeline(config, source.rig, laser_only=laser_only)
    result = ReplayResult(mode=pipeline.mode)
    result.warm_up_s = time.perf_counter() - warm_started
    first_t = last_t = None
    start = time.perf_counter()
    for sample in source:
        first_t = sample.t if first_t is None else first_t
        last_t = sample.t
        t0 = time.perf_counter()
        output = pipeline.step(sample)
        dt = time.perf_counter() - t0
        if isinstance(sample, LaserScan):
            result.laser_update_s.append(dt)
        elif output.updates and result.laser_update_s:
            # A scan's filter update waits for the IMU to reach its time: count that step
            # (with its prediction) to the laser update.
            result.laser_update_s[-1] += dt
        else:
            result.imu_step_s.append(dt)
        if output.pose is not None and output.emit:
            result.poses.append(output.pose)
        result.events.extend(output.events)
        if output.scan_result is not None:
            result.points_kept += output.scan_result.points_kept
            result.points_dropped += output.scan_result.points_dropped
        if on_output is not None:
            on_output(sample, output)
    result.wall_time_s = time.perf_counter() - start
    result.reference_t = pipeline.reference_t
    result.data_duration_s = 0.0 if first_t is None else float(last_t - first_t)
    return result


def pose_csv_row(pose: Pose) -> list[str]:
    sigma = np.sqrt(np.clip(np.diag(pose.covariance), 0.0, None))
    values = [
        pose.t,
        *pose.position,
        *np.rad2deg(pose.rpy),
        *pose.velocity,
        *sigma[:3],
        *np.rad2deg(sigma[3:]),
    ]
    # repr-exact floats keep replays byte-comparable.
    unmeasured = " ".join(AXIS_NAMES[a] for a in sorted(pose.unmeasured))
    return [repr(float(v)) for v in values] + [pose.status.value, unmeasured]


def write_pose_csv(poses: list[Pose], path: str | Path) -> None:
    with open(path, "w", newline="", encoding="ascii") as fh:
        writer = csv.writer(fh, lineterminator="\n")
        writer.writerow(CSV_COLUMNS)
        for pose in poses:
            writer.writerow(pose_csv_row(pose))
