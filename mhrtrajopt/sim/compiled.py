"""The compiled phase integrator: SciPy's DOP853 and event location in C, on CasADi-generated model code.

:func:`scipy.integrate.solve_ivp` spends over 95 % of a hop in Python (the
model's kernels take 0.3 us of the 18 us per right-hand side). This module
runs one integration segment of a phase in C instead:

* the right-hand sides, guards and path checks are the simulator's CasADi
  Functions of the model (:mod:`mhrtrajopt.sim.kernels`), turned into C by
  ``casadi.CodeGenerator`` (the same expressions, not a second model);
* ``dop853.c`` next to this file transcribes what ``solve_ivp(method="DOP853",
  events=..., dense_output=True)`` does (tableau, initial step, error norm,
  step-size control, dense output, brentq on the dense output, the event
  directions and terminal semantics), so both paths agree to rounding (the
  tests assert 1e-9 relative);
* the two are compiled once with the system C compiler into a shared library
  cached on disk, keyed by a hash of the source and the compiler, and loaded
  with :mod:`ctypes`.

The policy must be in a form C can evaluate: the paper's strategies C0-C3
(:mod:`mhrtrajopt.sim.strategies`) are translated by :func:`phase_policy` from
the policy's own commands, and a played-back schedule (a policy with
``playback_schedule(phase) -> (duration, PPoly)``, as the verification's
:class:`~mhrtrajopt.ocp.verify.PlaybackPolicy`) is evaluated in C as
``scipy.interpolate.PPoly.__call__`` evaluates it. A sampled policy (a
digital controller) that declares its held command (``held_command()``,
:func:`~mhrtrajopt.sim.compiled_policy.holds_command`, as the control
package's :class:`~mhrtrajopt.control.controller.SampledCascadePD`) runs one
C segment per sample interval, with the command the policy holds over it as
a constant (:meth:`CompiledPhase.hold`); Python calls ``sample`` between the
segments, as on the SciPy path. A cascade PD law on the state (a policy with
``cascade_law(phase)``, as the control package's
:class:`~mhrtrajopt.control.controller.ContinuousCascadePD`) is evaluated in C
with the law's operations in the same order
(:class:`~mhrtrajopt.sim.compiled_policy.CascadeLaw`). Any other policy (sampled controllers without
the declaration, arbitrary callables) runs on the SciPy path. Python keeps
the phase logic (transition graph, impact maps, violations).

Cache directory: ``$MHRTRAJOPT_SIM_CACHE`` if set (``off`` or ``0`` disables
the compiled path), else ``$XDG_CACHE_HOME/mhrtrajopt`` or
``~/.cache/mhrtrajopt``. ``$CC`` names the compiler (default ``cc``, then
``gcc``).
"""

from __future__ import annotations

import ctypes
import dataclasses
import functools
import hashlib
import os
import shutil
import subprocess
import tempfile
import threading
from dataclasses import dataclass
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import casadi as ca
import numpy as np

from mhrtrajopt.model.protocol import RATES, HopModel
from mhrtrajopt.sim.compiled_policy import PhasePolicy, phase_policy
from mhrtrajopt.sim.kernels import _STATE_FIELDS, FRICTION_RTOL, PhaseKernel, _compiled

__all__ = ["library", "phase_policy", "PhasePolicy", "CompiledPhase", "DenseSteps", "CACHE_ENV", "cache_dir",
           "scratch", "Library", "numpy_blas"]

#: Environment variable: the cache directory of the compiled libraries, or ``off``/``0`` to disable them.
CACHE_ENV = "MHRTRAJOPT_SIM_CACHE"
_FLAGS = ("-O2", "-fPIC", "-shared", "-ffp-contract=off", "-fno-fast-math")
_MAXN, _MAXE, _MAXROWS, _MAXARG = 64, 16, 64, 64
NPOW = 7  # dop853_coefficients.INTERPOLATOR_POWER
_EV_GUARD, _EV_CHECK, _EV_SWITCH_STATE, _EV_SWITCH_TIME = 0, 1, 2, 3
_POL_CONSTANT, _POL_STATE_GE, _POL_TIME_LT, _POL_PLAYBACK, _POL_CASCADE = 0, 1, 2, 3, 4
_FB_MODES = {"feedforward": 0, "drop": 1, "rebound": 2}  # dop853.c's FB_FEEDFORWARD, FB_DROP, FB_REBOUND
_FB_N = 20  # dop853.c's FB_N: the numbers of a cascade law
_MESSAGES = {
    -1: "Required step size is less than spacing between numbers.",
    -3: "f(a) and f(b) must have different signs",
    -4: "brentq failed to converge after 100 iterations",
    -5: "the event function returned NaN",
}
_SOURCE = Path(__file__).with_name("dop853.c")


