"""User constraints on named quantities at named points of a hop.

Two kinds, both built from the named quantities of :mod:`mhrtrajopt.ocp.points`:

* :class:`Bound`: ``lower <= quantity <= upper`` for a named quantity, the
  form problem files use::

      [[constraints]]
      quantity = "theta"
      at = "rebound.end"
      lower_deg = -10
      upper_deg = 10

  Angles and angular rates may be given in degrees (``lower_deg``,
  ``upper_deg``); everything else is SI. ``quantity = "mu_required"`` bounds
  the friction the stance needs, ``|F_x| <= upper F_y`` (smooth rows; only an
  upper bound).
* :class:`Expression`: ``lower <= fn(q) <= upper`` for a CasADi expression
  of the quantities, from Python::

      Expression(lambda q: q.theta**2 + (0.1 * q.omega)**2, at="rebound.end", upper=0.03)

Each adds labelled rows to the NLP (``"user: theta at rebound.end"``), so a
failed solve names the constraint; the re-simulation checks them again.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Callable, Mapping, Union

import casadi as ca
import numpy as np

from mhrtrajopt.errors import InvalidInput
from mhrtrajopt.ocp.points import Quantities, blocks_at, columns, parse_point, quantities_at

if TYPE_CHECKING:  # pragma: no cover
    from mhrtrajopt.ocp.builder import BuildContext

__all__ = ["Bound", "Expression", "UserConstraint", "constraint_from_mapping", "user_row_bounds", "ANGULAR_UNITS"]

#: Units whose bounds may be given in degrees.
ANGULAR_UNITS = ("rad", "rad/s")


def _number(value: Any, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or math.isnan(value):
        raise InvalidInput(f"{where} = {value!r} ({type(value).__name__}) is not allowed: it must be a number")
    return float(value)


def _check_bounds(lower: float, upper: float, where: str) -> tuple[float, float]:
    lower, upper = _number(lower, f"{where}: lower"), _number(upper, f"{where}: upper")
    if lower > upper:
        raise InvalidInput(f"{where}: lower = {lower!r} > upper = {upper!r}")
    if math.isinf(lower) and math.isinf(upper):
        raise InvalidInput(f"{where}: give a finite lower or upper bound")
    return lower, upper


@dataclass(frozen=True)
class Expression:
    """``lower <= fn(q) <= upper`` at the points ``at`` (see the module docstring)."""

    fn: Callable[[Quantities], ca.SX]
    at: str
    lower: float = -math.inf
    upper: float = math.inf
    name: str = "expression"

    def __post_init__(self) -> None:
        if not callable(self.fn):
            raise InvalidInput(f"constraint {self.name!r}: fn must be callable as fn(quantities) -> expression")
        parse_point(self.at, field=f"constraint {self.name!r}: at")
        lo, hi = _check_bounds(self.lower, self.upper, f"constraint {self.name!r}")
        object.__setattr__(self, "lower", lo)
        object.__setattr__(self, "upper", hi)

    @property
    def label(self) -> str:
        """The rows' label in the NLP, ``"user: <name> at <at>"``."""
        return f"user: {self.name} at {self.at}"

    def rows(self, q: Quantities) -> ca.SX:
        """The constrained expression(s) at the points of one block.

        Parameters
        ----------
        q : Quantities
            The named quantities at the constrained points of one block.

        Returns
        -------
        casadi.SX
            One column of rows.
        """
        return ca.vec(self.fn(q))

    def add(self, ctx: "BuildContext") -> list[tuple[int, int]]:
        """Add the rows to the NLP; returns ``(first row, count)`` per block.

        Parameters
        ----------
        ctx : BuildContext
            The NLP under construction.

        Returns
        -------
        list of tuple of int
            ``(first row, count)`` per block.
        """
        point = parse_point(self.at, field=f"constraint {self.name!r}: at", n_hops=ctx.n_hops)
        out = []
        for block in blocks_at(ctx, point):
            q = quantities_at(ctx, block, columns(block, point.where))
            out.append(ctx.G.add(f"hop {block.hop} {self.label}", self.rows(q), self.lower, self.upper))
        return out

    def bounds(self) -> tuple[float, float]:
        """``(lower, upper)`` of every row."""
        return self.lower, self.upper

    def describe(self) -> dict:
        """Inputs of this constraint for result files (the function as its ``repr``)."""
        return {"kind": "expression", "name": self.name, "at": self.at, "lower": self.lower, "upper": self.upper,
                "fn": repr(self.fn)}

    def structure(self) -> tuple:
        """What the built NLP depends on (the bounds are solve-time numbers)."""
        return ("expression", self.name, self.at, id(self.fn))


