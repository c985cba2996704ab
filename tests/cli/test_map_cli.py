"""``mhrtrajopt map``: files, cache reuse on a re-run, and bad input."""

from __future__ import annotations

import json

import pytest

from mhrtrajopt.cli import build_parser, main


@pytest.mark.slow
def test_critical_map_writes_csv_json_png_and_reuses_its_cache(tmp_path, capsys):
    out = tmp_path / "crit"
    args = ["map", "critical", "--grid", "2x2", "--workers", "1", "--out", str(out), "--no-progress"]
    assert main(args) == 0
    printed = capsys.readouterr().out
    assert "critical: 7 cases, 7 ok, 0 infeasible, 0 failed, 0 from the cache" in printed
    assert "robot: m_T = 0.697 kg" in printed and "body+200g" in printed and "leg+200g" in printed
    lines = (out / "critical.csv").read_text().splitlines()
    assert len(lines) == 1 + 7
    assert lines[0].startswith("case,point,m_total [kg],body_fraction [-],alpha_p [-],alpha_r [-],thrust_r [N]")
    assert [line.split(",")[1] for line in lines[1:]] == ["grid"] * 4 + ["robot", "body+200g", "leg+200g"]
    meta = json.loads((out / "critical.json").read_text())
    assert meta["map"] == "critical" and meta["inputs"]["m_total"] == [0.05, 5.0]
    assert meta["sweep"]["units"]["thrust_r"] == "N"
    assert (out / "critical.png").stat().st_size > 10_000
    assert list((out / "cache").rglob("*.json"))
    # the same command again computes nothing and writes the same table
    first = (out / "critical.csv").read_bytes()
    assert main(args) == 0
    assert "7 from the cache" in capsys.readouterr().out
    assert (out / "critical.csv").read_bytes() == first


@pytest.mark.slow
def test_equilibrium_map_with_ideal_motors(tmp_path, capsys):
    out = tmp_path / "eq"
    rc = main(["map", "equilibrium", "--robot", "R1", "--grid", "60:70:2", "--ideal-motors", "--workers", "1",
               "--out", str(out), "--no-cache", "--no-progress"])
    assert rc == 0
    printed = capsys.readouterr().out
    assert "R1-ideal: alpha_r* 60 % -> h =" in printed and "alpha_r* 70 % -> h =" in printed
    assert not (out / "cache").exists()
    rows = (out / "equilibrium.csv").read_text().splitlines()[1:]
    assert [r.split(",")[2] for r in rows] == ["0.6", "0.7"] and all(",ok," in r for r in rows)


@pytest.mark.parametrize("args, message", [
    (["map", "critical", "--grid", "20"], "expected NxM"),
    (["map", "critical", "--robot", "R1", "--robot", "R2"], "scales one robot"),
    (["map", "equilibrium", "--grid", "a:b"], "LO:HI:N in percent"),
    (["map", "equilibrium", "--robot", "R9"], "neither a preset"),
    (["map", "critical", "--workers", "0", "--grid", "2x2"], "workers = 0 is not allowed"),
])
def test_bad_input_is_a_clear_error(tmp_path, capsys, args, message):
    assert main(args + ["--out", str(tmp_path), "--no-progress"]) == 2
    assert message in capsys.readouterr().err


def test_unknown_kind_lists_the_valid_ones(capsys):
    with pytest.raises(SystemExit):
        build_parser().parse_args(["map", "frontierx"])
    assert "choose from 'equilibrium', 'critical'" in capsys.readouterr().err


