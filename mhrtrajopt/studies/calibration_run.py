"""Files of a calibration: residual CSV, markdown report, JSON, and the calibrated robot TOML."""

from __future__ import annotations

import csv
import io
import json
import math
from pathlib import Path
from typing import Any, Sequence

from mhrtrajopt.studies.calibration import PASSIVE_SD, TABLE_COLUMNS, CalibrationResult, ResidualRow, calibrate
from mhrtrajopt.io import atomic_write_json, atomic_write_text
from mhrtrajopt.model.parameters import save_robot

__all__ = ["write_calibration", "run_calibration", "table_csv", "JUSTIFICATION"]

_UNITS = {"b_stance": "N s/m", "tau_motor": "s", "k_drag": "N s^2/m^2", "r_prestretch": "m"}

#: The reasons for the fitted set, written into every report.
JUSTIFICATION = f"""\
**Fitted:** `b_stance` (band damping: the stance loss, i.e. the level of the passive height ratio and the
thrust a constant height needs), `tau_motor` (motor lag: the rotor spin-up after liftoff, seen directly in
`alpha_r*/alpha_p`, 0.87 in the paper's C1 rows, and in how much thrust acts while the robot is still fast),
`k_drag` (drag: the slope of the passive height ratio with drop height, which separates it from `b_stance`;
its default comes from the 12.9 m/s terminal velocity the paper quotes from its model, and the implied
terminal velocity is reported as a check).

**Not fitted:** a thrust effectiveness. The robot model has no such field, and the paper's `alpha_p` is
referenced to the hover thrust measured on the robot before every drop, so it is 1 at hover by construction;
a free factor on the thrust would be a fudge factor outside the one model. `r_prestretch` follows from
published numbers (25 g peak body acceleration, 16.6 J stored at 4 m). Rows the model cannot match within
2 sd are flagged below, not patched.

**Residuals:** per experiment row, `(model - paper mean) / paper sd` for `delta_rd`, `alpha_r*` and
`TWR_cyc` at the row's mean `h_d`, criterion and `alpha_p`, the model hop starting at the periodic apex
thrust (motor-lag state of a continuing gait). C3 rows: the paper tuned the on-time for a constant height,
so the model finds the on-time with `delta_rd = 1` at that `h_d` and `alpha_p` (its `delta_rd` residual
is `(1 - paper) / sd`) and compares `alpha_r*` and `TWR_cyc` there. Passive band (C0): the paper's text
(height ratio about 0.50 at 0.5 m falling to about 0.35 at 3.5-4 m) read linearly between (0.5 m, 0.50)
and (3.5 m, 0.35), flat beyond, at the robot's drop heights, with an assumed sd of {PASSIVE_SD}
("about" read as +-0.05 at two standard deviations).

**Fit:** `scipy.optimize.least_squares` (trust-region reflective, parameters scaled by their defaults,
bounds > 0, forward differences of relative step 1e-3 because the C3 residuals come from root finding to
1e-6). One-sigma uncertainty: square roots of the diagonal of `(J^T J)^-1 s^2`, `s^2 = sum(z^2)/(m - n)`.
"""


def _fmt(value: Any, digits: int = 3) -> str:
    if value is None:
        return ""
    if isinstance(value, bool):
        return "yes" if value else "NO"
    if isinstance(value, float):
        if math.isinf(value):
            return "inf"
        if math.isnan(value):
            return "nan"
        return f"{value:.{digits}f}"
    return str(value)


def table_csv(table: Sequence[ResidualRow]) -> str:
    """The residual table as CSV text (columns :data:`~mhrtrajopt.studies.calibration.TABLE_COLUMNS`).

    Parameters
    ----------
    table : sequence of ResidualRow
        The residual rows (None written as an empty cell, floats by ``repr``: ``inf`` and ``nan`` as such).

    Returns
    -------
    str
        CSV text with a header line.
    """
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=TABLE_COLUMNS, lineterminator="\n")
    writer.writeheader()
    for row in table:
        cells = {k: getattr(row, k) for k in TABLE_COLUMNS}
        writer.writerow({k: ("" if v is None else (repr(v) if isinstance(v, float) else v)) for k, v in cells.items()})
    return buf.getvalue()


