"""Design maps (Fig. 2a, Fig. 2b) and hop counts, checked against independent simulations."""

from __future__ import annotations

import json
import math

import matplotlib.pyplot as plt
import numpy as np
import pytest

from mhrtrajopt.steady.hop_counts import fastest_descent, hops_to_climb
from mhrtrajopt.studies.map_cases import ClimbCase, CriticalTWRCase, EquilibriumCase
from mhrtrajopt.studies.maps import MAP_KINDS, MapKind, check_grid, critical_map, equilibrium_map, run_map
from mhrtrajopt.studies.scaling import scale_robot
from mhrtrajopt.steady.steady_state import equilibrium_height, find_steady_state
from mhrtrajopt.sweep.engine import CaseFailed, CaseInfeasible, CaseStatus, run_sweep
from mhrtrajopt.model import R1
from mhrtrajopt.sim import NoThrust, simulate
from mhrtrajopt.sim.strategies import make_strategy


# --------------------------------------------------------------------------
# Fig. 2a: equilibria at a given achieved alpha_r*
# --------------------------------------------------------------------------
@pytest.mark.slow
def test_equilibrium_case_is_a_fixed_point_that_stays_put_for_20_hops():
    out = EquilibriumCase({"R1": R1})({"robot": "R1", "alpha_r": 0.60})
    assert out["stable"] and abs(out["slope"]) < 1 and out["violations"] == ""
    assert out["alpha_r_achieved"] == pytest.approx(0.60, abs=1e-6)  # the case's own tolerance
    assert out["alpha_p"] > 0.60  # the motor lag takes thrust off the start of the rebound
    # independent check: a fresh 20-hop simulation at the default (tighter, 1e-10) tolerances, from rest
    policy = make_strategy("C1", R1, alpha_p=out["alpha_p"])
    sim = simulate(R1, policy, out["height"], hops=20)
    assert sim.termination == "completed"
    heights = sim.heights()
    # the first hop starts with the motors off instead of the gait's leftover thrust (a ~0.3 % kick),
    # which the stable fixed point (slope ~0.86) then pulls back in
    assert np.max(np.abs(heights / out["height"] - 1)) < 1e-2
    assert heights[-1] == pytest.approx(out["height"], rel=1e-3)
    assert sim.hops[-1].alpha_r == pytest.approx(0.60, abs=1e-4)
    assert sim.hops[-1].twr_cyc == pytest.approx(out["twr_cyc"], rel=1e-3)


@pytest.mark.slow
def test_ideal_motor_equilibrium_at_50_percent_against_the_paper():
    """Paper, text on Fig. 2a: sustained hopping at alpha_r* = 50 % with TWR_cyc = 26.8 %.

    The paper's model has ideal motors. The toolbox's unpublished defaults
    (b_stance, r_prestretch) were fitted to the passive hops, not to this
    figure, so the agreement is to within 1 percentage point of TWR_cyc.
    """
    ideal = R1.replace(tau_motor=0.0)
    out = EquilibriumCase({"R1": ideal})({"robot": "R1", "alpha_r": 0.50})
    assert out["alpha_p"] == pytest.approx(0.50, abs=1e-6)  # ideal motors: achieved = commanded
    assert out["stable"]
    assert abs(out["twr_cyc"] - 0.268) < 0.01
    # the same fixed point from the equilibrium finder directly (independent of the case's solve)
    eq = equilibrium_height(ideal, "C1", 0.50)
    assert eq.height == pytest.approx(out["height"], rel=1e-5)


