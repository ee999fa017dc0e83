"""The HTML report of ``labkit calibrate --report DIR``: the labs' figures for your own camera.

:func:`write_report` writes ``DIR/index.html`` and one PNG per figure next to it:

- ``per_view.png`` - RMS of each view, the outliers in red
  (:func:`labkit.plots.calibration.plot_per_view_rms`, lab 03);
- ``residuals.png`` - the residual vectors over the image, magnified
  (:func:`labkit.plots.calibration.plot_residuals`);
- ``coverage.png`` - every detected corner over the image and the capture coach's grid:
  the cells no view covered are where the model is extrapolated;
- ``distortion.png`` - the displacement from the ideal pinhole image to the lens's
  (:func:`labkit.plots.distortion.plot_distortion_field` for the pinhole models; for a
  fisheye, the same arrows from an ideal pinhole with the same focal length, where one
  exists, up to 75 degrees off the axis);
- ``uncertainty.png`` - the 1-sigma projection uncertainty over the image from the
  covariance (:func:`labkit.diagnostics.projection_uncertainty_map` for the pinhole models,
  the same propagation through the fisheye model's parameter Jacobian otherwise;
  :func:`labkit.plots.distortion.plot_uncertainty_map`);
- ``extrinsics.png`` - the boards as the camera saw them
  (:func:`labkit.plots.calibration.plot_extrinsics`);

with the warnings and their fixes, the parameters with their sigma, the per-view errors
with the image names, the flagged corners and, for ``--model auto``, the model comparison.
"""

from __future__ import annotations

import html
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = ["write_report", "projection_sigma_map", "distortion_displacement_any"]

_PINHOLE = ("none", "radial2", "radial3", "brown4", "brown5")


