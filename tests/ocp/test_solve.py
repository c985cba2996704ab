"""Solving hop problems: shipped problems, verification, mesh convergence, optimality, warm starts, failures."""

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose

from mhrtrajopt.cli import main
from mhrtrajopt.model import R1, R2
from mhrtrajopt.ocp import HopOptimizer, HopProblem, OCPFailure, load_problem, solve
from mhrtrajopt.ocp.compare import compare_with_strategies
from mhrtrajopt.ocp.continuation import efficiency_curve
from mhrtrajopt.ocp.transcription import HermiteSimpson, Radau, Trapezoidal
from mhrtrajopt.ocp.verify import dense_violation
from mhrtrajopt.sim.results import LEDGER_KEYS, TIME_SERIES_KEYS

PROBLEMS = Path(__file__).resolve().parents[2] / "problems"
SHIPPED = sorted(PROBLEMS.glob("*.toml"))


@pytest.mark.slow
@pytest.mark.parametrize("path", SHIPPED, ids=[p.stem for p in SHIPPED])
def test_shipped_problems_solve_and_re_simulate(path):
    prob = load_problem(path)
    sol = solve(prob)
    assert sol.success, sol.solver_stats
    v = sol.verification
    assert v.completed, v
    # the requirement: re-simulated apex within 5 mm of the target
    assert v.max_apex_height_error < 5e-3
    assert v.max_phase_time_error < 2e-3  # [s]
    assert v.max_dense_violation < 1e-6
    for hop in v.hops:
        assert abs(hop.ledger_residual_simulated) < 1e-6  # integrator tolerance
    # the optimum's own ledger closes to the transcription's accuracy (measured <= 5e-4 J)
    assert v.max_ledger_residual_optimal < 2e-3
    assert_allclose(sol.metrics["h_end"][-1], prob.end_height, atol=1e-6)
    fmax = 0.5 * prob.alpha_limit * prob.robot.weight
    for hop, cmds in zip(sol.hops, sol.commands):
        for ph in hop:
            pair = np.vstack([0.5 * (ph.U1 + ph.U2), 0.5 * (ph.U1 - ph.U2)])
            assert pair.min() >= -1e-6 and pair.max() <= fmax + 1e-6
            _, *commanded = cmds[ph.phase]  # one row per actuator of the optimiser's model
            if not prob.thrust_enabled[ph.phase]:  # commands off; the lagged thrust may still decay
                assert max(np.max(c) for c in commanded) < 1e-6


@pytest.mark.slow
@pytest.mark.parametrize("make", [Trapezoidal, HermiteSimpson, lambda n: Radau(n, 3)],
                         ids=["trapezoidal", "hermite-simpson", "radau3"])
def test_mesh_convergence_below_half_a_percent(make):
    base = {"drop": 10, "stance": 8, "rebound": 10}
    values = []
    for mult in (1, 2):
        intervals = {k: v * mult for k, v in base.items()}
        prob = HopProblem(kind="periodic", robot=R1, height=2.0, transcription=make(10), intervals=intervals)
        values.append(solve(prob, verify=False).twr_cyc)
    change = abs(values[1] - values[0]) / values[1]
    assert change < 5e-3, values


@pytest.mark.slow
@pytest.mark.parametrize("robot, height", [(R1, 1.0), (R2, 2.0)], ids=["R1-1m", "R2-2m"])
def test_the_optimum_is_never_worse_than_a_prescribed_strategy(robot, height):
    sol = solve(HopProblem(kind="periodic", robot=robot, height=height))
    cmp = compare_with_strategies(sol)
    ok = cmp.ok_rows
    assert {r.criterion for r in ok} == {"C1", "C2", "C3"}
    for row in ok:
        assert row.alpha_p <= robot.alpha_max + 1e-12
        assert sol.twr_cyc <= row.twr_cyc * (1 + 1e-6), row
    assert cmp.saving_vs_best_pct >= 0


