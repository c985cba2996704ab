"""Issue 16's "what must hold", on a representative subset (the full matrix: benchmarks/validate_control.py).

One seed per robot and feed-forward, 12 disturbed hops with sensor noise instead of 50 (R1 with its on-board
orientation sensor, R2 with the motion capture's, as in the paper), and the 1 -> 2 -> 1 m command sequence for
R1 (6 hops per command). The pass criteria are the default spec's, unchanged: mean apex within 3 % of the
command, no apex below 90 %, >= 95 % of touchdowns within 2 deg, drift <= 0.25 m, energy per hop within 10 % of
the undisturbed hop, and every command change settled (inside 5 %) within 4 hops.
"""

import warnings

import pytest

from mhrtrajopt.control import (
    CascadeGains,
    FeedForwardKind,
    command_schedule,
    default_spec,
    judge_commands,
    judge_run,
    run_closed_loops,
    steady_alpha_p,
    tune_cascade,
)
from mhrtrajopt.control.pipeline import _design_feedforward, _knob, optimal_schedules
from mhrtrajopt.model import R1, R2
from mhrtrajopt.ocp import HopProblem, solve

pytestmark = pytest.mark.slow

HOPS = 12
PER_COMMAND = 6


def _spec(name):
    spec = default_spec().with_verification(seed=3)
    if name == "R2":
        spec = spec.replace(sensors=spec.sensors.replace(orientation_source="mocap"))
    return spec


@pytest.fixture(scope="module")
def flown():
    """Designs (tuning, apex loops, placement, hop maps) and the runs."""
    jobs, designs = [], {}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for name, robot in (("R1", R1), ("R2", R2)):
            spec = _spec(name)
            heights = (1.0, 2.0) if name == "R1" else (1.0,)
            alpha = steady_alpha_p(robot, 1.0)
            cascade = tune_cascade(robot, spec, alpha * robot.weight)
            gains = CascadeGains(cascade.attitude.gains, cascade.position.gains)
            schedules = optimal_schedules(solve(HopProblem(kind="periodic", robot=robot, height=1.0)), heights)
            for kind in FeedForwardKind:
                ff = _design_feedforward(robot, gains, spec, kind, _knob(kind, robot, spec, schedules), heights,
                                         alpha, 2)
                designs[name, kind] = (spec, ff)
                jobs.append((robot, ff.gains, spec, f"{name} {kind.value}", {"hops": HOPS, "apex_loop": ff.apex_loop}))
                if name == "R1":
                    jobs.append((robot, ff.gains, spec, f"{name} {kind.value} commands",
                                 {"hops": 3 * PER_COMMAND, "apex_loop": ff.apex_loop,
                                  "commands": command_schedule((1.0, 2.0, 1.0), PER_COMMAND)}))
    runs = {r.label: r for r in run_closed_loops(jobs, workers=2)}
    return designs, runs


@pytest.mark.parametrize("name", ["R1", "R2"])
@pytest.mark.parametrize("kind", list(FeedForwardKind))
def test_disturbed_hops_meet_the_mission(flown, name, kind):
    designs, runs = flown
    spec, ff = designs[name, kind]
    run = runs[f"{name} {kind.value}"]
    result = judge_run(run, spec, ff.apex_loop.point(1.0).electrical_energy)
    assert result.ok, result.failed()
    assert ff.hop_map.hops_to_settle <= spec.regulation.hops_to_settle_max, ff.hop_map.spectral_radius


@pytest.mark.parametrize("kind", list(FeedForwardKind))
def test_a_command_sequence_settles_within_four_hops_of_each_change(flown, kind):
    designs, runs = flown
    spec, _ = designs["R1", kind]
    run = runs[f"R1 {kind.value} commands"]
    result = judge_commands(run, spec)
    assert result.ok, (result.failed(), result.details["changes"])
    assert [c["to_m"] for c in result.details["changes"]] == [2.0, 1.0]
    # no apex passes its new command by more than 5 % of the step, and the stance stays far from its limits
    assert result.details["overshoot_max_pct"] <= 100 * spec.verification.settle_band
    assert result.details["stroke_max_m"] < 0.5 * R1.r_max and result.details["mu_required_max"] < R1.mu_friction
