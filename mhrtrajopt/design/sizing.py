"""Per-robot design analysis: the design formulas applied to a robot, plus the strokes the model reaches.

:func:`design_analysis` combines the closed-form formulas of
:mod:`mhrtrajopt.design.leg`, :mod:`mhrtrajopt.design.impact` and
:mod:`mhrtrajopt.design.storage` with a robot's parameters and with the
event-detecting simulator:

* **leg**: Euler buckling load of the leg tube, its scaling with outer
  diameter, wall thickness and length (``R_CBF``) and the tube mass scaling
  (``R_m``), the equal-mass trade (thinner wall, wider tube), and the tube's
  share of the robot mass;
* **touchdown loads**: touchdown speed over drop height with the robot's
  quadratic drag and its terminal velocity, the peak leg deceleration and
  force for the chosen foot compression, and the safety factor against
  buckling, from small drops up to terminal velocity;
* **energy storage**: band energy and force over stroke with the pre-stretch,
  the band strain (from a band rest length), the specific energy of the band
  material against a helical steel spring, and of the whole robot;
* **strokes per hop height**: a passive drop from each hop height, simulated
  with :class:`~mhrtrajopt.sim.inputs.SimulationOptions` ``(stop_on_violation=False)``
  so that stroke-limit and foot-unloading flags are recorded but the stance
  still runs; the peak stroke of the stance phase, the band energy stored
  there (the model's own band term, :func:`~mhrtrajopt.model.hopper.hopper_model`
  ``.locomotion_energy``), the band force and body load, the peak ground
  force, the simulated touchdown speed and the leg load and safety factor it
  gives.

The result (:class:`DesignReport`) carries its inputs (robot, tube, foot
compression, band rest length, version) and writes JSON, CSV and PNG files
(:meth:`DesignReport.save`, implemented in :mod:`mhrtrajopt.design.output`).

The band rest length is not published. By default it is chosen so that the
band reaches the paper's design strain (2.1) at the robot's stroke limit
``r_max``: the toolbox treats ``r_max`` as the stroke where the bands reach
their working strain. Pass ``band_rest_length`` to use a measured value.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from mhrtrajopt.display import compact_repr
from mhrtrajopt.io import to_jsonable
from mhrtrajopt.design.impact import (
    drop_height_for_speed,
    peak_leg_deceleration,
    peak_leg_force,
    touchdown_speed,
)
from mhrtrajopt.design.leg import (
    LegTube,
    buckling_ratio,
    equal_mass_thickness_factor,
    mass_ratio,
)
from mhrtrajopt.design.storage import (
    ELASTOMER_BAND,
    STEEL_HELICAL_SPRING,
    StorageMaterial,
    band_energy,
    band_force,
    band_mass_for,
    robot_specific_energy,
    specific_energy_ratio,
    steel_spring_mass_for,
)
from mhrtrajopt.design.tables import (
    LegNumbers,
    LoadCurve,
    LoadNumbers,
    ScalingRow,
    StorageCurve,
    StorageNumbers,
    TouchdownPoint,
)
from mhrtrajopt.model.parameters import Robot, resolve_robot
from mhrtrajopt.sim.simulator import SimulationOptions

__all__ = [
    "DEFAULT_HOP_HEIGHTS",
    "DEFAULT_FOOT_COMPRESSION",
    "REFERENCE_TOUCHDOWN_SPEED",
    "REFERENCE_HOP_HEIGHT",
    "SCALING_FACTORS",
    "DESIGN_OPTIONS",
    "StrokePoint",
    "DesignReport",
    "design_analysis",
    "strokes_by_hop_height",
    "default_band_rest_length",
]

#: Hop heights of the stroke table [m]: 0.5-8 m as in the paper's studies, up
#: to its maximum hop height 30.7 m.
DEFAULT_HOP_HEIGHTS: tuple[float, ...] = (0.5, 1.0, 2.0, 3.0, 4.0, 6.0, 8.0, 12.0, 16.0, 20.0, 30.7)
#: Peak foot-contact compression of the paper's load example [m].
DEFAULT_FOOT_COMPRESSION = 0.005
#: Touchdown speed of the paper's load example ("corresponding to a 4-meter hop") [m/s].
REFERENCE_TOUCHDOWN_SPEED = 7.5
#: Hop height at which the stored energy and the robot's specific energy are quoted [m] (the paper's 4 m).
REFERENCE_HOP_HEIGHT = 4.0
#: Scale factors of the scaling table [-] (the paper quotes 1.25, 1.5 and 2 on the outer diameter).
SCALING_FACTORS: tuple[float, ...] = (1.0, 1.25, 1.5, 2.0)
#: Simulation options of the passive drops: violations recorded (the stance still runs to its end),
#: 0.1 ms samples (the peak stroke is read from the samples: error below 1e-5 m), long phases allowed.
DESIGN_OPTIONS = SimulationOptions(stop_on_violation=False, output_dt=1e-4, max_phase_time=60.0)
#: Drop heights of the load curves run up to the height reaching this fraction of terminal velocity [-].
_TERMINAL_FRACTION = 0.999


def default_band_rest_length(robot: Robot, material: StorageMaterial = ELASTOMER_BAND) -> float:
    """Band rest length that puts the design strain at the stroke limit, ``(r_sp + r_max) / eps_d`` [m].

    Parameters
    ----------
    robot : Robot
        Robot (its ``r_prestretch`` and ``r_max`` [m]).
    material : StorageMaterial
        Band material (its ``design_strain`` [-]).
    """
    if material.design_strain is None:
        raise ValueError(f"material {material.name!r} has no design_strain; give band_rest_length explicitly")
    return (robot.r_prestretch + robot.r_max) / material.design_strain


@dataclass(frozen=True)
class StrokePoint:
    """What a passive drop from one hop height does to the leg and the bands.

    Attributes
    ----------
    hop_height : float
        Apex foot clearance of the drop [m].
    peak_stroke : float
        Largest band stretch ``r`` in the stance phase [m].
    stored_energy : float
        Band energy beyond the pre-stretch at the peak stroke (the model's band term) [J].
    band_force : float
        Band tension at the peak stroke, ``K_s (r_sp + r)`` [N].
    body_load_g : float
        Band force over the body weight ``m_B g`` (the paper's "body acceleration") [g].
    peak_ground_force : float
        Largest vertical ground reaction in stance (simulator) [N].
    band_strain : float
        Band strain at the peak stroke, ``(r_sp + r) / L0`` [-].
    touchdown_speed : float
        Centre-of-mass speed at touchdown (simulator) [m/s].
    leg_deceleration_g : float
        Peak leg deceleration at that speed for the foot compression [g].
    leg_force : float
        Peak axial leg force at that speed [N].
    safety_factor : float
        Critical buckling load over the leg force [-].
    stroke_limit_exceeded : bool
        ``peak_stroke > r_max``.
    violations : tuple of str
        Violation kinds the simulator recorded in the hop.
    rebound_height : float or None
        Apex height after the hop [m] (None when the hop did not complete).
    failure : str or None
        The violation that ended the hop (e.g. the foot unloading just before liftoff).
    """

    hop_height: float
    peak_stroke: float
    stored_energy: float
    band_force: float
    body_load_g: float
    peak_ground_force: float
    band_strain: float
    touchdown_speed: float
    leg_deceleration_g: float
    leg_force: float
    safety_factor: float
    stroke_limit_exceeded: bool
    violations: tuple[str, ...]
    rebound_height: float | None
    failure: str | None

    __repr__ = compact_repr

    def to_dict(self) -> dict[str, Any]:
        """Fields with units in the keys (a row of ``design_strokes.csv``; inf and nan as None).

        Returns
        -------
        dict of str to Any
        """
        return to_jsonable({
            "hop_height_m": self.hop_height, "peak_stroke_m": self.peak_stroke, "stored_energy_J": self.stored_energy,
            "band_force_N": self.band_force, "body_load_g": self.body_load_g,
            "peak_ground_force_N": self.peak_ground_force, "band_strain": self.band_strain,
            "touchdown_speed_m_s": self.touchdown_speed, "leg_deceleration_g": self.leg_deceleration_g,
            "leg_force_N": self.leg_force, "safety_factor": self.safety_factor,
            "stroke_limit_exceeded": self.stroke_limit_exceeded, "violations": ";".join(self.violations),
            "rebound_height_m": self.rebound_height, "failure": self.failure,
        })


def _check_positive(name: str, value: Any, unit: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
        raise TypeError(f"{name} must be a number [{unit}], got {value!r}")
    value = float(value)
    if not (math.isfinite(value) and value > 0.0):
        raise ValueError(f"{name} = {value:g} {unit} is not allowed; it must be finite and > 0")
    return value


def _band_term(robot: Robot, stroke: float) -> float:
    """Band energy beyond the pre-stretch at ``stroke`` from the model's locomotion energy [J].

    ``LE(q, 0)`` at the same centre-of-mass height with stroke ``r`` and with ``r = 0``
    differ only by the band term (kinetic energy zero, same potential energy).
    """
    from mhrtrajopt.model.hopper import hopper_model

    le = hopper_model().locomotion_energy
    p = robot.to_vector()
    y = robot.l_f0
    zero = np.zeros(4)
    return float(le(np.array([0.0, y, stroke, 0.0]), zero, p)) - float(le(np.array([0.0, y, 0.0, 0.0]), zero, p))


def strokes_by_hop_height(robot: Robot, hop_heights: Sequence[float] = DEFAULT_HOP_HEIGHTS, *,
                          tube: LegTube | None = None, foot_compression: float = DEFAULT_FOOT_COMPRESSION,
                          band_rest_length: float | None = None,
                          options: SimulationOptions = DESIGN_OPTIONS) -> tuple[StrokePoint, ...]:
    """Simulate a passive drop from each hop height and read the stance stroke and the loads.

    Parameters
    ----------
    robot : Robot
        Robot parameters.
    hop_heights : sequence of float
        Apex foot clearances to drop from [m], each > 0.
    tube : LegTube, optional
        Leg tube for the safety factor (default :class:`LegTube`, the paper's R1 tube).
    foot_compression : float
        Peak foot-contact compression [m], > 0.
    band_rest_length : float, optional
        Unstretched band length for the strain [m] (default :func:`default_band_rest_length`).
    options : SimulationOptions
        Simulator options; ``stop_on_violation`` must be False so the stance runs through a
        stroke-limit violation.

    Returns
    -------
    tuple of StrokePoint
        One per height, in the order given.
    """
    from mhrtrajopt.sim.policy import NoThrust
    from mhrtrajopt.sim.simulator import simulate

    tube = tube if tube is not None else LegTube()
    x = _check_positive("foot_compression", foot_compression, "m")
    L0 = default_band_rest_length(robot) if band_rest_length is None else _check_positive(
        "band_rest_length", band_rest_length, "m")
    if options.stop_on_violation or not options.store_time_series:
        raise ValueError("options must have stop_on_violation=False and store_time_series=True: the peak stroke "
                         "is read from the stance samples, also past the stroke limit")
    heights = [_check_positive("hop_height", h, "m") for h in hop_heights]
    if not heights:
        raise ValueError("hop_heights is empty; give at least one hop height [m]")
    p_cr = tube.critical_buckling_load
    points = []
    for h in heights:
        hop = simulate(robot, NoThrust(), h, hops=1, options=options).hops[0]
        stance = [ph for ph in hop.phases if ph.phase == "stance"]
        if not stance:
            raise ValueError(f"the passive drop from {h:g} m has no stance phase (failure: {hop.failure}); "
                             "cannot read the stroke")
        st = stance[0]
        r_peak = float(np.max(st.r))
        v_td = float(hop.info["touchdown_speed"])
        f_leg = float(peak_leg_force(robot.m_leg, v_td, x))
        f_band = float(band_force(robot.k_spring, robot.r_prestretch, r_peak))
        points.append(StrokePoint(
            hop_height=h, peak_stroke=r_peak, stored_energy=_band_term(robot, r_peak), band_force=f_band,
            body_load_g=f_band / (robot.m_body * robot.g),
            peak_ground_force=float(np.max(st.Fy)) if st.Fy is not None else math.nan,
            band_strain=(robot.r_prestretch + r_peak) / L0, touchdown_speed=v_td,
            leg_deceleration_g=float(peak_leg_deceleration(v_td, x)) / robot.g, leg_force=f_leg,
            safety_factor=p_cr / f_leg if f_leg > 0 else math.inf,
            stroke_limit_exceeded=r_peak > robot.r_max,
            violations=tuple(sorted({v.kind for v in hop.violations})),
            rebound_height=hop.h_r, failure=hop.failure,
        ))
    return tuple(points)


@dataclass(frozen=True)
class DesignReport:
    """Design numbers of one robot (see :func:`design_analysis`), with their inputs.

    Attributes
    ----------
    robot : Robot
    robot_label : str
    tube : LegTube
    foot_compression : float
        [m].
    band_rest_length : float
        Unstretched band length used for strains [m].
    band_rest_length_source : str
        Where it comes from.
    leg : LegNumbers
        Buckling load [N], section properties [m^2, m^4], tube mass [kg] and mass fraction [-].
    scaling : tuple of ScalingRow
        Rows of the scaling table: ``gamma_od, gamma_t, gamma_l`` [-], ``R_CBF``, ``R_m`` [-],
        ``P_cr`` [N], tube mass [kg], ``kind`` (diameter, thickness, length, equal-mass).
    loads : LoadNumbers
        Terminal velocity [m/s]; loads at the reference speed and at terminal velocity
        (deceleration [g], force [N], safety factor [-]); curves over drop height.
    storage : StorageNumbers
        Specific energies [J/kg], their ratio, the stored energy and robot specific energy at
        the reference hop height and at ``r_max``, storage masses [kg], strains [-]; band curves.
    strokes : tuple of StrokePoint
        Passive drops from each hop height (simulator).
    inputs : mapping
        Robot, tube, options and version.
    runtime : float
        Wall time [s].
    """

    robot: Robot
    robot_label: str
    tube: LegTube
    foot_compression: float
    band_rest_length: float
    band_rest_length_source: str
    leg: LegNumbers
    scaling: tuple[ScalingRow, ...]
    loads: LoadNumbers
    storage: StorageNumbers
    strokes: tuple[StrokePoint, ...]
    inputs: Mapping[str, Any] = field(default_factory=dict)
    runtime: float = 0.0

    __repr__ = compact_repr

    def stroke_at(self, hop_height: float) -> StrokePoint:
        """The stroke row of ``hop_height`` [m] (KeyError lists the simulated heights).

        Parameters
        ----------
        hop_height : float
            A simulated drop height [m] (matched to 1e-12).

        Returns
        -------
        StrokePoint

        Raises
        ------
        KeyError
            No passive drop was simulated from ``hop_height``.
        """
        for pt in self.strokes:
            if math.isclose(pt.hop_height, hop_height, rel_tol=1e-12, abs_tol=1e-12):
                return pt
        raise KeyError(f"no passive drop from {hop_height!r} m; simulated heights: "
                       f"{', '.join(f'{p.hop_height:g}' for p in self.strokes)} m")

    def scaling_row(self, kind: str, gamma: float) -> ScalingRow:
        """The scaling-table row of ``kind`` (diameter, thickness, length, equal_mass) at factor ``gamma``.

        Parameters
        ----------
        kind : str
            ``"diameter"``, ``"thickness"``, ``"length"`` or ``"equal_mass"``.
        gamma : float
            The scale factor of that row's dimension [-] (``gamma_od`` for diameter and equal_mass,
            ``gamma_t`` for thickness, ``gamma_l`` for length).

        Returns
        -------
        ScalingRow

        Raises
        ------
        ValueError
            An unknown ``kind``.
        KeyError
            No row of ``kind`` at ``gamma``.
        """
        key = {"diameter": "gamma_od", "equal_mass": "gamma_od", "thickness": "gamma_t", "length": "gamma_l"}
        if kind not in key:
            raise ValueError(f"kind = {kind!r}; valid: {', '.join(key)}")
        for row in self.scaling:
            if row.kind == kind and math.isclose(getattr(row, key[kind]), gamma, rel_tol=1e-12):
                return row
        raise KeyError(f"no {kind} row at gamma = {gamma!r}")

    def to_dict(self) -> dict[str, Any]:
        """Everything, with the inputs: the content of ``design.json`` (JSON types, inf and nan as None).

        The wall time is left out so that the same inputs give the same file.

        Returns
        -------
        dict of str to Any
        """
        return to_jsonable({
            "kind": "design", **dict(self.inputs), "robot_label": self.robot_label,
            "foot_compression_m": self.foot_compression, "band_rest_length_m": self.band_rest_length,
            "band_rest_length_source": self.band_rest_length_source, "leg": self.leg.to_dict(),
            "scaling": [r.to_dict() for r in self.scaling], "loads": self.loads.to_dict(),
            "storage": self.storage.to_dict(), "strokes": [p.to_dict() for p in self.strokes],
        })

    def summary(self) -> str:
        """A text summary for the terminal (see :func:`mhrtrajopt.design.output.summary_text`)."""
        from mhrtrajopt.design.output import summary_text

        return summary_text(self)

    def save(self, out_dir: str | Path, *, dpi: int = 110) -> dict[str, Path]:
        """Write the design's tables, summary and figures into ``out_dir``.

        The files: ``design.json``, ``design_strokes.csv``, ``design_scaling.csv``, ``design.md`` and
        the figures (see :func:`mhrtrajopt.design.output.save_design`).

        Parameters
        ----------
        out_dir : str or Path
            The output folder.
        dpi : int, optional
            Resolution of the figures [dots per inch].

        Returns
        -------
        dict of str to Path
            The files written, by name.
        """
        from mhrtrajopt.design.output import save_design

        return save_design(self, Path(out_dir), dpi=dpi)


def _scaling_table(tube: LegTube, factors: Sequence[float]) -> tuple[ScalingRow, ...]:
    rows: list[ScalingRow] = []
    p0, m0 = tube.critical_buckling_load, tube.mass

    def add(kind: str, g_od: float, g_t: float, g_l: float) -> None:
        r_cbf = float(buckling_ratio(tube, g_od, g_t, g_l))
        r_m = float(mass_ratio(tube, g_od, g_t, g_l))
        rows.append(ScalingRow(kind=kind, gamma_od=g_od, gamma_t=g_t, gamma_l=g_l, R_CBF=r_cbf, R_m=r_m,
                               P_cr=r_cbf * p0, tube_mass=r_m * m0, P_cr_per_mass=r_cbf / r_m))

    for g in factors:
        add("diameter", float(g), 1.0, 1.0)
    for g in factors:
        if g * tube.wall_thickness < 0.5 * tube.outer_diameter:
            add("thickness", 1.0, float(g), 1.0)
    for g in factors:
        add("length", 1.0, 1.0, float(g))
    for g in factors:  # equal_mass_buckling_ratio is buckling_ratio at this thickness factor
        add("equal_mass", float(g), float(equal_mass_thickness_factor(tube, g)), 1.0)
    return tuple(rows)


def _speed(robot: Robot, h: np.ndarray) -> np.ndarray:
    """Touchdown speed after a drop from rest [m/s], with the robot's drag (free fall without)."""
    if robot.k_drag == 0.0:
        return np.sqrt(2.0 * robot.g * np.asarray(h, dtype=float))
    return np.asarray(touchdown_speed(h, robot.terminal_velocity, robot.g), dtype=float)


def _loads(robot: Robot, tube: LegTube, x: float, reference_speed: float, hop_heights: Sequence[float],
           n_curve: int) -> LoadNumbers:
    g, vt, p_cr = robot.g, robot.terminal_velocity, tube.critical_buckling_load
    f_ref = float(peak_leg_force(robot.m_leg, reference_speed, x))
    v_cr = math.sqrt(p_cr * x / robot.m_leg)  # touchdown speed at which the leg force reaches the Euler load
    terminal: dict[str, Any]
    if robot.k_drag > 0.0:
        f_t = float(peak_leg_force(robot.m_leg, vt, x))
        terminal = dict(
            reference_speed_drop_height=(float(drop_height_for_speed(reference_speed, vt, g))
                                         if reference_speed < vt else None),
            terminal_deceleration_g=float(peak_leg_deceleration(vt, x)) / g, terminal_leg_force=f_t,
            terminal_safety_factor=p_cr / f_t, survives_terminal_velocity=bool(p_cr > f_t),
            # the height where the Euler load is reached, if a finite drop reaches it
            buckling_drop_height=float(drop_height_for_speed(v_cr, vt, g)) if v_cr < vt else None)
        h_max = max(float(drop_height_for_speed(_TERMINAL_FRACTION * vt, vt, g)), 1.2 * max(hop_heights))
    else:
        terminal = dict(reference_speed_drop_height=reference_speed**2 / (2 * g), terminal_deceleration_g=None,
                        terminal_leg_force=None, terminal_safety_factor=None, survives_terminal_velocity=None,
                        buckling_drop_height=v_cr**2 / (2 * g))
        h_max = 1.2 * max(hop_heights)
    h = np.linspace(0.0, h_max, n_curve)
    v = _speed(robot, h)
    force = np.asarray(peak_leg_force(robot.m_leg, v, x), dtype=float)
    with np.errstate(divide="ignore"):  # the force above is the one buckling_safety_factor would recompute
        sf = np.divide(p_cr, force)
    curve = LoadCurve(drop_height=h, touchdown_speed=v,
                      leg_deceleration_g=np.asarray(peak_leg_deceleration(v, x), dtype=float) / g,
                      leg_force=force, safety_factor=sf)
    return LoadNumbers(
        terminal_velocity=vt if math.isfinite(vt) else None, critical_buckling_load=p_cr,
        reference_speed=reference_speed, reference_deceleration_g=float(peak_leg_deceleration(reference_speed, x)) / g,
        reference_leg_force=f_ref, reference_safety_factor=p_cr / f_ref if f_ref > 0 else math.inf, **terminal,
        curve=curve,
        at_hop_heights=tuple(TouchdownPoint(hop_height=float(hh), touchdown_speed=float(_speed(robot, np.array(hh))))
                             for hh in hop_heights))


def _storage(robot: Robot, L0: float, reference: StrokePoint, n_curve: int) -> StorageNumbers:
    k, r_sp, r_max = robot.k_spring, robot.r_prestretch, robot.r_max
    e_ref = reference.stored_energy
    e_max = float(band_energy(k, r_sp, r_max))
    stroke = np.linspace(0.0, r_max, n_curve)
    design_strain = ELASTOMER_BAND.design_strain
    return StorageNumbers(
        band_material=ELASTOMER_BAND.name, band_specific_energy=ELASTOMER_BAND.specific_energy,
        band_max_stress=ELASTOMER_BAND.max_stress, band_max_strain=ELASTOMER_BAND.max_strain,
        band_design_strain=design_strain, band_source=ELASTOMER_BAND.source,
        steel_material=STEEL_HELICAL_SPRING.name,
        steel_specific_energy=STEEL_HELICAL_SPRING.specific_energy, steel_source=STEEL_HELICAL_SPRING.source,
        band_over_steel=specific_energy_ratio(ELASTOMER_BAND, STEEL_HELICAL_SPRING),
        reference_hop_height=reference.hop_height, reference_stroke=reference.peak_stroke,
        reference_stored_energy=e_ref,
        robot_specific_energy=float(robot_specific_energy(e_ref, robot.m_total)),
        band_mass_for_reference=float(band_mass_for(e_ref)),
        steel_spring_mass_for_reference=float(steel_spring_mass_for(e_ref)),
        energy_at_r_max=e_max, robot_specific_energy_at_r_max=float(robot_specific_energy(e_max, robot.m_total)),
        force_at_r_max=float(band_force(k, r_sp, r_max)),
        prestretch_force=float(band_force(k, r_sp, 0.0)),
        prestretch_strain=r_sp / L0, reference_strain=(r_sp + reference.peak_stroke) / L0,
        strain_at_r_max=(r_sp + r_max) / L0,
        design_strain_stroke=(design_strain * L0 - r_sp) if design_strain is not None else None,
        curve=StorageCurve(stroke=stroke, energy=np.asarray(band_energy(k, r_sp, stroke), dtype=float),
                           force=np.asarray(band_force(k, r_sp, stroke), dtype=float), strain=(r_sp + stroke) / L0),
    )


def design_analysis(
    robot: str | Path | Robot = "R1",
    *,
    robot_label: str | None = None,
    tube: LegTube | None = None,
    foot_compression: float = DEFAULT_FOOT_COMPRESSION,
    hop_heights: Sequence[float] = DEFAULT_HOP_HEIGHTS,
    reference_speed: float = REFERENCE_TOUCHDOWN_SPEED,
    reference_hop_height: float = REFERENCE_HOP_HEIGHT,
    band_rest_length: float | None = None,
    scaling_factors: Sequence[float] = SCALING_FACTORS,
    options: SimulationOptions = DESIGN_OPTIONS,
    curve_points: int = 201,
) -> DesignReport:
    """Leg, touchdown-load and energy-storage design numbers of a robot.

    Parameters
    ----------
    robot : str, path or Robot
        Preset name (``"R1"``, ``"R2"``), robot TOML file or robot.
    robot_label : str, optional
        Name in the outputs (default: the preset name, the file stem or ``"robot"``).
    tube : LegTube, optional
        Leg tube (default :class:`LegTube`: the paper's 16 x 1 mm, 368 mm, 150 GPa tube).
    foot_compression : float
        Peak compression of the foot contact material at touchdown [m], > 0 (paper: 5 mm).
    hop_heights : sequence of float
        Hop heights of the passive-drop stroke table [m], each > 0.
    reference_speed : float
        Touchdown speed of the load example [m/s], > 0 (paper: 7.5 m/s).
    reference_hop_height : float
        Hop height for the stored energy and the robot's specific energy [m] (paper: 4 m);
        simulated along with ``hop_heights``.
    band_rest_length : float, optional
        Unstretched band length for strains [m] (default :func:`default_band_rest_length`).
    scaling_factors : sequence of float
        Factors of the scaling table [-], each > 0.
    options : SimulationOptions
        Options of the passive drops (``stop_on_violation=False``).
    curve_points : int
        Points of the curves over drop height and stroke [-], >= 2.

    Returns
    -------
    DesignReport

    Raises
    ------
    ValueError
        For a non-physical input (e.g. ``foot_compression <= 0``; a tube wall of zero
        thickness or thicker than the outer radius fails when the :class:`LegTube` is built),
        naming the field, the value and what is allowed.
    """
    from mhrtrajopt import __version__

    t0 = time.perf_counter()
    rob = resolve_robot(robot)
    if robot_label is None:
        if isinstance(robot, Robot):
            robot_label = "robot"
        elif str(robot).upper() in ("R1", "R2"):
            robot_label = str(robot).upper()
        else:
            robot_label = Path(str(robot)).stem
    tube = tube if tube is not None else LegTube()
    if not isinstance(tube, LegTube):
        raise TypeError(f"tube must be a LegTube, got {tube!r}")
    x = _check_positive("foot_compression", foot_compression, "m")
    v_ref = _check_positive("reference_speed", reference_speed, "m/s")
    h_ref = _check_positive("reference_hop_height", reference_hop_height, "m")
    factors = [_check_positive("scaling factor", g, "-") for g in scaling_factors]
    if not isinstance(curve_points, int) or curve_points < 2:
        raise ValueError(f"curve_points = {curve_points!r} is not allowed; it must be an integer >= 2")
    if band_rest_length is None:
        L0 = default_band_rest_length(rob)
        L0_source = (f"assumed: (r_prestretch + r_max) / design strain {ELASTOMER_BAND.design_strain:g}, i.e. the "
                     "bands reach the paper's design strain at the stroke limit (the paper gives no band length)")
    else:
        L0 = _check_positive("band_rest_length", band_rest_length, "m")
        L0_source = "given"
    heights = sorted({float(h) for h in hop_heights} | {h_ref})
    strokes = strokes_by_hop_height(rob, heights, tube=tube, foot_compression=x, band_rest_length=L0,
                                    options=options)
    reference = next(p for p in strokes if p.hop_height == h_ref)
    leg = LegNumbers(
        critical_buckling_load=tube.critical_buckling_load, area_moment=tube.area_moment,
        cross_section_area=tube.cross_section_area, tube_mass=tube.mass,
        tube_mass_fraction=tube.mass / rob.m_total, leg_mass=rob.m_leg,
        youngs_modulus=tube.youngs_modulus, outer_diameter=tube.outer_diameter,
        wall_thickness=tube.wall_thickness, length=tube.length, length_factor=tube.length_factor,
        density=tube.density,
    )
    inputs = {
        "version": __version__, "robot": rob.to_dict(),
        "tube": {"youngs_modulus": tube.youngs_modulus, "outer_diameter": tube.outer_diameter,
                 "wall_thickness": tube.wall_thickness, "length": tube.length, "length_factor": tube.length_factor,
                 "density": tube.density},
        "hop_heights_m": heights, "reference_speed_m_s": v_ref, "reference_hop_height_m": h_ref,
        "scaling_factors": factors,
        "options": {"rtol": options.rtol, "atol": options.atol, "method": options.method,
                    "output_dt": options.output_dt, "stop_on_violation": options.stop_on_violation},
    }
    return DesignReport(
        robot=rob, robot_label=robot_label, tube=tube, foot_compression=x, band_rest_length=L0,
        band_rest_length_source=L0_source, leg=leg, scaling=_scaling_table(tube, factors),
        loads=_loads(rob, tube, x, v_ref, heights, curve_points),
        storage=_storage(rob, L0, reference, curve_points), strokes=strokes, inputs=inputs,
        runtime=time.perf_counter() - t0,
    )
