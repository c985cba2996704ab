"""``mhrtrajopt compare`` and ``mhrtrajopt calibrate``: a quick run and bad input."""

import csv

import pytest

from mhrtrajopt.cli import main


def test_compare_quick_run_writes_its_files(tmp_path, capsys):
    out = tmp_path / "cmp"
    rc = main(["compare", "--robot", "R2", "--heights", "1", "--alpha-p", "alpha_r*", "200", "--map-alpha-step", "45",
               "--map-heights", "1", "2", "--curve-heights", "1", "--out", str(out)])
    assert rc == 0
    printed = capsys.readouterr().out
    assert "alpha_r*" in printed and "(thrust limit raised)" in printed
    assert "note: prescribed alpha_p above the robot's alpha_max" in printed
    for name in ("fig3_prescribed_twr.csv", "fig7a_height_ratio_map.csv", "fig7b_steady_curves.csv", "compare.json",
                 "fig3_prescribed_twr.png", "fig7a_height_ratio_map.png", "fig7b_twr_cyc.png"):
        assert (out / name).exists(), name
    with (out / "fig3_prescribed_twr.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    assert [r["entry"] for r in rows] == ["alpha_r*", "200"] and rows[0]["robot"] == "R2"
    assert [r["thrust_limit_raised"] for r in rows] == ["False", "True"]


@pytest.mark.parametrize(
    "args, message",
    [
        (["compare", "--alpha-p", "lots"], "--alpha-p value 'lots' is not allowed: use 'alpha_r*' or a percentage"),
        (["compare", "--heights", "-1"], "--heights value -1.0 m is not allowed"),
        (["compare", "--map-alpha-step", "0"], "--map-alpha-step = 0.0 % is not allowed"),
        (["compare", "--robot", "R9"], "neither a preset (R1, R2) nor a robot .toml file"),
        (["calibrate", "--max-nfev", "0"], "--max-nfev = 0 is not allowed"),
    ],
)
def test_bad_input_is_a_clear_error(args, message, tmp_path, capsys):
    assert main(args + ["--out", str(tmp_path / "x")]) == 2
    assert message in capsys.readouterr().err
