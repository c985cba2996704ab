"""The thrust policies the compiled integrator can evaluate in C, translated from the policy objects.

:func:`phase_policy` turns a policy, in one phase, into a :class:`PhasePolicy`
(:mod:`mhrtrajopt.sim.compiled` builds the C problem from it): the paper's
strategies C0-C3 (a constant command, or two commands switched by a state or
a phase-time threshold, taken from the policy's own commands), and a
played-back schedule (a policy with ``playback_schedule(phase) -> (duration,
PPoly)``, as the verification's :class:`~mhrtrajopt.ocp.verify.PlaybackPolicy`),
which C evaluates as ``PPoly.__call__`` does (SciPy's, or :mod:`mhrtrajopt.piecewise`'s with the
same arithmetic), and a sampled policy (a digital controller) that declares the command it holds
between samples (``held_command()``, see :func:`holds_command`): C integrates
each sample interval with that command as a constant, which the simulator
sets at every sample, and a cascade PD law on the state with a played-back
feed-forward (a policy with ``cascade_law(phase) -> CascadeLaw``, as the
control package's :class:`~mhrtrajopt.control.controller.ContinuousCascadePD`),
which C evaluates with the same operations in the same order, and a
policy that declares a :class:`~mhrtrajopt.sim.policy.ThresholdLaw` (two
commands switched on one state field, ``threshold_law(phase)``). Any other
policy gives None (the SciPy path runs).
"""

from __future__ import annotations

import dataclasses
import math
import sys
from dataclasses import dataclass
from typing import Any

import numpy as np

from mhrtrajopt.piecewise import PPoly
from mhrtrajopt.sim.kernels import _STATE_FIELDS, PhaseKernel
from mhrtrajopt.sim.policy import ConstantReboundThrust, HybridState, NoThrust, Phase, ThresholdLaw
from mhrtrajopt.sim.strategies import ReboundSpeedThrust, TimedReboundThrust

__all__ = ["PhasePolicy", "CascadeLaw", "CASCADE_MODES", "phase_policy", "holds_command", "cascade_spec"]

#: the modes of a :class:`CascadeLaw`: the feed-forward alone (stance), the drop's tilt law, the rebound's
CASCADE_MODES = ("feedforward", "drop", "rebound")


