"""Landmark map and association: hidden landmarks, gates, one-to-one, new landmarks."""

from __future__ import annotations

import numpy as np

from lru_core.association import Association, LandmarkMap, transform_geometry
from lru_core.config.association import AssociationConfig
from lru_core.config.landmarks import LandmarkConfig, LineMergeConfig
from lru_core.config.pipeline import PipelineConfig
from lru_core.icp import align_to_landmarks
from lru_core.landmarks.types import ArcLandmark, LandmarkSet, LineLandmark
from lru_core.scan_matching import ScanMatcher, ScanPrior
from tests.helpers.scan_scenes import Pillar, Scene, Wall, walking_person
from tests.helpers.scans import RIG, detect
from tests.helpers.scans import render as _scan

H = RIG.scanners["horizontal"]
CFG = PipelineConfig()


MERGING = LandmarkConfig().model_copy(
    update={"line_merge": LineMergeConfig(in_detection=True)})
"""The wall comes back as one detected line, as the map keeps it (merging is off by default)."""


def _detections(scene, seed=0):
    return detect(_scan(scene, seed=seed), seed=seed, landmarks=MERGING)[1]


def test_gated_one_to_one_association():
    scene = Scene([Pillar(9.0, -1.0), Pillar(10.0, 2.0), Wall(12.0, -6, 12.0, 6)])
    dets = _detections(scene)
    assert len(dets.arcs) == 2 and dets.lines
    lmap = LandmarkMap(AssociationConfig())
    lmap.initialise(dets, np.zeros(2))
    assert len(lmap.landmarks) == len(dets.all)
    same, _ = lmap.associate(dets, np.array([0.1, -0.05]))
    assert sorted(same.pairs) == [(i, i) for i in range(len(dets.all))]
    assert not same.unmatched and not same.missed
    far, _ = lmap.associate(dets, np.array([0.6, 0.0]))  # beyond the 0.3 m gates
    assert not far.pairs and len(far.unmatched) == len(dets.all)
    # Two detections near one map pillar: only one gets it.
    lmap2 = LandmarkMap(AssociationConfig(arc_gate_m=5.0))
    lmap2.initialise(_detections(Scene([Pillar(9.0, -1.0)])), np.zeros(2))
    pairs, _ = lmap2.associate(dets, np.zeros(2))
    nearest = len(dets.lines) + int(np.argmin([np.hypot(*(a.centre - [9.0, -1.0]))
                                               for a in dets.arcs]))
    assert [p for p in pairs.pairs if p[1] == 0] == [(nearest, 0)]


def test_a_hidden_pillar_does_not_shift_the_measurement(pillar_field, rig, pipeline_config):
    scene = pillar_field
    matcher = ScanMatcher(pipeline_config, rig, "horizontal")
    matcher.process(_scan(scene), ScanPrior(0.0, np.zeros(3), np.zeros(3)))
    n_map = len(matcher.map.landmarks)
    pos, rpy = (0.12, -0.06, 0.1), (0.02, -0.01, 0.004)
    prior = ScanPrior(0.04, np.array(pos) + [0.02, -0.02, 0.0], np.array(rpy), converged=True)
    visible = matcher.process(_scan(scene, pos, rpy, t=0.04, seed=1), prior)
    # A crate in front of one mapped pillar hides it (the centroid problem of 4.4.1).
    mapped = [lm for lm in matcher.map.landmarks if lm.kind.value == "arc"]
    cx, cy = mapped[0].geometry[:2]
    crate = Wall(cx - 1.5, cy - 0.5 - 0.06, cx - 1.5, cy + 0.5 - 0.06)
    hidden_scene = Scene(scene.objects + [crate])
    hidden = matcher.process(_scan(hidden_scene, pos, rpy, t=0.08, seed=1), prior)
    truth = np.array([pos[0], pos[1], rpy[2]])
    for res in (visible, hidden):
        err = res.measurement.z - truth
        assert np.abs(err[:2]).max() < 6e-3 and abs(err[2]) < 5e-4, err
    assert hidden.landmarks_used < visible.landmarks_used
    assert np.abs(hidden.measurement.z[:2] - visible.measurement.z[:2]).max() < 6e-3
    assert len(matcher.map.landmarks) == n_map
    assert mapped[0].misses == 1 and mapped[0].hits == 1