# --------------------------------------------------------------------------
# grids are checked before any work; nothing is written for a bad one
# --------------------------------------------------------------------------
@pytest.mark.parametrize("kind, grid, message", [
    ("equilibrium", "1", "N >= 2"),
    ("equilibrium", "0:99:5", "0 < LO < HI < 100"),
    ("equilibrium", "99:50:5", "0 < LO < HI < 100"),
    ("equilibrium", "50:120:5", "0 < LO < HI < 100"),
    ("equilibrium", "0.5:0.99:50", "percentages (0.5:0.99 % is at most 1 %; for alpha_r* = 0.5 to 0.99 write 50:99:50)"),
    ("critical", "1x5", "N, M >= 2"),
    ("frontier", "1,1/100", "--grid heights gives 1 m more than once"),
    ("frontier", "2,1/100", "--grid heights = 2 m, 1 m is not allowed: the values must be strictly increasing"),
    ("frontier", "1,2/1.5", "value 1.5 % is not allowed: each value must be >= 10 %"),
    ("frontier", "1,2/", "--grid '1,2/' is not valid for the frontier map: expected HEIGHTS/ALPHAS"),
    ("frontier", "0,2/100", "--grid heights value 0 m is not allowed: each value must be > 0 m"),
])
def test_a_bad_grid_is_refused_before_any_work(tmp_path, capsys, kind, grid, message):
    out = tmp_path / "out"
    assert main(["map", kind, "--grid", grid, "--workers", "1", "--out", str(out), "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err
    assert not out.exists()  # no cache folder, no files


# --------------------------------------------------------------------------
# help text
# --------------------------------------------------------------------------
@pytest.mark.parametrize("argv", [["--help"], ["map", "--help"], ["compare", "--help"]])
def test_help_has_no_doubled_percent_and_lists_every_map_kind(capsys, argv):
    with pytest.raises(SystemExit) as exit_info:
        main(argv)
    assert exit_info.value.code == 0
    text = capsys.readouterr().out
    assert "%%" not in text
    if argv == ["--help"]:
        assert "design maps over many cases (equilibrium, critical, frontier)" in text
    if argv[0] == "map":  # the statuses are documented per kind, with the exit status
        flat = " ".join(text.split())
        assert "infeasible: a physical result, not a failure" in flat
        for kind in ("equilibrium: no C1 equilibrium has that alpha_r*", "critical: even alpha_max",
                     "frontier: never"):
            assert kind in flat
        assert "Exit status: 0 when no case failed; 1 when some did" in flat and "--retry-failed" in flat


# --------------------------------------------------------------------------
# exit status: 1 when a case failed, 0 when every case is ok or infeasible
# --------------------------------------------------------------------------
@pytest.fixture
def weak_robot(tmp_path):
    """R1 with motors that lift 41 % of its weight: no C1 equilibrium at alpha_r* >= 41 % exists."""
    from mhrtrajopt.model import R1
    from mhrtrajopt.model.parameters import save_robot

    robot = R1.replace(thrust_max_per_motor=0.7)
    assert robot.alpha_max == pytest.approx(0.4095, abs=1e-4)
    return save_robot(robot, tmp_path / "weak.toml", description="R1 with weak motors")


def test_infeasible_cases_are_results_exit_0_and_a_failed_case_exits_1(tmp_path, capsys, monkeypatch, weak_robot):
    from mhrtrajopt.studies import map_cases

    out = tmp_path / "eq"
    args = ["map", "equilibrium", "--robot", str(weak_robot), "--grid", "60:70:2", "--workers", "1", "--out",
            str(out), "--no-progress"]
    # 60 % and 70 % are above what the motors give: both infeasible, a result, exit 0
    assert main(args + ["--no-cache"]) == 0
    printed = capsys.readouterr()
    assert "equilibrium: 2 cases, 0 ok, 2 infeasible, 0 failed, 0 from the cache" in printed.out
    assert "infeasible (a result, not a failure): no C1 equilibrium has that alpha_r*" in printed.out
    rows = (out / "equilibrium.csv").read_text().splitlines()[1:]
    assert all(",infeasible,no C1 equilibrium has alpha_r* = " in r for r in rows)

    # a case whose computation breaks is failed: the files are written, the exit status is 1
    def broken(self, name):
        raise RuntimeError("the simulator broke (test)")

    monkeypatch.setattr(map_cases.EquilibriumCase, "_robot", broken)
    assert main(args) == 1
    printed = capsys.readouterr()
    assert "0 ok, 0 infeasible, 2 failed" in printed.out and (out / "equilibrium.csv").exists()
    assert "mhrtrajopt map: 2 of 2 cases failed (no result)" in printed.err
    assert "robot = weak, alpha_r = 0.6: RuntimeError: the simulator broke (test)" in printed.err
    monkeypatch.undo()
    # the failures are cached: a plain re-run reuses them and still exits 1 ...
    assert main(args) == 1
    assert "2 of them from the cache" in capsys.readouterr().err
    # ... and --retry-failed recomputes them
    assert main(args + ["--retry-failed"]) == 0
    assert "0 ok, 2 infeasible, 0 failed, 0 from the cache" in capsys.readouterr().out
    assert main(args) == 0
    assert "2 infeasible, 0 failed, 2 from the cache" in capsys.readouterr().out


def test_a_long_map_is_announced_before_it_starts(tmp_path, capsys, monkeypatch, weak_robot):
    import warnings

    from mhrtrajopt.studies import maps

    check = maps._long_run_check("equilibrium", maps.MAP_KINDS["equilibrium"])
    # 2 robots x 2000 points at ~6 s per case on 2 workers: hours
    with pytest.warns(maps.LongRunWarning, match=r"4000 cases, 4000 to compute on 2 worker\(s\): about 3\.3 h"):
        check(4000, 4000, 2)
    with warnings.catch_warnings():
        warnings.simplefilter("error", maps.LongRunWarning)
        check(100, 100, 2)  # the default equilibrium map, ~5 min: no warning
        check(4000, 10, 2)  # nearly all cached
    # the command prints it as one line before the work starts (threshold lowered to see it on a tiny map)
    monkeypatch.setattr(maps, "LONG_RUN_WARNING", 0.0)
    assert main(["map", "equilibrium", "--robot", str(weak_robot), "--grid", "60:70:2", "--workers", "1",
                 "--out", str(tmp_path / "o"), "--no-progress", "--no-cache"]) == 0
    err = capsys.readouterr().err
    assert "mhrtrajopt map: warning: the equilibrium map has 2 cases, 2 to compute on 1 worker(s): about 0 min" in err
