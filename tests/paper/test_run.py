"""Tests for mhrtrajopt.paper.run (and its paper values and report).

The quick run (``reproduce(quick=True)``) runs every section on tiny grids; it is slow (about 25 s) and
runs twice here for the determinism check. The committed ``results/REPORT.md`` is checked for every
published number.
"""

from __future__ import annotations

import csv
import io
import json
import math
import re
from pathlib import Path

import pytest

from mhrtrajopt.paper.values import (
    PAPER_VALUES,
    PaperValue,
    Status,
    compare_value,
    experiment_values,
)
from mhrtrajopt.paper.registry import SECTIONS, TITLES
from mhrtrajopt.paper.run import reproduce
from mhrtrajopt.paper.settings import quick_settings
from mhrtrajopt.paper.report import RUN_TIME_HEADING, TIME_LIMIT_S
from mhrtrajopt.paper.sections import _accumulation_threshold

REPO = Path(__file__).resolve().parents[2]

#: The published numbers the report must cover, as the paper prints them (typed in from the paper's text:
#: Fig. 2a/2b/3 paragraphs, "Energy Accumulation and Dissipation", "Hopping Experimental Efficiency",
#: "Impact Mechanics", "Leg Design", "Energy Storage").
PRINTED = {
    "fig2a.twr_cyc_50": "26.8 %", "fig2a.height_99": "30.7 m", "fig2a.twr_cyc_99": "83.7 %",
    "fig2b.added_mass_pct": "28.7 %",
    "fig3.twr_cyc_1m_c1": "35 %", "fig3.twr_cyc_4m_90": "34 %", "fig3.nonmonotonic_8m": "not monotonically decreasing",
    "passive.ratio_0.5m": "50 (0.5 m drop height)", "passive.ratio_3.5m": "35 (3.5-4 m drop height)",
    "fig7.accumulation_alpha_r": "alpha_r* >= 40 %",
    "exp.c1_c3_reduction_1m": "~13 %", "exp.c1_c3_reduction_2m": "~11 %",
    "impact.liftoff_angle": "45 degrees", "impact.mu_required": "1", "impact.vertical": "35 %",
    "impact.horizontal": "44 %", "impact.rotational": "4 %", "impact.lost": "17 %",
    "design.p_cr": "3638 N", "design.r_cbf_1.25": "2", "design.r_cbf_1.5": "3.6", "design.r_cbf_2": "8.8",
    "design.r_m_1.25": "1.27", "design.r_m_1.5": "1.53", "design.r_m_2": "2.07",
    "design.accel_7.5": "1147 g's", "design.force_7.5": "1222 N", "design.accel_terminal": "3393 g's",
    "design.force_terminal": "3615 N", "design.body_accel_4m": "25 g's", "design.body_force_4m": "146 N",
    "storage.energy_4m": "~16.6 J", "storage.robot_se": "~24 J/kg", "storage.band_se": "15800.3 J/kg",
    "storage.steel_se": "~575 J/kg", "storage.ratio": "~27.5x", "design.terminal_velocity": "12.9 m/s",
    "design.td_speed_30.7m": "12.8 m/s", "design.tube_mass_fraction": "~3.2 %",
    "design.survives_terminal": "can fully withstand",
}


def _strip_run_time(text: str, out: Path) -> str:
    return text.split(RUN_TIME_HEADING)[0].replace(out.as_posix(), "OUT")


# --------------------------------------------------------------------------
# paper values and comparison logic (fast)
# --------------------------------------------------------------------------
def test_every_published_number_is_listed_as_printed() -> None:
    by_key = {pv.key: pv for pv in PAPER_VALUES}
    for key, printed in PRINTED.items():
        assert key in by_key, key
        assert by_key[key].printed == printed, key
    assert len(by_key) == len(PAPER_VALUES)  # keys are unique


def test_experiment_values_cover_table_rows() -> None:
    exp = experiment_values()
    assert len(exp) == 33  # 11 rows x (delta_rd, alpha_r*, TWR_cyc)
    first = {pv.key: pv for pv in exp}["exp.R2-C1-73-1.04m.twr_cyc"]
    # Table II, first row: R2-C1, 73 %, 1.04 m: TWR_cyc 42.8 +- 2.4 (tolerance 2 sd)
    assert first.printed == "42.8±2.4" and math.isclose(first.tolerance, 4.8)
    assert {pv.key for pv in exp}.isdisjoint(pv.key for pv in PAPER_VALUES)


