"""Results in a notebook: short summaries, HTML tables, JSON-safe dictionaries and tidy tables.

Every result object of the toolbox summarises itself in a few lines
(``repr``), shows a table in Jupyter (``_repr_html_``), gives a dictionary
that :func:`json.dumps` accepts (``to_dict``, through :func:`mhrtrajopt.io.to_jsonable`) and, where pandas is installed
(``pip install 'mhrtrajopt[notebook]'``), a tidy ``pandas.DataFrame``
(``to_dataframe``). The helpers here are what those methods share.

Units: the tidy tables keep SI column names (``t``, ``y``, ``twr_cyc``) and
carry their units in ``DataFrame.attrs["units"]``; every CSV the toolbox writes
has them in its header as ``name [unit]`` (``[-]`` for a ratio or a count;
:func:`with_units`). Keys that carry their unit as a suffix in the JSON files
(``hop_height_m``, ``alpha_p_pct``, see :data:`UNIT_SUFFIXES`) are written
``hop_height [m]``, ``alpha_p [%]`` in the CSV headers.
"""

from __future__ import annotations

import dataclasses
import enum
import html
import math
from typing import Any, Iterable, Mapping, Sequence


__all__ = ["summary", "compact_repr", "html_table", "to_dataframe", "with_units", "UNITS", "UNIT_SUFFIXES"]

#: SI units of the quantities the result tables name ("-" for ratios; fractions stay fractions).
UNITS: Mapping[str, str] = {
    "t": "s", "x": "m", "y": "m", "theta": "rad", "r": "m", "vx": "m/s", "vy": "m/s", "omega": "rad/s",
    "rdot": "m/s", "U1": "N", "U2": "N", "Fx": "N", "Fy": "N", "foot_x": "m",
    "t_cmd": "s", "F12_cmd": "N", "F34_cmd": "N", "F_cmd": "N",
    "h_d": "m", "h_r": "m", "height": "m", "delta_rd": "-", "alpha_r": "-", "alpha_p": "-", "alpha_max": "-",
    "twr_cyc": "-", "impulse": "N s", "electrical_energy": "J", "mean_power": "W", "mu_required": "-",
    "on_time": "s", "t_drop": "s", "t_stance": "s", "t_rebound": "s", "drop": "s", "stance": "s", "rebound": "s",
    "E_d": "J", "E_s": "J", "E_r": "J", "E_FDd": "J", "E_TD": "J", "E_mech": "J", "E_FDs": "J", "E_LO": "J",
    "E_FDr": "J", "LE_start": "J", "LE_end": "J", "residual": "J",
    "iterations": "-", "t_wall_ipopt": "s", "apex_height_error": "m",
    "band_strain": "-", "safety_factor": "-", "gamma_od": "-", "gamma_t": "-", "gamma_l": "-", "R_CBF": "-",
    "R_m": "-", "P_cr_per_mass": "-",
}

#: Unit suffixes of the keys in the toolbox's JSON files (``hop_height_m``, ``touchdown_speed_m_s``,
#: ``alpha_p_pct``) -> the unit they stand for; :func:`with_units` matches the longest first.
#: ``_g`` is a multiple of standard gravity (an acceleration or a load over a weight), not grams.
UNIT_SUFFIXES: Mapping[str, str] = {
    "_Ns2_per_m2": "N s^2/m^2", "_Ns_per_m": "N s/m", "_m_per_s": "m/s", "_kg_m3": "kg/m^3", "_J_kg": "J/kg",
    "_m_s": "m/s", "_pct": "%", "_m2": "m^2", "_m4": "m^4", "_kg": "kg", "_Pa": "Pa", "_Ns": "N s",
    "_N": "N", "_J": "J", "_W": "W", "_m": "m", "_s": "s", "_g": "g",
}


def _short(value: Any) -> str:
    import numpy as np  # not at import: the command line's parser needs no numpy

    if isinstance(value, float) or isinstance(value, np.floating):
        return "nan" if math.isnan(value) else f"{float(value):.6g}"
    if isinstance(value, np.ndarray):
        return f"array{tuple(value.shape)}"
    if isinstance(value, (list, tuple)) and len(value) > 6:
        return f"[{', '.join(_short(v) for v in value[:3])}, ... {len(value)} items]"
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_short(v) for v in value) + "]"
    if isinstance(value, enum.Enum):
        return repr(value.value)
    return repr(value)


def summary(name: str, fields: Mapping[str, Any]) -> str:
    """A one-line ``Name(key=value, ...)`` summary: floats to 6 digits, arrays by their shape.

    Parameters
    ----------
    name : str
        The class name shown.
    fields : mapping of str to Any
        The values shown, in order (long sequences by their length, arrays by their shape).

    Returns
    -------
    str
    """
    return f"{name}(" + ", ".join(f"{k}={_short(v)}" for k, v in fields.items()) + ")"


