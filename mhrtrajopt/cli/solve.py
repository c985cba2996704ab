"""``mhrtrajopt solve``: the minimum-energy thrust schedule of a problem file."""

from __future__ import annotations

import argparse
from pathlib import Path

from mhrtrajopt.errors import InvalidInput

__all__ = ["register", "run", "parse_heights"]


def register(sub) -> argparse.ArgumentParser:
    """Add the ``solve`` command to the ``mhrtrajopt`` subparsers; returns its parser.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The subparsers of the ``mhrtrajopt`` parser.

    Returns
    -------
    argparse.ArgumentParser
    """
    p = sub.add_parser("solve", help="optimise the thrust schedule of a problem file (multi-phase collocation)",
                       description="Solve a hop problem with IPOPT, re-simulate the optimum and write "
                                   "solution.json, a CSV per phase and figures (and, with --animation, hop.gif). "
                                   "Exit status 0 only "
                                   "when the optimum converged and passed every verification check; 1 when the "
                                   "solve or the verification failed (status 'failed' or 'verification_failed').")
    p.add_argument("problem", type=Path, help="problem .toml file (see problems/)")
    p.add_argument("--out", type=Path, default=None, help="output folder (default out/<problem name>)")
    anim = p.add_mutually_exclusive_group()
    anim.add_argument("--animation", action="store_true",
                      help="also write hop.gif, an animation of the hop (a few seconds more)")
    anim.add_argument("--no-animation", action="store_true",
                      help="no animation (the default; kept for older scripts)")
    p.add_argument("--no-compare", action="store_true", help="skip the prescribed-strategy comparison")
    p.add_argument("--save-failed", action="store_true", help="write solution.json (marked failed) on failure")
    p.add_argument("--heights", default=None, metavar="H1,H2,...",
                   help="also trace the efficiency curve over these heights [m] (periodic problems)")
    p.add_argument("--verbose", action="store_true", help="print IPOPT's iteration lines (print_level 5)")
    return p


def parse_heights(text: str) -> list[float]:
    """``--heights`` as a list of numbers [m]; InvalidInput naming the option for anything else.

    Parameters
    ----------
    text : str
        Comma-separated heights, e.g. ``1,1.5,2``.

    Returns
    -------
    list of float
        Heights [m].

    Raises
    ------
    InvalidInput
        An item is not a number.
    """
    items = [item.strip() for item in text.split(",")]
    heights = []
    for item in items:
        try:
            heights.append(float(item))
        except ValueError:
            raise InvalidInput(f"--heights {text!r}: {item!r} is not a number; give heights in m separated by "
                               "commas, e.g. --heights 1,1.5,2") from None
    return heights


def run(args: argparse.Namespace) -> int:
    """Run ``mhrtrajopt solve`` with the parsed ``args``; returns the exit status.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line.

    Returns
    -------
    int
        The exit status (see :mod:`mhrtrajopt.cli`).
    """
    from mhrtrajopt.io import check_output_dir
    from mhrtrajopt.ocp import load_problem
    from mhrtrajopt.ocp.solve_file import solve_problem_file

    problem = load_problem(args.problem)  # a missing, unreadable or bad problem file: refused before the solve
    default = Path("out") / problem.name if Path(problem.name).name == problem.name else Path("out")
    check_output_dir(args.out if args.out is not None else default, "--out")
    return solve_problem_file(
        args.problem, out=args.out, animation=args.animation, compare=not args.no_compare,
        save_failed=args.save_failed, heights=None if args.heights is None else parse_heights(args.heights),
        verbose=args.verbose,
    )
