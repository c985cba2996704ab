"""Benchmark of the hybrid simulator: one R1 C1 hop on the SciPy path and on the compiled path (not a test).

Measures, with medians over repeats, the wall and CPU time of one simulated
hop (``simulate(R1, C1, h, hops=1)``: the whole call, set-up included) at
drop heights 0.25 m and 2 m on both integrators (``SimulationOptions.integrator
= "scipy"`` and ``"compiled"``), with the time series off (as the sweeps and
maps run it) and on (the default), and checks that both paths give the same
hop (the largest relative difference of the apex heights). The aim of issue
15: one hop <= 2 ms on the compiled path.

Writes ``results/benchmarks/sim.json`` and ``sim.md``::

    python benchmarks/bench_sim.py [--repeats 200] [--scipy-repeats 20] [--out results/benchmarks]
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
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


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=200, help="repeats of the compiled path")
    ap.add_argument("--scipy-repeats", type=int, default=20, help="repeats of the SciPy path")
    ap.add_argument("--out", type=Path, default=Path(__file__).resolve().parents[1] / "results" / "benchmarks")
    args = ap.parse_args(argv)
    if args.repeats < 1 or args.scipy_repeats < 1:
        print("--repeats and --scipy-repeats must be >= 1", file=sys.stderr)
        return 2
    lib = compiled.library(R1.model)
    if isinstance(lib, str):
        print(f"the compiled simulator is not available: {lib}", file=sys.stderr)
        return 1
    compiler = compiled._compiler()
    machine = {
        "cpu_count": os.cpu_count(), "cpus_available": len(os.sched_getaffinity(0)),
        "platform": platform.platform(), "python": sys.version.split()[0], "numpy": np.__version__,
        "scipy": scipy.__version__, "casadi": casadi.__version__, "compiler": compiler[1] if compiler else None,
        "numpy_blas_found": compiled.numpy_blas() is not None, "load_average_start": os.getloadavg(),
    }
    policy = make_strategy("C1", R1, alpha_p=ALPHA_P)
    rows = []
    try:
        for store in (False, True):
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
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    machine["load_average_end"] = os.getloadavg()
    report = {"version": __version__, "machine": machine, "alpha_p": ALPHA_P, "rows": rows,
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
    return "\n".join(lines)


if __name__ == "__main__":
    sys.exit(main())
