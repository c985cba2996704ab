"""Case kinds of the design maps: one steady-state or equilibrium find per case.

Each kind is a picklable callable for :func:`mhrtrajopt.sweep.engine.run_sweep`
(``kind(inputs) -> outputs``) with a stable ``kind`` name, ``params`` (the
settings shared by all cases, part of the cache key) and ``units``. Both
warm-start along their chunk of the sweep order from the previous case's
solution (``start_chunk`` resets, ``observe`` replays cached cases).

* :class:`CriticalTWRCase`: the least C1 rebound thrust that holds a height
  (0.25 m in the paper) for the robot scaled to ``(m_total, body_fraction)``
  (Fig. 2b of the paper);
* :class:`EquilibriumCase`: the stable C1 equilibrium height whose achieved
  mean rebound thrust ``alpha_r*`` is a given value (Fig. 2a);
* :class:`ClimbCase`: the hops a C1 strategy needs to climb between two heights.
"""

from __future__ import annotations

import math
from dataclasses import asdict
from typing import Any, Mapping

from mhrtrajopt.steady.hop_counts import hops_to_climb
from mhrtrajopt.studies.scaling import SCALING_RULE, scale_robot
from mhrtrajopt.steady.steady_state import HopFailedError, apex_map, equilibrium_height, find_steady_state
from mhrtrajopt.sweep.engine import CaseFailed, CaseInfeasible
from mhrtrajopt.errors import Unreachable
from mhrtrajopt.model.parameters import Robot
from mhrtrajopt.sim.simulator import SimulationOptions
from mhrtrajopt.sim.strategies import Criterion, make_strategy

__all__ = ["MAP_OPTIONS", "EQUILIBRIUM_OPTIONS", "CriticalTWRCase", "EquilibriumCase", "ClimbCase"]

#: Simulation options of the map sweeps: no stored time series and an
#: integrator tolerance of 1e-8 (the root finders resolve the free parameter
#: to 1e-6 relative, so the looser integration changes the results by about
#: 1e-8 and saves a quarter of the time; see ``benchmarks/bench_sweep.py``).
MAP_OPTIONS = SimulationOptions(rtol=1e-8, atol=1e-8, store_time_series=False)

#: Options of the equilibrium map: as :data:`MAP_OPTIONS`, with a long phase
#: limit (near ``alpha_r* = 1`` a rebound lasts tens of seconds) and slip and
#: stroke violations recorded instead of ending the hop (the stroke limit is an
#: assumption of the toolbox, not of the paper; every case reports them).
EQUILIBRIUM_OPTIONS = SimulationOptions(rtol=1e-8, atol=1e-8, store_time_series=False, max_phase_time=120.0,
                                        stop_on_violation=False)


#: stands for the case's ``alpha_r*`` in a remembered reason
_PCT_MARK = "\x00"


def _options_dict(options: SimulationOptions) -> dict[str, Any]:
    return asdict(options)


def _violations(hop: Any) -> str:
    return ";".join(sorted({v.kind for v in hop.violations}))


