"""Sweeps: many independent cases over a grid, in processes or on a dask cluster, cached per case.

:mod:`mhrtrajopt.sweep.engine` runs them (:func:`run_sweep`), :mod:`mhrtrajopt.sweep.records`
holds a case's record and the sweep's result, :mod:`mhrtrajopt.sweep.cache` the per-case cache.
The sweep knows nothing of the robot: a case is any picklable object with a ``run()`` method.
"""

from __future__ import annotations

from mhrtrajopt._lazy import lazy_exports

_ENGINE, _RECORDS = "mhrtrajopt.sweep.engine", "mhrtrajopt.sweep.records"
_NAMES = {"run_sweep": _ENGINE, "local_pool": _ENGINE, "case_key": _ENGINE, "raise_if_interrupted": _ENGINE, "SweepResult": _RECORDS,
          "CaseRecord": _RECORDS, "CaseStatus": _RECORDS, "CaseFailed": _RECORDS, "CaseInfeasible": _RECORDS}
__all__ = list(_NAMES)
__getattr__, __dir__ = lazy_exports(__name__, _NAMES)
