"""The reproduce sections that test the report's own claims: savings, climb, validation.

- ``section_savings``: the optimum against the best prescribed strategy on the calibrated robots
- ``section_climb``: the optimal 1 m -> 4 m climb against the constant C1, C2 and C3 climbs
- ``section_validation``: leave-one-out cross-validation of the calibration (its predictions become the held-
  out values of the fitted rows), the one-at-a-time sensitivity of every close/differing row, and the defaults
  that conflict with the paper

Same contract as :mod:`mhrtrajopt.paper.sections` (the run order is
:data:`mhrtrajopt.paper.registry.REGISTRY`).
"""

from __future__ import annotations

import math
import multiprocessing
from concurrent.futures import ProcessPoolExecutor
from typing import Any, Callable, Sequence

import numpy as np

from mhrtrajopt.paper.values import DISPLAY_SCALE, Status, experiment_key
from mhrtrajopt.paper.registry import REGISTRY
from mhrtrajopt.paper.state import RunState, SectionResult, build_table
from mhrtrajopt.paper.section_tools import fmt_g, ideal_robot, section_done
from mhrtrajopt.display import with_units
from mhrtrajopt.io import atomic_savefig, atomic_write_json, atomic_write_text, csv_text, pyplot
from mhrtrajopt.model.parameters import PRESETS
from mhrtrajopt.plotting import finish, legend_outside
from mhrtrajopt.sweep.pools import result_of

__all__ = [f"section_{s.name}" for s in REGISTRY if s.module == __name__]


def _span(values: Sequence[float], spec: str) -> str:
    lo, hi = format(min(values), spec), format(max(values), spec)
    return lo if lo == hi else f"{lo}-{hi}"


def _pool_map(func: Callable, tasks: Sequence, workers: int, pool=None) -> list:
    if pool is not None and len(tasks) > 1:
        return list(pool.map(func, tasks))
    if workers > 1 and len(tasks) > 1:
        with ProcessPoolExecutor(max_workers=workers, mp_context=multiprocessing.get_context("spawn")) as pool:
            return list(pool.map(func, tasks))
    return [func(t) for t in tasks]


# --------------------------------------------------------------------------
# savings on the calibrated robots
# --------------------------------------------------------------------------
def section_savings(state: RunState) -> SectionResult:
    """Optimal TWR_cyc against the best prescribed strategy on each calibrated robot (its own thrust limit).

    Parameters
    ----------
    state : RunState
        The run's state: settings and output folder; the section records its values and files in it.

    Returns
    -------
    SectionResult
    """
    from mhrtrajopt.studies.frontier import frontier_map

    s = state.settings
    lines = ["| robot | alpha_max [%] | tau_motor [ms] | h [m] | optimal TWR_cyc [%] | best prescribed | its TWR_cyc [%] "
             "| saving [%] |", "|---|---|---|---|---|---|---|---|"]
    files: list = []
    savings: list[float] = []
    for name in s.savings_robots:
        robot = state.calibrated.get(name)
        if robot is None:
            lines.append(f"| {name}-calibrated | - | - | - | - | - | - | - | not calibrated in this run")
            continue
        m = frontier_map(robot, s.savings_heights, (robot.alpha_max,), compare=True, **state.parallel(),
                         progress=False)
        files += list(m.save(state.section_dir(f"savings/{name}")).values())
        for rec in m.sweep:
            o = rec.outputs if rec.ok else {}
            best = (f"{o.get('best_criterion')} {100 * o['best_alpha_p']:.0f} %" if o.get("best_alpha_p") is not None
                    else "-")
            if o.get("saving_pct") is not None:
                savings.append(float(o["saving_pct"]))
            lines.append(f"| {name}-calibrated | {100 * robot.alpha_max:.0f} | {1e3 * robot.tau_motor:.0f} | "
                         f"{rec.inputs['height']:g} | "
                         f"{fmt_g(None if 'twr_cyc_opt' not in o else 100 * o['twr_cyc_opt'], '.2f')} | {best} | "
                         f"{fmt_g(None if o.get('twr_cyc_best') is None else 100 * o['twr_cyc_best'], '.2f')} | "
                         f"{fmt_g(o.get('saving_pct'), '.1f')} |" + ("" if rec.ok else f" failed: {rec.reason}"))
    lags = [1e3 * state.calibrated[n].tau_motor for n in s.savings_robots if n in state.calibrated]
    if savings and lags:
        lines += ["", f"- On the calibrated robots (motor lags {_span(lags, '.0f')} ms instead of the default "
                      f"{1e3 * PRESETS['R1'].tau_motor:g} ms) the optimum saves {_span(savings, '.1f')} % of the best "
                      "prescribed strategy's TWR_cyc at the robot's own thrust limit (compare the frontier section, "
                      "on the default R1)."]
    return section_done(state, "savings", files, lines)


