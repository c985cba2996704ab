"""Scale a robot to another total mass and body-mass fraction (the critical-TWR map's robots).

The paper's map of the critical rebound thrust over robot size scales the
prototype's losses with the mass: drag with ``m_T^(2/3)``, the touchdown and
liftoff losses through the mass ratio ``m_B / m_T``, and the stance losses by
a fitted rule. Here the losses are not scaled by hand: the robot's parameters
are, and the one model turns them into losses. The rule (see
:func:`scale_robot`) keeps the robot geometrically similar and its stance
dynamically similar, so that at a given hop height

* the touchdown loss (the leg's share ``m_L / m_T`` of the impact kinetic
  energy) and the liftoff loss (the leg's share of the body's kinetic energy)
  change exactly through the new mass ratio, by the model's impact maps;
* the drag force per unit weight changes as ``m_T^(2/3) / m_T``;
* the band's stance loss keeps the same damping ratio, so the same fraction
  of the stance energy is lost at the same stance frequency.
"""

from __future__ import annotations

import math

from mhrtrajopt.model.parameters import Robot

__all__ = ["scale_robot", "length_scale", "SCALING_RULE"]

#: The scaling rule in words, field by field (written into result files).
SCALING_RULE = {
    "m_body, m_leg": "m_total * body_fraction, m_total * (1 - body_fraction)",
    "L1, L2, L3, d_motor": "* s, with the length scale s = (m_total / m_total0)^(1/3) (geometric similarity)",
    "I_body, I_leg": "* (m / m0) * s^2 (mass times length squared, per body)",
    "k_drag": "* (m_total / m_total0)^(2/3) (frontal area)",
    "k_spring": "* m_body / m_body0 (stance frequency sqrt(k_spring / m_body) kept)",
    "b_stance": "* m_body / m_body0 (stance damping ratio b / (2 sqrt(k_spring m_body)) kept)",
    "r_prestretch": "kept (band preload k_spring r_prestretch stays the same multiple of the body weight)",
    "r_max": "* s, and no more than the same fraction of the stretch at which the centre of mass would reach "
             "the foot (l_f(r) = 0) as on the original robot",
    "thrust_max_per_motor": "* m_total / m_total0 (alpha_max kept)",
    "rotor_area": "* s^2",
    "tau_motor, mu_friction, rotor_fm, rho_air, g": "kept",
}


def length_scale(robot: Robot, m_total: float) -> float:
    """Geometric length scale ``s = (m_total / m_T)^(1/3)`` of a robot scaled to ``m_total`` [-].

    Parameters
    ----------
    robot : Robot
        The robot scaled from (its total mass ``m_T`` [kg]).
    m_total : float
        The scaled robot's total mass [kg].

    Returns
    -------
    float
        ``s`` [-].
    """
    return (m_total / robot.m_total) ** (1.0 / 3.0)


def _zero_clearance_stretch(robot: Robot, body_fraction: float, s: float) -> float:
    """Band stretch at which the whole-robot CM reaches the foot, ``l_f(r) = 0`` [m]."""
    return s * (robot.L2 / body_fraction + robot.L1 - robot.L3)


def scale_robot(robot: Robot, m_total: float, body_fraction: float) -> Robot:
    """The robot scaled to a total mass and a body-mass fraction.

    The rule, with ``s = (m_total / m_T0)^(1/3)`` the length scale of a
    geometrically similar robot and the subscript 0 for ``robot``:

    * masses: ``m_body = m_total body_fraction``, ``m_leg = m_total - m_body``;
    * lengths ``L1, L2, L3, d_motor`` times ``s``; inertias times
      ``(m / m0) s^2`` (each body its own mass ratio);
    * drag ``k_drag`` times ``(m_total / m_T0)^(2/3)`` (the paper's rule);
    * stance: ``k_spring`` and ``b_stance`` times ``m_body / m_body0``, so the
      band's stance frequency ``sqrt(k_spring / m_body)`` and damping ratio
      ``b_stance / (2 sqrt(k_spring m_body))`` stay the robot's (the body is
      the mass that rides on the bands while the foot is pinned); the
      pre-stretch ``r_prestretch`` is kept, so the preload stays the same
      multiple of the body weight;
    * stroke limit ``r_max`` times ``s``, capped (only when the body fraction
      rises) at the robot's own fraction of the stretch at which the
      whole-robot centre of mass would reach the foot, so the scaled robot
      stays geometrically valid;
    * thrust per motor times ``m_total / m_T0`` (``alpha_max`` kept); rotor
      disk area times ``s^2``; motor lag, friction, figure of merit, air
      density and gravity kept.

    Touchdown and liftoff losses then follow from the new mass ratio through
    the model's impact maps. Scaling a robot to its own mass and fraction
    returns it (to rounding of ``m_total * body_fraction``).

    Parameters
    ----------
    robot : Robot
        The robot to scale.
    m_total : float
        New total mass [kg], > 0.
    body_fraction : float
        New body-mass fraction ``m_B / m_T`` [-], in (0, 1).

    Returns
    -------
    Robot
        The scaled robot.

    Raises
    ------
    ValueError
        If ``m_total`` or ``body_fraction`` is out of range, or the scaled
        geometry has no room for a stroke.
    """
    if isinstance(m_total, bool) or not isinstance(m_total, (int, float)) or not math.isfinite(m_total) \
            or m_total <= 0:
        raise ValueError(f"m_total = {m_total!r} kg is not allowed: it must be a finite number > 0")
    if isinstance(body_fraction, bool) or not isinstance(body_fraction, (int, float)) \
            or not 0.0 < body_fraction < 1.0:
        raise ValueError(f"body_fraction = {body_fraction!r} is not allowed: it must lie in (0, 1) "
                         "(m_body / m_total)")
    m_total, body_fraction = float(m_total), float(body_fraction)
    s = length_scale(robot, m_total)
    mass_ratio = m_total / robot.m_total
    m_body = m_total * body_fraction
    m_leg = m_total - m_body
    body_ratio, leg_ratio = m_body / robot.m_body, m_leg / robot.m_leg
    zero_0 = _zero_clearance_stretch(robot, robot.body_fraction, 1.0)
    zero_new = _zero_clearance_stretch(robot, body_fraction, s)
    if not zero_new > 0.0:
        raise ValueError(
            f"body_fraction = {body_fraction!r}: the scaled leg geometry puts the centre of mass below the foot "
            "at any stroke (L2 / body_fraction + L1 - L3 <= 0); choose a smaller body_fraction"
        )
    r_max = min(s * robot.r_max, robot.r_max * (zero_new / zero_0))
    return robot.replace(
        m_body=m_body,
        m_leg=m_leg,
        I_body=robot.I_body * body_ratio * s * s,
        I_leg=robot.I_leg * leg_ratio * s * s,
        k_spring=robot.k_spring * body_ratio,
        b_stance=robot.b_stance * body_ratio,
        L1=robot.L1 * s,
        L2=robot.L2 * s,
        L3=robot.L3 * s,
        d_motor=robot.d_motor * s,
        k_drag=robot.k_drag * mass_ratio ** (2.0 / 3.0),
        r_max=r_max,
        thrust_max_per_motor=robot.thrust_max_per_motor * mass_ratio,
        rotor_area=robot.rotor_area * s * s,
    )
