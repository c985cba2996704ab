"""The sections of :func:`mhrtrajopt.paper.run.reproduce`, one function each.

Each ``section_<name>(state)`` runs one analysis through the toolbox's own
library functions (the same ones the CLI commands call), writes its files
under ``state.out``, records the toolbox's values of the published numbers
(``state.put``) and the numbers the why-lines quote (``state.extras``), and
returns a :class:`~mhrtrajopt.paper.state.SectionResult` with a few
markdown lines. No section writes outside ``state.out``. The savings, climb
and validation sections are in :mod:`mhrtrajopt.paper.sections_validation`
(the run order is :data:`mhrtrajopt.paper.registry.REGISTRY`).
"""

from __future__ import annotations

import dataclasses
import math
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from mhrtrajopt.paper.values import experiment_key
from mhrtrajopt.paper.registry import REGISTRY
from mhrtrajopt.paper.section_tools import YES, fmt_g, ideal_robot, section_done
from mhrtrajopt.paper.state import FITTED, RunState, SectionResult
from mhrtrajopt.display import UNITS, with_units
from mhrtrajopt.io import atomic_savefig, atomic_write_text, csv_text, pyplot
from mhrtrajopt.model.parameters import PRESETS, Robot
from mhrtrajopt.plotting import finish, legend_outside

__all__ = ["PAPER_IMPACT_SPLIT"] + [f"section_{s.name}" for s in REGISTRY if s.module == __name__]


# --------------------------------------------------------------------------
# design
# --------------------------------------------------------------------------
def section_design(state: RunState) -> SectionResult:
    """Design analysis of each design robot; R1's numbers go into the table.

    Parameters
    ----------
    state : RunState
        The run's state: settings and output folder; the section records its values and files in it.

    Returns
    -------
    SectionResult
    """
    from mhrtrajopt.paper.evaluators import design_values
    from mhrtrajopt.design.sizing import design_analysis
    from mhrtrajopt.design.impact import touchdown_speed
    from mhrtrajopt.design.storage import stroke_for_energy
    from mhrtrajopt.roots import brentq

    s = state.settings
    heights = tuple(sorted(set(s.design_hop_heights) | {4.0, 30.7}))
    files, lines = [], []
    for name in s.design_robots:
        rep = design_analysis(name, hop_heights=heights)
        state.robots[name] = rep.robot.to_dict()
        files += list(rep.save(state.section_dir(f"design/{name}")).values())
        at4, at30 = rep.stroke_at(4.0), rep.stroke_at(30.7)
        lines.append(f"- {name}: P_cr = {rep.leg.critical_buckling_load:.1f} N; at terminal velocity "
                     f"{rep.loads.terminal_velocity:.3g} m/s the leg load is "
                     f"{rep.loads.terminal_leg_force:.0f} N (safety factor "
                     f"{rep.loads.terminal_safety_factor:.4f}); a 4 m passive drop reaches r = "
                     f"{at4.peak_stroke:.4f} m, {at4.stored_energy:.2f} J, body {at4.body_load_g:.1f} g; "
                     f"30.7 m: r = {at30.peak_stroke:.4f} m (r_max {rep.robot.r_max:g} m), touchdown "
                     f"{at30.touchdown_speed:.3f} m/s"
                     + ("" if name == "R1" else " (with the paper's leg tube, 16 x 1 x 368 mm; the paper gives no "
                        f"other, and {name}'s heavier leg lands harder)")
                     + f". [design.md](reproduce/design/{name}/design.md)")
        if name != "R1":
            continue
        m = f"R1 defaults, formula (LegTube {1e3 * rep.tube.outer_diameter:g} x {1e3 * rep.tube.wall_thickness:g} mm)"
        msim = "R1 defaults, simulator (passive drop)"
        models = {"design.tube_mass_fraction": m + ", density 1560 kg/m^3", "design.td_speed_4m": msim,
                  "design.accel_7.5": "formula, m_L = 0.109 kg", "design.force_7.5": "formula, m_L = 0.109 kg",
                  "design.body_accel_4m": msim + ": band force / m_B g",
                  "design.body_force_4m": msim + ": band force at peak stroke",
                  "design.td_over_body": "formula / simulator",
                  "design.terminal_velocity": "R1 defaults: sqrt(m_T g / k_drag)", "design.td_speed_30.7m": msim,
                  "design.accel_terminal": "formula at v_t", "design.force_terminal": "formula at v_t",
                  "design.survives_terminal": f"P_cr / F = {rep.loads.terminal_safety_factor:.4f}",
                  "storage.band_se": "toolbox constant (ELASTOMER_BAND)",
                  "storage.steel_se": "toolbox constant (STEEL_HELICAL_SPRING)",
                  "storage.ratio": "ratio of the constants",
                  "storage.energy_4m": msim + ": model's band term at peak stroke", "storage.robot_se": msim}
        for key, value in design_values(rep).items():
            state.put(key, value, models.get(key, m))
        vt = rep.loads.terminal_velocity
        if at30.stroke_limit_exceeded:
            state.notes.setdefault("design.td_speed_30.7m", []).append(
                f"default conflict: the 30.7 m drop strokes r = {at30.peak_stroke:.4g} m, beyond the default stroke "
                f"limit r_max = {rep.robot.r_max:g} m (an assumption, below the 0.368 m tube; the simulator records "
                "the violation and goes on)")
        x = rep.foot_compression
        v4_of = lambda v_t: float(touchdown_speed(4.0, v_t, rep.robot.g))  # noqa: E731
        state.extras.update(
            tube_density=rep.tube.density, tube_mass_g=1e3 * rep.leg.tube_mass,
            density_for_paper=0.032 * rep.robot.m_total / (rep.tube.cross_section_area * rep.tube.length),
            vt=vt, v4=at4.touchdown_speed, vt_for_7_5=brentq(lambda v_t: v4_of(v_t) - 7.5, 7.6, 100.0),
            m_implied_7_5=1222.0 * x / 7.5**2, m_implied_t=3615.0 * x / vt**2, r4=at4.peak_stroke,
            f4=at4.band_force, e4=at4.stored_energy, m_total=rep.robot.m_total, v30=at30.touchdown_speed,
            f75=rep.loads.reference_leg_force, r30=at30.peak_stroke,
            r_16_6=float(stroke_for_energy(rep.robot.k_spring, rep.robot.r_prestretch, 16.6)),
        )
    return section_done(state, "design", files, lines)


