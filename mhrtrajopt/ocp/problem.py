"""Hop optimal-control problems: their definition and their TOML files.

A :class:`HopProblem` says what to optimise (kind, targets, objective,
actuator model, per-phase thrust enable) and how to discretise it. Its
:meth:`HopProblem.structure` is what the built NLP depends on; everything
else (robot parameters, target heights, distance, ``alpha_max``, friction)
is a number given at solve time, so one built NLP serves them all.

Problem files (TOML) use SI units, except ``alpha_max_pct`` [%]::

    name = "r1_periodic_2m"
    kind = "periodic"          # periodic | planar | transition | chain
    robot = "R1"               # preset, or a robot .toml path relative to this file
    height = 2.0               # [m] target apex foot clearance (periodic, planar)
    # distance = 0.5           # [m] horizontal distance per hop (planar)
    # h_start = 1.0            # [m] first apex (transition, chain)
    # h_end = 3.0              # [m] last apex (transition, chain)
    # hops = 3                 # number of hops (chain)
    objective = "twr_cyc"      # twr_cyc | impulse | electrical_energy | mean_power
    motor_model = "lag"        # lag | ideal
    # alpha_max_pct = 146.0    # [%] thrust limit as a thrust-to-weight ratio (default: the robot's)
    thrust_rate_penalty = 0.0  # weight of the small thrust-rate regulariser [s]

    [thrust_enabled]
    drop = true
    stance = true
    rebound = true

    [transcription]
    method = "hermite-simpson" # trapezoidal | hermite-simpson | radau
    degree = 3                 # radau only
    [transcription.intervals]
    drop = 20
    stance = 15
    rebound = 20

    [solver]
    max_iter = 1000
    tol = 1e-8
"""

from __future__ import annotations

import dataclasses
import enum
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

from mhrtrajopt.options import parse_choice
from mhrtrajopt.io import read_toml
from mhrtrajopt.model.parameters import Robot, resolve_robot
from mhrtrajopt.ocp.transcription import HermiteSimpson, Transcription, TranscriptionMethod, make_transcription

__all__ = ["ProblemKind", "Objective", "MotorModel", "HopProblem", "load_problem", "PHASES", "SolverSettings"]

#: Phase names of one hop, in order.
PHASES = ("drop", "stance", "rebound")


class _Choice(str, enum.Enum):
    @classmethod
    def parse(cls, value: Any, key: str):
        return parse_choice(cls, value, f"unknown {key}", "valid values", lambda v: str(v).lower())


class ProblemKind(_Choice):
    """What a problem asks for."""

    PERIODIC = "periodic"  # vertical hop repeated at one height
    PLANAR = "planar"  # periodic hop at a height, moving a distance per hop, pitch periodic
    TRANSITION = "transition"  # one hop from h_start to h_end
    CHAIN = "chain"  # N hops from h_start to h_end


class Objective(_Choice):
    """What is minimised."""

    TWR_CYC = "twr_cyc"  # cycle-mean thrust-to-weight [-]
    IMPULSE = "impulse"  # collective thrust impulse per hop [N s]
    ELECTRICAL_ENERGY = "electrical_energy"  # rotor electrical energy per hop [J]
    MEAN_POWER = "mean_power"  # mean rotor electrical power [W]


class MotorModel(_Choice):
    """Actuator model."""

    LAG = "lag"  # first-order lag, actual thrust a state, continuous across phases
    IDEAL = "ideal"  # actual thrust = command