@dataclass(frozen=True)
class CascadeLaw:
    """The cascade PD law in one phase, in the form C evaluates (see ``dop853.c``, ``cascade``).

    With the feed-forward ``(U1_ff, U2_ff)`` of ``feedforward`` (played back as ``"playback"`` plays it) and
    the phase time ``t`` [s]:

    * ``"feedforward"``: ``(U1, U2) = (U1_ff, U2_ff)`` (with ``burst = (U1_b, on, period)`` instead:
      ``(U1_b clip((on - t) / period, 0, 1), 0)``, a timed burst as its own class computes it; with
      ``trim = (scale, U1_max, delta)`` then ``U1 = min(U1 scale, U1_max)`` when ``scale != 1`` and
      ``U1 = clip(U1 + delta, 0, U1_max)`` when ``delta`` is not None, a trimmed schedule on that base);
    * ``"drop"``: ``theta_d = clip(r(t) + kx (x - x_ref) + kv vx, +-max_tilt)`` with ``r(t) = r0 + r1 t +
      r2 t t`` (0 without a reference; the feedback term only with ``placement``);
    * ``"rebound"``: ``theta_d = -clip(kp_x (x_ref - x) - kd_x vx, +-max_tilt)``;

    then (drop and rebound) ``v = R shape(clip((kp (theta_d - theta) - kd omega) / S, +-1))`` (``shape``
    the identity, or ``copysign(sqrt(|n|), n)`` with ``sqrt``) and ``U2 = U2_ff - v``; then the mixer
    ``U2 = clip(U2, +-pair_max)``, ``U1 = clip(U1, |U2|, 2 pair_max - |U2|)`` and the kernel's command map.

    Parameters
    ----------
    mode : {"feedforward", "drop", "rebound"}
        Which law runs in the phase.
    attitude : tuple of float
        ``(kp [N/rad], kd [N s/rad])``.
    position : tuple of float
        ``(kp [rad/m], kd [rad s/m])``.
    placement : tuple of float or None
        ``(kx [rad/m], kv [rad s/m])`` of the drop's touchdown-angle feedback, or None.
    reference : tuple of float or None
        ``(r0 [rad], r1 [rad/s], r2 [rad/s^2])`` of the drop's tilt reference, or None.
    x_ref : float
        Horizontal position to hold [m].
    max_tilt : float
        Tilt command saturation [rad].
    saturation, output_range : float
        ``S`` and ``R`` of the shaping [N].
    sqrt : bool
        Signed square-root shaping (else linear).
    pair_max : float
        Largest thrust of one motor pair [N].
    feedforward : tuple of (float, PPoly)
        The feed-forward's playback profile in this phase: ``(duration [s], PPoly of (U1, U2) [N])``, SciPy's or
        :class:`mhrtrajopt.piecewise.PPoly` (not compared: the :class:`PhasePolicy` carries it).
    burst : tuple of float or None
        ``(U1 [N], on_time [s], period [s])``: the feed-forward in this phase is this timed burst, evaluated
        as it is (the profile is then not used).
    trim : tuple or None
        ``(scale [-], U1_max [N], delta [N] or None)``: the trim of a trimmed schedule, applied to the
        feed-forward above (its base).
    """

    mode: str
    attitude: tuple[float, float]
    position: tuple[float, float]
    placement: tuple[float, float] | None
    reference: tuple[float, float, float] | None
    x_ref: float
    max_tilt: float
    saturation: float
    output_range: float
    sqrt: bool
    pair_max: float
    feedforward: Any = dataclasses.field(default=None, compare=False, repr=False)
    burst: tuple[float, float, float] | None = None
    trim: tuple[float, float, float | None] | None = None

    def __post_init__(self) -> None:
        if self.mode not in CASCADE_MODES:
            raise ValueError(f"CascadeLaw.mode = {self.mode!r} is not allowed; valid: {', '.join(CASCADE_MODES)}")
        numbers = [*self.attitude, *self.position, *(self.placement or ()), *(self.reference or ()), self.x_ref,
                   self.max_tilt, self.saturation, self.output_range, self.pair_max, *(self.burst or ()),
                   *(v for v in (self.trim or ()) if v is not None)]
        if not all(isinstance(v, float) and math.isfinite(v) for v in numbers):
            raise ValueError(f"CascadeLaw {self!r}: every gain, level and reference must be a finite float")

    def parameters(self) -> tuple[float, ...]:
        """The law's numbers in the order of ``dop853.c``'s ``FB_*`` (absent terms as 0)."""
        kx, kv = self.placement or (0.0, 0.0)
        r0, r1, r2 = self.reference or (0.0, 0.0, 0.0)
        burst = self.burst or (0.0, 0.0, 1.0)
        scale, U1_max, delta = self.trim or (1.0, 0.0, None)
        return (*self.attitude, *self.position, kx, kv, r0, r1, r2, self.x_ref, self.max_tilt, self.saturation,
                self.output_range, self.pair_max, *burst, scale, U1_max, 0.0 if delta is None else delta)


@dataclass(frozen=True)
class PhasePolicy:
    """A policy in one phase as C evaluates it (actuator forces [N]).

    Parameters
    ----------
    kind : {"constant", "state_ge", "time_lt", "playback", "held", "cascade"}
        ``"constant"``: always ``on``; ``"held"``: a sampled policy's held command, constant over each
        sample interval (C integrates it as ``"constant"``; the simulator sets the command at every
        sample, see :meth:`~mhrtrajopt.sim.compiled.CompiledPhase.hold`); ``"state_ge"``: ``on`` while
        ``state[field] >= threshold``, else ``off``;
        ``"time_lt"``: ``on`` while the phase time is ``< threshold`` [s], else ``off``; ``"playback"``: a
        played-back schedule (``(U1, U2) = schedule(clip(t / duration, 0, 1))``, ``U1`` floored at 0, then
        the kernel's clipped command map ``matrix`` and ``limit``); ``"cascade"``: the cascade law ``law`` on
        the state, its feed-forward played back as ``"playback"`` plays it (``duration``, ``schedule``).
    on, off : tuple of float
        The two commands [N] (empty for ``"playback"`` and ``"cascade"``).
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
    schedule : PPoly, optional
        ``"playback"`` and ``"cascade"``: the piecewise polynomial of ``(U1, U2)`` [N] in normalised time, SciPy's
        or :class:`mhrtrajopt.piecewise.PPoly` (not compared).
    law : CascadeLaw, optional
        ``"cascade"``: the law; its state fields are read at ``indices``.
    indices : tuple of int
        ``"cascade"``: the state index of theta, omega, x and vx (-1: the field is 0).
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
    law: CascadeLaw | None = None
    indices: tuple[int, ...] = ()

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
        if self.kind == "cascade":
            raise ValueError("a cascade law's commands depend on the whole state: ask the compiled phase "
                             "(CompiledPhase.commands) or the policy")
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
    if _owner(type(policy), "playback_schedule") is not None:
        return _playback_policy(policy, phase, kernel)
    if _owner(type(policy), "cascade_law") is not None:
        return _cascade_policy(policy, phase, kernel)
    if _owner(type(policy), "threshold_law") is not None:
        return _threshold_policy(policy, phase, kernel)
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
    if any(_state_index(kernel, f) is None for f in fields):
        return None
    return spec


def _state_index(kernel: PhaseKernel, field: str) -> int | None:
    """The index of a HybridState field in the phase's state, None when C cannot read it (computed, or 0)."""
    index = kernel._c.fields[_STATE_FIELDS.index(field)]
    return index if index is not None and index >= 0 else None