# --------------------------------------------------------------------------
# The C structures (dop853.c)
# --------------------------------------------------------------------------
class _Problem(ctypes.Structure):
    _fields_ = [
        ("n", ctypes.c_int), ("nx", ctypes.c_int), ("nact", ctypes.c_int), ("nquad", ctypes.c_int),
        ("lag", ctypes.c_int), ("tau", ctypes.c_double),
        ("p", ctypes.c_void_p), ("c", ctypes.c_void_p),
        ("step", ctypes.c_void_p), ("n_rows", ctypes.c_int), ("n_scales", ctypes.c_int),
        ("w", ctypes.c_void_p), ("iw", ctypes.c_void_p),
        ("pol_kind", ctypes.c_int), ("pol_state", ctypes.c_int),
        ("pol_threshold", ctypes.c_double), ("t0", ctypes.c_double),
        ("cmd_on", ctypes.c_void_p), ("cmd_off", ctypes.c_void_p),
        ("n_ev", ctypes.c_int),
        ("ev_kind", ctypes.c_int * _MAXE), ("ev_index", ctypes.c_int * _MAXE), ("ev_row0", ctypes.c_int * _MAXE),
        ("ev_nrows", ctypes.c_int * _MAXE), ("ev_scale", ctypes.c_int * _MAXE), ("ev_forces", ctypes.c_int * _MAXE),
        ("ev_threshold", ctypes.c_double * _MAXE), ("ev_direction", ctypes.c_double * _MAXE),
        ("ev_shift", ctypes.c_double * _MAXE),
        ("guard", ctypes.c_void_p * _MAXE),
        ("rtol", ctypes.c_double), ("atol", ctypes.c_double), ("check_rtol", ctypes.c_double),
        ("blas_gemv", ctypes.c_void_p), ("blas_gemm", ctypes.c_void_p), ("blas_dot", ctypes.c_void_p),
        ("blas_ilp64", ctypes.c_int),
        ("pb_m", ctypes.c_int), ("pb_k", ctypes.c_int), ("pb_duration", ctypes.c_double),
        ("pb_x", ctypes.c_void_p), ("pb_c", ctypes.c_void_p), ("cmd_matrix", ctypes.c_void_p),
        ("cmd_limit", ctypes.c_double),
        ("fb_mode", ctypes.c_int), ("fb_ref", ctypes.c_int), ("fb_placement", ctypes.c_int),
        ("fb_sqrt", ctypes.c_int), ("fb_burst", ctypes.c_int), ("fb_scale", ctypes.c_int), ("fb_trim", ctypes.c_int),
        ("fb_index", ctypes.c_int * 4),
        ("fb", ctypes.c_double * _FB_N),
    ]


class _Output(ctypes.Structure):
    _fields_ = [
        ("capacity", ctypes.c_int),
        ("ts", ctypes.c_void_p), ("ys", ctypes.c_void_p), ("step_t0", ctypes.c_void_p), ("step_t1", ctypes.c_void_p),
        ("dense", ctypes.c_void_p),
        ("n_points", ctypes.c_int), ("n_steps", ctypes.c_int), ("event", ctypes.c_int),
        ("t_event", ctypes.c_double), ("t_fail", ctypes.c_double),
        ("y_event", ctypes.c_void_p),
    ]


def _ptr(a: np.ndarray) -> int:
    return a.__array_interface__["data"][0]


# --------------------------------------------------------------------------
# Code generation, compilation, the on-disk cache
# --------------------------------------------------------------------------
def cache_dir() -> Path | None:
    """The cache directory of the compiled libraries (None: disabled by ``$MHRTRAJOPT_SIM_CACHE``)."""
    value = os.environ.get(CACHE_ENV)
    if value is not None:
        if value.strip().lower() in ("", "0", "off", "no", "false", "none"):
            return None
        return Path(value).expanduser()
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "mhrtrajopt"


def _coefficients() -> str:
    """The DOP853 tableau of SciPy as exact C hexadecimal literals."""
    from scipy.integrate._ivp import dop853_coefficients as _dop  # only to build: SciPy's integrate costs 0.5 s

    def arr(name: str, a: np.ndarray) -> str:
        a = np.asarray(a, dtype=float)
        if a.ndim == 1:
            return f"static const double {name}[{a.size}] = {{{', '.join(float(v).hex() for v in a)}}};"
        rows = ", ".join("{" + ", ".join(float(v).hex() for v in row) + "}" for row in a)
        return f"static const double {name}[{a.shape[0]}][{a.shape[1]}] = {{{rows}}};"
    n = _dop.N_STAGES
    if (n, _dop.N_STAGES_EXTENDED, _dop.INTERPOLATOR_POWER) != (12, 16, 7):
        raise RuntimeError("SciPy's DOP853 tableau changed shape; the compiled integrator needs updating")
    return "\n".join([arr("A", _dop.A), arr("B", _dop.B), arr("C", _dop.C), arr("E3", _dop.E3), arr("E5", _dop.E5),
                      arr("D", _dop.D)])


def _functions(model: HopModel) -> list[ca.Function]:
    out = []
    for comp in _compiled(model).values():
        out.append(comp.step.function)
        out.append(comp.observe_fn)
        out.extend(e.guard.function for e in comp.exits)
    return out


def _generated(model: HopModel) -> str:
    """The C code of the model's simulator Functions (CasADi code generation)."""
    cg = ca.CodeGenerator("mhr_sim.c", {"with_header": False, "casadi_int": "long long int", "casadi_real": "double"})
    for fn in _functions(model):
        cg.add(fn)
    return cg.dump()


def _source(generated: str) -> str:
    """The library's whole source: the generated Functions and the integrator with SciPy's DOP853 tableau."""
    return generated + "\n" + _SOURCE.read_text().replace("/* @COEFFICIENTS@ */", _coefficients())


def _key(generated: str, compiler: tuple[str, str]) -> str:
    """The cache key of a library: its generated code, the integrator template, this module (which writes the
    source), SciPy's DOP853 tableau (the text of its module, read without importing :mod:`scipy.integrate`),
    the compiler and the flags."""
    # this module's own text too: it writes the tableau and the substitutions into the source
    text = "\n".join([generated, _SOURCE.read_text(), Path(__file__).read_text(), _tableau_text(), *compiler,
                      " ".join(_FLAGS)])
    return hashlib.sha256(text.encode()).hexdigest()[:24]


