"""The sweep engine: determinism, cache and resume, failures, per-worker set-up, executors, dask."""

from __future__ import annotations

import concurrent.futures as cf
import contextlib
import json
import math
import os
import signal
import subprocess
import sys
import textwrap
import threading
import time
import uuid
import warnings
from pathlib import Path

import pytest

from mhrtrajopt import __version__
from mhrtrajopt.sweep.engine import (
    CacheWarning, CaseFailed, CaseInfeasible, CaseStatus, SweepResult, WORKER_THREAD_ENV, case_key,
    default_chunksize, run_sweep,
)
from mhrtrajopt.model import R1
from mhrtrajopt.sim import SimulationOptions, initial_apex, simulate_hop
from mhrtrajopt.sim.strategies import make_strategy

REPO = Path(__file__).resolve().parents[2]


# --------------------------------------------------------------------------
# case kinds (module level: picklable and importable by spawned workers)
# --------------------------------------------------------------------------
class HopKind:
    """A real case: one C1 hop of R1 from apex ``h`` at ``alpha_p``."""

    kind = "test_hop"
    params = {"robot": "R1", "rtol": 1e-8}
    units = {"h": "m", "alpha_p": "-", "h_r": "m", "twr_cyc": "-"}

    def __call__(self, inputs):
        policy = make_strategy("C1", R1, alpha_p=inputs["alpha_p"])
        opts = SimulationOptions(rtol=1e-8, atol=1e-8, store_time_series=False)
        hop, _ = simulate_hop(R1, policy, initial_apex(R1, inputs["h"], policy=policy), options=opts)
        if not hop.completed:
            raise CaseFailed(f"hop failed: {hop.failure}")
        return {"h_r": hop.h_r, "twr_cyc": hop.twr_cyc, "stable_text": "a, \"quoted\" text", "flag": True}


class MarkedKind:
    """Leaves one file per call in ``marks`` (counts calls across processes); optional delay."""

    kind = "test_marked"
    params = {"version": 1}

    def __init__(self, marks, delay=0.0, interrupt_at=None):
        self.marks, self.delay, self.interrupt_at = str(marks), delay, interrupt_at
        self.calls = 0

    def __call__(self, inputs):
        self.calls += 1
        if self.interrupt_at is not None and self.calls == self.interrupt_at:
            raise KeyboardInterrupt
        Path(self.marks).mkdir(parents=True, exist_ok=True)
        (Path(self.marks) / f"{inputs['i']}-{uuid.uuid4().hex}").touch()
        if self.delay:
            time.sleep(self.delay)
        x = inputs["i"]
        if x % 7 == 3:
            raise ValueError(f"case {x} is bad by construction")
        if x % 7 == 5:
            raise CaseFailed("no fixed point (by construction)", {"partial": x / 3})
        return {"y": math.sqrt(x) / 3.0, "nothing": None}


class RunningSum:
    """Warm-started kind: output depends on the previous case of the chunk (start_chunk/observe)."""

    kind = "test_running_sum"

    def __init__(self, marks=None, interrupt_at=None):
        self.prev = 0.0
        self.marks, self.interrupt_at, self.calls = marks, interrupt_at, 0

    def start_chunk(self):
        self.prev = 0.0

    def observe(self, inputs, outputs, ok):
        self.prev = outputs["s"]

    def __call__(self, inputs):
        self.calls += 1
        if self.interrupt_at is not None and self.calls == self.interrupt_at:
            raise KeyboardInterrupt
        self.prev = self.prev + inputs["x"] / 7.0
        return {"s": self.prev}


class SetupKind:
    """Records the processes where ``setup()`` ran and where each case ran."""

    kind = "test_setup"

    def __init__(self, marks):
        self.marks = str(marks)
        self.built = None

    def setup(self):
        Path(self.marks).mkdir(parents=True, exist_ok=True)
        (Path(self.marks) / f"setup-{os.getpid()}-{uuid.uuid4().hex}").touch()
        self.built = os.getpid()

    def __call__(self, inputs):
        return {"pid": os.getpid(), "built": self.built,
                "omp": os.environ.get("OMP_NUM_THREADS"), "blas": os.environ.get("OPENBLAS_NUM_THREADS")}


class ExitKind:
    """Kills its worker process at case 2 (a segfault or the OOM killer, as far as the pool can tell)."""

    kind = "test_exit"
    params = {"v": 1}

    def __call__(self, inputs):
        if inputs["i"] == 2:
            time.sleep(0.2)
            os._exit(3)
        return {"y": float(inputs["i"])}


