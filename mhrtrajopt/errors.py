"""The toolbox's exception family: callers catch a type, never match message text.

Every error the toolbox raises on purpose derives from :class:`MhrError`.
Two branches decide what a command-line run reports:

* :class:`InvalidInput` (and its subclasses): bad usage or input, found
  before any work starts; the ``mhrtrajopt`` command exits with status 2.
* every other :class:`MhrError` (:class:`OCPFailure`,
  :class:`VerificationFailed`, :class:`Unreachable`, :class:`CheckFailed`):
  the work ran and did not produce a result that passes its checks; exit
  status 1.

:class:`InvalidInput` is also a :class:`ValueError` so that code written
against plain ``ValueError`` keeps working.
"""

from __future__ import annotations

from typing import Any

__all__ = [
    "MhrError",
    "InvalidInput",
    "OutputPathError",
    "SpecificationError",
    "Unreachable",
    "OCPFailure",
    "VerificationFailed",
    "CheckFailed",
]


class MhrError(Exception):
    """Base class of every error the toolbox raises on purpose."""


class InvalidInput(MhrError, ValueError):
    """Bad usage or input (a field, its bad value and what is allowed), found before any work."""


class OutputPathError(InvalidInput):
    """An output path that cannot be written (a file where a folder is needed, read-only, ...)."""


class SpecificationError(InvalidInput):
    """A control specification that is malformed or cannot be met, with the reasons."""


class Unreachable(MhrError):
    """No periodic hop exists at the asked height for the asked strategy (a physical limit, not bad input).

    Parameters
    ----------
    message : str
        What could not be reached and why.
    details : mapping, optional
        Numbers behind the verdict (bracket searched, largest reachable height, ...).
    """

    def __init__(self, message: str, details: dict[str, Any] | None = None) -> None:
        super().__init__(message)
        self.details = dict(details or {})


class OCPFailure(MhrError, RuntimeError):
    """An optimal-control solve that did not converge; ``result`` holds the failed iterate (or None)."""

    def __init__(self, message: str, result: Any = None) -> None:
        super().__init__(message)
        self.result = result


class VerificationFailed(MhrError):
    """A converged optimum whose re-simulation fails one of its checks; ``result`` holds it."""

    def __init__(self, message: str, result: Any = None) -> None:
        super().__init__(message)
        self.result = result


class CheckFailed(MhrError):
    """A computed result that fails a pass criterion it reports (a design or control check)."""
