"""The energy ledger of the hop above: thrust work in, losses out, and the closure residual."""

import matplotlib.pyplot as plt

from mhrtrajopt.model import R1
from mhrtrajopt.plotting import LEDGER_INPUTS, LEDGER_LOSSES, LEDGER_NAMES
from mhrtrajopt.sim import ConstantReboundThrust, simulate

hop = simulate(R1, ConstantReboundThrust(alpha_p=0.6, weight=R1.weight), drop_height=1.0).hops[0]
ledger = hop.ledger
names = LEDGER_NAMES  # the terms in words, as every figure of the toolbox names them
inputs, losses = list(LEDGER_INPUTS), list(LEDGER_LOSSES)
terms = ledger.terms()

fig, ax = plt.subplots(figsize=(7.5, 3.8))
labels = [f"{names[k]}\n({k})" for k in inputs + losses]
values = [terms[k] for k in inputs] + [-terms[k] for k in losses]
ax.barh(labels, values, color=["tab:green"] * len(inputs) + ["tab:red"] * len(losses))
ax.axvline(0, color="k", lw=0.8)
ax.invert_yaxis()
ax.tick_params(axis="y", labelsize=8)
ax.set_xlabel("energy over the hop [J] (inputs > 0, losses < 0)")
ax.set_title(f"LE_end - LE_start = {ledger.LE_end - ledger.LE_start:.4f} J; "
             f"inputs - losses = {ledger.inputs - ledger.losses:.4f} J; residual {ledger.residual:.1e} J",
             fontsize=9)
