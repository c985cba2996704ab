"""Text, tables and figures of a :class:`~mhrtrajopt.design.sizing.DesignReport`.

* :func:`summary_text`: the design numbers for the terminal (SI, with g's and
  percent labelled);
* :func:`plot_leg`, :func:`plot_loads`, :func:`plot_storage`: the three figures
  (scaling of the buckling load and mass; touchdown speed, leg load and safety
  factor over drop height up to terminal velocity; band energy and force over
  stroke with strain, stroke and energy per hop height, specific energies);
* :func:`save_design`: ``design.json``, ``design_strokes.csv``,
  ``design_scaling.csv``, ``design.md`` and the PNG figures, all written atomically.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Sequence

import numpy as np

from mhrtrajopt.display import with_units
from mhrtrajopt.io import atomic_savefig, atomic_write_json, atomic_write_text, csv_text, pyplot
from mhrtrajopt.plotting import finish, legend_outside, styled

__all__ = ["summary_text", "plot_leg", "plot_loads", "plot_storage", "save_design", "rows_csv"]



def rows_csv(rows: Sequence[dict[str, Any]]) -> str:
    """Rows (dicts with the same keys) as CSV text (:func:`mhrtrajopt.io.csv_text`: floats with 10 digits).

    The header carries the units (:func:`mhrtrajopt.display.with_units` with the keys' unit suffixes):
    ``hop_height_m`` is written ``hop_height [m]``, ``band_strain`` ``band_strain [-]``.

    Parameters
    ----------
    rows : sequence of dict
        The rows; the first one's keys are the header.

    Returns
    -------
    str
        The CSV text (empty without rows).
    """
    if not rows:
        return ""
    keys = list(rows[0])
    return csv_text(with_units(keys, suffixes=True), [[r[k] for k in keys] for r in rows])


def summary_text(report) -> str:
    """The design numbers of ``report`` as text (the ``mhrtrajopt design`` printout).

    Parameters
    ----------
    report : DesignReport
        The design analysis.

    Returns
    -------
    str
    """
    rob, leg, loads, st = report.robot, report.leg, report.loads, report.storage
    t = report.tube
    lines = [
        f"design of {report.robot_label} (m_T = {rob.m_total:.4g} kg, m_B = {rob.m_body:.4g} kg, "
        f"m_L = {rob.m_leg:.4g} kg, K_s = {rob.k_spring:.4g} N/m, r_sp = {rob.r_prestretch:.4g} m, "
        f"r_max = {rob.r_max:.4g} m)",
        "",
        f"leg tube: E = {t.youngs_modulus / 1e9:.4g} GPa, OD = {1e3 * t.outer_diameter:.4g} mm, "
        f"wall = {1e3 * t.wall_thickness:.4g} mm, L = {1e3 * t.length:.4g} mm, K = {t.length_factor:g}, "
        f"rho = {t.density:.4g} kg/m^3",
        f"  Euler buckling load P_cr = {leg.critical_buckling_load:.1f} N; tube mass "
        f"{1e3 * leg.tube_mass:.2f} g = {100 * leg.tube_mass_fraction:.2f} % of the robot",
        "  scaling (R_CBF = P_cr / P_cr0, R_m = m / m0):",
        f"  {'kind':>10} {'g_OD':>6} {'g_T':>6} {'g_L':>6} {'R_CBF':>7} {'R_m':>6} {'P_cr [N]':>9}",
    ]
    for r in report.scaling:
        lines.append(f"  {r.kind:>10} {r.gamma_od:6.3g} {r.gamma_t:6.3g} {r.gamma_l:6.3g} "
                     f"{r.R_CBF:7.3f} {r.R_m:6.3f} {r.P_cr:9.1f}")
    vt = loads.terminal_velocity
    lines += [
        "",
        f"touchdown loads (foot compression {1e3 * report.foot_compression:.3g} mm, leg mass "
        f"{1e3 * rob.m_leg:.4g} g):",
        f"  at {loads.reference_speed:.3g} m/s: {loads.reference_deceleration_g:.1f} g, "
        f"{loads.reference_leg_force:.1f} N, safety factor {loads.reference_safety_factor:.3f}"
        + (f" (reached by a {loads.reference_speed_drop_height:.3g} m drop)"
           if loads.reference_speed_drop_height is not None else ""),
    ]
    if vt is not None:
        lines.append(f"  terminal velocity {vt:.4g} m/s: {loads.terminal_deceleration_g:.1f} g, "
                     f"{loads.terminal_leg_force:.1f} N, safety factor {loads.terminal_safety_factor:.4f} "
                     f"({'survives' if loads.survives_terminal_velocity else 'BUCKLES'} at terminal velocity)")
    else:
        lines.append("  no drag (k_drag = 0): no terminal velocity; the load grows without bound with drop height")
    if loads.buckling_drop_height is not None:
        lines.append(f"  the Euler load is reached by a {loads.buckling_drop_height:.4g} m drop")
    lines += [
        "",
        f"energy storage (band rest length {1e3 * report.band_rest_length:.4g} mm: {report.band_rest_length_source}):",
        f"  band {st.band_specific_energy:.1f} J/kg vs {st.steel_material} "
        f"{st.steel_specific_energy:.4g} J/kg: {st.band_over_steel:.2f}x",
        f"  at a {st.reference_hop_height:g} m hop (simulator): stroke {st.reference_stroke:.4f} m, "
        f"{st.reference_stored_energy:.2f} J stored, robot specific energy "
        f"{st.robot_specific_energy:.2f} J/kg, band strain {st.reference_strain:.3g}",
        f"  to store it: {1e3 * st.band_mass_for_reference:.3g} g of band (at its tested specific energy) or "
        f"{1e3 * st.steel_spring_mass_for_reference:.3g} g of optimal steel spring",
        f"  at the stroke limit r_max = {rob.r_max:g} m: {st.energy_at_r_max:.2f} J "
        f"({st.robot_specific_energy_at_r_max:.2f} J/kg), band force {st.force_at_r_max:.1f} N, "
        f"strain {st.strain_at_r_max:.3g}; pre-stretch strain {st.prestretch_strain:.3g}",
        "",
        "passive drops (simulator): stroke, stored energy and loads per hop height",
        f"  {'h [m]':>6} {'r [m]':>7} {'E [J]':>6} {'F_band [N]':>10} {'body [g]':>8} {'F_y max [N]':>11} "
        f"{'strain':>6} {'v_td [m/s]':>10} {'leg [g]':>7} {'F_leg [N]':>9} {'SF':>6}  flags",
    ]
    for p in report.strokes:
        flags = ", ".join(p.violations) + (f" (ended: {p.failure})" if p.failure else "")
        lines.append(f"  {p.hop_height:6.3g} {p.peak_stroke:7.4f} {p.stored_energy:6.2f} {p.band_force:10.1f} "
                     f"{p.body_load_g:8.1f} {p.peak_ground_force:11.1f} {p.band_strain:6.3f} "
                     f"{p.touchdown_speed:10.3f} {p.leg_deceleration_g:7.0f} {p.leg_force:9.0f} "
                     f"{p.safety_factor:6.3f}  {flags}")
    return "\n".join(lines)


@styled
def plot_leg(report):
    """Buckling-load and mass scaling of the leg tube (returns the figure).

    Parameters
    ----------
    report : DesignReport
        The design analysis.

    Returns
    -------
    matplotlib.figure.Figure
        The titled figure.
    """
    from mhrtrajopt.design.leg import buckling_ratio, equal_mass_buckling_ratio, mass_ratio

    plt = pyplot()
    tube = report.tube
    fig, (ax, ax2) = plt.subplots(1, 2, figsize=(12, 5.6))
    g = np.linspace(1.0, 2.5, 61)
    ax.plot(g, buckling_ratio(tube, g), "-", color="tab:blue", label="R_CBF, wall and length fixed")
    ax.plot(g, mass_ratio(tube, g), "--", color="tab:blue", label="R_m, wall and length fixed")
    ax.plot(g, equal_mass_buckling_ratio(tube, g), "-", color="tab:green", label="R_CBF at equal mass (wall thinned)")
    rows = [r for r in report.scaling if r.kind == "diameter"]
    ax.plot([r.gamma_od for r in rows], [r.R_CBF for r in rows], "o", color="tab:blue")
    ax.plot([r.gamma_od for r in rows], [r.R_m for r in rows], "s", color="tab:blue", mfc="none")
    ax.set_xlabel("outer-diameter scale factor gamma_OD [-]")
    ax.set_ylabel("ratio to the reference tube [-]")
    ax.set_title(f"P_cr = {tube.critical_buckling_load:.0f} N at gamma = 1 "
                 f"({1e3 * tube.outer_diameter:g} x {1e3 * tube.wall_thickness:g} mm, L = {1e3 * tube.length:g} mm)",
                 fontsize=9)
    legend_outside(ax, where="below", ncol=1)
    g_l = np.linspace(0.5, 1.5, 51)
    ax2.plot(g_l, buckling_ratio(tube, gamma_l=g_l), "-", color="tab:red", label="R_CBF over length scale gamma_L")
    g_t = np.linspace(0.25, min(2.0, 0.499 * tube.outer_diameter / tube.wall_thickness), 51)
    ax2.plot(g_t, buckling_ratio(tube, gamma_t=g_t), "-", color="tab:purple", label="R_CBF over wall scale gamma_T")
    ax2.plot(g_t, mass_ratio(tube, gamma_t=g_t), "--", color="tab:purple", label="R_m over wall scale gamma_T")
    ax2.set_xlabel("scale factor [-]")
    ax2.set_ylabel("ratio to the reference tube [-]")
    ax2.set_yscale("log")
    ax2.grid(alpha=0.3, which="both")
    ax2.set_title("length and wall scaling")
    legend_outside(ax2, where="below", ncol=1)
    return finish(fig, title=f"Leg tube scaling ({report.robot_label})",
                  caption="R_CBF: the tube's Euler buckling load over the reference tube's; R_m: its mass over the "
                          "reference's. Markers: the scaled tubes of design_scaling.csv.")


@styled
def plot_loads(report):
    """Touchdown speed, peak leg load and safety factor over drop height (returns the figure).

    Parameters
    ----------
    report : DesignReport
        The design analysis.

    Returns
    -------
    matplotlib.figure.Figure
        The titled figure.
    """
    plt = pyplot()
    c = report.loads.curve
    vt = report.loads.terminal_velocity
    p_cr = report.loads.critical_buckling_load
    pts = report.strokes
    fig, axes = plt.subplots(1, 3, figsize=(15, 5.6))
    ax = axes[0]
    ax.plot(c.drop_height, c.touchdown_speed, "-", color="tab:blue", label="quadratic drag (formula)")
    ax.plot([p.hop_height for p in pts], [p.touchdown_speed for p in pts], "o", color="tab:orange", ms=4,
            label="simulator (passive drops)")
    if vt is not None:
        ax.axhline(vt, color="k", ls=":", label=f"terminal velocity {vt:.3g} m/s")
    ax.set_xlabel("drop height (apex foot clearance) [m]")
    ax.set_ylabel("touchdown speed [m/s]")
    ax.set_title("touchdown speed")
    legend_outside(ax, where="below", ncol=1)
    ax = axes[1]
    ax.plot(c.drop_height, c.leg_force, "-", color="tab:red", label="peak leg force m_L v^2 / x")
    ax.axhline(p_cr, color="k", ls="--", label=f"Euler buckling load {p_cr:.0f} N")
    ax.set_xlabel("drop height [m]")
    ax.set_ylabel("peak axial leg force [N]")
    sec = ax.twinx()
    sec.set_ylim(np.array(ax.get_ylim()) / (report.robot.m_leg * report.robot.g))
    sec.set_ylabel("peak leg deceleration [g]")
    legend_outside(ax, where="below", ncol=1)
    ax.set_title(f"peak leg force (foot compression {1e3 * report.foot_compression:g} mm)")
    ax = axes[2]
    mask = c.drop_height > 0
    ax.plot(c.drop_height[mask], c.safety_factor[mask], "-", color="tab:green")
    ax.axhline(1.0, color="k", ls="--", label="safety factor 1 (buckling)")
    if report.loads.terminal_safety_factor is not None:
        ax.axhline(report.loads.terminal_safety_factor, color="tab:green", ls=":",
                   label=f"at terminal velocity: {report.loads.terminal_safety_factor:.3f}")
    ax.set_yscale("log")
    ax.set_xlabel("drop height [m]")
    ax.set_ylabel("buckling safety factor P_cr / F_leg [-]")
    ax.grid(alpha=0.3, which="both")
    ax.set_title("buckling safety factor")
    legend_outside(ax, where="below", ncol=1, min_entries=1)
    return finish(fig, title=f"Touchdown loads on the leg ({report.robot_label})")


@styled
def plot_storage(report):
    """Band energy and force over stroke, stroke and energy per hop height, specific energies.

    Parameters
    ----------
    report : DesignReport
        The design analysis.

    Returns
    -------
    matplotlib.figure.Figure
        The titled figure.
    """
    plt = pyplot()
    st, rob = report.storage, report.robot
    c = st.curve
    pts = report.strokes
    fig, axes = plt.subplots(1, 3, figsize=(15, 5.8))
    ax = axes[0]
    ax.plot(c.stroke, c.energy, "-", color="tab:blue", label="band energy beyond pre-stretch")
    ax.plot([p.peak_stroke for p in pts], [p.stored_energy for p in pts], "o", color="tab:orange", ms=4,
            label="peak of passive drops (simulator)")
    ax.axvline(rob.r_max, color="k", ls="--", label=f"stroke limit r_max = {rob.r_max:g} m")
    if st.design_strain_stroke is not None:
        ax.axvline(st.design_strain_stroke, color="tab:red", ls=":",
                   label=f"design strain {st.band_design_strain:g}")
    ax.set_xlabel("stroke r [m]")
    ax.set_ylabel("stored energy [J]")
    sec = ax.twinx()
    sec.plot(c.stroke, c.force, "-", color="tab:gray", lw=0.8)
    sec.set_ylabel("band force K_s (r_sp + r) [N] (grey)")
    top = ax.secondary_xaxis("top", functions=(lambda r: (rob.r_prestretch + r) / report.band_rest_length,
                                                 lambda e: e * report.band_rest_length - rob.r_prestretch))
    top.set_xlabel("band strain [-]")
    legend_outside(ax, where="below", ncol=1)
    ax = axes[1]
    h = [p.hop_height for p in pts]
    ax.plot(h, [p.peak_stroke for p in pts], "o-", color="tab:blue", label="peak stroke")
    ax.axhline(rob.r_max, color="k", ls="--", label="r_max")
    ax.set_xscale("log")
    ax.set_xlabel("hop height (passive drop) [m]")
    ax.set_ylabel("peak stroke r [m]")
    sec = ax.twinx()
    sec.plot(h, [p.stored_energy for p in pts], "s--", color="tab:orange", ms=4)
    sec.set_ylabel("stored energy [J] (orange)")
    ax.grid(alpha=0.3, which="both")
    ax.set_title("passive drops")
    legend_outside(ax, where="below", ncol=1)
    ax = axes[2]
    labels = ["elastomer\nband", "steel\nhelical\nspring", f"robot at\n{st.reference_hop_height:g} m hop",
              "robot at\nr_max"]
    values = [st.band_specific_energy, st.steel_specific_energy, st.robot_specific_energy,
              st.robot_specific_energy_at_r_max]
    ax.bar(range(4), values, color=["tab:blue", "tab:gray", "tab:orange", "tab:orange"])
    ax.set_xticks(range(4), labels, fontsize=8)
    ax.set_yscale("log")
    ax.set_ylabel("specific energy [J/kg]")
    for i, v in enumerate(values):
        ax.text(i, v, f"{v:.4g}", ha="center", va="bottom", fontsize=8)
    ax.set_title(f"band / steel = {st.band_over_steel:.1f}x", fontsize=9)
    return finish(fig, title=f"Energy storage in the leg ({report.robot_label})")


def _markdown(report) -> str:
    return ("# Design analysis: " + report.robot_label + "\n\n"
            f"mhrtrajopt {report.inputs.get('version', '?')}. Regenerate with `mhrtrajopt design --robot "
            f"{report.robot_label}`.\n\n```\n" + summary_text(report) + "\n```\n\n"
            "Figures: `leg_scaling.png`, `touchdown_loads.png`, `energy_storage.png`. Tables: "
            "`design_strokes.csv` (passive drops), `design_scaling.csv` (tube scaling). Everything with the "
            "inputs: `design.json`.\n")


def save_design(report, out: Path, *, dpi: int = 110) -> dict[str, Path]:
    """Write the design's data, text and figures into ``out``, each file atomically.

    The files: ``design.json``, ``design_strokes.csv``, ``design_scaling.csv``,
    ``design.md``, ``leg_scaling.png``, ``touchdown_loads.png`` and
    ``energy_storage.png``.

    Parameters
    ----------
    report : DesignReport
        The design analysis.
    out : pathlib.Path
        Existing directory to write into.
    dpi : int, optional
        Resolution of the PNG figures [dots per inch] (default 110).

    Returns
    -------
    dict of str to pathlib.Path
        The paths written, keyed ``"json"``, ``"strokes_csv"``,
        ``"scaling_csv"``, ``"markdown"``, ``"leg_png"``, ``"loads_png"`` and
        ``"storage_png"``.
    """
    out = Path(out)
    paths = {
        "json": atomic_write_json(out / "design.json", report.to_dict()),
        "strokes_csv": atomic_write_text(out / "design_strokes.csv", rows_csv([p.to_dict() for p in report.strokes])),
        "scaling_csv": atomic_write_text(out / "design_scaling.csv", rows_csv([r.to_dict() for r in report.scaling])),
        "markdown": atomic_write_text(out / "design.md", _markdown(report)),
    }
    for key, plot, name in (("leg_png", plot_leg, "leg_scaling.png"), ("loads_png", plot_loads, "touchdown_loads.png"),
                            ("storage_png", plot_storage, "energy_storage.png")):
        paths[key] = atomic_savefig(plot(report), out / name, dpi=dpi)
    return paths
