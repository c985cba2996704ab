"""Named prescribed-thrust strategies (the paper's criteria) and their factory."""

from __future__ import annotations

import enum
import math

from mhrtrajopt.model.parameters import Robot
from mhrtrajopt.sim.policy import ConstantReboundThrust, NoThrust, ThrustPolicy

__all__ = ["Criterion", "make_strategy"]


class Criterion(str, enum.Enum):
    """The paper's rebound-thrust criteria."""

    C0 = "C0"
    C1 = "C1"

    @classmethod
    def parse(cls, value: "str | Criterion") -> "Criterion":
        try:
            return cls(str(value).upper() if isinstance(value, str) else value)
        except ValueError:
            raise ValueError(f"unknown strategy {value!r}; valid strategies: {', '.join(c.value for c in cls)}") from None


def make_strategy(name: "str | Criterion", robot: Robot, *, alpha_p: float = 0.0) -> ThrustPolicy:
    """The policy for criterion ``name`` on ``robot``.

    Parameters
    ----------
    name : {"C0", "C1"}
        Criterion.
    robot : Robot
        Robot (its weight sets the thrust scale, its ``alpha_max`` the limit).
    alpha_p : float
        Prescribed rebound thrust-to-weight [-], in ``[0, robot.alpha_max]``.
    """
    criterion = Criterion.parse(name)
    if criterion is Criterion.C0:
        return NoThrust()
    if not (math.isfinite(alpha_p) and 0.0 <= alpha_p <= robot.alpha_max):
        raise ValueError(
            f"alpha_p = {100 * alpha_p:.4g} % is not allowed: it must lie in [0, {100 * robot.alpha_max:.4g}] % "
            f"(0 to the robot's alpha_max)"
        )
    return ConstantReboundThrust(alpha_p=alpha_p, weight=robot.weight)
