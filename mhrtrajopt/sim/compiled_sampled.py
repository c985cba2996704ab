"""A digital cascade controller's control ticks in C: a sampled phase without Python between the samples.

A sampled policy (:mod:`mhrtrajopt.sim.policy`) runs one C segment per
sample interval on the compiled path, with Python's ``sample`` between the
segments (:meth:`~mhrtrajopt.sim.compiled.CompiledPhase.hold`): about 80 us
of Python per 1 ms tick, 100 ms per hop. A policy whose ticks are the
digital cascade PD of the control package can hand them to C instead: it
offers

* ``tick_spec(phase) -> TickSpec | None``: its sensors, delays and the law
  (:class:`~mhrtrajopt.sim.compiled_policy.CascadeLaw`) in ``phase``, asked
  after the phase-start sample (which Python keeps, with any hop-level loop);
* ``tick_state() -> ndarray``: its state in the layout :data:`STATE_SIZE`
  describes (sensor histories, estimates, the actuator queue, the held
  command, the effort sums);
* ``noise_window(n) -> (ndarray, int)``: its stream of standard normals with
  at least ``n`` unread from the returned index (the controller's own
  ``Generator.normal(0, std)`` is ``0.0 + std z`` on that stream);
* ``tick_update(state, noise_at, pd_values)``: the state, the stream
  position and the ticks' linear PD outputs after the C run.

``dop853.c`` (``tick``, ``sim_solve_sampled``) does at each tick what the
controller's ``sample`` and the simulator's sampler do, with the same
operations in the same order, and loops over the sample intervals as
:func:`~mhrtrajopt.sim.integration.integrate_phase` does; the hops are the
Python path's to the last bit (the tests compare them).
"""

from __future__ import annotations

import ctypes
from dataclasses import dataclass
from typing import Any

import numpy as np

from mhrtrajopt.model.protocol import OBSERVATION
from mhrtrajopt.sim.compiled_policy import CascadeLaw, cascade_spec
from mhrtrajopt.sim.inputs import PolicyError
from mhrtrajopt.sim.kernels import _STATE_FIELDS, PhaseKernel

__all__ = ["TickSpec", "Ticker", "SegmentedDense", "STATE_SIZE", "MAX_HISTORY", "MAX_DELAY", "ticker"]

#: longest sensor history and actuator delay [ticks] C keeps (dop853.c's MAXD, MAXQ)
MAX_HISTORY, MAX_DELAY = 64, 64
#: the state vector: tick, theta_est, omega_meas, x_meas, y_meas, vx_est, history length, queue length, held U1,
#: held U2, effort ticks, sum pd^2, max |pd|, sum shaped^2; then the theta, x, y and gyro histories (oldest first,
#: MAX_HISTORY each) and the actuator queue ((U1, U2) oldest first, MAX_DELAY pairs)
HEADER = 14
STATE_SIZE = HEADER + 4 * MAX_HISTORY + 2 * MAX_DELAY
_OK, _EVENT, _PAUSED = 0, 1, 2
_ERR_STEP, _ERR_CAPACITY, _ERR_POLICY, _ERR_EDGE = -1, -2, -6, -7
_MESSAGES = {-3: "f(a) and f(b) must have different signs", -4: "brentq failed to converge after 100 iterations",
             -5: "the event function returned NaN"}
#: ticks per C call (the outputs are collected between calls)
_CHUNK = 2048


@dataclass(frozen=True)
class TickSpec:
    """A digital cascade controller in one phase, as C ticks it.

    Parameters
    ----------
    law : CascadeLaw
        The law in this phase (on the estimates), its feed-forward and mode.
    period : float
        Control period [s].
    dead_reckoning : bool
        Integrate the gyro between pitch readings.
    pitch_every, pitch_latency : int
        Ticks between pitch readings and their age [ticks].
    mocap_every, mocap_latency : int
        Ticks between motion-capture frames and their age [ticks].
    depth : int
        Length of the sensor histories [ticks].
    delay : int
        Actuator delay [ticks].
    noise : bool
        Draw sensor noise.
    gyro_std, orientation_std, mocap_std : float
        Noise standard deviations [rad/s], [rad], [m].
    """

    law: CascadeLaw
    period: float
    dead_reckoning: bool
    pitch_every: int
    pitch_latency: int
    mocap_every: int
    mocap_latency: int
    depth: int
    delay: int
    noise: bool
    gyro_std: float
    orientation_std: float
    mocap_std: float

    def fits(self) -> bool:
        """Whether C can keep this controller's histories and queue."""
        return (1 <= self.depth <= MAX_HISTORY and 0 <= self.delay <= MAX_DELAY and self.pitch_every >= 1
                and self.mocap_every >= 1 and self.period > 0)


