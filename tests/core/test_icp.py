"""ICP (thesis 4.4.1) and the point-to-landmark fit: known transforms, robustness,
and information matrices that show unconstrained directions."""

from __future__ import annotations

import numpy as np
import pytest

from lru_core.config.icp import IcpConfig
from lru_core.config.landmarks import LandmarkConfig
from lru_core.config.preprocess import PreprocessConfig
from lru_core.icp import IcpError, align, align_to_landmarks, rigid_fit_svd
from lru_core.landmarks import detect_landmarks
from lru_core.landmarks.geometry import KIND_ARC, KIND_LINE
from lru_core.preprocess import preprocess_scan
from lru_core.projection import rot2
from lru_core.types import default_rig
from tests.helpers.scan_scenes import Pillar, Scene, Wall, render_scan, static_pose

H = default_rig().scanners["horizontal"]
FAR = IcpConfig(max_correspondence_m=5.0, robust_loss="none")


def _pillar_and_wall(noise=0.0, seed=0):
    scene = Scene([Pillar(10.0, 0.0, 0.18), Wall(11.0, -3.0, 11.0, 3.0)])
    scan = render_scan(scene, H, static_pose(), noise_sigma=noise, quantisation=0.0,
                       rng=np.random.default_rng(seed))
    return preprocess_scan(scan, H, PreprocessConfig(), "xy")


def _pillars(seed=0):
    scene = Scene([Pillar(8.0, -2.0, 0.18), Pillar(10.0, 0.5, 0.18), Pillar(9.0, 3.0, 0.2)])
    scan = render_scan(scene, H, static_pose(), noise_sigma=0.0, quantisation=0.0,
                       rng=np.random.default_rng(seed))
    return preprocess_scan(scan, H, PreprocessConfig(), "xy")


def _fig_4_15_transform(points):
    """Rotate 10° counter-clockwise about the centroid and move +0.5 m in x and y."""
    c = points.mean(axis=0)
    moved = (points - c) @ rot2(np.deg2rad(10)).T + c + [0.5, 0.5]
    # The transform that maps the moved scan back onto the reference:
    phi = -np.deg2rad(10)
    t = c - rot2(phi) @ (c + [0.5, 0.5])
    return moved, phi, t


def test_svd_rigid_fit_recovers_a_transform_and_never_reflects():
    rng = np.random.default_rng(0)
    p = rng.normal(size=(30, 2))
    rot = rot2(0.7)
    q = p @ rot.T + [1.0, -2.0]
    r, t = rigid_fit_svd(p, q, None)
    np.testing.assert_allclose(r, rot, atol=1e-12)
    np.testing.assert_allclose(t, [1.0, -2.0], atol=1e-12)
    # A mirrored target: the best proper rotation, det = +1 (eq. 4.16's correction).
    r, _ = rigid_fit_svd(p, p * [1.0, -1.0], rng.uniform(0.5, 1.0, 30))
    assert np.linalg.det(r) == pytest.approx(1.0)


@pytest.mark.parametrize(
    "method, scene, phi_deg, t, tol",
    [
        ("point_to_point", _pillars, 1.0, (0.05, -0.04), 1e-6),
        ("point_to_line", _pillars, 1.0, (0.05, -0.04), 1e-6),
        ("point_to_line", _pillar_and_wall, 1.5, (0.08, -0.05), 1e-3),
    ],
)
def test_icp_recovers_a_small_known_transform(method, scene, phi_deg, t, tol):
    ref = scene().points
    phi, t = np.deg2rad(phi_deg), np.array(t)
    scan = (ref - t) @ rot2(phi)  # so that rot2(phi) @ scan + t == ref
    res = align(scan, ref, None, FAR, method=method)
    assert res.converged
    assert res.angle == pytest.approx(phi, abs=tol / 5)  # tol over a ~10 m lever, ×2
    np.testing.assert_allclose(res.translation, t, atol=tol)


def test_thesis_fig_4_15_point_to_line():
    ref = _pillar_and_wall().points
    scan, phi, t = _fig_4_15_transform(ref)
    res = align(scan, ref, None, FAR, method="point_to_line")
    assert res.converged and res.iterations < 20
    assert res.angle == pytest.approx(phi, abs=1e-6)
    np.testing.assert_allclose(res.translation, t, atol=1e-5)
    assert res.rmse < 1e-4