# --------------------------------------------------------------------------
# simulations
# --------------------------------------------------------------------------
def section_simulations(state: RunState) -> SectionResult:
    """Passive drops of R1/R2 at the paper's heights; the contract's passive and C1 hops; a passive series.

    Parameters
    ----------
    state : RunState
        The run's state: settings and output folder; the section records its values and files in it.

    Returns
    -------
    SectionResult
    """
    from mhrtrajopt.studies.calibration import passive_band
    from mhrtrajopt.sim import ConstantReboundThrust, NoThrust, SimulationOptions, simulate

    d = state.section_dir("simulations")
    rows = []
    for name, heights in state.settings.passive_heights.items():
        robot = PRESETS[name]
        for h in heights:
            hop = simulate(robot, NoThrust(), float(h), hops=1).hops[0]
            rows.append([name, float(h), hop.delta_rd, passive_band(float(h)), hop.durations.get("stance"),
                         hop.ledger.residual if hop.ledger else None, hop.failure or "ok"])
            if name == "R2" and h == 4.0:
                state.extras["passive_r2_4m_default"] = 100 * hop.delta_rd
    files = [atomic_write_text(d / "passive_drops.csv", csv_text(with_units(
        ["robot", "drop_height_m", "delta_rd", "paper_band", "stance_s", "ledger_residual_J", "status"],
        {**UNITS, "paper_band": "-"}, suffixes=True), rows))]
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(8.5, 4))
    for name in state.settings.passive_heights:
        sel = [r for r in rows if r[0] == name]
        ax.plot([r[1] for r in sel], [r[2] for r in sel], "o-", label=f"{name} defaults (simulator)")
    hb = np.linspace(0.5, 4.0, 50)
    ax.plot(hb, [passive_band(h) for h in hb], "k--", label="paper's band (text)")
    ax.set_xlabel("drop height h_d [m]")
    ax.set_ylabel("passive height ratio delta_rd [-]")
    ax.grid(alpha=0.3)
    legend_outside(ax)
    finish(fig, title="Passive drops: the height ratio h_r / h_d without thrust")
    files.append(atomic_savefig(fig, d / "passive_drops.png", dpi=100))
    # the model contract's conformance hops (R1, ideal motors) and a passive series from 3.5 m
    ideal = ideal_robot("R1")
    p1 = simulate(ideal, NoThrust(), 1.0).hops[0]
    c1 = simulate(ideal, ConstantReboundThrust(alpha_p=0.6, weight=ideal.weight), 1.0)
    files += list(c1.save(d / "c1_hop_1m").values())
    series = simulate(PRESETS["R1"], NoThrust(), 3.5, hops=4, options=SimulationOptions(output_dt=5e-3))
    files += list(series.save(d / "passive_series_3.5m").values())
    h = c1.hops[0]
    lines = [
        "- Passive drops (defaults): " + "; ".join(f"{r[0]} {r[1]:g} m: {r[2]:.3f} (band {r[3]:.3f})" for r in rows)
        + ". [passive_drops.png](reproduce/simulations/passive_drops.png)",
        f"- Model contract, R1 ideal motors, 1 m: passive delta_rd = {p1.delta_rd:.4f} (contract 0.4553), stance "
        f"{p1.durations['stance']:.4f} s (0.0800); C1 at alpha_p = 60 %: delta_rd = {h.delta_rd:.4f} (1.0954), "
        f"TWR_cyc = {h.twr_cyc:.4f} (0.3478), E_r* = {h.ledger.E_r:.4f} J (4.4938), ledger residual "
        f"{h.ledger.residual:.1e} J.",
        "- Passive series from 3.5 m (R1 defaults, 4 hops): apex heights "
        + ", ".join(f"{v:.3f}" for v in series.heights()) + " m.",
    ]
    state.robots.setdefault("R1-ideal", ideal.to_dict())
    return section_done(state, "simulations", files, lines)


