"""The control specification: sensors, loop requirements, shaping, verification.

Everything inside is SI (rad, rad/s, s, N, fractions). The TOML file (see
``problems/control/default_spec.toml``) uses keys that carry their unit
(``phase_margin_deg``, ``overshoot_pct``, ``gain_margin_db``, ``mocap_latency_s``),
and :func:`spec_from_mapping` converts them at the edge.

Defaults and where they come from
---------------------------------
* Rates: the paper's control section (1 kHz loop and MPU6050 gyro, 200 Hz
  WT901 orientation sensor dead-reckoned with the gyro in between, 100 Hz
  motion capture sent by radio).
* ``mocap_latency = 10 ms``: an assumption (motion-capture processing plus the
  nRF24L01 radio link; the paper gives no figure).
* ``orientation_latency = 0``: assumption (no figure published).
* Noise: 0.1 deg orientation, 0.2 deg/s gyro per sample, 0.5 mm motion
  capture (assumptions, typical data-sheet orders of magnitude).
* Loop requirements: attitude settling well inside the 0.456 s drop from 1 m
  (model contract, passive hop) and the ~0.3-0.45 s rebound; the position
  loop is slower (it acts in rebound only, over several hops).
* Touchdown tolerance 2 deg: the impact map (paper's Fig. 5 analysis) throws
  a fast-growing share of the energy sideways beyond a few degrees.
"""

from __future__ import annotations

import dataclasses
import enum
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

from mhrtrajopt.io import read_toml
from mhrtrajopt.errors import SpecificationError
from mhrtrajopt.options import parse_choice

__all__ = [
    "Shaping",
    "SensorSpec",
    "LoopSpec",
    "ShapingSpec",
    "VerificationSpec",
    "ControlSpec",
    "SpecificationError",
    "default_spec",
    "load_spec",
    "spec_from_mapping",
    "spec_to_mapping",
]


class Shaping(str, enum.Enum):
    """Output shaping of the attitude PD (saturate, normalise, then ...)."""

    SQRT = "sqrt"  #: signed square root (the paper's)
    LINEAR = "linear"  #: no further shaping

    @classmethod
    def parse(cls, value: "str | Shaping") -> "Shaping":
        """The shaping named ``value``; an error lists the valid names."""
        return parse_choice(cls, value, "unknown shaping")


def _check_positive(owner: str, name: str, value: float, *, allow_zero: bool = False) -> None:
    ok = isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)
    ok = ok and (value >= 0.0 if allow_zero else value > 0.0)
    if not ok:
        need = ">= 0" if allow_zero else "> 0"
        raise ValueError(f"{owner}.{name} = {value!r} is not allowed: it must be a finite number {need}")


def _ticks(owner: str, name: str, interval: float, period: float) -> int:
    n = interval / period
    if abs(n - round(n)) > 1e-6 * max(1.0, n):
        raise ValueError(f"{owner}.{name} = {interval!r} s is not allowed: it must be a whole number of "
                         f"control periods ({period:g} s)")
    return int(round(n))


