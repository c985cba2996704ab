"""Steady hopping under prescribed strategies: apex maps, steady states, equilibria and hop counts.

Everything here runs on the hybrid simulator only (below the optimiser):
:mod:`mhrtrajopt.steady.steady_state` finds the strategy parameter that holds a
height (:func:`find_steady_state`) and the apex map of a strategy,
:mod:`mhrtrajopt.steady.equilibrium` the equilibria of a constant strategy and
the heights it can reach, :mod:`mhrtrajopt.steady.hop_counts` the hops a climb
or a descent takes. The main names are re-exported here and load on first use.
"""

from __future__ import annotations

from mhrtrajopt._lazy import lazy_exports

_SS, _EQ, _APEX = "mhrtrajopt.steady.steady_state", "mhrtrajopt.steady.equilibrium", "mhrtrajopt.steady.apex"
_NAMES = {"SteadyState": _SS, "apex_map": _SS, "find_steady_state": _SS, "Equilibrium": _EQ,
          "equilibrium_height": _EQ, "reachable_heights": _EQ, "reachable_heights_of": _EQ, "HopFailedError": _APEX,
          "NO_SERIES_OPTIONS": _APEX, "HopCount": "mhrtrajopt.steady.hop_counts",
          "hops_to_climb": "mhrtrajopt.steady.hop_counts", "fastest_descent": "mhrtrajopt.steady.hop_counts"}
__all__ = list(_NAMES)
__getattr__, __dir__ = lazy_exports(__name__, _NAMES)
