"""Named vector layouts: every state, control and output vector described once.

A :class:`Layout` lists the entries of a vector (name, unit, default
bounds, description). Code outside :mod:`mhrtrajopt.model` asks a layout
for the position of a name instead of writing literal indices, so a model
with another state (the rotor-assisted SLIP, say) needs no edits elsewhere.

Bounds may be numbers or callables of the robot parameters (for example the
stroke limit ``r <= r_max``), resolved with :meth:`Layout.bounds`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Callable, Iterable, Iterator, Sequence, Union

import numpy as np

__all__ = ["Variable", "Layout", "Bound"]

#: A bound: a number, or a function of the robot parameters giving one.
Bound = Union[float, Callable[[Any], float]]


@dataclass(frozen=True)
class Variable:
    """One entry of a vector.

    Parameters
    ----------
    name : str
        Name used by every module (a Python identifier).
    unit : str
        SI unit, e.g. ``"m/s"`` (``"-"`` for none).
    lower, upper : float or callable
        Default bounds used by the optimiser [unit]; a callable takes the
        robot parameters and returns the bound.
    description : str
        What the entry is, for documentation and labels.
    """

    name: str
    unit: str
    lower: Bound = -math.inf
    upper: Bound = math.inf
    description: str = ""

    def __post_init__(self) -> None:
        if not self.name.isidentifier():
            raise ValueError(f"variable name {self.name!r} must be a Python identifier")

    def bounds(self, robot: Any = None) -> tuple[float, float]:
        """Resolved ``(lower, upper)`` for ``robot`` [unit].

        Parameters
        ----------
        robot : Any, optional
            The robot parameters passed to callable bounds (unused by numeric ones).

        Returns
        -------
        tuple of float
            ``(lower, upper)`` [unit].
        """
        resolve = lambda b: float(b(robot)) if callable(b) else float(b)  # noqa: E731
        return resolve(self.lower), resolve(self.upper)

    @property
    def label(self) -> str:
        """``"name [unit]"`` for axes and tables."""
        return f"{self.name} [{self.unit}]"


@dataclass(frozen=True)
class Layout:
    """An ordered set of named entries (see the module docstring).

    Parameters
    ----------
    variables : sequence of Variable
        The entries, in vector order.
    """

    variables: tuple[Variable, ...]
    _index: dict = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "variables", tuple(self.variables))
        index = {v.name: i for i, v in enumerate(self.variables)}
        if len(index) != len(self.variables):
            raise ValueError(f"duplicate names in layout {self.names}")
        object.__setattr__(self, "_index", index)

    @classmethod
    def of(cls, *variables: Variable) -> "Layout":
        """A layout of the given entries.

        Parameters
        ----------
        *variables : Variable
            The entries, in vector order.

        Returns
        -------
        Layout
        """
        return cls(tuple(variables))

    # ---- sizes and names --------------------------------------------------
    @property
    def size(self) -> int:
        """Number of entries."""
        return len(self.variables)

    def __len__(self) -> int:
        return len(self.variables)

    def __iter__(self) -> Iterator[Variable]:
        return iter(self.variables)

    def __contains__(self, name: object) -> bool:
        return name in self._index

    @property
    def names(self) -> tuple[str, ...]:
        """Entry names in order."""
        return tuple(v.name for v in self.variables)

    @property
    def units(self) -> tuple[str, ...]:
        """Entry units in order."""
        return tuple(v.unit for v in self.variables)

    def __getitem__(self, name: str) -> Variable:
        return self.variables[self.index(name)]

    # ---- positions ----------------------------------------------------------
    def index(self, name: str) -> int:
        """Position of ``name``; an unknown name is an error listing the valid ones.

        Parameters
        ----------
        name : str
            An entry name.

        Returns
        -------
        int
            Its position in the vector.

        Raises
        ------
        KeyError
            ``name`` is not an entry.
        """
        try:
            return self._index[name]
        except KeyError:
            raise KeyError(f"unknown entry {name!r}; valid: {', '.join(self.names)}") from None

    def indices(self, names: Iterable[str]) -> list[int]:
        """Positions of several names, in the order given.

        Parameters
        ----------
        names : iterable of str
            Entry names.

        Returns
        -------
        list of int
        """
        return [self.index(n) for n in names]

    def without(self, *names: str) -> list[str]:
        """The names of this layout except ``names`` (which must exist), in order.

        Parameters
        ----------
        *names : str
            Entry names to leave out.

        Returns
        -------
        list of str
        """
        for n in names:
            self.index(n)
        return [n for n in self.names if n not in names]

    # ---- values ---------------------------------------------------------------
    def get(self, vector: Any, name: str) -> Any:
        """Entry ``name`` of ``vector`` (NumPy array, CasADi matrix or sequence; rows for 2-D).

        Parameters
        ----------
        vector : array_like or casadi.MX or casadi.DM
            A vector (or matrix, one row per entry) in this layout.
        name : str
            The entry name.

        Returns
        -------
        Any
            The entry (or row).
        """
        return vector[self.index(name)]

    def pick(self, vector: Any, names: Sequence[str]) -> Any:
        """Entries ``names`` of ``vector`` (rows for 2-D).

        Parameters
        ----------
        vector : array_like or casadi.MX or casadi.DM
            A vector (or matrix, one row per entry) in this layout.
        names : sequence of str
            The entry names, in the order wanted.

        Returns
        -------
        Any
            The entries (or rows).
        """
        return vector[self.indices(names)]

    def to_dict(self, vector: Any) -> dict[str, Any]:
        """``{name: value}`` of a vector (or of the rows of a matrix).

        Parameters
        ----------
        vector : array_like
            A vector (or matrix, one row per entry) in this layout.

        Returns
        -------
        dict of str to float or numpy.ndarray

        Raises
        ------
        ValueError
            ``vector`` does not have one entry (row) per name.
        """
        arr = np.asarray(vector, dtype=float)
        if arr.shape[0] != self.size:
            raise ValueError(f"a vector of {self.size} entries ({', '.join(self.names)}) was expected, "
                             f"got shape {arr.shape}")
        return {n: arr[i] for i, n in enumerate(self.names)}

    def pack(self, values: dict[str, Any] | None = None, default: float | None = None, **kwargs: Any) -> np.ndarray:
        """A vector from named values; missing names take ``default`` (an error if None).

        Parameters
        ----------
        values : dict of str to float, optional
            Values by entry name.
        default : float, optional
            The value of the entries not given; None makes a missing entry an error.
        **kwargs : float
            More values by entry name (they override ``values``).

        Returns
        -------
        numpy.ndarray
            The vector, in layout order.

        Raises
        ------
        KeyError
            An unknown name, or a missing one without ``default``.
        """
        values = {**(values or {}), **kwargs}
        unknown = sorted(set(values) - set(self.names))
        if unknown:
            raise KeyError(f"unknown entries {unknown}; valid: {', '.join(self.names)}")
        out = np.empty(self.size)
        for i, n in enumerate(self.names):
            if n in values:
                out[i] = values[n]
            elif default is None:
                raise KeyError(f"no value for {n!r}")
            else:
                out[i] = default
        return out

    def bounds(self, robot: Any = None) -> tuple[np.ndarray, np.ndarray]:
        """Default ``(lower, upper)`` vectors for ``robot``.

        Parameters
        ----------
        robot : Any, optional
            The robot parameters passed to callable bounds.

        Returns
        -------
        tuple of numpy.ndarray
            ``(lower, upper)``, in layout order [each entry's unit].
        """
        lo, hi = zip(*(v.bounds(robot) for v in self.variables)) if self.variables else ((), ())
        return np.array(lo, dtype=float), np.array(hi, dtype=float)

    def with_bounds(self, **bounds: tuple[Bound, Bound]) -> "Layout":
        """A copy with the default bounds of some entries replaced (``name=(lower, upper)``).

        Parameters
        ----------
        **bounds : tuple of Bound
            ``name=(lower, upper)`` for each entry to change [the entry's unit]; a bound may be callable of
            the robot parameters.

        Returns
        -------
        Layout
        """
        for n in bounds:
            self.index(n)
        return Layout(tuple(
            Variable(v.name, v.unit, *bounds[v.name], v.description) if v.name in bounds else v
            for v in self.variables
        ))

    def __add__(self, other: "Layout") -> "Layout":
        return Layout(self.variables + other.variables)
