"""The control specification: sensors, loop requirements, shaping, hop-level regulation, verification, robustness.

Everything inside is SI (rad, rad/s, s, N, fractions). The TOML file (see
``problems/control/default_spec.toml``) uses keys that carry their unit
(``phase_margin_deg``, ``overshoot_pct``, ``gain_margin_db``, ``mocap_latency_s``);
:mod:`mhrtrajopt.control.spec_file` converts them at the edge, strictly
(booleans must be TOML booleans, numbers TOML numbers).

Defaults and where they come from
---------------------------------
* Rates: the paper's control section (1 kHz loop and MPU6050 gyro, 200 Hz
  WT901 orientation sensor dead-reckoned with the gyro in between, 100 Hz
  motion capture sent by radio). R2 of the paper takes its orientation from
  the motion capture (``orientation_source = "mocap"``).
* ``mocap_latency = 10 ms``: an assumption (motion-capture processing plus the
  nRF24L01 radio link; the paper gives no figure).
* ``orientation_latency = 0``, ``actuator_delay = 0``: assumptions (no figure published).
* Noise: 0.1 deg orientation, 0.2 deg/s gyro per sample, 0.5 mm motion
  capture (assumptions, typical data-sheet orders of magnitude).
* Loop requirements: attitude settling well inside the 0.456 s drop from 1 m
  (model contract, passive hop) and the ~0.3-0.45 s rebound; the position
  loop is slower (it acts in rebound only, over several hops).
* Shaping: linear by default. The paper's signed square root cannot meet the
  attitude requirements with any PD gains (its describing-function gain
  spans a factor ``sqrt(A_max / A_min)`` over the PD-output amplitudes that
  occur, whatever ``S`` and ``R``; measured in ``results/control/``); it stays
  available as ``kind = "sqrt"``.
* Touchdown tolerance 2 deg: the impact map (paper's Fig. 5 analysis) throws
  a fast-growing share of the energy sideways beyond a few degrees.
* Mission criteria (mean apex within 3 %, no hop below 90 %, drift 0.25 m, a
  command change settled within 4 hops): the issue that asked for them.
* Robustness set: the motor-lag range of this motor class (15-50 ms, see
  ``DEFAULT_PROVENANCE``), 10 ms of extra command delay, +-20 % mass and
  inertia, both orientation sources.
"""

from __future__ import annotations

import dataclasses
import enum
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

from mhrtrajopt.errors import SpecificationError
from mhrtrajopt.options import parse_choice

__all__ = [
    "Shaping",
    "OrientationSource",
    "FeedForwardKind",
    "SensorSpec",
    "LoopSpec",
    "ShapingSpec",
    "RegulationSpec",
    "VerificationSpec",
    "RobustnessSpec",
    "ControlSpec",
    "SpecificationError",
    "default_spec",
]


class Shaping(str, enum.Enum):
    """Output shaping of the attitude PD (saturate, normalise, then ...)."""

    LINEAR = "linear"  #: no further shaping (the default)
    SQRT = "sqrt"  #: signed square root (the paper's)

    @classmethod
    def parse(cls, value: "str | Shaping") -> "Shaping":
        """The shaping named ``value``; an error lists the valid names.

        Parameters
        ----------
        value : str or Shaping
            A member or its value (``"linear"`` or ``"sqrt"``).

        Returns
        -------
        Shaping

        Raises
        ------
        InvalidInput
            ``value`` names no member.
        """
        return parse_choice(cls, value, "unknown shaping")


class OrientationSource(str, enum.Enum):
    """Where the pitch reading comes from (the gyro always gives the rate)."""

    IMU = "imu"  #: on-board orientation sensor at ``orientation_rate`` (the paper's R1)
    MOCAP = "mocap"  #: motion capture at ``mocap_rate``, ``mocap_latency`` old (the paper's R2)

    @classmethod
    def parse(cls, value: "str | OrientationSource") -> "OrientationSource":
        """The source named ``value``; an error lists the valid names.

        Parameters
        ----------
        value : str or OrientationSource
            A member or its value (``"imu"`` or ``"mocap"``).

        Returns
        -------
        OrientationSource

        Raises
        ------
        InvalidInput
            ``value`` names no member.
        """
        return parse_choice(cls, value, "unknown orientation source")


