"""The controller that flies: simulated steps against the linear design, the square root's impossibility."""

import math

import pytest

from mhrtrajopt.control import CascadeGains, ShapingSpec, default_spec, simulated_step, sqrt_feasibility
from mhrtrajopt.control.flown import _admissible_ratio, noise_floor
from mhrtrajopt.control.loop import LoopOptions
from mhrtrajopt.control.tuning import _FastLoop, _plant3_attitude
from mhrtrajopt.model import R1

pytestmark = pytest.mark.slow  # the tuned cascade fixture and simulated 1 s drops


def test_the_linear_law_in_the_simulator_settles_as_the_linear_model_says(tuned_r1):
    """The sampled nonlinear loop (mixer, motor lag, sensor timing; no noise) of the default linear shaping is
    the discrete linear model: its step settles within 2 ms and overshoots within 0.1 point of python-control's."""
    gains = CascadeGains(tuned_r1.attitude.gains, tuned_r1.position.gains)
    m = tuned_r1.attitude.metrics
    for amplitude in (math.radians(0.5), math.radians(9.0)):
        st = simulated_step(R1, gains, default_spec(), amplitude=amplitude)
        assert abs(st.settling_time - m.settling_time) <= 2e-3, st.settling_time
        assert abs(st.overshoot - m.overshoot) <= 1e-3
        assert st.residual < 1e-3 * amplitude  # no limit cycle


def test_the_square_root_settles_by_sliding_and_chatters(tuned_r1):
    """With the square root the loop slides on kp e + kd omega = 0: the step settles in about ln(50) kd / kp
    whatever its size (0.58 s for these gains, spec 0.35 s) and the differential thrust chatters."""
    gains = CascadeGains(tuned_r1.attitude.gains, tuned_r1.position.gains)
    g = gains.attitude
    sliding = math.log(50.0) * g.kd / g.kp
    st = simulated_step(R1, gains, default_spec(), amplitude=math.radians(3.0), shaping=ShapingSpec(kind="sqrt"))
    assert st.settling_time == pytest.approx(sliding, rel=0.1)
    assert st.settling_time > default_spec().attitude.settling_time_max
    assert st.chatter_frequency > 20.0 and st.u2_rms > 100 * simulated_step(
        R1, gains, default_spec(), amplitude=math.radians(3.0)).u2_rms


def test_no_pd_gains_make_the_square_root_meet_the_default_spec():
    spec = default_spec()
    q = sqrt_feasibility(R1, spec, amplitude_ratio=100.0)
    # the margins need a PD zero below ~8.6 rad/s (kd/kp >= 0.116 s), so the sliding loop cannot settle in 0.35 s
    assert 0.1 < q.tau_min < 0.13 and q.settling_floor > spec.attitude.settling_time_max
    assert not q.feasible
    # and no zero tolerates the square root's gain spread over a 100:1 range of PD outputs (10x)
    assert q.best_ratio < q.required_ratio == pytest.approx(10.0)
    fast = _FastLoop(_plant3_attitude(R1, spec, LoopOptions()), spec.attitude)
    # the tuned linear design's zero (kd/kp = 0.149 s) keeps the margins over a gain range that contains 1
    assert _admissible_ratio(fast.P, fast.w, 0.1495, spec.attitude) > 1.5
    assert _admissible_ratio(fast.P, fast.w, 0.05, spec.attitude) == 0.0


def test_the_noise_floor_of_the_pd_output(tuned_r1):
    s = default_spec().sensors
    g = tuned_r1.attitude.gains
    assert noise_floor(g, default_spec()) == pytest.approx(
        math.sqrt(2) * math.hypot(g.kp * s.orientation_noise, g.kd * s.gyro_noise))
