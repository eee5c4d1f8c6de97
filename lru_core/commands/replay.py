"""``lru replay``: run a recording through the pipeline and write the poses."""

from __future__ import annotations

import argparse
import sys

NAME = "replay"
HELP = "Replay a recording through the pipeline (causal, deterministic) and write poses as CSV."


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("recording", help="v1 recording (.sqlite)")
    parser.add_argument("--out", required=True, help="pose CSV to write")
    parser.add_argument("--config", help="TOML overriding the built-in defaults")
    parser.add_argument(
        "--write-poses", action="store_true", help="also store the poses in the recording"
    )


_MODES = {
    "imu+laser": "mode: IMU + laser (every axis fused)",
    "laser-only": (
        "mode: laser-only (no IMU in this recording): x, y and yaw from the horizontal "
        "scanner, z, roll and pitch not measured (flagged in the CSV's 'unmeasured' column)"
    ),
}


def run(args: argparse.Namespace) -> int:
    from ..config import ConfigError, load_config
    from ..recording import RecordingError, replace_poses
    from ..runner.replay import replay, write_pose_csv
    from ..sources import RecordingSource

    try:
        config = load_config(args.config)
        source = RecordingSource(args.recording)
        result = replay(source, config.pipeline)
        write_pose_csv(result.poses, args.out)
        if args.write_poses:
            replace_poses(args.recording, result.poses)
    except (ConfigError, RecordingError, OSError) as err:
        print(f"lru replay: {err}", file=sys.stderr)
        return 2
    print(_MODES[result.mode])
    if result.points_kept == 0 and result.points_dropped > 0:
        print(
            f"lru replay: warning: the bounding boxes dropped every point "
            f"({result.points_dropped}); set [[pipeline.preprocess.boxes]] for this scene",
            file=sys.stderr,
        )
    if not result.poses:
        counts = source.counts()
        if result.points_kept == 0 and result.points_dropped > 0:
            why = "the bounding boxes dropped every point"
        elif result.mode == "laser-only" and counts.get("laser_scans", 0) == 0:
            why = "it has no laser scans"
        elif result.mode == "laser-only":
            why = "no horizontal scanner's scan gave a pose"
        else:
            why = "the filter never initialised"
        print(f"lru replay: no poses from {args.recording}: {why}", file=sys.stderr)
        return 1
    lu = sorted(result.laser_update_s)
    median_ms = 1e3 * lu[len(lu) // 2] if lu else float("nan")
    print(
        f"{len(result.poses)} poses from {result.data_duration_s:.1f} s of data in "
        f"{result.wall_time_s:.2f} s ({result.real_time_factor:.1f}x real time, after a "
        f"{result.warm_up_s:.2f} s warm-up); "
        f"{len(lu)} laser updates, median {median_ms:.2f} ms -> {args.out}"
    )
    for event in result.events:
        print(f"recovery at t={event.t:.2f} s ({event.reason}): {event.message}")
    return 0
