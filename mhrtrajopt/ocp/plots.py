"""Figures of an optimal hop: states and thrusts, ground force against the cone, energy ledger, animation.

Every function returns its matplotlib figure (titled, units on every axis,
legends beside the data, terms explained in a caption), drawn in the style of
:mod:`mhrtrajopt.plotting`.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Callable

import numpy as np

from mhrtrajopt.io import atomic_path, atomic_savefig, pyplot
from mhrtrajopt.plotting import (LEDGER_CAPTION, LEDGER_INPUTS, LEDGER_LOSSES, LEDGER_NAMES, PHASE_COLOURS,
                                 PHASE_NAMES, finish, flat_if_noise, legend_outside, styled)

__all__ = ["plot_states", "plot_ground_force", "plot_ledger", "animation_figure", "save_animation", "save_figures",
           "FIGURE_NAMES", "chatter_note"]

#: The figures :func:`save_figures` writes (``<name>.png``), besides the optional ``hop.gif``.
FIGURE_NAMES = ("states", "ground_force", "ledger")

#: Leg angles [deg] and thrusts [% of weight] that differ from a constant by less than this are numerical noise.
_ANGLE_NOISE_DEG = 1e-6
_THRUST_NOISE_PCT = 1e-6


def _objective_text(solution) -> str:
    """The optimised metric first, TWR_cyc beside it: ``"least electrical energy 52.98 J (TWR_cyc 21.5 %)"``."""
    from mhrtrajopt.ocp.compare import METRICS

    m = solution.metrics
    key = solution.problem.objective.value
    if key not in METRICS:
        return f"objective {key}, TWR_cyc = {100 * m['twr_cyc']:.2f} %"
    label, _, scale, unit = METRICS[key]
    text = f"least {label} = {scale * m[key]:.4g} {unit}"
    return text + ("" if key == "twr_cyc" else f" (TWR_cyc = {100 * m['twr_cyc']:.2f} %)")


def chatter_note(problem) -> str | None:
    """Why the thrust command may switch from point to point (None when a thrust-rate term smooths it).

    Parameters
    ----------
    problem : HopProblem
        The problem solved (its ``objective_terms`` are searched for a ``thrust_rate`` term).

    Returns
    -------
    str or None
        A caption sentence for the thrust plots, or None when the objective
        has a thrust-rate term.
    """
    if any(getattr(t, "name", None) == "thrust_rate" for t in problem.objective_terms):
        return None
    return ("Dotted lines are the thrust commands the optimiser chose at its collocation points. With "
            "thrust_rate_penalty = 0 nothing penalises how fast a command changes, so where the cost hardly "
            "depends on it (e.g. while the motor lag filters it) it may switch from point to point: that is a "
            "property of the optimum, not noise. The actual thrust (solid) is what the robot gets. Set "
            "thrust_rate_penalty > 0 in the problem file for a smooth command.")


def _shade_phases(axes, solution) -> None:
    seen = set()
    for hop in solution.hops:
        for ph in hop:
            for ax in axes:
                ax.axvspan(ph.t[0], ph.t[-1], color=PHASE_COLOURS.get(ph.phase, "0.9"), lw=0, zorder=0,
                           label=PHASE_NAMES.get(ph.phase, ph.phase) if (ax is axes[0] and ph.phase not in seen)
                           else None)
            seen.add(ph.phase)


def _actuators(solution):
    """The optimiser's actuator layout and the model's (U1, U2) -> actuator-forces map."""
    return solution.problem.ocp_description.actuators.layout, solution.robot.model.actuators.command


@styled
def plot_states(solution):
    """Foot height, leg angle, band stretch, vertical speed and the thrusts (U1, U2 and each actuator) over the hop.

    Phases are shaded; solid lines are actual thrusts (after the motor lag),
    dotted ones the optimiser's commands. A quantity that stays constant up
    to numerical noise (the leg angle and U2 of a vertical hop) is drawn flat
    and says so.

    Parameters
    ----------
    solution : OCPSolution
        The optimised hop (or chain of hops).

    Returns
    -------
    matplotlib.figure.Figure
        The titled figure with its caption.
    """
    plt = pyplot()
    layout, command = _actuators(solution)
    several = layout.size > 1
    n = 7 if several else 6
    fig, axes = plt.subplots(n, 1, sharex=True, figsize=(10, 1.55 * n + 1.6))
    ax_h, ax_th, ax_r, ax_v, ax_u1, ax_u2 = axes[:6]
    ax_f = axes[6] if several else None
    W = solution.robot.weight
    _shade_phases(list(axes), solution)
    colours = ("tab:purple", "tab:orange", "tab:cyan")
    for i_hop, hop in enumerate(solution.hops):
        first = i_hop == 0
        for ph in hop:
            lab = first and ph is hop[0]
            ax_h.plot(ph.t, ph.foot_height(solution.robot), "k", label="foot" if lab else None)
            ax_th.plot(ph.t, np.degrees(ph.theta), "k", label="leg angle" if lab else None)
            ax_r.plot(ph.t, 1000 * ph.r, "k", label="band stretch" if lab else None)
            ax_v.plot(ph.t, ph.vy, "k", label="centre of mass" if lab else None)
            ax_u1.plot(ph.t, 100 * ph.U1 / W, "tab:red", label="actual U1" if lab else None)
            ax_u2.plot(ph.t, 100 * ph.U2 / W, "tab:blue", label="actual U2" if lab else None)
            t_c, u1_cmd, u2_cmd = solution.command_thrust(i_hop, ph.phase)
            ax_u1.plot(t_c, 100 * u1_cmd / W, "tab:red", ls=":", lw=0.9, label="command U1" if lab else None)
            ax_u2.plot(t_c, 100 * u2_cmd / W, "tab:blue", ls=":", lw=0.9, label="command U2" if lab else None)
            if ax_f is not None:
                K = ph.t.size
                actual = np.asarray(command.map(K)(ph.U1[None, :], ph.U2[None, :]), dtype=float).reshape(-1, K)
                _, *cmd_rows = solution.commands[i_hop][ph.phase]
                for k, var in enumerate(layout.variables):
                    col = colours[k % len(colours)]
                    ax_f.plot(ph.t, 100 * actual[k] / W, color=col, label=f"actual {var.name}" if lab else None)
                    ax_f.plot(t_c, 100 * np.asarray(cmd_rows[k], dtype=float) / W, color=col, ls=":", lw=0.9,
                              label=f"command {var.name} ({var.description})" if lab else None)
    h0, h1 = solution.problem.start_height, solution.problem.end_height
    if math.isclose(h0, h1):
        ax_h.axhline(h1, color="tab:green", ls="--", lw=0.9, label=f"target apex {h1:g} m")
    else:
        ax_h.axhline(h0, color="tab:green", ls=":", lw=0.9, label=f"starting apex {h0:g} m")
        ax_h.axhline(h1, color="tab:green", ls="--", lw=0.9, label=f"target final apex {h1:g} m")
    ax_h.set_ylabel("foot height\nabove ground [m]")
    ax_th.set_ylabel("leg angle from\nvertical [deg]")
    ax_r.set_ylabel("band stretch\nr [mm]")
    ax_v.set_ylabel("vertical speed\nvy [m/s]")
    ax_u1.set_ylabel("collective thrust\nU1 [% of weight]")
    ax_u2.set_ylabel("differential thrust\nU2 [% of weight]")
    if ax_f is not None:
        ax_f.set_ylabel("thrust of each\nactuator [% of weight]")
    axes[-1].set_xlabel("time since the first apex [s]")
    flat_if_noise(ax_th, noise=_ANGLE_NOISE_DEG, half_span=1.0,
                  note="0 deg throughout (up to numerical noise): the hop is vertical")
    flat_if_noise(ax_u2, noise=_THRUST_NOISE_PCT, half_span=1.0,
                  note="U2 = 0 throughout: nothing tilts the robot")
    for ax in axes:
        legend_outside(ax)
    fig.align_ylabels(axes)
    model_actuators = solution.robot.model.actuators.layout
    if model_actuators.size == 2:
        a, b = model_actuators.names
        caption = (f"U1 = {a} + {b} is the collective thrust of the two motor pairs, U2 = {a} - {b} the "
                   "differential thrust that tilts the robot")
    else:
        caption = (f"U1 is the model's thrust ({'; '.join(v.description for v in model_actuators)}); the model has "
                   "no differential thrust (U2 = 0)")
    caption += (f"; both in % of the weight m_T g = {W:.3g} N. The foot height is the apex foot clearance the "
                "problem targets.")
    note = chatter_note(solution.problem)
    if note:
        caption += " " + note
    return finish(fig, title=f"{solution.problem.name}: optimal hop, {_objective_text(solution)}", caption=caption)


@styled
def plot_ground_force(solution):
    """Stance ground force against the friction cone ``|F_x| <= mu F_y`` (one line pair per hop).

    Parameters
    ----------
    solution : OCPSolution
        The optimised hop (or chain of hops).

    Returns
    -------
    matplotlib.figure.Figure
        The titled figure with its caption.
    """
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(8.5, 4.2))
    mu = solution.robot.mu_friction
    for i, hop in enumerate(solution.hops):
        st = hop[1]
        t = (st.t - st.t[0]) * 1000
        suffix = f", hop {i}" if len(solution.hops) > 1 else ""
        ax.plot(t, st.Fy, "k", label=f"normal force F_y{suffix}")
        ax.plot(t, st.Fx, "tab:blue", label=f"tangential force F_x{suffix}")
        ax.fill_between(t, -mu * st.Fy, mu * st.Fy, color="tab:green", alpha=0.15,
                        label=f"friction cone |F_x| <= mu F_y (mu = {mu:g})" if i == 0 else None)
    ax.set_xlabel("time since touchdown [ms]")
    ax.set_ylabel("ground force on the foot [N]")
    legend_outside(ax)
    return finish(fig, title=f"{solution.problem.name}: ground force in stance",
                  caption="The foot does not slip while the tangential force stays inside the cone.")


@styled
def plot_ledger(solution):
    """The nine ledger terms of each hop, grouped as inputs (thrust work) and losses, with a caption.

    Parameters
    ----------
    solution : OCPSolution
        The optimised hop (or chain of hops).

    Returns
    -------
    matplotlib.figure.Figure
        The titled figure with its caption.
    """
    plt = pyplot()
    from matplotlib.patches import Patch

    fig, ax = plt.subplots(figsize=(9.5, 5.2))
    ledgers = list(solution.ledgers)
    n = len(ledgers)
    keys = list(LEDGER_INPUTS) + list(LEDGER_LOSSES)
    rows = {k: i + (1 if k in LEDGER_LOSSES else 0) for i, k in enumerate(keys)}  # a gap between the groups
    net_row = len(keys) + 2
    height = 0.8 / n
    for j, lg in enumerate(ledgers):
        terms = lg.terms()
        off = (j - (n - 1) / 2) * height
        alpha = 1.0 if j == 0 else 0.55
        for k in keys:
            ax.barh(rows[k] + off, abs(terms[k]), height, color="tab:green" if k in LEDGER_INPUTS else "tab:red",
                    alpha=alpha)
        net = lg.LE_end - lg.LE_start
        ax.barh(net_row + off, net, height, color="0.45", alpha=alpha)
        if j == 0:
            for k in keys:
                ax.text(abs(terms[k]), rows[k] + off, f" {abs(terms[k]):.3f} J", va="center", fontsize=7.5)
            ax.text(max(net, 0.0), net_row + off, f" {net:+.3f} J", va="center", fontsize=7.5)
    ticks = [rows[k] for k in keys] + [net_row]
    ax.set_yticks(ticks, [f"{LEDGER_NAMES[k]} ({k})" for k in keys] + ["net change LE_end - LE_start"])
    ax.invert_yaxis()
    ax.axvline(0, color="k", lw=0.6)
    ax.margins(x=0.12)
    ax.set_xlabel("energy over the hop, apex to apex [J]")
    handles = [Patch(color="tab:green", label="input: thrust work"), Patch(color="tab:red", label="loss"),
               Patch(color="0.45", label="net change = inputs - losses")]
    if n > 1:
        handles += [Patch(color="k", label="hop 0 (upper bar)"),
                    Patch(color="k", alpha=0.55, label="hop 1" if n == 2 else f"hops 1 to {n - 1}")]
    ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0)
    lg = ledgers[0]
    title = (f"{solution.problem.name}: energy ledger{' of hop 0' if n > 1 else ''}: inputs {lg.inputs:.3f} J, "
             f"losses {lg.losses:.3f} J, closure residual {lg.residual:.1e} J")
    return finish(fig, title=title, caption=LEDGER_CAPTION)


def _frames(solution, fps: float, slow_stance: float):
    robot = solution.robot
    p = robot.to_vector()
    drawing = robot.model.drawing
    frames = []
    for hop in solution.hops:
        for ph in hop:
            rate = fps * (slow_stance if ph.phase == "stance" else 1.0)
            n = max(2, int(np.ceil(ph.duration * rate)))
            for t in np.linspace(ph.t[0], ph.t[-1], n):
                at = {k: float(np.interp(t, ph.t, getattr(ph, k))) for k in ("x", "y", "r", "theta", "U1")}
                coords = [at[k] for k in ("x", "y", "r", "theta")]  # the drawing's input order
                frames.append((float(t), ph.phase, np.asarray(drawing.points(coords, p)), at["U1"], at["theta"]))
    return frames


@styled
def animation_figure(solution, *, fps: float = 20.0, slow_stance: float = 8.0) -> tuple[Any, Callable, int]:
    """The hop animation's figure, its frame-drawing function and the number of frames.

    Left: a window of a few robot sizes that follows the robot (so the leg
    and the stance are visible at any hop height); right: the foot height
    over the hop with the current instant. Stance is played ``slow_stance``
    times slower than the flight phases, and says so.

    Parameters
    ----------
    solution : OCPSolution
        The optimised hop (or chain of hops).
    fps : float, optional
        Frames per second of simulated time in the flight phases [1/s]
        (default 20); each phase gets at least 2 frames.
    slow_stance : float, optional
        How many times more frames per second stance gets, i.e. how much
        slower it plays [-] (default 8).

    Returns
    -------
    (figure, draw, n_frames)
        ``draw(k)`` draws frame ``k`` (``0 <= k < n_frames``).
    """
    plt = pyplot()
    from matplotlib.ticker import MaxNLocator

    robot = solution.robot
    drawing = robot.model.drawing
    body_index = drawing.names.index("body")
    frames = _frames(solution, fps, slow_stance)
    size = max(float(np.max(np.ptp(f[2], axis=1))) for f in frames)  # the robot's largest extent [m]
    half = 1.1 * size
    fig, (ax, ax_t) = plt.subplots(1, 2, figsize=(8.0, 4.6), gridspec_kw={"width_ratios": [1.0, 1.2]})
    ax.set_aspect("equal", adjustable="box")
    ax.axhspan(-100.0, 0.0, color="saddlebrown", alpha=0.25, lw=0)
    ax.axhline(0.0, color="saddlebrown", lw=2)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("height above ground [m]")
    for a in (ax.xaxis, ax.yaxis):
        a.set_major_locator(MaxNLocator(4))
    lines = [ax.plot([], [], color="0.2" if k == 0 else "tab:orange", lw=3 if k == 0 else 1.5)[0]
             for k in range(len(drawing.segments))]
    (body_dot,) = ax.plot([], [], "s", color="tab:blue", ms=9)
    arrow = ax.annotate("", xy=(0, 0), xytext=(0, 0), arrowprops={"arrowstyle": "->", "color": "tab:red", "lw": 2})
    # the whole hop, for orientation
    for hop in solution.hops:
        for ph in hop:
            ax_t.axvspan(ph.t[0], ph.t[-1], color=PHASE_COLOURS.get(ph.phase, "0.9"), lw=0, zorder=0)
            ax_t.plot(ph.t, ph.foot_height(robot), "k")
    cursor = ax_t.axvline(frames[0][0], color="tab:red", lw=1.2)
    ax_t.set_xlabel("time since the first apex [s]")
    ax_t.set_ylabel("foot height above ground [m]")
    ax_t.set_title("foot height over the hop (red: now)")
    title = ax.set_title("")
    W = robot.weight
    fig.suptitle(f"{solution.problem.name}: camera follows the robot; red arrow: thrust U1 "
                 f"(length 0.5 x robot size at 100 % of weight)", fontsize=9)

    def draw(k: int):
        t, phase, P, u1, th = frames[k]
        for line, (a, b) in zip(lines, drawing.segments):
            line.set_data([P[0, a], P[0, b]], [P[1, a], P[1, b]])
        body = P[:, body_index]
        body_dot.set_data([body[0]], [body[1]])
        centre = P.mean(axis=1)
        ax.set_xlim(centre[0] - half, centre[0] + half)
        ax.set_ylim(centre[1] - half, centre[1] + half)
        axis = np.array([-np.sin(th), np.cos(th)])
        arrow.set_position(body)
        arrow.xy = body + 0.5 * size * (u1 / W) * axis
        cursor.set_xdata([t, t])
        slow = f" (slow motion x{slow_stance:g})" if phase == "stance" and slow_stance != 1 else ""
        title.set_text(f"{phase}{slow}\nt = {t:.3f} s, U1 = {100 * u1 / W:.0f} % of weight")
        return (*lines, body_dot, arrow, title, cursor)

    draw(0)
    fig.tight_layout()
    return fig, draw, len(frames)


def save_animation(solution, path: Path, *, fps: float = 20.0, slow_stance: float = 8.0, dpi: int = 72) -> Path:
    """Write ``hop.gif`` (see :func:`animation_figure`) atomically; returns the path.

    Each frame is drawn once and handed to Pillow (a third of the draws of
    ``FuncAnimation.save``).

    Parameters
    ----------
    solution : OCPSolution
        The optimised hop (or chain of hops).
    path : pathlib.Path
        The GIF file to write (written to a temporary file, then renamed).
    fps : float, optional
        Frames per second, of simulated time in flight and of playback [1/s]
        (default 20; each frame shows ``1000 / fps`` ms, rounded down).
    slow_stance : float, optional
        How many times slower stance plays than the flight phases [-] (default 8).
    dpi : int, optional
        Resolution of the frames [dots per inch] (default 72).

    Returns
    -------
    pathlib.Path
        ``path``.
    """
    plt = pyplot()
    from PIL import Image

    fig, draw, n = animation_figure(solution, fps=fps, slow_stance=slow_stance)
    fig.set_dpi(dpi)
    images = []
    try:
        for k in range(n):
            draw(k)
            fig.canvas.draw()
            rgba = np.asarray(fig.canvas.buffer_rgba())
            images.append(Image.fromarray(rgba[..., :3].copy()).quantize(colors=128, method=Image.Quantize.FASTOCTREE))
    finally:
        plt.close(fig)
    path = Path(path)
    with atomic_path(path, ".gif") as tmp:
        images[0].save(tmp, format="GIF", save_all=True, append_images=images[1:], duration=int(1000 / fps),
                       loop=0)
    return path


def save_figures(solution, out: Path, *, animation: bool = False) -> dict[str, Path]:
    """Write states.png, ground_force.png, ledger.png (and, with ``animation``, hop.gif).

    Parameters
    ----------
    solution : OCPSolution
        The optimised hop (or chain of hops).
    out : pathlib.Path
        Existing directory to write into (each file atomically).
    animation : bool, optional
        Also write ``hop.gif`` (:func:`save_animation`); default False.

    Returns
    -------
    dict of str to pathlib.Path
        The paths written, keyed by :data:`FIGURE_NAMES` and ``"animation"``.
    """
    paths = {}
    makers = {"states": plot_states, "ground_force": plot_ground_force, "ledger": plot_ledger}
    for name in FIGURE_NAMES:
        paths[name] = atomic_savefig(makers[name](solution), out / f"{name}.png", dpi=110)
    if animation:
        paths["animation"] = save_animation(solution, out / "hop.gif")
    return paths