def test_compare_value_statuses() -> None:
    pv = PaperValue("k", "w", "q", "26.8 %", 0.268, "%", 0.05)
    assert compare_value(pv, 0.2683) == (Status.MATCH, pytest.approx(0.03))
    assert compare_value(pv, 0.25)[0] is Status.CLOSE       # 1.8 pp off, within 10 % of 26.8
    assert compare_value(pv, 0.20)[0] is Status.DIFFERS
    assert compare_value(pv, None) == (Status.NOT_AVAILABLE, None)
    assert compare_value(pv, math.nan)[0] is Status.NOT_AVAILABLE
    claim = PaperValue("c", "w", "q", "yes", "yes", "-", 0.0)
    assert compare_value(claim, "yes")[0] is Status.MATCH and compare_value(claim, "no")[0] is Status.DIFFERS
    with pytest.raises(ValueError, match=r"unit 'furlong'"):
        PaperValue("k", "w", "q", "1", 1.0, "furlong", 0.1)


def test_accumulation_threshold_interpolates() -> None:
    row = lambda h, a, ar, d: {"criterion": "C2", "h_d_m": h, "alpha_p_pct": a, "alpha_r_pct": ar,  # noqa: E731
                               "delta_rd": d, "status": "ok"}
    rows = [row(1.0, 40, 30, 0.8), row(1.0, 50, 40, 1.2), row(2.0, 40, 32, 0.9), row(2.0, 50, 42, 0.95)]
    # at 1 m delta_rd crosses 1 halfway: alpha_r* 35 %; at 2 m it never does
    assert _accumulation_threshold(rows) == (pytest.approx(0.35), 1.0)
    assert _accumulation_threshold(rows[2:]) == (None, None)


def test_bad_arguments() -> None:
    with pytest.raises(ValueError, match=r"unknown section\(s\) \['fig9'\]; valid: design, simulations"):
        reproduce("unused", sections=["fig9"])
    with pytest.raises(ValueError, match=r"workers = 0 is not allowed"):
        quick_settings(workers=0)


# --------------------------------------------------------------------------
# the output folder never shows a success the latest run did not produce (fast: stand-in sections)
# --------------------------------------------------------------------------
def _fake_section(name: str, *, fail: BaseException | None = None, status: str = "ok"):
    from mhrtrajopt.paper.section_tools import section_done

    def section(state):
        d = state.section_dir(name)
        (d / "new.txt").write_text(f"{name} from this run\n")
        if fail is not None:
            raise fail
        return section_done(state, name, [d / "new.txt"], [f"- {name} ran"], status=status)
    return section


def _old_run(out: Path) -> None:
    """A previous run's outputs: a successful REPORT.md, top-level files and section folders."""
    for name in ("REPORT.md", "paper_comparison.csv", "reproduce.json", "timings.json"):
        (out / name).parent.mkdir(parents=True, exist_ok=True)
        (out / name).write_text("old success\n")
    for name in ("design", "simulations", "fig2a", "fig3"):
        (out / "reproduce" / name).mkdir(parents=True, exist_ok=True)
        (out / "reproduce" / name / "old.txt").write_text("old\n")


def test_interrupted_run_leaves_no_old_report_beside_new_sections(tmp_path, monkeypatch) -> None:
    # issue 11, defect 9: an interrupted reproduce left the old REPORT.md beside the new section folders
    from mhrtrajopt.paper import sections as rs

    out = tmp_path / "results"
    _old_run(out)
    monkeypatch.setattr(rs, "section_design", _fake_section("design"))
    monkeypatch.setattr(rs, "section_simulations", _fake_section("simulations", fail=KeyboardInterrupt()))
    with pytest.raises(KeyboardInterrupt):
        reproduce(out, quick=True, sections=["design", "simulations", "fig2a"])
    for name in ("REPORT.md", "paper_comparison.csv", "reproduce.json", "timings.json"):
        assert not (out / name).exists(), name  # the old run's success is gone
    # the finished section is the new one, whole; the interrupted one leaves no folder (old or partial)
    assert sorted(p.name for p in (out / "reproduce" / "design").iterdir()) == ["new.txt"]
    assert not (out / "reproduce" / "simulations").exists()
    assert (out / "reproduce" / "fig2a" / "old.txt").is_file()  # not reached: left alone
    assert (out / "reproduce" / "fig3" / "old.txt").is_file()  # not chosen: left alone
    assert not (out / ".reproduce-partial").exists()


