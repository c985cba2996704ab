"""The immutable result of a hop optimisation."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Mapping

import numpy as np

from mhrtrajopt.model.protocol import OBSERVATION
from mhrtrajopt.ocp.builder import HopNLP
from mhrtrajopt.ocp.problem import PHASES, HopProblem
from mhrtrajopt.sim.results import TIME_SERIES_KEYS, HopMetrics, Ledger, PhaseTrajectory

if TYPE_CHECKING:
    from mhrtrajopt.ocp.verify import Verification

__all__ = ["OCPSolution", "solution_from_vector"]


@dataclass(frozen=True)
class OCPSolution:
    """An optimised hop (or chain of hops) with everything needed to trace and re-run it.

    Attributes
    ----------
    problem : HopProblem
        The problem solved (robot included).
    hops : tuple of tuple of PhaseTrajectory
        Per hop, the drop, stance and rebound trajectories at the collocation
        points (time since the start [s], SI states, actual thrust [N]).
    commands : tuple of dict
        Per hop and phase, the commanded actuator forces ``(t, F12_cmd, F34_cmd)`` (one row per
        actuator of the model, after the times of the control points [s]).
    metrics : dict
        ``twr_cyc``, ``alpha_r`` (per hop), ``impulse`` [N s],
        ``electrical_energy`` [J], ``time`` [s], ``objective``.
    ledgers : tuple of Ledger
        Nine-term energy ledger per hop from the collocation solution.
    solver_stats : dict
        IPOPT status, iterations, times, sizes, the guess used.
    verification : Verification or None
        Re-simulation report with its checks (:class:`mhrtrajopt.ocp.verify.Verification`, from
        :func:`mhrtrajopt.ocp.verify.verify_solution`); None when not verified.
    failure : str or None
        Why the solve failed or the optimum does not re-verify.
    """

    problem: HopProblem
    hops: tuple
    commands: tuple
    metrics: Mapping[str, Any]
    ledgers: tuple
    solver_stats: Mapping[str, Any]
    w: np.ndarray = field(repr=False)
    lam_x: np.ndarray = field(repr=False)
    lam_g: np.ndarray = field(repr=False)
    P: np.ndarray = field(repr=False)
    verification: "Verification | None" = None
    failure: str | None = None

    @property
    def status(self) -> str:
        """``"solved"`` (converged, and every verification check passed), ``"verification_failed"`` (converged,
        but the re-simulated optimum fails a check) or ``"failed"`` (IPOPT did not converge)."""
        if not self.solver_stats.get("success"):
            return "failed"
        if self.verification is not None and not self.verification.passed:
            return "verification_failed"
        return "failed" if self.failure is not None else "solved"

    @property
    def success(self) -> bool:
        """True only for status ``"solved"``."""
        return self.status == "solved"

    @property
    def robot(self):
        """The robot of the problem solved (``problem.robot``)."""
        return self.problem.robot

    @property
    def twr_cyc(self) -> float:
        """Cycle-mean thrust-to-weight ``TWR_cyc`` of the solution [-]."""
        return float(self.metrics["twr_cyc"])

    def with_verification(self, report: "Verification") -> "OCPSolution":
        """A copy of the solution carrying a re-simulation report.

        Parameters
        ----------
        report : Verification
            The verification report (see :func:`mhrtrajopt.ocp.verify.verify_solution`).

        Returns
        -------
        OCPSolution
            The same solution with ``verification`` set (this one is unchanged).
        """
        return dataclasses.replace(self, verification=report)

    def with_failure(self, message: str) -> "OCPSolution":
        """A copy of the solution marked as failed.

        Parameters
        ----------
        message : str
            Why the solve failed or the optimum does not re-verify.

        Returns
        -------
        OCPSolution
            The same solution with ``failure`` set (this one is unchanged).
        """
        return dataclasses.replace(self, failure=message)

    def phase(self, name: str, hop: int = 0) -> PhaseTrajectory:
        """The trajectory of one phase of one hop.

        Parameters
        ----------
        name : str
            The phase: ``"drop"``, ``"stance"`` or ``"rebound"``.
        hop : int, optional
            Index of the hop (default 0, the first).

        Returns
        -------
        PhaseTrajectory
            The phase at the collocation points.

        Raises
        ------
        ValueError
            When ``name`` is not a phase name.
        IndexError
            When there is no hop ``hop``.
        """
        return self.hops[hop][PHASES.index(name)]

    def command_thrust(self, hop: int, phase: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(t, U1_cmd, U2_cmd)``: the commanded collective and differential thrust of a phase [s, N, N].

        Parameters
        ----------
        hop : int
            Index of the hop.
        phase : str
            The phase: ``"drop"``, ``"stance"`` or ``"rebound"``.

        Returns
        -------
        tuple of numpy.ndarray
            The times of the control points [s] and the commanded collective
            and differential thrust there [N], mapped from the commanded
            actuator forces by the model's ``collective`` function.
        """
        t, *rows = self.commands[hop][phase]
        F = np.vstack([np.asarray(r, dtype=float) for r in rows])
        U1, U2 = self.problem.ocp_description.actuators.collective.map(F.shape[1])(F)
        return np.asarray(t, dtype=float), np.asarray(U1, dtype=float).ravel(), np.asarray(U2, dtype=float).ravel()

    # ---- output -----------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        """The solution as JSON types (the content of ``solution.json``) [SI].

        Returns
        -------
        dict of str to Any
            ``kind``, ``version``, status, failure, robot, problem, solver
            statistics, metrics, verification and, per hop, apex heights,
            durations, ledger, metrics and each phase's samples with the
            commanded actuator forces (``t_cmd``, ``<actuator>_cmd``).
        """
        from mhrtrajopt import __version__

        hops = []
        names = self.problem.ocp_description.actuators.layout.names
        for i, (phases, ledger, cmds) in enumerate(zip(self.hops, self.ledgers, self.commands)):
            hops.append({
                "index": i,
                "h_d": self.metrics["h_start"][i], "h_r": self.metrics["h_end"][i],
                "durations": {ph.phase: ph.duration for ph in phases},
                "ledger": ledger.to_dict(),
                "metrics": {"alpha_r": self.metrics["alpha_r"][i], "twr_cyc": self.metrics["twr_cyc_per_hop"][i],
                            "impulse": self.metrics["impulse_per_hop"][i],
                            "electrical_energy": self.metrics["electrical_energy_per_hop"][i]},
                "phases": {ph.phase: {**ph.to_dict(), "t_cmd": cmds[ph.phase][0],
                                      **{f"{n}_cmd": v for n, v in zip(names, cmds[ph.phase][1:])}}
                           for ph in phases},
            })
        from mhrtrajopt.io import to_jsonable

        return to_jsonable({
            "kind": "solution",
            "version": __version__,
            "status": self.status,
            "failure": self.failure,
            "robot": self.robot.to_dict(),
            "problem": self.problem.to_dict(),
            "solver": dict(self.solver_stats),
            "metrics": {k: v for k, v in self.metrics.items()},
            "verification": None if self.verification is None else self.verification.to_dict(),
            "hops": hops,
        })

    def phase_csv(self, phase: str, hop: int = 0) -> str:
        """One phase as CSV (``TIME_SERIES_KEYS`` and, in stance, ``Fx, Fy``; units in the header).

        The arguments are in the order of :meth:`phase`.

        Parameters
        ----------
        phase : str
            The phase: ``"drop"``, ``"stance"`` or ``"rebound"``.
        hop : int, optional
            Index of the hop (default 0, the first).

        Returns
        -------
        str
            The CSV text (:meth:`PhaseTrajectory.csv`).
        """
        return self.phase(phase, hop).csv()

    def hop_metrics(self) -> list[HopMetrics]:
        """Per hop, the scalar results (:class:`~mhrtrajopt.sim.results.HopMetrics`, as a simulated hop gives)."""
        m = self.metrics
        return [HopMetrics.of(i, m["h_start"][i], m["h_end"][i], {ph.phase: ph.duration for ph in phases},
                              alpha_r=m["alpha_r"][i], twr_cyc=m["twr_cyc_per_hop"][i], impulse=m["impulse_per_hop"][i],
                              electrical_energy=m["electrical_energy_per_hop"][i], ledger=self.ledgers[i])
                for i, phases in enumerate(self.hops)]

    def to_records(self) -> list[dict[str, float]]:
        """One tidy record per hop (:meth:`hop_metrics` as dictionaries)."""
        return [h.to_dict() for h in self.hop_metrics()]

    def to_dataframe(self):
        """The per-hop table as a ``pandas.DataFrame`` (units in ``attrs["units"]``; needs the notebook extra)."""
        from mhrtrajopt.display import to_dataframe

        return to_dataframe(self.to_records(), what="OCPSolution")

    def __repr__(self) -> str:
        from mhrtrajopt.display import summary

        p = self.problem
        check = self.verification.max_apex_height_error if self.verification is not None else None
        return summary("OCPSolution", {
            "status": self.status, "kind": p.kind.value if hasattr(p.kind, "value") else p.kind,
            "objective": p.objective.value if hasattr(p.objective, "value") else p.objective,
            "objective_value": float(self.metrics.get("objective", float("nan"))),
            "twr_cyc": self.twr_cyc, "hops": len(self.hops),
            "iterations": self.solver_stats.get("iterations"),
            "apex_error_m": check})

    def _repr_html_(self) -> str:
        from mhrtrajopt.display import html_table, with_units

        rows = self.to_records()
        title = f"{type(self).__name__}: {self.status} (SI units, ratios as fractions)"
        return html_table(title, with_units(list(rows[0])) if rows else [], [list(r.values()) for r in rows])

    def plot(self):
        """States and thrust per phase (figure)."""
        from mhrtrajopt.ocp.plots import plot_states

        return plot_states(self)

    def _csv_name(self, hop: int, phase: str) -> str:
        return f"{phase}.csv" if len(self.hops) == 1 else f"hop{hop}_{phase}.csv"

    def output_names(self, *, figures: bool = True, animation: bool = False) -> list[str]:
        """The names of the files :meth:`save` writes with these options.

        Parameters
        ----------
        figures : bool, optional
            Count the figures (``<name>.png`` of
            :data:`~mhrtrajopt.ocp.plots.FIGURE_NAMES`); default True.
        animation : bool, optional
            Count ``hop.gif`` too (only together with ``figures``); default False.

        Returns
        -------
        list of str
            ``solution.json``, the CSV of every phase of every hop, then the figures.
        """
        from mhrtrajopt.ocp.plots import FIGURE_NAMES

        names = ["solution.json"] + [self._csv_name(i, ph) for i in range(len(self.hops)) for ph in PHASES]
        if figures:
            names += [f"{n}.png" for n in FIGURE_NAMES] + (["hop.gif"] if animation else [])
        return names

    def save(self, out_dir: str | Path, *, figures: bool = True, animation: bool = False) -> dict[str, Path]:
        """Write ``solution.json``, a CSV per phase and the figures into ``out_dir`` (each file atomically).

        ``hop.gif`` (:func:`mhrtrajopt.ocp.plots.save_animation`) only with ``animation = True``.

        Parameters
        ----------
        out_dir : str or pathlib.Path
            Directory to write into (created with its parents if missing).
        figures : bool, optional
            Write the figures (:func:`mhrtrajopt.ocp.plots.save_figures`); default True.
        animation : bool, optional
            Write ``hop.gif`` too (only together with ``figures``); default False.

        Returns
        -------
        dict of str to pathlib.Path
            Every file written (see :meth:`output_names`), keyed ``"json"``,
            ``"csv_<hop>_<phase>"`` and the figure names.
        """
        from mhrtrajopt.io import atomic_write_json, atomic_write_text

        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        paths = {"json": atomic_write_json(out / "solution.json", self.to_dict())}
        for i in range(len(self.hops)):
            for phase in PHASES:
                paths[f"csv_{i}_{phase}"] = atomic_write_text(out / self._csv_name(i, phase), self.phase_csv(phase, i))
        if figures:
            from mhrtrajopt.ocp.plots import save_figures

            paths.update(save_figures(self, out, animation=animation))
        return paths


def solution_from_vector(nlp: HopNLP, problem: HopProblem, w: np.ndarray, P: np.ndarray, *,
                         lam_x: np.ndarray, lam_g: np.ndarray, solver_stats: Mapping[str, Any]) -> OCPSolution:
    """Read a decision vector back into trajectories, metrics and ledgers.

    Parameters
    ----------
    nlp : HopNLP
        The built NLP the vector belongs to (its layout, phase blocks and
        ``report`` function).
    problem : HopProblem
        The problem solved (robot, number of hops).
    w : numpy.ndarray
        The decision vector (e.g. IPOPT's ``x``) [SI].
    P : numpy.ndarray
        The NLP parameter vector the solve used
        (:func:`mhrtrajopt.ocp.builder.parameter_vector`).
    lam_x, lam_g : numpy.ndarray
        Multipliers of the variable bounds and of the constraints.
    solver_stats : mapping of str to Any
        Solver status, iterations, times, sizes and the guess used (stored as a dict).

    Returns
    -------
    OCPSolution
        Per hop the phase trajectories at the collocation points, the
        commanded actuator forces, the nine-term ledgers and the metrics.
    """
    values = dict(zip(nlp.report_keys, np.asarray(nlp.report(w, P)).ravel()))
    robot = problem.robot
    p = robot.to_vector()
    hops, commands, ledgers = [], [], []
    t0 = 0.0
    for i in range(problem.n_hops):
        phases, cmds = [], {}
        for block in [b for b in nlp.blocks if b.hop == i]:
            off, shape = nlp.layout[block.x_name]
            X = w[off:off + shape[0] * shape[1]].reshape(shape, order="F")
            off, ushape = nlp.layout[block.u_name]
            Uv = w[off:off + ushape[0] * ushape[1]].reshape(ushape, order="F")
            T = float(w[nlp.layout[block.T_name][0]])
            grid = block.grid
            U = Uv[:, grid.control_index]
            t = t0 + grid.tau * T
            cmds[block.name] = (t0 + grid.u_tau * T, *Uv)
            c = [float(values[f"h{i}.foot_x"])] if block.phase.model.contact else []
            K = t.size
            obs = np.asarray(block.phase.observe.map(K)(X, U, np.tile(p[:, None], (1, K)),
                                                        np.tile(np.reshape(c, (-1, 1)), (1, K))), dtype=float)
            obs = OBSERVATION.to_dict(obs)
            series = {k: obs[k] for k in TIME_SERIES_KEYS if k != "t"}
            if block.phase.model.contact:
                traj = PhaseTrajectory(phase=block.name, t=t, **series, Fx=obs["Fx"], Fy=obs["Fy"], foot_x=c[0])
            else:
                traj = PhaseTrajectory(phase=block.name, t=t, **series)
            phases.append(traj)
            t0 += T
        hops.append(tuple(phases))
        commands.append(cmds)
        g = lambda ph, k: float(values[f"h{i}.{ph}.{k}"])  # noqa: E731
        ledgers.append(Ledger(
            E_d=g("drop", "thrust_power"), E_s=g("stance", "thrust_power"), E_r=g("rebound", "thrust_power"),
            E_FDd=g("drop", "drag_power"), E_TD=float(values[f"h{i}.E_TD"]),
            E_mech=g("stance", "damping_power"), E_FDs=g("stance", "drag_power"),
            E_LO=float(values[f"h{i}.E_LO"]), E_FDr=g("rebound", "drag_power"),
            LE_start=float(values[f"h{i}.LE_start"]), LE_end=float(values[f"h{i}.LE_end"]),
        ))
    W = robot.weight
    n = problem.n_hops
    per_hop = lambda k: [sum(float(values[f"h{i}.{ph}.{k}"]) for ph in PHASES) for i in range(n)]  # noqa: E731
    T_hop = per_hop("T")
    imp = per_hop("U1")
    metrics = {
        "objective": float(values["objective"]),
        "twr_cyc": float(values["twr_cyc"]),
        "impulse": float(values["impulse"]),
        "electrical_energy": float(values["electrical_energy"]),
        "time": float(values["time"]),
        "mean_power": float(values["electrical_energy"]) / float(values["time"]),
        "rate_penalty": float(values["rate_penalty"]),
        "alpha_r": [float(values[f"h{i}.rebound.U1"]) / (W * float(values[f"h{i}.rebound.T"])) for i in range(n)],
        "twr_cyc_per_hop": [imp[i] / (W * T_hop[i]) for i in range(n)],
        "impulse_per_hop": imp,
        "electrical_energy_per_hop": per_hop("rotor_power"),
        "h_start": [float(values[f"h{i}.h_start"]) for i in range(n)],
        "h_end": [float(values[f"h{i}.h_end"]) for i in range(n)],
        "ledger_residual": [lg.residual for lg in ledgers],
        "touchdown_impulse": [[float(values[f"h{i}.touchdown_impulse_x"]), float(values[f"h{i}.touchdown_impulse_y"])]
                              for i in range(n)],
    }
    return OCPSolution(problem=problem, hops=tuple(hops), commands=tuple(commands), metrics=metrics,
                       ledgers=tuple(ledgers), solver_stats=dict(solver_stats), w=w, lam_x=lam_x, lam_g=lam_g, P=P)
