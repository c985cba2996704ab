"""Benchmark of the everyday costs (issue 15, speed): not a test.

Medians over ``--repeats`` runs (at least 5) of:

* the C1 guess of ``problems/r1_periodic_2m.toml``: the energy-balance guess
  (:func:`mhrtrajopt.ocp.guess.c1_guess_simulation`, its cache cleared before
  each run, and once cached), against the root search it replaced (bisection
  of ``alpha_p`` on the simulator, kept here as the reference) in the same run;
* build + first (cold) solve of ``problems/r1_periodic_2m.toml`` (fresh
  optimiser, guess cache cleared), and a warm re-solve with the motor lag
  after +2.5 % in the height (wall clock of ``solve``);
* one simulated R1 C1 hop (``alpha_p`` 65 %) from 0.25 m and from 2 m at the
  simulator's defaults (1e-10, time series) and at the maps' options;
* a failed solve and its explanation (``problems/r1_periodic_2m.toml`` at an unreachable 6 m with
  ``alpha_max`` 60 %; the reachable-height hint's cache cleared before each run), and the hint alone on
  the compiled simulator against the SciPy path (the reference, as before the threshold-law policy);
* the 20 x 20 critical map on 2 workers (``mhrtrajopt map critical``, no cache);
* ``python -m mhrtrajopt --help``.

The machine's load average is recorded with the figures: on a shared machine
they are upper bounds. Writes ``results/benchmarks/speed.json`` and ``speed.md``::

    python benchmarks/bench_speed.py [--repeats 5] [--no-map] [--out results/benchmarks]
"""

from __future__ import annotations

import argparse
import functools
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PROBLEM = ROOT / "problems" / "r1_periodic_2m.toml"


def _timed(fn, repeats: int) -> tuple[float, list[float], object]:
    times, out = [], None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), times, out


def _root_search_guess(robot, h_start: float, h_end: float, hops: int, alpha_limit: float):
    """The guess before issue 15: bisection (brentq, xtol 1e-5) of alpha_p on the simulated final height."""
    import math

    from scipy.optimize import brentq

    from mhrtrajopt.ocp.guess import _GUESS, _final_height
    from mhrtrajopt.sim.policy import ConstantReboundThrust
    from mhrtrajopt.sim.simulator import SimulationOptions, simulate

    fast = SimulationOptions(rtol=1e-8, atol=1e-8, store_time_series=False, stop_on_violation=False)
    hi = min(0.95, alpha_limit)

    @functools.cache
    def target(a: float) -> float:
        return _final_height(simulate(robot, ConstantReboundThrust(a, robot.weight), h_start, hops,
                                      options=fast)) - h_end

    alpha = hi if target(hi) < 0 else (0.0 if target(0.0) > 0 else brentq(target, 0.0, hi, xtol=1e-5))
    assert math.isfinite(alpha)
    return simulate(robot, ConstantReboundThrust(alpha, robot.weight), h_start, hops, options=_GUESS), alpha


def bench_guess(repeats: int) -> dict:
    from mhrtrajopt.ocp import load_problem
    from mhrtrajopt.ocp.guess import c1_guess_simulation

    p = load_problem(PROBLEM)
    args = (p.robot, p.start_height, p.end_height, p.n_hops, p.alpha_limit)

    def fresh():
        c1_guess_simulation.cache_clear()
        return c1_guess_simulation(*args)

    new, new_all, (sim, alpha) = _timed(fresh, repeats)
    cached, _, _ = _timed(lambda: c1_guess_simulation(*args), repeats)
    old, old_all, (_, alpha_old) = _timed(lambda: _root_search_guess(*args), repeats)
    return {"energy_balance_s": new, "energy_balance_runs_s": new_all, "cached_s": cached,
            "root_search_s": old, "root_search_runs_s": old_all, "ratio_root_search_to_energy_balance": old / new,
            "alpha_p": alpha, "alpha_p_root_search": alpha_old, "h_reached": float(sim.hops[-1].h_r)}


