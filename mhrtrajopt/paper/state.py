"""What a paper reproduction carries between its sections and hands to the report.

:class:`RunState` is the mutable state of one run (handed to each section, never module-level);
each section returns a :class:`SectionResult`; :func:`build_table` compares the values the sections
recorded with the published ones (:class:`TableRow`); :class:`ReproduceResult` is the whole run.
"""

from __future__ import annotations

import string
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Mapping, Sequence

from mhrtrajopt.display import compact_repr
from mhrtrajopt.paper.settings import ReproduceSettings
from mhrtrajopt.paper.values import PAPER_VALUES, PaperValue, Status, compare_value, experiment_values
from mhrtrajopt.sweep.pools import result_of

__all__ = ["SectionResult", "RunState", "TableRow", "ReproduceResult", "build_table", "FITTED", "HELD_OUT"]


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



def _usable(pool: Any) -> bool:
    """Whether ``pool`` is a pool that still takes work (not None, no dead worker, not shut down)."""
    return pool is not None and not getattr(pool, "_broken", False) and not getattr(pool, "_shutdown_thread", False)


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
        The converged :class:`~mhrtrajopt.studies.calibration.CalibrationResult` by robot name.
    pool : concurrent.futures.Executor or None
        The run's process pool (``settings.workers`` processes, started once and shared by every
        section's parallel work; :func:`mhrtrajopt.sweep.engine.local_pool`), None when serial.
    background : concurrent.futures.Executor or None
        A one-process pool for work a later section needs, started by an earlier one (the
        leave-one-out refits start when the calibration is done), None when serial.
    pending : dict
        That work by name: ``(function, tasks, futures)`` (:meth:`start`, :meth:`collect`).
    chosen : frozenset of str
        The sections this run runs.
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
    pool: Any = None
    background: Any = None
    pending: dict[str, Any] = field(default_factory=dict)
    chosen: frozenset[str] = frozenset()

    def parallel(self) -> dict[str, Any]:
        """Keyword arguments of a sweep for this run: its shared pool, else ``workers``."""
        return {"executor": self.pool} if _usable(self.pool) else {"workers": self.settings.workers}

    def start(self, name: str, func: Callable[[Any], Any], tasks: Sequence[Any]) -> bool:
        """Hand ``func`` over ``tasks`` to the background pool now; :meth:`collect` takes the results later.

        Parameters
        ----------
        name : str
            What to call the work (one piece of work per name).
        func : callable
            A picklable task function.
        tasks : sequence
            Its arguments, one task each.

        Returns
        -------
        bool
            Whether the work was started (False: no usable background pool; :meth:`collect` then runs it).
        """
        if not _usable(self.background):
            return False
        self.pending[name] = (func, list(tasks), [self.background.submit(func, t) for t in tasks])
        return True

    def collect(self, name: str, func: Callable[[Any], Any], tasks: Sequence[Any]) -> list:
        """The results of ``func`` over ``tasks``: from the background work of that name where it was started.

        Tasks the background pool has not started yet move to the run's pool; a task whose worker died is
        run again (in the run's pool, else here); the others run in the run's pool, else here. Each result
        is the task's, whichever process ran it.

        Parameters
        ----------
        name : str
            The name given to :meth:`start`.
        func : callable
            The task function.
        tasks : sequence
            Its arguments (the started work is used only if it had the same ones).

        Returns
        -------
        list
            One result per task, in order.
        """
        from concurrent.futures.process import BrokenProcessPool

        tasks = list(tasks)
        started = self.pending.pop(name, None)
        if started is None or started[0] is not func or started[1] != tasks:
            if started is not None:
                for f in started[2]:
                    f.cancel()
            return list(self.pool.map(func, tasks)) if _usable(self.pool) and len(tasks) > 1 \
                else [func(t) for t in tasks]
        futures = [self.pool.submit(func, t) if _usable(self.pool) and f.cancel() else f
                   for t, f in zip(tasks, started[2])]
        out = []
        for t, f in zip(tasks, futures):
            try:
                out.append(result_of(f))
            except BrokenProcessPool:  # its worker died: run it again
                out.append(result_of(self.pool.submit(func, t)) if _usable(self.pool) else func(t))
        return out

    def drop_broken_pools(self) -> None:
        """Forget a pool whose worker died (the sections after it make their own pools or run here)."""
        if not _usable(self.pool):
            self.pool = None
        if not _usable(self.background):
            self.background = None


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
        from mhrtrajopt.paper.values import DISPLAY_SCALE

        if self.held_out is None or isinstance(self.held_out, str):
            return self.held_out
        return float(self.held_out) * DISPLAY_SCALE[self.paper.unit]

    def toolbox_display(self) -> float | str | None:
        """The toolbox's value in the display unit."""
        from mhrtrajopt.paper.values import DISPLAY_SCALE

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
