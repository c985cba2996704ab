"""Hop-level apex-height loop: the measured apex sets the next hop's energy knob.

The hop map of a vertical hop with a feed-forward knob ``u`` (see
:mod:`mhrtrajopt.control.feedforward`) is, about the periodic hop
``(r, u*(r))`` of a commanded apex ``r``,

``h_{k+1} = r + a (h_k - r) + b (u_k - u*(r)) + d``

with ``a = d h+/d h`` and ``b = d h+/d u`` from central differences of the
simulator, and ``d`` what the model does not know: the energy the attitude
corrections, the disturbances and the sensor noise cost. The loop

* estimates ``d`` from the residual of every hop,
  ``d <- d + lambda (h_{k+1} - prediction - d)`` (integral action; ``lambda = 1 - p``);
* sets ``u_k`` so that the predicted next apex is ``r + p (h_k - r) - d``,
  the prediction taken from the hop map of the design point nearest the
  measured apex (``h+ = h_q + a_q (h_k - h_q) + b_q (u - u*_q)``: a map
  linearised where the hop starts, so a large command step is predicted
  from the right operating point), clipped to the knob's range,

so the apex error shrinks by ``p`` per hop (``RegulationSpec.apex_pole``) and
the bias estimate converges with the same pole. A command change does not
kick the estimate (it is an observer, not an integrator of the error), so a
step of the command is followed without the overshoot of a PI loop; and a
clipped knob enters the residual as flown, so there is no wind-up.

With ``RegulationSpec.enabled = false`` the knob stays at ``u*(r)`` (the
paper's fixed feed-forward); with ``integral = false`` there is no bias
estimate.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Callable, Sequence

import numpy as np

from mhrtrajopt.control.feedforward import (
    SIM_OPTIONS,
    EnergyKnob,
    FeedForward,
    FeedForwardPolicy,
    _carried,
    knob_sensitivities,
    steady_knob,
)
from mhrtrajopt.control.spec import RegulationSpec
from mhrtrajopt.model.hopper import FLIGHT_STATE
from mhrtrajopt.model.parameters import Robot
from mhrtrajopt.sim.simulator import ApexState, SimulationOptions, simulate_hop

__all__ = ["ApexPoint", "HopTable", "ApexLoopDesign", "ApexRegulator", "RegulatorState", "design_apex_loop", "command_schedule",
           "CommandSchedule"]


@dataclass(frozen=True)
class ApexPoint:
    """The periodic hop of one commanded apex height and its first-order hop map.

    Attributes
    ----------
    height : float
        Commanded apex foot clearance [m].
    nominal : float
        Knob value of the periodic open-loop hop ``u*`` [knob unit].
    a : float
        ``d h+ / d h`` [-].
    b : float
        ``d h+ / d u`` [m per knob unit].
    electrical_energy : float
        Rotor electrical energy of the periodic hop [J].
    twr_cyc : float
        Its cycle-averaged thrust-to-weight [-].
    """

    height: float
    nominal: float
    a: float
    b: float
    electrical_energy: float
    twr_cyc: float

    def to_dict(self) -> dict:
        """JSON-ready dictionary."""
        return {"height_m": self.height, "nominal": self.nominal, "a": self.a, "b": self.b,
                "electrical_energy_j": self.electrical_energy, "twr_cyc_pct": 100 * self.twr_cyc}


@dataclass
class RegulatorState:
    """Hop-level state of the loop: the bias estimate ``d`` [m] and the prediction of the next apex [m]."""

    bias: float = 0.0
    prediction: float | None = None


@dataclass(frozen=True)
class HopTable:
    """The open-loop hop map ``h+ = f(h, u)`` on a grid, for the loop to invert.

    Attributes
    ----------
    heights : ndarray (m,)
        Start apexes [m], increasing.
    knobs : ndarray (m, n)
        Knob values of each row, increasing.
    next_heights : ndarray (m, n)
        Apex after the hop [m] (made non-decreasing along each row; a hop
        that did not complete counts as 0; past the first apex above
        ``TABLE_CEILING`` times the highest command a row stays flat, so the
        loop never asks for more energy than that hop's).
    """

    heights: np.ndarray
    knobs: np.ndarray
    next_heights: np.ndarray

    def _row(self, h: float) -> tuple[np.ndarray, np.ndarray]:
        """Knob values and next apexes of the map at a start apex ``h``, interpolated between rows."""
        H = self.heights
        j = int(np.clip(np.searchsorted(H, h) - 1, 0, H.size - 2))
        w = float(np.clip((h - H[j]) / (H[j + 1] - H[j]), 0.0, 1.0))
        u = np.union1d(self.knobs[j], self.knobs[j + 1])
        y0 = np.interp(u, self.knobs[j], self.next_heights[j])
        y1 = np.interp(u, self.knobs[j + 1], self.next_heights[j + 1])
        # outside the rows: move along the local slope in h (the map is smooth in the start height)
        extra = 0.0
        if h < H[0] or h > H[-1]:
            edge = 0 if h < H[0] else H.size - 1
            other = 1 if edge == 0 else H.size - 2
            slope = (np.interp(u, self.knobs[edge], self.next_heights[edge])
                     - np.interp(u, self.knobs[other], self.next_heights[other])) / (H[edge] - H[other])
            extra = slope * (h - H[edge])
        return u, np.maximum.accumulate((1 - w) * y0 + w * y1 + extra)

    def predict(self, h: float, u: float) -> float:
        """Predicted next apex from apex ``h`` [m] with knob value ``u``.

        Parameters
        ----------
        h : float
            Start apex [m] (rows are interpolated; outside the table the map follows the edge slope in ``h``).
        u : float
            Knob value (the knob's unit: [-] for C1 and optimal, [s] for C3).

        Returns
        -------
        float
            The predicted next apex [m].
        """
        knobs, nxt = self._row(h)
        return float(np.interp(u, knobs, nxt))

    def knob_for(self, h: float, target: float) -> float:
        """The knob whose hop from ``h`` [m] is predicted to end at ``target`` [m] (the end of the range if none).

        Parameters
        ----------
        h : float
            Start apex [m].
        target : float
            Wanted next apex [m].

        Returns
        -------
        float
            The knob value (the knob's unit: [-] for C1 and optimal, [s] for C3); the smallest knob when ``target`` is below the row, the smallest knob
            reaching the row's top when it is above.
        """
        knobs, nxt = self._row(h)
        if target <= nxt[0]:
            return float(knobs[0])
        if target >= nxt[-1]:  # the smallest knob that reaches the top of the table
            return float(knobs[int(np.argmax(nxt >= nxt[-1]))])
        k = int(np.searchsorted(nxt, target, side="left"))
        lo, hi = nxt[k - 1], nxt[k]
        w = 0.0 if hi <= lo else (target - lo) / (hi - lo)
        return float(knobs[k - 1] + w * (knobs[k] - knobs[k - 1]))

    def to_dict(self) -> dict:
        """JSON-ready dictionary."""
        return {"heights_m": self.heights, "knobs": self.knobs, "next_heights_m": self.next_heights}


@dataclass(frozen=True)
class ApexLoopDesign:
    """The apex-height loop of one feed-forward family.

    Attributes
    ----------
    knob : EnergyKnob
    points : tuple of ApexPoint
        One per commanded height, sorted.
    pole : float
        Apex-error pole ``p`` per hop [-].
    bias_gain : float
        ``lambda`` of the bias estimate [-] (0: no integral action).
    enabled : bool
        ``False``: the knob stays at its nominal (no regulation).
    tables : dict
        Command [m] -> :class:`HopTable` of that command's feed-forward.
    placements : dict
        Command [m] -> the touchdown-angle feedback
        (:class:`~mhrtrajopt.control.controller.PlacementGains`) designed for
        that command's hop; the controller switches to it with the command.
    """

    knob: EnergyKnob
    points: tuple[ApexPoint, ...]
    pole: float
    bias_gain: float
    enabled: bool = True
    tables: dict = field(default_factory=dict)
    placements: dict = field(default_factory=dict)
    inputs: dict = field(default_factory=dict)

    def point(self, height: float) -> ApexPoint:
        """The design point of the commanded ``height`` [m].

        Parameters
        ----------
        height : float
            A commanded apex the loop was designed for [m] (matched to 1e-9 relative).

        Returns
        -------
        ApexPoint

        Raises
        ------
        ValueError
            ``height`` is not a design point.
        """
        for p in self.points:
            if abs(p.height - height) <= 1e-9 * max(1.0, height):
                return p
        raise ValueError(f"apex command {height:g} m is not a design point of the apex loop (designed for "
                         f"{', '.join(f'{p.height:g}' for p in self.points)} m): add it to the commands")

    @property
    def heights(self) -> tuple[float, ...]:
        """The commanded heights it was designed for [m]."""
        return tuple(p.height for p in self.points)

    def step(self, state: RegulatorState, measured: float, command: float) -> tuple[float, RegulatorState]:
        """The knob for the hop from the apex ``measured`` [m] under ``command`` [m], and the next state.

        Parameters
        ----------
        state : RegulatorState
            Before this apex.
        measured : float
            Measured apex foot clearance [m].
        command : float
            Commanded apex [m] for the hop about to start.
        """
        pt = self.point(command)
        if not self.enabled or not self.tables:
            return pt.nominal, RegulatorState(state.bias, None)
        bias = state.bias
        if state.prediction is not None and self.bias_gain > 0.0:
            bias += self.bias_gain * ((measured - state.prediction) - bias)
        target = command + self.pole * (measured - command) - bias
        table = self.tables[pt.height]
        u = self.knob.clip(table.knob_for(measured, target))
        return u, RegulatorState(bias, table.predict(measured, u))

    def placement(self, command: float):
        """The touchdown-angle feedback designed for ``command`` [m] (None if none was designed).

        Parameters
        ----------
        command : float
            A commanded apex the loop was designed for [m].

        Returns
        -------
        PlacementGains or None
        """
        return self.placements.get(self.point(command).height)

    def with_placements(self, placements: dict) -> "ApexLoopDesign":
        """The same loop with a touchdown-angle feedback per command (``{height: PlacementGains}``).

        Parameters
        ----------
        placements : dict of float to PlacementGains
            The feedback of each commanded apex [m].

        Returns
        -------
        ApexLoopDesign
        """
        return dataclasses.replace(self, placements=dict(placements))

    def calibrated(self, weight: float) -> "ApexLoopDesign":
        """The same loop on a robot whose measured hover thrust is ``weight`` [N] (see ``EnergyKnob.calibrated``).

        Parameters
        ----------
        weight : float
            Measured hover thrust [N].

        Returns
        -------
        ApexLoopDesign
        """
        return dataclasses.replace(self, knob=self.knob.calibrated(weight))

    def feedforward(self, value: float, command: float) -> FeedForward:
        """The feed-forward with the knob at ``value`` for hops commanded to ``command`` [m].

        Parameters
        ----------
        value : float
            Knob value (the knob's unit: [-] for C1 and optimal, [s] for C3).
        command : float
            Commanded apex [m].

        Returns
        -------
        FeedForward
        """
        return self.knob.at(value, command)

    @property
    def poles(self) -> tuple[float, float]:
        """The two hop-level poles of the linear loop: the apex error and the bias estimate [-]."""
        if not self.enabled:
            return (float("nan"), float("nan"))
        return self.pole, (1.0 - self.bias_gain) if self.bias_gain > 0 else 0.0

    def to_dict(self) -> dict:
        """JSON-ready dictionary."""
        return {"knob": self.knob.describe(), "enabled": self.enabled, "pole": self.pole,
                "bias_gain": self.bias_gain, "points": [p.to_dict() for p in self.points],
                "hop_tables": {f"{h:g}": t.to_dict() for h, t in self.tables.items()},
                "placements": {f"{h:g}": {"kx_rad_per_m": g.kx, "kv_rad_s_per_m": g.kv}
                               for h, g in self.placements.items()}, "inputs": self.inputs}


def design_apex_loop(robot: Robot, knob: EnergyKnob, heights: Sequence[float], regulation: RegulationSpec, *,
                     nominal: dict[float, float] | None = None,
                     options: SimulationOptions | None = None, workers: int = 1) -> ApexLoopDesign:
    """Periodic hops, hop maps and gains of the apex loop for the commanded ``heights``.

    Parameters
    ----------
    robot : Robot
    knob : EnergyKnob
    heights : sequence of float
        Every apex the loop may be commanded to [m].
    regulation : RegulationSpec
        Pole, integral action, on/off.
    nominal : dict, optional
        Knob values to use instead of the steady-state search at some heights.
    options : SimulationOptions, optional
    workers : int
        Processes for the hop table (the knob grid over start apexes).

    Raises
    ------
    Unreachable
        When the family cannot hold one of the heights.
    """
    opts = options or SIM_OPTIONS
    points = []
    for h in sorted({float(h) for h in heights}):
        u = (nominal or {}).get(h)
        u = steady_knob(robot, knob, h, options=opts) if u is None else float(u)
        a, b = knob_sensitivities(robot, knob, h, u, options=opts)
        if not (math.isfinite(b) and abs(b) > 1e-9):
            raise ValueError(f"the {knob.kind.value} knob {knob.name} does not change the apex at {h:g} m "
                             f"(d h+/d u = {b:.3g}): no apex loop")
        hop, _ = _carried(robot, FeedForwardPolicy(knob.at(u, h)), h, opts)
        points.append(ApexPoint(height=h, nominal=u, a=a, b=b, electrical_energy=float(hop.info["electrical_energy"]),
                                twr_cyc=float(hop.twr_cyc)))
    p = float(regulation.apex_pole)
    tables = _hop_tables(robot, knob, points, opts, workers) if regulation.enabled else {}
    return ApexLoopDesign(knob=knob, points=tuple(points), pole=p,
                          bias_gain=(1.0 - p) if regulation.integral else 0.0, enabled=regulation.enabled,
                          tables=tables,
                          inputs={"robot": robot.to_dict(), "model": "open-loop vertical hop, central differences"})


#: Uniform knob columns of the hop table, and the extra columns around each nominal (in apex steps of 5 %).
TABLE_COLUMNS = 7
TABLE_NOMINAL_STEPS = (-2.0, -1.0, 0.0, 1.0, 2.0)
#: The table stops at apexes this many times the highest command: the loop never asks for a higher hop.
TABLE_CEILING = 2.0


def _table_row(args) -> np.ndarray:
    """One row of a hop table: the hops from apex ``h`` over the knob columns (a worker job)."""
    robot, knob, q_height, q_nominal, h, cols, command, ceiling, options = args
    _, apex = _carried(robot, FeedForwardPolicy(knob.at(q_nominal, q_height)), q_height, options)
    z = list(apex.z)
    z[FLIGHT_STATE.index("y")] += h - q_height
    row = np.empty(len(cols))
    for j, u in enumerate(cols):
        hop, after = simulate_hop(robot, FeedForwardPolicy(knob.at(u, command)),
                                  ApexState(z=tuple(z), thrust=apex.thrust), options=options)
        row[j] = float(hop.h_r) if after is not None else 0.0
        if row[j] > ceiling:  # the loop never asks for more than this
            row[j:] = row[j]
            break
    return row


def _hop_tables(robot: Robot, knob: EnergyKnob, points: list[ApexPoint], options: SimulationOptions,
                workers: int) -> dict[float, HopTable]:
    """Simulate the open-loop hop map of the feed-forward of each command on rows at and around the commands."""
    cmd = [pt.height for pt in points]
    rows = sorted(set(cmd) | {0.6 * min(cmd), 1.3 * max(cmd)}
                  | {0.5 * (a + b) for a, b in zip(cmd, cmd[1:]) if b > 1.5 * a})
    cols = set(np.linspace(knob.lower, knob.upper, TABLE_COLUMNS))
    for pt in points:
        step = 0.05 * pt.height / abs(pt.b)
        cols |= {knob.clip(pt.nominal + k * step) for k in TABLE_NOMINAL_STEPS}
    cols = np.array(sorted(cols))
    ceiling = TABLE_CEILING * max(cmd)
    commands = cmd if knob.depends_on_height else cmd[:1]
    jobs = []
    for r in commands:
        for h in rows:
            q = min(points, key=lambda pt: abs(pt.height - h))
            jobs.append((robot, knob, q.height, q.nominal, h, cols, r, ceiling, options))
    if workers > 1:
        from concurrent.futures import ProcessPoolExecutor

        with ProcessPoolExecutor(max_workers=min(workers, len(jobs))) as pool:
            out = list(pool.map(_table_row, jobs))
    else:
        out = [_table_row(j) for j in jobs]
    tables = {}
    for i, r in enumerate(commands):
        nxt = np.array(out[i * len(rows):(i + 1) * len(rows)])
        tables[r] = HopTable(heights=np.array(rows), knobs=np.tile(cols, (len(rows), 1)), next_heights=nxt)
    return {pt.height: tables[pt.height if knob.depends_on_height else commands[0]] for pt in points}


@dataclass(frozen=True)
class CommandSchedule:
    """``hop index -> commanded apex`` [m]: each command held for ``hops_per_command`` hops, the last one after.

    Parameters
    ----------
    commands : tuple of float
        Apex commands [m], > 0.
    hops_per_command : int
        Hops each is held for [-], >= 1.
    """

    commands: tuple
    hops_per_command: int

    def __post_init__(self) -> None:
        cmds = tuple(float(h) for h in self.commands)
        if not cmds or any(not (math.isfinite(h) and h > 0) for h in cmds):
            raise ValueError(f"commands = {self.commands!r} is not allowed: it needs at least one finite height > 0 [m]")
        if isinstance(self.hops_per_command, bool) or not isinstance(self.hops_per_command, int) \
                or self.hops_per_command < 1:
            raise ValueError(f"hops_per_command = {self.hops_per_command!r} is not allowed: it must be an integer >= 1")
        object.__setattr__(self, "commands", cmds)

    def __call__(self, k: int) -> float:
        return self.commands[min(k // self.hops_per_command, len(self.commands) - 1)]


def command_schedule(commands: Sequence[float], hops_per_command: int) -> CommandSchedule:
    """``hop index -> commanded apex`` [m] (see :class:`CommandSchedule`).

    Parameters
    ----------
    commands : sequence of float
        Commanded apexes in turn [m].
    hops_per_command : int
        Hops flown at each command.

    Returns
    -------
    CommandSchedule
    """
    return CommandSchedule(tuple(commands), int(hops_per_command))


class ApexRegulator:
    """The run-time apex loop of one closed-loop run (holds its hop-level state).

    Parameters
    ----------
    design : ApexLoopDesign
    command : callable
        ``hop index -> commanded apex`` [m].
    """

    def __init__(self, design: ApexLoopDesign, command: Callable[[int], float]):
        self.design = design
        self.command = command
        self.state = RegulatorState()
        self.hop = -1
        self.log: list[tuple[float, float, float, float]] = []  # (command, measured, knob, bias)

    def next_hop(self, measured: float):
        """At an apex: the feed-forward of the hop that starts now and its touchdown-angle feedback (or None).

        Advances the hop counter, steps the loop state and logs ``(command, measured, knob, bias)``.

        Parameters
        ----------
        measured : float
            Measured apex foot clearance [m].

        Returns
        -------
        tuple of (FeedForward, PlacementGains or None)
        """
        self.hop += 1
        r = float(self.command(self.hop))
        u, self.state = self.design.step(self.state, measured, r)
        self.log.append((r, float(measured), float(u), float(self.state.bias)))
        return self.design.feedforward(u, r), self.design.placement(r)

    def describe(self) -> dict:
        """Inputs of this object for result files."""
        return {"kind": "apex_loop", "knob": self.design.knob.describe(), "pole": self.design.pole,
                "bias_gain": self.design.bias_gain, "enabled": self.design.enabled}
