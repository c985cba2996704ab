"""The square-root shaping: describing function, equivalent gain and its effect on the tuned loop."""

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from mhrtrajopt.control import Shaping, describing_function, equivalent_gain, shape_output, shaping_analysis
from mhrtrajopt.control.shaping import SQRT_DF_CONSTANT

S, R = 5.0, 5.0


def test_shape_output_saturates_normalises_and_takes_the_signed_root():
    assert shape_output(0.0, S, R) == 0.0
    assert_allclose(shape_output(1.25, S, R), R * math.sqrt(0.25))
    assert_allclose(shape_output(-1.25, S, R), -R * math.sqrt(0.25))
    assert shape_output(50.0, S, R) == R and shape_output(-50.0, S, R) == -R
    assert_allclose(shape_output(1.25, S, R, Shaping.LINEAR), 1.25)
    u = np.linspace(-6, 6, 101)
    y = shape_output(u, S, R)
    assert np.all(np.diff(y) >= 0)  # monotonic
    assert_allclose(y, -y[::-1], atol=1e-12)  # odd


def test_describing_function_against_closed_forms():
    # below saturation: N = c R / sqrt(A S), c = (4/pi) int_0^{pi/2} sin^1.5 = 1.11284 (Gamma functions)
    assert_allclose(SQRT_DF_CONSTANT, 1.1128357889, rtol=1e-9)
    for A in (1e-4, 0.01, 0.5, 1.0, 5.0):
        assert_allclose(describing_function(A, S, R), SQRT_DF_CONSTANT * R / math.sqrt(A * S), rtol=1e-6)
    # linear shaping below saturation: N = R / S
    assert_allclose(describing_function(2.0, S, 2.5, Shaping.LINEAR), 0.5, rtol=1e-9)
    # far above saturation both become a relay of height R: N -> 4 R / (pi A)
    for kind in Shaping:
        assert_allclose(describing_function(1e4, S, R, kind), 4 * R / (math.pi * 1e4), rtol=2e-3)
    # the least-squares gain over [-U, U] of the root: (int u^1.5 du)/(int u^2 du) = (3/2.5) R/sqrt(S U)
    assert_allclose(equivalent_gain(1.0, S, R), 1.2 * R / math.sqrt(S), rtol=1e-6)
    with pytest.raises(ValueError, match="amplitude"):
        describing_function(0.0, S, R)


@pytest.mark.slow
def test_shaping_raises_the_gain_and_eats_the_margins_near_zero_error(tuned_r1):
    rep = shaping_analysis(tuned_r1.attitude, saturation=S, output_range=R)
    gains = [r.gain for r in rep.rows]
    pms = [r.phase_margin for r in rep.rows]
    assert all(b < a for a, b in zip(gains, gains[1:]))  # errors grow along the rows: N falls
    assert all(b > a for a, b in zip(pms, pms[1:]))  # ... and the phase margin comes back
    assert rep.rows[0].phase_margin < tuned_r1.attitude.metrics.phase_margin / 2
    # the predicted limit cycle (N = GM) is far below the touchdown tolerance for this gain margin
    assert 0 < rep.limit_cycle_error < math.radians(0.01)
    lin = shaping_analysis(tuned_r1.attitude, saturation=S, output_range=R, kind=Shaping.LINEAR)
    assert_allclose([r.gain for r in lin.rows[:5]], 1.0, rtol=1e-6)  # linear: the design itself
    assert_allclose(lin.rows[0].phase_margin, tuned_r1.attitude.metrics.phase_margin, atol=1e-3)
    assert lin.limit_cycle_error == 0.0
