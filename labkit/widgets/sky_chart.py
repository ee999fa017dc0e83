"""Lab 04's sky chart: the catalogue projected through an adjustable posture and lens.

Sliders turn the camera (roll about its optical axis, two tilts) and change the focal
length and image centre; the chart redraws the predicted catalogue stars (red crosses)
over the detected ones (green circles), and reports how far predictions are from their
nearest detection. Students feel which parameter moves which stars: a rotation about the
axis turns the whole sky, a tilt shifts it, a wrong focal length scales it radially -- the
signature Mori et al. saw in their aurora cameras.
"""

from __future__ import annotations

import io
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from labkit.widgets import MAIN_WIDGET_CLASS

__all__ = ["draw_sky_chart", "SkyChartView", "sky_chart"]

#: The one-line suggestion shown above the sliders.
TRY_THIS = (
    "Try this: turn the roll (about the optical axis) until the red crosses fall on the green "
    "circles, then the tilts; then change f and watch the stars near the edge move radially."
)


def _posture(R0: np.ndarray, roll: float, tilt_x: float, tilt_y: float) -> np.ndarray:
    from labkit.geometry import R_from_euler

    return R_from_euler("zxy", [roll, tilt_x, tilt_y], degrees=True) @ R0


def draw_sky_chart(
    detected: ArrayLike,
    directions: ArrayLike,
    vmag: ArrayLike,
    R_cam_ref: ArrayLike,
    camera: Any,
    *,
    image_size: tuple[int, int],
    image: Any = None,
    names: dict[int, str] | None = None,
    max_magnitude: float = 4.5,
    title_prefix: str = "",
) -> Any:
    """Draw the chart; returns a matplotlib ``Figure`` (not attached to pyplot).

    ``title_prefix`` is written before the chart's title (the widget says "starting guess").

    Examples
    --------
    >>> from labkit.models import Equisolid
    >>> fig = draw_sky_chart([[200.0, 200.0]], [[0, 0, 1.0]], [1.0], np.eye(3),
    ...                      Equisolid(140.0, 199.5, 199.5), image_size=(400, 400))
    >>> len(fig.axes)
    1
    """
    from matplotlib.figure import Figure
    from scipy.spatial import cKDTree

    from labkit.models import project_directions
    from labkit.plots.sky import plot_star_overlay

    det = np.asarray(getattr(detected, "pixels", detected), dtype=np.float64).reshape(-1, 2)
    v = np.asarray(getattr(directions, "enu", directions), dtype=np.float64).reshape(-1, 3)
    mags = np.asarray(vmag, dtype=np.float64).reshape(-1)
    sel = np.flatnonzero(mags <= max_magnitude)
    q, ok = project_directions(
        camera, v[sel], R_cam_ref, image_size=image_size, min_altitude_deg=0.0
    )
    from labkit.plots import WIDGET_DPI

    fig = Figure(figsize=(6.2, 6.4), dpi=WIDGET_DPI)
    ax = fig.add_subplot()
    labels = {}
    if names:
        where = {int(s): k for k, s in enumerate(sel)}
        labels = {where[i]: t for i, t in names.items() if i in where}
    if image is not None:
        img = np.asarray(image)
        step = max(1, int(np.ceil(max(img.shape[:2]) / 400)))
        small = img[::step, ::step]
        ax.imshow(
            np.sqrt(np.clip(small / max(np.percentile(small, 99.5), 1), 0, 1)),
            cmap="gray",
            extent=(-0.5, img.shape[1] - 0.5, img.shape[0] - 0.5, -0.5),
        )
    plot_star_overlay(None, det, q, labels=labels, ax=ax)
    ax.set_xlabel("u (px)")
    ax.set_ylabel("v (px)")
    w, h = image_size
    ax.set_xlim(-0.5, w - 0.5)
    ax.set_ylim(h - 0.5, -0.5)
    ax.set_title(title_prefix + _title(cKDTree(det), q, ok, max_magnitude), fontsize=10)
    fig.subplots_adjust(left=0.13, right=0.98, top=0.86, bottom=0.09)  # tight_layout draws twice
    return fig


def _title(tree: Any, q: np.ndarray, ok: np.ndarray, max_magnitude: float) -> str:
    if not np.any(ok) or tree.n == 0:
        return "no visible catalogue star"
    dist, _ = tree.query(q[ok])
    return (
        f"{int(ok.sum())} catalogue stars (V <= {max_magnitude:g}),\nmedian distance to the "
        f"nearest detection {np.median(dist):.2f} px"
    )


