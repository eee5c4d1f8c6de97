"""The per-scan front end: reference, measurements, observability, both scanners."""

from __future__ import annotations

import numpy as np
import pytest

from lru_core.config.pipeline import PipelineConfig
from lru_core.landmarks.cuts import VerticalSurfaces
from lru_core.landmarks.geometry import KIND_LINE
from lru_core.landmarks.types import LandmarkKind
from lru_core.scan_matching import ScanMatcher, ScanPrior
from lru_core.types import LaserScan, PoseAxis, default_rig
from tests.helpers.scan_scenes import (
    BeamY,
    Deck,
    Pillar,
    Scene,
    Wall,
    pillar_field_scene,
    render_scan,
    static_pose,
)

RIG = default_rig()
CFG = PipelineConfig()


def _run(scene, poses, priors, cfg=CFG, scanner="horizontal", seed=0):
    """Reference at the first pose, then one scan per later pose with its prior."""
    matcher = ScanMatcher(cfg, RIG, scanner)
    rng = np.random.default_rng(seed)
    out = []
    for k, ((pos, rpy), prior) in enumerate(zip(poses, priors)):
        scan = render_scan(scene, RIG.scanners[scanner], static_pose(pos, rpy), t0=0.04 * k,
                           scanner=scanner, rng=rng)
        out.append(matcher.process(scan, ScanPrior(scan.t, *prior, converged=True)))
    return matcher, out


def _moving_poses(n=15):
    rng = np.random.default_rng(11)
    poses = [((0.0, 0.0, 0.0), (0.03, -0.02, 0.0))]
    for k in range(1, n):
        poses.append(((0.02 * k, -0.015 * k, 0.3 * np.sin(k / 3)),
                      (np.deg2rad(5) * np.sin(k / 4), np.deg2rad(3) * np.cos(k / 5),
                       np.deg2rad(0.1 * k))))
    priors = []
    for pos, rpy in poses:
        err_p = rng.normal(0, 0.02, 3)
        err_yaw = rng.normal(0, np.deg2rad(0.2))
        priors.append((np.array(pos) + err_p, np.array(rpy) + [0, 0, err_yaw]))
    return poses, priors


def test_reference_then_accurate_horizontal_measurements_under_roll_pitch_heave():
    poses, priors = _moving_poses()
    _, results = _run(pillar_field_scene(), poses, priors)
    assert results[0].is_reference and results[0].status == "reference"
    np.testing.assert_allclose(results[0].measurement.z, 0.0, atol=1e-3)
    for (pos, rpy), res in zip(poses[1:], results[1:]):
        m = res.measurement
        assert res.status == "ok" and not res.is_reference
        assert m.H.shape == (3, 6) and m.angular_rows == (2,)
        assert m.H[0, PoseAxis.X] == 1 and m.H[1, PoseAxis.Y] == 1 and m.H[2, PoseAxis.YAW] == 1
        truth = np.array([pos[0], pos[1], rpy[2]])
        err = m.z - truth
        assert np.abs(err[:2]).max() < 6e-3, err
        assert abs(err[2]) < np.deg2rad(0.05)
        sd = np.sqrt(np.diag(m.R))
        assert np.all(np.abs(err) < 5 * sd + [1e-3, 1e-3, 1e-4])  # covariance is honest
        assert res.landmarks_used >= 4 and res.n_inliers > 100 and res.residual_m < 0.012
        # Stamped at the mean beam time of its landmark points, within the sweep.
        assert res.t < m.t < res.t + 0.022 and m.source == "horizontal"