@dataclass(frozen=True)
class SolverSettings:
    """IPOPT settings."""

    max_iter: int = 1000
    tol: float = 1e-8
    print_level: int = 0
    #: IPOPT barrier update for cold solves: "monotone" (default; the most robust here) or
    #: "adaptive" (measured: about 30 % fewer iterations on 9 of the 10 shipped problems, but 146
    #: instead of 66 on the rebound-only problem)
    mu_strategy: str = "monotone"
    #: any further IPOPT options, passed through unchanged (``[solver.ipopt]`` in problem files);
    #: an unknown option is reported by IPOPT's own error when the solver is built
    ipopt: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if not isinstance(self.ipopt, Mapping):
            raise ValueError(f"solver.ipopt = {self.ipopt!r} must be a table of IPOPT options")
        for key, value in self.ipopt.items():
            if not isinstance(key, str) or isinstance(value, (dict, list, tuple)):
                raise ValueError(f"solver.ipopt.{key} = {value!r} is not allowed: IPOPT options are "
                                 "name = number or string")
        object.__setattr__(self, "ipopt", dict(self.ipopt))
        from mhrtrajopt.ocp.solve import check_ipopt_options

        check_ipopt_options(self.ipopt)
        if self.mu_strategy not in ("monotone", "adaptive"):
            raise ValueError(f"solver.mu_strategy = {self.mu_strategy!r}; valid values: monotone, adaptive")
        if not (isinstance(self.max_iter, int) and self.max_iter >= 1):
            raise ValueError(f"solver.max_iter = {self.max_iter!r} must be an integer >= 1")
        if not (self.tol > 0):
            raise ValueError(f"solver.tol = {self.tol!r} must be > 0")
        if not (isinstance(self.print_level, int) and 0 <= self.print_level <= 12):
            raise ValueError(f"solver.print_level = {self.print_level!r} must be an integer in 0..12")


#: Default bound on the leg tilt at the apex of planar hops [rad] (10 deg): without it the optimum
#: may tilt the leg far over at the apex, a cheap way to raise the foot clearance.
DEFAULT_APEX_TILT_MAX = math.radians(10.0)


def _positive_height(value: Any, key: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) or value <= 0:
        raise ValueError(f"{key} = {value!r} is not allowed: heights are finite numbers > 0 [m]")
    return float(value)


