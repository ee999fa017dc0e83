"""Lab 02's explorer: toggle views in and out of a Zhang calibration and recalibrate live.

One toggle button per view, a lens-model menu and a slider that adds Gaussian noise to the
corners. Every change recalibrates (tens of milliseconds) and redraws the per-view error
bars and the residual vectors, with the intrinsics and their 1 sigma in the title: drop the
tilted views and watch the uncertainty of the principal point grow; add noise and watch all
the sigmas scale with it; keep only parallel views and read the error message.
"""

from __future__ import annotations

import io
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from labkit.calib.zhang import DISTORTION_MODELS, ZhangCalibration, calibrate_zhang
from labkit.widgets import MAIN_WIDGET_CLASS

__all__ = ["zhang_views_explorer", "recalibrate", "draw_zhang_views"]


def recalibrate(
    object_points: Sequence[ArrayLike] | ArrayLike,
    image_points: Sequence[ArrayLike],
    image_size: tuple[int, int],
    *,
    use: Sequence[bool] | None = None,
    noise_px: float = 0.0,
    distortion: str = "radial2",
    seed: int = 0,
) -> ZhangCalibration:
    """Calibrate from the views flagged in ``use``, with optional extra corner noise.

    The noise is seeded (``seed``), so moving the slider back gives the same result.

    Examples
    --------
    >>> from labkit.calib.zhang import project_points
    >>> K = np.array([[800.0, 0, 320], [0, 800, 240], [0, 0, 1]])
    >>> X, Y = np.meshgrid(np.arange(7.0), np.arange(5.0))
    >>> board = np.column_stack([X.ravel(), Y.ravel(), np.zeros(35)]) * 30 - [90, 60, 0]
    >>> views = [project_points(board, K, None, r, [0, 0, 800])
    ...          for r in ([0.4, 0, 0], [0, 0.4, 0], [0.3, -0.3, 0.1], [-0.2, 0.3, 0])]
    >>> use = [True, True, False, True]
    >>> cal = recalibrate(board, views, (640, 480), use=use, distortion="none")
    >>> cal.n_views, round(float(cal.K[0, 0]), 6)
    (3, 800.0)
    """
    views = list(image_points)
    objs = (
        [object_points] * len(views)
        if isinstance(object_points, np.ndarray) and np.ndim(object_points) == 2
        else list(object_points)  # type: ignore[arg-type]
    )
    mask = [True] * len(views) if use is None else [bool(u) for u in use]
    rng = np.random.default_rng(seed)
    noise = [rng.normal(size=np.shape(v)) for v in views]  # same draw for every mask
    sel_obj = [o for o, m in zip(objs, mask, strict=False) if m]
    triples = zip(views, noise, mask, strict=False)
    sel_img = [np.asarray(v, float) + noise_px * n for v, n, m in triples if m]
    return calibrate_zhang(sel_obj, sel_img, image_size, distortion=distortion)


def draw_zhang_views(
    cal: ZhangCalibration, labels: Sequence[str] | None = None, *, fig: Any = None
) -> Any:
    """Per-view RMS bars and residual vectors of a calibration; returns a ``Figure``.

    ``fig``: a figure this function made before, redrawn in place (its axes, and their
    ticks, are kept: creating ticks is most of a fresh figure's drawing time).

    Examples
    --------
    >>> from types import SimpleNamespace
    >>> cal = SimpleNamespace(
    ...     per_view_rms=np.array([0.2, 0.3]), rms=0.25, residuals=[np.zeros((1, 2))] * 2,
    ...     image_points=[np.array([[10.0, 10]])] * 2, image_size=(64, 48),
    ...     camera=SimpleNamespace(K=np.eye(3)), param_names=("fx",), params=np.array([1.0]),
    ...     std={"fx": 0.1}, distortion="none")
    >>> len(draw_zhang_views(cal).axes)
    2
    """
    from matplotlib.figure import Figure

    from labkit.plots.calibration import plot_per_view_rms, plot_residuals
    from labkit.plots.style import WIDGET_DPI, legend_not_needed

    if fig is None:
        fig = Figure(figsize=(10, 3.9), dpi=WIDGET_DPI)
        ax1 = fig.add_subplot(1, 2, 1)
        ax2 = fig.add_subplot(1, 2, 2)
    else:
        ax1, ax2 = fig.axes
        for artist in [*ax1.patches, *ax1.lines, *ax2.collections]:
            artist.remove()
        ax1.relim()
    plot_per_view_rms(cal, ax1, labels=labels, view_colors=True)
    ax1.autoscale_view()
    plot_residuals(cal, ax2)
    legend_not_needed(ax2, "arrows coloured by view, like the bars on the left")
    std = cal.std
    K = cal.camera.K
    fig.suptitle(
        f"fx = {K[0, 0]:.2f} ± {std.get('fx', 0):.2f}   "
        f"fy = {K[1, 1]:.2f} ± {std.get('fy', 0):.2f}   "
        f"cx = {K[0, 2]:.2f} ± {std.get('cx', 0):.2f}   "
        f"cy = {K[1, 2]:.2f} ± {std.get('cy', 0):.2f}   "
        f"(1σ, px)   RMS = {cal.rms:.3f} px",
        fontsize=10,
    )
    fig.subplots_adjust(left=0.07, right=0.98, bottom=0.13, top=0.86, wspace=0.25)
    return fig


