"""Audit figures for readability: labels, titles, legends and text size.

:func:`audit_figure` lists what a reader cannot make out in a figure:

- an axes with data but no x or y (or z) label, unless it is marked as an image
  (:func:`labkit.plots.style.label_image_axes`); an axes drawn without axes that is not
  marked; a colour bar without a label;
- an axes with data and no title (a single-axes figure may use the figure's suptitle);
- several series (lines or scatters in different colours) on one axes without a legend,
  unless :func:`labkit.plots.style.legend_not_needed` says why none is needed or a colour
  bar explains the colours;
- any text below :data:`~labkit.plots.style.MIN_FONT_PT` at the size the figure is shown:
  its font size times ``dpi / 96`` (a browser shows 96 px per inch), times the factor by
  which JupyterLab shrinks an image wider than the output area
  (:data:`DISPLAY_WIDTH_PX`).

:func:`start_recording` / :func:`audit_recorded` collect every figure a kernel creates
(pyplot figures and the ones widgets render themselves) and the DPI each was rendered at;
``tests/test_figures.py`` runs every master with them.

Examples
--------
>>> from matplotlib.figure import Figure
>>> fig = Figure(figsize=(4, 3), dpi=96)
>>> ax = fig.add_subplot()
>>> _ = ax.plot([0, 1], [0, 1])
>>> audit_figure(fig)
['axes 1: no x label', 'axes 1: no y label', 'axes 1: no title']
>>> _ = ax.set(xlabel="x (m)", ylabel="y (m)", title="a line")
>>> audit_figure(fig)
[]
"""

from __future__ import annotations

from typing import Any

from labkit.plots.style import MIN_FONT_PT, is_image_axes

__all__ = [
    "DISPLAY_WIDTH_PX",
    "audit_figure",
    "shown_font_pt",
    "start_recording",
    "stop_recording",
    "audit_recorded",
]

#: Width (CSS px) of a notebook's output area; a wider image is shown shrunk to it.
DISPLAY_WIDTH_PX = 1000.0

_DPI_ATTR = "_labkit_render_dpi"
_CELL_ATTR = "_labkit_cell"


def _render_dpi(fig: Any) -> float:
    return float(getattr(fig, _DPI_ATTR, None) or fig.dpi)


def shown_font_pt(fig: Any, size_pt: float) -> float:
    """Return the size (pt) at which text of ``size_pt`` appears when ``fig`` is shown.

    Examples
    --------
    >>> from matplotlib.figure import Figure
    >>> round(shown_font_pt(Figure(figsize=(6, 4), dpi=80), 10.0), 2)
    8.33
    >>> round(shown_font_pt(Figure(figsize=(20, 4), dpi=96), 10.0), 2)
    5.21
    """
    dpi = _render_dpi(fig)
    width_px = float(fig.get_figwidth()) * dpi
    shrink = min(1.0, DISPLAY_WIDTH_PX / width_px) if width_px > 0 else 1.0
    return float(size_pt) * dpi / 96.0 * shrink


def _axis_on(ax: Any) -> bool:
    """Whether the axes draws its axes (a 3-D axes draws its own: ``_axis3don``)."""
    if getattr(ax, "name", "") == "3d":
        return bool(getattr(ax, "_axis3don", True))
    return bool(ax.axison)


def _hidden_axis_texts(fig: Any) -> set[int]:
    """Ids of the tick and axis labels of axes drawn without axes (not shown)."""
    hidden: set[int] = set()
    for ax in fig.axes:
        if _axis_on(ax) and ax.get_visible():
            continue
        for axis in (getattr(ax, n, None) for n in ("xaxis", "yaxis", "zaxis")):
            if axis is None:
                continue
            hidden.update(id(t) for t in axis.get_ticklabels(which="both"))
            hidden.add(id(axis.label))
            off = getattr(axis, "offsetText", None)
            if off is not None:
                hidden.add(id(off))
    return hidden


