"""Solve hop problems: build once, solve many, warm-start with multipliers.

:class:`HopOptimizer` builds the NLP of a problem structure once. Each
:meth:`HopOptimizer.solve` takes the numbers (robot, heights, distance,
``alpha_max``, friction) of a problem with that structure, solves with IPOPT
(cold from a simulated C1 guess, or warm from the last solution with its
multipliers), re-simulates the optimum and returns an immutable
:class:`~mhrtrajopt.ocp.solution.OCPSolution`. A failed solve raises
:class:`OCPFailure` saying why and what to change, a converged optimum that
fails its re-simulation checks raises :class:`VerificationFailed` saying
which check failed and by how much, unless asked to return the marked
result. Ctrl-C during IPOPT (which CasADi turns into a solver status) is a
:class:`KeyboardInterrupt`, never a failed solve.
"""

from __future__ import annotations

import contextlib
import functools
import math
import signal
import threading
import time
from dataclasses import dataclass
from typing import Any, Callable, Iterator

import casadi as ca
import numpy as np

from mhrtrajopt.errors import InvalidInput, OCPFailure, VerificationFailed
from mhrtrajopt.ocp.constraints import user_row_bounds
from mhrtrajopt.ocp.derivatives import assembled_unavailable, nlp_derivatives, nlp_oracle
from mhrtrajopt.ocp.builder import HopNLP, build_nlp, parameter_vector
from mhrtrajopt.ocp.guess import default_guess
from mhrtrajopt.ocp.ipopt_options import check_ipopt_options
from mhrtrajopt.ocp.problem import HopProblem
from mhrtrajopt.ocp.solution import OCPSolution, solution_from_vector

__all__ = ["HopOptimizer", "OCPFailure", "VerificationFailed", "solve", "SUCCESS_STATUSES", "stance_time_bounds",
           "flight_time_bounds", "IterationInfo", "check_ipopt_options"]

#: IPOPT return statuses taken as a solution.
SUCCESS_STATUSES = ("Solve_Succeeded", "Solved_To_Acceptable_Level")

_WARM_OPTIONS = {
    "warm_start_init_point": "yes",
    "mu_init": 1e-6,
    "warm_start_bound_push": 1e-6,
    "warm_start_bound_frac": 1e-6,
    "warm_start_slack_bound_push": 1e-6,
    "warm_start_slack_bound_frac": 1e-6,
    "warm_start_mult_bound_push": 1e-6,
}


def stance_time_bounds(robot: Any) -> tuple[float, float]:
    """Bounds on a stance duration from the spring-mass time scale ``tau_s = sqrt(m_body / k_spring)`` [s].

    (For any model: ``tau_s = stance_half_period / pi`` and the damping time ``stance_creep_time``
    of the robot's parameters.)

    An undamped stance lasts at most half a period, ``pi tau_s``; heavy
    damping slows it to the time constant ``b_stance / k_spring``. The band
    pre-stretch shortens it: the body is thrown back in
    ``2 tau_s atan(v tau_s / r_prestretch)`` after touching down at ``v``,
    which stays above the lower bound ``0.1 tau_s`` for any touchdown faster
    than ``0.05 r_prestretch / tau_s`` (R1: 0.07 m/s; R1 with a 100 times
    stiffer band: 0.7 m/s, a 2.5 cm drop). The bounds are
    ``[0.1 tau_s, 20 max(tau_s, b_stance / k_spring)]``: R1 (3.1 ms, 0.61 s),
    R1 with the 100 times stiffer band (0.31 ms, 61 ms; its optimal stance at
    1 m lasts 1.8 ms, outside the former fixed [5 ms, 0.6 s]).
    Measured: a lower bound of ``0.01 tau_s`` let IPOPT wander to a poor
    local optimum on the 5-hop climb from 1 m to 4 m.

    Parameters
    ----------
    robot : Robot or SlipRobot
        The robot (its ``stance_half_period`` and ``stance_creep_time`` [s]).

    Returns
    -------
    tuple of float
        ``(lower, upper)`` [s].
    """
    tau = robot.stance_half_period / math.pi
    return 0.1 * tau, 20.0 * max(tau, robot.stance_creep_time)


