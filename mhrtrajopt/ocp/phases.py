"""Phase dynamics for the optimiser, composed from the model's CasADi Functions.

Each phase of the model (:class:`~mhrtrajopt.model.protocol.PhaseModel`) becomes one
Function ``(x, u, p, c) -> (xdot, rates, path)`` on the optimiser's phase state:
the model's mechanical state, followed, with the motor lag, by the actual
actuator forces (the controls are then the commands; with ideal motors the
controls are the actual forces). ``rates`` are the model's
:data:`~mhrtrajopt.model.protocol.RATES`; ``path`` stacks the rows of the
phase's path checks the optimiser imposes (each ``>= 0``), labelled in
:attr:`OCPPhase.path_labels`.

Stance dynamics are translation invariant, so the optimiser evaluates them
with the foot at whatever ``c`` the touchdown link gives; only observations
(user constraints, plots) depend on it.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import casadi as ca
import numpy as np

from mhrtrajopt.model.layout import Layout, Variable
from mhrtrajopt.model.protocol import HopModel, PhaseModel

__all__ = ["OCPPhase", "OCPModel", "ocp_model", "trajectory_states", "actuator_forces"]


@dataclass(frozen=True)
class OCPPhase:
    """One phase as the optimiser sees it.

    Attributes
    ----------
    model : PhaseModel
        The model's phase.
    state : Layout
        The optimiser's phase state (mechanical state, then the actual actuator forces with the lag).
    controls : Layout
        The controls (actuator commands with the lag, actual forces without).
    function : casadi.Function
        ``(x, u, p, c) -> (xdot, rates, path)``.
    observe : casadi.Function
        ``(x, u, p, c) -> (obs)``: the model's observation on the optimiser's state.
    path_labels : tuple of str
        Label of each ``path`` row.
    command : casadi.Function
        The model's actuator command ``(U1, U2) -> (F)``.
    """

    model: PhaseModel
    state: Layout
    controls: Layout
    function: ca.Function
    observe: ca.Function
    path_labels: tuple[str, ...]
    command: ca.Function

    @property
    def name(self) -> str:
        """Phase name."""
        return self.model.name

    @property
    def nx(self) -> int:
        """Size of the optimiser's phase state."""
        return self.state.size

    @property
    def nu(self) -> int:
        """Number of controls."""
        return self.controls.size


@dataclass(frozen=True)
class OCPModel:
    """The optimiser's view of a model for one motor model."""

    model: HopModel
    lag: bool
    phases: dict[str, OCPPhase]
    tau_index: int | None

    def phase(self, name: str) -> OCPPhase:
        """The phase named ``name``.

        Parameters
        ----------
        name : str
            A phase name of the model.

        Returns
        -------
        OCPPhase
        """
        return self.phases[name]

    def forces(self, phase: str, X: np.ndarray, U: np.ndarray) -> np.ndarray:
        """The actual actuator forces at the points of a phase (rows of ``X`` with the lag, else ``U``).

        Parameters
        ----------
        phase : str
            The phase name (not used: every phase has the same actuators).
        X : numpy.ndarray
            The phase states at the points, one column each.
        U : numpy.ndarray
            The controls at the points, one column each.

        Returns
        -------
        numpy.ndarray
            One row per actuator [N].
        """
        n = self.model.actuators.size
        return X[-n:] if self.lag else U


def _lag_layout(actuators: Layout) -> Layout:
    return Layout(tuple(Variable(v.name, v.unit, v.lower, v.upper, f"actual {v.description}") for v in actuators))


def _command_layout(actuators: Layout) -> Layout:
    return Layout(tuple(Variable(f"{v.name}_cmd", v.unit, v.lower, v.upper, f"commanded {v.description}")
                        for v in actuators))


