"""The optimum beside the prescribed strategies: ranked on the optimised objective, TWR_cyc beside it."""

import dataclasses
import types

import numpy as np
import pytest

from mhrtrajopt.model import R1
from mhrtrajopt.ocp import HopProblem, solve
from mhrtrajopt.ocp.compare import OptimumMetrics, StrategyComparison, StrategyRow, compare_with_strategies


def _stand_in(problem, **metrics):
    base = {"twr_cyc": 0.18, "alpha_r": [0.3], "electrical_energy": 40.0, "impulse": 1.2, "mean_power": 40.0}
    return types.SimpleNamespace(problem=problem, metrics={**base, **metrics})


def test_c3_at_the_thrust_limit_is_not_refused_by_a_rounding_of_the_limit():
    # rebuilding the motors from alpha_max = 1.46 gives a robot whose own limit is an ulp lower; C3 at
    # alpha_p = 1.46 was refused with "alpha_p = 146 % ... must lie in [0, 146] %"
    assert R1.with_alpha_max(1.46).alpha_max < 1.46
    cmp = compare_with_strategies(_stand_in(HopProblem(kind="periodic", robot=R1, height=1.0, alpha_max=1.46)),
                                  c3_alphas=())
    c3 = [r for r in cmp.rows if r.criterion == "C3"]
    assert len(c3) == 1 and c3[0].status == "ok", c3
    assert c3[0].alpha_p == pytest.approx(1.46, rel=1e-12)


@pytest.mark.slow
def test_an_energy_optimum_is_compared_on_energy_with_twr_cyc_beside_it():
    sol = solve(HopProblem(kind="periodic", robot=R1, height=2.0, objective="electrical_energy"))
    cmp = compare_with_strategies(sol)
    ok = cmp.ok_rows
    assert cmp.objective == "electrical_energy"
    assert cmp.best is min(ok, key=lambda r: r.electrical_energy)
    assert cmp.best_twr_cyc is min(ok, key=lambda r: r.twr_cyc)
    # the optimum needs no more of the energy it minimised than any strategy
    assert all(sol.metrics["electrical_energy"] <= r.electrical_energy * (1 + 1e-6) for r in ok)
    expected = 100 * (1 - sol.metrics["electrical_energy"] / cmp.best.electrical_energy)
    assert cmp.saving_vs_best_pct == pytest.approx(expected, rel=1e-12) and expected > 0
    assert cmp.twr_cyc_saving_vs_best_pct == pytest.approx(
        100 * (1 - sol.twr_cyc / cmp.best_twr_cyc.twr_cyc), rel=1e-12)
    for r in ok:  # mean power = energy / hop time, from the strategy's own hop
        assert r.mean_power == pytest.approx(r.electrical_energy / (r.impulse / (r.twr_cyc * R1.weight)), rel=1e-9)


def test_the_comparison_figure_shows_the_optimised_metric_and_twr_cyc():
    from mhrtrajopt.io import pyplot
    from mhrtrajopt.ocp.solve_file import plot_comparison

    row = StrategyRow(criterion="C1", alpha_p=0.6, on_time=None, alpha_r=0.55, status="ok", twr_cyc=0.2,
                      electrical_energy=58.0, impulse=2.1, mean_power=41.0)
    cmp = StrategyComparison(objective="electrical_energy", height=2.0, alpha_max=1.46, rows=(row,),
                             optimal=OptimumMetrics(twr_cyc=0.21, alpha_r=0.5, electrical_energy=53.0, impulse=2.0,
                                                    mean_power=38.0))
    fig = plot_comparison(cmp)
    try:
        labels = [ax.get_ylabel() for ax in fig.axes]
        assert labels == ["electrical energy per hop [J] (optimised)", "TWR_cyc [%]"]
        heights = [p.get_height() for p in fig.axes[0].patches]
        np.testing.assert_allclose(heights, [58.0, 53.0])
    finally:
        pyplot().close(fig)
    fig = plot_comparison(dataclasses.replace(cmp, objective="twr_cyc"))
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
    text = curve.to_csv()
    assert "verification_failed" in text
    # units in the header: the objective's SI unit (electrical energy: J), [-] for ratios and counts
    assert text.splitlines()[0] == ("height [m],status,objective [J],twr_cyc [-],alpha_r [-],electrical_energy [J],"
                                    "impulse [N s],mean_power [W],iterations [-],t_wall_ipopt [s],warm_start,"
                                    "apex_height_error [m],reason")


