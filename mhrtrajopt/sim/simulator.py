"""Hop-by-hop hybrid simulation with event detection, apex to apex.

Each hop runs drop -> touchdown map -> stance -> liftoff map -> rebound,
integrating the model's CasADi dynamics with SciPy's adaptive Runge-Kutta
integrator and its event location for the guards:

* drop ends at touchdown: foot height ``0``, descending;
* stance ends at liftoff: ``r = 0`` with ``r' < 0``;
* rebound ends at apex: ``y' = 0``.

Anything that leaves the model's assumptions is detected and reported as a
:class:`Violation`: the foot unloading before liftoff (``F_y < 0``), slip
(friction cone broken in stance or by the touchdown impulse), the stroke limit,
the foot hitting the ground during the rebound, the robot tipping past
horizontal, and phases that never end. With
``SimulationOptions.stop_on_violation`` (the default) the first violation ends
the simulation; otherwise slip and stroke violations are recorded and the
hop goes on (the foot stays pinned), while the others still end it.

The friction cone is checked with a tolerance scaled to the forces involved,
so that a numerically zero tangential force never counts as slip (at
``mu_friction = 0`` a vertical hop is exact): stance slips when
``|F_x| > mu F_y + FRICTION_RTOL max(|F|, m_T g)``, the touchdown impulse when
``|P_x| > mu P_y + FRICTION_RTOL max(|P|, m_T |v-|)`` (``v-`` the CM velocity
before touchdown), with ``FRICTION_RTOL = 1e-9``.

A phase counts as never ending after a time limit derived from the robot and
the phase-start state (see :mod:`mhrtrajopt.sim.limits`); a motor lag far
below the hop's time scales is simulated as ideal motors (same module), with
a :class:`SimulationWarning` and a note in the result. A policy that returns
a non-finite command raises :class:`PolicyError` at once, naming the phase and
the time. ``simulate`` interrupted by Ctrl-C raises
:class:`SimulationInterrupted`, which carries the hops completed so far.

Energy terms (thrust work, drag, band damping, impulse, rotor electrical
energy) are integrated as quadrature states together with the mechanics, so
the per-hop ledger closes to the integrator's tolerance.
"""

from __future__ import annotations

import dataclasses
import enum
import functools
import math
import warnings
from dataclasses import dataclass
from typing import Callable, Literal

import casadi as ca
import numpy as np

from mhrtrajopt.errors import MhrError
from mhrtrajopt.model.fast import FastFunction
from mhrtrajopt.model.hopper import HopperModel, hopper_model
from mhrtrajopt.model.parameters import Robot
from mhrtrajopt.sim import limits
from mhrtrajopt.sim.phase_integration import _Event, _integrate_phase, _PhaseRun, _sample
from mhrtrajopt.sim.policy import HybridState, Phase, ThrustPolicy, describe_policy
from mhrtrajopt.sim.results import HopResult, Ledger, PhaseTrajectory, SimulationResult, ViolationRecord

__all__ = ["Violation", "SimulationOptions", "simulate", "simulate_hop", "ApexState", "initial_apex", "PolicyError",
           "SimulationInterrupted", "SimulationWarning", "FRICTION_RTOL"]

# quadrature slots: thrust work, drag loss, damping loss, collective impulse, rotor electrical energy
_N_QUAD = 5

#: Relative tolerance of the friction-cone checks [-] (see the module docstring).
FRICTION_RTOL = 1e-9


class PolicyError(MhrError):
    """A thrust policy returned a command the simulator cannot use (a policy bug, not bad input).

    Raised at once, naming the phase, the time and the command; the command
    line reports it with exit status 1.
    """


class SimulationWarning(UserWarning):
    """The simulator changed how it models something (for example ideal motors for a tiny motor lag)."""


class SimulationInterrupted(KeyboardInterrupt):
    """Ctrl-C during :func:`simulate`; ``result`` holds the hops completed before it (``interrupted=True``).

    A ``KeyboardInterrupt``, so code that does not look for it still stops.
    """

    def __init__(self, result: SimulationResult) -> None:
        super().__init__(f"simulation interrupted after {len(result.hops)} completed hops")
        self.result = result


class Violation(str, enum.Enum):
    """Ways a hop can leave the model's assumptions (all are reported)."""

    EARLY_FOOT_LIFTOFF = "early_foot_liftoff"
    SLIP = "slip"
    TOUCHDOWN_SLIP = "touchdown_slip"
    STROKE_LIMIT = "stroke_limit"
    GROUND_CONTACT_IN_FLIGHT = "ground_contact_in_flight"
    TIPPED_OVER = "tipped_over"
    NO_TOUCHDOWN = "no_touchdown"
    NO_LIFTOFF = "no_liftoff"
    NO_REBOUND = "no_rebound"


