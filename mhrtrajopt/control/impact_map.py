"""Impact mechanics map (the paper's Fig. 5) from the simulator's stance model.

For a touchdown at leg angle ``theta_td`` and vertical speed ``v`` (no
horizontal speed, no pitch rate, motors off) the simulator runs the touchdown
map, the stance and the liftoff map (:func:`stance_from_touchdown`, with
``stop_on_violation=False`` and a large friction coefficient so that the
friction the stance *needs* is reported instead of a slip). From the state
after the liftoff map it reports:

* the kinetic energy at liftoff split into vertical ``m v_y^2/2``,
  horizontal ``m v_x^2/2`` and rotational ``I_0 omega^2/2``, each as a share
  of the touchdown kinetic energy;
* ``lost``: the rest (``100 %`` minus the three), as the paper reports it,
  and its parts: dissipated (touchdown and liftoff impacts, band damping and
  drag in stance) and the potential-energy change between touchdown and
  liftoff (the centre of mass is lower at a tilted liftoff);
* the liftoff angle and the required friction coefficient (touchdown
  impulse and stance).

The dissipated energy comes from the model's own Functions (touchdown and
liftoff maps, damping and drag power integrated over the stored stance
samples), so ``vertical + horizontal + rotational + dissipated + potential =
100 %`` is a real energy-balance check.
"""

from __future__ import annotations

import math
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from mhrtrajopt.display import compact_repr
from mhrtrajopt.io import atomic_savefig, atomic_write_json, pyplot
from mhrtrajopt.plotting import finish, legend_outside, styled
from mhrtrajopt.model.hopper import hopper_model
from mhrtrajopt.model.parameters import Robot
from mhrtrajopt.sim.policy import NoThrust
from mhrtrajopt.sim.simulator import ApexState, SimulationOptions, simulate_hop

__all__ = ["ImpactOutcome", "stance_from_touchdown", "ImpactMap", "impact_map", "HIGH_FRICTION"]

#: Friction coefficient used so that no slip ends the stance [-].
HIGH_FRICTION = 1e3
_OPTIONS = SimulationOptions(rtol=1e-10, atol=1e-10, stop_on_violation=False, output_dt=1e-4, min_samples=101)
#: Start this high above the ground [m] (the drop lasts well under a microsecond).
_CLEARANCE = 1e-7


@dataclass(frozen=True)
class ImpactOutcome:
    """One touchdown, stance and liftoff.

    Attributes
    ----------
    angle, speed : float
        Touchdown leg angle [rad] and vertical speed [m/s].
    ok : bool
        The stance ended in a liftoff (else the shares are nan).
    vertical, horizontal, rotational : float
        Liftoff kinetic energy shares of the touchdown kinetic energy [-].
    lost : float
        ``1 - vertical - horizontal - rotational`` [-].
    dissipated : float
        Touchdown + liftoff impact losses + stance damping + stance drag, as a share [-].
    potential : float
        Potential-energy change from touchdown to liftoff, as a share [-].
    liftoff_angle : float
        [rad].
    mu_required : float
        Friction coefficient the touchdown impulse and the stance need [-].
    failure : str or None
        Why the stance did not end in a liftoff.
    touchdown_loss, liftoff_loss : float
        Shares taken by the touchdown map and by the liftoff map (the body hitting its stop) [-].
    """

    angle: float
    speed: float
    ok: bool
    vertical: float
    horizontal: float
    rotational: float
    lost: float
    dissipated: float
    potential: float
    liftoff_angle: float
    mu_required: float
    failure: str | None = None
    touchdown_loss: float = math.nan
    liftoff_loss: float = math.nan

    @property
    def velocity_angle(self) -> float:
        """Direction of the centre-of-mass velocity after liftoff from vertical, ``atan(|v_x| / v_y)`` [rad]
        (from the vertical and horizontal shares; the leg angle is :attr:`liftoff_angle`)."""
        if not self.ok or self.vertical <= 0:
            return math.nan
        return math.atan(math.sqrt(self.horizontal / self.vertical))

    @property
    def balance_residual(self) -> float:
        """``vertical + horizontal + rotational + dissipated + potential - 1`` [-]."""
        return self.vertical + self.horizontal + self.rotational + self.dissipated + self.potential - 1.0

    def to_dict(self) -> dict:

        """JSON-ready dictionary (degrees, dB and percent at this edge, SI otherwise)."""
        return {
            "touchdown_angle_deg": math.degrees(self.angle), "touchdown_speed_m_s": self.speed, "ok": self.ok,
            "vertical_pct": 100 * self.vertical, "horizontal_pct": 100 * self.horizontal,
            "rotational_pct": 100 * self.rotational, "lost_pct": 100 * self.lost,
            "dissipated_pct": 100 * self.dissipated, "potential_pct": 100 * self.potential,
            "liftoff_angle_deg": math.degrees(self.liftoff_angle), "mu_required": self.mu_required,
            "balance_residual_pct": 100 * self.balance_residual, "failure": self.failure,
            "velocity_angle_deg": math.degrees(self.velocity_angle), "touchdown_loss_pct": 100 * self.touchdown_loss,
            "liftoff_loss_pct": 100 * self.liftoff_loss,
        }


