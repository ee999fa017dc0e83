"""Lab 06's explorer: one linear sensor's section, the ray and the reading; the noise study.

Sliders for the six intrinsics of one sensor and the beacon's position (camera frame) draw
the sensor's section - the plane of the sensor axis and the optical axis - with the slit,
the (tilted) sensor, the ray from the beacon through the slit and the reading it gives. A
noise slider re-runs the talk's 5-trial study (calibrate the camera from noisy readings of
the eight beacons, five times) and shows the mean and maximum percent errors beside the
talk's own numbers (slide 11). A reset button restores the start.
"""

from __future__ import annotations

import io
from collections.abc import Mapping
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from labkit.calib.linear_sensor import simulation_study
from labkit.models.linear_sensor import SENSOR_PARAM_NAMES, LinearSensor, LinearSensorCamera
from labkit.widgets import MAIN_WIDGET_CLASS

__all__ = [
    "draw_sensor_section",
    "draw_noise_study",
    "draw_section_figure",
    "draw_study_figure",
    "linear_sensor_explorer",
]

_LABELS = {
    "alpha": "α",
    "beta": "β",
    "s_x": "sₓ′",
    "s_z": "s_z",
    "p_x": "pₓ′",
    "p_z": "p_z",
}


def draw_sensor_section(
    sensor: LinearSensor,
    beacon_cam: ArrayLike,
    axes: tuple[Any, Any],
    *,
    half_length: float = 0.7,
) -> float:
    """Draw the section of ``sensor`` with the ray from ``beacon_cam``; return the reading.

    ``axes[0]`` shows the whole ray (beacon and camera to scale), ``axes[1]`` the inside of
    the camera: slit, sensor (``2 half_length`` long, tilted by beta), ray and reading.
    Returns NaN (and draws no ray) for a beacon the sensor cannot see.
    """
    b = np.asarray(beacon_cam, dtype=float).reshape(1, 3)
    bx, bz = sensor.section(b)[0]
    P = np.array([sensor.p_x, sensor.p_z])
    S = np.array([sensor.s_x, sensor.s_z])
    d = np.array([np.cos(np.radians(sensor.beta)), np.sin(np.radians(sensor.beta))])
    xi = float(sensor.measure(b, invalid="nan")[0])
    ax0, ax1 = axes
    # -- whole ray
    ax0.plot([bx], [bz], "o", color="tab:red", ms=7, label="beacon")
    ax0.plot([P[0]], [P[1]], "s", color="k", ms=5, label="camera")
    if np.isfinite(xi):
        ax0.plot([bx, P[0]], [bz, P[1]], "-", color="tab:orange", lw=1.2, label="ray")
    ax0.set_xlim(-40.0, 40.0)
    ax0.set_ylim(-5.0, 125.0)
    ax0.set_xlabel("x′ along the sensor axis (in)")
    ax0.set_ylabel("z along the optical axis (in)")
    ax0.set_title("the section, to scale", fontsize=10)
    ax0.legend(fontsize=9, loc="upper left")
    ax0.grid(alpha=0.3)
    # -- inside the camera
    ends = np.array([S - half_length * d, S + half_length * d])
    lo, hi = S[0] - 1.0, S[0] + 1.0
    gap = 0.04
    ax1.plot([lo, P[0] - gap], [P[1], P[1]], "-", color="0.3", lw=3)  # the front plate ...
    ax1.plot([P[0] + gap, hi], [P[1], P[1]], "-", color="0.3", lw=3, label="front plate, slit")
    ax1.plot(ends[:, 0], ends[:, 1], "-", color="tab:blue", lw=4, label="sensor")
    ax1.plot([S[0]], [S[1]], "|", color="k", ms=14, mew=1.5, label="sensor centre (ξ = 0)")
    if np.isfinite(xi):
        hit = S + xi * d
        top = P + (P - hit) / max(P[1] - hit[1], 1e-9) * 0.5  # on towards the beacon
        ax1.plot([top[0], hit[0]], [top[1], hit[1]], "-", color="tab:orange", lw=1.5, label="ray")
        where = "" if abs(xi) <= half_length else " (off the sensor)"
        ax1.plot([hit[0]], [hit[1]], "o", color="tab:red", ms=6, label=f"ξ = {xi:+.4f} in{where}")
        ax1.annotate(
            "",
            xy=(hit[0], hit[1] - 0.12),
            xytext=(S[0], S[1] - 0.12),
            arrowprops={"arrowstyle": "<->", "color": "tab:red", "lw": 1.2},
        )
    on = np.isfinite(xi) and abs(xi) <= half_length
    ax1.set_xlim(lo, hi)
    ax1.set_ylim(S[1] - 0.4, P[1] + 0.6)
    ax1.set_xlabel("x′ along the sensor axis (in)")
    ax1.set_ylabel("z (in)")
    state = (
        "the ray hits the sensor"
        if on
        else ("the ray misses the sensor" if np.isfinite(xi) else "the beacon is not visible")
    )
    ax1.set_title(
        f"inside: f = {sensor.f:.3f} in, δ = {sensor.delta:+.3f} in; {state}", fontsize=10
    )
    ax1.legend(fontsize=9, loc="center left", bbox_to_anchor=(1.02, 0.5))
    ax1.grid(alpha=0.3)
    return xi