def bench_solve(repeats: int) -> dict:
    from mhrtrajopt.ocp import HopOptimizer, load_problem
    from mhrtrajopt.ocp.guess import c1_guess_simulation

    p = load_problem(PROBLEM)
    first, warm, its = [], [], []
    for _ in range(repeats):
        c1_guess_simulation.cache_clear()
        t0 = time.perf_counter()
        opt = HopOptimizer(p)
        cold = opt.solve(verify=False)
        first.append(time.perf_counter() - t0)
        opt._solver(True)  # the warm solver's one-off build is not part of a re-solve
        t0 = time.perf_counter()
        again = opt.solve(p.with_values(height=p.height * 1.025), verify=False)
        warm.append(time.perf_counter() - t0)
        its.append((cold.solver_stats["iterations"], again.solver_stats["iterations"]))
        assert cold.solver_stats["success"] and again.solver_stats["success"]
    return {"build_and_first_solve_s": statistics.median(first), "warm_resolve_s": statistics.median(warm),
            "cold_iterations": its[-1][0], "warm_iterations": its[-1][1], "motor_model": p.motor_model.value,
            "twr_cyc": cold.twr_cyc}


def bench_hop(repeats: int) -> dict:
    from mhrtrajopt.studies.map_cases import MAP_OPTIONS
    from mhrtrajopt.model import R1
    from mhrtrajopt.sim import SimulationOptions, simulate
    from mhrtrajopt.sim.policy import ConstantReboundThrust

    out = {}
    policy = ConstantReboundThrust(0.65, R1.weight)
    for h in (0.25, 2.0):
        for label, opts in (("default", SimulationOptions()), ("map", MAP_OPTIONS)):
            med, _, sim = _timed(lambda: simulate(R1, policy, h, 1, options=opts), repeats)
            assert sim.termination == "completed"
            out[f"{h:g}m_{label}_s"] = med
    return out


def bench_failure(repeats: int) -> dict:
    from mhrtrajopt.ocp import HopOptimizer, load_problem
    from mhrtrajopt.ocp.verify import _reachable_height, max_reachable_height

    p = load_problem(PROBLEM).with_values(height=6.0, alpha_max=0.6)
    opt = HopOptimizer(p)

    def failed():
        max_reachable_height.cache_clear()
        return opt.solve(raise_on_failure=False)

    med, _, res = _timed(failed, repeats)
    assert not res.success and "largest height reachable" in res.failure, res.failure
    hint, _, h = _timed(lambda: _reachable_height(p.robot, 0.6), repeats)
    reference, _, h_ref = _timed(lambda: _reachable_height(p.robot, 0.6, integrator="scipy"), repeats)
    assert abs(h - h_ref) <= 1e-3, (h, h_ref)
    return {"failed_solve_s": med, "iterations": res.solver_stats["iterations"], "hint_s": hint,
            "hint_scipy_s": reference, "reachable_height_m": h, "reachable_height_scipy_m": h_ref}


def _command(args: list[str], repeats: int) -> float:
    env = dict(os.environ, OMP_NUM_THREADS="1", MPLBACKEND="Agg")
    env["PYTHONPATH"] = str(ROOT) + os.pathsep + env.get("PYTHONPATH", "")

    def run():
        subprocess.run([sys.executable, "-m", "mhrtrajopt", *args], env=env, cwd=tempfile.gettempdir(),
                       stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, check=True)

    return _timed(run, repeats)[0]


