"""The landmark geometry row: how every stage after detection stores a landmark.

A landmark is a kind code and a row of seven floats, in the plane it was fitted in (for
detections the scanner's levelled plane relative to B, for the map L's plane axes; the two
plane axes are called a and b)::

    arc   (KIND_ARC):   [c_a, c_b, r, 0, 0, 0, 0]                 centre and radius, m
    line  (KIND_LINE):  [n_a, n_b, d, t_a, t_b, s_min, s_max]     n·q = d, d ≥ 0

A line's unit normal n points from the origin toward it, its tangent is t = (n_b, −n_a), and
the segment spans s_min..s_max along t (:func:`segment_ends`). The column names below index
the row in numpy and in the compiled kernels alike (numba folds them as constants).
"""

from __future__ import annotations

import numba
import numpy as np
from numpy.typing import NDArray

from .types import LandmarkKind

KIND_ARC = 0
"""Kind code of an arc (a pillar's visible side)."""
KIND_LINE = 1
"""Kind code of a line segment."""

ROW_SIZE = 7
"""Floats per geometry row."""

# Arc columns.
CX = 0
CY = 1
RADIUS = 2

# Line columns.
NX = 0
NY = 1
OFFSET = 2
TX = 3
TY = 4
S_MIN = 5
S_MAX = 6

CENTRE = slice(CX, CY + 1)
NORMAL = slice(NX, NY + 1)
TANGENT = slice(TX, TY + 1)


def kind_code(kind: LandmarkKind) -> int:
    """The kind code of ``kind``."""
    return KIND_ARC if kind is LandmarkKind.ARC else KIND_LINE


def kind_of(code: int) -> LandmarkKind:
    """The :class:`LandmarkKind` of a kind code."""
    return LandmarkKind.ARC if code == KIND_ARC else LandmarkKind.LINE


def segment_ends(rows: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The (start, end) points of line rows ``(..., 7)`` → two ``(..., 2)`` arrays, m:
    ``d n + s_min t`` and ``d n + s_max t``."""
    d = rows[..., OFFSET : OFFSET + 1]
    start = d * rows[..., NORMAL] + rows[..., S_MIN : S_MIN + 1] * rows[..., TANGENT]
    end = d * rows[..., NORMAL] + rows[..., S_MAX : S_MAX + 1] * rows[..., TANGENT]
    return start, end


def normal_angle(na: NDArray[np.float64], nb: NDArray[np.float64]) -> float:
    """Angle between two lines' unit normals, in either sense, rad."""
    return float(np.arccos(min(abs(float(na @ nb)), 1.0)))


def collinear_angle_tolerance(
    variance: float, *, sigmas: float, floor_deg: float, cap_deg: float
) -> float:
    """How far two line directions may differ and still be one physical line: ``sigmas``
    standard deviations of an angle with ``variance`` (rad²), at least ``floor_deg`` and at
    most ``cap_deg``, rad. Statistical, so two well-measured walls meeting at 1.4° stay two
    lines while short noisy pieces of one wall merge."""
    return min(np.deg2rad(cap_deg), max(np.deg2rad(floor_deg), sigmas * float(np.sqrt(variance))))


@numba.njit(cache=True, inline="always")
def line_point(g, s):  # pragma: no cover - compiled
    """The point at along-line coordinate ``s`` of line row ``g`` → (a, b), m (the compiled
    kernels' form of :func:`segment_ends`)."""
    return g[OFFSET] * g[NX] + s * g[TX], g[OFFSET] * g[NY] + s * g[TY]
