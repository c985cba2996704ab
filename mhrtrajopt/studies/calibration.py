"""Calibration of the unpublished robot parameters against the paper's experiments.

What is fitted, and why
-----------------------
The paper publishes masses, inertias, the band stiffness and the lengths, not
the losses and the actuator dynamics. Three unpublished parameters decide the
quantities its experiments measure:

* ``b_stance`` (band damping in stance): the stance loss, i.e. the *level* of
  the passive height ratio (raising it by half lowers ``delta_rd`` by about
  0.065 at every drop height) and the thrust a constant height needs;
* ``tau_motor`` (first-order motor lag): the spin-up of the rotors after
  liftoff, i.e. directly the ratio ``alpha_r* / alpha_p`` (0.87 in the
  paper's C1 rows) and how much of the commanded thrust acts while the robot
  is still fast (work per impulse);
* ``k_drag`` (quadratic drag at the centre of mass): the *slope* of the
  passive height ratio with drop height (a 50 % change moves ``delta_rd`` by
  0.01 at 0.5 m but by 0.04 at 3.5 m), so the passive band separates it from
  ``b_stance``. Its default comes from the 12.9 m/s terminal velocity the
  paper quotes from its own model; the fit reports the terminal velocity it
  implies, as a check.

Not fitted: a *thrust effectiveness* (a factor on the commanded thrust). The
robot model has no such field, and the paper's ``alpha_p`` is referenced to
the hover thrust measured on the robot before each drop, so it is 1 at hover
by construction; a free factor on the thrust would be a fudge factor outside
the one model. The band pre-stretch follows from published numbers (peak
body acceleration, stored energy) and stays fixed. Systematic residuals that
remain are reported as such (see the ``matched`` flag), not patched.

Residuals
---------
Per experiment row of the robot: the model's ``delta_rd``, ``alpha_r*`` and
``TWR_cyc`` at the row's mean ``h_d``, criterion and ``alpha_p`` minus the
paper's mean, each divided by the paper's standard deviation. The model hop
starts at the periodic apex thrust (see :mod:`mhrtrajopt.steady.steady_state`).
For C3 rows the paper tuned the on-time for a constant height, so the model
finds the on-time that gives ``delta_rd = 1`` at that ``h_d`` and
``alpha_p`` and compares ``alpha_r*`` and ``TWR_cyc`` there; the ``delta_rd``
residual is then ``(1 - paper) / sd``. If the model cannot hold the height
even with thrust over the whole rebound, the row is evaluated at the whole
rebound and flagged ``unreachable``.

Passive band (criterion C0, from the paper's text; see ``mhrtrajopt/data/README.md``):
one residual per drop height of the robot (R1: 0.5, 1.5, 2.5, 3.5 m; R2: 1,
2, 3, 4 m), model ``delta_rd`` minus the band read linearly between
(0.5 m, 0.50) and (3.5 m, 0.35) (flat beyond 3.5 m), divided by an assumed
standard deviation of 0.025 ("about" read as +-0.05 at two standard deviations).

Fit and uncertainty
-------------------
:func:`scipy.optimize.least_squares` (trust-region reflective, bounds > 0)
on the parameters scaled by their defaults, with forward differences of
relative step 1e-3 (the residuals come from root finding to 1e-6, so a
smaller step would differentiate noise). One-sigma uncertainties are the
square roots of the diagonal of ``(J^T J)^-1 s^2`` with the residual variance
``s^2 = sum(r^2) / (m - n)``.
"""

from __future__ import annotations

import csv
import enum
import io
import math
import time
from dataclasses import dataclass, field, fields
from importlib import resources
from typing import Any, Iterable, Literal, Mapping, Sequence

import numpy as np
from scipy.optimize import least_squares

from mhrtrajopt.display import compact_repr
from mhrtrajopt.errors import Unreachable
from mhrtrajopt.steady.steady_state import NO_SERIES_OPTIONS, apex_map, find_steady_state
from mhrtrajopt.model.parameters import PRESETS, Robot
from mhrtrajopt.sim.simulator import SimulationOptions
from mhrtrajopt.sim.strategies import Criterion, make_strategy