@pytest.mark.slow
def test_warm_re_solve_reuses_the_built_nlp_and_matches_a_cold_solve():
    prob = HopProblem(kind="periodic", robot=R1, height=2.0)
    opt = HopOptimizer(prob)
    nlp = opt.nlp
    opt.solve(verify=False)
    new = prob.with_values(height=2.2)
    warm = opt.solve(new, verify=False)
    assert opt.nlp is nlp and len(opt._solvers) == 2  # one cold, one warm solver, built once each
    cold = HopOptimizer(new).solve(warm_start=False, verify=False)
    assert warm.solver_stats["warm_start"] and not cold.solver_stats["warm_start"]
    assert warm.solver_stats["iterations"] < cold.solver_stats["iterations"]
    # both converged to IPOPT's tol = 1e-8 on the scaled KKT error, which holds the objective to ~1e-5
    assert_allclose(warm.twr_cyc, cold.twr_cyc, rtol=1e-5)


@pytest.mark.slow
def test_parameters_change_between_solves_without_rebuilding():
    prob = HopProblem(kind="periodic", robot=R1, height=1.5)
    opt = HopOptimizer(prob)
    full = opt.solve(verify=False)
    limited = opt.solve(prob.with_values(alpha_max=1.1), verify=False)
    heavy = opt.solve(prob.with_values(robot=R1.replace(m_body=0.65)), verify=False)
    peak = max(ph.U1.max() for ph in limited.hops[0])
    assert peak <= 1.1 * R1.weight + 1e-6
    assert limited.twr_cyc > full.twr_cyc  # a lower thrust limit costs efficiency
    assert heavy.success and heavy.twr_cyc != full.twr_cyc


def test_an_unreachable_height_names_the_largest_reachable_one():
    # 3 m needs more than a 60 % thrust limit can give (about 1.8 m at most, full thrust whenever rising)
    prob = HopProblem(kind="periodic", robot=R1, height=3.0, alpha_max=0.6,
                      solver=dataclasses.replace(HopProblem(kind="periodic", robot=R1, height=1).solver, max_iter=150))
    with pytest.raises(OCPFailure, match="largest height reachable") as err:
        HopOptimizer(prob).solve(initial_guess=None, verify=False)
    assert err.value.result is not None and not err.value.result.success


def test_a_height_far_beyond_reach_gets_a_clear_error():
    # 25 m at a 60 % limit: with the linear band the C1 guess itself failed (the foot unloaded) and the solve
    # stopped before IPOPT; with the tension-only band the guess completes and IPOPT proves it infeasible
    prob = HopProblem(kind="periodic", robot=R1, height=25.0, alpha_max=0.6)
    with pytest.raises(OCPFailure, match="largest height reachable with alpha_max = 60 %: about 1.7"):
        solve(prob, verify=False)


def test_an_infeasible_friction_limit_names_the_phase():
    # thrust only in stance: the horizontal speed must come from the ground, which a tiny mu forbids
    # (with flight thrust the robot would lean and push itself forward without friction)
    prob = HopProblem(kind="planar", robot=R2.replace(mu_friction=0.01), height=0.3, distance=0.5,
                      thrust_enabled={"drop": False, "stance": True, "rebound": False},
                      solver=dataclasses.replace(HopProblem(kind="periodic", robot=R1, height=1).solver, max_iter=200))
    with pytest.raises(OCPFailure) as err:
        solve(prob, verify=False)
    msg = str(err.value)
    assert "mu_friction = 0.01 cannot be met" in msg and "hop 0" in msg, msg
    assert "touchdown" in msg or "stance phase, collocation point" in msg, msg


@pytest.mark.slow
def test_dense_grid_check_catches_a_violated_cone():
    sol = solve(load_problem(PROBLEMS / "r2_planar_2m_0.5m.toml"), verify=False)
    assert dense_violation(sol).value < 1e-6
    # the same trajectory judged against a far smaller friction coefficient must be flagged
    strict = dataclasses.replace(sol, problem=sol.problem.with_values(robot=sol.robot.replace(mu_friction=1e-3)))
    worst = dense_violation(strict)
    assert worst.value > 1e-3 and worst.where.phase == "stance"


