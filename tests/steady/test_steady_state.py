"""Steady states, the apex map and its equilibria."""

import math
from dataclasses import dataclass
from pathlib import Path

import pytest
from numpy.testing import assert_allclose

from mhrtrajopt.steady import (
    NO_SERIES_OPTIONS,
    apex_map,
    equilibrium_height,
    find_steady_state,
    reachable_heights,
)
from mhrtrajopt.errors import Unreachable
from mhrtrajopt.model import R1, R2, load_robot
from mhrtrajopt.sim import ApexState, Phase, initial_apex, simulate, simulate_hop
from mhrtrajopt.sim.policy import FreeParameter
from mhrtrajopt.sim.strategies import Criterion, make_strategy


@pytest.mark.parametrize(
    "robot, height, criterion, kwargs",
    [
        (R1, 1.0, "C1", {}),
        (R1, 2.0, "C2", {}),
        (R2, 1.0, "C3", {"alpha_p": 1.25}),
        (R2, 2.0, "C3", {"alpha_p": 0.8}),
    ],
)
def test_steady_state_holds_the_height_for_ten_hops(robot, height, criterion, kwargs):
    ss = find_steady_state(robot, height, criterion, **kwargs)
    assert ss.criterion is Criterion(criterion) and ss.height == height
    assert ss.parameter == ("on_time" if criterion == "C3" else "alpha_p")
    assert abs(ss.delta_rd - 1.0) < 1e-5  # root found to rtol 1e-6 in the parameter
    assert ss.n_simulations <= 25  # keeps the finder cheap
    assert 0.0 < ss.alpha_r < ss.alpha_p and 0.0 < ss.twr_cyc < ss.alpha_r
    # re-simulated from its periodic state for 10 hops, the gait stays within 1 % of the height
    res = ss.simulate(10, options=NO_SERIES_OPTIONS)
    assert res.termination == "completed" and len(res.hops) == 10
    heights = [hop.h_r for hop in res.hops]
    assert max(abs(h - height) for h in heights) < 0.01 * height, heights
    # with the default 30 ms lag even a start with the motors off (sim.simulate) stays within 1 %
    res = simulate(robot, ss.policy(), height, hops=10, options=NO_SERIES_OPTIONS)
    assert max(abs(hop.h_r - height) for hop in res.hops) < 0.01 * height


@pytest.mark.parametrize("name, criterion", [("r1", "C1"), ("r2", "C2")])
def test_steady_state_of_the_calibrated_robots_holds_for_ten_hops(name, criterion):
    # the calibrated ~0.1 s motor lag makes the motor state matter: re-simulate from the periodic state
    robot = load_robot(Path(__file__).resolve().parents[2] / "problems" / "robots" / f"{name}_calibrated.toml")
    ss = find_steady_state(robot, 1.0, criterion)
    res = ss.simulate(10, options=NO_SERIES_OPTIONS)
    assert res.inputs["apex_thrust"] == list(ss.apex_thrust) and ss.apex_thrust[0] > 0
    assert max(abs(hop.h_r - 1.0) for hop in res.hops) < 0.01, [hop.h_r for hop in res.hops]
    # heights chain hop to hop and the clock runs on
    assert res.hops[1].h_d == pytest.approx(res.hops[0].h_r, rel=1e-9)
    assert res.hops[1].phases[0].t[0] == pytest.approx(res.hops[0].phases[-1].t[-1], rel=1e-12)


def test_c1_just_above_the_steady_state_accumulates_and_just_below_dissipates():
    ss = find_steady_state(R1, 1.0, "C1")
    for factor, sign in ((1.03, +1), (0.97, -1)):
        policy = make_strategy("C1", R1, alpha_p=ss.alpha_p * factor)
        heights = [1.0] + [hop.h_r for hop in simulate(R1, policy, 1.0, hops=5, options=NO_SERIES_OPTIONS).hops]
        steps = [b - a for a, b in zip(heights, heights[1:])]
        assert all(sign * s > 0 for s in steps), (factor, heights)


def test_ideal_motors_reach_the_prescribed_thrust():
    ideal = R1.replace(tau_motor=0.0)
    ss = find_steady_state(ideal, 1.0, "C1")
    assert_allclose(ss.alpha_r, ss.alpha_p, rtol=1e-9)
    # model contract section 7: C1 at 0.6 from 1 m gives delta_rd = 1.0954, so holding 1 m needs less than 0.6
    assert 0.4 < ss.alpha_p < 0.6


