"""The toolbox's piecewise polynomials against SciPy's, bit for bit, and the import they spare.

SciPy stays the reference: :class:`mhrtrajopt.piecewise.PPoly` must give
``scipy.interpolate.PPoly``'s values to the last bit (the verification's
playback and the compiled simulator's C playback rely on that arithmetic),
and :func:`mhrtrajopt.piecewise.cubic_hermite` ``CubicHermiteSpline``'s
coefficients.
"""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.interpolate import CubicHermiteSpline
from scipy.interpolate import PPoly as ScipyPPoly

from mhrtrajopt.piecewise import PPoly, cubic_hermite


def _same(a, b) -> bool:
    return a.shape == b.shape and np.array_equal(a, b, equal_nan=True)


@settings(max_examples=200, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), order=st.integers(1, 8), pieces=st.integers(1, 12),
       columns=st.sampled_from([None, 1, 2, 3]), zero_length_end=st.booleans())
def test_values_are_scipys_to_the_bit(seed, order, pieces, columns, zero_length_end):
    rng = np.random.default_rng(seed)
    x = np.sort(rng.normal(size=pieces + 1) * 10.0 ** rng.integers(-3, 3))
    if zero_length_end and pieces > 1:
        x[-1] = x[-2]  # a zero-length last piece: the one evaluated at the end
    shape = (order, pieces) if columns is None else (order, pieces, columns)
    c = rng.normal(size=shape) * 10.0 ** rng.integers(-3, 4, size=shape)
    t = np.concatenate([rng.uniform(x[0], x[-1], 40), rng.uniform(x[0] - 1.0, x[-1] + 1.0, 20), x,
                        [np.nan, np.inf, -np.inf]])
    ours, theirs = PPoly(c, x), ScipyPPoly(c, x)
    assert _same(ours(t), theirs(t))
    assert _same(ours(t.reshape(-1, 1)), theirs(t.reshape(-1, 1)))  # the query's shape is kept
    assert _same(ours(float(t[0])), theirs(float(t[0])))  # a scalar gives a 0-d (or column-shaped) result
    assert np.array_equal(ours.c, theirs.c) and np.array_equal(ours.x, theirs.x)


@settings(max_examples=100, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), points=st.integers(2, 30), columns=st.sampled_from([None, 1, 3]))
def test_cubic_hermite_is_scipys_to_the_bit(seed, points, columns):
    rng = np.random.default_rng(seed)
    x = np.cumsum(rng.uniform(0.01, 2.0, points)) - 1.0
    shape = (points,) if columns is None else (points, columns)
    y, dydx = rng.normal(size=shape), rng.normal(size=shape) * 10.0
    ours, theirs = cubic_hermite(x, y, dydx), CubicHermiteSpline(x, y, dydx)
    assert np.array_equal(ours.c, theirs.c)
    t = np.linspace(x[0] - 0.5, x[-1] + 0.5, 101)
    assert _same(ours(t), theirs(t))


def test_the_compiled_playback_accepts_the_toolboxs_ppoly_and_scipys():
    from mhrtrajopt.sim.compiled_policy import _plain_profile

    c = np.ones((2, 1, 2))
    assert _plain_profile(1.0, PPoly(c, [0.0, 1.0]))
    assert _plain_profile(1.0, ScipyPPoly(c, [0.0, 1.0]))
    assert not _plain_profile(1.0, PPoly(np.ones((2, 1, 3)), [0.0, 1.0]))  # three columns
    assert not _plain_profile(1.0, object())


@pytest.mark.parametrize("c, x, match", [
    (np.ones(3), [0.0, 1.0], "2-dimensional"),
    (np.ones((2, 2)), [0.0, 1.0], "pieces of coefficients"),
    (np.ones((2, 1)), [1.0, 0.0], "ascending"),
    (np.ones((2, 1)), [0.0], "at least 2"),
    (np.ones((0, 1)), [0.0, 1.0], "at least one coefficient"),
])
def test_a_malformed_ppoly_is_refused(c, x, match):
    with pytest.raises(ValueError, match=match):
        PPoly(c, x)


@pytest.mark.parametrize("x, y, dydx, match", [
    ([0.0, 1.0], [0.0, 1.0], [0.0], "same shape"),
    ([0.0, 0.0], [0.0, 1.0], [0.0, 0.0], "strictly increasing"),
    ([0.0, 1.0], [0.0, np.nan], [0.0, 0.0], "finite"),
    ([0.0], [0.0], [0.0], "at least 2"),
])
def test_bad_hermite_data_is_refused(x, y, dydx, match):
    with pytest.raises(ValueError, match=match):
        cubic_hermite(x, y, dydx)


def test_the_optimiser_and_its_verification_do_not_import_scipy_interpolate():
    """The point of the module: scipy.interpolate (with scipy.optimize, special, sparse) stays unloaded."""
    code = ("import sys, mhrtrajopt.ocp, mhrtrajopt.ocp.verify, mhrtrajopt.ocp.solve_file; "
            "print(sorted(m for m in ('scipy.interpolate', 'scipy.optimize') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"
