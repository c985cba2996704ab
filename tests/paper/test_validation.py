"""Tests for mhrtrajopt.paper.validation (leave-one-out, sensitivity), the row evaluators and the prescribed
climbs, and for the fitted / held-out labels of the reproduce table."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mhrtrajopt.studies.calibration import ModelPoint, load_experiments
from mhrtrajopt.paper.validation import (
    SENSITIVITY_PARAMETERS,
    HeldOutRow,
    leave_one_out,
    linear_fix,
    perturbed_robots,
    sensitivities,
)
from mhrtrajopt.model.parameters import PRESETS


# --------------------------------------------------------------------------
# leave-one-out on a synthetic calibration problem (linear least squares)
# --------------------------------------------------------------------------
def _problem(seed: int = 3):
    rng = np.random.default_rng(seed)
    x = np.linspace(0.0, 2.0, 9)
    A = np.column_stack([np.ones_like(x), x, x**2])
    y = A @ np.array([0.5, -1.0, 0.3]) + 0.05 * rng.standard_normal(x.size)
    return A, y


def test_loo_prediction_equals_the_refit_prediction_and_the_hat_matrix_formula() -> None:
    A, y = _problem()

    def fit(kept):
        idx = list(kept)
        return np.linalg.lstsq(A[idx], y[idx], rcond=None)[0]

    def predict(beta, i):
        return float(A[i] @ beta)

    out = leave_one_out(len(y), fit, predict)
    assert len(out) == len(y)
    H = A @ np.linalg.solve(A.T @ A, A.T)
    resid = y - H @ y
    for i, (beta, pred) in enumerate(out):
        # the held-out prediction is the refit without i (done by hand here)...
        keep = [j for j in range(len(y)) if j != i]
        beta_i = np.linalg.lstsq(A[keep], y[keep], rcond=None)[0]
        assert np.allclose(beta, beta_i, rtol=0, atol=1e-12)
        assert pred == pytest.approx(float(A[i] @ beta_i), abs=1e-12)
        # ...and the closed form of linear leave-one-out: y_i - e_i / (1 - h_ii)
        assert pred == pytest.approx(y[i] - resid[i] / (1.0 - H[i, i]), abs=1e-10)
        # a held-out prediction is never closer than the in-sample fit (for least squares)
        assert abs(y[i] - pred) >= abs(resid[i]) - 1e-12


def test_loo_never_shows_the_fit_its_own_row() -> None:
    seen = []

    def fit(kept):
        seen.append(kept)
        return kept

    out = leave_one_out(4, fit, lambda kept, i: i in kept)
    assert [p for _, p in out] == [False] * 4
    assert seen == [(1, 2, 3), (0, 2, 3), (0, 1, 3), (0, 1, 2)]
    with pytest.raises(ValueError, match="at least 2"):
        leave_one_out(1, fit, lambda k, i: None)


def test_held_out_row_metrics_and_labels() -> None:
    row = next(r for r in load_experiments("R2") if r.criterion.value == "C3")
    pred = ModelPoint(0.7, row.alpha_r + 2 * row.alpha_r_sd, row.twr_cyc, 0.2, "ok")
    ins = ModelPoint(1.0, row.alpha_r, row.twr_cyc, 0.2, "ok")
    h = HeldOutRow("R2", row, {"b_stance": 1.0}, True, 3, pred, ins)
    m = h.metrics()
    # a C3 row is held at its height by construction: delta_rd = 1, whatever the hop's ratio field says
    assert m["delta_rd"][2] == 1.0
    assert m["alpha_r"][3] == pytest.approx(2.0)
    d = h.to_dict()
    assert d["alpha_r_held_out_error"] == pytest.approx(200 * row.alpha_r_sd)
    assert d["held_out_within_2sd"] is bool(h.max_abs_z <= 2.0)


# --------------------------------------------------------------------------
# sensitivity
# --------------------------------------------------------------------------
def test_perturbed_robots_change_one_parameter_each() -> None:
    r1 = PRESETS["R1"]
    out = perturbed_robots(r1)
    assert set(out) == set(SENSITIVITY_PARAMETERS)
    for p, (rob, delta) in out.items():
        assert getattr(rob, p) == pytest.approx(getattr(r1, p) + delta, rel=1e-12)
        assert abs(delta) == pytest.approx(0.1 * getattr(r1, p), rel=1e-12)
        for q in SENSITIVITY_PARAMETERS:
            if q != p:
                assert getattr(rob, q) == getattr(r1, q)
    # a +10 % stroke limit puts R1's foot above its centre of mass: lowered instead
    assert out["r_max"][1] < 0
    # ideal motors (tau = 0): raised to 10 % of the preset's lag
    ideal = r1.replace(tau_motor=0.0)
    rob, delta = perturbed_robots(ideal)["tau_motor"]
    assert delta == pytest.approx(0.1 * r1.tau_motor) and rob.tau_motor == pytest.approx(0.003)


def test_sensitivity_table_shape_and_signs_of_the_passive_ratio_and_touchdown_speed() -> None:
    from mhrtrajopt.paper.evaluators import design_values, passive_values

    def evaluate(robot):
        out = passive_values(robot, (0.5, 3.5))
        d = design_values(robot)
        out.update({k: d[k] for k in ("design.td_speed_4m", "design.force_7.5", "storage.energy_4m",
                                      "design.body_force_4m")})
        return out

    res = sensitivities(evaluate, PRESETS["R1"])
    assert set(res["changes"]) == set(SENSITIVITY_PARAMETERS)
    for p in SENSITIVITY_PARAMETERS:
        assert set(res["changes"][p]) == set(res["base"])
    ch = res["changes"]
    # more band damping or more drag: a lower passive height ratio; drag matters more from higher drops
    assert ch["b_stance"]["passive.ratio_0.5m"] < -1e-3 and ch["b_stance"]["passive.ratio_3.5m"] < -1e-3
    assert ch["k_drag"]["passive.ratio_3.5m"] < ch["k_drag"]["passive.ratio_0.5m"] < 0
    # drag slows the 4 m fall; the motors are off in a passive drop, so the lag changes nothing
    assert ch["k_drag"]["design.td_speed_4m"] < -1e-3
    assert ch["tau_motor"]["passive.ratio_0.5m"] == pytest.approx(0.0, abs=1e-9)
    assert ch["tau_motor"]["design.td_speed_4m"] == pytest.approx(0.0, abs=1e-12)
    # the touchdown-load formula at 7.5 m/s depends on none of the five parameters
    for p in SENSITIVITY_PARAMETERS:
        assert ch[p]["design.force_7.5"] == pytest.approx(0.0, abs=1e-9)
    # no passive drop here reaches the stroke limit, so r_max changes nothing
    assert ch["r_max"]["storage.energy_4m"] == pytest.approx(0.0, abs=1e-12)
    # about the same energy stored against a larger preload: a larger band force at the peak stroke
    assert ch["r_prestretch"]["design.body_force_4m"] > 0


def test_linear_fix_picks_the_smallest_change() -> None:
    fix = linear_fix(10.0, 8.0, {"a": 0.5, "b": -1.0, "c": 0.0, "d": math.nan})
    assert fix[0] == "b" and fix[1] == pytest.approx(-0.2)
    assert linear_fix(10.0, 8.0, {"c": 0.0}) is None


# --------------------------------------------------------------------------
# prescribed climbs
# --------------------------------------------------------------------------
def test_prescribed_c3_climb_ends_at_the_target_height() -> None:
    from mhrtrajopt.studies.prescribed_climb import CLIMB_OPTIONS, _policy, prescribed_climb
    from mhrtrajopt.sim.simulator import simulate

    r1 = PRESETS["R1"]
    c = prescribed_climb(r1, 1.0, 2.0, 1, "C3", alpha_p=r1.alpha_max)
    assert c["status"] == "ok" and c["on_time"] > 0
    hop = simulate(r1, _policy(r1, "C3", c["on_time"], r1.alpha_max, 1.0), 1.0, 1, options=CLIMB_OPTIONS).hops[0]
    assert hop.h_r == pytest.approx(2.0, abs=1e-3)
    assert c["twr_cyc"] == pytest.approx(hop.impulse / (r1.weight * sum(hop.durations.values())), rel=1e-12)
    with pytest.raises(ValueError, match="alpha_p"):
        prescribed_climb(r1, 1.0, 2.0, 1, "C3", alpha_p=2 * r1.alpha_max)


# --------------------------------------------------------------------------
# fitted / held-out labels of the table
# --------------------------------------------------------------------------
def test_table_rows_carry_fitted_or_held_out_and_the_loo_status(tmp_path) -> None:
    from mhrtrajopt.paper.values import Status, experiment_key
    from mhrtrajopt.paper.settings import quick_settings
    from mhrtrajopt.paper.state import FITTED, HELD_OUT, RunState, build_table

    state = RunState(out=tmp_path, settings=quick_settings())
    row = load_experiments("R1")[0]
    key = experiment_key("R1", row.criterion.value, 100 * row.alpha_p, row.h_d) + ".twr_cyc"
    state.put(key, row.twr_cyc, "test")
    state.samples[key] = FITTED
    state.held_out[key] = row.twr_cyc + 3 * row.twr_cyc_sd
    state.put("design.p_cr", 3638.3, "test")
    rows = {r.paper.key: r for r in build_table(state)}
    assert rows[key].sample == FITTED and rows[key].status is Status.MATCH
    assert rows[key].held_out_status is not Status.MATCH  # 3 sd off when the row is left out
    assert rows[key].held_out_difference == pytest.approx(300 * row.twr_cyc_sd)
    assert rows["design.p_cr"].sample == HELD_OUT and rows["design.p_cr"].held_out is None
