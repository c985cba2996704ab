"""Design maps: the equilibrium map (paper's Fig. 2a) and the critical-TWR map over robot size (Fig. 2b).

Each map is one sweep (:func:`mhrtrajopt.analysis.sweep.run_sweep`) of a
case kind from :mod:`mhrtrajopt.analysis.map_cases`, returned as a
:class:`MapResult` with the sweep, its inputs, a figure and ``save()``
(``<kind>.csv``, ``<kind>.json``, ``<kind>.png``).

* :func:`equilibrium_map`: for each achieved mean rebound thrust-to-weight
  ``alpha_r*`` (C1, thrust over the whole rebound), the stable equilibrium
  height and its cycle-mean ``TWR_cyc``, per robot.
* :func:`critical_map`: over total mass (log) and body-mass fraction, the
  least ``alpha_r*`` that holds 0.25 m and the critical thrust
  ``alpha_r* m_T g``, for robots scaled by
  :func:`~mhrtrajopt.analysis.scaling.scale_robot`; with the robot's own point
  and the paper's example of 200 g added to the body or to the leg.

The map kinds are a registry (:data:`MAP_KINDS`, keyed by :class:`MapKind`)
that the ``mhrtrajopt map`` command reads: a new kind (e.g. the optimiser's
``frontier``) is one :class:`MapKind` member and one :class:`MapSpec` entry.
"""

from __future__ import annotations

import enum
import math
import re
import types
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Mapping, Sequence

import numpy as np

from mhrtrajopt.options import parse_choice
from mhrtrajopt.analysis.map_cases import CriticalTWRCase, EquilibriumCase
from mhrtrajopt.analysis.sweep import SweepResult, run_sweep
from mhrtrajopt.io import atomic_savefig, atomic_write_json, atomic_write_text
from mhrtrajopt.model.parameters import PRESETS, Robot, resolve_robot
from mhrtrajopt.sim.simulator import SimulationOptions

__all__ = [
    "MapKind", "MapSpec", "MapResult", "EquilibriumMap", "CriticalMap", "MAP_KINDS",
    "equilibrium_map", "critical_map", "run_map", "named_robots",
    "EQUILIBRIUM_ALPHA_RANGE", "CRITICAL_MASS_RANGE", "CRITICAL_FRACTION_RANGE",
]

#: The paper's range of ``alpha_r*`` for the equilibrium map [-].
EQUILIBRIUM_ALPHA_RANGE = (0.50, 0.99)
#: The paper's range of total mass for the critical map [kg].
CRITICAL_MASS_RANGE = (0.05, 5.0)
#: The paper's range of body-mass fraction for the critical map [-].
CRITICAL_FRACTION_RANGE = (0.40, 0.95)


class MapKind(str, enum.Enum):
    """The design maps ``mhrtrajopt map`` can make."""

    EQUILIBRIUM = "equilibrium"
    CRITICAL = "critical"
    FRONTIER = "frontier"

    @classmethod
    def parse(cls, value: "str | MapKind") -> "MapKind":
        """The kind named ``value``; an error lists the valid names."""
        return parse_choice(cls, value, "unknown map kind", "valid kinds")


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

    def figure(self):  # pragma: no cover - overridden
        """The map's figure (a matplotlib Figure)."""
        raise NotImplementedError

    def summary(self) -> str:
        """A few lines for the terminal."""
        s = self.sweep
        return f"{self.kind}: {len(s)} cases, {s.n_ok} ok, {s.n_failed} failed, {s.n_cached} from the cache"

    def metadata(self) -> dict[str, Any]:
        """Inputs and provenance (no per-case data)."""
        return {"map": self.kind, "inputs": dict(self.inputs), "summary": self.summary().splitlines(),
                "sweep": self.sweep.metadata()}

    def save(self, out_dir: str | Path) -> dict[str, Path]:
        """Write ``<kind>.csv``, ``<kind>.json`` and ``<kind>.png`` atomically into ``out_dir``."""
        out = Path(out_dir)
        paths = {"csv": atomic_write_text(out / f"{self.kind}.csv", self.sweep.to_csv())}
        paths["json"] = atomic_write_json(out / f"{self.kind}.json", self.metadata())
        paths["png"] = atomic_savefig(self.figure(), out / f"{self.kind}.png", dpi=130)
        return paths


