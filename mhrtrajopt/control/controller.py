"""The cascade controller as policies for the hybrid simulator.

Structure (the paper's control section, with the additions marked):

* a horizontal PD (``u_x = kp (x_ref - x) - kd vx``, tilt command
  ``theta_d = -u_x`` saturated at ``max_tilt``) active in the rebound only;
* a pitch PD (``v = kp (theta_d - theta) - kd omega``) active in the drop
  (with ``theta_d = 0``: land upright) and the rebound;
* (added) a hop-level touchdown-angle feedback in the drop,
  ``theta_d = theta_ref(t) + kx (x - x_ref) + kv vx`` saturated at
  ``max_tilt`` (:class:`PlacementGains`, designed on the apex return map by
  :func:`mhrtrajopt.control.placement.tune_placement`): the stance turns the
  touchdown angle into horizontal speed, so landing slightly tilted steers
  the next hop without rotor thrust;
* everything off in stance;
* the PD output saturated at ``S`` and normalised to [-1, 1], then (the
  default, ``Shaping.LINEAR``) scaled to the differential thrust range ``R``,
  or (the paper's, ``Shaping.SQRT``) passed through the signed square root
  first (``U2 = -R sign(n) sqrt(|n|)``; see :mod:`mhrtrajopt.control.shaping`);
* a feed-forward ``(U1, U2)`` from an injectable function of ``(phase, t)``
  (:class:`~mhrtrajopt.control.feedforward.ReboundFeedForward` is the paper's
  C1 rebound thrust; see :mod:`mhrtrajopt.control.feedforward`), added before
  the motor mixer; (added) with an apex loop
  (:class:`~mhrtrajopt.control.apex.ApexRegulator`) the feed-forward of each
  hop is chosen at its apex from the measured apex height;
* a mixer that gives attitude priority: the rotors only push, so a
  differential thrust ``U2`` needs ``|U2| <= U1 <= 2 F_max - |U2|``; the
  collective is moved into that band (this is why drop attitude control can
  only take energy out).

:class:`SampledCascadePD` is the digital controller (``sample_period`` = the
control period; see :mod:`mhrtrajopt.sim.policy`): at every control tick it
reads a 1 kHz gyro, a pitch reading every ``pitch_reading_ticks`` ticks
(``pitch_latency_ticks`` old; the on-board sensor or the motion capture, by
``SensorSpec.orientation_source``) with gyro dead reckoning in between, and
the motion capture every ``mocap_ticks`` ticks (``mocap_latency`` old), each
with Gaussian noise from its own seeded generator; velocity comes from the
difference of consecutive motion-capture frames; the commands reach the
motors ``actuator_delay`` later. Between ticks it holds its command. It keeps
state: make one per simulated run (it may span many ``simulate_hop`` calls if
each continues the clock with ``t0``).

:class:`ContinuousCascadePD` is the same law on the true state in continuous
time (ideal sensors): a reference and a smooth policy for return maps.
"""

from __future__ import annotations

import math
import numbers
from collections import deque
from dataclasses import dataclass
from typing import TYPE_CHECKING, Callable

import numpy as np

from mhrtrajopt.control.feedforward import FeedForward, NoFeedForward, ReboundFeedForward, TimedReboundFeedForward
from mhrtrajopt.control.feedforward import TrimmedFeedForward
from mhrtrajopt.control.loop import PDGains
from mhrtrajopt.control.shaping import check_levels, shape_scalar
from mhrtrajopt.control.spec import SensorSpec, Shaping, ShapingSpec
from mhrtrajopt.model.parameters import Robot
from mhrtrajopt.sim.compiled_policy import CascadeLaw
from mhrtrajopt.sim.policy import HybridState, Phase, describe_policy

if TYPE_CHECKING:
    from mhrtrajopt.control.apex import ApexRegulator
    from mhrtrajopt.sim.compiled_sampled import TickSpec