@dataclass(frozen=True)
class HopProblem:
    """A hop optimal-control problem (see the module docstring for the fields)."""

    kind: ProblemKind
    robot: Robot
    height: float | None = None
    h_start: float | None = None
    h_end: float | None = None
    hops: int = 1
    distance: float = 0.0
    objective: Objective = Objective.TWR_CYC
    motor_model: MotorModel = MotorModel.LAG
    alpha_max: float | None = None
    thrust_rate_penalty: float = 0.0
    thrust_enabled: Mapping[str, bool] = field(default_factory=lambda: {p: True for p in PHASES})
    transcription: Transcription = field(default_factory=HermiteSimpson)
    #: intervals per phase; missing phases take the transcription's ``default_intervals``
    intervals: Mapping[str, int] | None = None
    solver: SolverSettings = field(default_factory=SolverSettings)
    name: str = "hop"
    #: user constraints (:mod:`mhrtrajopt.ocp.constraints`), added to the kind's own
    constraints: tuple = ()
    #: further objective terms (:mod:`mhrtrajopt.ocp.objectives`) beside the built-in ``objective``
    extra_objectives: tuple = ()
    #: weight of the built-in ``objective`` term [-]
    objective_weight: float = 1.0
    #: largest leg tilt at the apex of a planar hop [rad] (None: no bound); vertical kinds hold 0 anyway
    apex_tilt_max: float | None = None

    def __post_init__(self) -> None:
        kind = ProblemKind.parse(self.kind, "kind") if not isinstance(self.kind, ProblemKind) else self.kind
        object.__setattr__(self, "kind", kind)
        object.__setattr__(self, "objective", Objective.parse(self.objective, "objective"))
        object.__setattr__(self, "motor_model", MotorModel.parse(self.motor_model, "motor_model"))
        if kind in (ProblemKind.PERIODIC, ProblemKind.PLANAR):
            if self.height is None:
                raise ValueError(f"kind = {kind.value!r} needs the target 'height' [m]")
            object.__setattr__(self, "height", _positive_height(self.height, "height"))
            if self.h_start is not None or self.h_end is not None:
                raise ValueError(f"kind = {kind.value!r} takes 'height', not 'h_start'/'h_end'")
        else:
            for key in ("h_start", "h_end"):
                if getattr(self, key) is None:
                    raise ValueError(f"kind = {kind.value!r} needs {key!r} [m]")
                object.__setattr__(self, key, _positive_height(getattr(self, key), key))
            if self.height is not None:
                raise ValueError(f"kind = {kind.value!r} takes 'h_start' and 'h_end', not 'height'")
        if kind is ProblemKind.CHAIN:
            if isinstance(self.hops, bool) or not isinstance(self.hops, int) or self.hops < 1:
                raise ValueError(f"hops = {self.hops!r} is not allowed: a chain has an integer number of hops >= 1")
        elif self.hops != 1:
            raise ValueError(f"hops = {self.hops!r}: only kind = 'chain' has more than one hop")
        if not math.isfinite(self.distance) or (kind is not ProblemKind.PLANAR and self.distance != 0.0):
            raise ValueError(f"distance = {self.distance!r}: only kind = 'planar' moves a (finite) distance per hop")
        if self.alpha_max is not None and not (math.isfinite(self.alpha_max) and self.alpha_max > 0):
            raise ValueError(f"alpha_max = {self.alpha_max!r} is not allowed: it must be > 0")
        if self.alpha_max is not None and self.alpha_max > self.robot.alpha_max * (1 + 1e-12):
            raise ValueError(
                f"alpha_max = {100 * self.alpha_max:.4g} % is above the robot's own limit "
                f"{100 * self.robot.alpha_max:.4g} % (4 thrust_max_per_motor / m_T g); raise thrust_max_per_motor"
            )
        if not (math.isfinite(self.thrust_rate_penalty) and self.thrust_rate_penalty >= 0):
            raise ValueError(f"thrust_rate_penalty = {self.thrust_rate_penalty!r} must be >= 0")
        if self.motor_model is MotorModel.LAG and self.robot.tau_motor <= 0:
            raise ValueError("motor_model = 'lag' needs the robot's tau_motor > 0; use motor_model = 'ideal'")
        enabled = dict(self.thrust_enabled)
        unknown = sorted(set(enabled) - set(PHASES))
        if unknown:
            raise ValueError(f"thrust_enabled: unknown phase(s) {unknown}; valid: {', '.join(PHASES)}")
        object.__setattr__(self, "thrust_enabled", {p: bool(enabled.get(p, True)) for p in PHASES})
        intervals = dict(self.transcription.default_intervals)
        given = dict(self.intervals or {})
        extra = sorted(set(given) - set(PHASES))
        if extra:
            raise ValueError(f"transcription.intervals: unknown phase(s) {extra}; valid: {', '.join(PHASES)}")
        for key, n in given.items():
            if isinstance(n, bool) or not isinstance(n, int) or n < 2:
                raise ValueError(f"transcription.intervals.{key} = {n!r} is not allowed: an integer >= 2")
            intervals[key] = n
        object.__setattr__(self, "intervals", intervals)
        from mhrtrajopt.ocp.constraints import Bound, Expression
        from mhrtrajopt.ocp.objectives import Builtin, Lagrange, Mayer

        constraints = tuple(self.constraints)
        for c in constraints:
            if not isinstance(c, (Bound, Expression)):
                raise ValueError(f"constraints: {c!r} is not a Bound or an Expression (mhrtrajopt.ocp.constraints)")
        object.__setattr__(self, "constraints", constraints)
        extra = tuple(self.extra_objectives)
        for t in extra:
            if not isinstance(t, (Builtin, Mayer, Lagrange)):
                raise ValueError(f"extra_objectives: {t!r} is not a Builtin, Mayer or Lagrange term "
                                 "(mhrtrajopt.ocp.objectives)")
        object.__setattr__(self, "extra_objectives", extra)
        w = self.objective_weight
        if isinstance(w, bool) or not isinstance(w, (int, float)) or not (math.isfinite(w) and w >= 0):
            raise ValueError(f"objective_weight = {w!r} must be a finite number >= 0")
        object.__setattr__(self, "objective_weight", float(w))
        if kind is ProblemKind.PLANAR and self.apex_tilt_max is None:
            object.__setattr__(self, "apex_tilt_max", DEFAULT_APEX_TILT_MAX)
        if self.apex_tilt_max is not None:
            t = self.apex_tilt_max
            if isinstance(t, bool) or not isinstance(t, (int, float)) or not (0 < t <= math.pi / 2):
                raise ValueError(f"apex_tilt_max = {t!r} rad is not allowed: it lies in (0, pi/2]")
            object.__setattr__(self, "apex_tilt_max", float(t))

    # ---- objective and constraints ---------------------------------------------
    @property
    def objective_terms(self) -> tuple:
        """Every objective term: the built-in objective, the thrust-rate term and the extra terms."""
        from mhrtrajopt.ocp.objectives import Builtin

        terms = [Builtin(self.objective.value, self.objective_weight)]
        if self.thrust_rate_penalty > 0:
            terms.append(Builtin("thrust_rate", self.thrust_rate_penalty))
        return tuple(terms) + self.extra_objectives

    @property
    def all_constraints(self) -> tuple:
        """The user constraints and the kind's default ones (the planar apex tilt bound)."""
        from mhrtrajopt.ocp.constraints import Bound

        defaults = ()
        if self.apex_tilt_max is not None and self.kind is ProblemKind.PLANAR:
            defaults = (Bound("theta", "drop.start", -self.apex_tilt_max, self.apex_tilt_max, name="apex tilt"),)
        return defaults + self.constraints

    # ---- derived -----------------------------------------------------------
    @property
    def n_hops(self) -> int:
        return self.hops if self.kind is ProblemKind.CHAIN else 1

    @property
    def vertical(self) -> bool:
        """True when the motion is held vertical (every kind but planar)."""
        return self.kind is not ProblemKind.PLANAR

    @property
    def periodic(self) -> bool:
        return self.kind in (ProblemKind.PERIODIC, ProblemKind.PLANAR)

    @property
    def start_height(self) -> float:
        return self.height if self.periodic else self.h_start

    @property
    def end_height(self) -> float:
        return self.height if self.periodic else self.h_end

    @property
    def alpha_limit(self) -> float:
        """The thrust-to-weight limit in force [-]."""
        return self.robot.alpha_max if self.alpha_max is None else self.alpha_max

    def phase_transcription(self, phase: str) -> Transcription:
        """The transcription of ``phase`` with its interval count."""
        return dataclasses.replace(self.transcription, intervals=self.intervals[phase])

    def structure(self) -> tuple:
        """What the built NLP depends on (problems with equal structure share one NLP)."""
        return (
            self.kind, self.n_hops, self.objective, self.motor_model, self.thrust_rate_penalty > 0,
            tuple(sorted(self.thrust_enabled.items())), tuple(sorted(self.transcription.describe().items())),
            tuple(sorted(self.intervals.items())), self.robot.model.name,
            tuple(c.structure() for c in self.all_constraints),
            tuple(repr(sorted(t.describe().items())) for t in self.objective_terms),
        )

    def with_values(self, **changes: Any) -> "HopProblem":
        """A copy with some fields changed (validated again)."""
        return dataclasses.replace(self, **changes)

    def to_dict(self) -> dict[str, Any]:
        """The problem's inputs for result files (robot under its canonical names)."""
        return {
            "name": self.name, "kind": self.kind.value, "height": self.height, "h_start": self.h_start,
            "h_end": self.h_end, "hops": self.n_hops, "distance": self.distance, "objective": self.objective.value,
            "motor_model": self.motor_model.value, "alpha_max": self.alpha_limit,
            "thrust_rate_penalty": self.thrust_rate_penalty, "thrust_enabled": dict(self.thrust_enabled),
            "transcription": {**self.transcription.describe(), "intervals": dict(self.intervals)},
            "solver": dataclasses.asdict(self.solver),
            "model": self.robot.model.name,
            "constraints": [c.describe() for c in self.all_constraints],
            "objective_terms": [t.describe() for t in self.objective_terms],
        }


