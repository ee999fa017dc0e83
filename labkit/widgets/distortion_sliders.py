"""Lab 03 widget: sliders for k1, k2, p1, p2, k3 redrawing the distortion field and a bent grid."""

from __future__ import annotations

import io
from typing import Any

from labkit.widgets import MAIN_WIDGET_CLASS

__all__ = ["draw_distortion", "DistortionFigure", "distortion_sliders", "largest_displacement"]

#: The one-line suggestion shown above the sliders.
TRY_THIS = (
    "Try this: set k1 = -0.3 and everything else 0 (barrel), then raise k2; make k3 large and "
    "watch the field turn round at the edge; move p1 or p2 and the pattern's centre shifts."
)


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
    from labkit.plots import WIDGET_DPI

    fig = Figure(figsize=(10, 3.9), dpi=WIDGET_DPI)
    fig.subplots_adjust(left=0.07, right=0.99, bottom=0.12, top=0.92, wspace=0.22)
    plot_distortion_field(cam, fig.add_subplot(1, 2, 1), step=48, levels=6)
    plot_distorted_grid(cam, fig.add_subplot(1, 2, 2), n_lines=11)
    return fig


class DistortionFigure:
    """The figure of :func:`draw_distortion`, kept and updated in place for the sliders.

    Building and drawing the axes, ticks, titles and legend costs more than the data: they
    are drawn once, and each change only replaces and draws the arrows, the contours and the
    grid lines over that background (matplotlib's blitting).

    Examples
    --------
    >>> import matplotlib
    >>> matplotlib.use("Agg")
    >>> view = DistortionFigure()
    >>> view.png(k1=-0.1, k2=0.0)[1:4]
    b'PNG'
    """

    def __init__(
        self,
        *,
        fx: float = 530.0,
        fy: float = 530.0,
        cx: float = 320.0,
        cy: float = 240.0,
        image_size: tuple[int, int] = (640, 480),
    ) -> None:
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.quiver import Quiver

        self._intrinsics = (fx, fy, cx, cy)
        self._size = image_size
        self.figure = draw_distortion(fx=fx, fy=fy, cx=cx, cy=cy, image_size=image_size)
        self._field, self._grid = self.figure.axes
        self._quiver = next(c for c in self._field.collections if isinstance(c, Quiver))
        self._contours: list[Any] = [
            c for c in self._field.collections if type(c).__name__.endswith("ContourSet")
        ]
        self._lines = list(self._grid.lines)
        self._legend = self._field.get_legend()
        dynamic = [self._quiver, *self._contours, *self._lines]
        dynamic += [t for c in self._contours for t in getattr(c, "labelTexts", [])]
        for a in dynamic:
            a.set_visible(False)
        self._canvas = FigureCanvasAgg(self.figure)
        self._canvas.draw()
        self._background = self._canvas.copy_from_bbox(self.figure.bbox)
        # the legend as drawn on the empty axes, pasted back over the arrows (drawing it
        # again would take longer than everything else)
        self._legend_patch = self._canvas.copy_from_bbox(self._legend.get_window_extent())
        for a in dynamic:
            a.set_visible(True)

    def _camera(self, k: tuple[float, ...]) -> Any:
        from labkit.models import BrownConrady, PinholeCamera

        return PinholeCamera(*self._intrinsics, distortion=BrownConrady(*k), image_size=self._size)

    def update(
        self, k1: float = -0.28, k2: float = 0.09, p1: float = 0.0, p2: float = 0.0, k3: float = 0.0
    ) -> None:
        """Redraw the arrows, contours and bent grid for new coefficients."""
        import numpy as np

        from labkit.plots.distortion import distortion_displacement

        cam = self._camera((k1, k2, p1, p2, k3))
        _u, _v, du, dv = distortion_displacement(cam, step=48, image_size=self._size)
        self._quiver.set_UVC(du, dv)
        for c in self._contours:
            c.remove()
        self._contours = []
        uf, vf, duf, dvf = distortion_displacement(cam, step=24, image_size=self._size)
        mag = np.hypot(duf, dvf)
        if np.ptp(mag) > 1e-9:
            cs = self._field.contour(uf, vf, mag, levels=6, colors="tab:blue", linewidths=0.8)
            for label in self._field.clabel(cs, fmt="%.2g", fontsize=9, inline=False):
                label.set_bbox(
                    {"facecolor": "white", "edgecolor": "none", "alpha": 0.8, "pad": 0.5}
                )
            self._contours.append(cs)
        w, h = self._size
        t = np.linspace(0.0, 1.0, 60)
        n_lines = len(self._lines) // 2
        k = 0
        for s in np.linspace(0.0, 1.0, n_lines):  # the order of plot_distorted_grid
            for q in (
                np.column_stack([t * (w - 1), np.full_like(t, s * (h - 1))]),
                np.column_stack([np.full_like(t, s * (w - 1)), t * (h - 1)]),
            ):
                qd = cam.pixels_from_normalized(
                    cam.distortion.distort(cam.normalized_from_pixels(q))
                )
                self._lines[k].set_data(qd[:, 0], qd[:, 1])
                k += 1

    def png(self, **coefficients: float) -> bytes:
        """Update to ``coefficients`` (``k1=...``) and return the figure as PNG bytes."""
        import numpy as np
        from PIL import Image

        self.update(**coefficients)
        self._canvas.restore_region(self._background)
        self._field.draw_artist(self._quiver)
        for c in self._contours:
            self._field.draw_artist(c)
            for t in getattr(c, "labelTexts", []):
                self._field.draw_artist(t)
        self._canvas.restore_region(self._legend_patch)
        for line in self._lines:
            self._grid.draw_artist(line)
        buf = io.BytesIO()
        Image.fromarray(np.asarray(self._canvas.buffer_rgba())[..., :3]).save(
            buf, format="png", compress_level=1
        )
        return buf.getvalue()


