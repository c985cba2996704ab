"""Direct-collocation transcriptions of one phase, as interchangeable objects.

A transcription turns a phase ``dx/dt = f(x, u)`` of free duration ``T`` on
``N`` intervals into NLP variables and defect constraints, in normalised
time ``tau = t / T`` in ``[0, 1]``. Three are offered:

* :class:`Trapezoidal`: states and controls at the knots, trapezoidal defects;
* :class:`HermiteSimpson` (default): the separated form, with midpoint states
  and controls as variables (compact derivatives, see ``docs`` on speed);
* :class:`Radau`: Legendre-Gauss-Radau collocation of a chosen degree, states
  at the interval starts and collocation points, controls at the collocation
  points.

Each returns a :class:`PhaseGrid` that knows its points' normalised times,
the quadrature weights of an integral over the phase and how to interpolate
a solution between points.
"""

from __future__ import annotations

import enum
import functools
from dataclasses import dataclass
from typing import Callable, Protocol

import casadi as ca
import numpy as np

from mhrtrajopt.options import parse_choice
from mhrtrajopt.piecewise import PPoly, cubic_hermite

__all__ = ["TranscriptionMethod", "Transcription", "Trapezoidal", "HermiteSimpson", "Radau", "PhaseGrid",
           "LinearDefects",
           "make_transcription", "interpolate"]


class TranscriptionMethod(str, enum.Enum):
    """Names of the transcriptions (used in problem files)."""

    TRAPEZOIDAL = "trapezoidal"
    HERMITE_SIMPSON = "hermite-simpson"
    RADAU = "radau"

    @classmethod
    def parse(cls, value: "str | TranscriptionMethod") -> "TranscriptionMethod":
        """The method named ``value`` (any case); an error lists the valid names.

        Parameters
        ----------
        value : str or TranscriptionMethod
            ``"trapezoidal"``, ``"hermite-simpson"`` or ``"radau"``.

        Returns
        -------
        TranscriptionMethod

        Raises
        ------
        InvalidInput
            ``value`` names no method.
        """
        return parse_choice(cls, value, "unknown transcription", "valid", lambda v: str(v).lower())


@dataclass(frozen=True)
class PhaseGrid:
    """The discretised phase.

    Attributes
    ----------
    X : casadi.SX
        State at every point, ``nx x K`` (first column = phase start,
        last = phase end).
    U : casadi.SX
        Control at every point, ``nu x K`` (a Radau interval start carries the
        control of the point before; the phase start carries the first
        collocation point's control, see ``control_at_start``).
    tau : numpy.ndarray
        Normalised time of each point, ``K``.
    weights : numpy.ndarray
        Quadrature weights on ``[0, 1]``: ``integral g dt = T * weights @ g(points)``.
    defects : casadi.SX
        Collocation constraints (all ``= 0``).
    u_vars : casadi.SX
        The control decision variables (for bounds and rate penalties).
    """

    X: ca.SX
    U: ca.SX
    tau: np.ndarray
    weights: np.ndarray
    defects: ca.SX
    u_vars: ca.SX
    u_tau: np.ndarray
    #: columns of ``X``/``U`` at which the dynamics were evaluated (path constraints apply there)
    eval_cols: np.ndarray
    #: for every column of ``X``, the column of ``u_vars`` that acts there (``U = u_vars[:, control_index]``)
    control_index: np.ndarray
    #: the defects as ``A vec(X) + T B vec(F)`` (``F``: the dynamics at ``eval_cols``), see :class:`LinearDefects`
    linear_defects: "LinearDefects | None" = None


def _sparse_matrix(n_rows: int, n_cols: int, rows: np.ndarray, cols: np.ndarray, values: np.ndarray) -> ca.DM:
    """A sparse CasADi matrix from triplets (duplicates summed)."""
    sp, where = ca.Sparsity.triplet(n_rows, n_cols, rows.tolist(), cols.tolist(), True)
    nz = np.zeros(sp.nnz())
    np.add.at(nz, np.asarray(where, dtype=int), values)
    return ca.DM(sp, nz)