def test_new_landmark_joins_after_consistent_sightings_with_a_converged_pose():
    cfg = CFG.model_copy(update={"association": AssociationConfig(promote_after_scans=5)})
    base = [Pillar(9.0, -2.0), Pillar(10.0, 1.5), Wall(12.0, -6, 12.0, 6)]
    newcomer = Pillar(8.5, 4.0)
    matcher = ScanMatcher(cfg, RIG, "horizontal")
    matcher.process(_scan(Scene(base)), ScanPrior(0.0, np.zeros(3), np.zeros(3)))
    n0 = len(matcher.map.landmarks)
    for k in range(1, 5):  # not converged: nothing is added
        matcher.process(_scan(Scene(base + [newcomer]), t=0.04 * k, seed=k),
                        ScanPrior(0.04 * k, np.zeros(3), np.zeros(3), converged=False))
    assert len(matcher.map.landmarks) == n0
    for k in range(5, 12):
        res = matcher.process(_scan(Scene(base + [newcomer]), t=0.04 * k, seed=k),
                              ScanPrior(0.04 * k, np.zeros(3), np.zeros(3), converged=True))
    added = matcher.map.landmarks[n0:]
    assert all(not lm.from_reference and lm.kind.value == "arc" for lm in added)
    near = [lm for lm in added if np.hypot(*(lm.geometry[:2] - [8.5, 4.0])) < 0.02]
    assert len(near) == 1
    # Anything else added is a base pillar the reference scan happened to miss, not a copy.
    truth = np.array([[9.0, -2.0], [10.0, 1.5], [8.5, 4.0]])
    centres = np.array([lm.geometry[:2] for lm in matcher.map.landmarks if lm.kind.value == "arc"])
    assert len(centres) <= 3
    assert all(np.hypot(*(truth - c).T).min() < 0.03 for c in centres)
    assert res.landmarks_used == len(matcher.map.landmarks)


def test_a_walking_person_never_joins_the_map():
    cfg = CFG.model_copy(update={"association": AssociationConfig(promote_after_scans=3)})
    base = [Pillar(9.0, -2.0), Pillar(10.0, 1.5), Wall(12.0, -6, 12.0, 6)]
    matcher = ScanMatcher(cfg, RIG, "horizontal")
    matcher.process(_scan(Scene(base)), ScanPrior(0.0, np.zeros(3), np.zeros(3)))
    for k in range(1, 30):
        person = walking_person(9.5, -1.0 + 0.04 * k, 0.6 * k, heading=np.pi / 2)
        matcher.process(_scan(Scene(base + person), t=0.04 * k, seed=k),
                        ScanPrior(0.04 * k, np.zeros(3), np.zeros(3), converged=True))
    # Only the two real pillars (one may join late if the reference scan missed it).
    truth = np.array([[9.0, -2.0], [10.0, 1.5]])
    arcs = [lm.geometry[:2] for lm in matcher.map.landmarks if lm.kind.value == "arc"]
    assert 1 <= len(arcs) <= 2
    assert all(np.hypot(*(truth - c).T).min() < 0.03 for c in arcs)
    lines = [lm for lm in matcher.map.landmarks if lm.kind.value == "line"]
    assert all(abs(lm.geometry[2] - 12.0) < 0.02 for lm in lines)


