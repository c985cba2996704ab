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
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Mapping

import casadi as ca
import numpy as np
from mhrtrajopt.roots import brentq

from mhrtrajopt.display import compact_repr
from mhrtrajopt.io import to_jsonable
from mhrtrajopt.model.parameters import Robot
from mhrtrajopt.sim.policy import HybridState, Phase, ThresholdLaw
from mhrtrajopt.sim.simulator import ApexState, SimulationOptions, simulate, simulate_hop

if TYPE_CHECKING:
    from mhrtrajopt.ocp.problem import VerificationTolerances
    from mhrtrajopt.sim.results import ViolationRecord

__all__ = ["PlaybackPolicy", "verify_solution", "verification_message", "max_reachable_height", "dense_violation",
           "thrust_profiles", "CHECKS", "Verification", "VerificationCheck", "HopVerification", "ConstraintCheck",
           "DenseViolation", "PathPoint"]

#: The checks of a verification: name -> (what it measures, unit, scale to the display unit, display unit).
CHECKS = {
    "completed": ("hops re-simulated to their apex", "hops", 1.0, "hops"),
    "apex_height_error": ("apex height error", "m", 1e3, "mm"),
    "phase_time_error": ("phase time error", "s", 1e3, "ms"),
    "dense_violation": ("dense-grid path violation", "N or m", 1.0, "N or m"),
    "ledger_residual_optimal": ("energy-ledger residual of the optimum", "J", 1.0, "J"),
    "ledger_residual_simulated": ("energy-ledger residual of the re-simulation", "J", 1.0, "J"),
    "user_constraints": ("user-constraint violation in the re-simulation (relative to the bound)", "-", 1.0, "-"),
}


@dataclass(frozen=True)
class VerificationCheck:
    """One check of a verification: what it measures, its value, the tolerance and whether it passed.

    Attributes
    ----------
    name : str
        A key of :data:`CHECKS` (e.g. ``"apex_height_error"``).
    what : str
        What it measures, in words.
    value : float
        The measured value [``unit``] (nan when it could not be measured; ``completed``: hops re-simulated).
    tolerance : float
        The largest value that passes [``unit``] (``completed``: the number of hops).
    unit : str
        The SI unit of ``value`` and ``tolerance`` (``"m"``, ``"s"``, ``"J"``, ``"N or m"``, ``"-"``, ``"hops"``).
    passed : bool
        True when the check passed (a nan value never passes).
    detail : str
        Why it failed, or where its largest value is ("" when there is nothing to add).
    """

    name: str
    what: str
    value: float
    tolerance: float
    unit: str
    passed: bool
    detail: str

    __repr__ = compact_repr

    def to_dict(self) -> dict[str, Any]:
        """The check for the files (``solution.json``); nan becomes None.

        Returns
        -------
        dict of str to Any
        """
        return to_jsonable({"name": self.name, "what": self.what, "value": self.value, "tolerance": self.tolerance,
                            "unit": self.unit, "passed": self.passed, "detail": self.detail})


@dataclass(frozen=True)
class PathPoint:
    """Where along the optimum a value is found.

    Attributes
    ----------
    hop : int
        Hop index (0-based).
    phase : str
        Phase name (``"drop"``, ``"stance"``, ``"rebound"``).
    t : float
        Time since the start of the first hop [s].
    """

    hop: int
    phase: str
    t: float

    __repr__ = compact_repr

    def to_dict(self) -> dict[str, Any]:
        """``{"hop", "phase", "t"}`` for the files.

        Returns
        -------
        dict of str to Any
        """
        return to_jsonable({"hop": self.hop, "phase": self.phase, "t": self.t})


@dataclass(frozen=True)
class DenseViolation:
    """The largest path-constraint violation between collocation points (:func:`dense_violation`).

    Attributes
    ----------
    value : float
        The violation [N or m] (0 when nothing is violated).
    where : PathPoint or None
        Where it happens (None when nothing is violated).
    """

    value: float
    where: PathPoint | None = None

    __repr__ = compact_repr

    def to_dict(self) -> dict[str, Any]:
        """``{"value", "where"}`` for the files.

        Returns
        -------
        dict of str to Any
        """
        return to_jsonable({"value": self.value, "where": None if self.where is None else self.where.to_dict()})


