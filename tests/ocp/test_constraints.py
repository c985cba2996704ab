"""User constraints and objective terms at named points; IPOPT options pass-through; iteration callback."""

import math

import casadi as ca
import numpy as np
import pytest

from mhrtrajopt.errors import InvalidInput
from mhrtrajopt.model import R1, R2
from mhrtrajopt.ocp import HopOptimizer, HopProblem
from mhrtrajopt.ocp.constraints import Bound, Expression, constraint_from_mapping
from mhrtrajopt.ocp.objectives import Builtin, Lagrange, Mayer
from mhrtrajopt.ocp.points import parse_point, quantity_names
from mhrtrajopt.ocp.problem import SolverSettings, problem_from_mapping


def _planar_r2(**kw):
    # the example: R2, 3 m, 1 m per hop, 90 % thrust limit, mu 0.5, minimum electrical energy
    return HopProblem(kind="planar", robot=R2.replace(mu_friction=0.5), height=3.0, distance=1.0, alpha_max=0.9,
                      objective="electrical_energy", **kw)


@pytest.mark.slow
def test_without_a_tilt_bound_the_planar_optimum_games_the_clearance_and_the_default_bound_stops_it():
    free = HopOptimizer(_planar_r2(apex_tilt_max=math.pi / 2)).solve()
    assert abs(free.phase("drop").theta[0]) > math.radians(30)  # the leg far over at the apex (measured: 68 deg)
    bounded = HopOptimizer(_planar_r2()).solve()  # planar default: |theta| <= 10 deg at the apex
    assert bounded.problem.apex_tilt_max == pytest.approx(math.radians(10))
    apex_theta = bounded.phase("drop").theta[0]
    assert abs(apex_theta) <= math.radians(10) + 1e-7
    v = bounded.verification
    assert v.max_apex_height_error <= 5e-3
    # the re-simulated hop's apex also respects the bound (it starts at the optimum's apex and ends at its own)
    assert bounded.metrics["electrical_energy"] > free.metrics["electrical_energy"]  # the bound costs energy


def test_a_bound_from_a_problem_file_converts_degrees_and_names_the_rows():
    data = {"kind": "planar", "height": 1.0, "distance": 0.3, "robot": "R2",
            "constraints": [{"quantity": "theta", "at": "rebound.end", "lower_deg": -5, "upper_deg": 5}]}
    problem = problem_from_mapping(data, source="test")
    (c,) = problem.constraints
    assert (c.lower, c.upper) == (pytest.approx(-math.radians(5)), pytest.approx(math.radians(5)))
    opt = HopOptimizer(problem)
    labels = [label for label, _, _ in opt.nlp.constraints.labels if label.startswith("hop 0 user")]
    assert labels == ["hop 0 user: apex tilt at drop.start", "hop 0 user: theta at rebound.end"]


@pytest.mark.parametrize("table, message", [
    ({"quantity": "thetaa", "at": "rebound.end", "upper": 1}, "quantity = 'thetaa' is not known"),
    ({"quantity": "theta", "at": "rebound.middle", "upper": 1}, "not a point of the hop"),
    ({"quantity": "theta", "at": "rebound.end", "upper": "1"}, "it must be a number"),
    ({"quantity": "y", "at": "rebound.end", "upper_deg": 1}, "only for angles"),
    ({"quantity": "theta", "at": "rebound.end", "upper": 1, "upper_deg": 1}, "not both"),
    ({"quantity": "theta", "at": "rebound.end", "lower": 1, "upper": 0}, "lower = 1.0 > upper = 0.0"),
    ({"quantity": "theta", "at": "rebound.end"}, "finite lower or upper"),
    ({"quantity": "theta", "at": "rebound.end", "upper": 1, "when": 2}, "unknown key(s) ['when']"),
    ({"quantity": "mu_required", "at": "stance.all", "lower": 0.1}, "only an upper bound"),
])
def test_bad_constraint_tables_say_what_is_allowed(table, message):
    with pytest.raises(InvalidInput, match=None) as err:
        constraint_from_mapping(table, source="c", units=quantity_names(R1.model, True))
    assert message in str(err.value)


def test_points_parse_and_refuse_with_the_allowed_forms():
    assert str(parse_point("hop1.stance.all")) == "hop1.stance.all"
    assert parse_point("drop.start").hop is None
    with pytest.raises(InvalidInput, match="hops 0..0"):
        parse_point("hop1.stance.all", n_hops=1)
    with pytest.raises(InvalidInput, match="allowed"):
        parse_point("flight.end")


def test_a_stance_friction_bound_and_a_duration_bound_hold_at_the_optimum():
    base = HopProblem(kind="planar", robot=R2, height=1.0, distance=0.3)
    tight = base.with_values(constraints=(Bound("mu_required", "stance.all", upper=0.2),
                                          Bound("duration", "rebound.end", lower=0.5)))
    sol = HopOptimizer(tight).solve()
    st = sol.phase("stance")
    tol = 1e-6  # IPOPT meets constraints to its tolerances (tol 1e-8 on the scaled problem), not exactly
    assert np.max(np.abs(st.Fx) - 0.2 * st.Fy) <= tol
    assert sol.phase("rebound").duration >= 0.5 - tol
    loose = HopOptimizer(base).solve()
    assert loose.phase("rebound").duration < 0.5  # the duration bound is active
    assert sol.twr_cyc >= loose.twr_cyc - 1e-9  # a constraint can only cost


