"""The planar two-body hybrid model of the hopper as CasADi Functions.

This module is the single definition of the robot's physics in the toolbox:
the equations of motion, the touchdown and liftoff maps, the foot kinematics
and the energy terms. The simulator, the optimiser and the control design
all call the Functions built here; none of them writes the dynamics again.

Conventions
-----------
Generalised coordinates ``q = [x, y, r, theta]``: whole-robot centre of mass
(CM) position [m], band stretch ``r`` [m] (0 on the hard stop, > 0 when the
body has slid down the leg) and leg angle ``theta`` from vertical [rad],
positive counter-clockwise. The leg axis (foot to top) is
``e = (-sin theta, cos theta)``; ``d(r) = L1 - L3 - r`` is the signed distance
from the leg CM to the body CM along ``e``, and the foot sits at
``CM - l_f(r) e`` with ``l_f(r) = L2 + (m_B/m_T) d(r)``.

With ``M q'' + C(q, q') = Q`` the mass matrix is diagonal,
``M = diag(m_T, m_T, mu, I_B + I_L + mu d^2)``, and

* ``C = [0, m_T g, mu d theta'^2 + f_band, -2 mu d r' theta']`` with the band force ``f_band`` below,
* thrust ``U1`` acts on the body along ``e``; ``U2 d_motor`` is a torque,
* the ground reaction ``F`` acts at the foot through ``J_f^T F``,
* drag ``-k_d |v| v`` acts at the CM;
* the bands only pull: their total force along the leg is ``max(0, K_s (r_sp + r) + b_s r')``
  (smoothed by ``BAND_FORCE_REL m_T g``; with the linear law the band would push in the last fraction
  of a millisecond before liftoff of high hops, which a rubber band cannot do).

Every Function takes the robot parameter vector ``p`` (canonical order of
:class:`mhrtrajopt.model.parameters.Robot`) as its last input, so one built
model serves every robot and the optimiser can make parameters symbolic.

Flight phases are rigid (leg on its stop, ``r = 0``) with flight state
``z = [x, y, theta, vx, vy, omega]``. Stance uses the reduced state
``s = [r, theta, rdot, omega]`` with the foot pinned at ``(foot_x, 0)``.

The drag uses a smoothed speed ``sqrt(vx^2 + vy^2 + eps^2)`` with
``eps = 1e-6`` m/s so that derivatives exist at rest (apex of a vertical hop);
the change to the force is below 1e-7 N for this robot. Drag power is taken
from the same force, so the energy ledger closes exactly. For the same reason
the rotor power ``T^1.5`` is evaluated as ``T (T^2 + eps^2)^(1/4)`` with
``eps = 1e-3`` N (second derivative finite at zero thrust).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import casadi as ca

from mhrtrajopt.model.layout import Layout, Variable
from mhrtrajopt.model.robot_fields import PARAMETER_NAMES
from mhrtrajopt.model.protocol import (
    Actuators, Drawing, ModelDescription, PathCheck, PhaseModel, Transition, guard_function, phase_function,
    state_function,
)

__all__ = ["HopperModel", "hopper_model", "hopper_description", "SPEED_EPS", "THRUST_EPS", "BAND_FORCE_REL", "N_PARAMETERS",
           "FLIGHT_STATE", "STANCE_STATE", "FLIGHT_LAYOUT", "STANCE_LAYOUT", "FOOT_LAYOUT", "PAIR_LAYOUT"]

#: Smoothing speed in the drag law [m/s].
SPEED_EPS = 1e-6
#: Smoothing of the tension-only band relative to the weight: ``max(0, u) ~ 0.5 (u + sqrt(u^2 + eps^2))``
#: with ``eps = BAND_FORCE_REL m_T g`` [N] (6.8e-4 N for R1), so the model stays exactly scale-invariant.
BAND_FORCE_REL = 1e-4
#: Smoothing thrust in the momentum-theory rotor power, ``T^1.5 ~ T (T^2 + eps^2)^(1/4)`` [N];
#: the relative change is below 3e-7 for a rotor thrust above 1 N.
THRUST_EPS = 1e-3
#: Length of the parameter vector ``p``.
N_PARAMETERS = len(PARAMETER_NAMES)
#: Names of the flight state components.
FLIGHT_STATE = ("x", "y", "theta", "vx", "vy", "omega")
#: Names of the stance state components.
STANCE_STATE = ("r", "theta", "rdot", "omega")


class _Params:
    """Symbolic access to the entries of ``p`` by canonical name."""

    def __init__(self, p: ca.SX) -> None:
        for i, name in enumerate(PARAMETER_NAMES):
            setattr(self, name, p[i])
        self.m_T = self.m_body + self.m_leg
        self.mu = self.m_body * self.m_leg / self.m_T
        self.frac_B = self.m_body / self.m_T
        self.frac_L = self.m_leg / self.m_T


def _leg_axis(theta: ca.SX) -> ca.SX:
    return ca.vertcat(-ca.sin(theta), ca.cos(theta))


def _d(P: _Params, r: ca.SX) -> ca.SX:
    return P.L1 - P.L3 - r


def _lf(P: _Params, r: ca.SX) -> ca.SX:
    return P.L2 + P.frac_B * _d(P, r)


def _mass_diag(P: _Params, q: ca.SX) -> ca.SX:
    d = _d(P, q[2])
    return ca.vertcat(P.m_T, P.m_T, P.mu, P.I_body + P.I_leg + P.mu * d**2)


def _linear_band_force(P: _Params, q: ca.SX, qd: ca.SX) -> ca.SX:
    """The band law ``K_s (r_sp + r) + b_s r'`` [N] (pulls the body up the leg when positive)."""
    return P.k_spring * (P.r_prestretch + q[2]) + P.b_stance * qd[2]


