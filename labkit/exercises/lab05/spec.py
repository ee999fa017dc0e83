"""Lab 05 (galvanometric laser scanner): the graded exercises, their cases and mistake catalogues.

Nine functions along the calibration of Yang et al. (2018): the stripe's grey-level
barycentre, pixels back-projected onto the stage's plane, the total-least-squares laser
plane, the shaft direction, the galvo origin, the galvo frame, the scale factor with its
uncertainty, the triangulation of a stripe pixel and the geometric sphere fit. The
references are the library's (:mod:`labkit.stripes`, :mod:`labkit.calib.galvo`,
:mod:`labkit.calib.surfaces`); each exercise catalogues the mistakes students make
(:mod:`labkit.exercises.lab05.mistakes`), which the feedback recognises and names.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from labkit.calib.galvo import (
    backproject_to_plane,
    fit_scale_factor,
    galvo_frame,
    galvo_origin,
    plane_angles_deg,
    shaft_direction,
    triangulate_galvo,
)
from labkit.calib.surfaces import fit_plane, fit_sphere
from labkit.exercises.lab05 import mistakes as m
from labkit.exercises.lab05.scene import (
    make_camera_arrays,
    make_laser_normals,
    make_plane_points,
    make_pose_matrix,
    make_stripe_image,
)
from labkit.geometry import RigidTransform
from labkit.labformat import Case, Exercise, Lab, Mistake, Outcome, compare_outputs
from labkit.models import PinholeCamera
from labkit.stripes import stripe_centres
from labkit.synthetic.galvo import PAPER_VOLTS, make_galvo_bench

__all__ = [
    "LAB",
    "stripe_barycentre_reference",
    "pixels_to_plane_reference",
    "fit_laser_plane_reference",
    "shaft_axis_reference",
    "galvo_origin_point_reference",
    "galvo_rotation_reference",
    "scale_factor_reference",
    "triangulate_stripe_reference",
    "fit_ball_reference",
]


def _camera(K: ArrayLike, dist: ArrayLike) -> PinholeCamera:
    return PinholeCamera.from_K(np.asarray(K, float), dist_coeffs=np.asarray(dist, float))


def _pose(T: ArrayLike) -> RigidTransform:
    return RigidTransform.from_matrix(np.asarray(T, float))


# ------------------------------------------------------------------------- references
def stripe_barycentre_reference(
    image: ArrayLike, background: float, half_window: int
) -> NDArray[np.float64]:
    """Solve ``stripe_barycentre``: :func:`labkit.stripes.stripe_centres`, one centre per row.

    Examples
    --------
    >>> img = np.zeros((1, 9)); img[0, 3:6] = [50.0, 100.0, 50.0]
    >>> stripe_barycentre_reference(img, 10.0, 2)
    array([[4., 0.]])
    """
    return stripe_centres(image, background=float(background), half_window=int(half_window))


def pixels_to_plane_reference(
    pixels: ArrayLike, K: ArrayLike, dist: ArrayLike, T_cam_world: ArrayLike, z_w: float
) -> NDArray[np.float64]:
    """Solve ``pixels_to_plane``: :func:`labkit.calib.galvo.backproject_to_plane`.

    Examples
    --------
    >>> K = np.array([[500.0, 0, 320], [0, 500, 240], [0, 0, 1]])
    >>> T = np.eye(4); T[2, 3] = 400.0
    >>> pixels_to_plane_reference([[370.0, 240.0]], K, np.zeros(5), T, 100.0)
    array([[ 50.,   0., 100.]])
    """
    return backproject_to_plane(_camera(K, dist), pixels, _pose(T_cam_world), z_world=float(z_w))


def fit_laser_plane_reference(points: ArrayLike) -> tuple[NDArray[np.float64], float]:
    """Solve ``fit_laser_plane``: :func:`labkit.calib.surfaces.fit_plane` ``(n, d)``, ``n . p = d``.

    Examples
    --------
    >>> n, d = fit_laser_plane_reference([[2.0, 0, 0], [2.0, 1, 0], [2.0, 0, 1], [2.0, 1, 1]])
    >>> n.round(12) + 0.0, round(d, 12)
    (array([1., 0., 0.]), 2.0)
    """
    return fit_plane(points)


def shaft_axis_reference(normals: ArrayLike, up: ArrayLike) -> NDArray[np.float64]:
    """Solve ``shaft_axis``: :func:`labkit.calib.galvo.shaft_direction`.

    Examples
    --------
    >>> shaft_axis_reference([[1.0, 0, 0], [0.0, 0, 1]], [0.0, 2.0, 0.0])
    array([0., 1., 0.])
    """
    return shaft_direction(normals, up=up)


def galvo_origin_point_reference(normals: ArrayLike, offsets: ArrayLike) -> NDArray[np.float64]:
    """Solve ``galvo_origin_point``: :func:`labkit.calib.galvo.galvo_origin`.

    Examples
    --------
    >>> galvo_origin_point_reference([[1.0, 0, 0], [0.0, 0, 1]], [3.0, 4.0])
    array([3., 0., 4.])
    """
    return galvo_origin(normals, offsets)


def galvo_rotation_reference(n_first: ArrayLike, n_shaft: ArrayLike) -> NDArray[np.float64]:
    """Solve ``galvo_rotation``: :func:`labkit.calib.galvo.galvo_frame`.

    Examples
    --------
    >>> galvo_rotation_reference([1.0, 0.0, 0.0], [0.0, 1.0, 0.0])
    array([[1., 0., 0.],
           [0., 1., 0.],
           [0., 0., 1.]])
    """
    return galvo_frame(n_first, n_shaft)


def scale_factor_reference(
    volts: ArrayLike, normals: ArrayLike, R_world_galvo: ArrayLike
) -> tuple[float, float]:
    """Solve ``scale_factor``: signed angles (:func:`~labkit.calib.galvo.plane_angles_deg`), a line.

    Returns ``(a, sigma_a)`` in V/°.

    Examples
    --------
    >>> th = np.radians([0.0, 1.0, 2.0])
    >>> N = np.column_stack([np.cos(th), np.zeros(3), np.sin(th)])
    >>> a, s = scale_factor_reference([0.0, 0.958, 1.916], N, np.eye(3))
    >>> round(a, 9)
    0.958
    """
    fit = fit_scale_factor(volts, plane_angles_deg(normals, R_world_galvo))
    return float(fit.volts_per_deg), float(fit.sigma)


def triangulate_stripe_reference(
    pixels: ArrayLike,
    volts: ArrayLike,
    K: ArrayLike,
    dist: ArrayLike,
    T_cam_world: ArrayLike,
    T_world_galvo: ArrayLike,
    a: float,
    u0: float,
) -> NDArray[np.float64]:
    """Solve ``triangulate_stripe``: :func:`labkit.calib.galvo.triangulate_galvo`, galvo frame.

    Examples
    --------
    >>> K = np.array([[500.0, 0, 320], [0, 500, 240], [0, 0, 1]])
    >>> T_wg = np.eye(4); T_wg[0, 3] = 50.0
    >>> triangulate_stripe_reference([[370.0, 240.0]], [0.0], K, np.zeros(5), np.eye(4),
    ...                              T_wg, 1.0, 0.0)
    array([[  0.,   0., 500.]])
    """
    return triangulate_galvo(
        _camera(K, dist),
        pixels,
        np.asarray(volts, float),
        _pose(T_cam_world),
        _pose(T_world_galvo),
        volts_per_deg=float(a),
        u0=float(u0),
    )


def fit_ball_reference(points: ArrayLike) -> tuple[NDArray[np.float64], float]:
    """Solve ``fit_ball``: :func:`labkit.calib.surfaces.fit_sphere` ``(centre, radius)``.

    Examples
    --------
    >>> pts = np.array([[1.0, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]])
    >>> c, r = fit_ball_reference(pts * 5.0)
    >>> c.round(9) + 0.0, round(r, 9)
    (array([0., 0., 0.]), 5.0)
    """
    fit = fit_sphere(points)
    return fit.centre, fit.radius


def _stripe_compare(got: Any, expected: Any, case: Case) -> Outcome:
    """Compare as by default; explain a NaN centre (an empty window at the border)."""
    out = compare_outputs(got, expected, rtol=1e-9, atol=1e-9)
    if out.passed or out.kind != "nan":
        return out
    why = (
        "A NaN centre is 0 / 0: an empty window. Near the image border j - h is negative "
        "and row[j - h : j + h + 1] comes out empty; clip the window at the border, lo = "
        "max(j - h, 0), hi = min(j + h + 1, width)."
    )
    return Outcome(False, f"{out.message} {why}", diagnosis=why, kind="nan")


def _plane_compare(rtol: float, atol: float) -> Any:
    def compare(got: Any, expected: Any, case: Case) -> Outcome:
        if not isinstance(got, (tuple, list)) or len(got) != 2:
            return Outcome(False, "expected a tuple (n, d): the unit normal (3,) and the offset")
        n = np.asarray(got[0], dtype=float)
        if n.shape != (3,):
            return Outcome(False, f"expected the normal with shape (3,), got shape {n.shape}")
        exp_n, exp_d = expected
        sign = 1.0 if float(n @ np.asarray(exp_n)) >= 0 else -1.0
        out = compare_outputs(
            (sign * n, sign * float(got[1])), (exp_n, exp_d), rtol=rtol, atol=atol
        )
        if out.passed:
            return out
        norm = float(np.linalg.norm(n))
        hint = "" if abs(norm - 1) < 1e-6 else " The normal's length is not 1: normalise it."
        return Outcome(
            False,
            out.message + hint + " (n and -n with -d are both accepted)",
            diagnosis=(out.diagnosis + hint).strip(),
            kind=out.kind or "values",
        )

    return compare


# ------------------------------------------------------------------------- cases
def _stripe_public() -> Sequence[Case]:
    img, _ = make_stripe_image(np.random.default_rng(51), glints=3)
    noisy, _ = make_stripe_image(np.random.default_rng(52), noise=3.0, sigma=1.8)
    wide, _ = make_stripe_image(np.random.default_rng(53), sigma=2.2, two_tone=False, gaps=1)
    return (
        Case(
            args=(img, 70.0, 5),
            label="24x48 image: a dim and a bright square, 2 dark rows, 3 reflections",
        ),
        Case(args=(noisy, 75.0, 6), label="the same with noise"),
        Case(args=(wide, 25.0, 3), label="a wide stripe seen through a narrow window (h = 3)"),
        Case(
            args=(_edge_stripe(), 30.0, 4),
            label="a stripe 1 to 3 columns from the left border (the window needs clipping)",
            requires=("border",),
        ),
    )


def _edge_stripe() -> NDArray[np.uint8]:
    """Return a 12x20 image whose stripe runs 1 to 3 columns from the left border."""
    cols = np.arange(20.0)
    centres = 1.0 + 2.0 * np.arange(12) / 11
    img = 12.0 + 170.0 * np.exp(-0.5 * ((cols[None, :] - centres[:, None]) / 1.3) ** 2)
    return np.clip(np.rint(img), 0, 255).astype(np.uint8)


def _stripe_hidden(rng: np.random.Generator) -> Sequence[Case]:
    cases = []
    for noise, h in ((0.0, 4), (2.0, 6), (4.0, 7)):
        img, _ = make_stripe_image(
            rng, sigma=float(rng.uniform(1.0, 2.2)), noise=noise, glints=int(rng.integers(0, 3))
        )
        cases.append(
            Case(
                args=(img, float(rng.uniform(68, 90)), h),
                category=f"a stripe on a two-tone target, image noise {noise:g}, reflections",
            )
        )
    img, _ = make_stripe_image(rng, shape=(10, 12), sigma=1.2)  # window clipped at the edges
    cases.append(Case(args=(img, 70.0, 8), category="a tiny image: the window is clipped"))
    wide, _ = make_stripe_image(rng, sigma=float(rng.uniform(1.8, 2.6)), two_tone=False)
    cases.append(Case(args=(wide, 25.0, 2), category="a wide stripe, a narrow window"))
    return cases


def _plane_args(rng: np.random.Generator, n: int, *, strong: bool = False) -> tuple[Any, ...]:
    K, dist = make_camera_arrays(rng, strong=strong)
    T = make_pose_matrix(rng)
    q = np.column_stack([rng.uniform(5, 635, n), rng.uniform(5, 475, n)])
    return (q, K, dist, T, float(rng.uniform(-30, 30)))


def _to_plane_public() -> Sequence[Case]:
    bench = make_galvo_bench("paper")
    q = bench.stripe_pixels(1.0, 10.0, n=12)
    return (
        Case(
            args=(q, bench.camera.K, bench.camera.dist_coeffs, bench.T_cam_world.as_matrix(), 10.0),
            label="12 stripe pixels of the bench, target at Z_W = 10 mm",
        ),
        Case(
            args=_plane_args(np.random.default_rng(61), 20, strong=True),
            label="20 pixels all over a strongly distorted image, tilted target",
        ),
    )


def _to_plane_hidden(rng: np.random.Generator) -> Sequence[Case]:
    return [
        Case(
            args=_plane_args(rng, int(rng.integers(5, 60)), strong=s),
            category="a strongly distorted lens, tilted target"
            if s
            else "a mild lens, tilted target",
        )
        for s in (False, True, True)
    ]


def _fit_plane_public() -> Sequence[Case]:
    rng = np.random.default_rng(71)
    return (
        Case(args=(make_plane_points(rng, 40),), label="40 points of a steep (laser) plane"),
        Case(args=(make_plane_points(rng, 300, noise=0.05),), label="300 noisy points"),
        Case(args=(make_plane_points(rng, 3),), label="3 points"),
    )


def _fit_plane_hidden(rng: np.random.Generator) -> Sequence[Case]:
    return [
        Case(
            args=(make_plane_points(rng, int(rng.integers(20, 500)), noise=nz, steep=st),),
            category=("a steep (laser) plane" if st else "a flat plane")
            + (f", noise {nz:g} mm" if nz else ", exact points"),
        )
        for nz, st in ((0.0, True), (0.1, True), (0.05, False))
    ]


def _shaft_public() -> Sequence[Case]:
    rng = np.random.default_rng(81)
    N, R, _ = make_laser_normals(rng, PAPER_VOLTS)
    Nn, Rn, _ = make_laser_normals(rng, PAPER_VOLTS, noise=2e-3)
    mixed = Nn * np.array([[1.0], [-2.0], [0.5], [1.0], [-1.0], [3.0]])
    up = Rn[:, 1] + 0.2 * rng.normal(size=3)
    return (
        Case(args=(N, R[:, 1]), label="6 exact normals, up = the shaft"),
        Case(args=(Nn, up), label="6 noisy normals, up = roughly the shaft"),
        Case(
            args=(mixed, -Rn[:, 1]),
            label="6 noisy normals of mixed length and sign, shaft pointing down "
            "(needs the rows normalised)",
            requires=("normalised rows",),
        ),
    )


def _shaft_hidden(rng: np.random.Generator) -> Sequence[Case]:
    cases = []
    for noise in (0.0, 1e-3, 5e-3):
        U = np.sort(rng.uniform(-8, 8, int(rng.integers(4, 12))))
        N, R, _ = make_laser_normals(rng, U, noise=noise)
        cases.append(
            Case(
                args=(N, R[:, 1] + 0.3 * rng.normal(size=3)),
                category="unit normals, exact" if not noise else "unit normals with noise",
            )
        )
    return cases


def _origin_args(rng: np.random.Generator, U: Any, noise: float) -> tuple[Any, ...]:
    N, R, o = make_laser_normals(rng, U, noise=noise)
    P = o + rng.uniform(-50, 50) * R[:, 1]  # any point of the shaft
    return (N, N @ P + noise * 100 * rng.normal(size=len(U)))


def _origin_public() -> Sequence[Case]:
    rng = np.random.default_rng(91)
    return (
        Case(
            args=_origin_args(rng, PAPER_VOLTS, 0.0), label="6 exact planes through a tilted shaft"
        ),
        Case(args=_origin_args(rng, PAPER_VOLTS, 1e-3), label="6 noisy planes"),
    )


def _origin_hidden(rng: np.random.Generator) -> Sequence[Case]:
    return [
        Case(
            args=_origin_args(rng, np.linspace(-8, 8, int(rng.integers(3, 12))), nz),
            category="planes through a tilted shaft" + (", with noise" if nz else ", exact"),
        )
        for nz in (0.0, 5e-4, 2e-3)
    ]


def _rotation_public() -> Sequence[Case]:
    rng = np.random.default_rng(101)
    N, R, _ = make_laser_normals(rng, PAPER_VOLTS)
    skew = N[0] + 0.02 * R[:, 1]
    tilted = N[0] + 0.08 * R[:, 1]
    tilted = tilted / np.linalg.norm(tilted)
    return (
        Case(args=(N[0], R[:, 1]), label="exact, perpendicular axes"),
        Case(args=(skew, 2.0 * R[:, 1]), label="n_1 not perpendicular to the shaft, |n_y| = 2"),
        Case(
            args=(tilted, R[:, 1]),
            label="a unit n_1 tilted 4.6 deg towards the shaft (X_G needs normalising "
            "after Gram-Schmidt)",
            requires=("orthonormal",),
        ),
    )


def _rotation_hidden(rng: np.random.Generator) -> Sequence[Case]:
    cases = []
    for noise in (0.0, 0.01, 0.05):
        N, R, _ = make_laser_normals(rng, PAPER_VOLTS)
        cases.append(
            Case(
                args=(N[0] + noise * rng.normal(size=3), R[:, 1]),
                category="n_1 perpendicular to the shaft" if not noise else "a noisy n_1",
            )
        )
    return cases


def _scale_args(rng: np.random.Generator, U: Any, noise: float, a: float) -> tuple[Any, ...]:
    U = np.asarray(U, float)
    N, R, _ = make_laser_normals(rng, U, volts_per_deg=a, u0=float(U[0]), noise=noise)
    return (U, N, R)


def _scale_public() -> Sequence[Case]:
    rng = np.random.default_rng(111)
    zigzag = np.array([0.0, -2.0, 2.0, -4.0, 4.0, -6.0, 6.0])
    return (
        Case(args=_scale_args(rng, PAPER_VOLTS, 0.0, 0.958), label="the paper's 6 exact planes"),
        Case(
            args=_scale_args(rng, zigzag, 0.0, 0.958), label="7 planes scanned 0, -2, 2, -4 ... V"
        ),
        Case(args=_scale_args(rng, PAPER_VOLTS, 1e-3, 0.958), label="6 noisy planes"),
    )


def _scale_hidden(rng: np.random.Generator) -> Sequence[Case]:
    cases = []
    for noise in (0.0, 5e-4, 2e-3):
        U = rng.permutation(np.linspace(-8, 8, int(rng.integers(4, 10))))
        cases.append(
            Case(
                args=_scale_args(rng, U, noise, float(rng.uniform(0.4, 1.1))),
                category="voltages in random order, "
                + (f"noise {noise:g} on the normals" if noise else "exact normals"),
            )
        )
    return cases


def _tri_args(rng: np.random.Generator, n_volts: int, *, paper_bench: bool = False) -> Any:
    if paper_bench:
        bench = make_galvo_bench("paper")
    else:
        bench = make_galvo_bench(
            "paper",
            k1=float(rng.uniform(-0.3, 0.05)),
            target_tilt_deg=float(rng.uniform(-15, 15)),
            distance=float(rng.uniform(380, 520)),
            baseline=float(rng.uniform(100, 200)),
            dac_gain=float(rng.uniform(0.95, 1.1)),
        )
    volts = rng.uniform(-5, 5, n_volts)
    q, U = [], []
    for u in volts:
        px = bench.stripe_pixels(float(u), float(rng.uniform(0, 25)), n=int(rng.integers(3, 8)))
        q.append(px)
        U.append(np.full(len(px), u))
    cam = bench.camera
    return (
        np.vstack(q),
        np.concatenate(U),
        cam.K,
        cam.dist_coeffs,
        bench.T_cam_world.as_matrix(),
        bench.T_world_galvo.as_matrix(),
        bench.volts_per_deg,
        bench.u0,
    )


def _tri_public() -> Sequence[Case]:
    return (
        Case(
            args=_tri_args(np.random.default_rng(121), 4, paper_bench=True),
            label="stripe pixels of 4 voltages on the paper's bench",
        ),
        Case(args=_tri_args(np.random.default_rng(122), 6), label="another bench, 6 voltages"),
    )


def _tri_hidden(rng: np.random.Generator) -> Sequence[Case]:
    return [
        Case(
            args=_tri_args(rng, int(rng.integers(2, 9))),
            category="another bench (lens, distance, baseline, a), several voltages",
        )
        for _ in range(3)
    ]


def _cap(rng: np.random.Generator, n: int, max_deg: float, noise: float) -> Any:
    centre = rng.uniform([-50, -50, 350], [50, 50, 550])
    r = float(rng.uniform(5, 30))
    ct = rng.uniform(np.cos(np.radians(max_deg)), 1.0, n)
    ph = rng.uniform(-np.pi, np.pi, n)
    st = np.sqrt(1 - ct**2)
    u = np.column_stack([st * np.cos(ph), st * np.sin(ph), -ct])
    return centre + r * u + noise * rng.normal(size=(n, 3))


def _ball_public() -> Sequence[Case]:
    rng = np.random.default_rng(131)
    return (
        Case(args=(_cap(rng, 60, 80.0, 0.0),), label="60 exact points of a ball's front"),
        Case(args=(_cap(rng, 400, 60.0, 0.05),), label="400 noisy points of a 60 deg cap"),
    )


def _ball_hidden(rng: np.random.Generator) -> Sequence[Case]:
    return [
        Case(
            args=(_cap(rng, int(rng.integers(30, 600)), float(rng.uniform(40, 85)), nz),),
            category="a cap of a ball seen from the front"
            + (f", noise {nz:g} mm" if nz else ", exact points"),
        )
        for nz in (0.0, 0.02, 0.1)
    ]


# ------------------------------------------------------------------------- LAB
LAB = Lab(
    number="05",
    name="galvo_scanner",
    title="Calibrating a galvanometric laser scanner",
    summary="Calibrate a one-mirror laser line scanner from stripe images: stripe centres, "
    "laser planes, the galvo's shaft and frame, its scale factor, then measure a ball and "
    "gauge blocks.",
    minutes=120,
    prerequisites=("Lab 02 (Zhang's method, camera poses)", "Lab 03 (undistortion)"),
    objectives=(
        "find laser stripe centres to a fraction of a pixel",
        "back-project pixels onto a known plane and fit planes by total least squares",
        "recover a rotation axis, a frame and a scale factor (with its 1 sigma) from planes",
        "triangulate stripe pixels and judge a calibration by measuring known objects",
    ),
    exercises=(
        Exercise(
            name="stripe_barycentre",
            title="Sub-pixel stripe centres: the grey-level barycentre",
            points=2.0,
            reference=stripe_barycentre_reference,
            public_cases=_stripe_public,
            hidden_cases=_stripe_hidden,
            rtol=1e-9,
            atol=1e-9,
            compare=_stripe_compare,
            hints=(
                "Row by row: j = the column of the brightest pixel; skip the row if image[v, j] "
                "<= background (no stripe there).",
                "Window: columns lo = max(j - h, 0) to hi = min(j + h + 1, width); weights w = "
                "max(image[v, lo:hi] - background, 0).",
                "u = sum(k * w_k) / sum(w_k) over k = lo .. hi - 1; collect (u, v) rows into an "
                "(N, 2) float array: np.array(rows, dtype=float).reshape(-1, 2).",
            ),
            banned=("labkit.stripes.stripe_centres",),
            why="Every 3-D point of the scanner starts as one stripe centre: a tenth of a pixel "
            "here is a tenth of a millimetre there.",
            mistakes=(
                Mistake(
                    "no_background",
                    m.stripe_barycentre__no_background,
                    names=("background",),
                    explain="This is what weighting the raw grey levels gives: the target's own "
                    "light pulls the centre. Subtract the background, then clip at 0.",
                ),
                Mistake(
                    "argmax",
                    m.stripe_barycentre__argmax,
                    names=("brightest pixel",),
                    explain="These are the brightest pixel's columns, whole pixels: weight the "
                    "window around it by its grey levels for a sub-pixel centre.",
                ),
                Mistake(
                    "whole_row",
                    m.stripe_barycentre__whole_row,
                    names=("window",),
                    explain="This is a barycentre over the whole row: reflections elsewhere in "
                    "the row are averaged in. Use only the window j - h .. j + h.",
                ),
                Mistake(
                    "no_clip",
                    m.stripe_barycentre__no_clip,
                    names=("clip",),
                    explain="These centres use negative weights: clip the weights at 0, so "
                    "pixels darker than the background count 0, not less.",
                ),
                Mistake(
                    "half_open",
                    m.stripe_barycentre__half_open,
                    names=("one column short",),
                    explain="This is a window one column short on the right, row[j - h : j + "
                    "h]: a slice's end is excluded, so it is row[j - h : j + h + 1].",
                ),
                Mistake(
                    "swapped",
                    m.stripe_barycentre__swapped,
                    names=("(u, v)",),
                    explain="These rows are (v, u): each row of the result is (u, v), the "
                    "column first.",
                ),
                Mistake(
                    "no_border_clip",
                    m.stripe_barycentre__no_border_clip,
                    names=("border",),
                    lacks=("border",),
                    explain="The window is not clipped at the image border: near column 0, "
                    "j - h is negative and the slice wraps round or comes out empty. Use lo = "
                    "max(j - h, 0) and hi = min(j + h + 1, width).",
                ),
                Mistake(
                    "half_pixel",
                    m.stripe_barycentre__half_pixel,
                    names=("pixel-origin",),
                    explain="Every centre is 0.5 px too far right (a pixel-origin slip): pixel "
                    "k's centre is at u = k, not k + 0.5.",
                ),
                Mistake("in_place", m.stripe_barycentre__in_place, names=("in place", "`image`")),
            ),
        ),
        Exercise(
            name="pixels_to_plane",
            title="Back-project pixels onto the target plane Z_W = z",
            points=2.0,
            reference=pixels_to_plane_reference,
            public_cases=_to_plane_public,
            hidden_cases=_to_plane_hidden,
            rtol=1e-9,
            atol=1e-6,
            hints=(
                "Undistort first: rays = PinholeCamera.from_K(K, dist).unproject(pixels) gives "
                "unit rays in the camera frame (distortion undone to machine precision).",
                "With T_cam_world = [[R, t], [0, 1]]: the camera centre in the world is C = "
                "-R^T t and a ray's world direction is R^T v (rows: rays @ R).",
                "The ray C + lam w meets Z_W = z_w at lam = (z_w - C[2]) / w[:, 2]; return C + "
                "lam[:, None] * w.",
            ),
            banned=("labkit.calib.galvo.backproject_to_plane",),
            why="The stage puts the target at a known plane: that is what turns 2-D stripe "
            "pixels into 3-D points on the laser plane.",
            mistakes=(
                Mistake(
                    "no_undistortion",
                    m.pixels_to_plane__no_undistortion,
                    names=("distortion",),
                    explain="These rays come from K^-1 alone: the lens distortion is not "
                    "undone (use PinholeCamera.from_K(K, dist).unproject).",
                ),
                Mistake(
                    "five_iterations",
                    m.pixels_to_plane__five_iterations,
                    names=("iterations",),
                    explain="This is cv2.undistortPoints with its default 5 iterations: not "
                    "converged far from the image centre. Use unproject, or give OpenCV "
                    "termination criteria.",
                ),
                Mistake(
                    "R_not_transposed",
                    m.pixels_to_plane__R_not_transposed,
                    names=("R^T",),
                    explain="The rays were turned by R: camera to world is the inverse "
                    "rotation, R^T v, which for rows is rays @ R.",
                ),
                Mistake(
                    "centre_is_t",
                    m.pixels_to_plane__centre_is_t,
                    names=("camera centre",),
                    explain="This takes t as the camera centre: p_cam = R p + t is zero at the "
                    "centre, so C = -R^T t.",
                ),
                Mistake(
                    "centre_minus_t",
                    m.pixels_to_plane__centre_minus_t,
                    names=("camera centre",),
                    explain="This takes -t as the camera centre: the rotation is missing, C = "
                    "-R^T t.",
                ),
                Mistake(
                    "centre_plus",
                    m.pixels_to_plane__centre_plus,
                    names=("camera centre",),
                    explain="This takes +R^T t as the camera centre: the sign is wrong, C = "
                    "-R^T t.",
                ),
                Mistake(
                    "camera_frame",
                    m.pixels_to_plane__camera_frame,
                    names=("camera frame",),
                    explain="These are the right points in the camera frame: return world "
                    "coordinates (the intersection C + lam w itself).",
                ),
                Mistake(
                    "camera_z",
                    m.pixels_to_plane__camera_z,
                    names=("Z_C",),
                    explain="This intersects the rays with Z_C = z_w, a plane of the camera "
                    "frame: the target's plane is Z_W = z_w in the world frame.",
                ),
            ),
        ),
        Exercise(
            name="fit_laser_plane",
            title="The laser plane through stripe points: total least squares",
            points=2.0,
            reference=fit_laser_plane_reference,
            public_cases=_fit_plane_public,
            hidden_cases=_fit_plane_hidden,
            rtol=1e-8,
            atol=1e-8,
            compare=_plane_compare(1e-8, 1e-8),
            hints=(
                "Centre the points: c = points.mean(axis=0).",
                "The normal is the right singular vector of points - c with the smallest "
                "singular value: U, S, Vt = np.linalg.svd(points - c); n = Vt[-1].",
                "d = n @ c; return (n, float(d)). Either sign of (n, d) is accepted.",
            ),
            banned=("labkit.calib.surfaces.fit_plane",),
            why="The paper's Eq. 13: one plane per voltage, fitted to stripes from several "
            "stage positions.",
            mistakes=(
                Mistake(
                    "ols_z",
                    m.fit_laser_plane__ols_z,
                    names=("vertical",),
                    explain="This is the regression z = a x + b y + c: it minimises vertical "
                    "distances, wrong for a steep plane. Use the SVD of the centred points.",
                ),
                Mistake(
                    "not_centred",
                    m.fit_laser_plane__not_centred,
                    names=("centroid",),
                    explain="This is the SVD of the points without subtracting their centroid "
                    "first.",
                ),
                Mistake(
                    "largest",
                    m.fit_laser_plane__largest,
                    names=("smallest singular value",),
                    explain="This normal is the singular vector of the largest singular value, "
                    "a direction in the plane: take the smallest singular value's, Vt[-1].",
                ),
                Mistake(
                    "Vt_column",
                    m.fit_laser_plane__Vt_column,
                    names=("Vt[-1]",),
                    explain="This normal is a column of Vt: np.linalg.svd returns V transposed, "
                    "so the singular vectors are its rows, n = Vt[-1].",
                ),
                Mistake(
                    "paper_D",
                    m.fit_laser_plane__paper_D,
                    names=("d = -D",),
                    explain="This offset is the paper's D of A x + B y + C z + D = 0: the "
                    "exercise's plane is n . p = d, so d = -D.",
                ),
                Mistake("in_place", m.fit_laser_plane__in_place, names=("in place", "`points`")),
                Mistake("negated", m.fit_laser_plane__negated, loses_points=False),
            ),
        ),
        Exercise(
            name="shaft_axis",
            title="The galvo shaft: perpendicular to every laser plane's normal",
            points=2.0,
            reference=shaft_axis_reference,
            public_cases=_shaft_public,
            hidden_cases=_shaft_hidden,
            rtol=1e-9,
            atol=1e-9,
            hints=(
                "Normalise the rows first (they may have any length and sign).",
                "Minimise sum (n_y . n_i)^2 with |n_y| = 1: the right singular vector with the "
                "smallest singular value of the stacked normals (np.linalg.svd(N)[2][-1]).",
                "Return n_y if n_y @ up > 0 else -n_y.",
            ),
            banned=("labkit.calib.galvo.shaft_direction",),
            why="Eq. 16: all laser planes share the shaft, so its direction is the one "
            "direction every normal is perpendicular to.",
            mistakes=(
                Mistake(
                    "cross_first_two",
                    m.shaft_axis__cross_first_two,
                    names=("first two",),
                    explain="This is the cross product of the first two normals: exact without "
                    "noise, but it ignores every other plane. Use the SVD of all of them.",
                ),
                Mistake(
                    "largest",
                    m.shaft_axis__largest,
                    names=("smallest singular value",),
                    explain="This is the singular vector of the largest singular value: the "
                    "shaft is the smallest singular value's, Vt[-1].",
                ),
                Mistake(
                    "no_sign",
                    m.shaft_axis__no_sign,
                    names=("up",),
                    explain="The axis points the wrong way: flip it so that n_y . up > 0.",
                ),
                Mistake(
                    "not_normalised",
                    m.shaft_axis__not_normalised,
                    names=("normalise",),
                    lacks=("normalised rows",),
                    explain="This is the SVD of the normals as given: longer normals weigh more. "
                    "Normalise every row to length 1 first.",
                ),
                Mistake("in_place", m.shaft_axis__in_place, names=("in place", "`normals`")),
            ),
        ),
        Exercise(
            name="galvo_origin_point",
            title="The galvo origin: where the shaft crosses Y_W = 0",
            points=2.0,
            reference=galvo_origin_point_reference,
            public_cases=_origin_public,
            hidden_cases=_origin_hidden,
            rtol=1e-9,
            atol=1e-6,
            hints=(
                "O_G = (x, 0, z): each plane gives one equation n_x x + n_z z = d.",
                "Solve the (m, 2) least-squares problem: (x, z) = np.linalg.lstsq(N[:, [0, 2]], "
                "d, rcond=None)[0].",
                "Return np.array([x, 0.0, z]).",
            ),
            banned=("labkit.calib.galvo.galvo_origin",),
            why="Eqs. 17-18: the origin of the galvo frame, T_2, is a point of the shaft.",
            mistakes=(
                Mistake(
                    "unconstrained",
                    m.galvo_origin_point__unconstrained,
                    names=("Y_W = 0",),
                    explain="This is a least-squares point with Y_W free (some point of the "
                    "shaft): the origin is the one on Y_W = 0, so solve for x and z only.",
                ),
                Mistake(
                    "set_y_zero",
                    m.galvo_origin_point__set_y_zero,
                    names=("y = 0",),
                    explain="This solves for a 3-D point and then sets y = 0, which leaves the "
                    "shaft: solve for (x, z) with y = 0 in the equations instead.",
                ),
                Mistake(
                    "paper_D",
                    m.galvo_origin_point__paper_D,
                    names=("n . p = d",),
                    explain="The offsets were used with the paper's sign (n . p + d = 0): the "
                    "planes here are n . p = d.",
                ),
                Mistake(
                    "first_two",
                    m.galvo_origin_point__first_two,
                    names=("first two",),
                    explain="This uses the first two planes only: solve all of them in least "
                    "squares.",
                ),
                Mistake(
                    "columns_01",
                    m.galvo_origin_point__columns_01,
                    names=("[0, 2]",),
                    explain="This uses the columns [0, 1] (x and y) of the normals: with y = 0 "
                    "the unknowns are x and z, columns [0, 2].",
                ),
                Mistake(
                    "two_values",
                    m.galvo_origin_point__two_values,
                    names=("(x, 0, z)",),
                    explain="This returns (x, z) only: the origin is the 3-D point (x, 0, z).",
                ),
            ),
        ),
        Exercise(
            name="galvo_rotation",
            title="The galvo frame R_2 = [X_G Y_G Z_G], made orthonormal",
            points=2.0,
            reference=galvo_rotation_reference,
            public_cases=_rotation_public,
            hidden_cases=_rotation_hidden,
            rtol=1e-9,
            atol=1e-9,
            hints=(
                "Y_G = n_shaft / |n_shaft|.",
                "X_G: remove n_first's component along Y_G, x = n_first - (n_first @ y) y, "
                "then normalise.",
                "Z_G = np.cross(X_G, Y_G); return np.column_stack([X_G, Y_G, Z_G]).",
            ),
            banned=("labkit.calib.galvo.galvo_frame", "labkit.geometry.nearest_rotation"),
            why="Eq. 19 sets X_G = n_1, which is not perpendicular to the fitted shaft once "
            "there is noise: the frame must be made a rotation.",
            mistakes=(
                Mistake(
                    "raw",
                    m.galvo_rotation__raw,
                    names=("component along the shaft",),
                    explain="This is X_G = n_1 as given: remove its component along the shaft "
                    "first (Gram-Schmidt), or the matrix is not a rotation.",
                ),
                Mistake(
                    "not_normalised",
                    m.galvo_rotation__not_normalised,
                    names=("normalise",),
                    lacks=("orthonormal",),
                    explain="X_G was made perpendicular to the shaft but not normalised "
                    "afterwards: divide it by its length.",
                ),
                Mistake(
                    "shaft_not_normalised",
                    m.galvo_rotation__shaft_not_normalised,
                    names=("|n_shaft|",),
                    explain="Y_G is n_shaft as given: divide it by |n_shaft| first.",
                ),
                Mistake(
                    "left_handed",
                    m.galvo_rotation__left_handed,
                    names=("reflection",),
                    explain="This frame is left-handed (a reflection, det = -1): Z_G = X_G x "
                    "Y_G, np.cross(x, y).",
                ),
                Mistake(
                    "rows",
                    m.galvo_rotation__rows,
                    names=("columns",),
                    explain="The axes are the rows of this matrix: R_2 holds X_G, Y_G, Z_G as "
                    "its columns (np.column_stack).",
                ),
            ),
        ),
        Exercise(
            name="scale_factor",
            title="The scale factor a (V/deg) and its 1 sigma, from signed plane angles",
            points=3.0,
            reference=scale_factor_reference,
            public_cases=_scale_public,
            hidden_cases=_scale_hidden,
            rtol=1e-8,
            atol=1e-10,
            hints=(
                "Signed angles about the shaft: in the galvo frame a normal is (cos t, 0, "
                "sin t), so t = atan2(n . Z_G, n . X_G): loc = normals @ R; np.degrees("
                "np.arctan2(loc[:, 2], loc[:, 0])).",
                "Fit t = c + s U by least squares (free intercept); a = 1 / s (V/deg).",
                "sigma_s^2 = sum(resid^2) / (m - 2) / sum((U - mean(U))^2), and sigma_a = "
                "sigma_s / s^2. Return (a, sigma_a) as floats.",
            ),
            banned=(
                "labkit.calib.galvo.fit_scale_factor",
                "labkit.calib.galvo.plane_angles_deg",
            ),
            why="The galvo's specification says 1 V/deg; the bench says otherwise, and every "
            "triangulated point depends on it.",
            mistakes=(
                Mistake(
                    "arccos",
                    m.scale_factor__arccos,
                    names=("arccos",),
                    explain="This is the paper's arccos(n_1 . n_i): the angles have no sign "
                    "(and lose digits near 0). Use the signed atan2 about the shaft.",
                ),
                Mistake(
                    "radians",
                    m.scale_factor__radians,
                    names=("radians",),
                    explain="The angles were left in radians, so a is in V/rad: convert them "
                    "with np.degrees.",
                ),
                Mistake(
                    "slope",
                    m.scale_factor__slope,
                    names=("inverse",),
                    explain="This is the slope in deg/V (Eq. 9's a): the scale factor is its "
                    "inverse, a = 1 / s in V/deg, with sigma_a = sigma_s / s^2.",
                ),
                Mistake(
                    "no_intercept",
                    m.scale_factor__no_intercept,
                    names=("intercept",),
                    explain="This line is forced through theta = 0 at U = 0: keep the intercept "
                    "free (the angles are measured from the plane at U_0, not from 0 V).",
                ),
                Mistake(
                    "u_on_theta",
                    m.scale_factor__u_on_theta,
                    names=("regress",),
                    explain="This regresses U on theta: the noise is in the angles, so "
                    "regress theta on U and invert the slope.",
                ),
                Mistake(
                    "sigma_m",
                    m.scale_factor__sigma_m,
                    names=("m - 2",),
                    explain="The squared residuals were divided by m: a line has two "
                    "parameters, so divide by m - 2.",
                ),
                Mistake(
                    "sigma_of_slope",
                    m.scale_factor__sigma_of_slope,
                    names=("sigma_s / s^2",),
                    explain="This 1 sigma is the slope's: the scale factor a = 1 / s has "
                    "sigma_a = sigma_s / s^2.",
                ),
                Mistake(
                    "R_transposed",
                    m.scale_factor__R_transposed,
                    names=("normals @ R",),
                    explain="The normals were taken into the galvo frame with R transposed: "
                    "for rows, R^T n is normals @ R.",
                ),
            ),
        ),
        Exercise(
            name="triangulate_stripe",
            title="Triangulate stripe pixels: camera ray meets the laser plane at U",
            points=3.0,
            reference=triangulate_stripe_reference,
            public_cases=_tri_public,
            hidden_cases=_tri_hidden,
            rtol=1e-9,
            atol=1e-6,
            hints=(
                "theta = radians((U - u0) / a); in the galvo frame the plane's normal is (cos "
                "theta, 0, sin theta) through O_G: in the world n = (cos, 0, sin) @ R2.T, "
                "d = n . O_G.",
                "World rays as in pixels_to_plane: C = -R^T t, w = rays @ R; lam = (d - n . C) "
                "/ (n . w), one per pixel (np.sum(n * w, axis=1)).",
                "p = C + lam[:, None] * w in the world; the galvo frame is (p - O_G) @ R2.",
            ),
            banned=(
                "labkit.calib.galvo.triangulate_galvo",
                "labkit.calib.galvo.GalvoCalibration.triangulate",
                "labkit.calib.galvo.laser_plane_world",
            ),
            why="Eq. 11: two camera equations and the laser plane at U give the 3-D point; "
            "this is what the scanner measures.",
            mistakes=(
                Mistake(
                    "times_a",
                    m.triangulate_stripe__times_a,
                    names=("(U - U0) / a",),
                    explain="This is theta = a (U - U0), Eq. 9 as printed; a is in V/deg, so "
                    "theta = (U - U0) / a.",
                ),
                Mistake(
                    "radians",
                    m.triangulate_stripe__radians,
                    names=("degrees",),
                    explain="theta = (U - U0) / a is in degrees: convert it with np.radians "
                    "before cos and sin.",
                ),
                Mistake(
                    "sin_sign",
                    m.triangulate_stripe__sin_sign,
                    names=("sign of sin",),
                    explain="These planes turn the other way (the sign of sin): the normal is "
                    "(cos theta, 0, +sin theta) in the galvo frame.",
                ),
                Mistake(
                    "world_frame",
                    m.triangulate_stripe__world_frame,
                    names=("galvo frame",),
                    explain="These are world coordinates: return the points in the galvo "
                    "frame, (p - O_G) @ R2.",
                ),
                Mistake(
                    "R2_transposed",
                    m.triangulate_stripe__R2_transposed,
                    names=("@ R2",),
                    explain="The points were taken into the galvo frame with R2 transposed: for "
                    "rows, R2^T (p - O_G) is (p - O_G) @ R2.",
                ),
                Mistake(
                    "no_undistortion",
                    m.triangulate_stripe__no_undistortion,
                    names=("distortion",),
                    explain="These rays come from K^-1 alone: the lens distortion is not undone.",
                ),
            ),
        ),
        Exercise(
            name="fit_ball",
            title="Fit the standard ball: algebraic start, geometric refinement",
            points=3.0,
            reference=fit_ball_reference,
            public_cases=_ball_public,
            hidden_cases=_ball_hidden,
            rtol=1e-8,
            atol=1e-8,
            hints=(
                "Algebraic start: |p|^2 = 2 c . p + k is linear in (c, k): lstsq of [2 p, 1] "
                "against |p|^2, r = sqrt(k + |c|^2).",
                "Geometric: minimise sum (|p_i - c| - r)^2. Gauss-Newton: e_i = |p_i - c| - r, "
                "J_i = [-(p_i - c)/|p_i - c|, -1], step = -lstsq(J, e); 20 steps are plenty "
                "(scipy.optimize.least_squares also works).",
                "Return (centre (3,), float(radius)) at the geometric optimum.",
            ),
            banned=(
                "labkit.calib.surfaces.fit_sphere",
                "labkit.calib.surfaces.fit_sphere_algebraic",
            ),
            why="The paper checks its calibration by the diameter of a standard ball; a "
            "biased fit would blame the scanner for the fit's error.",
            mistakes=(
                Mistake(
                    "algebraic",
                    m.fit_ball__algebraic,
                    names=("geometric",),
                    explain="This is the algebraic (linear) fit alone, biased on a noisy cap: "
                    "refine it by minimising the geometric distances |p_i - c| - r.",
                ),
                Mistake(
                    "centroid",
                    m.fit_ball__centroid,
                    names=("centroid",),
                    explain="This centre is the centroid of the points: a cap's centroid lies "
                    "inside the cap, not at the ball's centre.",
                ),
                Mistake(
                    "mean_radius",
                    m.fit_ball__mean_radius,
                    names=("geometric",),
                    explain="This is the algebraic centre with the mean distance as radius: "
                    "refine centre and radius together on the geometric distances.",
                ),
                Mistake(
                    "radius_sqrt_k",
                    m.fit_ball__radius_sqrt_k,
                    names=("k + |c|^2",),
                    explain="This radius is sqrt(k): from |p - c|^2 = r^2, k = r^2 - |c|^2, so "
                    "r = sqrt(k + |c|^2).",
                ),
                Mistake(
                    "no_factor_2",
                    m.fit_ball__no_factor_2,
                    names=("factor 2",),
                    explain="The centre is twice as far from the points' mean as it should be: "
                    "|p|^2 = 2 c . p + k, the factor 2 is missing in the design matrix.",
                ),
            ),
        ),
    ),
)
