"""Lab 05's mistake catalogue: the wrong implementations students really write, as code.

One function per mistake, named ``<exercise>__<mistake>``, with the exercise's signature.
Each is self-contained (NumPy as ``np`` and imports inside its body, nothing else of this
module): ``tests/test_mistakes.py`` pastes its source into the master notebook, renamed to
the exercise, to check that the grader takes points off and that its feedback names the
mistake. What the feedback must name, and the sentence that explains each mistake, are in
:mod:`.spec` (``Exercise(mistakes=...)``).
"""

# ruff: noqa: D401, D403 - each docstring says what the wrong implementation does

from __future__ import annotations

import numpy as np

# ------------------------------------------------------------------- stripe_barycentre


def stripe_barycentre__no_background(image, background, half_window):
    """Weight the raw grey levels: the target's own light pulls the centre."""
    img = np.asarray(image, dtype=float)
    h = int(half_window)
    out = []
    for v, row in enumerate(img):
        j = int(np.argmax(row))
        if row[j] <= background:
            continue
        lo, hi = max(j - h, 0), min(j + h + 1, row.size)
        w = row[lo:hi]
        out.append((float(np.sum(np.arange(lo, hi) * w) / np.sum(w)), float(v)))
    return np.array(out, dtype=float).reshape(-1, 2)


def stripe_barycentre__argmax(image, background, half_window):
    """The brightest pixel's column: whole pixels, no sub-pixel centre."""
    img = np.asarray(image, dtype=float)
    out = []
    for v, row in enumerate(img):
        j = int(np.argmax(row))
        if row[j] > background:
            out.append((float(j), float(v)))
    return np.array(out, dtype=float).reshape(-1, 2)


def stripe_barycentre__whole_row(image, background, half_window):
    """No window: every bright pixel of the row is averaged in (reflections too)."""
    img = np.asarray(image, dtype=float)
    out = []
    for v, row in enumerate(img):
        j = int(np.argmax(row))
        if row[j] <= background:
            continue
        w = np.maximum(row - background, 0.0)
        out.append((float(np.sum(np.arange(row.size) * w) / np.sum(w)), float(v)))
    return np.array(out, dtype=float).reshape(-1, 2)


def stripe_barycentre__no_clip(image, background, half_window):
    """Subtract the background without clipping at 0: dark pixels weigh negatively."""
    img = np.asarray(image, dtype=float)
    h = int(half_window)
    out = []
    for v, row in enumerate(img):
        j = int(np.argmax(row))
        if row[j] <= background:
            continue
        lo, hi = max(j - h, 0), min(j + h + 1, row.size)
        w = row[lo:hi] - background
        out.append((float(np.sum(np.arange(lo, hi) * w) / np.sum(w)), float(v)))
    return np.array(out, dtype=float).reshape(-1, 2)


def stripe_barycentre__half_open(image, background, half_window):
    """A window one column short on the right: ``row[j - h : j + h]``."""
    img = np.asarray(image, dtype=float)
    h = int(half_window)
    out = []
    for v, row in enumerate(img):
        j = int(np.argmax(row))
        if row[j] <= background:
            continue
        lo, hi = max(j - h, 0), min(j + h, row.size)
        w = np.maximum(row[lo:hi] - background, 0.0)
        out.append((float(np.sum(np.arange(lo, hi) * w) / np.sum(w)), float(v)))
    return np.array(out, dtype=float).reshape(-1, 2)


def stripe_barycentre__swapped(image, background, half_window):
    """Rows of (v, u) instead of (u, v)."""
    img = np.asarray(image, dtype=float)
    h = int(half_window)
    out = []
    for v, row in enumerate(img):
        j = int(np.argmax(row))
        if row[j] <= background:
            continue
        lo, hi = max(j - h, 0), min(j + h + 1, row.size)
        w = np.maximum(row[lo:hi] - background, 0.0)
        out.append((float(v), float(np.sum(np.arange(lo, hi) * w) / np.sum(w))))
    return np.array(out, dtype=float).reshape(-1, 2)


