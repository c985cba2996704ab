"""The run's pools: background work collected whichever process ran it, a dead worker's tasks run again."""

import os
import time

import pytest

from mhrtrajopt.paper.settings import quick_settings
from mhrtrajopt.paper.state import RunState
from mhrtrajopt.sweep.engine import local_pool


def square(x):
    if x < 0:  # a worker that dies
        os._exit(3)
    time.sleep(0.05)
    return x * x


def _state(tmp_path, pool=None, background=None):
    return RunState(out=tmp_path, settings=quick_settings(2), pool=pool, background=background)


def test_collected_work_is_the_tasks_results_wherever_it_ran(tmp_path):
    with local_pool(2) as pool, local_pool(1) as background:
        state = _state(tmp_path, pool, background)
        assert state.start("sq", square, list(range(8)))
        assert state.collect("sq", square, list(range(8))) == [x * x for x in range(8)]
        assert "sq" not in state.pending


def test_a_dead_background_worker_gets_its_tasks_run_again(tmp_path):
    with local_pool(2) as pool, local_pool(1) as background:
        state = _state(tmp_path, pool, background)
        background.submit(square, -1)  # kills the background's worker: every task there fails
        assert state.start("sq", square, [2, 3, 4])
        assert state.collect("sq", square, [2, 3, 4]) == [4, 9, 16]
        state.drop_broken_pools()
        assert state.background is None and state.pool is pool
        assert not state.start("later", square, [1])  # no background pool any more: collect runs it
        assert state.collect("later", square, [1, 5]) == [1, 25]


def test_work_started_for_other_tasks_is_not_used(tmp_path):
    with local_pool(1) as background:
        state = _state(tmp_path, None, background)
        state.start("sq", square, [1, 2])
        assert state.collect("sq", square, [3]) == [9]


def test_without_pools_the_work_runs_here(tmp_path):
    state = _state(tmp_path)
    assert not state.start("sq", square, [1, 2])
    assert state.collect("sq", square, [1, 2]) == [1, 4]
    with pytest.raises(ValueError, match="workers = 0"):
        with local_pool(0):
            pass
