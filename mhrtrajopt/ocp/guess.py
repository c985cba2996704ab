"""Initial guesses for the hop NLP from simulated prescribed strategies.

The default guess simulates criterion C1 (constant rebound thrust while
rising) at the ``alpha_p`` that takes the robot from the start height to the
end height (one hop, or the whole chain), found by bisection on the
simulator, and samples the simulated phases onto the collocation grids.
"""

from __future__ import annotations

import functools
import math

import numpy as np
from scipy.optimize import brentq

from mhrtrajopt.model.parameters import Robot
from mhrtrajopt.ocp.builder import HopNLP
from mhrtrajopt.ocp.phases import actuator_forces, trajectory_states
from mhrtrajopt.sim.policy import ConstantReboundThrust, Phase
from mhrtrajopt.sim.results import PhaseTrajectory, SimulationResult
from mhrtrajopt.sim.simulator import SimulationOptions, simulate

__all__ = ["c1_guess_simulation", "guess_from_simulation"]

# a guess need not be feasible: record slip/stroke violations instead of stopping
_FAST = SimulationOptions(rtol=1e-8, atol=1e-8, store_time_series=False, stop_on_violation=False)
_GUESS = SimulationOptions(stop_on_violation=False)


def _final_height(robot: Robot, alpha: float, h0: float, hops: int) -> float:
    res = simulate(robot, ConstantReboundThrust(alpha, robot.weight), h0, hops, options=_FAST)
    if res.termination == "no_rebound" and res.hops[-1].phases[-1].phase == "rebound":
        return math.inf  # still rising at the time limit: far above any target
    if res.termination != "completed":
        # the highest apex reached before the hop that failed: a climb that overshoots until the
        # foot unloads early counts as too high, one that dies at the start as too low
        return float(max(h.h_d for h in res.hops))
    return float(res.hops[-1].h_r)


def c1_guess_simulation(robot: Robot, h_start: float, h_end: float, hops: int = 1,
                        alpha_limit: float | None = None) -> tuple[SimulationResult, float]:
    """Simulate C1 at the ``alpha_p`` that reaches ``h_end`` from ``h_start`` in ``hops`` hops.

    Returns the simulation (with time series) and ``alpha_p``. When even the
    limit does not reach ``h_end`` the limit is used (the optimiser may still
    find a way, e.g. with stance thrust).
    """
    hi = min(0.95, alpha_limit if alpha_limit is not None else robot.alpha_max)
    @functools.cache  # brentq evaluates the bracket ends again
    def target(a: float) -> float:
        return _final_height(robot, a, h_start, hops) - h_end

    if target(hi) < 0:
        alpha = hi
    elif target(0.0) > 0:
        alpha = 0.0
    else:
        alpha = brentq(target, 0.0, hi, xtol=1e-5)
    sim = simulate(robot, ConstantReboundThrust(alpha, robot.weight), h_start, hops, options=_GUESS)
    return sim, alpha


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
