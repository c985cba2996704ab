"""Named points of a hop NLP and the named quantities there, for user constraints and objectives.

A point is written ``"<phase>.<where>"`` with ``where`` one of ``start``,
``end`` or ``all`` (every collocation point of the phase), optionally
prefixed by a hop, ``"hop1.stance.all"``; without a hop it applies to every
hop of the problem. The quantities at a point (:class:`Quantities`) are the
model's observation entries (``x, y, theta, r, vx, vy, omega, rdot, U1, U2,
Fx, Fy, foot_x, foot_y``), the actual actuator forces by name (``F12``,
``F34`` for the hopper), their commands (``F12_cmd``, with the motor lag),
the phase duration ``duration`` [s], the time since the phase started ``t``
[s], ``cm_height`` (the centre-of-mass height, ``y``) and the robot's
parameters through :meth:`Quantities.param`. Each is a CasADi expression (a
row over the points for ``all``).
"""

from __future__ import annotations

import enum
import re
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import casadi as ca
import numpy as np

from mhrtrajopt.errors import InvalidInput
from mhrtrajopt.model.protocol import HOP_PHASES, OBSERVATION

if TYPE_CHECKING:  # pragma: no cover
    from mhrtrajopt.ocp.builder import BuildContext, PhaseBlock

__all__ = ["Where", "PointSpec", "parse_point", "Quantities", "quantities_at", "quantity_names", "QUANTITY_UNITS"]


class Where(str, enum.Enum):
    """Which points of a phase."""

    START = "start"
    END = "end"
    ALL = "all"


@dataclass(frozen=True)
class PointSpec:
    """A parsed point: hop (None = every hop), phase name and which of its points."""

    hop: int | None
    phase: str
    where: Where

    def __str__(self) -> str:
        return ("" if self.hop is None else f"hop{self.hop}.") + f"{self.phase}.{self.where.value}"


_POINT = re.compile(r"^(?:hop(?P<hop>\d+)\.)?(?P<phase>[a-z_]+)\.(?P<where>[a-z]+)$")


def parse_point(text: str, *, field: str = "at", n_hops: int | None = None) -> PointSpec:
    """Parse ``"[hopN.]<phase>.<start|end|all>"``; errors name the field and list what is allowed.

    Parameters
    ----------
    text : str
        The point, e.g. ``"rebound.end"`` or ``"hop1.stance.all"``.
    field : str, optional
        How the caller names the value, for messages.
    n_hops : int, optional
        Number of hops of the problem (when given, ``hopN`` must be below it).

    Returns
    -------
    PointSpec

    Raises
    ------
    InvalidInput
        ``text`` is not a point of the hop, or names a hop the problem does not have.
    """
    m = _POINT.match(str(text).strip()) if isinstance(text, str) else None
    allowed = (f"'<phase>.<where>' or 'hop<N>.<phase>.<where>' with phase one of {', '.join(HOP_PHASES)} "
               f"and where one of {', '.join(w.value for w in Where)}")
    if m is None or m["phase"] not in HOP_PHASES or m["where"] not in {w.value for w in Where}:
        raise InvalidInput(f"{field} = {text!r} is not a point of the hop; allowed: {allowed}")
    hop = None if m["hop"] is None else int(m["hop"])
    if hop is not None and n_hops is not None and hop >= n_hops:
        raise InvalidInput(f"{field} = {text!r}: the problem has hops 0..{n_hops - 1}")
    return PointSpec(hop=hop, phase=m["phase"], where=Where(m["where"]))


#: Units of the quantities beside the observation and the actuators.
QUANTITY_UNITS = {"duration": "s", "t": "s", "cm_height": "m"}


def quantity_names(model: Any, lag: bool) -> dict[str, str]:
    """Every quantity name available at a point of ``model``'s phases, with its unit.

    Parameters
    ----------
    model : HopModel
        The model (its observation and actuators).
    lag : bool
        With the motor lag the commanded forces ``<actuator>_cmd`` are quantities too.

    Returns
    -------
    dict of str to str
        Unit by quantity name.
    """
    names = dict(zip(OBSERVATION.names, OBSERVATION.units))
    for v in model.actuators.layout:
        names[v.name] = v.unit
        if lag:
            names[f"{v.name}_cmd"] = v.unit
    names.update(QUANTITY_UNITS)
    return names


