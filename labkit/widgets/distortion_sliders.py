"""Lab 03 widget: sliders for k1, k2, p1, p2, k3 redrawing the distortion field and a bent grid."""

from __future__ import annotations

import io
from typing import Any

from labkit.widgets import MAIN_WIDGET_CLASS

__all__ = ["draw_distortion", "distortion_sliders"]


def draw_distortion(
    k1: float = -0.28,
    k2: float = 0.09,
    p1: float = 0.0,
    p2: float = 0.0,
    k3: float = 0.0,
    *,
    fx: float = 530.0,
    fy: float = 530.0,
    cx: float = 320.0,
    cy: float = 240.0,
    image_size: tuple[int, int] = (640, 480),
) -> Any:
    """Figure with the complete distortion field (left) and a distorted grid (right).

    Examples
    --------
    >>> import matplotlib
    >>> matplotlib.use("Agg")
    >>> fig = draw_distortion(k1=-0.2)
    >>> len(fig.axes)
    2
    """
    from matplotlib.figure import Figure

    from labkit.models import BrownConrady, PinholeCamera
    from labkit.plots.distortion import plot_distorted_grid, plot_distortion_field

    cam = PinholeCamera(
        fx, fy, cx, cy, distortion=BrownConrady(k1, k2, p1, p2, k3), image_size=image_size
    )
    fig = Figure(figsize=(11, 4.2))
    fig.subplots_adjust(left=0.06, right=0.98, bottom=0.1, top=0.92, wspace=0.15)
    plot_distortion_field(cam, fig.add_subplot(1, 2, 1), step=48, levels=6)
    plot_distorted_grid(cam, fig.add_subplot(1, 2, 2), n_lines=11)
    return fig


def _png(fig: Any) -> bytes:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=72)
    return buf.getvalue()


def distortion_sliders(
    *, k1: float = -0.28, k2: float = 0.09, p1: float = 0.0, p2: float = 0.0, k3: float = 0.0
) -> Any:
    """Five sliders (k1, k2, p1, p2, k3); every change redraws :func:`draw_distortion`.

    Returns
    -------
    ipywidgets.VBox
        Carries the CSS class :data:`labkit.widgets.MAIN_WIDGET_CLASS`: the five sliders, a
        status line and an ``Output`` holding the figure.
    """
    import ipywidgets as widgets

    style = {"description_width": "3em"}
    lay = widgets.Layout(width="24em")

    def slider(name: str, value: float, lo: float, hi: float, step: float, fmt: str) -> Any:
        return widgets.FloatSlider(
            value=value,
            min=lo,
            max=hi,
            step=step,
            description=name,
            style=style,
            layout=lay,
            continuous_update=False,
            readout_format=fmt,
        )

    sl = {
        "k1": slider("k1", k1, -0.6, 0.6, 0.01, ".2f"),
        "k2": slider("k2", k2, -0.3, 0.3, 0.01, ".2f"),
        "p1": slider("p1", p1, -0.01, 0.01, 0.0005, ".4f"),
        "p2": slider("p2", p2, -0.01, 0.01, 0.0005, ".4f"),
        "k3": slider("k3", k3, -0.3, 0.3, 0.01, ".2f"),
    }
    status = widgets.HTML()
    # The figure is an Image widget shown inside the Output once; updates replace its bytes
    # (as in zhang_views): capturing display() into the Output on every update made
    # headless nbclient runs hang now and then (see labkit/widgets/sky_chart.py, Notes).
    figure = widgets.Image(format="png")
    out = widgets.Output()
    out.append_display_data(figure)

    def redraw(_change: Any = None) -> None:
        v = {n: s.value for n, s in sl.items()}
        png = _png(draw_distortion(**v))
        status.value = (
            f"k1 {v['k1']:.2f}, k2 {v['k2']:.2f}, p1 {v['p1']:.4f}, p2 {v['p2']:.4f}, "
            f"k3 {v['k3']:.2f}"
        )
        figure.value = png

    for s in sl.values():
        s.observe(redraw, names="value")
    redraw()
    box = widgets.VBox(
        [
            widgets.HBox(
                [widgets.VBox([sl["k1"], sl["k2"], sl["k3"]]), widgets.VBox([sl["p1"], sl["p2"]])]
            ),
            status,
            out,
        ]
    )
    box.add_class(MAIN_WIDGET_CLASS)
    return box
