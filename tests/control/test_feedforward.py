"""Energy-knob feed-forwards: exact impulses, clipping, the periodic knob of each family, hover calibration."""

import math

import numpy as np
import pytest

from mhrtrajopt.control import (
    C1Knob,
    C3Knob,
    FeedForwardPolicy,
    ReboundFeedForward,
    TimedReboundFeedForward,
    TrimmedFeedForward,
    steady_knob,
)
from mhrtrajopt.control.feedforward import SIM_OPTIONS, _carried
from mhrtrajopt.errors import Unreachable
from mhrtrajopt.model import R1
from mhrtrajopt.sim import Phase


def test_the_timed_burst_delivers_its_impulse_exactly_when_held_per_period():
    """A controller holds each tick's command for one period: the held commands must integrate to U1 * on_time,
    whatever the on-time's position between ticks (so the knob moves the impulse continuously)."""
    T = 1e-3
    for on_time in (0.0, 0.1234, 0.15, 0.0005):
        ff = TimedReboundFeedForward(6.0, on_time, T)
        ticks = np.arange(0, 400) * T
        impulse = sum(ff(Phase.REBOUND, t)[0] for t in ticks) * T
        assert impulse == pytest.approx(6.0 * on_time, abs=1e-12)
    assert TimedReboundFeedForward(6.0, 0.1)(Phase.DROP, 0.0) == (0.0, 0.0)
    with pytest.raises(ValueError, match="on_time = -0.1 is not allowed"):
        TimedReboundFeedForward(6.0, -0.1)


def test_the_trim_moves_only_the_rebound_and_stays_in_the_motors_range():
    base = ReboundFeedForward(9.0)
    up = TrimmedFeedForward(base, 2.0, U1_max=10.0)
    down = TrimmedFeedForward(base, -12.0, U1_max=10.0)
    assert up(Phase.REBOUND, 0.1) == (10.0, 0.0)  # clipped at both pairs' full thrust
    assert down(Phase.REBOUND, 0.1) == (0.0, 0.0)  # the rotors only push
    assert up(Phase.STANCE, 0.0) == base(Phase.STANCE, 0.0) == (0.0, 0.0)
    assert TrimmedFeedForward(base, 0.5, 20.0, scale=1.1)(Phase.REBOUND, 0.0)[0] == pytest.approx(9.0 * 1.1 + 0.5)


def test_the_c1_knob_reproduces_the_steady_c1_thrust(alpha_r1):
    knob = C1Knob.for_robot(R1)
    assert (knob.lower, knob.upper) == (0.0, 0.95)
    assert steady_knob(R1, knob, 1.0) == pytest.approx(alpha_r1, abs=2e-5)


def test_the_c3_on_time_holds_the_height_and_a_weak_robot_is_unreachable():
    knob = C3Knob.for_robot(R1, 1.25)
    on = steady_knob(R1, knob, 1.0)
    assert 0.05 < on < 0.4
    hop, nxt = _carried(R1, FeedForwardPolicy(knob.at(on, 1.0)), 1.0, SIM_OPTIONS)
    assert nxt is not None and hop.h_r == pytest.approx(1.0, abs=1e-4)
    with pytest.raises(ValueError, match=r"C3 alpha_p = 200 % is not allowed: it must lie in \(0, 146.3\] %"):
        C3Knob.for_robot(R1, 2.0)
    weak = R1.replace(thrust_max_per_motor=0.5)
    with pytest.raises(Unreachable, match="the C1 feed-forward cannot hold a 1 m hop: even alpha_p = 0.2925"):
        steady_knob(weak, C1Knob.for_robot(weak), 1.0)


def test_a_hover_calibration_scales_every_thrust_with_the_measured_weight():
    heavy = 1.2 * R1.weight
    c1 = C1Knob.for_robot(R1).calibrated(heavy)
    assert c1.at(0.6, 1.0)(Phase.REBOUND, 0.0)[0] == pytest.approx(0.6 * heavy)
    c3 = C3Knob.for_robot(R1, 1.25).calibrated(heavy)
    assert c3.at(0.1, 1.0)(Phase.REBOUND, 0.0)[0] == pytest.approx(1.25 * heavy)
    assert math.isclose(c3.calibrated(R1.weight).U1, 1.25 * R1.weight)
