"""Private input-validation and output helpers shared by the design modules."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

__all__: list[str] = []


def _out(x: np.ndarray) -> float | np.ndarray:
    """Return a Python float for 0-d results, the array otherwise."""
    x = np.asarray(x, dtype=float)
    return float(x) if x.ndim == 0 else x


def _fmt(x: np.ndarray) -> str:
    """Format the offending value(s) of a failed check for an error message."""
    x = np.asarray(x, dtype=float)
    return f"{float(x):g}" if x.ndim == 0 else np.array2string(x, precision=6)


def _check(name: str, value: ArrayLike, unit: str, *, allow_zero: bool = False) -> np.ndarray:
    """Validate that ``value`` is finite and positive (or non-negative).

    Raises
    ------
    ValueError
        Naming ``name``, the bad value(s) and the allowed range.
    """
    arr = np.asarray(value, dtype=float)
    bad = ~np.isfinite(arr) | ((arr < 0.0) if allow_zero else (arr <= 0.0))
    if np.any(bad):
        allowed = "finite and >= 0" if allow_zero else "finite and > 0"
        shown = arr if arr.ndim == 0 else arr[bad]
        raise ValueError(f"{name} = {_fmt(shown)} {unit} is not allowed; it must be {allowed}")
    return arr
