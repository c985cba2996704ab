"""Run any list of cases (simulations, steady-state finds, optimiser solves) as one sweep.

A *case* is a mapping of input values (JSON scalars: ``str``, ``int``,
``float``, ``bool`` or ``None``); a *case kind* is a picklable callable
``kind(inputs) -> outputs`` turning one case into a mapping of output values.
:func:`run_sweep` runs every case of a list through one kind and returns a
:class:`SweepResult`: one :class:`CaseRecord` per case, in the order of the
list, whatever order the cases finished in.

What the engine guarantees
--------------------------
* **Parallel by default.** Cases run on a local process pool (forked from a
  fork server that imported the sweep modules once, else spawned; see
  :func:`~mhrtrajopt.sweep.pools.worker_context`), with the BLAS/OpenMP
  thread counts of the workers set to 1 through their environment, or on
  any :class:`concurrent.futures.Executor` passed as ``executor``; a ``dask.distributed.Client`` is accepted too (its
  ``get_executor()`` is used), so the same sweep runs on a cluster.
* **Chunks.** Cases go to the workers in contiguous chunks of the sweep order
  (``chunksize`` cases per task), so a kind that warm-starts from its previous
  case walks along its chunk. The chunks are cut from the whole case list and
  do not depend on the number of workers, so a serial and a parallel run see
  the same chunks.
* **One built kind per worker.** Before its first case in a process the
  engine calls the kind's optional ``setup()`` (build an NLP there); the set-up
  kind is kept for later tasks in that process. At the start of every chunk it
  calls the optional ``start_chunk()`` (reset warm starts there); a case of
  the chunk that is already cached is shown to the optional
  ``observe(inputs, outputs, ok)`` instead of being run, so a kind that
  warm-starts from its previous outputs gives the same results after a resume.
* **Failures are results.** An exception raised by the kind (any
  :class:`Exception`; raise :class:`CaseFailed` to give a reason and partial
  outputs) makes that case ``status = "failed"`` with the reason; it is never
  dropped and never stops the sweep. A kind raises :class:`CaseInfeasible`
  for a case that has no solution for a physical reason it can show (no
  equilibrium at that thrust): ``status = "infeasible"``, a result, not a
  failure.
* **An interrupt is an interrupt.** A Ctrl-C, in this process or in a worker,
  stops the sweep with :class:`KeyboardInterrupt` once the workers are
  stopped; the cases finished before it are in the cache, the interrupted
  ones are not recorded anywhere. This holds when the kind's own code
  swallows the interrupt (IPOPT inside CasADi turns it into a solver status):
  each process counts Ctrl-C in its own SIGINT handler and an interrupted
  case is discarded whatever it returned (:func:`raise_if_interrupted` lets
  a kind stop at once instead of retrying).
* **Workers die with their parent.** The local pool's workers end when the
  process that started them ends, even by SIGKILL (``PR_SET_PDEATHSIG`` on
  Linux, and a thread that waits on the parent everywhere).
* **Cache.** With ``cache_dir`` every finished case (ok, infeasible or
  failed) is written as one small JSON file, atomically, keyed by a SHA-256
  of the kind's name, its ``params``, the package version and the case
  inputs; a repeated or interrupted sweep recomputes only the cases without a
  valid file (``retry_failed`` also recomputes the failed ones). An entry
  that fails its checks (truncated, edited: see
  :mod:`~mhrtrajopt.sweep.cache`) is recomputed and rewritten with
  a :class:`CacheWarning` naming it; temporary files a killed run left behind
  are removed at the start.
* **Tidy, reproducible CSV.** :meth:`SweepResult.to_csv`: one row per case,
  ``case`` (index), the inputs, the outputs, ``status`` and ``reason``, each
  column the kind gives a unit written ``name [unit]`` in the header
  (``height [m]``, ``twr_cyc [-]``; :meth:`SweepResult.header`); floats
  are written as their shortest round-trip representation (``repr``), so the
  same sweep gives byte-identical CSV files serially, in parallel or from the
  cache (as long as each case's result depends only on its inputs and on the
  chunking).

A kind is any picklable callable; these optional attributes are used when
present: ``kind`` (a stable name for the cache key and the files; default the
callable's qualified name), ``params`` (a JSON-able mapping of the settings
shared by all cases, e.g. the robot and solver options: part of the cache key
and of the metadata), ``units`` (column name -> unit, for the CSV header and the metadata; ``"-"`` for a
ratio or a count),
``setup()``, ``start_chunk()`` and ``observe()``.

Example: an optimiser kind that builds its NLP once per worker and warm-starts
along its chunk (the pattern a ``"solve"`` kind follows)::

    class HeightSolve:
        kind = "min_energy_height"

        def __init__(self, robot):
            self.robot, self.nlp, self.last = robot, None, None

        def params(self):                       # shared settings: part of the cache key
            return {"robot": self.robot.to_dict()}

        def setup(self):                        # once per worker process
            self.nlp = build_nlp(self.robot)

        def start_chunk(self):                  # a new contiguous run of cases
            self.last = None

        def observe(self, inputs, outputs, ok): # a cached case of this chunk
            self.last = outputs if ok else None

        def __call__(self, inputs):
            sol = self.nlp.solve(inputs["height"], warm_start=self.last)
            if not sol.success:
                raise CaseFailed(f"solver: {sol.status}")
            self.last = {"twr_cyc": sol.twr_cyc}
            return self.last

    result = run_sweep([{"height": h} for h in heights], HeightSolve(R1), workers=2, cache_dir="cache")
    result.save("out", "heights")

Parallel runs on the local pool re-import the caller's ``__main__`` module in
each worker (fork server or spawn): a script calling :func:`run_sweep` needs
the usual ``if __name__ == "__main__":`` guard, and its kind must be
importable.
"""