# --------------------------------------------------------------------------
# calibration
# --------------------------------------------------------------------------
def section_calibration(state: RunState) -> SectionResult:
    """The calibration (as ``mhrtrajopt calibrate``) into ``OUT/calibration``; the experiment rows.

    Parameters
    ----------
    state : RunState
        The run's state: settings and output folder; the section records its values and files in it.

    Returns
    -------
    SectionResult
    """
    from mhrtrajopt.studies.calibration_run import run_calibration
    from mhrtrajopt.design.impact import touchdown_speed

    s = state.settings
    out = state.output_dir("calibration")
    results = run_calibration(s.calibration_robots, out=out, robots_dir=None, max_nfev=s.calibration_max_nfev,
                              shown_out=state.out / "calibration", executor=state.pool)
    lines = []
    for res in results:
        name = res.robot_name
        if not res.converged:  # not a calibration: nothing of it goes into the table or later sections
            lines.append(f"- {name}: NOT CONVERGED: {res.stop_reason()} "
                         f"[{name.lower()}_calibration.md](calibration/{name.lower()}_calibration.md)")
            continue
        state.calibrated[name] = res.fitted
        state.calibrations[name] = res
        state.robots[f"{name}-calibrated"] = res.fitted.to_dict()
        model = f"{name} calibrated (b_s {res.values['b_stance']:.3g}, tau_m {res.values['tau_motor']:.3g} s, " \
                f"k_d {res.values['k_drag']:.3g})"
        twr: dict[tuple, float] = {}
        off: dict[tuple, float] = {}
        for row in res.table:
            if row.kind == "experiment":
                key = experiment_key(name, row.criterion, row.alpha_p_pct, row.h_d_m)
                state.put(f"{key}.delta_rd", row.delta_rd_model, model)
                state.put(f"{key}.alpha_r", row.alpha_r_model_pct / 100.0, model)
                state.put(f"{key}.twr_cyc", row.twr_cyc_model_pct / 100.0, model)
                for metric in ("delta_rd", "alpha_r", "twr_cyc"):
                    state.samples[f"{key}.{metric}"] = FITTED
                twr[(row.criterion, row.alpha_p_pct, round(row.h_d_m))] = row.twr_cyc_model_pct / 100
                off[(row.criterion, row.alpha_p_pct, round(row.h_d_m))] = row.twr_cyc_model_pct - row.twr_cyc_paper_pct
            elif row.h_d_m in (0.5, 3.5) and name == "R1" or row.h_d_m == 4.0 and name == "R2":
                state.put(f"passive.ratio_{row.h_d_m:g}m", row.delta_rd_model, model)
                state.samples[f"passive.ratio_{row.h_d_m:g}m"] = FITTED  # a passive-band residual
        if name == "R2":
            for h, a_c1 in ((1, 73.0), (2, 77.0)):
                if ("C1", a_c1, h) in twr and ("C3", 125.0, h) in twr:
                    state.put(f"exp.c1_c3_reduction_{h}m", twr[("C1", a_c1, h)] - twr[("C3", 125.0, h)], model)
                    state.samples[f"exp.c1_c3_reduction_{h}m"] = FITTED  # the difference of two fitted rows
                    state.extras[f"c1_off_{h}m"] = off[("C1", a_c1, h)]
                    state.extras[f"c3_off_{h}m"] = off[("C3", 125.0, h)]
            state.extras["vt_cal_r2"] = res.fitted.terminal_velocity
        if name == "R1":
            vt = res.fitted.terminal_velocity
            state.extras.update(vt_cal=vt, v4_cal=float(touchdown_speed(4.0, vt, res.fitted.g)))
        lines.append(f"- {name}: " + ", ".join(f"{p} = {res.values[p]:.4g} +- {res.sigma[p]:.2g}"
                                                for p in res.parameters)
                     + f"; {res.n_matched}/{res.n_rows} experiment rows within 2 sd; reduced chi^2 "
                     f"{res.reduced_chi2:.3g}; {res.nfev} evaluations. "
                     f"[{name.lower()}_calibration.md](calibration/{name.lower()}_calibration.md)")
    if "validation" in state.chosen and state.calibrations:  # the validation's refits start now, in the background
        from mhrtrajopt.paper.validation import loo_fit, loo_tasks

        state.start("loo", loo_fit, loo_tasks(list(state.calibrations.values()), max_nfev=s.loo_max_nfev)[0])
    files = sorted(p for p in out.glob("*") if p.is_file())
    failed = [r.robot_name for r in results if not r.converged]
    return section_done(state, "calibration", files, lines, status="failed" if failed else "ok",
                 error=f"calibration not converged: {', '.join(failed)}" if failed else None)


