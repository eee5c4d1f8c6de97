"""Our pipeline and KISS-ICP timed in CPU time of this thread, side by side (issue 11).

``lru bench --peer kiss-icp`` times wall clock, which on a loaded machine mostly measures the
scheduler: a 0.3 ms step preempted once takes 20 ms. CPU time (``time.thread_time_ns``)
counts only what the step itself ran, so the ratios mean something under load too (caches
shared with other jobs still slow both a little). Same simulated run as ``lru bench``
(default scenario, seed 1), each horizontal scan given to KISS-ICP right after our step on it.

    python scripts/bench_cpu_time.py --duration 30
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from lru_core.config import load_config
from lru_core.evaluation.peer_kiss_icp import KissIcpPeer
from lru_core.pipeline import LruPipeline, warm_up_pipeline
from lru_core.sim import simulate
from lru_core.types import LaserScan


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="default")
    parser.add_argument("--duration", type=float, default=30.0)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--config", help="TOML overriding the defaults")
    parser.add_argument("--warmup-scans", type=int, default=20)
    args = parser.parse_args()
    cfg = load_config(args.config).pipeline
    sim = simulate(args.scenario, args.duration, seed=args.seed)
    samples = list(sim.iter_samples())
    warm_up_pipeline(cfg, sim.rig)
    pipeline = LruPipeline(cfg, sim.rig)
    peer = KissIcpPeer("horizontal")
    laser_us: list[float] = []
    imu_us: list[float] = []
    peer_us: list[float] = []
    scans = 0
    for sample in samples:
        t0 = time.thread_time_ns()
        pipeline.step(sample)
        dt = (time.thread_time_ns() - t0) / 1e3
        if not isinstance(sample, LaserScan):
            imu_us.append(dt)
            continue
        scans += 1
        if scans > args.warmup_scans:
            laser_us.append(dt)
        if sample.scanner == peer.scanner:
            t0 = time.thread_time_ns()
            peer.register(sample)
            if scans > args.warmup_scans:
                peer_us.append((time.thread_time_ns() - t0) / 1e3)
    ours, imu, kiss = np.array(laser_us), np.array(imu_us), np.array(peer_us)
    whole = ours.sum() + imu.sum()
    print(f"CPU time, {args.scenario} {args.duration:g} s seed {args.seed}, after {args.warmup_scans} scans:")
    print(f"  laser update  median {np.median(ours):.1f} us, p99 {np.percentile(ours, 99):.1f} us ({ours.size} scans)")
    print(f"  IMU step      median {np.median(imu):.1f} us, p99 {np.percentile(imu, 99):.1f} us")
    print(f"  KISS-ICP      median {np.median(kiss):.1f} us per scan ({kiss.size} horizontal scans), loop {kiss.sum() / 1e6:.3f} s")
    print(f"  ratio laser update / KISS-ICP per scan: {np.median(ours) / np.median(kiss):.2f} (target <= 0.3)")
    print(f"  ratio whole replay (2 scanners + IMU) / KISS-ICP loop: {whole / kiss.sum():.2f} (target <= 0.7)")


if __name__ == "__main__":
    main()