def _visible(t: Any, hidden: set[int]) -> bool:
    if id(t) in hidden or not t.get_visible():
        return False
    ax = t.axes
    return ax is None or ax.get_visible()


def _colour(c: Any) -> str:
    from matplotlib.colors import to_hex

    try:
        return to_hex(c, keep_alpha=False)
    except (ValueError, TypeError):
        return str(c)


def _series_colours(ax: Any) -> set[str]:
    """Distinct colours of the data series on ``ax`` (lines and scatters)."""
    import numpy as np
    from matplotlib.collections import LineCollection, PathCollection

    colours = set()
    for line in ax.get_lines():
        if not line.get_visible():
            continue
        x = np.asarray(line.get_xdata(orig=False), dtype=object)
        if x.size < 1:
            continue
        colours.add(_colour(line.get_color()))
    for coll in ax.collections:
        if not coll.get_visible() or not isinstance(coll, (PathCollection, LineCollection)):
            continue
        if coll.get_array() is not None:  # colour-mapped: a colour bar's job
            continue
        fc = coll.get_facecolor() if isinstance(coll, PathCollection) else coll.get_edgecolor()
        if len(fc) == 1:
            colours.add(_colour(fc[0]))
        elif len(fc) > 1:
            colours.update(_colour(c) for c in fc[:20])
    return colours


def _has_legend(ax: Any) -> bool:
    fig = ax.figure
    return ax.get_legend() is not None or bool(getattr(fig, "legends", []))


def _is_colorbar(ax: Any) -> bool:
    return getattr(ax, "_colorbar", None) is not None


def _has_title(ax: Any) -> bool:
    return any(ax.get_title(loc).strip() for loc in ("center", "left", "right"))


def audit_figure(fig: Any) -> list[str]:
    """List what makes ``fig`` hard to read (empty if nothing).

    Parameters
    ----------
    fig : matplotlib.figure.Figure

    Returns
    -------
    list of str
        One line per problem, naming the axes (``axes 1`` is the first) and the text.
    """
    from matplotlib.text import Text

    try:
        fig.draw_without_rendering()  # creates the tick labels
    except Exception:  # noqa: BLE001 - a figure that cannot draw is audited as it is
        pass
    problems: list[str] = []
    suptitle = getattr(fig, "_suptitle", None)
    fig_title = bool(suptitle is not None and suptitle.get_text().strip())
    data_axes = [
        ax
        for ax in fig.axes
        if ax.get_visible() and not _is_colorbar(ax) and (ax.has_data() or is_image_axes(ax))
    ]
    has_colorbar = any(_is_colorbar(ax) for ax in fig.axes)
    for k, ax in enumerate(fig.axes, start=1):
        if not ax.get_visible():
            continue
        name = f"axes {k}" + (f" ({ax.get_title()!r})" if ax.get_title().strip() else "")
        if _is_colorbar(ax):
            if not (ax.get_ylabel().strip() or ax.get_xlabel().strip()):
                problems.append(f"{name}: a colour bar without a label (what and which unit?)")
            continue
        if ax not in data_axes:
            continue
        image = is_image_axes(ax)
        if not image:
            if not _axis_on(ax):
                problems.append(
                    f"{name}: drawn without axes; mark an image with "
                    "labkit.plots.label_image_axes(ax, title), or label its axes"
                )
            else:
                if not ax.get_xlabel().strip():
                    problems.append(f"{name}: no x label")
                if not ax.get_ylabel().strip():
                    problems.append(f"{name}: no y label")
                if getattr(ax, "name", "") == "3d" and not ax.get_zlabel().strip():
                    problems.append(f"{name}: no z label")
        if not _has_title(ax) and not (fig_title and len(data_axes) == 1):
            problems.append(f"{name}: no title")
        if (
            not image
            and not _has_legend(ax)
            and not has_colorbar
            and not getattr(ax, "_labkit_no_legend", "")
            and len(_series_colours(ax)) >= 2
        ):
            problems.append(
                f"{name}: {len(_series_colours(ax))} series in different colours but no "
                "legend (or labkit.plots.legend_not_needed(ax, why))"
            )
    seen: set[tuple[str, float]] = set()
    hidden = _hidden_axis_texts(fig)
    for t in fig.findobj(Text):
        text = t.get_text().strip()
        if not text or not _visible(t, hidden):
            continue
        size = shown_font_pt(fig, t.get_fontsize())
        if size < MIN_FONT_PT - 1e-9:
            key = (text[:40], round(size, 1))
            if key in seen:
                continue
            seen.add(key)
            problems.append(
                f"text {text[:40]!r} is {size:.1f} pt as shown (font size {t.get_fontsize():g} "
                f"at {_render_dpi(fig):g} dpi, figure {fig.get_figwidth():g} in wide); "
                f"at least {MIN_FONT_PT:g} pt"
            )
    return problems