def draw_noise_study(
    errors: NDArray[np.float64], talk: Mapping[str, tuple[str, str]], ax: Any, *, sigma_um: float
) -> None:
    """Bars: mean and max % error per parameter over trials and sensors; the talk's markers.

    ``errors`` is :func:`~labkit.calib.linear_sensor.simulation_study`'s ``(T, S, 6)``;
    ``talk`` maps each parameter to its printed ``(average, max)``.
    """
    x = np.arange(len(SENSOR_PARAM_NAMES))
    mean = errors.mean(axis=(0, 1))
    mx = errors.max(axis=(0, 1))
    ax.bar(x - 0.2, mean, width=0.4, color="tab:blue", label="this study: average")
    ax.bar(x + 0.2, mx, width=0.4, color="tab:cyan", label="this study: max")
    ta = [float(talk[n][0]) for n in SENSOR_PARAM_NAMES]
    tm = [float(talk[n][1]) for n in SENSOR_PARAM_NAMES]
    ax.plot(x - 0.2, ta, "D", color="tab:red", ms=7, label="talk (slide 11): average")
    ax.plot(x + 0.2, tm, "^", color="darkred", ms=7, label="talk: max")
    from matplotlib.ticker import FixedLocator, NullLocator

    ax.set_yscale("log")
    ax.set_ylim(1e-4, 1e2)
    decades = [1e-4, 1e-3, 1e-2, 1e-1, 1.0, 10.0, 100.0]
    ax.yaxis.set_major_locator(FixedLocator(decades))
    ax.yaxis.set_minor_locator(NullLocator())
    ax.set_yticklabels(["0.0001", "0.001", "0.01", "0.1", "1", "10", "100"])  # no mathtext
    ax.set_xticks(x, [_LABELS[n] for n in SENSOR_PARAM_NAMES])
    ax.set_xlabel("parameter (both sensors)")
    ax.set_ylabel("error against the true camera (%)")
    ax.set_title(f"{errors.shape[0]} calibrations, noise σ = {sigma_um:.2f} µm", fontsize=10)
    ax.legend(fontsize=9, loc="upper left", ncol=2)
    ax.grid(alpha=0.3, axis="y")


def draw_section_figure(
    sensor: LinearSensor, beacon_cam: ArrayLike, *, half_length: float = 0.7
) -> tuple[Any, float]:
    """Draw the explorer's left figure (the section, twice); return ``(Figure, reading)``.

    Examples
    --------
    >>> s = LinearSensor(45.0, 1.5, 1.74, 0.095, 1.80, 1.84)
    >>> fig, xi = draw_section_figure(s, [5.0, 5.0, 60.0])
    >>> len(fig.axes), round(xi, 4)
    (2, -0.0984)
    """
    from matplotlib.figure import Figure

    from labkit.plots.style import WIDGET_DPI

    fig = Figure(figsize=(9.6, 4.0), dpi=WIDGET_DPI)
    a0 = fig.add_subplot(1, 2, 1)
    a1 = fig.add_subplot(1, 2, 2)
    xi = draw_sensor_section(sensor, beacon_cam, (a0, a1), half_length=half_length)
    fig.subplots_adjust(left=0.08, right=0.74, bottom=0.13, top=0.91, wspace=0.3)
    return fig, xi


