"""Piecewise polynomials in SciPy's layout and arithmetic, without importing ``scipy.interpolate``.

The optimiser's interpolants (a transcription's state and control
interpolants, the played-back schedules of the verification) are piecewise
polynomials. :class:`scipy.interpolate.PPoly` is the reference, but importing
``scipy.interpolate`` pulls in ``scipy.optimize``, ``scipy.special`` and
``scipy.sparse``: about 0.43 s of every process that touches the optimiser
(measured on 2 cores, where ``import mhrtrajopt.ocp`` took 0.7 s). :class:`PPoly`
here keeps SciPy's coefficient layout (``c[k, i, ...]`` multiplies
``(t - x[i])**(K - 1 - k)`` on piece ``i``), its attributes (``c``, ``x``,
``extrapolate``, ``axis``) and its evaluation to the bit (the same interval
search and the same power sums, see :meth:`PPoly.__call__`), for ascending
breakpoints and ``extrapolate=True``, the only form the toolbox makes. The
tests compare it with SciPy's bit for bit.
"""

from __future__ import annotations

import numpy as np

__all__ = ["PPoly", "cubic_hermite"]


class PPoly:
    """A piecewise polynomial: SciPy's ``PPoly(c, x)`` for ascending ``x``, extrapolating.

    Parameters
    ----------
    c : array_like
        Coefficients, ``K x m x ...``: ``c[k, i]`` multiplies ``(t - x[i])**(K - 1 - k)`` on piece ``i``
        (highest power first).
    x : array_like
        The ``m + 1`` breakpoints, ascending (equal neighbours make a zero-length piece) [unit of ``t``].

    Raises
    ------
    ValueError
        ``c`` has fewer than two dimensions or no coefficient, ``x`` is not one-dimensional with at least
        two entries, ``c``'s second dimension is not ``len(x) - 1``, or ``x`` is not ascending.
    """

    #: like SciPy's: evaluation outside ``[x[0], x[-1]]`` continues the first or the last piece
    extrapolate = True
    #: like SciPy's: the interpolation axis of ``c``'s trailing dimensions
    axis = 0

    def __init__(self, c, x) -> None:
        c = np.asarray(c)
        x = np.ascontiguousarray(x, dtype=np.float64)
        if c.ndim < 2:
            raise ValueError(f"PPoly coefficients must be at least 2-dimensional (shape {c.shape})")
        if x.ndim != 1 or x.size < 2:
            raise ValueError(f"PPoly breakpoints must be 1-dimensional with at least 2 entries (shape {x.shape})")
        if c.shape[0] == 0:
            raise ValueError("a PPoly needs at least one coefficient per piece")
        if c.shape[1] != x.size - 1:
            raise ValueError(f"PPoly has {c.shape[1]} pieces of coefficients for {x.size} breakpoints (needs "
                             f"{x.size - 1})")
        if not np.all(np.diff(x) >= 0):
            raise ValueError("PPoly breakpoints must be ascending")
        if np.iscomplexobj(c):
            raise ValueError("PPoly coefficients must be real")
        self.c = np.ascontiguousarray(c, dtype=np.float64)
        self.x = x

    def __call__(self, t) -> np.ndarray:
        """The polynomial at ``t``: shape ``t.shape + c.shape[2:]``.

        SciPy's arithmetic: piece ``i`` with ``x[i] <= t < x[i + 1]`` (the last piece at ``t = x[-1]``,
        the first below ``x[0]``, the last above ``x[-1]``), ``s = t - x[i]``, and the sum
        ``c[K-1] + c[K-2] s + c[K-3] s s + ...`` accumulated from the constant term up, the powers by
        repeated multiplication.

        Parameters
        ----------
        t : float or array_like
            Where to evaluate [unit of ``x``].

        Returns
        -------
        numpy.ndarray
        """
        t = np.asarray(t)
        shape = t.shape
        flat = np.ascontiguousarray(t.ravel(), dtype=np.float64)
        k, m = self.c.shape[:2]
        c = self.c.reshape(k, m, -1)
        piece = np.clip(np.searchsorted(self.x, flat, side="right") - 1, 0, m - 1)
        s = flat - self.x[piece]
        res = np.zeros((flat.size, c.shape[2]))
        z = np.ones(flat.size)
        with np.errstate(invalid="ignore", over="ignore"):  # inf and nan propagate, as in SciPy's loop
            for kp in range(k):
                res = res + c[k - kp - 1, piece] * z[:, None]
                if kp < k - 1:
                    z = z * s
        res[np.isnan(flat)] = np.nan  # SciPy finds no piece for nan (a constant piece would hide it)
        return res.reshape(shape + self.c.shape[2:])

    def __repr__(self) -> str:
        return f"PPoly(order {self.c.shape[0]}, {self.c.shape[1]} pieces on [{self.x[0]:g}, {self.x[-1]:g}])"


def cubic_hermite(x, y, dydx) -> PPoly:
    """The cubic Hermite interpolant through ``(x, y)`` with slopes ``dydx``: SciPy's ``CubicHermiteSpline``.

    The same coefficients to the bit (SciPy's formulas in SciPy's order), as a :class:`PPoly`.

    Parameters
    ----------
    x : array_like
        The ``n`` breakpoints, strictly increasing, finite [unit of the abscissa].
    y : array_like
        The values, ``n x ...`` (finite).
    dydx : array_like
        The derivatives at the breakpoints, the shape of ``y`` (finite).

    Returns
    -------
    PPoly

    Raises
    ------
    ValueError
        The shapes do not match, there are fewer than two points, a value is not finite, or ``x`` is not
        strictly increasing.
    """
    x = np.asarray(x, dtype=np.float64)
    y = np.asarray(y, dtype=np.float64)
    dydx = np.asarray(dydx, dtype=np.float64)
    if y.shape != dydx.shape:
        raise ValueError(f"cubic_hermite: y {y.shape} and dydx {dydx.shape} must have the same shape")
    if x.ndim != 1 or x.size < 2 or y.ndim < 1 or y.shape[0] != x.size:
        raise ValueError(f"cubic_hermite: x must be 1-dimensional with at least 2 entries and y's first "
                         f"dimension its length (x {x.shape}, y {y.shape})")
    if not (np.all(np.isfinite(x)) and np.all(np.isfinite(y)) and np.all(np.isfinite(dydx))):
        raise ValueError("cubic_hermite: x, y and dydx must contain only finite values")
    dx = np.diff(x)
    if np.any(dx <= 0):
        raise ValueError("cubic_hermite: x must be strictly increasing")
    dxr = dx.reshape((dx.shape[0],) + (1,) * (y.ndim - 1))
    slope = np.diff(y, axis=0) / dxr
    t = (dydx[:-1] + dydx[1:] - 2 * slope) / dxr
    c = np.stack((t / dxr, (slope - dydx[:-1]) / dxr - t, dydx[:-1], y[:-1]))
    return PPoly(c, x)
