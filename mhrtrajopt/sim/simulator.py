"""Hop-by-hop hybrid simulation with event detection, apex to apex.

Each hop runs the model's phases drop -> stance -> rebound, joined by its
transitions (:mod:`mhrtrajopt.model.protocol`), integrating the model's
CasADi dynamics with SciPy's adaptive Runge-Kutta integrator and its event
location for the guards, or, for the strategies C0-C3, played-back
schedules and sampled policies that declare their held command, the same
integrator and event location in C (:mod:`mhrtrajopt.sim.compiled`,
``SimulationOptions.integrator``). For the two-body hopper:

* drop ends at touchdown: foot height ``0``, descending;
* stance ends at liftoff: ``r = 0`` with ``r' < 0``;
* rebound ends at apex: ``y' = 0``.

The simulator reads the model only through its interface (phases, guards,
reset maps, path checks, actuators, observation), so every model of the
family (the rotor-assisted SLIP of :mod:`mhrtrajopt.model.slip` too) runs
unchanged.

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

import functools
import math
import warnings
from typing import Callable

import numpy as np

from mhrtrajopt.model.protocol import OBSERVATION, RATES
from mhrtrajopt.sim import compiled, compiled_sampled, hop_data, limits
from mhrtrajopt.sim.inputs import _ALWAYS_TERMINAL, ApexState, PolicyError, SimulationOptions, Violation
from mhrtrajopt.sim.integration import Event, PhaseRun, integrate_phase
from mhrtrajopt.sim.kernels import FRICTION_RTOL, PhaseKernel, apex_function, model_kernels
from mhrtrajopt.sim.policy import HybridState, Phase, ThrustPolicy, describe_policy
from mhrtrajopt.sim.results import HopResult, PhaseTrajectory, SimulationResult, ViolationRecord

__all__ = ["Violation", "SimulationOptions", "simulate", "simulate_hop", "ApexState", "initial_apex", "PolicyError",
           "SimulationInterrupted", "SimulationWarning", "FRICTION_RTOL"]

_N_QUAD = RATES.size  # quadrature slots, in the model's RATES order



class SimulationWarning(UserWarning):
    """The simulator changed how it models something (for example ideal motors for a tiny motor lag)."""


class SimulationInterrupted(KeyboardInterrupt):
    """Ctrl-C during :func:`simulate`; ``result`` holds the hops completed before it (``interrupted=True``).

    A ``KeyboardInterrupt``, so code that does not look for it still stops.
    """

    def __init__(self, result: SimulationResult) -> None:
        super().__init__(f"simulation interrupted after {len(result.hops)} completed hops")
        self.result = result


@functools.cache
def _warn_scipy_fallback(reason: str) -> None:
    """Warn once per reason that ``integrator = "auto"`` runs SciPy (no working C compiler)."""
    warnings.warn(f"the compiled simulator is not available ({reason}): SciPy integrates the phases "
                  "(slower, same results)", SimulationWarning, stacklevel=4)


#: violation kind when a phase reaches its time limit, by the transition that should have ended it
_TIMEOUT = {"touchdown": Violation.NO_TOUCHDOWN, "liftoff": Violation.NO_LIFTOFF, "apex": Violation.NO_REBOUND}


def _checked_command(policy: ThrustPolicy, phase: Phase, t: float, state: HybridState, kernel: PhaseKernel,
                     t_phase0: float = 0.0) -> list[float]:
    """The clipped actuator command of ``policy``; :class:`PolicyError` if it is not finite."""
    U1, U2 = policy(phase, t, state)
    if not (math.isfinite(U1) and math.isfinite(U2)):
        raise PolicyError(
            f"thrust policy {type(policy).__name__} returned the non-finite command (U1, U2) = ({U1!r}, {U2!r}) N "
            f"in the {phase.value} phase at t = {t:.6g} s after the phase start (t = {t_phase0 + t:.6g} s since "
            "the simulation start); a policy must return finite thrusts [N]"
        )
    return kernel.command(U1, U2)


#: the policy kinds whose compiled phases are kept between simulations (compiled.reusable_phase)
_REUSABLE = ("constant", "state_ge", "time_lt")


class _Hop:
    """Everything needed to simulate hops of one robot under one policy."""

    def __init__(self, robot, policy: ThrustPolicy, opts: SimulationOptions):
        self.robot = robot
        self.model = robot.model
        self.policy = policy
        self.opts = opts
        self.p = robot.to_vector()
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
        self.kernels = model_kernels(self.model, robot)
        self.n_act = self.model.actuators.size
        self.paths: set[str] = set()  # the integrators that ran
        self._fast: dict[str, object] = {}  # per phase: its CompiledPhase (or None)
        self._specs: dict[str, object] = {}  # per phase: the policy as the compiled path evaluates it (or None)
        self.lib, self.integrator_note = self._library()
        # the compiled calls' output buffers and scratch: this thread's (see compiled.thread_buffers)
        self._buffers: dict = compiled.thread_buffers(self.lib) if self.lib is not None else {}

    # ---- the compiled integrator ---------------------------------------------
    def _library(self):
        """The compiled library to use (or None) and, when it is not used, why (or None)."""
        choice = self.opts.integrator
        if choice == "scipy":
            return None, None
        reason = None
        if self.opts.method != "DOP853":
            reason = f"method = {self.opts.method!r} (the compiled integrator is DOP853)"
        elif any(self._spec(k) is None for k in self.kernels.values()):
            reason = (f"the policy {type(self.policy).__name__} needs Python at every step (not one of C0-C3, "
                      "a declared threshold law, a played-back schedule, a cascade law nor a sampled policy "
                      "that declares held_command())")
        lib = compiled.library(self.model) if reason is None else None
        if isinstance(lib, str):
            reason, lib = lib, None
            if choice == "auto":
                _warn_scipy_fallback(reason)
        elif lib is not None and choice == "auto" and compiled.numpy_blas() is None:
            reason, lib = ("NumPy's BLAS functions were not found, so the compiled sums would not be NumPy's "
                           "(set integrator = 'compiled' to use it anyway)"), None
            _warn_scipy_fallback(reason)
        if reason is not None and choice == "compiled":
            raise ValueError(f"SimulationOptions.integrator = 'compiled' is not possible here: {reason}; "
                             "valid: auto, compiled, scipy")
        return lib, reason

    def _spec(self, k: PhaseKernel):
        """The policy in phase ``k`` as the compiled path evaluates it, or None."""
        if k.name not in self._specs:
            self._specs[k.name] = compiled.phase_policy(self.policy, Phase(k.policy_phase), k)
        return self._specs[k.name]

    def _compiled_phase(self, k: PhaseKernel, phase: Phase, t_policy: float, c: np.ndarray):
        """The phase for the C integrator (its events in the order of ``_guards`` + ``_switches``), or None."""
        if self.lib is None:
            return None
        if k.name not in self._fast:
            self._fast[k.name] = self._new_compiled_phase(k, phase, t_policy, c)
        fast = self._fast[k.name]
        if fast is None:
            return None
        if fast.spec.kind in _REUSABLE:  # shared by this thread's simulations: this policy's commands again
            fast.bind(self._specs[k.name])
        return fast.prepare(c, t_policy)

    def _new_compiled_phase(self, k: PhaseKernel, phase: Phase, t_policy: float, c: np.ndarray):
        spec = self._spec(k)
        if spec is None:
            return None
        events = [("guard", tr.name) for tr in k.transitions]
        terminal = [("check", i) for i, ch in enumerate(k.checks) if ch.violation is not None and ch.terminal]
        soft = [("check", i) for i, ch in enumerate(k.checks) if ch.violation is not None and not ch.terminal]
        events += terminal + (soft if self.opts.stop_on_violation else [])
        directions = [-1.0] * len(events) + [0.0] * len(spec.switches)
        events += [("switch", i) for i in range(len(spec.switches))]
        args = (self.lib, k, spec, events, directions, self.p, c, t_policy, self.lag, self.robot.tau_motor,
                self.opts.rtol, self.opts.atol)
        try:
            if spec.kind in _REUSABLE:
                return compiled.reusable_phase(*args)
            return compiled.CompiledPhase(*args, self._buffers)
        except ValueError:
            return None

    # ---- thrust ---------------------------------------------------------
    def _command(self, k: PhaseKernel, phase: Phase, t: float, state: HybridState, t_phase0: float = 0.0) -> list[float]:
        return _checked_command(self.policy, phase, t, state, k, t_phase0)

    def _alpha(self, k: PhaseKernel, phase: Phase, state: HybridState, t_phase0: float) -> float:
        """Commanded collective thrust-to-weight at the start of ``phase`` [-]."""
        return k.collective(self._command(k, phase, 0.0, state, t_phase0))[0] / self.robot.weight

    # ---- one phase ----------------------------------------------------------
    def _split(self, k: PhaseKernel, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return y[:k.nx], y[k.nx:k.nx + self.n_act]

    def _view(self, k: PhaseKernel, y: np.ndarray, c: np.ndarray) -> HybridState:
        x, F = self._split(k, y)
        return k.state(x, F, self.p, c)

    def _eval(self, k: PhaseKernel, phase: Phase, t: float, y: np.ndarray, t0: float, c: np.ndarray):
        """``(cmd, F_actual, xdot, rates, checks)`` at one point of a phase."""
        x, F = self._split(k, y)
        cmd = self._command(k, phase, t - t0, k.state(x, F, self.p, c), t0)
        act = F if self.lag else cmd
        xdot, rates, checks = k.step(x, act, self.p, c)
        return cmd, act, xdot, rates, checks

    def _rhs(self, k: PhaseKernel, phase: Phase, t0: float, c: np.ndarray):
        tau = self.robot.tau_motor
        zeros = np.zeros(self.n_act)

        def rhs(t: float, y: np.ndarray) -> np.ndarray:
            cmd, act, xdot, rates, _ = self._eval(k, phase, t, y, t0, c)
            F = y[k.nx:k.nx + self.n_act]
            fdot = (np.asarray(cmd) - F) / tau if self.lag else zeros
            return np.concatenate([xdot, fdot, rates])

        return rhs

    def _guards(self, k: PhaseKernel, phase: Phase, t0: float, c: np.ndarray) -> list[Event]:
        """The transition guards (nominal first), then the terminal checks, then (stop_on_violation) the soft ones."""
        guards = [Event(tr.name, lambda t, y, n=tr.name: self._guard(k, n, t, y, t0, c, phase), -1.0)
                  for tr in k.transitions]
        soft = []
        for i, check in enumerate(k.checks):
            if check.violation is None:
                continue
            ev = Event(check.violation, lambda t, y, i=i: self._margin(k, phase, t, y, t0, c, i), -1.0)
            (guards if check.terminal else soft).append(ev)
        return guards + (soft if self.opts.stop_on_violation else [])

    def _guard(self, k: PhaseKernel, name: str, t: float, y: np.ndarray, t0: float, c: np.ndarray, phase: Phase) -> float:
        x, F = self._split(k, y)
        if k.guard_needs_forces(name):
            _, F, _, _, _ = self._eval(k, phase, t, y, t0, c)
        return k.guard(name, x, F, self.p, c)

    def _margin(self, k: PhaseKernel, phase: Phase, t: float, y: np.ndarray, t0: float, c: np.ndarray, i: int) -> float:
        """The margin of check ``i``: its smallest row plus the tolerance (negative: violated)."""
        _, _, _, _, checks = self._eval(k, phase, t, y, t0, c)
        return k.margin(checks, i, self.robot.weight)

    def _sampler(self, k: PhaseKernel, phase: Phase, t0: float, view: Callable[[np.ndarray], HybridState],
                 fast=None, holds: list | None = None):
        """``(period, sample(t, y))`` of a sampled policy (None: none).

        ``sample`` appends ``(t, command)`` to ``holds`` (ideal motors: the commands of the trajectory) and, on
        C, sets the held command after checking that the interval just integrated held the previous one.
        """
        period = getattr(self.policy, "sample_period", None)
        if period is None:
            return None
        held = fast is not None and fast.spec.kind == "held"

        def sample(t: float, y: np.ndarray) -> None:
            state = view(y)
            if held:
                self._held_command(k, phase, t - t0, state, t0, fast)
            self.policy.sample(phase, t - t0, state)
            if held or not self.lag:
                cmd = self._command(k, phase, t - t0, state, t0)
                if held:
                    fast.hold(cmd)
                if holds is not None and not self.lag:
                    holds.append((t, cmd))

        return float(period), sample

    def _held_command(self, k: PhaseKernel, phase: Phase, t: float, state: HybridState, t0: float,
                      fast) -> list[float]:
        """The policy's command at phase time ``t`` [s]; :class:`PolicyError` if it is not the one C held."""
        cmd = self._command(k, phase, t, state, t0)
        if tuple(cmd) != fast.held:
            raise PolicyError(
                f"thrust policy {type(self.policy).__name__} declares held_command() but its command changed "
                f"between samples in the {phase.value} phase at t = {t:.6g} s (actuator forces {tuple(cmd)} N, held "
                f"{fast.held} N); __call__ of a policy with held_command() must return the held command")
        return cmd

    def _switches(self, phase: Phase, t0: float, view: Callable[[np.ndarray], HybridState]) -> list[Event]:
        if self.switch_fn is None:
            return []
        return [
            Event(f"switch{i}", lambda t, y, g=g: float(g(t - t0, view(y))), 0.0)
            for i, g in enumerate(self.switch_fn(phase))
        ]

    def _time_limit(self, k: PhaseKernel, phase: Phase, y0: np.ndarray, c: np.ndarray, t0: float,
                    obs0: dict[str, float]) -> Callable[[], float]:
        robot = self.robot
        alpha = lambda: self._alpha(k, phase, self._view(k, y0, c), t0)  # noqa: E731
        if phase is Phase.DROP:
            return lambda: limits.drop_time_limit(robot, obs0["foot_y"], obs0["vy"], alpha())
        if phase is Phase.REBOUND:
            return lambda: limits.rebound_time_limit(robot, obs0["vy"], alpha())
        return lambda: limits.stance_time_limit(robot)

    def _entry(self, k: PhaseKernel, y0: np.ndarray, c: np.ndarray, phase: Phase, t: float, t_policy: float,
               fast=None):
        """The first transition whose guard is already at or below 0, and falling, as the phase begins (or None).

        With ``fast`` (the phase's CompiledPhase) the guards come from the same compiled code the integrator
        uses; a guard exactly at 0 still asks the Python kernels for its rate.
        """
        if fast is not None:
            g_all = fast.events(t, y0)
            if not any(g <= 0.0 for g in g_all[:len(k.transitions)]):
                return None
        x, _ = self._split(k, y0)
        _, act, xdot, _, _ = self._eval(k, phase, t, y0, t_policy, c)
        for tr in k.transitions:
            g = k.guard(tr.name, x, act, self.p, c)
            if g < 0.0 or (g == 0.0 and k.guard_rate(tr.name, x, act, xdot, self.p, c) <= 0.0):
                return tr
        return None

    # ---- the hop -------------------------------------------------------------
    def run(self, index: int, apex: ApexState, t_hop0: float) -> tuple[HopResult, ApexState | None, float]:
        p, opts, robot = self.p, self.opts, self.robot
        violations: list[ViolationRecord] = []
        trajectories: list[PhaseTrajectory] = []
        fail: Violation | None = None
        dense = opts.series_hops is None or index < opts.series_hops  # past series_hops: end points only
        store = opts.store_time_series and dense

        def record(kind: Violation, phase: Phase, t: float, detail: str) -> None:
            nonlocal fail
            violations.append(ViolationRecord(kind.value, phase.value, float(t), detail))
            if fail is None and (opts.stop_on_violation or kind in _ALWAYS_TERMINAL):
                fail = kind

        def result(h_r=None) -> HopResult:
            return HopResult(index=index, h_d=h_d, h_r=h_r, phases=tuple(trajectories), violations=tuple(violations),
                             failure=None if fail is None else fail.value, info=info, time_series=dense)

        x = np.asarray(apex.z, dtype=float)
        F = np.asarray(apex.thrust, dtype=float)
        c = np.zeros(0)
        first = self.kernels["drop"]
        obs = first.observe(x, F, p, c)
        h_d = float(obs["foot_y"])
        le_start = float(first.energy(x, p, c))
        info: dict = {"time_limits": {}}
        quads, ends, losses = {}, {}, {}
        t = t_hop0
        mu_td = 0.0
        name, t_policy = "drop", t_hop0
        while True:
            k = self.kernels[name]
            phase = Phase(k.policy_phase)
            y0 = np.concatenate([x, F, np.zeros(_N_QUAD)])
            obs0 = k.observe(x, F, p, c)
            view = (lambda kk, cc: (lambda y: self._view(kk, y, cc)))(k, c)
            fast = self._compiled_phase(k, phase, t_policy, c)
            if fast is not None and fast.spec.kind == "held":  # the command held as the phase begins
                fast.hold(self._command(k, phase, t - t_policy, view(y0), t_policy))
            entry = self._entry(k, y0, c, phase, t, t_policy, fast)
            if entry is not None and entry.at_entry == "violation":
                record(Violation(entry.entry_violation), phase, 0.0, hop_data.entry_detail(entry.entry_violation, obs0))
                return result(), None, t
            if entry is not None:
                run = PhaseRun(t=[np.array([t])], y=[y0[:, None]], t_end=t, y_end=y0, reason=entry.name,
                               limit=math.nan)
            else:
                self.paths.add("scipy" if fast is None else "compiled")
                holds: list = []  # (sample time, command) of a sampled policy
                sampler = self._sampler(k, phase, t_policy, view, fast, holds)
                ticks = compiled_sampled.ticker(fast, k, self.policy, phase, t_policy,
                                                None if self.lag else holds, self.p)
                run = integrate_phase(self._rhs(k, phase, t_policy, c), y0, t, self._guards(k, phase, t_policy, c),
                                      self._switches(phase, t_policy, view), opts, sampler,
                                      self._time_limit(k, phase, y0, c, t_policy, obs0), compiled=fast,
                                      ticker=ticks)
                if fast is not None and fast.spec.kind == "held":  # the last interval held it too
                    self._held_command(k, phase, run.t_end - t_policy, view(run.y_end), t_policy, fast)
            info["time_limits"][name] = run.limit
            traj = self._trajectory(k, phase, run, t, run.t_end, t_policy, c, store,
                                    holds if entry is None else None)
            # contact phases are sampled densely for their path checks; past series_hops only the ends are kept
            trajectories.append(traj if dense or not k.contact else hop_data.end_points(traj))
            t_start, t = t, run.t_end
            quads[name] = run.y_end[k.nx + self.n_act:]
            ends[name] = t - t_start
            x_end, F = self._split(k, run.y_end)
            if not opts.stop_on_violation:
                for kind, t_at, detail in hop_data.soft_violations(k, traj, p, c, robot):
                    record(Violation(kind), phase, t_at - t_start, detail)
            if k.contact:
                info["mu_stance"] = traj.mu_required()
            tr = next((tr for tr in k.transitions if tr.name == run.reason), None)
            if tr is None:
                nominal = k.transitions[0].name
                kind = _TIMEOUT[nominal] if run.reason == "time_limit" else Violation(run.reason)
                obs_end = self._observe_end(k, phase, run, t_policy, c)
                detail = hop_data.violation_detail(kind.value, name, run, obs_end, robot, opts)
                record(kind, phase, t - t_start, detail)
                return result(), None, t
            if fail is not None:
                return result(), None, t
            # ---- the transition -------------------------------------------------
            obs_end = self._observe_end(k, phase, run, t_policy, c)
            x, c_next, loss, impulse = k.reset(tr.name, x_end, p, c)
            losses[tr.name] = losses.get(tr.name, 0.0) + float(loss)
            if tr.name == "touchdown":
                speed = math.hypot(obs_end["vx"], obs_end["vy"])
                mu_td = abs(impulse[0]) / impulse[1] if impulse[1] > 0 else (0.0 if impulse[0] == 0 else math.inf)
                info.update(touchdown_speed=speed, touchdown_angle=float(obs_end["theta"]),
                            touchdown_impulse=impulse, mu_touchdown=mu_td)
                if k.impulse_violated(tr.name, x_end, p, c, robot.m_total * speed):
                    record(Violation(tr.impulse_violation), Phase.STANCE, 0.0,
                           f"touchdown impulse needs mu = {mu_td:.4g} > mu_friction = {robot.mu_friction:g}")
                    if fail is not None:
                        return result(), None, t
            if tr.source == "stance":  # the foot leaves the ground (at the liftoff, or early)
                info.update(liftoff_angle=float(obs_end["theta"]), early_liftoff=tr.name != "liftoff")
            if tr.target == "rebound":
                nxt = self.kernels["rebound"].observe(x, F, p, c_next)
                info["liftoff_velocity"] = np.array([nxt["vx"], nxt["vy"]])
            c = c_next
            if tr.name == "apex":
                break
            nxt_kernel = self.kernels[tr.target]
            if nxt_kernel.policy_phase != k.policy_phase:  # policy time runs from the start of its phase
                t_policy = t
            name = tr.target
        # ---- the hop is complete: ledger and metrics ---------------------------------
        last = self.kernels["drop"]  # the apex state is a drop state (the apex map is the identity)
        h_r = float(last.observe(x, F, p, c)["foot_y"])
        ledger, per_phase = hop_data.hop_ledger(self.kernels, quads, losses, le_start, float(last.energy(x, p, c)))
        w = robot.weight
        t_hop = t - t_hop0
        impulse_total = sum(per_phase["U1"].values())
        t_rebound = sum(ends[n] for n in ends if self.kernels[n].policy_phase == "rebound")
        info.update(
            durations=dict(ends), ledger=ledger,
            alpha_r=per_phase["U1"]["rebound"] / (w * t_rebound),
            twr_cyc=impulse_total / (w * t_hop), impulse=impulse_total, impulse_per_phase=dict(per_phase["U1"]),
            electrical_energy=float(sum(per_phase["rotor_power"].values())),
            mu_required=max(mu_td, info.get("mu_stance", 0.0)),
        )
        next_apex = ApexState(z=tuple(float(v) for v in x), thrust=tuple(float(v) for v in F))
        return result(h_r), (next_apex if fail is None else None), t

    # ---- checks after a phase ----------------------------------------------------
    def _observe_end(self, k: PhaseKernel, phase: Phase, run: PhaseRun, t0: float, c: np.ndarray) -> dict:
        x, F = self._split(k, run.y_end)
        spec = self._spec(k) if self.lib is not None else None
        if self.lag:
            act = F
        elif spec is not None and spec.kind == "held":  # the held command (as __call__ gives it)
            act = np.asarray(self._command(k, phase, run.t_end - t0, self._view(k, run.y_end, c), t0))
        elif spec is not None and spec.kind == "cascade":  # a law on the state: as C evaluates it
            act = self._law_commands(k, phase, t0, c, np.array([run.t_end]), run.y_end[:, None])[:, 0]
        elif spec is not None:  # the compiled path: the policy's command without a call
            act = hop_data.spec_commands(k, spec, np.array([run.t_end - t0]), run.y_end[:, None])[:, 0]
        else:
            act = np.asarray(self._eval(k, phase, run.t_end, run.y_end, t0, c)[1])
        return k.observe(x, act, self.p, c)

    def _law_commands(self, k: PhaseKernel, phase: Phase, t_policy: float, c: np.ndarray, ts: np.ndarray,
                      ys: np.ndarray) -> np.ndarray:
        """The commands of a cascade law at times ``ts`` [s] and states ``ys`` (columns), as C evaluates them
        (by the policy where the phase ran on SciPy)."""
        fast = self._fast.get(k.name)
        if fast is not None:
            return fast.prepare(c, t_policy).commands(ts, ys)
        return np.array([self._command(k, phase, t - t_policy, self._view(k, ys[:, i], c))
                         for i, t in enumerate(ts)], dtype=float).T.reshape(self.n_act, -1)

    # ---- trajectories ---------------------------------------------------------
    def _trajectory(self, k: PhaseKernel, phase: Phase, run: PhaseRun, t0: float, t1: float, t_policy: float,
                    c: np.ndarray, store: bool, holds: list | None = None) -> PhaseTrajectory:
        """The phase's samples as observations (contact phases include the integrator's own steps).

        With ideal motors a sampled policy's samples get the command held over their sample interval
        (``holds``: ``(sample time, command)``, right-continuous at a sample instant).
        """
        ts, ys = hop_data.phase_samples(k.contact, run, t0, t1, self.opts, store)
        X, Fs = ys[:k.nx], ys[k.nx:k.nx + self.n_act]
        spec = self._spec(k) if self.lib is not None else None
        if self.lag:
            act = Fs
        elif holds:  # a sampled policy: the command of each sample's interval
            at = np.searchsorted(np.array([h[0] for h in holds]), ts, side="right") - 1
            act = np.array([h[1] for h in holds], dtype=float).T[:, np.maximum(at, 0)]
        elif spec is not None and spec.kind == "held":  # the phase ended as it began: the command held then
            cmd = self._command(k, phase, t1 - t_policy, self._view(k, ys[:, -1], c), t_policy)
            act = np.repeat(np.asarray(cmd, dtype=float)[:, None], ts.size, axis=1)
        elif spec is not None and spec.kind == "cascade":  # a law on the state: as C evaluates it
            act = self._law_commands(k, phase, t_policy, c, ts, ys)
        elif spec is not None:  # the compiled path: the same commands, vectorised
            act = hop_data.spec_commands(k, spec, ts - t_policy, ys)
        else:
            act = np.array([self._command(k, phase, t - t_policy, self._view(k, ys[:, i], c))
                            for i, t in enumerate(ts)]).T.reshape(self.n_act, -1)
        if self.lib is not None:
            obs = OBSERVATION.to_dict(self.lib.map(k._c.observe_fn, X, np.asarray(act, dtype=float), self.p, c,
                                                   compiled.scratch(self.lib, self._buffers)))
        else:
            obs = k.observe_many(X, act, self.p, c)
        series = {key: obs[key] for key in ("x", "y", "theta", "r", "vx", "vy", "omega", "rdot", "U1", "U2")}
        if k.contact:
            return PhaseTrajectory(phase=k.name, t=ts, **series, Fx=obs["Fx"], Fy=obs["Fy"], foot_x=float(c[0]),
                                   force_tol=FRICTION_RTOL * self.robot.weight)
        return PhaseTrajectory(phase=k.name, t=ts, **series)


