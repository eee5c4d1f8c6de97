"""Laser-only mode on simulated scenes: the same scans with and without the IMU.

Simulates a scenario, replays it once as recorded (IMU + laser) and once with every IMU
sample removed and the rig's IMU forgotten (laser-only: the thesis's single-LRF case), and
prints x, y and yaw errors against truth, and the share of outputs within 2 and 3 σ.

    python scripts/eval_laser_only.py [--scenario jonswap] [--duration 20] [--seed 3]
"""

from __future__ import annotations

import argparse

import numpy as np

from lru_core.config import load_config
from lru_core.evaluation.metrics import error_report
from lru_core.runner.replay import replay
from lru_core.sim import simulate
from lru_core.sources import InMemorySource
from lru_core.types import LaserScan, PoseStatus, Rig


def _coverage(result, truth) -> dict[str, tuple[float, float]]:
    """Share of OK outputs with |error| / σ within 2 and within 3, for x, y and yaw."""
    poses = [p for p in result.poses if p.status is PoseStatus.OK]
    t = np.array([p.t for p in poses])
    position, rpy = truth.interpolate(t)
    out = {}
    for name, axis in (("x", 0), ("y", 1), ("yaw", 5)):
        if axis < 3:
            err = np.array([p.position[axis] for p in poses]) - position[:, axis]
        else:
            err = np.angle(np.exp(1j * (np.array([p.rpy[2] for p in poses]) - rpy[:, 2])))
        z = np.abs(err) / np.sqrt([p.covariance[axis, axis] for p in poses])
        out[name] = (float(np.mean(z <= 2)), float(np.mean(z <= 3)))
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="jonswap")
    parser.add_argument("--duration", type=float, default=20.0)
    parser.add_argument("--seed", type=int, default=3)
    args = parser.parse_args()
    run = simulate(args.scenario, args.duration, seed=args.seed)
    samples = list(run.iter_samples())
    config = load_config().pipeline
    cases = {
        "imu+laser": InMemorySource(run.rig, samples),
        "laser-only": InMemorySource(
            Rig(scanners=run.rig.scanners, imus={}),
            [s for s in samples if isinstance(s, LaserScan)],
        ),
    }
    print(f"{args.scenario}, {args.duration:g} s, seed {args.seed}")
    print("mode        x cm p95/max   y cm p95/max   yaw ° p95/max   within 2σ / 3σ (x, y, yaw)")
    for name, source in cases.items():
        result = replay(source, config)
        truth = run.truth.rereferenced(result.reference_t)
        t, position, rpy = result.arrays()
        report = error_report(t, position, rpy, truth)
        ax = report.axes
        cover = _coverage(result, truth)
        print(
            f"{result.mode:<11} {100 * ax['x'].p95:5.2f} / {100 * ax['x'].max:5.2f}  "
            f"{100 * ax['y'].p95:5.2f} / {100 * ax['y'].max:5.2f}  "
            f"{ax['yaw'].p95:6.3f} / {ax['yaw'].max:6.3f}   "
            + ", ".join(f"{a:.2f}/{b:.2f}" for a, b in cover.values())
        )


if __name__ == "__main__":
    main()
