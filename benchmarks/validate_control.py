"""Validation matrix of the closed loop (issue 16's "what must hold"), run once, written to results/control/.

For R1 (on-board IMU orientation) and R2 (motion-capture orientation, as in
the paper), with the default specification:

* the full design (:func:`mhrtrajopt.control.design_controller`, seed 1):
  tuning, flown-loop check, hop-level designs, Monte Carlo, command
  sequence, robustness set; saved under ``results/control/<robot>/``;
* seeds 2..5 of the same designs: 50 disturbed hops with sensor noise for
  each feed-forward (C1, C3, optimal) and the 1 -> 2 -> 1 m command sequence;
* (R1) the paper's square-root shaping flown with the same gains and
  hop-level loops, against the linear default: touchdown error,
  differential thrust, energy and apex per hop, and its simulated steps.

Every run is judged with :mod:`mhrtrajopt.control.mission`; the tables go to
``results/control/validation.md`` and every number to ``validation.json``.

and, with ``--part robustness``, every one-parameter plant and the worst corner of
the robustness set for every feed-forward (``robustness_sweep.md``/``.json``).

Run: ``python benchmarks/validate_control.py [--part all|must-hold|robustness] [--workers 2] [--seeds 1,2,3,4,5]
[--hops 50] [--robots R1,R2]`` (about an hour on 2 busy cores).
"""

from __future__ import annotations

import argparse
import dataclasses
import platform
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _spec(robot_name: str):
    from mhrtrajopt.control import default_spec

    spec = default_spec()
    if robot_name == "R2":  # the paper's R2 takes its orientation from the motion capture
        spec = spec.replace(sensors=spec.sensors.replace(orientation_source="mocap"))
    return spec


def _row(robot: str, seed: int, label: str, mission, run) -> dict:
    s = run.summary()
    return {"robot": robot, "seed": seed, "run": label, "pass": mission.ok, "failed": mission.failed(),
            "within_2deg_pct": s["within_tolerance_pct"], "p95_deg": s["touchdown_error_p95_deg"],
            "drift_max_m": s["drift_max_m"], "apex_mean_pct": s["apex_over_command_mean_pct"],
            "apex_min_pct": s["apex_over_command_min_pct"], "energy_mean_j": s["electrical_energy_mean_j"],
            "twr_cyc_mean_pct": s["twr_cyc_mean_pct"], "failure": run.failure,
            "criteria": {c.name: c.value for c in mission.criteria},
            "details": mission.details}


def _extra_seeds(robot, spec, report, seeds, hops, workers):
    from mhrtrajopt.control import command_schedule, run_closed_loops

    v = spec.verification
    jobs = []
    for f in report.feedforwards:
        for seed in seeds:
            jobs.append((robot, f.gains, spec, f"{f.label}|{seed}", {"seed": seed, "hops": hops,
                                                                     "apex_loop": f.apex_loop}))
            jobs.append((robot, f.gains, spec, f"{f.label}_commands|{seed}",
                         {"seed": seed, "hops": v.hops_per_command * len(v.commands), "apex_loop": f.apex_loop,
                          "commands": command_schedule(v.commands, v.hops_per_command)}))
    return run_closed_loops(jobs, workers=workers, progress=True)


def _shaping_comparison(robot, spec, report, seeds, hops, workers) -> dict:
    """The paper's square root flown with the same gains and hop-level loops as the linear default."""
    from mhrtrajopt.control import ShapingSpec, judge_run, run_closed_loops, simulated_step
    from mhrtrajopt.control.flown import STEP_AMPLITUDES

    sqrt = spec.replace(shaping=dataclasses.replace(spec.shaping, kind="sqrt"))
    c1 = report.feedforward("C1")
    jobs = []
    for seed in seeds:
        for name, sp in (("linear", spec), ("sqrt", sqrt)):
            jobs.append((robot, c1.gains, sp, f"{name}|{seed}", {"seed": seed, "hops": hops, "apex_loop": c1.apex_loop}))
    runs = run_closed_loops(jobs, workers=workers, progress=True)
    energy = c1.apex_loop.point(spec.verification.drop_height).electrical_energy
    rows = []
    for r in runs:
        name, seed = r.label.split("|")
        sp = spec if name == "linear" else sqrt
        m = judge_run(r, sp, energy)
        s = r.summary()
        rows.append({"shaping": name, "seed": int(seed), "pass": m.ok, "failed": m.failed(),
                     "touchdown_error_mean_deg": s["touchdown_error_mean_deg"], "p95_deg": s["touchdown_error_p95_deg"],
                     "within_2deg_pct": s["within_tolerance_pct"], "shaped_rms_n": r.effort["shaped_rms_n"],
                     "pd_rms_n": r.effort["pd_rms_n"], "energy_mean_j": s["electrical_energy_mean_j"],
                     "energy_over_nominal_pct": 100 * (s["electrical_energy_mean_j"] / energy - 1)
                     if s["electrical_energy_mean_j"] else None,
                     "apex_mean_pct": s["apex_over_command_mean_pct"], "knob_mean": s["knob_mean"],
                     "failure": r.failure})
    steps = [simulated_step(robot, c1.gains, spec, amplitude=a, shaping=ShapingSpec(kind="sqrt")).to_dict()
             for a in STEP_AMPLITUDES]
    return {"runs": rows, "sqrt_steps": steps}


