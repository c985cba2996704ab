"""Results in a notebook (issue 14): short reprs, HTML tables, JSON-safe dictionaries, tidy tables, CSV floats."""

import csv
import io
import json
import math

import numpy as np
import pytest

from mhrtrajopt.display import summary, to_dataframe, with_units
from mhrtrajopt.io import csv_text, to_jsonable
from mhrtrajopt.model import R1
from mhrtrajopt.ocp import HopProblem, solve
from mhrtrajopt.sim.results import LEDGER_KEYS, TIME_SERIES_KEYS, HopMetrics
from mhrtrajopt.sim.simulator import simulate
from mhrtrajopt.sim.strategies import Criterion, make_strategy


@pytest.fixture(scope="module")
def sim3():
    return simulate(R1, make_strategy(Criterion.C1, R1, alpha_p=0.6), 1.0, hops=3)


@pytest.fixture(scope="module")
def optimum():
    prob = HopProblem(kind="periodic", robot=R1, height=1.0)
    return solve(prob)


def test_a_three_hop_simulation_summarises_itself_in_one_short_line(sim3):
    # the issue: repr of a 3-hop simulation was 366,873 characters
    text = repr(sim3)
    assert len(text) < 300 and "\n" not in text
    assert "hops=3" in text and "termination='completed'" in text and "ok=True" in text
    for hop in sim3.hops:
        assert len(repr(hop)) < 200 and f"index={hop.index}" in repr(hop)
        for ph in hop.phases:
            assert len(repr(ph)) < 120 and ph.phase in repr(ph)


def test_every_to_dict_is_strict_json(sim3, optimum):
    for obj in (sim3, sim3.hops[0], sim3.hops[0].phases[1], optimum):
        text = json.dumps(obj.to_dict(), allow_nan=False)  # no ndarray, numpy scalar, enum or NaN left
        assert json.loads(text)
    assert json.loads(json.dumps(sim3.to_dict()))["hops"][0]["h_r"] == pytest.approx(sim3.hops[0].h_r, rel=1e-15)


def test_html_table_has_a_row_per_hop_and_units_in_the_header(sim3, optimum):
    page = sim3._repr_html_()
    assert page.count("<tr>") == 1 + len(sim3.hops)
    assert "<th>h_r [m]</th>" in page and "<th>electrical_energy [J]</th>" in page
    page = optimum._repr_html_()
    assert page.count("<tr>") == 1 + len(optimum.hops) and "solved" in page


def test_a_simulated_and_an_optimised_hop_give_the_same_metrics_type(sim3, optimum):
    sim_m, opt_m = sim3.hops[0].metrics(), optimum.hop_metrics()[0]
    assert isinstance(sim_m, HopMetrics) and isinstance(opt_m, HopMetrics)
    assert set(sim_m.to_dict()) == set(opt_m.to_dict())
    assert sim_m.twr_cyc == sim3.hops[0].twr_cyc and sim_m.h_r == sim3.hops[0].h_r
    assert opt_m.twr_cyc == pytest.approx(optimum.metrics["twr_cyc_per_hop"][0], rel=1e-15)
    # the ledger terms are in the record, and they close as the ledger says
    rec = sim_m.to_dict()
    gain = sum(rec[k] for k in ("E_d", "E_s", "E_r")) - sum(rec[k] for k in LEDGER_KEYS[3:])
    led = sim3.hops[0].ledger
    assert gain == pytest.approx(led.LE_end - led.LE_start, abs=1e-6)
    # an optimised hop's duration fields are its phase lengths
    assert opt_m.t_stance == pytest.approx(optimum.phase("stance").duration, rel=1e-15)


def test_records_are_tidy_and_the_dataframe_carries_units(sim3):
    records = sim3.to_records()
    assert [r["hop"] for r in records] == [0, 1, 2]
    assert all(isinstance(v, (int, float)) for r in records for v in r.values())
    samples = sim3.hops[0].phases[0].to_records()
    assert len(samples) == sim3.hops[0].phases[0].t.size and samples[0]["phase"] == "drop"
    pd = pytest.importorskip("pandas")
    frame = sim3.to_dataframe()
    assert isinstance(frame, pd.DataFrame) and len(frame) == 3
    assert frame.attrs["units"]["h_r"] == "m" and frame.attrs["units"]["twr_cyc"] == "-"
    assert frame["h_r"].iloc[0] == sim3.hops[0].h_r