class IpoptKind:
    """Case ``interrupt_case`` runs an IPOPT solve that a Ctrl-C (from a timer) stops, as in a real solve.

    CasADi swallows the KeyboardInterrupt and returns a status (NonIpopt_Exception_Thrown); the kind then
    reports a failed solve, as any optimiser kind would. Other cases return at once.
    """

    kind = "test_ipopt"
    params = {"v": 1}

    def __init__(self, interrupt_case=None, marks=None):
        self.interrupt_case, self.marks = interrupt_case, marks
        self.solver = None
        self.calls = 0

    def _solver(self):
        import casadi as ca

        if self.solver is None:  # never converges (tol 1e-30): it runs until interrupted (or 20 s of CPU)
            x = ca.MX.sym("x", 200)
            f = 100 * ca.sumsqr(x[1:] - x[:-1] ** 2) + ca.sumsqr(1 - x)
            self.solver = ca.nlpsol("s", "ipopt", {"x": x, "f": f}, {
                "print_time": False, "ipopt.print_level": 0, "ipopt.sb": "yes", "ipopt.tol": 1e-30,
                "ipopt.acceptable_iter": 0, "ipopt.max_iter": 10**7, "ipopt.max_cpu_time": 20.0,
                "ipopt.hessian_approximation": "limited-memory"})
        return self.solver

    def __call__(self, inputs):
        self.calls += 1
        if self.marks is not None:
            Path(self.marks).mkdir(parents=True, exist_ok=True)
            (Path(self.marks) / f"{inputs['i']}-{uuid.uuid4().hex}").touch()
        if inputs["i"] != self.interrupt_case:
            return {"y": inputs["i"] / 3}
        solver = self._solver()
        timer = threading.Timer(0.3, os.kill, (os.getpid(), signal.SIGINT))
        timer.start()
        try:
            solver(x0=0.5)
        finally:
            timer.cancel()
        raise CaseFailed(f"solver: {solver.stats()['return_status']}")


class FlakyKind:
    """Fails (CaseFailed) the cases in ``fail``, infeasible for ``none``; the outcome is not part of the key."""

    kind = "test_flaky"
    params = {"v": 1}

    def __init__(self, fail=(), none=()):
        self.fail, self.none, self.calls = set(fail), set(none), 0

    def __call__(self, inputs):
        self.calls += 1
        if inputs["i"] in self.none:
            raise CaseInfeasible(f"no fixed point exists at i = {inputs['i']}", {"bracket": [0.0, 1.0]})
        if inputs["i"] in self.fail:
            raise CaseFailed("solver did not converge")
        return {"y": inputs["i"] / 7.0}


class PidKind:
    """Each case records its worker's pid in ``marks``; cases from ``long_from`` on take ``delay`` seconds."""

    kind = "test_pid"
    params = {"v": 1}

    def __init__(self, marks, delay, long_from=0):
        self.marks, self.delay, self.long_from = str(marks), delay, long_from

    def __call__(self, inputs):
        Path(self.marks).mkdir(parents=True, exist_ok=True)
        (Path(self.marks) / f"{os.getpid()}-{inputs['i']}").touch()
        end = time.monotonic() + (self.delay if inputs["i"] >= self.long_from else 0.01)
        while time.monotonic() < end:
            time.sleep(0.02)
        return {"y": float(inputs["i"])}


def _marks(folder: Path) -> list[str]:
    return [p.name for p in folder.iterdir()] if folder.exists() else []


# --------------------------------------------------------------------------
# determinism and CSV
# --------------------------------------------------------------------------
HOP_CASES = [{"h": h, "alpha_p": a} for h in (0.5, 1.0, 2.0) for a in (0.5, 0.7)]


def test_serial_parallel_and_cached_csv_are_byte_identical(tmp_path):
    serial = run_sweep(HOP_CASES, HopKind(), workers=1, progress=False)
    parallel = run_sweep(HOP_CASES, HopKind(), workers=2, chunksize=2, progress=False, cache_dir=tmp_path / "c")
    cached = run_sweep(HOP_CASES, HopKind(), workers=2, chunksize=2, progress=False, cache_dir=tmp_path / "c")
    assert serial.to_csv() == parallel.to_csv() == cached.to_csv()
    assert parallel.workers == 2 and parallel.n_cached == 0 and cached.n_cached == len(HOP_CASES)
    # the records are the physics: a direct simulation of case 3 gives the same numbers bit for bit
    direct = HopKind()(HOP_CASES[3])
    assert serial.records[3].outputs["h_r"] == direct["h_r"]
    # C1 at 70 % from 1 m gains height, at 50 % it loses (paper Fig. 2a: sustained hopping needs > ~50 %)
    assert serial.records[3].outputs["h_r"] > 1.0 > serial.records[2].outputs["h_r"]


