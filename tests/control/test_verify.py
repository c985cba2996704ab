"""Closed-loop verification in the nonlinear hybrid simulator."""

import math

import numpy as np
import pytest

from mhrtrajopt.control import (
    CascadeGains,
    ReboundFeedForward,
    compare_gains,
    default_spec,
    run_closed_loop,
)
from mhrtrajopt.control.spec import VerificationSpec
from mhrtrajopt.control.verify import TIGHT_OPTIONS
from mhrtrajopt.model import R1
from mhrtrajopt.sim import ConstantReboundThrust, Phase, simulate


def test_steady_alpha_keeps_the_height(alpha_r1):
    # model contract section 7: 0.6 m_T g gives delta_rd = 1.0954 with ideal motors; with the
    # 30 ms lag a little more than 0.6 keeps a 1 m hop
    assert 0.6 < alpha_r1 < 0.65
    res = simulate(R1, ConstantReboundThrust(alpha_r1, R1.weight), 1.0, hops=3, options=TIGHT_OPTIONS)
    assert abs(res.hops[-1].delta_rd - 1.0) < 2e-3  # apex thrust carried over between hops


@pytest.mark.slow
def test_tuned_gains_keep_the_touchdown_angle_within_tolerance_and_poor_gains_do_worse(tuned_r1, alpha_r1):
    spec = default_spec()
    gains = CascadeGains(tuned_r1.attitude.gains, tuned_r1.position.gains)
    tuned, poor = compare_gains(R1, gains, spec, workers=2, feedforward=ReboundFeedForward(alpha_r1 * R1.weight))
    v = spec.verification
    assert tuned.hops_requested == 50 and tuned.failure is None
    assert tuned.touchdown_angles.size == 50
    assert tuned.fraction_within >= v.required_fraction  # the issue: >= 95 % of 50 hops within tolerance
    assert tuned.p95_error < v.touchdown_tolerance
    # the poor set (tuned x 0.1) is measurably worse: a smaller share within tolerance and larger errors
    assert poor.fraction_within < tuned.fraction_within - 0.2
    assert poor.mean_error > 3 * tuned.mean_error
    # horizontal drift stays bounded for the tuned gains (0.05 m/s apex kicks, ~1 s hops)
    assert tuned.max_drift < 0.5
    summary = tuned.summary()
    assert summary["within_tolerance_pct"] >= 95 and summary["hops_requested"] == 50
    assert tuned.inputs["seed"] == v.seed and "robot" in tuned.inputs and "version" in tuned.inputs


@pytest.mark.slow
def test_an_external_feedforward_profile_drives_the_closed_loop(tuned_r1, alpha_r1):
    # an optimiser's schedule: (phase, t) -> (U1, U2); here a rebound thrust that decays over the rebound
    U0 = alpha_r1 * R1.weight

    class Schedule:
        def __call__(self, phase, t):
            return (U0 * 1.15 * math.exp(-t / 1.5), 0.0) if phase is Phase.REBOUND else (0.0, 0.0)

    gains = CascadeGains(tuned_r1.attitude.gains, tuned_r1.position.gains)
    spec = default_spec().replace(verification=VerificationSpec(hops=3, seed=7))
    run = run_closed_loop(R1, gains, spec, feedforward=Schedule(), label="scheduled")
    assert run.failure is None and run.apex_heights.size == 3
    base = run_closed_loop(R1, gains, spec, feedforward=ReboundFeedForward(U0), label="c1")
    # a different schedule gives different apexes (it is really used)
    assert not np.allclose(run.apex_heights, base.apex_heights, rtol=1e-3)
    assert run.inputs["feedforward"]["kind"] == "Schedule"