from __future__ import annotations

import concurrent.futures as cf
import functools
import hashlib
import math
import os
import pickle
import time
import traceback
import warnings
from pathlib import Path
from typing import Any, Callable, Iterator, Mapping, Sequence

import numpy as np

from mhrtrajopt.sweep.pools import (  # noqa: F401 (re-exported: the pool's names stay importable here)
    WORKER_THREAD_ENV, _available_cpus, _exit_with_parent, _InterruptWatch, _single_threaded_env, _stop_pool,
    _watching, _worker_init, local_pool, raise_if_interrupted, worker_context, WAIT_SLICE,
)
from mhrtrajopt.sweep.cache import (
    CacheWarning, canonical_json, entry_path, read_entry, remove_stale_temporaries, write_entry,
)
from mhrtrajopt.sweep.records import CaseFailed, CaseInfeasible, CaseRecord, CaseStatus, SweepResult
from mhrtrajopt.io import to_jsonable

__all__ = [
    "CaseStatus",
    "CaseFailed",
    "CaseInfeasible",
    "CacheWarning",
    "CaseRecord",
    "SweepResult",
    "run_sweep",
    "local_pool",
    "case_key",
    "kind_name",
    "kind_params",
    "default_chunksize",
    "case_keys",
    "raise_if_interrupted",
    "WORKER_THREAD_ENV",
]

_SCALARS = (str, int, float, bool, type(None))


# --------------------------------------------------------------------------
# Hashing and checks
# --------------------------------------------------------------------------
def kind_name(kind: Callable) -> str:
    """The kind's ``kind`` attribute, or its qualified name.

    Parameters
    ----------
    kind : callable
        A case kind (an object, class or ``functools.partial``).

    Returns
    -------
    str
    """
    name = getattr(kind, "kind", None)
    if isinstance(name, str) and name:
        return name
    target = kind if isinstance(kind, (type, functools.partial)) or hasattr(kind, "__qualname__") else type(kind)
    if isinstance(target, functools.partial):
        target = target.func
    return f"{getattr(target, '__module__', '?')}.{getattr(target, '__qualname__', type(target).__name__)}"


def kind_params(kind: Callable) -> dict[str, Any]:
    """The kind's ``params`` mapping (empty when it has none), as JSON types.

    Parameters
    ----------
    kind : callable
        A case kind; its ``params`` may be a mapping or a method returning one.

    Returns
    -------
    dict of str to Any
    """
    params = getattr(kind, "params", None)
    if callable(params):
        params = params()
    return to_jsonable(dict(params or {}))


