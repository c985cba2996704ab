"""Initial guesses for the hop NLP from simulated prescribed strategies.

The default guess simulates criterion C1 (constant rebound thrust while
rising) at the ``alpha_p`` that takes the robot from the start height to the
end height (one hop, or the whole chain), and samples the simulated phases
onto the collocation grids. The ``alpha_p`` comes from the rebound's energy
balance on a passive hop (:func:`energy_balance_alpha`), checked and, for a
chain, corrected on the simulator: two simulations for one hop, instead of a
root search over a dozen.
"""

from __future__ import annotations

import functools
import math
from typing import Sequence

import numpy as np
from mhrtrajopt.roots import brentq

from mhrtrajopt.model.parameters import Robot
from mhrtrajopt.ocp.builder import HopNLP
from mhrtrajopt.ocp.phases import actuator_forces, trajectory_states
from mhrtrajopt.sim.policy import ConstantReboundThrust, Phase
from mhrtrajopt.sim.results import PhaseTrajectory, SimulationResult
from mhrtrajopt.sim.simulator import SimulationOptions, simulate

__all__ = ["c1_guess_simulation", "energy_balance_alpha", "guess_from_simulation"]

# a guess need not be feasible: record slip/stroke violations instead of stopping. It needs no 1e-10
# accuracy either (the optimiser only starts from it): 1e-8 is about 30 % cheaper per simulation.
_GUESS = SimulationOptions(rtol=1e-8, atol=1e-8, stop_on_violation=False)
#: the guess is accepted when the simulated C1 hop ends this close to the target height [m] ...
_HEIGHT_TOL_ABS = 1e-3
#: ... or this close relative to it [-]
_HEIGHT_TOL_REL = 2.5e-4
#: most energy-balance steps before the bisection fallback [-]
_MAX_STEPS = 6


def _final_height_sim(robot: Robot, alpha: float, h0: float, hops: int) -> SimulationResult:
    return simulate(robot, ConstantReboundThrust(alpha, robot.weight), h0, hops, options=_GUESS)


def _final_height(res: SimulationResult) -> float:
    """The last apex of a C1 simulation for the search [m]: ``inf`` when still rising at the time limit."""
    if res.termination == "no_rebound" and res.hops[-1].phases[-1].phase == "rebound":
        return math.inf  # still rising at the time limit: far above any target
    if res.termination != "completed":
        # the highest apex reached before the hop that failed: a climb that overshoots until the
        # foot unloads early counts as too high, one that dies at the start as too low
        return float(max(h.h_d for h in res.hops))
    return float(res.hops[-1].h_r)


def _rise(robot: Robot, v2: float, alpha: float) -> float:
    """Apex clearance of a vertical C1 rise from liftoff (foot on the ground) [m].

    Point-mass rise under gravity, quadratic drag ``k_drag v|v|`` and the thrust
    ``alpha m_T g`` through the first-order motor lag ``tau_motor`` from zero at
    liftoff: the lagged thrust acts as ideal thrust started ``alpha g tau`` slower
    and ``alpha g tau**2`` higher (exact without drag once ``t >> tau``), and
    the faster start loses ``2 k_drag v alpha g tau**2 / m_T`` more speed to drag
    (first order in ``tau``).
    """
    g, m, k, tau = robot.g, robot.m_total, robot.k_drag, robot.tau_motor
    v0 = math.sqrt(max(v2, 0.0))
    # the lag's deficit alpha g tau exp(-t / tau) in speed also adds drag 2 k v0 alpha g tau**2 / m
    v = v0 - alpha * g * tau * (1.0 + 2.0 * k * v0 * tau / m)
    g_eff = g * (1.0 - alpha)
    if v <= 0.0:
        return alpha * g * tau * tau
    if k > 0.0:
        return m / (2.0 * k) * math.log1p(k * v * v / (m * g_eff)) + alpha * g * tau * tau
    return v * v / (2.0 * g_eff) + alpha * g * tau * tau


def _liftoff_speed2(robot: Robot, h_apex: float, alpha: float) -> float:
    """The squared liftoff speed [m^2/s^2] that :func:`_rise` maps to ``h_apex`` under ``alpha`` (bisection)."""
    lo, hi = 0.0, 1.0
    while _rise(robot, hi, alpha) < h_apex and hi < 1e8:
        hi *= 4.0
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if _rise(robot, mid, alpha) < h_apex else (lo, mid)
    return 0.5 * (lo + hi)


