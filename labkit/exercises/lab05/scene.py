"""Lab 05's scene: the paper's scan on the synthetic bench, the metrology trials, the cases.

The bench itself (camera, stage, galvo mirror, objects) is :mod:`labkit.synthetic.galvo`;
the estimators are :mod:`labkit.calib.galvo`, :mod:`labkit.calib.surfaces` and
:mod:`labkit.stripes`. This module holds what the notebook, the cases and the widget share:

- :func:`paper_scan` the paper's protocol (6 voltages x 6 stage positions, 5 mm apart) and
  :func:`noisy_pixels` the stripe centres of a scan with extraction noise;
- :func:`volts_crossing` the voltages whose light sheets sweep over an object;
- :func:`metrology_trials` repeated calibrations, each measuring a ball at several
  distances and gauge blocks at several laser angles (the paper's Figs. 8 and 11);
- the random inputs of the exercise cases (``make_*``);
- :func:`yours_or_library`, so analysis cells run before every exercise is done (the
  library's own functions answer for an exercise not written yet).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from labkit.calib.galvo import GalvoCalibration, calibrate_galvo_scanner
from labkit.calib.surfaces import fit_plane, fit_sphere, point_plane_distances
from labkit.geometry import R_from_euler, RigidTransform
from labkit.synthetic.galvo import (
    SEED_POSITIONS,
    SEED_VOLTS,
    GalvoBench,
    Sphere,
    make_gauge_blocks,
    scan_objects,
)

__all__ = [
    "BALL_DIAMETER",
    "GAUGE_THICKNESS",
    "paper_scan",
    "seed_scan",
    "noisy_pixels",
    "calibrate_from_pixels",
    "volts_crossing",
    "ball_centres",
    "gauge_centres",
    "MetrologyTrials",
    "metrology_trials",
    "make_stripe_image",
    "make_camera_arrays",
    "make_pose_matrix",
    "make_plane_points",
    "make_laser_normals",
    "yours_or_library",
]

#: Diameter of the standard ball (mm): one inch, a common grade of ceramic ball (the
#: paper's value is not legible in our copy).
BALL_DIAMETER = 25.4
#: Thickness of the front gauge block (mm); the paper's block measured 8.95 mm.
GAUGE_THICKNESS = 9.0


# ------------------------------------------------------------------------- the scan
def paper_scan(
    volts: ArrayLike = SEED_VOLTS, positions: ArrayLike = SEED_POSITIONS
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Return the ``(volts, positions)`` of every image of a scan, voltages fastest.

    The paper's protocol by default: six voltages at each of six stage positions.

    Examples
    --------
    >>> U, s = paper_scan()
    >>> U.shape, s[:7]
    ((36,), array([0., 0., 0., 0., 0., 0., 5.]))
    """
    U, s = np.meshgrid(np.asarray(volts, float), np.asarray(positions, float))
    return U.ravel(), s.ravel()


#: The former name of :func:`paper_scan`.
seed_scan = paper_scan


def noisy_pixels(
    bench: GalvoBench,
    volts: ArrayLike,
    positions: ArrayLike,
    *,
    noise_px: float = 0.0,
    rng: np.random.Generator | None = None,
    exact: list[NDArray[np.float64]] | None = None,
) -> list[NDArray[np.float64]]:
    """Return the stripe centres of each image: exact pixels plus ``noise_px`` across the stripe.

    ``exact`` (the noise-free pixels of the same scan) saves recomputing them.

    Examples
    --------
    >>> from labkit.synthetic.galvo import make_galvo_bench
    >>> px = noisy_pixels(make_galvo_bench("paper"), [1.0], [0.0])
    >>> px[0].shape
    (120, 2)
    """
    U = np.atleast_1d(np.asarray(volts, float))
    S = np.atleast_1d(np.asarray(positions, float))
    base = (
        exact
        if exact is not None
        else [bench.stripe_pixels(u, s) for u, s in zip(U, S, strict=True)]
    )
    if noise_px <= 0:
        return [q.copy() for q in base]
    if rng is None:
        raise ValueError("`noise_px` > 0 needs `rng`")
    out = []
    for q in base:
        q = q.copy()
        q[:, 0] += rng.normal(0.0, noise_px, q.shape[0])
        out.append(q)
    return out


