"""Run any list of cases (simulations, steady-state finds, optimiser solves) as one sweep.

A *case* is a mapping of input values (JSON scalars: ``str``, ``int``,
``float``, ``bool`` or ``None``); a *case kind* is a picklable callable
``kind(inputs) -> outputs`` turning one case into a mapping of output values.
:func:`run_sweep` runs every case of a list through one kind and returns a
:class:`SweepResult`: one :class:`CaseRecord` per case, in the order of the
list, whatever order the cases finished in.

What the engine guarantees
--------------------------
* **Parallel by default.** Cases run on a local process pool (start method
  ``"spawn"``, with the BLAS/OpenMP thread counts of the workers set to 1
  through their environment), or on any :class:`concurrent.futures.Executor`
  passed as ``executor``; a ``dask.distributed.Client`` is accepted too (its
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
  dropped and never stops the sweep. ``KeyboardInterrupt`` still stops it.
* **Cache.** With ``cache_dir`` every finished case (ok or failed) is written
  as one small JSON file, atomically, keyed by a SHA-256 of the kind's name,
  its ``params``, the package version and the case inputs; a repeated or
  interrupted sweep recomputes only the cases without a file.
* **Tidy, reproducible CSV.** :meth:`SweepResult.to_csv`: one row per case,
  ``case`` (index), the inputs, the outputs, ``status`` and ``reason``; floats
  are written as their shortest round-trip representation (``repr``), so the
  same sweep gives byte-identical CSV files serially, in parallel or from the
  cache (as long as each case's result depends only on its inputs and on the
  chunking).

A kind is any picklable callable; these optional attributes are used when
present: ``kind`` (a stable name for the cache key and the files; default the
callable's qualified name), ``params`` (a JSON-able mapping of the settings
shared by all cases, e.g. the robot and solver options: part of the cache key
and of the metadata), ``units`` (column name -> unit, for the metadata),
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
each worker (spawn): a script calling :func:`run_sweep` needs the usual
``if __name__ == "__main__":`` guard, and its kind must be importable.
"""

from __future__ import annotations

import concurrent.futures as cf
import contextlib
import functools
import hashlib
import json
import math
import multiprocessing
import os
import pickle
import time
import traceback
from pathlib import Path
from typing import Any, Callable, Iterator, Mapping, Sequence

import numpy as np

from mhrtrajopt.analysis.sweep_result import CaseFailed, CaseRecord, CaseStatus, SweepResult
from mhrtrajopt.io import atomic_write_json, to_jsonable

__all__ = [
    "CaseStatus",
    "CaseFailed",
    "CaseRecord",
    "SweepResult",
    "run_sweep",
    "case_key",
    "kind_name",
    "kind_params",
    "default_chunksize",
    "WORKER_THREAD_ENV",
]

#: Environment variables set to ``"1"`` in the workers of the local pool, so
#: that numerical libraries do not start threads of their own.
WORKER_THREAD_ENV = (
    "OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "VECLIB_MAXIMUM_THREADS",
    "NUMEXPR_NUM_THREADS", "BLIS_NUM_THREADS",
)

_SCALARS = (str, int, float, bool, type(None))


# --------------------------------------------------------------------------
# Hashing and checks
# --------------------------------------------------------------------------
def _canonical(obj: Any) -> str:
    return json.dumps(to_jsonable(obj), sort_keys=True, separators=(",", ":"), allow_nan=False)


def kind_name(kind: Callable) -> str:
    """The kind's ``kind`` attribute, or its qualified name."""
    name = getattr(kind, "kind", None)
    if isinstance(name, str) and name:
        return name
    target = kind if isinstance(kind, (type, functools.partial)) or hasattr(kind, "__qualname__") else type(kind)
    if isinstance(target, functools.partial):
        target = target.func
    return f"{getattr(target, '__module__', '?')}.{getattr(target, '__qualname__', type(target).__name__)}"


def kind_params(kind: Callable) -> dict[str, Any]:
    """The kind's ``params`` mapping (empty when it has none), as JSON types."""
    params = getattr(kind, "params", None)
    if callable(params):
        params = params()
    return to_jsonable(dict(params or {}))


