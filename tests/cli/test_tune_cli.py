"""``mhrtrajopt tune``: writes gains, margins, plots and closed-loop statistics; clear errors."""

import json
from pathlib import Path

import pytest

from mhrtrajopt.cli import COMMANDS, main

REPO = Path(__file__).resolve().parents[2]


@pytest.mark.slow
def test_tune_writes_the_design(tmp_path, capsys):
    spec = tmp_path / "spec.toml"
    spec.write_text('[verification]\nhops = 2\npoor_gain_scale = 0.5\nfeedforwards = ["C1"]\ncommands_m = [1.0]\n')
    out = tmp_path / "out"
    code = main(["tune", "--robot", "R1", "--spec", str(spec), "--out", str(out), "--workers", "1", "--no-optimal",
                 "--no-robustness", "--no-progress"])
    text = capsys.readouterr().out
    assert code == 0, text
    assert "status: ok" in text and "attitude" in text and "hop map of the real loop" in text
    assert "shaping flown: linear" in text and "square-root shaping with any PD gains: impossible" in text
    for name in ("control_design.json", "gains.json", "bode.png", "step.png", "closed_loop.png"):
        assert (out / name).exists(), name
    data = json.loads((out / "control_design.json").read_text())
    assert data["status"] == "ok" and data["robot"]["m_body"] == 0.588 and "version" in data
    assert data["spec"]["verification"]["hops"] == 2 and data["robustness"] is None
    att = data["loops"]["attitude"]
    assert att["discrete"]["meets_spec"] and att["discrete"]["metrics"]["phase_margin_deg"] >= 35.0
    assert att["matrices"]["loop"]["dt"] == 1e-3 and att["indicators"]["sensitivity_peak"] > 1.0
    assert [r["label"] for r in data["closed_loop"]] == ["C1", "C1_poor"]
    assert data["missions"]["C1"]["ok"] and data["runtimes_s"]["closed_loop"] > 0
    gains = json.loads((out / "gains.json").read_text())
    assert gains["gains"]["attitude"]["kp_n_per_rad"] > 0 and "spec" in gains
    assert gains["gains_by_feedforward"]["C1"]["placement"]["kx_rad_per_m"] == \
        data["feedforwards"]["C1"]["placement"]["gains"]["kx_rad_per_m"]


@pytest.fixture
def no_solve(monkeypatch):
    """Fail the test if the optimal problem is solved (the checks must come first)."""
    import mhrtrajopt.ocp

    def refuse(*args, **kwargs):
        raise AssertionError("the optimal problem was solved before the checks that need no solve")

    monkeypatch.setattr(mhrtrajopt.ocp, "solve", refuse)


def test_a_robot_that_cannot_hop_the_spec_is_refused_before_the_optimal_solve(tmp_path, capsys, no_solve):
    """Issue 11, defect 7: with thrust_max_per_motor = 0.5 N the optimal schedule cannot be solved; tune used to
    solve it first (about 25 s, then a traceback or the solver's message). Now the C1 check, which needs no
    solve, refuses it: a message and exit 1, nothing written."""
    robot = tmp_path / "weak.toml"
    text = (REPO / "problems" / "robots" / "r1.toml").read_text().replace("thrust_max_per_motor = 2.5",
                                                                         "thrust_max_per_motor = 0.5")
    robot.write_text(text)
    out = tmp_path / "o"
    assert main(["tune", "--robot", str(robot), "--out", str(out)]) == 1
    err = capsys.readouterr().err
    assert "mhrtrajopt tune: error: no rebound thrust up to 29.25 % of the weight keeps a 1 m hop" in err
    assert "Traceback" not in err and not out.exists()


def test_an_infeasible_optimal_problem_is_refused_before_it_is_solved(tmp_path, capsys, no_solve):
    lines = (REPO / "problems" / "r1_periodic_1m.toml").read_text().splitlines()
    problem = tmp_path / "p.toml"
    at = next(i for i, line in enumerate(lines) if line.startswith("thrust_rate_penalty"))
    problem.write_text("\n".join(lines[:at + 1] + ["alpha_max_pct = 30.0"] + lines[at + 1:]) + "\n")
    assert main(["tune", "--optimal", str(problem), "--out", str(tmp_path / "o")]) == 1
    err = capsys.readouterr().err
    assert "above the largest height reachable with alpha_max = 30 %" in err and "Traceback" not in err
    two = REPO / "problems" / "r1_periodic_2m.toml"
    assert main(["tune", "--optimal", str(two), "--out", str(tmp_path / "o")]) == 2
    assert "the problem's height = 2 m differs from the spec's verification.drop_height_m = 1 m" in \
        capsys.readouterr().err


def test_tune_is_registered_and_reports_bad_input(tmp_path, capsys):
    assert "tune" in COMMANDS
    bad = tmp_path / "bad.toml"
    bad.write_text("[attitude]\nphase_margin_deg = 120.0\n")
    assert main(["tune", "--spec", str(bad), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "mhrtrajopt tune: error:" in err and "phase_margin = 120 deg is not allowed" in err
    assert main(["tune", "--spec", str(tmp_path / "nope.toml")]) == 2
    assert "does not exist" in capsys.readouterr().err


def test_an_impossible_spec_exits_with_the_reason(tmp_path, capsys):
    spec = tmp_path / "fast.toml"
    spec.write_text("[attitude]\ncrossover_min_rad_s = 700.0\ncrossover_max_rad_s = 900.0\n")
    assert main(["tune", "--spec", str(spec), "--out", str(tmp_path / "o")]) == 2
    assert "Nyquist rate" in capsys.readouterr().err


def test_optimal_must_be_a_periodic_problem(capsys):
    climb = REPO / "problems" / "r1_climb_1m_to_3m.toml"
    assert main(["tune", "--optimal", str(climb), "--out", "unused"]) == 2
    err = capsys.readouterr().err
    assert "--optimal" in err and "kind = 'chain'" in err and "only kind = 'periodic'" in err