def stripe_barycentre__no_border_clip(image, background, half_window):
    """The window ``row[j - h : j + h + 1]`` not clipped at the image border."""
    img = np.asarray(image, dtype=float)
    h = int(half_window)
    out = []
    for v, row in enumerate(img):
        j = int(np.argmax(row))
        if row[j] <= background:
            continue
        w = np.maximum(row[j - h : j + h + 1] - background, 0.0)
        k = np.arange(j - h, j - h + w.size)
        out.append((float(np.sum(k * w) / np.sum(w)), float(v)))
    return np.array(out, dtype=float).reshape(-1, 2)


def stripe_barycentre__half_pixel(image, background, half_window):
    """Columns counted from the pixel's left edge: every u is 0.5 px too large."""
    img = np.asarray(image, dtype=float)
    h = int(half_window)
    out = []
    for v, row in enumerate(img):
        j = int(np.argmax(row))
        if row[j] <= background:
            continue
        lo, hi = max(j - h, 0), min(j + h + 1, row.size)
        w = np.maximum(row[lo:hi] - background, 0.0)
        out.append((float(np.sum((np.arange(lo, hi) + 0.5) * w) / np.sum(w)), float(v)))
    return np.array(out, dtype=float).reshape(-1, 2)


def stripe_barycentre__in_place(image, background, half_window):
    """Subtract the background from the caller's image in place."""
    image -= np.minimum(image, background).astype(image.dtype)
    h = int(half_window)
    out = []
    for v, row in enumerate(image.astype(float)):
        j = int(np.argmax(row))
        if row[j] <= 0:
            continue
        lo, hi = max(j - h, 0), min(j + h + 1, row.size)
        w = row[lo:hi]
        out.append((float(np.sum(np.arange(lo, hi) * w) / np.sum(w)), float(v)))
    return np.array(out, dtype=float).reshape(-1, 2)


# --------------------------------------------------------------------- pixels_to_plane


def pixels_to_plane__no_undistortion(pixels, K, dist, T_cam_world, z_w):
    """Rays from K^-1 alone: the lens distortion is not undone."""
    q = np.asarray(pixels, dtype=float)
    K = np.asarray(K, dtype=float)
    T = np.asarray(T_cam_world, dtype=float)
    R, t = T[:3, :3], T[:3, 3]
    x = (q - K[:2, 2]) / np.diag(K)[:2]
    w = np.column_stack([x, np.ones(len(x))]) @ R
    C = -R.T @ t
    return C + ((z_w - C[2]) / w[:, 2])[:, None] * w


def pixels_to_plane__five_iterations(pixels, K, dist, T_cam_world, z_w):
    """``cv2.undistortPoints`` with its default 5 iterations: not converged near the corners."""
    import cv2

    q = np.asarray(pixels, dtype=float)
    T = np.asarray(T_cam_world, dtype=float)
    R, t = T[:3, :3], T[:3, 3]
    x = cv2.undistortPoints(
        q.reshape(-1, 1, 2), np.asarray(K, float), np.asarray(dist, float)
    ).reshape(-1, 2)
    w = np.column_stack([x, np.ones(len(x))]) @ R
    C = -R.T @ t
    return C + ((z_w - C[2]) / w[:, 2])[:, None] * w


def pixels_to_plane__R_not_transposed(pixels, K, dist, T_cam_world, z_w):
    """Ray directions turned by R (``rays @ R.T``) instead of R^T."""
    from labkit.models import PinholeCamera

    T = np.asarray(T_cam_world, dtype=float)
    R, t = T[:3, :3], T[:3, 3]
    w = PinholeCamera.from_K(K, dist_coeffs=dist).unproject(pixels) @ R.T
    C = -R.T @ t
    return C + ((z_w - C[2]) / w[:, 2])[:, None] * w


