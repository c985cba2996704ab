"""The optimal frontier and the optimal climb against prescribed strategies."""

import numpy as np
import pytest

from mhrtrajopt.analysis.frontier import climb_comparison, frontier_map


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
    assert {"alpha_max", "height", "twr_cyc_opt", "twr_cyc_best", "saving_pct"} <= set(header)
    assert (out / "frontier.png").stat().st_size > 0


def test_frontier_grid_errors_name_the_format():
    from mhrtrajopt.analysis.maps import run_map

    with pytest.raises(ValueError, match="HEIGHTS/ALPHAS"):
        run_map("frontier", grid="1,2,3", workers=1)
    with pytest.raises(ValueError, match="ideal-motors"):
        run_map("frontier", grid="1/100", ideal_motors=True, workers=1)
