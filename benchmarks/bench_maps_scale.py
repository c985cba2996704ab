"""Benchmark: the critical-TWR map at scale, on a local process pool and on a dask cluster (not a test).

Runs ``critical_map`` over an N x M grid of total mass (log, 0.05-5 kg) and
body fraction (40-95 %) twice, with the same cases:

* on the sweep engine's local process pool (``workers``),
* on a ``dask.distributed`` LocalCluster with the same number of worker
  processes (one thread each), through ``executor=client``, as a real cluster
  would be used (point a Client at a scheduler instead),

and reports the wall time, cases per second, the CPU seconds of this process
and the cases with each status, and checks that both give the same records
(status and critical ``alpha_r*`` of every case). The 20 x 20 map (the
paper's grid) is timed the same way with a median over ``--repeats``.

Writes ``results/benchmarks/maps_scale.json`` and ``maps_scale.md``::

    python benchmarks/bench_maps_scale.py [--grid 100x100] [--workers 2] [--repeats 3] [--no-dask]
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
from mhrtrajopt.io import atomic_write_json, atomic_write_text
from mhrtrajopt.studies.maps import CRITICAL_FRACTION_RANGE, CRITICAL_MASS_RANGE, critical_map


def _grid(n: int, m: int) -> tuple[list[float], list[float]]:
    masses = [float(f"{v:.12g}") for v in np.geomspace(*CRITICAL_MASS_RANGE, n)]
    fractions = [float(f"{v:.12g}") for v in np.linspace(*CRITICAL_FRACTION_RANGE, m)]
    return masses, fractions


def _run(masses, fractions, **kwargs) -> tuple[float, float, object]:
    t0, c0 = time.perf_counter(), time.process_time()
    result = critical_map("R1", masses, fractions, progress=False, cache_dir=None, **kwargs)
    return time.perf_counter() - t0, time.process_time() - c0, result


def _records(result) -> list[tuple]:
    return [(r.status.value, r.outputs.get("alpha_r")) for r in result.sweep]


def _counts(result) -> dict[str, int]:
    s = result.sweep
    return {"cases": len(s), "ok": s.n_ok, "infeasible": s.n_infeasible, "failed": s.n_failed}


def main(argv: list[str] | None = None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--grid", default="100x100", help="N x M of the large map (default 100x100)")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--repeats", type=int, default=3, help="repeats of the 20 x 20 map (median)")
    ap.add_argument("--no-dask", action="store_true", help="skip the dask runs")
    ap.add_argument("--out", default="results/benchmarks")
    args = ap.parse_args(argv)
    n, m = (int(v) for v in args.grid.lower().split("x"))
    out: dict = {"version": __version__, "python": platform.python_version(), "cores": os.cpu_count(),
                 "workers": args.workers, "grid": [n, m], "runs": {}}

    small = _grid(20, 20)
    times = [_run(*small, workers=args.workers)[0] for _ in range(args.repeats)]
    out["runs"]["20x20 processes"] = {"wall_s": times, "median_s": statistics.median(times)}
    print(f"20x20 on {args.workers} processes: median {statistics.median(times):.2f} s of {times}", flush=True)

    big = _grid(n, m)
    wall, cpu, local = _run(*big, workers=args.workers)
    out["runs"][f"{n}x{m} processes"] = {"wall_s": wall, "cpu_parent_s": cpu, "cases_per_s": n * m / wall,
                                         **_counts(local)}
    print(f"{n}x{m} on {args.workers} processes: {wall:.1f} s ({n * m / wall:.1f} cases/s) {_counts(local)}",
          flush=True)

    if not args.no_dask:
        from dask.distributed import Client, LocalCluster

        with LocalCluster(n_workers=args.workers, threads_per_worker=1, processes=True,
                          dashboard_address=None) as cluster, Client(cluster) as client:
            client.run(lambda: None)  # the workers are up before the clock starts
            times = [_run(*small, executor=client)[0] for _ in range(args.repeats)]
            out["runs"]["20x20 dask"] = {"wall_s": times, "median_s": statistics.median(times)}
            print(f"20x20 on dask ({args.workers} workers): median {statistics.median(times):.2f} s", flush=True)
            wall, cpu, remote = _run(*big, executor=client)
        same = _records(remote) == _records(local)
        out["runs"][f"{n}x{m} dask"] = {"wall_s": wall, "cpu_parent_s": cpu, "cases_per_s": n * m / wall,
                                        "same_records_as_processes": same, **_counts(remote)}
        print(f"{n}x{m} on dask: {wall:.1f} s ({n * m / wall:.1f} cases/s), same records: {same}", flush=True)

    folder = Path(args.out)
    atomic_write_json(folder / "maps_scale.json", out)
    lines = ["# Critical-TWR map at scale: local processes and dask", "",
             f"mhrtrajopt {__version__}, Python {out['python']}, {out['cores']} cores, {args.workers} workers "
             "(one thread each); R1 scaled over total mass 0.05-5 kg (log) x body fraction 40-95 %, C1 at "
             "0.25 m, no cache. The dask runs use a LocalCluster of worker processes through "
             "`critical_map(..., executor=client)`.", "",
             "| run | wall [s] | cases/s | cases | ok | infeasible | failed |", "|---|---|---|---|---|---|---|"]
    for name, r in out["runs"].items():
        if "median_s" in r:
            lines.append(f"| {name} (median of {len(r['wall_s'])}) | {r['median_s']:.2f} | {400 / r['median_s']:.1f} "
                         "| 400 | | | |")
        else:
            lines.append(f"| {name} | {r['wall_s']:.1f} | {r['cases_per_s']:.1f} | {r['cases']} | {r['ok']} | "
                         f"{r['infeasible']} | {r['failed']} |")
    key = f"{n}x{m} dask"
    if key in out["runs"]:
        lines += ["", f"Same records (status and alpha_r* of every case) on dask as on the process pool: "
                      f"{out['runs'][key]['same_records_as_processes']}."]
    atomic_write_text(folder / "maps_scale.md", "\n".join(lines) + "\n")
    return out


if __name__ == "__main__":
    sys.exit(0 if main() else 1)