def test_sections_replace_their_folders_whole_and_the_report_comes_last(tmp_path, monkeypatch) -> None:
    from mhrtrajopt.paper import sections as rs

    out = tmp_path / "results"
    _old_run(out)
    order = []
    real_write = __import__("mhrtrajopt.io", fromlist=["atomic_write_text"]).atomic_write_text

    def watch(path, text):
        order.append(Path(path).name)
        return real_write(path, text)

    monkeypatch.setattr("mhrtrajopt.paper.report.atomic_write_text", watch)
    monkeypatch.setattr(rs, "section_design", _fake_section("design"))
    monkeypatch.setattr(rs, "section_simulations", _fake_section("simulations", fail=RuntimeError("boom")))
    monkeypatch.setattr(rs, "section_fig2a", _fake_section("fig2a", status="failed"))
    result = reproduce(out, quick=True, sections=["design", "simulations", "fig2a"])
    assert not result.ok and [s.status for s in result.sections] == ["ok", "failed", "failed"]
    assert result.sections[1].error == "RuntimeError: boom"
    assert sorted(p.name for p in (out / "reproduce" / "design").iterdir()) == ["new.txt"]
    assert not (out / "reproduce" / "simulations").exists()  # raised: neither the old nor the partial folder
    # returned "failed": what this run wrote replaces the old folder (the report says it failed)
    assert sorted(p.name for p in (out / "reproduce" / "fig2a").iterdir()) == ["new.txt"]
    assert (out / "reproduce" / "fig3" / "old.txt").is_file()
    assert order[-1] == "REPORT.md"
    report = (out / "REPORT.md").read_text()
    assert "old success" not in report and "- design ran" in report
    assert json.loads((out / ".mhrtrajopt-manifest.json").read_text())["files"] == [
        "paper_comparison.csv", "reproduce.json", "timings.json", "REPORT.md"]


def test_reproduce_refuses_an_output_file_before_any_work(tmp_path, monkeypatch) -> None:
    from mhrtrajopt.paper import sections as rs
    from mhrtrajopt.errors import OutputPathError

    monkeypatch.setattr(rs, "section_design", _fake_section("design", fail=AssertionError("work started")))
    (tmp_path / "f").write_text("")
    with pytest.raises(OutputPathError, match="is a file, not a folder"):
        reproduce(tmp_path / "f", quick=True, sections=["design"])
    with pytest.raises(OutputPathError, match="lies under"):
        reproduce(tmp_path / "f" / "out", quick=True, sections=["design"])


def test_no_wall_clock_assertions_in_tests() -> None:
    # issue 11, defect 18: `timings["total_s"] < 120.0` in the quick-run test failed on a loaded machine;
    # timing belongs in benchmarks/ (reproduce records it in timings.json). Guards every test file.
    pattern = re.compile(r"assert\b.*(total_s|wall_time|runtime|elapsed|perf_counter|time\.time)\b.*[<>]=?\s*[0-9]")
    hits = [f"{p.relative_to(REPO)}:{i}" for p in sorted((REPO / "tests").rglob("*.py"))
            for i, line in enumerate(p.read_text().splitlines(), 1) if pattern.search(line)]
    assert hits == []


# --------------------------------------------------------------------------
# the quick run, twice
# --------------------------------------------------------------------------
@pytest.fixture(scope="module")
def quick_runs(tmp_path_factory):
    base = tmp_path_factory.mktemp("reproduce")
    return [(base / name, reproduce(base / name, quick=True)) for name in ("a", "b")]


