"""Near-vertical x–z lines corrected for the roll by the horizontal map (issue 11: heave held
only as z + range · pitch converged late, because the lines that measure pitch best were
left out of the fit: a roll tilts a cut through a round member by tan α · tan roll)."""

from __future__ import annotations

import numpy as np
import pytest

from lru_core.config.landmarks import VerticalCutConfig
from lru_core.landmarks.cuts import VerticalSurfaces, deroll_vertical_lines, surface_x
from lru_core.landmarks.fit import fit_line
from lru_core.landmarks.geometry import KIND_ARC, KIND_LINE
from lru_core.landmarks.types import LandmarkSet, LineLandmark

CFG = VerticalCutConfig()
NOISE = 0.007


def _monopile(centre_y: float, radius: float = 3.0, x_face: float = 9.0) -> VerticalSurfaces:
    row = np.array([[x_face + radius, centre_y, radius, 0, 0, 0, 0]], dtype=float)
    return VerticalSurfaces(np.array([KIND_ARC]), row)


def _rolled_cut(surfaces: VerticalSurfaces, roll_deg: float, pitch_deg: float = 0.0,
                lean_x_per_m: float = 0.0, seed: int = 0):
    """The vertical plane (through B's origin, scanner at y = 0) rolled by ``roll_deg`` and
    pitched by ``pitch_deg``, where it meets the surface from 2 to 12 m up: levelled 3-D
    points, their (x, z) plane points, and the one line detection over them. A member
    leaning ``lean_x_per_m`` along x sits that much further away per metre of height."""
    rng = np.random.default_rng(seed)
    z = np.linspace(2.0, 12.0, 120)
    y = z * np.tan(np.deg2rad(roll_deg))
    x_surface, _, valid = surface_x(int(surfaces.kinds[0]), surfaces.geometry[0], y, 1.5)
    assert valid.all()
    # A pitch error turns the plane's (x, z) about the origin.
    p = np.deg2rad(pitch_deg)
    x0 = x_surface + lean_x_per_m * z
    x = np.cos(p) * x0 - np.sin(p) * z + rng.normal(0.0, NOISE, z.size)
    zz = np.sin(p) * x0 + np.cos(p) * z
    pts3 = np.column_stack([x, y, zz])
    pts = pts3[:, [0, 2]]
    fit = fit_line(pts, NOISE)
    line = LineLandmark(normal=fit.normal, offset=fit.offset, start=fit.start, end=fit.end,
                        covariance=fit.covariance, rms=fit.rms, inliers=np.arange(z.size))
    t = np.array([fit.normal[1], -fit.normal[0]])
    row = np.array([[*fit.normal, fit.offset, *t, t @ fit.start, t @ fit.end]])
    dets = LandmarkSet(lines=(line,), arcs=(), labels=np.zeros(z.size, dtype=np.int64),
                       kinds=np.array([KIND_LINE]), geometry=row)
    return dets, pts, pts3


def _deroll(dets, pts, pts3, surfaces, sway_sigma_m=0.01):
    return deroll_vertical_lines(dets, pts, pts3, surfaces, CFG, scanner_y_m=0.0,
                                 sway_sigma_m=sway_sigma_m, noise_sigma_m=NOISE)


def _tilt_deg(line) -> float:
    """How far the line leans from vertical in x–z (x growing with height), deg."""
    n = line.normal
    return float(np.degrees(np.arctan2(-n[1], n[0])))


