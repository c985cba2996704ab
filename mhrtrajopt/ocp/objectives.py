"""Objective terms of the hop NLP: the built-in ones and the user's own.

The objective is a weighted sum of terms. Built-in terms (:class:`Builtin`):

* ``twr_cyc``: cycle-mean thrust-to-weight over the hop(s) [-];
* ``impulse``: collective thrust impulse per hop [N s];
* ``electrical_energy``: rotor electrical energy per hop [J];
* ``mean_power``: mean rotor electrical power [W];
* ``thrust_rate``: the thrust-rate regulariser, ``sum (du / W)^2 / dtau / T`` over the
  controls of every phase [1/s].

User terms are CasADi expressions of the named quantities of
:mod:`mhrtrajopt.ocp.points`: a :class:`Mayer` term at a point (summed over the
points and hops it covers) and a :class:`Lagrange` term integrated over a phase
with the transcription's quadrature::

    from mhrtrajopt.ocp import Builtin, Lagrange, Mayer
    extra = (Builtin("thrust_rate", 0.1),
             Mayer(lambda q: q.theta**2, at="rebound.end", weight=10.0),
             Lagrange(lambda q: q.U2**2, phase="rebound", weight=1e-3))
    problem = problem.with_values(objective="electrical_energy", extra_objectives=extra)
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Callable, Protocol, Union

import casadi as ca
import numpy as np

from mhrtrajopt.errors import InvalidInput
from mhrtrajopt.model.protocol import HOP_PHASES
from mhrtrajopt.options import parse_choice
from mhrtrajopt.ocp.points import Quantities, blocks_at, columns, parse_point, quantities_at

if TYPE_CHECKING:  # pragma: no cover
    from mhrtrajopt.ocp.builder import BuildContext

__all__ = ["BuiltinObjective", "ObjectiveTerm", "Builtin", "Mayer", "Lagrange", "objective_expression",
           "parse_objective"]


class BuiltinObjective(str, enum.Enum):
    """The built-in objective terms (see the module docstring)."""

    TWR_CYC = "twr_cyc"
    IMPULSE = "impulse"
    ELECTRICAL_ENERGY = "electrical_energy"
    MEAN_POWER = "mean_power"
    THRUST_RATE = "thrust_rate"

    @classmethod
    def parse(cls, value) -> "BuiltinObjective":
        """The term named ``value``; an error lists the valid names.

        Parameters
        ----------
        value : str or BuiltinObjective
            A member or its value (any case): ``twr_cyc``, ``impulse``, ``electrical_energy``,
            ``mean_power``, ``thrust_rate``.

        Returns
        -------
        BuiltinObjective

        Raises
        ------
        InvalidInput
            ``value`` names no term.
        """
        return parse_choice(cls, value, "unknown objective", "valid objectives", lambda v: str(v).lower())


class ObjectiveTerm(Protocol):
    """What every objective term provides."""

    weight: float

    def expression(self, ctx: "BuildContext") -> ca.SX:
        """The (unweighted) term as an expression of the NLP variables and parameters.

        Parameters
        ----------
        ctx : BuildContext
            The NLP under construction.

        Returns
        -------
        casadi.SX
        """
        ...

    def describe(self) -> dict:
        """The term for result files and the problem's structure."""
        ...


def _check_weight(weight: float, what: str) -> float:
    if isinstance(weight, bool) or not isinstance(weight, (int, float)) or not math.isfinite(weight) or weight < 0:
        raise InvalidInput(f"{what}: weight = {weight!r} is not allowed: it must be a finite number >= 0")
    return float(weight)


@dataclass(frozen=True)
class Builtin:
    """A built-in term by name, with a weight."""

    name: BuiltinObjective | str
    weight: float = 1.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "name", BuiltinObjective.parse(self.name))
        object.__setattr__(self, "weight", _check_weight(self.weight, f"objective term {self.name.value!r}"))

    def expression(self, ctx: "BuildContext") -> ca.SX:
        """The (unweighted) built-in term (per hop for impulse and energy, of the whole problem otherwise).

        Parameters
        ----------
        ctx : BuildContext
            The NLP under construction.

        Returns
        -------
        casadi.SX
        """
        return _builtin(ctx, self.name)

    def describe(self) -> dict:
        """The term for result files and the problem's structure: ``{term, weight}``."""
        return {"term": self.name.value, "weight": self.weight}


@dataclass(frozen=True)
class Mayer:
    """``weight * sum fn(q)`` over the points ``at`` (e.g. ``"rebound.end"``) of every hop it covers."""

    fn: Callable[[Quantities], ca.SX]
    at: str
    weight: float = 1.0
    name: str = "mayer"

    def __post_init__(self) -> None:
        if not callable(self.fn):
            raise InvalidInput(f"Mayer term {self.name!r}: fn must be callable as fn(quantities) -> expression")
        parse_point(self.at, field=f"Mayer term {self.name!r}: at")
        object.__setattr__(self, "weight", _check_weight(self.weight, f"Mayer term {self.name!r}"))

    def expression(self, ctx: "BuildContext") -> ca.SX:
        """The (unweighted) sum of ``fn(q)`` over the points ``at`` of every hop it covers.

        Parameters
        ----------
        ctx : BuildContext
            The NLP under construction.

        Returns
        -------
        casadi.SX
        """
        point = parse_point(self.at, field=f"Mayer term {self.name!r}: at", n_hops=ctx.n_hops)
        total = 0
        for block in blocks_at(ctx, point):
            total += ca.sum2(ca.vec(self.fn(quantities_at(ctx, block, columns(block, point.where)))).T)
        return total

    def describe(self) -> dict:
        """The term for result files and the problem's structure (the function as its ``repr``)."""
        return {"term": "mayer", "name": self.name, "at": self.at, "weight": self.weight, "fn": repr(self.fn)}


