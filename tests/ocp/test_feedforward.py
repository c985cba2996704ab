"""The optimal schedule as a feed-forward: commands reproduced, and a feedback loop riding on it."""

import numpy as np
import pytest

from mhrtrajopt.model import R1
from mhrtrajopt.ocp.feedforward import OptimalFeedForward
from mhrtrajopt.sim import Phase, simulate_hop
from mhrtrajopt.sim.simulator import initial_apex


@pytest.fixture(scope="module")
def optimum(r1_periodic_1m):
    return r1_periodic_1m


def test_feedforward_returns_the_optimal_commands(optimum):
    ff = OptimalFeedForward(optimum)
    for ph in optimum.hops[0]:
        t_cmd, u1_cmd, _ = optimum.command_thrust(0, ph.phase)  # the collective of the actuator commands
        t_rel = np.asarray(t_cmd) - ph.t[0]
        for k in range(0, t_rel.size, 7):
            assert ff(Phase(ph.phase), t_rel[k]) == pytest.approx((u1_cmd[k], 0.0), abs=1e-12)
    with pytest.raises(ValueError, match="hop = 3"):
        OptimalFeedForward(optimum, hop=3)


@pytest.mark.slow
def test_a_continuous_pd_loop_on_the_optimal_schedule_repeats_the_optimal_hop(optimum):
    """With no disturbance the feedback has nothing to correct: the commands through the motor lag
    reproduce the optimum's apex (checks the feed-forward path end to end in the simulator)."""
    from mhrtrajopt.control.controller import CascadeGains, ContinuousCascadePD, PDGains

    gains = CascadeGains(PDGains(4.0, 0.6), PDGains(0.25, 0.3))
    policy = ContinuousCascadePD(R1, gains, feedforward=OptimalFeedForward(optimum))
    z0 = optimum.hops[0][0]
    apex = initial_apex(R1, 1.0)
    # start with the optimum's periodic motor thrust
    from mhrtrajopt.sim.simulator import ApexState

    apex = ApexState(z=apex.z, thrust=(0.5 * float(z0.U1[0]), 0.5 * float(z0.U1[0])))
    hop, nxt = simulate_hop(R1, policy, apex)
    assert hop.completed and nxt is not None
    # the re-simulated apex of the playback of commands agrees with the optimum (5 mm, the bound)
    assert abs(hop.h_r - 1.0) < 5e-3
    assert hop.twr_cyc == pytest.approx(optimum.twr_cyc, rel=5e-3)
