"""Continuation over the target height: an efficiency curve from one built NLP."""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import numpy as np

from mhrtrajopt.display import UNITS, compact_repr, with_units
from mhrtrajopt.errors import InvalidInput, OCPFailure
from mhrtrajopt.io import atomic_savefig, atomic_write_json, atomic_write_text, csv_text, pyplot
from mhrtrajopt.ocp.compare import METRICS, metric_label
from mhrtrajopt.ocp.problem import HopProblem, ProblemKind
from mhrtrajopt.ocp.solve import HopOptimizer
from mhrtrajopt.plotting import finish, styled

__all__ = ["EfficiencyCurve", "efficiency_curve", "check_heights", "OUTPUT_NAMES"]

#: The files :meth:`EfficiencyCurve.save` writes.
OUTPUT_NAMES = ("efficiency.csv", "efficiency.json", "efficiency.png")


@dataclass(frozen=True)
class EfficiencyCurve:
    """The optimum against target height, one row per height.

    Each row has the ``status`` of its solve (``solved``, ``verification_failed``
    or ``failed``, as :attr:`mhrtrajopt.ocp.OCPSolution.status`), the value of
    the problem's objective (``objective``), every metric of
    :data:`mhrtrajopt.ocp.compare.METRICS`, the re-simulated apex height error
    [m] and the reason of a failure.
    """

    problem: HopProblem
    rows: tuple

    __repr__ = compact_repr

    @property
    def all_solved(self) -> bool:
        """True when every height solved and re-verified."""
        return all(r["status"] == "solved" for r in self.rows)

    def heights(self) -> np.ndarray:
        """The target heights, one per row [m].

        Returns
        -------
        numpy.ndarray
        """
        return np.array([r["height"] for r in self.rows])

    def twr_cyc(self) -> np.ndarray:
        """``TWR_cyc`` of each row [-] (NaN where the solve failed).

        Returns
        -------
        numpy.ndarray
        """
        return np.array([r["twr_cyc"] for r in self.rows])

    def to_csv(self) -> str:
        """The rows as CSV text (``efficiency.csv``: height, status, objective, metrics, solver statistics, reason).

        The header carries the units (``height [m]``, ``objective [<the objective's SI unit>]``, ``twr_cyc [-]``).

        Returns
        -------
        str
        """
        keys = ["height", "status", "objective", "twr_cyc", "alpha_r", "electrical_energy", "impulse", "mean_power",
                "iterations", "t_wall_ipopt", "warm_start", "apex_height_error", "reason"]
        units = {**UNITS, "objective": METRICS[self.problem.objective.value][1]}
        return csv_text(with_units(keys, units), ([r.get(k) for k in keys] for r in self.rows))

    @styled
    def plot(self):
        """The objective against height first, and TWR_cyc beside it (when the objective is another metric)."""
        plt = pyplot()

        objective = self.problem.objective.value
        metrics = [objective] + (["twr_cyc"] if objective != "twr_cyc" else [])
        fig, axes = plt.subplots(1, len(metrics), figsize=(5.6 * len(metrics) + 0.8, 4.4), squeeze=False)
        for ax, key in zip(axes[0], metrics):
            scale = METRICS[key][2]
            for status, style, label in (("solved", "o-", "optimal schedule"),
                                         ("verification_failed", "x", "optimum that failed verification")):
                rows = [r for r in self.rows if r["status"] == status]
                if rows:
                    ax.plot([r["height"] for r in rows], [scale * r[key] for r in rows], style, label=label)
            ax.set_xlabel("hop height (apex foot clearance) [m]")
            ax.set_ylabel(metric_label(key) + (" (optimised)" if key == objective else ""))
            ax.set_title(f"{METRICS[key][0]}" + (" (optimised)" if key == objective else " (beside it)"))
        axes[0, 0].legend(loc="upper left", bbox_to_anchor=(0.0, -0.16), borderaxespad=0.0, ncol=2)
        failed = [r for r in self.rows if r["status"] == "failed"]
        caption = ("Each point is the optimum at that height, warm-started from its neighbour (continuation "
                   "over the target height).")
        if failed:
            caption += " No optimum at " + ", ".join(f"{r['height']:g} m" for r in failed) + "."
        return finish(fig, title=f"{self.problem.name}: the optimum over hop height (alpha_max = "
                                 f"{100 * self.problem.alpha_limit:.0f} %)", caption=caption)

    def save(self, out_dir: str | Path) -> dict[str, Path]:
        """Write :data:`OUTPUT_NAMES` into ``out_dir``; returns every file written.

        Parameters
        ----------
        out_dir : str or Path
            The output folder.

        Returns
        -------
        dict of str to Path
            ``{"csv": ..., "json": ..., "png": ...}``.
        """
        from mhrtrajopt import __version__

        out = Path(out_dir)
        paths = {
            "csv": atomic_write_text(out / "efficiency.csv", self.to_csv()),
            "json": atomic_write_json(out / "efficiency.json", {"version": __version__,
                                                                 "robot": self.problem.robot.to_dict(),
                                                                 "problem": self.problem.to_dict(),
                                                                 "objective": self.problem.objective.value,
                                                                 "rows": list(self.rows)}),
        }
        paths["png"] = atomic_savefig(self.plot(), out / "efficiency.png", dpi=110)
        return paths


