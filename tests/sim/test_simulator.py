"""The hybrid simulator: conformance values, ledger closure, violations."""

import math
import re
import warnings

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st
from numpy.testing import assert_allclose

from mhrtrajopt.model import R1, R2
from mhrtrajopt.sim import ConstantReboundThrust, NoThrust, Phase, SimulationOptions, Violation, simulate

IDEAL_R1 = R1.replace(tau_motor=0.0)


def test_passive_hop_conformance():
    # model contract section 7: R1, defaults, ideal motors, vertical drop from 1 m
    hop = simulate(IDEAL_R1, NoThrust(), 1.0).hops[0]
    rel = 1e-3
    assert_allclose(hop.delta_rd, 0.4553, rtol=rel)
    assert_allclose(hop.durations["drop"], 0.4560, rtol=rel)
    assert_allclose(hop.durations["stance"], 0.0800, rtol=rel)
    assert_allclose(hop.durations["rebound"], 0.3033, rtol=rel)
    terms = hop.ledger.terms()
    expected = {"E_FDd": 0.3877, "E_TD": 1.0087, "E_mech": 1.6081, "E_FDs": 0.0423, "E_LO": 0.5928, "E_FDr": 0.0851}
    for key, value in expected.items():
        assert_allclose(terms[key], value, rtol=rel, err_msg=key)
    assert terms["E_d"] == terms["E_s"] == terms["E_r"] == 0.0


def test_c1_hop_conformance():
    hop = simulate(IDEAL_R1, ConstantReboundThrust(0.6, IDEAL_R1.weight), 1.0).hops[0]
    assert_allclose(hop.delta_rd, 1.0954, rtol=1e-3)
    assert_allclose(hop.twr_cyc, 0.3478, rtol=1e-3)
    assert_allclose(hop.ledger.E_r, 4.4938, rtol=1e-3)
    # with ideal motors the rebound thrust is exactly the prescribed one
    assert_allclose(hop.alpha_r, 0.6, rtol=1e-9)


def test_passive_height_ratio_falls_with_drop_height():
    heights = [0.5, 1.0, 1.5, 2.0, 2.5, 3.0, 3.5, 4.0]
    ratios = [simulate(R1, NoThrust(), h).hops[0].delta_rd for h in heights]
    assert all(b < a for a, b in zip(ratios, ratios[1:])), ratios
    # and within the band the paper reports (about 0.50 at 0.5 m to 0.35 at 3.5-4 m), +-0.05
    assert 0.45 <= ratios[0] <= 0.55 and 0.30 <= ratios[-1] <= 0.40, ratios


@settings(max_examples=12, deadline=None)
@given(h=st.floats(0.3, 4.0), theta0=st.floats(-0.03, 0.03), alpha=st.floats(0.0, 0.95), lag=st.booleans())
def test_ledger_closes_on_random_drops(h, theta0, alpha, lag):
    # tilts up to 0.03 rad: with no attitude control a 4 m drop landing 0.0586 rad tilted physically tips the
    # robot over in the rebound (liftoff angle 0.41 rad), so no ledger of a completed hop exists there
    robot = R1 if lag else IDEAL_R1
    res = simulate(robot, ConstantReboundThrust(alpha, robot.weight), h, theta0=theta0,
                   options=SimulationOptions(stop_on_violation=False))
    hop = res.hops[0]
    assert hop.completed, res.termination
    assert abs(hop.ledger.residual) < 1e-6


def test_ledger_closes_with_thrust_in_every_phase_and_differential_thrust():
    class Everywhere:
        def __call__(self, phase, t, state):
            return 0.5 * R2.weight, 0.2 * math.sin(20 * t)

    hop = simulate(R2, Everywhere(), 1.5, theta0=0.02).hops[0]
    ledger = hop.ledger
    assert ledger.E_d < 0 < ledger.E_r and ledger.E_s != 0.0  # drop thrust works against the motion
    assert abs(ledger.residual) < 1e-6


def test_motor_lag_lowers_mean_rebound_thrust_below_the_command():
    hop = simulate(R1, ConstantReboundThrust(0.7, R1.weight), 1.0).hops[0]
    assert hop.alpha_r < 0.7
    # a 30 ms lag over a ~0.7 s rebound costs about tau/t_rebound of the mean
    assert_allclose(hop.alpha_r, 0.7 * (1 - R1.tau_motor / hop.durations["rebound"]), rtol=0.02)


def test_heights_chain_from_hop_to_hop():
    res = simulate(R1, ConstantReboundThrust(0.6, R1.weight), 1.0, hops=3)
    assert res.termination == "completed"
    for a, b in zip(res.hops, res.hops[1:]):
        assert b.h_d == a.h_r
        assert_allclose(b.phases[0].t[0], a.phases[-1].t[-1])


