"""Reproduce the paper: run every analysis of the toolbox and compare with the published numbers.

:func:`reproduce` (what ``mhrtrajopt reproduce`` calls) runs, in order, the
sections of :mod:`mhrtrajopt.analysis.reproduce_sections`:

- ``design``: leg buckling, touchdown loads and energy storage of R1 and R2
- ``simulations``: the passive drop series and a C1 hop (model-contract values)
- ``calibration``: the fit to the experiment table (regenerates ``OUT/calibration``)
- ``fig2a``: C1 equilibria over ``alpha_r*`` (ideal motors)
- ``fig2b``: the critical thrust over robot size (ideal motors)
- ``fig3``: prescribed-TWR steady states (R1, ideal motors)
- ``fig7``: height-ratio map and TWR_cyc curves of the calibrated R1
- ``fig5``: the impact-mechanics map
- ``frontier``: the optimiser's frontier against the best prescribed strategy
- ``savings``: the optimum against the best prescribed strategy on the calibrated robots
- ``climb``: the optimal 1 m -> 4 m climb against the best constant C1, C2 and C3 climbs
- ``ocp``: the optimiser on the shipped problem files
- ``control``: the tuned cascade controller, verified in the simulator
- ``validation``: leave-one-out cross-validation of the calibration, one-at-a-time sensitivity of every
  close/differing row, defaults against the paper

and writes ``OUT/REPORT.md`` (the published numbers against the toolbox's,
with the difference and one line on why they differ; links to the figures;
inputs; wall time per section), ``OUT/paper_comparison.csv`` (the table),
``OUT/reproduce.json`` (every value with its inputs) and
``OUT/timings.json``. Section outputs go to ``OUT/reproduce/<section>/``
(the calibration to ``OUT/calibration/``, as ``mhrtrajopt calibrate`` writes it).

A folder never shows a success the latest run did not produce: a run first
removes the previous run's top-level files (``REPORT.md`` and the others
above; :class:`mhrtrajopt.io.OutputFolder`) and writes ``REPORT.md`` last; each
section writes into a staging folder (``OUT/.reproduce-partial/<section>``)
that replaces the section's folder whole when the section returns (ok or
failed, with what it wrote), and a section that raises or is interrupted
leaves no folder at all. Folders of sections not run this time are left alone.

Deterministic: the same inputs give the same numbers; the only run-dependent
content is the wall time (``timings.json``, the "Run time" section of the
report, and the runtime fields that the analyses' own JSON files carry).

A section that fails is reported with its error and the others still run.
``quick=True`` runs every section on tiny grids (for the tests, about a minute).
"""

from __future__ import annotations

import platform
import shutil
import string
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Mapping, Sequence

from mhrtrajopt.display import compact_repr
from mhrtrajopt.analysis.paper_values import PAPER_VALUES, PaperValue, Status, compare_value, experiment_values

__all__ = ["ReproduceSettings", "SectionResult", "TableRow", "ReproduceResult", "reproduce", "SECTIONS",
           "full_settings", "quick_settings", "RunState", "build_table", "FITTED", "HELD_OUT"]

#: Section names in run order.
SECTIONS: tuple[str, ...] = ("design", "simulations", "calibration", "fig2a", "fig2b", "fig3", "fig7", "fig5",
                             "frontier", "savings", "climb", "ocp", "control", "validation")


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
        Evaluator groups of the table (:data:`mhrtrajopt.analysis.row_evaluators.GROUPS`; None: all).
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


@dataclass(frozen=True)
class SectionResult:
    """One section of the run.

    Attributes
    ----------
    name, title : str
    status : {"ok", "failed", "skipped"}
    wall_time : float
        [s].
    files : tuple of str
        Files written, relative to the output folder.
    lines : tuple of str
        Markdown lines describing the results.
    figures : tuple of str
        PNG files to link, relative to the output folder.
    error : str or None
    """

    name: str
    title: str
    status: str
    wall_time: float
    files: tuple[str, ...] = ()
    lines: tuple[str, ...] = ()
    figures: tuple[str, ...] = ()
    error: str | None = None


