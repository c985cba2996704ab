"""Prescribed climbs: the constant C1, C2 or C3 schedule that climbs from one apex to another in N hops.

:func:`prescribed_climb` finds the one free parameter of a prescribed
strategy held constant over the N hops (C1, C2: ``alpha_p``; C3: the on-time
at a given ``alpha_p``) such that the N-th apex is the target height, by
bracketing and Brent's method on the simulator, and reports the climb's
``TWR_cyc`` (thrust impulse over weight and total time) and rotor electrical
energy. :func:`best_prescribed_climb` runs C1, C2 and C3 (at each given
thrust level up to the robot's ``alpha_max``, which is always included: the
optimiser's thrust limit) and picks the lowest ``TWR_cyc``.
"""

from __future__ import annotations

import functools
import math
from typing import Any, Sequence

from mhrtrajopt.roots import brentq

from mhrtrajopt.model.parameters import Robot
from mhrtrajopt.sim.simulator import SimulationOptions, simulate
from mhrtrajopt.sim.strategies import make_strategy

__all__ = ["prescribed_climb", "best_prescribed_climb", "CLIMB_OPTIONS"]

#: Simulation options of the climbs (violations recorded, not fatal: the parameter search may cross them).
CLIMB_OPTIONS = SimulationOptions(rtol=1e-8, atol=1e-8, store_time_series=False, stop_on_violation=False)
#: Highest C1/C2 ``alpha_p`` searched [-] (at 1 the thrust carries the robot away while it rises).
_ALPHA_CAP = 0.99


def _policy(robot: Robot, criterion: str, x: float, alpha_p: float | None, threshold: float):
    if criterion == "C3":
        return make_strategy("C3", robot, alpha_p=alpha_p, on_time=x)
    if criterion == "C2":
        return make_strategy("C2", robot, alpha_p=x, threshold=threshold)
    return make_strategy("C1", robot, alpha_p=x)


def _final(robot: Robot, policy, h_start: float, hops: int):
    res = simulate(robot, policy, h_start, hops, options=CLIMB_OPTIONS)
    if res.termination == "no_rebound" and res.hops[-1].phases[-1].phase == "rebound":
        return math.inf, res  # still rising at the time limit: far above any target
    if res.termination != "completed":
        return float(max(h.h_d for h in res.hops)), res
    return float(res.hops[-1].h_r), res


