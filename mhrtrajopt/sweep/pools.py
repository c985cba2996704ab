"""Worker processes of the sweeps: the local pool, its start-up, Ctrl-C handling and clean stops.

A sweep's workers are interpreters with single-threaded numerical libraries
(:data:`WORKER_THREAD_ENV`), started by :func:`local_pool` (or by
:func:`~mhrtrajopt.sweep.engine.run_sweep` for itself) from
:func:`worker_context`: forked from a fork server that imported the
package's sweep modules once (:data:`PRELOAD`), where the platform has one,
else spawned (each importing the package itself). Each counts a Ctrl-C
(:class:`_InterruptWatch`: the running case is discarded and the worker
exits), dies with its parent, and is stopped after an interrupt by
:func:`_stop_pool` (SIGINT, then killed after a grace period).
"""

from __future__ import annotations

import concurrent.futures as cf
import contextlib
import ctypes
import multiprocessing
import multiprocessing.connection
import os
import signal
import sys
import threading
import time
from typing import Any, Iterable, Iterator

__all__ = ["local_pool", "raise_if_interrupted", "worker_context", "start_worker_server", "result_of", "completed",
           "WORKER_THREAD_ENV", "PRELOAD", "WAIT_SLICE"]

#: The longest single wait of this process's main thread for a worker [s] (see :func:`result_of`).
WAIT_SLICE = 0.2

#: Modules the fork server imports before it forks the first worker: what the case kinds of the package
#: need (a spawned worker imports them itself, about 0.3 s of CPU each; a forked one has them already).
PRELOAD = ("mhrtrajopt.sweep.engine", "mhrtrajopt.studies.map_cases", "mhrtrajopt.steady.steady_state")

#: Environment variables set to ``"1"`` in the workers of the local pool, so
#: that numerical libraries do not start threads of their own.
WORKER_THREAD_ENV = (
    "OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "VECLIB_MAXIMUM_THREADS",
    "NUMEXPR_NUM_THREADS", "BLIS_NUM_THREADS",
)


# --------------------------------------------------------------------------
# Interrupts and worker processes
# --------------------------------------------------------------------------
class _InterruptWatch:
    """The SIGINT handler of a process that runs cases.

    It counts every Ctrl-C. While ``armed`` (the case kind's own code runs)
    it also raises :class:`KeyboardInterrupt`, as Python's default handler
    does. Code that swallows that exception (IPOPT inside CasADi turns it
    into a solver status) cannot hide the interrupt: the engine checks the
    count after every case and discards an interrupted case. While not armed
    (a cache entry is being written, a worker waits for work) it only
    counts, so a write completes and an idle worker prints no traceback.
    """

    def __init__(self) -> None:
        self.count = 0
        self.armed = False

    def __call__(self, signum: int, frame: Any) -> None:
        self.count += 1
        if self.armed:
            raise KeyboardInterrupt

    @contextlib.contextmanager
    def arming(self, armed: bool = True) -> Iterator[None]:
        """Raise on a Ctrl-C inside the block (``armed``) or only count it."""
        saved, self.armed = self.armed, armed
        try:
            yield
        finally:
            self.armed = saved

    def check(self) -> None:
        """Raise :class:`KeyboardInterrupt` if a Ctrl-C reached this process."""
        if self.count:
            raise KeyboardInterrupt


@contextlib.contextmanager
def _watching() -> Iterator[_InterruptWatch]:
    """This process's interrupt watch: the one installed, or one installed for the block.

    Off the main thread (no signal arrives there) or when SIGINT is ignored
    or left to the system, a watch that never counts is returned.
    """
    current = signal.getsignal(signal.SIGINT)
    if isinstance(current, _InterruptWatch):
        yield current
        return
    watch = _InterruptWatch()
    if current in (signal.SIG_IGN, signal.SIG_DFL, None) or threading.current_thread() is not threading.main_thread():
        yield watch
        return
    signal.signal(signal.SIGINT, watch)
    try:
        yield watch
    finally:
        signal.signal(signal.SIGINT, current)


