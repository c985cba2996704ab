"""Design maps: the equilibrium map (paper's Fig. 2a) and the critical-TWR map over robot size (Fig. 2b).

Each map is one sweep (:func:`mhrtrajopt.sweep.engine.run_sweep`) of a
case kind from :mod:`mhrtrajopt.studies.map_cases`, returned as a
:class:`MapResult` with the sweep, its inputs, a figure and ``save()``
(``<kind>.csv``, ``<kind>.json``, ``<kind>.png``).

* :func:`equilibrium_map`: for each achieved mean rebound thrust-to-weight
  ``alpha_r*`` (C1, thrust over the whole rebound), the stable equilibrium
  height and its cycle-mean ``TWR_cyc``, per robot.
* :func:`critical_map`: over total mass (log) and body-mass fraction, the
  least ``alpha_r*`` that holds 0.25 m and the critical thrust
  ``alpha_r* m_T g``, for robots scaled by
  :func:`~mhrtrajopt.studies.scaling.scale_robot`; with the robot's own point
  and the paper's example of 200 g added to the body or to the leg.

The map kinds are a registry (:data:`MAP_KINDS`, keyed by :class:`MapKind`)
that the ``mhrtrajopt map`` command reads: a new kind (e.g. the optimiser's
``frontier``) is one :class:`MapKind` member and one :class:`MapSpec` entry.

Every case of a map is ``ok``, ``infeasible`` or ``failed``. ``infeasible``
is a physical result that the kind can show (no equilibrium has that
``alpha_r*``; even ``alpha_max`` cannot hold the height), defined per kind in
:attr:`MapSpec.infeasible`; ``failed`` means no result (the command exits 1).
Every grid is checked (:func:`check_grid`: count, range, order, units)
before any case runs.
"""

from __future__ import annotations

import math
import re
import threading
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Mapping, Sequence

import numpy as np

from mhrtrajopt.studies.grids import check_grid, grid_error, named_robots, tidy_grid
from mhrtrajopt.studies.map_kinds import MAP_KINDS, MapKind, MapSpec
from mhrtrajopt.studies.map_result import MapResult
from mhrtrajopt.display import compact_repr
from mhrtrajopt.studies.map_cases import CriticalTWRCase, EquilibriumCase
from mhrtrajopt.sweep.engine import SweepResult, run_sweep
from mhrtrajopt.errors import InvalidInput
from mhrtrajopt.io import atomic_savefig, atomic_write_json, atomic_write_text, pyplot
from mhrtrajopt.plotting import finish, legend_outside, styled
from mhrtrajopt.model.parameters import PRESETS, Robot, resolve_robot
from mhrtrajopt.sim.simulator import SimulationOptions

__all__ = [
    "MapKind", "MapSpec", "MapResult", "EquilibriumMap", "CriticalMap", "MAP_KINDS",
    "equilibrium_map", "critical_map", "run_map", "named_robots", "check_grid", "LongRunWarning",
    "EQUILIBRIUM_ALPHA_RANGE", "CRITICAL_MASS_RANGE", "CRITICAL_FRACTION_RANGE", "LONG_RUN_WARNING",
]

#: The paper's range of ``alpha_r*`` for the equilibrium map [-].
EQUILIBRIUM_ALPHA_RANGE = (0.50, 0.99)
#: The paper's range of total mass for the critical map [kg].
CRITICAL_MASS_RANGE = (0.05, 5.0)
#: The paper's range of body-mass fraction for the critical map [-].
CRITICAL_FRACTION_RANGE = (0.40, 0.95)
#: A map whose estimated run time is above this gets a :class:`LongRunWarning` before it starts [s].
LONG_RUN_WARNING = 1800.0


class LongRunWarning(UserWarning):
    """A map that will take long: its case count and estimated time, given before any case runs."""


