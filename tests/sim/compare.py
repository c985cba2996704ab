"""Comparison of the SciPy (reference) and compiled paths of the simulator: every number of two runs of a case.

Shared by the compiled-integrator tests. ``RTOL`` is the relative agreement the issue asks for (the two
paths usually agree to the last bit); ledger terms agree to ``LEDGER_ATOL``.
"""

import dataclasses

import numpy as np

from mhrtrajopt.sim import SimulationOptions, simulate
from mhrtrajopt.sim.results import LEDGER_KEYS, TIME_SERIES_KEYS

RTOL = 1e-9  # relative agreement of the two paths [-]
LEDGER_ATOL = 1e-9  # [J]


def close(a, b, what: str, scale: float = 1.0, rtol: float = RTOL) -> None:
    """``b`` equals ``a`` (the reference) to ``rtol`` relative, ``rtol * scale`` absolute."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    assert a.shape == b.shape, f"{what}: shapes {a.shape} != {b.shape}"
    np.testing.assert_allclose(b, a, rtol=rtol, atol=rtol * scale, err_msg=what)


def compare(ref, fast) -> None:
    """Every number of two simulations of the same case agrees (``ref``: SciPy)."""
    assert ref.inputs["integrator"] == "scipy" and fast.inputs["integrator"] == "compiled"
    assert ref.termination == fast.termination
    assert len(ref.hops) == len(fast.hops)
    for a, b in zip(ref.hops, fast.hops):
        assert (a.h_r is None) == (b.h_r is None)
        close(a.h_d, b.h_d, "h_d")
        if a.h_r is not None:
            close(a.h_r, b.h_r, "h_r")
        assert [(v.kind, v.phase) for v in a.violations] == [(v.kind, v.phase) for v in b.violations]
        for va, vb in zip(a.violations, b.violations):
            close(va.t_in_phase, vb.t_in_phase, f"time of {va.kind}", scale=1.0)
        assert a.failure == b.failure
        assert [p.phase for p in a.phases] == [p.phase for p in b.phases]
        for pa, pb in zip(a.phases, b.phases):
            close(pa.duration, pb.duration, f"{pa.phase} duration")
            for key in TIME_SERIES_KEYS:  # every sample, so the final state of every phase too
                va, vb = getattr(pa, key), getattr(pb, key)
                close(va, vb, f"{pa.phase}.{key}", scale=max(1.0, float(np.max(np.abs(va)))))
            if pa.Fx is not None:
                scale = max(1.0, float(np.max(np.abs(pa.Fy))))
                close(pa.Fx, pb.Fx, f"{pa.phase}.Fx", scale=scale)
                close(pa.Fy, pb.Fy, f"{pa.phase}.Fy", scale=scale)
                close(pa.mu_required(), pb.mu_required(), f"{pa.phase} mu_required")
        if "ledger" in a.info:
            la, lb = a.info["ledger"], b.info["ledger"]
            for key in (*LEDGER_KEYS, "LE_start", "LE_end"):
                assert abs(getattr(la, key) - getattr(lb, key)) <= LEDGER_ATOL, key
            for key in ("alpha_r", "twr_cyc", "impulse", "electrical_energy", "touchdown_speed", "mu_required"):
                close(a.info[key], b.info[key], key)


def both(robot, policy, h, **kw):
    """The same simulation on both paths: ``(scipy, compiled)``.

    ``policy`` is a policy, or with ``fresh=True`` a zero-argument factory of one (a sampled policy keeps
    state, so each path needs its own, made alike).
    """
    fresh = kw.pop("fresh", False)
    opts = kw.pop("options", SimulationOptions())
    ref = simulate(robot, policy() if fresh else policy, h, options=dataclasses.replace(opts, integrator="scipy"),
                   **kw)
    fast = simulate(robot, policy() if fresh else policy, h,
                    options=dataclasses.replace(opts, integrator="compiled"), **kw)
    return ref, fast
