"""Immutable simulation results: per-phase trajectories, per-hop ledger and metrics."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from mhrtrajopt.display import html_table, summary, to_dataframe, with_units
from mhrtrajopt.io import atomic_savefig, atomic_write_json, atomic_write_text, csv_text, pyplot, to_jsonable

__all__ = ["PhaseTrajectory", "Ledger", "HopMetrics", "ViolationRecord", "HopResult", "SimulationResult", "TIME_SERIES_KEYS",
           "LEDGER_KEYS"]

#: Keys of every per-phase time series in result files.
TIME_SERIES_KEYS = ("t", "x", "y", "theta", "r", "vx", "vy", "omega", "rdot", "U1", "U2")
#: The nine ledger terms, in the paper's order.
LEDGER_KEYS = ("E_d", "E_s", "E_r", "E_FDd", "E_TD", "E_mech", "E_FDs", "E_LO", "E_FDr")


@dataclass(frozen=True)
class PhaseTrajectory:
    """Samples of one phase (time since simulation start [s], SI states, actual thrust [N]).

    Stance trajectories also carry the ground reaction ``Fx, Fy`` [N], the
    foot position ``foot_x`` [m] and ``force_tol`` [N]: a tangential force
    ``|F_x| <= force_tol`` is numerical noise and asks no friction (the
    simulator sets ``FRICTION_RTOL m_T g``, 7e-9 N for R1).
    """

    phase: str
    t: np.ndarray
    x: np.ndarray
    y: np.ndarray
    theta: np.ndarray
    r: np.ndarray
    vx: np.ndarray
    vy: np.ndarray
    omega: np.ndarray
    rdot: np.ndarray
    U1: np.ndarray
    U2: np.ndarray
    Fx: np.ndarray | None = None
    Fy: np.ndarray | None = None
    foot_x: float | None = None
    force_tol: float = 0.0

    @property
    def duration(self) -> float:
        """Length of the phase [s]."""
        return float(self.t[-1] - self.t[0])

    def _mu_ratio(self) -> np.ndarray:
        """``|F_x| / F_y`` per sample; 0 where ``|F_x| <= force_tol``; ``inf`` where the foot is unloaded
        (``F_y <= force_tol``, numerically zero) but pushed sideways [-]."""
        fx = np.abs(self.Fx)
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = np.where(self.Fy > self.force_tol, fx / self.Fy, np.where(fx > 0, np.inf, 0.0))
        return np.where(fx <= self.force_tol, 0.0, ratio)

    def mu_required(self) -> float:
        """Largest ``|F_x| / F_y`` over the samples (stance only; 0 elsewhere) [-]."""
        if self.Fx is None or self.Fx.size == 0:
            return 0.0
        return float(np.max(self._mu_ratio()))

    def t_of_max_mu(self) -> float:
        """Time of the largest friction demand, the sample :meth:`mu_required` reports [s]."""
        return float(self.t[int(np.argmax(self._mu_ratio()))])

    def observation(self, robot: Any) -> dict[str, np.ndarray]:
        """The model's whole observation at the samples, by name (:data:`~mhrtrajopt.model.protocol.OBSERVATION`)."""
        from mhrtrajopt.model.protocol import OBSERVATION

        phase = robot.model.phase(self.phase)
        K = self.t.size
        X = np.vstack([getattr(self, n) for n in phase.state.names])
        command = robot.model.actuators.command
        F = np.asarray(command.map(K)(self.U1[None, :], self.U2[None, :]), dtype=float).reshape(-1, K)
        c = np.full((1, K), self.foot_x) if phase.contact else np.zeros((0, K))
        obs = np.asarray(phase.observe.map(K)(X, F, robot.to_vector(), c), dtype=float)
        return OBSERVATION.to_dict(obs.reshape(OBSERVATION.size, K))

    def foot_height(self, robot: Any) -> np.ndarray:
        """Foot height above the ground at the samples [m] (the model's observation ``foot_y``)."""
        return self.observation(robot)["foot_y"]

    def columns(self) -> tuple[str, ...]:
        """Names of the sampled columns (``TIME_SERIES_KEYS``, and ``Fx, Fy`` in stance)."""
        return TIME_SERIES_KEYS + (("Fx", "Fy") if self.Fx is not None else ())

    def to_dict(self) -> dict[str, Any]:
        """The samples by name as JSON types (lists of floats) [SI]."""
        out: dict[str, Any] = {k: getattr(self, k) for k in TIME_SERIES_KEYS}
        if self.Fx is not None:
            out["Fx"], out["Fy"], out["foot_x"] = self.Fx, self.Fy, self.foot_x
        return to_jsonable(out)

    def to_records(self) -> list[dict[str, Any]]:
        """One tidy record per sample: ``phase`` and every column [SI]."""
        cols = {k: np.asarray(getattr(self, k), dtype=float) for k in self.columns()}
        return [{"phase": self.phase, **{k: float(v[i]) for k, v in cols.items()}} for i in range(self.t.size)]

    def to_dataframe(self):
        """The samples as a ``pandas.DataFrame`` (units in ``attrs["units"]``; needs the notebook extra)."""
        return to_dataframe(self.to_records(), what="PhaseTrajectory")

    def csv(self) -> str:
        """The samples as CSV with units in the header (``t [s]``, ``y [m]``, ...)."""
        keys = self.columns()
        cols = [getattr(self, k) for k in keys]
        return csv_text(with_units(keys), ([c[i] for c in cols] for i in range(self.t.size)))

    def __repr__(self) -> str:
        return summary("PhaseTrajectory", {"phase": self.phase, "t_start": float(self.t[0]),
                                           "t_end": float(self.t[-1]), "samples": int(self.t.size)})


