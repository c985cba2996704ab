"""The assembled NLP derivatives against CasADi's symbolic ones, the fallback, and the method option."""

import dataclasses
import sys
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from mhrtrajopt.errors import InvalidInput
from mhrtrajopt.model import R1, R2
from mhrtrajopt.model.slip import SLIP_DEFAULT
from mhrtrajopt.ocp import builder
from mhrtrajopt.ocp import HopOptimizer, HopProblem, load_problem
from mhrtrajopt.ocp.builder import build_nlp, parameter_vector
from mhrtrajopt.ocp.constraints import Bound
from mhrtrajopt.ocp.derivatives import assembled_unavailable, nlp_derivatives
from mhrtrajopt.ocp.objectives import Lagrange, Mayer
from mhrtrajopt.ocp.problem import SolverSettings, problem_from_mapping
from mhrtrajopt.ocp.transcription import HermiteSimpson, Radau, Trapezoidal

PROBLEMS = Path(__file__).resolve().parents[2] / "problems"
#: relative to the largest entry of the matrix: both are sums of the same terms in another order
RTOL = 1e-12


def _dense(m) -> np.ndarray:
    return np.asarray(ca.DM(m).full())


def _assert_same_derivatives(problem: HopProblem, points: int = 3) -> None:
    """The assembled Jacobian and Hessian equal the symbolic ones at random points and multipliers."""
    nlp = build_nlp(problem)
    assert assembled_unavailable(nlp) is None
    a, s = nlp_derivatives(nlp, "assembled"), nlp_derivatives(nlp, "symbolic")
    p = parameter_vector(problem.robot, problem.start_height, problem.end_height, problem.distance)
    rng = np.random.default_rng(7)
    for _ in range(points):
        x = rng.uniform(0.05, 1.5, nlp.n_w) * rng.choice([-1.0, 1.0], nlp.n_w)
        lam = rng.normal(size=nlp.g.numel())
        sigma = rng.uniform(0.1, 2.0)
        g1, J1 = a["jac_g"](x, p)
        g2, J2 = s["jac_g"](x, p)
        np.testing.assert_array_equal(np.asarray(g1), np.asarray(g2))
        J1, J2 = _dense(J1), _dense(J2)
        assert np.abs(J1 - J2).max() <= RTOL * np.abs(J2).max()
        H1, H2 = _dense(a["hess_lag"](x, p, sigma, lam)), _dense(s["hess_lag"](x, p, sigma, lam))
        assert np.all(np.tril(H1, -1) == 0)  # IPOPT takes the upper triangle
        assert np.abs(H1 - H2).max() <= RTOL * np.abs(H2).max()
    # the same patterns (IPOPT factorises the KKT matrix they make): every entry the symbolic derivatives can
    # have, and no more
    assert a["jac_g"].sparsity_out(1) == s["jac_g"].sparsity_out(1)
    assert a["hess_lag"].sparsity_out(0) == s["hess_lag"].sparsity_out(0)


@pytest.mark.parametrize("name", ["r1_periodic_2m", "r1_climb_1m_to_3m", "r1_experiment_like_1m",
                                  "r1_transition_1m_to_1.5m", "r2_periodic_1m", "r2_planar_2m_0.5m"])
def test_the_assembled_derivatives_equal_casadis_on_the_shipped_problems(name):
    _assert_same_derivatives(load_problem(PROBLEMS / f"{name}.toml"))


@pytest.mark.parametrize("transcription", [Trapezoidal(6), HermiteSimpson(5), Radau(4, 3), Radau(3, 1)],
                         ids=["trapezoidal", "hermite-simpson", "radau3", "radau1"])
@pytest.mark.parametrize("motor", ["lag", "ideal"])
def test_every_transcription_and_motor_model_assembles_the_same_derivatives(transcription, motor):
    _assert_same_derivatives(HopProblem(kind="periodic", robot=R1, height=1.0, transcription=transcription,
                                        motor_model=motor))