def test_equilibrium_map_files_and_infeasible_cases_with_reasons(tmp_path):
    """A case without an equilibrium is a result (infeasible) with its reason, and the sweep goes on."""
    result = equilibrium_map(["R1"], [0.60, 1.6], ideal_motors=True, workers=1, progress=False)
    ok, bad = result.sweep.records
    assert ok.ok and bad.status is CaseStatus.INFEASIBLE and not bad.failed
    assert bad.reason == f"no C1 equilibrium has alpha_r* = 160 %: the motors give at most alpha_max = " \
                         f"{100 * R1.alpha_max:.4g} %"
    assert result.failures() == [] and "1 ok, 1 infeasible, 0 failed" in result.summary()
    paths = result.save(tmp_path)
    assert {p.name for p in paths.values()} == {"equilibrium.csv", "equilibrium.json", "equilibrium.png"}
    lines = paths["csv"].read_text().splitlines()
    assert lines[0].startswith("case,robot,alpha_r [-],alpha_p [-],alpha_r_achieved [-],height [m],twr_cyc [-]")
    assert lines[2].split(",")[1:3] == ["R1-ideal", "1.6"] and ",infeasible,no C1 equilibrium" in lines[2]
    meta = json.loads(paths["json"].read_text())
    assert meta["inputs"]["robots"]["R1-ideal"]["tau_motor"] == 0.0
    assert (meta["sweep"]["n_infeasible"], meta["sweep"]["n_failed"]) == (1, 0)
    assert paths["png"].stat().st_size > 10_000
    assert plt.get_fignums() == []
    assert "R1-ideal: alpha_r* 60 % -> h =" in result.summary()


# --------------------------------------------------------------------------
# Fig. 2b: critical TWR over robot size
# --------------------------------------------------------------------------
def test_critical_twr_at_the_robots_own_point_agrees_with_the_steady_state_finder():
    out = CriticalTWRCase(R1)({"m_total": R1.m_total, "body_fraction": R1.body_fraction})
    ref = find_steady_state(R1, 0.25, "C1")  # default options (integrator 1e-10), no scaling
    assert out["alpha_p"] == pytest.approx(ref.alpha_p, rel=1e-5)  # both resolve alpha_p to 1e-6
    assert out["alpha_r"] == pytest.approx(ref.alpha_r, rel=1e-5)
    assert out["thrust_r"] == pytest.approx(ref.alpha_r * R1.weight, rel=1e-5)
    assert out["delta_rd"] == pytest.approx(1.0, abs=1e-5)


def test_critical_cases_warm_started_along_a_grid_line_match_cold_finds_with_fewer_hops():
    """The chunk's warm start (extrapolated alpha_p and apex thrust, Newton first step) changes the root only
    within the search's tolerance and needs fewer simulated hops than a cold find of each case."""
    warm, cold = CriticalTWRCase(R1), CriticalTWRCase(R1, warm_start=False)
    warm.start_chunk()
    cases = [{"m_total": m, "body_fraction": 0.7} for m in np.geomspace(0.2, 0.47, 6)]  # the 20 x 20 map's spacing
    out_w = [warm(c) for c in cases]
    out_c = [cold(c) for c in cases]
    for w, c in zip(out_w, out_c):
        assert w["alpha_p"] == pytest.approx(c["alpha_p"], rel=2e-6)  # two roots, each within 1e-6
        assert w["delta_rd"] == pytest.approx(1.0, abs=2e-5)
        # the sensitivity reported is the secant near the root: positive, as the search needs
        assert w["ddelta_rd_dalpha_p"] > 0 and math.isfinite(w["ddelta_rd_dalpha_p"])
        assert w["apex_thrust_12"] == pytest.approx(c["apex_thrust_12"], abs=2e-5 * w["weight"])
    # past the first two (no extrapolation yet) every case is found in at most four hops, a cold find in more
    assert all(w["n_simulations"] <= 4 < c["n_simulations"] for w, c in zip(out_w[2:], out_c[2:]))


def test_a_resumed_critical_chunk_sees_the_same_warm_start_as_a_fresh_one():
    cases = [{"m_total": m, "body_fraction": 0.6} for m in (0.3, 0.4, 0.5)]
    fresh = CriticalTWRCase(R1)
    fresh.start_chunk()
    outs = [fresh(c) for c in cases]
    resumed = CriticalTWRCase(R1)
    resumed.start_chunk()
    for c, o in zip(cases[:2], outs[:2]):  # the first two come from the cache
        resumed.observe(c, o, True)
    assert resumed(cases[2]) == outs[2]


