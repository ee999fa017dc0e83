"""Matplotlib figures for the labs, one module per topic.

Every function takes an optional ``ax`` (or ``fig``) and returns the axes it drew on, so
notebooks can compose figures; none calls ``plt.show()``.

Readability helpers (:mod:`labkit.plots.style`) are exported here: ``label_image_axes``,
``legend_not_needed``, ``labkit_style``, ``MIN_FONT_PT``, ``WIDGET_DPI``; and
``audit_figure`` (:mod:`labkit.plots.audit`), what ``tests/test_figures.py`` checks.
"""

from typing import Any

from labkit.plots.style import (
    LABKIT_RC,
    MIN_FONT_PT,
    WIDGET_DPI,
    is_image_axes,
    label_image_axes,
    labkit_style,
    legend_not_needed,
)

__all__ = [
    "LABKIT_RC",
    "MIN_FONT_PT",
    "WIDGET_DPI",
    "is_image_axes",
    "label_image_axes",
    "labkit_style",
    "legend_not_needed",
    "audit_figure",
]


def __getattr__(name: str) -> Any:  # the audit imports matplotlib: load it on first use
    if name == "audit_figure":
        from labkit.plots.audit import audit_figure

        return audit_figure
    raise AttributeError(f"module 'labkit.plots' has no attribute {name!r}")