_TOP_KEYS = {
    "name", "kind", "robot", "height", "h_start", "h_end", "hops", "distance", "objective", "motor_model",
    "alpha_max_pct", "thrust_rate_penalty", "thrust_enabled", "transcription", "solver", "description",
    "constraints", "apex_tilt_max_deg",
}
_TRANSCRIPTION_KEYS = {"method", "degree", "intervals"}
_SOLVER_KEYS = {f.name for f in dataclasses.fields(SolverSettings)}


def _check_keys(table: Mapping[str, Any], valid: set[str], where: str) -> None:
    unknown = sorted(set(table) - valid)
    if unknown:
        raise ValueError(f"{where}: unknown key(s) {unknown}; valid keys: {', '.join(sorted(valid))}")


def problem_from_mapping(data: Mapping[str, Any], *, base_dir: Path | None = None,
                         source: str = "problem") -> HopProblem:
    """Build a problem from a parsed problem file (see the module docstring)."""
    data = dict(data)
    try:
        _check_keys(data, _TOP_KEYS, source)
        if "kind" not in data:
            raise ValueError(f"missing key 'kind'; valid kinds: {', '.join(k.value for k in ProblemKind)}")
        robot_spec = data.get("robot", "R1")
        if isinstance(robot_spec, dict):
            from mhrtrajopt.model.parameters import robot_from_mapping

            robot = robot_from_mapping(robot_spec, source=f"{source} [robot]")
        else:
            spec = str(robot_spec)
            if base_dir is not None and spec.endswith(".toml") and not Path(spec).is_absolute():
                spec = str(base_dir / spec)
            robot = resolve_robot(spec)
        tr = dict(data.get("transcription", {}))
        _check_keys(tr, _TRANSCRIPTION_KEYS, f"{source} [transcription]")
        intervals = dict(tr.get("intervals", {}))
        method = TranscriptionMethod.parse(tr.get("method", "hermite-simpson"))
        transcription = make_transcription(method, 10, int(tr.get("degree", 3)))
        solver = dict(data.get("solver", {}))
        _check_keys(solver, _SOLVER_KEYS, f"{source} [solver]")
        alpha_pct = data.get("alpha_max_pct")
        motor_model = MotorModel.parse(data.get("motor_model", "lag"), "motor_model")
        constraints = _constraints(data.get("constraints", []), robot, motor_model, source)
        objective, weight, extra = _objective(data.get("objective", "twr_cyc"), source)
        tilt = data.get("apex_tilt_max_deg")
        if tilt is not None and (isinstance(tilt, bool) or not isinstance(tilt, (int, float))):
            raise ValueError(f"apex_tilt_max_deg = {tilt!r} ({type(tilt).__name__}) must be a number [deg]")
        return HopProblem(
            kind=ProblemKind.parse(data["kind"], "kind"),
            robot=robot,
            height=data.get("height"),
            h_start=data.get("h_start"),
            h_end=data.get("h_end"),
            hops=data.get("hops", 1),
            distance=float(data.get("distance", 0.0)),
            objective=objective,
            objective_weight=weight,
            extra_objectives=extra,
            constraints=constraints,
            apex_tilt_max=None if tilt is None else math.radians(tilt),
            motor_model=motor_model,
            alpha_max=None if alpha_pct is None else float(alpha_pct) / 100.0,
            thrust_rate_penalty=float(data.get("thrust_rate_penalty", 0.0)),
            thrust_enabled=data.get("thrust_enabled", {}),
            transcription=transcription,
            intervals=intervals,
            solver=SolverSettings(**solver),
            name=str(data.get("name", "hop")),
        )
    except (ValueError, TypeError) as err:
        msg = str(err)
        raise ValueError(msg if msg.startswith(source) else f"{source}: {msg}") from None


