"""One hop of R1 from a 1 m apex under criterion C1 (constant rebound thrust 0.6 m_T g), phase by phase."""

import matplotlib.pyplot as plt

from mhrtrajopt.model import R1
from mhrtrajopt.sim import ConstantReboundThrust, simulate

result = simulate(R1, ConstantReboundThrust(alpha_p=0.6, weight=R1.weight), drop_height=1.0)
hop = result.hops[0]

colours = {"drop": "#dbe9f6", "stance": "#f6dcdc", "rebound": "#e2f3df"}
fig, axes = plt.subplots(4, 1, sharex=True, figsize=(7.5, 7.5))
ax_h, ax_r, ax_f, ax_u = axes
for ph in hop.phases:
    for ax in axes:
        ax.axvspan(ph.t[0], ph.t[-1], color=colours[ph.phase], lw=0)
    ax_h.plot(ph.t, ph.foot_height(R1), color="tab:blue")
    ax_r.plot(ph.t, 1000 * ph.r, color="k")
    ax_f.plot(ph.t, ph.Fy if ph.Fy is not None else 0 * ph.t, color="tab:purple")
    ax_u.plot(ph.t, 100 * ph.U1 / R1.weight, color="tab:red")
    ax_h.text(0.5 * (ph.t[0] + ph.t[-1]), 1.08, ph.phase, ha="center", va="bottom", fontsize=9)
ax_h.set_ylim(0, 1.25)
ax_h.set_ylabel("foot clearance\n[m]")
ax_r.set_ylabel("band stretch r\n[mm]")
ax_f.set_ylabel("ground force F_y\n[N]")
ax_u.set_ylabel("thrust U1\n[% of weight]")
ax_u.set_xlabel("time since the first apex [s]")
fig.suptitle(f"R1, C1 at alpha_p = 60 %: h_d = {hop.h_d:.2f} m, h_r = {hop.h_r:.3f} m, "
             f"delta_rd = {hop.delta_rd:.3f}, TWR_cyc = {100 * hop.twr_cyc:.1f} %", fontsize=10)
fig.align_ylabels(axes)