@dataclass(frozen=True)
class ConstraintCheck:
    """One constraint (a user one or a kind's default) evaluated on one re-simulated hop.

    Attributes
    ----------
    label : str
        The constraint's label (`` (re-simulated apex)`` appended where a periodic hop's apex is checked at
        the re-simulation's arrival).
    hop : int
        Hop index (0-based).
    value : float
        The constrained quantity at its worst point [SI unit of the quantity].
    violation : float
        How far it is outside its bounds, relative to the bound's size ``max(|lower|, |upper|, 1)`` [-]
        (0 when it holds).
    """

    label: str
    hop: int
    value: float
    violation: float

    __repr__ = compact_repr

    def to_dict(self) -> dict[str, Any]:
        """``{"label", "hop", "value", "violation"}`` for the files.

        Returns
        -------
        dict of str to Any
        """
        return to_jsonable({"label": self.label, "hop": self.hop, "value": self.value, "violation": self.violation})


@dataclass(frozen=True)
class HopVerification:
    """The re-simulation of one optimal hop against the optimum.

    Attributes
    ----------
    hop : int
        Hop index (0-based).
    completed : bool
        True when the re-simulated hop reached its apex.
    failure : str or None
        Why it did not (the simulator's failure, or the error it raised).
    violations : tuple of ViolationRecord
        Departures from the model's assumptions the simulator recorded in the hop.
    ledger_residual_optimal : float
        Energy-ledger residual of the optimum's hop [J].
    h_r_simulated : float or None
        Re-simulated apex foot clearance [m] (None when the hop did not complete).
    h_r_optimal : float or None
        The optimum's apex foot clearance [m] (None when the hop did not complete).
    apex_height_error : float or None
        ``h_r_simulated - h_r_optimal`` [m] (None when the hop did not complete).
    phase_time_errors : mapping of str to float
        Per phase, the re-simulated duration minus the optimum's [s] (empty when the hop did not complete).
    ledger_residual_simulated : float or None
        Energy-ledger residual of the re-simulated hop [J] (None when it did not complete).
    twr_cyc_simulated : float or None
        ``TWR_cyc`` of the re-simulated hop [-] (None when it did not complete).
    mu_required_simulated : float or None
        Friction coefficient the re-simulated stance needs [-] (None when it did not complete).
    """

    hop: int
    completed: bool
    failure: str | None
    violations: "tuple[ViolationRecord, ...]" = ()
    ledger_residual_optimal: float = math.nan
    h_r_simulated: float | None = None
    h_r_optimal: float | None = None
    apex_height_error: float | None = None
    phase_time_errors: Mapping[str, float] = field(default_factory=dict)
    ledger_residual_simulated: float | None = None
    twr_cyc_simulated: float | None = None
    mu_required_simulated: float | None = None

    __repr__ = compact_repr

    def to_dict(self) -> dict[str, Any]:
        """The hop for the files: the measured values only for a completed hop.

        Returns
        -------
        dict of str to Any
        """
        out: dict[str, Any] = {"hop": self.hop, "completed": self.completed, "failure": self.failure,
                               "violations": [vars(v) for v in self.violations]}
        if self.completed:
            out.update(h_r_simulated=self.h_r_simulated, h_r_optimal=self.h_r_optimal,
                       apex_height_error=self.apex_height_error, phase_time_errors=dict(self.phase_time_errors),
                       ledger_residual_simulated=self.ledger_residual_simulated,
                       twr_cyc_simulated=self.twr_cyc_simulated, mu_required_simulated=self.mu_required_simulated)
        out["ledger_residual_optimal"] = self.ledger_residual_optimal
        return to_jsonable(out)