def case_key(kind: str, params: Mapping[str, Any], inputs: Mapping[str, Any], version: str) -> str:
    """Stable SHA-256 hex key of one case (kind name, params, package version, inputs).

    Parameters
    ----------
    kind : str
        The case kind's name (:func:`kind_name`).
    params : mapping
        The kind's parameters (:func:`kind_params`).
    inputs : mapping
        The case's inputs.
    version : str
        The package version.

    Returns
    -------
    str
        64 hexadecimal digits.
    """
    return case_keys(kind, params, [inputs], version)[0]


def case_keys(kind: str, params: Mapping[str, Any], cases: Sequence[Mapping[str, Any]], version: str) -> list[str]:
    """:func:`case_key` of every case of a sweep, the shared part serialised once.

    The keyed text is ``canonical_json({"kind": ..., "params": ..., "version": ..., "inputs": ...})``; with
    sorted keys it is the inputs' JSON between a fixed prefix and suffix, which are made once here (a
    robot's parameters are most of the text: 0.4 ms a case before).

    Parameters
    ----------
    kind : str
        The sweep kind, as :func:`case_key`.
    params : mapping
        The kind's parameters shared by every case, as :func:`case_key`.
    cases : sequence of mapping
        The cases' inputs.
    version : str
        The toolbox version, as :func:`case_key`.

    Returns
    -------
    list of str
        One key per case, in order.
    """
    rest = canonical_json({"kind": kind, "params": params, "version": version})  # '{"kind":...}', sorted keys
    head, tail = '{"inputs":', "," + rest[1:]  # "inputs" sorts first
    return [hashlib.sha256((head + canonical_json(inputs) + tail).encode("utf-8")).hexdigest() for inputs in cases]


def _check_inputs(cases: Sequence[Mapping[str, Any]]) -> list[dict[str, Any]]:
    out: list[dict[str, Any]] = []
    names: tuple[str, ...] | None = None
    for i, case in enumerate(cases):
        if not isinstance(case, Mapping):
            raise TypeError(f"case {i} must be a mapping of input names to values, got {type(case).__name__}")
        case = dict(case)
        for k, v in case.items():
            if not isinstance(k, str):
                raise TypeError(f"case {i}: input name {k!r} must be a str")
            if isinstance(v, (np.floating, np.integer, np.bool_)):
                v = v.item()
                case[k] = v
            if not isinstance(v, _SCALARS):
                raise TypeError(
                    f"case {i}: input {k!r} = {v!r} must be a str, int, float, bool or None "
                    "(put shared settings in the kind's params)"
                )
            if isinstance(v, float) and not math.isfinite(v):
                raise ValueError(f"case {i}: input {k!r} = {v!r} must be finite")
        if names is None:
            names = tuple(case)
        elif set(case) != set(names):
            raise ValueError(f"case {i} has inputs {sorted(case)}, but case 0 has {sorted(names)}: all cases "
                             "of a sweep need the same input names")
        out.append(case)
    return out


def default_chunksize(n_cases: int) -> int:
    """Cases per task when none is given: about 32 tasks, 1 to 64 cases each.

    It depends only on the number of cases (not on the workers), so serial and
    parallel runs cut the same chunks.

    Parameters
    ----------
    n_cases : int
        Number of cases of the sweep.

    Returns
    -------
    int
        ``ceil(n_cases / 32)`` clipped to 1 to 64.
    """
    return int(min(64, max(1, math.ceil(n_cases / 32))))


# --------------------------------------------------------------------------
# Running cases (in this process or in a worker)
# --------------------------------------------------------------------------
@functools.lru_cache(maxsize=8)
def _worker_slot(token: str) -> dict[str, Any]:
    """A per-process holder for the set-up kind of one sweep (a cache, not shared state)."""
    return {}


def _prepared(kind: Callable, token: str) -> Callable:
    slot = _worker_slot(token)
    if "kind" not in slot:
        setup = getattr(kind, "setup", None)
        if callable(setup):
            setup()
        slot["kind"] = kind
    return slot["kind"]


