"""Files of a strategy comparison: CSV tables, ``compare.json`` and the Fig. 3 / Fig. 7 figures."""

from __future__ import annotations

import csv
import io
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from mhrtrajopt.display import with_units
from mhrtrajopt.io import atomic_savefig, atomic_write_json, atomic_write_text, pyplot
from mhrtrajopt.plotting import finish, legend_outside, styled

__all__ = ["save_compare", "rows_csv", "plot_fig3", "plot_fig7a", "plot_fig7b"]

_EXP_STYLE = {"R1-C2": ("s", "tab:blue"), "R2-C1": ("o", "tab:red"), "R2-C3": ("^", "tab:green")}


def rows_csv(rows: Sequence[dict[str, Any]]) -> str:
    """CSV text of dict rows (columns in order of first appearance; None as an empty field).

    The header carries the units (:func:`mhrtrajopt.display.with_units` with the keys' unit suffixes):
    ``height_m`` is written ``height [m]``, ``alpha_p_pct`` ``alpha_p [%]``, ``delta_rd`` ``delta_rd [-]``.

    Parameters
    ----------
    rows : sequence of dict
        The rows; a key missing from a row, or a None value, gives an empty
        field, and floats are written with ``repr`` (every digit).

    Returns
    -------
    str
        The CSV text, header first (a single empty line without rows).
    """
    columns: list[str] = []
    for row in rows:
        columns += [k for k in row if k not in columns]
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(with_units(columns, suffixes=True))
    for row in rows:
        writer.writerow(["" if row.get(k) is None else (repr(float(row[k])) if isinstance(row[k], float) else row[k])
                         for k in columns])
    return buf.getvalue()



@styled
def plot_fig3(result) -> Any:
    """Steady ``alpha_r*`` (a) and ``TWR_cyc`` (b) over the prescribed ``alpha_p`` at each height.

    Parameters
    ----------
    result : CompareResult
        The strategy comparison (:func:`~mhrtrajopt.studies.compare.run_compare`); its ``fig3`` rows
        are drawn.

    Returns
    -------
    matplotlib.figure.Figure
        The titled figure with its caption.
    """
    plt = pyplot()
    rows = result.fig3
    entries = list(dict.fromkeys(r["entry"] for r in rows))
    heights = sorted({r["height_m"] for r in rows})
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.8))
    for key, ax, label in (("alpha_r_pct", axes[0], "a) steady alpha_r* [%]"),
                           ("twr_cyc_pct", axes[1], "b) steady TWR_cyc [%]")):
        for h, colour in zip(heights, plt.cm.viridis(np.linspace(0, 0.9, len(heights)))):
            sel = {r["entry"]: r for r in rows if r["height_m"] == h}
            xs = np.arange(len(entries))
            ys = np.array([np.nan if sel[e][key] is None else sel[e][key] for e in entries], dtype=float)
            ax.plot(xs, ys, "-", color=colour, label=f"h = {h:g} m")
            for x, e, y in zip(xs, entries, ys):
                raised = sel[e].get("thrust_limit_raised")
                ax.plot(x, y, "o", color=colour, mfc="white" if raised else colour)
        ax.set_xticks(np.arange(len(entries)))
        ax.set_xticklabels(["C1" if e == "alpha_r*" else e for e in entries])
        ax.set_xlabel("prescribed rebound thrust-to-weight alpha_p [%]")
        ax.set_ylabel(label.split(") ")[1])
        ax.set_title(label, loc="left")
    legend_outside(axes[1])
    caption = ("Each point is the steady hop (apex to the same apex) at that height. The first entry, C1, thrusts "
               "over the whole rebound at the alpha_p that holds the height (its alpha_r*); the others are C3 "
               "bursts at the prescribed alpha_p, their on-time tuned for the height. Open markers: alpha_p above "
               f"the robot's alpha_max = {100 * result.robot.alpha_max:.0f} %, computed with the motor thrust "
               "limit raised to it.")
    return finish(fig, title=f"Prescribed rebound thrust at constant height ({result.robot_label})",
                  caption=caption)


def _exp_groups(experiments):
    groups: dict[str, list] = {}
    for e in experiments:
        groups.setdefault(f"{e['robot']}-{e['criterion']}", []).append(e)
    return groups