@dataclass
class RunState:
    """Mutable state of one :func:`reproduce` call, handed to the sections (never module-level).

    Attributes
    ----------
    out : Path
        Output folder.
    settings : ReproduceSettings
    values : dict
        Toolbox values by paper-value key (SI, or a word for claims).
    models : dict
        Which model/robot produced each value.
    extras : dict
        Computed numbers the why-lines quote (display units).
    robots : dict
        Robots used, by label (for the inputs section).
    calibrated : dict
        Calibrated robots by preset name.
    problems_dir : Path or None
        Folder of the shipped problem files.
    stage : Path or None
        Staging folder of the running section (mirrors ``out``; see :meth:`section_dir`).
    notes : dict
        Notes by paper-value key, printed in the row's why-column whatever its status (e.g. a
        default parameter that conflicts with the paper's own numbers).
    samples : dict
        ``"fitted"`` for the keys whose value is a residual of the calibration (in-sample), else the
        row is held out (see :func:`build_table`).
    held_out : dict
        Leave-one-out predictions by paper-value key (SI) for the fitted rows (validation section).
    sections_done : dict
        The sections run so far, by name (for the validation section).
    calibrations : dict
        The converged :class:`~mhrtrajopt.analysis.calibration.CalibrationResult` by robot name.
    """

    out: Path
    settings: ReproduceSettings
    values: dict[str, Any] = field(default_factory=dict)
    models: dict[str, str] = field(default_factory=dict)
    extras: dict[str, float] = field(default_factory=dict)
    robots: dict[str, Any] = field(default_factory=dict)
    calibrated: dict[str, Any] = field(default_factory=dict)
    problems_dir: Path | None = None
    stage: Path | None = None
    notes: dict[str, list[str]] = field(default_factory=dict)
    samples: dict[str, str] = field(default_factory=dict)
    held_out: dict[str, Any] = field(default_factory=dict)
    sections_done: dict[str, Any] = field(default_factory=dict)
    calibrations: dict[str, Any] = field(default_factory=dict)

    def output_dir(self, rel: str) -> Path:
        """The folder where ``OUT/<rel>`` is written (created): in the running section's staging folder.

        Parameters
        ----------
        rel : str
            The folder relative to the output folder, forward slashes.

        Returns
        -------
        Path
        """
        path = (self.stage if self.stage is not None else self.out) / rel
        path.mkdir(parents=True, exist_ok=True)
        return path

    def section_dir(self, name: str) -> Path:
        """The folder where ``OUT/reproduce/<name>`` is written (created; see :meth:`output_dir`).

        Parameters
        ----------
        name : str
            The section's name.

        Returns
        -------
        Path
        """
        return self.output_dir(f"reproduce/{name}")

    def rel(self, path: Path) -> str:
        """``path`` relative to the output folder (or the staging folder it is written in), forward slashes.

        Parameters
        ----------
        path : Path
            A path inside the output folder or the staging folder.

        Returns
        -------
        str

        Raises
        ------
        ValueError
            ``path`` is inside neither.
        """
        path = Path(path).resolve()
        for base in (self.stage, self.out):
            if base is not None and path.is_relative_to(base.resolve()):
                return path.relative_to(base.resolve()).as_posix()
        raise ValueError(f"{str(path)!r} is not inside the output folder {str(self.out)!r}")

    def put(self, key: str, value: Any, model: str) -> None:
        """Record the toolbox's value for a paper key.

        Parameters
        ----------
        key : str
            The paper-value key.
        value : Any
            The toolbox's value [SI], or a word for a claim.
        model : str
            Which model/robot produced it.
        """
        self.values[key] = value
        self.models[key] = model


#: Sample labels of the table: a row is ``fitted`` when its value is a residual of the calibration.
FITTED = "fitted"
HELD_OUT = "held out"


@dataclass(frozen=True)
class TableRow:
    """One published number against the toolbox's.

    ``sample`` is :data:`FITTED` (the value is a residual of the calibration: in-sample) or
    :data:`HELD_OUT`; for fitted rows ``held_out`` is the leave-one-out prediction (SI, the row left out
    of the fit), with its status and difference.
    """

    paper: PaperValue
    toolbox: Any
    status: Status
    difference: float | None
    model: str
    why: str
    sample: str = HELD_OUT
    held_out: Any = None
    held_out_status: Status | None = None
    held_out_difference: float | None = None

    def held_out_display(self) -> float | str | None:
        """The leave-one-out prediction in the display unit."""
        from mhrtrajopt.analysis.paper_values import DISPLAY_SCALE

        if self.held_out is None or isinstance(self.held_out, str):
            return self.held_out
        return float(self.held_out) * DISPLAY_SCALE[self.paper.unit]

    def toolbox_display(self) -> float | str | None:
        """The toolbox's value in the display unit."""
        from mhrtrajopt.analysis.paper_values import DISPLAY_SCALE

        if self.toolbox is None or isinstance(self.toolbox, str):
            return self.toolbox
        return float(self.toolbox) * DISPLAY_SCALE[self.paper.unit]


