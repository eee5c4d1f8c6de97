"""Operator boxes (issue 8): include and exclude boxes per scanner, fixed to the vessel or to
the target, validated, swapped atomically between scans, exported as TOML."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from scan_scenes import Scene, Wall, pillar_field_scene, render_scan, static_pose

import lru_core.scan_matching as scan_matching
from lru_core.config import ConfigError, PipelineConfig, config_from_toml, load_config
from lru_core.config.preprocess import (
    BoundingBox,
    PreprocessConfig,
    ScanBox,
    boxes_to_toml,
    validate_boxes,
)
from lru_core.pipeline import LruPipeline
from lru_core.preprocess import BoxSet, points_in_boxes, preprocess_scan
from lru_core.scan_matching import ScanMatcher, ScanPrior
from lru_core.types import LaserScan, default_rig

RIG = default_rig()
H = RIG.scanners["horizontal"]
REPO = Path(__file__).resolve().parents[2]
WIDE = ScanBox(x_min_m=-50, x_max_m=50, second_min_m=-50, second_max_m=50)


def _ring(radius: float = 10.0) -> LaserScan:
    """One echo per beam at ``radius`` m: a 190° arc of points in the horizontal plane."""
    return LaserScan(1.0, "horizontal", np.deg2rad(-95.0), np.deg2rad(1 / 6), 25.0,
                     np.full(1141, radius, dtype=np.float32))


def _box(**kw) -> ScanBox:
    return ScanBox(**kw)


def test_default_box_covers_the_20_m_requirement_and_the_thesis_file_keeps_its_own():
    assert PreprocessConfig().boxes_for("horizontal") == (
        ScanBox(kind="include", frame="vessel", x_min_m=6.5, x_max_m=20.0,
                second_min_m=-15.0, second_max_m=15.0),
    )
    pre = preprocess_scan(_ring(18.0), H, PreprocessConfig(), "xy")
    assert pre.count > 0 and pre.points[:, 0].max() > 17.9  # 13 m would have dropped them all
    thesis = load_config(REPO / "config" / "thesis.toml").pipeline.preprocess
    assert [b.as_tuple() for b in thesis.boxes_for("vertical")] == [(6.5, 13.0, -15.0, 15.0)]


def test_include_and_exclude_semantics_and_the_kernel_agrees_with_points_in_boxes():
    boxes = (
        _box(x_min_m=6.0, x_max_m=11.0, second_min_m=-8.0, second_max_m=0.0),
        _box(x_min_m=6.0, x_max_m=11.0, second_min_m=2.0, second_max_m=8.0),
        _box(kind="exclude", x_min_m=8.0, x_max_m=9.5, second_min_m=-6.0, second_max_m=-5.0),
    )
    scan = _ring(10.0)
    everything = preprocess_scan(scan, H, PreprocessConfig(), "xy", boxes=[WIDE])
    kept = preprocess_scan(scan, H, PreprocessConfig(), "xy", boxes=boxes)
    p = kept.points
    in_a = (p[:, 0] >= 6) & (p[:, 0] <= 11) & (p[:, 1] >= -8) & (p[:, 1] <= 0)
    in_b = (p[:, 0] >= 6) & (p[:, 0] <= 11) & (p[:, 1] >= 2) & (p[:, 1] <= 8)
    in_x = (p[:, 0] >= 8) & (p[:, 0] <= 9.5) & (p[:, 1] >= -6) & (p[:, 1] <= -5)
    assert np.all(in_a | in_b) and not np.any(in_x)
    assert np.count_nonzero(in_a) > 50 and np.count_nonzero(in_b) > 50
    # The blanked strip really held points, and nothing between the include boxes survived.
    q = everything.points
    assert np.count_nonzero((q[:, 0] >= 8) & (q[:, 0] <= 9.5) & (q[:, 1] >= -6)
                            & (q[:, 1] <= -5)) > 5
    assert not np.any((p[:, 1] > 0) & (p[:, 1] < 2))
    mask = points_in_boxes(everything.points, BoxSet.of(boxes))
    np.testing.assert_array_equal(everything.beam_index[mask], kept.beam_index)
    assert kept.n_dropped == kept.n_echo - kept.count > 0


def test_target_fixed_box_follows_the_motion_and_vessel_fixed_box_moves_with_the_vessel():
    """A wall across L's x = 10.5 m and a box x 10..11 m, |second| <= 3 m: at rest both
    frames keep the same wall points; moved 1 m toward it (and turned), the target-fixed box
    still holds the wall, the vessel-fixed one (now 1 m farther along the wall's normal) none."""
    scene = Scene([Wall(10.5, -20.0, 10.5, 20.0)])
    box = dict(x_min_m=10.0, x_max_m=11.0, second_min_m=-3.0, second_max_m=3.0)
    target_box, vessel_box = [_box(frame="target", **box)], [_box(frame="vessel", **box)]
    cfg = PreprocessConfig()
    at_rest = render_scan(scene, H, static_pose(), noise_sigma=0.0)
    a = preprocess_scan(at_rest, H, cfg, "xy", boxes=target_box)
    b = preprocess_scan(at_rest, H, cfg, "xy", boxes=vessel_box)
    assert a.count > 20 and np.array_equal(a.beam_index, b.beam_index)
    for position, yaw in (([1.0, 0.0, 0.0], 0.0), ([1.0, -1.2, 0.0], np.deg2rad(10))):
        rpy = [0.0, 0.0, yaw]
        scan = render_scan(scene, H, static_pose(position, rpy), noise_sigma=0.0)
        target = preprocess_scan(scan, H, cfg, "xy", rpy, position, boxes=target_box)
        vessel = preprocess_scan(scan, H, cfg, "xy", rpy, position, boxes=vessel_box)
        in_l = target.points + position[:2]  # levelled points are relative to B, axes of L
        assert target.count > 20
        assert np.all((in_l[:, 0] >= 10) & (in_l[:, 0] <= 11) & (np.abs(in_l[:, 1]) <= 3))
        np.testing.assert_allclose(in_l[:, 0], 10.5, atol=2e-3)  # 1 mm range steps
        # The vessel-fixed box is where it was relative to the scanner (heading undone).
        c, s = np.cos(yaw), np.sin(yaw)
        rel = vessel.points @ np.array([[c, -s], [s, c]])
        assert np.all((rel[:, 0] >= 10 - 1e-9) & (rel[:, 0] <= 11 + 1e-9))
        assert np.all(np.abs(rel[:, 1]) <= 3 + 1e-9)
        if yaw == 0.0:
            assert vessel.count == 0  # the wall is 9.5 m ahead of the scanner now
        else:  # turned, the box cuts the wall obliquely: another, smaller piece
            assert vessel.count < target.count
            assert not np.array_equal(vessel.beam_index, target.beam_index)


def test_set_boxes_takes_effect_at_the_next_scan_not_mid_scan(monkeypatch):
    matcher = ScanMatcher(PipelineConfig(), RIG, "horizontal")
    narrow = [_box(x_min_m=7.0, x_max_m=9.0, second_min_m=-4.0, second_max_m=0.0)]
    real_detect = scan_matching.detect_landmarks
    calls = []

    def detect_then_change_the_boxes(*args, **kwargs):
        if not calls:  # an operator's change arriving while the first scan is processed
            matcher.set_boxes(narrow)
        calls.append(1)
        return real_detect(*args, **kwargs)

    monkeypatch.setattr(scan_matching, "detect_landmarks", detect_then_change_the_boxes)
    scene = pillar_field_scene()
    results = []
    for k in range(2):
        scan = render_scan(scene, H, static_pose(), t0=0.04 * k, rng=np.random.default_rng(k))
        results.append(matcher.process(scan, ScanPrior(scan.t, np.zeros(3), np.zeros(3))))
    first, second = results
    # The first scan was cut entirely with the default box, the second with the new one.
    assert first.points_levelled[:, 0].max() > 12.0  # the wall at 12.5 m, default box
    assert second.points_levelled[:, 0].max() <= 9.0 and second.points_levelled[:, 1].max() <= 0
    assert second.points_kept < first.points_kept and second.points_dropped > first.points_dropped
    for r in results:
        assert r.points_kept == r.points_levelled.shape[0]
    assert first.points_dropped == 0  # the whole scene lies in the default box
    assert matcher.boxes == tuple(narrow)


def test_pipeline_set_boxes_validates_and_reports_each_scanner():
    pipeline = LruPipeline(PipelineConfig(), RIG)
    assert pipeline.boxes("vertical") == PipelineConfig().preprocess.boxes_for("vertical")
    pipeline.set_boxes("vertical", [{"x_min_m": 7, "x_max_m": 15, "frame": "target"}])
    assert pipeline.boxes("vertical")[0].frame == "target"
    assert pipeline.boxes("horizontal") == PipelineConfig().preprocess.boxes_for("horizontal")
    before = pipeline.boxes("horizontal")
    with pytest.raises(ConfigError, match=r"boxes\.horizontal\.1\.x_max_m"):
        pipeline.set_boxes("horizontal", [ScanBox(), {"x_min_m": 7, "x_max_m": float("inf")}])
    assert pipeline.boxes("horizontal") == before  # nothing half-applied
    with pytest.raises(KeyError, match="no scanner 'port'"):
        pipeline.set_boxes("port", [ScanBox()])


@pytest.mark.parametrize(
    ("toml", "key", "why"),
    [
        ("[[pipeline.preprocess.boxes]]\nx_max_m = 90", "pipeline.preprocess.boxes.0.x_max_m",
         "80 m"),
        ("[[pipeline.preprocess.boxes]]\nx_min_m = nan", "pipeline.preprocess.boxes.0.x_min_m",
         "finite"),
        ("[[pipeline.preprocess.boxes]]\nx_min_m = 21", "pipeline.preprocess.boxes.0",
         "x_min_m (21) must be smaller than x_max_m (20)"),
        ("[[pipeline.preprocess.scanners.vertical.boxes]]\nsecond_min_m = 1\nsecond_max_m = 1.1",
         "pipeline.preprocess.scanners.vertical.boxes.0", "at least 0.3 m"),
        ("[[pipeline.preprocess.boxes]]\nkind = \"exclude\"", "pipeline.preprocess.boxes",
         "at least one include box"),
        ("[[pipeline.preprocess.boxes]]\nkind = \"blank\"", "pipeline.preprocess.boxes.0.kind",
         "include"),
        ("[pipeline.preprocess]\nboxes = []", "pipeline.preprocess.boxes", "at least 1"),
        ("[pipeline.preprocess]\nbox = {x_min_m = 7}\nboxes = [{x_min_m = 7}]",
         "pipeline.preprocess", "either 'boxes' or the deprecated 'box'"),
    ],
)
def test_bad_boxes_are_rejected_naming_the_key(toml, key, why):
    with pytest.raises(ConfigError) as err:
        config_from_toml(toml)
    assert f"{key}: " in str(err.value) and why in str(err.value), str(err.value)


def test_at_most_16_boxes():
    validate_boxes([ScanBox()] * 16)
    with pytest.raises(ConfigError, match="at most 16"):
        validate_boxes([ScanBox()] * 17)


def test_the_old_single_box_key_still_reads_as_one_include_box():
    cfg = config_from_toml(
        "[pipeline.preprocess.box]\nx_max_m = 15.0\n"
        "[pipeline.preprocess.scanners.vertical.box]\nx_min_m = 3.0\n"
    ).pipeline.preprocess
    assert cfg.boxes_for("horizontal") == (ScanBox(x_max_m=15.0),)
    # An old box's unset bounds keep their old (thesis) defaults.
    assert cfg.boxes_for("vertical") == (ScanBox(x_min_m=3.0, x_max_m=13.0),)
    assert PreprocessConfig(box=BoundingBox(x_min_m=9.0)).boxes_for("x")[0].x_min_m == 9.0


def test_boxes_export_as_toml_that_loads_back():
    boxes = {
        "horizontal": (ScanBox(), ScanBox(kind="exclude", frame="target", x_min_m=8.0,
                                          x_max_m=9.0, second_min_m=-1.0, second_max_m=1.0,
                                          name="crane wire")),
        "vertical": (ScanBox(x_min_m=7.0, x_max_m=18.0, second_min_m=-5.0, second_max_m=9.0),),
    }
    text = boxes_to_toml(boxes)
    assert "[[pipeline.preprocess.scanners.horizontal.boxes]]" in text
    loaded = config_from_toml(text).pipeline.preprocess
    assert {name: loaded.boxes_for(name) for name in boxes} == boxes
