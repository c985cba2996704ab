"""Phase dynamics for the optimiser, composed from the model's CasADi Functions.

Flight phases (drop, rebound) have state ``[x, y, theta, vx, vy, omega]``
and stance ``[r, theta, rdot, omega]`` (foot at the origin: the dynamics are
translation invariant, the foot position enters only the linkage). With the
motor lag the actual pair thrusts ``(F12, F34)`` are two more states and
the controls are the pair commands; with ideal motors the controls are the
actual pair thrusts.

Every phase Function returns ``(xdot, integrands, path)`` where the
integrands are ``[U1, rotor power, thrust power, drag power, damping power]``
and ``path`` is the foot height (flight) or the ground force (stance).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import casadi as ca
import numpy as np

from mhrtrajopt.model.hopper import N_PARAMETERS, hopper_model
from mhrtrajopt.model.parameters import PARAMETER_NAMES

__all__ = ["PhaseFunctions", "phase_functions", "INTEGRANDS", "N_MECH", "trajectory_states"]

#: Names of the integrand rows.
INTEGRANDS = ("U1", "rotor_power", "thrust_power", "drag_power", "damping_power")
#: Mechanical state size per phase kind.
N_MECH = {"flight": 6, "stance": 4}

_TAU = PARAMETER_NAMES.index("tau_motor")


@dataclass(frozen=True)
class PhaseFunctions:
    """``flight`` and ``stance``: ``(x, u, p) -> (xdot, integrands, path)``; ``nx`` per kind, ``nu = 2``."""

    flight: ca.Function
    stance: ca.Function
    lag: bool

    def nx(self, kind: str) -> int:
        return N_MECH[kind] + (2 if self.lag else 0)


@functools.cache
def phase_functions(lag: bool) -> PhaseFunctions:
    """Build (once per process) the phase Functions for a motor model."""
    m = hopper_model()
    p = ca.SX.sym("p", N_PARAMETERS)
    u = ca.SX.sym("u", 2)

    def thrust(F):
        return ca.vertcat(F[0] + F[1], F[0] - F[1])

    # flight
    x = ca.SX.sym("x", 6 + (2 if lag else 0))
    z = x[:6]
    F = x[6:8] if lag else u
    q, qd = m.flight_to_full(z, p)
    U = thrust(F)
    zdot = m.flight(z, U, p)
    xdot = ca.vertcat(zdot, (u - F) / p[_TAU]) if lag else zdot
    integrands = ca.vertcat(U[0], m.rotor_power(F, p), m.thrust_power(q, qd, U, p), m.drag_power(q, qd, p), 0)
    foot, _ = m.foot(q, qd, p)
    flight = ca.Function("ocp_flight", [x, u, p], [xdot, integrands, foot[1]], ["x", "u", "p"],
                         ["xdot", "integrands", "foot_height"])

    # stance (foot at x = 0)
    x = ca.SX.sym("x", 4 + (2 if lag else 0))
    s = x[:4]
    F = x[4:6] if lag else u
    U = thrust(F)
    sdot, grf = m.stance_reduced(s, 0, U, p)
    q, qd = m.stance_to_full(s, 0, p)
    xdot = ca.vertcat(sdot, (u - F) / p[_TAU]) if lag else sdot
    integrands = ca.vertcat(U[0], m.rotor_power(F, p), m.thrust_power(q, qd, U, p), m.drag_power(q, qd, p),
                            m.damping_power(qd, p))
    stance = ca.Function("ocp_stance", [x, u, p], [xdot, integrands, grf], ["x", "u", "p"],
                         ["xdot", "integrands", "grf"])
    return PhaseFunctions(flight=flight, stance=stance, lag=lag)


def trajectory_states(traj, kind: str, lag: bool) -> np.ndarray:
    """A simulated phase's samples as the optimiser's state matrix (rows: mechanical states, then ``F12, F34``
    when the motor lag is a state).

    Parameters
    ----------
    traj : PhaseTrajectory
    kind : {"flight", "stance"}
    lag : bool
    """
    if kind == "flight":
        rows = [traj.x, traj.y, traj.theta, traj.vx, traj.vy, traj.omega]
    else:
        rows = [traj.r, traj.theta, traj.rdot, traj.omega]
    if lag:
        rows += [0.5 * (traj.U1 + traj.U2), 0.5 * (traj.U1 - traj.U2)]
    return np.vstack(rows)
