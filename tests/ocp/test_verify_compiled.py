"""The verification's played-back optima on the compiled simulator equal the SciPy path (issue 15, follow-up).

``verify_solution`` re-simulates every optimum with a :class:`~mhrtrajopt.ocp.verify.PlaybackPolicy`
(per phase a PPoly of ``(U1, U2)`` in normalised time). The compiled path evaluates that PPoly in C
as ``scipy.interpolate.PPoly.__call__`` does (the same interval search and power sums), so the two
reports agree: every number to 1e-12 relative (they are usually bit-identical), the ledgers to 1e-9 J.
"""

import math

import numpy as np
import pytest
from scipy.interpolate import CubicHermiteSpline, PPoly

from mhrtrajopt.model import R1, R2
from mhrtrajopt.ocp import HopProblem, solve, verify
from mhrtrajopt.sim import compiled
from mhrtrajopt.sim.kernels import model_kernels
from mhrtrajopt.sim.policy import Phase
from mhrtrajopt.sim.simulator import SimulationOptions, simulate

RTOL = 1e-12  # relative agreement of the two reports [-]
LEDGER_ATOL = 1e-9  # [J]

pytestmark = pytest.mark.skipif(isinstance(compiled.library(R1.model), str),
                                reason="no working C compiler: only the SciPy path exists here")


def _reports(monkeypatch, solution) -> tuple:
    """The verification of ``solution`` on the SciPy path and on the compiled path (forced: an error otherwise)."""
    out = []
    for path in ("scipy", "compiled"):
        monkeypatch.setattr(verify, "SimulationOptions", lambda path=path: SimulationOptions(integrator=path))
        out.append(verify.verify_solution(solution))
    return out[0], out[1]


def _same(a, b, where: str = "report") -> None:
    """Two reports agree: equal structure and strings, numbers to RTOL (ledger terms to LEDGER_ATOL [J])."""
    if isinstance(a, dict):
        assert isinstance(b, dict) and a.keys() == b.keys(), where
        for key in a:
            _same(a[key], b[key], f"{where}.{key}")
    elif isinstance(a, (list, tuple)):
        assert isinstance(b, (list, tuple)) and len(a) == len(b), where
        for i, (x, y) in enumerate(zip(a, b)):
            _same(x, y, f"{where}[{i}]")
    elif isinstance(a, (float, np.floating)) and not isinstance(a, bool):
        if math.isnan(a):
            assert math.isnan(b), where
        else:
            atol = LEDGER_ATOL if "ledger" in where else 0.0
            assert abs(a - b) <= atol + RTOL * abs(a), f"{where}: {a!r} != {b!r}"
    elif isinstance(a, np.ndarray):
        np.testing.assert_allclose(b, a, rtol=RTOL, atol=0.0, err_msg=where)
    else:
        assert a == b, f"{where}: {a!r} != {b!r}"


def _check(monkeypatch, problem: HopProblem):
    sol = solve(problem, verify=False)
    assert sol.solver_stats["success"], problem
    ref, fast = _reports(monkeypatch, sol)
    assert ref.completed and fast.completed, (ref.checks, fast.checks)
    _same(ref.to_dict(), fast.to_dict())
    for key in ("max_apex_height_error", "max_phase_time_error"):
        assert getattr(ref, key) == pytest.approx(getattr(fast, key), rel=RTOL, abs=0.0), key
    assert abs(ref.max_ledger_residual_simulated - fast.max_ledger_residual_simulated) <= LEDGER_ATOL
    return ref


@pytest.mark.parametrize("motor_model", ["lag", "ideal"])
def test_r1_periodic_2m_verifies_the_same_on_both_paths(monkeypatch, motor_model):
    ref = _check(monkeypatch, HopProblem(kind="periodic", robot=R1, height=2.0, motor_model=motor_model))
    assert ref.passed


def test_r2_planar_hop_verifies_the_same_on_both_paths(monkeypatch):
    _check(monkeypatch, HopProblem(kind="planar", robot=R2, height=1.0, distance=0.3))


def test_climb_verifies_the_same_on_both_paths(monkeypatch):
    _check(monkeypatch, HopProblem(kind="transition", robot=R1, h_start=1.0, h_end=1.2))


def test_slip_optimum_verifies_the_same_on_both_paths(monkeypatch):
    from mhrtrajopt.model.slip import SLIP_DEFAULT

    if isinstance(compiled.library(SLIP_DEFAULT.model), str):
        pytest.skip("the SLIP model does not compile here")
    _check(monkeypatch, HopProblem(kind="periodic", robot=SLIP_DEFAULT, height=1.0))


