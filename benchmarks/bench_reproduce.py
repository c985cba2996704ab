"""Benchmark of the full ``mhrtrajopt reproduce`` (issue 15: <= 60 s on 2 cores): not a test.

Runs the command ``--repeats`` times (default 3) into temporary folders, each in a fresh process, and
records the wall time, the CPU time of every process of the run (read from /proc), and each section's wall time as
the report gives it; medians, with the machine's core count and load average (a shared machine makes
the times upper bounds). Also checks that every run's ``paper_comparison.csv`` is the committed one.
Writes ``results/benchmarks/reproduce.json`` and ``reproduce.md``::

    python benchmarks/bench_reproduce.py [--repeats 3] [--out results/benchmarks]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _session_cpu(sid: int, seen: dict[int, float]) -> None:
    """Record the CPU time [s] of every process of session ``sid`` now (largest value seen per pid)."""
    tick = os.sysconf("SC_CLK_TCK")
    for name in os.listdir("/proc"):
        if not name.isdigit():
            continue
        try:
            fields = Path(f"/proc/{name}/stat").read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[3]) == sid:  # field 6 of stat: the session id
            seen[int(name)] = max(seen.get(int(name), 0.0), (int(fields[11]) + int(fields[12])) / tick)


def _one(out: Path) -> dict:
    """One run. Its CPU time sums every process of its session, read from /proc every 0.1 s: the pool's
    workers are children of a fork server, which the run does not wait for, so the run's own rusage misses
    them (each process's last 0.1 s may be missed here)."""
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    t0 = time.perf_counter()
    proc = subprocess.Popen([sys.executable, "-m", "mhrtrajopt", "reproduce", "--out", str(out)], cwd=ROOT, env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, start_new_session=True)
    seen: dict[int, float] = {}
    while proc.poll() is None:
        _session_cpu(proc.pid, seen)
        time.sleep(0.1)
    wall = time.perf_counter() - t0
    err = proc.stderr.read()
    if proc.returncode != 0:
        raise RuntimeError(f"reproduce exited {proc.returncode}: {err[-2000:]}")
    timings = json.loads((out / "timings.json").read_text())
    same = (out / "paper_comparison.csv").read_text() == (ROOT / "results" / "paper_comparison.csv").read_text()
    return {"wall_s": wall, "cpu_s": sum(seen.values()), "sections_s": timings["sections_s"], "same_comparison": same}


_PROBE = """
import time
from mhrtrajopt.model import R1
from mhrtrajopt.sim.policy import ConstantReboundThrust
from mhrtrajopt.sim.simulator import SimulationOptions, initial_apex, simulate_hop
opts = SimulationOptions(rtol=1e-8, atol=1e-8, store_time_series=False)
apex = initial_apex(R1, 1.0)
for _ in range(100):
    simulate_hop(R1, ConstantReboundThrust(0.65, R1.weight), apex, options=opts)
t = time.perf_counter()
for _ in range(1000):
    simulate_hop(R1, ConstantReboundThrust(0.65, R1.weight), apex, options=opts)
print((time.perf_counter() - t) / 1000)
"""


def _probe() -> float:
    """The machine's speed now: one R1 C1 hop at the maps' options [s] (median of 1000, one process)."""
    out = subprocess.run([sys.executable, "-c", _PROBE], cwd=ROOT, capture_output=True, text=True, check=True,
                         env={**os.environ, "OMP_NUM_THREADS": "1"})
    return float(out.stdout.split()[-1])


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--out", type=Path, default=ROOT / "results" / "benchmarks")
    args = ap.parse_args(argv)
    if args.repeats < 1:
        print(f"--repeats: {args.repeats} is not allowed: give 1 or more", file=sys.stderr)
        return 2
    load_before = os.getloadavg()
    probe_before = _probe()
    runs = []
    for i in range(args.repeats):
        with tempfile.TemporaryDirectory(prefix="mhr-reproduce-") as tmp:
            runs.append(_one(Path(tmp) / "out"))
        print(f"run {i + 1}: {runs[-1]['wall_s']:.1f} s wall, {runs[-1]['cpu_s']:.1f} s CPU", flush=True)
    load_after = os.getloadavg()
    probe_after = _probe()
    med = {k: statistics.median(r[k] for r in runs) for k in ("wall_s", "cpu_s")}
    sections = {name: statistics.median(r["sections_s"][name] for r in runs) for name in runs[0]["sections_s"]}
    data = {"what": "mhrtrajopt reproduce (full run, 2 workers)", "repeats": args.repeats,
            "cpu_count": os.cpu_count(), "load_before": load_before, "load_after": load_after,
            "probe_hop_s": [probe_before, probe_after],
            "python": platform.python_version(), "median": med, "sections_median_s": sections, "runs": runs,
            "target_s": 60.0, "met": med["wall_s"] <= 60.0,
            "same_comparison": all(r["same_comparison"] for r in runs)}
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "reproduce.json").write_text(json.dumps(data, indent=2) + "\n")
    walls = ", ".join(f"{r['wall_s']:.1f}" for r in runs)
    lines = [f"# `mhrtrajopt reproduce` (median of {args.repeats} runs, {os.cpu_count()} cores)", "",
             f"Load average (1, 5, 15 min) before: {', '.join(f'{v:.2f}' for v in load_before)}; after: "
             f"{', '.join(f'{v:.2f}' for v in load_after)}. A load above the core count means a shared, busy "
             "machine: the times are then upper bounds. Machine speed probe (one R1 C1 hop at the maps' options, "
             f"mean of 1000 in one process): {1e3 * probe_before:.2f} ms before, {1e3 * probe_after:.2f} ms after "
             "(1.5 ms on a quiet machine).", "",
             f"- wall time: **{med['wall_s']:.1f} s** median ({walls}); issue 15 asks for <= 60 s: "
             f"**{'met' if data['met'] else 'missed'}**",
             f"- CPU time of the run and its workers: {med['cpu_s']:.1f} s median "
             f"({med['cpu_s'] / med['wall_s']:.0%} of one core on average)",
             f"- `paper_comparison.csv` identical to the committed one in every run: "
             f"{'yes' if data['same_comparison'] else 'NO'}", "",
             "| section | median wall time [s] |", "|---|---|"]
    lines += [f"| {name} | {t:.1f} |" for name, t in sections.items()]
    lines += ["", "With 2 workers the sections share one process pool and one more process solves the shipped "
              "problems (ocp) from the start and the leave-one-out refits (validation) from the end of the "
              "calibration, so those two sections' times are what was left to wait for.", "",
              "Run: `python benchmarks/bench_reproduce.py`."]
    (args.out / "reproduce.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
