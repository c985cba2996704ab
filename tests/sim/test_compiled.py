"""The compiled phase integrator against SciPy's solve_ivp (the reference): same hops to 1e-9 relative.

Every case simulates the same drop twice, with ``integrator="scipy"`` and
``integrator="compiled"``, and compares the apex heights, the phase times,
every stored sample (the uniform samples and, in contact phases, the
integrator's own steps; so the final states too), every ledger term (1e-9 J)
and the reported violations. The compiled path transcribes SciPy's DOP853 and
event location and sums through NumPy's own BLAS, so the two usually agree to
the last bit; 1e-9 relative is the tolerance the issue asks for.
"""

import math
import subprocess
import warnings

import numpy as np
import pytest

from mhrtrajopt.model import R1, R2
from mhrtrajopt.ocp.verify import _FullThrustWhileRising
from mhrtrajopt.sim import NoThrust, PolicyError, SimulationOptions, SimulationWarning, simulate
from mhrtrajopt.sim import compiled, compiled_library
from mhrtrajopt.sim.kernels import model_kernels
from mhrtrajopt.sim.policy import HybridState, Phase, ThresholdLaw
from mhrtrajopt.sim.strategies import make_strategy
from tests.sim.compare import both as _both, compare as _compare

pytestmark = pytest.mark.skipif(isinstance(compiled.library(R1.model), str),
                                reason="no working C compiler: only the SciPy path exists here")


def _strategy(name: str, robot):
    if name == "C0":
        return make_strategy("C0", robot)
    if name == "C1":
        return make_strategy("C1", robot, alpha_p=0.6)
    if name == "C2":
        return make_strategy("C2", robot, alpha_p=0.8, threshold=1.0)
    return make_strategy("C3", robot, alpha_p=0.7, on_time=0.05)


@pytest.mark.parametrize("robot_name", ["R1", "R2"])
@pytest.mark.parametrize("strategy", ["C0", "C1", "C2", "C3"])
@pytest.mark.parametrize("lag", [True, False])
def test_compiled_hops_match_scipy(robot_name, strategy, lag):
    robot = {"R1": R1, "R2": R2}[robot_name]
    robot = robot if lag else robot.replace(tau_motor=0.0)
    policy = _strategy(strategy, robot)
    for h in (0.25, 1.0, 2.0):
        ref, fast = _both(robot, policy, h)
        assert ref.termination == "completed", (robot_name, strategy, h, ref.termination)
        _compare(ref, fast)


@pytest.mark.parametrize("stop", [True, False])
@pytest.mark.parametrize("strategy", ["C0", "C1", "C2", "C3"])
def test_compiled_tilted_multi_hop_drops_match_scipy(strategy, stop):
    """Open-loop tilted hops slip or tip over after a hop or two: the same hops and violations on both paths."""
    policy = _strategy(strategy, R1)
    ref, fast = _both(R1, policy, 1.0, hops=3, theta0=0.02, omega0=0.1, vx0=0.05,
                      options=SimulationOptions(stop_on_violation=stop))
    _compare(ref, fast)
    assert len(ref.hops) >= 2 and any(h.violations for h in ref.hops)


def test_compiled_thrust_in_every_phase_matches_scipy():
    policy = make_strategy("C2", R2, alpha_p=0.5, threshold=0.5, thrust_in_drop=True, thrust_in_stance=True)
    _compare(*_both(R2, policy, 1.5, theta0=0.02))


@pytest.mark.parametrize("stop", [True, False])
def test_compiled_reports_slip_like_scipy(stop):
    robot = R1.replace(mu_friction=0.05)
    ref, fast = _both(robot, NoThrust(), 1.0, theta0=0.1, options=SimulationOptions(stop_on_violation=stop))
    assert {v.kind for h in ref.hops for v in h.violations} & {"slip", "touchdown_slip"}
    _compare(ref, fast)


