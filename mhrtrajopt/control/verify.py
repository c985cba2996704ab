"""Closed-loop verification in the nonlinear hybrid simulator (Monte Carlo over hops).

Vertical hopping at ``VerificationSpec.drop_height`` (or a sequence of apex
commands) with a feed-forward energy input, the digital cascade controller
with its sensor models, and a random perturbation of the apex state before
every hop (pitch, pitch rate, horizontal speed; seeded). With an apex loop
(:class:`~mhrtrajopt.control.apex.ApexLoopDesign`) the controller sets each
hop's feed-forward from the measured apex; without one it flies the given
feed-forward every hop. The hops run one by one with
:func:`mhrtrajopt.sim.simulate_hop`, the clock continuing from hop to hop,
so one controller instance sees the whole run.

Reported per run (:class:`ClosedLoopRun`): touchdown angles, apex positions
and heights with their commands, the knob of every hop, energy per hop,
stroke and friction demand, the controller's effort, and the first
violation if a hop failed (a failed hop and every hop not reached count as
out of tolerance). :mod:`mhrtrajopt.control.mission` judges it.
"""

from __future__ import annotations

import math
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Callable

import numpy as np

from mhrtrajopt.control.controller import CascadeGains, SampledCascadePD
from mhrtrajopt.control.feedforward import FeedForward, ReboundFeedForward
from mhrtrajopt.control.spec import ControlSpec
from mhrtrajopt.sweep.pools import completed
from mhrtrajopt.errors import Unreachable
from mhrtrajopt.model.parameters import Robot
from mhrtrajopt.sim.policy import ConstantReboundThrust, describe_policy
from mhrtrajopt.sim.simulator import ApexState, SimulationOptions, initial_apex, simulate_hop

if TYPE_CHECKING:
    from mhrtrajopt.control.apex import ApexLoopDesign

__all__ = [
    "TIGHT_OPTIONS",
    "steady_alpha_p",
    "feedforward_alpha",
    "ClosedLoopRun",
    "run_closed_loop",
    "compare_gains",
    "run_closed_loops",
]

#: Integrator options of the Monte Carlo runs (the controller restarts the
#: integrator every millisecond, so tight tolerances cost little accuracy here).
TIGHT_OPTIONS = SimulationOptions(rtol=1e-8, atol=1e-8, store_time_series=False)


def feedforward_alpha(robot: Robot, spec: ControlSpec) -> float:
    """The verification's rebound thrust-to-weight: ``spec.verification.alpha_p``, else :func:`steady_alpha_p` [-].

    Parameters
    ----------
    robot : Robot
        The robot.
    spec : ControlSpec
        The specification (its verification's ``alpha_p`` and drop height).

    Returns
    -------
    float
        ``alpha_p`` [-].
    """
    v = spec.verification
    return v.alpha_p if v.alpha_p is not None else steady_alpha_p(robot, v.drop_height)


def steady_alpha_p(robot: Robot, height: float, *, options: SimulationOptions | None = None) -> float:
    """Rebound thrust-to-weight (C1, vertical hop) that returns to the same apex height [-].

    Parameters
    ----------
    robot : Robot
    height : float
        Apex foot clearance [m].
    options : SimulationOptions

    Raises
    ------
    Unreachable
        When no thrust within the robot's ``alpha_max`` (at most 95 %) keeps the height.
    """
    from mhrtrajopt.roots import brentq

    opts = options or TIGHT_OPTIONS

    def excess(alpha: float) -> float:
        policy = ConstantReboundThrust(alpha, robot.weight)
        start = initial_apex(robot, height)
        apex = start
        for _ in range(2):  # the motors still carry the rebound thrust at apex: start from that lag state
            hop, nxt = simulate_hop(robot, policy, apex, options=opts)
            if nxt is None:
                return -1.0
            apex = ApexState(z=start.z, thrust=nxt.thrust)
        return hop.delta_rd - 1.0

    hi = min(robot.alpha_max, 0.95)  # near 1 the rebound takes too long to reach an apex
    if excess(hi) < 0:
        raise Unreachable(f"no rebound thrust up to {100 * hi:.4g} % of the weight keeps a {height:g} m hop height "
                          "(C1): lower the height or give the robot more thrust",
                          {"height_m": height, "alpha_max": robot.alpha_max})
    return float(brentq(excess, 0.0, hi, xtol=1e-5))


