"""The whole control design run: tune, check, analyse the shaping, verify, write it all.

:func:`design_controller` is the one library call behind ``mhrtrajopt tune``:
feed-forward thrust for the hop height, feasibility check and tuning of the
cascade (checked with python-control), the continuous-time (Pade) check of
the same gains, the shaping's describing-function margins, the apex return
map with and without the controller, and the closed-loop Monte Carlo of the
tuned and the deliberately poor gains. :class:`ControlDesignReport` holds the
results with their inputs and writes them (:meth:`ControlDesignReport.save`).
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from mhrtrajopt.control.controller import CascadeGains, ContinuousCascadePD, ReboundFeedForward
from mhrtrajopt.control.impact_map import ImpactMap, impact_map
from mhrtrajopt.control.loop import LoopOptions, attitude_loop, position_loop
from mhrtrajopt.control.placement import PlacementDesign, tune_placement
from mhrtrajopt.control.return_map import periodic_apex, return_map
from mhrtrajopt.control.shaping import ShapingReport, shaping_analysis
from mhrtrajopt.control.spec import ControlSpec, spec_to_mapping
from mhrtrajopt.control.tuning import CascadeDesign, _fresp, evaluate_loop, tune_cascade
from mhrtrajopt.control.verify import FAST_OPTIONS, ClosedLoopRun, feedforward_alpha, run_closed_loops
from mhrtrajopt.io import atomic_savefig, atomic_write_json, pyplot
from mhrtrajopt.model.parameters import Robot
from mhrtrajopt.sim.policy import ConstantReboundThrust
from mhrtrajopt.sim.simulator import simulate

if TYPE_CHECKING:
    from mhrtrajopt.ocp.solution import OCPSolution

__all__ = ["ControlDesignReport", "design_controller"]


@dataclass(frozen=True)
class ControlDesignReport:
    """Everything :func:`design_controller` found, with its inputs.

    Attributes
    ----------
    robot : Robot
    spec : ControlSpec
    alpha_p : float
        Feed-forward rebound thrust-to-weight [-].
    design : CascadeDesign
        Tuned loops (discrete, python-control checked).
    continuous : dict of str to LoopMetrics
        The same gains on the continuous-time (Pade) models.
    shaping : ShapingReport
    return_maps : dict of str to ReturnMap
        ``open_loop`` (feed-forward only) and ``controlled`` (continuous law, linear shaping).
    runs : tuple of ClosedLoopRun
        Tuned and poor gains in the simulator (C1 feed-forward); with an
        optimal hop also ``optimal_paper`` (its schedule, the cascade alone)
        and ``optimal_placement`` (with the designed touchdown-angle feedback).
    durations : dict
        Drop and rebound durations of the nominal hop [s].
    impact : ImpactMap or None
    runtimes : dict
        Wall time of each step [s].
    placement : PlacementDesign or None
        Touchdown-angle feedback designed for the optimal schedule.
    optimal : dict or None
        The optimal hop's problem name, ``twr_cyc`` [-] and ``height_m`` [m].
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

    def run(self, label: str) -> ClosedLoopRun | None:
        """The Monte Carlo run called ``label`` (``None`` if it was not run)."""
        return next((r for r in self.runs if r.label == label), None)

    @property
    def gains(self) -> CascadeGains:
        """The tuned gains of both loops."""
        return CascadeGains(self.design.attitude.gains, self.design.position.gains)

    @property
    def status(self) -> str:
        """``ok`` when the loops meet the spec, the discrete loops are stable and the Monte Carlo passes."""
        v = self.spec.verification
        d = self.design
        if not (d.attitude.metrics.meets(d.attitude.spec) and d.position.metrics.meets(d.position.spec)):
            return "spec_not_met"
        if not (d.attitude.metrics.stable and d.position.metrics.stable):
            return "discrete_loop_unstable"
        if self.runs and self.runs[0].fraction_within < v.required_fraction:
            return "closed_loop_tolerance_not_met"
        optimal = self.run("optimal_placement")
        if optimal is not None and optimal.fraction_within < v.required_fraction:
            return "optimal_feedforward_tolerance_not_met"
        return "ok"

    def to_dict(self) -> dict:

        """JSON-ready dictionary (degrees, dB and percent at this edge, SI otherwise)."""
        from mhrtrajopt import __version__

        d = self.design
        return {
            "kind": "control_design", "version": __version__, "status": self.status,
            "robot": self.robot.to_dict(), "spec": spec_to_mapping(self.spec),
            "feedforward": {"alpha_p_pct": 100 * self.alpha_p, "U1_n": d.U1},
            "gains": self.gains.to_dict(),
            "poor_gains": self.gains.scaled(self.spec.verification.poor_gain_scale).to_dict(),
            "loops": {
                "attitude": {"discrete": d.attitude.to_dict(), "continuous_pade": self.continuous["attitude"].to_dict()},
                "position": {"discrete": d.position.to_dict(), "continuous_pade": self.continuous["position"].to_dict()},
            },
            "notes": list(d.notes),
            "nominal_hop_durations_s": self.durations,
            "settling_vs_phases": {
                "attitude_settling_over_drop": d.attitude.metrics.settling_time / self.durations["drop"],
                "attitude_settling_over_rebound": d.attitude.metrics.settling_time / self.durations["rebound"],
            },
            "shaping": self.shaping.to_dict(),
            "return_maps": {k: v.to_dict() for k, v in self.return_maps.items()},
            "closed_loop": [r.summary() for r in self.runs],
            "closed_loop_inputs": self.runs[0].inputs if self.runs else None,
            "closed_loop_inputs_by_label": {r.label: r.inputs for r in self.runs},
            "optimal_feedforward": None if self.optimal is None else {
                "problem": self.optimal["problem"], "twr_cyc_pct": 100 * self.optimal["twr_cyc"],
                "height_m": self.optimal["height_m"],
                "placement": self.placement.to_dict() if self.placement else None},
            "runtimes_s": self.runtimes,
        }

    def summary(self) -> str:
        """A short text summary."""
        d = self.design
        lines = [f"status: {self.status}", f"feed-forward alpha_p = {100 * self.alpha_p:.2f} % (U1 = {d.U1:.4g} N)"]
        for loop in (d.attitude, d.position):
            m = loop.metrics
            lines.append(
                f"{loop.name:9s} kp = {loop.gains.kp:.4g}, kd = {loop.gains.kd:.4g}: PM {math.degrees(m.phase_margin):.1f}"
                f" deg, GM {20 * math.log10(m.gain_margin):.1f} dB, wc {m.crossover:.3g} rad/s, overshoot "
                f"{100 * m.overshoot:.1f} %, settling {m.settling_time:.3g} s, max pole radius {m.pole_radius:.5f}")
        for name, rm in self.return_maps.items():
            lines.append(f"return map ({name}): spectral radius {rm.spectral_radius:.4g}")
        if self.placement is not None:
            p = self.placement
            lines.append(f"optimal schedule ({self.optimal['problem']}, TWR_cyc {100 * self.optimal['twr_cyc']:.2f} %):"
                         f" apex map radius {p.open_loop_radius:.3g} with the cascade alone; touchdown-angle feedback"
                         f" kx = {p.gains.kx:.4g} rad/m, kv = {p.gains.kv:.4g} rad s/m: radius"
                         f" {p.predicted_radius:.3g} predicted, {p.verified.spectral_radius:.3g} re-simulated")
        for r in self.runs:
            s = r.summary()
            lines.append(f"closed loop {r.label:5s}: {s['within_tolerance_pct']:.0f} % within "
                         f"{s['tolerance_deg']:g} deg, error mean {s['touchdown_error_mean_deg']:.3g} deg, p95 "
                         f"{s['touchdown_error_p95_deg']:.3g} deg, max drift {s['drift_max_m']:.3g} m, mean apex "
                         + (f"{s['apex_height_mean_m']:.3g} m" if s["apex_height_mean_m"] is not None else "-")
                         + (f", failed: {r.failure}" if r.failure else ""))
        lines.append(f"shaping ({self.shaping.kind.value}) at small errors:")
        lines.append(self.shaping.table())
        return "\n".join(lines)

    # ---- plots -----------------------------------------------------------
    def plot_bode(self):
        """Bode plots of both loop transfers (discrete and continuous); returns the figure."""
        plt = pyplot()

        fig, axes = plt.subplots(2, 2, figsize=(11, 6.5), sharex="col")
        d = self.design
        continuous = _continuous_loops(self.robot, self.spec, d)
        models = {"attitude": (d.attitude, continuous["attitude"]), "position": (d.position, continuous["position"])}
        for col, (name, (design, cont)) in enumerate(models.items()):
            w = np.geomspace(design.spec.crossover_min / 50, math.pi * self.spec.sensors.control_rate * 0.999, 1500)
            for model, label, ls in ((design.model, "discrete (1/T = %g Hz)" % self.spec.sensors.control_rate, "-"),
                                     (cont, "continuous (Pade)", "--")):
                L = _fresp(model.loop, w)[0, 0]
                axes[0, col].semilogx(w, 20 * np.log10(np.abs(L)), ls=ls, label=label)
                axes[1, col].semilogx(w, np.degrees(np.unwrap(np.angle(L))), ls=ls)
            m = design.metrics
            axes[0, col].axhline(0.0, color="k", lw=0.6)
            axes[0, col].axvline(m.crossover, color="tab:gray", lw=0.6)
            axes[1, col].axhline(-180.0, color="k", lw=0.6)
            axes[0, col].set_title(f"{name} loop: PM {math.degrees(m.phase_margin):.1f} deg, "
                                   f"GM {20 * math.log10(m.gain_margin):.1f} dB, wc {m.crossover:.3g} rad/s", fontsize=9)
            axes[0, col].set_ylabel("|L| [dB]")
            axes[1, col].set_ylabel("phase of L [deg]")
            axes[1, col].set_xlabel("frequency [rad/s]")
            axes[0, col].legend(fontsize=8)
        fig.tight_layout()
        return fig

    def plot_step(self):
        """Step responses of both closed loops; returns the figure."""
        import control
        plt = pyplot()

        fig, axes = plt.subplots(1, 2, figsize=(11, 4))
        for ax, design in zip(axes, (self.design.attitude, self.design.position)):
            horizon = 3.0 * design.spec.settling_time_max
            T = np.arange(0.0, horizon, design.model.dt or 1e-3)
            resp = control.step_response(design.model.closed, T=T)
            ax.plot(resp.time, np.ravel(resp.outputs), label="closed loop")
            ax.axhspan(0.98, 1.02, color="tab:green", alpha=0.2, label="2 % band")
            ax.axhline(1.0 + design.spec.overshoot_max, color="tab:red", ls=":", label="overshoot limit")
            ax.axvline(design.spec.settling_time_max, color="tab:red", ls="--", label="settling limit")
            m = design.metrics
            ax.set_title(f"{design.name}: overshoot {100 * m.overshoot:.1f} %, settling {m.settling_time:.3g} s",
                         fontsize=9)
            ax.set_xlabel("time [s]")
            ax.set_ylabel("pitch / pitch_ref [-]" if design.name == "attitude" else "x / x_ref [-]")
            ax.legend(fontsize=7)
        if self.durations:
            axes[0].axvline(self.durations["drop"], color="k", lw=0.8, label="drop duration")
            axes[0].legend(fontsize=7)
        fig.tight_layout()
        return fig

    def plot_closed_loop(self):
        """Touchdown-angle errors and apex drift of the Monte Carlo runs; returns the figure."""
        plt = pyplot()

        fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4))
        tol = math.degrees(self.spec.verification.touchdown_tolerance)
        for r in self.runs:
            ax1.plot(np.arange(r.touchdown_angles.size), np.degrees(r.touchdown_angles), marker=".", label=r.label)
            ax2.plot(np.arange(1, r.apex_x.size + 1), r.apex_x, marker=".", label=r.label)
        for sign in (1, -1):
            ax1.axhline(sign * tol, color="tab:red", ls="--")
        ax1.set_xlabel("hop")
        ax1.set_ylabel("touchdown angle [deg]")
        ax1.set_title(f"touchdown angle (tolerance +-{tol:g} deg)", fontsize=9)
        ax2.set_xlabel("apex")
        ax2.set_ylabel("apex x [m]")
        ax2.set_title("horizontal drift", fontsize=9)
        for ax in (ax1, ax2):
            ax.legend(fontsize=8)
        fig.tight_layout()
        return fig

    def save(self, out_dir: str | Path) -> dict[str, Path]:
        """Write ``control_design.json``, ``gains.json``, ``bode.png``, ``step.png``, ``closed_loop.png``
        (and ``impact_map.json`` / ``.png``) into ``out_dir``, each atomically."""
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        data = self.to_dict()
        paths = {
            "report": atomic_write_json(out / "control_design.json", data),
            "gains": atomic_write_json(out / "gains.json", {
                "kind": "cascade_gains", "version": data["version"], "status": data["status"],
                "gains": data["gains"], "feedforward": data["feedforward"], "robot": data["robot"],
                "spec": data["spec"],
                "optimal_feedforward": None if self.placement is None else {
                    "problem": self.optimal["problem"], "height_m": self.optimal["height_m"],
                    "gains": self.gains.with_placement(self.placement.gains).to_dict()}}),
        }
        for name, make in (("bode", self.plot_bode), ("step", self.plot_step), ("closed_loop", self.plot_closed_loop)):
            paths[name] = atomic_savefig(make(), out / f"{name}.png", dpi=110)
        if self.impact is not None:
            paths.update({f"impact_{k}": v for k, v in self.impact.save(out).items()})
        return paths


