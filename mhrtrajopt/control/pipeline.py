"""The whole control design run behind ``mhrtrajopt tune``: :func:`design_controller`.

Order (cheap checks first, so that an impossible request fails before the
expensive work):

1. the C1 thrust that keeps the drop height (a robot that cannot hop there
   raises :class:`~mhrtrajopt.errors.Unreachable`) and the specification's
   feasibility (:func:`~mhrtrajopt.control.tuning.check_feasibility`);
2. the PD loops (nominal plant, or max-min over the robustness set), their
   continuous-time check and the shaping's describing function;
3. per feed-forward (``verification.feedforwards``): the energy knob's
   periodic hops and hop table at every commanded height, the apex-height
   loop, the touchdown-angle feedback, and the hop-level map of the real loop;
4. the Monte Carlo runs (each feed-forward at the drop height, the poor
   gains, the optimal schedule under the paper's cascade alone, the command
   sequence per feed-forward), judged by :mod:`mhrtrajopt.control.mission`;
5. the flown attitude loop (simulated steps, describing function over the
   PD outputs the Monte Carlo produced);
6. the robustness set: margins on every plant, closed-loop runs on the worst ones.
"""

from __future__ import annotations

import time
from typing import TYPE_CHECKING

from mhrtrajopt.control.apex import command_schedule, design_apex_loop
from mhrtrajopt.control.controller import CascadeGains
from mhrtrajopt.control.feedforward import C1Knob, C3Knob, EnergyKnob, OptimalKnob
from mhrtrajopt.control.flown import check_flown, sqrt_feasibility
from mhrtrajopt.control.hop_map import hop_map
from mhrtrajopt.control.impact_map import impact_map
from mhrtrajopt.control.loop import LoopOptions
from mhrtrajopt.control.mission import judge_commands, judge_run
from mhrtrajopt.control.placement import tune_placement
from mhrtrajopt.control.design_result import ControlDesignReport, FeedForwardDesign
from mhrtrajopt.control.tuning import continuous_loops
from mhrtrajopt.control.return_map import periodic_apex, return_map
from mhrtrajopt.control.robustness import robust_margins, robustness_cases
from mhrtrajopt.control.shaping import shaping_analysis
from mhrtrajopt.control.spec import ControlSpec, FeedForwardKind
from mhrtrajopt.control.tuning import check_feasibility, evaluate_loop, tune_cascade
from mhrtrajopt.control.verify import TIGHT_OPTIONS, feedforward_alpha, run_closed_loops
from mhrtrajopt.model.parameters import Robot
from mhrtrajopt.sim.policy import ConstantReboundThrust
from mhrtrajopt.sim.simulator import simulate

if TYPE_CHECKING:
    from mhrtrajopt.ocp.solution import OCPSolution

__all__ = ["design_controller", "preflight", "check_optimal", "optimal_schedules"]

#: Closed-loop robustness runs: the worst corner for every feed-forward, and for the first feed-forward also
#: this many of the worst one-parameter plants.
ROBUST_SINGLE_RUNS = 2


def check_optimal(optimal, robot: Robot) -> None:
    """Raise TypeError/ValueError unless ``optimal`` is a solved vertical periodic hop of ``robot``.

    Parameters
    ----------
    optimal : OCPSolution
        The solved hop whose schedule the optimal feed-forward flies.
    robot : Robot
        The robot being tuned; ``optimal`` must have been solved for it.

    Raises
    ------
    TypeError
        ``optimal`` is not an :class:`~mhrtrajopt.ocp.solution.OCPSolution`.
    ValueError
        Its problem is not periodic or was solved for another robot.
    """
    from mhrtrajopt.ocp.solution import OCPSolution

    if not isinstance(optimal, OCPSolution):
        raise TypeError(f"optimal = {type(optimal).__name__} is not allowed: pass a solved hop (OCPSolution), "
                        "e.g. mhrtrajopt.ocp.solve(HopProblem(kind='periodic', ...))")
    problem = optimal.problem
    if problem.kind.value != "periodic":
        raise ValueError(f"optimal: problem {problem.name!r} has kind = {problem.kind.value!r}; only kind = "
                         "'periodic' (a vertical hop that repeats) is allowed")
    if problem.robot != robot:
        differ = [k for k, v in robot.to_dict().items() if problem.robot.to_dict().get(k) != v]
        raise ValueError(f"optimal: problem {problem.name!r} was solved for another robot (fields {differ} differ "
                         "from the robot being tuned); solve it for this robot")


