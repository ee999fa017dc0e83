"""The figure audit: labels, titles, legends and text size, as a reader sees the figure."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("matplotlib")

from matplotlib.figure import Figure  # noqa: E402

from labkit.plots import label_image_axes, labkit_style, legend_not_needed  # noqa: E402
from labkit.plots.audit import (  # noqa: E402
    audit_figure,
    audit_recorded,
    shown_font_pt,
    start_recording,
    stop_recording,
)


def _labelled(fig=None, **kw):
    fig = fig or Figure(figsize=(5, 4), dpi=96)
    ax = fig.add_subplot(**kw)
    ax.set(xlabel="x (m)", ylabel="y (m)", title="t")
    return fig, ax


def test_a_data_axes_needs_labels_and_a_title_an_empty_one_does_not():
    fig = Figure(dpi=96)
    ax = fig.add_subplot()
    fig.add_subplot(2, 2, 4)  # empty: nothing to read
    ax.scatter([1, 2], [3, 4])
    assert audit_figure(fig) == ["axes 1: no x label", "axes 1: no y label", "axes 1: no title"]


def test_images_are_exempt_from_axis_labels_only_when_marked():
    fig = Figure(figsize=(5, 4), dpi=96)
    ax = fig.add_subplot()
    ax.imshow(np.zeros((4, 4)))
    ax.set_axis_off()
    assert any("drawn without axes" in p for p in audit_figure(fig))
    label_image_axes(ax, "a rendered board", ticks=False)
    assert audit_figure(fig) == []
    with pytest.raises(ValueError, match="title"):
        label_image_axes(ax, "")


def test_a_3d_axes_needs_a_z_label():
    fig, ax = _labelled(projection="3d")
    ax.plot([0, 1], [0, 1], [0, 1])
    assert audit_figure(fig) == ["axes 1 ('t'): no z label"]


def test_several_series_need_a_legend():
    fig, ax = _labelled()
    ax.plot([0, 1], [0, 1], color="tab:blue")
    ax.plot([0, 1], [1, 0], color="tab:orange")
    assert any("2 series" in p and "legend" in p for p in audit_figure(fig))
    ax.legend(["a", "b"])
    assert audit_figure(fig) == []
    fig2, ax2 = _labelled()
    ax2.plot([0, 1], [0, 1], "r-")
    ax2.plot([0, 1], [1, 0], "b-")
    legend_not_needed(ax2, "each line is labelled on the plot")
    assert audit_figure(fig2) == []


def test_one_colour_many_segments_is_one_series():
    fig, ax = _labelled()
    for k in range(12):
        ax.plot([0, 1], [k, k + 1], color="tab:blue")
    assert audit_figure(fig) == []


def test_small_text_is_measured_as_shown():
    fig, ax = _labelled(Figure(figsize=(5, 4), dpi=80))
    ax.plot([0, 1], [0, 1])
    ax.text(0.5, 0.5, "tiny", fontsize=7)
    problems = audit_figure(fig)
    assert any("'tiny'" in p for p in problems)
    assert any("at 80 dpi" in p for p in problems)  # the 10 pt tick labels shown at 8.3 pt
    assert shown_font_pt(Figure(figsize=(5, 4), dpi=96), 9.0) == pytest.approx(9.0)
    wide = Figure(figsize=(25, 4), dpi=100)
    assert shown_font_pt(wide, 10.0) == pytest.approx(10.0 * 100 / 96 * 1000 / 2500)


def test_a_colour_bar_needs_a_label():
    fig, ax = _labelled()
    im = ax.imshow(np.arange(4.0).reshape(2, 2))
    cb = fig.colorbar(im, ax=ax)
    assert any("colour bar without a label" in p for p in audit_figure(fig))
    cb.set_label("error (px)")
    assert audit_figure(fig) == []


def test_the_lab_style_keeps_every_text_readable():
    with labkit_style():
        fig, ax = _labelled()
        ax.plot([0, 1], [0, 1], label="a")
        ax.plot([0, 1], [1, 0], label="b")
        ax.legend()
        assert audit_figure(fig) == []


def test_recording_collects_figures_and_their_render_dpi():
    import io

    start_recording()
    try:
        fig = Figure(figsize=(4, 3), dpi=200)
        ax = fig.add_subplot()
        ax.plot([0, 1], [0, 1])
        fig.savefig(io.BytesIO(), format="png", dpi=60)
    finally:
        stop_recording()
    (rec,) = audit_recorded()
    assert any("at 60 dpi" in p for p in rec["problems"])
    assert audit_recorded() == []