class _Controller(ctypes.Structure):
    _fields_ = [
        ("law", ctypes.c_void_p), ("held_on", ctypes.c_void_p), ("held_off", ctypes.c_void_p),
        ("period", ctypes.c_double),
        ("dead_reckoning", ctypes.c_int), ("pitch_every", ctypes.c_int), ("pitch_latency", ctypes.c_int),
        ("mocap_every", ctypes.c_int), ("mocap_latency", ctypes.c_int), ("depth", ctypes.c_int),
        ("delay", ctypes.c_int), ("stance", ctypes.c_int), ("noise", ctypes.c_int),
        ("gyro_std", ctypes.c_double), ("orient_std", ctypes.c_double), ("mocap_std", ctypes.c_double),
        ("s", ctypes.c_void_p), ("z", ctypes.c_void_p), ("z_len", ctypes.c_int), ("z_at", ctypes.c_int),
        ("src_index", ctypes.c_int * 4), ("observe", ctypes.c_void_p), ("obs_index", ctypes.c_int * 4),
        ("pd_out", ctypes.c_void_p), ("pd_len", ctypes.c_int),
        ("hold_t", ctypes.c_void_p), ("hold_f", ctypes.c_void_p), ("hold_len", ctypes.c_int),
        ("record_holds", ctypes.c_int), ("max_ticks", ctypes.c_int), ("ticks", ctypes.c_int),
    ]


def _ptr(a: np.ndarray) -> int:
    return a.__array_interface__["data"][0]


def offers_ticks(policy: Any) -> bool:
    """Whether ``policy`` offers its control ticks to C (the four methods of the module docstring).

    Parameters
    ----------
    policy : object
        A sampled policy.

    Returns
    -------
    bool
    """
    return all(callable(getattr(policy, m, None)) for m in ("tick_spec", "tick_state", "noise_window", "tick_update"))


