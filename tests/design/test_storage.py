"""Tests for mhrtrajopt.design.storage.

Reference numbers come from the MultiMo-MHR paper, section "Robot Design"
(subsections "Energy Storage" and "Leg Design", cited as [Energy Storage] and
[Leg Design]) and the robot parameter table (Robot 1 column, [Table R1]).
They are typed in here; the tests never read the paper.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from numpy.testing import assert_allclose

from mhrtrajopt.design import (
    ELASTOMER_BAND,
    STANDARD_GRAVITY,
    STEEL_HELICAL_SPRING,
    StorageMaterial,
    band_energy,
    band_force,
    band_mass_for,
    peak_leg_force,
    robot_specific_energy,
    specific_energy_ratio,
    steel_spring_mass_for,
    storage_mass_for,
    stroke_for_energy,
)

K_S = 622.0  # [Table R1] main power spring constant, N/m
R_SP = 0.043  # pre-stretch of the bands, m (value given in the task brief)
STROKE = 0.19  # band stroke, m (value given in the task brief)
M_BODY = 0.588  # [Table R1] body mass, kg
M_TOTAL = 0.588 + 0.109  # [Table R1] body + leg mass, kg
E_4M = 16.6  # [Energy Storage] energy stored for a 4 m hop, J


# --------------------------------------------------------------------------
# band spring
# --------------------------------------------------------------------------
def test_band_force_closed_form() -> None:
    # K_s (r_sp + r) = 622 * 0.233 = 144.926 N exactly
    assert_allclose(band_force(K_S, R_SP, STROKE), 144.926, rtol=1e-12)


def test_band_force_vs_paper_body_load() -> None:
    # [Leg Design]: max body load in stance 146 N (25 g). At r = 0.19 m the band force is
    # 144.9 N, 0.74 % below the printed 146 N, hence rtol 8e-3 for this comparison.
    assert_allclose(band_force(K_S, R_SP, STROKE), 146.0, rtol=8e-3)
    # The stroke that stores the paper's 16.6 J is 0.1920 m, where the force is
    # 146.17 N: that reproduces the printed 146 N to its 1 N precision.
    r = stroke_for_energy(K_S, R_SP, E_4M)
    assert_allclose(r, 0.192, rtol=1e-4)
    assert_allclose(band_force(K_S, R_SP, r), 146.0, rtol=2e-3)
    # ... and 146 N on the 0.588 kg body is ~25 g ([Leg Design]: 25 g's), printed to 1 g
    assert_allclose(band_force(K_S, R_SP, r) / (M_BODY * STANDARD_GRAVITY), 25.0, atol=0.5)


def test_touchdown_force_is_about_8x_body_force() -> None:
    # [Leg Design]: touchdown forces (1222 N) are ~8x the body force (146 N)
    f_leg = peak_leg_force(0.109, 7.5, 0.005)
    f_body = band_force(K_S, R_SP, stroke_for_energy(K_S, R_SP, E_4M))
    assert round(f_leg / f_body) == 8


def test_band_energy_closed_form() -> None:
    # 1/2 K ((r_sp + r)^2 - r_sp^2) = 311 * (0.233^2 - 0.043^2) = 16.30884 J
    assert_allclose(band_energy(K_S, R_SP, STROKE), 16.30884, rtol=1e-12)
    assert band_energy(K_S, R_SP, 0.0) == 0.0


def test_band_energy_is_integral_of_force() -> None:
    r = np.linspace(0.0, STROKE, 20001)
    f = band_force(K_S, R_SP, r)
    work = np.sum(0.5 * (f[1:] + f[:-1]) * np.diff(r))  # exact for a linear force
    assert_allclose(work, band_energy(K_S, R_SP, STROKE), rtol=1e-12)


@given(
    k=st.floats(1.0, 1e4),
    r_sp=st.floats(0.0, 0.2),
    r=st.floats(0.0, 0.5),
)
def test_stroke_for_energy_inverts_band_energy(k: float, r_sp: float, r: float) -> None:
    e = band_energy(k, r_sp, r)
    assert_allclose(stroke_for_energy(k, r_sp, e), r, rtol=1e-10, atol=1e-15)


def test_band_functions_vectorise() -> None:
    r = np.array([0.0, 0.05, 0.1, 0.19])
    e = band_energy(K_S, R_SP, r)
    f = band_force(K_S, R_SP, r)
    assert e.shape == f.shape == r.shape
    assert np.all(np.diff(e) > 0) and np.all(np.diff(f) > 0)
    assert isinstance(band_energy(K_S, R_SP, 0.1), float)


@pytest.mark.parametrize("func", [band_energy, band_force])
def test_negative_stroke_rejected(func) -> None:
    with pytest.raises(ValueError, match=r"stroke = -0\.01 m"):
        func(K_S, R_SP, -0.01)


def test_bad_spring_inputs_rejected() -> None:
    with pytest.raises(ValueError, match=r"k_spring = 0 N/m"):
        band_energy(0.0, R_SP, STROKE)
    with pytest.raises(ValueError, match=r"r_prestretch = -0\.1 m"):
        band_force(K_S, -0.1, STROKE)
    with pytest.raises(ValueError, match=r"energy = -1 J"):
        stroke_for_energy(K_S, R_SP, -1.0)


# --------------------------------------------------------------------------
# storage media and specific energy
# --------------------------------------------------------------------------
def test_material_constants_match_paper() -> None:
    # [Energy Storage]: elastomer bands 11.2 MPa, strain 6.2, 15800.3 J/kg, design strain
    # 2.1; optimal helical metallic spring ~575 J/kg
    assert ELASTOMER_BAND.specific_energy == 15800.3
    assert ELASTOMER_BAND.max_stress == 11.2e6
    assert ELASTOMER_BAND.max_strain == 6.2
    assert ELASTOMER_BAND.design_strain == 2.1
    assert STEEL_HELICAL_SPRING.specific_energy == 575.0
    assert STEEL_HELICAL_SPRING.max_stress is None
    assert ELASTOMER_BAND.source and STEEL_HELICAL_SPRING.source


def test_material_is_frozen() -> None:
    with pytest.raises(dataclasses.FrozenInstanceError):
        ELASTOMER_BAND.specific_energy = 1.0  # type: ignore[misc]


def test_specific_energy_ratio_matches_paper() -> None:
    # [Energy Storage]: elastomer ~27.5x the steel spring; 15800.3 / 575 = 27.479
    ratio = specific_energy_ratio(ELASTOMER_BAND, STEEL_HELICAL_SPRING)
    assert_allclose(ratio, 27.5, atol=0.05)
    assert_allclose(specific_energy_ratio(STEEL_HELICAL_SPRING, ELASTOMER_BAND), 1 / ratio)


def test_robot_specific_energy_matches_paper() -> None:
    # [Energy Storage]: ~16.6 J stored (4 m hop) is an overall ~24 J/kg; on the
    # 0.697 kg Robot 1 it is 23.82 J/kg, so abs 0.5 matches "~24".
    assert_allclose(robot_specific_energy(E_4M, M_TOTAL), 24.0, atol=0.5)


def test_storage_masses() -> None:
    # 16.6 J needs 1.05 g of band (at the tested SE) vs 28.9 g of optimal steel spring
    assert_allclose(band_mass_for(E_4M), E_4M / 15800.3, rtol=1e-15)
    assert_allclose(steel_spring_mass_for(E_4M), E_4M / 575.0, rtol=1e-15)
    assert_allclose(
        steel_spring_mass_for(E_4M) / band_mass_for(E_4M),
        specific_energy_ratio(ELASTOMER_BAND, STEEL_HELICAL_SPRING),
        rtol=1e-14,
    )
    e = np.array([1.0, 10.0])
    assert_allclose(storage_mass_for(e, ELASTOMER_BAND), e / 15800.3, rtol=1e-15)


def test_material_validation() -> None:
    with pytest.raises(ValueError, match=r"specific_energy = -5 J/kg"):
        StorageMaterial("x", -5.0, None, None, "test")
    with pytest.raises(ValueError, match=r"design_strain = 7 .*max_strain = 6\.2"):
        StorageMaterial("x", 1.0, 1e6, 6.2, "test", design_strain=7.0)


def test_robot_specific_energy_rejects_zero_mass() -> None:
    with pytest.raises(ValueError, match=r"m_total = 0 kg"):
        robot_specific_energy(E_4M, 0.0)
