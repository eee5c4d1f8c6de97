"""Map maintenance that fits the world (issue 11): one wall is one map line however many
pieces foreground posts cut it into, and arcs of any radius that look like pillars."""

from __future__ import annotations

import numpy as np
import pytest

from lru_core.association import LandmarkMap
from lru_core.config.association import AssociationConfig
from lru_core.config.landmarks import LandmarkConfig, LineMergeConfig
from lru_core.config.pipeline import PipelineConfig
from lru_core.config.preprocess import PreprocessConfig
from lru_core.landmarks import detect_landmarks
from lru_core.landmarks.geometry import KIND_ARC
from lru_core.landmarks.types import LandmarkKind, LandmarkSet
from lru_core.preprocess import preprocess_scan
from lru_core.scan_matching import ScanMatcher, ScanPrior
from lru_core.types import default_rig
from tests.helpers.scan_scenes import Pillar, Scene, Wall, render_scan, static_pose

RIG = default_rig()
H = RIG.scanners["horizontal"]
STEP = np.deg2rad(1 / 6)


def _posts_before_a_wall() -> Scene:
    """A 20 m wall at 13 m behind a row of thin posts and two legs: it returns in ~10 pieces."""
    posts = [Pillar(8.0, y, 0.05) for y in np.arange(-5.0, 5.1, 1.0)]
    return Scene(posts + [Pillar(9.0, -2.0, 0.4), Pillar(9.5, 3.0, 0.3),
                          Wall(13.0, -10.0, 13.0, 10.0)])


MERGING = LandmarkConfig().model_copy(
    update={"line_merge": LineMergeConfig(in_detection=True)})
"""Merging in detection is off by default (it costs the sled cases their sway; README)."""


def _detect(scene, seed, cfg=MERGING):
    scan = render_scan(scene, H, static_pose(), rng=np.random.default_rng(seed),
                       mixed_pixel_prob=0.5)
    pre = preprocess_scan(scan, H, PreprocessConfig(), "xy")
    return pre, detect_landmarks(pre.points, pre.beam_index, cfg, np.random.default_rng(seed),
                                 None, STEP)


def test_a_wall_behind_posts_is_one_line_over_all_its_pieces():
    pre, found = _detect(_posts_before_a_wall(), 0)
    walls = [ln for ln in found.lines if abs(ln.offset - 13.0) < 0.05]
    assert len(walls) == 1
    wall = walls[0]
    ys = pre.points[wall.inliers, 1]
    # Its points come from pieces on both sides of both legs, over most of the visible wall.
    assert ys.min() < -6.0 and ys.max() > 6.0
    assert abs(np.rad2deg(wall.normal_angle)) < 0.1 and wall.rms < 0.01
    # No post or leg point was taken into the wall.
    assert np.all(pre.points[wall.inliers, 0] > 12.9)


def test_merging_off_leaves_the_wall_in_pieces():
    _, found = _detect(_posts_before_a_wall(), 0, LandmarkConfig())
    assert len([ln for ln in found.lines if abs(ln.offset - 13.0) < 0.05]) > 1


def _matcher_yaws(cfg, scans=30):
    matcher = ScanMatcher(cfg, RIG, "horizontal")
    rng = np.random.default_rng(3)
    yaws = []
    for k in range(scans):
        scan = render_scan(_posts_before_a_wall(), H, static_pose(), t0=0.04 * k, rng=rng,
                           mixed_pixel_prob=0.5)
        res = matcher.process(scan, ScanPrior(scan.t, np.zeros(3), np.zeros(3), converged=True))
        if k and res.measurement is not None and 2 in res.measurement.angular_rows:
            yaws.append(res.measurement.z[2])
    return matcher, np.rad2deg(np.array(yaws))


def test_one_map_line_per_wall_and_a_steady_yaw():
    cfg = PipelineConfig().model_copy(update={"landmarks": MERGING})
    matcher, yaws = _matcher_yaws(cfg)
    lines = [lm for lm in matcher.map.landmarks if lm.kind is LandmarkKind.LINE]
    assert len(lines) == 1 and abs(lines[0].geometry[2] - 13.0) < 0.02
    assert len(yaws) >= 25
    # The pieces no longer take turns on several map lines: the yaw scatters only by the
    # noise of one fit over the whole wall (issue 11 measured 0.04° merged, 0.22° in pieces).
    assert np.std(yaws) < 0.02 and np.abs(yaws).max() < 0.06