# ---- the comparison as typed, frozen records (issue 14, item 5) and its CSV with units (item 2) ----------
@pytest.fixture(scope="module")
def stand_in_comparison():
    """The strategies at R1's 1 m hop beside made-up optimum metrics (no NLP solve needed)."""
    return compare_with_strategies(_stand_in(HopProblem(kind="periodic", robot=R1, height=1.0)), c3_alphas=(0.8,))


def test_the_comparison_is_frozen_typed_and_round_trips_into_json(stand_in_comparison):
    import json

    cmp = stand_in_comparison
    assert isinstance(cmp, StrategyComparison) and all(isinstance(r, StrategyRow) for r in cmp.rows)
    assert isinstance(cmp.optimal, OptimumMetrics) and cmp.best in cmp.ok_rows
    for obj, name in ((cmp, "objective"), (cmp.rows[0], "twr_cyc"), (cmp.optimal, "twr_cyc")):
        with pytest.raises(dataclasses.FrozenInstanceError):
            setattr(obj, name, 0.0)
    data = json.loads(json.dumps(cmp.to_dict(), allow_nan=False))  # JSON-safe: nan is None
    assert list(data) == ["height", "alpha_max", "objective", "rows", "best", "best_twr_cyc", "optimal",
                          "saving_vs_best_pct", "twr_cyc_saving_vs_best_pct"]
    assert data["rows"] == [r.to_dict() for r in cmp.rows] and data["best"] == cmp.best.to_dict()
    assert data["optimal"] == {"twr_cyc": 0.18, "alpha_r": 0.3, "electrical_energy": 40.0, "impulse": 1.2,
                               "mean_power": 40.0}
    assert data["saving_vs_best_pct"] == pytest.approx(100 * (1 - 0.18 / cmp.best.twr_cyc), rel=1e-12)
    assert repr(cmp).startswith("StrategyComparison(objective='twr_cyc', rows=<") and "\n" not in repr(cmp)
    assert repr(cmp.rows[0]).startswith("StrategyRow(criterion='C1', alpha_p=")
    assert cmp.best.metric("twr_cyc") == cmp.best.twr_cyc
    with pytest.raises(KeyError, match="no metric 'speed'; metrics: twr_cyc, impulse"):
        cmp.best.metric("speed")


def test_a_kind_without_strategies_gives_its_note_in_the_same_file_as_before():
    cmp = StrategyComparison(objective="twr_cyc", note="no prescribed-strategy counterpart for kind = 'chain'")
    assert cmp.to_dict() == {"rows": [], "objective": "twr_cyc",
                             "note": "no prescribed-strategy counterpart for kind = 'chain'"}


def test_the_comparison_csv_carries_units_and_reads_as_floats(stand_in_comparison):
    import io

    pd = pytest.importorskip("pandas")
    from mhrtrajopt.ocp.solve_file import comparison_csv

    cmp = stand_in_comparison
    text = comparison_csv(cmp)
    assert text.splitlines()[0] == ("criterion,alpha_p [-],on_time [s],alpha_r [-],twr_cyc [-],electrical_energy [J],"
                                    "impulse [N s],mean_power [W],status,reason")
    frame = pd.read_csv(io.StringIO(text))
    for col in ("alpha_p [-]", "on_time [s]", "alpha_r [-]", "twr_cyc [-]", "electrical_energy [J]",
                "impulse [N s]", "mean_power [W]"):
        assert frame[col].dtype == float, col
    np.testing.assert_allclose(frame["twr_cyc [-]"], [r.twr_cyc for r in cmp.rows], rtol=1e-9)
    assert frame["criterion"].tolist() == [r.criterion for r in cmp.rows]
