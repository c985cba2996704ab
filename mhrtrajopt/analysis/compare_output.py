"""Files of a strategy comparison: CSV tables, ``compare.json`` and the Fig. 3 / Fig. 7 figures."""

from __future__ import annotations

import csv
import io
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from mhrtrajopt.io import atomic_savefig, atomic_write_json, atomic_write_text, pyplot

__all__ = ["save_compare", "rows_csv", "plot_fig3", "plot_fig7a", "plot_fig7b"]

_EXP_STYLE = {"R1-C2": ("s", "tab:blue"), "R2-C1": ("o", "tab:red"), "R2-C3": ("^", "tab:green")}


def rows_csv(rows: Sequence[dict[str, Any]]) -> str:
    """CSV text of dict rows (columns in order of first appearance; None as an empty field)."""
    columns: list[str] = []
    for row in rows:
        columns += [k for k in row if k not in columns]
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=columns, lineterminator="\n")
    writer.writeheader()
    for row in rows:
        writer.writerow({k: ("" if row.get(k) is None else (repr(float(row[k])) if isinstance(row[k], float)
                                                            else row[k])) for k in columns})
    return buf.getvalue()



def plot_fig3(result) -> Any:
    """Steady ``alpha_r*`` (a) and ``TWR_cyc`` (b) over the prescribed ``alpha_p`` at each height."""
    plt = pyplot()
    rows = result.fig3
    entries = list(dict.fromkeys(r["entry"] for r in rows))
    heights = sorted({r["height_m"] for r in rows})
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.3))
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
        ax.set_xticklabels(["alpha_r* (C1)" if e == "alpha_r*" else e for e in entries])
        ax.set_xlabel("prescribed rebound TWR alpha_p [%] (C3 on-time tuned for the height)")
        ax.set_ylabel(label.split(") ")[1])
        ax.set_title(label, loc="left", fontsize=10)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8, loc="lower left")
    note = ("open markers: alpha_p above the robot's alpha_max = "
            f"{100 * result.robot.alpha_max:.0f} %, computed with the motor thrust limit raised")
    fig.suptitle(f"Prescribed rebound TWR at constant height, {result.robot_label}\n{note}", fontsize=10)
    fig.tight_layout()
    return fig


def _exp_groups(experiments):
    groups: dict[str, list] = {}
    for e in experiments:
        groups.setdefault(f"{e['robot']}-{e['criterion']}", []).append(e)
    return groups


def plot_fig7a(result) -> Any:
    """``delta_rd`` over ``alpha_r*`` and ``h_d`` per criterion with the ``delta_rd = 1`` line and the experiments."""
    plt = pyplot()
    from matplotlib.colors import TwoSlopeNorm

    criteria = list(dict.fromkeys(r["criterion"] for r in result.ratio_map))
    fig, axes = plt.subplots(1, len(criteria), figsize=(5.5 * len(criteria), 4.6), squeeze=False)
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
        for name, pts in _exp_groups(result.experiments).items():
            marker, _ = _EXP_STYLE.get(name, ("D", "k"))
            ax.errorbar([p["alpha_r_pct"] for p in pts], [p["h_d_m"] for p in pts],
                        xerr=[p["alpha_r_sd_pct"] for p in pts], yerr=[p["h_d_sd_m"] for p in pts],
                        fmt="none", ecolor="0.3", elinewidth=0.8)
            ax.scatter([p["alpha_r_pct"] for p in pts], [p["h_d_m"] for p in pts],
                       c=[p["delta_rd"] for p in pts], cmap="RdBu_r", norm=norm, marker=marker,
                       edgecolors="k", s=55, label=f"paper {name}", zorder=3)
        ax.set_xlabel("mean rebound TWR alpha_r* [%]")
        ax.set_ylabel("drop height h_d [m]")
        ax.set_title(f"model {crit}: one hop per (alpha_p, h_d)", fontsize=10)
        ax.legend(fontsize=7, loc="upper left")
        fig.colorbar(cf, ax=ax, label="height ratio delta_rd [-] (red: gains height)")
    fig.suptitle(f"Height-ratio map, {result.robot_label} (periodic apex thrust)", fontsize=10)
    fig.tight_layout()
    return fig


def plot_fig7b(result) -> Any:
    """Steady ``TWR_cyc`` over ``alpha_r*`` per strategy, with the experiments."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6.5, 4.6))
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
    for name, pts in _exp_groups(result.experiments).items():
        marker, colour = _EXP_STYLE.get(name, ("D", "k"))
        ax.errorbar([p["alpha_r_pct"] for p in pts], [p["twr_cyc_pct"] for p in pts],
                    xerr=[p["alpha_r_sd_pct"] for p in pts], yerr=[p["twr_cyc_sd_pct"] for p in pts],
                    fmt=marker, color=colour, mfc="white", label=f"paper {name}")
    ax.set_xlabel("mean rebound TWR alpha_r* [%]")
    ax.set_ylabel("cycle-mean TWR_cyc [%]")
    heights = sorted({r["height_m"] for r in result.curves})
    ax.set_title(f"Steady hopping (delta_rd = 1) at {', '.join(f'{h:g}' for h in heights)} m, "
                 f"{result.robot_label}", fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    return fig


def save_compare(result, out: Path) -> dict[str, Path]:
    """Write ``fig3_prescribed_twr.csv``, ``fig7a_height_ratio_map.csv``, ``fig7b_steady_curves.csv``,
    ``compare.json`` and the three PNG figures into ``out``."""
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

