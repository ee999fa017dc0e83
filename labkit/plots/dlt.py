"""Figures for lab 01: the DLT's error against noise, and reprojection residual fields."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from labkit.calib.dlt import calibrate_dlt

__all__ = ["dlt_noise_study", "plot_dlt_noise_study", "plot_residual_field"]


def dlt_noise_study(
    points_3d: ArrayLike,
    points_2d: ArrayLike,
    fx_true: float,
    *,
    noise_levels: Sequence[float] = (1e-9, 1e-7, 1e-5, 1e-3, 0.03, 0.3, 1.0, 2.0),
    trials: int = 10,
    normalize: Sequence[bool] = (True, False),
    world_offset: ArrayLike = (0.0, 0.0, 0.0),
    rng: np.random.Generator | int = 0,
) -> dict[str, Any]:
    """Relative focal-length error of the DLT as pixel noise grows, with and without normalisation.

    Parameters
    ----------
    points_3d : (N, 3) array_like
        Rig points.
    points_2d : (N, 2) array_like
        Their exact (noise-free, distortion-free) pixels.
    fx_true : float
        True focal length (px).
    noise_levels : sequence of float
        Pixel noise standard deviations to try.
    trials : int
        Noisy repetitions per level (the same noise draws for every setting).
    normalize : sequence of bool
        Settings of Hartley normalisation to compare.
    world_offset : (3,) array_like
        Added to the 3-D points: the same camera and pixels, with the world origin moved
        away from the rig (like a robot base frame), which worsens the raw conditioning.
    rng : numpy.random.Generator or int

    Returns
    -------
    dict
        ``noise`` (L,), and for each setting ``s`` in ``normalize``: ``error[s]`` (L,) RMS
        of ``|fx / fx_true - 1|`` in percent, and ``cond[s]``, the design matrix's
        condition number (mean over trials).

    Examples
    --------
    >>> g = np.arange(4.0)
    >>> X = np.array([[x, y, z] for x in g for y in g for z in (0.0, 1.0, 2.0)])
    >>> p = X + [-1.5, -1.5, 10.0]
    >>> q = 800 * p[:, :2] / p[:, 2:] + 320
    >>> s = dlt_noise_study(X, q, 800.0, noise_levels=(0.1,), trials=2)
    >>> bool(s["cond"][False][0] > s["cond"][True][0])
    True
    """
    X = np.asarray(points_3d, dtype=float) + np.asarray(world_offset, dtype=float)
    q = np.asarray(points_2d, dtype=float)
    gen = rng if isinstance(rng, np.random.Generator) else np.random.default_rng(rng)
    levels = np.asarray(noise_levels, dtype=float)
    draws = gen.standard_normal(size=(trials,) + q.shape)
    error: dict[bool, NDArray[np.float64]] = {}
    cond: dict[bool, NDArray[np.float64]] = {}
    for s in normalize:
        e = np.empty(levels.shape[0])
        c = np.empty(levels.shape[0])
        for i, sigma in enumerate(levels):
            errs, conds = [], []
            for k in range(trials):
                res = calibrate_dlt(X, q + sigma * draws[k], normalize=bool(s))
                errs.append(res.K[0, 0] / fx_true - 1.0)
                conds.append(res.condition_number)
            e[i] = 100.0 * np.sqrt(np.mean(np.square(errs)))
            c[i] = float(np.mean(conds))
        error[bool(s)] = e
        cond[bool(s)] = c
    return {"noise": levels, "error": error, "cond": cond}


def plot_dlt_noise_study(
    study: dict[str, Any],
    ax: Any = None,
    *,
    highlight: bool | None = None,
    noise_marker: float | None = None,
) -> Any:
    """Log-log plot of :func:`dlt_noise_study`: focal-length error (%) against noise (px).

    ``highlight`` draws that setting bold (the other faded); ``noise_marker`` adds a
    vertical line at a noise level. Returns the axes.
    """
    import matplotlib.pyplot as plt

    if ax is None:
        _, ax = plt.subplots(figsize=(6, 4))
    styles = {True: ("tab:blue", "normalised (Hartley)"), False: ("tab:red", "raw coordinates")}
    floor = 1e-14
    for s, e in study["error"].items():
        color, label = styles[s]
        lw, alpha = (2.5, 1.0) if highlight is None or highlight == s else (1.0, 0.35)
        ax.loglog(
            study["noise"],
            np.maximum(e, floor),
            "o-",
            color=color,
            lw=lw,
            alpha=alpha,
            label=f"{label}, cond = {np.median(study['cond'][s]):.3g}",
        )
    noise = study["noise"]
    ref = noise / noise[-1] * max(max(e[-1] for e in study["error"].values()), floor)
    ax.loglog(noise, ref, ":", color="0.5", label="proportional to the noise")
    if noise_marker is not None:
        ax.axvline(noise_marker, color="0.3", lw=1, ls="--", label="current noise")
    ax.set_xlabel("pixel noise sigma (px)")
    ax.set_ylabel("RMS error of fx (%)")
    ax.grid(True, which="major", alpha=0.3)
    ax.legend(fontsize=9, loc="upper left")
    return ax


def plot_residual_field(
    points_2d: ArrayLike,
    residuals: ArrayLike,
    ax: Any = None,
    *,
    image_size: tuple[int, int] = (640, 480),
    scale: float | None = None,
    title: str = "",
) -> Any:
    """Arrows from each observed pixel along its residual (magnified), in image coordinates.

    A radial pattern is the signature of lens distortion the model does not describe.
    """
    import matplotlib.pyplot as plt

    q = np.asarray(points_2d, dtype=float)
    e = np.asarray(residuals, dtype=float)
    if ax is None:
        _, ax = plt.subplots(figsize=(5, 3.75))
    mag = np.linalg.norm(e, axis=1)
    if scale is None:
        scale = 40.0 / max(float(np.percentile(mag, 95)), 1e-12)
    ax.quiver(
        q[:, 0],
        q[:, 1],
        e[:, 0] * scale,
        e[:, 1] * scale,
        mag,
        angles="xy",
        scale_units="xy",
        scale=1.0,
        cmap="viridis",
        width=0.004,
    )
    w, h = image_size
    ax.set_xlim(-0.5, w - 0.5)
    ax.set_ylim(h - 0.5, -0.5)
    ax.set_aspect("equal")
    rms = float(np.sqrt(np.sum(e**2) / max(len(e), 1)))
    ax.set_title(f"{title} RMS {rms:.3g} px (arrows x{scale:.3g})".strip(), fontsize=9)
    return ax