__all__ = [
    "CalibrationStatus",
    "Residual",
    "ExperimentRow",
    "ModelPoint",
    "ResidualRow",
    "CalibrationResult",
    "FITTABLE_PARAMETERS",
    "DEFAULT_PARAMETERS",
    "PASSIVE_DROP_HEIGHTS",
    "PASSIVE_SD",
    "load_experiments",
    "passive_band",
    "model_at_row",
    "residual_table",
    "calibrate",
    "TABLE_COLUMNS",
]

#: Parameters :func:`calibrate` may fit (fields of :class:`~mhrtrajopt.model.parameters.Robot`).
FITTABLE_PARAMETERS = ("b_stance", "tau_motor", "k_drag", "r_prestretch")
FittableParameter = Literal["b_stance", "tau_motor", "k_drag", "r_prestretch"]
#: The fitted set (see the module docstring for the choice).
DEFAULT_PARAMETERS: tuple[str, ...] = ("b_stance", "tau_motor", "k_drag")
#: Drop heights of the paper's passive (C0) trials per robot [m].
PASSIVE_DROP_HEIGHTS: dict[str, tuple[float, ...]] = {"R1": (0.5, 1.5, 2.5, 3.5), "R2": (1.0, 2.0, 3.0, 4.0)}
#: Assumed standard deviation of the passive height ratio read from the text [-].
PASSIVE_SD = 0.025
#: Upper bounds of the fitted parameters [SI]: generous physical limits, not tuning.
_UPPER = {"b_stance": 40.0, "tau_motor": 0.5, "k_drag": 1.0, "r_prestretch": 0.2}

# --------------------------------------------------------------------------
# data
# --------------------------------------------------------------------------
@dataclass(frozen=True)
class ExperimentRow:
    """One row of the paper's experiment table, in SI fractions (percent converted)."""

    robot: str
    criterion: Criterion
    hops: int
    alpha_p: float
    h_d: float
    h_d_sd: float
    delta_rd: float
    delta_rd_sd: float
    alpha_r: float
    alpha_r_sd: float
    twr_cyc: float
    twr_cyc_sd: float


def load_experiments(robot: str | None = None) -> tuple[ExperimentRow, ...]:
    """The paper's experiment rows (shipped as ``mhrtrajopt/data/paper_experiments.csv``).

    Parameters
    ----------
    robot : {"R1", "R2"}, optional
        Keep only that robot's rows.
    """
    if robot is not None and robot not in PASSIVE_DROP_HEIGHTS:
        raise ValueError(f"robot = {robot!r}; valid: {', '.join(PASSIVE_DROP_HEIGHTS)}")
    text = resources.files("mhrtrajopt").joinpath("data/paper_experiments.csv").read_text(encoding="utf-8")
    rows = []
    for rec in csv.DictReader(io.StringIO(text)):
        if robot is not None and rec["robot"] != robot:
            continue
        pct = lambda key: float(rec[key]) / 100.0  # noqa: E731
        rows.append(ExperimentRow(
            robot=rec["robot"], criterion=Criterion.parse(rec["criterion"]), hops=int(rec["hops"]),
            alpha_p=pct("alpha_p_pct"), h_d=float(rec["h_d_mean_m"]), h_d_sd=float(rec["h_d_sd_m"]),
            delta_rd=float(rec["delta_rd_mean"]), delta_rd_sd=float(rec["delta_rd_sd"]),
            alpha_r=pct("alpha_r_mean_pct"), alpha_r_sd=pct("alpha_r_sd_pct"),
            twr_cyc=pct("twr_cyc_mean_pct"), twr_cyc_sd=pct("twr_cyc_sd_pct"),
        ))
    return tuple(rows)


def passive_band(h: float) -> float:
    """The paper's passive height ratio read from its text at drop height ``h`` [m] (see the module docstring).

    Parameters
    ----------
    h : float
        Drop height [m] (clipped to the paper's 0.5 m to 3.5 m).

    Returns
    -------
    float
        Passive height ratio [-]: 0.50 at 0.5 m falling linearly to 0.35 at 3.5 m.
    """
    return 0.50 + (0.35 - 0.50) * (min(max(h, 0.5), 3.5) - 0.5) / 3.0


