"""``mhrtrajopt simulate``: hop-by-hop hybrid simulation under a thrust strategy."""

from __future__ import annotations

import argparse
import math
from pathlib import Path

__all__ = ["register", "run"]


def register(sub) -> argparse.ArgumentParser:
    """Add the ``simulate`` command to the ``mhrtrajopt`` subparsers; returns its parser."""
    p = sub.add_parser("simulate", help="simulate hops from a drop height under a prescribed strategy",
                       description="Simulate hops apex to apex and write simulation.json, timeseries.csv "
                                   "and simulation.png.")
    p.add_argument("--robot", default="R1", help="preset R1|R2 or a robot .toml file (default R1)")
    p.add_argument("--drop-height", type=float, default=1.0, metavar="M", help="first apex foot clearance [m]")
    p.add_argument("--hops", type=int, default=3, help="number of hops (default 3)")
    p.add_argument("--strategy", default="C1", help="thrust strategy (C0: none, C1: alpha_p while vy >= 0)")
    p.add_argument("--alpha-p", type=float, default=60.0, metavar="PCT",
                   help="prescribed rebound thrust-to-weight [%%] (default 60)")
    p.add_argument("--theta0", type=float, default=0.0, metavar="DEG", help="leg angle at the first apex [deg]")
    p.add_argument("--out", type=Path, default=Path("out/simulate"), help="output folder")
    return p


def run(args: argparse.Namespace) -> int:
    """Run ``mhrtrajopt simulate`` with the parsed ``args``; returns the exit status."""
    from mhrtrajopt.model import resolve_robot
    from mhrtrajopt.sim import simulate
    from mhrtrajopt.sim.strategies import make_strategy

    robot = resolve_robot(args.robot)
    policy = make_strategy(args.strategy, robot, alpha_p=args.alpha_p / 100.0)
    result = simulate(robot, policy, args.drop_height, hops=args.hops, theta0=math.radians(args.theta0))
    print(result.summary_table())
    print(f"termination: {result.termination}")
    paths = result.save(args.out)
    for path in paths.values():
        print(f"wrote {path}")
    return 0
