"""The stacked frequency response is python-control's, value for value."""

import warnings

import control
import numpy as np
import pytest

from mhrtrajopt.control import PDGains
from mhrtrajopt.control.loop import attitude_loop, position_loop
from mhrtrajopt.control.spec import OrientationSource, SensorSpec
from mhrtrajopt.control.tuning import evaluate_response, loop_margins
from mhrtrajopt.model import R1


@pytest.mark.parametrize("n, inputs, outputs, dt", [(2, 1, 1, 0), (7, 2, 3, 0), (40, 1, 1, 0.001), (5, 1, 2, 0.01)])
def test_random_systems_match_python_control_bit_for_bit(n, inputs, outputs, dt):
    sys = control.rss(n, outputs, inputs, dt=dt or 0, strictly_proper=False) if not dt else \
        control.drss(n, outputs, inputs, dt=dt)
    w = np.geomspace(1e-2, 0.99 * np.pi / dt if dt else 1e3, 700)
    x = np.exp(1j * w * dt) if dt else 1j * w
    assert np.array_equal(evaluate_response(sys, x), np.asarray(sys(x, squeeze=False)))


def _python_control(loop, w):
    with np.errstate(all="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore")
        gm, pm, _, wpc, wgc, _ = control.stability_margins(control.frd(loop, w))
    return gm, (np.radians(pm) if np.isfinite(pm) else -np.inf), wgc, wpc


@pytest.mark.parametrize("sensors", [SensorSpec(), SensorSpec(orientation_source=OrientationSource.MOCAP,
                                                                actuator_delay=0.01)], ids=["imu", "mocap-delay"])
@pytest.mark.parametrize("kp, kd", [(4.29, 0.64), (1.0, 0.05), (40.0, 3.0)], ids=["tuned", "soft", "hot"])
def test_the_shipped_loops_give_python_controls_margins(sensors, kp, kd):
    att = PDGains(kp, kd)
    for model in (attitude_loop(R1, sensors, att), position_loop(R1, sensors, PDGains(4.29, 0.64),
                                                                 PDGains(0.26 * kp / 4.29, 0.31), R1.weight)):
        w = np.geomspace(0.1, 0.999 * np.pi / model.loop.dt, 2500)
        got, want = loop_margins(model.loop, w), _python_control(model.loop, w)
        np.testing.assert_array_equal(got, want)


@pytest.mark.parametrize("seed", range(6))
def test_random_loops_give_python_controls_margins(seed):
    """Loops with several, one or no crossing (then inf and nan, as python-control gives them)."""
    rng = np.random.default_rng(seed)
    loop = control.drss(int(rng.integers(2, 9)), 1, 1, dt=0.001) * float(10.0 ** rng.uniform(-1, 1.5))
    w = np.geomspace(0.1, 0.999 * np.pi / 0.001, 800)
    np.testing.assert_array_equal(loop_margins(loop, w), _python_control(loop, w))


def test_a_point_on_a_pole_falls_back_to_python_control():
    sys = control.ss([[0.0, 1.0], [-4.0, 0.0]], [[0.0], [1.0]], [[1.0, 0.0]], [[0.0]])  # poles at +-2j
    x = np.array([1j, 2j, 3j])
    with pytest.warns(RuntimeWarning, match="singular"):
        want = np.asarray(sys(x, squeeze=False))
    with pytest.warns(RuntimeWarning, match="singular"):
        got = evaluate_response(sys, x)
    assert np.array_equal(got[..., [0, 2]], want[..., [0, 2]]) and np.isinf(got[0, 0, 1])


def test_transfer_functions_and_mimo_loops_are_python_controls_own():
    tf = control.tf([10.0], [1.0, 2.0, 1.0, 0.0])
    w = np.geomspace(0.01, 100, 500)
    np.testing.assert_array_equal(loop_margins(tf, w), _python_control(tf, w))
    x = 1j * w
    assert np.array_equal(evaluate_response(tf, x), np.asarray(tf(x, squeeze=False)))
    with pytest.raises(control.ControlMIMONotImplemented):
        loop_margins(control.rss(3, 2, 2), w)
