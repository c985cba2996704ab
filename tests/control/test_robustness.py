"""The robustness set: its plants, the screening, the worst case and the simulator reproducing it."""

import math

import pytest

from mhrtrajopt.control import CascadeGains, OrientationSource, default_spec, perturbed_plant, robust_margins, \
    robustness_cases, simulated_step
from mhrtrajopt.model import R1


def test_the_set_has_one_parameter_plants_and_every_corner():
    spec = default_spec()
    cases = robustness_cases(R1, spec)
    singles = {c.name for c in cases["single"]}
    assert singles == {"tau 15 ms", "tau 50 ms", "delay +10 ms", "mass -20 %", "mass +20 %", "inertia -20 %",
                       "inertia +20 %", "orientation mocap"}
    assert len(cases["corners"]) == 2 * 2 * 2 * 2 * 2  # lag ends x delay on/off x mass x inertia x source
    r, s = perturbed_plant(R1, spec.sensors, {"motor_lag": 0.05, "delay": 0.01, "mass": 0.2, "inertia": -0.2,
                                              "orientation_source": "mocap"})
    assert r.tau_motor == 0.05 and s.actuator_delay == pytest.approx(0.01)
    assert r.m_total == pytest.approx(1.2 * R1.m_total) and r.I_body == pytest.approx(0.8 * R1.I_body)
    assert s.orientation_source is OrientationSource.MOCAP
    with pytest.raises(ValueError, match=r"unknown robustness parameter\(s\) \['wind'\]"):
        perturbed_plant(R1, spec.sensors, {"wind": 1.0})


@pytest.mark.slow
def test_the_worst_plant_is_reported_and_the_simulator_reproduces_it(tuned_r1):
    """The default design does not meet the loop spec on the whole set: the worst plant is the slowest motors,
    the extra delay and the heavier robot; motor lag and delay each break the phase margin alone. The
    reported worst case (python-control on the linear model) is reproduced by the sampled nonlinear loop in the
    simulator at that plant: the same settling time and overshoot."""
    spec = default_spec()
    rep = robust_margins(R1, spec, tuned_r1)
    assert not rep.spec_met and rep.all_stable
    w = rep.worst
    assert w.case.changes["motor_lag"] == 0.05 and w.case.changes["delay"] == 0.01
    assert "attitude.phase_margin" in w.failing
    assert w.attitude.phase_margin < math.radians(25.0) < spec.attitude.phase_margin
    breaks = rep.breaking()
    assert "attitude.phase_margin" in breaks["motor_lag"] and "attitude.phase_margin" in breaks["delay"]
    assert "orientation_source" not in breaks  # with dead reckoning the source does not enter the linear loop
    # each screened single plant agrees with python-control on the nominal within a fraction of a degree
    assert rep.nominal.screen["attitude"]["phase_margin_deg"] == pytest.approx(
        math.degrees(rep.nominal.attitude.phase_margin), abs=0.3)
    gains = CascadeGains(tuned_r1.attitude.gains, tuned_r1.position.gains)
    st = simulated_step(w.case.robot, gains, spec.replace(sensors=w.case.sensors), amplitude=math.radians(3.0))
    assert st.settling_time == pytest.approx(w.attitude.settling_time, abs=3e-3)
    assert st.overshoot == pytest.approx(w.attitude.overshoot, abs=2e-3)
