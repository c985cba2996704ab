"""The digital controller's ticks in C: the same hops, noise, effort and series as Python's ticks."""

import dataclasses
import math

import numpy as np
import pytest

from mhrtrajopt.control import CascadeGains, PDGains, PlacementGains, ReboundFeedForward, TimedReboundFeedForward
from mhrtrajopt.control import default_spec
from mhrtrajopt.control.controller import SampledCascadePD, TiltReference
from mhrtrajopt.control.spec import OrientationSource, SensorSpec, ShapingSpec
from mhrtrajopt.control.verify import run_closed_loop
from mhrtrajopt.model import R1
from mhrtrajopt.sim import ConstantReboundThrust, Phase, SimulationOptions, simulate
from mhrtrajopt.sim.compiled_sampled import SegmentedDense

U1_MAX = 2 * R1.thrust_max_per_pair
GAINS = CascadeGains(PDGains(4.2916220354064425, 0.641441238456242), PDGains(0.2620260160696108, 0.31590579167462723),
                     PlacementGains(0.03, 0.15))


class PythonTicks(SampledCascadePD):
    """The same controller ticked by Python between C segments (the path before the C ticks)."""

    def tick_spec(self, phase):
        return None


class CTicks(SampledCascadePD):
    """The controller ticked in C, counting the C runs it took back."""

    c_runs = 0

    def tick_update(self, state, noise_at, pd_values):
        self.c_runs += 1
        super().tick_update(state, noise_at, pd_values)


def _pair(sensors, feedforward, robot=R1, **kwargs):
    return (CTicks(robot, GAINS, sensors, ShapingSpec().linear(), feedforward, seed=7, **kwargs),
            PythonTicks(robot, GAINS, sensors, ShapingSpec().linear(), feedforward, seed=7, **kwargs))


def _close(got, want):
    """1e-9 relative (they agree bit for bit on this machine; the contract is the compiled path's 1e-9)."""
    got, want = np.asarray(got, dtype=float), np.asarray(want, dtype=float)
    assert got.shape == want.shape
    assert np.all(np.abs(got - want) <= 1e-9 * np.maximum(1.0, np.abs(want)))


def _assert_same_runs(fast, ref):
    assert fast.inputs["integrator"] == ref.inputs["integrator"] == "compiled"
    assert len(fast.hops) == len(ref.hops)
    for a, b in zip(fast.hops, ref.hops, strict=True):
        assert a.failure == b.failure
        _close(a.h_r, b.h_r)
        _close(a.info["ledger"].residual, b.info["ledger"].residual)
        for pa, pb in zip(a.phases, b.phases, strict=True):
            for name in ("t", "theta", "x", "y", "omega", "U1", "U2"):
                _close(getattr(pa, name), getattr(pb, name))


@pytest.mark.parametrize("sensors, feedforward, store", [
    (SensorSpec(), ReboundFeedForward(0.45 * U1_MAX), False),
    (SensorSpec(orientation_source=OrientationSource.MOCAP, actuator_delay=0.003, orientation_latency=0.004),
     TimedReboundFeedForward(0.8 * U1_MAX, 0.16), True),
    (dataclasses.replace(SensorSpec(), dead_reckoning=False, mocap_latency=0.02), ReboundFeedForward(0.45 * U1_MAX),
     True),
], ids=["imu", "mocap-delay-series", "no-dead-reckoning-series"])
def test_c_ticks_fly_the_hops_python_ticks_fly(sensors, feedforward, store):
    fast, ref = _pair(sensors, feedforward, drop_reference=TiltReference(0.005))
    opts = SimulationOptions(rtol=1e-8, atol=1e-8, store_time_series=store, stop_on_violation=False)
    runs = [simulate(R1, pol, 1.0, hops=2, theta0=0.02, options=opts) for pol in (fast, ref)]
    _assert_same_runs(*runs)
    assert fast.c_runs >= 6  # every phase of both hops ticked in C
    # the controller's own record: ticks, effort and the noise stream's position
    assert fast.effort.ticks == ref.effort.ticks > 1000
    _close(fast.effort.pd_values, ref.effort.pd_values)
    _close([fast.effort.pd_sum_sq, fast.effort.pd_max, fast.effort.shaped_sum_sq],
           [ref.effort.pd_sum_sq, ref.effort.pd_max, ref.effort.shaped_sum_sq])
    assert fast._tick == ref._tick
    assert fast._gauss(1.0) == ref._gauss(1.0)  # both consumed the same draws of the noise stream
    assert fast.measured_apex == pytest.approx(ref.measured_apex, rel=1e-9)


def test_c_ticks_on_ideal_motors_keep_the_held_commands():
    robot = dataclasses.replace(R1, tau_motor=0.0)
    fast, ref = _pair(SensorSpec(), ReboundFeedForward(0.45 * U1_MAX), robot=robot)
    opts = SimulationOptions(rtol=1e-8, atol=1e-8, store_time_series=True, stop_on_violation=False)
    _assert_same_runs(*[simulate(robot, pol, 1.0, hops=1, options=opts) for pol in (fast, ref)])
    assert fast.c_runs >= 3


def test_a_verification_run_is_the_same_on_both_tick_paths():
    """run_closed_loop: noise, apex disturbances and the shipped spec."""
    import mhrtrajopt.control.verify as verify

    spec = default_spec()
    runs = {}
    for name, cls in (("c", CTicks), ("python", PythonTicks)):
        original = verify.SampledCascadePD
        verify.SampledCascadePD = cls
        try:
            runs[name] = run_closed_loop(R1, GAINS.with_placement(None), spec, hops=3)
        finally:
            verify.SampledCascadePD = original
    a, b = runs["c"], runs["python"]
    assert a.inputs["controller"]["sampling"]["seed"] == b.inputs["controller"]["sampling"]["seed"]
    assert a.failure == b.failure
    _close(a.apex_heights, b.apex_heights)
    _close(a.touchdown_angles, b.touchdown_angles)
    _close(a.apex_x, b.apex_x)