@dataclass(frozen=True)
class LinearDefects:
    """A phase's defects ``A vec(X) + T B vec(F)``: linear in the states and in ``T`` times the dynamics.

    ``X`` is the grid's ``nx x K`` state matrix and ``F`` the ``nx x len(eval_cols)`` dynamics at the
    evaluated columns; ``vec`` stacks columns. Every transcription here has this form, and builds its
    defects from it (:meth:`apply`), so this is their one definition; the assembled derivatives
    (:mod:`mhrtrajopt.ocp.derivatives`) read the two matrices.

    Attributes
    ----------
    n_rows : int
        Number of defect rows.
    A : tuple of numpy.ndarray
        ``(rows, cols, values)`` of ``A`` (columns index ``vec(X)``).
    B : tuple of numpy.ndarray
        ``(rows, cols, values)`` of ``B`` (columns index ``vec(F)``).
    n_x, n_f : int
        Lengths of ``vec(X)`` and ``vec(F)``.
    """

    n_rows: int
    A: tuple[np.ndarray, np.ndarray, np.ndarray]
    B: tuple[np.ndarray, np.ndarray, np.ndarray]
    n_x: int
    n_f: int

    @classmethod
    def per_state(cls, nx: int, n_rows: int, A: list[tuple[int, int, float]], B: list[tuple[int, int, float]],
                  n_cols: int, n_f_cols: int) -> "LinearDefects":
        """The defects of ``nx`` states from one state's pattern (the same for each state).

        Parameters
        ----------
        nx : int
            Number of states.
        n_rows : int
            Defect rows per state.
        A, B : list of (row, column, value)
            One state's entries: ``row`` a defect, ``column`` a grid column of ``X`` (``A``) or of ``F``
            (``B``). Row ``r`` of state ``i`` becomes row ``r nx + i``, column ``c`` becomes ``c nx + i``.
        n_cols, n_f_cols : int
            Columns of ``X`` and of ``F``.

        Returns
        -------
        LinearDefects
        """
        def expand(entries):
            r, c, v = (np.asarray(a) for a in zip(*entries))
            i = np.arange(nx)
            return ((r[:, None] * nx + i).ravel(), (c[:, None] * nx + i).ravel(),
                    np.repeat(v.astype(float), nx))
        return cls(n_rows * nx, expand(A), expand(B), n_cols * nx, n_f_cols * nx)

    @functools.cached_property
    def A_matrix(self) -> ca.DM:
        """``A`` as a sparse CasADi matrix (``n_rows x n_x``)."""
        return _sparse_matrix(self.n_rows, self.n_x, *self.A)

    @functools.cached_property
    def B_matrix(self) -> ca.DM:
        """``B`` as a sparse CasADi matrix (``n_rows x n_f``)."""
        return _sparse_matrix(self.n_rows, self.n_f, *self.B)

    def apply(self, X: ca.SX, T: ca.SX, F: ca.SX) -> ca.SX:
        """The defect expressions ``A vec(X) + T B vec(F)``.

        Parameters
        ----------
        X : casadi.SX
            The state matrix (``nx x K``).
        T : casadi.SX
            The phase duration [s].
        F : casadi.SX
            The dynamics at the evaluated columns.

        Returns
        -------
        casadi.SX
            ``n_rows`` defects.
        """
        return ca.mtimes(self.A_matrix, ca.vec(X)) + T * ca.mtimes(self.B_matrix, ca.vec(F))


#: A function ``(name, rows, cols) -> SX`` that declares decision variables.
VarFactory = Callable[[str, int, int], ca.SX]
#: Dynamics evaluated on many points at once: ``(X [nx x K], U [nu x K]) -> Xdot [nx x K]``.
MappedDynamics = Callable[[ca.SX, ca.SX], ca.SX]