# --------------------------------------------------------------------------
# critical TWR over robot size
# --------------------------------------------------------------------------
class CriticalTWRCase:
    """Least C1 rebound thrust that holds ``height`` for a scaled robot.

    Inputs per case: ``m_total`` [kg], ``body_fraction`` [-] (and any labels,
    e.g. ``point``, which are ignored). The robot is
    ``scale_robot(robot, m_total, body_fraction)``; the steady state is
    :func:`~mhrtrajopt.steady.steady_state.find_steady_state` with C1 (thrust
    over the whole rebound). Outputs: the commanded ``alpha_p`` and achieved
    ``alpha_r`` (the critical ``alpha_r*``) [-], the critical thrust
    ``thrust_r = alpha_r m_T g`` and the commanded ``thrust_p = alpha_p m_T g``
    [N], ``twr_cyc``, ``delta_rd`` [-], ``m_body``, ``m_leg`` [kg], the
    number of hops simulated, the sensitivity ``ddelta_rd_dalpha_p`` [-] at
    the root, the pair thrusts at the apex of the periodic hop
    ``apex_thrust_12``, ``apex_thrust_34`` and the weight ``m_T g`` [N].

    A case is ``infeasible`` (a result) when even ``alpha_p = alpha_max``
    over the whole rebound loses height: no C1 steady state holds the height
    for that robot. Any other case without a steady state (a hop that failed,
    a search that did not converge) is ``failed``.

    Parameters
    ----------
    robot : Robot
        The robot the map scales.
    height : float
        Apex foot clearance to hold [m] (0.25 in the paper).
    options : SimulationOptions, optional
        Simulation options (default :data:`MAP_OPTIONS`).
    warm_start : bool
        Start each root find from the previous cases of the chunk: their ``alpha_p``
        and apex thrust extrapolated along the mass, the first step the Newton
        step with the previous case's sensitivity (about four hops per case
        instead of six and a half on the 20 x 20 map, the same roots to the
        search's ``1e-6``).
    """

    kind = "critical_twr"
    units = {"m_total": "kg", "body_fraction": "-", "alpha_p": "-", "alpha_r": "-", "thrust_r": "N",
             "thrust_p": "N", "twr_cyc": "-", "delta_rd": "-", "m_body": "kg", "m_leg": "kg", "n_simulations": "-",
             "ddelta_rd_dalpha_p": "-", "apex_thrust_12": "N", "apex_thrust_34": "N", "weight": "N"}

    def __init__(self, robot: Robot, *, height: float = 0.25, options: SimulationOptions | None = None,
                 warm_start: bool = True) -> None:
        if not (isinstance(height, (int, float)) and math.isfinite(height) and height > 0):
            raise ValueError(f"height = {height!r} m is not allowed: it must be a finite number > 0")
        self.robot = robot
        self.height = float(height)
        self.options = options or MAP_OPTIONS
        self.warm_start = bool(warm_start)
        # the chunk's last two solutions: (m_total, body_fraction, alpha_p, apex thrusts per alpha_p m_T g, slope)
        self._last: list[tuple[float, float, float, tuple[float, float] | None, float | None]] = []

    def params(self) -> dict[str, Any]:
        """Settings shared by all cases (cache key and metadata)."""
        return {"robot": self.robot.to_dict(), "height": self.height, "criterion": "C1",
                "options": _options_dict(self.options),
                "warm_start": "extrapolated-newton" if self.warm_start else False,
                "scaling_rule": SCALING_RULE}

    def start_chunk(self) -> None:
        """Forget the warm start at a chunk boundary."""
        self._last = []

    def observe(self, inputs: Mapping[str, Any], outputs: Mapping[str, Any], ok: bool) -> None:
        """Take the warm start from a cached case.

        Parameters
        ----------
        inputs : mapping
            The case's inputs.
        outputs : mapping
            Its outputs (``alpha_p`` [-] is read when ``ok``).
        ok : bool
            Whether the case succeeded; a failed case is ignored.
        """
        if not (ok and self.warm_start):
            return
        alpha, slope, weight = float(outputs["alpha_p"]), outputs.get("ddelta_rd_dalpha_p"), outputs.get("weight")
        thrust = (outputs.get("apex_thrust_12"), outputs.get("apex_thrust_34"))
        fraction = (None if None in thrust or not weight or alpha <= 0 else
                    (float(thrust[0]) / (alpha * weight), float(thrust[1]) / (alpha * weight)))
        slope = float(slope) if slope is not None and math.isfinite(slope) else None
        self._last = [*self._last[-1:],
                      (float(inputs["m_total"]), float(inputs["body_fraction"]), alpha, fraction, slope)]

    def _start(self, inputs: Mapping[str, Any], robot: Robot) -> dict[str, Any]:
        """The warm start of the search (``guess``, ``slope``, ``apex_thrust``; empty without a previous case).

        The previous case's ``alpha_p``, its slope and its periodic apex thrust as a fraction of
        ``alpha_p m_T g``; ``alpha_p`` and that fraction are extrapolated along the mass (in log) when the
        two previous cases of the chunk have this case's body fraction and smaller masses.
        """
        if not self._last:
            return {}
        m1, f1, a1, frac1, slope = self._last[-1]
        alpha, frac = a1, frac1
        if len(self._last) == 2:
            m0, f0, a0, frac0, _ = self._last[0]
            m, f = float(inputs["m_total"]), float(inputs["body_fraction"])
            if f0 == f1 == f and 0 < m0 < m1 < m:
                step = math.log(m / m1) / math.log(m1 / m0)
                if step <= 2.0:  # a neighbour on a grid line, not a jump
                    alpha = min(max(a1 + (a1 - a0) * step, 0.0), robot.alpha_max)
                    if frac0 is not None and frac1 is not None:
                        frac = tuple(b + (b - a) * step for a, b in zip(frac0, frac1))
        thrust = None if frac is None else tuple(v * alpha * robot.weight for v in frac)
        return {"guess": alpha, "slope": slope, "apex_thrust": thrust}

    def _beyond_full_thrust(self, robot: Robot) -> bool:
        """True when even ``alpha_p = alpha_max`` over the whole rebound loses height: no steady state exists."""
        hop = apex_map(robot, make_strategy(Criterion.C1, robot, alpha_p=robot.alpha_max), self.height, self.options)
        return hop.completed and hop.delta_rd < 1.0

    def __call__(self, inputs: Mapping[str, Any]) -> dict[str, Any]:
        robot = scale_robot(self.robot, inputs["m_total"], inputs["body_fraction"])
        masses = {"m_body": robot.m_body, "m_leg": robot.m_leg}
        try:
            ss = find_steady_state(robot, self.height, Criterion.C1, options=self.options,
                                   **(self._start(inputs, robot) if self.warm_start else {}))
        except Unreachable as err:
            raise CaseInfeasible(str(err), masses) from None
        except ValueError as err:
            if not isinstance(err, HopFailedError) and self._beyond_full_thrust(robot):
                raise CaseInfeasible(str(err), masses) from None
            raise CaseFailed(str(err), masses) from None
        w = robot.weight
        out = {
            "alpha_p": ss.alpha_p, "alpha_r": ss.alpha_r, "thrust_r": ss.alpha_r * w, "thrust_p": ss.alpha_p * w,
            "twr_cyc": ss.twr_cyc, "delta_rd": ss.delta_rd, "m_body": robot.m_body, "m_leg": robot.m_leg,
            "n_simulations": ss.n_simulations, "ddelta_rd_dalpha_p": ss.slope, "apex_thrust_12": ss.apex_thrust[0],
            "apex_thrust_34": ss.apex_thrust[1], "weight": w,
        }
        self.observe(inputs, out, True)
        return out


