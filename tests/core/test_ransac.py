"""RANSAC landmarks: the thesis's pillar-and-wall scene, people, contiguity, real data."""

from __future__ import annotations

import json

import numpy as np
import pytest

from lru_core.config.landmarks import LandmarkConfig, LineMergeConfig
from lru_core.config.preprocess import BoundingBox, PreprocessConfig
from lru_core.landmarks import detect_arcs, detect_landmarks, detect_lines
from lru_core.landmarks.geometry import KIND_ARC
from lru_core.preprocess import preprocess_scan
from lru_core.types import default_rig
from tests.helpers.lms511_capture import LMS511
from tests.helpers.scan_scenes import (
    EllipticPrism,
    Pillar,
    Scene,
    Wall,
    pillar_field_scene,
    render_scan,
    static_pose,
    walking_person,
)

H = default_rig().scanners["horizontal"]
CFG = LandmarkConfig().model_copy(
    update={"line_merge": LineMergeConfig(in_detection=True)})
"""With the detection-side merging of wall pieces on (off by default; README), which these
scenes' walls behind pillars and crates are about."""
STEP = np.deg2rad(1 / 6)


def _detect(scene, seed=0, cfg=CFG, mixed=0.5, pre_cfg=PreprocessConfig()):
    scan = render_scan(
        scene, H, static_pose(), rng=np.random.default_rng(seed), mixed_pixel_prob=mixed
    )
    pre = preprocess_scan(scan, H, pre_cfg, "xy")
    rng = np.random.default_rng(seed)
    return pre, detect_landmarks(pre.points, pre.beam_index, cfg, rng, None, STEP)


@pytest.mark.parametrize("radius", [0.165, 0.18])
def test_finds_the_pillar_and_the_wall_of_fig_4_11_4_12(radius):
    # A pillar at 10 m in front of a wall (thesis fig. 4.8–4.12), with mixed-pixel ghosts.
    scene = Scene([Pillar(10.0, 0.3, radius), Wall(11.5, -4.0, 11.5, 4.0)])
    for seed in range(10):
        pre, found = _detect(scene, seed)
        assert len(found.arcs) == 1, seed
        arc = found.arcs[0]
        # Within 3σ of the fit's own covariance (a 10-point arc fixes the range poorly).
        sd = np.sqrt(np.diag(arc.covariance))
        assert np.hypot(*(arc.centre - [10.0, 0.3])) < min(3 * np.hypot(sd[0], sd[1]), 0.05)
        assert abs(arc.radius - radius) < min(3 * sd[2], 0.035)
        # No ghost in the fit: every inlier lies on the true circle within the noise.
        d = np.abs(np.hypot(*(pre.points[arc.inliers] - [10.0, 0.3]).T) - radius)
        assert d.max() < 0.025
        assert found.lines, seed
        for ln in found.lines:
            assert abs(ln.offset - 11.5) < 0.005 and abs(ln.normal[0]) > 0.9999
        assert np.all(np.isin(arc.inliers, np.flatnonzero(found.labels == len(found.lines))))


def test_uniform_thesis_sampling_also_finds_the_single_pillar():
    scene = Scene([Pillar(10.0, 0.3, 0.18), Wall(11.5, -4.0, 11.5, 4.0)])
    cfg = CFG.model_copy(update={"sampling": "uniform"})
    _, found = _detect(scene, 3, cfg)
    assert len(found.arcs) == 1 and np.hypot(*(found.arcs[0].centre - [10.0, 0.3])) < 0.02


def test_pillar_field_all_landmarks_and_uncertainties():
    _, found = _detect(pillar_field_scene(), 1)
    # All four pillars (narcs 6); the wall's pieces between them are one line (issue 11).
    assert len(found.arcs) == 4 and len(found.lines) == 1
    truth = np.array([[8.0, -2.5], [9.5, 1.0], [11.0, 3.5], [10.0, -5.5]])
    for arc in found.arcs:
        err = np.hypot(*(truth - arc.centre).T).min()
        assert err < 0.03
        sd = np.sqrt(np.diag(arc.covariance))
        assert np.all(sd > 0) and sd[0] < 0.03
    for line in found.lines:
        assert abs(line.offset - 12.5) < 0.01
        assert np.all(np.sqrt(np.diag(line.covariance)) > 0)


