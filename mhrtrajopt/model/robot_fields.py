"""The parameters of the two-body hopper by name, in the order of the model's parameter vector ``p``.

:class:`RobotFields` declares them (their meaning and units are documented on
:class:`~mhrtrajopt.model.parameters.Robot`, which adds the checks and the
derived quantities); the model (:mod:`mhrtrajopt.model.hopper`) reads the
order from :data:`PARAMETER_NAMES`, so the list exists once.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

__all__ = ["RobotFields", "PARAMETER_NAMES"]


@dataclass(frozen=True)
class RobotFields:
    """The hopper's parameters in the order of ``p`` (SI; see :class:`~mhrtrajopt.model.parameters.Robot`)."""

    m_body: float
    m_leg: float
    I_body: float
    I_leg: float
    k_spring: float
    r_prestretch: float
    b_stance: float
    L1: float
    L2: float
    L3: float
    d_motor: float
    k_drag: float
    mu_friction: float
    r_max: float
    thrust_max_per_motor: float
    tau_motor: float
    rotor_area: float
    rotor_fm: float
    rho_air: float
    g: float


#: Field names of :class:`RobotFields` in the order of the parameter vector ``p``.
PARAMETER_NAMES: tuple[str, ...] = tuple(f.name for f in fields(RobotFields))
