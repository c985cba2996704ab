"""The compiled phase integrator: SciPy's DOP853 and event location in C, on CasADi-generated model code.

:func:`scipy.integrate.solve_ivp` spends over 95 % of a hop in Python (the
model's kernels take 0.3 us of the 18 us per right-hand side). This module
runs one integration segment of a phase in C instead:

* the right-hand sides, guards and path checks are the simulator's CasADi
  Functions of the model (:mod:`mhrtrajopt.sim.kernels`), turned into C by
  ``casadi.CodeGenerator`` (the same expressions, not a second model);
* ``dop853.c`` next to this file transcribes what ``solve_ivp(method="DOP853",
  events=..., dense_output=True)`` does (tableau, initial step, error norm,
  step-size control, dense output, brentq on the dense output, the event
  directions and terminal semantics), so both paths agree to rounding (the
  tests assert 1e-9 relative);
* the two are compiled once with the system C compiler into a shared library
  cached on disk, keyed by a hash of the source and the compiler, and loaded
  with :mod:`ctypes`.

The policy must be in a form C can evaluate: the paper's strategies C0-C3
(:mod:`mhrtrajopt.sim.strategies`) are translated by :func:`phase_policy` from
the policy's own commands, and a played-back schedule (a policy with
``playback_schedule(phase) -> (duration, PPoly)``, as the verification's
:class:`~mhrtrajopt.ocp.verify.PlaybackPolicy`) is evaluated in C as
``PPoly.__call__`` (SciPy's, or :mod:`mhrtrajopt.piecewise`'s) evaluates it. A sampled policy (a
digital controller) that declares its held command (``held_command()``,
:func:`~mhrtrajopt.sim.compiled_policy.holds_command`, as the control
package's :class:`~mhrtrajopt.control.controller.SampledCascadePD`) runs one
C segment per sample interval, with the command the policy holds over it as
a constant (:meth:`CompiledPhase.hold`); Python calls ``sample`` between the
segments, as on the SciPy path. A cascade PD law on the state (a policy with
``cascade_law(phase)``, as the control package's
:class:`~mhrtrajopt.control.controller.ContinuousCascadePD`) is evaluated in C
with the law's operations in the same order
(:class:`~mhrtrajopt.sim.compiled_policy.CascadeLaw`). Any other policy (sampled controllers without
the declaration, arbitrary callables) runs on the SciPy path. Python keeps
the phase logic (transition graph, impact maps, violations).

Cache directory: ``$MHRTRAJOPT_SIM_CACHE`` if set (``off`` or ``0`` disables
the compiled path), else ``$XDG_CACHE_HOME/mhrtrajopt`` or
``~/.cache/mhrtrajopt``. ``$CC`` names the compiler (default ``cc``, then
``gcc``).
"""

from __future__ import annotations

import ctypes
import dataclasses
import functools
from types import SimpleNamespace
from typing import Any

import numpy as np

from mhrtrajopt.model.protocol import RATES
from mhrtrajopt.sim.compiled_library import (  # noqa: F401 (re-exported: the library's names stay importable here)
    _FB_N, _FLAGS, _MAXARG, _MAXE, _MAXN, _MAXROWS, _SOURCE, CACHE_ENV, NPOW, Library, _blas_matches_numpy, _build,
    _coefficients, _compiler, _functions, _generated, _key, _Output, _Problem, _ptr, _source, _tableau_text,
    cache_dir, library, numpy_blas, scratch, thread_buffers,
)
from mhrtrajopt.sim.compiled_policy import PhasePolicy, phase_policy
from mhrtrajopt.sim.kernels import _STATE_FIELDS, FRICTION_RTOL, PhaseKernel

__all__ = ["library", "phase_policy", "PhasePolicy", "CompiledPhase", "DenseSteps", "CACHE_ENV", "cache_dir",
           "scratch", "Library", "numpy_blas", "thread_buffers", "reusable_phase"]

_EV_GUARD, _EV_CHECK, _EV_SWITCH_STATE, _EV_SWITCH_TIME = 0, 1, 2, 3
_POL_CONSTANT, _POL_STATE_GE, _POL_TIME_LT, _POL_PLAYBACK, _POL_CASCADE = 0, 1, 2, 3, 4
_FB_MODES = {"feedforward": 0, "drop": 1, "rebound": 2}  # dop853.c's FB_FEEDFORWARD, FB_DROP, FB_REBOUND
_MESSAGES = {
    -1: "Required step size is less than spacing between numbers.",
    -3: "f(a) and f(b) must have different signs",
    -4: "brentq failed to converge after 100 iterations",
    -5: "the event function returned NaN",
}


