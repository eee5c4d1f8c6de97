"""`lru bench --peer kiss-icp`: KISS-ICP on the same horizontal scans, ratios beside figures."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest

pytest.importorskip("kiss_icp")

from lru_core.evaluation.bench import peer_ratios  # noqa: E402
from lru_core.evaluation.peer_kiss_icp import run_kiss_icp  # noqa: E402
from lru_core.sim import simulate  # noqa: E402


def test_kiss_icp_runs_over_one_scanner_and_tracks_the_motion():
    run = simulate("default", duration_s=4.0, seed=3)
    peer = run_kiss_icp(run.iter_samples(), scanner="horizontal")
    assert len(peer.frame_ms) == sum(s.scanner == "horizontal" for s in run.scans) == 100
    assert all(ms > 0 for ms in peer.frame_ms) and peer.loop_s >= sum(peer.frame_ms) / 1e3
    # KISS-ICP's odometry follows surge (the scanner frame's x) to within a few cm: it really
    # registered the scans, so its time is the time of real work.
    truth_x = run.truth.position[-1, 0] - run.truth.position[0, 0]
    assert abs(peer.final_pose[0, 3] - truth_x) < 0.1


def test_bench_feeds_the_peer_every_scan_of_its_scanner_between_our_steps():
    from lru_core.config import load_config
    from lru_core.evaluation.bench import bench
    from lru_core.evaluation.peer_kiss_icp import KissIcpPeer
    from lru_core.sources import InMemorySource

    run = simulate("default", duration_s=3.0, seed=4)
    peer = KissIcpPeer("horizontal")
    result = bench(InMemorySource(run.rig, list(run.iter_samples())), load_config().pipeline,
                   peer=peer)
    assert len(peer.run.frame_ms) == sum(s.scanner == "horizontal" for s in run.scans)
    # The replay's own compute is the sum of its steps, less than the bench's wall time
    # (which also holds the peer and the ICP comparison).
    assert 0 < result.steps_s < result.wall_s


def test_bench_command_prints_both_ratios(capsys):
    from lru_core.cli import main

    assert main(["bench", "--duration", "2", "--peer", "kiss-icp"]) == 0
    out = capsys.readouterr().out
    laser = re.search(r"laser update / KISS-ICP per scan: ([\d.]+) / ([\d.]+) ms = ([\d.]+)", out)
    replay = re.search(r"over one scanner: ([\d.]+) / ([\d.]+) s = ([\d.]+)", out)
    assert laser and replay, out
    for m in (laser, replay):
        ours, peer, ratio = map(float, m.groups())
        assert ours > 0 and peer > 0 and math.isfinite(ratio)
        # The printed figures are rounded: the ratio must lie within what their last digits
        # allow (a 2 s run has loop times of a few hundredths of a second).
        half = [0.5 * 10.0 ** -len(g.partition(".")[2]) for g in m.groups()[:2]]
        low = (ours - half[0]) / (peer + half[1])
        high = (ours + half[0]) / max(peer - half[1], 1e-12)
        assert low * 0.99 - 0.01 <= ratio <= high * 1.01 + 0.01, (ours, peer, ratio)


def test_peer_ratios_divide_our_figures_by_the_peer_s():
    from lru_core.evaluation.bench import BenchResult
    from lru_core.evaluation.peer_kiss_icp import PeerRun

    ours = BenchResult(laser_update_ms=[1.0, 2.0, 3.0], wall_s=9.0, steps_s=4.0)
    peer = PeerRun("KISS-ICP", "x", "horizontal", frame_ms=[4.0, 8.0, 12.0], loop_s=10.0)
    assert peer_ratios(ours, peer) == {"laser_update": 0.25, "replay": 0.4}
    assert np.isfinite(list(peer_ratios(ours, peer).values())).all()
