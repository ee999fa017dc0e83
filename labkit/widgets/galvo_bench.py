"""Lab 05's explorer: the galvo bench, recalibrated live as you change the stage and the noise.

Sliders for the galvo voltage and the stage position choose the stripe image shown (with
its extracted centres); the stage tilt (away from the target normal), the stripe-centre
noise and the scale factor used for measuring (the calibrated one or the galvo's
specification) change the calibration itself. The readouts say what they do: the fitted
scale factor against the truth, the error of the galvo origin, and the diameter error of a
25.4 mm ball measured 450 mm away. The 3-D panel shows the stripe points and the fitted
laser planes in the world frame (the target's), like the paper's Fig. 5.
"""

from __future__ import annotations

import io
from dataclasses import dataclass, replace
from functools import lru_cache
from typing import Any

import numpy as np
from numpy.typing import NDArray

from labkit.widgets import MAIN_WIDGET_CLASS

__all__ = ["GalvoBenchState", "galvo_bench_state", "draw_galvo_bench", "galvo_bench_explorer"]

TRY_THIS = (
    "Try this: tilt the stage by 5-10 degrees and watch a and the origin drift although "
    "every stripe is still sharp; then switch to the specification's a and measure the ball."
)


@dataclass(frozen=True)
class GalvoBenchState:
    """Everything one redraw of :func:`galvo_bench_explorer` shows."""

    bench: Any
    calibration: Any
    image: NDArray[np.uint8]
    centres: NDArray[np.float64]
    volts: float
    position: float
    a_used: float
    a_error_pct: float
    origin_error_mm: float
    ball_error_mm: float


@lru_cache(maxsize=8)
def _bench(case: str, tilt: float) -> Any:
    from labkit.synthetic.galvo import make_galvo_bench

    return make_galvo_bench(case, stage_tilt_deg=tilt if tilt else None)


@lru_cache(maxsize=8)
def _exact_pixels(case: str, tilt: float) -> list[NDArray[np.float64]]:
    from labkit.exercises.lab05.scene import noisy_pixels, paper_scan

    return noisy_pixels(_bench(case, tilt), *paper_scan())


@lru_cache(maxsize=16)
def _calibration(case: str, tilt: float, noise_px: float, seed: int) -> Any:
    from labkit.exercises.lab05.scene import calibrate_from_pixels, noisy_pixels, paper_scan

    bench = _bench(case, tilt)
    U, s = paper_scan()
    rng = np.random.default_rng(seed)
    exact = _exact_pixels(case, tilt)
    px = noisy_pixels(bench, U, s, noise_px=noise_px, rng=rng, exact=exact)
    return calibrate_from_pixels(bench, px, U, s)


@lru_cache(maxsize=2)
def _ball(case: str) -> tuple[Any, ...]:
    from labkit.exercises.lab05.scene import BALL_DIAMETER, ball_centres, volts_crossing
    from labkit.synthetic.galvo import Sphere, scan_objects

    bench = _bench(case, 0.0)  # the ball's stripes do not depend on the stage
    c = ball_centres(bench, [450.0])[0]
    qs, vs = [], []
    for v in volts_crossing(bench, c, BALL_DIAMETER / 2, step=0.25):
        q, _, _ = scan_objects(bench, [Sphere(c, BALL_DIAMETER / 2)], v)
        qs.append(q)
        vs.append(np.full(len(q), v))
    return np.vstack(qs), np.concatenate(vs)


def galvo_bench_state(
    *,
    volts: float = 1.0,
    position: float = 10.0,
    stage_tilt_deg: float = 0.0,
    noise_px: float = 0.1,
    use_spec_a: bool = False,
    case: str = "paper",
    seed: int = 0,
) -> GalvoBenchState:
    """Calibrate (cached) and measure for one setting of the explorer's controls.

    Examples
    --------
    >>> st = galvo_bench_state(noise_px=0.0)
    >>> abs(st.a_error_pct) < 1e-7, st.image.shape
    (True, (480, 640))
    """
    from labkit.calib.surfaces import fit_sphere
    from labkit.exercises.lab05.scene import BALL_DIAMETER
    from labkit.stripes import stripe_centres

    tilt = float(round(stage_tilt_deg, 6))
    bench = _bench(case, tilt)
    cal = _calibration(case, tilt, float(round(noise_px, 6)), seed)
    image = bench.render_stripe(float(volts), float(position))
    centres = stripe_centres(image, background=100.0, half_window=5)
    a_used = bench.ideal_volts_per_deg if use_spec_a else cal.volts_per_deg
    measuring = replace(cal, volts_per_deg=a_used) if use_spec_a else cal
    q, v = _ball(case)
    rng = np.random.default_rng(seed + 1)
    qn = q.copy()
    qn[:, 0] += rng.normal(0.0, max(noise_px, 0.0) / 2, len(q))
    X = measuring.triangulate(qn, v, frame="world")
    ball = fit_sphere(X).diameter - BALL_DIAMETER
    return GalvoBenchState(
        bench=bench,
        calibration=cal,
        image=image,
        centres=centres,
        volts=float(volts),
        position=float(position),
        a_used=float(a_used),
        a_error_pct=100.0 * (cal.volts_per_deg / bench.volts_per_deg - 1.0),
        origin_error_mm=float(np.linalg.norm(cal.origin - bench.T_world_galvo.t)),
        ball_error_mm=float(ball),
    )


