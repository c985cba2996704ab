"""Tests for mhrtrajopt.design.sizing and mhrtrajopt.design.output (the per-robot design analysis).

Reference numbers:
- [Contract] the model contract (docs/model.md, table of defaults, row r_max): "at the defaults a
  4 m hop reaches r = 0.19 m (body 25 g, 16.1 J stored, as the paper reports) and an 8 m hop 0.25 m".
- [Leg Design], [Energy Storage] the MultiMo-MHR paper, section "Robot Design" (typed in here; the
  tests never read the paper).
"""

from __future__ import annotations

import json
import math
from dataclasses import replace

import matplotlib
import numpy as np
import pytest
from numpy.testing import assert_allclose

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from mhrtrajopt.design import LegTube, band_energy, band_force, peak_leg_force, touchdown_speed  # noqa: E402
from mhrtrajopt.design.sizing import (  # noqa: E402
    DESIGN_OPTIONS,
    default_band_rest_length,
    design_analysis,
    strokes_by_hop_height,
)
from mhrtrajopt.model import R1  # noqa: E402


@pytest.fixture(scope="module")
def report():
    # passive drops from 4 m (reference, always added), 8 m and 30.7 m (the paper's maximum hop)
    return design_analysis("R1", hop_heights=(8.0, 30.7))


# --------------------------------------------------------------------------
# strokes from the simulator against the model contract
# --------------------------------------------------------------------------
def test_stroke_and_energy_at_4m_match_contract(report) -> None:
    p = report.stroke_at(4.0)
    # [Contract] r = 0.19 m printed to 0.01 m -> +-0.005 m
    assert abs(p.peak_stroke - 0.19) <= 0.005
    # [Contract] 16.1 J printed to 0.1 J -> +-0.05 J
    assert abs(p.stored_energy - 16.1) <= 0.05
    # [Contract] body 25 g printed to 1 g -> +-0.5 g (band force over body weight, the paper's convention)
    assert abs(p.body_load_g - 25.0) <= 0.5
    assert not p.stroke_limit_exceeded and p.violations == () and p.failure is None


def test_stroke_at_8m_matches_contract(report) -> None:
    # [Contract] an 8 m hop reaches 0.25 m (printed to 0.01 m -> +-0.005 m)
    assert abs(report.stroke_at(8.0).peak_stroke - 0.25) <= 0.005


def test_stored_energy_is_the_band_formula(report) -> None:
    # the energy comes from the model's locomotion energy; the design formula must agree exactly
    for p in report.strokes:
        assert_allclose(p.stored_energy, band_energy(R1.k_spring, R1.r_prestretch, p.peak_stroke), rtol=1e-10)
        assert_allclose(p.band_force, band_force(R1.k_spring, R1.r_prestretch, p.peak_stroke), rtol=1e-14)


def test_simulated_touchdown_speed_is_quadratic_drag(report) -> None:
    # a vertical rigid drop with F = -k_d |v| v at the CM: the closed form holds to integrator accuracy
    for p in report.strokes:
        assert_allclose(p.touchdown_speed, touchdown_speed(p.hop_height, R1.terminal_velocity, R1.g), rtol=1e-7)


def test_stroke_grows_with_height_and_flags_stroke_limit(report) -> None:
    r = [p.peak_stroke for p in report.strokes]
    assert np.all(np.diff(r) > 0)
    top = report.stroke_at(30.7)
    # 30.7 m touches down at 12.7 m/s and overruns the 0.30 m stroke limit: recorded, not stopped
    assert top.peak_stroke > R1.r_max and top.stroke_limit_exceeded
    assert "stroke_limit" in top.violations
    # the stance ran to its end: the peak ground force exceeds the band force at the peak
    assert top.peak_ground_force > top.band_force


def test_stroke_points_loads_are_consistent(report) -> None:
    p_cr = report.tube.critical_buckling_load
    for p in report.strokes:
        f = peak_leg_force(R1.m_leg, p.touchdown_speed, report.foot_compression)
        assert_allclose(p.leg_force, f, rtol=1e-14)
        assert_allclose(p.safety_factor, p_cr / f, rtol=1e-14)
        assert_allclose(p.band_strain, (R1.r_prestretch + p.peak_stroke) / report.band_rest_length, rtol=1e-14)


# --------------------------------------------------------------------------
# the paper's design numbers through the robot-level analysis
# --------------------------------------------------------------------------
def test_leg_numbers_match_paper(report) -> None:
    # [Leg Design] P_cr = 3638 N (printed to 1 N)
    assert abs(report.leg.critical_buckling_load - 3638.0) <= 0.5
    # [Leg Design] R_CBF 2, 3.6, 8.8 (1-2 significant figures: +-0.05); R_m 1.27, 1.53, 2.07 (+-0.005)
    for g, r_cbf, r_m in ((1.25, 2.0, 1.27), (1.5, 3.6, 1.53), (2.0, 8.8, 2.07)):
        row = report.scaling_row("diameter", g)
        assert abs(row.R_CBF - r_cbf) <= 0.05
        assert abs(row.R_m - r_m) <= 0.005