def test_a_subclass_that_changes_the_ticks_is_ticked_by_python():
    class Louder(SampledCascadePD):
        def _read_sensors(self, state):
            super()._read_sensors(state)

    pol = Louder(R1, GAINS, SensorSpec(), ShapingSpec().linear(), ReboundFeedForward(0.45 * U1_MAX))
    pol.sample(Phase.DROP, 0.0, simulate.__globals__["HybridState"](*([0.0] * 10)))
    assert pol.tick_spec(Phase.DROP) is None


def test_the_noise_stream_is_the_generators_normal_draw_for_draw():
    pol = SampledCascadePD(R1, GAINS, SensorSpec(), seed=3)
    rng = np.random.default_rng(3)
    for std in (0.2, 1e-3, 0.5) * 3000:  # past one block of the stream
        assert pol._gauss(std) == float(rng.normal(0.0, std))


def test_segmented_dense_evaluates_each_segment_as_its_own_interpolant():
    """At a shared boundary the later segment wins (its start point), inside a segment its own steps."""
    rng = np.random.default_rng(0)
    n = 3
    # two segments: [0, 1] in steps 0-0.4-1, [1, 2] in steps 1-1.5-2
    ts = np.array([0.0, 0.4, 1.0, 1.0, 1.5, 2.0])
    ys = rng.normal(size=(6, n))
    t0, t1 = np.array([0.0, 0.4, 1.0, 1.5]), np.array([0.4, 1.0, 1.5, 2.0])
    F = rng.normal(size=(4, 7, n))
    dense = SegmentedDense(ts, ys, t0, t1, F, np.array([0, 3]), np.array([0, 2]))
    assert np.array_equal(dense(np.array([1.0]))[:, 0], ys[3])  # the later segment's start
    assert np.array_equal(dense(np.array([0.0]))[:, 0], ys[0])
    assert np.array_equal(dense(np.array([0.4]))[:, 0], _poly(F[0], 1.0) + ys[0])  # step 0's end, from the left
    assert np.array_equal(dense(np.array([1.7]))[:, 0], _poly(F[3], (1.7 - 1.5) / 0.5) + ys[4])
    assert math.isclose(float(dense(np.array([2.0]))[0, 0]), float(_poly(F[3], 1.0)[0] + ys[4, 0]))


def _poly(F, x):
    y = np.zeros(F.shape[1])
    for i in range(6, -1, -1):
        y += F[i]
        y *= x if (6 - i) % 2 == 0 else 1 - x
    return y


def _hop_h(pol, robot=R1):
    opts = SimulationOptions(rtol=1e-8, atol=1e-8, store_time_series=False, stop_on_violation=False)
    return simulate(robot, pol, 1.0, hops=1, options=opts).hops[0].h_r


def test_a_subclass_changing_the_noise_or_the_held_command_is_ticked_by_python():
    class Quiet(SampledCascadePD):
        def _gauss(self, std):
            return 0.0

    class Halved(SampledCascadePD):
        def held_command(self):
            U1, U2 = super().held_command()
            return 0.5 * U1, U2

        def __call__(self, phase, t, state):
            return self.held_command()

    for cls in (Quiet, Halved):
        fast = cls(R1, GAINS, SensorSpec(), ShapingSpec().linear(), ReboundFeedForward(0.45 * U1_MAX), seed=7)
        ref = type("Ref", (cls,), {"tick_spec": lambda self, phase: None})(
            R1, GAINS, SensorSpec(), ShapingSpec().linear(), ReboundFeedForward(0.45 * U1_MAX), seed=7)
        probe = cls(R1, GAINS, SensorSpec(), ShapingSpec().linear(), ReboundFeedForward(0.45 * U1_MAX))
        probe.sample(Phase.DROP, 0.0, simulate.__globals__["HybridState"](*([0.0] * 10)))
        assert probe.tick_spec(Phase.DROP) is None
        assert _hop_h(fast) == _hop_h(ref)  # Python's ticks, with the override, on both


def test_a_controller_sampled_off_its_sensor_period_is_ticked_by_python():
    pol = SampledCascadePD(R1, GAINS, SensorSpec(), ShapingSpec().linear(), ReboundFeedForward(0.45 * U1_MAX))
    pol.sample_period = 0.002  # the sensors still run at 1 kHz
    pol.sample(Phase.DROP, 0.0, simulate.__globals__["HybridState"](*([0.0] * 10)))
    assert pol.tick_spec(Phase.DROP) is None


def test_a_simulation_inside_the_controllers_update_does_not_disturb_the_ticks():
    """tick_update runs after the C run's outputs are copied out: a nested simulation there is harmless."""

    class Nested(CTicks):
        def tick_update(self, state, noise_at, pd_values):
            simulate(R1, ConstantReboundThrust(0.6, R1.weight), 0.5, hops=1,
                     options=SimulationOptions(store_time_series=False))
            super().tick_update(state, noise_at, pd_values)

    args = (R1, GAINS, SensorSpec(), ShapingSpec().linear(), ReboundFeedForward(0.45 * U1_MAX))
    nested, ref = Nested(*args, seed=7), PythonTicks(*args, seed=7)
    opts = SimulationOptions(rtol=1e-8, atol=1e-8, store_time_series=True, stop_on_violation=False)
    _assert_same_runs(*[simulate(R1, pol, 1.0, hops=1, options=opts) for pol in (nested, ref)])
    assert nested.c_runs >= 3