@pytest.mark.parametrize("stop", [True, False])
def test_compiled_reports_the_stroke_limit_like_scipy(stop):
    ref, fast = _both(R1.replace(r_max=0.05), NoThrust(), 2.0, options=SimulationOptions(stop_on_violation=stop))
    assert "stroke_limit" in {v.kind for h in ref.hops for v in h.violations}
    _compare(ref, fast)


def test_compiled_reports_ground_contact_and_no_rebound_like_scipy():
    _compare(*_both(R1, NoThrust(), 0.3, theta0=0.3, omega0=-6.0))
    ref, fast = _both(R1, make_strategy("C1", R1, alpha_p=R1.alpha_max), 0.5)  # thrust above weight
    assert ref.termination == "no_rebound"
    _compare(ref, fast)


def test_auto_uses_the_compiled_path_and_says_so():
    res = simulate(R1, _strategy("C1", R1), 0.5)
    assert res.inputs["integrator"] == "compiled" and "integrator_note" not in res.inputs


def test_policies_that_need_python_run_on_scipy():
    class Sampled:
        sample_period = 0.01

        def __init__(self):
            self.u = 0.0

        def sample(self, phase, t, state):
            self.u = 0.5 * R1.weight if phase is Phase.REBOUND else 0.0

        def __call__(self, phase, t, state):
            return self.u, 0.0

    res = simulate(R1, Sampled(), 0.5)
    assert res.inputs["integrator"] == "scipy" and "policy" in res.inputs["integrator_note"]
    assert simulate(R1, lambda phase, t, s: (0.0, 0.0), 0.5).inputs["integrator"] == "scipy"
    with pytest.raises(ValueError, match="integrator = 'compiled' is not possible"):
        simulate(R1, Sampled(), 0.5, options=SimulationOptions(integrator="compiled"))
    with pytest.raises(ValueError, match="integrator = 'compiled' is not possible.*method"):
        simulate(R1, NoThrust(), 0.5, options=SimulationOptions(integrator="compiled", method="RK45"))


def test_bad_integrator_names_the_valid_values():
    with pytest.raises(ValueError, match="SimulationOptions.integrator = 'fast'; valid: auto, compiled, scipy"):
        SimulationOptions(integrator="fast")


@pytest.fixture
def fresh_caches():
    """Clear the cached compiler and libraries before and after a test (monkeypatched environments)."""
    from mhrtrajopt.sim import simulator

    def clear():
        for fn in (compiled.library, compiled._compiler, simulator._warn_scipy_fallback):
            if hasattr(fn, "cache_clear"):  # not when monkeypatched
                fn.cache_clear()

    clear()
    yield
    clear()


def test_without_a_compiler_auto_falls_back_to_scipy_with_one_warning(monkeypatch, fresh_caches):
    ref = simulate(R1, _strategy("C2", R1), 1.0, options=SimulationOptions(integrator="scipy"))
    monkeypatch.setattr(compiled_library.shutil, "which", lambda name: None)
    monkeypatch.delenv("CC", raising=False)
    with pytest.warns(SimulationWarning, match="no C compiler"):
        res = simulate(R1, _strategy("C2", R1), 1.0)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # only once
        again = simulate(R1, _strategy("C2", R1), 1.0)
    assert res.inputs["integrator"] == again.inputs["integrator"] == "scipy"
    assert res.hops[0].h_r == ref.hops[0].h_r  # the same path: identical
    with pytest.raises(ValueError, match="no C compiler"):
        simulate(R1, NoThrust(), 1.0, options=SimulationOptions(integrator="compiled"))


def test_a_failing_compiler_falls_back(monkeypatch, tmp_path, fresh_caches):
    monkeypatch.setenv(compiled.CACHE_ENV, str(tmp_path / "cache"))
    monkeypatch.setenv("CC", "false")  # exists, "compiles" nothing
    monkeypatch.setattr(compiled_library, "_compiler", lambda: (compiled_library.shutil.which("false"), "false"))
    reason = compiled.library(R1.model)
    assert isinstance(reason, str) and "compiling the simulator failed" in reason
    with pytest.warns(SimulationWarning, match="compiling the simulator failed"):
        assert simulate(R1, NoThrust(), 0.5).inputs["integrator"] == "scipy"