class SkyChartView:
    """The chart of :func:`draw_sky_chart`, drawn once, then updated for each slider step.

    The image, the detections, the axes and the legend do not change when the posture or the
    lens does: they are rendered once, and an update only draws the predicted stars, their
    names and the title over that background (matplotlib's blitting), which is several times
    faster than drawing the whole figure again.

    Parameters
    ----------
    detected, directions, vmag, R_cam_ref, camera, image_size, image, names, max_magnitude
        As for :func:`draw_sky_chart` (the posture and camera to start from).

    Examples
    --------
    >>> from labkit.models import Equisolid
    >>> view = SkyChartView([[200.0, 200.0]], [[0, 0, 1.0]], [1.0], np.eye(3),
    ...                     Equisolid(140.0, 199.5, 199.5), image_size=(400, 400))
    >>> len(view.render(np.eye(3), Equisolid(150.0, 199.5, 199.5))) > 1000  # JPEG bytes
    True
    """

    def __init__(
        self,
        detected: ArrayLike,
        directions: ArrayLike,
        vmag: ArrayLike,
        R_cam_ref: ArrayLike,
        camera: Any,
        *,
        image_size: tuple[int, int],
        image: Any = None,
        names: dict[int, str] | None = None,
        max_magnitude: float = 4.5,
    ) -> None:
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from scipy.spatial import cKDTree

        det = np.asarray(getattr(detected, "pixels", detected), dtype=np.float64).reshape(-1, 2)
        v = np.asarray(getattr(directions, "enu", directions), dtype=np.float64).reshape(-1, 3)
        sel = np.flatnonzero(np.asarray(vmag, dtype=np.float64).reshape(-1) <= max_magnitude)
        self._v, self._size, self._max_mag = v[sel], image_size, max_magnitude
        self._tree = cKDTree(det)
        self.figure = draw_sky_chart(
            det,
            directions,
            vmag,
            R_cam_ref,
            camera,
            image_size=image_size,
            image=image,
            max_magnitude=max_magnitude,
        )
        self._ax = ax = self.figure.axes[0]
        self._pred = next(ln for ln in ax.lines if ln.get_label() == "catalogue (predicted)")
        where = {int(s): k for k, s in enumerate(sel)}
        self._names = {
            where[i]: ax.annotate(
                text,
                (0.0, 0.0),
                xytext=(5, 5),
                textcoords="offset points",
                color="black",
                fontsize=9,
                bbox={"boxstyle": "round,pad=0.15", "fc": "#ffd84d", "ec": "none", "alpha": 0.85},
            )
            for i, text in (names or {}).items()
            if i in where
        }
        self._dynamic = [self._pred, ax.title, *self._names.values()]
        for a in self._dynamic:
            a.set_visible(False)
        ax.title.set_visible(True)  # an invisible title is placed far above the axes
        ax.title.set_text("")  # an empty one is placed as usual and draws nothing
        self._canvas = FigureCanvasAgg(self.figure)
        self._canvas.draw()
        self._background = self._canvas.copy_from_bbox(self.figure.bbox)

    def render(self, R_cam_ref: ArrayLike, camera: Any, *, title_prefix: str = "") -> bytes:
        """Redraw the predicted stars for a posture and a camera; return the chart as JPEG."""
        from PIL import Image

        from labkit.models import project_directions

        q, ok = project_directions(
            camera, self._v, R_cam_ref, image_size=self._size, min_altitude_deg=0.0
        )
        self._pred.set_data(q[:, 0], q[:, 1])
        self._pred.set_visible(True)
        for k, text in self._names.items():
            shown = bool(np.all(np.isfinite(q[k])))
            text.set_visible(shown)
            if shown:
                text.xy = (float(q[k, 0]), float(q[k, 1]))
        self._ax.title.set_text(title_prefix + _title(self._tree, q, ok, self._max_mag))
        self._ax.title.set_visible(True)
        self._canvas.restore_region(self._background)
        for a in self._dynamic:
            if a.get_visible():
                self._ax.draw_artist(a)
        buf = io.BytesIO()  # JPEG: a sky photo encodes ~8x faster than as PNG, at 1/3 the size
        Image.fromarray(np.asarray(self._canvas.buffer_rgba())[..., :3]).save(
            buf, format="jpeg", quality=90
        )
        return buf.getvalue()


