"""Hopping-leg structural sizing: Euler buckling of the leg tube and touchdown loads.

The MultiMo-MHR leg is a thin-walled carbon-fibre tube loaded mainly in axial
compression, so its governing failure mode is taken to be Euler buckling. The
largest axial load does not come from the body during stance but from the
foot striking the ground at touchdown, which is set by the leg mass, the
touchdown speed and how far the foot contact material compresses. This module
collects the closed-form relations needed to size the tube against that load:

* tube section properties, critical buckling load and mass (:class:`LegTube`);
* scaling ratios of buckling load and mass when diameter, wall thickness and
  length are scaled, including the equal-mass trade of wall for diameter;
* a linear-contact touchdown model giving peak leg deceleration and force and
  drop height to touchdown speed under quadratic aerodynamic drag (defined in
  :mod:`mhrtrajopt.design.impact` and re-exported here);
* a buckling safety factor over drop height.

Everything is in SI units and uses plain NumPy; functions that take numbers
accept scalars or arrays (broadcast together) and return ``float`` for scalar
input and :class:`numpy.ndarray` otherwise.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import ArrayLike

from ._checks import _check, _fmt, _out
from .impact import (
    STANDARD_GRAVITY,
    drag_constant_for_terminal_velocity,
    drop_height_for_speed,
    peak_leg_deceleration,
    peak_leg_force,
    terminal_velocity,
    touchdown_speed,
)

__all__ = [
    "CFRP_DENSITY",
    "STANDARD_GRAVITY",
    "LegTube",
    "buckling_ratio",
    "mass_ratio",
    "equal_mass_thickness_factor",
    "equal_mass_buckling_ratio",
    "peak_leg_deceleration",
    "peak_leg_force",
    "terminal_velocity",
    "drag_constant_for_terminal_velocity",
    "touchdown_speed",
    "drop_height_for_speed",
    "buckling_safety_factor",
]

#: Default carbon-fibre tube density [kg/m^3]. The paper gives no density, so
#: this is a rule-of-mixtures estimate for a unidirectional carbon/epoxy tube
#: with fibre volume fraction 0.6: 0.6 * 1800 (standard-modulus carbon fibre)
#: + 0.4 * 1200 (cured epoxy) = 1560 kg/m^3, inside the 1500-1600 kg/m^3 range
#: usually quoted for pultruded or roll-wrapped CFRP. Mass *ratios* do not
#: depend on it.
CFRP_DENSITY: float = 1560.0


# ---------------------------------------------------------------------------
# section helpers
# ---------------------------------------------------------------------------
def _tube_area(od: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Annular cross-section area pi/4 (OD^2 - (OD - 2T)^2) [m^2]."""
    return 0.25 * np.pi * (od**2 - (od - 2.0 * t) ** 2)


