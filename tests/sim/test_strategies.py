"""The paper's strategies C0-C3 as policies: switching, parameters, bad input."""

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from mhrtrajopt.model import R1, R2
from mhrtrajopt.sim import ConstantReboundThrust, NoThrust, Phase, SimulationOptions, simulate
from mhrtrajopt.sim.policy import HybridState
from mhrtrajopt.sim.strategies import (
    Criterion,
    ReboundSpeedThrust,
    TimedReboundThrust,
    check_alpha_p,
    make_strategy,
)

IDEAL_R1 = R1.replace(tau_motor=0.0)


def _state(vy: float) -> HybridState:
    return HybridState(0.0, 1.0, 0.0, 0.0, 0.0, vy, 0.0, 0.0, 0.0, 0.0)


def test_criterion_parse_accepts_names_and_lists_valid_values():
    assert Criterion.parse("c2") is Criterion.C2
    assert Criterion.parse(Criterion.C3) is Criterion.C3
    with pytest.raises(ValueError, match="unknown strategy 'C7'; valid strategies: C0, C1, C2, C3"):
        Criterion.parse("C7")


def test_make_strategy_returns_the_policy_of_each_criterion():
    assert isinstance(make_strategy("C0", R1), NoThrust)
    c1 = make_strategy("C1", R1, alpha_p=0.6)
    assert isinstance(c1, ConstantReboundThrust) and c1.describe() == {"strategy": "C1", "alpha_p": 0.6}
    c1_drop = make_strategy("C1", R1, alpha_p=0.6, thrust_in_drop=True)
    assert isinstance(c1_drop, ReboundSpeedThrust) and c1_drop.threshold == 0.0
    assert c1_drop.describe()["strategy"] == "C1" and c1_drop.describe()["thrust_in_drop"] is True
    c2 = make_strategy("C2", R1, alpha_p=0.7, threshold=1.5)
    assert c2.describe() == {"strategy": "C2", "alpha_p": 0.7, "threshold": 1.5, "thrust_in_drop": False,
                             "thrust_in_stance": False}
    c3 = make_strategy("C3", R2, alpha_p=1.2, on_time=0.2)
    assert isinstance(c3, TimedReboundThrust)
    assert c3.describe() == {"strategy": "C3", "alpha_p": 1.2, "on_time": 0.2, "thrust_in_drop": False,
                             "thrust_in_stance": False}
    assert c3.weight == R2.weight


def test_commands_follow_the_criteria():
    w = R1.weight
    c2 = make_strategy("C2", R1, alpha_p=0.7)
    assert c2(Phase.REBOUND, 0.1, _state(1.0)) == (0.7 * w, 0.0)  # on at the threshold (>=)
    assert c2(Phase.REBOUND, 0.1, _state(0.99)) == (0.0, 0.0)
    assert c2(Phase.DROP, 0.1, _state(-3.0)) == (0.0, 0.0)
    assert c2(Phase.STANCE, 0.01, _state(0.0)) == (0.0, 0.0)
    c3 = make_strategy("C3", R1, alpha_p=1.1, on_time=0.2)
    assert c3(Phase.REBOUND, 0.199, _state(0.5)) == (1.1 * w, 0.0)
    assert c3(Phase.REBOUND, 0.2, _state(3.0)) == (0.0, 0.0)
    both = make_strategy("C3", R1, alpha_p=0.5, on_time=0.2, thrust_in_drop=True, thrust_in_stance=True)
    assert both(Phase.DROP, 5.0, _state(-3.0)) == (0.5 * w, 0.0)
    assert both(Phase.STANCE, 0.05, _state(0.0)) == (0.5 * w, 0.0)
    # switching surfaces change sign exactly where the command jumps
    (g2,) = c2.switching_functions(Phase.REBOUND)
    assert g2(0.0, _state(1.0)) == 0.0 and g2(0.0, _state(2.0)) > 0 > g2(0.0, _state(0.5))
    (g3,) = c3.switching_functions(Phase.REBOUND)
    assert g3(0.2, _state(0.0)) == 0.0
    assert c2.switching_functions(Phase.DROP) == [] and c3.switching_functions(Phase.STANCE) == []


