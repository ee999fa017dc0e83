"""Lab 06's explorer: sliders redraw, the study re-runs on the noise, reset restores."""

from __future__ import annotations

import numpy as np
import pytest

from labkit.exercises.lab06.scene import SLIDE11_PERCENT, TRUE
from labkit.widgets import MAIN_WIDGET_CLASS
from labkit.widgets.linear_sensor import (
    draw_section_figure,
    draw_study_figure,
    linear_sensor_explorer,
)

widgets = pytest.importorskip("ipywidgets")


def sliders(box):
    if isinstance(box, widgets.FloatSlider):
        yield box
    for c in getattr(box, "children", ()):
        yield from sliders(c)


def test_figures_report_the_reading_and_label_their_axes():
    s = TRUE.sensors[0]
    fig, xi = draw_section_figure(s, [6.0, -4.0, 60.0])
    assert xi == pytest.approx(s.measure([[6.0, -4.0, 60.0]])[0])
    for ax in fig.axes:
        assert ax.get_xlabel() and ax.get_ylabel() and ax.get_title()
    _, hidden = draw_section_figure(s, [0.0, 0.0, 1.0])  # not beyond the slit
    assert np.isnan(hidden)
    fig2 = draw_study_figure(np.full((5, 2, 6), 0.1), SLIDE11_PERCENT, sigma_um=0.6)
    assert fig2.axes[0].get_legend() is not None


def test_explorer_redraws_and_resets():
    box = linear_sensor_explorer(trials=2)
    assert MAIN_WIDGET_CLASS in box._dom_classes
    found = {s.description: s for s in sliders(box)}
    assert list(found)[0].startswith("beacon x")
    assert len(found) == 3 + 6 + 1
    section, study = box.images
    before_section, before_study = section.value, study.value
    found["beacon x (in)"].value = 10.0
    assert section.value != before_section and study.value == before_study
    found["noise σ (µm)"].value = 2.0
    assert study.value != before_study
    # the ranges keep the slit in front of the sensor (f > 0) whatever the sliders say
    found["p_z (in)"].value = found["p_z (in)"].min
    found["s_z (in)"].value = found["s_z (in)"].max
    status = [c for c in box.children if isinstance(c, widgets.HTML)][-1]
    assert "reading" in status.value and "not a sensor" not in status.value
    reset = next(c for c in box.children[1].children[0].children if isinstance(c, widgets.Button))
    reset.click()
    assert found["beacon x (in)"].value == 6.0
    assert found["p_z (in)"].value == TRUE.sensors[0].p_z
    assert "reading" in status.value