def _band_force(P: _Params, q: ca.SX, qd: ca.SX) -> ca.SX:
    """Total band force along the leg, tension only: ``max(0, K_s (r_sp + r) + b_s r')`` smoothed [N].

    ``0.5 (u + sqrt(u^2 + eps^2))`` with ``eps = BAND_FORCE_REL m_T g``: at most ``eps / 2`` above the
    exact clip at ``u = 0`` and ``eps^2 / (4 |u|)`` elsewhere (for R1 below 5e-8 N at ``|u| > 2.5 N``).
    """
    u = _linear_band_force(P, q, qd)
    eps = BAND_FORCE_REL * P.m_T * P.g
    return 0.5 * (u + ca.sqrt(u**2 + eps**2))


def _bias(P: _Params, q: ca.SX, qd: ca.SX) -> ca.SX:
    """Coriolis, centrifugal, gravity and band terms ``C(q, q')`` (the band's damping included)."""
    r = q[2]
    rd, thd = qd[2], qd[3]
    d = _d(P, r)
    return ca.vertcat(
        0,
        P.m_T * P.g,
        P.mu * d * thd**2 + _band_force(P, q, qd),
        -2 * P.mu * d * rd * thd,
    )


def _foot_jacobian(P: _Params, q: ca.SX) -> ca.SX:
    r, theta = q[2], q[3]
    lf = _lf(P, r)
    s, c = ca.sin(theta), ca.cos(theta)
    return ca.vertcat(
        ca.horzcat(1, 0, -P.frac_B * s, lf * c),
        ca.horzcat(0, 1, P.frac_B * c, lf * s),
    )


def _thrust_force(P: _Params, q: ca.SX, u: ca.SX) -> ca.SX:
    theta = q[3]
    U1, U2 = u[0], u[1]
    return ca.vertcat(-U1 * ca.sin(theta), U1 * ca.cos(theta), -U1 * P.frac_L, -U2 * P.d_motor)


def _speed(qd: ca.SX) -> ca.SX:
    return ca.sqrt(qd[0] ** 2 + qd[1] ** 2 + SPEED_EPS**2)


def _drag_force(P: _Params, qd: ca.SX) -> ca.SX:
    speed = _speed(qd)
    return ca.vertcat(-P.k_drag * speed * qd[0], -P.k_drag * speed * qd[1], 0, 0)


def _band_dissipation(P: _Params, q: ca.SX, qd: ca.SX) -> ca.SX:
    """Power the bands dissipate [W]: their force less its conservative part, times the stretch rate.

    ``(f - K_s (r_sp + r)) r'``: ``b_s r'^2`` while the band pulls, and the released spring energy
    ``-K_s (r_sp + r) r'`` where the body outruns the contracting band (the band is slack).
    """
    return (_band_force(P, q, qd) - P.k_spring * (P.r_prestretch + q[2])) * qd[2]


def _kinetic(P: _Params, q: ca.SX, qd: ca.SX) -> ca.SX:
    return 0.5 * ca.dot(_mass_diag(P, q) * qd, qd)