@dataclass(frozen=True)
class Bound:
    """``lower <= quantity <= upper`` at the points ``at`` (see the module docstring)."""

    quantity: str
    at: str
    lower: float = -math.inf
    upper: float = math.inf
    name: str = field(default="")

    def __post_init__(self) -> None:
        if not isinstance(self.quantity, str) or not self.quantity:
            raise InvalidInput(f"constraint quantity = {self.quantity!r} is not allowed: give a quantity name")
        parse_point(self.at, field=f"constraint on {self.quantity!r}: at")
        lo, hi = _check_bounds(self.lower, self.upper, f"constraint on {self.quantity!r} at {self.at!r}")
        if self.quantity == "mu_required" and not (math.isinf(lo) and hi >= 0):
            raise InvalidInput(f"constraint on 'mu_required' at {self.at!r}: only an upper bound >= 0 is allowed "
                               f"(got lower = {lo!r}, upper = {hi!r})")
        object.__setattr__(self, "lower", lo)
        object.__setattr__(self, "upper", hi)
        if not self.name:
            object.__setattr__(self, "name", self.quantity)

    @property
    def label(self) -> str:
        """The rows' label in the NLP, ``"user: <name> at <at>"``."""
        return f"user: {self.name} at {self.at}"

    def rows(self, q: Quantities) -> ca.SX:
        """The bounded quantity at the points of one block (for ``mu_required``, ``|F_x| - upper F_y`` as two rows).

        Parameters
        ----------
        q : Quantities
            The named quantities at the constrained points of one block.

        Returns
        -------
        casadi.SX
            One column of rows.
        """
        if self.quantity == "mu_required":  # |F_x| <= mu F_y as two smooth rows, each <= 0
            return ca.vec(ca.vertcat(q.Fx - self.upper * q.Fy, -q.Fx - self.upper * q.Fy))
        return ca.vec(q[self.quantity])

    def bounds(self) -> tuple[float, float]:
        """``(lower, upper)`` of every row (``(-inf, 0)`` for ``mu_required``, whose bound is inside the rows)."""
        if self.quantity == "mu_required":
            return -math.inf, 0.0
        return self.lower, self.upper

    def add(self, ctx: "BuildContext") -> list[tuple[int, int]]:
        """Add the rows to the NLP; returns ``(first row, count)`` per block.

        Parameters
        ----------
        ctx : BuildContext
            The NLP under construction.

        Returns
        -------
        list of tuple of int
            ``(first row, count)`` per block.

        Raises
        ------
        InvalidInput
            The quantity is not one of the model's, or the point does not exist.
        """
        from mhrtrajopt.ocp.points import quantity_names

        valid = quantity_names(ctx.model, ctx.lag)
        if self.quantity not in valid and self.quantity != "mu_required":
            raise InvalidInput(f"constraint quantity = {self.quantity!r} is not a quantity of the "
                               f"{ctx.model.name!r} model; valid: {', '.join([*valid, 'mu_required'])}")
        point = parse_point(self.at, field=f"constraint on {self.quantity!r}: at", n_hops=ctx.n_hops)
        lo, hi = self.bounds()
        out = []
        for block in blocks_at(ctx, point):
            q = quantities_at(ctx, block, columns(block, point.where))
            out.append(ctx.G.add(f"hop {block.hop} {self.label}", self.rows(q), lo, hi))
        return out

    def describe(self) -> dict:
        """Inputs of this constraint for result files."""
        return {"kind": "bound", "quantity": self.quantity, "at": self.at, "lower": self.lower, "upper": self.upper}

    def structure(self) -> tuple:
        # mu_required's bound is inside the rows: part of the structure
        """What the built NLP depends on (the bounds are solve-time numbers, but for ``mu_required``)."""
        return ("bound", self.quantity, self.at) + ((self.upper,) if self.quantity == "mu_required" else ())