@pytest.mark.parametrize(
    "kwargs, message",
    [
        (dict(name="C1", alpha_p=-0.1), r"alpha_p = -10 % is not allowed: it must lie in \[0, 146.3\] %"),
        (dict(name="C2", alpha_p=1.5), r"alpha_p = 150 % is not allowed: it must lie in \[0, 146.3\] %"),
        (dict(name="C3", alpha_p=math.nan, on_time=0.1), "alpha_p = nan % is not allowed"),
        (dict(name="C3", alpha_p=0.9), "criterion C3 needs on_time"),
        (dict(name="C3", alpha_p=0.9, on_time=-0.1), "on_time = -0.1 s is not allowed"),
        (dict(name="C2", alpha_p=0.9, threshold=0.0), "threshold = 0.0 m/s is not allowed for C2"),
        (dict(name="C5", alpha_p=0.9), "valid strategies: C0, C1, C2, C3"),
    ],
)
def test_bad_strategy_input_gets_a_clear_error(kwargs, message):
    name = kwargs.pop("name")
    with pytest.raises(ValueError, match=message):
        make_strategy(name, R1, **kwargs)


def test_policy_classes_validate_their_fields():
    with pytest.raises(ValueError, match="threshold = -1.0 m/s is not allowed"):
        ReboundSpeedThrust(alpha_p=0.5, weight=6.8, threshold=-1.0)
    with pytest.raises(ValueError, match="weight = 0.0 N is not allowed"):
        TimedReboundThrust(alpha_p=0.5, weight=0.0, on_time=0.1)
    assert check_alpha_p(R1.alpha_max, R1) == R1.alpha_max  # the limit itself is allowed


def test_c2_switches_off_exactly_at_the_threshold_speed():
    # ideal motors: the actual thrust is the command, so the rebound impulse is alpha_p m_T g t_switch
    alpha = 0.7
    res = simulate(IDEAL_R1, make_strategy("C2", IDEAL_R1, alpha_p=alpha), 1.0)
    hop = res.hops[0]
    reb = hop.phase("rebound")
    t_switch = hop.info["impulse_per_phase"]["rebound"] / (alpha * IDEAL_R1.weight)
    vy_at_switch = np.interp(reb.t[0] + t_switch, reb.t, reb.vy)
    assert_allclose(vy_at_switch, 1.0, atol=2e-3)  # linear interpolation of 1 ms samples
    on = reb.U1 > 0
    assert np.all(reb.vy[on] >= 1.0 - 1e-9) and np.all(reb.vy[~on] <= 1.0 + 1e-9)
    assert 0.0 < hop.alpha_r < alpha


def test_c3_thrust_impulse_is_alpha_p_weight_on_time():
    alpha, on_time = 1.2, 0.15
    hop = simulate(IDEAL_R1, make_strategy("C3", IDEAL_R1, alpha_p=alpha, on_time=on_time), 1.0).hops[0]
    # the time switch is an event of the simulator: the impulse is exact to integrator tolerance
    assert_allclose(hop.info["impulse_per_phase"]["rebound"], alpha * IDEAL_R1.weight * on_time, rtol=1e-8)
    assert_allclose(hop.alpha_r, alpha * on_time / hop.durations["rebound"], rtol=1e-8)


def test_c3_on_time_longer_than_the_rebound_is_c1():
    alpha = 0.6
    c3 = simulate(R1, make_strategy("C3", R1, alpha_p=alpha, on_time=5.0), 1.0).hops[0]
    c1 = simulate(R1, make_strategy("C1", R1, alpha_p=alpha), 1.0).hops[0]
    assert_allclose(c3.delta_rd, c1.delta_rd, rtol=1e-9)


def test_motor_lag_puts_alpha_r_below_alpha_p_for_every_criterion():
    for name, kw in (("C1", {}), ("C2", {}), ("C3", {"on_time": 0.2})):
        hop = simulate(R1, make_strategy(name, R1, alpha_p=0.8, **kw), 1.0).hops[0]
        assert 0.0 < hop.alpha_r < 0.8, name


def test_drop_and_stance_thrust_flags_add_work_in_those_phases():
    opts = SimulationOptions(store_time_series=False)
    plain = simulate(R1, make_strategy("C2", R1, alpha_p=0.5), 1.0, options=opts).hops[0]
    assert plain.ledger.E_d == 0.0 and plain.ledger.E_s == 0.0
    flagged = simulate(R1, make_strategy("C2", R1, alpha_p=0.5, thrust_in_drop=True, thrust_in_stance=True), 1.0,
                       options=opts).hops[0]
    # thrust against the descent removes energy in the drop; in stance the body moves down the leg, so the
    # thrust (along the leg, on the body) works against it too
    assert flagged.ledger.E_d < 0.0 and flagged.ledger.E_s != 0.0
    assert abs(flagged.ledger.residual) < 1e-6