def test_csv_layout_and_reproducible_floats(tmp_path):
    result = run_sweep(HOP_CASES[:2], HopKind(), workers=1, progress=False)
    text = result.to_csv()
    lines = text.splitlines()
    assert lines[0] == "case,h [m],alpha_p [-],h_r [m],twr_cyc [-],stable_text,flag,status,reason"
    assert result.header() == tuple(lines[0].split(",")) and result.columns()[1:5] == ("h", "alpha_p", "h_r", "twr_cyc")
    first = lines[1]
    assert first.startswith("0,0.5,0.5,")
    assert '"a, ""quoted"" text"' in first and first.endswith(",true,ok,")
    h_r = result.records[0].outputs["h_r"]
    assert repr(h_r) in first and float(repr(h_r)) == h_r  # shortest round-trip text
    paths = result.save(tmp_path, "hops")
    meta = json.loads(paths["json"].read_text())
    assert meta["kind"] == "test_hop" and meta["version"] == __version__ and meta["n_cases"] == 2
    assert meta["params"] == HopKind.params
    assert paths["csv"].read_text() == text
    assert result.column("h_r").shape == (2,) and result.column("status").tolist() == ["ok", "ok"]
    assert meta["units"] == HopKind.units and meta["columns"] == list(result.columns())  # bare names in the metadata
    with pytest.raises(KeyError, match="no column 'nope'"):
        result.column("nope")


# --------------------------------------------------------------------------
# failures
# --------------------------------------------------------------------------
def test_failed_cases_are_recorded_not_dropped_and_cached(tmp_path):
    cases = [{"i": i} for i in range(12)]
    kind = MarkedKind(tmp_path / "m1")
    result = run_sweep(cases, kind, workers=1, cache_dir=tmp_path / "c", progress=False)
    assert len(result) == 12 and [r.index for r in result] == list(range(12))
    by_i = {r.inputs["i"]: r for r in result}
    assert by_i[3].status is CaseStatus.FAILED and "ValueError: case 3 is bad by construction" in by_i[3].reason
    assert by_i[5].status is CaseStatus.FAILED and by_i[5].reason == "no fixed point (by construction)"
    assert by_i[5].outputs == {"partial": 5 / 3}  # partial outputs kept
    assert by_i[4].ok and by_i[4].outputs["y"] == math.sqrt(4) / 3.0
    assert result.n_failed == 3 and result.n_ok == 9  # cases 3, 5, 10
    csv_lines = result.to_csv().splitlines()
    assert csv_lines[4].endswith(",failed,ValueError: case 3 is bad by construction (at test_engine.py:"
                                 f"{MarkedKind.__call__.__code__.co_firstlineno + 10})")
    # failures are finished cases: a repeat recomputes nothing, retry_failed recomputes exactly them
    again = MarkedKind(tmp_path / "m2")
    run_sweep(cases, again, workers=1, cache_dir=tmp_path / "c", progress=False)
    assert again.calls == 0
    retry = MarkedKind(tmp_path / "m3")
    run_sweep(cases, retry, workers=1, cache_dir=tmp_path / "c", progress=False, retry_failed=True)
    assert retry.calls == 3
    # the outputs of successful cases set the column order even when a failure comes first
    first_fails = run_sweep([{"i": 5}, {"i": 4}], MarkedKind(tmp_path / "m4"), workers=1, progress=False)
    assert first_fails.output_names == ("y", "nothing", "partial")


def test_a_dead_worker_fails_its_cases_without_caching_them(tmp_path):
    cases = [{"i": i} for i in range(6)]
    result = run_sweep(cases, ExitKind(), workers=2, chunksize=1, cache_dir=tmp_path / "c", progress=False)
    assert len(result) == 6
    dead = result.records[2]
    assert dead.status is CaseStatus.FAILED and "task failed outside the case kind" in dead.reason
    assert "BrokenProcessPool" in dead.reason
    # only the kind's own results are cached: a re-run recomputes the lost cases
    assert len(list((tmp_path / "c").rglob("*.json"))) == result.n_ok
    kind = MarkedKind(tmp_path / "m")
    kind.kind, kind.params = ExitKind.kind, ExitKind.params
    rerun = run_sweep(cases, kind, workers=1, cache_dir=tmp_path / "c", progress=False)
    assert kind.calls == 6 - result.n_ok and rerun.n_cached == result.n_ok


class ExitAfterFirstKind:
    """Case 1 kills its worker after case 0 of the same chunk has finished (and been cached)."""

    kind = "test_exit_after_first"
    params = {"v": 1}

    def __call__(self, inputs):
        if inputs["i"] == 1:
            time.sleep(0.3)
            os._exit(3)
        return {"y": float(inputs["i"])}


def test_cases_a_dead_worker_finished_and_cached_are_its_results(tmp_path):
    """The dead worker's chunk is lost, but the case it finished and cached first is the kind's result."""
    cases = [{"i": i} for i in range(4)]
    result = run_sweep(cases, ExitAfterFirstKind(), workers=2, chunksize=2, cache_dir=tmp_path / "c",
                       progress=False)
    first, dead = result.records[0], result.records[1]
    assert first.ok and first.outputs == {"y": 0.0}
    assert dead.status is CaseStatus.FAILED and "task failed outside the case kind" in dead.reason
    assert len(list((tmp_path / "c").rglob("*.json"))) == result.n_ok