# --------------------------------------------------------------------------
# the model at a row
# --------------------------------------------------------------------------
@dataclass(frozen=True)
class ModelPoint:
    """The model's metrics at an experiment row (SI fractions; ``on_time`` [s] for C3)."""

    delta_rd: float
    alpha_r: float
    twr_cyc: float
    on_time: float | None
    status: str  # "ok" or "unreachable: ..."

    @property
    def held(self) -> bool:
        """The row's on-time was solved to hold its height (a C3 row): ``delta_rd = 1`` by construction."""
        return self.status == "ok" and self.on_time is not None


def model_at_row(robot: Robot, row: ExperimentRow, *, guess: float | None = None,
                 options: SimulationOptions | None = None) -> ModelPoint:
    """The model's ``delta_rd``, ``alpha_r*``, ``TWR_cyc`` at the row's ``h_d``, criterion and ``alpha_p``.

    C3 rows: the on-time that holds ``h_d`` (``guess`` [s] starts the search);
    if none exists, the whole rebound (C1 at ``alpha_p``), flagged unreachable.

    Parameters
    ----------
    robot : Robot
        The robot the model runs on.
    row : ExperimentRow
        The experiment row (its ``h_d`` [m], criterion and ``alpha_p`` [-]).
    guess : float, optional
        C3 rows: the on-time [s] the steady-state search starts from.
    options : SimulationOptions, optional
        Simulation options (default ``NO_SERIES_OPTIONS``).

    Returns
    -------
    ModelPoint
        ``delta_rd``, ``alpha_r``, ``twr_cyc`` [-], the C3 on-time [s] (``inf`` when unreachable, None
        for other criteria) and a status: ``ok``, ``unreachable: ...`` or ``hop failed: ...`` (nan values).
    """
    opts = options or NO_SERIES_OPTIONS
    strategy = make_strategy(row.criterion, robot, alpha_p=row.alpha_p, on_time=0.0)
    param = strategy.free_parameter(robot)
    if param is not None and param.name != "alpha_p":
        # the row gives alpha_p only: the paper tuned the strategy's other input (C3's on-time) to hold h_d
        try:
            ss = find_steady_state(robot, row.h_d, strategy, options=opts, guess=guess, explain_unreachable=False)
        except Unreachable:
            hop = apex_map(robot, param.strongest, row.h_d, opts)
            return ModelPoint(hop.delta_rd, hop.alpha_r, hop.twr_cyc, math.inf,
                              "unreachable: even thrust over the whole rebound does not hold h_d")
        return ModelPoint(ss.delta_rd, ss.alpha_r, ss.twr_cyc, ss.value, "ok")
    hop = apex_map(robot, strategy, row.h_d, opts)
    if not hop.completed:
        return ModelPoint(math.nan, math.nan, math.nan, None, f"hop failed: {hop.failure}")
    return ModelPoint(hop.delta_rd, hop.alpha_r, hop.twr_cyc, None, "ok")


def _passive_ratio(robot: Robot, h: float, opts: SimulationOptions) -> float:
    return apex_map(robot, make_strategy("C0", robot), h, opts).delta_rd


class _Model:
    """Residuals of one robot's rows and passive band, with warm starts for the C3 on-times."""

    def __init__(self, base: Robot, parameters: Sequence[str], rows: Sequence[ExperimentRow],
                 passive_heights: Sequence[float], opts: SimulationOptions):
        self.base, self.parameters, self.rows = base, tuple(parameters), tuple(rows)
        self.passive_heights, self.opts = tuple(passive_heights), opts
        self.scale = np.array([max(getattr(base, p), 1e-6) for p in self.parameters])
        self.guesses: dict[int, float] = {}
        self.n_evaluations = 0

    def robot(self, x: np.ndarray) -> Robot:
        return self.base.replace(**{p: float(v) for p, v in zip(self.parameters, np.asarray(x) * self.scale)})

    def points(self, robot: Robot) -> tuple[list[ModelPoint], list[float]]:
        pts = []
        for i, row in enumerate(self.rows):
            pt = model_at_row(robot, row, guess=self.guesses.get(i), options=self.opts)
            if pt.on_time is not None and math.isfinite(pt.on_time):
                self.guesses[i] = pt.on_time
            pts.append(pt)
        passive = [_passive_ratio(robot, h, self.opts) for h in self.passive_heights]
        return pts, passive

    def residuals(self, x: np.ndarray) -> np.ndarray:
        self.n_evaluations += 1
        pts, passive = self.points(self.robot(x))
        return _residual_vector(self.rows, pts, self.passive_heights, passive)