@dataclass(frozen=True)
class Verification:
    """The re-simulation of an optimum and its checks (:func:`verify_solution`; ``OCPSolution.verification``).

    Attributes
    ----------
    method : str
        How the optimum was re-simulated, in words.
    passed : bool
        True when every check passed.
    checks : tuple of VerificationCheck
        One per check of :data:`CHECKS` (``user_constraints`` only when the problem has constraints).
    tolerances : VerificationTolerances
        The tolerances judged against (the problem's ``[verification]``).
    completed : bool
        True when every hop was re-simulated to its apex.
    max_apex_height_error : float
        Largest re-simulated apex foot clearance minus the optimum's [m] (magnitude; nan if not measured).
    max_phase_time_error : float
        Largest re-simulated phase duration minus the optimum's [s] (magnitude; nan if not measured).
    max_dense_violation : float
        Largest path-constraint violation between collocation points [N or m].
    max_dense_violation_at : PathPoint or None
        Where it is (None when nothing is violated).
    max_ledger_residual_optimal : float
        Largest energy-ledger residual of the optimum [J].
    max_ledger_residual_simulated : float
        Largest energy-ledger residual of the re-simulation [J] (nan if not measured).
    user_constraints : tuple of ConstraintCheck
        Each constraint on each re-simulated hop.
    hops : tuple of HopVerification
        Per hop re-simulated (a failed hop ends the list).
    """

    method: str
    passed: bool
    checks: tuple[VerificationCheck, ...]
    tolerances: "VerificationTolerances"
    completed: bool
    max_apex_height_error: float
    max_phase_time_error: float
    max_dense_violation: float
    max_dense_violation_at: PathPoint | None
    max_ledger_residual_optimal: float
    max_ledger_residual_simulated: float
    user_constraints: tuple[ConstraintCheck, ...] = ()
    hops: tuple[HopVerification, ...] = ()

    __repr__ = compact_repr

    def check(self, name: str) -> VerificationCheck:
        """The check called ``name``.

        Parameters
        ----------
        name : str
            A key of :data:`CHECKS`.

        Returns
        -------
        VerificationCheck

        Raises
        ------
        KeyError
            No such check in this verification (the message lists those it has).
        """
        for c in self.checks:
            if c.name == name:
                return c
        raise KeyError(f"no check {name!r}; this verification has: {', '.join(c.name for c in self.checks)}")

    @property
    def failed_checks(self) -> tuple[VerificationCheck, ...]:
        """The checks that did not pass (empty when the verification passed)."""
        return tuple(c for c in self.checks if not c.passed)

    def to_dict(self) -> dict[str, Any]:
        """Everything for the files (``solution.json``'s ``verification``): JSON types, nan as None.

        Returns
        -------
        dict of str to Any
        """
        return to_jsonable({
            "method": self.method, "passed": self.passed, "checks": [c.to_dict() for c in self.checks],
            "tolerances": dataclasses.asdict(self.tolerances), "completed": self.completed,
            "max_apex_height_error": self.max_apex_height_error, "max_phase_time_error": self.max_phase_time_error,
            "max_dense_violation": self.max_dense_violation,
            "max_dense_violation_at": None if self.max_dense_violation_at is None
            else self.max_dense_violation_at.to_dict(),
            "max_ledger_residual_optimal": self.max_ledger_residual_optimal,
            "max_ledger_residual_simulated": self.max_ledger_residual_simulated,
            "user_constraints": [u.to_dict() for u in self.user_constraints],
            "hops": [h.to_dict() for h in self.hops],
        })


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

    def playback_schedule(self, phase: Phase) -> tuple[float, Any]:
        """``(duration [s], PPoly of (U1, U2) [N] in normalised time)`` that ``__call__`` plays back in ``phase``.

        Read by the compiled simulator (:mod:`mhrtrajopt.sim.compiled`), which evaluates this exact form in C:
        ``u1, u2 = PPoly(min(max(t / duration, 0), 1))``, then ``(max(0, u1), u2)``.

        Parameters
        ----------
        phase : Phase
            The hop phase.

        Returns
        -------
        tuple of (float, mhrtrajopt.piecewise.PPoly)
        """
        return self.profiles[phase.value]

    def describe(self) -> dict:
        """Inputs of this policy for result files."""
        return {"strategy": "playback of an optimal thrust profile"}


