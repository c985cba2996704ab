"""A rotor-assisted SLIP: point mass on a massless spring leg with a thrust along the leg.

The spring-loaded inverted pendulum is the template hopping robots are
compared with. Here it carries rotors that push along the leg axis, so it
is the simplest member of the rotor-assisted hopper family and a second,
different implementation of :class:`~mhrtrajopt.model.protocol.HopModel`:
the same simulator, optimiser, verification and plots run on it unchanged.

Coordinates and conventions follow the two-body hopper where they can: the
mass sits at ``(x, y)``; the leg angle ``theta`` is measured from vertical,
positive counter-clockwise, with leg axis (foot to mass)
``e = (-sin theta, cos theta)``; in stance the foot is pinned at
``(foot_x, 0)`` and the leg is compressed by ``r = L0 - l >= 0``.

* Flight (``x, y, theta, vx, vy, omega``): ``m v' = T e + F_drag - m g``;
  the massless leg keeps the angular rate it had (``omega' = 0``), so its
  angle at touchdown is set by the apex state.
* Stance (``r, theta, rdot, omega``): the leg pushes the mass with
  ``F_leg = k_leg r + b_leg r'`` along ``e``; the ground force on the foot is
  ``F_leg e`` (massless leg; the rotors push the mass directly).
* Touchdown and liftoff lose no energy (a massless foot stops without an
  impulse); the ledger's impact terms are zero. Without drag and damping a
  passive hop returns to its drop height exactly.

Parameters are a :class:`SlipRobot` (SI units), read from TOML files with
``model = "slip"`` like the hopper's robot files.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any, Mapping

import casadi as ca
import numpy as np

from mhrtrajopt.errors import InvalidInput
from mhrtrajopt.model.layout import Layout, Variable
from mhrtrajopt.model.protocol import (
    Actuators, Drawing, ModelDescription, PathCheck, PhaseModel, Transition, guard_function, phase_function,
    state_function,
)

__all__ = ["SlipRobot", "SLIP_DEFAULT", "slip_description", "slip_from_mapping", "SLIP_PARAMETER_NAMES"]

_SPEED_EPS = 1e-6  # smoothing speed of the drag law [m/s] (as in the hopper model)
_THRUST_EPS = 1e-3  # smoothing thrust of the rotor power [N] (as in the hopper model)


@dataclass(frozen=True)
class SlipRobot:
    """Parameters of a rotor-assisted SLIP (see the module docstring).

    Parameters
    ----------
    mass : float
        Point mass [kg].
    k_leg : float
        Leg spring stiffness [N/m].
    leg_length : float
        Rest length of the leg ``L0`` [m].
    b_leg : float
        Viscous damping of the leg along its axis [N s/m].
    k_drag : float
        Quadratic drag coefficient, ``F = -k_drag |v| v`` [N s^2/m^2].
    mu_friction : float
        Coulomb friction coefficient at the foot [-].
    r_max : float
        Largest allowed leg compression [m] (< ``leg_length``).
    thrust_max : float
        Largest total rotor thrust along the leg [N].
    tau_motor : float
        Time constant of the first-order rotor lag [s]; 0 means ideal rotors.
    n_rotors : float
        Number of rotors sharing the thrust [-].
    rotor_area : float
        Disk area of one rotor [m^2].
    rotor_fm : float
        Rotor figure of merit [-].
    rho_air : float
        Air density [kg/m^3].
    g : float
        Gravitational acceleration [m/s^2].
    """

    mass: float = 0.7
    k_leg: float = 2000.0
    leg_length: float = 0.3
    b_leg: float = 0.0
    k_drag: float = 0.0413
    mu_friction: float = 1.0
    r_max: float = 0.15
    thrust_max: float = 10.0
    tau_motor: float = 0.03
    n_rotors: float = 4.0
    rotor_area: float = 8.11e-3
    rotor_fm: float = 0.4
    rho_air: float = 1.225
    g: float = 9.81

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
                raise InvalidInput(f"SLIP field {f.name!r} must be a number, got {value!r} ({type(value).__name__})")
            value = float(value)
            if not math.isfinite(value):
                raise InvalidInput(f"SLIP field {f.name!r} = {value!r} must be finite")
            object.__setattr__(self, f.name, value)
        for name in ("mass", "k_leg", "leg_length", "r_max", "thrust_max", "n_rotors", "rotor_area", "rotor_fm",
                     "rho_air", "g"):
            if getattr(self, name) <= 0:
                raise InvalidInput(f"SLIP field {name!r} = {getattr(self, name)!r} is not allowed: it must be > 0")
        for name in ("b_leg", "k_drag", "mu_friction", "tau_motor"):
            if getattr(self, name) < 0:
                raise InvalidInput(f"SLIP field {name!r} = {getattr(self, name)!r} is not allowed: it must be >= 0")
        if self.r_max >= self.leg_length:
            raise InvalidInput(f"SLIP field 'r_max' = {self.r_max!r} m is not allowed: it must be below "
                               f"leg_length = {self.leg_length!r} m")
        if self.rotor_fm > 1:
            raise InvalidInput(f"SLIP field 'rotor_fm' = {self.rotor_fm!r} is not allowed: it lies in (0, 1]")

    # ---- the robot-parameter interface shared with the hopper ----------------
    @property
    def model(self) -> ModelDescription:
        """The model these parameters belong to."""
        return slip_description()

    @property
    def m_total(self) -> float:
        """Total mass [kg]."""
        return self.mass

    @property
    def weight(self) -> float:
        """Weight ``m g`` [N]."""
        return self.mass * self.g

    @property
    def alpha_max(self) -> float:
        """Largest thrust-to-weight ratio [-]."""
        return self.thrust_max / self.weight

    @property
    def l_f0(self) -> float:
        """Distance from the mass to the foot in flight [m] (the rest length)."""
        return self.leg_length

    @property
    def terminal_velocity(self) -> float:
        """Terminal velocity in free fall [m/s] (inf without drag)."""
        return math.inf if self.k_drag == 0 else math.sqrt(self.weight / self.k_drag)

    @property
    def stance_half_period(self) -> float:
        """Half period of the undamped leg spring with the mass, ``pi sqrt(m / k)`` [s]."""
        return math.pi * math.sqrt(self.mass / self.k_leg)

    @property
    def stance_creep_time(self) -> float:
        """The leg damper's time constant, ``b_leg / k_leg`` [s]."""
        return self.b_leg / self.k_leg

    def to_vector(self) -> np.ndarray:
        """Parameters in canonical order (the model's ``p``)."""
        return np.array([getattr(self, n) for n in SLIP_PARAMETER_NAMES], dtype=float)

    def to_dict(self) -> dict[str, Any]:
        """Parameters under their canonical names, with the model name [SI]."""
        return {"model": "slip", **{n: getattr(self, n) for n in SLIP_PARAMETER_NAMES}}

    def replace(self, **changes: float) -> "SlipRobot":
        """A copy with some fields changed (validated again).

        Parameters
        ----------
        **changes : float
            New values by canonical field name [SI].

        Returns
        -------
        SlipRobot

        Raises
        ------
        InvalidInput
            An unknown field name or an invalid value.
        """
        unknown = sorted(set(changes) - set(SLIP_PARAMETER_NAMES))
        if unknown:
            raise InvalidInput(f"unknown SLIP field(s) {unknown}; valid fields: {', '.join(SLIP_PARAMETER_NAMES)}")
        return dataclasses.replace(self, **changes)

    def with_alpha_max(self, alpha_max: float) -> "SlipRobot":
        """A copy whose rotors give exactly ``alpha_max`` [-].

        Parameters
        ----------
        alpha_max : float
            Largest thrust-to-weight ratio, ``thrust_max / (m g)`` [-].

        Returns
        -------
        SlipRobot
        """
        return self.replace(thrust_max=alpha_max * self.weight)