def _constraints(tables: Any, robot: Robot, motor_model: MotorModel, source: str) -> tuple:
    """The ``[[constraints]]`` tables of a problem file."""
    from mhrtrajopt.ocp.constraints import constraint_from_mapping
    from mhrtrajopt.ocp.points import quantity_names

    if not isinstance(tables, list):
        raise ValueError(f"constraints = {tables!r} is not allowed: use [[constraints]] tables")
    units = quantity_names(robot.model, motor_model is MotorModel.LAG)
    return tuple(constraint_from_mapping(t, source=f"{source} [[constraints]] #{k + 1}", units=units)
                 for k, t in enumerate(tables))


def _objective(value: Any, source: str) -> tuple[str, float, tuple]:
    """``(built-in objective, its weight, extra terms)`` from the ``objective`` key of a problem file."""
    from mhrtrajopt.ocp.objectives import Builtin, parse_objective

    if isinstance(value, str):
        return Objective.parse(value, "objective").value, 1.0, ()
    terms = parse_objective(value, source=f"{source}: objective")
    first = terms[0]
    if first.name.value not in {o.value for o in Objective}:
        raise ValueError(f"{source}: objective: the first term must be one of "
                         f"{', '.join(o.value for o in Objective)} (got {first.name.value!r})")
    return first.name.value, first.weight, tuple(t for t in terms[1:] if isinstance(t, Builtin))


def load_problem(path: str | Path) -> HopProblem:
    """Read a problem TOML file (errors name the key and the valid values)."""
    path = Path(path)
    data = read_toml(path, "problem")
    data.setdefault("name", path.stem)
    return problem_from_mapping(data, base_dir=path.parent, source=f"problem file {path.name!r}")
