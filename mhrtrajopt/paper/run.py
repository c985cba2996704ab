"""Reproduce the paper: run every analysis of the toolbox and compare with the published numbers.

:func:`reproduce` (what ``mhrtrajopt reproduce`` calls) runs, in order, the
sections of :data:`mhrtrajopt.paper.registry.REGISTRY` (design analysis,
simulations, calibration, the paper's figures, the optimiser's frontier,
savings and climb, the shipped problems, the controller, validation)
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

import contextlib
import platform
import shutil
import time
from pathlib import Path
from typing import Callable, Sequence

from mhrtrajopt.io import OutputFolder, remove_path, replace_folder
from mhrtrajopt.paper.registry import REGISTRY, SECTIONS, Section
from mhrtrajopt.paper.report import write_outputs
from mhrtrajopt.paper.settings import ReproduceSettings, full_settings, quick_settings
from mhrtrajopt.paper.state import ReproduceResult, RunState, SectionResult, build_table

__all__ = ["reproduce", "STAGING", "OUTPUT_FILES"]

#: Hidden folder in OUT where the running section writes before its folder is replaced.
STAGING = ".reproduce-partial"
#: Top-level files of a run (removed when a new run starts; REPORT.md is written last).
OUTPUT_FILES = ("REPORT.md", "paper_comparison.csv", "reproduce.json", "timings.json")


def _publish(state: RunState, sec: Section) -> None:
    """Replace the section's folders by what it wrote in its staging folder (a folder it did not write goes)."""
    stage = state.stage
    written: list[str] = []
    if stage is not None and stage.is_dir():
        for entry in sorted(stage.iterdir()):
            subs = sorted(entry.iterdir()) if entry.name == "reproduce" and entry.is_dir() else [entry]
            for sub in subs:
                rel = sub.relative_to(stage).as_posix()
                replace_folder(sub, state.out / rel)
                written.append(rel)
    for rel in sec.folders:
        if rel not in written:
            remove_path(state.out / rel)


def _discard(state: RunState, sec: Section) -> None:
    """Remove a section's staging folder and its folders (the section did not finish)."""
    if state.stage is not None:
        remove_path(state.stage)
    for rel in sec.folders:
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
    if settings is None:
        settings = quick_settings(workers) if quick else full_settings(workers)
    chosen = tuple(SECTIONS if sections is None else sections)
    unknown = [s for s in chosen if s not in SECTIONS]
    if unknown:  # before any work
        raise ValueError(f"unknown section(s) {unknown}; valid: {', '.join(SECTIONS)}")
    out = Path(out)
    folder = OutputFolder(out, "--out", outputs=OUTPUT_FILES)  # checks the folder before any work
    folder.claim()  # the previous run's REPORT.md and other top-level files go now, not at the end
    staging = out / STAGING
    shutil.rmtree(staging, ignore_errors=True)  # left by a killed run
    state = RunState(out=out, settings=settings,
                     problems_dir=Path(problems_dir) if problems_dir is not None else _find_problems())
    state.chosen = frozenset(chosen)
    say = progress or (lambda line: None)
    t_start = time.perf_counter()
    try:
        with contextlib.ExitStack() as stack:
            if settings.workers > 1:  # one pool for every section: the workers start once
                from mhrtrajopt.sweep.engine import local_pool

                state.pool = stack.enter_context(local_pool(settings.workers))
                # one more process for work that later sections need and that can run while the others do:
                # the shipped problems and the leave-one-out refits (started when the calibration is done)
                if "ocp" in chosen or {"calibration", "validation"} <= state.chosen:
                    state.background = stack.enter_context(local_pool(1))
                    for sec in REGISTRY:
                        if sec.name in chosen:
                            sec.begin(state, staging / sec.name)
            results = _run_sections(state, chosen, staging, say)
            state.pool = state.background = None
            state.pending.clear()
    except BaseException:  # interrupted: the pools are stopped (above), then no staging folder is left
        shutil.rmtree(staging, ignore_errors=True)
        raise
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


def _run_sections(state: RunState, chosen: tuple[str, ...], staging: Path, say: Callable[[str], None]) -> list:
    """Run the chosen sections in the registry's order; a failed section is reported, the others still run."""
    results = []
    for sec in REGISTRY:
        name = sec.name
        if name not in chosen:
            continue
        say(f"[{name}] {sec.title} ...")
        t0 = time.perf_counter()
        state.stage = staging / name
        try:
            res = sec.run(state)
        except Exception as err:  # a failed section is reported, the others still run
            _discard(state, sec)
            res = SectionResult(name=name, title=sec.title, status="failed", wall_time=0.0,
                                error=f"{type(err).__name__}: {err}")
        except BaseException:  # interrupted: no folder of this section is left, finished sections stay
            _discard(state, sec)
            raise
        else:
            _publish(state, sec)
        finally:
            state.stage = None
            state.drop_broken_pools()  # a worker died (a sweep records it as failed cases): make new ones
        res = SectionResult(**{**res.__dict__, "wall_time": time.perf_counter() - t0})
        state.sections_done[name] = res
        results.append(res)
        say(f"[{name}] {res.status} in {res.wall_time:.1f} s" + (f": {res.error}" if res.error else ""))
    return results