def test_unpicklable_kind_runs_serially_only():
    class Local:  # a local class cannot be sent to a worker process
        kind = "local"

        def __call__(self, inputs):
            return {"y": 1}

    with pytest.raises(TypeError, match="cannot be pickled"):
        run_sweep([{"i": 1}, {"i": 2}], Local(), workers=2, chunksize=1, progress=False)
    assert run_sweep([{"i": 1}], Local(), workers=1, progress=False).n_ok == 1


# --------------------------------------------------------------------------
# interruption and resume
# --------------------------------------------------------------------------
def test_interrupted_serial_sweep_resumes_with_only_the_missing_cases(tmp_path):
    cases = [{"i": i} for i in range(20)]
    with pytest.raises(KeyboardInterrupt):
        run_sweep(cases, MarkedKind(tmp_path / "m1", interrupt_at=9), workers=1, cache_dir=tmp_path / "c",
                  progress=False)
    assert len(list((tmp_path / "c").rglob("*.json"))) == 8  # the 8 finished before the interrupt
    resumed_kind = MarkedKind(tmp_path / "m2")
    resumed = run_sweep(cases, resumed_kind, workers=1, cache_dir=tmp_path / "c", progress=False)
    assert resumed_kind.calls == 12 and resumed.n_cached == 8
    assert sorted(int(m.split("-")[0]) for m in _marks(tmp_path / "m2")) == list(range(8, 20))
    fresh = run_sweep(cases, MarkedKind(tmp_path / "m3"), workers=1, progress=False)
    assert resumed.to_csv() == fresh.to_csv()


def test_warm_start_replays_cached_cases_so_a_resume_matches_a_fresh_run(tmp_path):
    cases = [{"x": float(i)} for i in range(10)]
    fresh = run_sweep(cases, RunningSum(), workers=1, chunksize=4, progress=False)
    # running sums restart at each chunk (0-3, 4-7, 8-9)
    assert [r.outputs["s"] for r in fresh][3:6] == [pytest.approx(6 / 7), pytest.approx(4 / 7), pytest.approx(9 / 7)]
    parallel = run_sweep(cases, RunningSum(), workers=2, chunksize=4, progress=False)
    assert parallel.to_csv() == fresh.to_csv()
    with pytest.raises(KeyboardInterrupt):
        run_sweep(cases, RunningSum(interrupt_at=7), workers=1, chunksize=4, cache_dir=tmp_path / "c",
                  progress=False)
    kind = RunningSum()
    resumed = run_sweep(cases, kind, workers=1, chunksize=4, cache_dir=tmp_path / "c", progress=False)
    assert kind.calls == 4 and resumed.to_csv() == fresh.to_csv()


KILL_SCRIPT = textwrap.dedent("""
    import sys
    sys.path.insert(0, {repo!r})
    from tests.sweep.test_engine import MarkedKind
    from mhrtrajopt.sweep.engine import run_sweep

    if __name__ == "__main__":
        cases = [{{"i": i}} for i in range(80)]
        run_sweep(cases, MarkedKind({marks!r}, delay=0.05), workers=2, chunksize=2, cache_dir={cache!r},
                  progress=False)
""")


@pytest.mark.slow
def test_killed_parallel_sweep_resumes_with_only_the_missing_cases(tmp_path):
    cache, marks = tmp_path / "cache", tmp_path / "marks1"
    script = tmp_path / "run.py"
    script.write_text(KILL_SCRIPT.format(repo=str(REPO), marks=str(marks), cache=str(cache)))
    proc = subprocess.Popen([sys.executable, str(script)], start_new_session=True)
    try:
        deadline = time.monotonic() + 60
        while len(list(cache.rglob("*.json"))) < 10:
            assert proc.poll() is None, "the sweep ended before it could be killed"
            assert time.monotonic() < deadline, "the sweep made no progress"
            time.sleep(0.05)
    finally:
        os.killpg(proc.pid, signal.SIGKILL)  # the whole group: parent and pool workers
        proc.wait()
    done = len(list(cache.rglob("*.json")))
    assert 10 <= done < 80
    kind = MarkedKind(tmp_path / "marks2")
    result = run_sweep([{"i": i} for i in range(80)], kind, workers=2, chunksize=2, cache_dir=cache, progress=False)
    assert len(_marks(tmp_path / "marks2")) == 80 - done  # only the missing cases ran
    assert result.n_cached == done and len(result) == 80
    assert not [p for p in cache.rglob("*") if p.is_file() and not p.name.endswith(".json")
                and not p.name.endswith(".tmp")]


