"""PD tuning: python-control's margins and step metrics meet the spec; impossible specs get clear errors."""

import math
import warnings

import control
import numpy as np
import pytest

from mhrtrajopt.control import (
    LoopSpec,
    SpecificationError,
    check_feasibility,
    default_spec,
    tune_attitude,
)
from mhrtrajopt.control.tuning import _FastLoop, _plant3_attitude, _margins_from_response
from mhrtrajopt.control.loop import LoopOptions
from mhrtrajopt.model import R1

pytestmark = pytest.mark.slow  # the session fixture tunes the cascade (~10-20 s)


def _python_control_check(design):
    """Independent python-control evaluation: margin() on the loop, step_info on step_response, poles."""
    spec = design.spec
    loop = design.model.loop
    w = np.geomspace(spec.crossover_min / 50, math.pi / design.model.dt * 0.999, 4000)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        gm, pm, wpc, wgc = control.margin(control.frd(loop, w))
        T = np.arange(0.0, 3 * spec.settling_time_max, design.model.dt)
        resp = control.step_response(design.model.closed, T=T)
        info = control.step_info(np.ravel(resp.outputs), T=resp.time, SettlingTimeThreshold=0.02)
    poles = control.poles(design.model.closed)
    return gm, math.radians(pm), wgc, info, poles


@pytest.mark.parametrize("loop", ["attitude", "position"])
def test_tuned_loops_meet_the_spec_by_python_control(tuned_r1, loop):
    design = getattr(tuned_r1, loop)
    spec = design.spec
    gm, pm, wc, info, poles = _python_control_check(design)
    assert pm >= spec.phase_margin, math.degrees(pm)
    assert gm >= spec.gain_margin, gm
    assert spec.crossover_min <= wc <= spec.crossover_max, wc
    assert info["Overshoot"] / 100 <= spec.overshoot_max, info
    assert info["SettlingTime"] <= spec.settling_time_max, info
    # the discrete loop at the stated 1 kHz rate is stable: every closed-loop pole inside the unit circle
    assert design.model.dt == 1e-3
    assert np.max(np.abs(poles)) < 1.0
    # and the report says the same (its metrics are python-control's)
    assert design.metrics.meets(spec) and design.slack > 0
    assert math.isclose(design.metrics.phase_margin, pm, abs_tol=math.radians(0.2))


def test_attitude_settles_well_inside_the_drop(tuned_r1):
    # model contract: the passive drop from 1 m lasts 0.456 s; the default spec asks for <= 0.35 s
    assert tuned_r1.attitude.metrics.settling_time < 0.456 * 0.8


def test_the_position_loop_is_slower_than_the_attitude_loop(tuned_r1):
    assert tuned_r1.position.metrics.crossover < tuned_r1.attitude.metrics.crossover / 3


def test_fast_margins_agree_with_python_control(tuned_r1):
    design = tuned_r1.attitude
    fast = _FastLoop(_plant3_attitude(R1, default_spec(), LoopOptions()), design.spec)
    stable, pm, gm, wc, os_, ts = fast.metrics(design.gains.kp, design.gains.kd)
    m = design.metrics
    assert stable
    assert math.isclose(pm, m.phase_margin, abs_tol=math.radians(0.1))
    assert math.isclose(gm, m.gain_margin, rel_tol=1e-3)
    assert math.isclose(wc, m.crossover, rel_tol=1e-3)
    assert abs(ts - m.settling_time) <= 2e-3  # the fast step is sampled every 2 ms


def _spec_with(section, **changes):
    base = default_spec()
    loop = getattr(base, section)
    values = {**loop.__dict__, **changes}
    return base.replace(**{section: LoopSpec(**values)})


@pytest.mark.parametrize("section, changes, message", [
    ("attitude", dict(crossover_min=700.0, crossover_max=2000.0),
     r"attitude crossover_min = 700 rad/s is at or above the Nyquist rate 628.3 rad/s of the 200 Hz orientation"),
    ("position", dict(crossover_min=320.0, crossover_max=400.0),
     r"Nyquist rate 314.2 rad/s of the 100 Hz motion capture"),
    ("position", dict(crossover_min=50.0, crossover_max=60.0), r"the outer loop of a cascade must be slower"),
    ("attitude", dict(phase_margin=math.radians(85.0)),
     r"attitude phase_margin = 85 deg cannot be reached: .* motor lag \(tau = 0.03 s\)"),
])
def test_impossible_specs_are_refused_before_tuning(section, changes, message):
    with pytest.raises(SpecificationError, match=message):
        check_feasibility(R1, _spec_with(section, **changes), U1=4.0)


def test_a_spec_the_optimiser_cannot_meet_says_which_requirement_fails():
    # a 30 ms motor lag cannot settle the pitch in 0.1 s with 35 deg of phase margin
    spec = _spec_with("attitude", settling_time_max=0.1)
    with pytest.raises(SpecificationError, match=r"attitude specification cannot be met: .* settling time .* > 0.1 s"):
        tune_attitude(R1, spec)


def test_margin_rules_on_a_known_loop():
    # L = 4 / (s (s + 1) (s + 2))... evaluated on a grid: python-control's own margins for reference
    L = control.tf([4.0], [1.0, 3.0, 2.0, 0.0])
    w = np.geomspace(1e-2, 1e2, 20000)
    resp = L(1j * w)
    gm, pm, wc = _margins_from_response(resp, w)
    gm_ref, pm_ref, _, wgc_ref = control.margin(L)
    assert math.isclose(gm, gm_ref, rel_tol=1e-4)
    assert math.isclose(math.degrees(pm), pm_ref, abs_tol=1e-3)
    assert math.isclose(wc, wgc_ref, rel_tol=1e-4)