def test_a_landmark_that_moved_is_dropped_and_does_not_bias_the_result():
    base = [Pillar(9.0, -2.0), Pillar(10.0, 1.5), Pillar(11.0, 4.0), Wall(12.0, -6, 12.0, 6)]
    matcher = ScanMatcher(CFG, RIG, "horizontal")
    matcher.process(_scan(Scene(base)), ScanPrior(0.0, np.zeros(3), np.zeros(3)))
    arcs0 = [lm.id for lm in matcher.map.landmarks if lm.kind.value == "arc"]
    moved = [Pillar(9.0, -2.0), Pillar(10.0, 1.5), Pillar(11.06, 4.05), Wall(12.0, -6, 12.0, 6)]
    for k in range(1, 10):
        res = matcher.process(_scan(Scene(moved), t=0.04 * k, seed=k),
                              ScanPrior(0.04 * k, np.zeros(3), np.zeros(3), converged=True))
    centres = {lm.id: lm.geometry[:2] for lm in matcher.map.landmarks if lm.kind.value == "arc"}
    assert all(np.hypot(*(c - [11.0, 4.0])) > 0.03 for c in centres.values())
    assert len(centres) >= len(arcs0) - 1
    # Unbiased within the measurement's own σ (two pillars fix y to ~6 mm once the moved one
    # is gone; one wall line does not help there), and far from the moved pillar's ~2 cm pull.
    sd = np.sqrt(np.diag(res.measurement.R))
    z = np.abs(res.measurement.z)
    assert np.all(z < 3 * sd) and np.all(z < [1e-2, 1e-2, 1e-3]), (res.measurement.z, sd)


# -- shape refinement ---------------------------------------------------------------------
# Two walls (lines first, as in LandmarkSet) and three pillars in L, as (K, 7) geometry rows.
_SHAPE_MAP = np.array([
    [1.0, 0.0, 12.0, 0.0, -1.0, -6.0, 6.0],
    [0.0, -1.0, 7.0, -1.0, 0.0, -2.0, 10.0],
    [8.0, -3.0, 0.3, 0, 0, 0, 0],
    [9.0, 2.5, 0.3, 0, 0, 0, 0],
    [6.5, 5.0, 0.3, 0, 0, 0, 0],
])
_SHAPE_KINDS = np.array([1, 1, 0, 0, 0])


def _range_bias(p):
    """A smooth range error (m) of points ``p`` (N, 2) seen from the origin."""
    r, th = np.hypot(*p.T), np.arctan2(p[:, 1], p[:, 0])
    return (0.004 * np.sin(2 * np.pi * r / 3 + 2 * th)
            + 0.003 * np.cos(2 * np.pi * r / 5 - 3 * th + 1))


def _landmark_points(rows, biased):
    """Points on each landmark row (body plane, scanner at the origin): 120 along a wall,
    40 round the side of a pillar facing the scanner; optionally with the range error."""
    pts, idx = [], []
    for k, g in enumerate(rows):
        if _SHAPE_KINDS[k] == 0:
            u = g[:2] / np.hypot(*g[:2])
            a = np.linspace(-1.2, 1.2, 40)
            n = -np.column_stack([np.cos(a) * u[0] - np.sin(a) * u[1],
                                  np.sin(a) * u[0] + np.cos(a) * u[1]])
            p = g[:2] + g[2] * n
        else:
            p = g[2] * g[:2] + np.linspace(g[5] + 0.5, g[6] - 0.5, 120)[:, None] * g[3:5]
        if biased:
            p = p + (_range_bias(p) / np.hypot(*p.T))[:, None] * p
        pts.append(p)
        idx.append(np.full(len(p), k))
    return np.concatenate(pts), np.concatenate(idx)


def _detections_from_points(pts, idx, rows):
    """A LandmarkSet of the circles / lines refitted to each landmark's points."""
    lines, arcs, geom = [], [], rows.copy()
    for k in range(len(rows)):
        q = pts[idx == k]
        sel = np.flatnonzero(idx == k)
        if _SHAPE_KINDS[k] == 0:
            a = np.column_stack([2 * q, np.ones(len(q))])
            sol = np.linalg.lstsq(a, (q**2).sum(1), rcond=None)[0]
            geom[k, :2] = sol[:2]
            arcs.append(ArcLandmark(sol[:2], float(rows[k, 2]), np.eye(3) * 1e-6, 0.0, 0.5, sel))
        else:
            m = q.mean(0)
            n = np.linalg.eigh(np.cov((q - m).T))[1][:, 0]
            n = n * np.sign(n @ rows[k, :2])
            tang = np.array([n[1], -n[0]])
            s = q @ tang
            geom[k] = [n[0], n[1], n @ m, tang[0], tang[1], s.min(), s.max()]
            lines.append(LineLandmark(n, float(n @ m), (n @ m) * n + s.min() * tang,
                                      (n @ m) * n + s.max() * tang, np.eye(2) * 1e-6, 0.0, sel))
    return LandmarkSet(tuple(lines), tuple(arcs), idx.astype(np.int64), _SHAPE_KINDS, geom)


