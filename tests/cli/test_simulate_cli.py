"""``mhrtrajopt simulate``: files written, contents, and bad input."""

import json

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
    assert header[:2] == ["hop", "phase"] and header[2:13] == list(TIME_SERIES_KEYS)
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