def _row_z(row: ExperimentRow, pt: ModelPoint) -> tuple[float, list[float]]:
    """The model's ``delta_rd`` for the row (1 for a C3 hop held at its height) and the three z-scores."""
    delta = 1.0 if pt.held else pt.delta_rd
    return delta, [(delta - row.delta_rd) / row.delta_rd_sd, (pt.alpha_r - row.alpha_r) / row.alpha_r_sd,
                   (pt.twr_cyc - row.twr_cyc) / row.twr_cyc_sd]


def _passive_z(h: float, ratio: float) -> float:
    return (ratio - passive_band(h)) / PASSIVE_SD


def _residual_vector(rows, pts, heights, passive) -> np.ndarray:
    out = []
    for row, pt in zip(rows, pts):
        out += _row_z(row, pt)[1]
    out += [_passive_z(h, d) for h, d in zip(heights, passive)]
    values = np.array(out, dtype=float)
    return np.where(np.isfinite(values), values, 1e3)  # a failed hop is an enormous (but finite) misfit


@dataclass(frozen=True)
class ResidualRow:
    """One row of the residual table: per metric the paper's mean and sd, the model's value and ``z``.

    ``z = (model - paper) / sd``; thrust ratios in percent (as the paper's table), the rest SI. A passive-band
    row (``kind = "passive_band"``, criterion C0) has only the ``delta_rd`` columns (the others None).

    Attributes
    ----------
    robot : str
        R1 or R2.
    kind : {"experiment", "passive_band"}
        An experiment row or a passive-band height.
    criterion : str
        The row's criterion (``"C0"`` to ``"C3"``).
    hops : int or None
        Hops of the experiment (None for the passive band).
    alpha_p_pct : float
        Prescribed thrust-to-weight [%].
    h_d_m : float
        Drop height [m].
    delta_rd_paper, delta_rd_sd, delta_rd_model, delta_rd_z : float
        Height ratio: paper mean, paper sd, model [-] and ``z`` (the model's is 1 for a held C3 row).
    alpha_r_paper_pct, alpha_r_sd_pct, alpha_r_model_pct, alpha_r_z : float or None
        Mean rebound thrust-to-weight ``alpha_r*``: paper mean, sd, model [%] and ``z``.
    twr_cyc_paper_pct, twr_cyc_sd_pct, twr_cyc_model_pct, twr_cyc_z : float or None
        Cycle-mean thrust-to-weight: paper mean, sd, model [%] and ``z``.
    on_time_model_s : float or None
        The model's C3 on-time [s] (``inf`` when the height cannot be held; None for other criteria).
    status : str
        ``ok``, ``unreachable: ...`` or ``hop failed: ...``.
    max_abs_z : float
        Largest ``|z|`` of the row (``inf`` if one is not finite).
    matched_2sd : bool
        ``status == "ok"`` and every ``|z| <= 2``.
    """

    robot: str
    kind: str
    criterion: str
    hops: int | None
    alpha_p_pct: float
    h_d_m: float
    delta_rd_paper: float
    delta_rd_sd: float
    delta_rd_model: float
    delta_rd_z: float
    alpha_r_paper_pct: float | None
    alpha_r_sd_pct: float | None
    alpha_r_model_pct: float | None
    alpha_r_z: float | None
    twr_cyc_paper_pct: float | None
    twr_cyc_sd_pct: float | None
    twr_cyc_model_pct: float | None
    twr_cyc_z: float | None
    on_time_model_s: float | None
    status: str
    max_abs_z: float
    matched_2sd: bool

    def z_scores(self) -> dict[str, float]:
        """The row's z-scores by metric (``delta_rd``, ``alpha_r``, ``twr_cyc``; a metric without one is left out).

        Returns
        -------
        dict of str to float
        """
        zs = {"delta_rd": self.delta_rd_z, "alpha_r": self.alpha_r_z, "twr_cyc": self.twr_cyc_z}
        return {k: v for k, v in zs.items() if v is not None}

    def worst(self) -> tuple[str, float]:
        """The metric with the largest ``|z|`` (a non-finite ``z`` first) and its ``z``.

        Returns
        -------
        (str, float)
        """
        zs = self.z_scores()
        name = next((k for k, z in zs.items() if not math.isfinite(z)), None) or max(zs, key=lambda k: abs(zs[k]))
        return name, zs[name]

    def to_dict(self) -> dict[str, Any]:
        """The row keyed by :data:`TABLE_COLUMNS`, JSON-safe: a non-finite float (a failed hop's ``nan``,
        ``inf`` for an on-time that holds nothing or its ``max_abs_z``) becomes None, as JSON has no NaN."""
        out: dict[str, Any] = {}
        for key in TABLE_COLUMNS:
            value = getattr(self, key)
            out[key] = None if isinstance(value, float) and not math.isfinite(value) else value
        return out


