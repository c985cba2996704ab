"""Multi-phase direct collocation of hops: problems, transcriptions, solve, verification."""

from mhrtrajopt.ocp.constraints import Bound, Expression
from mhrtrajopt.ocp.objectives import Builtin, Lagrange, Mayer
from mhrtrajopt.ocp.problem import (HopProblem, MotorModel, Objective, ProblemKind, SolverSettings,
                                    VerificationTolerances, load_problem)
from mhrtrajopt.ocp.solution import OCPSolution
from mhrtrajopt.ocp.solve import HopOptimizer, IterationInfo, OCPFailure, VerificationFailed, solve
from mhrtrajopt.ocp.transcription import HermiteSimpson, Radau, Trapezoidal, TranscriptionMethod

__all__ = [
    "Bound", "Expression", "Builtin", "Mayer", "Lagrange", "IterationInfo",
    "HopProblem", "ProblemKind", "Objective", "MotorModel", "SolverSettings", "VerificationTolerances",
    "load_problem", "HopOptimizer", "OCPFailure", "VerificationFailed", "OCPSolution", "solve",
    "Trapezoidal", "HermiteSimpson", "Radau", "TranscriptionMethod",
]
