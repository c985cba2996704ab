"""Feed-forwards as piecewise polynomials: equal to the feed-forward, flown in C, identical on both paths."""

import dataclasses

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.interpolate import PPoly

from mhrtrajopt.control import FeedForwardPolicy, NoFeedForward, ReboundFeedForward, TimedReboundFeedForward
from mhrtrajopt.control import TrimmedFeedForward
from mhrtrajopt.control.playback import playback_profiles
from mhrtrajopt.model import R1
from mhrtrajopt.ocp.feedforward import OptimalFeedForward
from mhrtrajopt.sim import Phase, SimulationOptions, simulate

U1_MAX = 2 * R1.thrust_max_per_pair
#: the profile is the feed-forward up to rounding: 1e-12 of the thrust range [N]
ROUNDING = 1e-12 * U1_MAX


def _largest_difference(ff, phase_times=2001):
    """Largest |FeedForwardPolicy(ff) - ff| [N] over phase times from 0 to past every profile's end."""
    policy = FeedForwardPolicy(ff)
    worst = 0.0
    for phase in Phase:
        duration = policy.playback_schedule(phase)[0]
        for t in np.linspace(0.0, 1.5 * max(duration, 0.3), phase_times):
            got, want = policy(phase, float(t), None), ff(phase, float(t))
            worst = max(worst, abs(got[0] - want[0]), abs(got[1] - want[1]))
    return worst


@pytest.fixture(scope="module")
def optimal(r1_periodic_1m):
    return OptimalFeedForward(r1_periodic_1m)


@given(U1=st.floats(0.0, U1_MAX), on_time=st.floats(0.0, 0.4), period=st.sampled_from([1e-3, 2e-3, 0.05]))
@settings(max_examples=40, deadline=None)
def test_the_timed_burst_profile_is_the_burst(U1, on_time, period):
    assert _largest_difference(TimedReboundFeedForward(U1, on_time, period), 401) <= ROUNDING


def test_constant_schedules_are_exact():
    for ff in (NoFeedForward(), ReboundFeedForward(3.7), TrimmedFeedForward(ReboundFeedForward(9.0), -12.0, 10.0)):
        assert _largest_difference(ff) == 0.0


@given(delta=st.floats(-0.6 * U1_MAX, 0.6 * U1_MAX), scale=st.sampled_from([1.0, 0.8, 1.3, 2.5]))
@settings(max_examples=25, deadline=None)
def test_the_trimmed_optimum_is_the_trimmed_optimum_clips_included(optimal, delta, scale):
    """The trim and the scale clip the optimum's interpolant at 0 and U1_max: breakpoints where it crosses them."""
    ff = TrimmedFeedForward(optimal, delta, U1_MAX, scale=scale)
    assert _largest_difference(ff, 801) <= ROUNDING


def test_the_optimum_itself_is_played_back_exactly(optimal):
    assert _largest_difference(optimal) == 0.0


@pytest.mark.parametrize("make", [
    lambda opt: ReboundFeedForward(0.45 * U1_MAX),
    lambda opt: TimedReboundFeedForward(0.8 * U1_MAX, 0.16),
    lambda opt: TrimmedFeedForward(opt, 0.05 * U1_MAX, U1_MAX),
    lambda opt: TrimmedFeedForward(opt, -0.3 * U1_MAX, U1_MAX, scale=1.2),
], ids=["C1", "C3", "optimal-trim-up", "optimal-trim-down-scaled"])
def test_a_feedforward_flies_compiled_and_matches_the_scipy_path(optimal, make):
    policy = FeedForwardPolicy(make(optimal))
    runs = {}
    for integrator in ("compiled", "scipy"):
        opts = SimulationOptions(rtol=1e-8, atol=1e-8, store_time_series=False, integrator=integrator,
                                 stop_on_violation=False)
        runs[integrator] = simulate(R1, policy, 1.0, hops=2, options=opts)
    fast, ref = runs["compiled"], runs["scipy"]
    assert fast.inputs["integrator"] == "compiled" and ref.inputs["integrator"] == "scipy"
    for a, b in zip(fast.hops, ref.hops, strict=True):
        assert a.failure == b.failure
        if a.completed:
            assert a.h_r == pytest.approx(b.h_r, rel=1e-9)
            assert a.twr_cyc == pytest.approx(b.twr_cyc, rel=1e-9)
            assert a.info["ledger"].residual == pytest.approx(b.info["ledger"].residual, abs=1e-9)  # [J]