# --------------------------------------------------------------------------
# equilibrium map
# --------------------------------------------------------------------------
@dataclass(frozen=True, repr=False)  # the summary of MapResult
class EquilibriumMap(MapResult):
    """Equilibrium heights and ``TWR_cyc`` against ``alpha_r*`` per robot (Fig. 2a)."""

    def robots(self) -> list[str]:
        """Robot names in sweep order."""
        return list(dict.fromkeys(r.inputs["robot"] for r in self.sweep))

    def curve(self, robot: str) -> dict[str, np.ndarray]:
        """Columns of one robot's cases (nan where a case failed).

        Parameters
        ----------
        robot : str
            The robot's name in the map.

        Returns
        -------
        dict of str to numpy.ndarray
            ``alpha_r`` [-], ``height`` [m], ``twr_cyc`` [-], ``alpha_p`` [-] (nan where a case failed), and
            the flags ``stable``, ``ok`` and ``failed``, one entry per case in sweep order.
        """
        recs = [r for r in self.sweep if r.inputs["robot"] == robot]
        get = lambda rec, k: rec.outputs.get(k) if rec.ok else None  # noqa: E731
        col = lambda k: np.array([math.nan if get(r, k) is None else float(get(r, k)) for r in recs])  # noqa: E731
        return {"alpha_r": np.array([r.inputs["alpha_r"] for r in recs]), "height": col("height"),
                "twr_cyc": col("twr_cyc"), "alpha_p": col("alpha_p"),
                "stable": np.array([bool(r.ok and r.outputs.get("stable")) for r in recs]),
                "ok": np.array([r.ok for r in recs]), "failed": np.array([r.failed for r in recs])}

    def summary(self) -> str:
        lines = [super().summary()]
        for name in self.robots():
            c = self.curve(name)
            ok = c["ok"]
            if not ok.any():
                n_failed = int(c["failed"].sum())
                lines.append(f"  {name}: no equilibrium in the range" if not n_failed else
                             f"  {name}: no result ({n_failed} of {ok.size} cases failed)")
                continue
            i0, i1 = int(np.argmax(ok)), int(len(ok) - 1 - np.argmax(ok[::-1]))
            lines.append(
                f"  {name}: alpha_r* {100 * c['alpha_r'][i0]:.4g} % -> h = {c['height'][i0]:.4g} m, TWR_cyc = "
                f"{100 * c['twr_cyc'][i0]:.4g} %; alpha_r* {100 * c['alpha_r'][i1]:.4g} % -> h = "
                f"{c['height'][i1]:.4g} m, TWR_cyc = {100 * c['twr_cyc'][i1]:.4g} % "
                f"({int(ok.sum())}/{ok.size} ok, {int(c['stable'].sum())} stable)"
            )
        return "\n".join(lines)

    @styled
    def figure(self):
        """Equilibrium height and TWR_cyc over alpha_r* per robot (Fig. 2a); returns the figure."""
        import matplotlib.pyplot as plt

        fig, (ax_h, ax_t) = plt.subplots(2, 1, figsize=(9.0, 7.4), sharex=True)
        colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
        for k, name in enumerate(self.robots()):
            c, color = self.curve(name), colors[k % len(colors)]
            x = 100 * c["alpha_r"]
            for ax, y in ((ax_h, c["height"]), (ax_t, 100 * c["twr_cyc"])):
                ax.plot(x, y, "-", color=color, label=name)
                ax.plot(x[c["stable"]], y[c["stable"]], "o", color=color, ms=4)
                unstable = c["ok"] & ~c["stable"]
                ax.plot(x[unstable], y[unstable], "o", mfc="none", color=color, ms=5)
            none = ~c["ok"] & ~c["failed"]
            if none.any():  # one row of crosses per robot along the bottom
                ax_t.plot(x[none], np.full(none.sum(), 2.0 * k), "x", color=color, ms=5,
                          label=f"{name}: no equilibrium")
            if c["failed"].any():
                ax_t.plot(x[c["failed"]], np.full(c["failed"].sum(), 2.0 * k + 1.0), "+", color="0.4", ms=6,
                          label=f"{name}: failed (no result)")
        ax_h.set_yscale("log")
        ax_h.set_ylabel("equilibrium apex height h* [m]")
        ax_t.set_ylabel("cycle-mean thrust-to-weight TWR_cyc [%]")
        ax_t.set_xlabel("mean rebound thrust-to-weight alpha_r* [%] (C1, whole rebound)")
        for ax in (ax_h, ax_t):
            ax.grid(True, which="both", alpha=0.3)
            legend_outside(ax, min_entries=1)
        return finish(fig, title="C1 equilibria: the apex height a constant rebound thrust holds",
                      caption="Filled markers: stable equilibria (a disturbed hop returns to them), open: unstable; "
                              "x along the bottom: no equilibrium at that thrust, +: the case failed (no result).")