def _png(fig: Any) -> bytes:
    from labkit.plots import WIDGET_DPI

    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=WIDGET_DPI, pil_kwargs={"compress_level": 1})  # fast
    return buf.getvalue()


def sky_chart(
    detected: ArrayLike,
    directions: ArrayLike,
    vmag: ArrayLike,
    R_cam_ref: ArrayLike,
    camera: Any,
    *,
    image_size: tuple[int, int],
    image: Any = None,
    names: dict[int, str] | None = None,
    max_magnitude: float = 4.5,
) -> Any:
    """Build sliders for posture (roll, tilts) and lens (f, cx, cy) over :func:`draw_sky_chart`.

    Parameters
    ----------
    detected : (K, 2) array_like or StarDetections
    directions : (N, 3) array_like or StarDirections
        Catalogue directions (ENU).
    vmag : (N,) array_like
    R_cam_ref, camera
        The starting posture and radial fisheye model (``f``, ``cx``, ``cy``).
    image_size : (width, height)
    image : ndarray, optional
        Drawn underneath (downsampled to ~400 px).
    names : dict, optional
        Catalogue row -> label for a few bright stars.

    Returns
    -------
    ipywidgets.VBox
        Carries the CSS class :data:`labkit.widgets.MAIN_WIDGET_CLASS`: a "try this" line,
        six sliders, a reset button and an ``ipywidgets.Image`` holding the chart (a JPEG).

    Notes
    -----
    The chart is an ``Image`` widget whose value is replaced, not a figure displayed into an
    ``Output`` widget: a headless client (nbclient, as in CI, ``labkit check`` and
    ``nbconvert --execute``) mirrors every ``Output`` capture back to the kernel on the
    shell channel while it waits there for the cell's reply, and under load that reply was
    sometimes never noticed, so the cell hung until its timeout (``scripts/notebook_probe.py``
    catches it in the act). An ``Image`` only sends from kernel to client.
    """
    import dataclasses

    import ipywidgets as widgets

    R0 = np.asarray(R_cam_ref, dtype=np.float64)
    style = {"description_width": "7em"}
    layout = widgets.Layout(width="32em")

    def slider(desc: str, value: float, lo: float, hi: float, step: float) -> Any:
        return widgets.FloatSlider(
            value=value,
            min=lo,
            max=hi,
            step=step,
            description=desc,
            style=style,
            layout=layout,
            continuous_update=False,
        )

    s_roll = slider("roll (deg)", 0.0, -180.0, 180.0, 0.5)  # about the optical axis
    s_tx = slider("tilt x (deg)", 0.0, -10.0, 10.0, 0.1)
    s_ty = slider("tilt y (deg)", 0.0, -10.0, 10.0, 0.1)
    s_f = slider("f (px)", float(camera.f), 0.7 * camera.f, 1.3 * camera.f, 0.5)
    s_cx = slider("cx (px)", float(camera.cx), camera.cx - 40, camera.cx + 40, 0.5)
    s_cy = slider("cy (px)", float(camera.cy), camera.cy - 40, camera.cy + 40, 0.5)
    chart = widgets.Image(format="jpeg", layout=widgets.Layout(max_width="640px"))
    view = SkyChartView(
        detected,
        directions,
        vmag,
        R0,
        camera,
        image_size=image_size,
        image=image,
        names=names,
        max_magnitude=max_magnitude,
    )
    sliders = (s_roll, s_tx, s_ty, s_f, s_cx, s_cy)
    start = [s.value for s in sliders]
    reset = widgets.Button(description="reset", tooltip="back to the starting guess")
    holding = [False]

    def redraw(_change: Any = None) -> None:
        if holding[0]:
            return
        at_start = [s.value for s in sliders] == start
        R = _posture(R0, s_roll.value, s_tx.value, s_ty.value)
        cam = dataclasses.replace(camera, f=s_f.value, cx=s_cx.value, cy=s_cy.value)
        prefix = "starting guess (tentative lens, nominal posture)\n" if at_start else ""
        chart.value = view.render(R, cam, title_prefix=prefix)

    def on_reset(_button: Any = None) -> None:
        holding[0] = True
        try:
            for s, v in zip(sliders, start, strict=True):
                s.value = v
        finally:
            holding[0] = False
        redraw()

    for s in sliders:
        s.observe(redraw, names="value")
    reset.on_click(on_reset)
    redraw()
    box = widgets.VBox([widgets.HTML(f"<i>{TRY_THIS}</i>"), *sliders, reset, chart])
    box.add_class(MAIN_WIDGET_CLASS)
    return box
