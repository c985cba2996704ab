"""Analysis on top of the simulator: steady states, equilibria, calibration, strategy comparisons.

The steady-state API (:mod:`mhrtrajopt.analysis.steady_state`) is re-exported here;
calibration and comparisons live in :mod:`mhrtrajopt.analysis.calibration` and
:mod:`mhrtrajopt.analysis.compare`.
"""

from mhrtrajopt.analysis.steady_state import (
    FAST_OPTIONS,
    Equilibrium,
    HopFailedError,
    SteadyState,
    apex_map,
    equilibrium_height,
    find_steady_state,
    reachable_heights,
)

__all__ = [
    "FAST_OPTIONS", "Equilibrium", "HopFailedError", "SteadyState", "apex_map", "equilibrium_height",
    "find_steady_state", "reachable_heights",
]