@dataclass(frozen=True)
class Lagrange:
    """``weight * integral fn(q) dt`` over ``phase`` (a phase name or ``"all"``) of every hop."""

    fn: Callable[[Quantities], ca.SX]
    phase: str = "all"
    weight: float = 1.0
    name: str = "lagrange"

    def __post_init__(self) -> None:
        if not callable(self.fn):
            raise InvalidInput(f"Lagrange term {self.name!r}: fn must be callable as fn(quantities) -> expression")
        if self.phase != "all" and self.phase not in HOP_PHASES:
            raise InvalidInput(f"Lagrange term {self.name!r}: phase = {self.phase!r}; valid: all, "
                               f"{', '.join(HOP_PHASES)}")
        object.__setattr__(self, "weight", _check_weight(self.weight, f"Lagrange term {self.name!r}"))

    def expression(self, ctx: "BuildContext") -> ca.SX:
        """The (unweighted) quadrature of ``fn(q) dt`` over the phase(s) of every hop.

        Parameters
        ----------
        ctx : BuildContext
            The NLP under construction.

        Returns
        -------
        casadi.SX
        """
        total = 0
        for block in ctx.blocks:
            if self.phase not in ("all", block.name):
                continue
            cols = [int(c) for c in block.grid.eval_cols]
            values = ca.vec(self.fn(quantities_at(ctx, block, cols))).T
            weights = ca.DM(np.asarray(block.grid.weights)[cols])
            total += block.T * ca.mtimes(values, weights)
        return total

    def describe(self) -> dict:
        """The term for result files and the problem's structure (the function as its ``repr``)."""
        return {"term": "lagrange", "name": self.name, "phase": self.phase, "weight": self.weight,
                "fn": repr(self.fn)}


Term = Union[Builtin, Mayer, Lagrange]


def _totals(ctx: "BuildContext") -> None:
    """Impulse, energy, time and TWR_cyc of the whole problem into the report (once)."""
    if "twr_cyc" in ctx.report:
        return
    impulse = energy = time = 0
    for block in ctx.blocks:
        prefix = f"h{block.hop}.{block.name}"
        impulse += ctx.report[f"{prefix}.U1"]
        energy += ctx.report[f"{prefix}.rotor_power"]
        time += block.T
    ctx.report["impulse"] = impulse
    ctx.report["electrical_energy"] = energy
    ctx.report["time"] = time
    ctx.report["twr_cyc"] = impulse / (ctx.weight * time)
    ctx.report["rate_penalty"] = _rate_penalty(ctx)


def _rate_penalty(ctx: "BuildContext") -> ca.SX:
    total = 0
    for block in ctx.blocks:
        u = block.grid.u_vars
        n_u = u.shape[1]
        du = (u[:, list(range(1, n_u))] - u[:, list(range(n_u - 1))]) / ctx.weight
        dtau = np.diff(block.grid.u_tau)
        total += ca.sum1(ca.sum2(du**2 / ca.repmat(ca.DM(dtau).T, du.shape[0], 1))) / block.T
    return total


def _builtin(ctx: "BuildContext", name: BuiltinObjective) -> ca.SX:
    _totals(ctx)
    r, n = ctx.report, ctx.n_hops
    return {
        BuiltinObjective.TWR_CYC: lambda: r["twr_cyc"],
        BuiltinObjective.IMPULSE: lambda: r["impulse"] / n,
        BuiltinObjective.ELECTRICAL_ENERGY: lambda: r["electrical_energy"] / n,
        BuiltinObjective.MEAN_POWER: lambda: r["electrical_energy"] / r["time"],
        BuiltinObjective.THRUST_RATE: lambda: r["rate_penalty"],
    }[name]()


def objective_expression(ctx: "BuildContext") -> ca.SX:
    """The weighted sum of the problem's objective terms.

    Parameters
    ----------
    ctx : BuildContext
        The NLP under construction.

    Returns
    -------
    casadi.SX
    """
    _totals(ctx)
    total = 0
    for term in ctx.problem.objective_terms:
        value = term.expression(ctx)
        total = total + (value if term.weight == 1.0 else term.weight * value)
    return total


def parse_objective(value, *, source: str = "objective") -> tuple[Term, ...]:
    """Objective terms from a problem file: a built-in name, or a list of ``{term, weight}`` tables.

    Parameters
    ----------
    value : str or list of dict
        A built-in objective name, or a non-empty list of tables with ``term`` (a built-in name) and
        an optional ``weight`` (finite, >= 0).
    source : str, optional
        Where the value comes from, for messages.

    Returns
    -------
    tuple of Builtin

    Raises
    ------
    InvalidInput
        An unknown name or key, a bad weight, or a value of another type.
    """
    if isinstance(value, str):
        return (Builtin(value),)
    if isinstance(value, (list, tuple)) and value:
        terms = []
        for k, item in enumerate(value):
            if not isinstance(item, dict) or "term" not in item:
                raise InvalidInput(f"{source}[{k}] = {item!r}: each term is a table with 'term' (one of "
                                   f"{', '.join(m.value for m in BuiltinObjective)}) and an optional 'weight'")
            unknown = sorted(set(item) - {"term", "weight"})
            if unknown:
                raise InvalidInput(f"{source}[{k}]: unknown key(s) {unknown}; valid keys: term, weight")
            terms.append(Builtin(item["term"], item.get("weight", 1.0)))
        return tuple(terms)
    raise InvalidInput(f"{source} = {value!r} is not allowed: give a built-in objective name "
                       f"({', '.join(m.value for m in BuiltinObjective)}) or a list of {{term, weight}} tables")
