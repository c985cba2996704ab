"""Verification of optima by re-simulation: explicit tolerances, its own status, no false success (issue 11, defect 1)."""

import math

import pytest

from mhrtrajopt.errors import VerificationFailed
from mhrtrajopt.model import R1
from mhrtrajopt.ocp import HopOptimizer, HopProblem
from mhrtrajopt.sim.simulator import SimulationOptions

COARSE = {"drop": 2, "stance": 2, "rebound": 2}


@pytest.fixture(scope="module")
def coarse():
    """R1 at 2 m on 2 intervals per phase: converges, but the re-simulated apex misses by ~39 mm."""
    opt = HopOptimizer(HopProblem(kind="periodic", robot=R1, height=2.0, intervals=COARSE))
    return opt, opt.solve(raise_on_failure=False)


def test_a_coarse_optimum_that_misses_the_apex_is_not_a_success(coarse):
    _, sol = coarse
    assert sol.solver_stats["success"]  # IPOPT converged ...
    assert not sol.success and sol.status == "verification_failed"  # ... but the optimum does not re-verify
    apex = sol.verification.check("apex_height_error")
    assert apex.tolerance == 5e-3 and apex.value > 2e-2 and not apex.passed  # measured 39 mm
    assert sol.verification.check("completed").passed and sol.verification.check("dense_violation").passed
    assert sol.to_dict()["status"] == "verification_failed"
    assert "apex height error 39" in sol.failure and "(tolerance 5 mm)" in sol.failure
    assert "more intervals" in sol.failure


def test_verification_failure_raises_by_default_with_the_result(coarse):
    opt, _ = coarse
    with pytest.raises(VerificationFailed, match="apex height error") as err:
        opt.solve()
    assert err.value.result is not None and err.value.result.status == "verification_failed"


def test_tolerances_decide_and_are_settable_from_python(coarse):
    from mhrtrajopt.ocp import VerificationTolerances

    opt, sol = coarse
    loose = VerificationTolerances(apex_height_error=0.1, phase_time_error=0.01, ledger_residual=0.2)
    ok = opt.solve(opt.problem.with_values(verification=loose))
    assert ok.status == "solved" and ok.success and ok.verification.passed
    assert ok.verification.tolerances.apex_height_error == 0.1
    # the same numbers, judged by the default tolerances, fail
    assert sol.verification.max_apex_height_error == pytest.approx(ok.verification.max_apex_height_error,
                                                                      rel=1e-6)


def test_an_incomplete_re_simulation_is_a_failed_verification(monkeypatch):
    # the simulator gives up on a phase after 0.3 s: the 0.65 s drop from 2 m never touches down
    from mhrtrajopt.ocp import verify

    monkeypatch.setattr(verify, "SimulationOptions", lambda: SimulationOptions(max_phase_time=0.3))
    opt = HopOptimizer(HopProblem(kind="periodic", robot=R1, height=2.0))
    sol = opt.solve(raise_on_failure=False)
    assert sol.solver_stats["success"] and not sol.success and sol.status == "verification_failed"
    checks = {c.name: c for c in sol.verification.checks}
    assert not checks["completed"].passed and checks["completed"].value == 0
    # nothing measured counts as passed
    for name in ("apex_height_error", "phase_time_error", "ledger_residual_simulated"):
        assert math.isnan(checks[name].value) and not checks[name].passed, name
    assert "did not complete" in sol.failure and "hop 0" in sol.failure
    with pytest.raises(VerificationFailed, match="did not complete"):
        opt.solve(warm_start=False)


def test_a_simulator_error_is_a_failed_verification_not_a_crash(monkeypatch):
    from mhrtrajopt.ocp import verify

    def broken(*args, **kwargs):
        raise RuntimeError("integrator step size underflow")

    monkeypatch.setattr(verify, "simulate_hop", broken)
    sol = HopOptimizer(HopProblem(kind="periodic", robot=R1, height=1.0)).solve(raise_on_failure=False)
    assert not sol.success and sol.status == "verification_failed"
    assert "RuntimeError: integrator step size underflow" in sol.failure


