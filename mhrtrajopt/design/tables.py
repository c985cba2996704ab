"""The tables of a design analysis as frozen records: leg tube, scaling rows, touchdown loads, energy storage.

:func:`~mhrtrajopt.design.sizing.design_analysis` fills them; every field is
SI (or a multiple of ``g``, or a ratio) with its unit in the docstring. Each
record's ``to_dict()`` gives the dictionary ``design.json`` holds: the same
keys as before these records existed, with the unit in the key
(``critical_buckling_load_N``, ``touchdown_speed_m_s``), arrays as lists and
non-finite numbers as None (JSON-safe).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from mhrtrajopt.display import compact_repr
from mhrtrajopt.io import to_jsonable

__all__ = ["LegNumbers", "ScalingRow", "LoadCurve", "TouchdownPoint", "LoadNumbers", "StorageCurve",
           "StorageNumbers"]


def _key(name: str) -> Any:
    """A field stored under ``name`` in the files (the name with its unit suffix)."""
    return field(metadata={"key": name})


def _keyed(obj: Any) -> dict[str, Any]:
    """The fields of a record under their file keys, nested records as dictionaries, JSON-safe."""
    out: dict[str, Any] = {}
    for f in dataclasses.fields(obj):
        value = getattr(obj, f.name)
        if isinstance(value, tuple) and value and all(hasattr(v, "to_dict") for v in value):
            value = [v.to_dict() for v in value]
        elif hasattr(value, "to_dict"):
            value = value.to_dict()
        out[f.metadata.get("key", f.name)] = value
    return to_jsonable(out)


@dataclass(frozen=True)
class LegNumbers:
    """The leg tube of the robot: Euler buckling load, section, mass.

    Attributes
    ----------
    critical_buckling_load : float
        Euler buckling load of the tube ``P_cr`` [N].
    area_moment : float
        Second moment of area of the section [m^4].
    cross_section_area : float
        Area of the section [m^2].
    tube_mass : float
        Mass of the tube [kg].
    tube_mass_fraction : float
        Tube mass over the robot's total mass [-].
    leg_mass : float
        The robot's leg mass ``m_L`` [kg].
    youngs_modulus : float
        Young's modulus of the tube [Pa].
    outer_diameter : float
        Outer diameter [m].
    wall_thickness : float
        Wall thickness [m].
    length : float
        Tube length [m].
    length_factor : float
        Effective-length factor ``K`` of the end conditions [-].
    density : float
        Tube material density [kg/m^3].
    """

    critical_buckling_load: float = _key("critical_buckling_load_N")
    area_moment: float = _key("area_moment_m4")
    cross_section_area: float = _key("cross_section_area_m2")
    tube_mass: float = _key("tube_mass_kg")
    tube_mass_fraction: float = _key("tube_mass_fraction")
    leg_mass: float = _key("leg_mass_kg")
    youngs_modulus: float = _key("youngs_modulus_Pa")
    outer_diameter: float = _key("outer_diameter_m")
    wall_thickness: float = _key("wall_thickness_m")
    length: float = _key("length_m")
    length_factor: float = _key("length_factor")
    density: float = _key("density_kg_m3")

    __repr__ = compact_repr

    def to_dict(self) -> dict[str, Any]:
        """The numbers under the keys of ``design.json`` (``critical_buckling_load_N``, ...).

        Returns
        -------
        dict of str to Any
        """
        return _keyed(self)


@dataclass(frozen=True)
class ScalingRow:
    """One scaled tube of the scaling table (a row of ``design_scaling.csv``).

    Attributes
    ----------
    kind : str
        What is scaled: ``"diameter"``, ``"thickness"``, ``"length"`` or ``"equal_mass"`` (diameter, wall
        thinned to keep the mass).
    gamma_od : float
        Outer-diameter scale factor [-].
    gamma_t : float
        Wall-thickness scale factor [-].
    gamma_l : float
        Length scale factor [-].
    R_CBF : float
        Buckling load over the reference tube's [-].
    R_m : float
        Tube mass over the reference tube's [-].
    P_cr : float
        Euler buckling load of the scaled tube [N].
    tube_mass : float
        Mass of the scaled tube [kg].
    P_cr_per_mass : float
        ``R_CBF / R_m``: buckling load per mass against the reference's [-].
    """

    kind: str
    gamma_od: float
    gamma_t: float
    gamma_l: float
    R_CBF: float
    R_m: float
    P_cr: float = _key("P_cr_N")
    tube_mass: float = _key("tube_mass_kg")
    P_cr_per_mass: float = _key("P_cr_per_mass")

    __repr__ = compact_repr

    def to_dict(self) -> dict[str, Any]:
        """The row under the keys of ``design.json`` (``P_cr_N``, ``tube_mass_kg``, ...).

        Returns
        -------
        dict of str to Any
        """
        return _keyed(self)


@dataclass(frozen=True, eq=False)
class LoadCurve:
    """Touchdown loads over drop height (arrays of the same length, one point per drop height).

    Attributes
    ----------
    drop_height : numpy.ndarray
        Drop height (apex foot clearance) [m].
    touchdown_speed : numpy.ndarray
        Touchdown speed with the robot's drag [m/s].
    leg_deceleration_g : numpy.ndarray
        Peak leg deceleration [g].
    leg_force : numpy.ndarray
        Peak axial leg force [N].
    safety_factor : numpy.ndarray
        Buckling load over the leg force [-] (inf at zero drop height).
    """

    drop_height: np.ndarray = _key("drop_height_m")
    touchdown_speed: np.ndarray = _key("touchdown_speed_m_s")
    leg_deceleration_g: np.ndarray = _key("leg_deceleration_g")
    leg_force: np.ndarray = _key("leg_force_N")
    safety_factor: np.ndarray = _key("safety_factor")

    __repr__ = compact_repr

    def to_dict(self) -> dict[str, Any]:
        """The curves as lists under the keys of ``design.json`` (inf as None).

        Returns
        -------
        dict of str to Any
        """
        return _keyed(self)


@dataclass(frozen=True)
class TouchdownPoint:
    """The touchdown speed after a drop from one hop height (formula with the robot's drag).

    Attributes
    ----------
    hop_height : float
        Drop height [m].
    touchdown_speed : float
        Touchdown speed [m/s].
    """

    hop_height: float = _key("hop_height_m")
    touchdown_speed: float = _key("touchdown_speed_m_s")

    __repr__ = compact_repr

    def to_dict(self) -> dict[str, Any]:
        """``{"hop_height_m", "touchdown_speed_m_s"}``.

        Returns
        -------
        dict of str to Any
        """
        return _keyed(self)


@dataclass(frozen=True)
class LoadNumbers:
    """Touchdown loads on the leg: at the reference speed, at terminal velocity, and over drop height.

    The ``terminal_*`` fields are None for a robot without drag (no terminal velocity).

    Attributes
    ----------
    terminal_velocity : float or None
        Terminal velocity of the falling robot [m/s] (None without drag).
    critical_buckling_load : float
        Euler buckling load of the leg tube [N].
    reference_speed : float
        Touchdown speed of the load example [m/s].
    reference_deceleration_g : float
        Peak leg deceleration at the reference speed [g].
    reference_leg_force : float
        Peak axial leg force at the reference speed [N].
    reference_safety_factor : float
        Buckling load over that force [-].
    reference_speed_drop_height : float or None
        Drop height that reaches the reference speed [m] (None when drag keeps the robot below it).
    terminal_deceleration_g : float or None
        Peak leg deceleration at terminal velocity [g].
    terminal_leg_force : float or None
        Peak axial leg force at terminal velocity [N].
    terminal_safety_factor : float or None
        Buckling load over that force [-].
    survives_terminal_velocity : bool or None
        True when the leg does not buckle at terminal velocity.
    buckling_drop_height : float or None
        Drop height at which the leg force reaches the buckling load [m] (None when no finite drop does).
    curve : LoadCurve
        The loads over drop height, up to 99.9 % of terminal velocity.
    at_hop_heights : tuple of TouchdownPoint
        The touchdown speed after a drop from each hop height of the stroke table.
    """

    terminal_velocity: float | None = _key("terminal_velocity_m_s")
    critical_buckling_load: float = _key("critical_buckling_load_N")
    reference_speed: float = _key("reference_speed_m_s")
    reference_deceleration_g: float = _key("reference_deceleration_g")
    reference_leg_force: float = _key("reference_leg_force_N")
    reference_safety_factor: float = _key("reference_safety_factor")
    reference_speed_drop_height: float | None = _key("reference_speed_drop_height_m")
    terminal_deceleration_g: float | None = _key("terminal_deceleration_g")
    terminal_leg_force: float | None = _key("terminal_leg_force_N")
    terminal_safety_factor: float | None = _key("terminal_safety_factor")
    survives_terminal_velocity: bool | None = _key("survives_terminal_velocity")
    buckling_drop_height: float | None = _key("buckling_drop_height_m")
    curve: LoadCurve = _key("curve")
    at_hop_heights: tuple[TouchdownPoint, ...] = _key("at_hop_heights")

    __repr__ = compact_repr

    def to_dict(self) -> dict[str, Any]:
        """The loads under the keys of ``design.json`` (``terminal_velocity_m_s``, ..., ``curve``).

        Returns
        -------
        dict of str to Any
        """
        return _keyed(self)


@dataclass(frozen=True, eq=False)
class StorageCurve:
    """Band energy, force and strain over stroke (arrays of the same length).

    Attributes
    ----------
    stroke : numpy.ndarray
        Stroke ``r`` from 0 to ``r_max`` [m].
    energy : numpy.ndarray
        Band energy beyond the pre-stretch [J].
    force : numpy.ndarray
        Band force ``K_s (r_sp + r)`` [N].
    strain : numpy.ndarray
        Band strain ``(r_sp + r) / L0`` [-].
    """

    stroke: np.ndarray = _key("stroke_m")
    energy: np.ndarray = _key("energy_J")
    force: np.ndarray = _key("force_N")
    strain: np.ndarray = _key("strain")

    __repr__ = compact_repr

    def to_dict(self) -> dict[str, Any]:
        """The curves as lists under the keys of ``design.json``.

        Returns
        -------
        dict of str to Any
        """
        return _keyed(self)


@dataclass(frozen=True)
class StorageNumbers:
    """Energy storage in the leg: band against steel, stored energy at the reference hop and at ``r_max``.

    Attributes
    ----------
    band_material : str
        Name of the band material.
    band_specific_energy : float
        Specific energy of the band material [J/kg].
    band_max_stress : float
        Its largest stress [Pa].
    band_max_strain : float
        Its largest strain [-].
    band_design_strain : float or None
        Its design strain [-].
    band_source : str
        Where its numbers come from.
    steel_material : str
        Name of the steel spring it is compared with.
    steel_specific_energy : float
        Specific energy of that spring [J/kg].
    steel_source : str
        Where its numbers come from.
    band_over_steel : float
        Band specific energy over the steel spring's [-].
    reference_hop_height : float
        Hop height the stored energy is quoted at [m].
    reference_stroke : float
        Peak stroke of the passive drop from there (simulator) [m].
    reference_stored_energy : float
        Band energy stored at that stroke [J].
    robot_specific_energy : float
        That energy over the robot's total mass [J/kg].
    band_mass_for_reference : float
        Band mass that stores it at the band's specific energy [kg].
    steel_spring_mass_for_reference : float
        Steel spring mass that stores it [kg].
    energy_at_r_max : float
        Band energy at the stroke limit [J].
    robot_specific_energy_at_r_max : float
        That energy over the robot's total mass [J/kg].
    force_at_r_max : float
        Band force at the stroke limit [N].
    prestretch_force : float
        Band force at zero stroke (the pre-stretch) [N].
    prestretch_strain : float
        Band strain at zero stroke [-].
    reference_strain : float
        Band strain at the reference stroke [-].
    strain_at_r_max : float
        Band strain at the stroke limit [-].
    design_strain_stroke : float or None
        Stroke at which the band reaches its design strain [m] (None without a design strain).
    curve : StorageCurve
        Band energy, force and strain over stroke.
    """

    band_material: str
    band_specific_energy: float = _key("band_specific_energy_J_kg")
    band_max_stress: float = _key("band_max_stress_Pa")
    band_max_strain: float = _key("band_max_strain")
    band_design_strain: float | None = _key("band_design_strain")
    band_source: str = _key("band_source")
    steel_material: str = _key("steel_material")
    steel_specific_energy: float = _key("steel_specific_energy_J_kg")
    steel_source: str = _key("steel_source")
    band_over_steel: float = _key("band_over_steel")
    reference_hop_height: float = _key("reference_hop_height_m")
    reference_stroke: float = _key("reference_stroke_m")
    reference_stored_energy: float = _key("reference_stored_energy_J")
    robot_specific_energy: float = _key("robot_specific_energy_J_kg")
    band_mass_for_reference: float = _key("band_mass_for_reference_kg")
    steel_spring_mass_for_reference: float = _key("steel_spring_mass_for_reference_kg")
    energy_at_r_max: float = _key("energy_at_r_max_J")
    robot_specific_energy_at_r_max: float = _key("robot_specific_energy_at_r_max_J_kg")
    force_at_r_max: float = _key("force_at_r_max_N")
    prestretch_force: float = _key("prestretch_force_N")
    prestretch_strain: float = _key("prestretch_strain")
    reference_strain: float = _key("reference_strain")
    strain_at_r_max: float = _key("strain_at_r_max")
    design_strain_stroke: float | None = _key("design_strain_stroke_m")
    curve: StorageCurve = _key("curve")

    __repr__ = compact_repr

    def to_dict(self) -> dict[str, Any]:
        """The numbers under the keys of ``design.json`` (``band_specific_energy_J_kg``, ..., ``curve``).

        Returns
        -------
        dict of str to Any
        """
        return _keyed(self)
