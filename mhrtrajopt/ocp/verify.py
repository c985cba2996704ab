"""Verification of optimal hops by re-simulation in the hybrid simulator.

The optimal *actual* pair-thrust profile of each phase is played back, as a
function of the time since the phase started, in the event-detecting
simulator (ideal motors, since the profile is already the lagged thrust);
the simulator's own guards end the phases. The report compares apex heights
and phase durations with the optimum, gives the largest path-constraint
violation on a dense grid between the collocation points, and the energy
ledger closure of both the optimum and the re-simulation.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.optimize import brentq

from mhrtrajopt.model.parameters import Robot
from mhrtrajopt.sim.policy import HybridState, Phase
from mhrtrajopt.sim.simulator import ApexState, SimulationOptions, simulate, simulate_hop

__all__ = ["PlaybackPolicy", "verify_solution", "max_reachable_height", "dense_violation", "thrust_profiles"]


@dataclass(frozen=True)
class PlaybackPolicy:
    """Plays back per-phase thrust profiles; holds the end value past a phase's end.

    ``profiles`` maps a phase name to ``(duration, interpolant)``: the interpolant,
    called on the normalised time ``t / duration``, gives the actual collective and
    differential thrust ``(U1, U2)`` [N] (one row per time), as the transcription
    interpolates the optimum (see :func:`thrust_profiles`).
    """

    profiles: dict  # phase name -> (duration [s], PPoly of (U1, U2) in normalised time)

    def __call__(self, phase: Phase, t: float, state: HybridState) -> tuple[float, float]:
        duration, interp = self.profiles[phase.value]
        tau = min(max(t / duration, 0.0), 1.0) if duration > 0 else 1.0
        u1, u2 = interp(tau)
        return max(0.0, float(u1)), float(u2)

    def describe(self) -> dict:
        return {"strategy": "playback of an optimal thrust profile"}


def _phase_data(solution, hop: int, traj) -> tuple:
    """``(ocp phase, transcription, tau, X, dX/dtau, u_tau, U)`` of one optimised phase."""
    from mhrtrajopt.ocp.phases import ocp_model, trajectory_states

    problem = solution.problem
    lag = problem.motor_model.value == "lag"
    phase = ocp_model(solution.robot.model, lag).phase(traj.phase)
    tr = problem.phase_transcription(traj.phase)
    T = traj.duration
    tau = (traj.t - traj.t[0]) / T if T > 0 else np.linspace(0.0, 1.0, traj.t.size)
    X = trajectory_states(traj, phase, lag)
    t_cmd, *rows = solution.commands[hop][traj.phase]
    u_tau = (np.asarray(t_cmd) - traj.t[0]) / T if T > 0 else np.linspace(0.0, 1.0, len(t_cmd))
    Uv = np.vstack([np.asarray(r, dtype=float) for r in rows])
    index = _control_index(tau, u_tau)
    p = solution.robot.to_vector()
    c = np.array([[traj.foot_x]]) if traj.foot_x is not None else np.zeros((0, 1))
    K = tau.size
    xdot, _, _ = phase.function.map(K)(X, Uv[:, index], np.tile(p[:, None], (1, K)), np.tile(c, (1, K)))
    return phase, tr, tau, X, T * np.asarray(xdot, dtype=float), u_tau, Uv


def _control_index(tau: np.ndarray, u_tau: np.ndarray) -> np.ndarray:
    """For every state point, the control point acting there (the same time, else the next one)."""
    return np.clip(np.searchsorted(u_tau, tau - 1e-12), 0, u_tau.size - 1)


def thrust_profiles(solution, hop: int) -> dict:
    """Per phase of hop ``hop``: ``(duration, interpolant of the actual (U1, U2))`` for :class:`PlaybackPolicy`.

    With the motor lag the actual thrust is a state, interpolated as the transcription
    interpolates states; with ideal motors it is the control, interpolated as the
    transcription interpolates controls. The model's collective map is linear, so it is
    applied to the interpolant's data.
    """
    collective = solution.robot.model.actuators.collective
    out = {}
    for traj in solution.hops[hop]:
        phase, tr, tau, X, dX, u_tau, Uv = _phase_data(solution, hop, traj)
        if solution.problem.motor_model.value == "lag":
            n = Uv.shape[0]
            F, dF = X[-n:], dX[-n:]
            U = np.vstack(collective.map(F.shape[1])(F))
            dU = np.vstack(collective.map(dF.shape[1])(dF))
            interp = tr.state_interpolant(tau, U, dU)
        else:
            interp = tr.control_interpolant(u_tau, np.vstack(collective.map(Uv.shape[1])(Uv)))
        out[traj.phase] = (traj.duration, interp)
    return out


def dense_violation(solution, subdivisions: int = 4) -> dict[str, Any]:
    """Largest path-constraint violation between collocation points (the transcription's interpolants).

    Every path check the optimiser imposes is evaluated at ``subdivisions`` points inside
    each interval between collocation points. Returns the value [N or m] and where it
    happens (hop, phase, time).
    """
    from mhrtrajopt.ocp.transcription import interpolate

    p = solution.robot.to_vector()
    worst = {"value": 0.0, "where": None}
    for i, phases in enumerate(solution.hops):
        for traj in phases:
            phase, tr, tau, X, dX, u_tau, Uv = _phase_data(solution, i, traj)
            if not phase.path_labels:
                continue
            s = np.linspace(0, 1, subdivisions + 2)[1:-1]
            q = np.concatenate([tau[:-1] * (1 - a) + tau[1:] * a for a in s])
            Xd = interpolate(tr.state_interpolant(tau, X, dX), q)
            Ud = interpolate(tr.control_interpolant(u_tau, Uv), q)
            K = q.size
            c = np.array([[traj.foot_x]]) if traj.foot_x is not None else np.zeros((0, 1))
            _, _, path = phase.function.map(K)(Xd, Ud, np.tile(p[:, None], (1, K)), np.tile(c, (1, K)))
            v = np.maximum(-np.asarray(path, dtype=float), 0.0).max(axis=0)
            k = int(np.argmax(v))
            if v[k] > worst["value"]:
                worst = {"value": float(v[k]), "where": {"hop": i, "phase": traj.phase,
                                                          "t": float(traj.t[0] + q[k] * traj.duration)}}
    return worst


def verify_solution(solution) -> dict[str, Any]:
    """Re-simulate an optimal solution and compare (see the module docstring)."""
    robot: Robot = solution.robot
    ideal = robot.replace(tau_motor=0.0)
    opts = SimulationOptions()
    first = solution.hops[0][0]
    model = robot.model
    z0 = [float(getattr(first, name)[0]) for name in model.phase("drop").state.names]
    thrust = np.asarray(model.actuators.command(float(first.U1[0]), float(first.U2[0])), dtype=float).ravel()
    apex = ApexState(z=tuple(z0), thrust=tuple(float(v) for v in thrust))
    hops_report = []
    t0 = 0.0
    ok = True
    for i, phases in enumerate(solution.hops):
        profiles = thrust_profiles(solution, i)
        hop, nxt = simulate_hop(ideal, PlaybackPolicy(profiles), apex, index=i, t0=t0, options=opts)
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
            ok = False
        entry["ledger_residual_optimal"] = solution.ledgers[i].residual
        hops_report.append(entry)
        if nxt is None:
            break
        apex = nxt
        t0 = hop.phases[-1].t[-1]
    dense = dense_violation(solution)
    errors = [abs(h["apex_height_error"]) for h in hops_report if "apex_height_error" in h]
    return {
        "method": "playback of the optimal actual pair thrust per phase in the event-detecting simulator "
                  "(ideal motors), phases ended by the simulator's guards",
        "completed": ok and len(hops_report) == len(solution.hops),
        "max_apex_height_error": max(errors) if errors else math.nan,
        "max_phase_time_error": max((abs(v) for h in hops_report for v in h.get("phase_time_errors", {}).values()),
                                    default=math.nan),
        "max_dense_violation": dense["value"],
        "max_dense_violation_at": dense["where"],
        "max_ledger_residual_optimal": max(abs(lg.residual) for lg in solution.ledgers),
        "hops": hops_report,
    }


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