__all__ = [
    "FeedForward",
    "ReboundFeedForward",
    "NoFeedForward",
    "PlacementGains",
    "CascadeGains",
    "mix",
    "ControlEffort",
    "SampledCascadePD",
    "ContinuousCascadePD",
    "TiltReference",
]


@dataclass(frozen=True)
class PlacementGains:
    """Gains of the drop-phase touchdown-angle feedback ``theta_d = kx (x - x_ref) + kv vx``.

    Signed: which sign steers the next hop back depends on the robot and the
    feed-forward, so the design (:func:`mhrtrajopt.control.placement.tune_placement`)
    finds it.

    Parameters
    ----------
    kx : float
        Tilt per position error [rad/m].
    kv : float
        Tilt per horizontal speed [rad s/m].
    """

    kx: float
    kv: float

    def __post_init__(self) -> None:
        for name in ("kx", "kv"):
            value = getattr(self, name)
            if isinstance(value, (bool, np.bool_)) or not (isinstance(value, numbers.Real) and math.isfinite(value)):
                raise ValueError(f"PlacementGains.{name} = {value!r} is not allowed: it must be a finite real number "
                                 f"[{'rad/m' if name == 'kx' else 'rad s/m'}]")
            object.__setattr__(self, name, float(value))

    def scaled(self, factor: float) -> "PlacementGains":
        """Both gains times ``factor`` [-].

        Parameters
        ----------
        factor : float
            The scale [-].

        Returns
        -------
        PlacementGains
        """
        return PlacementGains(self.kx * factor, self.kv * factor)

    def tilt(self, x_error: float, vx: float) -> float:
        """The feedback's tilt command before saturation [rad].

        Parameters
        ----------
        x_error : float
            Horizontal position error ``x - x_ref`` [m].
        vx : float
            Horizontal speed [m/s].

        Returns
        -------
        float
            ``kx x_error + kv vx`` [rad].
        """
        return self.kx * x_error + self.kv * vx


@dataclass(frozen=True)
class CascadeGains:
    """Gains of the cascade.

    Parameters
    ----------
    attitude : PDGains
        ``kp`` [N/rad], ``kd`` [N s/rad].
    position : PDGains
        ``kp`` [rad/m], ``kd`` [rad s/m].
    placement : PlacementGains or None
        Drop-phase touchdown-angle feedback; ``None`` (the paper's
        controller) lands upright.
    """

    attitude: PDGains
    position: PDGains
    placement: PlacementGains | None = None

    def __post_init__(self) -> None:
        for name, kind in (("attitude", PDGains), ("position", PDGains)):
            if not isinstance(getattr(self, name), kind):
                raise TypeError(f"CascadeGains.{name} = {getattr(self, name)!r} is not allowed: it must be PDGains")
        if self.placement is not None and not isinstance(self.placement, PlacementGains):
            raise TypeError(f"CascadeGains.placement = {self.placement!r} is not allowed: it must be PlacementGains "
                            "or None")

    def scaled(self, factor: float) -> "CascadeGains":
        """Every gain times ``factor``.

        Parameters
        ----------
        factor : float
            The scale [-] (also applied to the placement feedback, if any).

        Returns
        -------
        CascadeGains
        """
        placement = self.placement.scaled(factor) if self.placement is not None else None
        return CascadeGains(self.attitude.scaled(factor), self.position.scaled(factor), placement)

    def with_placement(self, placement: PlacementGains | None) -> "CascadeGains":
        """The same loops with ``placement`` as the drop-phase feedback.

        Parameters
        ----------
        placement : PlacementGains or None
            The touchdown-angle feedback; None for none.

        Returns
        -------
        CascadeGains
        """
        return CascadeGains(self.attitude, self.position, placement)

    def to_dict(self) -> dict:

        """JSON-ready dictionary (degrees, dB and percent at this edge, SI otherwise)."""
        out = {"attitude": {"kp_n_per_rad": self.attitude.kp, "kd_n_s_per_rad": self.attitude.kd},
               "position": {"kp_rad_per_m": self.position.kp, "kd_rad_s_per_m": self.position.kd}}
        if self.placement is not None:
            out["placement"] = {"kx_rad_per_m": self.placement.kx, "kv_rad_s_per_m": self.placement.kv}
        return out


