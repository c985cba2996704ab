"""Touchdown loads on the leg and drag-limited fall speed.

At touchdown the foot contact material brings the leg to rest over a short
compression, long before the body can push on it, so the peak axial leg load
depends on the leg mass, the touchdown speed and the foot compression only.
Treating the foot contact as a linear spring, the energy balance
1/2 m v^2 = 1/2 k x^2 gives a peak force m v^2 / x. The touchdown speed after a
drop from apex follows from a point mass falling under quadratic drag.

SI units throughout; numeric functions accept scalars or broadcastable arrays
and return ``float`` for scalar input and :class:`numpy.ndarray` otherwise.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from ._checks import _check, _fmt, _out

__all__ = [
    "STANDARD_GRAVITY",
    "peak_leg_deceleration",
    "peak_leg_force",
    "terminal_velocity",
    "drag_constant_for_terminal_velocity",
    "touchdown_speed",
    "drop_height_for_speed",
]

#: Gravitational acceleration used throughout the paper's load figures [m/s^2].
STANDARD_GRAVITY: float = 9.81


# ---------------------------------------------------------------------------
# touchdown loads
# ---------------------------------------------------------------------------
def peak_leg_deceleration(
    touchdown_speed: ArrayLike, foot_compression: ArrayLike
) -> float | np.ndarray:
    """Peak leg deceleration at touchdown for a linear foot contact [m/s^2].

    A linear contact of stiffness k stopping the leg mass m from speed v over a
    peak compression x obeys 1/2 m v^2 = 1/2 k x^2, so the peak force is
    k x = m v^2 / x and the peak deceleration a = v^2 / x. Divide by
    :data:`STANDARD_GRAVITY` for g's.

    Parameters
    ----------
    touchdown_speed : array_like
        Foot speed at ground contact [m/s], >= 0.
    foot_compression : array_like
        Peak compression of the foot contact material [m], > 0.

    Returns
    -------
    float or numpy.ndarray
        Peak deceleration [m/s^2].
    """
    v = _check("touchdown_speed", touchdown_speed, "m/s", allow_zero=True)
    x = _check("foot_compression", foot_compression, "m")
    return _out(v**2 / x)


def peak_leg_force(
    m_leg: ArrayLike, touchdown_speed: ArrayLike, foot_compression: ArrayLike
) -> float | np.ndarray:
    """Peak axial leg force at touchdown, m_leg v^2 / x [N].

    Parameters
    ----------
    m_leg : array_like
        Leg (unsprung) mass [kg], > 0.
    touchdown_speed : array_like
        Foot speed at ground contact [m/s], >= 0.
    foot_compression : array_like
        Peak compression of the foot contact material [m], > 0.

    Returns
    -------
    float or numpy.ndarray
        Peak force [N].
    """
    m = _check("m_leg", m_leg, "kg")
    return _out(m * np.asarray(peak_leg_deceleration(touchdown_speed, foot_compression)))


# ---------------------------------------------------------------------------
# drop with quadratic drag
# ---------------------------------------------------------------------------
def terminal_velocity(
    m_total: ArrayLike, k_drag: ArrayLike, g: float = STANDARD_GRAVITY
) -> float | np.ndarray:
    """Terminal speed sqrt(m g / k_d) for a drag force k_d v^2 [m/s].

    Parameters
    ----------
    m_total : array_like
        Total robot mass [kg], > 0.
    k_drag : array_like
        Quadratic drag constant k_d = 1/2 rho_air C_d A [kg/m], > 0.
    g : float
        Gravitational acceleration [m/s^2].
    """
    m = _check("m_total", m_total, "kg")
    k = _check("k_drag", k_drag, "kg/m")
    g_ = _check("g", g, "m/s^2")
    return _out(np.sqrt(m * g_ / k))


def drag_constant_for_terminal_velocity(
    m_total: ArrayLike, terminal_velocity: ArrayLike, g: float = STANDARD_GRAVITY
) -> float | np.ndarray:
    """Quadratic drag constant k_d = m g / v_t^2 giving a terminal speed [kg/m].

    Parameters
    ----------
    m_total : array_like
        Total robot mass [kg], > 0.
    terminal_velocity : array_like
        Terminal speed [m/s], > 0.
    g : float
        Gravitational acceleration [m/s^2].
    """
    m = _check("m_total", m_total, "kg")
    vt = _check("terminal_velocity", terminal_velocity, "m/s")
    g_ = _check("g", g, "m/s^2")
    return _out(m * g_ / vt**2)


def touchdown_speed(
    drop_height: ArrayLike, terminal_velocity: ArrayLike, g: float = STANDARD_GRAVITY
) -> float | np.ndarray:
    """Speed after falling from rest through a height with quadratic drag [m/s].

    v = v_t sqrt(1 - exp(-2 g h / v_t^2)); it tends to sqrt(2 g h) for
    h << v_t^2 / g and to v_t for large h.

    Parameters
    ----------
    drop_height : array_like
        Fall height from apex to touchdown [m], >= 0.
    terminal_velocity : array_like
        Terminal speed [m/s], > 0.
    g : float
        Gravitational acceleration [m/s^2].
    """
    h = _check("drop_height", drop_height, "m", allow_zero=True)
    vt = _check("terminal_velocity", terminal_velocity, "m/s")
    g_ = _check("g", g, "m/s^2")
    return _out(vt * np.sqrt(-np.expm1(-2.0 * g_ * h / vt**2)))


def drop_height_for_speed(
    speed: ArrayLike, terminal_velocity: ArrayLike, g: float = STANDARD_GRAVITY
) -> float | np.ndarray:
    """Drop height needed to reach a speed under quadratic drag [m].

    Inverse of :func:`touchdown_speed`: h = -v_t^2 / (2 g) ln(1 - (v / v_t)^2).

    Parameters
    ----------
    speed : array_like
        Target speed [m/s], 0 <= speed < terminal_velocity.
    terminal_velocity : array_like
        Terminal speed [m/s], > 0.
    g : float
        Gravitational acceleration [m/s^2].

    Raises
    ------
    ValueError
        If a speed is at or above the terminal speed (never reached).
    """
    v = _check("speed", speed, "m/s", allow_zero=True)
    vt = _check("terminal_velocity", terminal_velocity, "m/s")
    g_ = _check("g", g, "m/s^2")
    v_b, vt_b = np.broadcast_arrays(v, vt)
    bad = v_b >= vt_b
    if np.any(bad):
        sel = (lambda x: x[bad]) if bad.ndim else (lambda x: x)
        raise ValueError(
            f"speed = {_fmt(sel(v_b))} m/s must be below the terminal velocity "
            f"{_fmt(sel(vt_b))} m/s, which a falling body only approaches"
        )
    return _out(-(vt**2) / (2.0 * g_) * np.log1p(-((v / vt) ** 2)))