@dataclass(frozen=True)
class Ledger:
    """Energy ledger of one hop, apex to apex [J].

    ``LE_end - LE_start = E_d + E_s + E_r - E_FDd - E_TD - E_mech - E_FDs - E_LO - E_FDr``.
    """

    E_d: float
    E_s: float
    E_r: float
    E_FDd: float
    E_TD: float
    E_mech: float
    E_FDs: float
    E_LO: float
    E_FDr: float
    LE_start: float
    LE_end: float

    @property
    def inputs(self) -> float:
        """Thrust work over the hop [J]."""
        return self.E_d + self.E_s + self.E_r

    @property
    def losses(self) -> float:
        """All losses over the hop [J]."""
        return self.E_FDd + self.E_TD + self.E_mech + self.E_FDs + self.E_LO + self.E_FDr

    @property
    def residual(self) -> float:
        """Closure error ``(LE_end - LE_start) - (inputs - losses)`` [J]."""
        return (self.LE_end - self.LE_start) - (self.inputs - self.losses)

    def terms(self) -> dict[str, float]:
        """The nine terms by name."""
        return {k: float(getattr(self, k)) for k in LEDGER_KEYS}

    def to_dict(self) -> dict[str, float]:
        return {**self.terms(), "LE_start": self.LE_start, "LE_end": self.LE_end, "residual": self.residual}


@dataclass(frozen=True)
class HopMetrics:
    """The scalar results of one hop, simulated or optimised [SI; ratios as fractions].

    Attributes
    ----------
    hop : int
        Index of the hop.
    h_d, h_r : float
        Foot clearance at the starting and ending apex [m] (``h_r`` nan for a hop that did not complete).
    t_drop, t_stance, t_rebound : float
        Phase durations [s] (nan for a phase the hop did not reach).
    alpha_r, twr_cyc : float
        Mean rebound thrust-to-weight ``alpha_r*`` and cycle-mean ``TWR_cyc`` [-].
    impulse : float
        Collective thrust impulse [N s].
    electrical_energy : float
        Rotor electrical energy [J].
    ledger : Ledger or None
        The nine-term energy ledger [J].
    mu_required : float
        Friction coefficient the hop needs [-] (nan where not measured).
    """

    hop: int
    h_d: float
    h_r: float
    t_drop: float
    t_stance: float
    t_rebound: float
    alpha_r: float
    twr_cyc: float
    impulse: float
    electrical_energy: float
    ledger: Ledger | None = None
    mu_required: float = math.nan

    @classmethod
    def of(cls, hop: int, h_d: float, h_r: float | None, durations: Mapping[str, float], **values: Any) -> HopMetrics:
        """From apex heights and a ``{phase: duration}`` mapping (the other fields by name)."""
        return cls(hop=int(hop), h_d=float(h_d), h_r=math.nan if h_r is None else float(h_r),
                   t_drop=float(durations.get("drop", math.nan)), t_stance=float(durations.get("stance", math.nan)),
                   t_rebound=float(durations.get("rebound", math.nan)),
                   **{k: (v if k == "ledger" else float(v)) for k, v in values.items()})

    @property
    def delta_rd(self) -> float:
        """Height ratio ``h_r / h_d`` [-]."""
        return self.h_r / self.h_d

    def to_dict(self) -> dict[str, Any]:
        """A flat record: every field, ``delta_rd`` and the nine ledger terms (nan without a ledger)."""
        out = {k: getattr(self, k) for k in ("hop", "h_d", "h_r")}
        out["delta_rd"] = self.delta_rd
        for k in ("t_drop", "t_stance", "t_rebound", "alpha_r", "twr_cyc", "impulse", "electrical_energy",
                  "mu_required"):
            out[k] = getattr(self, k)
        terms = self.ledger.terms() if self.ledger is not None else {}
        out.update({k: terms.get(k, math.nan) for k in LEDGER_KEYS})
        return out