def test_an_unloading_foot_is_an_early_liftoff_not_the_end_of_the_hop():
    class StanceTwist:  # a hard differential-thrust torque in stance swings the leg and unloads the foot
        def __call__(self, phase, t, state):
            return (20.0, 20.0) if phase is Phase.STANCE else (0.0, 0.0)

    robot = IDEAL_R1.replace(r_prestretch=0.0, k_spring=100.0, thrust_max_per_motor=10.0)
    # slip comes first (F_y -> 0 with F_x != 0); record it and go on to see the foot unload
    res = simulate(robot, StanceTwist(), 0.2, options=SimulationOptions(stop_on_violation=False))
    hop = res.hops[0]
    assert hop.info["early_liftoff"] is True
    assert [ph.phase for ph in hop.phases] == ["drop", "stance", "early_flight"]
    assert abs(hop.phase("stance").Fy[-1]) < 1e-6 and hop.phase("stance").r[-1] > 0.01  # bands still stretched
    # the swinging leg brings the foot straight back down: the model cannot go on (no re-contact in flight)
    assert res.termination == Violation.GROUND_CONTACT_IN_FLIGHT.value
    strict = simulate(robot, StanceTwist(), 0.2)
    assert strict.termination == Violation.SLIP.value


def test_slip_is_detected_and_can_be_recorded_instead():
    robot = R1.replace(mu_friction=0.05)
    res = simulate(robot, NoThrust(), 1.0, theta0=0.1)
    assert res.termination in (Violation.SLIP.value, Violation.TOUCHDOWN_SLIP.value)
    relaxed = simulate(robot, NoThrust(), 1.0, theta0=0.1, options=SimulationOptions(stop_on_violation=False))
    hop = relaxed.hops[0]
    assert hop.completed
    assert {v.kind for v in hop.violations} & {"slip", "touchdown_slip"}
    assert hop.mu_required > 0.05


def test_stroke_limit_is_detected():
    res = simulate(R1.replace(r_max=0.05), NoThrust(), 2.0)
    assert res.termination == Violation.STROKE_LIMIT.value


def test_ground_contact_in_flight_is_detected():
    # a strong nose-down pitch rate at liftoff swings the foot back into the ground
    res = simulate(R1, NoThrust(), 0.3, theta0=0.3, omega0=-6.0)
    assert res.termination in (Violation.GROUND_CONTACT_IN_FLIGHT.value, Violation.TIPPED_OVER.value,
                               Violation.NO_REBOUND.value)


def test_required_friction_includes_the_touchdown_impulse():
    hop = simulate(R1, NoThrust(), 1.0, theta0=0.1, options=SimulationOptions(stop_on_violation=False)).hops[0]
    assert hop.mu_required >= hop.info["mu_touchdown"] > 0


def test_switching_policy_is_resolved_at_the_surface():
    class Above1:  # thrust while the rebound vertical speed is at least 1 m/s
        def __call__(self, phase, t, state):
            return (0.7 * R1.weight if phase is Phase.REBOUND and state.vy >= 1.0 else 0.0), 0.0

        def switching_functions(self, phase):
            return [lambda t, s: s.vy - 1.0] if phase is Phase.REBOUND else []

    hop = simulate(IDEAL_R1, Above1(), 1.0).hops[0]
    reb = hop.phase("rebound")
    on = reb.U1 > 0
    # thrust is on exactly while vy >= 1 (up to sample spacing)
    assert np.all(reb.vy[on] >= 1.0 - 1e-6) and np.all(reb.vy[~on] <= 1.0 + 1e-6)
    assert abs(hop.ledger.residual) < 1e-6


@pytest.mark.parametrize("bad, match", [(0.0, "drop_height"), (-1.0, "drop_height"), (math.inf, "drop_height")])
def test_bad_drop_height(bad, match):
    with pytest.raises(ValueError, match=match):
        simulate(R1, NoThrust(), bad)


def test_bad_hops_and_options():
    with pytest.raises(ValueError, match="hops"):
        simulate(R1, NoThrust(), 1.0, hops=0)
    with pytest.raises(ValueError, match="method.*valid"):
        SimulationOptions(method="Euler")
    with pytest.raises(ValueError, match="theta0"):
        simulate(R1, NoThrust(), 1.0, theta0=2.0)


