"""``lru evaluate``: the thesis's cases and occlusions against truth, ours beside the thesis."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

NAME = "evaluate"
HELP = (
    "Simulate and replay the thesis cases (tables 6.1/6.2, JONSWAP, person, occlusions) with "
    "our configuration and the thesis configuration; print error and timing tables, write box "
    "plots and a markdown report."
)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--duration", type=float, default=40.0, help="seconds per case")
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--out", default="out/evaluate", help="folder for PNGs and report.md")
    parser.add_argument("--config", help="TOML overriding our configuration")
    parser.add_argument("--cases", help="comma-separated case names (default: all)")
    parser.add_argument("--no-thesis", action="store_true", help="skip the thesis configuration")
    parser.add_argument("--workers", type=int, default=2, help="parallel processes")
    parser.add_argument(
        "--error-patterns", type=int, default=0, metavar="N",
        help="also run each case (ours) with N other systematic range-error patterns",
    )
    parser.add_argument(
        "--population", type=int, default=0, metavar="N",
        help="instead of the cases: N random platforms (lru_core.sim.population, seeded by "
        "--seed) in each sea, our configuration; report the distribution and the worst",
    )
    parser.add_argument(
        "--seas", type=int, default=2, choices=(1, 2), help="seas per platform (--population)"
    )


def run(args: argparse.Namespace) -> int:
    from ..config import ConfigError, load_config
    from ..evaluation.cases import CASES, error_pattern_variants, run_all, thesis_config
    from ..evaluation.report import (
        box_plots,
        markdown_report,
        normalised_table,
        pattern_table,
        results_table,
        timing_summary,
    )

    try:
        configs = {"ours": load_config(args.config)}
        if not args.no_thesis:
            configs["thesis"] = thesis_config()
    except ConfigError as err:
        print(f"lru evaluate: {err}", file=sys.stderr)
        return 2
    cases = CASES
    if args.cases:
        wanted = [c.strip() for c in args.cases.split(",")]
        known = {c.name: c for c in CASES}
        unknown = [w for w in wanted if w not in known]
        if unknown:
            print(f"lru evaluate: unknown case(s) {unknown}; known: {list(known)}", file=sys.stderr)
            return 2
        cases = tuple(known[w] for w in wanted)
    if args.population < 0:
        print("lru evaluate: --population must be >= 0", file=sys.stderr)
        return 2
    if args.population:
        return _run_population(args, configs["ours"])
    if args.error_patterns < 0:
        print("lru evaluate: --error-patterns must be >= 0", file=sys.stderr)
        return 2
    results = run_all(configs, args.duration, args.seed, cases, workers=args.workers)
    variants = run_all(
        {"ours": configs["ours"]}, args.duration, args.seed,
        error_pattern_variants(cases, args.error_patterns), workers=args.workers,
    ) if args.error_patterns else []
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    print(results_table(results))
    print(normalised_table(results))
    if variants:
        print(pattern_table(variants))
    for name in configs:
        print(timing_summary(results, name))
    figures = box_plots(results, out)
    command = "lru evaluate " + " ".join(sys.argv[2:]) if len(sys.argv) > 2 else "lru evaluate"
    (out / "report.md").write_text(
        markdown_report(results, figures, command, args.duration, args.seed, variants),
        encoding="utf-8",
    )
    print(f"report: {out / 'report.md'}; figures: {', '.join(str(p) for p in figures)}")
    return 0


def _run_population(args: argparse.Namespace, config) -> int:
    import time

    from ..evaluation.population import (
        population_summary,
        run_population,
        runs_table,
        write_platform_files,
    )

    started = time.perf_counter()
    out = Path(args.out)
    files = write_platform_files(args.seed, args.population, out / "population", args.duration)
    runs = run_population(
        config, args.population, args.seed, args.duration, seas=args.seas, workers=args.workers
    )
    summary = population_summary(runs, args.seed, args.duration, files_dir=files)
    table = runs_table(runs)
    elapsed = time.perf_counter() - started
    print(summary)
    print()
    print(table)
    print(f"{len(runs)} runs in {elapsed:.0f} s with {args.workers} worker(s)")
    command = "lru evaluate " + " ".join(sys.argv[2:]) if len(sys.argv) > 2 else "lru evaluate"
    report = out / "population.md"
    report.write_text(
        f"# LRU evaluation on a random population\n\nCommand: `{command}`\n\n{summary}\n\n"
        f"Every run:\n\n{table}\n",
        encoding="utf-8",
    )
    print(f"report: {report}")
    return 0
