"""Loop models: the linearised plant with motor lag, sampling and sensor delays.

The attitude loop acts on the pitch double integrator (from
:func:`mhrtrajopt.control.linearize.linearize_flight`); the position loop on
the horizontal motion with the attitude loop closed inside it. Each effect of
the real loop can be switched on and off through :class:`LoopOptions`:

* ``motor_lag``: the first-order lag ``tau_motor`` on the differential thrust;
* ``discrete``: the control loop at ``control_rate`` (``control.c2d`` with a
  zero-order hold; the command is held from one sample to the next);
* the command delay ``SensorSpec.actuator_delay`` (``z^-k`` on the input);
* ``orientation_sensor``: the pitch reading's rate and latency (the on-board
  sensor's, or the motion capture's with ``orientation_source = "mocap"``). With gyro
  dead reckoning between readings (``SensorSpec.dead_reckoning``) the pitch
  estimate follows the true pitch at the control rate (the controller
  re-integrates the gyro from the time of each reading, so neither the rate
  nor the latency delays it; they only bound the drift); without it the held reading is
  modelled by the mean of its delays over one hold period (an FIR average,
  the best time-invariant model of a slow sample-and-hold seen by the fast loop);
* ``mocap``: the motion-capture rate (held, as above), its latency and the
  velocity taken as the difference of consecutive frames.

In continuous time (``discrete=False``) each delay (including the half
sample of the zero-order hold) is a Pade approximation of order
``pade_order``; in discrete time the delays are exact shifts ``z^-k``.

Sign convention: the attitude input is ``v = -U2`` [N] (a positive ``v``
raises the pitch rate), so the PD ``v = Kp (theta_d - theta) - Kd omega``
has positive gains. The position PD output ``u_x = Kx (x_ref - x) - Kvx vx``
[rad] asks for the tilt ``theta_d = -u_x`` (a negative pitch accelerates
towards +x).
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass

import control
import numpy as np

from mhrtrajopt.control.linearize import linearize_flight
from mhrtrajopt.control.spec import SensorSpec
from mhrtrajopt.model.parameters import Robot

__all__ = [
    "LoopOptions",
    "PDGains",
    "attitude_plant",
    "position_plant",
    "attitude_loop",
    "position_loop",
    "LoopModel",
    "effective_delays",
]


@dataclass(frozen=True)
class LoopOptions:
    """Which effects of the real loop the linear models include.

    Parameters
    ----------
    motor_lag : bool
        First-order motor lag on ``U2``.
    discrete : bool
        Discrete-time loop at the control rate (ZOH); else continuous time.
    orientation_sensor : bool
        Orientation reading rate and latency.
    mocap : bool
        Motion-capture rate, latency and finite-difference velocity.
    pade_order : int
        Order of the Pade approximations in continuous time.
    """

    motor_lag: bool = True
    discrete: bool = True
    orientation_sensor: bool = True
    mocap: bool = True
    pade_order: int = 3

    def __post_init__(self) -> None:
        for name in ("motor_lag", "discrete", "orientation_sensor", "mocap"):
            if not isinstance(getattr(self, name), bool):
                raise ValueError(f"LoopOptions.{name} = {getattr(self, name)!r} must be True or False")
        if isinstance(self.pade_order, bool) or not isinstance(self.pade_order, int) or not 1 <= self.pade_order <= 8:
            raise ValueError(f"LoopOptions.pade_order = {self.pade_order!r} is not allowed: it must be an integer "
                             "in 1..8")


@dataclass(frozen=True)
class PDGains:
    """Gains of one PD loop.

    Parameters
    ----------
    kp : float
        Proportional gain (attitude [N/rad], position [rad/m]).
    kd : float
        Derivative gain (attitude [N s/rad], position [rad s/m]).
    """

    kp: float
    kd: float

    def __post_init__(self) -> None:
        for name in ("kp", "kd"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0.0):
                raise ValueError(f"PDGains.{name} = {value!r} is not allowed: it must be a finite number >= 0")
        object.__setattr__(self, "kp", float(self.kp))
        object.__setattr__(self, "kd", float(self.kd))

    def scaled(self, factor: float) -> "PDGains":
        """Both gains times ``factor``.

        Parameters
        ----------
        factor : float
            The scale [-].

        Returns
        -------
        PDGains
        """
        return PDGains(self.kp * factor, self.kd * factor)

    def as_array(self) -> np.ndarray:
        """``[[kp, kd]]``."""
        return np.array([[self.kp, self.kd]])


@dataclass(frozen=True)
class LoopModel:
    """A PD loop as python-control systems.

    Attributes
    ----------
    plant : control.StateSpace
        Input the loop's command (``v`` [N] or ``u_x`` [rad]); outputs the two
        measured signals (position-like, rate-like) as the controller sees them.
    loop : control.StateSpace
        Loop transfer broken at the plant input, ``L = [kp, kd] plant``
        (negative feedback closes it).
    closed : control.StateSpace
        Reference step response system, reference -> true controlled
        coordinate (derivative on the measurement).
    dt : float or None
        Sample period [s] (None in continuous time).
    """

    plant: control.StateSpace
    loop: control.StateSpace
    closed: control.StateSpace
    dt: float | None

    def closed_loop_poles(self) -> np.ndarray:
        """Poles of the closed loop (z-plane if discrete, s-plane otherwise)."""
        return np.asarray(self.closed.poles())

    def is_stable(self) -> bool:
        """Closed-loop stability (pole radii < 1 if discrete, real parts < 0 otherwise)."""
        poles = self.closed_loop_poles()
        if self.dt:
            return bool(np.all(np.abs(poles) < 1.0 - 1e-12))
        return bool(np.all(poles.real < -1e-12))


def _delay(seconds: float, dt: float | None, order: int) -> control.StateSpace:
    """A pure delay: ``z^-k`` (discrete) or a Pade approximation (continuous)."""
    if seconds <= 0.0:
        return control.ss([], [], [], [[1.0]], dt=dt if dt else 0)
    if dt:
        k = int(round(seconds / dt))
        den = np.zeros(k + 1)
        den[0] = 1.0
        return control.ss(control.tf([1.0], den, dt))
    num, den = control.pade(seconds, order)
    return control.ss(control.tf(num, den))


def _hold_average(n: int, latency: int, dt: float) -> control.StateSpace:
    """Discrete model of a reading held for ``n`` control periods, ``latency`` periods old."""
    num = np.zeros(latency + n)
    num[latency:] = 1.0 / n
    den = np.zeros(latency + n)
    den[0] = 1.0
    return control.ss(control.tf(num, den, dt))


def effective_delays(sensors: SensorSpec, options: LoopOptions) -> dict[str, float]:
    """Mean delays of each measured signal in the models [s] (for reports and checks).

    Keys: ``hold`` (half control period of the zero-order hold),
    ``actuator`` (command to motors), ``orientation`` (the pitch reading of
    the chosen source), ``mocap_position``, ``mocap_velocity``.

    Parameters
    ----------
    sensors : SensorSpec
        Sampling and delays of the sensors and the controller.
    options : LoopOptions
        Which effects of the real loop the models include (a sensor model left out adds no delay).

    Returns
    -------
    dict of str to float
        The delays [s].
    """
    T = sensors.period
    out = {"hold": 0.5 * T, "actuator": sensors.actuator_delay, "orientation": 0.0, "mocap_position": 0.0,
           "mocap_velocity": 0.0}
    if options.orientation_sensor and not sensors.dead_reckoning:
        # with dead reckoning the gyro is re-integrated from each reading's time: no delay is left
        out["orientation"] = sensors.pitch_latency_ticks * T + 0.5 * (sensors.pitch_reading_ticks - 1) * T
    if options.mocap:
        hold = 0.5 * (sensors.mocap_ticks - 1) * T
        out["mocap_position"] = sensors.mocap_latency + hold
        out["mocap_velocity"] = sensors.mocap_latency + hold + 0.5 * sensors.mocap_ticks * T
    return out


def _sample_and_hold(sys: control.StateSpace, sensors: SensorSpec, options: LoopOptions) -> control.StateSpace:
    """The command delay and the control period's hold: ZOH discretisation, or Pade delays in continuous time."""
    if options.discrete:
        held = control.c2d(sys, sensors.period, method="zoh")
        if sensors.actuator_delay > 0.0:
            held = control.series(_delay(sensors.actuator_delay, sensors.period, options.pade_order), held)
        return held
    return control.series(_delay(0.5 * sensors.period + sensors.actuator_delay, None, options.pade_order), sys)


