"""No module outside ``mhrtrajopt.model`` depends on the order of a state vector.

The test builds the two-body hopper with every phase state *permuted* (the
same physics, the entries in another order, the layouts renamed to match) and
runs the simulator, the optimiser and its verification on it. A module that
indexed a state by a literal position (``z[4]`` for ``vy``) would read the
wrong entry and give another answer; reading by name gives the same answer
to round-off. A source scan backs it up for the most common slip.
"""

import ast
import dataclasses
import math
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from mhrtrajopt.model import R1
from mhrtrajopt.model.hopper import hopper_description
from mhrtrajopt.model.layout import Layout
from mhrtrajopt.model.protocol import ModelDescription, PathCheck, PhaseModel, Transition
from mhrtrajopt.ocp import HopOptimizer, HopProblem
from mhrtrajopt.sim import ConstantReboundThrust, simulate

PACKAGE = Path(__file__).resolve().parents[1] / "mhrtrajopt"
#: a permutation per phase: new position k holds old entry ORDER[k]
ORDER = {"drop": (4, 0, 5, 2, 1, 3), "stance": (2, 0, 3, 1), "rebound": (4, 0, 5, 2, 1, 3),
         "early_flight": (7, 2, 0, 5, 1, 6, 3, 4)}


def _perm(name: str, n: int) -> np.ndarray:
    P = np.zeros((n, n))
    for k, j in enumerate(ORDER[name]):
        P[k, j] = 1.0
    return P  # x_new = P x_old


def _permuted_model() -> ModelDescription:
    base = hopper_description()
    n_act = base.actuators.size
    n_p = len(base.parameter_names)
    phases, transitions = {}, {}
    for name, ph in base.phases.items():
        n = ph.nx
        P = ca.DM(_perm(name, n))
        xn, F, p = ca.SX.sym("x", n), ca.SX.sym("F", n_act), ca.SX.sym("p", n_p)
        c = ca.SX.sym("c", ph.constants.size)
        xo = P.T @ xn

        def wrap(fn, out, with_F=True):
            args = [xo, F, p, c] if with_F else [xo, p, c]
            ins = [xn, F, p, c] if with_F else [xn, p, c]
            return ca.Function(fn.name() + "_perm", ins, [out(fn(*args))])

        checks = tuple(dataclasses.replace(
            ch, function=wrap(ch.function, lambda g: g),
            scale=None if ch.scale is None else wrap(ch.scale, lambda s: s)) for ch in ph.checks)
        layout = Layout(tuple(ph.state.variables[j] for j in ORDER[name]))
        phases[name] = PhaseModel(
            name=name, contact=ph.contact, state=layout, constants=ph.constants,
            dynamics=wrap(ph.dynamics, lambda d: P @ d), rates=wrap(ph.rates, lambda r: r),
            observe=wrap(ph.observe, lambda o: o), energy=wrap(ph.energy, lambda e: e, with_F=False), checks=checks,
            policy_phase=ph.policy_phase,
        )
    for name, tr in base.transitions.items():
        ns, nt = base.phases[tr.source].nx, base.phases[tr.target].nx
        Ps, Pt = ca.DM(_perm(tr.source, ns)), ca.DM(_perm(tr.target, nt))
        xn, p, F = ca.SX.sym("x", ns), ca.SX.sym("p", n_p), ca.SX.sym("F", n_act)
        c = ca.SX.sym("c", base.phases[tr.source].constants.size)
        xo = Ps.T @ xn
        x_plus, c_plus, loss, impulse = tr.reset(xo, p, c)

        def wrap1(fn):
            return None if fn is None else ca.Function(fn.name() + "_perm", [xn, p, c], [fn(xo, p, c)])

        guard = ca.Function(tr.guard.name() + "_perm", [xn, F, p, c], [tr.guard(xo, F, p, c)])
        transitions[name] = dataclasses.replace(
            tr, guard=guard, end_conditions=wrap1(tr.end_conditions), impulse_checks=wrap1(tr.impulse_checks),
            reset=ca.Function(tr.reset.name() + "_perm", [xn, p, c], [Pt @ x_plus, c_plus, loss, impulse]),
        )
    p = ca.SX.sym("p", n_p)
    h, th, vx, om = ca.SX.sym("h"), ca.SX.sym("theta"), ca.SX.sym("vx"), ca.SX.sym("omega")
    apex = ca.Function("apex_perm", [h, th, vx, om, p], [ca.DM(_perm("drop", 6)) @ base.apex_state(h, th, vx, om, p)])
    return dataclasses.replace(base, name="hopper-permuted", phases=phases, transitions=transitions, apex_state=apex)


