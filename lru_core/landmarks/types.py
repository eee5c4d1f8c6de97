"""Landmark types: line segments (walls, deck edges) and arcs (pillars) in a 2-D plane.

Coordinates are in the frame of the points they were fitted to: for detections, the
scanner's levelled plane relative to B's origin (:mod:`lru_core.projection`); for map
landmarks, the level frame L's plane axes. A detected landmark is its least-squares fit
(:class:`LineFit`, :class:`CircleFit`, as :mod:`.fit` returns them) plus what detection adds
(its inliers; for an arc the chord). Past detection, stages use the array form of
:mod:`.geometry`.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

if TYPE_CHECKING:
    from .ends import MemberEnd


class LandmarkKind(str, enum.Enum):
    LINE = "line"
    ARC = "arc"


@dataclass(frozen=True)
class LineFit:
    """A total-least-squares line ``n·q = d`` (frame of the fitted points)."""

    normal: NDArray[np.float64]
    """(2,) unit normal pointing from the origin toward the line (d ≥ 0)."""
    offset: float
    """d, m."""
    start: NDArray[np.float64]
    """(2,) segment end at the smaller along-line coordinate (the projection of one extreme
    point), m."""
    end: NDArray[np.float64]
    """(2,) segment end at the larger along-line coordinate, m."""
    covariance: NDArray[np.float64]
    """(2, 2) covariance of (normal angle rad, offset m)."""
    rms: float
    """RMS perpendicular residual of the fitted points, m."""

    @property
    def normal_angle(self) -> float:
        """Angle of the normal, rad."""
        return float(np.arctan2(self.normal[1], self.normal[0]))

    @property
    def direction(self) -> NDArray[np.float64]:
        """(2,) unit tangent ``(n_y, −n_x)``; along-line coordinates grow from start to end."""
        return np.array([self.normal[1], -self.normal[0]])

    @property
    def length(self) -> float:
        """Segment length, m."""
        return float(np.hypot(*(self.end - self.start)))

    @property
    def midpoint(self) -> NDArray[np.float64]:
        return 0.5 * (self.start + self.end)


@dataclass(frozen=True)
class LineLandmark(LineFit):
    """A detected straight segment: its :class:`LineFit` and the inliers it was fitted to."""

    inliers: NDArray[np.int64]
    """(K,) indices of the inlier points in the preprocessed scan, beam order."""

    kind = LandmarkKind.LINE


@dataclass(frozen=True)
class CircleFit:
    """A geometric circle fit (frame of the fitted points)."""

    centre: NDArray[np.float64]
    """(2,) circle centre, m."""
    radius: float
    """Radius, m."""
    covariance: NDArray[np.float64]
    """(3, 3) covariance of (c_x, c_y, r), m²."""
    rms: float
    """RMS radial residual of the fitted points, m."""


@dataclass(frozen=True)
class ArcLandmark(CircleFit):
    """A detected circular arc, the visible side of a pillar: its :class:`CircleFit`, the
    chord it covers and the inliers it was fitted to."""

    chord: float
    """Distance between the extreme inliers, m."""
    inliers: NDArray[np.int64]
    """(K,) indices of the inlier points in the preprocessed scan, beam order."""

    kind = LandmarkKind.ARC


Landmark = LineLandmark | ArcLandmark


@dataclass(frozen=True)
class LandmarkSet:
    """All landmarks of one scan."""

    lines: tuple[LineLandmark, ...]
    arcs: tuple[ArcLandmark, ...]
    labels: NDArray[np.int64]
    """(N,) per point: index into ``lines + arcs`` (lines first), or −1."""
    kinds: NDArray[np.int64]
    """(D,) per landmark of ``all``: its kind code (:mod:`.geometry`, ``KIND_ARC`` or
    ``KIND_LINE``)."""
    geometry: NDArray[np.float64]
    """(D, 7) per landmark of ``all``: its geometry row (:mod:`.geometry`)."""
    ends: tuple["MemberEnd", ...] = ()
    """Where near-vertical lines truly end (x–z only, :mod:`.ends`)."""
    derolled: NDArray[np.bool_] | None = None
    """(D,) per landmark of ``all``: a near-vertical x–z line whose points were corrected for
    the roll by the horizontal map (:mod:`.cuts`); None: no correction was made."""
    tilt_variance: NDArray[np.float64] | None = None
    """(D,) the variance that correction adds to each line's angle, rad² (None: none)."""

    def is_derolled(self, i: int) -> bool:
        return self.derolled is not None and bool(self.derolled[i])

    @property
    def all(self) -> tuple[Landmark, ...]:
        return self.lines + self.arcs

    @property
    def n_inliers(self) -> int:
        return int(np.count_nonzero(self.labels >= 0))
