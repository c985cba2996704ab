"""Benchmark of the digital controller on the hybrid simulator: SciPy path vs compiled path (not a test).

Measures, with medians over repeats, the wall and CPU time of one closed-loop
multi-hop flight of the default flown controller (the control package's
:class:`~mhrtrajopt.control.controller.SampledCascadePD` with the default
spec's sensors and shaping, the cascade tuned to the default spec and the C1
rebound feed-forward that keeps the height, sensor noise on) on both
integrators (``SimulationOptions.integrator = "scipy"`` and ``"compiled"``):

* ``simulate(R1, controller, 1.0, hops=H)`` with ``SimulationOptions()``
  defaults (rtol = atol = 1e-10);
* ``run_closed_loop(R1, gains, spec, hops=H)``: the verification's Monte Carlo
  flight (apex kicks, rtol = atol = 1e-8, no time series), which dominates the
  control section of ``mhrtrajopt reproduce``.

It checks that both paths fly the same flight (the largest relative
difference of the apex heights). With ``--before-tree PATH`` (a checkout of
the code before the compiled sampled path) it also times one ``pytest`` run
of the ``--test-files`` with that tree's code and with this tree's, once each.

Writes ``results/benchmarks/sampled.json`` and ``sampled.md``::

    python benchmarks/bench_sampled.py [--hops 10] [--repeats 5] [--before-tree PATH]
                                       [--test-files tests/control/test_flown.py ...] [--out results/benchmarks]
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import platform
import statistics
import subprocess
import sys
import time
import warnings
from pathlib import Path

import numpy as np

from mhrtrajopt import __version__
from mhrtrajopt.io import atomic_write_json, atomic_write_text
from mhrtrajopt.model import R1
from mhrtrajopt.sim import SimulationOptions, compiled, simulate

ROOT = Path(__file__).resolve().parents[1]
HEIGHT = 1.0  # [m]
PATHS = ("scipy", "compiled")


def _setup():
    """The default flown controller's pieces: spec, tuned gains and the C1 feed-forward [N]."""
    from mhrtrajopt.control import CascadeGains, ReboundFeedForward, default_spec, steady_alpha_p, tune_cascade

    spec = default_spec()
    alpha = steady_alpha_p(R1, HEIGHT)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        design = tune_cascade(R1, spec, alpha * R1.weight)
    gains = CascadeGains(design.attitude.gains, design.position.gains)
    return spec, gains, ReboundFeedForward(alpha * R1.weight)


def _flights(spec, gains, ff, hops: int) -> dict:
    """The two flights to time, per path: a callable returning ``(apex heights, what ran)``."""
    from mhrtrajopt.control import SampledCascadePD
    from mhrtrajopt.control.verify import TIGHT_OPTIONS, run_closed_loop

    def simulated(path):
        def fly():
            ctrl = SampledCascadePD(R1, gains, spec.sensors, spec.shaping, ff, seed=1)
            res = simulate(R1, ctrl, HEIGHT, hops=hops, options=SimulationOptions(integrator=path))
            return np.array([h.h_r for h in res.hops], dtype=float), res.inputs["integrator"]
        return fly

    def monte_carlo(path):
        opts = dataclasses.replace(TIGHT_OPTIONS, integrator=path)

        def fly():
            run = run_closed_loop(R1, gains, spec, feedforward=ff, hops=hops, seed=1, options=opts)
            return run.apex_heights, path
        return fly

    return {"simulate": (f"simulate(R1, SampledCascadePD(...), {HEIGHT:g}, hops={hops}), SimulationOptions() "
                         "defaults (rtol = atol = 1e-10), time series stored", simulated),
            "run_closed_loop": (f"run_closed_loop(R1, gains, default_spec(), hops={hops}): apex kicks, sensor "
                                "noise, TIGHT_OPTIONS (rtol = atol = 1e-8, no time series)", monte_carlo)}