def _phase_data(solution, hop: int, traj) -> tuple:
    """``(ocp phase, transcription, tau, X, dX/dtau, u_tau, U)`` of one optimised phase."""
    from mhrtrajopt.ocp.phases import ocp_model, trajectory_states

    problem = solution.problem
    lag = problem.motor_model.value == "lag"
    phase = ocp_model(problem.ocp_description, lag).phase(traj.phase)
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


def _pair_thrusts(collective: ca.Function, A: np.ndarray) -> np.ndarray:
    """``collective`` applied to every column of ``A``: its outputs stacked as rows (a numpy array)."""
    return np.vstack([np.asarray(u) for u in collective.map(A.shape[1]).call([A])])


def _all_phase_data(solution) -> dict:
    """:func:`_phase_data` of every phase of every hop, by ``(hop, phase name)`` (made once per verification)."""
    return {(i, traj.phase): _phase_data(solution, i, traj) for i, phases in enumerate(solution.hops)
            for traj in phases}


def thrust_profiles(solution, hop: int, *, data: dict | None = None) -> dict:
    """Per phase of hop ``hop``: ``(duration, interpolant of the actual (U1, U2))`` for :class:`PlaybackPolicy`.

    With the motor lag the actual thrust is a state, interpolated as the transcription
    interpolates states; with ideal motors it is the control, interpolated as the
    transcription interpolates controls. The model's collective map is linear, so it is
    applied to the interpolant's data.

    Parameters
    ----------
    solution : OCPSolution
        The optimum.
    hop : int
        Hop index (0-based).
    data : dict, optional
        The solution's phase data (``_all_phase_data``) when the caller has made it.

    Returns
    -------
    dict of str to tuple
        ``{phase name: (duration [s], PPoly of (U1, U2) [N] over normalised time)}``.
    """
    collective = solution.problem.ocp_description.actuators.collective
    out = {}
    for traj in solution.hops[hop]:
        phase, tr, tau, X, dX, u_tau, Uv = (data[(hop, traj.phase)] if data is not None
                                            else _phase_data(solution, hop, traj))
        if solution.problem.motor_model.value == "lag":
            n = Uv.shape[0]
            F, dF = X[-n:], dX[-n:]
            U = _pair_thrusts(collective, F)
            dU = _pair_thrusts(collective, dF)
            interp = tr.state_interpolant(tau, U, dU)
        else:
            interp = tr.control_interpolant(u_tau, _pair_thrusts(collective, Uv))
        out[traj.phase] = (traj.duration, interp)
    return out


def dense_violation(solution, subdivisions: int = 4, *, data: dict | None = None) -> DenseViolation:
    """Largest path-constraint violation between collocation points (the transcription's interpolants).

    Every path check the optimiser imposes is evaluated at ``subdivisions`` points inside
    each interval between collocation points. Returns the value [N or m] and where it
    happens (hop, phase, time).

    Parameters
    ----------
    solution : OCPSolution
        The optimum.
    subdivisions : int, optional
        Points evaluated inside each interval between grid points.
    data : dict, optional
        The solution's phase data (``_all_phase_data``) when the caller has made it.

    Returns
    -------
    DenseViolation
        ``value`` [N or m] (0 when nothing is violated) and ``where`` (None then).
    """
    from mhrtrajopt.ocp.transcription import interpolate

    p = solution.robot.to_vector()
    worst = DenseViolation(0.0)
    for i, phases in enumerate(solution.hops):
        for traj in phases:
            phase, tr, tau, X, dX, u_tau, Uv = (data[(i, traj.phase)] if data is not None
                                                else _phase_data(solution, i, traj))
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
            if v[k] > worst.value:
                worst = DenseViolation(float(v[k]), PathPoint(i, traj.phase, float(traj.t[0] + q[k] * traj.duration)))
    return worst


