"""The optimum beside the prescribed strategies: ranked on the optimised objective, TWR_cyc beside it."""

import types

import numpy as np
import pytest

from mhrtrajopt.model import R1
from mhrtrajopt.ocp import HopProblem, solve
from mhrtrajopt.ocp.compare import compare_with_strategies


def _stand_in(problem, **metrics):
    base = {"twr_cyc": 0.18, "alpha_r": [0.3], "electrical_energy": 40.0, "impulse": 1.2, "mean_power": 40.0}
    return types.SimpleNamespace(problem=problem, metrics={**base, **metrics})


def test_c3_at_the_thrust_limit_is_not_refused_by_a_rounding_of_the_limit():
    # rebuilding the motors from alpha_max = 1.46 gives a robot whose own limit is an ulp lower; C3 at
    # alpha_p = 1.46 was refused with "alpha_p = 146 % ... must lie in [0, 146] %"
    assert R1.with_alpha_max(1.46).alpha_max < 1.46
    cmp = compare_with_strategies(_stand_in(HopProblem(kind="periodic", robot=R1, height=1.0, alpha_max=1.46)),
                                  c3_alphas=())
    c3 = [r for r in cmp["rows"] if r["criterion"] == "C3"]
    assert len(c3) == 1 and c3[0]["status"] == "ok", c3
    assert c3[0]["alpha_p"] == pytest.approx(1.46, rel=1e-12)


@pytest.mark.slow
def test_an_energy_optimum_is_compared_on_energy_with_twr_cyc_beside_it():
    sol = solve(HopProblem(kind="periodic", robot=R1, height=2.0, objective="electrical_energy"))
    cmp = compare_with_strategies(sol)
    ok = [r for r in cmp["rows"] if r["status"] == "ok"]
    assert cmp["objective"] == "electrical_energy"
    assert cmp["best"] is min(ok, key=lambda r: r["electrical_energy"])
    assert cmp["best_twr_cyc"] is min(ok, key=lambda r: r["twr_cyc"])
    # the optimum needs no more of the energy it minimised than any strategy
    assert all(sol.metrics["electrical_energy"] <= r["electrical_energy"] * (1 + 1e-6) for r in ok)
    expected = 100 * (1 - sol.metrics["electrical_energy"] / cmp["best"]["electrical_energy"])
    assert cmp["saving_vs_best_pct"] == pytest.approx(expected, rel=1e-12) and expected > 0
    assert cmp["twr_cyc_saving_vs_best_pct"] == pytest.approx(
        100 * (1 - sol.twr_cyc / cmp["best_twr_cyc"]["twr_cyc"]), rel=1e-12)
    for r in ok:  # mean power = energy / hop time, from the strategy's own hop
        assert r["mean_power"] == pytest.approx(r["electrical_energy"] / (r["impulse"] / (r["twr_cyc"] * R1.weight)),
                                                rel=1e-9)


def test_the_comparison_figure_shows_the_optimised_metric_and_twr_cyc():
    from mhrtrajopt.io import pyplot
    from mhrtrajopt.ocp.solve_file import plot_comparison

    row = {"criterion": "C1", "alpha_p": 0.6, "status": "ok", "twr_cyc": 0.2, "electrical_energy": 58.0,
           "impulse": 2.1, "mean_power": 41.0}
    cmp = {"objective": "electrical_energy", "height": 2.0, "alpha_max": 1.46, "rows": [row],
           "optimal": {"twr_cyc": 0.21, "electrical_energy": 53.0, "impulse": 2.0, "mean_power": 38.0}}
    fig = plot_comparison(cmp)
    try:
        labels = [ax.get_ylabel() for ax in fig.axes]
        assert labels == ["electrical energy per hop [J] (optimised)", "TWR_cyc [%]"]
        heights = [p.get_height() for p in fig.axes[0].patches]
        np.testing.assert_allclose(heights, [58.0, 53.0])
    finally:
        pyplot().close(fig)
    fig = plot_comparison({**cmp, "objective": "twr_cyc"})
    try:
        assert [ax.get_ylabel() for ax in fig.axes] == ["TWR_cyc [%] (optimised)"]
    finally:
        pyplot().close(fig)


def test_the_efficiency_curve_plots_the_objective_and_marks_failed_verification():
    from mhrtrajopt.io import pyplot
    from mhrtrajopt.ocp.continuation import EfficiencyCurve

    prob = HopProblem(kind="periodic", robot=R1, height=1.0, objective="electrical_energy")
    rows = ({"height": 1.0, "status": "solved", "objective": 40.0, "twr_cyc": 0.18, "electrical_energy": 40.0},
            {"height": 2.0, "status": "verification_failed", "objective": 53.0, "twr_cyc": 0.21,
             "electrical_energy": 53.0},
            {"height": 9.0, "status": "failed", "objective": np.nan, "twr_cyc": np.nan})
    curve = EfficiencyCurve(problem=prob, rows=rows)
    assert not curve.all_solved
    fig = curve.plot()
    try:
        assert [ax.get_ylabel() for ax in fig.axes] == ["electrical energy per hop [J] (optimised)", "TWR_cyc [%]"]
        legend = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
        assert legend == ["optimal schedule", "optimum that failed verification"]
    finally:
        pyplot().close(fig)
    assert "verification_failed" in curve.to_csv()
