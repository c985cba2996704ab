"""Strategy comparisons: the prescribed-TWR table (Fig. 3), the height-ratio map and steady curves (Fig. 7)."""

import csv
import json

import pytest

from mhrtrajopt.studies.compare import (
    ALPHA_R_STAR,
    height_ratio_map,
    prescribed_twr_table,
    run_compare,
    steady_curves,
)
from mhrtrajopt.steady.steady_state import find_steady_state
from mhrtrajopt.model import R1


def test_higher_prescribed_twr_for_less_of_the_rebound_is_cheaper_at_1_m():
    # the paper's Fig. 3 finding between 1 and 4 m: alpha_r* and TWR_cyc fall as alpha_p rises (C3 on-time
    # tuned for the height), and C1 (thrust over the whole rebound) has the largest TWR_cyc
    rows = prescribed_twr_table(R1, robot_label="R1", heights=(1.0,), alpha_p_values=(ALPHA_R_STAR, 0.9, 1.25, 4.0))
    assert [r["status"] for r in rows] == ["ok"] * 4
    assert [r["criterion"] for r in rows] == ["C1", "C3", "C3", "C3"]
    alpha_r = [r["alpha_r_pct"] for r in rows]
    twr = [r["twr_cyc_pct"] for r in rows]
    assert all(b < a for a, b in zip(alpha_r, alpha_r[1:])), alpha_r
    assert all(b < a for a, b in zip(twr, twr[1:])), twr
    on_times = [r["on_time_s"] for r in rows[1:]]
    assert all(b < a for a, b in zip(on_times, on_times[1:])), on_times
    assert all(abs(r["delta_rd"] - 1.0) < 1e-5 for r in rows)
    # the C1 entry is the steady state of the finder
    ss = find_steady_state(R1, 1.0, "C1")
    assert rows[0]["alpha_p_pct"] == pytest.approx(100 * ss.alpha_p, rel=1e-6)


def test_values_above_alpha_max_use_a_raised_thrust_limit_and_say_so():
    rows = prescribed_twr_table(R1, heights=(1.0,), alpha_p_values=(1.25, 2.0))
    ok, raised = rows
    assert not ok["thrust_limit_raised"] and ok["thrust_max_per_motor_N"] == R1.thrust_max_per_motor
    assert raised["thrust_limit_raised"] and raised["robot_alpha_max_pct"] == pytest.approx(200.0)
    assert raised["tau_motor_s"] == R1.tau_motor and raised["b_stance_Ns_per_m"] == R1.b_stance
    with pytest.raises(ValueError, match="valid entries are 'alpha_r\\*' or a number > 0"):
        prescribed_twr_table(R1, heights=(1.0,), alpha_p_values=("alpha_r",))


def test_unreachable_entries_are_reported_in_the_row():
    (row,) = prescribed_twr_table(R1, heights=(4.0,), alpha_p_values=(0.6,))
    assert row["status"].startswith("unreachable: height 4 m cannot be held with C3 at alpha_p = 60 %")
    assert row["alpha_r_pct"] is None and row["alpha_p_pct"] == pytest.approx(60.0)


def test_height_ratio_map_rises_with_thrust_and_crosses_one_at_the_steady_state():
    ss = find_steady_state(R1, 1.0, "C1")
    rows = height_ratio_map(R1, criteria=("C1",), alpha_p=(0.0, 0.5, 0.7, 0.9), heights=(1.0,))
    deltas = [r["delta_rd"] for r in rows]
    assert all(b > a for a, b in zip(deltas, deltas[1:])), deltas
    below = max(r["alpha_p_pct"] for r in rows if r["delta_rd"] < 1)
    above = min(r["alpha_p_pct"] for r in rows if r["delta_rd"] > 1)
    assert below < 100 * ss.alpha_p < above
    assert rows[0]["alpha_r_pct"] == 0.0 and rows[0]["criterion"] == "C1" and rows[0]["h_d_m"] == 1.0
    with pytest.raises(ValueError, match="criterion C3 has no alpha_p-only map; valid: C1, C2"):
        height_ratio_map(R1, criteria=("C3",), alpha_p=(0.5,), heights=(1.0,))