def _max_abs(values: list[float], complete: bool) -> float:
    """Largest magnitude, nan when some value could not be measured (``complete`` False) or none exists."""
    if not complete or not values:
        return math.nan
    return float(max(abs(v) for v in values))


def verify_solution(solution, tolerances=None) -> Verification:
    """Re-simulate an optimal solution and check it (see the module docstring).

    Parameters
    ----------
    solution : OCPSolution
        A converged optimum.
    tolerances : VerificationTolerances, optional
        Default: the problem's (``solution.problem.verification``).

    Returns
    -------
    Verification
        ``passed``, ``checks`` (one :class:`VerificationCheck` per check),
        ``tolerances``, the summary values (``max_apex_height_error`` [m], ...)
        and per-hop detail (:class:`HopVerification`).
    """
    tol = tolerances or solution.problem.verification
    robot: Robot = solution.robot
    ideal = robot.replace(tau_motor=0.0)
    opts = SimulationOptions()
    first = solution.hops[0][0]
    model = robot.model
    z0 = [float(getattr(first, name)[0]) for name in model.phase("drop").state.names]
    thrust = np.asarray(model.actuators.command(float(first.U1[0]), float(first.U2[0])), dtype=float).ravel()
    apex = ApexState(z=tuple(z0), thrust=tuple(float(v) for v in thrust))
    hops_report: list[HopVerification] = []
    simulated = []
    t0 = 0.0
    problems: list[str] = []
    data = _all_phase_data(solution)  # shared by the thrust profiles and the dense check
    for i, phases in enumerate(solution.hops):
        profiles = thrust_profiles(solution, i, data=data)
        try:
            hop, nxt = simulate_hop(ideal, PlaybackPolicy(profiles), apex, index=i, t0=t0, options=opts)
        except Exception as err:  # noqa: BLE001 - a simulator error is a failed re-simulation, reported as such
            problems.append(f"hop {i}: the simulator raised {type(err).__name__}: {err}")
            hops_report.append(HopVerification(hop=i, completed=False, failure=f"{type(err).__name__}: {err}",
                                               ledger_residual_optimal=solution.ledgers[i].residual))
            break
        target = solution.metrics["h_end"][i]
        residual = solution.ledgers[i].residual
        if hop.completed:
            entry = HopVerification(
                hop=i, completed=True, failure=hop.failure, violations=tuple(hop.violations),
                ledger_residual_optimal=residual, h_r_simulated=hop.h_r, h_r_optimal=target,
                apex_height_error=hop.h_r - target,
                phase_time_errors={ph.phase: hop.durations[ph.phase] - ph.duration for ph in phases},
                ledger_residual_simulated=hop.ledger.residual,
                twr_cyc_simulated=hop.twr_cyc, mu_required_simulated=hop.mu_required,
            )
        else:
            entry = HopVerification(hop=i, completed=False, failure=hop.failure, violations=tuple(hop.violations),
                                    ledger_residual_optimal=residual)
            detail = "; ".join(f"{v.kind} in {v.phase} at t = {v.t_in_phase:.4g} s into the phase "
                               f"({v.detail})" for v in entry.violations)
            problems.append(f"hop {i}: {detail or (hop.failure or 'no apex reached')}")
        hops_report.append(entry)
        simulated.append(hop)
        if nxt is None:
            break
        apex = nxt
        t0 = hop.phases[-1].t[-1]
    dense = dense_violation(solution, data=data)
    users = constraint_violations(solution, simulated)
    n_hops = len(solution.hops)
    completed = not problems and len(hops_report) == n_hops and all(h.completed for h in hops_report)
    if not problems and not completed:
        problems.append(f"only {sum(h.completed for h in hops_report)} of {n_hops} hops were re-simulated")
    measured = [h for h in hops_report if h.completed]
    values = {
        "completed": float(sum(h.completed for h in hops_report)),
        "apex_height_error": _max_abs([h.apex_height_error for h in measured], completed),
        "phase_time_error": _max_abs([v for h in measured for v in h.phase_time_errors.values()], completed),
        "dense_violation": float(dense.value),
        "ledger_residual_optimal": _max_abs([lg.residual for lg in solution.ledgers], True),
        "ledger_residual_simulated": _max_abs([h.ledger_residual_simulated for h in measured], completed),
        "user_constraints": max((u.violation for u in users), default=0.0) if completed else math.nan,
    }
    limits = {
        "completed": float(n_hops), "apex_height_error": tol.apex_height_error,
        "phase_time_error": tol.phase_time_error, "dense_violation": tol.dense_violation,
        "ledger_residual_optimal": tol.ledger_residual, "ledger_residual_simulated": tol.ledger_residual,
        "user_constraints": tol.user_constraints,
    }
    checks = []
    for name, (what, unit, _, _) in CHECKS.items():
        if name == "user_constraints" and not solution.problem.all_constraints:
            continue  # nothing to re-check: a check that cannot fail is not reported
        value, limit = values[name], limits[name]
        if name == "completed":
            passed = completed
            detail = "every hop reached its apex" if passed else "; ".join(problems)
        else:
            passed = bool(value <= limit)  # nan never passes
            detail = "" if not math.isnan(value) else "not measured: the re-simulation did not complete"
            if name == "dense_violation" and dense.where is not None:
                w = dense.where
                detail = f"largest at hop {w.hop}, {w.phase}, t = {w.t:.4g} s"
            if name == "user_constraints" and users:
                worst = max(users, key=lambda u: u.violation)
                detail = f"largest: {worst.label} (hop {worst.hop}, value {worst.value:.6g})"
        checks.append(VerificationCheck(name=name, what=what, value=value, tolerance=limit, unit=unit,
                                        passed=passed, detail=detail))
    return Verification(
        method="playback of the optimal actual pair thrust per phase in the event-detecting simulator "
               "(ideal motors), phases ended by the simulator's guards",
        passed=all(c.passed for c in checks),
        checks=tuple(checks),
        tolerances=tol,
        completed=completed,
        max_apex_height_error=values["apex_height_error"],
        max_phase_time_error=values["phase_time_error"],
        max_dense_violation=dense.value,
        max_dense_violation_at=dense.where,
        max_ledger_residual_optimal=values["ledger_residual_optimal"],
        max_ledger_residual_simulated=values["ledger_residual_simulated"],
        user_constraints=tuple(users),
        hops=tuple(hops_report),
    )