def test_thesis_fig_4_15_point_to_landmark():
    # The reference's landmarks are the target; the moved scan's landmark inliers the source.
    pre = _pillar_and_wall(noise=0.007, seed=3)
    found = detect_landmarks(pre.points, pre.beam_index, LandmarkConfig(), np.random.default_rng(0))
    assert len(found.arcs) == 1 and found.lines
    sel = found.labels >= 0
    scan, phi, t = _fig_4_15_transform(pre.points)
    cfg = IcpConfig(max_correspondence_m=5.0)
    res = align_to_landmarks(scan[sel], found.labels[sel], found.kinds, found.geometry, None, cfg)
    assert res.converged
    # Not exact: the landmarks are unweighted fits, the alignment uses Huber weights.
    assert res.angle == pytest.approx(phi, abs=1e-4)
    np.testing.assert_allclose(res.translation, t, atol=1e-3)
    assert res.landmarks_used == len(found.all)


def test_thesis_fig_4_15_point_to_point_gets_close():
    # Plain point-to-point ICP from no prior: the rotation is found, but along a regularly
    # sampled wall the nearest-neighbour pairs lock one sample apart, so the translation along
    # the wall stays off (why the point-to-landmark fit is the default).
    ref = _pillar_and_wall().points
    scan, phi, t = _fig_4_15_transform(ref)
    res = align(scan, ref, None, FAR, method="point_to_point")
    assert res.angle == pytest.approx(phi, abs=np.deg2rad(1.5))
    assert abs(res.translation[0] - t[0]) < 0.05  # across the wall: found
    assert np.hypot(*(res.translation - t)) < 0.3


def test_landmark_fit_with_known_geometry_and_robust_weights():
    rng = np.random.default_rng(5)
    a = np.linspace(np.pi / 2, 3 * np.pi / 2, 14)
    circle = np.column_stack([9.0 + 0.18 * np.cos(a), 1.0 + 0.18 * np.sin(a)])
    wall = np.column_stack([np.full(80, 12.0), np.linspace(-2, 2, 80)])
    side = np.column_stack([np.linspace(8, 11, 60), np.full(60, -3.0)])
    target = np.concatenate([circle, wall, side])
    labels = np.repeat([0, 1, 2], [14, 80, 60])
    kinds = np.array([KIND_ARC, KIND_LINE, KIND_LINE])
    geom = np.array(
        [
            [9.0, 1.0, 0.18, 0, 0, 0, 0],
            [1.0, 0.0, 12.0, 0.0, -1.0, -2.0, 2.0],
            [0.0, -1.0, 3.0, -1.0, 0.0, -11.0, -8.0],
        ]
    )
    phi, t = np.deg2rad(0.8), np.array([0.12, -0.07])
    src = (target - t) @ rot2(phi) + rng.normal(0, 0.005, target.shape)
    outliers = rng.choice(len(src), 15, replace=False)
    src[outliers] += rng.normal(0, 0.2, (15, 2))  # 10 % gross errors
    res = align_to_landmarks(src, labels, kinds, geom, None, IcpConfig())
    assert res.angle == pytest.approx(phi, abs=np.deg2rad(0.02))
    np.testing.assert_allclose(res.translation, t, atol=3e-3)
    assert res.landmarks_used == 3 and res.n_inliers < len(src)
    # Covariance is the inverse of the information and is positive definite.
    np.testing.assert_allclose(res.covariance @ res.information, np.eye(3), atol=1e-6)
    assert np.all(np.linalg.eigvalsh(res.covariance) > 0)


def test_one_wall_information_has_the_along_wall_null_direction():
    wall = np.column_stack([np.full(60, 10.0), np.linspace(-1.5, 1.5, 60)])
    geom = np.array([[1.0, 0.0, 10.0, 0.0, -1.0, -1.5, 1.5]])
    res = align_to_landmarks(wall + [0.05, 0.3], np.zeros(60, int), np.array([KIND_LINE]), geom,
                             None, IcpConfig())
    # The normal offset is corrected, the along-wall offset (0.3 m) is left alone: not invented.
    assert res.translation[0] == pytest.approx(-0.05, abs=1e-9)
    assert res.translation[1] == pytest.approx(0.0, abs=1e-12)
    lam, vec = np.linalg.eigh(res.information)
    assert lam[0] < 1e-6 * lam[-1]
    assert abs(vec[1, 0]) > 0.99  # the null direction is y (along the wall)
    # Point-to-point ICP against wall points shows the same null direction via normals.
    res_pp = align(wall + [0.05, 0.0], wall, None, FAR)
    lam, vec = np.linalg.eigh(res_pp.information)
    assert lam[0] < 1e-6 * lam[-1] and abs(vec[1, 0]) > 0.99