class Ticker:
    """Runs a sampled phase's sample intervals and ticks in C (:func:`ticker` makes one).

    Parameters
    ----------
    fast : CompiledPhase
        The phase's ``"held"`` compiled phase (prepared for this phase).
    kernel : PhaseKernel
        The phase.
    policy : object
        The sampled policy (it offers its ticks, see the module docstring).
    phase : Phase
        The policy's phase.
    t_policy : float
        Start of the policy's phase [s].
    holds : list or None
        ``(sample time, forces)`` of each tick are appended here (ideal motors), or None.
    p : ndarray
        The robot's parameter vector.
    """

    def __init__(self, fast, kernel: PhaseKernel, policy: Any, phase, t_policy: float, holds: list | None,
                 p: np.ndarray):
        self.fast, self.kernel, self.policy, self.phase, self.p = fast, kernel, policy, phase, p
        self.t_policy, self.holds = float(t_policy), holds

    def __call__(self, run, t_start: float, y_start: np.ndarray, t_limit: float, guards: list) -> bool | None:
        """Integrate from ``t_start`` to ``t_limit`` or the first guard into ``run``.

        Parameters
        ----------
        run : PhaseRun
            The phase's run so far (its segments are appended).
        t_start : float
            Start [s] (after the phase-start sample).
        y_start : ndarray
            The state there.
        t_limit : float
            The phase's time limit on the simulation clock [s].
        guards : list of Event
            The phase's guards (their names, in the compiled phase's event order).

        Returns
        -------
        bool or None
            True when the phase ended (``run`` is complete); False when Python must go on from
            ``run.t_end``, ``run.y_end`` (an empty sample interval, which the Python loop handles); None
            when nothing was done (the policy cannot tick in C in this phase).
        """
        spec = self.policy.tick_spec(self.phase)
        if spec is None or not spec.fits():
            return None
        law_phase = _law_phase(self.fast, self.kernel, spec.law, self.p, self.t_policy)
        if law_phase is None:
            return None
        fast, n = self.fast, self.fast.n
        state = np.array(self.policy.tick_state(), dtype=float)
        C = _Controller()
        C.law = ctypes.addressof(law_phase.P)
        C.held_on, C.held_off = _ptr(fast._on), _ptr(fast._off)
        C.period = spec.period
        C.dead_reckoning, C.pitch_every, C.pitch_latency = int(spec.dead_reckoning), spec.pitch_every, \
            spec.pitch_latency
        C.mocap_every, C.mocap_latency, C.depth, C.delay = spec.mocap_every, spec.mocap_latency, spec.depth, \
            spec.delay
        C.stance = int(spec.law.mode == "feedforward")
        C.noise = int(spec.noise)
        C.gyro_std, C.orient_std, C.mocap_std = spec.gyro_std, spec.orientation_std, spec.mocap_std
        C.s = _ptr(state)
        direct = self.kernel._c.direct
        names = ("theta", "omega", "x", "y")
        if direct is not None:
            for i, name in enumerate(names):
                C.src_index[i] = direct[_STATE_FIELDS.index(name)]
        else:
            C.observe = fast.lib.pointers[self.kernel._c.observe_fn.name()]
            for i, name in enumerate(names):
                C.obs_index[i] = OBSERVATION.index(name)
        n_act = fast.P.nact
        seg_points = np.zeros(_CHUNK + 2, dtype=np.intc)
        seg_steps = np.zeros(_CHUNK + 2, dtype=np.intc)
        n_seg = ctypes.c_int(0)
        t_out = ctypes.c_double(0.0)
        y_out = np.empty(n)
        y = np.ascontiguousarray(y_start, dtype=float).copy()
        t = float(t_start)
        pd = np.empty(_CHUNK + 1)
        hold_t, hold_f = np.empty(_CHUNK + 1), np.empty((_CHUNK + 1) * n_act)
        capacity = None
        dll = fast.lib.dll
        while True:
            z, at = self.policy.noise_window(4 * (_CHUNK + 1))
            z = np.ascontiguousarray(z, dtype=float)
            C.z, C.z_len, C.z_at = _ptr(z), z.size, int(at)
            C.pd_out, C.pd_len = _ptr(pd), 0
            C.hold_t, C.hold_f, C.hold_len = _ptr(hold_t), _ptr(hold_f), 0
            C.record_holds = int(self.holds is not None)
            C.max_ticks = _CHUNK
            O, a, have = fast._output(capacity)
            status = dll.sim_solve_sampled(ctypes.byref(fast.P), ctypes.addressof(C), t, float(t_limit),
                                           _ptr(y), ctypes.byref(O), _ptr(seg_points), _ptr(seg_steps),
                                           ctypes.byref(n_seg), ctypes.byref(t_out), _ptr(y_out))
            # everything out of the thread's shared buffers before the policy's code runs (it may simulate)
            self._collect(C, pd, hold_t, hold_f, n_act)
            pd_values = pd[:C.pd_len].copy()
            if status != _ERR_CAPACITY:
                self._segments(run, fast, O, a, seg_points, seg_steps, n_seg.value, t, t_limit)
            event = (O.t_event, a["y_event"].copy(), O.event) if status == _EVENT else None
            self.policy.tick_update(state, int(C.z_at), pd_values)
            if status == _ERR_CAPACITY:
                capacity = 8 * have
                continue
            if event is not None:
                run.t_end, run.y_end, run.reason = event[0], event[1], guards[event[2]].name
                return True
            if status == _OK:
                run.t_end, run.y_end, run.reason = run.t[-1][-1], run.y[-1][:, -1].copy(), "time_limit"
                return True
            if status == _ERR_STEP:
                raise RuntimeError(f"integration failed at t = {run.t[-1][-1]:.6g} s: Required step size is "
                                   "less than spacing between numbers.")
            if status == _ERR_POLICY:
                raise PolicyError(f"thrust policy {type(self.policy).__name__} returned a non-finite command in "
                                  f"the {self.phase.value} phase at t = {t_out.value:.6g} s; a policy must "
                                  "return finite thrusts [N]")
            if status in _MESSAGES:
                raise (RuntimeError if status == -4 else ValueError)(_MESSAGES[status])
            t, y = float(t_out.value), y_out.copy()
            if status == _ERR_EDGE:
                run.t_end, run.y_end = t, y
                return False
            # _PAUSED: the chunk is done (or the outputs are full): go on from the last tick

    def _collect(self, C, pd, hold_t, hold_f, n_act) -> None:
        """The call's holds (ideal motors: the forces held from each tick on)."""
        if self.holds is not None and C.hold_len:
            forces = hold_f[:C.hold_len * n_act].reshape(C.hold_len, n_act)
            self.holds.extend(zip(hold_t[:C.hold_len].tolist(), forces.tolist()))

    @staticmethod
    def _segments(run, fast, O, a, seg_points, seg_steps, n_seg: int, t_first: float, t_limit: float) -> None:
        """Append the call's segments to ``run`` as one entry (see :class:`SegmentedDense`)."""
        if n_seg == 0:
            return
        m, k = O.n_points, O.n_steps
        ts, ys = a["ts"][:m].copy(), a["ys"][:m].copy()
        dense = SegmentedDense(ts, ys, a["t0"][:k].copy(), a["t1"][:k].copy(), a["F"][:k].copy(),
                               seg_points[:n_seg].astype(np.intp), seg_steps[:n_seg].astype(np.intp))
        run.t.append(ts)  # the segments' points one after the other (each boundary twice, as the segments have it)
        run.y.append(ys.T)
        run.dense.append((float(ts[0]), float(ts[-1]), dense))