class FeedForwardKind(str, enum.Enum):
    """The energy-input schedules the closed loop is verified on."""

    C1 = "C1"  #: constant rebound thrust up to apex (knob: alpha_p)
    C3 = "C3"  #: a timed rebound burst (knob: its on-time)
    OPTIMAL = "optimal"  #: the optimiser's periodic schedule (knob: a rebound thrust trim)

    @classmethod
    def parse(cls, value: "str | FeedForwardKind") -> "FeedForwardKind":
        """The kind named ``value``; an error lists the valid names.

        Parameters
        ----------
        value : str or FeedForwardKind
            A member or its value (``"C1"``, ``"C3"``, ``"optimal"``).

        Returns
        -------
        FeedForwardKind

        Raises
        ------
        InvalidInput
            ``value`` names no member.
        """
        return parse_choice(cls, value, "unknown feed-forward")


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def _check_positive(owner: str, name: str, value: float, *, allow_zero: bool = False) -> None:
    ok = _is_number(value) and (value >= 0.0 if allow_zero else value > 0.0)
    if not ok:
        need = ">= 0" if allow_zero else "> 0"
        raise SpecificationError(f"{owner}.{name} = {value!r} is not allowed: it must be a finite number {need}")


def _check_fraction(owner: str, name: str, value: float, *, lo_open: bool = True) -> None:
    if not (_is_number(value) and (0.0 < value if lo_open else 0.0 <= value) and value <= 1.0):
        raise SpecificationError(f"{owner}.{name} = {value!r} is not allowed: it must lie in "
                                 f"{'(' if lo_open else '['}0, 1]")


def _check_int(owner: str, name: str, value: int, lo: int) -> None:
    if isinstance(value, bool) or not isinstance(value, int) or value < lo:
        raise SpecificationError(f"{owner}.{name} = {value!r} is not allowed: it must be an integer >= {lo}")


def _check_bool(owner: str, name: str, value: bool) -> None:
    if not isinstance(value, bool):
        raise SpecificationError(f"{owner}.{name} = {value!r} is not allowed: it must be true or false")


def _ticks(owner: str, name: str, interval: float, period: float) -> int:
    n = interval / period
    if abs(n - round(n)) > 1e-6 * max(1.0, n):
        raise SpecificationError(f"{owner}.{name} = {interval!r} s is not allowed: it must be a whole number of "
                                 f"control periods ({period:g} s)")
    return int(round(n))