def draw_study_figure(
    errors: NDArray[np.float64], talk: Mapping[str, tuple[str, str]], *, sigma_um: float
) -> Any:
    """Draw the explorer's right figure (the noise study against the talk's numbers).

    Examples
    --------
    >>> talk = {n: ("0.1", "0.2") for n in SENSOR_PARAM_NAMES}
    >>> len(draw_study_figure(np.full((5, 2, 6), 0.01), talk, sigma_um=0.6).axes)
    1
    """
    from matplotlib.figure import Figure

    from labkit.plots.style import WIDGET_DPI

    fig = Figure(figsize=(5.6, 4.0), dpi=WIDGET_DPI)
    ax = fig.add_subplot(1, 1, 1)
    draw_noise_study(errors, talk, ax, sigma_um=sigma_um)
    fig.subplots_adjust(left=0.15, right=0.98, bottom=0.14, top=0.91)
    return fig


def _png(fig: Any) -> bytes:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", pil_kwargs={"compress_level": 1})
    return buf.getvalue()


def linear_sensor_explorer(
    *,
    true: LinearSensorCamera | None = None,
    start: LinearSensorCamera | None = None,
    beacons_world: ArrayLike | None = None,
    talk: Mapping[str, tuple[str, str]] | None = None,
    sensor: int = 0,
    beacon_cam: ArrayLike = (6.0, -4.0, 60.0),
    sigma: float | None = None,
    trials: int = 5,
) -> Any:
    """Sliders for one sensor and a beacon; a noise slider re-running the 5-trial study.

    Parameters
    ----------
    true, start : LinearSensorCamera, optional
        The true camera (whose sensor ``sensor`` the sliders start at, and which the study
        measures) and the start of the study's calibrations. Default: lab 06's scene.
    beacons_world : (N, 3) array_like, optional
        The study's beacons (default: the scene's eight).
    talk : mapping, optional
        The printed (average, max) % per parameter (default: slide 11).
    beacon_cam : (3,) array_like
        The beacon's start position in the camera frame (in).
    sigma : float, optional
        The study's start noise in inches (default: the scene's 0.6 um).

    Returns
    -------
    ipywidgets.VBox
        With the CSS class :data:`labkit.widgets.MAIN_WIDGET_CLASS`: a "try this" line,
        the sliders and a reset button, a status line and an ``Output`` holding the two
        figures (``ipywidgets.Image`` objects, also in ``box.images``: the section, then
        the study), whose PNG bytes each update replaces.
    """
    import ipywidgets as widgets

    from labkit.exercises.lab06 import scene

    true_cam = scene.TRUE if true is None else true
    start_cam = scene.IDEAL if start is None else start
    U = scene.BEACONS_WORLD if beacons_world is None else np.asarray(beacons_world, float)
    table = scene.SLIDE11_PERCENT if talk is None else talk
    sigma0 = scene.NOISE_SIGMA if sigma is None else float(sigma)
    s0 = true_cam.sensors[sensor]
    b0 = np.asarray(beacon_cam, dtype=float)
    style = {"description_width": "10em"}
    lay = widgets.Layout(width="26em")

    def slider(desc: str, value: float, lo: float, hi: float, step: float, fmt: str) -> Any:
        return widgets.FloatSlider(
            value=value,
            min=lo,
            max=hi,
            step=step,
            description=desc,
            style=style,
            layout=lay,
            continuous_update=False,
            readout_format=fmt,
        )

    beacon = [
        slider("beacon x (in)", float(b0[0]), -25.0, 25.0, 0.5, ".1f"),
        slider("beacon y (in)", float(b0[1]), -25.0, 25.0, 0.5, ".1f"),
        slider("beacon z (in)", float(b0[2]), 5.0, 120.0, 1.0, ".0f"),
    ]
    intr = {
        "alpha": slider("α (deg)", s0.alpha, s0.alpha - 30, s0.alpha + 30, 0.5, ".1f"),
        "beta": slider("β (deg)", s0.beta, -15.0, 15.0, 0.25, ".2f"),
        "s_x": slider("sₓ′ (in)", s0.s_x, s0.s_x - 0.5, s0.s_x + 0.5, 0.005, ".3f"),
        "s_z": slider("s_z (in)", s0.s_z, s0.s_z - 0.3, s0.s_z + 0.3, 0.005, ".3f"),
        "p_x": slider("pₓ′ (in)", s0.p_x, s0.p_x - 0.5, s0.p_x + 0.5, 0.005, ".3f"),
        "p_z": slider("p_z (in)", s0.p_z, s0.p_z - 0.5, s0.p_z + 0.5, 0.005, ".3f"),
    }
    noise = slider("noise σ (µm)", sigma0 * 25400.0, 0.0, 5.0, 0.1, ".1f")
    reset = widgets.Button(description="reset", tooltip="back to the true sensor and the start")
    tip = widgets.HTML(
        "<b>Try this:</b> tilt β and watch the reading move although the beacon did not; "
        "then raise the noise: every error grows with it, and s_z's stays ~18 times p_z's."
    )
    status = widgets.HTML()
    # Two images, shown in the Output once; updates replace their bytes. The section (first)
    # follows the beacon and the intrinsics, the study (second) the noise.
    section_img = widgets.Image(format="png")
    study_img = widgets.Image(format="png")
    out = widgets.Output()
    out.append_display_data(widgets.VBox([section_img, study_img]))  # too wide side by side
    cache: dict[float, NDArray[np.float64]] = {}

    def study(sig_um: float) -> NDArray[np.float64]:
        key = round(sig_um, 6)
        if key not in cache:
            cache[key] = simulation_study(
                true_cam, start_cam, U, sigma=sig_um / 25400.0, trials=trials, rng=2009
            )
        return cache[key]

    shown: dict[str, Any] = {"noise": None, "line": ""}

    def redraw(_change: Any = None) -> None:
        try:
            s = LinearSensor(**{n: w.value for n, w in intr.items()})
        except ValueError as exc:
            status.value = f"<b style='color:#b00'>not a sensor:</b> {exc}"
            return
        b = np.array([w.value for w in beacon])
        fig, xi = draw_section_figure(s, b)
        section_img.value = _png(fig)
        if shown["noise"] != noise.value:
            errs = study(noise.value)
            study_img.value = _png(draw_study_figure(errs, table, sigma_um=noise.value))
            shown["noise"] = noise.value
            shown["line"] = (
                f"study: mean error of s_z {errs[..., 3].mean():.3g} %, of p_z "
                f"{errs[..., 5].mean():.3g} % (the talk: 2.896 % and 0.160 %)"
            )
        if not np.isfinite(xi):
            read = "the beacon is not visible (it is not beyond the slit)"
        elif abs(xi) > scene.SENSOR_HALF_LENGTH:
            read = (
                f"the ray misses the sensor: ξ = {xi:+.5f} in is off its ends "
                f"(±{scene.SENSOR_HALF_LENGTH:g} in), so the sensor reads nothing"
            )
        else:
            read = f"reading ξ = {xi:+.5f} in"
        status.value = f"{read}; {shown['line']}"

    def do_reset(_button: Any = None) -> None:
        everything = [*beacon, *intr.values(), noise]
        for w in everything:  # one redraw, not one per slider
            w.unobserve(redraw, names="value")
        for w, v in zip(beacon, b0, strict=True):
            w.value = float(v)
        for n, w in intr.items():
            w.value = getattr(s0, n)
        noise.value = sigma0 * 25400.0
        for w in everything:
            w.observe(redraw, names="value")
        redraw()

    for w in [*beacon, *intr.values(), noise]:
        w.observe(redraw, names="value")
    reset.on_click(do_reset)
    redraw()
    controls = widgets.HBox(
        [
            widgets.VBox(beacon + [noise, reset]),
            widgets.VBox(list(intr.values())),
        ]
    )
    box = widgets.VBox([tip, controls, status, out])
    box.add_class(MAIN_WIDGET_CLASS)
    box.images = (section_img, study_img)  # for tests and benchmarks
    return box
