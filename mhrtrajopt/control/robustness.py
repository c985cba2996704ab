"""Robustness of the tuned loops over a set of plants (``RobustnessSpec``).

The set: the motor lag over its range, an extra command delay, +-mass and
+-inertia, and the orientation sources. :func:`robustness_cases` builds the
plants (each one parameter away from the nominal, and every corner of the
set); :func:`robust_margins` evaluates both tuned loops on every plant:

* every plant is screened with the tuner's fast evaluation of the same
  linear models (on 600 frequencies: margins within a fraction of a degree
  of python-control's);
* the nominal and the worst plant are then evaluated with python-control
  (:func:`~mhrtrajopt.control.tuning.evaluate_loop`), and those are the
  worst-case numbers reported.

The report names the worst plant, the worst value of each requirement and
which single parameters break the loop specification. Closed-loop runs on
the worst plants are added by :func:`mhrtrajopt.control.pipeline.design_controller`.

With gyro dead reckoning the pitch estimate carries no delay whatever the
source, so the two sources differ only in the simulator (reading rate,
noise); without it the motion capture's frame rate and latency enter the
linear models too.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field
from typing import Any

from mhrtrajopt.display import compact_repr
from mhrtrajopt.control.loop import attitude_loop, position_loop
from mhrtrajopt.control.spec import ControlSpec, OrientationSource, SensorSpec
from mhrtrajopt.control.tuning import (
    REQUIREMENTS,
    CascadeDesign,
    LoopMetrics,
    _FastLoop,
    _plant3_attitude,
    _plant3_position,
    _slacks,
    evaluate_loop,
)
from mhrtrajopt.model.parameters import Robot

__all__ = ["PlantCase", "CaseResult", "RobustnessReport", "robustness_cases", "perturbed_plant", "robust_margins",
           "PARAMETERS"]

#: Frequencies of the screening evaluation (the tuner uses 2500; margins agree to a fraction of a degree).
SCREEN_FREQUENCIES = 600
#: The parameters of the robustness set, as named in reports.
PARAMETERS = ("motor_lag", "delay", "mass", "inertia", "orientation_source")


def perturbed_plant(robot: Robot, sensors: SensorSpec, changes: dict[str, Any]) -> tuple[Robot, SensorSpec]:
    """The robot and sensors with the changes of a robustness case.

    Parameters
    ----------
    robot : Robot
    sensors : SensorSpec
    changes : dict
        ``motor_lag`` [s] (the time constant), ``delay`` [s] (added to the
        command delay), ``mass`` and ``inertia`` [-] (relative changes of
        every mass / every inertia), ``orientation_source``.
    """
    bad = sorted(set(changes) - set(PARAMETERS))
    if bad:
        raise ValueError(f"unknown robustness parameter(s) {bad}; valid: {', '.join(PARAMETERS)}")
    r, s = {}, {}
    if "motor_lag" in changes:
        r["tau_motor"] = float(changes["motor_lag"])
    if "mass" in changes:
        k = 1.0 + float(changes["mass"])
        r.update(m_body=robot.m_body * k, m_leg=robot.m_leg * k)
    if "inertia" in changes:
        k = 1.0 + float(changes["inertia"])
        r.update(I_body=robot.I_body * k, I_leg=robot.I_leg * k)
    if "delay" in changes:
        s["actuator_delay"] = sensors.actuator_delay + float(changes["delay"])
    if "orientation_source" in changes:
        s["orientation_source"] = OrientationSource.parse(changes["orientation_source"])
    return (robot.replace(**r) if r else robot), (sensors.replace(**s) if s else sensors)


def _label(changes: dict[str, Any]) -> str:
    if not changes:
        return "nominal"
    parts = []
    for k, v in changes.items():
        if k == "motor_lag":
            parts.append(f"tau {1000 * v:g} ms")
        elif k == "delay":
            parts.append(f"delay +{1000 * v:g} ms")
        elif k in ("mass", "inertia"):
            parts.append(f"{k} {100 * v:+g} %")
        else:
            parts.append(f"orientation {OrientationSource.parse(v).value}")
    return ", ".join(parts)


@dataclass(frozen=True)
class PlantCase:
    """One plant of the robustness set.

    Attributes
    ----------
    name : str
    changes : dict
        Parameter -> value (see :func:`perturbed_plant`).
    robot : Robot
    sensors : SensorSpec
    """

    name: str
    changes: dict
    robot: Robot
    sensors: SensorSpec

    def to_dict(self) -> dict:
        """JSON-ready dictionary (SI; the source by name)."""
        return {"name": self.name, "changes": {k: (v.value if hasattr(v, "value") else v)
                                               for k, v in self.changes.items()},
                "tau_motor_s": self.robot.tau_motor, "actuator_delay_s": self.sensors.actuator_delay,
                "m_total_kg": self.robot.m_total, "I_0_kg_m2": self.robot.I_0,
                "orientation_source": self.sensors.orientation_source.value}


def _case(robot: Robot, sensors: SensorSpec, changes: dict[str, Any]) -> PlantCase:
    r, s = perturbed_plant(robot, sensors, changes)
    return PlantCase(name=_label(changes), changes=dict(changes), robot=r, sensors=s)


def robustness_cases(robot: Robot, spec: ControlSpec) -> dict[str, list[PlantCase]]:
    """The nominal plant, the one-parameter cases and the corners of the set.

    Parameters
    ----------
    robot : Robot
        The nominal robot.
    spec : ControlSpec
        The specification; its ``robustness`` section gives the ranges (motor lag, extra delay, mass
        and inertia scales, orientation sources) and its ``sensors`` the nominal sensors.

    Returns
    -------
    dict
        ``nominal`` (one case), ``single`` (each parameter at each end of
        its range, the others nominal) and ``corners`` (every combination of
        the ends).
    """
    rs, sensors = spec.robustness, spec.sensors
    # the values each parameter takes at the ends of its range (None: the nominal value)
    ends: dict[str, list[Any]] = {
        "motor_lag": [t if abs(t - robot.tau_motor) > 1e-12 else None for t in rs.motor_lag] or [None],
        "delay": [None, rs.extra_delay] if rs.extra_delay > 0 else [None],
        "mass": [-rs.mass_scale, rs.mass_scale] if rs.mass_scale > 0 else [None],
        "inertia": [-rs.inertia_scale, rs.inertia_scale] if rs.inertia_scale > 0 else [None],
        "orientation_source": [s if s is not sensors.orientation_source else None
                               for s in rs.orientation_sources] or [None],
    }
    single = [_case(robot, sensors, {k: v}) for k, values in ends.items() for v in dict.fromkeys(values)
              if v is not None]
    corners = []
    for combo in itertools.product(*(dict.fromkeys(v) for v in ends.values())):
        changes = {k: v for k, v in zip(ends, combo) if v is not None}
        if len(changes) >= 2:
            corners.append(_case(robot, sensors, changes))
    return {"nominal": [_case(robot, sensors, {})], "single": single, "corners": corners}


@dataclass(frozen=True)
class CaseResult:
    """Both tuned loops on one plant.

    Attributes
    ----------
    case : PlantCase
    attitude, position : LoopMetrics or None
        python-control's metrics (None for a corner that was only screened).
    slack : float
        Smallest relative slack of both loops' requirements [-] (>= 0: met).
    failing : tuple of str
        ``loop.requirement`` entries that are not met.
    screen : dict
        The fast evaluation's margins and step metrics of both loops.
    """

    case: PlantCase
    attitude: LoopMetrics | None
    position: LoopMetrics | None
    slack: float
    failing: tuple[str, ...]
    screen: dict = field(default_factory=dict)

    @property
    def meets(self) -> bool:
        """Every requirement of both loops holds on this plant."""
        return not self.failing

    def to_dict(self) -> dict:
        """JSON-ready dictionary."""
        return {"case": self.case.to_dict(), "slack": self.slack, "meets_spec": self.meets,
                "failing": list(self.failing),
                "attitude": self.attitude.to_dict() if self.attitude else None,
                "position": self.position.to_dict() if self.position else None, "screen": self.screen}


@dataclass(frozen=True)
class RobustnessReport:
    """The tuned loops over the robustness set.

    Attributes
    ----------
    nominal : CaseResult
    single : tuple of CaseResult
        One parameter at a time.
    corners : tuple of CaseResult
        Every corner (screened; the worst one with python-control's metrics).
    worst : CaseResult
        The plant with the smallest slack (python-control's metrics).
    """

    nominal: CaseResult
    single: tuple[CaseResult, ...]
    corners: tuple[CaseResult, ...]
    worst: CaseResult

    __repr__ = compact_repr

    @property
    def spec_met(self) -> bool:
        """The loop specification holds on every plant of the set."""
        return all(c.meets for c in (self.nominal, *self.single, *self.corners, self.worst))

    @property
    def all_stable(self) -> bool:
        """Both closed loops are stable on every plant of the set."""
        return all(not any(f.endswith(".stability") for f in c.failing)
                   for c in (self.nominal, *self.single, *self.corners, self.worst))

    def breaking(self) -> dict[str, list[str]]:
        """Parameter -> the requirements a change of it alone breaks."""
        out: dict[str, list[str]] = {}
        for c in self.single:
            for k in c.case.changes:
                if c.failing:
                    out.setdefault(k, [])
                    out[k] += [f for f in c.failing if f not in out[k]]
        return out

    def worst_by_requirement(self) -> dict[str, dict]:
        """For each requirement of each loop: the plant (single or worst) with the least slack, and that slack."""
        out = {}
        for loop in ("attitude", "position"):
            for req in REQUIREMENTS:
                key = f"{loop}.{req}"
                best = min((c for c in (self.nominal, *self.single, *self.corners)),
                           key=lambda c: c.screen.get(loop, {}).get("slacks", {}).get(req, math.inf))
                out[key] = {"case": best.case.name,
                            "slack": best.screen.get(loop, {}).get("slacks", {}).get(req, math.nan)}
        return out

    def to_dict(self) -> dict:
        """JSON-ready dictionary."""
        return {"spec_met_across_set": self.spec_met, "all_stable": self.all_stable,
                "breaking_parameters": self.breaking(), "worst": self.worst.to_dict(),
                "worst_by_requirement": self.worst_by_requirement(), "nominal": self.nominal.to_dict(),
                "single": [c.to_dict() for c in self.single], "corners": [c.to_dict() for c in self.corners]}

    def summary_lines(self) -> list[str]:
        """Text lines for the report summary."""
        w = self.worst
        lines = [f"robustness set: {len(self.single)} one-parameter plants, {len(self.corners)} corners; loop spec "
                 f"{'met on every plant' if self.spec_met else 'NOT met on every plant'}"
                 f"{'' if self.all_stable else '; SOME CLOSED LOOPS UNSTABLE'}"]
        if w.attitude is not None:
            lines.append(f"  worst plant ({w.case.name}): attitude PM {math.degrees(w.attitude.phase_margin):.1f} deg, "
                         f"GM {20 * math.log10(w.attitude.gain_margin):.1f} dB, settling "
                         f"{w.attitude.settling_time:.3g} s, overshoot {100 * w.attitude.overshoot:.1f} %; position "
                         f"PM {math.degrees(w.position.phase_margin):.1f} deg; misses {', '.join(w.failing) or '-'}")
        for k, reqs in self.breaking().items():
            lines.append(f"  {k} alone breaks: {', '.join(reqs)}")
        return lines


def _screen(att: _FastLoop, pos: _FastLoop, design: CascadeDesign, spec: ControlSpec) -> dict:
    out = {}
    for name, fast, gains, loop_spec in (("attitude", att, design.attitude.gains, spec.attitude),
                                          ("position", pos, design.position.gains, spec.position)):
        stable, pm, gm, wc, os_, ts = fast.metrics(gains.kp, gains.kd)
        out[name] = {"stable": stable, "phase_margin_deg": math.degrees(pm) if math.isfinite(pm) else None,
                     "gain_margin_db": 20 * math.log10(gm) if 0 < gm < math.inf else None, "crossover_rad_s": wc,
                     "overshoot_pct": 100 * os_ if math.isfinite(os_) else None,
                     "settling_time_s": ts if math.isfinite(ts) else None,
                     "slacks": _slacks(loop_spec, stable, pm, gm, wc, os_, ts)}
    return out


def _failing(screen: dict) -> tuple[str, ...]:
    return tuple(f"{loop}.{req}" for loop in ("attitude", "position")
                 for req, v in screen[loop]["slacks"].items() if v < 0)


def _key(case: PlantCase) -> tuple:
    """Plants with equal linear models (the source does not enter them with dead reckoning)."""
    s = case.sensors
    source = s.orientation_source.value if not s.dead_reckoning else "any"
    return (case.robot, s.actuator_delay, source)


def robust_margins(robot: Robot, spec: ControlSpec, design: CascadeDesign) -> RobustnessReport:
    """Both tuned loops on every plant of the robustness set (see the module docstring).

    Parameters
    ----------
    robot : Robot
        The nominal robot the design was tuned for.
    spec : ControlSpec
    design : CascadeDesign
    """
    options = design.options
    cases = robustness_cases(robot, spec)
    cache: dict[tuple, dict] = {}

    def screened(case: PlantCase) -> dict:
        key = _key(case)
        if key not in cache:
            sp = spec.replace(sensors=case.sensors)
            att = _FastLoop(_plant3_attitude(case.robot, sp, options), spec.attitude, n_freq=SCREEN_FREQUENCIES)
            pos = _FastLoop(_plant3_position(case.robot, sp, design.attitude.gains, design.U1, options),
                            spec.position, n_freq=SCREEN_FREQUENCIES)
            cache[key] = _screen(att, pos, design, spec)
        return cache[key]

    def full(case: PlantCase) -> CaseResult:
        scr = screened(case)
        a = evaluate_loop(attitude_loop(case.robot, case.sensors, design.attitude.gains, options), spec.attitude)
        p = evaluate_loop(position_loop(case.robot, case.sensors, design.attitude.gains, design.position.gains,
                                        design.U1, vy=spec.design_vy, options=options), spec.position)
        slacks = {**{f"attitude.{k}": v for k, v in a.slacks(spec.attitude).items()},
                  **{f"position.{k}": v for k, v in p.slacks(spec.position).items()}}
        return CaseResult(case=case, attitude=a, position=p, slack=min(slacks.values()),
                          failing=tuple(k for k, v in slacks.items() if v < 0), screen=scr)

    def quick(case: PlantCase) -> CaseResult:
        scr = screened(case)
        slack = min(min(scr[loop]["slacks"].values()) for loop in ("attitude", "position"))
        return CaseResult(case=case, attitude=None, position=None, slack=slack, failing=_failing(scr), screen=scr)

    nominal = full(cases["nominal"][0])
    single = tuple(quick(c) for c in cases["single"])
    corners = tuple(quick(c) for c in cases["corners"])
    candidates = [nominal, *single, *corners]
    worst_quick = min(candidates, key=lambda c: c.slack)
    worst = worst_quick if worst_quick.attitude is not None else full(worst_quick.case)
    return RobustnessReport(nominal=nominal, single=single, corners=corners, worst=worst)