def _fall_time(robot: Any, h: float) -> float:
    """Time of an unpowered fall from rest through ``h`` with the robot's quadratic drag [s]."""
    v_t, g = robot.terminal_velocity, robot.g
    if math.isinf(v_t):
        return math.sqrt(2 * h / g)
    return (v_t / g) * math.acosh(math.exp(min(g * h / v_t**2, 700.0)))


def _rise_time(robot: Any, h: float) -> float:
    """Time of an unpowered rise through ``h`` to the apex with quadratic drag (shorter than without) [s]."""
    v_t, g = robot.terminal_velocity, robot.g
    if math.isinf(v_t):
        return math.sqrt(2 * h / g)
    return (v_t / g) * math.atan(math.sqrt(math.expm1(min(2 * g * h / v_t**2, 700.0))))


def flight_time_bounds(robot: Any, phase: str, h_low: float, h_high: float) -> tuple[float, float]:
    """Bounds on a drop or rebound duration for apex heights between ``h_low`` and ``h_high`` [s].

    Thrust and drag only slow a fall from rest, and drag shortens a rise, so
    an unpowered drag-free fall (drop) or dragged rise (rebound) through the
    lowest height is the shortest flight; the lower bound is 0.2 of it
    (margin for the tilt and the leg geometry). Thrust can slow a flight
    without limit when ``alpha_max >= 1``, so the upper bound only keeps the
    search finite: three drag-free fall times through the highest height
    plus 1 s (the former bound), and at least twice the dragged fall time,
    which is the larger only above about 65 m with the paper's 12.9 m/s
    terminal velocity (the drag-free bound alone fell below the real fall
    time above about 300 m). Never active at the shipped optima.

    Parameters
    ----------
    robot : Robot or SlipRobot
        The robot (gravity and terminal velocity).
    phase : str
        ``"drop"`` or ``"rebound"`` (any other name is bounded as a rebound).
    h_low : float
        Lowest apex height of the phase [m].
    h_high : float
        Highest apex height of the phase [m].

    Returns
    -------
    tuple of float
        ``(lower, upper)`` [s].
    """
    shortest = math.sqrt(2 * h_low / robot.g) if phase == "drop" else _rise_time(robot, h_low)
    longest = max(3.0 * math.sqrt(2 * h_high / robot.g) + 1.0, 2.0 * _fall_time(robot, h_high))
    return 0.2 * shortest, longest


def _bounds(nlp: HopNLP, problem: HopProblem) -> tuple[np.ndarray, np.ndarray]:
    """Variable bounds for the problem's numbers (thrust limit, state bounds of the model, durations)."""
    lbx = np.full(nlp.n_w, -np.inf)
    ubx = np.full(nlp.n_w, np.inf)
    robot = problem.robot
    n_act = nlp.model.actuators.size
    fmax = problem.alpha_limit * robot.weight / n_act
    heights = (problem.start_height, problem.end_height)
    stance = stance_time_bounds(robot)

    def put(name: str, lo: np.ndarray, hi: np.ndarray) -> None:
        off, (rows, cols) = nlp.layout[name]
        lbx[off:off + rows * cols] = np.repeat(lo[:, None], cols, axis=1).ravel(order="F")
        ubx[off:off + rows * cols] = np.repeat(hi[:, None], cols, axis=1).ravel(order="F")

    for block in nlp.blocks:
        lo, hi = block.phase.state.bounds(robot)
        if nlp.lag:
            lo[-n_act:], hi[-n_act:] = 0.0, fmax
        put(block.x_name, lo, hi)
        enabled = nlp.problem.thrust_enabled[block.name]
        put(block.u_name, np.zeros(n_act), np.full(n_act, fmax if enabled else 0.0))
        off, _ = nlp.layout[block.T_name]
        if block.phase.model.contact:
            lbx[off], ubx[off] = stance
        elif nlp.problem.n_hops == 1:  # the apex heights of a single hop are given
            h = problem.start_height if block.name == "drop" else problem.end_height
            lbx[off], ubx[off] = flight_time_bounds(robot, block.name, h, h)
        else:  # intermediate apexes are free; assume them between the first and last
            lbx[off], ubx[off] = flight_time_bounds(robot, block.name, min(heights), max(heights))
    return lbx, ubx


