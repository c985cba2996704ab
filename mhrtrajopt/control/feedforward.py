"""Feed-forward thrust schedules and their energy knobs.

A feed-forward is ``(phase, t_in_phase) -> (U1, U2)`` [N], added before the
mixer of the cascade controller. Each schedule the closed loop is verified
on has one scalar *energy knob* that the hop-level apex-height loop
(:mod:`mhrtrajopt.control.apex`) sets at every apex:

* **C1** (:class:`ReboundFeedForward`): the rebound thrust-to-weight ``alpha_p`` [-];
* **C3** (:class:`TimedReboundFeedForward`): the on-time [s] of a rebound
  burst at a fixed ``alpha_p``; the last control period carries the
  fraction of the thrust that ends the burst at the exact on-time, so the
  impulse is continuous in the knob;
* **optimal** (:class:`TrimmedFeedForward` around
  :class:`~mhrtrajopt.ocp.feedforward.OptimalFeedForward`): a constant
  rebound thrust trim ``delta_alpha`` [-] added to the optimum's rebound
  schedule (clipped to the motors' range); the stance and drop parts of the
  optimum are flown as planned. At each commanded height the optimum of that
  height is flown.

:func:`steady_knob` finds the knob that keeps a height in the open-loop
vertical hop (the nominal of the hop-level loop); :class:`FeedForwardPolicy`
flies a feed-forward alone as a simulator policy.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from dataclasses import dataclass, field
from typing import Any, Callable, Mapping, Protocol

from mhrtrajopt.roots import brentq

from mhrtrajopt.control.playback import constant_profile, playback_profiles, timed_profile, trimmed_profile
from mhrtrajopt.control.spec import FeedForwardKind
from mhrtrajopt.errors import Unreachable
from mhrtrajopt.model.hopper import FLIGHT_STATE
from mhrtrajopt.model.parameters import Robot
from mhrtrajopt.sim.policy import HybridState, Phase, describe_policy
from mhrtrajopt.sim.simulator import ApexState, SimulationOptions, initial_apex, simulate_hop

__all__ = [
    "FeedForward",
    "ReboundFeedForward",
    "NoFeedForward",
    "TimedReboundFeedForward",
    "TrimmedFeedForward",
    "FeedForwardPolicy",
    "EnergyKnob",
    "C1Knob",
    "C3Knob",
    "OptimalKnob",
    "steady_knob",
    "knob_sensitivities",
    "SIM_OPTIONS",
]

#: Integrator options of the hop-level searches (as in the Monte Carlo).
SIM_OPTIONS = SimulationOptions(rtol=1e-8, atol=1e-8, store_time_series=False)


class FeedForward(Protocol):
    """A feed-forward thrust schedule: ``(phase, t_in_phase) -> (U1, U2)`` [N]."""

    def __call__(self, phase: Phase, t: float) -> tuple[float, float]:
        ...


@dataclass(frozen=True)
class ReboundFeedForward:
    """Constant collective thrust ``U1`` [N] over the rebound (the paper's C1 up to apex), else zero."""

    U1: float

    def __post_init__(self) -> None:
        if not (math.isfinite(self.U1) and self.U1 >= 0):
            raise ValueError(f"ReboundFeedForward.U1 = {self.U1!r} N is not allowed: it must be finite and >= 0")

    def __call__(self, phase: Phase, t: float) -> tuple[float, float]:
        return (self.U1, 0.0) if phase is Phase.REBOUND else (0.0, 0.0)

    def playback_profiles(self) -> dict:
        """Per phase ``(duration [s], PPoly)`` equal to this schedule (:mod:`mhrtrajopt.control.playback`)."""
        return {ph.value: constant_profile(self.U1 if ph is Phase.REBOUND else 0.0) for ph in Phase}

    def describe(self) -> dict:
        """Inputs of this object for result files."""
        return {"kind": "rebound_constant", "U1": self.U1}


@dataclass(frozen=True)
class NoFeedForward:
    """No feed-forward thrust."""

    def __call__(self, phase: Phase, t: float) -> tuple[float, float]:
        return 0.0, 0.0

    def playback_profiles(self) -> dict:
        """Per phase ``(duration [s], PPoly)`` equal to this schedule (:mod:`mhrtrajopt.control.playback`)."""
        return {ph.value: constant_profile(0.0) for ph in Phase}

    def describe(self) -> dict:
        """Inputs of this object for result files."""
        return {"kind": "none"}


@dataclass(frozen=True)
class TimedReboundFeedForward:
    """C3: collective thrust ``U1`` [N] for ``on_time`` [s] after liftoff, the last period carrying the fraction.

    Parameters
    ----------
    U1 : float
        Burst thrust [N].
    on_time : float
        Burst length after liftoff [s], >= 0.
    period : float
        Control period [s]: over ``[t, t + period)`` the command is
        ``U1 * clip((on_time - t) / period, 0, 1)``, so a controller that
        holds it for one period delivers exactly the impulse ``U1 on_time``.
    """

    U1: float
    on_time: float
    period: float = 1e-3

    def __post_init__(self) -> None:
        for name in ("U1", "on_time"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0):
                raise ValueError(f"TimedReboundFeedForward.{name} = {value!r} is not allowed: it must be finite "
                                 "and >= 0")
        if not (math.isfinite(self.period) and self.period > 0):
            raise ValueError(f"TimedReboundFeedForward.period = {self.period!r} s is not allowed: it must be > 0")

    def __call__(self, phase: Phase, t: float) -> tuple[float, float]:
        if phase is not Phase.REBOUND:
            return 0.0, 0.0
        share = min(max((self.on_time - t) / self.period, 0.0), 1.0)
        return self.U1 * share, 0.0

    def playback_profiles(self) -> dict:
        """Per phase ``(duration [s], PPoly)`` equal to this schedule (:mod:`mhrtrajopt.control.playback`)."""
        return {ph.value: timed_profile(self.U1, self.on_time, self.period) if ph is Phase.REBOUND
                else constant_profile(0.0) for ph in Phase}

    def describe(self) -> dict:
        """Inputs of this object for result files."""
        return {"kind": "rebound_timed", "U1": self.U1, "on_time": self.on_time}


@dataclass(frozen=True)
class TrimmedFeedForward:
    """A schedule with a constant collective trim ``delta_U1`` [N] over the rebound, clipped to ``[0, U1_max]``.

    Parameters
    ----------
    base : FeedForward
    delta_U1 : float
        Trim [N] (either sign).
    U1_max : float
        Largest collective thrust (both pairs at full thrust) [N].
    scale : float
        Factor on the base schedule's thrust [-] (a hover-thrust calibration).
    """

    base: Any
    delta_U1: float
    U1_max: float
    scale: float = 1.0

    def __post_init__(self) -> None:
        for name in ("delta_U1", "U1_max", "scale"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
                raise ValueError(f"TrimmedFeedForward.{name} = {value!r} is not allowed: it must be a finite number")
        if not self.U1_max > 0 or not self.scale > 0:
            raise ValueError(f"TrimmedFeedForward: U1_max = {self.U1_max!r} N and scale = {self.scale!r} are not "
                             "allowed: both must be > 0")

    def __call__(self, phase: Phase, t: float) -> tuple[float, float]:
        U1, U2 = self.base(phase, t)
        if self.scale != 1.0:
            U1 = min(U1 * self.scale, self.U1_max)
        if phase is Phase.REBOUND:
            U1 = min(max(U1 + self.delta_U1, 0.0), self.U1_max)
        return U1, U2

    def playback_profiles(self) -> dict | None:
        """Per phase ``(duration [s], PPoly)`` equal to this schedule, when its base has them (else None)."""
        base = playback_profiles(self.base)
        if base is None:
            return None
        out = {}
        for ph in Phase:
            trim = self.delta_U1 if ph is Phase.REBOUND else None
            out[ph.value] = trimmed_profile(base[ph.value], scale=self.scale, U1_max=self.U1_max, delta_U1=trim)
            if out[ph.value] is None:
                return None
        return out

    @property
    def height(self) -> float | None:
        """The planned apex height of the base schedule [m] (None if it has none)."""
        return getattr(self.base, "height", None)

    def describe(self) -> dict:
        """Inputs of this object for result files."""
        return {"kind": "trimmed", "base": describe_policy(self.base, key="kind"), "delta_U1": self.delta_U1}


@dataclass(frozen=True)
class FeedForwardPolicy:
    """A feed-forward flown alone, as a simulator policy (no feedback).

    A schedule of this package (and the optimal one) is flown as its
    piecewise-polynomial profile (:func:`~mhrtrajopt.control.playback.playback_profiles`,
    equal to the feed-forward to rounding), so the compiled simulator plays it back
    in C; any other feed-forward is called as it is (the SciPy path).
    """

    feedforward: Any
    _playback: Any = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        from mhrtrajopt.ocp.verify import PlaybackPolicy

        profiles = playback_profiles(self.feedforward)
        object.__setattr__(self, "_playback", None if profiles is None else PlaybackPolicy(profiles))

    def __call__(self, phase: Phase, t: float, state: HybridState) -> tuple[float, float]:
        if self._playback is not None:
            return self._playback(phase, t, state)
        return self.feedforward(phase, t)

    def playback_schedule(self, phase: Phase) -> tuple[float, Any]:
        """``(duration [s], PPoly of (U1, U2) [N] in normalised time)`` that ``__call__`` plays in ``phase``.

        The form of :meth:`mhrtrajopt.ocp.verify.PlaybackPolicy.playback_schedule`, which the compiled
        simulator evaluates in C.

        Parameters
        ----------
        phase : Phase
            The hop phase.

        Returns
        -------
        tuple of (float, PPoly)
            SciPy's :class:`scipy.interpolate.PPoly` or :class:`mhrtrajopt.piecewise.PPoly` (the optimum's).

        Raises
        ------
        TypeError
            When the feed-forward has no such profile (it is called as it is).
        """
        if self._playback is None:
            raise TypeError(f"the feed-forward {type(self.feedforward).__name__} has no piecewise-polynomial profile")
        return self._playback.playback_schedule(phase)

    def describe(self) -> dict:
        """Inputs of this policy for result files."""
        return {"strategy": "feed-forward", "feedforward": describe_policy(self.feedforward, key="kind")}


@dataclass(frozen=True)
class EnergyKnob:
    """A family of feed-forwards with one scalar energy input (see the module docstring).

    Attributes
    ----------
    kind : FeedForwardKind
    name, unit : str
        Name and unit of the knob in reports.
    lower, upper : float
        Range of the knob [its unit].
    """

    kind: FeedForwardKind
    name: str
    unit: str
    lower: float
    upper: float

    def at(self, value: float, height: float) -> FeedForward:
        """The feed-forward with the knob at ``value``, for hops commanded to ``height`` [m].

        Parameters
        ----------
        value : float
            Knob value [the knob's unit] (clipped to ``[lower, upper]``).
        height : float
            Commanded apex [m] (used by families whose schedule depends on it).

        Returns
        -------
        FeedForward
        """
        raise NotImplementedError

    @property
    def depends_on_height(self) -> bool:
        """Whether the schedule changes with the commanded height (not only with the knob)."""
        return False

    @property
    def guess(self) -> float | None:
        """A knob value near the periodic one, if the family knows it (speeds up :func:`steady_knob`)."""
        return None

    def calibrated(self, weight: float) -> "EnergyKnob":
        """The same knob on a robot whose hover thrust reads ``weight`` [N] (thrusts scale with it).

        Parameters
        ----------
        weight : float
            Measured hover thrust [N].

        Returns
        -------
        EnergyKnob
        """
        return self

    def clip(self, value: float) -> float:
        """``value`` moved into ``[lower, upper]``.

        Parameters
        ----------
        value : float
            Knob value [the knob's unit].

        Returns
        -------
        float
        """
        return min(max(float(value), self.lower), self.upper)

    def describe(self) -> dict:
        """Inputs of this knob for result files."""
        return {"kind": self.kind.value, "knob": self.name, "unit": self.unit, "lower": self.lower,
                "upper": self.upper}


@dataclass(frozen=True)
class C1Knob(EnergyKnob):
    """C1: the rebound thrust-to-weight ``alpha_p`` [-] (below 0.95 so that every rebound ends at an apex)."""

    weight: float = 0.0

    @classmethod
    def for_robot(cls, robot: Robot) -> "C1Knob":
        """The knob of ``robot`` (range ``[0, min(alpha_max, 0.95)]``).

        Parameters
        ----------
        robot : Robot
            The robot (its ``alpha_max`` and weight).

        Returns
        -------
        C1Knob
        """
        return cls(kind=FeedForwardKind.C1, name="alpha_p", unit="-", lower=0.0, upper=min(robot.alpha_max, 0.95),
                   weight=robot.weight)

    def calibrated(self, weight: float) -> "C1Knob":
        """``alpha_p`` relative to a measured hover thrust ``weight`` [N].

        Parameters
        ----------
        weight : float
            Measured hover thrust [N].

        Returns
        -------
        C1Knob
        """
        return dataclasses.replace(self, weight=float(weight))

    def at(self, value: float, height: float) -> FeedForward:
        """:class:`ReboundFeedForward` at ``alpha_p = value``.

        Parameters
        ----------
        value : float
            Knob value ``alpha_p`` [-] (clipped to ``[lower, upper]``).
        height : float
            Commanded apex [m] (unused: the schedule does not depend on it).

        Returns
        -------
        FeedForward
        """
        return ReboundFeedForward(self.clip(value) * self.weight)


@dataclass(frozen=True)
class C3Knob(EnergyKnob):
    """C3: the on-time [s] of a rebound burst at ``alpha_p`` (range ``[0, 1 s]``)."""

    U1: float = 0.0
    period: float = 1e-3
    weight: float = 1.0

    @classmethod
    def for_robot(cls, robot: Robot, alpha_p: float, period: float = 1e-3) -> "C3Knob":
        """The knob of ``robot`` with a burst at ``alpha_p`` [-] (at most the robot's ``alpha_max``).

        Parameters
        ----------
        robot : Robot
            The robot (its ``alpha_max`` and weight).
        alpha_p : float
            Thrust-to-weight of the rebound burst [-], in ``(0, alpha_max]``.
        period : float, optional
            Control period [s]; the last period of the burst carries the fraction that ends it at the
            exact on-time.

        Returns
        -------
        C3Knob

        Raises
        ------
        ValueError
            ``alpha_p`` is not in ``(0, alpha_max]``.
        """
        if not (math.isfinite(alpha_p) and 0.0 < alpha_p <= robot.alpha_max + 1e-12):
            raise ValueError(f"C3 alpha_p = {100 * alpha_p:.4g} % is not allowed: it must lie in (0, "
                             f"{100 * robot.alpha_max:.4g}] % (the robot's alpha_max)")
        return cls(kind=FeedForwardKind.C3, name="on_time", unit="s", lower=0.0, upper=1.0,
                   U1=alpha_p * robot.weight, period=period, weight=robot.weight)

    def calibrated(self, weight: float) -> "C3Knob":
        """The burst at the same ``alpha_p`` of a measured hover thrust ``weight`` [N].

        Parameters
        ----------
        weight : float
            Measured hover thrust [N].

        Returns
        -------
        C3Knob
        """
        return dataclasses.replace(self, U1=self.U1 * float(weight) / self.weight, weight=float(weight))

    def at(self, value: float, height: float) -> FeedForward:
        """:class:`TimedReboundFeedForward` with ``on_time = value``.

        Parameters
        ----------
        value : float
            Knob value (the on-time [s]) (clipped to ``[lower, upper]``).
        height : float
            Commanded apex [m] (unused: the schedule does not depend on it).

        Returns
        -------
        FeedForward
        """
        return TimedReboundFeedForward(self.U1, self.clip(value), self.period)


@dataclass(frozen=True)
class OptimalKnob(EnergyKnob):
    """Optimal: a rebound thrust trim ``delta_alpha`` [-] on the optimum of the commanded height.

    ``schedules`` maps each commanded height [m] to its optimal feed-forward
    (:class:`~mhrtrajopt.ocp.feedforward.OptimalFeedForward`).
    """

    schedules: Mapping[float, Any] = field(default_factory=dict)
    weight: float = 0.0
    U1_max: float = 0.0

    @classmethod
    def for_robot(cls, robot: Robot, schedules: Mapping[float, Any]) -> "OptimalKnob":
        """The knob of ``robot`` over the optima ``{height: OptimalFeedForward}`` (range ``[-alpha_max, 0.95]``).

        Parameters
        ----------
        robot : Robot
            The robot (its ``alpha_max``, weight and thrust limit).
        schedules : mapping of float to OptimalFeedForward
            The optimal feed-forward of each commanded height [m]; at least one.

        Returns
        -------
        OptimalKnob

        Raises
        ------
        ValueError
            ``schedules`` is empty.
        """
        if not schedules:
            raise ValueError("the optimal knob needs at least one optimal schedule")
        return cls(kind=FeedForwardKind.OPTIMAL, name="delta_alpha", unit="-", lower=-robot.alpha_max, upper=0.95,
                   schedules=dict(schedules), weight=robot.weight, U1_max=2.0 * robot.thrust_max_per_pair)

    scale: float = 1.0

    @property
    def depends_on_height(self) -> bool:
        """The optimum of each commanded height is flown."""
        return True

    @property
    def guess(self) -> float:
        """No trim: the optimum is periodic at its own height."""
        return 0.0

    def calibrated(self, weight: float) -> "OptimalKnob":
        """The schedules and the trim in units of a measured hover thrust ``weight`` [N].

        Parameters
        ----------
        weight : float
            Measured hover thrust [N].

        Returns
        -------
        OptimalKnob
        """
        return dataclasses.replace(self, scale=self.scale * float(weight) / self.weight, weight=float(weight))

    def schedule(self, height: float) -> Any:
        """The optimal schedule planned for ``height`` [m] (the nearest planned height).

        Parameters
        ----------
        height : float
            Commanded apex [m]; it must be a planned height (to 1e-9 m).

        Returns
        -------
        OptimalFeedForward

        Raises
        ------
        ValueError
            No schedule is planned for ``height``.
        """
        best = min(self.schedules, key=lambda h: abs(h - height))
        if abs(best - height) > 1e-9:
            raise ValueError(f"no optimal schedule is planned for a {height:g} m command (planned: "
                             f"{', '.join(f'{h:g}' for h in sorted(self.schedules))} m)")
        return self.schedules[best]

    def at(self, value: float, height: float) -> FeedForward:
        """The optimum of ``height`` with the rebound trim ``value``.

        Parameters
        ----------
        value : float
            Knob value (the trim ``delta_alpha`` [-]) (clipped to ``[lower, upper]``).
        height : float
            Commanded apex [m] (a planned height).

        Returns
        -------
        FeedForward
        """
        return TrimmedFeedForward(self.schedule(height), self.clip(value) * self.weight, self.U1_max, self.scale)

    def describe(self) -> dict:
        """Inputs of this knob for result files."""
        return {**super().describe(), "planned_heights_m": sorted(self.schedules)}


def _carried(robot: Robot, policy, height: float, options: SimulationOptions):
    """The hop from ``height`` with the motor-lag state the policy leaves at the next apex (two passes)."""
    start = initial_apex(robot, height)
    apex = start
    hop = None
    for _ in range(2):
        hop, nxt = simulate_hop(robot, policy, apex, options=options)
        if nxt is None:
            return hop, None
        apex = ApexState(z=start.z, thrust=nxt.thrust)
    return hop, apex


def steady_knob(robot: Robot, knob: EnergyKnob, height: float, *, options: SimulationOptions | None = None,
                xtol: float = 1e-6) -> float:
    """The knob value whose open-loop vertical hop returns to ``height`` [m] (the hop-level loop's nominal).

    Parameters
    ----------
    robot : Robot
        The robot.
    knob : EnergyKnob
        The feed-forward family.
    height : float
        Apex height to hold [m].
    options : SimulationOptions, optional
        Integrator options (default :data:`SIM_OPTIONS`).
    xtol : float, optional
        Tolerance of the root search on the knob [the knob's unit].

    Returns
    -------
    float
        The knob value [the knob's unit].

    Raises
    ------
    Unreachable
        When no knob value within the knob's range keeps the height.
    """
    opts = options or SIM_OPTIONS

    @functools.cache
    def excess(value: float) -> float:
        hop, nxt = _carried(robot, FeedForwardPolicy(knob.at(value, height)), height, opts)
        return -height if nxt is None else float(hop.h_r - height)

    lo, hi = knob.lower, knob.upper
    guess = knob.guess
    if guess is not None:  # bracket the root near the guess (each hop costs; the full range needs ~20)
        step = 0.02 * (knob.upper - knob.lower)
        e0 = excess(guess)
        a = guess
        for _ in range(8):
            b = knob.clip(a + step if e0 < 0 else a - step)
            if (excess(b) >= 0) != (e0 >= 0) or b == a:
                lo, hi = (a, b) if a < b else (b, a)
                break
            a, step = b, 2 * step
    if excess(hi) < 0:
        raise Unreachable(
            f"the {knob.kind.value} feed-forward cannot hold a {height:g} m hop: even {knob.name} = "
            f"{knob.upper:.4g} {knob.unit} (the top of its range) returns "
            f"{height + excess(knob.upper):.3g} m; lower the height or give the robot more thrust",
            {"height_m": height, "knob": knob.name, "upper": knob.upper})
    if excess(lo) > 0:
        raise Unreachable(f"the {knob.kind.value} feed-forward cannot hold a {height:g} m hop: even {knob.name} = "
                          f"{knob.lower:.4g} {knob.unit} climbs above it", {"height_m": height})
    return float(brentq(excess, lo, hi, xtol=xtol))


def knob_sensitivities(robot: Robot, knob: EnergyKnob, height: float, value: float, *,
                       options: SimulationOptions | None = None, dh: float = 1e-3,
                       du: float | None = None) -> tuple[float, float]:
    """``(a, b)`` of the open-loop hop map ``h+ = f(h, u)`` at ``(height, value)``: ``d h+/d h`` [-], ``d h+/d u``.

    Central differences of the simulator; the motor-lag state at the apex is
    the periodic one of ``(height, value)``.

    Parameters
    ----------
    robot : Robot
        The robot.
    knob : EnergyKnob
        The feed-forward family.
    height : float
        Start apex [m].
    value : float
        Knob value [the knob's unit].
    options : SimulationOptions, optional
        Integrator options (default :data:`SIM_OPTIONS`).
    dh : float, optional
        Height step of the difference [m].
    du : float, optional
        Knob step of the difference [the knob's unit] (default ``1e-3 max(1, upper - lower)``; clipped to the range).

    Returns
    -------
    tuple of float
        ``a`` [-] and ``b`` [m per knob unit].

    Raises
    ------
    Unreachable
        The hop, or a perturbed one, does not complete.
    """
    opts = options or SIM_OPTIONS
    du = du if du is not None else 1e-3 * max(1.0, abs(knob.upper - knob.lower))
    policy: Callable[[float], FeedForwardPolicy] = lambda u: FeedForwardPolicy(knob.at(u, height))  # noqa: E731
    _, apex = _carried(robot, policy(value), height, opts)
    if apex is None:
        raise Unreachable(f"the {knob.kind.value} hop at {height:g} m does not complete", {"height_m": height})

    def h_next(h: float, u: float) -> float:
        z = list(apex.z)
        z[FLIGHT_STATE.index("y")] += h - height
        hop, nxt = simulate_hop(robot, policy(u), ApexState(z=tuple(z), thrust=apex.thrust), options=opts)
        if nxt is None:
            raise Unreachable(f"a perturbed {knob.kind.value} hop at {height:g} m did not complete "
                              f"({hop.failure})", {"height_m": height})
        return float(hop.h_r)

    lo, hi = max(knob.lower, value - du), min(knob.upper, value + du)
    a = (h_next(height + dh, value) - h_next(height - dh, value)) / (2 * dh)
    b = (h_next(height, hi) - h_next(height, lo)) / (hi - lo)
    return float(a), float(b)
