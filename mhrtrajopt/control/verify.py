"""Closed-loop verification in the nonlinear hybrid simulator (Monte Carlo over hops).

Vertical hopping at ``VerificationSpec.drop_height`` with a feed-forward
rebound thrust (by default the C1 thrust that keeps the height, found by a
root search over the simulator), the digital cascade controller with its
sensor models, and a random perturbation of the apex state before every hop
(pitch, pitch rate, horizontal speed; seeded). The hops run one by one with
:func:`mhrtrajopt.sim.simulate_hop`, the clock continuing from hop to hop,
so one controller instance sees the whole run.

Reported per run: touchdown-angle error statistics (mean, 95th percentile,
share within the tolerance), horizontal drift of the apexes, apex heights,
and the first violation if a hop failed (a failed hop and every hop not
reached count as out of tolerance).
"""

from __future__ import annotations

import math
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import brentq

from mhrtrajopt.control.controller import CascadeGains, FeedForward, ReboundFeedForward, SampledCascadePD
from mhrtrajopt.control.spec import ControlSpec
from mhrtrajopt.model.parameters import Robot
from mhrtrajopt.sim.policy import ConstantReboundThrust, describe_policy
from mhrtrajopt.sim.simulator import ApexState, SimulationOptions, initial_apex, simulate_hop

__all__ = [
    "FAST_OPTIONS",
    "steady_alpha_p",
    "feedforward_alpha",
    "ClosedLoopRun",
    "run_closed_loop",
    "compare_gains",
    "run_closed_loops",
]

#: Integrator options of the Monte Carlo runs (the controller restarts the
#: integrator every millisecond, so tight tolerances cost little accuracy here).
FAST_OPTIONS = SimulationOptions(rtol=1e-8, atol=1e-8, store_time_series=False)


def feedforward_alpha(robot: Robot, spec: ControlSpec) -> float:
    """The verification's rebound thrust-to-weight: ``spec.verification.alpha_p``, else :func:`steady_alpha_p` [-]."""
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
    ValueError
        When no thrust within the robot's ``alpha_max`` keeps the height.
    """
    opts = options or FAST_OPTIONS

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
        raise ValueError(f"no rebound thrust up to {100 * hi:.4g} % of the weight keeps a {height:g} m hop height")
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

    @property
    def errors(self) -> np.ndarray:
        """Absolute touchdown-angle errors [rad]."""
        return np.abs(self.touchdown_angles)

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

    def summary(self) -> dict:
        """Statistics at the edges' units (degrees, percent, metres)."""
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