def simulate_hop(robot, policy: ThrustPolicy, apex: ApexState, *, index: int = 0, t0: float = 0.0,
                 options: SimulationOptions | None = None) -> tuple[HopResult, ApexState | None]:
    """Simulate one hop from an apex state.

    Parameters
    ----------
    robot : Robot or SlipRobot
        Robot parameters (their ``model`` is simulated).
    policy : ThrustPolicy
        Thrust policy (see :mod:`mhrtrajopt.sim.policy`).
    apex : ApexState
        The state at the hop's first apex.
    index : int, optional
        The hop's index in a simulation [-] (0-based; ``SimulationOptions.series_hops`` counts it).
    t0 : float, optional
        The simulation time at the apex [s].
    options : SimulationOptions, optional
        Integrator options.

    Returns
    -------
    hop : HopResult
        The hop.
    next_apex : ApexState or None
        The state at the next apex (None when the hop failed).
    """
    hop, nxt, _ = _Hop(robot, policy, options or SimulationOptions()).run(index, apex, t0)
    return hop, nxt


def initial_apex(robot, drop_height: float, *, theta0: float = 0.0, omega0: float = 0.0,
                 vx0: float = 0.0, policy: ThrustPolicy | None = None) -> ApexState:
    """The apex state with foot clearance ``drop_height`` [m], leg at ``theta0`` [rad].

    The motors start settled at the policy's drop command at ``t = 0`` (zero
    without a policy).

    Parameters
    ----------
    robot : Robot or SlipRobot
        Robot parameters.
    drop_height : float
        Foot clearance at the apex [m], > 0.
    theta0 : float, optional
        Leg angle [rad], ``|theta0| < pi/2``.
    omega0 : float, optional
        Pitch rate [rad/s].
    vx0 : float, optional
        Horizontal speed [m/s].
    policy : ThrustPolicy, optional
        The policy whose drop command the motors start at.

    Returns
    -------
    ApexState

    Raises
    ------
    ValueError
        ``drop_height`` is not a finite number > 0, or ``|theta0| >= pi/2``.
    PolicyError
        The policy returned a non-finite command.
    """
    if not (isinstance(drop_height, (int, float)) and math.isfinite(drop_height) and drop_height > 0):
        raise ValueError(f"drop_height = {drop_height!r} m is not allowed: it must be a finite number > 0")
    if not abs(theta0) < math.pi / 2:
        raise ValueError(f"theta0 = {theta0!r} rad is not allowed: |theta0| must be below pi/2 (90 deg)")
    model = robot.model
    z = apex_function(model)(drop_height, theta0, vx0, omega0, robot.to_vector())[0]
    k = model_kernels(model, robot)["drop"]
    thrust = tuple(0.0 for _ in range(model.actuators.size))
    if policy is not None:
        st = k.state(z, np.zeros(model.actuators.size), robot.to_vector(), np.zeros(0))
        thrust = tuple(float(v) for v in _checked_command(policy, Phase.DROP, 0.0, st, k))
    return ApexState(z=tuple(float(v) for v in z), thrust=thrust)


def simulate(
    robot,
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
    robot : Robot or SlipRobot
        Robot parameters (their ``model`` is simulated).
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
            "integrator": "+".join(sorted(sim.paths)) or ("compiled" if sim.lib is not None else "scipy"),
        }
        if sim.integrator_note is not None:
            inputs["integrator_note"] = sim.integrator_note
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
