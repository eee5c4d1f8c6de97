"""Time the laser front end per stage on synthetic LMS511 scans (issue 3 speed target).

Pillars (r = 0.18 m at 8–11 m) and a wall, 7 mm range noise, 1 mm quantisation, mixed
pixels, 1141 beams at 1/6°, and a vessel rolling, pitching, heaving and surging. Each scan
goes through :class:`lru_core.scan_matching.ScanMatcher` (preprocess → landmarks →
association → matching → PoseMeasurement), seeded with the truth plus prediction noise.

    .venv/bin/python scripts/bench_scan_matching.py [--scans 1000] [--thesis]

Prints median / p99 / max per stage and in total (µs), and the measurement errors.
"""

from __future__ import annotations

import argparse
import gc
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from tests.helpers.scan_scenes import pillar_field_scene, render_scan, static_pose  # noqa: E402

from lru_core.config.pipeline import PipelineConfig  # noqa: E402
from lru_core.scan_matching import ScanMatcher, ScanPrior  # noqa: E402
from lru_core.types import default_rig  # noqa: E402


def _poses(n: int, rate: float = 25.0):
    t = np.arange(n) / rate
    pos = np.column_stack([0.5 * np.sin(2 * np.pi * 0.1 * t), 0.3 * np.sin(2 * np.pi * 0.07 * t),
                           0.8 * np.sin(2 * np.pi * 0.12 * t)])
    rpy = np.column_stack([np.deg2rad(5) * np.sin(2 * np.pi * 0.11 * t),
                           np.deg2rad(3) * np.sin(2 * np.pi * 0.09 * t),
                           np.deg2rad(1) * np.sin(2 * np.pi * 0.05 * t)])
    vel = np.gradient(pos, axis=0) * rate
    return t, pos, rpy, vel


def _kf_update_proxy(z, h, r, x, p):
    """A 15-state Kalman measurement update with (z, H, R), as a stand-in for the filter."""
    h15 = np.zeros((h.shape[0], 15))
    h15[:, :6] = h
    s = h15 @ p @ h15.T + r
    k = np.linalg.solve(s, h15 @ p).T
    x = x + k @ (z - h15 @ x)
    p = (np.eye(15) - k @ h15) @ p
    return x, p


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scans", type=int, default=1000, help="scans to time (default 1000)")
    ap.add_argument("--thesis", action="store_true", help="thesis mode (point-to-point ICP)")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()

    rig = default_rig()
    cfg = PipelineConfig()
    if args.thesis:
        cfg = cfg.model_copy(update={"icp": cfg.icp.model_copy(update={"matching": "thesis"})})
    scene = pillar_field_scene()
    rng = np.random.default_rng(args.seed)
    t, pos, rpy, vel = _poses(args.scans + 1)
    print(f"rendering {args.scans + 1} scans ...", flush=True)
    scans = [
        render_scan(scene, rig.scanners["horizontal"], static_pose(pos[k], rpy[k]), t0=t[k],
                    rng=rng, mixed_pixel_prob=0.3)
        for k in range(len(t))
    ]
    priors = [
        ScanPrior(t[k], pos[k] + rng.normal(0, 0.01, 3), rpy[k] + [0, 0, rng.normal(0, 2e-3)],
                  vel[k], np.zeros(3), converged=True)
        for k in range(len(t))
    ]
    priors[0] = ScanPrior(t[0], pos[0], rpy[0], vel[0], np.zeros(3))
    matcher = ScanMatcher(cfg, rig, "horizontal")
    matcher.process(scans[0], priors[0])  # reference (also compiles / loads the kernels)
    warm = ScanMatcher(cfg, rig, "horizontal")
    for k in range(min(20, args.scans)):
        warm.process(scans[k], priors[k])
    x, p = np.zeros(15), np.eye(15) * 1e-2

    gc.collect()
    gc.freeze()
    stages = []
    totals = []
    errors = []
    kf = []
    n_none = 0
    for k in range(1, len(t)):
        t0 = time.perf_counter()
        res = matcher.process(scans[k], priors[k])
        t1 = time.perf_counter()
        if res.measurement is not None:
            m = res.measurement
            x, p = _kf_update_proxy(m.z, m.H, m.R, x, p)
            t2 = time.perf_counter()
            kf.append(t2 - t1)
            if m.z.shape[0] == 3:
                errors.append(m.z - [pos[k, 0], pos[k, 1], rpy[k, 2]])
        else:
            n_none += 1
        totals.append(t1 - t0)
        tm = res.timings
        stages.append([tm.preprocess, tm.landmarks, tm.association, tm.matching])

    us = 1e6
    st = np.array(stages) * us
    rows = [("preprocess", st[:, 0]), ("landmarks", st[:, 1]), ("association", st[:, 2]),
            ("matching+measurement", st[:, 3]), ("process() total", np.array(totals) * us),
            ("kf update (proxy)", np.array(kf) * us),
            ("per laser update", np.array(totals[: len(kf)]) * us + np.array(kf) * us)]
    mode = "thesis (point-to-point ICP)" if args.thesis else "landmark map (point-to-landmark)"
    print(f"\n{len(totals)} scans, mode: {mode}, {scans[1].count} beams")
    print(f"{'stage':<24}{'median µs':>12}{'p99 µs':>12}{'max µs':>12}")
    for name, v in rows:
        print(f"{name:<24}{np.median(v):>12.0f}{np.percentile(v, 99):>12.0f}{v.max():>12.0f}")
    if errors:
        e = np.abs(np.array(errors))
        print(f"\nmeasurement |error| (3-row scans: {len(e)}, none: {n_none}):")
        axes = (("x", 0, "mm", 1e3), ("y", 1, "mm", 1e3), ("yaw", 2, "deg", np.rad2deg(1)))
        for name, col, unit, f in axes:
            print(f"  {name:<4} median {np.median(e[:, col]) * f:7.3f} {unit}   "
                  f"p95 {np.percentile(e[:, col], 95) * f:7.3f}   max {e[:, col].max() * f:7.3f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
