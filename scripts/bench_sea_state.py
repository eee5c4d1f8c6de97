"""Sea state from the LRU's output against the simulated sea: Hs (4σ of heave) and Tp (Welch).

Usage: ``python scripts/bench_sea_state.py [--scenario assist_sea_state] [--duration 1200]
[--seeds 1 2 3] [--source pipeline|truth]``.

``pipeline`` (default) simulates the scenario in 60 s windows (one continuous run: the same
reference instant), feeds every scan and IMU sample through the LRU pipeline, and gives the
emitted poses with status OK to :class:`lru_core.assist.sea_state.SeaStateEstimator` with the
default ``[assist]`` settings (20 min window, 4 Hz). ``truth`` feeds the exact motion instead
(the estimator alone). The reference is the scenario's sea: Hs as given, Tp = Tz / 0.778
(JONSWAP γ 3.3); with ``heave_response = "surface"`` (assist_sea_state) the hull's heave is
the surface elevation, so these are what a perfect estimator over an infinite record would
give. Printed per seed: Hs and Tp, their errors in %, and the pose statistics.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from lru_core.assist.sea_state import SeaStateEstimator
from lru_core.config import LruConfig
from lru_core.pipeline import LruPipeline, warm_up_pipeline
from lru_core.sim import load_scenario, simulate
from lru_core.sim.motions import ReferencedMotion, tp_from_tz
from lru_core.sim.simulator import component_rng
from lru_core.types import PoseStatus

CHUNK_S = 60.0


def sea_from_pipeline(scenario, duration: float, seed: int, cfg: LruConfig):
    est = SeaStateEstimator(cfg.assist.sea_window_s, cfg.assist.sea_sample_rate_hz)
    pipeline = None
    t_ref = None
    counts = {"outputs": 0, "ok": 0}
    start = scenario.start_time_s
    while start < scenario.start_time_s + duration - 1e-9:
        length = min(CHUNK_S, scenario.start_time_s + duration - start)
        run = simulate(scenario, duration_s=length, seed=seed, start_s=start, reference_time=t_ref)
        if pipeline is None:
            t_ref = run.reference_time
            warm_up_pipeline(cfg.pipeline, run.rig)
            pipeline = LruPipeline(cfg.pipeline, run.rig)
        for sample in run.iter_samples():
            out = pipeline.step(sample)
            if out.pose is None or not out.emit:
                continue
            counts["outputs"] += 1
            if out.pose.status == PoseStatus.OK:
                counts["ok"] += 1
                p = out.pose
                est.add(p.t, float(p.position[2]), float(p.rpy[0]), float(p.rpy[1]))
        start += length
    return est.estimate(), counts


def sea_from_truth(scenario, duration: float, seed: int, cfg: LruConfig):
    est = SeaStateEstimator(cfg.assist.sea_window_s, cfg.assist.sea_sample_rate_hz)
    motion = ReferencedMotion.at(scenario.build_motion(component_rng(seed, "motion")), 0.0)
    t = np.arange(0.0, duration, 0.02)
    s = motion.state(t)
    for i in range(len(t)):
        est.add(t[i], s.position[i, 2], s.rpy[i, 0], s.rpy[i, 1])
    return est.estimate(), {"outputs": len(t), "ok": len(t)}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="assist_sea_state")
    parser.add_argument("--duration", type=float, default=None, help="s (default: scenario's)")
    parser.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3])
    parser.add_argument("--source", choices=("pipeline", "truth"), default="pipeline")
    args = parser.parse_args()

    cfg = LruConfig()
    scenario = load_scenario(args.scenario, cfg.sim)
    motion = scenario.motion
    hs_ref = float(motion.hs_m)
    tp_ref = tp_from_tz(float(motion.tz_s), float(motion.gamma))
    duration = float(args.duration or scenario.duration_s)
    print(
        f"scenario {scenario.name}: Hs {hs_ref:.2f} m, Tp {tp_ref:.2f} s, heave "
        f"{motion.heave_response}, {duration:.0f} s, source {args.source}"
    )
    worst_hs = worst_tp = 0.0
    for seed in args.seeds:
        t0 = time.perf_counter()
        fn = sea_from_pipeline if args.source == "pipeline" else sea_from_truth
        sea, counts = fn(scenario, duration, seed, cfg)
        wall = time.perf_counter() - t0
        hs_err = 100.0 * (sea.hs_m - hs_ref) / hs_ref if sea.hs_m is not None else float("nan")
        tp_err = 100.0 * (sea.tp_s - tp_ref) / tp_ref if sea.tp_s is not None else float("nan")
        worst_hs, worst_tp = max(worst_hs, abs(hs_err)), max(worst_tp, abs(tp_err))
        print(
            f"seed {seed}: Hs {sea.hs_m:.3f} m ({hs_err:+.1f} %), Tp {sea.tp_s:.2f} s "
            f"({tp_err:+.1f} %), max roll {np.rad2deg(sea.max_roll_rad):.1f}°, max pitch "
            f"{np.rad2deg(sea.max_pitch_rad):.1f}°, window {sea.window_s:.0f} s, "
            f"{counts['ok']} of {counts['outputs']} outputs OK, {wall:.0f} s wall"
        )
    print(f"worst |error| over seeds {args.seeds}: Hs {worst_hs:.1f} %, Tp {worst_tp:.1f} %")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