def equilibrium_map(
    robots: Mapping[str, Robot] | Sequence[str | Robot] = ("R1", "R2"),
    alpha_r: Sequence[float] | None = None,
    *,
    options: SimulationOptions | None = None,
    ideal_motors: bool = False,
    **sweep_kwargs: Any,
) -> EquilibriumMap:
    """The C1 equilibrium map (paper's Fig. 2a).

    Parameters
    ----------
    robots : mapping of name to Robot, or sequence of presets / TOML paths / Robots
        The robots (default R1 and R2).
    alpha_r : sequence of float, optional
        Achieved mean rebound thrust-to-weight values [-] (default 50 % to 99 % in 1 % steps).
    options : SimulationOptions, optional
        Simulation options (default :data:`~mhrtrajopt.studies.map_cases.EQUILIBRIUM_OPTIONS`).
    ideal_motors : bool
        Set every robot's motor lag to 0 (as the paper's model) when robots are given by name.
    **sweep_kwargs : dict
        ``workers``, ``executor``, ``cache_dir``, ``progress``, ``chunksize`` of
        :func:`~mhrtrajopt.sweep.engine.run_sweep`.

    Returns
    -------
    EquilibriumMap
    """
    robots = dict(robots) if isinstance(robots, Mapping) else named_robots(robots, ("R1", "R2"),
                                                                             ideal_motors=ideal_motors)
    if alpha_r is None:
        lo, hi = EQUILIBRIUM_ALPHA_RANGE
        alpha_r = tidy_grid(np.linspace(lo, hi, int(round((hi - lo) / 0.01)) + 1))
    values = check_grid(alpha_r, "alpha_r", "-", above=0.0, increasing=True)
    kind = EquilibriumCase(robots, options=options)
    cases = [{"robot": name, "alpha_r": a} for name in robots for a in values]
    sweep = run_sweep(cases, kind, **sweep_kwargs)
    inputs = {"robots": {k: r.to_dict() for k, r in robots.items()}, "alpha_r": values,
              "criterion": "C1", "ideal_motors": ideal_motors, "case_kind": kind.params()}
    return EquilibriumMap(kind=MapKind.EQUILIBRIUM.value, sweep=sweep, inputs=inputs)