def _png(fig: Any) -> bytes:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", pil_kwargs={"compress_level": 1})  # fast: it is redrawn live
    return buf.getvalue()


def zhang_views_explorer(
    object_points: Sequence[ArrayLike] | ArrayLike,
    image_points: Sequence[ArrayLike],
    image_size: tuple[int, int],
    *,
    labels: Sequence[str] | None = None,
    distortion: str = "radial2",
) -> Any:
    """Toggle views, pick the lens model, add noise; recalibrate and redraw on every change.

    Parameters
    ----------
    object_points : sequence of (N_v, 3) array_like, or one (N, 3) array
    image_points : sequence of (N_v, 2) array_like
    image_size : (width, height)
    labels : sequence of str, optional
        Names of the views (default ``1..V``).
    distortion : str
        Initial lens model.

    Returns
    -------
    ipywidgets.VBox
        With the CSS class :data:`labkit.widgets.MAIN_WIDGET_CLASS`: a noise slider, the
        model menu, one toggle per view, a status line and an ``Output`` holding the figure
        (an ``ipywidgets.Image`` whose PNG bytes each update replaces).
    """
    import ipywidgets as widgets

    views = list(image_points)
    names = list(labels) if labels is not None else [str(i + 1) for i in range(len(views))]
    style = {"description_width": "11em"}
    noise = widgets.FloatSlider(
        value=0.0,
        min=0.0,
        max=2.0,
        step=0.1,
        description="added noise (px)",
        style=style,
        layout=widgets.Layout(width="30em"),
        continuous_update=False,
        readout_format=".1f",
    )
    model = widgets.Dropdown(
        options=list(DISTORTION_MODELS), value=distortion, description="lens model", style=style
    )
    # one shared Layout and Style for all toggles: fewer widget models to open in the browser
    toggle_layout = widgets.Layout(width="4.6em")
    toggles: list[Any] = []
    for n in names:
        shared = {"style": toggles[0].style} if toggles else {}
        toggles.append(
            widgets.ToggleButton(
                value=True,
                description=n,
                tooltip=f"view {n} is used: click to leave it out",
                button_style="info",
                icon="check",
                layout=toggle_layout,
                **shared,
            )
        )
    status = widgets.HTML()
    # The figure is an Image widget shown inside the Output once; updates replace its bytes.
    # (Re-capturing display output into the Output on every update made headless nbclient
    # runs stall now and then, waiting for a message it had missed.)
    figure = widgets.Image(format="png")
    out = widgets.Output()
    out.append_display_data(figure)

    reset = widgets.Button(description="Reset", tooltip="every view, no added noise, first model")
    hold = [False]  # one recalibration, not one per control, while Reset moves them
    view: list[Any] = [None]  # the figure, made once and redrawn in place

    def redraw(_change: Any = None) -> None:
        if hold[0]:
            return
        use = [t.value for t in toggles]
        try:
            cal = recalibrate(
                object_points,
                views,
                image_size,
                use=use,
                noise_px=noise.value,
                distortion=model.value,
            )
        except ValueError as exc:  # includes DegenerateConfigurationError
            status.value = f"<b style='color:#b00'>cannot calibrate:</b> {exc}"
            figure.layout.visibility = "hidden"
            return
        used = [n for n, u in zip(names, use, strict=False) if u]
        status.value = (
            f"{cal.n_views} views, {cal.iterations} LM iterations, "
            f"RMS {cal.rms:.4f} px, model {model.value!r}"
        )
        view[0] = draw_zhang_views(cal, labels=used, fig=view[0])
        png = _png(view[0])
        figure.value = png
        figure.layout.visibility = "visible"

    def restyle(change: Any) -> None:  # only the toggle that changed: few messages per update
        t = change["owner"]
        on = bool(change["new"])
        # on: blue with a tick; off: plain grey with a cross, so the two states differ at a glance
        t.button_style, t.icon = ("info", "check") if on else ("", "times")
        t.tooltip = f"view {t.description} is {'used' if on else 'left out'}: click to toggle"

    def on_reset(_button: Any = None) -> None:
        hold[0] = True
        try:
            noise.value, model.value = 0.0, distortion
            for t in toggles:
                t.value = True
        finally:
            hold[0] = False
        redraw()

    reset.on_click(on_reset)

    for t in toggles:
        t.observe(restyle, names="value")
    for w in [noise, model, *toggles]:
        w.observe(redraw, names="value")
    redraw()
    try_this = widgets.HTML(
        "<b>Try this:</b> leave out all but three views and watch the σ of cx and cy grow; "
        "set the lens model to <code>none</code> and see the residual arrows line up; raise "
        "the added noise and see every σ grow with it."
    )
    box = widgets.VBox(
        [
            try_this,
            widgets.HBox([noise, reset]),
            model,
            widgets.HBox(toggles, layout=widgets.Layout(flex_flow="row wrap")),
            status,
            out,
        ]
    )
    box.add_class(MAIN_WIDGET_CLASS)
    return box
