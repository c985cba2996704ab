"""One look for every figure the toolbox writes: style, readable names, legends out of the data, captions.

Every figure function of the package runs under :func:`styled` (a
``matplotlib.rc_context``: nothing global is changed, a user's own rcParams
are left alone outside the call), titles its figure, labels each axis with
its unit in brackets, puts legends where they cover no data
(:func:`legend_outside`), explains its terms on the figure (:func:`finish`
with a caption) and shows an axis whose data only differ by numerical noise
as flat (:func:`flat_if_noise`).
"""

from __future__ import annotations

import functools
import textwrap
from typing import Any, Callable, TypeVar

import numpy as np

__all__ = ["STYLE", "PHASE_COLOURS", "PHASE_NAMES", "LEDGER_NAMES", "LEDGER_INPUTS", "LEDGER_LOSSES",
           "LEDGER_CAPTION", "styled", "legend_outside", "flat_if_noise", "finish"]

F = TypeVar("F", bound=Callable[..., Any])

#: rcParams of every figure (applied with ``matplotlib.rc_context`` around each figure function).
STYLE: dict[str, Any] = {
    "figure.titlesize": 11,
    "axes.titlesize": 9.5,
    "axes.labelsize": 9,
    "xtick.labelsize": 8,
    "ytick.labelsize": 8,
    "legend.fontsize": 8,
    "legend.framealpha": 0.9,
    "axes.grid": True,
    "grid.alpha": 0.3,
    "grid.linewidth": 0.6,
    "lines.linewidth": 1.3,
    # no "+1.234e3" offsets and no "1e-16" multipliers in a corner of the axis: tick labels carry the values
    "axes.formatter.useoffset": False,
    "axes.formatter.limits": (-4, 5),
    "image.cmap": "viridis",
    # laid out at the resolution most figures are saved with (110 dpi): the layout's text measurements are
    # then the drawing's too (matplotlib caches them by dpi), so saving costs less (the optimiser's three
    # figures of a hop: 1.03 -> 0.91 s CPU, medians of 8 alternating); other dpi are laid out as before
    "figure.dpi": 110,
}

#: Background of each phase in time plots.
PHASE_COLOURS = {"drop": "#dbe9f6", "stance": "#f6dcdc", "rebound": "#e2f3df", "flight": "#dbe9f6"}
#: What each phase is, for legends.
PHASE_NAMES = {"drop": "drop (apex to touchdown)", "stance": "stance (foot on the ground)",
               "rebound": "rebound (liftoff to apex)", "flight": "flight"}

#: The nine ledger terms in words (the model page defines each one).
LEDGER_NAMES = {
    "E_d": "thrust work in the drop",
    "E_s": "thrust work in stance",
    "E_r": "thrust work in the rebound",
    "E_FDd": "air drag in the drop",
    "E_TD": "touchdown impact (foot stopped)",
    "E_mech": "band damping in stance",
    "E_FDs": "air drag in stance",
    "E_LO": "liftoff impact (leg hits its stop)",
    "E_FDr": "air drag in the rebound",
}
#: Ledger terms that put energy in (thrust work) and that take it out (losses).
LEDGER_INPUTS = ("E_d", "E_s", "E_r")
LEDGER_LOSSES = ("E_FDd", "E_TD", "E_mech", "E_FDs", "E_LO", "E_FDr")
#: How to read a ledger figure.
LEDGER_CAPTION = (
    "Energy ledger of a hop, apex to apex: the change of mechanical energy LE_end - LE_start equals the inputs "
    "minus the losses. Inputs are the work of the rotor thrust in each phase. Losses: air drag (k_drag |v|^3 "
    "integrated), the touchdown impact (plastic: the foot stops), damping in the elastic bands (b_stance r'^2 "
    "integrated) and the liftoff impact (the body hits the leg's hard stop). Every bar is a magnitude [J]."
)


def styled(func: F) -> F:
    """Run a figure function under :data:`STYLE` (a ``matplotlib.rc_context``; nothing global changes).

    Parameters
    ----------
    func : callable
        A function that draws and returns a matplotlib figure.

    Returns
    -------
    callable
        ``func`` wrapped: the same arguments and result, drawn in the style.
    """

    @functools.wraps(func)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        import matplotlib

        with matplotlib.rc_context(STYLE):
            return func(*args, **kwargs)

    return wrapper


