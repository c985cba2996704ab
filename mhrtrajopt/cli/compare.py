"""``mhrtrajopt compare``: the paper's prescribed-TWR comparison (Fig. 3) and height-ratio maps (Fig. 7)."""

from __future__ import annotations

import argparse
from pathlib import Path

from mhrtrajopt.errors import InvalidInput

__all__ = ["register", "run"]


def register(sub) -> argparse.ArgumentParser:
    """Add the ``compare`` command to the ``mhrtrajopt`` subparsers; returns its parser.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The subparsers of the ``mhrtrajopt`` parser.

    Returns
    -------
    argparse.ArgumentParser
    """
    p = sub.add_parser(
        "compare", help="steady alpha_r* and TWR_cyc of C1/C3 at 1-8 m (Fig. 3) and delta_rd maps (Fig. 7)",
        description="Compare the prescribed-thrust strategies on one robot: steady states at heights "
                    "[1, 2, 4, 8] m for alpha_p in [alpha_r*, 80, 90, 99, 125, 150, 200, 400] % (values above "
                    "the robot's alpha_max use a copy with the motor thrust limit raised, and say so), the "
                    "height-ratio map over alpha_r* and h_d, and TWR_cyc over alpha_r*, with the paper's "
                    "experiments overlaid. Writes CSV tables, compare.json and PNG figures into --out. Every "
                    "grid is checked before any work.")  # a description is not %-formatted (help strings are)
    p.add_argument("--robot", default="R1",
                   help="preset R1|R2 or a robot .toml file, e.g. problems/robots/r1_calibrated.toml (default R1)")
    p.add_argument("--out", type=Path, default=Path("out/compare"), help="output folder (default out/compare)")
    p.add_argument("--heights", type=float, nargs="+", default=[1.0, 2.0, 4.0, 8.0], metavar="M",
                   help="heights to hold for the Fig. 3 table [m] (default 1 2 4 8)")
    p.add_argument("--alpha-p", nargs="+", default=None, metavar="PCT",
                   help="Fig. 3 entries: 'alpha_r*' (C1 over the whole rebound) and prescribed C3 values [%%] "
                        "(default alpha_r* 80 90 99 125 150 200 400)")
    p.add_argument("--map-alpha-step", type=float, default=5.0, metavar="PCT",
                   help="alpha_p step of the Fig. 7a map grid, from 0 to 95 %% or the robot's alpha_max if "
                        "lower (default 5)")
    p.add_argument("--map-heights", type=float, nargs="+", default=None, metavar="M",
                   help="drop heights of the Fig. 7a map [m], at least 2, increasing (default 0.5 to 4 m, "
                        "8 points)")
    p.add_argument("--curve-heights", type=float, nargs="+", default=[0.5, 1.0, 1.5, 2.0, 3.0, 4.0], metavar="M",
                   help="heights of the Fig. 7b steady-state curves [m] (default 0.5 1 1.5 2 3 4)")
    return p


def _entries(values: list[str] | None) -> tuple:
    from mhrtrajopt.studies.compare import ALPHA_R_STAR, FIG3_ALPHA_P

    if values is None:
        return FIG3_ALPHA_P
    out: list = []
    for text in values:
        if text == ALPHA_R_STAR:
            out.append(ALPHA_R_STAR)
            continue
        try:
            out.append(float(text) / 100.0)
        except ValueError:
            raise InvalidInput(f"--alpha-p value {text!r} is not allowed: use {ALPHA_R_STAR!r} or a "
                               "percentage") from None
    return tuple(out)


#: The options of each run_compare grid, for the messages.
_OPTIONS = {"heights": "--heights", "alpha_p_values": "--alpha-p", "map_alpha_p": "--map-alpha-step grid",
            "map_heights": "--map-heights", "curve_heights": "--curve-heights"}


def run(args: argparse.Namespace) -> int:
    """Run ``mhrtrajopt compare`` with the parsed ``args``; returns the exit status.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line.

    Returns
    -------
    int
        The exit status (see :mod:`mhrtrajopt.cli`).
    """
    import numpy as np

    from mhrtrajopt.studies.compare import check_compare_inputs, run_compare
    from mhrtrajopt.io import check_output_dir
    from mhrtrajopt.model import resolve_robot

    check_output_dir(args.out, "--out")
    robot = resolve_robot(args.robot)
    step = args.map_alpha_step
    if not (np.isfinite(step) and 0 < step <= 95):
        raise InvalidInput(f"--map-alpha-step = {step!r} % is not allowed: it must lie in (0, 95]")
    top = min(95.0, 100 * robot.alpha_max)
    map_alpha = [a / 100.0 for a in np.arange(0.0, top + 1e-9, step)]
    if len(map_alpha) < 2:
        raise InvalidInput(f"--map-alpha-step = {step:g} % is not allowed for this robot: the map runs from 0 to "
                           f"its alpha_max = {100 * robot.alpha_max:.4g} %, so the step must be at most that")
    grids = check_compare_inputs(robot, heights=args.heights, alpha_p_values=_entries(args.alpha_p),
                                 map_alpha_p=map_alpha, map_heights=args.map_heights,
                                 curve_heights=args.curve_heights, names=_OPTIONS)
    result = run_compare(robot, robot_label=str(args.robot), heights=tuple(grids["heights"]),
                         alpha_p_values=grids["alpha_p_values"], map_alpha_p=grids["map_alpha_p"],
                         map_heights=grids["map_heights"], curve_heights=tuple(grids["curve_heights"]))
    print(f"{'h [m]':>6} {'entry':>9} {'crit':>4} {'alpha_p %':>9} {'on-time s':>9} {'alpha_r* %':>10} "
          f"{'TWR_cyc %':>9}  status")
    for r in result.fig3:
        fmt = lambda v, spec: format(v, spec) if v is not None else "-"  # noqa: E731
        print(f"{r['height_m']:6g} {r['entry']:>9} {r['criterion']:>4} {fmt(r['alpha_p_pct'], '9.1f')} "
              f"{fmt(r['on_time_s'], '9.3f')} {fmt(r['alpha_r_pct'], '10.1f')} {fmt(r['twr_cyc_pct'], '9.1f')}  "
              f"{r['status']}{' (thrust limit raised)' if r['thrust_limit_raised'] else ''}")
    for note in result.notes:
        print(f"note: {note}")
    for path in result.save(args.out).values():
        print(f"wrote {path}")
    print(f"compare took {result.runtime:.0f} s")
    return 0
