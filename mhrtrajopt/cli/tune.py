"""``mhrtrajopt tune``: tune the cascade PD to a specification, check it and verify it in the simulator."""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path

__all__ = ["register", "run"]


def register(sub) -> argparse.ArgumentParser:
    """Add the ``tune`` command to the ``mhrtrajopt`` subparsers; returns its parser.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The subparsers of the ``mhrtrajopt`` parser.

    Returns
    -------
    argparse.ArgumentParser
    """
    p = sub.add_parser(
        "tune", help="tune the attitude PD and horizontal cascade to a spec, check and verify them",
        description="Tune the PD gains by optimisation to the specification, check them with python-control "
                    "(margins, step metrics, discrete-loop poles), check the controller that flies (shaping "
                    "included) in the simulator, design the hop-level loops for each feed-forward of the spec "
                    "(C1, C3 and, unless --no-optimal, the optimiser's periodic schedule): the apex-height loop "
                    "and the touchdown-angle feedback, judged on the real loop's hop map; verify the mission "
                    "criteria in a Monte Carlo (disturbed hops with sensor noise, an apex command sequence) and "
                    "over the robustness set, and write control_design.json (with the loops' matrices), "
                    "gains.json, bode.png, step.png, closed_loop.png and commands.png. The exit status is 1 "
                    "when any check fails.")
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
    p.add_argument("--no-robustness", action="store_true", help="skip the robustness set (margins and runs)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar on the Monte Carlo")
    return p


def run(args: argparse.Namespace) -> int:
    """Run ``mhrtrajopt tune`` with the parsed ``args``; returns the exit status.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line.

    Returns
    -------
    int
        The exit status (see :mod:`mhrtrajopt.cli`).
    """
    from mhrtrajopt.control import default_spec, design_controller, load_spec
    from mhrtrajopt.io import check_input_file, check_output_dir
    from mhrtrajopt.model import resolve_robot

    check_output_dir(args.out, "--out")  # before the optimal solve and the Monte Carlo
    if args.optimal is not None:
        check_input_file(args.optimal, "--optimal problem")

    args.robot_given = args.robot is not None
    args.robot = args.robot or "R1"
    if args.hops is not None and args.hops < 1:
        raise ValueError(f"--hops = {args.hops} is not allowed: it must be >= 1")
    if args.workers < 1:
        raise ValueError(f"--workers = {args.workers} is not allowed: it must be >= 1")
    spec = load_spec(args.spec) if args.spec is not None else default_spec()
    robot = resolve_robot(args.robot)
    problem = _optimal_problem(args, robot, spec)
    if problem is not None:
        robot = problem.robot
    # everything that can be checked without a design, before the optimal solve and the design
    from mhrtrajopt.control.pipeline import preflight

    preflight(robot, spec)
    optimal = None
    if problem is not None:
        optimal = _solve_optimal(problem)
        print(f"optimal schedule {problem.name}: TWR_cyc {100 * optimal.twr_cyc:.3f} %")
    report = design_controller(robot, spec, hops=args.hops, workers=args.workers, with_impact_map=args.impact_map,
                               optimal=optimal, robustness=not args.no_robustness, progress=not args.no_progress)
    print(report.summary())
    for path in report.save(args.out).values():
        print(f"wrote {path}")
    return 0 if report.status == "ok" else 1


def _optimal_problem(args: argparse.Namespace, robot, spec):
    """The periodic problem whose optimum is flown (None with --no-optimal); refused before any solve."""
    from mhrtrajopt.errors import InvalidInput
    from mhrtrajopt.ocp import HopProblem, load_problem

    if args.no_optimal:
        return None
    height = spec.verification.drop_height
    if args.optimal is None:
        return HopProblem(kind="periodic", robot=robot, height=height, name=f"periodic_{height:g}m")
    problem = load_problem(args.optimal)
    if problem.kind.value != "periodic":
        raise InvalidInput(f"--optimal {str(args.optimal)!r}: the problem has kind = {problem.kind.value!r}; only "
                           "kind = 'periodic' (a vertical hop that repeats) is allowed")
    if abs(float(problem.height) - height) > 1e-9:
        raise InvalidInput(f"--optimal {str(args.optimal)!r}: the problem's height = {problem.height:g} m differs "
                           f"from the spec's verification.drop_height_m = {height:g} m; the schedule is flown from "
                           "the height it was planned at, so make them equal")
    if args.robot_given:
        problem = dataclasses.replace(problem, robot=robot, name=f"{problem.name}_{_robot_tag(args.robot)}")
    return problem


def _robot_tag(robot_arg: str) -> str:
    return Path(str(robot_arg)).stem.replace(" ", "_") or "robot"


def _solve_optimal(problem):
    """Solve the periodic problem, after the reachability check that needs no solve."""
    from mhrtrajopt.errors import Unreachable
    from mhrtrajopt.ocp import solve
    from mhrtrajopt.ocp.verify import max_reachable_height

    h_max = max_reachable_height(problem.robot, problem.alpha_limit)
    if problem.height > h_max:
        raise Unreachable(f"optimal schedule {problem.name!r}: the {problem.height:g} m hop is above the largest "
                          f"height reachable with alpha_max = {100 * problem.alpha_limit:.4g} % (about "
                          f"{h_max:.3g} m, full thrust whenever the robot rises); lower the height, raise the "
                          "thrust limit, or use --no-optimal", {"height_m": problem.height, "reachable_m": h_max})
    return solve(problem)  # raises OCPFailure / VerificationFailed with the reason