@pytest.mark.slow
def test_critical_map_serial_equals_parallel_and_the_200_g_example(tmp_path):
    kw = dict(m_total=[0.1, 2.0], body_fraction=[0.5, 0.9], progress=False)
    serial = critical_map("R1", workers=1, **kw)
    parallel = critical_map("R1", workers=2, cache_dir=tmp_path / "cache", **kw)
    assert serial.sweep.to_csv() == parallel.sweep.to_csv()
    points = serial.points()
    assert set(points) == {"robot", "body+200g", "leg+200g"}
    own, body, leg = (points[k].outputs for k in ("robot", "body+200g", "leg+200g"))
    # the paper's reading of Fig. 2b: alpha_cr depends mostly on the body fraction; mass on the body
    # raises the critical thrust much less than mass on the leg
    assert body["alpha_r"] < own["alpha_r"] < leg["alpha_r"]
    assert own["thrust_r"] < body["thrust_r"] < leg["thrust_r"]
    assert body["thrust_r"] - own["thrust_r"] < 0.5 * (leg["thrust_r"] - own["thrust_r"])
    grid = serial.grid()
    assert grid["alpha_r"].shape == (2, 2)
    assert grid["alpha_r"][1, 0] < grid["alpha_r"][0, 0]  # more body fraction, less critical alpha
    assert grid["alpha_r"][0, 1] == pytest.approx(grid["alpha_r"][0, 0], abs=0.05)  # weak in mass
    # each grid value is the steady state of that scaled robot
    ref = find_steady_state(scale_robot(R1, 2.0, 0.9), 0.25, "C1")
    assert grid["alpha_r"][1, 1] == pytest.approx(ref.alpha_r, rel=1e-5)
    paths = serial.save(tmp_path / "out")
    assert paths["png"].stat().st_size > 10_000 and plt.get_fignums() == []
    meta = json.loads(paths["json"].read_text())
    assert meta["inputs"]["robot"] == R1.to_dict() and "scaling_rule" in meta["inputs"]["case_kind"]


def test_a_critical_case_that_cannot_hold_its_height_fails_with_the_reason():
    kind = CriticalTWRCase(R1, height=20.0)  # a 20 m drop needs more stroke than r_max = 0.3 m
    result = run_sweep([{"m_total": R1.m_total, "body_fraction": R1.body_fraction}], kind, workers=1,
                       progress=False)
    (rec,) = result.records
    assert not rec.ok and "stroke_limit" in rec.reason and "failed" in rec.reason
    assert rec.outputs["m_body"] == pytest.approx(R1.m_body, rel=1e-12)


def test_a_critical_case_beyond_full_thrust_is_infeasible_and_a_failed_hop_is_failed():
    weak = R1.replace(thrust_max_per_motor=0.7)  # alpha_max = 41 %, below the ~53 % R1 needs to hold 0.25 m
    kind = CriticalTWRCase(weak)
    result = run_sweep([{"m_total": weak.m_total, "body_fraction": weak.body_fraction}], kind, workers=1,
                       progress=False)
    (rec,) = result.records
    assert rec.status is CaseStatus.INFEASIBLE and not rec.failed and result.n_failed == 0
    assert rec.reason.startswith(f"height 0.25 m cannot be held with C1 on this robot: even alpha_p = alpha_max = "
                                 f"{100 * weak.alpha_max:.4g} %")
    # independent check: a plain simulation at full thrust over the whole rebound comes back lower
    sim = simulate(weak, make_strategy("C1", weak, alpha_p=weak.alpha_max), 0.25, hops=1)
    assert sim.termination == "completed" and sim.hops[0].h_r < 0.25 * 0.9
    # a hop that fails (the stroke limit from 20 m) proves nothing about existence: failed, not infeasible
    (deep,) = run_sweep([{"m_total": R1.m_total, "body_fraction": R1.body_fraction}],
                        CriticalTWRCase(R1, height=20.0), workers=1, progress=False).records
    assert deep.failed


