"""Benchmark of the hop optimiser: build time, cold solve, warm re-solve and iterations.

For every shipped problem file: the NLP build (expression graph) plus the
IPOPT solver construction, a cold solve from the simulated C1 guess, and a
warm re-solve after a small change of the target (+2.5 % height, or the end
height for transitions and chains) from the previous solution and its
multipliers. Times inside IPOPT are IPOPT's own wall clock (``t_wall_total``);
each figure is the median over ``--repeats`` fresh runs. Writes
``results/benchmarks/ocp.json`` and ``ocp.md``.

Run: ``python benchmarks/bench_ocp.py [--repeats 5]``
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _one(problem_path: Path) -> dict:
    from mhrtrajopt.ocp import HopOptimizer, load_problem

    prob = load_problem(problem_path)
    t0 = time.perf_counter()
    opt = HopOptimizer(prob)
    opt._solver(False)
    build = time.perf_counter() - t0
    t0 = time.perf_counter()
    opt._solver(True)
    build_warm = time.perf_counter() - t0
    cold = opt.solve(verify=False)
    if prob.periodic:
        new = prob.with_values(height=prob.height * 1.025)
    else:
        new = prob.with_values(h_end=prob.h_end * 1.025)
    warm = opt.solve(new, verify=False)
    return {
        "build_s": build,
        "warm_solver_build_s": build_warm,
        "nlp_graph_s": opt.nlp.build_time,
        "cold_ipopt_s": cold.solver_stats["t_wall_ipopt"],
        "cold_iterations": cold.solver_stats["iterations"],
        "warm_ipopt_s": warm.solver_stats["t_wall_ipopt"],
        "warm_iterations": warm.solver_stats["iterations"],
        "n_variables": cold.solver_stats["n_variables"],
        "n_constraints": cold.solver_stats["n_constraints"],
        "twr_cyc": cold.twr_cyc,
        "status": [cold.solver_stats["return_status"], warm.solver_stats["return_status"]],
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--out", type=Path, default=ROOT / "results" / "benchmarks")
    args = parser.parse_args()
    from mhrtrajopt import __version__
    from mhrtrajopt.io import atomic_write_json, atomic_write_text

    rows = {}
    for path in sorted((ROOT / "problems").glob("*.toml")):
        runs = [_one(path) for _ in range(args.repeats)]
        med = {k: statistics.median(r[k] for r in runs) for k in runs[0] if isinstance(runs[0][k], (int, float))}
        med["status"] = runs[-1]["status"]
        rows[path.stem] = med
        print(f"{path.stem:28s} build {1000 * med['build_s']:6.0f} ms  cold {1000 * med['cold_ipopt_s']:6.1f} ms "
              f"({med['cold_iterations']:.0f} it)  warm {1000 * med['warm_ipopt_s']:6.1f} ms "
              f"({med['warm_iterations']:.0f} it)  n = {med['n_variables']:.0f}")
    meta = {"version": __version__, "cores": os.cpu_count(), "machine": platform.machine(),
            "python": platform.python_version(), "repeats": args.repeats, "statistic": "median"}
    atomic_write_json(args.out / "ocp.json", {"meta": meta, "problems": rows})
    lines = [f"# Optimiser benchmark (median of {args.repeats} runs, {os.cpu_count()} cores, "
             f"mhrtrajopt {__version__})", "",
             "Build = NLP graph + the (cold) IPOPT solver; the warm-start solver is built once more, on the first "
             "warm solve (column 'warm build'); cold = from the simulated C1 guess; "
             "warm = after +2.5 % in the target height, from the previous solution with multipliers. "
             "Times are IPOPT's own wall clock.", "",
             "| problem | variables | build [ms] | warm build [ms] | cold [ms] | cold iterations | warm [ms] "
             "| warm iterations |",
             "|---|---|---|---|---|---|---|---|"]
    for name, r in rows.items():
        lines.append(f"| {name} | {r['n_variables']:.0f} | {1000 * r['build_s']:.0f} | "
                     f"{1000 * r['warm_solver_build_s']:.0f} | {1000 * r['cold_ipopt_s']:.1f} "
                     f"| {r['cold_iterations']:.0f} | {1000 * r['warm_ipopt_s']:.1f} | {r['warm_iterations']:.0f} |")
    lines += ["", "Aims (issue 4, 3-phase planar hop): warm <= 20 ms, cold <= 50 ms inside IPOPT, build <= 300 ms."]
    atomic_write_text(args.out / "ocp.md", "\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