@dataclass(frozen=True)
class SensorSpec:
    """Sensors and the digital loop.

    Parameters
    ----------
    control_rate : float
        Control loop (and gyro) rate [Hz].
    orientation_rate : float
        Orientation sensor rate [Hz]; a whole divisor of ``control_rate``.
    orientation_latency : float
        Age of an orientation reading when it arrives [s] (whole control periods).
    dead_reckoning : bool
        Integrate the gyro between orientation readings (else hold the last reading).
    mocap_rate : float
        Motion-capture position rate [Hz]; a whole divisor of ``control_rate``.
    mocap_latency : float
        Age of a motion-capture position when it arrives (processing and radio) [s].
    orientation_noise : float
        Standard deviation of an orientation reading [rad].
    gyro_noise : float
        Standard deviation of a gyro reading [rad/s].
    mocap_noise : float
        Standard deviation of a motion-capture position [m].
    motor_lag : bool
        Include the robot's motor lag ``tau_motor`` in the linear models.
    """

    control_rate: float = 1000.0
    orientation_rate: float = 200.0
    orientation_latency: float = 0.0
    dead_reckoning: bool = True
    mocap_rate: float = 100.0
    mocap_latency: float = 0.010
    orientation_noise: float = math.radians(0.1)
    gyro_noise: float = math.radians(0.2)
    mocap_noise: float = 0.0005
    motor_lag: bool = True

    def __post_init__(self) -> None:
        for name in ("control_rate", "orientation_rate", "mocap_rate"):
            _check_positive("sensors", name, getattr(self, name))
        for name in ("orientation_latency", "mocap_latency", "orientation_noise", "gyro_noise", "mocap_noise"):
            _check_positive("sensors", name, getattr(self, name), allow_zero=True)
        for name in ("dead_reckoning", "motor_lag"):
            if not isinstance(getattr(self, name), bool):
                raise ValueError(f"sensors.{name} = {getattr(self, name)!r} is not allowed: it must be true or false")
        for name in ("orientation_rate", "mocap_rate"):
            rate = getattr(self, name)
            if rate > self.control_rate:
                raise ValueError(f"sensors.{name} = {rate:g} Hz is not allowed: it must not exceed "
                                 f"control_rate = {self.control_rate:g} Hz")
            ratio = self.control_rate / rate
            if abs(ratio - round(ratio)) > 1e-6 * ratio:
                raise ValueError(f"sensors.{name} = {rate:g} Hz is not allowed: control_rate / {name} = "
                                 f"{ratio:.6g} must be a whole number")
        _ticks("sensors", "orientation_latency", self.orientation_latency, self.period)
        _ticks("sensors", "mocap_latency", self.mocap_latency, self.period)

    @property
    def period(self) -> float:
        """Control period [s]."""
        return 1.0 / self.control_rate

    @property
    def orientation_ticks(self) -> int:
        """Control periods per orientation reading [-]."""
        return int(round(self.control_rate / self.orientation_rate))

    @property
    def mocap_ticks(self) -> int:
        """Control periods per motion-capture frame [-]."""
        return int(round(self.control_rate / self.mocap_rate))

    @property
    def orientation_latency_ticks(self) -> int:
        """Orientation latency in control periods [-]."""
        return int(round(self.orientation_latency * self.control_rate))

    @property
    def mocap_latency_ticks(self) -> int:
        """Motion-capture latency in control periods [-]."""
        return int(round(self.mocap_latency * self.control_rate))


@dataclass(frozen=True)
class LoopSpec:
    """Requirements on one PD loop (python-control's margins and step metrics).

    Parameters
    ----------
    phase_margin : float
        Smallest phase margin [rad].
    gain_margin : float
        Smallest gain margin [-] (a ratio, > 1).
    crossover_min, crossover_max : float
        Allowed range of the gain-crossover frequency [rad/s].
    overshoot_max : float
        Largest step overshoot [-] (0.1 = 10 %).
    settling_time_max : float
        Longest 2 % settling time of the step response [s].
    """

    phase_margin: float
    gain_margin: float
    crossover_min: float
    crossover_max: float
    overshoot_max: float
    settling_time_max: float
    name: str = field(default="loop", compare=False)

    def validate(self, owner: str) -> None:
        """Raise ValueError naming the bad field."""
        for name in ("phase_margin", "crossover_min", "crossover_max", "settling_time_max"):
            _check_positive(owner, name, getattr(self, name))
        _check_positive(owner, "overshoot_max", self.overshoot_max, allow_zero=True)
        if not self.phase_margin < math.pi / 2:
            raise ValueError(f"{owner}.phase_margin = {math.degrees(self.phase_margin):.4g} deg is not allowed: "
                             "a PD on a double integrator gives less than 90 deg")
        _check_positive(owner, "gain_margin", self.gain_margin)
        if not self.gain_margin > 1.0:
            raise ValueError(f"{owner}.gain_margin = {self.gain_margin!r} is not allowed: it must be > 1 (> 0 dB)")
        if not self.crossover_min < self.crossover_max:
            raise ValueError(f"{owner}.crossover_min = {self.crossover_min:g} rad/s must be below "
                             f"crossover_max = {self.crossover_max:g} rad/s")

    def __post_init__(self) -> None:
        self.validate(self.name)


