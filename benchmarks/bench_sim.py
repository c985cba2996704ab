"""Benchmark of the hybrid simulator: one R1 C1 hop on the SciPy path and on the compiled path (not a test).

Measures, with medians over repeats, the wall and CPU time of one simulated
hop (``simulate(R1, C1, h, hops=1)``: the whole call, set-up included) at
drop heights 0.25 m and 2 m on both integrators (``SimulationOptions.integrator
= "scipy"`` and ``"compiled"``), with the time series off (as the sweeps and
maps run it) and on (the default), and checks that both paths give the same
hop (the largest relative difference of the apex heights). The aim of issue
15: one hop <= 2 ms on the compiled path.

A second section times the verification of an optimum (``verify_solution``,
which plays the optimal thrust back in the simulator: a
:class:`~mhrtrajopt.ocp.verify.PlaybackPolicy`) and ``solve()`` end to end
(the verification included) for the R1 periodic 2 m hop, with the re-simulation
on the SciPy path ("before": how every verification ran until the compiled
path learnt the playback policy) and on the compiled path ("after").

Writes ``results/benchmarks/sim.json`` and ``sim.md``::

    python benchmarks/bench_sim.py [--repeats 200] [--scipy-repeats 20] [--verify-repeats 10] [--solve-repeats 5]
                                   [--skip-hops] [--out results/benchmarks]

``--skip-hops`` keeps the hop rows of an existing ``sim.json`` and reruns only the verification section.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import time
from pathlib import Path

import casadi
import numpy as np
import scipy

from mhrtrajopt import __version__
from mhrtrajopt.io import atomic_write_json, atomic_write_text
from mhrtrajopt.model import R1
from mhrtrajopt.sim import SimulationOptions, compiled, simulate
from mhrtrajopt.sim.strategies import make_strategy

ALPHA_P = 0.576  # the C1 thrust of bench_sweep's one-hop cost [-]
HEIGHTS = (0.25, 2.0)  # [m]


def _time_hops(policy, height: float, store: bool, repeats: int, scipy_repeats: int) -> dict:
    """Median wall and CPU seconds of one ``simulate`` call on each path, and their results.

    The two paths run interleaved (one SciPy hop, then ``repeats // scipy_repeats`` compiled hops), so both
    see the same load of the shared machine and their ratio is fair even when the absolute times are not.
    """
    options = {path: SimulationOptions(store_time_series=store, integrator=path) for path in ("scipy", "compiled")}
    results = {path: simulate(R1, policy, height, options=opt) for path, opt in options.items()}  # warm-up
    wall: dict[str, list[float]] = {"scipy": [], "compiled": []}
    cpu: dict[str, list[float]] = {"scipy": [], "compiled": []}
    per_round = max(1, repeats // scipy_repeats)
    for _ in range(scipy_repeats):
        for path, count in (("scipy", 1), ("compiled", per_round)):
            for _ in range(count):
                w0, c0 = time.perf_counter(), time.process_time()
                simulate(R1, policy, height, options=options[path])
                wall[path].append(time.perf_counter() - w0)
                cpu[path].append(time.process_time() - c0)
    return {path: {"wall_ms": 1e3 * statistics.median(wall[path]), "cpu_ms": 1e3 * statistics.median(cpu[path]),
                   "wall_min_ms": 1e3 * min(wall[path]), "repeats": len(wall[path]),
                   "h_r": results[path].hops[0].h_r, "integrator": results[path].inputs["integrator"]}
            for path in options}


def _time_verification(verify_repeats: int, solve_repeats: int) -> dict:
    """Median seconds of ``verify_solution`` and of ``solve()`` (verification included) on each path.

    The re-simulation's path is chosen by replacing ``verify.SimulationOptions`` (the verification's
    options) with ``SimulationOptions(integrator=path)``; the two paths alternate, so both see the same load.
    """
    from mhrtrajopt.ocp import HopProblem, solve, verify

    problem = HopProblem(kind="periodic", robot=R1, height=2.0)
    original = verify.SimulationOptions
    paths = ("scipy", "compiled")

    def use(path: str) -> None:
        verify.SimulationOptions = lambda: original(integrator=path)

    try:
        solution = solve(problem, verify=False)
        reports = {}
        for path in paths:  # warm-up (compilation, caches) and the results
            use(path)
            reports[path] = verify.verify_solution(solution)
            solve(problem)
        times: dict[str, dict[str, list[float]]] = {p: {"verify": [], "verify_cpu": [], "solve": []} for p in paths}
        for _ in range(verify_repeats):
            for path in paths:
                use(path)
                w0, c0 = time.perf_counter(), time.process_time()
                verify.verify_solution(solution)
                times[path]["verify"].append(time.perf_counter() - w0)
                times[path]["verify_cpu"].append(time.process_time() - c0)
        for _ in range(solve_repeats):
            for path in paths:
                use(path)
                w0 = time.perf_counter()
                sol = solve(problem)
                times[path]["solve"].append(time.perf_counter() - w0)
                assert sol.status == "solved", sol.status
    finally:
        verify.SimulationOptions = original
    out = {"problem": "HopProblem(kind='periodic', robot=R1, height=2.0) (defaults: motor lag, hermite-simpson)",
           "verify_repeats": verify_repeats, "solve_repeats": solve_repeats}
    for path in paths:
        r = reports[path]
        out[path] = {"verify_ms": 1e3 * statistics.median(times[path]["verify"]),
                     "verify_cpu_ms": 1e3 * statistics.median(times[path]["verify_cpu"]),
                     "solve_s": statistics.median(times[path]["solve"]),
                     "max_apex_height_error": r.max_apex_height_error,
                     "max_phase_time_error": r.max_phase_time_error,
                     "max_ledger_residual_simulated": r.max_ledger_residual_simulated}
    out["verify_ratio"] = out["scipy"]["verify_ms"] / out["compiled"]["verify_ms"]
    out["solve_ratio"] = out["scipy"]["solve_s"] / out["compiled"]["solve_s"]
    out["reports_equal"] = all(out["scipy"][k] == out["compiled"][k] for k in (
        "max_apex_height_error", "max_phase_time_error", "max_ledger_residual_simulated"))
    return out



def _version_line(compiler: str) -> str:
    """The first line of ``compiler --version`` (the toolbox keys its cache by the file, not by this)."""
    out = subprocess.run([compiler, "--version"], capture_output=True, text=True, timeout=30)
    return (out.stdout.splitlines() or [""])[0]

def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=200, help="repeats of the compiled path")
    ap.add_argument("--scipy-repeats", type=int, default=20, help="repeats of the SciPy path")
    ap.add_argument("--verify-repeats", type=int, default=10, help="repeats of verify_solution per path")
    ap.add_argument("--solve-repeats", type=int, default=5, help="repeats of solve() per path")
    ap.add_argument("--skip-hops", action="store_true", help="keep the hop rows of an existing sim.json")
    ap.add_argument("--out", type=Path, default=Path(__file__).resolve().parents[1] / "results" / "benchmarks")
    args = ap.parse_args(argv)
    if min(args.repeats, args.scipy_repeats, args.verify_repeats, args.solve_repeats) < 1:
        print("--repeats, --scipy-repeats, --verify-repeats and --solve-repeats must be >= 1", file=sys.stderr)
        return 2
    previous = None
    if args.skip_hops:
        try:
            previous = json.loads((args.out / "sim.json").read_text())
        except (OSError, ValueError) as exc:
            print(f"--skip-hops needs a readable {args.out / 'sim.json'}: {exc}", file=sys.stderr)
            return 2
    lib = compiled.library(R1.model)
    if isinstance(lib, str):
        print(f"the compiled simulator is not available: {lib}", file=sys.stderr)
        return 1
    compiler = compiled._compiler()
    machine = {
        "cpu_count": os.cpu_count(), "cpus_available": len(os.sched_getaffinity(0)),
        "platform": platform.platform(), "python": sys.version.split()[0], "numpy": np.__version__,
        "scipy": scipy.__version__, "casadi": casadi.__version__, "compiler": _version_line(compiler[0]) if compiler else None,
        "numpy_blas_found": compiled.numpy_blas() is not None, "load_average_start": os.getloadavg(),
    }
    policy = make_strategy("C1", R1, alpha_p=ALPHA_P)
    rows = [] if previous is None else previous["rows"]
    try:
        for store in (False, True) if previous is None else ():
            for h in HEIGHTS:
                row = {"height": h, "store_time_series": store,
                       **_time_hops(policy, h, store, args.repeats, args.scipy_repeats)}
                row["ratio_wall"] = row["scipy"]["wall_ms"] / row["compiled"]["wall_ms"]
                row["ratio_cpu"] = row["scipy"]["cpu_ms"] / row["compiled"]["cpu_ms"]
                row["h_r_rel_diff"] = abs(row["compiled"]["h_r"] - row["scipy"]["h_r"]) / row["scipy"]["h_r"]
                rows.append(row)
                print(f"h = {h:g} m, series {'on' if store else 'off'}: scipy {row['scipy']['wall_ms']:.2f} ms, "
                      f"compiled {row['compiled']['wall_ms']:.3f} ms wall ({row['compiled']['cpu_ms']:.3f} ms CPU), "
                      f"x{row['ratio_wall']:.1f}", flush=True)
        verification = _time_verification(args.verify_repeats, args.solve_repeats)
        vs, vc = verification["scipy"], verification["compiled"]
        print(f"verify_solution: scipy {vs['verify_ms']:.1f} ms, compiled {vc['verify_ms']:.1f} ms; solve(): "
              f"scipy {vs['solve_s']:.2f} s, compiled {vc['solve_s']:.2f} s", flush=True)
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    machine["load_average_end"] = os.getloadavg()
    if previous is not None:
        machine["hops_measured_with"] = previous["machine"]
    report = {"version": __version__, "machine": machine, "alpha_p": ALPHA_P, "rows": rows,
              "verification": verification,
              "aim_ms": 2.0, "options": "SimulationOptions() defaults (rtol = atol = 1e-10, DOP853)"}
    args.out.mkdir(parents=True, exist_ok=True)
    atomic_write_json(args.out / "sim.json", report)
    atomic_write_text(args.out / "sim.md", _markdown(report))
    return 0


def _estimates(rep: dict) -> list[tuple[float, bool, float]]:
    """The compiled hop on the idle machine of issue 15 (its SciPy times divided by the measured CPU speed-ups)."""
    idle = {0.25: 22.7, 2.0: 28.3}  # [ms], SciPy, issue 15
    return [(r["height"], r["store_time_series"], idle[r["height"]] / r["ratio_cpu"]) for r in rep["rows"]]


def _markdown(rep: dict) -> str:
    m = rep["machine"]
    load0 = ", ".join(f"{v:.2f}" for v in m["load_average_start"])
    load1 = ", ".join(f"{v:.2f}" for v in m["load_average_end"])
    lines = [
        "# Simulator benchmark: one R1 C1 hop, SciPy vs compiled",
        "",
        f"mhrtrajopt {rep['version']}; {m['cpus_available']} CPUs available ({m['cpu_count']} in the machine); "
        f"{m['platform']}; Python {m['python']}, NumPy {m['numpy']}, SciPy {m['scipy']}, CasADi {m['casadi']}; "
        f"compiler: {m['compiler']}; NumPy's BLAS found: {m['numpy_blas_found']}. "
        f"Load average at start {load0}, at end {load1}: the machine is shared with other sessions and loaded, "
        "so the wall times are inflated; the CPU times are less affected.",
        "",
        f"`simulate(R1, make_strategy('C1', R1, alpha_p={rep['alpha_p']}), h, hops=1)` with "
        f"{rep['options']}; the whole call (set-up, phase logic, trajectories, ledger). Medians over the repeats; "
        f"the aim is {rep['aim_ms']:g} ms per hop on the compiled path.",
        "",
        "| h [m] | time series | SciPy wall [ms] | SciPy CPU [ms] | compiled wall [ms] | compiled CPU [ms] "
        "| compiled min wall [ms] | speed-up (wall) | speed-up (CPU) | h_r rel. difference |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rep["rows"]:
        s, c = r["scipy"], r["compiled"]
        lines.append(
            f"| {r['height']:g} | {'on' if r['store_time_series'] else 'off'} | {s['wall_ms']:.2f} | {s['cpu_ms']:.2f} "
            f"| {c['wall_ms']:.3f} | {c['cpu_ms']:.3f} | {c['wall_min_ms']:.3f} | {r['ratio_wall']:.1f} "
            f"| {r['ratio_cpu']:.1f} | {r['h_r_rel_diff']:.1e} |")
    lines += [
        "",
        "Repeats: SciPy " + str(rep["rows"][0]["scipy"]["repeats"]) + ", compiled "
        + str(rep["rows"][0]["compiled"]["repeats"]) + ", interleaved (one SciPy hop, then a batch of compiled "
        "hops), so both paths see the same load and the speed-ups are fair. On an idle machine the SciPy hop "
        "took 22.7 ms (0.25 m) and 28.3 ms (2 m) (issue 15); the speed-ups put the compiled hop at "
        + ", ".join(f"{est:.2f} ms ({h:g} m, series {'on' if st else 'off'})" for h, st, est in _estimates(rep))
        + " there (an estimate, not a measurement). \"time series off\" is "
        "`store_time_series=False` (the sweeps, maps and steady-state searches); contact phases are still sampled "
        "densely for their path checks. The compiled path integrates each phase in C (SciPy's DOP853 and event "
        "location transcribed, summing through NumPy's BLAS) on CasADi-generated model code; Python keeps the "
        "phase logic, which is now most of the time.",
        "",
    ]
    if "hops_measured_with" in m:
        h = m["hops_measured_with"]
        lines += [f"(The hop rows above were measured in an earlier run: load average at its start "
                  f"{', '.join(f'{v:.2f}' for v in h['load_average_start'])}; this run redid the section below.)", ""]
    v = rep.get("verification")
    if v is not None:
        s, c = v["scipy"], v["compiled"]
        lines += [
            "## Verification of an optimum: the played-back schedule on the compiled path",
            "",
            f"{v['problem']}. `verify_solution` re-simulates the optimum with a `PlaybackPolicy` (per phase a "
            "PPoly of (U1, U2) in normalised time), which the compiled path now evaluates in C as "
            "`scipy.interpolate.PPoly.__call__` does. \"Before\" is the re-simulation on the SciPy path (how every "
            "verification ran until now), \"after\" on the compiled path. Medians over "
            f"{v['verify_repeats']} verifications and {v['solve_repeats']} solves per path, the paths alternating; "
            "the machine is loaded (see the load averages above), so the absolute times are inflated.",
            "",
            "| | before (SciPy) | after (compiled) | speed-up |",
            "|---|---|---|---|",
            f"| `verify_solution` wall [ms] | {s['verify_ms']:.1f} | {c['verify_ms']:.1f} | {v['verify_ratio']:.1f} |",
            f"| `verify_solution` CPU [ms] | {s['verify_cpu_ms']:.1f} | {c['verify_cpu_ms']:.1f} "
            f"| {s['verify_cpu_ms'] / c['verify_cpu_ms']:.1f} |",
            f"| `solve()` end to end, verification included, wall [s] | {s['solve_s']:.2f} | {c['solve_s']:.2f} "
            f"| {v['solve_ratio']:.2f} |",
            "",
            f"The two reports agree: apex height error {s['max_apex_height_error']:.6e} m vs "
            f"{c['max_apex_height_error']:.6e} m, phase time error {s['max_phase_time_error']:.6e} s vs "
            f"{c['max_phase_time_error']:.6e} s, ledger residual {s['max_ledger_residual_simulated']:.6e} J vs "
            f"{c['max_ledger_residual_simulated']:.6e} J (identical: {v['reports_equal']}). The rest of a solve is "
            "IPOPT, the problem's construction and what remains of the verification (the dense-grid violation "
            "check, the interpolants, the phase logic in Python; not profiled here).",
            "",
        ]
    return "\n".join(lines)


if __name__ == "__main__":
    sys.exit(main())
