"""Small helpers the reproduction's sections share: their result, a number's text, the ideal-motor presets."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Sequence

from mhrtrajopt.model.parameters import PRESETS, Robot
from mhrtrajopt.paper.registry import TITLES
from mhrtrajopt.paper.state import RunState, SectionResult

__all__ = ["section_done", "fmt_g", "ideal_robot", "YES"]

#: A claim's word for a boolean.
YES = {True: "yes", False: "no"}


def section_done(state: RunState, name: str, files: Sequence[Path], lines: Sequence[str],
                 status: str = "ok", error: str | None = None) -> SectionResult:
    """The result of a section that wrote ``files`` and describes itself in ``lines``.

    Parameters
    ----------
    state : RunState
        The run's state (for the paths relative to the output folder).
    name : str
        The section's name (its title comes from the registry).
    files : sequence of Path
        Files written.
    lines : sequence of str
        Markdown lines for the report.
    status : {"ok", "failed", "skipped"}
        The section's status.
    error : str, optional
        Why it failed.

    Returns
    -------
    SectionResult
        The section's result (wall time filled in by the run).
    """
    rel = sorted({state.rel(p) for p in files})
    return SectionResult(name=name, title=TITLES[name], status=status, wall_time=0.0, files=tuple(rel),
                         lines=tuple(lines), figures=tuple(p for p in rel if p.endswith(".png")), error=error)


def ideal_robot(name: str) -> Robot:
    """The preset ``name`` with ideal motors (``tau_motor = 0``, the paper's model).

    Parameters
    ----------
    name : str
        A preset name (``"R1"``, ``"R2"``).

    Returns
    -------
    Robot
        The preset without motor lag.
    """
    return PRESETS[name].replace(tau_motor=0.0)


def fmt_g(v: Any, spec: str = ".4g") -> str:
    """``v`` formatted with ``spec``, or ``"-"`` when it is None or not finite.

    Parameters
    ----------
    v : Any
        A number or None.
    spec : str
        The format specification.

    Returns
    -------
    str
        The text.
    """
    return "-" if v is None or (isinstance(v, float) and not math.isfinite(v)) else format(v, spec)