# --------------------------------------------------------------------------
# critical TWR map
# --------------------------------------------------------------------------
@dataclass(frozen=True, repr=False)  # the summary of MapResult
class CriticalMap(MapResult):
    """Critical ``alpha_r*`` and thrust over total mass and body fraction (Fig. 2b)."""

    def grid(self) -> dict[str, np.ndarray]:
        """Grid columns as ``(n_fraction, n_mass)`` arrays (nan where a case has no result), with the
        boolean masks ``infeasible`` and ``failed``."""
        recs = [r for r in self.sweep if r.inputs["point"] == "grid"]
        masses = sorted({r.inputs["m_total"] for r in recs})
        fractions = sorted({r.inputs["body_fraction"] for r in recs})
        shape = (len(fractions), len(masses))
        out = {k: np.full(shape, math.nan) for k in ("alpha_r", "alpha_p", "thrust_r", "twr_cyc")}
        infeasible, failed = np.zeros(shape, dtype=bool), np.zeros(shape, dtype=bool)
        for r in recs:
            i, j = fractions.index(r.inputs["body_fraction"]), masses.index(r.inputs["m_total"])
            if r.ok:
                for k in out:
                    out[k][i, j] = float(r.outputs[k])
            infeasible[i, j], failed[i, j] = not r.ok and not r.failed, r.failed
        out["m_total"], out["body_fraction"] = np.array(masses), np.array(fractions)
        out["infeasible"], out["failed"] = infeasible, failed
        return out

    def points(self) -> dict[str, Any]:
        """The labelled points (the robot's own and the added-mass examples) by label."""
        return {r.inputs["point"]: r for r in self.sweep if r.inputs["point"] != "grid"}

    def summary(self) -> str:
        lines = [super().summary()]
        for label, r in self.points().items():
            head = f"  {label}: m_T = {r.inputs['m_total']:.4g} kg, m_B/m_T = {100 * r.inputs['body_fraction']:.4g} %"
            if r.ok:
                lines.append(f"{head}: alpha_r*_cr = {100 * r.outputs['alpha_r']:.4g} % (alpha_p = "
                             f"{100 * r.outputs['alpha_p']:.4g} %), F_cr = {r.outputs['thrust_r']:.4g} N, "
                             f"TWR_cyc = {100 * r.outputs['twr_cyc']:.4g} %")
            else:
                lines.append(f"{head}: {r.status.value} ({r.reason})")
        return "\n".join(lines)

    @styled
    def figure(self):
        """Critical alpha_r* and thrust over total mass and body fraction (Fig. 2b); returns the figure."""
        import matplotlib.pyplot as plt

        g = self.grid()
        fig, ax = plt.subplots(figsize=(10.5, 5.8))
        X, Y = np.meshgrid(g["m_total"], 100 * g["body_fraction"])
        if np.isfinite(g["alpha_r"]).sum() >= 4 and min(X.shape) >= 2:
            cs = ax.contour(X, Y, 100 * g["alpha_r"], levels=10, colors="tab:blue", linewidths=1.0)
            ax.clabel(cs, fmt="%.0f %%", fontsize=7)
            finite = g["thrust_r"][np.isfinite(g["thrust_r"])]
            nice = np.array([m * 10.0**e for e in range(-3, 5) for m in (1.0, 2.0, 5.0)])
            levels = nice[(nice > finite.min()) & (nice < finite.max())]  # the thrust spans decades: log steps
            if levels.size:
                ct = ax.contour(X, Y, g["thrust_r"], levels=levels, colors="tab:red", linewidths=0.8,
                                linestyles="--")
                ax.clabel(ct, fmt="%.3g N", fontsize=7)
        none, failed = g["infeasible"], g["failed"]
        if none.any():
            ax.plot(X[none], Y[none], "x", color="0.5", ms=4, label="no steady state (infeasible)")
        if failed.any():
            ax.plot(X[failed], Y[failed], "+", color="tab:purple", ms=6, label="failed (no result)")
        styles = {"robot": "black"}
        for label, r in self.points().items():
            color = styles.get(label, "tab:green" if label.startswith("body") else "tab:red")
            text = f"{label}: {100 * r.outputs['alpha_r']:.3g} %, {r.outputs['thrust_r']:.3g} N" if r.ok else \
                f"{label}: {r.status.value}"
            ax.plot(r.inputs["m_total"], 100 * r.inputs["body_fraction"], "o", color=color, ms=7, mec="white",
                    label=text)
        ax.set_xscale("log")
        ax.set_xlabel("total mass m_T [kg]")
        ax.set_ylabel("body-mass fraction m_B / m_T [%]")
        height = self.inputs.get("height", math.nan)
        ax.set_title(f"critical thrust to hold {height:g} m with C1")
        ax.grid(True, which="both", alpha=0.3)
        ax.plot([], [], color="tab:blue", label="critical alpha_r* [%] (contours)")
        ax.plot([], [], color="tab:red", ls="--", label="critical thrust alpha_r* m_T g [N] (contours)")
        legend_outside(ax)
        return finish(fig, title="Critical rebound thrust over robot size and mass distribution",
                      caption="The critical alpha_r* is the least mean rebound thrust-to-weight that holds the "
                              "height in steady C1 hopping. Points: the robot and its variants (added mass, body "
                              "fraction).")


