"""Solve a problem file end to end and write everything (what ``mhrtrajopt solve`` runs)."""

from __future__ import annotations

import dataclasses

import math
from pathlib import Path
from typing import Iterable, Sequence

from mhrtrajopt.errors import OCPFailure
from mhrtrajopt.display import with_units
from mhrtrajopt.io import OutputFolder, atomic_savefig, atomic_write_json, atomic_write_text, csv_text, pyplot
from mhrtrajopt.ocp.compare import METRICS, ROW_COLUMNS, StrategyComparison, metric_label
from mhrtrajopt.ocp.problem import load_problem
from mhrtrajopt.ocp.solve import HopOptimizer
from mhrtrajopt.ocp.verify import CHECKS
from mhrtrajopt.plotting import finish, styled

__all__ = ["solve_problem_file", "print_summary", "plot_comparison", "comparison_csv", "COMPARISON_NAMES"]

#: The files of the prescribed-strategy comparison.
COMPARISON_NAMES = ("comparison.json", "comparison.csv", "comparison.png")
#: Files ``solve`` writes under fixed names; a folder written before output manifests existed may hold
#: them from an older run, so they are removed with the previous run's files before a new solve.
_FIXED_NAMES = ("solution.json", "drop.csv", "stance.csv", "rebound.csv", "states.png", "ground_force.png",
                "ledger.png", "hop.gif", *COMPARISON_NAMES, "efficiency.csv", "efficiency.json", "efficiency.png")


def _metric(key: str, value: float) -> str:
    _, _, scale, unit = METRICS[key]
    return f"{scale * value:.4g} {unit}"


def _check_text(check) -> str:
    _, _, scale, unit = CHECKS[check.name]
    mark = "ok" if check.passed else "FAILED"
    if check.name == "completed":
        return f"{mark:6s} hops re-simulated to their apex: {check.value:.0f} of {check.tolerance:.0f}"
    value = "not measured" if math.isnan(check.value) else f"{scale * check.value:.3g} {unit}"
    return f"{mark:6s} {check.what}: {value} (tolerance {scale * check.tolerance:.3g} {unit})"


def print_summary(sol) -> None:
    """The solve, its metrics and every verification check, on a few lines.

    Parameters
    ----------
    sol : OCPSolution
        The solved problem (printed to stdout).
    """
    m, s, v = sol.metrics, sol.solver_stats, sol.verification
    print(f"problem {sol.problem.name}: {s['return_status']} in {s['iterations']} iterations "
          f"({1000 * s['t_wall_ipopt']:.0f} ms in IPOPT, build {s['build_time'] + s['solver_build_time']:.2f} s)")
    print(f"  TWR_cyc = {100 * m['twr_cyc']:.3f} %, alpha_r* = {', '.join(f'{100 * a:.2f}' for a in m['alpha_r'])} %, "
          f"impulse = {m['impulse']:.4f} N s, electrical energy = {m['electrical_energy']:.3f} J, "
          f"hop time = {m['time']:.4f} s")
    if v is not None:
        print(f"  re-simulated: {'every check passed' if v.passed else 'verification FAILED'}")
        for c in v.checks:
            print(f"    {_check_text(c)}")
    print(f"  status: {sol.status}")


_METRIC_ROLE = {True: "optimised metric", False: "the paper's metric, beside it"}