# --------------------------------------------------------------------------
# equilibrium map
# --------------------------------------------------------------------------
@dataclass(frozen=True)
class EquilibriumMap(MapResult):
    """Equilibrium heights and ``TWR_cyc`` against ``alpha_r*`` per robot (Fig. 2a)."""

    def robots(self) -> list[str]:
        """Robot names in sweep order."""
        return list(dict.fromkeys(r.inputs["robot"] for r in self.sweep))

    def curve(self, robot: str) -> dict[str, np.ndarray]:
        """Columns of one robot's cases (nan where a case failed)."""
        recs = [r for r in self.sweep if r.inputs["robot"] == robot]
        get = lambda rec, k: rec.outputs.get(k) if rec.ok else None  # noqa: E731
        col = lambda k: np.array([math.nan if get(r, k) is None else float(get(r, k)) for r in recs])  # noqa: E731
        return {"alpha_r": np.array([r.inputs["alpha_r"] for r in recs]), "height": col("height"),
                "twr_cyc": col("twr_cyc"), "alpha_p": col("alpha_p"),
                "stable": np.array([bool(r.ok and r.outputs.get("stable")) for r in recs]),
                "ok": np.array([r.ok for r in recs])}

    def summary(self) -> str:
        lines = [super().summary()]
        for name in self.robots():
            c = self.curve(name)
            ok = c["ok"]
            if not ok.any():
                lines.append(f"  {name}: no equilibrium in the range")
                continue
            i0, i1 = int(np.argmax(ok)), int(len(ok) - 1 - np.argmax(ok[::-1]))
            lines.append(
                f"  {name}: alpha_r* {100 * c['alpha_r'][i0]:.4g} % -> h = {c['height'][i0]:.4g} m, TWR_cyc = "
                f"{100 * c['twr_cyc'][i0]:.4g} %; alpha_r* {100 * c['alpha_r'][i1]:.4g} % -> h = "
                f"{c['height'][i1]:.4g} m, TWR_cyc = {100 * c['twr_cyc'][i1]:.4g} % "
                f"({int(ok.sum())}/{ok.size} ok, {int(c['stable'].sum())} stable)"
            )
        return "\n".join(lines)

    def figure(self):
        import matplotlib.pyplot as plt

        fig, (ax_h, ax_t) = plt.subplots(2, 1, figsize=(7.0, 7.0), sharex=True, constrained_layout=True)
        colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
        for k, name in enumerate(self.robots()):
            c, color = self.curve(name), colors[k % len(colors)]
            x = 100 * c["alpha_r"]
            for ax, y in ((ax_h, c["height"]), (ax_t, 100 * c["twr_cyc"])):
                ax.plot(x, y, "-", color=color, label=name)
                ax.plot(x[c["stable"]], y[c["stable"]], "o", color=color, ms=4)
                unstable = c["ok"] & ~c["stable"]
                ax.plot(x[unstable], y[unstable], "o", mfc="none", color=color, ms=5)
            failed = ~c["ok"]
            if failed.any():  # one row of crosses per robot along the bottom
                ax_t.plot(x[failed], np.full(failed.sum(), 2.0 * k), "x", color=color, ms=5,
                          label=f"{name}: no equilibrium")
        ax_h.set_yscale("log")
        ax_h.set_ylabel("equilibrium apex height h* [m]")
        ax_t.set_ylabel("cycle-mean thrust-to-weight TWR_cyc [%]")
        ax_t.set_xlabel("mean rebound thrust-to-weight alpha_r* [%] (C1, whole rebound)")
        ax_h.set_title("C1 equilibria (filled: stable, open: unstable; x: no equilibrium)")
        for ax in (ax_h, ax_t):
            ax.grid(True, which="both", alpha=0.3)
            ax.legend(loc="upper left")
        return fig