def preflight(robot: Robot, spec: ControlSpec, *, options: LoopOptions | None = None) -> float:
    """The checks that need no design, in a second or two: returns the C1 thrust-to-weight at the drop height [-].

    Run it before anything expensive (an optimal solve, a long design).

    Parameters
    ----------
    robot : Robot
        The robot.
    spec : ControlSpec
        The control specification.
    options : LoopOptions, optional
        Which effects of the real loop the linear models include (default ``LoopOptions()``).

    Returns
    -------
    float
        The C1 ``alpha_p`` that holds the drop height [-].

    Raises
    ------
    Unreachable
        When C1 cannot hold the drop height (a robot too weak for the spec).
    SpecificationError
        When the specification cannot be met by any tuning (Nyquist rates,
        phase budgets, cascade ordering).
    """
    alpha = feedforward_alpha(robot, spec)
    check_feasibility(robot, spec, U1=alpha * robot.weight, options=options or LoopOptions())
    return alpha


def optimal_schedules(optimal: "OCPSolution", heights) -> dict:
    """``{height: OptimalFeedForward}``: ``optimal`` at its own height, the same problem re-solved at the others.

    Parameters
    ----------
    optimal : OCPSolution
        A solved periodic hop.
    heights : iterable of float
        Commanded heights [m] (duplicates are dropped).

    Returns
    -------
    dict of float to OptimalFeedForward
    """
    from mhrtrajopt.ocp import solve
    from mhrtrajopt.ocp.feedforward import OptimalFeedForward

    out = {}
    base = float(optimal.problem.height)
    for h in sorted(set(heights)):
        sol = optimal if abs(h - base) < 1e-12 else solve(
            optimal.problem.with_values(height=float(h), name=f"{optimal.problem.name}_at_{h:g}m"))
        out[float(h)] = OptimalFeedForward(sol)
    return out


def _commanded_heights(spec: ControlSpec, with_commands: bool) -> list[float]:
    v = spec.verification
    return sorted({v.drop_height, *(v.commands if with_commands else ())})


def _knob(kind: FeedForwardKind, robot: Robot, spec: ControlSpec, schedules: dict | None) -> EnergyKnob:
    if kind is FeedForwardKind.C1:
        return C1Knob.for_robot(robot)
    if kind is FeedForwardKind.C3:
        return C3Knob.for_robot(robot, min(spec.verification.c3_alpha_p, robot.alpha_max), spec.sensors.period)
    return OptimalKnob.for_robot(robot, schedules)


def _design_feedforward(robot, gains, spec, kind, knob, heights, alpha, workers) -> FeedForwardDesign:
    v = spec.verification
    nominal = {v.drop_height: alpha} if kind is FeedForwardKind.C1 and v.alpha_p is not None else None
    loop = design_apex_loop(robot, knob, heights, spec.regulation, nominal=nominal, options=TIGHT_OPTIONS,
                            workers=workers)
    placements = {}
    if spec.regulation.placement or kind is FeedForwardKind.OPTIMAL:
        for h in loop.heights:  # one touchdown-angle feedback per commanded height, switched with the command
            placements[h] = tune_placement(robot, gains, spec, loop.feedforward(loop.point(h).nominal, h), height=h)
        loop = loop.with_placements({h: p.gains for h, p in placements.items()})
    placement = placements.get(v.drop_height)
    flown = gains.with_placement(placement.gains) if placement is not None else gains
    maps = {h: hop_map(robot, flown, spec, loop, height=h, label=f"{kind.value} at {h:g} m") for h in loop.heights}
    return FeedForwardDesign(kind=kind, label=kind.value, apex_loop=loop, placement=placement, gains=flown,
                             hop_map=maps[v.drop_height], placements=placements, hop_maps=maps)


