"""
Your own robot from a TOML file
===============================

Define your own robot in a TOML file, then simulate and optimise it.

Robot files use SI units and the canonical field names of
:class:`mhrtrajopt.model.Robot`; ``base = "R1"`` starts from a preset and
overrides the fields given. Here: an R1 with a stiffer band and a lighter body.

Run: ``python examples/custom_robot.py``
"""

import tempfile
from pathlib import Path

from mhrtrajopt.model import load_robot
from mhrtrajopt.ocp import HopOptimizer, HopProblem
from mhrtrajopt.sim import ConstantReboundThrust, simulate

ROBOT_TOML = """\
description = "R1 with stiffer bands and a lighter body"
base = "R1"
k_spring = 900.0      # [N/m]
m_body = 0.50         # [kg]
thrust_max_per_motor = 2.5  # [N]
"""


def main() -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "my_robot.toml"
        path.write_text(ROBOT_TOML)
        robot = load_robot(path)
    sim = simulate(robot, ConstantReboundThrust(0.6, robot.weight), 1.0, hops=2)
    print(sim.summary_table())
    sol = HopOptimizer(HopProblem(kind="periodic", robot=robot, height=1.5)).solve()
    print(f"optimal periodic 1.5 m hop: TWR_cyc = {100 * sol.twr_cyc:.3f} %, "
          f"apex error {1000 * sol.verification.max_apex_height_error:.3f} mm")
    return {"twr_cyc": sol.twr_cyc, "heights": sim.heights().tolist()}


if __name__ == "__main__":
    main()