def prescribed_climb(robot: Robot, h_start: float, h_end: float, hops: int, criterion: str, *,
                     alpha_p: float | None = None, threshold: float = 1.0) -> dict[str, Any]:
    """The constant ``criterion`` schedule that climbs from ``h_start`` to ``h_end`` [m] in ``hops`` hops.

    Parameters
    ----------
    robot : Robot
        Robot (its motor lag and thrust limit apply).
    h_start, h_end : float
        Start and target apex heights [m].
    hops : int
        Hops of the climb (>= 1).
    criterion : {"C1", "C2", "C3"}
        Strategy. C1/C2: ``alpha_p`` is found; C3: the on-time at ``alpha_p`` (required).
    alpha_p : float, optional
        C3's thrust-to-weight [-], at most ``robot.alpha_max``.
    threshold : float
        C2 switch-off rebound speed [m/s].

    Returns
    -------
    dict
        ``criterion``, ``alpha_p`` [-], ``on_time`` [s] (C3), ``twr_cyc`` [-], ``electrical_energy`` [J],
        ``status`` ("ok", or why the climb is not possible with this strategy).
    """
    if criterion not in ("C1", "C2", "C3"):
        raise ValueError(f"criterion = {criterion!r}; valid: C1, C2, C3")
    if isinstance(hops, bool) or not isinstance(hops, int) or hops < 1:
        raise ValueError(f"hops = {hops!r} is not allowed: it must be an integer >= 1")
    if criterion == "C3" and (alpha_p is None or not 0 < alpha_p <= robot.alpha_max + 1e-12):
        raise ValueError(f"alpha_p = {alpha_p!r} is not allowed for C3: it lies in (0, alpha_max = "
                         f"{robot.alpha_max:.4g}]")
    out: dict[str, Any] = {"criterion": criterion, "alpha_p": alpha_p, "on_time": None, "twr_cyc": math.nan,
                           "electrical_energy": math.nan, "hops": hops}

    @functools.cache
    def f(x: float) -> float:
        return _final(robot, _policy(robot, criterion, x, alpha_p, threshold), h_start, hops)[0] - h_end

    lo = 0.0
    if criterion == "C3":
        hi, grow = 0.05, True
    else:
        hi, grow = min(_ALPHA_CAP, robot.alpha_max), False
    if f(lo) > 0:
        out["status"] = "the passive hops already climb higher"
        return out
    while f(hi) < 0:
        if not grow or hi > 5.0:
            out["status"] = f"{criterion} cannot climb to {h_end:g} m in {hops} hops within the thrust limit"
            return out
        lo, hi = hi, 2.0 * hi
    x = brentq(f, lo, hi, xtol=1e-7) if math.isfinite(f(hi)) else _bisect(f, lo, hi)
    policy = _policy(robot, criterion, x, alpha_p, threshold)
    h_last, res = _final(robot, policy, h_start, hops)
    done = res.completed_hops
    if res.termination != "completed" or abs(h_last - h_end) > 1e-3:
        out["status"] = f"no {criterion} climb ends at {h_end:g} m in {hops} hops (reached {h_last:.4g} m)"
        return out
    impulse = sum(h.impulse for h in done)
    t = sum(sum(h.durations.values()) for h in done)
    if criterion == "C3":
        out["on_time"] = x
    else:
        out["alpha_p"] = x
    out.update(twr_cyc=float(impulse / (robot.weight * t)),
               electrical_energy=float(sum(h.electrical_energy for h in done)), status="ok",
               violations=sorted({str(v.kind) for h in done for v in h.violations}))
    return out


def _bisect(f, lo: float, hi: float, tol: float = 1e-7) -> float:
    """Bisection for a root of the increasing ``f`` between ``lo`` (< 0) and ``hi`` (> 0, maybe inf)."""
    while hi - lo > tol * max(1.0, hi):
        mid = 0.5 * (lo + hi)
        if f(mid) < 0:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def best_prescribed_climb(robot: Robot, h_start: float, h_end: float, hops: int, *,
                          c3_alpha_p: Sequence[float] = (0.99,)) -> dict[str, Any]:
    """C1, C2 and C3 climbs (C3 at each ``c3_alpha_p`` below ``alpha_max`` and at ``alpha_max``) and the best.

    Parameters
    ----------
    robot : Robot
        The robot.
    h_start, h_end : float
        Start and target apex heights [m].
    hops : int
        Number of hops of the climb.
    c3_alpha_p : sequence of float
        C3 thrust levels [-] to try besides ``alpha_max`` (those not in ``(0, alpha_max)`` are dropped).

    Returns
    -------
    dict
        ``C1``, ``C2``, ``C3`` (the C3 climb with the lowest ``TWR_cyc`` over its thrust levels),
        ``C3_all`` (every C3 climb) and ``best`` (the lowest ``TWR_cyc`` of the three, or None).
    """
    levels = sorted({float(a) for a in c3_alpha_p if 0 < a < robot.alpha_max} | {float(robot.alpha_max)})
    c3_all = [prescribed_climb(robot, h_start, h_end, hops, "C3", alpha_p=a) for a in levels]
    ok3 = [c for c in c3_all if c["status"] == "ok"]
    c3 = min(ok3, key=lambda c: c["twr_cyc"]) if ok3 else c3_all[-1]
    out = {"C1": prescribed_climb(robot, h_start, h_end, hops, "C1"),
           "C2": prescribed_climb(robot, h_start, h_end, hops, "C2"), "C3": c3, "C3_all": c3_all}
    ok = [out[k] for k in ("C1", "C2", "C3") if out[k]["status"] == "ok"]
    out["best"] = min(ok, key=lambda c: c["twr_cyc"]) if ok else None
    return out
