"""Sampled (digital) controllers on the compiled path against SciPy (the reference): the same flights.

The control package's :class:`~mhrtrajopt.control.controller.SampledCascadePD`
declares the command it holds between samples (``held_command``), so the
compiled simulator integrates each sample interval in C with that command
and calls ``sample`` between the segments, as the SciPy path does. Each case
flies the same controller (a fresh one per path, same seed) on both paths
and compares apex heights, phase times, every stored sample (so the final
states), violations and the ledger (:mod:`tests.sim.compare`: 1e-9 relative,
ledger 1e-9 J); the closed-loop Monte Carlo of the control package is
compared on its own outputs.
"""

import dataclasses

import numpy as np
import pytest

from mhrtrajopt.control import CascadeGains, PDGains, ReboundFeedForward, SampledCascadePD, default_spec
from mhrtrajopt.control.spec import SensorSpec
from mhrtrajopt.control.verify import TIGHT_OPTIONS, run_closed_loop
from mhrtrajopt.model import R1, R2
from mhrtrajopt.sim import PolicyError, SimulationOptions, simulate
from mhrtrajopt.sim import compiled
from mhrtrajopt.sim.compiled_policy import holds_command
from tests.sim.compare import both, close, compare

pytestmark = pytest.mark.skipif(isinstance(compiled.library(R1.model), str),
                                reason="no working C compiler: only the SciPy path exists here")

GAINS = CascadeGains(PDGains(4.0, 0.6), PDGains(0.26, 0.32))  # a stable cascade for both robots (not tuned)
ROBOTS = {"R1": R1, "R2": R2}


def _controller(robot, sensors=None, alpha=0.6, seed=3, noise=True):
    """A factory of fresh digital controllers (the controller keeps state: one per flight)."""
    return lambda: SampledCascadePD(robot, GAINS, sensors or SensorSpec(), None,
                                    ReboundFeedForward(alpha * robot.weight), seed=seed, noise=noise)


def test_the_digital_controller_declares_its_held_command():
    ctrl = _controller(R1)()
    assert holds_command(ctrl)
    res = simulate(R1, ctrl, 0.5)
    assert res.inputs["integrator"] == "compiled" and "integrator_note" not in res.inputs


@pytest.mark.parametrize("robot_name", ["R1", "R2"])
@pytest.mark.parametrize("lag", [True, False])
def test_noisy_multi_hop_flights_match_scipy(robot_name, lag):
    """IMU and mocap noise (fixed seed), three hops from a tilted apex, with the motor lag and ideal motors."""
    robot = ROBOTS[robot_name] if lag else ROBOTS[robot_name].replace(tau_motor=0.0)
    ref, fast = both(robot, _controller(robot), 1.0, hops=3, theta0=0.03, omega0=-0.2, vx0=0.05, fresh=True)
    assert ref.termination == "completed" and len(ref.hops) == 3
    compare(ref, fast)
    assert ref.inputs["motor_model"] == ("first_order_lag" if lag else "ideal")


@pytest.mark.parametrize("lag", [True, False])
def test_mocap_orientation_with_actuator_delay_matches_scipy(lag):
    sensors = SensorSpec(orientation_source="mocap", actuator_delay=0.002, mocap_latency=0.005)
    robot = R1 if lag else R1.replace(tau_motor=0.0)
    ref, fast = both(robot, _controller(robot, sensors, seed=11), 0.8, hops=2, theta0=-0.02, fresh=True)
    assert ref.termination == "completed"
    compare(ref, fast)


@pytest.mark.parametrize("stop", [True, False])
def test_a_flight_that_slips_matches_scipy(stop):
    """Low friction and a fast horizontal landing: slip (ends the flight, or is recorded and the flight goes on)."""
    robot = R1.replace(mu_friction=0.05)
    ref, fast = both(robot, _controller(robot), 1.0, hops=2, vx0=0.3, fresh=True,
                     options=SimulationOptions(stop_on_violation=stop))
    assert {v.kind for h in ref.hops for v in h.violations} & {"slip", "touchdown_slip"}
    assert (ref.termination != "completed") == stop
    compare(ref, fast)