@pytest.mark.parametrize("heading", [0.0, np.pi / 2, np.pi / 4, 2.0])
def test_a_walking_persons_legs_are_not_taken_for_arcs(heading):
    # Legs (r 0.07 m) are below the smallest pillar radius. A torso is an arc of 0.1–0.3 m,
    # within the radius bounds since they cover real legs (0.1–5 m): it is kept out of the
    # map by the map's consistency over scans instead
    # (tests/core/test_association.py::test_a_walking_person_never_joins_the_map).
    # Mid-stride only: two legs side by side are one blob of a leg-pillar's size.
    for k, phase in enumerate(np.linspace(0, 2 * np.pi, 8, endpoint=False)):
        if abs(np.sin(phase)) < 0.5:
            continue
        scene = Scene(walking_person(9.0, 1.0, phase, heading) + [Wall(12.0, -6, 12.0, 6)])
        for legs_only in (True,):
            objs = [o for o in scene.objects if not (legs_only and isinstance(o, EllipticPrism))]
            _, found = _detect(Scene(objs), k)
            near = [a for a in found.arcs if np.hypot(*(a.centre - [9.0, 1.0])) < 0.8]
            assert not near, (heading, phase, legs_only, [(a.centre, a.radius) for a in near])


def test_person_beside_a_pillar_leaves_the_pillar():
    scene = Scene(walking_person(9.3, 0.9, 0.7) + [Pillar(9.5, 0.2), Wall(12.0, -6, 12.0, 6)])
    _, found = _detect(scene, 2)
    assert len(found.arcs) == 1 and np.hypot(*(found.arcs[0].centre - [9.5, 0.2])) < 0.03


def test_collinear_wall_pieces_are_one_line_without_the_clutter_between():
    # A crate in front of the middle of the wall splits it into two pieces: one physical
    # line, so one landmark fitted over both, with no point from the occluded middle.
    crate = Wall(9.0, -0.6, 9.0, 0.6)
    scene = Scene([Wall(11.0, -3.0, 11.0, 3.0), crate])
    short_lines = CFG.line.model_copy(update={"min_inliers": 15})
    pre, found = _detect(scene, 0, CFG.model_copy(update={"line": short_lines}))
    walls = [ln for ln in found.lines if abs(ln.offset - 11.0) < 0.02]
    assert len(walls) == 1
    ys = pre.points[walls[0].inliers, 1]
    assert ys.min() < -2.0 and ys.max() > 2.0
    assert not np.any(np.abs(ys) < 0.6 * 11.0 / 9.0 - 0.05)  # none from the crate's shadow


def test_detection_is_deterministic_for_a_seed():
    scene = pillar_field_scene()
    _, a = _detect(scene, 5)
    _, b = _detect(scene, 5)
    np.testing.assert_array_equal(a.labels, b.labels)
    np.testing.assert_array_equal(a.geometry, b.geometry)


def test_lines_then_arcs_share_no_points():
    pre, found = _detect(pillar_field_scene(), 4)
    seen = np.concatenate([lm.inliers for lm in found.all])
    assert len(seen) == len(np.unique(seen)) == found.n_inliers
    avail = np.ones(pre.count, bool)
    lines = detect_lines(pre.points, pre.beam_index, CFG, np.random.default_rng(0), avail)
    arcs = detect_arcs(pre.points, pre.beam_index, CFG, np.random.default_rng(0), avail)
    assert lines and arcs
    assert not set(np.concatenate([x.inliers for x in lines])) & set(
        np.concatenate([x.inliers for x in arcs])
    )


def _decode_real_scans(limit: int = 3):
    """A tiny CoLa-B parse of LMDscandata telegrams (sensor-protocols.md §1.6)."""
    data = json.loads(LMS511.read_text())
    out = []
    for entry in data:
        payload = bytes.fromhex(entry["_source"]["layers"]["tcp"]["tcp.payload"].replace(":", ""))
        if payload[:4] != b"\x02\x02\x02\x02" or payload[8:24] != b"sSN LMDscandata ":
            continue
        p = 62 + 6 * int.from_bytes(payload[60:62], "big") + 2  # skip encoders, channel count
        assert payload[p : p + 5] == b"DIST1"
        scale = np.frombuffer(payload[p + 5 : p + 9], ">f4")[0]
        start = int.from_bytes(payload[p + 13 : p + 17], "big", signed=True) / 1e4
        step = int.from_bytes(payload[p + 17 : p + 19], "big") / 1e4
        count = int.from_bytes(payload[p + 19 : p + 21], "big")
        raw = np.frombuffer(payload[p + 21 : p + 21 + 2 * count], ">u2").astype(np.float64)
        step = 2.0 / round(2.0 / step)  # SICK: 0.1667 means 1/6 exactly
        out.append((start - 90.0, step, raw * scale / 1000.0))
        if len(out) == limit:
            break
    return out


