"""The simulator's view of a model: per-phase kernels composed from the model's CasADi Functions.

For each phase of a :class:`~mhrtrajopt.model.protocol.HopModel` a
:class:`PhaseKernel` evaluates, on plain NumPy arrays and with low overhead
(:class:`~mhrtrajopt.model.fast.FastFunction`), what the integrator needs:
the dynamics with the energy rates and the path-check rows, the guard of the
transition that ends the phase and its rate, the reset map, the observation
(the :class:`~mhrtrajopt.sim.policy.HybridState` a policy sees and the
trajectory samples) and the locomotion energy. Nothing here is a second copy
of the model: every number comes from the model's Functions.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

from mhrtrajopt.model.fast import FastFunction
from mhrtrajopt.model.protocol import OBSERVATION, HopModel, PathCheck, PhaseModel, Transition
from mhrtrajopt.sim.policy import _MECHANICAL_FIELDS, HybridState

__all__ = ["PhaseKernel", "model_kernels", "apex_function", "FRICTION_RTOL"]

#: Relative tolerance of the path checks that declare a scale (the friction cone, the foot height of an
#: early flight) [-]: a check counts as broken only when its smallest row is below ``-FRICTION_RTOL scale``.
FRICTION_RTOL = 1e-9

_OBS_NAMES = OBSERVATION.names

#: Observation entries a policy's HybridState carries, in HybridState order (then the two pair thrusts).
_STATE_FIELDS = _MECHANICAL_FIELDS  # x, y, theta, r, vx, vy, omega, rdot


@dataclass(frozen=True)
class _Exit:
    """One transition out of a phase, compiled."""

    transition: Transition
    guard: FastFunction  # (x, F, p, c) -> g
    guard_rate: FastFunction  # (x, F, xdot, p, c) -> dg/dt along xdot (F held)
    reset: FastFunction  # (x, p, c) -> (x_plus, c_plus, loss, impulse)
    impulse: FastFunction | None  # (x, p, c) -> impulse check rows
    needs_forces: bool  # the guard depends on F


@dataclass(frozen=True)
class _Compiled:
    """The CasADi Functions of one phase, built once per model (see :func:`_compiled`)."""

    phase: PhaseModel
    exits: tuple[_Exit, ...]  # the nominal transition first, then the alternatives
    step: FastFunction  # (x, F, p, c) -> (xdot, rates, check rows, check scales)
    observe: FastFunction  # (x, F, p, c) -> obs
    observe_fn: ca.Function
    energy: FastFunction  # (x, p, c) -> LE
    rows: tuple[tuple[int, int], ...]  # per check: (first row, count) in the stacked check rows
    direct: tuple[int, ...] | None  # per HybridState field: the state index (-1: constant 0); None: not direct
    fields: tuple[int | None, ...]  # per HybridState field: the state index, -1 (constant 0) or None (computed)
    command: np.ndarray  # (n_act x 2): F = command @ (U1, U2)
    collective: np.ndarray  # (2 x n_act): (U1, U2) = collective @ F


def _linear(fn: ca.Function, n_in: int, n_out: int) -> np.ndarray:
    """The matrix of a linear map given as a Function of ``n_in`` scalar or one vector input."""
    cols = []
    for j in range(n_in):
        e = np.zeros(n_in)
        e[j] = 1.0
        args = [e] if fn.n_in() == 1 else list(e)
        out = fn(*args)
        out = out if isinstance(out, (list, tuple)) else [out]
        cols.append(np.concatenate([np.asarray(o, dtype=float).ravel() for o in out]))
    M = np.column_stack(cols) if cols else np.zeros((n_out, 0))
    zero_args = [np.zeros(n_in)] if fn.n_in() == 1 else [0.0] * n_in
    out0 = fn(*zero_args)
    out0 = out0 if isinstance(out0, (list, tuple)) else [out0]
    if np.any(np.concatenate([np.asarray(o, dtype=float).ravel() for o in out0]) != 0):
        raise ValueError(f"{fn.name()} must be linear (it is not zero at zero)")
    return M.reshape(n_out, n_in)


def _field_view(obs: ca.SX, x: ca.SX) -> tuple[int | None, ...]:
    """Per HybridState mechanical field: its index in the phase state when the observation entry is a plain
    state entry, -1 when it is 0, None when it is computed.

    ``obs`` is the phase's observation on the symbols ``x`` (and any forces, parameters and constants).
    """
    index = {xj.name(): j for j, xj in enumerate(ca.vertsplit(x))}  # by name, then checked: one is_equal each
    out: list[int | None] = []
    for name in _STATE_FIELDS:
        e = obs[OBSERVATION.index(name)]
        if e.is_zero():
            out.append(-1)
            continue
        j = index.get(e.name()) if e.is_symbolic() else None
        out.append(j if j is not None and ca.is_equal(e, x[j]) else None)
    return tuple(out)


@functools.lru_cache(maxsize=8)
def _compiled(model: HopModel) -> dict[str, _Compiled]:
    act = model.actuators
    n_act = act.size
    n_p = len(model.parameter_names)
    command = _linear(act.command, 2, n_act)
    collective = _linear(act.collective, n_act, 2)
    out = {}
    for name, ph in model.phases.items():
        nx = ph.nx
        x, F, p = ca.SX.sym("x", nx), ca.SX.sym("F", n_act), ca.SX.sym("p", n_p)
        c = ca.SX.sym("c", ph.constants.size)
        checks = [ch for ch in ph.checks if ch.violation is not None]
        rows, g, scales, first = [], [], [], 0
        for ch in checks:
            gi = ch.function(x, F, p, c)
            rows.append((first, gi.numel()))
            first += gi.numel()
            g.append(gi)
            scales.append(ch.scale(x, F, p, c) if ch.scale is not None else ca.SX(0))
        step = ca.Function(f"sim_{name}", [x, F, p, c],
                           [ph.dynamics(x, F, p, c), ph.rates(x, F, p, c),
                            ca.vertcat(*g) if g else ca.SX(0, 1), ca.vertcat(*scales) if scales else ca.SX(0, 1)])
        xdot = ca.SX.sym("xdot", nx)
        exits = []
        for tr in model.transitions_from(name):
            gx = tr.guard(x, F, p, c)
            impulse = None
            if tr.impulse_checks is not None:
                impulse = FastFunction(ca.Function(f"sim_{tr.name}_impulse", [x, p, c], [tr.impulse_checks(x, p, c)]))
            exits.append(_Exit(
                transition=tr, guard=FastFunction(ca.Function(f"sim_{tr.name}_guard", [x, F, p, c], [gx])),
                guard_rate=FastFunction(ca.Function(f"sim_{tr.name}_guard_rate", [x, F, xdot, p, c],
                                                    [ca.jtimes(gx, x, xdot)])),
                reset=FastFunction(ca.Function(f"sim_{tr.name}_reset", [x, p, c], list(tr.reset(x, p, c)))),
                impulse=impulse, needs_forces=bool(ca.depends_on(gx, F)),
            ))
        obs = ph.observe(x, F, p, c)
        fields = _field_view(obs, x)
        observe_fn = ca.Function(f"sim_{name}_observe", [x, F, p, c], [obs])
        out[name] = _Compiled(
            phase=ph, exits=tuple(exits), step=FastFunction(step),
            observe=FastFunction(observe_fn), observe_fn=observe_fn,
            energy=FastFunction(ca.Function(f"sim_{name}_energy", [x, p, c], [ph.energy(x, p, c)])),
            rows=tuple(rows), direct=None if None in fields else fields, fields=fields, command=command,
            collective=collective,
        )
    return out


class PhaseKernel:
    """One phase of a model for the simulator (see the module docstring).

    Parameters
    ----------
    compiled : _Compiled
        The phase's Functions (shared by every robot of the model).
    limit : float
        The largest force of one actuator [N]; commands are clipped to ``[0, limit]``.
    """

    def __init__(self, compiled: _Compiled, limit: float) -> None:
        self._c = compiled
        self.limit = float(limit)
        self.name = compiled.phase.name
        self.nx = compiled.phase.nx
        self.contact = compiled.phase.contact
        self.transitions: tuple[Transition, ...] = tuple(e.transition for e in compiled.exits)
        self._exits = {e.transition.name: e for e in compiled.exits}
        self.policy_phase = compiled.phase.policy_phase
        self._needs_forces = {e.transition.name: e.needs_forces for e in compiled.exits}
        self.checks: tuple[PathCheck, ...] = tuple(ch for ch in compiled.phase.checks if ch.violation is not None)
        self._cmd = [tuple(float(v) for v in row) for row in compiled.command]
        self._col = [tuple(float(v) for v in row) for row in compiled.collective]

    # ---- actuators ---------------------------------------------------------------
    def command(self, U1: float, U2: float) -> list[float]:
        """Actuator forces for ``(U1, U2)`` [N], each clipped to ``[0, limit]`` (plain floats: a hot path).

        Parameters
        ----------
        U1 : float
            Collective thrust [N].
        U2 : float
            Differential thrust [N].

        Returns
        -------
        list of float
            One force per actuator [N].
        """
        fmax = self.limit
        return [min(max(a * U1 + b * U2, 0.0), fmax) for a, b in self._cmd]

    def collective(self, F) -> tuple[float, float]:
        """``(U1, U2)`` [N] of actuator forces (plain floats: a hot path).

        Parameters
        ----------
        F : sequence of float
            The actuator forces [N].

        Returns
        -------
        tuple of float
            ``(U1, U2)`` [N].
        """
        (r1, r2) = self._col
        return sum(a * f for a, f in zip(r1, F)), sum(b * f for b, f in zip(r2, F))

    # ---- state views ------------------------------------------------------------------
    def state(self, x: np.ndarray, F: np.ndarray, p: np.ndarray, c: np.ndarray) -> HybridState:
        """What a policy sees: the observation's mechanical entries and the pair thrusts ``0.5 (U1 +- U2)``.

        Parameters
        ----------
        x : ndarray
            The phase's state (its layout, SI units).
        F : array_like
            The actual actuator forces [N].
        p : ndarray
            The robot's parameter vector (``robot.to_vector()``).
        c : ndarray
            The phase constants (the stance foot position [m]; empty in flight).

        Returns
        -------
        HybridState
        """
        direct = self._c.direct
        if direct is not None:
            mech = [x[j] if j >= 0 else 0.0 for j in direct]
        else:
            obs = self._c.observe(x, F, p, c)[0]
            mech = [obs[OBSERVATION.index(n)] for n in _STATE_FIELDS]
        u1, u2 = self.collective(F)
        return HybridState(*mech, 0.5 * (u1 + u2), 0.5 * (u1 - u2))

    def observe(self, x: np.ndarray, F: np.ndarray, p: np.ndarray, c: np.ndarray) -> dict[str, float]:
        """The observation at one point, by name.

        Parameters
        ----------
        x : ndarray
            The phase's state (its layout, SI units).
        F : array_like
            The actual actuator forces [N].
        p : ndarray
            The robot's parameter vector (``robot.to_vector()``).
        c : ndarray
            The phase constants (the stance foot position [m]; empty in flight).

        Returns
        -------
        dict of str to float
            The model's observation entries (SI units).
        """
        return dict(zip(_OBS_NAMES, self._c.observe(x, F, p, c)[0].tolist()))

    def observe_many(self, X: np.ndarray, F: np.ndarray, p: np.ndarray, c: np.ndarray) -> dict[str, np.ndarray]:
        """The observation at many points (columns), by name.

        Parameters
        ----------
        X : ndarray, shape (nx, K)
            States, one column per point.
        F : ndarray, shape (n_act, K)
            Actual actuator forces [N], one column per point.
        p : ndarray
            The robot's parameter vector (``robot.to_vector()``).
        c : ndarray
            The phase constants (the stance foot position [m]; empty in flight).

        Returns
        -------
        dict of str to ndarray
            Each observation entry at the K points (SI units).
        """
        K = X.shape[1]
        obs = np.asarray(self._c.observe_fn.map(K)(X, F, np.tile(p[:, None], (1, K)),
                                                    np.tile(np.reshape(c, (-1, 1)), (1, K))), dtype=float)
        return OBSERVATION.to_dict(obs.reshape(OBSERVATION.size, K))

    def energy(self, x: np.ndarray, p: np.ndarray, c: np.ndarray) -> float:
        """Locomotion energy [J].

        Parameters
        ----------
        x : ndarray
            The phase's state (its layout, SI units).
        p : ndarray
            The robot's parameter vector (``robot.to_vector()``).
        c : ndarray
            The phase constants (the stance foot position [m]; empty in flight).

        Returns
        -------
        float
            The energy [J].
        """
        return float(self._c.energy(x, p, c)[0][0])

    # ---- dynamics, checks, guards -------------------------------------------------------
    def step(self, x: np.ndarray, F, p: np.ndarray, c: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(xdot, rates, check rows)`` with the actual actuator forces ``F``.

        Parameters
        ----------
        x : ndarray
            The phase's state (its layout, SI units).
        F : array_like
            The actual actuator forces [N].
        p : ndarray
            The robot's parameter vector (``robot.to_vector()``).
        c : ndarray
            The phase constants (the stance foot position [m]; empty in flight).

        Returns
        -------
        xdot : ndarray
            The state derivative.
        rates : ndarray
            The energy rates [W] (the model's ``RATES``).
        checks : tuple of ndarray
            ``(rows, scales)`` of the path checks (for :meth:`margin`).
        """
        xdot, rates, rows, scales = self._c.step(x, F, p, c)
        return xdot, rates, (rows, scales)

    def margin(self, checks, i: int, weight: float) -> float:
        """Smallest row of check ``i`` plus its tolerance (negative: the check is broken).

        Parameters
        ----------
        checks : tuple of ndarray
            ``(rows, scales)`` from :meth:`step`.
        i : int
            The check's index in ``checks`` of this kernel.
        weight : float
            The robot's weight [N] (unused: the scales come from the model).

        Returns
        -------
        float
            The margin [N or m].
        """
        rows, scales = checks
        a, n = self._c.rows[i]
        value = float(np.min(rows[a:a + n]))
        if self.checks[i].scale is not None:
            value += FRICTION_RTOL * float(scales[i])
        return value

    def sample_margins(self, traj: Any, i: int, p: np.ndarray, c: np.ndarray, weight: float) -> np.ndarray:
        """Margins of check ``i`` at the samples of a trajectory of this phase.

        Parameters
        ----------
        traj : PhaseTrajectory
            Samples of this phase (their states and ``U1``, ``U2`` [N]).
        i : int
            The check's index.
        p : ndarray
            The robot's parameter vector (``robot.to_vector()``).
        c : ndarray
            The phase constants (the stance foot position [m]; empty in flight).
        weight : float
            The robot's weight [N].

        Returns
        -------
        ndarray
            One margin per sample [N or m].
        """
        names = self._c.phase.state.names
        X = np.vstack([np.asarray(getattr(traj, n), dtype=float) for n in names])
        U1, U2 = np.asarray(traj.U1, dtype=float), np.asarray(traj.U2, dtype=float)
        F = np.vstack([a * U1 + b * U2 for a, b in self._cmd])
        # every sample at once: the step Function mapped over the columns (the same arithmetic per sample
        # as step() and margin(), so the same margins)
        _, _, rows, scales = self._c.step.function.map(traj.t.size).call([X, F, p, c])
        a, n = self._c.rows[i]
        out = np.asarray(rows)[a:a + n].min(axis=0)
        if self.checks[i].scale is not None:
            out = out + FRICTION_RTOL * np.asarray(scales)[i]
        return out

    def guard_needs_forces(self, transition: str) -> bool:
        """Whether the guard of ``transition`` depends on the actual actuator forces (a ground force, say).

        Parameters
        ----------
        transition : str
            The transition's name (``"touchdown"``, ``"liftoff"``, ``"apex"``, ...).

        Returns
        -------
        bool
        """
        return self._needs_forces[transition]

    def guard(self, transition: str, x: np.ndarray, F, p: np.ndarray, c: np.ndarray) -> float:
        """The guard of ``transition`` (it fires falling through 0).

        Parameters
        ----------
        transition : str
            The transition's name (``"touchdown"``, ``"liftoff"``, ``"apex"``, ...).
        x : ndarray
            The phase's state (its layout, SI units).
        F : array_like
            The actual actuator forces [N].
        p : ndarray
            The robot's parameter vector (``robot.to_vector()``).
        c : ndarray
            The phase constants (the stance foot position [m]; empty in flight).

        Returns
        -------
        float
            The guard's value [its model units].
        """
        return float(self._exits[transition].guard(x, F, p, c)[0][0])

    def guard_rate(self, transition: str, x: np.ndarray, F, xdot: np.ndarray, p: np.ndarray, c: np.ndarray) -> float:
        """Time derivative of the guard of ``transition`` along ``xdot`` (the forces held).

        Parameters
        ----------
        transition : str
            The transition's name (``"touchdown"``, ``"liftoff"``, ``"apex"``, ...).
        x : ndarray
            The phase's state (its layout, SI units).
        F : array_like
            The actual actuator forces [N].
        xdot : ndarray
            The state derivative.
        p : ndarray
            The robot's parameter vector (``robot.to_vector()``).
        c : ndarray
            The phase constants (the stance foot position [m]; empty in flight).

        Returns
        -------
        float
            The rate [guard units per s].
        """
        return float(self._exits[transition].guard_rate(x, F, xdot, p, c)[0][0])

    def reset(self, transition: str, x: np.ndarray, p: np.ndarray,
              c: np.ndarray) -> tuple[np.ndarray, np.ndarray, float, np.ndarray]:
        """``(x_plus, c_plus, energy_loss, impulse)`` of ``transition``.

        Parameters
        ----------
        transition : str
            The transition's name (``"touchdown"``, ``"liftoff"``, ``"apex"``, ...).
        x : ndarray
            The state before the transition.
        p : ndarray
            The robot's parameter vector (``robot.to_vector()``).
        c : ndarray
            The phase constants (the stance foot position [m]; empty in flight).

        Returns
        -------
        x_plus : ndarray
            The state after it (the target phase's layout).
        c_plus : ndarray
            The target phase's constants.
        energy_loss : float
            Energy lost in the impact [J].
        impulse : ndarray
            The ground impulse [N s].
        """
        x_plus, c_plus, loss, impulse = self._exits[transition].reset(x, p, c)
        return x_plus, c_plus, float(loss[0]), impulse

    def impulse_violated(self, transition: str, x: np.ndarray, p: np.ndarray, c: np.ndarray, momentum: float) -> bool:
        """Whether an impulse check of ``transition`` fails beyond ``FRICTION_RTOL max(|P|, momentum)``.

        Parameters
        ----------
        transition : str
            The transition's name (``"touchdown"``, ``"liftoff"``, ``"apex"``, ...).
        x : ndarray
            The state before the transition.
        p : ndarray
            The robot's parameter vector (``robot.to_vector()``).
        c : ndarray
            The phase constants (the stance foot position [m]; empty in flight).
        momentum : float
            The momentum scale of the tolerance [N s] (``m_T |v-|``).

        Returns
        -------
        bool
        """
        ex = self._exits[transition]
        if ex.impulse is None:
            return False
        rows = ex.impulse(x, p, c)[0]
        _, _, _, impulse = self.reset(transition, x, p, c)
        scale = max(float(np.hypot(*impulse[:2])), momentum)
        return bool(np.min(rows) < -FRICTION_RTOL * scale)


def model_kernels(model: HopModel, robot: Any) -> dict[str, PhaseKernel]:
    """The simulator's kernels of every phase of ``model`` for ``robot`` (its actuator limit and parameters).

    Parameters
    ----------
    model : HopModel
        The model.
    robot : Robot or SlipRobot
        The robot (its actuator limit [N]).

    Returns
    -------
    dict of str to PhaseKernel
        By phase name.
    """
    return dict(_kernels(model, float(model.actuators.limit(robot))))


@functools.lru_cache(maxsize=64)
def _kernels(model: HopModel, limit: float) -> tuple[tuple[str, PhaseKernel], ...]:
    """The kernels of ``model`` for an actuator limit [N] (read-only after construction, so shared)."""
    return tuple((name, PhaseKernel(c, limit)) for name, c in _compiled(model).items())


@functools.lru_cache(maxsize=8)
def apex_function(model: HopModel) -> FastFunction:
    """``model.apex_state`` on NumPy buffers (the same Function, without the DM conversions).

    Parameters
    ----------
    model : HopModel
        The model.

    Returns
    -------
    FastFunction
        ``(drop_height [m], theta0 [rad], vx0 [m/s], omega0 [rad/s], p) -> (z,)``.
    """
    return FastFunction(model.apex_state)