def _tidy(values: np.ndarray) -> list[float]:
    """Grid values rounded to 12 significant digits (0.5, not 0.49999999999999994, in the files)."""
    return [float(f"{v:.12g}") for v in values]


def named_robots(specs: Sequence[str | Robot] | None, default: Sequence[str], *,
                 ideal_motors: bool = False) -> dict[str, Robot]:
    """Robots by name from presets, TOML paths or Robot objects.

    A preset keeps its name, a file its stem, a Robot ``robotN``. With
    ``ideal_motors`` every robot gets ``tau_motor = 0`` (the paper's model) and
    its name the suffix ``-ideal``.
    """
    out: dict[str, Robot] = {}
    for i, spec in enumerate(specs if specs else default):
        robot = resolve_robot(spec)
        if isinstance(spec, Robot):
            name = f"robot{i + 1}"
        elif str(spec).upper() in PRESETS:
            name = str(spec).upper()
        else:
            name = Path(str(spec)).stem
        if ideal_motors:
            robot, name = robot.replace(tau_motor=0.0), f"{name}-ideal"
        if name in out:
            raise ValueError(f"robot name {name!r} is given twice; give each robot once")
        out[name] = robot
    return out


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
        Simulation options (default :data:`~mhrtrajopt.analysis.map_cases.EQUILIBRIUM_OPTIONS`).
    ideal_motors : bool
        Set every robot's motor lag to 0 (as the paper's model) when robots are given by name.
    **sweep_kwargs
        ``workers``, ``executor``, ``cache_dir``, ``progress``, ``chunksize`` of
        :func:`~mhrtrajopt.analysis.sweep.run_sweep`.

    Returns
    -------
    EquilibriumMap
    """
    robots = dict(robots) if isinstance(robots, Mapping) else named_robots(robots, ("R1", "R2"),
                                                                             ideal_motors=ideal_motors)
    if alpha_r is None:
        lo, hi = EQUILIBRIUM_ALPHA_RANGE
        alpha_r = _tidy(np.linspace(lo, hi, int(round((hi - lo) / 0.01)) + 1))
    values = [float(a) for a in alpha_r]
    for a in values:
        if not (math.isfinite(a) and a > 0):
            raise ValueError(f"alpha_r = {a!r} is not allowed: each value must be a finite number > 0")
    kind = EquilibriumCase(robots, options=options)
    cases = [{"robot": name, "alpha_r": a} for name in robots for a in values]
    sweep = run_sweep(cases, kind, **sweep_kwargs)
    inputs = {"robots": {k: r.to_dict() for k, r in robots.items()}, "alpha_r": values,
              "criterion": "C1", "ideal_motors": ideal_motors, "case_kind": kind.params()}
    return EquilibriumMap(kind=MapKind.EQUILIBRIUM.value, sweep=sweep, inputs=inputs)


# --------------------------------------------------------------------------
# critical TWR map
# --------------------------------------------------------------------------
@dataclass(frozen=True)
class CriticalMap(MapResult):
    """Critical ``alpha_r*`` and thrust over total mass and body fraction (Fig. 2b)."""

    def grid(self) -> dict[str, np.ndarray]:
        """Grid columns as ``(n_fraction, n_mass)`` arrays (nan where a case failed)."""
        recs = [r for r in self.sweep if r.inputs["point"] == "grid"]
        masses = sorted({r.inputs["m_total"] for r in recs})
        fractions = sorted({r.inputs["body_fraction"] for r in recs})
        shape = (len(fractions), len(masses))
        out = {k: np.full(shape, math.nan) for k in ("alpha_r", "alpha_p", "thrust_r", "twr_cyc")}
        for r in recs:
            i, j = fractions.index(r.inputs["body_fraction"]), masses.index(r.inputs["m_total"])
            if r.ok:
                for k in out:
                    out[k][i, j] = float(r.outputs[k])
        out["m_total"], out["body_fraction"] = np.array(masses), np.array(fractions)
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
                lines.append(f"{head}: failed ({r.reason})")
        return "\n".join(lines)

    def figure(self):
        import matplotlib.pyplot as plt

        g = self.grid()
        fig, ax = plt.subplots(figsize=(7.5, 5.5), constrained_layout=True)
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
        failed = ~np.isfinite(g["alpha_r"])
        if failed.any():
            ax.plot(X[failed], Y[failed], "x", color="0.5", ms=4, label="no steady state")
        styles = {"robot": "black"}
        for label, r in self.points().items():
            color = styles.get(label, "tab:green" if label.startswith("body") else "tab:red")
            text = f"{label}: {100 * r.outputs['alpha_r']:.3g} %, {r.outputs['thrust_r']:.3g} N" if r.ok else \
                f"{label}: failed"
            ax.plot(r.inputs["m_total"], 100 * r.inputs["body_fraction"], "o", color=color, ms=7, mec="white",
                    label=text)
        ax.set_xscale("log")
        ax.set_xlabel("total mass m_T [kg]")
        ax.set_ylabel("body-mass fraction m_B / m_T [%]")
        height = self.inputs.get("height", math.nan)
        ax.set_title(f"critical alpha_r* [%] (blue) and thrust alpha_r* m_T g [N] (red) to hold {height:g} m (C1)")
        ax.legend(loc="lower right", fontsize=8)
        ax.grid(True, which="both", alpha=0.3)
        return fig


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
        Simulation options (default :data:`~mhrtrajopt.analysis.map_cases.MAP_OPTIONS`).
    ideal_motors : bool
        Set the motor lag to 0 (as the paper's model).
    **sweep_kwargs
        ``workers``, ``executor``, ``cache_dir``, ``progress``, ``chunksize`` of
        :func:`~mhrtrajopt.analysis.sweep.run_sweep`.

    Returns
    -------
    CriticalMap
        Grid cases (``point = "grid"``, body fraction outer, mass inner) then
        the points ``robot``, ``body+<g>g`` and ``leg+<g>g``.
    """
    (name, base), = named_robots([robot], ("R1",), ideal_motors=ideal_motors).items()
    masses = [float(m) for m in (_tidy(np.geomspace(*CRITICAL_MASS_RANGE, 20)) if m_total is None else m_total)]
    fractions = [float(f) for f in (_tidy(np.linspace(*CRITICAL_FRACTION_RANGE, 20)) if body_fraction is None
                                    else body_fraction)]
    if not (math.isfinite(added_mass) and added_mass >= 0):
        raise ValueError(f"added_mass = {added_mass!r} kg is not allowed: it must be a finite number >= 0")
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
@dataclass(frozen=True)
class MapSpec:
    """One map kind for ``mhrtrajopt map``.

    Attributes
    ----------
    help : str
        One line for ``--help``.
    grid_help : str
        What ``--grid`` means for this kind.
    default_robots : tuple of str
        Robots when ``--robot`` is not given.
    build : callable
        ``build(robots, grid, ideal_motors=..., **sweep_kwargs) -> MapResult``
        with ``robots`` a list of robot specs and ``grid`` the ``--grid`` text or None.
    """

    help: str
    grid_help: str
    default_robots: tuple[str, ...]
    build: Callable[..., MapResult]