def _tableau_text() -> str:
    """The source of SciPy's ``dop853_coefficients`` module (found, not imported), else SciPy's version."""
    import importlib.util

    spec = importlib.util.find_spec("scipy")
    for folder in (spec.submodule_search_locations or []) if spec is not None else []:
        path = Path(folder) / "integrate" / "_ivp" / "dop853_coefficients.py"
        if path.is_file():
            return path.read_text()
    from importlib.metadata import version  # an unusual installation: its version (8 ms)

    return f"scipy {version('scipy')}"


@functools.cache
def _compiler() -> tuple[str, str] | None:
    """``(path, version line)`` of the C compiler, or None."""
    names = [os.environ["CC"]] if os.environ.get("CC") else ["cc", "gcc"]
    for name in names:
        path = shutil.which(name)
        if path is None:
            continue
        try:
            out = subprocess.run([path, "--version"], capture_output=True, text=True, timeout=30)
        except (OSError, subprocess.SubprocessError):
            continue
        if out.returncode == 0:
            return path, (out.stdout.splitlines() or [""])[0]
    return None


@functools.cache
def numpy_blas() -> tuple[int, int, int, int] | None:
    """Addresses of NumPy's own ``cblas_dgemv``, ``cblas_dgemm``, ``cblas_ddot`` and whether they take 64-bit ints.

    The compiled integrator calls them with the arguments ``numpy.dot`` passes, so its sums are NumPy's to the
    last bit (see ``dop853.c``). Found in the OpenBLAS that NumPy's wheels bundle (``numpy.libs``) and checked
    bit for bit against ``numpy.dot``; None when not found (plain C loops are used then).
    """
    import glob

    root = Path(np.__file__).resolve().parent
    candidates = sorted(glob.glob(str(root.parent / "numpy.libs" / "*blas*"))) + \
        sorted(glob.glob(str(root / ".dylibs" / "*blas*")))
    for path in candidates:
        try:
            dll = ctypes.CDLL(path)
        except OSError:
            continue
        for prefix, suffix, ilp64 in (("scipy_", "64_", 1), ("scipy_", "", 0), ("", "64_", 1), ("", "", 0)):
            names = [f"{prefix}cblas_d{f}{suffix}" for f in ("gemv", "gemm", "dot")]
            if all(hasattr(dll, n) for n in names):
                funcs = [getattr(dll, n) for n in names]
                if _blas_matches_numpy(funcs, bool(ilp64)):
                    return (*(ctypes.cast(f, ctypes.c_void_p).value for f in funcs), ilp64)
    return None


def _blas_matches_numpy(funcs, ilp64: bool) -> bool:
    """Whether ``funcs`` (dgemv, dgemm, ddot) give ``numpy.dot``'s results bit for bit on test data."""
    gemv, gemm, dot = funcs
    it = ctypes.c_int64 if ilp64 else ctypes.c_int
    d = ctypes.c_double
    gemv.restype, gemm.restype, dot.restype = None, None, ctypes.c_double
    gemv.argtypes = [ctypes.c_int, ctypes.c_int, it, it, d, ctypes.c_void_p, it, ctypes.c_void_p, it, d,
                     ctypes.c_void_p, it]
    gemm.argtypes = [ctypes.c_int, ctypes.c_int, ctypes.c_int, it, it, it, d, ctypes.c_void_p, it, ctypes.c_void_p,
                     it, d, ctypes.c_void_p, it]
    dot.argtypes = [it, ctypes.c_void_p, it, ctypes.c_void_p, it]
    rng = np.random.default_rng(0)
    for n in (5, 11, 13, 15):
        K = rng.normal(size=(16, n)) * 10.0 ** rng.integers(-8, 8, size=(16, 1))
        a = rng.normal(size=16)
        for s in (2, 7, 13, 16):
            out = np.zeros(n)
            gemv(102, 111, n, s, 1.0, _ptr(K), n, _ptr(a), 1, 0.0, _ptr(out), 1)
            if not np.array_equal(out, np.dot(K[:s].T, a[:s])):
                return False
        D = rng.normal(size=(4, 16))
        out = np.zeros((4, n))
        gemm(101, 111, 111, 4, n, 16, 1.0, _ptr(D), 16, _ptr(K), n, 0.0, _ptr(out), n)
        x = np.ascontiguousarray(K[3])
        if not (np.array_equal(out, np.dot(D, K)) and 0.0 + dot(n, _ptr(x), 1, _ptr(x), 1) == x.dot(x)):
            return False
    return True


