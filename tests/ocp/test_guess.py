"""The C1 guess: the rebound energy balance gives alpha_p in two simulations, cached per robot and height."""

import pytest

from mhrtrajopt.model.parameters import R1, R2
from mhrtrajopt.ocp import guess
from mhrtrajopt.sim.policy import ConstantReboundThrust


@pytest.mark.parametrize("robot", [R1, R2, R1.replace(tau_motor=0.0), R1.replace(k_drag=0.0)],
                         ids=["R1", "R2", "R1-ideal-motors", "R1-no-drag"])
@pytest.mark.parametrize("height", [1.0, 4.0])
def test_the_energy_balance_of_a_passive_hop_gives_the_c1_alpha_that_holds_the_height(robot, height):
    passive = guess.simulate(robot, ConstantReboundThrust(0.0, robot.weight), height, 1, options=guess._GUESS)
    alpha = guess.energy_balance_alpha(robot, guess._restitutions(robot, passive, 0.0), height, height, 0.95)
    hop = guess.simulate(robot, ConstantReboundThrust(alpha, robot.weight), height, 1, options=guess._GUESS).hops[0]
    # the guess's acceptance tolerance: 1 mm or 0.025 % of the height
    assert abs(hop.h_r - height) <= max(1e-3, 2.5e-4 * height)
    assert 0.0 < alpha < 0.95


def test_a_one_hop_guess_simulates_twice_and_a_repeated_one_not_at_all(monkeypatch):
    calls = []
    real = guess.simulate

    def counting(*args, **kwargs):
        calls.append(args[1].alpha_p)
        return real(*args, **kwargs)

    monkeypatch.setattr(guess, "simulate", counting)
    robot = R1.replace(tau_motor=0.031)  # a robot no other test has cached
    sim, alpha = guess.c1_guess_simulation(robot, 2.0, 2.0, 1, robot.alpha_max)
    assert len(calls) == 2 and calls[0] == 0.0 and calls[1] == alpha
    assert sim.termination == "completed" and abs(sim.hops[-1].h_r - 2.0) <= 1e-3
    again = guess.c1_guess_simulation(robot, 2.0, 2.0, 1, robot.alpha_max)
    assert again[0] is sim and again[1] == alpha and len(calls) == 2


def test_a_target_below_the_passive_apex_needs_no_thrust_and_an_unreachable_one_the_limit():
    sim, alpha = guess.c1_guess_simulation(R1, 1.0, 0.3, 1, R1.alpha_max)
    assert alpha == 0.0 and sim.hops[0].h_r > 0.3
    sim, alpha = guess.c1_guess_simulation(R1, 1.0, 3.0, 1, 0.6)
    assert alpha == 0.6 and sim.hops[0].h_r < 3.0
