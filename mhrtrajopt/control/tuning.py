"""PD tuning by optimisation over the gains, checked with python-control.

Each loop (attitude, then the horizontal cascade around the closed attitude
loop) is tuned by :func:`scipy.optimize.minimize` (Nelder-Mead, in the
logarithm of the gains, from the best point of a coarse grid) to the design
that meets every requirement of its :class:`~mhrtrajopt.control.spec.LoopSpec`
with the largest relative slack: the max-min design, which sits inside the
specification rather than on its edge. Requirements: phase margin, gain
margin, gain-crossover frequency range, step overshoot and 2 % settling time
(step from the reference with the derivative acting on the measurement, as in
the controller), and closed-loop stability.

Inside the optimiser the margins and the step response come from fast NumPy
evaluations of the same linear models; every returned design is then checked
with python-control itself (``stability_margins``/``margin`` on the frequency
response, ``step_response`` + ``step_info``, closed-loop ``poles``), and those
checked numbers are what :class:`LoopMetrics` reports.

A specification that cannot be met raises :class:`SpecificationError` saying
why: a crossover above the sensor's Nyquist rate, a phase margin the motor
lag and delays leave no room for, a position loop not slower than the attitude
loop, or the best gains found still missing some requirement (named, with
the numbers).
"""

from __future__ import annotations

import functools
import math
import warnings
from dataclasses import dataclass, field, replace as _dc_replace
from typing import Sequence

import control
import numpy as np
from scipy.optimize import minimize

from mhrtrajopt.control.loop import (
    LoopModel,
    LoopOptions,
    PDGains,
    attitude_loop,
    attitude_plant,
    position_loop,
    position_plant,
)
from mhrtrajopt.control.spec import ControlSpec, LoopSpec, SensorSpec, SpecificationError
from mhrtrajopt.model.parameters import Robot

__all__ = [
    "continuous_loops",
    "LoopMetrics",
    "LoopDesign",
    "CascadeDesign",
    "SpecificationError",
    "evaluate_loop",
    "loop_margins",
    "check_feasibility",
    "tune_attitude",
    "tune_position",
    "tune_cascade",
    "REQUIREMENTS",
]

#: Names of the requirements of a loop, as used in slacks and error messages.
REQUIREMENTS = ("stability", "phase_margin", "gain_margin", "crossover", "overshoot", "settling_time")
_N_FREQ = 2500


