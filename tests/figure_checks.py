"""What every figure the toolbox writes must show a reader, checked on the matplotlib objects (not pixels).

:func:`figure_problems` lists what a figure lacks:

* a title: a suptitle, or a title on every axes that holds data;
* an axis label with its unit in brackets (``[m]``, ``[%]``, ``[-]``) on every
  axis whose tick labels are numbers (an axis of named categories, such as
  the terms of a bar chart, needs none), and a unit on every label given;
* a legend where an axes has two or more labelled artists, and no legend on
  top of the data (no data point of any axes under it);
* no offset or multiplier text in a corner of an axis (a "1e-16");
* no tick labels of one axis on top of each other, and no text cut off by
  the figure's edge.
"""

from __future__ import annotations

import re

import numpy as np

UNIT = re.compile(r"\[[^\]]+\]")
_NUMBER = re.compile(r"^[\s$]*[-\u2212+]?(\d+(\.\d*)?|\.\d+)([eE][-\u2212+]?\d+)?\s*%?[\s$]*$|^\$.*\$$")


def _has_data(ax) -> bool:
    return bool(ax.lines or ax.collections or ax.patches or ax.images)


def _is_colorbar(ax) -> bool:
    return hasattr(ax, "_colorbar") or type(ax).__name__ == "Colorbar" or getattr(ax, "_colorbar_info", None) \
        is not None


def _tick_labels(axis) -> list:
    """The tick labels an axis draws (those of the ticks inside its view)."""
    return [lab for tick in axis._update_ticks() for lab in (tick.label1, tick.label2)
            if lab.get_visible() and lab.get_text()]


def _numeric_ticks(axis) -> bool:
    texts = [t.get_text() for t in _tick_labels(axis)]
    return bool(texts) and all(_NUMBER.match(t) for t in texts)


def _data_points(ax, renderer) -> np.ndarray:
    """Display coordinates of the data of ``ax``: line vertices (densified), scatter points, bar rectangles."""
    from matplotlib.collections import LineCollection, PathCollection
    from matplotlib.patches import Rectangle

    pts = []
    ax_box = ax.get_window_extent(renderer)
    for line in ax.lines:
        if not line.get_visible():
            continue
        xy = np.column_stack([np.asarray(line.get_xdata(orig=False), dtype=float),
                              np.asarray(line.get_ydata(orig=False), dtype=float)])
        if xy.shape[0] == 0:
            continue
        d = line.get_transform().transform(xy)
        d = d[np.all(np.isfinite(d), axis=1)]
        if d.shape[0] >= 2 and line.get_linestyle() not in ("None", "none", ""):
            dense = [np.linspace(a, b, 12, endpoint=False) for a, b in zip(d[:-1], d[1:])]
            d = np.vstack(dense + [d[-1:]])
        pts.append(d)
    for coll in ax.collections:
        if not coll.get_visible():
            continue
        if isinstance(coll, PathCollection):
            offs = coll.get_offsets()
            if len(offs):
                pts.append(coll.get_offset_transform().transform(np.asarray(offs, dtype=float)))
        elif isinstance(coll, LineCollection):
            for seg in coll.get_segments():
                seg = np.asarray(seg, dtype=float)
                if seg.size:
                    d = coll.get_transform().transform(seg)
                    dense = [np.linspace(a, b, 12) for a, b in zip(d[:-1], d[1:])] or [d]
                    pts.append(np.vstack(dense))
    for patch in ax.patches:
        if not isinstance(patch, Rectangle) or not patch.get_visible():
            continue
        bb = patch.get_window_extent(renderer)
        if bb.width >= 0.98 * ax_box.width or bb.height >= 0.98 * ax_box.height:
            continue  # phase shading, bands: background, not data
        xs = np.linspace(bb.x0, bb.x1, 6)
        ys = np.linspace(bb.y0, bb.y1, 6)
        pts.append(np.array([(x, y) for x in xs for y in ys]))
    if not pts:
        return np.zeros((0, 2))
    allp = np.vstack(pts)
    inside = ((allp[:, 0] >= ax_box.x0) & (allp[:, 0] <= ax_box.x1) & (allp[:, 1] >= ax_box.y0)
              & (allp[:, 1] <= ax_box.y1))
    return allp[inside]


def _overlap(a, b, pad: float = 0.5) -> bool:
    return a.x0 < b.x1 - pad and b.x0 < a.x1 - pad and a.y0 < b.y1 - pad and b.y0 < a.y1 - pad


