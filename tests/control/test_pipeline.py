"""design_controller end to end on a reduced spec: status, checks, files, and the worst cases reproduced."""

import json

import numpy as np
import pytest

from mhrtrajopt.control import judge_run, run_closed_loop

pytestmark = pytest.mark.slow  # the design run of the session fixture


def test_the_status_is_the_conjunction_of_the_reported_checks(small_report):
    report, out = small_report
    checks = report.checks()
    assert set(checks) == {"loop_spec", "discrete_stable", "flown_spec", "hop_maps", "mission", "commands"}
    assert (report.status == "ok") == all(checks.values())
    data = json.loads((out / "control_design.json").read_text())
    assert data["status"] == report.status and data["checks"] == checks
    assert data["shaping_flown"] == "linear" and data["flown"]["shaping_flown"] == "linear"
    assert data["sqrt_feasibility"]["feasible"] is False
    c1 = report.feedforward("C1")
    assert c1.hop_map.states == ("x", "vx", "theta", "omega", "y", "bias", "prediction")
    assert c1.hop_map.spectral_radius < 1.0 and c1.hop_map.hops_to_settle <= 12
    assert "robustness" not in checks and data["robustness_required"] is False  # reported, not required
    assert [r.label for r in report.runs][:2] == ["C1", "C1_poor"]
    for name in ("control_design.json", "gains.json", "bode.png", "step.png", "closed_loop.png"):
        assert (out / name).stat().st_size > 0
    assert "note: command sequence not run" not in report.summary()  # a single command: no sequence asked for


def test_every_reported_robustness_worst_case_is_reproduced_by_a_closed_loop_simulation(small_report):
    """Each worst robustness statistic names a run; re-simulating that run (its plant, the hover-calibrated apex
    loop, the same seed and hops) gives the same hops."""
    report, _ = small_report
    worst = report.robust_worst()
    assert {"touchdown", "drift", "apex_mean", "apex_min"} <= set(worst)
    c1 = report.feedforward("C1")
    cases = {c.case.name: c.case for c in (report.robustness.worst, *report.robustness.single)}
    for criterion, row in worst.items():
        label = row["run"]
        case = cases[label.split("@", 1)[1]]
        ran = report.run(label)
        spec = report.spec.replace(sensors=case.sensors)
        again = run_closed_loop(case.robot, c1.gains, spec, apex_loop=c1.apex_loop.calibrated(case.robot.weight),
                                hops=ran.hops_requested, seed=ran.inputs["seed"], label=label)
        np.testing.assert_array_equal(again.apex_heights, ran.apex_heights)
        np.testing.assert_array_equal(again.touchdown_angles, ran.touchdown_angles)
        value = next(c.value for c in judge_run(again, report.spec).criteria if c.name == criterion)
        assert value == pytest.approx(row["value"], rel=1e-12)