def test_measurement_and_map_are_stamped_at_the_landmarks_mean_beam_time():
    """A body at rest, de-skewed with a prior velocity v: the map and every measurement
    describe the instant their landmark points were seen (mean beam time), at the prior moved
    there by v — what the filter's map anchor (cloned at ``map_t`` against ``map_prior_pose``)
    and its motion model expect; stamped at the first beam, v·τ̄ (≈ 1 cm here) would be an
    unmodelled error."""
    pose = ((0.1, -0.05, 0.0), (0.02, -0.01, 0.0))
    matcher = ScanMatcher(CFG, RIG, "horizontal")
    rng = np.random.default_rng(3)
    v = np.array([0.8, -1.2, 0.5])
    errors = []
    for k in range(4):
        scan = render_scan(pillar_field_scene(), RIG.scanners["horizontal"], static_pose(*pose),
                           t0=0.04 * k, scanner="horizontal", rng=rng)
        res = matcher.process(scan, ScanPrior(scan.t, np.array(pose[0]), np.array(pose[1]),
                                              velocity=v, converged=True,
                                              reference_from_prior=True))
        if k == 0:
            # The map describes the instant its landmarks were seen, at the prior moved there.
            assert res.map_t is not None and scan.t < res.map_t < scan.t + 0.022
            np.testing.assert_allclose(res.map_prior_pose[:2],
                                       np.array(pose[0][:2]) + v[:2] * (res.map_t - scan.t))
            # Its own measurement describes that instant too, so the filter applies it after
            # the map's anchor (at the same time), never before it as an absolute fix.
            assert res.measurement.t == res.map_t
            np.testing.assert_allclose(res.measurement.z[:2], res.map_prior_pose[:2], atol=2e-3)
            continue
        m = res.measurement
        dt = m.t - scan.t
        assert 0.003 < dt < 0.022
        errors.append(m.z[:2] - (np.array(pose[0][:2]) + v[:2] * dt))
    assert np.abs(errors).max() < 2e-3, errors


def test_one_wall_scene_reports_the_unobservable_direction():
    scene = Scene([Wall(10.0, -3.0, 10.0, 3.0)])
    poses = [((0, 0, 0), (0, 0, 0)), ((0.05, 0.2, 0), (0, 0, 0.004))]
    priors = [(np.zeros(3), np.zeros(3)), (np.array([0.07, 0.35, 0.0]), np.zeros(3))]
    _, (ref, res) = _run(scene, poses, priors)
    m = res.measurement
    # Only the wall-normal translation (x) and the wall's angle (yaw) are measured; the
    # along-wall translation (y) is dropped and reported, never filled in from the prior.
    assert np.all(np.abs(m.H[:, PoseAxis.Y]) < 1e-3)  # (the fitted wall is not exactly ⟂ x)
    assert res.dropped_directions.shape == (1, 6)
    assert abs(res.dropped_directions[0, PoseAxis.Y]) > 0.999
    translation_rows = [k for k in range(len(m.z)) if abs(m.H[k, PoseAxis.X]) > 0.5]
    assert len(translation_rows) == 1
    k = translation_rows[0]
    assert m.z[k] / m.H[k, PoseAxis.X] == pytest.approx(0.05, abs=0.004)
    assert m.H.shape == (2, 6) and m.R.shape == (2, 2)
    assert ref.dropped_directions.shape == (1, 6)


def test_single_pillar_drops_the_rotation_about_it():
    scene = Scene([Pillar(9.0, 0.5, 0.18)])
    poses = [((0, 0, 0), (0, 0, 0)), ((0.03, -0.02, 0), (0, 0, 0))]
    priors = [(np.zeros(3), np.zeros(3)), (np.array([0.04, -0.01, 0]), np.zeros(3))]
    _, (_, res) = _run(scene, poses, priors)
    m = res.measurement
    assert m.H.shape == (2, 6)
    # One pillar fixes where its centre is seen, t + φ·perp(c) = const: a rotation about the
    # pillar (δx, δy, δyaw) ∝ (c_y, −c_x, 1) is unobservable and reported as dropped.
    null = np.array([0.5, -9.0, 1.0])
    rows = m.H[:, [PoseAxis.X, PoseAxis.Y, PoseAxis.YAW]]
    assert np.abs(rows @ null).max() < 0.02 * np.abs(rows).max() * np.linalg.norm(null)
    scaled = np.array([0.5, -9.0, CFG.icp.observability_length_m])
    d = res.dropped_directions[0, [PoseAxis.X, PoseAxis.Y, PoseAxis.YAW]]
    assert abs(d @ scaled) / np.linalg.norm(scaled) > 0.99
    # The kept rows agree with the truth (x, y, yaw) = (0.03, −0.02, 0).
    err = rows @ [0.03, -0.02, 0.0] - m.z
    assert np.all(np.abs(err) < 4 * np.sqrt(np.diag(m.R)) + 1e-3), err


