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

    [verification]             # how closely the re-simulated optimum must agree (defaults shown)
    apex_height_error = 0.005  # [m]
    phase_time_error = 0.002   # [s]
    dense_violation = 1e-6     # [N for forces, m for lengths] between collocation points
    ledger_residual = 0.005    # [J] energy-ledger closure, optimum and re-simulation

Every key has one type: numbers are TOML integers or floats (``2`` and
``2.0`` both work), counts are integers, switches are the booleans ``true``
and ``false`` (never strings), names are strings. Any other type is refused
with the key, the value, its type and what is allowed; nothing is coerced.
A ``name`` (the default output folder is ``out/<name>``) is file-name safe:
letters, digits, ``.``, ``_`` and ``-``, not starting with ``.`` or ``-``.
"""

from __future__ import annotations

import dataclasses
import enum
import math
import numbers
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

from mhrtrajopt.errors import InvalidInput
from mhrtrajopt.options import parse_choice
from mhrtrajopt.io import read_toml
from mhrtrajopt.model.parameters import Robot, resolve_robot
from mhrtrajopt.ocp.transcription import HermiteSimpson, Transcription, TranscriptionMethod, make_transcription

__all__ = ["ProblemKind", "Objective", "MotorModel", "HopProblem", "load_problem", "PHASES", "SolverSettings",
           "VerificationTolerances", "MAX_COLLOCATION_POINTS", "NAME_PATTERN"]

#: Phase names of one hop, in order.
PHASES = ("drop", "stance", "rebound")

#: Largest NLP, in state points summed over every phase of every hop (Hermite-Simpson: ``2 N + 1`` per
#: phase). Building the solver (``nlpsol``) is compiled code that Ctrl-C cannot interrupt, and its time
#: grows faster than the size; measured on R1: 903 points (N = 150 per phase) build in 4 s and solve in
#: 3 s, 1203 (N = 200) build in 9 s and IPOPT then stalled for minutes; a 10-hop chain (1130 points)
#: takes 39 s to build. The shipped problems have 113 points per hop.
MAX_COLLOCATION_POINTS = 1000

#: What a problem name may look like (it names the default output folder ``out/<name>``).
NAME_PATTERN = re.compile(r"[A-Za-z0-9_][A-Za-z0-9._-]{0,99}")

_EXPECTED = {
    "number": "a number (an integer or a decimal such as 2 or 2.5; not a string, not a boolean)",
    "integer": "an integer (such as 20; not a decimal, a string or a boolean)",
    "boolean": "a boolean: true or false (without quotes)",
    "string": "a string (in quotes)",
    "table": "a table of keys",
}


def _type_name(value: Any) -> str:
    if isinstance(value, bool):
        return "a boolean"
    if isinstance(value, str):
        return "a string"
    if isinstance(value, numbers.Integral):
        return "an integer"
    if isinstance(value, numbers.Real):
        return "a decimal number"
    if isinstance(value, Mapping):
        return "a table"
    if isinstance(value, (list, tuple)):
        return "an array"
    return f"a {type(value).__name__}"


def typed(value: Any, key: str, kind: str) -> Any:
    """``value`` if it has the type ``kind`` (number, integer, boolean, string, table), else InvalidInput.

    One rule for every key: nothing is coerced (``"2.0"`` is not a number,
    ``"false"`` is not a boolean), integers are numbers, booleans are not.
    """
    ok = {
        "number": isinstance(value, numbers.Real) and not isinstance(value, bool),
        "integer": isinstance(value, numbers.Integral) and not isinstance(value, bool),
        "boolean": isinstance(value, bool),
        "string": isinstance(value, str),
        "table": isinstance(value, Mapping),
    }[kind]
    if not ok:
        raise InvalidInput(f"{key} = {value!r} ({_type_name(value)}) is not allowed: give {_EXPECTED[kind]}")
    return value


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


#: how the NLP derivatives are built (see mhrtrajopt.ocp.derivatives)
DERIVATIVE_METHODS = ("auto", "assembled", "symbolic")

#: IPOPT's linear solvers by option value (which ones an IPOPT build has varies; mumps is always there)
LINEAR_SOLVERS = ("mumps", "ma27", "ma57", "ma77", "ma86", "ma97", "pardiso", "pardisomkl", "spral", "wsmp")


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
    #: IPOPT's sparse linear solver: "mumps" (default; in every IPOPT build), an HSL solver ("ma27",
    #: "ma57", "ma77", "ma86", "ma97"; they need the HSL library), "pardiso", "pardisomkl", "spral"
    #: or "wsmp"; one this IPOPT build does not have is refused up front
    linear_solver: str = "mumps"
    #: how the NLP's Jacobian and Hessian are built: "auto" (default: assembled from the phases' per-point
    #: derivatives where that applies, else symbolic), "assembled" or "symbolic" (CasADi on the whole NLP,
    #: the reference); the same numbers to rounding, see mhrtrajopt.ocp.derivatives
    derivatives: str = "auto"
    #: any further IPOPT options, passed through unchanged (``[solver.ipopt]`` in problem files);
    #: an unknown option or a wrong type is refused up front with IPOPT's own message
    ipopt: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        typed(self.ipopt, "solver.ipopt", "table")
        for key, value in self.ipopt.items():
            if not isinstance(key, str) or isinstance(value, (Mapping, list, tuple, bool)):
                raise InvalidInput(f"solver.ipopt.{key} = {value!r} ({_type_name(value)}) is not allowed: an IPOPT "
                                   "option is a number or a string")
        object.__setattr__(self, "ipopt", dict(self.ipopt))
        from mhrtrajopt.ocp import ipopt_options

        if "linear_solver" in self.ipopt:
            raise InvalidInput("solver.ipopt.linear_solver: give the linear solver as solver.linear_solver")
        ipopt_options.check_ipopt_options(self.ipopt)
        typed(self.linear_solver, "solver.linear_solver", "string")
        if self.linear_solver not in LINEAR_SOLVERS:
            raise InvalidInput(f"solver.linear_solver = {self.linear_solver!r} is not allowed; valid values: "
                               f"{', '.join(LINEAR_SOLVERS)}")
        if self.linear_solver != "mumps":
            problem = ipopt_options.linear_solver_problem(self.linear_solver, self.ipopt)
            if problem is not None:
                raise InvalidInput(f"solver.linear_solver = {self.linear_solver!r}: this IPOPT build cannot use it "
                                   f"({problem}; the HSL solvers need the HSL library, e.g. through "
                                   "[solver.ipopt] hsllib, pardiso and wsmp their own); mumps is in every build")
        typed(self.derivatives, "solver.derivatives", "string")
        if self.derivatives not in DERIVATIVE_METHODS:
            raise InvalidInput(f"solver.derivatives = {self.derivatives!r}; valid values: "
                               f"{', '.join(DERIVATIVE_METHODS)}")
        typed(self.mu_strategy, "solver.mu_strategy", "string")
        if self.mu_strategy not in ("monotone", "adaptive"):
            raise InvalidInput(f"solver.mu_strategy = {self.mu_strategy!r}; valid values: monotone, adaptive")
        typed(self.max_iter, "solver.max_iter", "integer")
        if not self.max_iter >= 1:
            raise InvalidInput(f"solver.max_iter = {self.max_iter!r} must be an integer >= 1")
        typed(self.tol, "solver.tol", "number")
        if not (math.isfinite(self.tol) and self.tol > 0):
            raise InvalidInput(f"solver.tol = {self.tol!r} must be a finite number > 0")
        typed(self.print_level, "solver.print_level", "integer")
        if not 0 <= self.print_level <= 12:
            raise InvalidInput(f"solver.print_level = {self.print_level!r} must be an integer in 0..12")


@dataclass(frozen=True)
class VerificationTolerances:
    """How closely the re-simulated optimum must agree with it (``[verification]`` in a problem file).

    A converged optimum whose re-simulation completes every hop and stays
    within all four tolerances is ``solved``; otherwise its status is
    ``verification_failed``. ``inf`` switches a check off (it is still
    reported). The defaults leave a margin over the shipped problems
    (measured maxima: apex 0.79 mm, phase time 0.11 ms, dense grid 0,
    ledger 4.5e-4 J, all on ``r2_periodic_4m``).

    Parameters
    ----------
    apex_height_error : float
        Largest re-simulated apex foot clearance minus the optimum's [m].
    phase_time_error : float
        Largest re-simulated phase duration minus the optimum's [s].
    dense_violation : float
        Largest path-constraint violation between collocation points [N for
        the ground force and friction cone, m for the stroke and foot height].
    ledger_residual : float
        Largest energy-ledger residual of the optimum (transcription accuracy)
        and of the re-simulation (integrator accuracy) [J].
    user_constraints : float
        Largest violation of a user constraint (and of the kind's default ones)
        in the re-simulation, relative to the bound's size ``max(|lower|,
        |upper|, 1)`` [-].
    """

    apex_height_error: float = 5e-3
    phase_time_error: float = 2e-3
    dense_violation: float = 1e-6
    ledger_residual: float = 5e-3
    #: largest violation of a user constraint in the re-simulation, relative to the bound's size
    #: ``max(|lower|, |upper|, 1)`` in SI units [-] (the optimum meets them to IPOPT's tolerance; the
    #: re-simulation differs by the transcription's error, the apex-height error's order)
    user_constraints: float = 1e-3

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            value = typed(getattr(self, f.name), f"verification.{f.name}", "number")
            if math.isnan(value) or value <= 0:
                raise InvalidInput(f"verification.{f.name} = {value!r} is not allowed: a tolerance is a number > 0 "
                                   "(inf switches the check off)")
            object.__setattr__(self, f.name, float(value))

    @classmethod
    def from_mapping(cls, data: Mapping[str, Any]) -> "VerificationTolerances":
        """From a ``[verification]`` table (unknown keys are refused with the valid ones).

        Parameters
        ----------
        data : mapping of str to Any
            The table: tolerances by field name [SI].

        Returns
        -------
        VerificationTolerances

        Raises
        ------
        InvalidInput
            ``data`` is not a table, or has an unknown key or an invalid value.
        """
        typed(data, "verification", "table")
        _check_keys(data, {f.name for f in dataclasses.fields(cls)}, "[verification]")
        return cls(**data)


#: Default bound on the leg tilt at the apex of planar hops [rad] (10 deg): without it the optimum
#: may tilt the leg far over at the apex, a cheap way to raise the foot clearance.
DEFAULT_APEX_TILT_MAX = math.radians(10.0)


def _positive_height(value: Any, key: str) -> float:
    typed(value, key, "number")
    if not math.isfinite(value) or value <= 0:
        raise InvalidInput(f"{key} = {value!r} is not allowed: heights are finite numbers > 0 [m]")
    return float(value)


def check_name(name: Any, key: str = "name") -> str:
    """``name`` if it is file-name safe (see :data:`NAME_PATTERN`), else InvalidInput saying what is allowed."""
    typed(name, key, "string")
    if not NAME_PATTERN.fullmatch(name):
        raise InvalidInput(
            f"{key} = {name!r} is not allowed: it names the output folder out/<name>, so it may hold only letters, "
            "digits, '.', '_' and '-', must not start with '.' or '-' and has at most 100 characters "
            "(no '/', no '..', no spaces)")
    return name


def _safe_name(stem: str) -> str:
    """A file-name safe name from a file's stem (disallowed characters become '_')."""
    name = re.sub(r"[^A-Za-z0-9._-]", "_", stem).lstrip(".-")[:100]
    return name or "hop"