def _stripe_panel(ax: Any, state: GalvoBenchState) -> None:
    ax.imshow(state.image, cmap="gray", vmin=0, vmax=255, interpolation="nearest")
    c = state.centres
    if len(c):
        ax.plot(c[::4, 0], c[::4, 1], ".", ms=3, color="tab:orange", label="barycentres")
        ax.legend(loc="lower right", fontsize=9)
    ax.set_title(f"stripe at U = {state.volts:+.1f} V, stage at {state.position:g} mm", fontsize=11)
    ax.set_xlabel("u (px)", fontsize=10)
    ax.set_ylabel("v (px)", fontsize=10)
    ax.tick_params(labelsize=9)


def _planes_panel(ax3: Any, cal: Any) -> None:
    colours = [f"C{k}" for k in range(10)]
    n_all, d_all = cal.plane_world(cal.plane_volts)
    for j, u in enumerate(cal.plane_volts):
        pts = np.vstack(
            [p for p, uu in zip(cal.stripe_points, _volts_of(cal), strict=True) if uu == u]
        )
        col = colours[j % 10]
        ax3.plot(pts[::60, 0], pts[::60, 1], pts[::60, 2], ".", ms=2, color=col)
        # outline of the fitted plane over the stripe points' extent
        y = [pts[:, 1].min(), pts[:, 1].max()]
        z = [pts[:, 2].min(), pts[:, 2].max()]
        Y = np.array([y[0], y[1], y[1], y[0], y[0]])
        Z = np.array([z[0], z[0], z[1], z[1], z[0]])
        n, d = n_all[j], d_all[j]
        X = (d - n[1] * Y - n[2] * Z) / n[0]
        ax3.plot(X, Y, Z, "-", lw=1, color=col, label=f"{u:+.0f} V")
    ax3.set_xlabel("X_W (mm)", fontsize=10)
    ax3.set_ylabel("Y_W (mm)", fontsize=10)
    ax3.set_zlabel("Z_W (mm)", fontsize=10)
    ax3.tick_params(labelsize=9)
    ax3.set_title("stripe points and fitted laser planes", fontsize=11)
    ax3.figure.legend(
        *ax3.get_legend_handles_labels(), fontsize=10, loc="center right", title="voltage"
    )
    ax3.view_init(elev=18, azim=-60)


def draw_galvo_bench(state: GalvoBenchState, *, part: str = "both") -> Any:
    """Draw the stripe image with its centres and/or the 3-D stripes and planes (a ``Figure``).

    ``part`` is ``"both"`` (side by side), ``"image"`` or ``"planes"`` (the explorer redraws
    them separately: the planes change only when the calibration does).

    Examples
    --------
    >>> st = galvo_bench_state(noise_px=0.0)
    >>> len(draw_galvo_bench(st).axes), len(draw_galvo_bench(st, part="planes").axes)
    (2, 1)
    """
    from matplotlib.figure import Figure

    if part not in ("both", "image", "planes"):
        raise ValueError(f"expected part='both', 'image' or 'planes', got {part!r}")
    from labkit.plots.style import WIDGET_DPI

    width = 12.0 if part == "both" else 6.4
    fig = Figure(figsize=(width, 4.2), dpi=WIDGET_DPI)
    if part in ("both", "image"):
        _stripe_panel(fig.add_subplot(1, 2 if part == "both" else 1, 1), state)
    if part in ("both", "planes"):
        ax3 = fig.add_subplot(
            1, 2 if part == "both" else 1, 2 if part == "both" else 1, projection="3d"
        )
        _planes_panel(ax3, state.calibration)
    fig.subplots_adjust(left=0.06, right=0.8, bottom=0.12, top=0.9, wspace=0.15)
    return fig


def _volts_of(cal: Any) -> list[float]:
    """Return the plane voltage of each stripe of a calibration (the plane its points lie on)."""
    n, d = cal.plane_world(cal.plane_volts)
    firsts = np.array([p[0] for p in cal.stripe_points])
    k = np.argmin(np.abs(firsts @ n.T - d), axis=1)
    return [float(cal.plane_volts[i]) for i in k]


