"""The report's rows as functions of a robot: what the reproduce sections compute, one group at a time.

Each evaluator takes a :class:`~mhrtrajopt.model.parameters.Robot` and
returns ``{paper-value key: toolbox value}`` (SI; None where the model has
no value), computed with the same library functions the sections call. The
reproduce sections use some of them directly (design, impact); the
validation section calls them on perturbed robots for the one-at-a-time
sensitivity table (:func:`mhrtrajopt.paper.validation.sensitivities`).

:data:`GROUPS` names, for each evaluator, the keys it returns and the robot
of the report the rows are computed on.
"""

from __future__ import annotations

import math
from typing import Any, Callable, Mapping

from mhrtrajopt.errors import MhrError
from mhrtrajopt.model.parameters import Robot

__all__ = ["design_values", "design_report", "impact_values", "equilibrium_values", "fig3_values",
           "passive_values", "accumulation_values", "experiment_values_of", "GROUPS", "evaluate_group",
           "IMPACT_ANGLE", "IMPACT_SPEED"]

#: The paper's reference touchdown of its impact analysis: leg angle [rad] and vertical speed [m/s].
IMPACT_ANGLE = math.radians(10.0)
IMPACT_SPEED = 6.0
_YES = {True: "yes", False: "no"}


def design_report(robot: Robot, hop_heights=(4.0, 30.7), **kwargs: Any):
    """:func:`mhrtrajopt.design.sizing.design_analysis` of ``robot`` (4 m and 30.7 m always included).

    Parameters
    ----------
    robot : Robot
        The robot.
    hop_heights : sequence of float
        Hop heights [m] to analyse (4 m and 30.7 m are added).
    **kwargs : dict
        Further keyword arguments of :func:`~mhrtrajopt.design.sizing.design_analysis`.

    Returns
    -------
    DesignReport
        What :func:`~mhrtrajopt.design.sizing.design_analysis` returns.
    """
    from mhrtrajopt.design.sizing import design_analysis

    heights = tuple(sorted(set(hop_heights) | {4.0, 30.7}))
    return design_analysis(robot, hop_heights=heights, **kwargs)


def design_values(rep_or_robot: Any) -> dict[str, Any]:
    """The design and energy-storage rows of a design report (or of a robot's, computed here).

    Parameters
    ----------
    rep_or_robot : DesignReport or Robot
        A design report, or a robot whose report :func:`design_report` computes.

    Returns
    -------
    dict of str to Any
        Values by paper-value key [SI] (None where not computable).
    """
    rep = rep_or_robot if hasattr(rep_or_robot, "stroke_at") else design_report(rep_or_robot)
    at4, at30 = rep.stroke_at(4.0), rep.stroke_at(30.7)
    out: dict[str, Any] = {"design.p_cr": rep.leg.critical_buckling_load}
    for g in (1.25, 1.5, 2.0):
        row = rep.scaling_row("diameter", g)
        out[f"design.r_cbf_{g:g}"] = row.R_CBF
        out[f"design.r_m_{g:g}"] = row.R_m
    st = rep.storage
    out.update({
        "design.tube_mass_fraction": rep.leg.tube_mass_fraction,
        "design.td_speed_4m": at4.touchdown_speed,
        "design.accel_7.5": rep.loads.reference_deceleration_g,
        "design.force_7.5": rep.loads.reference_leg_force,
        "design.body_accel_4m": at4.body_load_g,
        "design.body_force_4m": at4.band_force,
        "design.td_over_body": rep.loads.reference_leg_force / at4.band_force,
        "design.terminal_velocity": rep.loads.terminal_velocity,
        "design.td_speed_30.7m": at30.touchdown_speed,
        "design.accel_terminal": rep.loads.terminal_deceleration_g,
        "design.force_terminal": rep.loads.terminal_leg_force,
        "design.survives_terminal": _YES[bool(rep.loads.survives_terminal_velocity)],
        "storage.band_se": st.band_specific_energy,
        "storage.steel_se": st.steel_specific_energy,
        "storage.ratio": st.band_over_steel,
        "storage.energy_4m": at4.stored_energy,
        "storage.robot_se": st.robot_specific_energy,
    })
    return out


