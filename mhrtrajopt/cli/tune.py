"""``mhrtrajopt tune``: tune the cascade PD to a specification, check it and verify it in the simulator."""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path

__all__ = ["register", "run"]


def register(sub) -> argparse.ArgumentParser:
    """Add the ``tune`` command to the ``mhrtrajopt`` subparsers; returns its parser."""
    p = sub.add_parser(
        "tune", help="tune the attitude PD and horizontal cascade to a spec, check and verify them",
        description="Tune the PD gains by optimisation to the specification, check them with python-control "
                    "(margins, step metrics, discrete-loop poles), verify them in the hybrid simulator "
                    "(tuned vs poor gains on the C1 feed-forward; and, unless --no-optimal, the optimiser's "
                    "periodic schedule as the feed-forward, with the cascade alone and with the touchdown-angle "
                    "feedback designed for it) and write control_design.json, gains.json, bode.png, step.png "
                    "and closed_loop.png. The exit status is 1 when any check fails.")
    p.add_argument("--robot", default=None, help="preset R1|R2 or a robot .toml file (default R1)")
    p.add_argument("--spec", type=Path, default=None,
                   help="control specification .toml (default: the built-in spec, "
                        "as in problems/control/default_spec.toml)")
    p.add_argument("--out", type=Path, default=Path("out/tune"), help="output folder (default out/tune)")
    p.add_argument("--hops", type=int, default=None, help="Monte Carlo hops (default: the spec's)")
    p.add_argument("--workers", type=int, default=2, help="processes for the simulations (default 2)")
    p.add_argument("--impact-map", action="store_true", help="also compute the impact map (Fig. 5)")
    opt = p.add_mutually_exclusive_group()
    opt.add_argument("--optimal", type=Path, default=None, metavar="PROBLEM.toml",
                     help="a vertical periodic problem file whose optimal thrust schedule is also flown as the "
                          "feed-forward, with the touchdown-angle feedback designed for it (robot: the problem's "
                          "unless --robot is given); default: the minimum-TWR_cyc periodic hop at the spec's "
                          "drop height")
    opt.add_argument("--no-optimal", action="store_true", help="skip the optimal-schedule runs")
    return p


def run(args: argparse.Namespace) -> int:
    """Run ``mhrtrajopt tune`` with the parsed ``args``; returns the exit status."""
    from mhrtrajopt.control import default_spec, design_controller, load_spec
    from mhrtrajopt.model import resolve_robot

    args.robot_given = args.robot is not None
    args.robot = args.robot or "R1"
    if args.hops is not None and args.hops < 1:
        raise ValueError(f"--hops = {args.hops} is not allowed: it must be >= 1")
    if args.workers < 1:
        raise ValueError(f"--workers = {args.workers} is not allowed: it must be >= 1")
    spec = load_spec(args.spec) if args.spec is not None else default_spec()
    robot = resolve_robot(args.robot)
    optimal = None
    if not args.no_optimal:
        from mhrtrajopt.ocp import HopProblem, load_problem, solve

        if args.optimal is not None:
            problem = load_problem(args.optimal)
            if problem.kind.value != "periodic":
                raise ValueError(f"--optimal {str(args.optimal)!r}: the problem has kind = {problem.kind.value!r}; "
                                 "only kind = 'periodic' (a vertical hop that repeats) is allowed")
            if args.robot_given:
                problem = dataclasses.replace(problem, robot=robot)
            robot = problem.robot
        else:
            problem = HopProblem(kind="periodic", robot=robot, height=spec.verification.drop_height,
                                 name=f"periodic_{spec.verification.drop_height:g}m")
        optimal = solve(problem)  # raises OCPFailure with the reason if it does not converge
        print(f"optimal schedule {problem.name}: TWR_cyc {100 * optimal.twr_cyc:.3f} %")
    report = design_controller(robot, spec, hops=args.hops, workers=args.workers, with_impact_map=args.impact_map,
                               optimal=optimal)
    print(report.summary())
    for path in report.save(args.out).values():
        print(f"wrote {path}")
    return 0 if report.status == "ok" else 1
