"""Hop-level touchdown-angle feedback: the law, the first-order hop map, the design and its check."""

import math

import numpy as np
import pytest

from mhrtrajopt.control import (
    CascadeGains,
    ContinuousCascadePD,
    PDGains,
    PlacementGains,
    ReboundFeedForward,
    Shaping,
    ShapingSpec,
    default_spec,
    hop_sensitivities,
    periodic_apex,
    return_map,
    run_closed_loop,
    tune_placement,
)
from mhrtrajopt.control.placement import HopSensitivities
from mhrtrajopt.control.verify import TIGHT_OPTIONS
from mhrtrajopt.model import R1
from mhrtrajopt.sim import Phase
from mhrtrajopt.sim.policy import HybridState

GAINS = CascadeGains(PDGains(4.2916, 0.6414), PDGains(0.262, 0.3159))
LINEAR = ShapingSpec(kind=Shaping.LINEAR, max_tilt=math.radians(10.0))


def _state(x=0.0, vx=0.0, theta=0.0, omega=0.0):
    return HybridState(x=x, y=1.2, theta=theta, r=0.2, vx=vx, vy=-1.0, omega=omega, rdot=0.0,
                       thrust_12=0.0, thrust_34=0.0)


@pytest.mark.parametrize("field,value", [("kx", math.nan), ("kv", math.inf), ("kx", True), ("kv", "1")])
def test_placement_gains_reject_bad_values(field, value):
    kwargs = {"kx": 0.1, "kv": 0.1, field: value}
    with pytest.raises(ValueError, match=f"PlacementGains.{field} = .* must be a finite real number"):
        PlacementGains(**kwargs)


def test_gains_take_numpy_numbers_and_reject_wrong_types():
    assert PlacementGains(np.float32(0.5), np.int64(-2)) == PlacementGains(0.5, -2.0)
    with pytest.raises(TypeError, match="CascadeGains.placement = .* must be PlacementGains or None"):
        CascadeGains(PDGains(1.0, 0.1), PDGains(0.1, 0.1), (0.1, 0.2))
    with pytest.raises(TypeError, match="CascadeGains.attitude = .* must be PDGains"):
        CascadeGains((1.0, 0.1), PDGains(0.1, 0.1))


def test_gains_carry_the_placement_through_scaling_and_files():
    g = GAINS.with_placement(PlacementGains(0.03, -0.15))
    assert g.scaled(0.5).placement == PlacementGains(0.015, -0.075)
    assert g.to_dict()["placement"] == {"kx_rad_per_m": 0.03, "kv_rad_s_per_m": -0.15}
    assert "placement" not in GAINS.to_dict() and GAINS.scaled(2.0).placement is None


def test_the_placement_tilts_the_drop_reference_only():
    """In the drop the command equals the one for a tilt reference kx (x - x_ref) + kv vx (saturated at
    max_tilt); in the rebound and in stance the placement changes nothing."""
    ff = ReboundFeedForward(4.0)
    placed = ContinuousCascadePD(R1, GAINS.with_placement(PlacementGains(0.05, 0.2)), LINEAR, ff, x_ref=0.3)
    state = _state(x=0.4, vx=0.1, theta=0.01, omega=-0.2)
    tilt = 0.05 * 0.1 + 0.2 * 0.1
    referenced = ContinuousCascadePD(R1, GAINS, LINEAR, ff, x_ref=0.3, drop_reference=lambda t: tilt)
    upright = ContinuousCascadePD(R1, GAINS, LINEAR, ff, x_ref=0.3)
    assert placed(Phase.DROP, 0.1, state) == pytest.approx(referenced(Phase.DROP, 0.1, state), abs=1e-12)
    assert placed(Phase.DROP, 0.1, state) != pytest.approx(upright(Phase.DROP, 0.1, state), abs=1e-6)
    for phase in (Phase.STANCE, Phase.REBOUND):
        assert placed(phase, 0.05, state) == upright(phase, 0.05, state)
    far = _state(x=50.0)  # saturates at max_tilt
    capped = ContinuousCascadePD(R1, GAINS, LINEAR, ff, x_ref=0.3, drop_reference=lambda t: math.radians(10.0))
    assert placed(Phase.DROP, 0.1, far) == pytest.approx(capped(Phase.DROP, 0.1, far), abs=1e-12)


def _sensitivities(A, B=None, c=None, d=None, Px=None, Pv=None):
    n = A.shape[0]
    return HopSensitivities(states=("x", "vx", "theta", "omega"), apex=None, A=A,
                            B=np.zeros((n, 3)) if B is None else B, c=np.zeros(n) if c is None else c,
                            d=np.zeros(3) if d is None else d, Px=np.zeros((3, n)) if Px is None else Px,
                            Pv=np.zeros((3, n)) if Pv is None else Pv, fit_residual=np.zeros((2, n)), drop_time=0.45)


def test_the_closed_loop_map_of_a_drag_free_drop():
    """Without drag or drop thrust x(t) = x0 + vx0 t and vx(t) = vx0, so the feedback kx x + kv vx is the
    reference p0 = kx x0 + kv vx0, p1 = kx vx0: M = A + B K with K = [[kx, kv, 0, 0], [0, kx, 0, 0], 0]."""
    rng = np.random.default_rng(3)
    Px = np.zeros((3, 4))
    Px[0, 0], Px[1, 1] = 1.0, 1.0  # d x(t)/d x0 = 1, d x(t)/d vx0 = t
    Pv = np.zeros((3, 4))
    Pv[0, 1] = 1.0  # d vx(t)/d vx0 = 1
    sens = _sensitivities(rng.normal(size=(4, 4)), rng.normal(size=(4, 3)), rng.normal(size=4), rng.normal(size=3),
                          Px, Pv)
    kx, kv = 0.3, -0.7
    M, c = sens.closed_loop(PlacementGains(kx, kv))
    K = np.array([[kx, kv, 0, 0], [0, kx, 0, 0], [0, 0, 0, 0]])
    np.testing.assert_allclose(M, sens.A + sens.B @ K, atol=1e-15)
    np.testing.assert_allclose(c, sens.c + sens.d @ K, atol=1e-15)


