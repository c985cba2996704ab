"""``design_controller`` with an optimal schedule: what it accepts, and the height the schedule was planned at."""

import dataclasses

import pytest

from mhrtrajopt.control import CascadeGains, PDGains, default_spec, design_controller, run_closed_loop
from mhrtrajopt.model import R1, R2
from mhrtrajopt.ocp import HopProblem, solve
from mhrtrajopt.ocp.feedforward import OptimalFeedForward


@pytest.fixture(scope="module")
def optimum_r1():
    return solve(HopProblem(kind="periodic", robot=R1, height=1.0, name="r1_1m"))


def test_design_controller_rejects_what_is_not_a_periodic_optimum_of_the_robot(optimum_r1):
    spec = default_spec()
    with pytest.raises(TypeError, match="optimal = HopProblem is not allowed: pass a solved hop"):
        design_controller(R1, spec, optimal=optimum_r1.problem)
    with pytest.raises(ValueError, match="problem 'r1_1m' was solved for another robot \\(fields \\[.*'m_body'"):
        design_controller(R2, spec, optimal=optimum_r1)
    transition = solve(HopProblem(kind="transition", robot=R1, h_start=1.0, h_end=1.2, name="up"))
    with pytest.raises(ValueError, match="problem 'up' has kind = 'transition'; only kind = 'periodic'"):
        design_controller(R1, spec, optimal=transition)


def test_a_schedule_is_flown_from_the_height_it_was_planned_at(optimum_r1):
    ff = OptimalFeedForward(optimum_r1)
    assert ff.height == 1.0
    spec = default_spec()
    two = spec.replace(verification=dataclasses.replace(spec.verification, drop_height=2.0))
    gains = CascadeGains(PDGains(4.29, 0.64), PDGains(0.26, 0.32))
    with pytest.raises(ValueError, match="drop_height = 2 m does not match the feed-forward, which is planned from "
                                         "a 1 m apex"):
        run_closed_loop(R1, gains, two, feedforward=ff, hops=1)