def case_key(kind: str, params: Mapping[str, Any], inputs: Mapping[str, Any], version: str) -> str:
    """Stable SHA-256 hex key of one case (kind name, params, package version, inputs)."""
    text = _canonical({"kind": kind, "params": params, "version": version, "inputs": inputs})
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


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


def _run_one(kind: Callable, inputs: Mapping[str, Any]) -> tuple[dict[str, Any], CaseStatus, str, float]:
    t0 = time.perf_counter()
    try:
        outputs = kind(dict(inputs))
        if not isinstance(outputs, Mapping):
            raise TypeError(f"case kind returned {type(outputs).__name__}, expected a mapping of outputs")
        status, reason = CaseStatus.OK, ""
    except CaseFailed as err:
        outputs, status, reason = err.outputs, CaseStatus.FAILED, err.reason
    except Exception as err:  # noqa: BLE001 - a failing case is a result, not a crash
        tb = traceback.extract_tb(err.__traceback__)
        where = f" (at {Path(tb[-1].filename).name}:{tb[-1].lineno})" if tb else ""
        outputs, status, reason = {}, CaseStatus.FAILED, f"{type(err).__name__}: {err}{where}"
    clean = {str(k): to_jsonable(v) for k, v in dict(outputs).items()}
    clash = sorted(set(clean) & set(inputs))
    if clash:
        clean, status = {}, CaseStatus.FAILED
        reason = f"the case kind returned output(s) {clash} with the name of an input; rename them"
    return clean, status, reason, time.perf_counter() - t0


def _cache_path(cache_dir: Path, key: str) -> Path:
    return cache_dir / key[:2] / f"{key}.json"


def _write_cache(cache_dir: Path, key: str, kind: str, version: str, inputs: Mapping[str, Any],
                 outputs: Mapping[str, Any], status: CaseStatus, reason: str) -> None:
    path = _cache_path(cache_dir, key)
    if path.exists():
        return
    atomic_write_json(path, {"key": key, "kind": kind, "version": version, "inputs": dict(inputs),
                             "outputs": dict(outputs), "status": status.value, "reason": reason})


def _read_cache(cache_dir: Path, key: str) -> dict[str, Any] | None:
    path = _cache_path(cache_dir, key)
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (FileNotFoundError, json.JSONDecodeError, UnicodeDecodeError):
        return None
    if data.get("key") != key or data.get("status") not in ("ok", "failed"):
        return None
    return data


def _prior(record: CaseRecord | None) -> tuple[dict[str, Any], bool] | None:
    return None if record is None else (dict(record.outputs), record.ok)


