"""Lab 00's explorer: a pinhole camera looking at a cube and a board.

Sliders change the focal length and the camera position; the figure redraws the
projected cube and board in the image, so students see that a longer focal length
magnifies, and that moving closer magnifies near points more than far ones (perspective).
"""

from __future__ import annotations

import io
from typing import Any

import numpy as np
from numpy.typing import NDArray

from labkit.widgets import MAIN_WIDGET_CLASS

__all__ = ["pinhole_explorer", "draw_pinhole_view", "scene_points"]

_IMAGE_SIZE = (640, 480)
_EDGES = [
    (0, 1),
    (0, 2),
    (0, 4),
    (1, 3),
    (1, 5),
    (2, 3),
    (2, 6),
    (3, 7),
    (4, 5),
    (4, 6),
    (5, 7),
    (6, 7),
]


def scene_points() -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Return the scene in world coordinates (metres): a 0.5 m cube and a 7x5 board behind it.

    Returns
    -------
    cube : (8, 3) ndarray of float64
        Cube corners, centred at the world origin.
    board : (35, 3) ndarray of float64
        Board corners on the plane z = 1.0 (0.15 m squares).

    Examples
    --------
    >>> cube, board = scene_points()
    >>> cube.shape, board.shape
    ((8, 3), (35, 3))
    """
    s = 0.25
    cube = np.array([[x, y, z] for x in (-s, s) for y in (-s, s) for z in (-s, s)])
    gx, gy = np.meshgrid(np.arange(7) - 3.0, np.arange(5) - 2.0)
    board = np.column_stack([0.15 * gx.ravel(), 0.15 * gy.ravel(), np.full(gx.size, 1.0)])
    return cube, board


def _project(f: float, cam_x: float, cam_z: float, X: NDArray[np.float64]) -> NDArray[np.float64]:
    """Pixels of world points for a camera at (cam_x, 0, cam_z) looking along +z (R = I)."""
    w, h = _IMAGE_SIZE
    K = np.array([[f, 0.0, (w - 1) / 2], [0.0, f, (h - 1) / 2], [0.0, 0.0, 1.0]])
    p = X - np.array([cam_x, 0.0, cam_z])
    qh = p @ K.T
    with np.errstate(divide="ignore", invalid="ignore"):
        q = qh[:, :2] / qh[:, 2:]
    q[p[:, 2] <= 1e-6] = np.nan
    return q


def draw_pinhole_view(focal_px: float = 500.0, cam_x: float = 0.0, cam_z: float = -3.0) -> Any:
    """Draw what the camera sees; returns a matplotlib ``Figure`` (not attached to pyplot).

    Examples
    --------
    >>> fig = draw_pinhole_view(600.0, 0.2, -2.5)
    >>> len(fig.axes)
    1
    """
    from matplotlib.figure import Figure

    from labkit.plots.style import WIDGET_DPI

    w, h = _IMAGE_SIZE
    fig = Figure(figsize=(5.6, 4.2), dpi=WIDGET_DPI)
    ax = fig.add_subplot()
    ax.add_patch(_frame(w, h))
    (board_line,) = ax.plot([], [], "o", ms=3, color="0.45", label="board corners (z = 1 m)")
    (edge_line,) = ax.plot([], [], "-", color="tab:blue", lw=1.8)  # all 12 edges, NaN-separated
    (corner_line,) = ax.plot([], [], "o", ms=4, color="tab:blue", label="cube corners")
    ax.set_xlim(-40, w + 40)
    ax.set_ylim(h + 40, -40)  # image y points down
    ax.set_aspect("equal")
    ax.set_xlabel("u (px)")
    ax.set_ylabel("v (px)")
    ax.legend(loc="lower right", fontsize=9.5)
    fig._labkit_pinhole = (ax, board_line, edge_line, corner_line)  # type: ignore[attr-defined]
    _update_pinhole_view(fig, focal_px, cam_x, cam_z)
    fig.tight_layout()  # once: the layout does not change when the sliders move
    return fig


def _update_pinhole_view(fig: Any, focal_px: float, cam_x: float, cam_z: float) -> None:
    """Move the artists of a :func:`draw_pinhole_view` figure to new camera settings."""
    ax, board_line, edge_line, corner_line = fig._labkit_pinhole
    cube, board = scene_points()
    qc = _project(focal_px, cam_x, cam_z, cube)
    qb = _project(focal_px, cam_x, cam_z, board)
    gap = np.full(2, np.nan)
    edges = np.vstack([np.vstack([qc[i], qc[j], gap]) for i, j in _EDGES])
    board_line.set_data(qb[:, 0], qb[:, 1])
    edge_line.set_data(edges[:, 0], edges[:, 1])
    corner_line.set_data(qc[:, 0], qc[:, 1])
    ax.set_title(
        f"f = {focal_px:.0f} px, camera at x = {cam_x:+.2f} m, z = {cam_z:+.2f} m", fontsize=10
    )


def _frame(w: int, h: int) -> Any:
    from matplotlib.patches import Rectangle

    return Rectangle((-0.5, -0.5), w, h, fill=False, ec="k", lw=1.0)


def _png(fig: Any) -> bytes:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", pil_kwargs={"compress_level": 1})  # fast: redrawn live
    return buf.getvalue()


def pinhole_explorer(*, focal_px: float = 500.0, cam_x: float = 0.0, cam_z: float = -3.0) -> Any:
    """Sliders for focal length and camera position, redrawing the projected scene.

    Returns
    -------
    ipywidgets.VBox
        Carries the CSS class :data:`labkit.widgets.MAIN_WIDGET_CLASS`; its children are
        a "try this" line, the three sliders with a *Reset* button, and an ``Output``
        holding the figure (an ``ipywidgets.Image``). Attributes ``sliders``, ``reset``
        and ``redraw`` for tests.
    """
    import ipywidgets as widgets

    style = {"description_width": "9em"}
    layout = widgets.Layout(width="28em")
    f_slider = widgets.FloatSlider(
        value=focal_px,
        min=100.0,
        max=1500.0,
        step=50.0,
        readout_format=".0f",
        description="focal length (px)",
        style=style,
        layout=layout,
        continuous_update=False,
    )
    x_slider = widgets.FloatSlider(
        value=cam_x,
        min=-1.5,
        max=1.5,
        step=0.1,
        readout_format=".1f",
        description="camera x (m)",
        style=style,
        layout=layout,
        continuous_update=False,
    )
    z_slider = widgets.FloatSlider(
        value=cam_z,
        min=-6.0,
        max=-0.6,
        step=0.1,
        readout_format=".1f",
        description="camera z (m)",
        style=style,
        layout=layout,
        continuous_update=False,
    )
    # The figure is an Image widget shown inside the Output once; updates replace its bytes
    # (as in zhang_views): capturing display() into the Output on every update made
    # headless nbclient runs hang now and then (see labkit/widgets/sky_chart.py, Notes).
    figure = widgets.Image(format="png")
    out = widgets.Output()
    out.append_display_data(figure)

    reset = widgets.Button(description="Reset", tooltip="back to the starting values")
    defaults = {f_slider: focal_px, x_slider: cam_x, z_slider: cam_z}
    hold = [False]  # one redraw, not three, while Reset moves the sliders
    view = draw_pinhole_view(focal_px, cam_x, cam_z)  # one figure, its artists moved per step

    def redraw(_change: Any = None) -> None:
        if hold[0]:
            return
        _update_pinhole_view(view, f_slider.value, x_slider.value, z_slider.value)
        figure.value = _png(view)

    def on_reset(_button: Any = None) -> None:
        hold[0] = True
        try:
            for s, v in defaults.items():
                s.value = v
        finally:
            hold[0] = False
        redraw()

    reset.on_click(on_reset)
    for s in (f_slider, x_slider, z_slider):
        s.observe(redraw, names="value")
    redraw()
    try_this = widgets.HTML(
        "<b>Try this:</b> f = 500 px at z = −3 m, then f = 1000 px at z = −6 m: the front "
        "face keeps its size, the back face and the board grow towards it."
    )
    box = widgets.VBox([try_this, f_slider, x_slider, widgets.HBox([z_slider, reset]), out])
    box.add_class(MAIN_WIDGET_CLASS)
    box.sliders, box.reset, box.redraw = (f_slider, x_slider, z_slider), reset, redraw
    return box
