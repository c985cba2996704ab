"""Files of a reproduce run: ``REPORT.md``, ``paper_comparison.csv``, ``reproduce.json``, ``timings.json``.

Everything but ``timings.json`` and the report's last section ("Run time")
depends only on the inputs, so two runs with the same inputs write the same
bytes there.
"""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import Any

from mhrtrajopt.io import atomic_write_json, atomic_write_text, csv_text

__all__ = ["write_outputs", "report_markdown", "table_rows", "RUN_TIME_HEADING", "TIME_LIMIT_S"]

#: Heading of the report's only run-dependent section.
RUN_TIME_HEADING = "## Run time"
#: The time the full run must stay under on the reference 2-core machine [s].
TIME_LIMIT_S = 900.0

_ROBOT_FIELDS = ("m_body", "m_leg", "k_spring", "r_prestretch", "b_stance", "k_drag", "tau_motor",
                 "thrust_max_per_motor", "r_max", "mu_friction")


def _num(v: float) -> str:
    if v == 0:
        return "0"
    if 1e3 <= abs(v) < 1e6:
        return f"{v:.1f}"
    return f"{v:.4g}" if 1e-3 <= abs(v) < 1e3 else f"{v:.3e}"


def _fmt(value: Any, unit: str) -> str:
    if value is None:
        return "-"
    if isinstance(value, str):
        return value
    if not math.isfinite(float(value)):
        return "-"
    suffix = {"-": "", "x": "x", "g": " g", "pp": " pp"}.get(unit, f" {unit}")
    return _num(float(value)) + suffix


def _cell(text: Any) -> str:
    return str(text).replace("|", "\\|").replace("\n", " ")


def table_rows(result) -> list[list[Any]]:
    """The comparison table as CSV rows (header first).

    Parameters
    ----------
    result : ReproduceResult
        The reproduce run.

    Returns
    -------
    list of list
        The header row, then one row per table row.
    """
    header = ["key", "where", "quantity", "paper_printed", "paper_value", "unit", "toolbox_value", "difference",
              "tolerance", "status", "sample", "held_out_value", "held_out_difference", "held_out_status", "model",
              "why"]
    rows = [header]

    def num(v):
        return None if v is None else (v if isinstance(v, str) else float(f"{v:.6g}"))

    for r in result.rows:
        pv = r.paper
        rows.append([pv.key, pv.where, pv.quantity, pv.printed, pv.display, pv.unit, num(r.toolbox_display()),
                     num(r.difference), pv.tolerance, r.status.value, r.sample, num(r.held_out_display()),
                     num(r.held_out_difference), None if r.held_out_status is None else r.held_out_status.value,
                     r.model, r.why])
    return rows