@dataclass(frozen=True)
class SensorSpec:
    """Sensors and the digital loop.

    Parameters
    ----------
    control_rate : float
        Control loop (and gyro) rate [Hz].
    orientation_rate : float
        On-board orientation sensor rate [Hz]; a whole divisor of ``control_rate``.
    orientation_latency : float
        Age of an on-board orientation reading when it arrives [s] (whole control periods).
    dead_reckoning : bool
        Integrate the gyro between orientation readings, from each reading's
        capture time (else hold the last reading).
    mocap_rate : float
        Motion-capture rate [Hz]; a whole divisor of ``control_rate``.
    mocap_latency : float
        Age of a motion-capture frame when it arrives (processing and radio) [s].
    orientation_noise : float
        Standard deviation of an orientation reading (either source) [rad].
    gyro_noise : float
        Standard deviation of a gyro reading [rad/s].
    mocap_noise : float
        Standard deviation of a motion-capture position [m].
    motor_lag : bool
        Include the robot's motor lag ``tau_motor`` in the linear models.
    orientation_source : OrientationSource
        ``imu`` (the on-board sensor) or ``mocap`` (the motion capture's frames).
    actuator_delay : float
        Delay from a command to the motors (computation, ESC) [s] (whole control periods).
    """

    control_rate: float = 1000.0
    orientation_rate: float = 200.0
    orientation_latency: float = 0.0
    dead_reckoning: bool = True
    mocap_rate: float = 100.0
    mocap_latency: float = 0.010
    orientation_noise: float = math.radians(0.1)
    gyro_noise: float = math.radians(0.2)
    mocap_noise: float = 0.0005
    motor_lag: bool = True
    orientation_source: OrientationSource = OrientationSource.IMU
    actuator_delay: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "orientation_source", OrientationSource.parse(self.orientation_source))
        for name in ("control_rate", "orientation_rate", "mocap_rate"):
            _check_positive("sensors", name, getattr(self, name))
        for name in ("orientation_latency", "mocap_latency", "orientation_noise", "gyro_noise", "mocap_noise",
                     "actuator_delay"):
            _check_positive("sensors", name, getattr(self, name), allow_zero=True)
        for name in ("dead_reckoning", "motor_lag"):
            _check_bool("sensors", name, getattr(self, name))
        for name in ("orientation_rate", "mocap_rate"):
            rate = getattr(self, name)
            if rate > self.control_rate:
                raise SpecificationError(f"sensors.{name} = {rate:g} Hz is not allowed: it must not exceed "
                                         f"control_rate = {self.control_rate:g} Hz")
            ratio = self.control_rate / rate
            if abs(ratio - round(ratio)) > 1e-6 * ratio:
                raise SpecificationError(f"sensors.{name} = {rate:g} Hz is not allowed: control_rate / {name} = "
                                         f"{ratio:.6g} must be a whole number")
        for name in ("orientation_latency", "mocap_latency", "actuator_delay"):
            _ticks("sensors", name, getattr(self, name), self.period)

    @property
    def period(self) -> float:
        """Control period [s]."""
        return 1.0 / self.control_rate

    @property
    def orientation_ticks(self) -> int:
        """Control periods per on-board orientation reading [-]."""
        return int(round(self.control_rate / self.orientation_rate))

    @property
    def mocap_ticks(self) -> int:
        """Control periods per motion-capture frame [-]."""
        return int(round(self.control_rate / self.mocap_rate))

    @property
    def orientation_latency_ticks(self) -> int:
        """On-board orientation latency in control periods [-]."""
        return int(round(self.orientation_latency * self.control_rate))

    @property
    def mocap_latency_ticks(self) -> int:
        """Motion-capture latency in control periods [-]."""
        return int(round(self.mocap_latency * self.control_rate))

    @property
    def actuator_delay_ticks(self) -> int:
        """Command delay in control periods [-]."""
        return int(round(self.actuator_delay * self.control_rate))

    @property
    def pitch_reading_ticks(self) -> int:
        """Control periods per pitch reading of the chosen source [-]."""
        return self.orientation_ticks if self.orientation_source is OrientationSource.IMU else self.mocap_ticks

    @property
    def pitch_latency_ticks(self) -> int:
        """Age of a pitch reading of the chosen source in control periods [-]."""
        if self.orientation_source is OrientationSource.IMU:
            return self.orientation_latency_ticks
        return self.mocap_latency_ticks

    def replace(self, **changes: Any) -> "SensorSpec":
        """A copy with some fields changed (validated).

        Parameters
        ----------
        **changes : Any
            New values by field name [SI].

        Returns
        -------
        SensorSpec

        Raises
        ------
        SpecificationError
            A new value is invalid.
        """
        return dataclasses.replace(self, **changes)


