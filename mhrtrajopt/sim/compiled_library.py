"""The compiled simulator's library: CasADi-generated model code and ``dop853.c`` built once, cached, loaded.

:func:`library` generates the C code of a model's simulator Functions
(:mod:`mhrtrajopt.sim.kernels`), appends the integrator (``dop853.c`` with
SciPy's DOP853 tableau written in), compiles it with the system C compiler
into a shared library in the cache directory (keyed by a hash of the source,
the tableau, the compiler and the flags) and loads it with :mod:`ctypes`;
:func:`numpy_blas` finds NumPy's own BLAS functions for the integrator's sums;
:func:`thread_buffers` and :func:`scratch` hold the calls' buffers. The C
structures here are ``dop853.c``'s. :mod:`mhrtrajopt.sim.compiled` runs the
phases on it.
"""

from __future__ import annotations

import contextlib
import ctypes
import functools
import hashlib
import os
import shutil
import subprocess
import tempfile
import threading
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

import casadi as ca
import numpy as np

from mhrtrajopt.model.protocol import HopModel
from mhrtrajopt.sim.kernels import _compiled

__all__ = ["library", "Library", "CACHE_ENV", "cache_dir", "numpy_blas", "scratch", "thread_buffers"]

#: Environment variable: the cache directory of the compiled libraries, or ``off``/``0`` to disable them.
CACHE_ENV = "MHRTRAJOPT_SIM_CACHE"
_FLAGS = ("-O2", "-fPIC", "-shared", "-ffp-contract=off", "-fno-fast-math")
_MAXN, _MAXE, _MAXROWS, _MAXARG = 64, 16, 64, 64
NPOW = 7  # dop853_coefficients.INTERPOLATOR_POWER
_SOURCE = Path(__file__).with_name("dop853.c")
_FB_N = 20  # dop853.c's FB_N: the numbers of a cascade law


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


def _key(fns: list[ca.Function], compiler: tuple[str, str]) -> str:
    """The cache key of a library: its Functions (their serialisation, which fixes the generated code for one
    CasADi version: 3 ms where generating the code takes 10), the CasADi version, the integrator template,
    this module (which writes the source), SciPy's DOP853 tableau (the text of its module, read without
    importing :mod:`scipy.integrate`), the compiler and the flags."""
    # this module's own text too: it generates the code and writes the tableau and the substitutions into the source
    text = "\n".join([*(f.serialize() for f in fns), ca.__version__, _SOURCE.read_text(), Path(__file__).read_text(),
                      _tableau_text(), *compiler, " ".join(_FLAGS)])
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
    """``(path, identity)`` of the first C compiler (``$CC``, else ``cc``, else ``gcc``) that runs, or None.

    The identity (the resolved file's path, size and modification time) stands for the compiler in the
    cache key: another compiler, or this one upgraded, is another file or a changed one. Whether a file runs
    (``--version`` exits 0; one that does not is skipped, as a broken ``cc`` for ``gcc``) is checked once per
    file and remembered in the cache directory, so later processes only ``stat`` it (a process start saved
    in every process that simulates: 2-5 ms).
    """
    names = [os.environ["CC"]] if os.environ.get("CC") else ["cc", "gcc"]
    for name in names:
        path = shutil.which(name)
        if path is None:
            continue
        real = os.path.realpath(path)
        try:
            st = os.stat(real)
        except OSError:
            continue
        identity = f"{real} {st.st_size} {st.st_mtime_ns}"
        if _passes("cc", identity, lambda: _runs(path)):
            return path, identity
    return None


def _runs(compiler: str) -> bool:
    """Whether ``compiler --version`` exits 0."""
    try:
        return subprocess.run([compiler, "--version"], capture_output=True, text=True, timeout=30).returncode == 0
    except (OSError, subprocess.SubprocessError):
        return False


def _passes(kind: str, ident: str | None, check: Callable[[], bool]) -> bool:
    """Whether ``check()`` passes for the file ``ident`` names, run once per file: a pass is remembered in the
    cache directory (a marker named by ``kind`` and ``ident``), and later processes only look for it.

    ``ident`` must change whenever the answer may (the file's path, size and time, versions); None (the file
    could not be read) runs the check without a marker.
    """
    marker = None if ident is None else _marker(kind, ident)
    if marker is not None and marker.is_file():
        return True
    if not check():
        return False
    _write_marker(marker, ident or "")
    return True


def _marker(kind: str, ident: str) -> Path | None:
    """The cache file that records a check of ``ident`` passed (None: the cache is disabled)."""
    directory = cache_dir()
    return None if directory is None else directory / f"{kind}-{hashlib.sha256(ident.encode()).hexdigest()[:24]}.ok"


def _write_marker(marker: Path | None, text: str) -> None:
    """Write ``marker`` atomically (nothing when None; a read-only cache: the next process checks again)."""
    if marker is None:
        return
    try:
        marker.parent.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile("w", dir=marker.parent, prefix=f".{marker.stem}-", delete=False) as fh:
            fh.write(text + "\n")
        os.replace(fh.name, marker)
    except OSError:
        with contextlib.suppress(OSError, NameError):
            os.unlink(fh.name)


@functools.cache
def numpy_blas() -> tuple[int, int, int, int] | None:
    """Addresses of NumPy's own ``cblas_dgemv``, ``cblas_dgemm``, ``cblas_ddot`` and whether they take 64-bit ints.

    The compiled integrator calls them with the arguments ``numpy.dot`` passes, so its sums are NumPy's to the
    last bit (see ``dop853.c``). Found in the OpenBLAS that NumPy's wheels bundle (``numpy.libs``) and checked
    bit for bit against ``numpy.dot`` (once per file and NumPy version: the verdict is kept in the cache
    directory); None when not found (plain C loops are used then).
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
                if _passes("blas", _blas_ident(path, names), lambda: _blas_matches_numpy(funcs, bool(ilp64))):
                    return (*(ctypes.cast(f, ctypes.c_void_p).value for f in funcs), ilp64)
    return None


def _blas_ident(path: str, names: list[str]) -> str | None:
    """What a BLAS check's verdict depends on: the file (path, size, time), NumPy's version, the functions."""
    try:
        st = os.stat(path)
    except OSError:
        return None
    return "\n".join([os.path.realpath(path), str(st.st_size), str(st.st_mtime_ns), np.__version__, *names])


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
        target = directory / f"sim-{_key(fns, compiler)}.so"
        if not target.exists():
            _build(_source(_generated(model)), target, compiler[0])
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