@pytest.mark.slow
def test_efficiency_curve_rises_with_height_and_warm_starts():
    curve = efficiency_curve(HopProblem(kind="periodic", robot=R1, height=1.0), [1.0, 1.5, 2.0], verify=False)
    assert [r["status"] for r in curve.rows] == ["solved"] * 3
    assert np.all(np.diff(curve.twr_cyc()) > 0)
    assert [r["warm_start"] for r in curve.rows] == [False, True, True]


@pytest.mark.slow
def test_solve_cli_writes_solution_csvs_figures_and_comparison(tmp_path, capsys):
    out = tmp_path / "sol"
    rc = main(["solve", str(PROBLEMS / "r1_periodic_1m.toml"), "--out", str(out), "--animation"])
    assert rc == 0
    data = json.loads((out / "solution.json").read_text())
    assert data["status"] == "solved" and data["robot"] == R1.to_dict()
    assert data["problem"]["height"] == 1.0 and data["solver"]["return_status"] == "Solve_Succeeded"
    assert {"twr_cyc", "alpha_r", "impulse", "electrical_energy"} <= set(data["metrics"])
    hop = data["hops"][0]
    assert set(LEDGER_KEYS) <= set(hop["ledger"])
    for series in hop["phases"].values():
        assert set(TIME_SERIES_KEYS) <= set(series)
    assert data["verification"]["max_apex_height_error"] < 5e-3
    for name in ("drop.csv", "stance.csv", "rebound.csv", "states.png", "ground_force.png", "ledger.png",
                 "hop.gif", "comparison.csv", "comparison.png"):
        assert (out / name).stat().st_size > 0, name
    assert "best prescribed strategy" in capsys.readouterr().out


def test_a_failed_solve_writes_no_solution_unless_asked(tmp_path):
    bad = tmp_path / "high.toml"
    bad.write_text('kind = "periodic"\nrobot = "R1"\nheight = 3.0\nalpha_max_pct = 60\n[solver]\nmax_iter = 60\n')
    out = tmp_path / "out"
    assert main(["solve", str(bad), "--out", str(out), "--no-compare"]) == 1
    assert not (out / "solution.json").exists()
    assert main(["solve", str(bad), "--out", str(out), "--no-compare", "--save-failed"]) == 1
    data = json.loads((out / "solution.json").read_text())
    assert data["status"] == "failed" and data["failure"]


