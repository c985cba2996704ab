"""Named prescribed-thrust strategies (the paper's criteria C0-C3) and their factory.

The paper adds energy in the rebound with a prescribed collective thrust
``alpha_p m_T g`` switched on at liftoff and off by a criterion:

* **C0**: never (passive hops, :class:`~mhrtrajopt.sim.policy.NoThrust`);
* **C1**: while the rebound vertical speed is ``>= 0``, i.e. the whole rebound
  (:class:`~mhrtrajopt.sim.policy.ConstantReboundThrust`, or
  :class:`ReboundSpeedThrust` with ``threshold = 0`` when drop/stance thrust is
  wanted too);
* **C2**: while the rebound vertical speed is ``>= threshold`` (1 m/s in the
  paper; :class:`ReboundSpeedThrust`);
* **C3**: for ``on_time`` seconds after liftoff (:class:`TimedReboundThrust`).

Each thrusting strategy may also thrust ``alpha_p m_T g`` in the drop and/or
in stance (``thrust_in_drop``, ``thrust_in_stance``; off by default, as in the
paper's experiments). The commands pass through the motor-pair limits and the
motor lag in the simulator, so the achieved mean rebound thrust ``alpha_r*``
is below ``alpha_p`` as on the robot. Every switch is declared through
``switching_functions`` so the simulator resolves it exactly.

Each strategy describes its one free parameter (``free_parameter(robot)``, a
:class:`~mhrtrajopt.sim.policy.FreeParameter`: name, unit, range from the
robot, starting bracket) and gives itself at another value of it
(``with_value(v)``):

* **C1, C2**: ``alpha_p`` [-] in ``[0, alpha_max]``;
* **C3**: ``on_time`` [s] at the given ``alpha_p``, from 0 up to the whole
  rebound (longer changes nothing);
* **C0**: none (``free_parameter`` returns None).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

from mhrtrajopt.model.parameters import Robot
from mhrtrajopt.sim.policy import (
    ConstantReboundThrust, Criterion, FreeParameter, HybridState, NoThrust, Phase, SwitchingFunction, ThrustPolicy,
    thrust_level_parameter,
)

__all__ = [
    "Criterion", "FreeParameter", "ReboundSpeedThrust", "TimedReboundThrust", "make_strategy", "check_alpha_p",
]


def _check_common(alpha_p: float, weight: float) -> None:
    if not (isinstance(alpha_p, (int, float)) and math.isfinite(alpha_p) and alpha_p >= 0.0):
        raise ValueError(f"alpha_p = {alpha_p!r} is not allowed: it must be a finite number >= 0")
    if not (isinstance(weight, (int, float)) and math.isfinite(weight) and weight > 0.0):
        raise ValueError(f"weight = {weight!r} N is not allowed: it must be a finite number > 0")


@dataclass(frozen=True)
class ReboundSpeedThrust:
    """Criteria C1/C2: thrust ``alpha_p m_T g`` while the rebound vertical speed is ``>= threshold``.

    Parameters
    ----------
    alpha_p : float
        Prescribed (commanded) thrust-to-weight ratio [-], >= 0.
    weight : float
        Robot weight ``m_T g`` [N].
    threshold : float
        Rebound vertical speed above which the thrust is on [m/s], >= 0
        (1.0 in the paper's C2; 0 is C1).
    thrust_in_drop, thrust_in_stance : bool
        Also command ``alpha_p m_T g`` for the whole drop / stance.
    """

    alpha_p: float
    weight: float
    threshold: float = 1.0
    thrust_in_drop: bool = False
    thrust_in_stance: bool = False

    def __post_init__(self) -> None:
        _check_common(self.alpha_p, self.weight)
        if not (isinstance(self.threshold, (int, float)) and math.isfinite(self.threshold) and self.threshold >= 0.0):
            raise ValueError(f"threshold = {self.threshold!r} m/s is not allowed: it must be a finite number >= 0")

    @property
    def criterion(self) -> Criterion:
        """C1 for a zero threshold, C2 otherwise."""
        return Criterion.C1 if self.threshold == 0.0 else Criterion.C2

    def __call__(self, phase: Phase, t: float, state: HybridState) -> tuple[float, float]:
        on = (
            (phase is Phase.REBOUND and state.vy >= self.threshold)
            or (phase is Phase.DROP and self.thrust_in_drop)
            or (phase is Phase.STANCE and self.thrust_in_stance)
        )
        return (self.alpha_p * self.weight, 0.0) if on else (0.0, 0.0)

    def switching_functions(self, phase: Phase) -> list[SwitchingFunction]:
        """The rebound switch ``vy - threshold`` (none for C1: the rebound ends at ``vy = 0``).

        Parameters
        ----------
        phase : Phase
            The hop phase.

        Returns
        -------
        list of SwitchingFunction
            ``[g]`` with ``g(t, state) = state.vy - threshold`` [m/s] in the rebound (for ``threshold > 0``),
            else empty.
        """
        if phase is Phase.REBOUND and self.threshold > 0.0:
            threshold = self.threshold
            return [lambda t, state: state.vy - threshold]
        return []

    def free_parameter(self, robot: Robot) -> FreeParameter:
        """``alpha_p`` [-] in ``[0, robot.alpha_max]`` (see :func:`~mhrtrajopt.sim.policy.thrust_level_parameter`).

        Parameters
        ----------
        robot : Robot
            The robot (its ``alpha_max``).

        Returns
        -------
        FreeParameter
        """
        return thrust_level_parameter(robot, self.criterion, self.with_value(robot.alpha_max))

    def with_value(self, value: float) -> "ReboundSpeedThrust":
        """The same strategy (threshold, extra thrust phases) at ``alpha_p = value``.

        Parameters
        ----------
        value : float
            Prescribed thrust-to-weight [-], >= 0.

        Returns
        -------
        ReboundSpeedThrust
        """
        return replace(self, alpha_p=float(value))

    def describe(self) -> dict:
        """Inputs of this policy for result files (SI)."""
        return {
            "strategy": self.criterion.value, "alpha_p": self.alpha_p, "threshold": self.threshold,
            "thrust_in_drop": self.thrust_in_drop, "thrust_in_stance": self.thrust_in_stance,
        }


@dataclass(frozen=True)
class TimedReboundThrust:
    """Criterion C3: thrust ``alpha_p m_T g`` for ``on_time`` seconds after liftoff.

    The thrust belongs to the rebound: an ``on_time`` longer than the rebound
    means thrust over the whole rebound (the command is off again in the drop).

    Parameters
    ----------
    alpha_p : float
        Prescribed (commanded) thrust-to-weight ratio [-], >= 0.
    weight : float
        Robot weight ``m_T g`` [N].
    on_time : float
        Time the thrust stays on after liftoff [s], >= 0.
    thrust_in_drop, thrust_in_stance : bool
        Also command ``alpha_p m_T g`` for the whole drop / stance.
    """

    alpha_p: float
    weight: float
    on_time: float
    thrust_in_drop: bool = False
    thrust_in_stance: bool = False

    def __post_init__(self) -> None:
        _check_common(self.alpha_p, self.weight)
        if not (isinstance(self.on_time, (int, float)) and self.on_time >= 0.0 and not math.isnan(self.on_time)):
            raise ValueError(f"on_time = {self.on_time!r} s is not allowed: it must be a number >= 0")

    criterion = Criterion.C3

    def __call__(self, phase: Phase, t: float, state: HybridState) -> tuple[float, float]:
        on = (
            (phase is Phase.REBOUND and t < self.on_time)
            or (phase is Phase.DROP and self.thrust_in_drop)
            or (phase is Phase.STANCE and self.thrust_in_stance)
        )
        return (self.alpha_p * self.weight, 0.0) if on else (0.0, 0.0)

    def switching_functions(self, phase: Phase) -> list[SwitchingFunction]:
        """The rebound time switch ``on_time - t``.

        Parameters
        ----------
        phase : Phase
            The hop phase.

        Returns
        -------
        list of SwitchingFunction
            ``[g]`` with ``g(t, state) = on_time - t`` [s] in the rebound (for a finite ``on_time > 0``),
            else empty.
        """
        if phase is Phase.REBOUND and 0.0 < self.on_time < math.inf:
            on_time = self.on_time
            return [lambda t, state: on_time - t]
        return []

    def free_parameter(self, robot: Robot) -> FreeParameter:
        """``on_time`` [s] at this ``alpha_p``: from 0 to the whole rebound (the strongest is C1 at ``alpha_p``).

        Parameters
        ----------
        robot : Robot
            The robot (the bounds do not depend on it: an on-time past the rebound changes nothing).

        Returns
        -------
        FreeParameter
            Range ``[0, inf)`` (a search stops once the on-time covers the rebound), starting bracket
            0.15 s then +-0.03 s.
        """
        extra = {"thrust_in_drop": self.thrust_in_drop, "thrust_in_stance": self.thrust_in_stance}
        strongest = (ReboundSpeedThrust(alpha_p=self.alpha_p, weight=self.weight, threshold=0.0, **extra)
                     if (self.thrust_in_drop or self.thrust_in_stance)
                     else ConstantReboundThrust(alpha_p=self.alpha_p, weight=self.weight))
        return FreeParameter(
            name="on_time", unit="s", lower=0.0, upper=math.inf, start=0.15, step=0.03, scales_thrust=False,
            duration_of=Phase.REBOUND, strongest=strongest,
            unreachable=(f"height {{height:g}} m cannot be held with C3 at alpha_p = {100 * self.alpha_p:.4g} %: even "
                         "thrust over the whole rebound gives delta_rd = {delta_rd:.4g} < 1 (raise alpha_p; on-times "
                         "beyond {limit:.4g} s, the whole rebound, change nothing)."),
        )

    def with_value(self, value: float) -> "TimedReboundThrust":
        """The same strategy (``alpha_p``, extra thrust phases) with ``on_time = value``.

        Parameters
        ----------
        value : float
            Thrust duration after liftoff [s], >= 0.

        Returns
        -------
        TimedReboundThrust
        """
        return replace(self, on_time=float(value))

    def describe(self) -> dict:
        """Inputs of this policy for result files (SI)."""
        return {
            "strategy": "C3", "alpha_p": self.alpha_p, "on_time": self.on_time,
            "thrust_in_drop": self.thrust_in_drop, "thrust_in_stance": self.thrust_in_stance,
        }


def check_alpha_p(alpha_p: float, robot: Robot) -> float:
    """``alpha_p`` as a float if it lies in ``[0, robot.alpha_max]``; a clear error otherwise.

    Parameters
    ----------
    alpha_p : float
        Prescribed thrust-to-weight ratio [-].
    robot : Robot
        The robot (its ``alpha_max`` [-]).

    Returns
    -------
    float

    Raises
    ------
    ValueError
        ``alpha_p`` is not a finite number in ``[0, alpha_max]`` (the message gives percent).
    """
    if isinstance(alpha_p, bool) or not isinstance(alpha_p, (int, float)) or not math.isfinite(alpha_p) \
            or not 0.0 <= alpha_p <= robot.alpha_max:
        shown = f"{100 * alpha_p:.4g} %" if isinstance(alpha_p, (int, float)) else repr(alpha_p)
        raise ValueError(
            f"alpha_p = {shown} is not allowed: it must lie in [0, {100 * robot.alpha_max:.4g}] % "
            f"(0 to the robot's alpha_max = 4 thrust_max_per_motor / (m_T g))"
        )
    return float(alpha_p)


def make_strategy(
    name: "str | Criterion",
    robot: Robot,
    *,
    alpha_p: float = 0.0,
    threshold: float = 1.0,
    on_time: float | None = None,
    thrust_in_drop: bool = False,
    thrust_in_stance: bool = False,
) -> ThrustPolicy:
    """The policy for criterion ``name`` on ``robot``.

    Parameters
    ----------
    name : {"C0", "C1", "C2", "C3"}
        Criterion.
    robot : Robot
        Robot (its weight sets the thrust scale, its ``alpha_max`` the limit).
    alpha_p : float
        Prescribed thrust-to-weight [-], in ``[0, robot.alpha_max]`` (ignored by C0).
    threshold : float
        C2 switch-off rebound vertical speed [m/s].
    on_time : float, optional
        C3 thrust duration after liftoff [s] (required for C3).
    thrust_in_drop, thrust_in_stance : bool
        Also thrust ``alpha_p m_T g`` in the drop / stance (C1-C3).

    Returns
    -------
    ThrustPolicy
        ``NoThrust`` (C0), ``ConstantReboundThrust`` (C1 without drop/stance
        thrust), ``ReboundSpeedThrust`` (C1 with it, C2) or ``TimedReboundThrust`` (C3).
    """
    criterion = Criterion.parse(name)
    if criterion is Criterion.C0:
        return NoThrust()
    alpha_p = check_alpha_p(alpha_p, robot)
    extra = {"thrust_in_drop": bool(thrust_in_drop), "thrust_in_stance": bool(thrust_in_stance)}
    if criterion is Criterion.C1:
        if not (thrust_in_drop or thrust_in_stance):
            return ConstantReboundThrust(alpha_p=alpha_p, weight=robot.weight)
        return ReboundSpeedThrust(alpha_p=alpha_p, weight=robot.weight, threshold=0.0, **extra)
    if criterion is Criterion.C2:
        if not threshold > 0.0:
            raise ValueError(f"threshold = {threshold!r} m/s is not allowed for C2: it must be > 0 (0 is C1)")
        return ReboundSpeedThrust(alpha_p=alpha_p, weight=robot.weight, threshold=float(threshold), **extra)
    if on_time is None:
        raise ValueError("criterion C3 needs on_time [s] (the thrust duration after liftoff)")
    return TimedReboundThrust(alpha_p=alpha_p, weight=robot.weight, on_time=float(on_time), **extra)