@dataclass(frozen=True, eq=False)  # hashed by identity (one per model and process)
class Library:
    """A loaded compiled library of one model: its ctypes handle and the addresses of its functions.

    Parameters
    ----------
    dll : ctypes.CDLL
        The loaded shared library.
    path : pathlib.Path
        Its file in the cache.
    pointers : dict of str to int
        The address of each generated function, by the CasADi Function's name.
    sizes : tuple of int
        The largest ``sz_w`` and ``sz_iw`` of the functions (plus one): the scratch sizes.
    """

    dll: Any
    path: Path
    pointers: dict[str, int]
    sizes: tuple[int, int]  # (largest sz_w, largest sz_iw)

    def map(self, fn: ca.Function, X: np.ndarray, F: np.ndarray, p: np.ndarray, c: np.ndarray,
            work: tuple[int, int] | None = None) -> np.ndarray:
        """``fn(x, F, p, c)`` (one output) at the columns of ``X`` and ``F``, compiled.

        Parameters
        ----------
        fn : casadi.Function
            A Function of this library (by name), ``(x, F, p, c) -> out``.
        X : ndarray, shape (nx, K)
            States, one column per point.
        F : ndarray, shape (n_act, K) or (n_act,)
            Actuator forces [N] (one column per point, or the same at every point).
        p : ndarray
            The robot's parameter vector.
        c : ndarray
            The phase constants.
        work : tuple of int, optional
            The addresses of a scratch pair of this library (:func:`scratch`); None allocates one.

        Returns
        -------
        ndarray, shape (n_out, K)
        """
        if work is None:
            work = scratch(self, {})
        nx, K = X.shape
        n_act, n_out, n_p, n_c = fn.nnz_in(1), fn.nnz_out(0), fn.nnz_in(2), fn.nnz_in(3)
        # one buffer (one address to look up): out (K x n_out), X (K x nx), F (K x n_act), p, c
        buf = np.empty(K * (n_out + nx + n_act) + n_p + n_c)
        a = K * n_out
        buf[a:a + K * nx].reshape(K, nx)[:] = X.T
        b = a + K * nx
        buf[b:b + K * n_act].reshape(K, n_act)[:] = np.broadcast_to(np.reshape(F, (n_act, -1)).T, (K, n_act))
        e = b + K * n_act
        buf[e:e + n_p] = p
        buf[e + n_p:] = np.reshape(c, -1)
        base = _ptr(buf)
        self.dll.sim_map(self.pointers[fn.name()], K, nx, n_act, n_out, base + 8 * a, base + 8 * b, base + 8 * e,
                         base + 8 * (e + n_p), base, *work)
        return buf[:a].reshape(K, n_out).T


def _build(source: str, target: Path, compiler: str) -> None:
    """Compile ``source`` into ``target`` (written under a temporary name, then renamed)."""
    target.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="mhr-sim-", dir=target.parent) as tmp:
        src = Path(tmp) / "mhr_sim.c"
        src.write_text(source)
        out = Path(tmp) / target.name
        res = subprocess.run([compiler, *_FLAGS, "-o", str(out), str(src), "-lm"], capture_output=True, text=True,
                             timeout=300)
        if res.returncode != 0:
            raise RuntimeError(f"{compiler} failed: {res.stderr.strip()[-2000:]}")
        os.replace(out, target)


@functools.cache
def library(model: HopModel) -> Library | str:
    """The compiled library of ``model`` (built and cached on first use), or a sentence saying why not.

    Parameters
    ----------
    model : HopModel
        The model whose simulator Functions are generated and compiled.

    Returns
    -------
    Library or str
        The loaded library, or why there is none (disabled, no compiler, the compilation failed).
    """
    directory = cache_dir()
    if directory is None:
        return f"the compiled simulator is disabled (${CACHE_ENV} = {os.environ.get(CACHE_ENV)!r})"
    compiler = _compiler()
    if compiler is None:
        return "no C compiler found (cc, gcc or $CC)"
    fns = _functions(model)
    if any(f.sz_arg() > _MAXARG or f.sz_res() > _MAXARG for f in fns):
        return "a model Function has more arguments than the compiled integrator supports"
    try:
        generated = _generated(model)
        target = directory / f"sim-{_key(generated, compiler)}.so"
        if not target.exists():
            _build(_source(generated), target, compiler[0])
        dll = ctypes.CDLL(str(target))
    except (OSError, RuntimeError, subprocess.SubprocessError) as exc:
        return f"compiling the simulator failed: {exc}"
    dll.sim_solve.restype = ctypes.c_int
    dll.sim_solve.argtypes = [ctypes.POINTER(_Problem), ctypes.c_double, ctypes.c_double, ctypes.c_void_p,
                              ctypes.POINTER(_Output)]
    dll.sim_solve_sampled.restype = ctypes.c_int
    dll.sim_solve_sampled.argtypes = [ctypes.POINTER(_Problem), ctypes.c_void_p, ctypes.c_double, ctypes.c_double,
                                      ctypes.c_void_p, ctypes.POINTER(_Output), ctypes.c_void_p, ctypes.c_void_p,
                                      ctypes.POINTER(ctypes.c_int), ctypes.POINTER(ctypes.c_double), ctypes.c_void_p]
    dll.sim_events.restype = None
    dll.sim_events.argtypes = [ctypes.POINTER(_Problem), ctypes.c_double, ctypes.c_void_p, ctypes.c_void_p]
    dll.sim_rhs.restype = None
    dll.sim_rhs.argtypes = dll.sim_events.argtypes
    dll.sim_commands.restype = None
    dll.sim_commands.argtypes = [ctypes.POINTER(_Problem), ctypes.c_int, ctypes.c_void_p, ctypes.c_void_p,
                                 ctypes.c_void_p]
    dll.sim_dense.restype = None
    dll.sim_dense.argtypes = [ctypes.c_int, ctypes.c_int] + [ctypes.c_void_p] * 5 + [ctypes.c_int] + \
        [ctypes.c_void_p] * 2
    dll.sim_map.restype = None
    dll.sim_map.argtypes = [ctypes.c_void_p] + [ctypes.c_int] * 4 + [ctypes.c_void_p] * 7
    pointers = {f.name(): ctypes.cast(getattr(dll, f.name()), ctypes.c_void_p).value for f in fns}
    sizes = (max(f.sz_w() for f in fns) + 1, max(f.sz_iw() for f in fns) + 1)
    return Library(dll=dll, path=target, pointers=pointers, sizes=sizes)


