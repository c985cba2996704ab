"""Shared machinery of the steady-state analysis: periodic hops, cached evaluators, bracketing.

Private to :mod:`mhrtrajopt.steady`; the public API is in
:mod:`mhrtrajopt.steady.steady_state`.
"""

from __future__ import annotations

import math
from typing import Callable, Literal

import numpy as np

from mhrtrajopt.model.parameters import Robot
from mhrtrajopt.sim.policy import ThrustPolicy, describe_policy
from mhrtrajopt.sim.results import HopResult
from mhrtrajopt.sim.simulator import ApexState, SimulationOptions, initial_apex, simulate_hop

__all__ = ["ApexThrust", "NO_SERIES_OPTIONS", "HopFailedError"]

#: ``"periodic"`` (the hop's own end thrust), ``"settled"`` (the policy's drop
#: command, as :func:`~mhrtrajopt.sim.simulator.initial_apex`) or explicit pair thrusts [N].
ApexThrust = Literal["periodic", "settled"] | tuple[float, float]

#: Simulation options used inside root finding (no stored time series).
NO_SERIES_OPTIONS = SimulationOptions(store_time_series=False)

_RTOL = 1e-6  # relative tolerance of the free parameter / height
_XTOL = 1e-12
_FLYAWAY = 10.0  # stand-in for delta_rd - 1 when the robot never reaches an apex (thrust beats gravity)


class HopFailedError(ValueError):
    """A hop left the model's assumptions (a :class:`~mhrtrajopt.sim.inputs.Violation`)."""


class _GainsAtLowerEnd(ValueError):
    """:func:`_bracket`: ``f > 0`` down to the lower end of the range (no root there)."""


def _check_height(h: float, name: str = "h") -> float:
    if isinstance(h, bool) or not isinstance(h, (int, float, np.floating)) or not (math.isfinite(h) and h > 0):
        raise ValueError(f"{name} = {h!r} m is not allowed: it must be a finite number > 0 (apex foot clearance)")
    return float(h)


def _simulate_from(robot: Robot, policy: ThrustPolicy, h: float, thrust: tuple[float, float],
                   opts: SimulationOptions, apex: ApexState | None = None) -> tuple[HopResult, ApexState | None]:
    """One hop from the apex at ``h`` with the motors at ``thrust`` (``apex``: that apex, if already made)."""
    apex = apex or initial_apex(robot, h, policy=policy)
    return simulate_hop(robot, policy, ApexState(z=apex.z, thrust=tuple(thrust)), options=opts)


def _periodic_hop(robot: Robot, policy: ThrustPolicy, h: float, opts: SimulationOptions,
                  guess: tuple[float, float] | None = None, max_iter: int = 6
                  ) -> tuple[HopResult, tuple[float, float], int]:
    """The hop from ``h`` whose start thrust equals its own end thrust (to ``1e-5 m_T g``)."""
    apex = initial_apex(robot, h, policy=policy)
    settled = apex.thrust
    if robot.tau_motor == 0.0:  # ideal motors: the thrust is no state
        hop, _ = _simulate_from(robot, policy, h, settled, opts, apex)
        return hop, settled, 1
    tol = 1e-5 * robot.weight
    fmax = robot.thrust_max_per_pair
    thrust = settled if guess is None else tuple(float(np.clip(v, 0.0, fmax)) for v in guess)
    n = 0
    while True:
        hop, nxt = _simulate_from(robot, policy, h, thrust, opts, apex)
        n += 1
        if nxt is None or max(abs(a - b) for a, b in zip(nxt.thrust, thrust)) <= tol or n >= max_iter:
            return hop, thrust, n
        thrust = nxt.thrust