def test_bad_shapes_are_typed_errors():
    with pytest.raises(IcpError):
        align(np.zeros((5, 3)), np.zeros((5, 2)))
    with pytest.raises(IcpError):
        align(np.zeros((2, 2)), np.zeros((5, 2)))
    with pytest.raises(IcpError):
        align_to_landmarks(np.zeros((5, 2)), np.zeros(4, int), np.zeros(1, int), np.zeros((1, 7)))


def _pillar_front(centre, radius, n=24):
    """Points on the half of a pillar that faces a scanner at the origin."""
    towards = np.arctan2(-centre[1], -centre[0])
    a = towards + np.linspace(-np.pi / 3, np.pi / 3, n)
    return np.column_stack([centre[0] + radius * np.cos(a), centre[1] + radius * np.sin(a)])


def _four_legs():
    """Four legs 10–11 m away within ±20° (a jacket seen from the stern)."""
    centres = np.array([[10.0, -3.5], [10.5, -1.2], [10.5, 1.2], [10.0, 3.5]])
    pts = np.concatenate([_pillar_front(c, 0.5) for c in centres])
    labels = np.repeat(np.arange(4), 24)
    geom = np.array([[c[0], c[1], 0.5, 0, 0, 0, 0] for c in centres])
    return centres, pts, labels, np.full(4, KIND_ARC), geom


def test_landmark_range_biases_correlate_over_their_distance_as_the_scanner_sees_them():
    centres, pts, labels, kinds, geom = _four_legs()

    def bias_cov(correlation_m):
        cfg = IcpConfig(landmark_bias_correlation_m=correlation_m)
        return align_to_landmarks(pts, labels, kinds, geom, None, cfg).bias_covariance

    independent, default, shared = bias_cov(0.0), bias_cov(1.5), bias_cov(1e6)
    sigma = IcpConfig().landmark_bias_sigma_m
    # One bias shared by all four legs moves every centre along its ray (mostly x): the fit's
    # x is off by about that bias, not by bias/√4, and a shared bias hardly turns the scan.
    assert np.sqrt(shared[0, 0]) > 0.9 * sigma
    assert np.sqrt(independent[0, 0]) < 0.6 * sigma
    assert shared[2, 2] < 0.2 * independent[2, 2]
    # The default lies between: these legs are 1–2.6 m apart as the scanner sees them.
    assert independent[0, 0] < default[0, 0] < shared[0, 0]

    # Monte Carlo: per-landmark biases drawn with exactly that correlation, applied along the
    # beams of noise-free points, scatter the fit as its bias covariance says.
    cfg = IcpConfig()
    r = np.linalg.norm(centres, axis=1)
    bearing = np.arctan2(centres[:, 1], centres[:, 0])
    dist = np.hypot(r[:, None] - r[None, :],
                    cfg.observability_length_m * (bearing[:, None] - bearing[None, :]))
    chol = np.linalg.cholesky(sigma**2 * np.exp(-dist / cfg.landmark_bias_correlation_m))
    rng = np.random.default_rng(11)
    fits = []
    for _ in range(300):
        b = chol @ rng.standard_normal(4)
        rays = pts / np.linalg.norm(pts, axis=1, keepdims=True)
        moved = pts + b[labels, None] * rays
        res = align_to_landmarks(moved, labels, kinds, geom, None, cfg)
        fits.append([*res.translation, res.angle])
    empirical = np.cov(np.array(fits).T)
    predicted = align_to_landmarks(pts, labels, kinds, geom, None, cfg).bias_covariance
    for axis in range(3):
        ratio = np.sqrt(empirical[axis, axis] / predicted[axis, axis])
        assert 0.8 < ratio < 1.25, (axis, ratio)


