"""Robot parameters: the frozen dataclass, the paper's presets and robot files.

All fields are SI floats. The presets ``R1`` and ``R2`` take the masses,
inertias, spring constants and lengths exactly from the paper's table of robot
parameters; the quantities the paper does not publish take the defaults of the
toolbox's model contract (see the model page of the documentation, ``docs/model.rst``), each with
its provenance in :data:`DEFAULT_PROVENANCE`.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from mhrtrajopt.errors import InvalidInput
from mhrtrajopt.io import atomic_write_text, read_toml
from mhrtrajopt.model.robot_fields import PARAMETER_NAMES, RobotFields

__all__ = [
    "PAPER_TABLE_FIELDS", "paper_robot",
    "Robot",
    "R1",
    "R2",
    "PRESETS",
    "DEFAULT_PROVENANCE",
    "TERMINAL_VELOCITY_DEFAULT",
    "load_robot",
    "save_robot",
    "resolve_robot",
    "robot_from_mapping",
]

#: Terminal velocity the paper reports for the MultiMo-MHR [m/s]; sets the
#: default drag coefficient ``k_drag = m_T g / v_t**2``.
TERMINAL_VELOCITY_DEFAULT = 12.9


@dataclass(frozen=True)
class Robot(RobotFields):
    """Physical parameters of a two-body rotor-assisted hopper (planar model).

    Parameters
    ----------
    m_body : float
        Body mass (frame, motors, electronics) [kg].
    m_leg : float
        Leg mass (tube and foot) [kg].
    I_body : float
        Body rotational inertia about its own centre of mass [kg m^2].
    I_leg : float
        Leg rotational inertia about its own centre of mass [kg m^2].
    k_spring : float
        Stiffness of the main elastomer spring (all bands together) [N/m].
    r_prestretch : float
        Pre-stretch of the bands when the leg rests on its hard stop [m].
    b_stance : float
        Viscous damping of the bands along the leg in stance [N s/m].
    L1 : float
        Distance from the leg top to the leg centre of mass [m].
    L2 : float
        Distance from the leg bottom (foot) to the leg centre of mass [m].
    L3 : float
        Offset of the body centre of mass below the leg top at ``r = 0`` [m].
    d_motor : float
        Lever arm of the motor pairs about the body centre of mass [m].
    k_drag : float
        Quadratic drag coefficient at the whole-robot centre of mass,
        ``F = -k_drag |v| v`` [N s^2/m^2].
    mu_friction : float
        Coulomb friction coefficient at the foot [-].
    r_max : float
        Largest allowed band stretch (stroke limit) [m].
    thrust_max_per_motor : float
        Largest thrust of one motor [N]; a motor pair gives twice this.
    tau_motor : float
        Time constant of the first-order motor lag [s]; 0 means ideal motors.
    rotor_area : float
        Disk area of one rotor [m^2].
    rotor_fm : float
        Rotor figure of merit for momentum-theory power [-].
    rho_air : float
        Air density [kg/m^3].
    g : float
        Gravitational acceleration [m/s^2].
    """

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.floating, np.integer)):
                raise TypeError(f"robot field {f.name!r} = {value!r} ({_type_name(value)}) is not allowed: give a "
                                "number (an integer or a decimal such as 622 or 622.0; not a string, not a boolean)")
            value = float(value)
            object.__setattr__(self, f.name, value)
            if not math.isfinite(value):
                raise ValueError(f"robot field {f.name!r} = {value!r} must be finite")
        strictly_positive = (
            "m_body", "m_leg", "I_body", "I_leg", "k_spring", "L2", "d_motor",
            "r_max", "thrust_max_per_motor", "rotor_area", "rotor_fm", "rho_air", "g",
        )
        for name in strictly_positive:
            value = getattr(self, name)
            if value <= 0.0:
                raise ValueError(f"robot field {name!r} = {value!r} is not allowed: it must be > 0")
        for name in ("r_prestretch", "b_stance", "k_drag", "mu_friction", "tau_motor", "L1", "L3"):
            value = getattr(self, name)
            if value < 0.0:
                raise ValueError(f"robot field {name!r} = {value!r} is not allowed: it must be >= 0")
        if self.rotor_fm > 1.0:
            raise ValueError(f"robot field 'rotor_fm' = {self.rotor_fm!r} is not allowed: a figure of merit lies in (0, 1]")
        for label, stroke in (("r = 0", 0.0), (f"r = r_max = {self.r_max:g} m", self.r_max)):
            lf = self.foot_distance(stroke)
            if lf <= 0.0:
                raise ValueError(
                    f"robot lengths L1 = {self.L1:g}, L2 = {self.L2:g}, L3 = {self.L3:g} m put the foot "
                    f"{-lf:.4g} m above the centre of mass at {label}: need "
                    "L2 + m_body/m_total (L1 - L3 - r) > 0 over the stroke (raise 'L2' or lower 'r_max')"
                )

    # ---- derived quantities -------------------------------------------------
    @property
    def model(self):
        """The model these parameters belong to (the two-body hopper, :func:`~mhrtrajopt.model.hopper.hopper_description`)."""
        from mhrtrajopt.model.hopper import hopper_description

        return hopper_description()

    @property
    def stance_half_period(self) -> float:
        """Half period of the body on the band spring with the leg pinned, ``pi sqrt(m_B / K_s)`` [s]."""
        return math.pi * math.sqrt(self.m_body / self.k_spring)

    @property
    def stance_creep_time(self) -> float:
        """The bands' damping time constant, ``b_s / K_s`` [s]."""
        return self.b_stance / self.k_spring

    @property
    def m_total(self) -> float:
        """Total mass ``m_T = m_B + m_L`` [kg]."""
        return self.m_body + self.m_leg

    @property
    def reduced_mass(self) -> float:
        """Reduced mass of the body-leg pair ``m_B m_L / m_T`` [kg]."""
        return self.m_body * self.m_leg / self.m_total

    @property
    def body_fraction(self) -> float:
        """Body-mass fraction ``m_B / m_T`` [-]."""
        return self.m_body / self.m_total

    @property
    def weight(self) -> float:
        """Weight ``m_T g`` [N]."""
        return self.m_total * self.g

    @property
    def thrust_max_per_pair(self) -> float:
        """Largest thrust of one motor pair [N]."""
        return 2.0 * self.thrust_max_per_motor

    @property
    def alpha_max(self) -> float:
        """Largest thrust-to-weight ratio, ``4 F_motor_max / (m_T g)`` [-]."""
        return 4.0 * self.thrust_max_per_motor / self.weight

    def body_offset(self, r: float = 0.0) -> float:
        """Signed distance from leg CM to body CM along the leg, ``L1 - L3 - r`` [m].

        Parameters
        ----------
        r : float, optional
            Band stretch (leg stroke) [m]; 0 with the leg on its stop.

        Returns
        -------
        float
            ``L1 - L3 - r`` [m].
        """
        return self.L1 - self.L3 - r

    def foot_distance(self, r: float = 0.0) -> float:
        """Distance from the whole-robot CM to the foot along the leg, ``l_f(r)`` [m].

        Parameters
        ----------
        r : float, optional
            Band stretch (leg stroke) [m]; 0 with the leg on its stop.

        Returns
        -------
        float
            ``L2 + m_body/m_total (L1 - L3 - r)`` [m].
        """
        return self.L2 + self.body_fraction * self.body_offset(r)

    @property
    def I_0(self) -> float:
        """Rigid-robot inertia about the CM with the leg on its stop [kg m^2]."""
        return self.I_body + self.I_leg + self.reduced_mass * self.body_offset(0.0) ** 2

    @property
    def l_f0(self) -> float:
        """Foot distance below the CM with the leg on its stop, ``l_f(0)`` [m]."""
        return self.foot_distance(0.0)

    @property
    def terminal_velocity(self) -> float:
        """Terminal velocity in free fall, ``sqrt(m_T g / k_drag)`` [m/s] (inf without drag)."""
        return math.inf if self.k_drag == 0.0 else math.sqrt(self.weight / self.k_drag)

    # ---- conversion ---------------------------------------------------------
    def to_dict(self) -> dict[str, float]:
        """Parameters under their canonical names [SI]."""
        return {f.name: getattr(self, f.name) for f in fields(self)}

    def to_vector(self) -> np.ndarray:
        """Parameters as a vector in canonical field order (the model's ``p`` input)."""
        return np.array([getattr(self, name) for name in PARAMETER_NAMES], dtype=float)

    def replace(self, **changes: float) -> "Robot":
        """A copy with some fields changed (validated like a new robot).

        Parameters
        ----------
        **changes : float
            New values by canonical field name [SI].

        Returns
        -------
        Robot

        Raises
        ------
        TypeError
            An unknown field name (the message lists the valid ones).
        """
        unknown = sorted(set(changes) - set(PARAMETER_NAMES))
        if unknown:
            raise TypeError(f"unknown robot field(s) {unknown}; valid fields: {', '.join(PARAMETER_NAMES)}")
        return dataclasses.replace(self, **changes)

    def with_alpha_max(self, alpha_max: float) -> "Robot":
        """A copy whose motors give exactly ``alpha_max`` [-] (``thrust_max_per_motor`` changed).

        Parameters
        ----------
        alpha_max : float
            Largest thrust-to-weight ratio, ``4 F_motor_max / (m_T g)`` [-]; finite and > 0.

        Returns
        -------
        Robot

        Raises
        ------
        ValueError
            ``alpha_max`` is not finite or not positive.
        """
        if not (math.isfinite(alpha_max) and alpha_max > 0):
            raise ValueError(f"alpha_max = {alpha_max!r} is not allowed: it must be > 0")
        return self.replace(thrust_max_per_motor=alpha_max * self.weight / 4.0)