@dataclass(frozen=True)
class ClosedLoopRun:
    """A closed-loop Monte Carlo run.

    Attributes
    ----------
    label : str
    hops_requested : int
    touchdown_angles : ndarray
        Touchdown leg angle of every hop that touched down [rad].
    apex_x : ndarray
        Horizontal position of every apex reached after the first [m].
    apex_heights : ndarray
        Foot clearance of those apexes [m].
    failure : str or None
        The violation that ended the run early.
    tolerance : float
        Touchdown-angle tolerance [rad].
    runtime : float
        Wall time [s].
    inputs : dict
        Robot, gains, spec pieces, seed, version.
    commands : ndarray
        Commanded apex of every completed hop [m] (the apex it should end at).
    knobs : ndarray
        Energy knob of every completed hop (empty without an apex loop).
    electrical_energy : ndarray
        Rotor electrical energy of every completed hop [J].
    twr_cyc : ndarray
        Cycle thrust-to-weight of every completed hop [-].
    strokes : ndarray
        Largest band stretch of every stance [m].
    mu_required : ndarray
        Friction coefficient every completed hop needed [-].
    effort : dict
        Linear PD output RMS/max/percentiles and shaped differential thrust RMS [N].
    """

    label: str
    hops_requested: int
    touchdown_angles: np.ndarray
    apex_x: np.ndarray
    apex_heights: np.ndarray
    failure: str | None
    tolerance: float
    runtime: float
    inputs: dict = field(default_factory=dict)
    commands: np.ndarray = field(default_factory=lambda: np.zeros(0))
    knobs: np.ndarray = field(default_factory=lambda: np.zeros(0))
    electrical_energy: np.ndarray = field(default_factory=lambda: np.zeros(0))
    twr_cyc: np.ndarray = field(default_factory=lambda: np.zeros(0))
    strokes: np.ndarray = field(default_factory=lambda: np.zeros(0))
    mu_required: np.ndarray = field(default_factory=lambda: np.zeros(0))
    effort: dict = field(default_factory=dict)

    @property
    def errors(self) -> np.ndarray:
        """Absolute touchdown-angle errors [rad]."""
        return np.abs(self.touchdown_angles)

    @property
    def completed(self) -> bool:
        """Every requested hop completed."""
        return self.failure is None and self.apex_heights.size == self.hops_requested

    @property
    def fraction_within(self) -> float:
        """Share of the requested hops that touched down within the tolerance [-]."""
        return float(np.sum(self.errors <= self.tolerance)) / self.hops_requested

    @property
    def mean_error(self) -> float:
        """Mean absolute touchdown-angle error [rad]."""
        return float(np.mean(self.errors)) if self.errors.size else math.nan

    @property
    def p95_error(self) -> float:
        """95th percentile of the absolute touchdown-angle error [rad]."""
        return float(np.percentile(self.errors, 95)) if self.errors.size else math.nan

    @property
    def max_drift(self) -> float:
        """Largest apex distance from the start [m]."""
        return float(np.max(np.abs(self.apex_x))) if self.apex_x.size else math.nan

    @property
    def rms_hop_drift(self) -> float:
        """RMS apex-to-apex horizontal displacement [m]."""
        if self.apex_x.size == 0:
            return math.nan
        steps = np.diff(np.concatenate([[0.0], self.apex_x]))
        return float(np.sqrt(np.mean(steps**2)))

    @property
    def apex_ratios(self) -> np.ndarray:
        """Every apex over its command [-]."""
        n = min(self.apex_heights.size, self.commands.size)
        return self.apex_heights[:n] / self.commands[:n]

    def summary(self) -> dict:
        """Statistics at the edges' units (degrees, percent, metres)."""
        ratios = self.apex_ratios
        return {
            "label": self.label, "hops_requested": self.hops_requested, "touchdowns": int(self.touchdown_angles.size),
            "failure": self.failure, "tolerance_deg": math.degrees(self.tolerance),
            "within_tolerance_pct": 100 * self.fraction_within,
            "touchdown_error_mean_deg": math.degrees(self.mean_error),
            "touchdown_error_p95_deg": math.degrees(self.p95_error),
            "touchdown_error_max_deg": math.degrees(float(np.max(self.errors))) if self.errors.size else None,
            "drift_max_m": self.max_drift, "drift_final_m": float(abs(self.apex_x[-1])) if self.apex_x.size else None,
            "drift_rms_per_hop_m": self.rms_hop_drift,
            "apex_height_mean_m": float(np.mean(self.apex_heights)) if self.apex_heights.size else None,
            "apex_height_min_m": float(np.min(self.apex_heights)) if self.apex_heights.size else None,
            "apex_over_command_mean_pct": 100 * float(np.mean(ratios)) if ratios.size else None,
            "apex_over_command_min_pct": 100 * float(np.min(ratios)) if ratios.size else None,
            "electrical_energy_mean_j": float(np.mean(self.electrical_energy)) if self.electrical_energy.size else None,
            "twr_cyc_mean_pct": 100 * float(np.mean(self.twr_cyc)) if self.twr_cyc.size else None,
            "stroke_max_m": float(np.max(self.strokes)) if self.strokes.size else None,
            "mu_required_max": float(np.max(self.mu_required)) if self.mu_required.size else None,
            "knob_mean": float(np.mean(self.knobs)) if self.knobs.size else None,
            "effort": self.effort,
            "runtime_s": self.runtime,
        }