# --------------------------------------------------------------------------
# Fig. 2a / 2b
# --------------------------------------------------------------------------
def section_fig2a(state: RunState) -> SectionResult:
    """C1 equilibrium map of the equilibrium robots with ideal motors.

    Parameters
    ----------
    state : RunState
        The run's state: settings and output folder; the section records its values and files in it.

    Returns
    -------
    SectionResult
    """
    from mhrtrajopt.studies.maps import equilibrium_map

    s = state.settings
    m = equilibrium_map(list(s.eq_robots), list(s.eq_alpha_r), ideal_motors=True, **state.parallel(),
                        progress=False)
    files = list(m.save(state.section_dir("fig2a")).values())
    lines = ["```", m.summary(), "```"]
    for name in m.robots():
        c = m.curve(name)
        base = name.removesuffix("-ideal")
        state.robots.setdefault(name, ideal_robot(base).to_dict())
        ok = c["ok"]
        i50, i99 = (next((int(i) for i in np.flatnonzero(np.isclose(c["alpha_r"], a))), None) for a in (0.50, 0.99))
        if base == "R1":
            model = "R1 ideal motors, C1 equilibrium"
            if i50 is not None:
                state.put("fig2a.twr_cyc_50", float(c["twr_cyc"][i50]) if ok[i50] else None, model)
            if i99 is not None:
                state.put("fig2a.height_99", float(c["height"][i99]) if ok[i99] else None, model)
                state.put("fig2a.twr_cyc_99", float(c["twr_cyc"][i99]) if ok[i99] else None, model)
            if ok.any():
                j = int(np.flatnonzero(ok)[-1])
                state.extras.update(r1_eq_max_height=float(c["height"][j]), r1_eq_max_alpha=100 * c["alpha_r"][j])
            if i99 is not None and ok[i99]:
                state.extras.update(r1_eq_99_height=float(c["height"][i99]), r1_eq_99_twr=100 * float(c["twr_cyc"][i99]))
                rec = next((r for r in m.sweep if r.ok and r.inputs["robot"] == name
                            and math.isclose(r.inputs["alpha_r"], 0.99)), None)
                if rec is not None and "stroke_limit" in str(rec.outputs.get("violations", "")):
                    note = (f"default conflict: this equilibrium hop strokes beyond the default stroke limit r_max = "
                            f"{PRESETS['R1'].r_max:g} m (an assumption; the paper's own 30.7 m hop needs r = "
                            f"{state.extras.get('r30', math.nan):.3g} m), recorded as a violation, so the value "
                            "stands but the leg would hit its limit")
                    for key in ("fig2a.height_99", "fig2a.twr_cyc_99"):
                        state.notes.setdefault(key, []).append(note)
        if base == "R2" and i99 is not None and ok[i99]:
            state.extras.update(r2_eq_99_height=float(c["height"][i99]), r2_eq_99_twr=100 * float(c["twr_cyc"][i99]))
    twr = np.concatenate([m.curve(n)["twr_cyc"][m.curve(n)["ok"]] for n in m.robots()])
    if twr.size:
        state.put("fig2a.below_flight", YES[bool(np.all(twr < 1.0))],
                  f"max TWR_cyc over the map {100 * twr.max():.1f} %")
    return section_done(state, "fig2a", files, lines)


def section_fig2b(state: RunState) -> SectionResult:
    """Critical-TWR map of R1 scaled over total mass and body fraction (ideal motors).

    Parameters
    ----------
    state : RunState
        The run's state: settings and output folder; the section records its values and files in it.

    Returns
    -------
    SectionResult
    """
    from mhrtrajopt.studies.maps import critical_map

    s = state.settings
    m = critical_map("R1", list(s.crit_masses), list(s.crit_fractions), ideal_motors=True, **state.parallel(),
                     progress=False)
    files = list(m.save(state.section_dir("fig2b")).values())
    pts = m.points()
    model = "R1 ideal motors scaled by scale_robot, C1, 0.25 m"
    r0 = pts["robot"].inputs["m_total"]
    added = m.inputs["added_mass"]
    state.put("fig2b.added_mass_pct", added / r0, "200 g / m_T of R1")
    lines = ["```", m.summary(), "```"]
    body = next((r for k, r in pts.items() if k.startswith("body")), None)
    leg = next((r for k, r in pts.items() if k.startswith("leg")), None)
    if body is not None and leg is not None and body.ok and leg.ok and pts["robot"].ok:
        f0 = pts["robot"].outputs["thrust_r"]
        d_body, d_leg = body.outputs["thrust_r"] - f0, leg.outputs["thrust_r"] - f0
        state.put("fig2b.body_vs_leg", YES[bool(d_body < d_leg)], f"{model}: +{d_body:.2f} N (body) vs "
                                                                    f"+{d_leg:.2f} N (leg)")
    g = m.grid()
    a = g["alpha_r"]
    if a.shape[0] >= 2 and a.shape[1] >= 2 and np.isfinite(a).all():
        over_fraction = float(np.mean(np.ptp(a, axis=0)))  # at each mass, across fractions
        over_mass = float(np.mean(np.ptp(a, axis=1)))      # at each fraction, across masses
        state.put("fig2b.fraction_vs_mass", YES[bool(over_fraction > over_mass)],
                  f"{model}: mean spread {100 * over_fraction:.1f} pp across m_B/m_T vs {100 * over_mass:.1f} pp "
                  "across m_T")
    return section_done(state, "fig2b", files, lines)


# --------------------------------------------------------------------------
# Fig. 3 / Fig. 7
# --------------------------------------------------------------------------
def _fig3_rows_table(rows: Sequence[dict]) -> list[str]:
    out = ["| h [m] | entry | criterion | alpha_p [%] | alpha_r* [%] | TWR_cyc [%] | status |", "|---|---|---|---|---|---|---|"]
    for r in rows:
        out.append(f"| {r['height_m']:g} | {r['entry']} | {r['criterion']} | {fmt_g(r['alpha_p_pct'], '.1f')} | "
                   f"{fmt_g(r['alpha_r_pct'], '.1f')} | {fmt_g(r['twr_cyc_pct'], '.1f')} | "
                   f"{r['status'] if r['status'] == 'ok' else 'unreachable'} |")
    return out


