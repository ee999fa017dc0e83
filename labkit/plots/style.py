"""Readable figures: a text-size floor, image axes marked as images, and a lab style.

The figure audit (:mod:`labkit.plots.audit`, run on every master by
``tests/test_figures.py``) asks every axes with data for axis labels, a title, and a
legend when several series share it, and every text for at least :data:`MIN_FONT_PT` at the
size the figure is shown. These helpers make that easy:

- :func:`label_image_axes` marks an axes that shows an image (exempt from the axis-label
  rule, but it still needs a title; pixel axes are labelled unless told otherwise);
- :func:`legend_not_needed` says that the colours of an axes are not series (a colour
  bar explains them, or text on the plot labels them);
- :func:`labkit_style` a style (rc settings) with every text at 10 pt or more;
- :data:`WIDGET_DPI` the DPI for figures that widgets render to PNG themselves.

Examples
--------
>>> from matplotlib.figure import Figure
>>> fig = Figure()
>>> ax = fig.add_subplot()
>>> _ = ax.imshow([[0, 1], [1, 0]])
>>> label_image_axes(ax, "a tiny image")
>>> is_image_axes(ax), ax.get_title(), ax.get_xlabel()
(True, 'a tiny image', 'u (px)')
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator
from typing import Any

__all__ = [
    "MIN_FONT_PT",
    "WIDGET_DPI",
    "LABKIT_RC",
    "label_image_axes",
    "legend_not_needed",
    "is_image_axes",
    "labkit_style",
]

#: The smallest text (in points, at the size the figure is shown) the figure audit accepts.
MIN_FONT_PT = 9.0

#: DPI for figures a widget renders to PNG itself: 96 dpi shows text at its nominal size in
#: a browser (CSS has 96 px per inch); at 80 dpi a 10 pt label is shown at 8.3 pt.
WIDGET_DPI = 96

#: rc settings of the lab style: every text >= 10 pt (tick labels and legends too).
LABKIT_RC: dict[str, Any] = {
    "font.size": 10.0,
    "axes.titlesize": 11.0,
    "axes.labelsize": 10.0,
    "xtick.labelsize": 10.0,
    "ytick.labelsize": 10.0,
    "legend.fontsize": 10.0,
    "legend.title_fontsize": 10.0,
    "figure.titlesize": 12.0,
}

_IMAGE_ATTR = "_labkit_image"
_NO_LEGEND_ATTR = "_labkit_no_legend"


def label_image_axes(
    ax: Any,
    title: str,
    *,
    xlabel: str | None = "u (px)",
    ylabel: str | None = "v (px)",
    ticks: bool = True,
) -> None:
    """Mark ``ax`` as showing an image and give it a title (and pixel axis labels).

    Parameters
    ----------
    ax : matplotlib.axes.Axes
    title : str
        What the image shows ("the left camera's 9th view"); required: an image axes needs
        a title even without axis labels.
    xlabel, ylabel : str or None, keyword-only
        Axis labels; ``None`` leaves the axis unlabelled (allowed for images only).
    ticks : bool, keyword-only
        False hides the ticks and the frame (``ax.set_axis_off()``), e.g. for a photo.

    Raises
    ------
    ValueError
        If ``title`` is empty.
    """
    if not str(title).strip():
        raise ValueError("an image axes needs a title saying what it shows")
    setattr(ax, _IMAGE_ATTR, True)
    ax.set_title(title)
    if ticks:
        if xlabel is not None:
            ax.set_xlabel(xlabel)
        if ylabel is not None:
            ax.set_ylabel(ylabel)
    else:
        ax.set_axis_off()


def is_image_axes(ax: Any) -> bool:
    """Return True if ``ax`` was marked with :func:`label_image_axes`."""
    return bool(getattr(ax, _IMAGE_ATTR, False))


def legend_not_needed(ax: Any, why: str) -> None:
    """Say that the several colours of ``ax`` are not series needing a legend.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
    why : str
        The reason, for the reader of the code ("coloured by residual size: see the colour
        bar", "each view is labelled on the plot").

    Raises
    ------
    ValueError
        If ``why`` is empty.
    """
    if not str(why).strip():
        raise ValueError("say why no legend is needed")
    setattr(ax, _NO_LEGEND_ATTR, str(why))


@contextlib.contextmanager
def labkit_style() -> Iterator[dict[str, Any]]:
    """Use the lab style (:data:`LABKIT_RC`) inside a ``with`` block.

    Examples
    --------
    >>> import matplotlib
    >>> with labkit_style():
    ...     matplotlib.rcParams["xtick.labelsize"]
    10.0
    """
    import matplotlib

    with matplotlib.rc_context(LABKIT_RC):  # type: ignore[arg-type]
        yield LABKIT_RC