#: Where each default for a quantity the paper does not publish comes from.
DEFAULT_PROVENANCE: dict[str, str] = {
    "r_prestretch": "0.043 m: the paper's 25 g (146 N) peak body acceleration and 16.6 J stored at a 4 m hop with K_s = 622 N/m",
    "b_stance": "3.0 N s/m: fits the paper's passive height ratio (about 0.50 at a 0.5 m drop to 0.35 at 3.5-4 m)",
    "k_drag": "m_T g / v_t^2 with the paper's terminal velocity v_t = 12.9 m/s",
    "mu_friction": "1.0: the paper's impact analysis",
    "r_max": "0.30 m: assumption, below the 0.368 m leg tube",
    "thrust_max_per_motor": "2.5 N: estimate for a 1404 motor with 4030 props on 4S (no published figure)",
    "tau_motor": "0.03 s: estimate for this motor class (15-50 ms)",
    "rotor_area": "8.11e-3 m^2: a 4-inch disk",
    "rotor_fm": "0.4: estimate for small two-blade props",
    "rho_air": "1.225 kg/m^3: standard atmosphere",
    "g": "9.81 m/s^2: standard",
}

_UNPUBLISHED_DEFAULTS = dict(
    r_prestretch=0.043,
    b_stance=3.0,
    mu_friction=1.0,
    r_max=0.30,
    thrust_max_per_motor=2.5,
    tau_motor=0.03,
    rotor_area=8.11e-3,
    rotor_fm=0.4,
    rho_air=1.225,
    g=9.81,
)


