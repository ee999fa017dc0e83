"""Lab 07's explorer: a virtual camera ring stitched live into a strip and a circular view.

Sliders set the lenses' field of view, the number of cameras, the ring's radius, the
distance of the calibration boards (where the registration is exact) and of the walls
(what you look at), a pitch error of the levelling and a gain mismatch between cameras;
check boxes switch feathering and the global (ring) adjustment. Every change re-renders the
cameras, re-registers the overlaps on the boards, rebuilds the lookup tables and redraws the
strip and the circular view, with the overlap, the seam errors on the walls and the chained drift
(:func:`simulate_surround` does the work, the widget draws it).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from labkit.calib.affine import fit_affine
from labkit.calib.ring import align_ring, chain_affines, ring_drift
from labkit.imaging.cylinder import cylinder_from_pixels
from labkit.imaging.lut import remap
from labkit.imaging.polar import polar_map
from labkit.imaging.surround import (
    build_strip_view,
    overlap_at_distance,
    overlap_deg,
    strip_from_pixels,
    strip_geometry,
)
from labkit.synthetic.surround import (
    board_corners,
    make_ring_rig,
    make_surround_scene,
    overlap_matches,
    render_surround,
)
from labkit.widgets import MAIN_WIDGET_CLASS

__all__ = [
    "SeamErrors",
    "seam_errors",
    "SurroundSimulation",
    "simulate_surround",
    "draw_surround",
    "figure_png",
    "update_surround",
    "surround_view_explorer",
]

#: The explorer's starting point (also what its reset button restores).
DEFAULTS: dict[str, Any] = {
    "fov_deg": 190.0,
    "n_cameras": 4,
    "radius": 0.4,
    "board_distance": 3.0,
    "wall_distance": 6.0,
    "pitch_error_deg": 0.0,
    "gain_mismatch": 0.0,
    "feather": True,
    "global_adjustment": True,
}


@dataclass(frozen=True, eq=False)
class SurroundSimulation:
    """What one setting of the explorer gives.

    Attributes
    ----------
    strip, circular : ndarray of uint8
        The 360 degree strip and the circular view (RGB).
    overlap_far_deg : float
        Overlap of neighbours for distant objects, ``fov - 360 / n``.
    overlap_walls_deg : float
        Overlap (azimuth seen from the centre) at the walls' distance; negative numbers are
        not possible here, a blind wedge shows in ``blind_walls_deg``.
    blind_walls_deg : float
        Azimuth no camera sees at the walls' distance.
    seam_boards_px, seam_walls_px : float
        RMS distance (strip pixels) between where neighbouring cameras put the same board
        corner / wall point: the geometric seam error at the calibration plane and at the
        walls.
    seam_photometric : float
        Mean absolute grey-level difference of neighbours' images in their overlaps.
    drift_px : float
        Vertical drift of the chained pairwise maps after a full turn (what the global
        adjustment removes).
    registered : bool
        False when some overlap holds no board seen by both cameras (the ring is then
        placed by the nominal yaws).
    """

    strip: NDArray[np.uint8]
    circular: NDArray[np.uint8]
    overlap_far_deg: float
    overlap_walls_deg: float
    blind_walls_deg: float
    seam_boards_px: float
    seam_walls_px: float
    seam_photometric: float
    drift_px: float
    registered: bool
    settings: dict[str, Any]


def _wall_points(scene: Any, n: int) -> list[NDArray[np.float64]]:
    """Points on the walls in the middle of each overlap, at several heights."""
    out = []
    for az in scene.board_azimuths_deg:
        a = np.radians(az + np.linspace(-6.0, 6.0, 7))
        hts = np.linspace(-0.6, 0.9, 6)  # y: up is negative
        aa, yy = np.meshgrid(a, hts)
        D = scene.wall_distance
        out.append(np.column_stack([D * np.sin(aa.ravel()), yy.ravel(), D * np.cos(aa.ravel())]))
    del n
    return out


def _seam_rms(
    rig: Any,
    points: list[NDArray[np.float64]],
    R: list[NDArray[np.float64]],
    affines: list[NDArray[np.float64]],
    period: float,
    f: float,
) -> float:
    """RMS strip distance between neighbours' positions of the same rig points."""
    d2 = []
    n = rig.n
    for k, (qa, qb) in enumerate(overlap_matches(rig, points)):
        if len(qa) == 0:
            continue
        nxt = (k + 1) % n
        Ab = affines[nxt] if nxt else np.array([[1.0, 0.0, period], [0.0, 1.0, 0.0]])
        pa = strip_from_pixels(rig.cameras[k], qa, R[k], affines[k], f=f)
        pb = strip_from_pixels(rig.cameras[nxt], qb, R[nxt], Ab, f=f)
        d2.append(((pa - pb) ** 2).sum(axis=1))
    return float(np.sqrt(np.concatenate(d2).mean())) if d2 else float("nan")


