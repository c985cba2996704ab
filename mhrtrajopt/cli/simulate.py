"""``mhrtrajopt simulate``: hop-by-hop hybrid simulation under a thrust strategy.

Exit status: 0 when every asked hop completed without a violation; 1 when the
simulation ended at a violation (the reason is printed, the results are still
written, marked with their termination); 2 for bad input, refused before any
work; 130 on Ctrl-C (the hops finished before it are written, marked
``interrupted``).

Long runs are bounded: at most ``MAX_HOPS`` hops, of which the first
``--series-hops`` keep their time series (about 0.1 MB per second simulated
at 1 ms spacing, in memory and again in ``timeseries.csv``); the per-hop
summary covers every hop. More than a few hops show a progress bar on stderr.
"""

from __future__ import annotations

import argparse
import math
import sys
import warnings
from pathlib import Path

__all__ = ["register", "run", "MAX_HOPS", "MAX_SERIES_HOPS", "DEFAULT_SERIES_HOPS"]

#: Most hops one ``simulate`` run may ask for [-] (a hop takes about 0.1 s; longer studies: the library).
MAX_HOPS = 10_000
#: Hops whose time series are kept by default, and at most [-].
DEFAULT_SERIES_HOPS = 50
MAX_SERIES_HOPS = 1_000
#: A progress bar is shown from this many hops on [-].
PROGRESS_MIN_HOPS = 4
#: Rows of the printed per-hop table (first and last half beyond it) [-].
TABLE_ROWS = 40


def register(sub) -> argparse.ArgumentParser:
    """Add the ``simulate`` command to the ``mhrtrajopt`` subparsers; returns its parser.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The subparsers of the ``mhrtrajopt`` parser.

    Returns
    -------
    argparse.ArgumentParser
    """
    p = sub.add_parser("simulate", help="simulate hops from a drop height under a prescribed strategy",
                       description="Simulate hops apex to apex and write simulation.json, timeseries.csv "
                                   "and simulation.png.",
                       epilog="Exit status: 0 every hop completed without a violation, 1 the simulation ended at "
                              "a violation (results still written), 2 bad input, 130 interrupted (the finished "
                              "hops are written).")
    p.add_argument("--robot", default="R1", help="preset R1|R2 or a robot .toml file (default R1)")
    p.add_argument("--drop-height", type=float, default=1.0, metavar="M", help="first apex foot clearance [m]")
    p.add_argument("--hops", type=int, default=3,
                   help=f"number of hops, 1 to {MAX_HOPS} (default 3)")
    p.add_argument("--strategy", default="C1",
                   help="thrust strategy: C0 none; C1 alpha_p over the whole rebound; C2 alpha_p while the rebound "
                        "vertical speed is >= --threshold; C3 alpha_p for --on-time after liftoff (default C1)")
    p.add_argument("--alpha-p", type=float, default=60.0, metavar="PCT",
                   help="prescribed rebound thrust-to-weight [%%] (default 60)")
    p.add_argument("--threshold", type=float, default=None, metavar="M/S",
                   help="C2 only: rebound vertical speed below which the thrust stops [m/s], > 0 (default 1.0)")
    p.add_argument("--on-time", type=float, default=None, metavar="S",
                   help="C3 only, required: thrust duration after liftoff [s], >= 0")
    p.add_argument("--theta0", type=float, default=0.0, metavar="DEG", help="leg angle at the first apex [deg]")
    p.add_argument("--series-hops", type=int, default=DEFAULT_SERIES_HOPS, metavar="N",
                   help=f"keep the time series (timeseries.csv, simulation.png, the phases in simulation.json) "
                        f"of the first N hops, 0 to {MAX_SERIES_HOPS} (default {DEFAULT_SERIES_HOPS}); the "
                        "summary covers every hop")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--out", type=Path, default=Path("out/simulate"), help="output folder")
    return p