def test_the_cache_can_be_relocated_or_disabled(monkeypatch, tmp_path, fresh_caches):
    monkeypatch.setenv(compiled.CACHE_ENV, "off")
    assert "disabled" in compiled.library(R1.model)
    compiled.library.cache_clear()
    monkeypatch.setenv(compiled.CACHE_ENV, str(tmp_path))
    lib = compiled.library(R1.model)
    assert not isinstance(lib, str) and lib.path.parent == tmp_path and lib.path.exists()
    names = sorted(p.name for p in tmp_path.iterdir())
    assert lib.path.name in names  # besides it only the checks' markers (cc-*.ok, blas-*.ok): no temporary files
    assert all(n == lib.path.name or (n.endswith(".ok") and n.split("-")[0] in ("cc", "blas")) for n in names)
    ref, fast = _both(R1, _strategy("C3", R1), 1.0)
    _compare(ref, fast)


def test_dense_steps_evaluate_like_scipys_ode_solution():
    """The compiled dense output against SciPy's own OdeSolution of Dop853DenseOutput on the same steps."""
    from scipy.integrate._ivp.common import OdeSolution
    from scipy.integrate._ivp.rk import Dop853DenseOutput

    rng = np.random.default_rng(3)
    ts = np.array([0.0, 0.1, 0.25, 0.3])
    t1 = np.array([0.1, 0.25, 0.31])  # the last step ends past the event at 0.3, as after an event
    ys = rng.normal(size=(4, 5))
    F = rng.normal(size=(3, 7, 5))
    ref = OdeSolution(ts, [Dop853DenseOutput(ts[k], t1[k], ys[k], F[k]) for k in range(3)])
    points = np.concatenate([ts, rng.uniform(0.0, 0.3, 50)])
    for dll in (None, compiled.library(R1.model).dll):  # NumPy and C
        dense = compiled.DenseSteps(ts, ys, ts[:3], t1, F, dll)
        np.testing.assert_array_equal(dense(points), ref(points))
        for t in (0.0, 0.1, 0.17, 0.3):
            np.testing.assert_array_equal(dense(t), ref(t))


@pytest.mark.parametrize("strategy", ["C0", "C1", "C2", "C3"])
def test_compiled_slip_model_matches_scipy(strategy):
    """The other model of the family (the rotor-assisted SLIP) runs on the compiled path unchanged."""
    from mhrtrajopt.model.slip import SLIP_DEFAULT

    if isinstance(compiled.library(SLIP_DEFAULT.model), str):
        pytest.skip("the SLIP model does not compile here")
    policy = _strategy(strategy, SLIP_DEFAULT)
    ref, fast = _both(SLIP_DEFAULT, policy, 1.0, hops=2, theta0=0.02)
    _compare(ref, fast)


def test_a_nan_in_a_trial_step_shrinks_the_step_as_scipy_does_instead_of_looping():
    """Regression: a trial step whose right-hand side gives NaN (a scaled 64 g robot in the critical map) made
    the C step-size control multiply the step by NaN (``NaN < MIN_FACTOR`` is false) and loop forever; Python's
    ``max(MIN_FACTOR, nan)`` is MIN_FACTOR, so SciPy shrinks the step. Both paths must find the same steady
    state. (faulthandler ends the run with a traceback instead of hanging CI should this ever loop again.)"""
    import dataclasses
    import faulthandler

    from mhrtrajopt.studies.map_cases import MAP_OPTIONS
    from mhrtrajopt.studies.scaling import scale_robot
    from mhrtrajopt.steady.steady_state import find_steady_state

    robot = scale_robot(R1, 0.0637137492852, 0.4)
    faulthandler.dump_traceback_later(120, exit=True)
    try:
        found = [find_steady_state(robot, 0.25, "C1", options=dataclasses.replace(MAP_OPTIONS, integrator=path),
                                   guess=0.9544468695248445) for path in ("compiled", "scipy")]
    finally:
        faulthandler.cancel_dump_traceback_later()
    assert found[0].alpha_p == found[1].alpha_p and found[0].twr_cyc == found[1].twr_cyc