@dataclass(frozen=True)
class HopperModel:
    """The CasADi Functions of the hybrid hopper model (one definition of each).

    Attributes
    ----------
    flight : casadi.Function
        ``(z[6], u[2], p) -> (zdot[6])``: rigid flight, leg on its stop.
    free_flight : casadi.Function
        ``(q[4], qd[4], u[2], p) -> (qdd[4])``: both bodies airborne with the band free to move (the
        leg off its stop: an early liftoff).
    stance : casadi.Function
        ``(q[4], qd[4], u[2], p) -> (qdd[4], grf[2])``: foot pinned, the ground
        reaction force ``(F_x, F_y)`` [N] solved from the contact constraint.
    stance_reduced : casadi.Function
        ``(s[4], foot_x, u[2], p) -> (sdot[4], grf[2])``: the same dynamics on
        the reduced stance state ``[r, theta, rdot, omega]``.
    stance_to_full : casadi.Function
        ``(s[4], foot_x, p) -> (q[4], qd[4])``: CM coordinates of a stance state.
    flight_to_full : casadi.Function
        ``(z[6], p) -> (q[4], qd[4])``.
    touchdown : casadi.Function
        ``(q[4], qd_minus[4], p) -> (qd_plus[4], impulse[2], energy_loss)``.
    liftoff : casadi.Function
        ``(q[4], qd_minus[4], p) -> (qd_plus[4], energy_loss)``.
    foot : casadi.Function
        ``(q[4], qd[4], p) -> (position[2], velocity[2])``.
    locomotion_energy : casadi.Function
        ``(q[4], qd[4], p) -> (LE)`` kinetic + gravity + band energy [J], zero
        at rest upright with the foot on the ground and ``r = 0``.
    kinetic_energy : casadi.Function
        ``(q[4], qd[4], p) -> (KE)`` [J].
    thrust_power : casadi.Function
        ``(q[4], qd[4], u[2], p) -> (power)`` [W], ``Q_thrust . q'``.
    drag_power : casadi.Function
        ``(q[4], qd[4], p) -> (power)`` [W] dissipated by drag (>= 0).
    damping_power : casadi.Function
        ``(q[4], qd[4], p) -> (power)`` [W] dissipated in the bands in stance (>= 0): ``b_s r'^2``
        while they pull, the released spring energy while they are slack.
    rotor_power : casadi.Function
        ``(pair_thrust[2], p) -> (power)`` [W] electrical power of the four
        rotors by momentum theory, two rotors per pair sharing its thrust.
    """

    flight: ca.Function
    free_flight: ca.Function
    stance: ca.Function
    stance_reduced: ca.Function
    stance_to_full: ca.Function
    flight_to_full: ca.Function
    touchdown: ca.Function
    liftoff: ca.Function
    foot: ca.Function
    locomotion_energy: ca.Function
    kinetic_energy: ca.Function
    thrust_power: ca.Function
    drag_power: ca.Function
    damping_power: ca.Function
    rotor_power: ca.Function
    #: ``(q[4], p) -> (body[2], leg[2], foot[2], leg_top[2])`` positions [m] of the body CM, the
    #: leg CM, the foot and the leg top (for drawing)
    points: ca.Function