def test_surface_x_of_a_circle_and_a_wall():
    circle = np.array([12.0, 1.0, 3.0, 0, 0, 0, 0])
    x, slope, valid = surface_x(KIND_ARC, circle, np.array([1.0, 2.5, 3.9]), np.deg2rad(60))
    assert x[0] == pytest.approx(9.0)
    assert x[1] == pytest.approx(12.0 - np.sqrt(9 - 1.5**2))
    assert slope[1] == pytest.approx(1.5 / np.sqrt(9 - 1.5**2))  # farther off, farther back
    assert valid.tolist() == [True, True, False]  # 3.9 m off a 3 m member misses it
    # A wall turned 10° from square: x grows by tan 10° per metre sideways.
    n = np.array([np.cos(np.deg2rad(10)), -np.sin(np.deg2rad(10))])
    wall = np.array([n[0], n[1], 10.0, 0, 0, 0, 0])
    x, slope, valid = surface_x(KIND_LINE, wall, np.array([0.0, 1.0]), np.deg2rad(60))
    assert slope == pytest.approx([np.tan(np.deg2rad(10))] * 2)
    assert x[1] - x[0] == pytest.approx(np.tan(np.deg2rad(10)))


@pytest.mark.parametrize("roll_deg", [-3.0, 1.5, 3.0])
@pytest.mark.parametrize("pitch_deg", [0.0, 0.1])
def test_a_rolled_cut_off_a_monopiles_centre_measures_the_pitch_once_corrected(
        roll_deg, pitch_deg):
    surfaces = _monopile(centre_y=-0.8)  # crossed 0.8 m off its centre at the scanner
    dets, pts, pts3 = _rolled_cut(surfaces, roll_deg, pitch_deg, seed=int(10 * abs(roll_deg)))
    raw = _tilt_deg(dets.lines[0])
    cut = _deroll(dets, pts, pts3, surfaces)
    assert cut.detections.is_derolled(0)
    corrected = _tilt_deg(cut.detections.lines[0])
    # The false tilt is tan α · tan roll, α of the surface where the plane meets it: 0.2–1.1°
    # here. What is left is the pitch, to the noise.
    z = np.linspace(2.0, 12.0, 50)
    x_true, _, _ = surface_x(KIND_ARC, surfaces.geometry[0], z * np.tan(np.deg2rad(roll_deg)),
                             1.5)
    false_tilt = np.degrees(np.polyfit(z, x_true, 1)[0])
    assert abs(false_tilt) > 0.2
    assert raw == pytest.approx(-pitch_deg + false_tilt, abs=0.03)
    assert corrected == pytest.approx(-pitch_deg, abs=0.03)
    # The correction's own error is in the line's angle variance: the slope's error at 2 cm
    # of crossing error, times the plane's lean.
    tilt_sd = np.degrees(np.sqrt(cut.detections.tilt_variance[0]))
    assert 0.0 < tilt_sd <= CFG.max_tilt_sigma_deg
    assert cut.detections.lines[0].covariance[0, 0] > dets.lines[0].covariance[0, 0]
    # Only the x of the line's points moved, by what the surface does between each point's
    # sideways position and the scanner's.
    assert np.array_equal(cut.points[:, 1], pts[:, 1])
    xs, _, _ = surface_x(KIND_ARC, surfaces.geometry[0], pts3[:, 1], 1.5)
    xs0, _, _ = surface_x(KIND_ARC, surfaces.geometry[0], np.zeros(1), 1.5)
    np.testing.assert_allclose(cut.points[:, 0] - pts[:, 0], -(xs - xs0[0]), atol=1e-12)


def test_a_roll_that_leaves_too_much_tilt_error_is_left_out():
    # At 8° the plane leans 0.14 m per metre up, and 2 cm of crossing error on the same
    # monopile leave a tilt σ beyond max_tilt_sigma_deg.
    surfaces = _monopile(centre_y=-0.8)
    dets, pts, pts3 = _rolled_cut(surfaces, 8.0)
    cut = _deroll(dets, pts, pts3, surfaces)
    assert not cut.detections.is_derolled(0)


def test_a_leaning_member_off_the_known_surface_is_left_out():
    surfaces = _monopile(centre_y=-0.8)
    dets, pts, pts3 = _rolled_cut(surfaces, 3.0, lean_x_per_m=0.05)  # 0.5 m off at the top
    cut = _deroll(dets, pts, pts3, surfaces)
    assert not cut.detections.is_derolled(0)
    assert np.array_equal(cut.points, pts)
    assert cut.detections.lines[0] is dets.lines[0]