class Quantities:
    """Named symbolic quantities at the points of one phase block (see the module docstring)."""

    def __init__(self, values: dict[str, ca.SX], params: dict[str, ca.SX]) -> None:
        self._values = values
        self._params = params

    @property
    def names(self) -> tuple[str, ...]:
        """The quantity names."""
        return tuple(self._values)

    def __getitem__(self, name: str) -> ca.SX:
        try:
            return self._values[name]
        except KeyError:
            raise KeyError(f"unknown quantity {name!r}; valid: {', '.join(self._values)}") from None

    def __getattr__(self, name: str) -> ca.SX:
        if name.startswith("_"):
            raise AttributeError(name)
        try:
            return self._values[name]
        except KeyError:
            raise AttributeError(f"unknown quantity {name!r}; valid: {', '.join(self._values)}") from None

    def param(self, name: str) -> ca.SX:
        """The robot parameter ``name`` (symbolic: a solve-time number).

        Parameters
        ----------
        name : str
            A parameter name of the model.

        Returns
        -------
        casadi.SX

        Raises
        ------
        KeyError
            No such parameter (the message lists them).
        """
        try:
            return self._params[name]
        except KeyError:
            raise KeyError(f"unknown robot parameter {name!r}; valid: {', '.join(self._params)}") from None


def quantities_of_trajectory(traj: Any, robot: Any, model: Any, where: Where) -> Quantities:
    """The named quantities, numerically, at the samples ``where`` of a (re-simulated) phase trajectory.

    The same names as :func:`quantities_at`, so a constraint written for the optimiser can be
    evaluated on a simulation (the verification does).
    """
    obs = traj.observation(robot)
    index = {Where.START: [0], Where.END: [traj.t.size - 1], Where.ALL: list(range(traj.t.size))}[where]
    values = {n: np.asarray(v, dtype=float)[index] for n, v in obs.items()}
    forces = np.asarray(model.actuators.command.map(traj.t.size)(traj.U1[None, :], traj.U2[None, :]),
                        dtype=float).reshape(-1, traj.t.size)
    for k, v in enumerate(model.actuators.layout):
        values[v.name] = forces[k][index]
    values["duration"] = np.full(len(index), traj.duration)
    values["t"] = (np.asarray(traj.t) - traj.t[0])[index]
    values["cm_height"] = values["y"]
    params = dict(zip(robot.model.parameter_names, robot.to_vector()))
    return Quantities(values, params)


def columns(block: "PhaseBlock", where: Where) -> list[int]:
    """Columns of a block's state points for ``where``."""
    K = block.grid.X.shape[1]
    return {Where.START: [0], Where.END: [K - 1], Where.ALL: list(range(K))}[where]


def quantities_at(ctx: "BuildContext", block: "PhaseBlock", cols: list[int]) -> Quantities:
    """The named quantities at columns ``cols`` of ``block``.

    Parameters
    ----------
    ctx : BuildContext
        The NLP under construction.
    block : PhaseBlock
        The phase block.
    cols : list of int
        Grid columns of the block.

    Returns
    -------
    Quantities
    """
    obs = ctx.observations(block, cols)
    values = {n: obs[i, :] for i, n in enumerate(OBSERVATION.names)}
    act = ctx.model.actuators.layout
    n = act.size
    for k, v in enumerate(act):
        values[v.name] = (block.grid.X[-n + k, cols] if ctx.lag else block.grid.U[k, cols])
        if ctx.lag:
            values[f"{v.name}_cmd"] = block.grid.U[k, cols]
    values["duration"] = ca.repmat(block.T, 1, len(cols))
    values["t"] = block.T * ca.DM(np.asarray(block.grid.tau)[cols]).T
    values["cm_height"] = values["y"]
    params = {name: ctx.p[i] for i, name in enumerate(ctx.model.parameter_names)}
    return Quantities(values, params)


def blocks_at(ctx: "BuildContext", point: PointSpec) -> list["PhaseBlock"]:
    """The blocks a point refers to (one per hop, or the given hop's)."""
    hops = range(ctx.n_hops) if point.hop is None else [point.hop]
    return [ctx.block(i, point.phase) for i in hops]
