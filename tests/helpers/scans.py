"""One-call scans on the default rig: render a scene, preprocess it, detect its landmarks."""

from __future__ import annotations

import numpy as np

from lru_core.config.landmarks import LandmarkConfig
from lru_core.config.preprocess import PreprocessConfig
from lru_core.landmarks import detect_landmarks
from lru_core.landmarks.types import LandmarkSet
from lru_core.preprocess import PreprocessedScan, preprocess_scan
from lru_core.types import LaserScan, Rig, default_rig

from .scan_scenes import Scene, render_scan, static_pose

RIG = default_rig()
"""The default rig (horizontal and vertical LMS511, one IMU)."""
HORIZONTAL = RIG.scanners["horizontal"]
"""The default rig's horizontal scanner mount."""
BEAM_STEP_RAD = float(np.deg2rad(1 / 6))
"""The LMS511's angular step at 25 Hz, rad."""


def render(
    scene: Scene,
    position=(0.0, 0.0, 0.0),
    rpy=(0.0, 0.0, 0.0),
    *,
    t: float = 0.0,
    seed: int = 0,
    scanner: str = "horizontal",
    rig: Rig = RIG,
    **kwargs,
) -> LaserScan:
    """``scene`` scanned by ``scanner`` from a static pose, noise from ``seed``; extra
    keywords go to :func:`~tests.helpers.scan_scenes.render_scan`."""
    return render_scan(scene, rig.scanners[scanner], static_pose(position, rpy), t0=t,
                       scanner=scanner, rng=np.random.default_rng(seed), **kwargs)


def detect(
    scan: LaserScan,
    *,
    seed: int = 0,
    landmarks: LandmarkConfig | None = None,
    preprocess: PreprocessConfig | None = None,
    beam_step_rad: float | None = None,
) -> tuple[PreprocessedScan, LandmarkSet]:
    """The horizontal scan preprocessed (x–y, levelled with zero attitude) and its landmarks
    (RANSAC seeded with ``seed``)."""
    pre = preprocess_scan(scan, HORIZONTAL, preprocess or PreprocessConfig(), "xy")
    dets = detect_landmarks(pre.points, pre.beam_index, landmarks or LandmarkConfig(),
                            np.random.default_rng(seed), None, beam_step_rad)
    return pre, dets