@pytest.mark.slow
def test_quick_run_writes_report_with_table_and_all_sections(quick_runs) -> None:
    out, result = quick_runs[0]
    assert result.ok, [(s.name, s.error) for s in result.sections if s.status != "ok"]
    assert [s.name for s in result.sections] == list(SECTIONS)
    text = (out / "REPORT.md").read_text()
    assert "## Published numbers against the toolbox" in text and "| where | quantity | paper | toolbox |" in text
    for name in SECTIONS:
        assert f"### {TITLES[name]}" in text
    for pv in PAPER_VALUES + experiment_values():
        assert pv.quantity.replace("|", "\\|") in text
    assert RUN_TIME_HEADING in text and "| **total** |" in text
    # the files the report links exist
    for link in re.findall(r"\]\(([^)]+\.(?:png|md))\)", text):
        assert (out / link).is_file(), link
    with (out / "paper_comparison.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == len(PAPER_VALUES) + 33
    # numbers the quick run does compute: the design formulas reproduce the paper ([Leg Design])
    got = {r["key"]: r for r in rows}
    assert got["design.p_cr"]["status"] == "match" and got["design.r_cbf_2"]["status"] == "match"
    assert float(got["design.p_cr"]["toolbox_value"]) == pytest.approx(3638.27, abs=0.01)
    timings = json.loads((out / "timings.json").read_text())
    assert set(timings["sections_s"]) == set(SECTIONS)  # the run time is recorded, not asserted (benchmarks/)
    assert not (out / ".reproduce-partial").exists()
    calib = json.loads((out / "calibration" / "r1_calibration.json").read_text())
    assert calib["status"] == "calibrated"  # the quick run's fit converges too (a "calibrated" R1 is a fit)
    # every row says whether it is fitted or held out; the fitted experiment rows carry their leave-one-out
    # prediction, which is the one the validation section's cross-validation file holds
    assert "| sample | held out (LOO) |" in text
    assert {r["sample"] for r in rows} == {"fitted", "held out"}
    loo = json.loads((out / "reproduce" / "validation" / "loo_cv.json").read_text())["rows"]
    assert len(loo) == 3  # the quick run calibrates R1: its 3 experiment rows, each left out once
    for rec in loo:
        key = f"exp.R1-{rec['criterion']}-{rec['alpha_p_pct']:g}-{rec['h_d_m']:g}m.twr_cyc"
        assert got[key]["sample"] == "fitted"
        assert float(got[key]["held_out_value"]) == pytest.approx(rec["twr_cyc_held_out"], rel=1e-5)
        assert got[key]["held_out_status"] in ("match", "close", "differs")
    assert got["design.p_cr"]["sample"] == "held out" and got["design.p_cr"]["held_out_value"] == ""
    sens = json.loads((out / "reproduce" / "validation" / "sensitivity.json").read_text())
    assert sens["parameters"] == ["b_stance", "tau_motor", "k_drag", "r_prestretch", "r_max"]
    closeish = {k for k, r in got.items() if r["status"] in ("close", "differs") and k.startswith("impact.")}
    assert closeish and closeish <= {rec["key"] for rec in sens["rows"]}
    assert "#### Leave-one-out cross-validation of the calibration" in text


@pytest.mark.slow
def test_quick_runs_are_deterministic(quick_runs) -> None:
    (out_a, _), (out_b, _) = quick_runs
    assert (out_a / "paper_comparison.csv").read_bytes() == (out_b / "paper_comparison.csv").read_bytes()
    assert (out_a / "reproduce.json").read_bytes() == (out_b / "reproduce.json").read_bytes()
    assert _strip_run_time((out_a / "REPORT.md").read_text(), out_a) == \
        _strip_run_time((out_b / "REPORT.md").read_text(), out_b)
    for rel in ("reproduce/design/R1/design.json", "reproduce/design/R1/design_strokes.csv",
                "reproduce/fig3/fig3_prescribed_twr.csv", "reproduce/fig2a/equilibrium.csv",
                "calibration/r1_residuals.csv", "reproduce/climb/climb_1m_to_4m.csv"):
        assert (out_a / rel).read_bytes() == (out_b / rel).read_bytes(), rel


# --------------------------------------------------------------------------
# the committed full run
# --------------------------------------------------------------------------
def test_committed_report_lists_every_published_number() -> None:
    path = REPO / "results" / "REPORT.md"
    assert path.is_file(), "results/REPORT.md is missing: run `mhrtrajopt reproduce --out results`"
    text = path.read_text()
    assert "--quick" not in text.splitlines()[2], "the committed report must come from the full run"
    with (REPO / "results" / "paper_comparison.csv").open() as fh:
        rows = {r["key"]: r for r in csv.DictReader(io.StringIO(fh.read()))}
    for pv in PAPER_VALUES + experiment_values():
        assert pv.quantity.replace("|", "\\|") in text, pv.key
        assert pv.printed in text, pv.key
        assert rows[pv.key]["status"] != Status.NOT_RUN.value, pv.key
    for name in SECTIONS:
        assert f"### {TITLES[name]}" in text
    # the full run stays under the 15-minute limit on the 2-core machine (wall time written by the run)
    total = float(re.search(r"\| \*\*total\*\* \| \*\*([0-9.]+)\*\* \|", text).group(1))
    assert total < TIME_LIMIT_S


def test_public_api_is_documented() -> None:
    import importlib
    import inspect

    for mod in ("paper.run", "paper.registry", "paper.settings", "paper.state", "paper.section_tools", "paper.sections",
                "paper.sections_validation", "paper.report", "paper.values", "paper.validation", "paper.evaluators",
                "studies.prescribed_climb"):
        module = importlib.import_module(f"mhrtrajopt.{mod}")
        for name in module.__all__:
            obj = getattr(module, name)
            if callable(obj):
                assert inspect.getdoc(obj), f"{mod}.{name} has no docstring"


@pytest.mark.slow
def test_a_run_on_the_shared_and_background_pools_gives_the_serial_numbers(quick_runs, tmp_path) -> None:
    """workers=2: the shipped problems start with the run, the refits when the calibration ends, each in the
    background pool; every number, refit and solution is the serial run's."""
    out_s, serial = quick_runs[0]
    out_p = tmp_path / "parallel"
    par = reproduce(out_p, quick=True, workers=2, sections=["calibration", "ocp", "validation"])
    assert par.ok, [(s.name, s.error) for s in par.sections if s.status != "ok"]
    by_key = {r.paper.key: r for r in serial.rows}
    compared = 0
    for row in par.rows:
        if row.toolbox is None or isinstance(row.toolbox, str):
            continue
        want = by_key[row.paper.key]
        assert row.toolbox == pytest.approx(want.toolbox, rel=1e-12, abs=1e-15), row.paper.key
        assert (row.held_out is None) == (want.held_out is None)
        if row.held_out is not None:
            assert row.held_out == pytest.approx(want.held_out, rel=1e-12, abs=1e-15), row.paper.key
        compared += 1
    assert compared >= 10
    loo_p, loo_s = (json.loads((o / "reproduce" / "validation" / "loo_cv.json").read_text())["rows"]
                    for o in (out_p, out_s))
    assert loo_p == loo_s
    sol_p, sol_s = (json.loads((o / "reproduce" / "ocp" / "r1_periodic_1m" / "solution.json").read_text())
                    for o in (out_p, out_s))
    assert sol_p["status"] == sol_s["status"] == "solved"
    _assert_same_numbers(sol_p["metrics"], sol_s["metrics"])
    assert not (out_p / ".reproduce-partial").exists()


def _assert_same_numbers(got, want, where="metrics") -> None:
    """Nested dicts and lists of numbers equal to 1e-12 relative."""
    if isinstance(want, dict):
        assert set(got) == set(want), where
        for k in want:
            _assert_same_numbers(got[k], want[k], f"{where}.{k}")
    elif isinstance(want, list):
        assert len(got) == len(want), where
        for i, (a, b) in enumerate(zip(got, want)):
            _assert_same_numbers(a, b, f"{where}[{i}]")
    elif isinstance(want, float):
        assert got == pytest.approx(want, rel=1e-12, abs=1e-15), where
    else:
        assert got == want, where
