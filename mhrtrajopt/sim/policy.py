"""Thrust policies: what the simulator asks for the motor commands.

A policy is any object with ``__call__(phase, t, state) -> (U1, U2)`` giving
the commanded collective and differential thrust [N] at time ``t`` [s] since
the start of ``phase``. The command goes through the motor-pair limits and
the first-order motor lag before it acts on the robot.

A policy whose command jumps when the state crosses a surface (for example
"thrust while the vertical speed is above 1 m/s") declares that surface
through ``switching_functions(phase)``: a list of ``g(t, state) -> float``
whose sign change marks the jump. The simulator stops its integrator there
and restarts on the other side, so the jump is resolved exactly.

A *sampled* policy (a digital controller) has an attribute
``sample_period`` [s] and a method ``sample(phase, t, state)``. The simulator
stops at every multiple of the period (one global clock, and at each phase
start) and calls ``sample`` there; between samples ``__call__`` must return
the held command, so every integration segment is smooth. Sampled policies
keep state: make a new one for each simulation. A sampled policy whose class
defines ``held_command() -> (U1, U2)`` next to its ``__call__`` declares that
``__call__`` returns exactly that held command whatever ``t`` and ``state``;
the compiled simulator then integrates each sample interval in C
(:func:`mhrtrajopt.sim.compiled_policy.holds_command`), others run on SciPy.

A policy that switches between two constant commands on one state field
("full thrust while the leg extends") can say so: a class that defines
``threshold_law(phase) -> ThresholdLaw`` (for every phase) next to its
``__call__`` declares that ``__call__`` returns ``threshold_law(phase)(state)``;
the compiled simulator then evaluates the law in C. A switch inside a phase is
still declared through ``switching_functions``, as exactly
``state.<field> - threshold`` (C locates that surface; any other function runs
on SciPy).

A *strategy* (the paper's criteria, :mod:`mhrtrajopt.sim.strategies`) is a
policy that also names its :class:`Criterion` and describes its one free
parameter (:class:`FreeParameter`, from ``free_parameter(robot)``), with
``with_value(v)`` giving the same strategy at another value of it: the
steady-state search (:func:`~mhrtrajopt.steady.steady_state.find_steady_state`) needs
nothing else to hold a height with any strategy.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass
from typing import Any, Callable, ClassVar, NamedTuple, Protocol, runtime_checkable

from mhrtrajopt.model.parameters import Robot
from mhrtrajopt.options import parse_choice

__all__ = [
    "Criterion",
    "FreeParameter",
    "thrust_level_parameter",
    "Phase",
    "HybridState",
    "ThrustPolicy",
    "SwitchingFunction",
    "ThresholdLaw",
    "NoThrust",
    "ConstantReboundThrust",
    "PairThrustPolicy",
    "describe_policy",
]


class Criterion(str, enum.Enum):
    """The paper's rebound-thrust criteria (see :mod:`mhrtrajopt.sim.strategies`)."""

    C0 = "C0"
    C1 = "C1"
    C2 = "C2"
    C3 = "C3"

    @classmethod
    def parse(cls, value: "str | Criterion") -> "Criterion":
        """The criterion named ``value`` (case-insensitive); an error lists the valid names.

        Parameters
        ----------
        value : str or Criterion
            ``"C0"`` to ``"C3"`` (any case), or a Criterion.

        Returns
        -------
        Criterion
        """
        return parse_choice(cls, value, "unknown strategy", "valid strategies", lambda v: str(v).strip().upper())


class Phase(str, enum.Enum):
    """The three phases of one hop, apex to apex."""

    DROP = "drop"
    STANCE = "stance"
    REBOUND = "rebound"

    @classmethod
    def parse(cls, value: "str | Phase") -> "Phase":
        """The phase named ``value``; an error lists the valid names.

        Parameters
        ----------
        value : str or Phase
            ``"drop"``, ``"stance"`` or ``"rebound"`` (or a Phase).

        Returns
        -------
        Phase
        """
        return parse_choice(cls, value, "unknown phase", "valid phases")


class HybridState(NamedTuple):
    """Full mechanical state of the robot as a policy sees it (SI units)."""

    x: float
    y: float
    theta: float
    r: float
    vx: float
    vy: float
    omega: float
    rdot: float
    #: actual (lagged) thrust of motor pair 1-2 [N]
    thrust_12: float
    #: actual (lagged) thrust of motor pair 3-4 [N]
    thrust_34: float


#: the mechanical fields of :class:`HybridState` (without the two pair thrusts)
_MECHANICAL_FIELDS = HybridState._fields[:8]

#: ``g(t, state) -> float``: a policy's switch happens where it changes sign (see the module docstring).
SwitchingFunction = Callable[[float, HybridState], float]


