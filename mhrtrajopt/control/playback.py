"""Feed-forward schedules as piecewise polynomials, so the compiled simulator can fly them.

A feed-forward flown alone (:class:`~mhrtrajopt.control.feedforward.FeedForwardPolicy`)
is a function of the phase time only. The schedules of this package are
piecewise polynomials in it, clipped to the motors' range: constant
(:class:`~mhrtrajopt.control.feedforward.ReboundFeedForward`), a constant
with a linear ramp over its last control period
(:class:`~mhrtrajopt.control.feedforward.TimedReboundFeedForward`), the
optimum's control interpolant
(:class:`~mhrtrajopt.ocp.feedforward.OptimalFeedForward`) and that
interpolant scaled, trimmed and clipped
(:class:`~mhrtrajopt.control.feedforward.TrimmedFeedForward`).
:func:`playback_profiles` writes each as one
piecewise polynomial per phase (:class:`mhrtrajopt.piecewise.PPoly` for the optimum,
:class:`scipy.interpolate.PPoly` for the others) in the playback form of
:class:`~mhrtrajopt.ocp.verify.PlaybackPolicy` (normalised time
``t / duration`` clipped to ``[0, 1]``, then ``max(0, u1)``), which the
compiled integrator evaluates in C; the clips become breakpoints where the
polynomial crosses them. The profile equals the feed-forward to rounding
(the tests check 1e-12 of the thrust range; the timed burst to about
``eps on_time / period``). Any other feed-forward, or a
subclass of one of these that changes ``__call__`` without its own
``playback_profiles()``, has no profile and runs on the SciPy path.
"""

from __future__ import annotations

import math
from typing import Any, Sequence

import numpy as np
from scipy.interpolate import PPoly

from mhrtrajopt.sim.policy import Phase

__all__ = ["playback_profiles", "constant_profile", "timed_profile", "trimmed_profile"]

#: one clip or affine step on the thrust value: ("max", lo), ("min", hi), ("mul", factor), ("add", offset)
_Op = tuple[str, float]


def playback_profiles(feedforward: Any) -> dict[str, tuple[float, PPoly]] | None:
    """Per phase ``(duration [s], PPoly of (U1, U2) [N] in normalised time)`` of ``feedforward``, or None.

    A feed-forward offers its profile with a ``playback_profiles()`` method defined by the same
    class as its ``__call__`` (a subclass that changes ``__call__`` without it is not trusted).

    Parameters
    ----------
    feedforward : FeedForward
        A feed-forward ``(phase, t_in_phase) -> (U1, U2)`` [N].

    Returns
    -------
    dict or None
        By phase name (every phase), the profile that :class:`~mhrtrajopt.ocp.verify.PlaybackPolicy`
        plays back as ``feedforward`` gives it (to rounding); None when it has none.
    """
    cls = type(feedforward)
    owner = next((c for c in cls.__mro__ if "playback_profiles" in vars(c)), None)
    if owner is None or vars(owner).get("__call__") is None or cls.__call__ is not vars(owner)["__call__"]:
        return None
    profiles = feedforward.playback_profiles()
    if profiles is None or set(profiles) != {ph.value for ph in Phase}:
        return None
    return profiles


def constant_profile(u1: float) -> tuple[float, PPoly]:
    """A constant ``U1`` [N] (no ``U2``) as a profile ``(duration [s], PPoly)``.

    Parameters
    ----------
    u1 : float
        Collective thrust [N].

    Returns
    -------
    tuple of (float, scipy.interpolate.PPoly)
    """
    return 1.0, PPoly(np.array([[[float(u1), 0.0]]]), np.array([0.0, 1.0]))


def trimmed_profile(profile: tuple[float, PPoly], *, scale: float, U1_max: float,
                    delta_U1: float | None) -> tuple[float, PPoly] | None:
    """``profile`` as :class:`~mhrtrajopt.control.feedforward.TrimmedFeedForward` changes it.

    ``U1 = max(0, u1)``; with ``scale != 1``: ``min(U1 scale, U1_max)``; with a trim:
    ``min(max(U1 + delta_U1, 0), U1_max)``, each clip a breakpoint where the polynomial crosses it.

    Parameters
    ----------
    profile : (float, PPoly)
        Duration [s] and the base's PPoly of ``(U1, U2)`` [N] (``U2`` must be zero).
    scale : float
        Factor on the thrust [-].
    U1_max : float
        Largest collective thrust [N].
    delta_U1 : float or None
        Trim [N] (None: no trim in this phase).

    Returns
    -------
    tuple of (float, scipy.interpolate.PPoly) or None
        None when the base has a differential thrust.
    """
    ops: list[_Op] = [("max", 0.0)]
    if scale != 1.0:
        ops += [("mul", scale), ("min", U1_max)]
    if delta_U1 is not None:
        ops += [("add", delta_U1), ("max", 0.0), ("min", U1_max)]
    pp = _transformed(profile[1], ops)
    return None if pp is None else (profile[0], pp)