def _grid(size: tuple[int, int], step: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    w, h = size
    return np.arange(0.0, w - 0.5, step), np.arange(0.0, h - 0.5, step)


def projection_sigma_map(result: Any, *, step: float | None = None) -> Any:
    """1-sigma projection uncertainty (px) on a grid over the image, for any labkit model.

    The covariance of the free intrinsics ``C`` is propagated to the pixel of each fixed
    ray, ``J C J^T`` with ``J`` the model's ``params_jacobian`` (poses marginalised, as in
    :mod:`labkit.diagnostics.uncertainty`).

    Returns
    -------
    labkit.diagnostics.UncertaintyMap
        ``u``, ``v``, ``covariance`` and ``sigma`` (NaN outside the model's field of view).

    Examples
    --------
    >>> from labkit.models import Equisolid
    >>> from labkit.calib.result import CalibrationResult
    >>> class R(CalibrationResult): image_size = (64, 48)
    >>> r = R(camera=Equisolid(30.0, 31.5, 23.5), residuals=(), rms=0.0,
    ...       param_names=("cx", "cy"), params=np.zeros(2), covariance=np.eye(2), poses=())
    >>> m = projection_sigma_map(r, step=32.0)
    >>> m.sigma.round(6)
    array([[1.414214, 1.414214],
           [1.414214, 1.414214]])
    """
    from labkit.diagnostics import UncertaintyMap

    cam = result.camera
    size = tuple(int(v) for v in result.image_size)
    st = float(step) if step is not None else max(size) / 40.0
    u, v = _grid(size, st)  # type: ignore[arg-type]
    U, V = np.meshgrid(u, v)
    q = np.column_stack([U.ravel(), V.ravel()])
    rays = cam.unproject(q, invalid="nan")
    ok = np.all(np.isfinite(rays), axis=1)
    names = type(cam).PARAM_NAMES
    idx = [names.index(n) for n in result.param_names]
    C = np.asarray(result.covariance, dtype=np.float64)
    cov = np.full((q.shape[0], 2, 2), np.nan)
    if np.any(ok):
        J = cam.params_jacobian(rays[ok])[:, :, idx]
        cov[ok] = J @ C @ np.swapaxes(J, 1, 2)
    grid = cov.reshape(len(v), len(u), 2, 2)
    return UncertaintyMap(u, v, grid, np.sqrt(np.trace(grid, axis1=2, axis2=3)))


def distortion_displacement_any(
    camera: Any, image_size: tuple[int, int], *, step: float = 40.0, max_deg: float = 75.0
) -> tuple[NDArray[np.float64], ...]:
    """Ideal pinhole pixels and the displacement (px) the lens gives them, for any model.

    The ideal image is the pinhole with the model's ``K`` (the same focal length and
    principal point): a ray seen at pixel ``q`` would be at ``K (x/z, y/z, 1)``; the
    displacement is ``q`` minus that. Rays more than ``max_deg`` off the axis are left out
    (NaN): a pinhole cannot image them at all.

    Returns
    -------
    U, V, dU, dV : (H, W) ndarray
        Ideal positions and ``actual - ideal``.
    """
    K = np.asarray(camera.K, dtype=np.float64)
    u, v = _grid(image_size, step)
    G = np.meshgrid(u, v)
    q = np.column_stack([G[0].ravel(), G[1].ravel()])
    rays = camera.unproject(q, invalid="nan")
    ideal = np.full_like(q, np.nan)
    ok = np.all(np.isfinite(rays), axis=1) & (rays[:, 2] > np.cos(np.radians(max_deg)))
    x = rays[ok, :2] / rays[ok, 2:3]
    ideal[ok] = x @ K[:2, :2].T + K[:2, 2]
    d = q - ideal
    shape = (len(v), len(u))
    return (
        ideal[:, 0].reshape(shape),
        ideal[:, 1].reshape(shape),
        d[:, 0].reshape(shape),
        d[:, 1].reshape(shape),
    )


# --------------------------------------------------------------------------- figures


def _save(fig: Any, path: Path) -> str:
    fig.savefig(path, dpi=100, bbox_inches="tight")
    import matplotlib.pyplot as plt

    plt.close(fig)
    return path.name


def _fig_per_view(run: Any, out: Path) -> str:
    import matplotlib.pyplot as plt

    from labkit.plots.calibration import plot_per_view_rms

    n = len(run.names)
    fig, ax = plt.subplots(figsize=(max(6.0, 0.32 * n + 2), 3.6))
    labels = [Path(nm).stem[-10:] for nm in run.names]
    plot_per_view_rms(
        per_view_rms=run.result.per_view_rms, rms=run.result.rms, labels=labels, ax=ax
    )
    for t in ax.get_xticklabels():
        t.set_rotation(70)
        t.set_fontsize(7)
    return _save(fig, out / "per_view.png")


def _fig_residuals(run: Any, out: Path) -> str:
    import matplotlib.pyplot as plt

    from labkit.plots.calibration import plot_residuals

    fig, ax = plt.subplots(figsize=(6.4, 4.8))
    plot_residuals(
        image_points=run.result.image_points,
        residuals=run.result.residuals,
        image_size=run.result.image_size,
        ax=ax,
    )
    for o in run.outliers:
        if np.all(np.isfinite(o.pixel)):
            ax.plot(*o.pixel, "o", mfc="none", mec="tab:red", ms=9)
    return _save(fig, out / "residuals.png")


def _fig_coverage(run: Any, out: Path) -> str:
    import matplotlib.pyplot as plt

    from labkit.capture.coach import CaptureCoach

    size = tuple(int(v) for v in run.result.image_size)
    coach = CaptureCoach(run.board, square_size=run.square_size)
    for c, T in zip(run.corners, run.result.poses, strict=True):
        coach.remember(c, size, T_cam_board=T)  # type: ignore[arg-type]
    heat = coach.heatmap()
    w, h = size
    fig, ax = plt.subplots(figsize=(6.4, 4.8))
    im = ax.imshow(heat, extent=(-0.5, w - 0.5, h - 0.5, -0.5), cmap="Greens", alpha=0.6, vmin=0)
    plt.colorbar(im, ax=ax, label="corners per cell")
    allc = np.vstack(run.corners)
    ax.plot(allc[:, 0], allc[:, 1], ".", ms=1.5, color="k")
    gx, gy = coach.grid
    for i in range(1, gx):
        ax.axvline(i * w / gx - 0.5, color="0.6", lw=0.5)
    for j in range(1, gy):
        ax.axhline(j * h / gy - 0.5, color="0.6", lw=0.5)
    ax.set_xlim(-0.5, w - 0.5)
    ax.set_ylim(h - 0.5, -0.5)
    ax.set_aspect("equal")
    ax.set_title(f"Coverage: {coach.coverage:.0%} of the grid cells hold a corner")
    return _save(fig, out / "coverage.png")


def _fig_distortion(run: Any, out: Path) -> str:
    import matplotlib.pyplot as plt

    w0, h0 = (int(v) for v in run.result.image_size)
    size = (w0, h0)
    cam = run.result.camera
    fig, ax = plt.subplots(figsize=(6.4, 4.8))
    if run.model in _PINHOLE:
        from labkit.plots.distortion import plot_distortion_field

        plot_distortion_field(cam, ax=ax, image_size=size, step=max(size) / 16)
    else:
        U, V, dU, dV = distortion_displacement_any(cam, size, step=max(size) / 16)
        Uf, Vf, dUf, dVf = distortion_displacement_any(cam, size, step=max(size) / 48)
        mag = np.hypot(dUf, dVf)
        if np.any(np.isfinite(mag)) and np.nanmax(mag) > 0:
            cs = ax.contour(Uf, Vf, mag, levels=8, colors="tab:blue", linewidths=0.8)
            ax.clabel(cs, fmt="%.0f", fontsize=7)
        ax.quiver(U, V, dU, dV, angles="xy", scale_units="xy", scale=1.0, width=0.003)
        w, h = size
        ax.plot(cam.cx, cam.cy, "o", mfc="none", mec="tab:red", ms=8, label="principal point")
        ax.set_xlim(-0.5 - 0.3 * w, 1.3 * w)
        ax.set_ylim(1.3 * h, -0.5 - 0.3 * h)
        ax.add_patch(plt.Rectangle((-0.5, -0.5), w, h, fill=False, ec="k", lw=1.0))
        ax.set_aspect("equal")
        ax.legend(loc="lower right", fontsize=7)
        ax.set_title(f"{run.model}: from an ideal pinhole (same f) to the lens, px (<= 75 deg)")
    return _save(fig, out / "distortion.png")


def _fig_uncertainty(run: Any, out: Path) -> str:
    import matplotlib.pyplot as plt

    from labkit.plots.distortion import plot_uncertainty_map

    res = run.result
    if run.model in _PINHOLE:
        from labkit.diagnostics import projection_uncertainty_map

        umap = projection_uncertainty_map(res, step=max(res.image_size) / 40.0)
    else:
        umap = projection_sigma_map(res)
    title = None
    finite = umap.sigma[np.isfinite(umap.sigma)]
    if finite.size:
        cap = float(np.percentile(finite, 90))
        if finite.max() > 3 * cap > 0:  # the rim (never seen by a board) would hide the rest
            from labkit.diagnostics import UncertaintyMap

            umap = UncertaintyMap(umap.u, umap.v, umap.covariance, np.minimum(umap.sigma, cap))
            title = (
                f"Projection uncertainty, 1 sigma (px), shown up to {cap:.2g} px "
                f"(max {finite.max():.2g} px at the rim)"
            )
    fig, ax = plt.subplots(figsize=(6.4, 4.8))
    plot_uncertainty_map(umap, ax=ax, title=title)
    return _save(fig, out / "uncertainty.png")


def _fig_extrinsics(run: Any, out: Path) -> str:
    import matplotlib.pyplot as plt

    from labkit.plots.calibration import plot_extrinsics

    fig = plt.figure(figsize=(6.0, 5.0))
    ax = fig.add_subplot(111, projection="3d")
    plot_extrinsics(run.result, ax=ax)
    return _save(fig, out / "extrinsics.png")


# --------------------------------------------------------------------------- page


def _table(head: list[str], rows: list[list[str]]) -> str:
    th = "".join(f"<th>{html.escape(h)}</th>" for h in head)
    body = "".join(
        "<tr>" + "".join(f"<td>{html.escape(str(c))}</td>" for c in r) + "</tr>" for r in rows
    )
    return f"<table><thead><tr>{th}</tr></thead><tbody>{body}</tbody></table>"


_CSS = """
body { font-family: system-ui, sans-serif; max-width: 1100px; margin: 2em auto; color: #222; }
h1 { font-size: 1.5em; } h2 { font-size: 1.15em; margin-top: 1.6em; }
table { border-collapse: collapse; margin: 0.5em 0; font-size: 0.9em; }
td, th { border: 1px solid #ccc; padding: 0.2em 0.6em; text-align: right; }
th { background: #f3f3f3; } td:first-child { text-align: left; }
.warn { background: #fff4e0; border-left: 4px solid #e69500; padding: 0.5em 1em; margin: 0.5em 0; }
.fix { color: #555; } .ok { background: #eaf7ea; border-left: 4px solid #3a3; padding: 0.5em 1em; }
.figs { display: flex; flex-wrap: wrap; gap: 1em; } .figs figure { margin: 0; }
figcaption { font-size: 0.85em; color: #555; max-width: 640px; } img { max-width: 100%; }
"""


def write_report(run: Any, folder: str | Path) -> Path:
    """Write the HTML report of a :class:`~labkit.calibtool.pipeline.CalibrationRun`.

    Parameters
    ----------
    run : CalibrationRun
    folder : path
        Created if needed; ``index.html`` and the PNG figures are written into it.

    Returns
    -------
    Path
        ``folder / "index.html"``.
    """
    import matplotlib

    matplotlib.use("Agg", force=False)
    from labkit import __version__

    out = Path(folder)
    out.mkdir(parents=True, exist_ok=True)
    res = run.result
    figures: list[tuple[str, str]] = []
    makers = [
        (_fig_per_view, "RMS reprojection error of each view; red bars are far above the others."),
        (
            _fig_residuals,
            "Residuals (observed - predicted), magnified; circles mark flagged corners. "
            "Arrows that agree with their neighbours are model error, random ones are noise.",
        ),
        (
            _fig_coverage,
            "Every detected corner and the capture coach's grid: empty cells are "
            "where the calibration is extrapolated.",
        ),
        (_fig_distortion, "Distortion field: where the lens moves each point of the ideal image."),
        (
            _fig_uncertainty,
            "Projection uncertainty (1 sigma, px) from the parameters' covariance; "
            "lean models report optimistic values outside the area the boards covered.",
        ),
        (_fig_extrinsics, "The boards as the camera saw them."),
    ]
    errors = []
    for make, caption in makers:
        try:
            figures.append((make(run, out), caption))
        except Exception as exc:  # a figure that cannot be drawn must not lose the report
            errors.append(f"{make.__name__[5:]}: {type(exc).__name__}: {exc}")
    rec = run.record()
    coeffs, approx = rec.opencv_coefficients()
    parts = [
        "<!doctype html><html><head><meta charset='utf-8'>",
        f"<title>labkit calibration report: {html.escape(run.model)}</title>",
        f"<style>{_CSS}</style></head><body>",
        "<h1>Calibration report</h1>",
        _table(
            ["", ""],
            [
                ["model", run.model],
                ["image size", f"{res.image_size[0]} x {res.image_size[1]}"],
                ["views", str(len(run.names))],
                ["corners", str(sum(len(q) for q in res.image_points))],
                [
                    "board",
                    f"{run.board[0]} x {run.board[1]} inner corners, square {run.square_size:g}",
                ],
                ["RMS reprojection error", f"{res.rms:.4f} px"],
                ["created", f"{rec.created} with labkit {__version__}"],
            ],
        ),
        "<h2>Warnings</h2>",
    ]
    if run.advice:
        for a in run.advice:
            parts.append(
                f"<div class='warn'>{html.escape(a.message)}<br>"
                f"<span class='fix'>Fix: {html.escape(a.fix)}</span></div>"
            )
    else:
        parts.append("<div class='ok'>No warnings.</div>")
    if run.choice is not None:
        ch = run.choice
        parts.append("<h2>Model choice (--model auto)</h2>")
        parts.append(f"<p>{html.escape(ch.reason)}</p>")
        order = np.argsort(ch.heldout_rms)
        parts.append(
            _table(
                ["model", "parameters", "RMS on its views (px)", "held-out RMS (px)"],
                [
                    [
                        ch.models[j],
                        str(ch.n_params[j]),
                        f"{ch.train_rms[j]:.4f}",
                        f"{ch.heldout_rms[j]:.4f}",
                    ]
                    for j in order
                ]
                + [[m, "", "not fitted", why] for m, why in ch.failed.items()],
            )
        )
    parts.append("<h2>Parameters (1 sigma)</h2>")
    parts.append(
        _table(
            ["parameter", "value", "1 sigma"],
            [
                [n, f"{v:.8g}", f"{res.std[n]:.3g}"]
                for n, v in zip(res.param_names, res.params, strict=True)
            ],
        )
    )
    K = np.asarray(res.camera.K)
    parts.append(
        "<p>camera_matrix = "
        + html.escape(np.array2string(K, precision=6, separator=", "))
        + "<br>distortion_coefficients (OpenCV) = "
        + html.escape(np.array2string(coeffs, precision=8, separator=", "))
        + (f" (approximation, max {approx:.3g} px)" if approx > 0 else "")
        + "</p>"
    )
    if figures:
        parts.append("<h2>Figures</h2><div class='figs'>")
        for name, caption in figures:
            parts.append(
                f"<figure><img src='{html.escape(name)}' alt='{html.escape(name)}'>"
                f"<figcaption>{html.escape(caption)}</figcaption></figure>"
            )
        parts.append("</div>")
    if errors:
        parts.append(
            "<p class='fix'>Figures that could not be drawn: "
            + html.escape("; ".join(errors))
            + "</p>"
        )
    parts.append("<h2>Views</h2>")
    parts.append(
        _table(
            ["image", "RMS (px)", "corners"],
            [
                [n, f"{e:.4f}", str(len(q))]
                for n, e, q in zip(run.names, res.per_view_rms, res.image_points, strict=True)
            ],
        )
    )
    if run.outliers:
        parts.append(f"<h2>Corners far off the model ({len(run.outliers)})</h2>")
        parts.append(
            _table(
                ["image", "corner index", "at (px)", "distance (px)", "sigmas"],
                [
                    [
                        o.image or str(o.view + 1),
                        str(o.index),
                        f"({o.pixel[0]:.1f}, {o.pixel[1]:.1f})",
                        f"{o.distance:.3f}",
                        f"{o.sigmas:.1f}",
                    ]
                    for o in run.outliers
                ],
            )
        )
        state = (
            "dropped (--drop-outliers)"
            if run.dropped
            else "kept (rerun with --drop-outliers to refit without them)"
        )
        parts.append(
            f"<p>These corners were {state}: RMS {run.refit.before.rms:.4f} px with them, "
            f"{run.refit.after.rms:.4f} px without.</p>"
        )
    if run.detections.failures:
        parts.append(f"<h2>Images without a usable board ({len(run.detections.failures)})</h2>")
        parts.append(_table(["image", "reason"], [[n, r] for n, r in run.detections.failures]))
    parts.append("</body></html>")
    page = out / "index.html"
    page.write_text("\n".join(parts), encoding="utf-8")
    return page
