"""The numbers the MultiMo-MHR paper publishes, for the reproduce report.

Source: the MultiMo-MHR paper (``multimo-mhr-paper.tex`` in the project's
shared reference folder), copied here by hand with the section each number
comes from and its printed form. The experiment-table rows are not repeated
here: they come from ``mhrtrajopt/data/paper_experiments.csv`` (the same table,
see :func:`mhrtrajopt.studies.calibration.load_experiments`) through
:func:`experiment_values`.

Every :class:`PaperValue` holds the value in SI (fractions for percentages,
radians for angles) and the display unit of the report; ``tolerance`` (in
the display unit) is what counts as reproduced: half the last printed digit
for plain numbers, a stated allowance for the paper's "about" (~) values and
two standard deviations for the experiment rows. ``why`` is the one line the
report prints when the toolbox's value is outside the tolerance: it says
where the difference comes from, as far as this toolbox's analyses show.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass

__all__ = ["Status", "PaperValue", "PAPER_VALUES", "DISPLAY_SCALE", "experiment_values", "paper_value",
           "compare_value", "EXPERIMENT_METRICS"]


class Status(str, enum.Enum):
    """How a toolbox value compares with the paper's."""

    MATCH = "match"          # within the tolerance
    CLOSE = "close"          # within 10 % of the paper's value
    DIFFERS = "differs"      # further off
    NOT_AVAILABLE = "n/a"    # the toolbox has no such value (reason in the row)
    NOT_RUN = "not run"      # the section was skipped (quick run) or failed


#: Display unit -> factor from the SI value [-].
DISPLAY_SCALE: dict[str, float] = {
    "%": 100.0, "pp": 100.0, "deg": 180.0 / math.pi, "m": 1.0, "m/s": 1.0, "N": 1.0, "g": 1.0, "J": 1.0,
    "J/kg": 1.0, "-": 1.0, "x": 1.0,
}


@dataclass(frozen=True)
class PaperValue:
    """One published number (or claim).

    Attributes
    ----------
    key : str
        Stable identifier (the toolbox's value is looked up by it).
    where : str
        Section, figure or table of the paper.
    quantity : str
        What it is.
    printed : str
        The value as the paper prints it.
    value : float or str
        SI value (fraction, rad, m, N, ...), or a word for a qualitative claim.
    unit : str
        Display unit (a key of :data:`DISPLAY_SCALE`); ``g`` is a multiple of standard gravity.
    tolerance : float
        Reproduced if ``|toolbox - paper| <= tolerance`` in the display unit.
    why : str
        Why the toolbox's value differs (printed when it does); ``{name}`` fields are filled
        from the computed values of the run (see :func:`mhrtrajopt.paper.run.reproduce`).
    """

    key: str
    where: str
    quantity: str
    printed: str
    value: float | str
    unit: str
    tolerance: float
    why: str = ""

    def __post_init__(self) -> None:
        if self.unit not in DISPLAY_SCALE:
            raise ValueError(f"unit {self.unit!r} of {self.key!r}; valid: {', '.join(DISPLAY_SCALE)}")

    @property
    def display(self) -> float | str:
        """The value in the display unit."""
        return self.value if isinstance(self.value, str) else self.value * DISPLAY_SCALE[self.unit]


_F2A = "Fig. 2a text (Limited rebound TWR)"
_F2B = "Fig. 2b text"
_F3 = "Fig. 3 text (Prescribed rebound TWR)"
_ACC = "Energy accumulation and dissipation (Fig. 7a)"
_EFF = "Hopping experimental efficiency (Table II)"
_IMP = "Impact mechanics (Fig. 5)"
_LEG = "Robot design: leg design"
_ES = "Robot design: energy storage"

_LAG = ("the paper's model has ideal thrust; here the motors have no lag either, so the gap is in the loss "
        "parameters the paper does not publish (band damping b_stance = 3 N s/m, drag from v_t = 12.9 m/s)")
_EARLY = ("the C1 equilibrium at alpha_r* = 99 % lies at {r1_eq_99_height:.4g} m with TWR_cyc = {r1_eq_99_twr:.4g} %; "
          "the rest of the gap is in the loss parameters the paper does not publish (band damping b_stance = 3 N s/m, "
          "drag from v_t = 12.9 m/s)")

