"""Build the multi-phase hop NLP once per problem structure.

The NLP has, per hop, the phases drop, stance and rebound, each with its
own states, controls and free duration, linked by the model's touchdown and
liftoff maps. Guards are constraints: the drop ends with the foot on the
ground while descending, stance ends at ``r = 0`` moving up, the rebound at
the apex (``vy = 0``). Path constraints hold at every collocation point:
the friction cone and ``F_y >= 0`` in stance, the stroke ``r <= r_max`` and
the foot above the ground in flight, the pair thrusts in
``[0, alpha_max m_T g / 2]``.

The NLP parameter vector is ``[robot parameters (canonical order), h_start,
h_end, distance]``; the thrust limit ``alpha_max`` and the duration bounds
are variable bounds, which IPOPT also takes at solve time. So re-solving for
another height, friction coefficient, thrust limit or robot reuses the
built solver.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import casadi as ca
import numpy as np

from mhrtrajopt.model.hopper import N_PARAMETERS, hopper_model
from mhrtrajopt.model.parameters import PARAMETER_NAMES, Robot
from mhrtrajopt.ocp.phases import INTEGRANDS, PhaseFunctions, phase_functions
from mhrtrajopt.ocp.problem import PHASES, HopProblem, MotorModel, Objective
from mhrtrajopt.ocp.transcription import PhaseGrid

__all__ = ["HopNLP", "build_nlp", "PhaseBlock", "N_EXTRA_PARAMETERS"]

#: h_start, h_end, distance after the robot parameters
N_EXTRA_PARAMETERS = 3
_MU = PARAMETER_NAMES.index("mu_friction")
_KIND = {"drop": "flight", "stance": "stance", "rebound": "flight"}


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

    def add(self, label: str, expr: ca.SX, lb: float = 0.0, ub: float = 0.0) -> None:
        expr = ca.vec(expr)
        n = expr.numel()
        if n == 0:
            return
        self.exprs.append(expr)
        self.lb.append(np.full(n, lb))
        self.ub.append(np.full(n, ub))
        self.labels.append((label, self.rows, n))
        self.rows += n

    def label_of(self, row: int) -> tuple[str, int]:
        for label, start, n in self.labels:
            if start <= row < start + n:
                return label, row - start
        raise IndexError(row)


@dataclass(frozen=True)
class PhaseBlock:
    """Where one phase lives in the decision vector."""

    hop: int
    phase: str
    kind: str
    grid: PhaseGrid
    x_name: str
    u_name: str
    T_name: str


@dataclass
class HopNLP:
    """The built NLP of one problem structure (never mutated by solves)."""

    problem: HopProblem
    functions: PhaseFunctions
    w: ca.SX
    P: ca.SX
    g: ca.SX
    lbg: np.ndarray
    ubg: np.ndarray
    objective: ca.SX
    layout: dict
    blocks: list[PhaseBlock]
    constraints: _Constraints
    report: ca.Function  # (w, P) -> metrics vector (see REPORT_KEYS)
    report_keys: list[str]
    build_time: float

    @property
    def n_w(self) -> int:
        return self.w.numel()


def _integral(T: ca.SX, grid: PhaseGrid, values: ca.SX) -> ca.SX:
    w = grid.weights[grid.eval_cols]
    return T * ca.mtimes(values, ca.DM(w))


def build_nlp(problem: HopProblem) -> HopNLP:
    """Build the NLP for ``problem``'s structure (numbers are parameters/bounds)."""
    t_start = time.perf_counter()
    fns = phase_functions(problem.motor_model is MotorModel.LAG)
    model = hopper_model()
    lag = fns.lag
    P = ca.SX.sym("P", N_PARAMETERS + N_EXTRA_PARAMETERS)
    p = P[:N_PARAMETERS]
    h_start, h_end, distance = P[N_PARAMETERS], P[N_PARAMETERS + 1], P[N_PARAMETERS + 2]
    m_T = p[PARAMETER_NAMES.index("m_body")] + p[PARAMETER_NAMES.index("m_leg")]
    weight = m_T * p[PARAMETER_NAMES.index("g")]
    mu = p[_MU]

    V = _Vars()
    G = _Constraints()
    blocks: list[PhaseBlock] = []
    report: dict[str, ca.SX] = {}
    total_impulse = 0
    total_energy = 0
    total_time = 0
    rate_penalty = 0
    first_drop_start = None
    prev_end = None

    for i in range(problem.n_hops):
        ends = {}
        for phase in PHASES:
            kind = _KIND[phase]
            fun = getattr(fns, kind)
            tr = problem.phase_transcription(phase)
            nx = fns.nx(kind)
            T = V.new(f"h{i}.{phase}.T", 1, 1)
            cache = {}

            def dyn(X, U, fun=fun, cache=cache):
                K = X.shape[1]
                out = fun.map(K)(X, U, ca.repmat(p, 1, K))
                cache["out"] = out
                return out[0]

            grid = tr.discretise(V.new, f"h{i}.{phase}", nx, 2, T, dyn)
            _, integrands, path = cache["out"]
            G.add(f"hop {i} {phase}: collocation defects", grid.defects)
            ints = _integral(T, grid, integrands)
            for k, name in enumerate(INTEGRANDS):
                report[f"h{i}.{phase}.{name}"] = ints[k]
            report[f"h{i}.{phase}.T"] = T
            if kind == "flight":
                G.add(f"hop {i} {phase}: foot height >= 0", path, 0.0, np.inf)
            else:
                Fx, Fy = path[0, :], path[1, :]
                G.add(f"hop {i} stance: F_y >= 0", Fy, 0.0, np.inf)
                G.add(f"hop {i} stance: friction cone F_x <= mu F_y", Fx - mu * Fy, -np.inf, 0.0)
                G.add(f"hop {i} stance: friction cone -F_x <= mu F_y", -Fx - mu * Fy, -np.inf, 0.0)
            if problem.vertical:
                # kept as constraints on two pair controls (with theta, vx, omega periodic, also implied):
                # measured, this formulation converges in 20-30 iterations where eliminating the redundancy
                # (one shared thrust, or no periodic pitch rows) made IPOPT fail in the step computation
                G.add(f"hop {i} {phase}: vertical (F12 = F34)", grid.u_vars[0, :] - grid.u_vars[1, :])
            if problem.thrust_rate_penalty > 0:
                n_u = grid.u_vars.shape[1]
                du = (grid.u_vars[:, list(range(1, n_u))] - grid.u_vars[:, list(range(n_u - 1))]) / weight
                dtau = np.diff(grid.u_tau)
                rate_penalty += ca.sum1(ca.sum2(du**2 / ca.repmat(ca.DM(dtau).T, du.shape[0], 1))) / T
            total_impulse += ints[0]
            total_energy += ints[1]
            total_time += T
            blocks.append(PhaseBlock(i, phase, kind, grid, f"h{i}.{phase}.x", f"h{i}.{phase}.u", f"h{i}.{phase}.T"))
            ends[phase] = (grid.X[:, 0], grid.X[:, -1])

        (d0, d1), (s0, s1), (r0, r1) = ends["drop"], ends["stance"], ends["rebound"]
        # -- hop start ---------------------------------------------------------
        q0, qd0 = model.flight_to_full(d0[:6], p)
        foot0, _ = model.foot(q0, qd0, p)
        if i == 0:
            first_drop_start = d0
            G.add("hop 0 start: x = 0", d0[0])
            G.add("hop 0 start: apex (vy = 0)", d0[4])
            G.add("hop 0 start: foot clearance = h_start", foot0[1] - h_start)
            if problem.vertical:
                G.add("hop 0 start: upright and still (theta, vx, omega = 0)", ca.vertcat(d0[2], d0[3], d0[5]))
                if lag:
                    G.add("hop 0 start: equal pair thrusts", d0[6] - d0[7])
        else:
            G.add(f"hop {i} start = hop {i - 1} apex", d0 - prev_end)
        report[f"h{i}.LE_start"] = model.locomotion_energy(q0, qd0, p)
        report[f"h{i}.h_start"] = foot0[1]
        # -- touchdown -----------------------------------------------------------
        q_td, qd_minus = model.flight_to_full(d1[:6], p)
        foot_td, _ = model.foot(q_td, qd_minus, p)
        G.add(f"hop {i} touchdown guard: foot height = 0", foot_td[1])
        qd_plus, impulse, e_td = model.touchdown(q_td, qd_minus, p)
        stance_start = ca.vertcat(0, d1[2], qd_plus[2], qd_plus[3])
        G.add(f"hop {i} touchdown map", s0[:4] - stance_start)
        if lag:
            G.add(f"hop {i} thrust continuous at touchdown", s0[4:6] - d1[6:8])
        G.add(f"hop {i} touchdown impulse: P_y >= 0", impulse[1], 0.0, np.inf)
        G.add(f"hop {i} touchdown impulse in the friction cone", ca.vertcat(impulse[0] - mu * impulse[1],
                                                                            -impulse[0] - mu * impulse[1]),
              -np.inf, 0.0)
        report[f"h{i}.E_TD"] = e_td
        report[f"h{i}.touchdown_impulse_x"] = impulse[0]
        report[f"h{i}.touchdown_impulse_y"] = impulse[1]
        # -- liftoff ---------------------------------------------------------------
        G.add(f"hop {i} liftoff guard: r = 0", s1[0])
        G.add(f"hop {i} liftoff: r' <= 0", s1[2], -np.inf, 0.0)
        q_lo, qd_lo = model.stance_to_full(s1[:4], foot_td[0], p)
        qd_lo_plus, e_lo = model.liftoff(q_lo, qd_lo, p)
        rebound_start = ca.vertcat(q_lo[0], q_lo[1], q_lo[3], qd_lo_plus[0], qd_lo_plus[1], qd_lo_plus[3])
        G.add(f"hop {i} liftoff map", r0[:6] - rebound_start)
        if lag:
            G.add(f"hop {i} thrust continuous at liftoff", r0[6:8] - s1[4:6])
        report[f"h{i}.E_LO"] = e_lo
        report[f"h{i}.foot_x"] = foot_td[0]
        # -- apex ------------------------------------------------------------------
        G.add(f"hop {i} apex guard: vy = 0", r1[4])
        q1, qd1 = model.flight_to_full(r1[:6], p)
        foot1, _ = model.foot(q1, qd1, p)
        if i == problem.n_hops - 1:
            G.add(f"hop {i} apex: foot clearance = h_end", foot1[1] - h_end)
        report[f"h{i}.LE_end"] = model.locomotion_energy(q1, qd1, p)
        report[f"h{i}.h_end"] = foot1[1]
        prev_end = r1

    # -- periodicity -----------------------------------------------------------
    if problem.periodic:
        idx = [2, 3, 5] + ([6, 7] if lag else [])
        G.add("periodic: theta, vx, omega (and thrust) at apex", prev_end[idx] - first_drop_start[idx])
        G.add("periodic: distance per hop", prev_end[0] - first_drop_start[0] - distance)

    report["impulse"] = total_impulse
    report["electrical_energy"] = total_energy
    report["time"] = total_time
    report["twr_cyc"] = total_impulse / (weight * total_time)
    report["rate_penalty"] = rate_penalty
    n = problem.n_hops
    objective = {
        Objective.TWR_CYC: report["twr_cyc"],
        Objective.IMPULSE: total_impulse / n,
        Objective.ELECTRICAL_ENERGY: total_energy / n,
        Objective.MEAN_POWER: total_energy / total_time,
    }[problem.objective]
    if problem.thrust_rate_penalty > 0:
        objective = objective + problem.thrust_rate_penalty * rate_penalty
    report["objective"] = objective

    w = V.vector()
    keys = list(report)
    report_fn = ca.Function("report", [w, P], [ca.vertcat(*[report[k] for k in keys])], ["w", "P"], ["values"])
    g = ca.vertcat(*G.exprs)
    return HopNLP(
        problem=problem, functions=fns, w=w, P=P, g=g, lbg=np.concatenate(G.lb), ubg=np.concatenate(G.ub),
        objective=objective, layout=V.layout(), blocks=blocks, constraints=G, report=report_fn,
        report_keys=keys, build_time=time.perf_counter() - t_start,
    )


def parameter_vector(robot: Robot, h_start: float, h_end: float, distance: float) -> np.ndarray:
    """The NLP parameter vector for these numbers."""
    return np.concatenate([robot.to_vector(), [h_start, h_end, distance]])
