"""``mhrtrajopt simulate``: files written, contents, and bad input."""

import json
import re

import pytest

from mhrtrajopt.cli import main
from mhrtrajopt.sim.results import LEDGER_KEYS, TIME_SERIES_KEYS


def test_simulate_writes_json_csv_and_plot(tmp_path, capsys):
    out = tmp_path / "run"
    rc = main(["simulate", "--robot", "R2", "--drop-height", "1.0", "--hops", "2", "--strategy", "C1",
               "--alpha-p", "65", "--theta0", "0.0", "--out", str(out)])
    assert rc == 0
    printed = capsys.readouterr().out
    assert "delta_rd" in printed and "termination: completed" in printed
    data = json.loads((out / "simulation.json").read_text())
    from mhrtrajopt.model import R2

    assert data["robot"] == R2.to_dict()
    assert data["inputs"]["policy"] == {"strategy": "C1", "alpha_p": 0.65}
    assert len(data["hops"]) == 2
    hop = data["hops"][0]
    assert set(LEDGER_KEYS) <= set(hop["ledger"])
    assert {"alpha_r", "twr_cyc"} <= set(hop["metrics"])
    assert set(hop["phases"]) == {"drop", "stance", "rebound"}
    for series in hop["phases"].values():
        assert set(TIME_SERIES_KEYS) <= set(series)
    assert hop["h_r"] == pytest.approx(hop["delta_rd"] * hop["h_d"])
    header = (out / "timeseries.csv").read_text().splitlines()[0].split(",")
    assert header[:2] == ["hop", "phase"] and [h.split(" [")[0] for h in header[2:13]] == list(TIME_SERIES_KEYS)
    assert header[2] == "t [s]" and header[4] == "y [m]"  # units in the header
    assert (out / "simulation.png").stat().st_size > 10_000
    assert not list(out.glob(".*tmp"))  # no temporary files left behind


@pytest.mark.parametrize(
    "args, message",
    [
        (["--strategy", "C9"], "valid strategies: C0, C1"),
        (["--alpha-p", "-5"], "alpha_p"),
        (["--alpha-p", "500"], "alpha_p"),
        (["--drop-height", "0"], "drop_height"),
        (["--robot", "R7"], "preset"),
        (["--hops", "0"], "hops"),
    ],
)
def test_bad_input_is_an_error_and_writes_nothing(tmp_path, capsys, args, message):
    out = tmp_path / "never"
    rc = main(["simulate", *args, "--out", str(out)])
    assert rc == 2
    assert message in capsys.readouterr().err
    assert not out.exists()


# --------------------------------------------------------------------------
# issue 11: every strategy usable, exit status true, long runs bounded
# --------------------------------------------------------------------------
STRATEGY_ARGS = {
    "C0": [],
    "C1": ["--alpha-p", "60"],
    "C2": ["--alpha-p", "90", "--threshold", "1.5"],
    "C3": ["--alpha-p", "90", "--on-time", "0.15"],
}


def test_every_strategy_in_the_help_works(tmp_path, capsys):
    from mhrtrajopt.cli import build_parser

    sub = next(a for a in build_parser()._actions if a.dest == "command").choices["simulate"]
    strategy_help = next(a.help for a in sub._actions if a.dest == "strategy")
    listed = sorted(set(re.findall(r"\bC\d\b", strategy_help)))
    assert listed == sorted(STRATEGY_ARGS)
    for name in listed:
        out = tmp_path / name
        rc = main(["simulate", "--robot", "R2", "--hops", "1", "--strategy", name, *STRATEGY_ARGS[name],
                   "--out", str(out)])
        assert rc == 0, capsys.readouterr().err
        policy = json.loads((out / "simulation.json").read_text())["inputs"]["policy"]
        assert policy["strategy"] == name
    assert policy["on_time"] == 0.15


