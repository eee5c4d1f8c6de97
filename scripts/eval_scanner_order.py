"""Heave and sway of one random-population run when the vertical scanner's map comes later.

The population's rig timing puts the vertical scanner's first scan before the horizontal
one's, so the vertical map is the reference of all. Live, either may come first. This replays
one run with the vertical scans before ``--drop-before`` seconds left out, and prints the
p95 errors after a 3 s convergence window.

    python scripts/eval_scanner_order.py --population-seed 1 --platform 17 --sea 0 \\
        --duration 15 --drop-before 0 0.25 0.5
"""

from __future__ import annotations

import argparse

import numpy as np

from lru_core.config import load_config
from lru_core.evaluation.metrics import pose_errors
from lru_core.runner.replay import replay
from lru_core.sim import scenario_from_dict, simulate
from lru_core.sim.population import random_platform
from lru_core.sources import InMemorySource
from lru_core.types import LaserScan


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--population-seed", type=int, default=1)
    parser.add_argument("--platform", type=int, default=17)
    parser.add_argument("--sea", type=int, default=0)
    parser.add_argument("--duration", type=float, default=15.0)
    parser.add_argument("--drop-before", type=float, nargs="+", default=[0.0, 0.25, 0.5])
    parser.add_argument("--config", help="TOML overriding the defaults")
    args = parser.parse_args()
    config = load_config(args.config).pipeline
    platform = random_platform(args.population_seed, args.platform)
    scenario = scenario_from_dict(platform.scenario(args.sea, args.duration), "population")
    run = simulate(scenario, args.duration, seed=platform.run_seed(args.sea))
    samples = list(run.iter_samples())
    for drop in args.drop_before:
        kept = [s for s in samples
                if not (isinstance(s, LaserScan) and s.scanner == "vertical" and s.t < drop)]
        result = replay(InMemorySource(run.rig, kept, run.truth), config)
        t, position, rpy = result.arrays()
        truth = run.truth.rereferenced(result.reference_t)
        inside = (t >= truth.t[0]) & (t <= truth.t[-1]) & (t - t[0] > 3.0)
        errors, _ = pose_errors(t[inside], position[inside], rpy[inside], truth)
        p95 = np.percentile(np.abs(errors), 95, axis=0) * 100.0
        print(f"vertical scans before {drop:g} s left out: reference at "
              f"{result.reference_t:.3f} s, heave p95 {p95[2]:.2f} cm, sway p95 {p95[1]:.2f} cm")


if __name__ == "__main__":
    main()
