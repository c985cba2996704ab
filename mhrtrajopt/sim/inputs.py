"""What a simulation is given: the integrator options, the apex state a hop starts from, the violation kinds.

Re-exported by :mod:`mhrtrajopt.sim.simulator`, which runs the hops.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass
from typing import Literal

import numpy as np

from mhrtrajopt.errors import MhrError

__all__ = ["Violation", "SimulationOptions", "ApexState", "PolicyError"]


class PolicyError(MhrError):
    """A thrust policy returned a command the simulator cannot use (a policy bug, not bad input).

    Raised at once, naming the phase, the time and the command; the command
    line reports it with exit status 1.
    """


class Violation(str, enum.Enum):
    """Ways a hop can leave the model's assumptions (all are reported)."""

    EARLY_FOOT_LIFTOFF = "early_foot_liftoff"
    SLIP = "slip"
    TOUCHDOWN_SLIP = "touchdown_slip"
    STROKE_LIMIT = "stroke_limit"
    GROUND_CONTACT_IN_FLIGHT = "ground_contact_in_flight"
    TIPPED_OVER = "tipped_over"
    NO_TOUCHDOWN = "no_touchdown"
    NO_LIFTOFF = "no_liftoff"
    NO_REBOUND = "no_rebound"


#: violations after which the model cannot go on (always end the simulation)
_ALWAYS_TERMINAL = {
    Violation.EARLY_FOOT_LIFTOFF,
    Violation.GROUND_CONTACT_IN_FLIGHT,
    Violation.TIPPED_OVER,
    Violation.NO_TOUCHDOWN,
    Violation.NO_LIFTOFF,
    Violation.NO_REBOUND,
}

IntegratorMethod = Literal["DOP853", "RK45", "Radau", "LSODA", "BDF"]
_METHODS = ("DOP853", "RK45", "Radau", "LSODA", "BDF")
IntegratorPath = Literal["auto", "compiled", "scipy"]
_INTEGRATORS = ("auto", "compiled", "scipy")


@dataclass(frozen=True)
class SimulationOptions:
    """Integrator and reporting options.

    Parameters
    ----------
    rtol, atol : float
        Integrator tolerances [-], [state units].
    method : {"DOP853", "RK45", "Radau", "LSODA", "BDF"}
        SciPy integrator.
    output_dt : float
        Spacing of the stored time series [s]; every phase stores at least
        ``min_samples`` points.
    min_samples : int
        Fewest stored samples per phase.
    max_phase_time : float or None
        A fixed time limit for every phase [s]: a phase that lasts longer is
        reported as never ending. ``inf`` or ``None`` (the default, stored as
        ``inf``) derives each phase's limit from the robot and the state at the
        phase start (:mod:`mhrtrajopt.sim.limits`: four times the estimated
        fall, rebound or stance time, at least 10 s).
    stop_on_violation : bool
        End the simulation at the first violation (default) or record slip and
        stroke violations and go on.
    store_time_series : bool
        Keep the per-phase time series (turn off in large sweeps).
    max_samples : int
        Most stored samples per phase: a phase longer than
        ``max_samples * output_dt`` (100 s by default) is stored at a coarser
        uniform spacing, so a long drop cannot fill the memory.
    series_hops : int or None
        Keep the time series of the first ``series_hops`` hops only (None: of
        every hop); later hops keep each phase's end points (the path checks
        still use every sample). Bounds the memory of long runs: a dense hop
        holds about 0.1 MB per second simulated at ``output_dt = 1 ms``.
    integrator : {"auto", "compiled", "scipy"}
        Who integrates the phases. ``"scipy"``: :func:`scipy.integrate.solve_ivp`
        (the reference). ``"compiled"``: the same DOP853 and event location in
        C on CasADi-generated model code (:mod:`mhrtrajopt.sim.compiled`; the
        results agree with SciPy's, usually to the last bit), for ``method =
        "DOP853"`` and the strategies C0-C3, a played-back schedule or a sampled policy that declares its
        held command (``held_command()``, as the control package's digital controller); an error otherwise
        or without a C compiler. ``"auto"``: compiled where possible, else SciPy (a one-time
        :class:`SimulationWarning` when no compiler works, or NumPy's BLAS is
        not found). The path that ran is in ``SimulationResult.inputs["integrator"]``
        (``"compiled+scipy"`` when some phases fell back).
    """

    rtol: float = 1e-10
    atol: float = 1e-10
    method: IntegratorMethod = "DOP853"
    output_dt: float = 1e-3
    min_samples: int = 101
    max_phase_time: float | None = math.inf
    stop_on_violation: bool = True
    store_time_series: bool = True
    series_hops: int | None = None
    max_samples: int = 100_001
    integrator: IntegratorPath = "auto"

    def __post_init__(self) -> None:
        if self.method not in _METHODS:
            raise ValueError(f"SimulationOptions.method = {self.method!r}; valid: {', '.join(_METHODS)}")
        if self.integrator not in _INTEGRATORS:
            raise ValueError(f"SimulationOptions.integrator = {self.integrator!r}; valid: {', '.join(_INTEGRATORS)}")
        if self.max_phase_time is None:
            object.__setattr__(self, "max_phase_time", math.inf)
        for name in ("rtol", "atol", "output_dt", "max_phase_time"):
            if not getattr(self, name) > 0:
                raise ValueError(f"SimulationOptions.{name} = {getattr(self, name)!r} must be > 0")
        if self.min_samples < 2:
            raise ValueError(f"SimulationOptions.min_samples = {self.min_samples!r} must be >= 2")
        if self.max_samples < self.min_samples:
            raise ValueError(f"SimulationOptions.max_samples = {self.max_samples!r} must be >= min_samples = "
                             f"{self.min_samples!r}")
        if self.series_hops is not None and (isinstance(self.series_hops, bool) or not isinstance(
                self.series_hops, (int, np.integer)) or self.series_hops < 0):
            raise ValueError(f"SimulationOptions.series_hops = {self.series_hops!r} must be None or an integer >= 0")

    def phase_time_limit(self, derived: float) -> float:
        """The time limit of a phase whose derived limit is ``derived`` [s]: ``max_phase_time`` if finite.

        Parameters
        ----------
        derived : float
            The limit derived from the robot and the phase-start state [s].

        Returns
        -------
        float
            The limit [s].
        """
        return self.max_phase_time if math.isfinite(self.max_phase_time) else derived


@dataclass(frozen=True)
class ApexState:
    """Flight state at an apex (start of a hop) and the actual actuator forces.

    ``z``: the model's flight state (for the hopper and the SLIP
    ``[x, y, theta, vx, vy, omega]`` [m, m, rad, m/s, m/s, rad/s]);
    ``thrust``: the actual actuator forces (the hopper's ``(F12, F34)``) [N].
    """

    z: tuple[float, ...]
    thrust: tuple[float, ...]
