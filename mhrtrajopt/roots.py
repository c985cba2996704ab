"""Brent's bracketing root finder, step for step as :func:`scipy.optimize.brentq`.

The steady-state searches, maps and guesses find scalar roots of simulated
quantities; that is all they need of SciPy's optimisers. Importing
:mod:`scipy.optimize` costs about 0.4-0.7 s per process (measured: every
worker of a sweep and every command pays it), so this module carries the
same algorithm: SciPy's C implementation (Brent 1973, as in ``brentq.c``)
transcribed operation for operation, so the iterates and the root are
bit-identical to ``scipy.optimize.brentq`` for the same arguments (the tests
compare them on random functions, with SciPy as the reference).
"""

from __future__ import annotations

import math
from typing import Callable

__all__ = ["brentq"]

_EPS = 2.220446049250313e-16  # numpy.finfo(float).eps


def brentq(f: Callable[[float], float], a: float, b: float, *, xtol: float = 2e-12, rtol: float = 4 * _EPS,
           maxiter: int = 100) -> float:
    """A root of ``f`` in the bracket ``[a, b]`` (``f(a)`` and ``f(b)`` of opposite signs).

    Parameters
    ----------
    f : callable
        ``f(x) -> float``; continuous on ``[a, b]``.
    a, b : float
        The bracket.
    xtol, rtol : float
        The root is within ``xtol + rtol |x|`` of a sign change of ``f`` (``xtol > 0``, ``rtol >= 4 eps``).
    maxiter : int
        Most iterations.

    Returns
    -------
    float
        The root, as :func:`scipy.optimize.brentq` returns it.

    Raises
    ------
    ValueError
        ``f(a)`` and ``f(b)`` have the same sign, ``f`` gave NaN, or a tolerance is out of range.
    RuntimeError
        No convergence in ``maxiter`` iterations.
    """
    if not xtol > 0:
        raise ValueError(f"xtol too small ({xtol:g} <= 0)")
    if not rtol >= 4 * _EPS:
        raise ValueError(f"rtol too small ({rtol:g} < {4 * _EPS:g})")

    if maxiter < 0:
        raise ValueError("maxiter should be > 0")

    def value(x: float) -> float:
        fx = float(f(x))  # as SciPy's C code reads it: a double
        if math.isnan(fx):
            raise ValueError(f"The function value at x={x:f} is NaN; solver cannot continue.")
        return fx

    xpre, xcur = float(a), float(b)
    xblk = fblk = spre = scur = 0.0
    fpre, fcur = value(xpre), value(xcur)
    if fpre == 0:
        return xpre
    if fcur == 0:
        return xcur
    if math.copysign(1.0, fpre) == math.copysign(1.0, fcur):
        raise ValueError("f(a) and f(b) must have different signs")
    for _ in range(maxiter):
        if fpre != 0 and fcur != 0 and math.copysign(1.0, fpre) != math.copysign(1.0, fcur):
            xblk, fblk = xpre, fpre
            spre = scur = xcur - xpre
        if abs(fblk) < abs(fcur):
            xpre, xcur, xblk = xcur, xblk, xcur
            fpre, fcur, fblk = fcur, fblk, fcur
        delta = (xtol + rtol * abs(xcur)) / 2
        sbis = (xblk - xcur) / 2
        if fcur == 0 or abs(sbis) < delta:
            return xcur
        if abs(spre) > delta and abs(fcur) < abs(fpre):
            if xpre == xblk:  # interpolate
                stry = -fcur * (xcur - xpre) / (fcur - fpre)
            else:  # extrapolate
                dpre = (fpre - fcur) / (xpre - xcur)
                dblk = (fblk - fcur) / (xblk - xcur)
                stry = -fcur * (fblk * dblk - fpre * dpre) / (dblk * dpre * (fblk - fpre))
            if 2 * abs(stry) < min(abs(spre), 3 * abs(sbis) - delta):  # a good short step
                spre, scur = scur, stry
            else:  # bisect
                spre = scur = sbis
        else:  # bisect
            spre = scur = sbis
        xpre, fpre = xcur, fcur
        if abs(scur) > delta:
            xcur += scur
        else:
            xcur += delta if sbis > 0 else -delta
        fcur = value(xcur)
    raise RuntimeError(f"Failed to converge after {maxiter} iterations, value is {xcur}.")
