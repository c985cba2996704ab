"""Grids and robot lists of a study, checked before any work (count, range, order, units, names)."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from mhrtrajopt.errors import InvalidInput
from mhrtrajopt.model.parameters import PRESETS, Robot, resolve_robot

__all__ = ["check_grid", "named_robots", "tidy_grid", "grid_error"]


def _shown(value: float, unit: str) -> str:
    return f"{value:g}" if unit in ("", "-") else f"{value:g} {unit}"


def check_grid(values: Any, name: str, unit: str = "-", *, min_points: int = 1, above: float | None = None,
               below: float | None = None, at_least: float | None = None, increasing: bool = False) -> list[float]:
    """Grid values as floats, checked before any work; an error names ``name``, the bad value and what is allowed.

    Parameters
    ----------
    values : sequence of float
        The grid, in the unit the user gave (``unit``).
    name : str
        How the user named it (an option such as ``--map-heights``, or a parameter).
    unit : str
        Its unit for the messages (``"m"``, ``"%"``; ``"-"`` for none).
    min_points : int
        Least number of values.
    above, below, at_least : float, optional
        Open bounds (``above < v < below``) and a closed lower bound (``v >= at_least``).
    increasing : bool
        Require strictly increasing values (else only distinct ones).

    Raises
    ------
    InvalidInput
        A value that is not a finite number or out of range, too few values, a
        repeated value, or (``increasing``) values out of order.
    """
    try:
        items = list(values)
    except TypeError:
        raise InvalidInput(f"{name} = {values!r} is not allowed: give a list of numbers") from None
    allowed = ([f"> {_shown(above, unit)}"] if above is not None else []) + \
        ([f">= {_shown(at_least, unit)}"] if at_least is not None else []) + \
        ([f"< {_shown(below, unit)}"] if below is not None else [])
    out: list[float] = []
    for v in items:
        if isinstance(v, bool) or not isinstance(v, (int, float, np.integer, np.floating)) or not math.isfinite(v):
            raise InvalidInput(f"{name} value {v!r} is not allowed: each value must be a finite number"
                               + ("" if unit in ("", "-") else f" [{unit}]"))
        v = float(v)
        if (above is not None and not v > above) or (at_least is not None and not v >= at_least) \
                or (below is not None and not v < below):
            raise InvalidInput(f"{name} value {_shown(v, unit)} is not allowed: each value must be "
                               f"{' and '.join(allowed)}")
        out.append(v)
    if len(out) < min_points:
        raise InvalidInput(f"{name} has {len(out)} value{'' if len(out) == 1 else 's'} "
                           f"({', '.join(_shown(v, unit) for v in out) or 'none'}): it needs at least {min_points}")
    repeated = sorted({v for v in out if out.count(v) > 1})
    if repeated:
        raise InvalidInput(f"{name} gives {', '.join(_shown(v, unit) for v in repeated)} more than once: "
                           "give each value once")
    if increasing and any(b <= a for a, b in zip(out, out[1:])):
        raise InvalidInput(f"{name} = {', '.join(_shown(v, unit) for v in out)} is not allowed: "
                           "the values must be strictly increasing (smallest first)")
    return out


def tidy_grid(values: np.ndarray) -> list[float]:
    """Grid values rounded to 12 significant digits (0.5, not 0.49999999999999994, in the files).

    Parameters
    ----------
    values : array_like
        The grid values.

    Returns
    -------
    list of float
        The rounded values.
    """
    return [float(f"{v:.12g}") for v in values]


def named_robots(specs: Sequence[str | Robot] | None, default: Sequence[str], *,
                 ideal_motors: bool = False) -> dict[str, Robot]:
    """Robots by name from presets, TOML paths or Robot objects.

    A preset keeps its name, a file its stem, a Robot ``robotN``. With
    ``ideal_motors`` every robot gets ``tau_motor = 0`` (the paper's model) and
    its name the suffix ``-ideal``.

    Parameters
    ----------
    specs : sequence of str or Robot, or None
        Presets, robot TOML paths or Robots (None or empty: ``default``).
    default : sequence of str
        The presets used when ``specs`` is empty.
    ideal_motors : bool
        Set every robot's motor lag to 0.

    Returns
    -------
    dict of str to Robot
        The robots by name, in the given order.

    Raises
    ------
    InvalidInput
        Two robots get the same name.
    """
    out: dict[str, Robot] = {}
    for i, spec in enumerate(specs if specs else default):
        robot = resolve_robot(spec)
        if isinstance(spec, Robot):
            name = f"robot{i + 1}"
        elif str(spec).upper() in PRESETS:
            name = str(spec).upper()
        else:
            name = Path(str(spec)).stem
        if ideal_motors:
            robot, name = robot.replace(tau_motor=0.0), f"{name}-ideal"
        if name in out:
            raise InvalidInput(f"robot name {name!r} is given twice; give each robot once")
        out[name] = robot
    return out


def grid_error(kind: str, text: str, expected: str) -> InvalidInput:
    """The error for a ``--grid`` text that does not parse for a map kind.

    Parameters
    ----------
    kind : str
        The map kind.
    text : str
        The ``--grid`` text.
    expected : str
        What the kind expects.

    Returns
    -------
    InvalidInput
        The error (to raise).
    """
    return InvalidInput(f"--grid {text!r} is not valid for the {kind} map: expected {expected}")