def test_sampled_policy_holds_its_command_between_samples():
    class Sampled:  # a 1 kHz digital controller that commands thrust proportional to the height
        sample_period = 1e-3

        def __init__(self):
            self.held = 0.0
            self.samples = []

        def sample(self, phase, t, state):
            self.samples.append(t)
            self.held = 0.5 * R1.weight if phase is Phase.REBOUND else 0.0

        def __call__(self, phase, t, state):
            return self.held, 0.0

    policy = Sampled()
    hop = simulate(IDEAL_R1, policy, 0.5).hops[0]
    assert abs(hop.ledger.residual) < 1e-6
    n_expected = sum(math.ceil(d / 1e-3) for d in hop.durations.values())
    assert abs(len(policy.samples) - n_expected) <= 4  # one per ms plus the phase starts
    # the phase start is a sample, so the rebound command holds over the whole rebound
    assert_allclose(hop.alpha_r, 0.5, rtol=1e-9)
    assert hop.phase("drop").U1.max() == 0.0


# --------------------------------------------------------------------------
# issue 11: results a user can trust
# --------------------------------------------------------------------------
@pytest.mark.parametrize("lag", [False, True])
@pytest.mark.parametrize("alpha", [0.0, 0.6])
def test_frictionless_vertical_hops_do_not_slip(lag, alpha):
    # a vertical stance needs no friction: |F_x| = 0 <= mu F_y = 0 must not count as slip (it stopped the hop)
    robot = (R1 if lag else IDEAL_R1).replace(mu_friction=0.0)
    res = simulate(robot, ConstantReboundThrust(alpha, robot.weight), 1.0, hops=2)
    assert res.termination == "completed" and res.ok
    assert all(not h.violations for h in res.hops)
    assert res.hops[0].mu_required == 0.0


def test_a_numerically_zero_tilt_needs_no_friction():
    # a 1e-12 rad tilt gives a touchdown impulse ratio |P_x| / P_y ~ 1e-12: far inside the 1e-9 tolerance
    # (the tilt grows about 20-fold per hop with no attitude control, so two hops stay inside it)
    robot = R1.replace(mu_friction=0.0)
    res = simulate(robot, ConstantReboundThrust(0.6, robot.weight), 1.0, hops=2, theta0=1e-12)
    assert res.termination == "completed"
    assert all(not h.violations for h in res.hops)
    assert 0.0 < res.hops[0].info["mu_touchdown"] < 1e-9


def test_an_unloading_foot_with_numerically_zero_side_force_needs_no_friction():
    # at an unloading foot F_y -> 0; with a 1e-12 rad tilt F_x ~ -4e-13 N and F_y ~ -5e-15 N: both numerical
    # noise (below FRICTION_RTOL m_T g), which used to report an infinite friction demand. (With the tension-only
    # band a vertical stance no longer unloads the foot at all, so the samples are built here.)
    from mhrtrajopt.sim import PhaseTrajectory
    from mhrtrajopt.sim.simulator import FRICTION_RTOL

    tol = FRICTION_RTOL * R1.weight
    n = 4
    zeros = np.zeros(n)

    def stance(fx, fy):
        return PhaseTrajectory(phase="stance", t=np.arange(n) * 1e-3, x=zeros, y=zeros, theta=zeros, r=zeros,
                               vx=zeros, vy=zeros, omega=zeros, rdot=zeros, U1=zeros, U2=zeros, Fx=np.asarray(fx),
                               Fy=np.asarray(fy), foot_x=0.0, force_tol=tol)

    assert stance([0.0, -1e-13, -3e-13, -4e-13], [5.0, 2.0, 1e-3, -5e-15]).mu_required() == 0.0
    # a real side force at the unloading foot is a real (infinite) friction demand
    tilted = stance([0.0, -0.01, -0.05, -0.08], [5.0, 2.0, 1e-3, -5e-15])
    assert tilted.mu_required() == math.inf and tilted.t_of_max_mu() == pytest.approx(3e-3)
    assert stance([0.0, -0.01, -0.05, -0.08], [5.0, 2.0, 1.0, 0.5]).mu_required() == pytest.approx(0.16)


@pytest.mark.parametrize("stop", [True, False])
def test_a_tilted_frictionless_hop_still_slips(stop):
    robot = R1.replace(mu_friction=0.0)
    res = simulate(robot, NoThrust(), 1.0, theta0=0.05, options=SimulationOptions(stop_on_violation=stop))
    kinds = {v.kind for h in res.hops for v in h.violations}
    assert kinds & {Violation.SLIP.value, Violation.TOUCHDOWN_SLIP.value}
    assert not res.ok
    if stop:
        assert res.termination == Violation.TOUCHDOWN_SLIP.value  # the first check: the touchdown impulse


