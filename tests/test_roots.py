"""The root finder is SciPy's brentq step for step: the same evaluations, the same root (bit for bit)."""

import math

import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from scipy.optimize import brentq as scipy_brentq

from mhrtrajopt.roots import brentq


def _recorded(fn):
    calls = []

    def f(x):
        calls.append(x)
        return fn(x)
    return f, calls


def _both(fn, a, b, **kw):
    f1, c1 = _recorded(fn)
    f2, c2 = _recorded(fn)
    out = []
    for solver, f in ((brentq, f1), (scipy_brentq, f2)):
        try:
            out.append(("root", solver(f, a, b, **kw)))
        except (ValueError, RuntimeError) as err:
            out.append((type(err).__name__, None))
    return out, c1, c2


@given(coefs=st.lists(st.floats(-5, 5), min_size=2, max_size=6), shift=st.floats(-2, 2),
       a=st.floats(-10, 0), b=st.floats(0.001, 10), xtol=st.sampled_from([1e-12, 1e-8, 1e-3]),
       rtol=st.sampled_from([1e-15, 1e-6, 1e-3]))
@settings(max_examples=300, deadline=None)
def test_the_same_evaluations_and_root_as_scipy(coefs, shift, a, b, xtol, rtol):
    def fn(x):
        return sum(c * (x - shift) ** i for i, c in enumerate(coefs)) + math.tanh(x)

    assume(fn(a) * fn(b) < 0)
    (mine, ref), c1, c2 = _both(fn, a, b, xtol=xtol, rtol=rtol)
    assert mine == ref
    assert c1 == c2


@pytest.mark.parametrize("fn, a, b", [
    (lambda x: x ** 3 - 2 * x - 5, 2.0, 3.0),
    (lambda x: math.exp(x) - 10.0, 0.0, 5.0),
    (lambda x: 1e-300 * (x - 0.3), 0.0, 1.0),  # tiny values
    (lambda x: math.copysign(1.0, x - 0.123456789), 0.0, 1.0),  # a step: bisection to the tolerance
    (lambda x: x - 0.5, 0.5, 1.0),  # a root at an end
])
def test_hard_cases_match_scipy(fn, a, b):
    (mine, ref), c1, c2 = _both(fn, a, b, xtol=1e-12, rtol=1e-10)
    assert mine == ref and c1 == c2


def test_errors_are_scipys():
    with pytest.raises(ValueError, match="different signs"):
        brentq(lambda x: x * x + 1, -1.0, 1.0)
    with pytest.raises(ValueError, match="NaN"):
        brentq(lambda x: math.nan if x > 0.2 else x - 0.5, 0.0, 1.0)
    with pytest.raises(ValueError, match="rtol too small"):
        brentq(lambda x: x, -1.0, 1.0, rtol=1e-17)
    with pytest.raises(RuntimeError, match="Failed to converge after 3 iterations"):
        brentq(lambda x: x ** 3 - 2 * x - 5, 2.0, 3.0, maxiter=3)


def test_single_precision_values_are_read_as_doubles_as_scipy_does():
    import numpy as np

    (mine, ref), c1, c2 = _both(lambda x: np.float32(x * x - 2.0), 0.0, 2.0, xtol=1e-12, rtol=1e-10)
    assert mine == ref and c1 == c2
    assert type(brentq(lambda x: np.float64(x - 0.25), 0.0, 1.0)) is float