class Transcription(Protocol):
    """What every transcription provides (a fourth transcription is one class with these members).

    Attributes
    ----------
    intervals : int
        Number of intervals of the phase.
    default_intervals : dict
        Intervals per phase name when a problem gives none (chosen by measurement for the method).
    """

    intervals: int
    default_intervals: dict

    def discretise(self, new_var: VarFactory, name: str, nx: int, nu: int, T: ca.SX,
                   f: MappedDynamics) -> PhaseGrid:
        """Declare the phase's variables and return its grid with the defect constraints.

        Parameters
        ----------
        new_var : VarFactory
            ``(name, rows, cols) -> SX``: declares decision variables.
        name : str
            Prefix of the variables' names (the phase's, e.g. ``"h0.drop"``).
        nx : int
            Number of states.
        nu : int
            Number of controls.
        T : casadi.SX
            The phase duration [s] (a decision variable).
        f : MappedDynamics
            ``(X [nx x K], U [nu x K]) -> Xdot [nx x K]``: the dynamics on many points at once.

        Returns
        -------
        PhaseGrid
        """
        ...

    def state_interpolant(self, tau: np.ndarray, X: np.ndarray, dX: np.ndarray) -> PPoly:
        """The state between the points: the transcription's own piecewise polynomial.

        ``tau`` [-] and ``X`` (``nx x K``) are the grid's points and values, ``dX`` the
        derivative ``dX/dtau`` at the points (``T`` times the dynamics). The result, called
        on normalised times, returns one row per time and one column per state.

        Parameters
        ----------
        tau : numpy.ndarray
            Normalised times of the grid's points [-], ``K``.
        X : numpy.ndarray
            The state at the points, ``nx x K``.
        dX : numpy.ndarray
            The derivative ``dX/dtau`` at the points (``T`` times the dynamics).

        Returns
        -------
        mhrtrajopt.piecewise.PPoly
            Called on normalised times, returns one row per time and one column per state.
        """
        ...

    def control_interpolant(self, u_tau: np.ndarray, U: np.ndarray) -> PPoly:
        """The control between its points (``U`` is ``nu x len(u_tau)``), as :meth:`state_interpolant`.

        Parameters
        ----------
        u_tau : numpy.ndarray
            Normalised times of the control points [-].
        U : numpy.ndarray
            The control at those points, ``nu x len(u_tau)``.

        Returns
        -------
        mhrtrajopt.piecewise.PPoly
            Called on normalised times, returns one row per time and one column per control.
        """
        ...

    def points(self, intervals: int | None = None) -> int:
        """State points of a phase on ``intervals`` (default: this transcription's) [-].

        Parameters
        ----------
        intervals : int, optional
            Number of intervals (default: this transcription's).

        Returns
        -------
        int
        """
        ...

    def describe(self) -> dict:
        """The method and its settings (problem structure, result files)."""
        ...


def _check_intervals(n: int) -> int:
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 2:
        raise ValueError(f"intervals = {n!r} is not allowed: a phase needs an integer number of intervals >= 2")
    return int(n)


def _piecewise(edges: np.ndarray, pieces: list[tuple[np.ndarray, np.ndarray]]) -> PPoly:
    """A PPoly whose piece ``k`` on ``[edges[k], edges[k+1]]`` interpolates ``pieces[k] = (nodes, values)``.

    ``values`` is ``n x len(nodes)``; each piece is the polynomial of degree ``len(nodes) - 1``
    through its nodes (all pieces of one PPoly have the same number of nodes).
    """
    deg = pieces[0][0].size - 1
    local = np.stack([nodes for nodes, _ in pieces]) - np.asarray(edges[:len(pieces)])[:, None]
    V = np.ones(local.shape + (deg + 1,))  # per piece np.vander (its running products): highest power first
    if deg > 0:
        V[..., :-1] = local[..., None]
        np.multiply.accumulate(V[..., -2::-1], axis=-1, out=V[..., -2::-1])
    values = np.stack([v.T for _, v in pieces])  # (pieces, nodes, n)
    # one batched solve: LAPACK's gesv on each piece, the same arithmetic as a solve per piece
    return PPoly(np.linalg.solve(V, values).transpose(1, 0, 2), edges)