def figure_problems(fig) -> list[str]:
    """Everything :mod:`tests.figure_checks` asks of a figure that ``fig`` lacks (empty: none)."""
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    out: list[str] = []
    sup = fig._suptitle.get_text() if fig._suptitle is not None else ""
    axes = [ax for ax in fig.axes if ax.get_visible()]
    data_axes = [ax for ax in axes if _has_data(ax) and not _is_colorbar(ax)]
    if not data_axes:
        out.append("no axes with data")
    for i, ax in enumerate(axes):
        name = ax.get_title() or ax.get_title(loc="left") or f"axes {i}"
        if ax in data_axes and not sup and not (ax.get_title() or ax.get_title(loc="left")
                                                or ax.get_title(loc="right")):
            out.append(f"{name}: no title (and no suptitle)")
        for which, axis, label in (("x", ax.xaxis, ax.get_xlabel()), ("y", ax.yaxis, ax.get_ylabel())):
            if label and not UNIT.search(label):
                out.append(f"{name}: {which} label {label!r} has no unit in brackets")
            if not label and _numeric_ticks(axis):
                shared = ax.get_shared_x_axes() if which == "x" else ax.get_shared_y_axes()
                siblings = [o for o in shared.get_siblings(ax) if o is not ax]
                sibling_label = any((o.get_xlabel() if which == "x" else o.get_ylabel()) for o in siblings)
                if not sibling_label:
                    out.append(f"{name}: numeric {which} axis without a label")
            offset = axis.get_offset_text()
            if offset.get_visible() and offset.get_text().strip():
                out.append(f"{name}: {which} axis shows offset text {offset.get_text()!r}")
            boxes = [t.get_window_extent(renderer) for t in _tick_labels(axis)]
            for a, b in zip(boxes[:-1], boxes[1:]):
                if _overlap(a, b, pad=1.0):
                    out.append(f"{name}: {which} tick labels overlap")
                    break
        if ax in data_axes:
            handles, labels = ax.get_legend_handles_labels()
            if len(handles) >= 2 and ax.get_legend() is None and not fig.legends:
                out.append(f"{name}: {len(handles)} labelled artists but no legend")
    legends = [ax.get_legend() for ax in axes if ax.get_legend() is not None] + list(fig.legends)
    for lg in legends:
        box = lg.get_window_extent(renderer)
        for ax in data_axes:
            if not _overlap(box, ax.get_window_extent(renderer)):
                continue
            pts = _data_points(ax, renderer)
            under = ((pts[:, 0] > box.x0) & (pts[:, 0] < box.x1) & (pts[:, 1] > box.y0) & (pts[:, 1] < box.y1))
            if under.any():
                out.append(f"legend {[t.get_text() for t in lg.get_texts()][:2]} lies on data of "
                           f"{ax.get_title() or 'an axes'} ({int(under.sum())} points)")
    labels = [t for ax in axes for t in (ax.title, ax._left_title, ax._right_title, ax.xaxis.label, ax.yaxis.label,
                                         *_tick_labels(ax.xaxis), *_tick_labels(ax.yaxis))
              if t.get_visible() and t.get_text().strip()]
    for lg in legends:
        box = lg.get_window_extent(renderer)
        for t in labels:
            if _overlap(box, t.get_window_extent(renderer), pad=1.0):
                out.append(f"legend {[x.get_text() for x in lg.get_texts()][:1]} covers the text {t.get_text()[:30]!r}")
    fbox = fig.bbox
    texts = list(fig.texts) + ([fig._suptitle] if fig._suptitle is not None else [])
    for ax in axes:
        texts += [ax.title, ax._left_title, ax._right_title, ax.xaxis.label, ax.yaxis.label, *ax.texts]
        texts += [t for axis in (ax.xaxis, ax.yaxis) for t in _tick_labels(axis)]
    for lg in legends:
        texts += list(lg.get_texts())
    for text in texts:
        if not text.get_visible() or not text.get_text().strip():
            continue
        bb = text.get_window_extent(renderer)
        if bb.x0 < fbox.x0 - 2 or bb.x1 > fbox.x1 + 2 or bb.y0 < fbox.y0 - 2 or bb.y1 > fbox.y1 + 2:
            out.append(f"text {text.get_text()[:40]!r} runs off the figure")
    for lg in legends:
        bb = lg.get_window_extent(renderer)
        if bb.x0 < fbox.x0 - 2 or bb.x1 > fbox.x1 + 2 or bb.y0 < fbox.y0 - 2 or bb.y1 > fbox.y1 + 2:
            out.append("a legend runs off the figure")
    return out
