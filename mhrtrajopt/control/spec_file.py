"""The TOML edge of the control specification: unit-carrying keys, strict types.

One rule for every key: a value must already have the key's TOML type.
Booleans are TOML booleans (``true``/``false``; the string ``"false"`` is
refused), numbers are TOML numbers (a string such as ``"1.0"`` is refused, and
so is a boolean), integers are integers, choices are strings from a closed
set, lists are arrays of those. A refused value raises
:class:`~mhrtrajopt.errors.SpecificationError` naming the key, the value and
what is allowed, before any work.
"""

from __future__ import annotations

import dataclasses
import enum
import math
from pathlib import Path
from typing import Any, Callable, Mapping

from mhrtrajopt.control.spec import (
    ControlSpec,
    FeedForwardKind,
    LoopSpec,
    OrientationSource,
    RegulationSpec,
    RobustnessSpec,
    SensorSpec,
    Shaping,
    ShapingSpec,
    SpecificationError,
    VerificationSpec,
    default_spec,
)
from mhrtrajopt.io import read_toml

__all__ = ["spec_from_mapping", "spec_to_mapping", "load_spec", "KEYS"]

_deg = (math.radians, math.degrees)
_pct = (lambda v: v / 100.0, lambda v: v * 100.0)
_db = (lambda v: 10 ** (v / 20.0), lambda v: 20.0 * math.log10(v))
_same = (lambda v: v, lambda v: v)


@dataclasses.dataclass(frozen=True)
class _Key:
    """One file key: its field, its TOML type and the conversion to SI."""

    field: str
    kind: str  # number | integer | bool | choice | numbers | choices
    convert: tuple[Callable, Callable] = _same
    choices: type[enum.Enum] | None = None

    def allowed(self) -> str:
        if self.kind == "number":
            return "a number (not a string or a boolean)"
        if self.kind == "integer":
            return "an integer (not a string or a boolean)"
        if self.kind == "bool":
            return "a TOML boolean, true or false (not a string)"
        if self.kind == "numbers":
            return "an array of numbers"
        names = ", ".join(repr(m.value) for m in self.choices)
        if self.kind == "choice":
            return f"one of the strings {names}"
        return f"an array of the strings {names}"


def _num(field: str, convert=_same) -> _Key:
    return _Key(field, "number", convert)


_LOOP = {
    "phase_margin_deg": _num("phase_margin", _deg), "gain_margin_db": _num("gain_margin", _db),
    "crossover_min_rad_s": _num("crossover_min"), "crossover_max_rad_s": _num("crossover_max"),
    "overshoot_pct": _num("overshoot_max", _pct), "settling_time_s": _num("settling_time_max"),
}