# --------------------------------------------------------------------------
# equilibrium height at a given achieved alpha_r*
# --------------------------------------------------------------------------
class EquilibriumCase:
    """Stable C1 equilibrium whose achieved mean rebound thrust-to-weight is ``alpha_r``.

    Inputs per case: ``robot`` (a key of ``robots``) and ``alpha_r`` (the
    target ``alpha_r*`` [-]). With a motor lag the achieved ``alpha_r*`` is
    below the command ``alpha_p``, so the case solves for the ``alpha_p``
    whose equilibrium (:func:`~mhrtrajopt.steady.steady_state.equilibrium_height`,
    the lowest stable fixed point of the apex map) has ``alpha_r* = alpha_r``
    to ``tol``: secant steps on ``alpha_p`` inside a bracket, bisection when a
    step leaves it or lands where no fixed point exists. The case is
    ``infeasible`` (a result), with the reason, when no equilibrium has that
    ``alpha_r*`` (below the least sustainable thrust, above the heights where
    hops stay valid, where the stable branch jumps, or beyond ``alpha_max``);
    it is ``failed`` when the search does not converge in ``max_iter`` finds.

    Outputs: ``alpha_p``, ``alpha_r_achieved``, ``height`` [m], ``twr_cyc``,
    ``delta_rd``, ``slope`` (``dh_r/dh``) [-], ``stable``, ``n_fixed_points``,
    ``violations`` (kinds recorded in the equilibrium hop, e.g. the stroke
    limit) and ``iterations``.

    Parameters
    ----------
    robots : mapping of str to Robot
        The robots by the name used in the ``robot`` input.
    options : SimulationOptions, optional
        Simulation options (default :data:`EQUILIBRIUM_OPTIONS`).
    h_bounds : (float, float)
        Heights searched for fixed points [m].
    tol : float
        Tolerance on the achieved ``alpha_r*`` [-].
    max_iter : int
        Most equilibrium finds per case.
    warm_start : bool
        Start from the previous case's ``alpha_p`` offset and height in the chunk.
    """

    kind = "equilibrium"
    units = {"alpha_r": "-", "alpha_p": "-", "alpha_r_achieved": "-", "height": "m", "twr_cyc": "-",
             "delta_rd": "-", "slope": "-", "n_fixed_points": "-", "iterations": "-"}

    def __init__(self, robots: Mapping[str, Robot], *, options: SimulationOptions | None = None,
                 h_bounds: tuple[float, float] = (0.05, 40.0), tol: float = 1e-6, max_iter: int = 30,
                 warm_start: bool = True) -> None:
        if not robots:
            raise ValueError("robots must name at least one robot")
        self.robots = dict(robots)
        self.options = options or EQUILIBRIUM_OPTIONS
        self.h_bounds = (float(h_bounds[0]), float(h_bounds[1]))
        self.tol = float(tol)
        self.max_iter = int(max_iter)
        self.warm_start = bool(warm_start)
        self._warm: dict[str, tuple[float, float, float]] = {}
        # per robot, the alpha_r* intervals an infeasible case proved hold no equilibrium, with its reason:
        # facts of the robot (not warm starts), so they outlive chunks and serve every later case
        self._gaps: dict[str, list[tuple[float, float, str]]] = {}

    def params(self) -> dict[str, Any]:
        """Settings shared by all cases (cache key and metadata)."""
        return {"robots": {k: r.to_dict() for k, r in self.robots.items()}, "criterion": "C1",
                "options": _options_dict(self.options), "h_bounds": list(self.h_bounds), "tol": self.tol,
                "max_iter": self.max_iter, "warm_start": self.warm_start}

    def start_chunk(self) -> None:
        """Forget the warm start at a chunk boundary."""
        self._warm = {}

    def observe(self, inputs: Mapping[str, Any], outputs: Mapping[str, Any], ok: bool) -> None:
        """Take the warm start from a cached case.

        Parameters
        ----------
        inputs : mapping
            The case's inputs.
        outputs : mapping
            Its outputs (``alpha_p`` [-] is read when ``ok``).
        ok : bool
            Whether the case succeeded; a failed case is ignored.
        """
        if ok and self.warm_start:
            self._warm[inputs["robot"]] = (float(inputs["alpha_r"]), float(outputs["alpha_p"]),
                                           float(outputs["height"]))

    def _robot(self, name: Any) -> Robot:
        if name not in self.robots:
            raise CaseFailed(f"robot {name!r} is not one of the map's robots: {', '.join(self.robots)}")
        return self.robots[name]

    def __call__(self, inputs: Mapping[str, Any]) -> dict[str, Any]:
        robot = self._robot(inputs["robot"])
        target = float(inputs["alpha_r"])
        amax = robot.alpha_max
        if not target > 0.0:
            raise CaseFailed(f"alpha_r = {target!r} is not allowed: it must be > 0")
        if not target < amax:
            raise CaseInfeasible(f"no C1 equilibrium has alpha_r* = {100 * target:.4g} %: the motors give at most "
                                 f"alpha_max = {100 * amax:.4g} %")
        known = self._known_gap(inputs["robot"], target)
        if known is not None:
            raise CaseInfeasible(known, {"iterations": 0})
        warm = self._warm.get(inputs["robot"]) if self.warm_start else None
        a = min(target + (warm[1] - warm[0] if warm else 0.03), amax)
        state = {"h_guess": warm[2] if warm else None}
        found: dict[float, Any] = {}  # alpha_p -> Equilibrium, or ("weak" | "strong", message)

        def evaluate(alpha_p: float) -> Any:
            if alpha_p not in found:
                try:
                    eq = self._equilibrium(robot, alpha_p, state["h_guess"])
                    state["h_guess"] = eq.height
                    found[alpha_p] = eq
                except (Unreachable, ValueError) as err:  # no fixed point, or a bad trial alpha_p
                    found[alpha_p] = (self._side(robot, alpha_p), str(err))
            return found[alpha_p]

        # bracket on alpha_p: lo gives alpha_r* < target (or holds no height), hi gives more (or no valid hop)
        lo, hi = 0.0, None
        secant: list[tuple[float, float]] = []  # (alpha_p, alpha_r* - target) of the equilibria found
        for it in range(1, self.max_iter + 1):
            result = evaluate(a)
            if isinstance(result, tuple):
                below = result[0] == "weak"
            else:
                f = result.alpha_r - target
                if abs(f) <= self.tol:
                    self.observe(inputs, {"alpha_p": a, "height": result.height}, True)
                    return self._outputs(a, result, it)
                secant.append((a, f))
                below = f < 0
            if below:
                lo = max(lo, a)
            else:
                hi = a if hi is None else min(hi, a)
            a_next = self._next(a, secant, lo, hi, amax, found)
            if a_next is None:  # the bracket closed without an equilibrium at the target: none exists
                reason = self._why(target, found, lo, hi, amax)
                self._remember_gap(inputs["robot"], target, reason, found, lo, hi)
                raise CaseInfeasible(reason, {"iterations": it})
            a = a_next
        raise CaseFailed(f"alpha_p not found to tol = {self.tol:g} in {self.max_iter} equilibrium finds "
                         f"(bracket [{lo:.6g}, {hi}])", {"iterations": self.max_iter})

    def _remember_gap(self, name: str, target: float, reason: str, found: dict, lo: float,
                      hi: float | None) -> None:
        """Keep the ``alpha_r*`` interval a closed bracket proved to hold no equilibrium (see :meth:`_known_gap`).

        ``alpha_r*`` grows with ``alpha_p`` along the stable branch, so a bracket
        that closed at the weak edge (no height held below it) proves that no
        equilibrium lies below the least ``alpha_r*`` found, one that closed at
        the strong edge (no valid fixed point above it) none above the highest
        found, one at ``alpha_max`` none above its ``alpha_r*``, and a jump of
        the branch none between its two ends.
        """
        at_lo, at_hi = found.get(lo), found.get(hi) if hi is not None else None
        eq = lambda v: v is not None and not isinstance(v, tuple)  # noqa: E731
        if hi is None:
            gap = (at_lo.alpha_r, math.inf) if eq(at_lo) else None
        elif isinstance(at_hi, tuple):
            gap = (at_lo.alpha_r, math.inf) if eq(at_lo) and at_hi[0] == "strong" else None
        elif at_lo is None or (isinstance(at_lo, tuple) and at_lo[0] == "weak"):
            gap = (-math.inf, at_hi.alpha_r) if lo == 0.0 or isinstance(at_lo, tuple) else None
        elif eq(at_lo):
            gap = (at_lo.alpha_r, at_hi.alpha_r)
        else:
            gap = None
        pct = self._pct(target)
        if gap is not None and gap[0] < target < gap[1] and reason.count(pct) == 1:
            self._gaps.setdefault(name, []).append((gap[0], gap[1], reason.replace(pct, _PCT_MARK, 1)))

    #: how far inside a proven gap a target must lie to be answered from it [-] (near the weak edge the least
    #: alpha_r* a search finds varies by about 0.1 %: a target nearer than this is searched)
    GAP_MARGIN = 5e-3

    def _known_gap(self, name: str, target: float) -> str | None:
        """The reason, when an earlier case of this robot proved that no equilibrium has ``alpha_r* = target``.

        Only well inside a proven interval (:data:`GAP_MARGIN`): a target near
        an edge is searched as before. The reason is the proving case's, with
        this case's ``alpha_r*``.
        """
        for low, high, template in self._gaps.get(name, ()):
            if low + self.GAP_MARGIN < target < high - self.GAP_MARGIN:
                return template.replace(_PCT_MARK, self._pct(target), 1)
        return None

    @staticmethod
    def _pct(target: float) -> str:
        return f"alpha_r* = {100 * target:.4g} %"

    def _equilibrium(self, robot: Robot, alpha_p: float, h_guess: float | None) -> Any:
        """The equilibrium at ``alpha_p``, continued from ``h_guess`` in narrow windows first.

        Windows ``[h/1.05, 1.05 h]`` and ``[h/1.25, 1.25 h]`` keep the search on
        the stable branch found for the previous ``alpha_p`` and clear of the
        heights where hops fail (a failed hop ends the local search of
        ``equilibrium_height``); with no fixed point in them, the whole
        ``h_bounds`` are searched.
        """
        lo, hi = self.h_bounds
        if h_guess is not None:
            for factor in (1.05, 1.25):
                window = (max(lo, h_guess / factor), min(hi, h_guess * factor))
                if window[0] < window[1]:
                    try:
                        return equilibrium_height(robot, Criterion.C1, alpha_p, h_bounds=window, h_guess=h_guess,
                                                  options=self.options)
                    except (Unreachable, ValueError):  # none in the window: the next, then the whole bounds
                        pass
        return equilibrium_height(robot, Criterion.C1, alpha_p, h_bounds=self.h_bounds, h_guess=h_guess,
                                  options=self.options)

    def _side(self, robot: Robot, alpha_p: float) -> str:
        """Without a fixed point: 'weak' if a low hop loses height, 'strong' if it gains (or flies away)."""
        policy = make_strategy(Criterion.C1, robot, alpha_p=alpha_p)
        hop = apex_map(robot, policy, 0.3, self.options)  # a low height: clear of the high-hop failures
        if hop.completed:
            return "weak" if hop.delta_rd < 1.0 else "strong"
        return "strong" if hop.failure == "no_rebound" and any(p.phase == "rebound" for p in hop.phases) else "weak"

    @staticmethod
    def _next(a: float, secant: list[tuple[float, float]], lo: float, hi: float | None, amax: float,
              found: dict) -> float | None:
        """Next alpha_p: a secant step inside (lo, hi), else bisection or a step up; None: no such equilibrium.

        The bracket counts as closed at 1e-4 when an end has no valid
        equilibrium (the edge of the sustainable range), at 1e-9 otherwise
        (a jump of the stable branch).
        """
        upper = amax if hi is None else hi
        edge = isinstance(found.get(lo), tuple) or hi is None or isinstance(found.get(hi), tuple)
        if upper - lo < (1e-4 if edge else 1e-9):
            return None
        candidate = None
        if len(secant) >= 2 and secant[-1][1] != secant[-2][1]:
            (a0, f0), (a1, f1) = secant[-2], secant[-1]
            candidate = a1 - f1 * (a1 - a0) / (f1 - f0)
        elif secant and secant[-1][0] == a:
            candidate = a - secant[-1][1]  # d alpha_r* / d alpha_p is close to 1
        if candidate is not None and lo < candidate < upper:
            return candidate
        if hi is None:  # nothing above the target yet: step up towards alpha_max
            return None if lo >= amax else min(max(lo, a) + 0.05, amax)
        return 0.5 * (lo + upper)

    @staticmethod
    def _why(target: float, found: dict, lo: float, hi: float | None, amax: float) -> str:
        """The reason no equilibrium has ``alpha_r* = target``, from the closed bracket."""
        pct = EquilibriumCase._pct(target)
        at_lo, at_hi = found.get(lo), found.get(hi) if hi is not None else None
        if hi is None:
            return f"no C1 equilibrium has {pct}: even alpha_p = alpha_max = {100 * amax:.4g} % gives less"
        if isinstance(at_hi, tuple) and at_lo is not None and not isinstance(at_lo, tuple):
            return (f"no valid C1 equilibrium has {pct}: the highest found has alpha_r* = {100 * at_lo.alpha_r:.4g} % "
                    f"at h = {at_lo.height:.4g} m (alpha_p = {100 * lo:.4g} %); at alpha_p = {100 * hi:.4g} %: "
                    f"{at_hi[1]}")
        if isinstance(at_hi, tuple):
            return f"no C1 equilibrium has {pct}; at alpha_p = {100 * hi:.4g} %: {at_hi[1]}"
        if at_lo is None or isinstance(at_lo, tuple):
            return (f"no C1 equilibrium has {pct}: the least alpha_r* of a C1 equilibrium is about "
                    f"{100 * at_hi.alpha_r:.4g} % (alpha_p = {100 * hi:.4g} %, h = {at_hi.height:.4g} m); "
                    f"at alpha_p = {100 * lo:.4g} % no height is held")
        return (f"no C1 equilibrium has {pct}: the stable branch jumps from alpha_r* = {100 * at_lo.alpha_r:.4g} % "
                f"(h = {at_lo.height:.4g} m) to {100 * at_hi.alpha_r:.4g} % (h = {at_hi.height:.4g} m) "
                f"between alpha_p = {100 * lo:.6g} % and {100 * hi:.6g} %")

    @staticmethod
    def _outputs(alpha_p: float, eq: Any, iterations: int) -> dict[str, Any]:
        return {
            "alpha_p": alpha_p, "alpha_r_achieved": eq.alpha_r, "height": eq.height, "twr_cyc": eq.twr_cyc,
            "delta_rd": eq.delta_rd, "slope": eq.slope, "stable": bool(eq.stable),
            "n_fixed_points": len(eq.fixed_points), "violations": _violations(eq.hop), "iterations": iterations,
        }


