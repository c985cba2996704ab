"""Figures of an optimal hop: states and thrust, ground force against the cone, ledger, animation."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from mhrtrajopt.io import atomic_path, atomic_savefig, pyplot
from mhrtrajopt.sim.results import LEDGER_KEYS

__all__ = ["plot_states", "plot_ground_force", "plot_ledger", "save_animation", "save_figures", "FIGURE_NAMES"]

#: The figures :func:`save_figures` writes (``<name>.png``), besides the optional ``hop.gif``.
FIGURE_NAMES = ("states", "ground_force", "ledger")

_COLOURS = {"drop": "#dbe9f6", "stance": "#f6dcdc", "rebound": "#e2f3df"}



def plot_states(solution):
    """CM height, leg angle, stroke, vertical speed and thrust over the hop(s), phases shaded."""
    plt = pyplot()
    fig, axes = plt.subplots(5, 1, sharex=True, figsize=(8, 9))
    W = solution.robot.weight
    l_f0 = solution.robot.l_f0
    seen = set()
    for i_hop, hop in enumerate(solution.hops):
        for ph in hop:
            for ax in axes:
                ax.axvspan(ph.t[0], ph.t[-1], color=_COLOURS[ph.phase], lw=0,
                           label=ph.phase if (ax is axes[0] and ph.phase not in seen) else None)
            seen.add(ph.phase)
            axes[0].plot(ph.t, ph.y - l_f0, "k")
            axes[1].plot(ph.t, np.degrees(ph.theta), "k")
            axes[2].plot(ph.t, ph.r * 100, "k")
            axes[3].plot(ph.t, ph.vy, "k")
            axes[4].plot(ph.t, 100 * ph.U1 / W, "tab:red", label="actual" if ph.phase == "drop" else None)
            t_c, u1_cmd, _ = solution.command_thrust(i_hop, ph.phase)
            axes[4].plot(t_c, 100 * u1_cmd / W, "tab:red", ls=":", lw=0.8,
                         label="command" if ph.phase == "drop" else None)
    axes[0].set_ylabel("CM height\nabove TD [m]")
    axes[1].set_ylabel("leg angle [deg]")
    axes[2].set_ylabel("stroke r [cm]")
    axes[3].set_ylabel("vy [m/s]")
    axes[4].set_ylabel("U1 [% weight]")
    axes[4].set_xlabel("time [s]")
    axes[0].legend(fontsize=7, loc="upper right")
    axes[4].legend(fontsize=7, loc="upper left")
    m = solution.metrics
    fig.suptitle(f"{solution.problem.name}: TWR_cyc = {100 * m['twr_cyc']:.2f} %, "
                 f"E_elec = {m['electrical_energy']:.2f} J ({solution.problem.objective.value})")
    fig.tight_layout()
    return fig


def plot_ground_force(solution):
    """Stance ground force against the friction cone ``|F_x| <= mu F_y``."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(7, 4))
    mu = solution.robot.mu_friction
    for i, hop in enumerate(solution.hops):
        st = hop[1]
        t = (st.t - st.t[0]) * 1000
        ax.plot(t, st.Fy, "k", label="F_y" if i == 0 else None)
        ax.plot(t, st.Fx, "tab:blue", label="F_x" if i == 0 else None)
        ax.fill_between(t, -mu * st.Fy, mu * st.Fy, color="tab:green", alpha=0.15,
                        label=f"friction cone (mu = {mu:g})" if i == 0 else None)
    ax.set_xlabel("time in stance [ms]")
    ax.set_ylabel("ground force [N]")
    ax.legend(fontsize=8)
    fig.tight_layout()
    return fig


