"""Figures of lab 03: the distortion field (Bouguet style), uncertainty and cross-validation maps.

Error vectors over the image are drawn by :func:`labkit.plots.calibration.plot_residuals`
(pass ``image_points=`` and ``residuals=`` for any of the three error spaces).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from labkit.plots.calibration import axes_or_new

__all__ = [
    "distortion_displacement",
    "plot_distortion_field",
    "plot_distorted_grid",
    "plot_uncertainty_map",
    "plot_crossval_map",
]


def distortion_displacement(
    camera: Any,
    *,
    component: str = "total",
    step: float = 40.0,
    image_size: tuple[int, int] | None = None,
) -> tuple[NDArray[np.float64], ...]:
    """Grid of ideal pixels and the displacement (px) the lens gives them.

    Parameters
    ----------
    camera : PinholeCamera
    component : {"total", "radial", "tangential"}
        Which part of the Brown-Conrady model: ``k1, k2, k3`` only, ``p1, p2`` only, or all.
    step : float
        Grid spacing (px).
    image_size : (width, height), optional

    Returns
    -------
    U, V : (H, W) ndarray
        Ideal (undistorted) pixel positions.
    dU, dV : (H, W) ndarray
        Distorted minus ideal position, px.

    Examples
    --------
    >>> from labkit.models import PinholeCamera, BrownConrady
    >>> cam = PinholeCamera(500.0, 500.0, 320.0, 240.0, distortion=BrownConrady(k1=-0.2),
    ...                     image_size=(640, 480))
    >>> U, V, dU, dV = distortion_displacement(cam, step=320)
    >>> float(dU[0, 0].round(3))
    40.96
    """
    from labkit.models import BrownConrady

    if component not in ("total", "radial", "tangential"):
        raise ValueError(
            f"expected `component` in ('total', 'radial', 'tangential'), got {component!r}"
        )
    size = image_size if image_size is not None else camera.image_size
    if size is None:
        raise ValueError("pass `image_size`: the camera has none")
    w, h = size
    k1, k2, p1, p2, k3 = camera.dist_coeffs
    if component == "radial":
        d = BrownConrady(k1=k1, k2=k2, k3=k3)
    elif component == "tangential":
        d = BrownConrady(p1=p1, p2=p2)
    else:
        d = BrownConrady(k1, k2, p1, p2, k3)
    u = np.arange(0.0, w - 0.5 + 1e-9, step)
    v = np.arange(0.0, h - 0.5 + 1e-9, step)
    U, V = np.meshgrid(u, v)
    q = np.column_stack([U.ravel(), V.ravel()])
    x = camera.normalized_from_pixels(q)
    qd = camera.pixels_from_normalized(d.distort(x))
    D = (qd - q).reshape(len(v), len(u), 2)
    return U, V, D[..., 0], D[..., 1]


def plot_distortion_field(
    camera: Any,
    ax: Any = None,
    *,
    component: str = "total",
    step: float = 40.0,
    image_size: tuple[int, int] | None = None,
    levels: int = 8,
) -> Any:
    """Arrows from ideal to distorted pixel and contours of the displacement in px.

    As Bouguet's ``visualize_distortions``: the principal point is a circle, the image centre a
    cross, contour labels in pixels.

    Examples
    --------
    >>> import matplotlib
    >>> matplotlib.use("Agg")
    >>> from labkit.models import PinholeCamera, BrownConrady
    >>> cam = PinholeCamera(500.0, 500.0, 320.0, 240.0, distortion=BrownConrady(k1=-0.2),
    ...                     image_size=(640, 480))
    >>> ax = plot_distortion_field(cam, component="radial")
    >>> ax.get_title()
    'Radial component of the distortion'
    """
    size = image_size if image_size is not None else camera.image_size
    U, V, dU, dV = distortion_displacement(camera, component=component, step=step, image_size=size)
    Uf, Vf, dUf, dVf = distortion_displacement(
        camera, component=component, step=max(step / 2, 5.0), image_size=size
    )
    ax = axes_or_new(ax, figsize=(6.4, 4.8))
    mag = np.hypot(dUf, dVf)
    ax.quiver(U, V, dU, dV, angles="xy", scale_units="xy", scale=1.0, color="k", width=0.003)
    if np.ptp(mag) > 1e-9:
        cs = ax.contour(Uf, Vf, mag, levels=levels, colors="tab:blue", linewidths=0.8)
        for label in ax.clabel(cs, fmt="%.2g", fontsize=9):  # boxed: readable over the arrows
            label.set_bbox({"facecolor": "white", "edgecolor": "none", "alpha": 0.8, "pad": 0.5})
        ax.plot([], [], "-", color="tab:blue", lw=0.8, label="displacement (px)")
    w, h = size
    ax.plot(camera.cx, camera.cy, "o", mfc="none", mec="tab:red", ms=8, label="principal point")
    ax.plot((w - 1) / 2, (h - 1) / 2, "x", color="tab:red", ms=8, label="image centre")
    ax.set_xlim(-0.5, w - 0.5)
    ax.set_ylim(h - 0.5, -0.5)
    ax.set_aspect("equal")
    ax.set_xlabel("u (px)")
    ax.set_ylabel("v (px)")
    ax.legend(loc="lower right", fontsize=9)
    ax.set_title(
        f"{component.capitalize()} component of the distortion"
        if component != "total"
        else "Complete distortion model"
    )
    return ax


def plot_distorted_grid(
    camera: Any, ax: Any = None, *, n_lines: int = 13, image_size: tuple[int, int] | None = None
) -> Any:
    """Draw a regular grid of straight lines in the ideal image, as the lens bends it.

    Examples
    --------
    >>> import matplotlib
    >>> matplotlib.use("Agg")
    >>> from labkit.models import PinholeCamera, BrownConrady
    >>> cam = PinholeCamera(500.0, 500.0, 320.0, 240.0, distortion=BrownConrady(k1=-0.2),
    ...                     image_size=(640, 480))
    >>> len(plot_distorted_grid(cam, n_lines=5).lines)
    10
    """
    size = image_size if image_size is not None else camera.image_size
    w, h = size
    ax = axes_or_new(ax, figsize=(6.4, 4.8))
    t = np.linspace(0.0, 1.0, 60)
    for s in np.linspace(0.0, 1.0, n_lines):
        for q in (
            np.column_stack([t * (w - 1), np.full_like(t, s * (h - 1))]),
            np.column_stack([np.full_like(t, s * (w - 1)), t * (h - 1)]),
        ):
            x = camera.normalized_from_pixels(q)
            if camera.distortion is not None:
                x = camera.distortion.distort(x)
            qd = camera.pixels_from_normalized(x)
            ax.plot(qd[:, 0], qd[:, 1], "-", color="tab:blue", lw=0.8)
    ax.add_patch(
        __import__("matplotlib.patches", fromlist=["Rectangle"]).Rectangle(
            (-0.5, -0.5), w, h, fill=False, ec="k", lw=1.0
        )
    )
    pad = 0.15 * w
    ax.set_xlim(-pad, w + pad)
    ax.set_ylim(h + pad, -pad)
    ax.set_aspect("equal")
    ax.set_xlabel("u (px)")
    ax.set_ylabel("v (px)")
    ax.set_title("Straight lines through the lens (box: the image)")
    return ax


def plot_uncertainty_map(umap: Any, ax: Any = None, *, title: str | None = None) -> Any:
    """Draw filled contours of the 1-sigma projection uncertainty (px) of an `UncertaintyMap`."""
    import matplotlib.pyplot as plt

    ax = axes_or_new(ax, figsize=(6.4, 4.8))
    cf = ax.contourf(umap.u, umap.v, umap.sigma, levels=12, cmap="viridis")
    cs = ax.contour(umap.u, umap.v, umap.sigma, levels=6, colors="w", linewidths=0.6)
    ax.clabel(cs, fmt="%.2g", fontsize=9)
    plt.colorbar(cf, ax=ax, label="sigma (px)")
    ax.set_ylim(umap.v[-1], umap.v[0])
    ax.set_aspect("equal")
    ax.set_xlabel("u (px)")
    ax.set_ylabel("v (px)")
    ax.set_title(title or "Projection uncertainty, 1 sigma (px)")
    return ax


def plot_crossval_map(cv: Any, ax: Any = None) -> Any:
    """Draw the difference between two subset calibrations (colour) and its prediction (lines)."""
    import matplotlib.pyplot as plt

    ax = axes_or_new(ax, figsize=(6.4, 4.8))
    cf = ax.contourf(cv.u, cv.v, cv.norm, levels=12, cmap="magma")
    cs = ax.contour(cv.u, cv.v, cv.predicted_sigma, levels=6, colors="c", linewidths=0.8)
    ax.clabel(cs, fmt="%.2g", fontsize=9)
    plt.colorbar(cf, ax=ax, label="|difference| (px)")
    ax.set_ylim(cv.v[-1], cv.v[0])
    ax.set_aspect("equal")
    ax.set_xlabel("u (px)")
    ax.set_ylabel("v (px)")
    ax.set_title(f"Subsets A vs B: colour = difference, lines = predicted (ratio {cv.ratio:.2f})")
    return ax
