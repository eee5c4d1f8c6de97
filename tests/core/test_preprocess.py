"""Preprocessing: polar → Cartesian, no-echo beams, boxes, de-skew."""

from __future__ import annotations

import numpy as np
import pytest
from scan_scenes import Pillar, Scene, Wall, constant_velocity_pose, render_scan, static_pose

from lru_core.config.preprocess import BoundingBox, PreprocessConfig, ScannerPreprocessConfig
from lru_core.landmarks.fit import fit_circle
from lru_core.preprocess import preprocess_scan
from lru_core.types import LaserScan, Mount, default_rig

H = default_rig().scanners["horizontal"]
WIDE = PreprocessConfig(box=BoundingBox(x_min_m=-50, x_max_m=50, second_min_m=-50, second_max_m=50))


def _scan(ranges, start_deg=-95.0, step_deg=1 / 6):
    return LaserScan(
        t=1.0,
        scanner="horizontal",
        start_angle_rad=np.deg2rad(start_deg),
        step_rad=np.deg2rad(step_deg),
        scan_rate_hz=25.0,
        ranges=np.asarray(ranges, dtype=np.float32),
    )


def test_polar_to_cartesian_and_no_echo_dropped():
    ranges = np.full(1141, 5.0)
    ranges[[0, 10, 570]] = 0.0  # no echo
    pre = preprocess_scan(_scan(ranges), H, WIDE, "xy")
    assert pre.count == 1138 and pre.n_echo == 1138 and pre.n_beams == 1141
    assert 570 not in pre.beam_index and np.all(np.diff(pre.beam_index) > 0)
    theta = np.deg2rad(-95 + pre.beam_index / 6)
    np.testing.assert_allclose(pre.points[:, 0], 5.0 * np.cos(theta), atol=1e-6)
    np.testing.assert_allclose(pre.points[:, 1], 5.0 * np.sin(theta), atol=1e-6)


def test_static_box_default_covers_20_m():
    # One return per beam at 16 m: only beams with x in [6.5, 20] and |y| <= 15 survive.
    pre = preprocess_scan(_scan(np.full(1141, 16.0)), H, PreprocessConfig(), "xy")
    assert np.all(pre.points[:, 0] >= 6.5) and np.all(pre.points[:, 0] <= 20.0)
    theta = np.deg2rad(-95 + np.arange(1141) / 6)
    expected = np.count_nonzero((16 * np.cos(theta) >= 6.5) & (np.abs(16 * np.sin(theta)) <= 15))
    assert pre.count == expected


def test_per_scanner_box_override():
    cfg = PreprocessConfig(
        scanners={"horizontal": ScannerPreprocessConfig(box=BoundingBox(x_min_m=9.0))}
    )
    pre = preprocess_scan(_scan(np.full(1141, 10.0)), H, cfg, "xy")
    assert pre.points[:, 0].min() >= 9.0


def test_box_is_relative_to_the_vessel_heading():
    # Heading +30°: levelled points rotate by +30°, the box follows the vessel.
    cfg = PreprocessConfig()
    plain = preprocess_scan(_scan(np.full(1141, 10.0)), H, cfg, "xy")
    turned = preprocess_scan(_scan(np.full(1141, 10.0)), H, cfg, "xy", [0, 0, np.deg2rad(30)])
    assert turned.count == plain.count
    np.testing.assert_array_equal(turned.beam_index, plain.beam_index)


def test_dynamic_box_follows_the_target():
    cfg = WIDE.model_copy(update={"dynamic_box": True})
    scan = _scan(np.full(1141, 10.0))
    # Box fixed in L around x ∈ [9, 11]; the vessel has moved +1 m in x.
    pre = preprocess_scan(scan, H, cfg, "xy", position=[1.0, 0, 0], dynamic_box=(9, 11, -3, 3))
    q = pre.points + [1.0, 0.0]
    assert pre.count > 0
    assert np.all((q[:, 0] >= 9) & (q[:, 0] <= 11) & (np.abs(q[:, 1]) <= 3))


def test_deskew_removes_the_translation_skew_at_1_m_s():
    # Wall across x = 10 m; the vessel moves toward it at 1 m/s during the 21 ms sweep.
    scene = Scene([Wall(10.0, -20, 10.0, 20)])
    pose = constant_velocity_pose(velocity=(1.0, 0, 0))
    scan = render_scan(scene, H, pose, t0=0.0, noise_sigma=0, quantisation=0)
    cfg = WIDE.model_copy(update={"deskew": False})
    raw = preprocess_scan(scan, H, cfg, "xy")
    fixed = preprocess_scan(scan, H, WIDE, "xy", velocity=[1.0, 0, 0])
    skew = np.abs(raw.points[:, 0] - 10.0)
    dt = (scan.beam_times - scan.t)[raw.beam_index]
    np.testing.assert_allclose(skew, 1.0 * dt, atol=1e-6)  # up to ~18 ms here (21 ms sweep)
    assert skew.max() > 0.015
    assert np.abs(fixed.points[:, 0] - 10.0).max() < 1e-4


def test_deskew_removes_the_rotation_skew():
    # Yaw rate 0.5 rad/s: a pillar at the end of the sweep appears ~10 cm off without de-skew.
    pillar = Pillar(9.0, 5.0, 0.18)
    scan = render_scan(
        Scene([pillar]), H, constant_velocity_pose(rate=(0, 0, 0.5)), noise_sigma=0, quantisation=0
    )
    cfg = WIDE.model_copy(update={"deskew": False})
    raw = fit_circle(preprocess_scan(scan, H, cfg, "xy").points).centre
    fixed = fit_circle(
        preprocess_scan(scan, H, WIDE, "xy", angular_rate=[0, 0, 0.5]).points
    ).centre
    assert np.hypot(*(raw - [9.0, 5.0])) > 0.05
    assert np.hypot(*(fixed - [9.0, 5.0])) < 2e-3


def test_bad_vector_shape_is_a_clear_error():
    with pytest.raises(ValueError, match=r"\(3,\)"):
        preprocess_scan(_scan(np.full(1141, 5.0)), H, WIDE, "xy", velocity=[1.0, 0.0])


def test_mount_offset_is_applied():
    mount = Mount(position=np.array([0.5, 0.2, 1.0]), model="LMS511")
    pre = preprocess_scan(_scan(np.full(1141, 5.0)), mount, WIDE, "xy")
    theta = np.deg2rad(-95 + pre.beam_index / 6)
    np.testing.assert_allclose(pre.points[:, 0], 5.0 * np.cos(theta) + 0.5, atol=1e-6)
    np.testing.assert_allclose(pre.points_levelled_3d[:, 2], 1.0, atol=1e-9)
    _ = static_pose  # (helper exported for other tests)
