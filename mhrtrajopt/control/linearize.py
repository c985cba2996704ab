"""Linear models of the hopper from the model's CasADi Functions.

Every Jacobian here is taken by ``casadi.jacobian`` of the model's own
Functions (:func:`mhrtrajopt.model.hopper_model`): nothing is derived by hand.

* :func:`linearize_flight` gives the planar lateral flight dynamics (states
  ``x, theta, vx, omega``; input the differential thrust ``U2``) about upright
  flight at a collective thrust ``U1`` and a vertical speed ``vy`` (the drag
  ``-k_d |v| v`` depends on it), as a python-control ``StateSpace``, with an
  optional first-order motor-lag state on ``U2``.
* :func:`flight_jacobians` and :func:`linearize_samples` give the full
  Jacobians ``(A, B)`` of a phase at arbitrary samples ``(state, control)``;
  :func:`linearize_hop` applies them to every phase of a simulated hop (or to
  any trajectory given as per-phase samples), for time-varying designs.

About upright flight the lateral and vertical motions decouple, and in the
rigid flight model the pitch is a pure double integrator driven by
``-U2 d_motor / I_0`` (the whole-robot centre of mass carries no gravity
torque); ``vx`` feels ``-U1 theta / m_T`` and the linearised drag.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import Sequence

import casadi as ca
import control
import numpy as np

from mhrtrajopt.model.hopper import FLIGHT_STATE, STANCE_STATE, hopper_model
from mhrtrajopt.model.parameters import Robot
from mhrtrajopt.sim.policy import Phase

__all__ = [
    "LATERAL_STATES",
    "flight_jacobians",
    "stance_jacobians",
    "linearize_flight",
    "PhaseLinearization",
    "linearize_samples",
    "linearize_hop",
]

#: Lateral flight states (a subset of the model's flight state, same order as there).
LATERAL_STATES = ("x", "theta", "vx", "omega")
_LATERAL_INDEX = [FLIGHT_STATE.index(name) for name in LATERAL_STATES]


@functools.cache
def _jacobian_functions() -> tuple[ca.Function, ca.Function]:
    """``(z, u, p) -> (A, B)`` for flight and ``(s, foot_x, u, p) -> (A, B)`` for stance."""
    m = hopper_model()
    n_p = m.flight.size1_in(2)
    p = ca.SX.sym("p", n_p)
    u = ca.SX.sym("u", 2)
    z = ca.SX.sym("z", 6)
    zdot = m.flight(z, u, p)
    flight = ca.Function("flight_jacobians", [z, u, p], [ca.jacobian(zdot, z), ca.jacobian(zdot, u)],
                         ["z", "u", "p"], ["A", "B"])
    s = ca.SX.sym("s", 4)
    xf = ca.SX.sym("foot_x")
    sdot, _ = m.stance_reduced(s, xf, u, p)
    stance = ca.Function("stance_jacobians", [s, xf, u, p], [ca.jacobian(sdot, s), ca.jacobian(sdot, u)],
                         ["s", "foot_x", "u", "p"], ["A", "B"])
    return flight, stance


def _as_vector(value: Sequence[float], n: int, name: str) -> np.ndarray:
    arr = np.asarray(value, dtype=float).ravel()
    if arr.size != n or not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be {n} finite numbers, got {value!r}")
    return arr


def flight_jacobians(robot: Robot, z: Sequence[float], u: Sequence[float]) -> tuple[np.ndarray, np.ndarray]:
    """Jacobians of the rigid flight dynamics at one point.

    Parameters
    ----------
    robot : Robot
        Robot parameters.
    z : sequence of 6 floats
        Flight state ``[x, y, theta, vx, vy, omega]`` [m, m, rad, m/s, m/s, rad/s].
    u : sequence of 2 floats
        Actual thrust ``[U1, U2]`` [N].

    Returns
    -------
    A : ndarray (6, 6)
        ``d zdot / d z`` [1/s and mixed SI units].
    B : ndarray (6, 2)
        ``d zdot / d u`` [SI].
    """
    fun, _ = _jacobian_functions()
    A, B = fun(_as_vector(z, 6, "z"), _as_vector(u, 2, "u"), robot.to_vector())
    return np.asarray(A, dtype=float), np.asarray(B, dtype=float)


def stance_jacobians(robot: Robot, s: Sequence[float], foot_x: float,
                     u: Sequence[float]) -> tuple[np.ndarray, np.ndarray]:
    """Jacobians of the reduced stance dynamics at one point.

    Parameters
    ----------
    robot : Robot
        Robot parameters.
    s : sequence of 4 floats
        Stance state ``[r, theta, rdot, omega]`` [m, rad, m/s, rad/s].
    foot_x : float
        Foot position [m] (the dynamics do not depend on it).
    u : sequence of 2 floats
        Actual thrust ``[U1, U2]`` [N].

    Returns
    -------
    A : ndarray (4, 4)
    B : ndarray (4, 2)
    """
    _, fun = _jacobian_functions()
    A, B = fun(_as_vector(s, 4, "s"), float(foot_x), _as_vector(u, 2, "u"), robot.to_vector())
    return np.asarray(A, dtype=float), np.asarray(B, dtype=float)


def linearize_flight(robot: Robot, U1: float, *, vy: float = 0.0, motor_lag: bool = True) -> control.StateSpace:
    """Planar lateral flight dynamics about upright flight, as a ``StateSpace``.

    Parameters
    ----------
    robot : Robot
        Robot parameters.
    U1 : float
        Collective thrust at the operating point [N], in ``[0, 2 F_pair_max]``.
    vy : float
        Vertical speed at the operating point [m/s]; it sets the linearised
        drag on ``vx`` (``-k_d |vy| / m_T``).
    motor_lag : bool
        Add the first-order motor lag ``tau_motor`` as a state ``U2_actual``
        driven by the commanded ``U2`` (ignored when the robot has
        ``tau_motor = 0``).

    Returns
    -------
    control.StateSpace
        States ``x, theta, vx, omega`` [+ ``U2_actual``]; input the commanded
        differential thrust ``U2`` [N]; outputs the four lateral states.
    """
    if not (isinstance(U1, (int, float)) and math.isfinite(U1) and 0.0 <= U1 <= 2 * robot.thrust_max_per_pair):
        raise ValueError(f"U1 = {U1!r} N is not allowed: it must lie in [0, {2 * robot.thrust_max_per_pair:g}] N "
                         "(0 to both motor pairs at full thrust)")
    if not (isinstance(vy, (int, float)) and math.isfinite(vy)):
        raise ValueError(f"vy = {vy!r} m/s is not allowed: it must be a finite number")
    z0 = np.array([0.0, robot.l_f0 + 1.0, 0.0, 0.0, float(vy), 0.0])
    A6, B6 = flight_jacobians(robot, z0, [U1, 0.0])
    idx = _LATERAL_INDEX
    A = A6[np.ix_(idx, idx)]
    B = B6[idx, 1:2]
    states = list(LATERAL_STATES)
    if motor_lag and robot.tau_motor > 0.0:
        tau = robot.tau_motor
        A = np.block([[A, B], [np.zeros((1, 4)), np.array([[-1.0 / tau]])]])
        B = np.vstack([np.zeros((4, 1)), [[1.0 / tau]]])
        states.append("U2_actual")
    C = np.eye(len(states))[:4]
    return control.ss(A, B, C, np.zeros((4, 1)), states=states, inputs=["U2"], outputs=list(LATERAL_STATES),
                      name="lateral_flight")


@dataclass(frozen=True)
class PhaseLinearization:
    """Time-varying Jacobians of one phase along a trajectory.

    Attributes
    ----------
    phase : Phase
        The phase.
    t : ndarray (N,)
        Sample times [s].
    A : ndarray (N, n, n)
        State Jacobians at the samples.
    B : ndarray (N, n, 2)
        Input Jacobians (inputs ``U1, U2``) at the samples.
    states : tuple of str
        State names (flight: ``x, y, theta, vx, vy, omega``; stance: ``r, theta, rdot, omega``).
    """

    phase: Phase
    t: np.ndarray
    A: np.ndarray
    B: np.ndarray
    states: tuple[str, ...]

    def transition_matrices(self) -> np.ndarray:
        """Zero-order-hold state transition ``exp(A_k (t_{k+1} - t_k))`` per interval, shape ``(N-1, n, n)``."""
        from scipy.linalg import expm

        dt = np.diff(self.t)
        return np.array([expm(a * h) for a, h in zip(self.A[:-1], dt)])


def linearize_samples(robot: Robot, phase: Phase | str, t: Sequence[float], states: np.ndarray,
                      controls: np.ndarray, *, foot_x: float = 0.0) -> PhaseLinearization:
    """Jacobians of one phase at a sequence of samples ``(state, control)``.

    Parameters
    ----------
    robot : Robot
        Robot parameters.
    phase : Phase or str
        ``drop`` / ``rebound`` (flight state, 6 columns) or ``stance``
        (reduced stance state ``r, theta, rdot, omega``, 4 columns).
    t : sequence of float
        Sample times [s], one per row.
    states : array (N, 6) or (N, 4)
        States at the samples [SI].
    controls : array (N, 2)
        Actual thrust ``U1, U2`` at the samples [N].
    foot_x : float
        Foot position in stance [m].

    Returns
    -------
    PhaseLinearization
    """
    phase = Phase.parse(phase)
    t = np.asarray(t, dtype=float).ravel()
    states = np.atleast_2d(np.asarray(states, dtype=float))
    controls = np.atleast_2d(np.asarray(controls, dtype=float))
    n = 4 if phase is Phase.STANCE else 6
    if states.shape != (t.size, n):
        raise ValueError(f"states for phase {phase.value!r} must have shape ({t.size}, {n}), got {states.shape}")
    if controls.shape != (t.size, 2):
        raise ValueError(f"controls must have shape ({t.size}, 2) (U1, U2 per sample), got {controls.shape}")
    flight, stance = _jacobian_functions()
    p = robot.to_vector()
    if phase is Phase.STANCE:
        A, B = stance.map(t.size)(states.T, foot_x, controls.T, p)
        names = STANCE_STATE
    else:
        A, B = flight.map(t.size)(states.T, controls.T, p)
        names = FLIGHT_STATE
    A = np.asarray(A, dtype=float).reshape(n, t.size, n).transpose(1, 0, 2)
    B = np.asarray(B, dtype=float).reshape(n, t.size, 2).transpose(1, 0, 2)
    return PhaseLinearization(phase=phase, t=t, A=A, B=B, states=tuple(names))


def linearize_hop(robot: Robot, hop) -> list[PhaseLinearization]:
    """Time-varying Jacobians along every phase of a simulated hop.

    Parameters
    ----------
    robot : Robot
        The robot the hop was simulated with.
    hop : HopResult
        A hop with stored time series (``SimulationOptions.store_time_series``);
        the actual (lagged) thrust of each sample is the control.

    Returns
    -------
    list of PhaseLinearization
        One per phase, in order.
    """
    out = []
    for traj in hop.phases:
        phase = Phase.parse(traj.phase)
        u = np.column_stack([traj.U1, traj.U2])
        if phase is Phase.STANCE:
            s = np.column_stack([traj.r, traj.theta, traj.rdot, traj.omega])
            out.append(linearize_samples(robot, phase, traj.t, s, u, foot_x=float(traj.foot_x)))
        else:
            z = np.column_stack([traj.x, traj.y, traj.theta, traj.vx, traj.vy, traj.omega])
            out.append(linearize_samples(robot, phase, traj.t, z, u))
    return out