def test_vertical_scanner_measures_x_z_and_pitch_with_the_right_sign():
    # Structures along L's y: a deck below, a beam along y above, a wall in front.
    scene = Scene([Deck(-2.5, 6.0, 14.0), BeamY(9.0, 1.5, 0.18), Wall(12.0, -30, 12.0, 30)])
    poses = [((0, 0, 0), (0.02, np.deg2rad(1.0), 0))]
    for k in range(1, 6):
        poses.append(((0.03 * k, 0.01 * k, -0.05 * k), (0.02, np.deg2rad(1.0 + 0.5 * k), 0)))
    priors = [(np.array(p), np.array(a) - [0, np.deg2rad(0.3), 0]) for p, a in poses]
    priors[0] = (np.zeros(3), np.array(poses[0][1]))
    # The wall is square to x, so its cut is exact: use it as any landmark.
    cfg = PipelineConfig.model_validate({"icp": {"xz_vertical_lines": "full"}})
    _, results = _run(scene, poses, priors, cfg=cfg, scanner="vertical")
    assert results[0].is_reference and results[0].projection == "xz"
    for (pos, rpy), res in zip(poses[1:], results[1:]):
        m = res.measurement
        assert m.H[0, PoseAxis.X] == 1 and m.H[1, PoseAxis.Z] == 1 and m.H[2, PoseAxis.PITCH] == 1
        np.testing.assert_allclose(m.z[:2], [pos[0], pos[2]], atol=6e-3)
        # The prior's pitch was 0.3° low; the measurement gives the truth back.
        assert m.z[2] == pytest.approx(rpy[1], abs=np.deg2rad(0.03))
        kinds = {lm.kind for lm in res.landmarks}
        assert LandmarkKind.LINE in kinds


def test_thesis_mode_point_to_point_against_reference_inliers():
    cfg = CFG.model_copy(update={"icp": CFG.icp.model_copy(update={"matching": "thesis"})})
    poses, priors = _moving_poses(6)
    _, results = _run(pillar_field_scene(), poses, priors, cfg=cfg)
    for (pos, rpy), res in zip(poses[1:], results[1:]):
        assert res.measurement is not None and res.landmarks_used == 0
        assert np.abs(res.measurement.z[:1] - pos[0]).max() < 0.03


def test_no_landmarks_no_reference_no_measurement():
    matcher = ScanMatcher(CFG, RIG, "horizontal")
    empty = LaserScan(0.0, "horizontal", np.deg2rad(-95), np.deg2rad(1 / 6), 25.0,
                      np.zeros(1141, np.float32))
    res = matcher.process(empty, ScanPrior(0.0, np.zeros(3), np.zeros(3)))
    assert res.measurement is None and res.status == "no_reference" and not res.is_reference
    assert not matcher.has_reference
    scan = render_scan(pillar_field_scene(), RIG.scanners["horizontal"], static_pose(), t0=0.04)
    prior = ScanPrior(0.04, np.array([0.3, 0.1, 0.2]), np.array([0.01, 0, 0.2]))
    res = matcher.process(scan, prior)
    # The reference pose is (0, 0, 0, roll, pitch, 0) whatever the prior's position and yaw.
    assert res.is_reference and matcher.reference_t == 0.04
    np.testing.assert_allclose(res.measurement.z, 0.0, atol=1e-3)
    with pytest.raises(ValueError):
        matcher.process(LaserScan(0.0, "vertical", 0.0, 0.01, 25.0, np.ones(10, np.float32)),
                        ScanPrior(0.0, np.zeros(3), np.zeros(3)))


def test_processing_is_deterministic():
    poses, priors = _moving_poses(4)
    _, a = _run(pillar_field_scene(), poses, priors, seed=3)
    _, b = _run(pillar_field_scene(), poses, priors, seed=3)
    for x, y in zip(a, b):
        np.testing.assert_array_equal(x.measurement.z, y.measurement.z)
        np.testing.assert_array_equal(x.measurement.R, y.measurement.R)