def test_a_rebound_held_up_by_the_thrust_matches_scipy():
    """A feed-forward above the weight: no apex within the phase time limit (a violation at the limit)."""
    robot = R2
    opts = SimulationOptions(max_phase_time=0.4)
    ref, fast = both(robot, _controller(robot, alpha=robot.alpha_max), 0.5, fresh=True, options=opts)
    assert ref.termination == "no_rebound"
    compare(ref, fast)


def test_the_disturbed_closed_loop_monte_carlo_matches_scipy():
    """The control package's verification run (apex kicks, sensor noise, hop after hop with ``t0``)."""
    spec = default_spec()
    runs = [run_closed_loop(R1, GAINS, spec, hops=4, seed=5, options=dataclasses.replace(TIGHT_OPTIONS, integrator=p))
            for p in ("scipy", "compiled")]
    ref, fast = runs
    assert ref.failure == fast.failure
    for key in ("touchdown_angles", "apex_x", "apex_heights", "electrical_energy", "twr_cyc", "strokes",
                "mu_required"):
        a, b = getattr(ref, key), getattr(fast, key)
        close(a, b, key, scale=max(1.0, float(np.max(np.abs(a))) if a.size else 1.0))
    assert ref.effort["ticks"] == fast.effort["ticks"] > 0
    for key, value in ref.effort.items():
        close(value, fast.effort[key], f"effort {key}")
    assert ref.apex_heights.size == 4


def test_a_policy_that_breaks_its_held_command_declaration_is_caught():
    class Drifting(SampledCascadePD):
        """Declares a held command but commands a thrust that grows with time between samples."""

        def held_command(self):
            return self._held

        def __call__(self, phase, t, state):
            U1, U2 = self._held
            return U1 + 0.1 * t, U2

    make = lambda: Drifting(R1, GAINS, SensorSpec(), None, ReboundFeedForward(0.6 * R1.weight))  # noqa: E731
    ref = simulate(R1, make(), 0.5, options=SimulationOptions(integrator="scipy"))
    assert ref.termination == "completed"
    with pytest.raises(PolicyError, match="held_command.*changed between samples"):
        simulate(R1, make(), 0.5, options=SimulationOptions(integrator="compiled"))


def test_a_subclass_that_changes_the_command_without_declaring_runs_on_scipy():
    class Varying(SampledCascadePD):
        def __call__(self, phase, t, state):
            U1, U2 = self._held
            return U1, U2 + 0.01 * state.theta

    policy = Varying(R1, GAINS, SensorSpec(), None, ReboundFeedForward(0.6 * R1.weight))
    assert not holds_command(policy)
    res = simulate(R1, policy, 0.5)
    assert res.inputs["integrator"] == "scipy" and "held_command" in res.inputs["integrator_note"]


class _Staircase:
    """A declared sampled policy whose drop command steps through five levels, one per tick (ideal motors)."""

    sample_period = 2e-3

    def __init__(self, weight):
        self.weight, self.held, self.log = weight, (0.0, 0.0), []

    def sample(self, phase, t, state):
        level = len(self.log) % 5 if phase.value == "drop" else 0
        self.held = (0.1 * level * self.weight, 0.0)
        self.log.append((phase.value, t, self.held[0]))

    def held_command(self):
        return self.held

    def __call__(self, phase, t, state):
        return self.held


@pytest.mark.parametrize("path", ["scipy", "compiled"])
def test_with_ideal_motors_the_stored_commands_are_the_held_ones(path):
    """Each stored sample carries the command held over its sample interval (not the phase's last one)."""
    robot = R1.replace(tau_motor=0.0)
    policy = _Staircase(robot.weight)
    hop = simulate(robot, policy, 0.3, options=SimulationOptions(integrator=path)).hops[0]
    drop = hop.phase("drop")
    ticks = np.array([t for ph, t, _ in policy.log if ph == "drop"]) + drop.t[0]  # on the simulation clock
    levels = np.array([u for ph, _, u in policy.log if ph == "drop"])
    expected = levels[np.searchsorted(ticks, drop.t, side="right") - 1]
    np.testing.assert_allclose(drop.U1, expected, rtol=0, atol=1e-12 * robot.weight)
    assert np.unique(np.round(drop.U1 / robot.weight, 6)).size == 5
    # the drop impulse (a quadrature of the command) is the held levels times their intervals
    edges = np.append(ticks, drop.t[-1])
    np.testing.assert_allclose(hop.info["impulse_per_phase"]["drop"], np.sum(levels * np.diff(edges)), rtol=1e-8)