def _trapz(y: np.ndarray, t: np.ndarray) -> float:
    return float(np.sum(0.5 * (y[1:] + y[:-1]) * np.diff(t)))


def stance_from_touchdown(robot: Robot, angle: float, speed: float) -> ImpactOutcome:
    """Simulate one touchdown at ``angle`` [rad] and vertical ``speed`` [m/s] through liftoff.

    Parameters
    ----------
    robot : Robot
        Robot parameters (its friction coefficient is raised to
        :data:`HIGH_FRICTION` so the required friction is reported).
    angle : float
        Leg angle at touchdown [rad], ``|angle| < pi/2``.
    speed : float
        Downward vertical speed at touchdown [m/s], > 0.
    """
    if not (math.isfinite(angle) and abs(angle) < math.pi / 2):
        raise ValueError(f"angle = {angle!r} rad is not allowed: |angle| must be below pi/2")
    if not (math.isfinite(speed) and speed > 0):
        raise ValueError(f"speed = {speed!r} m/s is not allowed: it must be finite and > 0")
    rob = robot.replace(mu_friction=HIGH_FRICTION)
    m = hopper_model()
    p = rob.to_vector()
    y0 = rob.l_f0 * math.cos(angle) + _CLEARANCE
    z0 = (0.0, y0, float(angle), 0.0, -float(speed), 0.0)
    hop, _ = simulate_hop(rob, NoThrust(), ApexState(z=z0, thrust=(0.0, 0.0)), options=_OPTIONS)
    nan = math.nan
    phases = {ph.phase: ph for ph in hop.phases}
    if "stance" not in phases or "liftoff_angle" not in hop.info:
        return ImpactOutcome(angle, speed, False, nan, nan, nan, nan, nan, nan, nan, nan,
                             failure=hop.failure or "no liftoff")
    drop, st = phases["drop"], phases["stance"]
    q_td = np.array([drop.x[-1], drop.y[-1], 0.0, drop.theta[-1]])
    qd_td = np.array([drop.vx[-1], drop.vy[-1], 0.0, drop.omega[-1]])
    ke_td = float(m.kinetic_energy(q_td, qd_td, p))
    _, _, e_td = m.touchdown(q_td, qd_td, p)
    q_st = np.vstack([st.x, st.y, st.r, st.theta])
    qd_st = np.vstack([st.vx, st.vy, st.rdot, st.omega])
    n = st.t.size
    damping = np.asarray(m.damping_power.map(n)(q_st, qd_st, p)).ravel()
    drag = np.asarray(m.drag_power.map(n)(q_st, qd_st, p)).ravel()
    q_lo, qd_lo_minus = q_st[:, -1], qd_st[:, -1]
    qd_lo, e_lo = m.liftoff(q_lo, qd_lo_minus, p)
    qd_lo = np.asarray(qd_lo).ravel()
    pe = lambda q, qd: float(m.locomotion_energy(q, qd, p) - m.kinetic_energy(q, qd, p))  # noqa: E731
    d_pe = pe(q_lo, qd_lo) - pe(q_td, qd_td)
    vert = 0.5 * rob.m_total * qd_lo[1] ** 2 / ke_td
    horiz = 0.5 * rob.m_total * qd_lo[0] ** 2 / ke_td
    rot = 0.5 * rob.I_0 * qd_lo[3] ** 2 / ke_td
    dissipated = (float(e_td) + float(e_lo) + _trapz(damping, st.t) + _trapz(drag, st.t)) / ke_td
    mu = max(float(hop.info.get("mu_touchdown", 0.0)), float(hop.info.get("mu_stance", 0.0)))
    return ImpactOutcome(angle=float(angle), speed=float(speed), ok=True, vertical=vert, horizontal=horiz,
                         rotational=rot, lost=1.0 - vert - horiz - rot, dissipated=dissipated, potential=d_pe / ke_td,
                         liftoff_angle=float(hop.info["liftoff_angle"]), mu_required=mu,
                         touchdown_loss=float(e_td) / ke_td, liftoff_loss=float(e_lo) / ke_td)