#: violations after which the model cannot go on (always end the simulation)
_ALWAYS_TERMINAL = {
    Violation.EARLY_FOOT_LIFTOFF,
    Violation.GROUND_CONTACT_IN_FLIGHT,
    Violation.TIPPED_OVER,
    Violation.NO_TOUCHDOWN,
    Violation.NO_LIFTOFF,
    Violation.NO_REBOUND,
}

IntegratorMethod = Literal["DOP853", "RK45", "Radau", "LSODA", "BDF"]
_METHODS = ("DOP853", "RK45", "Radau", "LSODA", "BDF")


@dataclass(frozen=True)
class SimulationOptions:
    """Integrator and reporting options.

    Parameters
    ----------
    rtol, atol : float
        Integrator tolerances [-], [state units].
    method : {"DOP853", "RK45", "Radau", "LSODA", "BDF"}
        SciPy integrator.
    output_dt : float
        Spacing of the stored time series [s]; every phase stores at least
        ``min_samples`` points.
    min_samples : int
        Fewest stored samples per phase.
    max_samples : int
        Most stored samples per phase: a phase longer than
        ``max_samples * output_dt`` (100 s by default) is stored at a coarser
        uniform spacing, so a long drop cannot fill the memory.
    max_phase_time : float or None
        A fixed time limit for every phase [s]: a phase that lasts longer is
        reported as never ending. ``inf`` or ``None`` (the default, stored as
        ``inf``) derives each phase's limit from the robot and the state at the
        phase start (:mod:`mhrtrajopt.sim.limits`: four times the estimated
        fall, rebound or stance time, at least 10 s).
    stop_on_violation : bool
        End the simulation at the first violation (default) or record slip and
        stroke violations and go on.
    store_time_series : bool
        Keep the per-phase time series (turn off in large sweeps).
    series_hops : int or None
        Keep the time series of the first ``series_hops`` hops only (None: of
        every hop); later hops keep each phase's end points (the path checks
        still use every sample). Bounds the memory of long runs: a dense hop
        holds about 0.1 MB per second simulated at ``output_dt = 1 ms``.
    """

    rtol: float = 1e-10
    atol: float = 1e-10
    method: IntegratorMethod = "DOP853"
    output_dt: float = 1e-3
    min_samples: int = 101
    max_samples: int = 100_001
    max_phase_time: float | None = math.inf
    stop_on_violation: bool = True
    store_time_series: bool = True
    series_hops: int | None = None

    def __post_init__(self) -> None:
        if self.method not in _METHODS:
            raise ValueError(f"SimulationOptions.method = {self.method!r}; valid: {', '.join(_METHODS)}")
        if self.max_phase_time is None:
            object.__setattr__(self, "max_phase_time", math.inf)
        for name in ("rtol", "atol", "output_dt", "max_phase_time"):
            if not getattr(self, name) > 0:
                raise ValueError(f"SimulationOptions.{name} = {getattr(self, name)!r} must be > 0")
        if self.min_samples < 2:
            raise ValueError(f"SimulationOptions.min_samples = {self.min_samples!r} must be >= 2")
        if self.max_samples < self.min_samples:
            raise ValueError(f"SimulationOptions.max_samples = {self.max_samples!r} must be >= min_samples = "
                             f"{self.min_samples!r}")
        if self.series_hops is not None and (isinstance(self.series_hops, bool) or not isinstance(
                self.series_hops, (int, np.integer)) or self.series_hops < 0):
            raise ValueError(f"SimulationOptions.series_hops = {self.series_hops!r} must be None or an integer >= 0")

    def phase_time_limit(self, derived: float) -> float:
        """The time limit of a phase whose derived limit is ``derived`` [s]: ``max_phase_time`` if finite."""
        return self.max_phase_time if math.isfinite(self.max_phase_time) else derived


@dataclass(frozen=True)
class ApexState:
    """Flight state at an apex (start of a hop) and the actual pair thrusts.

    ``z = [x, y, theta, vx, vy, omega]`` [m, m, rad, m/s, m/s, rad/s];
    ``thrust = (F12, F34)`` [N].
    """

    z: tuple[float, ...]
    thrust: tuple[float, float]


# --------------------------------------------------------------------------
# Composed Functions (built from the model's Functions, once per process)
# --------------------------------------------------------------------------
@dataclass(frozen=True)
class _Kernels:
    flight: ca.Function  # (z, pair, p) -> (zdot, rates, foot_height)
    stance_state: ca.Function  # (s, foot_x, p) -> (q, qd)
    stance: ca.Function  # (s, foot_x, pair, p) -> (sdot, rates, grf)
    model: HopperModel


@dataclass(frozen=True)
class _FastKernels:
    flight: FastFunction
    stance_state: FastFunction
    stance: FastFunction


