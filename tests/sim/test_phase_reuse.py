"""Compiled phases kept between simulations: each simulation still flies its own commands."""

from concurrent.futures import ThreadPoolExecutor

import pytest

from mhrtrajopt.model import R1
from mhrtrajopt.sim import SimulationOptions
from mhrtrajopt.sim.policy import ConstantReboundThrust
from mhrtrajopt.sim.simulator import _Hop, initial_apex, simulate_hop
from mhrtrajopt.sim.strategies import TimedReboundThrust

OPTS = SimulationOptions(rtol=1e-8, atol=1e-8, store_time_series=False, integrator="compiled")
APEX = initial_apex(R1, 1.0)


def _alone(policy):
    return simulate_hop(R1, policy, APEX, options=OPTS)[0].h_r


def test_interleaved_simulations_keep_their_own_commands():
    """Two live simulations of the same phases under different commands, hop after hop in turn."""
    low, high = ConstantReboundThrust(0.45, R1.weight), ConstantReboundThrust(0.8, R1.weight)
    want = {id(low): _alone(low), id(high): _alone(high)}
    assert want[id(low)] != pytest.approx(want[id(high)], rel=1e-3)
    hops = {id(p): _Hop(R1, p, OPTS) for p in (low, high)}
    for _ in range(3):
        for p in (low, high):
            assert hops[id(p)].run(0, APEX, 0.0)[0].h_r == want[id(p)]


def test_simulations_in_threads_do_not_share_their_phases():
    policies = [ConstantReboundThrust(0.4 + 0.05 * i, R1.weight) for i in range(8)] + \
        [TimedReboundThrust(1.2, 0.05 + 0.02 * i, R1.weight) for i in range(4)]
    want = [_alone(p) for p in policies]
    with ThreadPoolExecutor(max_workers=3) as pool:
        for _ in range(3):
            assert list(pool.map(_alone, policies)) == want
