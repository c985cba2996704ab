"""The control specification: TOML edge, validation, round trip."""

import dataclasses
import math
from pathlib import Path

import pytest

from mhrtrajopt.control import SensorSpec, Shaping, ShapingSpec, default_spec, load_spec
from mhrtrajopt.control.spec import spec_from_mapping, spec_to_mapping
from mhrtrajopt.errors import InvalidInput

REPO = Path(__file__).resolve().parents[2]


def test_default_toml_is_the_default_spec():
    assert load_spec(REPO / "problems" / "control" / "default_spec.toml") == default_spec()


def test_units_are_converted_at_the_edge():
    spec = spec_from_mapping({"attitude": {"phase_margin_deg": 40.0, "gain_margin_db": 20.0, "overshoot_pct": 5.0},
                              "sensors": {"mocap_latency_s": 0.02, "gyro_noise_deg_s": 1.0}})
    assert math.isclose(spec.attitude.phase_margin, math.radians(40.0))
    assert math.isclose(spec.attitude.gain_margin, 10.0)
    assert math.isclose(spec.attitude.overshoot_max, 0.05)
    assert spec.sensors.mocap_latency_ticks == 20
    assert math.isclose(spec.sensors.gyro_noise, math.radians(1.0))
    # untouched fields keep their defaults
    assert spec.attitude.settling_time_max == default_spec().attitude.settling_time_max


def test_round_trip_through_the_file_keys():
    spec = default_spec().replace(shaping=ShapingSpec(kind=Shaping.LINEAR, saturation=3.0))
    back = spec_from_mapping(spec_to_mapping(spec))
    assert back.shaping == spec.shaping and back.sensors.mocap_latency_ticks == spec.sensors.mocap_latency_ticks
    for section in ("sensors", "attitude", "position", "verification"):
        a, b = dataclasses.asdict(getattr(spec, section)), dataclasses.asdict(getattr(back, section))
        for key, value in a.items():  # deg/dB/% conversions round in the last bit
            if isinstance(value, float):
                assert math.isclose(value, b[key], rel_tol=1e-12), (section, key)
            else:
                assert value == b[key], (section, key)


def test_unknown_sections_and_keys_list_the_valid_ones(tmp_path):
    with pytest.raises(ValueError, match=r"unknown section\(s\) \['atitude'\]; valid: sensors"):
        spec_from_mapping({"atitude": {}})
    with pytest.raises(ValueError, match=r"unknown key\(s\) \['phase_margin'\] in \[attitude\]; valid: phase_margin_deg"):
        spec_from_mapping({"attitude": {"phase_margin": 0.5}})
    bad = tmp_path / "bad.toml"
    bad.write_text("[attitude\n")
    with pytest.raises(ValueError, match="is not valid TOML"):
        load_spec(bad)
    with pytest.raises(InvalidInput, match="does not exist"):
        load_spec(tmp_path / "missing.toml")


@pytest.mark.parametrize("section, values, message", [
    ("sensors", {"orientation_rate_hz": 300.0}, r"control_rate / orientation_rate = 3.33333 must be a whole number"),
    ("sensors", {"mocap_latency_s": 0.0105}, r"mocap_latency = 0.0105 s is not allowed: it must be a whole number"),
    ("sensors", {"mocap_rate_hz": 2000.0}, r"must not exceed control_rate"),
    ("attitude", {"phase_margin_deg": 95.0}, r"attitude.phase_margin = 95 deg is not allowed"),
    ("attitude", {"gain_margin_db": -3.0}, r"gain_margin = .* must be > 1"),
    ("position", {"crossover_min_rad_s": 5.0, "crossover_max_rad_s": 4.0}, r"crossover_min = 5 rad/s must be below"),
    ("shaping", {"kind": "cube"}, r"\[shaping\] kind = 'cube' is not allowed: 'cube' is unknown; valid: linear, sqrt"),
    ("verification", {"hops": 0}, r"verification.hops = 0 is not allowed"),
    ("verification", {"required_pct": 150.0}, r"required_fraction = 1.5 is not allowed"),
    ("verification", {"drift_tolerance_m": -0.1}, r"verification.drift_tolerance = -0.1 is not allowed"),
])
def test_bad_values_name_the_field(section, values, message):
    with pytest.raises(ValueError, match=message):
        spec_from_mapping({section: values})


def test_sensor_tick_counts():
    s = SensorSpec()
    assert (s.orientation_ticks, s.mocap_ticks, s.mocap_latency_ticks, s.orientation_latency_ticks) == (5, 10, 10, 0)
    assert s.period == 1e-3


def test_shaping_levels_and_its_linear_twin():
    assert ShapingSpec().levels(5.0) == (5.0, 5.0)
    sat = ShapingSpec(kind=Shaping.SQRT, saturation=2.0, max_tilt=0.1)
    assert sat.levels(5.0) == (2.0, 5.0)
    lin = sat.linear()
    assert lin.kind is Shaping.LINEAR and (lin.saturation, lin.max_tilt) == (2.0, 0.1) and sat.kind is Shaping.SQRT