#: Columns of the residual table (CSV, JSON and :class:`ResidualRow` fields, in this order).
TABLE_COLUMNS = tuple(f.name for f in fields(ResidualRow))


def residual_table(robot: Robot, rows: Sequence[ExperimentRow], *, passive_heights: Sequence[float] = (),
                   robot_name: str | None = None, options: SimulationOptions | None = None,
                   points: tuple[list[ModelPoint], list[float]] | None = None) -> list[ResidualRow]:
    """The residual table: per experiment row the paper's values beside the model's, and the passive band.

    Parameters
    ----------
    robot : Robot
        Model parameters.
    rows : sequence of ExperimentRow
        Experiment rows (usually one robot's).
    passive_heights : sequence of float
        Drop heights of the passive band rows [m].
    robot_name : str, optional
        Label for the passive rows (default: the experiment rows' robot).
    options : SimulationOptions, optional
        Simulation options.
    points : optional
        Precomputed ``(model points, passive ratios)`` (skips the simulations).

    Returns
    -------
    list of ResidualRow
        One row per experiment row, then one per passive height (percent for
        thrust ratios, ``z = (model - paper) / sd``; ``matched_2sd`` is True
        when every ``|z| <= 2``).
    """
    opts = options or NO_SERIES_OPTIONS
    if points is None:
        pts = [model_at_row(robot, row, options=opts) for row in rows]
        passive = [_passive_ratio(robot, h, opts) for h in passive_heights]
    else:
        pts, passive = points
    name = robot_name or (rows[0].robot if rows else "")
    table = []
    for row, pt in zip(rows, pts):
        delta, (z_delta, z_alpha, z_twr) = _row_z(row, pt)
        table.append(_residual_row(
            robot=row.robot, kind="experiment", criterion=row.criterion.value, hops=row.hops, alpha_p=row.alpha_p,
            h_d=row.h_d, delta_rd=Residual(row.delta_rd, row.delta_rd_sd, delta, z_delta),
            alpha_r=Residual(row.alpha_r, row.alpha_r_sd, pt.alpha_r, z_alpha),
            twr_cyc=Residual(row.twr_cyc, row.twr_cyc_sd, pt.twr_cyc, z_twr), on_time=pt.on_time, status=pt.status,
        ))
    for h, d in zip(passive_heights, passive):
        table.append(_residual_row(robot=name, kind="passive_band", criterion="C0", hops=None, alpha_p=0.0, h_d=h,
                                   delta_rd=Residual(passive_band(h), PASSIVE_SD, d, _passive_z(h, d)), status="ok"))
    return table


