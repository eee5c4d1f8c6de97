"""The amber lead before red over a population of drifts, per predictor.

Usage: ``python scripts/bench_assist_drift_speeds.py [--speeds 0.08 0.12 0.15]
[--starts 30] [--ramps 5 20] [--seeds 0 1]``.

``assist_drift_short``'s sea and landing point (the left boat-landing tube), with its steady
drift away from the jacket replaced by each speed (m/s), start (s) and ramp (s), and the sea
seed moved by each ``--seeds`` value; every run is the full assist on the exact motion plus
output noise (:func:`lru_core.assist.evaluation.run_assist_on_truth`, 10 Hz, default
settings but the predictor). Printed per predictor and speed: the worst and best telescope
lead (s; at least ``warn_s`` is wanted), runs that never turned red, and runs where a joint
turned red without amber first. The scenarios under ``config/scenarios`` are judged by
``tests/assist/test_assist_scenarios.py``; this shows where the lead runs out.
"""

from __future__ import annotations

import argparse
import itertools
import tomllib

from lru_core.assist.evaluation import run_assist_on_truth
from lru_core.assist.prediction import PREDICTORS
from lru_core.config.assist import AssistConfig
from lru_core.sim import load_scenario, scenario_from_dict

BASE = "assist_drift_short"
POINT = (7.82, 1.25, 3.0)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--speeds", type=float, nargs="+", default=[0.08, 0.12, 0.15])
    parser.add_argument("--starts", type=float, nargs="+", default=[30.0])
    parser.add_argument("--ramps", type=float, nargs="+", default=[5.0, 20.0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1])
    parser.add_argument("--duration", type=float, default=120.0, help="s")
    parser.add_argument("--predictors", nargs="+", default=list(PREDICTORS))
    args = parser.parse_args()
    base = load_scenario(BASE)
    cases = list(itertools.product(args.starts, args.ramps, args.seeds))
    print(f"{BASE}: starts {args.starts} s, ramps {args.ramps} s, seeds {args.seeds} "
          f"({len(cases)} runs per speed)")
    for method in args.predictors:
        cfg = AssistConfig(predictor=method, summary_period_s=60.0)
        for speed in args.speeds:
            leads, sudden = [], 0
            for start, ramp, seed in cases:
                data = tomllib.loads(base.source_toml)
                data["motion"]["seed"] = int(data["motion"]["seed"]) + seed
                data["motion"]["steady"] = {"velocity_m_s": [-speed, 0.0], "start_s": start,
                                            "ramp_s": ramp}
                data["duration_s"] = args.duration
                scenario = scenario_from_dict(data, BASE, base.base_dir)
                run = run_assist_on_truth(scenario, POINT, cfg, rate_hz=10.0, seed=seed)
                leads.append(run.lead_s("telescope"))
                sudden += bool(run.sudden)
            reds = [v for v in leads if v is not None]
            span = f"{min(reds):5.1f} … {max(reds):5.1f} s" if reds else "never red"
            print(f"{method:15s} {speed:5.2f} m/s  lead {span}  (warn_s {cfg.warn_s:.0f} s; "
                  f"never red {len(leads) - len(reds)}, red without amber {sudden})", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