def plot_ledger(solution):
    """The nine ledger terms of each hop as bars (inputs positive, losses negative)."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(8, 4))
    n = len(solution.ledgers)
    width = 0.8 / n
    x = np.arange(len(LEDGER_KEYS))
    for i, lg in enumerate(solution.ledgers):
        terms = lg.terms()
        vals = [terms[k] if k in ("E_d", "E_s", "E_r") else -terms[k] for k in LEDGER_KEYS]
        ax.bar(x + i * width, vals, width, label=f"hop {i}")
    ax.axhline(0, color="k", lw=0.6)
    ax.set_xticks(x + 0.4 - width / 2, LEDGER_KEYS)
    ax.set_ylabel("energy per hop [J] (inputs +, losses -)")
    if n > 1:
        ax.legend(fontsize=8)
    fig.tight_layout()
    return fig


def save_animation(solution, path: Path, *, fps: int = 25) -> Path:
    """A GIF of the hop: the model's drawing (leg, spring, body) and the thrust arrow (from the solution)."""
    plt = pyplot()
    from matplotlib.animation import FuncAnimation, PillowWriter

    robot = solution.robot
    p = robot.to_vector()
    drawing = robot.model.drawing
    body_index = drawing.names.index("body")
    frames = []
    for hop in solution.hops:
        for ph in hop:
            n = max(2, int(np.ceil(ph.duration * fps * (4 if ph.phase == "stance" else 1))))
            ts = np.linspace(ph.t[0], ph.t[-1], n)
            for t in ts:
                at = {k: np.interp(t, ph.t, getattr(ph, k)) for k in ("x", "y", "r", "theta", "U1")}
                coords = [at[k] for k in ("x", "y", "r", "theta")]  # the drawing's input order
                frames.append((t, ph.phase, np.asarray(drawing.points(coords, p)), at["U1"], at["theta"]))
    xs = np.concatenate([f[2][0] for f in frames])
    ys = np.concatenate([f[2][1] for f in frames])
    fig, ax = plt.subplots(figsize=(4, 6))
    ax.set_xlim(xs.min() - 0.4, xs.max() + 0.4)
    ax.set_ylim(-0.05, ys.max() + 0.2)
    ax.set_aspect("equal")
    ax.axhline(0, color="saddlebrown", lw=2)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    lines = [ax.plot([], [], color="0.2" if k == 0 else "tab:orange", lw=3 if k == 0 else 1)[0]
             for k in range(len(drawing.segments))]
    (body_dot,) = ax.plot([], [], "s", color="tab:blue", ms=12)
    arrow = ax.annotate("", xy=(0, 0), xytext=(0, 0), arrowprops={"arrowstyle": "->", "color": "tab:red", "lw": 2})
    title = ax.set_title("")
    W = robot.weight

    def draw(k):
        t, phase, P, u1, th = frames[k]
        for line, (a, b) in zip(lines, drawing.segments):
            line.set_data([P[0, a], P[0, b]], [P[1, a], P[1, b]])
        body = P[:, body_index]
        body_dot.set_data([body[0]], [body[1]])
        axis = np.array([-np.sin(th), np.cos(th)])
        arrow.set_position(body)
        arrow.xy = body + 0.3 * (u1 / W) * axis
        title.set_text(f"{phase}  t = {t:.3f} s  U1 = {100 * u1 / W:.0f} % weight")
        return (*lines, body_dot, arrow, title)

    anim = FuncAnimation(fig, draw, frames=len(frames), blit=False)
    path = Path(path)
    try:
        with atomic_path(path, ".gif") as tmp:
            anim.save(tmp, writer=PillowWriter(fps=fps))
    finally:
        plt.close(fig)
    return path


def save_figures(solution, out: Path, *, animation: bool = True) -> dict[str, Path]:
    """Write states.png, ground_force.png, ledger.png (and hop.gif)."""
    paths = {}
    makers = {"states": plot_states, "ground_force": plot_ground_force, "ledger": plot_ledger}
    for name in FIGURE_NAMES:
        make = makers[name]
        paths[name] = atomic_savefig(make(solution), out / f"{name}.png", dpi=110)
    if animation:
        paths["animation"] = save_animation(solution, out / "hop.gif")
    return paths
