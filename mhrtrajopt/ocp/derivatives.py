"""The NLP's derivatives for IPOPT: objective gradient, constraint Jacobian, Lagrangian Hessian.

Two constructions give the same numbers (to rounding):

* **symbolic** (any NLP, the reference): CasADi differentiates the whole expression graph,
  ``jacobian(g, w)`` and ``hessian(sigma f + lam' g, w)``. Its cost grows with the graph
  times the colours of the sparsity (10 Jacobian and 5 Hessian directions on a hop), and
  was two thirds of a first solve's set-up.
* **assembled** (the default where it applies): most rows of the NLP are the phases'
  collocation defects and path checks. The defects are ``A vec(X) + T B vec(F)``
  (:class:`~mhrtrajopt.ocp.transcription.LinearDefects`) and ``F`` and the path rows are
  the phase Function at each point, so their derivatives are that Function's Jacobian and
  Lagrangian Hessian at one point (CasADi on a point, mapped over the points), placed by
  index arithmetic:

  - ``d defects / d z_k = A + T B_k J_f(z_k)``, ``d defects / d T = B vec(F)``;
  - ``d path_k / d z_k = J_c(z_k)``;
  - ``lam' g`` has the Hessian ``sum_k H_k(z_k; mu_k = T (B' lam)_k, nu_k)`` plus the
    cross terms ``d^2 / dT dz_k = J_f(z_k)' (B' lam)_k`` (the defects are linear in ``T``).

  CasADi differentiates only the remaining rows (links, boundary conditions, periodicity,
  user constraints) and the objective. It applies unless a phase's dynamics or path checks
  depend on phase constants that depend on the decision variables (the stance foot
  position comes from the touchdown state, but the shipped models' stance dynamics do not
  use it); then the symbolic construction is used.

Both give CasADi Functions with the names and inputs IPOPT's interface expects
(``nlp_grad_f``, ``nlp_jac_g``, ``nlp_hess_l``). ``tests/ocp/test_derivatives.py`` holds
the assembled ones to the symbolic ones on the shipped problems, every transcription and
both motor models.

Measured (2 cores, ``benchmarks/bench_ocp.py``, medians): NLP graph plus solver build
76 -> 33 ms on ``r1_periodic_2m``, 236 -> 52 ms on the planar problem, 295 -> 121 ms on the
two-hop climb. The price is in the evaluation: the assembled Functions are MX graphs that
call the point Functions once per point (about 0.25 us of overhead per call), about 60 us
more per IPOPT iteration on a vertical hop (its 20 cold iterations: about 20 -> 22 ms).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import Literal

import casadi as ca
import numpy as np

from mhrtrajopt.ocp.builder import HopNLP, PhaseBlock
from mhrtrajopt.ocp.problem import DERIVATIVE_METHODS

__all__ = ["DerivativeMethod", "nlp_derivatives", "nlp_oracle", "assembled_unavailable"]

#: How the derivatives are built: ``"auto"`` (assembled where it applies), ``"assembled"``, ``"symbolic"``.
DerivativeMethod = Literal["auto", "assembled", "symbolic"]


def nlp_oracle(nlp: HopNLP) -> ca.Function:
    """The NLP as one Function ``(x, p) -> (f, g)`` (what :func:`casadi.nlpsol` takes).

    Parameters
    ----------
    nlp : HopNLP
        The built NLP.

    Returns
    -------
    casadi.Function
    """
    return ca.Function("nlp", [nlp.w, nlp.P], [nlp.objective, nlp.g], ["x", "p"], ["f", "g"])


def nlp_derivatives(nlp: HopNLP, method: DerivativeMethod = "auto",
                    oracle: ca.Function | None = None) -> dict[str, ca.Function]:
    """The gradient, constraint Jacobian and Lagrangian Hessian of ``nlp`` as IPOPT's callbacks.

    Parameters
    ----------
    nlp : HopNLP
        The built NLP.
    method : {"auto", "assembled", "symbolic"}
        ``"auto"``: assembled when :func:`assembled_unavailable` gives no reason, else symbolic.
    oracle : casadi.Function, optional
        :func:`nlp_oracle` of ``nlp`` when the caller has it (the assembled Jacobian evaluates ``g``
        through it instead of building a second Function of the whole graph).

    Returns
    -------
    dict of str to casadi.Function
        ``grad_f``: ``(x, p) -> (f, grad_f_x)``; ``jac_g``: ``(x, p) -> (g, jac_g_x)``;
        ``hess_lag``: ``(x, p, lam_f, lam_g) -> triu_hess_gamma_x_x`` (upper triangle).

    Raises
    ------
    ValueError
        An unknown ``method``, or ``"assembled"`` for an NLP it does not cover (the reason).
    """
    if method not in DERIVATIVE_METHODS:
        raise ValueError(f"derivatives = {method!r} is not a derivative method; valid: {', '.join(DERIVATIVE_METHODS)}")
    x, p, f = nlp.w, nlp.P, nlp.objective
    out = {"grad_f": ca.Function("nlp_grad_f", [x, p], [f, ca.gradient(f, x)], ["x", "p"], ["f", "grad_f_x"])}
    reason = None if method == "symbolic" else assembled_unavailable(nlp)
    if method == "assembled" and reason is not None:
        raise ValueError(f"the assembled derivatives do not cover this NLP: {reason}; use 'symbolic' or 'auto'")
    if method == "symbolic" or reason is not None:
        out.update(_symbolic(nlp))
    else:
        out.update(_assembled(nlp, oracle if oracle is not None else nlp_oracle(nlp)))
    return out


def assembled_unavailable(nlp: HopNLP) -> str | None:
    """Why the assembled derivatives do not cover ``nlp`` (None: they do).

    Parameters
    ----------
    nlp : HopNLP
        The built NLP.

    Returns
    -------
    str or None
    """
    for b in nlp.blocks:
        where = f"hop {b.hop} {b.name}"
        lin = b.grid.linear_defects
        if lin is None:
            return f"{where}: its transcription gives no linear defect form"
        if b.defect_rows[1] != lin.n_rows:
            return f"{where}: the defect rows were not recorded"
        if len(b.path_rows) != b.phase.function.size1_out(2) or \
                any(n != b.grid.eval_cols.size for _, n in b.path_rows):
            return f"{where}: the path rows were not recorded"
        if b.evaluated_at is None or not _evaluated_at_points(nlp, b):
            return f"{where}: its dynamics were not evaluated at the points' own variables"
        if b.c.numel() and ca.depends_on(b.c, nlp.w) and _depends_on_constants(b.phase.function):
            return (f"{where}: its dynamics or path checks depend on the phase constants, which depend on the "
                    "decision variables")
    return None


def _evaluated_at_points(nlp: HopNLP, b: PhaseBlock) -> bool:
    """Whether the phase Function's state and control arguments are the variables ``w[z]`` (the same symbols)."""
    X, U = b.evaluated_at
    z = _point_indices(nlp, b)
    nx = X.shape[0]
    return (X.shape[1] == z.shape[1] and U.shape == (z.shape[0] - nx, z.shape[1])
            and ca.is_equal(ca.vec(ca.vertcat(X, U)), nlp.w[z.ravel(order="F").tolist()], 0))