# --------------------------------------------------------------------------
# the climb against every prescribed strategy
# --------------------------------------------------------------------------
def _climb_task(args: tuple) -> dict[str, Any]:
    from mhrtrajopt.studies.prescribed_climb import best_prescribed_climb

    robot, h0, h1, n, c3_alpha = args
    return best_prescribed_climb(robot, h0, h1, n, c3_alpha_p=c3_alpha)


def _climb_cell(c: dict[str, Any]) -> str:
    if c["status"] != "ok":
        return "-"
    par = f"on {1e3 * c['on_time']:.0f} ms at {100 * c['alpha_p']:.0f} %" if c["criterion"] == "C3" else \
        f"{100 * c['alpha_p']:.1f} %"
    return f"{100 * c['twr_cyc']:.2f} ({par})"


def section_climb(state: RunState) -> SectionResult:
    """The minimum-TWR_cyc N-hop climb 1 m -> 4 m against the constant C1, C2 and C3 climbs (R1).

    Parameters
    ----------
    state : RunState
        The run's state: settings and output folder; the section records its values and files in it.

    Returns
    -------
    SectionResult
    """
    from mhrtrajopt.studies.frontier import climb_comparison

    s = state.settings
    robot = PRESETS["R1"]
    tasks = [(robot, 1.0, 4.0, int(n), tuple(s.climb_c3_alpha_p)) for n in s.climb_hops]
    # the prescribed climbs run in the pool while this process solves the optimal climbs
    pending = [state.pool.submit(_climb_task, t) for t in tasks] if state.pool is not None else None
    try:
        rows = climb_comparison("R1", 1.0, 4.0, hops=s.climb_hops)
    except BaseException:
        for f in pending or ():
            f.cancel()
        raise
    pres = [result_of(f) for f in pending] if pending is not None else _pool_map(_climb_task, tasks, s.workers)
    d = state.section_dir("climb")
    keys = ["hops", "c1_alpha_p", "c1_twr_cyc", "c1_electrical_energy", "c1_status", "c2_alpha_p", "c2_twr_cyc",
            "c2_status", "c3_alpha_p", "c3_on_time", "c3_twr_cyc", "c3_status", "best_criterion", "best_twr_cyc",
            "opt_twr_cyc", "opt_electrical_energy", "opt_apex_error", "opt_status", "saving_vs_c1_pct",
            "saving_vs_best_pct"]
    for r, p in zip(rows, pres):
        best = p["best"]
        r.update(c2_alpha_p=p["C2"]["alpha_p"], c2_twr_cyc=p["C2"]["twr_cyc"], c2_status=p["C2"]["status"],
                 c3_alpha_p=p["C3"]["alpha_p"], c3_on_time=p["C3"]["on_time"], c3_twr_cyc=p["C3"]["twr_cyc"],
                 c3_status=p["C3"]["status"], best_criterion=None if best is None else best["criterion"],
                 best_twr_cyc=math.nan if best is None else best["twr_cyc"])
        o = r["opt_twr_cyc"]
        r["saving_vs_c1_pct"] = 100 * (1 - o / r["c1_twr_cyc"]) if math.isfinite(r["c1_twr_cyc"]) else math.nan
        r["saving_vs_best_pct"] = 100 * (1 - o / r["best_twr_cyc"]) if math.isfinite(r["best_twr_cyc"]) else math.nan
    units = {"hops": "-", "best_twr_cyc": "-", "opt_apex_error": "m", "saving_vs_c1_pct": "%", "saving_vs_best_pct": "%",
             **{f"{p}_{q}": u for p in ("c1", "c2", "c3", "opt") for q, u in
                (("alpha_p", "-"), ("twr_cyc", "-"), ("electrical_energy", "J"), ("on_time", "s"))}}
    files = [atomic_write_text(d / "climb_1m_to_4m.csv", csv_text(with_units(keys, units),
                                                                  [[r.get(k) for k in keys] for r in rows]))]
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6.5, 4))
    n = np.array([r["hops"] for r in rows], dtype=float)
    for k, (key, label, col) in enumerate((("c1_twr_cyc", "C1 (constant alpha_p)", "0.75"),
                                           ("c2_twr_cyc", "C2 (constant alpha_p)", "0.55"),
                                           ("c3_twr_cyc", "C3 (constant on-time)", "0.35"),
                                           ("opt_twr_cyc", "optimal (chain problem)", "tab:red"))):
        ax.bar(n - 0.3 + 0.2 * k, [100 * r[key] for r in rows], 0.2, label=label, color=col)
    ax.set_xticks(n, [str(int(k)) for k in n])
    ax.set_xlabel("hops to climb from 1 m to 4 m [-]")
    ax.set_ylabel("TWR_cyc over the climb [%]")
    ax.grid(alpha=0.3, axis="y")
    legend_outside(ax)
    finish(fig, title="Climbing from 1 m to 4 m: constant C1, C2, C3 thrust against the optimal chain")
    files.append(atomic_savefig(fig, d / "climb_1m_to_4m.png", dpi=100))
    lines = [f"Thrust limit of every strategy and of the optimiser: R1's alpha_max = {100 * robot.alpha_max:.1f} % "
             f"(C3 at {', '.join(f'{100 * a:g}' for a in s.climb_c3_alpha_p if a < robot.alpha_max)}"
             f"{', ' if any(a < robot.alpha_max for a in s.climb_c3_alpha_p) else ''}"
             f"{100 * robot.alpha_max:.1f} %, the best kept). TWR_cyc [%] over the climb (the strategy's parameter):",
             "", "| hops | C1 | C2 | C3 | best prescribed | optimal | saving vs C1 [%] | saving vs best [%] | "
             "optimal apex error [mm] |", "|---|---|---|---|---|---|---|---|---|"]
    for r, p in zip(rows, pres):
        lines.append(f"| {r['hops']} | {_climb_cell(p['C1'])} | {_climb_cell(p['C2'])} | {_climb_cell(p['C3'])} | "
                     f"{r['best_criterion'] or '-'} | {fmt_g(100 * r['opt_twr_cyc'], '.2f')} | "
                     f"{fmt_g(r['saving_vs_c1_pct'], '.1f')} | {fmt_g(r['saving_vs_best_pct'], '.1f')} | "
                     f"{fmt_g(1e3 * r.get('opt_apex_error', math.nan), '.2f')} |"
                     + ("" if r["opt_status"] == "ok" else f" optimiser: {r['opt_status']}"))
    sv = [r["saving_vs_best_pct"] for r in rows if math.isfinite(r["saving_vs_best_pct"])]
    s1 = [r["saving_vs_c1_pct"] for r in rows if math.isfinite(r["saving_vs_c1_pct"])]
    if sv and s1:
        best = ", ".join(sorted({r["best_criterion"] for r in rows if r["best_criterion"]}))
        lines += ["", f"- Against C1 alone the optimum saves {_span(s1, '.0f')} %; against the best prescribed "
                      f"climb at the same thrust limit ({best}) it saves {_span(sv, '.1f')} %."]
    return section_done(state, "climb", files, lines)