def test_periodic_apex_thrust_is_the_hops_own_end_thrust():
    policy = make_strategy("C1", R1, alpha_p=0.65)
    settled = apex_map(R1, policy, 1.0, apex_thrust="settled")
    periodic = apex_map(R1, policy, 1.0)
    # the carried-over thrust softens the landing: the ratios differ by more than the solver noise
    assert abs(periodic.delta_rd - settled.delta_rd) > 1e-3
    _, nxt = simulate_hop(R1, policy, initial_apex(R1, 1.0, policy=policy), options=NO_SERIES_OPTIONS)
    again, _ = simulate_hop(R1, policy, ApexState(initial_apex(R1, 1.0).z, nxt.thrust), options=NO_SERIES_OPTIONS)
    assert_allclose(periodic.delta_rd, again.delta_rd, rtol=1e-6)


def test_apex_map_accepts_a_steady_state_and_explicit_thrust():
    ss = find_steady_state(R2, 1.0, "C1")
    assert_allclose(apex_map(R2, ss, 1.0).delta_rd, 1.0, atol=1e-5)
    hop = apex_map(R2, ss.policy(), 1.0, apex_thrust=ss.apex_thrust)
    assert_allclose(hop.delta_rd, ss.delta_rd, rtol=1e-9)
    with pytest.raises(ValueError, match="apex_thrust = 'warm'; valid: 'periodic', 'settled'"):
        apex_map(R2, ss, 1.0, apex_thrust="warm")
    with pytest.raises(ValueError, match="h = -1.0 m is not allowed"):
        apex_map(R2, ss, -1.0)
    with pytest.raises(TypeError, match="policy_or_strategy must be a thrust policy"):
        apex_map(R2, "C1", 1.0)


def test_equilibrium_is_the_stable_fixed_point_of_the_apex_map():
    ss = find_steady_state(R1, 2.0, "C1")
    eq = equilibrium_height(R1, "C1", ss.alpha_p)
    # the fixed point at the steady-state alpha_p is the steady-state height
    assert_allclose(eq.height, 2.0, rtol=1e-4)
    assert eq.stable and 0.0 < eq.slope < 1.0  # drag and damping grow with height: a stable, monotone map
    assert_allclose(apex_map(R1, eq, eq.height).delta_rd, 1.0, atol=1e-5)
    assert_allclose(eq.alpha_r, ss.alpha_r, rtol=1e-4)
    local = equilibrium_height(R1, "C1", ss.alpha_p, h_guess=1.0)
    assert_allclose(local.height, eq.height, rtol=1e-5)


def test_c2_map_has_a_lower_unstable_and_an_upper_stable_fixed_point():
    # below a low height the liftoff speed never reaches the 1 m/s switch: the map loses height there
    eq = equilibrium_height(R1, "C2", 0.8)
    assert len(eq.fixed_points) == 2
    (h_low, s_low), (h_high, s_high) = eq.fixed_points
    assert h_low < h_high and abs(s_low) > 1.0 and abs(s_high) < 1.0
    assert eq.height == h_high and eq.stable
    low, high = reachable_heights(R1, "C2", 0.8)
    assert_allclose([low, high], [h_low, h_high], rtol=1e-3)


def test_equilibrium_without_a_fixed_point_says_so():
    with pytest.raises(Unreachable, match=r"no fixed point of the apex map in h_bounds = \[0.05, 40\] m.*below 1") as err:
        equilibrium_height(R1, "C0", 0.0)
    assert err.value.details["h_bounds_m"] == [0.05, 40.0] and err.value.details["strategy"] == {"strategy": "C0"}
    with pytest.raises(Unreachable, match=r"\{'strategy': 'C1', 'alpha_p': 0.01\} loses height .* at every height"):
        reachable_heights(R1, "C1", 0.01)
    with pytest.raises(ValueError, match="criterion C3 needs on_time"):
        equilibrium_height(R1, "C3", 1.2)


@pytest.mark.parametrize(
    "kwargs, message",
    [
        (dict(criterion="C4"), "unknown strategy 'C4'; valid strategies: C0, C1, C2, C3"),
        (dict(criterion="C0"), "C0 .* has no free parameter.*valid criteria for a steady state: C1, C2, C3"),
        (dict(criterion="C3", alpha_p=-0.2), r"alpha_p = -20 % is not allowed: it must lie in \[0, 146.3\] %"),
        (dict(criterion="C3", alpha_p=1.6), r"alpha_p = 160 % is not allowed: it must lie in \[0, 146.3\] %"),
        (dict(criterion="C3"), "criterion C3 needs alpha_p"),
        (dict(criterion="C1", alpha_p=0.6), "alpha_p is the free parameter of C1"),
        (dict(criterion="C1", height=0.0), "height = 0.0 m is not allowed"),
    ],
)
def test_bad_steady_state_input_gets_a_clear_error(kwargs, message):
    kwargs.setdefault("height", 1.0)
    with pytest.raises(ValueError, match=message):
        find_steady_state(R1, **kwargs)