def _cell(args) -> ImpactOutcome:
    robot, angle, speed = args
    return stance_from_touchdown(robot, angle, speed)


@dataclass(frozen=True)
class ImpactMap:
    """The impact map over a grid of touchdown angles and speeds.

    Attributes
    ----------
    angles : ndarray (na,)
        Touchdown angles [rad].
    speeds : ndarray (ns,)
        Touchdown speeds [m/s].
    outcomes : tuple of ImpactOutcome
        Row-major over (speed, angle).
    tolerance : float or None
        Touchdown-angle tolerance of the control spec [rad] (marked on the plots).
    inputs : dict
        Robot and version.
    """

    angles: np.ndarray
    speeds: np.ndarray
    outcomes: tuple[ImpactOutcome, ...]
    tolerance: float | None = None
    inputs: dict = field(default_factory=dict)

    __repr__ = compact_repr

    def field(self, name: str) -> np.ndarray:
        """A quantity of the outcomes as a (ns, na) array.

        Parameters
        ----------
        name : str
            A field of :class:`ImpactOutcome` or ``"balance_residual"``.

        Returns
        -------
        numpy.ndarray
            One row per touchdown speed, one column per touchdown angle [the field's unit].

        Raises
        ------
        ValueError
            ``name`` is not a field (the message lists them).
        """
        if name not in ImpactOutcome.__dataclass_fields__ and name != "balance_residual":
            raise ValueError(f"unknown field {name!r}; valid: vertical, horizontal, rotational, lost, dissipated, "
                             "potential, liftoff_angle, mu_required, balance_residual")
        return np.array([getattr(o, name) for o in self.outcomes]).reshape(self.speeds.size, self.angles.size)

    def to_dict(self) -> dict:

        """JSON-ready dictionary (degrees, dB and percent at this edge, SI otherwise)."""
        return {"kind": "impact_map", **self.inputs,
                "tolerance_deg": None if self.tolerance is None else math.degrees(self.tolerance),
                "angles_deg": np.degrees(self.angles), "speeds_m_s": self.speeds,
                "outcomes": [o.to_dict() for o in self.outcomes]}

    @styled
    def plot(self):
        """Contour plots of the energy split, liftoff angle and required friction; returns the figure."""
        plt = pyplot()

        panels = [("vertical", "vertical KE at LO [% of TD KE]", 100.0),
                  ("horizontal", "horizontal KE at LO [%]", 100.0), ("rotational", "rotational KE at LO [%]", 100.0),
                  ("lost", "lost (rest) [%]", 100.0), ("liftoff_angle", "liftoff angle [deg]", 180.0 / math.pi),
                  ("mu_required", "required friction coefficient [-]", 1.0)]
        fig, axes = plt.subplots(2, 3, figsize=(13, 7.5), sharex=True, sharey=True)
        A, S = np.meshgrid(np.degrees(self.angles), self.speeds)
        for ax, (name, label, scale) in zip(axes.ravel(), panels):
            data = self.field(name) * scale
            if name == "mu_required":  # grows without bound near the early-liftoff edge: show 0..3
                cs = ax.contourf(A, S, data, levels=np.linspace(0.0, 3.0, 13), cmap="viridis", extend="max")
            else:
                cs = ax.contourf(A, S, data, levels=12, cmap="viridis")
            ax.contour(A, S, data, levels=cs.levels, colors="k", linewidths=0.3)
            fig.colorbar(cs, ax=ax, label=label[label.rindex("["):])
            ax.set_title(label)
            if self.tolerance is not None:
                ax.axvline(math.degrees(self.tolerance), color="tab:red", ls="--", lw=1.2,
                           label=f"spec tolerance {math.degrees(self.tolerance):g} deg")
            ax.plot([10.0], [6.0], marker="x", color="k", ms=8, mew=2)
        for ax in axes[-1]:
            ax.set_xlabel("touchdown angle [deg]")
        for ax in axes[:, 0]:
            ax.set_ylabel("touchdown speed [m/s]")
        axes[-1, -1].plot([], [], "x", color="k", label="the paper's reference point (6 m/s, 10 deg)")
        legend_outside(axes[-1, -1], where="below", min_entries=1, ncol=2)
        return finish(fig, title="Impact mechanics: where the touchdown kinetic energy goes, over touchdown angle "
                                 "and speed")

    def save(self, out_dir: str | Path) -> dict[str, Path]:
        """Write ``impact_map.json`` and ``impact_map.png`` (atomically).

        Parameters
        ----------
        out_dir : str or Path
            The output folder.

        Returns
        -------
        dict of str to Path
            ``{"json": ..., "plot": ...}``.
        """
        out = Path(out_dir)
        paths = {"json": atomic_write_json(out / "impact_map.json", self.to_dict())}
        paths["plot"] = atomic_savefig(self.plot(), out / "impact_map.png", dpi=110)
        return paths