def interpolate(interpolant: PPoly, query) -> np.ndarray:
    """Values of an interpolant at normalised times, one row per component (``n x len(query)``).

    Parameters
    ----------
    interpolant : mhrtrajopt.piecewise.PPoly
        A state or control interpolant of a transcription.
    query : float or array_like
        Normalised times [-].

    Returns
    -------
    numpy.ndarray
    """
    return np.atleast_2d(interpolant(np.atleast_1d(np.asarray(query, dtype=float)))).T


@dataclass(frozen=True)
class Trapezoidal:
    """Trapezoidal collocation on ``intervals`` equal intervals."""

    intervals: int = 20

    def __post_init__(self) -> None:
        object.__setattr__(self, "intervals", _check_intervals(self.intervals))

    def discretise(self, new_var, name, nx, nu, T, f) -> PhaseGrid:
        """Trapezoidal defects ``X[k+1] - X[k] = h T (f[k] + f[k+1]) / 2`` on equal intervals.

        Parameters
        ----------
        new_var : VarFactory
            ``(name, rows, cols) -> SX``: declares decision variables.
        name : str
            Prefix of the variables' names (the phase's, e.g. ``"h0.drop"``).
        nx : int
            Number of states.
        nu : int
            Number of controls.
        T : casadi.SX
            The phase duration [s] (a decision variable).
        f : MappedDynamics
            ``(X [nx x K], U [nu x K]) -> Xdot [nx x K]``: the dynamics on many points at once.

        Returns
        -------
        PhaseGrid
        """
        N = self.intervals
        h = 1.0 / N
        X = new_var(f"{name}.x", nx, N + 1)
        U = new_var(f"{name}.u", nu, N + 1)
        F = f(X, U)
        # X[k+1] - X[k] - h T (F[k] + F[k+1]) / 2, interval k
        lin = LinearDefects.per_state(
            nx, N, [e for k in range(N) for e in ((k, k + 1, 1.0), (k, k, -1.0))],
            [e for k in range(N) for e in ((k, k, -0.5 * h), (k, k + 1, -0.5 * h))], N + 1, N + 1)
        w = np.full(N + 1, h)
        w[0] = w[-1] = 0.5 * h
        tau = np.linspace(0.0, 1.0, N + 1)
        return PhaseGrid(X=X, U=U, tau=tau, weights=w, defects=lin.apply(X, T, F), u_vars=U, u_tau=tau,
                         eval_cols=np.arange(N + 1), control_index=np.arange(N + 1), linear_defects=lin)

    #: measured: 20/15/20 intervals leave 3-20 mm apex error on R1 at 1-4 m (the method is second order);
    #: twice that keeps it near 2 mm at 2 m (R1 and the SLIP)
    default_intervals = {"drop": 40, "stance": 30, "rebound": 40}

    def state_interpolant(self, tau, X, dX) -> PPoly:
        """Quadratic on each interval: the integral of the linearly interpolated derivative.

        Parameters
        ----------
        tau : numpy.ndarray
            Normalised times of the grid's points [-], ``K``.
        X : numpy.ndarray
            The state at the points, ``nx x K``.
        dX : numpy.ndarray
            The derivative ``dX/dtau`` at the points (``T`` times the dynamics).

        Returns
        -------
        mhrtrajopt.piecewise.PPoly
            Called on normalised times, returns one row per time and one column per state.
        """
        h = np.diff(tau)
        c = np.stack([(dX[:, 1:] - dX[:, :-1]).T / (2 * h[:, None]), dX[:, :-1].T, X[:, :-1].T])
        return PPoly(c, tau)

    def control_interpolant(self, u_tau, U) -> PPoly:
        """Linear between the knots.

        Parameters
        ----------
        u_tau : numpy.ndarray
            Normalised times of the control points [-].
        U : numpy.ndarray
            The control at those points, ``nu x len(u_tau)``.

        Returns
        -------
        mhrtrajopt.piecewise.PPoly
            Called on normalised times, returns one row per time and one column per control.
        """
        h = np.diff(u_tau)
        return PPoly(np.stack([(U[:, 1:] - U[:, :-1]).T / h[:, None], U[:, :-1].T]), u_tau)

    def points(self, intervals: int | None = None) -> int:
        """State points of a phase on ``intervals`` (default: this transcription's) [-].

        Parameters
        ----------
        intervals : int, optional
            Number of intervals (default: this transcription's).

        Returns
        -------
        int
        """
        return (self.intervals if intervals is None else intervals) + 1

    def describe(self) -> dict:
        """The method and its settings (problem structure, result files)."""
        return {"method": TranscriptionMethod.TRAPEZOIDAL.value, "intervals": self.intervals}