def test_landmark_views_in_level_frame_and_body():
    poses = [((0, 0, 0), (0, 0, 0)), ((0.1, 0.0, 0), (0, 0, 0))]
    priors = [(np.zeros(3), np.zeros(3)), (np.array([0.1, 0, 0]), np.zeros(3))]
    _, (_, res) = _run(Scene([Pillar(9.0, 0.5, 0.18), Wall(12, -5, 12, 5)]), poses, priors)
    arcs = [v for v in res.landmarks if v.kind is LandmarkKind.ARC]
    assert len(arcs) == 1 and arcs[0].map_id >= 0
    np.testing.assert_allclose(arcs[0].geometry_level[:2], [9.0, 0.5], atol=0.03)
    np.testing.assert_allclose(arcs[0].points_body[0], [8.9, 0.5, 0.0], atol=0.03)
    assert res.timings.total > 0 and res.timings.landmarks > 0


def test_reference_from_prior_places_the_map_at_the_prior_pose():
    matcher = ScanMatcher(CFG, RIG, "horizontal")
    pos, rpy = np.array([0.4, -0.2, 0.1]), np.array([0.01, 0.02, 0.03])
    scan = render_scan(pillar_field_scene(), RIG.scanners["horizontal"], static_pose(pos, rpy))
    res = matcher.process(scan, ScanPrior(0.0, pos, rpy, reference_from_prior=True))
    assert res.is_reference
    np.testing.assert_allclose(res.measurement.z, [0.4, -0.2, 0.03], atol=1e-3)
    arcs = [lm.geometry[:2] for lm in matcher.map.landmarks if lm.kind is LandmarkKind.ARC]
    truth = np.array([[8.0, -2.5], [9.5, 1.0], [11.0, 3.5], [10.0, -5.5]])
    assert all(np.hypot(*(truth - c).T).min() < 0.03 for c in arcs)


def test_dynamic_box_keeps_tracking_the_target():
    dynamic = CFG.preprocess.model_copy(update={"dynamic_box": True})
    cfg = CFG.model_copy(update={"preprocess": dynamic})
    poses, priors = _moving_poses(8)
    _, results = _run(pillar_field_scene(), poses, priors, cfg=cfg)
    for (pos, rpy), res in zip(poses[1:], results[1:]):
        assert np.abs(res.measurement.z[:2] - pos[:2]).max() < 6e-3


def test_shift_reference_moves_the_datum():
    poses = [((0, 0, 0), (0, 0, 0)), ((0.05, -0.03, 0), (0, 0, 0))]
    priors = [(np.zeros(3), np.zeros(3)), (np.array([0.05, -0.03, 0]), np.zeros(3))]
    matcher, (_, before) = _run(pillar_field_scene(), poses, priors)
    matcher.shift_reference([0.02, -0.01])
    scan = render_scan(pillar_field_scene(), RIG.scanners["horizontal"],
                       static_pose(poses[1][0]), t0=0.08, rng=np.random.default_rng(9))
    after = matcher.process(scan, ScanPrior(0.08, np.array([0.07, -0.04, 0]), np.zeros(3)))
    np.testing.assert_allclose(after.measurement.z[:2] - before.measurement.z[:2], [0.02, -0.01],
                               atol=4e-3)


@pytest.mark.parametrize("mode", ["ignore", "full"])
def test_vertical_scanner_and_a_wall_not_square_to_x_under_roll(mode):
    """The vertical plane cuts a wall 10° off square to x; rolled 5°, the cut tilts by
    tan 10°·tan 5° ≈ 0.9°, a false pitch if used (mode "full"); ignored (default), the pitch
    comes from the structures along y."""
    scene = Scene([BeamY(9.0, 1.5, 0.18), BeamY(10.0, -1.0, 0.18), BeamY(8.0, 4.0, 0.18),
                   BeamY(11.0, -3.5, 0.18), Wall(12.0 - 5.3, -30, 12.0 + 5.3, 30)])
    poses = [((0, 0, 0), (0.0, 0.0, 0))]
    for k in range(1, 6):
        poses.append(((0.0, 0.0, 0.0), (np.deg2rad(k), np.deg2rad(0.5), 0)))
    priors = [(np.array(p), np.array(a)) for p, a in poses]
    cfg = PipelineConfig.model_validate({"icp": {"xz_vertical_lines": mode}})
    _, results = _run(scene, poses, priors, cfg=cfg, scanner="vertical")
    truth = np.array([0, 0, 0, 0, np.deg2rad(0.5), 0.0])
    if mode == "ignore":
        for r in results[1:]:
            m = r.measurement
            err = m.z - m.H @ truth
            assert np.all(np.abs(err) < 4 * np.sqrt(np.diag(m.R))), err
    else:
        pitch_err = [abs(r.measurement.z[-1] - truth[4]) for r in results[4:]]
        assert min(pitch_err) > np.deg2rad(0.2), np.rad2deg(pitch_err)