def test_the_library_key_covers_scipys_tableau_without_importing_it(monkeypatch):
    """The key reads SciPy's DOP853 tableau module as text (no import of scipy.integrate) and changes with it."""
    import sys

    from mhrtrajopt.sim import compiled

    text = compiled_library._tableau_text()
    assert "INTERPOLATOR_POWER" in text and "N_STAGES" in text
    fns = compiled_library._functions(R1.model)
    key = compiled_library._key(fns, ("cc", "cc 1.0"))
    monkeypatch.setattr(compiled_library, "_tableau_text", lambda: text + "\n# another tableau")
    assert compiled_library._key(fns, ("cc", "cc 1.0")) != key
    # read, not imported (in a fresh interpreter: other tests here import scipy.integrate)
    code = ("import sys; from mhrtrajopt.sim import compiled; compiled._tableau_text(); "
            "assert 'scipy.integrate' not in sys.modules, sorted(m for m in sys.modules if m.startswith('scipy'))")
    subprocess.run([sys.executable, "-c", code], check=True, capture_output=True)


def test_the_blas_check_is_made_once_per_file_and_kept_in_the_cache(monkeypatch, tmp_path):
    """The bit-for-bit check of NumPy's BLAS runs once per BLAS file; its verdict is a file in the cache."""
    monkeypatch.setenv(compiled.CACHE_ENV, str(tmp_path))
    calls = []
    real = compiled_library._blas_matches_numpy

    def counted(funcs, ilp64):
        calls.append(ilp64)
        return real(funcs, ilp64)

    monkeypatch.setattr(compiled_library, "_blas_matches_numpy", counted)
    try:
        for _ in range(2):
            compiled_library.numpy_blas.cache_clear()
            first = compiled_library.numpy_blas()
        if first is None:
            pytest.skip("NumPy's BLAS functions are not found on this platform")
        assert len(calls) == 1
        assert len(list(tmp_path.glob("blas-*.ok"))) == 1
        monkeypatch.setenv(compiled.CACHE_ENV, "off")  # no cache: every process checks
        compiled_library.numpy_blas.cache_clear()
        assert compiled_library.numpy_blas() == first and len(calls) == 2
    finally:
        compiled_library.numpy_blas.cache_clear()


def test_the_library_key_is_the_functions_and_changes_with_any_of_them():
    """The key serialises the model's Functions: the same Functions give the same key (in another process
    too), a changed Function another key."""
    import sys

    import casadi as ca

    fns = compiled_library._functions(R1.model)
    key = compiled_library._key(fns, ("cc", "cc 1.0"))
    assert compiled_library._key(compiled_library._functions(R1.model), ("cc", "cc 1.0")) == key
    x = ca.SX.sym("x")
    assert compiled_library._key([*fns[:-1], ca.Function(fns[-1].name(), [x], [2 * x])], ("cc", "cc 1.0")) != key
    assert compiled_library._key(fns, ("cc", "cc 2.0")) != key
    code = ("from mhrtrajopt.model import R1; from mhrtrajopt.sim import compiled_library as c; "
            "print(c._key(c._functions(R1.model), ('cc', 'cc 1.0')))")
    out = subprocess.run([sys.executable, "-c", code], check=True, capture_output=True, text=True)
    assert out.stdout.strip() == key


def _fake_compiler(folder, name: str, code: int):
    path = folder / name
    path.write_text(f"#!/bin/sh\nexit {code}\n")
    path.chmod(0o755)
    return path