# ------------------------------------------------------------------ recording in a kernel

_RECORDED: list[Any] = []
_ORIGINAL: dict[str, Any] = {}


def start_recording() -> None:
    """Record every matplotlib figure created from now on, and the DPI it is rendered at.

    Patches ``Figure.__init__`` and ``FigureCanvasBase.print_figure`` (undo with
    :func:`stop_recording`). Figures are kept alive, so closed ones are audited too.
    """
    from matplotlib.backend_bases import FigureCanvasBase
    from matplotlib.figure import Figure

    if _ORIGINAL:
        return
    init, print_figure = Figure.__init__, FigureCanvasBase.print_figure
    _ORIGINAL.update(init=init, print_figure=print_figure)

    def recording_init(self: Any, *args: Any, **kwargs: Any) -> None:
        init(self, *args, **kwargs)
        try:
            from IPython import get_ipython

            ip = get_ipython()
            setattr(self, _CELL_ATTR, getattr(ip, "execution_count", None))
        except ImportError:
            pass
        _RECORDED.append(self)

    def recording_print(self: Any, filename: Any, *args: Any, **kwargs: Any) -> Any:
        import matplotlib

        dpi = kwargs.get("dpi", args[0] if args else None)
        if dpi in (None, "figure"):
            dpi = matplotlib.rcParams["savefig.dpi"]
        if dpi == "figure":
            dpi = self.figure.dpi
        setattr(self.figure, _DPI_ATTR, float(dpi))
        return print_figure(self, filename, *args, **kwargs)

    Figure.__init__ = recording_init  # type: ignore[method-assign]
    FigureCanvasBase.print_figure = recording_print  # type: ignore[method-assign]


def stop_recording() -> None:
    """Undo :func:`start_recording` (the recorded figures are kept)."""
    from matplotlib.backend_bases import FigureCanvasBase
    from matplotlib.figure import Figure

    if not _ORIGINAL:
        return
    Figure.__init__ = _ORIGINAL["init"]  # type: ignore[method-assign]
    FigureCanvasBase.print_figure = _ORIGINAL["print_figure"]  # type: ignore[method-assign]
    _ORIGINAL.clear()


def audit_recorded(*, clear: bool = True) -> list[dict[str, Any]]:
    """Audit every recorded figure that has data: ``[{"cell", "title", "problems"}, ...]``."""
    out = []
    for fig in list(_RECORDED):
        if not any(ax.has_data() or is_image_axes(ax) for ax in fig.axes):
            continue
        titles = [ax.get_title() for ax in fig.axes if ax.get_title().strip()]
        sup = getattr(fig, "_suptitle", None)
        title = sup.get_text() if sup is not None and sup.get_text() else "; ".join(titles[:3])
        out.append(
            {
                "cell": getattr(fig, _CELL_ATTR, None),
                "title": title,
                "problems": audit_figure(fig),
            }
        )
    if clear:
        _RECORDED.clear()
    return out
