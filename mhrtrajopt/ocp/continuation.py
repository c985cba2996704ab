"""Continuation over the target height: an efficiency curve from one built NLP."""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import numpy as np

from mhrtrajopt.io import atomic_savefig, atomic_write_json, atomic_write_text, csv_text, pyplot
from mhrtrajopt.ocp.problem import HopProblem, ProblemKind
from mhrtrajopt.ocp.solve import HopOptimizer, OCPFailure

__all__ = ["EfficiencyCurve", "efficiency_curve"]


@dataclass(frozen=True)
class EfficiencyCurve:
    """Optimal TWR_cyc against target height (one row per height, failures kept with their reason)."""

    problem: HopProblem
    rows: tuple

    def heights(self) -> np.ndarray:
        return np.array([r["height"] for r in self.rows])

    def twr_cyc(self) -> np.ndarray:
        return np.array([r["twr_cyc"] for r in self.rows])

    def to_csv(self) -> str:
        keys = ["height", "status", "twr_cyc", "alpha_r", "electrical_energy", "impulse", "iterations",
                "t_wall_ipopt", "warm_start", "apex_height_error", "reason"]
        return csv_text(keys, ([r.get(k) for k in keys] for r in self.rows))

    def plot(self):
        plt = pyplot()

        fig, ax = plt.subplots(figsize=(6, 4))
        ok = [r for r in self.rows if r["status"] == "solved"]
        ax.plot([r["height"] for r in ok], [100 * r["twr_cyc"] for r in ok], "o-", label="optimal schedule")
        ax.set_xlabel("hop height [m]")
        ax.set_ylabel("TWR_cyc [%]")
        ax.set_title(f"{self.problem.name}: alpha_max = {100 * self.problem.alpha_limit:.0f} %")
        ax.grid(alpha=0.3)
        ax.legend()
        fig.tight_layout()
        return fig

    def save(self, out_dir: str | Path) -> dict[str, Path]:
        from mhrtrajopt import __version__

        out = Path(out_dir)
        paths = {
            "csv": atomic_write_text(out / "efficiency.csv", self.to_csv()),
            "json": atomic_write_json(out / "efficiency.json", {"version": __version__,
                                                                 "robot": self.problem.robot.to_dict(),
                                                                 "problem": self.problem.to_dict(),
                                                                 "rows": list(self.rows)}),
        }
        paths["png"] = atomic_savefig(self.plot(), out / "efficiency.png", dpi=110)
        return paths


def efficiency_curve(problem: HopProblem, heights: Sequence[float], *, verify: bool = True,
                     optimizer: HopOptimizer | None = None) -> EfficiencyCurve:
    """Solve a periodic problem along ``heights`` [m], each warm-started from the previous one.

    A step that fails warm is retried cold (simulated guess); if that fails
    too it is recorded as failed with the reason, and the next step warm-starts
    from the last converged solution.
    """
    if problem.kind not in (ProblemKind.PERIODIC, ProblemKind.PLANAR):
        raise ValueError(f"continuation over height needs kind 'periodic' or 'planar', not {problem.kind.value!r}")
    opt = optimizer or HopOptimizer(problem)
    rows = []
    for h in heights:
        prob = problem.with_values(height=float(h))
        row = {"height": float(h)}
        try:
            try:
                sol = opt.solve(prob, verify=verify)
            except OCPFailure:
                sol = opt.solve(prob, warm_start=False, verify=verify)
            v = sol.verification or {}
            row.update(status="solved", twr_cyc=sol.twr_cyc, alpha_r=sol.metrics["alpha_r"][0],
                       electrical_energy=sol.metrics["electrical_energy"], impulse=sol.metrics["impulse"],
                       iterations=sol.solver_stats["iterations"], t_wall_ipopt=sol.solver_stats["t_wall_ipopt"],
                       warm_start=sol.solver_stats["warm_start"],
                       apex_height_error=v.get("max_apex_height_error", math.nan), reason="")
        except (OCPFailure, RuntimeError, ValueError) as err:
            row.update(status="failed", twr_cyc=math.nan, reason=str(err))
        rows.append(row)
    return EfficiencyCurve(problem=problem, rows=tuple(rows))