def stripe_png(state: GalvoBenchState, *, scale: float = 0.75) -> bytes:
    r"""Return the stripe image with its barycentres as orange dots, as PNG (fast: no matplotlib).

    Examples
    --------
    >>> stripe_png(galvo_bench_state(noise_px=0.0))[:4]
    b'\x89PNG'
    """
    import cv2

    bgr = cv2.cvtColor(state.image, cv2.COLOR_GRAY2BGR)
    for u, v in state.centres[::3]:
        cv2.circle(bgr, (int(round(u)), int(round(v))), 1, (14, 127, 255), -1)
    if scale != 1.0:
        bgr = cv2.resize(bgr, None, fx=scale, fy=scale, interpolation=cv2.INTER_AREA)
    ok, buf = cv2.imencode(".png", bgr, [cv2.IMWRITE_PNG_COMPRESSION, 1])
    return buf.tobytes()


def _png(fig: Any) -> bytes:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", pil_kwargs={"compress_level": 1})
    return buf.getvalue()


def _readout(st: GalvoBenchState) -> str:
    cal = st.calibration
    sa = cal.std.get("a", float("nan"))
    return (
        f"<b>a&#770;</b> = {cal.volts_per_deg:.5f} &plusmn; {sa:.5f} V/&deg; "
        f"(truth {st.bench.volts_per_deg:.5f}, error {st.a_error_pct:+.3f} %) &nbsp; "
        f"<b>origin error</b> {st.origin_error_mm:.3f} mm &nbsp; "
        f"<b>ball</b> (25.4 mm at 450 mm, measured with a = {st.a_used:.3f}): diameter error "
        f"{st.ball_error_mm:+.3f} mm"
    )


def galvo_bench_explorer(*, case: str = "paper", seed: int = 0) -> Any:
    """Build the explorer: sliders, a reset button, live readouts and the redrawn figure.

    Returns
    -------
    ipywidgets.VBox
        With the CSS class :data:`labkit.widgets.MAIN_WIDGET_CLASS`.
    """
    import ipywidgets as widgets

    style = {"description_width": "12em"}
    lay = widgets.Layout(width="34em")
    defaults = {"volts": 1.0, "position": 10.0, "tilt": 0.0, "noise": 0.1, "spec": False}
    volts = widgets.FloatSlider(
        value=defaults["volts"],
        min=-5.0,
        max=5.0,
        step=0.5,
        description="galvo voltage U (V)",
        style=style,
        layout=lay,
        continuous_update=False,
        readout_format=".1f",
    )
    position = widgets.FloatSlider(
        value=defaults["position"],
        min=0.0,
        max=25.0,
        step=5.0,
        description="stage position (mm)",
        style=style,
        layout=lay,
        continuous_update=False,
        readout_format=".0f",
    )
    tilt = widgets.FloatSlider(
        value=defaults["tilt"],
        min=0.0,
        max=15.0,
        step=1.0,
        description="stage tilt (deg)",
        style=style,
        layout=lay,
        continuous_update=False,
        readout_format=".0f",
    )
    noise = widgets.FloatSlider(
        value=defaults["noise"],
        min=0.0,
        max=0.5,
        step=0.05,
        description="stripe noise (px)",
        style=style,
        layout=lay,
        continuous_update=False,
        readout_format=".2f",
    )
    spec = widgets.ToggleButtons(
        options=[("calibrated a", False), ("spec: 1 V/deg", True)],
        value=defaults["spec"],
        description="measure with",
        style=style,
    )
    reset = widgets.Button(description="reset", tooltip="back to the starting values")
    hint = widgets.HTML(f"<i>{TRY_THIS}</i>")
    readout = widgets.HTML()
    image_fig = widgets.Image(format="png")
    caption = widgets.HTML()
    planes_fig = widgets.Image(format="png")
    out = widgets.Output()
    out.append_display_data(widgets.HBox([widgets.VBox([caption, image_fig]), planes_fig]))
    shown: dict[str, Any] = {"cal": None}

    def redraw(_change: Any = None) -> None:
        st = galvo_bench_state(
            volts=volts.value,
            position=position.value,
            stage_tilt_deg=tilt.value,
            noise_px=noise.value,
            use_spec_a=bool(spec.value),
            case=case,
            seed=seed,
        )
        readout.value = _readout(st)
        caption.value = (
            f"<b>stripe image at U = {st.volts:+.1f} V, stage at {st.position:g} mm</b> "
            "(orange: the grey-level barycentres of the rows)"
        )
        image_fig.value = stripe_png(st)
        if shown["cal"] is not st.calibration:  # the planes change with the calibration only
            planes_fig.value = _png(draw_galvo_bench(st, part="planes"))
            shown["cal"] = st.calibration

    def on_reset(_button: Any) -> None:
        for w, key in (
            (volts, "volts"),
            (position, "position"),
            (tilt, "tilt"),
            (noise, "noise"),
            (spec, "spec"),
        ):
            w.unobserve(redraw, names="value")
            w.value = defaults[key]
            w.observe(redraw, names="value")
        redraw()

    for w in (volts, position, tilt, noise, spec):
        w.observe(redraw, names="value")
    reset.on_click(on_reset)
    redraw()
    box = widgets.VBox([hint, volts, position, tilt, noise, spec, reset, readout, out])
    box.add_class(MAIN_WIDGET_CLASS)
    return box
