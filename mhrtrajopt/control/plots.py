"""Figures of a control design (:class:`~mhrtrajopt.control.report.ControlDesignReport`)."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from mhrtrajopt.control.tuning import _fresp
from mhrtrajopt.io import pyplot

if TYPE_CHECKING:
    from mhrtrajopt.control.report import ControlDesignReport

__all__ = ["plot_bode", "plot_step", "plot_closed_loop", "plot_commands"]


def plot_bode(report: "ControlDesignReport"):
    """Bode plots of both loop transfers (discrete and continuous); returns the figure."""
    from mhrtrajopt.control.report import _continuous_loops

    plt = pyplot()
    fig, axes = plt.subplots(2, 2, figsize=(11, 6.5), sharex="col")
    d = report.design
    continuous = _continuous_loops(report.robot, report.spec, d)
    models = {"attitude": (d.attitude, continuous["attitude"]), "position": (d.position, continuous["position"])}
    for col, (name, (design, cont)) in enumerate(models.items()):
        w = np.geomspace(design.spec.crossover_min / 50, math.pi * report.spec.sensors.control_rate * 0.999, 1500)
        for model, label, ls in ((design.model, "discrete (1/T = %g Hz)" % report.spec.sensors.control_rate, "-"),
                                 (cont, "continuous (Pade)", "--")):
            L = _fresp(model.loop, w)[0, 0]
            axes[0, col].semilogx(w, 20 * np.log10(np.abs(L)), ls=ls, label=label)
            axes[1, col].semilogx(w, np.degrees(np.unwrap(np.angle(L))), ls=ls)
        m = design.metrics
        axes[0, col].axhline(0.0, color="k", lw=0.6)
        axes[0, col].axvline(m.crossover, color="tab:gray", lw=0.6)
        axes[1, col].axhline(-180.0, color="k", lw=0.6)
        axes[0, col].set_title(f"{name} loop: PM {math.degrees(m.phase_margin):.1f} deg, "
                               f"GM {20 * math.log10(m.gain_margin):.1f} dB, wc {m.crossover:.3g} rad/s", fontsize=9)
        axes[0, col].set_ylabel("|L| [dB]")
        axes[1, col].set_ylabel("phase of L [deg]")
        axes[1, col].set_xlabel("frequency [rad/s]")
        axes[0, col].legend(fontsize=8)
    fig.tight_layout()
    return fig


def plot_step(report: "ControlDesignReport"):
    """Step responses of both closed loops (linear model) and the flown attitude steps (simulator)."""
    import control

    plt = pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(11, 4))
    for ax, design in zip(axes, (report.design.attitude, report.design.position)):
        horizon = 3.0 * design.spec.settling_time_max
        T = np.arange(0.0, horizon, design.model.dt or 1e-3)
        resp = control.step_response(design.model.closed, T=T)
        ax.plot(resp.time, np.ravel(resp.outputs), label="closed loop (linear model)")
        ax.axhspan(0.98, 1.02, color="tab:green", alpha=0.2, label="2 % band")
        ax.axhline(1.0 + design.spec.overshoot_max, color="tab:red", ls=":", label="overshoot limit")
        ax.axvline(design.spec.settling_time_max, color="tab:red", ls="--", label="settling limit")
        m = design.metrics
        ax.set_title(f"{design.name}: overshoot {100 * m.overshoot:.1f} %, settling {m.settling_time:.3g} s",
                     fontsize=9)
        ax.set_xlabel("time [s]")
        ax.set_ylabel("pitch / pitch_ref [-]" if design.name == "attitude" else "x / x_ref [-]")
    if report.flown is not None:
        for st in report.flown.steps:
            axes[0].plot(st.t, 1.0 - st.theta / st.amplitude, ls="--",
                         label=f"simulator, {math.degrees(st.amplitude):g} deg ({report.flown.shaping.value})")
    if report.durations:
        axes[0].axvline(report.durations["drop"], color="k", lw=0.8, label="drop duration")
    for ax in axes:
        ax.legend(fontsize=7)
    fig.tight_layout()
    return fig


def plot_closed_loop(report: "ControlDesignReport"):
    """Touchdown angles, apex drift and apex heights of the constant-command runs; returns the figure."""
    plt = pyplot()
    fig, (ax1, ax2, ax3) = plt.subplots(1, 3, figsize=(14, 4))
    tol = math.degrees(report.spec.verification.touchdown_tolerance)
    for r in report.runs:
        if "@" in r.label or r.label.endswith("_commands"):
            continue
        ax1.plot(np.arange(r.touchdown_angles.size), np.degrees(r.touchdown_angles), marker=".", label=r.label)
        ax2.plot(np.arange(1, r.apex_x.size + 1), r.apex_x, marker=".", label=r.label)
        ax3.plot(np.arange(1, r.apex_heights.size + 1), r.apex_heights, marker=".", label=r.label)
    for sign in (1, -1):
        ax1.axhline(sign * tol, color="tab:red", ls="--")
    v = report.spec.verification
    ax3.axhspan(v.drop_height * (1 - v.apex_tolerance), v.drop_height * (1 + v.apex_tolerance), color="tab:green",
                alpha=0.2, label="mean-apex tolerance")
    ax3.axhline(v.drop_height * v.apex_min_fraction, color="tab:red", ls="--", label="lowest apex allowed")
    ax1.set(xlabel="hop", ylabel="touchdown angle [deg]")
    ax1.set_title(f"touchdown angle (tolerance +-{tol:g} deg)", fontsize=9)
    ax2.set(xlabel="apex", ylabel="apex x [m]")
    ax2.set_title("horizontal drift", fontsize=9)
    ax3.set(xlabel="apex", ylabel="apex foot clearance [m]")
    ax3.set_title("apex height", fontsize=9)
    for ax in (ax1, ax2, ax3):
        ax.legend(fontsize=7)
    fig.tight_layout()
    return fig


def plot_commands(report: "ControlDesignReport"):
    """Apex heights of the command-sequence runs against the commands; returns the figure."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(8, 4))
    drawn = False
    for r in report.runs:
        if not r.label.endswith("_commands"):
            continue
        k = np.arange(1, r.apex_heights.size + 1)
        ax.plot(k, r.apex_heights, marker=".", label=r.label)
        if not drawn:
            ax.step(k, r.commands[:k.size], where="mid", color="k", lw=0.8, label="command")
            drawn = True
    ax.set(xlabel="hop", ylabel="apex foot clearance [m]")
    ax.set_title("apex command sequence", fontsize=9)
    ax.legend(fontsize=7)
    fig.tight_layout()
    return fig
