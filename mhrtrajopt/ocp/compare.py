"""The optimum beside the paper's prescribed strategies at the same height and thrust limit.

The strategies are ranked on the metric the problem optimised (its
``objective``: TWR_cyc, impulse, electrical energy or mean power per hop),
and TWR_cyc, the paper's metric, is compared beside it.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from mhrtrajopt.errors import Unreachable
from mhrtrajopt.steady.steady_state import find_steady_state
from mhrtrajopt.sim.strategies import Criterion

__all__ = ["compare_with_strategies", "DEFAULT_C3_ALPHAS", "METRICS", "metric_label"]

#: C3 prescribed thrust-to-weight levels tried (capped at the thrust limit) [-]
DEFAULT_C3_ALPHAS = (0.8, 0.99, 1.25, 1.5, 2.0, 4.0)

#: Per-hop metrics by objective name: (label, SI unit, scale to the display unit, display unit).
METRICS = {
    "twr_cyc": ("TWR_cyc", "-", 100.0, "%"),
    "impulse": ("thrust impulse per hop", "N s", 1.0, "N s"),
    "electrical_energy": ("electrical energy per hop", "J", 1.0, "J"),
    "mean_power": ("mean electrical power", "W", 1.0, "W"),
}


def metric_label(name: str) -> str:
    """Axis label of a metric, with its display unit.

    Parameters
    ----------
    name : str
        A key of :data:`METRICS` (e.g. ``"twr_cyc"``).

    Returns
    -------
    str
        ``"label [unit]"``.
    """
    label, _, _, unit = METRICS[name]
    return f"{label} [{unit}]"


def _saving_pct(optimal: float, best: float) -> float:
    return 100.0 * (1.0 - optimal / best) if best and math.isfinite(best) else math.nan


def compare_with_strategies(solution, *, c3_alphas=DEFAULT_C3_ALPHAS) -> dict[str, Any]:
    """Steady-state C1, C2 and C3 (at several ``alpha_p <= alpha_max``) at the solution's height.

    Only periodic vertical problems have a strategy counterpart; other kinds
    return an explanation instead of rows. Each row carries the strategy's
    inputs and every metric of :data:`METRICS` (per hop); a strategy that
    cannot hold the height is listed with the reason.

    Parameters
    ----------
    solution : OCPSolution
        The solved problem.
    c3_alphas : sequence of float, optional
        Prescribed thrust-to-weight ratios of the C3 rows [-]; those above the problem's thrust limit
        are dropped and a C3 row at the limit is always added.

    Returns
    -------
    dict
        ``objective`` (the metric the problem optimised), ``best`` (the
        strategy row lowest in it) and ``saving_vs_best_pct`` (how much less
        of it the optimum needs [%]); ``best_twr_cyc`` and
        ``twr_cyc_saving_vs_best_pct``, the same for TWR_cyc; ``rows``;
        ``optimal`` (the optimum's metrics).
    """
    problem = solution.problem
    objective = problem.objective.value
    if problem.kind.value != "periodic":
        return {"rows": [], "objective": objective,
                "note": f"no prescribed-strategy counterpart for kind = {problem.kind.value!r}"}
    robot = problem.robot.with_alpha_max(problem.alpha_limit)
    # rebuilding the motors from alpha_max can round its limit an ulp below the problem's: cap at the robot's
    limit = min(problem.alpha_limit, robot.alpha_max)
    h = problem.height
    cases = [(Criterion.C1, None), (Criterion.C2, None)]
    cases += [(Criterion.C3, a) for a in c3_alphas if a <= limit * (1 + 1e-9)]
    cases = [(c, None if a is None else min(a, limit)) for c, a in cases]
    if not any(a is not None and math.isclose(a, limit, rel_tol=1e-9) for _, a in cases):
        cases.append((Criterion.C3, limit))
    rows = []
    for crit, alpha in cases:
        try:
            ss = find_steady_state(robot, h, crit, alpha_p=alpha)
            hop_time = sum(ss.hop.durations.values())
            rows.append({"criterion": crit.value, "alpha_p": ss.alpha_p, "on_time": ss.on_time,
                         "alpha_r": ss.alpha_r, "twr_cyc": ss.twr_cyc,
                         "electrical_energy": ss.hop.electrical_energy, "impulse": ss.hop.impulse,
                         "mean_power": ss.hop.electrical_energy / hop_time, "status": "ok", "reason": ""})
        except (Unreachable, ValueError) as err:
            rows.append({"criterion": crit.value, "alpha_p": alpha, "on_time": None, "alpha_r": np.nan,
                         "twr_cyc": np.nan, "electrical_energy": np.nan, "impulse": np.nan, "mean_power": np.nan,
                         "status": "failed", "reason": str(err)})
    m = solution.metrics
    optimal = {"twr_cyc": m["twr_cyc"], "alpha_r": m["alpha_r"][0], "electrical_energy": m["electrical_energy"],
               "impulse": m["impulse"], "mean_power": m["mean_power"]}
    ok = [r for r in rows if r["status"] == "ok"]
    best = min(ok, key=lambda r: r[objective]) if ok else None
    best_twr = min(ok, key=lambda r: r["twr_cyc"]) if ok else None
    out = {"height": h, "alpha_max": problem.alpha_limit, "objective": objective, "rows": rows, "best": best,
           "best_twr_cyc": best_twr, "optimal": optimal}
    if best is not None:
        out["saving_vs_best_pct"] = _saving_pct(optimal[objective], best[objective])
        out["twr_cyc_saving_vs_best_pct"] = _saving_pct(optimal["twr_cyc"], best_twr["twr_cyc"])
    return out