def pixels_to_plane__centre_is_t(pixels, K, dist, T_cam_world, z_w):
    """The camera centre taken as t."""
    from labkit.models import PinholeCamera

    T = np.asarray(T_cam_world, dtype=float)
    R, t = T[:3, :3], T[:3, 3]
    w = PinholeCamera.from_K(K, dist_coeffs=dist).unproject(pixels) @ R
    C = t
    return C + ((z_w - C[2]) / w[:, 2])[:, None] * w


def pixels_to_plane__centre_minus_t(pixels, K, dist, T_cam_world, z_w):
    """The camera centre taken as -t (the rotation forgotten)."""
    from labkit.models import PinholeCamera

    T = np.asarray(T_cam_world, dtype=float)
    R, t = T[:3, :3], T[:3, 3]
    w = PinholeCamera.from_K(K, dist_coeffs=dist).unproject(pixels) @ R
    C = -t
    return C + ((z_w - C[2]) / w[:, 2])[:, None] * w


def pixels_to_plane__centre_plus(pixels, K, dist, T_cam_world, z_w):
    """The camera centre taken as +R^T t (the sign forgotten)."""
    from labkit.models import PinholeCamera

    T = np.asarray(T_cam_world, dtype=float)
    R, t = T[:3, :3], T[:3, 3]
    w = PinholeCamera.from_K(K, dist_coeffs=dist).unproject(pixels) @ R
    C = R.T @ t
    return C + ((z_w - C[2]) / w[:, 2])[:, None] * w


def pixels_to_plane__camera_frame(pixels, K, dist, T_cam_world, z_w):
    """The right intersection, but returned in camera coordinates (R p + t)."""
    from labkit.models import PinholeCamera

    T = np.asarray(T_cam_world, dtype=float)
    R, t = T[:3, :3], T[:3, 3]
    w = PinholeCamera.from_K(K, dist_coeffs=dist).unproject(pixels) @ R
    C = -R.T @ t
    p = C + ((z_w - C[2]) / w[:, 2])[:, None] * w
    return p @ R.T + t


def pixels_to_plane__camera_z(pixels, K, dist, T_cam_world, z_w):
    """Intersect with Z_C = z_w, a plane of the camera frame, not of the world."""
    from labkit.models import PinholeCamera

    v = PinholeCamera.from_K(K, dist_coeffs=dist).unproject(pixels)
    return (z_w / v[:, 2:]) * v


# --------------------------------------------------------------------- fit_laser_plane


def fit_laser_plane__ols_z(points):
    """Regress z = a x + b y + c: vertical distances, hopeless for a steep plane."""
    P = np.asarray(points, dtype=float)
    A = np.column_stack([P[:, 0], P[:, 1], np.ones(len(P))])
    (a, b, c), *_ = np.linalg.lstsq(A, P[:, 2], rcond=None)
    n = np.array([-a, -b, 1.0])
    s = np.linalg.norm(n)
    return n / s, float(c / s)


def fit_laser_plane__not_centred(points):
    """The SVD of the points themselves, without subtracting their centroid."""
    P = np.asarray(points, dtype=float)
    n = np.linalg.svd(P)[2][-1]
    return n, float(n @ P.mean(axis=0))


def fit_laser_plane__largest(points):
    """The singular vector of the largest singular value: a direction in the plane."""
    P = np.asarray(points, dtype=float)
    c = P.mean(axis=0)
    n = np.linalg.svd(P - c)[2][0]
    return n, float(n @ c)


def fit_laser_plane__Vt_column(points):
    """``Vt[:, -1]``: a column of Vt (NumPy returns V transposed: its rows are the vectors)."""
    P = np.asarray(points, dtype=float)
    c = P.mean(axis=0)
    n = np.linalg.svd(P - c)[2][:, -1]
    return n, float(n @ c)