def calibrate_from_pixels(
    bench: GalvoBench,
    pixels: list[NDArray[np.float64]],
    volts: ArrayLike,
    positions: ArrayLike,
    **kwargs: Any,
) -> GalvoCalibration:
    """Calibrate with the bench's true camera and stage view (isolates the laser part).

    Examples
    --------
    >>> from labkit.synthetic.galvo import make_galvo_bench
    >>> bench = make_galvo_bench("paper")
    >>> U, s = paper_scan()
    >>> cal = calibrate_from_pixels(bench, noisy_pixels(bench, U, s), U, s)
    >>> round(cal.volts_per_deg, 9)
    0.958
    """
    return calibrate_galvo_scanner(
        bench.camera, pixels, volts, positions, bench.T_cam_world, **kwargs
    )


def volts_crossing(
    bench: GalvoBench, point: ArrayLike, half_width: float, *, step: float = 0.25
) -> NDArray[np.float64]:
    """Return voltages (``step`` apart) whose sheets pass within ``half_width`` mm of ``point``.

    Examples
    --------
    >>> from labkit.synthetic.galvo import make_galvo_bench
    >>> v = volts_crossing(make_galvo_bench("paper"), [100.0, 60.0, -40.0], 12.7, step=0.5)
    >>> bool(v.min() < -2.0 < v.max())
    True
    """
    c = np.asarray(point, dtype=float)

    def f(u: float) -> float:
        n, d = bench.plane_world(u)
        return float(n @ c - d)

    u, h = 0.0, 1e-3
    for _ in range(8):
        df = (f(u + h) - f(u - h)) / (2 * h)
        u -= f(u) / df
    df = (f(u + h) - f(u - h)) / (2 * h)
    half = abs(half_width / df)
    n = max(2, int(np.floor(2 * half / step)) + 1)
    return np.asarray(u - half + step * np.arange(n), dtype=np.float64)


def ball_centres(bench: GalvoBench, distances: ArrayLike) -> NDArray[np.float64]:
    """Return ball centres (world) along the camera's view of the target centre, at ``distances``.

    Examples
    --------
    >>> from labkit.synthetic.galvo import make_galvo_bench
    >>> bench = make_galvo_bench("paper")
    >>> c = ball_centres(bench, [400.0])
    >>> round(float(np.linalg.norm(c[0] - bench.camera_centre_world)), 6)
    400.0
    """
    C = bench.camera_centre_world
    cols, rows = bench.pattern_size
    s = bench.square_size
    target = np.array([(cols - 1) * s / 2, (rows - 1) * s / 2, 0.0])
    d = (target - C) / np.linalg.norm(target - C)
    out: NDArray[np.float64] = C + np.asarray(distances, float)[:, None] * d
    return out


def gauge_centres(bench: GalvoBench, xs: ArrayLike, *, z: float = -15.0) -> NDArray[np.float64]:
    """Return gauge-block centres (world) across the target at heights ``z`` (mm).

    Examples
    --------
    >>> from labkit.synthetic.galvo import make_galvo_bench
    >>> gauge_centres(make_galvo_bench("paper"), [50.0, 150.0]).shape
    (2, 3)
    """
    x = np.asarray(xs, float)
    y = (bench.pattern_size[1] - 1) * bench.square_size / 2
    return np.column_stack([x, np.full(x.size, y), np.full(x.size, z)])