#: Canonical parameter order (files and the model's ``p``).
SLIP_PARAMETER_NAMES: tuple[str, ...] = tuple(f.name for f in fields(SlipRobot))
#: A SLIP of the MultiMo-MHR's size (0.7 kg, 0.3 m leg, stance about 0.12 s).
SLIP_DEFAULT = SlipRobot()


def slip_from_mapping(data: Mapping[str, Any], *, source: str = "SLIP robot") -> SlipRobot:
    """A :class:`SlipRobot` from a mapping of canonical names (defaults for the rest).

    Parameters
    ----------
    data : mapping of str to Any
        Field values by canonical name [SI]; the keys ``model`` and ``description`` are ignored.
    source : str, optional
        Where the mapping comes from (e.g. the file), for messages.

    Returns
    -------
    SlipRobot

    Raises
    ------
    InvalidInput
        An unknown key or an invalid value.
    """
    data = {k: v for k, v in data.items() if k not in ("model", "description")}
    unknown = sorted(set(data) - set(SLIP_PARAMETER_NAMES))
    if unknown:
        raise InvalidInput(f"{source}: unknown key(s) {unknown}; valid keys: model, description, "
                           f"{', '.join(SLIP_PARAMETER_NAMES)}")
    try:
        return SlipRobot(**data)
    except InvalidInput as err:
        raise InvalidInput(f"{source}: {err}") from None