def _ocp_phase(model: HopModel, ph: PhaseModel, lag: bool, tau_index: int | None) -> OCPPhase:
    act = model.actuators
    n_p = model.phases["drop"].dynamics.size1_in(2)
    p = ca.SX.sym("p", n_p)
    c = ca.SX.sym("c", ph.constants.size)
    nm = ph.nx
    x = ca.SX.sym("x", nm + (act.size if lag else 0))
    u = ca.SX.sym("u", act.size)
    mech = x[:nm]
    F = x[nm:] if lag else u
    xdot = ph.dynamics(mech, F, p, c)
    if lag:
        xdot = ca.vertcat(xdot, (u - F) / p[tau_index])
    rows, labels = [], []
    for check in ph.checks:
        if check.optimise:
            rows.append(check.function(mech, F, p, c))
            labels.extend(check.rows)
    path = ca.vertcat(*rows) if rows else ca.SX(0, 1)
    # the dynamics, the energy rates and each path check evaluate the model's own Functions (a contact phase's
    # ground force in each of them): common subexpression elimination computes each shared term once per point
    # (the planar stance's Hessian had twice the instructions without it)
    outputs = ca.cse([xdot, ph.rates(mech, F, p, c), path])
    fn = ca.Function(f"ocp_{ph.name}", [x, u, p, c], outputs, ["x", "u", "p", "c"], ["xdot", "rates", "path"])
    obs = ca.Function(f"ocp_{ph.name}_observe", [x, u, p, c], [ph.observe(mech, F, p, c)],
                      ["x", "u", "p", "c"], ["obs"])
    state = ph.state + _lag_layout(act.layout) if lag else ph.state
    controls = _command_layout(act.layout) if lag else act.layout
    return OCPPhase(model=ph, state=state, controls=controls, function=fn, observe=obs, path_labels=tuple(labels),
                    command=act.command)


@functools.lru_cache(maxsize=8)
def ocp_model(model: HopModel, lag: bool) -> OCPModel:
    """The optimiser's phases of ``model`` for a motor model (built once per process and model).

    Parameters
    ----------
    model : HopModel
        The model.
    lag : bool
        Whether the actual actuator forces are states behind the first-order motor lag.

    Returns
    -------
    OCPModel
    """
    tau_index = model.parameter_names.index("tau_motor") if lag else None
    phases = {name: _ocp_phase(model, ph, lag, tau_index) for name, ph in model.phases.items()}
    return OCPModel(model=model, lag=lag, phases=phases, tau_index=tau_index)


def trajectory_states(traj, phase: OCPPhase, lag: bool) -> np.ndarray:
    """A simulated phase's samples as the optimiser's state matrix (rows in ``phase.state`` order).

    The mechanical state is read from the trajectory's observation entries of the same
    names; with the lag the actual actuator forces follow (from ``U1, U2`` through the
    model's actuator command).

    Parameters
    ----------
    traj : PhaseTrajectory
        A simulated (or optimised) phase.
    phase : OCPPhase
        The optimiser's phase.
    lag : bool
        Whether the actual forces are states.
    """
    rows = [np.asarray(getattr(traj, name), dtype=float) for name in phase.model.state.names]
    if lag:
        rows += list(actuator_forces(phase, traj.U1, traj.U2))
    return np.vstack(rows)


def actuator_forces(phase: OCPPhase, U1: np.ndarray, U2: np.ndarray) -> np.ndarray:
    """Actuator forces (one row each) that give the collective and differential thrusts ``U1, U2`` [N].

    Parameters
    ----------
    phase : OCPPhase
        The optimiser's phase (its actuator command map).
    U1 : numpy.ndarray
        Collective thrust at each point [N].
    U2 : numpy.ndarray
        Differential thrust at each point [N].

    Returns
    -------
    numpy.ndarray
        One row per actuator, one column per point [N].
    """
    U1 = np.atleast_1d(np.asarray(U1, dtype=float))
    U2 = np.atleast_1d(np.asarray(U2, dtype=float))
    out = phase.command.map(U1.size)(U1[None, :], U2[None, :])
    return np.asarray(out, dtype=float).reshape(-1, U1.size)