_IMPACT = ("the touchdown map takes {imp_td:.3g} % (the paper's 17 % 'losses in foot contact'), the liftoff map "
           "{imp_lo:.3g} % and the band damping most of the rest; moving the damping into the stop (b_stance = 0, the "
           "Fig. 5 section's contact variant) gives {imp_v0:.3g} / {imp_h0:.3g} / {imp_r0:.2g} / {imp_l0:.3g} % "
           "(vertical / horizontal / rotational / lost; RMS {imp_dist0:.3g} pp from the paper's split against "
           "{imp_dist:.3g} pp) but breaks the passive height ratio, so the default is kept")

#: The published numbers of the paper (the experiment table is added by :func:`experiment_values`).
PAPER_VALUES: tuple[PaperValue, ...] = (
    # ---- Fig. 2a ----
    PaperValue("fig2a.twr_cyc_50", _F2A, "TWR_cyc at alpha_r* = 50 % (C1 equilibrium, R1, ideal motors)",
               "26.8 %", 0.268, "%", 0.05, _LAG),
    PaperValue("fig2a.height_99", _F2A, "maximum (equilibrium) height at alpha_r* = 99 % (R1)", "30.7 m", 30.7,
               "m", 0.05, _EARLY),
    PaperValue("fig2a.twr_cyc_99", _F2A, "TWR_cyc at alpha_r* = 99 % (R1)", "83.7 %", 0.837, "%", 0.05, _EARLY),
    PaperValue("fig2a.below_flight", _F2A, "TWR_cyc < 100 % in all cases (hopping cheaper than flight)",
               "TWR_cyc < 100 %", "yes", "-", 0.0),
    # ---- Fig. 2b ----
    PaperValue("fig2b.added_mass_pct", _F2B, "200 g added to R1, as a share of its mass", "28.7 %", 0.287, "%",
               0.05),
    PaperValue("fig2b.body_vs_leg", _F2B, "200 g on the body raises the critical thrust less than on the leg",
               "modest increase (body) vs leg", "yes", "-", 0.0),
    PaperValue("fig2b.fraction_vs_mass", _F2B,
               "alpha_r*_cr more sensitive to m_B/m_T than to m_T over [0.05, 5] kg, [40, 95] %",
               "more sensitive to the body mass ratio", "yes", "-", 0.0),
    # ---- Fig. 3 ----
    PaperValue("fig3.twr_cyc_1m_c1", _F3, "TWR_cyc(1 m, alpha_p = alpha_r*) (C1 steady state, R1, ideal motors)",
               "35 %", 0.35, "%", 0.5,
               _LAG + "; the toolbox's 1 m C1 steady state has alpha_r* = {fig3_alpha_r_1m:.3g} %"),
    PaperValue("fig3.twr_cyc_4m_90", _F3, "TWR_cyc(4 m, alpha_p = 90 %) (C3 steady state, R1, ideal motors)",
               "34 %", 0.34, "%", 0.5, _LAG),
    PaperValue("fig3.decreasing_1_4m", _F3, "between 1 and 4 m, higher alpha_p gives lower alpha_r* and TWR_cyc",
               "lower alpha_r* and TWR_cyc", "yes", "-", 0.0),
    PaperValue("fig3.nonmonotonic_8m", _F3, "at 8 m alpha_r* is not monotonically decreasing with alpha_p",
               "not monotonically decreasing", "yes", "-", 0.0),
    # ---- passive hops and accumulation (experiments; calibrated robots) ----
    PaperValue("passive.ratio_0.5m", _ACC, "passive height ratio delta_rd at a 0.5 m drop (R1, calibrated)",
               "50 (0.5 m drop height)", 0.50, "%", 2.5,
               "the band is read from the text ('about', sd 0.025 assumed); the calibration balances it against "
               "the experiment table"),
    PaperValue("passive.ratio_3.5m", _ACC, "passive height ratio delta_rd at a 3.5 m drop (R1, calibrated)",
               "35 (3.5-4 m drop height)", 0.35, "%", 2.5,
               "the band is read from the text ('about', sd 0.025 assumed)"),
    PaperValue("passive.ratio_4m", _ACC, "passive height ratio delta_rd at a 4 m drop (R2, calibrated)",
               "35 (3.5-4 m drop height)", 0.35, "%", 2.5,
               "the calibrated R2 (terminal velocity {vt_cal_r2:.3g} m/s) fits the experiment table at the cost of "
               "the text's passive band at 4 m; the defaults give {passive_r2_4m_default:.3g} %"),
    PaperValue("fig7.accumulation_alpha_r", _ACC,
               "least alpha_r* at which C2 accumulates energy (delta_rd >= 1), 0.5-4 m drops (R1, calibrated)",
               "alpha_r* >= 40 %", 0.40, "%", 5.0,
               "the model's lowest C2 threshold is at the {fig7_thr_h:.3g} m drop (interpolated on the alpha_p grid of "
               "the map); at 1 m the experiment table's own R1-C2 row needs alpha_r* = 55.2 % for delta_rd = 0.98"),
    PaperValue("exp.c1_c3_reduction_1m", _EFF, "TWR_cyc of R2-C1 (73 %) minus R2-C3 (125 %) at h_d ~ 1 m",
               "~13 %", 0.13, "pp", 2.0,
               "each row is within 2 sd, but the model's C1 73 % row is {c1_off_1m:+.3g} pp and its C3 125 % row "
               "{c3_off_1m:+.3g} pp from the means (sd 2.4 and 4.6 pp), so their difference is not reproduced"),
    PaperValue("exp.c1_c3_reduction_2m", _EFF, "TWR_cyc of R2-C1 (77 %) minus R2-C3 (125 %) at h_d ~ 2 m",
               "~11 %", 0.11, "pp", 2.0,
               "each row is within 2 sd, but the model's C1 77 % row is {c1_off_2m:+.3g} pp and its C3 125 % row "
               "{c3_off_2m:+.3g} pp from the means (sd 2.0 and 5.6 pp), so their difference is not reproduced"),
    # ---- impact mechanics ----
    PaperValue("impact.liftoff_angle", _IMP, "liftoff angle after a 6 m/s, 10 deg touchdown (R1)", "45 degrees",
               math.radians(45.0), "deg", 0.5,
               "the paper's 'LO angle' is read as the leg angle at liftoff (its own 35/44 % split puts the velocity "
               "at {imp_paper_vel:.3g} deg, not 45 deg; the toolbox's velocity direction is {imp_vel:.3g} deg); the "
               "leg angle is with the default band damping (b_stance = 3 N s/m, unpublished); without it the leg "
               "lifts off at {imp_lo0:.3g} deg"),
    PaperValue("impact.mu_required", _IMP, "required friction coefficient (6 m/s, 10 deg)", "1", 1.0, "-", 0.5),
    PaperValue("impact.vertical", _IMP, "LO energy share: vertical axis (6 m/s, 10 deg)", "35 %", 0.35, "%", 0.5,
               _IMPACT),
    PaperValue("impact.horizontal", _IMP, "LO energy share: horizontal axis", "44 %", 0.44, "%", 0.5,
               "as for the vertical share: the band damping takes energy the paper keeps, and the toolbox's "
               "velocity leaves at {imp_vel:.3g} deg from vertical against the {imp_paper_vel:.3g} deg of the "
               "paper's split"),
    PaperValue("impact.rotational", _IMP, "LO energy share: rotational axis", "4 %", 0.04, "%", 0.5,
               "the liftoff pitch rate is {imp_omega_lo:.3g} rad/s with I_0 = {I0:.2g} kg m^2; without band damping "
               "the share is {imp_r0:.2g} %"),
    PaperValue("impact.lost", _IMP, "LO energy share: losses in foot contact", "17 %", 0.17, "%", 0.5,
               "here 'lost' is all but the three axes (touchdown and liftoff impacts, band damping, drag, "
               "potential energy); the touchdown impact alone takes {imp_td:.3g} %, the liftoff map {imp_lo:.3g} %"),
    # ---- leg design ----
    PaperValue("design.p_cr", _LEG, "Euler buckling load P_cr(150 GPa, 16 mm, 1 mm, K = 2, 368 mm)", "3638 N",
               3638.0, "N", 0.5),
    PaperValue("design.r_cbf_1.25", _LEG, "R_CBF(gamma_OD = 1.25)", "2", 2.0, "-", 0.05,
               "the paper rounds 2.029 to 2"),
    PaperValue("design.r_cbf_1.5", _LEG, "R_CBF(gamma_OD = 1.5)", "3.6", 3.6, "-", 0.05),
    PaperValue("design.r_cbf_2", _LEG, "R_CBF(gamma_OD = 2)", "8.8", 8.8, "-", 0.05),
    PaperValue("design.r_m_1.25", _LEG, "R_m(gamma_OD = 1.25)", "1.27", 1.27, "-", 0.005),
    PaperValue("design.r_m_1.5", _LEG, "R_m(gamma_OD = 1.5)", "1.53", 1.53, "-", 0.005),
    PaperValue("design.r_m_2", _LEG, "R_m(gamma_OD = 2)", "2.07", 2.07, "-", 0.005),
    PaperValue("design.tube_mass_fraction", _LEG, "leg tube share of the total mass", "~3.2 %", 0.032, "%", 0.2,
               "the paper gives no tube density: {tube_density:.4g} kg/m^3 (CFRP estimate) gives "
               "{tube_mass_g:.3g} g; 3.2 % of the mass needs {density_for_paper:.0f} kg/m^3"),
    PaperValue("design.td_speed_4m", _LEG, "touchdown velocity of a 4 m hop", "7.5 m/s", 7.5, "m/s", 0.05,
               "quadratic drag with v_t = {vt:.3g} m/s lands a 4 m drop at {v4:.3g} m/s (simulator and formula); "
               "7.5 m/s needs v_t = {vt_for_7_5:.3g} m/s (the calibrated R1's {vt_cal:.3g} m/s gives "
               "{v4_cal:.3g} m/s)"),
    PaperValue("design.accel_7.5", _LEG, "peak leg acceleration at 7.5 m/s, 5 mm foot compression", "1147 g's",
               1147.0, "g", 0.5),
    PaperValue("design.force_7.5", _LEG, "peak leg force at 7.5 m/s, 5 mm", "1222 N", 1222.0, "N", 0.5,
               "m_L v^2 / x with the tabulated m_L = 0.109 kg; the paper's 1222 N implies {m_implied_7_5:.4g} kg"),
    PaperValue("design.body_accel_4m", _LEG, "maximum body acceleration in stance (4 m hop, simulator)", "25 g's",
               25.0, "g", 0.5),
    PaperValue("design.body_force_4m", _LEG, "maximum body load in stance (4 m hop, simulator: band force)",
               "146 N", 146.0, "N", 0.5,
               "the 4 m passive drop reaches r = {r4:.4g} m (band force {f4:.4g} N); 146 N is the band force at "
               "the {r_16_6:.4g} m stroke that stores 16.6 J"),
    PaperValue("design.td_over_body", _LEG, "touchdown force over body force (7.5 m/s vs 4 m stance)", "~8x", 8.0,
               "x", 0.5, "{f75:.4g} N over the simulated 4 m band force {f4:.4g} N; the paper's own 1222 N / 146 N "
               "is 8.4"),
    PaperValue("design.terminal_velocity", _LEG, "terminal velocity (the toolbox's default drag is set from it)",
               "12.9 m/s", 12.9, "m/s", 0.05),
    PaperValue("design.td_speed_30.7m", _LEG, "touchdown velocity at the maximum hop height 30.7 m", "12.8 m/s",
               12.8, "m/s", 0.05,
               "quadratic drag (simulator) from 30.7 m gives {v30:.4g} m/s; the paper's model loses less to drag"),
    PaperValue("design.accel_terminal", _LEG, "peak leg acceleration at terminal velocity, 5 mm", "3393 g's", 3393.0,
               "g", 0.5),
    PaperValue("design.force_terminal", _LEG, "peak leg force at terminal velocity, 5 mm", "3615 N", 3615.0, "N",
               0.5, "m_L v^2 / x with the tabulated m_L = 0.109 kg; the paper's 3615 N implies {m_implied_t:.4g} kg"),
    PaperValue("design.survives_terminal", _LEG, "the leg withstands touchdown at terminal velocity (P_cr > F)",
               "can fully withstand", "yes", "-", 0.0),
    # ---- energy storage ----
    PaperValue("storage.band_se", _ES, "band specific energy (tensile tests; a toolbox constant)", "15800.3 J/kg",
               15800.3, "J/kg", 0.05),
    PaperValue("storage.steel_se", _ES, "optimal helical steel spring specific energy (a toolbox constant)",
               "~575 J/kg", 575.0, "J/kg", 0.5),
    PaperValue("storage.ratio", _ES, "band over steel specific energy", "~27.5x", 27.5, "x", 0.05),
    PaperValue("storage.energy_4m", _ES, "energy stored by the bands at a 4 m hop (simulator)", "~16.6 J", 16.6, "J",
               0.5, "the model stores {e4:.3g} J at the {r4:.3g} m stroke of a 4 m passive drop (the model "
               "contract's 16.1 J); 16.6 J needs {r_16_6:.4g} m"),
    PaperValue("storage.robot_se", _ES, "whole-robot specific energy at a 4 m hop", "~24 J/kg", 24.0, "J/kg", 1.0,
               "follows the stored energy: {e4:.3g} J / {m_total:.3g} kg"),
)