def _robust_sweep(robots, hops, workers) -> dict:
    """Every one-parameter plant and the worst corner of the robustness set, every feed-forward, one seed.

    The designs are the default ones (tuned on the nominal plant); thrusts are in units of the measured hover
    thrust. Each run is judged by the mission criteria (without the energy criterion: no undisturbed hop of the
    perturbed robot is the reference)."""
    import warnings

    from mhrtrajopt.control import CascadeGains, FeedForwardKind, judge_run, robust_margins, run_closed_loops, \
        steady_alpha_p, tune_cascade
    from mhrtrajopt.control.pipeline import _design_feedforward, _knob, optimal_schedules
    from mhrtrajopt.model import resolve_robot
    from mhrtrajopt.ocp import HopProblem, solve

    rows = []
    for name in robots:
        robot = resolve_robot(name)
        spec = _spec(name).with_verification(seed=1)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            alpha = steady_alpha_p(robot, 1.0)
            cascade = tune_cascade(robot, spec, alpha * robot.weight)
            gains = CascadeGains(cascade.attitude.gains, cascade.position.gains)
            schedules = optimal_schedules(solve(HopProblem(kind="periodic", robot=robot, height=1.0)), [1.0])
            ffs = [_design_feedforward(robot, gains, spec, k, _knob(k, robot, spec, schedules), [1.0], alpha,
                                       workers) for k in FeedForwardKind]
            rep = robust_margins(robot, spec, cascade)
        cases = [c.case for c in rep.single] + [rep.worst.case]
        jobs = [(c.robot, f.gains, spec.replace(sensors=c.sensors), f"{name}|{f.label}|{c.name}",
                 {"hops": hops, "apex_loop": f.apex_loop.calibrated(c.robot.weight)}) for f in ffs for c in cases]
        for run in run_closed_loops(jobs, workers=workers, progress=True):
            robot_name, ff, case = run.label.split("|")
            m = judge_run(run, spec)
            s = run.summary()
            rows.append({"robot": robot_name, "feedforward": ff, "plant": case, "worst_corner": case == rep.worst.case.name,
                         "pass": m.ok, "failed": m.failed(), "within_2deg_pct": s["within_tolerance_pct"],
                         "p95_deg": s["touchdown_error_p95_deg"], "drift_max_m": s["drift_max_m"],
                         "apex_mean_pct": s["apex_over_command_mean_pct"],
                         "apex_min_pct": s["apex_over_command_min_pct"], "failure": run.failure})
    return {"hops": hops, "rows": rows}


def _robust_md(sweep: dict) -> str:
    lines = ["# Robustness set: closed-loop runs on every one-parameter plant and the worst corner", "",
             f"Generated by `benchmarks/validate_control.py --part robustness`: default designs (tuned on the nominal "
             f"plant), {sweep['hops']} disturbed hops with sensor noise, seed 1, thrusts in units of the measured hover "
             "thrust; mission criteria without the energy criterion.", "",
             "| robot | feed-forward | plant | pass | within 2 deg [%] | p95 [deg] | max drift [m] | mean apex [%] | "
             "lowest apex [%] | fails |", "|---|---|---|---|---|---|---|---|---|---|"]
    for r in sweep["rows"]:
        lines.append(f"| {r['robot']} | {r['feedforward']} | {r['plant']}{' (worst corner)' if r['worst_corner'] else ''}"
                     f" | {'yes' if r['pass'] else 'NO'} | {r['within_2deg_pct']:.0f} | {r['p95_deg']:.2f} | "
                     f"{r['drift_max_m']:.3f} | {r['apex_mean_pct']:.2f} | {r['apex_min_pct']:.1f} | "
                     f"{'; '.join(r['failed']) or '-'} |")
    return "\n".join(lines) + "\n"