def impact_map(robot: Robot, angles=None, speeds=None, *, tolerance: float | None = None,
               workers: int = 1) -> ImpactMap:
    """The impact map over touchdown angles [rad] and speeds [m/s].

    Parameters
    ----------
    robot : Robot
    angles : sequence of float, optional
        Default 0 to 15 deg in 1 deg steps.
    speeds : sequence of float, optional
        Default 1 to 8 m/s in 0.5 m/s steps.
    tolerance : float, optional
        Touchdown-angle tolerance to mark [rad].
    workers : int
        Processes for the grid (1: this process).
    """
    from mhrtrajopt import __version__

    angles = np.radians(np.arange(0.0, 15.0 + 1e-9, 1.0)) if angles is None else np.asarray(angles, dtype=float)
    speeds = np.arange(1.0, 8.0 + 1e-9, 0.5) if speeds is None else np.asarray(speeds, dtype=float)
    jobs = [(robot, float(a), float(s)) for s in speeds for a in angles]
    if workers <= 1:
        outcomes = [_cell(j) for j in jobs]
    else:
        with ProcessPoolExecutor(max_workers=workers) as pool:
            outcomes = list(pool.map(_cell, jobs, chunksize=8))
    inputs = {"version": __version__, "robot": robot.to_dict(), "friction_used": HIGH_FRICTION}
    return ImpactMap(angles=angles, speeds=speeds, outcomes=tuple(outcomes), tolerance=tolerance, inputs=inputs)