@functools.lru_cache(maxsize=32)
def _depends_on_constants(fn: ca.Function) -> bool:
    """Whether a phase Function's dynamics or path rows depend on its constants (input ``c``)."""
    args = [ca.SX.sym(name, fn.sparsity_in(i)) for i, name in enumerate(("x", "u", "p", "c"))]
    xdot, _, path = fn(*args)
    return bool(ca.depends_on(ca.vertcat(xdot, path), args[3]))


def _symbolic(nlp: HopNLP) -> dict[str, ca.Function]:
    """CasADi's derivatives of the whole graph (the reference)."""
    x, p, f, g = nlp.w, nlp.P, nlp.objective, nlp.g
    sigma = ca.SX.sym("lam_f")
    lam = ca.SX.sym("lam_g", g.numel())
    hess = ca.triu(ca.hessian(sigma * f + ca.dot(lam, g), x)[0])
    return {
        "jac_g": ca.Function("nlp_jac_g", [x, p], [g, ca.jacobian(g, x)], ["x", "p"], ["g", "jac_g_x"]),
        "hess_lag": ca.Function("nlp_hess_l", [x, p, sigma, lam], [hess], ["x", "p", "lam_f", "lam_g"],
                                ["triu_hess_gamma_x_x"]),
    }


# ---------------------------------------------------------------------------------------------
# the assembled derivatives
# ---------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class _PointFunctions:
    """A phase Function's derivatives at one point ``z = (x, u)``, with their sparsity triplets."""

    jac: ca.Function  # (x, u, p, c) -> (xdot, nz of d xdot/dz, nz of d path/dz)
    #: (x, u, p, c, mu, nu, s) -> (nz of triu d2(mu'xdot + nu'path)/dz2, nz of (d xdot/dz)' s)
    hess: ca.Function
    jf: tuple[np.ndarray, np.ndarray]  # (rows, cols) of d xdot/dz
    jc: tuple[np.ndarray, np.ndarray]  # (rows, cols) of d path/dz
    h: tuple[np.ndarray, np.ndarray]  # (rows, cols) of the Hessian's upper triangle
    cross: np.ndarray  # the entries of z that (d xdot/dz)' s has: the columns of d xdot/dz with a nonzero
    moving: np.ndarray  # the states whose derivative is not structurally zero