def section_fig3(state: RunState) -> SectionResult:
    """Prescribed-TWR steady states of R1 with ideal motors (the paper's model).

    Parameters
    ----------
    state : RunState
        The run's state: settings and output folder; the section records its values and files in it.

    Returns
    -------
    SectionResult
    """
    from mhrtrajopt.studies.compare import run_compare

    s = state.settings
    robot = ideal_robot("R1")
    res = run_compare(robot, robot_label="R1-ideal", heights=s.fig3_heights, alpha_p_values=s.fig3_alpha_p,
                      map_alpha_p=list(s.fig3_map_alpha_p), map_heights=list(s.fig3_map_heights),
                      curve_heights=s.fig3_curve_heights)
    files = list(res.save(state.section_dir("fig3")).values())
    model = "R1 ideal motors, steady state"
    by = {(r["height_m"], r["entry"]): r for r in res.fig3}
    c1 = by.get((1.0, "alpha_r*"))
    if c1 is not None:
        state.put("fig3.twr_cyc_1m_c1", c1["twr_cyc_pct"] / 100 if c1["status"] == "ok" else None, model + " (C1)")
        if c1["status"] == "ok":
            state.extras["fig3_alpha_r_1m"] = c1["alpha_r_pct"]
    r90 = by.get((4.0, "90"))
    if r90 is not None:
        state.put("fig3.twr_cyc_4m_90", r90["twr_cyc_pct"] / 100 if r90["status"] == "ok" else None, model + " (C3)")

    def series(h: float, key: str) -> list[float]:
        return [r[key] for r in res.fig3 if r["height_m"] == h and r["status"] == "ok"]

    low = [h for h in (1.0, 2.0, 4.0) if h in s.fig3_heights]
    if low and len(s.fig3_alpha_p) > 1:
        dec = all(np.all(np.diff(series(h, k)) < 0) for h in low for k in ("alpha_r_pct", "twr_cyc_pct"))
        state.put("fig3.decreasing_1_4m", YES[bool(dec)], model + f" at {', '.join(f'{h:g}' for h in low)} m")
    if 8.0 in s.fig3_heights and len(s.fig3_alpha_p) > 2:
        a8 = series(8.0, "alpha_r_pct")
        state.put("fig3.nonmonotonic_8m", YES[bool(np.any(np.diff(a8) > 0))],
                  model + ": alpha_r* [%] " + ", ".join(f"{v:.1f}" for v in a8))
    lines = _fig3_rows_table(res.fig3) + [""] + [f"Note: {n}" for n in res.notes]
    return section_done(state, "fig3", files, lines)


def _accumulation_threshold(rows: Sequence[dict], criterion: str = "C2") -> tuple[float | None, float | None]:
    """Least achieved ``alpha_r*`` [-] where ``delta_rd`` crosses 1 along ``alpha_p``, and its drop height [m]."""
    best, at = None, None
    for h in sorted({r["h_d_m"] for r in rows if r["criterion"] == criterion}):
        sel = sorted((r for r in rows if r["criterion"] == criterion and r["h_d_m"] == h and r["status"] == "ok"),
                     key=lambda r: r["alpha_p_pct"])
        for a, b in zip(sel, sel[1:]):
            if a["delta_rd"] < 1.0 <= b["delta_rd"]:
                w = (1.0 - a["delta_rd"]) / (b["delta_rd"] - a["delta_rd"])
                alpha = (a["alpha_r_pct"] + w * (b["alpha_r_pct"] - a["alpha_r_pct"])) / 100.0
                if best is None or alpha < best:
                    best, at = alpha, float(h)
                break
    return best, at


def section_fig7(state: RunState) -> SectionResult:
    """Height-ratio map (C1, C2) and steady TWR_cyc curves of the calibrated R1 (defaults if not calibrated).

    Parameters
    ----------
    state : RunState
        The run's state: settings and output folder; the section records its values and files in it.

    Returns
    -------
    SectionResult
    """
    from mhrtrajopt.studies.compare import run_compare

    s = state.settings
    robot = state.calibrated.get("R1")
    label = "R1-calibrated" if robot is not None else "R1"
    robot = robot if robot is not None else PRESETS["R1"]
    res = run_compare(robot, robot_label=label, heights=(1.0,), alpha_p_values=("alpha_r*",),
                      map_alpha_p=list(s.fig7_map_alpha_p), map_heights=list(s.fig7_map_heights),
                      curve_heights=s.fig7_curve_heights)
    files = list(res.save(state.section_dir("fig7")).values())
    thr, thr_h = _accumulation_threshold(res.ratio_map)
    if thr_h is not None:
        state.extras["fig7_thr_h"] = thr_h
    state.put("fig7.accumulation_alpha_r", thr, f"{label}, C2 map over h_d {min(s.fig7_map_heights):g}-"
                                                f"{max(s.fig7_map_heights):g} m")
    lines = [f"- {label}: C2 accumulates (delta_rd >= 1) from alpha_r* = {fmt_g(None if thr is None else 100 * thr, '.1f')} "
             f"% on the map grid (alpha_p {100 * min(s.fig7_map_alpha_p):g}-{100 * max(s.fig7_map_alpha_p):g} %, "
             f"{len(s.fig7_map_alpha_p)} values; h_d {len(s.fig7_map_heights)} values).",
             "- Steady states (TWR_cyc [%] at alpha_r* [%]): " + "; ".join(
                 f"{r['criterion']}{'' if r['alpha_p_pct'] is None or r['criterion'] != 'C3' else ' ' + format(r['alpha_p_pct'], '.0f')}"
                 f" {r['height_m']:g} m: {fmt_g(r['twr_cyc_pct'], '.1f')} at {fmt_g(r['alpha_r_pct'], '.1f')}"
                 for r in res.curves)]
    return section_done(state, "fig7", files, lines)