@styled
def plot_comparison(cmp: StrategyComparison):
    """Bars of the strategies and the optimum: the optimised metric first, TWR_cyc beside it (figure).

    Each strategy bar is labelled with its criterion and commanded rebound
    thrust-to-weight ``alpha_p``; strategies that cannot hold the height are
    listed in the caption.

    Parameters
    ----------
    cmp : StrategyComparison
        As :func:`~mhrtrajopt.ocp.compare.compare_with_strategies` returns it (with rows).

    Returns
    -------
    matplotlib.figure.Figure
    """
    plt = pyplot()

    objective = cmp.objective
    metrics = [objective] + (["twr_cyc"] if objective != "twr_cyc" else [])
    ok = cmp.ok_rows
    width = max(5.5, 0.85 * (len(ok) + 1) + 1.6)
    fig, axes = plt.subplots(1, len(metrics), figsize=(width * len(metrics) + 0.4, 4.8), squeeze=False)
    labels = [f"{r.criterion}\nalpha_p =\n{100 * r.alpha_p:.0f} %" for r in ok] + ["optimal\nschedule"]
    for ax, key in zip(axes[0], metrics):
        scale = METRICS[key][2]
        vals = [scale * r.metric(key) for r in ok] + [scale * cmp.optimal.metric(key)]
        ax.bar(range(len(vals)), vals, color=["0.6"] * len(ok) + ["tab:red"])
        ax.set_xticks(range(len(vals)), labels, fontsize=7.5)
        for x, v in enumerate(vals):
            ax.text(x, v, f"{v:.4g}", ha="center", va="bottom", fontsize=7.5)
        ax.margins(y=0.12)
        ax.set_ylabel(metric_label(key) + (" (optimised)" if key == objective else ""))
        ax.set_title(f"{METRICS[key][0]}: {_METRIC_ROLE[key == objective]}")
    failed = [r for r in cmp.rows if not r.ok]
    caption = ("Grey: the paper's prescribed strategies at the same hop height and thrust limit, each in its "
               "steady state: from liftoff the rotors give alpha_p m_T g (alpha_p: the commanded thrust-to-weight "
               "ratio while they are on) until the apex (C1), until the rising speed falls to 1 m/s (C2) or for a "
               "timed burst (C3). "
               "Red: the optimiser's schedule.")
    if failed:
        caption += " Not shown (no steady hop): " + "; ".join(
            f"{r.criterion} at alpha_p = {100 * r.alpha_p:.0f} %" if r.alpha_p is not None
            else r.criterion for r in failed) + "."
    title = (f"Optimum against the prescribed strategies\nh = {cmp.height:g} m, alpha_max = "
             f"{100 * cmp.alpha_max:.0f} %, objective {METRICS[objective][0]}")
    return finish(fig, title=title, caption=caption)


def comparison_csv(cmp: StrategyComparison) -> str:
    """``comparison.csv``: one row per strategy, the columns of :data:`~mhrtrajopt.ocp.compare.ROW_COLUMNS`
    with their units in the header (``alpha_p [-]``, ``on_time [s]``, ``electrical_energy [J]``, ...).

    Parameters
    ----------
    cmp : StrategyComparison
        The comparison.

    Returns
    -------
    str
        The CSV text.
    """
    return csv_text(with_units(ROW_COLUMNS), ([getattr(r, k) for k in ROW_COLUMNS] for r in cmp.rows))


def _comparison_outputs(cmp: StrategyComparison, out: Path) -> list[Path]:
    """comparison.json, .csv and .png (see :func:`plot_comparison`); returns the files written."""
    written = [atomic_write_json(out / "comparison.json", cmp.to_dict())]
    if not cmp.rows:
        return written
    written.append(atomic_write_text(out / "comparison.csv", comparison_csv(cmp)))
    written.append(atomic_savefig(plot_comparison(cmp), out / "comparison.png", dpi=110))
    return written


def _saving(pct: float) -> str:
    return f"saves {pct:.2f} %" if pct >= 0 else f"needs {-pct:.2f} % more"


def _print_comparison(cmp: StrategyComparison) -> None:
    objective = cmp.objective
    b = cmp.best
    if b is None:
        return
    opt = cmp.optimal
    label = METRICS[objective][0]
    print(f"  best prescribed strategy ({label}): {b.criterion} at alpha_p = {100 * b.alpha_p:.1f} %: "
          f"{label} = {_metric(objective, b.metric(objective))} (the optimum, "
          f"{_metric(objective, opt.metric(objective))}, {_saving(cmp.saving_vs_best_pct)})")
    if objective != "twr_cyc":
        t = cmp.best_twr_cyc
        print(f"  beside it, TWR_cyc: best prescribed {t.criterion} at alpha_p = {100 * t.alpha_p:.1f} %: "
              f"{100 * t.twr_cyc:.3f} % (the optimum, {100 * opt.twr_cyc:.3f} %, "
              f"{_saving(cmp.twr_cyc_saving_vs_best_pct)})")


class _Written:
    """The files of this run: listed in the folder's manifest before they are written, counted after."""

    def __init__(self, folder: OutputFolder) -> None:
        self.folder = folder
        self.paths: list[Path] = []

    def expect(self, names: Iterable[str]) -> None:
        self.folder.record(*[self.folder.path / n for n in names])

    def add(self, paths: Iterable[Path]) -> None:
        for p in paths:
            if Path(p) not in self.paths:
                self.paths.append(Path(p))