class _PermutedRobot:
    """R1's parameters, simulated and optimised on the permuted model."""

    _model = None

    def __init__(self, robot):
        self._robot = robot

    @property
    def model(self):
        if _PermutedRobot._model is None:
            _PermutedRobot._model = _permuted_model()
        return _PermutedRobot._model

    def replace(self, **changes):
        return _PermutedRobot(self._robot.replace(**changes))

    def __getattr__(self, name):
        return getattr(self._robot, name)

    def __hash__(self):
        return hash(("permuted", self._robot))

    def __eq__(self, other):
        return isinstance(other, _PermutedRobot) and other._robot == self._robot


def test_the_simulator_reads_states_by_name():
    policy = ConstantReboundThrust(0.6, R1.weight)
    ref = simulate(R1, policy, 1.0, hops=2, theta0=0.005)
    perm = simulate(_PermutedRobot(R1), policy, 1.0, hops=2, theta0=0.005)
    assert perm.termination == ref.termination == "completed"
    for a, b in zip(ref.hops, perm.hops):
        assert b.h_r == pytest.approx(a.h_r, rel=1e-9)
        assert b.twr_cyc == pytest.approx(a.twr_cyc, rel=1e-9)
        for k, v in a.ledger.terms().items():
            assert b.ledger.terms()[k] == pytest.approx(v, rel=1e-7, abs=1e-9)
        for pa, pb in zip(a.phases, b.phases):
            np.testing.assert_allclose(pb.theta, pa.theta, rtol=1e-7, atol=1e-10)
            np.testing.assert_allclose(pb.vy, pa.vy, rtol=1e-7, atol=1e-9)


@pytest.mark.parametrize("kind, extra", [("periodic", {"height": 1.0}), ("planar", {"height": 1.0, "distance": 0.3})])
def test_the_optimiser_and_its_verification_read_states_by_name(kind, extra, request):
    if kind == "periodic" and extra == {"height": 1.0}:
        ref = request.getfixturevalue("r1_periodic_1m")  # the same problem, solved once per session
    else:
        ref = HopOptimizer(HopProblem(kind=kind, robot=R1, **extra)).solve()
    perm = HopOptimizer(HopProblem(kind=kind, robot=_PermutedRobot(R1), **extra)).solve()
    assert perm.twr_cyc == pytest.approx(ref.twr_cyc, rel=1e-6)
    assert perm.verification.max_apex_height_error == pytest.approx(ref.verification.max_apex_height_error,
                                                                       abs=2e-6)
    for pa, pb in zip(ref.hops[0], perm.hops[0]):
        np.testing.assert_allclose(pb.theta, pa.theta, atol=1e-5)
        np.testing.assert_allclose(pb.y, pa.y, atol=1e-6)


#: modules outside model/ that may still index the model's vectors by position, with the reason
_ALLOWED = {
    "control/linearize.py": "lateral subsystem picked by FLIGHT_STATE.index(name) (names, not positions)",
}
#: names that, by the toolbox's conventions, hold a state vector of a phase
_STATE_NAMES = {"z", "z0", "z_td", "z_lo", "z_end", "s", "s0", "s1", "d0", "d1", "r0", "r1", "lo", "hi", "y0",
                "x_end", "x_plus", "X", "Xd", "q", "qd", "q0", "qd0", "q_td", "q_lo", "qd_plus", "qd_minus"}


def _literal(node) -> bool:
    if isinstance(node, ast.Constant) and isinstance(node.value, int):
        return node.value not in (0, -1)  # first/last sample or column is about time, not the state layout
    if isinstance(node, ast.Slice):
        return any(x is not None and isinstance(x, ast.Constant) and isinstance(x.value, int) and x.value not in (0, -1)
                   for x in (node.lower, node.upper))
    if isinstance(node, ast.Tuple):
        return _literal(node.elts[0]) if node.elts else False
    return False


def test_no_literal_state_index_outside_the_model():
    found = []
    for path in sorted(PACKAGE.rglob("*.py")):
        rel = path.relative_to(PACKAGE).as_posix()
        if rel.startswith("model/") or rel in _ALLOWED:
            continue
        for node in ast.walk(ast.parse(path.read_text())):
            if (isinstance(node, ast.Subscript) and isinstance(node.value, ast.Name)
                    and node.value.id in _STATE_NAMES and _literal(node.slice)):
                found.append(f"{rel}:{node.lineno}: {ast.unparse(node)}")
    assert not found, "literal state indices outside mhrtrajopt/model:\n" + "\n".join(found)
