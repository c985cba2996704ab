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

from scipy.optimize import brentq

from mhrtrajopt.steady.apex import (
    _RTOL, _XTOL, NO_SERIES_OPTIONS, ApexThrust, HopFailedError, _bracket, _check_height, _Evaluator,
    _periodic_hop, _simulate_from,
)
from mhrtrajopt.steady.equilibrium import Equilibrium, equilibrium_height, reachable_heights
from mhrtrajopt.model.parameters import Robot
from mhrtrajopt.sim.policy import ThrustPolicy, describe_policy
from mhrtrajopt.sim.results import HopResult, SimulationResult
from mhrtrajopt.sim.simulator import ApexState, SimulationOptions, initial_apex, simulate_hop
from mhrtrajopt.sim.strategies import Criterion, check_alpha_p, make_strategy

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
    criterion : Criterion
        C1, C2 or C3.
    height : float
        Held apex foot clearance [m].
    parameter : {"alpha_p", "on_time"}
        Name of the free parameter.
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
    apex_thrust : tuple of float
        Actual pair thrusts at the apex of the periodic gait [N].
    n_simulations : int
        Hops simulated to find it.
    thrust_in_drop, thrust_in_stance : bool
        The strategy's extra thrust phases.
    """

    robot: Robot
    criterion: Criterion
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
    apex_thrust: tuple[float, float] = (0.0, 0.0)
    n_simulations: int = 0
    thrust_in_drop: bool = False
    thrust_in_stance: bool = False

    def policy(self) -> ThrustPolicy:
        """The strategy with the found parameter."""
        return make_strategy(self.criterion, self.robot, alpha_p=self.alpha_p,
                             threshold=self.threshold if self.criterion is Criterion.C2 else 1.0,
                             on_time=self.on_time, thrust_in_drop=self.thrust_in_drop,
                             thrust_in_stance=self.thrust_in_stance)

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
            "criterion": self.criterion.value, "height": self.height, "parameter": self.parameter,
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
    criterion: "str | Criterion",
    *,
    alpha_p: float | None = None,
    threshold: float = 1.0,
    options: SimulationOptions | None = None,
    guess: float | None = None,
    thrust_in_drop: bool = False,
    thrust_in_stance: bool = False,
    explain_unreachable: bool = True,
) -> SteadyState:
    """The strategy parameter that holds ``height`` (``delta_rd = 1``).

    Parameters
    ----------
    robot : Robot
        Robot (its motor lag applies).
    height : float
        Apex foot clearance to hold [m], > 0.
    criterion : {"C1", "C2", "C3"}
        Strategy. C1/C2: the free parameter is ``alpha_p``; C3: the on-time at the given ``alpha_p``.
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

    Returns
    -------
    SteadyState

    Raises
    ------
    ValueError
        Unknown criterion, C0 (no free parameter), a bad ``alpha_p`` or
        ``height``, or a height the strategy cannot hold (the message names the
        reachable range).
    """
    crit = Criterion.parse(criterion)
    h = _check_height(height, "height")
    opts = options or NO_SERIES_OPTIONS
    extra = {"thrust_in_drop": thrust_in_drop, "thrust_in_stance": thrust_in_stance}
    if crit is Criterion.C0:
        raise ValueError("criterion C0 (no thrust) has no free parameter and cannot hold a height; "
                         "valid criteria for a steady state: C1, C2, C3")
    if crit in (Criterion.C1, Criterion.C2):
        if alpha_p is not None:
            raise ValueError(f"alpha_p is the free parameter of {crit.value}: leave it None "
                             "(give a starting value with guess=)")
        thr = 0.0 if crit is Criterion.C1 else float(threshold)
        make_strategy(crit, robot, alpha_p=0.0, threshold=threshold)  # validates the threshold
        amax = robot.alpha_max

        def build(a: float) -> ThrustPolicy:
            return make_strategy(crit, robot, alpha_p=a, threshold=threshold, **extra)

        ev = _Evaluator(robot, h, build, opts, scale_thrust_with_x=True)
        x0 = 0.6 if guess is None else check_alpha_p(float(guess), robot)
        a, b = _bracket(ev, 0.0, amax, x0, 0.05 if guess is None else max(0.01 * x0, 1e-4))
        if a is None:
            lo_hi = _reachable_text(robot, crit, amax, threshold, opts) if explain_unreachable else ""
            raise ValueError(
                f"height {h:g} m cannot be held with {crit.value} on this robot: even alpha_p = alpha_max = "
                f"{100 * amax:.4g} % gives delta_rd = {ev(amax) + 1:.4g} < 1. {lo_hi}"
            )
        name, on_time, alpha_value = "alpha_p", None, None
    else:
        if alpha_p is None:
            raise ValueError("criterion C3 needs alpha_p (its free parameter is the on-time at that alpha_p)")
        alpha_value = check_alpha_p(alpha_p, robot)
        thr = math.nan
        t_max = opts.max_phase_time

        def build(t_on: float) -> ThrustPolicy:
            return make_strategy(crit, robot, alpha_p=alpha_value, on_time=t_on, **extra)

        ev = _Evaluator(robot, h, build, opts, scale_thrust_with_x=False)

        def covers_rebound(t_on: float) -> bool:  # on-time past the apex: more on-time changes nothing
            hop = ev.cache[float(t_on)][1]
            return hop.completed and t_on >= hop.durations["rebound"]

        x0 = 0.15 if guess is None else float(guess)
        if not (math.isfinite(x0) and x0 >= 0):
            raise ValueError(f"guess = {guess!r} s is not allowed for C3: it must be an on-time >= 0")
        step = 0.03 if guess is None else max(0.01 * x0, 1e-4)
        a, b = _bracket(ev, 0.0, t_max, x0, step, hi_is_limit=covers_rebound)
        if a is None:
            lo_hi = (_reachable_text(robot, Criterion.C1, alpha_value, threshold, opts)
                     if explain_unreachable else "")
            raise ValueError(
                f"height {h:g} m cannot be held with C3 at alpha_p = {100 * alpha_value:.4g} %: even thrust over "
                f"the whole rebound gives delta_rd = {ev(b) + 1:.4g} < 1 (raise alpha_p; on-times beyond "
                f"{b:.4g} s, the whole rebound, change nothing). {lo_hi}"
            )
        name, on_time = "on_time", None
    if a == b:
        root = a
    else:
        root = brentq(ev.finite, a, b, xtol=_XTOL, rtol=_RTOL)
    ev(root)
    _, hop, thrust = ev.cache[float(root)]
    if crit is Criterion.C3:
        on_time = float(root)
    else:
        alpha_value = float(root)
    return SteadyState(
        robot=robot, criterion=crit, height=h, parameter=name, value=float(root), alpha_p=float(alpha_value),
        on_time=on_time, threshold=thr, delta_rd=hop.delta_rd, alpha_r=hop.alpha_r, twr_cyc=hop.twr_cyc, hop=hop,
        apex_thrust=tuple(thrust), n_simulations=ev.n_sims, thrust_in_drop=thrust_in_drop,
        thrust_in_stance=thrust_in_stance,
    )


def _reachable_text(robot: Robot, crit: Criterion, alpha_p: float, threshold: float, opts: SimulationOptions) -> str:
    try:
        lo, hi = reachable_heights(robot, crit, alpha_p, threshold=threshold, options=opts)
    except ValueError as err:
        return f"(no height can be held there: {err})"
    low = f"{lo:.4g} m" if lo is not None else "0.05 m (the lowest height searched)"
    high = "40 m (the highest height searched)" if math.isinf(hi) else f"{hi:.4g} m"
    return (f"At alpha_p = {100 * alpha_p:.4g} % {crit.value} gains height (delta_rd >= 1) from {low} to {high}: "
            f"the reachable heights are about [{low}, {high}].")


