"""Tests of lab 03's figures (labkit.plots.distortion) and widget (widgets.distortion_sliders)."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

import numpy as np  # noqa: E402
import pytest  # noqa: E402

from labkit.models import BrownConrady, PinholeCamera  # noqa: E402
from labkit.plots.distortion import (  # noqa: E402
    distortion_displacement,
    plot_crossval_map,
    plot_distorted_grid,
    plot_distortion_field,
    plot_uncertainty_map,
)

CAM = PinholeCamera(
    530.0,
    528.0,
    322.0,
    238.0,
    distortion=BrownConrady(k1=-0.28, k2=0.09, p1=1e-3, p2=-5e-4),
    image_size=(640, 480),
)


def test_radial_plus_tangential_is_total_to_first_order_and_radial_is_radial():
    U, V, dr_u, dr_v = distortion_displacement(CAM, component="radial", step=80)
    _, _, dt_u, dt_v = distortion_displacement(CAM, component="tangential", step=80)
    _, _, d_u, d_v = distortion_displacement(CAM, component="total", step=80)
    # the model is additive in normalised coordinates: total = radial + tangential exactly
    np.testing.assert_allclose(d_u, dr_u + dt_u, atol=1e-9)
    np.testing.assert_allclose(d_v, dr_v + dt_v, atol=1e-9)
    # radial displacement points along the ray from the principal point (barrel: inwards)
    ru, rv = U - CAM.cx, (V - CAM.cy) * CAM.fx / CAM.fy
    cross = ru * dr_v * CAM.fx / CAM.fy - rv * dr_u
    assert np.abs(cross).max() < 1e-6 * np.abs(ru * dr_u).max()
    assert np.all(ru * dr_u + rv * dr_v * CAM.fx / CAM.fy <= 1e-9)
    with pytest.raises(ValueError, match="component"):
        distortion_displacement(CAM, component="decentering")


def test_figures_draw():
    import matplotlib.pyplot as plt

    from labkit.diagnostics import projection_uncertainty_map

    ax = plot_distortion_field(CAM)
    assert ax.get_title() == "Complete distortion model"
    assert len(plot_distorted_grid(CAM, n_lines=4).lines) == 8
    m = projection_uncertainty_map(
        CAM, np.diag([1.0, 1.0, 0.5, 0.5]), ["fx", "fy", "cx", "cy"], step=80
    )
    assert "uncertainty" in plot_uncertainty_map(m).get_title()

    class CV:  # the attributes plot_crossval_map reads
        u, v = m.u, m.v
        norm = m.sigma
        predicted_sigma = m.sigma
        ratio = 1.0

    assert "ratio 1.00" in plot_crossval_map(CV()).get_title()
    plt.close("all")


def _walk(w):
    yield w
    for c in getattr(w, "children", ()):
        yield from _walk(c)


def test_widget_has_the_main_class_five_sliders_and_redraws(monkeypatch):
    pytest.importorskip("ipywidgets")
    import ipywidgets as widgets

    from labkit.widgets import MAIN_WIDGET_CLASS
    from labkit.widgets.distortion_sliders import DistortionFigure, distortion_sliders

    drawn = []
    real = DistortionFigure.png

    def spy(self, **coefficients):
        drawn.append(real(self, **coefficients))
        return drawn[-1]

    monkeypatch.setattr(DistortionFigure, "png", spy)
    box = distortion_sliders(k1=-0.2)
    assert MAIN_WIDGET_CLASS in box._dom_classes
    sliders = []

    def walk(w):
        if isinstance(w, widgets.FloatSlider):
            sliders.append(w)
        for c in getattr(w, "children", ()):
            walk(c)

    walk(box)
    assert [s.description for s in sliders] == ["k1", "k2", "k3", "p1", "p2"]
    try_this, status = (c for c in box.children if isinstance(c, widgets.HTML))
    assert "Try this" in try_this.value
    (out,) = (c for c in box.children if isinstance(c, widgets.Output))
    assert len(out.outputs) == 1  # the Image widget, shown once; redraws replace its bytes
    said = status.value
    assert "corners" in said and len(drawn) == 1
    sliders[0].value = -0.4  # more barrel: the corners move further, the figure changes
    assert status.value != said and len(drawn) == 2 and drawn[1] != drawn[0]
    (reset,) = [w for w in _walk(box) if isinstance(w, widgets.Button)]
    reset.click()
    assert sliders[0].value == -0.2 and status.value == said