def _summary_lines(result) -> list[str]:
    c = result.counts()
    n = len(result.rows)
    n_exp = sum(1 for r in result.rows if r.paper.key.startswith("exp.") and "-" in r.paper.key.split(".")[1])
    lines = [
        f"- {n} published numbers and claims: {n - n_exp} from the text (Fig. 2a, 2b, 3, 5, 7 and the design "
        f"section) and {n_exp} from the experiment table (Table II: delta_rd, alpha_r*, TWR_cyc of 11 rows).",
        f"- **{c['match']} match** (within the tolerance: half the last printed digit, the allowance stated for the "
        f"paper's 'about' values, 2 sd for the experiment rows), **{c['close']} close** (within 10 % of the "
        f"paper's value), **{c['differs']} differ**, {c['n/a']} not available in the toolbox's model, "
        f"{c['not run']} not run.",
    ]
    from mhrtrajopt.paper.state import FITTED

    fitted = [r for r in result.rows if r.sample == FITTED]
    held = [r for r in result.rows if r.sample != FITTED]

    def tally(rows) -> str:
        t = {s: sum(1 for r in rows if r.status.value == s) for s in ("match", "close", "differs", "n/a", "not run")}
        return f"{t['match']} match, {t['close']} close, {t['differs']} differ" + \
            (f", {t['n/a']} n/a" if t["n/a"] else "") + (f", {t['not run']} not run" if t["not run"] else "")

    n_fit_exp = sum(1 for r in fitted if r.paper.key.startswith("exp.") and "-" in r.paper.key.split(".")[1])
    cv = [r for r in fitted if r.held_out_status is not None]
    cvt = {s: sum(1 for r in cv if r.held_out_status.value == s) for s in ("match", "close", "differs", "n/a")}
    lines += [
        f"- **Fitted or held out.** {len(fitted)} rows are **fitted** (in-sample: the value is a residual of the "
        f"calibration, or a difference of two: {n_fit_exp} experiment numbers, {len(fitted) - n_fit_exp} from the "
        f"passive band and the C1 - C3 differences): {tally(fitted)}. "
        f"{len(held)} rows are **held out** (no fit saw them): {tally(held)}. Held out includes the rows computed on "
        "the defaults, whose b_stance = 3 N s/m was itself chosen to fit the paper's passive band "
        "(`DEFAULT_PROVENANCE`): they are independent of the experiment table, not of that band.",
        (f"- **Cross-validated.** With each experiment row left out of the fit that predicts it (validation section), "
         f"{len(cv)} fitted numbers become: {cvt['match']} match, {cvt['close']} close, {cvt['differs']} differ "
         "(column 'held out (LOO)')." if cv else
         "- **Cross-validated:** not in this run (no converged calibration or no validation section)."),
    ]
    failed = [s for s in result.sections if s.status != "ok"]
    lines.append("- Sections: " + (f"all {len(result.sections)} ok." if not failed else
                                   "; ".join(f"{s.name} {s.status}" + (f" ({s.error})" if s.error else "")
                                             for s in failed) + "."))
    if result.settings.quick:
        lines.append("- **Quick run** (tiny grids, one robot): most values are not computed or coarse; the "
                     "committed report comes from the full run.")
    return lines


def _table_lines(result) -> list[str]:
    lines = ["| where | quantity | paper | toolbox | difference | status | sample | held out (LOO) | model / source "
             "| why they differ |", "|---|---|---|---|---|---|---|---|---|---|"]
    last = None
    for r in result.rows:
        pv = r.paper
        where = pv.where if pv.where != last else ""
        last = pv.where
        diff = "" if r.difference is None else f"{r.difference:+.3g}"
        ho = "" if r.held_out_status is None else (
            f"{_fmt(r.held_out_display(), pv.unit)} ({'' if r.held_out_difference is None else f'{r.held_out_difference:+.3g}, '}"
            f"{r.held_out_status.value})")
        lines.append("| " + " | ".join(_cell(x) for x in (
            where, pv.quantity, pv.printed, _fmt(r.toolbox_display(), pv.unit), diff, r.status.value, r.sample, ho,
            r.model, r.why)) + " |")
    return lines