@functools.cache
def _kernels() -> _Kernels:
    m = hopper_model()
    p = ca.SX.sym("p", m.flight.size1_in(2))
    pair = ca.SX.sym("pair", 2)
    u = ca.vertcat(pair[0] + pair[1], pair[0] - pair[1])

    z = ca.SX.sym("z", 6)
    q, qd = m.flight_to_full(z, p)
    foot_pos, _ = m.foot(q, qd, p)
    rates_fl = ca.vertcat(m.thrust_power(q, qd, u, p), m.drag_power(q, qd, p), 0, u[0], m.rotor_power(pair, p))
    flight = ca.Function("sim_flight", [z, pair, p], [m.flight(z, u, p), rates_fl, foot_pos[1]])

    s = ca.SX.sym("s", 4)
    xf = ca.SX.sym("foot_x")
    qs, qds = m.stance_to_full(s, xf, p)
    sdot, grf = m.stance_reduced(s, xf, u, p)
    rates_st = ca.vertcat(
        m.thrust_power(qs, qds, u, p), m.drag_power(qs, qds, p), m.damping_power(qds, p), u[0],
        m.rotor_power(pair, p),
    )
    stance = ca.Function("sim_stance", [s, xf, pair, p], [sdot, rates_st, grf])
    return _Kernels(flight=flight, stance_state=m.stance_to_full, stance=stance, model=m)


def _np(dm: ca.DM) -> np.ndarray:
    return np.asarray(dm, dtype=float).ravel()


# --------------------------------------------------------------------------
# One hop
# --------------------------------------------------------------------------
def _pair_command(U1: float, U2: float, fmax: float) -> tuple[float, float]:
    """Pair commands ``(F12, F34)`` [N] of ``(U1, U2)``, each clipped to ``[0, fmax]`` (a hot path: no numpy)."""
    return min(max(0.5 * (U1 + U2), 0.0), fmax), min(max(0.5 * (U1 - U2), 0.0), fmax)


def _non_finite(policy: ThrustPolicy, U1: float, U2: float, phase: Phase, t: float, t_phase0: float) -> PolicyError:
    return PolicyError(
        f"thrust policy {type(policy).__name__} returned the non-finite command (U1, U2) = ({U1!r}, {U2!r}) N "
        f"in the {phase.value} phase at t = {t:.6g} s after the phase start (t = {t_phase0 + t:.6g} s since "
        "the simulation start); a policy must return finite thrusts [N]"
    )


def _checked_command(policy: ThrustPolicy, phase: Phase, t: float, state: HybridState, fmax: float,
                     t_phase0: float = 0.0) -> tuple[float, float]:
    """The clipped pair command of ``policy``; :class:`PolicyError` if it is not finite."""
    U1, U2 = policy(phase, t, state)
    if not (math.isfinite(U1) and math.isfinite(U2)):
        raise _non_finite(policy, U1, U2, phase, t, t_phase0)
    return _pair_command(U1, U2, fmax)


def _friction_margin(F, mu: float, weight: float) -> float:
    """``mu F_y - |F_x| + FRICTION_RTOL max(|F|, m_T g)`` [N]: negative when the ground force leaves the cone."""
    return mu * F[1] - abs(F[0]) + FRICTION_RTOL * max(math.hypot(F[0], F[1]), weight)


def _touchdown_slips(impulse: np.ndarray, mu: float, robot: Robot, speed: float) -> bool:
    """Whether the touchdown impulse ``P`` [N s] leaves the friction cone (tolerance: module docstring)."""
    scale = max(math.hypot(impulse[0], impulse[1]), robot.m_total * speed)
    return bool(impulse[1] <= 0 or abs(impulse[0]) > mu * impulse[1] + FRICTION_RTOL * scale)