def _line_set(rows, angle_sd_deg=0.5):
    """Map-line detections of 30 points each; a ~30-point piece's normal angle has σ ≈ 0.5°."""
    rows = np.array(rows, dtype=float)
    covariance = np.diag([np.deg2rad(angle_sd_deg) ** 2, 1e-6])
    n = rows.shape[0]
    from lru_core.landmarks.types import LineLandmark

    lines = tuple(
        LineLandmark(normal=r[:2], offset=float(r[2]), start=np.zeros(2), end=np.zeros(2),
                     covariance=covariance, rms=0.005, inliers=np.arange(30) + 30 * k)
        for k, r in enumerate(rows)
    )
    return LandmarkSet(lines=lines, arcs=(), labels=np.full(30 * n, -1),
                       kinds=np.ones(n, dtype=np.int64), geometry=rows)


def test_map_lines_that_are_one_wall_merge_over_their_points():
    # Two map pieces of x = 13 (angles 0 and 0.5°), 1 m apart along it; and a parallel wall.
    a = np.deg2rad(0.5)
    rows = [
        [1.0, 0.0, 13.0, 0.0, -1.0, -5.0, -1.0],
        [np.cos(a), np.sin(a), 13.0 * np.cos(a), np.sin(a), -np.cos(a), 0.0, 4.0],
        [1.0, 0.0, 14.0, 0.0, -1.0, -5.0, 5.0],
    ]
    m = LandmarkMap(AssociationConfig())
    m.initialise(_line_set(rows), np.zeros(2))
    assert len(m.landmarks) == 2
    merged = next(lm for lm in m.landmarks if abs(lm.geometry[2] - 13.0) < 0.1)
    g = merged.geometry
    assert g[5] < -4.9 and g[6] > 3.9  # the extent spans both pieces
    angle = np.rad2deg(np.arctan2(g[1], g[0]))
    assert abs(angle) < 0.5 and merged.points == 60 and merged.id == 0
    # Information adds: the merged line's angle is better known than either piece's.
    assert merged.covariance[0, 0] < np.deg2rad(0.5) ** 2 / 1.9


def test_pieces_far_along_a_wall_merge_although_their_offsets_differ():
    # Two pieces of x = 13 seen 20–30 m to the side, each tilted 0.1° by its own angle error:
    # measured from the origin their offsets differ by 9 cm (the lever), yet every end lies
    # within 2 mm of the joint line.
    rows = []
    for tilt, (y0, y1) in ((0.1, (20.0, 25.0)), (-0.1, (26.0, 30.0))):
        a = np.deg2rad(tilt)
        n = np.array([np.cos(a), np.sin(a)])
        mid = np.array([13.0, 0.5 * (y0 + y1)])
        d = float(n @ mid)
        t = np.array([n[1], -n[0]])
        s = sorted(float(t @ np.array([13.0, y])) for y in (y0, y1))
        rows.append([n[0], n[1], d, t[0], t[1], s[0], s[1]])
    assert abs(rows[0][2] - rows[1][2]) > 0.05
    m = LandmarkMap(AssociationConfig())
    m.initialise(_line_set(rows), np.zeros(2))
    assert len(m.landmarks) == 1
    g = m.landmarks[0].geometry
    assert abs(g[2] - 13.0) < 0.01 and g[6] - g[5] > 9.9


def test_two_well_measured_walls_meeting_at_a_small_angle_stay_two_map_lines():
    # The real LMS511 room: two dense walls meet at 1.4° with offsets 2 cm apart. Merged,
    # neither fits and the laser yaw is biased by ~0.1° (5σ).
    a = np.deg2rad(1.4)
    rows = [
        [1.0, 0.0, 1.0, 0.0, -1.0, -2.0, 0.0],
        [np.cos(a), np.sin(a), 1.02, np.sin(a), -np.cos(a), 0.0, 2.0],
    ]
    m = LandmarkMap(AssociationConfig())
    m.initialise(_line_set(rows, angle_sd_deg=0.05), np.zeros(2))
    assert len(m.landmarks) == 2
    # The same pair measured as coarsely as short pieces would be one line.
    m = LandmarkMap(AssociationConfig())
    m.initialise(_line_set(rows, angle_sd_deg=0.5), np.zeros(2))
    assert len(m.landmarks) == 1