def _restitutions(robot: Robot, sim: SimulationResult, alpha: float) -> list[float]:
    """Per hop of a C1 simulation at ``alpha``: liftoff over drop-start kinetic energy, ``v_lo**2 / (2 g h_d)`` [-].

    The liftoff speed is the one :func:`_rise` maps to the hop's apex: the
    stance's losses (impact, band damping, liftoff) and the drop's drag and
    residual thrust lumped into one number per hop, read off the model's
    simulated hop.
    """
    return [_liftoff_speed2(robot, float(h.h_r), alpha) / (2.0 * robot.g * float(h.h_d)) for h in sim.hops]


def _chain_height(robot: Robot, restitutions: Sequence[float], h_start: float, alpha: float) -> float:
    """Final apex of hops with these restitutions under C1 ``alpha`` (:func:`_rise` per hop) [m]."""
    h = h_start
    for e in restitutions:
        h = _rise(robot, e * 2.0 * robot.g * h, alpha)
    return h


def energy_balance_alpha(robot: Robot, restitutions: Sequence[float], h_start: float, h_end: float,
                         alpha_limit: float) -> float:
    """The C1 ``alpha_p`` that the hops' energy balance says takes ``h_start`` to ``h_end`` [-].

    C1 thrusts only in the rebound, so per hop the stance's losses are one
    restitution (liftoff kinetic energy over the drop height's potential
    energy, :func:`_restitutions` of a simulated hop: a passive hop for the
    first estimate); the rebound's balance (potential energy gained = liftoff
    kinetic energy + thrust work - drag, the motor lag's thrust deficit
    included) gives each apex. Heights are apex foot clearances [m] (zero at
    liftoff, for the hopper and the SLIP alike). Bisection on the analytic
    balance: microseconds.

    Parameters
    ----------
    robot : Robot
        The robot.
    restitutions : sequence of float
        One stance restitution per hop [-].
    h_start, h_end : float
        Start and target apex heights [m].
    alpha_limit : float
        Upper limit of ``alpha_p`` [-].

    Returns
    -------
    float
        ``alpha_p`` in ``[0, alpha_limit]`` [-] (``alpha_limit`` when even it falls short).
    """
    if _chain_height(robot, restitutions, h_start, 0.0) >= h_end:
        return 0.0
    if _chain_height(robot, restitutions, h_start, alpha_limit) <= h_end:
        return alpha_limit
    lo, hi = 0.0, alpha_limit
    for _ in range(50):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if _chain_height(robot, restitutions, h_start, mid) < h_end else (lo, mid)
    return 0.5 * (lo + hi)


@functools.lru_cache(maxsize=64)
def c1_guess_simulation(robot: Robot, h_start: float, h_end: float, hops: int = 1,
                        alpha_limit: float | None = None) -> tuple[SimulationResult, float]:
    """Simulate C1 at the ``alpha_p`` that reaches ``h_end`` from ``h_start`` in ``hops`` hops.

    A passive hop (``alpha_p = 0``; its stance is C1's) gives the stance
    restitution and :func:`energy_balance_alpha` the ``alpha_p`` that reaches
    the height; the C1 simulation at it is the guess when it ends within 1 mm
    or 0.025 % of ``h_end`` (for one hop it does: two simulations), else the
    restitutions of that simulation give the next ``alpha_p``, then secant
    steps (a chain: four or five simulations); bisection on the simulator is
    the fallback. When even the limit does not reach ``h_end`` the limit is used
    (the optimiser may still find a way, e.g. with stance thrust), 0 when the
    passive hop already reaches it.

    A pure function of its arguments (the robot is an immutable value),
    cached: a second solve of the same numbers simulates nothing. Do not
    change the returned arrays.

    Parameters
    ----------
    robot : Robot
        The robot.
    h_start, h_end : float
        Start and target apex heights [m].
    hops : int
        Number of hops.
    alpha_limit : float, optional
        Upper limit of ``alpha_p`` [-] (default ``robot.alpha_max``; at most 0.95).

    Returns
    -------
    (SimulationResult, float)
        The simulation (with time series) and ``alpha_p`` [-].
    """
    hi = min(0.95, alpha_limit if alpha_limit is not None else robot.alpha_max)
    tol = max(_HEIGHT_TOL_ABS, _HEIGHT_TOL_REL * h_end)
    sims: dict[float, SimulationResult] = {}

    def miss(a: float) -> float:
        if a not in sims:
            sims[a] = _final_height_sim(robot, a, h_start, hops)
        return _final_height(sims[a]) - h_end

    def done(a: float) -> tuple[SimulationResult, float]:
        miss(a)
        return sims[a], a

    # a passive first hop: its restitution for every hop of the chain
    passive = _final_height_sim(robot, 0.0, h_start, 1) if hops > 1 else None
    if passive is not None and passive.termination == "completed" and math.isfinite(passive.hops[0].h_r):
        e0 = _restitutions(robot, passive, 0.0)
        a, tried = energy_balance_alpha(robot, e0 * hops, h_start, h_end, hi), []
    else:
        a, tried = 0.0, []
    for _ in range(_MAX_STEPS):
        f = miss(a)
        if abs(f) <= tol or (a == 0.0 and f > 0) or (a == hi and f < 0):
            return done(a)
        sim = sims[a]
        if not (math.isfinite(f) and sim.termination == "completed" and all(h.h_d > 0 for h in sim.hops)):
            break  # no apexes to read the restitutions from
        tried.append((a, f))
        if hops > 1 and len(tried) >= 2 and tried[-2][0] > 0.0 and tried[-1][1] != tried[-2][1]:
            (a0, f0), (a1, f1) = tried[-2:]  # a chain converges slowly by restitutions: secant steps
            a_next = min(hi, max(0.0, a1 - f1 * (a1 - a0) / (f1 - f0)))
        else:
            a_next = energy_balance_alpha(robot, _restitutions(robot, sim, a), h_start, h_end, hi)
        if a_next in sims:
            break
        a = a_next
    if miss(hi) < 0:
        return done(hi)
    if miss(0.0) > 0:
        return done(0.0)
    return done(brentq(miss, 0.0, hi, xtol=1e-5))