def test_verify_false_reports_no_checks_and_stays_solved(coarse):
    # the coarse optimum fails its verification (above); not verified, the converged optimum is "solved"
    opt, _ = coarse
    sol = opt.solve(verify=False, warm_start=False)
    assert sol.verification is None and sol.status == "solved"


# ---- the report as typed, frozen records (issue 14, item 5) -----------------------------------------------
def test_the_verification_is_frozen_typed_and_round_trips_into_json(coarse, tmp_path):
    import dataclasses
    import json

    from mhrtrajopt.ocp.verify import CHECKS, HopVerification, Verification, VerificationCheck

    _, sol = coarse
    v = sol.verification
    assert isinstance(v, Verification) and all(isinstance(c, VerificationCheck) for c in v.checks)
    assert all(isinstance(h, HopVerification) for h in v.hops) and len(v.hops) == 1
    for obj, name in ((v, "passed"), (v.checks[0], "value"), (v.hops[0], "apex_height_error")):
        with pytest.raises(dataclasses.FrozenInstanceError):
            setattr(obj, name, 0.0)
    # attributes, not string keys: the summary values are the checks' values
    assert v.max_apex_height_error == v.check("apex_height_error").value == abs(v.hops[0].apex_height_error)
    assert "apex_height_error" in {c.name for c in v.failed_checks} and not v.passed
    assert v.check("completed").passed and all(not c.passed for c in v.failed_checks)
    assert [c.name for c in v.checks] == [n for n in CHECKS if n != "user_constraints"]
    with pytest.raises(KeyError, match="no check 'speed'; this verification has: completed, apex_height_error"):
        v.check("speed")
    data = json.loads(json.dumps(v.to_dict(), allow_nan=False))
    assert list(data) == ["method", "passed", "checks", "tolerances", "completed", "max_apex_height_error",
                          "max_phase_time_error", "max_dense_violation", "max_dense_violation_at",
                          "max_ledger_residual_optimal", "max_ledger_residual_simulated", "user_constraints", "hops"]
    assert data["checks"][1] == {"name": "apex_height_error", "what": "apex height error", "unit": "m",
                                 "value": v.max_apex_height_error, "tolerance": 5e-3, "passed": False, "detail": ""}
    assert data["tolerances"] == dataclasses.asdict(sol.problem.verification)
    assert list(data["hops"][0]) == ["hop", "completed", "failure", "violations", "h_r_simulated", "h_r_optimal",
                                     "apex_height_error", "phase_time_errors", "ledger_residual_simulated",
                                     "twr_cyc_simulated", "mu_required_simulated", "ledger_residual_optimal"]
    # solution.json holds exactly that dictionary
    sol.save(tmp_path, figures=False)
    assert json.loads((tmp_path / "solution.json").read_text())["verification"] == data
    assert repr(v).startswith("Verification(method=") and "checks=<" in repr(v) and "\n" not in repr(v)
    assert repr(v.checks[1]).startswith("VerificationCheck(name='apex_height_error', what='apex height error'")


def test_an_unmeasured_check_is_none_in_the_file_and_an_aborted_hop_lists_no_measurements():
    import json

    from mhrtrajopt.ocp.verify import HopVerification, VerificationCheck

    check = VerificationCheck(name="apex_height_error", what="apex height error", value=math.nan, tolerance=5e-3,
                              unit="m", passed=False, detail="not measured")
    assert json.loads(json.dumps(check.to_dict(), allow_nan=False))["value"] is None
    hop = HopVerification(hop=0, completed=False, failure="RuntimeError: boom", ledger_residual_optimal=1e-6)
    assert hop.to_dict() == {"hop": 0, "completed": False, "failure": "RuntimeError: boom", "violations": [],
                             "ledger_residual_optimal": 1e-6}