@dataclass(frozen=True)
class LoopSpec:
    """Requirements on one PD loop (python-control's margins and step metrics).

    Parameters
    ----------
    phase_margin : float
        Smallest phase margin [rad].
    gain_margin : float
        Smallest gain margin [-] (a ratio, > 1).
    crossover_min, crossover_max : float
        Allowed range of the gain-crossover frequency [rad/s].
    overshoot_max : float
        Largest step overshoot [-] (0.1 = 10 %).
    settling_time_max : float
        Longest 2 % settling time of the step response [s].
    """

    phase_margin: float
    gain_margin: float
    crossover_min: float
    crossover_max: float
    overshoot_max: float
    settling_time_max: float
    name: str = field(default="loop", compare=False)

    def validate(self, owner: str) -> None:
        """Raise SpecificationError naming the bad field.

        Parameters
        ----------
        owner : str
            The section the loop belongs to (e.g. ``"attitude"``), for the message.

        Raises
        ------
        SpecificationError
            A field is not positive, the phase margin is not below 90 deg, the gain margin is not above
            1, or the crossover range is empty.
        """
        for name in ("phase_margin", "crossover_min", "crossover_max", "settling_time_max"):
            _check_positive(owner, name, getattr(self, name))
        _check_positive(owner, "overshoot_max", self.overshoot_max, allow_zero=True)
        if not self.phase_margin < math.pi / 2:
            raise SpecificationError(f"{owner}.phase_margin = {math.degrees(self.phase_margin):.4g} deg is not "
                                     "allowed: a PD on a double integrator gives less than 90 deg")
        _check_positive(owner, "gain_margin", self.gain_margin)
        if not self.gain_margin > 1.0:
            raise SpecificationError(f"{owner}.gain_margin = {self.gain_margin!r} is not allowed: it must be > 1 "
                                     "(> 0 dB)")
        if not self.crossover_min < self.crossover_max:
            raise SpecificationError(f"{owner}.crossover_min = {self.crossover_min:g} rad/s must be below "
                                     f"crossover_max = {self.crossover_max:g} rad/s")

    def __post_init__(self) -> None:
        self.validate(self.name)


@dataclass(frozen=True)
class ShapingSpec:
    """Output path of the attitude PD.

    Parameters
    ----------
    kind : Shaping
        ``linear`` (default) or ``sqrt`` (the paper's signed square root).
    saturation : float or None
        Level at which the linear PD output is saturated and by which it is
        normalised to [-1, 1] [N]; ``None`` takes the robot's differential
        thrust range ``F_pair_max``.
    max_tilt : float
        Saturation of the tilt the position cascade asks for [rad].
    """

    kind: Shaping = Shaping.LINEAR
    saturation: float | None = None
    max_tilt: float = math.radians(10.0)

    def __post_init__(self) -> None:
        object.__setattr__(self, "kind", Shaping.parse(self.kind))
        if self.saturation is not None:
            _check_positive("shaping", "saturation", self.saturation)
        _check_positive("shaping", "max_tilt", self.max_tilt)
        if not self.max_tilt < math.pi / 4:
            raise SpecificationError(f"shaping.max_tilt = {math.degrees(self.max_tilt):.4g} deg is not allowed: "
                                     "it must stay below 45 deg")

    def levels(self, pair_max: float) -> tuple[float, float]:
        """Saturation ``S`` and output range ``R`` [N] for a robot whose motor pair gives ``pair_max`` [N].

        Parameters
        ----------
        pair_max : float
            Largest thrust of one motor pair [N] (the saturation too when none is set).

        Returns
        -------
        tuple of float
            ``(S, R)`` [N].
        """
        return (self.saturation if self.saturation is not None else pair_max), pair_max

    def linear(self) -> "ShapingSpec":
        """The same output path without the square root (a differentiable law for return maps)."""
        return dataclasses.replace(self, kind=Shaping.LINEAR)