# --------------------------------------------------------------------------
# validation
# --------------------------------------------------------------------------
def _loo(state: RunState, d) -> tuple[list, list[str], list]:
    from mhrtrajopt.paper.validation import calibration_loo

    s = state.settings
    if state.pool is not None or "loo" in state.pending:  # started after the calibration, or the run's pool
        from mhrtrajopt.paper.validation import loo_fit, loo_rows, loo_tasks

        tasks, meta = loo_tasks(list(state.calibrations.values()), max_nfev=s.loo_max_nfev)
        cv = loo_rows(meta, state.collect("loo", loo_fit, tasks))
    else:
        cv = calibration_loo(list(state.calibrations.values()), max_nfev=s.loo_max_nfev, workers=s.workers)
    twr: dict[tuple, float] = {}
    for h in cv:
        stem = experiment_key(h.robot, h.row.criterion.value, 100 * h.row.alpha_p, h.row.h_d)
        for metric, (_, _, model, _) in h.metrics().items():
            state.held_out[f"{stem}.{metric}"] = model
        twr[(h.robot, h.row.criterion.value, round(100 * h.row.alpha_p, 6), round(h.row.h_d))] = h.prediction.twr_cyc
    for hh, a1 in ((1, 73.0), (2, 77.0)):
        a, b = twr.get(("R2", "C1", a1, hh)), twr.get(("R2", "C3", 125.0, hh))
        if a is not None and b is not None:
            state.held_out[f"exp.c1_c3_reduction_{hh}m"] = a - b
    recs = [h.to_dict() for h in cv]
    keys = list(recs[0]) if recs else []
    files = [atomic_write_text(d / "loo_cv.csv", csv_text([k for k in keys if k != "refit_values"],
                                                          [[r[k] for k in keys if k != "refit_values"] for r in recs])),
             atomic_write_json(d / "loo_cv.json", {"kind": "leave_one_out", "max_nfev": s.loo_max_nfev, "rows": recs})]
    lines = ["Each experiment row is predicted by the calibration refitted without it (same parameters, the passive "
             "band kept, started from the full fit). In-sample: the full fit; held out: the refit's prediction. "
             "Errors are model - paper (delta_rd [-], alpha_r* and TWR_cyc [pp]); z = error / sd.", "",
             "| row | refit b_s, tau_m, k_d | delta_rd: paper, in, held out (z) | alpha_r*: paper, in, held out (z) "
             "| TWR_cyc: paper, in, held out (z) | within 2 sd: in / held out |", "|---|---|---|---|---|---|"]
    for h, r in zip(cv, recs):
        cells = []
        for k, dec in (("delta_rd", 3), ("alpha_r", 1), ("twr_cyc", 1)):
            cells.append(f"{r[f'{k}_paper']:.{dec}f}±{r[f'{k}_sd']:.{dec}f}, {r[f'{k}_in_sample']:.{dec}f}, "
                         f"{r[f'{k}_held_out']:.{dec}f} ({r[f'{k}_held_out_z']:+.2f})")
        ins = max(abs(r[f"{k}_in_sample_z"]) for k in ("delta_rd", "alpha_r", "twr_cyc")) <= 2.0
        v = h.values
        lines.append(f"| {h.robot}-{h.row.criterion.value} {100 * h.row.alpha_p:g} % {h.row.h_d:g} m | "
                     f"{v.get('b_stance', math.nan):.3g}, {1e3 * v.get('tau_motor', math.nan):.3g} ms, "
                     f"{v.get('k_drag', math.nan):.3g}" + ("" if h.converged else " (not converged)") + " | "
                     + " | ".join(cells) + f" | {'yes' if ins else 'no'} / {'yes' if r['held_out_within_2sd'] else 'no'} |")
    n_in = sum(1 for r in recs if max(abs(r[f"{k}_in_sample_z"]) for k in ("delta_rd", "alpha_r", "twr_cyc")) <= 2)
    n_out = sum(1 for r in recs if r["held_out_within_2sd"])

    def rms(suffix: str) -> float:
        z = [r[f"{k}_{suffix}"] for r in recs for k in ("delta_rd", "alpha_r", "twr_cyc")]
        z = [v for v in z if math.isfinite(v)]
        return math.sqrt(sum(v * v for v in z) / len(z)) if z else math.nan

    lines += ["", f"- {n_in}/{len(recs)} rows within 2 sd in-sample, {n_out}/{len(recs)} held out; RMS z "
                  f"{rms('in_sample_z'):.2f} in-sample, {rms('held_out_z'):.2f} held out. "
                  f"{sum(1 for h in cv if not h.converged)} refits stopped on the evaluation limit "
                  f"({s.loo_max_nfev})."]
    return cv, lines + [""], files


