"""The phase kernels: the margins of the path checks over a phase's samples, all at once."""

import numpy as np
import pytest

from mhrtrajopt.model import R1, R2
from mhrtrajopt.sim import SimulationOptions, simulate
from mhrtrajopt.sim.kernels import model_kernels
from mhrtrajopt.sim.strategies import make_strategy


def _one_at_a_time(k, traj, i, p, c, weight):
    """The margins sample by sample through step() and margin() (the reference)."""
    names = k._c.phase.state.names
    out = np.empty(traj.t.size)
    for j in range(traj.t.size):
        x = np.array([getattr(traj, n)[j] for n in names])
        u1, u2 = float(traj.U1[j]), float(traj.U2[j])
        out[j] = k.margin(k.step(x, [a * u1 + b * u2 for a, b in k._cmd], p, c)[2], i, weight)
    return out


@pytest.mark.parametrize("robot, alpha, height", [(R1, 0.3, 1.5), (R1, 0.9, 0.5), (R2, 0.6, 2.0)])
def test_sample_margins_are_the_per_sample_margins_bit_for_bit(robot, alpha, height):
    """Slip and stroke checks (stance) and foot clearance (flight) on hops that come near or break them."""
    opts = SimulationOptions(stop_on_violation=False)
    sim = simulate(robot, make_strategy("C1", robot, alpha_p=alpha), height, hops=2, options=opts)
    kernels, p = model_kernels(robot.model, robot), robot.to_vector()
    checked = 0
    for hop in sim.hops:
        for traj in hop.phases:
            k = kernels[traj.phase]
            c = np.array([traj.foot_x]) if k.contact else np.zeros(0)
            for i in range(len(k.checks)):
                got = k.sample_margins(traj, i, p, c, robot.weight)
                assert got.shape == traj.t.shape
                assert np.array_equal(got, _one_at_a_time(k, traj, i, p, c, robot.weight))
                checked += 1
    assert checked >= 6