def _inputs_lines(result) -> list[str]:
    inp = result.inputs
    v = inp["versions"]
    lines = ["Versions: " + ", ".join(f"{k} {val}" for k, val in v.items()) + ".", ""]
    robots = inp.get("robots") or {}
    if robots:
        names = list(robots)
        lines += ["Robots (SI; all other fields as the presets R1/R2 of `mhrtrajopt.model`):", "",
                  "| field | " + " | ".join(names) + " |", "|---|" + "---|" * len(names)]
        for f in _ROBOT_FIELDS:
            lines.append(f"| `{f}` | " + " | ".join(_num(float(robots[n][f])) for n in names) + " |")
        lines.append("")
    s = inp["settings"]
    lines += [
        "Grids of this run (`mhrtrajopt.paper.settings." + ("quick_settings" if s["quick"] else "full_settings")
        + "`):", "",
        f"- design: robots {', '.join(s['design_robots'])}; passive drops from "
        f"{', '.join(f'{h:g}' for h in sorted(set(s['design_hop_heights']) | {4.0, 30.7}))} m",
        "- simulations: passive drops " + "; ".join(f"{k} at {', '.join(f'{h:g}' for h in v)} m"
                                                   for k, v in s["passive_heights"].items()),
        f"- calibration: {', '.join(s['calibration_robots'])}, at most {s['calibration_max_nfev']} least-squares "
        "evaluations each",
        f"- Fig. 2a: {', '.join(s['eq_robots'])} with ideal motors at alpha_r* = "
        f"{', '.join(f'{100 * a:g}' for a in s['eq_alpha_r'])} % (the `map equilibrium` command's default is 50 "
        "points from 50 to 99 %)",
        f"- Fig. 2b: {len(s['crit_masses'])} total masses x {len(s['crit_fractions'])} body fractions (default 20 x "
        "20), ideal motors",
        f"- Fig. 3: heights {', '.join(f'{h:g}' for h in s['fig3_heights'])} m, alpha_p "
        f"{', '.join(a if isinstance(a, str) else format(100 * a, 'g') for a in s['fig3_alpha_p'])} % (the paper's "
        f"grid); its Fig. 7 side run on {len(s['fig3_map_alpha_p'])} alpha_p x {len(s['fig3_map_heights'])} heights",
        f"- Fig. 7: C1/C2 map over {len(s['fig7_map_alpha_p'])} alpha_p x {len(s['fig7_map_heights'])} drop heights "
        "(the `compare` command's default: 0-95 % in 5 % steps x 8 heights 0.5-4 m); steady curves at "
        f"{', '.join(f'{h:g}' for h in s['fig7_curve_heights'])} m",
        f"- Fig. 5: {len(s['impact_angles_deg'])} touchdown angles x {len(s['impact_speeds'])} speeds (default 16 x 15: "
        "0-15 deg, 1-8 m/s)",
        f"- frontier: heights {', '.join(f'{h:g}' for h in s['frontier_heights'])} m x alpha_max "
        f"{', '.join(f'{100 * a:g}' for a in s['frontier_alphas'])} %"
        + (", with the best prescribed strategy" if s["frontier_compare"] else ", optimum only")
        + " (`frontier_map` default: 7 heights 0.5-8 m x 5 limits 100-400 %)",
        f"- savings: calibrated {', '.join(s['savings_robots'])} at {', '.join(f'{h:g}' for h in s['savings_heights'])} m, "
        "their own thrust limit",
        f"- climb: {', '.join(str(n) for n in s['climb_hops'])} hops from 1 m to 4 m; C3 at "
        f"{', '.join(f'{100 * a:g}' for a in s['climb_c3_alpha_p'])}{' and ' if s['climb_c3_alpha_p'] else ''}"
        "alpha_max %",
        f"- optimiser: {', '.join(s['ocp_problems'])}" + (" with the strategy comparison" if s["ocp_compare"] else ""),
        f"- control: default specification, Monte Carlo hops "
        f"{'of the spec (50)' if s['tune_hops'] is None else s['tune_hops']}",
        f"- validation: leave-one-out refits of at most {s['loo_max_nfev']} evaluations; sensitivity "
        + ("+10 % one at a time" if s["sensitivity"] else "not computed"),
        f"- workers: {s['workers']}",
    ]
    return lines


