"""Validation of the calibration and of the report's rows: cross-validation and sensitivity.

* :func:`leave_one_out`: generic leave-one-out cross-validation (refit
  without each observation, predict the one left out).
* :func:`calibration_loo`: leave-one-out over the experiment rows of a
  calibrated robot: every row is predicted by a calibration that did not see
  it (the passive band stays in every fit), warm-started from the full fit.
* :func:`sensitivities`: one-at-a-time sensitivity of a value to the
  unpublished parameters :data:`SENSITIVITY_PARAMETERS` (each raised by
  :data:`SENSITIVITY_STEP` relative, the others at their values).

The evaluators that recompute the report's rows on a perturbed robot live in
:mod:`mhrtrajopt.paper.evaluators`.
"""

from __future__ import annotations

import math
import multiprocessing
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from typing import Any, Callable, Mapping, Sequence, TypeVar

from mhrtrajopt.studies.calibration import (
    CalibrationResult,
    ExperimentRow,
    ModelPoint,
    _row_z,
    calibrate,
    load_experiments,
    model_at_row,
)
from mhrtrajopt.model.parameters import PRESETS, Robot

__all__ = ["leave_one_out", "HeldOutRow", "calibration_loo", "SENSITIVITY_PARAMETERS", "SENSITIVITY_STEP",
           "perturbed_robots", "sensitivities", "LOO_MAX_NFEV", "linear_fix"]

P = TypeVar("P")
Q = TypeVar("Q")

#: Parameters of the one-at-a-time sensitivity table (fields of :class:`~mhrtrajopt.model.parameters.Robot`).
SENSITIVITY_PARAMETERS: tuple[str, ...] = ("b_stance", "tau_motor", "k_drag", "r_prestretch", "r_max")
#: Relative step of the sensitivity table [-] (+10 %).
SENSITIVITY_STEP = 0.10
#: Least-squares evaluation limit of each leave-one-out refit (warm-started from the full fit).
LOO_MAX_NFEV = 20


# --------------------------------------------------------------------------
# leave-one-out
# --------------------------------------------------------------------------
def leave_one_out(n: int, fit: Callable[[tuple[int, ...]], P], predict: Callable[[P, int], Q]) -> list[tuple[P, Q]]:
    """Leave-one-out cross-validation over ``n`` observations.

    Parameters
    ----------
    n : int
        Number of observations (>= 2).
    fit : callable
        ``fit(kept_indices) -> parameters``: the fit on the observations kept.
    predict : callable
        ``predict(parameters, i) -> prediction`` of observation ``i``.

    Returns
    -------
    list of (parameters, prediction)
        For each ``i``: the fit without ``i`` and its prediction of ``i`` (the held-out prediction).
    """
    if isinstance(n, bool) or not isinstance(n, int) or n < 2:
        raise ValueError(f"n = {n!r} is not allowed: leave-one-out needs at least 2 observations")
    out = []
    for i in range(n):
        params = fit(tuple(j for j in range(n) if j != i))
        out.append((params, predict(params, i)))
    return out


