"""Integration of one phase of a hybrid system with SciPy, its guards and policy switches.

A phase is integrated with :func:`scipy.integrate.solve_ivp` until one of its
guards (transition guards and the model's path checks, :class:`Event`)
falls through zero, or its time limit passes. Policy switching surfaces are
resolved exactly by restarting the integrator on the other side, and a
sampled policy's clock stops the integrator at every sample instant. The
dense outputs of the segments give the phase's uniform samples.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Callable

import numpy as np

if TYPE_CHECKING:  # pragma: no cover
    from mhrtrajopt.sim.compiled import CompiledPhase
    from mhrtrajopt.sim.compiled_sampled import Ticker
    from mhrtrajopt.sim.simulator import SimulationOptions

__all__ = ["Event", "PhaseRun", "integrate_phase", "sample_phase"]


@dataclass
class PhaseRun:
    """What integrating one phase gave: per-segment outputs, the end and why it came.

    Parameters
    ----------
    t, y : list of ndarray
        Each segment's output times [s] and states (``n x m``).
    t_end : float
        End of the phase [s].
    y_end : ndarray or None
        The state at the end.
    reason : str or None
        The event that ended the phase (a guard's or check's name, ``"time_limit"``).
    limit : float
        The phase's time limit [s].
    dense : list of tuple
        ``(t_a, t_b, interpolant)`` per segment.
    """

    t: list[np.ndarray] = field(default_factory=list)
    y: list[np.ndarray] = field(default_factory=list)
    t_end: float = 0.0
    y_end: np.ndarray | None = None
    reason: str | None = None  # name of the guard/violation event that ended the phase
    limit: float = math.nan  # the phase's time limit [s]
    dense: list = field(default_factory=list)  # (t_a, t_b, dense interpolant) per segment


class Event:
    """A terminal event for solve_ivp with a name, a direction and a shift.

    Parameters
    ----------
    name : str
        The event's name (a transition, a violation kind, ``switch<i>``).
    fun : callable
        ``fun(t, y) -> float``: the event function (it fires crossing 0).
    direction : float
        ``-1``: falling only, ``+1``: rising only, ``0``: either way.
    shift : float, optional
        Added to ``fun`` (a just-crossed switch is shifted so it does not fire again at once).
    """

    def __init__(self, name: str, fun: Callable[[float, np.ndarray], float], direction: float, shift: float = 0.0):
        self.name = name
        self.fun = fun
        self.direction = direction
        self.terminal = True
        self.shift = shift

    def __call__(self, t: float, y: np.ndarray) -> float:
        return self.fun(t, y) + self.shift


def integrate_phase(
    rhs: Callable[[float, np.ndarray], np.ndarray],
    y0: np.ndarray,
    t0: float,
    guards: list[Event],
    switches: list[Event],
    opts: "SimulationOptions",
    sampler: tuple[float, Callable[[float, np.ndarray], None]] | None = None,
    derived_limit: Callable[[], float] | None = None,
    compiled: "CompiledPhase | None" = None,
    ticker: "Ticker | None" = None,
) -> PhaseRun:
    """Integrate until a guard fires (or the time limit), restarting at policy switches.

    With ``sampler = (period, sample)`` the integration also stops at every
    multiple of ``period`` (a global controller clock) and calls
    ``sample(t, y)`` there and at the phase start, so a sampled policy can
    update its held command between smooth segments. ``derived_limit()`` is
    the phase's derived time limit [s], asked after the phase-start sample
    (``opts.max_phase_time`` replaces it when finite); it is kept in
    ``run.limit``. With ``compiled`` (a :class:`~mhrtrajopt.sim.compiled.CompiledPhase`
    whose events are ``guards + switches`` in order) the segments run in C
    (SciPy's DOP853 transcribed); ``rhs`` and the events are then only called
    where the phase logic needs them (the side of a crossed switch).

    Parameters
    ----------
    rhs : callable
        ``rhs(t, y) -> dy/dt``: the phase's right-hand side (the SciPy path).
    y0 : ndarray
        The state at the phase start (mechanics, actuator forces, quadratures).
    t0 : float
        Phase start [s] on the simulation clock.
    guards : list of Event
        Terminal events that end the phase (transition guards, then path checks), falling through 0.
    switches : list of Event
        The policy's switching surfaces (either direction): the integrator restarts there.
    opts : SimulationOptions
        Integrator method, tolerances and the fixed phase time limit.
    sampler : tuple of (float, callable), optional
        ``(period [s], sample(t, y))`` of a sampled policy.
    derived_limit : callable, optional
        ``derived_limit() -> float``: the phase's derived time limit [s] (None: no limit but
        ``opts.max_phase_time``).
    compiled : CompiledPhase, optional
        The phase in C (events ``guards + switches`` in order), or None for SciPy.
    ticker : Ticker, optional
        With ``compiled`` and ``sampler``: runs the sample intervals and the policy's control ticks in C
        after the phase-start sample (:mod:`mhrtrajopt.sim.compiled_sampled`); ``ticker(run, t, y, t_limit,
        guards)`` returns True (the phase ended), False (go on from ``run.t_end``) or None (nothing done).

    Returns
    -------
    PhaseRun
        The segments' outputs and dense interpolants, the end time and state, and why it ended
        (``reason``: a guard's name or ``"time_limit"``).

    Raises
    ------
    RuntimeError
        The integrator failed (step size underflow).
    """
    run = PhaseRun()
    t_start, y_start = t0, np.asarray(y0, dtype=float)
    just_fired: dict[str, float] = {}
    g0 = compiled.events(t_start, y_start) if compiled is not None else None
    for i, ev in enumerate(guards):  # a guard already past at the start fires at once (e.g. F_y < 0 at touchdown)
        if ev.direction * (g0[i] if g0 is not None else ev(t_start, y_start)) > 1e-12:
            run.t, run.y = [np.array([t_start])], [y_start[:, None]]
            run.t_end, run.y_end, run.reason = t_start, y_start, ev.name
            return run
    if sampler is not None:
        sampler[1](t_start, y_start)
    run.limit = opts.phase_time_limit(derived_limit() if derived_limit is not None else math.inf)
    t_limit = t0 + run.limit
    if ticker is not None:  # the sample intervals and the controller's ticks in C
        done = ticker(run, t_start, y_start, t_limit, guards)
        if done:
            return run
        if done is not None:  # an empty sample interval: the loop below goes on from there
            t_start, y_start = run.t_end, run.y_end
    while True:
        active_switches = [
            Event(ev.name, ev.fun, ev.direction, shift=just_fired.get(ev.name, 0.0)) for ev in switches
        ]
        events = guards + active_switches
        t_seg = t_limit
        if sampler is not None:
            period = sampler[0]
            t_seg = min(t_limit, (math.floor(t_start / period + 1e-9) + 1) * period)
        if compiled is not None and t_seg > t_start:
            sol = compiled.solve(t_start, t_seg, y_start, [ev.shift for ev in active_switches])
        else:
            from scipy.integrate import solve_ivp  # the SciPy path only: importing it costs 0.5 s

            sol = solve_ivp(
                rhs, (t_start, t_seg), y_start, method=opts.method, rtol=opts.rtol, atol=opts.atol,
                events=events, dense_output=True,
            )
        if sol.status == -1:
            raise RuntimeError(f"integration failed at t = {sol.t[-1]:.6g} s: {sol.message}")
        fired = [(sol.t_events[i][0], i) for i in range(len(events)) if len(sol.t_events[i])]
        t_stop = sol.t[-1]
        y_stop = sol.y[:, -1]
        run.t.append(sol.t)
        run.y.append(sol.y)
        run.dense.append((t_start, t_stop, sol.sol))
        if not fired and t_seg < t_limit:  # a controller sample instant
            sampler[1](t_stop, y_stop)
            t_start, y_start, just_fired = t_stop, y_stop, {}
            continue
        if not fired:  # reached the time limit
            run.t_end, run.y_end, run.reason = t_stop, y_stop, "time_limit"
            return run
        t_ev, i_ev = min(fired)
        ev = events[i_ev]
        if ev in guards:
            run.t_end, run.y_end, run.reason = t_ev, sol.y_events[i_ev][0], ev.name
            return run
        # a policy switch: restart on the other side, with the just-crossed surface
        # shifted a hair towards the side it crossed to, so it cannot fire again at once
        t_before = max(t_start, t_ev - 1e-6 * max(t_ev - t_start, 1e-12))
        side_before = np.sign(ev.fun(t_before, sol.sol(t_before)))
        just_fired = {ev.name: -1e-9 * (side_before if side_before != 0 else -np.sign(ev.direction or 1.0))}
        t_start, y_start = t_ev, sol.y_events[i_ev][0]


def sample_phase(run: PhaseRun, t0: float, t1: float, opts: "SimulationOptions") -> tuple[np.ndarray, np.ndarray]:
    """Uniform samples of a phase from the dense outputs (end points included), at most ``opts.max_samples``.

    Parameters
    ----------
    run : PhaseRun
        The integrated phase.
    t0, t1 : float
        Phase start and end [s].
    opts : SimulationOptions
        ``output_dt`` [s], ``min_samples`` and ``max_samples``.

    Returns
    -------
    ts : ndarray, shape (K,)
        Sample times [s].
    ys : ndarray, shape (n, K)
        The states there (the last column is ``run.y_end``).
    """
    n = max(opts.min_samples, min(int(math.ceil((t1 - t0) / opts.output_dt)) + 1, opts.max_samples))
    ts = np.linspace(t0, t1, n)
    ys = np.empty((run.y_end.size, n))
    for a, b, dense in run.dense:
        mask = (ts >= a) & (ts <= b)
        if mask.any():
            ys[:, mask] = dense(ts[mask])
    ys[:, -1] = run.y_end
    return ts, ys


# --------------------------------------------------------------------------
# One hop
# --------------------------------------------------------------------------
