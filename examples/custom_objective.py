"""
A custom objective and an expression constraint
===============================================

Electrical energy + 0.1 x thrust rate + a Mayer term, and an expression constraint.

Objective terms are weighted and summed: the built-in ``electrical_energy``,
the built-in ``thrust_rate`` regulariser (smooths the thrust command) and a
Mayer term written as a CasADi expression of named quantities at a named point
(here the squared pitch rate at the apex, zero for a vertical hop, shown for
the pattern). The constraint bounds an expression of the collective thrust.

Run: ``python examples/custom_objective.py``
"""

import numpy as np

from mhrtrajopt.model import R1
from mhrtrajopt.ocp import Builtin, Expression, HopOptimizer, HopProblem, Mayer


def main() -> dict:
    energy = HopOptimizer(HopProblem(kind="periodic", robot=R1, height=1.0, objective="electrical_energy")).solve()
    problem = HopProblem(
        kind="periodic", robot=R1, height=1.0, objective="electrical_energy",
        extra_objectives=(Builtin("thrust_rate", 0.1), Mayer(lambda q: q.omega**2, at="rebound.end", weight=1.0)),
        constraints=(Expression(lambda q: q.U1 / (q.param("m_body") + q.param("m_leg")), at="rebound.all",
                                upper=12.0, name="rebound thrust per mass [m/s^2]"),),
    )
    smooth = HopOptimizer(problem).solve()
    for label, sol in (("energy only", energy), ("energy + 0.1 thrust rate", smooth)):
        peak = np.max(sol.phase("rebound").U1) / R1.m_total
        print(f"{label:>26}: E = {sol.metrics['electrical_energy']:.3f} J, thrust-rate term "
              f"{sol.metrics['rate_penalty']:.3g}, peak rebound thrust {peak:.2f} m/s^2 per kg, "
              f"apex error {1000 * sol.verification.max_apex_height_error:.3f} mm")
    return {"energy": energy.metrics, "smooth": smooth.metrics}


if __name__ == "__main__":
    main()