@dataclass(frozen=True)
class ReproduceResult:
    """A reproduce run: the table, the sections, the inputs and the files written."""

    out: Path
    settings: ReproduceSettings
    rows: tuple[TableRow, ...]
    sections: tuple[SectionResult, ...]
    inputs: Mapping[str, Any]
    extras: Mapping[str, float]
    total_time: float
    paths: Mapping[str, Path] = field(default_factory=dict)

    __repr__ = compact_repr

    @property
    def ok(self) -> bool:
        """No section failed."""
        return all(s.status != "failed" for s in self.sections)

    def counts(self) -> dict[str, int]:
        """Rows per status."""
        out = {s.value: 0 for s in Status}
        for r in self.rows:
            out[r.status.value] += 1
        return out


class _WhyFormatter(string.Formatter):
    """Fills ``{name:spec}`` from the run's extras; a value this run did not compute shows as ``?``."""

    def get_value(self, key, args, kwargs):
        return kwargs.get(key, "?")

    def format_field(self, value, format_spec):
        return "?" if value == "?" else super().format_field(value, format_spec)


def _why(pv: PaperValue, extras: Mapping[str, float]) -> str:
    return _WhyFormatter().vformat(pv.why, (), dict(extras))


def build_table(state: RunState) -> tuple[TableRow, ...]:
    """Compare every published value with the toolbox's value recorded in ``state``.

    Parameters
    ----------
    state : RunState
        The run's state (its recorded values, models, notes, samples and held-out values).

    Returns
    -------
    tuple of TableRow
        One row per published value, in the order of the paper values then the experiment values
        (``NOT_RUN`` where no value was recorded).
    """
    rows = []
    for pv in PAPER_VALUES + experiment_values():
        if pv.key in state.values:
            value = state.values[pv.key]
            status, diff = compare_value(pv, value)
            model = state.models.get(pv.key, "")
        else:
            value, status, diff, model = None, Status.NOT_RUN, None, ""
        why = ""
        if status in (Status.CLOSE, Status.DIFFERS, Status.NOT_AVAILABLE):
            why = _why(pv, state.extras)
        elif status is Status.NOT_RUN:
            why = "not computed in this run (quick run or failed section)"
        notes = state.notes.get(pv.key, [])
        if notes:
            why = "; ".join([why] + list(notes)) if why else "; ".join(notes)
        sample = state.samples.get(pv.key, HELD_OUT)
        ho, ho_status, ho_diff = state.held_out.get(pv.key), None, None
        if ho is not None:
            ho_status, ho_diff = compare_value(pv, ho)
        rows.append(TableRow(paper=pv, toolbox=value, status=status, difference=diff, model=model, why=why,
                             sample=sample, held_out=ho, held_out_status=ho_status, held_out_difference=ho_diff))
    return tuple(rows)


#: Hidden folder in OUT where the running section writes before its folder is replaced.
STAGING = ".reproduce-partial"
#: Top-level files of a run (removed when a new run starts; REPORT.md is written last).
OUTPUT_FILES = ("REPORT.md", "paper_comparison.csv", "reproduce.json", "timings.json")


def _section_folders(name: str) -> tuple[str, ...]:
    """The folders (relative to OUT) a section owns."""
    return ("calibration",) if name == "calibration" else (f"reproduce/{name}",)


def _publish(state: RunState, name: str) -> None:
    """Replace the section's folders by what it wrote in its staging folder (a folder it did not write goes)."""
    from mhrtrajopt.io import remove_path, replace_folder

    stage = state.stage
    written: list[str] = []
    if stage is not None and stage.is_dir():
        for entry in sorted(stage.iterdir()):
            subs = sorted(entry.iterdir()) if entry.name == "reproduce" and entry.is_dir() else [entry]
            for sub in subs:
                rel = sub.relative_to(stage).as_posix()
                replace_folder(sub, state.out / rel)
                written.append(rel)
    for rel in _section_folders(name):
        if rel not in written:
            remove_path(state.out / rel)


def _discard(state: RunState, name: str) -> None:
    """Remove a section's staging folder and its folders (the section did not finish)."""
    from mhrtrajopt.io import remove_path

    if state.stage is not None:
        remove_path(state.stage)
    for rel in _section_folders(name):
        remove_path(state.out / rel)


