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
from dataclasses import dataclass
from typing import Callable, Protocol

import casadi as ca
import numpy as np

from mhrtrajopt.options import parse_choice

__all__ = ["TranscriptionMethod", "Transcription", "Trapezoidal", "HermiteSimpson", "Radau", "PhaseGrid",
           "make_transcription"]


class TranscriptionMethod(str, enum.Enum):
    """Names of the transcriptions (used in problem files)."""

    TRAPEZOIDAL = "trapezoidal"
    HERMITE_SIMPSON = "hermite-simpson"
    RADAU = "radau"

    @classmethod
    def parse(cls, value: "str | TranscriptionMethod") -> "TranscriptionMethod":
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


#: A function ``(name, rows, cols) -> SX`` that declares decision variables.
VarFactory = Callable[[str, int, int], ca.SX]
#: Dynamics evaluated on many points at once: ``(X [nx x K], U [nu x K]) -> Xdot [nx x K]``.
MappedDynamics = Callable[[ca.SX, ca.SX], ca.SX]


class Transcription(Protocol):
    """What every transcription provides."""

    intervals: int

    def discretise(self, new_var: VarFactory, name: str, nx: int, nu: int, T: ca.SX,
                   f: MappedDynamics) -> PhaseGrid:
        ...

    def points(self, intervals: int | None = None) -> int:
        ...

    def describe(self) -> dict:
        ...


def _check_intervals(n: int) -> int:
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 2:
        raise ValueError(f"intervals = {n!r} is not allowed: a phase needs an integer number of intervals >= 2")
    return int(n)


@dataclass(frozen=True)
class Trapezoidal:
    """Trapezoidal collocation on ``intervals`` equal intervals."""

    intervals: int = 20

    def __post_init__(self) -> None:
        object.__setattr__(self, "intervals", _check_intervals(self.intervals))

    def discretise(self, new_var, name, nx, nu, T, f) -> PhaseGrid:
        N = self.intervals
        h = 1.0 / N
        X = new_var(f"{name}.x", nx, N + 1)
        U = new_var(f"{name}.u", nu, N + 1)
        F = f(X, U)
        a, b = list(range(N)), list(range(1, N + 1))
        defects = X[:, b] - X[:, a] - 0.5 * h * T * (F[:, a] + F[:, b])
        w = np.full(N + 1, h)
        w[0] = w[-1] = 0.5 * h
        tau = np.linspace(0.0, 1.0, N + 1)
        return PhaseGrid(X=X, U=U, tau=tau, weights=w, defects=ca.vec(defects), u_vars=U, u_tau=tau,
                         eval_cols=np.arange(N + 1))

    def points(self, intervals: int | None = None) -> int:
        """State points of a phase on ``intervals`` (default: this transcription's) [-]."""
        return (self.intervals if intervals is None else intervals) + 1

    def describe(self) -> dict:
        return {"method": TranscriptionMethod.TRAPEZOIDAL.value, "intervals": self.intervals}


@dataclass(frozen=True)
class HermiteSimpson:
    """Separated Hermite-Simpson collocation (midpoint states and controls are variables)."""

    intervals: int = 20

    def __post_init__(self) -> None:
        object.__setattr__(self, "intervals", _check_intervals(self.intervals))

    def discretise(self, new_var, name, nx, nu, T, f) -> PhaseGrid:
        N = self.intervals
        h = 1.0 / N
        X = new_var(f"{name}.x", nx, 2 * N + 1)  # knots at even columns, midpoints at odd
        U = new_var(f"{name}.u", nu, 2 * N + 1)
        F = f(X, U)
        # explicit column lists: CasADi slices with negative stops misbehave on single-row matrices
        ik, im, ik1 = list(range(0, 2 * N, 2)), list(range(1, 2 * N, 2)), list(range(2, 2 * N + 1, 2))
        xk, xm, xk1 = X[:, ik], X[:, im], X[:, ik1]
        fk, fm, fk1 = F[:, ik], F[:, im], F[:, ik1]
        mid = xm - 0.5 * (xk + xk1) - h * T * (fk - fk1) / 8
        simpson = xk1 - xk - h * T * (fk + 4 * fm + fk1) / 6
        defects = ca.vertcat(ca.vec(mid), ca.vec(simpson))
        w = np.zeros(2 * N + 1)
        w[0:-1:2] += h / 6
        w[2::2] += h / 6
        w[1::2] += 4 * h / 6
        tau = np.linspace(0.0, 1.0, 2 * N + 1)
        return PhaseGrid(X=X, U=U, tau=tau, weights=w, defects=defects, u_vars=U, u_tau=tau,
                         eval_cols=np.arange(2 * N + 1))

    def points(self, intervals: int | None = None) -> int:
        """State points of a phase on ``intervals`` (knots and midpoints) [-]."""
        return 2 * (self.intervals if intervals is None else intervals) + 1

    def describe(self) -> dict:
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
        N, d = self.intervals, self.degree
        h = 1.0 / N
        taus, C, B = self._coefficients()
        X = new_var(f"{name}.x", nx, N * d + 1)  # column 0 = phase start, then d points per interval
        Uc = new_var(f"{name}.u", nu, N * d)  # controls at the collocation points
        Fc = f(X[:, 1:], Uc)
        defects = []
        for k in range(N):
            cols = [0 if k == 0 else k * d] + [k * d + j for j in range(1, d + 1)]
            Xk = X[:, cols]
            for j in range(1, d + 1):
                deriv = sum(C[r, j] * Xk[:, r] for r in range(d + 1))
                defects.append(deriv - h * T * Fc[:, k * d + j - 1])
        # the phase start uses the first collocation control (controls live on the collocation points)
        U = ca.horzcat(Uc[:, 0], Uc)
        w = np.zeros(N * d + 1)
        tau = np.zeros(N * d + 1)
        for k in range(N):
            for j in range(1, d + 1):
                w[k * d + j] = h * B[j]
                tau[k * d + j] = (k + taus[j]) * h
        u_tau = tau[1:]
        return PhaseGrid(X=X, U=U, tau=tau, weights=w, defects=ca.vertcat(*defects), u_vars=Uc, u_tau=u_tau,
                         eval_cols=np.arange(1, N * d + 1))

    def points(self, intervals: int | None = None) -> int:
        """State points of a phase on ``intervals`` (phase start and collocation points) [-]."""
        return (self.intervals if intervals is None else intervals) * self.degree + 1

    def describe(self) -> dict:
        return {"method": TranscriptionMethod.RADAU.value, "intervals": self.intervals, "degree": self.degree}


def make_transcription(method: str | TranscriptionMethod, intervals: int, degree: int = 3) -> Transcription:
    """A transcription by name."""
    m = TranscriptionMethod.parse(method)
    if m is TranscriptionMethod.TRAPEZOIDAL:
        return Trapezoidal(intervals)
    if m is TranscriptionMethod.HERMITE_SIMPSON:
        return HermiteSimpson(intervals)
    return Radau(intervals, degree)
