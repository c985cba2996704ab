"""``mhrtrajopt solve``: the minimum-energy thrust schedule of a problem file."""

from __future__ import annotations

import argparse
from pathlib import Path

__all__ = ["register", "run"]


def register(sub) -> argparse.ArgumentParser:
    """Add the ``solve`` command to the ``mhrtrajopt`` subparsers; returns its parser."""
    p = sub.add_parser("solve", help="optimise the thrust schedule of a problem file (multi-phase collocation)",
                       description="Solve a hop problem with IPOPT, re-simulate the optimum and write "
                                   "solution.json, a CSV per phase, figures and an animation.")
    p.add_argument("problem", type=Path, help="problem .toml file (see problems/)")
    p.add_argument("--out", type=Path, default=None, help="output folder (default out/<problem name>)")
    p.add_argument("--no-animation", action="store_true", help="skip the GIF")
    p.add_argument("--no-compare", action="store_true", help="skip the prescribed-strategy comparison")
    p.add_argument("--save-failed", action="store_true", help="write solution.json (marked failed) on failure")
    p.add_argument("--heights", default=None, metavar="H1,H2,...",
                   help="also trace the efficiency curve over these heights [m] (periodic problems)")
    return p


def run(args: argparse.Namespace) -> int:
    """Run ``mhrtrajopt solve`` with the parsed ``args``; returns the exit status."""
    from mhrtrajopt.ocp.report import solve_problem_file

    return solve_problem_file(
        args.problem, out=args.out, animation=not args.no_animation, compare=not args.no_compare,
        save_failed=args.save_failed,
        heights=None if args.heights is None else [float(h) for h in args.heights.split(",") if h.strip()],
    )