@dataclass(frozen=True)
class SeamErrors:
    """Geometric seam errors of one registration of the virtual ring (no rendering).

    Attributes
    ----------
    boards_px, walls_px : float
        RMS strip distance between neighbours' positions of the same board corner (the
        calibration plane) and of the same wall point (the object distance).
    drift_px : float
        Vertical drift of the chained pairwise maps after a full turn (NaN if unregistered).
    registered : bool
        Every overlap holds at least 3 board corners seen by both cameras.
    affines : list of (2, 3) ndarray
        The cameras' cylinder -> strip maps used (ring-adjusted or chained).
    period : float
        One turn in strip pixels.
    R_cam_level : list of (3, 3) ndarray
        The levelling used (with the pitch error).
    rig, scene
        The virtual rig and scene.
    """

    boards_px: float
    walls_px: float
    drift_px: float
    registered: bool
    affines: list[NDArray[np.float64]]
    period: float
    R_cam_level: list[NDArray[np.float64]]
    rig: Any
    scene: Any


def seam_errors(
    *,
    fov_deg: float = 190.0,
    n_cameras: int = 4,
    radius: float = 0.4,
    board_distance: float = 3.0,
    wall_distance: float = 6.0,
    pitch_error_deg: float = 0.0,
    global_adjustment: bool = True,
    image_size: tuple[int, int] = (240, 160),
    f_strip: float = 48.0,
    noise_px: float = 0.1,
    rng: int = 0,
) -> SeamErrors:
    """Register the virtual ring on its boards and measure the seams, without rendering.

    Keywords as for :func:`simulate_surround`.

    Examples
    --------
    >>> e = seam_errors(radius=0.0, wall_distance=12.0, noise_px=0.0)
    >>> e.registered, e.walls_px < 1e-6, abs(e.drift_px) < 1e-6
    (True, True, True)
    """
    n = int(n_cameras)
    rig = make_ring_rig(n, fov_deg=fov_deg, image_size=image_size, radius=radius)
    scene = make_surround_scene(
        rig, board_distance=board_distance, wall_distance=max(wall_distance, radius + 0.5)
    )
    f = float(f_strip)
    R = rig.level_rotations(pitch_error_deg=pitch_error_deg)
    px = overlap_matches(
        rig, board_corners(scene), noise_px=noise_px, rng=np.random.default_rng(rng)
    )
    cyl = []
    for k, (p, q) in enumerate(px):
        nxt = (k + 1) % n
        cyl.append(
            (
                cylinder_from_pixels(rig.cameras[k], p, f, R_cam_level=R[k]),
                cylinder_from_pixels(rig.cameras[nxt], q, f, R_cam_level=R[nxt]),
            )
        )
    registered = all(len(p) >= 3 for p, _ in cyl)
    step = 2 * np.pi * f / n
    if registered:
        G = [fit_affine(q, p).A for p, q in cyl]
        A_chain, closing = chain_affines(G)
        W_chain, drift = ring_drift(closing, at=cyl[-1][1].mean(axis=0))
        if global_adjustment:
            ring = align_ring(cyl)
            affines, period = list(ring.affines), ring.period
        else:
            affines, period = A_chain, W_chain
    else:
        affines = [np.array([[1.0, 0.0, k * step], [0.0, 1.0, 0.0]]) for k in range(n)]
        period, drift = 2 * np.pi * f, float("nan")
    return SeamErrors(
        boards_px=_seam_rms(rig, board_corners(scene), R, affines, period, f),
        walls_px=_seam_rms(rig, _wall_points(scene, n), R, affines, period, f),
        drift_px=float(drift),
        registered=registered,
        affines=affines,
        period=float(period),
        R_cam_level=R,
        rig=rig,
        scene=scene,
    )


