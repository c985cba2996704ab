"""Loop models: the switches change the margins the way the physics says, discrete vs Pade agree."""

import math

import numpy as np
import pytest

from mhrtrajopt.control import LoopOptions, PDGains, SensorSpec, attitude_loop, attitude_plant, position_loop
from mhrtrajopt.control.tuning import _freq_bounds, _grid, loop_margins
from mhrtrajopt.control import default_spec
from mhrtrajopt.model import R1

SPEC = default_spec()
ATT = PDGains(4.0, 0.6)
POS = PDGains(0.26, 0.32)
W_ATT = _grid(*_freq_bounds(SPEC.attitude, 1e-3))
W_POS = _grid(*_freq_bounds(SPEC.position, 1e-3))


def _pm_att(options=LoopOptions(), sensors=SensorSpec()):
    return loop_margins(attitude_loop(R1, sensors, ATT, options).loop, W_ATT)[1]


def _pm_pos(options=LoopOptions(), sensors=SensorSpec()):
    return loop_margins(position_loop(R1, sensors, ATT, POS, 4.1, options=options).loop, W_POS)[1]


def test_discrete_and_pade_models_agree_on_the_margins():
    # the Pade models approximate the same delays: phase margins within 1 deg, crossovers within 1 %
    for loop in ("attitude", "position"):
        make = (lambda o: attitude_loop(R1, SensorSpec(), ATT, o)) if loop == "attitude" else (
            lambda o: position_loop(R1, SensorSpec(), ATT, POS, 4.1, options=o))
        w = W_ATT if loop == "attitude" else W_POS
        gm_d, pm_d, wc_d, _ = loop_margins(make(LoopOptions()).loop, w)
        gm_c, pm_c, wc_c, _ = loop_margins(make(LoopOptions(discrete=False)).loop, w)
        assert abs(math.degrees(pm_d - pm_c)) < 1.0, loop
        assert abs(wc_d / wc_c - 1) < 0.01, loop


def test_each_effect_costs_phase():
    base = _pm_att()
    # motor lag: 30 ms at ~16 rad/s costs about atan(0.03 * 16) = 26 deg
    assert math.degrees(_pm_att(LoopOptions(motor_lag=False)) - base) > 15.0
    # holding the 200 Hz orientation reading (no dead reckoning) delays the pitch by 2 ms on average
    # (1.9 deg at 16 rad/s), but only the kp part of the PD sees it (the rate comes from the gyro), so the
    # phase margin drops by a fraction of that; a latency adds its own; with dead reckoning the gyro
    # re-integration removes both
    held = _pm_att(sensors=SensorSpec(dead_reckoning=False))
    assert 0.1 < math.degrees(base - held) < 1.9
    assert _pm_att(sensors=SensorSpec(dead_reckoning=False, orientation_latency=0.005)) < held
    assert _pm_att(sensors=SensorSpec(orientation_latency=0.005)) == base
    assert _pm_att(LoopOptions(orientation_sensor=False), SensorSpec(dead_reckoning=False)) == base
    # motion capture: rate + 10 ms latency + frame differencing cost the position loop phase
    pos = _pm_pos()
    assert _pm_pos(LoopOptions(mocap=False)) > pos
    assert _pm_pos(sensors=SensorSpec(mocap_latency=0.030)) < pos


def test_the_discrete_loop_is_stable_and_its_poles_are_inside_the_unit_circle():
    model = attitude_loop(R1, SensorSpec(), ATT)
    assert model.dt == 1e-3 and model.is_stable()
    radii = np.abs(model.closed_loop_poles())
    assert radii.max() < 1.0
    # a gain far beyond the gain margin destabilises the sampled loop
    assert not attitude_loop(R1, SensorSpec(), ATT.scaled(500.0)).is_stable()


def test_plant_outputs_and_bad_input():
    plant = attitude_plant(R1, SensorSpec())
    assert plant.ninputs == 1 and plant.noutputs == 2
    with pytest.raises(ValueError, match="the cascade needs U1 > 0"):
        position_loop(R1, SensorSpec(), ATT, POS, 0.0)
    with pytest.raises(ValueError, match="pade_order = 0 is not allowed"):
        LoopOptions(pade_order=0)
    with pytest.raises(ValueError, match="PDGains.kp = -1 is not allowed"):
        PDGains(-1, 0.0)


def test_a_command_delay_costs_its_phase_at_crossover():
    """A pure delay d costs wc * d of phase at the crossover wc (and nothing in gain)."""
    base = attitude_loop(R1, SensorSpec(), ATT)
    delayed = attitude_loop(R1, SensorSpec(actuator_delay=0.010), ATT)
    gm0, pm0, wc0, _ = loop_margins(base.loop, W_ATT)
    gm1, pm1, wc1, _ = loop_margins(delayed.loop, W_ATT)
    assert wc1 == pytest.approx(wc0, rel=1e-6)
    assert math.degrees(pm0 - pm1) == pytest.approx(math.degrees(wc0 * 0.010), abs=0.05)
    cont = attitude_loop(R1, SensorSpec(actuator_delay=0.010), ATT, LoopOptions(discrete=False))
    assert math.degrees(loop_margins(cont.loop, W_ATT)[1]) == pytest.approx(math.degrees(pm1), abs=1.0)


def test_the_orientation_source_matters_only_without_dead_reckoning():
    assert _pm_att(sensors=SensorSpec(orientation_source="mocap")) == _pm_att()
    held_imu = _pm_att(sensors=SensorSpec(dead_reckoning=False))
    held_mocap = _pm_att(sensors=SensorSpec(dead_reckoning=False, orientation_source="mocap"))
    assert held_mocap < held_imu  # 100 Hz frames 10 ms old against 200 Hz readings
