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
        (["compare", "--heights", "-1"], "--heights value -1 m is not allowed: each value must be > 0 m"),
        (["compare", "--map-alpha-step", "0"], "--map-alpha-step = 0.0 % is not allowed"),
        (["compare", "--robot", "R9"], "neither a preset (R1, R2) nor a robot .toml file"),
        (["calibrate", "--max-nfev", "0"], "--max-nfev = 0 is not allowed"),
    ],
)
def test_bad_input_is_a_clear_error(args, message, tmp_path, capsys):
    assert main(args + ["--out", str(tmp_path / "x")]) == 2
    assert message in capsys.readouterr().err


@pytest.mark.parametrize(
    "args, message",
    [
        # one map height: the contour map cannot be drawn (it crashed in matplotlib after writing 5 of 8 files)
        (["--map-heights", "1"], "--map-heights has 1 value (1 m): it needs at least 2"),
        (["--map-heights", "2", "1"], "--map-heights = 2 m, 1 m is not allowed: the values must be strictly increasing"),
        (["--map-heights", "1", "inf"], "--map-heights value inf is not allowed: each value must be a finite number [m]"),
        (["--heights", "1", "2", "1"], "--heights gives 1 m more than once: give each value once"),
        (["--curve-heights", "0"], "--curve-heights value 0 m is not allowed: each value must be > 0 m"),
        (["--alpha-p", "200", "200"], "--alpha-p gives 200 % more than once"),
        (["--alpha-p", "nan"], "--alpha-p value nan is not allowed: each value must be a finite number [%]"),
        (["--alpha-p", "alpha_r*", "alpha_r*"], "--alpha-p gives 'alpha_r*' more than once"),
        (["--alpha-p", "-5"], "--alpha-p value -5 % is not allowed: each value must be > 0 %"),
    ],
)
def test_every_grid_is_checked_before_any_work(args, message, tmp_path, capsys):
    out = tmp_path / "cmp"
    assert main(["compare", "--robot", "R2", *args, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err
    assert not out.exists()  # nothing half-written


def test_the_map_alpha_grid_stops_at_a_weak_robots_alpha_max(tmp_path, capsys):
    from mhrtrajopt.model import R1
    from mhrtrajopt.model.parameters import save_robot

    weak = save_robot(R1.replace(thrust_max_per_motor=0.7), tmp_path / "weak.toml")  # alpha_max = 40.95 %
    out = tmp_path / "cmp"
    assert main(["compare", "--robot", str(weak), "--map-alpha-step", "45", "--out", str(out)]) == 2
    assert ("--map-alpha-step = 45 % is not allowed for this robot: the map runs from 0 to its alpha_max = 40.95 %"
            in capsys.readouterr().err)
    assert not out.exists()