# --------------------------------------------------------------------------
# an interrupt is an interrupt: also inside IPOPT, also in a worker
# --------------------------------------------------------------------------
@pytest.mark.parametrize("workers", [1, 2])
def test_a_ctrl_c_inside_ipopt_stops_the_sweep_and_the_case_is_not_cached(tmp_path, workers):
    """CasADi turns the Ctrl-C into a solver status; the case must not become a cached failure."""
    cases = [{"i": i} for i in range(8)]
    cache = tmp_path / "c"
    with pytest.raises(KeyboardInterrupt):
        run_sweep(cases, IpoptKind(interrupt_case=3), workers=workers, chunksize=2, cache_dir=cache,
                  progress=False)
    entries = [json.loads(p.read_text()) for p in cache.rglob("*.json")]
    assert {e["status"] for e in entries} <= {"ok"}  # nothing failed was recorded
    assert 3 not in {e["inputs"]["i"] for e in entries}
    if workers == 1:  # serial: the cases before the interrupted one, nothing after it
        assert sorted(e["inputs"]["i"] for e in entries) == [0, 1, 2]
    # the resume computes the interrupted case and whatever else is missing, and matches a fresh run
    resumed_kind = IpoptKind(marks=tmp_path / "m")
    resumed = run_sweep(cases, resumed_kind, workers=1, chunksize=2, cache_dir=cache, progress=False)
    assert resumed_kind.calls == 8 - len(entries) and resumed.n_ok == 8
    assert resumed.to_csv() == run_sweep(cases, IpoptKind(), workers=1, chunksize=2, progress=False).to_csv()


def test_the_sigint_handler_is_restored_after_a_sweep():
    before = signal.getsignal(signal.SIGINT)
    run_sweep([{"i": 1}], FlakyKind(), workers=1, progress=False)
    with pytest.raises(KeyboardInterrupt):
        run_sweep([{"i": 3}], IpoptKind(interrupt_case=3), workers=1, progress=False)
    assert signal.getsignal(signal.SIGINT) is before


PID_SCRIPT = textwrap.dedent("""
    import sys
    sys.path.insert(0, {repo!r})
    from tests.sweep.test_engine import PidKind
    from mhrtrajopt.sweep.engine import run_sweep

    if __name__ == "__main__":
        try:
            run_sweep([{{"i": i}} for i in range(40)], PidKind({marks!r}, {delay!r}, {long_from!r}), workers=2,
                      chunksize=1, cache_dir={cache!r}, progress=False)
        except KeyboardInterrupt:
            sys.exit(130)
""")


def _alive(pid: int) -> bool:
    """True while ``pid`` runs (a zombie waiting for its new parent to reap it counts as gone)."""
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
        return state not in ("Z", "X")
    except FileNotFoundError:
        return False
    except OSError:  # no /proc
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            return False
        return True


def _poll(condition, timeout: float, what: str) -> None:
    deadline = time.monotonic() + timeout
    while not condition():
        assert time.monotonic() < deadline, what
        time.sleep(0.05)


def _start_pid_sweep(tmp_path, delay, long_from):
    marks, cache = tmp_path / "marks", tmp_path / "cache"
    script = tmp_path / "run.py"
    script.write_text(PID_SCRIPT.format(repo=str(REPO), marks=str(marks), cache=str(cache), delay=delay,
                                        long_from=long_from))
    proc = subprocess.Popen([sys.executable, str(script)], start_new_session=True, stderr=subprocess.PIPE,
                            text=True)
    return proc, marks, cache


def _worker_pids(marks: Path) -> set[int]:
    return {int(name.split("-")[0]) for name in _marks(marks)}


def test_workers_exit_when_their_parent_is_killed(tmp_path):
    proc, marks, _cache = _start_pid_sweep(tmp_path, delay=0.3, long_from=0)
    try:
        _poll(lambda: len(_worker_pids(marks)) == 2 or proc.poll() is not None, 60, "the workers did not start")
        assert proc.poll() is None, "the sweep ended before it could be killed"
        pids = _worker_pids(marks)
        os.kill(proc.pid, signal.SIGKILL)  # the parent only
        proc.wait()
        _poll(lambda: not any(_alive(pid) for pid in pids), 10, f"orphaned workers still run: {pids}")
    finally:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(proc.pid, signal.SIGKILL)
        proc.stderr.close()


_TGKILL = {"x86_64": 234, "aarch64": 131}  # the tgkill system call's number


@pytest.mark.skipif(not sys.platform.startswith("linux") or os.uname().machine not in _TGKILL,
                    reason="needs Linux's tgkill to send a signal to one thread of another process")
def test_a_ctrl_c_that_lands_on_another_thread_still_stops_the_sweep(tmp_path):
    """The kernel may hand a process's SIGINT to any of its threads (here: the pool's manager thread); the
    main thread, waiting for chunks that take minutes, must still act on it at once."""
    import ctypes

    proc, marks, _cache = _start_pid_sweep(tmp_path, delay=120.0, long_from=4)
    try:
        started = lambda: {int(n.split("-")[1]) for n in _marks(marks)}  # noqa: E731
        _poll(lambda: {4, 5} <= started() or proc.poll() is not None, 60, "the long cases did not start")
        assert proc.poll() is None
        others = sorted(int(t) for t in os.listdir(f"/proc/{proc.pid}/task") if int(t) != proc.pid)
        assert others, "the sweep process has no thread besides the main one"
        libc = ctypes.CDLL(None, use_errno=True)
        assert libc.syscall(_TGKILL[os.uname().machine], proc.pid, others[-1], int(signal.SIGINT)) == 0
        try:
            proc.wait(timeout=30)
        except subprocess.TimeoutExpired:
            pytest.fail("a SIGINT on another thread did not stop the sweep within 30 s")
        assert proc.returncode == 130, proc.stderr.read()
    finally:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(proc.pid, signal.SIGKILL)
        proc.stderr.close()


