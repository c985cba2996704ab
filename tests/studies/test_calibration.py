"""Calibration against the paper's experiments: data, residual table, a cheap fit, committed results."""

import csv
import dataclasses
import json
import math
from pathlib import Path

import pytest

from mhrtrajopt.studies.calibration import (
    TABLE_COLUMNS,
    CalibrationStatus,
    ExperimentRow,
    ResidualRow,
    calibrate,
    load_experiments,
    model_at_row,
    passive_band,
    residual_table,
)
from mhrtrajopt.studies.calibration_run import table_csv, write_calibration
from mhrtrajopt.model import R1, R2, load_robot
from mhrtrajopt.sim.strategies import Criterion

REPO = Path(__file__).resolve().parents[2]


def test_experiment_table_loads_in_si_fractions():
    rows = load_experiments()
    assert len(rows) == 11  # the paper's table has 11 trial groups
    r2 = load_experiments("R2")
    assert len(r2) == 8 and all(r.robot == "R2" for r in r2)
    first = rows[0]  # "R2-C1, 20 hops, 73 %, 1.04 +- 0.08 m, 1.01 +- 0.03, 63.6 +- 3.5 %, 42.8 +- 2.4 %"
    assert first == ExperimentRow("R2", Criterion.C1, 20, 0.73, 1.04, 0.08, 1.01, 0.03, 0.636, 0.035, 0.428, 0.024)
    with pytest.raises(ValueError, match="robot = 'R3'; valid: R1, R2"):
        load_experiments("R3")


def test_passive_band_reads_the_papers_text():
    # "about 0.50 at a 0.5 m drop down to about 0.35 at 3.5-4 m"
    assert passive_band(0.5) == pytest.approx(0.50)
    assert passive_band(2.0) == pytest.approx(0.425)
    assert passive_band(3.5) == pytest.approx(0.35) and passive_band(4.0) == pytest.approx(0.35)


def test_residual_table_structure_and_z_scores():
    rows = [r for r in load_experiments("R2") if r.criterion in (Criterion.C1, Criterion.C3)][:2]
    table = residual_table(R2, rows, passive_heights=(1.0,))
    assert [r.kind for r in table] == ["experiment", "experiment", "passive_band"]
    for r in table:
        assert isinstance(r, ResidualRow) and tuple(r.to_dict()) == TABLE_COLUMNS
    c1, c3, passive = table
    assert c1.criterion == "C1" and c1.alpha_p_pct == pytest.approx(73.0)
    assert c1.delta_rd_z == pytest.approx((c1.delta_rd_model - 1.01) / 0.03)
    assert c1.alpha_r_z == pytest.approx((c1.alpha_r_model_pct - 63.6) / 3.5)
    # C3: the model's on-time holds the height, so delta_rd = 1 and an on-time is reported
    assert c3.delta_rd_model == 1.0 and c3.on_time_model_s > 0
    assert c3.delta_rd_z == pytest.approx((1.0 - 1.00) / 0.03, abs=1e-12)
    assert passive.twr_cyc_model_pct is None and passive.delta_rd_paper == pytest.approx(0.475)
    assert set(passive.z_scores()) == {"delta_rd"} and set(c1.z_scores()) == {"delta_rd", "alpha_r", "twr_cyc"}
    for r in table:
        zs = [abs(z) for z in r.z_scores().values()]
        assert r.max_abs_z == pytest.approx(max(zs))
        assert r.matched_2sd == (max(zs) <= 2.0)
        worst, z = r.worst()
        assert abs(z) == r.max_abs_z and r.z_scores()[worst] == z
        # JSON-safe as it stands: the strict encoder accepts it
        assert json.loads(json.dumps(r.to_dict(), allow_nan=False)) == r.to_dict()
    with pytest.raises(dataclasses.FrozenInstanceError):
        c1.status = "changed"
    text = table_csv(table)
    parsed = list(csv.DictReader(text.splitlines()))
    assert len(parsed) == 3 and tuple(parsed[0]) == TABLE_COLUMNS
    assert parsed[0]["delta_rd_model"] == repr(c1.delta_rd_model) and parsed[2]["alpha_r_z"] == ""


def test_unreachable_c3_row_is_flagged_not_hidden():
    # a C3 row at 60 % cannot hold 3 m (C1 at 60 % holds only heights below about 0.8 m)
    row = ExperimentRow("R1", Criterion.C3, 10, 0.6, 3.0, 0.1, 1.0, 0.03, 0.5, 0.05, 0.3, 0.03)
    pt = model_at_row(R1, row)
    assert pt.status.startswith("unreachable") and pt.on_time == math.inf and pt.delta_rd < 1.0
    (entry,) = residual_table(R1, [row])
    assert entry.matched_2sd is False and entry.delta_rd_model == pt.delta_rd
    assert entry.status == pt.status and entry.on_time_model_s == math.inf
    # the file form: the infinite on-time is None in JSON (no NaN/inf there), "inf" in the CSV
    d = entry.to_dict()
    assert d["on_time_model_s"] is None and json.dumps(d, allow_nan=False)
    (csv_row,) = csv.DictReader(table_csv([entry]).splitlines())
    assert csv_row["on_time_model_s"] == "inf"