def legend_outside(ax: Any, *, where: str = "right", min_entries: int = 2, **kwargs: Any) -> Any:
    """A legend of ``ax`` beside the axes (``where = "right"``) or under it (``"below"``), off the data.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        The axes whose labelled artists the legend lists.
    where : {"right", "below"}
        Beside the axes, top-aligned, or centred under them (below the axis label).
    min_entries : int
        The fewest labelled artists that get a legend (one line needs none: its
        axis label names it).
    **kwargs : dict
        Passed on to ``Axes.legend`` (e.g. ``ncol``).

    Returns
    -------
    matplotlib.legend.Legend or None
        The legend, or None when ``ax`` has fewer than ``min_entries`` labelled artists.

    Raises
    ------
    ValueError
        ``where`` is neither ``"right"`` nor ``"below"``.
    """
    handles, labels = ax.get_legend_handles_labels()
    if len(handles) < min_entries:
        return None
    if where == "right":
        place = {"loc": "upper left", "bbox_to_anchor": (1.01, 1.0), "borderaxespad": 0.0}
    elif where == "below":
        place = {"loc": "upper center", "bbox_to_anchor": (0.5, -0.2), "borderaxespad": 0.0,
                 "ncol": min(len(handles), 3)}
    else:
        raise ValueError(f"where = {where!r} is not allowed: 'right' or 'below'")
    return ax.legend(handles, labels, **{**place, **kwargs})


def flat_if_noise(ax: Any, *, noise: float, half_span: float, note: str | None = None) -> bool:
    """Show ``ax`` as flat when its lines vary by less than ``noise`` (numerical noise, not data).

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        The axes, with its lines drawn.
    noise : float
        The largest spread of the lines' y values that is noise [the axis's display unit].
    half_span : float
        Half the y range of a flattened axis, around its value [the axis's display unit].
    note : str, optional
        Written on a flattened axis (e.g. "0 throughout: the hop is vertical").

    Returns
    -------
    bool
        True when the axis was flattened: every line then lies at the lines'
        median (0 when that is within ``noise`` of 0), the y range is
        ``centre +- half_span``, and no offset or multiplier text appears.
    """
    ys = [np.asarray(line.get_ydata(), dtype=float) for line in ax.get_lines()]
    ys = [y[np.isfinite(y)] for y in ys if np.size(y)]
    ys = [y for y in ys if y.size]
    if not ys:
        return False
    y = np.concatenate(ys)
    if float(np.ptp(y)) >= noise:
        return False
    centre = float(np.median(y))
    centre = 0.0 if abs(centre) < noise else centre
    for line in ax.get_lines():
        data = np.asarray(line.get_ydata(), dtype=float)
        line.set_ydata(np.where(np.isfinite(data), centre, data))
    ax.set_ylim(centre - half_span, centre + half_span)
    if note:
        ax.text(0.5, 0.85, note, transform=ax.transAxes, ha="center", va="top", fontsize=8, color="0.3")
    return True


def _caption(fig: Any, caption: str, fontsize: float) -> Any:
    """``caption`` as figure text at the bottom left, wrapped to the figure's width (measured, not guessed)."""
    width_px = 0.95 * fig.bbox.width  # a margin: text widths vary a little with the saving dpi
    chars = max(30, int(fig.get_size_inches()[0] * 72 / (0.5 * fontsize)))
    text = fig.text(0.015, 0.01, "", ha="left", va="bottom", fontsize=fontsize, color="0.25")
    renderer = fig.canvas.get_renderer()
    while True:
        text.set_text("\n".join(textwrap.fill(p, chars) for p in caption.split("\n")))
        if text.get_window_extent(renderer).width <= width_px or chars <= 30:
            return text
        chars = int(chars * 0.93)


def finish(fig: Any, *, title: str | None = None, caption: str | None = None, fontsize: float = 8.0) -> Any:
    """Lay ``fig`` out with its suptitle and a caption under the axes.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        The drawn figure.
    title : str, optional
        The figure's suptitle.
    caption : str, optional
        What the figure shows and how to read it; wrapped to the figure's
        width (measured on the figure) and placed under the axes.
    fontsize : float
        Font size of the caption [pt].

    Returns
    -------
    matplotlib.figure.Figure
        ``fig``, laid out (``tight_layout`` above the caption).
    """
    if title:
        fig.suptitle(title)
    bottom = 0.0
    if caption:
        text = _caption(fig, caption, fontsize)
        height_px = text.get_window_extent(fig.canvas.get_renderer()).height
        bottom = min(0.5, (height_px + 0.12 * fig.dpi) / fig.bbox.height)
    fig.tight_layout(rect=(0.0, bottom, 1.0, 1.0))
    _no_placeholder_engine(fig)
    return fig


def _no_placeholder_engine(fig: Any) -> None:
    """Drop the do-nothing layout engine ``tight_layout`` leaves on ``fig`` (so saving draws it once, not twice).

    ``Figure.tight_layout`` ends with ``set_layout_engine("none")``, which keeps a placeholder engine; with
    any engine set, ``savefig`` draws the whole figure once more before drawing it into the file. Without
    the placeholder the file is the same to the byte and saving costs half (measured: the three optimiser
    figures of a hop 1.26 -> 0.70 s). Left alone when the user's rcParams ask for an automatic layout.
    """
    import matplotlib as mpl
    from matplotlib.layout_engine import PlaceHolderLayoutEngine

    if isinstance(fig.get_layout_engine(), PlaceHolderLayoutEngine) and not (
            mpl.rcParams["figure.autolayout"] or mpl.rcParams["figure.constrained_layout.use"]):
        fig.set_layout_engine(None)