def fit_laser_plane__paper_D(points):
    """The paper's D of A x + B y + C z + D = 0 returned as d (d = -D)."""
    P = np.asarray(points, dtype=float)
    c = P.mean(axis=0)
    n = np.linalg.svd(P - c)[2][-1]
    return n, float(-(n @ c))


def fit_laser_plane__in_place(points):
    """Centre the caller's points in place."""
    c = points.mean(axis=0)
    points -= c
    n = np.linalg.svd(points)[2][-1]
    return n, float(n @ c)


def fit_laser_plane__negated(points):
    """(-n, -d): the same plane (accepted)."""
    P = np.asarray(points, dtype=float)
    c = P.mean(axis=0)
    n = np.linalg.svd(P - c)[2][-1]
    return -n, -float(n @ c)


# -------------------------------------------------------------------------- shaft_axis


def shaft_axis__cross_first_two(normals, up):
    """n_1 x n_2 of the first two planes: exact without noise, ignores the other planes."""
    N = np.asarray(normals, dtype=float)
    y = np.cross(N[0], N[1])
    y = y / np.linalg.norm(y)
    return y if y @ np.asarray(up, dtype=float) > 0 else -y


def shaft_axis__largest(normals, up):
    """The singular vector of the largest singular value."""
    N = np.asarray(normals, dtype=float)
    N = N / np.linalg.norm(N, axis=1, keepdims=True)
    y = np.linalg.svd(N)[2][0]
    return y if y @ np.asarray(up, dtype=float) > 0 else -y


def shaft_axis__no_sign(normals, up):
    """The right axis without choosing its sign."""
    N = np.asarray(normals, dtype=float)
    N = N / np.linalg.norm(N, axis=1, keepdims=True)
    return np.linalg.svd(N)[2][-1]


def shaft_axis__not_normalised(normals, up):
    """The SVD of the normals as given: longer normals weigh more."""
    N = np.asarray(normals, dtype=float)
    y = np.linalg.svd(N)[2][-1]
    return y if y @ np.asarray(up, dtype=float) > 0 else -y


def shaft_axis__in_place(normals, up):
    """Normalise the caller's normals in place."""
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    y = np.linalg.svd(normals)[2][-1]
    return y if y @ np.asarray(up, dtype=float) > 0 else -y


# ------------------------------------------------------------------ galvo_origin_point


def galvo_origin_point__unconstrained(normals, offsets):
    """The least-squares point of all planes with Y_W free (any point of the shaft)."""
    N, d = np.asarray(normals, dtype=float), np.asarray(offsets, dtype=float)
    return np.linalg.lstsq(N, d, rcond=None)[0]


def galvo_origin_point__set_y_zero(normals, offsets):
    """A 3-D least-squares point with its y then set to 0 (instead of sliding along the shaft)."""
    N, d = np.asarray(normals, dtype=float), np.asarray(offsets, dtype=float)
    p = np.linalg.lstsq(N, d, rcond=None)[0].copy()
    p[1] = 0.0
    return p


def galvo_origin_point__paper_D(normals, offsets):
    """The offsets used with the paper's sign, n . p + d = 0."""
    N, d = np.asarray(normals, dtype=float), np.asarray(offsets, dtype=float)
    (x, z), *_ = np.linalg.lstsq(N[:, [0, 2]], -d, rcond=None)
    return np.array([x, 0.0, z])


def galvo_origin_point__first_two(normals, offsets):
    """The first two planes only."""
    N, d = np.asarray(normals, dtype=float)[:2], np.asarray(offsets, dtype=float)[:2]
    (x, z), *_ = np.linalg.lstsq(N[:, [0, 2]], d, rcond=None)
    return np.array([x, 0.0, z])


def galvo_origin_point__columns_01(normals, offsets):
    """Columns [0, 1] (x, y) instead of [0, 2] (x, z)."""
    N, d = np.asarray(normals, dtype=float), np.asarray(offsets, dtype=float)
    (x, z), *_ = np.linalg.lstsq(N[:, [0, 1]], d, rcond=None)
    return np.array([x, 0.0, z])


