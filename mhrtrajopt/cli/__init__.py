"""Command-line interface: ``mhrtrajopt <command> ...``.

Each command lives in its own module ``mhrtrajopt.cli.<command>`` exposing
``register(subparsers)`` and ``run(args) -> int``; the commands only parse
arguments, call one library function and print or write its result.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from typing import Sequence

__all__ = ["main", "COMMANDS"]

#: Command modules, in the order ``--help`` lists them.
COMMANDS = ("simulate", "solve", "calibrate", "compare", "map", "tune", "design", "reproduce")


def build_parser() -> argparse.ArgumentParser:
    from mhrtrajopt import __version__

    parser = argparse.ArgumentParser(
        prog="mhrtrajopt",
        description="Trajectory optimisation, simulation and control design for rotor-assisted hopping robots.",
    )
    parser.add_argument("--version", action="version", version=f"mhrtrajopt {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name in COMMANDS:
        module = importlib.import_module(f"mhrtrajopt.cli.{name}")
        cmd = module.register(sub)
        cmd.set_defaults(_run=module.run)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``mhrtrajopt`` command."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args._run(args) or 0)
    except (ValueError, TypeError, FileNotFoundError) as err:
        print(f"mhrtrajopt {args.command}: error: {err}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