@pytest.mark.parametrize("problem", [
    HopProblem(kind="planar", robot=R2, height=1.0, distance=0.3, transcription=Radau(3, 2)),
    HopProblem(kind="chain", robot=R1, h_start=1.0, h_end=1.2, hops=2, transcription=Trapezoidal(4),
               motor_model="ideal"),
    HopProblem(kind="periodic", robot=SLIP_DEFAULT, height=1.0),
    HopProblem(kind="planar", robot=SLIP_DEFAULT, height=1.0, distance=0.3, transcription=Radau(3, 3)),
], ids=["planar-radau", "chain-trapezoidal-ideal", "slip", "slip-planar-radau"])
def test_other_models_kinds_and_transcriptions_assemble_the_same_derivatives(problem):
    _assert_same_derivatives(problem)


def _phases_changed(monkeypatch, change) -> None:
    """Build NLPs whose optimiser phases are ``change(name, phase)`` of the model's (the NLP and the assembly
    both use the changed phase Functions)."""
    real = builder.ocp_model

    def changed(model, lag):
        m = real(model, lag)
        return dataclasses.replace(m, phases={k: change(k, ph) for k, ph in m.phases.items()})

    monkeypatch.setattr(builder, "ocp_model", changed)


def _with_outputs(ph, name: str, outputs) -> object:
    fn = ph.function
    args = [ca.SX.sym(n, fn.sparsity_in(i)) for i, n in enumerate(("x", "u", "p", "c"))]
    f2 = ca.Function(f"{fn.name()}_{name}", args, outputs(*args, *fn(*args)), ["x", "u", "p", "c"],
                     ["xdot", "rates", "path"])
    return dataclasses.replace(ph, function=f2)


def test_a_phase_without_path_checks_assembles_the_same_derivatives(monkeypatch):
    def no_path(name, ph):
        if name == "stance":
            return ph
        out = _with_outputs(ph, "no_path", lambda x, u, p, c, xdot, rates, path: [xdot, rates, ca.SX(0, 1)])
        return dataclasses.replace(out, path_labels=())
    _phases_changed(monkeypatch, no_path)
    problem = HopProblem(kind="periodic", robot=R1, height=1.0, transcription=HermiteSimpson(4))
    assert not build_nlp(problem).blocks[0].path_rows
    _assert_same_derivatives(problem)


def test_phase_constants_of_the_parameters_reach_the_point_functions(monkeypatch):
    # the vertical stance's constant (0) made a function of the parameters, and the stance made to use it
    real = builder._phase_constants
    monkeypatch.setattr(builder, "_phase_constants",
                        lambda ctx, hop, name: (lambda c: c + 0.3 + ctx.P[0] ** 2 if c.numel() else c)(
                            real(ctx, hop, name)))

    def uses_c(name, ph):
        if name != "stance":
            return ph
        return _with_outputs(ph, "uses_c", lambda x, u, p, c, xdot, rates, path:
                             [xdot * (1 + c[0] ** 2) + c[0] * x[0] * u[0], rates, path * (1 + c[0])])
    _phases_changed(monkeypatch, uses_c)
    problem = HopProblem(kind="periodic", robot=R1, height=1.0, transcription=Radau(3, 2))
    stance = next(b for b in build_nlp(problem).blocks if b.name == "stance")
    assert stance.c.numel() and not ca.depends_on(stance.c, build_nlp(problem).w) and not stance.c.is_zero()
    _assert_same_derivatives(problem)


def test_a_phase_evaluated_elsewhere_than_at_its_points_is_not_assembled():
    nlp = build_nlp(HopProblem(kind="periodic", robot=R1, height=1.0))
    first = nlp.blocks[0]
    X, U = first.evaluated_at
    moved = dataclasses.replace(first, evaluated_at=(X, 2 * U))  # e.g. an interpolated control
    uncovered = dataclasses.replace(nlp, blocks=[moved, *nlp.blocks[1:]])
    assert assembled_unavailable(uncovered) == ("hop 0 drop: its dynamics were not evaluated at the points' own "
                                                "variables")


def test_user_constraints_and_objective_terms_go_through_casadi_and_still_agree():
    # a path bound over the stance points, a point bound, a Lagrange and a Mayer term: rows and terms outside
    # the phases' defects and path checks (CasADi differentiates them)
    _assert_same_derivatives(HopProblem(
        kind="periodic", robot=R1, height=1.0, objective="electrical_energy", thrust_rate_penalty=0.1,
        constraints=(Bound("mu_required", "stance.all", upper=0.5), Bound("duration", "rebound.end", lower=0.3)),
        extra_objectives=(Lagrange(lambda q: q.U1 ** 2, phase="all", weight=0.01),
                          Mayer(lambda q: q.vy ** 2, at="rebound.end", weight=1.0))))