def _continuous_loops(robot: Robot, spec: ControlSpec, design: CascadeDesign) -> dict:
    """The tuned loops on continuous-time (Pade) models with the design's other options."""
    cont = dataclasses.replace(design.options, discrete=False)
    return {"attitude": attitude_loop(robot, spec.sensors, design.attitude.gains, cont),
            "position": position_loop(robot, spec.sensors, design.attitude.gains, design.position.gains, design.U1,
                                      vy=spec.design_vy, options=cont)}


def _check_optimal(optimal, robot: Robot) -> None:
    from mhrtrajopt.ocp.solution import OCPSolution

    if not isinstance(optimal, OCPSolution):
        raise TypeError(f"optimal = {type(optimal).__name__} is not allowed: pass a solved hop (OCPSolution), "
                        "e.g. mhrtrajopt.ocp.solve(HopProblem(kind='periodic', ...))")
    problem = optimal.problem
    if problem.kind.value != "periodic":
        raise ValueError(f"optimal: problem {problem.name!r} has kind = {problem.kind.value!r}; only kind = "
                         "'periodic' (a vertical hop that repeats) is allowed")
    if problem.robot != robot:
        differ = [k for k, v in robot.to_dict().items() if problem.robot.to_dict().get(k) != v]
        raise ValueError(f"optimal: problem {problem.name!r} was solved for another robot (fields {differ} differ "
                         "from the robot being tuned); solve it for this robot")


