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
    assert "critical: 7 cases, 7 ok, 0 failed, 0 from the cache" in printed
    assert "robot: m_T = 0.697 kg" in printed and "body+200g" in printed and "leg+200g" in printed
    lines = (out / "critical.csv").read_text().splitlines()
    assert len(lines) == 1 + 7
    assert lines[0].startswith("case,point,m_total,body_fraction,alpha_p,alpha_r,thrust_r")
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