def test_a_feedforward_without_a_profile_is_called_as_it_is():
    """Any other schedule (here a subclass, which may change __call__) keeps the SciPy path and its own values."""

    @dataclasses.dataclass(frozen=True)
    class Doubled(ReboundFeedForward):
        def __call__(self, phase, t):
            u1, u2 = super().__call__(phase, t)
            return 2 * u1, u2

    ff = Doubled(2.0)
    assert playback_profiles(ff) is None
    policy = FeedForwardPolicy(ff)
    assert policy(Phase.REBOUND, 0.1, None) == (4.0, 0.0)
    with pytest.raises(TypeError, match="no piecewise-polynomial profile"):
        policy.playback_schedule(Phase.REBOUND)
    sim = simulate(R1, policy, 1.0, hops=1, options=SimulationOptions(store_time_series=False))
    assert sim.inputs["integrator"] == "scipy"


def _trim_reference(base_pp, tau, delta, U1_max, scale=1.0):
    """What TrimmedFeedForward gives in the rebound for a base PlaybackPolicy-form schedule, at normalised times."""
    out = []
    for t in tau:
        U1 = max(0.0, float(base_pp(min(max(t, 0.0), 1.0))[0]))
        if scale != 1.0:
            U1 = min(U1 * scale, U1_max)
        out.append(min(max(U1 + delta, 0.0), U1_max))
    return np.array(out)


def _played(profile, tau):
    pp = profile[1]
    return np.array([max(0.0, float(pp(min(max(t, 0.0), 1.0))[0])) for t in tau])


@pytest.mark.parametrize("curvature", [0.0, 1e-14, -1e-13, 1e-9])
@pytest.mark.parametrize("delta", [2.0, -3.0, 7.5])
def test_a_nearly_straight_piece_is_clipped_where_it_crosses(curvature, delta):
    """A Hermite-Simpson piece through collinear points has a rounding-noise curvature: its crossings keep their
    digits (the cancellation-free quadratic roots)."""
    from mhrtrajopt.control.playback import trimmed_profile

    c = np.zeros((3, 1, 2))
    c[:, 0, 0] = (curvature, -10.0, 5.0)  # U1 = 5 - 10 tau + curvature tau^2 [N]
    base = PPoly(c, np.array([0.0, 1.0]))
    profile = trimmed_profile((0.3, base), scale=1.0, U1_max=10.0, delta_U1=delta)
    tau = np.linspace(0.0, 1.2, 2401)
    assert np.max(np.abs(_played(profile, tau) - _trim_reference(base, tau, delta, 10.0))) <= 1e-12 * 10.0


def test_a_zero_length_last_piece_keeps_the_value_held_after_the_phase():
    """PPoly evaluates a zero-length last piece at the end of the phase: the trimmed profile keeps it."""
    from mhrtrajopt.control.playback import trimmed_profile

    c = np.zeros((2, 2, 2))
    c[1, 0, 0], c[1, 1, 0] = 6.0, 1.0  # 6 N over the phase, 1 N at its very end (a repeated breakpoint)
    base = PPoly(c, np.array([0.0, 1.0, 1.0]))
    profile = trimmed_profile((0.2, base), scale=1.0, U1_max=10.0, delta_U1=0.5)
    tau = np.array([0.0, 0.5, 0.999, 1.0, 1.5])
    np.testing.assert_array_equal(_played(profile, tau), _trim_reference(base, tau, 0.5, 10.0))
    assert _played(profile, [1.0])[0] == 1.5


def test_a_trim_needs_a_positive_scale_and_range():
    base = ReboundFeedForward(3.0)
    for kwargs in ({"scale": -1.0}, {"scale": 0.0}, {"U1_max": 0.0}, {"scale": float("nan")}):
        with pytest.raises(ValueError, match="TrimmedFeedForward"):
            TrimmedFeedForward(base, 0.5, **{"U1_max": 10.0, **kwargs})