@pytest.mark.parametrize("radius, x", [(0.12, 9.0), (0.5, 12.0), (1.0, 15.0), (4.0, 14.0)])
def test_arcs_of_any_radius_are_found_with_their_radius(radius, x):
    scene = Scene([Pillar(x, 0.5, radius), Wall(x + radius + 4.0, -12, x + radius + 4.0, 12)])
    for seed in range(3):
        _, found = _detect(scene, seed)
        arcs = [a for a in found.arcs if np.hypot(*(a.centre - [x, 0.5])) < 0.1]
        assert len(arcs) == 1, (seed, [(a.centre, a.radius) for a in found.arcs])
        assert abs(arcs[0].radius - radius) < max(0.02, 0.02 * radius)
        # No piece of the pillar was taken for a line.
        assert not [ln for ln in found.lines if abs(ln.offset - (x - radius)) < 0.3]


def test_a_box_corner_and_a_flat_face_are_not_pillars():
    # A box turned 40°: two faces (0.6 and 0.45 m) meet at the corner nearest the scanner.
    a, b = np.deg2rad(40), np.deg2rad(50)
    corner = np.array([9.0, 0.0])
    u, v = np.array([np.cos(a), np.sin(a)]), np.array([np.cos(b), -np.sin(b)])
    p1, p2 = corner + 0.6 * u, corner + 0.45 * v
    scene = Scene([Wall(*corner, *p1), Wall(*corner, *p2), Wall(13.0, -8, 13.0, 8)])
    for seed in range(4):
        _, found = _detect(scene, seed)
        assert not [a for a in found.arcs if np.hypot(*(a.centre - corner)) < 1.5], seed


def test_a_map_pillar_tracks_its_detected_radius_and_drops_if_it_is_unstable():
    cfg = AssociationConfig()
    m = LandmarkMap(cfg)
    rows = np.array([[10.0, 0.0, 0.50, 0, 0, 0, 0], [10.0, 4.0, 0.30, 0, 0, 0, 0],
                     [12.0, -3.0, 0.20, 0, 0, 0, 0]])
    from lru_core.landmarks.types import ArcLandmark
    from lru_core.association import Association

    def arcs(radii):
        g = rows.copy()
        g[:, 2] = radii
        a = tuple(ArcLandmark(centre=r[:2], radius=float(r[2]), covariance=np.eye(3) * 1e-6,
                              rms=0.005, chord=1.0, inliers=np.arange(10) + 10 * k)
                  for k, r in enumerate(g))
        return LandmarkSet(lines=(), arcs=a, labels=np.full(30, -1),
                           kinds=np.full(3, KIND_ARC, dtype=np.int64), geometry=g)

    m.initialise(arcs(rows[:, 2]), np.zeros(2))
    rng = np.random.default_rng(0)
    for k in range(cfg.promote_after_scans + 2):
        # Pillar 0 is seen 2 cm larger than it was made, 1 with 1 cm of radius noise; 2 swings
        # by ±8 cm (a corner).
        radii = rows[:, 2] + [0.52 - 0.50, *rng.normal(0, 0.01, 1), 0.08 * (-1) ** k]
        dets = arcs(radii)
        assoc = Association(tuple((i, i) for i in range(len(m.landmarks))), (), ())
        m.update(dets, assoc, np.zeros(2), 0.0, 0.04 * k, converged=True)
    assert len(m.landmarks) == 2
    pillar = m.landmarks[0]
    assert abs(pillar.radius_mean - 0.52) < 0.003  # the running mean, not the first
    # The matched circle stays the one fitted with its centre: the surface it was made from.
    assert pillar.geometry[2] == 0.50 and pillar.geometry[0] == 10.0
    assert m.landmarks[1].radius_sd < 0.02


def _monopile_behind_its_boat_landing(radius=2.41, face_x=9.0, y=1.65, tube_r=0.22):
    """A monopile with the two vertical tubes of its boat landing 0.7 m in front: the tubes'
    shadows cut the monopile's side into three pieces."""
    cx = face_x + radius
    tubes = [Pillar(face_x - 0.7, y + dy, tube_r) for dy in (-0.95, 0.95)]
    return Scene([Pillar(cx, y, radius), *tubes]), np.array([cx, y])