@pytest.mark.skipif(not LMS511.exists(), reason="real LMS511 capture not available")
def test_real_lms511_scan_runs_through_the_landmark_stage():
    from lru_core.types import LaserScan

    scans = _decode_real_scans()
    assert len(scans) == 3
    room = PreprocessConfig(
        box=BoundingBox(x_min_m=-30, x_max_m=30, second_min_m=-30, second_max_m=30)
    )
    for start_deg, step_deg, ranges in scans:
        assert len(ranges) == 1141 and start_deg == -95.0
        scan = LaserScan(0.0, "horizontal", np.deg2rad(start_deg), np.deg2rad(step_deg), 25.0,
                         ranges.astype(np.float32))
        pre = preprocess_scan(scan, H, room, "xy")
        found = detect_landmarks(
            pre.points, pre.beam_index, CFG, np.random.default_rng(0), None, scan.step_rad
        )
        # An indoor room: walls, seen as well-fitting lines of the room's size.
        assert len(found.lines) >= 2
        assert all(ln.rms < 0.01 and 0.5 < ln.length < 10 for ln in found.lines)
        assert sum(len(ln.inliers) for ln in found.lines) > 0.3 * pre.count


def test_adaptive_stop_follows_the_standard_bound_and_the_cap():
    from lru_core.landmarks.ransac import hypotheses_needed

    uniform = CFG.model_copy(update={"sampling": "uniform"})
    # Uniform lines: P = w², N = log(1 − p) / log(1 − w²); w = 100 / 400.
    expected = int(np.ceil(np.log(0.01) / np.log(1 - 0.25**2)))
    assert hypotheses_needed(100, 400, uniform, "line") == min(expected, uniform.line.iterations)
    assert hypotheses_needed(300, 400, uniform, "arc") < hypotheses_needed(30, 400, uniform, "arc")
    # Local sampling: a 6-point arc run rarely holds both partners; a large one nearly always.
    assert hypotheses_needed(6, 400, CFG, "arc") == CFG.arc.iterations
    assert hypotheses_needed(40, 60, CFG, "arc") < 10
    off = CFG.model_copy(update={"stop_confidence": 0.0})
    assert hypotheses_needed(40, 60, off, "arc") == CFG.arc.iterations


def _moved(found, dx, dy):
    """The detections' geometry rows moved by (dx, dy) (lines: along their normal)."""
    from lru_core.association import transform_geometry

    return transform_geometry(found.geometry, found.kinds, dx, dy, 0.0)


def test_predicted_landmarks_are_claimed_without_the_random_search():
    # One hypothesis per attempt cannot find three pillars and a wall by chance; the
    # prediction (the map where the prior puts it) finds them by refitting what it explains.
    scene = pillar_field_scene()
    _, truth = _detect(scene, 1)
    claiming = CFG.model_copy(update={"claim_predicted": True})
    lean = claiming.model_copy(update={
        "line": CFG.line.model_copy(update={"iterations": 1}),
        "arc": CFG.arc.model_copy(update={"iterations": 1}),
    })
    scan = render_scan(scene, H, static_pose(), rng=np.random.default_rng(2), mixed_pixel_prob=0.5)
    pre = preprocess_scan(scan, H, PreprocessConfig(), "xy")
    predicted = (truth.kinds, _moved(truth, 0.02, 0.01))
    guided = detect_landmarks(pre.points, pre.beam_index, lean, np.random.default_rng(5), None,
                              STEP, predicted=predicted)
    assert len(guided.arcs) == len(truth.arcs) and len(guided.lines) == len(truth.lines)
    pillars = np.array([[8.0, -2.5], [9.5, 1.0], [11.0, 3.5], [10.0, -5.5]])
    moved = predicted[1][predicted[0] == KIND_ARC]
    for a in guided.arcs:
        # Refit on the points: on a real pillar (a dozen points fix its centre only to
        # ~1.5 cm, radius and range trading off), not copied from the 2.2 cm-off prediction.
        assert np.hypot(*(pillars - a.centre).T).min() < 0.03
        assert np.hypot(*(moved[:, :2] - a.centre).T).min() > 0.002
    blind = detect_landmarks(pre.points, pre.beam_index, lean, np.random.default_rng(5), None, STEP)
    assert len(blind.arcs) + len(blind.lines) < len(guided.arcs) + len(guided.lines)
    # A prediction that explains nothing (1 m off) claims nothing: the search finds real
    # pillars (any 3 of the scene's 4), no phantom where the prediction was.
    wrong = (truth.kinds, _moved(truth, 1.0, 1.0))
    found = detect_landmarks(pre.points, pre.beam_index, claiming, np.random.default_rng(1),
                             None, STEP, predicted=wrong)
    assert len(found.arcs) == len(truth.arcs)
    for arc in found.arcs:
        assert np.hypot(*(pillars - arc.centre).T).min() < 0.03
