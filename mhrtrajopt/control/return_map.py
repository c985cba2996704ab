"""Apex-to-apex return map and its Jacobian by finite differences of the simulator.

The return map takes the state at one apex to the state at the next apex
(:func:`mhrtrajopt.sim.simulate_hop`). Its Jacobian at a periodic hop (a
fixed point) says whether a hop sequence is stable: all eigenvalues inside
the unit circle. The map is taken over the apex components ``x, y, vx,
theta, omega`` (``vy = 0`` at an apex); the motor-lag state at the apex is
held at its value on the periodic hop. ``x`` drops out (eigenvalue 1,
translation invariance) unless the policy holds a position.

Policies with state (sampled controllers) must be fresh for every hop, so
the map takes a factory. The signed square root of the paper's shaping has
an infinite slope at zero error, so the map is not differentiable at the
upright periodic hop: use :class:`~mhrtrajopt.control.controller.ContinuousCascadePD`
with ``Shaping.LINEAR`` for a Jacobian (with the square root the finite
difference is a secant at the step size).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Sequence

import numpy as np

from mhrtrajopt.model.hopper import FLIGHT_STATE
from mhrtrajopt.model.parameters import Robot
from mhrtrajopt.sim.policy import ThrustPolicy
from mhrtrajopt.sim.simulator import ApexState, SimulationOptions, initial_apex, simulate_hop

__all__ = ["ReturnMap", "periodic_apex", "return_map", "DEFAULT_STEPS"]

#: Finite-difference steps per apex component [m, m, m/s, rad, rad/s].
DEFAULT_STEPS = {"x": 1e-4, "y": 1e-4, "vx": 1e-4, "theta": 1e-4, "omega": 1e-3}
_APEX_STATES = ("x", "y", "vx", "theta", "omega")


@dataclass(frozen=True)
class ReturnMap:
    """Jacobian of the apex-to-apex map.

    Attributes
    ----------
    states : tuple of str
        Apex components, in the order of the rows and columns.
    apex : ApexState
        The apex it was taken at.
    next_apex : ApexState
        Where the unperturbed hop arrives.
    jacobian : ndarray (n, n)
        ``d next / d apex`` [-, mixed units].
    eigenvalues : ndarray (n,)
    """

    states: tuple[str, ...]
    apex: ApexState
    next_apex: ApexState
    jacobian: np.ndarray
    eigenvalues: np.ndarray

    @property
    def spectral_radius(self) -> float:
        """Largest eigenvalue magnitude [-]."""
        return float(np.max(np.abs(self.eigenvalues)))

    def spectral_radius_without(self, *names: str) -> float:
        """Largest eigenvalue magnitude of the map restricted to the other components.

        Parameters
        ----------
        *names : str
            Apex components to leave out (rows and columns of the Jacobian).

        Returns
        -------
        float
            [-]
        """
        keep = [i for i, s in enumerate(self.states) if s not in names]
        return float(np.max(np.abs(np.linalg.eigvals(self.jacobian[np.ix_(keep, keep)]))))

    def to_dict(self) -> dict:

        """JSON-ready dictionary (degrees, dB and percent at this edge, SI otherwise)."""
        return {"states": list(self.states), "jacobian": self.jacobian,
                "eigenvalues_real": self.eigenvalues.real, "eigenvalues_imag": self.eigenvalues.imag,
                "spectral_radius": self.spectral_radius, "apex_z": list(self.apex.z)}


def periodic_apex(robot: Robot, policy_factory: Callable[[], ThrustPolicy], height: float, *,
                  options: SimulationOptions | None = None, iterations: int = 2) -> ApexState:
    """Upright apex at ``height`` [m] with the motor-lag state the policy leaves at the next apex.

    Parameters
    ----------
    robot : Robot
        The robot.
    policy_factory : callable
        ``() -> ThrustPolicy``: a fresh policy for each hop simulated.
    height : float
        Apex height [m].
    options : SimulationOptions, optional
        Integrator options.
    iterations : int, optional
        Hops simulated to carry the motor-lag state over (each restarts from the upright apex).

    Returns
    -------
    ApexState

    Raises
    ------
    ValueError
        A hop does not complete under the policy.
    """
    start = initial_apex(robot, height)
    apex = start
    for _ in range(iterations):
        _, nxt = simulate_hop(robot, policy_factory(), apex, options=options)
        if nxt is None:
            raise ValueError(f"the hop from a {height:g} m apex did not complete under this policy")
        apex = ApexState(z=start.z, thrust=nxt.thrust)
    return apex


def _components(apex: ApexState, names: Sequence[str]) -> np.ndarray:
    return np.array([apex.z[FLIGHT_STATE.index(n)] for n in names])


def perturbed(apex: ApexState, name: str, delta: float) -> ApexState:
    """``apex`` with the flight-state component ``name`` moved by ``delta`` (motor-lag state kept)."""
    z = list(apex.z)
    z[FLIGHT_STATE.index(name)] += delta
    return ApexState(z=tuple(z), thrust=apex.thrust)


def return_map(robot: Robot, policy_factory: Callable[[], ThrustPolicy], apex: ApexState, *,
               states: Sequence[str] = _APEX_STATES, steps: dict[str, float] | None = None,
               options: SimulationOptions | None = None) -> ReturnMap:
    """Central-difference Jacobian of the apex-to-apex map at ``apex``.

    Parameters
    ----------
    robot : Robot
    policy_factory : callable
        Returns a fresh policy for each hop.
    apex : ApexState
        The apex to linearise at (e.g. :func:`periodic_apex`).
    states : sequence of str
        Components from ``x, y, vx, theta, omega``.
    steps : dict, optional
        Finite-difference step per component (default :data:`DEFAULT_STEPS`).
    options : SimulationOptions, optional
    """
    states = tuple(states)
    bad = [s for s in states if s not in _APEX_STATES]
    if bad:
        raise ValueError(f"unknown apex component(s) {bad}; valid: {', '.join(_APEX_STATES)}")
    steps = {**DEFAULT_STEPS, **(steps or {})}
    _, nominal = simulate_hop(robot, policy_factory(), apex, options=options)
    if nominal is None:
        raise ValueError("the unperturbed hop did not complete: no return map")
    J = np.empty((len(states), len(states)))
    for j, name in enumerate(states):
        cols = []
        for sign in (1.0, -1.0):
            _, nxt = simulate_hop(robot, policy_factory(), perturbed(apex, name, sign * steps[name]), options=options)
            if nxt is None:
                raise ValueError(f"the hop perturbed in {name} by {sign * steps[name]:g} did not complete")
            cols.append(_components(nxt, states))
        J[:, j] = (cols[0] - cols[1]) / (2.0 * steps[name])
    return ReturnMap(states=states, apex=apex, next_apex=nominal, jacobian=J, eigenvalues=np.linalg.eigvals(J))