_THREAD = threading.local()  # per thread: the buffers of the compiled calls, by library (a cache of scratch memory)


def thread_buffers(lib: Library) -> dict:
    """This thread's buffers of ``lib``'s calls: outputs (by state size), scratch, reusable phases.

    One dict per thread and library, shared by the thread's successive simulations: every C call copies
    its results out before it returns, so a simulation never reads what another wrote (a simulation run
    inside a policy's callback included); simulations in other threads have their own (the C calls
    release the GIL).

    Parameters
    ----------
    lib : Library
        The library.

    Returns
    -------
    dict
    """
    store = getattr(_THREAD, "store", None)
    if store is None:
        store = _THREAD.store = {}
    return store.setdefault(lib, {})


def reusable_phase(lib: Library, kernel: PhaseKernel, spec: PhasePolicy, events: list, directions: list,
                   p: np.ndarray, c: np.ndarray, t0: float, lag: bool, tau: float, rtol: float,
                   atol: float) -> "CompiledPhase":
    """A :class:`CompiledPhase` for a piecewise-constant policy, made once per thread and problem and rebound.

    The C problem of a constant or switched command (``"constant"``, ``"state_ge"``, ``"time_lt"``) depends
    on the commands only through two arrays; a root search simulates the same phase under many commands, so
    the phase is kept (per thread, by everything else it depends on) and :meth:`CompiledPhase.bind` sets the
    commands. The caller binds its own spec every time it starts the phase.

    Parameters
    ----------
    lib, kernel, spec, events, directions, p, c, t0, lag, tau, rtol, atol
        As :class:`CompiledPhase`.

    Returns
    -------
    CompiledPhase
        Bound to ``spec`` and prepared for ``c`` and ``t0``.
    """
    buffers = thread_buffers(lib)
    key = ("phase", kernel, dataclasses.replace(spec, on=(), off=()), tuple(events), tuple(directions),
           np.asarray(p, dtype=float).tobytes(), np.size(c), bool(lag), float(tau), float(rtol), float(atol))
    phases = buffers.setdefault("phases", {})
    fast = phases.get(key)
    if fast is None:
        if len(phases) >= 256:
            phases.clear()
        fast = phases[key] = CompiledPhase(lib, kernel, spec, events, directions, p, c, t0, lag, tau, rtol, atol,
                                           buffers)
    return fast.bind(spec).prepare(c, t0)


def scratch(lib: Library, buffers: dict) -> tuple[int, int]:
    """The addresses of the generated functions' scratch ``(w, iw)`` kept in ``buffers`` (made on first use).

    The scratch belongs to one simulation (its ``buffers``), never to the library: the C calls release the
    GIL, so simulations in threads must not share it.

    Parameters
    ----------
    lib : Library
        The library whose functions use the scratch (its ``sizes``).
    buffers : dict
        A simulation's buffers; the scratch is kept under the key ``"work"``.

    Returns
    -------
    tuple of int
        The addresses of ``w`` (doubles) and ``iw`` (64-bit integers).
    """
    have = buffers.get("work")
    if have is None:
        arrays = (np.zeros(lib.sizes[0]), np.zeros(lib.sizes[1], dtype=np.int64))
        have = buffers["work"] = (arrays, (_ptr(arrays[0]), _ptr(arrays[1])))
    return have[1]


# --------------------------------------------------------------------------
# Dense output and one phase
# --------------------------------------------------------------------------
@functools.lru_cache(maxsize=256)
def _template(lib: Library, kernel: PhaseKernel, spec: PhasePolicy, events: tuple, directions: tuple, lag: bool,
              tau: float, rtol: float, atol: float) -> tuple[bytes, int]:
    """The C problem of a phase without its buffers (``bytes`` of a ``_Problem``) and its state size."""
    comp = kernel._c
    n_act = comp.command.shape[0]
    n = kernel.nx + n_act + RATES.size
    if n > _MAXN or len(events) > _MAXE or (comp.rows and sum(r[1] for r in comp.rows) > _MAXROWS):
        raise ValueError("phase too large for the compiled integrator")
    P = _Problem()
    P.n, P.nx, P.nact, P.nquad = n, kernel.nx, n_act, RATES.size
    P.lag, P.tau = int(lag), tau if lag else 1.0
    P.step = lib.pointers[comp.step.function.name()]
    P.n_rows = sum(r[1] for r in comp.rows)
    P.n_scales = len(comp.rows)
    direct = comp.direct
    P.pol_kind = {"constant": _POL_CONSTANT, "held": _POL_CONSTANT, "state_ge": _POL_STATE_GE,
                  "time_lt": _POL_TIME_LT, "playback": _POL_PLAYBACK, "cascade": _POL_CASCADE}[spec.kind]
    P.pol_state = direct[_STATE_FIELDS.index(spec.field)] if spec.field is not None else 0
    P.pol_threshold = float(spec.threshold)
    if spec.kind in ("playback", "cascade"):
        if len(spec.matrix) != n_act:
            raise ValueError("the playback command map does not match the actuators")
        P.pb_duration, P.cmd_limit = spec.duration, spec.limit
    if spec.kind == "cascade":
        law = spec.law
        P.fb_mode = _FB_MODES[law.mode]
        P.fb_ref, P.fb_placement, P.fb_sqrt = int(law.reference is not None), int(law.placement is not None), \
            int(law.sqrt)
        P.fb_burst = int(law.burst is not None)
        P.fb_scale = int(law.trim is not None and law.trim[0] != 1.0)
        P.fb_trim = int(law.trim is not None and law.trim[2] is not None)
        for i, index in enumerate(spec.indices):
            P.fb_index[i] = int(index)
        for i, value in enumerate(law.parameters()):
            P.fb[i] = value
    P.n_ev = len(events)
    exits = {e.transition.name: e for e in comp.exits}
    for j, ((kind, what), direction) in enumerate(zip(events, directions)):
        P.ev_direction[j] = direction
        P.ev_scale[j] = -1
        if kind == "guard":
            ex = exits[what]
            P.ev_kind[j] = _EV_GUARD
            P.guard[j] = lib.pointers[ex.guard.function.name()]
            P.ev_forces[j] = int(ex.needs_forces)
        elif kind == "check":
            P.ev_kind[j] = _EV_CHECK
            P.ev_row0[j], P.ev_nrows[j] = comp.rows[what]
            if kernel.checks[what].scale is not None:
                P.ev_scale[j] = what
        else:
            skind, field, threshold = spec.switches[what]
            P.ev_threshold[j] = float(threshold)
            if skind == "state":
                P.ev_kind[j] = _EV_SWITCH_STATE
                P.ev_index[j] = direct[_STATE_FIELDS.index(field)]
            else:
                P.ev_kind[j] = _EV_SWITCH_TIME
    # validate_tol: SciPy raises a too small rtol to 100 eps
    P.rtol, P.atol, P.check_rtol = max(rtol, 100 * np.finfo(float).eps), atol, FRICTION_RTOL
    blas = numpy_blas()
    if blas is not None:
        P.blas_gemv, P.blas_gemm, P.blas_dot, P.blas_ilp64 = blas
    return bytes(P), n


