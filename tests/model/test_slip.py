"""The rotor-assisted SLIP: a second model through the same simulator, optimiser and verification."""

import numpy as np
import pytest

from mhrtrajopt.errors import InvalidInput
from mhrtrajopt.model import load_robot
from mhrtrajopt.model.slip import SLIP_DEFAULT, SlipRobot
from mhrtrajopt.ocp import HermiteSimpson, HopOptimizer, HopProblem, Radau, Trapezoidal
from mhrtrajopt.sim import ConstantReboundThrust, NoThrust, simulate


def test_a_lossless_passive_hop_conserves_energy():
    robot = SLIP_DEFAULT.replace(k_drag=0.0, b_leg=0.0)
    res = simulate(robot, NoThrust(), 1.0, hops=3)
    assert res.termination == "completed"
    for hop in res.hops:
        assert hop.h_r == pytest.approx(hop.h_d, abs=1e-8)  # integrator tolerance over a hop
        assert all(abs(v) < 1e-12 for v in hop.ledger.terms().values())  # no thrust, no loss of any kind
        assert abs(hop.ledger.residual) < 1e-8
    # the stance lasts half a period of the mass on the leg spring (pi sqrt(m / k)) for a vertical bounce
    assert res.hops[0].durations["stance"] == pytest.approx(robot.stance_half_period, rel=0.05)


def test_drag_and_thrust_enter_the_ledger_and_it_closes():
    res = simulate(SLIP_DEFAULT, ConstantReboundThrust(0.3, SLIP_DEFAULT.weight), 1.0, hops=2)
    assert res.termination == "completed"
    for hop in res.hops:
        terms = hop.ledger.terms()
        assert terms["E_r"] > 0 and terms["E_FDd"] > 0 and terms["E_TD"] == 0.0 and terms["E_LO"] == 0.0
        assert abs(hop.ledger.residual) < 1e-8


def test_slip_robot_files_and_validation(tmp_path):
    path = tmp_path / "slip.toml"
    path.write_text('model = "slip"\nmass = 1.2\nk_leg = 3000.0\n')
    robot = load_robot(path)
    assert isinstance(robot, SlipRobot) and robot.mass == 1.2 and robot.leg_length == SLIP_DEFAULT.leg_length
    path.write_text('model = "slip"\nmass = "1.2"\n')
    with pytest.raises(InvalidInput, match="'mass' must be a number"):
        load_robot(path)
    with pytest.raises(InvalidInput, match="r_max"):
        SLIP_DEFAULT.replace(r_max=0.5)  # above the leg length


@pytest.mark.slow
@pytest.mark.parametrize("method", [HermiteSimpson, Trapezoidal, Radau], ids=["hermite-simpson", "trapezoidal", "radau"])
@pytest.mark.parametrize("height", [1.0, 2.0])
def test_the_slip_optimum_re_simulates_and_converges_with_the_mesh(method, height):
    tr = method()
    coarse = HopProblem(kind="periodic", robot=SLIP_DEFAULT, height=height, transcription=tr)
    fine = coarse.with_values(intervals={k: 2 * v for k, v in tr.default_intervals.items()})
    a, b = HopOptimizer(coarse).solve(), HopOptimizer(fine).solve()
    for sol in (a, b):
        assert sol.status == "solved"
        assert sol.verification.max_apex_height_error <= 5e-3
    assert abs(b.metrics["objective"] - a.metrics["objective"]) / b.metrics["objective"] < 5e-3  # N -> 2N < 0.5 %
    assert 0 < a.twr_cyc < 0.2  # drag only: a few percent of the weight on average
    assert np.all(a.phase("stance").r >= -1e-9)