#: Either kind of user constraint.
UserConstraint = Union[Bound, Expression]

_KEYS = {"quantity", "at", "lower", "upper", "lower_deg", "upper_deg", "name"}


def constraint_from_mapping(data: Mapping[str, Any], *, source: str, units: Mapping[str, str]) -> Bound:
    """A :class:`Bound` from a problem file's ``[[constraints]]`` table (degrees converted to radians).

    Parameters
    ----------
    data : mapping
        The table.
    source : str
        Where it comes from, for messages.
    units : mapping
        Unit of every valid quantity name (``mu_required`` is always valid).
    """
    if not isinstance(data, Mapping):
        raise InvalidInput(f"{source} = {data!r} is not a table")
    unknown = sorted(set(data) - _KEYS)
    if unknown:
        raise InvalidInput(f"{source}: unknown key(s) {unknown}; valid keys: {', '.join(sorted(_KEYS))}")
    for key in ("quantity", "at"):
        if not isinstance(data.get(key), str):
            raise InvalidInput(f"{source}: {key!r} must be a string, got {data.get(key)!r}")
    quantity = data["quantity"]
    if quantity not in units and quantity != "mu_required":
        raise InvalidInput(f"{source}: quantity = {quantity!r} is not known; valid: "
                           f"{', '.join([*units, 'mu_required'])}")
    bounds = {}
    for side in ("lower", "upper"):
        si, deg = data.get(side), data.get(f"{side}_deg")
        if si is not None and deg is not None:
            raise InvalidInput(f"{source}: give {side!r} [SI] or {side + '_deg'!r} [deg], not both")
        if deg is not None:
            if units.get(quantity) not in ANGULAR_UNITS:
                raise InvalidInput(f"{source}: {side}_deg is only for angles and angular rates; "
                                   f"{quantity!r} is in [{units.get(quantity, '-')}]: use {side!r}")
            bounds[side] = math.radians(_number(deg, f"{source}: {side}_deg"))
        elif si is not None:
            bounds[side] = _number(si, f"{source}: {side}")
    name = data.get("name", "")
    if not isinstance(name, str):
        raise InvalidInput(f"{source}: name must be a string, got {name!r}")
    return Bound(quantity=quantity, at=data["at"], name=name, **bounds)


def user_row_bounds(rows: list[tuple[int, int, int]], lbg: np.ndarray, ubg: np.ndarray,
                    constraints) -> tuple[np.ndarray, np.ndarray]:
    """``lbg, ubg`` with the built user-constraint rows bounded by their constraints' current bounds.

    A solve may change the bounds without rebuilding.

    Parameters
    ----------
    rows : list of tuple of int
        The built user-constraint rows, ``(constraint index, first row, count)``.
    lbg, ubg : numpy.ndarray
        The NLP's constraint bounds (not modified).
    constraints : sequence of UserConstraint
        The constraints, indexed as in ``rows``.

    Returns
    -------
    tuple of numpy.ndarray
        The new ``(lbg, ubg)``.
    """
    lbg, ubg = lbg.copy(), ubg.copy()
    for k, start, n in rows:
        lo, hi = constraints[k].bounds()
        lbg[start:start + n], ubg[start:start + n] = lo, hi
    return lbg, ubg
