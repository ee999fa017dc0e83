"""Lab 01 explorer: how pixel noise and Hartley normalisation affect the DLT.

Controls: the pixel noise level, normalisation on/off, and how far the world origin
sits from the rig. The figure shows the DLT's focal-length error against noise for both
settings (the active one bold) and the current noise level; the readout gives the
condition number and the error at that level.
"""

from __future__ import annotations

from functools import lru_cache
from typing import Any

import numpy as np

from labkit.plots.dlt import dlt_noise_study, plot_dlt_noise_study
from labkit.plots.style import WIDGET_DPI
from labkit.widgets import MAIN_WIDGET_CLASS

__all__ = ["dlt_noise_explorer", "NOISE_LEVELS"]

#: Noise levels of the curve (px).
NOISE_LEVELS = (1e-9, 1e-7, 1e-5, 1e-3, 0.03, 0.3, 1.0, 2.0)


_SUPERSCRIPT = str.maketrans("-0123456789", "⁻⁰¹²³⁴⁵⁶⁷⁸⁹")


def _power_of_ten(value: float, _pos: Any = None) -> str:
    """Tick label ``10⁻⁸`` as plain text (matplotlib's mathtext labels cost ~0.1 s a draw)."""
    if value <= 0:
        return ""
    exponent = int(np.round(np.log10(value)))
    return "10" + str(exponent).translate(_SUPERSCRIPT)


def _make_power_formatter() -> Any:
    from matplotlib.ticker import FuncFormatter

    return FuncFormatter(_power_of_ten)


@lru_cache(maxsize=16)
def _study(offset_mm: float, trials: int, camera: str) -> dict[str, Any]:
    from labkit.exercises.lab01.scene import make_scene

    X, q, x = make_scene(camera, distortion=False)
    return dlt_noise_study(
        X,
        q,
        float(x[0]),
        noise_levels=NOISE_LEVELS,
        trials=trials,
        world_offset=(offset_mm, 0.5 * offset_mm, 0.0),
        rng=7,
    )


def dlt_noise_explorer(*, camera: str = "left", trials: int = 8, offset_mm: int = 2000) -> Any:
    """Build the explorer: an ``ipywidgets.VBox`` with class ``labkit-main-widget``.

    Parameters
    ----------
    camera : {"left", "right"}
        Which camera of lab 01's virtual stereo rig (ideal lens, so only noise matters).
    trials : int
        Noisy repetitions per noise level.
    offset_mm : int
        Starting distance of the world origin from the rig (at 0 mm the two curves overlap
        down to 1e-5 px, so the start shows them apart).

    Returns
    -------
    ipywidgets.VBox
        Attributes ``noise``, ``normalize``, ``offset`` (the controls), ``output`` and
        ``readout`` for tests; ``update()`` redraws.
    """
    import io

    import ipywidgets as w
    import matplotlib.pyplot as plt

    noise = w.FloatLogSlider(
        value=0.3,
        base=10,
        min=-9,
        max=np.log10(2.0),
        step=0.25,
        description="noise (px)",
        readout_format=".2g",
        continuous_update=False,
    )
    normalize = w.Checkbox(value=True, description="Hartley normalisation")
    offset = w.IntSlider(
        value=offset_mm,
        min=0,
        max=5000,
        step=500,
        description="origin (mm)",
        continuous_update=False,
        tooltip="distance of the world origin from the rig",
    )
    readout = w.HTML()
    # The figure is an Image widget shown inside the Output once; updates replace its bytes
    # (as in zhang_views): capturing display() into the Output on every update made
    # headless nbclient runs hang now and then (see labkit/widgets/sky_chart.py, Notes).
    figure = w.Image(format="png")
    output = w.Output()
    output.append_display_data(figure)
    # one figure for the widget's lifetime, redrawn in place (closed so inline does not show it)
    fig, ax = plt.subplots(figsize=(6.4, 3.8), dpi=WIDGET_DPI)
    fig.subplots_adjust(left=0.13, right=0.97, bottom=0.14, top=0.91)
    plt.close(fig)

    reset = w.Button(description="Reset", tooltip="back to the starting values")
    hold = [False]  # one redraw, not three, while Reset moves the controls
    drawn: dict[str, Any] = {}  # the curves on the axes, kept while the origin stays

    def update(*_: Any) -> None:
        if hold[0]:
            return
        study = _study(float(offset.value), int(trials), camera)
        s = bool(normalize.value)
        err = float(
            np.interp(
                np.log10(noise.value),
                np.log10(study["noise"]),
                np.log10(np.maximum(study["error"][s], 1e-14)),
            )
        )
        cond = float(np.median(study["cond"][s]))
        readout.value = (
            f"<b>{'normalised' if s else 'raw'}</b>: condition number "
            f"{cond:.3g}; fx error about {10**err:.2g} % at {noise.value:.2g} px"
        )
        if drawn.get("study") is not study:  # a new origin: redraw the curves
            ax.clear()
            plot_dlt_noise_study(study, ax, highlight=s, noise_marker=float(noise.value))
            ax.set_title(
                f"DLT, {camera} camera, world origin {offset.value} mm from the rig", fontsize=10
            )
            for axis in (ax.xaxis, ax.yaxis):  # plain-text powers of ten: no mathtext per draw
                axis.set_major_formatter(_make_power_formatter())
            drawn.update(study=study, lines=list(ax.lines), legend=ax.get_legend())
        else:  # same curves: move the noise marker and restyle the two curves only
            curves = [ln for ln in drawn["lines"] if ln.get_label().startswith(("norm", "raw"))]
            for ln in curves:
                active = ln.get_label().startswith("norm") == s
                ln.set_linewidth(2.5 if active else 1.0)
                ln.set_alpha(1.0 if active else 0.35)
            handles = {h.get_label(): h for h in drawn["legend"].legend_handles}
            for ln in curves:  # keep the legend in step with the curves
                handle = handles.get(ln.get_label())
                if handle is not None:
                    handle.set_linewidth(ln.get_linewidth())
                    handle.set_alpha(ln.get_alpha())
            marker = drawn["lines"][-1]
            marker.set_xdata([noise.value, noise.value])
        buf = io.BytesIO()
        fig.savefig(buf, format="png", pil_kwargs={"compress_level": 1})
        figure.value = buf.getvalue()

    def on_reset(_button: Any = None) -> None:
        hold[0] = True
        try:
            noise.value, normalize.value, offset.value = 0.3, True, offset_mm
        finally:
            hold[0] = False
        update()

    reset.on_click(on_reset)
    for c in (noise, normalize, offset):
        c.observe(update, names="value")
    try_this = w.HTML(
        "<b>Try this:</b> with the origin 2000 mm away, slide the noise down to 1e-9 px and "
        "toggle the normalisation; then set the origin to 0 mm or 5000 mm and watch the raw "
        "curve's floor move."
    )
    box = w.VBox([try_this, w.HBox([noise, normalize]), w.HBox([offset, reset]), readout, output])
    box.add_class(MAIN_WIDGET_CLASS)
    box.noise, box.normalize, box.offset, box.reset = noise, normalize, offset, reset
    box.output, box.readout, box.update, box.figure = output, readout, update, figure
    update()
    return box
