"""Transcriptions: quadrature exactness, defects of exact trajectories, option errors."""

import casadi as ca
import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose

from mhrtrajopt.ocp.transcription import HermiteSimpson, Radau, Trapezoidal, _piecewise, make_transcription


def _discretise(tr, nx=1, nu=1):
    made = {}

    def new_var(name, r, c):
        made[name] = ca.SX.sym(name, r, c)
        return made[name]

    T = ca.SX.sym("T")
    grid = tr.discretise(new_var, "ph", nx, nu, T, lambda X, U: U)  # xdot = u
    return grid, made, T


@pytest.mark.parametrize("tr, exact_degree", [(Trapezoidal(5), 1), (HermiteSimpson(5), 3), (Radau(4, 3), 4)])
def test_quadrature_is_exact_for_polynomials_up_to_the_method_order(tr, exact_degree):
    grid, _, _ = _discretise(tr)
    w = grid.weights
    assert_allclose(w.sum(), 1.0, rtol=1e-13)
    for k in range(exact_degree + 1):
        assert_allclose(w @ grid.tau**k, 1.0 / (k + 1), rtol=1e-12, err_msg=f"degree {k}")
    k = exact_degree + 1
    if not isinstance(tr, Radau):  # one degree more is no longer exact
        assert abs(w @ grid.tau**k - 1.0 / (k + 1)) > 1e-8


@pytest.mark.parametrize("tr", [Trapezoidal(6), HermiteSimpson(6), Radau(3, 3)])
def test_defects_vanish_for_an_exactly_representable_trajectory(tr):
    # xdot = u with u(t) = 2 t: x(t) = t^2 (T = 1); trapezoidal is exact for linear u only at the knots
    grid, made, T = _discretise(tr)
    X_name, U_name = "ph.x", "ph.u"
    tau_u = grid.u_tau
    x_vals = grid.tau**2
    u_vals = 2 * tau_u
    f = ca.Function("d", [made[X_name], made[U_name], T], [grid.defects])
    d = np.asarray(f(x_vals[None, :], u_vals[None, :], 1.0)).ravel()
    assert_allclose(d, 0.0, atol=1e-12)


def test_bad_options_are_errors_listing_valid_values():
    with pytest.raises(ValueError, match="intervals = 1"):
        HermiteSimpson(1)
    with pytest.raises(ValueError, match="degree"):
        Radau(5, 0)
    with pytest.raises(ValueError, match="valid: trapezoidal, hermite-simpson, radau"):
        make_transcription("euler", 10)


@settings(max_examples=150, deadline=None)
@given(intervals=st.integers(1, 25), degree=st.integers(1, 4), rows=st.integers(1, 5),
       scale=st.sampled_from([1e-3, 1.0, 1e3]), seed=st.integers(0, 2**32 - 1))
def test_piecewise_fits_every_piece_as_a_solve_per_piece_does_bit_for_bit(intervals, degree, rows, scale, seed):
    """The batched fit (one solve for all pieces) against np.vander + np.linalg.solve piece by piece."""
    rng = np.random.default_rng(seed)
    tau = np.sort(rng.random(intervals * degree + 1))
    tau[0], tau[-1] = 0.0, 1.0
    assume(np.all(np.diff(tau) > 1e-6))
    X = scale * rng.normal(size=(rows, tau.size))
    edges = tau[::degree]
    pieces = [(tau[k * degree: (k + 1) * degree + 1], X[:, k * degree: (k + 1) * degree + 1]) for k in range(intervals)]
    reference = np.zeros((degree + 1, intervals, rows))
    for k, (nodes, values) in enumerate(pieces):
        reference[:, k, :] = np.linalg.solve(np.vander(nodes - edges[k], degree + 1), values.T)
    pp = _piecewise(edges, pieces)
    assert np.array_equal(pp.c, reference)
    assert_allclose(pp(tau), X.T, rtol=1e-6, atol=1e-6 * scale)  # and it interpolates its nodes


def test_piecewise_of_one_node_per_piece_is_piecewise_constant():
    """Degree 0 (Radau's controls with one point per interval): each piece is its node's value."""
    edges = np.array([0.0, 0.3, 0.55, 1.0])
    values = np.array([[2.0, -1.0, 0.5], [7.0, 8.0, 9.0]])
    pp = _piecewise(edges, [(np.array([edges[k + 1]]), values[:, k:k + 1]) for k in range(3)])
    assert pp.c.shape == (1, 3, 2)
    assert np.array_equal(pp(np.array([0.1, 0.4, 0.9])), values.T)


def _textbook_defects(tr, X, F, T):
    """The defects written out per interval, as the textbooks give them (an oracle independent of LinearDefects)."""
    N = tr.intervals
    h = 1.0 / N
    if isinstance(tr, Trapezoidal):
        return np.concatenate([X[:, k + 1] - X[:, k] - 0.5 * h * T * (F[:, k] + F[:, k + 1]) for k in range(N)])
    if isinstance(tr, HermiteSimpson):
        mid = [X[:, 2 * k + 1] - 0.5 * (X[:, 2 * k] + X[:, 2 * k + 2]) - h * T * (F[:, 2 * k] - F[:, 2 * k + 2]) / 8
               for k in range(N)]
        simpson = [X[:, 2 * k + 2] - X[:, 2 * k] - h * T * (F[:, 2 * k] + 4 * F[:, 2 * k + 1] + F[:, 2 * k + 2]) / 6
                   for k in range(N)]
        return np.concatenate(mid + simpson)
    d = tr.degree
    _, C, _ = tr._coefficients()
    return np.concatenate([sum(C[r, j] * X[:, k * d + r] for r in range(d + 1)) - h * T * F[:, k * d + j - 1]
                           for k in range(N) for j in range(1, d + 1)])


@pytest.mark.parametrize("tr", [Trapezoidal(5), HermiteSimpson(4), Radau(3, 3), Radau(4, 1)])
def test_the_linear_defect_form_is_the_textbook_defects(tr):
    nx = 3
    made = {}

    def new_var(name, r, c):
        made[name] = ca.SX.sym(name, r, c)
        return made[name]

    T = ca.SX.sym("T")
    Fsym = {}

    def f(X, U):
        Fsym["F"] = ca.SX.sym("F", X.shape[0], X.shape[1])
        return Fsym["F"]

    grid = tr.discretise(new_var, "ph", nx, 1, T, f)
    fn = ca.Function("d", [made["ph.x"], Fsym["F"], T], [grid.defects])
    rng = np.random.default_rng(2)
    X = rng.normal(size=made["ph.x"].shape)
    F = rng.normal(size=Fsym["F"].shape)
    assert_allclose(np.asarray(fn(X, F, 0.7)).ravel(), _textbook_defects(tr, X, F, 0.7), rtol=0, atol=1e-14)