def test_a_non_finite_policy_command_is_an_error_naming_phase_and_time(hang_guard):
    from mhrtrajopt.errors import MhrError

    class NanInRebound:  # a policy bug: NaN in the rebound (it used to hang the integrator for ever)
        def __call__(self, phase, t, state):
            return (math.nan if phase is Phase.REBOUND else 0.0), 0.0

    with hang_guard(60.0), pytest.raises(MhrError) as caught:
        simulate(R1, NanInRebound(), 1.0)
    from mhrtrajopt.sim.simulator import PolicyError

    assert type(caught.value) is PolicyError
    assert re.search(r"NanInRebound returned the non-finite command \(U1, U2\) = \(nan, 0.0\) N in the rebound "
                     r"phase at t = 0 s after the phase start \(t = 0\.5\d+ s since the simulation start\)",
                     str(caught.value)), str(caught.value)

    class NanLater:  # NaN 50 ms into the rebound
        def __call__(self, phase, t, state):
            return (math.nan if phase is Phase.REBOUND and t > 0.05 else 0.0), 0.0

    with hang_guard(60.0), pytest.raises(PolicyError, match=r"rebound phase at t = 0\.0\d+ s after the phase start"):
        simulate(IDEAL_R1, NanLater(), 1.0)

    class InfInDrop:
        def __call__(self, phase, t, state):
            return (math.inf, 0.0) if phase is Phase.DROP else (0.0, 0.0)

    with hang_guard(60.0), pytest.raises(PolicyError, match="drop phase at t = 0 s"):
        simulate(R1, InfInDrop(), 1.0)


def test_a_tiny_motor_lag_uses_ideal_motors_and_says_so(hang_guard):
    policy = ConstantReboundThrust(0.6, R1.weight)
    ideal = simulate(IDEAL_R1, policy, 1.0, hops=2)
    with hang_guard(120.0), warnings.catch_warnings(record=True) as caught:  # a 1e-9 s lag used to hang DOP853
        warnings.simplefilter("always")
        tiny = simulate(R1.replace(tau_motor=1e-9), policy, 1.0, hops=2)
    for a, b in zip(tiny.hops, ideal.hops):
        assert_allclose(a.h_r, b.h_r, rtol=1e-12)
    from mhrtrajopt.sim.limits import ideal_motor_threshold
    from mhrtrajopt.sim.simulator import SimulationWarning

    assert [w.category for w in caught] == [SimulationWarning] and "ideal motors" in str(caught[0].message)
    assert tiny.inputs["motor_model"] == "ideal" and "tau_motor = 1e-09 s" in tiny.inputs["notes"][0]
    assert ideal.inputs["motor_model"] == "ideal" and ideal.inputs["notes"] == []
    # just above the threshold the lag is simulated, and differs from ideal motors by < 1e-3 relative: the
    # threshold costs no more accuracy than that
    just_above = R1.replace(tau_motor=1.01 * ideal_motor_threshold(R1))
    with hang_guard(120.0):
        lagged = simulate(just_above, policy, 1.0)
    assert lagged.inputs["motor_model"] == "first_order_lag"
    assert 0 < abs(lagged.hops[0].h_r / ideal.hops[0].h_r - 1) < 1e-3


#: the C1 thrust that holds R2 at a 32 m apex (find_steady_state(R2, 32.0, "C1"): 99.03 %)
ALPHA_32M_R2 = 0.990335


def test_a_long_real_rebound_completes():
    # R2 holding 32 m: an 18.9 s rebound, which the former fixed 10 s limit called no_rebound
    opts = SimulationOptions(store_time_series=False)
    res = simulate(R2, ConstantReboundThrust(ALPHA_32M_R2, R2.weight), 32.0, options=opts)
    hop = res.hops[0]
    assert res.termination == "completed", [v.detail for v in hop.violations]
    assert hop.durations["rebound"] > 15.0
    assert abs(hop.delta_rd - 1.0) < 1e-3  # it is the steady state
    assert abs(hop.ledger.residual) < 1e-6
    assert hop.info["time_limits"]["rebound"] > 2 * hop.durations["rebound"]
    # a fixed limit is still available and replaces the derived one
    fixed = simulate(R2, ConstantReboundThrust(ALPHA_32M_R2, R2.weight), 32.0,
                     options=SimulationOptions(store_time_series=False, max_phase_time=10.0))
    assert fixed.termination == Violation.NO_REBOUND.value
    assert "SimulationOptions.max_phase_time" in fixed.hops[0].violations[0].detail