@contextlib.contextmanager
def _interrupts_seen() -> Iterator[list[int]]:
    """Record a SIGINT that arrives while compiled code (IPOPT) runs.

    CasADi checks for Ctrl-C between IPOPT evaluations and then stops IPOPT
    with a status (``NonIpopt_Exception_Thrown``) instead of raising; the
    handler installed here (in the main thread only, chained to the one in
    place, restored afterwards) notes the signal so the caller can raise
    KeyboardInterrupt.
    """
    seen: list[int] = []
    previous = signal.getsignal(signal.SIGINT)
    if threading.current_thread() is not threading.main_thread() or not callable(previous):
        yield seen
        return

    def handler(signum, frame):
        seen.append(signum)
        previous(signum, frame)

    signal.signal(signal.SIGINT, handler)
    try:
        yield seen
    finally:
        signal.signal(signal.SIGINT, previous)


def _run_ipopt(solver: ca.Function, args: dict) -> dict:
    """Call the solver; Ctrl-C during the call raises KeyboardInterrupt (whatever status IPOPT returns)."""
    default_handler = signal.getsignal(signal.SIGINT) is signal.default_int_handler
    with _interrupts_seen() as seen:
        try:
            out = solver(**args)
        except RuntimeError as err:
            text = str(err)
            if seen or "KeyboardInterrupt" in text or "interrupted" in text.lower():
                raise KeyboardInterrupt("interrupted during the IPOPT solve") from None
            raise
    if seen:
        status = solver.stats().get("return_status", "")
        if default_handler or status not in SUCCESS_STATUSES:
            raise KeyboardInterrupt("interrupted during the IPOPT solve")
    return out


@dataclass(frozen=True)
class IterationInfo:
    """What an iteration callback receives.

    Attributes
    ----------
    iteration : int
        IPOPT iteration (0 = the start point) [-].
    objective : float
        Objective value [objective units].
    constraint_violation : float
        Largest violation of a constraint row (including user constraints) [row units].
    """

    iteration: int
    objective: float
    constraint_violation: float


class _IterationCallback(ca.Callback):
    """Passes IPOPT's iterates to a Python callable as :class:`IterationInfo`."""

    def __init__(self, nlp: HopNLP, fn: Callable[[IterationInfo], Any]) -> None:
        ca.Callback.__init__(self)
        self._fn = fn
        self._nx, self._ng = nlp.n_w, int(nlp.g.numel())
        self._lbg, self._ubg = nlp.lbg, nlp.ubg
        self._iteration = 0
        self.construct("iteration_callback", {})

    def get_n_in(self):
        return ca.nlpsol_n_out()

    def get_n_out(self):
        return 1

    def get_name_in(self, i):
        return ca.nlpsol_out(i)

    def get_name_out(self, i):
        return "ret"

    def get_sparsity_in(self, i):
        name = ca.nlpsol_out(i)
        n = {"x": self._nx, "lam_x": self._nx, "g": self._ng, "lam_g": self._ng, "f": 1}.get(name, 0)
        return ca.Sparsity.dense(n, 1)

    def eval(self, arg):
        g = np.asarray(arg[ca.nlpsol_out().index("g")]).ravel()
        viol = float(np.max(np.maximum(self._lbg - g, 0) + np.maximum(g - self._ubg, 0), initial=0.0))
        info = IterationInfo(self._iteration, float(arg[ca.nlpsol_out().index("f")]), viol)
        self._iteration += 1
        stop = self._fn(info)
        return [1 if stop is True else 0]


