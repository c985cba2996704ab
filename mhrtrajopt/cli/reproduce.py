"""``mhrtrajopt reproduce``: regenerate every analysis and compare with the paper's published numbers."""

from __future__ import annotations

import argparse
from pathlib import Path

__all__ = ["register", "run"]


def register(sub) -> argparse.ArgumentParser:
    """Add the ``reproduce`` command to the ``mhrtrajopt`` subparsers; returns its parser.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The subparsers of the ``mhrtrajopt`` parser.

    Returns
    -------
    argparse.ArgumentParser
    """
    from mhrtrajopt.paper.registry import SECTIONS

    p = sub.add_parser(
        "reproduce", help="regenerate every analysis and write REPORT.md against the paper's numbers",
        description="Run every analysis of the toolbox (design, simulations, calibration, Fig. 2a/2b/3/5/7, "
                    "the optimal frontier, the savings on the calibrated robots and the climb against the best "
                    "prescribed strategy, the optimiser on the shipped problems, the tuned controller, and the "
                    "validation: leave-one-out cross-validation of the calibration and the sensitivity of every "
                    "close or differing row) and write OUT/REPORT.md (each published number of the paper against "
                    "the toolbox's, fitted or held out, with the difference and why), OUT/paper_comparison.csv, "
                    "OUT/reproduce.json, OUT/timings.json, OUT/calibration/ and OUT/reproduce/<section>/. The full "
                    "run takes about a minute on 2 cores.")
    p.add_argument("--out", type=Path, default=Path("results"), help="output folder (default results)")
    p.add_argument("--quick", action="store_true", help="tiny grids (about a minute; for tests)")
    p.add_argument("--workers", type=int, default=None,
                   help="worker processes (default 2 for the full run, 1 with --quick)")
    p.add_argument("--section", action="append", choices=SECTIONS, metavar="NAME",
                   help=f"run only this section (repeatable): {', '.join(SECTIONS)}")
    return p


def run(args: argparse.Namespace) -> int:
    """Run ``mhrtrajopt reproduce`` with the parsed ``args``; returns the exit status.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line.

    Returns
    -------
    int
        The exit status (see :mod:`mhrtrajopt.cli`).
    """
    from mhrtrajopt.paper.run import reproduce
    from mhrtrajopt.io import check_output_dir

    check_output_dir(args.out, "--out")
    workers = args.workers if args.workers is not None else (1 if args.quick else 2)
    if workers < 1:
        raise ValueError(f"--workers = {workers} is not allowed: it must be >= 1")
    result = reproduce(args.out, quick=args.quick, workers=workers, sections=args.section, progress=print)
    c = result.counts()
    print(f"{len(result.rows)} published values: {c['match']} match, {c['close']} close, {c['differs']} differ, "
          f"{c['n/a']} n/a, {c['not run']} not run; total {result.total_time:.0f} s")
    print(f"wrote {result.paths['report']}")
    return 0 if result.ok else 1