# --------------------------------------------------------------------------
# evaluation with cache
# --------------------------------------------------------------------------
class _Evaluator:
    """``x -> delta_rd - 1`` for a family of policies ``build(x)`` at one height, cached."""

    def __init__(self, robot: Robot, h: float, build: Callable[[float], ThrustPolicy], opts: SimulationOptions,
                 scale_thrust_with_x: bool):
        self.robot, self.h, self.build, self.opts = robot, h, build, opts
        self.scale = scale_thrust_with_x
        self.cache: dict[float, tuple[float, HopResult, tuple[float, float]]] = {}
        self.last: tuple[float, tuple[float, float]] | None = None
        self.n_sims = 0

    def __call__(self, x: float) -> float:
        x = float(x)
        if x not in self.cache:
            guess = None
            if self.last is not None:
                x_prev, th = self.last
                factor = x / x_prev if (self.scale and x_prev > 0) else 1.0
                guess = (th[0] * factor, th[1] * factor)
            policy = self.build(x)
            hop, thrust, n = _periodic_hop(self.robot, policy, self.h, self.opts, guess)
            self.n_sims += n
            value = _residual(hop, policy)
            if hop.completed:
                self.last = (x, thrust)
            self.cache[x] = (value, hop, thrust)
        return self.cache[x][0]

    def finite(self, x: float) -> float:
        value = self(x)
        return _FLYAWAY if value == math.inf else value


def _residual(hop: HopResult, policy: ThrustPolicy) -> float:
    """``delta_rd - 1``; +inf when the thrust carries the robot away; -1 when hopping stopped."""
    if hop.completed:
        return hop.delta_rd - 1.0
    if hop.failure == "no_rebound":
        if any(ph.phase == "rebound" for ph in hop.phases):
            return math.inf  # still rising when the phase time limit hit: thrust beats gravity
        return -1.0  # the body never left the ground: no rebound height
    details = "; ".join(f"{v.kind} in {v.phase}: {v.detail}" for v in hop.violations) or hop.failure
    raise HopFailedError(
        f"the hop from h = {hop.h_d:.6g} m under {describe_policy(policy)} failed ({details}); "
        "pass options=SimulationOptions(stop_on_violation=False, store_time_series=False) to record slip and "
        "stroke violations and go on"
    )


def _bracket(f: Callable[[float], float], lo: float, hi: float, x0: float, step: float,
             hi_is_limit: Callable[[float], bool] | None = None,
             slope: float | None = None) -> tuple[float, float] | tuple[None, float]:
    """A bracket ``[a, b]`` of the increasing ``f`` in ``[lo, hi]`` around its root.

    Starts at ``x0``, moves by secant steps (at least ``step``, at most four
    times the last move). With ``slope`` (an estimate of ``f'`` near the root,
    > 0) the first move is the Newton step from ``x0`` plus half the root
    tolerance, and a move that falls short is followed by secant steps of the
    last two points: a good start and slope give a bracket about one
    tolerance wide, and Brent's method then needs one more evaluation.
    Returns ``(None, x_end)`` when ``f`` stays below 0 up to ``hi`` (or
    ``hi_is_limit(x)`` says the parameter no longer matters). Raises
    :class:`_GainsAtLowerEnd` if ``f`` is above 0 down to ``lo``.
    """
    x0 = min(max(x0, lo), hi)
    f0 = f(x0)
    if f0 == 0.0:
        return x0, x0
    direction = 1.0 if f0 < 0 else -1.0
    xa, fa = x0, f0
    move = step
    newton = slope is not None and math.isfinite(slope) and slope > 0 and math.isfinite(f0)
    if newton:  # the Newton step, just past the root: a bracket about one tolerance wide when the slope is good
        move = abs(f0 / slope) + 0.5 * (_XTOL + _RTOL * abs(x0))
    prev: tuple[float, float] | None = None
    for _ in range(60):
        if prev is not None and math.isfinite(fa) and math.isfinite(prev[1]) and fa != prev[1]:
            secant = -fa * (xa - prev[0]) / (fa - prev[1])
            if newton:  # short of the root: the secant of the last two points (near the root), a little longer
                move = min(abs(secant) * 1.3 + _XTOL + _RTOL * abs(xa), 4.0 * abs(xa - prev[0]) + step)
            else:
                move = min(max(abs(secant) * 1.3, step), 4.0 * abs(xa - prev[0]))
        xb = min(max(xa + direction * move, lo), hi)
        if xb == xa:
            if direction > 0:
                return None, xa
            raise _GainsAtLowerEnd("no bracket: f > 0 at the lower end")
        fb = f(xb)
        if (fb > 0) if direction > 0 else (fb < 0):
            return (xa, xb) if direction > 0 else (xb, xa)
        if fb == 0.0:
            return xb, xb
        if direction > 0 and hi_is_limit is not None and hi_is_limit(xb):
            return None, xb
        prev, (xa, fa) = (xa, fa), (xb, fb)
    raise RuntimeError("no bracket found after 60 steps")


