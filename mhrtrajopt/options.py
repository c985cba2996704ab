"""Closed option sets: one parser for the toolbox's enums, with errors that list the valid values."""

from __future__ import annotations

import enum
from typing import Any, Callable, TypeVar

from mhrtrajopt.errors import InvalidInput

__all__ = ["parse_choice"]

E = TypeVar("E", bound=enum.Enum)


def parse_choice(cls: type[E], value: Any, unknown: str, valid: str = "valid",
                 normalise: Callable[[Any], Any] = lambda v: v) -> E:
    """The member of ``cls`` named ``value`` (after ``normalise``), or a ValueError listing the valid values.

    The message reads ``"{unknown} {value!r}; {valid}: a, b, c"``.
    """
    if isinstance(value, cls):
        return value
    try:
        return cls(normalise(value))
    except ValueError:
        raise InvalidInput(f"{unknown} {value!r}; {valid}: {', '.join(str(m.value) for m in cls)}") from None
