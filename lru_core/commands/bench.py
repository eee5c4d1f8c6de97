"""``lru bench``: time per stage and per laser update on recordings, with a peer ICP."""

from __future__ import annotations

import argparse
import sys

NAME = "bench"
HELP = (
    "Time every pipeline stage and each laser update on recordings (default: a simulated "
    "jacket scenario), and a plain scipy ICP on the same point sets as a ratio."
)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("recordings", nargs="*", help="v1 recordings; none = simulate --scenario")
    parser.add_argument("--scenario", default="default", help="scenario simulated when no file")
    parser.add_argument("--duration", type=float, default=30.0)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--config", help="TOML overriding the defaults")
    parser.add_argument(
        "--peer", choices=("kiss-icp",), default=None,
        help="also run this peer on the same horizontal scans in the same process and print "
        "our figures as ratios to it (kiss-icp: pip install 'lru[bench]')",
    )


def run(args: argparse.Namespace) -> int:
    from ..config import ConfigError, load_config
    from ..evaluation.bench import bench, format_bench, format_peer
    from ..evaluation.peer_kiss_icp import KissIcpPeer, kiss_icp_available
    from ..recording import RecordingError
    from ..sources import InMemorySource, RecordingSource

    if args.peer == "kiss-icp" and not kiss_icp_available():
        print(
            "lru bench: --peer kiss-icp needs the kiss-icp package: pip install 'lru[bench]'",
            file=sys.stderr,
        )
        return 2
    try:
        config = load_config(args.config)
        if args.recordings:
            sources = [(p, RecordingSource(p)) for p in args.recordings]
        else:
            from ..sim import simulate

            sim = simulate(args.scenario, args.duration, seed=args.seed)
            samples = list(sim.iter_samples())
            sources = [(f"simulated {args.scenario} {args.duration:g} s", InMemorySource(sim.rig, samples))]
        for label, source in sources:
            peer = KissIcpPeer("horizontal") if args.peer == "kiss-icp" else None
            result = bench(source, config.pipeline, peer=peer)
            print(format_bench(result, label))
            if peer is not None:
                print(format_peer(result, peer.run))
    except (ConfigError, RecordingError, OSError) as err:
        print(f"lru bench: {err}", file=sys.stderr)
        return 2
    return 0