# --------------------------------------------------------------------------
# grids
# --------------------------------------------------------------------------
@pytest.mark.parametrize("values, kwargs, message", [
    ([1.0, float("nan")], {}, r"h value nan is not allowed: each value must be a finite number \[m\]"),
    ([1.0, "2"], {}, r"h value '2' is not allowed: each value must be a finite number"),
    ([True], {}, r"h value True is not allowed"),
    ([0.5, 0.0], {"above": 0.0}, r"h value 0 m is not allowed: each value must be > 0 m"),
    ([0.5, 1.0], {"above": 0.0, "below": 1.0}, r"h value 1 m is not allowed: each value must be > 0 m and < 1 m"),
    ([1.0], {"min_points": 2}, r"h has 1 value \(1 m\): it needs at least 2"),
    ([], {}, r"h has 0 values \(none\): it needs at least 1"),
    ([1.0, 2.0, 1.0], {}, r"h gives 1 m more than once: give each value once"),
    ([2.0, 1.0], {"increasing": True}, r"h = 2 m, 1 m is not allowed: the values must be strictly increasing"),
    (3.0, {}, r"h = 3.0 is not allowed: give a list of numbers"),
])
def test_check_grid_names_the_value_and_what_is_allowed(values, kwargs, message):
    from mhrtrajopt.errors import InvalidInput

    with pytest.raises(InvalidInput, match=message):
        check_grid(values, "h", "m", **kwargs)


def test_check_grid_returns_floats_in_order():
    assert check_grid(np.array([0.5, 1, 2]), "h", "m", above=0.0, increasing=True) == [0.5, 1.0, 2.0]
    assert check_grid([2.0, 1.0], "h", "m") == [2.0, 1.0]  # distinct is enough unless increasing


@pytest.mark.parametrize("call, message", [
    (lambda: equilibrium_map(["R1"], [0.7, 0.6], progress=False), "alpha_r = 0.7, 0.6 is not allowed"),
    (lambda: equilibrium_map(["R1"], [0.6, 0.6], progress=False), "alpha_r gives 0.6 more than once"),
    (lambda: critical_map("R1", [0.1, 1.0], [0.5, 1.0], progress=False), "body_fraction value 1 is not allowed"),
    (lambda: critical_map("R1", [0.0, 1.0], [0.5, 0.6], progress=False), "m_total value 0 kg is not allowed"),
    (lambda: critical_map("R1", [0.1, 1.0], [0.5, 0.6], height=-1.0, progress=False), "height = -1.0 m"),
])
def test_library_maps_refuse_bad_grids_before_any_work(call, message):
    from mhrtrajopt.errors import InvalidInput

    with pytest.raises(InvalidInput, match=message):
        call()


# --------------------------------------------------------------------------
# hop counts
# --------------------------------------------------------------------------
def test_hops_to_climb_match_a_plain_simulation():
    policy = make_strategy("C1", R1, alpha_p=0.9)
    count = hops_to_climb(R1, policy, 1.0, 4.0)
    assert count.reached and count.reason == "reached"
    sim = simulate(R1, policy, 1.0, hops=count.hops)
    h = sim.heights()
    assert h[-1] >= 4.0 > h[-2]  # the last hop is the first to reach the target
    np.testing.assert_allclose(count.heights, h, rtol=1e-9)
    assert count.twr_cyc == pytest.approx(sum(x.impulse for x in sim.hops)
                                          / (R1.weight * sum(sum(x.durations.values()) for x in sim.hops)),
                                          rel=1e-9)


def test_a_climb_past_the_equilibrium_stops_with_the_reason():
    policy = make_strategy("C1", R1, alpha_p=0.6)
    count = hops_to_climb(R1, policy, 0.5, 4.0)
    assert not count.reached and "equilibrium is below the target" in count.reason
    eq = equilibrium_height(R1, "C1", 0.6)
    limit = float(count.reason.split("stays below about ")[1].split(" m")[0])
    assert count.heights[-1] < eq.height < limit < 4.0  # the geometric tail bounds the climb from above
    falling = hops_to_climb(R1, make_strategy("C1", R1, alpha_p=0.5), 1.0, 2.0)
    assert not falling.reached and falling.hops == 1 and "stopped rising" in falling.reason