@dataclass(frozen=True)
class MetrologyTrials:
    """Result of :func:`metrology_trials`.

    Attributes
    ----------
    a : (T,) ndarray
        The calibrated scale factor of each trial (V/°).
    ball_distance : (K,) ndarray
        Distance of each ball position from the camera (mm).
    diameter_error : (T, K) ndarray
        Fitted minus true diameter (mm).
    gauge_angle : (M,) ndarray
        Laser-plane angle (degrees from ``U_0``) of each gauge measurement.
    thickness_error : (T, M) ndarray
        Measured minus true thickness (mm), one per trial and laser plane.
    """

    a: NDArray[np.float64]
    ball_distance: NDArray[np.float64]
    diameter_error: NDArray[np.float64]
    gauge_angle: NDArray[np.float64]
    thickness_error: NDArray[np.float64]


def metrology_trials(
    bench: GalvoBench,
    n_trials: int,
    rng: np.random.Generator,
    *,
    calib_noise_px: float = 0.1,
    scan_noise_px: float = 0.05,
    distances: ArrayLike = (340.0, 395.0, 450.0, 505.0, 560.0),
    gauge_xs: ArrayLike = (20.0, 60.0, 100.0, 140.0, 180.0),
    use_volts_per_deg: float | None = None,
    refine: bool = True,
) -> MetrologyTrials:
    """Calibrate ``n_trials`` times from noisy stripes; measure a ball and gauge blocks each time.

    Every trial draws new stripe-centre noise (``calib_noise_px``) for the paper's
    calibration scan, calibrates, then triangulates noisy scans (``scan_noise_px``) of a
    ball (diameter :data:`BALL_DIAMETER`) at each of ``distances`` and of the gauge blocks
    (:data:`GAUGE_THICKNESS`) at each of ``gauge_xs``: the diameter of the fitted sphere,
    and per laser plane the mean distance of the back face's points (plane 2) to the plane
    fitted through the front face (plane 1) of the same position. The objects' true
    stripe pixels are traced once (:func:`labkit.synthetic.galvo.scan_objects`).

    ``use_volts_per_deg`` triangulates with that scale factor instead of the calibrated
    one (the galvo specification's, say).

    Examples
    --------
    >>> from labkit.synthetic.galvo import make_galvo_bench
    >>> t = metrology_trials(make_galvo_bench("paper"), 2, np.random.default_rng(0),
    ...                      distances=(400.0,), gauge_xs=(100.0,))
    >>> t.diameter_error.shape, t.thickness_error.shape[0]
    ((2, 1), 2)
    """
    U, S = paper_scan()
    exact = [bench.stripe_pixels(u, s) for u, s in zip(U, S, strict=True)]
    r = BALL_DIAMETER / 2
    dist = np.asarray(distances, float)
    balls = []
    for c in ball_centres(bench, dist):
        qs, vs = [], []
        for v in volts_crossing(bench, c, r, step=0.2):
            q, _, _ = scan_objects(bench, [Sphere(c, r)], v)
            qs.append(q)
            vs.append(np.full(len(q), v))
        balls.append((np.vstack(qs), np.concatenate(vs)))
    gauges = []
    angles = []
    for c in gauge_centres(bench, gauge_xs):
        front, back = make_gauge_blocks(c, thickness=GAUGE_THICKNESS)
        z1, z2 = c[2] - GAUGE_THICKNESS, c[2]
        qs, vs, lab = [], [], []
        for v in volts_crossing(bench, c, 14.0, step=0.5):
            q, p, idx = scan_objects(bench, [front, back], v)
            face = np.where(
                (idx == 0) & (np.abs(p[:, 2] - z1) < 1e-6),
                1,
                np.where((idx == 1) & (np.abs(p[:, 2] - z2) < 1e-6), 2, 0),
            )
            if (face == 1).sum() >= 5 and (face == 2).sum() >= 5:
                qs.append(q)
                vs.append(np.full(len(q), v))
                lab.append(face)
                angles.append(float(bench.angle_deg(v)[0]))
        gauges.append((np.vstack(qs), np.concatenate(vs), np.concatenate(lab)))
    n_g = len(angles)
    # all object pixels in one array: one triangulation (one undistortion) per trial
    parts = [(q, v) for q, v in balls] + [(q, v) for q, v, _ in gauges]
    obj_q = np.vstack([q for q, _ in parts])
    obj_v = np.concatenate([v for _, v in parts])
    cuts = np.cumsum([len(q) for q, _ in parts])[:-1]
    a = np.empty(n_trials)
    d_err = np.empty((n_trials, dist.size))
    t_err = np.empty((n_trials, n_g))
    for k in range(n_trials):
        px = noisy_pixels(bench, U, S, noise_px=calib_noise_px, rng=rng, exact=exact)
        cal = calibrate_from_pixels(bench, px, U, S, refine=refine)
        a[k] = cal.volts_per_deg
        if use_volts_per_deg is not None:
            from dataclasses import replace

            cal = replace(cal, volts_per_deg=float(use_volts_per_deg))
        qn = obj_q.copy()
        if scan_noise_px > 0:
            qn[:, 0] += rng.normal(0.0, scan_noise_px, len(qn))
        Xs = np.split(cal.triangulate(qn, obj_v, frame="world"), cuts)
        for j in range(dist.size):
            d_err[k, j] = fit_sphere(Xs[j]).diameter - BALL_DIAMETER
        col = 0
        for X, (_, v, face) in zip(Xs[dist.size :], gauges, strict=True):
            n, d = fit_plane(X[face == 1])
            for u in np.unique(v):
                sel = (v == u) & (face == 2)
                t = float(np.mean(point_plane_distances(X[sel], n, d, signed=False)))
                t_err[k, col] = t - GAUGE_THICKNESS
                col += 1
    return MetrologyTrials(
        a=a,
        ball_distance=dist,
        diameter_error=d_err,
        gauge_angle=np.array(angles),
        thickness_error=t_err,
    )


