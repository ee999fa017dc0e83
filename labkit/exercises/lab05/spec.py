"""Lab 05 (galvanometric laser scanner): the graded exercises, their cases and mistake catalogues.

Nine functions along the calibration of Yang et al. (2018): the stripe's grey-level
barycentre, pixels back-projected onto the stage's plane, the total-least-squares laser
plane, the shaft direction, the galvo origin, the galvo frame, the scale factor with its
uncertainty, the triangulation of a stripe pixel and the geometric sphere fit. The
references are the library's (:mod:`labkit.stripes`, :mod:`labkit.calib.galvo`,
:mod:`labkit.calib.surfaces`); each exercise's comparison names the catalogued mistake
an answer matches (:mod:`labkit.exercises.lab05.mistakes`).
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
from labkit.calib.surfaces import fit_plane, fit_sphere, fit_sphere_algebraic
from labkit.exercises.lab05.mistakes import Mistake, diagnosing
from labkit.exercises.lab05.scene import (
    make_camera_arrays,
    make_laser_normals,
    make_plane_points,
    make_pose_matrix,
    make_stripe_image,
)
from labkit.geometry import RigidTransform
from labkit.labformat import Case, Exercise, Lab, Outcome, compare_outputs
from labkit.models import PinholeCamera
from labkit.stripes import stripe_centres
from labkit.synthetic.galvo import SEED_VOLTS, make_galvo_bench

__all__ = [
    "LAB",
    "MISTAKES",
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


# ------------------------------------------------------------------------- mistakes
def _rows_barycentre(image: Any, background: float, h: int, *, variant: str) -> Any:
    img = np.asarray(image, float)
    out = []
    for v, row in enumerate(img):
        j = int(np.argmax(row))
        if row[j] <= background:
            continue
        if variant == "argmax":
            out.append((float(j), float(v)))
            continue
        if variant == "whole_row":
            lo, hi = 0, row.size
        elif variant == "half_open":
            lo, hi = max(j - h, 0), min(j + h, row.size)
        else:
            lo, hi = max(j - h, 0), min(j + h + 1, row.size)
        w = row[lo:hi] - (0.0 if variant == "no_background" else background)
        if variant != "no_clip":
            w = np.maximum(w, 0.0)
        if variant == "no_background":
            w = row[lo:hi]
        u = float(np.sum(np.arange(lo, hi) * w) / np.sum(w))
        out.append((v, u) if variant == "swapped" else (u, float(v)))
    return np.array(out, dtype=float).reshape(-1, 2)


def _ray_plane(C: Any, w: Any, z: float) -> Any:
    lam = (z - C[2]) / w[:, 2]
    return C + lam[:, None] * w


def _to_plane(pixels: Any, K: Any, dist: Any, T: Any, z_w: float, *, variant: str) -> Any:
    import cv2

    q = np.asarray(pixels, float)
    Km = np.asarray(K, float)
    Tm = np.asarray(T, float)
    R, t = Tm[:3, :3], Tm[:3, 3]
    if variant == "no_undistortion":
        x = (q - Km[:2, 2]) / np.diag(Km)[:2]
    elif variant == "five_iterations":
        x = cv2.undistortPoints(q.reshape(-1, 1, 2), Km, np.asarray(dist, float)).reshape(-1, 2)
    else:
        x = _camera(K, dist).unproject(q)
        x = x[:, :2] / x[:, 2:]
    v = np.column_stack([x, np.ones(len(x))])
    if variant == "R_not_transposed":
        w, C = v @ R.T, -R.T @ t
    elif variant == "centre_is_t":
        w, C = v @ R, t
    else:
        w, C = v @ R, -R.T @ t
    if variant == "camera_z":
        return (z_w / v[:, 2:]) * v
    return _ray_plane(C, w, z_w)


def _plane(points: Any, *, variant: str) -> Any:
    P = np.asarray(points, float)
    if variant == "ols_z":
        A = np.column_stack([P[:, 0], P[:, 1], np.ones(len(P))])
        (a, b, c), *_ = np.linalg.lstsq(A, P[:, 2], rcond=None)
        n = np.array([-a, -b, 1.0])
        s = np.linalg.norm(n)
        return n / s, float(c / s)
    if variant == "not_centred":
        _, _, Vt = np.linalg.svd(P)
        n = Vt[-1]
        return n, float(n @ P.mean(axis=0))
    c = P.mean(axis=0)
    _, _, Vt = np.linalg.svd(P - c)
    n = Vt[0] if variant == "largest" else Vt[-1]
    d = float(n @ c)
    return (n, -d) if variant == "seed_D" else (n, d)


def _shaft(normals: Any, up: Any, *, variant: str) -> Any:
    N = np.asarray(normals, float)
    u = np.asarray(up, float)
    if variant == "cross_first_two":
        y = np.cross(N[0], N[1])
        y /= np.linalg.norm(y)
    else:
        Nn = N / np.linalg.norm(N, axis=1, keepdims=True)
        _, _, Vt = np.linalg.svd(Nn, full_matrices=True)
        y = Vt[0] if variant == "largest" else Vt[-1]
    if variant == "no_sign":
        return y
    return y if y @ u > 0 else -y


def _origin(normals: Any, offsets: Any, *, variant: str) -> Any:
    N, d = np.asarray(normals, float), np.asarray(offsets, float)
    if variant == "seed_D":
        d = -d
    if variant in ("unconstrained", "set_y_zero"):
        p, *_ = np.linalg.lstsq(N, d, rcond=None)
        if variant == "set_y_zero":
            p = p.copy()
            p[1] = 0.0
        return p
    if variant == "first_two":
        N, d = N[:2], d[:2]
    (x, z), *_ = np.linalg.lstsq(N[:, [0, 2]], d, rcond=None)
    return np.array([x, 0.0, z])


def _rotation(n_first: Any, n_shaft: Any, *, variant: str) -> Any:
    y = np.asarray(n_shaft, float)
    y = y / np.linalg.norm(y)
    x = np.asarray(n_first, float)
    if variant != "raw":
        x = x - (x @ y) * y
        if variant != "not_normalised":
            x = x / np.linalg.norm(x)
    else:
        x = x / np.linalg.norm(x)
    z = np.cross(y, x) if variant == "left_handed" else np.cross(x, y)
    R = np.column_stack([x, y, z])
    return R.T if variant == "rows" else R


def _scale(volts: Any, normals: Any, R: Any, *, variant: str) -> Any:
    U = np.asarray(volts, float)
    N = np.asarray(normals, float)
    Rm = np.asarray(R, float)
    if variant == "arccos":
        c = N @ N[0] / (np.linalg.norm(N, axis=1) * np.linalg.norm(N[0]))
        th = np.degrees(np.arccos(np.clip(c, -1.0, 1.0)))
    else:
        loc = N @ Rm
        th = np.arctan2(loc[:, 2], loc[:, 0])
        if variant != "radians":
            th = np.degrees(th)
    m = U.size
    if variant == "through_origin":
        x, y = U - U[0], th - th[0]
        s = float(x @ y / (x @ x))
        r = y - s * x
        sig_s = np.sqrt(r @ r / (m - 1) / (x @ x))
        return 1 / s, sig_s / s**2
    if variant == "u_on_theta":
        a, _ = np.polyfit(th, U, 1)
        r = U - np.polyval(np.polyfit(th, U, 1), th)
        sig = np.sqrt(r @ r / (m - 2) / np.sum((th - th.mean()) ** 2))
        return float(a), float(sig)
    X = U - U.mean()
    s = float(X @ (th - th.mean()) / (X @ X))
    r = th - th.mean() - s * X
    dof = m if variant == "sigma_m" else m - 2
    sig_s = float(np.sqrt(r @ r / dof / (X @ X)))
    if variant == "slope":
        return s, sig_s
    return 1 / s, sig_s / s**2


def _triangulate(
    pixels: Any,
    volts: Any,
    K: Any,
    dist: Any,
    T_cw: Any,
    T_wg: Any,
    a: float,
    u0: float,
    *,
    variant: str,
) -> Any:
    q = np.asarray(pixels, float)
    U = np.asarray(volts, float)
    Tc, Tg = np.asarray(T_cw, float), np.asarray(T_wg, float)
    R, t = Tc[:3, :3], Tc[:3, 3]
    R2, O = Tg[:3, :3], Tg[:3, 3]
    if variant == "no_undistortion":
        Km = np.asarray(K, float)
        x = (q - Km[:2, 2]) / np.diag(Km)[:2]
        v = np.column_stack([x, np.ones(len(x))])
    else:
        v = _camera(K, dist).unproject(q)
    if variant == "times_a":
        th = np.radians(a * (U - u0))
    elif variant == "radians":
        th = (U - u0) / a
    else:
        th = np.radians((U - u0) / a)
    sgn = -1.0 if variant == "sin_sign" else 1.0
    n = np.column_stack([np.cos(th), np.zeros_like(th), sgn * np.sin(th)]) @ R2.T
    w = v @ R
    C = -R.T @ t
    lam = np.sum(n * (O - C), axis=1) / np.sum(n * w, axis=1)
    p = C + lam[:, None] * w
    return p if variant == "world_frame" else (p - O) @ R2


def _ball(points: Any, *, variant: str) -> Any:
    P = np.asarray(points, float)
    if variant == "algebraic":
        return fit_sphere_algebraic(P)
    if variant == "centroid":
        c = P.mean(axis=0)
        return c, float(np.mean(np.linalg.norm(P - c, axis=1)))
    c, _ = fit_sphere_algebraic(P)
    return c, float(np.mean(np.linalg.norm(P - c, axis=1)))


def _m(name: str, message: str, fn: Any, **kw: Any) -> Mistake:
    return Mistake(name, message, lambda *a: fn(*a, **kw))


#: Exercise name -> its catalogued mistakes.
MISTAKES: dict[str, tuple[Mistake, ...]] = {
    "stripe_barycentre": (
        _m(
            "no_background",
            "weighting the raw grey levels: the target's light pulls the "
            "centre (subtract the background and clip at 0)",
            _rows_barycentre,
            variant="no_background",
        ),
        _m(
            "argmax",
            "the brightest pixel only: whole pixels, no sub-pixel centre",
            _rows_barycentre,
            variant="argmax",
        ),
        _m(
            "whole_row",
            "a window over the whole row: everything bright in the row is averaged in",
            _rows_barycentre,
            variant="whole_row",
        ),
        _m(
            "no_clip",
            "negative weights: pixels below the background must count 0, not less",
            _rows_barycentre,
            variant="no_clip",
        ),
        _m(
            "half_open",
            "a window one column short on the right (j - h .. j + h - 1)",
            _rows_barycentre,
            variant="half_open",
        ),
        _m("swapped", "(v, u) instead of (u, v) in the rows", _rows_barycentre, variant="swapped"),
    ),
    "pixels_to_plane": (
        _m(
            "no_undistortion",
            "K^-1 without undoing the lens distortion",
            _to_plane,
            variant="no_undistortion",
        ),
        _m(
            "five_iterations",
            "cv2.undistortPoints with its default 5 iterations: not converged far from the centre",
            _to_plane,
            variant="five_iterations",
        ),
        _m(
            "R_not_transposed",
            "rotating the ray with R instead of R^T (camera -> world is the inverse)",
            _to_plane,
            variant="R_not_transposed",
        ),
        _m(
            "centre_is_t",
            "taking t as the camera centre (it is -R^T t)",
            _to_plane,
            variant="centre_is_t",
        ),
        _m(
            "camera_z",
            "intersecting with Z_C = z_w, a plane of the camera frame",
            _to_plane,
            variant="camera_z",
        ),
    ),
    "fit_laser_plane": (
        _m(
            "ols_z",
            "regressing z = a x + b y + c: vertical distances, wrong for steep "
            "planes (use the SVD of the centred points)",
            _plane,
            variant="ols_z",
        ),
        _m(
            "not_centred",
            "the SVD of the points without subtracting their centroid",
            _plane,
            variant="not_centred",
        ),
        _m(
            "largest",
            "the singular vector of the LARGEST singular value (that is a direction in the plane)",
            _plane,
            variant="largest",
        ),
        _m(
            "seed_D",
            "returning the seed's D of A x + B y + C z + D = 0 (d = -D)",
            _plane,
            variant="seed_D",
        ),
    ),
    "shaft_axis": (
        _m(
            "cross_first_two",
            "n_1 x n_2 from the first two planes only: right without "
            "noise, but it ignores the other planes",
            _shaft,
            variant="cross_first_two",
        ),
        _m(
            "largest",
            "the singular vector of the largest singular value",
            _shaft,
            variant="largest",
        ),
        _m("no_sign", "an unsigned axis: flip it so that n_y . up > 0", _shaft, variant="no_sign"),
    ),
    "galvo_origin_point": (
        _m(
            "unconstrained",
            "a least-squares point with free Y_W (any point of the shaft), not the one on Y_W = 0",
            _origin,
            variant="unconstrained",
        ),
        _m(
            "set_y_zero",
            "solving for a 3-D point and then setting y = 0 (slide along the "
            "shaft instead, or solve for x and z only)",
            _origin,
            variant="set_y_zero",
        ),
        _m("seed_D", "the seed's D instead of d (n . p = d = -D)", _origin, variant="seed_D"),
        _m("first_two", "the first two planes only", _origin, variant="first_two"),
    ),
    "galvo_rotation": (
        _m(
            "raw",
            "X_G = n_1 without removing its component along the shaft: not a rotation",
            _rotation,
            variant="raw",
        ),
        _m(
            "not_normalised",
            "X_G made perpendicular but not normalised",
            _rotation,
            variant="not_normalised",
        ),
        _m(
            "left_handed",
            "Z_G = Y_G x X_G: a left-handed frame (det -1)",
            _rotation,
            variant="left_handed",
        ),
        _m(
            "rows",
            "the axes as rows: R_2 holds X_G, Y_G, Z_G as columns",
            _rotation,
            variant="rows",
        ),
    ),
    "scale_factor": (
        _m(
            "arccos",
            "the seed's arccos(n_1 . n_i): no sign (and inaccurate near 0)",
            _scale,
            variant="arccos",
        ),
        _m("radians", "the angles in radians: a comes out in V/rad", _scale, variant="radians"),
        _m(
            "slope",
            "the slope in deg/V (Eq. 9's a); the scale factor is its inverse, V/deg",
            _scale,
            variant="slope",
        ),
        _m(
            "through_origin",
            "a line forced through the first plane's angle (keep the intercept free)",
            _scale,
            variant="through_origin",
        ),
        _m(
            "u_on_theta",
            "regressing U on theta: the noise is in the angles",
            _scale,
            variant="u_on_theta",
        ),
        _m("sigma_m", "dividing the squared residuals by m, not m - 2", _scale, variant="sigma_m"),
    ),
    "triangulate_stripe": (
        _m(
            "times_a",
            "theta = a (U - U0), Eq. 9 as printed; a is in V/deg: theta = (U - U0) / a",
            _triangulate,
            variant="times_a",
        ),
        _m(
            "radians",
            "theta = (U - U0) / a used as radians (it is in degrees)",
            _triangulate,
            variant="radians",
        ),
        _m(
            "sin_sign",
            "the plane X cos(theta) - Z sin(theta) = 0 (the sign of sin)",
            _triangulate,
            variant="sin_sign",
        ),
        _m(
            "world_frame",
            "world coordinates; the galvo frame is R2^T (p - O_G)",
            _triangulate,
            variant="world_frame",
        ),
        _m(
            "no_undistortion",
            "rays without undoing the lens distortion",
            _triangulate,
            variant="no_undistortion",
        ),
    ),
    "fit_ball": (
        _m(
            "algebraic",
            "the algebraic (linear) fit only: biased on a noisy cap; refine "
            "the geometric distances",
            _ball,
            variant="algebraic",
        ),
        _m(
            "centroid",
            "the centroid of the points as the centre (a cap's centroid is not the ball's centre)",
            _ball,
            variant="centroid",
        ),
        _m(
            "mean_radius",
            "the algebraic centre with the mean distance as radius",
            _ball,
            variant="mean_radius",
        ),
    ),
}


def _judge(name: str, rtol: float, atol: float, compare: Any = None) -> Any:
    return diagnosing(
        compare, MISTAKES[name], rtol=rtol, atol=atol, sign_free=name == "fit_laser_plane"
    )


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
        hint = "" if abs(norm - 1) < 1e-6 else f" (|n| = {norm:.6g}: normalise it)"
        return Outcome(False, out.message + hint + " (n and -n with -d are both accepted)")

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
    )


def _stripe_hidden(rng: np.random.Generator) -> Sequence[Case]:
    cases = []
    for noise, h in ((0.0, 4), (2.0, 6), (4.0, 7)):
        img, _ = make_stripe_image(
            rng, sigma=float(rng.uniform(1.0, 2.2)), noise=noise, glints=int(rng.integers(0, 3))
        )
        cases.append(Case(args=(img, float(rng.uniform(68, 90)), h)))
    img, _ = make_stripe_image(rng, shape=(10, 12), sigma=1.2)  # window clipped at the edges
    cases.append(Case(args=(img, 70.0, 8)))
    wide, _ = make_stripe_image(rng, sigma=float(rng.uniform(1.8, 2.6)), two_tone=False)
    cases.append(Case(args=(wide, 25.0, 2)))
    return cases


def _plane_args(rng: np.random.Generator, n: int, *, strong: bool = False) -> tuple[Any, ...]:
    K, dist = make_camera_arrays(rng, strong=strong)
    T = make_pose_matrix(rng)
    q = np.column_stack([rng.uniform(5, 635, n), rng.uniform(5, 475, n)])
    return (q, K, dist, T, float(rng.uniform(-30, 30)))


def _to_plane_public() -> Sequence[Case]:
    bench = make_galvo_bench("seed")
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
        Case(args=_plane_args(rng, int(rng.integers(5, 60)), strong=s)) for s in (False, True, True)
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
        Case(args=(make_plane_points(rng, int(rng.integers(20, 500)), noise=nz, steep=st),))
        for nz, st in ((0.0, True), (0.1, True), (0.05, False))
    ]


def _shaft_public() -> Sequence[Case]:
    rng = np.random.default_rng(81)
    N, R, _ = make_laser_normals(rng, SEED_VOLTS)
    Nn, Rn, _ = make_laser_normals(rng, SEED_VOLTS, noise=2e-3)
    mixed = N * np.array([[1.0], [-2.0], [0.5], [1.0], [-1.0], [3.0]])
    up = Rn[:, 1] + 0.2 * rng.normal(size=3)
    return (
        Case(args=(N, R[:, 1]), label="6 exact normals, up = the shaft"),
        Case(args=(Nn, up), label="6 noisy normals, up = roughly the shaft"),
        Case(args=(mixed, -R[:, 1]), label="normals of mixed length and sign, shaft pointing down"),
    )


def _shaft_hidden(rng: np.random.Generator) -> Sequence[Case]:
    cases = []
    for noise in (0.0, 1e-3, 5e-3):
        U = np.sort(rng.uniform(-8, 8, int(rng.integers(4, 12))))
        N, R, _ = make_laser_normals(rng, U, noise=noise)
        cases.append(Case(args=(N, R[:, 1] + 0.3 * rng.normal(size=3))))
    return cases


def _origin_args(rng: np.random.Generator, U: Any, noise: float) -> tuple[Any, ...]:
    N, R, o = make_laser_normals(rng, U, noise=noise)
    P = o + rng.uniform(-50, 50) * R[:, 1]  # any point of the shaft
    return (N, N @ P + noise * 100 * rng.normal(size=len(U)))


def _origin_public() -> Sequence[Case]:
    rng = np.random.default_rng(91)
    return (
        Case(
            args=_origin_args(rng, SEED_VOLTS, 0.0), label="6 exact planes through a tilted shaft"
        ),
        Case(args=_origin_args(rng, SEED_VOLTS, 1e-3), label="6 noisy planes"),
    )


def _origin_hidden(rng: np.random.Generator) -> Sequence[Case]:
    return [
        Case(args=_origin_args(rng, np.linspace(-8, 8, int(rng.integers(3, 12))), nz))
        for nz in (0.0, 5e-4, 2e-3)
    ]


def _rotation_public() -> Sequence[Case]:
    rng = np.random.default_rng(101)
    N, R, _ = make_laser_normals(rng, SEED_VOLTS)
    skew = N[0] + 0.02 * R[:, 1]
    return (
        Case(args=(N[0], R[:, 1]), label="exact, perpendicular axes"),
        Case(args=(skew, 2.0 * R[:, 1]), label="n_1 not perpendicular to the shaft, |n_y| = 2"),
    )


def _rotation_hidden(rng: np.random.Generator) -> Sequence[Case]:
    cases = []
    for noise in (0.0, 0.01, 0.05):
        N, R, _ = make_laser_normals(rng, SEED_VOLTS)
        cases.append(Case(args=(N[0] + noise * rng.normal(size=3), R[:, 1])))
    return cases


def _scale_args(rng: np.random.Generator, U: Any, noise: float, a: float) -> tuple[Any, ...]:
    U = np.asarray(U, float)
    N, R, _ = make_laser_normals(rng, U, volts_per_deg=a, u0=float(U[0]), noise=noise)
    return (U, N, R)


def _scale_public() -> Sequence[Case]:
    rng = np.random.default_rng(111)
    zigzag = np.array([0.0, -2.0, 2.0, -4.0, 4.0, -6.0, 6.0])
    return (
        Case(args=_scale_args(rng, SEED_VOLTS, 0.0, 0.958), label="the seed's 6 exact planes"),
        Case(
            args=_scale_args(rng, zigzag, 0.0, 0.958), label="7 planes scanned 0, -2, 2, -4 ... V"
        ),
        Case(args=_scale_args(rng, SEED_VOLTS, 1e-3, 0.958), label="6 noisy planes"),
    )


def _scale_hidden(rng: np.random.Generator) -> Sequence[Case]:
    cases = []
    for noise in (0.0, 5e-4, 2e-3):
        U = rng.permutation(np.linspace(-8, 8, int(rng.integers(4, 10))))
        cases.append(Case(args=_scale_args(rng, U, noise, float(rng.uniform(0.4, 1.1)))))
    return cases


def _tri_args(rng: np.random.Generator, n_volts: int, *, seed_bench: bool = False) -> Any:
    if seed_bench:
        bench = make_galvo_bench("seed")
    else:
        bench = make_galvo_bench(
            "seed",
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
            args=_tri_args(np.random.default_rng(121), 4, seed_bench=True),
            label="stripe pixels of 4 voltages on the seed bench",
        ),
        Case(args=_tri_args(np.random.default_rng(122), 6), label="another bench, 6 voltages"),
    )


def _tri_hidden(rng: np.random.Generator) -> Sequence[Case]:
    return [Case(args=_tri_args(rng, int(rng.integers(2, 9)))) for _ in range(3)]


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
        Case(args=(_cap(rng, int(rng.integers(30, 600)), float(rng.uniform(40, 85)), nz),))
        for nz in (0.0, 0.02, 0.1)
    ]


# ------------------------------------------------------------------------- LAB
def _ex(name: str, rtol: float, atol: float, compare: Any = None, **kw: Any) -> Exercise:
    return Exercise(
        name=name, rtol=rtol, atol=atol, compare=_judge(name, rtol, atol, compare), **kw
    )


LAB = Lab(
    number="05",
    name="galvo_scanner",
    title="Calibrating a galvanometric laser scanner",
    exercises=(
        _ex(
            "stripe_barycentre",
            1e-9,
            1e-9,
            title="Sub-pixel stripe centres: the grey-level barycentre",
            points=2.0,
            reference=stripe_barycentre_reference,
            public_cases=_stripe_public,
            hidden_cases=_stripe_hidden,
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
        ),
        _ex(
            "pixels_to_plane",
            1e-9,
            1e-6,
            title="Back-project pixels onto the target plane Z_W = z",
            points=2.0,
            reference=pixels_to_plane_reference,
            public_cases=_to_plane_public,
            hidden_cases=_to_plane_hidden,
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
        ),
        _ex(
            "fit_laser_plane",
            1e-8,
            1e-8,
            compare=_plane_compare(1e-8, 1e-8),
            title="The laser plane through stripe points: total least squares",
            points=2.0,
            reference=fit_laser_plane_reference,
            public_cases=_fit_plane_public,
            hidden_cases=_fit_plane_hidden,
            hints=(
                "Centre the points: c = points.mean(axis=0).",
                "The normal is the right singular vector of points - c with the smallest "
                "singular value: U, S, Vt = np.linalg.svd(points - c); n = Vt[-1].",
                "d = n @ c; return (n, float(d)). Either sign of (n, d) is accepted.",
            ),
            banned=("labkit.calib.surfaces.fit_plane",),
            why="The paper's Eq. 13: one plane per voltage, fitted to stripes from several "
            "stage positions.",
        ),
        _ex(
            "shaft_axis",
            1e-9,
            1e-9,
            title="The galvo shaft: perpendicular to every laser plane's normal",
            points=2.0,
            reference=shaft_axis_reference,
            public_cases=_shaft_public,
            hidden_cases=_shaft_hidden,
            hints=(
                "Normalise the rows first (they may have any length and sign).",
                "Minimise sum (n_y . n_i)^2 with |n_y| = 1: the right singular vector with the "
                "smallest singular value of the stacked normals (np.linalg.svd(N)[2][-1]).",
                "Return n_y if n_y @ up > 0 else -n_y.",
            ),
            banned=("labkit.calib.galvo.shaft_direction",),
            why="Eq. 16: all laser planes share the shaft, so its direction is the one "
            "direction every normal is perpendicular to.",
        ),
        _ex(
            "galvo_origin_point",
            1e-9,
            1e-6,
            title="The galvo origin: where the shaft crosses Y_W = 0",
            points=2.0,
            reference=galvo_origin_point_reference,
            public_cases=_origin_public,
            hidden_cases=_origin_hidden,
            hints=(
                "O_G = (x, 0, z): each plane gives one equation n_x x + n_z z = d.",
                "Solve the (m, 2) least-squares problem: (x, z) = np.linalg.lstsq(N[:, [0, 2]], "
                "d, rcond=None)[0].",
                "Return np.array([x, 0.0, z]).",
            ),
            banned=("labkit.calib.galvo.galvo_origin",),
            why="Eqs. 17-18: the origin of the galvo frame, T_2, is a point of the shaft.",
        ),
        _ex(
            "galvo_rotation",
            1e-9,
            1e-9,
            title="The galvo frame R_2 = [X_G Y_G Z_G], made orthonormal",
            points=2.0,
            reference=galvo_rotation_reference,
            public_cases=_rotation_public,
            hidden_cases=_rotation_hidden,
            hints=(
                "Y_G = n_shaft / |n_shaft|.",
                "X_G: remove n_first's component along Y_G, x = n_first - (n_first @ y) y, "
                "then normalise.",
                "Z_G = np.cross(X_G, Y_G); return np.column_stack([X_G, Y_G, Z_G]).",
            ),
            banned=("labkit.calib.galvo.galvo_frame", "labkit.geometry.nearest_rotation"),
            why="Eq. 19 sets X_G = n_1, which is not perpendicular to the fitted shaft once "
            "there is noise: the frame must be made a rotation.",
        ),
        _ex(
            "scale_factor",
            1e-8,
            1e-10,
            title="The scale factor a (V/deg) and its 1 sigma, from signed plane angles",
            points=3.0,
            reference=scale_factor_reference,
            public_cases=_scale_public,
            hidden_cases=_scale_hidden,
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
        ),
        _ex(
            "triangulate_stripe",
            1e-9,
            1e-6,
            title="Triangulate stripe pixels: camera ray meets the laser plane at U",
            points=3.0,
            reference=triangulate_stripe_reference,
            public_cases=_tri_public,
            hidden_cases=_tri_hidden,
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
        ),
        _ex(
            "fit_ball",
            1e-8,
            1e-8,
            title="Fit the standard ball: algebraic start, geometric refinement",
            points=3.0,
            reference=fit_ball_reference,
            public_cases=_ball_public,
            hidden_cases=_ball_hidden,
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
            why="The seed checks its calibration by the diameter of a standard ball; a "
            "biased fit would blame the scanner for the fit's error.",
        ),
    ),
)