def test_the_compiler_is_identified_by_its_file_and_checked_once(monkeypatch, tmp_path, fresh_caches):
    """The key's compiler identity is the resolved file, its size and time; the file is run (--version)
    once, then remembered in the cache directory: later processes only stat it. Another file, another key."""
    import os

    monkeypatch.setenv(compiled.CACHE_ENV, str(tmp_path / "cache"))
    cc = _fake_compiler(tmp_path, "cc", 0)
    link = tmp_path / "cc-link"
    link.symlink_to(cc)
    monkeypatch.setenv("CC", str(link))
    runs = []
    real_run = compiled_library.subprocess.run
    monkeypatch.setattr(compiled_library.subprocess, "run", lambda *a, **k: (runs.append(a[0]), real_run(*a, **k))[1])
    path, identity = compiled_library._compiler()
    assert path == str(link) and identity.startswith(f"{os.path.realpath(cc)} {cc.stat().st_size} ")
    assert len(runs) == 1
    compiled_library._compiler.cache_clear()  # as a new process
    assert compiled_library._compiler() == (path, identity) and len(runs) == 1  # not run again
    compiled_library._compiler.cache_clear()
    os.utime(cc, ns=(cc.stat().st_atime_ns, cc.stat().st_mtime_ns + 10**9))  # the same compiler, upgraded
    assert compiled_library._compiler()[1] != identity and len(runs) == 2


def test_a_cc_that_does_not_run_is_skipped_for_gcc(monkeypatch, tmp_path, fresh_caches):
    monkeypatch.setenv(compiled.CACHE_ENV, str(tmp_path / "cache"))
    monkeypatch.delenv("CC", raising=False)
    bin_dir = tmp_path / "bin"
    bin_dir.mkdir()
    _fake_compiler(bin_dir, "cc", 1)
    gcc = _fake_compiler(bin_dir, "gcc", 0)
    monkeypatch.setenv("PATH", str(bin_dir))
    assert compiled_library._compiler()[0] == str(gcc)



def _rising(robot, alpha: float):
    """Full thrust while the leg extends in stance and while rising in the rebound: a declared threshold law
    (the optimiser's reachable-height policy)."""
    return _FullThrustWhileRising(robot.weight, alpha)


def _kernel(robot, name: str):
    return model_kernels(robot.model, robot)[name]


@pytest.mark.parametrize("robot_name", ["R1", "R2"])
@pytest.mark.parametrize("lag", [True, False])
def test_a_declared_threshold_law_runs_compiled_and_matches_scipy(robot_name, lag):
    robot = {"R1": R1, "R2": R2}[robot_name]
    robot = robot if lag else robot.replace(tau_motor=0.0)
    policy = _rising(robot, 0.7)
    for h in (0.25, 1.0, 2.0):
        ref, fast = _both(robot, policy, h)
        assert ref.termination == "completed", (robot_name, h, ref.termination)
        _compare(ref, fast)
        # the stance thrust acted: more energy out than the rebound alone (the law is not a C1 in disguise)
        c1 = simulate(robot, make_strategy("C1", robot, alpha_p=0.7), h)
        assert fast.hops[0].h_r > c1.hops[0].h_r + 1e-3


def test_a_threshold_law_matches_scipy_in_tilted_multi_hop_drops():
    _compare(*_both(R1, _rising(R1, 0.6), 1.0, hops=3, theta0=0.02, omega0=0.1, vx0=0.05))


def test_equal_commands_with_a_declared_switch_keep_the_switch_in_c():
    policy = _rising(R1, 0.0)  # no thrust at all, but the stance still declares its switch
    spec = compiled.phase_policy(policy, Phase.STANCE, _kernel(R1, "stance"))
    assert spec.kind == "constant" and spec.switches == (("state", "rdot", 0.0),)
    _compare(*_both(R1, policy, 1.0))