class HopOptimizer:
    """One built NLP for a problem structure, solved as often as needed.

    Parameters
    ----------
    problem : HopProblem
        Defines the structure (and default problem).
    iteration_callback : callable, optional
        Called after every IPOPT iteration with an :class:`IterationInfo` (iteration,
        objective, largest constraint violation); for live progress. A return value of
        ``True`` asks IPOPT to stop (status ``User_Requested_Stop``).
    """

    def __init__(self, problem: HopProblem, *, iteration_callback: Callable[[IterationInfo], Any] | None = None) -> None:
        self.problem = problem
        self.nlp = build_nlp(problem)
        if problem.solver.derivatives == "assembled":
            reason = assembled_unavailable(self.nlp)
            if reason is not None:
                raise InvalidInput(f"solver.derivatives = 'assembled' does not cover this problem ({reason}); "
                                   "valid here: auto, symbolic")
        self._callback = None if iteration_callback is None else _IterationCallback(self.nlp, iteration_callback)
        self._solvers: dict[str, ca.Function] = {}
        self._derivatives: dict[str, ca.Function] | None = None
        self.solver_build_time = 0.0
        self._last: OCPSolution | None = None

    # ---- solvers --------------------------------------------------------------
    def _solver(self, warm: bool) -> ca.Function:
        key = "warm" if warm else "cold"
        if key not in self._solvers:
            t0 = time.perf_counter()
            s = self.problem.solver
            opts = {
                "ipopt.print_level": s.print_level, "print_time": False, "ipopt.max_iter": s.max_iter,
                "ipopt.tol": s.tol, "ipopt.acceptable_tol": max(1e-6, 100 * s.tol),
                "ipopt.sb": "yes", "ipopt.linear_solver": s.linear_solver,
                # no Lagrangian gradient in x and p (only for the multipliers of p, unused here): 30 -> 2.5 ms of
                # the build on r1_periodic_2m, the same iterates and multipliers
                "calc_lam_p": False, "no_nlp_grad": True,
            }
            if warm:
                opts.update({f"ipopt.{k}": v for k, v in _WARM_OPTIONS.items()})
            else:
                opts["ipopt.mu_strategy"] = s.mu_strategy
            opts.update({f"ipopt.{k}": v for k, v in s.ipopt.items()})  # the user's options win
            if self._callback is not None:
                opts["iteration_callback"] = self._callback
            opts.update(self._nlp_derivatives())
            self._solvers[key] = ca.nlpsol(f"hop_{key}", "ipopt", self._oracle, opts)
            self.solver_build_time += time.perf_counter() - t0
        return self._solvers[key]

    def _nlp_derivatives(self) -> dict[str, ca.Function]:
        """The gradient, constraint Jacobian and Lagrangian Hessian of the NLP, built once for every solver.

        The cold and the warm-start solvers differ only in IPOPT options; sharing these Functions
        spares the second solver the differentiation. How they are built:
        :func:`mhrtrajopt.ocp.derivatives.nlp_derivatives` (assembled from the phases' per-point
        derivatives where that applies).
        """
        if self._derivatives is None:
            self._derivatives = nlp_derivatives(self.nlp, self.problem.solver.derivatives, self._oracle)
        return self._derivatives

    @functools.cached_property
    def _oracle(self) -> ca.Function:
        """The NLP as ``(x, p) -> (f, g)``: what every solver takes (and the assembled Jacobian evaluates ``g`` by)."""
        return nlp_oracle(self.nlp)

    @property
    def last(self) -> OCPSolution | None:
        """The last converged solution (used for warm starts; it may have failed verification)."""
        return self._last

    # ---- solving -------------------------------------------------------------------
    def solve(
        self,
        problem: HopProblem | None = None,
        *,
        initial_guess: np.ndarray | OCPSolution | None = None,
        warm_start: bool = True,
        verify: bool = True,
        raise_on_failure: bool = True,
    ) -> OCPSolution:
        """Solve ``problem`` (default: the one built for) and verify the optimum.

        Parameters
        ----------
        problem : HopProblem, optional
            Same structure as the built one; its numbers are used.
        initial_guess : array or OCPSolution, optional
            Start point; default: warm start from the last solution when
            ``warm_start`` and one exists, else the simulated C1 guess.
        warm_start : bool
            Reuse the last solution and its multipliers.
        verify : bool
            Re-simulate the optimum in the hybrid simulator.
        raise_on_failure : bool
            Raise :class:`OCPFailure` for a failed solve and
            :class:`VerificationFailed` for a converged optimum that fails a
            verification check (default; the result is the exception's
            ``result``); otherwise return the result marked (``status``
            ``"failed"`` or ``"verification_failed"``, ``success`` False).

        Raises
        ------
        KeyboardInterrupt
            Ctrl-C during the solve (also inside IPOPT).
        """
        problem = problem or self.problem
        if problem.structure() != self.problem.structure():
            raise ValueError("this optimiser was built for another problem structure; build a new HopOptimizer "
                             f"(built: {self.problem.structure()}, given: {problem.structure()})")
        P = parameter_vector(problem.robot, problem.start_height, problem.end_height, problem.distance)
        lbx, ubx = _bounds(self.nlp, problem)
        lbg, ubg = user_row_bounds(self.nlp.user_rows, self.nlp.lbg, self.nlp.ubg, problem.all_constraints)
        args = {"p": P, "lbx": lbx, "ubx": ubx, "lbg": lbg, "ubg": ubg}
        guess_info: dict = {}
        warm = False
        if isinstance(initial_guess, OCPSolution):
            args.update(x0=initial_guess.w, lam_x0=initial_guess.lam_x, lam_g0=initial_guess.lam_g)
            warm, guess_info = True, {"kind": "given solution"}
        elif initial_guess is not None:
            args["x0"] = np.asarray(initial_guess, dtype=float)
            guess_info = {"kind": "given vector"}
        elif warm_start and self._last is not None:
            args.update(x0=self._last.w, lam_x0=self._last.lam_x, lam_g0=self._last.lam_g)
            warm, guess_info = True, {"kind": "warm start from the last solution"}
        else:
            try:
                w0, info = default_guess(self.nlp, problem.robot, problem.start_height, problem.end_height,
                                         problem.alpha_limit, problem.distance)
            except RuntimeError as err:
                raise OCPFailure(f"no initial guess: {err}. {_reachability_hint(problem)}".strip()) from None
            args["x0"] = w0
            guess_info = {"kind": "simulated strategy", **info}
        args["x0"] = np.clip(args["x0"], lbx, ubx)
        solver = self._solver(warm)
        t0 = time.perf_counter()
        out = _run_ipopt(solver, args)
        wall = time.perf_counter() - t0
        stats = solver.stats()
        status = stats.get("return_status", "unknown")
        success = status in SUCCESS_STATUSES
        result = solution_from_vector(
            self.nlp, problem, np.asarray(out["x"]).ravel(), P,
            lam_x=np.asarray(out["lam_x"]).ravel(), lam_g=np.asarray(out["lam_g"]).ravel(),
            solver_stats={
                "return_status": status, "success": success, "iterations": int(stats.get("iter_count", -1)),
                "t_wall_solve": wall, "t_wall_ipopt": float(stats.get("t_wall_total", wall)),
                "warm_start": warm, "build_time": self.nlp.build_time, "solver_build_time": self.solver_build_time,
                "n_variables": self.nlp.n_w, "n_constraints": int(self.nlp.g.numel()), "guess": guess_info,
            },
        )
        if success:
            self._last = result  # a converged optimum warm-starts the next solve, verified or not
            if verify:
                from mhrtrajopt.ocp.verify import verification_message, verify_solution

                report = verify_solution(result)
                result = result.with_verification(report)
                self._last = result
                if not report.passed:
                    method = problem.transcription.describe()["method"]
                    message = f"IPOPT converged ({status}), but {verification_message(report, method)}"
                    result = result.with_failure(message)
                    if raise_on_failure:
                        raise VerificationFailed(message, result)
            return result
        message = explain_failure(self.nlp, result, problem, lbx, ubx)
        if raise_on_failure:
            raise OCPFailure(message, result)
        return result.with_failure(message)