def test_unreachable_height_names_the_reachable_range():
    # C3 at 60 %: thrust over the whole rebound (C1 at 60 %) holds only heights below about 0.8 m
    with pytest.raises(Unreachable) as err:
        find_steady_state(R1, 3.0, "C3", alpha_p=0.6)
    assert not isinstance(err.value, ValueError)  # a physical limit, not bad input (exit status 1, not 2)
    text = str(err.value)
    assert "height 3 m cannot be held with C3 at alpha_p = 60 %" in text
    assert "even thrust over the whole rebound gives delta_rd" in text
    assert "the reachable heights are about [" in text
    low, high = reachable_heights(R1, "C1", 0.6)
    assert f"{high:.4g} m]" in text and high < 3.0
    details = err.value.details
    assert details["height_m"] == 3.0 and details["parameter"]["name"] == "on_time"
    assert details["strategy"]["strategy"] == "C3" and details["delta_rd_at_limit"] < 1.0
    # the search stopped where the on-time covers the rebound (more on-time changes nothing)
    assert f"on-times beyond {details['limit']:.4g} s" in text
    # C2 from a very low apex: the 1 m/s switch is never reached, whatever alpha_p
    with pytest.raises(Unreachable, match=r"even alpha_p = alpha_max = 146.3 % gives delta_rd = 0.\d+ < 1"):
        find_steady_state(R1, 0.05, "C2")
    assert not math.isnan(high)


@pytest.mark.parametrize("criterion, kwargs", [("C1", {}), ("C2", {}), ("C3", {"alpha_p": 0.6})])
def test_unreachable_is_typed_and_names_strategy_and_height(criterion, kwargs):
    weak = R1.with_alpha_max(0.62)  # C1 at 62 % holds only heights below about 1 m
    with pytest.raises(Unreachable) as err:
        find_steady_state(weak, 3.0, criterion, explain_unreachable=False, **kwargs)
    text = str(err.value)
    assert text.startswith(f"height 3 m cannot be held with {criterion}")
    assert err.value.details["delta_rd_at_limit"] < 1.0
    if criterion != "C3":
        assert err.value.details["limit"] == weak.alpha_max and f"alpha_max = {100 * weak.alpha_max:.4g} %" in text


def test_bad_input_is_still_a_value_error_not_unreachable():
    for kwargs in (dict(criterion="C1", guess=2.0), dict(criterion="C3", alpha_p=1.0, guess=-0.1),
                   dict(criterion="C2", threshold=-1.0), dict(criterion="C1", height=math.nan)):
        kwargs.setdefault("height", 1.0)
        with pytest.raises(ValueError) as err:
            find_steady_state(R1, **kwargs)
        assert not isinstance(err.value, Unreachable)
    with pytest.raises(ValueError, match=r"guess = 200 % is not allowed for alpha_p: .*\[0, 146.3\] %"):
        find_steady_state(R1, 1.0, "C1", guess=2.0)
    with pytest.raises(ValueError, match=r"guess = -0.1 s is not allowed for on_time"):
        find_steady_state(R1, 1.0, "C3", alpha_p=1.0, guess=-0.1)


# --------------------------------------------------------------------------
# one root finder over the strategy's free parameter
# --------------------------------------------------------------------------
@pytest.mark.parametrize("criterion, kwargs", [("C1", {}), ("C2", {"threshold": 1.0}), ("C3", {"alpha_p": 1.25})])
def test_steady_state_of_a_strategy_object_is_that_of_its_criterion(criterion, kwargs):
    # the criterion path only builds the strategy: handing the strategy itself gives the same numbers
    ss = find_steady_state(R2, 1.0, criterion, **kwargs)
    strategy = make_strategy(criterion, R2, alpha_p=kwargs.get("alpha_p", 0.3), threshold=kwargs.get("threshold", 1.0),
                             on_time=0.05)
    again = find_steady_state(R2, 1.0, strategy)
    assert again.value == ss.value and again.delta_rd == ss.delta_rd and again.twr_cyc == ss.twr_cyc
    assert again.n_simulations == ss.n_simulations and again.to_dict() == ss.to_dict()
    param = strategy.free_parameter(R2)
    assert ss.parameter == param.name and ss.policy() == strategy.with_value(ss.value)
    assert ss.criterion is Criterion(criterion)
    if criterion == "C3":
        assert math.isnan(ss.threshold) and ss.on_time == ss.value and ss.alpha_p == 1.25
    else:
        assert ss.threshold == {"C1": 0.0, "C2": 1.0}[criterion] and ss.alpha_p == ss.value and ss.on_time is None
    # a guess near the root finds the same root (to the finder's rtol = 1e-6 in the parameter)
    warm = find_steady_state(R2, 1.0, strategy, guess=1.05 * ss.value)
    assert_allclose(warm.value, ss.value, rtol=2e-6)
    with pytest.raises(ValueError, match="belong to the strategy object"):
        find_steady_state(R2, 1.0, strategy, alpha_p=0.5)


