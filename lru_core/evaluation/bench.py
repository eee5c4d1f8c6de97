"""``lru bench``: compute time per stage and per laser update on a recording, with a peer ICP.

Timings are wall-clock on this machine, measured after a warm-up (numba compiles on first
use), so they describe steady-state operation.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..config import PipelineConfig
from ..icp import align
from ..pipeline import PipelineOutput
from ..runner.replay import replay
from ..sources import SampleSource
from ..types import LaserScan, SensorSample
from .peer_icp import plain_icp

STAGES = ("preprocess", "landmarks", "association", "matching", "total")


@dataclass
class BenchResult:
    stage_ms: dict[str, list[float]] = field(default_factory=lambda: {s: [] for s in STAGES})
    laser_update_ms: list[float] = field(default_factory=list)
    imu_step_us: list[float] = field(default_factory=list)
    ours_icp_ms: list[float] = field(default_factory=list)
    peer_icp_ms: list[float] = field(default_factory=list)
    icp_disagreement_mm: list[float] = field(default_factory=list)
    wall_s: float = 0.0
    data_s: float = 0.0
    steps_s: float = 0.0
    """Sum of every pipeline step (both scanners' scans, every IMU sample, the fusion): the
    replay's own compute, without what the bench does between steps."""


def bench(
    source: SampleSource,
    config: PipelineConfig,
    warmup_scans: int = 20,
    peer_every: int = 5,
    peer: Any | None = None,
) -> BenchResult:
    """Replay ``source`` (:func:`~lru_core.runner.replay.replay` times each step) and collect
    the stage timings of every matched scan after the first ``warmup_scans``; every
    ``peer_every``-th of them also runs both ICPs on its point sets (outside the timed step).

    ``peer`` (e.g. :class:`~.peer_kiss_icp.KissIcpPeer`) gets every scan of its scanner right
    after our step on it, so both are timed under the same moment's machine load."""
    result = BenchResult()
    references: dict[str, np.ndarray] = {}
    timed_scans: list[int] = []
    scans_seen = 0

    def on_output(sample: SensorSample, out: PipelineOutput) -> None:
        nonlocal scans_seen
        if not isinstance(sample, LaserScan):
            return
        if peer is not None and sample.scanner == peer.scanner:
            peer.register(sample)
        scans_seen += 1
        sr = out.scan_result
        if sr is None:
            return
        if sr.is_reference or sample.scanner not in references:
            references[sample.scanner] = sr.points_levelled.copy()
            return
        if scans_seen <= warmup_scans:
            return
        timed_scans.append(scans_seen - 1)
        for stage in STAGES:
            result.stage_ms[stage].append(1e3 * getattr(sr.timings, stage))
        if sr.alignment is not None and scans_seen % peer_every == 0:
            _compare_icp(result, sr.points_levelled, references[sample.scanner], sr.alignment)

    replayed = replay(source, config, on_output=on_output)
    result.laser_update_ms = [1e3 * replayed.laser_update_s[i] for i in timed_scans]
    result.imu_step_us = [1e6 * dt for dt in replayed.imu_step_s]
    result.wall_s = replayed.wall_time_s
    result.steps_s = float(sum(replayed.laser_update_s) + sum(replayed.imu_step_s))
    result.data_s = replayed.data_duration_s
    return result


def _compare_icp(result: BenchResult, src: np.ndarray, tgt: np.ndarray, seed) -> None:
    """Our point-to-point ICP and the plain scipy peer, same point sets, same start."""
    if src.shape[0] < 3 or tgt.shape[0] < 3:
        return
    init_t, init_phi = np.asarray(seed.translation), float(seed.angle)
    t0 = time.perf_counter()
    ours = align(src, tgt, init=(init_t, init_phi), method="point_to_point")
    t1 = time.perf_counter()
    peer_t, _, _ = plain_icp(src, tgt, init_t, init_phi)
    t2 = time.perf_counter()
    result.ours_icp_ms.append(1e3 * (t1 - t0))
    result.peer_icp_ms.append(1e3 * (t2 - t1))
    result.icp_disagreement_mm.append(1e3 * float(np.hypot(*(ours.translation - peer_t))))


def format_bench(result: BenchResult, label: str) -> str:
    def stats(values: list[float], unit: str) -> str:
        if not values:
            return "n/a"
        v = np.asarray(values)
        return f"median {np.median(v):.3f} {unit}, p99 {np.percentile(v, 99):.3f}, max {v.max():.3f}"

    lines = [f"== {label}: {len(result.laser_update_ms)} laser updates after warm-up =="]
    for stage in STAGES:
        lines.append(f"  stage {stage:12s} {stats(result.stage_ms[stage], 'ms')}")
    lines.append(f"  laser update (pipeline step) {stats(result.laser_update_ms, 'ms')}")
    lines.append(f"  IMU step                     {stats(result.imu_step_us, 'us')}")
    rtf = result.data_s / result.wall_s if result.wall_s else float("nan")
    lines.append(f"  replay {result.data_s:.1f} s of data in {result.wall_s:.2f} s = {rtf:.1f}x real time")
    if result.peer_icp_ms:
        ours, peer = np.median(result.ours_icp_ms), np.median(result.peer_icp_ms)
        lines.append(
            f"  ICP on the same point sets: ours (point-to-point) median {ours:.3f} ms, plain "
            f"scipy ICP median {peer:.3f} ms, ratio peer/ours {peer / ours:.2f}; translation "
            f"disagreement median {np.median(result.icp_disagreement_mm):.2f} mm"
        )
    return "\n".join(lines)


PEER_TARGETS = {"laser_update": 0.3, "replay": 0.7}
"""Issue 11: our median laser update ≤ 0.3 × KISS-ICP's time per scan, and our whole replay
(two scanners + IMU + fusion) ≤ 0.7 × KISS-ICP's loop over one scanner."""


def peer_ratios(result: BenchResult, peer) -> dict[str, float]:
    """Our figures over the peer's (a :class:`~.peer_kiss_icp.PeerRun` on the same data)."""
    frames = np.asarray(peer.frame_ms)
    return {
        "laser_update": float(np.median(result.laser_update_ms) / np.median(frames)),
        "replay": float(result.steps_s / peer.loop_s),
    }


def format_peer(result: BenchResult, peer) -> str:
    """The ratios to the peer beside the absolute figures."""
    ratios = peer_ratios(result, peer)
    frames = np.asarray(peer.frame_ms)
    ours = np.median(result.laser_update_ms)

    def verdict(key: str) -> str:
        return "met" if ratios[key] <= PEER_TARGETS[key] else "missed"

    return "\n".join([
        f"  peer {peer.name} {peer.version} on the same {frames.size} {peer.scanner} scans, "
        f"each right after our step on it (one thread): median {np.median(frames):.3f} ms per "
        f"scan, p99 {np.percentile(frames, 99):.3f} ms; loop {peer.loop_s:.2f} s",
        f"  ratio our median laser update / {peer.name} per scan: {ours:.3f} / "
        f"{np.median(frames):.3f} ms = {ratios['laser_update']:.2f} "
        f"(target <= {PEER_TARGETS['laser_update']:g}: {verdict('laser_update')})",
        f"  ratio our whole replay (2 scanners + IMU + fusion, sum of steps) / {peer.name} "
        f"loop over one scanner: {result.steps_s:.2f} / {peer.loop_s:.2f} s = "
        f"{ratios['replay']:.2f} "
        f"(target <= {PEER_TARGETS['replay']:g}: {verdict('replay')})",
    ])
