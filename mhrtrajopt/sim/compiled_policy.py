"""The thrust policies the compiled integrator can evaluate in C, translated from the policy objects.

:func:`phase_policy` turns a policy, in one phase, into a :class:`PhasePolicy`
(:mod:`mhrtrajopt.sim.compiled` builds the C problem from it): the paper's
strategies C0-C3 (a constant command, or two commands switched by a state or
a phase-time threshold, taken from the policy's own commands), and a
played-back schedule (a policy with ``playback_schedule(phase) -> (duration,
PPoly)``, as the verification's :class:`~mhrtrajopt.ocp.verify.PlaybackPolicy`),
which C evaluates as ``scipy.interpolate.PPoly.__call__`` does, and a
sampled policy (a digital controller) that declares the command it holds
between samples (``held_command()``, see :func:`holds_command`): C integrates
each sample interval with that command as a constant, which the simulator
sets at every sample. Any other policy gives None (the SciPy path runs).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from mhrtrajopt.sim.kernels import _STATE_FIELDS, PhaseKernel
from mhrtrajopt.sim.policy import ConstantReboundThrust, HybridState, NoThrust, Phase
from mhrtrajopt.sim.strategies import ReboundSpeedThrust, TimedReboundThrust

__all__ = ["PhasePolicy", "phase_policy", "holds_command"]


@dataclass(frozen=True)
class PhasePolicy:
    """A policy in one phase as C evaluates it (actuator forces [N]).

    Parameters
    ----------
    kind : {"constant", "state_ge", "time_lt", "playback", "held"}
        ``"constant"``: always ``on``; ``"held"``: a sampled policy's held command, constant over each
        sample interval (C integrates it as ``"constant"``; the simulator sets the command at every
        sample, see :meth:`~mhrtrajopt.sim.compiled.CompiledPhase.hold`); ``"state_ge"``: ``on`` while
        ``state[field] >= threshold``, else ``off``;
        ``"time_lt"``: ``on`` while the phase time is ``< threshold`` [s], else ``off``; ``"playback"``: a
        played-back schedule (``(U1, U2) = schedule(clip(t / duration, 0, 1))``, ``U1`` floored at 0, then
        the kernel's clipped command map ``matrix`` and ``limit``).
    on, off : tuple of float
        The two commands [N] (empty for ``"playback"``).
    field : str, optional
        The state field of ``"state_ge"``.
    threshold : float
        The threshold of ``"state_ge"`` [field units] or ``"time_lt"`` [s].
    switches : tuple of (str, str or None, float)
        The policy's switching functions as ``(kind, field, threshold)`` with ``kind`` ``"state"``
        (``state[field] - threshold``) or ``"time"`` (``threshold - t``).
    duration : float
        ``"playback"``: the phase's duration [s] (the normalisation of the time).
    matrix : tuple of tuple of float
        ``"playback"``: the command map, one ``(a, b)`` per actuator (``F = a U1 + b U2``).
    limit : float
        ``"playback"``: the largest force of one actuator [N].
    schedule : scipy.interpolate.PPoly, optional
        ``"playback"``: the piecewise polynomial of ``(U1, U2)`` [N] in normalised time (not compared).
    """

    kind: str
    on: tuple[float, ...]
    off: tuple[float, ...]
    field: str | None = None
    threshold: float = 0.0
    switches: tuple[tuple[str, str | None, float], ...] = ()
    duration: float = 0.0
    matrix: tuple[tuple[float, float], ...] = ()
    limit: float = 0.0
    schedule: Any = dataclasses.field(default=None, compare=False, repr=False)

    def commands(self, t: np.ndarray, states: dict[str, np.ndarray]) -> np.ndarray:
        """The actuator forces at phase times ``t`` [s].

        Parameters
        ----------
        t : ndarray, shape (K,)
            Phase times [s] (since the policy's phase began).
        states : dict of str to ndarray
            ``states[field]``: the samples of the policy's state field (``"state_ge"`` only).

        Returns
        -------
        ndarray, shape (n_act, K)
            The actuator forces [N], as the policy and the kernel's command map give them.
        """
        if self.kind == "playback":
            return self._playback(np.asarray(t, dtype=float))
        if self.kind == "held":
            raise ValueError("a held command is the sampled policy's, not the PhasePolicy's: ask the policy")
        on, off = np.asarray(self.on)[:, None], np.asarray(self.off)[:, None]
        if self.kind == "constant":
            return np.repeat(on, t.size, axis=1)
        cond = states[self.field] >= self.threshold if self.kind == "state_ge" else t < self.threshold
        return np.where(cond[None, :], on, off)

    def _playback(self, t: np.ndarray) -> np.ndarray:
        """The played-back commands, elementwise the Python policy's arithmetic (and PhaseKernel.command)."""
        if self.duration > 0:
            tau = t / self.duration
            tau = np.where(0.0 > tau, 0.0, tau)  # max(tau, 0.0)
            tau = np.where(1.0 < tau, 1.0, tau)  # min(tau, 1.0)
        else:
            tau = np.ones_like(t)
        u = np.asarray(self.schedule(tau), dtype=float).reshape(t.size, 2)
        U1 = np.where(u[:, 0] > 0.0, u[:, 0], 0.0)  # max(0.0, u1)
        out = np.empty((len(self.matrix), t.size))
        for i, (a, b) in enumerate(self.matrix):
            v = a * U1 + b * u[:, 1]
            v = np.where(0.0 > v, 0.0, v)
            out[i] = np.where(self.limit < v, self.limit, v)
        return out


def _state(**values: float) -> HybridState:
    base = dict.fromkeys(HybridState._fields, 0.0)
    base.update(values)
    return HybridState(**base)


def phase_policy(policy: Any, phase: Phase, kernel: PhaseKernel) -> PhasePolicy | None:
    """``policy`` in ``phase`` as a :class:`PhasePolicy`, or None when C cannot evaluate it (the SciPy path runs).

    Only the exact classes of the paper's strategies qualify (a subclass may change ``__call__``), a
    played-back schedule (``playback_schedule``, see :func:`_playback_policy`) and a sampled policy that
    declares its held command (:func:`holds_command`; a ``"held"`` PhasePolicy, its command set by the
    simulator at every sample); the commands are the policy's own, clipped by ``kernel``.

    Parameters
    ----------
    policy : ThrustPolicy
        The simulation's policy.
    phase : Phase
        The hop phase the policy sees.
    kernel : PhaseKernel
        The model phase (its command map and actuator limit [N]).

    Returns
    -------
    PhasePolicy or None
    """
    if getattr(policy, "sample_period", None) is not None:
        if not holds_command(policy):
            return None
        zeros = tuple(0.0 for _ in range(len(kernel._cmd)))
        return PhasePolicy("held", zeros, zeros)
    if _playback_owner(type(policy)) is not None:
        return _playback_policy(policy, phase, kernel)
    kind = type(policy)
    if kind not in (NoThrust, ConstantReboundThrust, ReboundSpeedThrust, TimedReboundThrust):
        return None

    def cmd(t: float = 0.0, **state: float) -> tuple[float, ...]:
        U1, U2 = policy(phase, t, _state(**state))
        if not (math.isfinite(U1) and math.isfinite(U2)):
            return ()
        return tuple(kernel.command(U1, U2))

    declared = list(policy.switching_functions(phase)) if hasattr(policy, "switching_functions") else []
    spec: PhasePolicy | None
    if phase is not Phase.REBOUND or kind is NoThrust:
        spec = PhasePolicy("constant", cmd(), cmd())
    elif kind is TimedReboundThrust:
        on_time = policy.on_time
        switches = (("time", None, on_time),) if 0.0 < on_time < math.inf else ()
        # on before on_time (>= 0), off from it on (never, for an infinite on_time)
        spec = PhasePolicy("time_lt", cmd(-1.0), cmd(on_time if math.isfinite(on_time) else -1.0),
                           threshold=on_time, switches=switches)
    else:
        threshold = 0.0 if kind is ConstantReboundThrust else policy.threshold
        switches = (("state", "vy", threshold),) if kind is ReboundSpeedThrust and threshold > 0.0 else ()
        spec = PhasePolicy("state_ge", cmd(vy=threshold + 1.0), cmd(vy=threshold - 1.0), field="vy",
                           threshold=threshold, switches=switches)
    if not spec.on or not spec.off or len(spec.switches) != len(declared):
        return None
    fields = [f for f in (spec.field, *(field for _, field, _ in spec.switches)) if f is not None]
    direct = kernel._c.direct
    if fields and (direct is None or any(direct[_STATE_FIELDS.index(f)] < 0 for f in fields)):
        return None
    return spec


def holds_command(policy: Any) -> bool:
    """Whether ``policy`` is a sampled policy whose ``__call__`` is declared to return its held command.

    The declaration: the class that defines the policy's ``__call__`` also defines ``held_command()``
    (``-> (U1, U2)`` [N], the command held since the last sample), so ``__call__`` returns it whatever
    ``t`` and ``state`` (the contract of :mod:`mhrtrajopt.sim.policy`, made explicit by the author of
    ``__call__``). A subclass that overrides ``__call__`` without redefining ``held_command`` is not
    trusted, nor is a sampled policy without ``held_command`` (the SciPy path runs, calling ``__call__``
    at every step). The compiled path integrates each sample interval with the command ``__call__`` gives
    right after the sample (as the SciPy path's first right-hand side does) and checks the declaration
    where it can: at the end of every sample interval and phase ``__call__`` must still give that command,
    else :class:`~mhrtrajopt.sim.simulator.PolicyError`.

    Parameters
    ----------
    policy : object
        A thrust policy.

    Returns
    -------
    bool
    """
    cls = type(policy)
    if getattr(policy, "sample_period", None) is None or not callable(getattr(policy, "sample", None)):
        return False
    owner = next((c for c in cls.__mro__ if "held_command" in vars(c)), None)
    return owner is not None and vars(owner).get("__call__") is not None and cls.__call__ is vars(owner)["__call__"]


def _playback_owner(cls: type) -> type | None:
    """The class that defines both ``playback_schedule`` and the ``__call__`` of ``cls`` (None: not a playback).

    A subclass that overrides ``__call__`` without redefining ``playback_schedule`` is not trusted to play the
    schedule back in the documented form, so it runs on the SciPy path.
    """
    owner = next((c for c in cls.__mro__ if "playback_schedule" in vars(c)), None)
    if owner is None or vars(owner).get("__call__") is None or cls.__call__ is not vars(owner)["__call__"]:
        return None
    return owner


def _playback_policy(policy: Any, phase: Phase, kernel: PhaseKernel) -> PhasePolicy | None:
    """A played-back schedule (``policy.playback_schedule(phase) -> (duration [s], PPoly)``) for C, or None.

    The contract of ``playback_schedule``: the policy's command at phase time ``t`` [s] is
    ``u1, u2 = schedule(min(max(t / duration, 0.0), 1.0))`` (``1.0`` when ``duration <= 0``) and
    ``(max(0.0, u1), u2)`` [N] (:class:`mhrtrajopt.ocp.verify.PlaybackPolicy`). Only a plain
    :class:`scipy.interpolate.PPoly` (or a subclass that keeps its evaluation) with two real finite columns,
    ascending breakpoints and ``extrapolate=True`` qualifies.
    """
    from scipy.interpolate import PPoly

    try:
        duration, pp = policy.playback_schedule(phase)
    except (KeyError, TypeError, ValueError):
        return None
    cls = type(pp)
    if not (isinstance(pp, PPoly) and cls.__call__ is PPoly.__call__ and cls._evaluate is PPoly._evaluate):
        return None
    c, x = np.asarray(pp.c), np.asarray(pp.x)
    if pp.extrapolate is not True or pp.axis != 0 or c.dtype != np.float64 or c.ndim != 3 or c.shape[2] != 2:
        return None
    if x.size < 2 or x.size != c.shape[1] + 1 or not (np.all(np.isfinite(c)) and np.all(np.isfinite(x))):
        return None
    if not (np.all(np.diff(x) >= 0.0) and x[-1] > x[0]) or not math.isfinite(duration):
        return None
    return PhasePolicy("playback", (), (), duration=float(duration), matrix=tuple(kernel._cmd),
                       limit=float(kernel.limit), schedule=pp)
