"""Build the multi-phase hop NLP once per problem structure.

The NLP has, per hop, the model's phases drop, stance and rebound, each with
its own states, controls and free duration, discretised by the problem's
transcription. Named links (:mod:`mhrtrajopt.ocp.links`) join them: the
model's touchdown and liftoff transitions (guard and reset map), the apex,
the start and end heights, periodicity and the distance per hop. Each phase's
path checks hold at every collocation point (friction cone and ``F_y >= 0``
in stance, the foot above the ground in flight), user constraints where the
problem puts them (:mod:`mhrtrajopt.ocp.constraints`), and the objective is a
weighted sum of terms (:mod:`mhrtrajopt.ocp.objectives`).

The NLP parameter vector is ``[robot parameters (model order), h_start,
h_end, distance]``; the thrust limit, the duration bounds and the bounds of
user constraints are variable or constraint bounds, which IPOPT takes at
solve time. So re-solving for another height, friction coefficient, thrust
limit or robot of the same model reuses the built solver.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any

import casadi as ca
import numpy as np

from mhrtrajopt.model.protocol import HOP_PHASES, OBSERVATION, RATES, HopModel
from mhrtrajopt.ocp.links import default_links
from mhrtrajopt.ocp.phases import OCPModel, OCPPhase, ocp_model
from mhrtrajopt.ocp.problem import HopProblem, MotorModel
from mhrtrajopt.ocp.transcription import PhaseGrid

__all__ = ["HopNLP", "build_nlp", "PhaseBlock", "BuildContext", "N_EXTRA_PARAMETERS", "parameter_vector"]

#: h_start, h_end, distance after the robot parameters
N_EXTRA_PARAMETERS = 3


class _Vars:
    """Decision-variable blocks with bounds set at solve time."""

    def __init__(self) -> None:
        self.blocks: list[tuple[str, ca.SX]] = []

    def new(self, name: str, rows: int, cols: int) -> ca.SX:
        sym = ca.SX.sym(name, rows, cols)
        self.blocks.append((name, sym))
        return sym

    def layout(self) -> dict[str, tuple[int, tuple[int, int]]]:
        out, offset = {}, 0
        for name, sym in self.blocks:
            out[name] = (offset, sym.shape)
            offset += sym.numel()
        return out

    def vector(self) -> ca.SX:
        return ca.vertcat(*[ca.vec(sym) for _, sym in self.blocks])


class _Constraints:
    """Constraint rows with their bounds and a label for each block."""

    def __init__(self) -> None:
        self.exprs: list[ca.SX] = []
        self.lb: list[np.ndarray] = []
        self.ub: list[np.ndarray] = []
        self.labels: list[tuple[str, int, int]] = []  # (label, start row, count)
        self.rows = 0

    def add(self, label: str, expr: ca.SX, lb: float = 0.0, ub: float = 0.0) -> tuple[int, int]:
        """Add rows ``lb <= expr <= ub``; returns ``(first row, count)``."""
        expr = ca.vec(expr)
        n = expr.numel()
        if n == 0:
            return self.rows, 0
        self.exprs.append(expr)
        self.lb.append(np.full(n, lb, dtype=float))
        self.ub.append(np.full(n, ub, dtype=float))
        self.labels.append((label, self.rows, n))
        self.rows += n
        return self.rows - n, n

    def label_of(self, row: int) -> tuple[str, int]:
        for label, start, n in self.labels:
            if start <= row < start + n:
                return label, row - start
        raise IndexError(row)


@dataclass(frozen=True)
class PhaseBlock:
    """Where one phase of one hop lives in the NLP."""

    hop: int
    phase: OCPPhase
    grid: PhaseGrid
    x_name: str
    u_name: str
    T_name: str
    T: ca.SX = field(repr=False)
    c: ca.SX = field(repr=False)  # the phase constants (the foot position in stance), from the entry transition
    #: the rows of ``g`` with this phase's collocation defects: ``(first row, count)``
    defect_rows: tuple[int, int] = (0, 0)
    #: per row of the phase's path function, its rows of ``g`` (one per evaluated point): ``(first row, count)``
    path_rows: tuple[tuple[int, int], ...] = ()
    #: the states and controls the phase Function was evaluated at (one column per evaluated point)
    evaluated_at: tuple[ca.SX, ca.SX] | None = field(default=None, repr=False)

    @property
    def name(self) -> str:
        """Phase name."""
        return self.phase.name

    @property
    def kind(self) -> str:
        """``"stance"`` for a contact phase, ``"flight"`` otherwise."""
        return "stance" if self.phase.model.contact else "flight"

    @property
    def start(self) -> ca.SX:
        """The phase state at the phase start (first grid column)."""
        return self.grid.X[:, 0]

    @property
    def end(self) -> ca.SX:
        """The phase state at the phase end (last grid column)."""
        return self.grid.X[:, -1]

    @property
    def mech_start(self) -> ca.SX:
        """The mechanical state (the model's ``x``) at the phase start."""
        return self.grid.X[: self.phase.model.nx, 0]

    @property
    def mech_end(self) -> ca.SX:
        """The mechanical state (the model's ``x``) at the phase end."""
        return self.grid.X[: self.phase.model.nx, -1]

    @property
    def forces_start(self) -> ca.SX:
        """The actual actuator forces at the phase start [N] (empty without the motor lag)."""
        return self.grid.X[self.phase.model.nx:, 0]

    @property
    def forces_end(self) -> ca.SX:
        """The actual actuator forces at the phase end [N] (empty without the motor lag)."""
        return self.grid.X[self.phase.model.nx:, -1]


@dataclass
class BuildContext:
    """The NLP under construction: what links, constraints and objective terms add to."""

    problem: HopProblem
    model: HopModel
    ocp: OCPModel
    P: ca.SX
    V: _Vars = field(default_factory=_Vars)
    G: _Constraints = field(default_factory=_Constraints)
    report: dict[str, ca.SX] = field(default_factory=dict)
    blocks: list[PhaseBlock] = field(default_factory=list)

    def __post_init__(self) -> None:
        n_p = len(self.model.parameter_names)
        self.p = self.P[:n_p]
        self.h_start, self.h_end, self.distance = self.P[n_p], self.P[n_p + 1], self.P[n_p + 2]
        self.weight = self.model.weight(self.p)

    @property
    def lag(self) -> bool:
        """Whether the NLP carries the first-order motor lag (the actual forces are states)."""
        return self.ocp.lag

    @property
    def n_hops(self) -> int:
        """Number of hops of the problem."""
        return self.problem.n_hops

    def block(self, hop: int, phase: str) -> PhaseBlock:
        """The block of ``phase`` in hop ``hop`` (negative hops count from the end).

        Parameters
        ----------
        hop : int
            Hop index (0-based; negative from the end).
        phase : str
            Phase name.

        Returns
        -------
        PhaseBlock

        Raises
        ------
        KeyError
            The hop has no such phase.
        """
        hop = hop % self.n_hops
        for b in self.blocks:
            if b.hop == hop and b.name == phase:
                return b
        raise KeyError(f"no phase {phase!r} in hop {hop}")

    def observations(self, block: PhaseBlock, cols: list[int] | np.ndarray) -> ca.SX:
        """The model's observation at columns ``cols`` of a block (``len(OBSERVATION) x len(cols)``).

        Parameters
        ----------
        block : PhaseBlock
            A phase block of the NLP.
        cols : list of int or numpy.ndarray
            Grid columns (negative from the end).

        Returns
        -------
        casadi.SX
        """
        cols = [int(c) % block.grid.X.shape[1] for c in cols]
        X, U = block.grid.X[:, cols], block.grid.U[:, cols]
        K = len(cols)
        return block.phase.observe.map(K)(X, U, ca.repmat(self.p, 1, K), ca.repmat(block.c, 1, K))

    def observe(self, block: PhaseBlock, col: int, name: str) -> ca.SX:
        """Observation entry ``name`` at one column of a block.

        Parameters
        ----------
        block : PhaseBlock
            A phase block of the NLP.
        col : int
            Grid column (negative from the end).
        name : str
            An entry of the model's observation layout.

        Returns
        -------
        casadi.SX
        """
        return OBSERVATION.get(self.observations(block, [col]), name)

    def forces_at(self, block: PhaseBlock, col: int) -> ca.SX:
        """The actual actuator forces at one column of a block.

        Parameters
        ----------
        block : PhaseBlock
            A phase block of the NLP.
        col : int
            Grid column.

        Returns
        -------
        casadi.SX
            The lagged force states with the motor lag, else the controls [N].
        """
        n = self.model.actuators.size
        return block.grid.X[-n:, col] if self.lag else block.grid.U[:, col]


@dataclass
class HopNLP:
    """The built NLP of one problem structure (never mutated by solves)."""

    problem: HopProblem
    ocp: OCPModel
    w: ca.SX
    P: ca.SX
    g: ca.SX
    lbg: np.ndarray
    ubg: np.ndarray
    objective: ca.SX
    layout: dict
    blocks: list[PhaseBlock]
    constraints: _Constraints
    report: ca.Function  # (w, P) -> metrics vector (see report_keys)
    report_keys: list[str]
    build_time: float
    user_rows: list[tuple[int, int, int]] = field(default_factory=list)  # (constraint index, first row, count)

    @property
    def n_w(self) -> int:
        """Number of decision variables."""
        return self.w.numel()

    @property
    def model(self) -> HopModel:
        """The model the NLP was built from."""
        return self.ocp.model

    @property
    def lag(self) -> bool:
        """Whether the NLP carries the first-order motor lag (the actual forces are states)."""
        return self.ocp.lag


def _integral(T: ca.SX, grid: PhaseGrid, values: ca.SX) -> ca.SX:
    w = grid.weights[grid.eval_cols]
    return T * ca.mtimes(values, ca.DM(w))


def _add_phase(ctx: BuildContext, hop: int, name: str, c: ca.SX) -> PhaseBlock:
    """Discretise one phase: variables, defects, path checks, integrals."""
    problem = ctx.problem
    ph = ctx.ocp.phase(name)
    tr = problem.phase_transcription(name)
    prefix = f"h{hop}.{name}"
    T = ctx.V.new(f"{prefix}.T", 1, 1)
    cache = {}

    def dyn(X, U):
        K = X.shape[1]
        out = ph.function.map(K)(X, U, ca.repmat(ctx.p, 1, K), ca.repmat(c, 1, K))
        cache["out"], cache["at"] = out, (X, U)
        return out[0]

    grid = tr.discretise(ctx.V.new, prefix, ph.nx, ph.nu, T, dyn)
    _, rates, path = cache["out"]
    defect_rows = ctx.G.add(f"hop {hop} {name}: collocation defects", grid.defects)
    ints = _integral(T, grid, rates)
    for k, rate in enumerate(RATES.names):
        ctx.report[f"{prefix}.{rate}"] = ints[k]
    ctx.report[f"{prefix}.T"] = T
    path_rows = tuple(ctx.G.add(f"hop {hop} {name}: {label}", path[k, :], 0.0, np.inf)
                      for k, label in enumerate(ph.path_labels))
    if problem.vertical:
        residual = ctx.model.actuators.vertical
        if residual.numel_out(0):
            n_u = grid.u_vars.shape[1]
            ctx.G.add(f"hop {hop} {name}: vertical (no differential thrust)", residual.map(n_u)(grid.u_vars))
    block = PhaseBlock(hop, ph, grid, f"{prefix}.x", f"{prefix}.u", f"{prefix}.T", T, c, defect_rows, path_rows,
                       cache["at"])
    ctx.blocks.append(block)
    return block


def _phase_constants(ctx: BuildContext, hop: int, name: str) -> ca.SX:
    """The constants of a phase: from the reset map of the transition into it (none for the drop)."""
    index = HOP_PHASES.index(name)
    if index == 0:
        return ca.SX(0, 1)
    prev = ctx.block(hop, HOP_PHASES[index - 1])
    tr = ctx.model.transition_from(prev.name)
    _, c_plus, _, _ = tr.reset(prev.mech_end, ctx.p, prev.c)
    return c_plus


def build_nlp(problem: HopProblem) -> HopNLP:
    """Build the NLP for ``problem``'s structure (numbers are parameters/bounds).

    Parameters
    ----------
    problem : HopProblem
        The problem; its structure (kind, hops, transcription, motor model, objective, constraints)
        is built in, its numbers (robot, heights, distance) enter as NLP parameters or bounds.

    Returns
    -------
    HopNLP
    """
    t_start = time.perf_counter()
    model = problem.ocp_description
    ocp = ocp_model(model, problem.motor_model is MotorModel.LAG)
    P = ca.SX.sym("P", len(model.parameter_names) + N_EXTRA_PARAMETERS)
    ctx = BuildContext(problem=problem, model=model, ocp=ocp, P=P)
    links = default_links(problem.n_hops, vertical=problem.vertical, periodic=problem.periodic)
    for i in range(problem.n_hops):
        for name in HOP_PHASES:
            _add_phase(ctx, i, name, _phase_constants(ctx, i, name))
        d, r = ctx.block(i, "drop"), ctx.block(i, "rebound")
        for hop, link in links:
            if hop == i:
                link.add(ctx)
        ctx.report[f"h{i}.LE_start"] = d.phase.model.energy(d.mech_start, ctx.p, d.c)
        ctx.report[f"h{i}.h_start"] = ctx.observe(d, 0, "foot_y")
        ctx.report[f"h{i}.LE_end"] = r.phase.model.energy(r.mech_end, ctx.p, r.c)
        ctx.report[f"h{i}.h_end"] = ctx.observe(r, -1, "foot_y")
    for hop, link in links:
        if hop is None:
            link.add(ctx)
    user_rows = [(k, first, n) for k, c in enumerate(problem.all_constraints) for first, n in c.add(ctx)]

    from mhrtrajopt.ocp.objectives import objective_expression

    objective = objective_expression(ctx)
    ctx.report["objective"] = objective
    w = ctx.V.vector()
    keys = list(ctx.report)
    report_fn = ca.Function("report", [w, P], [ca.vertcat(*[ctx.report[k] for k in keys])], ["w", "P"], ["values"])
    G = ctx.G
    return HopNLP(
        problem=problem, ocp=ocp, w=w, P=P, g=ca.vertcat(*G.exprs), lbg=np.concatenate(G.lb),
        ubg=np.concatenate(G.ub), objective=objective, layout=ctx.V.layout(), blocks=ctx.blocks, constraints=G,
        report=report_fn, report_keys=keys, build_time=time.perf_counter() - t_start, user_rows=user_rows,
    )


def parameter_vector(robot: Any, h_start: float, h_end: float, distance: float) -> np.ndarray:
    """The NLP parameter vector for these numbers.

    Parameters
    ----------
    robot : Robot or SlipRobot
        Robot parameters (its ``to_vector()`` comes first).
    h_start : float
        Start apex height [m].
    h_end : float
        End apex height [m].
    distance : float
        Horizontal distance per hop [m] (planar problems; 0 otherwise).

    Returns
    -------
    numpy.ndarray
    """
    return np.concatenate([robot.to_vector(), [h_start, h_end, distance]])
