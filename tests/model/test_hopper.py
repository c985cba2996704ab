"""The CasADi model against the paper's printed equations and the model contract."""

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st
from numpy.testing import assert_allclose

from mhrtrajopt.model import R1, R2, hopper_model
from mhrtrajopt.model.hopper import BAND_FORCE_REL

MODEL = hopper_model()


def _np(x):
    return np.asarray(x, dtype=float).ravel()


def paper_terms(robot, q, qd, U1, U2, F):
    """The paper's printed M, Cg and tau (eq. 1, c10 = 1, K_bl and b_lb off the hard stop).

    Written here from the paper, independently of the package, as the reference.
    """
    mB, mL, mT = robot.m_body, robot.m_leg, robot.m_total
    L1, L2, L3 = robot.L1, robot.L2, robot.L3
    x, y, r, th = q
    xd, yd, rd, thd = qd
    Fx, Fy = F
    c1 = mB * mL * (L1**2 - 2 * L1 * L3 - 2 * L1 * r + L3**2 + 2 * L3 * r + r**2)
    c2 = mT * (robot.k_spring * (robot.r_prestretch + r)) + mB * mL * thd**2 * (L1 - L3 - r)
    c3 = -mB * (Fx * np.sin(th) - Fy * np.cos(th)) / mT
    c4 = 1.0 * (L2 * mT + mB * (L1 - L3 - r)) / mT
    c5 = Fy * np.sin(th) + Fx * np.cos(th)
    M = np.diag([mT, mT, mB * mL / mT, c1 / mT + robot.I_body + robot.I_leg])
    Cg = np.array([0.0, robot.g * mT, c2 / mT, mB * mL * thd * rd * (2 * L3 - 2 * L1 + 2 * r) / mT])
    tau = np.array([-U1 * np.sin(th), U1 * np.cos(th), -U1 * mL / mT, -U2 * robot.d_motor])
    tau += np.array([Fx, Fy, c3, c4 * c5])
    return M, Cg, tau


def drag_and_damping(robot, qd, stance):
    speed = np.hypot(qd[0], qd[1])
    out = np.array([-robot.k_drag * speed * qd[0], -robot.k_drag * speed * qd[1], 0.0, 0.0])
    if stance:
        out[2] -= robot.b_stance * qd[2]
    return out


def band_clip(robot, q, qd):
    """What the tension-only band adds to the paper's linear band law in the r row [N]: the push it cannot
    give, ``max(0, u) - u`` with ``u = K_s (r_sp + r) + b_s r'`` (model contract, section 2), and the size
    of the model's smoothing of that clip, ``eps^2 / (4 |u|)`` (``eps / 2`` at ``u = 0``)."""
    u = robot.k_spring * (robot.r_prestretch + q[2]) + robot.b_stance * qd[2]
    eps = BAND_FORCE_REL * robot.weight
    return max(0.0, u) - u, eps**2 / (4 * max(abs(u), eps / 2))


@pytest.mark.parametrize("robot", [R1, R2], ids=["R1", "R2"])
def test_stance_dynamics_equal_the_paper_equations(robot):
    rng = np.random.default_rng(1)
    p = robot.to_vector()
    for _ in range(50):
        q = np.array([rng.normal(), rng.uniform(0.1, 0.4), rng.uniform(0, 0.25), rng.uniform(-0.6, 0.6)])
        qd = rng.normal(size=4) * [1, 3, 3, 2]
        U1, U2 = rng.uniform(0, 10), rng.uniform(-3, 3)
        qdd, grf = (_np(v) for v in MODEL.stance(q, qd, [U1, U2], p))
        M, Cg, tau = paper_terms(robot, q, qd, U1, U2, grf)
        residual = M @ qdd + Cg - tau - drag_and_damping(robot, qd, stance=True)
        clip, smoothing = band_clip(robot, q, qd)
        residual[2] += clip  # the band cannot push
        assert_allclose(residual, 0.0, atol=1e-9 + smoothing)
        # and the foot really is held: its acceleration vanishes (finite difference along the motion)
        # (central difference, error O(h^2) ~ 1e-8)
        h = 1e-5
        _, v0 = MODEL.foot(q - h * qd, qd - h * qdd, p)
        _, v1 = MODEL.foot(q + h * qd, qd + h * qdd, p)
        assert_allclose((_np(v1) - _np(v0)) / (2 * h), 0.0, atol=1e-6)