def _find_problems() -> Path | None:
    import mhrtrajopt

    for candidate in (Path(mhrtrajopt.__file__).resolve().parents[1] / "problems", Path.cwd() / "problems"):
        if candidate.is_dir():
            return candidate
    return None


def _versions() -> dict[str, str]:
    import casadi
    import control
    import matplotlib
    import numpy
    import scipy

    from mhrtrajopt import __version__

    return {"mhrtrajopt": __version__, "python": platform.python_version(), "numpy": numpy.__version__,
            "scipy": scipy.__version__, "casadi": casadi.__version__, "control": control.__version__,
            "matplotlib": matplotlib.__version__}


def reproduce(out: str | Path = "results", *, quick: bool = False, workers: int = 2,
              sections: Sequence[str] | None = None, settings: ReproduceSettings | None = None,
              problems_dir: str | Path | None = None,
              progress: Callable[[str], None] | None = None) -> ReproduceResult:
    """Run the analyses and write the report (see the module docstring).

    Parameters
    ----------
    out : path
        Output folder (``results`` in the repository).
    quick : bool
        Reduced grids (:func:`quick_settings`) instead of :func:`full_settings`.
    workers : int
        Processes for the parallel parts (2 on the reference machine).
    sections : sequence of str, optional
        Run only these sections (names from :data:`SECTIONS`); the others are reported as not run.
    settings : ReproduceSettings, optional
        Explicit grids (overrides ``quick`` and ``workers``).
    problems_dir : path, optional
        Folder of the problem files (default: ``problems/`` next to the package, else in the working folder).
    progress : callable, optional
        Called with a line at the start and end of every section (e.g. ``print``).

    Returns
    -------
    ReproduceResult
    """
    from mhrtrajopt.analysis import reproduce_sections as rs
    from mhrtrajopt.analysis import reproduce_validation as rv
    from mhrtrajopt.analysis.reproduce_report import write_outputs
    from mhrtrajopt.io import OutputFolder

    if settings is None:
        settings = quick_settings(workers) if quick else full_settings(workers)
    chosen = tuple(SECTIONS if sections is None else sections)
    unknown = [s for s in chosen if s not in SECTIONS]
    if unknown:
        raise ValueError(f"unknown section(s) {unknown}; valid: {', '.join(SECTIONS)}")
    out = Path(out)
    folder = OutputFolder(out, "--out", outputs=OUTPUT_FILES)  # checks the folder before any work
    folder.claim()  # the previous run's REPORT.md and other top-level files go now, not at the end
    staging = out / STAGING
    shutil.rmtree(staging, ignore_errors=True)  # left by a killed run
    state = RunState(out=out, settings=settings,
                     problems_dir=Path(problems_dir) if problems_dir is not None else _find_problems())
    say = progress or (lambda line: None)
    t_start = time.perf_counter()
    results = []
    for name in SECTIONS:
        if name not in chosen:
            continue
        func = getattr(rs, f"section_{name}", None) or getattr(rv, f"section_{name}")
        say(f"[{name}] {rs.TITLES[name]} ...")
        t0 = time.perf_counter()
        state.stage = staging / name
        try:
            res = func(state)
        except Exception as err:  # a failed section is reported, the others still run
            _discard(state, name)
            res = SectionResult(name=name, title=rs.TITLES[name], status="failed", wall_time=0.0,
                                error=f"{type(err).__name__}: {err}")
        except BaseException:  # interrupted: no folder of this section is left, finished sections stay
            _discard(state, name)
            shutil.rmtree(staging, ignore_errors=True)
            raise
        else:
            _publish(state, name)
        finally:
            state.stage = None
        res = SectionResult(**{**res.__dict__, "wall_time": time.perf_counter() - t0})
        state.sections_done[name] = res
        results.append(res)
        say(f"[{name}] {res.status} in {res.wall_time:.1f} s" + (f": {res.error}" if res.error else ""))
    total = time.perf_counter() - t_start
    rows = build_table(state)
    inputs = {"versions": _versions(), "settings": settings.grids(), "sections": list(chosen),
              "robots": {k: v for k, v in state.robots.items()},
              "problems_dir": None if state.problems_dir is None else "problems"}
    result = ReproduceResult(out=out, settings=settings, rows=rows, sections=tuple(results), inputs=inputs,
                             extras=dict(state.extras), total_time=total)
    shutil.rmtree(staging, ignore_errors=True)
    paths = write_outputs(result)  # REPORT.md last
    folder.record(*paths.values())
    return ReproduceResult(**{**result.__dict__, "paths": paths})

