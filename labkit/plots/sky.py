"""Figures for lab 04: fisheye models, star overlays, residual fields."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike

__all__ = ["plot_fisheye_models", "plot_star_overlay", "plot_residual_field"]


def _ax(ax: Any, figsize: tuple[float, float] = (5.0, 4.0)) -> Any:
    if ax is not None:
        return ax
    import matplotlib.pyplot as plt

    return plt.subplots(figsize=figsize)[1]


def plot_fisheye_models(*, f: float = 1.0, ax: Any = None) -> Any:
    """Image radius ``r(theta)`` of the radial fisheye models (and the pinhole) for one ``f``.

    Examples
    --------
    >>> import matplotlib
    >>> matplotlib.use("Agg")
    >>> ax = plot_fisheye_models()
    >>> len(ax.lines)
    5
    """
    from labkit.models import fisheye_model

    ax = _ax(ax)
    theta = np.linspace(0.0, np.pi / 2, 200)
    for name in ("equidistant", "equisolid", "stereographic", "orthographic"):
        m = fisheye_model(name, f=f, cx=0.0, cy=0.0)
        ax.plot(np.degrees(theta), m.r_from_theta(theta), label=f"{name}  r = f·{_formula(name)}")
    t = theta[theta < np.radians(60)]
    ax.plot(np.degrees(t), f * np.tan(t), "k--", lw=1, label="pinhole  r = f·tan θ")
    ax.set_xlabel("angle from the optical axis θ (deg)")
    ax.set_ylabel(f"image radius r (units of f = {f:g})")
    ax.set_xlim(0, 90)
    ax.set_ylim(0, 2.2 * f)
    ax.legend(fontsize=9, loc="upper left")
    ax.grid(alpha=0.3)
    return ax


def _formula(name: str) -> str:
    return {
        "equidistant": "θ",
        "equisolid": "2 sin(θ/2)",
        "stereographic": "2 tan(θ/2)",
        "orthographic": "sin θ",
    }[name]


def plot_star_overlay(
    image: Any,
    detected: ArrayLike | None = None,
    predicted: ArrayLike | None = None,
    *,
    labels: dict[int, str] | None = None,
    ax: Any = None,
    title: str = "",
) -> Any:
    """Draw a sky image with detected stars (circles) and predicted catalogue stars (crosses).

    ``labels`` maps a row of ``predicted`` to a name written next to it.
    """
    ax = _ax(ax, (5.5, 5.5))
    if image is not None:
        img = np.asarray(image, dtype=np.float64)
        hi = np.percentile(img[img > 0], 99.5) if np.any(img > 0) else 1.0
        ax.imshow(np.sqrt(np.clip(img / hi, 0, 1)), cmap="gray", origin="upper")
    if detected is not None:
        d = np.asarray(detected, dtype=np.float64).reshape(-1, 2)
        ax.plot(d[:, 0], d[:, 1], "o", mfc="none", mec="tab:green", ms=6, mew=0.8, label="detected")
    if predicted is not None:
        p = np.asarray(predicted, dtype=np.float64).reshape(-1, 2)
        ax.plot(
            p[:, 0], p[:, 1], "+", color="tab:red", ms=6, mew=0.9, label="catalogue (predicted)"
        )
        for i, text in (labels or {}).items():
            if np.all(np.isfinite(p[i])):
                ax.annotate(
                    text,
                    p[i],
                    xytext=(5, 5),
                    textcoords="offset points",
                    color="black",
                    fontsize=9,
                    bbox={
                        "boxstyle": "round,pad=0.15",
                        "fc": "#ffd84d",
                        "ec": "none",
                        "alpha": 0.85,
                    },
                )
    ax.set_aspect("equal")
    if image is not None:
        h, w = np.asarray(image).shape[:2]
        ax.set_xlim(-0.5, w - 0.5)
        ax.set_ylim(h - 0.5, -0.5)
    else:
        ax.invert_yaxis()
    if image is not None:
        from labkit.plots.style import label_image_axes

        label_image_axes(ax, title or "sky image")
    ax.set_title(title or ax.get_title(), fontsize=10)
    if ax.get_legend_handles_labels()[0]:
        ax.legend(loc="lower right", fontsize=9)
    return ax


def plot_residual_field(
    pixels: ArrayLike,
    residuals: ArrayLike,
    *,
    scale: float = 20.0,
    center: ArrayLike | None = None,
    ax: Any = None,
    title: str = "",
) -> Any:
    """Residual vectors (observed - predicted, the library's sign), magnified, at the star pixels.

    Examples
    --------
    >>> import matplotlib
    >>> matplotlib.use("Agg")
    >>> ax = plot_residual_field([[0, 0], [10, 10]], [[1, 0], [0, 1]])
    >>> ax.get_title()
    ''
    """
    ax = _ax(ax, (5.0, 5.0))
    q = np.asarray(pixels, dtype=np.float64).reshape(-1, 2)
    r = np.asarray(residuals, dtype=np.float64).reshape(-1, 2)
    ax.quiver(
        q[:, 0],
        q[:, 1],
        r[:, 0],
        r[:, 1],
        np.hypot(r[:, 0], r[:, 1]),
        angles="xy",
        scale_units="xy",
        scale=1.0 / scale,
        cmap="viridis",
        width=0.004,
    )
    if center is not None:
        c = np.asarray(center, dtype=np.float64).reshape(2)
        ax.plot(*c, "k+", ms=10)
    ax.set_aspect("equal")
    ax.invert_yaxis()
    ax.set_title(title, fontsize=10)
    ax.set_xlabel(f"u (px); arrows x{scale:g}")
    ax.set_ylabel("v (px)")
    return ax