def test_touchdown_loads_match_paper(report) -> None:
    loads = report.loads
    # [Leg Design] 7.5 m/s, 5 mm: 1147 g (printed to 1 g)
    assert abs(loads.reference_deceleration_g - 1147.0) <= 0.5
    # [Leg Design] 1222 N; with the tabulated m_L = 0.109 kg the force is 0.35 % higher (the paper used an
    # unrounded ~0.1086 kg, see tests/design/test_leg.py), hence rtol 4e-3
    assert_allclose(loads.reference_leg_force, 1222.0, rtol=4e-3)
    # [Leg Design] terminal velocity 12.9 m/s (the default drag is set from it): 3393 g, 3615 N
    assert_allclose(loads.terminal_velocity, 12.9, rtol=1e-12)
    assert abs(loads.terminal_deceleration_g - 3393.0) <= 0.5
    assert_allclose(loads.terminal_leg_force, 3615.0, rtol=4e-3)
    # [Leg Design] "can fully withstand ground contact at terminal velocity": safety factor above 1
    assert loads.survives_terminal_velocity and 1.0 < loads.terminal_safety_factor < 1.01
    # the Euler load is never reached: the critical speed exceeds the terminal velocity
    assert loads.buckling_drop_height is None
    # [Leg Design] 30.7 m lands at 12.8 m/s; pure quadratic drag gives 12.726 m/s (0.6 % lower, see
    # test_leg.py: the paper's model loses less), hence rtol 6e-3
    assert_allclose(report.stroke_at(30.7).touchdown_speed, 12.8, rtol=6e-3)


def test_load_curve_runs_to_terminal_velocity(report) -> None:
    c = report.loads.curve
    v, sf = c.touchdown_speed, c.safety_factor
    assert c.drop_height[0] == 0.0 and np.all(np.diff(v) > 0)
    assert v[-1] >= 0.999 * report.loads.terminal_velocity * (1 - 1e-12)
    assert np.isinf(sf[0]) and np.all(np.diff(sf[1:]) < 0)
    assert_allclose(sf[-1], report.loads.critical_buckling_load / c.leg_force[-1], rtol=1e-14)


def test_storage_numbers_match_paper(report) -> None:
    st = report.storage
    # [Energy Storage] 15800.3 J/kg against ~575 J/kg: ~27.5x (printed to 0.1)
    assert abs(st.band_over_steel - 27.5) <= 0.05
    # [Energy Storage] ~24 J/kg overall at a 4 m hop: "about", so +-1 J/kg; the model stores 16.1 J
    assert abs(st.robot_specific_energy - 24.0) <= 1.0
    assert_allclose(st.robot_specific_energy, report.stroke_at(4.0).stored_energy / R1.m_total, rtol=1e-14)
    # the steel spring for the same energy weighs 27.5x the band
    assert_allclose(st.steel_spring_mass_for_reference / st.band_mass_for_reference,
                    st.band_over_steel, rtol=1e-12)
    # default band rest length: the design strain 2.1 falls at the stroke limit
    assert_allclose(st.strain_at_r_max, 2.1, rtol=1e-12)
    assert_allclose(st.design_strain_stroke, R1.r_max, rtol=1e-12)


def test_equal_mass_trade_rows(report) -> None:
    rows = [r for r in report.scaling if r.kind == "equal_mass"]
    assert_allclose([r.R_m for r in rows], 1.0, atol=1e-12)
    assert np.all(np.diff([r.R_CBF for r in rows]) > 0)
    assert all(r.gamma_t <= 1.0 for r in rows)


def test_tube_mass_fraction_uses_density(report) -> None:
    # [Leg Design] "~3.2 %" of the mass; with the 1560 kg/m^3 CFRP estimate the 16 x 1 x 368 mm tube is 27 g,
    # 3.9 %: the fraction scales with the (unpublished) density, which is what the report says
    frac = report.leg.tube_mass_fraction
    assert_allclose(frac, LegTube().mass / R1.m_total, rtol=1e-14)
    light = design_analysis("R1", tube=LegTube(density=1290.0), hop_heights=(1.0,), reference_hop_height=1.0)
    assert abs(light.leg.tube_mass_fraction - 0.032) <= 0.0005