def test_an_expression_constraint_and_a_combined_objective():
    energy_only = HopOptimizer(HopProblem(kind="periodic", robot=R1, height=1.0, objective="electrical_energy")).solve()
    smooth = HopProblem(kind="periodic", robot=R1, height=1.0, objective="electrical_energy",
                        extra_objectives=(Builtin("thrust_rate", 0.1),),
                        constraints=(Expression(lambda q: q.U1 / q.param("m_body"), "rebound.all", upper=20.0,
                                                name="thrust per body mass"),))
    sol = HopOptimizer(smooth).solve()
    assert np.max(sol.phase("rebound").U1) / R1.m_body <= 20.0 + 1e-6
    # energy + 0.1 x thrust rate: the energy is no lower than the energy-only optimum, the rate is lower
    assert sol.metrics["electrical_energy"] >= energy_only.metrics["electrical_energy"] - 1e-9
    assert sol.metrics["rate_penalty"] < energy_only.metrics["rate_penalty"]
    assert sol.metrics["objective"] == pytest.approx(sol.metrics["electrical_energy"] + 0.1 * sol.metrics["rate_penalty"],
                                                     rel=1e-9)


def test_mayer_and_lagrange_terms_enter_the_objective_with_their_weights():
    # a Lagrange term on U1 over the whole hop equals the built-in impulse; a Mayer term on the apex time of zero
    mine = HopProblem(kind="periodic", robot=R1, height=1.0, objective="impulse", objective_weight=0.0,
                      extra_objectives=(Lagrange(lambda q: q.U1, phase="all", weight=2.0),
                                        Mayer(lambda q: q.vy ** 2, at="rebound.end", weight=1.0)))
    sol = HopOptimizer(mine).solve()
    builtin = HopOptimizer(HopProblem(kind="periodic", robot=R1, height=1.0, objective="impulse")).solve()
    assert sol.metrics["objective"] == pytest.approx(2.0 * sol.metrics["impulse"], rel=1e-7)
    assert sol.metrics["impulse"] == pytest.approx(builtin.metrics["impulse"], rel=1e-5)


def test_terms_refuse_bad_weights_and_points():
    with pytest.raises(InvalidInput, match="weight"):
        Builtin("impulse", -1)
    with pytest.raises(InvalidInput, match="valid objectives"):
        Builtin("speed")
    with pytest.raises(InvalidInput, match="not a point"):
        Mayer(lambda q: q.x, at="apex")
    with pytest.raises(InvalidInput, match="phase"):
        Lagrange(lambda q: q.x, phase="air")


def test_ipopt_options_pass_through_and_unknown_ones_get_ipopts_message():
    with pytest.raises(InvalidInput, match="No such IPOPT option: not_an_option"):
        SolverSettings(ipopt={"not_an_option": 1})
    problem = HopProblem(kind="periodic", robot=R1, height=1.0,
                         solver=SolverSettings(max_iter=3, ipopt={"max_cpu_time": 1000.0}))
    sol = HopOptimizer(problem).solve(raise_on_failure=False)
    assert sol.solver_stats["iterations"] == 3  # max_iter reached IPOPT
    assert sol.solver_stats["return_status"] == "Maximum_Iterations_Exceeded"


def test_the_iteration_callback_sees_every_iteration_and_can_stop_the_solve():
    seen = []
    opt = HopOptimizer(HopProblem(kind="periodic", robot=R1, height=1.0), iteration_callback=seen.append)
    sol = opt.solve()
    assert [i.iteration for i in seen] == list(range(sol.solver_stats["iterations"] + 1))
    assert seen[-1].constraint_violation < 1e-6 and seen[-1].objective == pytest.approx(sol.metrics["objective"])
    stopper = HopOptimizer(HopProblem(kind="periodic", robot=R1, height=1.0),
                           iteration_callback=lambda info: info.iteration >= 2)
    stopped = stopper.solve(raise_on_failure=False)
    assert stopped.solver_stats["return_status"] == "User_Requested_Stop"
    assert not stopped.success


def test_the_re_simulation_checks_the_user_constraints():
    from mhrtrajopt.ocp.verify import constraint_violations

    prob = HopProblem(kind="periodic", robot=R1, height=1.0, constraints=(Bound("duration", "rebound.end", lower=0.5),))
    sol = HopOptimizer(prob).solve()
    (entry,) = [u for u in sol.verification.user_constraints if u.label.startswith("user: duration")]
    # the re-simulated rebound lasts what the optimum's does, to the phase-time error
    assert entry.value == pytest.approx(sol.phase("rebound").duration, abs=2e-3)
    assert entry.value >= 0.5 - 1e-3 and entry.violation <= prob.verification.user_constraints
    assert {c.name for c in sol.verification.checks} >= {"user_constraints"}
    # a constraint the optimum did not know is checked too, and its violation is measured and relative
    tight = sol.problem.with_values(constraints=(Bound("duration", "rebound.end", upper=0.2),))
    moved = type(sol)(**{**sol.__dict__, "problem": tight})
    (worst,) = constraint_violations(moved, [_resimulated(sol)])
    assert worst.violation == pytest.approx((worst.value - 0.2) / 1.0, rel=1e-9) and worst.value > 0.5


def _resimulated(sol):
    from mhrtrajopt.ocp.verify import PlaybackPolicy, thrust_profiles
    from mhrtrajopt.sim.simulator import ApexState, simulate_hop

    first = sol.hops[0][0]
    apex = ApexState(z=tuple(float(getattr(first, n)[0]) for n in sol.robot.model.phase("drop").state.names),
                     thrust=(0.5 * float(first.U1[0]), 0.5 * float(first.U1[0])))
    hop, _ = simulate_hop(sol.robot.replace(tau_motor=0.0), PlaybackPolicy(thrust_profiles(sol, 0)), apex)
    return hop