def _preset(m_body: float, m_leg: float, **table: float) -> Robot:
    g = _UNPUBLISHED_DEFAULTS["g"]
    k_drag = (m_body + m_leg) * g / TERMINAL_VELOCITY_DEFAULT**2
    return Robot(m_body=m_body, m_leg=m_leg, k_drag=k_drag, **table, **_UNPUBLISHED_DEFAULTS)


#: Robot 1 of the paper (parameter table, exactly), defaults elsewhere.
R1 = _preset(
    m_body=0.588, m_leg=0.109, I_body=0.0012, I_leg=0.0019, k_spring=622.0,
    L1=0.1053, L2=0.2821, L3=0.1191, d_motor=0.0820,
)
#: Robot 2 of the paper (parameter table, exactly), defaults elsewhere.
R2 = _preset(
    m_body=0.562, m_leg=0.122, I_body=0.0012, I_leg=0.0021, k_spring=828.0,
    L1=0.0795, L2=0.2899, L3=0.1175, d_motor=0.0820,
)

#: The presets by name (``base = "R1"`` in robot files, ``--robot R1`` on the command line).
PRESETS: dict[str, Robot] = {"R1": R1, "R2": R2}


#: The parameters the paper's table publishes for its robots: a robot with the same values is that robot
#: (whatever its unpublished or calibrated parameters: band damping, motor lag, drag, thrust limit).
PAPER_TABLE_FIELDS = ("m_body", "m_leg", "I_body", "I_leg", "k_spring", "L1", "L2", "L3", "d_motor")