def _seen_from(pose, biased=True):
    """Detections and points of the map scene seen from pose (x, y, yaw) in L."""
    x, y, yaw = pose
    c, s = np.cos(yaw), np.sin(yaw)
    body = transform_geometry(_SHAPE_MAP, _SHAPE_KINDS, -(c * x + s * y), s * x - c * y, -yaw)
    pts, idx = _landmark_points(body, biased)
    return _detections_from_points(pts, idx, body), pts, idx


_ALL_PAIRED = Association(tuple((k, k) for k in range(5)), (), ())


def _refined_map(observations, refine=True):
    lmap = LandmarkMap(AssociationConfig(refine_shape=refine, allow_new_landmarks=False))
    dets0, _, _ = _seen_from((0.0, 0.0, 0.0), biased=False)
    lmap.initialise(dets0, np.zeros(2))
    for k, (dets, pose) in enumerate(observations):
        lmap.update(dets, _ALL_PAIRED, pose[:2], pose[2], 0.04 * k, converged=True)
    return lmap


def test_shape_refinement_keeps_the_map_gauge():
    rng = np.random.default_rng(7)
    dets, _, _ = _seen_from((0.0, 0.0, 0.0), biased=False)
    # Observations all moved by one rigid motion (a pose error): the map must not follow.
    moved = [(dets, np.array([0.02, -0.01, np.deg2rad(0.2)]))] * 50
    lmap = _refined_map(moved)
    kinds, geom = lmap.arrays()
    assert np.abs(geom[:, :3] - _SHAPE_MAP[:, :3]).max() < 1e-4  # extents may grow
    # Independent per-landmark errors (a fixed 1 cm shape error plus noise): the shape
    # changes, the position and heading a fit reads from the map (points on the original
    # geometry fitted to it) do not.
    offset_err, centre_err = rng.normal(0, 0.01, 5), rng.normal(0, 0.01, (3, 2))
    noisy = []
    for _ in range(100):
        g = dets.geometry.copy()
        g[:, 2] += np.where(_SHAPE_KINDS == 1, offset_err + rng.normal(0, 0.005, 5), 0.0)
        g[2:, :2] += centre_err + rng.normal(0, 0.005, (3, 2))
        noisy.append((LandmarkSet(dets.lines, dets.arcs, dets.labels, dets.kinds, g),
                      np.zeros(3)))
    lmap = _refined_map(noisy)
    kinds, geom = lmap.arrays()
    assert np.abs(geom[:, :3] - _SHAPE_MAP[:, :3]).max() > 3e-3  # the shape did change
    pts, idx = _landmark_points(_SHAPE_MAP, biased=False)
    fit = align_to_landmarks(pts, idx, kinds, geom, (np.zeros(2), 0.0))
    assert np.abs(fit.translation).max() < 2e-4 and abs(fit.angle) < np.deg2rad(2e-3), fit
    # Without refinement the same observations leave the map as it was.
    unrefined = _refined_map(noisy, refine=False).arrays()[1]
    assert np.abs(unrefined[:, :3] - _SHAPE_MAP[:, :3]).max() < 1e-9


