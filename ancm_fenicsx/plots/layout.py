"""A figure's text, checked: no two texts overlap, none leaves the canvas, no legend on the data.

:func:`layout_problems` draws the figure and reads each visible, non-empty text's window
extent from the renderer (``fig.canvas.get_renderer()``, ``artist.get_window_extent``): the
figure's texts and title, every axes' titles, axis labels, offset texts, tick labels (major and
minor) and annotations, every legend's texts (the axes' and the figure's). It reports

* two texts whose boxes overlap by more than :data:`OVERLAP_PX` pixels both ways;
* a text that reaches outside the canvas by more than :data:`OVERLAP_PX`;
* a legend whose frame overlaps an axes' data area (a legend belongs outside the data).
"""

from __future__ import annotations

from itertools import combinations

__all__ = ["OVERLAP_PX", "layout_problems", "text_extents"]


#: how far (pixels at the figure's dpi) two boxes may overlap, or a box leave the canvas,
#: before it counts: the glyph boxes of adjacent tick labels touch at 0 px
OVERLAP_PX = 1.0


def _visible_text(t) -> bool:
    return t.get_visible() and bool(t.get_text().strip()) and t.figure is not None


def _axes_texts(ax) -> list[tuple[str, object]]:
    where = ax.get_title() or ax.get_label() or "axes"
    out = [(f"{where}: title", t) for t in (ax.title, ax._left_title, ax._right_title)]
    for name, axis in (("x", ax.xaxis), ("y", ax.yaxis)):
        out.append((f"{where}: {name} label", axis.label))
        out.append((f"{where}: {name} offset", axis.get_offset_text()))
        ticks = axis.get_major_ticks() + axis.get_minor_ticks()
        lo, hi = sorted(ax.get_xlim() if name == "x" else ax.get_ylim())
        for tick in ticks:
            if not lo - 1e-12 * abs(hi - lo) <= tick.get_loc() <= hi + 1e-12 * abs(hi - lo):
                continue  # matplotlib does not draw ticks outside the view
            for lab in (tick.label1, tick.label2):
                out.append((f"{where}: {name} tick {lab.get_text()!r}", lab))
    out += [(f"{where}: text {t.get_text()!r}", t) for t in ax.texts]
    return out


def text_extents(fig) -> list[tuple[str, object]]:
    """``(name, bbox)`` of every visible text of the figure, after drawing it."""
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    special = {id(t): n for n, t in (("suptitle", fig._suptitle),) if t is not None}
    for name in ("_supxlabel", "_supylabel"):
        if getattr(fig, name, None) is not None:
            special[id(getattr(fig, name))] = name.strip("_")
    texts = [(special.get(id(t), "figure text"), t) for t in fig.texts]
    for ax in _all_axes(fig):
        texts += _axes_texts(ax)
    for legend in _legends(fig):
        texts += [(f"legend {t.get_text()!r}", t) for t in legend.get_texts()]
        if legend.get_title().get_text():
            texts.append(("legend title", legend.get_title()))
    return [(name, t.get_window_extent(renderer)) for name, t in texts if _visible_text(t)]


def _all_axes(fig) -> list:
    """The figure's axes and their insets."""
    out, todo = [], list(fig.axes)
    while todo:
        ax = todo.pop(0)
        out.append(ax)
        todo += [c for c in ax.child_axes if c not in out]
    return out


def _legends(fig) -> list:
    legends = list(fig.legends)
    legends += [ax.get_legend() for ax in _all_axes(fig) if ax.get_legend() is not None]
    return legends


def _overlap(a, b) -> bool:
    dx = min(a.x1, b.x1) - max(a.x0, b.x0)
    dy = min(a.y1, b.y1) - max(a.y0, b.y0)
    return dx > OVERLAP_PX and dy > OVERLAP_PX


def layout_problems(fig) -> list[str]:
    """Every overlap of two texts, text outside the canvas, and legend over an axes' data."""
    extents = text_extents(fig)
    w, h = fig.canvas.get_width_height()
    problems = []
    for name, b in extents:
        if b.x0 < -OVERLAP_PX or b.y0 < -OVERLAP_PX or b.x1 > w + OVERLAP_PX or b.y1 > h + 1:
            problems.append(f"outside the {w}x{h} canvas: {name} {_box(b)}")
    for (n1, b1), (n2, b2) in combinations(extents, 2):
        if _overlap(b1, b2):
            problems.append(f"overlap: {n1} {_box(b1)} and {n2} {_box(b2)}")
    renderer = fig.canvas.get_renderer()
    for legend in _legends(fig):
        frame = legend.get_window_extent(renderer)
        for ax in _all_axes(fig):
            if ax.get_visible() and _overlap(frame, ax.get_window_extent(renderer)):
                problems.append(f"legend over the data of {ax.get_title() or 'an axes'!r}")
    return problems


def _box(b) -> str:
    return f"[{b.x0:.0f}, {b.y0:.0f}, {b.x1:.0f}, {b.y1:.0f}]"