def reusable_phase(lib: Library, kernel: PhaseKernel, spec: PhasePolicy, events: list, directions: list,
                   p: np.ndarray, c: np.ndarray, t0: float, lag: bool, tau: float, rtol: float,
                   atol: float) -> "CompiledPhase":
    """A :class:`CompiledPhase` for a piecewise-constant policy, made once per thread and problem and rebound.

    The C problem of a constant or switched command (``"constant"``, ``"state_ge"``, ``"time_lt"``) depends
    on the commands only through two arrays; a root search simulates the same phase under many commands, so
    the phase is kept (per thread, by everything else it depends on) and :meth:`CompiledPhase.bind` sets the
    commands. The caller binds its own spec every time it starts the phase.

    Parameters
    ----------
    lib : Library
        The model's compiled library.
    kernel : PhaseKernel
        The phase.
    spec : PhasePolicy
        The policy in this phase (``"constant"``, ``"state_ge"`` or ``"time_lt"``).
    events : list of (kind, index)
        The integrator's events in order (as :class:`CompiledPhase`).
    directions : list of float
        Their directions.
    p : ndarray
        The robot's parameter vector.
    c : ndarray
        The phase constants.
    t0 : float
        Start of the policy's phase [s].
    lag : bool
        First-order motor lag.
    tau : float
        Its time constant [s].
    rtol, atol : float
        Integrator tolerances.

    Returns
    -------
    CompiledPhase
        Bound to ``spec`` and prepared for ``c`` and ``t0``.
    """
    buffers = thread_buffers(lib)
    key = ("phase", kernel, dataclasses.replace(spec, on=(), off=()), tuple(events), tuple(directions),
           np.asarray(p, dtype=float).tobytes(), np.size(c), bool(lag), float(tau), float(rtol), float(atol))
    phases = buffers.setdefault("phases", {})
    fast = phases.get(key)
    if fast is None:
        if len(phases) >= 256:
            phases.clear()
        fast = phases[key] = CompiledPhase(lib, kernel, spec, events, directions, p, c, t0, lag, tau, rtol, atol,
                                           buffers)
    return fast.bind(spec).prepare(c, t0)


