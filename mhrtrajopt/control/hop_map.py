"""The hop-level return map of the real loop: every mode, the apex loop's states included.

The position cascade acts in the rebound only and the touchdown-angle
feedback in the drop, so a continuous-time loop transfer does not say how a
horizontal error dies out over hops. This map does: apex to apex, the
controller as it flies (the continuous law on the true state with the
flown shaping and the designed placement gains) and the apex-height loop
(:class:`~mhrtrajopt.control.apex.ApexLoopDesign`) choosing each hop's
knob from the apex, linearised by central differences of the simulator
over

``x, vx, theta, omega`` (horizontal and tilt), ``y`` (apex height) and the
apex loop's ``bias`` and ``prediction`` (its hop-level memory).

Its spectral radius ``rho`` is the per-hop contraction of the slowest mode;
``hops_to_settle = ceil(ln(0.02) / ln(rho))`` hops shrink that mode to 2 %.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from mhrtrajopt.control.apex import ApexLoopDesign, RegulatorState
from mhrtrajopt.control.controller import CascadeGains, ContinuousCascadePD
from mhrtrajopt.control.feedforward import SIM_OPTIONS, _carried
from mhrtrajopt.control.spec import ControlSpec
from mhrtrajopt.model.hopper import FLIGHT_STATE
from mhrtrajopt.model.parameters import Robot
from mhrtrajopt.sim.simulator import ApexState, SimulationOptions, simulate_hop

__all__ = ["HopMap", "hop_map", "hops_to_settle", "HOP_MAP_STATES"]

#: States of the hop-level map, in this order: the robot's own apex states in the hop map; the apex regulator's two states follow them.
_BODY_STATES = ("x", "vx", "theta", "omega", "y")
HOP_MAP_STATES = _BODY_STATES + ("bias", "prediction")
_STEPS = {"x": 1e-4, "vx": 1e-4, "theta": 1e-4, "omega": 1e-3, "y": 1e-4, "bias": 1e-4, "prediction": 1e-4}


def hops_to_settle(radius: float, fraction: float = 0.02) -> float:
    """Hops for a mode of per-hop contraction ``radius`` to shrink to ``fraction`` [-] (inf if ``radius >= 1``).

    Parameters
    ----------
    radius : float
        The mode's per-hop contraction (spectral radius) [-].
    fraction : float, optional
        The fraction of the initial error left [-].

    Returns
    -------
    float
        ``ceil(log(fraction) / log(radius))`` hops; 1 when ``radius <= 0``, inf when ``radius >= 1``.
    """
    if not radius < 1.0:
        return math.inf
    if radius <= 0.0:
        return 1.0
    return float(math.ceil(math.log(fraction) / math.log(radius)))


@dataclass(frozen=True)
class HopMap:
    """The linearised apex-to-apex map of the real closed loop.

    Attributes
    ----------
    label : str
    states : tuple of str
    jacobian : ndarray
    eigenvalues : ndarray
    height : float
        Commanded apex it was taken at [m].
    """

    label: str
    states: tuple[str, ...]
    jacobian: np.ndarray
    eigenvalues: np.ndarray
    height: float
    inputs: dict = field(default_factory=dict)

    @property
    def spectral_radius(self) -> float:
        """Largest eigenvalue magnitude [-]."""
        return float(np.max(np.abs(self.eigenvalues)))

    @property
    def hops_to_settle(self) -> float:
        """Hops for the slowest mode to shrink to 2 % [-]."""
        return hops_to_settle(self.spectral_radius)

    def to_dict(self) -> dict:
        """JSON-ready dictionary."""
        return {"label": self.label, "states": list(self.states), "height_m": self.height,
                "jacobian": self.jacobian, "eigenvalues_real": self.eigenvalues.real,
                "eigenvalues_imag": self.eigenvalues.imag, "spectral_radius": self.spectral_radius,
                "hops_to_settle": self.hops_to_settle, "inputs": self.inputs}


def hop_map(robot: Robot, gains: CascadeGains, spec: ControlSpec, apex_loop: ApexLoopDesign, *,
            height: float | None = None, label: str = "", options: SimulationOptions | None = None) -> HopMap:
    """Central-difference Jacobian of the real loop's apex-to-apex map (see the module docstring).

    Parameters
    ----------
    robot : Robot
    gains : CascadeGains
        The flown gains (the apex loop's touchdown-angle feedback for the
        command replaces their placement, if it has one).
    spec : ControlSpec
        Its shaping is flown.
    apex_loop : ApexLoopDesign
        The apex-height loop (a disabled loop keeps the nominal knob: its
        states then do not move).
    height : float, optional
        Commanded apex [m] (default the spec's drop height).
    label : str
    options : SimulationOptions, optional
    """
    opts = options or SIM_OPTIONS
    r = float(height if height is not None else spec.verification.drop_height)
    pt = apex_loop.point(r)
    _, periodic = _carried(robot, _policy(robot, gains, spec, apex_loop, pt.nominal, r), r, opts)
    if periodic is None:
        raise ValueError(f"the {label or 'controlled'} hop from {r:g} m does not complete: no hop map")
    iy = FLIGHT_STATE.index("y")
    l_f0 = robot.l_f0

    def step(z: np.ndarray) -> np.ndarray:
        apex = list(periodic.z)
        named = dict(zip(HOP_MAP_STATES, z))
        for name in _BODY_STATES:
            apex[FLIGHT_STATE.index(name)] = named[name]
        measured = apex[iy] - l_f0 * math.cos(apex[FLIGHT_STATE.index("theta")])
        u, state = apex_loop.step(RegulatorState(bias=named["bias"], prediction=named["prediction"]), measured, r)
        hop, nxt = simulate_hop(robot, _policy(robot, gains, spec, apex_loop, u, r),
                                ApexState(z=tuple(apex), thrust=periodic.thrust), options=opts)
        if nxt is None:
            raise ValueError(f"a perturbed hop of the {label or 'controlled'} loop did not complete ({hop.failure})")
        pred = state.prediction if state.prediction is not None else named["prediction"]
        return np.array([nxt.z[FLIGHT_STATE.index(n)] for n in _BODY_STATES] + [state.bias, pred])

    z0 = np.array([periodic.z[FLIGHT_STATE.index(n)] for n in _BODY_STATES] + [0.0, r])
    n = len(HOP_MAP_STATES)
    J = np.empty((n, n))
    for j, name in enumerate(HOP_MAP_STATES):
        h = _STEPS[name]
        dz = np.zeros(n)
        dz[j] = h
        J[:, j] = (step(z0 + dz) - step(z0 - dz)) / (2 * h)
    states = HOP_MAP_STATES
    if not (apex_loop.enabled and apex_loop.bias_gain > 0.0):  # no bias estimate: its two states do not exist
        nb = len(_BODY_STATES)
        J, states = J[:nb, :nb], _BODY_STATES
    return HopMap(label=label, states=states, jacobian=J, eigenvalues=np.linalg.eigvals(J), height=r,
                  inputs={"shaping": spec.shaping.kind.value, "gains": gains.to_dict(),
                          "apex_loop": {"enabled": apex_loop.enabled, "pole": apex_loop.pole,
                                        "bias_gain": apex_loop.bias_gain, "knob": apex_loop.knob.name},
                          "model": "continuous law on the true state, flown shaping, central differences"})


def _policy(robot: Robot, gains: CascadeGains, spec: ControlSpec, apex_loop: ApexLoopDesign, u: float, r: float):
    placement = apex_loop.placement(r)
    flown = gains.with_placement(placement) if placement is not None else gains
    return ContinuousCascadePD(robot, flown, spec.shaping, apex_loop.feedforward(u, r))
