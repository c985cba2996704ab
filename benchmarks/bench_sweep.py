"""Benchmark of the sweep engine on the critical-TWR map (not a test).

Measures, with medians over repeats:

* the cost of one hop (R1, C1, 0.25 m) at the integrator tolerances used in
  root finding (1e-10, the steady-state default, and 1e-8, the maps' default);
* cases per second of the critical map (``critical_map`` cases, a sub-grid of
  the paper's 0.05-5 kg x 40-95 % range) on 1 and 2 workers, with the maps'
  default options, and on 1 worker with the variants that decide the cost
  (tolerance 1e-10, no warm start), with the simulations per case and the CPU
  seconds per case (so other load on the machine can be told apart);
* the wall time of the full 20 x 20 critical map on 2 workers (the aim: <= 30 s).

Writes ``results/benchmarks/sweep.json`` and ``sweep.md``::

    python benchmarks/bench_sweep.py [--repeats 3] [--grid 6x6] [--no-full] [--out results/benchmarks]
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import sys
import time
from pathlib import Path

import numpy as np

from mhrtrajopt import __version__
from mhrtrajopt.studies.map_cases import MAP_OPTIONS, CriticalTWRCase
from mhrtrajopt.studies.maps import CRITICAL_FRACTION_RANGE, CRITICAL_MASS_RANGE, critical_map
from mhrtrajopt.sweep.engine import run_sweep
from mhrtrajopt.io import atomic_write_json, atomic_write_text
from mhrtrajopt.model import R1
from mhrtrajopt.sim import SimulationOptions
from mhrtrajopt.sim.strategies import make_strategy


class CpuTimed:
    """Wraps a case kind and adds the CPU seconds of each case (``cpu_s``) to its outputs."""

    def __init__(self, inner):
        self.inner = inner
        self.kind = f"bench_{inner.kind}"

    def params(self):
        return self.inner.params()

    def start_chunk(self):
        self.inner.start_chunk()

    def observe(self, inputs, outputs, ok):
        self.inner.observe(inputs, outputs, ok)

    def __call__(self, inputs):
        t0 = time.process_time()
        out = dict(self.inner(inputs))
        out["cpu_s"] = time.process_time() - t0
        return out


def _hop_cost(rtol: float, repeats: int) -> float:
    from mhrtrajopt.steady.steady_state import apex_map

    policy = make_strategy("C1", R1, alpha_p=0.576)
    opts = SimulationOptions(rtol=rtol, atol=rtol, store_time_series=False)
    apex_map(R1, policy, 0.25, opts, apex_thrust="settled")
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        apex_map(R1, policy, 0.25, opts, apex_thrust="settled")
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def _grid_cases(n_mass: int, n_frac: int) -> list[dict]:
    masses = np.geomspace(*CRITICAL_MASS_RANGE, n_mass)
    fractions = np.linspace(*CRITICAL_FRACTION_RANGE, n_frac)
    return [{"point": "grid", "m_total": float(f"{m:.12g}"), "body_fraction": float(f"{f:.12g}")}
            for f in fractions for m in masses]


def _run(cases, kind, workers: int, repeats: int, chunksize: int | None = None) -> dict:
    walls, cpu, sims, failed = [], [], [], 0
    for _ in range(repeats):
        result = run_sweep(cases, kind, workers=workers, progress=False, chunksize=chunksize)
        walls.append(result.wall_time)
        cpu.extend(r.outputs.get("cpu_s", np.nan) for r in result if r.ok)
        sims.extend(r.outputs.get("n_simulations", np.nan) for r in result if r.ok)
        failed = result.n_failed
    wall = statistics.median(walls)
    return {"workers": workers, "cases": len(cases), "repeats": repeats, "chunksize": result.chunksize,
            "wall_s_median": wall,
            "wall_s_all": walls, "cases_per_s": len(cases) / wall, "cpu_s_per_case_mean": float(np.nanmean(cpu)),
            "simulations_per_case_mean": float(np.nanmean(sims)), "failed": failed}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--grid", default="8x8", help="sub-grid for the cases/s runs, NxM (chunks of N cases)")
    ap.add_argument("--no-full", action="store_true", help="skip the full 20 x 20 map")
    ap.add_argument("--out", type=Path, default=Path(__file__).resolve().parents[1] / "results" / "benchmarks")
    args = ap.parse_args(argv)
    n_mass, n_frac = (int(v) for v in args.grid.lower().split("x"))
    cases = _grid_cases(n_mass, n_frac)
    machine = {
        "cpu_count": os.cpu_count(), "cpus_available": len(os.sched_getaffinity(0)),
        "platform": platform.platform(), "python": sys.version.split()[0], "load_average_start": os.getloadavg(),
    }
    print(f"machine: {machine}", flush=True)
    report: dict = {"kind": "benchmark_sweep", "version": __version__, "machine": machine,
                    "grid": args.grid, "repeats": args.repeats}
    report["hop_cost_s"] = {f"rtol={r:g}": _hop_cost(r, 2 * args.repeats + 1) for r in (1e-10, 1e-8)}
    print(f"hop cost: {report['hop_cost_s']}", flush=True)
    runs = {}
    chunk = n_mass  # one chunk per body-fraction row, as in the full map (13 cases per chunk there)
    default = CpuTimed(CriticalTWRCase(R1))
    for workers in (1, 2):
        runs[f"maps default, {workers} worker(s)"] = _run(cases, default, workers, args.repeats, chunk)
        print(runs, flush=True)
    tight = CpuTimed(CriticalTWRCase(R1, options=SimulationOptions(store_time_series=False)))
    runs["rtol 1e-10, 1 worker"] = _run(cases, tight, 1, args.repeats, chunk)
    cold = CpuTimed(CriticalTWRCase(R1, options=MAP_OPTIONS, warm_start=False))
    runs["no warm start, 1 worker"] = _run(cases, cold, 1, args.repeats, chunk)
    report["runs"] = runs
    if not args.no_full:
        t0 = time.perf_counter()
        full = critical_map("R1", workers=2, progress=False)
        wall = time.perf_counter() - t0
        # the same 400 grid cases with CPU timing: what an otherwise idle 2-core machine would need
        timed = run_sweep(_grid_cases(20, 20), default, workers=2, progress=False)
        cpu_total = float(sum(r.outputs.get("cpu_s", 0.0) for r in timed))
        report["full_20x20_2_workers"] = {
            "cases": len(full.sweep), "wall_s": wall, "failed": full.sweep.n_failed, "aim_s": 30.0,
            "cpu_s_total": cpu_total, "idle_2_core_estimate_s": cpu_total / 2.0,
            "simulations_per_case_mean": float(np.mean([r.outputs["n_simulations"] for r in full.sweep if r.ok])),
        }
        print(report["full_20x20_2_workers"], flush=True)
    machine["load_average_end"] = os.getloadavg()
    args.out.mkdir(parents=True, exist_ok=True)
    atomic_write_json(args.out / "sweep.json", report)
    atomic_write_text(args.out / "sweep.md", _markdown(report))
    print(f"wrote {args.out / 'sweep.json'} and {args.out / 'sweep.md'}")
    return 0


def _markdown(rep: dict) -> str:
    m = rep["machine"]
    lines = [
        "# Sweep benchmark: critical-TWR map (R1 scaled, C1 steady state at 0.25 m)",
        "",
        f"mhrtrajopt {rep['version']}; {m['cpus_available']} CPUs available ({m['cpu_count']} in the machine); "
        f"{m['platform']}; Python {m['python']}; load average at start "
        f"{', '.join(f'{v:.2f}' for v in m['load_average_start'])}, at end "
        f"{', '.join(f'{v:.2f}' for v in m['load_average_end'])} (other work on the machine slows the wall times; "
        "the CPU seconds per case are less affected).",
        "",
        f"One hop (R1, C1, 0.25 m): {1e3 * rep['hop_cost_s']['rtol=1e-10']:.1f} ms at rtol 1e-10, "
        f"{1e3 * rep['hop_cost_s']['rtol=1e-08']:.1f} ms at rtol 1e-8 (medians).",
        "",
        f"Sub-grid {rep['grid']} of the map, medians over {rep['repeats']} repeats:",
        "",
        "| run | cases | wall [s] | cases/s | CPU s per case | hops per case | cores used | failed |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for name, r in rep["runs"].items():
        used = r["cpu_s_per_case_mean"] * r["cases"] / r["wall_s_median"]  # CPU seconds of the cases per wall second
        lines.append(f"| {name} | {r['cases']} | {r['wall_s_median']:.2f} | {r['cases_per_s']:.2f} | "
                     f"{r['cpu_s_per_case_mean']:.3f} | {r['simulations_per_case_mean']:.2f} | {used:.2f} | "
                     f"{r['failed']} |")
    full = rep.get("full_20x20_2_workers")
    if full:
        lines += ["", f"Full 20 x 20 map (+3 labelled points, {full['cases']} cases, "
                      f"{full['simulations_per_case_mean']:.2f} hops per case) on 2 workers: {full['wall_s']:.1f} s "
                      f"wall (aim {full['aim_s']:.0f} s); {full['failed']} failed. Its 400 grid cases take "
                      f"{full['cpu_s_total']:.1f} CPU s in the workers, i.e. about "
                      f"{full['idle_2_core_estimate_s']:.1f} s on two otherwise idle cores (plus ~1 s pool start).",
                  "", "\"cores used\" is the CPU time of the cases per wall second: below the worker count when "
                      "other sessions load the machine (Linux autogroup scheduling shares the CPUs between "
                      "sessions, not processes, so extra workers of one sweep gain little on a busy machine) and "
                      "when the pool start-up (about 1 s per spawned worker: imports and model build) is not "
                      "amortised."]
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    sys.exit(main())
