"""
The rotor-assisted SLIP
=======================

A second model on the same simulator, optimiser and verification.

A point mass on a massless spring leg with rotors pushing along the leg
(:mod:`mhrtrajopt.model.slip`). Without drag or damping its passive hop
returns to the drop height; with drag, the optimiser finds the least thrust
that holds a periodic hop, and the re-simulation checks it.

Run: ``python examples/slip_model.py``
"""

from mhrtrajopt.model.slip import SLIP_DEFAULT
from mhrtrajopt.ocp import HopOptimizer, HopProblem
from mhrtrajopt.sim import NoThrust, simulate


def main() -> dict:
    lossless = SLIP_DEFAULT.replace(k_drag=0.0, b_leg=0.0)
    passive = simulate(lossless, NoThrust(), 1.0, hops=3)
    print(f"passive lossless SLIP: apex heights {passive.heights()} m, "
          f"largest ledger residual {max(abs(h.ledger.residual) for h in passive.hops):.2e} J")
    out = {"passive": passive.heights().tolist()}
    for height in (1.0, 2.0):
        sol = HopOptimizer(HopProblem(kind="periodic", robot=SLIP_DEFAULT, height=height)).solve()
        print(f"SLIP periodic {height:g} m: TWR_cyc = {100 * sol.twr_cyc:.3f} %, "
              f"re-simulated apex error {1000 * sol.verification.max_apex_height_error:.3f} mm")
        out[height] = sol.twr_cyc
    return out


if __name__ == "__main__":
    main()