def test_failed_hop_row_has_nan_z_and_a_json_safe_dict():
    # a hop from 30 m hits the stroke limit: the row is failed, its z-scores nan, max |z| inf
    row = ExperimentRow("R1", Criterion.C1, 10, 0.6, 30.0, 0.1, 1.0, 0.03, 0.5, 0.05, 0.3, 0.03)
    (entry,) = residual_table(R1, [row])
    assert entry.status.startswith("hop failed") and math.isnan(entry.delta_rd_z)
    assert entry.max_abs_z == math.inf and not entry.matched_2sd and entry.worst()[0] == "delta_rd"
    d = entry.to_dict()
    assert d["delta_rd_z"] is None and d["max_abs_z"] is None and d["status"] == entry.status
    json.dumps(d, allow_nan=False)


def test_bad_c3_input_is_not_taken_for_an_unreachable_row():
    # alpha_p above alpha_max is bad input: it raises instead of being flagged unreachable
    row = ExperimentRow("R1", Criterion.C3, 10, 1.6, 1.0, 0.1, 1.0, 0.03, 0.5, 0.05, 0.3, 0.03)
    with pytest.raises(ValueError, match=r"alpha_p = 160 % is not allowed"):
        model_at_row(R1, row)


def test_cheap_calibration_lowers_the_cost_and_writes_its_files(tmp_path):
    rows = load_experiments("R1")[:1]
    # converges in 6 evaluations (ftol), about 4 s
    res = calibrate("R1", parameters=("tau_motor", "b_stance"), rows=rows, passive_heights=(0.5, 2.5), max_nfev=40)
    assert res.converged and res.status is CalibrationStatus.CALIBRATED and 1 <= res.lsq_status <= 4
    assert res.cost_final < res.cost_start
    assert res.n_residuals == 3 + 2 and res.dof == 3
    assert set(res.values) == set(res.sigma) == {"tau_motor", "b_stance"}
    assert all(s > 0 and math.isfinite(s) for s in res.sigma.values())
    assert res.fitted.tau_motor == res.values["tau_motor"] and res.fitted.m_body == R1.m_body
    assert [r.kind for r in res.table] == ["experiment", "passive_band", "passive_band"]
    paths = write_calibration(res, tmp_path / "cal", robots_dir=tmp_path / "robots", command="pytest run")
    assert load_robot(paths["robot"]) == res.fitted
    assert "pytest run" in paths["markdown"].read_text()
    data = json.loads(paths["json"].read_text())
    assert data["values"] == res.values and data["fitted"] == res.fitted.to_dict() and "version" in data
    assert data["status"] == "calibrated" and data["converged"] is True
    assert data["table"] == [r.to_dict() for r in res.table]
    assert not list((tmp_path / "cal").glob(".*tmp"))


def test_unconverged_fit_is_not_written_as_calibrated(tmp_path, capsys):
    # issue 11, defect 14: `calibrate --max-nfev 1` wrote a "calibrated" robot and exited 0
    from mhrtrajopt.cli import main

    robots = tmp_path / "robots"
    robots.mkdir()
    earlier = robots / "r1_calibrated.toml"
    earlier.write_text("# an earlier, converged calibration\n")
    out = tmp_path / "cal"
    assert main(["calibrate", "--robot", "R1", "--max-nfev", "1", "--out", str(out),
                 "--robots-dir", str(robots)]) == 1
    printed = capsys.readouterr().out
    assert "R1: NOT CONVERGED" in printed and "status: not_converged (R1)" in printed
    assert earlier.read_text() == "# an earlier, converged calibration\n"  # not replaced by the last iterate
    assert sorted(p.name for p in robots.iterdir()) == ["r1_calibrated.toml"]
    data = json.loads((out / "r1_calibration.json").read_text())
    assert data["status"] == "not_converged" and data["converged"] is False
    assert data["least_squares_status"] == 0 and data["nfev"] == 1 and data["max_nfev"] == 1
    assert data["command"].endswith("--max-nfev 1")
    report = (out / "r1_calibration.md").read_text()
    assert report.startswith("# Calibration of R1: NOT CONVERGED") and "No calibrated robot file" in report
    assert "| R1 | not_converged |" in (out / "README.md").read_text()


def test_bad_calibration_input_gets_clear_errors():
    with pytest.raises(ValueError, match="choose distinct names from b_stance, tau_motor, k_drag, r_prestretch"):
        calibrate("R1", parameters=("m_body",))
    with pytest.raises(ValueError, match="robot = 'R7'; valid: R1, R2"):
        calibrate("R7")
    with pytest.raises(ValueError, match="robot_name .* is needed with a Robot"):
        calibrate(R1)


@pytest.mark.parametrize("name", ["r1", "r2"])
def test_committed_calibration_results_match_the_schema(name):
    folder = REPO / "results" / "calibration"
    with (folder / f"{name}_residuals.csv").open() as fh:
        reader = csv.DictReader(fh)
        assert tuple(reader.fieldnames) == TABLE_COLUMNS
        table = list(reader)
    experiments = [r for r in table if r["kind"] == "experiment"]
    assert len(experiments) == len(load_experiments(name.upper()))
    assert sum(r["kind"] == "passive_band" for r in table) == 4
    data = json.loads((folder / f"{name}_calibration.json").read_text())
    assert set(data["parameters"]) == {"b_stance", "tau_motor", "k_drag"}
    assert data["cost_final"] < data["cost_start"]
    assert data["command"].startswith(f"mhrtrajopt calibrate --robot {name.upper()}")
    robot = load_robot(REPO / "problems" / "robots" / f"{name}_calibrated.toml")
    assert robot.to_dict() == data["fitted"]
    assert {p: getattr(robot, p) for p in data["parameters"]} == data["values"]
    report = (folder / f"{name}_calibration.md").read_text()
    assert "## Residual table (fitted model)" in report and "## What is fitted and why" in report
    assert data["command"] in report
