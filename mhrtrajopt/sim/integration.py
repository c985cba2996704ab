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
from scipy.integrate import solve_ivp

if TYPE_CHECKING:  # pragma: no cover
    from mhrtrajopt.sim.compiled import CompiledPhase
    from mhrtrajopt.sim.simulator import SimulationOptions

__all__ = ["Event", "PhaseRun", "integrate_phase", "sample_phase"]


@dataclass
class PhaseRun:
    t: list[np.ndarray] = field(default_factory=list)
    y: list[np.ndarray] = field(default_factory=list)
    t_end: float = 0.0
    y_end: np.ndarray | None = None
    reason: str | None = None  # name of the guard/violation event that ended the phase
    limit: float = math.nan  # the phase's time limit [s]
    dense: list = field(default_factory=list)  # (t_a, t_b, dense interpolant) per segment


class Event:
    """A guard for solve_ivp with a name, direction and terminal flag."""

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
    """Uniform samples of a phase from the dense outputs (end points included), at most ``opts.max_samples``."""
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