def test_to_dataframe_without_pandas_names_the_extra(monkeypatch):
    import builtins

    real = builtins.__import__

    def no_pandas(name, *args, **kwargs):
        if name == "pandas":
            raise ModuleNotFoundError("No module named 'pandas'")
        return real(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", no_pandas)
    with pytest.raises(ModuleNotFoundError, match=r"mhrtrajopt\[notebook\]"):
        to_dataframe([{"a": 1.0}], what="X")


def test_csv_floats_are_written_as_floats_and_headers_carry_units(sim3, optimum):
    # the issue: exact zeros written as "0" made pandas infer int64
    text = csv_text(["a", "b"], [[0.0, 2.0], [np.float64(1.0), 1e-12], [3, math.nan]])
    assert text.splitlines() == ["a,b", "0.0,2.0", "1.0,1e-12", "3,"]
    header = sim3.time_series_csv().splitlines()[0].split(",")
    assert header == ["hop", "phase", *with_units((*TIME_SERIES_KEYS, "Fx", "Fy"))]
    assert "t [s]" in header and "U1 [N]" in header and "omega [rad/s]" in header
    rows = list(csv.reader(io.StringIO(sim3.time_series_csv())))[1:]
    drop = [r for r in rows if r[1] == "drop"][0]
    assert all("." in c or "e" in c for c in drop[2:13])  # every float cell, zeros included, reads as a float
    # phase_csv takes (phase, hop) like phase(name, hop)
    assert optimum.phase_csv("stance") == optimum.phase_csv("stance", 0) == optimum.phase("stance").csv()
    assert optimum.phase_csv("stance").splitlines()[0].endswith("Fx [N],Fy [N]")


def test_summary_and_jsonable_helpers():
    assert summary("X", {"a": 1.23456789, "b": np.zeros((3, 2)), "c": list(range(10))}) == \
        "X(a=1.23457, b=array(3, 2), c=[0, 1, 2, ... 10 items])"
    assert to_jsonable({"a": np.arange(2), "b": {1, 2} and frozenset(), "c": np.float64("nan")}) == \
        {"a": [0, 1], "b": [], "c": None}


def test_every_result_class_summarises_itself():
    """Each result type of the toolbox has the compact summary, not the generated dataclass repr of every array."""
    import dataclasses

    from mhrtrajopt.studies.calibration import CalibrationResult
    from mhrtrajopt.studies.compare import CompareResult
    from mhrtrajopt.studies.frontier import FrontierMap
    from mhrtrajopt.studies.maps import CriticalMap, EquilibriumMap, MapResult
    from mhrtrajopt.paper.state import ReproduceResult
    from mhrtrajopt.sweep.records import SweepResult
    from mhrtrajopt.control.impact_map import ImpactMap
    from mhrtrajopt.control.mission import MissionResult
    from mhrtrajopt.control.design_result import ControlDesignReport
    from mhrtrajopt.control.robustness import RobustnessReport
    from mhrtrajopt.control.shaping import ShapingReport
    from mhrtrajopt.design.sizing import DesignReport
    from mhrtrajopt.display import compact_repr
    from mhrtrajopt.ocp.continuation import EfficiencyCurve

    from mhrtrajopt.design import tables
    from mhrtrajopt.design.sizing import StrokePoint
    from mhrtrajopt.ocp import compare, verify

    typed = [getattr(m, n) for m, names in ((verify, ("Verification", "VerificationCheck", "HopVerification",
                                                      "ConstraintCheck", "DenseViolation", "PathPoint")),
                                            (compare, ("StrategyComparison", "StrategyRow", "OptimumMetrics")),
                                            (tables, tables.__all__)) for n in names]
    for cls in (CalibrationResult, CompareResult, FrontierMap, CriticalMap, EquilibriumMap, MapResult, ReproduceResult,
                SweepResult, ImpactMap, MissionResult, ControlDesignReport, RobustnessReport, ShapingReport,
                DesignReport, EfficiencyCurve, StrokePoint, *typed):
        assert dataclasses.is_dataclass(cls) and cls.__repr__ is compact_repr, cls


def test_compact_repr_shows_scalars_and_sizes_only():
    import dataclasses

    from mhrtrajopt.display import compact_repr

    @dataclasses.dataclass(frozen=True)
    class Big:
        name: str
        value: float
        grid: np.ndarray
        rows: tuple
        table: dict
        hidden: np.ndarray = dataclasses.field(repr=False, default=None)
        __repr__ = compact_repr

    big = Big("x", 0.5, np.zeros((100, 100)), tuple(range(1000)), {i: i for i in range(50)}, np.ones(10))
    assert repr(big) == "Big(name='x', value=0.5, grid=array(100, 100), rows=<1000 items>, table=<50 entries>)"


def test_csv_headers_read_units_from_the_table_or_a_unit_suffix():
    # the convention of every CSV the toolbox writes: name [unit], [-] for ratios and counts
    assert with_units(["t", "twr_cyc", "status"]) == ["t [s]", "twr_cyc [-]", "status"]
    assert with_units(["h", "x"], {"h": "m"}) == ["h [m]", "x"]  # only the mapping given
    # the JSON files' unit-suffixed keys: the longest suffix wins, a name in the table first (R_m is a ratio)
    assert with_units(["hop_height_m", "touchdown_speed_m_s", "threshold_m_per_s", "alpha_p_pct", "P_cr_N",
                       "k_drag_Ns2_per_m2", "body_load_g", "R_m", "band_strain", "violations", "_m"],
                      suffixes=True) == ["hop_height [m]", "touchdown_speed [m/s]", "threshold [m/s]", "alpha_p [%]",
                                         "P_cr [N]", "k_drag [N s^2/m^2]", "body_load [g]", "R_m [-]",
                                         "band_strain [-]", "violations", "_m"]
    assert with_units(["hop_height_m"]) == ["hop_height_m"]  # suffixes only when asked
