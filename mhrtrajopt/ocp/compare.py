"""The optimum beside the paper's prescribed strategies at the same height and thrust limit."""

from __future__ import annotations

from typing import Any

import numpy as np

from mhrtrajopt.analysis.steady_state import find_steady_state
from mhrtrajopt.sim.strategies import Criterion

__all__ = ["compare_with_strategies", "DEFAULT_C3_ALPHAS"]

#: C3 prescribed thrust-to-weight levels tried (capped at the thrust limit) [-]
DEFAULT_C3_ALPHAS = (0.8, 0.99, 1.25, 1.5, 2.0, 4.0)


def compare_with_strategies(solution, *, c3_alphas=DEFAULT_C3_ALPHAS) -> dict[str, Any]:
    """Steady-state C1, C2 and C3 (at several ``alpha_p <= alpha_max``) at the solution's height.

    Only periodic vertical problems have a strategy counterpart; other kinds
    return an explanation instead of rows. Each row carries the strategy's
    inputs; a strategy that cannot hold the height is listed with the reason.
    """
    problem = solution.problem
    if problem.kind.value != "periodic":
        return {"rows": [], "note": f"no prescribed-strategy counterpart for kind = {problem.kind.value!r}"}
    robot = problem.robot.with_alpha_max(problem.alpha_limit)
    h = problem.height
    cases = [(Criterion.C1, None), (Criterion.C2, None)]
    cases += [(Criterion.C3, a) for a in c3_alphas if a <= problem.alpha_limit + 1e-12]
    if problem.alpha_limit not in [a for _, a in cases]:
        cases.append((Criterion.C3, problem.alpha_limit))
    rows = []
    for crit, alpha in cases:
        try:
            ss = find_steady_state(robot, h, crit, alpha_p=alpha)
            rows.append({"criterion": crit.value, "alpha_p": ss.alpha_p, "on_time": ss.on_time,
                         "alpha_r": ss.alpha_r, "twr_cyc": ss.twr_cyc,
                         "electrical_energy": ss.hop.electrical_energy, "impulse": ss.hop.impulse,
                         "status": "ok", "reason": ""})
        except ValueError as err:
            rows.append({"criterion": crit.value, "alpha_p": alpha, "on_time": None, "alpha_r": np.nan,
                         "twr_cyc": np.nan, "electrical_energy": np.nan, "impulse": np.nan,
                         "status": "failed", "reason": str(err)})
    ok = [r for r in rows if r["status"] == "ok"]
    best = min(ok, key=lambda r: r["twr_cyc"]) if ok else None
    out = {"height": h, "alpha_max": problem.alpha_limit, "rows": rows, "best": best,
           "optimal": {"twr_cyc": solution.metrics["twr_cyc"], "alpha_r": solution.metrics["alpha_r"][0],
                       "electrical_energy": solution.metrics["electrical_energy"],
                       "impulse": solution.metrics["impulse"]}}
    if best is not None:
        out["saving_vs_best_pct"] = 100 * (1 - solution.metrics["twr_cyc"] / best["twr_cyc"])
    return out