def simulate_surround(
    *,
    fov_deg: float = 190.0,
    n_cameras: int = 4,
    radius: float = 0.4,
    board_distance: float = 3.0,
    wall_distance: float = 6.0,
    pitch_error_deg: float = 0.0,
    gain_mismatch: float = 0.0,
    feather: bool = True,
    global_adjustment: bool = True,
    image_size: tuple[int, int] = (240, 160),
    f_strip: float = 48.0,
    circular_size: int = 300,
    noise_px: float = 0.1,
    rng: int = 0,
) -> SurroundSimulation:
    """Render, register, stitch and measure one setting of the virtual ring.

    Parameters
    ----------
    fov_deg : float, keyword-only
        Field of view of every (equidistant) lens.
    n_cameras : int, keyword-only
    radius : float, keyword-only
        Distance of the cameras from the rig's centre (metres): the source of parallax.
    board_distance, wall_distance : float, keyword-only
        The calibration plane (boards used for the registration) and the walls (metres).
    pitch_error_deg : float, keyword-only
        Every camera's levelling believed off by this angle.
    gain_mismatch : float, keyword-only
        Relative exposure difference: cameras alternate between gains ``1 +- g / 2``.
    feather, global_adjustment : bool, keyword-only
        Feathering (else hard seams); ring alignment with zero drift (else chained pairwise
        maps).
    image_size : (width, height), keyword-only
        Of every camera (small: the explorer redraws live).
    f_strip : float, keyword-only
        Cylinder radius of the strip (pixels per radian).
    circular_size : int, keyword-only
    noise_px : float, keyword-only
        Noise of the board corners' pixels.
    rng : int, keyword-only
        Seed of the noise's random generator (the same number gives the same noise).

    Returns
    -------
    SurroundSimulation

    Examples
    --------
    >>> sim = simulate_surround(image_size=(96, 64), f_strip=20.0, circular_size=80)
    >>> sim.strip.shape[1], round(sim.overlap_far_deg, 1), sim.registered
    (142, 100.0, True)
    """
    settings = {
        "fov_deg": float(fov_deg),
        "n_cameras": int(n_cameras),
        "radius": float(radius),
        "board_distance": float(board_distance),
        "wall_distance": float(wall_distance),
        "pitch_error_deg": float(pitch_error_deg),
        "gain_mismatch": float(gain_mismatch),
        "feather": bool(feather),
        "global_adjustment": bool(global_adjustment),
    }
    n = int(n_cameras)
    seams = seam_errors(
        fov_deg=fov_deg,
        n_cameras=n,
        radius=radius,
        board_distance=board_distance,
        wall_distance=wall_distance,
        pitch_error_deg=pitch_error_deg,
        global_adjustment=global_adjustment,
        image_size=image_size,
        f_strip=f_strip,
        noise_px=noise_px,
        rng=rng,
    )
    rig, scene, R = seams.rig, seams.scene, seams.R_cam_level
    affines, period, f = seams.affines, seams.period, float(f_strip)
    gains = 1.0 + gain_mismatch / 2 * np.where(np.arange(n) % 2 == 0, 1.0, -1.0)
    images = render_surround(rig, scene, gains=gains.tolist(), supersample=1)
    geom = strip_geometry(f, period, elevation_deg=(35.0, -50.0))
    sizes = [rig.image_size] * n
    strip_view = build_strip_view(
        rig.cameras,
        R,
        affines,
        geom,
        image_sizes=sizes,
        max_theta_deg=rig.max_theta_deg,
        feather=feather,
    )
    strip = strip_view.render(images)
    # one frame only: wrap the rendered strip (the composed per-camera tables of
    # build_circular_view pay off for video, not for a single redraw)
    polar = polar_map(
        geom.size,
        (circular_size, circular_size),
        r_inner=0.12 * circular_size,
        r_outer=circular_size / 2 - 0.5,
        theta0_deg=90.0,
    )
    layers = strip_view.layers(images)
    valid = [lut.valid for lut in strip_view.luts]
    diffs = []
    for k in range(n):
        both = valid[k] & valid[(k + 1) % n]
        if both.any():
            diffs.append(np.abs(layers[k] - layers[(k + 1) % n]).mean(axis=2)[both])
    photometric = float(np.concatenate(diffs).mean()) if diffs else float("nan")
    yaws = rig.yaws_deg
    ov_walls, blind = overlap_at_distance(
        rig.positions, yaws, fov_deg, distance=scene.wall_distance, step_deg=0.25
    )
    return SurroundSimulation(
        strip=strip,
        circular=remap(strip, polar),
        overlap_far_deg=float(overlap_deg(fov_deg, yaws)[0]),
        overlap_walls_deg=float(ov_walls.min()),
        blind_walls_deg=blind,
        seam_boards_px=seams.boards_px,
        seam_walls_px=seams.walls_px,
        seam_photometric=photometric,
        drift_px=seams.drift_px,
        registered=seams.registered,
        settings=settings,
    )