def _random_ppoly(rng, order: int, pieces: int, duplicate: bool = False) -> PPoly:
    x = np.sort(rng.uniform(0.0, 1.0, pieces + 1))
    x[0], x[-1] = 0.0, 1.0
    if duplicate and pieces > 2:
        x[2] = x[1]  # a zero-length piece
    return PPoly(rng.normal(size=(order, pieces, 2)) * 10.0 ** rng.integers(-2, 3), x)


def test_the_c_playback_evaluates_like_the_python_policy():
    """Command by command (breakpoints, both ends, outside the phase, a zero duration), bit for bit."""
    rng = np.random.default_rng(7)
    kernel = model_kernels(R1.model, R1)["rebound"]
    lib = compiled.library(R1.model)
    for trial in range(40):
        duration = {0: 0.0, 1: 1.0, 3: 1.0}.get(trial, float(rng.uniform(0.05, 0.5)))  # 1 s: tau on the breakpoints
        pp = _random_ppoly(rng, int(rng.integers(1, 6)), int(rng.integers(1, 9)), duplicate=trial % 3 == 0)
        if trial % 5 == 0:
            pp = CubicHermiteSpline(pp.x[np.r_[True, np.diff(pp.x) > 0]], rng.normal(size=(np.sum(
                np.r_[True, np.diff(pp.x) > 0]), 2)), rng.normal(size=(np.sum(np.r_[True, np.diff(pp.x) > 0]), 2)))
        policy = verify.PlaybackPolicy({"rebound": (duration, pp)})
        spec = compiled.phase_policy(policy, Phase.REBOUND, kernel)
        assert spec is not None and spec.kind == "playback"
        t0 = 0.0 if trial % 2 else float(rng.uniform(0.0, 2.0))
        fast = compiled.CompiledPhase(lib, kernel, spec, [("guard", tr.name) for tr in kernel.transitions], [-1.0],
                                      R1.to_vector(), np.zeros(0), t0, False, 0.0, 1e-10, 1e-10, {})
        s = np.concatenate([pp.x * duration, rng.uniform(-0.1, 1.1, 30) * max(duration, 0.1), [-1.0, 5.0]])
        ys = np.zeros((fast.n, s.size))
        s = (t0 + s) - t0  # the phase times as the simulator forms them
        want = np.array([kernel.command(*policy(Phase.REBOUND, float(v), None)) for v in s]).T
        np.testing.assert_array_equal(fast.commands(t0 + s, ys), want)  # C
        np.testing.assert_array_equal(spec.commands(s, {}), want)  # the vectorised samples


def test_only_the_documented_playback_form_runs_compiled():
    kernel = model_kernels(R1.model, R1)["rebound"]
    pp = PPoly(np.ones((2, 1, 2)), [0.0, 1.0])

    class Overridden(verify.PlaybackPolicy):
        def __call__(self, phase, t, state):
            return 1.0, 0.0

    assert compiled.phase_policy(Overridden({"rebound": (0.3, pp)}), Phase.REBOUND, kernel) is None
    bad = [PPoly(np.ones((2, 1, 3)), [0.0, 1.0]),  # three columns
           PPoly(np.ones((2, 1, 2)), [0.0, 1.0], extrapolate=False),
           PPoly(np.full((2, 1, 2), np.nan), [0.0, 1.0])]
    for interp in bad:
        assert compiled.phase_policy(verify.PlaybackPolicy({"rebound": (0.3, interp)}), Phase.REBOUND, kernel) is None
    assert compiled.phase_policy(verify.PlaybackPolicy({}), Phase.REBOUND, kernel) is None  # no such phase


@pytest.mark.parametrize("robot", [R1, R2], ids=["R1", "R2"])
def test_the_reachable_height_bound_runs_compiled_and_agrees_with_scipy(robot):
    """A failed solve's hint (``max_reachable_height``): its policy is a threshold law, simulated in C."""
    policy = verify._FullThrustWhileRising(robot.weight, 0.6)
    for h in (0.5, 1.5, 3.0):
        runs = [simulate(robot, policy, h, options=SimulationOptions(integrator=path, rtol=1e-8, atol=1e-8,
                                                                      store_time_series=False))
                for path in ("scipy", "compiled")]  # "compiled" raises when C cannot run the policy
        assert runs[0].termination == runs[1].termination == "completed"
        assert runs[1].hops[0].h_r == pytest.approx(runs[0].hops[0].h_r, rel=1e-9, abs=1e-9)
    bounds = {path: verify._reachable_height(robot, 0.6, integrator=path) for path in ("scipy", "compiled")}
    assert 0.5 < bounds["scipy"] < 60.0
    assert abs(bounds["compiled"] - bounds["scipy"]) <= 1e-3  # brentq's xtol
    assert verify.max_reachable_height(robot, 0.6) == bounds["compiled"]  # "auto" takes C