# --------------------------------------------------------------------------
# Fig. 5
# --------------------------------------------------------------------------
#: The paper's liftoff energy split of its reference touchdown (vertical, horizontal, rotational, lost) [-].
PAPER_IMPACT_SPLIT = (0.35, 0.44, 0.04, 0.17)


def _split_distance(ref) -> float:
    """RMS distance of a liftoff energy split from the paper's 35/44/4/17 % [pp]."""
    got = (ref.vertical, ref.horizontal, ref.rotational, ref.lost)
    return 100 * math.sqrt(sum((a - b) ** 2 for a, b in zip(got, PAPER_IMPACT_SPLIT)) / 4)


def _split_text(ref) -> str:
    return (f"vertical {100 * ref.vertical:.1f} %, horizontal {100 * ref.horizontal:.1f} %, rotational "
            f"{100 * ref.rotational:.2f} %, lost {100 * ref.lost:.1f} % (RMS {_split_distance(ref):.1f} pp from "
            f"35/44/4/17 %); leg angle {math.degrees(abs(ref.liftoff_angle)):.1f} deg, velocity direction "
            f"{math.degrees(ref.velocity_angle):.1f} deg")


def _fig5_verdict(ref, ref0, p_def, p_0, paper_velocity_angle: float) -> str:
    if not (ref.ok and ref0.ok):
        return "  - verdict: a variant did not lift off; the default model is kept."
    d, d0 = _split_distance(ref), _split_distance(ref0)
    closer = d0 < d
    return ("  - verdict: " + (f"b_stance = 0 moves the split towards 35/44/4/17 % (RMS {d0:.1f} pp against {d:.1f} pp) "
                               if closer else f"no variant approaches 35/44/4/17 % (RMS {d0:.1f} pp against {d:.1f} pp) ")
            + f"but not to it: the velocity direction stays at {math.degrees(ref0.velocity_angle):.1f} deg (default "
            f"{math.degrees(ref.velocity_angle):.1f} deg, the paper's split {paper_velocity_angle:.1f} deg), so the "
            "horizontal share stays ahead of the paper's; and without band damping the passive height ratio is "
            f"{p_0['passive.ratio_0.5m']:.3f} at 0.5 m and {p_0['passive.ratio_3.5m']:.3f} at 3.5 m against the "
            f"paper's measured about 0.50 and 0.35 (defaults {p_def['passive.ratio_0.5m']:.3f} and "
            f"{p_def['passive.ratio_3.5m']:.3f}). The evidence does not support a change: the default model is kept.")