def _md(result: dict) -> str:
    lines = ["# Closed-loop validation (issue 16)", "",
             f"Generated by `benchmarks/validate_control.py` on {result['machine']['platform']} "
             f"({result['machine']['cpus']} cores), {result['wall_s']:.0f} s wall. Default specification; R2 takes "
             "its orientation from the motion capture (as in the paper). 50 disturbed hops with sensor noise per "
             "run unless stated.", "",
             "## Must hold: constant command (1 m)", "",
             "| robot | feed-forward | seed | pass | within 2 deg [%] | p95 [deg] | max drift [m] | mean apex [%] | "
             "lowest apex [%] | energy over undisturbed [%] |", "|---|---|---|---|---|---|---|---|---|---|"]
    for r in result["rows"]:
        if r["run"].endswith("_commands"):
            continue
        en = r["criteria"].get("energy")
        lines.append(f"| {r['robot']} | {r['run']} | {r['seed']} | {'yes' if r['pass'] else 'NO'} | "
                     f"{r['within_2deg_pct']:.0f} | {r['p95_deg']:.2f} | {r['drift_max_m']:.3f} | "
                     f"{r['apex_mean_pct']:.2f} | {r['apex_min_pct']:.1f} | "
                     f"{'-' if en is None else format(en, '.2f')} |")
    lines += ["", "## Must hold: 1 -> 2 -> 1 m command sequence (10 hops per command)", "",
              "| robot | feed-forward | seed | pass | hops to settle (each change) | overshoot [%] | within 2 deg [%] | "
              "max drift [m] | max stroke [m] | max mu |", "|---|---|---|---|---|---|---|---|---|---|"]
    for r in result["rows"]:
        if not r["run"].endswith("_commands"):
            continue
        ch = r["details"]["changes"]
        lines.append(f"| {r['robot']} | {r['run'].removesuffix('_commands')} | {r['seed']} | "
                     f"{'yes' if r['pass'] else 'NO'} | {', '.join(str(c['settle_hops']) for c in ch)} | "
                     f"{', '.join(format(c['overshoot_pct'], '.1f') for c in ch)} | {r['within_2deg_pct']:.0f} | "
                     f"{r['drift_max_m']:.3f} | {r['details']['stroke_max_m']:.3f} | "
                     f"{r['details']['mu_required_max']:.3f} |")
    s = result["summary"]
    lines += ["", f"All constant-command runs pass: **{s['constant_all_pass']}** ({s['constant_pass']}/"
              f"{s['constant_runs']}); all command sequences pass: **{s['commands_all_pass']}** "
              f"({s['commands_pass']}/{s['commands_runs']}).", ""]
    for robot, d in result["designs"].items():
        lines += [f"## {robot}: design", "", "```", d["summary"], "```", ""]
    sh = result.get("shaping")
    if sh:
        lines += ["## Shaping: the paper's square root against the linear default (R1, C1, same gains and loops)", "",
                  "| shaping | seed | pass | touchdown error mean [deg] | p95 [deg] | within 2 deg [%] | RMS "
                  "differential thrust [N] | energy over undisturbed [%] | mean apex [%] |",
                  "|---|---|---|---|---|---|---|---|---|"]
        for r in sh["runs"]:
            lines.append(f"| {r['shaping']} | {r['seed']} | {'yes' if r['pass'] else 'NO'} | "
                         f"{r['touchdown_error_mean_deg']:.3f} | {r['p95_deg']:.3f} | {r['within_2deg_pct']:.0f} | "
                         f"{r['shaped_rms_n']:.4f} | {r['energy_over_nominal_pct']:.2f} | {r['apex_mean_pct']:.2f} |")
        lines += ["", "Square-root steps in the simulator (noise-free):", "",
                  "| step [deg] | settling [s] | overshoot [%] | limit cycle [deg] | chatter [Hz] |", "|---|---|---|---|---|"]
        for st in sh["sqrt_steps"]:
            lines.append(f"| {st['amplitude_deg']:.1f} | {st['settling_time_s']:.3f} | {st['overshoot_pct']:.2f} | "
                         f"{st['residual_deg']:.4f} | {st['chatter_frequency_hz']:.1f} |")
    return "\n".join(lines) + "\n"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, default=ROOT / "results" / "control")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--seeds", default="1,2,3,4,5")
    parser.add_argument("--hops", type=int, default=50)
    parser.add_argument("--robots", default="R1,R2")
    parser.add_argument("--robust-hops", type=int, default=None, help="hops of the robustness runs (default: the spec's)")
    parser.add_argument("--hops-per-command", type=int, default=None, help="default: the spec's")
    parser.add_argument("--part", choices=("must-hold", "robustness", "all"), default="all",
                        help="must-hold: designs, seeds and shaping (validation.*); robustness: the closed-loop sweep "
                             "over the robustness set (robustness_sweep.*)")
    args = parser.parse_args()
    import os

    os.environ.setdefault("OMP_NUM_THREADS", "1")
    from mhrtrajopt import __version__
    from mhrtrajopt.control import design_controller, judge_commands, judge_run
    from mhrtrajopt.io import atomic_write_json, atomic_write_text
    from mhrtrajopt.model import resolve_robot
    from mhrtrajopt.ocp import HopProblem, solve

    seeds = [int(s) for s in args.seeds.split(",")]
    args.out.mkdir(parents=True, exist_ok=True)
    if args.part in ("robustness", "all"):
        t0 = time.perf_counter()
        sweep = _robust_sweep(args.robots.split(","), args.robust_hops or 20, args.workers)
        sweep["wall_s"] = time.perf_counter() - t0
        atomic_write_json(args.out / "robustness_sweep.json", sweep)
        atomic_write_text(args.out / "robustness_sweep.md", _robust_md(sweep))
        print(_robust_md(sweep))
        if args.part == "robustness":
            return
    start = time.perf_counter()
    rows, designs, shaping = [], {}, None
    for name in args.robots.split(","):
        robot = resolve_robot(name)
        spec = _spec(name).with_verification(hops=args.hops, seed=seeds[0])
        if args.hops_per_command:
            spec = spec.with_verification(hops_per_command=args.hops_per_command)
        if args.robust_hops:
            spec = spec.replace(robustness=dataclasses.replace(spec.robustness, hops=args.robust_hops))
        t0 = time.perf_counter()
        optimal = solve(HopProblem(kind="periodic", robot=robot, height=spec.verification.drop_height,
                                   name=f"{name.lower()}_periodic_{spec.verification.drop_height:g}m"))
        report = design_controller(robot, spec, workers=args.workers, optimal=optimal, progress=True)
        report.save(args.out / name)
        designs[name] = {"status": report.status, "checks": report.checks(), "summary": report.summary(),
                         "runtimes_s": report.runtimes, "wall_s": time.perf_counter() - t0,
                         "robustness_met": report.robustness_met}
        for label, mission in report.missions.items():
            if "@" in label:
                continue
            rows.append(_row(name, seeds[0], label, mission, report.run(label)))
        for run in _extra_seeds(robot, spec, report, seeds[1:], args.hops, args.workers):
            label, seed = run.label.split("|")
            if label.endswith("_commands"):
                mission = judge_commands(run, spec)
            else:
                energy = report.feedforward(label).apex_loop.point(spec.verification.drop_height).electrical_energy
                mission = judge_run(run, spec, energy)
            rows.append(_row(name, int(seed), label, mission, run))
        if name == "R1":
            shaping = _shaping_comparison(robot, spec, report, seeds, args.hops, args.workers)
        print(f"{name}: done in {time.perf_counter() - t0:.0f} s", flush=True)
    constant = [r for r in rows if not r["run"].endswith("_commands")]
    commands = [r for r in rows if r["run"].endswith("_commands")]
    result = {
        "kind": "control_validation", "version": __version__,
        "machine": {"platform": platform.platform(), "cpus": os.cpu_count(), "python": platform.python_version()},
        "wall_s": time.perf_counter() - start, "seeds": seeds, "hops": args.hops, "rows": rows, "designs": designs,
        "shaping": shaping,
        "summary": {"constant_runs": len(constant), "constant_pass": sum(r["pass"] for r in constant),
                    "constant_all_pass": all(r["pass"] for r in constant), "commands_runs": len(commands),
                    "commands_pass": sum(r["pass"] for r in commands),
                    "commands_all_pass": all(r["pass"] for r in commands)},
    }
    args.out.mkdir(parents=True, exist_ok=True)
    atomic_write_json(args.out / "validation.json", result)
    atomic_write_text(args.out / "validation.md", _md(result))
    print(_md(result))


if __name__ == "__main__":
    main()
