"""Tests for ``mhrtrajopt design`` (and the argument errors of ``mhrtrajopt reproduce``)."""

from __future__ import annotations

import json

import pytest

from mhrtrajopt.cli import COMMANDS, main


def test_design_and_reproduce_are_registered() -> None:
    assert "design" in COMMANDS and "reproduce" in COMMANDS


def test_design_writes_files_and_prints_numbers(tmp_path, capsys) -> None:
    out = tmp_path / "design"
    assert main(["design", "--robot", "R1", "--out", str(out), "--hop-heights", "2"]) == 0
    text = capsys.readouterr().out
    # [Leg Design] of the paper: P_cr = 3638 N; 1147 g at 7.5 m/s with 5 mm foot compression
    assert "P_cr = 3638.3 N" in text and "1146.8 g" in text
    assert "survives at terminal velocity" in text
    data = json.loads((out / "design.json").read_text())
    assert [p["hop_height_m"] for p in data["strokes"]] == [2.0, 4.0]  # the 4 m reference is always added
    for name in ("leg_scaling.png", "touchdown_loads.png", "energy_storage.png", "design.md"):
        assert (out / name).is_file()


def test_design_tube_options_are_si(tmp_path, capsys) -> None:
    # twice the outer diameter at the same wall: R_CBF(2) = 8.8 ([Leg Design]) -> 8.797 * 3638.3 N = 32006 N
    assert main(["design", "--out", str(tmp_path), "--hop-heights", "1", "--tube-od", "0.032"]) == 0
    assert "P_cr = 32006.0 N" in capsys.readouterr().out


@pytest.mark.parametrize("args, message", [
    (["--tube-wall", "0"], "wall_thickness = 0 m is not allowed"),
    (["--tube-wall", "0.009"], "wall_thickness = 0.009 m must be below the outer radius 0.008 m"),
    (["--tube-wall", "-0.001"], "wall_thickness = -0.001 m is not allowed"),
    (["--foot-compression", "-0.005"], "foot_compression = -0.005 m is not allowed; it must be finite and > 0"),
    (["--foot-compression", "0"], "foot_compression = 0 m is not allowed"),
    (["--tube-length", "0"], "length = 0 m is not allowed"),
    (["--hop-heights", "-2"], "hop_height = -2 m is not allowed"),
    (["--robot", "R9"], "neither a preset"),
    (["--tube-od", "nan"], "--tube-od: outer_diameter = nan m is not allowed"),
    (["--tube-wall", "0.009"], "--tube-wall: wall_thickness = 0.009 m must be below"),
])
def test_design_bad_inputs_are_clear_errors(tmp_path, capsys, args, message) -> None:
    assert main(["design", "--out", str(tmp_path / "x"), *args]) == 2
    err = capsys.readouterr().err
    assert err.startswith("mhrtrajopt design: error: ") and message in err
    assert not (tmp_path / "x").exists()  # nothing written


@pytest.mark.parametrize("where", ["file", "under_file", "unwritable"])
def test_design_refuses_an_unwritable_out_before_computing(tmp_path, capsys, monkeypatch, where) -> None:
    # issue 11, defect 6: `design --out <file>` ran every passive drop, then failed writing (exit 1).
    # As root a chmod-read-only folder is writable, so the unwritable case is a path in /sys.
    import mhrtrajopt.design.sizing as analysis

    monkeypatch.setattr(analysis, "design_analysis", lambda *a, **k: pytest.fail("the design work started"))
    f = tmp_path / "f"
    f.write_text("")
    out = {"file": f, "under_file": f / "out", "unwritable": "/sys/mhrtrajopt-design"}[where]
    assert main(["design", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"mhrtrajopt design: error: --out '{out}'") and len(err.splitlines()) == 1
    assert sorted(p.name for p in tmp_path.iterdir()) == ["f"]


def test_reproduce_bad_arguments(tmp_path, capsys) -> None:
    assert main(["reproduce", "--out", str(tmp_path), "--workers", "0"]) == 2
    assert "--workers = 0 is not allowed" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["reproduce", "--out", str(tmp_path), "--section", "fig9"])
    assert "invalid choice: 'fig9'" in capsys.readouterr().err