@dataclass(frozen=True)
class RegulationSpec:
    """Hop-level loops: the apex height and the position over hops.

    Parameters
    ----------
    enabled : bool
        Regulate the apex height (measured apex -> next hop's energy knob);
        ``False`` flies the feed-forward at its nominal knob (the paper).
    apex_pole : float
        Both closed-loop poles of the hop-level apex-height loop [-] (0 is
        deadbeat; larger is gentler on noise and model error), in [0, 1).
    integral : bool
        Integral action on the apex error (removes the height the control
        corrections cost; without it only a proportional gain, pole ``apex_pole``).
    hops_to_settle_max : int
        Largest number of hops the hop-level map of the real loop (every
        mode: position, tilt, height, integrator) may need to shrink a
        perturbation to 2 % [-].
    placement : bool
        Design the drop-phase touchdown-angle feedback for every feed-forward
        (else only for the optimal schedule, as before).
    """

    enabled: bool = True
    apex_pole: float = 0.3
    integral: bool = True
    hops_to_settle_max: int = 12
    placement: bool = True

    def __post_init__(self) -> None:
        for name in ("enabled", "integral", "placement"):
            _check_bool("regulation", name, getattr(self, name))
        if not (_is_number(self.apex_pole) and 0.0 <= self.apex_pole < 1.0):
            raise SpecificationError(f"regulation.apex_pole = {self.apex_pole!r} is not allowed: it must lie in "
                                     "[0, 1) (a stable hop-level pole)")
        _check_int("regulation", "hops_to_settle_max", self.hops_to_settle_max, 1)


@dataclass(frozen=True)
class VerificationSpec:
    """Closed-loop Monte Carlo in the hybrid simulator and its pass criteria.

    Parameters
    ----------
    drop_height : float
        Commanded apex foot clearance of the vertical hopping [m].
    hops : int
        Number of hops [-].
    seed : int
        Seed of the disturbances and the sensor noise.
    theta_disturbance, omega_disturbance, vx_disturbance : float
        Standard deviations of the random apex perturbations of pitch [rad],
        pitch rate [rad/s] and horizontal speed [m/s], drawn every hop.
    touchdown_tolerance : float
        Largest acceptable touchdown angle error [rad].
    required_fraction : float
        Share of hops that must land within the tolerance [-].
    alpha_p : float or None
        Feed-forward C1 rebound thrust-to-weight [-]; ``None`` finds the
        value that keeps the hop height.
    poor_gain_scale : float
        The deliberately poor gain set is every tuned gain times this [-].
    drift_tolerance : float
        Largest apex distance from the start [m] (a pass criterion; also
        the weight of the drift in the placement design).
    apex_tolerance : float
        Largest error of the mean apex height, relative to the command [-].
    apex_min_fraction : float
        No hop's apex may fall below this share of the command [-].
    energy_tolerance : float
        Largest excess of the mean rotor electrical energy per hop over the
        undisturbed hop of the same feed-forward at the command [-].
    feedforwards : tuple of FeedForwardKind
        Schedules the closed loop is verified on.
    c3_alpha_p : float
        Thrust-to-weight of the C3 burst [-] (the paper's R2 used 1.25).
    commands : tuple of float
        Apex command sequence of the command-tracking check [m] (empty: none).
    hops_per_command : int
        Hops flown at each command of the sequence [-].
    settle_hops : int
        Hops after a command change by which the apex must stay inside the band [-].
    settle_band : float
        Band around the command that counts as settled, relative [-].
    """

    drop_height: float = 1.0
    hops: int = 50
    seed: int = 1
    theta_disturbance: float = math.radians(3.0)
    omega_disturbance: float = 0.5
    vx_disturbance: float = 0.05
    touchdown_tolerance: float = math.radians(2.0)
    required_fraction: float = 0.95
    alpha_p: float | None = None
    poor_gain_scale: float = 0.1
    drift_tolerance: float = 0.25
    apex_tolerance: float = 0.03
    apex_min_fraction: float = 0.90
    energy_tolerance: float = 0.10
    feedforwards: tuple = (FeedForwardKind.C1, FeedForwardKind.C3, FeedForwardKind.OPTIMAL)
    c3_alpha_p: float = 1.25
    commands: tuple = (1.0, 2.0, 1.0)
    hops_per_command: int = 10
    settle_hops: int = 4
    settle_band: float = 0.05

    def __post_init__(self) -> None:
        owner = "verification"
        for name in ("drop_height", "drift_tolerance", "touchdown_tolerance", "poor_gain_scale", "c3_alpha_p"):
            _check_positive(owner, name, getattr(self, name))
        _check_int(owner, "hops", self.hops, 1)
        _check_int(owner, "seed", self.seed, 0)
        _check_int(owner, "hops_per_command", self.hops_per_command, 1)
        _check_int(owner, "settle_hops", self.settle_hops, 1)
        for name in ("theta_disturbance", "omega_disturbance", "vx_disturbance"):
            _check_positive(owner, name, getattr(self, name), allow_zero=True)
        for name in ("required_fraction", "apex_min_fraction", "apex_tolerance", "settle_band"):
            _check_fraction(owner, name, getattr(self, name))
        _check_positive(owner, "energy_tolerance", self.energy_tolerance, allow_zero=True)
        if self.alpha_p is not None:
            _check_positive(owner, "alpha_p", self.alpha_p)
        if isinstance(self.feedforwards, (str, bytes)) or not hasattr(self.feedforwards, "__iter__"):
            raise SpecificationError(f"verification.feedforwards = {self.feedforwards!r} is not allowed: it must be "
                                     f"a list of {', '.join(k.value for k in FeedForwardKind)}")
        kinds = tuple(FeedForwardKind.parse(k) for k in self.feedforwards)
        if not kinds or len(set(kinds)) != len(kinds):
            raise SpecificationError(f"verification.feedforwards = {[k.value for k in kinds]} is not allowed: it "
                                     "must name each feed-forward once, at least one")
        object.__setattr__(self, "feedforwards", kinds)
        if isinstance(self.commands, (str, bytes)) or not hasattr(self.commands, "__iter__"):
            raise SpecificationError(f"verification.commands = {self.commands!r} is not allowed: it must be a list "
                                     "of apex heights [m]")
        commands = tuple(self.commands)
        for h in commands:
            if not (_is_number(h) and h > 0):
                raise SpecificationError(f"verification.commands = {list(commands)!r} is not allowed: every "
                                         "command must be a finite height > 0 [m]")
        object.__setattr__(self, "commands", tuple(float(h) for h in commands))