def _time(fly_by_path: dict, repeats: int) -> dict:
    """Median wall and CPU seconds per path, the paths alternating (the same load for both)."""
    results = {p: fly_by_path[p]() for p in PATHS}  # warm-up (compilation, caches) and the results
    wall: dict[str, list[float]] = {p: [] for p in PATHS}
    cpu: dict[str, list[float]] = {p: [] for p in PATHS}
    for _ in range(repeats):
        for p in PATHS:
            w0, c0 = time.perf_counter(), time.process_time()
            fly_by_path[p]()
            wall[p].append(time.perf_counter() - w0)
            cpu[p].append(time.process_time() - c0)
    out = {p: {"wall_s": statistics.median(wall[p]), "cpu_s": statistics.median(cpu[p]), "wall_min_s": min(wall[p]),
               "integrator": results[p][1], "hops_completed": int(results[p][0].size)} for p in PATHS}
    a, b = results["scipy"][0], results["compiled"][0]
    out["apex_rel_diff"] = float(np.max(np.abs(b - a) / np.abs(a))) if a.size == b.size and a.size else float("nan")
    out["ratio_wall"] = out["scipy"]["wall_s"] / out["compiled"]["wall_s"]
    out["ratio_cpu"] = out["scipy"]["cpu_s"] / out["compiled"]["cpu_s"]
    return out


def _time_test_files(tree: Path, test_files: list[str]) -> dict:
    """Wall seconds of one ``pytest -q test_files`` with the code and tests of ``tree`` (run there)."""
    env = {**os.environ, "PYTHONPATH": str(tree), "MPLBACKEND": "Agg", "OMP_NUM_THREADS": "1"}
    w0 = time.perf_counter()
    res = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", *test_files], cwd=tree,
                         env=env, capture_output=True, text=True)
    wall = time.perf_counter() - w0
    tail = (res.stdout.strip().splitlines() or [""])[-1]
    return {"wall_s": wall, "returncode": res.returncode, "summary": tail}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--hops", type=int, default=10, help="hops per flight")
    ap.add_argument("--repeats", type=int, default=5, help="timed flights per path")
    ap.add_argument("--before-tree", type=Path, default=None,
                    help="a checkout of the code before the change: time --test-file with it and with this tree")
    ap.add_argument("--test-files", nargs="+", default=["tests/control/test_flown.py"], help="the test files to time")
    ap.add_argument("--out", type=Path, default=ROOT / "results" / "benchmarks")
    args = ap.parse_args(argv)
    if args.hops < 1 or args.repeats < 1:
        print(f"--hops = {args.hops} and --repeats = {args.repeats} must be >= 1", file=sys.stderr)
        return 2
    for name in args.test_files if args.before_tree is not None else ():
        if not ((args.before_tree / name).is_file() and (ROOT / name).is_file()):
            print(f"--test-files: {name} is not in both {args.before_tree} and {ROOT}", file=sys.stderr)
            return 2
    lib = compiled.library(R1.model)
    if isinstance(lib, str):
        print(f"the compiled simulator is not available: {lib}", file=sys.stderr)
        return 1
    machine = {"cpu_count": os.cpu_count(), "cpus_available": len(os.sched_getaffinity(0)),
               "platform": platform.platform(), "python": sys.version.split()[0],
               "load_average_start": os.getloadavg()}
    rows = {}
    try:
        spec, gains, ff = _setup()
        for key, (what, make) in _flights(spec, gains, ff, args.hops).items():
            row = {"what": what, **_time({p: make(p) for p in PATHS}, args.repeats)}
            rows[key] = row
            print(f"{key}: scipy {row['scipy']['wall_s']:.2f} s, compiled {row['compiled']['wall_s']:.3f} s wall "
                  f"(x{row['ratio_wall']:.1f}; CPU x{row['ratio_cpu']:.1f}); apex rel. diff {row['apex_rel_diff']:.1e}",
                  flush=True)
        tests = None
        if args.before_tree is not None:
            tests = {"files": args.test_files,
                     "before": _time_test_files(args.before_tree.resolve(), args.test_files),
                     "after": _time_test_files(ROOT, args.test_files)}
            print(f"{' '.join(args.test_files)}: before {tests['before']['wall_s']:.1f} s, after "
                  f"{tests['after']['wall_s']:.1f} s", flush=True)
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    machine["load_average_end"] = os.getloadavg()
    report = {"version": __version__, "machine": machine, "hops": args.hops, "repeats": args.repeats,
              "height_m": HEIGHT, "rows": rows, "tests": tests,
              "gains": gains.to_dict()}
    args.out.mkdir(parents=True, exist_ok=True)
    atomic_write_json(args.out / "sampled.json", report)
    atomic_write_text(args.out / "sampled.md", _markdown(report))
    same = all(r["apex_rel_diff"] <= 1e-9 and r["scipy"]["hops_completed"] == r["compiled"]["hops_completed"]
               for r in rows.values())
    return 0 if same else 1