@functools.cache
def slip_vertical_description() -> ModelDescription:
    """The slip restricted to a vertical hop (the optimiser's form of vertical problems, built once).

    Flight keeps ``y, vy``, stance ``r, rdot``; one actuator, the collective thrust. Every Function is
    the full model's on the subspace (:func:`mhrtrajopt.model.restrict.restricted_model`).
    """
    from mhrtrajopt.model.restrict import restricted_model

    u = ca.SX.sym("u", 1)
    u1, u2 = ca.SX.sym("U1"), ca.SX.sym("U2")
    return restricted_model(
        slip_description(), name="slip-vertical", keep={"drop": ("y", "vy"), "stance": ("r", "rdot"), "rebound": ("y", "vy")},
        actuators=Layout.of(Variable("F", "N", 0.0, lambda robot: robot.thrust_max, "rotor thrust along the leg")),
        embed=ca.Function("slip_vertical_embed", [u], [u], ["F"], ["F_full"]),
        limit=lambda robot: robot.thrust_max,
        command=ca.Function("slip_vertical_command", [u1, u2], [u1], ["U1", "U2"], ["F"]),
    )


@functools.cache
def slip_description() -> ModelDescription:
    """The rotor-assisted SLIP as a :class:`~mhrtrajopt.model.protocol.HopModel` (built once per process)."""
    p = ca.SX.sym("p", len(SLIP_PARAMETER_NAMES))
    P = {n: p[i] for i, n in enumerate(SLIP_PARAMETER_NAMES)}
    m, k, L0, b, kd, mu, g = (P[n] for n in ("mass", "k_leg", "leg_length", "b_leg", "k_drag", "mu_friction", "g"))
    F = ca.SX.sym("F", 1)
    T = F[0]
    none = ca.SX(0, 1)

    def axis(theta):
        return ca.vertcat(-ca.sin(theta), ca.cos(theta)), ca.vertcat(-ca.cos(theta), -ca.sin(theta))

    def drag(v):
        return -kd * ca.sqrt(ca.sumsqr(v) + _SPEED_EPS**2) * v

    per_rotor = T / P["n_rotors"]
    rotor = P["n_rotors"] * per_rotor * (per_rotor**2 + _THRUST_EPS**2) ** 0.25 / (
        P["rotor_fm"] * ca.sqrt(2 * P["rho_air"] * P["rotor_area"]))
    rotor_power = ca.Function("rotor_power", [F, p], [rotor], ["F", "p"], ["power"])

    def upright(theta, x, c):
        return PathCheck("upright", ("|theta| < 90 deg",),
                         phase_function("upright", x, F, p, c, ca.pi / 2 - ca.fabs(theta), "g"),
                         violation="tipped_over", terminal=True, optimise=False)

    # ---- flight ------------------------------------------------------------
    def flight_phase(name: str, vy_bounds: tuple[float, float], ground: str | None) -> PhaseModel:
        z = ca.SX.sym("z", 6)
        pos, th, v, om = z[0:2], z[2], z[3:5], z[5]
        e, _ = axis(th)
        acc = (T * e + drag(v)) / m - ca.vertcat(0, g)
        foot = pos - L0 * e
        layout = Layout.of(
            Variable("x", "m", description="horizontal position of the mass"),
            Variable("y", "m", description="height of the mass"),
            Variable("theta", "rad", -1.2, 1.2, "leg angle from vertical"),
            Variable("vx", "m/s", -50.0, 50.0, "horizontal velocity"),
            Variable("vy", "m/s", *vy_bounds, "vertical velocity"),
            Variable("omega", "rad/s", -100.0, 100.0, "leg swing rate (kept from liftoff)"),
        )
        rates = ca.vertcat(T, rotor_power(F, p), T * ca.dot(e, v), -ca.dot(drag(v), v), 0)
        obs = ca.vertcat(pos[0], pos[1], th, 0, v[0], v[1], om, 0, T, 0, 0, 0, foot[0], foot[1])
        le = 0.5 * m * ca.sumsqr(v) + m * g * (pos[1] - L0)
        return PhaseModel(
            name=name, contact=False, state=layout, constants=Layout(()),
            dynamics=phase_function(f"slip_{name}_dynamics", z, F, p, none, ca.vertcat(v, om, acc, 0), "xdot"),
            rates=phase_function(f"slip_{name}_rates", z, F, p, none, rates, "rates"),
            observe=phase_function(f"slip_{name}_observe", z, F, p, none, obs, "obs"),
            energy=state_function(f"slip_{name}_energy", z, p, none, [le], ["LE"]),
            checks=(PathCheck("foot above the ground", ("foot height >= 0",),
                              phase_function("slip_foot_height", z, F, p, none, foot[1], "g"),
                              violation=ground, terminal=True, optimise=True),
                    upright(th, z, none)),
        )

    drop = flight_phase("drop", (-50.0, 0.0), None)
    rebound = flight_phase("rebound", (0.0, 50.0), "ground_contact_in_flight")

    # ---- stance --------------------------------------------------------------
    s = ca.SX.sym("s", 4)
    xf = ca.SX.sym("foot_x")
    r, th, rd, om = s[0], s[1], s[2], s[3]
    e, e_th = axis(th)
    ell = L0 - r
    pos = ca.vertcat(xf, 0) + ell * e
    v = -rd * e + ell * om * e_th
    f_leg = k * r + b * rd
    acc = ((f_leg + T) * e + drag(v)) / m - ca.vertcat(0, g)
    ell_dd = ca.dot(acc, e) + ell * om**2
    th_dd = (ca.dot(acc, e_th) + 2 * rd * om) / ell
    sdot = ca.vertcat(rd, om, -ell_dd, th_dd)
    grf = f_leg * e
    stance_layout = Layout.of(
        Variable("r", "m", 0.0, lambda robot: robot.r_max, "leg compression"),
        Variable("theta", "rad", -1.2, 1.2, "leg angle from vertical"),
        Variable("rdot", "m/s", -50.0, 50.0, "compression rate"),
        Variable("omega", "rad/s", -100.0, 100.0, "leg angular rate"),
    )
    rates = ca.vertcat(T, rotor_power(F, p), T * ca.dot(e, v), -ca.dot(drag(v), v), b * rd**2)
    obs = ca.vertcat(pos[0], pos[1], th, r, v[0], v[1], om, rd, T, 0, grf[0], grf[1], xf, 0)
    le = 0.5 * m * ca.sumsqr(v) + m * g * (pos[1] - L0) + 0.5 * k * r**2
    force_scale = phase_function("slip_force_scale", s, F, p, xf, ca.fmax(ca.norm_2(grf), m * g), "s")
    stance = PhaseModel(
        name="stance", contact=True, state=stance_layout,
        constants=Layout.of(Variable("foot_x", "m", description="horizontal foot position in stance")),
        dynamics=phase_function("slip_stance_dynamics", s, F, p, xf, sdot, "xdot"),
        rates=phase_function("slip_stance_rates", s, F, p, xf, rates, "rates"),
        observe=phase_function("slip_stance_observe", s, F, p, xf, obs, "obs"),
        energy=state_function("slip_stance_energy", s, p, xf, [le], ["LE"]),
        checks=(
            PathCheck("unilateral contact", ("F_y >= 0",), phase_function("slip_unilateral", s, F, p, xf, grf[1], "g"),
                      violation="early_foot_liftoff", terminal=True, optimise=True),
            PathCheck("friction cone", ("friction cone F_x <= mu F_y", "friction cone -F_x <= mu F_y"),
                      phase_function("slip_friction", s, F, p, xf,
                                     ca.vertcat(mu * grf[1] - grf[0], mu * grf[1] + grf[0]), "g"),
                      violation="slip", terminal=False, optimise=True, scale=force_scale),
            PathCheck("stroke limit", ("r <= r_max",), phase_function("slip_stroke", s, F, p, xf, P["r_max"] - r, "g"),
                      violation="stroke_limit", terminal=False, optimise=False),
            upright(th, s, xf),
        ),
    )

    # ---- transitions -------------------------------------------------------------
    z = ca.SX.sym("z", 6)
    e_z, e_th_z = axis(z[2])
    v_z = z[3:5]
    foot_z = z[0:2] - L0 * e_z
    zero2 = ca.SX.zeros(2)
    touchdown = Transition(
        name="touchdown", source="drop", target="stance",
        guard_label="foot height = 0",
        guard=guard_function("slip_touchdown_guard", z, F, p, none, foot_z[1]),
        reset=state_function("slip_touchdown_reset", z, p, none,
                             [ca.vertcat(0, z[2], -ca.dot(v_z, e_z), ca.dot(v_z, e_th_z) / L0), foot_z[0], 0, zero2],
                             ["x_plus", "c_plus", "energy_loss", "impulse"]),
    )
    liftoff = Transition(
        name="liftoff", source="stance", target="rebound",
        guard_label="r = 0",
        guard=guard_function("slip_liftoff_guard", s, F, p, xf, r),
        reset=state_function("slip_liftoff_reset", s, p, xf, [ca.vertcat(pos, th, v, om), none, 0, zero2],
                             ["x_plus", "c_plus", "energy_loss", "impulse"]),
        at_entry="fire",
        end_conditions=state_function("slip_liftoff_end", s, p, xf, [-rd], ["h"]), end_labels=("r' <= 0",),
    )
    apex = Transition(
        name="apex", source="rebound", target="drop",
        guard_label="vy = 0",
        guard=guard_function("slip_apex_guard", z, F, p, none, z[4]),
        reset=state_function("slip_apex_reset", z, p, none, [z, none, 0, zero2],
                             ["x_plus", "c_plus", "energy_loss", "impulse"]),
        at_entry="violation", entry_violation="no_rebound",
    )

    u1, u2 = ca.SX.sym("U1"), ca.SX.sym("U2")
    actuators = Actuators(
        layout=Layout.of(Variable("F", "N", 0.0, lambda robot: robot.thrust_max, "rotor thrust along the leg")),
        collective=ca.Function("slip_collective", [F], [T, 0], ["F"], ["U1", "U2"]),
        command=ca.Function("slip_command", [u1, u2], [u1], ["U1", "U2"], ["F"]),
        rotor_power=rotor_power, limit=lambda robot: robot.thrust_max,
        vertical=ca.Function("slip_vertical", [F], [none], ["F"], ["res"]),
    )
    h, tha, vx, oma = ca.SX.sym("h"), ca.SX.sym("theta"), ca.SX.sym("vx"), ca.SX.sym("omega")
    apex_state = ca.Function("slip_apex_state", [h, tha, vx, oma, p], [ca.vertcat(0, h + L0 * ca.cos(tha), tha, vx, 0, oma)],
                             ["h", "theta", "vx", "omega", "p"], ["z"])
    q = ca.SX.sym("q", 4)
    e_q, _ = axis(q[3])
    drawing = Drawing(
        points=ca.Function("slip_draw_points", [q, p], [ca.horzcat(q[0:2], q[0:2] - (L0 - q[2]) * e_q)], ["q", "p"], ["P"]),
        names=("body", "foot"), segments=((1, 0),),
    )
    return ModelDescription(
        name="slip", parameter_names=SLIP_PARAMETER_NAMES,
        phases={"drop": drop, "stance": stance, "rebound": rebound},
        transitions={"touchdown": touchdown, "liftoff": liftoff, "apex": apex},
        actuators=actuators, drawing=drawing, apex_state=apex_state,
        vertical_states=("theta", "vx", "omega"), periodic_states=("theta", "vx", "omega"),
        vertical_builder=slip_vertical_description,
        weight=ca.Function("slip_weight", [p], [m * g], ["p"], ["W"]),
    )


def load_slip(path: str | Path) -> SlipRobot:
    """Read a SLIP robot TOML file (``model = "slip"`` and canonical names, SI units)."""
    from mhrtrajopt.io import read_toml

    return slip_from_mapping(read_toml(path, "robot"), source=f"robot file {str(path)!r}")