def constraint_violations(solution, simulated: list) -> list[ConstraintCheck]:
    """Each user constraint (and the kind's default ones) evaluated on the re-simulated hops.

    Returns one :class:`ConstraintCheck` per constraint and hop: its label, the worst value, and the
    violation relative to the bound's size ``max(|lower|, |upper|, 1)`` (0 when it holds).
    """
    from mhrtrajopt.ocp.points import Where, parse_point, quantities_of_trajectory

    problem = solution.problem
    model = problem.ocp_description
    out = []
    for c in problem.all_constraints:
        point = parse_point(c.at, n_hops=len(solution.hops))
        lo, hi = c.bounds()
        size = max(abs(v) for v in (c.lower, c.upper, 1.0) if math.isfinite(v))
        for i, hop in enumerate(simulated):
            if point.hop is not None and point.hop != i:
                continue
            points = [(point.phase, point.where)]
            if problem.periodic and (point.phase, point.where) == ("drop", Where.START):
                points.append(("rebound", Where.END))  # a periodic hop's apex: where the re-simulation arrives
            for phase, where in points:
                traj = next((ph for ph in hop.phases if ph.phase == phase), None)
                if traj is None:
                    continue
                rows = np.asarray(c.rows(quantities_of_trajectory(traj, solution.robot, model, where)),
                                  dtype=float).ravel()
                excess = np.maximum(np.maximum(lo - rows, rows - hi), 0.0)
                k = int(np.argmax(excess))
                out.append(ConstraintCheck(label=c.label + ("" if phase == point.phase else " (re-simulated apex)"),
                                           hop=i, value=float(rows[k]), violation=float(excess[k] / size)))
    return out


