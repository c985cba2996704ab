"""Records and results of a sweep: one :class:`CaseRecord` per case and the tidy CSV.

See :mod:`mhrtrajopt.sweep.engine` for the engine that makes them.
"""

from __future__ import annotations

import enum
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterator, Mapping

import numpy as np

from mhrtrajopt.display import compact_repr, with_units
from mhrtrajopt.io import atomic_write_json, atomic_write_text

__all__ = ["CaseStatus", "CaseFailed", "CaseInfeasible", "CaseRecord", "SweepResult"]


class CaseStatus(str, enum.Enum):
    """Outcome of one case.

    * ``ok``: the case kind returned its outputs;
    * ``infeasible``: the case has no solution for a physical reason the kind
      can show (e.g. no equilibrium has that thrust): a result, not a failure;
    * ``failed``: the computation did not give a result (a solver or a
      simulation failed, an error was raised, the worker died).
    """

    OK = "ok"
    INFEASIBLE = "infeasible"
    FAILED = "failed"


class CaseFailed(Exception):
    """Raised by a case kind for an expected failure (no fixed point, solver failure).

    Parameters
    ----------
    reason : str
        Why the case failed (goes to the ``reason`` column).
    outputs : mapping, optional
        Partial outputs to keep in the record (e.g. the bracket searched).
    """

    def __init__(self, reason: str, outputs: Mapping[str, Any] | None = None) -> None:
        super().__init__(reason)
        self.reason = str(reason)
        self.outputs = dict(outputs or {})


class CaseInfeasible(CaseFailed):
    """Raised by a case kind when the case has no solution for a physical reason (status ``infeasible``).

    Use it only for a verdict the kind can show, e.g. no equilibrium has the
    asked thrust, or even the robot's largest thrust cannot hold the height;
    a solver or a search that merely did not converge is :class:`CaseFailed`.
    An infeasible case is a result: it is cached like an ``ok`` one and is not
    recomputed by ``retry_failed``.

    Parameters
    ----------
    reason : str
        Why no solution exists (goes to the ``reason`` column).
    outputs : mapping, optional
        Partial outputs to keep in the record.
    """


@dataclass(frozen=True)
class CaseRecord:
    """One finished case.

    Attributes
    ----------
    index : int
        Position in the sweep order.
    inputs, outputs : mapping
        Input and output values (JSON scalars; non-finite floats are None).
    status : CaseStatus
        ``ok``, ``infeasible`` or ``failed``.
    reason : str
        Why the case is infeasible or failed (empty when ok).
    cached : bool
        True when the record came from the cache instead of a computation.
    elapsed : float
        Wall time of the computation [s] (0 for cached records; not in the CSV).
    """

    index: int
    inputs: Mapping[str, Any]
    outputs: Mapping[str, Any]
    status: CaseStatus
    reason: str = ""
    cached: bool = False
    elapsed: float = 0.0

    @property
    def ok(self) -> bool:
        """True when the case succeeded."""
        return self.status is CaseStatus.OK

    @property
    def failed(self) -> bool:
        """True when the computation gave no result (not for an infeasible case, which is a result)."""
        return self.status is CaseStatus.FAILED


