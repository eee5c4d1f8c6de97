"""The laser yaw's scatter on a wall behind posts, with line merging on and off (issue 11).

Settings: the default (collinear map lines merged; detection keeps RANSAC's pieces), merging in
detection too (`landmarks.line_merge.in_detection`), and no merging at all with 3 or 10 line
searches.

A 20 m wall at 13 m behind eleven thin posts and two legs returns in ~10 pieces. A static body,
so every measured yaw is error. Prints, per setting, the number of map lines, the sd and the
largest |yaw| over the scans (deterministic: seeded scans, no timing).

    .venv/bin/python scripts/bench_wall_pieces.py --scans 100
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from lru_core.config.landmarks import LineMergeConfig  # noqa: E402
from lru_core.config.pipeline import PipelineConfig  # noqa: E402
from lru_core.landmarks.types import LandmarkKind  # noqa: E402
from lru_core.scan_matching import ScanMatcher, ScanPrior  # noqa: E402
from lru_core.types import default_rig  # noqa: E402
from tests.helpers.scan_scenes import Pillar, Scene, Wall, render_scan, static_pose  # noqa: E402


def scene() -> Scene:
    posts = [Pillar(8.0, y, 0.05) for y in np.arange(-5.0, 5.1, 1.0)]
    return Scene(posts + [Pillar(9.0, -2.0, 0.4), Pillar(9.5, 3.0, 0.3),
                          Wall(13.0, -10.0, 13.0, 10.0)])


def run(cfg: PipelineConfig, scans: int, seed: int) -> tuple[int, np.ndarray]:
    rig = default_rig()
    matcher = ScanMatcher(cfg, rig, "horizontal")
    rng = np.random.default_rng(seed)
    yaws = []
    for k in range(scans):
        scan = render_scan(scene(), rig.scanners["horizontal"], static_pose(), t0=0.04 * k,
                           rng=rng, mixed_pixel_prob=0.5)
        res = matcher.process(scan, ScanPrior(scan.t, np.zeros(3), np.zeros(3), converged=True))
        if k and res.measurement is not None and 2 in res.measurement.angular_rows:
            yaws.append(res.measurement.z[2])
    lines = sum(lm.kind is LandmarkKind.LINE for lm in matcher.map.landmarks)
    return lines, np.rad2deg(np.array(yaws))


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scans", type=int, default=100)
    parser.add_argument("--seed", type=int, default=3)
    args = parser.parse_args()
    base = PipelineConfig()
    lm = base.landmarks
    # Pieces: no merging in detection, and (a 1e-6° angle tolerance) none in the map.
    no_merge = LineMergeConfig(angle_deg=1e-6)
    detection_merge = LineMergeConfig(in_detection=True)
    settings = {
        "map merging (default)": base,
        "detection and map merging": base.model_copy(update={"landmarks": lm.model_copy(
            update={"line_merge": detection_merge})}),
        "pieces, line.max_count 3": base.model_copy(update={"landmarks": lm.model_copy(
            update={"line_merge": no_merge})}),
        "pieces, line.max_count 10": base.model_copy(update={"landmarks": lm.model_copy(
            update={"line_merge": no_merge,
                    "line": lm.line.model_copy(update={"max_count": 10})})}),
    }
    print("| setting | map lines | yaw sd ° | max |yaw| ° | scans |")
    print("|---|---|---|---|---|")
    for name, cfg in settings.items():
        lines, yaws = run(cfg, args.scans, args.seed)
        print(f"| {name} | {lines} | {np.std(yaws):.4f} | {np.abs(yaws).max():.4f} | "
              f"{yaws.size} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