def _experiment_note(result) -> str:
    from mhrtrajopt.model.parameters import paper_robot

    name = paper_robot(result.robot)
    if name is None:
        return ("The paper's experiments are not shown: they were flown on its robots R1 and R2, and this robot "
                "differs from both in the published parameters.")
    return (f"Markers with error bars: the paper's experiments on {name} (mean +- one standard deviation).")


@styled
def plot_fig7a(result) -> Any:
    """``delta_rd`` over ``alpha_r*`` and ``h_d`` per criterion with the ``delta_rd = 1`` line and the experiments.

    Parameters
    ----------
    result : CompareResult
        The strategy comparison (:func:`~mhrtrajopt.studies.compare.run_compare`); its ``ratio_map``
        rows and ``overlaid_experiments`` are drawn.

    Returns
    -------
    matplotlib.figure.Figure
        The titled figure with its caption.
    """
    plt = pyplot()
    from matplotlib.colors import TwoSlopeNorm

    criteria = list(dict.fromkeys(r["criterion"] for r in result.ratio_map))
    fig, axes = plt.subplots(1, len(criteria), figsize=(6.0 * len(criteria) + 1.5, 5.0), squeeze=False)
    norm = TwoSlopeNorm(vmin=0.3, vcenter=1.0, vmax=2.0)
    for ax, crit in zip(axes[0], criteria):
        rows = [r for r in result.ratio_map if r["criterion"] == crit]
        alphas = sorted({r["alpha_p_pct"] for r in rows})
        hs = sorted({r["h_d_m"] for r in rows})
        grid = {(r["alpha_p_pct"], r["h_d_m"]): r for r in rows}
        A = np.array([[grid[(a, h)]["alpha_r_pct"] for a in alphas] for h in hs], dtype=float)
        H = np.array([[h for _ in alphas] for h in hs], dtype=float)
        D = np.array([[grid[(a, h)]["delta_rd"] for a in alphas] for h in hs], dtype=float)
        D = np.ma.masked_invalid(D)
        cf = ax.contourf(A, H, np.clip(D, 0.3, 2.0), levels=np.linspace(0.3, 2.0, 18), cmap="RdBu_r", norm=norm)
        cs = ax.contour(A, H, D, levels=[1.0], colors="k", linewidths=2)
        ax.clabel(cs, fmt={1.0: "delta_rd = 1"}, fontsize=8)
        for name, pts in _exp_groups(result.overlaid_experiments).items():
            marker, _ = _EXP_STYLE.get(name, ("D", "k"))
            ax.errorbar([p["alpha_r_pct"] for p in pts], [p["h_d_m"] for p in pts],
                        xerr=[p["alpha_r_sd_pct"] for p in pts], yerr=[p["h_d_sd_m"] for p in pts],
                        fmt="none", ecolor="0.3", elinewidth=0.8)
            ax.scatter([p["alpha_r_pct"] for p in pts], [p["h_d_m"] for p in pts],
                       c=[p["delta_rd"] for p in pts], cmap="RdBu_r", norm=norm, marker=marker,
                       edgecolors="k", s=55, label=f"paper {name}", zorder=3)
        ax.set_xlabel("mean rebound TWR alpha_r* [%]")
        ax.set_ylabel("drop height h_d [m]")
        ax.set_title(f"model {crit}: one hop per (alpha_p, h_d)")
        fig.colorbar(cf, ax=ax, label="height ratio delta_rd [-] (red: gains height)")
    legend_outside(axes[0, -1], where="below", min_entries=1)
    caption = ("delta_rd = h_r / h_d: the apex height after one hop over the drop height; on the black line "
               "delta_rd = 1 the hop repeats itself. " + _experiment_note(result))
    return finish(fig, title=f"Height-ratio map ({result.robot_label}, thrust from liftoff to apex)",
                  caption=caption)