class _Hop:
    """Everything needed to simulate hops of one robot under one policy."""

    def __init__(self, robot: Robot, policy: ThrustPolicy, opts: SimulationOptions):
        self.robot = robot
        self.policy = policy
        self.opts = opts
        self.k = _kernels()
        self.fast = _FastKernels(*(FastFunction(f) for f in (self.k.flight, self.k.stance_state, self.k.stance)))
        self.p = robot.to_vector()
        self.fmax = robot.thrust_max_per_pair
        self.switch_fn = getattr(policy, "switching_functions", None)
        self.notes: list[str] = []
        sample_period = getattr(policy, "sample_period", None)
        tau_ideal = limits.ideal_motor_threshold(robot, None if sample_period is None else float(sample_period))
        self.lag = robot.tau_motor >= tau_ideal if robot.tau_motor > 0.0 else False
        if robot.tau_motor > 0.0 and not self.lag:
            note = (f"tau_motor = {robot.tau_motor:.3g} s is below {tau_ideal:.3g} s (1e-3 of the hop's shortest "
                    "time scale): simulated with ideal motors (the lag would change the thrust impulses by less "
                    "than 1e-3 relative but need time steps of order tau_motor)")
            self.notes.append(note)
            warnings.warn(note, SimulationWarning, stacklevel=3)

    # ---- thrust ---------------------------------------------------------
    def _command(self, phase: Phase, t: float, state: HybridState, t_phase0: float = 0.0) -> np.ndarray:
        U1, U2 = self.policy(phase, t, state)  # a hot path: the check of _checked_command, inlined
        if not (math.isfinite(U1) and math.isfinite(U2)):
            raise _non_finite(self.policy, U1, U2, phase, t, t_phase0)
        return np.array(_pair_command(U1, U2, self.fmax))

    def _alpha(self, phase: Phase, state: HybridState, t_phase0: float) -> float:
        """Commanded collective thrust-to-weight at the start of ``phase`` [-]."""
        return float(np.sum(self._command(phase, 0.0, state, t_phase0))) / self.robot.weight

    def _actual(self, cmd: np.ndarray, F: np.ndarray) -> np.ndarray:
        return F if self.lag else cmd

    def _motor_rate(self, cmd: np.ndarray, F: np.ndarray) -> np.ndarray:
        return (cmd - F) / self.robot.tau_motor if self.lag else np.zeros(2)

    # ---- state views ------------------------------------------------------
    @staticmethod
    def _flight_state(y: np.ndarray) -> HybridState:
        return HybridState(y[0], y[1], y[2], 0.0, y[3], y[4], y[5], 0.0, y[6], y[7])

    def _stance_state(self, y: np.ndarray, xf: float) -> HybridState:
        q, qd = self.fast.stance_state(y[:4], xf, self.p)
        return HybridState(q[0], q[1], q[3], q[2], qd[0], qd[1], qd[3], qd[2], y[4], y[5])

    # ---- right-hand sides ---------------------------------------------------
    def _flight_rhs(self, phase: Phase, t0: float):
        def rhs(t: float, y: np.ndarray) -> np.ndarray:
            F = y[6:8]
            cmd = self._command(phase, t - t0, self._flight_state(y), t0)
            zdot, rates, _ = self.fast.flight(y[:6], self._actual(cmd, F), self.p)
            return np.concatenate([zdot, self._motor_rate(cmd, F), rates])

        return rhs

    def _stance_eval(self, t: float, y: np.ndarray, t0: float, xf: float):
        F = y[4:6]
        cmd = self._command(Phase.STANCE, t - t0, self._stance_state(y, xf), t0)
        sdot, rates, grf = self.fast.stance(y[:4], xf, self._actual(cmd, F), self.p)
        return cmd, F, sdot, rates, grf

    def _stance_rhs(self, t0: float, xf: float):
        def rhs(t: float, y: np.ndarray) -> np.ndarray:
            cmd, F, sdot, rates, _ = self._stance_eval(t, y, t0, xf)
            return np.concatenate([sdot, self._motor_rate(cmd, F), rates])

        return rhs

    def _sampler(self, phase: Phase, t0: float, view: Callable[[np.ndarray], HybridState]):
        period = getattr(self.policy, "sample_period", None)
        if period is None:
            return None
        return float(period), lambda t, y: self.policy.sample(phase, t - t0, view(y))

    def _switches(self, phase: Phase, t0: float, view: Callable[[np.ndarray], HybridState]) -> list[_Event]:
        if self.switch_fn is None:
            return []
        return [
            _Event(f"switch{i}", lambda t, y, g=g: float(g(t - t0, view(y))), 0.0)
            for i, g in enumerate(self.switch_fn(phase))
        ]

    # ---- the hop -------------------------------------------------------------
    def run(self, index: int, apex: ApexState, t_hop0: float) -> tuple[HopResult, ApexState | None, float]:
        m, p, opts, robot = self.k.model, self.p, self.opts, self.robot
        violations: list[ViolationRecord] = []
        phases: list[PhaseTrajectory] = []
        fail: Violation | None = None
        dense = opts.series_hops is None or index < opts.series_hops  # past series_hops: end points only
        store = opts.store_time_series and dense

        def record(kind: Violation, phase: Phase, t: float, detail: str) -> None:
            nonlocal fail
            violations.append(ViolationRecord(kind.value, phase.value, float(t), detail))
            if fail is None and (opts.stop_on_violation or kind in _ALWAYS_TERMINAL):
                fail = kind

        z0 = np.asarray(apex.z, dtype=float)
        q0, qd0 = m.flight_to_full(z0, p)
        h_d = float(_np(m.foot(q0, qd0, p)[0])[1])
        le_start = float(m.locomotion_energy(q0, qd0, p))

        # ---------------- drop ----------------
        y0 = np.concatenate([z0, apex.thrust, np.zeros(_N_QUAD)])
        td_guard = _Event("touchdown", lambda t, y: float(self.fast.flight(y[:6], y[6:8], p)[2][0]), -1.0)
        tip = _Event("tipped_over", lambda t, y: math.pi / 2 - abs(y[2]), -1.0)
        drop = _integrate_phase(
            self._flight_rhs(Phase.DROP, t_hop0), y0, t_hop0, [td_guard, tip],
            self._switches(Phase.DROP, t_hop0, self._flight_state), opts,
            self._sampler(Phase.DROP, t_hop0, self._flight_state),
            lambda: limits.drop_time_limit(robot, h_d, z0[4], self._alpha(Phase.DROP, self._flight_state(y0), t_hop0)),
        )
        t_td = drop.t_end
        phases.append(self._flight_trajectory(Phase.DROP, drop, t_hop0, t_td, store))
        quad_drop = drop.y_end[8:]
        time_limits = {"drop": drop.limit}
        if drop.reason != "touchdown":
            if drop.reason == "tipped_over":
                record(Violation.TIPPED_OVER, Phase.DROP, t_td - t_hop0, "drop ended by tipped_over")
            else:
                record(Violation.NO_TOUCHDOWN, Phase.DROP, t_td - t_hop0,
                       f"no touchdown within {drop.limit:.4g} s {self._limit_source('drop')}")
            return self._result(index, h_d, None, phases, violations, fail, {"time_limits": time_limits}, dense), \
                None, t_td

        # ---------------- touchdown map ----------------
        z_td = drop.y_end[:6]
        q_td, qd_minus = m.flight_to_full(z_td, p)
        qd_plus, impulse, e_td = m.touchdown(q_td, qd_minus, p)
        foot_x = float(_np(m.foot(q_td, qd_minus, p)[0])[0])
        impulse, qd_plus, e_td, qd_minus = _np(impulse), _np(qd_plus), float(e_td), _np(qd_minus)
        mu_td = abs(impulse[0]) / impulse[1] if impulse[1] > 0 else math.inf
        speed_td = float(np.hypot(qd_minus[0], qd_minus[1]))
        if _touchdown_slips(impulse, robot.mu_friction, robot, speed_td):
            record(Violation.TOUCHDOWN_SLIP, Phase.STANCE, 0.0,
                   f"touchdown impulse needs mu = {mu_td:.4g} > mu_friction = {robot.mu_friction:g}")
        info = {
            "touchdown_speed": speed_td,
            "touchdown_angle": float(z_td[2]),
            "touchdown_impulse": impulse,
            "mu_touchdown": mu_td,
            "time_limits": time_limits,
        }
        if fail is not None:
            return self._result(index, h_d, None, phases, violations, fail, info, dense), None, t_td

        # ---------------- stance ----------------
        q_td = _np(q_td)
        s0 = np.array([q_td[2], q_td[3], qd_plus[2], qd_plus[3]])
        y0 = np.concatenate([s0, drop.y_end[6:8], np.zeros(_N_QUAD)])
        grf_of = lambda t, y: self._stance_eval(t, y, t_td, foot_x)[4]  # noqa: E731
        mu = robot.mu_friction
        guards = [
            _Event("liftoff", lambda t, y: y[0], -1.0),
            _Event("early_foot_liftoff", lambda t, y: grf_of(t, y)[1], -1.0),
            _Event("tipped_over", lambda t, y: math.pi / 2 - abs(y[1]), -1.0),
        ]
        soft = [
            _Event("slip", lambda t, y: _friction_margin(grf_of(t, y), mu, robot.weight), -1.0),
            _Event("stroke_limit", lambda t, y: robot.r_max - y[0], -1.0),
        ]
        if opts.stop_on_violation:
            guards += soft
        if s0[2] <= 0.0:  # the body does not move down the leg: immediate liftoff
            stance = _PhaseRun(t=[np.array([t_td])], y=[y0[:, None]], t_end=t_td, y_end=y0, reason="liftoff")
        else:
            stance = _integrate_phase(
                self._stance_rhs(t_td, foot_x), y0, t_td, guards,
                self._switches(Phase.STANCE, t_td, lambda y: self._stance_state(y, foot_x)), opts,
                self._sampler(Phase.STANCE, t_td, lambda y: self._stance_state(y, foot_x)),
                lambda: limits.stance_time_limit(robot),
            )
        time_limits["stance"] = stance.limit
        t_lo = stance.t_end
        st_traj = self._stance_trajectory(stance, t_td, t_lo, foot_x)
        phases.append(st_traj if dense else _end_points(st_traj))
        quad_stance = stance.y_end[6:]
        # path checks on the stored samples and the integrator steps
        mu_stance = st_traj.mu_required()
        if not opts.stop_on_violation:
            if _stance_slips(st_traj, mu, robot.weight):
                record(Violation.SLIP, Phase.STANCE, st_traj.t_of_max_mu() - t_td,
                       f"stance needs mu = {mu_stance:.4g} > mu_friction = {mu:g}")
            if st_traj.r.max() > robot.r_max:
                record(Violation.STROKE_LIMIT, Phase.STANCE, float(st_traj.t[np.argmax(st_traj.r)] - t_td),
                       f"stroke r = {st_traj.r.max():.4g} m > r_max = {robot.r_max:g} m")
        info["mu_stance"] = mu_stance
        if stance.reason != "liftoff":
            kinds = {
                "early_foot_liftoff": Violation.EARLY_FOOT_LIFTOFF, "tipped_over": Violation.TIPPED_OVER,
                "slip": Violation.SLIP, "stroke_limit": Violation.STROKE_LIMIT, "time_limit": Violation.NO_LIFTOFF,
            }
            kind = kinds[stance.reason]
            grf_end = grf_of(t_lo, stance.y_end)
            detail = {
                Violation.EARLY_FOOT_LIFTOFF: f"F_y fell to 0 with r = {stance.y_end[0]:.4g} m still > 0",
                Violation.SLIP: f"|F_x| = {abs(grf_end[0]):.4g} N reached mu F_y = {mu * grf_end[1]:.4g} N",
                Violation.STROKE_LIMIT: f"stroke reached r_max = {robot.r_max:g} m",
                Violation.TIPPED_OVER: "leg angle passed +-90 deg",
                Violation.NO_LIFTOFF: f"no liftoff within {stance.limit:.4g} s {self._limit_source('stance')}",
            }[kind]
            record(kind, Phase.STANCE, t_lo - t_td, detail)
            return self._result(index, h_d, None, phases, violations, fail, info, dense), None, t_lo
        if fail is not None:
            return self._result(index, h_d, None, phases, violations, fail, info, dense), None, t_lo

        # ---------------- liftoff map ----------------
        q_lo, qd_lo_minus = self.k.stance_state(stance.y_end[:4], foot_x, p)
        qd_lo_plus, e_lo = m.liftoff(q_lo, qd_lo_minus, p)
        q_lo, qd_lo_plus, e_lo = _np(q_lo), _np(qd_lo_plus), float(e_lo)
        z_lo = np.array([q_lo[0], q_lo[1], q_lo[3], qd_lo_plus[0], qd_lo_plus[1], qd_lo_plus[3]])
        info["liftoff_angle"] = float(q_lo[3])
        info["liftoff_velocity"] = qd_lo_plus[[0, 1]]

        # ---------------- rebound ----------------
        y0 = np.concatenate([z_lo, stance.y_end[4:6], np.zeros(_N_QUAD)])
        if z_lo[4] <= 0.0:
            record(Violation.NO_REBOUND, Phase.REBOUND, 0.0,
                   f"vertical speed after liftoff is {z_lo[4]:.4g} m/s <= 0: hopping has stopped")
            return self._result(index, h_d, None, phases, violations, fail, info, dense), None, t_lo
        guards = [
            _Event("apex", lambda t, y: y[4], -1.0),
            _Event("ground_contact", lambda t, y: float(self.fast.flight(y[:6], y[6:8], p)[2][0]), -1.0),
            tip,
        ]
        reb = _integrate_phase(
            self._flight_rhs(Phase.REBOUND, t_lo), y0, t_lo, guards,
            self._switches(Phase.REBOUND, t_lo, self._flight_state), opts,
            self._sampler(Phase.REBOUND, t_lo, self._flight_state),
            lambda: limits.rebound_time_limit(robot, z_lo[4], self._alpha(Phase.REBOUND, self._flight_state(y0), t_lo)),
        )
        time_limits["rebound"] = reb.limit
        t_apex = reb.t_end
        phases.append(self._flight_trajectory(Phase.REBOUND, reb, t_lo, t_apex, store))
        if reb.reason != "apex":
            kind = {"ground_contact": Violation.GROUND_CONTACT_IN_FLIGHT, "tipped_over": Violation.TIPPED_OVER,
                    "time_limit": Violation.NO_REBOUND}[reb.reason]
            detail = (f"no apex within {reb.limit:.4g} s {self._limit_source('rebound')}: the thrust holds the "
                      "robot up" if kind is Violation.NO_REBOUND else f"rebound ended by {reb.reason}")
            record(kind, Phase.REBOUND, t_apex - t_lo, detail)
            return self._result(index, h_d, None, phases, violations, fail, info, dense), None, t_apex

        z_end = reb.y_end[:6]
        q1, qd1 = m.flight_to_full(z_end, p)
        h_r = float(_np(m.foot(q1, qd1, p)[0])[1])
        le_end = float(m.locomotion_energy(q1, qd1, p))
        quad_reb = reb.y_end[8:]
        ledger = Ledger(
            E_d=quad_drop[0], E_s=quad_stance[0], E_r=quad_reb[0],
            E_FDd=quad_drop[1], E_TD=e_td, E_mech=quad_stance[2], E_FDs=quad_stance[1], E_LO=e_lo,
            E_FDr=quad_reb[1], LE_start=le_start, LE_end=le_end,
        )
        durations = {"drop": t_td - t_hop0, "stance": t_lo - t_td, "rebound": t_apex - t_lo}
        w = robot.weight
        t_hop = t_apex - t_hop0
        impulse_total = quad_drop[3] + quad_stance[3] + quad_reb[3]
        info.update(
            durations=durations,
            ledger=ledger,
            alpha_r=quad_reb[3] / (w * durations["rebound"]),
            twr_cyc=impulse_total / (w * t_hop),
            impulse=impulse_total,
            impulse_per_phase={"drop": quad_drop[3], "stance": quad_stance[3], "rebound": quad_reb[3]},
            electrical_energy=quad_drop[4] + quad_stance[4] + quad_reb[4],
            mu_required=max(mu_td, mu_stance),
        )
        next_apex = ApexState(z=tuple(float(v) for v in z_end), thrust=(float(reb.y_end[6]), float(reb.y_end[7])))
        hop = self._result(index, h_d, h_r, phases, violations, fail, info, dense)
        return hop, (next_apex if fail is None else None), t_apex

    def _limit_source(self, phase: str) -> str:
        """Where a phase's time limit came from, for messages."""
        if math.isfinite(self.opts.max_phase_time):
            return "(SimulationOptions.max_phase_time)"
        what = {"drop": "the estimated fall time", "stance": "the spring-mass half period",
                "rebound": "the estimated time to apex"}[phase]
        return (f"(the derived limit: {limits.PHASE_TIME_MULTIPLE:g} x {what}, at least "
                f"{limits.PHASE_TIME_FLOOR:g} s; set SimulationOptions.max_phase_time to change it)")

    # ---- trajectories ---------------------------------------------------------
    def _pair_series(self, phase: Phase, t0: float, ts: np.ndarray, ys: np.ndarray, states) -> np.ndarray:
        """Actual pair thrusts at the samples (lag states, or the clipped command)."""
        if self.lag:
            return ys[-_N_QUAD - 2:-_N_QUAD]
        return np.array([self._command(phase, t - t0, st) for t, st in zip(ts, states)]).T.reshape(2, -1)

    def _flight_trajectory(self, phase: Phase, run: _PhaseRun, t0: float, t1: float, store: bool) -> PhaseTrajectory:
        ts, ys = _sample(run, t0, t1, self.opts) if store else (
            np.array([t0, t1]), np.column_stack([run.y[0][:, 0], run.y_end]))
        states = [self._flight_state(ys[:, i]) for i in range(ts.size)]
        pair = self._pair_series(phase, t0, ts, ys, states)
        zeros = np.zeros_like(ts)
        return PhaseTrajectory(
            phase=phase.value, t=ts, x=ys[0], y=ys[1], theta=ys[2], r=zeros, vx=ys[3], vy=ys[4], omega=ys[5],
            rdot=zeros, U1=pair[0] + pair[1], U2=pair[0] - pair[1],
        )

    def _stance_trajectory(self, run: _PhaseRun, t0: float, t1: float, xf: float) -> PhaseTrajectory:
        if run.dense:
            ts, ys = _sample(run, t0, t1, self.opts)
            # include the integrator's own steps so path maxima are not missed between samples
            steps_t = np.concatenate(run.t)
            steps_y = np.concatenate(run.y, axis=1)
            order = np.argsort(np.concatenate([ts, steps_t]), kind="stable")
            ts = np.concatenate([ts, steps_t])[order]
            ys = np.concatenate([ys, steps_y], axis=1)[:, order]
            keep = np.concatenate([[True], np.diff(ts) > 1e-12])
            ts, ys = ts[keep], ys[:, keep]
            ys[:, -1] = run.y_end
        else:
            ts, ys = np.array([t0]), run.y_end[:, None]
        cols = {k: np.empty(ts.size) for k in ("x", "y", "theta", "r", "vx", "vy", "omega", "rdot", "U1", "U2", "Fx", "Fy")}
        for i, t in enumerate(ts):
            cmd, F, _, _, grf = self._stance_eval(t, ys[:, i], t0, xf)
            act = self._actual(cmd, F)
            st = self._stance_state(ys[:, i], xf)
            for k in ("x", "y", "theta", "r", "vx", "vy", "omega", "rdot"):
                cols[k][i] = getattr(st, k)
            cols["U1"][i], cols["U2"][i] = act[0] + act[1], act[0] - act[1]
            cols["Fx"][i], cols["Fy"][i] = grf
        return PhaseTrajectory(phase=Phase.STANCE.value, t=ts, foot_x=xf, force_tol=FRICTION_RTOL * self.robot.weight,
                               **cols)

    def _result(self, index, h_d, h_r, phases, violations, fail, info, dense) -> HopResult:
        return HopResult(
            index=index, h_d=h_d, h_r=h_r, phases=tuple(phases), violations=tuple(violations),
            failure=None if fail is None else fail.value, info=info, time_series=dense,
        )


