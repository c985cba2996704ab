"""Limits the simulator derives from the robot and the state instead of fixing them.

* **Phase time limits.** A phase that lasts longer than its limit is reported
  as never ending (``no_touchdown``, ``no_liftoff``, ``no_rebound``). Each
  limit is ``PHASE_TIME_MULTIPLE`` times an estimate of how long the phase
  takes, never below ``PHASE_TIME_FLOOR``:

  - drop: the time to fall from the phase-start foot clearance, starting with
    the phase-start vertical speed, under gravity less the commanded collective
    thrust and the quadratic drag (terminal velocity ``sqrt(m_T g_eff / k_d)``);
  - rebound: the time for gravity less the commanded thrust, with drag, to stop
    the liftoff vertical speed;
  - stance: the half period of the body on the band spring,
    ``pi sqrt(m_B / K_s)``, plus the band's slow creep time ``b_s / K_s``.

  When the commanded thrust at the phase start is at least the weight, the
  robot may never land (drop) or reach an apex (rebound); no estimate exists
  and the floor bounds the phase. ``SimulationOptions.max_phase_time`` replaces
  the derived limits with a fixed one.

* **Ideal-motor threshold.** A first-order motor lag much faster than every
  time scale of the hop changes the thrust impulse of a phase by about
  ``tau_motor / T`` but forces an explicit integrator to steps of order
  ``tau_motor`` (a lag of 1e-9 s would take ~1e9 steps per second simulated).
  Below ``IDEAL_MOTOR_FRACTION`` times the shortest time scale (the stance half
  period, and a sampled policy's period) the simulator uses ideal motors and
  says so.
"""

from __future__ import annotations

import math


__all__ = [
    "PHASE_TIME_MULTIPLE", "PHASE_TIME_FLOOR", "IDEAL_MOTOR_FRACTION", "fall_time", "rise_time",
    "drop_time_limit", "stance_time_limit", "rebound_time_limit", "stance_time_scale", "ideal_motor_threshold",
]

#: A phase may last this many times its estimated duration before it counts as never ending [-].
PHASE_TIME_MULTIPLE = 4.0
#: No phase counts as never ending before this time [s] (the former fixed limit).
PHASE_TIME_FLOOR = 10.0
#: Motor lags below this fraction of the hop's shortest time scale are simulated as ideal motors [-].
IDEAL_MOTOR_FRACTION = 1e-3


def _net_gravity(robot, alpha: float) -> tuple[float, float]:
    """Gravity less the collective thrust ``alpha m_T g`` [m/s^2] and the terminal velocity under it [m/s]."""
    g_eff = robot.g * (1.0 - alpha)
    v_t = math.inf if robot.k_drag == 0.0 else math.sqrt(robot.m_total * g_eff / robot.k_drag)
    return g_eff, v_t


def rise_time(vy0: float, g_eff: float, v_t: float) -> float:
    """Time for ``g_eff`` [m/s^2] and quadratic drag (terminal velocity ``v_t`` [m/s]) to stop a rise at ``vy0`` [s].

    ``(v_t / g_eff) atan(vy0 / v_t)``; ``vy0 / g_eff`` without drag; 0 for ``vy0 <= 0``.

    Parameters
    ----------
    vy0 : float
        Initial vertical speed [m/s] (upwards positive).
    g_eff : float
        Net downward acceleration (gravity less the thrust) [m/s^2], > 0.
    v_t : float
        Terminal velocity of the quadratic drag [m/s] (``inf``: no drag).

    Returns
    -------
    float
        The rise time [s].
    """
    if vy0 <= 0.0:
        return 0.0
    return vy0 / g_eff if math.isinf(v_t) else (v_t / g_eff) * math.atan(vy0 / v_t)


def _rise_height(vy0: float, g_eff: float, v_t: float) -> float:
    if vy0 <= 0.0:
        return 0.0
    return vy0**2 / (2.0 * g_eff) if math.isinf(v_t) else v_t**2 / (2.0 * g_eff) * math.log1p((vy0 / v_t) ** 2)


def fall_time(height: float, vy0: float, g_eff: float, v_t: float) -> float:
    """An upper bound on the time to fall ``height`` [m] starting with vertical speed ``vy0`` [m/s] [s].

    Gravity ``g_eff`` [m/s^2] > 0 and quadratic drag with terminal velocity
    ``v_t`` [m/s]. A rise (``vy0 > 0``) is stopped first and its height added;
    a descent is bounded by the fall from rest, ``(v_t / g_eff) arccosh(exp(g_eff h / v_t^2))``
    (``sqrt(2 h / g_eff)`` without drag).

    Parameters
    ----------
    height : float
        Height to fall [m] (negative counts as 0).
    vy0 : float
        Initial vertical speed [m/s] (upwards positive).
    g_eff : float
        Net downward acceleration [m/s^2], > 0.
    v_t : float
        Terminal velocity of the quadratic drag [m/s] (``inf``: no drag).

    Returns
    -------
    float
        The bound [s].
    """
    t_up = rise_time(vy0, g_eff, v_t)
    h = max(height, 0.0) + _rise_height(vy0, g_eff, v_t)
    if h == 0.0:
        return t_up
    if math.isinf(v_t):
        return t_up + math.sqrt(2.0 * h / g_eff)
    x = g_eff * h / v_t**2  # arccosh(e^x) = x + ln(1 + sqrt(1 - e^-2x)), without overflow
    return t_up + (v_t / g_eff) * (x + math.log1p(math.sqrt(-math.expm1(-2.0 * x))))