def raise_if_interrupted() -> None:
    """Raise :class:`KeyboardInterrupt` if a Ctrl-C reached this sweep process.

    For a case kind whose solver turns a Ctrl-C into a failure status (IPOPT
    in CasADi does): call it before retrying, so that an interrupt is never
    retried away. The engine discards an interrupted case in any event.
    """
    handler = signal.getsignal(signal.SIGINT)
    if isinstance(handler, _InterruptWatch):
        handler.check()


def _worker_init(parent_pid: int) -> None:
    """Initializer of the local pool's workers: count Ctrl-C (see :class:`_InterruptWatch`), die with the parent."""
    if signal.getsignal(signal.SIGINT) is signal.default_int_handler:
        signal.signal(signal.SIGINT, _InterruptWatch())
    if sys.platform.startswith("linux"):
        try:  # PR_SET_PDEATHSIG = 1: the kernel kills this worker when its parent dies, even inside a solver
            ctypes.CDLL(None, use_errno=True).prctl(1, int(signal.SIGKILL), 0, 0, 0)
        except (OSError, AttributeError):  # pragma: no cover - no prctl: the watchdog thread below still runs
            pass
    parent = multiprocessing.parent_process()
    if parent is None or not parent.is_alive():  # the parent died before the line above
        os._exit(1)
    threading.Thread(target=_exit_with_parent, args=(parent_pid,), name="mhrtrajopt-parent-watch",
                     daemon=True).start()


def _exit_with_parent(parent_pid: int) -> None:
    """Wait for the parent process to end, then end this worker (the portable half of :func:`_worker_init`).

    The parent is the process that made the pool (a forked worker's own parent is the fork server, which
    exits when that process does: ``PR_SET_PDEATHSIG`` then ends the worker too).
    """
    parent = multiprocessing.parent_process()
    if parent is not None and getattr(parent, "sentinel", None) is not None:
        parent.join()  # returns when the parent's end of the sentinel pipe closes
    else:  # pragma: no cover - no sentinel
        while os.getppid() == parent_pid:
            time.sleep(0.5)
    os._exit(1)


def worker_context() -> Any:
    """The multiprocessing context of the local pools: ``"forkserver"`` preloading :data:`PRELOAD`, else ``"spawn"``.

    A forked worker starts in milliseconds with the modules imported (the server pays the imports once,
    under the single-threaded environment of the first pool's start); ``"spawn"`` (Windows, macOS
    builds without a fork server) starts a fresh interpreter per worker. Both re-import the main script
    as ``"__mp_main__"``, so a script that starts sweeps needs the usual ``if __name__ == "__main__":``.

    Returns
    -------
    multiprocessing.context.BaseContext
    """
    if "forkserver" not in multiprocessing.get_all_start_methods():  # pragma: no cover - Windows
        return multiprocessing.get_context("spawn")
    ctx = multiprocessing.get_context("forkserver")
    ctx.set_forkserver_preload(list(PRELOAD))  # read when the server starts (the first pool); harmless after
    return ctx


def _stop_pool(pool: cf.ProcessPoolExecutor, grace: float) -> None:
    """Stop the local pool after an interrupt: cancel what has not started, interrupt the workers, end stragglers.

    Each worker gets SIGINT (a Ctrl-C in a terminal already sent them one):
    its running case is discarded, nothing of it is cached, and it exits.
    Workers still alive after ``grace`` seconds (inside C code that does not
    look at signals) are killed; their finished cases are already cached.
    """
    procs = [p for p in list((getattr(pool, "_processes", None) or {}).values()) if p is not None]
    pool.shutdown(wait=False, cancel_futures=True)
    for p in procs:
        with contextlib.suppress(ProcessLookupError, OSError, ValueError):
            if p.is_alive():
                os.kill(p.pid, signal.SIGINT)
    sentinels = {}
    for p in procs:
        with contextlib.suppress(ValueError, OSError):
            sentinels[p.sentinel] = p
    deadline = time.monotonic() + grace
    while sentinels and time.monotonic() < deadline:
        for s in multiprocessing.connection.wait(list(sentinels), timeout=max(0.0, deadline - time.monotonic())):
            sentinels.pop(s, None)
    for p in sentinels.values():
        with contextlib.suppress(ProcessLookupError, OSError, ValueError):
            p.kill()