def solve_problem_file(path: str | Path, *, out: str | Path | None = None, animation: bool = False,
                       compare: bool = True, save_failed: bool = False,
                       heights: Sequence[float] | None = None, verbose: bool = False) -> int:
    """Load, solve, verify, compare and save; returns a process exit code.

    Every input (the problem file, ``heights``, the output folder's
    writability) is checked before the solve. The output folder is then
    claimed (:class:`mhrtrajopt.io.OutputFolder`): the previous run's files
    go, so the folder only ever shows this run's results. Exit codes: 0 the
    optimum solved and passed every verification check (and so did every
    height of ``heights``); 1 the solve failed (``solution.json`` marked
    ``failed`` only with ``save_failed``), the optimum failed verification
    (``solution.json`` with status ``verification_failed`` and every check,
    the CSVs and figures are written; no comparison, no curve) or a height of
    the curve did not solve and verify.

    Parameters
    ----------
    path : str or Path
        The problem file.
    out : str or Path, optional
        The output folder (default ``out/<problem name>``).
    animation : bool, optional
        Also write the animation of the optimum.
    compare : bool, optional
        Also compare the optimum with the prescribed strategies (``comparison.*``).
    save_failed : bool, optional
        Write ``solution.json`` (marked ``failed``) when the solve fails.
    heights : sequence of float, optional
        Also solve the efficiency curve over these heights [m] (``efficiency.*``).
    verbose : bool, optional
        Print IPOPT's iteration lines (print level at least 5).

    Returns
    -------
    int
        0 or 1, as above.

    Raises
    ------
    InvalidInput
        A bad problem file or ``heights``, or an output folder that cannot be
        written (before any work).
    """
    from mhrtrajopt.ocp.continuation import OUTPUT_NAMES, check_heights

    problem = load_problem(path)
    if verbose:  # IPOPT's own iteration lines (print_level 5) on stdout
        problem = problem.with_values(solver=dataclasses.replace(problem.solver, print_level=max(5, problem.solver.print_level)))
    if heights is not None:
        heights = check_heights(heights, problem, "--heights")
    out = Path(out) if out is not None else Path("out") / problem.name
    folder = OutputFolder(out)  # checks, before any work, that the folder can be written
    folder.claim()
    for name in _FIXED_NAMES:
        (out / name).unlink(missing_ok=True)
    written = _Written(folder)
    opt = HopOptimizer(problem)
    try:
        sol = opt.solve(raise_on_failure=False)
    except OCPFailure as err:  # no initial guess: nothing was solved
        print(f"solve failed: {err}")
        return 1
    if sol.status == "failed":
        print(f"solve failed: {sol.failure}")
        if save_failed:
            written.expect(sol.output_names(figures=False))
            written.add(sol.save(out, figures=False).values())
            print(f"wrote {len(written.paths)} files to {out} (solution.json marked failed)")
        return 1
    print_summary(sol)
    written.expect(sol.output_names(animation=animation))
    written.add(sol.save(out, animation=animation).values())
    if sol.status == "verification_failed":
        print(f"verification failed: {sol.failure}")
        print(f"wrote {len(written.paths)} files to {out} (solution.json has status verification_failed and "
              "every check; no comparison or curve for an optimum that does not re-verify)")
        return 1
    code = 0
    if compare:
        from mhrtrajopt.ocp.compare import compare_with_strategies

        cmp = compare_with_strategies(sol)
        written.expect(COMPARISON_NAMES)
        written.add(_comparison_outputs(cmp, out))
        _print_comparison(cmp)
    if heights:
        from mhrtrajopt.ocp.continuation import efficiency_curve

        curve = efficiency_curve(problem, heights, optimizer=opt)
        written.expect(OUTPUT_NAMES)
        written.add(curve.save(out).values())
        objective = problem.objective.value
        for r in curve.rows:
            if r["status"] == "failed":
                print(f"  h = {r['height']:g} m: failed: {r['reason']}")
                continue
            apex = r["apex_height_error"]
            line = (f"  h = {r['height']:g} m: {r['status']}, {METRICS[objective][0]} = {_metric(objective, r['objective'])}"
                    + (f", TWR_cyc = {100 * r['twr_cyc']:.3f} %" if objective != "twr_cyc" else "")
                    + (f", apex height error {1000 * apex:.3g} mm" if math.isfinite(apex) else ""))
            print(line + (f": {r['reason']}" if r["status"] != "solved" else ""))
        if not curve.all_solved:
            bad = [f"{r['height']:g} m ({r['status']})" for r in curve.rows if r["status"] != "solved"]
            print(f"efficiency curve: {len(bad)} of {len(curve.rows)} heights did not solve and verify: "
                  f"{', '.join(bad)}")
            code = 1
    print(f"wrote {len(written.paths)} files to {out}")
    return code
