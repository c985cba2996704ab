"""Robot parameters: presets, derived quantities, files, validation."""

import math

import pytest
from numpy.testing import assert_allclose

from mhrtrajopt.model import PARAMETER_NAMES, R1, R2, Robot, load_robot, resolve_robot, save_robot

CANONICAL = (
    "m_body m_leg I_body I_leg k_spring r_prestretch b_stance L1 L2 L3 d_motor k_drag mu_friction r_max "
    "thrust_max_per_motor tau_motor rotor_area rotor_fm rho_air g"
).split()


def test_canonical_field_names_and_order():
    assert list(PARAMETER_NAMES) == CANONICAL


def test_presets_take_the_paper_table_exactly():
    # the paper's table "Robot Parameters"
    assert (R1.m_body, R1.m_leg, R1.I_body, R1.I_leg, R1.k_spring) == (0.588, 0.109, 0.0012, 0.0019, 622.0)
    assert (R1.L1, R1.L2, R1.L3, R1.d_motor) == (0.1053, 0.2821, 0.1191, 0.0820)
    assert (R2.m_body, R2.m_leg, R2.I_body, R2.I_leg, R2.k_spring) == (0.562, 0.122, 0.0012, 0.0021, 828.0)
    assert (R2.L1, R2.L2, R2.L3, R2.d_motor) == (0.0795, 0.2899, 0.1175, 0.0820)


def test_derived_quantities_match_the_model_contract():
    # conformance values of the model contract, R1 with defaults
    assert_allclose(R1.m_total, 0.697, rtol=1e-12)
    assert_allclose(R1.reduced_mass, 0.0919541, rtol=1e-6)
    assert_allclose(R1.body_offset(0.0), -0.0138, rtol=1e-9)
    assert_allclose(R1.l_f0, 0.2704581, rtol=1e-6)
    assert_allclose(R1.I_0, 0.00311751, rtol=1e-5)
    assert_allclose(R1.k_drag, 0.0410887, rtol=1e-5)
    assert_allclose(R1.terminal_velocity, 12.9, rtol=1e-12)
    assert_allclose(R1.alpha_max, 4 * 2.5 / (0.697 * 9.81), rtol=1e-12)


def test_robot_is_frozen():
    with pytest.raises(AttributeError):
        R1.m_body = 1.0  # type: ignore[misc]


def test_toml_round_trip(tmp_path):
    path = save_robot(R2, tmp_path / "r2.toml", description="round trip")
    assert load_robot(path) == R2
    assert resolve_robot(str(path)) == R2
    assert resolve_robot("r1") is R1


@pytest.mark.parametrize(
    "field, value, fragment",
    [
        ("m_body", 0.0, "'m_body' = 0.0"),
        ("m_leg", -0.1, "'m_leg' = -0.1"),
        ("k_spring", -5.0, "'k_spring' = -5.0"),
        ("mu_friction", -0.2, "'mu_friction' = -0.2"),
        ("g", math.nan, "'g' = nan"),
    ],
)
def test_invalid_values_name_the_field_and_value(field, value, fragment):
    with pytest.raises(ValueError, match="must") as err:
        R1.replace(**{field: value})
    assert fragment in str(err.value)


def test_foot_above_the_centre_of_mass_is_rejected():
    with pytest.raises(ValueError, match="foot") as err:
        R1.replace(L2=0.01)
    assert "L2" in str(err.value)


def test_unknown_keys_in_a_file_are_rejected(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text('base = "R1"\nm_bdy = 0.5\n')
    with pytest.raises(ValueError, match="unknown key.*m_bdy.*valid keys"):
        load_robot(path)


def test_file_on_a_preset_overrides_fields(tmp_path):
    path = tmp_path / "heavy.toml"
    path.write_text('base = "R1"\nm_body = 0.788\n')
    robot = load_robot(path)
    assert robot.m_body == 0.788 and robot.m_leg == R1.m_leg


def test_incomplete_file_names_missing_fields(tmp_path):
    path = tmp_path / "partial.toml"
    path.write_text("m_body = 0.5\n")
    with pytest.raises(ValueError, match="missing field"):
        load_robot(path)


def test_shipped_robot_files_equal_the_presets():
    from pathlib import Path

    root = Path(__file__).resolve().parents[2] / "problems" / "robots"
    assert load_robot(root / "r1.toml") == R1
    assert load_robot(root / "r2.toml") == R2


def test_replace_rejects_unknown_fields():
    with pytest.raises(TypeError, match="unknown robot field"):
        R1.replace(mass=1.0)


def test_robot_rejects_non_numbers():
    values = R1.to_dict()
    values["m_body"] = "heavy"
    with pytest.raises(TypeError, match="m_body"):
        Robot(**values)


def test_with_alpha_max_sets_exactly_that_thrust_to_weight():
    assert math.isclose(R1.with_alpha_max(2.0).alpha_max, 2.0, rel_tol=1e-12)
    with pytest.raises(ValueError, match="alpha_max"):
        R1.with_alpha_max(0.0)


@pytest.mark.parametrize(
    "text, fragment",
    [
        ('base = "R1"\nm_body = "0.5"\n', "'m_body' = '0.5' (a string) is not allowed: give a number"),
        ('base = "R1"\nmu_friction = true\n', "'mu_friction' = True (a boolean) is not allowed: give a number"),
        ('base = "R1"\nk_spring = [622]\n', "'k_spring' = [622] (an array)"),
        ("base = 1\n", "base = 1 (an integer) is not allowed: give a preset name as a string"),
        ('base = "R1"\ndescription = 5\n', "description = 5 (an integer) is not allowed: give a string"),
    ],
)
def test_robot_files_have_one_type_per_key_and_nothing_is_coerced(tmp_path, text, fragment):
    from mhrtrajopt.errors import InvalidInput

    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(InvalidInput) as err:
        load_robot(path)
    assert fragment in str(err.value) and "bad.toml" in str(err.value)


def test_integer_robot_fields_are_numbers(tmp_path):
    path = tmp_path / "int.toml"
    path.write_text('base = "R1"\nk_spring = 700\ng = 10\n')
    robot = load_robot(path)
    assert robot.k_spring == 700.0 and isinstance(robot.k_spring, float) and robot.g == 10.0