def _interconnect(blocks, **kwargs) -> control.StateSpace:
    """``control.interconnect`` without the warning about plant outputs a loop does not use."""
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message="Unused output")
        return control.interconnect(blocks, **kwargs)


def _gain(D, inputs: list[str], outputs: list[str], dt: float | None, name: str) -> control.StateSpace:
    return control.ss([], [], [], np.atleast_2d(np.asarray(D, dtype=float)), inputs=inputs, outputs=outputs,
                      dt=dt if dt else 0, name=name)


def _named(sys: control.StateSpace, inp: str, out: str, name: str) -> control.StateSpace:
    return control.ss(sys.A, sys.B, sys.C, sys.D, inputs=[inp], outputs=[out], dt=sys.dt, name=name)


def _sensor_blocks(sensors: SensorSpec, options: LoopOptions, dt: float | None, *,
                   position: bool = True) -> list[control.StateSpace]:
    """Orientation sensor, gyro and (with ``position``) motion capture as named blocks."""
    delays = effective_delays(sensors, options)
    order = options.pade_order
    if options.orientation_sensor and options.discrete and not sensors.dead_reckoning:
        theta = _hold_average(sensors.pitch_reading_ticks, sensors.pitch_latency_ticks, dt)
    else:
        theta = _delay(delays["orientation"], dt, order)
    blocks = [_named(theta, "theta", "theta_m", "orientation_sensor"),
              _gain([[1.0]], ["omega"], ["omega_m"], dt, "gyro")]
    if not position:
        return blocks
    if options.discrete:
        n = sensors.mocap_ticks if options.mocap else 1
        lat = sensors.mocap_latency_ticks if options.mocap else 0
        pos = _hold_average(n, lat, dt)
        diff = control.ss(control.tf(np.r_[1.0, np.zeros(n - 1), -1.0] / (n * dt), np.r_[1.0, np.zeros(n)], dt))
        blocks += [_named(pos, "x", "x_m", "mocap_position"),
                   _named(control.series(pos, diff), "x", "vx_m", "mocap_velocity")]
    else:
        blocks += [_named(_delay(delays["mocap_position"], None, order), "x", "x_m", "mocap_position"),
                   _named(_delay(delays["mocap_velocity"], None, order), "vx", "vx_m", "mocap_velocity")]
    return blocks