# --------------------------------------------------------------------------
# Dense output and one phase
# --------------------------------------------------------------------------
@functools.lru_cache(maxsize=256)
def _template(lib: Library, kernel: PhaseKernel, spec: PhasePolicy, events: tuple, directions: tuple, lag: bool,
              tau: float, rtol: float, atol: float) -> tuple[bytes, int]:
    """The C problem of a phase without its buffers (``bytes`` of a ``_Problem``) and its state size."""
    comp = kernel._c
    n_act = comp.command.shape[0]
    n = kernel.nx + n_act + RATES.size
    if n > _MAXN or len(events) > _MAXE or (comp.rows and sum(r[1] for r in comp.rows) > _MAXROWS):
        raise ValueError("phase too large for the compiled integrator")
    P = _Problem()
    P.n, P.nx, P.nact, P.nquad = n, kernel.nx, n_act, RATES.size
    P.lag, P.tau = int(lag), tau if lag else 1.0
    P.step = lib.pointers[comp.step.function.name()]
    P.n_rows = sum(r[1] for r in comp.rows)
    P.n_scales = len(comp.rows)
    fields = comp.fields
    P.pol_kind = {"constant": _POL_CONSTANT, "held": _POL_CONSTANT, "state_ge": _POL_STATE_GE,
                  "time_lt": _POL_TIME_LT, "playback": _POL_PLAYBACK, "cascade": _POL_CASCADE}[spec.kind]
    P.pol_state = fields[_STATE_FIELDS.index(spec.field)] if spec.field is not None else 0
    P.pol_threshold = float(spec.threshold)
    if spec.kind in ("playback", "cascade"):
        if len(spec.matrix) != n_act:
            raise ValueError("the playback command map does not match the actuators")
        P.pb_duration, P.cmd_limit = spec.duration, spec.limit
    if spec.kind == "cascade":
        law = spec.law
        P.fb_mode = _FB_MODES[law.mode]
        P.fb_ref, P.fb_placement, P.fb_sqrt = int(law.reference is not None), int(law.placement is not None), \
            int(law.sqrt)
        P.fb_burst = int(law.burst is not None)
        P.fb_scale = int(law.trim is not None and law.trim[0] != 1.0)
        P.fb_trim = int(law.trim is not None and law.trim[2] is not None)
        for i, index in enumerate(spec.indices):
            P.fb_index[i] = int(index)
        for i, value in enumerate(law.parameters()):
            P.fb[i] = value
    P.n_ev = len(events)
    exits = {e.transition.name: e for e in comp.exits}
    for j, ((kind, what), direction) in enumerate(zip(events, directions)):
        P.ev_direction[j] = direction
        P.ev_scale[j] = -1
        if kind == "guard":
            ex = exits[what]
            P.ev_kind[j] = _EV_GUARD
            P.guard[j] = lib.pointers[ex.guard.function.name()]
            P.ev_forces[j] = int(ex.needs_forces)
        elif kind == "check":
            P.ev_kind[j] = _EV_CHECK
            P.ev_row0[j], P.ev_nrows[j] = comp.rows[what]
            if kernel.checks[what].scale is not None:
                P.ev_scale[j] = what
        else:
            skind, field, threshold = spec.switches[what]
            P.ev_threshold[j] = float(threshold)
            if skind == "state":
                P.ev_kind[j] = _EV_SWITCH_STATE
                P.ev_index[j] = fields[_STATE_FIELDS.index(field)]
            else:
                P.ev_kind[j] = _EV_SWITCH_TIME
    # validate_tol: SciPy raises a too small rtol to 100 eps
    P.rtol, P.atol, P.check_rtol = max(rtol, 100 * np.finfo(float).eps), atol, FRICTION_RTOL
    blas = numpy_blas()
    if blas is not None:
        P.blas_gemv, P.blas_gemm, P.blas_dot, P.blas_ilp64 = blas
    return bytes(P), n


class DenseSteps:
    """The dense output of a segment, evaluated as SciPy's ``OdeSolution`` of ``Dop853DenseOutput`` does.

    Parameters
    ----------
    ts : ndarray, shape (m,)
        The segment's output times [s] (the breakpoints: start, step ends, the event).
    ys : ndarray, shape (m, n)
        The states at ``ts`` (row ``k`` starts step ``k``).
    t0, t1 : ndarray, shape (m - 1,)
        Start and end of each step [s].
    F : ndarray, shape (m - 1, 7, n)
        The dense-output coefficients of each step.
    dll : ctypes.CDLL, optional
        A compiled library: evaluate in C (the same operations, no NumPy temporaries).
    addresses : tuple of int, optional
        The addresses of the five (contiguous) arrays, when the caller knows them.
    """

    def __init__(self, ts: np.ndarray, ys: np.ndarray, t0: np.ndarray, t1: np.ndarray, F: np.ndarray,
                 dll: Any = None, addresses: tuple[int, ...] | None = None) -> None:
        self.ts, self.ys, self.t0, self.t1, self.h, self.F = ts, ys, t0, t1, t1 - t0, F
        self.n_segments = t0.size
        self.dll = dll
        if dll is not None and addresses is None:  # the (contiguous) arrays' addresses, looked up once
            self._arrays = tuple(np.ascontiguousarray(a, dtype=float) for a in (ts, ys, t0, t1, F))
            addresses = tuple(_ptr(a) for a in self._arrays)
        self._addresses = addresses

    def __call__(self, t):
        t = np.asarray(t, dtype=float)
        if self.dll is not None:
            K, n = t.size, self.ys.shape[1]
            buf = np.empty(K * (n + 1))  # out (K x n), then the times
            buf[K * n:] = t.reshape(-1)
            base = _ptr(buf)
            self.dll.sim_dense(n, self.n_segments, *self._addresses, K, base + 8 * K * n, base)
            out = buf[:K * n].reshape(K, n)
            return out[0] if t.ndim == 0 else out.T
        seg = np.searchsorted(self.ts, t, side="left") - 1  # OdeSolution: side "left" when ascending
        seg = np.clip(seg, 0, self.n_segments - 1)
        x = (t - self.t0[seg]) / self.h[seg]
        if t.ndim == 0:
            y = np.zeros(self.ys.shape[1])
            F = self.F[seg]
            for i in range(6, -1, -1):
                y += F[i]
                y *= x if (6 - i) % 2 == 0 else 1 - x
            return y + self.ys[seg]
        x = x[:, None]
        y = np.zeros((t.size, self.ys.shape[1]))
        F = self.F[seg]
        for i in range(6, -1, -1):
            y += F[:, i, :]
            if (6 - i) % 2 == 0:
                y *= x
            else:
                y *= 1 - x
        y += self.ys[seg]
        return y.T


