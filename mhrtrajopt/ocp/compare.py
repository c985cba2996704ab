"""The optimum beside the paper's prescribed strategies at the same height and thrust limit.

The strategies are ranked on the metric the problem optimised (its
``objective``: TWR_cyc, impulse, electrical energy or mean power per hop),
and TWR_cyc, the paper's metric, is compared beside it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from mhrtrajopt.display import compact_repr
from mhrtrajopt.errors import Unreachable
from mhrtrajopt.io import to_jsonable
from mhrtrajopt.steady.steady_state import find_steady_state
from mhrtrajopt.sim.strategies import Criterion

__all__ = ["compare_with_strategies", "DEFAULT_C3_ALPHAS", "METRICS", "metric_label", "StrategyRow",
           "OptimumMetrics", "StrategyComparison", "ROW_COLUMNS"]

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


def _check_metric(name: str) -> str:
    if name not in METRICS:
        raise KeyError(f"no metric {name!r}; metrics: {', '.join(METRICS)}")
    return name


@dataclass(frozen=True)
class StrategyRow:
    """One prescribed strategy in its steady state at the optimum's height (a row of ``comparison.csv``).

    Attributes
    ----------
    criterion : str
        ``"C1"``, ``"C2"`` or ``"C3"``.
    alpha_p : float or None
        Commanded rebound thrust-to-weight ratio while the rotors are on [-] (None: the criterion's own).
    on_time : float or None
        C3's burst duration [s] (None for C1 and C2, or when the strategy failed).
    alpha_r : float
        Mean rebound thrust-to-weight ``alpha_r*`` [-] (nan when the strategy failed).
    twr_cyc : float
        Cycle-mean thrust-to-weight ``TWR_cyc`` [-] (nan when it failed).
    electrical_energy : float
        Electrical energy per hop [J] (nan when it failed).
    impulse : float
        Thrust impulse per hop [N s] (nan when it failed).
    mean_power : float
        Mean electrical power over the hop [W] (nan when it failed).
    status : str
        ``"ok"`` or ``"failed"`` (the strategy cannot hold the height).
    reason : str
        Why it failed ("" when ok).
    """

    criterion: str
    alpha_p: float | None
    on_time: float | None
    alpha_r: float
    twr_cyc: float
    electrical_energy: float
    impulse: float
    mean_power: float
    status: str
    reason: str = ""

    __repr__ = compact_repr

    @property
    def ok(self) -> bool:
        """True when the strategy holds the height."""
        return self.status == "ok"

    def metric(self, name: str) -> float:
        """The value of a metric of :data:`METRICS` (e.g. ``"twr_cyc"`` [-], ``"electrical_energy"`` [J]).

        Parameters
        ----------
        name : str
            A key of :data:`METRICS`.

        Returns
        -------
        float
        """
        return getattr(self, _check_metric(name))

    def to_dict(self) -> dict[str, Any]:
        """The row for the files (nan as None).

        Returns
        -------
        dict of str to Any
        """
        return to_jsonable({"criterion": self.criterion, "alpha_p": self.alpha_p, "on_time": self.on_time,
                            "alpha_r": self.alpha_r, "twr_cyc": self.twr_cyc,
                            "electrical_energy": self.electrical_energy, "impulse": self.impulse,
                            "mean_power": self.mean_power, "status": self.status, "reason": self.reason})


#: The columns of a :class:`StrategyRow`, in order (``comparison.csv``).
ROW_COLUMNS = ("criterion", "alpha_p", "on_time", "alpha_r", "twr_cyc", "electrical_energy", "impulse",
               "mean_power", "status", "reason")


@dataclass(frozen=True)
class OptimumMetrics:
    """The optimum's per-hop metrics, beside the strategies.

    Attributes
    ----------
    twr_cyc : float
        Cycle-mean thrust-to-weight [-].
    alpha_r : float
        Mean rebound thrust-to-weight of the first hop [-].
    electrical_energy : float
        Electrical energy per hop [J].
    impulse : float
        Thrust impulse per hop [N s].
    mean_power : float
        Mean electrical power [W].
    """

    twr_cyc: float
    alpha_r: float
    electrical_energy: float
    impulse: float
    mean_power: float

    __repr__ = compact_repr

    def metric(self, name: str) -> float:
        """The value of a metric of :data:`METRICS` (SI, see there).

        Parameters
        ----------
        name : str
            A key of :data:`METRICS`.

        Returns
        -------
        float
        """
        return getattr(self, _check_metric(name))

    def to_dict(self) -> dict[str, Any]:
        """The metrics for the files.

        Returns
        -------
        dict of str to Any
        """
        return to_jsonable({"twr_cyc": self.twr_cyc, "alpha_r": self.alpha_r,
                            "electrical_energy": self.electrical_energy, "impulse": self.impulse,
                            "mean_power": self.mean_power})


@dataclass(frozen=True)
class StrategyComparison:
    """The optimum beside the prescribed strategies (:func:`compare_with_strategies`; ``comparison.json``).

    Attributes
    ----------
    objective : str
        The metric the problem optimised (a key of :data:`METRICS`).
    rows : tuple of StrategyRow
        One per strategy tried (empty for a kind without a strategy counterpart).
    height : float or None
        The hop height compared at [m] (None without rows).
    alpha_max : float or None
        The problem's thrust limit [-] (None without rows).
    best : StrategyRow or None
        The strategy lowest in ``objective`` (None when none holds the height).
    best_twr_cyc : StrategyRow or None
        The strategy lowest in ``TWR_cyc``.
    optimal : OptimumMetrics or None
        The optimum's metrics (None without rows).
    saving_vs_best_pct : float or None
        How much less of ``objective`` the optimum needs than ``best`` [%] (None without a best).
    twr_cyc_saving_vs_best_pct : float or None
        The same for ``TWR_cyc`` against ``best_twr_cyc`` [%].
    note : str
        Why there are no rows ("" otherwise).
    """

    objective: str
    rows: tuple[StrategyRow, ...] = ()
    height: float | None = None
    alpha_max: float | None = None
    best: StrategyRow | None = None
    best_twr_cyc: StrategyRow | None = None
    optimal: OptimumMetrics | None = None
    saving_vs_best_pct: float | None = None
    twr_cyc_saving_vs_best_pct: float | None = None
    note: str = ""

    __repr__ = compact_repr

    @property
    def ok_rows(self) -> tuple[StrategyRow, ...]:
        """The strategies that hold the height."""
        return tuple(r for r in self.rows if r.ok)

    def to_dict(self) -> dict[str, Any]:
        """The comparison for the files (``comparison.json``): JSON types, nan as None.

        Returns
        -------
        dict of str to Any
        """
        if self.note:
            return {"rows": [r.to_dict() for r in self.rows], "objective": self.objective, "note": self.note}
        out: dict[str, Any] = {
            "height": self.height, "alpha_max": self.alpha_max, "objective": self.objective,
            "rows": [r.to_dict() for r in self.rows],
            "best": None if self.best is None else self.best.to_dict(),
            "best_twr_cyc": None if self.best_twr_cyc is None else self.best_twr_cyc.to_dict(),
            "optimal": None if self.optimal is None else self.optimal.to_dict()}
        if self.best is not None:
            out["saving_vs_best_pct"] = self.saving_vs_best_pct
            out["twr_cyc_saving_vs_best_pct"] = self.twr_cyc_saving_vs_best_pct
        return to_jsonable(out)


def _saving_pct(optimal: float, best: float) -> float:
    return 100.0 * (1.0 - optimal / best) if best and math.isfinite(best) else math.nan


def compare_with_strategies(solution, *, c3_alphas=DEFAULT_C3_ALPHAS) -> StrategyComparison:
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
    StrategyComparison
        ``objective`` (the metric the problem optimised), ``best`` (the
        strategy row lowest in it) and ``saving_vs_best_pct`` (how much less
        of it the optimum needs [%]); ``best_twr_cyc`` and
        ``twr_cyc_saving_vs_best_pct``, the same for TWR_cyc; ``rows``;
        ``optimal`` (the optimum's metrics).
    """
    problem = solution.problem
    objective = problem.objective.value
    if problem.kind.value != "periodic":
        return StrategyComparison(objective=objective,
                                  note=f"no prescribed-strategy counterpart for kind = {problem.kind.value!r}")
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
            rows.append(StrategyRow(criterion=crit.value, alpha_p=ss.alpha_p, on_time=ss.on_time,
                                    alpha_r=ss.alpha_r, twr_cyc=ss.twr_cyc,
                                    electrical_energy=ss.hop.electrical_energy, impulse=ss.hop.impulse,
                                    mean_power=ss.hop.electrical_energy / hop_time, status="ok"))
        except (Unreachable, ValueError) as err:
            rows.append(StrategyRow(criterion=crit.value, alpha_p=alpha, on_time=None, alpha_r=math.nan,
                                    twr_cyc=math.nan, electrical_energy=math.nan, impulse=math.nan,
                                    mean_power=math.nan, status="failed", reason=str(err)))
    m = solution.metrics
    optimal = OptimumMetrics(twr_cyc=m["twr_cyc"], alpha_r=m["alpha_r"][0], electrical_energy=m["electrical_energy"],
                             impulse=m["impulse"], mean_power=m["mean_power"])
    ok = [r for r in rows if r.ok]
    best = min(ok, key=lambda r: r.metric(objective)) if ok else None
    best_twr = min(ok, key=lambda r: r.twr_cyc) if ok else None
    return StrategyComparison(
        objective=objective, rows=tuple(rows), height=h, alpha_max=problem.alpha_limit, best=best,
        best_twr_cyc=best_twr, optimal=optimal,
        saving_vs_best_pct=None if best is None else _saving_pct(optimal.metric(objective), best.metric(objective)),
        twr_cyc_saving_vs_best_pct=None if best is None else _saving_pct(optimal.twr_cyc, best_twr.twr_cyc))