#: section -> file key -> key description
KEYS: dict[str, dict[str, _Key]] = {
    "sensors": {
        "control_rate_hz": _num("control_rate"), "orientation_rate_hz": _num("orientation_rate"),
        "orientation_latency_s": _num("orientation_latency"), "dead_reckoning": _Key("dead_reckoning", "bool"),
        "mocap_rate_hz": _num("mocap_rate"), "mocap_latency_s": _num("mocap_latency"),
        "orientation_noise_deg": _num("orientation_noise", _deg), "gyro_noise_deg_s": _num("gyro_noise", _deg),
        "mocap_noise_m": _num("mocap_noise"), "motor_lag": _Key("motor_lag", "bool"),
        "orientation_source": _Key("orientation_source", "choice", choices=OrientationSource),
        "actuator_delay_s": _num("actuator_delay"),
    },
    "attitude": _LOOP,
    "position": _LOOP,
    "shaping": {
        "kind": _Key("kind", "choice", choices=Shaping), "saturation_n": _num("saturation"),
        "max_tilt_deg": _num("max_tilt", _deg),
    },
    "regulation": {
        "enabled": _Key("enabled", "bool"), "apex_pole": _num("apex_pole"), "integral": _Key("integral", "bool"),
        "hops_to_settle_max": _Key("hops_to_settle_max", "integer"), "placement": _Key("placement", "bool"),
    },
    "verification": {
        "drop_height_m": _num("drop_height"), "hops": _Key("hops", "integer"), "seed": _Key("seed", "integer"),
        "theta_disturbance_deg": _num("theta_disturbance", _deg),
        "omega_disturbance_deg_s": _num("omega_disturbance", _deg),
        "vx_disturbance_m_s": _num("vx_disturbance"), "touchdown_tolerance_deg": _num("touchdown_tolerance", _deg),
        "required_pct": _num("required_fraction", _pct), "alpha_p_pct": _num("alpha_p", _pct),
        "poor_gain_scale": _num("poor_gain_scale"), "drift_tolerance_m": _num("drift_tolerance"),
        "apex_tolerance_pct": _num("apex_tolerance", _pct), "apex_min_pct": _num("apex_min_fraction", _pct),
        "energy_tolerance_pct": _num("energy_tolerance", _pct),
        "feedforwards": _Key("feedforwards", "choices", choices=FeedForwardKind),
        "c3_alpha_p_pct": _num("c3_alpha_p", _pct),
        "commands_m": _Key("commands", "numbers"), "hops_per_command": _Key("hops_per_command", "integer"),
        "settle_hops": _Key("settle_hops", "integer"), "settle_band_pct": _num("settle_band", _pct),
    },
    "robustness": {
        "motor_lag_s": _Key("motor_lag", "numbers"), "extra_delay_s": _num("extra_delay"),
        "mass_pct": _num("mass_scale", _pct), "inertia_pct": _num("inertia_scale", _pct),
        "orientation_sources": _Key("orientation_sources", "choices", choices=OrientationSource),
        "hops": _Key("hops", "integer"), "design_for_set": _Key("design_for_set", "bool"),
        "required": _Key("required", "bool"),
    },
}
_SECTION_TYPES = {"sensors": SensorSpec, "attitude": LoopSpec, "position": LoopSpec, "shaping": ShapingSpec,
                  "regulation": RegulationSpec, "verification": VerificationSpec, "robustness": RobustnessSpec}
_TOP_KEYS = {"design_vy_m_s": _num("design_vy")}


def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _typed(key: _Key, raw: Any, where: str) -> Any:
    """``raw`` converted to SI if it has the key's TOML type; else a SpecificationError naming it."""
    kind = key.kind
    ok = {
        "number": lambda: _is_number(raw) and math.isfinite(raw),
        "integer": lambda: isinstance(raw, int) and not isinstance(raw, bool),
        "bool": lambda: isinstance(raw, bool),
        "choice": lambda: isinstance(raw, str),
        "numbers": lambda: isinstance(raw, list) and all(_is_number(v) and math.isfinite(v) for v in raw),
        "choices": lambda: isinstance(raw, list) and all(isinstance(v, str) for v in raw),
    }[kind]()
    if not ok:
        raise SpecificationError(f"{where} = {raw!r} is not allowed: it must be {key.allowed()}")
    if kind == "number":
        return key.convert[0](float(raw))
    if kind == "numbers":
        return tuple(key.convert[0](float(v)) for v in raw)
    if kind in ("choice", "choices"):
        values = [raw] if kind == "choice" else raw
        valid = [m.value for m in key.choices]
        bad = [v for v in values if v not in valid]
        if bad:
            raise SpecificationError(f"{where} = {raw!r} is not allowed: {bad[0]!r} is unknown; valid: "
                                     f"{', '.join(valid)}")
        parsed = tuple(key.choices(v) for v in values)
        return parsed[0] if kind == "choice" else parsed
    return raw