def impact_values(robot_or_outcome: Any) -> dict[str, Any]:
    """The impact-mechanics rows (6 m/s, 10 deg touchdown) of a robot (or of its computed outcome).

    Parameters
    ----------
    robot_or_outcome : Robot or ImpactOutcome
        A robot, or its outcome of :func:`~mhrtrajopt.control.impact_map.stance_from_touchdown` at the
        reference touchdown.

    Returns
    -------
    dict of str to Any
        Values by paper-value key [SI] (None where not computable).
    """
    from mhrtrajopt.control.impact_map import stance_from_touchdown

    ref = robot_or_outcome
    if isinstance(ref, Robot):
        ref = stance_from_touchdown(ref, IMPACT_ANGLE, IMPACT_SPEED)
    if not ref.ok:
        return {k: None for k in ("impact.liftoff_angle", "impact.mu_required", "impact.vertical",
                                  "impact.horizontal", "impact.rotational", "impact.lost")}
    return {"impact.liftoff_angle": abs(ref.liftoff_angle), "impact.mu_required": ref.mu_required,
            "impact.vertical": ref.vertical, "impact.horizontal": ref.horizontal,
            "impact.rotational": ref.rotational, "impact.lost": ref.lost}


def equilibrium_values(robot: Robot) -> dict[str, Any]:
    """The Fig. 2a rows: the C1 equilibrium at ``alpha_r* = 50 %`` and ``99 %`` (``EquilibriumCase``).

    Parameters
    ----------
    robot : Robot
        The robot.

    Returns
    -------
    dict of str to Any
        Values by paper-value key [SI] (None where not computable).
    """
    from mhrtrajopt.studies.map_cases import EquilibriumCase
    from mhrtrajopt.sweep.engine import CaseFailed, CaseInfeasible

    case = EquilibriumCase({"robot": robot})
    out: dict[str, Any] = {}
    for alpha, keys in ((0.50, ("fig2a.twr_cyc_50",)), (0.99, ("fig2a.height_99", "fig2a.twr_cyc_99"))):
        try:
            res = case({"robot": "robot", "alpha_r": alpha})
        except (CaseFailed, CaseInfeasible, ValueError, MhrError):
            res = None
        for k in keys:
            out[k] = None if res is None else float(res["height" if k.startswith("fig2a.height") else "twr_cyc"])
    return out


def fig3_values(robot: Robot) -> dict[str, Any]:
    """The Fig. 3 rows: the C1 steady state at 1 m and the C3 (alpha_p = 90 %) steady state at 4 m.

    Parameters
    ----------
    robot : Robot
        The robot.

    Returns
    -------
    dict of str to Any
        Values by paper-value key [SI] (None where not computable).
    """
    from mhrtrajopt.steady.steady_state import find_steady_state

    out: dict[str, Any] = {}
    for key, h, crit, alpha in (("fig3.twr_cyc_1m_c1", 1.0, "C1", None), ("fig3.twr_cyc_4m_90", 4.0, "C3", 0.90)):
        try:
            out[key] = find_steady_state(robot, h, crit, alpha_p=alpha, explain_unreachable=False).twr_cyc
        except (ValueError, MhrError):
            out[key] = None
    return out


def passive_values(robot: Robot, heights=(0.5, 3.5, 4.0)) -> dict[str, Any]:
    """Passive (C0) height ratios ``passive.ratio_<h>m`` at ``heights`` [m].

    Parameters
    ----------
    robot : Robot
        The robot.
    heights : sequence of float
        Drop heights [m].

    Returns
    -------
    dict of str to Any
        Values by paper-value key [SI] (None where not computable).
    """
    from mhrtrajopt.steady.steady_state import NO_SERIES_OPTIONS, apex_map
    from mhrtrajopt.sim.strategies import make_strategy

    out = {}
    for h in heights:
        hop = apex_map(robot, make_strategy("C0", robot), float(h), NO_SERIES_OPTIONS)
        out[f"passive.ratio_{h:g}m"] = hop.delta_rd if hop.completed else None
    return out


def accumulation_values(robot: Robot, height: float = 0.5) -> dict[str, Any]:
    """``alpha_r*`` of the C2 hop that just holds ``height`` [m] (the continuous form of the map's threshold).

    Parameters
    ----------
    robot : Robot
        The robot.
    height : float
        Apex height to hold [m].

    Returns
    -------
    dict of str to Any
        Values by paper-value key [SI] (None where not computable).
    """
    from mhrtrajopt.steady.steady_state import find_steady_state

    try:
        return {"fig7.accumulation_alpha_r": find_steady_state(robot, height, "C2", explain_unreachable=False).alpha_r}
    except (ValueError, MhrError):
        return {"fig7.accumulation_alpha_r": None}


