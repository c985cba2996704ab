"""``mhrtrajopt map``: design maps (equilibrium, critical TWR, optimal frontier) as parallel, cached sweeps."""

from __future__ import annotations

import argparse
import sys
import textwrap
import warnings
from pathlib import Path

__all__ = ["register", "run"]

#: Failed cases listed on the terminal (all are in the CSV).
_SHOWN_FAILURES = 5


def _fill(text: str, indent: str = "") -> str:
    return textwrap.fill(text, width=79, initial_indent=indent, subsequent_indent=indent + "  " if indent else "")


def _statuses() -> str:
    """The epilog of ``map --help``: what each case status means per kind, and the exit status."""
    from mhrtrajopt.studies.map_kinds import MAP_KINDS

    lines = ["Case status (the status column of <kind>.csv):",
             _fill("ok: the case has its result.", "  "),
             _fill("infeasible: a physical result, not a failure: no solution exists for the case. Per kind:", "  ")]
    for name, spec in MAP_KINDS.items():
        meaning = spec.infeasible or "never (a failed solve does not prove that no solution exists)"
        lines.append(_fill(f"{name}: {meaning}.", "      "))
    lines += [_fill("failed: no result (a solver or a simulation failed, an error, a lost worker); the reason "
                    "column says why.", "  "),
              "",
              _fill("Exit status: 0 when no case failed; 1 when some did (the files are still written, "
                    "--retry-failed recomputes them); 2 for bad input, found before any case runs; 130 on "
                    "Ctrl-C (the finished cases stay in the cache, the interrupted ones are not recorded, the "
                    "same command resumes).")]
    return "\n".join(lines)


def register(sub) -> argparse.ArgumentParser:
    """Add the ``map`` command to the ``mhrtrajopt`` subparsers; returns its parser.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The subparsers of the ``mhrtrajopt`` parser.

    Returns
    -------
    argparse.ArgumentParser
    """
    from mhrtrajopt.studies.map_kinds import MAP_KINDS

    kinds = "; ".join(f"{name}: {spec.help}" for name, spec in MAP_KINDS.items())
    grids = "; ".join(f"{name}: {spec.grid_help}" for name, spec in MAP_KINDS.items())
    # argparse %-formats the help of arguments (hence %%), not a description or an epilog
    p = sub.add_parser("map", help=f"design maps over many cases ({', '.join(MAP_KINDS)})",
                       description=_fill("Run a design map as a parallel sweep with an on-disk cache and "
                                         "write <kind>.csv (one row per case), <kind>.json (inputs) and "
                                         "<kind>.png. " + kinds + "."),
                       epilog=_statuses(), formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("kind", choices=list(MAP_KINDS), help="map kind")
    p.add_argument("--robot", action="append", metavar="ROBOT",
                   help="preset R1|R2 or a robot .toml file; repeat for several (default: R1 R2 for "
                        "equilibrium, R1 for critical and frontier)")
    p.add_argument("--grid", metavar="GRID", help=grids.replace("%", "%%"))
    p.add_argument("--workers", type=int, metavar="N", help="worker processes (default: all CPUs; 1: serial)")
    p.add_argument("--out", type=Path, default=Path("out/map"), help="output folder (default out/map)")
    p.add_argument("--cache", type=Path, metavar="DIR",
                   help="per-case cache folder (default OUT/cache); a re-run recomputes only missing cases")
    p.add_argument("--no-cache", action="store_true", help="do not read or write the per-case cache")
    p.add_argument("--retry-failed", action="store_true",
                   help="recompute the cases cached as failed instead of reusing them (infeasible cases are "
                        "results and are reused)")
    p.add_argument("--ideal-motors", action="store_true", help="motor lag 0 for every robot (the paper's model)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    return p


def _show_warning(message, category, filename, lineno, file=None, line=None) -> None:
    print(f"mhrtrajopt map: warning: {message}", file=sys.stderr)


def run(args: argparse.Namespace) -> int:
    """Run ``mhrtrajopt map`` with the parsed ``args``; returns the exit status.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line.

    Returns
    -------
    int
        The exit status (see :mod:`mhrtrajopt.cli`).
    """
    from mhrtrajopt.errors import InvalidInput
    from mhrtrajopt.sweep.pools import _available_cpus, start_worker_server

    if args.workers is not None and args.workers < 1:
        raise InvalidInput(f"--workers: workers = {args.workers} is not allowed: give a number of processes >= 1 "
                           "(1: serial)")
    if (args.workers or _available_cpus()) > 1:
        start_worker_server()  # it imports the sweep modules while this process imports its own
    from mhrtrajopt.studies.maps import LongRunWarning, run_map
    from mhrtrajopt.sweep.engine import CacheWarning
    from mhrtrajopt.io import check_output_dir
    cache = None if args.no_cache else (args.cache if args.cache is not None else args.out / "cache")
    check_output_dir(args.out, "--out")  # before the sweep (also with --no-cache)
    if cache is not None:
        check_output_dir(cache, "--cache")
    with warnings.catch_warnings():
        for category in (CacheWarning, LongRunWarning):
            warnings.simplefilter("always", category)
        warnings.showwarning = _show_warning  # restored when the block ends
        result, paths = run_map(args.kind, robots=args.robot, grid=args.grid, ideal_motors=args.ideal_motors,
                                out_dir=args.out, workers=args.workers, cache_dir=cache,
                                progress=not args.no_progress, retry_failed=args.retry_failed)
    print(result.summary())
    for path in paths.values():
        print(f"wrote {path}")
    failures = result.failures()
    if not failures:
        return 0
    cached = sum(r.failed and r.cached for r in result.sweep)
    print(f"mhrtrajopt map: {len(failures)} of {len(result.sweep)} cases failed (no result"
          + (f"; {cached} of them from the cache" if cached else "") + "); the status and reason columns of "
          f"{paths.get('csv', result.kind + '.csv')} say why; --retry-failed recomputes them:", file=sys.stderr)
    for line in failures[:_SHOWN_FAILURES]:
        print(f"  {line}", file=sys.stderr)
    if len(failures) > _SHOWN_FAILURES:
        print(f"  ... and {len(failures) - _SHOWN_FAILURES} more", file=sys.stderr)
    return 1