@dataclass(frozen=True)
class ShapingSpec:
    """Output path of the attitude PD.

    Parameters
    ----------
    kind : Shaping
        ``sqrt`` (the paper's signed square root) or ``linear``.
    saturation : float or None
        Level at which the linear PD output is saturated and by which it is
        normalised to [-1, 1] [N]; ``None`` takes the robot's differential
        thrust range ``F_pair_max``.
    max_tilt : float
        Saturation of the tilt the position cascade asks for [rad].
    """

    kind: Shaping = Shaping.SQRT
    saturation: float | None = None
    max_tilt: float = math.radians(10.0)

    def __post_init__(self) -> None:
        object.__setattr__(self, "kind", Shaping.parse(self.kind))
        if self.saturation is not None:
            _check_positive("shaping", "saturation", self.saturation)
        _check_positive("shaping", "max_tilt", self.max_tilt)
        if not self.max_tilt < math.pi / 4:
            raise ValueError(f"shaping.max_tilt = {math.degrees(self.max_tilt):.4g} deg is not allowed: "
                             "it must stay below 45 deg")

    def levels(self, pair_max: float) -> tuple[float, float]:
        """Saturation ``S`` and output range ``R`` [N] for a robot whose motor pair gives ``pair_max`` [N]."""
        return (self.saturation if self.saturation is not None else pair_max), pair_max

    def linear(self) -> "ShapingSpec":
        """The same output path without the square root (a differentiable law for return maps)."""
        return dataclasses.replace(self, kind=Shaping.LINEAR)


