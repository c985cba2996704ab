"""Solve a problem file end to end and write everything (what ``mhrtrajopt solve`` runs)."""

from __future__ import annotations

from pathlib import Path
from typing import Sequence

from mhrtrajopt.io import atomic_savefig, atomic_write_json, atomic_write_text, csv_text, pyplot
from mhrtrajopt.ocp.problem import load_problem
from mhrtrajopt.ocp.solve import HopOptimizer, OCPFailure

__all__ = ["solve_problem_file", "print_summary"]


def print_summary(sol) -> None:
    """Print a solution's solver status, metrics and re-simulation errors (what ``mhrtrajopt solve`` shows)."""
    m, s, v = sol.metrics, sol.solver_stats, sol.verification or {}
    print(f"problem {sol.problem.name}: {s['return_status']} in {s['iterations']} iterations "
          f"({1000 * s['t_wall_ipopt']:.0f} ms in IPOPT, build {s['build_time'] + s['solver_build_time']:.2f} s)")
    print(f"  TWR_cyc = {100 * m['twr_cyc']:.3f} %, alpha_r* = {', '.join(f'{100 * a:.2f}' for a in m['alpha_r'])} %, "
          f"impulse = {m['impulse']:.4f} N s, electrical energy = {m['electrical_energy']:.3f} J, "
          f"hop time = {m['time']:.4f} s")
    if v:
        print(f"  re-simulated: apex height error {1000 * v['max_apex_height_error']:.3f} mm, phase time error "
              f"{1000 * v['max_phase_time_error']:.3f} ms, dense-grid violation {v['max_dense_violation']:.2e}, "
              f"ledger closure (optimum) {v['max_ledger_residual_optimal']:.2e} J")


def _comparison_outputs(cmp: dict, out: Path) -> None:
    plt = pyplot()

    atomic_write_json(out / "comparison.json", cmp)
    if not cmp["rows"]:
        return
    keys = ["criterion", "alpha_p", "on_time", "alpha_r", "twr_cyc", "electrical_energy", "impulse", "status",
            "reason"]
    atomic_write_text(out / "comparison.csv", csv_text(keys, ([r[k] for k in keys] for r in cmp["rows"])))
    fig, ax = plt.subplots(figsize=(7, 4))
    ok = [r for r in cmp["rows"] if r["status"] == "ok"]
    labels = [f"{r['criterion']}\n{100 * r['alpha_p']:.0f}%" for r in ok] + ["optimal"]
    vals = [100 * r["twr_cyc"] for r in ok] + [100 * cmp["optimal"]["twr_cyc"]]
    ax.bar(labels, vals, color=["0.6"] * len(ok) + ["tab:red"])
    ax.set_ylabel("TWR_cyc [%]")
    ax.set_title(f"h = {cmp['height']:g} m, alpha_max = {100 * cmp['alpha_max']:.0f} %")
    fig.tight_layout()
    atomic_savefig(fig, out / "comparison.png", dpi=110)


def solve_problem_file(path: str | Path, *, out: str | Path | None = None, animation: bool = True,
                       compare: bool = True, save_failed: bool = False,
                       heights: Sequence[float] | None = None) -> int:
    """Load, solve, verify, compare and save; returns a process exit code (0 solved, 1 failed)."""
    problem = load_problem(path)
    if heights is not None:
        for h in heights:
            if not h > 0:
                raise ValueError(f"--heights: {h!r} is not allowed: heights are > 0 [m]")
    out = Path(out) if out is not None else Path("out") / problem.name
    opt = HopOptimizer(problem)
    try:
        sol = opt.solve()
    except OCPFailure as err:
        print(f"solve failed: {err}")
        if save_failed and err.result is not None:
            err.result.with_failure(str(err)).save(out, figures=False)
            print(f"wrote {out / 'solution.json'} (marked failed)")
        return 1
    print_summary(sol)
    paths = sol.save(out, animation=animation)
    if compare:
        from mhrtrajopt.ocp.compare import compare_with_strategies

        cmp = compare_with_strategies(sol)
        _comparison_outputs(cmp, out)
        if cmp.get("best"):
            b = cmp["best"]
            print(f"  best prescribed strategy: {b['criterion']} at alpha_p = {100 * b['alpha_p']:.1f} %: "
                  f"TWR_cyc = {100 * b['twr_cyc']:.3f} % (the optimum saves {cmp['saving_vs_best_pct']:.2f} %)")
    if heights:
        from mhrtrajopt.ocp.continuation import efficiency_curve

        curve = efficiency_curve(problem, heights, optimizer=opt)
        curve.save(out)
        for r in curve.rows:
            print(f"  h = {r['height']:g} m: {r['status']} TWR_cyc = {100 * r['twr_cyc']:.3f} %")
    print(f"wrote {len(paths)} files to {out}")
    return 0
