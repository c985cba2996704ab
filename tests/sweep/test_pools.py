"""The local pools' workers: forked from a fork server that imported the sweep modules once."""

from __future__ import annotations

import multiprocessing
import os
import sys

import pytest

from mhrtrajopt.sweep.engine import run_sweep
from mhrtrajopt.sweep.pools import PRELOAD, WORKER_THREAD_ENV, local_pool, start_worker_server, worker_context

needs_forkserver = pytest.mark.skipif("forkserver" not in multiprocessing.get_all_start_methods(),
                                      reason="no fork server on this platform (the pools spawn)")


class WhatTheWorkerHas:
    """A case kind reporting what its process had imported before the case and its thread settings."""

    kind = "test_worker_has"
    units: dict = {}

    def params(self):
        return {}

    def __call__(self, inputs):
        return {"preloaded": all(name in sys.modules for name in PRELOAD),
                "threads": ",".join(os.environ.get(k, "unset") for k in WORKER_THREAD_ENV),
                "pid": os.getpid(), "parent_is_caller": multiprocessing.parent_process().pid == inputs["caller"]}


@needs_forkserver
def test_the_pools_fork_their_workers_from_a_preloading_server():
    ctx = worker_context()
    assert ctx.get_start_method() == "forkserver"
    assert start_worker_server() is True
    result = run_sweep([{"caller": os.getpid(), "i": i} for i in range(4)], WhatTheWorkerHas(), workers=2,
                       chunksize=1, progress=False)
    outs = [r.outputs for r in result.records]
    assert all(r.ok for r in result.records)
    assert all(o["preloaded"] for o in outs)
    assert all(o["threads"] == ",".join("1" for _ in WORKER_THREAD_ENV) for o in outs)
    assert all(o["parent_is_caller"] for o in outs)  # the pool's maker is the parent the workers watch
    assert len({o["pid"] for o in outs}) <= 2


@needs_forkserver
def test_a_shared_local_pool_runs_sweeps_on_forked_workers():
    with local_pool(2) as pool:
        first = run_sweep([{"caller": os.getpid(), "i": i} for i in range(2)], WhatTheWorkerHas(), executor=pool,
                          chunksize=1, progress=False)
        second = run_sweep([{"caller": os.getpid(), "i": i} for i in range(2, 4)], WhatTheWorkerHas(),
                           executor=pool, chunksize=1, progress=False)
    pids = {r.outputs["pid"] for r in (*first.records, *second.records)}
    assert len(pids) <= 2 and all(r.outputs["preloaded"] for r in (*first.records, *second.records))


def _slow_value(x):
    import time

    time.sleep(0.5)
    return 2 * x


def _raises_timeout(x):
    raise TimeoutError(f"the task's own timeout {x}")


def test_result_of_waits_in_slices_and_gives_the_result_or_the_tasks_exception():
    import concurrent.futures as cf

    from mhrtrajopt.sweep.pools import WAIT_SLICE, result_of

    assert WAIT_SLICE < 0.5
    with cf.ThreadPoolExecutor(2) as pool:
        assert result_of(pool.submit(_slow_value, 21)) == 42  # longer than one slice
        with pytest.raises(TimeoutError, match="the task's own timeout 3"):  # not taken for a slice's end
            result_of(pool.submit(_raises_timeout, 3))


def test_completed_gives_every_future_once_when_done_and_same_slice_ones_in_order():
    import concurrent.futures as cf
    import threading

    from mhrtrajopt.sweep.pools import completed

    release = threading.Event()
    with cf.ThreadPoolExecutor(4) as pool:
        slow = pool.submit(release.wait, 30)  # finishes only when released: after the quick ones
        quick = [pool.submit(abs, -k) for k in range(3)]
        cf.wait(quick)
        it = completed([slow, *quick])
        first = [next(it) for _ in range(3)]
        assert not slow.done()
        release.set()
        rest = list(it)
    assert first == quick and rest == [slow]  # each once; those done together in the given order
    assert [f.result() for f in first] == [0, 1, 2] and slow.result() is True