def _run_one(kind: Callable, inputs: Mapping[str, Any],
             watch: _InterruptWatch) -> tuple[dict[str, Any], CaseStatus, str, float]:
    t0 = time.perf_counter()
    try:
        with watch.arming():
            outputs = kind(dict(inputs))
        if not isinstance(outputs, Mapping):
            raise TypeError(f"case kind returned {type(outputs).__name__}, expected a mapping of outputs")
        status, reason = CaseStatus.OK, ""
    except CaseFailed as err:
        status = CaseStatus.INFEASIBLE if isinstance(err, CaseInfeasible) else CaseStatus.FAILED
        outputs, reason = err.outputs, err.reason
    except Exception as err:  # noqa: BLE001 - a failing case is a result, not a crash
        tb = traceback.extract_tb(err.__traceback__)
        where = f" (at {Path(tb[-1].filename).name}:{tb[-1].lineno})" if tb else ""
        outputs, status, reason = {}, CaseStatus.FAILED, f"{type(err).__name__}: {err}{where}"
    watch.check()  # a Ctrl-C during the case that its code swallowed: the case is no result, nothing is kept
    clean = {str(k): to_jsonable(v) for k, v in dict(outputs).items()}
    clash = sorted(set(clean) & set(inputs))
    if clash:
        clean, status = {}, CaseStatus.FAILED
        reason = f"the case kind returned output(s) {clash} with the name of an input; rename them"
    return clean, status, reason, time.perf_counter() - t0


def _prior(record: CaseRecord | None) -> tuple[dict[str, Any], bool] | None:
    return None if record is None else (dict(record.outputs), record.ok)


#: One computed case as a chunk returns it: index, outputs, status, reason, elapsed [s], written to the cache.
_Row = tuple[int, dict[str, Any], str, str, float, bool]


def _run_chunk(kind: Callable, token: str | None, chunk: list[tuple[int, str, dict[str, Any], Any]],
               cache: str | None, name: str, version: str) -> list[_Row]:
    """Run a contiguous slice of cases in one process; write each to the cache as it finishes.

    ``token`` keys the per-process set-up cache (None: ``kind`` is already set
    up). Cases with a cached record are not run: the kind's optional
    ``observe(inputs, outputs, ok)`` sees them instead, so a warm start along
    the slice is the same as in an uninterrupted sweep. A Ctrl-C stops the
    slice with :class:`KeyboardInterrupt`; the cases finished before it are
    in the cache, the interrupted one is not.
    """
    with _watching() as watch:
        watch.check()  # interrupted while waiting for this slice: start nothing
        with watch.arming():
            if token is not None:
                kind = _prepared(kind, token)
            start = getattr(kind, "start_chunk", None)
            if callable(start):
                start()
        observe = getattr(kind, "observe", None)
        out = []
        for index, key, inputs, prior in chunk:
            if prior is not None:
                if callable(observe):
                    with watch.arming():
                        observe(dict(inputs), prior[0], prior[1])
                continue
            outputs, status, reason, elapsed = _run_one(kind, inputs, watch)
            written = False
            if cache is not None:
                try:
                    write_entry(Path(cache), key, name, version, inputs, outputs, status, reason)
                    written = True
                except OSError:  # e.g. a remote worker without the folder: the parent writes it
                    pass
            out.append((index, outputs, status.value, reason, elapsed, written))
            watch.check()
        return out


def _read_cached(cache: Path, keys: list[str], inputs: list[dict[str, Any]], name: str, version: str,
                 retry_failed: bool) -> dict[int, CaseRecord]:
    """Records of the cases with a valid cache entry; one warning names the entries that failed their checks."""
    stale = remove_stale_temporaries(cache)
    if stale:
        warnings.warn(f"removed {len(stale)} temporary file(s) left in the cache {str(cache)!r} by a killed run",
                      CacheWarning, stacklevel=3)
    records: dict[int, CaseRecord] = {}
    invalid: list[str] = []
    for i, (key, case) in enumerate(zip(keys, inputs)):
        data, problem = read_entry(cache, key, name, version, case)
        if problem:
            invalid.append(f"{entry_path(cache, key)} {problem}")
        if data is None or (retry_failed and data["status"] == CaseStatus.FAILED.value):
            continue
        records[i] = CaseRecord(i, case, data["outputs"], CaseStatus(data["status"]), data["reason"], cached=True)
    if invalid:
        more = f" (and {len(invalid) - 3} more)" if len(invalid) > 3 else ""
        warnings.warn(f"{len(invalid)} cache entr{'y' if len(invalid) == 1 else 'ies'} failed the checks and will "
                      f"be recomputed and rewritten: {'; '.join(invalid[:3])}{more}", CacheWarning, stacklevel=3)
    return records


