"""The grids and sizes of a paper reproduction (:class:`ReproduceSettings`): the full run and the quick one."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping

__all__ = ["ReproduceSettings", "full_settings", "quick_settings"]


@dataclass(frozen=True)
class ReproduceSettings:
    """Grids and sizes of a reproduce run (SI; see :func:`full_settings` and :func:`quick_settings`).

    Attributes
    ----------
    quick : bool
        A reduced run (tiny grids).
    workers : int
        Processes for the sweeps, the impact map, the OCP files and the Monte Carlo.
    design_robots : tuple of str
        Robots of the design section.
    design_hop_heights : tuple of float
        Hop heights of the passive-drop stroke table [m] (4 m and 30.7 m are always added).
    passive_heights : mapping of str to tuple of float
        Passive drop heights per robot [m] (the paper's trials).
    calibration_robots : tuple of str
        Robots to calibrate.
    calibration_max_nfev : int
        Least-squares evaluation limit per robot.
    eq_robots : tuple of str
        Robots of the equilibrium map.
    eq_alpha_r : tuple of float
        ``alpha_r*`` grid of the equilibrium map [-].
    crit_masses, crit_fractions : tuple of float
        Critical-map grid: total masses [kg] and body fractions [-].
    fig3_heights : tuple of float
        Heights of the prescribed-TWR table [m].
    fig3_alpha_p : tuple
        Its entries (``"alpha_r*"`` and prescribed values [-]).
    fig3_map_alpha_p, fig3_map_heights, fig3_curve_heights : tuple of float
        The (small) Fig. 7 grids of the Fig. 3 compare run [-], [m], [m].
    fig7_map_alpha_p, fig7_map_heights, fig7_curve_heights : tuple of float
        Fig. 7 grids of the calibrated compare run [-], [m], [m].
    impact_angles, impact_speeds : tuple of float
        Impact-map grid [rad], [m/s].
    frontier_heights, frontier_alphas : tuple of float
        Frontier grid [m], [-].
    frontier_compare : bool
        Also find the best prescribed strategy at each frontier point.
    climb_hops : tuple of int
        Hop counts of the 1 m -> 4 m climb.
    ocp_problems : tuple of str
        Problem-file names (stems in ``problems/``).
    ocp_compare : bool
        Compare each optimum with the prescribed strategies.
    tune_hops : int or None
        Monte Carlo hops of the controller check (None: the spec's).
    savings_robots : tuple of str
        Calibrated robots of the savings section.
    savings_heights : tuple of float
        Its heights [m].
    climb_c3_alpha_p : tuple of float
        C3 thrust levels of the prescribed climbs [-] (capped at the robot's ``alpha_max``, which is added).
    loo_max_nfev : int
        Evaluation limit of each leave-one-out refit.
    sensitivity : bool
        Compute the sensitivity table of the validation section.
    sensitivity_groups : tuple of str or None
        Evaluator groups of the table (:data:`mhrtrajopt.paper.evaluators.GROUPS`; None: all).
    """

    quick: bool
    workers: int
    design_robots: tuple[str, ...]
    design_hop_heights: tuple[float, ...]
    passive_heights: Mapping[str, tuple[float, ...]]
    calibration_robots: tuple[str, ...]
    calibration_max_nfev: int
    eq_robots: tuple[str, ...]
    eq_alpha_r: tuple[float, ...]
    crit_masses: tuple[float, ...]
    crit_fractions: tuple[float, ...]
    fig3_heights: tuple[float, ...]
    fig3_alpha_p: tuple
    fig3_map_alpha_p: tuple[float, ...]
    fig3_map_heights: tuple[float, ...]
    fig3_curve_heights: tuple[float, ...]
    fig7_map_alpha_p: tuple[float, ...]
    fig7_map_heights: tuple[float, ...]
    fig7_curve_heights: tuple[float, ...]
    impact_angles: tuple[float, ...]
    impact_speeds: tuple[float, ...]
    frontier_heights: tuple[float, ...]
    frontier_alphas: tuple[float, ...]
    frontier_compare: bool
    climb_hops: tuple[int, ...]
    ocp_problems: tuple[str, ...]
    ocp_compare: bool
    tune_hops: int | None
    savings_robots: tuple[str, ...] = ("R1", "R2")
    savings_heights: tuple[float, ...] = (1.0, 2.0, 4.0)
    climb_c3_alpha_p: tuple[float, ...] = (0.99,)
    loo_max_nfev: int = 20
    sensitivity: bool = True
    sensitivity_groups: tuple[str, ...] | None = None

    def __post_init__(self) -> None:
        if isinstance(self.workers, bool) or not isinstance(self.workers, int) or self.workers < 1:
            raise ValueError(f"workers = {self.workers!r} is not allowed: it must be an integer >= 1")

    def grids(self) -> dict[str, Any]:
        """The grids as a JSON-able dict (for the report's inputs section; angles in degrees)."""
        import dataclasses
        import math

        out = dataclasses.asdict(self)
        out["impact_angles_deg"] = [round(math.degrees(a), 10) for a in out.pop("impact_angles")]
        return out


def _tidy(values) -> tuple[float, ...]:
    return tuple(float(f"{v:.12g}") for v in values)


_PROBLEMS = ("r1_periodic_1m", "r1_periodic_2m", "r1_periodic_4m", "r1_experiment_like_1m",
             "r1_transition_1m_to_1.5m", "r1_climb_1m_to_3m", "r2_periodic_1m", "r2_periodic_2m", "r2_periodic_4m",
             "r2_planar_2m_0.5m")


def full_settings(workers: int = 2) -> ReproduceSettings:
    """The settings of the full run (about 4-5 minutes on 2 cores).

    Parameters
    ----------
    workers : int
        Processes for the sweeps, the impact map, the OCP files and the Monte Carlo (default 2).

    Returns
    -------
    ReproduceSettings
    """
    import numpy as np

    return ReproduceSettings(
        quick=False, workers=workers, design_robots=("R1", "R2"),
        design_hop_heights=(0.5, 1.0, 2.0, 3.0, 4.0, 6.0, 8.0, 12.0, 16.0, 20.0, 30.7),
        passive_heights={"R1": (0.5, 1.5, 2.5, 3.5), "R2": (1.0, 2.0, 3.0, 4.0)},
        calibration_robots=("R1", "R2"), calibration_max_nfev=40,
        eq_robots=("R1", "R2"),
        eq_alpha_r=(0.50, 0.55, 0.60, 0.65, 0.70, 0.75, 0.80, 0.85, 0.90, 0.92, 0.95, 0.99),
        crit_masses=_tidy(np.geomspace(0.05, 5.0, 20)), crit_fractions=_tidy(np.linspace(0.40, 0.95, 20)),
        fig3_heights=(1.0, 2.0, 4.0, 8.0), fig3_alpha_p=("alpha_r*", 0.80, 0.90, 0.99, 1.25, 1.50, 2.00, 4.00),
        fig3_map_alpha_p=(0.0, 0.4, 0.6, 0.8), fig3_map_heights=(0.5, 2.0, 4.0), fig3_curve_heights=(1.0, 2.0, 4.0),
        fig7_map_alpha_p=_tidy(np.arange(0.0, 0.951, 0.05)), fig7_map_heights=_tidy(np.linspace(0.5, 4.0, 8)),
        fig7_curve_heights=(0.5, 1.0, 1.5, 2.0, 3.0, 4.0),
        impact_angles=_tidy(np.radians(np.arange(0.0, 15.01, 1.0))), impact_speeds=_tidy(np.arange(1.0, 8.01, 0.5)),
        frontier_heights=(1.0, 2.0, 4.0, 6.0, 8.0), frontier_alphas=(1.0, 1.5, 2.0, 4.0), frontier_compare=True,
        climb_hops=(2, 3, 4, 5), ocp_problems=_PROBLEMS, ocp_compare=True, tune_hops=None,
    )


def quick_settings(workers: int = 1) -> ReproduceSettings:
    """A reduced run over tiny grids (for the tests: about a minute).

    Parameters
    ----------
    workers : int
        Processes for the sweeps, the impact map, the OCP files and the Monte Carlo (default 1).

    Returns
    -------
    ReproduceSettings
    """
    import numpy as np

    return ReproduceSettings(
        quick=True, workers=workers, design_robots=("R1",), design_hop_heights=(1.0,),
        passive_heights={"R1": (0.5, 3.5)}, calibration_robots=("R1",), calibration_max_nfev=40,
        eq_robots=("R1",), eq_alpha_r=(0.50,), crit_masses=(0.2, 2.0), crit_fractions=(0.5, 0.9),
        fig3_heights=(1.0, 4.0), fig3_alpha_p=("alpha_r*", 0.90), fig3_map_alpha_p=(0.4, 0.6), fig3_map_heights=(0.5, 1.0),
        fig3_curve_heights=(1.0,), fig7_map_alpha_p=(0.3, 0.5, 0.7), fig7_map_heights=(0.5, 1.0),
        fig7_curve_heights=(1.0,), impact_angles=_tidy(np.radians([0.0, 10.0])), impact_speeds=(4.0, 6.0),
        frontier_heights=(2.0,), frontier_alphas=(1.5,), frontier_compare=False, climb_hops=(2,),
        ocp_problems=("r1_periodic_1m",), ocp_compare=False, tune_hops=2,
        savings_robots=("R1",), savings_heights=(1.0,), climb_c3_alpha_p=(), loo_max_nfev=8, sensitivity=True,
        sensitivity_groups=("design", "impact"),
    )
