"""Lab 04's sky chart: the catalogue projected through an adjustable posture and lens.

Sliders turn the camera (roll about its optical axis, two tilts) and change the focal
length and image centre; the chart redraws the predicted catalogue stars (red crosses)
over the detected ones (green circles), and reports how far predictions are from their
nearest detection. Students feel which parameter moves which stars: a rotation about the
axis turns the whole sky, a tilt shifts it, a wrong focal length scales it radially -- the
signature the seed paper saw.
"""

from __future__ import annotations

import io
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from labkit.widgets import MAIN_WIDGET_CLASS

__all__ = ["draw_sky_chart", "sky_chart"]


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
) -> Any:
    """Draw the chart; returns a matplotlib ``Figure`` (not attached to pyplot).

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
    fig = Figure(figsize=(5.6, 5.6), dpi=80)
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
    w, h = image_size
    ax.set_xlim(-0.5, w - 0.5)
    ax.set_ylim(h - 0.5, -0.5)
    txt = "no visible catalogue star"
    if np.any(ok) and det.shape[0]:
        dist, _ = cKDTree(det).query(q[ok])
        txt = (
            f"{int(ok.sum())} catalogue stars (V <= {max_magnitude:g}); median distance to the "
            f"nearest detection {np.median(dist):.2f} px"
        )
    ax.set_title(txt, fontsize=9)
    fig.subplots_adjust(left=0.1, right=0.98, top=0.94, bottom=0.06)  # tight_layout draws twice
    return fig


def _png(fig: Any) -> bytes:
    buf = io.BytesIO()
    fig.savefig(buf, format="png")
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
        Carries the CSS class :data:`labkit.widgets.MAIN_WIDGET_CLASS`: six sliders and an
        ``ipywidgets.Image`` holding the chart as a PNG.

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
    style = {"description_width": "9em"}
    layout = widgets.Layout(width="30em")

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

    s_roll = slider("roll about axis (deg)", 0.0, -180.0, 180.0, 0.5)
    s_tx = slider("tilt x (deg)", 0.0, -10.0, 10.0, 0.1)
    s_ty = slider("tilt y (deg)", 0.0, -10.0, 10.0, 0.1)
    s_f = slider("f (px)", float(camera.f), 0.7 * camera.f, 1.3 * camera.f, 0.5)
    s_cx = slider("cx (px)", float(camera.cx), camera.cx - 40, camera.cx + 40, 0.5)
    s_cy = slider("cy (px)", float(camera.cy), camera.cy - 40, camera.cy + 40, 0.5)
    chart = widgets.Image(format="png")

    def redraw(_change: Any = None) -> None:
        R = _posture(R0, s_roll.value, s_tx.value, s_ty.value)
        cam = dataclasses.replace(camera, f=s_f.value, cx=s_cx.value, cy=s_cy.value)
        chart.value = _png(
            draw_sky_chart(
                detected,
                directions,
                vmag,
                R,
                cam,
                image_size=image_size,
                image=image,
                names=names,
                max_magnitude=max_magnitude,
            )
        )

    sliders = (s_roll, s_tx, s_ty, s_f, s_cx, s_cy)
    for s in sliders:
        s.observe(redraw, names="value")
    redraw()
    box = widgets.VBox([*sliders, chart])
    box.add_class(MAIN_WIDGET_CLASS)
    return box
