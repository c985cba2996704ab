"""The digital cascade controller: sensor timing, dead reckoning, phase logic, mixing, feed-forward."""

import math

import numpy as np
import pytest

from mhrtrajopt.control import CascadeGains, ContinuousCascadePD, PDGains, ReboundFeedForward, SampledCascadePD, mix
from mhrtrajopt.control.spec import SensorSpec, Shaping, ShapingSpec
from mhrtrajopt.model import R1, hopper_model
from mhrtrajopt.sim import HybridState, Phase

GAINS = CascadeGains(PDGains(4.0, 0.6), PDGains(0.26, 0.32))
LINEAR = ShapingSpec(kind=Shaping.LINEAR)


def _state(x=0.0, theta=0.0, omega=0.0, vx=0.0):
    return HybridState(x, 1.0, theta, 0.0, vx, 0.0, omega, 0.0, 0.0, 0.0)


def test_mixer_keeps_both_pairs_within_their_range():
    fmax = R1.thrust_max_per_pair
    for U1, U2 in [(0.0, 1.0), (0.0, -1.0), (9.5, 2.0), (4.0, 0.5), (1.0, 9.0)]:
        u1, u2 = mix(U1, U2, fmax)
        f12, f34 = 0.5 * (u1 + u2), 0.5 * (u1 - u2)
        assert -1e-12 <= f12 <= fmax + 1e-12 and -1e-12 <= f34 <= fmax + 1e-12
        assert abs(u2) == min(abs(U2), fmax)  # attitude priority: U2 is kept (clipped to the range)
    assert mix(4.0, 0.5, fmax) == (4.0, 0.5)  # inside the band nothing moves


def test_the_law_turns_the_robot_towards_upright():
    # a positive pitch error must give a negative angular acceleration through the model
    p = R1.to_vector()
    pol = ContinuousCascadePD(R1, GAINS, LINEAR)
    for phase in (Phase.DROP, Phase.REBOUND):
        U1, U2 = pol(phase, 0.1, _state(theta=0.05))
        zdot = np.asarray(hopper_model().flight([0, 1, 0.05, 0, 0, 0], [U1, U2], p)).ravel()
        assert zdot[5] < 0
    assert pol(Phase.STANCE, 0.0, _state(theta=0.05)) == (0.0, 0.0)  # all off in stance


def test_position_cascade_only_in_rebound_and_tilts_towards_the_target():
    pol = ContinuousCascadePD(R1, GAINS, LINEAR, ReboundFeedForward(4.0), x_ref=1.0)
    # in the drop a position error gives no command (theta_d = 0)
    assert pol(Phase.DROP, 0.1, _state())[1] == 0.0
    # in the rebound the robot is 1 m short of x_ref: it must tilt to accelerate towards +x (theta_d < 0),
    # i.e. start rotating negative: U2 > 0 gives a negative torque (-U2 d_motor)
    U1, U2 = pol(Phase.REBOUND, 0.1, _state())
    assert U2 > 0 and U1 == 4.0


def test_sampled_controller_sensor_timing_and_latency():
    sensors = SensorSpec(mocap_latency=0.010, orientation_latency=0.0, dead_reckoning=False)
    ctrl = SampledCascadePD(R1, GAINS, sensors, LINEAR, ReboundFeedForward(4.0), noise=False)
    assert ctrl.sample_period == 1e-3
    T = 1e-3
    # x ramps at 1 m/s; theta ramps at 1 rad/s
    ctrl.sample(Phase.REBOUND, 0.0, _state())  # phase start: initialises the sensors
    seen_x, seen_theta = [], []
    for k in range(1, 31):
        t = k * T
        ctrl.sample(Phase.REBOUND, t, _state(x=t, theta=t, omega=1.0, vx=1.0))
        seen_x.append(ctrl._x_meas)
        seen_theta.append(ctrl._theta_est)
    # motion capture: a new frame every 10 ticks, 10 ticks old; velocity from frame differences
    assert seen_x[9] == pytest.approx(0.0) and seen_x[19] == pytest.approx(0.010) and seen_x[29] == pytest.approx(0.020)
    assert seen_x[18] == seen_x[10]  # held between frames
    assert ctrl._vx_est == pytest.approx(1.0)
    # orientation without dead reckoning: held for 5 ticks
    assert seen_theta[4] == pytest.approx(0.005) and seen_theta[5] == seen_theta[8] == pytest.approx(0.005)