def test_the_stationary_covariance_solves_the_lyapunov_equation():
    stable = _sensitivities(0.5 * np.eye(4), c=np.array([0, 0, 1.0, 0]))
    S, var_td = stable.stationary(PlacementGains(0.0, 0.0), np.diag([0, 0, 1.0, 0]))
    assert var_td == pytest.approx(1.0 / (1 - 0.25), rel=1e-12)  # sum of 0.25^k
    assert _sensitivities(1.5 * np.eye(4)).stationary(PlacementGains(0, 0), np.eye(4)) is None


def test_a_map_the_stance_cannot_steer_gets_a_clear_error():
    from mhrtrajopt.control.placement import _optimise

    unsteerable = _sensitivities(np.diag([1.0, 1.8, 0.1, 0.1]))
    with pytest.raises(ValueError, match="no touchdown-angle feedback .* makes the apex map stable: smallest "
                                         "spectral radius 1.8"):
        _optimise(unsteerable, np.eye(4), 0.25, math.radians(2.0))


def test_the_sensitivities_repeat_the_return_map(alpha_r1):
    ff = ReboundFeedForward(alpha_r1 * R1.weight)

    def factory(reference):
        return ContinuousCascadePD(R1, GAINS, LINEAR, ff, drop_reference=reference)

    apex = periodic_apex(R1, lambda: factory(None), 1.0, options=TIGHT_OPTIONS)
    sens = hop_sensitivities(R1, factory, apex, options=TIGHT_OPTIONS)
    rm = return_map(R1, lambda: factory(None), apex, states=sens.states, options=TIGHT_OPTIONS)
    np.testing.assert_allclose(sens.A, rm.jacobian, atol=1e-9)
    # a drop tilt reference steers the next hop: d vx+/d offset is several m/s per rad
    assert abs(sens.B[sens.states.index("vx"), 0]) > 0.5
    # and the touchdown angle follows the reference (the attitude loop settles within the drop): d theta_td/d p0 ~ 1
    assert sens.d[0] == pytest.approx(1.0, abs=0.1)
    # the drop's horizontal motion: x(t) = x0 + vx0 t, vx(t) = vx0 up to the drag (1 % over a 1 m drop)
    ix, iv = sens.states.index("x"), sens.states.index("vx")
    np.testing.assert_allclose(sens.Px[:, ix], [1.0, 0.0, 0.0], atol=1e-6)
    assert sens.Px[1, iv] == pytest.approx(1.0, abs=0.03) and sens.Pv[0, iv] == pytest.approx(1.0, abs=0.01)
    assert np.max(sens.fit_residual[:, [ix, iv]]) < 0.01
    with pytest.raises(ValueError, match="needs \\['vx'\\]"):
        hop_sensitivities(R1, factory, apex, states=("x", "theta"))
    with pytest.raises(ValueError, match="unknown \\['vy'\\]; valid: x, vx, theta, omega"):
        hop_sensitivities(R1, factory, apex, states=("x", "vx", "vy"))


def test_the_design_for_c1_is_stable_in_prediction_and_in_the_simulator(alpha_r1):
    design = tune_placement(R1, GAINS, default_spec(), ReboundFeedForward(alpha_r1 * R1.weight))
    assert design.predicted_radius < 1.0 and design.verified.spectral_radius < 1.0
    # the predicted closed-loop map A + B K is the re-simulated one to first order: every entry within 0.01
    # (central differences of steps 1e-4..1e-3; measured 6e-3 at most)
    M, _ = design.sensitivities.closed_loop(design.gains)
    np.testing.assert_allclose(M, design.verified.jacobian, atol=0.01)
    data = design.to_dict()
    assert data["gains"]["kx_rad_per_m"] == design.gains.kx and data["inputs"]["height_m"] == 1.0


@pytest.mark.slow
def test_the_optimal_schedule_hops_50_times_with_the_placement_feedback(r1_periodic_1m):
    """The optimiser's minimum-energy burst makes the paper's cascade walk away (apex map eigenvalue > 1 in vx);
    with the designed touchdown-angle feedback the digital controller, with sensor noise and the square-root
    shaping, keeps >= 95 % of 50 disturbed hops within the touchdown tolerance and the drift inside the spec's."""
    from mhrtrajopt.ocp.feedforward import OptimalFeedForward

    spec = default_spec()
    optimum = r1_periodic_1m
    ff = OptimalFeedForward(optimum)
    design = tune_placement(R1, GAINS, spec, ff)
    assert design.open_loop_radius > 1.0
    assert design.verified.spectral_radius < 1.0
    placed = run_closed_loop(R1, GAINS.with_placement(design.gains), spec, feedforward=ff, label="placement")
    assert placed.failure is None and placed.touchdown_angles.size == 50
    assert placed.fraction_within >= spec.verification.required_fraction
    assert placed.max_drift < spec.verification.drift_tolerance
    # the attitude corrections cost energy the open-loop optimum does not budget: the apex stays within 10 %
    assert np.mean(placed.apex_heights) == pytest.approx(1.0, rel=0.10)
    paper = run_closed_loop(R1, GAINS, spec, feedforward=ff, label="paper")
    assert paper.fraction_within < placed.fraction_within - 0.2