def critical_map(
    robot: str | Robot = "R1",
    m_total: Sequence[float] | None = None,
    body_fraction: Sequence[float] | None = None,
    *,
    height: float = 0.25,
    added_mass: float = 0.2,
    options: SimulationOptions | None = None,
    ideal_motors: bool = False,
    **sweep_kwargs: Any,
) -> CriticalMap:
    """The critical rebound thrust over robot size (paper's Fig. 2b).

    Parameters
    ----------
    robot : str or Robot
        The robot to scale (preset, TOML path or Robot; default R1).
    m_total : sequence of float, optional
        Total masses [kg] (default 20 log-spaced from 0.05 to 5).
    body_fraction : sequence of float, optional
        Body-mass fractions [-] (default 20 from 0.40 to 0.95).
    height : float
        Apex height to hold [m] (0.25 in the paper).
    added_mass : float
        Mass added to the body or the leg for the example points [kg] (0.2 in the paper).
    options : SimulationOptions, optional
        Simulation options (default :data:`~mhrtrajopt.studies.map_cases.MAP_OPTIONS`).
    ideal_motors : bool
        Set the motor lag to 0 (as the paper's model).
    **sweep_kwargs : dict
        ``workers``, ``executor``, ``cache_dir``, ``progress``, ``chunksize`` of
        :func:`~mhrtrajopt.sweep.engine.run_sweep`.

    Returns
    -------
    CriticalMap
        Grid cases (``point = "grid"``, body fraction outer, mass inner) then
        the points ``robot``, ``body+<g>g`` and ``leg+<g>g``.
    """
    (name, base), = named_robots([robot], ("R1",), ideal_motors=ideal_motors).items()
    masses = check_grid(tidy_grid(np.geomspace(*CRITICAL_MASS_RANGE, 20)) if m_total is None else m_total,
                        "m_total", "kg", above=0.0, increasing=True)
    fractions = check_grid(tidy_grid(np.linspace(*CRITICAL_FRACTION_RANGE, 20)) if body_fraction is None
                           else body_fraction, "body_fraction", "-", above=0.0, below=1.0, increasing=True)
    if not (isinstance(height, (int, float)) and math.isfinite(height) and height > 0):
        raise InvalidInput(f"height = {height!r} m is not allowed: it must be a finite number > 0")
    if not (math.isfinite(added_mass) and added_mass >= 0):
        raise InvalidInput(f"added_mass = {added_mass!r} kg is not allowed: it must be a finite number >= 0")
    cases = [{"point": "grid", "m_total": m, "body_fraction": f} for f in fractions for m in masses]
    m0, mb = base.m_total, base.m_body
    grams = f"{1000 * added_mass:.4g}g"
    cases.append({"point": "robot", "m_total": m0, "body_fraction": base.body_fraction})
    if added_mass > 0:
        cases.append({"point": f"body+{grams}", "m_total": m0 + added_mass,
                      "body_fraction": (mb + added_mass) / (m0 + added_mass)})
        cases.append({"point": f"leg+{grams}", "m_total": m0 + added_mass, "body_fraction": mb / (m0 + added_mass)})
    kind = CriticalTWRCase(base, height=height, options=options)
    sweep = run_sweep(cases, kind, **sweep_kwargs)
    inputs = {"robot_name": name, "robot": base.to_dict(), "height": float(height), "added_mass": float(added_mass),
              "m_total": masses, "body_fraction": fractions, "ideal_motors": ideal_motors,
              "case_kind": kind.params()}
    return CriticalMap(kind=MapKind.CRITICAL.value, sweep=sweep, inputs=inputs)


# --------------------------------------------------------------------------
# registry and the one call the CLI makes
# --------------------------------------------------------------------------
_EQ_GRID = "N (points from 50 to 99 %, N >= 2) or LO:HI:N in percent with 0 < LO < HI < 100 and N >= 2, e.g. 50:99:50"


def _build_equilibrium(robots: Sequence[str], grid: str | None, **kwargs: Any) -> EquilibriumMap:
    alpha = None
    if grid:
        m = re.fullmatch(r"\s*(?:(\d+(?:\.\d*)?):(\d+(?:\.\d*)?):)?(\d+)\s*", grid)
        if not m or int(m.group(3)) < 2:
            raise grid_error("equilibrium", grid, _EQ_GRID)
        if m.group(1):
            lo, hi = float(m.group(1)), float(m.group(2))
            if not 0 < lo < hi < 100:
                raise grid_error("equilibrium", grid, _EQ_GRID)
            if hi <= 1:
                raise grid_error("equilibrium", grid, f"percentages ({lo:g}:{hi:g} % is at most 1 %; "
                                                       f"for alpha_r* = {lo:g} to {hi:g} write "
                                                       f"{100 * lo:g}:{100 * hi:g}:{m.group(3)})")
            lo, hi = lo / 100, hi / 100
        else:
            lo, hi = EQUILIBRIUM_ALPHA_RANGE
        alpha = tidy_grid(np.linspace(lo, hi, int(m.group(3))))
    return equilibrium_map(list(robots), alpha, **kwargs)


