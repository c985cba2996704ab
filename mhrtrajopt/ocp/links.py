"""Named links between the phases of the hop NLP.

A link is a small object that adds labelled constraint rows to the NLP under
construction (a :class:`~mhrtrajopt.ocp.builder.BuildContext`): the guard and
reset map of a transition, the apex conditions, periodicity, the distance
per hop. The builder composes them; a problem kind is the list of links it
uses (:func:`default_links`). Every row's label names the hop and the link, so
a failed solve can say where it failed.

All links read the model through its interface
(:class:`~mhrtrajopt.model.protocol.HopModel`), never by state index.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Protocol

import numpy as np

if TYPE_CHECKING:  # pragma: no cover
    from mhrtrajopt.ocp.builder import BuildContext

__all__ = [
    "Link",
    "StartApex",
    "HopContinuity",
    "TransitionLink",
    "EndApex",
    "Periodicity",
    "DistancePerHop",
    "default_links",
]


class Link(Protocol):
    """What every link provides."""

    name: str

    def add(self, ctx: "BuildContext") -> None:
        """Add this link's rows to the NLP under construction.

        Parameters
        ----------
        ctx : BuildContext
            The NLP under construction.
        """
        ...


@dataclass(frozen=True)
class StartApex:
    """The first hop starts at an apex at ``h_start``: ``x = 0``, ``vy = 0``, foot clearance ``h_start``.

    A vertical hop also starts with the model's ``vertical_states`` at 0 and,
    with the motor lag, with its actuators' vertical residual at 0 (equal pair thrusts).
    """

    vertical: bool
    name: str = "start apex"

    def add(self, ctx: "BuildContext") -> None:
        """Add the start-apex rows (``x``, ``vy``, foot clearance; upright and equal thrusts when vertical).

        Parameters
        ----------
        ctx : BuildContext
            The NLP under construction.
        """
        block = ctx.block(0, "drop")
        x0 = block.start
        layout = block.phase.model.state
        if "x" in layout:  # (a model restricted to a vertical hop has no horizontal position)
            ctx.G.add("hop 0 start: x = 0", layout.get(x0, "x"))
        ctx.G.add("hop 0 start: apex (vy = 0)", layout.get(x0, "vy"))
        ctx.G.add("hop 0 start: foot clearance = h_start", ctx.observe(block, 0, "foot_y") - ctx.h_start)
        if self.vertical:
            names = ctx.model.vertical_states
            ctx.G.add(f"hop 0 start: upright and still ({', '.join(names)} = 0)", layout.pick(x0, list(names)))
            if ctx.lag:
                ctx.G.add("hop 0 start: equal pair thrusts", ctx.model.actuators.vertical(ctx.forces_at(block, 0)))


@dataclass(frozen=True)
class HopContinuity:
    """Hop ``hop`` starts where hop ``hop - 1`` reached its apex (the whole state)."""

    hop: int
    name: str = "hop continuity"

    def add(self, ctx: "BuildContext") -> None:
        """Add the rows ``start of hop hop = apex of hop hop - 1`` (the whole phase state).

        Parameters
        ----------
        ctx : BuildContext
            The NLP under construction.
        """
        ctx.G.add(f"hop {self.hop} start = hop {self.hop - 1} apex",
                  ctx.block(self.hop, "drop").start - ctx.block(self.hop - 1, "rebound").end)


@dataclass(frozen=True)
class TransitionLink:
    """The model's transition ``transition`` of hop ``hop``, linking two phases.

    Its guard ends the source phase, its reset map starts the target phase, the actual thrust is
    continuous (with the lag), and the impulse checks and end conditions hold.
    """

    hop: int
    transition: str

    @property
    def name(self) -> str:
        """The transition's name (``touchdown``, ``liftoff``, ``apex``)."""
        return self.transition

    def add(self, ctx: "BuildContext") -> None:
        """Add the transition's rows (guard, end conditions, reset map, thrust continuity, impulse checks).

        Also reports the transition's energy loss and impulse (and the foot position at a touchdown).

        Parameters
        ----------
        ctx : BuildContext
            The NLP under construction.
        """
        tr = ctx.model.transitions[self.transition]
        i = self.hop
        src = ctx.block(i, tr.source)
        F_end = ctx.forces_at(src, -1)
        if tr.name == "apex":
            ctx.G.add(f"hop {i} apex guard: {tr.guard_label}", tr.guard(src.mech_end, F_end, ctx.p, src.c))
            return
        dst = ctx.block(i, tr.target)
        x_minus = src.mech_end
        guard = tr.guard(x_minus, F_end, ctx.p, src.c)
        ctx.G.add(f"hop {i} {tr.name} guard: {tr.guard_label}", guard)
        x_plus, c_plus, loss, impulse = tr.reset(x_minus, ctx.p, src.c)
        rows = [] if tr.end_conditions is None else [tr.end_conditions(x_minus, ctx.p, src.c)]
        for label, row in zip(tr.end_labels, rows):
            ctx.G.add(f"hop {i} {tr.name}: {label}", row, 0.0, np.inf)
        ctx.G.add(f"hop {i} {tr.name} map", dst.mech_start - x_plus)
        if ctx.lag:
            ctx.G.add(f"hop {i} thrust continuous at {tr.name}", dst.forces_start - src.forces_end)
        if tr.impulse_checks is not None:
            g = tr.impulse_checks(x_minus, ctx.p, src.c)
            for k, label in enumerate(tr.impulse_labels):
                ctx.G.add(f"hop {i} {label}", g[k], 0.0, np.inf)
        ctx.report[f"h{i}.E_{_short(tr.name)}"] = loss
        ctx.report[f"h{i}.{tr.name}_impulse_x"] = impulse[0]
        ctx.report[f"h{i}.{tr.name}_impulse_y"] = impulse[1]
        if tr.target == "stance":
            ctx.report[f"h{i}.foot_x"] = c_plus[0]


