"""What the 3-D scene shows at one instant: each scanner's returns and detections, in L.

Plain frozen dataclasses with float32 arrays, built in the real-time process at
``console.scene.rate_hz`` and carried over the channel; the viser scene (``backend.scene``)
only draws them. Every position is in the level frame L of :mod:`lru_core.frames` (fixed to
the target), placed with the pose in ``state``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

POINT_DROPPED = 0
"""``point_class``: a return outside the scanner's boxes."""
POINT_KEPT = 1
"""``point_class``: a return inside the boxes (entered landmark detection)."""
POINT_LANDMARK = 2
"""``point_class``: an inlier of a detected landmark."""


def _f32(shape: tuple[int, ...]) -> np.ndarray:
    return np.zeros(shape, dtype=np.float32)


@dataclass(frozen=True)
class ScannerScene:
    """One scanner's latest scan as the scene draws it."""

    scanner: str
    t: float
    """First-beam time of the scan, s (the LRU's monotonic clock, like the state's ``t``)."""
    points_l: np.ndarray = field(default_factory=lambda: _f32((0, 3)))
    """(N, 3) float32: every return within the range limits, in L, m."""
    point_class: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.uint8))
    """(N,) uint8: :data:`POINT_DROPPED`, :data:`POINT_KEPT` or :data:`POINT_LANDMARK`."""
    lines_l: np.ndarray = field(default_factory=lambda: _f32((0, 2, 3)))
    """(K, 2, 3) float32: the ends of each detected line segment, in L, m."""
    arcs_l: np.ndarray = field(default_factory=lambda: _f32((0, 7)))
    """(M, 7) float32: each detected arc's centre (x, y, z), radius, plane normal (x, y, z)."""
    kept: int = 0
    """Returns inside the boxes."""
    dropped: int = 0
    """Returns outside the boxes."""


@dataclass(frozen=True)
class SceneFrame:
    """One scene update."""

    t: float
    """Time of the pose the points were placed with, s."""
    state: dict[str, Any]
    """That pose as the JSON telegram's dict (``lru.state`` v1)."""
    scanners: dict[str, ScannerScene]
    map_lines_l: np.ndarray = field(default_factory=lambda: _f32((0, 2, 3)))
    """(K, 2, 3) float32: the landmark map's line segments, in L, m."""
    map_arcs_l: np.ndarray = field(default_factory=lambda: _f32((0, 7)))
    """(M, 7) float32: the map's arcs, as in :attr:`ScannerScene.arcs_l`."""
    boxes: dict[str, list[dict[str, Any]]] = field(default_factory=dict)
    """The boxes in force per scanner, as ``ScanBox`` dicts."""