def galvo_origin_point__two_values(normals, offsets):
    """(x, z) returned without the 0 in the middle."""
    N, d = np.asarray(normals, dtype=float), np.asarray(offsets, dtype=float)
    return np.linalg.lstsq(N[:, [0, 2]], d, rcond=None)[0]


# ---------------------------------------------------------------------- galvo_rotation


def galvo_rotation__raw(n_first, n_shaft):
    """X_G = n_1 without removing its component along the shaft: not a rotation."""
    y = np.asarray(n_shaft, dtype=float)
    y = y / np.linalg.norm(y)
    x = np.asarray(n_first, dtype=float)
    x = x / np.linalg.norm(x)
    return np.column_stack([x, y, np.cross(x, y)])


def galvo_rotation__not_normalised(n_first, n_shaft):
    """Gram-Schmidt without normalising X_G afterwards."""
    y = np.asarray(n_shaft, dtype=float)
    y = y / np.linalg.norm(y)
    x = np.asarray(n_first, dtype=float)
    x = x - (x @ y) * y
    return np.column_stack([x, y, np.cross(x, y)])


def galvo_rotation__shaft_not_normalised(n_first, n_shaft):
    """Y_G = n_shaft as given (its length is not 1)."""
    y = np.asarray(n_shaft, dtype=float)
    x = np.asarray(n_first, dtype=float)
    x = x - (x @ y) / (y @ y) * y
    x = x / np.linalg.norm(x)
    return np.column_stack([x, y, np.cross(x, y)])


def galvo_rotation__left_handed(n_first, n_shaft):
    """Z_G = Y_G x X_G: a left-handed frame (a reflection, det = -1)."""
    y = np.asarray(n_shaft, dtype=float)
    y = y / np.linalg.norm(y)
    x = np.asarray(n_first, dtype=float)
    x = x - (x @ y) * y
    x = x / np.linalg.norm(x)
    return np.column_stack([x, y, np.cross(y, x)])


def galvo_rotation__rows(n_first, n_shaft):
    """The axes as rows (np.array([x, y, z])) instead of columns."""
    y = np.asarray(n_shaft, dtype=float)
    y = y / np.linalg.norm(y)
    x = np.asarray(n_first, dtype=float)
    x = x - (x @ y) * y
    x = x / np.linalg.norm(x)
    return np.array([x, y, np.cross(x, y)])


# ------------------------------------------------------------------------ scale_factor


def scale_factor__arccos(volts, normals, R_world_galvo):
    """The paper's Eq. 20, theta = arccos(n_1 . n_i): no sign."""
    U = np.asarray(volts, dtype=float)
    N = np.asarray(normals, dtype=float)
    N = N / np.linalg.norm(N, axis=1, keepdims=True)
    th = np.degrees(np.arccos(np.clip(N @ N[0], -1.0, 1.0)))
    X = U - U.mean()
    s = float(X @ (th - th.mean()) / (X @ X))
    r = th - th.mean() - s * X
    sig_s = float(np.sqrt(r @ r / (U.size - 2) / (X @ X)))
    return 1.0 / s, sig_s / s**2


def scale_factor__radians(volts, normals, R_world_galvo):
    """Angles left in radians: a comes out in V/rad."""
    U = np.asarray(volts, dtype=float)
    loc = np.asarray(normals, dtype=float) @ np.asarray(R_world_galvo, dtype=float)
    th = np.arctan2(loc[:, 2], loc[:, 0])
    X = U - U.mean()
    s = float(X @ (th - th.mean()) / (X @ X))
    r = th - th.mean() - s * X
    sig_s = float(np.sqrt(r @ r / (U.size - 2) / (X @ X)))
    return 1.0 / s, sig_s / s**2