def check_heights(heights: Sequence[float], problem: HopProblem, name: str = "heights") -> list[float]:
    """``heights`` as floats if the problem can be continued over them, else InvalidInput naming ``name``.

    Parameters
    ----------
    heights : sequence of float
        Target heights [m], finite and > 0; at least one.
    problem : HopProblem
        The problem to continue (kind ``periodic`` or ``planar``).
    name : str, optional
        How the caller names the heights, for messages.

    Returns
    -------
    list of float

    Raises
    ------
    InvalidInput
        The problem's kind cannot be continued, or a height is invalid, or there is none.
    """
    if problem.kind not in (ProblemKind.PERIODIC, ProblemKind.PLANAR):
        raise InvalidInput(f"{name}: continuation over height needs kind 'periodic' or 'planar'; problem "
                           f"{problem.name!r} has kind = {problem.kind.value!r}")
    out = []
    for h in heights:
        if isinstance(h, bool) or not isinstance(h, (int, float)) or not math.isfinite(h) or h <= 0:
            raise InvalidInput(f"{name}: {h!r} is not allowed: heights are finite numbers > 0 [m]")
        out.append(float(h))
    if not out:
        raise InvalidInput(f"{name}: no heights given")
    return out


def efficiency_curve(problem: HopProblem, heights: Sequence[float], *, verify: bool = True,
                     optimizer: HopOptimizer | None = None) -> EfficiencyCurve:
    """Solve a periodic problem along ``heights`` [m], each warm-started from the previous one.

    A step that fails warm is retried cold (simulated guess); if that fails
    too it is recorded as failed with the reason, and the next step
    warm-starts from the last converged solution. A converged step whose
    re-simulation fails a check is recorded as ``verification_failed`` with
    the message (and its numbers).

    Parameters
    ----------
    problem : HopProblem
        A ``periodic`` or ``planar`` problem (its height is replaced by each of ``heights``).
    heights : sequence of float
        Target heights, in the order solved [m].
    verify : bool, optional
        Re-simulate and check each optimum.
    optimizer : HopOptimizer, optional
        An optimiser built for the problem's structure (default: a new one).

    Returns
    -------
    EfficiencyCurve

    Raises
    ------
    InvalidInput
        ``heights`` is invalid for the problem (see :func:`check_heights`).
    """
    heights = check_heights(heights, problem)
    opt = optimizer or HopOptimizer(problem)
    objective = problem.objective.value
    rows = []
    for h in heights:
        prob = problem.with_values(height=h)
        row = {"height": h}
        reasons: list[str] = []
        try:
            sol = opt.solve(prob, verify=verify, raise_on_failure=False)
            if sol.status == "failed" and sol.solver_stats["warm_start"]:
                reasons.append(f"warm start: {sol.failure}")
                sol = opt.solve(prob, warm_start=False, verify=verify, raise_on_failure=False)
        except (OCPFailure, RuntimeError, ValueError) as err:
            reasons.append(("cold start: " if reasons else "") + str(err))
            sol = None
        if sol is not None and sol.status == "failed":
            reasons.append(("cold start: " if reasons else "") + (sol.failure or ""))
        if sol is None or sol.status == "failed":
            row.update(status="failed", objective=math.nan, twr_cyc=math.nan, reason="; ".join(reasons))
        else:
            m, v = sol.metrics, sol.verification
            row.update(status=sol.status, objective=m[objective], twr_cyc=sol.twr_cyc, alpha_r=m["alpha_r"][0],
                       electrical_energy=m["electrical_energy"], impulse=m["impulse"], mean_power=m["mean_power"],
                       iterations=sol.solver_stats["iterations"], t_wall_ipopt=sol.solver_stats["t_wall_ipopt"],
                       warm_start=sol.solver_stats["warm_start"],
                       apex_height_error=math.nan if v is None else v.max_apex_height_error,
                       reason=sol.failure or "")
        rows.append(row)
    return EfficiencyCurve(problem=problem, rows=tuple(rows))
