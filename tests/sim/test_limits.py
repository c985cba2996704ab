"""Derived phase-time limits and the ideal-motor threshold (mhrtrajopt.sim.limits)."""

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.integrate import solve_ivp

from mhrtrajopt.model import R1, R2
from mhrtrajopt.sim import limits


def _integrated_fall(h, vy0, g, v_t):
    """Time to fall h under g and quadratic drag (terminal velocity v_t), by integration [s]."""
    def rhs(t, s):
        y, v = s
        return [v, -g - g * v * abs(v) / v_t**2]

    hit = lambda t, s: s[0] + h  # noqa: E731
    hit.terminal, hit.direction = True, -1
    sol = solve_ivp(rhs, (0, 1e4), [0.0, vy0], events=hit, rtol=1e-12, atol=1e-12)
    return sol.t_events[0][0]


@pytest.mark.parametrize("h, vy0", [(0.5, 0.0), (32.0, 0.0), (150.0, 0.0), (3.0, 2.5), (1e-3, 0.0)])
def test_fall_time_is_the_fall_with_drag(h, vy0):
    g, v_t = 9.81, 12.9
    # starting at rest it is exact; rising first it stops the rise, then falls from rest (exact too)
    assert_allclose(limits.fall_time(h, vy0, g, v_t), _integrated_fall(h, vy0, g, v_t), rtol=1e-8)


def test_fall_time_without_drag_and_for_a_descent():
    assert_allclose(limits.fall_time(2.0, 0.0, 9.81, math.inf), math.sqrt(2 * 2.0 / 9.81), rtol=1e-14)
    assert_allclose(limits.fall_time(2.0, 3.0, 9.81, math.inf), 3.0 / 9.81 + math.sqrt(2 * (2.0 + 9 / 19.62) / 9.81))
    # a descent at vy0 < 0 is bounded by the fall from rest
    assert _integrated_fall(5.0, -4.0, 9.81, 12.9) <= limits.fall_time(5.0, -4.0, 9.81, 12.9)
    # a huge height does not overflow: the time tends to h / v_t
    assert_allclose(limits.fall_time(1e6, 0.0, 9.81, 12.9), 1e6 / 12.9, rtol=1e-3)


def test_rise_time_is_the_time_to_apex_with_drag():
    g, v_t, vy0 = 9.81 * 0.2, 12.9 * math.sqrt(0.2), 4.0

    def rhs(t, s):
        return [-g - g * s[0] * abs(s[0]) / v_t**2]

    apex = lambda t, s: s[0]  # noqa: E731
    apex.terminal = True
    sol = solve_ivp(rhs, (0, 100), [vy0], events=apex, rtol=1e-12, atol=1e-12)
    assert_allclose(limits.rise_time(vy0, g, v_t), sol.t_events[0][0], rtol=1e-8)
    assert limits.rise_time(-1.0, g, v_t) == 0.0


def test_phase_limits_scale_with_height_and_thrust_and_keep_the_floor():
    floor, k = limits.PHASE_TIME_FLOOR, limits.PHASE_TIME_MULTIPLE
    assert limits.drop_time_limit(R1, 1.0, 0.0, 0.0) == floor  # short phases: the floor
    t150 = limits.fall_time(150.0, 0.0, R1.g, R1.terminal_velocity)
    assert_allclose(limits.drop_time_limit(R1, 150.0, 0.0, 0.0), k * t150)
    # drop thrust slows the fall: the limit grows with it; at thrust >= weight only the floor bounds it
    assert limits.drop_time_limit(R1, 150.0, 0.0, 0.5) > limits.drop_time_limit(R1, 150.0, 0.0, 0.0)
    assert limits.drop_time_limit(R1, 150.0, 0.0, 1.2) == floor
    # a rebound at 99 % of the weight from 3 m/s: gravity 0.01 g against drag with terminal velocity 0.1 v_t
    t_up = limits.rise_time(3.0, 0.01 * R2.g, 0.1 * R2.terminal_velocity)
    assert t_up > 15.0
    assert_allclose(limits.rebound_time_limit(R2, 3.0, 0.99), k * t_up, rtol=1e-9)
    assert limits.rebound_time_limit(R2, 3.0, 1.0) == floor
    assert limits.stance_time_limit(R1) == floor
    soft = R1.replace(k_spring=0.05, r_prestretch=0.0)  # half period pi sqrt(0.588 / 0.05) = 341 s
    assert_allclose(limits.stance_time_limit(soft), k * (math.pi * math.sqrt(0.588 / 0.05) + 3.0 / 0.05))


def test_ideal_motor_threshold_is_a_thousandth_of_the_shortest_time_scale():
    half_period = math.pi * math.sqrt(R1.m_body / R1.k_spring)
    assert_allclose(limits.ideal_motor_threshold(R1), 1e-3 * half_period)
    assert 5e-5 < limits.ideal_motor_threshold(R1) < 2e-4  # about 1e-4 s for the paper's robots
    assert_allclose(limits.ideal_motor_threshold(R1, sample_period=1e-3), 1e-6)
    assert R1.tau_motor > 100 * limits.ideal_motor_threshold(R1) and np.isfinite(R2.tau_motor)