def experiment_values_of(robot: Robot, name: str, keys=None) -> dict[str, Any]:
    """The experiment-table rows of robot ``name`` and (R2) the C1 - C3 differences, on ``robot``.

    ``keys`` (optional) limits the work to the rows those keys need.

    Parameters
    ----------
    robot : Robot
        The robot the model runs on.
    name : str
        The preset whose experiment rows are evaluated (``R1`` or ``R2``).
    keys : collection of str, optional
        The paper-value keys needed (None: every row).

    Returns
    -------
    dict of str to Any
        Values by paper-value key [SI] (None where not computable).
    """
    from mhrtrajopt.studies.calibration import load_experiments, model_at_row
    from mhrtrajopt.paper.values import experiment_key

    pairs = {1: (("C1", 73.0), ("C3", 125.0)), 2: (("C1", 77.0), ("C3", 125.0))}
    out: dict[str, Any] = {}
    twr: dict[tuple, float] = {}
    for row in load_experiments(name):
        key = experiment_key(name, row.criterion.value, 100 * row.alpha_p, row.h_d)
        ident = (row.criterion.value, round(100 * row.alpha_p, 6))
        needed_by_diff = name == "R2" and any(
            f"exp.c1_c3_reduction_{h}m" in keys and ident in pair and round(row.h_d) == h
            for h, pair in pairs.items()) if keys is not None else True
        if keys is not None and not needed_by_diff and not any(f"{key}.{m}" in keys
                                                              for m in ("delta_rd", "alpha_r", "twr_cyc")):
            continue
        pt = model_at_row(robot, row)
        delta = 1.0 if (row.criterion.value == "C3" and pt.status == "ok") else pt.delta_rd
        out.update({f"{key}.delta_rd": delta, f"{key}.alpha_r": pt.alpha_r, f"{key}.twr_cyc": pt.twr_cyc})
        twr[(*ident, round(row.h_d))] = pt.twr_cyc
    if name == "R2":
        for h, ((c1, a1), (c3, a3)) in pairs.items():
            if (c1, a1, h) in twr and (c3, a3, h) in twr:
                out[f"exp.c1_c3_reduction_{h}m"] = twr[(c1, a1, h)] - twr[(c3, a3, h)]
    return out


def _keys_design(key: str) -> bool:
    return key.startswith(("design.", "storage."))


#: Evaluator groups: name -> (robot label in the report, evaluator(robot), predicate on the keys it returns).
GROUPS: dict[str, tuple[str, Callable[[Robot], Mapping[str, Any]], Callable[[str], bool]]] = {
    "design": ("R1", design_values, _keys_design),
    "impact": ("R1", impact_values, lambda k: k.startswith("impact.")),
    "fig2a": ("R1-ideal", equilibrium_values, lambda k: k in ("fig2a.twr_cyc_50", "fig2a.height_99",
                                                              "fig2a.twr_cyc_99")),
    "fig3": ("R1-ideal", fig3_values, lambda k: k in ("fig3.twr_cyc_1m_c1", "fig3.twr_cyc_4m_90")),
    "passive_R1": ("R1-calibrated", lambda r: passive_values(r, (0.5, 3.5)),
                   lambda k: k in ("passive.ratio_0.5m", "passive.ratio_3.5m")),
    "passive_R2": ("R2-calibrated", lambda r: passive_values(r, (4.0,)), lambda k: k == "passive.ratio_4m"),
    "fig7": ("R1-calibrated", accumulation_values, lambda k: k == "fig7.accumulation_alpha_r"),
    "exp_R1": ("R1-calibrated", lambda r, keys=None: experiment_values_of(r, "R1", keys),
               lambda k: k.startswith("exp.R1-")),
    "exp_R2": ("R2-calibrated", lambda r, keys=None: experiment_values_of(r, "R2", keys),
               lambda k: k.startswith("exp.R2-") or k.startswith("exp.c1_c3_reduction")),
}
#: Groups whose evaluator takes the keys wanted (and skips the work the others need).
_KEYED = ("exp_R1", "exp_R2")


def evaluate_group(args: tuple) -> dict[str, Any]:
    """``GROUPS[name]``'s evaluator on ``robot`` (a picklable worker task: ``(name, robot[, keys])``).

    Parameters
    ----------
    args : tuple
        ``(name, robot)`` or ``(name, robot, keys)``: a key of ``GROUPS``, the Robot and (experiment
        groups only) the keys whose rows are needed.

    Returns
    -------
    dict of str to Any
        Values by paper-value key [SI] (None where not computable).
    """
    name, robot, *rest = args
    func = GROUPS[name][1]
    if name in _KEYED and rest:
        return dict(func(robot, set(rest[0])))
    return dict(func(robot))