def test_a_thin_tube_crossed_off_its_centre_is_left_out():
    # r = 0.25 m crossed 0.12–0.23 m off: with 2 cm of sway σ (and the 2 cm floor) its
    # slope leaves a tilt σ of ~0.2° even at 0.5° roll, and the fit would weigh its points
    # as well measured. It lies on the surface: only that σ keeps it out.
    tube = VerticalSurfaces(np.array([KIND_ARC]), np.array([[8.25, -0.12, 0.25, 0, 0, 0, 0]]))
    dets, pts, pts3 = _rolled_cut(tube, 0.5)
    cut = _deroll(dets, pts, pts3, tube, sway_sigma_m=0.02)
    assert not cut.detections.is_derolled(0)
    loose = CFG.model_copy(update={"max_tilt_sigma_deg": 5.0})
    cut = deroll_vertical_lines(dets, pts, pts3, tube, loose, scanner_y_m=0.0,
                                sway_sigma_m=0.02, noise_sigma_m=NOISE)
    assert cut.detections.is_derolled(0)
    assert 0.1 < np.degrees(np.sqrt(cut.detections.tilt_variance[0])) < 0.4


def test_no_surfaces_corrects_nothing():
    surfaces = _monopile(centre_y=-0.8)
    dets, pts, pts3 = _rolled_cut(surfaces, 3.0)
    none = VerticalSurfaces(np.zeros(0, dtype=np.int64), np.zeros((0, 7)))
    cut = _deroll(dets, pts, pts3, none)
    assert not cut.detections.is_derolled(0) and cut.points is pts


def test_the_vertical_map_waits_for_the_horizontal_one_and_keeps_corrected_lines():
    """On a monopile with a boat landing (the population's wind turbine), with the opt-in
    ``icp.xz_vertical_lines = "derolled"``: the vertical scanner's first map waits for the
    horizontal one, its lines on the monopile's face are corrected and kept as such, and the
    lines on the thin landing tubes are not."""
    from lru_core.config import LruConfig
    from lru_core.pipeline import LruPipeline
    from lru_core.sim import scenario_from_dict, simulate
    from lru_core.sim.population import random_platform
    from lru_core.types import LaserScan

    platform = random_platform(2, 15)
    assert platform.parameters["kind"] == "wind_turbine"
    run = simulate(scenario_from_dict(platform.scenario(0, 1.5), "x"), 1.5,
                   seed=platform.run_seed(0))
    cfg = LruConfig().pipeline
    cfg = cfg.model_copy(update={"icp": cfg.icp.model_copy(
        update={"xz_vertical_lines": "derolled"})})
    pipeline = LruPipeline(cfg, run.rig)
    references: dict[str, float] = {}
    corrected = 0
    for sample in run.iter_samples():
        out = pipeline.step(sample)
        result = out.scan_result
        if not isinstance(sample, LaserScan) or result is None:
            continue
        if result.is_reference:
            references.setdefault(sample.scanner, sample.t)
        if sample.scanner == "vertical" and not result.is_reference:
            corrected += int(result.detections.derolled.sum())
    assert references["horizontal"] < references["vertical"]
    assert corrected > 0
    radius = 0.5 * platform.parameters["monopile_diameter_m"]
    face = platform.parameters["monopile_face_x_m"]
    vertical = pipeline.matchers["vertical"].map.landmarks
    derolled = [lm for lm in vertical if lm.derolled]
    assert derolled, [(lm.geometry[:3], lm.derolled) for lm in vertical]
    # Each corrected map line is the monopile's face (not a tube in front of it).
    assert all(abs(lm.geometry[2] - face) < 0.3 * radius for lm in derolled)
