"""An optimal thrust schedule as the feed-forward of a feedback controller."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from mhrtrajopt.piecewise import PPoly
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
        for ph in sol.hops[self.hop]:
            t_cmd, u1, _ = sol.command_thrust(self.hop, ph.phase)
            T = ph.duration
            tr = sol.problem.phase_transcription(ph.phase)
            grid[ph.phase] = (T, tr.control_interpolant((t_cmd - ph.t[0]) / T, u1[None, :]))
        object.__setattr__(self, "_grid", grid)

    def __call__(self, phase: Phase, t: float) -> tuple[float, float]:
        T, interp = self._grid[Phase.parse(phase).value]
        tau = min(max(t / T, 0.0), 1.0)
        return float(max(0.0, interp(tau)[0])), 0.0

    def playback_profiles(self) -> dict[str, tuple[float, PPoly]]:
        """Per phase ``(duration [s], PPoly of (U1, U2) [N] in normalised time)`` that this schedule plays.

        The form of :class:`mhrtrajopt.ocp.verify.PlaybackPolicy` (``U2`` zero), so a policy flying
        this feed-forward alone runs on the compiled simulator.

        Returns
        -------
        dict
            By phase name.
        """
        out = {}
        for name, (T, interp) in self._grid.items():
            c = np.asarray(interp.c, dtype=float)
            out[name] = (T, PPoly(np.concatenate([c, np.zeros_like(c)], axis=2), np.asarray(interp.x, dtype=float)))
        return out

    @property
    def height(self) -> float:
        """Apex foot clearance the schedule starts its hop from [m]."""
        return float(self.solution.problem.start_height)

    def describe(self) -> dict:
        """Inputs of this feed-forward for result files."""
        sol = self.solution
        return {"kind": "optimal schedule", "problem": sol.problem.name, "hop": self.hop,
                "twr_cyc_optimal": sol.twr_cyc}