def scale_factor__slope(volts, normals, R_world_galvo):
    """The slope in deg/V returned (Eq. 9's a) instead of its inverse, V/deg."""
    U = np.asarray(volts, dtype=float)
    loc = np.asarray(normals, dtype=float) @ np.asarray(R_world_galvo, dtype=float)
    th = np.degrees(np.arctan2(loc[:, 2], loc[:, 0]))
    X = U - U.mean()
    s = float(X @ (th - th.mean()) / (X @ X))
    r = th - th.mean() - s * X
    return s, float(np.sqrt(r @ r / (U.size - 2) / (X @ X)))


def scale_factor__no_intercept(volts, normals, R_world_galvo):
    """The line theta = s U forced through the origin (no intercept)."""
    U = np.asarray(volts, dtype=float)
    loc = np.asarray(normals, dtype=float) @ np.asarray(R_world_galvo, dtype=float)
    th = np.degrees(np.arctan2(loc[:, 2], loc[:, 0]))
    s = float(U @ th / (U @ U))
    r = th - s * U
    sig_s = float(np.sqrt(r @ r / (U.size - 1) / (U @ U)))
    return 1.0 / s, sig_s / s**2


def scale_factor__u_on_theta(volts, normals, R_world_galvo):
    """U regressed on theta (the noise is in the angles, not in the voltages)."""
    U = np.asarray(volts, dtype=float)
    loc = np.asarray(normals, dtype=float) @ np.asarray(R_world_galvo, dtype=float)
    th = np.degrees(np.arctan2(loc[:, 2], loc[:, 0]))
    X = th - th.mean()
    a = float(X @ (U - U.mean()) / (X @ X))
    r = U - U.mean() - a * X
    return a, float(np.sqrt(r @ r / (U.size - 2) / (X @ X)))


def scale_factor__sigma_m(volts, normals, R_world_galvo):
    """Squared residuals divided by m instead of m - 2."""
    U = np.asarray(volts, dtype=float)
    loc = np.asarray(normals, dtype=float) @ np.asarray(R_world_galvo, dtype=float)
    th = np.degrees(np.arctan2(loc[:, 2], loc[:, 0]))
    X = U - U.mean()
    s = float(X @ (th - th.mean()) / (X @ X))
    r = th - th.mean() - s * X
    sig_s = float(np.sqrt(r @ r / U.size / (X @ X)))
    return 1.0 / s, sig_s / s**2


def scale_factor__sigma_of_slope(volts, normals, R_world_galvo):
    """sigma_a = sigma_s: the slope's 1 sigma returned as the scale factor's."""
    U = np.asarray(volts, dtype=float)
    loc = np.asarray(normals, dtype=float) @ np.asarray(R_world_galvo, dtype=float)
    th = np.degrees(np.arctan2(loc[:, 2], loc[:, 0]))
    X = U - U.mean()
    s = float(X @ (th - th.mean()) / (X @ X))
    r = th - th.mean() - s * X
    return 1.0 / s, float(np.sqrt(r @ r / (U.size - 2) / (X @ X)))


def scale_factor__R_transposed(volts, normals, R_world_galvo):
    """Normals taken into the galvo frame with ``normals @ R.T`` instead of ``@ R``."""
    U = np.asarray(volts, dtype=float)
    loc = np.asarray(normals, dtype=float) @ np.asarray(R_world_galvo, dtype=float).T
    th = np.degrees(np.arctan2(loc[:, 2], loc[:, 0]))
    X = U - U.mean()
    s = float(X @ (th - th.mean()) / (X @ X))
    r = th - th.mean() - s * X
    sig_s = float(np.sqrt(r @ r / (U.size - 2) / (X @ X)))
    return 1.0 / s, sig_s / s**2


# ------------------------------------------------------------------ triangulate_stripe