def _grid_error(kind: str, text: str, expected: str) -> ValueError:
    return ValueError(f"--grid {text!r} is not valid for the {kind} map: expected {expected}")


def _build_equilibrium(robots: Sequence[str], grid: str | None, **kwargs: Any) -> EquilibriumMap:
    alpha = None
    if grid:
        m = re.fullmatch(r"\s*(?:(\d+(?:\.\d*)?):(\d+(?:\.\d*)?):)?(\d+)\s*", grid)
        if not m or int(m.group(3)) < 1:
            raise _grid_error("equilibrium", grid, "N (points from 50 to 99 %) or LO:HI:N in percent, e.g. 50:99:50")
        lo, hi = (float(m.group(1)) / 100, float(m.group(2)) / 100) if m.group(1) else EQUILIBRIUM_ALPHA_RANGE
        alpha = _tidy(np.linspace(lo, hi, int(m.group(3))))
    return equilibrium_map(list(robots), alpha, **kwargs)


def _build_critical(robots: Sequence[str], grid: str | None, **kwargs: Any) -> CriticalMap:
    if len(robots) != 1:
        raise ValueError(f"the critical map scales one robot; got {len(robots)}: {', '.join(map(str, robots))}")
    masses = fractions = None
    if grid:
        m = re.fullmatch(r"\s*(\d+)\s*[xX]\s*(\d+)\s*", grid)
        if not m or min(int(m.group(1)), int(m.group(2))) < 2:
            raise _grid_error("critical", grid, "NxM with N, M >= 2 (mass points x body-fraction points), e.g. 20x20")
        masses = _tidy(np.geomspace(*CRITICAL_MASS_RANGE, int(m.group(1))))
        fractions = _tidy(np.linspace(*CRITICAL_FRACTION_RANGE, int(m.group(2))))
    return critical_map(robots[0], masses, fractions, **kwargs)


