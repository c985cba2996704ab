"""Analysis on top of the simulator: steady states, equilibria, calibration, strategy comparisons.

The steady-state API (:mod:`mhrtrajopt.analysis.steady_state`) is re-exported here;
calibration and comparisons live in :mod:`mhrtrajopt.analysis.calibration` and
:mod:`mhrtrajopt.analysis.compare`. The re-exports load on first use, so that
importing a light submodule (the map kinds the command line lists) does not
import SciPy's optimisers.
"""

from __future__ import annotations

import importlib
from typing import Any

__all__ = [
    "FAST_OPTIONS", "Equilibrium", "HopFailedError", "SteadyState", "apex_map", "equilibrium_height",
    "find_steady_state", "reachable_heights",
]


def __getattr__(name: str) -> Any:
    if name in __all__:
        return getattr(importlib.import_module("mhrtrajopt.analysis.steady_state"), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(list(globals()) + __all__)
