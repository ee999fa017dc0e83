"""Figures that judge a calibration: per-view error, residual vectors, extrinsics in 3-D.

Every function takes either a calibration result (the contract of
:mod:`labkit.calib.result`, e.g. :class:`labkit.calib.zhang.ZhangCalibration`:
``per_view_rms``, ``rms``, ``residuals`` (observed minus predicted), ``image_points``,
``object_points``, ``poses``, ``camera``, ``image_size``) or the plain arrays, an optional
``ax``, and returns the axes it drew on. None calls ``plt.show()``.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from labkit.geometry import R_from_rvec
from labkit.plots.style import legend_not_needed

__all__ = ["plot_per_view_rms", "plot_residuals", "plot_extrinsics", "plot_std"]


def axes_or_new(
    ax: Any, projection: str | None = None, figsize: tuple[float, float] = (6, 4)
) -> Any:
    """Return ``ax``, or the axes of a new figure of ``figsize`` (3-D with ``projection``)."""
    if ax is not None:
        return ax
    import matplotlib.pyplot as plt

    fig = plt.figure(figsize=figsize)
    return fig.add_subplot(111, projection=projection) if projection else fig.add_subplot(111)


def _colors(n: int):
    import matplotlib.pyplot as plt

    cmap = plt.get_cmap("tab20" if n > 10 else "tab10")
    return [cmap(i % cmap.N) for i in range(n)]


def plot_per_view_rms(
    result: Any = None,
    ax: Any = None,
    *,
    per_view_rms: ArrayLike | None = None,
    rms: float | None = None,
    labels: Sequence[str] | None = None,
    highlight: float | None = 2.0,
    view_colors: bool = False,
) -> Any:
    """Bar chart of the RMS reprojection error of each view, with the overall RMS.

    Parameters
    ----------
    result : calibration result, optional
        Supplies ``per_view_rms`` and ``rms``.
    ax : matplotlib Axes, optional
    per_view_rms : (V,) array_like, optional
        Instead of ``result``.
    rms : float, optional
    labels : sequence of str, optional
        Bar labels (default ``1..V``).
    highlight : float or None
        Views above ``highlight x rms`` are drawn in red: the first suspects for a bad
        detection or a blurred image.
    view_colors : bool, keyword-only
        Colour each bar like its view's arrows in :func:`plot_residuals` and boards in
        :func:`plot_extrinsics` (the bars then serve as their legend); views above
        ``highlight x rms`` get a thick red edge instead.

    Returns
    -------
    matplotlib Axes

    Examples
    --------
    >>> import matplotlib
    >>> matplotlib.use("Agg")
    >>> ax = plot_per_view_rms(per_view_rms=[0.2, 0.3, 0.9], rms=0.4)
    >>> len(ax.patches)
    3
    """
    e = np.asarray(per_view_rms if per_view_rms is not None else result.per_view_rms, dtype=float)
    overall = (
        rms if rms is not None else (getattr(result, "rms", None) if result is not None else None)
    )
    if overall is None:
        overall = float(np.sqrt(np.mean(e**2)))
    ax = axes_or_new(ax)
    x = np.arange(len(e))
    limit = highlight * overall if highlight else np.inf
    bad = [bool(v > limit) for v in e]
    if view_colors:
        ax.bar(
            x,
            e,
            color=_colors(len(e)),
            edgecolor=["tab:red" if b else "none" for b in bad],
            linewidth=2.5,
        )
    else:
        ax.bar(x, e, color=["tab:red" if b else "tab:blue" for b in bad])
    ax.axhline(overall, color="k", ls="--", lw=1, label=f"overall RMS {overall:.3f} px")
    ax.set_xticks(x)
    ax.set_xticklabels(list(labels) if labels is not None else [str(i + 1) for i in x])
    ax.set_xlabel("view")
    ax.set_ylabel("RMS reprojection error (px)")
    ax.legend(loc="upper right", fontsize=9)
    ax.set_title("Reprojection error per view")
    return ax


def plot_residuals(
    result: Any = None,
    ax: Any = None,
    *,
    image_points: Sequence[ArrayLike] | None = None,
    residuals: Sequence[ArrayLike] | None = None,
    image_size: tuple[int, int] | None = None,
    scale: float | None = None,
    views: Sequence[int] | None = None,
) -> Any:
    """Residual vectors (observed - predicted) drawn at each corner over the image.

    Systematic patterns (all arrows pointing outwards near the corners of the image) mean
    a missing distortion term; random arrows of the noise size mean a good fit.

    Parameters
    ----------
    result : calibration result, optional
    ax : matplotlib Axes, optional
    image_points, residuals : sequences of (N_v, 2) array_like, optional
        Instead of ``result``.
    image_size : (width, height), optional
    scale : float, optional
        Arrow magnification (default: the largest arrow is 5 % of the image width).
    views : sequence of int, optional
        Only these views.

    Returns
    -------
    matplotlib Axes

    Examples
    --------
    >>> import matplotlib
    >>> matplotlib.use("Agg")
    >>> ax = plot_residuals(image_points=[[[10, 10], [50, 40]]], residuals=[[[0.1, 0], [0, -0.2]]],
    ...                     image_size=(64, 48))
    >>> tuple(float(v) for v in ax.get_xlim())
    (-0.5, 63.5)
    """
    q = image_points if image_points is not None else result.image_points
    r = residuals if residuals is not None else result.residuals
    size = image_size if image_size is not None else getattr(result, "image_size", None)
    idx = list(views) if views is not None else list(range(len(q)))
    ax = axes_or_new(ax, figsize=(6.4, 4.8))
    cols = _colors(len(q))
    allr = np.vstack([np.asarray(r[i], float) for i in idx]) if idx else np.zeros((1, 2))
    rmax = float(np.sqrt((allr**2).sum(1)).max()) or 1.0
    w = size[0] if size else float(np.vstack([np.asarray(q[i]) for i in idx])[:, 0].max())
    s = scale if scale is not None else 0.05 * w / rmax
    if idx:  # one artist for all arrows: fast enough for a live widget
        qa = np.vstack([np.asarray(q[i], float) for i in idx])
        ca = [cols[i] for i in idx for _ in range(len(np.asarray(q[i])))]
        ax.quiver(
            qa[:, 0],
            qa[:, 1],
            s * allr[:, 0],
            s * allr[:, 1],
            color=ca,
            angles="xy",
            scale_units="xy",
            scale=1.0,
            width=0.003,
        )
    if size:
        ax.set_xlim(-0.5, size[0] - 0.5)
        ax.set_ylim(size[1] - 0.5, -0.5)
    else:
        ax.invert_yaxis()
    ax.set_aspect("equal")
    ax.set_xlabel("u (px)")
    ax.set_ylabel("v (px)")
    ax.set_title(f"Residuals x{s:.0f} (largest {rmax:.2f} px)")
    return ax


def _board_outline(obj: np.ndarray) -> np.ndarray:
    lo, hi = obj[:, :2].min(0), obj[:, :2].max(0)
    return np.array(
        [
            [lo[0], lo[1], 0],
            [hi[0], lo[1], 0],
            [hi[0], hi[1], 0],
            [lo[0], hi[1], 0],
            [lo[0], lo[1], 0],
        ]
    )


def _frustum(K: np.ndarray, size: tuple[int, int], depth: float) -> list[np.ndarray]:
    w, h = size
    corners = np.array([[-0.5, -0.5], [w - 0.5, -0.5], [w - 0.5, h - 0.5], [-0.5, h - 0.5]])
    rays = np.column_stack([corners, np.ones(4)]) @ np.linalg.inv(K).T
    pts = rays / rays[:, 2:] * depth
    lines = [np.array([[0, 0, 0], p]) for p in pts]
    lines.append(np.vstack([pts, pts[:1]]))
    return lines


def plot_extrinsics(
    result: Any = None,
    ax: Any = None,
    *,
    frame: str = "camera",
    rvecs: ArrayLike | None = None,
    tvecs: ArrayLike | None = None,
    object_points: Sequence[ArrayLike] | None = None,
    K: ArrayLike | None = None,
    image_size: tuple[int, int] | None = None,
    views: Sequence[int] | None = None,
    unit: str = "mm",
) -> Any:
    """Draw the calibration's geometry in 3-D.

    ``frame="camera"``: the camera at the origin (its field of view as a frustum) and every
    board where it was seen. ``frame="board"``: the board at the origin and the camera at
    every place it was, ``T_board_cam = T_cam_board^-1``. Good calibrations have boards at
    varied tilts filling the field of view.

    Parameters
    ----------
    result : calibration result, optional
    ax : a 3-D matplotlib Axes, optional
    frame : {"camera", "board"}
    rvecs, tvecs : (V, 3) array_like, optional
        ``T_cam_board`` per view, instead of ``result``.
    object_points : sequence of (N_v, 2|3) array_like, optional
    K : (3, 3) array_like, optional
    image_size : (width, height), optional
    views : sequence of int, optional
    unit : str, keyword-only
        Length unit of the board points (axis labels).

    Returns
    -------
    matplotlib Axes (3-D)

    Examples
    --------
    >>> import matplotlib
    >>> matplotlib.use("Agg")
    >>> board = [[0, 0, 0], [100, 0, 0], [0, 80, 0], [100, 80, 0]]
    >>> ax = plot_extrinsics(rvecs=[[0.2, 0, 0]], tvecs=[[0, 0, 500]], object_points=[board],
    ...                      K=np.diag([500.0, 500, 1]), image_size=(640, 480))
    >>> ax.name
    '3d'
    """
    if frame not in ("camera", "board"):
        raise ValueError(f"expected frame 'camera' or 'board', got {frame!r}")
    if rvecs is None:
        rvecs = [T.rvec for T in result.poses]
    if tvecs is None:
        tvecs = [T.t for T in result.poses]
    rv = np.asarray(rvecs, float).reshape(-1, 3)
    tv = np.asarray(tvecs, float).reshape(-1, 3)
    obj = object_points if object_points is not None else result.object_points
    Km = np.asarray(K if K is not None else result.camera.K, float)
    size = image_size if image_size is not None else result.image_size
    idx = list(views) if views is not None else list(range(len(rv)))
    ax = axes_or_new(ax, projection="3d", figsize=(6, 5))
    cols = _colors(len(rv))
    outline = _board_outline(np.asarray(obj[0], float))
    depth = float(np.median(tv[:, 2])) * 0.3 if len(tv) else 1.0
    frus = _frustum(Km, size, depth)

    # plot in (x, z, -y) so "down" in the camera is down on screen
    def show(p: np.ndarray, **kw: Any) -> None:
        ax.plot(p[:, 0], p[:, 2], -p[:, 1], **kw)

    if frame == "camera":
        for seg in frus:
            show(seg, color="k", lw=1)
        corners = {
            i: _board_outline(np.asarray(obj[i], float))[:4] @ R_from_rvec(rv[i]).T + tv[i]
            for i in idx
        }
        middle = np.mean([c.mean(0) for c in corners.values()], axis=0) if corners else 0.0
        for i in idx:
            show(outline @ R_from_rvec(rv[i]).T + tv[i], color=cols[i], lw=1.5)
            # the number at the board's corner farthest from the middle of all boards: the
            # boards overlap near the middle, their outer corners spread out
            c = corners[i][np.argmax(np.linalg.norm(corners[i] - middle, axis=1))]
            ax.text(c[0], c[2], -c[1], str(i + 1), color=cols[i], fontsize=9, fontweight="bold")
        ax.set_title("Boards seen from the camera (camera-centred)")
    else:
        show(outline, color="k", lw=2)
        for i in idx:
            R = R_from_rvec(rv[i])
            Rt, tb = R.T, -R.T @ tv[i]  # T_board_cam
            for seg in frus:
                show(seg @ Rt.T + tb, color=cols[i], lw=1)
            ax.text(tb[0], tb[2], -tb[1], str(i + 1), color=cols[i], fontsize=9, fontweight="bold")
        ax.set_title("Camera positions around the board (board-centred)")
    ax.set_xlabel(f"x ({unit})")
    ax.set_ylabel(f"z ({unit})")
    ax.set_zlabel(f"-y ({unit})")
    legend_not_needed(ax, "one colour per view, numbered on the plot")
    try:
        ax.set_box_aspect((1, 1, 1))
        lims = np.array([ax.get_xlim(), ax.get_ylim(), ax.get_zlim()])
        c, r = lims.mean(1), (lims[:, 1] - lims[:, 0]).max() / 2
        ax.set_xlim(c[0] - r, c[0] + r)
        ax.set_ylim(c[1] - r, c[1] + r)
        ax.set_zlim(c[2] - r, c[2] + r)
    except AttributeError:  # pragma: no cover - very old matplotlib
        pass
    return ax


def plot_std(result: Any, ax: Any = None, *, relative: bool = True) -> Any:
    """Horizontal bars of each intrinsic's 1 sigma (relative to its value, in percent).

    Examples
    --------
    >>> import matplotlib
    >>> matplotlib.use("Agg")
    >>> from types import SimpleNamespace
    >>> r = SimpleNamespace(param_names=("fx", "k1"), params=np.array([500.0, -0.2]),
    ...                     std={"fx": 1.0, "k1": 0.01})
    >>> len(plot_std(r).patches)
    2
    """
    names = list(result.param_names)
    s = np.array([result.std[n] for n in names], float)
    v = np.asarray(result.params, float)
    val = 100 * s / np.maximum(np.abs(v), 1e-300) if relative else s
    ax = axes_or_new(ax, figsize=(5, 0.35 * len(names) + 1))
    ax.barh(np.arange(len(names)), val, color="tab:green")
    positive = val[val > 0]
    if positive.size and positive.max() > 100 * positive.min():
        ax.set_xscale("log")  # small and large sigmas side by side: every bar stays visible
    for k, v_k in enumerate(val):
        ax.text(v_k, k, f" {v_k:.2g}", va="center", fontsize=9)
    ax.set_yticks(np.arange(len(names)))
    ax.set_yticklabels(names)
    ax.invert_yaxis()
    ax.set_ylabel("parameter")
    ax.set_xlabel("1 sigma (% of value)" if relative else "1 sigma")
    ax.set_title("Parameter uncertainty")
    return ax