def mix(U1: float, U2: float, pair_max: float) -> tuple[float, float]:
    """Attitude-priority mixing: ``U2`` clipped to ``+-pair_max``, ``U1`` moved into ``[|U2|, 2 pair_max - |U2|]``.

    Parameters
    ----------
    U1 : float
        Commanded total thrust along the body axis [N].
    U2 : float
        Commanded differential thrust (``U2 d_motor`` is the torque) [N].
    pair_max : float
        Largest thrust of one motor pair [N].

    Returns
    -------
    tuple of float
        The mixed ``(U1, U2)`` [N].
    """
    U2 = min(max(U2, -pair_max), pair_max)
    a = abs(U2)
    return min(max(U1, a), 2.0 * pair_max - a), U2


def _feedforward(ff: FeedForward, phase: Phase, t: float) -> tuple[float, float]:
    out = ff(phase, t)
    try:
        U1, U2 = (float(v) for v in out)
    except (TypeError, ValueError):
        raise TypeError(f"the feed-forward must return (U1, U2) in newtons, got {out!r}") from None
    if not (math.isfinite(U1) and math.isfinite(U2)):
        raise ValueError(f"the feed-forward returned non-finite thrust ({U1!r}, {U2!r}) at {phase.value} t = {t:g} s")
    return U1, U2


@dataclass(frozen=True)
class TiltReference:
    """A quadratic tilt reference over the drop, ``theta(t) = r0 + r1 t + r2 t t`` [rad] (``t`` since the apex).

    The compiled simulator evaluates it in C with the same operations
    (:class:`~mhrtrajopt.sim.compiled_policy.CascadeLaw`); any other callable
    reference makes the continuous cascade run on the SciPy path.

    Parameters
    ----------
    r0 : float
        Tilt at the apex [rad].
    r1 : float
        Its rate [rad/s].
    r2 : float
        Its curvature [rad/s^2].
    """

    r0: float
    r1: float = 0.0
    r2: float = 0.0

    def __post_init__(self) -> None:
        for name in ("r0", "r1", "r2"):
            value = getattr(self, name)
            if isinstance(value, (bool, np.bool_)) or not (isinstance(value, numbers.Real) and math.isfinite(value)):
                raise ValueError(f"TiltReference.{name} = {value!r} is not allowed: it must be a finite real number")
            object.__setattr__(self, name, float(value))

    def __call__(self, t: float) -> float:
        return self.r0 + self.r1 * t + self.r2 * t * t


def _exact_profile_types() -> tuple[type, ...]:
    """The feed-forwards whose playback profiles are their own values to the bit (tested): constants, the optimum."""
    from mhrtrajopt.ocp.feedforward import OptimalFeedForward

    return NoFeedForward, ReboundFeedForward, OptimalFeedForward