def _perturb(apex: ApexState, rng: np.random.Generator, spec: ControlSpec) -> ApexState:
    from mhrtrajopt.model.hopper import FLIGHT_LAYOUT

    v = spec.verification
    state = FLIGHT_LAYOUT.to_dict(np.asarray(apex.z, dtype=float))
    state["theta"] = float(np.clip(state["theta"] + rng.normal(0.0, v.theta_disturbance), -1.2, 1.2))
    state["omega"] += float(rng.normal(0.0, v.omega_disturbance))
    state["vx"] += float(rng.normal(0.0, v.vx_disturbance))
    return ApexState(z=tuple(float(x) for x in FLIGHT_LAYOUT.pack(state)), thrust=apex.thrust)


def _effort(ctrl: SampledCascadePD) -> dict:
    e = ctrl.effort
    values = np.abs(np.asarray(e.pd_values)) if e.pd_values else np.zeros(1)
    return {"ticks": e.ticks, "pd_rms_n": e.pd_rms, "pd_max_n": e.pd_max, "shaped_rms_n": e.shaped_rms,
            "pd_abs_p05_n": float(np.percentile(values, 5)), "pd_abs_p50_n": float(np.percentile(values, 50)),
            "pd_abs_p99_n": float(np.percentile(values, 99))}