def _markdown(rep: dict) -> str:
    m = rep["machine"]
    load0 = ", ".join(f"{v:.2f}" for v in m["load_average_start"])
    load1 = ", ".join(f"{v:.2f}" for v in m["load_average_end"])
    lines = [
        "# Sampled-controller benchmark: a closed-loop multi-hop flight, SciPy vs compiled",
        "",
        f"mhrtrajopt {rep['version']}; os.cpu_count() = {m['cpu_count']} ({m['cpus_available']} available); "
        f"{m['platform']}; Python {m['python']}. Load average at start {load0}, at end {load1} (the machine is "
        "shared with other sessions: wall times are inflated, the CPU times less so).",
        "",
        f"The default flown controller (`SampledCascadePD`: the default spec's 1 kHz sensors with noise, its "
        f"shaping, the cascade tuned to the default spec, the C1 feed-forward that keeps a {rep['height_m']:g} m "
        f"hop of R1), {rep['hops']} hops of R1 from {rep['height_m']:g} m. Medians over {rep['repeats']} flights "
        "per path, the paths alternating; each flight is the whole call (controller, set-up, phase logic).",
        "",
        "| flight | SciPy wall [s] | SciPy CPU [s] | compiled wall [s] | compiled CPU [s] | speed-up (wall) "
        "| speed-up (CPU) | hops | apex rel. difference |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for key, r in rep["rows"].items():
        s, c = r["scipy"], r["compiled"]
        lines.append(f"| `{key}` | {s['wall_s']:.3f} | {s['cpu_s']:.3f} | {c['wall_s']:.3f} | {c['cpu_s']:.3f} "
                     f"| {r['ratio_wall']:.1f} | {r['ratio_cpu']:.1f} | {c['hops_completed']} "
                     f"| {r['apex_rel_diff']:.1e} |")
    lines += [""]
    for key, r in rep["rows"].items():
        lines.append(f"* `{key}`: {r['what']}; paths that ran: {r['scipy']['integrator']}, "
                     f"{r['compiled']['integrator']}.")
    lines += ["",
              "The compiled path runs each phase's sample intervals (1 ms) and the controller's ticks (sensors "
              "with their noise stream, the law, the effort, the actuator queue) in C, with the same operations in "
              "the same order as the controller's Python `sample` that the SciPy path calls between intervals "
              "(mhrtrajopt.sim.compiled_sampled), so the flights are the same (the apex heights agree to the "
              "difference shown); the phase starts, with the hop-level apex loop, stay in Python.",
              ""]
    t = rep.get("tests")
    if t:
        b, a = t["before"], t["after"]
        lines += [f"`pytest -q {' '.join(t['files'])}`, once each: before (the code without the compiled sampled path) "
                  f"{b['wall_s']:.1f} s ({b['summary']}), after {a['wall_s']:.1f} s ({a['summary']}), "
                  f"x{b['wall_s'] / a['wall_s']:.1f} (session fixtures such as the cascade tuning included).", ""]
    return "\n".join(lines)


if __name__ == "__main__":
    raise SystemExit(main())