@pytest.mark.parametrize("target", ["group", "parent"])
def test_ctrl_c_stops_a_parallel_sweep_keeps_finished_cases_and_prints_no_traceback(tmp_path, target):
    """Ctrl-C in a terminal signals the whole group; ``kill -INT`` only the parent: both stop at once."""
    proc, marks, cache = _start_pid_sweep(tmp_path, delay=120.0, long_from=4)  # cases 4.. would take 2 min
    try:
        started = lambda: {int(n.split("-")[1]) for n in _marks(marks)}  # noqa: E731
        _poll(lambda: {4, 5} <= started() or proc.poll() is not None, 60, "the long cases did not start")
        assert proc.poll() is None
        pids = _worker_pids(marks)
        if target == "group":
            os.killpg(proc.pid, signal.SIGINT)
        else:
            os.kill(proc.pid, signal.SIGINT)
        try:
            proc.wait(timeout=30)
        except subprocess.TimeoutExpired:
            pytest.fail("the sweep did not stop within 30 s of the interrupt")
        err = proc.stderr.read()
        assert proc.returncode == 130, err
        assert "Traceback" not in err, err
        _poll(lambda: not any(_alive(pid) for pid in pids), 10, f"workers still run: {pids}")
        entries = [json.loads(p.read_text()) for p in cache.rglob("*.json")]
        assert sorted(e["inputs"]["i"] for e in entries) == [0, 1, 2, 3]  # finished, kept; interrupted: not
        assert {e["status"] for e in entries} == {"ok"}
    finally:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(proc.pid, signal.SIGKILL)
        proc.stderr.close()


# --------------------------------------------------------------------------
# statuses: infeasible is a result, retry_failed recomputes and rewrites failures
# --------------------------------------------------------------------------
def test_infeasible_cases_are_results_and_retried_failures_are_rewritten(tmp_path):
    cases = [{"i": i} for i in range(6)]
    cache = tmp_path / "c"
    first = run_sweep(cases, FlakyKind(fail={2}, none={4}), workers=1, cache_dir=cache, progress=False)
    assert [r.status.value for r in first] == ["ok", "ok", "failed", "ok", "infeasible", "ok"]
    assert (first.n_ok, first.n_infeasible, first.n_failed) == (4, 1, 1)
    assert first.records[4].outputs == {"bracket": [0.0, 1.0]} and not first.records[4].failed
    assert first.metadata()["n_infeasible"] == 1 and first.metadata()["n_failed"] == 1
    assert first.to_csv().splitlines()[5].endswith(",infeasible,no fixed point exists at i = 4")
    # retry_failed recomputes the failure only (an infeasible case is a result) ...
    retry = FlakyKind(none={4})
    retried = run_sweep(cases, retry, workers=1, cache_dir=cache, progress=False, retry_failed=True)
    assert retry.calls == 1 and retried.records[2].ok and retried.records[4].status is CaseStatus.INFEASIBLE
    # ... and its new result replaces the cached failure for every later run
    later = FlakyKind(fail={2}, none={4})
    again = run_sweep(cases, later, workers=1, cache_dir=cache, progress=False)
    assert later.calls == 0 and again.records[2].ok and again.n_failed == 0


# --------------------------------------------------------------------------
# cache hygiene
# --------------------------------------------------------------------------
def _entry_files(cache: Path) -> list[Path]:
    return sorted(cache.rglob("*.json"))


def test_stale_temporaries_of_a_killed_run_are_removed_and_nothing_else(tmp_path):
    cases = [{"i": i} for i in range(3)]
    cache = tmp_path / "c"
    run_sweep(cases, FlakyKind(), workers=1, cache_dir=cache, progress=False)
    shard = _entry_files(cache)[0].parent
    old = shard / f".{'ab' * 32}.k2x9_q1z.tmp"  # as atomic_write_json names them
    fresh = shard / f".{'cd' * 32}.a8b7c6d5.tmp"  # a write of another sweep that is under way
    foreign = [shard / "notes.tmp", cache / f".{'ab' * 32}.k2x9_q1z.tmp", shard / ".other.k2x9.tmp"]
    for path in (old, fresh, *foreign):
        path.write_text('{"key": "ab')
    hour_ago = time.time() - 3600
    for path in (old, *foreign):
        os.utime(path, (hour_ago, hour_ago))
    with pytest.warns(CacheWarning, match="removed 1 temporary file"):
        result = run_sweep(cases, FlakyKind(), workers=1, cache_dir=cache, progress=False)
    assert result.n_cached == 3
    assert not old.exists() and fresh.exists() and all(p.exists() for p in foreign)