def test_vertical_scanner_corrects_that_cut_for_the_roll_with_the_horizontal_map():
    """The same cut with ``xz_vertical_lines = "derolled"``: the horizontal map's line of the
    wall (given as the prior's surfaces) says how its x changes sideways, the cut's points
    are moved back where the unrolled plane would have met it, and the wall's direction then
    measures the pitch too."""
    scene = Scene([BeamY(9.0, 1.5, 0.18), BeamY(10.0, -1.0, 0.18), BeamY(8.0, 4.0, 0.18),
                   BeamY(11.0, -3.5, 0.18), Wall(12.0 - 5.3, -30, 12.0 + 5.3, 30)])
    n = np.array([60.0, -10.6]) / np.hypot(60.0, 10.6)
    wall_xy = np.array([[n[0], n[1], float(n @ [12.0, 0.0]), n[1], -n[0], -40.0, 40.0]])
    surfaces = VerticalSurfaces(np.array([KIND_LINE]), wall_xy)
    cfg = PipelineConfig.model_validate({"icp": {"xz_vertical_lines": "derolled"}})
    matcher = ScanMatcher(cfg, RIG, "vertical")
    rng = np.random.default_rng(0)
    pitch = np.deg2rad(0.5)
    results = []
    for k in range(6):
        rpy = np.array([np.deg2rad(k), pitch if k else 0.0, 0.0])
        scan = render_scan(scene, RIG.scanners["vertical"], static_pose((0, 0, 0), rpy),
                           t0=0.04 * k, scanner="vertical", rng=rng)
        prior = ScanPrior(scan.t, np.zeros(3), rpy, converged=True, surfaces=surfaces)
        results.append(matcher.process(scan, prior))
    wall_lines = [i for i, lm in enumerate(results[0].detections.lines)
                  if abs(lm.normal[0]) > abs(lm.normal[1])]
    assert wall_lines and all(results[0].detections.is_derolled(i) for i in wall_lines)
    assert any(lm.derolled for lm in matcher.map.landmarks)
    for r in results[3:]:
        m = r.measurement
        assert r.detections.derolled.any()
        # Rolled 3–5°, the uncorrected cut would read 0.5–0.9° of false pitch.
        assert abs(m.z[-1] - pitch) < np.deg2rad(0.05), np.rad2deg(m.z[-1] - pitch)
        assert abs(m.z[-1] - pitch) < 4 * np.sqrt(m.R[-1, -1])


def test_a_reference_scan_with_nothing_to_fit_still_anchors_its_map():
    """An x–z scan of a wall square to x only: its one line is near-vertical, which the fit
    leaves out, so the scan measures nothing. It still made the map, and says so (the
    pipeline anchors the map at ``map_t``); otherwise every later fit against that map would
    be taken as absolute, its reference's error untracked."""
    scene = Scene([Wall(10.0, -30.0, 10.0, 30.0)])
    poses = [((0, 0, 0), (0.0, 0.01, 0.0))] * 2
    priors = [(np.zeros(3), np.array([0.0, 0.01, 0.0]))] * 2
    matcher, results = _run(scene, poses, priors, scanner="vertical")
    first = results[0]
    assert first.measurement is None and first.status != "reference"
    assert first.is_reference and first.map_t is not None and first.map_prior_pose is not None
    assert matcher.map.landmarks and not results[1].is_reference