def design_controller(robot: Robot, spec: ControlSpec, *, hops: int | None = None, workers: int = 2,
                      with_impact_map: bool = False, options: LoopOptions | None = None,
                      optimal: "OCPSolution | None" = None) -> ControlDesignReport:
    """Tune, check and verify the cascade controller for ``robot`` to ``spec``.

    Parameters
    ----------
    robot : Robot
    spec : ControlSpec
    hops : int, optional
        Override the Monte Carlo hop count.
    workers : int
        Processes for the Monte Carlo runs (two, four with ``optimal``) and the impact map.
    with_impact_map : bool
        Also compute the impact map (about 5-10 s).
    options : LoopOptions
        Effects in the linear models (default: all on, discrete).
    optimal : OCPSolution, optional
        A solved vertical periodic hop of ``robot``: its thrust schedule is
        also flown as the feed-forward, with and without the touchdown-angle
        feedback designed for it, from the optimum's apex height.

    Raises
    ------
    SpecificationError
        When the specification cannot be met (with the reasons).
    TypeError, ValueError
        When ``optimal`` is not a solved periodic hop of ``robot``.
    """
    if optimal is not None:
        _check_optimal(optimal, robot)
    runtimes = {}
    t0 = time.perf_counter()
    v = spec.verification
    alpha = feedforward_alpha(robot, spec)
    U1 = alpha * robot.weight
    nominal = simulate(robot, ConstantReboundThrust(alpha, robot.weight), v.drop_height, options=FAST_OPTIONS).hops[0]
    durations = {k: float(val) for k, val in nominal.durations.items()}
    runtimes["feedforward"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    design = tune_cascade(robot, spec, U1, options)
    runtimes["tuning"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    continuous = {name: evaluate_loop(model, getattr(spec, name))
                  for name, model in _continuous_loops(robot, spec, design).items()}
    S, R = spec.shaping.levels(robot.thrust_max_per_pair)
    shaping = shaping_analysis(design.attitude, saturation=S, output_range=R, kind=spec.shaping.kind)
    runtimes["checks"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    gains = CascadeGains(design.attitude.gains, design.position.gains)
    ff = ReboundFeedForward(U1)
    factories = {
        "open_loop": lambda: ConstantReboundThrust(alpha, robot.weight),
        "controlled": lambda: ContinuousCascadePD(robot, gains, spec.shaping.linear(), ff),
    }
    maps = {}
    for name, factory in factories.items():
        apex = periodic_apex(robot, factory, v.drop_height)
        maps[name] = return_map(robot, factory, apex)
    runtimes["return_maps"] = time.perf_counter() - t0

    placement, optimal_info = None, None
    poor = gains.scaled(v.poor_gain_scale)
    common = {"hops": hops, "feedforward": ff}
    jobs = [(robot, gains, spec, "tuned", common), (robot, poor, spec, "poor", common)]
    if optimal is not None:
        from mhrtrajopt.ocp.feedforward import OptimalFeedForward

        problem = optimal.problem
        t0 = time.perf_counter()
        opt_ff = OptimalFeedForward(optimal)
        opt_spec = spec.replace(verification=dataclasses.replace(v, drop_height=float(problem.height)))
        placement = tune_placement(robot, gains, opt_spec, opt_ff)
        runtimes["placement"] = time.perf_counter() - t0
        optimal_info = {"problem": problem.name, "twr_cyc": float(optimal.twr_cyc), "height_m": float(problem.height)}
        opt_common = {"hops": hops, "feedforward": opt_ff}
        jobs += [(robot, gains, opt_spec, "optimal_paper", opt_common),
                 (robot, gains.with_placement(placement.gains), opt_spec, "optimal_placement", opt_common)]
    t0 = time.perf_counter()
    runs = run_closed_loops(jobs, workers=workers)
    runtimes["closed_loop"] = time.perf_counter() - t0

    imap = None
    if with_impact_map:
        t0 = time.perf_counter()
        imap = impact_map(robot, tolerance=v.touchdown_tolerance, workers=workers)
        runtimes["impact_map"] = time.perf_counter() - t0
    return ControlDesignReport(robot=robot, spec=spec, alpha_p=float(alpha), design=design, continuous=continuous,
                               shaping=shaping, return_maps=maps, runs=tuple(runs), durations=durations,
                               impact=imap, runtimes=runtimes, placement=placement, optimal=optimal_info)