class _Law:
    """The control law shared by the sampled and continuous policies."""

    def __init__(self, robot: Robot, gains: CascadeGains, shaping: ShapingSpec, feedforward: FeedForward,
                 x_ref: float, drop_reference: Callable[[float], float] | None = None):
        self.robot = robot
        self.drop_reference = drop_reference
        self.gains = gains
        self.shaping = shaping
        self.ff = feedforward
        self.x_ref = float(x_ref)
        self.pair_max = robot.thrust_max_per_pair
        self.S, self.R = shaping.levels(self.pair_max)
        check_levels(self.S, self.R)
        self._sqrt = shaping.kind is Shaping.SQRT
        self.last_pd = 0.0  # linear PD output of the last command [N] (0 in stance)
        self.last_shaped = 0.0  # its shaped value [N]

    def command(self, phase: Phase, t: float, theta: float, omega: float, x: float, vx: float) -> tuple[float, float]:
        U1_ff, U2_ff = _feedforward(self.ff, phase, t)
        if phase is Phase.STANCE:
            self.last_pd = self.last_shaped = 0.0
            return mix(U1_ff, U2_ff, self.pair_max)
        theta_d = 0.0
        if phase is Phase.DROP:
            if self.drop_reference is not None:
                theta_d = float(self.drop_reference(t))
            if self.gains.placement is not None:
                theta_d += self.gains.placement.tilt(x - self.x_ref, vx)
            theta_d = min(max(theta_d, -self.shaping.max_tilt), self.shaping.max_tilt)
        elif phase is Phase.REBOUND:
            p = self.gains.position
            u_x = p.kp * (self.x_ref - x) - p.kd * vx
            theta_d = -min(max(u_x, -self.shaping.max_tilt), self.shaping.max_tilt)
        a = self.gains.attitude
        v_lin = a.kp * (theta_d - theta) - a.kd * omega
        v = shape_scalar(v_lin, self.S, self.R, self._sqrt)
        self.last_pd, self.last_shaped = v_lin, v
        return mix(U1_ff, U2_ff - v, self.pair_max)

    def compiled(self, phase: Phase) -> CascadeLaw | None:
        """This law in ``phase`` as the compiled simulator evaluates it (None: not in that form)."""
        from mhrtrajopt.control.playback import playback_profiles

        ref = self.drop_reference
        if ref is not None and type(ref) is not TiltReference:
            return None
        # a trimmed schedule and a timed burst as their own arithmetic: their profiles equal them to rounding
        # only (~5e-15 N), which moves a feedback loop's step sequence and so its results by ~rtol
        ff, trim = self.ff, None
        if type(ff) is TrimmedFeedForward:
            trim = (float(ff.scale), float(ff.U1_max), float(ff.delta_U1) if phase is Phase.REBOUND else None)
            ff = ff.base
        if type(ff) is not TimedReboundFeedForward and type(ff) not in _exact_profile_types():
            return None  # its profile (if any) equals it to rounding only: the SciPy path / Python ticks run
        profiles = playback_profiles(ff)
        if profiles is None:
            return None
        mode = {Phase.STANCE: "feedforward", Phase.DROP: "drop", Phase.REBOUND: "rebound"}[phase]
        placement = self.gains.placement
        burst = None
        if type(ff) is TimedReboundFeedForward and phase is Phase.REBOUND:
            burst = (float(ff.U1), float(ff.on_time), float(ff.period))
        return CascadeLaw(
            mode=mode, attitude=(self.gains.attitude.kp, self.gains.attitude.kd),
            position=(self.gains.position.kp, self.gains.position.kd),
            placement=None if placement is None else (placement.kx, placement.kv),
            reference=None if ref is None else (ref.r0, ref.r1, ref.r2), x_ref=self.x_ref,
            max_tilt=float(self.shaping.max_tilt), saturation=float(self.S), output_range=float(self.R),
            sqrt=self._sqrt, pair_max=float(self.pair_max), feedforward=profiles[phase.value], burst=burst,
            trim=trim)

    def describe(self) -> dict:
        """Inputs of this object for result files."""
        return {
            "controller": "cascade PD", "gains": self.gains.to_dict(), "shaping": self.shaping.kind.value,
            "saturation_n": self.S, "output_range_n": self.R, "max_tilt_deg": math.degrees(self.shaping.max_tilt),
            "x_ref_m": self.x_ref, "drop_reference": self.drop_reference is not None,
            "feedforward": describe_policy(self.ff, key="kind"),
        }