# --------------------------------------------------------------------------
# The engine
# --------------------------------------------------------------------------
def run_sweep(
    cases: Sequence[Mapping[str, Any]],
    func: Callable[[Mapping[str, Any]], Mapping[str, Any]],
    *,
    executor: Any = None,
    workers: int | None = None,
    cache_dir: str | Path | None = None,
    progress: bool = True,
    chunksize: int | None = None,
    retry_failed: bool = False,
    interrupt_grace: float = 10.0,
    before_start: Callable[[int, int, int], None] | None = None,
    while_running: Callable[[], None] | None = None,
) -> SweepResult:
    """Run every case through a case kind, in parallel, with caching.

    Parameters
    ----------
    cases : sequence of mapping
        The cases, each a mapping of input name to a JSON scalar; all cases
        have the same input names. Their order is the sweep order.
    func : callable
        The case kind, ``func(inputs) -> outputs`` (a mapping of JSON-able
        values); picklable when run in parallel. Optional attributes ``kind``,
        ``params``, ``units``, ``setup()``, ``start_chunk()`` and ``observe()`` are used (see
        the module docstring).
    executor : concurrent.futures.Executor or dask.distributed.Client, optional
        Where to run the chunks. Default: a local process pool of
        ``workers`` processes (:func:`~mhrtrajopt.sweep.pools.worker_context`, single-threaded BLAS).
    workers : int, optional
        Size of the local pool [-]; default the number of CPUs available;
        ``1`` runs serially in this process. Not allowed with ``executor``.
    cache_dir : path, optional
        Folder of the per-case cache (created if needed). Workers write into
        it directly, so on a cluster it should be on a shared file system
        (otherwise this process writes each record when its chunk returns).
    progress : bool
        Show a tqdm progress bar (on stderr).
    chunksize : int, optional
        Cases per task, contiguous in sweep order; default
        :func:`default_chunksize`.
    retry_failed : bool
        Recompute cases whose cached record is ``failed`` (default: reuse it);
        ``infeasible`` records are results and are always reused.
    interrupt_grace : float
        After a Ctrl-C, how long the local pool's workers get to stop at
        their current case before they are killed [s].
    before_start : callable, optional
        ``before_start(n_cases, n_to_run, n_workers)``, called once the cache
        is read and before any case runs (e.g. to warn about a long sweep).
    while_running : callable, optional
        ``while_running()``, called once when the cases are handed to the
        pool or executor (not in a serial run): this process waits for them
        from then on, so work of the caller's own (e.g. importing what it
        needs afterwards) can run in a thread meanwhile.

    Returns
    -------
    SweepResult
        One record per case, in sweep order.

    Raises
    ------
    TypeError, ValueError
        On malformed cases or options (the message names the bad value).
    KeyboardInterrupt
        After a Ctrl-C (in this process or in a worker, also one a solver
        swallowed), once the workers are stopped: the cases finished before
        it stay in the cache, the interrupted ones are not recorded.

    Warns
    -----
    CacheWarning
        Cache entries that failed their checks (truncated, edited, another
        case's), named; they are recomputed and rewritten. Temporary files
        a killed run left in the cache are removed.
    """
    from mhrtrajopt import __version__

    t_start = time.perf_counter()
    if not callable(func):
        raise TypeError(f"func must be a callable case kind, got {func!r}")
    if executor is not None and workers is not None:
        raise ValueError("give either executor or workers, not both (workers sizes the local process pool)")
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, (int, np.integer))
                                or workers < 1):
        raise ValueError(f"workers = {workers!r} is not allowed: it must be an integer >= 1")
    if chunksize is not None and (isinstance(chunksize, bool) or not isinstance(chunksize, (int, np.integer))
                                  or chunksize < 1):
        raise ValueError(f"chunksize = {chunksize!r} is not allowed: it must be an integer >= 1")
    if not (isinstance(interrupt_grace, (int, float)) and math.isfinite(interrupt_grace) and interrupt_grace >= 0):
        raise ValueError(f"interrupt_grace = {interrupt_grace!r} s is not allowed: it must be a finite number >= 0")
    inputs = _check_inputs(cases)
    name, version = kind_name(func), __version__
    try:
        params = kind_params(func)
        canonical_json(params)
    except (TypeError, ValueError) as err:
        raise TypeError(f"params of case kind {name!r} must be JSON-able (numbers, strings, lists, dicts): "
                        f"{err}") from None
    units = dict(getattr(func, "units", None) or {})
    keys = case_keys(name, params, inputs, version)
    cache = Path(cache_dir) if cache_dir is not None else None
    if cache is not None:
        cache.mkdir(parents=True, exist_ok=True)
    records = _read_cached(cache, keys, inputs, name, version, retry_failed) if cache is not None else {}

    size = int(chunksize) if chunksize is not None else default_chunksize(len(inputs))
    chunks = []  # whole slices of the sweep order; cached cases ride along for observe()
    for lo in range(0, len(inputs), size):
        span = range(lo, min(lo + size, len(inputs)))
        if all(i in records for i in span):
            continue
        chunks.append([(i, keys[i], inputs[i], _prior(records.get(i))) for i in span])
    cache_arg = str(cache) if cache is not None else None

    started_at = time.time()

    def recover(item: tuple) -> _Row | None:
        """A case of a lost chunk (its worker died) that the worker finished and cached first, else None."""
        index, key, case, _prior_record = item
        if cache is None:
            return None
        path = entry_path(cache, key)
        try:
            fresh = path.stat().st_mtime >= started_at - 1.0  # written by this sweep, not an older run
        except OSError:
            return None
        data, _problem = read_entry(cache, key, name, version, case) if fresh else (None, None)
        if data is None:
            return None
        return (index, data["outputs"], data["status"], data["reason"], 0.0, True)

    def accept(rows: list[_Row], cacheable: bool = True) -> None:
        for index, outputs, status, reason, elapsed, written in rows:
            st = CaseStatus(status)
            if cache is not None and cacheable and not written:
                write_entry(cache, keys[index], name, version, inputs[index], outputs, st, reason)
            records[index] = CaseRecord(index, inputs[index], outputs, st, reason, cached=False, elapsed=elapsed)

    if executor is None:
        n_workers = int(workers) if workers is not None else _available_cpus()
        n_workers = max(1, min(n_workers, len(chunks)))
    else:
        pool = executor.get_executor() if hasattr(executor, "get_executor") else executor
        if not callable(getattr(pool, "submit", None)):
            raise TypeError(f"executor {executor!r} has no submit(); pass a concurrent.futures.Executor "
                            "or a dask.distributed.Client")
        n_workers = _executor_size(executor, pool)
    if before_start is not None:
        before_start(len(inputs), len(inputs) - len(records), n_workers)
    bar = _progress_bar(progress, len(inputs), len(records), name)
    try:
        with _watching() as watch:
            if not chunks:
                pass
            elif executor is None and n_workers == 1:  # serial, in this process, on the object given
                setup = getattr(func, "setup", None)
                if callable(setup):
                    with watch.arming():
                        setup()
                for chunk in chunks:
                    accept(_run_chunk(func, None, chunk, cache_arg, name, version))
                    bar.update(_n_to_run(chunk))
            elif executor is None:
                token = _token(func, name)
                pool = cf.ProcessPoolExecutor(max_workers=n_workers, mp_context=worker_context(),
                                              initializer=_worker_init, initargs=(os.getpid(),))
                try:
                    with _single_threaded_env(), watch.arming():  # workers start on submit and inherit the env
                        futures = _submit(pool, func, token, chunks, cache_arg, name, version)
                    if while_running is not None:
                        while_running()
                    _collect(futures, accept, bar, watch, recover)
                except BaseException:
                    _stop_pool(pool, float(interrupt_grace))
                    raise
                pool.shutdown(wait=True)
            else:
                token = _token(func, name)
                futures = {}
                try:
                    with watch.arming():
                        futures = _submit(pool, func, token, chunks, cache_arg, name, version)
                    if while_running is not None:
                        while_running()
                    _collect(futures, accept, bar, watch, recover)
                except BaseException:
                    for fut in futures:
                        fut.cancel()
                    raise
            watch.check()  # a Ctrl-C while the last files were written or the pool shut down
    finally:
        bar.close()
    ordered = tuple(records[i] for i in range(len(inputs)))
    return SweepResult(kind=name, params=params, records=ordered, version=version, units=units,
                       wall_time=time.perf_counter() - t_start, workers=n_workers, chunksize=size)