def _triplet(sp: ca.Sparsity) -> tuple[np.ndarray, np.ndarray]:
    r, c = sp.get_triplet()
    return np.asarray(r, dtype=int), np.asarray(c, dtype=int)


def _nonzeros(m: ca.SX) -> ca.SX:
    return ca.vertcat(*m.nonzeros()) if m.nnz() else ca.SX(0, 1)


@functools.lru_cache(maxsize=32)
def _point_functions(fn: ca.Function) -> _PointFunctions:
    """The per-point derivatives of a phase Function ``(x, u, p, c) -> (xdot, rates, path)``."""
    x, u = ca.SX.sym("x", fn.size1_in(0)), ca.SX.sym("u", fn.size1_in(1))
    p, c = ca.SX.sym("p", fn.size1_in(2)), ca.SX.sym("c", fn.size1_in(3))
    xdot, _, path = fn(x, u, p, c)
    z = ca.vertcat(x, u)
    jf, jc = ca.jacobian(xdot, z), ca.jacobian(path, z)
    mu, nu, s = ca.SX.sym("mu", xdot.numel()), ca.SX.sym("nu", path.numel()), ca.SX.sym("s", xdot.numel())
    h = ca.triu(ca.hessian(ca.dot(mu, xdot) + ca.dot(nu, path), z)[0])
    cross = ca.mtimes(jf.T, s)
    name = fn.name()
    return _PointFunctions(
        jac=ca.Function(f"{name}_jac", [x, u, p, c], [xdot, _nonzeros(jf), _nonzeros(jc)]),
        hess=ca.Function(f"{name}_hess", [x, u, p, c, mu, nu, s], [_nonzeros(h), _nonzeros(cross)]),
        jf=_triplet(jf.sparsity()), jc=_triplet(jc.sparsity()), h=_triplet(h.sparsity()),
        cross=_triplet(cross.sparsity())[0],
        moving=np.array([i for i in range(xdot.numel()) if not xdot[i].is_zero()], dtype=int),
    )


def _take(v: ca.MX, idx: np.ndarray) -> ca.MX:
    """Entries ``idx`` of the column vector ``v``, as a column (also when ``v`` has one entry)."""
    return v[np.asarray(idx, dtype=int).tolist(), 0]


def _pairs(keys: np.ndarray, table: np.ndarray, n_keys: int) -> tuple[np.ndarray, np.ndarray]:
    """Every ``(e, q)`` with ``table[q] == keys[e]`` (here: each entry of B with each nonzero of J_f in its row)."""
    order = np.argsort(table, kind="stable")
    count = np.bincount(table, minlength=n_keys)
    start = np.concatenate([[0], np.cumsum(count)[:-1]])
    n_each = count[keys]
    e = np.repeat(np.arange(keys.size), n_each)
    q = order[start[keys[e]] + np.arange(e.size) - np.repeat(np.cumsum(n_each) - n_each, n_each)]
    return e, q