def _detect_noisy(scene, seed, cfg=LandmarkConfig(), noise=0.0115):
    scan = render_scan(scene, H, static_pose(), rng=np.random.default_rng(seed),
                       mixed_pixel_prob=0.5, noise_sigma=noise)
    pre = preprocess_scan(scan, H, PreprocessConfig(), "xy")
    return pre, detect_landmarks(pre.points, pre.beam_index, cfg, np.random.default_rng(seed),
                                 None, STEP)


def test_a_monopile_behind_its_boat_landing_is_one_arc_over_all_its_pieces():
    scene, centre = _monopile_behind_its_boat_landing()
    for seed in range(4):
        pre, found = _detect_noisy(scene, seed)
        big = [a for a in found.arcs if np.hypot(*(a.centre - centre)) < 0.1]
        assert len(big) == 1, (seed, [(a.centre, a.radius) for a in found.arcs])
        assert abs(big[0].radius - 2.41) < 0.03
        # Its inliers lie beyond both tubes' shadows: the run went on behind them.
        ys = pre.points[big[0].inliers, 1]
        assert ys.min() < 1.65 - 0.95 - 0.3 and ys.max() > 1.65 + 0.95 + 0.3
        # Both tubes are pillars of their own.
        assert len([a for a in found.arcs if a.radius < 0.5]) == 2


def test_without_bridging_the_pieces_between_the_tubes_are_no_pillar():
    scene, centre = _monopile_behind_its_boat_landing()
    cfg = LandmarkConfig()
    cfg = cfg.model_copy(update={"arc": cfg.arc.model_copy(update={"bridge_occlusions": False})})
    _, found = _detect_noisy(scene, 0, cfg)
    assert not [a for a in found.arcs if np.hypot(*(a.centre - centre)) < 0.3]


@pytest.mark.parametrize("radius, face_x", [(2.41, 9.0), (3.99, 8.8)])
def test_no_piece_of_a_monopile_side_is_taken_for_a_line(radius, face_x):
    # A 0.6–0.8 m piece of the side fits a 4–17 m circle at 11.5 mm of noise; only grown
    # along the side does the circle show the curvature that makes it no wall.
    scene, _ = _monopile_behind_its_boat_landing(radius, face_x, tube_r=0.12)
    for seed in range(6):
        _, found = _detect_noisy(scene, seed)
        assert not [ln for ln in found.lines if abs(ln.offset - face_x) < 1.0], seed


def test_a_wider_concentric_circle_is_not_the_map_pillar():
    # The scan plane cuts a transition piece (r 3.89) instead of its monopile (r 3.65) as the
    # vessel rolls: same centre, 0.24 m more radius, which would move the pose by as much.
    from lru_core.landmarks.types import ArcLandmark

    def arc_set(radius):
        rows = np.array([[11.7, 0.6, radius, 0, 0, 0, 0], [7.0, -0.6, 0.12, 0, 0, 0, 0],
                         [7.0, 1.8, 0.12, 0, 0, 0, 0]])
        arcs = tuple(ArcLandmark(centre=r[:2], radius=float(r[2]), covariance=np.eye(3) * 1e-6,
                                 rms=0.008, chord=1.0, inliers=np.arange(10) + 10 * k)
                     for k, r in enumerate(rows))
        return LandmarkSet(lines=(), arcs=arcs, labels=np.full(30, -1),
                           kinds=np.full(3, KIND_ARC, dtype=np.int64), geometry=rows)

    m = LandmarkMap(AssociationConfig())
    m.initialise(arc_set(3.65), np.zeros(2))
    same, _ = m.associate(arc_set(3.66), np.zeros(2))
    assert sorted(same.pairs) == [(0, 0), (1, 1), (2, 2)]
    wider, _ = m.associate(arc_set(3.89), np.zeros(2))
    assert sorted(wider.pairs) == [(1, 1), (2, 2)]