def section_fig5(state: RunState) -> SectionResult:
    """Impact map of R1, the paper's reference touchdown (6 m/s, 10 deg) and contact variants.

    Parameters
    ----------
    state : RunState
        The run's state: settings and output folder; the section records its values and files in it.

    Returns
    -------
    SectionResult
    """
    from mhrtrajopt.paper.evaluators import IMPACT_ANGLE, IMPACT_SPEED, impact_values, passive_values
    from mhrtrajopt.control.impact_map import impact_map, stance_from_touchdown

    s = state.settings
    robot = PRESETS["R1"]
    imap = impact_map(robot, list(s.impact_angles), list(s.impact_speeds), workers=s.workers)
    files = list(imap.save(state.section_dir("fig5")).values())
    ref = stance_from_touchdown(robot, IMPACT_ANGLE, IMPACT_SPEED)
    # contact variant within existing parameters: the paper puts its damping force F_sd in the body-leg
    # contact (its K_bl spring at the stop), not along the band stroke; the plastic stop is the fully
    # damped limit of that contact, so b_stance = 0 moves all stance damping into the stop
    ref0 = stance_from_touchdown(robot.replace(b_stance=0.0), IMPACT_ANGLE, IMPACT_SPEED)
    model = "R1 defaults, simulated touchdown-stance-liftoff"
    paper_velocity_angle = math.degrees(math.atan(math.sqrt(PAPER_IMPACT_SPLIT[1] / PAPER_IMPACT_SPLIT[0])))
    state.extras.update(I0=robot.I_0, imp_paper_vel=paper_velocity_angle)
    if ref.ok:
        ke_td = 0.5 * robot.m_total * IMPACT_SPEED**2
        state.extras.update(imp_omega_lo=math.sqrt(2 * ref.rotational * ke_td / robot.I_0),
                            imp_td=100 * ref.touchdown_loss, imp_lo=100 * ref.liftoff_loss,
                            imp_vel=math.degrees(ref.velocity_angle), imp_dist=_split_distance(ref))
        for key, value in impact_values(ref).items():
            state.put(key, value, model)
    if ref0.ok:
        state.extras.update(imp_lo0=math.degrees(abs(ref0.liftoff_angle)), imp_v0=100 * ref0.vertical,
                            imp_h0=100 * ref0.horizontal, imp_r0=100 * ref0.rotational, imp_l0=100 * ref0.lost,
                            imp_dist0=_split_distance(ref0))
    p_def = passive_values(robot, (0.5, 3.5))
    p_0 = passive_values(robot.replace(b_stance=0.0), (0.5, 3.5))
    state.extras.update(pas0_05=p_0["passive.ratio_0.5m"] or math.nan, pas0_35=p_0["passive.ratio_3.5m"] or math.nan)
    lines = [
        f"- 6 m/s, 10 deg: liftoff angle {math.degrees(ref.liftoff_angle):.1f} deg, required friction "
        f"{ref.mu_required:.3f}; liftoff energy: vertical {100 * ref.vertical:.1f} %, horizontal "
        f"{100 * ref.horizontal:.1f} %, rotational {100 * ref.rotational:.2f} %, rest {100 * ref.lost:.1f} % "
        f"(dissipated {100 * ref.dissipated:.1f} %, potential {100 * ref.potential:.1f} %; balance residual "
        f"{100 * ref.balance_residual:.1e} %)." if ref.ok else f"- 6 m/s, 10 deg: no liftoff ({ref.failure})",
        "- **Which angle.** The paper's Fig. 5 draws the 'LO angle' beside the touchdown angle, which is the leg's "
        "deviation from vertical; its own split (35 % vertical, 44 % horizontal) puts the velocity at "
        f"atan(sqrt(44/35)) = {paper_velocity_angle:.1f} deg from vertical, not 45 deg. So the paper's 45 deg is "
        "read as the leg angle at liftoff, and the table compares the toolbox's leg angle"
        + (f" ({math.degrees(abs(ref.liftoff_angle)):.1f} deg; its velocity direction is "
           f"{math.degrees(ref.velocity_angle):.1f} deg)." if ref.ok else "."),
        f"- Touchdown impact alone (the model's touchdown map): {100 * ref.touchdown_loss:.1f} % of the touchdown "
        f"energy; the liftoff map (body on its stop): {100 * ref.liftoff_loss:.1f} %.",
        "- **Contact variants** (the paper's description: a plastic foot contact with 'high damping in the "
        "foot-ground interface', a body-leg contact spring K_bl with damping F_sd at the stop):",
        f"  - default (band damping b_stance = {robot.b_stance:g} N s/m, plastic stop): {_split_text(ref)}."
        if ref.ok else "  - default: no liftoff",
        "  - damping in the stop instead of the band (b_stance = 0; an existing parameter, no new dynamics): "
        + (_split_text(ref0) + "." if ref0.ok else f"no liftoff ({ref0.failure})."),
        "  - partially elastic liftoff (restitution e at the stop): not added to the model, because it cannot "
        "change the three shares. The stop is an internal impact between body and leg: the model's liftoff map "
        "keeps the centre-of-mass velocity and theta' (the model contract), so any e in [0, 1] returns at most "
        f"e^2 x {100 * ref.liftoff_loss:.1f} % to the body-leg vibration and none to the vertical, horizontal or "
        "rotational share.",
        "  - a compliant foot: the paper itself assumes the foot's high damping dissipates the leg's impact before "
        "the body loads it, which is the plastic touchdown map; the toolbox's touchdown takes "
        f"{100 * ref.touchdown_loss:.1f} % against the paper's 17 % 'losses in foot contact'.",
        _fig5_verdict(ref, ref0, p_def, p_0, paper_velocity_angle),
        f"- Map: {len(s.impact_angles)} angles x {len(s.impact_speeds)} speeds.",
    ]
    return section_done(state, "fig5", files, lines)