@dataclass(frozen=True)
class HopProblem:
    """A hop optimal-control problem (see the module docstring for the fields).

    ``verification`` holds the tolerances the re-simulated optimum must meet
    (a :class:`VerificationTolerances` or a mapping of its fields).
    """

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
    verification: VerificationTolerances = field(default_factory=VerificationTolerances)
    #: user constraints (:mod:`mhrtrajopt.ocp.constraints`), added to the kind's own
    constraints: tuple = ()
    #: further objective terms (:mod:`mhrtrajopt.ocp.objectives`) beside the built-in ``objective``
    extra_objectives: tuple = ()
    #: weight of the built-in ``objective`` term [-]
    objective_weight: float = 1.0
    #: largest leg tilt at the apex of a planar hop [rad] (None: the default for planar kinds,
    #: ``DEFAULT_APEX_TILT_MAX``; pi/2 switches it off); vertical kinds hold the leg upright anyway
    apex_tilt_max: float | None = None

    def __post_init__(self) -> None:
        kind = ProblemKind.parse(self.kind, "kind") if not isinstance(self.kind, ProblemKind) else self.kind
        object.__setattr__(self, "kind", kind)
        object.__setattr__(self, "objective", Objective.parse(self.objective, "objective"))
        object.__setattr__(self, "motor_model", MotorModel.parse(self.motor_model, "motor_model"))
        check_name(self.name)
        if not (isinstance(self.robot, Robot) or (hasattr(self.robot, "model") and hasattr(self.robot, "to_vector"))):
            raise TypeError(f"robot = {self.robot!r} is not allowed: give robot parameters (a Robot such as "
                            "mhrtrajopt.model.R1, a SlipRobot, or any object with the model and to_vector())")
        if not isinstance(self.solver, SolverSettings):
            raise TypeError(f"solver = {self.solver!r} is not allowed: give a SolverSettings")
        if isinstance(self.verification, Mapping):
            object.__setattr__(self, "verification", VerificationTolerances.from_mapping(self.verification))
        elif not isinstance(self.verification, VerificationTolerances):
            raise TypeError(f"verification = {self.verification!r} is not allowed: give VerificationTolerances "
                            "or a mapping of its fields")
        if kind in (ProblemKind.PERIODIC, ProblemKind.PLANAR):
            if self.height is None:
                raise InvalidInput(f"kind = {kind.value!r} needs the target 'height' [m]")
            object.__setattr__(self, "height", _positive_height(self.height, "height"))
            if self.h_start is not None or self.h_end is not None:
                raise InvalidInput(f"kind = {kind.value!r} takes 'height', not 'h_start'/'h_end'")
        else:
            for key in ("h_start", "h_end"):
                if getattr(self, key) is None:
                    raise InvalidInput(f"kind = {kind.value!r} needs {key!r} [m]")
                object.__setattr__(self, key, _positive_height(getattr(self, key), key))
            if self.height is not None:
                raise InvalidInput(f"kind = {kind.value!r} takes 'h_start' and 'h_end', not 'height'")
        typed(self.hops, "hops", "integer")
        if kind is ProblemKind.CHAIN:
            if self.hops < 1:
                raise InvalidInput(f"hops = {self.hops!r} is not allowed: a chain has an integer number of hops >= 1")
        elif self.hops != 1:
            raise InvalidInput(f"hops = {self.hops!r}: only kind = 'chain' has more than one hop")
        typed(self.distance, "distance", "number")
        if not math.isfinite(self.distance) or (kind is not ProblemKind.PLANAR and self.distance != 0.0):
            raise InvalidInput(f"distance = {self.distance!r}: only kind = 'planar' moves a (finite) distance per hop")
        object.__setattr__(self, "distance", float(self.distance))
        if self.alpha_max is not None:
            typed(self.alpha_max, "alpha_max", "number")
            if not (math.isfinite(self.alpha_max) and self.alpha_max > 0):
                raise InvalidInput(f"alpha_max = {self.alpha_max!r} is not allowed: it must be > 0")
            if self.alpha_max > self.robot.alpha_max * (1 + 1e-12):
                raise InvalidInput(
                    f"alpha_max = {100 * self.alpha_max:.4g} % is above the robot's own limit "
                    f"{100 * self.robot.alpha_max:.4g} % (4 thrust_max_per_motor / m_T g); raise thrust_max_per_motor"
                )
            object.__setattr__(self, "alpha_max", float(self.alpha_max))
        typed(self.thrust_rate_penalty, "thrust_rate_penalty", "number")
        if not (math.isfinite(self.thrust_rate_penalty) and self.thrust_rate_penalty >= 0):
            raise InvalidInput(f"thrust_rate_penalty = {self.thrust_rate_penalty!r} must be >= 0")
        object.__setattr__(self, "thrust_rate_penalty", float(self.thrust_rate_penalty))
        if self.motor_model is MotorModel.LAG and self.robot.tau_motor <= 0:
            raise InvalidInput("motor_model = 'lag' needs the robot's tau_motor > 0; use motor_model = 'ideal'")
        enabled = dict(typed(self.thrust_enabled, "thrust_enabled", "table"))
        unknown = sorted(set(enabled) - set(PHASES))
        if unknown:
            raise InvalidInput(f"thrust_enabled: unknown phase(s) {unknown}; valid: {', '.join(PHASES)}")
        for phase, on in enabled.items():
            typed(on, f"thrust_enabled.{phase}", "boolean")
        object.__setattr__(self, "thrust_enabled", {p: enabled.get(p, True) for p in PHASES})
        if not any(self.thrust_enabled.values()) and self.end_height >= self.start_height:
            raise InvalidInput(
                f"thrust_enabled: thrust is off in every phase, but a {kind.value} hop from {self.start_height:g} m "
                f"to {self.end_height:g} m needs energy: every hop loses some at touchdown (the leg's impact), at "
                "liftoff, in the band damping and to drag, and with no thrust nothing supplies it. Enable thrust "
                "in at least one phase (e.g. [thrust_enabled] rebound = true)")
        intervals = dict(self.transcription.default_intervals)
        given = dict(typed(self.intervals, "transcription.intervals", "table") if self.intervals is not None else {})
        extra = sorted(set(given) - set(PHASES))
        if extra:
            raise InvalidInput(f"transcription.intervals: unknown phase(s) {extra}; valid: {', '.join(PHASES)}")
        for key, n in given.items():
            if isinstance(n, bool) or not isinstance(n, numbers.Integral) or n < 2:
                raise InvalidInput(f"transcription.intervals.{key} = {n!r} is not allowed: an integer >= 2")
            intervals[key] = int(n)
        object.__setattr__(self, "intervals", intervals)
        points = {p: self.transcription.points(intervals[p]) for p in PHASES}
        total = self.n_hops * sum(points.values())
        if total > MAX_COLLOCATION_POINTS:
            per_hop = " + ".join(f"{points[p]} ({p})" for p in PHASES)
            hops = f"{self.n_hops} hops x " if self.n_hops > 1 else ""
            raise InvalidInput(
                f"transcription.intervals = {intervals}: the NLP would have {hops}{per_hop} = {total} state points "
                f"({self.transcription.describe()['method']}), more than the largest allowed, "
                f"{MAX_COLLOCATION_POINTS}: building its solver takes minutes that Ctrl-C cannot interrupt "
                "(measured: 1203 points, 9 s to build and IPOPT stalled). Use fewer intervals"
                + (" or hops" if self.n_hops > 1 else "") + " (the shipped 20/15/20 agree with 120 per phase to 0.02 % in TWR_cyc)")
        self._check_terms(kind)

    def _check_terms(self, kind: ProblemKind) -> None:
        """Validate the user constraints, the objective terms and the apex tilt bound."""
        from mhrtrajopt.ocp.constraints import Bound, Expression
        from mhrtrajopt.ocp.objectives import Builtin, Lagrange, Mayer

        constraints = tuple(self.constraints)
        for c in constraints:
            if not isinstance(c, (Bound, Expression)):
                raise InvalidInput(f"constraints: {c!r} is not a Bound or an Expression (mhrtrajopt.ocp.constraints)")
        object.__setattr__(self, "constraints", constraints)
        extra = tuple(self.extra_objectives)
        for t in extra:
            if not isinstance(t, (Builtin, Mayer, Lagrange)):
                raise InvalidInput(f"extra_objectives: {t!r} is not a Builtin, Mayer or Lagrange term "
                                   "(mhrtrajopt.ocp.objectives)")
        object.__setattr__(self, "extra_objectives", extra)
        w = typed(self.objective_weight, "objective_weight", "number")
        if not (math.isfinite(w) and w >= 0):
            raise InvalidInput(f"objective_weight = {w!r} must be a finite number >= 0")
        object.__setattr__(self, "objective_weight", float(w))
        if kind is ProblemKind.PLANAR and self.apex_tilt_max is None:
            object.__setattr__(self, "apex_tilt_max", DEFAULT_APEX_TILT_MAX)
        if self.apex_tilt_max is not None:
            t = typed(self.apex_tilt_max, "apex_tilt_max", "number")
            if not (0 < t <= math.pi / 2):
                raise InvalidInput(f"apex_tilt_max = {t!r} rad is not allowed: it lies in (0, pi/2]")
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
        if self.apex_tilt_max is not None and self.apex_tilt_max < math.pi / 2 and self.kind is ProblemKind.PLANAR:
            defaults = (Bound("theta", "drop.start", -self.apex_tilt_max, self.apex_tilt_max, name="apex tilt"),)
        return defaults + self.constraints

    # ---- derived -----------------------------------------------------------
    @property
    def n_hops(self) -> int:
        """Number of hops optimised (``hops`` for a chain, 1 otherwise)."""
        return self.hops if self.kind is ProblemKind.CHAIN else 1

    @property
    def vertical(self) -> bool:
        """True when the motion is held vertical (every kind but planar)."""
        return self.kind is not ProblemKind.PLANAR

    @property
    def periodic(self) -> bool:
        """True when the last apex repeats the first (kinds periodic and planar)."""
        return self.kind in (ProblemKind.PERIODIC, ProblemKind.PLANAR)

    @property
    def start_height(self) -> float:
        """Apex height the problem starts from [m] (``height`` when periodic, else ``h_start``)."""
        return self.height if self.periodic else self.h_start

    @property
    def end_height(self) -> float:
        """Apex height the problem ends at [m] (``height`` when periodic, else ``h_end``)."""
        return self.height if self.periodic else self.h_end

    @property
    def ocp_description(self):
        """The model the optimiser plans on: the robot's model, restricted to a vertical hop for vertical kinds
        (:meth:`~mhrtrajopt.model.protocol.ModelDescription.vertical_model`; no structurally dependent rows)."""
        model = self.robot.model
        return model.vertical_model() if self.vertical and hasattr(model, "vertical_model") else model

    @property
    def alpha_limit(self) -> float:
        """The thrust-to-weight limit in force [-]."""
        return self.robot.alpha_max if self.alpha_max is None else self.alpha_max

    def phase_transcription(self, phase: str) -> Transcription:
        """The transcription of ``phase`` with its interval count.

        Parameters
        ----------
        phase : str
            A phase name (``drop``, ``stance``, ``rebound``).

        Returns
        -------
        Transcription
        """
        return dataclasses.replace(self.transcription, intervals=self.intervals[phase])

    def structure(self) -> tuple:
        """What the built NLP depends on (problems with equal structure share one NLP)."""
        return (
            self.kind, self.n_hops, self.objective, self.motor_model, self.thrust_rate_penalty > 0,
            tuple(sorted(self.thrust_enabled.items())), tuple(sorted(self.transcription.describe().items())),
            tuple(sorted(self.intervals.items())), self.ocp_description.name,
            tuple(c.structure() for c in self.all_constraints),
            tuple(repr(sorted(t.describe().items())) for t in self.objective_terms),
        )

    def with_values(self, **changes: Any) -> "HopProblem":
        """A copy with some fields changed (validated again).

        Parameters
        ----------
        **changes : Any
            New values by field name [SI].

        Returns
        -------
        HopProblem

        Raises
        ------
        InvalidInput
            A new value is invalid.
        """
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
            "verification": dataclasses.asdict(self.verification),
            "model": self.ocp_description.name,
            "constraints": [c.describe() for c in self.all_constraints],
            "objective_terms": [t.describe() for t in self.objective_terms],
        }