def _is_surface(g: Any, field: str, threshold: float) -> bool:
    """Whether the switching function ``g`` is ``state.<field> - threshold`` (the surface C locates).

    Probed on a few states and times (other fields and the time varied): equal to the last bit at
    each, and no exception; anything else is left to the SciPy path.
    """
    others = [f for f in HybridState._fields if f != field]
    try:
        for k, value in enumerate((threshold - 1.0, threshold, threshold + 0.5, threshold + 1e-6)):
            state = _state(**{f: 0.25 + 0.5 * k + 0.125 * j for j, f in enumerate(others)}, **{field: value})
            if g(0.1 * k, state) != value - threshold:
                return False
    except (ArithmeticError, AttributeError, TypeError, ValueError):
        return False
    return True


def _threshold_policy(policy: Any, phase: Phase, kernel: PhaseKernel) -> PhasePolicy | None:
    """A declared threshold law (``policy.threshold_law(phase) -> ThresholdLaw``) for C, or None.

    The contract: the policy's command in ``state`` is ``law(state)`` (see :mod:`mhrtrajopt.sim.policy`),
    clipped by the kernel like every command. Two equal commands are a ``"constant"``, else a ``"state_ge"``
    on the law's field. A declared switching function must be ``state.<field> - threshold`` (C locates
    that surface; :func:`_is_surface`) and becomes the switch event (kept with equal commands too: the
    SciPy path stops there as well); none declared means the phase ends before the field crosses (as
    the rebound's apex ends it before ``vy`` turns negative).
    """
    law = policy.threshold_law(phase)
    if not isinstance(law, ThresholdLaw):
        raise TypeError(f"{type(policy).__name__}.threshold_law({phase.value}) returned {law!r}, not a ThresholdLaw")
    if not all(math.isfinite(v) for v in (*law.above, *law.below, law.threshold)):
        return None  # the SciPy path names the non-finite command (PolicyError)
    declared = list(policy.switching_functions(phase)) if hasattr(policy, "switching_functions") else []
    if len(declared) > 1 or (declared and not _is_surface(declared[0], law.field, law.threshold)):
        return None
    above, below = tuple(kernel.command(*law.above)), tuple(kernel.command(*law.below))
    switches = (("state", law.field, law.threshold),) if declared else ()
    if (switches or above != below) and _state_index(kernel, law.field) is None:
        return None  # C would read the field
    if above == below:
        return PhasePolicy("constant", above, above, switches=switches)
    return PhasePolicy("state_ge", above, below, field=law.field, threshold=law.threshold, switches=switches)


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


def _owner(cls: type, method: str) -> type | None:
    """The class that defines both ``method`` and the ``__call__`` of ``cls`` (None: ``cls`` does not offer it).

    A subclass that overrides ``__call__`` without redefining ``method`` (``playback_schedule``,
    ``cascade_law``) is not trusted to keep the documented form, so it runs on the SciPy path.
    """
    owner = next((c for c in cls.__mro__ if method in vars(c)), None)
    if owner is None or vars(owner).get("__call__") is None or cls.__call__ is not vars(owner)["__call__"]:
        return None
    return owner