@dataclass(frozen=True)
class ThresholdLaw:
    """Two constant commands switched on one state field: ``above`` while ``state.<field> >= threshold``.

    Parameters
    ----------
    field : str
        A :class:`HybridState` field of the mechanical state (``"x"`` ... ``"rdot"``).
    threshold : float
        The switching value [the field's SI unit].
    above : tuple of float
        ``(U1, U2)`` [N] while ``state.<field> >= threshold``.
    below : tuple of float
        ``(U1, U2)`` [N] otherwise.
    """

    field: str
    threshold: float
    above: tuple[float, float]
    below: tuple[float, float]

    def __post_init__(self) -> None:
        if self.field not in _MECHANICAL_FIELDS:
            raise ValueError(f"ThresholdLaw.field = {self.field!r} is not a state field; valid: "
                             f"{', '.join(_MECHANICAL_FIELDS)}")
        for name in ("above", "below"):
            value = tuple(float(v) for v in getattr(self, name))
            if len(value) != 2:
                raise ValueError(f"ThresholdLaw.{name} = {getattr(self, name)!r} must be a pair (U1, U2) [N]")
            object.__setattr__(self, name, value)
        object.__setattr__(self, "threshold", float(self.threshold))

    def __call__(self, state: HybridState) -> tuple[float, float]:
        """The command in ``state``.

        Parameters
        ----------
        state : HybridState
            The robot's state (SI units).

        Returns
        -------
        tuple of float
            ``(U1, U2)`` [N]: ``above`` while ``state.<field> >= threshold`` (so ``below`` for nan).
        """
        return self.above if getattr(state, self.field) >= self.threshold else self.below


@runtime_checkable
class ThrustPolicy(Protocol):
    """Protocol of a thrust policy (see the module docstring)."""

    def __call__(self, phase: Phase, t: float, state: HybridState) -> tuple[float, float]:
        """Commanded ``(U1, U2)`` [N]."""
        ...


@dataclass(frozen=True)
class FreeParameter:
    """The one free parameter of a strategy: what a steady-state search varies, and over which range.

    Attributes
    ----------
    name : str
        The parameter's name as in the paper and the result files (``"alpha_p"``, ``"on_time"``).
    unit : str
        Its unit (``"-"`` for a thrust-to-weight ratio, ``"s"``).
    lower, upper : float
        Its range [unit], from the robot (``upper`` is ``alpha_max`` for a thrust level, ``inf`` for a
        duration: the search stops at the simulator's ``max_phase_time`` or where the value stops mattering,
        see ``duration_of``).
    start, step : float
        The starting bracket of a search without a guess: the first value [unit] and the first move from
        it [unit] (the bracket then grows by secant steps).
    scales_thrust : bool
        The motor thrust scales with the value (a thrust level): a search warm-starts the periodic apex
        thrust of a new value by scaling that of the last one.
    duration_of : Phase or None
        For a duration: the phase it runs in. A value at or past that phase's length changes nothing, so
        a search that gets there stops (the strategy cannot do more).
    unreachable : str
        Message for a height the strategy cannot hold, a template with the fields ``{height}`` [m],
        ``{delta_rd}`` (at the end of the range searched) [-] and ``{limit}`` (that end) [unit]; empty:
        a generic message naming the strategy, the parameter and that end.
    strongest : ThrustPolicy or None
        The strategy at the end of the range (the most energy it can add), whose reachable heights
        explain an unreachable one.
    """

    name: str
    unit: str
    lower: float
    upper: float
    start: float
    step: float
    scales_thrust: bool = False
    duration_of: Phase | None = None
    unreachable: str = ""
    strongest: Any = None

    def check(self, value: float, what: str | None = None) -> float:
        """``value`` as a float if it is a finite number in ``[lower, upper]``; a clear error otherwise.

        Parameters
        ----------
        value : float
            A value of the parameter [unit].
        what : str, optional
            What the value is, for the message (default: the parameter's name).

        Returns
        -------
        float

        Raises
        ------
        ValueError
            ``value`` is not a finite number in the range (thrust-to-weight ratios shown in percent).
        """
        label = what or self.name
        number = isinstance(value, (int, float)) and not isinstance(value, bool)
        if number and math.isfinite(value) and self.lower <= value <= self.upper:
            return float(value)
        if self.unit == "-":
            shown = f"{100 * value:.4g} %" if number else repr(value)
            allowed = f"[{100 * self.lower:.4g}, {100 * self.upper:.4g}] %"
        else:
            shown, allowed = f"{value!r} {self.unit}", f"[{self.lower:g}, {self.upper:g}] {self.unit}"
        raise ValueError(f"{label} = {shown} is not allowed for {self.name}: it must be a finite number in {allowed}")

    def describe(self) -> dict:
        """Name, unit and range for result files (SI)."""
        return {"name": self.name, "unit": self.unit, "lower": self.lower, "upper": self.upper}