@pytest.mark.parametrize("robot", [R1, R2], ids=["R1", "R2"])
def test_flight_dynamics_equal_the_paper_equations_on_the_stop(robot):
    rng = np.random.default_rng(2)
    p = robot.to_vector()
    for _ in range(50):
        z = np.array([rng.normal(), rng.uniform(0.3, 3), rng.uniform(-0.6, 0.6), *rng.normal(size=3) * [2, 5, 2]])
        U1, U2 = rng.uniform(0, 10), rng.uniform(-3, 3)
        zdot = _np(MODEL.flight(z, [U1, U2], p))
        q = np.array([z[0], z[1], 0.0, z[2]])
        qd = np.array([z[3], z[4], 0.0, z[5]])
        qdd = np.array([zdot[3], zdot[4], 0.0, zdot[5]])
        M, Cg, tau = paper_terms(robot, q, qd, U1, U2, (0.0, 0.0))
        residual = M @ qdd + Cg - tau - drag_and_damping(robot, qd, stance=False)
        # rows x, y, theta hold; the r row is taken by the hard stop
        assert_allclose(residual[[0, 1, 3]], 0.0, atol=1e-9)


def test_touchdown_map_conformance():
    # model contract section 7: R1, theta = 0.1 rad, foot on the ground, r = 0
    p = R1.to_vector()
    th = 0.1
    q = np.array([0.0, R1.l_f0 * np.cos(th), 0.0, th])
    qd_plus, impulse, loss = MODEL.touchdown(q, [0.5, -5.0, 0.0, 1.0], p)
    assert_allclose(_np(qd_plus), [0.406137, -4.21965, 5.024938, 0.063425], atol=1e-6)
    assert_allclose(_np(impulse), [-0.065422, 0.543904], atol=1e-6)
    assert_allclose(float(loss), 1.377576, atol=1e-6)


def test_locomotion_energy_is_zero_at_rest_on_the_ground():
    p = R1.to_vector()
    q = np.array([0.3, R1.l_f0, 0.0, 0.0])
    assert abs(float(MODEL.locomotion_energy(q, np.zeros(4), p))) < 1e-12


def test_rotor_power_follows_momentum_theory():
    from mhrtrajopt.model.hopper import THRUST_EPS

    p = R1.to_vector()
    pair = np.array([3.0, 1.0])
    scale = R1.rotor_fm * np.sqrt(2 * R1.rho_air * R1.rotor_area)
    momentum = 2 * sum((f / 2) ** 1.5 for f in pair) / scale
    # exactly the documented smoothed form T (T^2 + eps^2)^(1/4) per rotor ...
    smoothed = 2 * sum((f / 2) * ((f / 2) ** 2 + THRUST_EPS**2) ** 0.25 for f in pair) / scale
    assert_allclose(float(MODEL.rotor_power(pair, p)), smoothed, rtol=1e-12)
    # ... which is momentum theory to (eps / T)^2 / 4 = 1e-6 at the smallest rotor thrust here (0.5 N)
    assert_allclose(float(MODEL.rotor_power(pair, p)), momentum, rtol=1.1e-6)
    # and twice differentiable at zero thrust (finite Hessian)
    import casadi as ca

    x = ca.SX.sym("x", 2)
    H = ca.Function("H", [x], [ca.hessian(MODEL.rotor_power(x, p), x)[0]])
    assert np.all(np.isfinite(np.asarray(H([0.0, 0.0]))))


angles = st.floats(-0.5, 0.5)
speeds = st.floats(-3.0, 3.0)


@settings(max_examples=60, deadline=None)
@given(th=angles, vx=speeds, vy=st.floats(-10.0, -0.1), om=speeds)
def test_after_touchdown_the_foot_is_at_rest_and_no_energy_is_gained(th, vx, vy, om):
    p = R1.to_vector()
    q = np.array([0.0, R1.l_f0 * np.cos(th), 0.0, th])
    qd = np.array([vx, vy, 0.0, om])
    qd_plus, impulse, loss = MODEL.touchdown(q, qd, p)
    _, foot_v = MODEL.foot(q, qd_plus, p)
    assert_allclose(_np(foot_v), 0.0, atol=1e-12)
    assert float(loss) >= -1e-12
    assert_allclose(float(loss), float(MODEL.kinetic_energy(q, qd, p) - MODEL.kinetic_energy(q, qd_plus, p)),
                    rtol=1e-12, atol=1e-12)


