"""The optimal frontier and the optimal climb against prescribed strategies."""

import contextlib
import json
import os
import signal
import subprocess
import sys
import time
import types
from pathlib import Path

import numpy as np
import pytest

from mhrtrajopt.studies.frontier import FrontierSolve, climb_comparison, frontier_map
from mhrtrajopt.sweep.engine import run_sweep

REPO = Path(__file__).resolve().parents[2]


@pytest.mark.slow
def test_frontier_is_never_above_the_best_prescribed_strategy_and_limits_nest():
    fm = frontier_map("R1", heights=[1.0, 2.0], alphas=[1.0, 1.5], workers=1, progress=False)
    assert fm.sweep.n_ok == 4
    for rec in fm.sweep:
        out = rec.outputs
        assert out["twr_cyc_opt"] <= out["twr_cyc_best"] * (1 + 1e-6)
        assert out["apex_height_error"] < 5e-3
    curves = fm.curves()
    for c in curves.values():
        assert np.all(np.diff(c["opt"]) > 0)  # higher hops cost more
    # a looser thrust limit can only help (the feasible sets nest)
    assert np.all(curves[1.5]["opt"] <= curves[1.0]["opt"] * (1 + 1e-6))


@pytest.mark.slow
def test_optimal_climb_beats_the_constant_alpha_climb():
    (row,) = climb_comparison("R1", 1.0, 3.0, hops=(3,))
    assert row["c1_status"] == "ok" and row["opt_status"] == "ok"
    assert row["opt_twr_cyc"] < row["c1_twr_cyc"]
    assert row["opt_apex_heights"][-1] == pytest.approx(3.0, abs=1e-6)
    assert row["opt_apex_error"] < 5e-3


@pytest.mark.slow
def test_frontier_map_command_writes_its_files(tmp_path):
    from mhrtrajopt.cli import main

    out = tmp_path / "frontier"
    rc = main(["map", "frontier", "--grid", "1,1.5/120", "--workers", "1", "--no-progress", "--out", str(out),
               "--no-cache"])
    assert rc == 0
    header = (out / "frontier.csv").read_text().splitlines()[0].split(",")
    assert {"alpha_max [-]", "height [m]", "twr_cyc_opt [-]", "twr_cyc_best [-]", "saving_pct [%]"} <= set(header)
    assert (out / "frontier.png").stat().st_size > 0


def test_frontier_grid_errors_name_the_format():
    from mhrtrajopt.studies.maps import run_map

    with pytest.raises(ValueError, match="HEIGHTS/ALPHAS"):
        run_map("frontier", grid="1,2,3", workers=1)
    with pytest.raises(ValueError, match="ideal-motors"):
        run_map("frontier", grid="1/100", ideal_motors=True, workers=1)


class _SwallowingOptimizer:
    """Stands in for HopOptimizer: its first solve is hit by a Ctrl-C that the solver swallows (as IPOPT in CasADi
    does, returning a failure status), later solves succeed."""

    def __init__(self):
        self.calls = 0
        self.problem = self

    def with_values(self, **values):
        return self

    def solve(self, problem, initial_guess=None, warm_start=False):
        from mhrtrajopt.errors import OCPFailure

        self.calls += 1
        if self.calls == 1:
            try:
                signal.raise_signal(signal.SIGINT)
            except KeyboardInterrupt:
                pass  # swallowed inside the solver
            raise OCPFailure("IPOPT stopped with status NonIpopt_Exception_Thrown after 3 iterations")
        return types.SimpleNamespace(twr_cyc=0.3, metrics={"alpha_r": [0.6], "electrical_energy": 1.0},
                                     verification={"max_apex_height_error": 0.0}, solver_stats={"iterations": 9})


class _StubFrontier(FrontierSolve):
    def setup(self):
        self._opt = _SwallowingOptimizer()


def test_an_interrupted_frontier_solve_is_neither_retried_nor_recorded(tmp_path):
    from mhrtrajopt.model import R1

    kind = _StubFrontier(R1, compare=False)
    with pytest.raises(KeyboardInterrupt):
        run_sweep([{"alpha_max": 1.0, "height": h} for h in (1.0, 2.0)], kind, workers=1, cache_dir=tmp_path / "c",
                  progress=False)
    assert kind._opt.calls == 1  # stopped at once, not retried from a cold start
    assert not list((tmp_path / "c").rglob("*.json"))


@pytest.mark.slow
def test_ctrl_c_during_a_parallel_frontier_stops_it_with_exit_130(tmp_path):
    """The interrupt lands inside IPOPT in the workers: no case is recorded as failed, the map stops, exit 130."""
    out = tmp_path / "frontier"
    cmd = [sys.executable, "-m", "mhrtrajopt", "map", "frontier", "--grid", "1,1.5,2,3/120,150", "--workers", "2",
           "--no-progress", "--out", str(out)]
    env = {**os.environ, "PYTHONPATH": str(REPO), "MPLBACKEND": "Agg", "OMP_NUM_THREADS": "1"}
    proc = subprocess.Popen(cmd, env=env, start_new_session=True, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)
    try:
        deadline = time.monotonic() + 300
        while not list((out / "cache").rglob("*.json")):
            assert proc.poll() is None, proc.communicate()
            assert time.monotonic() < deadline, "no case finished"
            time.sleep(0.1)
        os.killpg(proc.pid, signal.SIGINT)  # Ctrl-C in a terminal: the whole group
        try:
            _, err = proc.communicate(timeout=60)
        except subprocess.TimeoutExpired:
            pytest.fail("the map did not stop within 60 s of the interrupt")
    finally:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(proc.pid, signal.SIGKILL)
    assert proc.returncode == 130, err
    assert "Traceback" not in err and "interrupted" in err
    entries = [json.loads(p.read_text()) for p in (out / "cache").rglob("*.json")]
    assert 1 <= len(entries) < 8  # it stopped: the cases in progress were dropped
    assert {e["status"] for e in entries} == {"ok"}
    assert not (out / "frontier.csv").exists()