def thrust_level_parameter(robot: Robot, criterion: Criterion, strongest: Any) -> FreeParameter:
    """The free parameter ``alpha_p`` [-] of a thrust-level strategy (C1, C2): ``[0, alpha_max]``.

    Parameters
    ----------
    robot : Robot
        The robot (its ``alpha_max`` [-] bounds the level).
    criterion : Criterion
        The strategy's criterion (named in the messages).
    strongest : ThrustPolicy
        The strategy at ``alpha_p = alpha_max``.

    Returns
    -------
    FreeParameter
        Starting bracket 0.6 then +-0.05 (near the levels that hold 0.5-4 m on the paper's robots).
    """
    amax = robot.alpha_max
    return FreeParameter(
        name="alpha_p", unit="-", lower=0.0, upper=amax, start=0.6, step=0.05, scales_thrust=True,
        unreachable=(f"height {{height:g}} m cannot be held with {criterion.value} on this robot: even alpha_p = "
                     f"alpha_max = {100 * amax:.4g} % gives delta_rd = {{delta_rd:.4g}} < 1."),
        strongest=strongest,
    )


@dataclass(frozen=True)
class NoThrust:
    """Criterion C0: the motors stay off for the whole hop."""

    criterion: ClassVar[Criterion] = Criterion.C0

    def __call__(self, phase: Phase, t: float, state: HybridState) -> tuple[float, float]:
        return 0.0, 0.0

    def free_parameter(self, robot: Robot) -> None:
        """None: passive hops have no free parameter (they cannot hold a height).

        Parameters
        ----------
        robot : Robot
            The robot (unused).

        Returns
        -------
        None
        """
        return None

    def describe(self) -> dict:
        """Inputs of this policy for result files."""
        return {"strategy": "C0"}


@dataclass(frozen=True)
class ConstantReboundThrust:
    """Criterion C1: collective thrust ``alpha_p m_T g`` while the rebound vertical speed is >= 0.

    Parameters
    ----------
    alpha_p : float
        Prescribed rebound thrust-to-weight ratio [-].
    weight : float
        Robot weight ``m_T g`` [N].
    """

    alpha_p: float
    weight: float

    criterion: ClassVar[Criterion] = Criterion.C1
    #: The rebound thrust is on while the vertical speed is at or above this [m/s].
    threshold: ClassVar[float] = 0.0

    def __post_init__(self) -> None:
        if not self.alpha_p >= 0.0:
            raise ValueError(f"alpha_p = {self.alpha_p!r} is not allowed: it must be >= 0")
        if not self.weight > 0.0:
            raise ValueError(f"weight = {self.weight!r} N is not allowed: it must be > 0")

    def free_parameter(self, robot: Robot) -> FreeParameter:
        """``alpha_p`` [-] in ``[0, robot.alpha_max]`` (see :func:`thrust_level_parameter`).

        Parameters
        ----------
        robot : Robot
            The robot (its ``alpha_max``).

        Returns
        -------
        FreeParameter
        """
        return thrust_level_parameter(robot, self.criterion, self.with_value(robot.alpha_max))

    def with_value(self, value: float) -> "ConstantReboundThrust":
        """The same strategy at ``alpha_p = value``.

        Parameters
        ----------
        value : float
            Prescribed thrust-to-weight [-], >= 0.

        Returns
        -------
        ConstantReboundThrust
        """
        return ConstantReboundThrust(alpha_p=float(value), weight=self.weight)

    def __call__(self, phase: Phase, t: float, state: HybridState) -> tuple[float, float]:
        if phase is Phase.REBOUND and state.vy >= 0.0:
            return self.alpha_p * self.weight, 0.0
        return 0.0, 0.0

    def switching_functions(self, phase: Phase) -> list[SwitchingFunction]:
        """The rebound ends at apex (``vy = 0``), so no switch inside a phase.

        Parameters
        ----------
        phase : Phase
            The hop phase.

        Returns
        -------
        list of SwitchingFunction
            Empty.
        """
        return []

    def describe(self) -> dict:
        """Inputs of this policy for result files."""
        return {"strategy": "C1", "alpha_p": self.alpha_p}


@dataclass(frozen=True)
class PairThrustPolicy:
    """Adapt a per-motor-pair policy ``f(phase, t, state) -> (F12, F34)`` to ``(U1, U2)``."""

    pair_policy: Callable[[Phase, float, HybridState], tuple[float, float]]

    def __call__(self, phase: Phase, t: float, state: HybridState) -> tuple[float, float]:
        f12, f34 = self.pair_policy(phase, t, state)
        return f12 + f34, f12 - f34


def describe_policy(obj: object, *, key: str = "strategy") -> dict:
    """``obj.describe()`` for result files, or ``{key: <class name>}`` when ``obj`` has no ``describe``.

    Parameters
    ----------
    obj : object
        A policy (or any object that may have a ``describe()`` method).
    key : str, optional
        The key of the class name when ``obj`` has no ``describe``.

    Returns
    -------
    dict
    """
    describe = getattr(obj, "describe", None)
    return describe() if describe else {key: type(obj).__name__}