def _reachability_hint(problem: HopProblem) -> str:
    from mhrtrajopt.ocp.verify import max_reachable_height

    h_max = max_reachable_height(problem.robot, problem.alpha_limit)
    target = max(problem.start_height, problem.end_height)
    if target <= h_max:
        return ""
    return (f"The target height {target:g} m is above the largest height reachable with "
            f"alpha_max = {100 * problem.alpha_limit:.4g} %: about {h_max:.3g} m "
            "(sustained by full thrust whenever the robot rises). Lower the height or raise alpha_max.")


def _durations_at_bounds(nlp: HopNLP, w: np.ndarray, lbx: np.ndarray, ubx: np.ndarray) -> list[str]:
    """The phase durations of an iterate that sit at one of their bounds."""
    out = []
    for block in nlp.blocks:
        off, _ = nlp.layout[block.T_name]
        T, lo, hi = float(w[off]), float(lbx[off]), float(ubx[off])
        for side, limit in (("lower", lo), ("upper", hi)):
            if math.isfinite(limit) and abs(T - limit) <= 1e-6 * max(1.0, abs(limit)) + 1e-9:
                out.append(f"hop {block.hop} {block.name} duration {1000 * T:.4g} ms sits at its {side} bound "
                           f"[{1000 * lo:.4g}, {1000 * hi:.4g}] ms")
    return out


