"""Closed option sets: one parser for the toolbox's enums, with errors that list the valid values."""

from __future__ import annotations

import enum
from typing import Any, Callable, TypeVar

from mhrtrajopt.errors import InvalidInput

__all__ = ["parse_choice"]

E = TypeVar("E", bound=enum.Enum)


def parse_choice(cls: type[E], value: Any, unknown: str, valid: str = "valid",
                 normalise: Callable[[Any], Any] = lambda v: v) -> E:
    """The member of ``cls`` named ``value`` (after ``normalise``), or an error listing the valid values.

    The message reads ``"{unknown} {value!r}; {valid}: a, b, c"``.

    Parameters
    ----------
    cls : type of enum.Enum
        The option set.
    value : Any
        A member of ``cls`` (returned as is) or its value.
    unknown : str
        The start of the message, naming the field (e.g. ``"unknown transcription"``).
    valid : str, optional
        The word introducing the list of valid values.
    normalise : callable, optional
        Applied to ``value`` before the look-up (e.g. ``str.lower``).

    Returns
    -------
    enum.Enum
        The member of ``cls``.

    Raises
    ------
    InvalidInput
        ``value`` names no member (also a :class:`ValueError`).
    """
    if isinstance(value, cls):
        return value
    try:
        return cls(normalise(value))
    except ValueError:
        raise InvalidInput(f"{unknown} {value!r}; {valid}: {', '.join(str(m.value) for m in cls)}") from None