@dataclass(frozen=True)
class ViolationRecord:
    """A detected departure from the model's assumptions."""

    kind: str
    phase: str
    t_in_phase: float
    detail: str


@dataclass(frozen=True)
class HopResult:
    """One hop, apex to apex.

    Attributes
    ----------
    h_d, h_r : float
        Foot clearance at the starting and ending apex [m] (``h_r`` is None
        when the hop did not complete).
    failure : str or None
        The violation that ended the simulation in this hop.
    info : mapping
        Metrics: ``durations`` [s], ``ledger``, ``alpha_r``, ``twr_cyc`` [-],
        ``impulse`` [N s], ``electrical_energy`` [J], ``mu_required`` [-],
        touchdown and liftoff data, ``time_limits`` (each phase's limit [s]).
    time_series : bool
        Whether ``phases`` hold the dense time series (False: each phase's end
        points only, see ``SimulationOptions.series_hops``).
    """

    index: int
    h_d: float
    h_r: float | None
    phases: tuple[PhaseTrajectory, ...]
    violations: tuple[ViolationRecord, ...]
    failure: str | None
    info: Mapping[str, Any] = field(default_factory=dict)
    time_series: bool = True

    @property
    def completed(self) -> bool:
        """True when the hop reached its apex."""
        return self.h_r is not None

    @property
    def delta_rd(self) -> float:
        """Height ratio ``h_r / h_d`` [-] (nan if incomplete)."""
        return self.h_r / self.h_d if self.h_r is not None else math.nan

    def _get(self, key: str) -> float:
        return float(self.info.get(key, math.nan))

    @property
    def ledger(self) -> Ledger | None:
        return self.info.get("ledger")

    @property
    def durations(self) -> dict[str, float]:
        return dict(self.info.get("durations", {}))

    @property
    def alpha_r(self) -> float:
        """Mean actual rebound thrust-to-weight ``alpha_r*`` [-]."""
        return self._get("alpha_r")

    @property
    def twr_cyc(self) -> float:
        """Cycle-mean thrust-to-weight ``TWR_cyc`` [-]."""
        return self._get("twr_cyc")

    @property
    def impulse(self) -> float:
        """Collective thrust impulse over the hop [N s]."""
        return self._get("impulse")

    @property
    def electrical_energy(self) -> float:
        """Rotor electrical energy over the hop (momentum theory) [J]."""
        return self._get("electrical_energy")

    @property
    def mu_required(self) -> float:
        """Friction coefficient the hop needs (stance and touchdown impulse) [-]."""
        return self._get("mu_required")

    def phase(self, name: str) -> PhaseTrajectory:
        """The trajectory of the phase called ``name``."""
        for ph in self.phases:
            if ph.phase == name:
                return ph
        raise KeyError(f"hop {self.index} has no phase {name!r}; it has {[p.phase for p in self.phases]}")

    def metrics(self) -> HopMetrics:
        """The hop's scalar results (:class:`HopMetrics`, the same type an optimised hop gives)."""
        return HopMetrics.of(self.index, self.h_d, self.h_r, self.durations, alpha_r=self.alpha_r,
                             twr_cyc=self.twr_cyc, impulse=self.impulse, electrical_energy=self.electrical_energy,
                             ledger=self.ledger, mu_required=self.mu_required)

    def __repr__(self) -> str:
        return summary("HopResult", {"index": self.index, "h_d": self.h_d, "h_r": self.h_r,
                                     "twr_cyc": self.twr_cyc, "failure": self.failure,
                                     "violations": len(self.violations),
                                     "phases": "/".join(p.phase for p in self.phases)})

    def to_dict(self, *, time_series: bool = True) -> dict[str, Any]:
        """The hop as JSON types; ``time_series=False`` leaves the samples out."""
        out: dict[str, Any] = {
            "index": self.index, "h_d": self.h_d, "h_r": self.h_r, "delta_rd": self.delta_rd,
            "completed": self.completed, "failure": self.failure,
            "durations": self.durations,
            "ledger": self.ledger.to_dict() if self.ledger else None,
            "metrics": {
                "alpha_r": self.alpha_r, "twr_cyc": self.twr_cyc, "impulse": self.impulse,
                "electrical_energy": self.electrical_energy, "mu_required": self.mu_required,
            },
            "touchdown": {k: self.info[k] for k in ("touchdown_speed", "touchdown_angle", "touchdown_impulse")
                          if k in self.info},
            "time_limits": dict(self.info.get("time_limits", {})),
            "violations": [vars(v) for v in self.violations],
        }
        if time_series and self.time_series:
            out["phases"] = {ph.phase: ph.to_dict() for ph in self.phases}
        return to_jsonable(out)