def _lateral_block(robot: Robot, U1: float, vy: float, sensors: SensorSpec, options: LoopOptions):
    """Lateral flight plant with input ``v = -U2`` and the chosen motor lag, held over the control period."""
    sys = linearize_flight(robot, U1, vy=vy, motor_lag=options.motor_lag and sensors.motor_lag)
    sys = _sample_and_hold(control.ss(sys.A, -sys.B, sys.C, sys.D), sensors, options)
    return control.ss(sys.A, sys.B, sys.C, sys.D, inputs=["v"], outputs=["x", "theta", "vx", "omega"], dt=sys.dt,
                      name="lateral_flight")


def _pitch_block(robot: Robot, sensors: SensorSpec, options: LoopOptions) -> control.StateSpace:
    """Pitch states only (``theta, omega`` [+ motor lag]): the horizontal states do not feed back."""
    sys = linearize_flight(robot, 0.0, motor_lag=options.motor_lag and sensors.motor_lag)
    keep = [i for i, name in enumerate(sys.state_labels) if name in ("theta", "omega", "U2_actual")]
    A = sys.A[np.ix_(keep, keep)]
    B = -sys.B[keep]
    C = np.eye(len(keep))[:2]
    sys = _sample_and_hold(control.ss(A, B, C, np.zeros((2, 1))), sensors, options)
    return control.ss(sys.A, sys.B, sys.C, sys.D, inputs=["v"], outputs=["theta", "omega"], dt=sys.dt,
                      name="pitch")


def _attitude_blocks(robot: Robot, sensors: SensorSpec, options: LoopOptions) -> tuple[list, float | None]:
    """Pitch plant, orientation sensor and gyro as named blocks, and their sample time (``None``: continuous)."""
    pitch = _pitch_block(robot, sensors, options)
    dt = pitch.dt if options.discrete else None
    return [pitch] + _sensor_blocks(sensors, options, dt, position=False), dt


def attitude_plant(robot: Robot, sensors: SensorSpec, options: LoopOptions | None = None) -> control.StateSpace:
    """Pitch plant from ``v = -U2`` [N] to the measured ``(theta_m, omega_m)`` [rad, rad/s].

    The pitch dynamics do not depend on the collective thrust (hover-free flight, ``U1 = 0``).

    Parameters
    ----------
    robot : Robot
        The robot.
    sensors : SensorSpec
        Sampling, delays and noise of the sensors and the controller.
    options : LoopOptions, optional
        Which effects of the real loop the model includes (default ``LoopOptions()``).

    Returns
    -------
    control.StateSpace
    """
    options = options or LoopOptions()
    blocks, _ = _attitude_blocks(robot, sensors, options)
    return _interconnect(blocks, inplist=["v"], outlist=["theta_m", "omega_m"], name="attitude_plant")


