"""The result of a control design run and what it writes (:class:`ControlDesignReport`).

:func:`mhrtrajopt.control.pipeline.design_controller` (also importable from
:mod:`mhrtrajopt.control`) makes it. :attr:`ControlDesignReport.status`
is ``ok`` only when every check it reports passes:

* the nominal linear loops meet the loop specification and are stable;
* the flown attitude loop (shaping included) meets it in the simulator and
  on the describing-function family (:mod:`mhrtrajopt.control.flown`);
* each feed-forward's hop-level map settles within ``hops_to_settle_max``;
* each feed-forward's Monte Carlo meets the mission criteria, and each
  command sequence settles (:mod:`mhrtrajopt.control.mission`);
* with ``robustness.required = true``: on the robustness set every closed
  loop is stable and the closed-loop runs on the worst plants meet the
  mission criteria. Otherwise (the default) the set is evaluated and
  reported (:attr:`ControlDesignReport.robustness_met`, the worst plant,
  the parameters that break the loop specification) without entering the
  status. The loop specification across the set (margins, settling) is
  always reported, never required: it is a design target of the nominal plant.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from mhrtrajopt.display import compact_repr
from mhrtrajopt.control.apex import ApexLoopDesign
from mhrtrajopt.control.controller import CascadeGains
from mhrtrajopt.control.export import loop_indicators, loop_systems, system_to_dict
from mhrtrajopt.control.flown import FlownCheck, SqrtFeasibility
from mhrtrajopt.control.hop_map import HopMap
from mhrtrajopt.control.impact_map import ImpactMap
from mhrtrajopt.control.placement import PlacementDesign
from mhrtrajopt.control.robustness import RobustnessReport
from mhrtrajopt.control.shaping import ShapingReport
from mhrtrajopt.control.spec import ControlSpec, FeedForwardKind
from mhrtrajopt.control.spec_file import spec_to_mapping
from mhrtrajopt.control.tuning import CascadeDesign, continuous_loops
from mhrtrajopt.control.verify import ClosedLoopRun
from mhrtrajopt.io import atomic_savefig, atomic_write_json
from mhrtrajopt.model.parameters import Robot

__all__ = ["ControlDesignReport", "FeedForwardDesign"]


@dataclass(frozen=True)
class FeedForwardDesign:
    """The hop-level design for one feed-forward: apex loop, touchdown-angle feedback, hop map.

    Attributes
    ----------
    kind : FeedForwardKind
    label : str
    apex_loop : ApexLoopDesign
    placement : PlacementDesign or None
    gains : CascadeGains
        The gains flown with this feed-forward at the drop height (placement included).
    hop_map : HopMap
        The real loop's apex-to-apex map at the drop height.
    placements : dict
        Command [m] -> PlacementDesign (the apex loop switches between them).
    hop_maps : dict
        Command [m] -> HopMap of the real loop at that command.
    """

    kind: FeedForwardKind
    label: str
    apex_loop: ApexLoopDesign
    placement: PlacementDesign | None
    gains: CascadeGains
    hop_map: HopMap
    placements: dict = field(default_factory=dict)
    hop_maps: dict = field(default_factory=dict)

    def to_dict(self) -> dict:
        """JSON-ready dictionary."""
        return {"kind": self.kind.value, "gains": self.gains.to_dict(), "apex_loop": self.apex_loop.to_dict(),
                "placement": self.placement.to_dict() if self.placement else None, "hop_map": self.hop_map.to_dict(),
                "placements_by_command": {f"{h:g}": p.to_dict() for h, p in self.placements.items()},
                "hop_maps_by_command": {f"{h:g}": m.to_dict() for h, m in self.hop_maps.items()}}


@dataclass(frozen=True)
class ControlDesignReport:
    """Everything :func:`design_controller` found, with its inputs.

    Attributes
    ----------
    robot : Robot
    spec : ControlSpec
    alpha_p : float
        C1 rebound thrust-to-weight at the drop height [-].
    design : CascadeDesign
        Tuned loops (discrete, python-control checked).
    continuous : dict of str to LoopMetrics
        The same gains on the continuous-time (Pade) models.
    shaping : ShapingReport
        The flown shaping's describing function over pitch-error amplitudes.
    return_maps : dict of str to ReturnMap
        ``open_loop``: the C1 hop without feedback.
    runs : tuple of ClosedLoopRun
        Every Monte Carlo run: one per feed-forward (label = its kind), the
        poor gains (``C1_poor``), the optimal schedule under the paper's
        cascade alone (``optimal_paper``), the command sequences
        (``<kind>_commands``) and the robustness runs (``<kind>@<plant>``).
    durations : dict
        Drop and rebound durations of the nominal C1 hop [s].
    impact : ImpactMap or None
    runtimes : dict
        Wall time of each step [s].
    placement : PlacementDesign or None
        The touchdown-angle feedback of the optimal feed-forward.
    optimal : dict or None
        The optimal hop's problem name, ``twr_cyc`` [-] and ``height_m`` [m].
    feedforwards : tuple of FeedForwardDesign
    flown : FlownCheck or None
    sqrt : SqrtFeasibility or None
        Whether any PD gains could make the paper's square root meet the spec.
    robustness : RobustnessReport or None
    missions : dict of str to MissionResult
        The pass criteria of the runs that are judged.
    notes : tuple of str
    """

    robot: Robot
    spec: ControlSpec
    alpha_p: float
    design: CascadeDesign
    continuous: dict
    shaping: ShapingReport
    return_maps: dict
    runs: tuple
    durations: dict
    impact: ImpactMap | None = None
    runtimes: dict = field(default_factory=dict)
    placement: PlacementDesign | None = None
    optimal: dict | None = None
    feedforwards: tuple = ()
    flown: FlownCheck | None = None
    sqrt: SqrtFeasibility | None = None
    robustness: RobustnessReport | None = None
    missions: dict = field(default_factory=dict)
    notes: tuple = ()

    __repr__ = compact_repr

    def run(self, label: str) -> ClosedLoopRun | None:
        """The Monte Carlo run called ``label`` (``None`` if it was not run).

        Parameters
        ----------
        label : str
            The run's label.

        Returns
        -------
        ClosedLoopRun or None
        """
        return next((r for r in self.runs if r.label == label), None)

    def feedforward(self, kind: "FeedForwardKind | str") -> FeedForwardDesign | None:
        """The design of the feed-forward ``kind`` (``None`` if it was not verified).

        Parameters
        ----------
        kind : FeedForwardKind or str
            The feed-forward family (``"C1"``, ``"C3"``, ``"optimal"``).

        Returns
        -------
        FeedForwardDesign or None

        Raises
        ------
        InvalidInput
            ``kind`` names no family.
        """
        kind = FeedForwardKind.parse(kind)
        return next((f for f in self.feedforwards if f.kind is kind), None)

    @property
    def gains(self) -> CascadeGains:
        """The tuned gains of both loops (without the per-feed-forward placement gains)."""
        return CascadeGains(self.design.attitude.gains, self.design.position.gains)

    def checks(self) -> dict[str, bool]:
        """Each check the status is made of, and whether it passed."""
        d = self.design
        out = {
            "loop_spec": d.attitude.metrics.meets(d.attitude.spec) and d.position.metrics.meets(d.position.spec),
            "discrete_stable": d.attitude.metrics.stable and d.position.metrics.stable,
            "flown_spec": self.flown is None or self.flown.ok,
            "hop_maps": all(m.hops_to_settle <= self.spec.regulation.hops_to_settle_max
                            for f in self.feedforwards for m in (f.hop_maps or {0: f.hop_map}).values()),
        }
        constant = [m for k, m in self.missions.items() if "@" not in k and not k.endswith("_commands")]
        commands = [m for k, m in self.missions.items() if k.endswith("_commands")]
        out["mission"] = all(m.ok for m in constant)
        out["commands"] = all(m.ok for m in commands)
        if self.spec.robustness.required:
            out["robustness"] = self.robustness_met
        return out

    @property
    def robustness_met(self) -> bool | None:
        """Every plant of the set stable and every robustness run meeting the mission (None: not evaluated)."""
        if self.robustness is None:
            return None
        return self.robustness.all_stable and all(m.ok for k, m in self.missions.items() if "@" in k)

    @property
    def status(self) -> str:
        """``ok`` when every check of :meth:`checks` passes; else the first that failed."""
        names = {"loop_spec": "spec_not_met", "discrete_stable": "discrete_loop_unstable",
                 "flown_spec": "flown_spec_not_met", "hop_maps": "hop_map_not_met", "mission": "mission_not_met",
                 "commands": "commands_not_met", "robustness": "robustness_not_met"}
        for key, ok in self.checks().items():
            if not ok:
                return names[key]
        return "ok"

    def robust_worst(self) -> dict[str, dict]:
        """For each mission criterion: the robustness run with the worst value (label, value, limit, ok)."""
        robust = {k: m for k, m in self.missions.items() if "@" in k}
        out: dict[str, dict] = {}
        worse_is_lower = {"touchdown", "apex_min", "completed"}
        for label, m in robust.items():
            for c in m.criteria:
                if not math.isfinite(c.value):
                    continue
                best = out.get(c.name)
                lower = c.name in worse_is_lower
                if best is None or (c.value < best["value"] if lower else c.value > best["value"]):
                    out[c.name] = {"run": label, "value": c.value, "limit": c.limit, "ok": c.ok, "unit": c.unit}
        return out

    def systems(self) -> dict[str, dict]:
        """The tuned loops as python-control objects (see :func:`mhrtrajopt.control.export.loop_systems`)."""
        return loop_systems(self.design, self.spec)

    def to_dict(self) -> dict:
        """JSON-ready dictionary (degrees, dB and percent at this edge, SI otherwise)."""
        from mhrtrajopt import __version__

        d = self.design
        loops = {}
        for name, sys in self.systems().items():
            design = getattr(d, name)
            loops[name] = {
                "discrete": design.to_dict(), "continuous_pade": self.continuous[name].to_dict(),
                "indicators": loop_indicators(design.model, design.spec),
                "matrices": {k: system_to_dict(sys[k]) for k in ("plant", "loop", "closed", "sensitivity")},
                "delays_s": sys["delays_s"],
                "delays_inside_matrices": bool(design.model.dt),
                "gains": {"kp": design.gains.kp, "kd": design.gains.kd},
            }
        return {
            "kind": "control_design", "version": __version__, "status": self.status, "checks": self.checks(),
            "robustness_met": self.robustness_met, "robustness_required": self.spec.robustness.required,
            "robot": self.robot.to_dict(), "spec": spec_to_mapping(self.spec),
            "shaping_flown": self.spec.shaping.kind.value,
            "feedforward": {"alpha_p_pct": 100 * self.alpha_p, "U1_n": d.U1},
            "gains": self.gains.to_dict(),
            "poor_gains": self.gains.scaled(self.spec.verification.poor_gain_scale).to_dict(),
            "loops": loops,
            "notes": list(d.notes) + list(self.notes),
            "nominal_hop_durations_s": self.durations,
            "settling_vs_phases": {
                "attitude_settling_over_drop": d.attitude.metrics.settling_time / self.durations["drop"],
                "attitude_settling_over_rebound": d.attitude.metrics.settling_time / self.durations["rebound"],
            },
            "shaping": self.shaping.to_dict(),
            "flown": self.flown.to_dict() if self.flown else None,
            "sqrt_feasibility": self.sqrt.to_dict() if self.sqrt else None,
            "return_maps": {k: v.to_dict() for k, v in self.return_maps.items()},
            "feedforwards": {f.label: f.to_dict() for f in self.feedforwards},
            "missions": {k: m.to_dict() for k, m in self.missions.items()},
            "robustness": self.robustness.to_dict() if self.robustness else None,
            "robustness_worst_runs": self.robust_worst(),
            "closed_loop": [r.summary() for r in self.runs],
            "closed_loop_inputs_by_label": {r.label: r.inputs for r in self.runs},
            "optimal_feedforward": None if self.optimal is None else {
                "problem": self.optimal["problem"], "twr_cyc_pct": 100 * self.optimal["twr_cyc"],
                "height_m": self.optimal["height_m"],
                "placement": self.placement.to_dict() if self.placement else None},
            "runtimes_s": self.runtimes,
        }

    def summary(self) -> str:
        """A text summary: status, loops, flown check, hop level, missions, robustness."""
        d = self.design
        lines = [f"status: {self.status}"
                 + ("" if self.status == "ok" else f" (failed checks: {', '.join(k for k, ok in self.checks().items() if not ok)})"),
                 f"C1 feed-forward alpha_p = {100 * self.alpha_p:.2f} % (U1 = {d.U1:.4g} N) at "
                 f"{self.spec.verification.drop_height:g} m; shaping flown: {self.spec.shaping.kind.value}"]
        for loop in (d.attitude, d.position):
            m = loop.metrics
            ind = loop_indicators(loop.model, loop.spec)
            lines.append(
                f"{loop.name:9s} kp = {loop.gains.kp:.4g}, kd = {loop.gains.kd:.4g}: PM {math.degrees(m.phase_margin):.1f}"
                f" deg, GM {20 * math.log10(m.gain_margin):.1f} dB, wc {m.crossover:.3g} rad/s, bandwidth "
                f"{ind['bandwidth_rad_s']:.3g} rad/s, Ms {ind['sensitivity_peak']:.3g}, overshoot "
                f"{100 * m.overshoot:.1f} %, settling {m.settling_time:.3g} s, max pole radius {m.pole_radius:.5f}")
        if self.flown is not None:
            st = ", ".join(f"{math.degrees(s.amplitude):g} deg: settling {s.settling_time:.3g} s, overshoot "
                           f"{100 * s.overshoot:.1f} %" for s in self.flown.steps)
            pm = min(r.phase_margin for r in self.flown.describing.rows)
            lo, hi = self.flown.amplitude_range
            lines.append(f"flown attitude loop ({self.flown.shaping.value}) in the simulator: {st}; describing "
                         f"function over PD outputs {lo:.3g}-{hi:.3g} N: smallest PM {math.degrees(pm):.1f} deg"
                         + ("" if self.flown.ok else f"; MISSES: {'; '.join(self.flown.violations()[:3])}"))
        if self.sqrt is not None:
            q = self.sqrt
            lines.append(f"square-root shaping with any PD gains: {'possible' if q.feasible else 'impossible'} "
                         f"(margins need kd/kp >= {q.tau_min:.3g} s, so the sliding loop settles in >= "
                         f"{q.settling_floor:.3g} s vs {q.settling_max:g} s; gain spread tolerated {q.best_ratio:.3g}x, "
                         f"needed {q.required_ratio:.3g}x)")
        for name, rm in self.return_maps.items():
            lines.append(f"return map ({name}): spectral radius {rm.spectral_radius:.4g}")
        for f in self.feedforwards:
            hm, al = f.hop_map, f.apex_loop
            pl = f.placement
            lines.append(f"{f.label:8s} knob {al.knob.name} = {al.point(self.spec.verification.drop_height).nominal:.4g}"
                         f" {al.knob.unit} at the drop height; apex loop poles {al.pole:g}/{al.poles[1]:g}; "
                         + (f"placement kx = {pl.gains.kx:.4g} rad/m, kv = {pl.gains.kv:.4g} rad s/m; " if pl else "")
                         + "hop map of the real loop: " + ", ".join(
                             f"radius {m.spectral_radius:.3g} ({m.hops_to_settle:g} hops to settle) at {h:g} m"
                             for h, m in (f.hop_maps or {self.spec.verification.drop_height: hm}).items()))
        for r in self.runs:
            s = r.summary()
            m = self.missions.get(r.label)
            verdict = "" if m is None else (" [pass]" if m.ok else f" [FAIL: {'; '.join(m.failed())}]")
            apex = (f"apex/command mean {s['apex_over_command_mean_pct']:.1f} %, min "
                    f"{s['apex_over_command_min_pct']:.1f} %" if s["apex_over_command_mean_pct"] is not None else
                    "no apex")
            lines.append(f"closed loop {r.label}: {s['within_tolerance_pct']:.0f} % within {s['tolerance_deg']:g} deg,"
                         f" p95 {s['touchdown_error_p95_deg']:.3g} deg, max drift {s['drift_max_m']:.3g} m, {apex}"
                         + (f", failed: {r.failure}" if r.failure else "") + verdict)
        if self.robustness is not None:
            lines += self.robustness.summary_lines()
            failed = [k for k, m in self.missions.items() if "@" in k and not m.ok]
            lines.append(f"robustness: closed loops {'meet' if self.robustness_met else 'do NOT meet'} the mission on "
                         f"the worst plants" + (f" (failing: {', '.join(failed)})" if failed else "")
                         + ("" if self.spec.robustness.required else
                            " -- reported only (robustness.required = false); it is not part of the status"))
        for note in self.notes:
            lines.append(f"note: {note}")
        lines.append(f"shaping ({self.shaping.kind.value}) at small errors:")
        lines.append(self.shaping.table())
        return "\n".join(lines)

    # ---- plots -----------------------------------------------------------
    def plot_bode(self):
        """Bode plots of both loop transfers (discrete and continuous); returns the figure."""
        from mhrtrajopt.control.plots import plot_bode

        return plot_bode(self)

    def plot_step(self):
        """Step responses of both closed loops and the flown steps; returns the figure."""
        from mhrtrajopt.control.plots import plot_step

        return plot_step(self)

    def plot_closed_loop(self):
        """Touchdown angles, drift and apex heights of the Monte Carlo runs; returns the figure."""
        from mhrtrajopt.control.plots import plot_closed_loop

        return plot_closed_loop(self)

    def plot_commands(self):
        """Apex heights of the command sequences; returns the figure."""
        from mhrtrajopt.control.plots import plot_commands

        return plot_commands(self)

    def save(self, out_dir: str | Path) -> dict[str, Path]:
        """Write the report's files into ``out_dir``, each atomically.

        The files: ``control_design.json``, ``gains.json``, ``bode.png``, ``step.png``,
        ``closed_loop.png``, ``commands.png`` (and ``impact_map.json`` / ``.png``).

        Parameters
        ----------
        out_dir : str or Path
            The output folder (created if missing).

        Returns
        -------
        dict of str to Path
            The files written, by name.
        """
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        data = self.to_dict()
        per_ff = {f.label: f.gains.to_dict() for f in self.feedforwards}
        paths = {
            "report": atomic_write_json(out / "control_design.json", data),
            "gains": atomic_write_json(out / "gains.json", {
                "kind": "cascade_gains", "version": data["version"], "status": data["status"],
                "gains": data["gains"], "gains_by_feedforward": per_ff, "feedforward": data["feedforward"],
                "apex_loops": {f.label: f.apex_loop.to_dict() for f in self.feedforwards},
                "robot": data["robot"], "spec": data["spec"],
                "optimal_feedforward": None if self.placement is None else {
                    "problem": self.optimal["problem"], "height_m": self.optimal["height_m"],
                    "gains": self.gains.with_placement(self.placement.gains).to_dict()}}),
        }
        plots = [("bode", self.plot_bode), ("step", self.plot_step), ("closed_loop", self.plot_closed_loop)]
        if any(r.label.endswith("_commands") for r in self.runs):
            plots.append(("commands", self.plot_commands))
        for name, make in plots:
            paths[name] = atomic_savefig(make(), out / f"{name}.png", dpi=110)
        if self.impact is not None:
            paths.update({f"impact_{k}": v for k, v in self.impact.save(out).items()})
        return paths
