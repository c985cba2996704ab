"""scale_robot: identity at the robot's own point, the stated rule, and what it does to the physics."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mhrtrajopt.studies.scaling import SCALING_RULE, length_scale, scale_robot
from mhrtrajopt.model import R1, R2, hopper_model
from mhrtrajopt.model.parameters import PARAMETER_NAMES
from mhrtrajopt.sim import NoThrust, SimulationOptions, simulate

MODEL = hopper_model()


@pytest.mark.parametrize("robot", [R1, R2], ids=["R1", "R2"])
def test_scaling_to_its_own_mass_and_fraction_returns_the_robot(robot):
    same = scale_robot(robot, robot.m_total, robot.body_fraction)
    # m_total * body_fraction rounds in the last bit; everything else is exact
    for name in PARAMETER_NAMES:
        assert getattr(same, name) == pytest.approx(getattr(robot, name), rel=1e-12, abs=0.0), name
    assert same.to_dict().keys() == robot.to_dict().keys()


def test_the_stated_rule_field_by_field():
    m, f = 2.0, 0.6
    s = (m / R1.m_total) ** (1 / 3)
    r = scale_robot(R1, m, f)
    assert length_scale(R1, m) == pytest.approx(s, rel=1e-15)
    assert r.m_total == pytest.approx(m, rel=1e-15) and r.body_fraction == pytest.approx(f, rel=1e-15)
    for name in ("L1", "L2", "L3", "d_motor"):
        assert getattr(r, name) == pytest.approx(getattr(R1, name) * s, rel=1e-14)
    assert r.I_body == pytest.approx(R1.I_body * (r.m_body / R1.m_body) * s**2, rel=1e-14)
    assert r.I_leg == pytest.approx(R1.I_leg * (r.m_leg / R1.m_leg) * s**2, rel=1e-14)
    # the paper's drag rule: k_drag with m_T^(2/3)
    assert r.k_drag == pytest.approx(R1.k_drag * (m / R1.m_total) ** (2 / 3), rel=1e-14)
    # stance frequency and damping ratio of the body on the bands are kept
    assert math.sqrt(r.k_spring / r.m_body) == pytest.approx(math.sqrt(R1.k_spring / R1.m_body), rel=1e-14)
    zeta = lambda rb: rb.b_stance / (2 * math.sqrt(rb.k_spring * rb.m_body))  # noqa: E731
    assert zeta(r) == pytest.approx(zeta(R1), rel=1e-14)
    assert r.r_prestretch == R1.r_prestretch
    assert r.alpha_max == pytest.approx(R1.alpha_max, rel=1e-14)
    assert r.rotor_area == pytest.approx(R1.rotor_area * s**2, rel=1e-14)
    assert (r.tau_motor, r.mu_friction, r.g) == (R1.tau_motor, R1.mu_friction, R1.g)
    assert r.r_max == pytest.approx(min(R1.r_max * s, R1.r_max * (R1.L2 / f + R1.L1 - R1.L3)
                                        / (R1.L2 / R1.body_fraction + R1.L1 - R1.L3)), rel=1e-14)
    assert set(SCALING_RULE)  # the rule is written out for result files


@pytest.mark.parametrize("m", [0.05, 5.0])
@pytest.mark.parametrize("f", [0.40, 0.95])
def test_every_corner_of_the_paper_map_is_a_valid_robot(m, f):
    r = scale_robot(R1, m, f)  # construction validates the geometry
    assert r.foot_distance(r.r_max) > 0
    assert r.r_max <= R1.r_max * length_scale(R1, m) + 1e-15


def test_touchdown_and_liftoff_losses_follow_the_mass_ratio():
    """The model's impact maps give the leg's share m_L / m_T of the energy for the scaled robot."""
    for m, f in ((0.1, 0.5), (3.0, 0.9)):
        r = scale_robot(R1, m, f)
        p = r.to_vector()
        q = [0.0, r.l_f0, 0.0, 0.0]
        qd = [0.0, -3.0, 0.0, 0.0]
        _, _, loss = MODEL.touchdown(q, qd, p)
        assert float(loss) == pytest.approx((1 - f) * 0.5 * m * 9.0, rel=1e-12)


def test_without_drag_the_passive_hop_is_the_same_at_any_mass():
    """Dynamic similarity: at the same body fraction only drag (and rotation) can tell the sizes apart.

    Independent check of the stance rule: same stance frequency, damping ratio
    and preload per body weight give the same band motion, so a vertical
    passive hop keeps exactly the same height ratio.
    """
    base = R1.replace(k_drag=0.0)
    opts = SimulationOptions(store_time_series=False)
    ratio = simulate(base, NoThrust(), 1.0, 1, options=opts).hops[0].delta_rd
    for m in (0.05, 5.0):
        small = scale_robot(base, m, R1.body_fraction)
        assert simulate(small, NoThrust(), 1.0, 1, options=opts).hops[0].delta_rd == pytest.approx(ratio, rel=1e-8)
    # with drag (k_drag with m_T^(2/3)) a small robot loses more of its height than a large one
    small, large = scale_robot(R1, 0.05, R1.body_fraction), scale_robot(R1, 5.0, R1.body_fraction)
    d_small, d_large = (simulate(x, NoThrust(), 1.0, 1, options=opts).hops[0].delta_rd for x in (small, large))
    assert d_small < ratio and d_large < ratio and d_small < d_large


@pytest.mark.parametrize("m, f, message", [
    (0.0, 0.5, "m_total = 0.0 kg is not allowed"),
    (float("inf"), 0.5, "m_total = inf kg is not allowed"),
    (1.0, 1.0, "body_fraction = 1.0 is not allowed: it must lie in \\(0, 1\\)"),
    (1.0, 0.0, "body_fraction = 0.0 is not allowed"),
    (True, 0.5, "m_total = True kg is not allowed"),
])
def test_bad_arguments_name_the_field(m, f, message):
    with pytest.raises(ValueError, match=message):
        scale_robot(R1, m, f)


def test_no_room_for_a_stroke_is_an_error():
    bad = R1.replace(L1=0.0, L3=0.65, L2=0.6, r_max=0.05)  # body CM far below the leg top
    with pytest.raises(ValueError, match="choose a smaller body_fraction"):
        scale_robot(bad, 1.0, 0.99)
    assert np.isfinite(scale_robot(bad, 1.0, 0.5).r_max)
