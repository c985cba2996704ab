"""Verification of optimal hops by re-simulation in the hybrid simulator.

The optimal *actual* pair-thrust profile of each phase is played back, as a
function of the time since the phase started, in the event-detecting
simulator (ideal motors, since the profile is already the lagged thrust);
the simulator's own guards end the phases. The report compares apex heights
and phase durations with the optimum, gives the largest path-constraint
violation on a dense grid between the collocation points, and the energy
ledger closure of both the optimum and the re-simulation.

Each of these is a *check* with a value, the problem's tolerance (see
:class:`mhrtrajopt.ocp.problem.VerificationTolerances`) and whether it
passed; a re-simulation that does not complete every hop (a simulator check
such as friction or the stroke stops it, or it raises) fails the check
``completed``, and a value that could not be measured (nan) never passes.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.optimize import brentq

from mhrtrajopt.model.parameters import Robot
from mhrtrajopt.sim.policy import HybridState, Phase
from mhrtrajopt.sim.simulator import ApexState, SimulationOptions, simulate, simulate_hop

__all__ = ["PlaybackPolicy", "verify_solution", "verification_message", "max_reachable_height", "dense_violation",
           "CHECKS"]

#: The checks of a verification: name -> (what it measures, unit, scale to the display unit, display unit).
CHECKS = {
    "completed": ("hops re-simulated to their apex", "hops", 1.0, "hops"),
    "apex_height_error": ("apex height error", "m", 1e3, "mm"),
    "phase_time_error": ("phase time error", "s", 1e3, "ms"),
    "dense_violation": ("dense-grid path violation", "N or m", 1.0, "N or m"),
    "ledger_residual_optimal": ("energy-ledger residual of the optimum", "J", 1.0, "J"),
    "ledger_residual_simulated": ("energy-ledger residual of the re-simulation", "J", 1.0, "J"),
}


@dataclass(frozen=True)
class PlaybackPolicy:
    """Plays back per-phase thrust profiles; holds the end value past a phase's end.

    ``profiles`` maps a phase name to ``(t_in_phase, U1, U2)`` and, optionally,
    their time derivatives ``(dU1, dU2)``: with derivatives the profile is a
    piecewise-cubic Hermite interpolant (the collocation polynomial of a lagged
    thrust state), without them piecewise linear.
    """

    profiles: dict  # phase name -> (t, U1, U2[, dU1, dU2])

    def __post_init__(self) -> None:
        from scipy.interpolate import CubicHermiteSpline

        splines = {}
        for name, prof in self.profiles.items():
            t = np.asarray(prof[0], dtype=float)
            keep = np.concatenate([[True], np.diff(t) > 1e-12])
            if len(prof) == 5 and keep.sum() >= 2:
                splines[name] = tuple(CubicHermiteSpline(t[keep], np.asarray(v)[keep], np.asarray(dv)[keep])
                                      for v, dv in ((prof[1], prof[3]), (prof[2], prof[4])))
        object.__setattr__(self, "_splines", splines)

    def __call__(self, phase: Phase, t: float, state: HybridState) -> tuple[float, float]:
        t_grid, u1, u2 = self.profiles[phase.value][:3]
        spl = self._splines.get(phase.value)
        if spl is not None and t_grid[0] <= t <= t_grid[-1]:
            return max(0.0, float(spl[0](t))), float(spl[1](t))
        return float(np.interp(t, t_grid, u1)), float(np.interp(t, t_grid, u2))

    def describe(self) -> dict:
        return {"strategy": "playback of an optimal thrust profile"}


def dense_violation(solution, subdivisions: int = 4) -> dict[str, Any]:
    """Largest path-constraint violation between collocation points (linear interpolation).

    Returns the value [N or m], where it happens (hop, phase, time) and the
    largest violation at the points themselves.
    """
    from mhrtrajopt.ocp.phases import phase_functions, trajectory_states

    robot = solution.robot
    fns = phase_functions(solution.problem.motor_model.value == "lag")
    p = robot.to_vector()
    worst = {"value": 0.0, "where": None}
    for i, phases in enumerate(solution.hops):
        for traj in phases:
            kind = "stance" if traj.phase == "stance" else "flight"
            X = trajectory_states(traj, kind, fns.lag)
            U = np.vstack([0.5 * (traj.U1 + traj.U2), 0.5 * (traj.U1 - traj.U2)])  # with the lag only the states matter for the path values
            s = np.linspace(0, 1, subdivisions + 2)[1:-1]
            Xd = np.hstack([X[:, :-1] * (1 - a) + X[:, 1:] * a for a in s])
            Ud = np.hstack([U[:, :-1] * (1 - a) + U[:, 1:] * a for a in s])
            td = np.concatenate([traj.t[:-1] * (1 - a) + traj.t[1:] * a for a in s])
            K = Xd.shape[1]
            fun = getattr(fns, kind).map(K)
            _, _, path = fun(Xd, Ud, np.tile(p[:, None], (1, K)))
            path = np.asarray(path)
            if kind == "flight":
                v = np.maximum(-path[0], 0.0)
            else:
                Fx, Fy = path
                v = np.maximum.reduce([np.maximum(-Fy, 0), np.abs(Fx) - robot.mu_friction * Fy,
                                       Xd[0] - robot.r_max, -Xd[0]])
                v = np.maximum(v, 0.0)
            k = int(np.argmax(v))
            if v[k] > worst["value"]:
                worst = {"value": float(v[k]), "where": {"hop": i, "phase": traj.phase, "t": float(td[k])}}
    return worst


def _profile(solution, ph, hop: int) -> tuple:
    """Actual thrust of a phase, with its derivative from the motor lag when there is one."""
    t = ph.t - ph.t[0]
    if solution.problem.motor_model.value != "lag":
        return t, ph.U1, ph.U2
    _, f12, f34 = solution.commands[hop][ph.phase]
    c12, c34 = np.asarray(f12), np.asarray(f34)
    if c12.size == t.size - 1:  # Radau: the phase start carries the first collocation control
        c12, c34 = np.r_[c12[0], c12], np.r_[c34[0], c34]
    tau = solution.robot.tau_motor
    F12, F34 = 0.5 * (ph.U1 + ph.U2), 0.5 * (ph.U1 - ph.U2)
    d12, d34 = (c12 - F12) / tau, (c34 - F34) / tau
    return t, ph.U1, ph.U2, d12 + d34, d12 - d34


def _max_abs(values: list[float], complete: bool) -> float:
    """Largest magnitude, nan when some value could not be measured (``complete`` False) or none exists."""
    if not complete or not values:
        return math.nan
    return float(max(abs(v) for v in values))


def verify_solution(solution, tolerances=None) -> dict[str, Any]:
    """Re-simulate an optimal solution and check it (see the module docstring).

    Parameters
    ----------
    solution : OCPSolution
        A converged optimum.
    tolerances : VerificationTolerances, optional
        Default: the problem's (``solution.problem.verification``).

    Returns
    -------
    dict
        ``passed``, ``checks`` (one entry per check: ``name``, ``value``,
        ``tolerance``, ``unit``, ``passed``, ``detail``), ``tolerances``, the
        summary values (``max_apex_height_error`` [m], ...) and per-hop detail.
    """
    tol = tolerances or solution.problem.verification
    robot: Robot = solution.robot
    ideal = robot.replace(tau_motor=0.0)
    opts = SimulationOptions()
    first = solution.hops[0][0]
    z0 = (first.x[0], first.y[0], first.theta[0], first.vx[0], first.vy[0], first.omega[0])
    apex = ApexState(z=tuple(float(v) for v in z0),
                     thrust=(0.5 * float(first.U1[0] + first.U2[0]), 0.5 * float(first.U1[0] - first.U2[0])))
    hops_report = []
    t0 = 0.0
    problems: list[str] = []
    for i, phases in enumerate(solution.hops):
        profiles = {ph.phase: _profile(solution, ph, i) for ph in phases}
        try:
            hop, nxt = simulate_hop(ideal, PlaybackPolicy(profiles), apex, index=i, t0=t0, options=opts)
        except Exception as err:  # noqa: BLE001 - a simulator error is a failed re-simulation, reported as such
            problems.append(f"hop {i}: the simulator raised {type(err).__name__}: {err}")
            hops_report.append({"hop": i, "completed": False, "failure": f"{type(err).__name__}: {err}",
                                "violations": [], "ledger_residual_optimal": solution.ledgers[i].residual})
            break
        entry: dict[str, Any] = {"hop": i, "completed": hop.completed, "failure": hop.failure,
                                 "violations": [vars(v) for v in hop.violations]}
        target = solution.metrics["h_end"][i]
        if hop.completed:
            entry.update(
                h_r_simulated=hop.h_r, h_r_optimal=target, apex_height_error=hop.h_r - target,
                phase_time_errors={ph.phase: hop.durations[ph.phase] - ph.duration for ph in phases},
                ledger_residual_simulated=hop.ledger.residual,
                twr_cyc_simulated=hop.twr_cyc, mu_required_simulated=hop.mu_required,
            )
        else:
            detail = "; ".join(f"{v['kind']} in {v['phase']} at t = {v['t_in_phase']:.4g} s into the phase "
                               f"({v['detail']})" for v in entry["violations"])
            problems.append(f"hop {i}: {detail or (hop.failure or 'no apex reached')}")
        entry["ledger_residual_optimal"] = solution.ledgers[i].residual
        hops_report.append(entry)
        if nxt is None:
            break
        apex = nxt
        t0 = hop.phases[-1].t[-1]
    dense = dense_violation(solution)
    n_hops = len(solution.hops)
    completed = not problems and len(hops_report) == n_hops and all(h["completed"] for h in hops_report)
    if not problems and not completed:
        problems.append(f"only {sum(h['completed'] for h in hops_report)} of {n_hops} hops were re-simulated")
    measured = [h for h in hops_report if h["completed"]]
    values = {
        "completed": float(sum(h["completed"] for h in hops_report)),
        "apex_height_error": _max_abs([h["apex_height_error"] for h in measured], completed),
        "phase_time_error": _max_abs([v for h in measured for v in h["phase_time_errors"].values()], completed),
        "dense_violation": float(dense["value"]),
        "ledger_residual_optimal": _max_abs([lg.residual for lg in solution.ledgers], True),
        "ledger_residual_simulated": _max_abs([h["ledger_residual_simulated"] for h in measured], completed),
    }
    limits = {
        "completed": float(n_hops), "apex_height_error": tol.apex_height_error,
        "phase_time_error": tol.phase_time_error, "dense_violation": tol.dense_violation,
        "ledger_residual_optimal": tol.ledger_residual, "ledger_residual_simulated": tol.ledger_residual,
    }
    checks = []
    for name, (what, unit, _, _) in CHECKS.items():
        value, limit = values[name], limits[name]
        if name == "completed":
            passed = completed
            detail = "every hop reached its apex" if passed else "; ".join(problems)
        else:
            passed = bool(value <= limit)  # nan never passes
            detail = "" if not math.isnan(value) else "not measured: the re-simulation did not complete"
            if name == "dense_violation" and dense["where"] is not None:
                detail = "largest at hop {hop}, {phase}, t = {t:.4g} s".format(**dense["where"])
        checks.append({"name": name, "what": what, "value": value, "tolerance": limit, "unit": unit,
                       "passed": passed, "detail": detail})
    return {
        "method": "playback of the optimal actual pair thrust per phase in the event-detecting simulator "
                  "(ideal motors), phases ended by the simulator's guards",
        "passed": all(c["passed"] for c in checks),
        "checks": checks,
        "tolerances": dataclasses.asdict(tol),
        "completed": completed,
        "max_apex_height_error": values["apex_height_error"],
        "max_phase_time_error": values["phase_time_error"],
        "max_dense_violation": dense["value"],
        "max_dense_violation_at": dense["where"],
        "max_ledger_residual_optimal": values["ledger_residual_optimal"],
        "max_ledger_residual_simulated": values["ledger_residual_simulated"],
        "hops": hops_report,
    }


def _shown(check: dict) -> str:
    _, _, scale, unit = CHECKS[check["name"]]
    value, limit = check["value"], check["tolerance"]
    text = "not measured" if math.isnan(value) else f"{scale * value:.4g} {unit}"
    return f"{check['what']} {text} (tolerance {scale * limit:.4g} {unit})"


def verification_message(report: dict, method: str | None = None) -> str:
    """What failed in a verification report, by how much, and what to change ("" when it passed).

    ``method`` is the transcription's name (for the advice).
    """
    failed = [c for c in report["checks"] if not c["passed"]]
    if not failed:
        return ""
    parts = []
    for c in failed:
        if c["name"] == "completed":
            parts.append(f"the re-simulation did not complete ({c['detail']})")
        elif not math.isnan(c["value"]):
            parts.append(_shown(c))
    text = "the optimum does not re-verify: " + "; ".join(parts) + "."
    if any(c["name"] == "completed" for c in failed):
        text += (" The event-detecting simulator stopped the played-back optimum: it breaks a check the simulator "
                 "applies (see verification['hops'], also in solution.json).")
    else:
        other = " or hermite-simpson instead of trapezoidal" if method == "trapezoidal" else ""
        text += (f" The transcription is too coarse for this hop: use more intervals (e.g. twice as many){other}; "
                 "or, if this accuracy is enough, loosen the [verification] tolerances.")
    return text


@dataclass(frozen=True)
class _FullThrustWhileRising:
    weight: float
    alpha: float

    def __call__(self, phase: Phase, t: float, state: HybridState) -> tuple[float, float]:
        rising = state.vy >= 0.0 if phase is Phase.REBOUND else (phase is Phase.STANCE and state.rdot < 0.0)
        return (self.alpha * self.weight if rising else 0.0), 0.0

    def switching_functions(self, phase: Phase):
        return [lambda t, s: -s.rdot] if phase is Phase.STANCE else []


@functools.lru_cache(maxsize=64)
def max_reachable_height(robot: Robot, alpha_limit: float) -> float:
    """Largest periodic hop height with full thrust whenever the robot rises [m] (inf if ``alpha >= 1``)."""
    if alpha_limit >= 1.0:
        return math.inf
    policy = _FullThrustWhileRising(robot.weight, alpha_limit)
    opts = SimulationOptions(rtol=1e-8, atol=1e-8, store_time_series=False)

    @functools.cache  # brentq evaluates the bracket ends again
    def excess(h: float) -> float:
        res = simulate(robot, policy, h, options=opts)
        return (res.hops[0].h_r - h) if res.termination == "completed" else -h

    lo, hi = 0.05, 60.0  # a drop from 60 m lasts ~5 s, well inside the phase time limit
    if excess(lo) <= 0:
        return 0.0
    if excess(hi) > 0:
        return hi
    return brentq(excess, lo, hi, xtol=1e-3)