@dataclass(frozen=True)
class RobustnessSpec:
    """The set of plants the design must hold on (and is reported over).

    Parameters
    ----------
    motor_lag : tuple of float
        Motor time constants of the set [s] (the robot's own is the nominal).
    extra_delay : float
        Command delay added on top of the nominal ``actuator_delay`` [s].
    mass_scale, inertia_scale : float
        Relative change of every mass / every inertia, both signs [-] (0.2 = +-20 %).
    orientation_sources : tuple of OrientationSource
        Pitch-reading sources of the set.
    hops : int
        Hops of each closed-loop robustness run [-].
    design_for_set : bool
        Tune the PD loops for the worst plant of the set (max-min over the
        set) instead of the nominal plant alone.
    required : bool
        Make the set a pass criterion: every plant's closed loops stable and
        the closed-loop runs on the worst plants meeting the mission
        criteria. ``False`` (default): the set is evaluated and its worst
        cases and breaking parameters are reported, but the status does not
        depend on them (with the default spec no PD gains meet the loop
        requirements on the whole set; see the README).
    """

    motor_lag: tuple = (0.015, 0.05)
    extra_delay: float = 0.010
    mass_scale: float = 0.2
    inertia_scale: float = 0.2
    orientation_sources: tuple = (OrientationSource.IMU, OrientationSource.MOCAP)
    hops: int = 20
    design_for_set: bool = False
    required: bool = False

    def __post_init__(self) -> None:
        owner = "robustness"
        if isinstance(self.motor_lag, (str, bytes)) or not hasattr(self.motor_lag, "__iter__"):
            raise SpecificationError(f"robustness.motor_lag = {self.motor_lag!r} is not allowed: it must be a list "
                                     "of time constants [s]")
        lags = tuple(self.motor_lag)
        for tau in lags:
            if not (_is_number(tau) and tau >= 0):
                raise SpecificationError(f"robustness.motor_lag = {list(lags)!r} is not allowed: every entry must be "
                                         "a finite number >= 0 [s]")
        object.__setattr__(self, "motor_lag", tuple(float(t) for t in lags))
        _check_positive(owner, "extra_delay", self.extra_delay, allow_zero=True)
        for name in ("mass_scale", "inertia_scale"):
            value = getattr(self, name)
            if not (_is_number(value) and 0.0 <= value < 1.0):
                raise SpecificationError(f"robustness.{name} = {value!r} is not allowed: it must lie in [0, 1)")
        if isinstance(self.orientation_sources, (str, bytes)) or not hasattr(self.orientation_sources, "__iter__"):
            raise SpecificationError(f"robustness.orientation_sources = {self.orientation_sources!r} is not allowed: "
                                     f"it must be a list of {', '.join(s.value for s in OrientationSource)}")
        object.__setattr__(self, "orientation_sources",
                           tuple(OrientationSource.parse(s) for s in self.orientation_sources))
        _check_int(owner, "hops", self.hops, 1)
        _check_bool(owner, "design_for_set", self.design_for_set)
        _check_bool(owner, "required", self.required)