def test_fastest_descent_is_the_passive_walk_and_flags_unsafe_landings():
    count = fastest_descent(R1, 4.0, 0.5)
    assert count.reached and count.policy == {"strategy": "C0"}
    sim = simulate(R1, NoThrust(), 4.0, hops=count.hops)
    np.testing.assert_allclose(count.heights, sim.heights(), rtol=1e-9)
    assert count.heights[-1] <= 0.5 < count.heights[-2]
    assert all(b < a for a, b in zip(count.heights, count.heights[1:]))
    assert count.electrical_energy == 0.0 and count.twr_cyc == 0.0
    unsafe = fastest_descent(R1, 20.0, 1.0)  # ~12 m/s at touchdown: the bands need more than r_max
    assert not unsafe.reached and "stroke_limit" in unsafe.reason and unsafe.hops == 1
    assert unsafe.heights == (20.0,) and unsafe.time == 0.0


@pytest.mark.parametrize("call, message", [
    (lambda: hops_to_climb(R1, NoThrust(), 2.0, 1.0), "must be above h0"),
    (lambda: fastest_descent(R1, 1.0, 2.0), "must be below h0"),
    (lambda: fastest_descent(R1, -1.0, 0.5), "h0 = -1.0 m is not allowed"),
    (lambda: hops_to_climb(R1, NoThrust(), 1.0, 2.0, max_hops=0), "max_hops = 0 is not allowed"),
])
def test_hop_count_bad_input(call, message):
    with pytest.raises(ValueError, match=message):
        call()


def test_climb_case_kind_records_unreachable_targets():
    kind = ClimbCase(R1)
    assert kind({"alpha_p": 0.9, "h0": 1.0, "target": 2.0})["reached"]
    with pytest.raises(CaseFailed, match="stopped rising|equilibrium"):
        kind({"alpha_p": 0.55, "h0": 1.0, "target": 2.0})


# --------------------------------------------------------------------------
# registry and bad input
# --------------------------------------------------------------------------
def test_map_registry_and_errors():
    assert set(MAP_KINDS) == {k.value for k in MapKind}
    with pytest.raises(ValueError, match="valid kinds: equilibrium, critical"):
        run_map("nope")
    with pytest.raises(ValueError, match="expected NxM"):
        run_map("critical", grid="20")
    with pytest.raises(ValueError, match="scales one robot"):
        run_map("critical", robots=["R1", "R2"])
    with pytest.raises(ValueError, match="LO:HI:N"):
        run_map("equilibrium", grid="fifty")
    with pytest.raises(ValueError, match="alpha_r value -0.5 is not allowed: each value must be > 0"):
        equilibrium_map(["R1"], [-0.5], progress=False)
    with pytest.raises(ValueError, match="given twice"):
        equilibrium_map(["R1", "r1"], [0.6], progress=False)
    with pytest.raises(CaseFailed, match="not one of the map's robots"):
        EquilibriumCase({"R1": R1})({"robot": "R2", "alpha_r": 0.6})
    assert math.isfinite(R1.alpha_max)


@pytest.mark.slow
def test_an_equilibrium_gap_is_proved_once_per_robot_and_answers_the_later_cases():
    """Below the least sustainable alpha_r* the first case proves the gap; a later case reuses the proof."""
    kind = EquilibriumCase({"R1": R1})
    with pytest.raises(CaseInfeasible) as first:
        kind({"robot": "R1", "alpha_r": 0.50})
    assert first.value.outputs["iterations"] > 1
    assert "the least alpha_r* of a C1 equilibrium is about" in first.value.reason
    kind.start_chunk()  # a proof is a fact of the robot, not a warm start: it outlives the chunk
    with pytest.raises(CaseInfeasible) as again:
        kind({"robot": "R1", "alpha_r": 0.49})
    assert again.value.outputs["iterations"] == 0
    assert again.value.reason == first.value.reason.replace("alpha_r* = 50 %", "alpha_r* = 49 %")
    # a target near the edge is still searched, another robot's too
    least = float(first.value.reason.split("is about ")[1].split(" %")[0]) / 100
    assert kind._known_gap("R1", least - 0.5 * kind.GAP_MARGIN) is None
    assert kind._known_gap("R2", 0.49) is None
