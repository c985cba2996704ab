"""The model interface every hopping-robot model implements (:class:`HopModel`).

A model of the rotor-assisted hopper family is a hybrid system whose hop,
apex to apex, runs through the phases ``drop -> stance -> rebound``, joined
by the transitions ``touchdown``, ``liftoff`` and ``apex``. A model says, once
and as CasADi Functions:

* per phase (:class:`PhaseModel`): the state layout, the per-phase
  constants fixed on entry (the foot position in stance), the dynamics, the
  energy and impulse rates (:data:`RATES`), the observation every other
  module reads (:data:`OBSERVATION`), the locomotion energy, and the path
  checks (inequalities ``g >= 0`` the simulator watches and the optimiser
  imposes);
* per transition (:class:`Transition`): the guard that ends the source phase,
  the reset map into the target phase with its energy loss and impulse, and
  the conditions on the impulse;
* the actuators (layout, collective and differential thrust, rotor power,
  what a vertical hop holds at zero) and the drawing points.

A model may have more phases than the three of the nominal hop, entered by
*alternative* transitions that only the simulator follows (the hopper's
``early_flight``: the foot leaves the ground while the bands are still
stretched, until the leg hits its stop). The optimiser plans the nominal
sequence and imposes the conditions that keep the hop on it.

The simulator (:mod:`mhrtrajopt.sim`), the optimiser (:mod:`mhrtrajopt.ocp`),
the verification and the plots use only this interface, so a new model
(the rotor-assisted SLIP of :mod:`mhrtrajopt.model.slip`, say) needs no edits
in them. Every Function takes the parameter vector ``p`` of the model's
robot (``robot.to_vector()``, in ``model.parameter_names`` order).

Function signatures (inputs -> outputs, all dense column vectors):

* ``PhaseModel.dynamics``: ``(x, F, p, c) -> (xdot)``, ``F`` the actual actuator forces
* ``PhaseModel.rates``: ``(x, F, p, c) -> (rates)`` in :data:`RATES` order
* ``PhaseModel.observe``: ``(x, F, p, c) -> (obs)`` in :data:`OBSERVATION` order
* ``PhaseModel.energy``: ``(x, p, c) -> (LE)`` [J]
* ``PathCheck.function``: ``(x, F, p, c) -> (g)``, satisfied when every row is ``>= 0``
* ``Transition.guard``: ``(x, F, p, c) -> (g)``; the transition fires when ``g`` falls through 0
* ``Transition.reset``: ``(x, p, c) -> (x_plus, c_plus, energy_loss, impulse)``
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Callable, Literal, Protocol, Sequence, runtime_checkable

import casadi as ca

from mhrtrajopt.model.layout import Layout, Variable

__all__ = [
    "RATES",
    "OBSERVATION",
    "HOP_PHASES",
    "HOP_TRANSITIONS",
    "PathCheck",
    "PhaseModel",
    "Transition",
    "Actuators",
    "Drawing",
    "HopModel",
    "ModelDescription",
]

#: Energy and impulse rates integrated over each phase (the energy ledger and the paper's metrics).
RATES = Layout.of(
    Variable("U1", "N", description="collective thrust; its integral is the thrust impulse"),
    Variable("rotor_power", "W", description="rotor electrical power (momentum theory)"),
    Variable("thrust_power", "W", description="mechanical power of the thrust, Q_thrust . q'"),
    Variable("drag_power", "W", description="power dissipated by air drag (>= 0)"),
    Variable("damping_power", "W", description="power dissipated in the leg's damping (>= 0)"),
)

#: What every phase of every model reports: the quantities plots, policies, verification and
#: user constraints read by name. Phases where an entry has no meaning report 0 (``r`` in flight).
OBSERVATION = Layout.of(
    Variable("x", "m", description="horizontal position of the centre of mass"),
    Variable("y", "m", description="height of the centre of mass"),
    Variable("theta", "rad", description="leg angle from vertical, positive counter-clockwise"),
    Variable("r", "m", description="leg deflection (band stretch; 0 in flight)"),
    Variable("vx", "m/s", description="horizontal velocity of the centre of mass"),
    Variable("vy", "m/s", description="vertical velocity of the centre of mass"),
    Variable("omega", "rad/s", description="leg angular rate"),
    Variable("rdot", "m/s", description="rate of the leg deflection"),
    Variable("U1", "N", description="collective thrust"),
    Variable("U2", "N", description="differential thrust (pitch input)"),
    Variable("Fx", "N", description="horizontal ground force at the foot (0 in flight)"),
    Variable("Fy", "N", description="vertical ground force at the foot (0 in flight)"),
    Variable("foot_x", "m", description="horizontal foot position"),
    Variable("foot_y", "m", description="foot height above the ground"),
)

#: The phases of one hop, apex to apex, in order.
HOP_PHASES = ("drop", "stance", "rebound")
#: The transitions of one hop: (name, source phase, target phase).
HOP_TRANSITIONS = (("touchdown", "drop", "stance"), ("liftoff", "stance", "rebound"), ("apex", "rebound", "drop"))


@dataclass(frozen=True)
class PathCheck:
    """An inequality ``g(x, F, p, c) >= 0`` (every row) that must hold throughout a phase.

    Parameters
    ----------
    name : str
        What is checked, e.g. ``"friction cone"``.
    rows : tuple of str
        A label per row of ``g`` (for constraint diagnostics).
    function : casadi.Function
        ``(x, F, p, c) -> (g)``.
    violation : str or None
        The simulator's violation kind when ``min(g)`` falls through 0
        (``None``: the simulator does not watch it).
    terminal : bool
        The model cannot go on past the violation (the hop ends even when
        violations are only recorded).
    optimise : bool
        The optimiser imposes the rows at every collocation point.
    scale : casadi.Function or None
        ``(x, F, p, c) -> (s)``: the size of the quantities compared [units of g], so that
        a check counts as violated only when ``min(g) < -FRICTION_RTOL * s`` (1e-9: numerically
        zero forces are not a violation). None: no tolerance.
    """

    name: str
    rows: tuple[str, ...]
    function: ca.Function
    violation: str | None = None
    terminal: bool = False
    optimise: bool = True
    scale: ca.Function | None = None


@dataclass(frozen=True)
class PhaseModel:
    """One phase of a hop (see the module docstring for the Function signatures)."""

    name: str
    contact: bool
    state: Layout
    constants: Layout
    dynamics: ca.Function
    rates: ca.Function
    observe: ca.Function
    energy: ca.Function
    checks: tuple[PathCheck, ...] = ()
    #: the hop phase a thrust policy sees during this phase (its own name for the nominal phases;
    #: ``"rebound"`` for an early flight, which is airborne like the rebound)
    policy_phase: str = ""

    def __post_init__(self) -> None:
        if not self.policy_phase:
            object.__setattr__(self, "policy_phase", self.name)
        if self.policy_phase not in HOP_PHASES:
            raise ValueError(f"phase {self.name!r}: policy_phase = {self.policy_phase!r}; valid: {', '.join(HOP_PHASES)}")

    @property
    def nx(self) -> int:
        """Size of the mechanical state."""
        return self.state.size


@dataclass(frozen=True)
class Transition:
    """A transition between two phases (see the module docstring for the Function signatures).

    Parameters
    ----------
    name, source, target : str
        Transition and phase names.
    guard : casadi.Function
        ``(x, F, p, c) -> (g)``: ends the source phase when it falls through 0.
    reset : casadi.Function
        The map into the target phase, its kinetic-energy loss [J] and
        impulse at the foot [N s] (zeros when there is none).
    at_entry : {"fire", "violation"}
        What it means when the guard is already at or below 0, and falling, as the source
        phase begins: the transition happens at once (``"fire"``, e.g. a liftoff
        straight after touchdown) or the hop cannot go on (``"violation"``).
    entry_violation : str or None
        The violation kind for ``at_entry = "violation"``.
    end_conditions : casadi.Function or None
        ``(x, p, c) -> (h)``: rows ``h >= 0`` the optimiser imposes at the end
        of the source phase (the guard's direction, e.g. ``r' <= 0`` at liftoff).
    end_labels : tuple of str
        Labels of the rows of ``end_conditions``.
    impulse_checks : casadi.Function or None
        ``(x, p, c) -> (g)``: conditions ``g >= 0`` on the impulse (unilateral,
        friction cone) that both the simulator and the optimiser check.
    impulse_labels : tuple of str
        Labels of the rows of ``impulse_checks``.
    impulse_violation : str or None
        The simulator's violation kind when an impulse check fails.
    guard_label : str
        What the guard's zero means, for constraint labels (``"foot height = 0"``).
    """

    name: str
    source: str
    target: str
    guard: ca.Function
    reset: ca.Function
    at_entry: Literal["fire", "violation"] = "fire"
    entry_violation: str | None = None
    end_conditions: ca.Function | None = None
    end_labels: tuple[str, ...] = ()
    impulse_checks: ca.Function | None = None
    impulse_labels: tuple[str, ...] = ()
    impulse_violation: str | None = None
    guard_label: str = "guard = 0"


@dataclass(frozen=True)
class Actuators:
    """The thrust actuators of a model.

    Parameters
    ----------
    layout : Layout
        The actuator forces (e.g. motor-pair thrusts ``F12, F34``) [N]; each
        lies in ``[0, limit(robot)]``.
    collective : casadi.Function
        ``(F) -> (U1, U2)``: collective and differential thrust [N].
    command : casadi.Function
        ``(U1, U2) -> (F)``: the actuator forces that give ``(U1, U2)``
        (before clipping to the limits).
    rotor_power : casadi.Function
        ``(F, p) -> (P)`` electrical power of the rotors [W].
    limit : callable
        ``robot -> float``: the largest force of one actuator [N].
    vertical : casadi.Function
        ``(F) -> (res)``: residuals that are 0 when the thrust holds the robot
        upright (``F12 - F34`` for the hopper; empty when there is nothing to hold).
    """

    layout: Layout
    collective: ca.Function
    command: ca.Function
    rotor_power: ca.Function
    limit: Callable[[Any], float]
    vertical: ca.Function

    @property
    def size(self) -> int:
        """Number of actuators."""
        return self.layout.size


@dataclass(frozen=True)
class Drawing:
    """What a figure or animation draws.

    Parameters
    ----------
    points : casadi.Function
        ``(q, p) -> (P)``: ``2 x n`` positions [m] of named points from
        ``q = [x, y, r, theta]`` (observation entries).
    names : tuple of str
        Names of the ``n`` points.
    segments : tuple of (int, int)
        Pairs of point indices joined by a line (the leg, the body).
    """

    points: ca.Function
    names: tuple[str, ...]
    segments: tuple[tuple[int, int], ...]


@runtime_checkable
class HopModel(Protocol):
    """The interface of a hopping-robot model (see the module docstring)."""

    name: str
    parameter_names: tuple[str, ...]
    phases: dict[str, PhaseModel]
    transitions: dict[str, Transition]
    actuators: Actuators
    drawing: Drawing
    apex_state: ca.Function
    vertical_states: tuple[str, ...]
    periodic_states: tuple[str, ...]
    weight: ca.Function

    def phase(self, name: str) -> PhaseModel:
        """The phase named ``name``.

        Parameters
        ----------
        name : str
            A phase name (``"flight"``, ``"stance"``, ...).

        Returns
        -------
        PhaseModel
        """
        ...

    def transition_from(self, phase: str) -> Transition:
        """The nominal transition that ends ``phase``.

        Parameters
        ----------
        phase : str
            The name of the phase the transition leaves.

        Returns
        -------
        Transition
        """
        ...

    def transitions_from(self, phase: str) -> tuple[Transition, ...]:
        """Every transition that can end ``phase``: the nominal one first (if any), then the alternatives.

        Parameters
        ----------
        phase : str
            The name of the phase the transitions leave.

        Returns
        -------
        tuple of Transition
        """
        ...


@dataclass(frozen=True, eq=False)
class ModelDescription:
    """A :class:`HopModel` given by its parts (what the built-in models are).

    Parameters
    ----------
    name : str
        Model name (``"hopper"``, ``"slip"``).
    parameter_names : tuple of str
        Order of the parameter vector ``p``.
    phases : dict
        :class:`PhaseModel` by name: ``drop``, ``stance``, ``rebound`` and any further
        phases reached by alternative transitions.
    transitions : dict
        :class:`Transition` by name: ``touchdown``, ``liftoff``, ``apex`` and the alternatives.
    actuators : Actuators
    drawing : Drawing
    apex_state : casadi.Function
        ``(h, theta, vx, omega, p) -> (z)``: the flight state at an apex with
        foot clearance ``h`` [m], leg angle ``theta`` [rad], horizontal speed
        ``vx`` [m/s] and leg rate ``omega`` [rad/s].
    vertical_states : tuple of str
        Flight-state entries a vertical hop holds at 0 at its apex.
    periodic_states : tuple of str
        Flight-state entries equal at both apexes of a periodic hop (beside
        the height and the distance, which are imposed separately).
    weight : casadi.Function
        ``(p) -> (W)``: the robot's weight [N] (thrust-to-weight ratios divide by it).
    vertical_builder : callable, optional
        ``() -> ModelDescription``: the model restricted to a vertical hop
        (:func:`mhrtrajopt.model.restrict.restricted_model`), which the optimiser
        plans vertical problems on (no structurally dependent rows).
    """

    name: str
    parameter_names: tuple[str, ...]
    phases: dict[str, PhaseModel]
    transitions: dict[str, Transition]
    actuators: Actuators
    drawing: Drawing
    apex_state: ca.Function
    vertical_states: tuple[str, ...]
    periodic_states: tuple[str, ...]
    weight: ca.Function
    #: builds the model restricted to a vertical hop (None: the model has no smaller vertical form)
    vertical_builder: Callable[[], "ModelDescription"] | None = field(default=None, repr=False)
    _by_source: dict = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        missing = [p for p in HOP_PHASES if p not in self.phases]
        if missing:
            raise ValueError(f"model {self.name!r} lacks the phase(s) {missing}; a hop needs {', '.join(HOP_PHASES)}")
        by_source = {}
        for name, source, target in HOP_TRANSITIONS:
            tr = self.transitions.get(name)
            if tr is None or (tr.source, tr.target) != (source, target):
                raise ValueError(f"model {self.name!r} needs the transition {name!r} from {source!r} to {target!r}")
            by_source[source] = tr
        for tr in self.transitions.values():
            if tr.source not in self.phases or tr.target not in self.phases:
                raise ValueError(f"model {self.name!r}: transition {tr.name!r} joins unknown phases "
                                 f"{tr.source!r} -> {tr.target!r}; phases: {', '.join(self.phases)}")
        flight = self.phases["rebound"].state
        for n in self.vertical_states + self.periodic_states:
            flight.index(n)
        for ph in self.phases.values():
            unobserved = [n for n in ph.state.names if n not in OBSERVATION]
            if unobserved:
                raise ValueError(f"model {self.name!r} phase {ph.name!r}: state entries {unobserved} are not "
                                 f"observation names ({', '.join(OBSERVATION.names)}); every state entry is "
                                 "observed under its own name")
        object.__setattr__(self, "_by_source", by_source)

    def phase(self, name: str) -> PhaseModel:
        """The phase named ``name``; an unknown name lists the valid ones.

        Parameters
        ----------
        name : str
            A phase name (``"flight"``, ``"stance"``, ...).

        Returns
        -------
        PhaseModel

        Raises
        ------
        KeyError
            The model has no phase ``name``.
        """
        try:
            return self.phases[name]
        except KeyError:
            raise KeyError(f"model {self.name!r} has no phase {name!r}; valid: {', '.join(self.phases)}") from None

    def transition_from(self, phase: str) -> Transition:
        """The nominal transition that ends ``phase``.

        Parameters
        ----------
        phase : str
            The name of the phase the transition leaves.

        Returns
        -------
        Transition
        """
        return self._by_source[phase]

    def vertical_model(self) -> "ModelDescription":
        """The model restricted to a vertical hop (the optimiser's form of vertical problems), or itself."""
        return self if self.vertical_builder is None else self.vertical_builder()

    def transitions_from(self, phase: str) -> tuple[Transition, ...]:
        """Every transition that can end ``phase``: the nominal one first (if any), then the alternatives.

        Parameters
        ----------
        phase : str
            The name of the phase the transitions leave.

        Returns
        -------
        tuple of Transition
        """
        nominal = self._by_source.get(phase)
        others = tuple(tr for tr in self.transitions.values() if tr.source == phase and tr is not nominal)
        return ((nominal,) if nominal is not None else ()) + others

    def __repr__(self) -> str:
        return f"<ModelDescription {self.name!r}: phases {', '.join(self.phases)}>"


def phase_function(name: str, x: ca.SX, F: ca.SX, p: ca.SX, c: ca.SX, out: ca.SX, out_name: str) -> ca.Function:
    """``ca.Function(name, [x, F, p, c], [out])`` with the interface's input names."""
    return ca.Function(name, [x, F, p, c], [out], ["x", "F", "p", "c"], [out_name])


def guard_function(name: str, x: ca.SX, F: ca.SX, p: ca.SX, c: ca.SX, g: ca.SX) -> ca.Function:
    """``ca.Function(name, [x, F, p, c], [g])`` with the interface's names (a transition guard)."""
    return ca.Function(name, [x, F, p, c], [g], ["x", "F", "p", "c"], ["g"])


def state_function(name: str, x: ca.SX, p: ca.SX, c: ca.SX, outs: Sequence[ca.SX],
                   out_names: Sequence[str]) -> ca.Function:
    """``ca.Function(name, [x, p, c], outs)`` with the interface's input names."""
    return ca.Function(name, [x, p, c], list(outs), ["x", "p", "c"], list(out_names))