def test_a_150_m_drop_reaches_the_ground():
    from mhrtrajopt.sim.limits import fall_time

    opts = SimulationOptions(store_time_series=False)
    stiff = R1.replace(k_spring=1500.0)  # stiff enough to take the landing inside the 0.3 m stroke
    res = simulate(stiff, NoThrust(), 150.0, options=opts)
    hop = res.hops[0]
    assert res.termination == "completed"
    # a vertical drop is a fall with quadratic drag, whose time is known in closed form (12.5 s)
    assert_allclose(hop.durations["drop"], fall_time(150.0, 0.0, stiff.g, stiff.terminal_velocity), rtol=1e-6)
    assert_allclose(hop.info["touchdown_speed"], stiff.terminal_velocity, rtol=1e-3)
    # the default R1 lands too (and overruns its stroke, a real violation), it is no no_touchdown
    assert simulate(R1, NoThrust(), 150.0, options=opts).termination == Violation.STROKE_LIMIT.value


def test_a_rebound_with_thrust_above_weight_is_still_bounded():
    res = simulate(R2, ConstantReboundThrust(1.2, R2.weight), 1.0, options=SimulationOptions(store_time_series=False))
    assert res.termination == Violation.NO_REBOUND.value
    hop = res.hops[0]
    assert hop.info["time_limits"]["rebound"] == 10.0
    assert "thrust holds the robot up" in hop.violations[0].detail


def test_max_phase_time_none_means_derived():
    assert SimulationOptions(max_phase_time=None) == SimulationOptions()
    assert SimulationOptions().max_phase_time == math.inf
    with pytest.raises(ValueError, match="max_phase_time"):
        SimulationOptions(max_phase_time=-1.0)
    with pytest.raises(ValueError, match="series_hops"):
        SimulationOptions(series_hops=-1)


def test_ctrl_c_keeps_the_finished_hops():
    from mhrtrajopt.sim.simulator import SimulationInterrupted

    def stop_after_two(hop):
        if hop.index == 1:
            raise KeyboardInterrupt

    with pytest.raises(SimulationInterrupted) as caught:
        simulate(IDEAL_R1, ConstantReboundThrust(0.6, IDEAL_R1.weight), 1.0, hops=5, on_hop=stop_after_two)
    assert isinstance(caught.value, KeyboardInterrupt)
    part = caught.value.result
    assert part.interrupted and part.termination == "interrupted" and not part.ok
    assert [h.index for h in part.hops] == [0, 1] and all(h.completed for h in part.hops)
    full = simulate(IDEAL_R1, ConstantReboundThrust(0.6, IDEAL_R1.weight), 1.0, hops=2)
    assert [h.h_r for h in part.hops] == [h.h_r for h in full.hops]
    assert part.to_dict()["termination"] == "interrupted"


def test_series_hops_keeps_dense_series_for_the_first_hops_only():
    policy = ConstantReboundThrust(0.6, IDEAL_R1.weight)
    full = simulate(IDEAL_R1, policy, 1.0, hops=3)
    part = simulate(IDEAL_R1, policy, 1.0, hops=3, options=SimulationOptions(series_hops=1))
    assert [h.time_series for h in part.hops] == [True, False, False]
    assert [h.h_r for h in part.hops] == [h.h_r for h in full.hops]  # the physics is the same
    assert [h.mu_required for h in part.hops] == [h.mu_required for h in full.hops]
    assert all(ph.t.size == 2 for h in part.hops[1:] for ph in h.phases)
    assert part.hops[0].phase("stance").t.size == full.hops[0].phase("stance").t.size
    rows = part.time_series_csv().splitlines()[1:]
    assert {r.split(",")[0] for r in rows} == {"0"}
    data = part.to_dict()
    assert "phases" in data["hops"][0] and "phases" not in data["hops"][1] and data["time_series_hops"] == 1


def test_a_very_long_drop_stores_a_bounded_number_of_samples():
    from mhrtrajopt.sim.limits import fall_time

    stiff = R1.replace(k_spring=3000.0)
    res = simulate(stiff, NoThrust(), 5000.0, options=SimulationOptions(max_samples=2001))  # a 389 s drop
    hop = res.hops[0]
    assert res.termination == "completed"
    assert_allclose(hop.durations["drop"], fall_time(5000.0, 0.0, stiff.g, stiff.terminal_velocity), rtol=1e-6)
    drop = hop.phase("drop")
    assert drop.t.size == 2001 and drop.t[-1] - drop.t[0] == pytest.approx(hop.durations["drop"])
    assert hop.phase("rebound").t.size < 2001  # short phases keep the 1 ms spacing
    with pytest.raises(ValueError, match="max_samples"):
        SimulationOptions(max_samples=10)