@pytest.mark.parametrize("robot, heights", [(R1, [0.5, 1.5, 2.5, 3.5]), (R2, [1.0, 2.0, 3.0, 4.0])])
def test_c0_reproduces_the_passive_height_ratio_trend(robot, heights):
    # the paper's C0 trials (drop heights as in its text, shipped in mhrtrajopt/data/README.md): the height ratio
    # falls from about 0.50 at 0.5 m to about 0.35 at 3.5-4 m. The band is read linearly between those two
    # points (flat beyond 3.5 m); "about" is taken as +-0.05.
    ratios = [simulate(robot, make_strategy("C0", robot), h, options=SimulationOptions(store_time_series=False))
              .hops[0].delta_rd for h in heights]
    assert all(b < a for a, b in zip(ratios, ratios[1:])), ratios
    band = [0.50 + (0.35 - 0.50) * (min(h, 3.5) - 0.5) / 3.0 for h in heights]
    assert_allclose(ratios, band, atol=0.05)


# --------------------------------------------------------------------------
# the free parameter of each strategy
# --------------------------------------------------------------------------
@pytest.mark.parametrize("robot", [R1, R2])
def test_thrust_level_strategies_vary_alpha_p_up_to_alpha_max(robot):
    for policy in (make_strategy("C1", robot, alpha_p=0.5), make_strategy("C1", robot, alpha_p=0.5, thrust_in_drop=True),
                   make_strategy("C2", robot, alpha_p=0.5, threshold=1.5, thrust_in_stance=True)):
        p = policy.free_parameter(robot)
        assert (p.name, p.unit, p.lower, p.upper) == ("alpha_p", "-", 0.0, robot.alpha_max)
        assert (p.start, p.step, p.scales_thrust, p.duration_of) == (0.6, 0.05, True, None)
        # the strongest strategy is the same one at alpha_max
        assert p.strongest == policy.with_value(robot.alpha_max)
        assert p.unreachable.startswith(f"height {{height:g}} m cannot be held with {policy.criterion.value} on this robot")
        # with_value changes alpha_p only, and is undone by going back
        other = policy.with_value(0.8)
        assert type(other) is type(policy) and other.alpha_p == 0.8 and other.criterion is policy.criterion
        assert other.describe() == {**policy.describe(), "alpha_p": 0.8}
        assert other.with_value(0.5) == policy


def test_c3_varies_the_on_time_at_its_alpha_p_up_to_the_whole_rebound():
    c3 = make_strategy("C3", R1, alpha_p=1.2, on_time=0.1, thrust_in_drop=True)
    p = c3.free_parameter(R1)
    assert (p.name, p.unit, p.lower, p.upper) == ("on_time", "s", 0.0, math.inf)
    assert (p.start, p.step, p.scales_thrust, p.duration_of) == (0.15, 0.03, False, Phase.REBOUND)
    # thrust over the whole rebound is C1 at the same alpha_p (with the same extra thrust phases)
    assert p.strongest == make_strategy("C1", R1, alpha_p=1.2, thrust_in_drop=True)
    plain = make_strategy("C3", R1, alpha_p=1.2, on_time=0.1).free_parameter(R1).strongest
    assert plain == ConstantReboundThrust(alpha_p=1.2, weight=R1.weight)
    longer = c3.with_value(0.25)
    assert isinstance(longer, TimedReboundThrust) and longer.on_time == 0.25 and longer.alpha_p == 1.2
    assert longer.thrust_in_drop and longer.with_value(0.1) == c3
    text = p.unreachable.format(height=3.0, delta_rd=0.79491, limit=1.5468)
    assert text == ("height 3 m cannot be held with C3 at alpha_p = 120 %: even thrust over the whole rebound gives "
                    "delta_rd = 0.7949 < 1 (raise alpha_p; on-times beyond 1.547 s, the whole rebound, change nothing).")


def test_c0_has_no_free_parameter():
    assert make_strategy("C0", R1).free_parameter(R1) is None
    assert not hasattr(make_strategy("C0", R1), "with_value")


def test_free_parameter_check_names_value_and_range():
    p = make_strategy("C1", R1, alpha_p=0.5).free_parameter(R1)
    assert p.check(0.7) == 0.7 and p.check(0) == 0.0 and p.check(R1.alpha_max) == R1.alpha_max
    with pytest.raises(ValueError, match=r"guess = 160 % is not allowed for alpha_p: .* in \[0, 146.3\] %"):
        p.check(1.6, "guess")
    for bad in (-0.1, math.nan, True, "0.5"):
        with pytest.raises(ValueError, match="is not allowed for alpha_p"):
            p.check(bad)
    q = make_strategy("C3", R1, alpha_p=1.0, on_time=0.1).free_parameter(R1)
    assert q.check(0.3) == 0.3
    with pytest.raises(ValueError, match=r"on_time = -0.1 s is not allowed for on_time: .* in \[0, inf\] s"):
        q.check(-0.1)
    with pytest.raises(ValueError, match="is not allowed for on_time"):
        q.check(math.inf)
    assert q.describe() == {"name": "on_time", "unit": "s", "lower": 0.0, "upper": math.inf}
