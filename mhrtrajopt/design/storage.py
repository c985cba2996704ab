"""Elastic energy storage: pre-stretched band spring and storage-material figures.

The MultiMo-MHR stores its hopping energy in elastomer bands that run between
body and leg. The bands are modelled as one linear spring of stiffness K_s
that is already stretched by r_sp when the leg is fully extended; a further
stroke r then gives the force K_s (r_sp + r) and stores
1/2 K_s ((r_sp + r)^2 - r_sp^2) beyond the pre-stretch.

The module also records the specific-energy (energy per unit mass) figures
the paper uses to compare elastomer bands with an optimal helical steel spring,
and the mass each medium would need to hold a given energy.

SI units throughout; numeric functions accept scalars or broadcastable arrays
and return ``float`` for scalar input and :class:`numpy.ndarray` otherwise.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from ._checks import _check, _out

__all__ = [
    "StorageMaterial",
    "ELASTOMER_BAND",
    "STEEL_HELICAL_SPRING",
    "band_energy",
    "band_force",
    "stroke_for_energy",
    "specific_energy_ratio",
    "robot_specific_energy",
    "storage_mass_for",
    "band_mass_for",
    "steel_spring_mass_for",
]


# ---------------------------------------------------------------------------
# pre-stretched linear band spring
# ---------------------------------------------------------------------------
def band_energy(
    k_spring: ArrayLike, r_prestretch: ArrayLike, stroke: ArrayLike
) -> float | np.ndarray:
    """Energy stored by a stroke beyond the pre-stretch, 1/2 K ((r_sp + r)^2 - r_sp^2) [J].

    Parameters
    ----------
    k_spring : array_like
        Combined band stiffness K_s [N/m], > 0.
    r_prestretch : array_like
        Pre-stretch r_sp at zero stroke [m], >= 0.
    stroke : array_like
        Additional stretch r [m], >= 0.

    Returns
    -------
    float or numpy.ndarray
        Stored energy [J].
    """
    k = _check("k_spring", k_spring, "N/m")
    r_sp = _check("r_prestretch", r_prestretch, "m", allow_zero=True)
    r = _check("stroke", stroke, "m", allow_zero=True)
    # expanded form r (2 r_sp + r) avoids cancellation for small strokes
    return _out(0.5 * k * r * (2.0 * r_sp + r))


def band_force(
    k_spring: ArrayLike, r_prestretch: ArrayLike, stroke: ArrayLike
) -> float | np.ndarray:
    """Band tension at a stroke, K (r_sp + r) [N].

    Parameters
    ----------
    k_spring : array_like
        Combined band stiffness K_s [N/m], > 0.
    r_prestretch : array_like
        Pre-stretch r_sp at zero stroke [m], >= 0.
    stroke : array_like
        Additional stretch r [m], >= 0.

    Returns
    -------
    float or numpy.ndarray
        Force [N].
    """
    k = _check("k_spring", k_spring, "N/m")
    r_sp = _check("r_prestretch", r_prestretch, "m", allow_zero=True)
    r = _check("stroke", stroke, "m", allow_zero=True)
    return _out(k * (r_sp + r))


def stroke_for_energy(
    k_spring: ArrayLike, r_prestretch: ArrayLike, energy: ArrayLike
) -> float | np.ndarray:
    """Stroke that stores a given energy beyond the pre-stretch [m].

    Inverse of :func:`band_energy`: r = sqrt(r_sp^2 + 2 E / K) - r_sp, written
    as 2 E / K / (sqrt(r_sp^2 + 2 E / K) + r_sp) to stay accurate for small E.

    Parameters
    ----------
    k_spring : array_like
        Combined band stiffness K_s [N/m], > 0.
    r_prestretch : array_like
        Pre-stretch r_sp [m], >= 0.
    energy : array_like
        Energy to store [J], >= 0.

    Returns
    -------
    float or numpy.ndarray
        Stroke r [m].
    """
    k = _check("k_spring", k_spring, "N/m")
    r_sp = _check("r_prestretch", r_prestretch, "m", allow_zero=True)
    e = _check("energy", energy, "J", allow_zero=True)
    q = 2.0 * e / k
    denom = np.sqrt(r_sp**2 + q) + r_sp
    with np.errstate(invalid="ignore", divide="ignore"):
        r = np.where(denom > 0.0, q / np.where(denom > 0.0, denom, 1.0), 0.0)
    return _out(r)


# ---------------------------------------------------------------------------
# storage materials
# ---------------------------------------------------------------------------
@dataclass(frozen=True)
class StorageMaterial:
    """Energy-storage medium described by its specific energy.

    Parameters
    ----------
    name : str
        Short human-readable name.
    specific_energy : float
        Recoverable elastic energy per unit mass of the medium [J/kg], > 0.
    max_stress : float or None
        Maximum (cross-section averaged) stress reached in the figure's test [Pa].
    max_strain : float or None
        Maximum engineering strain reached in the figure's test [-].
    source : str
        Where the numbers come from.
    design_strain : float or None
        Working strain limit chosen for the design, if lower than ``max_strain`` [-].
    """

    name: str
    specific_energy: float
    max_stress: float | None
    max_strain: float | None
    source: str
    design_strain: float | None = None

    def __post_init__(self) -> None:
        _check("specific_energy", self.specific_energy, "J/kg")
        for field, unit in (("max_stress", "Pa"), ("max_strain", "-"), ("design_strain", "-")):
            value = getattr(self, field)
            if value is not None:
                _check(field, value, unit)
        if (
            self.design_strain is not None
            and self.max_strain is not None
            and self.design_strain > self.max_strain
        ):
            raise ValueError(
                f"design_strain = {self.design_strain:g} must not exceed "
                f"max_strain = {self.max_strain:g}"
            )


#: Elastomer bands in the paper's low-speed tensile tests: 11.2 MPa average
#: cross-section stress at a strain of 6.2 and 15800.3 J/kg. The robot limits
#: the working strain to 2.1 for margin against rate effects and for band life.
ELASTOMER_BAND = StorageMaterial(
    name="elastomer band",
    specific_energy=15800.3,
    max_stress=11.2e6,
    max_strain=6.2,
    source=(
        "MultiMo-MHR paper, Robot Design / Energy Storage: low-speed tensile "
        "tests of the robot's elastomer bands"
    ),
    design_strain=2.1,
)

#: Optimal helical metallic (steel) spring, ~575 J/kg, the comparison figure
#: the MultiMo-MHR paper quotes from Woodward & Sitti (2014).
STEEL_HELICAL_SPRING = StorageMaterial(
    name="optimal helical steel spring",
    specific_energy=575.0,
    max_stress=None,
    max_strain=None,
    source=(
        "MultiMo-MHR paper, Robot Design / Energy Storage, citing Woodward & "
        "Sitti (2014) for an optimal helical metallic spring"
    ),
)


def specific_energy_ratio(a: StorageMaterial, b: StorageMaterial) -> float:
    """How many times more energy per unit mass ``a`` stores than ``b`` [-].

    Parameters
    ----------
    a, b : StorageMaterial
        Media to compare.

    Returns
    -------
    float
        a.specific_energy / b.specific_energy.
    """
    return a.specific_energy / b.specific_energy


def robot_specific_energy(stored_energy: ArrayLike, m_total: ArrayLike) -> float | np.ndarray:
    """Whole-robot specific energy, stored energy over total mass [J/kg].

    Parameters
    ----------
    stored_energy : array_like
        Energy held in the spring at full stroke [J], >= 0.
    m_total : array_like
        Total robot mass [kg], > 0.
    """
    e = _check("stored_energy", stored_energy, "J", allow_zero=True)
    m = _check("m_total", m_total, "kg")
    return _out(e / m)


def storage_mass_for(energy: ArrayLike, material: StorageMaterial) -> float | np.ndarray:
    """Mass of a storage medium needed to hold an energy, E / SE [kg].

    Parameters
    ----------
    energy : array_like
        Energy to store [J], >= 0.
    material : StorageMaterial
        Medium, via its ``specific_energy``.
    """
    e = _check("energy", energy, "J", allow_zero=True)
    return _out(e / material.specific_energy)


def band_mass_for(energy: ArrayLike) -> float | np.ndarray:
    """Elastomer-band mass needed to hold an energy at :data:`ELASTOMER_BAND`'s SE [kg].

    This uses the tested maximum specific energy, so it is a lower bound for a
    band run at the lower design strain.

    Parameters
    ----------
    energy : array_like
        Energy to store [J], >= 0.
    """
    return storage_mass_for(energy, ELASTOMER_BAND)


def steel_spring_mass_for(energy: ArrayLike) -> float | np.ndarray:
    """Optimal helical steel spring mass needed to hold an energy [kg].

    Parameters
    ----------
    energy : array_like
        Energy to store [J], >= 0.
    """
    return storage_mass_for(energy, STEEL_HELICAL_SPRING)