def _brief(value: Any) -> Any:
    """A field's value if it is a scalar, else a short stand-in (a shape, a length, a class name)."""
    import numpy as np  # not at import: the command line's parser needs no numpy

    if value is None or isinstance(value, (bool, int, float, str, enum.Enum, np.generic)):
        return value
    if isinstance(value, np.ndarray):
        return value
    if isinstance(value, Mapping):
        return _Literal(f"<{len(value)} entries>")
    if isinstance(value, (list, tuple)):
        return value if len(value) <= 6 and all(isinstance(v, (int, float, str)) for v in value) \
            else _Literal(f"<{len(value)} items>")
    name = getattr(value, "name", None)
    return _Literal(f"<{type(value).__name__}{' ' + name if isinstance(name, str) else ''}>")


class _Literal(str):
    """A string shown without quotes in a summary."""

    def __repr__(self) -> str:
        return str(self)


def compact_repr(obj: Any) -> str:
    """A one-line summary of a dataclass result: scalar fields as values, containers by size, arrays by shape.

    Assign it as a result class's ``__repr__`` (fields declared ``repr=False`` are left out).

    Parameters
    ----------
    obj : dataclass instance
        The result to summarise.

    Returns
    -------
    str
    """
    fields = {f.name: _brief(getattr(obj, f.name)) for f in dataclasses.fields(obj) if f.repr}
    return summary(type(obj).__name__, fields)


def html_table(title: str, header: Sequence[str], rows: Iterable[Sequence[Any]]) -> str:
    """A small HTML table with a caption (for ``_repr_html_``); floats to 6 significant digits.

    Parameters
    ----------
    title : str
        The caption.
    header : sequence of str
        The column names (with their units, see :func:`with_units`).
    rows : iterable of sequence
        The cells, row by row (None and NaN as empty cells).

    Returns
    -------
    str
        The HTML text (escaped).
    """
    def cell(v: Any) -> str:
        import numpy as np  # not at import: the command line's parser needs no numpy

        if isinstance(v, (float, np.floating)):
            return "" if math.isnan(v) else f"{float(v):.6g}"
        return html.escape("" if v is None else str(v))

    head = "".join(f"<th>{html.escape(h)}</th>" for h in header)
    body = "".join("<tr>" + "".join(f"<td>{cell(v)}</td>" for v in row) + "</tr>" for row in rows)
    return (f"<table><caption style='text-align:left'><b>{html.escape(title)}</b></caption>"
            f"<thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>")


def with_units(names: Sequence[str], units: Mapping[str, str] = UNITS, *, suffixes: bool = False) -> list[str]:
    """CSV header cells ``name [unit]`` for the names with a known unit (others unchanged).

    Parameters
    ----------
    names : sequence of str
        The column names.
    units : mapping of str to str, optional
        Unit per name (default :data:`UNITS`); looked up first.
    suffixes : bool, optional
        Also read a unit from a name's suffix (:data:`UNIT_SUFFIXES`): ``hop_height_m`` gives
        ``hop_height [m]``, ``alpha_p_pct`` gives ``alpha_p [%]``.

    Returns
    -------
    list of str
    """
    def cell(name: str) -> str:
        if name in units:
            return f"{name} [{units[name]}]"
        if suffixes:
            for suffix in sorted(UNIT_SUFFIXES, key=len, reverse=True):
                if name.endswith(suffix) and len(name) > len(suffix):
                    return f"{name[:-len(suffix)]} [{UNIT_SUFFIXES[suffix]}]"
        return name

    return [cell(n) for n in names]


def to_dataframe(records: Sequence[Mapping[str, Any]], *, what: str, units: Mapping[str, str] = UNITS):
    """A ``pandas.DataFrame`` of tidy records, with the columns' units in ``attrs["units"]``.

    Parameters
    ----------
    records : sequence of mapping
        One mapping per row, the same keys in each.
    what : str
        The caller's name, for the message when pandas is missing.
    units : mapping of str to str, optional
        Unit per column (default :data:`UNITS`).

    Returns
    -------
    pandas.DataFrame

    Raises
    ------
    ModuleNotFoundError
        pandas is not installed (it is the optional ``notebook`` extra).
    """
    try:
        import pandas as pd
    except ModuleNotFoundError as exc:
        raise ModuleNotFoundError(f"{what}.to_dataframe() needs pandas, an optional extra: "
                                  "pip install 'mhrtrajopt[notebook]'") from exc
    frame = pd.DataFrame.from_records(list(records))
    frame.attrs["units"] = {c: units[c] for c in frame.columns if c in units}
    return frame