@dataclass(frozen=True)
class SimulationResult:
    """A multi-hop simulation with its inputs (robot, policy, options, version).

    ``interrupted`` is True for the part of a run stopped by Ctrl-C (the hops
    finished before it).
    """

    robot: Any
    inputs: Mapping[str, Any]
    options: Any
    hops: tuple[HopResult, ...]
    interrupted: bool = False

    @property
    def termination(self) -> str:
        """``"completed"``, the violation that stopped the simulation, or ``"interrupted"``."""
        for hop in self.hops:
            if hop.failure is not None:
                return hop.failure
        return "interrupted" if self.interrupted else "completed"

    @property
    def ok(self) -> bool:
        """True when every asked hop completed without a single recorded violation."""
        return (self.termination == "completed" and len(self.hops) == self.inputs.get("hops", len(self.hops))
                and all(h.completed and not h.violations for h in self.hops))

    @property
    def completed_hops(self) -> tuple[HopResult, ...]:
        return tuple(h for h in self.hops if h.completed)

    def _series_hops(self) -> tuple[HopResult, ...]:
        return tuple(h for h in self.hops if h.time_series)

    def heights(self) -> np.ndarray:
        """Apex heights ``[h_d of hop 0, h_r of each completed hop]`` [m]."""
        return np.array([self.hops[0].h_d] + [h.h_r for h in self.completed_hops])

    def __repr__(self) -> str:
        h = self.heights()
        return summary("SimulationResult", {
            "strategy": self.inputs.get("policy", {}).get("strategy", ""), "drop_height": self.inputs.get("drop_height"),
            "hops": len(self.hops), "completed_hops": len(self.completed_hops), "termination": self.termination,
            "ok": self.ok, "last_apex": float(h[-1]) if h.size else math.nan})

    def _repr_html_(self) -> str:
        records = self.to_records()
        keys = list(records[0]) if records else []
        rows = [list(r.values()) for r in records]
        return html_table(f"{len(self.hops)} hops, termination {self.termination} (SI units, ratios as fractions)",
                          with_units(keys), rows)

    def to_records(self) -> list[dict[str, Any]]:
        """One tidy record per hop (:meth:`HopMetrics.to_dict`)."""
        return [h.metrics().to_dict() for h in self.hops]

    def to_dataframe(self):
        """The per-hop table as a ``pandas.DataFrame`` (units in ``attrs["units"]``; needs the notebook extra)."""
        return to_dataframe(self.to_records(), what="SimulationResult")

    def to_dict(self, *, time_series: bool = True) -> dict[str, Any]:
        """The whole run as JSON types (inputs, options, every hop); ``time_series=False`` leaves the samples out."""
        from mhrtrajopt import __version__
        from dataclasses import asdict

        return to_jsonable({
            "kind": "simulation",
            "version": __version__,
            "robot": self.robot.to_dict(),
            "inputs": dict(self.inputs),
            "options": asdict(self.options),
            "termination": self.termination,
            "ok": self.ok,
            "completed_hops": len(self.completed_hops),
            "time_series_hops": len(self._series_hops()),
            "hops": [h.to_dict(time_series=time_series) for h in self.hops],
        })

    def time_series_csv(self) -> str:
        """All phases of the hops with time series as one CSV table (hop, phase, then ``TIME_SERIES_KEYS``, Fx, Fy)."""
        def rows():
            for hop in self._series_hops():
                for ph in hop.phases:
                    cols = [getattr(ph, k) for k in TIME_SERIES_KEYS]
                    fx = ph.Fx if ph.Fx is not None else np.full(ph.t.size, np.nan)
                    fy = ph.Fy if ph.Fy is not None else np.full(ph.t.size, np.nan)
                    for i in range(ph.t.size):
                        yield [hop.index, ph.phase, *(c[i] for c in cols), fx[i], fy[i]]

        return csv_text(["hop", "phase", *with_units((*TIME_SERIES_KEYS, "Fx", "Fy"))], rows())

    def summary_table(self, max_rows: int | None = None) -> str:
        """A per-hop text table; with more than ``max_rows`` hops, the first and last ``max_rows // 2``."""
        head = f"{'hop':>3} {'h_d[m]':>8} {'h_r[m]':>8} {'delta_rd':>8} {'t_drop[s]':>9} {'t_st[s]':>8} " \
               f"{'t_reb[s]':>8} {'alpha_r[%]':>10} {'TWR_cyc[%]':>10} {'E_elec[J]':>9} {'mu_req':>7}  status"
        lines = [head]
        shown: list[HopResult | None] = list(self.hops)
        if max_rows is not None and len(self.hops) > max(max_rows, 2):
            half = max(max_rows // 2, 1)
            shown = [*self.hops[:half], None, *self.hops[-half:]]
        for h in shown:
            if h is None:
                lines.append(f"... {len(self.hops) - 2 * half} hops not shown (all are in simulation.json)")
                continue
            d = h.durations
            status = "ok" if h.failure is None and not h.violations else ", ".join(v.kind for v in h.violations)
            h_r = f"{h.h_r:8.4f}" if h.h_r is not None else f"{'-':>8}"
            lines.append(
                f"{h.index:>3} {h.h_d:8.4f} {h_r} {h.delta_rd:8.4f} {d.get('drop', math.nan):9.4f} "
                f"{d.get('stance', math.nan):8.4f} {d.get('rebound', math.nan):8.4f} {100 * h.alpha_r:10.2f} "
                f"{100 * h.twr_cyc:10.2f} {h.electrical_energy:9.3f} {h.mu_required:7.3f}  {status}"
            )
        return "\n".join(lines)

    def plot(self, ax=None):
        """Height (foot clearance) and collective thrust against time, phases shaded.

        Returns the matplotlib figure.
        """
        plt = pyplot()

        if ax is None:
            fig, (ax_h, ax_u) = plt.subplots(2, 1, sharex=True, figsize=(8, 5.5))
        else:
            ax_h, ax_u = ax
            fig = ax_h.figure
        colours = {"drop": "#dbe9f6", "stance": "#f6dcdc", "rebound": "#e2f3df"}
        l_f0 = self.robot.l_f0
        shaded = set()
        for hop in self._series_hops():
            for ph in hop.phases:
                label = ph.phase if ph.phase not in shaded else None
                shaded.add(ph.phase)
                for a in (ax_h, ax_u):
                    a.axvspan(ph.t[0], ph.t[-1], color=colours[ph.phase], lw=0, label=label if a is ax_h else None)
                foot_h = ph.foot_height(self.robot)
                ax_h.plot(ph.t, ph.y - l_f0, color="k", lw=1.2)
                ax_h.plot(ph.t, foot_h, color="tab:blue", lw=0.8, ls="--")
                ax_u.plot(ph.t, ph.U1 / self.robot.weight * 100, color="tab:red", lw=1.2)
        ax_h.plot([], [], color="k", label="CM height above touchdown height")
        ax_h.plot([], [], color="tab:blue", ls="--", label="foot clearance")
        ax_h.set_ylabel("height [m]")
        ax_h.legend(loc="upper right", fontsize=8)
        ax_u.set_ylabel("collective thrust U1 [% of weight]")
        ax_u.set_xlabel("time [s]")
        fig.suptitle(f"{self.inputs.get('policy', {}).get('strategy', '')} from h_d = {self.inputs['drop_height']:g} m")
        fig.tight_layout()
        return fig

    def save(self, out_dir: str | Path) -> dict[str, Path]:
        """Write ``simulation.json``, ``timeseries.csv`` and ``simulation.png`` into ``out_dir``.

        Each file is written whole (temporary file, then rename).
        """
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        paths = {
            "json": atomic_write_json(out / "simulation.json", self.to_dict()),
            "csv": atomic_write_text(out / "timeseries.csv", self.time_series_csv()),
        }
        paths["plot"] = atomic_savefig(self.plot(), out / "simulation.png", dpi=120)
        return paths
