"""Levelled projection: exact for vertical structures (horizontal scanner) and for structures
along L's y (vertical scanner); projection choice from the mount; the pitch sign."""

from __future__ import annotations

import numpy as np
import pytest

from lru_core.config.preprocess import BoundingBox, PreprocessConfig
from lru_core.frames import rpy_to_matrix
from lru_core.icp import rigid_fit_svd
from lru_core.landmarks.fit import fit_circle
from lru_core.preprocess import preprocess_scan
from lru_core.projection import (
    ProjectionError,
    level_points,
    plane_to_pose,
    projection_for_mount,
)
from lru_core.types import Mount, PoseAxis, default_rig
from tests.helpers.scan_scenes import Deck, Pillar, Scene, Wall, render_scan, static_pose

RIG = default_rig()
WIDE = PreprocessConfig(box=BoundingBox(x_min_m=-50, x_max_m=50, second_min_m=-50, second_max_m=50))


def test_projection_from_mount():
    assert projection_for_mount(RIG.scanners["horizontal"]) == "xy"
    assert projection_for_mount(RIG.scanners["vertical"]) == "xz"
    assert projection_for_mount(RIG.scanners["vertical"], "xy") == "xy"
    upside_down = Mount(rpy=np.array([np.pi, 0.0, 0.0]))
    assert projection_for_mount(upside_down) == "xy"
    with pytest.raises(ProjectionError):
        projection_for_mount(Mount(rpy=np.array([0.0, np.pi / 2, 0.0])))


@pytest.mark.parametrize("roll_deg", [10.0, -10.0])
def test_levelling_at_10_deg_roll_puts_a_side_pillar_at_its_true_centre(roll_deg):
    # A pillar 3 m to the side; the tilted plane cuts it in an ellipse, the levelled
    # projection is the true circle again.
    pillar = Pillar(8.0, 3.0, 0.18)
    rpy = (np.deg2rad(roll_deg), 0.0, 0.0)
    scan = render_scan(
        Scene([pillar]), RIG.scanners["horizontal"], static_pose((0, 0, 0), rpy),
        noise_sigma=0, quantisation=0,
    )
    levelled = preprocess_scan(scan, RIG.scanners["horizontal"], WIDE, "xy", rpy)
    fit = fit_circle(levelled.points)
    assert np.hypot(*(fit.centre - [8.0, 3.0])) < 1e-3
    assert abs(fit.radius - 0.18) < 1e-3
    unlevelled = WIDE.model_copy(update={"level": False})
    flat = preprocess_scan(scan, RIG.scanners["horizontal"], unlevelled, "xy")
    assert np.hypot(*(fit_circle(flat.points).centre - [8.0, 3.0])) > 0.04  # the thesis's error


def test_vertical_scanner_projects_decks_and_walls_exactly_under_roll():
    # Deck at z = −2 and a wall at x = 9: in the levelled x–z plane they stay a horizontal
    # and a vertical line whatever the roll (structures along L's y).
    scene = Scene([Deck(-2.0, 5.0, 12.0), Wall(9.0, -30, 9.0, 30)])
    rpy = (np.deg2rad(8.0), np.deg2rad(3.0), 0.0)
    scan = render_scan(
        scene, RIG.scanners["vertical"], static_pose((0, 0, 0), rpy), scanner="vertical",
        noise_sigma=0, quantisation=0,
    )
    pre = preprocess_scan(scan, RIG.scanners["vertical"], WIDE, "xz", rpy)
    on_deck = np.abs(pre.points[:, 1] + 2.0) < 1e-6
    on_wall = np.abs(pre.points[:, 0] - 9.0) < 1e-6
    assert on_deck.sum() > 50 and on_wall.sum() > 50
    assert np.all(on_deck | on_wall)


def test_pitch_sign_of_the_vertical_plane_fit():
    # Levelled with a pitch estimate that is δ too small, the 2-D fit's φ gives the truth
    # back through pitch = pitch_est − φ.
    rng = np.random.default_rng(0)
    p_body = np.column_stack([rng.uniform(6, 12, 50), np.zeros(50), rng.uniform(-3, 3, 50)])
    true_rpy = np.array([0.0, np.deg2rad(4.0), 0.0])
    est_rpy = np.array([0.0, np.deg2rad(3.0), 0.0])
    w_true = level_points(p_body, true_rpy, "xz")
    w_est = level_points(p_body, est_rpy, "xz")
    rot, t = rigid_fit_svd(w_est, w_true, None)
    phi = np.arctan2(rot[1, 0], rot[0, 0])
    z, h, a = plane_to_pose("xz", t, phi, est_rpy)
    assert z[2] == pytest.approx(true_rpy[1], abs=1e-9)
    assert phi < 0  # a positive pitch turns x toward −z
    assert h[2, PoseAxis.PITCH] == 1 and h[1, PoseAxis.Z] == 1 and a[2, 2] == -1


def test_yaw_sign_of_the_horizontal_plane_fit():
    rng = np.random.default_rng(1)
    p_body = np.column_stack([rng.uniform(6, 12, 50), rng.uniform(-3, 3, 50), np.zeros(50)])
    true_rpy = np.array([0.05, -0.02, np.deg2rad(2.0)])
    est_rpy = np.array([0.05, -0.02, 0.0])
    rot, t = rigid_fit_svd(
        level_points(p_body, est_rpy, "xy"), level_points(p_body, true_rpy, "xy"), None
    )
    z, h, _ = plane_to_pose("xy", t, np.arctan2(rot[1, 0], rot[0, 0]), est_rpy)
    assert z[2] == pytest.approx(true_rpy[2], abs=1e-9)
    assert h[2, PoseAxis.YAW] == 1
    np.testing.assert_allclose(rpy_to_matrix(*true_rpy), rpy_to_matrix(*true_rpy))