@dataclass(frozen=True)
class Residual:
    """One metric of a residual row: the paper's mean and sd, the model's value and ``z = (model - paper) / sd``.

    Attributes
    ----------
    paper, sd, model : float
        In the metric's unit (SI; thrust ratios as fractions [-]).
    z : float
        ``(model - paper) / sd`` [-].
    """

    paper: float
    sd: float
    model: float
    z: float


def _residual_row(*, robot: str, kind: str, criterion: str, hops: int | None, alpha_p: float, h_d: float,
                  delta_rd: Residual, alpha_r: Residual | None = None, twr_cyc: Residual | None = None,
                  on_time: float | None = None, status: str) -> ResidualRow:
    """The table row of one experiment row or passive height (thrust ratios to percent, ``max_abs_z``)."""
    def pct(v):
        return None if v is None else 100.0 * v

    row: dict[str, Any] = {"robot": robot, "kind": kind, "criterion": criterion, "hops": hops,
                           "alpha_p_pct": 100.0 * alpha_p, "h_d_m": h_d,
                           "delta_rd_paper": delta_rd.paper, "delta_rd_sd": delta_rd.sd,
                           "delta_rd_model": delta_rd.model, "delta_rd_z": delta_rd.z}
    for key, res in (("alpha_r", alpha_r), ("twr_cyc", twr_cyc)):
        row.update({f"{key}_paper_pct": None if res is None else pct(res.paper),
                    f"{key}_sd_pct": None if res is None else pct(res.sd),
                    f"{key}_model_pct": None if res is None else pct(res.model),
                    f"{key}_z": None if res is None else res.z})
    zs = [abs(v) for k, v in row.items() if k.endswith("_z") and v is not None]
    max_abs_z = max(zs) if all(math.isfinite(z) for z in zs) else math.inf
    return ResidualRow(**row, on_time_model_s=on_time, status=status, max_abs_z=max_abs_z,
                       matched_2sd=bool(status == "ok" and max_abs_z <= 2.0))


# --------------------------------------------------------------------------
# the fit
# --------------------------------------------------------------------------
class CalibrationStatus(str, enum.Enum):
    """Outcome of a fit: ``calibrated`` only when ``least_squares`` met a convergence test."""

    CALIBRATED = "calibrated"
    NOT_CONVERGED = "not_converged"