def attitude_loop(robot: Robot, sensors: SensorSpec, gains: PDGains, options: LoopOptions | None = None) -> LoopModel:
    """The attitude PD loop: plant, loop transfer and reference step system.

    Parameters
    ----------
    robot : Robot
    sensors : SensorSpec
    gains : PDGains
        ``kp`` [N/rad], ``kd`` [N s/rad].
    options : LoopOptions
    """
    options = options or LoopOptions()
    blocks, dt = _attitude_blocks(robot, sensors, options)
    plant = _interconnect(blocks, inplist=["v"], outlist=["theta_m", "omega_m"])
    fb = _gain([[gains.kp, gains.kd]], ["theta_m", "omega_m"], ["v_fb"], dt, "pd_feedback")
    loop = _interconnect([*blocks, fb], inplist=["v"], outlist=["v_fb"], name="attitude_loop")
    pd = _gain([[gains.kp, -gains.kp, -gains.kd]], ["theta_d", "theta_m", "omega_m"], ["v"], dt, "attitude_pd")
    closed = _interconnect([*blocks, pd], inplist=["theta_d"], outlist=["theta"], name="attitude_closed")
    return LoopModel(plant=plant, loop=control.ss(loop), closed=control.ss(closed), dt=dt or None)


def _position_blocks(robot, sensors, attitude: PDGains, U1, vy, options):
    lat = _lateral_block(robot, U1, vy, sensors, options)
    dt = lat.dt if options.discrete else None
    sens = _sensor_blocks(sensors, options, dt)
    pd = _gain([[attitude.kp, -attitude.kp, -attitude.kd]], ["theta_d", "theta_m", "omega_m"], ["v"], dt,
               "attitude_pd")
    tilt = _gain([[-1.0]], ["u_x"], ["theta_d"], dt, "tilt_command")
    return [lat, *sens, pd, tilt], dt


def _check_U1(U1: float) -> None:
    if not (isinstance(U1, (int, float)) and U1 > 0.0):
        raise ValueError(f"U1 = {U1!r} N is not allowed for the position loop: without collective thrust "
                         "tilting cannot accelerate the robot sideways (the cascade needs U1 > 0)")


def position_plant(robot: Robot, sensors: SensorSpec, attitude: PDGains, U1: float, *, vy: float = 0.0,
                   options: LoopOptions | None = None) -> control.StateSpace:
    """Horizontal plant with the attitude loop closed: ``u_x`` [rad] -> measured ``(x_m, vx_m)`` [m, m/s].

    Parameters
    ----------
    robot : Robot
        The robot.
    sensors : SensorSpec
        Sampling, delays and noise of the sensors and the controller.
    attitude : PDGains
        Inner attitude gains [N/rad, N s/rad].
    U1 : float
        Collective thrust (rebound feed-forward) [N], > 0.
    vy : float, optional
        Vertical speed at the linearisation point [m/s].
    options : LoopOptions, optional
        Which effects of the real loop the model includes (default ``LoopOptions()``).

    Returns
    -------
    control.StateSpace
    """
    _check_U1(U1)
    options = options or LoopOptions()
    blocks, _ = _position_blocks(robot, sensors, attitude, U1, vy, options)
    return _interconnect(blocks, inplist=["u_x"], outlist=["x_m", "vx_m"], name="position_plant")


def position_loop(robot: Robot, sensors: SensorSpec, attitude: PDGains, gains: PDGains, U1: float, *,
                  vy: float = 0.0, options: LoopOptions | None = None) -> LoopModel:
    """The horizontal cascade: plant (attitude loop closed), loop transfer and step system.

    Parameters
    ----------
    robot : Robot
    sensors : SensorSpec
    attitude : PDGains
        Inner attitude gains [N/rad, N s/rad].
    gains : PDGains
        Position gains ``kp`` [rad/m], ``kd`` [rad s/m].
    U1 : float
        Collective thrust (rebound feed-forward) [N], > 0.
    vy : float
        Vertical speed at the linearisation point [m/s].
    options : LoopOptions
    """
    _check_U1(U1)
    options = options or LoopOptions()
    blocks, dt = _position_blocks(robot, sensors, attitude, U1, vy, options)
    plant = _interconnect(blocks, inplist=["u_x"], outlist=["x_m", "vx_m"])
    fb = _gain([[gains.kp, gains.kd]], ["x_m", "vx_m"], ["u_fb"], dt, "position_feedback")
    loop = _interconnect(blocks + [fb], inplist=["u_x"], outlist=["u_fb"], name="position_loop")
    pd = _gain([[gains.kp, -gains.kp, -gains.kd]], ["x_ref", "x_m", "vx_m"], ["u_x"], dt, "position_pd")
    closed = _interconnect(blocks + [pd], inplist=["x_ref"], outlist=["x"], name="position_closed")
    return LoopModel(plant=plant, loop=control.ss(loop), closed=control.ss(closed), dt=dt or None)
