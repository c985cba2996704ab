"""The robot model: parameters, the hybrid dynamics and impact maps, energy terms."""

from mhrtrajopt.model.hopper import FLIGHT_STATE, STANCE_STATE, HopperModel, hopper_model
from mhrtrajopt.model.parameters import (
    PARAMETER_NAMES,
    PRESETS,
    R1,
    R2,
    Robot,
    load_robot,
    resolve_robot,
    save_robot,
)

__all__ = [
    "Robot", "R1", "R2", "PRESETS", "PARAMETER_NAMES", "load_robot", "save_robot", "resolve_robot",
    "HopperModel", "hopper_model", "FLIGHT_STATE", "STANCE_STATE",
]