def _run_chunk(kind: Callable, token: str | None, chunk: list[tuple[int, str, dict[str, Any], Any]],
               cache: str | None, name: str, version: str) -> list[tuple[int, dict[str, Any], str, str, float]]:
    """Run a contiguous slice of cases in one process; write each to the cache as it finishes.

    ``token`` keys the per-process set-up cache (None: ``kind`` is already set
    up). Cases with a cached record are not run: the kind's optional
    ``observe(inputs, outputs, ok)`` sees them instead, so a warm start along
    the slice is the same as in an uninterrupted sweep.
    """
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
                observe(dict(inputs), prior[0], prior[1])
            continue
        outputs, status, reason, elapsed = _run_one(kind, inputs)
        if cache is not None:
            try:
                _write_cache(Path(cache), key, name, version, inputs, outputs, status, reason)
            except OSError:  # e.g. a remote worker without the folder: the parent writes it
                pass
        out.append((index, outputs, status.value, reason, elapsed))
    return out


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
        ``workers`` processes (spawn start method, single-threaded BLAS).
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
        Recompute cases whose cached record is a failure (default: reuse it).

    Returns
    -------
    SweepResult
        One record per case, in sweep order.

    Raises
    ------
    TypeError, ValueError
        On malformed cases or options (the message names the bad value).
    KeyboardInterrupt
        Passed on; the cases finished before it stay in the cache.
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
    inputs = _check_inputs(cases)
    name, version = kind_name(func), __version__
    try:
        params = kind_params(func)
        _canonical(params)
    except (TypeError, ValueError) as err:
        raise TypeError(f"params of case kind {name!r} must be JSON-able (numbers, strings, lists, dicts): "
                        f"{err}") from None
    units = dict(getattr(func, "units", None) or {})
    keys = [case_key(name, params, case, version) for case in inputs]
    cache = Path(cache_dir) if cache_dir is not None else None
    if cache is not None:
        cache.mkdir(parents=True, exist_ok=True)

    records: dict[int, CaseRecord] = {}
    if cache is not None:
        for i, (key, case) in enumerate(zip(keys, inputs)):
            data = _read_cache(cache, key)
            if data is None or (retry_failed and data["status"] == "failed"):
                continue
            records[i] = CaseRecord(i, case, data["outputs"], CaseStatus(data["status"]), data["reason"], cached=True)

    size = int(chunksize) if chunksize is not None else default_chunksize(len(inputs))
    chunks = []  # whole slices of the sweep order; cached cases ride along for observe()
    for lo in range(0, len(inputs), size):
        span = range(lo, min(lo + size, len(inputs)))
        if all(i in records for i in span):
            continue
        chunks.append([(i, keys[i], inputs[i], _prior(records.get(i))) for i in span])
    cache_arg = str(cache) if cache is not None else None

    def accept(rows: list[tuple[int, dict[str, Any], str, str, float]], cacheable: bool = True) -> None:
        for index, outputs, status, reason, elapsed in rows:
            st = CaseStatus(status)
            if cache is not None and cacheable:
                _write_cache(cache, keys[index], name, version, inputs[index], outputs, st, reason)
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
    bar = _progress_bar(progress, len(inputs), len(records), name)
    try:
        if not chunks:
            pass
        elif executor is None and n_workers == 1:  # serial, in this process, on the object given
            setup = getattr(func, "setup", None)
            if callable(setup):
                setup()
            for chunk in chunks:
                accept(_run_chunk(func, None, chunk, cache_arg, name, version))
                bar.update(_n_to_run(chunk))
        else:
            token = _token(func, name)
            if executor is None:
                with _single_threaded_env():  # the spawned workers inherit this environment
                    pool = cf.ProcessPoolExecutor(max_workers=n_workers, mp_context=multiprocessing.get_context("spawn"))
                    futures = _submit(pool, func, token, chunks, cache_arg, name, version)
                try:
                    _collect(futures, accept, bar)
                except BaseException:
                    pool.shutdown(wait=False, cancel_futures=True)
                    raise
                pool.shutdown(wait=True)
            else:
                futures = _submit(pool, func, token, chunks, cache_arg, name, version)
                try:
                    _collect(futures, accept, bar)
                except BaseException:
                    for fut in futures:
                        fut.cancel()
                    raise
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


def _collect(futures: dict[Any, list], accept: Callable, bar: Any) -> None:
    for fut in cf.as_completed(futures):
        chunk = futures[fut]
        try:
            rows = fut.result()
        except (KeyboardInterrupt, SystemExit):
            raise
        except BaseException as err:  # noqa: BLE001 - a dead worker fails its chunk, not the sweep
            # not the kind's own failure (worker died, pickling failed): record it, do not cache it
            reason = f"task failed outside the case kind: {type(err).__name__}: {err}"
            accept([(index, {}, CaseStatus.FAILED.value, reason, 0.0)
                    for index, _key, _case, prior in chunk if prior is None], cacheable=False)
        else:
            accept(rows)
        bar.update(_n_to_run(chunk))


def _n_to_run(chunk: list) -> int:
    return sum(1 for item in chunk if item[3] is None)


def _progress_bar(enabled: bool, total: int, done: int, name: str) -> Any:
    from tqdm.auto import tqdm

    return tqdm(total=total, initial=done, disable=not enabled, desc=name, unit="case", dynamic_ncols=True)