def test_shape_refinement_reduces_the_yaw_error_of_a_viewpoint_dependent_bias():
    def yaw_errors(refine):
        lmap = LandmarkMap(AssociationConfig(refine_shape=refine, allow_new_landmarks=False))
        lmap.initialise(_seen_from((0.0, 0.0, 0.0))[0], np.zeros(2))
        errors = []
        n = 300
        for k in range(1, n + 1):  # drift 0.8 m with a slow yaw oscillation
            f = k / n
            pose = np.array([0.5 * f, -0.6 * f, np.deg2rad(0.3) * np.sin(6 * np.pi * f)])
            dets, pts, idx = _seen_from(pose)
            kinds, geom = lmap.arrays()
            fit = align_to_landmarks(pts, idx, kinds, geom, (pose[:2], pose[2]))
            errors.append(fit.angle - pose[2])
            lmap.update(dets, _ALL_PAIRED, fit.translation, fit.angle, 0.04 * k, converged=True)
        return np.abs(np.array(errors[n // 2:]))

    one_scan, refined = yaw_errors(False), yaw_errors(True)
    assert one_scan.mean() > np.deg2rad(3e-3)  # the bias does show in the yaw
    assert refined.mean() < 0.97 * one_scan.mean(), (refined.mean(), one_scan.mean())


def _wall_line(x, y0, y1, n, inliers_from=0):
    """A detected line x = const over y ∈ [y0, y1] with ``n`` inliers."""
    return LineLandmark(normal=np.array([1.0, 0.0]), offset=x, start=np.array([x, y0]),
                        end=np.array([x, y1]), covariance=np.diag([1e-6, 1e-6]), rms=0.005,
                        inliers=np.arange(n) + inliers_from)


def _line_only_set(lines, n_points):
    labels = np.full(n_points, -1)
    for k, ln in enumerate(lines):
        labels[ln.inliers] = k
    geometry = np.array([[1.0, 0.0, ln.offset, 0.0, -1.0, -ln.end[1], -ln.start[1]]
                         for ln in lines])
    return LandmarkSet(lines=tuple(lines), arcs=(), labels=labels,
                       kinds=np.ones(len(lines), dtype=np.int64), geometry=geometry)


def test_one_detected_line_over_two_offset_map_lines_gives_each_its_own_points():
    # The map holds a wall in two pieces that the scanner's range-error pattern put 5 cm
    # apart (too far to merge). One detection spans both; matched as a whole to either piece,
    # the other half's points would pull the pose by 5 cm over a lever of metres.
    lmap = LandmarkMap(AssociationConfig())
    lmap.initialise(_line_only_set([_wall_line(13.0, -5.0, -1.0, 40),
                                    _wall_line(13.05, 1.0, 5.0, 40, 40)], 80), np.zeros(2))
    assert len(lmap.landmarks) == 2
    ys = np.linspace(-5.0, 5.0, 101)
    points = np.column_stack([np.where(ys < 0.0, 13.0, 13.05), ys])
    # One point sits at the other piece's offset but metres beyond that piece's extent: it
    # belongs to the piece whose extent it is in.
    points[10, 0] = 13.05
    spanning = _line_only_set([_wall_line(13.02, -5.0, 5.0, 101)], 101)
    # The scanner stands 0.5 m back and 0.2 m to the side: its points are moved by that.
    translation = np.array([-0.5, 0.2])
    assoc, _ = lmap.associate(_line_only_set([_wall_line(13.52, -5.2, 4.8, 101)], 101),
                              translation)
    assert len(assoc.pairs) == 1 and assoc.line_options
    point_map = np.full(101, assoc.pairs[0][1])
    split = lmap.assign_line_points(points - translation, spanning.labels, point_map, assoc,
                                    translation)
    piece = {round(lm.geometry[2], 2): k for k, lm in enumerate(lmap.landmarks)}
    assert split.tolist() == [piece[13.0] if y < 0.0 else piece[13.05] for y in ys]
    # And the update does not stretch the paired piece over its neighbour.
    extents = [lm.geometry[5:7].copy() for lm in lmap.landmarks]
    lmap.update(_line_only_set([_wall_line(13.52, -5.2, 4.8, 101)], 101), assoc, translation,
                0.0, 0.04, converged=True)
    assert all(np.array_equal(lm.geometry[5:7], e) for lm, e in zip(lmap.landmarks, extents))
    # A detection that only one map line passes the gates for keeps its pairing.
    alone = LandmarkMap(AssociationConfig())
    alone.initialise(_line_only_set([_wall_line(13.0, -5.0, 5.0, 40)], 40), np.zeros(2))
    assoc, _ = alone.associate(spanning, np.zeros(2))
    assert not assoc.line_options


def test_a_map_line_fitted_only_through_a_spanning_detection_counts_as_seen():
    # Two pieces of one wall, one detection over both: it is paired with one piece, the
    # other gets its points through the split. That piece was seen, not missed.
    lmap = LandmarkMap(AssociationConfig())
    lmap.initialise(_line_only_set([_wall_line(13.0, -5.0, -1.0, 40),
                                    _wall_line(13.05, 1.0, 5.0, 40, 40)], 80), np.zeros(2))
    detection = _line_only_set([_wall_line(13.02, -5.0, 5.0, 101)], 101)
    assoc, _ = lmap.associate(detection, np.zeros(2))
    (paired,) = {j for _, j in assoc.pairs}
    other = 1 - paired
    assert assoc.missed == (other,) and assoc.line_options

    fitted_both = np.array([0.001, -0.002])
    lmap.update(detection, assoc, np.zeros(2), 0.0, 0.04, converged=True,
                mean_residuals=fitted_both)
    assert [lm.misses for lm in lmap.landmarks] == [0, 0]
    assert lmap.landmarks[other].hits == lmap.landmarks[paired].hits == 1
    assert lmap.landmarks[other].last_seen_t == 0.04

    # Without points on it in the fit (nan residual), it was missed.
    fitted_one = np.full(2, np.nan)
    fitted_one[paired] = 0.001
    lmap.update(detection, assoc, np.zeros(2), 0.0, 0.08, converged=True,
                mean_residuals=fitted_one)
    assert lmap.landmarks[other].misses == 1 and lmap.landmarks[other].hits == 1


def test_two_pieces_of_a_wall_merge_once_their_extents_grow_to_meet():
    # Seen first with 5 m between them (beyond landmarks.line_merge.gap_m 4 m), the pieces stay two
    # map lines; later scans see more of the first piece, and once the gap is within the
    # limit they are one line.
    cfg = AssociationConfig()
    lmap = LandmarkMap(cfg)
    lmap.initialise(_line_only_set([_wall_line(13.0, -8.0, -3.0, 40),
                                    _wall_line(13.0, 2.0, 7.0, 40, 40)], 80), np.zeros(2))
    assert len(lmap.landmarks) == 2
    # Reaches to 1.5 m short of the second piece's extent margin: paired with the first only.
    longer = _line_only_set([_wall_line(13.0, -8.0, -1.0, 60)], 60)
    assoc, _ = lmap.associate(longer, np.zeros(2))
    assert len(assoc.pairs) == 1 and not assoc.line_options
    lmap.update(longer, assoc, np.zeros(2), 0.0, 0.04, converged=True)
    assert len(lmap.landmarks) == 1
    (wall,) = lmap.landmarks
    assert wall.geometry[5:7].tolist() == [-7.0, 8.0]  # s = −y along the tangent (0, −1)
    assert abs(wall.geometry[2] - 13.0) < 1e-9
    # Not converged: extents do not grow, so nothing merges.
    again = LandmarkMap(cfg)
    again.initialise(_line_only_set([_wall_line(13.0, -8.0, -3.0, 40),
                                     _wall_line(13.0, 2.0, 7.0, 40, 40)], 80), np.zeros(2))
    assoc, _ = again.associate(longer, np.zeros(2))
    again.update(longer, assoc, np.zeros(2), 0.0, 0.04, converged=False)
    assert len(again.landmarks) == 2


def test_the_map_merges_by_the_same_tolerances_as_detection():
    # One group, landmarks.line_merge, decides for the map too: the two pieces 5 m apart
    # stay two map lines with its default gap_m (4 m), and are one from the start with 6 m.
    pieces = _line_only_set([_wall_line(13.0, -8.0, -3.0, 40),
                             _wall_line(13.0, 2.0, 7.0, 40, 40)], 80)
    wide = LandmarkMap(AssociationConfig(), LineMergeConfig(gap_m=6.0))
    wide.initialise(pieces, np.zeros(2))
    assert len(wide.landmarks) == 1
    assert wide.landmarks[0].geometry[5:7].tolist() == [-7.0, 8.0]
    default = LandmarkMap(AssociationConfig(), LineMergeConfig())
    default.initialise(pieces, np.zeros(2))
    assert len(default.landmarks) == 2
