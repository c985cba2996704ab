"""The control specification: TOML edge, validation, round trip."""

import dataclasses
import math
from pathlib import Path

import pytest

from mhrtrajopt.control import FeedForwardKind, OrientationSource, SensorSpec, Shaping, ShapingSpec, default_spec, load_spec
from mhrtrajopt.control.spec_file import spec_from_mapping, spec_to_mapping
from mhrtrajopt.errors import InvalidInput, SpecificationError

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


# --------------------------------------------------------------------------
# one strict rule for every key (issue 11, defect 3)
# --------------------------------------------------------------------------
@pytest.mark.parametrize("data, where, allowed", [
    ({"sensors": {"dead_reckoning": "false"}}, r"\[sensors\] dead_reckoning = 'false'", "a TOML boolean"),
    ({"sensors": {"motor_lag": 1}}, r"\[sensors\] motor_lag = 1", "a TOML boolean"),
    ({"regulation": {"integral": "true"}}, r"\[regulation\] integral = 'true'", "a TOML boolean"),
    ({"attitude": {"phase_margin_deg": "35"}}, r"\[attitude\] phase_margin_deg = '35'", "a number"),
    ({"attitude": {"settling_time_s": True}}, r"\[attitude\] settling_time_s = True", "a number"),
    ({"verification": {"hops": 3.0}}, r"\[verification\] hops = 3.0", "an integer"),
    ({"verification": {"seed": "1"}}, r"\[verification\] seed = '1'", "an integer"),
    ({"verification": {"commands_m": [1.0, "2"]}}, r"\[verification\] commands_m = \[1.0, '2'\]", "an array of numbers"),
    ({"verification": {"feedforwards": "C1"}}, r"\[verification\] feedforwards = 'C1'", "an array of the strings"),
    ({"robustness": {"motor_lag_s": 0.05}}, r"\[robustness\] motor_lag_s = 0.05", "an array of numbers"),
    ({"shaping": {"kind": 1}}, r"\[shaping\] kind = 1", "one of the strings 'linear', 'sqrt'"),
    ({"design_vy_m_s": "0.5"}, r"design_vy_m_s = '0.5'", "a number"),
    ({"design_vy_m_s": True}, r"design_vy_m_s = True", "a number"),
])
def test_values_of_the_wrong_toml_type_are_refused_naming_the_key(data, where, allowed):
    # before: design_vy_m_s went through float() ("0.5" -> 0.5, true -> 1.0); the others were refused by the
    # dataclasses without the file key in the message
    with pytest.raises(SpecificationError, match=f"{where} is not allowed: it must be {allowed}"):
        spec_from_mapping(data)


def test_the_new_sections_load_and_validate(tmp_path):
    spec = spec_from_mapping({
        "sensors": {"orientation_source": "mocap", "actuator_delay_s": 0.002},
        "regulation": {"apex_pole": 0.5, "integral": False, "hops_to_settle_max": 8},
        "verification": {"feedforwards": ["optimal", "C1"], "commands_m": [1, 2.5], "energy_tolerance_pct": 5.0},
        "robustness": {"motor_lag_s": [0.02], "mass_pct": 10.0, "orientation_sources": ["imu"], "required": True},
    })
    assert spec.sensors.orientation_source is OrientationSource.MOCAP and spec.sensors.actuator_delay_ticks == 2
    assert spec.sensors.pitch_reading_ticks == spec.sensors.mocap_ticks == 10
    assert spec.sensors.pitch_latency_ticks == spec.sensors.mocap_latency_ticks == 10
    assert (spec.regulation.apex_pole, spec.regulation.integral) == (0.5, False)
    assert spec.verification.feedforwards == (FeedForwardKind.OPTIMAL, FeedForwardKind.C1)
    assert spec.verification.commands == (1.0, 2.5) and spec.verification.energy_tolerance == pytest.approx(0.05)
    assert spec.robustness.motor_lag == (0.02,) and spec.robustness.mass_scale == pytest.approx(0.1)
    assert spec.robustness.required is True
    back = spec_from_mapping(spec_to_mapping(spec))
    assert back.verification.feedforwards == spec.verification.feedforwards and back.robustness == spec.robustness
    for data, message in [
        ({"regulation": {"apex_pole": 1.0}}, r"regulation.apex_pole = 1.0 is not allowed: it must lie in \[0, 1\)"),
        ({"verification": {"feedforwards": ["C1", "C1"]}}, r"must name each feed-forward once"),
        ({"verification": {"feedforwards": ["C2"]}}, r"'C2' is unknown; valid: C1, C3, optimal"),
        ({"verification": {"commands_m": [1.0, -2.0]}}, r"every command must be a finite height > 0"),
        ({"sensors": {"actuator_delay_s": 0.0015}}, r"actuator_delay = 0.0015 s is not allowed: it must be a whole"),
        ({"sensors": {"orientation_source": "gps"}}, r"'gps' is unknown; valid: imu, mocap"),
        ({"robustness": {"mass_pct": 120.0}}, r"robustness.mass_scale = 1.2 is not allowed: it must lie in \[0, 1\)"),
    ]:
        with pytest.raises(SpecificationError, match=message):
            spec_from_mapping(data)
    bad = tmp_path / "bad.toml"
    bad.write_text('[sensors]\ndead_reckoning = "false"\n')
    with pytest.raises(SpecificationError, match=r"spec file .*bad.toml.*\[sensors\] dead_reckoning = 'false'"):
        load_spec(bad)