def run_closed_loop(robot: Robot, gains: CascadeGains, spec: ControlSpec, *, feedforward: FeedForward | None = None,
                    label: str = "tuned", seed: int | None = None, hops: int | None = None,
                    options: SimulationOptions | None = None, noise: bool = True,
                    apex_loop: "ApexLoopDesign | None" = None, commands: Callable[[int], float] | None = None,
                    progress: Callable[[int], None] | None = None) -> ClosedLoopRun:
    """Hop ``hops`` times under the digital cascade controller with apex perturbations.

    Parameters
    ----------
    robot : Robot
    gains : CascadeGains
    spec : ControlSpec
        Sensors, shaping and the verification settings (height, hops, seed,
        disturbances, tolerance, feed-forward thrust).
    feedforward : FeedForward, optional
        ``(phase, t) -> (U1, U2)`` [N] flown every hop; default: the C1
        rebound thrust ``spec.verification.alpha_p`` (or the one that keeps
        the height). Ignored with ``apex_loop``.
    label : str
        Name of the run in reports.
    seed, hops : int, optional
        Override the spec's.
    options : SimulationOptions, optional
        Default :data:`TIGHT_OPTIONS`.
    noise : bool
        Sensor noise on or off.
    apex_loop : ApexLoopDesign, optional
        The hop-level apex-height loop: every hop's feed-forward comes from
        it, from the measured apex.
    commands : callable, optional
        ``hop index -> commanded apex`` [m] (default: the spec's drop height
        every hop).
    progress : callable, optional
        Called with 1 after every hop.
    """
    from mhrtrajopt import __version__
    from mhrtrajopt.control.apex import ApexRegulator

    v = spec.verification
    seed = v.seed if seed is None else int(seed)
    hops = v.hops if hops is None else int(hops)
    opts = options or TIGHT_OPTIONS
    command = commands or (lambda k: v.drop_height)
    regulator = None
    if apex_loop is not None:
        regulator = ApexRegulator(apex_loop, command)
        for k in range(hops):  # every command must be a design point, before any work
            apex_loop.point(command(k))
    elif feedforward is None:
        feedforward = ReboundFeedForward(feedforward_alpha(robot, spec) * robot.weight)
    planned = getattr(feedforward, "height", None) if regulator is None else None
    if planned is not None and abs(planned - v.drop_height) > 1e-9:
        raise ValueError(f"verification.drop_height = {v.drop_height:g} m does not match the feed-forward, which is "
                         f"planned from a {planned:g} m apex: set the spec's drop height to {planned:g} m")
    start_height = command(0) if commands is not None else v.drop_height
    dist_seed, noise_seed = np.random.SeedSequence(seed).spawn(2)
    rng = np.random.default_rng(dist_seed)
    ctrl = SampledCascadePD(robot, gains, spec.sensors, spec.shaping, feedforward,
                            seed=int(noise_seed.generate_state(1)[0]), noise=noise, apex_loop=regulator)
    start = time.perf_counter()
    apex = initial_apex(robot, start_height)
    t = 0.0
    angles, xs, heights, cmds, energy, twr, strokes, mus = [], [], [], [], [], [], [], []
    failure = None
    for i in range(hops):
        apex = _perturb(apex, rng, spec)
        hop, nxt = simulate_hop(robot, ctrl, apex, index=i, t0=t, options=opts)
        if "touchdown_angle" in hop.info:
            angles.append(hop.info["touchdown_angle"])
        if len(hop.phases) > 1:
            strokes.append(float(np.max(hop.phases[1].r)))
        if progress is not None:
            progress(1)
        if nxt is None:
            failure = hop.failure or "incomplete"
            break
        t = float(hop.phases[-1].t[-1])
        xs.append(nxt.z[0])
        heights.append(hop.h_r)
        cmds.append(command(i))
        energy.append(hop.info["electrical_energy"])
        twr.append(hop.twr_cyc)
        mus.append(hop.info["mu_required"])
        apex = nxt
    runtime = time.perf_counter() - start
    knobs = np.array([row[2] for row in regulator.log[:len(heights)]]) if regulator is not None else np.zeros(0)
    inputs = {
        "version": __version__, "robot": robot.to_dict(), "gains": gains.to_dict(), "seed": seed, "hops": hops,
        "noise": noise, "controller": ctrl.describe(),
        "feedforward": (describe_policy(feedforward, key="kind") if regulator is None
                        else {"kind": "apex_loop", **apex_loop.knob.describe()}),
        "commands_m": sorted({float(command(k)) for k in range(hops)}),
        "simulation_options": {"rtol": opts.rtol, "atol": opts.atol, "method": opts.method},
    }
    return ClosedLoopRun(label=label, hops_requested=hops, touchdown_angles=np.array(angles), apex_x=np.array(xs),
                         apex_heights=np.array(heights), failure=failure, tolerance=v.touchdown_tolerance,
                         runtime=runtime, inputs=inputs, commands=np.array(cmds), knobs=knobs,
                         electrical_energy=np.array(energy), twr_cyc=np.array(twr), strokes=np.array(strokes),
                         mu_required=np.array(mus), effort=_effort(ctrl))


