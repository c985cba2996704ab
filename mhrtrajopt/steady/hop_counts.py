"""Energy accumulation and dissipation as hop counts: how many hops to climb, how fast to come down.

Both walk the apex-to-apex map hop by hop with the simulator
(:func:`~mhrtrajopt.sim.simulator.simulate_hop`), carrying the full state from
apex to apex (including the lagged motor thrust), starting at rest at ``h0``
with the motors settled at the policy's drop command.

* :func:`hops_to_climb`: hops a strategy needs until the apex reaches a target.
  It stops early, with the reason, when a hop fails, when the apex stops
  rising (the strategy dissipates there: for a monotone apex map the apexes
  only fall from then on), or when the rises shrink geometrically, with a
  ratio that is not growing, towards a limit below the target (the
  strategy's equilibrium; the geometric tail then bounds the rest of the climb).
* :func:`fastest_descent`: the passive strategy C0 from ``h0`` down to a target.
  With thrust only able to push and the prescribed strategies adding energy in
  the rebound, C0 (every loss, no input) dissipates fastest among them; a hop
  that leaves the model's assumptions (e.g. the first landing from a great
  height unloading the foot) makes the descent unsafe and is reported.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from mhrtrajopt.steady.apex import NO_SERIES_OPTIONS
from mhrtrajopt.model.parameters import Robot
from mhrtrajopt.sim.policy import NoThrust, ThrustPolicy, describe_policy
from mhrtrajopt.sim.results import HopResult
from mhrtrajopt.sim.simulator import SimulationOptions, initial_apex, simulate_hop

__all__ = ["HopCount", "hops_to_climb", "fastest_descent"]



@dataclass(frozen=True)
class HopCount:
    """Hops from ``h0`` towards ``target`` under one policy.

    Attributes
    ----------
    robot : Robot
        The robot.
    policy : dict
        The policy's description (``policy.describe()``).
    direction : {"climb", "descent"}
        What was asked.
    h0, target : float
        Starting apex and target apex foot clearance [m].
    reached : bool
        True when an apex reached the target (``>=`` for a climb, ``<=`` for a descent).
    hops : int
        Hops simulated (the number that reached the target when ``reached``).
    heights : tuple of float
        Apex heights, ``h0`` first [m].
    reason : str
        Why the walk stopped.
    time : float
        Time from the first apex to the last [s].
    electrical_energy : float
        Rotor electrical energy over the hops [J].
    twr_cyc : float
        Thrust-to-weight averaged over the whole walk (impulse / (m_T g time)) [-].
    hop_results : tuple of HopResult
        The hops (without time series).
    """

    robot: Robot
    policy: dict
    direction: str
    h0: float
    target: float
    reached: bool
    hops: int
    heights: tuple[float, ...]
    reason: str
    time: float
    electrical_energy: float
    twr_cyc: float
    hop_results: tuple[HopResult, ...] = field(default=(), repr=False)

    def to_dict(self) -> dict[str, Any]:
        """Inputs and results (SI) for result files."""
        from mhrtrajopt import __version__

        return {
            "kind": f"hop_count_{self.direction}", "version": __version__, "robot": self.robot.to_dict(),
            "policy": self.policy, "h0": self.h0, "target": self.target, "reached": self.reached,
            "hops": self.hops, "heights": list(self.heights), "reason": self.reason, "time": self.time,
            "electrical_energy": self.electrical_energy, "twr_cyc": self.twr_cyc,
        }


def _check(value: float, name: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not (math.isfinite(value) and value > 0):
        raise ValueError(f"{name} = {value!r} m is not allowed: it must be a finite number > 0 (apex foot clearance)")
    return float(value)


def _walk(robot: Robot, policy: ThrustPolicy, h0: float, target: float, direction: str, max_hops: int,
          options: SimulationOptions | None) -> HopCount:
    if isinstance(max_hops, bool) or not isinstance(max_hops, int) or max_hops < 1:
        raise ValueError(f"max_hops = {max_hops!r} is not allowed: it must be an integer >= 1")
    opts = options or NO_SERIES_OPTIONS
    climb = direction == "climb"
    apex = initial_apex(robot, h0, policy=policy)
    heights = [h0]
    hops: list[HopResult] = []
    t = 0.0
    reached, reason = False, f"target not reached in {max_hops} hops"
    for i in range(max_hops):
        hop, apex = simulate_hop(robot, policy, apex, index=i, t0=t, options=opts)
        hops.append(hop)
        t += sum(hop.durations.values())
        if hop.failure is not None or apex is None:
            details = "; ".join(f"{v.kind} in {v.phase}: {v.detail}" for v in hop.violations) or str(hop.failure)
            reason = f"hop {i + 1} from h = {heights[-1]:.4g} m failed ({details})"
            break
        h = float(hop.h_r)
        heights.append(h)
        if (h >= target) if climb else (h <= target):
            reached, reason = True, "reached"
            break
        if climb:
            stop = _climb_stalls(heights, target)
            if stop:
                reason = stop
                break
    impulse = sum(hop.impulse for hop in hops if hop.completed)
    t_done = float(sum(sum(hop.durations.values()) for hop in hops if hop.completed))
    return HopCount(
        robot=robot, policy=describe_policy(policy), direction=direction, h0=h0, target=target, reached=reached,
        hops=len(hops), heights=tuple(heights), reason=reason, time=t_done,
        electrical_energy=float(sum(hop.electrical_energy for hop in hops if hop.completed)),
        twr_cyc=float(impulse / (robot.weight * t_done)) if t_done > 0 else math.nan, hop_results=tuple(hops),
    )


def _climb_stalls(heights: list[float], target: float) -> str:
    """Why a climb cannot reach the target (empty while it still can)."""
    h = heights
    if h[-1] <= h[-2]:
        return (f"the apex stopped rising ({h[-2]:.4g} m -> {h[-1]:.4g} m): the strategy loses height there, so "
                "it cannot climb to the target")
    if len(h) >= 5:
        rises = np.diff(h[-5:])
        if np.all(rises > 0):
            ratio = rises[1:] / rises[:-1]
            # shrinking rises whose ratio is itself not growing: the geometric tail bounds what is left
            if np.all(ratio < 1.0) and ratio[2] <= ratio[1] <= ratio[0]:
                limit = h[-1] + rises[-1] * ratio[-1] / (1.0 - ratio[-1])
                if limit < target - 0.01 * target:
                    return (f"the rises shrink geometrically (ratio {ratio[-1]:.3g}): the apex stays below about "
                            f"{limit:.4g} m, under the target {target:.4g} m (the strategy's equilibrium is below "
                            "the target)")
    return ""


def hops_to_climb(robot: Robot, policy: ThrustPolicy, h0: float, target: float, *, max_hops: int = 50,
                  options: SimulationOptions | None = None) -> HopCount:
    """Hops a strategy needs to climb from apex ``h0`` to at least ``target``.

    Parameters
    ----------
    robot : Robot
        The robot.
    policy : ThrustPolicy
        The strategy (e.g. ``make_strategy("C1", robot, alpha_p=0.8)``).
    h0 : float
        Starting apex foot clearance [m], > 0.
    target : float
        Apex to reach [m], above ``h0``.
    max_hops : int
        Most hops simulated [-].
    options : SimulationOptions, optional
        Simulation options (default: no stored time series).

    Returns
    -------
    HopCount
        ``reached`` and ``hops`` (the hop whose apex first reaches the
        target), or the reason the climb cannot get there.
    """
    h0, target = _check(h0, "h0"), _check(target, "target")
    if not target > h0:
        raise ValueError(f"target = {target!r} m must be above h0 = {h0!r} m for a climb (use fastest_descent)")
    return _walk(robot, policy, h0, target, "climb", max_hops, options)


def fastest_descent(robot: Robot, h0: float, target: float, *, max_hops: int = 50,
                    options: SimulationOptions | None = None) -> HopCount:
    """Hops the passive strategy C0 needs to come down from apex ``h0`` to at most ``target``.

    Parameters
    ----------
    robot : Robot
        The robot.
    h0 : float
        Starting apex foot clearance [m], > 0.
    target : float
        Apex to come down to [m], below ``h0``.
    max_hops : int
        Most hops simulated [-].
    options : SimulationOptions, optional
        Simulation options (default: no stored time series; a violation ends
        the descent as unsafe).

    Returns
    -------
    HopCount
        ``reached`` and ``hops``; ``heights[-1]`` is the first apex at or below
        the target (C0 cannot stop exactly on it).
    """
    h0, target = _check(h0, "h0"), _check(target, "target")
    if not target < h0:
        raise ValueError(f"target = {target!r} m must be below h0 = {h0!r} m for a descent (use hops_to_climb)")
    return _walk(robot, NoThrust(), h0, target, "descent", max_hops, options)
