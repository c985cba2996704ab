"""A model restricted to a subspace of its states and actuators (the vertical hop, say).

A vertical hop of the two-body hopper never leaves the subspace
``x = theta = vx = omega = 0`` with equal pair thrusts: the full model carries
those entries along as constants. Written as equality constraints in the
optimiser they are structurally dependent rows (the upright start, the equal
pair thrusts and the periodic pitch rows imply one another), which gives
IPOPT wrong inertia and extra factorisations. :func:`restricted_model`
builds, from the model's own Functions, the same physics on the subspace
only: every Function of the restricted model is the full one composed with
the embedding of the subspace. Nothing is written twice.
"""

from __future__ import annotations

from typing import Callable, Mapping, Sequence

import casadi as ca

from mhrtrajopt.model.layout import Layout
from mhrtrajopt.model.protocol import (
    HOP_TRANSITIONS, Actuators, ModelDescription, PathCheck, PhaseModel, Transition,
)

__all__ = ["restricted_model"]


def _selector(full: Layout, kept: Sequence[str]) -> ca.DM:
    """``x_full = S x_kept`` (the dropped entries at 0)."""
    S = ca.DM.zeros(full.size, len(kept))
    for j, name in enumerate(kept):
        S[full.index(name), j] = 1.0
    return S


def restricted_model(base: ModelDescription, *, name: str, keep: Mapping[str, Sequence[str]],
                     actuators: Layout, embed: ca.Function, limit: Callable, command: ca.Function) -> ModelDescription:
    """``base`` on the subspace of the states ``keep[phase]`` and the actuators ``actuators``.

    Parameters
    ----------
    base : ModelDescription
        The full model.
    name : str
        Name of the restricted model.
    keep : mapping
        Per nominal phase, the state entries kept (the others are held at 0).
    actuators : Layout
        The restricted actuators.
    embed : casadi.Function
        ``(F_restricted) -> (F_full)``: the full actuator forces.
    limit : callable
        ``robot -> float``: the largest force of one restricted actuator [N].
    command : casadi.Function
        ``(U1, U2) -> (F_restricted)``.

    Returns
    -------
    ModelDescription
        The restricted model: the nominal phases and transitions only (the optimiser's view).
    """
    fname = name.replace("-", "_")  # CasADi Function names: letters, digits, single underscores
    n_p = len(base.parameter_names)
    p = ca.SX.sym("p", n_p)
    Fr = ca.SX.sym("F", actuators.size)
    Ff = embed(Fr)
    phases: dict[str, PhaseModel] = {}
    sel = {}
    for pname in ("drop", "stance", "rebound"):
        ph = base.phase(pname)
        kept = tuple(keep[pname])
        S = _selector(ph.state, kept)
        sel[pname] = (S, kept)
        xr = ca.SX.sym("x", len(kept))
        xf = S @ xr
        c = ca.SX.sym("c", ph.constants.size)
        pick = [ph.state.index(n) for n in kept]

        def fn(label: str, out: ca.SX, out_name: str) -> ca.Function:
            return ca.Function(f"{fname}_{pname}_{label}", [xr, Fr, p, c], [out], ["x", "F", "p", "c"], [out_name])

        checks = tuple(
            PathCheck(ch.name, ch.rows, fn(ch.function.name(), ch.function(xf, Ff, p, c), "g"), ch.violation,
                      ch.terminal, ch.optimise,
                      None if ch.scale is None else fn(ch.scale.name(), ch.scale(xf, Ff, p, c), "s"))
            for ch in ph.checks)
        phases[pname] = PhaseModel(
            name=pname, contact=ph.contact, state=Layout(tuple(ph.state[n] for n in kept)), constants=ph.constants,
            dynamics=fn("dynamics", ph.dynamics(xf, Ff, p, c)[pick], "xdot"),
            rates=fn("rates", ph.rates(xf, Ff, p, c), "rates"),
            observe=fn("observe", ph.observe(xf, Ff, p, c), "obs"),
            energy=ca.Function(f"{fname}_{pname}_energy", [xr, p, c], [ph.energy(xf, p, c)], ["x", "p", "c"], ["LE"]),
            checks=checks, policy_phase=ph.policy_phase,
        )
    transitions: dict[str, Transition] = {}
    for tname, source, target in HOP_TRANSITIONS:
        tr = base.transitions[tname]
        S, kept = sel[source]
        _, kept_t = sel[target]
        pick_t = [base.phase(target).state.index(n) for n in kept_t]
        xr = ca.SX.sym("x", len(kept))
        xf = S @ xr
        c = ca.SX.sym("c", base.phase(source).constants.size)
        x_plus, c_plus, loss, impulse = tr.reset(xf, p, c)

        def state_fn(label: str, fn: ca.Function | None) -> ca.Function | None:
            if fn is None:
                return None
            return ca.Function(f"{fname}_{tname}_{label}", [xr, p, c], [fn(xf, p, c)], ["x", "p", "c"],
                               [fn.name_out(0)])

        transitions[tname] = Transition(
            name=tname, source=source, target=target, guard_label=tr.guard_label,
            guard=ca.Function(f"{fname}_{tname}_guard", [xr, Fr, p, c], [tr.guard(xf, Ff, p, c)],
                              ["x", "F", "p", "c"], ["g"]),
            reset=ca.Function(f"{fname}_{tname}_reset", [xr, p, c], [x_plus[pick_t], c_plus, loss, impulse],
                              ["x", "p", "c"], ["x_plus", "c_plus", "energy_loss", "impulse"]),
            at_entry=tr.at_entry, entry_violation=tr.entry_violation,
            end_conditions=state_fn("end", tr.end_conditions), end_labels=tr.end_labels,
            impulse_checks=state_fn("impulse", tr.impulse_checks), impulse_labels=tr.impulse_labels,
            impulse_violation=tr.impulse_violation,
        )
    act = base.actuators
    restricted = Actuators(
        layout=actuators,
        collective=ca.Function(f"{fname}_collective", [Fr], list(act.collective(Ff)), ["F"], ["U1", "U2"]),
        command=command,
        rotor_power=ca.Function(f"{fname}_rotor_power", [Fr, p], [act.rotor_power(Ff, p)], ["F", "p"], ["power"]),
        limit=limit,
        vertical=ca.Function(f"{fname}_vertical", [Fr], [ca.SX(0, 1)], ["F"], ["res"]),
    )
    h, th, vx, om = ca.SX.sym("h"), ca.SX.sym("theta"), ca.SX.sym("vx"), ca.SX.sym("omega")
    drop_pick = [base.phase("drop").state.index(n) for n in sel["drop"][1]]
    apex = ca.Function(f"{fname}_apex_state", [h, th, vx, om, p], [base.apex_state(h, th, vx, om, p)[drop_pick]],
                       ["h", "theta", "vx", "omega", "p"], ["z"])
    return ModelDescription(
        name=name, parameter_names=base.parameter_names, phases=phases, transitions=transitions,
        actuators=restricted, drawing=base.drawing, apex_state=apex, vertical_states=(),
        periodic_states=tuple(n for n in base.periodic_states if n in sel["drop"][1]), weight=base.weight,
    )