class ContinuousCascadePD:
    """The cascade law on the true state in continuous time (ideal sensors, no sampling).

    Parameters
    ----------
    robot : Robot
    gains : CascadeGains
    shaping : ShapingSpec
    feedforward : FeedForward
    x_ref : float
        Horizontal position to hold [m].
    drop_reference : callable, optional
        Tilt reference over the drop, ``t_since_apex [s] -> theta [rad]``
        (default: upright); the placement feedback adds to it.
    """

    def __init__(self, robot: Robot, gains: CascadeGains, shaping: ShapingSpec | None = None,
                 feedforward: FeedForward | None = None, *, x_ref: float = 0.0,
                 drop_reference: Callable[[float], float] | None = None):
        self._law = _Law(robot, gains, shaping or ShapingSpec(), feedforward or NoFeedForward(), x_ref,
                         drop_reference)

    def __call__(self, phase: Phase, t: float, state: HybridState) -> tuple[float, float]:
        return self._law.command(phase, t, state.theta, state.omega, state.x, state.vx)

    def cascade_law(self, phase: Phase) -> CascadeLaw | None:
        """The law in ``phase`` for the compiled simulator, or None (the SciPy path runs).

        It exists when the feed-forward is one whose profile is its own value to
        the bit (no feed-forward, C1, the optimum), the timed burst (C3), or a
        trim of one of these, and the drop reference is None or a
        :class:`TiltReference`; C then evaluates the law with the operations of
        ``__call__`` in the same order.

        Parameters
        ----------
        phase : Phase
            The hop phase.

        Returns
        -------
        CascadeLaw or None
        """
        return self._law.compiled(phase)

    def describe(self) -> dict:
        """Inputs of this policy for result files."""
        return {**self._law.describe(), "sampling": "continuous, ideal sensors"}


@dataclass
class ControlEffort:
    """What the digital controller commanded over a run (control ticks in drop and rebound only).

    Attributes
    ----------
    ticks : int
        Control ticks counted [-].
    pd_sum_sq, pd_max : float
        Sum of squares and largest magnitude of the linear PD output [N^2], [N].
    shaped_sum_sq : float
        Sum of squares of the shaped differential thrust [N^2].
    pd_values : list of float
        Every linear PD output [N] (for amplitude statistics).
    """

    ticks: int = 0
    pd_sum_sq: float = 0.0
    pd_max: float = 0.0
    shaped_sum_sq: float = 0.0
    pd_values: list = None  # type: ignore[assignment]

    def __post_init__(self) -> None:
        if self.pd_values is None:
            self.pd_values = []

    def add(self, pd: float, shaped: float) -> None:
        """Count one tick.

        Parameters
        ----------
        pd : float
            The tick's linear PD output [N].
        shaped : float
            The tick's shaped differential thrust [N].
        """
        self.ticks += 1
        self.pd_sum_sq += pd * pd
        self.pd_max = max(self.pd_max, abs(pd))
        self.shaped_sum_sq += shaped * shaped
        self.pd_values.append(pd)

    @property
    def pd_rms(self) -> float:
        """RMS linear PD output [N]."""
        return math.sqrt(self.pd_sum_sq / self.ticks) if self.ticks else math.nan

    @property
    def shaped_rms(self) -> float:
        """RMS shaped differential thrust [N]."""
        return math.sqrt(self.shaped_sum_sq / self.ticks) if self.ticks else math.nan


#: what a control tick runs: a subclass that changes any of these is ticked by Python (tick_spec gives None)
_TICK_METHODS = ("sample", "_read_sensors", "_gauss", "held_command", "__call__", "measured_apex")