def largest_displacement(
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
) -> tuple[float, float]:
    """Return how far the lens moves the image corners and the edge midpoints (px, the largest).

    Examples
    --------
    >>> corner, edge = largest_displacement(k1=0.0, k2=0.0)
    >>> corner, edge
    (0.0, 0.0)
    """
    import numpy as np

    from labkit.models import BrownConrady, PinholeCamera

    lens = BrownConrady(k1, k2, p1, p2, k3)
    cam = PinholeCamera(fx, fy, cx, cy, distortion=lens, image_size=image_size)
    w, h = image_size[0] - 1.0, image_size[1] - 1.0
    corners = np.array([[0.0, 0.0], [w, 0.0], [0.0, h], [w, h]])
    edges = np.array([[w / 2, 0.0], [w / 2, h], [0.0, h / 2], [w, h / 2]])
    out = []
    for q in (corners, edges):
        x = cam.normalized_from_pixels(q)
        moved = cam.pixels_from_normalized(lens.distort(x)) - q
        out.append(float(np.max(np.linalg.norm(moved, axis=1))))
    return out[0], out[1]


def _png(fig: Any) -> bytes:
    from labkit.plots import WIDGET_DPI

    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=WIDGET_DPI, pil_kwargs={"compress_level": 1})  # fast
    return buf.getvalue()


def distortion_sliders(
    *, k1: float = -0.28, k2: float = 0.09, p1: float = 0.0, p2: float = 0.0, k3: float = 0.0
) -> Any:
    """Five sliders (k1, k2, p1, p2, k3); every change redraws :func:`draw_distortion`.

    Returns
    -------
    ipywidgets.VBox
        Carries the CSS class :data:`labkit.widgets.MAIN_WIDGET_CLASS`: a "try this" line,
        the five sliders with a reset button, a status line (how far the lens moves the image
        corners) and an ``Output`` holding the figure.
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
    start = {n: s.value for n, s in sl.items()}
    view = DistortionFigure()
    status = widgets.HTML()
    # The figure is an Image widget shown inside the Output once; updates replace its bytes
    # (as in zhang_views): capturing display() into the Output on every update made
    # headless nbclient runs hang now and then (see labkit/widgets/sky_chart.py, Notes).
    figure = widgets.Image(format="png")
    out = widgets.Output()
    out.append_display_data(figure)
    reset = widgets.Button(description="reset", tooltip="back to the starting coefficients")
    holding = [False]

    def redraw(_change: Any = None) -> None:
        if holding[0]:
            return
        v = {n: s.value for n, s in sl.items()}
        png = view.png(**v)
        corner, edge = largest_displacement(**v)
        status.value = (
            f"The lens moves the image corners by up to <b>{corner:.1f} px</b> and the middles "
            f"of the edges by up to {edge:.1f} px."
        )
        figure.value = png

    def on_reset(_button: Any = None) -> None:
        holding[0] = True
        try:
            for n, s in sl.items():
                s.value = start[n]
        finally:
            holding[0] = False
        redraw()

    for s in sl.values():
        s.observe(redraw, names="value")
    reset.on_click(on_reset)
    redraw()
    box = widgets.VBox(
        [
            widgets.HTML(f"<i>{TRY_THIS}</i>"),
            widgets.HBox(
                [
                    widgets.VBox([sl["k1"], sl["k2"], sl["k3"]]),
                    widgets.VBox([sl["p1"], sl["p2"], reset]),
                ]
            ),
            status,
            out,
        ]
    )
    box.add_class(MAIN_WIDGET_CLASS)
    return box