class CompiledPhase:
    """One phase of one hop for the C integrator: its events, policy, parameters and constants.

    Parameters
    ----------
    lib : Library
        The model's compiled library.
    kernel : PhaseKernel
        The phase.
    spec : PhasePolicy
        The policy in this phase.
    events : list of (kind, index)
        The integrator's events in order: ``("guard", transition)``, ``("check", i)`` (check ``i`` of
        ``kernel.checks``) and ``("switch", i)`` (the policy's switch ``i``), with directions ``directions``.
    p, c : ndarray
        Parameters and phase constants.
    t0 : float
        Start of the policy's phase [s] (the policy's time origin).
    lag, tau : bool, float
        First-order motor lag and its time constant [s].
    rtol, atol : float
        Integrator tolerances.
    buffers : dict
        The buffers of one simulation, shared by its phases: the outputs (grown on demand) and the
        scratch of the generated functions (:func:`scratch`); never shared between threads.
    """

    def __init__(self, lib: Library, kernel: PhaseKernel, spec: PhasePolicy, events: list[tuple[str, Any]],
                 directions: list[float], p: np.ndarray, c: np.ndarray, t0: float, lag: bool, tau: float,
                 rtol: float, atol: float, buffers: dict) -> None:
        template, self.n = _template(lib, kernel, spec, tuple(events), tuple(float(d) for d in directions),
                                     bool(lag), float(tau), float(rtol), float(atol))
        self.lib = lib
        n_p, n_c, n_act = np.size(p), np.size(c), kernel._c.command.shape[0]
        played = spec.kind in ("playback", "cascade")  # a played-back profile (and a cascade law)
        on, off = (np.zeros(n_act), np.zeros(n_act)) if played else (spec.on, spec.off)
        # one buffer: p, c, on, off, the event values, a state (events()), then a playback's breakpoints,
        # coefficients and command map
        parts = [np.asarray(p, dtype=float).ravel(), np.asarray(c, dtype=float).ravel(), on, off,
                 np.zeros(_MAXE + self.n)]
        if played:
            parts += [np.asarray(a, dtype=float).ravel() for a in (spec.schedule.x, spec.schedule.c, spec.matrix)]
        self._data = np.concatenate(parts)
        self._c = self._data[n_p:n_p + n_c]
        on_at = n_p + n_c
        self._on, self._off = self._data[on_at:on_at + n_act], self._data[on_at + n_act:on_at + 2 * n_act]
        base = _ptr(self._data)
        P = _Problem.from_buffer_copy(template)
        P.p, P.c = base, base + 8 * n_p
        P.cmd_on, P.cmd_off = base + 8 * (n_p + n_c), base + 8 * (n_p + n_c + n_act)
        P.w, P.iw = scratch(lib, buffers)
        e = n_p + n_c + 2 * n_act
        self._g, self._y = self._data[e:e + _MAXE], self._data[e + _MAXE:e + _MAXE + self.n]
        self._g_address, self._y_address = base + 8 * e, base + 8 * (e + _MAXE)
        if played:
            shape = np.shape(spec.schedule.c)
            P.pb_k, P.pb_m = shape[0], shape[1]
            at = e + _MAXE + self.n
            P.pb_x = base + 8 * at
            P.pb_c = base + 8 * (at + P.pb_m + 1)
            P.cmd_matrix = base + 8 * (at + P.pb_m + 1 + P.pb_k * P.pb_m * 2)
        P.t0 = float(t0)
        self.P = P
        self._buffers = buffers
        self.events_count = len(events)
        self.spec = spec
        none_t, none_y = np.empty(0), np.empty((0, self.n))  # "no event here", shared (read-only)
        none_t.flags.writeable = none_y.flags.writeable = False
        self._no_events = ([none_t] * self.events_count, [none_y] * self.events_count)

    def prepare(self, c: np.ndarray, t0: float) -> "CompiledPhase":
        """Set the phase constants ``c`` and the policy's time origin ``t0`` [s] for the next integration.

        Parameters
        ----------
        c : ndarray
            The phase constants (the stance foot position [m]; empty in flight).
        t0 : float
            Start of the policy's phase [s] on the simulation clock.

        Returns
        -------
        CompiledPhase
            This phase.
        """
        self._c[:] = np.reshape(c, -1)
        self.P.t0 = float(t0)
        return self

    def bind(self, spec: PhasePolicy) -> "CompiledPhase":
        """Take the commands of ``spec``, a policy this phase was made for up to its commands (see
        :func:`reusable_phase`).

        Parameters
        ----------
        spec : PhasePolicy
            A ``"constant"``, ``"state_ge"`` or ``"time_lt"`` policy equal to this phase's but for ``on`` and
            ``off``.

        Returns
        -------
        CompiledPhase
            This phase.
        """
        if spec is self.spec:  # bound already (only bind() changes the commands of these kinds)
            return self
        if spec.kind not in ("constant", "state_ge", "time_lt") or \
                dataclasses.replace(spec, on=(), off=()) != dataclasses.replace(self.spec, on=(), off=()):
            raise ValueError(f"bind() needs the phase's own kind of policy, not {spec!r}")
        self._on[:] = spec.on
        self._off[:] = spec.off
        self.spec = spec
        return self

    def hold(self, command: list[float]) -> None:
        """Set the command [N] (actuator forces) of a ``"held"`` policy for the next segments.

        Parameters
        ----------
        command : list of float
            One force per actuator [N], as :meth:`PhaseKernel.command` gives it.
        """
        if self.spec.kind != "held":
            raise ValueError(f"hold() needs a held policy, not {self.spec.kind!r}")
        self._on[:] = command
        self._off[:] = command

    @property
    def held(self) -> tuple[float, ...]:
        """The command [N] of a ``"held"`` policy (what :meth:`hold` set last)."""
        return tuple(float(v) for v in self._on)

    def _output(self, capacity: int | None) -> tuple[_Output, dict[str, np.ndarray], int]:
        """The output buffers for this state size (at least ``capacity`` steps; None: as they are)."""
        have = self._buffers.get(self.n)
        if have is None or (capacity is not None and have[2] < capacity):
            n, capacity = self.n, capacity or 1024
            arrays = {"ts": np.empty(capacity + 1), "ys": np.empty((capacity + 1, n)), "t0": np.empty(capacity),
                      "t1": np.empty(capacity), "F": np.empty((capacity, 7, n)), "y_event": np.empty(n)}
            O = _Output()
            O.capacity = capacity
            O.ts, O.ys, O.step_t0, O.step_t1 = (_ptr(arrays[k]) for k in ("ts", "ys", "t0", "t1"))
            O.dense, O.y_event = _ptr(arrays["F"]), _ptr(arrays["y_event"])
            have = self._buffers[self.n] = (O, arrays, capacity)
        return have

    def events(self, t: float, y: np.ndarray, shifts: list[float] | None = None) -> np.ndarray:
        """The event values at one point (switch shifts ``shifts``).

        Parameters
        ----------
        t : float
            Time [s] on the simulation clock.
        y : ndarray
            Integrator state.
        shifts : list of float, optional
            The shifts of the policy's switches (0 by default).

        Returns
        -------
        ndarray
            One value per event, in the order given at construction.
        """
        self._set_shifts(shifts)
        self._y[:] = y
        self.lib.dll.sim_events(ctypes.byref(self.P), float(t), self._y_address, self._g_address)
        return self._g[:self.events_count].copy()

    def commands(self, t: np.ndarray, ys: np.ndarray) -> np.ndarray:
        """The commanded actuator forces [N] as C evaluates them, at times ``t`` [s] and states ``ys`` (columns).

        Parameters
        ----------
        t : ndarray, shape (K,)
            Times [s] on the simulation clock (the policy's phase began at the ``t0`` of :meth:`prepare`).
        ys : ndarray, shape (n, K)
            Integrator states.

        Returns
        -------
        ndarray, shape (n_act, K)
        """
        tv = np.ascontiguousarray(t, dtype=float).ravel()
        Y = np.ascontiguousarray(np.asarray(ys, dtype=float).T)
        n_act = self.P.nact
        out = np.zeros((tv.size, n_act))
        self.lib.dll.sim_commands(ctypes.byref(self.P), tv.size, _ptr(tv), _ptr(Y), _ptr(out))
        return out.T

    def rhs(self, t: float, y: np.ndarray) -> np.ndarray:
        """The right-hand side at one point (for tests).

        Parameters
        ----------
        t : float
            Time [s] on the simulation clock.
        y : ndarray
            Integrator state.

        Returns
        -------
        ndarray
            ``dy/dt``.
        """
        out = np.zeros(self.n)
        yv = np.ascontiguousarray(y, dtype=float)
        self.lib.dll.sim_rhs(ctypes.byref(self.P), float(t), _ptr(yv), _ptr(out))
        return out

    def _set_shifts(self, shifts: list[float] | None) -> None:
        n_switch = len(self.spec.switches)
        if n_switch == 0:  # no switch events: every shift stays 0 (as the template has them)
            return
        values = list(shifts or []) + [0.0] * n_switch
        for j in range(self.events_count):
            self.P.ev_shift[j] = 0.0
        for i in range(n_switch):
            self.P.ev_shift[self.events_count - n_switch + i] = float(values[i])

    def solve(self, t0: float, t1: float, y0: np.ndarray, shifts: list[float] | None = None) -> SimpleNamespace:
        """Integrate from ``t0`` to ``t1`` until the first event: a ``solve_ivp``-like result (with ``sol``).

        Parameters
        ----------
        t0, t1 : float
            Start and end of the segment [s].
        y0 : ndarray
            Initial integrator state.
        shifts : list of float, optional
            The shifts of the policy's switches.

        Returns
        -------
        types.SimpleNamespace
            ``status`` (0 finished, 1 event, -1 step failure), ``t``, ``y``, ``t_events``, ``y_events``,
            ``sol`` (a :class:`DenseSteps`) and ``message``, as :func:`scipy.integrate.solve_ivp`.

        Raises
        ------
        ValueError, RuntimeError
            brentq failed on an event (its sign or a NaN; no convergence), as SciPy raises.
        """
        self._set_shifts(shifts)
        self._y[:] = y0
        capacity = None
        while True:
            O, a, have = self._output(capacity)
            status = self.lib.dll.sim_solve(ctypes.byref(self.P), float(t0), float(t1), self._y_address,
                                            ctypes.byref(O))
            if status != -2:
                break
            capacity = 8 * have
        m, k, n = O.n_points, O.n_steps, self.n
        # the results out of the shared buffers, into one block (one address to look up)
        block = np.empty(m * (n + 1) + k * (2 + NPOW * n))
        parts, offsets, at = [], [], 0
        for size, shape, src in ((m, (m,), a["ts"]), (m * n, (m, n), a["ys"]), (k, (k,), a["t0"]),
                                 (k, (k,), a["t1"]), (k * NPOW * n, (k, NPOW, n), a["F"])):
            part = block[at:at + size].reshape(shape)
            part[...] = src[:shape[0]]
            parts.append(part)
            offsets.append(at)
            at += size
        ts, ys, step_t0, step_t1, F = parts
        if status < 0:
            if status == -1:
                return SimpleNamespace(status=-1, t=ts, y=ys.T, message=_MESSAGES[-1], t_events=None, y_events=None,
                                       sol=None)
            raise (RuntimeError if status == -4 else ValueError)(_MESSAGES.get(status, f"error {status}"))
        t_events, y_events = list(self._no_events[0]), list(self._no_events[1])
        if status == 1:
            t_events[O.event] = np.array([O.t_event])
            y_events[O.event] = a["y_event"].copy()[None, :]
        base = _ptr(block)
        sol = DenseSteps(ts, ys, step_t0, step_t1, F, self.lib.dll, tuple(base + 8 * o for o in offsets))
        return SimpleNamespace(status=status, t=ts, y=ys.T, t_events=t_events, y_events=y_events, sol=sol,
                               message="")