class SegmentedDense:
    """The dense output of consecutive segments, evaluated as one ``OdeSolution`` per segment would be.

    ``integrate_phase`` keeps one interpolant per sample interval and :func:`~mhrtrajopt.sim.integration.sample_phase`
    evaluates each on its closed interval, the later one winning at a shared boundary; this is that, for
    all the segments of a C call at once: a time goes to the last segment starting at or before it, then
    to that segment's step as ``OdeSolution`` finds it (``searchsorted`` from the left, clipped), and the
    step's polynomial is evaluated as :class:`~mhrtrajopt.sim.compiled.DenseSteps` (SciPy's
    ``Dop853DenseOutput``) evaluates it.

    Parameters
    ----------
    ts : ndarray, shape (m,)
        The segments' points one after the other (start, step ends; each segment's own).
    ys : ndarray, shape (m, n)
        The states there.
    t0, t1 : ndarray, shape (k,)
        Start and end of every step [s].
    F : ndarray, shape (k, 7, n)
        The dense-output coefficients of every step.
    points, steps : ndarray of int
        Where each segment's points and steps start.
    """

    def __init__(self, ts, ys, t0, t1, F, points, steps) -> None:
        self.ts, self.ys, self.t0, self.t1, self.F = ts, ys, t0, t1, F
        self.points, self.steps = points, steps
        self.ends = np.append(points[1:], ts.size)  # one past each segment's last point
        self.starts = ts[points]

    def __call__(self, t):
        t = np.asarray(t, dtype=float)
        tv = t.reshape(-1)
        seg = np.clip(np.searchsorted(self.starts, tv, side="right") - 1, 0, self.points.size - 1)
        p0, p1 = self.points[seg], self.ends[seg]
        j = np.clip(np.searchsorted(self.ts, tv, side="left"), p0, p1)  # OdeSolution's search in the segment
        local = np.clip(j - p0 - 1, 0, p1 - p0 - 2)
        step, row = self.steps[seg] + local, p0 + local
        h = self.t1[step] - self.t0[step]
        x = ((tv - self.t0[step]) / h)[:, None]
        y = np.zeros((tv.size, self.ys.shape[1]))
        F = self.F[step]
        for i in range(6, -1, -1):  # Dop853DenseOutput._call_impl
            y += F[:, i, :]
            if (6 - i) % 2 == 0:
                y *= x
            else:
                y *= 1 - x
        y += self.ys[row]
        return y[0] if t.ndim == 0 else y.T


def _law_phase(fast, kernel: PhaseKernel, law: CascadeLaw, p: np.ndarray, t_policy: float):
    """A compiled phase whose problem carries ``law`` (C reads the law, its feed-forward and command map from it)."""
    from mhrtrajopt.sim.compiled import CompiledPhase

    spec = cascade_spec(law, kernel, (-1, -1, -1, -1))  # the estimates are the law's inputs, not the state
    if spec is None:
        return None
    # the law only: no events, no integration (the tolerances are unused)
    return CompiledPhase(fast.lib, kernel, spec, [], [], p, fast._c, t_policy, False, 1.0, 1e-3, 1e-6,
                         fast._buffers)


def ticker(fast, kernel: PhaseKernel, policy: Any, phase, t_policy: float, holds: list | None,
           p: np.ndarray) -> Ticker | None:
    """A :class:`Ticker` for a sampled phase on the compiled path, or None (Python samples between segments).

    Parameters
    ----------
    fast : CompiledPhase or None
        The phase's compiled phase (``"held"``).
    kernel : PhaseKernel
        The phase.
    policy : object
        The simulation's policy.
    phase : Phase
        The policy's phase.
    t_policy : float
        Start of the policy's phase [s].
    holds : list or None
        Where the ticks' ``(time, forces)`` go (ideal motors), or None.
    p : ndarray
        The robot's parameter vector.

    Returns
    -------
    Ticker or None
    """
    if fast is None or fast.spec.kind != "held" or not offers_ticks(policy):
        return None
    return Ticker(fast, kernel, policy, phase, t_policy, holds, p)