def _end_points(traj: PhaseTrajectory) -> PhaseTrajectory:
    """``traj`` reduced to its first and last samples (hops past ``SimulationOptions.series_hops``)."""
    keep = [0, traj.t.size - 1] if traj.t.size > 1 else [0]
    arrays = {k: getattr(traj, k)[keep] for k in ("t", "x", "y", "theta", "r", "vx", "vy", "omega", "rdot", "U1",
                                                   "U2", "Fx", "Fy") if getattr(traj, k) is not None}
    return dataclasses.replace(traj, **arrays)


def _stance_slips(traj: PhaseTrajectory, mu: float, weight: float) -> bool:
    """Whether a stance sample leaves the friction cone beyond the tolerance (module docstring)."""
    scale = np.maximum(np.hypot(traj.Fx, traj.Fy), weight)
    return bool(np.any(np.abs(traj.Fx) > mu * traj.Fy + FRICTION_RTOL * scale))


def simulate_hop(robot: Robot, policy: ThrustPolicy, apex: ApexState, *, index: int = 0, t0: float = 0.0,
                 options: SimulationOptions | None = None) -> tuple[HopResult, ApexState | None]:
    """Simulate one hop from an apex state; returns the hop and the next apex (None on failure)."""
    hop, nxt, _ = _Hop(robot, policy, options or SimulationOptions()).run(index, apex, t0)
    return hop, nxt