class SampledCascadePD:
    """The digital cascade controller with sensor models (see the module docstring).

    Parameters
    ----------
    robot : Robot
    gains : CascadeGains
    sensors : SensorSpec
    shaping : ShapingSpec
    feedforward : FeedForward
        ``(phase, t) -> (U1, U2)`` [N], sampled at the control ticks (the
        first hop's, when ``apex_loop`` is given).
    x_ref : float
        Horizontal position to hold [m].
    seed : int
        Seed of the sensor noise.
    noise : bool
        Add the sensor noise of ``sensors``.
    drop_reference : callable, optional
        Tilt reference over the drop, ``t_since_apex [s] -> theta [rad]``.
    apex_loop : ApexRegulator, optional
        Hop-level apex-height loop: at every apex (drop start) it turns the
        measured apex height into the feed-forward of the hop (and, if its
        design has one per command, sets the touchdown-angle feedback of the
        commanded height).
    """

    def __init__(self, robot: Robot, gains: CascadeGains, sensors: SensorSpec | None = None,
                 shaping: ShapingSpec | None = None, feedforward: FeedForward | None = None, *, x_ref: float = 0.0,
                 seed: int = 0, noise: bool = True, drop_reference: Callable[[float], float] | None = None,
                 apex_loop: "ApexRegulator | None" = None):
        self.sensors = sensors or SensorSpec()
        self._law = _Law(robot, gains, shaping or ShapingSpec(), feedforward or NoFeedForward(), x_ref,
                         drop_reference)
        self.sample_period = self.sensors.period
        self.apex_loop = apex_loop
        self.effort = ControlEffort()
        self._l_f0 = robot.l_f0
        self._rng = np.random.default_rng(seed)
        self._z, self._z_at = np.zeros(0), 0  # the generator's standard normals, drawn in blocks (noise_window)
        self._noise = bool(noise)
        self._seed = int(seed)
        s = self.sensors
        depth = max(s.pitch_latency_ticks, s.mocap_latency_ticks) + 2
        self._theta_hist: deque[float] = deque(maxlen=depth)
        self._x_hist: deque[tuple[float, float]] = deque(maxlen=depth)
        self._gyro_hist: deque[float] = deque(maxlen=depth)
        self._tick = -1
        self._theta_est = 0.0
        self._omega_meas = 0.0
        self._x_meas: float | None = None
        self._y_meas = 0.0
        self._vx_est = 0.0
        self._queue: deque[tuple[float, float]] = deque([(0.0, 0.0)] * s.actuator_delay_ticks)
        self._held = (0.0, 0.0)
        self._initialised = False

    # ---- sensors ----------------------------------------------------------
    def _gauss(self, std: float) -> float:
        """``Generator.normal(0.0, std)`` as ``0.0 + std z`` on the generator's stream of standard normals."""
        if not (self._noise and std > 0):
            return 0.0
        if self._z_at >= self._z.size:
            self.noise_window(1)
        z = self._z[self._z_at]
        self._z_at += 1
        return 0.0 + std * float(z)

    def noise_window(self, n: int) -> tuple[np.ndarray, int]:
        """The stream of standard normals with at least ``n`` unread from the returned index.

        Drawn from the seeded generator in blocks; ``Generator.normal(0, std)`` is ``0.0 + std z`` on this
        stream, draw for draw, so the C ticks (:mod:`mhrtrajopt.sim.compiled_sampled`) and ``_gauss`` use
        the same noise.

        Parameters
        ----------
        n : int
            Normals needed [-].

        Returns
        -------
        tuple of (ndarray, int)
            The buffer and the index of its first unread value.
        """
        left = self._z.size - self._z_at
        if left < n:
            self._z = np.concatenate([self._z[self._z_at:], self._rng.standard_normal(max(n - left, 4096))])
            self._z_at = 0
        return self._z, self._z_at

    # ---- the ticks in C (mhrtrajopt.sim.compiled_sampled) -------------------
    def tick_spec(self, phase: Phase) -> "TickSpec | None":
        """The controller in ``phase`` as the compiled simulator ticks it, or None (Python ticks it).

        Asked after the phase-start sample (so an apex loop's feed-forward of the hop is in it).

        Parameters
        ----------
        phase : Phase
            The hop phase.

        Returns
        -------
        TickSpec or None
        """
        from mhrtrajopt.sim.compiled_sampled import TickSpec

        cls = type(self)
        if any(getattr(cls, m) is not getattr(SampledCascadePD, m) for m in _TICK_METHODS) or not self._initialised:
            return None  # a subclass that changes what a tick does is not trusted
        s = self.sensors
        if self.sample_period != s.period:  # the tick clock is the sensors' period (C uses one period for both)
            return None
        law = self._law.compiled(phase)
        if law is None:
            return None
        spec = TickSpec(law=law, period=float(s.period), dead_reckoning=bool(s.dead_reckoning),
                        pitch_every=int(s.pitch_reading_ticks), pitch_latency=int(s.pitch_latency_ticks),
                        mocap_every=int(s.mocap_ticks), mocap_latency=int(s.mocap_latency_ticks),
                        depth=int(self._theta_hist.maxlen), delay=len(self._queue), noise=self._noise,
                        gyro_std=float(s.gyro_noise), orientation_std=float(s.orientation_noise),
                        mocap_std=float(s.mocap_noise))
        return spec if spec.fits() else None

    def tick_state(self) -> np.ndarray:
        """The controller's state in the layout of :data:`mhrtrajopt.sim.compiled_sampled.STATE_SIZE`.

        Returns
        -------
        ndarray
        """
        from mhrtrajopt.sim.compiled_sampled import HEADER, MAX_DELAY, MAX_HISTORY, STATE_SIZE

        e = self.effort
        out = np.zeros(STATE_SIZE)
        out[:HEADER] = (self._tick, self._theta_est, self._omega_meas, self._x_meas, self._y_meas, self._vx_est,
                        len(self._theta_hist), len(self._queue), self._held[0], self._held[1], e.ticks,
                        e.pd_sum_sq, e.pd_max, e.shaped_sum_sq)
        n = len(self._theta_hist)
        h = HEADER
        out[h:h + n] = self._theta_hist
        out[h + MAX_HISTORY:h + MAX_HISTORY + n] = [xy[0] for xy in self._x_hist]
        out[h + 2 * MAX_HISTORY:h + 2 * MAX_HISTORY + n] = [xy[1] for xy in self._x_hist]
        out[h + 3 * MAX_HISTORY:h + 3 * MAX_HISTORY + n] = self._gyro_hist
        q = h + 4 * MAX_HISTORY
        for i, (u1, u2) in enumerate(self._queue):
            out[q + 2 * i], out[q + 2 * i + 1] = u1, u2
        assert len(self._queue) <= MAX_DELAY
        return out

    def tick_update(self, state: np.ndarray, noise_at: int, pd_values: np.ndarray) -> None:
        """Take the state, the noise position and the ticks' PD outputs back after C ticked.

        Parameters
        ----------
        state : ndarray
            The state (:meth:`tick_state`'s layout) after the ticks.
        noise_at : int
            The index of the first unread normal of the stream (:meth:`noise_window`).
        pd_values : ndarray
            The linear PD outputs of the drop and rebound ticks, in order [N].
        """
        from mhrtrajopt.sim.compiled_sampled import HEADER, MAX_HISTORY

        v = state.tolist()
        self._tick = int(v[0])
        self._theta_est, self._omega_meas, self._x_meas, self._y_meas, self._vx_est = v[1:6]
        n, nq = int(v[6]), int(v[7])
        self._held = (v[8], v[9])
        e = self.effort
        e.ticks, e.pd_sum_sq, e.pd_max, e.shaped_sum_sq = int(v[10]), v[11], v[12], v[13]
        e.pd_values.extend(pd_values.tolist())
        h = HEADER
        self._theta_hist.clear()
        self._theta_hist.extend(v[h:h + n])
        self._x_hist.clear()
        self._x_hist.extend(zip(v[h + MAX_HISTORY:h + MAX_HISTORY + n], v[h + 2 * MAX_HISTORY:h + 2 * MAX_HISTORY + n]))
        self._gyro_hist.clear()
        self._gyro_hist.extend(v[h + 3 * MAX_HISTORY:h + 3 * MAX_HISTORY + n])
        q = h + 4 * MAX_HISTORY
        self._queue.clear()
        self._queue.extend((v[q + 2 * i], v[q + 2 * i + 1]) for i in range(nq))
        self._z_at = int(noise_at)

    def _read_sensors(self, state: HybridState) -> None:
        s, T = self.sensors, self.sensors.period
        self._tick += 1
        self._theta_hist.append(state.theta)
        self._x_hist.append((state.x, state.y))
        gyro = state.omega + self._gauss(s.gyro_noise)
        self._gyro_hist.append(gyro)
        self._omega_meas = gyro
        if not self._initialised:  # sensors start settled on the first state
            self._theta_est = state.theta + self._gauss(s.orientation_noise)
            self._x_meas = state.x + self._gauss(s.mocap_noise)
            self._y_meas = state.y + self._gauss(s.mocap_noise)
            self._initialised = True
            return
        if s.dead_reckoning:
            self._theta_est += T * gyro
        if self._tick % s.pitch_reading_ticks == 0:
            lag = min(s.pitch_latency_ticks, len(self._theta_hist) - 1)
            reading = self._theta_hist[-1 - lag] + self._gauss(s.orientation_noise)
            if s.dead_reckoning and lag:  # re-integrate the gyro from the reading's time to now
                reading += T * sum(list(self._gyro_hist)[len(self._gyro_hist) - lag:])
            self._theta_est = reading
        if self._tick % s.mocap_ticks == 0:
            lag = min(s.mocap_latency_ticks, len(self._x_hist) - 1)
            x_true, y_true = self._x_hist[-1 - lag]
            x_new = x_true + self._gauss(s.mocap_noise)
            self._vx_est = (x_new - self._x_meas) / (s.mocap_ticks * T)
            self._x_meas = x_new
            self._y_meas = y_true + self._gauss(s.mocap_noise)

    @property
    def measured_apex(self) -> float:
        """Foot clearance from the latest motion-capture height and the pitch estimate [m]."""
        return self._y_meas - self._l_f0 * math.cos(self._theta_est)

    # ---- policy protocol --------------------------------------------------
    def sample(self, phase: Phase, t: float, state: HybridState) -> None:
        """Controller tick (``t > 0``) or phase start (``t == 0``): update the held command.

        On a tick the sensors are read; at the start of a drop the apex loop (if any) sets the hop's
        feed-forward and touchdown-angle feedback; the command reaches the motors after the actuator delay.

        Parameters
        ----------
        phase : Phase
            The current phase.
        t : float
            Time since the phase started [s].
        state : HybridState
            The robot's mechanical state (what the sensors measure).
        """
        tick = t > 0.0 or not self._initialised
        if tick:
            self._read_sensors(state)
        if phase is Phase.DROP and t == 0.0 and self.apex_loop is not None:
            self._law.ff, placement = self.apex_loop.next_hop(self.measured_apex)
            if placement is not None:
                self._law.gains = self._law.gains.with_placement(placement)
        cmd = self._law.command(phase, t, self._theta_est, self._omega_meas, self._x_meas, self._vx_est)
        if tick and phase is not Phase.STANCE:
            self.effort.add(self._law.last_pd, self._law.last_shaped)
        if not self._queue:
            self._held = cmd
        elif tick:  # the motors get the command of actuator_delay_ticks ago
            self._queue.append(cmd)
            self._held = self._queue.popleft()
        else:  # a phase start between ticks: the newest queued command becomes this phase's
            self._queue[-1] = cmd

    def held_command(self) -> tuple[float, float]:
        """The command ``(U1, U2)`` [N] held since the last sample (what ``__call__`` returns).

        Declares to the simulator that the command is constant between samples, so the compiled
        integrator can run each sample interval in C (:func:`mhrtrajopt.sim.compiled_policy.holds_command`).

        Returns
        -------
        tuple of float
        """
        return self._held

    def __call__(self, phase: Phase, t: float, state: HybridState) -> tuple[float, float]:
        return self._held

    def describe(self) -> dict:
        """Inputs of this policy for result files."""
        s = self.sensors
        out = {**self._law.describe(), "sampling": {
            "control_rate_hz": s.control_rate, "orientation_source": s.orientation_source.value,
            "orientation_rate_hz": s.orientation_rate, "orientation_latency_s": s.orientation_latency,
            "dead_reckoning": s.dead_reckoning, "mocap_rate_hz": s.mocap_rate, "mocap_latency_s": s.mocap_latency,
            "actuator_delay_s": s.actuator_delay, "noise": self._noise, "seed": self._seed}}
        if self.apex_loop is not None:
            out["apex_loop"] = self.apex_loop.describe()
        return out
