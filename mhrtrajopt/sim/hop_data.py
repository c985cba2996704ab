"""The bookkeeping of a simulated hop: phase samples, compiled-path commands, the energy ledger.

Helpers of :mod:`mhrtrajopt.sim.simulator` (kept apart so that module stays
readable): which points of an integrated phase are sampled, the commands of
a policy as the compiled path evaluates it at those points, the hop's
nine-term energy ledger from the phases' quadratures, the details of the
violations, and a hop reduced to its phases' end points.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from mhrtrajopt.model.protocol import HOP_PHASES, RATES
from mhrtrajopt.sim import limits
from mhrtrajopt.sim.integration import PhaseRun, sample_phase
from mhrtrajopt.sim.kernels import _STATE_FIELDS, PhaseKernel
from mhrtrajopt.sim.results import Ledger, PhaseTrajectory

__all__ = ["phase_samples", "spec_commands", "hop_ledger", "entry_detail", "violation_detail", "limit_source",
           "soft_violations", "end_points"]


def phase_samples(contact: bool, run: PhaseRun, t0: float, t1: float, opts, store: bool) -> tuple[np.ndarray,
                                                                                                  np.ndarray]:
    """The times and states a phase's trajectory is made of.

    Contact phases are sampled uniformly and at the integrator's own steps (so path maxima are not missed
    between samples), even when the time series is not stored; flight phases uniformly when ``store``,
    else at their two ends.

    Parameters
    ----------
    contact : bool
        Whether the phase is a contact phase.
    run : PhaseRun
        The integrated phase.
    t0, t1 : float
        Phase start and end [s].
    opts : SimulationOptions
        The sample spacing and counts.
    store : bool
        Whether the time series is stored.

    Returns
    -------
    ts : ndarray, shape (K,)
        Sample times [s].
    ys : ndarray, shape (n, K)
        The integrator states there (the last column is ``run.y_end``).
    """
    if contact:
        if not run.dense:
            return np.array([t0]), run.y_end[:, None]
        ts, ys = sample_phase(run, t0, t1, opts)
        steps_t = np.concatenate(run.t)
        steps_y = np.concatenate(run.y, axis=1)
        order = np.argsort(np.concatenate([ts, steps_t]), kind="stable")
        ts = np.concatenate([ts, steps_t])[order]
        ys = np.concatenate([ys, steps_y], axis=1)[:, order]
        keep = np.concatenate([[True], np.diff(ts) > 1e-12])
        ts, ys = ts[keep], ys[:, keep]
        ys[:, -1] = run.y_end
        return ts, ys
    if store:
        return sample_phase(run, t0, t1, opts)
    return np.array([t0, t1]), np.column_stack([run.y[0][:, 0], run.y_end])


def spec_commands(k: PhaseKernel, spec, t: np.ndarray, ys: np.ndarray) -> np.ndarray:
    """The commands of a compiled-path policy at phase times ``t`` [s] and states ``ys`` (columns).

    Parameters
    ----------
    k : PhaseKernel
        The phase.
    spec : PhasePolicy
        The policy in this phase as the compiled path evaluates it.
    t : ndarray, shape (K,)
        Phase times [s].
    ys : ndarray, shape (n, K)
        Integrator states.

    Returns
    -------
    ndarray, shape (n_act, K)
        The actuator forces [N].
    """
    states = {} if spec.field is None else {spec.field: ys[k._c.fields[_STATE_FIELDS.index(spec.field)]]}
    return spec.commands(t, states)


def hop_ledger(kernels: dict[str, PhaseKernel], quads: dict[str, np.ndarray], losses: dict[str, float],
               le_start: float, le_end: float) -> tuple[Ledger, dict[str, dict[str, float]]]:
    """The nine-term ledger of a hop and the rates per policy phase.

    Every model phase counts towards the hop phase its policy sees (an early flight, airborne
    before the leg reaches its stop, counts as rebound); the impact losses are the touchdown
    and the leg reaching its stop (at the liftoff, or after an early flight).

    Parameters
    ----------
    kernels : dict of str to PhaseKernel
        The model's phases.
    quads : dict of str to ndarray
        Per phase run: the integrated rates (the model's ``RATES`` order) [J, N s, ...].
    losses : dict of str to float
        Impact energy losses by transition name [J].
    le_start, le_end : float
        Locomotion energy at the hop's first and last apex [J].

    Returns
    -------
    ledger : Ledger
        The hop's ledger [J].
    per_phase : dict of str to dict of str to float
        ``per_phase[rate][hop phase]``: each integrated rate per hop phase.
    """
    per: dict[str, dict[str, float]] = {rate: {ph: 0.0 for ph in HOP_PHASES} for rate in RATES.names}
    for name, quad in quads.items():
        for rate, value in RATES.to_dict(quad).items():
            per[rate][kernels[name].policy_phase] += float(value)
    lo = losses.get("liftoff", 0.0) + losses.get("leg_stop", 0.0) + losses.get("early_liftoff", 0.0)
    thrust, drag, damp = per["thrust_power"], per["drag_power"], per["damping_power"]
    ledger = Ledger(
        E_d=thrust["drop"], E_s=thrust["stance"], E_r=thrust["rebound"], E_FDd=drag["drop"],
        E_TD=losses.get("touchdown", 0.0), E_mech=damp["stance"] + damp["rebound"], E_FDs=drag["stance"],
        E_LO=lo, E_FDr=drag["rebound"], LE_start=le_start, LE_end=le_end,
    )
    return ledger, per


def entry_detail(kind: str, obs: dict) -> str:
    """The detail of a violation found as a phase begins.

    Parameters
    ----------
    kind : str
        The violation's kind (a ``Violation`` value).
    obs : dict
        The observation at the phase start.

    Returns
    -------
    str
    """
    if kind == "no_rebound":  # Violation.NO_REBOUND
        return f"vertical speed after liftoff is {obs['vy']:.4g} m/s <= 0: hopping has stopped"
    return f"{kind} at the phase start"


def violation_detail(kind: str, name: str, run: PhaseRun, obs: dict, robot, opts) -> str:
    """The detail of a violation that ended a phase.

    Parameters
    ----------
    kind : str
        The violation's kind (a ``Violation`` value).
    name : str
        The model phase.
    run : PhaseRun
        The integrated phase (its time limit and why it ended).
    obs : dict
        The observation at the phase end.
    robot : Robot or SlipRobot
        The robot (friction coefficient, stroke limit).
    opts : SimulationOptions
        The options (whether the time limit is fixed).

    Returns
    -------
    str
    """
    if kind in ("no_touchdown", "no_liftoff", "no_rebound"):
        what = {"drop": "touchdown", "stance": "liftoff", "rebound": "apex"}.get(name, "end")
        tail = ": the thrust holds the robot up" if kind == "no_rebound" else ""
        return f"no {what} within {run.limit:.4g} s {limit_source(opts.max_phase_time, name)}{tail}"
    mu = robot.mu_friction
    return {
        "early_foot_liftoff": f"F_y fell to 0 with r = {obs['r']:.4g} m still > 0",
        "slip": f"|F_x| = {abs(obs['Fx']):.4g} N reached mu F_y = {mu * obs['Fy']:.4g} N",
        "stroke_limit": f"stroke reached r_max = {getattr(robot, 'r_max', math.nan):g} m",
        "tipped_over": "leg angle passed +-90 deg",
    }.get(kind, f"{name} ended by {run.reason}")


def limit_source(max_phase_time: float, phase: str) -> str:
    """Where a phase's time limit came from, for messages.

    Parameters
    ----------
    max_phase_time : float
        ``SimulationOptions.max_phase_time`` [s] (``inf``: derived limits).
    phase : str
        The model phase (``"drop"``, ``"stance"`` or ``"rebound"``).

    Returns
    -------
    str
    """
    if math.isfinite(max_phase_time):
        return "(SimulationOptions.max_phase_time)"
    what = {"drop": "the estimated fall time", "stance": "the spring-mass half period",
            "rebound": "the estimated time to apex"}[phase]
    return (f"(the derived limit: {limits.PHASE_TIME_MULTIPLE:g} x {what}, at least "
            f"{limits.PHASE_TIME_FLOOR:g} s; set SimulationOptions.max_phase_time to change it)")


def soft_violations(k: PhaseKernel, traj: PhaseTrajectory, p: np.ndarray, c: np.ndarray,
                    robot) -> list[tuple[str, float, str]]:
    """The soft path checks broken on a phase's samples (and integrator steps), when violations are only recorded.

    Parameters
    ----------
    k : PhaseKernel
        The phase.
    traj : PhaseTrajectory
        Its samples.
    p, c : ndarray
        The robot's parameter vector and the phase constants.
    robot : Robot or SlipRobot
        The robot (weight, friction coefficient, stroke limit).

    Returns
    -------
    list of (str, float, str)
        ``(kind, time [s] on the simulation clock, detail)`` per broken check (``kind``: a ``Violation`` value).
    """
    out = []
    for i, check in enumerate(k.checks):
        if check.violation is None or check.terminal:
            continue
        margins = k.sample_margins(traj, i, p, c, robot.weight)
        j = int(np.argmin(margins))
        if margins[j] < 0.0:
            kind = check.violation
            if kind == "slip":
                detail = f"stance needs mu = {traj.mu_required():.4g} > mu_friction = {robot.mu_friction:g}"
                t_at = traj.t_of_max_mu()
            elif kind == "stroke_limit":
                detail = f"stroke r = {traj.r.max():.4g} m > r_max = {robot.r_max:g} m"
                t_at = float(traj.t[np.argmax(traj.r)])
            else:
                detail = f"{check.name}: {check.rows[0]} broken by {-margins[j]:.4g}"
                t_at = float(traj.t[j])
            out.append((kind, t_at, detail))
    return out


def end_points(traj: PhaseTrajectory) -> PhaseTrajectory:
    """``traj`` reduced to its first and last samples (hops past ``SimulationOptions.series_hops``).

    Parameters
    ----------
    traj : PhaseTrajectory
        A phase's samples.

    Returns
    -------
    PhaseTrajectory
    """
    keep = [0, traj.t.size - 1] if traj.t.size > 1 else [0]
    arrays = {k: getattr(traj, k)[keep] for k in ("t", "x", "y", "theta", "r", "vx", "vy", "omega", "rdot", "U1",
                                                   "U2", "Fx", "Fy") if getattr(traj, k) is not None}
    return dataclasses.replace(traj, **arrays)