def _row_robot(state: RunState, label: str):
    if label.endswith("-calibrated"):
        return state.calibrated.get(label.removesuffix("-calibrated"))
    if label.endswith("-ideal"):
        return ideal_robot(label.removesuffix("-ideal"))
    return PRESETS[label]


def _sensitivity(state: RunState, d) -> tuple[list[str], list]:
    from mhrtrajopt.paper.evaluators import GROUPS, evaluate_group
    from mhrtrajopt.paper.validation import SENSITIVITY_PARAMETERS, SENSITIVITY_STEP, linear_fix, perturbed_robots

    rows = [r for r in build_table(state) if r.status in (Status.CLOSE, Status.DIFFERS)
            and not isinstance(r.toolbox, str) and r.toolbox is not None]
    groups: dict[str, list] = {}
    for r in rows:
        g = next((name for name, (_, _, owns) in GROUPS.items() if owns(r.paper.key)), None)
        groups.setdefault(g, []).append(r)
    tasks, index = [], []
    allowed = state.settings.sensitivity_groups
    for g, grows in groups.items():
        if g is None or (allowed is not None and g not in allowed):
            continue
        robot = _row_robot(state, GROUPS[g][0])
        if robot is None:
            continue
        keys = tuple(r.paper.key for r in grows)
        variants = {"base": (robot, 0.0), **perturbed_robots(robot)}
        for p, (rob, delta) in variants.items():
            tasks.append((g, rob, keys))
            index.append((g, p, delta))
    outs = _pool_map(evaluate_group, tasks, state.settings.workers, state.pool)
    res: dict[str, dict[str, Any]] = {}
    for (g, p, delta), vals in zip(index, outs):
        res.setdefault(g, {"deltas": {}})[p] = vals
        res[g]["deltas"][p] = delta
    head = " | ".join(f"{p} +10 %" for p in SENSITIVITY_PARAMETERS)
    lines = [f"Change of each close or differing value (display unit) when one parameter is raised by "
             f"{100 * SENSITIVITY_STEP:g} % of its value on the row's robot, the others unchanged (a parameter that is 0 "
             "there, the ideal motors' tau_motor, is raised to 10 % of the preset's: 3 ms; r_max is lowered by 10 % "
             "where +10 % would put the foot above the centre of mass, and the change sign-flipped). 'Linear fix': the "
             "smallest single change that would bring the value to the paper's, extrapolated linearly (a change "
             "beyond -100 % is impossible).", "",
             f"| quantity | robot | paper | toolbox | {head} | linear fix |", "|---|---|---|---|" + "---|" * (len(SENSITIVITY_PARAMETERS) + 1)]
    records = []
    for g, grows in groups.items():
        for r in grows:
            key, scale = r.paper.key, DISPLAY_SCALE[r.paper.unit]
            if g is None or g not in res:
                why = "no evaluator" if g is None else "not computed in this run"
                lines.append(f"| {r.paper.quantity} | - | {r.paper.printed} | - | " + " | ".join("-" for _ in
                             SENSITIVITY_PARAMETERS) + f" | {why} |")
                continue
            base = res[g]["base"].get(key)
            ch = {}
            for p in SENSITIVITY_PARAMETERS:
                v = res[g][p].get(key)
                sign = 1.0 if res[g]["deltas"][p] >= 0 else -1.0  # a lowered parameter: per +10 % by symmetry
                ch[p] = math.nan if v is None or base is None else sign * scale * (float(v) - float(base))
            fix = None if base is None else linear_fix(float(r.paper.value) * scale, float(base) * scale, ch)
            records.append({"key": key, "group": g, "robot": GROUPS[g][0], "paper": r.paper.display,
                            "toolbox": r.toolbox_display(), "base": None if base is None else float(base) * scale,
                            **{f"d_{p}": ch[p] for p in SENSITIVITY_PARAMETERS},
                            "fix_parameter": None if fix is None else fix[0],
                            "fix_relative_change": None if fix is None else fix[1]})
            cells = " | ".join("0" if abs(ch[p]) < 5e-13 * max(1.0, abs(base * scale)) else f"{ch[p]:+.3g}"
                               if math.isfinite(ch[p]) else "-" for p in SENSITIVITY_PARAMETERS)
            fx = "none (no parameter moves it)" if fix is None else f"{fix[0]} {100 * fix[1]:+.2g} %" + \
                (" (impossible)" if fix[1] < -1.0 else "")
            note = "" if base is None or math.isclose(float(base), float(r.toolbox), rel_tol=1e-3, abs_tol=1e-9) \
                else f" (evaluated at {float(base) * scale:.4g})"
            lines.append(f"| {r.paper.quantity} | {GROUPS[g][0]} | {r.paper.printed} | "
                         f"{r.toolbox_display():.4g}{note} | {cells} | {fx} |")
    keys = ["key", "group", "robot", "paper", "toolbox", "base"] + [f"d_{p}" for p in SENSITIVITY_PARAMETERS] + \
        ["fix_parameter", "fix_relative_change"]
    files = [atomic_write_text(d / "sensitivity.csv", csv_text(keys, [[rec[k] for k in keys] for rec in records])),
             atomic_write_json(d / "sensitivity.json", {"kind": "sensitivity", "step": SENSITIVITY_STEP,
                                                        "parameters": list(SENSITIVITY_PARAMETERS),
                                                        "rows": records})]
    return lines + [""], files