@styled
def plot_fig7b(result) -> Any:
    """Steady ``TWR_cyc`` over ``alpha_r*`` per strategy, with the experiments.

    Parameters
    ----------
    result : CompareResult
        The strategy comparison (:func:`~mhrtrajopt.studies.compare.run_compare`); its ``curves`` rows
        (those with status ``ok``) and ``overlaid_experiments`` are drawn.

    Returns
    -------
    matplotlib.figure.Figure
        The titled figure with its caption.
    """
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(9.5, 4.8))
    cases = list(dict.fromkeys((r["criterion"], r["alpha_p_pct"] if r["criterion"] == "C3" else None)
                               for r in result.curves))
    colours = {"C1": "tab:red", "C2": "tab:blue", "C3": "tab:green"}
    styles = ["-", "--", ":", "-."]
    n_c3 = 0
    for crit, alpha in cases:
        rows = [r for r in result.curves if r["criterion"] == crit and (crit != "C3" or r["alpha_p_pct"] == alpha)
                and r["status"] == "ok"]
        if not rows:
            continue
        ls = "-"
        if crit == "C3":
            ls = styles[n_c3 % len(styles)]
            n_c3 += 1
        label = f"model {crit}" + (f" at alpha_p = {alpha:g} %" if crit == "C3" else "")
        if any(r.get("thrust_limit_raised") for r in rows):
            label += " (thrust limit raised)"
        ax.plot([r["alpha_r_pct"] for r in rows], [r["twr_cyc_pct"] for r in rows], ls, color=colours[crit],
                marker=".", label=label)
    for name, pts in _exp_groups(result.overlaid_experiments).items():
        marker, colour = _EXP_STYLE.get(name, ("D", "k"))
        ax.errorbar([p["alpha_r_pct"] for p in pts], [p["twr_cyc_pct"] for p in pts],
                    xerr=[p["alpha_r_sd_pct"] for p in pts], yerr=[p["twr_cyc_sd_pct"] for p in pts],
                    fmt=marker, color=colour, mfc="white", label=f"paper {name}")
    ax.set_xlabel("mean rebound TWR alpha_r* [%]")
    ax.set_ylabel("cycle-mean TWR_cyc [%]")
    heights = sorted({r["height_m"] for r in result.curves})
    legend_outside(ax)
    return finish(fig, title=f"Steady hopping (delta_rd = 1) at {', '.join(f'{h:g}' for h in heights)} m "
                             f"({result.robot_label})",
                  caption="TWR_cyc: the thrust impulse over a hop divided by the weight times the hop's duration; "
                          "alpha_r*: the mean thrust-to-weight in the rebound. " + _experiment_note(result))


def save_compare(result, out: Path) -> dict[str, Path]:
    """Write the comparison's CSV tables, ``compare.json`` and its three PNG figures into ``out``.

    The files: ``fig3_prescribed_twr.csv``, ``fig7a_height_ratio_map.csv``,
    ``fig7b_steady_curves.csv``, ``compare.json``, ``fig3_prescribed_twr.png``,
    ``fig7a_height_ratio_map.png`` and ``fig7b_twr_cyc.png``, each written
    atomically (temporary file, then rename).

    Parameters
    ----------
    result : CompareResult
        The strategy comparison (:func:`~mhrtrajopt.studies.compare.run_compare`).
    out : pathlib.Path
        Existing directory to write into.

    Returns
    -------
    dict of str to pathlib.Path
        The paths written, keyed ``"fig3_csv"``, ``"fig7a_csv"``,
        ``"fig7b_csv"``, ``"json"``, ``"fig3_png"``, ``"fig7a_png"`` and
        ``"fig7b_png"``.
    """
    out = Path(out)
    paths = {
        "fig3_csv": atomic_write_text(out / "fig3_prescribed_twr.csv", rows_csv(result.fig3)),
        "fig7a_csv": atomic_write_text(out / "fig7a_height_ratio_map.csv", rows_csv(result.ratio_map)),
        "fig7b_csv": atomic_write_text(out / "fig7b_steady_curves.csv", rows_csv(result.curves)),
        "json": atomic_write_json(out / "compare.json", {
            "inputs": result.inputs, "notes": list(result.notes), "runtime_s": result.runtime,
            "fig3": result.fig3, "fig7a": result.ratio_map, "fig7b": result.curves,
            "experiments": result.experiments}),
    }
    for key, plot, name in (("fig3_png", plot_fig3, "fig3_prescribed_twr.png"),
                            ("fig7a_png", plot_fig7a, "fig7a_height_ratio_map.png"),
                            ("fig7b_png", plot_fig7b, "fig7b_twr_cyc.png")):
        paths[key] = atomic_savefig(plot(result), out / name, dpi=120)
    return paths