def _run_job(args) -> ClosedLoopRun:
    robot, gains, spec, label, kwargs = args
    return run_closed_loop(robot, gains, spec, label=label, **kwargs)


def _job_hops(job) -> int:
    _, _, spec, _, kwargs = job
    return int(kwargs.get("hops") or spec.verification.hops)


def run_closed_loops(jobs: list[tuple[Robot, CascadeGains, ControlSpec, str, dict]], *,
                     workers: int = 1, progress: bool = False) -> tuple[ClosedLoopRun, ...]:
    """Several :func:`run_closed_loop` calls ``(robot, gains, spec, label, kwargs)``, in up to ``workers`` processes.

    Parameters
    ----------
    jobs : list
    workers : int
        Processes (1: in this process).
    progress : bool
        Show a tqdm progress bar (hops) on stderr.
    """
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=sum(_job_hops(j) for j in jobs), unit="hop", desc="closed loop", file=sys.stderr,
                   leave=False)
    try:
        if workers <= 1 or len(jobs) <= 1:
            hook = {"progress": bar.update} if bar is not None else {}
            return tuple(run_closed_loop(robot, gains, spec, label=label, **{**kwargs, **hook})
                         for robot, gains, spec, label, kwargs in jobs)
        results: list[ClosedLoopRun | None] = [None] * len(jobs)
        with ProcessPoolExecutor(max_workers=min(workers, len(jobs))) as pool:
            futures = {pool.submit(_run_job, j): i for i, j in enumerate(jobs)}
            for fut in completed(futures):  # short waits: a Ctrl-C the kernel gives another thread gets through
                i = futures[fut]
                results[i] = fut.result()
                if bar is not None:
                    bar.update(_job_hops(jobs[i]))
        return tuple(results)  # type: ignore[arg-type]
    finally:
        if bar is not None:
            bar.close()


def compare_gains(robot: Robot, tuned: CascadeGains, spec: ControlSpec, *, poor: CascadeGains | None = None,
                  workers: int = 1, **kwargs) -> tuple[ClosedLoopRun, ClosedLoopRun]:
    """The tuned gains and a deliberately poor set (default: tuned x ``poor_gain_scale``), same seed.

    Parameters
    ----------
    robot : Robot
        The robot.
    tuned : CascadeGains
        The tuned gains.
    spec : ControlSpec
        The specification (its ``poor_gain_scale`` and, without a feed-forward, its C1 ``alpha_p``).
    poor : CascadeGains, optional
        The poor set (default ``tuned.scaled(spec.verification.poor_gain_scale)``).
    workers : int
        Processes to run the two sets in (1: in this process; 2: side by side).
    **kwargs : Any
        Passed to :func:`run_closed_loop` (``feedforward``, ``seed``, ``hops``, ``options``, ``noise``,
        ``apex_loop``, ``commands``); without ``feedforward`` or ``apex_loop`` the C1 rebound
        feed-forward at :func:`feedforward_alpha` is flown.

    Returns
    -------
    tuple of ClosedLoopRun
        The ``"tuned"`` and ``"poor"`` runs.
    """
    poor = poor or tuned.scaled(spec.verification.poor_gain_scale)
    if "feedforward" not in kwargs and "apex_loop" not in kwargs:
        kwargs["feedforward"] = ReboundFeedForward(feedforward_alpha(robot, spec) * robot.weight)
    jobs = [(robot, tuned, spec, "tuned", kwargs), (robot, poor, spec, "poor", kwargs)]
    return run_closed_loops(jobs, workers=workers)  # type: ignore[return-value]
