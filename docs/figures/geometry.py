"""The hopper's coordinates drawn from the model's own drawing points (``robot.model.drawing``)."""

import math

import matplotlib.pyplot as plt
import numpy as np

from mhrtrajopt.model import R1

drawing = R1.model.drawing
p = R1.to_vector()
fig, axes = plt.subplots(1, 2, figsize=(7.5, 4.2), sharey=True)
for ax, (title, r, theta) in zip(axes, (("flight: r = 0 (leg on its stop)", 0.0, math.radians(15)),
                                        ("stance: foot pinned, r > 0", 0.12, math.radians(15)))):
    cm_height = R1.foot_distance(r) * math.cos(theta)  # the foot touches the ground
    q = np.array([0.0, cm_height, r, theta])
    P = np.asarray(drawing.points(q, p), dtype=float)
    pts = dict(zip(drawing.names, P.T))
    for i, j in drawing.segments:
        ax.plot(P[0, [i, j]], P[1, [i, j]], color="0.3", lw=3, solid_capstyle="round")
    ax.plot(*pts["body"], "s", color="tab:orange", ms=14, label="body CM")
    ax.plot(*pts["leg"], "o", color="tab:green", ms=8, label="leg CM")
    ax.plot(*pts["foot"], "v", color="k", ms=9, label="foot")
    ax.plot(q[0], q[1], "+", color="tab:red", ms=16, mew=2.5, label="robot CM (x, y)")
    ax.axhline(0, color="0.5", lw=1)
    foot = pts["foot"]
    ax.plot([foot[0], foot[0]], [0, 0.35], ls=":", color="0.4")
    arc = np.linspace(math.pi / 2, math.pi / 2 + theta, 20)
    ax.plot(foot[0] + 0.12 * np.cos(arc), 0.12 * np.sin(arc), color="0.4", lw=1)
    ax.text(foot[0] - 0.04, 0.10, "theta", fontsize=8, ha="right", va="center")
    ax.set_title(title, fontsize=10)
    ax.set_aspect("equal")
    ax.set_xlim(-0.3, 0.2)
    ax.set_xlabel("x [m]")
axes[0].set_ylabel("y [m]")
axes[0].set_ylim(-0.03, 0.45)
axes[1].legend(loc="upper left", fontsize=8)
fig.suptitle("R1 at theta = 15 deg: leg axis e = (-sin theta, cos theta), foot at CM - l_f(r) e", fontsize=10)