def initial_apex(robot: Robot, drop_height: float, *, theta0: float = 0.0, omega0: float = 0.0,
                 vx0: float = 0.0, policy: ThrustPolicy | None = None) -> ApexState:
    """The apex state with foot clearance ``drop_height`` [m], leg at ``theta0`` [rad].

    The motors start settled at the policy's drop command at ``t = 0`` (zero
    without a policy).
    """
    if not (isinstance(drop_height, (int, float)) and math.isfinite(drop_height) and drop_height > 0):
        raise ValueError(f"drop_height = {drop_height!r} m is not allowed: it must be a finite number > 0")
    if not abs(theta0) < math.pi / 2:
        raise ValueError(f"theta0 = {theta0!r} rad is not allowed: |theta0| must be below pi/2 (90 deg)")
    y0 = drop_height + robot.l_f0 * math.cos(theta0)
    z = (0.0, y0, float(theta0), float(vx0), 0.0, float(omega0))
    thrust = (0.0, 0.0)
    if policy is not None:
        st = HybridState(0.0, y0, theta0, 0.0, vx0, 0.0, omega0, 0.0, 0.0, 0.0)
        thrust = tuple(float(v) for v in _checked_command(policy, Phase.DROP, 0.0, st, robot.thrust_max_per_pair))
    return ApexState(z=z, thrust=thrust)