def bench_map(repeats: int) -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        wall = _command(["map", "critical", "--grid", "20x20", "--workers", "2", "--no-cache", "--no-progress",
                         "--out", str(Path(tmp) / "map")], repeats)
    return {"critical_20x20_2_workers_s": wall}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--no-map", action="store_true", help="skip the 20 x 20 critical map")
    parser.add_argument("--out", type=Path, default=ROOT / "results" / "benchmarks")
    args = parser.parse_args()
    if args.repeats < 5:
        parser.error(f"--repeats {args.repeats}: at least 5 (the figures are medians)")
    from mhrtrajopt import __version__
    from mhrtrajopt.io import atomic_write_json, atomic_write_text

    load_before = os.getloadavg()
    results = {"guess": bench_guess(args.repeats)}
    print("guess", results["guess"]["energy_balance_s"], "root search", results["guess"]["root_search_s"])
    results["solve"] = bench_solve(args.repeats)
    print("solve", results["solve"])
    results["hop"] = bench_hop(max(args.repeats, 9))
    print("hop", results["hop"])
    results["failure"] = bench_failure(args.repeats)
    print("failure", results["failure"])
    results["help"] = {"help_s": _command(["--help"], max(args.repeats, 9))}
    print("help", results["help"])
    if not args.no_map:
        results["map"] = bench_map(args.repeats)
        print("map", results["map"])
    meta = {"version": __version__, "cores": os.cpu_count(), "machine": platform.machine(),
            "python": platform.python_version(), "repeats": args.repeats, "statistic": "median",
            "load_average_1_5_15_min_before": list(load_before), "load_average_1_5_15_min_after": list(os.getloadavg())}
    atomic_write_json(args.out / "speed.json", {"meta": meta, **results})
    g, s, h = results["guess"], results["solve"], results["hop"]
    ms = lambda v: f"{1000 * v:.1f}"  # noqa: E731
    lines = [f"# Speed benchmark (median of {args.repeats} runs or more, {os.cpu_count()} cores, "
             f"mhrtrajopt {__version__})", "",
             f"Load average (1, 5, 15 min) before: {', '.join(f'{v:.2f}' for v in load_before)}; after: "
             f"{', '.join(f'{v:.2f}' for v in os.getloadavg())}. A load above the core count means a shared, "
             "busy machine: the times are then upper bounds, the ratios measured in the same run hold better.", "",
             "| what | median [ms] |", "|---|---|",
             f"| C1 guess of r1_periodic_2m, energy balance (uncached) | {ms(g['energy_balance_s'])} |",
             f"| C1 guess, the same numbers again (cached) | {ms(g['cached_s'])} |",
             f"| C1 guess by the former root search (reference) | {ms(g['root_search_s'])} |",
             f"| build + first solve of r1_periodic_2m ({s['cold_iterations']} iterations) | "
             f"{ms(s['build_and_first_solve_s'])} |",
             f"| warm re-solve, motor lag, +2.5 % height ({s['warm_iterations']} iterations) | "
             f"{ms(s['warm_resolve_s'])} |"]
    for key, value in h.items():
        height, label = key.split("_")[:2]
        what = "simulator defaults (1e-10, time series)" if label == "default" else "map options (1e-8, no series)"
        lines.append(f"| one R1 C1 hop from {height}, {what} | {ms(value)} |")
    fail = results["failure"]
    lines += [f"| failed solve + explanation, r1_periodic_2m at 6 m, alpha_max 60 % ({fail['iterations']} IPOPT "
              f"iterations) | {ms(fail['failed_solve_s'])} |",
              f"| its reachable-height hint, compiled simulator | {ms(fail['hint_s'])} |",
              f"| the hint on the SciPy path (reference) | {ms(fail['hint_scipy_s'])} |"]
    lines.append(f"| `python -m mhrtrajopt --help` | {ms(results['help']['help_s'])} |")
    if "map" in results:
        lines.append(f"| `mhrtrajopt map critical --grid 20x20 --workers 2` | "
                     f"{ms(results['map']['critical_20x20_2_workers_s'])} |")
    lines += ["", f"Guess: the root search takes {g['ratio_root_search_to_energy_balance']:.1f}x the energy-balance "
              f"guess (alpha_p {g['alpha_p']:.6f} against {g['alpha_p_root_search']:.6f}; the guess hop reaches "
              f"{g['h_reached']:.4f} m for 2 m)."]
    atomic_write_text(args.out / "speed.md", "\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