# --------------------------------------------------------------------------
# optimiser
# --------------------------------------------------------------------------
def section_frontier(state: RunState) -> SectionResult:
    """Optimal TWR_cyc over height and thrust limit (R1, motor lag), against the best prescribed strategy.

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
    m = frontier_map("R1", s.frontier_heights, s.frontier_alphas, compare=s.frontier_compare, **state.parallel(),
                     progress=False)
    files = list(m.save(state.section_dir("frontier")).values())
    lines = ["| alpha_max [%] | h [m] | optimal TWR_cyc [%] | best prescribed | its TWR_cyc [%] | saving [%] |",
             "|---|---|---|---|---|---|"]
    for rec in m.sweep:
        o = rec.outputs if rec.ok else {}
        best = (f"{o.get('best_criterion')} {100 * o['best_alpha_p']:.0f} %" if o.get("best_alpha_p") is not None
                else "-")
        lines.append(f"| {100 * rec.inputs['alpha_max']:.0f} | {rec.inputs['height']:g} | "
                     f"{fmt_g(None if 'twr_cyc_opt' not in o else 100 * o['twr_cyc_opt'], '.2f')} | {best} | "
                     f"{fmt_g(None if o.get('twr_cyc_best') is None else 100 * o['twr_cyc_best'], '.2f')} | "
                     f"{fmt_g(o.get('saving_pct'), '.1f')} |" + ("" if rec.ok else f" failed: {rec.reason}"))
    return section_done(state, "frontier", files, lines)


def _solve_one(args: tuple[str, str, bool]) -> tuple[int, str]:
    import contextlib
    import io

    from mhrtrajopt.ocp.solve_file import solve_problem_file

    path, out, compare = args
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        code = solve_problem_file(path, out=out, animation=False, compare=compare)
    return code, buf.getvalue()


def _ocp_jobs(state: RunState, d: Path) -> list[tuple[str, str, bool]]:
    """``(problem file, output folder, compare)`` of each shipped problem, its outputs in ``d``."""
    s = state.settings
    jobs = []
    for name in s.ocp_problems:
        path = state.problems_dir / f"{name}.toml"
        if not path.is_file():
            raise FileNotFoundError(f"problem file {str(path)!r} does not exist")
        jobs.append((str(path), str(d / name), s.ocp_compare))
    return jobs


def start_ocp(state: RunState, stage: Path) -> None:
    """Hand the shipped problems to the run's background pool when the run begins (:func:`section_ocp` collects).

    Parameters
    ----------
    state : RunState
        The run's state (its ``background`` pool).
    stage : Path
        The section's staging folder (the outputs go where :func:`section_ocp` would write them).
    """
    if state.problems_dir is None:
        return
    try:
        jobs = _ocp_jobs(state, stage / "reproduce" / "ocp")
    except FileNotFoundError:  # the section reports it when it runs
        return
    state.start("ocp", _solve_one, jobs)


def section_ocp(state: RunState) -> SectionResult:
    """``mhrtrajopt solve`` on the shipped problem files (no animation).

    Parameters
    ----------
    state : RunState
        The run's state: settings and output folder; the section records its values and files in it.

    Returns
    -------
    SectionResult
    """
    import json
    import multiprocessing

    s = state.settings
    if state.problems_dir is None:
        return section_done(state, "ocp", [], ["- skipped: no `problems/` folder (run from the repository checkout)"],
                     status="skipped")
    d = state.section_dir("ocp")
    jobs = _ocp_jobs(state, d)
    if state.pool is not None or "ocp" in state.pending:  # started with the run, or the run's pool
        codes = state.collect("ocp", _solve_one, jobs)
    elif s.workers > 1 and len(jobs) > 1:
        with ProcessPoolExecutor(max_workers=s.workers, mp_context=multiprocessing.get_context("spawn")) as pool:
            codes = list(pool.map(_solve_one, jobs))
    else:
        codes = [_solve_one(j) for j in jobs]
    lines = ["| problem | status | TWR_cyc [%] | alpha_r* [%] | electrical energy [J] | apex error [mm] | best "
             "prescribed TWR_cyc [%] |", "|---|---|---|---|---|---|---|"]
    files: list[Path] = []
    for (path, out, _), (code, _text) in zip(jobs, codes):
        out = Path(out)
        files += [p for p in out.glob("*") if p.is_file()]
        name = Path(path).stem
        sol_file = out / "solution.json"
        if code != 0 or not sol_file.is_file():
            lines.append(f"| {name} | failed | - | - | - | - | - |")
            continue
        sol = json.loads(sol_file.read_text())
        m, v = sol["metrics"], sol.get("verification") or {}
        cmp_file = out / "comparison.json"
        best = json.loads(cmp_file.read_text()).get("best") if cmp_file.is_file() else None
        lines.append(f"| {name} | {sol['status']} | {100 * m['twr_cyc']:.2f} | "
                     f"{', '.join(f'{100 * a:.1f}' for a in m['alpha_r'])} | {m['electrical_energy']:.2f} | "
                     f"{fmt_g(1e3 * v.get('max_apex_height_error', math.nan), '.3f')} | "
                     f"{'-' if not best else format(100 * best['twr_cyc'], '.2f') + ' (' + best['criterion'] + ')'} |")
    failed = [Path(j[0]).stem for j, (c, _) in zip(jobs, codes) if c != 0]
    return section_done(state, "ocp", files, lines, status="failed" if failed else "ok",
                 error=f"failed: {', '.join(failed)}" if failed else None)


def section_control(state: RunState) -> SectionResult:
    """``mhrtrajopt tune`` with the default specification on R1 (C1 and the optimal schedule as feed-forward).

    Parameters
    ----------
    state : RunState
        The run's state: settings and output folder; the section records its values and files in it.

    Returns
    -------
    SectionResult
    """
    from mhrtrajopt.control import default_spec, design_controller
    from mhrtrajopt.ocp import HopProblem, solve

    s = state.settings
    spec = default_spec()
    if s.quick:  # the whole pipeline on C1 alone, one command, short robustness flights (the tests' run)
        spec = spec.with_verification(feedforwards=("C1",), commands=(spec.verification.drop_height,))
        spec = spec.replace(robustness=dataclasses.replace(spec.robustness, hops=s.tune_hops))
        optimal = None
    else:
        optimal = solve(HopProblem(kind="periodic", robot=PRESETS["R1"], height=spec.verification.drop_height,
                                   name=f"periodic_{spec.verification.drop_height:g}m"))
    report = design_controller(PRESETS["R1"], spec, hops=s.tune_hops, workers=s.workers, optimal=optimal)
    files = list(report.save(state.section_dir("control")).values())
    lines = ["```", report.summary(), "```"]
    lags = sorted(spec.robustness.motor_lag)
    outside = {n: r.tau_motor for n, r in state.calibrated.items() if not lags[0] <= r.tau_motor <= lags[-1]}
    if outside:
        lines += ["", f"Default conflict: the robustness set's motor lags ({1e3 * lags[0]:g}-{1e3 * lags[-1]:g} ms, "
                      f"nominal {1e3 * PRESETS['R1'].tau_motor:g} ms) do not include the lags the calibration to the "
                      "paper's experiment table gives (" + ", ".join(f"{n} {1e3 * t:.0f} ms" for n, t in outside.items())
                  + "), so this verdict is for the default robot, not for the lag the paper's rows imply."]
    return section_done(state, "control", files, lines, status="ok" if report.status == "ok" else "failed",
                 error=None if report.status == "ok" else f"controller status {report.status}")