def paper_robot(robot: Any) -> str | None:
    """Which of the paper's robots ``robot`` is, by the parameters the paper's table publishes.

    The paper's experiments are overlaid only on the figures of its own robots.

    Parameters
    ----------
    robot : Robot
        Any robot (a preset, a calibrated robot file, a custom robot).

    Returns
    -------
    str or None
        ``"R1"`` or ``"R2"`` when every field of :data:`PAPER_TABLE_FIELDS`
        equals that preset's (relative tolerance 1e-9), whatever the
        unpublished or calibrated parameters; None for any other robot.
    """
    for name, preset in PRESETS.items():
        if all(math.isclose(float(getattr(robot, f, math.nan)), getattr(preset, f), rel_tol=1e-9, abs_tol=0.0)
               for f in PAPER_TABLE_FIELDS):
            return name
    return None


def robot_from_mapping(data: Mapping[str, Any], *, source: str = "robot") -> Robot:
    """Build a robot from a mapping of canonical names, optionally on a preset.

    A key ``base = "R1"`` (or ``"R2"``) starts from that preset and overrides the
    given fields; otherwise every field must be present.

    Every field is a number (TOML integer or float; strings and booleans are
    refused, nothing is coerced), ``base`` is a string.

    Parameters
    ----------
    data : mapping of str to Any
        Field values by canonical name [SI], and optionally ``base``.
    source : str, optional
        Where the mapping comes from (e.g. the file), for messages.

    Returns
    -------
    Robot

    Raises
    ------
    InvalidInput
        On unknown keys, missing fields, values of the wrong type or invalid
        values (the message names the field, the value and what is allowed).
    """
    data = dict(data)
    base_name = data.pop("base", None)
    unknown = sorted(set(data) - set(PARAMETER_NAMES))
    if unknown:
        raise InvalidInput(
            f"{source}: unknown key(s) {unknown}; valid keys are 'base' and: {', '.join(PARAMETER_NAMES)}"
        )
    if base_name is not None:
        if not isinstance(base_name, str):
            raise InvalidInput(f"{source}: base = {base_name!r} ({_type_name(base_name)}) is not allowed: give a "
                               f"preset name as a string, one of: {', '.join(PRESETS)}")
        if base_name not in PRESETS:
            raise InvalidInput(f"{source}: base = {base_name!r} is not a preset; valid: {', '.join(PRESETS)}")
        values = PRESETS[base_name].to_dict()
    else:
        values = {}
        missing = [name for name in PARAMETER_NAMES if name not in data]
        if missing:
            raise InvalidInput(f"{source}: missing field(s) {missing} (or give base = 'R1'|'R2' to start from a preset)")
    values.update(data)
    try:
        return Robot(**values)
    except (TypeError, ValueError) as err:
        raise InvalidInput(f"{source}: {err}") from None


