"""Fixed points of the apex-to-apex map ``h -> h_r`` for a fixed strategy, and reachable heights.

See :mod:`mhrtrajopt.steady.steady_state` (which re-exports these names)
for the apex map and the periodic apex thrust.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from mhrtrajopt.roots import brentq

from mhrtrajopt.errors import Unreachable
from mhrtrajopt.steady.apex import (
    _RTOL, _XTOL, NO_SERIES_OPTIONS, HopFailedError, _check_height, _periodic_hop, _residual,
)
from mhrtrajopt.model.parameters import Robot
from mhrtrajopt.sim.policy import ThrustPolicy, describe_policy
from mhrtrajopt.sim.results import HopResult
from mhrtrajopt.sim.simulator import SimulationOptions
from mhrtrajopt.sim.strategies import Criterion, make_strategy

__all__ = ["Equilibrium", "equilibrium_height", "reachable_heights", "reachable_heights_of"]


@dataclass(frozen=True)
class Equilibrium:
    """A fixed point of the apex map ``h -> h_r`` for a fixed strategy.

    Attributes
    ----------
    robot : Robot
        The robot.
    criterion : Criterion or None
        The strategy's criterion.
    alpha_p : float
        Prescribed thrust-to-weight [-].
    on_time : float or None
        C3 thrust duration [s].
    threshold : float
        Rebound speed at which the thrust switches off [m/s] (0 for C1, nan without one).
    height : float
        Fixed-point apex foot clearance [m].
    slope : float
        ``dh_r/dh`` at the fixed point [-] (central finite difference).
    stable : bool
        ``|slope| < 1``.
    alpha_r, twr_cyc, delta_rd : float
        Metrics of the hop at the fixed point [-].
    hop : HopResult
        The hop at the fixed point.
    strategy : ThrustPolicy
        The fixed strategy.
    fixed_points : tuple of (float, float)
        Every fixed point found in the bounds as ``(height [m], slope [-])``, lowest first.
    """

    robot: Robot
    criterion: Criterion | None
    alpha_p: float
    on_time: float | None
    threshold: float
    height: float
    slope: float
    stable: bool
    alpha_r: float
    twr_cyc: float
    delta_rd: float
    hop: HopResult = field(repr=False)
    strategy: ThrustPolicy = field(repr=False)
    fixed_points: tuple[tuple[float, float], ...] = ()

    def policy(self) -> ThrustPolicy:
        """The strategy of this equilibrium."""
        return self.strategy

    def to_dict(self) -> dict[str, Any]:
        """Inputs and results (SI) for result files."""
        return {
            "criterion": getattr(self.criterion, "value", None), "alpha_p": self.alpha_p, "on_time": self.on_time,
            "threshold": self.threshold, "height": self.height, "slope": self.slope, "stable": self.stable,
            "alpha_r": self.alpha_r, "twr_cyc": self.twr_cyc, "delta_rd": self.delta_rd,
            "fixed_points": [list(p) for p in self.fixed_points], "robot": self.robot.to_dict(),
        }


# --------------------------------------------------------------------------
# equilibrium height: fixed point of the apex map
# --------------------------------------------------------------------------
def _scan_grid(lo: float, hi: float) -> np.ndarray:
    """Heights [m] of the coarse scan for brackets: geometric, at most a factor 1.6 apart, at least 5."""
    return np.geomspace(lo, hi, max(4, int(math.ceil(math.log(hi / lo) / math.log(1.6)))) + 1)


def _clipped(g):
    """``g`` (log height ratio) clipped to +-50 so a root finder never sees inf."""
    return lambda h: float(np.clip(g(h), -50.0, 50.0))


class _FailedHop(Exception):
    """A trial hop of the root finder failed (``g`` is nan there)."""


def _scan(g, lo: float, hi: float, refine: int = 4) -> list[tuple[float, float]]:
    """``(h, g(h))`` on the scan grid, refined next to failed hops; the failed points are left out.

    Between a grid point whose hop failed and a valid neighbour the interval is
    halved (geometrically) ``refine`` times, keeping the valid points found, so a
    fixed point next to a region of failed hops still gets a bracket.
    """
    grid = _scan_grid(lo, hi)
    pts = [(float(h), g(h)) for h in grid]
    extra = []
    for (a, va), (b, vb) in zip(pts, pts[1:]):
        if math.isnan(va) == math.isnan(vb):
            continue
        good, bad = (a, b) if not math.isnan(va) else (b, a)
        for _ in range(refine):
            m = math.sqrt(good * bad)
            vm = g(m)
            if math.isnan(vm):
                bad = m
            else:
                extra.append((m, vm))
                good = m
    return sorted((h, v) for h, v in pts + extra if not math.isnan(v))


def _root(g, a: float, b: float) -> float | None:
    """A root of ``g`` in the bracket ``[a, b]`` that survives failed trial hops (None if every probe fails).

    Brent's method first; if it steps onto a failed hop, a bisection in log-height that, at a
    failed midpoint, tries the quarter points instead, keeping a valid bracket throughout.
    """
    finite = _clipped(g)

    def strict(h: float) -> float:
        v = finite(h)
        if math.isnan(v):
            raise _FailedHop(h)
        return v

    try:
        return float(brentq(strict, a, b, xtol=_XTOL, rtol=_RTOL))
    except _FailedHop:
        pass
    fa, fb = finite(a), finite(b)
    for _ in range(200):
        if b - a <= _XTOL + _RTOL * b:
            return 0.5 * (a + b)
        for w in (0.5, 0.25, 0.75):
            m = math.exp((1 - w) * math.log(a) + w * math.log(b))
            fm = finite(m)
            if not math.isnan(fm):
                break
        else:
            return None
        if fm == 0.0:
            return m
        if (fm > 0) == (fa > 0):
            a, fa = m, fm
        else:
            b, fb = m, fm
    return 0.5 * (a + b)


def _map_evaluator(robot: Robot, policy: ThrustPolicy, opts: SimulationOptions):
    cache: dict[float, tuple[float, HopResult | None]] = {}
    last: list[tuple[float, float]] = []

    def g(h: float) -> float:
        """``log(delta_rd)`` at ``h`` (+inf: flyaway, nan: the hop failed, -inf: hopping stopped)."""
        h = float(h)
        if h not in cache:
            hop, thrust, _ = _periodic_hop(robot, policy, h, opts, last[-1] if last else None)
            try:
                r = _residual(hop, policy)
            except HopFailedError:
                cache[h] = (math.nan, hop)
                return math.nan
            if hop.completed:
                last.append(thrust)
                cache[h] = (math.log(hop.delta_rd), hop)
            else:
                cache[h] = (math.inf if r > 0 else -math.inf, hop)
        return cache[h][0]

    return g, cache


def equilibrium_height(
    robot: Robot,
    criterion: "str | Criterion",
    alpha_p: float,
    *,
    on_time: float | None = None,
    threshold: float = 1.0,
    h_bounds: tuple[float, float] = (0.05, 40.0),
    h_guess: float | None = None,
    options: SimulationOptions | None = None,
) -> Equilibrium:
    """The stable fixed point of the apex map ``h -> h_r`` for a fixed strategy.

    Parameters
    ----------
    robot : Robot
        Robot.
    criterion : {"C0", "C1", "C2", "C3"}
        Strategy (C0 has no positive fixed point: it raises).
    alpha_p : float
        Prescribed thrust-to-weight [-] in ``[0, alpha_max]``.
    on_time : float, optional
        C3 thrust duration after liftoff [s] (required for C3).
    threshold : float
        C2 switch-off speed [m/s].
    h_bounds : (float, float)
        Search interval of apex heights [m].
    h_guess : float, optional
        A height near the expected fixed point [m]: the search starts there
        and stops at the first stable fixed point (a cheaper local search);
        without it the whole interval is scanned on a geometric grid.
    options : SimulationOptions, optional
        Simulation options (default :data:`NO_SERIES_OPTIONS`).

    Returns
    -------
    Equilibrium
        The stable fixed point (the lowest one if several), or, when the map
        has only unstable fixed points in the bounds, the lowest of those
        (``stable`` False). ``fixed_points`` lists all found.

    Raises
    ------
    Unreachable
        No (valid) fixed point in ``h_bounds``: no height there is held (the message gives ``delta_rd`` at
        the bounds).
    ValueError
        Bad input (criterion, ``alpha_p``, ``on_time``, ``h_bounds``, ``h_guess``).
    """
    policy = make_strategy(Criterion.parse(criterion), robot, alpha_p=alpha_p, threshold=threshold, on_time=on_time)
    lo, hi = (float(v) for v in h_bounds)
    if not (0 < lo < hi and math.isfinite(hi)):
        raise ValueError(f"h_bounds = {h_bounds!r} m is not allowed: need 0 < low < high, finite")
    opts = options or NO_SERIES_OPTIONS
    g, cache = _map_evaluator(robot, policy, opts)
    brackets: list[tuple[float, float]] = []
    if h_guess is not None:
        h0 = min(max(_check_height(h_guess, "h_guess"), lo), hi)
        brackets = _local_stable_bracket(g, h0, lo, hi)
    if not brackets:
        grid = _scan_grid(lo, hi)
        pts = _scan(g, lo, hi)
        brackets = [(a, b) for (a, va), (b, vb) in zip(pts, pts[1:]) if (va > 0) != (vb > 0) and va != 0]
        if not brackets:
            described = ", ".join(f"{h:.3g} m: {math.exp(v):.3g}" for h, v in pts[:: max(1, len(pts) // 6)])
            failed = [f"{h:.3g}" for h in grid if math.isnan(g(h))]
            raise Unreachable(
                f"no fixed point of the apex map in h_bounds = [{lo:g}, {hi:g}] m for {describe_policy(policy)}: "
                f"delta_rd stays {'above' if pts and pts[0][1] > 0 else 'below'} 1 (delta_rd at {described})"
                + (f"; hops failed at h = {', '.join(failed)} m" if failed else ""),
                {"h_bounds_m": [lo, hi], "strategy": describe_policy(policy),
                 "delta_rd": [[h, math.exp(v)] for h, v in pts], "failed_heights_m": [float(f) for f in failed]},
            )
    fixed: list[tuple[float, float, HopResult]] = []
    for a, b in brackets:
        h_star = _root(g, a, b)
        if h_star is None:  # every probe of the bracket failed: no valid fixed point there
            continue
        if math.isnan(g(h_star)):
            continue
        hop = cache[float(h_star)][1]
        slope = _map_slope(g, cache, h_star)
        fixed.append((float(h_star), slope, hop))
    if not fixed:
        raise Unreachable(f"no valid fixed point of the apex map in h_bounds = [{lo:g}, {hi:g}] m for "
                          f"{describe_policy(policy)}: the hops failed at every probe of the brackets {brackets}",
                          {"h_bounds_m": [lo, hi], "strategy": describe_policy(policy),
                           "brackets_m": [list(b) for b in brackets]})
    fixed.sort(key=lambda item: item[0])
    stable = [item for item in fixed if abs(item[1]) < 1.0]
    h_star, slope, hop = (stable or fixed)[0]
    return Equilibrium(
        robot=robot, criterion=getattr(policy, "criterion", None), alpha_p=float(getattr(policy, "alpha_p", 0.0)),
        on_time=on_time, threshold=float(getattr(policy, "threshold", math.nan)),
        height=h_star, slope=slope, stable=abs(slope) < 1.0, alpha_r=hop.alpha_r, twr_cyc=hop.twr_cyc,
        delta_rd=hop.delta_rd, hop=hop, fixed_points=tuple((h, s) for h, s, _ in fixed), strategy=policy,
    )


def _local_stable_bracket(g, h0: float, lo: float, hi: float) -> list[tuple[float, float]]:
    """Walk from ``h0`` in the direction of the map (up while delta_rd > 1) to a stable crossing."""
    v0 = g(h0)
    if math.isnan(v0) or math.isinf(v0):
        return []
    factor = 1.25
    h, v = h0, v0
    for _ in range(40):
        h_next = min(h * factor, hi) if v > 0 else max(h / factor, lo)
        if h_next == h:
            return []
        v_next = g(h_next)
        for _ in range(3):  # a failed hop: step less far before giving up (the full scan takes over)
            if not math.isnan(v_next):
                break
            h_next = math.sqrt(h * h_next)
            v_next = g(h_next)
        if math.isnan(v_next):
            return []
        if (v > 0) != (v_next > 0):
            a, b = sorted((h, h_next))
            # stable crossing: above 1 below the point, below 1 above it
            return [(a, b)] if g(a) > 0 else []
        h, v = h_next, v_next
    return []


def _map_slope(g, cache, h_star: float, rel: float = 1e-4) -> float:
    """``dh_r/dh`` at ``h_star`` by a central difference of ``h_r = h exp(g(h))``."""
    hs = (h_star * (1 - rel), h_star * (1 + rel))
    values = [g(h) for h in hs]
    if not all(math.isfinite(v) for v in values):
        return math.nan
    h_r = [h * math.exp(v) for h, v in zip(hs, values)]
    return (h_r[1] - h_r[0]) / (hs[1] - hs[0])


def reachable_heights(robot: Robot, criterion: "str | Criterion", alpha_p: float, *, threshold: float = 1.0,
                      on_time: float | None = None, h_bounds: tuple[float, float] = (0.05, 40.0),
                      options: SimulationOptions | None = None) -> tuple[float | None, float]:
    """The band of heights where the strategy at ``alpha_p`` gains height (``delta_rd >= 1``).

    Any height inside the band can be held with a parameter at or below the
    given one (``delta_rd`` grows with the parameter), so for C1/C2 at
    ``alpha_max`` (or C3 over the whole rebound, i.e. C1 at its ``alpha_p``)
    this is the range of holdable heights. A pure function of its arguments:
    for an immutable robot the result is cached (an error message, a verification
    and a map's failing cases ask for the same range again).

    Parameters
    ----------
    robot : Robot
        The robot.
    criterion : str or Criterion
        The strategy (``C1``, ``C2``, ``C3``, ...).
    alpha_p : float
        Prescribed thrust-to-weight [-].
    threshold : float
        C2 switch-off speed [m/s].
    on_time : float, optional
        C3 thrust duration after liftoff [s].
    h_bounds : (float, float)
        The heights searched [m].
    options : SimulationOptions, optional
        Simulation options (default ``NO_SERIES_OPTIONS``).

    Returns
    -------
    (float or None, float)
        Lower end (None if the map gains height down to ``h_bounds[0]``) and
        upper end (``inf`` if it still gains height at ``h_bounds[1]``) [m].

    Raises
    ------
    Unreachable
        The map loses height everywhere in ``h_bounds``.
    ValueError
        Bad input (criterion, ``alpha_p``, ``on_time``).
    """
    policy = make_strategy(Criterion.parse(criterion), robot, alpha_p=float(alpha_p), threshold=threshold,
                           on_time=on_time)
    return reachable_heights_of(robot, policy, h_bounds=h_bounds, options=options)


def reachable_heights_of(robot: Robot, policy: ThrustPolicy, *, h_bounds: tuple[float, float] = (0.05, 40.0),
                         options: SimulationOptions | None = None) -> tuple[float | None, float]:
    """:func:`reachable_heights` of a strategy object (e.g. a free parameter's ``strongest``).

    Parameters
    ----------
    robot : Robot
        The robot.
    policy : ThrustPolicy
        The fixed strategy (cached when it and the robot are immutable values).
    h_bounds : (float, float)
        The heights searched [m].
    options : SimulationOptions, optional
        Simulation options (default ``NO_SERIES_OPTIONS``).

    Returns
    -------
    (float or None, float)
        Lower end (None if the map gains height down to ``h_bounds[0]``) and
        upper end (``inf`` if it still gains height at ``h_bounds[1]``) [m].

    Raises
    ------
    Unreachable
        The map loses height everywhere in ``h_bounds``.
    """
    lo, hi = (float(v) for v in h_bounds)
    key = (robot, policy, lo, hi, options or NO_SERIES_OPTIONS)
    try:
        hash(key)
    except TypeError:  # a robot or policy that is not an immutable value: not cached
        return _reachable_heights(*key)
    return _cached_reachable_heights(*key)


def _reachable_heights(robot: Robot, policy: ThrustPolicy, lo: float, hi: float,
                       options: SimulationOptions) -> tuple[float | None, float]:
    g, _ = _map_evaluator(robot, policy, options)
    pts = _scan(g, lo, hi)
    gaining = [h for h, v in pts if v >= 0]
    if not gaining:
        raise Unreachable(f"{describe_policy(policy)} loses height (delta_rd < 1) at every height in "
                          f"[{lo:g}, {hi:g}] m", {"h_bounds_m": [lo, hi], "strategy": describe_policy(policy)})
    finite = _clipped(g)
    low: float | None = None
    high = math.inf
    i_first = next(i for i, (h, v) in enumerate(pts) if v >= 0)
    if i_first > 0:
        low = float(brentq(finite, pts[i_first - 1][0], pts[i_first][0], xtol=_XTOL, rtol=1e-4))
    later = [i for i in range(i_first, len(pts) - 1) if pts[i][1] >= 0 > pts[i + 1][1]]
    if later:
        i = later[0]
        high = float(brentq(finite, pts[i][0], pts[i + 1][0], xtol=_XTOL, rtol=1e-4))
    return low, high


#: :func:`reachable_heights_of` of immutable inputs, computed once (an error message and a map's failing cases
#: ask for the same robot's range again)
_cached_reachable_heights = functools.lru_cache(maxsize=256)(_reachable_heights)