class DenseSteps:
    """The dense output of a segment, evaluated as SciPy's ``OdeSolution`` of ``Dop853DenseOutput`` does.

    Parameters
    ----------
    ts : ndarray, shape (m,)
        The segment's output times [s] (the breakpoints: start, step ends, the event).
    ys : ndarray, shape (m, n)
        The states at ``ts`` (row ``k`` starts step ``k``).
    t0, t1 : ndarray, shape (m - 1,)
        Start and end of each step [s].
    F : ndarray, shape (m - 1, 7, n)
        The dense-output coefficients of each step.
    dll : ctypes.CDLL, optional
        A compiled library: evaluate in C (the same operations, no NumPy temporaries).
    addresses : tuple of int, optional
        The addresses of the five (contiguous) arrays, when the caller knows them.
    """

    def __init__(self, ts: np.ndarray, ys: np.ndarray, t0: np.ndarray, t1: np.ndarray, F: np.ndarray,
                 dll: Any = None, addresses: tuple[int, ...] | None = None) -> None:
        self.ts, self.ys, self.t0, self.t1, self.h, self.F = ts, ys, t0, t1, t1 - t0, F
        self.n_segments = t0.size
        self.dll = dll
        if dll is not None and addresses is None:  # the (contiguous) arrays' addresses, looked up once
            self._arrays = tuple(np.ascontiguousarray(a, dtype=float) for a in (ts, ys, t0, t1, F))
            addresses = tuple(_ptr(a) for a in self._arrays)
        self._addresses = addresses

    def __call__(self, t):
        t = np.asarray(t, dtype=float)
        if self.dll is not None:
            K, n = t.size, self.ys.shape[1]
            buf = np.empty(K * (n + 1))  # out (K x n), then the times
            buf[K * n:] = t.reshape(-1)
            base = _ptr(buf)
            self.dll.sim_dense(n, self.n_segments, *self._addresses, K, base + 8 * K * n, base)
            out = buf[:K * n].reshape(K, n)
            return out[0] if t.ndim == 0 else out.T
        seg = np.searchsorted(self.ts, t, side="left") - 1  # OdeSolution: side "left" when ascending
        seg = np.clip(seg, 0, self.n_segments - 1)
        x = (t - self.t0[seg]) / self.h[seg]
        if t.ndim == 0:
            y = np.zeros(self.ys.shape[1])
            F = self.F[seg]
            for i in range(6, -1, -1):
                y += F[i]
                y *= x if (6 - i) % 2 == 0 else 1 - x
            return y + self.ys[seg]
        x = x[:, None]
        y = np.zeros((t.size, self.ys.shape[1]))
        F = self.F[seg]
        for i in range(6, -1, -1):
            y += F[:, i, :]
            if (6 - i) % 2 == 0:
                y *= x
            else:
                y *= 1 - x
        y += self.ys[seg]
        return y.T