def explain_failure(nlp: HopNLP, result: OCPSolution, problem: HopProblem, lbx: np.ndarray | None = None,
                    ubx: np.ndarray | None = None) -> str:
    """A message saying why a solve failed and what to change."""
    status = result.solver_stats["return_status"]
    g_fun = ca.Function("g", [nlp.w, nlp.P], [nlp.g])
    g = np.asarray(g_fun(result.w, result.P)).ravel()
    viol = np.maximum(nlp.lbg - g, 0) + np.maximum(g - nlp.ubg, 0)
    worst = int(np.argmax(viol))
    label, node = nlp.constraints.label_of(worst)
    parts = [f"IPOPT stopped with status {status} after {result.solver_stats['iterations']} iterations; "
             f"largest violation {viol[worst]:.3g} in '{label}' (row {node})."]
    if "friction" in label or "F_y" in label:
        hop = label.split(":")[0].split(" touchdown")[0]
        where = (f"{hop}, at touchdown (the landing impulse)" if "touchdown" in label
                 else f"{hop}, stance phase, collocation point {node}")
        parts.append(f"The friction limit mu_friction = {problem.robot.mu_friction:g} cannot be met ({where}): "
                     "raise mu_friction, or lower the horizontal distance per hop or the tilt.")
    else:
        hint = _reachability_hint(problem)
        if hint:
            parts.append(hint)
    if len(parts) == 1 and lbx is not None and ubx is not None:
        stuck = _durations_at_bounds(nlp, result.w, lbx, ubx)
        if stuck:
            parts.append("; ".join(stuck) + " (bounds derived from the robot and the heights: see "
                         "mhrtrajopt.ocp.solve.stance_time_bounds and flight_time_bounds); the hop asked for may "
                         "need a phase outside them: check the robot's k_spring, m_body, b_stance and the heights.")
    if len(parts) == 1:
        parts.append("Try more intervals, another transcription, a larger solver.max_iter, or a different guess.")
    return " ".join(parts)


def solve(problem: HopProblem, **kwargs) -> OCPSolution:
    """Build and solve ``problem`` once (see :meth:`HopOptimizer.solve`).

    Parameters
    ----------
    problem : HopProblem
        The problem.
    **kwargs : Any
        Passed on to :meth:`HopOptimizer.solve` (``verify``, ``initial_guess``, ...).

    Returns
    -------
    OCPSolution
    """
    return HopOptimizer(problem).solve(**kwargs)
