"""The continuous cascade in C: the same law, the same hops as the SciPy path, and the SciPy path where C cannot."""

import dataclasses

import numpy as np
import pytest

from mhrtrajopt.control import CascadeGains, ContinuousCascadePD, PDGains, PlacementGains, ReboundFeedForward
from mhrtrajopt.control import TimedReboundFeedForward, TrimmedFeedForward
from mhrtrajopt.control.controller import TiltReference
from mhrtrajopt.control.spec import Shaping, ShapingSpec
from mhrtrajopt.model import R1
from mhrtrajopt.ocp.feedforward import OptimalFeedForward
from mhrtrajopt.sim import HybridState, Phase, SimulationOptions, simulate
from mhrtrajopt.sim.compiled_policy import CascadeLaw

U1_MAX = 2 * R1.thrust_max_per_pair
#: the loops of the shipped R1 design, with a touchdown-angle feedback
GAINS = CascadeGains(PDGains(4.2916220354064425, 0.641441238456242), PDGains(0.2620260160696108, 0.31590579167462723),
                     PlacementGains(0.03, 0.15))


def _runs(policy, robot=R1, hops=2):
    out = {}
    for integrator in ("compiled", "scipy"):
        opts = SimulationOptions(rtol=1e-8, atol=1e-8, integrator=integrator, stop_on_violation=False)
        out[integrator] = simulate(robot, policy, 1.0, hops=hops, options=opts)
    return out["compiled"], out["scipy"]


def _assert_same_hops(fast, ref):
    """Both paths: the same failures, apexes, cycle TWR and ledger (1e-9 relative, 1e-9 J), the same series."""
    assert fast.inputs["integrator"] == "compiled" and ref.inputs["integrator"] == "scipy"
    assert len(fast.hops) == len(ref.hops)
    for a, b in zip(fast.hops, ref.hops, strict=True):
        assert a.failure == b.failure
        assert a.completed
        assert a.h_r == pytest.approx(b.h_r, rel=1e-9)
        assert a.twr_cyc == pytest.approx(b.twr_cyc, rel=1e-9)
        assert a.info["ledger"].residual == pytest.approx(b.info["ledger"].residual, abs=1e-9)  # [J]
        for pa, pb in zip(a.phases, b.phases, strict=True):
            assert pa.t.size == pb.t.size
            for name in ("theta", "x", "U1", "U2"):  # [rad], [m], [N], [N]
                got, want = getattr(pa, name), getattr(pb, name)
                assert np.max(np.abs(got - want)) <= 1e-9 * max(1.0, np.max(np.abs(want))), (pa.phase, name)


@pytest.fixture(scope="module")
def optimal(r1_periodic_1m):
    return OptimalFeedForward(r1_periodic_1m)


@pytest.mark.parametrize("make, shaping, reference", [
    (lambda opt: ReboundFeedForward(0.45 * U1_MAX), ShapingSpec().linear(), TiltReference(0.01, -0.02, 0.05)),
    (lambda opt: ReboundFeedForward(0.45 * U1_MAX), ShapingSpec(kind=Shaping.SQRT), None),
    (lambda opt: TimedReboundFeedForward(0.8 * U1_MAX, 0.16), ShapingSpec().linear(), TiltReference(-0.02)),
    (lambda opt: opt, ShapingSpec().linear(), None),
    (lambda opt: TrimmedFeedForward(opt, -0.2 * U1_MAX, U1_MAX, scale=1.2), ShapingSpec().linear(),
     TiltReference(0.0, 0.03)),
], ids=["C1-reference", "C1-sqrt", "C3-reference", "optimal", "optimal-trimmed"])
def test_the_continuous_cascade_flies_compiled_and_matches_the_scipy_path(optimal, make, shaping, reference):
    policy = ContinuousCascadePD(R1, GAINS, shaping, make(optimal), drop_reference=reference)
    _assert_same_hops(*_runs(policy))


def test_the_cascade_on_ideal_motors_matches_too():
    robot = dataclasses.replace(R1, tau_motor=0.0)
    policy = ContinuousCascadePD(robot, GAINS.with_placement(None), ShapingSpec().linear(),
                                 ReboundFeedForward(0.45 * U1_MAX))
    _assert_same_hops(*_runs(policy, robot, hops=1))