def test_a_short_map_line_s_own_angle_uncertainty_is_in_the_fit_covariance():
    # A slab underside seen steeply: 7 points on 0.75 m, 3 m up at 10–11 m. The map line
    # was made from one such detection, so its angle is off by about that detection's σ;
    # each later fit against it reads that error as a rotation (pitch in x–z).
    x = np.linspace(10.25, 11.0, 7)
    pts = np.column_stack([x, np.full(7, 3.15)])
    labels = np.zeros(7, dtype=np.int64)
    kinds = np.array([KIND_LINE])
    geom = np.array([[0.0, 1.0, 3.15, 1.0, 0.0, 10.25, 11.0]])  # normal (0, 1), tangent (1, 0)
    cfg = IcpConfig()
    # The detection's covariance of (normal angle, offset from the origin), as the line fit
    # gives it: the offset's error is mostly the angle's times the lever to the centroid.
    var_a, centroid = np.deg2rad(0.5) ** 2, x.mean()
    lever = -centroid  # dd/dα = (dn/dα)·c = −t·c
    cov_map = np.array([[var_a, lever * var_a], [lever * var_a, 0.004**2 / 7 + lever**2 * var_a]])
    shape = np.array([[cov_map[0, 0], cov_map[1, 1], cov_map[0, 1]]])
    exact = align_to_landmarks(pts, labels, kinds, geom, None, cfg)
    with_map = align_to_landmarks(pts, labels, kinds, geom, None, cfg, shape_covariance=shape)
    assert np.all(np.diag(with_map.covariance) >= np.diag(exact.covariance) - 1e-15)
    # Monte Carlo: map lines drawn with that uncertainty scatter the fit as its added
    # covariance says.
    rng = np.random.default_rng(4)
    fits = []
    for da, dd in rng.multivariate_normal(np.zeros(2), cov_map, size=300):
        n = np.array([-np.sin(da), np.cos(da)])  # the normal angle π/2 + δα
        g = np.array([[n[0], n[1], 3.15 + dd, n[1], -n[0], 10.25, 11.0]])
        res = align_to_landmarks(pts, labels, kinds, g, None, cfg)
        fits.append([*res.translation, res.angle])
    fits = np.array(fits)
    added = with_map.bias_covariance - exact.bias_covariance
    # One short line pins its offset at the points (y + x̄·φ) far better than the angle.
    for v in (np.array([0.0, 1.0, centroid]), np.array([0.0, 0.0, 1.0])):
        ratio = np.std(fits @ v) / np.sqrt(float(v @ added @ v))
        assert 0.8 < ratio < 1.25, (v, ratio)
    with pytest.raises(IcpError):
        align_to_landmarks(pts, labels, kinds, geom, None, cfg, shape_covariance=np.zeros(3))


def _line_row(normal, offset, along_min, along_max):
    n = np.asarray(normal, dtype=float) / np.linalg.norm(normal)
    return np.array([n[0], n[1], offset, n[1], -n[0], along_min, along_max])


def test_a_range_bias_that_varies_along_a_wall_turns_it_and_the_slope_term_says_so():
    # A 9 m wall 14 m ahead and a 4 m side wall, the scanner's systematic error smooth over
    # (range, bearing × observability_length_m) with the configured correlation: within the
    # 9 m wall it varies, and the fit's heading follows its slope along the wall. One shared
    # bias per landmark does not turn a line; the slope term's angle σ matches the scatter.
    cfg = IcpConfig()
    s = np.linspace(-4.5, 4.5, 120)
    front = np.column_stack([np.full_like(s, 14.0), s])
    side = np.column_stack([10.0 + np.linspace(0.0, 4.0, 50), np.full(50, 6.0)])
    pts = np.vstack([front, side])
    labels = np.repeat([0, 1], [120, 50])
    kinds = np.full(2, KIND_LINE)
    geom = np.stack([_line_row([1, 0], 14.0, -4.5, 4.5), _line_row([0, 1], 6.0, -14.0, -10.0)])
    r = np.linalg.norm(pts, axis=1)
    bearing = np.arctan2(pts[:, 1], pts[:, 0])
    dist = np.hypot(r[:, None] - r[None, :],
                    cfg.observability_length_m * (bearing[:, None] - bearing[None, :]))
    sigma = cfg.landmark_bias_sigma_m
    chol = np.linalg.cholesky(sigma**2 * np.exp(-dist / cfg.landmark_bias_correlation_m)
                              + 1e-12 * np.eye(len(pts)))
    rays = pts / r[:, None]
    rng = np.random.default_rng(5)
    angles = []
    for _ in range(300):
        moved = pts + (chol @ rng.standard_normal(len(pts)))[:, None] * rays
        angles.append(align_to_landmarks(moved, labels, kinds, geom, None, cfg).angle)
    empirical = np.std(angles)

    def predicted(slope):
        res = align_to_landmarks(pts, labels, kinds, geom, None, cfg, bias_slope=slope)
        return np.sqrt(res.bias_covariance[2, 2])

    assert empirical > 2.0 * predicted(False)
    assert 0.6 < empirical / predicted(True) < 1.6