@functools.cache
def hopper_model() -> HopperModel:
    """Build (once per process) the model's CasADi Functions.

    The result is immutable; repeated calls return the same object.
    """
    p = ca.SX.sym("p", N_PARAMETERS)
    P = _Params(p)
    q = ca.SX.sym("q", 4)
    qd = ca.SX.sym("qd", 4)
    u = ca.SX.sym("u", 2)

    Mdiag = _mass_diag(P, q)
    Jf = _foot_jacobian(P, q)
    generalised = _thrust_force(P, q, u) + _drag_force(P, qd) - _bias(P, q, qd)

    # --- flight: rigid robot on the stop (r = 0, r' = 0) -------------------
    z = ca.SX.sym("z", 6)
    q_fl = ca.vertcat(z[0], z[1], 0, z[2])
    qd_fl = ca.vertcat(z[3], z[4], 0, z[5])
    flight_to_full = ca.Function("flight_to_full", [z, p], [q_fl, qd_fl], ["z", "p"], ["q", "qd"])
    gen_fl = ca.substitute(ca.substitute(generalised, q, q_fl), qd, qd_fl)
    M_fl = ca.substitute(Mdiag, q, q_fl)
    acc_fl = gen_fl / M_fl
    zdot = ca.vertcat(z[3], z[4], z[5], acc_fl[0], acc_fl[1], acc_fl[3])
    flight = ca.Function("flight", [z, u, p], [zdot], ["z", "u", "p"], ["zdot"])

    # --- free flight: no ground contact, the band free (leg off its stop) ------
    free_flight = ca.Function("free_flight", [q, qd, u, p], [generalised / Mdiag], ["q", "qd", "u", "p"], ["qdd"])

    # --- stance: foot pinned, F from the acceleration-level constraint -----
    Q_st = generalised
    Minv = 1.0 / Mdiag
    JMinv = Jf * ca.repmat(Minv.T, 2, 1)
    A = JMinv @ Jf.T
    Jdot_qd = ca.jtimes(Jf @ qd, q, qd)
    grf = -ca.solve(A, JMinv @ Q_st + Jdot_qd)
    qdd = Minv * (Q_st + Jf.T @ grf)
    stance = ca.Function("stance", [q, qd, u, p], [qdd, grf], ["q", "qd", "u", "p"], ["qdd", "grf"])

    s = ca.SX.sym("s", 4)
    foot_x = ca.SX.sym("foot_x")
    r_s, th_s, rd_s, thd_s = s[0], s[1], s[2], s[3]
    lf_s = _lf(P, r_s)
    e_s = _leg_axis(th_s)
    cm = ca.vertcat(foot_x, 0) + lf_s * e_s
    cm_dot = -P.frac_B * rd_s * e_s + lf_s * thd_s * ca.vertcat(-ca.cos(th_s), -ca.sin(th_s))
    q_st = ca.vertcat(cm[0], cm[1], r_s, th_s)
    qd_st = ca.vertcat(cm_dot[0], cm_dot[1], rd_s, thd_s)
    stance_to_full = ca.Function(
        "stance_to_full", [s, foot_x, p], [q_st, qd_st], ["s", "foot_x", "p"], ["q", "qd"]
    )
    qdd_st, grf_st = stance(q_st, qd_st, u, p)
    sdot = ca.vertcat(rd_s, thd_s, qdd_st[2], qdd_st[3])
    stance_reduced = ca.Function(
        "stance_reduced", [s, foot_x, u, p], [sdot, grf_st], ["s", "foot_x", "u", "p"], ["sdot", "grf"]
    )

    # --- impact maps ---------------------------------------------------------
    qd_minus = ca.SX.sym("qd_minus", 4)
    impulse = -ca.solve(A, Jf @ qd_minus)
    qd_plus_td = qd_minus + Minv * (Jf.T @ impulse)
    ke = lambda v: 0.5 * ca.dot(Mdiag * v, v)  # noqa: E731  (local shorthand)
    touchdown = ca.Function(
        "touchdown",
        [q, qd_minus, p],
        [qd_plus_td, impulse, ke(qd_minus) - ke(qd_plus_td)],
        ["q", "qd_minus", "p"],
        ["qd_plus", "impulse", "energy_loss"],
    )
    qd_plus_lo = ca.vertcat(qd_minus[0], qd_minus[1], 0, qd_minus[3])
    liftoff = ca.Function(
        "liftoff",
        [q, qd_minus, p],
        [qd_plus_lo, ke(qd_minus) - ke(qd_plus_lo)],
        ["q", "qd_minus", "p"],
        ["qd_plus", "energy_loss"],
    )

    # --- kinematics and energy -----------------------------------------------
    e = _leg_axis(q[3])
    foot_pos = q[0:2] - _lf(P, q[2]) * e
    foot = ca.Function("foot", [q, qd, p], [foot_pos, Jf @ qd], ["q", "qd", "p"], ["position", "velocity"])
    kinetic = _kinetic(P, q, qd)
    band = 0.5 * P.k_spring * ((P.r_prestretch + q[2]) ** 2 - P.r_prestretch**2)
    le = kinetic + P.m_T * P.g * (q[1] - _lf(P, 0)) + band
    locomotion_energy = ca.Function("locomotion_energy", [q, qd, p], [le], ["q", "qd", "p"], ["LE"])
    kinetic_energy = ca.Function("kinetic_energy", [q, qd, p], [kinetic], ["q", "qd", "p"], ["KE"])
    thrust_power = ca.Function(
        "thrust_power", [q, qd, u, p], [ca.dot(_thrust_force(P, q, u), qd)], ["q", "qd", "u", "p"], ["power"]
    )
    drag_power = ca.Function(
        "drag_power", [q, qd, p], [-ca.dot(_drag_force(P, qd), qd)], ["q", "qd", "p"], ["power"]
    )
    damping_power = ca.Function(
        "damping_power", [q, qd, p], [_band_dissipation(P, q, qd)], ["q", "qd", "p"], ["power"]
    )
    pair = ca.SX.sym("pair_thrust", 2)
    per_rotor = pair / 2
    # T^1.5 written as T (T^2 + eps^2)^(1/4): twice differentiable at T = 0 (the optimiser needs it)
    smooth_pow = per_rotor * (per_rotor**2 + THRUST_EPS**2) ** 0.25
    rotor = 2 * ca.sum1(smooth_pow) / (P.rotor_fm * ca.sqrt(2 * P.rho_air * P.rotor_area))
    rotor_power = ca.Function("rotor_power", [pair, p], [rotor], ["pair_thrust", "p"], ["power"])

    d = _d(P, q[2])
    body_pt = q[0:2] + P.frac_L * d * e
    leg_pt = q[0:2] - P.frac_B * d * e
    points = ca.Function("points", [q, p], [body_pt, leg_pt, foot_pos, leg_pt + P.L1 * e], ["q", "p"],
                         ["body", "leg", "foot", "leg_top"])

    return HopperModel(
        flight=flight,
        free_flight=free_flight,
        stance=stance,
        stance_reduced=stance_reduced,
        stance_to_full=stance_to_full,
        flight_to_full=flight_to_full,
        touchdown=touchdown,
        liftoff=liftoff,
        foot=foot,
        locomotion_energy=locomotion_energy,
        kinetic_energy=kinetic_energy,
        thrust_power=thrust_power,
        drag_power=drag_power,
        damping_power=damping_power,
        rotor_power=rotor_power,
        points=points,
    )