def _limit(estimate: float) -> float:
    return max(PHASE_TIME_FLOOR, PHASE_TIME_MULTIPLE * estimate)


def drop_time_limit(robot, foot_clearance: float, vy0: float, alpha: float) -> float:
    """Time limit of a drop from ``foot_clearance`` [m] at vertical speed ``vy0`` [m/s] [s].

    ``alpha`` is the commanded collective thrust-to-weight at the drop start [-];
    at ``alpha >= 1`` the robot may never land and the limit is the floor.

    Parameters
    ----------
    robot : Robot or SlipRobot
        The robot (its mass, gravity, drag and stance time scales).
    foot_clearance : float
        Foot height above the ground at the drop start [m].
    vy0 : float
        Vertical speed at the drop start [m/s].
    alpha : float
        Commanded collective thrust-to-weight ratio [-].

    Returns
    -------
    float
        The limit [s]: ``PHASE_TIME_MULTIPLE`` times the fall time, at least ``PHASE_TIME_FLOOR``.
    """
    if alpha >= 1.0:
        return PHASE_TIME_FLOOR
    g_eff, v_t = _net_gravity(robot, alpha)
    return _limit(fall_time(foot_clearance, vy0, g_eff, v_t))


def rebound_time_limit(robot, vy0: float, alpha: float) -> float:
    """Time limit of a rebound that starts at vertical speed ``vy0`` [m/s] [s].

    ``alpha`` is the commanded collective thrust-to-weight at liftoff [-]; at
    ``alpha >= 1`` no apex may come and the limit is the floor.

    Parameters
    ----------
    robot : Robot or SlipRobot
        The robot (its mass, gravity, drag and stance time scales).
    vy0 : float
        Vertical speed at liftoff [m/s].
    alpha : float
        Commanded collective thrust-to-weight ratio [-].

    Returns
    -------
    float
        The limit [s]: ``PHASE_TIME_MULTIPLE`` times the rise time, at least ``PHASE_TIME_FLOOR``.
    """
    if alpha >= 1.0:
        return PHASE_TIME_FLOOR
    g_eff, v_t = _net_gravity(robot, alpha)
    return _limit(rise_time(vy0, g_eff, v_t))


def stance_time_scale(robot) -> float:
    """Half period of the mass on the leg spring plus the damper's creep time [s].

    The robot says what these are (``stance_half_period``, ``stance_creep_time``): for the
    hopper ``pi sqrt(m_B / K_s)`` and ``b_s / K_s``.

    Parameters
    ----------
    robot : Robot or SlipRobot
        The robot (its mass, gravity, drag and stance time scales).

    Returns
    -------
    float
        The time scale [s].
    """
    return robot.stance_half_period + robot.stance_creep_time


def stance_time_limit(robot) -> float:
    """Time limit of a stance [s].

    Parameters
    ----------
    robot : Robot or SlipRobot
        The robot (its mass, gravity, drag and stance time scales).

    Returns
    -------
    float
        ``PHASE_TIME_MULTIPLE`` times :func:`stance_time_scale`, at least ``PHASE_TIME_FLOOR`` [s].
    """
    return _limit(stance_time_scale(robot))


def ideal_motor_threshold(robot, sample_period: float | None = None) -> float:
    """Motor lags below this are simulated as ideal motors [s].

    ``IDEAL_MOTOR_FRACTION`` times the shortest of the stance half period
    ``pi sqrt(m_B / K_s)`` and the policy's ``sample_period`` [s] (if any);
    about 1e-4 s for the paper's robots. Below it the lag changes a phase's
    thrust impulse by about ``tau_motor / T < 1e-3`` relative.

    Parameters
    ----------
    robot : Robot or SlipRobot
        The robot (its mass, gravity, drag and stance time scales).
    sample_period : float, optional
        The policy's sample period [s] (a sampled controller), or None.

    Returns
    -------
    float
        The threshold [s].
    """
    scales = [robot.stance_half_period]
    if sample_period is not None and sample_period > 0.0:
        scales.append(float(sample_period))
    return IDEAL_MOTOR_FRACTION * min(scales)
