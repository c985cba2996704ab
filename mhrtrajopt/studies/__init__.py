"""Studies on top of the simulator and the optimiser: design maps, the frontier, scaling, comparisons, calibration.

- :mod:`~mhrtrajopt.studies.maps`: the equilibrium and critical-TWR maps (``mhrtrajopt map``), with
  :mod:`~mhrtrajopt.studies.map_kinds` (the registry of kinds), :mod:`~mhrtrajopt.studies.map_result`
  and :mod:`~mhrtrajopt.studies.map_cases` (one case of each map);
- :mod:`~mhrtrajopt.studies.frontier`: the optimal ``TWR_cyc`` frontier and the optimal climb;
- :mod:`~mhrtrajopt.studies.scaling`: robots scaled over mass and body fraction;
- :mod:`~mhrtrajopt.studies.compare`: prescribed-TWR strategies side by side (``mhrtrajopt compare``);
- :mod:`~mhrtrajopt.studies.calibration`: the fit to the experiment table (``mhrtrajopt calibrate``);
- :mod:`~mhrtrajopt.studies.prescribed_climb`: the best constant C1, C2, C3 climbs.

The main names are re-exported here and load on first use.
"""

from __future__ import annotations

from mhrtrajopt._lazy import lazy_exports

_S = "mhrtrajopt.studies."
_NAMES = {"run_map": _S + "maps", "equilibrium_map": _S + "maps", "critical_map": _S + "maps",
          "MapResult": _S + "map_result", "MapKind": _S + "map_kinds", "MAP_KINDS": _S + "map_kinds",
          "frontier_map": _S + "frontier", "climb_comparison": _S + "frontier", "scale_robot": _S + "scaling",
          "run_compare": _S + "compare", "CompareResult": _S + "compare", "calibrate": _S + "calibration",
          "CalibrationResult": _S + "calibration", "load_experiments": _S + "calibration",
          "best_prescribed_climb": _S + "prescribed_climb"}
__all__ = list(_NAMES)
__getattr__, __dir__ = lazy_exports(__name__, _NAMES)