#: Experiment-table metrics: key suffix, ExperimentRow field, display unit, printed decimals.
EXPERIMENT_METRICS: tuple[tuple[str, str, str, int], ...] = (
    ("delta_rd", "delta_rd", "-", 2), ("alpha_r", "alpha_r", "%", 1), ("twr_cyc", "twr_cyc", "%", 1),
)


def experiment_key(robot: str, criterion: str, alpha_p_pct: float, h_d: float) -> str:
    """Key stem of one experiment's values (``exp.<robot>-<criterion>-<alpha_p %>-<h_d>m``; add ``.<metric>``)."""
    return f"exp.{robot}-{criterion}-{alpha_p_pct:g}-{h_d:g}m"


def _exp_key(row, metric: str) -> str:
    return f"{experiment_key(row.robot, row.criterion.value, 100 * row.alpha_p, row.h_d)}.{metric}"


def experiment_values() -> tuple[PaperValue, ...]:
    """The experiment table (Table II of the paper) as :class:`PaperValue` rows (tolerance 2 sd)."""
    from mhrtrajopt.studies.calibration import load_experiments

    out = []
    for row in load_experiments():
        for metric, fld, unit, dec in EXPERIMENT_METRICS:
            mean, sd = getattr(row, fld), getattr(row, f"{fld}_sd")
            scale = DISPLAY_SCALE[unit]
            out.append(PaperValue(
                key=_exp_key(row, metric), where="Table II (experiments at constant height)",
                quantity=f"{row.robot}-{row.criterion.value}, alpha_p = {100 * row.alpha_p:g} %, "
                         f"h_d = {row.h_d:g} m: {metric} (calibrated {row.robot})",
                printed=f"{mean * scale:.{dec}f}±{sd * scale:.{dec}f}", value=mean, unit=unit,
                tolerance=2.0 * sd * scale,
                why="outside 2 sd of the experiment with the calibrated parameters (see results/calibration)"))
    return tuple(out)