def report_markdown(result) -> str:
    """The text of ``REPORT.md``.

    Parameters
    ----------
    result : ReproduceResult
        The reproduce run.

    Returns
    -------
    str
        The Markdown text.
    """
    cmd = "mhrtrajopt reproduce --out " + result.out.as_posix() + (" --quick" if result.settings.quick else "")
    lines = [
        "# Reproducing the MultiMo-MHR paper with mhrtrajopt", "",
        f"Written by `{cmd}` (mhrtrajopt {result.inputs['versions']['mhrtrajopt']}). Every number below comes "
        "from the toolbox's own library functions (the ones its commands call): the simulator, the steady-state "
        "finder, the calibration, the maps, the optimiser, the control design and the design formulas. The "
        "paper's values are copied from its text (`mhrtrajopt/paper/values.py`) and experiment table "
        "(`mhrtrajopt/data/paper_experiments.csv`). Robots: the presets R1/R2 with the model contract's defaults; "
        "'ideal motors' sets the motor lag to 0 as in the paper's model; 'calibrated' are the robots fitted to the "
        "experiment table in the calibration section.", "",
        "## Summary", "", *_summary_lines(result), "",
        "## Published numbers against the toolbox", "",
        "Difference = toolbox - paper, in the unit shown (pp: percentage points). The why-line is shown where "
        "the values differ, and wherever a default parameter conflicts with the paper's own numbers. Sample: "
        "'fitted' rows are residuals of the calibration (in-sample, so a match there is no test of the model); "
        "their 'held out (LOO)' column is the prediction of the calibration refitted without that experiment row "
        "(validation section). 'Held out' rows were not seen by any fit.", "", *_table_lines(result), "",
        "## Sections", "",
    ]
    for s in result.sections:
        lines += [f"### {s.title}", "", f"Status: {s.status}" + (f" ({s.error})" if s.error else "")
                  + f"; {len(s.files)} files.", ""]
        lines += list(s.lines)
        if s.figures:
            lines += ["", "Figures: " + ", ".join(f"[{f.removeprefix('reproduce/')}]({f})" for f in s.figures)]
        lines.append("")
    lines += ["## Inputs", "", *_inputs_lines(result), ""]
    lines += [RUN_TIME_HEADING, "", "| section | wall time [s] |", "|---|---|"]
    for s in result.sections:
        lines.append(f"| {s.name} | {s.wall_time:.1f} |")
    lines += [f"| **total** | **{result.total_time:.1f}** |", "",
              f"Total {result.total_time:.0f} s ({result.total_time / 60:.1f} min) on {os.cpu_count()} CPUs with "
              f"{result.settings.workers} workers; the full run must stay under {TIME_LIMIT_S:.0f} s. The JSON "
              "files the analyses write themselves (`compare.json`, the map and calibration JSON, "
              "`control_design.json`) also carry their wall times; every other number is the same on every run."
              + (" With more than one worker the sections share one process pool, and one more process solves "
                 "the shipped problems (ocp) from the start of the run and the leave-one-out refits (validation) "
                 "from the end of the calibration, while the sections in between run: those two sections' times "
                 "are what was left to wait for and assemble." if result.settings.workers > 1 else ""),
              ""]
    return "\n".join(lines)


def write_outputs(result) -> dict[str, Path]:
    """Write ``REPORT.md``, ``paper_comparison.csv``, ``reproduce.json`` and ``timings.json`` into ``result.out``.

    Parameters
    ----------
    result : ReproduceResult
        The reproduce run.

    Returns
    -------
    dict of str to Path
        The files written: ``csv``, ``json``, ``timings`` and ``report``.
    """
    from mhrtrajopt import __version__

    out = result.out
    rows = table_rows(result)
    table = [dict(zip(rows[0], r)) for r in rows[1:]]
    paths = {
        "csv": atomic_write_text(out / "paper_comparison.csv", csv_text(rows[0], rows[1:])),
        "json": atomic_write_json(out / "reproduce.json", {
            "kind": "reproduce", "version": __version__, "quick": result.settings.quick, "inputs": result.inputs,
            "counts": result.counts(), "table": table, "extras": dict(result.extras),
            "sections": [{"name": s.name, "title": s.title, "status": s.status, "error": s.error,
                          "files": list(s.files)} for s in result.sections]}),
        "timings": atomic_write_json(out / "timings.json", {
            "total_s": result.total_time, "limit_s": TIME_LIMIT_S, "workers": result.settings.workers,
            "cpus": os.cpu_count(), "sections_s": {s.name: s.wall_time for s in result.sections}}),
    }
    paths["report"] = atomic_write_text(out / "REPORT.md", report_markdown(result))
    return paths