def _playback_policy(policy: Any, phase: Phase, kernel: PhaseKernel) -> PhasePolicy | None:
    """A played-back schedule (``policy.playback_schedule(phase) -> (duration [s], PPoly)``) for C, or None.

    The contract of ``playback_schedule``: the policy's command at phase time ``t`` [s] is
    ``u1, u2 = schedule(min(max(t / duration, 0.0), 1.0))`` (``1.0`` when ``duration <= 0``) and
    ``(max(0.0, u1), u2)`` [N] (:class:`mhrtrajopt.ocp.verify.PlaybackPolicy`). Only a plain
    :class:`mhrtrajopt.piecewise.PPoly` or :class:`scipy.interpolate.PPoly` (or a subclass of SciPy's that keeps
    its evaluation) with two real finite columns, ascending breakpoints and ``extrapolate=True`` qualifies.
    """
    try:
        duration, pp = policy.playback_schedule(phase)
    except (KeyError, TypeError, ValueError):
        return None
    if not _plain_profile(duration, pp):
        return None
    return PhasePolicy("playback", (), (), duration=float(duration), matrix=tuple(kernel._cmd),
                       limit=float(kernel.limit), schedule=pp)


def _plain_profile(duration: float, pp: Any) -> bool:
    """Whether ``(duration, pp)`` is a profile C evaluates as PPoly does: a plain PPoly of two finite columns."""
    if type(pp) is not PPoly:  # the toolbox's own; else SciPy's (loaded if such an object exists: no import here)
        scipy_interpolate = sys.modules.get("scipy.interpolate")
        if scipy_interpolate is None:
            return False
        cls, base = type(pp), scipy_interpolate.PPoly
        if not (isinstance(pp, base) and cls.__call__ is base.__call__ and cls._evaluate is base._evaluate):
            return False
    c, x = np.asarray(pp.c), np.asarray(pp.x)
    if pp.extrapolate is not True or pp.axis != 0 or c.dtype != np.float64 or c.ndim != 3 or c.shape[2] != 2:
        return False
    if x.size < 2 or x.size != c.shape[1] + 1 or not (np.all(np.isfinite(c)) and np.all(np.isfinite(x))):
        return False
    return bool(np.all(np.diff(x) >= 0.0) and x[-1] > x[0]) and math.isfinite(duration)


def _cascade_policy(policy: Any, phase: Phase, kernel: PhaseKernel) -> PhasePolicy | None:
    """A cascade law (``policy.cascade_law(phase) -> CascadeLaw`` or None) for C, or None.

    The contract of ``cascade_law``: the policy's command at phase time ``t`` [s] and state ``s`` is the
    law's (:class:`CascadeLaw`) with the same floating-point operations in the same order, its feed-forward
    played back from ``law.feedforward``. The drop and rebound laws read theta, omega, x and vx, so the
    phase must expose them directly (``PhaseKernel`` with a direct view).
    """
    law = policy.cascade_law(phase)
    if law is None:
        return None
    if not isinstance(law, CascadeLaw):
        raise TypeError(f"{type(policy).__name__}.cascade_law({phase.value}) returned {law!r}, not a CascadeLaw "
                        "or None")
    direct = kernel._c.direct
    fields = ("theta", "omega", "x", "vx")
    if direct is None:
        if law.mode != "feedforward":
            return None
        indices = (-1, -1, -1, -1)
    else:
        indices = tuple(direct[_STATE_FIELDS.index(f)] for f in fields)
    return cascade_spec(law, kernel, indices)


def cascade_spec(law: CascadeLaw, kernel: PhaseKernel, indices: tuple[int, ...]) -> PhasePolicy | None:
    """``law`` in ``kernel`` as a ``"cascade"`` PhasePolicy, its state read at ``indices``; None when C cannot
    play its feed-forward back.

    Parameters
    ----------
    law : CascadeLaw
        The law.
    kernel : PhaseKernel
        The phase (its command map and actuator limit [N]).
    indices : tuple of int
        State index of theta, omega, x and vx (-1: the field is 0).

    Returns
    -------
    PhasePolicy or None
    """
    duration, pp = law.feedforward
    if not _plain_profile(duration, pp):
        return None
    return PhasePolicy("cascade", (), (), duration=float(duration), matrix=tuple(kernel._cmd),
                       limit=float(kernel.limit), schedule=pp, law=law, indices=tuple(indices))