def design_controller(robot: Robot, spec: ControlSpec, *, hops: int | None = None, workers: int = 2,
                      with_impact_map: bool = False, options: LoopOptions | None = None,
                      optimal: "OCPSolution | None" = None, robustness: bool = True,
                      progress: bool = False) -> ControlDesignReport:
    """Tune, check and verify the cascade controller for ``robot`` to ``spec`` (see the module docstring).

    Parameters
    ----------
    robot : Robot
    spec : ControlSpec
    hops : int, optional
        Override the hop counts of every Monte Carlo run (constant command and
        robustness runs; with fewer hops than ``settle_hops + 1`` per command
        the command sequence is not run, and the report says so).
    workers : int
        Processes for the hop tables, the Monte Carlo runs and the impact map.
    with_impact_map : bool
        Also compute the impact map (about 5-10 s).
    options : LoopOptions
        Effects in the linear models (default: all on, discrete).
    optimal : OCPSolution, optional
        A solved vertical periodic hop of ``robot`` at the spec's drop
        height: with it the ``optimal`` feed-forward is verified (its problem
        is re-solved at the other commanded heights); without it that
        feed-forward is left out (the report says so).
    robustness : bool
        Evaluate the robustness set (margins and closed-loop runs).
    progress : bool
        A progress bar (tqdm, stderr) over the Monte Carlo hops.

    Raises
    ------
    Unreachable
        When the robot cannot hold a commanded height with a feed-forward.
    SpecificationError
        When the specification cannot be met (with the reasons).
    TypeError, ValueError
        When ``optimal`` is not a solved periodic hop of ``robot``.
    """
    if optimal is not None:
        check_optimal(optimal, robot)
    v = spec.verification
    notes: list[str] = []
    runtimes: dict[str, float] = {}
    t0 = time.perf_counter()
    options = options or LoopOptions()
    alpha = preflight(robot, spec, options=options)
    U1 = alpha * robot.weight
    if optimal is not None and abs(float(optimal.problem.height) - v.drop_height) > 1e-9:
        raise ValueError(f"optimal: problem {optimal.problem.name!r} is planned at {optimal.problem.height:g} m but "
                         f"verification.drop_height = {v.drop_height:g} m; solve it at the drop height")
    nominal = simulate(robot, ConstantReboundThrust(alpha, robot.weight), v.drop_height, options=TIGHT_OPTIONS).hops[0]
    durations = {k: float(val) for k, val in nominal.durations.items()}
    runtimes["feedforward"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    cases = []
    if spec.robustness.design_for_set:
        sets = robustness_cases(robot, spec)
        cases = [(c.robot, c.sensors) for c in sets["single"] + sets["corners"]]
    design = tune_cascade(robot, spec, U1, options, cases=cases)
    runtimes["tuning"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    continuous = {name: evaluate_loop(model, getattr(spec, name))
                  for name, model in continuous_loops(robot, spec, design).items()}
    S, R = spec.shaping.levels(robot.thrust_max_per_pair)
    shaping = shaping_analysis(design.attitude, saturation=S, output_range=R, kind=spec.shaping.kind)
    open_loop = lambda: ConstantReboundThrust(alpha, robot.weight)  # noqa: E731
    maps = {"open_loop": return_map(robot, open_loop, periodic_apex(robot, open_loop, v.drop_height))}
    runtimes["checks"] = time.perf_counter() - t0

    per_command = v.hops_per_command if hops is None else int(hops)
    with_commands = len(v.commands) > 1 and per_command >= v.settle_hops + 1
    if len(v.commands) > 1 and not with_commands:
        notes.append(f"command sequence not run: {per_command} hops per command cannot show settling within "
                     f"{v.settle_hops} hops")
    heights = _commanded_heights(spec, with_commands)
    kinds = list(v.feedforwards)
    schedules = None
    if FeedForwardKind.OPTIMAL in kinds:
        if optimal is None:
            kinds.remove(FeedForwardKind.OPTIMAL)
            notes.append("optimal feed-forward not verified: no optimal schedule was given")
        else:
            t0 = time.perf_counter()
            schedules = optimal_schedules(optimal, heights)
            runtimes["optimal_schedules"] = time.perf_counter() - t0
    gains = CascadeGains(design.attitude.gains, design.position.gains)
    t0 = time.perf_counter()
    ffs = [_design_feedforward(robot, gains, spec, k, _knob(k, robot, spec, schedules), heights, alpha, workers)
           for k in kinds]
    runtimes["feedforward_designs"] = time.perf_counter() - t0

    robust = robust_margins(robot, spec, design) if robustness else None
    jobs = []
    hop_n = {} if hops is None else {"hops": int(hops)}
    for f in ffs:
        jobs.append((robot, f.gains, spec, f.label, {**hop_n, "apex_loop": f.apex_loop}))
    c1 = next((f for f in ffs if f.kind is FeedForwardKind.C1), None)
    if c1 is not None:
        k = v.poor_gain_scale  # every gain times k, the per-command touchdown-angle feedback included
        poor_loop = c1.apex_loop.with_placements({h: p.scaled(k) for h, p in c1.apex_loop.placements.items()})
        jobs.append((robot, c1.gains.scaled(k), spec, "C1_poor", {**hop_n, "apex_loop": poor_loop}))
    opt = next((f for f in ffs if f.kind is FeedForwardKind.OPTIMAL), None)
    if opt is not None:
        ff = opt.apex_loop.feedforward(opt.apex_loop.point(v.drop_height).nominal, v.drop_height)
        jobs.append((robot, gains, spec, "optimal_paper", {**hop_n, "feedforward": ff}))
    if with_commands:
        sched = command_schedule(v.commands, per_command)
        for f in ffs:
            jobs.append((robot, f.gains, spec, f"{f.label}_commands",
                         {"hops": per_command * len(v.commands), "apex_loop": f.apex_loop, "commands": sched}))
    robust_runs = []
    if robust is not None:
        singles = [c.case for c in sorted(robust.single, key=lambda c: c.slack)[:ROBUST_SINGLE_RUNS]
                   if c.case.name != robust.worst.case.name]
        r_hops = spec.robustness.hops if hops is None else min(int(hops), spec.robustness.hops)
        for f in ffs:
            for case in [robust.worst.case] + (singles if f is ffs[0] else []):
                label = f"{f.label}@{case.name}"
                robust_runs.append(label)
                # thrusts are in units of the hover thrust measured before the drop (as on the robot)
                jobs.append((case.robot, f.gains, spec.replace(sensors=case.sensors), label,
                             {"hops": r_hops, "apex_loop": f.apex_loop.calibrated(case.robot.weight)}))
    t0 = time.perf_counter()
    runs = run_closed_loops(jobs, workers=workers, progress=progress)
    runtimes["closed_loop"] = time.perf_counter() - t0

    by_label = {r.label: r for r in runs}
    missions = {}
    for f in ffs:
        energy = f.apex_loop.point(v.drop_height).electrical_energy
        missions[f.label] = judge_run(by_label[f.label], spec, energy)
        if with_commands:
            missions[f"{f.label}_commands"] = judge_commands(by_label[f"{f.label}_commands"], spec)
    for label in robust_runs:
        missions[label] = judge_run(by_label[label], spec)

    t0 = time.perf_counter()
    pd_max = max((by_label[f.label].effort.get("pd_max_n", 0.0) for f in ffs), default=None)
    flown = check_flown(robot, design.attitude, gains, spec, pd_max=pd_max)
    a_lo, a_hi = flown.amplitude_range
    sqrt = sqrt_feasibility(robot, spec, amplitude_ratio=a_hi / a_lo, options=options)
    runtimes["flown"] = time.perf_counter() - t0

    imap = None
    if with_impact_map:
        t0 = time.perf_counter()
        imap = impact_map(robot, tolerance=v.touchdown_tolerance, workers=workers)
        runtimes["impact_map"] = time.perf_counter() - t0
    placement = opt.placement if opt is not None else None
    optimal_info = None if optimal is None else {
        "problem": optimal.problem.name, "twr_cyc": float(optimal.twr_cyc), "height_m": float(optimal.problem.height)}
    return ControlDesignReport(
        robot=robot, spec=spec, alpha_p=float(alpha), design=design, continuous=continuous, shaping=shaping,
        return_maps=maps, runs=tuple(runs), durations=durations, impact=imap, runtimes=runtimes,
        placement=placement, optimal=optimal_info, feedforwards=tuple(ffs), flown=flown, sqrt=sqrt,
        robustness=robust, missions=missions, notes=tuple(notes))