@dataclass(frozen=True)
class HermiteSimpson:
    """Separated Hermite-Simpson collocation (midpoint states and controls are variables)."""

    intervals: int = 20

    def __post_init__(self) -> None:
        object.__setattr__(self, "intervals", _check_intervals(self.intervals))

    def discretise(self, new_var, name, nx, nu, T, f) -> PhaseGrid:
        """Separated Hermite-Simpson defects (midpoint and Simpson rows) on equal intervals.

        Parameters
        ----------
        new_var : VarFactory
            ``(name, rows, cols) -> SX``: declares decision variables.
        name : str
            Prefix of the variables' names (the phase's, e.g. ``"h0.drop"``).
        nx : int
            Number of states.
        nu : int
            Number of controls.
        T : casadi.SX
            The phase duration [s] (a decision variable).
        f : MappedDynamics
            ``(X [nx x K], U [nu x K]) -> Xdot [nx x K]``: the dynamics on many points at once.

        Returns
        -------
        PhaseGrid
        """
        N = self.intervals
        h = 1.0 / N
        X = new_var(f"{name}.x", nx, 2 * N + 1)  # knots at even columns, midpoints at odd
        U = new_var(f"{name}.u", nu, 2 * N + 1)
        F = f(X, U)
        # interval k (knots 2k, 2k + 2, midpoint 2k + 1), rows k: midpoint, rows N + k: Simpson
        #   x_m - (x_k + x_k1) / 2 - h T (f_k - f_k1) / 8
        #   x_k1 - x_k - h T (f_k + 4 f_m + f_k1) / 6
        A, B = [], []
        for k in range(N):
            a, m, b = 2 * k, 2 * k + 1, 2 * k + 2
            A += [(k, m, 1.0), (k, a, -0.5), (k, b, -0.5), (N + k, b, 1.0), (N + k, a, -1.0)]
            B += [(k, a, -h / 8), (k, b, h / 8), (N + k, a, -h / 6), (N + k, m, -4 * h / 6), (N + k, b, -h / 6)]
        lin = LinearDefects.per_state(nx, 2 * N, A, B, 2 * N + 1, 2 * N + 1)
        w = np.zeros(2 * N + 1)
        w[0:-1:2] += h / 6
        w[2::2] += h / 6
        w[1::2] += 4 * h / 6
        tau = np.linspace(0.0, 1.0, 2 * N + 1)
        return PhaseGrid(X=X, U=U, tau=tau, weights=w, defects=lin.apply(X, T, F), u_vars=U, u_tau=tau,
                         eval_cols=np.arange(2 * N + 1), control_index=np.arange(2 * N + 1), linear_defects=lin)

    default_intervals = {"drop": 20, "stance": 15, "rebound": 20}

    def state_interpolant(self, tau, X, dX) -> PPoly:
        """Cubic Hermite through every point (knots and midpoints) with its derivative.

        At a converged solution this is the interval's collocation cubic: the midpoint defect
        puts the midpoint on the knots' cubic and the Simpson defect gives it the cubic's slope.

        Parameters
        ----------
        tau : numpy.ndarray
            Normalised times of the grid's points [-], ``K``.
        X : numpy.ndarray
            The state at the points, ``nx x K``.
        dX : numpy.ndarray
            The derivative ``dX/dtau`` at the points (``T`` times the dynamics).

        Returns
        -------
        mhrtrajopt.piecewise.PPoly
            Called on normalised times, returns one row per time and one column per state.
        """
        return cubic_hermite(tau, X.T, dX.T)

    def control_interpolant(self, u_tau, U) -> PPoly:
        """Quadratic through knot, midpoint and knot on each interval.

        Parameters
        ----------
        u_tau : numpy.ndarray
            Normalised times of the control points [-].
        U : numpy.ndarray
            The control at those points, ``nu x len(u_tau)``.

        Returns
        -------
        mhrtrajopt.piecewise.PPoly
            Called on normalised times, returns one row per time and one column per control.
        """
        edges = u_tau[::2]
        return _piecewise(edges, [(u_tau[2 * k: 2 * k + 3], U[:, 2 * k: 2 * k + 3]) for k in range(edges.size - 1)])

    def points(self, intervals: int | None = None) -> int:
        """State points of a phase on ``intervals`` (knots and midpoints) [-].

        Parameters
        ----------
        intervals : int, optional
            Number of intervals (default: this transcription's).

        Returns
        -------
        int
        """
        return 2 * (self.intervals if intervals is None else intervals) + 1

    def describe(self) -> dict:
        """The method and its settings (problem structure, result files)."""
        return {"method": TranscriptionMethod.HERMITE_SIMPSON.value, "intervals": self.intervals}