def _attitude_default() -> LoopSpec:
    return LoopSpec(phase_margin=math.radians(35.0), gain_margin=10 ** (10.0 / 20), crossover_min=8.0,
                    crossover_max=40.0, overshoot_max=0.20, settling_time_max=0.35, name="attitude")


def _position_default() -> LoopSpec:
    return LoopSpec(phase_margin=math.radians(35.0), gain_margin=10 ** (6.0 / 20), crossover_min=0.5,
                    crossover_max=4.0, overshoot_max=0.30, settling_time_max=4.0, name="position")


@dataclass(frozen=True)
class ControlSpec:
    """The whole control specification (SI inside).

    Parameters
    ----------
    sensors : SensorSpec
    attitude : LoopSpec
        Pitch PD requirements (active in drop and rebound).
    position : LoopSpec
        Horizontal cascade requirements (active in rebound only).
    shaping : ShapingSpec
    regulation : RegulationSpec
        Hop-level apex-height loop and hop-level convergence.
    verification : VerificationSpec
    robustness : RobustnessSpec
    design_vy : float
        Vertical speed of the linearisation point [m/s] (drag on ``vx``).
    """

    sensors: SensorSpec = field(default_factory=SensorSpec)
    attitude: LoopSpec = field(default_factory=_attitude_default)
    position: LoopSpec = field(default_factory=_position_default)
    shaping: ShapingSpec = field(default_factory=ShapingSpec)
    regulation: RegulationSpec = field(default_factory=RegulationSpec)
    verification: VerificationSpec = field(default_factory=VerificationSpec)
    robustness: RobustnessSpec = field(default_factory=RobustnessSpec)
    design_vy: float = 0.0

    def __post_init__(self) -> None:
        self.attitude.validate("attitude")
        self.position.validate("position")
        if not _is_number(self.design_vy):
            raise SpecificationError(f"design_vy = {self.design_vy!r} m/s is not allowed: it must be a finite number")

    def replace(self, **changes: Any) -> "ControlSpec":
        """A copy with some sections replaced.

        Parameters
        ----------
        **changes : Any
            New sections (or top-level fields) by field name.

        Returns
        -------
        ControlSpec
        """
        return dataclasses.replace(self, **changes)

    def with_verification(self, **changes: Any) -> "ControlSpec":
        """A copy with some verification fields changed.

        Parameters
        ----------
        **changes : Any
            New values of :class:`VerificationSpec` fields by name [SI].

        Returns
        -------
        ControlSpec
        """
        return dataclasses.replace(self, verification=dataclasses.replace(self.verification, **changes))


def default_spec() -> ControlSpec:
    """The default specification (the same as ``problems/control/default_spec.toml``)."""
    return ControlSpec()