def _short(name: str) -> str:
    return {"touchdown": "TD", "liftoff": "LO"}.get(name, name)


@dataclass(frozen=True)
class EndApex:
    """The last hop ends at an apex with foot clearance ``h_end``."""

    hop: int
    name: str = "end apex"

    def add(self, ctx: "BuildContext") -> None:
        """Add the row ``foot clearance at the last apex = h_end``.

        Parameters
        ----------
        ctx : BuildContext
            The NLP under construction.
        """
        block = ctx.block(self.hop, "rebound")
        ctx.G.add(f"hop {self.hop} apex: foot clearance = h_end", ctx.observe(block, -1, "foot_y") - ctx.h_end)


@dataclass(frozen=True)
class Periodicity:
    """The last apex equals the first in the model's ``periodic_states`` (and the actual thrust, with the lag)."""

    name: str = "periodicity"

    def add(self, ctx: "BuildContext") -> None:
        """Add the rows ``last apex = first apex`` in the periodic states (and the thrust, with the lag).

        Parameters
        ----------
        ctx : BuildContext
            The NLP under construction.
        """
        first = ctx.block(0, "drop")
        last = ctx.block(ctx.n_hops - 1, "rebound")
        names = list(ctx.model.periodic_states) + (list(ctx.model.actuators.layout.names) if ctx.lag else [])
        layout = first.phase.state
        text = ", ".join(ctx.model.periodic_states) + (" (and thrust)" if ctx.lag else "")
        ctx.G.add(f"periodic: {text} at apex", layout.pick(last.end, names) - layout.pick(first.start, names))


@dataclass(frozen=True)
class DistancePerHop:
    """The apex moves ``distance`` (an NLP parameter) per hop."""

    name: str = "distance per hop"

    def add(self, ctx: "BuildContext") -> None:
        """Add the row ``x(last apex) - x(first apex) = distance``.

        Parameters
        ----------
        ctx : BuildContext
            The NLP under construction.
        """
        first = ctx.block(0, "drop")
        last = ctx.block(ctx.n_hops - 1, "rebound")
        layout = first.phase.state
        ctx.G.add("periodic: distance per hop", layout.get(last.end, "x") - layout.get(first.start, "x") - ctx.distance)


def hop_links(hop: int, last: bool) -> list[Link]:
    """The links inside hop ``hop`` (touchdown, liftoff, apex; the end apex for the last hop)."""
    links: list[Link] = [TransitionLink(hop, "touchdown"), TransitionLink(hop, "liftoff"), TransitionLink(hop, "apex")]
    if last:
        links.append(EndApex(hop))
    return links


def default_links(n_hops: int, *, vertical: bool, periodic: bool) -> list[tuple[int | None, Link]]:
    """The links of a problem kind, each with the hop after whose phases it is added (None: after all hops).

    Parameters
    ----------
    n_hops : int
        Number of hops.
    vertical : bool
        A vertical hop (upright start; no distance row).
    periodic : bool
        The last apex repeats the first (adds :class:`Periodicity` and, unless vertical,
        :class:`DistancePerHop`).

    Returns
    -------
    list of tuple of (int or None, Link)
    """
    out: list[tuple[int | None, Link]] = []
    for i in range(n_hops):
        out.append((i, StartApex(vertical) if i == 0 else HopContinuity(i)))
        out += [(i, link) for link in hop_links(i, i == n_hops - 1)]
    if periodic:
        out.append((None, Periodicity()))
        if not vertical:  # a vertical hop keeps x: a distance row would be implied by the others
            out.append((None, DistancePerHop()))
    return out