# --------------------------------------------------------------------------
# hops to climb
# --------------------------------------------------------------------------
class ClimbCase:
    """Hops a C1 strategy needs to climb from ``h0`` to ``target`` (inputs ``alpha_p``, ``h0``, ``target``).

    Outputs: ``reached``, ``hops``, ``final_height`` [m], ``time`` [s],
    ``electrical_energy`` [J], ``twr_cyc`` (impulse-weighted over the climb) [-].

    Parameters
    ----------
    robot : Robot
        The robot.
    max_hops : int
        Most hops simulated per case.
    options : SimulationOptions, optional
        Simulation options (default :data:`MAP_OPTIONS`).
    """

    kind = "climb"
    units = {"alpha_p": "-", "h0": "m", "target": "m", "final_height": "m", "time": "s",
             "electrical_energy": "J", "twr_cyc": "-", "hops": "-"}

    def __init__(self, robot: Robot, *, max_hops: int = 50, options: SimulationOptions | None = None) -> None:
        self.robot = robot
        self.max_hops = int(max_hops)
        self.options = options or MAP_OPTIONS

    def params(self) -> dict[str, Any]:
        """Settings shared by all cases (cache key and metadata)."""
        return {"robot": self.robot.to_dict(), "criterion": "C1", "max_hops": self.max_hops,
                "options": _options_dict(self.options)}

    def __call__(self, inputs: Mapping[str, Any]) -> dict[str, Any]:
        policy = make_strategy(Criterion.C1, self.robot, alpha_p=inputs["alpha_p"])
        count = hops_to_climb(self.robot, policy, inputs["h0"], inputs["target"], max_hops=self.max_hops,
                              options=self.options)
        out = {"reached": count.reached, "hops": count.hops, "final_height": count.heights[-1],
               "time": count.time, "electrical_energy": count.electrical_energy, "twr_cyc": count.twr_cyc}
        if not count.reached:
            raise CaseFailed(count.reason, out)
        return out
