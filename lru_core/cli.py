"""The ``lru`` console command. Each subcommand lives in :mod:`lru_core.commands`.

A command module exposes ``NAME``, ``HELP``, ``add_arguments(parser)`` and ``run(args) -> int``
and keeps heavy imports inside ``run`` so that ``lru --help`` stays fast.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from importlib.metadata import entry_points

# One line per subcommand module under lru_core/commands/.
COMMAND_MODULES = [
    "simulate",
    "replay",
    "evaluate",
    "bench",
    "import_capture",
    "run",
]

ENTRY_POINT_GROUP = "lru.commands"
"""Subcommands other packages of the project add (``lru console`` from ``backend``): an entry
point names a module with the same four names, so lru_core never imports it by name."""


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="lru",
        description="LiDAR Reference Unit: vessel motion relative to an offshore target.",
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    modules = [importlib.import_module(f"lru_core.commands.{m}") for m in COMMAND_MODULES]
    modules += [ep.load() for ep in entry_points(group=ENTRY_POINT_GROUP)]
    for module in modules:
        p = sub.add_parser(module.NAME, help=module.HELP, description=module.HELP)
        module.add_arguments(p)
        p.set_defaults(_run=module.run)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return int(args._run(args) or 0)
    except KeyboardInterrupt:
        return 130


if __name__ == "__main__":
    sys.exit(main())