def _px(value: float, where: str, unseen: str) -> str:
    """Format a seam error in pixels, or say that no two cameras see the points."""
    return f"{value:.2f} px {where}" if np.isfinite(value) else unseen


def _drift(sim: SurroundSimulation) -> str:
    """Say the chained drift and whether the ring adjustment removes it."""
    if not np.isfinite(sim.drift_px):
        return "chained drift: not measured (an overlap holds no board)"
    removed = (
        "the ring adjustment removes it"
        if sim.settings.get("global_adjustment", True)
        else "ring adjustment off: it stays"
    )
    return f"chained drift {sim.drift_px:+.1f} px ({removed})"


def _title(sim: SurroundSimulation) -> str:
    blind = f", blind {sim.blind_walls_deg:.0f} deg" if sim.blind_walls_deg > 0 else ""
    photometric = (
        f"{sim.seam_photometric:.1f} grey levels in the overlaps"
        if np.isfinite(sim.seam_photometric)
        else "no overlaps"
    )
    return (
        f"overlap {sim.overlap_far_deg:.0f} deg far, {sim.overlap_walls_deg:.0f} deg at the "
        f"walls{blind}; {_drift(sim)}\nseam error: "
        f"{_px(sim.seam_boards_px, 'on the boards', 'none on the boards (not seen twice)')}, "
        f"{_px(sim.seam_walls_px, 'on the walls', 'none on the walls (blind: not seen twice)')}, "
        f"{photometric}"
    )


