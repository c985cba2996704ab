"""Verify the attitude controller that flies: the sampled nonlinear loop, shaping included.

The linear design (:mod:`mhrtrajopt.control.tuning`) is checked on the
linear models. What the simulator flies adds the output shaping, the
mixer, the motor limits and the digital sensors. This module checks the
requirements of :class:`~mhrtrajopt.control.spec.LoopSpec` on that:

* **time domain**, on the sampled nonlinear loop in the simulator
  (:func:`simulated_step`): a long drop from a tilted, still apex; the
  pitch error ``theta / theta0`` must settle to 2 % within the settling
  limit with at most the allowed overshoot, for each step amplitude;
  chattering (a limit cycle) is measured on the last quarter of the record;
* **describing-function margins** (:func:`check_flown`): the shaping's
  describing function ``N(A)`` on the tuned loop over the PD-output
  amplitudes that occur, from the sensor-noise floor ``sqrt(2) |(kp
  sigma_theta, kd sigma_omega)|`` to the largest PD output of the Monte Carlo;
  every ``N(A) L`` must meet the phase and gain margins and the crossover range.

:func:`sqrt_feasibility` answers whether *any* PD gains with the paper's
signed square root can meet the attitude requirements: below saturation
``N(A) = c R / sqrt(A S)`` for any ``S``, ``R``, so over amplitudes
``[A_lo, A_hi]`` the loop gain spans ``sqrt(A_hi / A_lo)`` whatever ``S``
and ``R``; and as ``A -> 0`` the gain grows without bound, so the loop
slides on ``kp e + kd omega = 0`` and a step settles no faster than
``ln(50) kd / kp``. Since ``L = kp (1 + (kd/kp) s) P`` the margins depend on
``tau = kd / kp`` and one gain scale: the function finds the smallest
``tau`` for which any scale meets the margins (hence the settling floor)
and the largest gain spread any ``tau`` tolerates.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from mhrtrajopt.control.controller import CascadeGains, SampledCascadePD
from mhrtrajopt.control.feedforward import NoFeedForward
from mhrtrajopt.control.loop import LoopOptions, PDGains
from mhrtrajopt.control.shaping import ShapingReport, shaping_analysis
from mhrtrajopt.control.spec import ControlSpec, LoopSpec, Shaping, ShapingSpec
from mhrtrajopt.control.tuning import LoopDesign, _FastLoop, _margins_from_response, _plant3_attitude
from mhrtrajopt.model.parameters import Robot
from mhrtrajopt.sim.simulator import SimulationOptions, initial_apex, simulate_hop

__all__ = ["StepResponse", "simulated_step", "FlownCheck", "check_flown", "SqrtFeasibility", "sqrt_feasibility",
           "STEP_AMPLITUDES"]

#: Pitch step amplitudes of the time-domain check [rad] (1/6, 1 and 3 standard deviations of the apex kick).
STEP_AMPLITUDES = (math.radians(0.5), math.radians(3.0), math.radians(9.0))


@dataclass(frozen=True)
class StepResponse:
    """A pitch step of the sampled nonlinear loop in the simulator (a drop from a tilted, still apex).

    Attributes
    ----------
    amplitude : float
        Initial pitch ``theta0`` [rad] (the reference is upright).
    t, theta, U2 : ndarray
        Time since the apex [s], pitch [rad], actual differential thrust [N].
    overshoot : float
        Largest pitch past upright over ``theta0`` [-].
    settling_time : float
        Last time ``|theta| > 2 % |theta0|`` [s] (inf if still outside at the end).
    residual : float
        Largest ``|theta|`` over the last quarter of the record [rad] (the limit-cycle amplitude).
    chatter_frequency : float
        Frequency of the differential thrust's sign changes over the last quarter [Hz].
    u2_rms : float
        RMS differential thrust over the last quarter [N].
    """

    amplitude: float
    t: np.ndarray
    theta: np.ndarray
    U2: np.ndarray
    overshoot: float
    settling_time: float
    residual: float
    chatter_frequency: float
    u2_rms: float

    def to_dict(self) -> dict:
        """Edge units: degrees, percent."""
        return {"amplitude_deg": math.degrees(self.amplitude), "overshoot_pct": 100 * self.overshoot,
                "settling_time_s": self.settling_time, "residual_deg": math.degrees(self.residual),
                "chatter_frequency_hz": self.chatter_frequency, "u2_rms_n": self.u2_rms}


def simulated_step(robot: Robot, gains: CascadeGains, spec: ControlSpec, *, amplitude: float,
                   shaping: ShapingSpec | None = None, duration: float | None = None, noise: bool = False,
                   seed: int = 0) -> StepResponse:
    """A pitch step of the digital controller in the hybrid simulator.

    Parameters
    ----------
    robot : Robot
    gains : CascadeGains
    spec : ControlSpec
        Sensors and (unless ``shaping``) the shaping.
    amplitude : float
        Initial pitch [rad] (0 < abs(amplitude) < 30 deg).
    shaping : ShapingSpec, optional
        Fly another shaping than the spec's.
    duration : float, optional
        Length of the record [s] (default: three settling limits, at least 0.6 s).
    noise : bool
        Sensor noise (off by default: a step response is a noise-free test).
    seed : int
    """
    if not (math.isfinite(amplitude) and 0 < abs(amplitude) < math.radians(30.0)):
        raise ValueError(f"amplitude = {amplitude!r} rad is not allowed: it must lie in (0, 30) deg in magnitude")
    duration = duration or max(0.6, 3.0 * spec.attitude.settling_time_max)
    g = robot.g
    height = 0.5 * g * (duration + 0.1) ** 2 * 1.1  # drag lengthens the drop a little; keep a margin
    ctrl = SampledCascadePD(robot, gains, spec.sensors, shaping or spec.shaping, NoFeedForward(), seed=seed,
                            noise=noise)
    opts = SimulationOptions(rtol=1e-8, atol=1e-8, output_dt=spec.sensors.period, store_time_series=True)
    hop, _ = simulate_hop(robot, ctrl, initial_apex(robot, height, theta0=amplitude), options=opts)
    drop = hop.phases[0]
    t = np.asarray(drop.t) - drop.t[0]
    keep = t <= duration + 1e-12
    t, theta, U2 = t[keep], np.asarray(drop.theta)[keep], np.asarray(drop.U2)[keep]
    y = theta / amplitude
    overshoot = float(max(0.0, -np.min(y)))
    outside = np.nonzero(np.abs(y) > 0.02)[0]
    if outside.size and outside[-1] == y.size - 1:
        settling = math.inf
    else:
        settling = float(t[outside[-1] + 1]) if outside.size else 0.0
    tail = t >= 0.75 * t[-1]
    u_tail = U2[tail] - np.mean(U2[tail])
    crossings = int(np.sum(np.diff(np.signbit(u_tail)) != 0))
    span = float(t[tail][-1] - t[tail][0]) or math.nan
    return StepResponse(amplitude=float(amplitude), t=t, theta=theta, U2=U2, overshoot=overshoot,
                        settling_time=settling, residual=float(np.max(np.abs(theta[tail]))),
                        chatter_frequency=0.5 * crossings / span, u2_rms=float(np.sqrt(np.mean(u_tail**2))))


@dataclass(frozen=True)
class FlownCheck:
    """The attitude requirements checked on the controller that flies.

    Attributes
    ----------
    shaping : Shaping
        The shaping that was flown.
    spec : LoopSpec
    steps : tuple of StepResponse
        Time-domain checks in the simulator.
    describing : ShapingReport
        ``N(A) L`` over the PD-output amplitudes that occur.
    amplitude_range : tuple of float
        ``(A_lo, A_hi)`` [N]: the noise floor and the largest PD output.
    """

    shaping: Shaping
    spec: LoopSpec
    steps: tuple[StepResponse, ...]
    describing: ShapingReport
    amplitude_range: tuple[float, float]
    notes: tuple[str, ...] = field(default_factory=tuple)

    def violations(self) -> list[str]:
        """Human-readable list of the requirements the flown loop misses."""
        s, out = self.spec, []
        for st in self.steps:
            a = math.degrees(st.amplitude)
            if not st.settling_time <= s.settling_time_max:
                out.append(f"{a:g} deg step (simulator): settling {st.settling_time:.3g} s > {s.settling_time_max:g} s")
            if st.overshoot > s.overshoot_max:
                out.append(f"{a:g} deg step (simulator): overshoot {100 * st.overshoot:.3g} % > "
                           f"{100 * s.overshoot_max:.3g} %")
        for r in self.describing.rows:
            where = f"describing function at a {r.pd_amplitude:.3g} N PD output"
            if not r.phase_margin >= s.phase_margin:
                out.append(f"{where}: phase margin {math.degrees(r.phase_margin):.3g} deg < "
                           f"{math.degrees(s.phase_margin):.3g} deg")
            if not r.gain_margin >= s.gain_margin:
                out.append(f"{where}: gain margin {20 * math.log10(max(r.gain_margin, 1e-300)):.3g} dB < "
                           f"{20 * math.log10(s.gain_margin):.3g} dB")
            if not s.crossover_min <= r.crossover <= s.crossover_max:
                out.append(f"{where}: crossover {r.crossover:.3g} rad/s outside [{s.crossover_min:g}, "
                           f"{s.crossover_max:g}]")
        return out

    @property
    def ok(self) -> bool:
        """Every requirement holds on the flown loop."""
        return not self.violations()

    def to_dict(self) -> dict:
        """JSON-ready dictionary (edge units)."""
        return {"shaping_flown": self.shaping.value, "ok": self.ok, "violations": self.violations(),
                "steps": [st.to_dict() for st in self.steps],
                "describing_function": self.describing.to_dict(),
                "pd_amplitude_range_n": list(self.amplitude_range), "notes": list(self.notes)}


def noise_floor(gains: PDGains, spec: ControlSpec) -> float:
    """Sinusoid-equivalent amplitude of the PD output the sensor noise alone makes [N]."""
    s = spec.sensors
    return math.sqrt(2.0) * math.hypot(gains.kp * s.orientation_noise, gains.kd * s.gyro_noise)


def check_flown(robot: Robot, attitude: LoopDesign, gains: CascadeGains, spec: ControlSpec, *,
                pd_max: float | None = None, amplitudes=STEP_AMPLITUDES, rows: int = 9) -> FlownCheck:
    """Time-domain steps in the simulator and describing-function margins of the flown shaping.

    Parameters
    ----------
    robot : Robot
    attitude : LoopDesign
        The tuned attitude loop (its linear model carries the margins).
    gains : CascadeGains
        The gains flown.
    spec : ControlSpec
        Its shaping is the one flown.
    pd_max : float, optional
        Largest PD output that occurred (e.g. the Monte Carlo's) [N]; default
        the largest of the steps' initial PD outputs.
    amplitudes : sequence of float
        Step amplitudes [rad].
    rows : int
        Amplitudes of the describing-function family [-].
    """
    steps = tuple(simulated_step(robot, gains, spec, amplitude=a) for a in amplitudes)
    a_step = max(gains.attitude.kp * abs(a) for a in amplitudes)
    a_hi = max(a_step, pd_max or 0.0)
    a_lo = noise_floor(gains.attitude, spec)
    notes = []
    if not a_lo > 0:
        a_lo = 1e-3 * a_hi
        notes.append("no sensor noise: the amplitude range starts at 1e-3 of the largest PD output")
    S, R = spec.shaping.levels(robot.thrust_max_per_pair)
    describing = shaping_analysis(attitude, saturation=S, output_range=R, kind=spec.shaping.kind,
                                  pd_amplitudes=np.geomspace(a_lo, a_hi, rows))
    return FlownCheck(shaping=spec.shaping.kind, spec=spec.attitude, steps=steps, describing=describing,
                      amplitude_range=(float(a_lo), float(a_hi)), notes=tuple(notes))


@dataclass(frozen=True)
class SqrtFeasibility:
    """Whether any PD gains with the signed square root can meet the attitude requirements.

    Attributes
    ----------
    tau_min : float
        Smallest ``kd / kp`` [s] for which some gain scale meets the margins
        and the crossover range (inf if none).
    settling_floor : float
        ``ln(50) tau_min`` [s]: the fastest 2 % settling of the sliding loop.
    best_ratio : float
        Largest spread of loop gain ``k_max / k_min`` [-] any ``tau`` keeps
        inside the margins, and ``best_tau`` [s] where.
    required_ratio : float
        ``sqrt(A_hi / A_lo)`` [-]: the spread of the square root's gain over
        the PD-output amplitudes that occur (nan if not given).
    settling_max : float
        The requirement [s].
    """

    tau_min: float
    settling_floor: float
    best_ratio: float
    best_tau: float
    required_ratio: float
    settling_max: float

    @property
    def feasible(self) -> bool:
        """``False`` when the settling floor or the gain spread rules every PD gain out."""
        spread_ok = not (self.required_ratio > self.best_ratio)  # nan (not given) passes
        return self.settling_floor <= self.settling_max and spread_ok

    def to_dict(self) -> dict:
        """JSON-ready dictionary."""
        return {"feasible": self.feasible, "tau_min_s": self.tau_min, "settling_floor_s": self.settling_floor,
                "settling_max_s": self.settling_max, "best_gain_ratio": self.best_ratio, "best_tau_s": self.best_tau,
                "required_gain_ratio": self.required_ratio}


def _admissible_ratio(P: np.ndarray, w: np.ndarray, tau: float, spec: LoopSpec) -> float:
    """Largest ``k_max / k_min`` of a contiguous set of gain scales ``k`` with ``k (1 + tau s) P`` inside the margins."""
    L0 = (np.array([[1.0, tau]]) @ P).ravel()
    mag = np.abs(L0)
    gm0, _, _ = _margins_from_response(L0, w)
    # every grid frequency is the crossover of one scale k = 1 / |L0|; its phase margin is the phase there
    phase = np.unwrap(np.angle(L0))
    phase -= 2 * math.pi * round((phase[0] + math.pi) / (2 * math.pi))  # a double integrator at low frequency
    pm = np.array([math.remainder(p + math.pi, 2 * math.pi) for p in phase])
    k = 1.0 / mag
    ok = (pm >= spec.phase_margin) & (gm0 / k >= spec.gain_margin) & (w >= spec.crossover_min) & \
         (w <= spec.crossover_max) & (np.diff(np.r_[mag[0] * 2, mag]) < 0)  # |L0| falling: one crossover per k
    if not ok.any():
        return 0.0
    idx = np.nonzero(ok)[0]
    runs = np.split(idx, np.nonzero(np.diff(idx) > 1)[0] + 1)
    return float(max(k[r].max() / k[r].min() for r in runs))


def sqrt_feasibility(robot: Robot, spec: ControlSpec, *, amplitude_ratio: float | None = None,
                     options: LoopOptions | None = None) -> SqrtFeasibility:
    """Can any PD gains and any ``(S, R)`` make the signed square root meet ``spec.attitude``?

    Parameters
    ----------
    robot : Robot
    spec : ControlSpec
    amplitude_ratio : float, optional
        ``A_hi / A_lo`` of the PD-output amplitudes that occur [-].
    options : LoopOptions, optional
    """
    fast = _FastLoop(_plant3_attitude(robot, spec, options or LoopOptions()), spec.attitude)
    taus = np.geomspace(1e-3, 3.0, 240)
    ratios = np.array([_admissible_ratio(fast.P, fast.w, tau, spec.attitude) for tau in taus])
    feasible = ratios > 0.0
    tau_min = float(taus[np.argmax(feasible)]) if feasible.any() else math.inf
    j = int(np.argmax(ratios))
    return SqrtFeasibility(tau_min=tau_min, settling_floor=math.log(50.0) * tau_min, best_ratio=float(ratios[j]),
                           best_tau=float(taus[j]),
                           required_ratio=math.sqrt(amplitude_ratio) if amplitude_ratio else math.nan,
                           settling_max=spec.attitude.settling_time_max)