def simulate(
    robot: Robot,
    policy: ThrustPolicy,
    drop_height: float,
    hops: int = 1,
    *,
    theta0: float = 0.0,
    omega0: float = 0.0,
    vx0: float = 0.0,
    options: SimulationOptions | None = None,
    on_hop: Callable[[HopResult], None] | None = None,
) -> SimulationResult:
    """Simulate ``hops`` consecutive hops from an apex at ``drop_height``.

    Parameters
    ----------
    robot : Robot
        Robot parameters.
    policy : ThrustPolicy
        Thrust policy (see :mod:`mhrtrajopt.sim.policy`).
    drop_height : float
        Foot clearance at the first apex [m], > 0.
    hops : int
        Number of hops (apex to apex) [-], >= 1.
    theta0, omega0, vx0 : float
        Leg angle [rad], pitch rate [rad/s] and horizontal speed [m/s] at the first apex.
    options : SimulationOptions, optional
        Integrator options.
    on_hop : callable, optional
        Called with each hop as soon as it is done (progress reports).

    Returns
    -------
    SimulationResult
        Per-hop results; the simulation stops early at a violation (see
        :class:`Violation`), reported in ``result.termination``.

    Raises
    ------
    SimulationInterrupted
        On Ctrl-C (a ``KeyboardInterrupt``); its ``result`` holds the hops
        finished before it, with ``termination == "interrupted"``.
    PolicyError
        The policy returned a non-finite command.
    """
    if not isinstance(hops, (int, np.integer)) or isinstance(hops, bool) or hops < 1:
        raise ValueError(f"hops = {hops!r} is not allowed: it must be an integer >= 1")
    if not callable(policy):
        raise TypeError(f"policy must be callable as policy(phase, t, state) -> (U1, U2), got {policy!r}")
    opts = options or SimulationOptions()
    apex = initial_apex(robot, drop_height, theta0=theta0, omega0=omega0, vx0=vx0, policy=policy)
    sim = _Hop(robot, policy, opts)
    results: list[HopResult] = []

    def result(interrupted: bool = False) -> SimulationResult:
        inputs = {
            "drop_height": float(drop_height), "hops": int(hops), "theta0": float(theta0), "omega0": float(omega0),
            "vx0": float(vx0), "policy": describe_policy(policy),
            "motor_model": "first_order_lag" if sim.lag else "ideal", "notes": list(sim.notes),
        }
        return SimulationResult(robot=robot, inputs=inputs, options=opts, hops=tuple(results),
                                interrupted=interrupted)

    t = 0.0
    try:
        for i in range(int(hops)):
            hop, apex, t = sim.run(i, apex, t)
            results.append(hop)
            if on_hop is not None:
                on_hop(hop)
            if apex is None:
                break
    except KeyboardInterrupt:
        raise SimulationInterrupted(result(interrupted=True)) from None
    return result()
