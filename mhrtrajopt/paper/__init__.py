"""The paper's reproduction: its published values, the sections that recompute them, the report.

- :mod:`~mhrtrajopt.paper.values`: the published numbers and how a computed one compares;
- :mod:`~mhrtrajopt.paper.registry`: the sections in run order (one registry);
- :mod:`~mhrtrajopt.paper.settings`: the full and quick grids;
- :mod:`~mhrtrajopt.paper.sections`, :mod:`~mhrtrajopt.paper.sections_validation`: one function per section;
- :mod:`~mhrtrajopt.paper.evaluators`, :mod:`~mhrtrajopt.paper.validation`: the values of a row for any
  robot, cross-validation and sensitivity;
- :mod:`~mhrtrajopt.paper.state`, :mod:`~mhrtrajopt.paper.report`, :mod:`~mhrtrajopt.paper.run`: the run's
  state, its report and :func:`reproduce` (``mhrtrajopt reproduce``).
"""

from __future__ import annotations

from mhrtrajopt._lazy import lazy_exports

_NAMES = {"reproduce": "mhrtrajopt.paper.run", "ReproduceSettings": "mhrtrajopt.paper.settings",
          "full_settings": "mhrtrajopt.paper.settings", "quick_settings": "mhrtrajopt.paper.settings",
          "ReproduceResult": "mhrtrajopt.paper.state", "REGISTRY": "mhrtrajopt.paper.registry",
          "SECTIONS": "mhrtrajopt.paper.registry"}
__all__ = list(_NAMES)
__getattr__, __dir__ = lazy_exports(__name__, _NAMES)
