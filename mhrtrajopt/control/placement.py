"""Hop-level touchdown-angle feedback ("foot placement"), designed on the apex return map.

Why: the stance turns the touchdown angle into horizontal speed. The
paper's cascade corrects horizontal errors by tilting the thrust in the
rebound, which needs rebound thrust. A schedule that spends its energy in a
short burst around liftoff (the optimiser's minimum-energy schedule, the
paper's C3) leaves the horizontal loop without authority for most of the
rebound, and the burst itself turns the stance's liftoff tilt into
horizontal speed: the apex map of the paper's controller then has an
eigenvalue above one in ``vx`` and the robot walks away within a few hops.
Landing slightly tilted in the drop steers the next hop with no thrust at
all, as in Raibert's hoppers.

What: in the drop the tilt reference becomes
``theta_d = kx (x - x_ref) + kv vx`` (:class:`~mhrtrajopt.control.controller.PlacementGains`).
The design linearises the apex-to-apex map of the closed loop (continuous
law, linear shaping, so the map is differentiable) by central differences
of the simulator:

* ``A = d z+ / d z`` over the apex components ``x, vx, theta, omega``;
* ``B = d z+ / d p`` for a drop tilt reference ``theta_ref(t) = p0 + p1 t + p2 t^2``;
* the same rows for the touchdown angle (``c``, ``d``);
* how the drop's horizontal motion responds to each apex component,
  ``d x(t) / d z`` and ``d vx(t) / d z`` along the drop, fitted by least
  squares on the same basis ``(1, t, t^2)`` (``Px``, ``Pv``). Without drag
  and drop thrust these are exactly ``x(t) = x0 + vx0 t``, ``vx(t) = vx0``;
  the fit carries the drag (first order in ``vx`` through ``|v| vx``) and
  the horizontal push of the attitude loop's drop thrust.

The feedback is then the reference ``p = (kx Px + kv Pv) z`` and the
closed-loop map is ``M = A + B K`` with ``K = kx Px + kv Pv``. The gains
minimise the stationary cost ``E[x^2] / x_tol^2 + E[theta_td^2] / theta_tol^2``
under the spec's apex disturbances ``W`` (``Sigma = M Sigma M^T + W``, a
discrete Lyapunov equation), subject to ``M`` stable. The design is then
checked on the real closed loop: the finite-difference return map with the
designed gains (its eigenvalues) and, by the caller, the Monte Carlo with
the digital controller, sensor noise and the square-root shaping.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Callable

import numpy as np
from scipy.linalg import solve_discrete_lyapunov
from scipy.optimize import minimize

from mhrtrajopt.control.controller import CascadeGains, ContinuousCascadePD, FeedForward, PlacementGains, TiltReference
from mhrtrajopt.control.return_map import DEFAULT_STEPS, ReturnMap, _components, perturbed, periodic_apex, return_map
from mhrtrajopt.control.spec import ControlSpec
from mhrtrajopt.model.parameters import Robot
from mhrtrajopt.sim.policy import describe_policy
from mhrtrajopt.sim.simulator import ApexState, SimulationOptions, simulate_hop

__all__ = ["HopSensitivities", "PlacementDesign", "hop_sensitivities", "tune_placement", "PLACEMENT_STATES"]

#: Apex components of the hop-level design, in this order.
PLACEMENT_STATES = ("x", "vx", "theta", "omega")
#: Finite-difference steps of the drop tilt reference coefficients: [rad], [rad/s], [rad/s^2].
REFERENCE_STEPS = (1e-3, 2e-3, 4e-3)
#: Sample spacing of the drop trajectories that the basis is fitted to [s].
DROP_SAMPLE = 2e-3

PolicyFactory = Callable[[Callable[[float], float] | None], object]


def _basis(t: np.ndarray) -> np.ndarray:
    return np.column_stack([np.ones_like(t), t, t**2])


@dataclass(frozen=True)
class HopSensitivities:
    """First-order apex-to-apex map of a closed loop, with a drop tilt reference as input.

    Attributes
    ----------
    states : tuple of str
        Apex components (rows and columns of ``A``).
    apex : ApexState
        Where the map was taken (a periodic apex).
    A : ndarray (n, n)
        ``d z+ / d z`` [mixed units].
    B : ndarray (n, 3)
        ``d z+ / d p`` for ``theta_ref = p0 + p1 t + p2 t^2`` in the drop
        [units of z per rad, per rad/s, per rad/s^2].
    c : ndarray (n,)
        ``d theta_td / d z`` (touchdown angle) [rad per unit of z].
    d : ndarray (3,)
        ``d theta_td / d p`` [-, s, s^2].
    Px, Pv : ndarray (3, n)
        Least-squares coefficients of ``d x(t) / d z`` [m per unit of z,
        per s, per s^2] and ``d vx(t) / d z`` [m/s per unit of z, ...] on the
        basis ``(1, t, t^2)`` over the drop.
    fit_residual : ndarray (2, n)
        Largest misfit of the ``Px`` (row 0) and ``Pv`` (row 1) fits per
        column, relative to that column's largest value [-] (0 where the
        drop motion does not respond at all).
    drop_time : float
        Drop duration of the nominal hop [s].
    """

    states: tuple[str, ...]
    apex: ApexState
    A: np.ndarray
    B: np.ndarray
    c: np.ndarray
    d: np.ndarray
    Px: np.ndarray
    Pv: np.ndarray
    fit_residual: np.ndarray
    drop_time: float

    def feedback_matrix(self, gains: PlacementGains) -> np.ndarray:
        """``K = kx Px + kv Pv`` (3 x n): the reference coefficients ``p = K z`` of the drop feedback.

        Parameters
        ----------
        gains : PlacementGains
            The drop-phase feedback ``theta_d = kx (x - x_ref) + kv vx`` [rad/m, rad s/m].

        Returns
        -------
        numpy.ndarray (3, n)
        """
        return gains.kx * self.Px + gains.kv * self.Pv

    def closed_loop(self, gains: PlacementGains) -> tuple[np.ndarray, np.ndarray]:
        """Predicted closed-loop map ``M = A + B K`` and touchdown row ``c + d K``.

        Parameters
        ----------
        gains : PlacementGains
            The drop-phase feedback ``theta_d = kx (x - x_ref) + kv vx`` [rad/m, rad s/m].

        Returns
        -------
        tuple of numpy.ndarray
            ``M`` (n, n) [mixed units] and the touchdown row (n,) [rad per unit of z].
        """
        K = self.feedback_matrix(gains)
        return self.A + self.B @ K, self.c + self.d @ K

    def spectral_radius(self, gains: PlacementGains) -> float:
        """Largest eigenvalue magnitude of the predicted closed-loop map [-].

        Parameters
        ----------
        gains : PlacementGains
            The drop-phase feedback ``theta_d = kx (x - x_ref) + kv vx`` [rad/m, rad s/m].

        Returns
        -------
        float
        """
        return float(np.max(np.abs(np.linalg.eigvals(self.closed_loop(gains)[0]))))

    def stationary(self, gains: PlacementGains, W: np.ndarray) -> tuple[np.ndarray, float] | None:
        """Stationary covariance of the hop-start state and the touchdown-angle variance.

        Parameters
        ----------
        gains : PlacementGains
        W : ndarray (n, n)
            Covariance of the apex perturbation added before every hop
            [squared units of z].

        Returns
        -------
        (Sigma, var) or None
            ``Sigma`` [squared units of z] and the touchdown-angle variance
            [rad^2]; ``None`` when the predicted map is not stable.
        """
        M, c = self.closed_loop(gains)
        if np.max(np.abs(np.linalg.eigvals(M))) >= 1.0:
            return None
        S = solve_discrete_lyapunov(M, W)
        return S, float(c @ S @ c)


@dataclass(frozen=True)
class PlacementDesign:
    """A designed touchdown-angle feedback with its prediction and its check.

    Attributes
    ----------
    gains : PlacementGains
    sensitivities : HopSensitivities
    open_loop_radius : float
        Spectral radius of the apex map without placement (from ``A``) [-].
    predicted_eigenvalues : ndarray
        Eigenvalues of ``A + B K`` [-].
    predicted_rms : dict
        Stationary RMS apex ``x`` [m] and touchdown angle [rad] under the
        spec's apex disturbances (no sensor noise).
    verified : ReturnMap
        Finite-difference return map of the closed loop with the designed gains.
    inputs : dict
    """

    gains: PlacementGains
    sensitivities: HopSensitivities
    open_loop_radius: float
    predicted_eigenvalues: np.ndarray
    predicted_rms: dict
    verified: ReturnMap
    inputs: dict = field(default_factory=dict)

    @property
    def predicted_radius(self) -> float:
        """Spectral radius of the predicted closed-loop map [-]."""
        return float(np.max(np.abs(self.predicted_eigenvalues)))

    def to_dict(self) -> dict:
        """JSON-ready dictionary (degrees at this edge, SI otherwise)."""
        s = self.sensitivities
        return {
            "gains": {"kx_rad_per_m": self.gains.kx, "kv_rad_s_per_m": self.gains.kv,
                      "kx_deg_per_cm": math.degrees(self.gains.kx) / 100, "kv_deg_per_m_s": math.degrees(self.gains.kv)},
            "states": list(s.states), "A": s.A, "B_reference_basis": s.B, "touchdown_row": s.c,
            "touchdown_reference_basis": s.d, "Px": s.Px, "Pv": s.Pv, "basis_fit_residual": s.fit_residual,
            "drop_time_s": s.drop_time,
            "open_loop_spectral_radius": self.open_loop_radius,
            "predicted_spectral_radius": self.predicted_radius,
            "predicted_rms": {"apex_x_m": self.predicted_rms["x"],
                              "touchdown_angle_deg": math.degrees(self.predicted_rms["touchdown_angle"])},
            "verified_spectral_radius": self.verified.spectral_radius,
            "verified_jacobian": self.verified.jacobian, "inputs": self.inputs,
        }


def _hop_outputs(robot: Robot, policy, apex: ApexState, states: tuple[str, ...], options: SimulationOptions):
    hop, nxt = simulate_hop(robot, policy, apex, options=options)
    if nxt is None or "touchdown_angle" not in hop.info:
        raise ValueError(f"a perturbed hop did not complete ({hop.failure or 'incomplete'}): "
                         "no hop sensitivities; use smaller steps or a hop further from its limits")
    drop = hop.phases[0]
    t = np.asarray(drop.t) - drop.t[0]
    return (_components(nxt, states), float(hop.info["touchdown_angle"]),
            (t, np.asarray(drop.x), np.asarray(drop.vx)))


def hop_sensitivities(robot: Robot, policy_factory: PolicyFactory, apex: ApexState, *,
                      states: tuple[str, ...] = PLACEMENT_STATES, options: SimulationOptions | None = None,
                      steps: dict[str, float] | None = None) -> HopSensitivities:
    """Central differences of the apex map, the touchdown angle and the drop's horizontal motion.

    Parameters
    ----------
    robot : Robot
    policy_factory : callable
        ``drop_reference -> policy`` (a fresh policy per hop); ``None`` means
        no reference (upright).
    apex : ApexState
        A periodic apex of the unreferenced policy.
    states : tuple of str
        Apex components from :data:`PLACEMENT_STATES`; must contain ``x`` and ``vx``.
    options : SimulationOptions, optional
        Integrator settings (the time series are always stored here).
    steps : dict, optional
        Steps per apex component [m, m/s, rad, rad/s] (default the return map's).
    """
    states = tuple(states)
    bad = [s for s in states if s not in PLACEMENT_STATES]
    if bad:
        raise ValueError(f"states = {states!r} is not allowed: unknown {bad}; valid: {', '.join(PLACEMENT_STATES)}")
    missing = [s for s in ("x", "vx") if s not in states]
    if missing:
        raise ValueError(f"states = {states!r} is not allowed: the placement feedback needs {missing}")
    steps = {**DEFAULT_STEPS, **(steps or {})}
    opts = dataclasses.replace(options or SimulationOptions(), store_time_series=True, output_dt=DROP_SAMPLE)
    n = len(states)
    _, _, (t_nom, _, _) = _hop_outputs(robot, policy_factory(None), apex, states, opts)
    A, c = np.empty((n, n)), np.empty(n)
    runs = []
    for j, name in enumerate(states):
        out = []
        for sign in (1.0, -1.0):
            out.append(_hop_outputs(robot, policy_factory(None), perturbed(apex, name, sign * steps[name]), states,
                                    opts))
        A[:, j] = (out[0][0] - out[1][0]) / (2 * steps[name])
        c[j] = (out[0][1] - out[1][1]) / (2 * steps[name])
        runs.append((out[0][2], out[1][2], steps[name]))
    # the drop's horizontal response to each apex component, on a grid all runs cover
    t_end = min([t_nom[-1]] + [min(a[0][-1], b[0][-1]) for a, b, _ in runs])
    grid = np.linspace(0.0, t_end, max(int(t_end / DROP_SAMPLE), 10) + 1)
    basis = _basis(grid)
    Px, Pv, misfit = np.empty((3, n)), np.empty((3, n)), np.zeros((2, n))
    for j, (plus, minus, h) in enumerate(runs):
        for row, (P, k) in enumerate(((Px, 1), (Pv, 2))):
            col = (np.interp(grid, plus[0], plus[k]) - np.interp(grid, minus[0], minus[k])) / (2 * h)
            coef = np.linalg.lstsq(basis, col, rcond=None)[0]
            P[:, j] = coef
            scale = np.max(np.abs(col))
            if scale > 1e-12:
                misfit[row, j] = float(np.max(np.abs(basis @ coef - col)) / scale)
    B, d = np.empty((n, 3)), np.empty(3)
    for j, h in enumerate(REFERENCE_STEPS):
        out = []
        for sign in (1.0, -1.0):
            p = np.zeros(3)
            p[j] = sign * h
            out.append(_hop_outputs(robot, policy_factory(TiltReference(*p)), apex,
                                    states, opts))
        B[:, j] = (out[0][0] - out[1][0]) / (2 * h)
        d[j] = (out[0][1] - out[1][1]) / (2 * h)
    return HopSensitivities(states=states, apex=apex, A=A, B=B, c=c, d=d, Px=Px, Pv=Pv, fit_residual=misfit,
                            drop_time=float(t_nom[-1]))


def _disturbance(spec: ControlSpec, states: tuple[str, ...]) -> np.ndarray:
    v = spec.verification
    var = {"x": 0.0, "vx": v.vx_disturbance**2, "theta": v.theta_disturbance**2, "omega": v.omega_disturbance**2}
    return np.diag([var[s] for s in states])


def _optimise(sens: HopSensitivities, W: np.ndarray, x_tol: float, angle_tol: float) -> PlacementGains:
    ix = sens.states.index("x")

    def cost(k: np.ndarray) -> float:
        result = sens.stationary(PlacementGains(*k), W)
        if result is None:  # unstable: push towards smaller spectral radii
            return 1e12 * sens.spectral_radius(PlacementGains(*k))
        S, var_td = result
        return float(S[ix, ix] / x_tol**2 + var_td / angle_tol**2)

    # scale of the gains: a tilt of one tolerance per position tolerance / per 0.1 m/s
    kx_scale, kv_scale = angle_tol / x_tol, angle_tol / 0.1
    grid = [(a * kx_scale, b * kv_scale) for a in np.linspace(-3, 3, 13) for b in np.linspace(-3, 3, 13)]
    start = min(grid, key=lambda k: cost(np.array(k)))
    best = minimize(cost, np.array(start), method="Nelder-Mead",
                    options={"xatol": 1e-6, "fatol": 1e-10, "maxiter": 2000})
    radius = sens.spectral_radius(PlacementGains(*best.x))
    if radius >= 1.0:
        raise ValueError(
            "no touchdown-angle feedback (kx, kv) makes the apex map stable: smallest spectral radius "
            f"{radius:.4g}; the stance gives too little steering (d vx+/d theta_ref = "
            f"{sens.B[sens.states.index('vx'), 0]:.4g} m/s per rad); reduce the feed-forward burst or add rebound thrust")
    return PlacementGains(*best.x)


def tune_placement(robot: Robot, gains: CascadeGains, spec: ControlSpec, feedforward: FeedForward, *,
                   height: float | None = None, options: SimulationOptions | None = None) -> PlacementDesign:
    """Design the drop-phase touchdown-angle feedback for a cascade and a feed-forward.

    Parameters
    ----------
    robot : Robot
    gains : CascadeGains
        The tuned attitude and position loops (their ``placement`` is ignored).
    spec : ControlSpec
        Apex disturbances, touchdown and drift tolerances (``verification``),
        ``shaping.max_tilt``.
    feedforward : FeedForward
        The thrust schedule the controller rides on (C1, the optimiser's, ...).
    height : float, optional
        Apex foot clearance of the periodic hop [m]; default the
        feed-forward's own ``height`` (an optimal schedule's), else the
        spec's drop height.
    options : SimulationOptions, optional

    Raises
    ------
    ValueError
        When no periodic hop exists under the feed-forward, or no gains
        stabilise the apex map (with the reason).
    """
    from mhrtrajopt import __version__
    from mhrtrajopt.control.verify import TIGHT_OPTIONS

    opts = options or TIGHT_OPTIONS
    v = spec.verification
    if height is None:
        height = getattr(feedforward, "height", None) or v.drop_height
    height = float(height)
    base = gains.with_placement(None)
    shaping = spec.shaping.linear()

    def factory(reference):
        return ContinuousCascadePD(robot, base, shaping, feedforward, drop_reference=reference)

    apex = periodic_apex(robot, lambda: factory(None), height, options=opts)
    sens = hop_sensitivities(robot, factory, apex, options=opts)
    W = _disturbance(spec, sens.states)
    placement = _optimise(sens, W, v.drift_tolerance, v.touchdown_tolerance)
    M, _ = sens.closed_loop(placement)
    S, var_td = sens.stationary(placement, W)
    ix = sens.states.index("x")
    closed = gains.with_placement(placement)
    verified = return_map(robot, lambda: ContinuousCascadePD(robot, closed, shaping, feedforward), apex,
                          states=sens.states, options=opts)
    inputs = {"version": __version__, "robot": robot.to_dict(), "gains": base.to_dict(), "height_m": height,
              "feedforward": describe_policy(feedforward, key="kind"),
              "drift_tolerance_m": v.drift_tolerance, "touchdown_tolerance_deg": math.degrees(v.touchdown_tolerance),
              "model": "continuous law, ideal sensors, linear shaping"}
    return PlacementDesign(
        gains=placement, sensitivities=sens, open_loop_radius=float(np.max(np.abs(np.linalg.eigvals(sens.A)))),
        predicted_eigenvalues=np.linalg.eigvals(M),
        predicted_rms={"x": float(math.sqrt(S[ix, ix])), "touchdown_angle": float(math.sqrt(var_td))},
        verified=verified, inputs=inputs)