@dataclass(frozen=True)
class VerificationSpec:
    """Closed-loop Monte Carlo in the hybrid simulator.

    Parameters
    ----------
    drop_height : float
        Apex foot clearance of the vertical hopping [m].
    hops : int
        Number of hops [-].
    seed : int
        Seed of the disturbances and the sensor noise.
    theta_disturbance, omega_disturbance, vx_disturbance : float
        Standard deviations of the random apex perturbations of pitch [rad],
        pitch rate [rad/s] and horizontal speed [m/s], drawn every hop.
    touchdown_tolerance : float
        Largest acceptable touchdown angle error [rad].
    required_fraction : float
        Share of hops that must land within the tolerance [-].
    alpha_p : float or None
        Feed-forward rebound thrust-to-weight [-]; ``None`` finds the value
        that keeps the hop height (C1, vertical hop).
    poor_gain_scale : float
        The deliberately poor gain set is every tuned gain times this [-].
    drift_tolerance : float
        Apex distance from the start that the hop-level placement design
        (:func:`mhrtrajopt.control.placement.tune_placement`) weighs like
        the touchdown tolerance [m].
    """

    drop_height: float = 1.0
    hops: int = 50
    seed: int = 1
    theta_disturbance: float = math.radians(3.0)
    omega_disturbance: float = 0.5
    vx_disturbance: float = 0.05
    touchdown_tolerance: float = math.radians(2.0)
    required_fraction: float = 0.95
    alpha_p: float | None = None
    poor_gain_scale: float = 0.1
    drift_tolerance: float = 0.25

    def __post_init__(self) -> None:
        _check_positive("verification", "drop_height", self.drop_height)
        _check_positive("verification", "drift_tolerance", self.drift_tolerance)
        for name in ("hops", "seed"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < (1 if name == "hops" else 0):
                raise ValueError(f"verification.{name} = {value!r} is not allowed: it must be an integer "
                                 f"{'>= 1' if name == 'hops' else '>= 0'}")
        for name in ("theta_disturbance", "omega_disturbance", "vx_disturbance"):
            _check_positive("verification", name, getattr(self, name), allow_zero=True)
        _check_positive("verification", "touchdown_tolerance", self.touchdown_tolerance)
        if not 0.0 < self.required_fraction <= 1.0:
            raise ValueError(f"verification.required_fraction = {self.required_fraction!r} is not allowed: "
                             "it must lie in (0, 1]")
        if self.alpha_p is not None:
            _check_positive("verification", "alpha_p", self.alpha_p)
        _check_positive("verification", "poor_gain_scale", self.poor_gain_scale)


def _attitude_default() -> LoopSpec:
    return LoopSpec(phase_margin=math.radians(35.0), gain_margin=10 ** (10.0 / 20), crossover_min=8.0,
                    crossover_max=40.0, overshoot_max=0.20, settling_time_max=0.35, name="attitude")


def _position_default() -> LoopSpec:
    return LoopSpec(phase_margin=math.radians(35.0), gain_margin=10 ** (6.0 / 20), crossover_min=0.5,
                    crossover_max=4.0, overshoot_max=0.30, settling_time_max=4.0, name="position")


@dataclass(frozen=True)
class ControlSpec:
    """The whole control specification (SI inside).

    Parameters
    ----------
    sensors : SensorSpec
    attitude : LoopSpec
        Pitch PD requirements (active in drop and rebound).
    position : LoopSpec
        Horizontal cascade requirements (active in rebound only).
    shaping : ShapingSpec
    verification : VerificationSpec
    design_vy : float
        Vertical speed of the linearisation point [m/s] (drag on ``vx``).
    """

    sensors: SensorSpec = field(default_factory=SensorSpec)
    attitude: LoopSpec = field(default_factory=_attitude_default)
    position: LoopSpec = field(default_factory=_position_default)
    shaping: ShapingSpec = field(default_factory=ShapingSpec)
    verification: VerificationSpec = field(default_factory=VerificationSpec)
    design_vy: float = 0.0

    def __post_init__(self) -> None:
        self.attitude.validate("attitude")
        self.position.validate("position")
        if not (isinstance(self.design_vy, (int, float)) and math.isfinite(self.design_vy)):
            raise ValueError(f"design_vy = {self.design_vy!r} m/s is not allowed: it must be a finite number")

    def replace(self, **changes: Any) -> "ControlSpec":
        """A copy with some sections replaced."""
        return dataclasses.replace(self, **changes)


def default_spec() -> ControlSpec:
    """The default specification (the same as ``problems/control/default_spec.toml``)."""
    return ControlSpec()


# ---------------------------------------------------------------------------
# TOML edge: unit-carrying keys
# ---------------------------------------------------------------------------
_deg = (math.radians, math.degrees)
_pct = (lambda v: v / 100.0, lambda v: v * 100.0)
_db = (lambda v: 10 ** (v / 20.0), lambda v: 20.0 * math.log10(v))
_same = (lambda v: v, lambda v: v)

#: section -> file key -> (field, (to SI, from SI))
_KEYS: dict[str, dict[str, tuple[str, tuple]]] = {
    "sensors": {
        "control_rate_hz": ("control_rate", _same), "orientation_rate_hz": ("orientation_rate", _same),
        "orientation_latency_s": ("orientation_latency", _same), "dead_reckoning": ("dead_reckoning", _same),
        "mocap_rate_hz": ("mocap_rate", _same), "mocap_latency_s": ("mocap_latency", _same),
        "orientation_noise_deg": ("orientation_noise", _deg), "gyro_noise_deg_s": ("gyro_noise", _deg),
        "mocap_noise_m": ("mocap_noise", _same), "motor_lag": ("motor_lag", _same),
    },
    "attitude": {
        "phase_margin_deg": ("phase_margin", _deg), "gain_margin_db": ("gain_margin", _db),
        "crossover_min_rad_s": ("crossover_min", _same), "crossover_max_rad_s": ("crossover_max", _same),
        "overshoot_pct": ("overshoot_max", _pct), "settling_time_s": ("settling_time_max", _same),
    },
    "shaping": {
        "kind": ("kind", _same), "saturation_n": ("saturation", _same), "max_tilt_deg": ("max_tilt", _deg),
    },
    "verification": {
        "drop_height_m": ("drop_height", _same), "hops": ("hops", _same), "seed": ("seed", _same),
        "theta_disturbance_deg": ("theta_disturbance", _deg), "omega_disturbance_deg_s": ("omega_disturbance", _deg),
        "vx_disturbance_m_s": ("vx_disturbance", _same), "touchdown_tolerance_deg": ("touchdown_tolerance", _deg),
        "required_pct": ("required_fraction", _pct), "alpha_p_pct": ("alpha_p", _pct),
        "poor_gain_scale": ("poor_gain_scale", _same), "drift_tolerance_m": ("drift_tolerance", _same),
    },
}
_KEYS["position"] = _KEYS["attitude"]
_SECTION_TYPES = {"sensors": SensorSpec, "attitude": LoopSpec, "position": LoopSpec, "shaping": ShapingSpec,
                  "verification": VerificationSpec}
_TOP_KEYS = {"design_vy_m_s": "design_vy"}


def spec_from_mapping(data: Mapping[str, Any], *, source: str = "spec") -> ControlSpec:
    """Build a specification from a mapping with unit-carrying keys (as in the TOML file).

    Missing sections and keys take the defaults. Unknown sections or keys
    raise ValueError listing the valid ones.
    """
    data = dict(data)
    data.pop("description", None)
    base = default_spec()
    kwargs: dict[str, Any] = {}
    for key in list(data):
        if key in _TOP_KEYS:
            kwargs[_TOP_KEYS[key]] = float(data.pop(key))
    unknown = sorted(set(data) - set(_KEYS))
    if unknown:
        raise ValueError(f"{source}: unknown section(s) {unknown}; valid: {', '.join(_KEYS)} and keys "
                         f"{', '.join(_TOP_KEYS)}")
    for section, table in data.items():
        if not isinstance(table, Mapping):
            raise ValueError(f"{source}: [{section}] must be a table, got {table!r}")
        keys = _KEYS[section]
        bad = sorted(set(table) - set(keys))
        if bad:
            raise ValueError(f"{source}: unknown key(s) {bad} in [{section}]; valid: {', '.join(keys)}")
        values = dataclasses.asdict(getattr(base, section))
        for key, raw in table.items():
            name, (to_si, _) = keys[key]
            if isinstance(raw, (int, float)) and not isinstance(raw, bool):
                values[name] = to_si(raw) if name not in ("hops", "seed") else raw
            else:
                values[name] = raw
        try:
            if section == "shaping":
                values["kind"] = Shaping.parse(values["kind"])
            if section in ("attitude", "position"):
                values["name"] = section
            kwargs[section] = _SECTION_TYPES[section](**values)
        except (TypeError, ValueError) as err:
            raise ValueError(f"{source}: {err}") from None
    try:
        return ControlSpec(**kwargs)
    except (TypeError, ValueError) as err:
        raise ValueError(f"{source}: {err}") from None


def spec_to_mapping(spec: ControlSpec) -> dict[str, Any]:
    """The specification with unit-carrying keys (the inverse of :func:`spec_from_mapping`)."""
    out: dict[str, Any] = {}
    for section, keys in _KEYS.items():
        sub = getattr(spec, section)
        table = {}
        for key, (name, (_, from_si)) in keys.items():
            value = getattr(sub, name)
            if isinstance(value, enum.Enum):
                value = value.value
            elif isinstance(value, float):
                value = from_si(value)
            table[key] = value
        out[section] = table
    out["design_vy_m_s"] = spec.design_vy
    return out


def load_spec(path: str | Path) -> ControlSpec:
    """Read a specification TOML file (unit-carrying keys; see :func:`spec_from_mapping`)."""
    path = Path(path)
    data = read_toml(path, "spec")
    return spec_from_mapping(data, source=f"spec file {str(path)!r}")
