"""The result of a design map: its sweep, its inputs, a figure and its files (:class:`MapResult`)."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

from mhrtrajopt.display import compact_repr
from mhrtrajopt.io import atomic_savefig, atomic_write_json, atomic_write_text
from mhrtrajopt.studies.map_kinds import MAP_KINDS
from mhrtrajopt.sweep.engine import SweepResult

__all__ = ["MapResult"]


@dataclass(frozen=True)
class MapResult:
    """A map: its sweep, the inputs that made it, a figure and files.

    Attributes
    ----------
    kind : str
        The map kind.
    sweep : SweepResult
        One record per case (the CSV).
    inputs : mapping
        What made the map (robots, grid, options), for the metadata file.
    """

    kind: str
    sweep: SweepResult
    inputs: Mapping[str, Any] = field(default_factory=dict)

    __repr__ = compact_repr

    def figure(self):  # pragma: no cover - overridden
        """The map's figure (a matplotlib Figure)."""
        raise NotImplementedError

    def summary(self) -> str:
        """A few lines for the terminal: the counts per status, then the kind's own lines."""
        s = self.sweep
        meaning = MAP_KINDS[self.kind].infeasible if self.kind in MAP_KINDS else ""
        counts = [f"{s.n_ok} ok"] + ([f"{s.n_infeasible} infeasible"] if meaning or s.n_infeasible else [])
        lines = [f"{self.kind}: {len(s)} cases, {', '.join(counts)}, {s.n_failed} failed, {s.n_cached} from the cache"]
        if s.n_infeasible:
            lines.append(f"  infeasible (a result, not a failure): {meaning}")
        return "\n".join(lines)

    def failures(self) -> list[str]:
        """One line per failed case (its inputs and reason); infeasible cases are results and not listed."""
        return [", ".join(f"{k} = {v}" for k, v in r.inputs.items()) + f": {r.reason}"
                for r in self.sweep if r.failed]

    def metadata(self) -> dict[str, Any]:
        """Inputs and provenance (no per-case data)."""
        return {"map": self.kind, "inputs": dict(self.inputs), "summary": self.summary().splitlines(),
                "sweep": self.sweep.metadata()}

    def save(self, out_dir: str | Path) -> dict[str, Path]:
        """Write ``<kind>.csv``, ``<kind>.json`` and ``<kind>.png`` atomically into ``out_dir``.

        Parameters
        ----------
        out_dir : str or Path
            Output folder.

        Returns
        -------
        dict of str to Path
            The files written: ``csv``, ``json`` and ``png``.
        """
        out = Path(out_dir)
        paths = {"csv": atomic_write_text(out / f"{self.kind}.csv", self.sweep.to_csv())}
        paths["json"] = atomic_write_json(out / f"{self.kind}.json", self.metadata())
        paths["png"] = atomic_savefig(self.figure(), out / f"{self.kind}.png", dpi=130)
        return paths