def test_a_threshold_law_is_trusted_only_from_the_class_that_defines_call():
    class Overridden(_FullThrustWhileRising):
        def __call__(self, phase, t, state):  # no longer the law: must not run in C
            return (0.0, 0.0)

    stance = _kernel(R1, "stance")
    assert compiled.phase_policy(_rising(R1, 0.7), Phase.STANCE, stance).kind == "state_ge"
    assert compiled.phase_policy(Overridden(R1.weight, 0.7), Phase.STANCE, stance) is None
    res = simulate(R1, Overridden(R1.weight, 0.7), 0.5)
    assert res.inputs["integrator"] == "scipy" and "threshold law" in res.inputs["integrator_note"]


def _never(t, s):
    raise ZeroDivisionError


@pytest.mark.parametrize("switch", [
    lambda t, s: -s.rdot,  # the other sign: C would restart on the wrong side
    lambda t, s: s.rdot + 0.5,  # another surface
    lambda t, s: s.rdot + s.vy,  # one that moves with another field
    lambda t, s: s.rdot - t,  # or with time
    _never,  # one that fails on the probe states
], ids=["negated", "shifted", "mixed", "timed", "raising"])
def test_a_threshold_law_runs_in_c_only_with_its_own_surface_as_switch(switch):
    class Other(_FullThrustWhileRising):
        def switching_functions(self, phase):
            return [switch] if phase is Phase.STANCE else []

    policy = Other(R1.weight, 0.7)
    assert compiled.phase_policy(policy, Phase.STANCE, _kernel(R1, "stance")) is None
    assert compiled.phase_policy(policy, Phase.REBOUND, _kernel(R1, "rebound")).kind == "state_ge"


def test_a_threshold_law_c_cannot_read_runs_on_scipy():
    class Law(_FullThrustWhileRising):
        law = None
        switches = ()

        def threshold_law(self, phase):
            return self.law

        def switching_functions(self, phase):
            return list(self.switches)

    full, off = (0.5 * R1.weight, 0.0), (0.0, 0.0)
    cases = {
        "computed": (ThresholdLaw("y", 0.2, full, off), "stance"),  # y is computed from the leg in stance
        "constant 0": (ThresholdLaw("r", 0.1, full, off), "drop"),  # no leg stroke in flight
        "two switches": (ThresholdLaw("vy", 0.0, full, off), "rebound"),
        "non-finite": (ThresholdLaw("vy", 0.0, (math.nan, 0.0), off), "rebound"),
    }
    for what, (law, phase) in cases.items():
        policy = Law(R1.weight, 0.5)
        policy.law = law
        if what == "two switches":
            policy.switches = (lambda t, s: s.vy, lambda t, s: s.vy)
        assert compiled.phase_policy(policy, Phase(phase), _kernel(R1, phase)) is None, what
    policy = Law(R1.weight, 0.5)
    policy.law = cases["non-finite"][0]
    with pytest.raises(PolicyError, match="non-finite command"):
        simulate(R1, policy, 0.5)  # the SciPy path names it


def test_a_threshold_law_names_its_bad_field_and_pair():
    with pytest.raises(ValueError, match=r"ThresholdLaw.field = 'height' is not a state field; valid: x, y, theta"):
        ThresholdLaw("height", 0.0, (0.0, 0.0), (1.0, 0.0))
    with pytest.raises(ValueError, match=r"ThresholdLaw.above = \(1.0,\) must be a pair"):
        ThresholdLaw("vy", 0.0, (1.0,), (0.0, 0.0))
    law = ThresholdLaw("vy", 0.5, (2.0, 0.0), (0.0, 0.0))
    state = HybridState(0, 0, 0, 0, 0, 0.5, 0, 0, 0, 0)
    assert law(state) == (2.0, 0.0) and law(state._replace(vy=0.4999)) == (0.0, 0.0)
    assert law(state._replace(vy=math.nan)) == (0.0, 0.0)
