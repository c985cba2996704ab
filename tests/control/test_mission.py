"""Mission pass criteria on constructed runs: each criterion flips exactly at its tolerance."""

import math

import numpy as np
import pytest

from mhrtrajopt.control import ClosedLoopRun, default_spec, judge_commands, judge_run

SPEC = default_spec()


def _run(heights, commands=None, angles_deg=None, x=None, energy=None, failure=None, hops=None):
    n = len(heights)
    return ClosedLoopRun(
        label="t", hops_requested=hops or n, touchdown_angles=np.radians(angles_deg if angles_deg is not None else
                                                                         np.zeros(n)),
        apex_x=np.asarray(x if x is not None else np.zeros(n)), apex_heights=np.asarray(heights, dtype=float),
        failure=failure, tolerance=SPEC.verification.touchdown_tolerance, runtime=0.0,
        commands=np.asarray(commands if commands is not None else np.ones(n), dtype=float),
        electrical_energy=np.asarray(energy if energy is not None else np.full(n, 30.0)))


def _crit(result, name):
    return next(c for c in result.criteria if c.name == name)


def test_apex_drift_touchdown_and_energy_flip_at_their_tolerances():
    ok = judge_run(_run([0.971] * 10), SPEC, 30.0)
    assert ok.ok, ok.failed()
    low = judge_run(_run([0.969] * 10), SPEC, 30.0)
    assert not _crit(low, "apex_mean").ok and low.failed() == ["apex_mean: 3.1 % <= 3 %"]
    dip = judge_run(_run([1.0] * 9 + [0.89]), SPEC, 30.0)
    assert _crit(dip, "apex_mean").ok and not _crit(dip, "apex_min").ok
    drift = judge_run(_run([1.0] * 4, x=[0.0, 0.1, 0.2, -0.26]), SPEC)
    assert [c.name for c in drift.criteria if not c.ok] == ["drift"]
    # 19 of 20 hops within 2 deg is 95 %: passes; 18 of 20 fails
    assert _crit(judge_run(_run([1.0] * 20, angles_deg=[0.5] * 19 + [2.5]), SPEC), "touchdown").ok
    assert not _crit(judge_run(_run([1.0] * 20, angles_deg=[0.5] * 18 + [2.5] * 2), SPEC), "touchdown").ok
    assert _crit(judge_run(_run([1.0] * 4, energy=[32.9] * 4), SPEC, 30.0), "energy").ok
    assert not _crit(judge_run(_run([1.0] * 4, energy=[33.1] * 4), SPEC, 30.0), "energy").ok
    assert all(c.name != "energy" for c in judge_run(_run([1.0] * 4), SPEC).criteria)  # no nominal: not judged


def test_a_failed_or_short_run_does_not_pass():
    failed = judge_run(_run([1.0] * 3, failure="slip", hops=10), SPEC)
    assert not failed.ok and failed.failed()[0] == "completed: 3 of 10 hops (failed: slip)"


def test_settling_counts_the_hops_after_each_change():
    cmd = [1.0] * 5 + [2.0] * 6 + [1.0] * 6
    h = [1.0] * 5 + [1.5, 1.8, 1.92, 1.98, 2.0, 2.01] + [1.4, 1.2, 1.06, 1.04, 1.0, 0.99]
    res = judge_commands(_run(h, commands=cmd), SPEC)
    changes = res.details["changes"]
    # 1 -> 2 m: 1.92 (3rd hop) is inside the 5 % band and stays; 2 -> 1 m: 1.04 (4th hop)
    assert [c["settle_hops"] for c in changes] == [3, 4]
    assert changes[0]["overshoot_pct"] == pytest.approx(1.0) and changes[1]["overshoot_pct"] == pytest.approx(1.0)
    assert res.ok
    slow = judge_commands(_run(h[:11] + [1.4, 1.2, 1.1, 1.06, 1.04, 1.0], commands=cmd), SPEC)
    assert not slow.ok and slow.details["changes"][1]["settle_hops"] == 5
    never = judge_commands(_run(h[:11] + [1.4, 1.2, 1.1, 1.1, 1.1, 1.1], commands=cmd), SPEC)
    assert math.isinf(never.details["changes"][1]["settle_hops"]) and not never.ok