# --------------------------------------------------------------------------
# other robots, inputs and errors
# --------------------------------------------------------------------------
def test_no_drag_robot_has_free_fall_loads() -> None:
    rob = R1.replace(k_drag=0.0)
    rep = design_analysis(rob, hop_heights=(1.0,), reference_hop_height=1.0)
    assert rep.loads.terminal_velocity is None and rep.loads.terminal_safety_factor is None
    assert_allclose(rep.stroke_at(1.0).touchdown_speed, math.sqrt(2 * R1.g * 1.0), rtol=1e-7)
    # without drag the Euler load is reached by a finite drop: v_cr^2 / 2g with v_cr = sqrt(P_cr x / m_L)
    v_cr2 = LegTube().critical_buckling_load * 0.005 / R1.m_leg
    assert_allclose(rep.loads.buckling_drop_height, v_cr2 / (2 * R1.g), rtol=1e-12)
    assert rep.robot_label == "robot"


@pytest.mark.parametrize("x", [0.0, -0.005])
def test_nonpositive_foot_compression_rejected(x: float) -> None:
    with pytest.raises(ValueError, match=rf"foot_compression = {x:g} m is not allowed"):
        design_analysis("R1", foot_compression=x)


def test_bad_tube_rejected_before_any_simulation() -> None:
    with pytest.raises(ValueError, match=r"wall_thickness = 0 m"):
        design_analysis("R1", tube=LegTube(wall_thickness=0.0))
    with pytest.raises(ValueError, match=r"wall_thickness = 0\.009 m must be below the outer radius 0\.008 m"):
        LegTube(wall_thickness=0.009)


def test_other_bad_inputs_rejected() -> None:
    with pytest.raises(ValueError, match=r"hop_height = -1 m"):
        strokes_by_hop_height(R1, (1.0, -1.0))
    with pytest.raises(ValueError, match=r"stop_on_violation=False"):
        strokes_by_hop_height(R1, (1.0,), options=replace(DESIGN_OPTIONS, stop_on_violation=True))
    with pytest.raises(ValueError, match=r"band_rest_length = 0 m"):
        design_analysis("R1", band_rest_length=0.0)
    with pytest.raises(ValueError, match=r"hop_heights is empty"):
        strokes_by_hop_height(R1, ())
    with pytest.raises(TypeError, match=r"tube must be a LegTube"):
        design_analysis("R1", tube="thin")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match=r"neither a preset"):
        design_analysis("R7")


def test_band_rest_length_default_and_given() -> None:
    assert_allclose(default_band_rest_length(R1), (0.043 + 0.30) / 2.1, rtol=1e-14)
    rep = design_analysis("R1", hop_heights=(1.0,), reference_hop_height=1.0, band_rest_length=0.2)
    assert rep.band_rest_length == 0.2 and rep.band_rest_length_source == "given"
    assert_allclose(rep.stroke_at(1.0).band_strain, (0.043 + rep.stroke_at(1.0).peak_stroke) / 0.2, rtol=1e-14)


def test_save_writes_files_with_inputs(report, tmp_path) -> None:
    paths = report.save(tmp_path / "design")
    assert {p.name for p in paths.values()} == {
        "design.json", "design_strokes.csv", "design_scaling.csv", "design.md", "leg_scaling.png",
        "touchdown_loads.png", "energy_storage.png"}
    data = json.loads((tmp_path / "design" / "design.json").read_text())
    assert data["version"] and data["robot"]["k_spring"] == 622.0 and data["robot_label"] == "R1"
    assert "runtime_s" not in data  # same inputs, same file
    assert len(data["strokes"]) == len(report.strokes)
    lines = (tmp_path / "design" / "design_strokes.csv").read_text().splitlines()
    assert lines[0].startswith("hop_height [m],peak_stroke [m],stored_energy [J]")
    assert len(lines) == 1 + len(report.strokes)
    for name in ("leg_scaling.png", "touchdown_loads.png", "energy_storage.png"):
        assert (tmp_path / "design" / name).stat().st_size > 10_000
    assert plt.get_fignums() == []
    assert "P_cr = 3638.3 N" in report.summary()


def test_public_api_is_documented() -> None:
    import inspect

    from mhrtrajopt.design import output, sizing, tables

    for module in (sizing, output, tables):
        for name in module.__all__:
            obj = getattr(module, name)
            if callable(obj):
                assert inspect.getdoc(obj), f"{module.__name__}.{name} has no docstring"
                for meth_name, meth in vars(obj).items() if inspect.isclass(obj) else ():
                    if callable(meth) and not meth_name.startswith("_"):
                        assert inspect.getdoc(meth), f"{name}.{meth_name} has no docstring"


