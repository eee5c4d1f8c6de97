"""A map that nothing matches any more is rebuilt (issue 11: maps failed on the worst runs).

A reference made from a pillar the box clipped, with a wrong radius, matched none of the
later detections: without a match no new landmark joins the map, so it stayed wrong for the
rest of the run."""

from __future__ import annotations

import numpy as np

from lru_core.config.pipeline import PipelineConfig
from lru_core.fusion.consistency import REASON_MAP_REBUILT
from lru_core.runner.replay import replay
from lru_core.scan_matching import ScanMatcher, ScanPrior
from lru_core.sources import InMemorySource
from lru_core.types import default_rig
from tests.helpers.scan_scenes import Pillar, Scene, Wall, render_scan, static_pose

RIG = default_rig()
H = RIG.scanners["horizontal"]
FIRST = Scene([Pillar(9.0, -1.0, 0.2), Pillar(10.0, 2.0, 0.2)])
"""What the reference saw."""
LATER = Scene([Pillar(8.0, 4.0, 0.35), Pillar(11.0, -3.0, 0.5), Wall(14.0, -8, 14.0, 8)])
"""What every later scan sees: none of it is in the first map."""


def _statuses(cfg: PipelineConfig, scans: int = 80, blank_every: int = 0):
    matcher = ScanMatcher(cfg, RIG, "horizontal")
    rng = np.random.default_rng(4)
    out = []
    for k in range(scans):
        scene = FIRST if k == 0 else LATER
        if blank_every and k % blank_every == 0 and k:
            scene = Scene([])  # nothing in view: no detection, no word on the map
        scan = render_scan(scene, H, static_pose(), t0=0.04 * k, rng=rng)
        res = matcher.process(scan, ScanPrior(scan.t, np.zeros(3), np.zeros(3), converged=True,
                                              reference_from_prior=True))
        out.append(res)
    return out


def test_a_map_nothing_matches_for_2_s_is_rebuilt_from_the_next_scan():
    results = _statuses(PipelineConfig())
    assert results[0].is_reference
    discarded = [k for k, r in enumerate(results) if r.map_discarded]
    assert len(discarded) == 1
    k = discarded[0]
    # Every scan in between detected landmarks and matched none, for 2 s.
    assert all(r.status == "no_match" and r.detections.all for r in results[1 : k + 1])
    assert results[k].t - results[1].t >= 2.0 > results[k - 1].t - results[1].t
    # The next scan builds the new map, and the scans after it match it.
    assert results[k + 1].is_reference
    assert all(r.status == "ok" for r in results[k + 2 :])


def test_scans_that_detect_nothing_do_not_restart_the_clock():
    results = _statuses(PipelineConfig(), blank_every=3)
    discarded = [k for k, r in enumerate(results) if r.map_discarded]
    assert len(discarded) == 1
    assert results[discarded[0]].t - results[1].t < 2.1
    assert results[discarded[0]].detections.all


def test_rebuild_after_0_keeps_the_map_for_good():
    cfg = PipelineConfig()
    cfg = cfg.model_copy(update={"association": cfg.association.model_copy(
        update={"rebuild_after_s": 0.0})})
    results = _statuses(cfg)
    assert not any(r.map_discarded for r in results)
    assert all(r.status == "no_match" for r in results[1:])


def test_replay_reports_the_rebuild_as_a_recovery_event():
    # Through the replay runner that lru replay uses: the rebuild comes with a scan step that
    # applied no measurement, and its event must still reach the result (and so the printout).
    from lru_core.fusion.synthetic import ImuErrorModel, sine_trajectory, synth_imu

    rng = np.random.default_rng(5)
    traj = sine_trajectory(amplitude_m=(0.0, 0.0, 0.0), frequency_hz=(0.1, 0.1, 0.1))
    samples: list = list(synth_imu(traj, np.arange(0.0, 5.0, 0.01), rng, ImuErrorModel()))
    for k, t in enumerate(np.arange(1.0, 5.0, 0.04)):
        samples.append(render_scan(FIRST if k == 0 else LATER, H, static_pose(),
                                   t0=float(t) + 0.005, rng=rng))
    samples.sort(key=lambda sample: sample.t)
    result = replay(InMemorySource(RIG, samples), PipelineConfig())
    rebuilt = [e for e in result.events if e.reason == REASON_MAP_REBUILT]
    assert len(rebuilt) == 1 and rebuilt[0].source == "horizontal"
    assert rebuilt[0].kind == "recovery" and "rebuilt" in rebuilt[0].message
    assert 3.0 <= rebuilt[0].t <= 3.2  # 2 s after the first scan that matched nothing