def test_a_truncated_entry_is_recomputed_once_and_rewritten(tmp_path):
    cases = [{"i": i} for i in range(4)]
    cache = tmp_path / "c"
    fresh = run_sweep(cases, FlakyKind(), workers=1, cache_dir=cache, progress=False)
    victim = next(p for p in _entry_files(cache) if json.loads(p.read_text())["inputs"]["i"] == 2)
    good = victim.read_bytes()
    victim.write_bytes(good[: len(good) // 2])  # a file cut short (disk full, a copy interrupted)
    kind = FlakyKind()
    with pytest.warns(CacheWarning, match=f"1 cache entry failed the checks .*{victim.name} is not complete JSON"):
        again = run_sweep(cases, kind, workers=1, cache_dir=cache, progress=False)
    assert kind.calls == 1 and again.to_csv() == fresh.to_csv()
    assert victim.read_bytes() == good  # rewritten, byte for byte
    third = FlakyKind()
    with warnings.catch_warnings():
        warnings.simplefilter("error", CacheWarning)
        run_sweep(cases, third, workers=1, cache_dir=cache, progress=False)
    assert third.calls == 0


@pytest.mark.parametrize("edit", ["drop_outputs", "change_value", "change_status", "not_an_object"])
def test_a_hand_edited_entry_is_treated_as_missing_with_a_warning(tmp_path, edit):
    cases = [{"i": i} for i in range(4)]
    cache = tmp_path / "c"
    fresh = run_sweep(cases, FlakyKind(), workers=1, cache_dir=cache, progress=False)
    victim = next(p for p in _entry_files(cache) if json.loads(p.read_text())["inputs"]["i"] == 1)
    good = victim.read_bytes()
    data = json.loads(good)
    if edit == "drop_outputs":
        del data["outputs"]  # a KeyError on the starting commit
    elif edit == "change_value":
        data["outputs"]["y"] = 42.0  # silently used on the starting commit
    elif edit == "change_status":
        data["status"], data["reason"] = "failed", "edited"
    else:
        data = [data]
    victim.write_text(json.dumps(data))
    kind = FlakyKind()
    with pytest.warns(CacheWarning, match=f"{victim.name} "):
        again = run_sweep(cases, kind, workers=1, cache_dir=cache, progress=False)
    assert kind.calls == 1 and again.to_csv() == fresh.to_csv()
    assert victim.read_bytes() == good


# --------------------------------------------------------------------------
# workers: set-up once, single-threaded BLAS, executors, dask
# --------------------------------------------------------------------------
def test_setup_runs_once_per_worker_process_and_blas_threads_are_one(tmp_path, monkeypatch):
    monkeypatch.setenv("OMP_NUM_THREADS", "7")
    cases = [{"i": i} for i in range(24)]
    result = run_sweep(cases, SetupKind(tmp_path / "m"), workers=2, chunksize=2, progress=False)
    setups = _marks(tmp_path / "m")
    pids = {r.outputs["pid"] for r in result}
    assert len(setups) == len(pids) <= 2  # 12 tasks, one set-up per worker process
    assert all(r.outputs["built"] == r.outputs["pid"] for r in result)
    assert {r.outputs["omp"] for r in result} == {"1"} and {r.outputs["blas"] for r in result} == {"1"}
    assert os.environ["OMP_NUM_THREADS"] == "7"  # the parent's environment is restored
    assert os.getpid() not in pids


def test_any_concurrent_futures_executor(tmp_path):
    import multiprocessing

    with cf.ProcessPoolExecutor(max_workers=2, mp_context=multiprocessing.get_context("spawn")) as pool:
        on_pool = run_sweep(HOP_CASES[:4], HopKind(), executor=pool, chunksize=1, progress=False)
    assert on_pool.workers == 2
    assert on_pool.to_csv() == run_sweep(HOP_CASES[:4], HopKind(), workers=1, progress=False).to_csv()
    with cf.ThreadPoolExecutor(max_workers=2) as pool:  # pure-Python kind: threads are fine
        threaded = run_sweep([{"i": 0}, {"i": 1}, {"i": 3}], MarkedKind(tmp_path / "m"), executor=pool,
                             chunksize=1, progress=False)
    assert [r.status.value for r in threaded] == ["ok", "ok", "failed"]
    with pytest.raises(ValueError, match="either executor or workers"):
        run_sweep(HOP_CASES, HopKind(), executor=object(), workers=2)
    with pytest.raises(TypeError, match="has no submit"):
        run_sweep(HOP_CASES, HopKind(), executor=object(), progress=False)


@pytest.mark.slow
def test_dask_local_cluster_runs_the_same_sweep():
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None,
                                  silence_logs=40) as cluster, distributed.Client(cluster) as client:
        on_dask = run_sweep(HOP_CASES, HopKind(), executor=client, chunksize=2, progress=False)
    assert on_dask.workers == 2
    assert on_dask.to_csv() == run_sweep(HOP_CASES, HopKind(), workers=1, progress=False).to_csv()


# --------------------------------------------------------------------------
# keys and bad input
# --------------------------------------------------------------------------
def test_case_key_is_stable_and_covers_kind_params_version_and_inputs():
    import hashlib

    from mhrtrajopt.sweep.cache import canonical_json
    from mhrtrajopt.sweep.engine import case_keys

    # the keyed text is the canonical JSON of kind, params, version and inputs together; the sweep's
    # keys (shared part serialised once) are those of the cases one by one
    cases = [{"x": 1.0, "y": "s"}, {"x": -2.5, "y": "t", "z": None}]
    expected = [hashlib.sha256(canonical_json({"kind": "k", "params": {"a": 1.0, "b": [1, 2]}, "version": "1.0",
                                               "inputs": c}).encode()).hexdigest() for c in cases]
    assert case_keys("k", {"a": 1.0, "b": [1, 2]}, cases, "1.0") == expected
    assert [case_key("k", {"a": 1.0, "b": [1, 2]}, c, "1.0") for c in cases] == expected
    base = case_key("k", {"a": 1.0}, {"x": 1.0, "y": "s"}, "1.0")
    assert base == case_key("k", {"a": 1.0}, {"y": "s", "x": 1.0}, "1.0")  # key order does not matter
    assert len(base) == 64
    changed = [case_key("k2", {"a": 1.0}, {"x": 1.0, "y": "s"}, "1.0"),
               case_key("k", {"a": 2.0}, {"x": 1.0, "y": "s"}, "1.0"),
               case_key("k", {"a": 1.0}, {"x": 1.0 + 1e-15, "y": "s"}, "1.0"),
               case_key("k", {"a": 1.0}, {"x": 1.0, "y": "s"}, "1.1")]
    assert len({base, *changed}) == 5
    assert default_chunksize(10) == 1 and default_chunksize(400) == 13 and default_chunksize(10**6) == 64


@pytest.mark.parametrize("cases, kwargs, error, message", [
    ([{"x": 1.0}, {"y": 1.0}], {}, ValueError, "same input names"),
    ([{"x": [1, 2]}], {}, TypeError, "input 'x' = \\[1, 2\\] must be a str, int, float, bool or None"),
    ([{"x": float("nan")}], {}, ValueError, "input 'x' = nan must be finite"),
    ([(1, 2)], {}, TypeError, "case 0 must be a mapping"),
    ([{"x": 1.0}], {"workers": 0}, ValueError, "workers = 0 is not allowed"),
    ([{"x": 1.0}], {"chunksize": 0}, ValueError, "chunksize = 0 is not allowed"),
])
def test_bad_input_names_the_problem(cases, kwargs, error, message):
    with pytest.raises(error, match=message):
        run_sweep(cases, HopKind(), progress=False, **kwargs)


def test_empty_sweep_and_thread_env_names():
    result = run_sweep([], HopKind(), progress=False)
    assert isinstance(result, SweepResult) and len(result) == 0
    assert result.to_csv() == "case,status,reason\n"
    assert {"OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"} <= set(WORKER_THREAD_ENV)


class ClashKind:
    kind = "test_clash"

    def __call__(self, inputs):
        return {"x": 1.0}


class OpaqueParams:
    kind = "test_opaque"
    params = {"robot": object()}

    def __call__(self, inputs):
        return {}


def test_output_named_like_an_input_fails_the_case_and_params_must_be_jsonable():
    (rec,) = run_sweep([{"x": 2.0}], ClashKind(), workers=1, progress=False).records
    assert not rec.ok and "output(s) ['x'] with the name of an input" in rec.reason
    with pytest.raises(TypeError, match="params of case kind 'test_opaque' must be JSON-able"):
        run_sweep([{"x": 2.0}], OpaqueParams(), workers=1, progress=False)


def test_the_csv_header_carries_the_kind_s_units_and_pandas_reads_floats():
    import io

    pd = pytest.importorskip("pandas")
    result = run_sweep(HOP_CASES[:3], HopKind(), workers=1, progress=False)
    frame = pd.read_csv(io.StringIO(result.to_csv()))
    assert list(frame.columns) == ["case", "h [m]", "alpha_p [-]", "h_r [m]", "twr_cyc [-]", "stable_text", "flag",
                                   "status", "reason"]
    for col in ("h [m]", "alpha_p [-]", "h_r [m]", "twr_cyc [-]"):
        assert frame[col].dtype == float, col
    assert frame["h_r [m]"].tolist() == result.column("h_r").tolist()  # repr floats: exact round trip