def triangulate_stripe__times_a(pixels, volts, K, dist, T_cam_world, T_world_galvo, a, u0):
    """theta = a (U - U0): Eq. 9 as printed, with a in V/deg."""
    from labkit.models import PinholeCamera

    Tc, Tg = np.asarray(T_cam_world, dtype=float), np.asarray(T_world_galvo, dtype=float)
    R, t, R2, O = Tc[:3, :3], Tc[:3, 3], Tg[:3, :3], Tg[:3, 3]
    th = np.radians(a * (np.asarray(volts, dtype=float) - u0))
    n = np.column_stack([np.cos(th), np.zeros_like(th), np.sin(th)]) @ R2.T
    w = PinholeCamera.from_K(K, dist_coeffs=dist).unproject(pixels) @ R
    C = -R.T @ t
    lam = np.sum(n * (O - C), axis=1) / np.sum(n * w, axis=1)
    return (C + lam[:, None] * w - O) @ R2


def triangulate_stripe__radians(pixels, volts, K, dist, T_cam_world, T_world_galvo, a, u0):
    """theta = (U - U0) / a used as radians (it is in degrees)."""
    from labkit.models import PinholeCamera

    Tc, Tg = np.asarray(T_cam_world, dtype=float), np.asarray(T_world_galvo, dtype=float)
    R, t, R2, O = Tc[:3, :3], Tc[:3, 3], Tg[:3, :3], Tg[:3, 3]
    th = (np.asarray(volts, dtype=float) - u0) / a
    n = np.column_stack([np.cos(th), np.zeros_like(th), np.sin(th)]) @ R2.T
    w = PinholeCamera.from_K(K, dist_coeffs=dist).unproject(pixels) @ R
    C = -R.T @ t
    lam = np.sum(n * (O - C), axis=1) / np.sum(n * w, axis=1)
    return (C + lam[:, None] * w - O) @ R2


def triangulate_stripe__sin_sign(pixels, volts, K, dist, T_cam_world, T_world_galvo, a, u0):
    """The plane normal (cos theta, 0, -sin theta): the sign of sin."""
    from labkit.models import PinholeCamera

    Tc, Tg = np.asarray(T_cam_world, dtype=float), np.asarray(T_world_galvo, dtype=float)
    R, t, R2, O = Tc[:3, :3], Tc[:3, 3], Tg[:3, :3], Tg[:3, 3]
    th = np.radians((np.asarray(volts, dtype=float) - u0) / a)
    n = np.column_stack([np.cos(th), np.zeros_like(th), -np.sin(th)]) @ R2.T
    w = PinholeCamera.from_K(K, dist_coeffs=dist).unproject(pixels) @ R
    C = -R.T @ t
    lam = np.sum(n * (O - C), axis=1) / np.sum(n * w, axis=1)
    return (C + lam[:, None] * w - O) @ R2


def triangulate_stripe__world_frame(pixels, volts, K, dist, T_cam_world, T_world_galvo, a, u0):
    """The points returned in world coordinates instead of the galvo frame."""
    from labkit.models import PinholeCamera

    Tc, Tg = np.asarray(T_cam_world, dtype=float), np.asarray(T_world_galvo, dtype=float)
    R, t, R2, O = Tc[:3, :3], Tc[:3, 3], Tg[:3, :3], Tg[:3, 3]
    th = np.radians((np.asarray(volts, dtype=float) - u0) / a)
    n = np.column_stack([np.cos(th), np.zeros_like(th), np.sin(th)]) @ R2.T
    w = PinholeCamera.from_K(K, dist_coeffs=dist).unproject(pixels) @ R
    C = -R.T @ t
    lam = np.sum(n * (O - C), axis=1) / np.sum(n * w, axis=1)
    return C + lam[:, None] * w