@dataclass(frozen=True)
class CalibrationResult:
    """A least-squares calibration of one robot.

    Attributes
    ----------
    robot_name : str
        R1 or R2.
    start, fitted : Robot
        Robot before and after the fit.
    parameters : tuple of str
        Fitted field names.
    values, sigma : dict
        Fitted values and one-sigma uncertainties [SI].
    cost_start, cost_final : float
        ``0.5 sum(z^2)`` at the start and at the fit [-].
    n_residuals, dof : int
        Residual count and degrees of freedom ``m - n``.
    reduced_chi2 : float
        ``sum(z^2) / dof`` at the fit (the residual variance ``s^2``).
    correlation : list of list of float
        Parameter correlation matrix.
    table, table_start : list of ResidualRow
        Residual tables at the fit and at the start (:func:`residual_table`).
    lsq_status, message : int, str
        ``least_squares`` status (1-4: a convergence test met; 0: the evaluation limit was reached;
        -1: it could not proceed) and message. See :attr:`status`.
    nfev, n_simulated_evaluations : int
        Function evaluations (optimizer count, and including the Jacobian).
    runtime : float
        Wall-clock time [s].
    max_nfev : int or None
        Evaluation limit used.
    """

    robot_name: str
    start: Robot
    fitted: Robot
    parameters: tuple[str, ...]
    values: Mapping[str, float]
    sigma: Mapping[str, float]
    cost_start: float
    cost_final: float
    n_residuals: int
    dof: int
    reduced_chi2: float
    correlation: list
    table: list[ResidualRow] = field(repr=False)
    table_start: list[ResidualRow] = field(repr=False)
    lsq_status: int = 0
    message: str = ""
    nfev: int = 0
    n_simulated_evaluations: int = 0
    runtime: float = 0.0
    max_nfev: int | None = None

    __repr__ = compact_repr

    @property
    def converged(self) -> bool:
        """``least_squares`` stopped on a convergence test (not on the evaluation limit or an error)."""
        return self.lsq_status > 0

    @property
    def status(self) -> CalibrationStatus:
        """``calibrated`` if the fit converged, else ``not_converged`` (its values are the last iterate)."""
        return CalibrationStatus.CALIBRATED if self.converged else CalibrationStatus.NOT_CONVERGED

    def stop_reason(self) -> str:
        """Why an unconverged fit stopped, and what to change (empty when it converged)."""
        if self.converged:
            return ""
        limit = f" (limit {self.max_nfev})" if self.max_nfev is not None else ""
        return (f"least_squares stopped after {self.nfev} evaluation(s){limit} before converging ({self.message}); "
                "the values are the last iterate, not a calibration: raise the evaluation limit "
                "(mhrtrajopt calibrate --max-nfev).")

    @property
    def n_matched(self) -> int:
        """Experiment rows the fitted model matches within 2 sd on all three metrics."""
        return sum(1 for r in self.table if r.kind == "experiment" and r.matched_2sd)

    @property
    def n_rows(self) -> int:
        """Experiment rows of this robot."""
        return sum(1 for r in self.table if r.kind == "experiment")

    def description(self) -> str:
        """One-line description for the robot file."""
        fitted = ", ".join(f"{p} = {self.values[p]:.4g} +- {self.sigma[p]:.2g}" for p in self.parameters)
        if not self.converged:
            return (f"MultiMo-MHR {self.robot_name}: NOT CONVERGED least-squares fit (last iterate after "
                    f"{self.nfev} evaluations, not a calibration): {fitted}")
        return (f"MultiMo-MHR {self.robot_name} calibrated by mhrtrajopt.studies.calibration (least squares on the "
                f"paper's constant-height experiment table and passive height-ratio band): {fitted}; "
                f"{self.n_matched}/{self.n_rows} experiment rows within 2 sd")

    def to_dict(self) -> dict[str, Any]:
        """Inputs and results for result files."""
        from mhrtrajopt import __version__

        return {
            "version": __version__, "robot_name": self.robot_name, "parameters": list(self.parameters),
            "values": dict(self.values), "sigma": dict(self.sigma), "start": self.start.to_dict(),
            "fitted": self.fitted.to_dict(), "cost_start": self.cost_start, "cost_final": self.cost_final,
            "n_residuals": self.n_residuals, "dof": self.dof, "reduced_chi2": self.reduced_chi2,
            "correlation": self.correlation, "status": self.status.value, "converged": self.converged,
            "least_squares_status": self.lsq_status, "message": self.message, "nfev": self.nfev,
            "n_simulated_evaluations": self.n_simulated_evaluations, "runtime_s": self.runtime,
            "max_nfev": self.max_nfev, "passive_sd": PASSIVE_SD, "n_matched": self.n_matched,
            "n_rows": self.n_rows, "terminal_velocity": self.fitted.terminal_velocity,
            "table": [r.to_dict() for r in self.table],
        }


