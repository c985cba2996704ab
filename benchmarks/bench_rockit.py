"""Benchmark: the toolbox's hop optimiser against rockit on the same model, in the same run.

Both sides solve the problem of ``problems/r1_periodic_2m.toml`` (R1, periodic
vertical hop at 2 m apex foot clearance, minimum cycle-mean thrust-to-weight
TWR_cyc, motor lag as states, thrust allowed in every phase) with IPOPT +
MUMPS at the problem file's tolerance, and both call the toolbox's own CasADi
model Functions (:func:`mhrtrajopt.model.hopper_model`): ``flight``,
``stance_reduced``, ``flight_to_full``, ``stance_to_full``, ``touchdown``,
``liftoff`` and ``foot``. Nothing of the physics is written twice.

The rockit problem (:func:`build_rockit`) has three stages (drop, stance,
rebound) with free durations and the problem file's interval counts
(20/15/20), linked by the touchdown and liftoff maps; it has the toolbox's
constraints (guards, impulse in the friction cone, friction cone and
``F_y >= 0`` in stance, foot above ground in flight, ``F12 = F34``, start at
the apex, periodicity) and variable bounds. rockit's controls are piecewise
constant per interval (the toolbox's Hermite-Simpson has controls at knots and
midpoints); path constraints and bounds hold at every point that has a state.
Every method in :data:`METHODS` is timed (``--methods`` picks some); the first,
``radau2`` (``DirectCollocation`` with Radau points of degree 2: two
collocation points, i.e. dynamics evaluations, per interval, like the toolbox's
separated Hermite-Simpson) gives the headline ratio, and the report also gives
the ratio against the fastest rockit method measured.

What is timed, in a fresh Python process per side and per repeat (so no
module cache, e.g. the model's ``functools.cache``, favours either side), from
after the imports to the first solution:

* toolbox: ``HopOptimizer(load_problem(path))`` + the first ``.solve()``
  (simulated C1 guess, IPOPT, re-simulation verification), and the wall
  clock of the IPOPT call inside it;
* rockit: ``load_problem`` (for the numbers) + ``hopper_model()`` + declaring
  the multi-stage OCP and its initial guess + ``ocp.solve()`` (which
  transcribes, builds the solver with ``expand`` and runs IPOPT), and the
  wall clock of the IPOPT call inside it. No verification.

Each process's whole wall time (interpreter start and imports included) is
recorded too. Repeats alternate the sides (toolbox, rockit, toolbox, ...) so a
drift of the shared machine's speed hits both. Figures: min/median/max over
the repeats; the ratio is rockit median / toolbox median (> 1: the toolbox is
faster). The two optima must agree in TWR_cyc to ``--tolerance`` (relative);
otherwise, or when a solve fails, the results are written with that status and
the exit code is 1.

rockit is an optional benchmark dependency (``pip install .[bench]``); when it
is missing this script installs ``rockit-meco`` into the running interpreter's
environment with pip (and says so) unless ``--no-install`` is given.

Run: ``python benchmarks/bench_rockit.py [--repeats 7] [--methods radau2 ms-rk4]`` (about 4 minutes on 2 cores).
Writes ``results/benchmarks/rockit.json`` and ``rockit.md``.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import math
import os
import platform
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PROBLEM = ROOT / "problems" / "r1_periodic_2m.toml"
ROCKIT_REQUIREMENT = "rockit-meco>=0.6.7"
#: rockit transcriptions offered (name -> what it is); the first is the headline
METHODS = {
    "radau2": "DirectCollocation(degree=2, scheme='radau'): 2 collocation points per interval, like HS",
    "legendre2": "DirectCollocation(degree=2, scheme='legendre'): 2 Gauss points per interval (order 4, like HS)",
    "radau3": "DirectCollocation(degree=3, scheme='radau'): 3 collocation points per interval",
    "ms-rk4": "MultipleShooting(M=1, intg='rk'): one RK4 step per interval",
}
_RESULT_TAG = "BENCH_RESULT "


# ---------------------------------------------------------------------------------------------
# rockit formulation
# ---------------------------------------------------------------------------------------------
def _method(name: str, N: int):
    import rockit

    if name == "radau2":
        return rockit.DirectCollocation(N=N, degree=2, scheme="radau")
    if name == "legendre2":
        return rockit.DirectCollocation(N=N, degree=2, scheme="legendre")
    if name == "radau3":
        return rockit.DirectCollocation(N=N, degree=3, scheme="radau")
    if name == "ms-rk4":
        return rockit.MultipleShooting(N=N, M=1, intg="rk")
    raise ValueError(f"unknown rockit method {name!r}; valid: {', '.join(METHODS)}")


def _path(stage, constraint, method: str) -> None:
    """A path constraint at every point where the method has a state (as the toolbox does).

    Radau roots cover (0, 1] of each interval, so the phase start is added;
    Legendre roots are interior, so the interval edges are added; multiple
    shooting has states only at the interval edges.
    """
    if method.startswith("radau"):
        stage.subject_to(constraint, grid="integrator_roots")
        stage.subject_to(stage.at_t0(constraint))
    elif method.startswith("legendre"):
        stage.subject_to(constraint, grid="integrator_roots")
        stage.subject_to(constraint, grid="control")
    else:
        stage.subject_to(constraint, grid="control")


def build_rockit(problem, method: str = "radau2"):
    """The problem as a three-stage rockit OCP on the toolbox's model Functions.

    Parameters
    ----------
    problem : HopProblem
        A periodic vertical problem with motor lag and the TWR_cyc objective
        (the numbers: robot, height, thrust limit, intervals, solver tolerance).
    method : str
        One of :data:`METHODS`.

    Returns
    -------
    ocp : rockit.Ocp
    twr : casadi.MX
        The TWR_cyc expression (also the objective).
    stages : dict
        ``name -> (stage, mechanical state, thrust state, command)``.
    """
    import casadi as ca
    import numpy as np
    import rockit

    from mhrtrajopt.model import hopper_model

    if not (problem.periodic and problem.vertical and problem.motor_model.value == "lag"
            and problem.objective.value == "twr_cyc" and problem.thrust_rate_penalty == 0):
        raise ValueError("build_rockit covers periodic vertical problems with motor lag and the twr_cyc objective")
    model = hopper_model()
    robot = problem.robot
    p = ca.DM(robot.to_vector())
    g, W, h = robot.g, robot.weight, problem.height
    fmax = 0.5 * problem.alpha_limit * W
    mu = robot.mu_friction
    t_ff = math.sqrt(2 * h / g)
    # geometry from the model: CM height above the foot with the leg on its stop, upright
    lf0 = -float(model.foot(ca.DM.zeros(4), ca.DM.zeros(4), p)[0][1])
    y_apex = h + lf0
    # stance guess: the body on the band, a half oscillation storing the touchdown kinetic energy
    T_st = math.pi * math.sqrt(robot.m_body / robot.k_spring)
    v_td = math.sqrt(2 * g * h)
    r_sp = robot.r_prestretch
    A = math.sqrt(r_sp**2 + robot.m_body * v_td**2 / robot.k_spring) - r_sp

    ocp = rockit.Ocp()
    stages = {}
    for phase in ("drop", "stance", "rebound"):
        kind = "stance" if phase == "stance" else "flight"
        T_guess = T_st if kind == "stance" else t_ff
        st = ocp.stage(t0=0, T=rockit.FreeTime(T_guess))
        xm = st.state(4 if kind == "stance" else 6)
        F = st.state(2)  # actual pair thrusts (motor lag)
        u = st.control(2)  # commanded pair thrusts
        U = ca.vertcat(F[0] + F[1], F[0] - F[1])  # collective thrust, torque pair
        if kind == "flight":
            st.set_der(xm, model.flight(xm, U, p))
            q, qd = model.flight_to_full(xm, p)
            foot_pos, _ = model.foot(q, qd, p)
            path = foot_pos[1]  # foot height >= 0
            lo = [-np.inf, -np.inf, -1.2, -50, -50 if phase == "drop" else 0, -100]
            hi = [np.inf, np.inf, 1.2, 50, 0 if phase == "drop" else 50, 100]
        else:
            sdot, grf = model.stance_reduced(xm, 0, U, p)
            st.set_der(xm, sdot)
            # F_y >= 0 and the friction cone |F_x| <= mu F_y
            path = ca.vertcat(grf[1], mu * grf[1] - grf[0], mu * grf[1] + grf[0])
            lo, hi = [0.0, -1.2, -50, -100], [robot.r_max, 1.2, 50, 100]
        st.set_der(F, (u - F) / robot.tau_motor)
        # one vector constraint per kind (tried: one subject_to per row made rockit's transcription 2.5x longer)
        _path(st, path >= 0, method)
        _path(st, ca.DM(lo + [0.0, 0.0]) <= (ca.vertcat(xm, F) <= ca.DM(hi + [fmax, fmax])), method)
        st.subject_to(0 <= (u <= (fmax if problem.thrust_enabled[phase] else 0)), include_last=False)
        st.subject_to(u[0] - u[1] == 0, include_last=False)  # vertical: F12 = F34
        if kind == "stance":
            st.subject_to(0.005 <= (st.T <= 0.6))
        else:
            st.subject_to(0.2 * t_ff <= (st.T <= 3.0 * t_ff + 1.0))
        st.method(_method(method, problem.intervals[phase]))

        # initial guess: per phase constant states. rockit 0.6.7's numeric guess per grid point fails for
        # collocation (NameError 'kron'); a guess written in stage.t (free fall, half sine) was measured
        # several seconds slower in rockit's set_initial and took 44 instead of 38 iterations. Thrusts and
        # commands: rockit's default, zero.
        if phase == "drop":
            guess = [0, y_apex - 0.5 * h, 0, 0, -0.5 * v_td, 0]
        elif phase == "stance":
            guess = [0.5 * A, 0, 0, 0]
        else:
            guess = [0, y_apex - 0.5 * h, 0, 0, 0.5 * v_td, 0]
        st.set_initial(xm, ca.DM(guess))
        stages[phase] = (st, xm, F, u)

    (drop, d_x, d_F, _), (stance, s_x, s_F, _), (reb, r_x, r_F, _) = (stages[k] for k in ("drop", "stance", "rebound"))
    # start: apex, x = 0, upright and still, equal pair thrusts, foot clearance h
    d0 = drop.at_t0(d_x)
    q0, qd0 = model.flight_to_full(d0, p)
    ocp.subject_to(model.foot(q0, qd0, p)[0][1] == h)
    ocp.subject_to(ca.vertcat(d0[0], d0[4], d0[2], d0[3], d0[5]) == 0)
    ocp.subject_to(drop.at_t0(d_F[0]) - drop.at_t0(d_F[1]) == 0)
    # touchdown: guard, map, impulse in the friction cone, thrust continuous
    d1 = drop.at_tf(d_x)
    q_td, qd_minus = model.flight_to_full(d1, p)
    foot_td, _ = model.foot(q_td, qd_minus, p)
    ocp.subject_to(foot_td[1] == 0)
    qd_plus, impulse, _ = model.touchdown(q_td, qd_minus, p)
    ocp.subject_to(stance.at_t0(s_x) == ca.vertcat(0, d1[2], qd_plus[2], qd_plus[3]))
    ocp.subject_to(stance.at_t0(s_F) == drop.at_tf(d_F))
    ocp.subject_to(impulse[1] >= 0)
    ocp.subject_to(impulse[0] - mu * impulse[1] <= 0)
    ocp.subject_to(-impulse[0] - mu * impulse[1] <= 0)
    # liftoff: guard r = 0 moving up, map, thrust continuous
    s1 = stance.at_tf(s_x)
    ocp.subject_to(s1[0] == 0)
    ocp.subject_to(s1[2] <= 0)
    q_lo, qd_lo = model.stance_to_full(s1, foot_td[0], p)
    qd_lo_plus, _ = model.liftoff(q_lo, qd_lo, p)
    ocp.subject_to(reb.at_t0(r_x) == ca.vertcat(q_lo[0], q_lo[1], q_lo[3], qd_lo_plus[0], qd_lo_plus[1],
                                                 qd_lo_plus[3]))
    ocp.subject_to(reb.at_t0(r_F) == stance.at_tf(s_F))
    # apex: guard vy = 0 and clearance h
    r1 = reb.at_tf(r_x)
    ocp.subject_to(r1[4] == 0)
    q1, qd1 = model.flight_to_full(r1, p)
    ocp.subject_to(model.foot(q1, qd1, p)[0][1] == h)
    # periodic: theta, vx, omega, thrusts at the apex; no distance
    ocp.subject_to(ca.vertcat(r1[2], r1[3], r1[5]) == ca.vertcat(d0[2], d0[3], d0[5]))
    ocp.subject_to(reb.at_tf(r_F) == drop.at_t0(d_F))
    ocp.subject_to(r1[0] - d0[0] == 0)

    impulse_total = sum(st.integral(F[0] + F[1]) for st, _, F, _ in stages.values())
    duration = sum(st.T for st, *_ in stages.values())
    twr = impulse_total / (W * duration)
    ocp.add_objective(twr)
    s = problem.solver
    ocp.solver("ipopt", {
        "expand": True, "print_time": False, "record_time": True, "detect_simple_bounds": True,
        "ipopt": {"print_level": s.print_level, "max_iter": s.max_iter, "tol": s.tol,
                  "acceptable_tol": max(1e-6, 100 * s.tol), "mu_strategy": s.mu_strategy,
                  "linear_solver": "mumps", "sb": "yes"},
    })
    return ocp, twr, stages


# ---------------------------------------------------------------------------------------------
# workers: one timed first solve each, in a fresh process, result as one tagged JSON line
# ---------------------------------------------------------------------------------------------
def _worker_toolbox(problem_path: Path) -> dict:
    t_import = time.perf_counter()
    from mhrtrajopt.ocp import HopOptimizer, load_problem

    try:  # solve() imports the verification (and scipy.interpolate) lazily: an import, timed with the imports
        importlib.import_module("mhrtrajopt.ocp.verify")
    except ImportError:
        pass
    import_s = time.perf_counter() - t_import
    c0, t0 = time.process_time(), time.perf_counter()
    opt = HopOptimizer(load_problem(problem_path))
    t1 = time.perf_counter()
    sol = opt.solve()  # C1 guess, IPOPT, re-simulation; raises OCPFailure when IPOPT fails
    t2, c2 = time.perf_counter(), time.process_time()
    stats = sol.solver_stats
    ver = sol.verification
    return {
        "import_s": import_s,
        "total_s": t2 - t0,
        "total_cpu_s": c2 - c0,
        "build_s": t1 - t0,
        "first_solve_s": t2 - t1,
        # the IPOPT call's wall clock (IPOPT with its function evaluations; the toolbox's t_wall_ipopt)
        "ipopt_s": float(stats["t_wall_ipopt"]),
        "solver_build_s": float(stats.get("solver_build_time", math.nan)),
        "iterations": int(stats["iterations"]),
        "n_variables": int(stats["n_variables"]),
        "n_constraints": int(stats["n_constraints"]),
        "twr_cyc": sol.twr_cyc,
        "durations_s": {ph: float(sol.phase(ph).duration) for ph in ("drop", "stance", "rebound")},
        "return_status": stats["return_status"],
        "success": bool(sol.success),
        "verified": ver is not None and ver.completed,
        "max_apex_height_error_m": None if ver is None else ver.max_apex_height_error,
    }


def _worker_rockit(problem_path: Path, method: str) -> dict:
    t_import = time.perf_counter()
    import rockit  # noqa: F401  (import time counted apart, like the toolbox's)

    from mhrtrajopt.ocp import load_problem

    import_s = time.perf_counter() - t_import
    c0, t0 = time.process_time(), time.perf_counter()
    problem = load_problem(problem_path)
    ocp, twr, stages = build_rockit(problem, method)
    t1 = time.perf_counter()
    gist = ocp.gist  # forces rockit's (otherwise lazy) transcription, only to time it apart from the solve
    t2 = time.perf_counter()
    sol = ocp.solve()  # builds the IPOPT solver (expand) and solves
    t3, c3 = time.perf_counter(), time.process_time()
    stats = sol.stats
    status = stats.get("return_status", "unknown")
    opti = getattr(getattr(ocp, "_method", None), "opti", None)
    return {
        "import_s": import_s,
        "total_s": t3 - t0,
        "total_cpu_s": c3 - c0,
        "declare_s": t1 - t0,
        "transcribe_s": t2 - t1,
        "solve_call_s": t3 - t2,
        "ipopt_s": float(stats["t_wall_total"]),  # the IPOPT call's wall clock (record_time)
        "iterations": int(stats["iter_count"]),
        "n_variables": int(gist.numel()),
        "n_constraints": int(opti.ng) if opti is not None and hasattr(opti, "ng") else None,
        "twr_cyc": float(sol.value(twr)),
        "durations_s": {ph: float(sol.value(st.T)) for ph, (st, *_) in stages.items()},
        "return_status": status,
        "success": status in ("Solve_Succeeded", "Solved_To_Acceptable_Level"),
    }


# ---------------------------------------------------------------------------------------------
# driver
# ---------------------------------------------------------------------------------------------
def _ensure_rockit(install: bool) -> str:
    """rockit-meco's version, installed with pip into this interpreter's environment if missing."""
    from importlib.metadata import PackageNotFoundError, version

    if importlib.util.find_spec("rockit") is None:
        if not install:
            raise SystemExit(f"rockit is not installed; run: {sys.executable} -m pip install '{ROCKIT_REQUIREMENT}' "
                             "(or pip install .[bench]), or drop --no-install")
        print(f"rockit is missing: installing {ROCKIT_REQUIREMENT} (an optional benchmark dependency) with "
              f"{sys.executable} -m pip", flush=True)
        done = subprocess.run([sys.executable, "-m", "pip", "install", ROCKIT_REQUIREMENT])
        importlib.invalidate_caches()
        if done.returncode != 0 or importlib.util.find_spec("rockit") is None:
            raise SystemExit(f"could not install {ROCKIT_REQUIREMENT} (pip exit {done.returncode}); "
                             "install it by hand and run again")
    try:
        return version("rockit-meco")
    except PackageNotFoundError:
        return "unknown"


def _child_env() -> dict:
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT)] + [p for p in env.get("PYTHONPATH", "").split(os.pathsep) if p])
    for key in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):  # as in CI
        env.setdefault(key, "1")
    env.setdefault("MPLBACKEND", "Agg")
    # both sides run from byte-compiled modules, as a pip install leaves them (the warm-up run writes any
    # missing .pyc): a shell with PYTHONDONTWRITEBYTECODE would otherwise compile the modules a side imports
    # lazily inside its timed span in every process (measured: 2 ms of the toolbox's)
    env.pop("PYTHONDONTWRITEBYTECODE", None)
    return env


def _run_child(side: str, problem: Path, timeout: float) -> dict:
    cmd = [sys.executable, str(Path(__file__).resolve()), "--worker", side, "--problem", str(problem)]
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, capture_output=True, text=True, env=_child_env(), timeout=timeout)
    wall = time.perf_counter() - t0
    lines = [ln for ln in proc.stdout.splitlines() if ln.startswith(_RESULT_TAG)]
    if proc.returncode != 0 or not lines:
        tail = "\n".join((proc.stderr or proc.stdout).strip().splitlines()[-15:])
        return {"success": False, "error": f"worker '{side}' exited {proc.returncode}: {tail}",
                "process_wall_s": wall}
    out = json.loads(lines[-1][len(_RESULT_TAG):])
    out["process_wall_s"] = wall
    return out


def _summary(runs: list[dict]) -> dict:
    """min/median/max of every numeric figure; the other fields from the last run."""
    out: dict = {}
    for key, value in runs[-1].items():
        values = [r[key] for r in runs if isinstance(r.get(key), (int, float)) and not isinstance(r.get(key), bool)]
        if values and len(values) == len(runs):
            out[key] = {"min": min(values), "median": statistics.median(values), "max": max(values)}
        else:
            out[key] = value
    out["all_succeeded"] = all(r.get("success") for r in runs)
    return out


def _fmt(s: dict, key: str, scale: float = 1000.0, digits: int = 0) -> str:
    v = s.get(key)
    if not isinstance(v, dict):
        return "-"
    return f"{scale * v['median']:.{digits}f} ({scale * v['min']:.{digits}f}-{scale * v['max']:.{digits}f})"


def _markdown(result: dict) -> str:
    meta, tb, rk = result["meta"], result["toolbox"], result["rockit"]
    primary = meta["methods"][0]
    ratios = result["ratios"]
    lines = [
        f"# Toolbox optimiser vs rockit, same model, same run ({meta['problem']})", "",
        f"Median (min-max) of {meta['repeats']} repeats after {meta['warmup']} untimed, each side in a fresh Python "
        f"process per repeat, sides alternating; {meta['cores']} cores (os.cpu_count()), load average "
        f"{meta['load_average_start']} at the start and {meta['load_average_end']} at the end (a shared machine); "
        f"mhrtrajopt {meta['mhrtrajopt']}, rockit-meco {meta['rockit']}, CasADi {meta['casadi']}, IPOPT + MUMPS, "
        f"tol {meta['tol']:g}, OMP_NUM_THREADS={meta['omp_num_threads']}, Python {meta['python']}. "
        f"Status: **{result['status']}**.", "",
        "| side | build + first solve [ms] | its CPU time [ms] | IPOPT only [ms] | iterations | variables | TWR_cyc "
        "| whole process [ms] |",
        "|---|---|---|---|---|---|---|---|",
    ]
    if "total_s" in tb:
        lines.append(f"| toolbox, Hermite-Simpson | {_fmt(tb, 'total_s')} | {_fmt(tb, 'total_cpu_s')} | "
                     f"{_fmt(tb, 'ipopt_s')} | "
                     f"{tb['iterations']['median']:.0f} | {tb['n_variables']['median']:.0f} | "
                     f"{tb['twr_cyc']['median']:.6f} | {_fmt(tb, 'process_wall_s')} |")
    else:
        lines.append(f"| toolbox | failed: {str(tb.get('error', ''))[:300]} | | | | | | |")
    for m in meta["methods"]:
        s = rk[m]
        if "total_s" not in s:
            lines.append(f"| rockit {m} | failed: {str(s.get('error', ''))[:300]} | | | | | | |")
            continue
        lines.append(f"| rockit {m}{' (primary)' if m == primary else ''} | {_fmt(s, 'total_s')} | "
                     f"{_fmt(s, 'total_cpu_s')} | {_fmt(s, 'ipopt_s')} | {s['iterations']['median']:.0f} | "
                     f"{s['n_variables']['median']:.0f} | {s['twr_cyc']['median']:.6f} | "
                     f"{_fmt(s, 'process_wall_s')} |")
    lines += ["", "Ratios rockit / toolbox of the medians (> 1: the toolbox is faster); TWR_cyc difference "
              f"rockit - toolbox, relative (allowed: {100 * meta['tolerance']:.2g} %):", "",
              "| rockit method | build + first solve | its CPU time | IPOPT only | whole process "
              "| TWR_cyc difference |",
              "|---|---|---|---|---|---|"]
    for m in meta["methods"]:
        r = ratios.get(m)
        if r:
            lines.append(f"| {m}{' (primary)' if m == primary else ''} | **{r['total']:.2f}x** | "
                         f"{r['total_cpu']:.2f}x | {r['ipopt']:.2f}x | {r['process']:.2f}x | "
                         f"{100 * r['twr_rel_diff']:+.3f} % |")
    durs = [("toolbox", tb)] + [(f"rockit {m}", rk[m]) for m in meta["methods"]]
    durs = [f"{name} " + "/".join(f"{1000 * v:.1f}" for v in s["durations_s"].values())
            for name, s in durs if isinstance(s.get("durations_s"), dict)]
    lines += ["", "Phase durations at the optimum, drop/stance/rebound [ms]: " + "; ".join(durs) + "."]
    if primary in ratios:
        fastest = min(ratios, key=lambda m: ratios[m]["total"])
        closest = " (the transcription closest to the toolbox's)" if primary == "radau2" else ""
        conservative = (f", {ratios[fastest]['total']:.2f}x against the fastest rockit method measured ({fastest})"
                        if fastest != primary else "")
        lines += ["", "Issue 15 asks for build + first solve >= 15x faster than rockit. Measured: "
                  f"**{ratios[primary]['total']:.2f}x** against rockit {primary}{closest}{conservative}."]
    lines += ["", "Where the time goes (medians [ms]):", ""]
    if "total_s" in tb:
        other = tb["first_solve_s"]["median"] - tb["ipopt_s"]["median"] - tb["solver_build_s"]["median"]
        lines.append(f"- toolbox: HopOptimizer (model Functions, NLP graph) {1000 * tb['build_s']['median']:.0f}; "
                     f"first solve {1000 * tb['first_solve_s']['median']:.0f} = IPOPT solver construction "
                     f"{1000 * tb['solver_build_s']['median']:.0f} + IPOPT {1000 * tb['ipopt_s']['median']:.0f} + "
                     f"C1 guess, re-simulation verification and solution assembly {1000 * other:.0f}.")
    for m in meta["methods"]:
        s = rk[m]
        if "declare_s" in s:
            build = s["solve_call_s"]["median"] - s["ipopt_s"]["median"]
            lines.append(f"- rockit {m}: declaring the OCP {1000 * s['declare_s']['median']:.0f}; rockit's "
                         f"transcription {1000 * s['transcribe_s']['median']:.0f}; ocp.solve() "
                         f"{1000 * s['solve_call_s']['median']:.0f} = building the expanded IPOPT solver "
                         f"{1000 * build:.0f} + IPOPT {1000 * s['ipopt_s']['median']:.0f}.")
    imp = [f"toolbox {_fmt(tb, 'import_s')}"] + [f"rockit {m} {_fmt(rk[m], 'import_s')}" for m in meta["methods"]
                                                 if "import_s" in rk[m]]
    lines += ["", "What each time includes:", "",
              "- **toolbox, build + first solve**: `HopOptimizer(load_problem(path))` (model Functions, NLP graph) "
              "and the first `.solve()`: the simulated C1 guess, building the IPOPT solver, IPOPT, the "
              "re-simulation verification of the optimum.",
              "- **rockit, build + first solve**: `load_problem` (for the numbers), `hopper_model()`, declaring the "
              "three-stage OCP with its guess, rockit's transcription and `ocp.solve()` (building the expanded "
              "IPOPT solver, IPOPT). No verification. Guess: per phase constant states (drop: CM at half the "
              "height, falling at half the touchdown speed; stance: half the band stretch that stores the "
              "touchdown energy; rebound: mirrored), durations from free fall and the band's half period, "
              "thrusts and commands zero.",
              "- **its CPU time**: the process's CPU time over the same span (less sensitive than the wall clock to "
              "other work on a shared machine).",
              "- **IPOPT only**: the wall clock of the IPOPT call (IPOPT with its function evaluations).",
              "- **whole process**: interpreter start, imports, the above and exit, timed from the parent.",
              f"- Imports, in neither of the first two (median, min-max [ms]; the toolbox's include "
              f"`mhrtrajopt.ocp.verify`, which `.solve()` would import on first use): {'; '.join(imp)}.", "",
              "Methods: toolbox: separated Hermite-Simpson (states and controls at knots and midpoints, path "
              "constraints at every point). rockit (controls piecewise constant per interval, path constraints "
              "and bounds at every point that has a state): "
              + "; ".join(f"{m}: {meta['method_descriptions'][m]}" for m in meta["methods"]) + ". "
              "Both sides use the toolbox's model Functions and the same constraints, bounds and interval counts "
              "20/15/20 (see `benchmarks/bench_rockit.py`). rockit gets the fastest formulation found: one vector "
              "constraint per kind and phase (tried with one `subject_to` per bound row: rockit's transcription "
              "took 5.4 s instead of 2.1 s, single runs), `expand`, `detect_simple_bounds`, constant numeric "
              "guesses. "
              "Run: `python benchmarks/bench_rockit.py`."]
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=7, help="timed repeats per side (default 7)")
    parser.add_argument("--warmup", type=int, default=1, help="untimed runs per side first (default 1)")
    parser.add_argument("--methods", nargs="+", default=list(METHODS),
                        help=f"rockit methods, the first gives the headline ratio; valid: {', '.join(METHODS)}")
    parser.add_argument("--tolerance", type=float, default=0.005,
                        help="allowed relative TWR_cyc difference (default 0.005, the toolbox's mesh-convergence "
                             "tolerance)")
    parser.add_argument("--problem", type=Path, default=PROBLEM)
    parser.add_argument("--out", type=Path, default=ROOT / "results" / "benchmarks")
    parser.add_argument("--no-install", action="store_true", help="do not pip-install rockit-meco when missing")
    parser.add_argument("--timeout", type=float, default=600.0, help="per worker process [s]")
    parser.add_argument("--worker", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)

    if args.worker:
        out = _worker_toolbox(args.problem) if args.worker == "toolbox" else _worker_rockit(args.problem, args.worker)
        print(_RESULT_TAG + json.dumps(out), flush=True)
        return 0

    bad = [m for m in args.methods if m not in METHODS]
    if bad:
        parser.error(f"--methods: unknown {bad}; valid: {', '.join(METHODS)}")
    if args.repeats < 1 or args.warmup < 0:
        parser.error("--repeats must be >= 1 and --warmup >= 0")
    if not 0 < args.tolerance < 1:
        parser.error(f"--tolerance = {args.tolerance}: a relative difference in (0, 1)")
    if not args.problem.is_file():
        parser.error(f"--problem {args.problem}: no such file")
    rockit_version = _ensure_rockit(not args.no_install)
    import casadi

    from mhrtrajopt import __version__
    from mhrtrajopt.io import atomic_write_json, atomic_write_text
    from mhrtrajopt.ocp import load_problem

    problem = load_problem(args.problem)
    sides = ["toolbox", *args.methods]
    load_start = os.getloadavg() if hasattr(os, "getloadavg") else None
    for _ in range(args.warmup):
        for side in sides:
            _run_child(side, args.problem, args.timeout)
    runs: dict[str, list[dict]] = {side: [] for side in sides}
    for i in range(args.repeats):
        for side in sides:
            r = _run_child(side, args.problem, args.timeout)
            runs[side].append(r)
            print(f"repeat {i + 1}/{args.repeats} {side:10s} " + (
                f"build + first solve {1000 * r['total_s']:7.0f} ms, IPOPT {1000 * r['ipopt_s']:6.0f} ms "
                f"({r['iterations']} it), TWR_cyc {r['twr_cyc']:.6f}, process {1000 * r['process_wall_s']:.0f} ms"
                if r.get("success") else f"FAILED: {r.get('error', r.get('return_status'))}"), flush=True)

    ok_runs = {side: [r for r in rs if "total_s" in r] for side, rs in runs.items()}
    toolbox = _summary(ok_runs["toolbox"]) if ok_runs["toolbox"] else {"error": runs["toolbox"][-1].get("error")}
    rockit_s = {m: (_summary(ok_runs[m]) if ok_runs[m] else {"error": runs[m][-1].get("error")}) for m in args.methods}
    ratios, ok = {}, bool(ok_runs["toolbox"]) and all(r.get("success") for r in runs["toolbox"])
    for m in args.methods:
        s = rockit_s[m]
        ok = ok and bool(ok_runs[m]) and all(r.get("success") for r in runs[m])
        if "total_s" not in s or "total_s" not in toolbox:
            continue
        diffs = [abs(r["twr_cyc"] - t["twr_cyc"]) / t["twr_cyc"] for r, t in zip(ok_runs[m], ok_runs["toolbox"])]
        rel = (s["twr_cyc"]["median"] - toolbox["twr_cyc"]["median"]) / toolbox["twr_cyc"]["median"]
        ok = ok and max(diffs) <= args.tolerance
        ratios[m] = {key: s[f]["median"] / toolbox[f]["median"] for key, f in
                     (("total", "total_s"), ("total_cpu", "total_cpu_s"), ("ipopt", "ipopt_s"),
                      ("process", "process_wall_s"))}
        ratios[m].update(twr_rel_diff=rel, twr_rel_diff_max_abs=max(diffs))
    status = "ok" if ok else "failed"
    meta = {
        "problem": args.problem.name, "repeats": args.repeats, "warmup": args.warmup, "statistic": "median",
        "cores": os.cpu_count(), "load_average_start": [round(x, 2) for x in load_start] if load_start else None,
        "load_average_end": None,
        "machine": platform.machine(), "python": platform.python_version(), "mhrtrajopt": __version__,
        "rockit": rockit_version, "casadi": casadi.__version__, "linear_solver": "mumps",
        "tol": problem.solver.tol, "methods": args.methods,
        "method_descriptions": {m: METHODS[m] for m in args.methods},
        "tolerance": args.tolerance, "omp_num_threads": _child_env()["OMP_NUM_THREADS"],
        "ratio": "rockit median / toolbox median (> 1: the toolbox is faster)",
    }
    meta["load_average_end"] = [round(x, 2) for x in os.getloadavg()] if hasattr(os, "getloadavg") else None
    result = {"meta": meta, "status": status, "toolbox": toolbox, "rockit": rockit_s, "ratios": ratios, "runs": runs}
    atomic_write_json(args.out / "rockit.json", result)
    atomic_write_text(args.out / "rockit.md", _markdown(result))
    for m, r in ratios.items():
        print(f"rockit {m} / toolbox: build + first solve {r['total']:.2f}x, IPOPT {r['ipopt']:.2f}x, "
              f"TWR_cyc {100 * r['twr_rel_diff']:+.3f} %")
    print(f"status: {status}; wrote {args.out / 'rockit.json'} and rockit.md")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
