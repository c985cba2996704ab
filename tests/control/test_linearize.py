"""Linearisation: CasADi Jacobians against finite differences of the model's own Functions."""

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from mhrtrajopt.control import (
    flight_jacobians,
    linearize_flight,
    linearize_hop,
    linearize_samples,
    stance_jacobians,
)
from mhrtrajopt.model import R1, R2, hopper_model
from mhrtrajopt.sim import ConstantReboundThrust, SimulationOptions, simulate


def _fd(fun, x0, h=1e-6):
    """Central differences of a vector function [columns per input component]."""
    x0 = np.asarray(x0, dtype=float)
    cols = []
    for i in range(x0.size):
        e = np.zeros_like(x0)
        e[i] = h
        cols.append((fun(x0 + e) - fun(x0 - e)) / (2 * h))
    return np.column_stack(cols)


def _flight(robot, z, u):
    return np.asarray(hopper_model().flight(z, u, robot.to_vector()), dtype=float).ravel()


@pytest.mark.parametrize("robot", [R1, R2])
@pytest.mark.parametrize("z, u", [
    ([0.1, 1.2, 0.05, 0.3, -2.0, 0.4], [3.0, 0.2]),
    ([0.0, 0.8, -0.2, -1.0, 4.0, -2.0], [5.0, -1.0]),
])
def test_flight_jacobians_match_finite_differences(robot, z, u):
    A, B = flight_jacobians(robot, z, u)
    A_fd = _fd(lambda zz: _flight(robot, zz, u), z)
    B_fd = _fd(lambda uu: _flight(robot, z, uu), u)
    # central differences with h = 1e-6 are accurate to ~1e-8 for these smooth dynamics
    assert_allclose(A, A_fd, rtol=1e-6, atol=1e-7)
    assert_allclose(B, B_fd, rtol=1e-6, atol=1e-7)


@pytest.mark.parametrize("U1, vy", [(0.0, 0.0), (4.1, 0.0), (4.1, 3.0), (2.0, -4.0)])
def test_lateral_model_matches_finite_differences_of_the_flight_dynamics(U1, vy):
    sys = linearize_flight(R1, U1, vy=vy, motor_lag=False)
    z0 = np.array([0.0, R1.l_f0 + 1.0, 0.0, 0.0, vy, 0.0])
    idx = [0, 2, 3, 5]  # x, theta, vx, omega in the flight state

    def lateral(xl):
        z = z0.copy()
        z[idx] = xl
        return _flight(R1, z, [U1, 0.0])[idx]

    assert_allclose(sys.A, _fd(lateral, z0[idx]), rtol=1e-6, atol=1e-7)
    B_fd = _fd(lambda u2: _flight(R1, z0, [U1, u2[0]])[idx], [0.0])
    assert_allclose(sys.B, B_fd, rtol=1e-6, atol=1e-7)


def test_lateral_model_has_the_contract_structure():
    # model contract: theta'' = -U2 d_motor / I_0 (no gravity torque about the CM),
    # vx' = -U1 sin(theta)/m_T - k_d |v| vx / m_T  ->  -U1/m_T per rad and -k_d |vy| / m_T per m/s
    U1, vy = 4.0, 2.5
    sys = linearize_flight(R1, U1, vy=vy)
    A, B = sys.A, sys.B
    assert sys.state_labels == ["x", "theta", "vx", "omega", "U2_actual"]
    assert_allclose(A[3, 4], -R1.d_motor / R1.I_0, rtol=1e-9)
    assert_allclose(A[2, 1], -U1 / R1.m_total, rtol=1e-9)
    assert_allclose(A[2, 2], -R1.k_drag * abs(vy) / R1.m_total, rtol=1e-6)
    assert_allclose(A[4, 4], -1.0 / R1.tau_motor)
    assert_allclose(B[4, 0], 1.0 / R1.tau_motor)
    assert A[3, 1] == 0.0  # pitch is a pure double integrator in flight
    ideal = linearize_flight(R1.replace(tau_motor=0.0), U1)
    assert ideal.nstates == 4


def test_linearize_flight_rejects_bad_thrust():
    with pytest.raises(ValueError, match="U1 = 20.0 N is not allowed"):
        linearize_flight(R1, 20.0)
    with pytest.raises(ValueError, match="vy"):
        linearize_flight(R1, 1.0, vy=math.nan)


def test_stance_and_time_varying_jacobians_along_a_simulated_hop():
    res = simulate(R1, ConstantReboundThrust(0.6, R1.weight), 1.0, theta0=0.03,
                   options=SimulationOptions(output_dt=5e-3, min_samples=11))
    hop = res.hops[0]
    lins = linearize_hop(R1, hop)
    assert [lin.phase.value for lin in lins] == ["drop", "stance", "rebound"]
    for lin, traj in zip(lins, hop.phases):
        n = 4 if lin.phase.value == "stance" else 6
        assert lin.A.shape == (traj.t.size, n, n) and lin.B.shape == (traj.t.size, n, 2)
    # the stance Jacobian at a mid-stance sample against finite differences of stance_reduced
    st = hop.phase("stance")
    k = st.t.size // 2
    s = np.array([st.r[k], st.theta[k], st.rdot[k], st.omega[k]])
    u = np.array([st.U1[k], st.U2[k]])
    m, p = hopper_model(), R1.to_vector()
    f = lambda ss: np.asarray(m.stance_reduced(ss, st.foot_x, u, p)[0], dtype=float).ravel()  # noqa: E731
    A, B = stance_jacobians(R1, s, st.foot_x, u)
    assert_allclose(lins[1].A[k], A, rtol=1e-12)
    assert_allclose(A, _fd(f, s), rtol=1e-5, atol=1e-5)
    # the transition matrices of a phase are exp(A dt): identity plus first order for short steps
    phi = lins[0].transition_matrices()
    dt = np.diff(lins[0].t)
    assert_allclose(phi[0], np.eye(6) + lins[0].A[0] * dt[0], atol=5 * dt[0] ** 2 * np.abs(lins[0].A[0]).max() ** 2 + 1e-12)


def test_linearize_samples_checks_shapes():
    with pytest.raises(ValueError, match=r"states for phase 'stance' must have shape \(2, 4\)"):
        linearize_samples(R1, "stance", [0.0, 1.0], np.zeros((2, 6)), np.zeros((2, 2)))
    with pytest.raises(ValueError, match="unknown phase 'flight'"):
        linearize_samples(R1, "flight", [0.0], np.zeros((1, 6)), np.zeros((1, 2)))