_TOP_KEYS = {
    "name", "kind", "robot", "height", "h_start", "h_end", "hops", "distance", "objective", "motor_model",
    "alpha_max_pct", "thrust_rate_penalty", "thrust_enabled", "transcription", "solver", "verification",
    "description", "constraints", "apex_tilt_max_deg",
}
_TRANSCRIPTION_KEYS = {"method", "degree", "intervals"}
_SOLVER_KEYS = {f.name for f in dataclasses.fields(SolverSettings)}
#: Type of every top-level key of a problem file (tables are checked key by key where they are read).
_TOP_TYPES = {
    "name": "string", "kind": "string", "height": "number", "h_start": "number", "h_end": "number",
    "hops": "integer", "distance": "number", "motor_model": "string", "apex_tilt_max_deg": "number",
    "alpha_max_pct": "number", "thrust_rate_penalty": "number", "thrust_enabled": "table",
    "transcription": "table", "solver": "table", "verification": "table", "description": "string",
}


def _check_keys(table: Mapping[str, Any], valid: set[str], where: str) -> None:
    unknown = sorted(set(table) - valid)
    if unknown:
        raise InvalidInput(f"{where}: unknown key(s) {unknown}; valid keys: {', '.join(sorted(valid))}")


def problem_from_mapping(data: Mapping[str, Any], *, base_dir: Path | None = None,
                         source: str = "problem") -> HopProblem:
    """Build a problem from a parsed problem file (see the module docstring).

    Raises
    ------
    InvalidInput
        An unknown key, a value of the wrong type (nothing is coerced) or out
        of range; the message names the source, the key, the value and what
        is allowed.
    """
    data = dict(data)
    try:
        _check_keys(data, _TOP_KEYS, source)
        for key, kind in _TOP_TYPES.items():
            if key in data:
                typed(data[key], key, kind)
        if "kind" not in data:
            raise InvalidInput(f"missing key 'kind'; valid kinds: {', '.join(k.value for k in ProblemKind)}")
        robot_spec = data.get("robot", "R1")
        if isinstance(robot_spec, Mapping):
            from mhrtrajopt.model.parameters import robot_from_mapping

            robot = robot_from_mapping(robot_spec, source=f"{source} [robot]")
        else:
            if not isinstance(robot_spec, str):
                raise InvalidInput(f"robot = {robot_spec!r} ({_type_name(robot_spec)}) is not allowed: give a preset "
                                   "name (\"R1\", \"R2\"), a robot .toml path (a string) or a [robot] table")
            spec = robot_spec
            if base_dir is not None and spec.endswith(".toml") and not Path(spec).is_absolute():
                spec = str(base_dir / spec)
            robot = resolve_robot(spec)
        tr = dict(data.get("transcription", {}))
        _check_keys(tr, _TRANSCRIPTION_KEYS, f"{source} [transcription]")
        method = TranscriptionMethod.parse(typed(tr.get("method", "hermite-simpson"), "transcription.method", "string"))
        degree = typed(tr.get("degree", 3), "transcription.degree", "integer")
        intervals = dict(typed(tr.get("intervals", {}), "transcription.intervals", "table"))
        for key, n in intervals.items():
            typed(n, f"transcription.intervals.{key}", "integer")
        transcription = make_transcription(method, 10, degree)  # the intervals per phase replace the 10
        solver = dict(data.get("solver", {}))
        _check_keys(solver, _SOLVER_KEYS, f"{source} [solver]")
        alpha_pct = data.get("alpha_max_pct")
        motor_model = MotorModel.parse(data.get("motor_model", "lag"), "motor_model")
        constraints = _constraints(data.get("constraints", []), robot, motor_model, source)
        objective, weight, extra = _objective(data.get("objective", "twr_cyc"), source)
        tilt = data.get("apex_tilt_max_deg")
        return HopProblem(
            kind=ProblemKind.parse(data["kind"], "kind"),
            robot=robot,
            height=data.get("height"),
            h_start=data.get("h_start"),
            h_end=data.get("h_end"),
            hops=data.get("hops", 1),
            distance=data.get("distance", 0.0),
            objective=objective,
            objective_weight=weight,
            extra_objectives=extra,
            constraints=constraints,
            apex_tilt_max=None if tilt is None else math.radians(tilt),
            motor_model=motor_model,
            alpha_max=None if alpha_pct is None else alpha_pct / 100.0,
            thrust_rate_penalty=data.get("thrust_rate_penalty", 0.0),
            thrust_enabled=data.get("thrust_enabled", {}),
            transcription=transcription,
            intervals=intervals,
            solver=SolverSettings(**solver),
            name=data.get("name", "hop"),
            verification=VerificationTolerances.from_mapping(data.get("verification", {})),
        )
    except (ValueError, TypeError) as err:
        msg = str(err)
        raise InvalidInput(msg if msg.startswith(source) else f"{source}: {msg}") from None


