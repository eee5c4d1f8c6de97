"""``lru export-mcap``: a recording as MCAP with the Foxglove schemas (Foxglove, Lichtblick)."""

from __future__ import annotations

import argparse
import sys

NAME = "export-mcap"
HELP = (
    "Export a v1 recording to MCAP with the Foxglove schemas (scans, pose, transforms, IMU, "
    "status, events, truth; --detections adds the landmarks) to open in Foxglove or Lichtblick."
)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("recording", metavar="REC.sqlite", help="v1 recording")
    parser.add_argument("--out", required=True, metavar="REC.mcap", help="MCAP file to write")
    parser.add_argument(
        "--from",
        dest="t_from",
        type=float,
        metavar="S",
        help="start of the window, s after the recording's first sample (default: its start)",
    )
    parser.add_argument(
        "--to",
        dest="t_to",
        type=float,
        metavar="S",
        help="end of the window, s after the recording's first sample (default: its end)",
    )
    parser.add_argument(
        "--detections",
        action="store_true",
        help="re-run the pipeline and add /landmarks (lines and pillars it detected)",
    )
    parser.add_argument("--config", help="TOML for the --detections re-run (default: built-in)")
    parser.add_argument(
        "--compression",
        choices=("lz4", "zstd", "none"),
        default="lz4",
        help="MCAP chunk compression (default: lz4, the fastest to write)",
    )


def run(args: argparse.Namespace) -> int:
    from ..config import ConfigError, load_config
    from ..export import export_mcap
    from ..recording import RecordingError

    try:
        config = load_config(args.config) if args.detections else None
        summary = export_mcap(
            args.recording,
            args.out,
            t_from=args.t_from,
            t_to=args.t_to,
            detections=args.detections,
            config=config,
            compression=args.compression,
        )
    except (ConfigError, RecordingError, OSError) as err:
        print(f"lru export-mcap: {err}", file=sys.stderr)
        return 2
    total = sum(summary.messages.values())
    topics = ", ".join(f"{topic} {n}" for topic, n in sorted(summary.messages.items()))
    print(
        f"{total} messages ({topics}) from {summary.data_duration_s:.1f} s of data in "
        f"{summary.wall_time_s:.2f} s ({summary.real_time_factor:.3g}x real time); "
        f"poses from {summary.pose_source} -> {args.out}"
    )
    for note in summary.notes:
        print(f"note: {note}")
    if summary.problems:
        print(
            f"lru export-mcap: exported what was readable; {summary.problem_count} problem(s), "
            "left out:",
            file=sys.stderr,
        )
        for problem in summary.problems:
            print(f"  {problem}", file=sys.stderr)
    return 0 if total > 0 else 1