def triangulate_stripe__R2_transposed(pixels, volts, K, dist, T_cam_world, T_world_galvo, a, u0):
    """Into the galvo frame with ``(p - O_G) @ R2.T`` instead of ``@ R2``."""
    from labkit.models import PinholeCamera

    Tc, Tg = np.asarray(T_cam_world, dtype=float), np.asarray(T_world_galvo, dtype=float)
    R, t, R2, O = Tc[:3, :3], Tc[:3, 3], Tg[:3, :3], Tg[:3, 3]
    th = np.radians((np.asarray(volts, dtype=float) - u0) / a)
    n = np.column_stack([np.cos(th), np.zeros_like(th), np.sin(th)]) @ R2.T
    w = PinholeCamera.from_K(K, dist_coeffs=dist).unproject(pixels) @ R
    C = -R.T @ t
    lam = np.sum(n * (O - C), axis=1) / np.sum(n * w, axis=1)
    return (C + lam[:, None] * w - O) @ R2.T


def triangulate_stripe__no_undistortion(pixels, volts, K, dist, T_cam_world, T_world_galvo, a, u0):
    """Rays from K^-1 alone: the lens distortion is not undone."""
    Tc, Tg = np.asarray(T_cam_world, dtype=float), np.asarray(T_world_galvo, dtype=float)
    R, t, R2, O = Tc[:3, :3], Tc[:3, 3], Tg[:3, :3], Tg[:3, 3]
    K = np.asarray(K, dtype=float)
    th = np.radians((np.asarray(volts, dtype=float) - u0) / a)
    n = np.column_stack([np.cos(th), np.zeros_like(th), np.sin(th)]) @ R2.T
    x = (np.asarray(pixels, dtype=float) - K[:2, 2]) / np.diag(K)[:2]
    w = np.column_stack([x, np.ones(len(x))]) @ R
    C = -R.T @ t
    lam = np.sum(n * (O - C), axis=1) / np.sum(n * w, axis=1)
    return (C + lam[:, None] * w - O) @ R2


# ---------------------------------------------------------------------------- fit_ball


def fit_ball__algebraic(points):
    """The algebraic (linear) fit only: biased on a noisy cap."""
    P = np.asarray(points, dtype=float)
    m = P.mean(axis=0)
    X = P - m
    A = np.column_stack([2 * X, np.ones(len(X))])
    sol = np.linalg.lstsq(A, np.sum(X**2, axis=1), rcond=None)[0]
    return sol[:3] + m, float(np.sqrt(sol[3] + sol[:3] @ sol[:3]))


def fit_ball__centroid(points):
    """The centroid of the points as the centre (a cap's centroid is inside the cap)."""
    P = np.asarray(points, dtype=float)
    c = P.mean(axis=0)
    return c, float(np.mean(np.linalg.norm(P - c, axis=1)))


def fit_ball__mean_radius(points):
    """The algebraic centre with the mean distance as the radius, no refinement."""
    P = np.asarray(points, dtype=float)
    m = P.mean(axis=0)
    X = P - m
    A = np.column_stack([2 * X, np.ones(len(X))])
    c = np.linalg.lstsq(A, np.sum(X**2, axis=1), rcond=None)[0][:3]
    return c + m, float(np.mean(np.linalg.norm(X - c, axis=1)))


def fit_ball__radius_sqrt_k(points):
    """r = sqrt(k) instead of sqrt(k + |c|^2), algebraic fit on centred points."""
    P = np.asarray(points, dtype=float)
    m = P.mean(axis=0)
    X = P - m
    A = np.column_stack([2 * X, np.ones(len(X))])
    sol = np.linalg.lstsq(A, np.sum(X**2, axis=1), rcond=None)[0]
    return sol[:3] + m, float(np.sqrt(abs(sol[3])))


def fit_ball__no_factor_2(points):
    """|p|^2 = c . p + k without the factor 2: the centre comes out twice as far."""
    P = np.asarray(points, dtype=float)
    m = P.mean(axis=0)
    X = P - m
    A = np.column_stack([X, np.ones(len(X))])
    sol = np.linalg.lstsq(A, np.sum(X**2, axis=1), rcond=None)[0]
    c = sol[:3]
    return c + m, float(np.mean(np.linalg.norm(X - c, axis=1)))