def paper_value(key: str) -> PaperValue:
    """The published value with ``key`` (KeyError lists none: there are many; see :data:`PAPER_VALUES`).

    Parameters
    ----------
    key : str
        The value's key (as in :data:`PAPER_VALUES` or the experiment values).

    Returns
    -------
    PaperValue

    Raises
    ------
    KeyError
        No published value has ``key``.
    """
    for pv in PAPER_VALUES + experiment_values():
        if pv.key == key:
            return pv
    raise KeyError(f"no published value {key!r}")


def compare_value(pv: PaperValue, toolbox: float | str | None) -> tuple[Status, float | None]:
    """Status and difference (toolbox - paper, display unit) of a toolbox value against ``pv``.

    ``toolbox`` is SI (as ``pv.value``), a word for qualitative claims, or None (not available).

    Parameters
    ----------
    pv : PaperValue
        The published value.
    toolbox : float or str or None
        The toolbox's value [SI], a word for a qualitative claim, or None (not available).

    Returns
    -------
    (Status, float or None)
        ``MATCH`` (within ``pv.tolerance``), ``CLOSE`` (within 10 % of the paper's value), ``DIFFERS`` or
        ``NOT_AVAILABLE`` (None or non-finite), and the difference in ``pv.unit`` (None for words or when
        not available).
    """
    if toolbox is None:
        return Status.NOT_AVAILABLE, None
    if isinstance(pv.value, str) or isinstance(toolbox, str):
        return (Status.MATCH if str(toolbox) == str(pv.value) else Status.DIFFERS), None
    if not math.isfinite(float(toolbox)):
        return Status.NOT_AVAILABLE, None
    scale = DISPLAY_SCALE[pv.unit]
    diff = float(toolbox) * scale - float(pv.value) * scale
    if abs(diff) <= pv.tolerance + 1e-12:
        return Status.MATCH, diff
    if abs(diff) <= 0.1 * abs(float(pv.value) * scale):
        return Status.CLOSE, diff
    return Status.DIFFERS, diff