def test_dead_reckoning_follows_the_gyro_between_readings():
    sensors = SensorSpec(orientation_latency=0.002)
    ctrl = SampledCascadePD(R1, GAINS, sensors, LINEAR, noise=False)
    ctrl.sample(Phase.DROP, 0.0, _state())
    for k in range(1, 23):
        t = k * 1e-3
        ctrl.sample(Phase.DROP, t, _state(theta=0.5 * t, omega=0.5))
    # the gyro integral re-applied on top of the 2 ms old reading gives the current angle
    assert ctrl._theta_est == pytest.approx(0.5 * 0.022, abs=1e-9)


def test_held_command_and_injected_feedforward():
    class Ramp:  # an externally given thrust schedule (phase, t) -> (U1, U2)
        def __call__(self, phase, t):
            return (2.0 + 10.0 * t, 0.0) if phase is Phase.REBOUND else (0.0, 0.0)

    ctrl = SampledCascadePD(R1, GAINS, SensorSpec(), ShapingSpec(), Ramp(), noise=False)
    ctrl.sample(Phase.REBOUND, 0.0, _state())
    ctrl.sample(Phase.REBOUND, 0.1, _state())
    assert ctrl(Phase.REBOUND, 0.1003, _state(theta=0.3)) == ctrl(Phase.REBOUND, 0.1007, _state())  # held
    assert ctrl(Phase.REBOUND, 0.1003, _state())[0] == pytest.approx(3.0)
    ctrl.sample(Phase.STANCE, 0.0, _state(theta=0.3))
    assert ctrl(Phase.STANCE, 0.0, _state()) == (0.0, 0.0)

    class Bad:
        def __call__(self, phase, t):
            return 3.0

    bad = SampledCascadePD(R1, GAINS, feedforward=Bad(), noise=False)
    with pytest.raises(TypeError, match=r"must return \(U1, U2\) in newtons, got 3.0"):
        bad.sample(Phase.DROP, 0.0, _state())


def test_noise_is_seeded():
    def run(seed):
        ctrl = SampledCascadePD(R1, GAINS, seed=seed)
        out = []
        for k in range(20):
            ctrl.sample(Phase.DROP, k * 1e-3, _state())
            out.append(ctrl(Phase.DROP, 0.0, _state())[1])
        return out

    assert run(3) == run(3) and run(3) != run(4)
    assert math.isfinite(sum(run(3)))


def test_the_actuator_delay_holds_back_every_command_by_whole_ticks():
    sensors = SensorSpec(actuator_delay=0.003)
    ctrl = SampledCascadePD(R1, GAINS, sensors, LINEAR, ReboundFeedForward(4.0), noise=False)
    plain = SampledCascadePD(R1, GAINS, SensorSpec(), LINEAR, ReboundFeedForward(4.0), noise=False)
    seen, ref = [], []
    for k in range(12):
        st = _state(theta=0.01 * k)
        for c, out in ((ctrl, seen), (plain, ref)):
            c.sample(Phase.REBOUND, k * 1e-3 if k else 0.0, st)
            out.append(c(Phase.REBOUND, 0.0, st))
    assert seen[:3] == [(0.0, 0.0)] * 3  # nothing reaches the motors for 3 ticks
    assert seen[3:] == ref[:-3]


def test_motion_capture_orientation_is_read_at_its_rate_and_latency():
    # without dead reckoning the pitch estimate is the motion-capture frame: every 10 ticks, 10 ticks old
    sensors = SensorSpec(orientation_source="mocap", dead_reckoning=False)
    ctrl = SampledCascadePD(R1, GAINS, sensors, LINEAR, noise=False)
    ctrl.sample(Phase.DROP, 0.0, _state())
    est = []
    for k in range(1, 31):
        ctrl.sample(Phase.DROP, k * 1e-3, _state(theta=k * 1e-3))
        est.append(ctrl._theta_est)
    assert est[8] == 0.0 and est[9] == pytest.approx(0.0) and est[19] == pytest.approx(0.010)
    assert est[25] == est[20] == pytest.approx(0.010) and est[29] == pytest.approx(0.020)


def test_the_apex_is_measured_from_the_motion_capture_height():
    ctrl = SampledCascadePD(R1, GAINS, SensorSpec(), LINEAR, noise=False)
    y = 1.0 + R1.l_f0
    ctrl.sample(Phase.DROP, 0.0, HybridState(0.0, y, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0))
    assert ctrl.measured_apex == pytest.approx(1.0, abs=1e-12)
    for k in range(1, 11):  # the next frame (10 ticks) carries the height 10 ms before it
        ctrl.sample(Phase.DROP, k * 1e-3, HybridState(0.0, y - 0.1 * k, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0))
    assert ctrl.measured_apex == pytest.approx(1.0, abs=1e-12)
    assert ctrl.effort.ticks == 11 and ctrl.effort.pd_max == 0.0  # the first sample reads the sensors too
