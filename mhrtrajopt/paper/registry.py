"""The sections of a paper reproduction, in run order: one registry for names, titles, code and folders.

:data:`REGISTRY` is the only list of sections. :func:`mhrtrajopt.paper.run.reproduce`
runs them in this order, the command line offers their names, the report
titles them, and each section owns the folders listed here. A section's code
is named by module and function and imported when it runs, so listing the
sections (``mhrtrajopt reproduce --help``) imports none of them.
"""

from __future__ import annotations

import importlib
import types
from dataclasses import dataclass
from typing import TYPE_CHECKING, Callable, Mapping

if TYPE_CHECKING:  # pragma: no cover
    from mhrtrajopt.paper.state import RunState, SectionResult

__all__ = ["Section", "REGISTRY", "SECTIONS", "TITLES", "section"]

_MAIN = "mhrtrajopt.paper.sections"
_CLAIMS = "mhrtrajopt.paper.sections_validation"


@dataclass(frozen=True)
class Section:
    """One section of the reproduction.

    Attributes
    ----------
    name : str
        Its name (``--section NAME``; its folder ``OUT/reproduce/<name>``).
    title : str
        Its heading in the report.
    module, function : str
        Where its code is: ``function(state) -> SectionResult`` in ``module``.
    folders : tuple of str
        The folders it owns, relative to the output folder (replaced whole when it returns).
    start : str or None
        ``start(state, stage)`` in ``module``: called when the run begins, to hand independent work to the
        run's background pool (its results are collected when the section runs); None: nothing to start.
    """

    name: str
    title: str
    module: str
    function: str
    folders: tuple[str, ...]
    start: str | None = None

    def begin(self, state: "RunState", stage) -> None:
        """Start the section's background work, if it has any (see ``start``).

        Parameters
        ----------
        state : RunState
            The run's state (its ``background`` pool).
        stage : Path
            The section's staging folder (what :meth:`run` writes into).
        """
        if self.start is not None:
            getattr(importlib.import_module(self.module), self.start)(state, stage)

    def run(self, state: "RunState") -> "SectionResult":
        """Run the section.

        Parameters
        ----------
        state : RunState
            The run's state (output folder, settings, the values recorded so far).

        Returns
        -------
        SectionResult
            What the section found and wrote.
        """
        func: Callable[["RunState"], "SectionResult"] = getattr(importlib.import_module(self.module), self.function)
        return func(state)


def _section(name: str, title: str, module: str = _MAIN, folders: tuple[str, ...] | None = None,
             start: str | None = None) -> Section:
    return Section(name, title, module, f"section_{name}", folders or (f"reproduce/{name}",), start)


#: Every section in run order.
REGISTRY: tuple[Section, ...] = (
    _section("design", "Design: leg buckling, touchdown loads, energy storage"),
    _section("simulations", "Simulations: passive drop series and a C1 hop"),
    _section("calibration", "Strategies and calibration against the experiment table", folders=("calibration",)),
    _section("fig2a", "Fig. 2a: C1 equilibria over alpha_r*"),
    _section("fig2b", "Fig. 2b: critical thrust over robot size"),
    _section("fig3", "Fig. 3: prescribed rebound TWR"),
    _section("fig7", "Fig. 7: height-ratio map and TWR_cyc of the calibrated R1"),
    _section("fig5", "Fig. 5: impact mechanics"),
    _section("frontier", "Optimal frontier against the best prescribed strategy"),
    _section("savings", "Optimal against the best prescribed strategy on the calibrated robots", _CLAIMS),
    _section("climb", "Optimal 1 m -> 4 m climb against the best constant C1, C2 and C3 climbs", _CLAIMS),
    _section("ocp", "The optimiser on the shipped problems", start="start_ocp"),
    _section("control", "Tuned cascade controller"),
    _section("validation", "Validation: cross-validation, sensitivity, defaults against the paper", _CLAIMS),
)

#: Section names in run order.
SECTIONS: tuple[str, ...] = tuple(s.name for s in REGISTRY)
#: Section titles by name (read-only).
TITLES: Mapping[str, str] = types.MappingProxyType({s.name: s.title for s in REGISTRY})


def section(name: str) -> Section:
    """The section called ``name``; an error lists the valid names.

    Parameters
    ----------
    name : str
        A section name.

    Returns
    -------
    Section
        Its registry entry.

    Raises
    ------
    ValueError
        An unknown name.
    """
    for s in REGISTRY:
        if s.name == name:
            return s
    raise ValueError(f"unknown section {name!r}; valid: {', '.join(SECTIONS)}")
