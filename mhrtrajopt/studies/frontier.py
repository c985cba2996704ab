"""The optimal frontier and optimal climbs: what an optimised thrust schedule buys.

* :func:`frontier_map`: optimal ``TWR_cyc`` against hop height for several
  thrust limits ``alpha_max``, beside the best prescribed strategy (C1, C2 or
  C3 at any ``alpha_p <= alpha_max``) at each point; the saving, and where a
  higher thrust limit stops paying because drag grows with speed.
* :func:`climb_comparison`: the minimum-``TWR_cyc`` N-hop climb (optimiser,
  ``chain`` problem) against the constant-``alpha_p`` C1 climb over the same
  hops.

A thrust limit above the robot's own ``alpha_max`` is modelled by raising
``thrust_max_per_motor`` on a copy of the robot (stated in every row).
Optimiser sweeps build one NLP per worker (the robot parameters are NLP
parameters, so all limits share it) and warm-start along the heights of a
limit.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from typing import Any, Sequence

import numpy as np

from mhrtrajopt.studies.grids import check_grid, grid_error
from mhrtrajopt.studies.map_result import MapResult
from mhrtrajopt.sweep.engine import CaseFailed, raise_if_interrupted, run_sweep
from mhrtrajopt.errors import InvalidInput
from mhrtrajopt.io import pyplot
from mhrtrajopt.model.parameters import Robot, resolve_robot
from mhrtrajopt.plotting import finish, legend_outside, styled

__all__ = ["FRONTIER_HEIGHTS", "FRONTIER_ALPHAS", "FrontierSolve", "FrontierMap", "frontier_map",
           "climb_comparison"]

#: Heights of the frontier [m].
FRONTIER_HEIGHTS = (0.5, 1.0, 2.0, 3.0, 4.0, 6.0, 8.0)
#: Thrust limits of the frontier [-].
FRONTIER_ALPHAS = (1.0, 1.25, 1.5, 2.0, 4.0)


class FrontierSolve:
    """Sweep kind: the optimum and the best prescribed strategy at ``(alpha_max, height)``.

    Parameters
    ----------
    robot : Robot
        The robot; each case uses a copy with ``thrust_max_per_motor`` set for its ``alpha_max``.
    compare : bool, optional
        Also find the best prescribed strategy (C1, C2 or C3) and the saving against it.
    """

    kind = "optimal_frontier"
    units = {"alpha_max": "-", "height": "m", "thrust_max_per_motor": "N", "twr_cyc_opt": "-", "alpha_r_opt": "-",
             "electrical_energy_opt": "J", "apex_height_error": "m", "iterations": "-", "best_alpha_p": "-",
             "twr_cyc_best": "-", "saving_pct": "%"}

    def __init__(self, robot: Robot, compare: bool = True) -> None:
        self.robot = robot
        self.compare = compare
        self._opt = None
        self._last = None

    @property
    def params(self) -> dict[str, Any]:
        """Shared settings of every case (part of the cache key): robot, ``compare`` and problem."""
        return {"robot": self.robot.to_dict(), "compare": self.compare, "problem": "periodic, default mesh"}

    def setup(self) -> None:
        """Build the optimiser (one periodic NLP per worker; the robot parameters are NLP parameters)."""
        from mhrtrajopt.ocp import HopOptimizer, HopProblem

        self._opt = HopOptimizer(HopProblem(kind="periodic", robot=self.robot, height=1.0))

    def start_chunk(self) -> None:
        """Start a new run of contiguous cases: the next solve starts cold."""
        self._last = None

    def observe(self, inputs, outputs, ok) -> None:  # a cached case: the next one starts cold
        """Take note of a cached case of the chunk: the next case starts cold.

        Parameters
        ----------
        inputs : mapping
            The cached case's inputs (unused).
        outputs : mapping
            Its outputs (unused: a cached case holds no solution to warm-start from).
        ok : bool
            Whether it succeeded (unused).
        """
        self._last = None

    def __call__(self, inputs) -> dict[str, Any]:
        from mhrtrajopt.errors import OCPFailure, VerificationFailed
        from mhrtrajopt.ocp.compare import compare_with_strategies

        if self._opt is None:
            self.setup()
        alpha, h = float(inputs["alpha_max"]), float(inputs["height"])
        robot = self.robot.with_alpha_max(alpha)
        prob = self._opt.problem.with_values(robot=robot, height=h, alpha_max=None)
        try:
            sol = self._opt.solve(prob, initial_guess=self._last, warm_start=False)
        except OCPFailure:
            raise_if_interrupted()  # a Ctrl-C inside IPOPT comes back as a failed solve: stop, never retry it
            try:
                sol = self._opt.solve(prob, warm_start=False)
            except (OCPFailure, VerificationFailed) as err:
                self._last = None
                raise_if_interrupted()
                raise CaseFailed(str(err)) from None
        except VerificationFailed as err:
            self._last = None
            raise CaseFailed(str(err)) from None
        self._last = sol
        out = {
            "thrust_max_per_motor": robot.thrust_max_per_motor,
            "twr_cyc_opt": sol.twr_cyc, "alpha_r_opt": sol.metrics["alpha_r"][0],
            "electrical_energy_opt": sol.metrics["electrical_energy"],
            "apex_height_error": sol.verification.max_apex_height_error,
            "iterations": sol.solver_stats["iterations"],
        }
        if self.compare:
            cmp = compare_with_strategies(sol)
            best = cmp.best
            out.update(
                best_criterion=best.criterion if best else None,
                best_alpha_p=best.alpha_p if best else None,
                twr_cyc_best=best.twr_cyc if best else None,
                saving_pct=cmp.saving_vs_best_pct,
            )
        return out


@dataclass(frozen=True, repr=False)  # the summary of MapResult
class FrontierMap(MapResult):
    """Optimal and best-prescribed ``TWR_cyc`` over height for each thrust limit."""

    def curves(self) -> dict[float, dict[str, np.ndarray]]:
        """The frontier's curves, by thrust limit.

        Returns
        -------
        dict of float to dict of str to numpy.ndarray
            ``{alpha_max: {"height": [m], "opt": [-], "best": [-]}}``: the optimal and the best prescribed
            ``TWR_cyc`` at each height (NaN where a case failed).
        """
        out: dict[float, dict[str, list]] = {}
        for rec in self.sweep:
            c = out.setdefault(rec.inputs["alpha_max"], {"height": [], "opt": [], "best": []})
            c["height"].append(rec.inputs["height"])
            c["opt"].append(rec.outputs.get("twr_cyc_opt") if rec.ok else np.nan)
            c["best"].append(rec.outputs.get("twr_cyc_best") if rec.ok else np.nan)
        return {a: {k: np.array(v, dtype=float) for k, v in c.items()} for a, c in out.items()}

    @styled
    def figure(self):
        """Optimal and best-prescribed TWR_cyc over height, one colour per thrust limit; returns the figure."""
        plt = pyplot()

        fig, ax = plt.subplots(figsize=(9.5, 4.8))
        colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
        for k, (alpha, c) in enumerate(sorted(self.curves().items())):
            col = colours[k % len(colours)]
            ax.plot(c["height"], 100 * c["opt"], "o-", color=col, label=f"optimal, alpha_max = {100 * alpha:.0f} %")
            ax.plot(c["height"], 100 * c["best"], "x--", color=col, alpha=0.7)
        ax.plot([], [], "kx--", label="best prescribed (C1/C2/C3)")
        ax.set_xlabel("hop height (apex foot clearance) [m]")
        ax.set_ylabel("cycle-mean thrust-to-weight TWR_cyc [%]")
        legend_outside(ax)
        return finish(fig, title=f"Optimal frontier ({self.inputs.get('robot_name', '')}): the least TWR_cyc over "
                                 "hop height",
                      caption="Solid: the optimiser's schedule at each thrust limit alpha_max; dashed, same colour: "
                              "the best of the paper's prescribed strategies C1, C2, C3 at that limit.")

    def summary(self) -> str:
        lines = [super().summary()]
        for alpha, c in sorted(self.curves().items()):
            cells = ", ".join(f"{h:g} m: {100 * o:.1f}%" for h, o in zip(c["height"], c["opt"]) if np.isfinite(o))
            lines.append(f"  alpha_max {100 * alpha:.0f} %: {cells}")
        return "\n".join(lines)


def frontier_map(robot: str | Robot = "R1", heights: Sequence[float] = FRONTIER_HEIGHTS,
                 alphas: Sequence[float] = FRONTIER_ALPHAS, *, compare: bool = True, ideal_motors: bool = False,
                 **sweep_kwargs: Any) -> FrontierMap:
    """Optimal ``TWR_cyc`` over ``heights`` [m] for each thrust limit in ``alphas`` [-].

    Cases run alpha-major, one chunk per limit, so each worker warm-starts
    along the heights of its limit. The map has no ``infeasible`` status: a
    solve that fails does not prove that no hop exists, so every case without
    an optimum is ``failed`` (its reason is the optimiser's message).

    Parameters
    ----------
    robot : str or Robot
        A preset name, a robot file or robot parameters (see :func:`resolve_robot`).
    heights : sequence of float
        Hop heights, > 0 and increasing [m].
    alphas : sequence of float
        Thrust limits ``alpha_max`` [-], > 0.
    compare : bool
        Also find the best prescribed strategy at each point.
    ideal_motors : bool
        Must be False: the frontier uses the optimiser's motor-lag model.
    **sweep_kwargs : Any
        Passed on to :func:`~mhrtrajopt.sweep.engine.run_sweep` (``workers``, ``cache_dir``, ...;
        ``chunksize`` defaults to the number of heights).

    Returns
    -------
    FrontierMap

    Raises
    ------
    InvalidInput
        ``ideal_motors`` is set or a grid is invalid.
    """
    name = robot if isinstance(robot, str) else "robot"
    rob = resolve_robot(robot)
    if ideal_motors:
        raise InvalidInput("the frontier uses the optimiser's motor-lag model; ideal_motors is not supported here")
    heights = check_grid(heights, "frontier heights", "m", above=0.0, increasing=True)
    alphas = check_grid(alphas, "frontier thrust limits alpha_max", "-", above=0.0)
    cases = [{"alpha_max": a, "height": h} for a in alphas for h in heights]
    sweep_kwargs.setdefault("chunksize", len(heights))
    sweep = run_sweep(cases, FrontierSolve(rob, compare=compare), **sweep_kwargs)
    return FrontierMap(kind="frontier", sweep=sweep,
                       inputs={"robot_name": name, "robot": rob.to_dict(), "heights": list(heights),
                               "alphas": list(alphas), "compare": compare,
                               "note": "limits above the robot's own alpha_max raise thrust_max_per_motor"})


def climb_comparison(robot: str | Robot = "R1", h_start: float = 1.0, h_end: float = 4.0,
                     hops: Sequence[int] = (2, 3, 4, 5)) -> list[dict[str, Any]]:
    """The optimal N-hop climb against a constant-``alpha_p`` C1 climb, for each N in ``hops``.

    Each row: N, the C1 ``alpha_p`` that reaches ``h_end`` in N hops (or the
    reason it cannot), its ``TWR_cyc`` and electrical energy over the climb,
    and the optimiser's (minimum ``TWR_cyc``, chain problem).

    Parameters
    ----------
    robot : str or Robot
        A preset name, a robot file or robot parameters (see :func:`resolve_robot`).
    h_start : float
        Apex height the climb starts from [m].
    h_end : float
        Apex height the climb ends at [m].
    hops : sequence of int
        Numbers of hops to compare.

    Returns
    -------
    list of dict
        One row per N (``TWR_cyc`` [-], electrical energy [J], NaN and a status where a climb fails).
    """
    from mhrtrajopt.errors import VerificationFailed
    from mhrtrajopt.ocp import HopProblem, OCPFailure, solve
    from mhrtrajopt.ocp.guess import c1_guess_simulation

    rob = resolve_robot(robot)
    rows = []
    for n in hops:
        row: dict[str, Any] = {"hops": int(n), "h_start": h_start, "h_end": h_end}
        sim, alpha = c1_guess_simulation(rob, h_start, h_end, int(n), rob.alpha_max)
        done = sim.completed_hops
        if sim.termination == "completed" and abs(done[-1].h_r - h_end) < 1e-3:
            impulse = sum(h.impulse for h in done)
            t = sum(sum(h.durations.values()) for h in done)
            row.update(c1_alpha_p=alpha, c1_twr_cyc=impulse / (rob.weight * t),
                       c1_electrical_energy=sum(h.electrical_energy for h in done), c1_status="ok")
        else:
            row.update(c1_alpha_p=alpha, c1_twr_cyc=math.nan, c1_electrical_energy=math.nan,
                       c1_status=f"C1 cannot climb to {h_end:g} m in {n} hops")
        try:
            sol = solve(HopProblem(kind="chain", robot=rob, h_start=h_start, h_end=h_end, hops=int(n)))
            row.update(opt_twr_cyc=sol.twr_cyc, opt_electrical_energy=sol.metrics["electrical_energy"],
                       opt_apex_heights=sol.metrics["h_end"],
                       opt_apex_error=sol.verification.max_apex_height_error, opt_status="ok")
        except (OCPFailure, VerificationFailed) as err:
            row.update(opt_twr_cyc=math.nan, opt_electrical_energy=math.nan, opt_status=str(err))
        rows.append(row)
    return rows


_FRONTIER_GRID = "HEIGHTS/ALPHAS: heights in m and thrust limits in %, e.g. 0.5,1,2,4,8/100,150,400"


def _build_frontier(robots: Sequence[str], grid: str | None, **kwargs: Any):
    if len(robots) != 1:
        raise InvalidInput(f"the frontier is made for one robot; got {len(robots)}: {', '.join(map(str, robots))}")
    if kwargs.pop("ideal_motors", False):
        raise InvalidInput("the frontier uses the optimiser's motor-lag model; --ideal-motors is not supported for it")
    heights, alphas = FRONTIER_HEIGHTS, FRONTIER_ALPHAS
    if grid:
        m = re.fullmatch(r"\s*([\d.,\s]+)/([\d.,\s]+)\s*", grid)
        try:
            heights = [float(v) for v in m.group(1).split(",") if v.strip()]
            percents = [float(v) for v in m.group(2).split(",") if v.strip()]
        except (AttributeError, ValueError):
            raise grid_error("frontier", grid, _FRONTIER_GRID) from None
        heights = check_grid(heights, "--grid heights", "m", above=0.0, increasing=True)
        # a thrust limit below 10 % of the weight cannot hop: such values are fractions typed for percentages
        percents = check_grid(percents, "--grid thrust limits (in % of the weight, 100 = the weight)", "%",
                              at_least=10.0)
        alphas = [p / 100 for p in percents]
    return frontier_map(robots[0], heights, alphas, **kwargs)