def _defaults_lines(state: RunState) -> list[str]:
    from mhrtrajopt.control.spec import RobustnessSpec
    from mhrtrajopt.ocp.solve import stance_time_bounds
    from mhrtrajopt.sim import NoThrust, simulate

    r1 = PRESETS["R1"]
    lines = ["Defaults the paper does not publish, against the paper's own numbers (the rows that depend on them say "
             "so in their why-column):", ""]
    r30 = state.extras.get("r30")
    eq_over = any("stroke limit" in n for n in state.notes.get("fig2a.height_99", []))
    lines.append(f"- **Stroke limit** r_max = {r1.r_max:g} m (an assumption below the 0.368 m tube): the paper's own "
                 f"30.7 m hop strokes r = {fmt_g(r30, '.4g')} m in a passive drop"
                 + (f", and the C1 equilibrium at alpha_r* = 99 % ({fmt_g(state.extras.get('r1_eq_99_height'), '.4g')} m) "
                    "also passes it" if eq_over else "")
                 + ". The simulator records the violation and goes on, so those rows stand (their why-column says "
                 "so), but a robot with this limit would hit its stop; the sensitivity table shows where else r_max "
                 "matters.")
    lo, hi = stance_time_bounds(r1)
    stance = [simulate(r1, NoThrust(), h, hops=1).hops[0].durations.get("stance") for h in (0.5, 4.0)]
    lines.append(f"- **Phase-duration limits** of the optimiser: stance in [{1e3 * lo:.2g} ms, {hi:.2g} s] for R1 "
                 f"(0.1 and 20 time scales); the simulated passive stances at 0.5 and 4 m last "
                 f"{1e3 * stance[0]:.1f} and {1e3 * stance[1]:.1f} ms, inside; the paper publishes no phase duration, so "
                 "no row conflicts with them.")
    lags = sorted(RobustnessSpec().motor_lag)
    cal = {n: r.tau_motor for n, r in state.calibrated.items()}
    outside = {n: t for n, t in cal.items() if not lags[0] <= t <= lags[-1]}
    lines.append(f"- **Motor lag**: default tau_motor = {1e3 * r1.tau_motor:g} ms and the control robustness set "
                 f"{1e3 * lags[0]:g}-{1e3 * lags[-1]:g} ms; the calibration to the paper's experiment table gives "
                 + (", ".join(f"{n} {1e3 * t:.0f} ms" for n, t in cal.items()) or "no calibrated lag in this run")
                 + (f", outside that range: the controller's robustness verdict does not cover the lag the "
                    "paper's own rows imply; the frontier's optimum-against-prescribed comparison (default 30 ms) is "
                    "repeated on the calibrated robots in the savings section (the climb and optimiser sections "
                    "are not)." if outside else "."))
    lines.append(f"- **Thrust limit** thrust_max_per_motor = {r1.thrust_max_per_motor:g} N (alpha_max = "
                 f"{100 * r1.alpha_max:.1f} %, an estimate): the paper's Fig. 3 asks for 150-400 %, computed on a copy "
                 "with the limit raised (stated in the Fig. 3 section); every experiment row (at most 125 %) is "
                 "within it.")
    return lines


def section_validation(state: RunState) -> SectionResult:
    """Leave-one-out cross-validation, the sensitivity table and the defaults against the paper.

    Parameters
    ----------
    state : RunState
        The run's state: settings and output folder; the section records its values and files in it.

    Returns
    -------
    SectionResult
    """
    d = state.section_dir("validation")
    files: list = []
    lines = ["#### Leave-one-out cross-validation of the calibration", ""]
    if state.calibrations:
        _, cv_lines, cv_files = _loo(state, d)
        lines += cv_lines
        files += cv_files
    else:
        lines += ["- no converged calibration in this run: nothing to cross-validate", ""]
    lines += ["#### One-at-a-time sensitivity of the close and differing rows", ""]
    if state.settings.sensitivity:
        s_lines, s_files = _sensitivity(state, d)
        lines += s_lines
        files += s_files
    else:
        lines += ["- not computed in this run", ""]
    lines += ["#### Defaults against the paper", "", *_defaults_lines(state)]
    return section_done(state, "validation", files, lines)