# ----------------------------------------------------------------------------
# The model interface (mhrtrajopt.model.protocol) of the two-body hopper
# ----------------------------------------------------------------------------
def _flight_layout(vy: tuple[float, float]) -> Layout:
    return Layout.of(
        Variable("x", "m", description="horizontal position of the centre of mass"),
        Variable("y", "m", description="height of the centre of mass"),
        Variable("theta", "rad", -1.2, 1.2, "leg angle from vertical"),
        Variable("vx", "m/s", -50.0, 50.0, "horizontal velocity of the centre of mass"),
        Variable("vy", "m/s", *vy, "vertical velocity of the centre of mass"),
        Variable("omega", "rad/s", -100.0, 100.0, "pitch rate"),
    )


#: Flight state of the hopper (rigid, leg on its stop) with the optimiser's default bounds.
FLIGHT_LAYOUT = _flight_layout((-50.0, 50.0))
#: Stance state of the hopper (foot pinned) with the optimiser's default bounds (``0 <= r <= r_max``).
STANCE_LAYOUT = Layout.of(
    Variable("r", "m", 0.0, lambda robot: robot.r_max, "band stretch (0 on the hard stop)"),
    Variable("theta", "rad", -1.2, 1.2, "leg angle from vertical"),
    Variable("rdot", "m/s", -50.0, 50.0, "band stretch rate"),
    Variable("omega", "rad/s", -100.0, 100.0, "leg angular rate"),
)
#: State of the early flight (foot off the ground, the bands still stretched, leg off its stop).
EARLY_FLIGHT_LAYOUT = Layout.of(
    Variable("x", "m", description="horizontal position of the centre of mass"),
    Variable("y", "m", description="height of the centre of mass"),
    Variable("r", "m", description="band stretch"),
    Variable("theta", "rad", description="leg angle from vertical"),
    Variable("vx", "m/s", description="horizontal velocity of the centre of mass"),
    Variable("vy", "m/s", description="vertical velocity of the centre of mass"),
    Variable("rdot", "m/s", description="band stretch rate"),
    Variable("omega", "rad/s", description="leg angular rate"),
)
#: The stance phase's constant: where the foot is pinned.
FOOT_LAYOUT = Layout.of(Variable("foot_x", "m", description="horizontal foot position in stance"))
#: The motor-pair thrusts.
PAIR_LAYOUT = Layout.of(
    Variable("F12", "N", 0.0, lambda robot: robot.thrust_max_per_pair, "thrust of motor pair 1-2"),
    Variable("F34", "N", 0.0, lambda robot: robot.thrust_max_per_pair, "thrust of motor pair 3-4"),
)

assert FLIGHT_LAYOUT.names == FLIGHT_STATE and STANCE_LAYOUT.names == STANCE_STATE