def _phase_samples(traj: PhaseTrajectory, phase, lag: bool) -> tuple[np.ndarray, np.ndarray]:
    """(normalised time, state matrix) of a simulated phase in the optimiser's state layout."""
    t = traj.t - traj.t[0]
    tau = t / t[-1] if t[-1] > 0 else np.linspace(0, 1, t.size)
    return tau, trajectory_states(traj, phase, lag)


def guess_from_simulation(nlp: HopNLP, sim: SimulationResult, commands: dict[str, float]) -> np.ndarray:
    """A decision vector sampled from a simulation.

    Parameters
    ----------
    nlp : HopNLP
        The built NLP.
    sim : SimulationResult
        A simulation with ``nlp.problem.n_hops`` completed hops.
    commands : dict
        Collective thrust command per phase name [N] (the strategy's; shared by the
        actuators through the model's actuator command).
    """
    lag = nlp.lag
    w0 = np.zeros(nlp.n_w)
    if len(sim.completed_hops) < nlp.problem.n_hops:
        raise ValueError(f"the guess simulation has {len(sim.completed_hops)} completed hops, "
                         f"the problem needs {nlp.problem.n_hops} (it ended by {sim.termination})")
    for block in nlp.blocks:
        traj = sim.hops[block.hop].phase(block.name)
        tau, Y = _phase_samples(traj, block.phase, lag)
        grid = block.grid
        X = np.vstack([np.interp(grid.tau, tau, row) for row in Y])
        off, shape = nlp.layout[block.x_name]
        w0[off:off + X.size] = X.ravel(order="F")
        n_u = grid.u_tau.size
        if lag:
            U = np.repeat(actuator_forces(block.phase, commands.get(block.name, 0.0), 0.0), n_u, axis=1)
        else:
            U = actuator_forces(block.phase, np.interp(grid.u_tau, tau, traj.U1), np.interp(grid.u_tau, tau, traj.U2))
        off, shape = nlp.layout[block.u_name]
        w0[off:off + U.size] = U.ravel(order="F")
        off, _ = nlp.layout[block.T_name]
        w0[off] = traj.duration
    return w0


def default_guess(nlp: HopNLP, robot: Robot, h_start: float, h_end: float, alpha_limit: float,
                  distance: float = 0.0) -> tuple[np.ndarray, dict]:
    """The C1-based guess for these numbers and a description of it."""
    n = nlp.problem.n_hops
    sim, alpha = c1_guess_simulation(robot, h_start, h_end, n, alpha_limit)
    if sim.termination != "completed":
        raise RuntimeError(f"the C1 guess simulation failed ({sim.termination}); give an initial guess")
    w0 = guess_from_simulation(nlp, sim, {Phase.REBOUND.value: alpha * robot.weight})
    if distance:
        for block in nlp.blocks:
            if not block.phase.model.contact:
                off, shape = nlp.layout[block.x_name]
                X = w0[off:off + shape[0] * shape[1]].reshape(shape, order="F")
                layout = block.phase.state
                frac = block.grid.tau * 0.5 + (0.5 if block.name == "rebound" else 0.0)
                X[layout.index("x")] = distance * frac
                X[layout.index("vx")] = distance / max(1e-3, sim.hops[0].durations["drop"] + sim.hops[0].durations["rebound"])
                w0[off:off + X.size] = X.ravel(order="F")
    return w0, {"strategy": "C1", "alpha_p": alpha, "hops": n, "h_reached": float(sim.hops[-1].h_r)}