def run_closed_loop(robot: Robot, gains: CascadeGains, spec: ControlSpec, *, feedforward: FeedForward | None = None,
                    label: str = "tuned", seed: int | None = None, hops: int | None = None,
                    options: SimulationOptions | None = None, noise: bool = True) -> ClosedLoopRun:
    """Hop ``hops`` times under the digital cascade controller with apex perturbations.

    Parameters
    ----------
    robot : Robot
    gains : CascadeGains
    spec : ControlSpec
        Sensors, shaping and the verification settings (height, hops, seed,
        disturbances, tolerance, feed-forward thrust).
    feedforward : FeedForward, optional
        ``(phase, t) -> (U1, U2)`` [N]; default: the C1 rebound thrust
        ``spec.verification.alpha_p`` (or the one that keeps the height).
    label : str
        Name of the run in reports.
    seed, hops : int, optional
        Override the spec's.
    options : SimulationOptions, optional
        Default :data:`FAST_OPTIONS`.
    noise : bool
        Sensor noise on or off.
    """
    from mhrtrajopt import __version__

    v = spec.verification
    seed = v.seed if seed is None else int(seed)
    hops = v.hops if hops is None else int(hops)
    opts = options or FAST_OPTIONS
    if feedforward is None:
        feedforward = ReboundFeedForward(feedforward_alpha(robot, spec) * robot.weight)
    planned = getattr(feedforward, "height", None)
    if planned is not None and abs(planned - v.drop_height) > 1e-9:
        raise ValueError(f"verification.drop_height = {v.drop_height:g} m does not match the feed-forward, which is "
                         f"planned from a {planned:g} m apex: set the spec's drop height to {planned:g} m")
    dist_seed, noise_seed = np.random.SeedSequence(seed).spawn(2)
    rng = np.random.default_rng(dist_seed)
    ctrl = SampledCascadePD(robot, gains, spec.sensors, spec.shaping, feedforward,
                            seed=int(noise_seed.generate_state(1)[0]), noise=noise)
    start = time.perf_counter()
    apex = initial_apex(robot, v.drop_height)
    t = 0.0
    angles, xs, heights = [], [], []
    failure = None
    for i in range(hops):
        apex = _perturb(apex, rng, spec)
        hop, nxt = simulate_hop(robot, ctrl, apex, index=i, t0=t, options=opts)
        if "touchdown_angle" in hop.info:
            angles.append(hop.info["touchdown_angle"])
        if nxt is None:
            failure = hop.failure or "incomplete"
            break
        t = float(hop.phases[-1].t[-1])
        xs.append(nxt.z[0])
        heights.append(hop.h_r)
        apex = nxt
    runtime = time.perf_counter() - start
    inputs = {
        "version": __version__, "robot": robot.to_dict(), "gains": gains.to_dict(), "seed": seed, "hops": hops,
        "noise": noise, "controller": ctrl.describe(),
        "feedforward": describe_policy(feedforward, key="kind"),
        "simulation_options": {"rtol": opts.rtol, "atol": opts.atol, "method": opts.method},
    }
    return ClosedLoopRun(label=label, hops_requested=hops, touchdown_angles=np.array(angles), apex_x=np.array(xs),
                         apex_heights=np.array(heights), failure=failure, tolerance=v.touchdown_tolerance,
                         runtime=runtime, inputs=inputs)


def _run_job(args) -> ClosedLoopRun:
    robot, gains, spec, label, kwargs = args
    return run_closed_loop(robot, gains, spec, label=label, **kwargs)


def run_closed_loops(jobs: list[tuple[Robot, CascadeGains, ControlSpec, str, dict]], *,
                     workers: int = 1) -> tuple[ClosedLoopRun, ...]:
    """Several :func:`run_closed_loop` calls ``(robot, gains, spec, label, kwargs)``, in up to ``workers`` processes."""
    if workers <= 1 or len(jobs) <= 1:
        return tuple(_run_job(j) for j in jobs)
    with ProcessPoolExecutor(max_workers=min(workers, len(jobs))) as pool:
        return tuple(pool.map(_run_job, jobs))


def compare_gains(robot: Robot, tuned: CascadeGains, spec: ControlSpec, *, poor: CascadeGains | None = None,
                  workers: int = 1, **kwargs) -> tuple[ClosedLoopRun, ClosedLoopRun]:
    """The tuned gains and a deliberately poor set (default: tuned x ``poor_gain_scale``), same seed.

    Parameters
    ----------
    robot : Robot
    tuned : CascadeGains
    spec : ControlSpec
    poor : CascadeGains, optional
    workers : int
        Processes to run the two sets in (1: in this process; 2: side by side).
    **kwargs
        Passed to :func:`run_closed_loop` (``feedforward``, ``seed``, ``hops``, ``options``, ``noise``).
    """
    poor = poor or tuned.scaled(spec.verification.poor_gain_scale)
    if "feedforward" not in kwargs:
        kwargs["feedforward"] = ReboundFeedForward(feedforward_alpha(robot, spec) * robot.weight)
    jobs = [(robot, tuned, spec, "tuned", kwargs), (robot, poor, spec, "poor", kwargs)]
    return run_closed_loops(jobs, workers=workers)  # type: ignore[return-value]
