"""Steady states of the prescribed-thrust strategies: the apex-to-apex map and its fixed points.

One hop from an apex at foot clearance ``h`` ends at an apex ``h_r``: the
*apex map* ``h -> h_r``. A strategy holds a height when ``delta_rd = h_r / h
= 1``. This module finds

* the free parameter of a strategy that holds a given height
  (:func:`find_steady_state`: ``alpha_p`` for C1/C2, the on-time for C3 at a
  given ``alpha_p``), by a bracketing root finder on ``delta_rd - 1``;
* the fixed points of the apex map for a fixed strategy
  (:func:`equilibrium_height`) with their slope ``dh_r/dh`` (stable when
  ``|slope| < 1``);
* the band of heights a strategy can hold at all (:func:`reachable_heights`).

Motor lag and the apex thrust
-----------------------------
With a motor lag the actual thrust at an apex is a state: in a train of hops
the drop starts with the thrust left over from the previous rebound (for C1
nearly the full ``alpha_p m_T g``, which decays in the drop and softens the
landing). A single hop started with the motors off therefore differs from a
hop inside a periodic gait (by about 0.3 % in ``delta_rd`` for C1 at 1 m). By
default every hop here starts with the *periodic* apex thrust: the actual
thrust this same hop leaves at its own end apex, found by re-simulating from
the previous end thrust until the two agree to ``1e-5 m_T g`` (one extra
simulation; the map from start to end thrust contracts strongly). At a fixed
point this is exactly the periodic gait.

Cost
----
A hop costs about 20 ms. Root finding uses time-series-free simulations
(``SimulationOptions(store_time_series=False)``), a guess, a secant-expanded
bracket and :func:`scipy.optimize.brentq` with ``rtol = 1e-6``; every
simulated point is cached, so a steady state costs about 10-15 simulations.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from mhrtrajopt.roots import brentq

from mhrtrajopt.errors import Unreachable
from mhrtrajopt.steady.apex import (
    _RTOL, _XTOL, NO_SERIES_OPTIONS, ApexThrust, HopFailedError, _bracket, _check_height, _Evaluator,
    _GainsAtLowerEnd, _periodic_hop, _simulate_from,
)
from mhrtrajopt.steady.equilibrium import Equilibrium, equilibrium_height, reachable_heights, reachable_heights_of
from mhrtrajopt.model.parameters import Robot
from mhrtrajopt.sim.policy import ThrustPolicy, describe_policy
from mhrtrajopt.sim.results import HopResult, SimulationResult
from mhrtrajopt.sim.simulator import ApexState, SimulationOptions, initial_apex, simulate_hop
from mhrtrajopt.sim.strategies import Criterion, make_strategy

__all__ = [
    "ApexThrust",
    "NO_SERIES_OPTIONS",
    "HopFailedError",
    "SteadyState",
    "Equilibrium",
    "apex_map",
    "find_steady_state",
    "equilibrium_height",
    "reachable_heights",
    "reachable_heights_of",
]


def _resolve_policy(policy_or_strategy: Any) -> ThrustPolicy:
    if isinstance(policy_or_strategy, (SteadyState, Equilibrium)):
        return policy_or_strategy.policy()
    if callable(policy_or_strategy):
        return policy_or_strategy
    raise TypeError(
        "policy_or_strategy must be a thrust policy (callable as policy(phase, t, state) -> (U1, U2)) "
        f"or a SteadyState / Equilibrium, got {policy_or_strategy!r}"
    )


def apex_map(robot: Robot, policy_or_strategy: Any, h: float, options: SimulationOptions | None = None, *,
             apex_thrust: ApexThrust = "periodic") -> HopResult:
    """One hop from an apex at foot clearance ``h`` (vertical, at rest horizontally).

    Parameters
    ----------
    robot : Robot
        Robot parameters.
    policy_or_strategy : ThrustPolicy or SteadyState or Equilibrium
        The thrust policy (e.g. from :func:`~mhrtrajopt.sim.strategies.make_strategy`)
        or a result of this module (its ``policy()`` is used).
    h : float
        Foot clearance at the starting apex [m], > 0.
    options : SimulationOptions, optional
        Simulation options (default: no stored time series).
    apex_thrust : {"periodic", "settled"} or (float, float)
        Actual motor-pair thrusts at the starting apex: the hop's own end
        thrust (default, see the module docstring), the policy's settled drop
        command, or explicit values [N].

    Returns
    -------
    HopResult
        The hop; ``hop.h_r`` is the next apex height (None if the hop failed).
    """
    h = _check_height(h)
    policy = _resolve_policy(policy_or_strategy)
    opts = options or NO_SERIES_OPTIONS
    if isinstance(apex_thrust, str):
        if apex_thrust == "periodic":
            return _periodic_hop(robot, policy, h, opts)[0]
        if apex_thrust == "settled":
            return _simulate_from(robot, policy, h, initial_apex(robot, h, policy=policy).thrust, opts)[0]
        raise ValueError(f"apex_thrust = {apex_thrust!r}; valid: 'periodic', 'settled' or a pair (F12, F34) [N]")
    try:
        pair = tuple(float(v) for v in apex_thrust)
    except TypeError:
        raise ValueError(f"apex_thrust = {apex_thrust!r}; valid: 'periodic', 'settled' or a pair (F12, F34) [N]") from None
    if len(pair) != 2 or not all(math.isfinite(v) and 0.0 <= v <= robot.thrust_max_per_pair for v in pair):
        raise ValueError(f"apex_thrust = {apex_thrust!r} N: need two pair thrusts in [0, {robot.thrust_max_per_pair:g}] N")
    return _simulate_from(robot, policy, h, pair, opts)[0]


@dataclass(frozen=True)
class SteadyState:
    """A strategy parameter that holds a height (``delta_rd = 1``).

    Attributes
    ----------
    robot : Robot
        The robot.
    criterion : Criterion or None
        C1, C2 or C3 (the strategy's ``criterion``; None for a strategy without one).
    height : float
        Held apex foot clearance [m].
    parameter : str
        Name of the free parameter (``"alpha_p"`` for C1/C2, ``"on_time"`` for C3).
    value : float
        Its value [-] or [s].
    alpha_p : float
        Prescribed thrust-to-weight [-] (the value for C1/C2, the given one for C3).
    on_time : float or None
        C3 thrust duration after liftoff [s].
    threshold : float
        C2 switch-off speed [m/s] (0 for C1, nan for C3).
    delta_rd, alpha_r, twr_cyc : float
        Height ratio, mean actual rebound thrust-to-weight and cycle-mean
        thrust-to-weight of the steady hop [-].
    hop : HopResult
        The steady hop (periodic apex thrust).
    strategy : ThrustPolicy
        The strategy with the found value of its free parameter.
    apex_thrust : tuple of float
        Actual pair thrusts at the apex of the periodic gait [N].
    n_simulations : int
        Hops simulated to find it.
    thrust_in_drop, thrust_in_stance : bool
        The strategy's extra thrust phases.
    slope : float
        ``d delta_rd / d value`` at the root [1/unit of the value]: the secant through the two evaluations
        nearest it (nan when there were not two); a neighbouring search can start from it
        (``find_steady_state(..., slope=)``).
    """

    robot: Robot
    criterion: Criterion | None
    height: float
    parameter: str
    value: float
    alpha_p: float
    on_time: float | None
    threshold: float
    delta_rd: float
    alpha_r: float
    twr_cyc: float
    hop: HopResult = field(repr=False)
    strategy: ThrustPolicy = field(repr=False)
    apex_thrust: tuple[float, float] = (0.0, 0.0)
    n_simulations: int = 0
    thrust_in_drop: bool = False
    thrust_in_stance: bool = False
    slope: float = math.nan

    def policy(self) -> ThrustPolicy:
        """The strategy with the found parameter."""
        return self.strategy

    def simulate(self, hops: int = 10, options: SimulationOptions | None = None) -> SimulationResult:
        """Re-simulate the gait for ``hops`` hops from its periodic state (apex height and motor thrust).

        :func:`mhrtrajopt.sim.simulate` instead starts with the motors settled
        at the drop command (off): with a slow motor lag that first hop differs
        from the periodic one (for C1 by a few percent at 1 m), and the weakly
        stable apex map takes several hops to return to the height.

        Parameters
        ----------
        hops : int, optional
            Number of hops to simulate (>= 1); the run stops early when a hop does not complete.
        options : SimulationOptions, optional
            Simulation options (default ``SimulationOptions()``).

        Returns
        -------
        SimulationResult

        Raises
        ------
        ValueError
            ``hops`` is not an integer >= 1.
        """
        if isinstance(hops, bool) or not isinstance(hops, int) or hops < 1:
            raise ValueError(f"hops = {hops!r} is not allowed: it must be an integer >= 1")
        opts = options or SimulationOptions()
        policy = self.policy()
        apex: ApexState | None = ApexState(z=initial_apex(self.robot, self.height).z, thrust=self.apex_thrust)
        t, results = 0.0, []
        for i in range(hops):
            hop, apex = simulate_hop(self.robot, policy, apex, index=i, t0=t, options=opts)
            results.append(hop)
            if apex is None:
                break
            t += sum(hop.durations.values())
        inputs = {"drop_height": self.height, "hops": hops, "theta0": 0.0, "omega0": 0.0, "vx0": 0.0,
                  "policy": describe_policy(policy), "apex_thrust": list(self.apex_thrust), "steady_state": self.to_dict()}
        return SimulationResult(robot=self.robot, inputs=inputs, options=opts, hops=tuple(results))

    def to_dict(self) -> dict[str, Any]:
        """Inputs and results (SI) for result files."""
        return {
            "criterion": getattr(self.criterion, "value", None), "height": self.height, "parameter": self.parameter,
            "value": self.value, "alpha_p": self.alpha_p, "on_time": self.on_time, "threshold": self.threshold,
            "delta_rd": self.delta_rd, "alpha_r": self.alpha_r, "twr_cyc": self.twr_cyc,
            "apex_thrust": list(self.apex_thrust), "n_simulations": self.n_simulations,
            "policy": describe_policy(self.policy()), "robot": self.robot.to_dict(),
        }


# --------------------------------------------------------------------------
# steady state: the parameter that holds a height
# --------------------------------------------------------------------------
def find_steady_state(
    robot: Robot,
    height: float,
    criterion: "str | Criterion | ThrustPolicy",
    *,
    alpha_p: float | None = None,
    threshold: float = 1.0,
    options: SimulationOptions | None = None,
    guess: float | None = None,
    thrust_in_drop: bool = False,
    thrust_in_stance: bool = False,
    explain_unreachable: bool = True,
    slope: float | None = None,
    apex_thrust: tuple[float, float] | None = None,
) -> SteadyState:
    """The value of the strategy's free parameter that holds ``height`` (``delta_rd = 1``).

    One bracketing root finder over the strategy's
    :class:`~mhrtrajopt.sim.policy.FreeParameter` (its range and starting
    bracket), for any strategy that has one.

    Parameters
    ----------
    robot : Robot
        Robot (its motor lag applies).
    height : float
        Apex foot clearance to hold [m], > 0.
    criterion : {"C1", "C2", "C3"} or strategy
        Strategy. C1/C2: the free parameter is ``alpha_p``; C3: the on-time at the given ``alpha_p``.
        Or a strategy object with ``free_parameter(robot)`` and ``with_value(v)`` (then ``alpha_p``,
        ``threshold`` and the extra thrust phases are its own: leave those arguments at their defaults).
    alpha_p : float, optional
        C3 only (required there): prescribed thrust-to-weight [-] in ``[0, alpha_max]``.
    threshold : float
        C2 switch-off rebound speed [m/s].
    options : SimulationOptions, optional
        Simulation options (default :data:`NO_SERIES_OPTIONS`).
    guess : float, optional
        Starting value of the free parameter ([-] or [s]); e.g. a neighbour's solution in a sweep.
    thrust_in_drop, thrust_in_stance : bool
        Strategy also thrusts ``alpha_p m_T g`` in the drop / stance.
    explain_unreachable : bool
        For an unreachable height, compute the reachable range of heights for
        the error message (about 20-60 more simulations); False skips it.
    slope : float, optional
        With ``guess``: an estimate of ``d delta_rd / d value`` near the root (e.g. the
        :attr:`SteadyState.slope` of a neighbour's solution); the first step from the guess is then
        the Newton step, which saves about one simulation per search in a smooth sweep. The root
        is the same to the search's tolerance (``1e-6`` relative) with or without it.
    apex_thrust : (float, float), optional
        With ``guess``: the pair thrusts at the apex of the periodic hop at ``guess`` [N] (e.g. a
        neighbour's :attr:`SteadyState.apex_thrust`, scaled to this robot's weight); the first hop of
        the search starts from them instead of the settled thrust, which saves the periodic hop's second
        simulation where the motors lag. The periodic thrust is the same to its tolerance (``1e-5 m_T g``).

    Returns
    -------
    SteadyState

    Raises
    ------
    Unreachable
        No value of the free parameter holds the height (the message names strategy and height, and the
        reachable range with ``explain_unreachable``); ``details`` holds the range searched.
    ValueError
        Unknown criterion, C0 (no free parameter), a bad ``alpha_p``, ``guess`` or ``height``.
    """
    strategy = _strategy_to_hold(robot, criterion, alpha_p, threshold, thrust_in_drop, thrust_in_stance)
    h = _check_height(height, "height")
    return _hold(robot, h, strategy, options or NO_SERIES_OPTIONS, guess, explain_unreachable, slope, apex_thrust)


def _strategy_to_hold(robot: Robot, criterion: Any, alpha_p: float | None, threshold: float,
                      thrust_in_drop: bool, thrust_in_stance: bool) -> ThrustPolicy:
    """The strategy whose free parameter :func:`find_steady_state` varies (its value still a placeholder)."""
    if not isinstance(criterion, (str, Criterion)) and callable(getattr(criterion, "free_parameter", None)):
        if alpha_p is not None or threshold != 1.0 or thrust_in_drop or thrust_in_stance:
            raise ValueError("alpha_p, threshold, thrust_in_drop and thrust_in_stance belong to the strategy object "
                             f"{describe_policy(criterion)}: leave them at their defaults")
        if criterion.free_parameter(robot) is None:
            raise ValueError(f"the strategy {describe_policy(criterion)} has no free parameter and cannot hold a height")
        return criterion
    crit = Criterion.parse(criterion)
    extra = {"thrust_in_drop": thrust_in_drop, "thrust_in_stance": thrust_in_stance}
    # the free parameter's value is set by with_value(); 0 stands in for it (and for alpha_p until it is checked)
    probe = make_strategy(crit, robot, alpha_p=0.0, threshold=threshold, on_time=0.0, **extra)
    param = probe.free_parameter(robot)
    if param is None:
        valid = [c.value for c in Criterion if make_strategy(c, robot, on_time=0.0).free_parameter(robot) is not None]
        raise ValueError(f"criterion {crit.value} ({type(probe).__name__}) has no free parameter and cannot hold a "
                         f"height; valid criteria for a steady state: {', '.join(valid)}")
    if param.name == "alpha_p":
        if alpha_p is not None:
            raise ValueError(f"alpha_p is the free parameter of {crit.value}: leave it None "
                             "(give a starting value with guess=)")
        return probe
    if alpha_p is None:
        raise ValueError(f"criterion {crit.value} needs alpha_p (its free parameter is {param.name} [{param.unit}] "
                         "at that alpha_p)")
    return make_strategy(crit, robot, alpha_p=alpha_p, threshold=threshold, on_time=0.0, **extra)


def _hold(robot: Robot, h: float, strategy: ThrustPolicy, opts: SimulationOptions, guess: float | None,
          explain_unreachable: bool, slope: float | None = None,
          apex_thrust: tuple[float, float] | None = None) -> SteadyState:
    """The root of ``delta_rd - 1`` over the free parameter of ``strategy`` at height ``h``."""
    param = strategy.free_parameter(robot)
    ev = _Evaluator(robot, h, strategy.with_value, opts, scale_thrust_with_x=param.scales_thrust)
    x0 = param.start if guess is None else param.check(float(guess), "guess")
    if guess is not None and apex_thrust is not None:
        ev.last = (x0, (float(apex_thrust[0]), float(apex_thrust[1])))
    step = param.step if guess is None else max(0.01 * x0, 1e-4)
    hi, saturated = param.upper, None
    if param.duration_of is not None:  # a duration: no phase runs past max_phase_time, nor past its own end
        hi = min(hi, opts.max_phase_time)
        phase = param.duration_of.value

        def saturated(x: float) -> bool:  # the value covers its phase: more of it changes nothing
            hop = ev.cache[float(x)][1]
            return hop.completed and x >= hop.durations[phase]

    details = {"height_m": h, "strategy": describe_policy(strategy), "parameter": param.describe()}
    try:
        a, b = _bracket(ev, param.lower, hi, x0, step, hi_is_limit=saturated,
                        slope=None if guess is None else slope)
    except _GainsAtLowerEnd:
        raise Unreachable(
            f"height {h:g} m cannot be held with {describe_policy(strategy.with_value(param.lower))}: even "
            f"{param.name} = {param.lower:g} [{param.unit}] gives delta_rd = {ev(param.lower) + 1:.4g} > 1",
            {**details, "limit": param.lower, "delta_rd_at_limit": ev(param.lower) + 1}) from None
    if a is None:
        delta = ev(b) + 1
        lo_hi = _reachable_text(robot, param.strongest, opts) if explain_unreachable else ""
        text = (param.unreachable.format(height=h, delta_rd=delta, limit=b) if param.unreachable else
                f"height {h:g} m cannot be held with {describe_policy(strategy)}: even {param.name} = {b:.4g} "
                f"[{param.unit}] gives delta_rd = {delta:.4g} < 1.")
        raise Unreachable(text + " " + lo_hi, {**details, "limit": b, "delta_rd_at_limit": delta})
    root = a if a == b else brentq(ev.finite, a, b, xtol=_XTOL, rtol=_RTOL)
    ev(root)
    _, hop, thrust = ev.cache[float(root)]
    policy = strategy.with_value(float(root))
    return SteadyState(
        robot=robot, criterion=getattr(policy, "criterion", None), height=h, parameter=param.name,
        value=float(root), alpha_p=float(getattr(policy, "alpha_p", math.nan)), on_time=getattr(policy, "on_time", None),
        threshold=float(getattr(policy, "threshold", math.nan)), delta_rd=hop.delta_rd, alpha_r=hop.alpha_r,
        twr_cyc=hop.twr_cyc, hop=hop, strategy=policy, apex_thrust=tuple(thrust), n_simulations=ev.n_sims,
        thrust_in_drop=bool(getattr(policy, "thrust_in_drop", False)),
        thrust_in_stance=bool(getattr(policy, "thrust_in_stance", False)), slope=_slope_at(ev, float(root)),
    )


def _slope_at(ev: _Evaluator, root: float) -> float:
    """``d f / d x`` at ``root``: the secant through the two finite evaluations nearest it (nan: fewer)."""
    near = sorted((abs(x - root), x, v[0]) for x, v in ev.cache.items() if math.isfinite(v[0]))[:2]
    if len(near) < 2 or near[0][1] == near[1][1]:
        return math.nan
    (_, x1, f1), (_, x2, f2) = near
    return (f2 - f1) / (x2 - x1)


def _reachable_text(robot: Robot, strongest: ThrustPolicy | None, opts: SimulationOptions) -> str:
    if strongest is None:
        return ""
    try:
        lo, hi = reachable_heights_of(robot, strongest, options=opts)
    except (Unreachable, ValueError) as err:
        return f"(no height can be held there: {err})"
    low = f"{lo:.4g} m" if lo is not None else "0.05 m (the lowest height searched)"
    high = "40 m (the highest height searched)" if math.isinf(hi) else f"{hi:.4g} m"
    d = describe_policy(strongest)
    return (f"At alpha_p = {100 * d.get('alpha_p', math.nan):.4g} % {d.get('strategy')} gains height (delta_rd >= 1) "
            f"from {low} to {high}: the reachable heights are about [{low}, {high}].")
