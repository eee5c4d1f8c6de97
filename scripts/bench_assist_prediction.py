"""Compare the assist's extreme predictors (``envelope`` and ``envelope_trend``) on truth.

Usage: ``python scripts/bench_assist_prediction.py [--seeds 0 1 2 3 4] [--step 1.0]``.

For each scenario (the three assist scenarios plus the default sea with its slow wander, and
the JONSWAP sea without drift) and sea seed, the required joints are computed from the exact
motion at 10 Hz for a fixed landing point. Every ``--step`` seconds each predictor looks at
the last ``envelope_window_s`` and predicts the joint's range over the next ``warn_s``; this is
compared with the range the joint really covers then. Printed per predictor and scenario:

* miss: per joint, the fraction of predictions the true range leaves (by more than 1 mm /
  0.01°) — a false calm; lower is better;
* short: by how much, on average, in % of the joint's range (the size of the false calm);
* over: the mean width the prediction adds beyond the true range, in % of the joint's range
  — the room for false alarms; lower is better at equal miss;
* lead: the amber lead before red of the full assist on the scenario (s; ≥ warn_s wanted).
"""

from __future__ import annotations

import argparse

import numpy as np

from lru_core.assist.evaluation import run_assist_on_truth
from lru_core.assist.gangway import GangwayModel, inverse_kinematics_batch
from lru_core.assist.prediction import PREDICTORS, predict_extremes
from lru_core.config.assist import AssistConfig
from lru_core.sim import load_scenario, scenario_from_dict
from lru_core.sim.motions import ReferencedMotion

CASES = [
    ("assist_drift_away", (7.82, 1.25, 3.0), "telescope"),
    ("assist_yaw_drift", (8.8, -3.0, 4.3), "slew"),
    ("assist_sea_growth", (7.82, 1.25, 3.3), "luff"),
    ("default", (7.82, 1.25, 3.0), None),
    ("jonswap", (7.82, 1.25, 3.0), None),
]
TOL = np.array([1e-3, np.deg2rad(0.01), np.deg2rad(0.01), np.deg2rad(0.01)])


def _with_seed(name: str, seed: int):
    scenario = load_scenario(name)
    import tomllib

    data = tomllib.loads(scenario.source_toml)
    data["motion"]["seed"] = seed
    return scenario_from_dict(data, name, scenario.base_dir)


def prediction_scores(scenario, point, cfg: AssistConfig, step_s: float, method: str):
    model = GangwayModel.from_config(cfg.gangway)
    motion = ReferencedMotion.at(scenario.build_motion(np.random.default_rng(0)), 0.0)
    rate = cfg.history_rate_hz
    t = np.arange(0.0, scenario.duration_s, 1.0 / rate)
    s = motion.state(t)
    q = inverse_kinematics_batch(model, s.position, s.rpy, np.asarray(point))
    window = int(cfg.envelope_window_s * rate)
    ahead = int(cfg.warn_s * rate)
    misses, short, over, count = np.zeros(4), np.zeros(4), np.zeros(4), 0
    for i in range(window, len(t) - ahead, int(step_s * rate)):
        low, high = predict_extremes(t[i - window : i + 1], q[i - window : i + 1], t[i],
                                     cfg.warn_s, method)
        future = q[i : i + ahead + 1]
        true_low, true_high = future.min(axis=0), future.max(axis=0)
        misses += (true_high > high + TOL) | (true_low < low - TOL)
        short += (np.maximum(true_high - high, 0) + np.maximum(low - true_low, 0)) / model.span
        over += (np.maximum(high - true_high, 0) + np.maximum(true_low - low, 0)) / model.span
        count += 1
    n = max(count, 1)
    return 100.0 * misses / n, 100.0 * short / n, 100.0 * over / n, count


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2, 3, 4])
    parser.add_argument("--step", type=float, default=1.0)
    parser.add_argument("--no-lead", action="store_true", help="skip the full-assist lead runs")
    args = parser.parse_args()
    print("per joint (telescope luff slew roll): miss = % of predictions the true range leaves;")
    print("short / over = mean shortfall / excess of the predicted range, % of the joint's range")
    print(f"{'scenario':19s} {'predictor':15s} {'miss %':>23s}  {'short %':>23s}  {'over %':>23s}  lead s")
    for name, point, joint in CASES:
        for method in PREDICTORS:
            cfg = AssistConfig(predictor=method, summary_period_s=60.0)
            rows, leads, n = [], [], 0
            for seed in args.seeds:
                scenario = _with_seed(name, seed)
                *scores, c = prediction_scores(scenario, point, cfg, args.step, method)
                rows.append(scores)
                n += c
                if joint is not None and not args.no_lead:
                    run = run_assist_on_truth(scenario, point, cfg, rate_hz=5.0, seed=seed)
                    leads.append(run.lead_s(joint))
            miss, short, over = np.mean(rows, axis=0)
            reds = [v for v in leads if v is not None]
            lead = "-" if not leads else (f"{min(reds):.1f} (worst)" if reds else "never red")
            if reds and len(reds) < len(leads):
                lead += f", {len(leads) - len(reds)} seeds never red"
            fmt = lambda v: " ".join(f"{x:5.1f}" for x in v)  # noqa: E731
            print(f"{name:19s} {method:15s} {fmt(miss)}  {fmt(short)}  {fmt(over)}  {lead}")
        print(f"{'':35s}({n} predictions over seeds {args.seeds})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