def _check_args(args: argparse.Namespace):
    """The criterion and the strategy keywords, or :class:`InvalidInput` naming the option."""
    from mhrtrajopt.errors import InvalidInput
    from mhrtrajopt.sim.strategies import Criterion

    if not 1 <= args.hops <= MAX_HOPS:
        raise InvalidInput(
            f"--hops {args.hops} is not allowed: hops must lie in [1, {MAX_HOPS}] (a hop takes about 0.1 s and keeps "
            "about 0.1 MB of time series per second simulated); for longer studies call mhrtrajopt.sim.simulate "
            "with SimulationOptions(store_time_series=False, series_hops=0)")
    if not 0 <= args.series_hops <= MAX_SERIES_HOPS:
        raise InvalidInput(f"--series-hops {args.series_hops} is not allowed: it must lie in [0, {MAX_SERIES_HOPS}]")
    try:
        criterion = Criterion.parse(args.strategy)
    except ValueError as err:
        raise InvalidInput(f"--strategy: {err}") from None
    extra: dict[str, float] = {}
    if args.threshold is not None:
        if criterion is not Criterion.C2:
            raise InvalidInput(f"--threshold applies to --strategy C2 only, not {criterion.value}")
        if not (math.isfinite(args.threshold) and args.threshold > 0.0):
            raise InvalidInput(f"--threshold {args.threshold:g} m/s is not allowed: it must be a finite speed > 0 "
                               "(0 would be C1)")
        extra["threshold"] = args.threshold
    if args.on_time is not None and criterion is not Criterion.C3:
        raise InvalidInput(f"--on-time applies to --strategy C3 only, not {criterion.value}")
    if criterion is Criterion.C3:
        if args.on_time is None:
            raise InvalidInput("--strategy C3 needs --on-time S: the thrust duration after liftoff [s], >= 0")
        if not (math.isfinite(args.on_time) and args.on_time >= 0.0):
            raise InvalidInput(f"--on-time {args.on_time:g} s is not allowed: it must be a finite time >= 0")
        extra["on_time"] = args.on_time
    return criterion, extra


def _report(result, paths, args) -> None:
    for note in result.inputs.get("notes", []):
        print(f"note: {note}", file=sys.stderr)
    if len(result.hops) > args.series_hops:
        print(f"note: time series kept for the first {args.series_hops} of {len(result.hops)} hops "
              "(--series-hops); the summary in simulation.json covers every hop", file=sys.stderr)
    for path in paths.values():
        print(f"wrote {path}")


def run(args: argparse.Namespace) -> int:
    """Run ``mhrtrajopt simulate`` with the parsed ``args``; returns the exit status.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line.

    Returns
    -------
    int
        The exit status (see :mod:`mhrtrajopt.cli`).
    """
    from tqdm.auto import tqdm

    from mhrtrajopt.cli import EXIT_FAILED, EXIT_INTERRUPTED, EXIT_OK
    from mhrtrajopt.model import resolve_robot
    from mhrtrajopt.sim import SimulationOptions, simulate
    from mhrtrajopt.sim.simulator import SimulationInterrupted, SimulationWarning
    from mhrtrajopt.sim.strategies import make_strategy

    from mhrtrajopt.io import check_output_dir

    criterion, extra = _check_args(args)
    check_output_dir(args.out, "--out")  # before the simulation, not after it
    robot = resolve_robot(args.robot)
    policy = make_strategy(criterion, robot, alpha_p=args.alpha_p / 100.0, **extra)
    options = SimulationOptions(series_hops=args.series_hops)
    bar = tqdm(total=args.hops, desc="simulate", unit="hop", file=sys.stderr, dynamic_ncols=True,
               disable=args.no_progress or args.hops < PROGRESS_MIN_HOPS)

    def on_hop(hop) -> None:
        if hop.h_r is not None:
            bar.set_postfix_str(f"h_r = {hop.h_r:.4g} m", refresh=False)
        bar.update(1)

    interrupted = False
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", SimulationWarning)  # reported below from the result's notes
            result = simulate(robot, policy, args.drop_height, hops=args.hops, theta0=math.radians(args.theta0),
                              options=options, on_hop=on_hop)
    except SimulationInterrupted as stop:
        result, interrupted = stop.result, True
    finally:
        bar.close()
    print(result.summary_table(max_rows=TABLE_ROWS))
    print(f"termination: {result.termination}")
    paths = result.save(args.out)
    _report(result, paths, args)
    if interrupted:
        print(f"mhrtrajopt simulate: interrupted after {len(result.hops)} of {args.hops} hops; the finished hops "
              f"are in {args.out}, marked interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    if result.ok:
        return EXIT_OK
    reasons = "; ".join(f"hop {h.index}: {v.kind} in {v.phase} ({v.detail})" for h in result.hops for v in h.violations)
    print(f"mhrtrajopt simulate: the simulation ended with {result.termination} after {len(result.completed_hops)} "
          f"of {args.hops} hops: {reasons or result.termination}", file=sys.stderr)
    return EXIT_FAILED
