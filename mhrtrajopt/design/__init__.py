"""Closed-form design formulas for the MultiMo-MHR hopping robot (NumPy only).

:mod:`mhrtrajopt.design.leg`
    Leg tube buckling, scaling ratios and drop survival (also re-exports the
    touchdown functions below).
:mod:`mhrtrajopt.design.impact`
    Touchdown deceleration/force and drag-limited touchdown speed.
:mod:`mhrtrajopt.design.storage`
    Pre-stretched band spring energy/force and storage-medium specific energy.
"""

from .leg import (
    CFRP_DENSITY,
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
from .storage import (
    ELASTOMER_BAND,
    STEEL_HELICAL_SPRING,
    StorageMaterial,
    band_energy,
    band_force,
    band_mass_for,
    robot_specific_energy,
    specific_energy_ratio,
    steel_spring_mass_for,
    storage_mass_for,
    stroke_for_energy,
)

from . import leg as _leg, storage as _storage

__all__ = [*_leg.__all__, *_storage.__all__]