def draw_surround(sim: SurroundSimulation) -> Any:
    """Draw the strip over the circular view, with the readouts in the title; a ``Figure``.

    Examples
    --------
    >>> sim = simulate_surround(image_size=(96, 64), f_strip=20.0, circular_size=80)
    >>> len(draw_surround(sim).axes)
    2
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    from labkit.plots.style import WIDGET_DPI, label_image_axes

    fig = Figure(figsize=(10.0, 4.6), dpi=WIDGET_DPI)
    FigureCanvasAgg(fig)
    ax1 = fig.add_axes((0.07, 0.13, 0.56, 0.66))
    ax2 = fig.add_axes((0.66, 0.05, 0.32, 0.76))
    h, w = sim.strip.shape[:2]
    ax1.imshow(sim.strip, extent=(-180, 180, h, 0), aspect="auto", interpolation="nearest")
    label_image_axes(
        ax1, "360 degree strip", xlabel="azimuth from camera 0 (deg)", ylabel="strip row (px)"
    )
    ax2.imshow(sim.circular, interpolation="nearest")
    label_image_axes(ax2, "circular view (camera 0 up)", ticks=False)
    fig.suptitle(_title(sim), fontsize=11)
    return fig


def update_surround(fig: Any, sim: SurroundSimulation) -> None:
    """Put another simulation into a figure made by :func:`draw_surround` (no re-layout).

    Examples
    --------
    >>> sim = simulate_surround(image_size=(96, 64), f_strip=20.0, circular_size=80)
    >>> fig = draw_surround(sim)
    >>> update_surround(fig, simulate_surround(image_size=(96, 64), f_strip=20.0,
    ...                                        circular_size=80, fov_deg=150.0))
    >>> "overlap 60 deg far" in fig.get_suptitle()
    True
    """
    ax1, ax2 = fig.axes
    (im1,), (im2,) = ax1.get_images(), ax2.get_images()
    h = sim.strip.shape[0]
    im1.set_data(sim.strip)
    im1.set_extent((-180, 180, h, 0))
    ax1.set_ylim(h, 0)
    im2.set_data(sim.circular)
    fig.suptitle(_title(sim), fontsize=11)


def figure_png(fig: Any) -> bytes:
    r"""Return a figure as PNG bytes, fast (Agg draws, OpenCV encodes: the explorer is live).

    Examples
    --------
    >>> sim = simulate_surround(image_size=(96, 64), f_strip=20.0, circular_size=80)
    >>> figure_png(draw_surround(sim))[:4]
    b'\x89PNG'
    """
    import cv2
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    canvas = fig.canvas if isinstance(fig.canvas, FigureCanvasAgg) else FigureCanvasAgg(fig)
    canvas.draw()
    rgba = np.asarray(canvas.buffer_rgba())
    ok, png = cv2.imencode(
        ".png", cv2.cvtColor(rgba, cv2.COLOR_RGBA2BGR), [cv2.IMWRITE_PNG_COMPRESSION, 1]
    )
    if not ok:
        raise RuntimeError("OpenCV could not encode the figure as PNG")
    return bytes(png.tobytes())


def surround_view_explorer(**overrides: Any) -> Any:
    """Build the lab's main widget: sliders and check boxes over :func:`simulate_surround`.

    Parameters
    ----------
    **overrides
        Starting values other than :data:`DEFAULTS` (same keywords).

    Returns
    -------
    ipywidgets.VBox
        With the CSS class :data:`labkit.widgets.MAIN_WIDGET_CLASS`.
    """
    import ipywidgets as widgets

    start = {**DEFAULTS, **overrides}
    style = {"description_width": "14em"}
    lay = widgets.Layout(width="34em")

    def slider(
        cls: Any, key: str, label: str, lo: float, hi: float, step: float, fmt: str = ".1f"
    ) -> Any:
        kw: dict[str, Any] = {"readout_format": fmt} if cls is widgets.FloatSlider else {}
        return cls(
            value=start[key],
            min=lo,
            max=hi,
            step=step,
            description=label,
            style=style,
            layout=lay,
            continuous_update=False,
            **kw,
        )

    controls = {
        "fov_deg": slider(
            widgets.FloatSlider, "fov_deg", "field of view (deg)", 100, 220, 5, ".0f"
        ),
        "n_cameras": slider(widgets.IntSlider, "n_cameras", "number of cameras", 3, 8, 1),
        "radius": slider(widgets.FloatSlider, "radius", "ring radius (m)", 0.0, 1.5, 0.1),
        "board_distance": slider(
            widgets.FloatSlider, "board_distance", "boards (calibration) at (m)", 1.5, 10.0, 0.5
        ),
        "wall_distance": slider(
            widgets.FloatSlider, "wall_distance", "walls at (m)", 1.5, 20.0, 0.5
        ),
        "pitch_error_deg": slider(
            widgets.FloatSlider, "pitch_error_deg", "pitch error (deg)", -5.0, 5.0, 0.5
        ),
        "gain_mismatch": slider(
            widgets.FloatSlider, "gain_mismatch", "gain mismatch", 0.0, 0.6, 0.05, ".2f"
        ),
        "feather": widgets.Checkbox(value=start["feather"], description="feathering"),
        "global_adjustment": widgets.Checkbox(
            value=start["global_adjustment"], description="global (ring) adjustment"
        ),
    }
    reset = widgets.Button(description="reset", tooltip="back to the starting values")
    hint = widgets.HTML(
        "<i>Try this:</i> move the walls far from the boards and watch the seam error on the "
        "walls grow; then set the ring radius to 0."
    )
    status = widgets.HTML()
    figure = widgets.Image(format="png")
    out = widgets.Output()
    out.append_display_data(figure)
    busy = {"on": False}
    state: dict[str, Any] = {"fig": None}

    def redraw(_change: Any = None) -> None:
        if busy["on"]:
            return
        vals = {k: w.value for k, w in controls.items()}
        try:
            sim = simulate_surround(**vals)
        except ValueError as exc:
            status.value = f"<b style='color:#b00'>cannot stitch:</b> {exc}"
            return
        note = "" if sim.registered else " (an overlap has no board: nominal yaws used)"
        walls = _px(
            sim.seam_walls_px,
            "on the walls",
            "none on the walls: no two cameras see them at this distance (blind)",
        )
        status.value = (
            f"{vals['n_cameras']} cameras, overlap {sim.overlap_far_deg:.0f} deg; seam error "
            f"{walls}; {_drift(sim)}{note}"
        )
        if state["fig"] is None:
            state["fig"] = draw_surround(sim)
        else:
            update_surround(state["fig"], sim)
        figure.value = figure_png(state["fig"])

    def do_reset(_button: Any) -> None:
        busy["on"] = True
        for k, w in controls.items():
            w.value = DEFAULTS[k]
        busy["on"] = False
        redraw()

    for w in controls.values():
        w.observe(redraw, names="value")
    reset.on_click(do_reset)
    redraw()
    box = widgets.VBox(
        [
            *[controls[k] for k in list(controls)[:7]],
            widgets.HBox([controls["feather"], controls["global_adjustment"], reset]),
            hint,
            status,
            out,
        ]
    )
    box.add_class(MAIN_WIDGET_CLASS)
    return box