def _drag_note(result: CalibrationResult) -> str:
    if "k_drag" not in result.parameters:
        return ""
    v_fit, v_start = result.fitted.terminal_velocity, result.start.terminal_velocity
    if abs(v_fit / v_start - 1.0) < 0.1:
        return " The fit agrees with the paper's terminal velocity within 10 %."
    i, j = result.parameters.index("k_drag"), result.parameters.index("b_stance") if "b_stance" in \
        result.parameters else None
    corr = f" (correlation with b_stance {result.correlation[i][j]:+.2f})" if j is not None else ""
    return (f" The fit wants {'more' if v_fit < v_start else 'less'} drag than the paper's terminal velocity "
            f"implies{corr}: here k_drag also carries any height-dependent loss the model lacks (the paper notes "
            "extra non-linear elastomer losses at low drops), so read it as an effective loss coefficient, not a "
            "measured drag.")


def _markdown(result: CalibrationResult, command: str) -> str:
    from mhrtrajopt import __version__

    name = result.robot_name
    fitted_heading = "## Fitted parameters" if result.converged else "## Last iterate (NOT CONVERGED)"
    lines = [f"# Calibration of {name}" + ("" if result.converged else ": NOT CONVERGED"), "",
             f"Regenerate with `{command}` (mhrtrajopt {__version__}; this run: {result.runtime:.0f} s, "
             f"{result.n_simulated_evaluations} residual evaluations, least_squares: {result.message}).", ""]
    if not result.converged:
        lines += [f"**Status: not_converged.** {result.stop_reason()} No calibrated robot file was written.", ""]
    lines += [fitted_heading, "",
             "| parameter | start | fitted | 1-sigma | unit |", "|---|---|---|---|---|"]
    for p in result.parameters:
        lines.append(f"| `{p}` | {getattr(result.start, p):.4g} | {result.values[p]:.4g} | {result.sigma[p]:.2g} | "
                     f"{_UNITS.get(p, '')} |")
    lines += ["",
              f"Implied terminal velocity `sqrt(m_T g / k_drag)`: {result.fitted.terminal_velocity:.3g} m/s "
              f"(start {result.start.terminal_velocity:.3g} m/s).{_drag_note(result)}",
              f"Cost `0.5 sum(z^2)`: {result.cost_start:.4g} at the defaults, {result.cost_final:.4g} fitted; "
              f"{result.n_residuals} residuals, {result.dof} degrees of freedom, reduced chi^2 "
              f"{result.reduced_chi2:.3g}.", "",
              "Parameter correlation: " + "; ".join(
                  f"{a}-{b} {result.correlation[i][j]:+.2f}" for i, a in enumerate(result.parameters)
                  for j, b in enumerate(result.parameters) if j > i), "",
              (f"Fitted robot: `problems/robots/{name.lower()}_calibrated.toml`." if result.converged else
               "No robot file was written (the fit did not converge)."), "",
              "## Residual table (fitted model)" if result.converged else "## Residual table (last iterate)", "",
              f"{result.n_matched} of {result.n_rows} experiment rows matched within 2 sd on all three metrics. "
              "z = (model - paper) / sd. Passive-band rows compare the C0 height ratio with the band read from "
              f"the text (sd {PASSIVE_SD} assumed).", "",
              "| kind | crit. | alpha_p [%] | h_d [m] | delta_rd paper | model | z | alpha_r* paper [%] | model | z "
              "| TWR_cyc paper [%] | model | z | C3 on-time [s] | within 2 sd |",
              "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in result.table:
        def pm(mean, sd, digits):
            return "" if mean is None else f"{mean:.{digits}f} +- {sd:.{digits}f}"

        lines.append(" | ".join([
            f"| {r.kind.replace('_', ' ')}", r.criterion, _fmt(r.alpha_p_pct, 1), _fmt(r.h_d_m, 2),
            pm(r.delta_rd_paper, r.delta_rd_sd, 3), _fmt(r.delta_rd_model), _fmt(r.delta_rd_z, 2),
            pm(r.alpha_r_paper_pct, r.alpha_r_sd_pct, 1), _fmt(r.alpha_r_model_pct, 1), _fmt(r.alpha_r_z, 2),
            pm(r.twr_cyc_paper_pct, r.twr_cyc_sd_pct, 1), _fmt(r.twr_cyc_model_pct, 1), _fmt(r.twr_cyc_z, 2),
            _fmt(r.on_time_model_s), _fmt(r.matched_2sd) + " |",
        ]))
    missed = [r for r in result.table if not r.matched_2sd]
    lines.append("")
    if missed:
        lines.append("**Not matched within 2 sd** (the model with these parameters cannot reproduce them; "
                     "no fudge factor was added):")
        for r in missed:
            worst, z = r.worst()
            lines.append(f"- {r.kind.replace('_', ' ')} {r.criterion} at alpha_p = {r.alpha_p_pct:.1f} %, "
                         f"h_d = {r.h_d_m:.2f} m: worst {worst} (z = {z:+.2f}); status {r.status}.")
    else:
        lines.append("Every row is matched within 2 sd.")
    lines += ["", "## Residual table at the defaults (before the fit)", "",
              "| kind | crit. | alpha_p [%] | h_d [m] | delta_rd model | z | alpha_r* model [%] | z | TWR_cyc model [%] "
              "| z |", "|---|---|---|---|---|---|---|---|---|---|"]
    for r in result.table_start:
        lines.append(" | ".join([
            f"| {r.kind.replace('_', ' ')}", r.criterion, _fmt(r.alpha_p_pct, 1), _fmt(r.h_d_m, 2),
            _fmt(r.delta_rd_model), _fmt(r.delta_rd_z, 2), _fmt(r.alpha_r_model_pct, 1),
            _fmt(r.alpha_r_z, 2), _fmt(r.twr_cyc_model_pct, 1), _fmt(r.twr_cyc_z, 2) + " |"]))
    lines += ["", "## What is fitted and why", "", JUSTIFICATION]
    return "\n".join(lines) + "\n"


def write_calibration(result: CalibrationResult, out: Path, *, robots_dir: Path | None = None,
                      command: str | None = None) -> dict[str, Path]:
    """Write ``<r>_residuals.csv``, ``<r>_calibration.md``, ``<r>_calibration.json`` into ``out`` and,
    with ``robots_dir``, the fitted robot ``<r>_calibrated.toml`` there (all atomically).

    A fit that did not converge (``result.converged`` false) writes no robot file: its JSON says
    ``"status": "not_converged"`` and its report why; a ``<r>_calibrated.toml`` of an earlier run is
    left as it was.

    Parameters
    ----------
    result : CalibrationResult
        The calibration to write.
    out : Path
        Output folder.
    robots_dir : Path, optional
        Folder of the fitted robot file (None: not written).
    command : str, optional
        The regenerate command the files name (default ``mhrtrajopt calibrate --robot <r> --out <out>``).

    Returns
    -------
    dict of str to Path
        The files written: ``csv``, ``markdown``, ``json`` and (when written) ``robot``.
    """
    out = Path(out)
    stem = result.robot_name.lower()
    command = command or f"mhrtrajopt calibrate --robot {result.robot_name} --out {out}"
    paths = {
        "csv": atomic_write_text(out / f"{stem}_residuals.csv", table_csv(result.table)),
        "markdown": atomic_write_text(out / f"{stem}_calibration.md", _markdown(result, command)),
        "json": atomic_write_json(out / f"{stem}_calibration.json", {**result.to_dict(), "command": command}),
    }
    if robots_dir is not None and result.converged:
        paths["robot"] = save_robot(result.fitted, Path(robots_dir) / f"{stem}_calibrated.toml",
                                    description=result.description())
    return paths


def _summary(out: Path) -> str:
    lines = ["# Calibration results", "",
             "Least-squares fits of the unpublished parameters of the paper's robots to its constant-height "
             "experiment table and passive height-ratio band (`mhrtrajopt.studies.calibration`). One report per "
             "robot: `<robot>_calibration.md` (fitted values, residual table, justification), "
             "`<robot>_residuals.csv` (the residual table), `<robot>_calibration.json` (everything, with inputs).",
             "", "| robot | status | command | parameter | fitted +- 1 sigma | rows within 2 sd | reduced chi^2 |",
             "|---|---|---|---|---|---|---|"]
    for path in sorted(out.glob("*_calibration.json")):
        data = json.loads(path.read_text())
        for i, p in enumerate(data["parameters"]):
            first = i == 0
            status = data.get("status", "") if isinstance(data.get("status"), str) else ""
            lines.append(f"| {data['robot_name'] if first else ''} | {status if first else ''} "
                         f"| {('`' + data['command'] + '`') if first else ''} "
                         f"| `{p}` | {data['values'][p]:.4g} +- {data['sigma'][p]:.2g} "
                         f"| {str(data['n_matched']) + '/' + str(data['n_rows']) if first else ''} "
                         f"| {format(data['reduced_chi2'], '.3g') if first else ''} |")
    return "\n".join(lines) + "\n"


def _fit(args: tuple[str, int | None]) -> CalibrationResult:
    """``calibrate(name, max_nfev=...)`` (a worker task)."""
    name, max_nfev = args
    return calibrate(name, max_nfev=max_nfev)


def run_calibration(robots: Sequence[str] = ("R1", "R2"), *, out: Path = Path("results/calibration"),
                    robots_dir: Path | None = Path("problems/robots"), max_nfev: int | None = 40,
                    command: str | None = None, shown_out: str | Path | None = None,
                    executor: Any = None) -> list[CalibrationResult]:
    """Calibrate each robot, write its files (see :func:`write_calibration`) and the folder's ``README.md``.

    ``shown_out`` is the folder the regenerate command in the reports names (default ``out``; a caller
    that writes into a staging folder first passes the final one). Check ``result.converged`` of each
    result: an unconverged fit writes its report but no robot file.

    Parameters
    ----------
    robots : sequence of str
        The presets to calibrate (default R1 and R2).
    out : Path
        Output folder of the residual tables, reports and JSON.
    robots_dir : Path or None
        Folder of the fitted robot files (None: none written).
    max_nfev : int or None
        Maximum function evaluations of each fit (passed to :func:`calibrate`).
    command : str, optional
        The regenerate command the reports name (default: the ``mhrtrajopt calibrate`` command).
    shown_out : str or Path, optional
        The output folder that command names (default ``out``).
    executor : concurrent.futures.Executor, optional
        A process pool to fit the robots in, one fit per task (default: one after the other here).

    Returns
    -------
    list of CalibrationResult
        One result per robot, in the order of ``robots``.
    """
    results = []
    if executor is not None and len(robots) > 1:
        fits = list(executor.map(_fit, [(name, max_nfev) for name in robots]))
    else:
        fits = [_fit((name, max_nfev)) for name in robots]
    for name, result in zip(robots, fits):
        cmd = command or (f"mhrtrajopt calibrate --robot {name} --out {shown_out if shown_out is not None else out}"
                          + ("" if max_nfev == 40 else f" --max-nfev {max_nfev}"))
        write_calibration(result, out, robots_dir=robots_dir, command=cmd)
        results.append(result)
    atomic_write_text(Path(out) / "README.md", _summary(Path(out)))
    return results