def _token(func: Callable, name: str) -> str:
    """Identifies one kind object across pickling (keys the per-worker set-up cache)."""
    try:
        return hashlib.sha256(pickle.dumps(func)).hexdigest()
    except Exception as err:  # noqa: BLE001
        raise TypeError(f"case kind {name!r} cannot be pickled for parallel workers ({err}); "
                        "use workers=1 or make it picklable (a module-level function or class)") from None


def _executor_size(executor: Any, pool: Any) -> int:
    """Worker count of an executor (0 when it cannot be told)."""
    size = getattr(pool, "_max_workers", None)
    if size:
        return int(size)
    nthreads = getattr(executor, "nthreads", None)  # dask.distributed.Client
    if callable(nthreads):
        try:
            return int(sum(nthreads().values()))
        except Exception:  # noqa: BLE001
            return 0
    return 0


def _submit(pool: Any, func: Callable, token: str, chunks: list, cache: str | None, name: str,
            version: str) -> dict[Any, list]:
    return {pool.submit(_run_chunk, func, token, chunk, cache, name, version): chunk for chunk in chunks}


def _collect(futures: dict[Any, list], accept: Callable, bar: Any, watch: _InterruptWatch,
             recover: Callable[[tuple], Any] = lambda item: None) -> None:
    """Take the chunks' rows as they finish; a Ctrl-C here or in a worker ends the wait with KeyboardInterrupt.

    A chunk lost outside the case kind (its worker died) fails its cases, except those the worker had
    finished and cached (``recover``): they are the kind's own results.
    """
    pending, done = set(futures), []
    while pending or done:
        if not done:
            # short waits, not one long one: a Ctrl-C the kernel hands to another thread of this process
            # only sets Python's flag, and the main thread acts on it when its wait returns
            watch.check()  # one counted while the watch was not armed
            with watch.arming():
                finished, pending = cf.wait(pending, timeout=WAIT_SLICE, return_when=cf.FIRST_COMPLETED)
            done = sorted(finished, key=lambda f: futures[f][0][0])  # in the sweep's order within one wait
            continue
        fut = done.pop(0)
        chunk = futures[fut]
        try:
            rows = fut.result()
        except (KeyboardInterrupt, SystemExit):
            raise
        except BaseException as err:  # noqa: BLE001 - a dead worker fails its chunk, not the sweep
            # not the kind's own failure (worker died, pickling failed): record it, do not cache it
            reason = f"task failed outside the case kind: {type(err).__name__}: {err}"
            rows = []
            for item in chunk:
                if item[3] is None:
                    rows.append(recover(item) or (item[0], {}, CaseStatus.FAILED.value, reason, 0.0, False))
            accept(rows, cacheable=False)
        else:
            accept(rows)
        bar.update(_n_to_run(chunk))
        watch.check()


def _n_to_run(chunk: list) -> int:
    return sum(1 for item in chunk if item[3] is None)


def _progress_bar(enabled: bool, total: int, done: int, name: str) -> Any:
    from tqdm.auto import tqdm

    return tqdm(total=total, initial=done, disable=not enabled, desc=name, unit="case", dynamic_ncols=True)