@dataclass(frozen=True)
class LoopMetrics:
    """What python-control says of one closed loop.

    Attributes
    ----------
    phase_margin : float
        [rad] (``-inf`` if the loop never crosses unit gain).
    gain_margin : float
        [-] ratio (``inf`` without a phase crossover).
    crossover : float
        Gain-crossover frequency [rad/s].
    phase_crossover : float
        Frequency of the gain margin [rad/s] (nan if none).
    overshoot : float
        Step overshoot [-].
    settling_time : float
        2 % settling time [s] (inf if it does not settle within the horizon).
    rise_time : float
        10-90 % rise time [s].
    poles : ndarray
        Closed-loop poles (z-plane for a discrete loop).
    dt : float or None
        Sample period of the loop [s].
    """

    phase_margin: float
    gain_margin: float
    crossover: float
    phase_crossover: float
    overshoot: float
    settling_time: float
    rise_time: float
    poles: np.ndarray
    dt: float | None

    @property
    def stable(self) -> bool:
        """Closed-loop stability."""
        if self.dt:
            return bool(np.all(np.abs(self.poles) < 1.0))
        return bool(np.all(self.poles.real < 0.0))

    @property
    def pole_radius(self) -> float:
        """Largest closed-loop pole radius (discrete) or largest real part (continuous)."""
        return float(np.max(np.abs(self.poles)) if self.dt else np.max(self.poles.real))

    def slacks(self, spec: LoopSpec) -> dict[str, float]:
        """Relative slack of each requirement (>= 0 when met).

        Parameters
        ----------
        spec : LoopSpec
            The loop's requirements.

        Returns
        -------
        dict of str to float
            Slack [-] by requirement (``stability``, ``phase_margin``, ...).
        """
        return _slacks(spec, self.stable, self.phase_margin, self.gain_margin, self.crossover, self.overshoot,
                       self.settling_time)

    def violations(self, spec: LoopSpec) -> list[str]:
        """Human-readable list of unmet requirements.

        Parameters
        ----------
        spec : LoopSpec
            The loop's requirements.

        Returns
        -------
        list of str
            Empty when every requirement holds.
        """
        out = []
        s = self.slacks(spec)
        if s["stability"] < 0:
            out.append(f"closed loop unstable (largest pole radius {self.pole_radius:.4g})")
        if s["phase_margin"] < 0:
            out.append(f"phase margin {math.degrees(self.phase_margin):.3g} deg < "
                       f"{math.degrees(spec.phase_margin):.3g} deg")
        if s["gain_margin"] < 0:
            out.append(f"gain margin {_db(self.gain_margin):.3g} dB < {_db(spec.gain_margin):.3g} dB")
        if s["crossover"] < 0:
            out.append(f"crossover {self.crossover:.4g} rad/s outside [{spec.crossover_min:g}, "
                       f"{spec.crossover_max:g}] rad/s")
        if s["overshoot"] < 0:
            out.append(f"overshoot {100 * self.overshoot:.3g} % > {100 * spec.overshoot_max:.3g} %")
        if s["settling_time"] < 0:
            out.append(f"settling time {self.settling_time:.3g} s > {spec.settling_time_max:.3g} s")
        return out

    def meets(self, spec: LoopSpec) -> bool:
        """True when every requirement holds.

        Parameters
        ----------
        spec : LoopSpec
            The loop's requirements.

        Returns
        -------
        bool
        """
        return not self.violations(spec)

    def to_dict(self) -> dict:
        """Edge units: degrees, dB, percent."""
        return {
            "phase_margin_deg": math.degrees(self.phase_margin), "gain_margin_db": _db(self.gain_margin),
            "crossover_rad_s": self.crossover, "phase_crossover_rad_s": self.phase_crossover,
            "overshoot_pct": 100 * self.overshoot, "settling_time_s": self.settling_time,
            "rise_time_s": self.rise_time, "stable": self.stable,
            "pole_radius_max" if self.dt else "pole_real_max": self.pole_radius,
            "pole_radii" if self.dt else "poles_real": (np.abs(self.poles) if self.dt else self.poles.real).tolist(),
            "dt_s": self.dt,
        }


def _db(ratio: float) -> float:
    return 20.0 * math.log10(ratio) if ratio > 0 and math.isfinite(ratio) else (math.inf if ratio == math.inf else
                                                                                 -math.inf)


def _slacks(spec: LoopSpec, stable, pm, gm, wc, os_, ts) -> dict[str, float]:
    half = 0.5 * math.log(spec.crossover_max / spec.crossover_min)
    wc_s = min(math.log(wc / spec.crossover_min), math.log(spec.crossover_max / wc)) / half \
        if wc > 0 and math.isfinite(wc) else -10.0
    gm_s = (math.log(gm) - math.log(spec.gain_margin)) / math.log(spec.gain_margin) if gm > 0 else -10.0
    return {
        "stability": 1.0 if stable else -10.0,
        "phase_margin": (pm - spec.phase_margin) / spec.phase_margin if math.isfinite(pm) else -10.0,
        "gain_margin": min(gm_s, 10.0),
        "crossover": wc_s,
        "overshoot": (spec.overshoot_max - os_) / max(spec.overshoot_max, 0.05) if math.isfinite(os_) else -10.0,
        "settling_time": (spec.settling_time_max - ts) / spec.settling_time_max if math.isfinite(ts) else -10.0,
    }


def _grid(w_lo: float, w_hi: float) -> np.ndarray:
    return np.geomspace(w_lo, w_hi, _N_FREQ)


def _freq_bounds(spec: LoopSpec, dt: float | None) -> tuple[float, float]:
    w_hi = (math.pi / dt) * 0.999 if dt else 1e3 * spec.crossover_max
    return spec.crossover_min / 50.0, w_hi


def _fresp(sys: control.StateSpace, w: np.ndarray) -> np.ndarray:
    """Frequency response (outputs, inputs, freqs) of a continuous or discrete system."""
    return evaluate_response(sys, np.exp(1j * w * sys.dt) if sys.dt else 1j * w)


@functools.cache
def _has_slycot() -> bool:
    """Whether Slycot is importable (python-control then evaluates state-space responses by Laub's method)."""
    import importlib.util

    return importlib.util.find_spec("slycot") is not None


