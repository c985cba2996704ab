"""An optimal thrust schedule as the feed-forward of a feedback controller."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from mhrtrajopt.sim.policy import Phase

__all__ = ["OptimalFeedForward"]


@dataclass(frozen=True)
class OptimalFeedForward:
    """The optimum's *commanded* collective thrust as ``(phase, t_in_phase) -> (U1, 0)`` [N].

    The commands are what a robot sends to its motors (the lag is the
    motors' own); between collocation points they follow the transcription's
    control interpolant (piecewise quadratic through knot, midpoint and knot
    for Hermite-Simpson, linear otherwise); past a phase's optimal duration
    the last command is held. Use it as the
    ``feedforward`` of :func:`mhrtrajopt.control.run_closed_loop` or of the
    controllers in :mod:`mhrtrajopt.control.controller`.

    Parameters
    ----------
    solution : OCPSolution
        A solved (periodic) hop.
    hop : int
        Which hop of the solution to play [-].
    """

    solution: object
    hop: int = 0
    _grid: dict = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        sol = self.solution
        if not 0 <= self.hop < len(sol.hops):
            raise ValueError(f"hop = {self.hop!r} is not allowed: the solution has hops 0..{len(sol.hops) - 1}")
        grid = {}
        quadratic = sol.problem.transcription.describe()["method"] == "hermite-simpson"
        for ph in sol.hops[self.hop]:
            t_cmd, f12, f34 = sol.commands[self.hop][ph.phase]
            grid[ph.phase] = (np.asarray(t_cmd) - ph.t[0], np.asarray(f12) + np.asarray(f34), quadratic)
        object.__setattr__(self, "_grid", grid)

    def __call__(self, phase: Phase, t: float) -> tuple[float, float]:
        t_grid, u1, quadratic = self._grid[Phase.parse(phase).value]
        if not quadratic or not t_grid[0] < t < t_grid[-1]:
            return float(np.interp(t, t_grid, u1)), 0.0
        k = min(int(np.searchsorted(t_grid[::2], t, side="right")) - 1, (t_grid.size - 1) // 2 - 1)
        ta, tm, tb = t_grid[2 * k: 2 * k + 3]
        ua, um, ub = u1[2 * k: 2 * k + 3]
        la = (t - tm) * (t - tb) / ((ta - tm) * (ta - tb))
        lm = (t - ta) * (t - tb) / ((tm - ta) * (tm - tb))
        lb = (t - ta) * (t - tm) / ((tb - ta) * (tb - tm))
        return float(max(0.0, ua * la + um * lm + ub * lb)), 0.0

    @property
    def height(self) -> float:
        """Apex foot clearance the schedule starts its hop from [m]."""
        return float(self.solution.problem.start_height)

    def describe(self) -> dict:
        """Inputs of this feed-forward for result files."""
        sol = self.solution
        return {"kind": "optimal schedule", "problem": sol.problem.name, "hop": self.hop,
                "twr_cyc_optimal": sol.twr_cyc}