def _constraints(tables: Any, robot: Any, motor_model: MotorModel, source: str) -> tuple:
    """The ``[[constraints]]`` tables of a problem file."""
    from mhrtrajopt.ocp.constraints import constraint_from_mapping
    from mhrtrajopt.ocp.points import quantity_names

    if not isinstance(tables, list):
        raise InvalidInput(f"constraints = {tables!r} ({_type_name(tables)}) is not allowed: use [[constraints]] tables")
    units = quantity_names(robot.model, motor_model is MotorModel.LAG)
    return tuple(constraint_from_mapping(t, source=f"{source} [[constraints]] #{k + 1}", units=units)
                 for k, t in enumerate(tables))


def _objective(value: Any, source: str) -> tuple[str, float, tuple]:
    """``(built-in objective, its weight, extra terms)`` from the ``objective`` key of a problem file."""
    from mhrtrajopt.ocp.objectives import Builtin, parse_objective

    if isinstance(value, str):
        return Objective.parse(value, "objective").value, 1.0, ()
    if not isinstance(value, list):
        raise InvalidInput(f"objective = {value!r} ({_type_name(value)}) is not allowed: give a built-in objective "
                           f"name ({', '.join(o.value for o in Objective)}) or a list of {{term, weight}} tables")
    terms = parse_objective(value, source=f"{source}: objective")
    first = terms[0]
    if first.name.value not in {o.value for o in Objective}:
        raise InvalidInput(f"{source}: objective: the first term must be one of "
                           f"{', '.join(o.value for o in Objective)} (got {first.name.value!r})")
    return first.name.value, first.weight, tuple(t for t in terms[1:] if isinstance(t, Builtin))


def load_problem(path: str | Path) -> HopProblem:
    """Read a problem TOML file (errors name the key, the value and what is allowed).

    Without a ``name`` key the problem is named after the file (characters
    that are not file-name safe become ``_``); a given ``name`` must be
    file-name safe (see :data:`NAME_PATTERN`).

    Parameters
    ----------
    path : str or Path
        The problem file (a robot file it names is found relative to its folder).

    Returns
    -------
    HopProblem

    Raises
    ------
    InvalidInput
        The file cannot be read or parsed, or a key or value is invalid.
    """
    path = Path(path)
    data = read_toml(path, "problem")
    data.setdefault("name", _safe_name(path.stem))
    return problem_from_mapping(data, base_dir=path.parent, source=f"problem file {path.name!r}")