def test_steady_curves_order_the_strategies_like_the_paper():
    # the paper's Fig. 7b: at a given height C1 needs the largest TWR_cyc, C2 less, C3 at high alpha_p least
    rows = steady_curves(R1, heights=(1.5,), c3_alpha_p=(1.25,))
    twr = {r["criterion"]: r["twr_cyc_pct"] for r in rows}
    assert twr["C1"] > twr["C2"] > twr["C3"]
    assert all(r["status"] == "ok" and r["twr_cyc_pct"] < r["alpha_r_pct"] for r in rows)


@pytest.mark.slow
def test_run_compare_writes_tables_figures_and_inputs(tmp_path):
    res = run_compare(R1, robot_label="R1", heights=(1.0,), alpha_p_values=(ALPHA_R_STAR, 2.0),
                      map_alpha_p=(0.0, 0.6, 0.9), map_heights=(0.5, 1.0, 2.0), curve_heights=(1.0, 2.0))
    assert any("raised" in note for note in res.notes)
    paths = res.save(tmp_path / "cmp")
    for key in ("fig3_png", "fig7a_png", "fig7b_png"):
        assert paths[key].stat().st_size > 10_000
    with paths["fig3_csv"].open() as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == 2
    for col in ("robot", "criterion", "height [m]", "alpha_p [%]", "tau_motor [s]", "thrust_limit_raised", "status"):
        assert col in rows[0]
    with paths["fig7a_csv"].open() as fh:
        assert len(list(csv.DictReader(fh))) == 2 * 3 * 3
    data = json.loads(paths["json"].read_text())
    assert data["inputs"]["robot"] == R1.to_dict() and "version" in data["inputs"]
    assert len(data["experiments"]) == 11
    assert not list((tmp_path / "cmp").glob(".*tmp"))


def test_grids_are_checked_up_front_naming_the_caller_s_option():
    from mhrtrajopt.studies.compare import check_compare_inputs
    from mhrtrajopt.errors import InvalidInput

    good = dict(heights=(1.0,), alpha_p_values=(ALPHA_R_STAR, 0.8), map_alpha_p=(0.0, 0.5),
                map_heights=(0.5, 1.0), curve_heights=(1.0,))
    checked = check_compare_inputs(R1, **good)
    assert checked["alpha_p_values"] == (ALPHA_R_STAR, 0.8) and checked["map_alpha_p"] == [0.0, 0.5]
    only_c1 = check_compare_inputs(R1, **{**good, "alpha_p_values": (ALPHA_R_STAR,)})  # no prescribed value
    assert only_c1["alpha_p_values"] == (ALPHA_R_STAR,)
    assert checked["map_heights"] == [0.5, 1.0]
    with pytest.raises(InvalidInput, match=r"map_heights has 1 value \(1 m\): it needs at least 2"):
        check_compare_inputs(R1, **{**good, "map_heights": (1.0,)})
    with pytest.raises(InvalidInput, match=r"--map-heights has 1 value"):
        check_compare_inputs(R1, **{**good, "map_heights": (1.0,)}, names={"map_heights": "--map-heights"})
    with pytest.raises(InvalidInput, match=r"map_alpha_p reaches alpha_p = 150 %, above the robot's alpha_max = 146.3 %"):
        check_compare_inputs(R1, **{**good, "map_alpha_p": (0.0, 1.5)})
    with pytest.raises(InvalidInput, match="alpha_p_values entry 'alpha_r' is not allowed"):
        check_compare_inputs(R1, **{**good, "alpha_p_values": ("alpha_r",)})
    with pytest.raises(InvalidInput, match="alpha_p_values has no entry"):
        check_compare_inputs(R1, **{**good, "alpha_p_values": ()})
    # run_compare checks them before any work (it used to compute everything, then crash while plotting)
    with pytest.raises(InvalidInput, match="map_heights has 1 value"):
        run_compare(R1, **{**good, "map_heights": (1.0,)})