def _build_critical(robots: Sequence[str], grid: str | None, **kwargs: Any) -> CriticalMap:
    if len(robots) != 1:
        raise InvalidInput(f"the critical map scales one robot; got {len(robots)}: {', '.join(map(str, robots))}")
    masses = fractions = None
    if grid:
        m = re.fullmatch(r"\s*(\d+)\s*[xX]\s*(\d+)\s*", grid)
        if not m or min(int(m.group(1)), int(m.group(2))) < 2:
            raise grid_error("critical", grid, "NxM with N, M >= 2 (mass points x body-fraction points), e.g. 20x20")
        masses = tidy_grid(np.geomspace(*CRITICAL_MASS_RANGE, int(m.group(1))))
        fractions = tidy_grid(np.linspace(*CRITICAL_FRACTION_RANGE, int(m.group(2))))
    return critical_map(robots[0], masses, fractions, **kwargs)


def _duration(seconds: float) -> str:
    return f"{seconds / 3600:.1f} h" if seconds >= 5400 else f"{seconds / 60:.0f} min"


def _long_run_check(kind: str, spec: MapSpec) -> Callable[[int, int, int], None]:
    """The sweep's ``before_start``: a :class:`LongRunWarning` with the case count and time when it is long."""
    def check(n_cases: int, n_to_run: int, n_workers: int) -> None:
        estimate = n_to_run * spec.seconds_per_case / max(1, n_workers)
        if estimate > LONG_RUN_WARNING:
            warnings.warn(f"the {kind} map has {n_cases} cases, {n_to_run} to compute on {n_workers} worker(s): "
                          f"about {_duration(estimate)} (at roughly {spec.seconds_per_case:g} s per case and "
                          "core); Ctrl-C keeps the finished cases in the cache", LongRunWarning, stacklevel=2)
    return check


def _import_pyplot_in_background() -> None:
    threading.Thread(target=pyplot, name="mhrtrajopt-import-matplotlib", daemon=True).start()


def run_map(kind: "str | MapKind", *, robots: Sequence[str] | None = None, grid: str | None = None,
            ideal_motors: bool = False, out_dir: str | Path | None = None, **sweep_kwargs: Any
            ) -> tuple[MapResult, dict[str, Path]]:
    """Make one map by kind name and write its files (what ``mhrtrajopt map`` calls).

    Parameters
    ----------
    kind : str or MapKind
        A key of :data:`MAP_KINDS`.
    robots : sequence of str, optional
        Presets or robot TOML paths (default: the kind's default robots).
    grid : str, optional
        The kind's grid text (see :attr:`MapSpec.grid_help`).
    ideal_motors : bool
        Motor lag 0 for every robot (the paper's model).
    out_dir : path, optional
        Write ``<kind>.csv``, ``.json`` and ``.png`` there.
    **sweep_kwargs : dict
        ``workers``, ``executor``, ``cache_dir``, ``progress``, ``chunksize``, ``retry_failed`` of
        :func:`~mhrtrajopt.sweep.engine.run_sweep`.

    Returns
    -------
    (MapResult, dict of Path)
        The map and the files written (empty without ``out_dir``). Each case's
        status is ``ok``, ``infeasible`` (a result: see
        :attr:`MapSpec.infeasible`) or ``failed``.

    Raises
    ------
    InvalidInput
        A bad kind, robot or grid, before any case runs.
    KeyboardInterrupt
        On Ctrl-C, once the workers are stopped; the finished cases are in
        the cache, nothing is written to ``out_dir``.

    Warns
    -----
    LongRunWarning
        Before a map estimated to take more than :data:`LONG_RUN_WARNING` starts.
    """
    name = MapKind.parse(kind).value
    spec = MAP_KINDS[name]
    sweep_kwargs.setdefault("before_start", _long_run_check(name, spec))
    if out_dir is not None:  # the figure's matplotlib (about 0.45 s of imports) loads while the workers run cases
        sweep_kwargs.setdefault("while_running", _import_pyplot_in_background)
    result = spec.build(list(robots) if robots else list(spec.default_robots), grid, ideal_motors=ideal_motors,
                        **sweep_kwargs)
    paths = result.save(out_dir) if out_dir is not None else {}
    return result, paths