@dataclass(frozen=True)
class _LevelThrust:
    """A strategy the package does not know: C1 with its own class (no criterion, no threshold)."""

    level: float
    weight: float

    def __call__(self, phase, t, state):
        return (self.level * self.weight, 0.0) if phase is Phase.REBOUND and state.vy >= 0.0 else (0.0, 0.0)

    def free_parameter(self, robot):
        return FreeParameter(name="level", unit="-", lower=0.0, upper=robot.alpha_max, start=0.6, step=0.05,
                             scales_thrust=True)

    def with_value(self, value):
        return _LevelThrust(float(value), self.weight)


def test_a_new_strategy_holds_a_height_with_no_edits_elsewhere():
    ss = find_steady_state(R1, 1.0, _LevelThrust(0.0, R1.weight))
    c1 = find_steady_state(R1, 1.0, "C1")
    assert ss.parameter == "level" and ss.criterion is None and ss.policy() == _LevelThrust(ss.value, R1.weight)
    assert_allclose(ss.value, c1.value, rtol=1e-5)  # the same physics as C1, found by the same finder
    assert abs(ss.delta_rd - 1.0) < 1e-5
    assert ss.to_dict()["policy"] == {"strategy": "_LevelThrust"}
    with pytest.raises(Unreachable, match=r"height 3 m cannot be held with \{'strategy': '_LevelThrust'\}: even "
                                          r"level = 0.62 \[-\] gives delta_rd = 0.\d+ < 1"):
        find_steady_state(R1.with_alpha_max(0.62), 3.0, _LevelThrust(0.0, R1.weight), explain_unreachable=False)


def test_a_newton_first_step_brackets_tightly_and_finds_the_same_root():
    """``_bracket`` with a slope: a first move one Newton step (plus half the tolerance) past the start;
    a wrong slope (too small or too large) still brackets the root, and Brent finds it to 1e-6."""
    from mhrtrajopt.roots import brentq
    from mhrtrajopt.steady.apex import _RTOL, _XTOL, _bracket

    root = 0.61803398875

    def make():
        calls = []

        def f(x):
            calls.append(x)
            return math.expm1(3.0 * (x - root)) + 0.2 * (x - root) ** 2
        return f, calls

    x0 = root * (1 - 2e-4)
    for slope, most in ((3.0, 3), (3.6, 8), (1.0, 12), (30.0, 12)):
        f, calls = make()
        a, b = _bracket(f, 0.0, 1.0, x0, 0.01 * x0, slope=slope)
        assert f(a) <= 0 <= f(b)
        x = brentq(f, a, b, xtol=_XTOL, rtol=_RTOL)
        assert abs(x - root) <= _XTOL + _RTOL * root
        assert len(set(calls)) <= most, (slope, len(set(calls)))
    f, calls = make()  # the search without a slope: its 1 % first step
    a, b = _bracket(f, 0.0, 1.0, x0, 0.01 * x0)
    brentq(f, a, b, xtol=_XTOL, rtol=_RTOL)
    assert len(set(calls)) > 3


def test_a_steady_state_started_from_a_neighbour_is_the_same_state():
    ref = find_steady_state(R1, 1.0, "C1", options=NO_SERIES_OPTIONS)
    assert ref.slope > 0
    # the slope is the secant near the root: it agrees with a central difference of delta_rd
    step = 1e-4
    up, down = (apex_map(R1, make_strategy("C1", R1, alpha_p=ref.alpha_p + s), 1.0, NO_SERIES_OPTIONS)
                for s in (step, -step))
    assert ref.slope == pytest.approx((up.delta_rd - down.delta_rd) / (2 * step), rel=0.02)
    near = find_steady_state(R1, 1.0, "C1", options=NO_SERIES_OPTIONS, guess=ref.alpha_p * 1.001, slope=ref.slope,
                             apex_thrust=tuple(v * 1.001 for v in ref.apex_thrust))
    assert near.alpha_p == pytest.approx(ref.alpha_p, rel=2e-6)
    assert near.apex_thrust == pytest.approx(ref.apex_thrust, abs=2e-5 * R1.weight)
    assert near.n_simulations < ref.n_simulations