@functools.cache
def hopper_vertical_description() -> ModelDescription:
    """The hopper restricted to a vertical hop (the optimiser's form of vertical problems, built once).

    Flight keeps ``y, vy``, stance ``r, rdot``; one actuator, the collective thrust. Every Function is
    the full model's on the subspace (:func:`mhrtrajopt.model.restrict.restricted_model`).
    """
    from mhrtrajopt.model.restrict import restricted_model

    u = ca.SX.sym("u", 1)
    u1, u2 = ca.SX.sym("U1"), ca.SX.sym("U2")
    return restricted_model(
        hopper_description(), name="hopper-vertical", keep={"drop": ("y", "vy"), "stance": ("r", "rdot"), "rebound": ("y", "vy")},
        actuators=Layout.of(Variable("U", "N", 0.0, lambda robot: 2 * robot.thrust_max_per_pair, "collective thrust, shared equally by the pairs")),
        embed=ca.Function("hopper_vertical_embed", [u], [ca.vertcat(0.5 * u[0], 0.5 * u[0])], ["F"], ["F_full"]),
        limit=lambda robot: 2 * robot.thrust_max_per_pair,
        command=ca.Function("hopper_vertical_command", [u1, u2], [u1], ["U1", "U2"], ["F"]),
    )


@functools.cache
def hopper_description() -> ModelDescription:
    """The two-body hopper as a :class:`~mhrtrajopt.model.protocol.HopModel` (built once per process)."""
    m = hopper_model()
    p = ca.SX.sym("p", N_PARAMETERS)
    P = _Params(p)
    F = ca.SX.sym("F", 2)
    U = ca.vertcat(F[0] + F[1], F[0] - F[1])
    U1, U2 = U[0], U[1]
    none = ca.SX(0, 1)
    zero = ca.SX(0)

    collective = ca.Function("collective", [F], [U1, U2], ["F"], ["U1", "U2"])
    u1s, u2s = ca.SX.sym("U1"), ca.SX.sym("U2")
    command = ca.Function("command", [u1s, u2s], [ca.vertcat(0.5 * (u1s + u2s), 0.5 * (u1s - u2s))],
                          ["U1", "U2"], ["F"])
    actuators = Actuators(
        layout=PAIR_LAYOUT, collective=collective, command=command,
        rotor_power=m.rotor_power, limit=lambda robot: robot.thrust_max_per_pair,
        vertical=ca.Function("vertical", [F], [F[0] - F[1]], ["F"], ["res"]),
    )

    def upright_check(theta: ca.SX, x: ca.SX, c: ca.SX) -> PathCheck:
        return PathCheck("upright", ("|theta| < 90 deg",),
                         phase_function("upright", x, F, p, c, ca.pi / 2 - ca.fabs(theta), "g"),
                         violation="tipped_over", terminal=True, optimise=False)

    # ---- flight phases -------------------------------------------------------
    def flight_phase(name: str, layout: Layout, ground: str | None) -> PhaseModel:
        z = ca.SX.sym("z", 6)
        q, qd = m.flight_to_full(z, p)
        foot_pos, _ = m.foot(q, qd, p)
        rates = ca.vertcat(U1, m.rotor_power(F, p), m.thrust_power(q, qd, U, p), m.drag_power(q, qd, p), 0)
        obs = ca.vertcat(z[0], z[1], z[2], 0, z[3], z[4], z[5], 0, U1, U2, 0, 0, foot_pos[0], foot_pos[1])
        checks = (
            PathCheck("foot above the ground", ("foot height >= 0",),
                      phase_function("foot_height", z, F, p, none, foot_pos[1], "g"),
                      violation=ground, terminal=True, optimise=True),
            upright_check(z[2], z, none),
        )
        return PhaseModel(
            name=name, contact=False, state=layout, constants=Layout(()),
            dynamics=phase_function(f"{name}_dynamics", z, F, p, none, m.flight(z, U, p), "xdot"),
            rates=phase_function(f"{name}_rates", z, F, p, none, rates, "rates"),
            observe=phase_function(f"{name}_observe", z, F, p, none, obs, "obs"),
            energy=state_function(f"{name}_energy", z, p, none, [m.locomotion_energy(q, qd, p)], ["LE"]),
            checks=checks,
        )

    drop = flight_phase("drop", _flight_layout((-50.0, 0.0)), None)  # the touchdown guard watches the foot
    rebound = flight_phase("rebound", _flight_layout((0.0, 50.0)), "ground_contact_in_flight")

    # ---- stance ------------------------------------------------------------------
    s = ca.SX.sym("s", 4)
    xf = ca.SX.sym("foot_x")
    qs, qds = m.stance_to_full(s, xf, p)
    sdot, grf = m.stance_reduced(s, xf, U, p)
    Fx, Fy = grf[0], grf[1]
    rates = ca.vertcat(U1, m.rotor_power(F, p), m.thrust_power(qs, qds, U, p), m.drag_power(qs, qds, p),
                       m.damping_power(qs, qds, p))
    obs = ca.vertcat(qs[0], qs[1], qs[3], qs[2], qds[0], qds[1], qds[3], qds[2], U1, U2, Fx, Fy, xf, 0)
    # the friction check's tolerance scale: the ground force, and at least the weight
    force_scale = phase_function("force_scale", s, F, p, xf, ca.fmax(ca.sqrt(Fx**2 + Fy**2), P.m_T * P.g), "s")
    stance_checks = (
        # the optimiser keeps F_y >= 0; in the simulator F_y reaching 0 is the early_liftoff transition
        PathCheck("unilateral contact", ("F_y >= 0",), phase_function("unilateral", s, F, p, xf, Fy, "g"),
                  violation=None, terminal=True, optimise=True),
        PathCheck("friction cone", ("friction cone F_x <= mu F_y", "friction cone -F_x <= mu F_y"),
                  phase_function("friction", s, F, p, xf, ca.vertcat(P.mu_friction * Fy - Fx,
                                                                       P.mu_friction * Fy + Fx), "g"),
                  violation="slip", terminal=False, optimise=True, scale=force_scale),
        PathCheck("stroke limit", ("r <= r_max",), phase_function("stroke", s, F, p, xf, P.r_max - s[0], "g"),
                  violation="stroke_limit", terminal=False, optimise=False),
        upright_check(s[1], s, xf),
    )
    stance = PhaseModel(
        name="stance", contact=True, state=STANCE_LAYOUT, constants=FOOT_LAYOUT,
        dynamics=phase_function("stance_dynamics", s, F, p, xf, sdot, "xdot"),
        rates=phase_function("stance_rates", s, F, p, xf, rates, "rates"),
        observe=phase_function("stance_observe", s, F, p, xf, obs, "obs"),
        energy=state_function("stance_energy", s, p, xf, [m.locomotion_energy(qs, qds, p)], ["LE"]),
        checks=stance_checks,
    )

    # ---- transitions ------------------------------------------------------------
    z = ca.SX.sym("z", 6)
    q, qd_minus = m.flight_to_full(z, p)
    foot_pos, _ = m.foot(q, qd_minus, p)
    qd_plus, impulse, e_td = m.touchdown(q, qd_minus, p)
    touchdown = Transition(
        name="touchdown", source="drop", target="stance",
        guard_label="foot height = 0",
        guard=guard_function("touchdown_guard", z, F, p, none, foot_pos[1]),
        reset=state_function("touchdown_reset", z, p, none,
                             [ca.vertcat(q[2], q[3], qd_plus[2], qd_plus[3]), foot_pos[0], e_td, impulse],
                             ["x_plus", "c_plus", "energy_loss", "impulse"]),
        impulse_checks=state_function("touchdown_impulse", z, p, none,
                                      [ca.vertcat(impulse[1], P.mu_friction * impulse[1] - impulse[0],
                                                  P.mu_friction * impulse[1] + impulse[0])], ["g"]),
        impulse_labels=("touchdown impulse P_y >= 0", "touchdown impulse in the friction cone (P_x <= mu P_y)",
                        "touchdown impulse in the friction cone (-P_x <= mu P_y)"),
        impulse_violation="touchdown_slip",
    )
    q_lo, qd_lo = m.stance_to_full(s, xf, p)
    qd_lo_plus, e_lo = m.liftoff(q_lo, qd_lo, p)
    z_lo = ca.vertcat(q_lo[0], q_lo[1], q_lo[3], qd_lo_plus[0], qd_lo_plus[1], qd_lo_plus[3])
    liftoff = Transition(
        name="liftoff", source="stance", target="rebound",
        guard_label="r = 0",
        guard=guard_function("liftoff_guard", s, F, p, xf, s[0]),
        reset=state_function("liftoff_reset", s, p, xf, [z_lo, none, e_lo, ca.SX.zeros(2)],
                             ["x_plus", "c_plus", "energy_loss", "impulse"]),
        at_entry="fire",
        end_conditions=state_function("liftoff_end", s, p, xf, [-s[2]], ["h"]), end_labels=("r' <= 0",),
    )
    apex = Transition(
        name="apex", source="rebound", target="drop",
        guard_label="vy = 0",
        guard=guard_function("apex_guard", z, F, p, none, z[4]),
        reset=state_function("apex_reset", z, p, none, [z, none, zero, ca.SX.zeros(2)],
                             ["x_plus", "c_plus", "energy_loss", "impulse"]),
        at_entry="violation", entry_violation="no_rebound",
    )

    # ---- early flight: the foot has left the ground while the bands are stretched ----------
    qe = ca.SX.sym("q", 4)
    qde = ca.SX.sym("qd", 4)
    xe = ca.vertcat(qe, qde)
    foot_e, _ = m.foot(qe, qde, p)
    early_obs = ca.vertcat(qe[0], qe[1], qe[3], qe[2], qde[0], qde[1], qde[3], qde[2], U1, U2, 0, 0,
                           foot_e[0], foot_e[1])
    early_rates = ca.vertcat(U1, m.rotor_power(F, p), m.thrust_power(qe, qde, U, p), m.drag_power(qe, qde, p),
                             m.damping_power(qe, qde, p))
    early_flight = PhaseModel(
        name="early_flight", contact=False, state=EARLY_FLIGHT_LAYOUT, constants=Layout(()), policy_phase="rebound",
        dynamics=phase_function("early_flight_dynamics", xe, F, p, none,
                                ca.vertcat(qde, m.free_flight(qe, qde, U, p)), "xdot"),
        rates=phase_function("early_flight_rates", xe, F, p, none, early_rates, "rates"),
        observe=phase_function("early_flight_observe", xe, F, p, none, early_obs, "obs"),
        energy=state_function("early_flight_energy", xe, p, none, [m.locomotion_energy(qe, qde, p)], ["LE"]),
        checks=(
            # the foot leaves the ground with zero speed and acceleration: a 1 nm tolerance (scale 1 m)
            PathCheck("foot above the ground", ("foot height >= 0",),
                      phase_function("early_foot_height", xe, F, p, none, foot_e[1], "g"),
                      violation="ground_contact_in_flight", terminal=True, optimise=False,
                      scale=phase_function("early_foot_scale", xe, F, p, none, ca.SX(1.0), "s")),
            PathCheck("stroke limit", ("r <= r_max",), phase_function("early_stroke", xe, F, p, none, P.r_max - qe[2], "g"),
                      violation="stroke_limit", terminal=False, optimise=False),
            upright_check(qe[3], xe, none),
        ),
    )
    q_el, qd_el = m.stance_to_full(s, xf, p)
    early_liftoff = Transition(
        name="early_liftoff", source="stance", target="early_flight",
        guard_label="F_y = 0",
        guard=guard_function("early_liftoff_guard", s, F, p, xf, Fy),
        reset=state_function("early_liftoff_reset", s, p, xf, [ca.vertcat(q_el, qd_el), none, zero, ca.SX.zeros(2)],
                             ["x_plus", "c_plus", "energy_loss", "impulse"]),
        at_entry="fire",
    )
    qd_stop, e_stop = m.liftoff(qe, qde, p)
    leg_stop = Transition(
        name="leg_stop", source="early_flight", target="rebound",
        guard_label="r = 0",
        guard=guard_function("leg_stop_guard", xe, F, p, none, qe[2]),
        reset=state_function("leg_stop_reset", xe, p, none,
                             [ca.vertcat(qe[0], qe[1], qe[3], qd_stop[0], qd_stop[1], qd_stop[3]), none, e_stop,
                              ca.SX.zeros(2)], ["x_plus", "c_plus", "energy_loss", "impulse"]),
        at_entry="fire",
    )

    # ---- apex state, drawing ----------------------------------------------------
    h, th, vx, om = ca.SX.sym("h"), ca.SX.sym("theta"), ca.SX.sym("vx"), ca.SX.sym("omega")
    apex_state = ca.Function("apex_state", [h, th, vx, om, p],
                             [ca.vertcat(0, h + _lf(P, 0) * ca.cos(th), th, vx, 0, om)],
                             ["h", "theta", "vx", "omega", "p"], ["z"])
    qq = ca.SX.sym("q", 4)
    body, leg, foot, top = m.points(qq, p)
    drawing = Drawing(points=ca.Function("draw_points", [qq, p], [ca.horzcat(body, leg, foot, top)], ["q", "p"], ["P"]),
                      names=("body", "leg", "foot", "leg_top"), segments=((2, 3), (0, 3)))

    return ModelDescription(
        name="hopper", parameter_names=PARAMETER_NAMES,
        phases={"drop": drop, "stance": stance, "rebound": rebound, "early_flight": early_flight},
        transitions={"touchdown": touchdown, "liftoff": liftoff, "apex": apex, "early_liftoff": early_liftoff,
                     "leg_stop": leg_stop},
        actuators=actuators, drawing=drawing, apex_state=apex_state,
        vertical_states=("theta", "vx", "omega"), periodic_states=("theta", "vx", "omega"),
        vertical_builder=hopper_vertical_description,
        weight=ca.Function("weight", [p], [P.m_T * P.g], ["p"], ["W"]),
    )
