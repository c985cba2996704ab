"""Lazy re-exports for package ``__init__`` modules (a name is imported from its module on first use).

A package that re-exports its main names this way can be imported by a light
module (the command line's parser) without importing SciPy, CasADi or
matplotlib through its heavier modules.
"""

from __future__ import annotations

import importlib
from typing import Any, Callable, Mapping

__all__: list[str] = []  # a helper of the package __init__ modules, not public


def lazy_exports(package: str, names: Mapping[str, str]) -> tuple[Callable[[str], Any], Callable[[], list[str]]]:
    """``__getattr__`` and ``__dir__`` for a package that re-exports ``names`` from its submodules.

    Parameters
    ----------
    package : str
        The package's ``__name__`` (for the error message).
    names : mapping of str to str
        Each exported name and the module that defines it.

    Returns
    -------
    (callable, callable)
        The package's ``__getattr__`` (an unknown name raises AttributeError) and ``__dir__``.
    """
    def __getattr__(name: str) -> Any:
        if name in names:
            return getattr(importlib.import_module(names[name]), name)
        raise AttributeError(f"module {package!r} has no attribute {name!r}")

    def __dir__() -> list[str]:
        return sorted(names)

    return __getattr__, __dir__