def test_constants_that_depend_on_the_variables_are_fine_while_the_phase_does_not_use_them():
    # the planar stance's foot position comes from the touchdown state; the stance dynamics and checks are
    # the same wherever the foot is
    problem = HopProblem(kind="planar", robot=R2, height=1.0, distance=0.3)
    nlp = build_nlp(problem)
    stance = next(b for b in nlp.blocks if b.name == "stance")
    assert stance.c.numel() and ca.depends_on(stance.c, nlp.w)
    _assert_same_derivatives(problem)
    # a stance whose dynamics used the foot position would need the chain through the touchdown state: CasADi's
    fn = stance.phase.function
    x, u, p, c = (ca.SX.sym(n, fn.sparsity_in(i)) for i, n in enumerate(("x", "u", "p", "c")))
    xdot, rates, path = fn(x, u, p, c)
    using = ca.Function("uses_foot", [x, u, p, c], [xdot + c[0], rates, path])
    blocks = [dataclasses.replace(b, phase=dataclasses.replace(b.phase, function=using)) if b is stance else b
              for b in nlp.blocks]
    reason = assembled_unavailable(dataclasses.replace(nlp, blocks=blocks))
    assert reason == ("hop 0 stance: its dynamics or path checks depend on the phase constants, which depend on "
                      "the decision variables")


def test_an_nlp_the_assembly_does_not_cover_falls_back_to_casadi(monkeypatch):
    nlp = build_nlp(HopProblem(kind="periodic", robot=R1, height=1.0))
    first = nlp.blocks[0]
    blocks = [dataclasses.replace(first, grid=dataclasses.replace(first.grid, linear_defects=None)), *nlp.blocks[1:]]
    uncovered = dataclasses.replace(nlp, blocks=blocks)
    assert "no linear defect form" in assembled_unavailable(uncovered)
    auto = nlp_derivatives(uncovered)
    assert auto["jac_g"].is_a("SXFunction") and auto["hess_lag"].is_a("SXFunction")  # the symbolic ones
    with pytest.raises(ValueError, match="do not cover this NLP: hop 0 drop"):
        nlp_derivatives(uncovered, "assembled")
    monkeypatch.setattr(sys.modules[HopOptimizer.__module__], "assembled_unavailable", lambda nlp: "a reason")
    with pytest.raises(InvalidInput, match=r"solver.derivatives = 'assembled' does not cover this problem \(a reason"):
        HopOptimizer(HopProblem(kind="periodic", robot=R1, height=1.0, solver=SolverSettings(derivatives="assembled")))


def test_a_bad_method_is_refused_with_the_valid_ones():
    with pytest.raises(InvalidInput, match="valid values: auto, assembled, symbolic"):
        SolverSettings(derivatives="numeric")
    data = {"kind": "periodic", "height": 1.0, "robot": "R1", "solver": {"derivatives": "symbolic"}}
    assert problem_from_mapping(data, source="test").solver.derivatives == "symbolic"  # a problem file's [solver]
    with pytest.raises(InvalidInput, match=r"test: solver.derivatives = 'numeric'; valid values"):
        problem_from_mapping({**data, "solver": {"derivatives": "numeric"}}, source="test")
    nlp = build_nlp(HopProblem(kind="periodic", robot=R1, height=1.0))
    with pytest.raises(ValueError, match="valid: auto, assembled, symbolic"):
        nlp_derivatives(nlp, "numeric")


@pytest.mark.parametrize("name", ["r1_periodic_2m", pytest.param("r2_planar_2m_0.5m", marks=pytest.mark.slow)])
def test_both_derivatives_reach_the_same_verified_optimum(name):
    base = load_problem(PROBLEMS / f"{name}.toml")
    results = {}
    for method in ("assembled", "symbolic"):
        problem = base.with_values(solver=SolverSettings(**{**vars(base.solver), "derivatives": method}))
        results[method] = HopOptimizer(problem).solve()
    a, s = results["assembled"], results["symbolic"]
    assert a.success and s.success
    assert a.solver_stats["iterations"] == s.solver_stats["iterations"]
    assert a.metrics["objective"] == pytest.approx(s.metrics["objective"], rel=1e-9)
    np.testing.assert_allclose(a.w, s.w, rtol=1e-6, atol=1e-8)