def spec_from_mapping(data: Mapping[str, Any], *, source: str = "spec") -> ControlSpec:
    """Build a specification from a mapping with unit-carrying keys (as in the TOML file).

    Missing sections and keys take the defaults. Unknown sections or keys,
    and values of the wrong TOML type, raise
    :class:`~mhrtrajopt.errors.SpecificationError` naming them and what is allowed.

    Parameters
    ----------
    data : mapping of str to Any
        Sections (``sensors``, ``attitude``, ...) of unit-carrying keys, as in the TOML file; an
        optional ``description`` string is dropped.
    source : str, optional
        Where the mapping comes from (e.g. the file), for messages.

    Returns
    -------
    ControlSpec

    Raises
    ------
    SpecificationError
        An unknown section or key, or a value of the wrong type or out of range.
    """
    if not isinstance(data, Mapping):
        raise SpecificationError(f"{source}: must be a table of sections, got {data!r}")
    data = dict(data)
    description = data.pop("description", None)
    if description is not None and not isinstance(description, str):
        raise SpecificationError(f"{source}: description = {description!r} is not allowed: it must be a string")
    base = default_spec()
    kwargs: dict[str, Any] = {}
    for key in list(data):
        if key in _TOP_KEYS:
            kwargs[_TOP_KEYS[key].field] = _typed(_TOP_KEYS[key], data.pop(key), f"{source}: {key}")
    unknown = sorted(set(data) - set(KEYS))
    if unknown:
        raise SpecificationError(f"{source}: unknown section(s) {unknown}; valid: {', '.join(KEYS)} and keys "
                                 f"{', '.join(_TOP_KEYS)}")
    for section, table in data.items():
        if not isinstance(table, Mapping):
            raise SpecificationError(f"{source}: [{section}] must be a table, got {table!r}")
        keys = KEYS[section]
        bad = sorted(set(table) - set(keys))
        if bad:
            raise SpecificationError(f"{source}: unknown key(s) {bad} in [{section}]; valid: {', '.join(keys)}")
        values = {f.name: getattr(getattr(base, section), f.name)
                  for f in dataclasses.fields(_SECTION_TYPES[section]) if f.init}
        for key, raw in table.items():
            values[keys[key].field] = _typed(keys[key], raw, f"{source}: [{section}] {key}")
        if section in ("attitude", "position"):
            values["name"] = section
        try:
            kwargs[section] = _SECTION_TYPES[section](**values)
        except (TypeError, ValueError) as err:
            raise SpecificationError(f"{source}: {err}") from None
    try:
        return ControlSpec(**kwargs)
    except (TypeError, ValueError) as err:
        raise SpecificationError(f"{source}: {err}") from None


def _edge(value: Any, from_si: Callable) -> Any:
    if isinstance(value, enum.Enum):
        return value.value
    if isinstance(value, tuple):
        return [_edge(v, from_si) for v in value]
    if isinstance(value, float):
        return from_si(value)
    return value


def spec_to_mapping(spec: ControlSpec) -> dict[str, Any]:
    """The specification with unit-carrying keys (the inverse of :func:`spec_from_mapping`).

    Parameters
    ----------
    spec : ControlSpec
        The specification.

    Returns
    -------
    dict of str to Any
        Sections of unit-carrying keys (degrees, percent and dB where the keys say so); fields
        left to the toolbox (None) are omitted.
    """
    out: dict[str, Any] = {}
    for section, keys in KEYS.items():
        sub = getattr(spec, section)
        table = {}
        for key, desc in keys.items():
            value = getattr(sub, desc.field)
            if value is None:
                continue  # a default that means "found by the toolbox" (alpha_p, saturation)
            table[key] = _edge(value, desc.convert[1])
        out[section] = table
    out["design_vy_m_s"] = spec.design_vy
    return out


def load_spec(path: str | Path) -> ControlSpec:
    """Read a specification TOML file (unit-carrying keys, strict types; see :func:`spec_from_mapping`).

    Parameters
    ----------
    path : str or Path
        The specification file.

    Returns
    -------
    ControlSpec

    Raises
    ------
    InvalidInput
        The file cannot be read or parsed (a :class:`~mhrtrajopt.errors.SpecificationError` when a
        value is invalid).
    """
    path = Path(path)
    data = read_toml(path, "spec")
    return spec_from_mapping(data, source=f"spec file {str(path)!r}")
