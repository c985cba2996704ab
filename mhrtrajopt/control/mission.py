"""Pass criteria that match the mission, judged on closed-loop runs.

For a run at a constant command (``VerificationSpec``):

* ``completed``: every requested hop completed (no violation);
* ``touchdown``: the share of hops landing within ``touchdown_tolerance``
  is at least ``required_fraction``;
* ``apex_mean``: the mean apex is within ``apex_tolerance`` of the command;
* ``apex_min``: no apex below ``apex_min_fraction`` of the command;
* ``drift``: no apex farther than ``drift_tolerance`` from the start;
* ``energy``: the mean rotor electrical energy per hop exceeds the
  undisturbed hop of the same schedule at the command by at most
  ``energy_tolerance``.

For a command sequence: ``completed``, ``touchdown``, ``drift`` and
``settle``: after every change the apex is inside ``settle_band`` of the new
command from the ``settle_hops``-th hop on (and stays there until the next
change); the overshoot past each new command is reported.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from mhrtrajopt.display import compact_repr
from mhrtrajopt.control.spec import ControlSpec
from mhrtrajopt.control.verify import ClosedLoopRun

__all__ = ["Criterion", "MissionResult", "judge_run", "judge_commands"]


@dataclass(frozen=True)
class Criterion:
    """One pass criterion: its measured value, its limit and whether it holds.

    Attributes
    ----------
    name : str
    value, limit : float
        At the edge's units (``unit``).
    ok : bool
    unit : str
    text : str
        ``value (relation) limit`` for reports.
    """

    name: str
    value: float
    limit: float
    ok: bool
    unit: str
    text: str

    def to_dict(self) -> dict:
        """JSON-ready dictionary."""
        return {"name": self.name, "value": self.value, "limit": self.limit, "ok": self.ok, "unit": self.unit,
                "text": self.text}


def _crit(name: str, value: float, limit: float, ok: bool, unit: str, relation: str, fmt: str = ".3g") -> Criterion:
    shown = "-" if value is None or (isinstance(value, float) and math.isnan(value)) else format(value, fmt)
    return Criterion(name=name, value=float(value) if value is not None else math.nan, limit=float(limit),
                     ok=bool(ok), unit=unit, text=f"{shown} {unit} {relation} {format(limit, fmt)} {unit}".strip())


@dataclass(frozen=True)
class MissionResult:
    """The mission criteria of one run.

    Attributes
    ----------
    label : str
    criteria : tuple of Criterion
    details : dict
        Further numbers (overshoot per change, settle hops per change, ...).
    """

    label: str
    criteria: tuple[Criterion, ...]
    details: dict

    __repr__ = compact_repr

    @property
    def ok(self) -> bool:
        """Every criterion holds."""
        return all(c.ok for c in self.criteria)

    def failed(self) -> list[str]:
        """``name: text`` of every criterion that does not hold."""
        return [f"{c.name}: {c.text}" for c in self.criteria if not c.ok]

    def to_dict(self) -> dict:
        """JSON-ready dictionary."""
        return {"label": self.label, "ok": self.ok, "criteria": [c.to_dict() for c in self.criteria],
                "failed": self.failed(), "details": self.details}


def _common(run: ClosedLoopRun, spec: ControlSpec) -> list[Criterion]:
    v = spec.verification
    done = run.apex_heights.size
    return [
        Criterion("completed", float(done), float(run.hops_requested), run.completed, "hops",
                  f"{done} of {run.hops_requested} hops" + (f" (failed: {run.failure})" if run.failure else "")),
        _crit("touchdown", 100 * run.fraction_within, 100 * v.required_fraction,
              run.fraction_within >= v.required_fraction, "%", f">= (within {math.degrees(v.touchdown_tolerance):g} "
              "deg)", ".4g"),
        _crit("drift", run.max_drift if done else math.nan, v.drift_tolerance,
              done > 0 and run.max_drift <= v.drift_tolerance, "m", "<="),
    ]


def judge_run(run: ClosedLoopRun, spec: ControlSpec, nominal_energy: float | None = None) -> MissionResult:
    """The mission criteria of a run at a constant command (see the module docstring).

    Parameters
    ----------
    run : ClosedLoopRun
    spec : ControlSpec
    nominal_energy : float, optional
        Electrical energy of the undisturbed hop of the same schedule at the command [J];
        without it the energy criterion is not judged.
    """
    v = spec.verification
    ratios = run.apex_ratios
    crit = _common(run, spec)
    mean_err = abs(float(np.mean(ratios)) - 1.0) if ratios.size else math.nan
    crit.append(_crit("apex_mean", 100 * mean_err, 100 * v.apex_tolerance,
                      ratios.size > 0 and mean_err <= v.apex_tolerance, "%", "<=", ".3g"))
    low = float(np.min(ratios)) if ratios.size else math.nan
    crit.append(_crit("apex_min", 100 * low, 100 * v.apex_min_fraction,
                      ratios.size > 0 and low >= v.apex_min_fraction, "%", ">=", ".4g"))
    details: dict = {"apex_over_command_mean_pct": 100 * float(np.mean(ratios)) if ratios.size else None}
    if nominal_energy is not None and run.electrical_energy.size:
        excess = float(np.mean(run.electrical_energy)) / nominal_energy - 1.0
        crit.append(_crit("energy", 100 * excess, 100 * v.energy_tolerance, excess <= v.energy_tolerance, "%",
                          "<= (over the undisturbed hop)", ".3g"))
        details["electrical_energy_nominal_j"] = nominal_energy
    return MissionResult(label=run.label, criteria=tuple(crit), details=details)


def judge_commands(run: ClosedLoopRun, spec: ControlSpec) -> MissionResult:
    """The criteria of a command-sequence run (see the module docstring).

    Parameters
    ----------
    run : ClosedLoopRun
        The closed-loop run (its apex heights and the command of each hop).
    spec : ControlSpec
        The specification; its verification section gives the settling band and hops.

    Returns
    -------
    MissionResult
        The common criteria, the settling criterion and, per command change, the hops to settle and the
        overshoot [%].
    """
    v = spec.verification
    crit = _common(run, spec)
    h, cmd = run.apex_heights, run.commands
    n = min(h.size, cmd.size)
    changes = [k for k in range(1, n) if cmd[k] != cmd[k - 1]]
    per_change, worst = [], 0.0
    for i, k0 in enumerate(changes):
        k1 = changes[i + 1] if i + 1 < len(changes) else n
        r, prev = cmd[k0], cmd[k0 - 1]
        inside = np.abs(h[k0:k1] / r - 1.0) <= v.settle_band
        outside = np.nonzero(~inside)[0]
        settled_at = (int(outside[-1]) + 2) if outside.size else 1  # hops after the change until inside for good
        if outside.size and outside[-1] == inside.size - 1:
            settled_at = math.inf
        up = r > prev
        past = (np.max(h[k0:k1]) - r) if up else (r - np.min(h[k0:k1]))
        overshoot = max(0.0, float(past)) / abs(r - prev)
        per_change.append({"hop": k0, "from_m": float(prev), "to_m": float(r), "settle_hops": settled_at,
                           "overshoot_pct": 100 * overshoot, "segment_hops": int(k1 - k0)})
        worst = max(worst, settled_at)
    ok = bool(changes) and all(c["settle_hops"] <= v.settle_hops for c in per_change)
    crit.append(_crit("settle", worst if changes else math.nan, v.settle_hops, ok, "hops",
                      f"<= (inside +-{100 * v.settle_band:g} % of each new command)", "g"))
    return MissionResult(label=run.label, criteria=tuple(crit),
                         details={"changes": per_change,
                                  "overshoot_max_pct": max((c["overshoot_pct"] for c in per_change), default=None),
                                  "stroke_max_m": float(np.max(run.strokes)) if run.strokes.size else None,
                                  "mu_required_max": float(np.max(run.mu_required)) if run.mu_required.size else None})