def test_bad_problem_file_is_a_cli_error(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text('kind = "periodic"\nheight = 1.0\n[transcription.intervals]\ndrop = 1\n')
    assert main(["solve", str(bad), "--out", str(tmp_path / "o")]) == 2
    assert "intervals.drop = 1" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()


@pytest.mark.slow
@pytest.mark.parametrize("objective", ["impulse", "electrical_energy", "mean_power"])
def test_every_objective_solves_and_is_the_best_of_its_own_kind(objective):
    base = HopProblem(kind="periodic", robot=R1, height=1.0)
    own = solve(base.with_values(objective=objective))
    twr = solve(base)
    key = {"impulse": "impulse", "electrical_energy": "electrical_energy", "mean_power": "mean_power"}[objective]
    assert own.success and own.verification.max_apex_height_error < 5e-3
    # each optimum is at least as good as the TWR_cyc optimum in its own metric (and vice versa)
    assert own.metrics[key] <= twr.metrics[key] * (1 + 1e-6)
    assert twr.twr_cyc <= own.twr_cyc * (1 + 1e-6)


@pytest.mark.slow
def test_ideal_motors_and_the_thrust_rate_penalty(r1_periodic_1m):
    ideal = solve(HopProblem(kind="periodic", robot=R1, height=1.0, motor_model="ideal"))
    lagged = r1_periodic_1m
    assert ideal.success and ideal.verification.max_apex_height_error < 5e-3
    assert ideal.twr_cyc <= lagged.twr_cyc * (1 + 1e-6)  # a lag can only cost
    smooth = solve(HopProblem(kind="periodic", robot=R1, height=1.0, thrust_rate_penalty=1e-4))

    def variation(sol):
        return sum(np.abs(np.diff(np.asarray(sol.commands[0][ph][1]))).sum() for ph in ("drop", "stance", "rebound"))

    assert variation(smooth) < variation(lagged)
    assert smooth.twr_cyc >= lagged.twr_cyc * (1 - 1e-6)


def test_the_climb_guess_survives_an_overshooting_bracket():
    # at the search bound a 4-hop C1 climb from 1 m overshoots until the foot unloads early; that
    # must count as "too high", not "too low", so the bisection still finds the alpha_p that reaches 4 m
    from mhrtrajopt.ocp.guess import c1_guess_simulation

    sim, alpha = c1_guess_simulation(R1, 1.0, 4.0, hops=4, alpha_limit=R1.alpha_max)
    assert sim.termination == "completed"
    assert abs(sim.hops[-1].h_r - 4.0) < 1e-3 and 0.5 < alpha < 0.95


# ---- issue 11 ---------------------------------------------------------------------------------------------
def test_a_stiff_valid_robot_solves_with_bounds_derived_from_its_spring():
    # a band 100 times stiffer than R1's: the optimal stance lasts about 2 ms, below the old fixed 5 ms bound
    # (which made this robot "infeasible, try more intervals")
    robot = R1.replace(k_spring=100 * R1.k_spring)
    sol = solve(HopProblem(kind="periodic", robot=robot, height=1.0))
    assert sol.success, sol.failure
    stance = sol.phase("stance").duration
    from mhrtrajopt.ocp.solve import stance_time_bounds

    lo, hi = stance_time_bounds(robot)
    assert stance < 5e-3 and lo < stance < hi
    assert sol.verification.max_apex_height_error < 5e-3


def test_duration_bounds_follow_the_robot_and_the_height():
    from mhrtrajopt.ocp.solve import flight_time_bounds, stance_time_bounds

    lo, hi = stance_time_bounds(R1)
    tau = (R1.m_body / R1.k_spring) ** 0.5
    assert_allclose((lo, hi), (0.1 * tau, 20 * tau), rtol=1e-12)
    stiff = stance_time_bounds(R1.replace(k_spring=100 * R1.k_spring))
    assert_allclose(stiff, (lo / 10, hi / 10), rtol=1e-12)  # scales with 1/sqrt(k_spring)
    for h in (1.0, 4.0, 32.0, 120.0):
        t_ff = (2 * h / R1.g) ** 0.5
        d_lo, d_hi = flight_time_bounds(R1, "drop", h, h)
        r_lo, _ = flight_time_bounds(R1, "rebound", h, h)
        assert_allclose(d_lo, 0.2 * t_ff, rtol=1e-12)
        assert r_lo < d_lo  # drag shortens the rise
        # an unpowered fall with drag through h fits well inside (simulated: see the simulator's own tests)
        v_t = R1.terminal_velocity
        t_drag = v_t / R1.g * np.arccosh(np.exp(R1.g * h / v_t**2))
        assert d_hi >= 2 * t_drag and d_hi >= 3 * t_ff + 1 - 1e-12


def test_ctrl_c_inside_ipopt_is_an_interrupt_not_a_failed_solve(monkeypatch):
    import os
    import signal
    import threading

    # an unreachable height on a fine mesh: IPOPT iterates for a few seconds before it declares it infeasible
    prob = HopProblem(kind="periodic", robot=R1, height=3.0, alpha_max=0.6,
                      intervals={"drop": 100, "stance": 80, "rebound": 100})
    opt = HopOptimizer(prob)
    ipopt = opt._solver(False)

    class InterruptedAfter:
        """The real solver, with a Ctrl-C 0.3 s into its run (cancelled if IPOPT ends first)."""

        def __call__(self, **args):
            timer = threading.Timer(0.3, os.kill, (os.getpid(), signal.SIGINT))
            timer.start()
            try:
                return ipopt(**args)
            finally:
                timer.cancel()

        def stats(self):
            return ipopt.stats()

    monkeypatch.setattr(opt, "_solver", lambda warm: InterruptedAfter())
    with pytest.raises(KeyboardInterrupt):
        opt.solve(verify=False)
    # the signal landed inside IPOPT: it did not reach any of its own ends
    assert ipopt.stats()["return_status"] not in ("Solve_Succeeded", "Solved_To_Acceptable_Level",
                                                   "Infeasible_Problem_Detected", "Maximum_Iterations_Exceeded")
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler  # the handler in place is restored
