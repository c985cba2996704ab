"""
A planar hop with a user constraint
===================================

Keep the leg within 10 deg of vertical at the apex.

Without the bound, the minimum-energy planar hop of R2 (3 m high, 1 m per hop,
90 % thrust limit, mu = 0.5) tilts the leg about 68 deg at the apex: tilting
raises the foot, a cheap way to gain foot clearance. A bound on the named
quantity ``theta`` at the named point ``drop.start`` (the apex) rules it out.

Run: ``python examples/custom_constraint.py``
"""

import math

from mhrtrajopt.model import R2
from mhrtrajopt.ocp import Bound, HopOptimizer, HopProblem


def main() -> dict:
    robot = R2.replace(mu_friction=0.5)
    base = HopProblem(kind="planar", robot=robot, height=3.0, distance=1.0, alpha_max=0.9,
                      objective="electrical_energy", apex_tilt_max=math.pi / 2)  # no default tilt bound
    free = HopOptimizer(base).solve()
    bounded_problem = base.with_values(constraints=(Bound("theta", at="drop.start", lower=math.radians(-10),
                                                          upper=math.radians(10), name="apex tilt"),))
    bounded = HopOptimizer(bounded_problem).solve()
    out = {}
    for label, sol in (("free", free), ("|theta| <= 10 deg at the apex", bounded)):
        theta = math.degrees(sol.phase("drop").theta[0])
        print(f"{label:>30}: apex tilt {theta:6.1f} deg, electrical energy {sol.metrics['electrical_energy']:.2f} J, "
              f"re-simulated apex error {1000 * sol.verification.max_apex_height_error:.3f} mm")
        out[label] = (theta, sol.metrics["electrical_energy"])
    return out


if __name__ == "__main__":
    main()