@pytest.mark.parametrize("scene_name", ["pillar_field", "one_wall"])
def test_measurement_reports_its_systematic_part_within_its_covariance(scene_name):
    # R_systematic is the per-landmark range-bias part of R plus the configured systematic
    # floor: positive semi-definite and never more than R (the rest is white noise), for full
    # and for reduced (one-wall) measurements alike.
    scene = pillar_field_scene() if scene_name == "pillar_field" else Scene(
        [Wall(10.0, -3.0, 10.0, 3.0)]
    )
    poses = [((0, 0, 0), (0, 0, 0)), ((0.05, 0.02, 0), (0, 0, 0.004))]
    priors = [(np.zeros(3), np.zeros(3)), (np.array([0.06, 0.03, 0.0]), np.zeros(3))]
    _, (_, res) = _run(scene, poses, priors)
    m = res.measurement
    assert m.R_systematic is not None and m.R_systematic.shape == m.R.shape
    assert np.linalg.eigvalsh(m.R_systematic).min() > -1e-12
    assert np.linalg.eigvalsh(m.R - m.R_systematic).min() > -1e-9 * np.abs(m.R).max()
    # With per-landmark biases of σ = 1 cm, the systematic part is most of a scan's error.
    assert np.trace(m.R_systematic) > 0.5 * np.trace(m.R)
    no_bias = PipelineConfig.model_validate(
        {"icp": {"landmark_bias_sigma_m": 0.0, "systematic_sigma_m": 0.0,
                 "systematic_sigma_deg": 0.0}}
    )
    _, (_, plain) = _run(scene, poses, priors, cfg=no_bias)
    np.testing.assert_allclose(plain.measurement.R_systematic, 0.0, atol=1e-15)


def test_vertical_scanner_takes_heave_from_a_short_slab_underside():
    # A jacket face seen edge-on: a tall wall in front (a near-vertical line, which the fit
    # ignores) and, above, the underside of a slab 0.75 m deep seen steeply from below. At
    # 17° the beams land ~10 cm apart on it: 6–7 points, too few for line.min_inliers (20).
    scene = Scene([Wall(11.0, -30, 11.0, 30), Deck(3.15, 10.25, 11.0)])
    heaves = [0.0, 0.04, -0.03, 0.06, 0.02, -0.05]
    poses = [((0.0, 0.0, z), (0.0, 0.0, 0.0)) for z in heaves]
    priors = [(np.array([0.0, 0.0, z + 0.01]), np.zeros(3)) for z in heaves]
    priors[0] = (np.zeros(3), np.zeros(3))
    _, results = _run(scene, poses, priors, scanner="vertical")
    assert results[0].projection == "xz"
    for (pos, rpy), res in zip(poses[1:], results[1:]):
        m = res.measurement
        assert m is not None, res.status
        # So short a line gives its offset, not its angle: one row, heave plus the pitch
        # times the lever to the slab (the filter has the pitch from gravity).
        assert m.H.shape[0] == 1 and abs(m.H[0, PoseAxis.Z]) > 0.5
        truth = np.array([*pos, *rpy])
        assert float(m.H[0] @ truth) == pytest.approx(float(m.z[0]),
                                                      abs=3 * np.sqrt(m.R[0, 0]) + 2e-3)
        assert np.sqrt(m.R[0, 0]) / abs(m.H[0, PoseAxis.Z]) < 0.02
    # With the horizontal scanner's line settings in x–z the underside is no landmark and
    # nothing in the scan measures heave.
    strict = PipelineConfig.model_validate(
        {"landmarks": {"xz_line": {"min_inliers": None, "max_count": None}}})
    _, results = _run(scene, poses, priors, cfg=strict, scanner="vertical")
    for res in results[1:]:
        assert res.measurement is None or not np.any(np.abs(res.measurement.H[:, PoseAxis.Z]) > 0.1)


def test_only_the_x_z_plane_takes_the_x_z_line_settings():
    cfg = PipelineConfig().landmarks
    assert cfg.for_plane("xy") is cfg
    xz = cfg.for_plane("xz")
    assert xz.line.min_inliers == cfg.xz_line.min_inliers != cfg.line.min_inliers
    assert xz.line.max_count == cfg.xz_line.max_count
    assert xz.line.inlier_distance_m == cfg.line.inlier_distance_m
    unset = PipelineConfig.model_validate(
        {"landmarks": {"xz_line": {"min_inliers": None, "max_count": None}}}).landmarks
    assert unset.for_plane("xz") is unset
    with pytest.raises(ValueError, match="xz_line.min_inliers"):
        PipelineConfig.model_validate({"landmarks": {"xz_line": {"min_inliers": 1}}})