def _scan_in_a_box_from(scene, x_min_m, seed, noise):
    """The scene scanned once, its points kept from ``x_min_m`` forward (and the dropped
    echoes reported by beam)."""
    from lru_core.config.preprocess import BoundingBox

    pre_cfg = PreprocessConfig(box=BoundingBox(x_min_m=x_min_m, x_max_m=20.0,
                                               second_min_m=-15.0, second_max_m=15.0))
    scan = render_scan(scene, H, static_pose(), rng=np.random.default_rng(seed),
                       mixed_pixel_prob=0.5, noise_sigma=noise)
    return preprocess_scan(scan, H, pre_cfg, "xy")


def _arcs_around(pre, centre, within_m, seed, **kw):
    found = detect_landmarks(pre.points, pre.beam_index, LandmarkConfig(),
                             np.random.default_rng(seed), None, STEP, **kw)
    return [a for a in found.arcs if np.hypot(*(a.centre - centre)) < within_m]


def test_tubes_the_box_cut_away_still_hide_the_monopile_behind_them():
    # The box starts between the landing and the monopile: the tubes' echoes are dropped, and
    # the beams they return look like beams without an echo, unless detection is told where
    # the dropped echoes lie (PreprocessedScan.dropped_points).
    scene, centre = _monopile_behind_its_boat_landing()
    for seed in range(3):
        pre = _scan_in_a_box_from(scene, 8.7, seed, noise=0.0115)
        assert np.isfinite(pre.dropped_points[:, 0]).sum() >= 20  # the tubes, cut away
        assert np.all(np.isnan(pre.dropped_points[pre.beam_index]))  # kept beams: none

        def monopiles(**kw):
            return _arcs_around(pre, centre, 0.1, seed, **kw)

        whole = monopiles(dropped_points=pre.dropped_points)
        assert len(whole) == 1 and abs(whole[0].radius - 2.41) < 0.03, seed
        assert np.ptp(pre.points[whole[0].inliers, 1]) > 1.9 + 0.6
        assert not monopiles(), seed


def _monopile_with_a_tube_over_its_rim(tube_x=8.3, tube_y=3.0, tube_r=0.22):
    """A monopile (r 2.41 m, face 9 m ahead) whose upper rim, out to its silhouette, a landing
    tube in front hides: the last beam on the monopile meets the tube."""
    cx, y = 9.0 + 2.41, 1.65
    return Scene([Pillar(cx, y, 2.41), Pillar(tube_x, tube_y, tube_r)]), np.array([cx, y])


def test_a_monopile_whose_rim_a_tube_hides_is_a_pillar():
    # Without bridging, a beam beyond the arc's end that returns from something nearer made
    # it "a pillar partly hidden": a wind turbine whose landing tube covered one rim had no
    # monopile, and its yaw no landmark (population seed 2, wind turbine 8, sea 1).
    scene, centre = _monopile_with_a_tube_over_its_rim()
    bridging_off = LandmarkConfig().model_copy(
        update={"arc": LandmarkConfig().arc.model_copy(update={"bridge_occlusions": False})})
    for seed in range(3):
        _, found = _detect_noisy(scene, seed)
        big = [a for a in found.arcs if np.hypot(*(a.centre - centre)) < 0.1]
        assert len(big) == 1 and abs(big[0].radius - 2.41) < 0.03, seed
        _, found = _detect_noisy(scene, seed, bridging_off)
        assert not [a for a in found.arcs if np.hypot(*(a.centre - centre)) < 0.3], seed


def test_a_tube_the_box_cuts_is_one_arc_with_its_radius():
    # The vessel surges towards the landing and the box's near edge cuts the tubes' fronts
    # away: the dropped echoes lie on the tube and join its two flanks into one run.
    tube = np.array([6.75, 0.7])
    scene = Scene([Pillar(*tube, 0.28)])
    for seed in range(3):
        pre = _scan_in_a_box_from(scene, 6.53, seed, noise=0.0084)
        assert np.isfinite(pre.dropped_points[:, 0]).sum() >= 10  # the front, cut away

        def tubes(**kw):
            return _arcs_around(pre, tube, 0.05, seed, **kw)

        whole = tubes(dropped_points=pre.dropped_points)
        assert len(whole) == 1 and abs(whole[0].radius - 0.28) < 0.02, seed
        flanks = pre.points[whole[0].inliers, 1]
        assert flanks.min() < tube[1] - 0.2 and flanks.max() > tube[1] + 0.2
        assert not [a for a in tubes() if abs(a.radius - 0.28) < 0.02], seed
