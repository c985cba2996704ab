"""Every script in examples/ runs (they are the toolbox's tutorials; the docs gallery shows their output)."""

import importlib.util
import math
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def _load(name: str):
    spec = importlib.util.spec_from_file_location(f"example_{name}", EXAMPLES / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_every_example_is_tested():
    scripts = sorted(p.stem for p in EXAMPLES.glob("*.py"))
    assert scripts == sorted(TESTED), f"examples without a test: {sorted(set(scripts) - set(TESTED))}"


def _custom_constraint(out):
    free, bounded = out["free"], out["|theta| <= 10 deg at the apex"]
    assert abs(free[0]) > 30 and abs(bounded[0]) <= 10 + 1e-5 and bounded[1] > free[1]


def _custom_objective(out):
    assert out["smooth"]["rate_penalty"] < out["energy"]["rate_penalty"]
    assert out["smooth"]["electrical_energy"] >= out["energy"]["electrical_energy"] - 1e-9


def _slip_model(out):
    assert all(abs(h - 1.0) < 1e-6 for h in out["passive"])  # lossless: every apex at the drop height
    assert 0 < out[1.0] < out[2.0]  # drag costs more thrust at 2 m


def _custom_robot(out):
    assert 0 < out["twr_cyc"] < 1 and all(math.isfinite(h) for h in out["heights"])


def _dask_sweep(out):
    assert out["serial"] == out["dask"]


TESTED = {"custom_constraint": _custom_constraint, "custom_objective": _custom_objective,
          "slip_model": _slip_model, "custom_robot": _custom_robot, "dask_sweep": _dask_sweep}


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(TESTED))
def test_example_runs_and_shows_what_it_claims(name, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    if not (EXAMPLES / f"{name}.py").exists():
        pytest.fail(f"examples/{name}.py is missing")
    TESTED[name](_load(name).main())