# ------------------------------------------------------------------------- case inputs
def make_stripe_image(
    rng: np.random.Generator,
    *,
    shape: tuple[int, int] = (24, 48),
    sigma: float = 1.4,
    peak: float = 180.0,
    noise: float = 0.0,
    gaps: int = 2,
    glints: int = 0,
    two_tone: bool = True,
) -> tuple[NDArray[np.uint8], NDArray[np.float64]]:
    """Return a small image of a slanted laser stripe on a target and its true centres.

    With ``two_tone`` the target is dim left of a random column and brighter right of it
    (a chessboard edge); the stripe is a Gaussian of ``sigma`` px across whose centre
    drifts from row to row; ``gaps`` rows have no laser light (the stripe left the
    target) and ``glints`` rows hold a second, dimmer bright spot far from the stripe (a
    reflection).

    Examples
    --------
    >>> img, u = make_stripe_image(np.random.default_rng(0))
    >>> img.shape, img.dtype, u.shape
    ((24, 48), dtype('uint8'), (24,))
    """
    h, w = shape
    u0 = rng.uniform(0.35 * w, 0.65 * w)
    slope = rng.uniform(-0.3, 0.3)
    v = np.arange(h)
    centres = np.asarray(u0 + slope * (v - h / 2.0), dtype=np.float64)
    cols = np.arange(w)
    lo = rng.uniform(5, 20)
    if two_tone:
        edge = int(rng.integers(w // 4, 3 * w // 4))
        ambient = np.where(cols < edge, lo, rng.uniform(30, 60))
    else:
        ambient = np.full(w, lo)
    img = ambient[None, :] + peak * np.exp(-0.5 * ((cols[None, :] - centres[:, None]) / sigma) ** 2)
    off = rng.choice(h, size=gaps + glints, replace=False)
    img[off[:gaps]] = ambient[None, :]
    for r in off[gaps:]:
        far = int(np.clip(centres[r] + (w / 3 if centres[r] < w / 2 else -w / 3), 1, w - 2))
        img[r, far - 1 : far + 2] += 0.6 * peak * np.array([0.5, 1.0, 0.5])
    if noise > 0:
        img = img + rng.normal(0.0, noise, img.shape)
    centres[off[:gaps]] = np.nan
    return np.clip(np.rint(img), 0, 255).astype(np.uint8), centres


def make_camera_arrays(
    rng: np.random.Generator, *, strong: bool = False
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Return a random ``K (3, 3)`` and OpenCV distortion ``dist (5,)`` of a 640x480 camera.

    Examples
    --------
    >>> K, dist = make_camera_arrays(np.random.default_rng(0))
    >>> K.shape, dist.shape
    ((3, 3), (5,))
    """
    f = rng.uniform(550, 900)
    K = np.array(
        [
            [f, 0.0, rng.uniform(300, 340)],
            [0.0, f * rng.uniform(0.99, 1.01), rng.uniform(220, 260)],
            [0.0, 0.0, 1.0],
        ]
    )
    k1 = rng.uniform(-0.35, -0.2) if strong else rng.uniform(-0.15, 0.05)
    dist = np.array([k1, rng.uniform(-0.02, 0.05), 0.0, 0.0, 0.0])
    return K, dist


def make_pose_matrix(rng: np.random.Generator, *, distance: float = 450.0) -> NDArray[np.float64]:
    """Return a random 4x4 ``T_cam_world`` of a target facing the camera ``distance`` mm away.

    Examples
    --------
    >>> T = make_pose_matrix(np.random.default_rng(0))
    >>> T.shape, bool(T[2, 3] > 300)
    ((4, 4), True)
    """
    R = R_from_euler("xyz", rng.uniform([-25, -25, -20], [25, 25, 20]), degrees=True)
    centre = np.array([100.0, 62.5, 0.0])
    t = np.array([rng.uniform(-30, 30), rng.uniform(-30, 30), distance]) - R @ centre
    return RigidTransform(R, t).as_matrix()


def make_plane_points(
    rng: np.random.Generator, n: int, *, noise: float = 0.0, steep: bool = True
) -> NDArray[np.float64]:
    """Return ``n`` points on a random plane (a laser plane: nearly perpendicular to ``Z_W``).

    Examples
    --------
    >>> make_plane_points(np.random.default_rng(0), 10).shape
    (10, 3)
    """
    if steep:
        normal = np.array([1.0, rng.uniform(-0.05, 0.05), rng.uniform(-0.4, 0.4)])
    else:
        normal = np.array([rng.uniform(-0.5, 0.5), rng.uniform(-0.5, 0.5), 1.0])
    normal /= np.linalg.norm(normal)
    a = np.cross(normal, [0.0, 1.0, 0.0])
    a /= np.linalg.norm(a)
    b = np.cross(normal, a)
    d = rng.uniform(50, 200)
    uv = rng.uniform(-60, 60, (n, 2))
    P = d * normal + uv[:, :1] * a + uv[:, 1:] * b
    return P + noise * rng.normal(size=P.shape)


def make_laser_normals(
    rng: np.random.Generator,
    volts: ArrayLike,
    *,
    volts_per_deg: float = 0.958,
    u0: float | None = None,
    noise: float = 0.0,
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    r"""Return laser-plane normals of a random galvo at ``volts``, its frame and its origin.

    Returns ``(normals (m, 3), R_world_galvo (3, 3), origin (3,))``; the normals are
    :math:`R (\cos\theta, 0, \sin\theta)`, :math:`\theta = (U - U_0)/a`, plus
    ``noise`` (then renormalised).

    Examples
    --------
    >>> N, R, o = make_laser_normals(np.random.default_rng(0), [0.0, 1.0, 2.0])
    >>> N.shape, bool(np.allclose(R.T @ R, np.eye(3))), float(o[1])
    ((3, 3), True, 0.0)
    """
    U = np.asarray(volts, float)
    ref = float(U[0]) if u0 is None else float(u0)
    R = R_from_euler("xyz", rng.uniform([-8, 150, -8], [8, 210, 8]), degrees=True)
    th = np.radians((U - ref) / volts_per_deg)
    N = np.column_stack([np.cos(th), np.zeros_like(th), np.sin(th)]) @ R.T
    if noise > 0:
        N = N + noise * rng.normal(size=N.shape)
        N /= np.linalg.norm(N, axis=1, keepdims=True)
    origin = np.array([rng.uniform(150, 300), 0.0, rng.uniform(-480, -400)])
    return N, R, origin


# ------------------------------------------------------------------------- notebook helper
def _library_versions() -> dict[str, Callable[..., Any]]:
    """Return the library's implementation of each exercise, with the exercise's signature."""
    from labkit.calib.galvo import (
        backproject_to_plane,
        fit_scale_factor,
        galvo_frame,
        galvo_origin,
        plane_angles_deg,
        shaft_direction,
        triangulate_galvo,
    )
    from labkit.models import PinholeCamera
    from labkit.stripes import stripe_centres

    def cam(K: Any, dist: Any) -> PinholeCamera:
        return PinholeCamera.from_K(K, dist_coeffs=dist)

    def pose(T: Any) -> RigidTransform:
        return RigidTransform.from_matrix(np.asarray(T, dtype=float))

    def scale(volts: Any, normals: Any, R: Any) -> tuple[float, float]:
        fit = fit_scale_factor(volts, plane_angles_deg(normals, R))
        return float(fit.volts_per_deg), float(fit.sigma)

    def ball(points: Any) -> tuple[NDArray[np.float64], float]:
        fit = fit_sphere(points)
        return fit.centre, fit.radius

    return {
        "stripe_barycentre": lambda im, b, h: stripe_centres(
            im, background=float(b), half_window=int(h)
        ),
        "pixels_to_plane": lambda q, K, dist, T, z: backproject_to_plane(
            cam(K, dist), q, pose(T), z_world=float(z)
        ),
        "fit_laser_plane": fit_plane,
        "shaft_axis": lambda N, up: shaft_direction(N, up=up),
        "galvo_origin_point": galvo_origin,
        "galvo_rotation": galvo_frame,
        "scale_factor": scale,
        "triangulate_stripe": lambda q, U, K, dist, Tc, Tg, a, u0: triangulate_galvo(
            cam(K, dist), q, np.asarray(U, float), pose(Tc), pose(Tg), volts_per_deg=a, u0=u0
        ),
        "fit_ball": ball,
    }


def yours_or_library(
    mine: Callable[..., Any], library: Callable[..., Any] | None = None
) -> Callable[..., Any]:
    """Wrap ``mine`` so that, while it is not written yet, ``library`` answers instead.

    ``library`` defaults to the library's implementation of the exercise named like
    ``mine`` (``labkit.stripes``, ``labkit.calib.galvo``, ``labkit.calib.surfaces``).

    The first call that meets ``NotImplementedError`` prints one line saying so; later
    calls use the library silently. Errors of a written function are not hidden.

    Examples
    --------
    >>> def mine(x):
    ...     raise NotImplementedError
    >>> f = yours_or_library(mine, lambda x: 2 * x)
    >>> f(3)
    `mine` is not written yet: the library's version answers here, so the notebook runs on.
    6
    >>> f(4)
    8
    """
    told = [False]
    name = getattr(mine, "__name__", "your function")
    fallback = _library_versions()[name] if library is None else library

    def call(*args: Any, **kwargs: Any) -> Any:
        try:
            return mine(*args, **kwargs)
        except NotImplementedError:
            if not told[0]:
                print(
                    f"`{name}` is not written yet: the library's version answers here, so "
                    "the notebook runs on."
                )
                told[0] = True
            return fallback(*args, **kwargs)

    call.__name__ = name
    return call