def load_robot(path: str | Path):
    """Read a robot TOML file (flat table of canonical names, SI units).

    The optional key ``model`` names the model: ``"hopper"`` (default, a :class:`Robot`) or
    ``"slip"`` (a :class:`~mhrtrajopt.model.slip.SlipRobot`).

    Parameters
    ----------
    path : str or Path
        The robot file; an optional ``description`` string is read and dropped.

    Returns
    -------
    Robot or SlipRobot

    Raises
    ------
    InvalidInput
        The file cannot be read or parsed, or a field is unknown, missing or invalid.
    """
    path = Path(path)
    data = read_toml(path, "robot")
    source = f"robot file {str(path)!r}"
    description = data.pop("description", "")
    if not isinstance(description, str):
        raise InvalidInput(f"{source}: description = {description!r} ({_type_name(description)}) "
                           "is not allowed: give a string (in quotes)")
    kind = data.pop("model", "hopper")
    if kind == "slip":
        from mhrtrajopt.model.slip import slip_from_mapping

        return slip_from_mapping(data, source=source)
    if kind != "hopper":
        raise InvalidInput(f"{source}: model = {kind!r} is not allowed; valid: hopper, slip")
    return robot_from_mapping(data, source=source)


def save_robot(robot: Robot, path: str | Path, *, description: str = "") -> Path:
    """Write a robot TOML file atomically (canonical names, SI units, unit comments).

    Parameters
    ----------
    robot : Robot
        The parameters to write.
    path : str or Path
        The file to write.
    description : str, optional
        Written as the file's ``description`` key when not empty.

    Returns
    -------
    Path
        ``path``.
    """
    lines = []
    if description:
        lines.append(f"description = {_toml_string(description)}")
    units = _FIELD_UNITS
    for name in PARAMETER_NAMES:
        lines.append(f"{name} = {getattr(robot, name)!r}  # [{units[name]}]")
    return atomic_write_text(Path(path), "\n".join(lines) + "\n")


def resolve_robot(spec: Any):
    """A robot from a preset name (``"R1"``, ``"R2"``, ``"SLIP"``), a TOML path, or robot parameters.

    Parameters
    ----------
    spec : str, Path, Robot or SlipRobot
        A preset name (any case), a robot ``.toml`` file, or robot parameters (returned as they are).

    Returns
    -------
    Robot or SlipRobot

    Raises
    ------
    InvalidInput
        ``spec`` is neither a preset nor a robot file, or the file is invalid.
    """
    if hasattr(spec, "model") and hasattr(spec, "to_vector"):
        return spec
    if str(spec).upper() == "SLIP":
        from mhrtrajopt.model.slip import SLIP_DEFAULT

        return SLIP_DEFAULT
    text = str(spec)
    if text.upper() in PRESETS:
        return PRESETS[text.upper()]
    path = Path(text)
    if path.suffix != ".toml" and not path.exists():
        raise InvalidInput(f"robot {text!r} is neither a preset ({', '.join(PRESETS)}) nor a robot .toml file")
    return load_robot(path)


def _type_name(value: Any) -> str:
    """How a value's type reads in a message (TOML names)."""
    if isinstance(value, (bool, np.bool_)):
        return "a boolean"
    if isinstance(value, str):
        return "a string"
    if isinstance(value, (int, np.integer)):
        return "an integer"
    if isinstance(value, (float, np.floating)):
        return "a decimal number"
    if isinstance(value, Mapping):
        return "a table"
    if isinstance(value, (list, tuple)):
        return "an array"
    return f"a {type(value).__name__}"


def _toml_string(text: str) -> str:
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"') + '"'


_FIELD_UNITS = {
    "m_body": "kg", "m_leg": "kg", "I_body": "kg m^2", "I_leg": "kg m^2", "k_spring": "N/m",
    "r_prestretch": "m", "b_stance": "N s/m", "L1": "m", "L2": "m", "L3": "m", "d_motor": "m",
    "k_drag": "N s^2/m^2", "mu_friction": "-", "r_max": "m", "thrust_max_per_motor": "N",
    "tau_motor": "s", "rotor_area": "m^2", "rotor_fm": "-", "rho_air": "kg/m^3", "g": "m/s^2",
}
