"""Thesis matching (section 4.4.1, algorithm 5) and the thesis configuration end to end."""

from __future__ import annotations

import numpy as np
import pytest

from lru_core.config.pipeline import PipelineConfig
from lru_core.evaluation.cases import CASES, run_case, thesis_config
from lru_core.landmarks.geometry import KIND_ARC, KIND_LINE
from lru_core.scan_matching import ScanMatcher, ScanPrior
from lru_core.types import PoseAxis
from tests.helpers.scan_scenes import Scene
from tests.helpers.scans import RIG, render

THESIS = thesis_config().pipeline
FIXED_JUMP_M = THESIS.fusion.gate.fixed_jump_m


def _measured(result, axis: PoseAxis) -> float:
    m = result.measurement
    row = int(np.flatnonzero(m.H[:, axis] == 1.0)[0])
    return float(m.z[row])


def _matcher(cfg: PipelineConfig, scene: Scene) -> ScanMatcher:
    matcher = ScanMatcher(cfg, RIG, "horizontal")
    ref = matcher.process(render(scene, t=0.0, seed=1), ScanPrior(0.0, np.zeros(3), np.zeros(3)))
    assert ref.is_reference
    return matcher


@pytest.mark.parametrize("sway", [0.012, 0.027, 0.05])
def test_point_to_point_does_not_snap_to_the_beam_grid_along_a_wall(
    sway: float, wall_and_pillars: Scene
) -> None:
    # A 16 m wall at 11 m (beams ~3 cm apart on it) and two pillars. The prior is exactly
    # one ~beam spacing off along the wall; raw reference inliers would hold the fit there.
    matcher = _matcher(THESIS, wall_and_pillars)
    res = matcher.process(render(wall_and_pillars, (0.0, sway, 0.0), t=0.04, seed=2),
                          ScanPrior(0.04, np.zeros(3), np.zeros(3), converged=True))
    assert res.status == "ok"
    assert abs(_measured(res, PoseAxis.Y) - sway) < 0.01
    assert abs(_measured(res, PoseAxis.X)) < 0.005


def test_reference_shift_moves_the_thesis_reference_too(wall_and_pillars: Scene) -> None:
    matcher = _matcher(THESIS, wall_and_pillars)
    matcher.shift_reference((0.0, 0.1))
    res = matcher.process(render(wall_and_pillars, t=0.04, seed=2),
                          ScanPrior(0.04, np.array([0.0, 0.1, 0.0]), np.zeros(3)))
    assert abs(_measured(res, PoseAxis.Y) - 0.1) < 0.01


def test_fallback_kind_follows_algorithm_5() -> None:
    from lru_core.scan_matching import _thesis_fallback_kind, _ThesisReference

    ref = _ThesisReference(np.zeros(2), np.zeros((3, 2)), np.zeros((3, 2)),
                           np.zeros(3, np.int64), None, n_lines=2, n_arcs=1)

    class Dets:
        def __init__(self, kinds):
            self.kinds = np.array(kinds, dtype=np.int64)

    L, A = KIND_LINE, KIND_ARC
    assert _thesis_fallback_kind(Dets([L, L, A, A]), ref) == L  # arcs differ → lines only
    assert _thesis_fallback_kind(Dets([L, A]), ref) == A  # lines differ → arcs only
    assert _thesis_fallback_kind(Dets([L, A, A]), ref) is None  # both differ → keep/reject
    assert _thesis_fallback_kind(Dets([L, L, A]), ref) is None  # same counts: nothing to drop


def _case(name: str):
    return {c.name: c for c in CASES}[name]


def test_thesis_configuration_tracks_sled_sway_within_10_cm() -> None:
    # Thesis 6.3.4: < 10 cm on the sled. Motion s4: 0.69 m at 0.2 Hz (0.87 m/s peak).
    res = run_case(_case("s4"), thesis_config(), "thesis", 12.0, seed=1)
    ax = res.errors.axes
    assert ax["y"].p95 < 0.10 and ax["y"].max < 0.12
    assert ax["x"].p95 < 0.03 and ax["z"].p95 < 0.03


def test_thesis_configuration_follows_the_table_6_1_heave() -> None:
    # 2 m at 0.2 Hz: 10 cm per scan at the peak, which a rule on consecutive results rejects.
    res = run_case(_case("sines (tab. 6.1)"), thesis_config(), "thesis", 10.0, seed=1)
    ax = res.errors.axes
    assert ax["z"].p95 < 0.10 and ax["z"].max < 0.15
    assert ax["x"].p95 < 0.05 and ax["y"].p95 < 0.07
