"""Snapping a landing point to the nearest landmark."""

from __future__ import annotations

import numpy as np
import pytest

from lru_core.assist.landing_point import snap_to_landmark

LINES = np.array([[[9.0, -3.0, 4.0], [9.0, 3.0, 4.0]]])  # a deck edge along y
ARCS = np.array([[8.0, 1.25, 0.0, 0.18, 0.0, 0.0, 1.0]])  # a vertical landing tube


def test_snaps_to_the_tube_surface_at_the_points_own_height():
    snap = snap_to_landmark([7.5, 1.3, 3.0], LINES, ARCS, 1.0)
    assert snap is not None and snap.landmark == "arc 0"
    assert np.hypot(snap.point[0] - 8.0, snap.point[1] - 1.25) == pytest.approx(0.18)
    assert snap.point[2] == pytest.approx(3.0)


def test_snaps_to_the_nearest_point_on_a_line():
    snap = snap_to_landmark([8.7, 0.5, 4.2], LINES, ARCS, 1.0)
    assert snap.landmark == "line 0"
    np.testing.assert_allclose(snap.point, [9.0, 0.5, 4.0])
    # Past a segment's end it snaps to the end.
    snap = snap_to_landmark([9.0, 3.5, 4.0], LINES, None, 1.0)
    np.testing.assert_allclose(snap.point, [9.0, 3.0, 4.0])


def test_nothing_within_reach_leaves_the_point_alone():
    assert snap_to_landmark([2.0, 0.0, 0.0], LINES, ARCS, 1.0) is None
    assert snap_to_landmark([9.0, 0.0, 4.0], None, None, 1.0) is None
    assert snap_to_landmark([9.0, 0.0, 4.0], np.zeros((0, 2, 3)), np.zeros((0, 7)), 1.0) is None