@settings(max_examples=60, deadline=None)
@given(th=angles, vx=speeds, vy=speeds, rd=st.floats(-8.0, 8.0), om=speeds)
def test_liftoff_map_never_adds_energy_and_keeps_cm_velocity(th, vx, vy, rd, om):
    p = R2.to_vector()
    q = np.array([0.0, 0.25, 0.0, th])
    qd = np.array([vx, vy, rd, om])
    qd_plus, loss = MODEL.liftoff(q, qd, p)
    qd_plus = _np(qd_plus)
    assert float(loss) >= 0.0
    assert_allclose(qd_plus[[0, 1, 3]], qd[[0, 1, 3]], rtol=0, atol=0)
    assert qd_plus[2] == 0.0
    assert_allclose(float(loss), 0.5 * R2.reduced_mass * rd**2, rtol=1e-12, atol=1e-13)


@settings(max_examples=40, deadline=None)
@given(v=st.floats(0.1, 15.0))
def test_vertical_touchdown_and_liftoff_lose_leg_mass_fraction(v):
    for robot in (R1, R2):
        p = robot.to_vector()
        frac = robot.m_leg / robot.m_total
        q = np.array([0.0, robot.l_f0, 0.0, 0.0])
        qd = np.array([0.0, -v, 0.0, 0.0])
        _, _, loss = MODEL.touchdown(q, qd, p)
        ke = 0.5 * robot.m_total * v**2
        assert_allclose(float(loss), frac * ke, rtol=1e-10)
        # liftoff from a vertical stance with the foot at rest: body moves up at speed v
        s = np.array([0.0, 0.0, -v, 0.0])
        q_lo, qd_lo = MODEL.stance_to_full(s, 0.0, p)
        _, loss_lo = MODEL.liftoff(q_lo, qd_lo, p)
        ke_lo = float(MODEL.kinetic_energy(q_lo, qd_lo, p))
        assert_allclose(ke_lo, 0.5 * robot.m_body * v**2, rtol=1e-10)  # the leg is still at rest
        assert_allclose(float(loss_lo), frac * ke_lo, rtol=1e-10)


def test_stance_reduced_agrees_with_the_full_coordinate_stance():
    p = R1.to_vector()
    rng = np.random.default_rng(3)
    for _ in range(20):
        s = np.array([rng.uniform(0, 0.2), rng.uniform(-0.4, 0.4), rng.normal() * 3, rng.normal()])
        xf = rng.normal()
        u = rng.uniform(0, 5, size=2)
        sdot, grf = MODEL.stance_reduced(s, xf, u, p)
        q, qd = MODEL.stance_to_full(s, xf, p)
        qdd, grf_full = MODEL.stance(q, qd, u, p)
        assert_allclose(_np(sdot)[2:], _np(qdd)[2:], rtol=1e-12, atol=1e-12)
        assert_allclose(_np(grf), _np(grf_full), rtol=1e-12, atol=1e-12)
        foot, foot_v = MODEL.foot(q, qd, p)
        assert_allclose(_np(foot), [xf, 0.0], atol=1e-12)
        assert_allclose(_np(foot_v), 0.0, atol=1e-12)


def test_energy_rate_equals_power_balance_in_stance():
    """d(LE)/dt = thrust power - drag power - damping power (the ground does no work)."""
    p = R1.to_vector()
    rng = np.random.default_rng(4)
    for _ in range(20):
        q = np.array([0.0, 0.2, rng.uniform(0, 0.2), rng.uniform(-0.3, 0.3)])
        # a velocity with the foot at rest
        s = np.array([q[2], q[3], rng.normal() * 3, rng.normal()])
        q, qd = (_np(v) for v in MODEL.stance_to_full(s, 0.0, p))
        u = rng.uniform(0, 6, size=2)
        qdd, _ = MODEL.stance(q, qd, u, p)
        h = 1e-7
        le0 = float(MODEL.locomotion_energy(q - h * qd, qd - h * _np(qdd), p))
        le1 = float(MODEL.locomotion_energy(q + h * qd, qd + h * _np(qdd), p))
        rate = (le1 - le0) / (2 * h)
        power = float(MODEL.thrust_power(q, qd, u, p) - MODEL.drag_power(q, qd, p) - MODEL.damping_power(q, qd, p))
        assert_allclose(rate, power, rtol=1e-5, atol=1e-5)