class CompiledPhase:
    """One phase of one hop for the C integrator: its events, policy, parameters and constants.

    Parameters
    ----------
    lib : Library
        The model's compiled library.
    kernel : PhaseKernel
        The phase.
    spec : PhasePolicy
        The policy in this phase.
    events : list of (kind, index)
        The integrator's events in order: ``("guard", transition)``, ``("check", i)`` (check ``i`` of
        ``kernel.checks``) and ``("switch", i)`` (the policy's switch ``i``), with directions ``directions``.
    p, c : ndarray
        Parameters and phase constants.
    t0 : float
        Start of the policy's phase [s] (the policy's time origin).
    lag, tau : bool, float
        First-order motor lag and its time constant [s].
    rtol, atol : float
        Integrator tolerances.
    buffers : dict
        The buffers of one simulation, shared by its phases: the outputs (grown on demand) and the
        scratch of the generated functions (:func:`scratch`); never shared between threads.
    """

    def __init__(self, lib: Library, kernel: PhaseKernel, spec: PhasePolicy, events: list[tuple[str, Any]],
                 directions: list[float], p: np.ndarray, c: np.ndarray, t0: float, lag: bool, tau: float,
                 rtol: float, atol: float, buffers: dict) -> None:
        template, self.n = _template(lib, kernel, spec, tuple(events), tuple(float(d) for d in directions),
                                     bool(lag), float(tau), float(rtol), float(atol))
        self.lib = lib
        n_p, n_c, n_act = np.size(p), np.size(c), kernel._c.command.shape[0]
        played = spec.kind in ("playback", "cascade")  # a played-back profile (and a cascade law)
        on, off = (np.zeros(n_act), np.zeros(n_act)) if played else (spec.on, spec.off)
        # one buffer: p, c, on, off, the event values, a state (events()), then a playback's breakpoints,
        # coefficients and command map
        parts = [np.asarray(p, dtype=float).ravel(), np.asarray(c, dtype=float).ravel(), on, off,
                 np.zeros(_MAXE + self.n)]
        if played:
            parts += [np.asarray(a, dtype=float).ravel() for a in (spec.schedule.x, spec.schedule.c, spec.matrix)]
        self._data = np.concatenate(parts)
        self._c = self._data[n_p:n_p + n_c]
        on_at = n_p + n_c
        self._on, self._off = self._data[on_at:on_at + n_act], self._data[on_at + n_act:on_at + 2 * n_act]
        base = _ptr(self._data)
        P = _Problem.from_buffer_copy(template)
        P.p, P.c = base, base + 8 * n_p
        P.cmd_on, P.cmd_off = base + 8 * (n_p + n_c), base + 8 * (n_p + n_c + n_act)
        P.w, P.iw = scratch(lib, buffers)
        e = n_p + n_c + 2 * n_act
        self._g, self._y = self._data[e:e + _MAXE], self._data[e + _MAXE:e + _MAXE + self.n]
        self._g_address, self._y_address = base + 8 * e, base + 8 * (e + _MAXE)
        if played:
            shape = np.shape(spec.schedule.c)
            P.pb_k, P.pb_m = shape[0], shape[1]
            at = e + _MAXE + self.n
            P.pb_x = base + 8 * at
            P.pb_c = base + 8 * (at + P.pb_m + 1)
            P.cmd_matrix = base + 8 * (at + P.pb_m + 1 + P.pb_k * P.pb_m * 2)
        P.t0 = float(t0)
        self.P = P
        self._buffers = buffers
        self.events_count = len(events)
        self.spec = spec
        none_t, none_y = np.empty(0), np.empty((0, self.n))  # "no event here", shared (read-only)
        none_t.flags.writeable = none_y.flags.writeable = False
        self._no_events = ([none_t] * self.events_count, [none_y] * self.events_count)

    def prepare(self, c: np.ndarray, t0: float) -> "CompiledPhase":
        """Set the phase constants ``c`` and the policy's time origin ``t0`` [s] for the next integration.

        Parameters
        ----------
        c : ndarray
            The phase constants (the stance foot position [m]; empty in flight).
        t0 : float
            Start of the policy's phase [s] on the simulation clock.

        Returns
        -------
        CompiledPhase
            This phase.
        """
        self._c[:] = np.reshape(c, -1)
        self.P.t0 = float(t0)
        return self

    def bind(self, spec: PhasePolicy) -> "CompiledPhase":
        """Take the commands of ``spec``, a policy this phase was made for up to its commands (see
        :func:`reusable_phase`).

        Parameters
        ----------
        spec : PhasePolicy
            A ``"constant"``, ``"state_ge"`` or ``"time_lt"`` policy equal to this phase's but for ``on`` and
            ``off``.

        Returns
        -------
        CompiledPhase
            This phase.
        """
        if spec.kind not in ("constant", "state_ge", "time_lt") or \
                dataclasses.replace(spec, on=(), off=()) != dataclasses.replace(self.spec, on=(), off=()):
            raise ValueError(f"bind() needs the phase's own kind of policy, not {spec!r}")
        self._on[:] = spec.on
        self._off[:] = spec.off
        self.spec = spec
        return self

    def hold(self, command: list[float]) -> None:
        """Set the command [N] (actuator forces) of a ``"held"`` policy for the next segments.

        Parameters
        ----------
        command : list of float
            One force per actuator [N], as :meth:`PhaseKernel.command` gives it.
        """
        if self.spec.kind != "held":
            raise ValueError(f"hold() needs a held policy, not {self.spec.kind!r}")
        self._on[:] = command
        self._off[:] = command

    @property
    def held(self) -> tuple[float, ...]:
        """The command [N] of a ``"held"`` policy (what :meth:`hold` set last)."""
        return tuple(float(v) for v in self._on)

    def _output(self, capacity: int | None) -> tuple[_Output, dict[str, np.ndarray], int]:
        """The output buffers for this state size (at least ``capacity`` steps; None: as they are)."""
        have = self._buffers.get(self.n)
        if have is None or (capacity is not None and have[2] < capacity):
            n, capacity = self.n, capacity or 1024
            arrays = {"ts": np.empty(capacity + 1), "ys": np.empty((capacity + 1, n)), "t0": np.empty(capacity),
                      "t1": np.empty(capacity), "F": np.empty((capacity, 7, n)), "y_event": np.empty(n)}
            O = _Output()
            O.capacity = capacity
            O.ts, O.ys, O.step_t0, O.step_t1 = (_ptr(arrays[k]) for k in ("ts", "ys", "t0", "t1"))
            O.dense, O.y_event = _ptr(arrays["F"]), _ptr(arrays["y_event"])
            have = self._buffers[self.n] = (O, arrays, capacity)
        return have

    def events(self, t: float, y: np.ndarray, shifts: list[float] | None = None) -> np.ndarray:
        """The event values at one point (switch shifts ``shifts``).

        Parameters
        ----------
        t : float
            Time [s] on the simulation clock.
        y : ndarray
            Integrator state.
        shifts : list of float, optional
            The shifts of the policy's switches (0 by default).

        Returns
        -------
        ndarray
            One value per event, in the order given at construction.
        """
        self._set_shifts(shifts)
        self._y[:] = y
        self.lib.dll.sim_events(ctypes.byref(self.P), float(t), self._y_address, self._g_address)
        return self._g[:self.events_count].copy()

    def commands(self, t: np.ndarray, ys: np.ndarray) -> np.ndarray:
        """The commanded actuator forces [N] as C evaluates them, at times ``t`` [s] and states ``ys`` (columns).

        Parameters
        ----------
        t : ndarray, shape (K,)
            Times [s] on the simulation clock (the policy's phase began at the ``t0`` of :meth:`prepare`).
        ys : ndarray, shape (n, K)
            Integrator states.

        Returns
        -------
        ndarray, shape (n_act, K)
        """
        tv = np.ascontiguousarray(t, dtype=float).ravel()
        Y = np.ascontiguousarray(np.asarray(ys, dtype=float).T)
        n_act = self.P.nact
        out = np.zeros((tv.size, n_act))
        self.lib.dll.sim_commands(ctypes.byref(self.P), tv.size, _ptr(tv), _ptr(Y), _ptr(out))
        return out.T

    def rhs(self, t: float, y: np.ndarray) -> np.ndarray:
        """The right-hand side at one point (for tests).

        Parameters
        ----------
        t : float
            Time [s] on the simulation clock.
        y : ndarray
            Integrator state.

        Returns
        -------
        ndarray
            ``dy/dt``.
        """
        out = np.zeros(self.n)
        yv = np.ascontiguousarray(y, dtype=float)
        self.lib.dll.sim_rhs(ctypes.byref(self.P), float(t), _ptr(yv), _ptr(out))
        return out

    def _set_shifts(self, shifts: list[float] | None) -> None:
        n_switch = len(self.spec.switches)
        if n_switch == 0:  # no switch events: every shift stays 0 (as the template has them)
            return
        values = list(shifts or []) + [0.0] * n_switch
        for j in range(self.events_count):
            self.P.ev_shift[j] = 0.0
        for i in range(n_switch):
            self.P.ev_shift[self.events_count - n_switch + i] = float(values[i])

    def solve(self, t0: float, t1: float, y0: np.ndarray, shifts: list[float] | None = None) -> SimpleNamespace:
        """Integrate from ``t0`` to ``t1`` until the first event: a ``solve_ivp``-like result (with ``sol``).

        Parameters
        ----------
        t0, t1 : float
            Start and end of the segment [s].
        y0 : ndarray
            Initial integrator state.
        shifts : list of float, optional
            The shifts of the policy's switches.

        Returns
        -------
        types.SimpleNamespace
            ``status`` (0 finished, 1 event, -1 step failure), ``t``, ``y``, ``t_events``, ``y_events``,
            ``sol`` (a :class:`DenseSteps`) and ``message``, as :func:`scipy.integrate.solve_ivp`.

        Raises
        ------
        ValueError, RuntimeError
            brentq failed on an event (its sign or a NaN; no convergence), as SciPy raises.
        """
        self._set_shifts(shifts)
        self._y[:] = y0
        capacity = None
        while True:
            O, a, have = self._output(capacity)
            status = self.lib.dll.sim_solve(ctypes.byref(self.P), float(t0), float(t1), self._y_address,
                                            ctypes.byref(O))
            if status != -2:
                break
            capacity = 8 * have
        m, k, n = O.n_points, O.n_steps, self.n
        # the results out of the shared buffers, into one block (one address to look up)
        block = np.empty(m * (n + 1) + k * (2 + NPOW * n))
        parts, offsets, at = [], [], 0
        for size, shape, src in ((m, (m,), a["ts"]), (m * n, (m, n), a["ys"]), (k, (k,), a["t0"]),
                                 (k, (k,), a["t1"]), (k * NPOW * n, (k, NPOW, n), a["F"])):
            part = block[at:at + size].reshape(shape)
            part[...] = src[:shape[0]]
            parts.append(part)
            offsets.append(at)
            at += size
        ts, ys, step_t0, step_t1, F = parts
        if status < 0:
            if status == -1:
                return SimpleNamespace(status=-1, t=ts, y=ys.T, message=_MESSAGES[-1], t_events=None, y_events=None,
                                       sol=None)
            raise (RuntimeError if status == -4 else ValueError)(_MESSAGES.get(status, f"error {status}"))
        t_events, y_events = list(self._no_events[0]), list(self._no_events[1])
        if status == 1:
            t_events[O.event] = np.array([O.t_event])
            y_events[O.event] = a["y_event"].copy()[None, :]
        base = _ptr(block)
        sol = DenseSteps(ts, ys, step_t0, step_t1, F, self.lib.dll, tuple(base + 8 * o for o in offsets))
        return SimpleNamespace(status=status, t=ts, y=ys.T, t_events=t_events, y_events=y_events, sol=sol,
                               message="")