def timed_profile(U1: float, on_time: float, period: float) -> tuple[float, PPoly]:
    """``U1 clip((on_time - t) / period, 0, 1)`` as a profile: full, then a linear ramp to 0 at ``on_time``.

    In normalised time the ramp spans ``period / on_time``, so the profile equals the burst to about
    ``eps on_time / period`` of ``U1`` (3e-14 for a 0.16 s burst at a 1 ms control period).

    Parameters
    ----------
    U1 : float
        Burst thrust [N].
    on_time : float
        Burst length [s].
    period : float
        Control period [s] (the ramp's length).

    Returns
    -------
    tuple of (float, scipy.interpolate.PPoly)
    """
    U1, on, period = float(U1), float(on_time), float(period)
    if on <= 0.0 or U1 == 0.0:
        return constant_profile(0.0)
    start = max(on - period, 0.0)  # the ramp's start [s]
    slope = -U1 * on / period  # per unit of normalised time
    pieces, x = [], [0.0]
    if start > 0.0:
        pieces.append((0.0, U1))
        x.append(start / on)
    pieces.append((slope, U1 * min((on - start) / period, 1.0)))
    x.append(1.0)
    c = np.zeros((2, len(pieces), 2))
    for j, (a, b) in enumerate(pieces):
        c[0, j, 0], c[1, j, 0] = a, b
    return on, PPoly(c, np.array(x))


def _apply(ops: Sequence[_Op], v: float) -> tuple[float, float]:
    """The affine branch ``(a, b)`` (``value = a p + b``) the ops take at the value ``p = v``."""
    a, b = 1.0, 0.0
    for op, arg in ops:
        if op == "mul":
            a, b, v = a * arg, b * arg, v * arg
        elif op == "add":
            b, v = b + arg, v + arg
        elif (op == "max" and not v > arg) or (op == "min" and not v < arg):
            a, b, v = 0.0, arg, arg
    return a, b


def _kinks(ops: Sequence[_Op]) -> list[float]:
    """The values of ``p`` where a clip of ``ops`` can switch on or off."""
    branches, kinks = {(1.0, 0.0)}, []
    for op, arg in ops:
        if op == "mul":
            branches = {(a * arg, b * arg) for a, b in branches}
        elif op == "add":
            branches = {(a, b + arg) for a, b in branches}
        else:
            kinks += [(arg - b) / a for a, b in branches if a != 0.0]
            branches.add((0.0, arg))
    return sorted({k for k in kinks if math.isfinite(k)})


def _transformed(pp: PPoly, ops: Sequence[_Op]) -> PPoly | None:
    """``ops`` applied to the first column of ``pp`` as a PPoly (breakpoints added where a clip switches)."""
    c, x = np.asarray(pp.c, dtype=float), np.asarray(pp.x, dtype=float)
    if c.ndim != 3 or c.shape[2] != 2 or np.any(c[:, :, 1] != 0.0):
        return None  # only schedules without differential thrust
    column = PPoly(c[:, :, 0], x)
    crossings = {r for k in _kinks(ops) for r in _crossings(column, k)} - set(x.tolist())
    # the breakpoints as they are, repeated ones included (a zero-length last piece is the one PPoly evaluates at
    # the end of the phase), with the crossings inside the pieces
    xs = np.sort(np.concatenate([x, np.array(sorted(crossings))]))
    mids = 0.5 * (xs[:-1] + xs[1:])
    piece = np.clip(np.searchsorted(x, mids, side="right") - 1, 0, c.shape[1] - 1)
    branch = np.array([_apply(ops, v) for v in column(mids).tolist()]).reshape(-1, 2)
    low = c[::-1, piece, 0]  # per new piece, the old piece's coefficients, lowest power first
    d = xs[:-1] - x[piece]  # the new pieces' starts in the old pieces' local time
    deg = low.shape[0]
    shifted = np.zeros_like(low)  # Taylor shift: p(w + d) = sum_j w^j sum_{m >= j} C(m, j) d^(m - j) p_m
    for j in range(deg):
        for m in range(j, deg):
            shifted[j] += math.comb(m, j) * d ** (m - j) * low[m]
    shifted *= branch[:, 0]
    shifted[0] += branch[:, 1]
    out = np.zeros((deg, xs.size - 1, 2))
    out[:, :, 0] = shifted[::-1]
    return PPoly(out, xs)


def _crossings(pp: PPoly, k: float) -> list[float]:
    """The times inside ``pp``'s pieces where it equals ``k`` (closed form up to quadratics)."""
    c, x = pp.c, pp.x
    if c.shape[0] > 3:
        return [float(r) for r in pp.solve(k, discontinuity=False, extrapolate=False) if x[0] < r < x[-1]]
    h = np.diff(x)
    c = np.vstack([np.zeros((3 - c.shape[0], c.shape[1])), c])  # a u^2 + b u + (c - k), u in [0, h]
    a, b, d = c[0], c[1], c[2] - k
    with np.errstate(divide="ignore", invalid="ignore"):
        # the cancellation-free roots q / a and d / q, q = -(b + sign(b) sqrt(disc)) / 2 (a nearly straight piece,
        # |a| << |b|, keeps its digits); a straight piece (a = 0) has the one root -d / b
        disc = b * b - 4.0 * a * d
        q = -0.5 * (b + np.copysign(np.sqrt(np.where(disc >= 0.0, disc, np.nan)), b))
        candidates = [np.where(a != 0.0, q / a, np.nan), np.where(q != 0.0, d / q, np.nan)]
    out = []
    for u in candidates:
        inside = np.isfinite(u) & (u > 0.0) & (u < h)
        out += (x[:-1][inside] + u[inside]).tolist()
    return out
