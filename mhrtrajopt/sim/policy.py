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
"""

from __future__ import annotations

import enum
from dataclasses import dataclass
from typing import Callable, NamedTuple, Protocol, runtime_checkable

from mhrtrajopt.options import parse_choice

__all__ = [
    "Phase",
    "HybridState",
    "ThrustPolicy",
    "SwitchingFunction",
    "NoThrust",
    "ConstantReboundThrust",
    "PairThrustPolicy",
    "describe_policy",
]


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


#: ``g(t, state) -> float``: a policy's switch happens where it changes sign (see the module docstring).
SwitchingFunction = Callable[[float, HybridState], float]


@runtime_checkable
class ThrustPolicy(Protocol):
    """Protocol of a thrust policy (see the module docstring)."""

    def __call__(self, phase: Phase, t: float, state: HybridState) -> tuple[float, float]:
        """Commanded ``(U1, U2)`` [N]."""
        ...


@dataclass(frozen=True)
class NoThrust:
    """Criterion C0: the motors stay off for the whole hop."""

    def __call__(self, phase: Phase, t: float, state: HybridState) -> tuple[float, float]:
        return 0.0, 0.0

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

    def __post_init__(self) -> None:
        if not self.alpha_p >= 0.0:
            raise ValueError(f"alpha_p = {self.alpha_p!r} is not allowed: it must be >= 0")
        if not self.weight > 0.0:
            raise ValueError(f"weight = {self.weight!r} N is not allowed: it must be > 0")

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
