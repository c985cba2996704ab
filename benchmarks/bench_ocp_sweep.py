"""Benchmark of an optimiser height sweep with and without warm starts.

Solves the periodic R1 problem at 21 heights (1.0 to 3.0 m) through one built
NLP, once warm-starting every height from the previous solution and its
multipliers, once cold from the simulated C1 guess each time (verification
off in both, so only the solves are compared). Reports cases per second,
IPOPT iterations and the largest difference of the optima; median over
``--repeats`` runs. Writes ``results/benchmarks/ocp_sweep.json`` and ``.md``.

Run: ``python benchmarks/bench_ocp_sweep.py [--repeats 3]``
"""

from __future__ import annotations

import argparse
import os
import statistics
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
HEIGHTS = [round(1.0 + 0.1 * k, 10) for k in range(21)]


def _sweep(warm: bool) -> dict:
    from mhrtrajopt.model import R1
    from mhrtrajopt.ocp import HopOptimizer, HopProblem

    prob = HopProblem(kind="periodic", robot=R1, height=HEIGHTS[0])
    opt = HopOptimizer(prob)
    opt._solver(False), opt._solver(True)  # build both solvers outside the timing
    t0 = time.perf_counter()
    sols = [opt.solve(prob.with_values(height=h), warm_start=warm, verify=False) for h in HEIGHTS]
    wall = time.perf_counter() - t0
    return {"wall_s": wall, "cases_per_s": len(HEIGHTS) / wall,
            "iterations": sum(s.solver_stats["iterations"] for s in sols),
            "ipopt_s": sum(s.solver_stats["t_wall_ipopt"] for s in sols),
            "twr_cyc": [s.twr_cyc for s in sols]}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--out", type=Path, default=ROOT / "results" / "benchmarks")
    args = parser.parse_args()
    from mhrtrajopt import __version__
    from mhrtrajopt.io import atomic_write_json, atomic_write_text

    out = {}
    for mode in ("warm", "cold"):
        runs = [_sweep(mode == "warm") for _ in range(args.repeats)]
        out[mode] = {k: statistics.median(r[k] for r in runs) for k in ("wall_s", "cases_per_s", "iterations",
                                                                          "ipopt_s")}
        out[mode]["twr_cyc"] = runs[-1]["twr_cyc"]
    diff = float(np.max(np.abs(np.array(out["warm"]["twr_cyc"]) - np.array(out["cold"]["twr_cyc"]))))
    meta = {"version": __version__, "cores": os.cpu_count(), "repeats": args.repeats, "heights_m": HEIGHTS,
            "statistic": "median", "max_twr_cyc_difference_warm_vs_cold": diff}
    atomic_write_json(args.out / "ocp_sweep.json", {"meta": meta, **out})
    w, c = out["warm"], out["cold"]
    text = "\n".join([
        f"# Optimiser height sweep, warm vs cold (median of {args.repeats}, {os.cpu_count()} cores, "
        f"mhrtrajopt {__version__})", "",
        f"R1 periodic hop at {len(HEIGHTS)} heights 1.0-3.0 m through one built NLP, verification off.", "",
        "| mode | cases/s | wall [s] | IPOPT [s] | total iterations |", "|---|---|---|---|---|",
        f"| warm (previous solution + multipliers) | {w['cases_per_s']:.2f} | {w['wall_s']:.2f} | {w['ipopt_s']:.2f} "
        f"| {w['iterations']:.0f} |",
        f"| cold (simulated C1 guess each time) | {c['cases_per_s']:.2f} | {c['wall_s']:.2f} | {c['ipopt_s']:.2f} "
        f"| {c['iterations']:.0f} |", "",
        f"Speed-up {w['cases_per_s'] / c['cases_per_s']:.2f}x; largest TWR_cyc difference between the two "
        f"sweeps {diff:.2e}.", ""])
    atomic_write_text(args.out / "ocp_sweep.md", text)
    print(text)


if __name__ == "__main__":
    main()