class _Entries:
    """Sparse-matrix entries collected as (rows, cols, MX values), summed where they meet."""

    def __init__(self, shape: tuple[int, int], upper: bool = False) -> None:
        self.shape, self.upper = shape, upper
        self.rows: list[np.ndarray] = []
        self.cols: list[np.ndarray] = []
        self.values: list[ca.MX] = []

    def add(self, rows: np.ndarray, cols: np.ndarray, values: ca.MX) -> None:
        rows, cols = np.asarray(rows, dtype=int).ravel(), np.asarray(cols, dtype=int).ravel()
        if self.upper:  # a symmetric matrix's entry, kept in the upper triangle
            rows, cols = np.minimum(rows, cols), np.maximum(rows, cols)
        if rows.size:
            self.rows.append(rows)
            self.cols.append(cols)
            self.values.append(values)

    def matrix(self) -> ca.MX:
        if not self.rows:
            return ca.MX(*self.shape)
        rows, cols = np.concatenate(self.rows), np.concatenate(self.cols)
        n_rows, n_cols = self.shape
        # the nonzeros in column-major order, and the nonzero each entry adds into
        keys, where = np.unique(cols * n_rows + rows, return_inverse=True)
        colind = np.searchsorted(keys // n_rows, np.arange(n_cols + 1))
        sp = ca.Sparsity(n_rows, n_cols, colind.tolist(), (keys % n_rows).tolist())
        # a constant 0/1 matrix (nonzeros x entries): one 1 per entry, in the row of its nonzero
        add = ca.DM(ca.Sparsity(keys.size, rows.size, list(range(rows.size + 1)), where.tolist()), 1.0)
        return ca.MX(sp, ca.mtimes(add, ca.vertcat(*self.values)))


def _point_indices(nlp: HopNLP, b: PhaseBlock) -> np.ndarray:
    """``z = (x, u)`` of each evaluated point of ``b`` as indices into ``w`` (``nz x K``)."""
    x_off, (nx, _) = nlp.layout[b.x_name]
    u_off, (nu, _) = nlp.layout[b.u_name]
    ev = b.grid.eval_cols
    return np.vstack([x_off + ev[None, :] * nx + np.arange(nx)[:, None],
                      u_off + b.grid.control_index[ev][None, :] * nu + np.arange(nu)[:, None]])


@dataclass(frozen=True)
class _Phase:
    """One phase block on the MX symbols: its points' variables and where they sit in ``w`` and ``g``."""

    block: PhaseBlock
    pf: _PointFunctions
    z: np.ndarray  # (nz x K) indices into w of each point's (x, u)
    args: tuple  # (X, U, p, c) of the mapped point Functions
    T: ca.MX
    iT: int
    B: ca.DM


def _phase(nlp: HopNLP, b: PhaseBlock, w: ca.MX, P: ca.MX) -> _Phase:
    z = _point_indices(nlp, b)
    nx = b.grid.X.shape[0]
    K = z.shape[1]
    n_p = b.phase.function.size1_in(2)
    # the constants' values (they may depend on the variables, e.g. the stance foot position on the touchdown
    # state; the phase Function does not depend on them then, see assembled_unavailable)
    c = ca.Function("c", [nlp.w, nlp.P], [b.c])(w, P) if b.c.numel() else ca.MX(0, 1)
    X = ca.reshape(w[z[:nx].ravel(order="F").tolist()], nx, K)
    U = ca.reshape(w[z[nx:].ravel(order="F").tolist()], z.shape[0] - nx, K)
    iT = nlp.layout[b.T_name][0]
    return _Phase(b, _point_functions(b.phase.function), z, (X, U, P[:n_p], c), w[iT], iT,
                  b.grid.linear_defects.B_matrix)


def _mapped(fn: ca.Function, K: int, *args: ca.MX) -> list[ca.MX]:
    """``fn`` at K points: inputs 2 and 3 (parameters, constants) shared, the others ``nrow x K``.

    A map node (one call per point) rather than K inlined copies: inlining would create the SX nodes
    this module exists to avoid. Measured on r1_periodic_2m: inlined chunks of 4 to 16 points evaluate
    about 15 % faster (about 20 us per Jacobian and Hessian call, about 1 % of an IPOPT iteration) but
    build 3-8 ms slower.
    """
    return fn.map(f"{fn.name()}_{K}", "serial", K, [2, 3], [])(*args)


def _jacobian_entries(nlp: HopNLP, ph: _Phase, J: _Entries) -> None:
    """The phase's defect and path rows of the constraint Jacobian."""
    b, pf, z = ph.block, ph.pf, ph.z
    lin = b.grid.linear_defects
    x_off, (nx, _) = nlp.layout[b.x_name]
    K = z.shape[1]
    d0, nd = b.defect_rows
    xdot, jf, jc = _mapped(pf.jac, K, *ph.args)
    ar, ac, av = lin.A
    J.add(d0 + ar, x_off + ac, ca.MX(ca.DM(av)))  # the linear part: constants
    # T B_k J_f(z_k): per entry of B (row r, point k, state i), every nonzero of J_f in row i
    br, bc, bv = lin.B
    k_of, i_of = bc // nx, bc % nx
    fr, fcol = pf.jf
    e, q = _pairs(i_of, fr, nx)
    J.add(d0 + br[e], z[fcol[q], k_of[e]], ph.T * (ca.DM(bv[e]) * ca.vec(jf)[(k_of[e] * fr.size + q).tolist()]))
    # d/dT: B vec(F), in the rows that have a state whose derivative is not structurally zero
    moving = np.zeros(nx, dtype=bool)
    moving[pf.moving] = True
    rows = np.flatnonzero(np.bincount(br[moving[i_of]], minlength=nd))  # (not np.unique: it imports numpy.ma)
    if rows.size:
        bf = ca.mtimes(ph.B, ca.vec(xdot))
        J.add(d0 + rows, np.full(rows.size, ph.iT), bf if rows.size == nd else _take(bf, rows))
    cr, cc = pf.jc
    if cr.size:  # path row r at point k is row first[r] + k of g
        first = np.array([r0 for r0, _ in b.path_rows])
        J.add((first[cr][:, None] + np.arange(K)[None, :]).ravel(order="F"), z[cc, :].ravel(order="F"),
              ca.vec(jc))


def _hessian_entries(ph: _Phase, lam: ca.MX, H: _Entries) -> None:
    """The phase's defect and path rows' part of the Lagrangian Hessian (upper triangle)."""
    b, pf, z = ph.block, ph.pf, ph.z
    nx, K = b.grid.X.shape[0], z.shape[1]
    d0, nd = b.defect_rows
    s = ca.reshape(ca.mtimes(ph.B.T, lam[d0:d0 + nd]), nx, K)  # (B' lam)_k
    if b.path_rows:
        rows = np.array([r0 for r0, _ in b.path_rows])[:, None] + np.arange(K)[None, :]
        nu = ca.reshape(lam[rows.ravel(order="F").tolist()], len(b.path_rows), K)
    else:
        nu = ca.MX(0, K)
    hz, cross = _mapped(pf.hess, K, *ph.args, ph.T * s, nu, s)
    hr, hc = pf.h
    if hr.size:
        H.add(z[hr, :].ravel(order="F"), z[hc, :].ravel(order="F"), ca.vec(hz))
    if pf.cross.size:  # d2 / dT dz_k where the dynamics depend on z_k
        H.add(np.full(pf.cross.size * z.shape[1], ph.iT), z[pf.cross, :].ravel(order="F"), ca.vec(cross))


def _assembled(nlp: HopNLP, oracle: ca.Function) -> dict[str, ca.Function]:
    """The Jacobian and Hessian assembled from the phases' per-point derivatives (see the module docstring)."""
    n_w, n_g = nlp.n_w, int(nlp.g.numel())
    w, P = ca.MX.sym("x", n_w), ca.MX.sym("p", nlp.P.numel())
    sigma, lam = ca.MX.sym("lam_f"), ca.MX.sym("lam_g", n_g)
    J, H = _Entries((n_g, n_w)), _Entries((n_w, n_w), upper=True)
    local = np.zeros(n_g, dtype=bool)
    for b in nlp.blocks:
        d0, nd = b.defect_rows
        local[d0:d0 + nd] = True
        for r0, n in b.path_rows:
            local[r0:r0 + n] = True
        ph = _phase(nlp, b, w, P)
        _jacobian_entries(nlp, ph, J)
        _hessian_entries(ph, lam, H)
    # the remaining rows and the objective: CasADi on their (small) graph
    outer = np.flatnonzero(~local).tolist()
    g_outer = ca.SX(n_g, 1)
    g_outer[outer] = nlp.g[outer]
    lam_outer = ca.SX.sym("lam_outer", len(outer))
    s = ca.SX.sym("lam_f")
    h_outer = ca.triu(ca.hessian(s * nlp.objective + ca.dot(lam_outer, nlp.g[outer]), nlp.w)[0])
    j_outer = ca.jacobian(g_outer, nlp.w)
    jac_outer = ca.Function("nlp_jac_outer", [nlp.w, nlp.P], [_nonzeros(j_outer)])
    hess_outer = ca.Function("nlp_hess_outer", [nlp.w, nlp.P, s, lam_outer], [_nonzeros(h_outer)])
    g = oracle(w, P)[1]
    J.add(*_triplet(j_outer.sparsity()), jac_outer(w, P))
    H.add(*_triplet(h_outer.sparsity()), hess_outer(w, P, sigma, lam[outer]))
    return {
        "jac_g": ca.Function("nlp_jac_g", [w, P], [g, J.matrix()], ["x", "p"], ["g", "jac_g_x"]),
        "hess_lag": ca.Function("nlp_hess_l", [w, P, sigma, lam], [H.matrix()], ["x", "p", "lam_f", "lam_g"],
                                ["triu_hess_gamma_x_x"]),
    }