@dataclass(frozen=True)
class Radau:
    """Legendre-Gauss-Radau (Radau IIA) collocation of ``degree`` points per interval."""

    intervals: int = 10
    degree: int = 3

    def __post_init__(self) -> None:
        object.__setattr__(self, "intervals", _check_intervals(self.intervals))
        if isinstance(self.degree, bool) or not isinstance(self.degree, (int, np.integer)) or not 1 <= self.degree <= 9:
            raise ValueError(f"degree = {self.degree!r} is not allowed: Radau degree is an integer in 1..9")

    def _coefficients(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        d = self.degree
        taus = np.append(0.0, ca.collocation_points(d, "radau"))
        C = np.zeros((d + 1, d + 1))  # C[r, j] = dL_r/dtau at tau_j
        B = np.zeros(d + 1)  # quadrature weights
        for r in range(d + 1):
            coeff = np.array([1.0])
            for s in range(d + 1):
                if s != r:
                    coeff = np.convolve(coeff, [1.0, -taus[s]]) / (taus[r] - taus[s])
            poly = np.poly1d(coeff)
            dpoly = np.polyder(poly)
            C[r] = [dpoly(t) for t in taus]
            ipoly = np.polyint(poly)
            B[r] = ipoly(1.0) - ipoly(0.0)
        return taus, C, B

    def discretise(self, new_var, name, nx, nu, T, f) -> PhaseGrid:
        """Radau IIA defects at the ``degree`` collocation points of each interval (controls on those points).

        Parameters
        ----------
        new_var : VarFactory
            ``(name, rows, cols) -> SX``: declares decision variables.
        name : str
            Prefix of the variables' names (the phase's, e.g. ``"h0.drop"``).
        nx : int
            Number of states.
        nu : int
            Number of controls.
        T : casadi.SX
            The phase duration [s] (a decision variable).
        f : MappedDynamics
            ``(X [nx x K], U [nu x K]) -> Xdot [nx x K]``: the dynamics on many points at once.

        Returns
        -------
        PhaseGrid
        """
        N, d = self.intervals, self.degree
        h = 1.0 / N
        taus, C, B = self._coefficients()
        X = new_var(f"{name}.x", nx, N * d + 1)  # column 0 = phase start, then d points per interval
        Uc = new_var(f"{name}.u", nu, N * d)  # controls at the collocation points
        Fc = f(X[:, 1:], Uc)
        # interval k, point j: sum_r C[r, j] X[k d + r] - h T F[k d + j - 1] (row k d + j - 1)
        a_entries, b_entries = [], []
        for k in range(N):
            for j in range(1, d + 1):
                row = k * d + j - 1
                a_entries += [(row, k * d + r, C[r, j]) for r in range(d + 1)]
                b_entries.append((row, row, -h))
        lin = LinearDefects.per_state(nx, N * d, a_entries, b_entries, N * d + 1, N * d)
        # the phase start uses the first collocation control (controls live on the collocation points)
        U = ca.horzcat(Uc[:, 0], Uc)
        w = np.zeros(N * d + 1)
        tau = np.zeros(N * d + 1)
        for k in range(N):
            for j in range(1, d + 1):
                w[k * d + j] = h * B[j]
                tau[k * d + j] = (k + taus[j]) * h
        u_tau = tau[1:]
        return PhaseGrid(X=X, U=U, tau=tau, weights=w, defects=lin.apply(X, T, Fc), u_vars=Uc, u_tau=u_tau,
                         eval_cols=np.arange(1, N * d + 1), control_index=np.r_[0, np.arange(N * d)],
                         linear_defects=lin)

    default_intervals = {"drop": 8, "stance": 6, "rebound": 8}

    def state_interpolant(self, tau, X, dX) -> PPoly:
        """The collocation polynomial of each interval (through its start and its ``degree`` points).

        Parameters
        ----------
        tau : numpy.ndarray
            Normalised times of the grid's points [-], ``K``.
        X : numpy.ndarray
            The state at the points, ``nx x K``.
        dX : numpy.ndarray
            Not used: the collocation polynomial is defined by the values.

        Returns
        -------
        mhrtrajopt.piecewise.PPoly
            Called on normalised times, returns one row per time and one column per state.
        """
        d = self.degree
        edges = tau[::d]
        return _piecewise(edges, [(tau[k * d: k * d + d + 1], X[:, k * d: k * d + d + 1])
                                  for k in range(edges.size - 1)])

    def control_interpolant(self, u_tau, U) -> PPoly:
        """The polynomial through the interval's collocation controls (degree ``degree - 1``).

        Parameters
        ----------
        u_tau : numpy.ndarray
            Normalised times of the control points [-].
        U : numpy.ndarray
            The control at those points, ``nu x len(u_tau)``.

        Returns
        -------
        mhrtrajopt.piecewise.PPoly
            Called on normalised times, returns one row per time and one column per control.
        """
        d = self.degree
        edges = np.r_[0.0, u_tau[d - 1::d]]
        return _piecewise(edges, [(u_tau[k * d: k * d + d], U[:, k * d: k * d + d]) for k in range(edges.size - 1)])

    def points(self, intervals: int | None = None) -> int:
        """State points of a phase on ``intervals`` (phase start and collocation points) [-].

        Parameters
        ----------
        intervals : int, optional
            Number of intervals (default: this transcription's).

        Returns
        -------
        int
        """
        return (self.intervals if intervals is None else intervals) * self.degree + 1

    def describe(self) -> dict:
        """The method and its settings (problem structure, result files)."""
        return {"method": TranscriptionMethod.RADAU.value, "intervals": self.intervals, "degree": self.degree}


def make_transcription(method: str | TranscriptionMethod, intervals: int, degree: int = 3) -> Transcription:
    """A transcription by name.

    Parameters
    ----------
    method : str or TranscriptionMethod
        ``"trapezoidal"``, ``"hermite-simpson"`` or ``"radau"``.
    intervals : int
        Number of intervals of a phase (>= 2).
    degree : int, optional
        Collocation points per interval (Radau only, 1 to 9).

    Returns
    -------
    Transcription

    Raises
    ------
    InvalidInput
        An unknown method.
    ValueError
        An invalid ``intervals`` or ``degree``.
    """
    m = TranscriptionMethod.parse(method)
    if m is TranscriptionMethod.TRAPEZOIDAL:
        return Trapezoidal(intervals)
    if m is TranscriptionMethod.HERMITE_SIMPSON:
        return HermiteSimpson(intervals)
    return Radau(intervals, degree)