# --------------------------------------------------------------------------
# the tables as typed, frozen records (issue 14, item 5) and their CSVs with units (item 2)
# --------------------------------------------------------------------------
def test_the_design_tables_are_frozen_typed_records(report) -> None:
    import dataclasses

    from mhrtrajopt.design.tables import LegNumbers, LoadCurve, LoadNumbers, ScalingRow, StorageNumbers

    assert isinstance(report.leg, LegNumbers) and isinstance(report.loads, LoadNumbers)
    assert isinstance(report.storage, StorageNumbers) and all(isinstance(r, ScalingRow) for r in report.scaling)
    assert isinstance(report.loads.curve, LoadCurve) and report.loads.curve.drop_height.shape == (201,)
    for obj, name in ((report.leg, "critical_buckling_load"), (report.scaling[0], "R_CBF"),
                      (report.loads, "terminal_velocity"), (report.storage, "band_over_steel"),
                      (report.loads.curve, "leg_force"), (report.strokes[0], "peak_stroke")):
        with pytest.raises(dataclasses.FrozenInstanceError):
            setattr(obj, name, 0.0)
    # attributes are SI under names without the unit: P_cr of the 1.0 diameter row is the tube's
    assert report.scaling_row("diameter", 1.0).P_cr == report.leg.critical_buckling_load
    assert report.leg.tube_mass == LegTube().mass
    assert repr(report.leg).startswith("LegNumbers(critical_buckling_load=3638.")
    assert repr(report.loads).startswith("LoadNumbers(terminal_velocity=12.9")
    assert "curve=<LoadCurve>" in repr(report.loads)
    assert "\n" not in repr(report) and repr(report).startswith("DesignReport(robot=<Robot")


def test_the_design_dictionaries_keep_the_file_keys_and_are_json_safe(report) -> None:
    data = report.to_dict()
    assert json.loads(json.dumps(data, allow_nan=False)) == data  # inf (safety factor at 0 m) is None
    assert list(data["leg"])[:3] == ["critical_buckling_load_N", "area_moment_m4", "cross_section_area_m2"]
    assert data["leg"]["critical_buckling_load_N"] == report.leg.critical_buckling_load
    assert list(data["scaling"][0]) == ["kind", "gamma_od", "gamma_t", "gamma_l", "R_CBF", "R_m", "P_cr_N",
                                        "tube_mass_kg", "P_cr_per_mass"]
    assert list(data["loads"]) == [
        "terminal_velocity_m_s", "critical_buckling_load_N", "reference_speed_m_s", "reference_deceleration_g",
        "reference_leg_force_N", "reference_safety_factor", "reference_speed_drop_height_m",
        "terminal_deceleration_g", "terminal_leg_force_N", "terminal_safety_factor", "survives_terminal_velocity",
        "buckling_drop_height_m", "curve", "at_hop_heights"]
    curve = data["loads"]["curve"]
    assert curve["safety_factor"][0] is None and curve["leg_force_N"] == report.loads.curve.leg_force.tolist()
    assert data["loads"]["at_hop_heights"][0] == {"hop_height_m": 4.0,
                                                  "touchdown_speed_m_s": report.loads.at_hop_heights[0].touchdown_speed}
    assert data["storage"]["band_specific_energy_J_kg"] == report.storage.band_specific_energy
    assert list(data["storage"]["curve"]) == ["stroke_m", "energy_J", "force_N", "strain"]
    assert data["strokes"][0]["hop_height_m"] == 4.0 and "curve" not in data["strokes"][0]


def test_the_design_csvs_carry_units_and_read_as_floats(report, tmp_path) -> None:
    pd = pytest.importorskip("pandas")
    paths = report.save(tmp_path / "d")
    strokes = pd.read_csv(paths["strokes_csv"])
    assert list(strokes.columns) == [
        "hop_height [m]", "peak_stroke [m]", "stored_energy [J]", "band_force [N]", "body_load [g]",
        "peak_ground_force [N]", "band_strain [-]", "touchdown_speed [m/s]", "leg_deceleration [g]", "leg_force [N]",
        "safety_factor [-]", "stroke_limit_exceeded", "violations", "rebound_height [m]", "failure"]
    for col in strokes.columns[:11]:
        assert strokes[col].dtype == float, col
    assert_allclose(strokes["peak_stroke [m]"], [p.peak_stroke for p in report.strokes], rtol=1e-9)
    scaling = pd.read_csv(paths["scaling_csv"])
    assert list(scaling.columns) == ["kind", "gamma_od [-]", "gamma_t [-]", "gamma_l [-]", "R_CBF [-]", "R_m [-]",
                                     "P_cr [N]", "tube_mass [kg]", "P_cr_per_mass [-]"]
    for col in scaling.columns[1:]:
        assert scaling[col].dtype == float, col
    assert_allclose(scaling["P_cr [N]"], [r.P_cr for r in report.scaling], rtol=1e-9)