@pytest.mark.parametrize(
    "args, message",
    [
        (["--strategy", "C3"], "--strategy C3 needs --on-time S"),
        (["--strategy", "C3", "--on-time", "-0.1"], "--on-time -0.1 s is not allowed: it must be a finite time >= 0"),
        (["--strategy", "C3", "--on-time", "nan"], "--on-time nan s is not allowed"),
        (["--strategy", "C1", "--on-time", "0.2"], "--on-time applies to --strategy C3 only, not C1"),
        (["--strategy", "C2", "--threshold", "0"], "--threshold 0 m/s is not allowed"),
        (["--strategy", "C3", "--on-time", "0.1", "--threshold", "1"], "--threshold applies to --strategy C2 only"),
        (["--hops", "1000000"], "--hops 1000000 is not allowed: hops must lie in [1, 10000]"),
        (["--series-hops", "-1"], "--series-hops -1 is not allowed"),
    ],
)
def test_strategy_options_and_bounds_are_checked_up_front(tmp_path, capsys, args, message):
    out = tmp_path / "never"
    rc = main(["simulate", *args, "--out", str(out)])
    assert rc == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err
    assert not out.exists()


def test_a_violation_exits_1_and_still_writes_the_results(tmp_path, capsys):
    out = tmp_path / "run"
    # R1 dropped from 150 m lands at its terminal velocity and overruns its 0.3 m stroke
    rc = main(["simulate", "--robot", "R1", "--drop-height", "150", "--hops", "2", "--strategy", "C0",
               "--out", str(out)])
    assert rc == 1
    captured = capsys.readouterr()
    assert "termination: stroke_limit" in captured.out
    assert "ended with stroke_limit after 0 of 2 hops" in captured.err and "r_max" in captured.err
    data = json.loads((out / "simulation.json").read_text())
    assert data["termination"] == "stroke_limit" and data["ok"] is False
    assert (out / "timeseries.csv").exists() and (out / "simulation.png").exists()


def test_ok_run_is_marked_ok(tmp_path):
    out = tmp_path / "run"
    assert main(["simulate", "--hops", "1", "--out", str(out)]) == 0
    data = json.loads((out / "simulation.json").read_text())
    assert data["ok"] is True and data["termination"] == "completed"


def test_progress_bar_on_stderr_and_off_with_no_progress(tmp_path, capsys):
    assert main(["simulate", "--hops", "4", "--out", str(tmp_path / "a")]) == 0
    assert "4/4" in capsys.readouterr().err
    assert main(["simulate", "--hops", "4", "--no-progress", "--out", str(tmp_path / "b")]) == 0
    assert "4/4" not in capsys.readouterr().err


def test_series_are_kept_for_the_first_hops_only(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["simulate", "--hops", "3", "--series-hops", "1", "--no-progress", "--out", str(out)]) == 0
    assert "time series kept for the first 1 of 3 hops" in capsys.readouterr().err
    rows = (out / "timeseries.csv").read_text().splitlines()[1:]
    assert {r.split(",")[0] for r in rows} == {"0"}
    data = json.loads((out / "simulation.json").read_text())
    assert len(data["hops"]) == 3 and data["time_series_hops"] == 1
    assert all(h["ledger"] is not None for h in data["hops"])


def test_ctrl_c_writes_the_finished_hops_and_exits_130(tmp_path, capsys, monkeypatch):
    from mhrtrajopt.sim import simulator

    real_run = simulator._Hop.run

    def run_then_interrupt(self, index, apex, t0):
        if index == 2:
            raise KeyboardInterrupt
        return real_run(self, index, apex, t0)

    monkeypatch.setattr(simulator._Hop, "run", run_then_interrupt)
    out = tmp_path / "run"
    rc = main(["simulate", "--hops", "10", "--no-progress", "--out", str(out)])
    assert rc == 130
    err = capsys.readouterr().err
    assert "interrupted after 2 of 10 hops" in err and "Traceback" not in err
    data = json.loads((out / "simulation.json").read_text())
    assert data["termination"] == "interrupted" and data["ok"] is False
    assert [h["index"] for h in data["hops"]] == [0, 1] and all(h["completed"] for h in data["hops"])
    assert not list(out.glob(".*tmp"))
