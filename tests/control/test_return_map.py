"""Apex return map: the uncontrolled tilt mode is unstable, the controller makes the hop sequence stable."""

import pytest

from mhrtrajopt.control import CascadeGains, ContinuousCascadePD, ReboundFeedForward, periodic_apex, return_map
from mhrtrajopt.control.spec import Shaping, ShapingSpec
from mhrtrajopt.model import R1
from mhrtrajopt.sim import ConstantReboundThrust


@pytest.mark.slow
def test_return_map_eigenvalues(tuned_r1, alpha_r1):
    open_loop = lambda: ConstantReboundThrust(alpha_r1, R1.weight)  # noqa: E731
    rm = return_map(R1, open_loop, periodic_apex(R1, open_loop, 1.0))
    assert rm.states == ("x", "y", "vx", "theta", "omega")
    # x is translation invariant without position feedback: an eigenvalue 1 (to FD accuracy)
    assert abs(rm.jacobian[0, 0] - 1.0) < 1e-6
    # the tilt mode of the passive leg diverges: the stance acts like an inverted pendulum
    assert rm.spectral_radius_without("x") > 2.0
    # the height alone is a stable map for C1 at a steady thrust (slope below 1)
    assert 0.0 < rm.jacobian[1, 1] < 1.0

    gains = CascadeGains(tuned_r1.attitude.gains, tuned_r1.position.gains)
    ctrl = lambda: ContinuousCascadePD(R1, gains, ShapingSpec(kind=Shaping.LINEAR),  # noqa: E731
                                       ReboundFeedForward(alpha_r1 * R1.weight))
    rc = return_map(R1, ctrl, periodic_apex(R1, ctrl, 1.0))
    assert rc.spectral_radius < 1.0  # every mode, position included, now converges hop to hop
    with pytest.raises(ValueError, match="unknown apex component"):
        return_map(R1, ctrl, rc.apex, states=("z",))
