"""Strategy comparisons: the paper's prescribed-TWR study (Fig. 3) and its height-ratio maps (Fig. 7).

* :func:`prescribed_twr_table` (Fig. 3): for each height and prescribed
  thrust-to-weight, the steady state (``delta_rd = 1``) and its ``alpha_r*``
  and ``TWR_cyc``. The entry ``"alpha_r*"`` is C1, thrust over the whole
  rebound, with the commanded ``alpha_p`` found for the height; every other
  entry is C3 at that ``alpha_p``, its on-time found for the height.
* :func:`height_ratio_map` (Fig. 7a): one hop per ``(alpha_p, h_d)`` of a
  grid for C1/C2, giving ``delta_rd`` over the achieved ``alpha_r*`` and ``h_d``.
* :func:`steady_curves` (Fig. 7b): ``TWR_cyc`` over ``alpha_r*`` of the
  steady states of each strategy across heights.

The robot's thrust limit
------------------------
The paper's Fig. 3 goes up to ``alpha_p = 400 %``, far above what the robot's
motors give (``alpha_max`` is about 146 % for R1 at the default
``thrust_max_per_motor``). For a prescribed value above ``alpha_max`` the
steady state is computed on a *copy of the robot with the motor thrust limit
raised* to exactly that value (nothing else changes); every such row says
so (``thrust_limit_raised``, ``thrust_max_per_motor_N``) and
:attr:`CompareResult.notes` and the figures repeat it.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from mhrtrajopt.display import compact_repr
from mhrtrajopt.studies.calibration import load_experiments
from mhrtrajopt.studies.maps import check_grid
from mhrtrajopt.errors import InvalidInput, Unreachable
from mhrtrajopt.steady.steady_state import NO_SERIES_OPTIONS, HopFailedError, apex_map, find_steady_state
from mhrtrajopt.model.parameters import PAPER_TABLE_FIELDS, Robot, paper_robot
from mhrtrajopt.sim.simulator import SimulationOptions
from mhrtrajopt.sim.strategies import Criterion, make_strategy

__all__ = [
    "FIG3_HEIGHTS",
    "FIG3_ALPHA_P",
    "ALPHA_R_STAR",
    "CompareResult",
    "paper_robot",
    "prescribed_twr_table",
    "height_ratio_map",
    "steady_curves",
    "run_compare",
    "check_compare_inputs",
    "experiment_points",
]

#: Heights of the paper's Fig. 3 [m].
FIG3_HEIGHTS = (1.0, 2.0, 4.0, 8.0)
#: The marker for "C1 over the whole rebound" in the prescribed list.
ALPHA_R_STAR = "alpha_r*"
#: Prescribed thrust-to-weight values of the paper's Fig. 3 [-] (after the C1 entry).
FIG3_ALPHA_P: tuple[str | float, ...] = (ALPHA_R_STAR, 0.80, 0.90, 0.99, 1.25, 1.50, 2.00, 4.00)


def _robot_columns(robot: Robot, label: str) -> dict[str, Any]:
    return {"robot": label, "tau_motor_s": robot.tau_motor, "b_stance_Ns_per_m": robot.b_stance,
            "k_drag_Ns2_per_m2": robot.k_drag, "thrust_max_per_motor_N": robot.thrust_max_per_motor,
            "robot_alpha_max_pct": 100.0 * robot.alpha_max}


def _raised(robot: Robot, alpha_p: float) -> tuple[Robot, bool]:
    """The robot, or a copy whose thrust limit is raised to exactly ``alpha_p`` when it is above ``alpha_max``."""
    if alpha_p <= robot.alpha_max:
        return robot, False
    raised, target = robot.with_alpha_max(alpha_p), alpha_p
    for _ in range(4):  # the motor thrust rebuilt from alpha_max can round it an ulp below: ask for an ulp more
        if raised.alpha_max >= alpha_p:
            break
        target = math.nextafter(target, math.inf)
        raised = robot.with_alpha_max(target)
    return raised, True


def prescribed_twr_table(robot: Robot, *, robot_label: str = "robot", heights: Sequence[float] = FIG3_HEIGHTS,
                         alpha_p_values: Sequence[str | float] = FIG3_ALPHA_P,
                         options: SimulationOptions | None = None) -> list[dict[str, Any]]:
    """Steady states at each height for each prescribed thrust-to-weight (the paper's Fig. 3).

    Parameters
    ----------
    robot : Robot
        Robot (its motor lag applies).
    robot_label : str
        Name of the robot written into every row.
    heights : sequence of float
        Heights to hold [m].
    alpha_p_values : sequence of {"alpha_r*"} or float
        ``"alpha_r*"`` (C1, whole rebound) or a prescribed C3 thrust-to-weight [-] (> 0).
    options : SimulationOptions, optional
        Simulation options.

    Returns
    -------
    list of dict
        One row per (height, entry): inputs (robot label and parameters,
        criterion, ``alpha_p``, height, whether the thrust limit was raised)
        and results (``on_time``, ``alpha_r*``, ``TWR_cyc`` [%], electrical
        energy per hop [J], ``status``).
    """
    opts = options or NO_SERIES_OPTIONS
    rows = []
    for h in heights:
        guesses: dict[Criterion, float] = {}  # the last value of each strategy's free parameter at this height
        for spec in alpha_p_values:
            if isinstance(spec, str):
                if spec != ALPHA_R_STAR:
                    raise ValueError(f"alpha_p entry {spec!r}: valid entries are {ALPHA_R_STAR!r} or a number > 0")
                rob, raised, crit, alpha = robot, False, Criterion.C1, None
            else:
                alpha = float(spec)
                if not (math.isfinite(alpha) and alpha > 0):
                    raise ValueError(f"alpha_p entry {spec!r} is not allowed: a prescribed alpha_p must be > 0")
                rob, raised = _raised(robot, alpha)
                crit = Criterion.C3
            row = {**_robot_columns(rob, robot_label), "thrust_limit_raised": raised, "height_m": float(h),
                   "entry": spec if isinstance(spec, str) else f"{100 * alpha:g}", "criterion": crit.value}
            try:
                ss = find_steady_state(rob, h, crit, alpha_p=alpha, options=opts, guess=guesses.get(crit),
                                       explain_unreachable=False)
                guesses[crit] = ss.value
            except (Unreachable, HopFailedError) as err:
                row.update(alpha_p_pct=None if alpha is None else 100 * alpha, on_time_s=None, alpha_r_pct=None,
                           twr_cyc_pct=None, delta_rd=None, electrical_energy_J=None,
                           status=f"unreachable: {str(err).split('. ')[0]}")
                rows.append(row)
                continue
            row.update(alpha_p_pct=100 * ss.alpha_p, on_time_s=ss.on_time, alpha_r_pct=100 * ss.alpha_r,
                       twr_cyc_pct=100 * ss.twr_cyc, delta_rd=ss.delta_rd,
                       electrical_energy_J=ss.hop.electrical_energy, status="ok")
            rows.append(row)
    return rows


def height_ratio_map(robot: Robot, *, robot_label: str = "robot", criteria: Sequence[str] = ("C1", "C2"),
                     alpha_p: Sequence[float] | None = None, heights: Sequence[float] | None = None,
                     threshold: float = 1.0, options: SimulationOptions | None = None) -> list[dict[str, Any]]:
    """One hop per ``(criterion, alpha_p, h_d)``: ``delta_rd`` over ``alpha_r*`` and ``h_d`` (Fig. 7a).

    Parameters
    ----------
    robot : Robot
        Robot.
    robot_label : str
        Name of the robot written into every row.
    criteria : sequence of {"C1", "C2"}
        Strategies with ``alpha_p`` as parameter.
    alpha_p : sequence of float, optional
        Commanded thrust-to-weight grid [-] (default 0 to 0.95 in 0.05 steps, capped at ``alpha_max``).
    heights : sequence of float, optional
        Drop heights [m] (default 0.5 to 4 m, 8 points).
    threshold : float
        C2 switch-off speed [m/s].
    options : SimulationOptions, optional
        Simulation options.
    """
    opts = options or NO_SERIES_OPTIONS
    alphas = np.round(np.arange(0.0, 0.951, 0.05), 10) if alpha_p is None else np.asarray(alpha_p, dtype=float)
    hs = np.linspace(0.5, 4.0, 8) if heights is None else np.asarray(heights, dtype=float)
    def varies_alpha_p(crit: Criterion) -> bool:  # alpha_p is the strategy's one free parameter
        param = make_strategy(crit, robot, threshold=threshold, on_time=0.0).free_parameter(robot)
        return param is not None and param.name == "alpha_p"

    rows = []
    for name in criteria:
        crit = Criterion.parse(name)
        if not varies_alpha_p(crit):
            valid = ", ".join(c.value for c in Criterion if varies_alpha_p(c))
            raise ValueError(f"criterion {crit.value} has no alpha_p-only map; valid: {valid}")
        for a in alphas:
            policy = make_strategy(crit, robot, alpha_p=float(a), threshold=threshold)
            for h in hs:
                hop = apex_map(robot, policy, float(h), opts)
                rows.append({**_robot_columns(robot, robot_label), "criterion": crit.value,
                             "threshold_m_per_s": getattr(policy, "threshold", 0.0),
                             "alpha_p_pct": 100 * float(a), "h_d_m": float(h), "delta_rd": hop.delta_rd,
                             "alpha_r_pct": 100 * hop.alpha_r, "twr_cyc_pct": 100 * hop.twr_cyc,
                             "status": "ok" if hop.completed else f"failed: {hop.failure}"})
    return rows


def steady_curves(robot: Robot, *, robot_label: str = "robot", heights: Sequence[float] = (0.5, 1.0, 1.5, 2.0, 3.0, 4.0),
                  c3_alpha_p: Sequence[float] = (0.80, 0.99, 1.25), threshold: float = 1.0,
                  options: SimulationOptions | None = None) -> list[dict[str, Any]]:
    """Steady states of C1, C2 and C3 (at each ``c3_alpha_p``) across heights: ``TWR_cyc`` over ``alpha_r*`` (Fig. 7b).

    Parameters
    ----------
    robot : Robot
        Robot (a C3 ``alpha_p`` above its ``alpha_max`` uses a copy with the thrust limit raised to it).
    robot_label : str
        Name of the robot written into every row.
    heights : sequence of float
        Heights to hold [m].
    c3_alpha_p : sequence of float
        Prescribed thrust-to-weight ratios of the C3 curves [-].
    threshold : float
        C2 switch-off speed [m/s].
    options : SimulationOptions, optional
        Simulation options (default :data:`NO_SERIES_OPTIONS`).

    Returns
    -------
    list of dict
        One row per (strategy, height): robot columns, criterion, height and the
        steady state (``alpha_p_pct``, ``on_time_s``, ``alpha_r_pct``,
        ``twr_cyc_pct``) or None with an ``unreachable: ...`` status.
    """
    opts = options or NO_SERIES_OPTIONS
    cases: list[tuple[Criterion, float | None]] = [(Criterion.C1, None), (Criterion.C2, None)]
    cases += [(Criterion.C3, float(a)) for a in c3_alpha_p]
    rows = []
    for crit, alpha in cases:
        rob, raised = _raised(robot, alpha) if alpha is not None else (robot, False)
        # the strategy to hold each height with: its free parameter's value (0 here) is what the search finds
        strategy = make_strategy(crit, rob, alpha_p=0.0 if alpha is None else alpha, threshold=threshold, on_time=0.0)
        guess = None
        for h in heights:
            row = {**_robot_columns(rob, robot_label), "thrust_limit_raised": raised, "criterion": crit.value,
                   "threshold_m_per_s": getattr(strategy, "threshold", 0.0), "height_m": float(h)}
            try:
                ss = find_steady_state(rob, h, strategy, options=opts, guess=guess, explain_unreachable=False)
            except (Unreachable, HopFailedError) as err:
                row.update(alpha_p_pct=None if alpha is None else 100 * alpha, on_time_s=None, alpha_r_pct=None,
                           twr_cyc_pct=None, status=f"unreachable: {str(err).split('. ')[0]}")
                rows.append(row)
                continue
            guess = ss.value
            row.update(alpha_p_pct=100 * ss.alpha_p, on_time_s=ss.on_time, alpha_r_pct=100 * ss.alpha_r,
                       twr_cyc_pct=100 * ss.twr_cyc, status="ok")
            rows.append(row)
    return rows


def experiment_points() -> list[dict[str, Any]]:
    """The paper's experiment rows for overlays (percent for thrust ratios)."""
    return [{"robot": r.robot, "criterion": r.criterion.value, "alpha_p_pct": 100 * r.alpha_p, "h_d_m": r.h_d,
             "h_d_sd_m": r.h_d_sd, "delta_rd": r.delta_rd, "delta_rd_sd": r.delta_rd_sd,
             "alpha_r_pct": 100 * r.alpha_r, "alpha_r_sd_pct": 100 * r.alpha_r_sd, "twr_cyc_pct": 100 * r.twr_cyc,
             "twr_cyc_sd_pct": 100 * r.twr_cyc_sd} for r in load_experiments()]


@dataclass(frozen=True)
class CompareResult:
    """Everything :func:`run_compare` computed, with its inputs."""

    robot: Robot
    robot_label: str
    fig3: list = field(repr=False)
    ratio_map: list = field(repr=False)
    curves: list = field(repr=False)
    experiments: list = field(repr=False)
    inputs: dict = field(default_factory=dict)
    notes: tuple[str, ...] = ()
    runtime: float = 0.0

    @property
    def overlaid_experiments(self) -> list:
        """The experiment rows of this robot (R1's for R1, R2's for R2; none for any other robot)."""
        name = paper_robot(self.robot)
        return [e for e in self.experiments if e["robot"] == name] if name else []

    __repr__ = compact_repr

    def save(self, out: str | Path) -> dict[str, Path]:
        """Write the CSV tables, ``compare.json`` and the figures into ``out`` (atomically).

        Parameters
        ----------
        out : str or Path
            The output folder.

        Returns
        -------
        dict of str to Path
            The files written, by name.
        """
        from mhrtrajopt.studies.compare_output import save_compare

        return save_compare(self, Path(out))


def _percent(value: Any) -> Any:
    """A thrust ratio [-] in percent for the messages (anything else as it is, for check_grid to refuse)."""
    return 100 * value if isinstance(value, (int, float)) and not isinstance(value, bool) else value


#: Parameter names of :func:`run_compare`, as :func:`check_compare_inputs` names them by default.
_NAMES = {k: k for k in ("heights", "alpha_p_values", "map_alpha_p", "map_heights", "curve_heights")}


def check_compare_inputs(robot: Robot, *, heights: Sequence[float], alpha_p_values: Sequence[str | float],
                         map_alpha_p: Sequence[float] | None, map_heights: Sequence[float] | None,
                         curve_heights: Sequence[float], names: dict[str, str] | None = None) -> dict[str, Any]:
    """Check every grid of :func:`run_compare` before any work; return them as floats.

    Parameters
    ----------
    robot : Robot
        The robot (the map's ``alpha_p`` may not exceed its ``alpha_max``).
    heights, map_heights, curve_heights : sequence of float
        As :func:`run_compare` takes them [m] (``map_heights`` may be None).
    alpha_p_values : sequence of {"alpha_r*"} or float
        As :func:`run_compare` takes them [-].
    map_alpha_p : sequence of float or None
        As :func:`run_compare` takes them [-].
    names : dict, optional
        How the caller names each of them in messages (e.g. ``{"map_heights": "--map-heights"}``).

    Returns
    -------
    dict
        The same keys, checked (``map_alpha_p`` and ``map_heights`` stay None when None).

    Raises
    ------
    InvalidInput
        Naming the grid, the bad value and what is allowed: the Fig. 3 heights
        and curve heights need at least one value each, every height > 0 [m]
        and given once; the map needs at least 2 strictly increasing drop
        heights and 2 strictly increasing ``alpha_p`` in ``[0, alpha_max]``
        (a contour map needs two points per axis); a prescribed ``alpha_p``
        is ``"alpha_r*"`` or a number > 0, each given once.
    """
    label = {**_NAMES, **(names or {})}
    out: dict[str, Any] = {
        "heights": check_grid(heights, label["heights"], "m", above=0.0),
        "curve_heights": check_grid(curve_heights, label["curve_heights"], "m", above=0.0),
        "map_heights": None if map_heights is None else check_grid(map_heights, label["map_heights"], "m",
                                                                    min_points=2, above=0.0, increasing=True),
    }
    bad = [spec for spec in alpha_p_values if isinstance(spec, str) and spec != ALPHA_R_STAR]
    if bad:
        raise InvalidInput(f"{label['alpha_p_values']} entry {bad[0]!r} is not allowed: valid entries are "
                           f"{ALPHA_R_STAR!r} or a prescribed alpha_p > 0")
    if not list(alpha_p_values):
        raise InvalidInput(f"{label['alpha_p_values']} has no entry: give {ALPHA_R_STAR!r} and/or values > 0")
    if list(alpha_p_values).count(ALPHA_R_STAR) > 1:
        raise InvalidInput(f"{label['alpha_p_values']} gives {ALPHA_R_STAR!r} more than once: give each entry once")
    check_grid([_percent(v) for v in alpha_p_values if not isinstance(v, str)], label["alpha_p_values"], "%",
               min_points=0, above=0.0)  # finite, > 0, each once (there may be none beside "alpha_r*")
    out["alpha_p_values"] = tuple(v if isinstance(v, str) else float(v) for v in alpha_p_values)
    out["map_alpha_p"] = None
    if map_alpha_p is not None:
        percents = check_grid([_percent(a) for a in map_alpha_p], label["map_alpha_p"], "%", min_points=2,
                              at_least=0.0, increasing=True)
        top = 100 * robot.alpha_max
        if percents[-1] > top * (1 + 1e-12):
            raise InvalidInput(f"{label['map_alpha_p']} reaches alpha_p = {percents[-1]:g} %, above the robot's "
                               f"alpha_max = {top:.4g} %: the map's alpha_p must lie in [0, {top:.4g}] %")
        out["map_alpha_p"] = [float(a) for a in map_alpha_p]
    return out


def run_compare(robot: Robot, *, robot_label: str = "robot", heights: Sequence[float] = FIG3_HEIGHTS,
                alpha_p_values: Sequence[str | float] = FIG3_ALPHA_P, map_alpha_p: Sequence[float] | None = None,
                map_heights: Sequence[float] | None = None, curve_heights: Sequence[float] = (0.5, 1.0, 1.5, 2.0,
                                                                                              3.0, 4.0),
                options: SimulationOptions | None = None) -> CompareResult:
    """Fig. 3 table, Fig. 7a map and Fig. 7b curves for one robot (see the module docstring).

    Every grid is checked before any work (:func:`check_compare_inputs`).

    Parameters
    ----------
    robot : Robot
        Robot.
    robot_label : str
        Name of the robot written into every row.
    heights : sequence of float
        Heights of the Fig. 3 table [m].
    alpha_p_values : sequence of {"alpha_r*"} or float
        Entries of the Fig. 3 table: ``"alpha_r*"`` (C1) or a prescribed C3 thrust-to-weight [-].
    map_alpha_p : sequence of float, optional
        Commanded thrust-to-weight grid of the Fig. 7a map [-] (default: :func:`height_ratio_map`'s).
    map_heights : sequence of float, optional
        Drop heights of the Fig. 7a map [m] (default: :func:`height_ratio_map`'s).
    curve_heights : sequence of float
        Heights of the Fig. 7b curves [m].
    options : SimulationOptions, optional
        Simulation options (default :data:`NO_SERIES_OPTIONS`).

    Returns
    -------
    CompareResult

    Raises
    ------
    InvalidInput
        A grid is invalid (see :func:`check_compare_inputs`).
    """
    from mhrtrajopt import __version__

    checked = check_compare_inputs(robot, heights=heights, alpha_p_values=alpha_p_values, map_alpha_p=map_alpha_p,
                                   map_heights=map_heights, curve_heights=curve_heights)
    heights, alpha_p_values, curve_heights = checked["heights"], checked["alpha_p_values"], checked["curve_heights"]
    map_alpha_p, map_heights = checked["map_alpha_p"], checked["map_heights"]
    t0 = time.perf_counter()
    fig3 = prescribed_twr_table(robot, robot_label=robot_label, heights=heights, alpha_p_values=alpha_p_values,
                                options=options)
    ratio = height_ratio_map(robot, robot_label=robot_label, alpha_p=map_alpha_p, heights=map_heights,
                             options=options)
    curves = steady_curves(robot, robot_label=robot_label, heights=curve_heights, options=options)
    raised = sorted({r["entry"] for r in fig3 + curves if r.get("thrust_limit_raised") and "entry" in r} |
                    {f"{r['alpha_p_pct']:g}" for r in curves if r.get("thrust_limit_raised")}, key=float)
    notes = []
    if raised:
        notes.append(
            f"prescribed alpha_p above the robot's alpha_max = {100 * robot.alpha_max:.4g} % "
            f"(thrust_max_per_motor = {robot.thrust_max_per_motor:g} N): {', '.join(raised)} %; those steady states "
            "use a copy of the robot with thrust_max_per_motor raised to exactly that alpha_p, nothing else "
            "changed (column thrust_limit_raised)"
        )
    unreachable = [r for r in fig3 + curves if r["status"] != "ok"]
    if unreachable:
        notes.append(f"{len(unreachable)} steady states cannot be reached (status column says why)")
    inputs = {"version": __version__, "robot_label": robot_label, "robot": robot.to_dict(),
              "heights_m": list(heights), "alpha_p_values": [v if isinstance(v, str) else float(v)
                                                             for v in alpha_p_values],
              "options": {"rtol": (options or NO_SERIES_OPTIONS).rtol, "atol": (options or NO_SERIES_OPTIONS).atol},
              "periodic_apex_thrust": True}
    return CompareResult(robot=robot, robot_label=robot_label, fig3=fig3, ratio_map=ratio, curves=curves,
                         experiments=experiment_points(), inputs=inputs, notes=tuple(notes),
                         runtime=time.perf_counter() - t0)
