"""Simulations in threads give the results of the same simulations run one after the other, bit for bit.

The sweep engine accepts any executor, so a user may run simulations in a
ThreadPoolExecutor (or a dask cluster with several threads per worker). The
compiled path's scratch memory and the FastFunction buffers of the model's
kernels are therefore per simulation or per thread, never shared: eight
simulations (both integrator paths, two robots, every strategy) run serially
and in four threads must agree exactly.
"""

from concurrent.futures import ThreadPoolExecutor

import numpy as np

from mhrtrajopt.model import R1, R2
from mhrtrajopt.sim import SimulationOptions, simulate
from mhrtrajopt.sim.results import LEDGER_KEYS, TIME_SERIES_KEYS
from mhrtrajopt.sim.strategies import make_strategy

_CASES = [
    (R1, "C0", {}, 1.0, "auto"),
    (R1, "C1", {"alpha_p": 0.6}, 2.0, "auto"),
    (R1, "C2", {"alpha_p": 0.8, "threshold": 1.0}, 0.5, "auto"),
    (R1, "C3", {"alpha_p": 0.7, "on_time": 0.05}, 1.5, "auto"),
    (R2, "C2", {"alpha_p": 0.5, "threshold": 0.5, "thrust_in_drop": True, "thrust_in_stance": True}, 1.0, "auto"),
    (R2.replace(tau_motor=0.0), "C1", {"alpha_p": 0.6}, 0.8, "auto"),
    (R1, "C2", {"alpha_p": 0.8, "threshold": 1.0}, 1.0, "scipy"),
    (R2, "C3", {"alpha_p": 0.7, "on_time": 0.05}, 0.6, "scipy"),
]


def _run(case):
    robot, name, kw, h, path = case
    res = simulate(robot, make_strategy(name, robot, **kw), h, hops=2, theta0=0.01,
                   options=SimulationOptions(integrator=path))
    out = [res.termination, res.inputs["integrator"]]
    for hop in res.hops:
        out.append((hop.h_r, hop.failure, [(v.kind, v.t_in_phase) for v in hop.violations]))
        for ph in hop.phases:
            out.append([np.asarray(getattr(ph, key)).copy() for key in TIME_SERIES_KEYS])
            if ph.Fx is not None:
                out.append([ph.Fx.copy(), ph.Fy.copy()])
        if "ledger" in hop.info:
            out.append([getattr(hop.info["ledger"], key) for key in (*LEDGER_KEYS, "LE_start", "LE_end")])
    return out


def _equal(a, b) -> bool:
    if isinstance(a, np.ndarray):
        return isinstance(b, np.ndarray) and a.shape == b.shape and np.array_equal(a, b, equal_nan=True)
    if isinstance(a, (list, tuple)):
        return len(a) == len(b) and all(_equal(x, y) for x, y in zip(a, b))
    return a == b or (a != a and b != b)


def test_threaded_simulations_equal_serial_ones_bit_for_bit():
    serial = [_run(case) for case in _CASES]
    assert {s[1] for s in serial} == {"compiled", "scipy"}  # both paths are exercised
    for _ in range(2):  # twice: the interleaving differs from run to run
        with ThreadPoolExecutor(4) as pool:
            threaded = list(pool.map(_run, _CASES * 2))
        for i, result in enumerate(threaded):
            assert _equal(serial[i % len(_CASES)], result), f"case {i % len(_CASES)} differs in a thread"
