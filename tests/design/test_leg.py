"""Tests for mhrtrajopt.design.leg.

Reference numbers come from the MultiMo-MHR paper, section "Robot Design",
subsection "Leg Design" (cited below as [Leg Design]) and the robot parameter
table (Robot 1 column, cited as [Table R1]). They are typed in here; the tests
never read the paper.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose

from mhrtrajopt.design import (
    STANDARD_GRAVITY,
    LegTube,
    buckling_ratio,
    buckling_safety_factor,
    drag_constant_for_terminal_velocity,
    drop_height_for_speed,
    equal_mass_buckling_ratio,
    equal_mass_thickness_factor,
    mass_ratio,
    peak_leg_deceleration,
    peak_leg_force,
    terminal_velocity,
    touchdown_speed,
)

G = STANDARD_GRAVITY  # 9.81 m/s^2, the value the paper's g-loads imply
M_LEG = 0.109  # [Table R1] leg mass, kg
M_TOTAL = 0.588 + 0.109  # [Table R1] body + leg mass, kg
V_TERMINAL = 12.9  # [Leg Design] terminal velocity, m/s
FOOT_X = 0.005  # [Leg Design] peak foot compression, m


@pytest.fixture
def tube() -> LegTube:
    return LegTube()


# --------------------------------------------------------------------------
# section properties and buckling
# --------------------------------------------------------------------------
def test_defaults_are_paper_leg(tube: LegTube) -> None:
    # [Leg Design]: E_L = 150 GPa, d_OD = 16 mm, d_T = 1 mm, K = 2, L_L = 368 mm
    assert (tube.youngs_modulus, tube.outer_diameter, tube.wall_thickness) == (150e9, 0.016, 0.001)
    assert (tube.length, tube.length_factor) == (0.368, 2.0)


def test_critical_buckling_load_matches_paper(tube: LegTube) -> None:
    # [Leg Design]: P_cr(150 GPa, 16 mm, 1 mm, K=2, 368 mm) = 3638 N (printed to 1 N)
    assert_allclose(tube.critical_buckling_load, 3638.0, rtol=1e-3)


def test_section_properties_closed_form(tube: LegTube) -> None:
    od, t, L = 0.016, 0.001, 0.368
    i_ref = math.pi * (od**4 - (od - 2 * t) ** 4) / 64
    a_ref = math.pi / 4 * (od**2 - (od - 2 * t) ** 2)
    assert_allclose(tube.area_moment, i_ref, rtol=1e-14)
    assert_allclose(tube.cross_section_area, a_ref, rtol=1e-14)
    assert_allclose(tube.mass, a_ref * L * tube.density, rtol=1e-14)
    assert_allclose(
        tube.critical_buckling_load, math.pi**2 * 150e9 * i_ref / (2 * L) ** 2, rtol=1e-14
    )


def test_tube_is_frozen(tube: LegTube) -> None:
    with pytest.raises(dataclasses.FrozenInstanceError):
        tube.length = 1.0  # type: ignore[misc]


# --------------------------------------------------------------------------
# scaling ratios
# --------------------------------------------------------------------------
def test_buckling_ratio_matches_paper(tube: LegTube) -> None:
    # [Leg Design]: R_CBF(gamma_OD = 1.25, 1.5, 2) = 2, 3.6, 8.8 at gamma_T = gamma_L = 1.
    # Printed to 1-2 significant figures (exact: 2.029, 3.596, 8.797), so abs 0.05.
    assert_allclose(buckling_ratio(tube, [1.25, 1.5, 2.0]), [2.0, 3.6, 8.8], atol=0.05)


def test_mass_ratio_matches_paper(tube: LegTube) -> None:
    # [Leg Design]: R_m(gamma_OD = 1.25, 1.5, 2) = 1.27, 1.53, 2.07 (printed to 0.01)
    assert_allclose(mass_ratio(tube, [1.25, 1.5, 2.0]), [1.27, 1.53, 2.07], atol=0.005)


def test_ratios_are_one_at_identity(tube: LegTube) -> None:
    assert buckling_ratio(tube) == pytest.approx(1.0, rel=1e-15)
    assert mass_ratio(tube) == pytest.approx(1.0, rel=1e-15)


@given(
    g_od=st.floats(0.6, 3.0),
    g_t=st.floats(0.2, 1.5),
    g_l=st.floats(0.3, 3.0),
)
def test_ratios_agree_with_scaled_tube(g_od: float, g_t: float, g_l: float) -> None:
    tube = LegTube()
    scaled = tube.scaled(g_od, g_t, g_l)
    assert_allclose(
        buckling_ratio(tube, g_od, g_t, g_l),
        scaled.critical_buckling_load / tube.critical_buckling_load,
        rtol=1e-12,
    )
    assert_allclose(mass_ratio(tube, g_od, g_t, g_l), scaled.mass / tube.mass, rtol=1e-12)


def test_length_scaling_is_inverse_square(tube: LegTube) -> None:
    assert_allclose(buckling_ratio(tube, gamma_l=[0.5, 2.0]), [4.0, 0.25], rtol=1e-14)


@given(g_od=st.floats(1.0, 4.0), g_l=st.floats(0.5, 2.0))
def test_equal_mass_trade_keeps_mass(g_od: float, g_l: float) -> None:
    tube = LegTube()
    g_t = equal_mass_thickness_factor(tube, g_od, g_l)
    assert g_t > 0
    assert_allclose(mass_ratio(tube, g_od, g_t, g_l), 1.0, rtol=0, atol=1e-12)
    assert_allclose(tube.scaled(g_od, g_t, g_l).mass, tube.mass, rtol=1e-12)


def test_equal_mass_trade_increases_buckling_load(tube: LegTube) -> None:
    # [Leg Design]: thinning the wall while widening the tube raises P_cr at equal mass.
    g_od = np.array([1.0, 1.25, 1.5, 2.0, 3.0])
    r = equal_mass_buckling_ratio(tube, g_od)
    assert_allclose(r[0], 1.0, rtol=1e-12)
    assert np.all(np.diff(r) > 0)
    assert np.all(equal_mass_thickness_factor(tube, g_od[1:]) < 1.0)


def test_equal_mass_impossible_raises(tube: LegTube) -> None:
    # a solid rod 0.3 x the diameter is far lighter than the reference tube
    with pytest.raises(ValueError, match=r"gamma_od = 0\.3"):
        equal_mass_thickness_factor(tube, 0.3)


# --------------------------------------------------------------------------
# touchdown loads
# --------------------------------------------------------------------------
def test_peak_deceleration_matches_paper() -> None:
    # [Leg Design]: 7.5 m/s with 5 mm foot compression -> 1147 g; at terminal velocity
    # 12.9 m/s -> 3393 g. a = v^2/x, g = 9.81 gives 1146.8 g and 3392.7 g.
    a = peak_leg_deceleration(np.array([7.5, V_TERMINAL]), FOOT_X) / G
    assert_allclose(a, [1147.0, 3393.0], rtol=2e-3)


def test_peak_force_matches_paper() -> None:
    # [Leg Design]: 1222 N and 3615 N. m_leg * v^2/x with the tabulated m_leg = 0.109 kg
    # gives 1226.3 N and 3627.7 N, both 0.35 % above the paper. The offset is the same
    # for both, i.e. the paper used an unrounded leg mass of ~0.1086 kg (which rounds to
    # the tabulated 0.109 kg), so the honest tolerance on the rounded mass is 0.4 %.
    f = peak_leg_force(M_LEG, np.array([7.5, V_TERMINAL]), FOOT_X)
    assert_allclose(f, [1222.0, 3615.0], rtol=4e-3)
    implied_mass = np.array([1222.0, 3615.0]) / peak_leg_deceleration(
        np.array([7.5, V_TERMINAL]), FOOT_X
    )
    assert_allclose(implied_mass, 0.1086, atol=1e-4)
    assert round(float(implied_mass.mean()), 3) == M_LEG


def test_peak_force_is_mass_times_deceleration() -> None:
    assert_allclose(
        peak_leg_force(0.2, 3.0, 0.01), 0.2 * peak_leg_deceleration(3.0, 0.01), rtol=1e-15
    )
    assert peak_leg_force(M_LEG, 0.0, FOOT_X) == 0.0


def test_cbf_withstands_terminal_velocity_touchdown(tube: LegTube) -> None:
    # [Leg Design]: "the current system can fully withstand ground contact at terminal
    # velocity" -- 3638 N vs 3615 N in the paper (3628 N here); a thin but positive margin.
    sf = tube.critical_buckling_load / peak_leg_force(M_LEG, V_TERMINAL, FOOT_X)
    assert 1.0 < sf < 1.01


# --------------------------------------------------------------------------
# drop with quadratic drag
# --------------------------------------------------------------------------
def test_terminal_velocity_and_drag_constant_roundtrip() -> None:
    k = drag_constant_for_terminal_velocity(M_TOTAL, V_TERMINAL)
    assert_allclose(k, M_TOTAL * G / V_TERMINAL**2, rtol=1e-15)
    assert_allclose(terminal_velocity(M_TOTAL, k), V_TERMINAL, rtol=1e-14)


def test_touchdown_speed_from_max_hop() -> None:
    # [Leg Design]: a 30.7 m drop lands at 12.8 m/s with 12.9 m/s terminal velocity.
    # Pure quadratic drag gives 12.726 m/s (0.58 % lower); the paper's number comes from
    # its dynamic model, whose drag loss is a mass-scaled measured efficiency, so an
    # exact match is not expected. Tolerance 6e-3 reflects that model difference.
    assert_allclose(touchdown_speed(30.7, V_TERMINAL), 12.8, rtol=6e-3)


@given(h=st.floats(1e-9, 0.5))
def test_touchdown_speed_small_drop_is_free_fall(h: float) -> None:
    # v -> sqrt(2 g h) as h -> 0. With x = 2 g h / v_t^2, 1 - exp(-x) >= x - x^2/2, so
    # v / sqrt(2 g h) lies in [1 - x/2, 1]: the relative gap is bounded by g h / v_t^2.
    free_fall = math.sqrt(2 * G * h)
    v = touchdown_speed(h, V_TERMINAL)
    assert v <= free_fall * (1 + 1e-12)
    assert_allclose(v, free_fall, rtol=G * h / V_TERMINAL**2 + 1e-12)


@given(h=st.floats(200.0, 1e5))
def test_touchdown_speed_large_drop_is_terminal(h: float) -> None:
    # exp(-2 g h / v_t^2) < 1e-10 for h >= 200 m
    assert_allclose(touchdown_speed(h, V_TERMINAL), V_TERMINAL, rtol=1e-9)


@given(h=st.floats(0.0, 200.0, allow_subnormal=False), vt=st.floats(1.0, 50.0))
def test_touchdown_speed_bounds_and_inverse(h: float, vt: float) -> None:
    v = touchdown_speed(h, vt)
    assert 0.0 <= v <= min(vt, math.sqrt(2 * G * h)) * (1 + 1e-12)
    if v < vt * (1 - 1e-6):
        assert_allclose(drop_height_for_speed(v, vt), h, rtol=1e-6, atol=1e-12)


def test_touchdown_speed_monotone_vectorised() -> None:
    h = np.linspace(0.0, 50.0, 101)
    v = touchdown_speed(h, V_TERMINAL)
    assert isinstance(v, np.ndarray) and v.shape == h.shape
    assert v[0] == 0.0 and np.all(np.diff(v) > 0)


def test_drop_height_for_speed_rejects_terminal() -> None:
    with pytest.raises(ValueError, match=r"speed = .*12\.9.*terminal velocity"):
        drop_height_for_speed(12.9, V_TERMINAL)


def test_safety_factor_vectorised(tube: LegTube) -> None:
    h = np.array([0.0, 1.0, 4.0, 30.7, 1000.0])
    sf = buckling_safety_factor(tube, M_LEG, h, V_TERMINAL, FOOT_X)
    assert isinstance(sf, np.ndarray) and sf.shape == h.shape
    assert np.isinf(sf[0])
    assert np.all(np.diff(sf) < 0)
    # far drop -> terminal velocity limit P_cr / (m v_t^2 / x), about 1.003
    expected = tube.critical_buckling_load / (M_LEG * V_TERMINAL**2 / FOOT_X)
    assert_allclose(sf[-1], expected, rtol=1e-12)
    assert np.all(sf > 1.0)
    scalar = buckling_safety_factor(tube, M_LEG, 4.0, V_TERMINAL, FOOT_X)
    assert isinstance(scalar, float) and scalar == pytest.approx(sf[2], rel=1e-15)


# --------------------------------------------------------------------------
# invalid input
# --------------------------------------------------------------------------
def test_zero_wall_thickness_rejected() -> None:
    with pytest.raises(ValueError, match=r"wall_thickness = 0 m"):
        LegTube(wall_thickness=0.0)


def test_wall_thicker_than_radius_rejected() -> None:
    msg = r"wall_thickness = 0\.009 m must be below the outer radius 0\.008 m"
    with pytest.raises(ValueError, match=msg):
        LegTube(wall_thickness=0.009)
    with pytest.raises(ValueError, match=r"wall_thickness = 0\.008 m"):
        LegTube(wall_thickness=0.008)  # exactly the radius: a solid rod, not a tube


@pytest.mark.parametrize(
    "field", ["youngs_modulus", "outer_diameter", "length", "length_factor", "density"]
)
def test_nonpositive_fields_rejected(field: str) -> None:
    with pytest.raises(ValueError, match=rf"{field} = -1 "):
        LegTube(**{field: -1.0})


def test_scaled_wall_beyond_radius_rejected(tube: LegTube) -> None:
    with pytest.raises(ValueError, match=r"wall_thickness = 0\.009 m"):
        buckling_ratio(tube, gamma_t=9.0)
    with pytest.raises(ValueError, match=r"wall_thickness = 0\.009 m"):
        tube.scaled(gamma_t=9.0)


@pytest.mark.parametrize("x", [0.0, -0.005])
def test_nonpositive_compression_rejected(x: float) -> None:
    with pytest.raises(ValueError, match=rf"foot_compression = {x:g} m"):
        peak_leg_deceleration(7.5, x)
    with pytest.raises(ValueError, match=r"foot_compression"):
        peak_leg_force(M_LEG, 7.5, x)


def test_negative_speed_rejected() -> None:
    with pytest.raises(ValueError, match=r"touchdown_speed = -1 m/s"):
        peak_leg_deceleration(-1.0, FOOT_X)


def test_negative_drop_height_rejected() -> None:
    with pytest.raises(ValueError, match=r"drop_height = \[-1\.\]"):
        touchdown_speed(np.array([1.0, -1.0]), V_TERMINAL)


def test_public_api_is_complete() -> None:
    import mhrtrajopt.design as design
    from mhrtrajopt.design import impact, leg, storage

    for mod in (design, leg, impact, storage):
        assert all(hasattr(mod, name) for name in mod.__all__), mod.__name__
    assert leg.touchdown_speed is impact.touchdown_speed
    assert set(leg.__all__) | set(storage.__all__) == set(design.__all__)


@settings(max_examples=50)
@given(od=st.floats(1e-3, 0.1), frac=st.floats(0.01, 0.99))
def test_any_wall_inside_radius_accepted(od: float, frac: float) -> None:
    t = LegTube(outer_diameter=od, wall_thickness=frac * od / 2)
    assert t.area_moment > 0 and t.mass > 0
