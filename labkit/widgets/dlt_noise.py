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
from labkit.widgets import MAIN_WIDGET_CLASS

__all__ = ["dlt_noise_explorer", "NOISE_LEVELS"]

#: Noise levels of the curve (px).
NOISE_LEVELS = (1e-9, 1e-7, 1e-5, 1e-3, 0.03, 0.3, 1.0, 2.0)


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


def dlt_noise_explorer(*, camera: str = "left", trials: int = 8) -> Any:
    """Build the explorer: an ``ipywidgets.VBox`` with class ``labkit-main-widget``.

    Parameters
    ----------
    camera : {"left", "right"}
        Which camera of lab 01's virtual stereo rig (ideal lens, so only noise matters).
    trials : int
        Noisy repetitions per noise level.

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
        value=0,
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
    fig, ax = plt.subplots(figsize=(6.4, 3.8), dpi=72)
    fig.subplots_adjust(left=0.13, right=0.97, bottom=0.14, top=0.91)
    plt.close(fig)

    def update(*_: Any) -> None:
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
        ax.clear()
        plot_dlt_noise_study(study, ax, highlight=s, noise_marker=float(noise.value))
        ax.set_title(
            f"DLT, {camera} camera, world origin {offset.value} mm from the rig", fontsize=9
        )
        buf = io.BytesIO()
        fig.savefig(buf, format="png")
        figure.value = buf.getvalue()

    for c in (noise, normalize, offset):
        c.observe(update, names="value")
    box = w.VBox([w.HBox([noise, normalize]), offset, readout, output])
    box.add_class(MAIN_WIDGET_CLASS)
    box.noise, box.normalize, box.offset = noise, normalize, offset
    box.output, box.readout, box.update = output, readout, update
    update()
    return box
