"""The map kinds of ``mhrtrajopt map``: names, help texts and builders (a light module).

The command line builds its parser from :data:`MAP_KINDS` without importing
the sweep machinery: each builder imports its module (:mod:`mhrtrajopt.studies.maps`,
:mod:`mhrtrajopt.studies.frontier`) when it runs. :mod:`mhrtrajopt.studies.maps`
re-exports everything here.
"""

from __future__ import annotations

import enum
import importlib
import types
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Callable, Mapping, Sequence

from mhrtrajopt.options import parse_choice

if TYPE_CHECKING:
    from mhrtrajopt.studies.map_result import MapResult

__all__ = ["MapKind", "MapSpec", "MAP_KINDS"]


class MapKind(str, enum.Enum):
    """The design maps ``mhrtrajopt map`` can make."""

    EQUILIBRIUM = "equilibrium"
    CRITICAL = "critical"
    FRONTIER = "frontier"

    @classmethod
    def parse(cls, value: "str | MapKind") -> "MapKind":
        """The kind named ``value``; an error lists the valid names.

        Parameters
        ----------
        value : str or MapKind
            A kind's name (``"equilibrium"``, ``"critical"``, ``"frontier"``) or a kind.

        Returns
        -------
        MapKind
            The kind.
        """
        return parse_choice(cls, value, "unknown map kind", "valid kinds")


@dataclass(frozen=True)
class MapSpec:
    """One map kind for ``mhrtrajopt map``.

    Attributes
    ----------
    help : str
        One line for ``--help``.
    grid_help : str
        What ``--grid`` means for this kind.
    default_robots : tuple of str
        Robots when ``--robot`` is not given.
    build : callable
        ``build(robots, grid, ideal_motors=..., **sweep_kwargs) -> MapResult``
        with ``robots`` a list of robot specs and ``grid`` the ``--grid`` text
        or None. It checks the grid before any case runs.
    infeasible : str
        What a case with status ``infeasible`` means for this kind (a
        physical result, not a failure); empty when the kind has no such
        status (every case without a result is ``failed``).
    seconds_per_case : float
        Rough time of one case on one core [s], for the estimate before a long map.
    """

    help: str
    grid_help: str
    default_robots: tuple[str, ...]
    build: Callable[..., "MapResult"]
    infeasible: str = ""
    seconds_per_case: float = 1.0


def _lazy_builder(module: str, name: str) -> Callable[..., "MapResult"]:
    """The builder ``<module>.<name>``, imported when it is called (the command line lists kinds without it)."""
    def build(robots: Sequence[str], grid: str | None, **kwargs: Any) -> "MapResult":
        return getattr(importlib.import_module(module), name)(robots, grid, **kwargs)
    build.__name__ = build.__qualname__ = name
    return build


_MAPS = "mhrtrajopt.studies.maps"


#: The map kinds by name (read-only).
MAP_KINDS: Mapping[str, MapSpec] = types.MappingProxyType({
    MapKind.EQUILIBRIUM.value: MapSpec(
        help="C1 equilibrium height and TWR_cyc against alpha_r* (paper Fig. 2a)",
        grid_help="N alpha_r* points from 50 to 99 %, or LO:HI:N in percent (default 50 points)",
        default_robots=("R1", "R2"), build=_lazy_builder(_MAPS, "_build_equilibrium"),
        infeasible="no C1 equilibrium has that alpha_r* (beyond the motors' alpha_max, below the least "
                   "sustainable thrust, above the heights where hops stay valid, or where the stable branch jumps)",
        seconds_per_case=6.0),
    MapKind.CRITICAL.value: MapSpec(
        help="critical alpha_r* and thrust to hold 0.25 m over total mass and body fraction (paper Fig. 2b)",
        grid_help="NxM: N total masses (log, 0.05-5 kg) x M body fractions (40-95 %) (default 20x20)",
        default_robots=("R1",), build=_lazy_builder(_MAPS, "_build_critical"),
        infeasible="even alpha_max over the whole rebound loses height: no C1 steady state holds the height "
                   "for that robot size",
        seconds_per_case=0.6),
    MapKind.FRONTIER.value: MapSpec(
        help="optimal TWR_cyc over height for several thrust limits beside the best prescribed strategy",
        grid_help="HEIGHTS/ALPHAS in m and %, e.g. 0.5,1,2,4,8/100,150,400 (default 0.5-8 m x 100-400 %)",
        default_robots=("R1",), build=_lazy_builder("mhrtrajopt.studies.frontier", "_build_frontier"), infeasible="", seconds_per_case=8.0),
})