def _build_frontier(robots: Sequence[str], grid: str | None, **kwargs: Any):
    from mhrtrajopt.analysis.frontier import FRONTIER_ALPHAS, FRONTIER_HEIGHTS, frontier_map

    if len(robots) != 1:
        raise ValueError(f"the frontier is made for one robot; got {len(robots)}: {', '.join(map(str, robots))}")
    if kwargs.pop("ideal_motors", False):
        raise ValueError("the frontier uses the optimiser's motor-lag model; --ideal-motors is not supported for it")
    heights, alphas = FRONTIER_HEIGHTS, FRONTIER_ALPHAS
    if grid:
        m = re.fullmatch(r"\s*([\d.,\s]+)/([\d.,\s]+)\s*", grid)
        try:
            heights = [float(v) for v in m.group(1).split(",") if v.strip()]
            alphas = [float(v) / 100 for v in m.group(2).split(",") if v.strip()]
        except (AttributeError, ValueError):
            raise _grid_error("frontier", grid, "HEIGHTS/ALPHAS: heights in m and thrust limits in %, "
                                                "e.g. 0.5,1,2,4,8/100,150,400") from None
        if not heights or not alphas or min(heights) <= 0 or min(alphas) <= 0:
            raise _grid_error("frontier", grid, "positive heights [m] and thrust limits [%]")
    return frontier_map(robots[0], heights, alphas, **kwargs)


#: The map kinds by name (read-only).
MAP_KINDS: Mapping[str, MapSpec] = types.MappingProxyType({
    MapKind.EQUILIBRIUM.value: MapSpec(
        help="C1 equilibrium height and TWR_cyc against alpha_r* (paper Fig. 2a)",
        grid_help="N alpha_r* points from 50 to 99 %, or LO:HI:N in percent (default 50 points)",
        default_robots=("R1", "R2"), build=_build_equilibrium),
    MapKind.CRITICAL.value: MapSpec(
        help="critical alpha_r* and thrust to hold 0.25 m over total mass and body fraction (paper Fig. 2b)",
        grid_help="NxM: N total masses (log, 0.05-5 kg) x M body fractions (40-95 %) (default 20x20)",
        default_robots=("R1",), build=_build_critical),
    MapKind.FRONTIER.value: MapSpec(
        help="optimal TWR_cyc over height for several thrust limits beside the best prescribed strategy",
        grid_help="HEIGHTS/ALPHAS in m and %, e.g. 0.5,1,2,4,8/100,150,400 (default 0.5-8 m x 100-400 %)",
        default_robots=("R1",), build=_build_frontier),
})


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
    **sweep_kwargs
        ``workers``, ``executor``, ``cache_dir``, ``progress``, ``chunksize``.

    Returns
    -------
    (MapResult, dict of Path)
        The map and the files written (empty without ``out_dir``).
    """
    spec = MAP_KINDS[MapKind.parse(kind).value]
    result = spec.build(list(robots) if robots else list(spec.default_robots), grid, ideal_motors=ideal_motors,
                        **sweep_kwargs)
    paths = result.save(out_dir) if out_dir is not None else {}
    return result, paths