@dataclass(frozen=True)
class HeldOutRow:
    """One experiment row predicted by the calibration fitted without it.

    Attributes
    ----------
    robot : str
        R1 or R2.
    row : ExperimentRow
        The row left out.
    values : dict
        The refit's parameter values [SI].
    converged : bool
        The refit met a convergence test of ``least_squares``.
    nfev : int
        Its function evaluations.
    prediction : ModelPoint
        The refit model at the row (``delta_rd``, ``alpha_r*``, ``TWR_cyc``).
    in_sample : ModelPoint
        The full fit's model at the row (the in-sample value).
    """

    robot: str
    row: ExperimentRow
    values: Mapping[str, float]
    converged: bool
    nfev: int
    prediction: ModelPoint
    in_sample: ModelPoint

    def metrics(self, point: ModelPoint | None = None) -> dict[str, tuple[float, float, float, float]]:
        """Per metric (``delta_rd``, ``alpha_r``, ``twr_cyc``): paper mean, paper sd, model, z [SI fractions].

        ``point`` defaults to the held-out prediction. A C3 row is held at its height by construction, so
        its model ``delta_rd`` is 1 (as in the calibration's residuals).

        Parameters
        ----------
        point : ModelPoint, optional
            The model point to compare (default: the held-out prediction).

        Returns
        -------
        dict of str to (float, float, float, float)
            ``metric -> (paper mean, paper sd, model, z)``.
        """
        pt = point or self.prediction
        delta, (z_delta, z_alpha, z_twr) = _row_z(self.row, pt)
        r = self.row
        return {"delta_rd": (r.delta_rd, r.delta_rd_sd, delta, z_delta),
                "alpha_r": (r.alpha_r, r.alpha_r_sd, pt.alpha_r, z_alpha),
                "twr_cyc": (r.twr_cyc, r.twr_cyc_sd, pt.twr_cyc, z_twr)}

    @property
    def max_abs_z(self) -> float:
        """Largest ``|z|`` of the held-out prediction (inf if it failed)."""
        zs = [abs(v[3]) for v in self.metrics().values()]
        return max(zs) if all(math.isfinite(z) for z in zs) else math.inf

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready (percent for thrust ratios)."""
        out: dict[str, Any] = {"robot": self.robot, "criterion": self.row.criterion.value,
                               "alpha_p_pct": 100 * self.row.alpha_p, "h_d_m": self.row.h_d,
                               "refit_values": dict(self.values), "refit_converged": self.converged,
                               "refit_nfev": self.nfev, "status": self.prediction.status}
        ins = self.metrics(self.in_sample)
        for k, (mean, sd, model, z) in self.metrics().items():
            s = 1.0 if k == "delta_rd" else 100.0
            out.update({f"{k}_paper": s * mean, f"{k}_sd": s * sd, f"{k}_in_sample": s * ins[k][2],
                        f"{k}_held_out": s * model, f"{k}_held_out_error": s * (model - mean),
                        f"{k}_held_out_z": z, f"{k}_in_sample_z": ins[k][3]})
        out["held_out_within_2sd"] = bool(self.prediction.status == "ok" and self.max_abs_z <= 2.0)
        return out


def calibration_loo(results: Sequence[CalibrationResult], *, max_nfev: int | None = LOO_MAX_NFEV,
                    workers: int = 1, executor=None) -> list[HeldOutRow]:
    """Leave-one-out cross-validation of each calibration over its experiment rows.

    For every experiment row of each result, the same parameters are fitted
    (same passive band, same bounds) on the other rows, starting from the full
    fit, and the refit predicts the row left out.

    Parameters
    ----------
    results : sequence of CalibrationResult
        Full calibrations (their ``fitted`` robot is the warm start of the refits).
    max_nfev : int, optional
        Evaluation limit of each refit (its convergence is reported per row).
    workers : int
        Processes for the refits (one refit per task).
    executor : concurrent.futures.Executor, optional
        A pool to run the refits in instead (``workers`` is then not used).
    """
    tasks, meta = loo_tasks(results, max_nfev=max_nfev)
    if executor is not None and len(tasks) > 1:
        outs = list(executor.map(loo_fit, tasks))
    elif workers > 1 and len(tasks) > 1:
        with ProcessPoolExecutor(max_workers=workers, mp_context=multiprocessing.get_context("spawn")) as pool:
            outs = list(pool.map(loo_fit, tasks))
    else:
        outs = [loo_fit(t) for t in tasks]
    return loo_rows(meta, outs)


def loo_tasks(results: Sequence[CalibrationResult], *, max_nfev: int | None = LOO_MAX_NFEV) -> tuple[list, list]:
    """The refits of :func:`calibration_loo` as tasks for :func:`loo_fit`, and what :func:`loo_rows` needs.

    Parameters
    ----------
    results : sequence of CalibrationResult
        Full calibrations.
    max_nfev : int, optional
        Evaluation limit of each refit.

    Returns
    -------
    tuple of (list, list)
        The tasks (one refit each, picklable) and their rows' metadata, in the same order.
    """
    tasks, meta = [], []
    for res in results:
        rows = load_experiments(res.robot_name)
        base = PRESETS[res.robot_name]
        # the refit varies the same fields the full fit did, starting at the fitted values
        start = base.replace(**{p: res.values[p] for p in res.parameters})
        for i, row in enumerate(rows):
            tasks.append((start, res.robot_name, rows, i, max_nfev))
            in_sample = next(r for r in res.table if r.kind == "experiment"
                             and r.criterion == row.criterion.value and math.isclose(r.h_d_m, row.h_d)
                             and math.isclose(r.alpha_p_pct, 100 * row.alpha_p))
            meta.append((res.robot_name, row, ModelPoint(
                in_sample.delta_rd_model, in_sample.alpha_r_model_pct / 100, in_sample.twr_cyc_model_pct / 100,
                in_sample.on_time_model_s, in_sample.status)))
    return tasks, meta


def loo_fit(args: tuple[Robot, str, tuple[ExperimentRow, ...], int, int | None]) -> tuple[dict, bool, int, ModelPoint]:
    """Refit ``robot`` (a full fit: the warm start) without row ``i``; predict row ``i`` (a worker task).

    Parameters
    ----------
    args : tuple
        ``(start robot, robot name, rows, i, max_nfev)`` (:func:`loo_tasks`).

    Returns
    -------
    tuple
        ``(refit values, converged, nfev, prediction of row i)``.
    """
    start, name, rows, i, max_nfev = args
    kept = [r for j, r in enumerate(rows) if j != i]
    res = calibrate(start, robot_name=name, rows=kept, max_nfev=max_nfev)
    return dict(res.values), res.converged, res.nfev, model_at_row(res.fitted, rows[i])


def loo_rows(meta: list, outs: list) -> list[HeldOutRow]:
    """The held-out rows of :func:`calibration_loo` from the tasks' metadata and :func:`loo_fit`'s outputs.

    Parameters
    ----------
    meta : list
        From :func:`loo_tasks`.
    outs : list
        :func:`loo_fit` of each task, in order.

    Returns
    -------
    list of HeldOutRow
    """
    return [HeldOutRow(robot=name, row=row, values=values, converged=conv, nfev=nfev, prediction=pt,
                       in_sample=ins)
            for (name, row, ins), (values, conv, nfev, pt) in zip(meta, outs)]


# --------------------------------------------------------------------------
# one-at-a-time sensitivity
# --------------------------------------------------------------------------
def perturbed_robots(robot: Robot, reference: Robot | None = None, *,
                     parameters: Sequence[str] = SENSITIVITY_PARAMETERS,
                     step: float = SENSITIVITY_STEP) -> dict[str, tuple[Robot, float]]:
    """One robot per parameter with that parameter raised by ``step`` (relative), the others unchanged.

    A parameter that is 0 on ``robot`` (the ideal motors' ``tau_motor``) is raised to ``step`` times its
    value on ``reference`` (default: the preset of the same masses, else R1) instead.

    A raised value the robot refuses (a stroke limit beyond what the leg geometry allows) is lowered by
    the same amount instead (``delta`` is then negative).

    Parameters
    ----------
    robot : Robot
        The robot to perturb.
    reference : Robot, optional
        Where a zero parameter takes its scale (default: the preset of the same body mass, else R1).
    parameters : sequence of str
        The Robot fields to perturb.
    step : float
        Relative increase [-] (> 0).

    Returns
    -------
    dict
        ``parameter -> (robot, delta)`` with ``delta`` the signed absolute change [SI].

    Raises
    ------
    ValueError
        ``step`` is not a finite number > 0.
    """
    if not (math.isfinite(step) and step > 0):
        raise ValueError(f"step = {step!r} is not allowed: it must be > 0")
    ref = reference or next((p for p in PRESETS.values() if p.m_body == robot.m_body), PRESETS["R1"])
    out = {}
    for p in parameters:
        v = float(getattr(robot, p))
        delta = step * (v if v != 0.0 else float(getattr(ref, p)))
        try:
            out[p] = (robot.replace(**{p: v + delta}), delta)
        except ValueError:  # e.g. a longer stroke than the leg geometry allows: step down instead
            out[p] = (robot.replace(**{p: v - delta}), -delta)
    return out


def sensitivities(evaluate: Callable[[Robot], Mapping[str, Any]], robot: Robot, *,
                  reference: Robot | None = None, parameters: Sequence[str] = SENSITIVITY_PARAMETERS,
                  step: float = SENSITIVITY_STEP) -> dict[str, Any]:
    """One-at-a-time sensitivity of the values ``evaluate(robot)`` returns.

    Parameters
    ----------
    evaluate : callable
        ``evaluate(robot) -> {key: value}`` (SI values; None or nan when not computable).
    robot : Robot
        The robot the values are computed on.
    reference : Robot, optional
        See :func:`perturbed_robots`.
    parameters : sequence of str
        See :func:`perturbed_robots`.
    step : float
        See :func:`perturbed_robots` [-].

    Returns
    -------
    dict
        ``base`` (the values at ``robot``), ``changes`` (``parameter -> {key: change per +step}``: the
        value's change, sign-flipped where the parameter had to be lowered) and ``deltas``
        (``parameter -> signed absolute change``).
    """
    base = dict(evaluate(robot))
    changes, deltas = {}, {}
    for p, (rob, delta) in perturbed_robots(robot, reference, parameters=parameters, step=step).items():
        vals = evaluate(rob)
        sign = 1.0 if delta >= 0 else -1.0
        changes[p] = {k: sign * _difference(vals.get(k), v0) for k, v0 in base.items()}
        deltas[p] = delta
    return {"base": base, "changes": changes, "deltas": deltas}


def _difference(a: Any, b: Any) -> float:
    if a is None or b is None:
        return math.nan
    return float(a) - float(b)


def linear_fix(paper: float, toolbox: float, changes: Mapping[str, float],
               step: float = SENSITIVITY_STEP) -> tuple[str, float] | None:
    """The parameter whose (linearly extrapolated) smallest relative change brings ``toolbox`` to ``paper``.

    ``changes`` maps each parameter to the value's change for a ``step`` relative increase. Returns
    ``(parameter, relative change)`` [-] or None when no parameter moves the value.

    Parameters
    ----------
    paper : float
        The published value.
    toolbox : float
        The toolbox's value (same unit).
    changes : mapping of str to float
        The value's change per parameter for a ``step`` relative increase (None or nan: skipped).
    step : float
        The relative step of ``changes`` [-].
    """
    best = None
    for p, d in changes.items():
        if d is None or not math.isfinite(d) or abs(d) < 1e-12 * max(1.0, abs(toolbox)):
            continue
        need = (paper - toolbox) / d * step
        if best is None or abs(need) < abs(best[1]):
            best = (p, need)
    return best