def result_of(future: cf.Future) -> Any:
    """``future.result()``, waited for in slices of :data:`WAIT_SLICE`.

    The kernel may hand a Ctrl-C to any thread of the process; Python then only sets a flag that the main
    thread reads between bytecodes, so one long wait for a task of minutes would hold the interrupt back
    until the task ends. Short waits let it through at once.

    Parameters
    ----------
    future : concurrent.futures.Future

    Returns
    -------
    Any
        The task's result (its exception is raised, as ``result()`` raises it).
    """
    while True:
        try:
            return future.result(timeout=WAIT_SLICE)
        except cf.TimeoutError:
            if future.done():  # the task itself raised TimeoutError
                raise


def completed(futures: Iterable[cf.Future]) -> Iterator[cf.Future]:
    """The futures as they finish (``concurrent.futures.as_completed``), waited for in slices of
    :data:`WAIT_SLICE` so a Ctrl-C gets through (see :func:`result_of`); those that finish within one
    slice come in the order of ``futures``.

    Parameters
    ----------
    futures : iterable of concurrent.futures.Future

    Yields
    ------
    concurrent.futures.Future
        Each future once, done.
    """
    order = {fut: i for i, fut in enumerate(futures)}
    pending = set(order)
    while pending:
        done, pending = cf.wait(pending, timeout=WAIT_SLICE, return_when=cf.FIRST_COMPLETED)
        yield from sorted(done, key=order.__getitem__)


def start_worker_server() -> bool:
    """Start the fork server of :func:`worker_context` now, without waiting for it (no-op without one).

    The server imports :data:`PRELOAD` (about 0.3 s) before it can fork the first worker; a command that
    will start workers calls this first, so that import runs beside the command's own imports instead
    of after them. The server starts with the single-threaded environment of the workers.

    Returns
    -------
    bool
        True when a fork server is (now) running, False where the pools spawn their workers.
    """
    ctx = worker_context()
    if ctx.get_start_method() != "forkserver":  # pragma: no cover - Windows
        return False
    from multiprocessing import forkserver

    with _single_threaded_env():
        forkserver.ensure_running()
    return True


@contextlib.contextmanager
def local_pool(workers: int, *, interrupt_grace: float = 10.0) -> Iterator[cf.ProcessPoolExecutor]:
    """A process pool to share between many sweeps and tasks (the one :func:`run_sweep` makes for itself).

    Every sweep's own pool pays the workers' start-up (a process, the model's Functions, the compiled
    simulator) again; a run of many sweeps (``mhrtrajopt reproduce``)
    passes this one as their ``executor`` instead, so the workers start once and keep their per-process
    caches. The workers are started at once, with single-threaded BLAS (as :func:`run_sweep`'s), and
    stopped on leaving the block (after a Ctrl-C as :func:`run_sweep` stops its own: SIGINT, then killed
    after ``interrupt_grace`` seconds).

    Parameters
    ----------
    workers : int
        Processes [-] (>= 1).
    interrupt_grace : float
        Seconds the workers get to stop after an interrupt [s].

    Yields
    ------
    concurrent.futures.ProcessPoolExecutor
    """
    n = int(workers)
    if n < 1:
        raise ValueError(f"workers = {workers!r} is not allowed: it must be an integer >= 1")
    pool = cf.ProcessPoolExecutor(max_workers=n, mp_context=worker_context(), initializer=_worker_init,
                                  initargs=(os.getpid(),))
    try:
        with _single_threaded_env():  # the workers start now, with this environment
            for fut in [pool.submit(os.getpid) for _ in range(n)]:
                result_of(fut)
        yield pool
    except BaseException:
        _stop_pool(pool, float(interrupt_grace))
        raise
    pool.shutdown(wait=True)


@contextlib.contextmanager
def _single_threaded_env() -> Iterator[None]:
    """Set the thread-count variables to 1 while workers are started, then restore them."""
    saved = {k: os.environ.get(k) for k in WORKER_THREAD_ENV}
    try:
        for k in WORKER_THREAD_ENV:
            os.environ[k] = "1"
        yield
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


def _available_cpus() -> int:
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - not on Linux
        return max(1, os.cpu_count() or 1)