@dataclass(frozen=True)
class SweepResult:
    """All records of a sweep, in sweep order, with the kind's name and params.

    Attributes
    ----------
    kind : str
        Name of the case kind.
    params : mapping
        Settings shared by all cases (the kind's ``params``).
    records : tuple of CaseRecord
        One per case, in the order of the case list.
    version : str
        ``mhrtrajopt.__version__`` that computed the sweep.
    units : mapping
        Column name -> unit, as declared by the kind.
    wall_time : float
        Wall time of :func:`run_sweep` [s].
    workers : int
        Number of worker processes used (1 = serial in this process).
    chunksize : int
        Cases per task.
    """

    kind: str
    params: Mapping[str, Any]
    records: tuple[CaseRecord, ...]
    version: str
    units: Mapping[str, str] = field(default_factory=dict)
    wall_time: float = 0.0
    workers: int = 1
    chunksize: int = 1

    # ---- views ----------------------------------------------------------
    __repr__ = compact_repr

    def __len__(self) -> int:
        return len(self.records)

    def __iter__(self) -> Iterator[CaseRecord]:
        return iter(self.records)

    @property
    def n_ok(self) -> int:
        """Number of successful cases."""
        return sum(r.ok for r in self.records)

    @property
    def n_infeasible(self) -> int:
        """Number of cases without a solution for a physical reason (results, not failures)."""
        return sum(r.status is CaseStatus.INFEASIBLE for r in self.records)

    @property
    def n_failed(self) -> int:
        """Number of failed cases (no result: solver or simulation failure, error, dead worker)."""
        return sum(r.failed for r in self.records)

    @property
    def n_cached(self) -> int:
        """Number of records read from the cache."""
        return sum(r.cached for r in self.records)

    @property
    def input_names(self) -> tuple[str, ...]:
        """Input columns, in the order of the first case."""
        return tuple(self.records[0].inputs) if self.records else ()

    @property
    def output_names(self) -> tuple[str, ...]:
        """Output columns: in order of first appearance along the successful cases, then the others."""
        names: dict[str, None] = {}
        for r in sorted(self.records, key=lambda rec: not rec.ok):  # stable: sweep order within each group
            for k in r.outputs:
                names.setdefault(k, None)
        return tuple(names)

    def column(self, name: str) -> np.ndarray:
        """Values of one input or output column, one per case (nan where missing).

        Numeric columns come back as float arrays, others as object arrays.

        Parameters
        ----------
        name : str
            An input or output name, ``"status"`` or ``"reason"``.

        Returns
        -------
        numpy.ndarray

        Raises
        ------
        KeyError
            No such column (the message lists the columns).
        """
        if name not in self.input_names and name not in self.output_names and name not in ("status", "reason"):
            raise KeyError(f"no column {name!r}; columns: {', '.join(self.columns())}")
        values = []
        for r in self.records:
            if name == "status":
                values.append(r.status.value)
            elif name == "reason":
                values.append(r.reason)
            else:
                values.append(r.inputs[name] if name in r.inputs else r.outputs.get(name))
        if all(v is None or (isinstance(v, (int, float)) and not isinstance(v, bool)) or isinstance(v, bool)
               for v in values):
            return np.array([math.nan if v is None else float(v) for v in values])
        return np.array(values, dtype=object)

    def columns(self) -> tuple[str, ...]:
        """All CSV columns in order."""
        return ("case", *self.input_names, *self.output_names, "status", "reason")

    # ---- files ------------------------------------------------------------
    def header(self) -> tuple[str, ...]:
        """The CSV header: :meth:`columns` with the kind's units, ``name [unit]`` (``height [m]``, ``twr_cyc [-]``).

        A column the kind declares no unit for (``case``, ``status``, ``reason``, text and flags) stays bare.

        Returns
        -------
        tuple of str
        """
        return tuple(with_units(self.columns(), self.units))

    def to_csv(self) -> str:
        """The tidy table: one row per case (see the module docstring for the format), units in the header."""
        cols_in, cols_out = self.input_names, self.output_names
        lines = [",".join(_csv_cell(c) for c in self.header())]
        for r in self.records:
            cells = [str(r.index)]
            cells += [_format_value(r.inputs.get(k)) for k in cols_in]
            cells += [_format_value(r.outputs.get(k)) for k in cols_out]
            cells += [r.status.value, _csv_cell(r.reason)]
            lines.append(",".join(cells))
        return "\n".join(lines) + "\n"

    def metadata(self) -> dict[str, Any]:
        """Inputs and provenance of the sweep (no per-case data)."""
        return {
            "kind": self.kind,
            "version": self.version,
            "params": dict(self.params),
            "units": dict(self.units),
            "n_cases": len(self.records),
            "n_ok": self.n_ok,
            "n_infeasible": self.n_infeasible,
            "n_failed": self.n_failed,
            "n_cached": self.n_cached,
            "workers": self.workers,
            "chunksize": self.chunksize,
            "wall_time_s": self.wall_time,
            "columns": list(self.columns()),
        }

    def save(self, out_dir: str | Path, name: str | None = None) -> dict[str, Path]:
        """Write ``<name>.csv`` (the table) and ``<name>.json`` (metadata) atomically.

        Parameters
        ----------
        out_dir : path
            Output folder (created if needed).
        name : str, optional
            File stem (default: the kind's name).
        """
        out = Path(out_dir)
        stem = name or self.kind
        return {
            "csv": atomic_write_text(out / f"{stem}.csv", self.to_csv()),
            "json": atomic_write_json(out / f"{stem}.json", self.metadata()),
        }


def _format_value(value: Any) -> str:
    """Reproducible text of one cell: repr for floats (exact round trip), '' for None."""
    if value is None:
        return ""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value) if math.isfinite(value) else ""
    if isinstance(value, int):
        return str(value)
    if isinstance(value, str):
        return _csv_cell(value)
    return _csv_cell(json.dumps(value, sort_keys=True, separators=(",", ":")))


def _csv_cell(text: str) -> str:
    if any(ch in text for ch in ',"\n\r'):
        return '"' + text.replace('"', '""') + '"'
    return text