def test_a_callable_reference_or_a_changed_call_keeps_the_scipy_path():
    """Only a TiltReference is evaluated in C; a subclass that changes __call__ is not trusted."""
    ff = ReboundFeedForward(0.45 * U1_MAX)
    opts = SimulationOptions(store_time_series=False)
    lam = ContinuousCascadePD(R1, GAINS, ShapingSpec().linear(), ff, drop_reference=lambda t: 0.01)
    assert lam.cascade_law(Phase.DROP) is None
    assert simulate(R1, lam, 1.0, hops=1, options=opts).inputs["integrator"] == "scipy"

    class Halved(ContinuousCascadePD):
        def __call__(self, phase, t, state):
            U1, U2 = super().__call__(phase, t, state)
            return 0.5 * U1, U2

    halved = Halved(R1, GAINS, ShapingSpec().linear(), ff)
    assert simulate(R1, halved, 1.0, hops=1, options=opts).inputs["integrator"] == "scipy"
    state = HybridState(*([0.0] * len(HybridState._fields)))
    assert halved(Phase.REBOUND, 0.01, state)[0] == pytest.approx(0.5 * ContinuousCascadePD(
        R1, GAINS, ShapingSpec().linear(), ff)(Phase.REBOUND, 0.01, state)[0], rel=1e-15)


def test_the_law_describes_what_the_policy_computes():
    policy = ContinuousCascadePD(R1, GAINS, ShapingSpec().linear(), TimedReboundFeedForward(3.0, 0.1),
                                 x_ref=0.2, drop_reference=TiltReference(0.01, 0.02, 0.03))
    drop, rebound, stance = (policy.cascade_law(p) for p in (Phase.DROP, Phase.REBOUND, Phase.STANCE))
    assert (drop.mode, rebound.mode, stance.mode) == ("drop", "rebound", "feedforward")
    assert drop.placement == (0.03, 0.15) and drop.reference == (0.01, 0.02, 0.03) and drop.x_ref == 0.2
    assert rebound.burst == (3.0, 0.1, 1e-3) and drop.burst is None
    assert drop.attitude == (GAINS.attitude.kp, GAINS.attitude.kd)


def test_a_bad_law_is_refused_naming_the_field():
    with pytest.raises(ValueError, match=r"mode = 'flight'.*valid: feedforward, drop, rebound"):
        CascadeLaw("flight", (1.0, 0.1), (0.1, 0.1), None, None, 0.0, 0.3, 1.0, 1.0, False, 5.0)
    with pytest.raises(ValueError, match="finite float"):
        CascadeLaw("drop", (float("nan"), 0.1), (0.1, 0.1), None, None, 0.0, 0.3, 1.0, 1.0, False, 5.0)


def test_a_tilt_reference_is_the_quadratic_and_checks_its_numbers():
    ref = TiltReference(0.1, -0.2, 0.3)
    for t in (0.0, 0.123, 0.7):
        assert ref(t) == 0.1 + -0.2 * t + 0.3 * t * t
    with pytest.raises(ValueError, match=r"TiltReference.r1 = inf"):
        TiltReference(0.0, float("inf"))


def test_feedforwards_whose_profiles_are_only_close_keep_the_scipy_path(optimal):
    """A subclass of the timed burst, a trim of a trim: their profiles equal them to rounding only, which would
    move a feedback loop's steps; the law is refused and the SciPy path flies them."""

    @dataclasses.dataclass(frozen=True)
    class MyTimed(TimedReboundFeedForward):
        pass

    for ff in (MyTimed(0.8 * U1_MAX, 0.16), TrimmedFeedForward(TrimmedFeedForward(optimal, 1.0, U1_MAX), 1.0, U1_MAX)):
        policy = ContinuousCascadePD(R1, GAINS, ShapingSpec().linear(), ff)
        assert all(policy.cascade_law(p) is None for p in Phase)
        sim = simulate(R1, policy, 1.0, hops=1, options=SimulationOptions(store_time_series=False))
        assert sim.inputs["integrator"] == "scipy"
