"""``mhrtrajopt tune``: writes gains, margins, plots and closed-loop statistics; clear errors."""

import json
from pathlib import Path

import pytest

from mhrtrajopt.cli import COMMANDS, main


@pytest.mark.slow
def test_tune_writes_the_design(tmp_path, capsys):
    spec = tmp_path / "spec.toml"
    spec.write_text("[verification]\nhops = 3\npoor_gain_scale = 0.5\n")
    out = tmp_path / "out"
    problem = Path(__file__).resolve().parents[2] / "problems" / "r1_periodic_1m.toml"
    code = main(["tune", "--robot", "R1", "--spec", str(spec), "--out", str(out), "--workers", "1",
                 "--optimal", str(problem)])
    text = capsys.readouterr().out
    assert code == 0, text
    assert "status: ok" in text and "attitude" in text and "return map" in text
    for name in ("control_design.json", "gains.json", "bode.png", "step.png", "closed_loop.png"):
        assert (out / name).exists(), name
    data = json.loads((out / "control_design.json").read_text())
    assert data["status"] == "ok" and data["robot"]["m_body"] == 0.588 and "version" in data
    assert data["spec"]["verification"]["hops"] == 3
    att = data["loops"]["attitude"]["discrete"]
    assert att["meets_spec"] and att["metrics"]["phase_margin_deg"] >= 35.0 and att["metrics"]["pole_radius_max"] < 1
    assert [r["label"] for r in data["closed_loop"]] == ["tuned", "poor", "optimal_paper", "optimal_placement"]
    opt = data["optimal_feedforward"]
    assert opt["problem"] == "r1_periodic_1m" and opt["height_m"] == 1.0
    # the optimiser's burst makes the paper's cascade unstable from hop to hop; the placement feedback fixes it
    assert opt["placement"]["open_loop_spectral_radius"] > 1.0 > opt["placement"]["verified_spectral_radius"]
    assert "optimal_placement" in data["closed_loop_inputs_by_label"]
    assert data["closed_loop_inputs"] == data["closed_loop_inputs_by_label"]["tuned"]
    gains = json.loads((out / "gains.json").read_text())
    assert gains["gains"]["attitude"]["kp_n_per_rad"] > 0 and "spec" in gains
    placed = gains["optimal_feedforward"]["gains"]["placement"]
    assert placed == {"kx_rad_per_m": opt["placement"]["gains"]["kx_rad_per_m"],
                      "kv_rad_s_per_m": opt["placement"]["gains"]["kv_rad_s_per_m"]}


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
    climb = Path(__file__).resolve().parents[2] / "problems" / "r1_climb_1m_to_3m.toml"
    assert main(["tune", "--optimal", str(climb), "--out", "unused"]) == 2
    err = capsys.readouterr().err
    assert "--optimal" in err and "kind = 'chain'" in err and "only kind = 'periodic'" in err