def _tube_moment(od: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Annular second moment of area pi/64 (OD^4 - (OD - 2T)^4) [m^4]."""
    return np.pi * (od**4 - (od - 2.0 * t) ** 4) / 64.0


def _check_wall(od: np.ndarray, t: np.ndarray, what: str = "wall_thickness") -> None:
    """Raise if a wall is not strictly inside the outer radius."""
    od, t = np.broadcast_arrays(od, t)
    bad = t >= 0.5 * od
    if np.any(bad):
        raise ValueError(
            f"{what} = {_fmt(t[bad] if t.ndim else t)} m must be below the outer radius "
            f"{_fmt(0.5 * od[bad] if od.ndim else 0.5 * od)} m (a tube wall cannot "
            "exceed half the outer diameter)"
        )


# ---------------------------------------------------------------------------
# the tube
# ---------------------------------------------------------------------------
@dataclass(frozen=True)
class LegTube:
    """Thin-walled circular leg tube treated as an Euler column.

    Defaults describe the MultiMo-MHR Robot 1 leg as given in the paper's
    buckling example.

    Parameters
    ----------
    youngs_modulus : float
        Axial Young's modulus E_L of the tube material [Pa]. Default 150e9.
    outer_diameter : float
        Outer diameter d_OD [m]. Default 0.016.
    wall_thickness : float
        Wall thickness d_T [m]; must satisfy 0 < d_T < d_OD / 2. Default 0.001.
    length : float
        Unsupported column length L_L [m]. Default 0.368.
    length_factor : float
        Euler effective-length factor K [-]; 2.0 is a column fixed at one end
        and free at the other (the foot end loaded, the top end clamped).
    density : float
        Material density rho [kg/m^3]. Default :data:`CFRP_DENSITY` (1560, a
        rule-of-mixtures CFRP estimate; the paper does not state one).
    """

    youngs_modulus: float = 150e9
    outer_diameter: float = 0.016
    wall_thickness: float = 0.001
    length: float = 0.368
    length_factor: float = 2.0
    density: float = CFRP_DENSITY

    def __post_init__(self) -> None:
        units = {
            "youngs_modulus": "Pa",
            "outer_diameter": "m",
            "wall_thickness": "m",
            "length": "m",
            "length_factor": "-",
            "density": "kg/m^3",
        }
        for name, unit in units.items():
            value = getattr(self, name)
            if np.ndim(value) != 0:
                raise ValueError(f"{name} must be a scalar, got shape {np.shape(value)}")
            _check(name, value, unit)
        _check_wall(np.asarray(self.outer_diameter), np.asarray(self.wall_thickness))

    @property
    def area_moment(self) -> float:
        """Second moment of area of the annulus, pi (OD^4 - (OD - 2T)^4) / 64 [m^4]."""
        return float(_tube_moment(self.outer_diameter, self.wall_thickness))

    @property
    def cross_section_area(self) -> float:
        """Annular cross-section area, pi/4 (OD^2 - (OD - 2T)^2) [m^2]."""
        return float(_tube_area(self.outer_diameter, self.wall_thickness))

    @property
    def critical_buckling_load(self) -> float:
        """Euler critical buckling load P_cr = pi^2 E I / (K L)^2 [N]."""
        kl = self.length_factor * self.length
        return float(np.pi**2 * self.youngs_modulus * self.area_moment / kl**2)

    @property
    def mass(self) -> float:
        """Tube mass, cross-section area times length times density [kg]."""
        return self.cross_section_area * self.length * self.density

    def scaled(self, gamma_od: float = 1.0, gamma_t: float = 1.0, gamma_l: float = 1.0) -> LegTube:
        """Return a copy with diameter, wall thickness and length scaled.

        Parameters
        ----------
        gamma_od, gamma_t, gamma_l : float
            Positive scale factors [-] on outer diameter, wall thickness and length.

        Returns
        -------
        LegTube
            The scaled tube (validated like any other instance).
        """
        for name, val in (("gamma_od", gamma_od), ("gamma_t", gamma_t), ("gamma_l", gamma_l)):
            _check(name, val, "-")
        return replace(
            self,
            outer_diameter=self.outer_diameter * gamma_od,
            wall_thickness=self.wall_thickness * gamma_t,
            length=self.length * gamma_l,
        )


# ---------------------------------------------------------------------------
# scaling ratios
# ---------------------------------------------------------------------------
def _scaled_geometry(
    tube: LegTube, gamma_od: ArrayLike, gamma_t: ArrayLike, gamma_l: ArrayLike
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    g_od = _check("gamma_od", gamma_od, "-")
    g_t = _check("gamma_t", gamma_t, "-")
    g_l = _check("gamma_l", gamma_l, "-")
    od = g_od * tube.outer_diameter
    t = g_t * tube.wall_thickness
    _check_wall(od, t, "scaled wall_thickness")
    return od, t, g_l


def buckling_ratio(
    tube: LegTube, gamma_od: ArrayLike = 1.0, gamma_t: ArrayLike = 1.0, gamma_l: ArrayLike = 1.0
) -> float | np.ndarray:
    """Critical-buckling-load ratio R_CBF of a scaled tube to the unscaled one.

    R_CBF = P_cr(gamma_od, gamma_t, gamma_l) / P_cr(1, 1, 1). E and K cancel.

    Parameters
    ----------
    tube : LegTube
        Reference tube.
    gamma_od, gamma_t, gamma_l : array_like
        Positive scale factors [-] on outer diameter, wall thickness and length.

    Returns
    -------
    float or numpy.ndarray
        R_CBF [-].
    """
    od, t, g_l = _scaled_geometry(tube, gamma_od, gamma_t, gamma_l)
    ratio = _tube_moment(od, t) / tube.area_moment / g_l**2
    return _out(ratio)


def mass_ratio(
    tube: LegTube, gamma_od: ArrayLike = 1.0, gamma_t: ArrayLike = 1.0, gamma_l: ArrayLike = 1.0
) -> float | np.ndarray:
    """Tube mass ratio R_m of a scaled tube to the unscaled one (density cancels).

    Parameters
    ----------
    tube : LegTube
        Reference tube.
    gamma_od, gamma_t, gamma_l : array_like
        Positive scale factors [-] on outer diameter, wall thickness and length.

    Returns
    -------
    float or numpy.ndarray
        R_m [-].
    """
    od, t, g_l = _scaled_geometry(tube, gamma_od, gamma_t, gamma_l)
    return _out(_tube_area(od, t) * g_l / tube.cross_section_area)


def equal_mass_thickness_factor(
    tube: LegTube, gamma_od: ArrayLike, gamma_l: ArrayLike = 1.0
) -> float | np.ndarray:
    """Wall-thickness factor gamma_t that keeps the tube mass unchanged (R_m = 1).

    With area proportional to T (OD - T), R_m = 1 becomes the quadratic
    gamma_l T gamma_t^2 - gamma_l gamma_od OD gamma_t + (OD - T) = 0. Its two
    roots give walls summing to the new outer diameter, so only the smaller
    root is a real tube; it is evaluated in a cancellation-free form.

    Parameters
    ----------
    tube : LegTube
        Reference tube.
    gamma_od, gamma_l : array_like
        Positive scale factors [-] on outer diameter and length.

    Returns
    -------
    float or numpy.ndarray
        gamma_t [-] (always positive when it exists).

    Raises
    ------
    ValueError
        If even a solid rod of the new diameter and length is lighter than the
        reference tube, so no wall thickness below the outer radius gives equal mass.
    """
    g_od = _check("gamma_od", gamma_od, "-")
    g_l = _check("gamma_l", gamma_l, "-")
    od, t = tube.outer_diameter, tube.wall_thickness
    a = g_l * t
    b = g_l * g_od * od
    c = od - t
    disc = b**2 - 4.0 * a * c
    g_t = 2.0 * c / (b + np.sqrt(np.where(disc > 0.0, disc, 0.0)))
    bad = (disc <= 0.0) | (g_t * t >= 0.5 * g_od * od)
    if np.any(bad):
        g_od_b, g_l_b = np.broadcast_arrays(g_od, g_l)
        sel = (lambda x: x[bad]) if np.ndim(bad) else (lambda x: x)
        raise ValueError(
            f"no wall thickness below the outer radius keeps the mass equal for "
            f"gamma_od = {_fmt(sel(g_od_b))}, gamma_l = {_fmt(sel(g_l_b))}: a solid rod "
            "of that diameter and length is not heavier than the reference tube; "
            "increase gamma_od or gamma_l"
        )
    return _out(g_t)


def equal_mass_buckling_ratio(
    tube: LegTube, gamma_od: ArrayLike, gamma_l: ArrayLike = 1.0
) -> float | np.ndarray:
    """R_CBF along the equal-mass trade (wall thinned as the diameter grows).

    Parameters
    ----------
    tube : LegTube
        Reference tube.
    gamma_od, gamma_l : array_like
        Positive scale factors [-] on outer diameter and length.

    Returns
    -------
    float or numpy.ndarray
        R_CBF [-] at R_m = 1.
    """
    g_t = equal_mass_thickness_factor(tube, gamma_od, gamma_l)
    return buckling_ratio(tube, gamma_od, g_t, gamma_l)


# ---------------------------------------------------------------------------
# survival of a drop
# ---------------------------------------------------------------------------
def buckling_safety_factor(
    tube: LegTube,
    m_leg: ArrayLike,
    drop_height: ArrayLike,
    terminal_velocity: ArrayLike,
    foot_compression: ArrayLike,
    g: float = STANDARD_GRAVITY,
) -> float | np.ndarray:
    """Ratio of the tube's critical buckling load to the peak touchdown force [-].

    Values above one mean the leg survives the drop by the Euler criterion;
    a zero drop height gives ``inf``.

    Parameters
    ----------
    tube : LegTube
        Leg tube.
    m_leg : array_like
        Leg mass [kg].
    drop_height : array_like
        Fall height [m], >= 0 (array in, array out).
    terminal_velocity : array_like
        Terminal speed of the whole robot [m/s].
    foot_compression : array_like
        Peak foot compression [m].
    g : float
        Gravitational acceleration [m/s^2].
    """
    v = touchdown_speed(drop_height, terminal_velocity, g)
    force = np.asarray(peak_leg_force(m_leg, v, foot_compression))
    with np.errstate(divide="ignore"):
        sf = np.divide(tube.critical_buckling_load, force)
    return _out(sf)