def evaluate_response(sys: control.StateSpace, x: np.ndarray) -> np.ndarray:
    """``sys(x)`` of a state-space system at the complex points ``x``, as python-control evaluates it.

    python-control without Slycot solves ``(x I - A) X = B`` one point at a time in Python; this makes the
    same LAPACK solves and products on stacks of points (bit for bit the same values, tested), 10-40x
    faster on the loops here. Anything else (a transfer function, one state, Slycot installed) is
    python-control's own evaluation.

    Parameters
    ----------
    sys : control.StateSpace
        The system.
    x : ndarray, shape (K,)
        Complex frequencies ``s`` (continuous) or ``z`` (discrete).

    Returns
    -------
    ndarray, shape (outputs, inputs, K)
    """
    x = np.atleast_1d(np.asarray(x)).astype(complex, copy=False)
    if not isinstance(sys, control.StateSpace) or sys.nstates <= 1 or x.ndim != 1 or _has_slycot():
        # python-control's own closed forms and checks (and Laub's method where Slycot is installed)
        return np.asarray(sys(x, squeeze=False))
    n = sys.nstates
    A, B, C, D = (np.asarray(m) for m in (sys.A, sys.B, sys.C, sys.D))
    eye, Bc = np.eye(n), B.astype(complex)
    out = np.empty((x.size,) + D.shape, dtype=complex)
    step = max(1, 65536 // (n * n))  # points per stack (a few MB)
    for a in range(0, x.size, step):
        xs = x[a:a + step]
        try:
            X = np.linalg.solve(xs[:, None, None] * eye - A, np.broadcast_to(Bc, (xs.size,) + B.shape))
        except np.linalg.LinAlgError:  # a point on a pole: python-control's warning and values
            return np.asarray(sys(x, squeeze=False))
        out[a:a + step] = C @ X + D
    return np.moveaxis(out, 0, -1)


def loop_margins(loop: control.StateSpace, w: np.ndarray) -> tuple[float, float, float, float]:
    """python-control's margins of a SISO loop on the frequency grid ``w`` [rad/s].

    What ``control.stability_margins(control.frd(loop, w))`` returns (the gain margin closest to 1 and
    the phase margin smallest in magnitude, found on python-control's own smoothing spline of the
    response), computed as it computes them with the spline evaluated on whole arrays instead of point
    by point, and without the stability margin this package does not use (the same values, tested;
    20-40x faster).

    Parameters
    ----------
    loop : control.StateSpace
        The loop transfer (negative feedback closes it).
    w : numpy.ndarray
        Frequency grid [rad/s].

    Returns
    -------
    tuple of float
        ``(gain_margin [-], phase_margin [rad], crossover [rad/s], phase_crossover [rad/s])``; the
        phase margin is ``-inf`` when there is none.
    """
    from scipy.interpolate import splev
    from scipy.optimize import brentq

    omega = np.sort(np.asarray(w, dtype=float))  # control.frd(loop, w), its response stacked
    if not (isinstance(loop, control.StateSpace) and loop.ninputs == 1 and loop.noutputs == 1):
        with warnings.catch_warnings():  # python-control's own path (and its error for a MIMO loop)
            warnings.simplefilter("ignore")
            gm, pm, _, wpc, wgc, _ = control.stability_margins(control.frd(loop, w))
        pm = math.radians(pm) if math.isfinite(pm) else -math.inf
        return float(gm), float(pm), float(wgc), float(wpc)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        frd = control.FrequencyResponseData(_fresp(loop, omega), omega, dt=loop.dt, smooth=True)
        tck = frd._ifunc[0, 0]  # python-control's spline of the response (stability_margins makes the same)

        def response(x):
            if np.size(x) == 0:  # (FITPACK refuses no points; python-control's loop makes none)
                return np.zeros(np.shape(x), dtype=complex)
            re, im = splev(x, tck, der=0)
            return re + 1.0j * im

        def mod(x):  # |L(jw)| - 1
            return np.abs(response(x)) - 1

        def arg(x):  # the angle from -180 degrees
            return np.angle(-response(x))

        om = frd.omega
        idx = np.where(np.diff(np.sign(arg(om))))[0]
        idx = idx[np.real(response(om[idx])) <= 0]
        w_180 = np.array([brentq(arg, om[i], om[i + 1]) for i in idx])
        w180_resp = response(w_180)
        idx = np.where(np.diff(np.sign(mod(om))))[0]
        wc = np.array([brentq(mod, om[i], om[i + 1]) for i in idx])
        wc_resp = response(wc)
        with np.errstate(all="ignore"):
            GM = 1.0 / np.abs(w180_resp)
        PM = np.remainder(np.angle(wc_resp, deg=True), 360.0) - 180.0
        if GM.shape[0] and not np.isinf(GM).all():
            with np.errstate(all="ignore"):
                gmidx = np.where(np.abs(np.log(GM)) == np.min(np.abs(np.log(GM))))
        else:
            gmidx = -1
        if PM.shape[0]:
            pmidx = np.where(np.abs(PM) == np.amin(np.abs(PM)))[0]
        gm = (not gmidx != -1 and float("inf")) or GM[gmidx][0]
        pm = (not PM.shape[0] and float("inf")) or PM[pmidx][0]
        wpc = (not gmidx != -1 and float("nan")) or w_180[gmidx][0]
        wgc = (not wc.shape[0] and float("nan")) or wc[pmidx][0]
    pm = math.radians(pm) if math.isfinite(pm) else -math.inf
    return float(gm), float(pm), float(wgc), float(wpc)


def _step(closed: control.StateSpace, horizon: float) -> tuple[np.ndarray, np.ndarray]:
    dt = closed.dt
    T = np.arange(0.0, horizon + 0.5 * (dt or 1e-3), dt if dt else 1e-3)
    resp = control.step_response(closed, T=T)
    return np.asarray(resp.time), np.asarray(resp.outputs).ravel()


def _step_metrics(t: np.ndarray, y: np.ndarray) -> tuple[float, float, float]:
    """``(overshoot, settling_time, rise_time)`` from python-control's ``step_info`` on the data."""
    if not np.all(np.isfinite(y)) or abs(y[-1]) < 1e-9:
        return math.inf, math.inf, math.inf
    final = 1.0  # every loop here has unit static gain from the reference (type-2 plant)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            info = control.step_info(y, T=t, yfinal=final, SettlingTimeThreshold=0.02)
        except (IndexError, ValueError):
            return math.inf, math.inf, math.inf
    ts = info["SettlingTime"]
    # a response still outside the band at the end of the horizon has not settled
    if abs(y[-1] - final) > 0.02 or not math.isfinite(ts):
        ts = math.inf
    return info["Overshoot"] / 100.0, float(ts), float(info["RiseTime"])


def evaluate_loop(model: LoopModel, spec: LoopSpec) -> LoopMetrics:
    """Margins, step metrics and poles of a loop, all from python-control.

    Parameters
    ----------
    model : LoopModel
        From :func:`~mhrtrajopt.control.loop.attitude_loop` or
        :func:`~mhrtrajopt.control.loop.position_loop`.
    spec : LoopSpec
        Sets the frequency grid and the step horizon (3x the settling limit).
    """
    w = _grid(*_freq_bounds(spec, model.dt))
    gm, pm, wc, wpc = loop_margins(model.loop, w)
    t, y = _step(model.closed, 3.0 * spec.settling_time_max)
    os_, ts, tr = _step_metrics(t, y)
    return LoopMetrics(phase_margin=pm, gain_margin=gm, crossover=wc, phase_crossover=wpc, overshoot=os_,
                       settling_time=ts, rise_time=tr, poles=np.asarray(model.closed.poles()), dt=model.dt)


class _FastLoop:
    """NumPy evaluation of ``L = kp P1 + kd P2`` and of the step response for many gains."""

    def __init__(self, plant3: control.StateSpace, spec: LoopSpec, n_freq: int = _N_FREQ):
        # plant3: input the loop command; outputs (measured 1, measured 2, true controlled coordinate)
        self.spec = spec
        dt = plant3.dt or None
        self.w = np.geomspace(*_freq_bounds(spec, dt), n_freq)
        self.P = _fresp(plant3, self.w)[:2, 0, :]
        horizon = 3.0 * spec.settling_time_max
        if dt:
            Ad, Bd = plant3.A, plant3.B
            h = dt
        else:
            from scipy.linalg import expm

            h = 1e-3
            n = plant3.nstates
            M = expm(np.block([[plant3.A, plant3.B], [np.zeros((1, n + 1))]]) * h)
            Ad, Bd = M[:n, :n], M[:n, n:]
        self.stride = max(1, int(round(horizon / h / 600)))  # exact samples every stride periods
        self.h = h * self.stride
        self.steps = int(math.ceil(horizon / self.h)) + 1
        self.A, self.B, self.C = Ad, Bd, plant3.C
        self.D = plant3.D
        self.discrete = bool(dt)
        self.Ac, self.Bc = plant3.A, plant3.B

    def metrics(self, kp: float, kd: float) -> tuple[bool, float, float, float, float, float]:
        K = np.array([[kp, kd]])
        L = (K @ self.P).ravel()
        gm, pm, wc = _margins_from_response(L, self.w)
        # closed loop u = kp r - K y_meas (D of the measured outputs is zero for these plants)
        Acl = self.A - self.B @ K @ self.C[:2]
        Bcl = self.B[:, 0] * kp
        if self.discrete:
            stable = bool(np.max(np.abs(np.linalg.eigvals(Acl))) < 1.0)
        else:
            Acl_c = self.Ac - self.Bc @ K @ self.C[:2]
            stable = bool(np.max(np.linalg.eigvals(Acl_c).real) < 0.0)
        if not stable:
            return False, pm, gm, wc, math.inf, math.inf
        # strided exact propagation
        Ak = np.linalg.matrix_power(Acl, self.stride)
        Bk = sum(np.linalg.matrix_power(Acl, i) for i in range(self.stride)) @ Bcl
        x = np.zeros(self.A.shape[0])
        y = np.empty(self.steps)
        c = self.C[2]
        for i in range(self.steps):
            y[i] = c @ x
            x = Ak @ x + Bk
        t = np.arange(self.steps) * self.h
        os_, ts, _ = _step_metrics(t, y)
        return True, pm, gm, wc, os_, ts

    def objective(self, logk: np.ndarray) -> float:
        kp, kd = np.exp(logk)
        stable, pm, gm, wc, os_, ts = self.metrics(kp, kd)
        return -min(_slacks(self.spec, stable, pm, gm, wc, os_, ts).values())


def _margins_from_response(L: np.ndarray, w: np.ndarray) -> tuple[float, float, float]:
    """(gm, pm [rad], wc) from a sampled SISO response, with python-control's choice rules."""
    mag = np.abs(L)
    logm = np.log(mag)
    phase = np.unwrap(np.angle(L))
    idx = np.nonzero(np.diff(np.sign(logm)))[0]
    if idx.size:
        pms, wcs = [], []
        for i in idx:
            f = logm[i] / (logm[i] - logm[i + 1])
            ph = phase[i] + f * (phase[i + 1] - phase[i])
            pms.append(math.remainder(ph + math.pi, 2 * math.pi))
            wcs.append(w[i] * (w[i + 1] / w[i]) ** f)
        j = int(np.argmin(np.abs(pms)))
        pm, wc = pms[j], wcs[j]
    else:
        pm, wc = -math.inf, math.nan
    # phase crossings of -180 deg (mod 360)
    shifted = (phase + math.pi) / (2 * math.pi)
    k = np.floor(shifted)
    cross = np.nonzero(np.diff(k))[0]
    gms = []
    for i in cross:
        target = 2 * math.pi * max(k[i], k[i + 1]) - math.pi
        f = (target - phase[i]) / (phase[i + 1] - phase[i])
        gms.append(1.0 / math.exp(logm[i] + f * (logm[i + 1] - logm[i])))
    if gms:
        gms = np.array(gms)
        gm = float(gms[np.argmin(np.abs(np.log(gms)))])
    else:
        gm = math.inf
    return gm, pm, wc


@dataclass(frozen=True)
class LoopDesign:
    """A tuned loop: gains, the linear model and python-control's check.

    Attributes
    ----------
    name : str
        ``attitude`` or ``position``.
    gains : PDGains
    spec : LoopSpec
    model : LoopModel
    metrics : LoopMetrics
        python-control's margins, step metrics and poles of ``model``.
    slack : float
        Smallest relative slack of the requirements [-] (>= 0: spec met).
    evaluations : int
        Objective evaluations the optimiser used.
    """

    name: str
    gains: PDGains
    spec: LoopSpec
    model: LoopModel
    metrics: LoopMetrics
    slack: float
    evaluations: int

    def to_dict(self) -> dict:

        """JSON-ready dictionary (degrees, dB and percent at this edge, SI otherwise)."""
        return {"gains": {"kp": self.gains.kp, "kd": self.gains.kd}, "metrics": self.metrics.to_dict(),
                "slack": self.slack, "meets_spec": self.metrics.meets(self.spec), "evaluations": self.evaluations}


@dataclass(frozen=True)
class CascadeDesign:
    """Both loops of the cascade, tuned for one robot and specification.

    Attributes
    ----------
    attitude, position : LoopDesign
    U1 : float
        Collective thrust the position loop was designed at [N].
    options : LoopOptions
    notes : list of str
        Feasibility notes (phase budgets).
    """

    attitude: LoopDesign
    position: LoopDesign
    U1: float
    options: LoopOptions
    notes: tuple[str, ...] = field(default_factory=tuple)


def _plant3_attitude(robot: Robot, spec: ControlSpec, options: LoopOptions) -> control.StateSpace:
    from mhrtrajopt.control.loop import _attitude_blocks  # noqa: PLC0415 (same package)

    blocks, _ = _attitude_blocks(robot, spec.sensors, options)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return control.ss(control.interconnect(blocks, inplist=["v"], outlist=["theta_m", "omega_m", "theta"]))


def _plant3_position(robot, spec, attitude, U1, options) -> control.StateSpace:
    from mhrtrajopt.control.loop import _position_blocks  # noqa: PLC0415

    blocks, _ = _position_blocks(robot, spec.sensors, attitude, U1, spec.design_vy, options)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return control.ss(control.interconnect(blocks, inplist=["u_x"], outlist=["x_m", "vx_m", "x"]))


def _phase_budget(plant: control.StateSpace, w: float) -> float:
    """Largest phase margin a PD can give at crossover ``w`` [rad]: 90 deg lead on top of the plant phase."""
    resp = _fresp(plant, np.geomspace(w / 1e3, w, 400))[0, 0]
    phase = np.unwrap(np.angle(resp))
    # the plant is a double integrator at low frequency: anchor its phase at -180 deg there
    phase = phase - 2 * math.pi * round((phase[0] + math.pi) / (2 * math.pi))
    return float(math.pi + math.pi / 2 + phase[-1])


def check_feasibility(robot: Robot, spec: ControlSpec, *, U1: float, options: LoopOptions | None = None,
                      attitude_crossover: float | None = None) -> list[str]:
    """Reasons a specification cannot be met before any tuning (raises) and notes (returned).

    Parameters
    ----------
    robot : Robot
        The robot (its motor lag sets the attitude phase budget).
    spec : ControlSpec
        The specification.
    U1 : float
        Collective thrust the horizontal cascade tilts against (rebound feed-forward) [N].
    options : LoopOptions, optional
        Which effects of the real loop the linear models include (default ``LoopOptions()``).
    attitude_crossover : float, optional
        Not used by the checks (accepted for the callers' convenience) [rad/s].

    Returns
    -------
    list of str
        Notes (the attitude phase budget at the lowest allowed crossover).

    Raises
    ------
    SpecificationError
        A crossover above the sensor's Nyquist rate, a phase margin larger
        than the PD can give at the lowest allowed crossover with this motor
        lag and these delays, a position loop not slower than the attitude
        loop, or no collective thrust for the horizontal cascade.
    """
    options = options or LoopOptions()
    s = spec.sensors
    reasons, notes = [], []
    nyq_att = math.pi * s.orientation_rate
    nyq_pos = math.pi * s.mocap_rate
    nyq_ctrl = math.pi * s.control_rate
    if spec.attitude.crossover_min >= min(nyq_att, nyq_ctrl):
        reasons.append(f"attitude crossover_min = {spec.attitude.crossover_min:g} rad/s is at or above the Nyquist "
                       f"rate {nyq_att:.4g} rad/s of the {s.orientation_rate:g} Hz orientation sensor")
    if spec.position.crossover_min >= nyq_pos:
        reasons.append(f"position crossover_min = {spec.position.crossover_min:g} rad/s is at or above the Nyquist "
                       f"rate {nyq_pos:.4g} rad/s of the {s.mocap_rate:g} Hz motion capture")
    if spec.position.crossover_min >= spec.attitude.crossover_max:
        reasons.append(f"position crossover_min = {spec.position.crossover_min:g} rad/s is not below the attitude "
                       f"crossover_max = {spec.attitude.crossover_max:g} rad/s: the outer loop of a cascade must be "
                       "slower than the inner loop")
    if not U1 > 0.0:
        reasons.append(f"the position loop needs collective thrust to tilt against, got U1 = {U1!r} N")
    if not reasons:
        plant = attitude_plant(robot, s, options)[0, 0]
        budget = _phase_budget(plant, spec.attitude.crossover_min)
        notes.append(f"attitude: a PD leaves at most {math.degrees(budget):.1f} deg of phase margin at "
                     f"{spec.attitude.crossover_min:g} rad/s (motor lag and delays)")
        if spec.attitude.phase_margin >= budget:
            reasons.append(
                f"attitude phase_margin = {math.degrees(spec.attitude.phase_margin):.3g} deg cannot be reached: at "
                f"the lowest allowed crossover {spec.attitude.crossover_min:g} rad/s the motor lag "
                f"(tau = {robot.tau_motor:g} s) and the sampling/sensor delays leave a PD at most "
                f"{math.degrees(budget):.3g} deg")
    if reasons:
        raise SpecificationError("the control specification cannot be met: " + "; ".join(reasons))
    return notes


class _WorstLoop:
    """The max-min objective over several plants: the smallest slack of the worst plant."""

    def __init__(self, loops: list[_FastLoop]):
        self.loops = loops

    def objective(self, logk: np.ndarray) -> float:
        return max(f.objective(logk) for f in self.loops)


def _tune(fast: "_FastLoop | _WorstLoop", scale: tuple[float, float], starts: int = 3) -> tuple[PDGains, float, int]:
    """Coarse log grid around ``scale``, then Nelder-Mead from the ``starts`` best grid points.

    The objective (smallest slack) is not smooth (the settling time jumps as
    the response enters the band), so several starts guard against a local optimum.
    """
    kp0, kd0 = scale
    points = [np.log([kp, kd]) for kp in kp0 * np.geomspace(0.05, 20.0, 11) for kd in kd0 * np.geomspace(0.05, 20.0, 11)]
    values = [fast.objective(x) for x in points]
    n = len(points)
    order = np.argsort(values)
    best_x, best_f = points[order[0]], values[order[0]]
    for i in order[:starts]:
        res = minimize(fast.objective, points[i], method="Nelder-Mead",
                       options={"xatol": 1e-3, "fatol": 1e-4, "maxiter": 150,
                                "initial_simplex": points[i] + np.array([[0.0, 0.0], [0.3, 0.0], [0.0, 0.3]])})
        n += int(res.nfev)
        if res.fun < best_f:
            best_x, best_f = res.x, float(res.fun)
    kp, kd = np.exp(best_x)
    return PDGains(float(kp), float(kd)), -best_f, n


def _finish(name: str, gains: PDGains, spec: LoopSpec, model: LoopModel, slack: float, n: int,
            where: str = "") -> LoopDesign:
    metrics = evaluate_loop(model, spec)
    if slack < 0 or not metrics.meets(spec):
        missing = metrics.violations(spec) or [f"smallest relative slack {slack:.3g} < 0 on the worst plant"]
        raise SpecificationError(
            f"the {name} specification cannot be met{where}: the best gains found (kp = {gains.kp:.4g}, "
            f"kd = {gains.kd:.4g}) still miss: " + "; ".join(missing))
    return LoopDesign(name=name, gains=gains, spec=spec, model=model, metrics=metrics, slack=slack, evaluations=n)


def tune_attitude(robot: Robot, spec: ControlSpec, options: LoopOptions | None = None, *,
                  cases: Sequence[tuple[Robot, SensorSpec]] = ()) -> LoopDesign:
    """Tune the pitch PD (``v = -U2 = kp (theta_d - theta) - kd omega``) to ``spec.attitude``.

    Parameters
    ----------
    robot : Robot
    spec : ControlSpec
    options : LoopOptions
    cases : sequence of (Robot, SensorSpec)
        Further plants the gains must also meet the requirements on (the
        max-min over the nominal and these); empty: the nominal alone.

    Raises
    ------
    SpecificationError
        If the attitude specification cannot be met (see :func:`check_feasibility`).
    """
    options = options or LoopOptions()
    fast = _FastLoop(_plant3_attitude(robot, spec, options), spec.attitude)
    if cases:
        fast = _WorstLoop([fast] + [_FastLoop(_plant3_attitude(r, spec.replace(sensors=s), options), spec.attitude)
                                    for r, s in cases])
    b = robot.d_motor / robot.I_0  # pitch acceleration per newton of differential thrust (scale only)
    wc = math.sqrt(spec.attitude.crossover_min * spec.attitude.crossover_max)
    gains, slack, n = _tune(fast, (wc**2 / b, 2.0 * wc / b))
    model = attitude_loop(robot, spec.sensors, gains, options)
    return _finish("attitude", gains, spec.attitude, model, slack, n,
                   " across the robustness set (set robustness.design_for_set = false to tune the nominal plant)"
                   if cases else "")


def tune_position(robot: Robot, spec: ControlSpec, attitude: PDGains, U1: float,
                  options: LoopOptions | None = None, *,
                  cases: Sequence[tuple[Robot, SensorSpec]] = ()) -> LoopDesign:
    """Tune the horizontal PD (``u_x = kp (x_ref - x) - kd vx``, tilt ``theta_d = -u_x``) around the attitude loop.

    Parameters
    ----------
    robot : Robot
    spec : ControlSpec
    attitude : PDGains
        The (tuned) attitude gains.
    U1 : float
        Collective thrust of the rebound feed-forward [N].
    options : LoopOptions
    cases : sequence of (Robot, SensorSpec)
        Further plants for a max-min design (see :func:`tune_attitude`).
    """
    options = options or LoopOptions()
    fast = _FastLoop(_plant3_position(robot, spec, attitude, U1, options), spec.position)
    if cases:
        fast = _WorstLoop([fast] + [_FastLoop(_plant3_position(r, spec.replace(sensors=s), attitude, U1, options),
                                              spec.position) for r, s in cases])
    a = U1 / robot.m_total  # horizontal acceleration per radian of tilt (scale only)
    wc = math.sqrt(spec.position.crossover_min * spec.position.crossover_max)
    gains, slack, n = _tune(fast, (wc**2 / a, 2.0 * wc / a))
    model = position_loop(robot, spec.sensors, attitude, gains, U1, vy=spec.design_vy, options=options)
    return _finish("position", gains, spec.position, model, slack, n,
                   " across the robustness set (set robustness.design_for_set = false to tune the nominal plant)"
                   if cases else "")


def tune_cascade(robot: Robot, spec: ControlSpec, U1: float, options: LoopOptions | None = None, *,
                 cases: Sequence[tuple[Robot, SensorSpec]] = ()) -> CascadeDesign:
    """Check feasibility, then tune the attitude loop and the horizontal cascade around it.

    Parameters
    ----------
    robot : Robot
    spec : ControlSpec
    U1 : float
        Rebound feed-forward collective thrust [N] (the position loop's operating point).
    options : LoopOptions
    cases : sequence of (Robot, SensorSpec)
        Further plants both loops must meet the requirements on (max-min);
        empty: the nominal plant alone.

    Raises
    ------
    SpecificationError
        With the reasons when the specification cannot be met.
    """
    options = options or LoopOptions()
    notes = check_feasibility(robot, spec, U1=U1, options=options)
    att = tune_attitude(robot, spec, options, cases=cases)
    pos_plant = position_plant(robot, spec.sensors, att.gains, U1, vy=spec.design_vy, options=options)[0, 0]
    budget = _phase_budget(pos_plant, spec.position.crossover_min)
    notes.append(f"position: a PD leaves at most {math.degrees(budget):.1f} deg of phase margin at "
                 f"{spec.position.crossover_min:g} rad/s (attitude loop, motion-capture delays)")
    if spec.position.phase_margin >= budget:
        raise SpecificationError(
            f"the control specification cannot be met: position phase_margin = "
            f"{math.degrees(spec.position.phase_margin):.3g} deg is more than a PD can give at the lowest allowed "
            f"crossover {spec.position.crossover_min:g} rad/s ({math.degrees(budget):.3g} deg after the attitude "
            "loop and the motion-capture delays)")
    pos = tune_position(robot, spec, att.gains, U1, options, cases=cases)
    return CascadeDesign(attitude=att, position=pos, U1=float(U1), options=options, notes=tuple(notes))


def continuous_loops(robot: Robot, spec: ControlSpec, design: CascadeDesign) -> dict:
    """The tuned loops on continuous-time (Pade) models with the design's other options.

    Parameters
    ----------
    robot : Robot
        The robot.
    spec : ControlSpec
        The specification (sensors, design vertical speed).
    design : CascadeDesign
        The tuned cascade.

    Returns
    -------
    dict of str to LoopModel
        ``"attitude"`` and ``"position"`` loops.
    """
    cont = _dc_replace(design.options, discrete=False)
    return {"attitude": attitude_loop(robot, spec.sensors, design.attitude.gains, cont),
            "position": position_loop(robot, spec.sensors, design.attitude.gains, design.position.gains, design.U1,
                                      vy=spec.design_vy, options=cont)}