def _shown(check: VerificationCheck) -> str:
    _, _, scale, unit = CHECKS[check.name]
    value, limit = check.value, check.tolerance
    text = "not measured" if math.isnan(value) else f"{scale * value:.4g} {unit}"
    return f"{check.what} {text} (tolerance {scale * limit:.4g} {unit})"


def verification_message(report: Verification, method: str | None = None) -> str:
    """What failed in a verification report, by how much, and what to change ("" when it passed).

    Parameters
    ----------
    report : Verification
        A verification report (its ``checks``).
    method : str, optional
        The transcription's name (for the advice).

    Returns
    -------
    str
    """
    failed = report.failed_checks
    if not failed:
        return ""
    parts = []
    for c in failed:
        if c.name == "completed":
            parts.append(f"the re-simulation did not complete ({c.detail})")
        elif not math.isnan(c.value):
            parts.append(_shown(c))
    text = "the optimum does not re-verify: " + "; ".join(parts) + "."
    if any(c.name == "completed" for c in failed):
        text += (" The event-detecting simulator stopped the played-back optimum: it breaks a check the simulator "
                 "applies (see verification.hops, also in solution.json).")
    else:
        other = " or hermite-simpson instead of trapezoidal" if method == "trapezoidal" else ""
        text += (f" The transcription is too coarse for this hop: use more intervals (e.g. twice as many){other}; "
                 "or, if this accuracy is enough, loosen the [verification] tolerances.")
    return text


@dataclass(frozen=True)
class _FullThrustWhileRising:
    """Thrust ``alpha`` times the weight while the robot rises: in the rebound and while the leg extends.

    A threshold law in every phase, so the compiled simulator runs it (the SciPy path imports
    scipy.integrate and takes Python steps).

    Attributes
    ----------
    weight : float
        The robot's weight [N].
    alpha : float
        Thrust-to-weight ratio while thrusting [-].
    """

    weight: float
    alpha: float

    @functools.cached_property
    def _laws(self) -> dict[Phase, ThresholdLaw]:
        """The law of each phase, made once (``__call__`` runs at every step of the SciPy path)."""
        full, off = (self.alpha * self.weight, 0.0), (0.0, 0.0)
        return {Phase.DROP: ThresholdLaw("vy", 0.0, off, off),
                Phase.STANCE: ThresholdLaw("rdot", 0.0, off, full),  # full while rdot < 0
                Phase.REBOUND: ThresholdLaw("vy", 0.0, full, off)}

    def threshold_law(self, phase: Phase) -> ThresholdLaw:
        return self._laws[phase]

    def __call__(self, phase: Phase, t: float, state: HybridState) -> tuple[float, float]:
        return self.threshold_law(phase)(state)

    def switching_functions(self, phase: Phase):
        return [lambda t, s: s.rdot] if phase is Phase.STANCE else []


@functools.lru_cache(maxsize=64)
def max_reachable_height(robot: Robot, alpha_limit: float) -> float:
    """Largest periodic hop height with full thrust whenever the robot rises [m] (inf if ``alpha >= 1``).

    Parameters
    ----------
    robot : Robot
        The robot.
    alpha_limit : float
        Thrust-to-weight limit [-].

    Returns
    -------
    float
        The height [m] (to 1 mm; 0 if not even 5 cm is held, 60 m if even that is exceeded).
    """
    return _reachable_height(robot, alpha_limit)


def _reachable_height(robot: Robot, alpha_limit: float, integrator: str = "auto") -> float:
    """:func:`max_reachable_height`, uncached, on the simulator path ``integrator`` (SimulationOptions')."""
    if alpha_limit >= 1.0:
        return math.inf
    policy = _FullThrustWhileRising(robot.weight, alpha_limit)
    opts = SimulationOptions(rtol=1e-8, atol=1e-8, store_time_series=False, integrator=integrator)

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