def calibrate(
    robot: str | Robot,
    *,
    robot_name: str | None = None,
    parameters: Iterable[str] = DEFAULT_PARAMETERS,
    rows: Sequence[ExperimentRow] | None = None,
    passive_heights: Sequence[float] | None = None,
    max_nfev: int | None = 40,
    options: SimulationOptions | None = None,
) -> CalibrationResult:
    """Fit unpublished robot parameters to the paper's experiments by least squares.

    Parameters
    ----------
    robot : {"R1", "R2"} or Robot
        Starting robot (a preset name, or a robot with ``robot_name`` given).
    robot_name : {"R1", "R2"}, optional
        Which robot's experiment rows and passive drops to use (default: ``robot`` when it is a name).
    parameters : iterable of str
        Fields to fit, from :data:`FITTABLE_PARAMETERS` (default :data:`DEFAULT_PARAMETERS`).
    rows : sequence of ExperimentRow, optional
        Experiment rows (default: all of that robot's, :func:`load_experiments`).
    passive_heights : sequence of float, optional
        Passive drop heights [m] (default :data:`PASSIVE_DROP_HEIGHTS` of that robot; ``()`` for none).
    max_nfev : int, optional
        Limit of optimizer function evaluations (``least_squares``'s ``max_nfev``).
    options : SimulationOptions, optional
        Simulation options (default: no stored time series).

    Returns
    -------
    CalibrationResult
        With ``status`` ``not_converged`` when ``least_squares`` stopped on ``max_nfev`` (or could not
        proceed): its values are then the last iterate, not a calibration.
    """
    t0 = time.perf_counter()
    if isinstance(robot, str):
        key = robot.strip().upper()
        if key not in PRESETS:
            raise ValueError(f"robot = {robot!r}; valid: {', '.join(PRESETS)} (or a Robot with robot_name=)")
        base, name = PRESETS[key], robot_name or key
    elif isinstance(robot, Robot):
        if robot_name is None:
            raise ValueError("robot_name ('R1' or 'R2') is needed with a Robot: it selects the experiment rows")
        base, name = robot, robot_name
    else:
        raise TypeError(f"robot must be 'R1', 'R2' or a Robot, got {robot!r}")
    if name not in PASSIVE_DROP_HEIGHTS:
        raise ValueError(f"robot_name = {name!r}; valid: {', '.join(PASSIVE_DROP_HEIGHTS)}")
    params = tuple(parameters)
    bad = [p for p in params if p not in FITTABLE_PARAMETERS]
    if bad or not params or len(set(params)) != len(params):
        raise ValueError(f"parameters = {list(params)!r}: choose distinct names from {', '.join(FITTABLE_PARAMETERS)}")
    rows = load_experiments(name) if rows is None else tuple(rows)
    heights = PASSIVE_DROP_HEIGHTS[name] if passive_heights is None else tuple(passive_heights)
    if len(rows) * 3 + len(heights) <= len(params):
        raise ValueError(f"{len(rows)} rows and {len(heights)} passive heights give too few residuals "
                         f"for {len(params)} parameters")
    opts = options or NO_SERIES_OPTIONS
    model = _Model(base, params, rows, heights, opts)
    x0 = np.ones(len(params))
    start_points = model.points(base)
    r0 = _residual_vector(rows, start_points[0], heights, start_points[1])
    upper = np.array([_UPPER[p] for p in params]) / model.scale
    sol = least_squares(model.residuals, x0, bounds=(np.full(len(params), 1e-6), upper), method="trf",
                        diff_step=1e-3, x_scale=1.0, max_nfev=max_nfev)
    fitted = model.robot(sol.x)
    fit_points = model.points(fitted)
    r = _residual_vector(rows, fit_points[0], heights, fit_points[1])
    m, n = r.size, len(params)
    dof = max(m - n, 1)
    s2 = float(r @ r) / dof
    J = np.asarray(sol.jac, dtype=float)
    try:
        cov_x = np.linalg.inv(J.T @ J) * s2
    except np.linalg.LinAlgError:
        cov_x = np.full((n, n), math.inf)
    cov = cov_x * np.outer(model.scale, model.scale)
    sd = np.sqrt(np.clip(np.diag(cov), 0.0, None))
    with np.errstate(invalid="ignore", divide="ignore"):
        corr = cov / np.outer(sd, sd)
    table = residual_table(fitted, rows, passive_heights=heights, robot_name=name, points=fit_points)
    table_start = residual_table(base, rows, passive_heights=heights, robot_name=name, points=start_points)
    return CalibrationResult(
        robot_name=name, start=base, fitted=fitted, parameters=params,
        values={p: float(getattr(fitted, p)) for p in params}, sigma={p: float(s) for p, s in zip(params, sd)},
        cost_start=0.5 * float(r0 @ r0), cost_final=0.5 * float(r @ r), n_residuals=m, dof=dof, reduced_chi2=s2,
        correlation=[[float(v) for v in row] for row in corr], table=table, table_start=table_start,
        lsq_status=int(sol.status), message=str(sol.message), nfev=int(sol.nfev),
        n_simulated_evaluations=model.n_evaluations, runtime=time.perf_counter() - t0, max_nfev=max_nfev,
    )
