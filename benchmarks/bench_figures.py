"""Benchmark of the main job's figures: what each costs beside the solve, and the animation's writer.

On ``problems/r1_periodic_2m.toml``: the solve (build, IPOPT, re-simulation),
the three solution figures (states, ground force, ledger, drawn and saved
as PNG), the prescribed-strategy comparison (steady states and its figure),
and ``hop.gif`` written two ways from the same frames: one draw per frame
handed to Pillow (what ``save_animation`` does) and matplotlib's
``FuncAnimation.save`` with ``PillowWriter`` (what it did before issue 17).
CPU time of this process (``time.process_time``: the machine's other load
does not enter); each figure is the median over ``--repeats`` runs. Writes
``results/benchmarks/figures.json`` and ``figures.md``.

Run: ``python benchmarks/bench_figures.py [--repeats 3]``
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _cpu(fn) -> float:
    t0 = time.process_time()
    fn()
    return time.process_time() - t0


def _funcanimation_gif(solution, path: Path) -> None:
    from matplotlib.animation import FuncAnimation, PillowWriter

    from mhrtrajopt.io import pyplot
    from mhrtrajopt.ocp.plots import animation_figure

    fig, draw, n = animation_figure(solution)
    try:
        FuncAnimation(fig, draw, frames=n, blit=False).save(path, writer=PillowWriter(fps=20), dpi=72)
    finally:
        pyplot().close(fig)


def _one(tmp: Path) -> dict:
    from mhrtrajopt.ocp import HopOptimizer, load_problem
    from mhrtrajopt.ocp.compare import compare_with_strategies
    from mhrtrajopt.ocp.plots import save_animation, save_figures
    from mhrtrajopt.ocp.solve_file import _comparison_outputs

    out: dict = {}
    holder: dict = {}
    out["solve_s"] = _cpu(lambda: holder.update(sol=HopOptimizer(load_problem(ROOT / "problems" /
                                                                             "r1_periodic_2m.toml")).solve()))
    sol = holder["sol"]
    out["figures_s"] = _cpu(lambda: save_figures(sol, tmp, animation=False))
    out["comparison_s"] = _cpu(lambda: _comparison_outputs(compare_with_strategies(sol), tmp))
    out["gif_s"] = _cpu(lambda: save_animation(sol, tmp / "hop.gif"))
    out["gif_funcanimation_s"] = _cpu(lambda: _funcanimation_gif(sol, tmp / "hop_fa.gif"))
    from PIL import Image

    out["gif_frames"] = Image.open(tmp / "hop.gif").n_frames
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--out", type=Path, default=ROOT / "results" / "benchmarks")
    args = parser.parse_args()
    from mhrtrajopt import __version__
    from mhrtrajopt.io import atomic_write_json, atomic_write_text

    runs = []
    for _ in range(args.repeats):
        with tempfile.TemporaryDirectory() as tmp:
            runs.append(_one(Path(tmp)))
    med = {k: statistics.median(r[k] for r in runs) for k in runs[0]}
    job = med["solve_s"] + med["figures_s"] + med["comparison_s"]
    med["main_job_s"] = job
    med["gif_share_if_written_pct"] = 100 * med["gif_s"] / (job + med["gif_s"])
    med["gif_writer_ratio"] = med["gif_funcanimation_s"] / med["gif_s"]
    meta = {"version": __version__, "cores": os.cpu_count(), "machine": platform.machine(),
            "python": platform.python_version(), "repeats": args.repeats, "statistic": "median",
            "clock": "process CPU time"}
    atomic_write_json(args.out / "figures.json", {"meta": meta, "r1_periodic_2m": med})
    lines = [f"# Main-job figures (r1_periodic_2m; median of {args.repeats} runs, CPU time, {os.cpu_count()} cores, "
             f"mhrtrajopt {__version__})", "",
             "| part | CPU [s] |", "|---|---|",
             f"| solve (build, IPOPT, re-simulation) | {med['solve_s']:.2f} |",
             f"| states, ground force, ledger (PNG) | {med['figures_s']:.2f} |",
             f"| comparison with C1/C2/C3 | {med['comparison_s']:.2f} |",
             f"| main job without the animation (the default) | {job:.2f} |",
             f"| hop.gif, one draw per frame ({med['gif_frames']:.0f} frames; only with --animation) | "
             f"{med['gif_s']:.2f} |",
             f"| hop.gif through FuncAnimation.save (the former writer), same frames | "
             f"{med['gif_funcanimation_s']:.2f} |", "",
             f"The former writer takes {med['gif_writer_ratio']:.2f} times as long; written, the GIF would be "
             f"{med['gif_share_if_written_pct']:.0f} % of the main job."]
    atomic_write_text(args.out / "figures.md", "\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
