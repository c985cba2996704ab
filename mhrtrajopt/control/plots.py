"""Figures of a control design (:class:`~mhrtrajopt.control.design_result.ControlDesignReport`)."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from mhrtrajopt.control.tuning import _fresp
from mhrtrajopt.io import pyplot
from mhrtrajopt.plotting import finish, legend_outside, styled

if TYPE_CHECKING:
    from mhrtrajopt.control.design_result import ControlDesignReport

__all__ = ["plot_bode", "plot_step", "plot_closed_loop", "plot_commands", "run_label", "phase_for_plot"]

#: How the Monte Carlo runs read in legends (their labels in the report are short keys).
_RUN_NAMES = {
    "C1": "C1 feed-forward, tuned gains",
    "C3": "C3 feed-forward, tuned gains",
    "optimal": "optimal schedule, tuned gains and touchdown-angle feedback",
    "C1_poor": "C1 feed-forward, poorly tuned gains (every gain scaled)",
    "optimal_paper": "optimal schedule, the paper's cascade alone",
}
#: The lowest phase a Bode plot shows [deg]; below it the loop delay only winds the phase on.
PHASE_FLOOR_DEG = -720.0


def run_label(label: str) -> str:
    """A Monte Carlo run's key (``"C1_poor"``, ``"optimal_paper"``, ``"C1_commands"``) in words.

    Parameters
    ----------
    label : str
        The run's key in the report: a base key, optionally with the suffix
        ``"_commands"`` (the apex command-sequence run) or ``"@<plant>"`` (the
        run on another plant).

    Returns
    -------
    str
        The legend text; an unknown base key is returned unchanged.
    """
    if label.endswith("_commands"):
        return f"{run_label(label[:-len('_commands')])}, apex command sequence"
    if "@" in label:
        base, plant = label.split("@", 1)
        return f"{run_label(base)} on plant {plant}"
    return _RUN_NAMES.get(label, label)


def phase_for_plot(L: np.ndarray, w: np.ndarray, crossover: float) -> np.ndarray:
    """Unwrapped phase of ``L`` [deg], shifted by whole turns to lie in (-360, 0] at the crossover.

    A loop with a delay winds its phase on without bound as the frequency
    grows; values below :data:`PHASE_FLOOR_DEG` are returned as nan (not drawn).

    Parameters
    ----------
    L : numpy.ndarray
        Complex frequency response of the loop transfer at ``w`` [-].
    w : numpy.ndarray
        The frequencies, increasing [rad/s].
    crossover : float
        The gain crossover frequency [rad/s]; when not finite and positive the
        phase at the first frequency is anchored instead.

    Returns
    -------
    numpy.ndarray
        The phase at ``w`` [deg], nan below :data:`PHASE_FLOOR_DEG`.
    """
    phase = np.degrees(np.unwrap(np.angle(L)))
    at = float(np.interp(np.log(crossover), np.log(w), phase)) if np.isfinite(crossover) and crossover > 0 else \
        float(phase[0])
    phase = phase - 360.0 * np.ceil(at / 360.0)
    return np.where(phase < PHASE_FLOOR_DEG, np.nan, phase)


@styled
def plot_bode(report: "ControlDesignReport"):
    """Bode plots of both loop transfers (discrete and continuous); returns the figure.

    Parameters
    ----------
    report : ControlDesignReport
        The control design report to draw.

    Returns
    -------
    matplotlib.figure.Figure
        The titled figure.
    """
    from mhrtrajopt.control.tuning import continuous_loops

    plt = pyplot()
    fig, axes = plt.subplots(2, 2, figsize=(15.0, 6.8), sharex="col")
    d = report.design
    continuous = continuous_loops(report.robot, report.spec, d)
    models = {"attitude": (d.attitude, continuous["attitude"]), "position": (d.position, continuous["position"])}
    for col, (name, (design, cont)) in enumerate(models.items()):
        w = np.geomspace(design.spec.crossover_min / 50, math.pi * report.spec.sensors.control_rate * 0.999, 1500)
        m = design.metrics
        for model, label, ls in ((design.model, "discrete (1/T = %g Hz)" % report.spec.sensors.control_rate, "-"),
                                 (cont, "continuous (Pade delays)", "--")):
            L = _fresp(model.loop, w)[0, 0]
            axes[0, col].semilogx(w, 20 * np.log10(np.abs(L)), ls=ls, label=label)
            axes[1, col].semilogx(w, phase_for_plot(L, w, m.crossover), ls=ls, label=label)
        axes[0, col].axhline(0.0, color="k", lw=0.6, label="0 dB")
        for a in axes[:, col]:
            a.axvline(m.crossover, color="tab:gray", lw=0.8, ls=":", label=f"crossover {m.crossover:.3g} rad/s")
        axes[1, col].axhline(-180.0, color="k", lw=0.6, label="-180 deg")
        axes[1, col].set_ylim(PHASE_FLOOR_DEG - 20.0, None)
        axes[0, col].set_title(f"{name} loop: phase margin {math.degrees(m.phase_margin):.1f} deg, "
                               f"gain margin {20 * math.log10(m.gain_margin):.1f} dB")
        axes[0, col].set_ylabel("loop gain |L| [dB]")
        axes[1, col].set_ylabel("phase of L [deg]")
        axes[1, col].set_xlabel("frequency [rad/s]")
    for a in axes.ravel():
        legend_outside(a)
    return finish(fig, title="Open-loop transfer L of the tuned attitude and position loops",
                  caption="The phase is shifted by whole turns to lie in (-360, 0] deg at the crossover; at high "
                          f"frequency the sensor and actuation delays wind it on, and values below "
                          f"{PHASE_FLOOR_DEG:g} deg are not drawn.")


@styled
def plot_step(report: "ControlDesignReport"):
    """Step responses of both closed loops (linear model) and the flown attitude steps (simulator).

    Parameters
    ----------
    report : ControlDesignReport
        The control design report to draw.

    Returns
    -------
    matplotlib.figure.Figure
        The titled figure.
    """
    import control

    plt = pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(11, 5.2))
    for ax, design in zip(axes, (report.design.attitude, report.design.position)):
        horizon = 3.0 * design.spec.settling_time_max
        T = np.arange(0.0, horizon, design.model.dt or 1e-3)
        resp = control.step_response(design.model.closed, T=T)
        ax.plot(resp.time, np.ravel(resp.outputs), label="closed loop (linear model)")
        ax.axhspan(0.98, 1.02, color="tab:green", alpha=0.2, label="2 % band")
        ax.axhline(1.0 + design.spec.overshoot_max, color="tab:red", ls=":", label="overshoot limit")
        ax.axvline(design.spec.settling_time_max, color="tab:red", ls="--", label="settling limit")
        m = design.metrics
        ax.set_title(f"{design.name} loop: overshoot {100 * m.overshoot:.1f} %, settling {m.settling_time:.3g} s")
        ax.set_xlabel("time [s]")
        ax.set_ylabel("pitch / pitch_ref [-]" if design.name == "attitude" else "x / x_ref [-]")
    if report.flown is not None:
        for st in report.flown.steps:
            axes[0].plot(st.t, 1.0 - st.theta / st.amplitude, ls="--",
                         label=f"simulator, {math.degrees(st.amplitude):g} deg ({report.flown.shaping.value})")
    if report.durations:
        axes[0].axvline(report.durations["drop"], color="k", lw=0.8, label="drop duration")
    for ax in axes:
        legend_outside(ax, where="below", ncol=2)
    return finish(fig, title="Step responses of the closed loops (reference step of 1)")


@styled
def plot_closed_loop(report: "ControlDesignReport"):
    """Touchdown angles, apex drift and apex heights of the constant-command runs; returns the figure.

    Parameters
    ----------
    report : ControlDesignReport
        The control design report to draw.

    Returns
    -------
    matplotlib.figure.Figure
        The titled figure.
    """
    plt = pyplot()
    fig, (ax1, ax2, ax3) = plt.subplots(1, 3, figsize=(14, 5.8))
    tol = math.degrees(report.spec.verification.touchdown_tolerance)
    for r in report.runs:
        if "@" in r.label or r.label.endswith("_commands"):
            continue
        name = run_label(r.label)
        ax1.plot(np.arange(r.touchdown_angles.size), np.degrees(r.touchdown_angles), marker=".", label=name)
        ax2.plot(np.arange(1, r.apex_x.size + 1), r.apex_x, marker=".", label=name)
        ax3.plot(np.arange(1, r.apex_heights.size + 1), r.apex_heights, marker=".", label=name)
    for sign in (1, -1):
        ax1.axhline(sign * tol, color="tab:red", ls="--", label=f"tolerance +-{tol:g} deg" if sign > 0 else None)
    v = report.spec.verification
    ax3.axhspan(v.drop_height * (1 - v.apex_tolerance), v.drop_height * (1 + v.apex_tolerance), color="tab:green",
                alpha=0.2, label="mean-apex tolerance")
    ax3.axhline(v.drop_height * v.apex_min_fraction, color="tab:red", ls="--", label="lowest apex allowed")
    ax1.set(xlabel="hop number [-]", ylabel="touchdown angle [deg]")
    ax1.set_title("touchdown angle")
    ax2.set(xlabel="apex number [-]", ylabel="apex x position [m]")
    ax2.set_title("horizontal drift")
    ax3.set(xlabel="apex number [-]", ylabel="apex foot clearance [m]")
    ax3.set_title("apex height")
    from matplotlib.ticker import MaxNLocator

    for ax in (ax1, ax2, ax3):
        ax.xaxis.set_major_locator(MaxNLocator(integer=True))
        legend_outside(ax, where="below", ncol=1)
    return finish(fig, title="Closed-loop Monte Carlo: disturbed hops with sensor noise, constant apex command")


@styled
def plot_commands(report: "ControlDesignReport"):
    """Apex heights of the command-sequence runs against the commands; returns the figure.

    Parameters
    ----------
    report : ControlDesignReport
        The control design report to draw.

    Returns
    -------
    matplotlib.figure.Figure
        The titled figure.
    """
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(10, 4.2))
    drawn = False
    for r in report.runs:
        if not r.label.endswith("_commands"):
            continue
        k = np.arange(1, r.apex_heights.size + 1)
        ax.plot(k, r.apex_heights, marker=".", label=run_label(r.label))
        if not drawn:
            ax.step(k, r.commands[:k.size], where="mid", color="k", lw=0.8, label="command")
            drawn = True
    from matplotlib.ticker import MaxNLocator

    ax.set(xlabel="hop number [-]", ylabel="apex foot clearance [m]")
    ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    legend_outside(ax)
    return finish(fig, title="Apex-height command sequence: apex heights against the commanded height")
