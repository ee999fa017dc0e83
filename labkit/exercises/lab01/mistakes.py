"""Lab 01's mistake catalogue: the wrong implementations students really write.

One function per mistake, named ``<exercise>__<mistake>``, with the exercise's signature.
Each is self-contained (NumPy as ``np`` and imports inside the body only, no other
exercise): ``tests/test_mistakes.py`` pastes its source into the master notebook, renamed
to the exercise, to check that the grader takes points off and that its feedback names the
mistake. The catalogue itself (what the message must name, the concepts each mistake
lacks) is in :mod:`.spec`.
"""

from __future__ import annotations

import numpy as np

# ------------------------------------------------------------------------ build_dlt_matrix


def build_dlt_matrix__negated(points_3d, points_2d):
    """Return -A: the u-row written as [-Xh, 0, u Xh] (same null space: equivalent)."""
    X = np.asarray(points_3d, dtype=float)
    q = np.asarray(points_2d, dtype=float)
    Xh = np.hstack([X, np.ones((len(X), 1))])
    A = np.zeros((2 * len(X), 12))
    A[0::2, 0:4] = -Xh
    A[0::2, 8:12] = q[:, :1] * Xh
    A[1::2, 4:8] = -Xh
    A[1::2, 8:12] = q[:, 1:2] * Xh
    return A


def build_dlt_matrix__blocks(points_3d, points_2d):
    """All u-rows first, then all v-rows (np.vstack of two blocks), not interleaved."""
    X = np.asarray(points_3d, dtype=float)
    q = np.asarray(points_2d, dtype=float)
    Xh = np.hstack([X, np.ones((len(X), 1))])
    z = np.zeros_like(Xh)
    top = np.hstack([Xh, z, -q[:, :1] * Xh])
    bottom = np.hstack([z, Xh, -q[:, 1:2] * Xh])
    return np.vstack([top, bottom])


def build_dlt_matrix__uv_swapped(points_3d, points_2d):
    """Put v in the u-row and u in the v-row."""
    X = np.asarray(points_3d, dtype=float)
    q = np.asarray(points_2d, dtype=float)
    Xh = np.hstack([X, np.ones((len(X), 1))])
    A = np.zeros((2 * len(X), 12))
    A[0::2, 0:4] = Xh
    A[0::2, 8:12] = -q[:, 1:2] * Xh
    A[1::2, 4:8] = Xh
    A[1::2, 8:12] = -q[:, :1] * Xh
    return A


def build_dlt_matrix__plus_u(points_3d, points_2d):
    """+u Xh in the last block: the minus sign of p1.X - u p3.X = 0 lost."""
    X = np.asarray(points_3d, dtype=float)
    q = np.asarray(points_2d, dtype=float)
    Xh = np.hstack([X, np.ones((len(X), 1))])
    A = np.zeros((2 * len(X), 12))
    A[0::2, 0:4] = Xh
    A[0::2, 8:12] = q[:, :1] * Xh
    A[1::2, 4:8] = Xh
    A[1::2, 8:12] = q[:, 1:2] * Xh
    return A


def build_dlt_matrix__transposed(points_3d, points_2d):
    """One column per equation, (12, 2N), as the formulas are written for column vectors."""
    X = np.asarray(points_3d, dtype=float)
    q = np.asarray(points_2d, dtype=float)
    Xh = np.hstack([X, np.ones((len(X), 1))])
    A = np.zeros((2 * len(X), 12))
    A[0::2, 0:4] = Xh
    A[0::2, 8:12] = -q[:, :1] * Xh
    A[1::2, 4:8] = Xh
    A[1::2, 8:12] = -q[:, 1:2] * Xh
    return A.T


# ------------------------------------------------------------------------------ solve_dlt


def solve_dlt__first_row(A):
    """Vt[0]: the singular vector of the LARGEST singular value."""
    return np.linalg.svd(np.asarray(A, dtype=float))[2][0]


def solve_dlt__last_column(A):
    """Vt[:, -1]: the last column of Vt, i.e. the last entries of every right singular vector."""
    return np.linalg.svd(np.asarray(A, dtype=float))[2][:, -1]


def solve_dlt__negated(A):
    """-Vt[-1]: the other sign (an equivalent answer)."""
    return -np.linalg.svd(np.asarray(A, dtype=float))[2][-1]


def solve_dlt__last_entry_one(A):
    """Vt[-1] scaled so that its last entry is 1 (an equivalent answer: same direction)."""
    p = np.linalg.svd(np.asarray(A, dtype=float))[2][-1]
    return p / p[-1]


# ------------------------------------------------------------------ hartley_normalization


def hartley_normalization__always_sqrt2(points):
    """sqrt(2) for every point set: right for pixels, wrong for 3-D points."""
    x = np.asarray(points, dtype=float)
    d = x.shape[1]
    c = x.mean(axis=0)
    s = np.sqrt(2) / np.mean(np.linalg.norm(x - c, axis=1))
    T = np.eye(d + 1)
    T[:d, :d] *= s
    T[:d, d] = -s * c
    return T


def hartley_normalization__rms_distance(points):
    """Scale by the RMS distance from the centroid instead of the mean distance."""
    x = np.asarray(points, dtype=float)
    d = x.shape[1]
    c = x.mean(axis=0)
    s = np.sqrt(d) / np.sqrt(np.mean(np.sum((x - c) ** 2, axis=1)))
    T = np.eye(d + 1)
    T[:d, :d] *= s
    T[:d, d] = -s * c
    return T


def hartley_normalization__inverse_scale(points):
    """Take s = mean distance / sqrt(d): the scale upside down."""
    x = np.asarray(points, dtype=float)
    d = x.shape[1]
    c = x.mean(axis=0)
    s = np.mean(np.linalg.norm(x - c, axis=1)) / np.sqrt(d)
    T = np.eye(d + 1)
    T[:d, :d] *= s
    T[:d, d] = -s * c
    return T


def hartley_normalization__unscaled_shift(points):
    """T[:d, d] = -c: the translation not multiplied by s (translate after scaling)."""
    x = np.asarray(points, dtype=float)
    d = x.shape[1]
    c = x.mean(axis=0)
    s = np.sqrt(d) / np.mean(np.linalg.norm(x - c, axis=1))
    T = np.eye(d + 1)
    T[:d, :d] *= s
    T[:d, d] = -c
    return T


def hartley_normalization__plus_shift(points):
    """T[:d, d] = +s c: the centroid added instead of subtracted."""
    x = np.asarray(points, dtype=float)
    d = x.shape[1]
    c = x.mean(axis=0)
    s = np.sqrt(d) / np.mean(np.linalg.norm(x - c, axis=1))
    T = np.eye(d + 1)
    T[:d, :d] *= s
    T[:d, d] = s * c
    return T


def hartley_normalization__per_axis(points):
    """Each coordinate scaled by its own standard deviation (not a similarity)."""
    x = np.asarray(points, dtype=float)
    d = x.shape[1]
    c = x.mean(axis=0)
    s = 1.0 / x.std(axis=0)
    T = np.eye(d + 1)
    T[:d, :d] = np.diag(s)
    T[:d, d] = -s * c
    return T


def hartley_normalization__in_place(points):
    """Centre the caller's array in place (``x -= c``), then compute the scale."""
    x = np.asarray(points, dtype=float)
    d = x.shape[1]
    c = x.mean(axis=0)
    x -= c
    s = np.sqrt(d) / np.mean(np.linalg.norm(x, axis=1))
    T = np.eye(d + 1)
    T[:d, :d] *= s
    T[:d, d] = -s * c
    return T


# --------------------------------------------------------------------------- dlt_calibrate


def dlt_calibrate__no_normalisation(points_3d, points_2d):
    """Run the DLT on the raw coordinates: right without noise, off with noise."""
    X = np.asarray(points_3d, dtype=float)
    q = np.asarray(points_2d, dtype=float)
    Xh = np.hstack([X, np.ones((len(X), 1))])
    A = np.zeros((2 * len(X), 12))
    A[0::2, 0:4] = Xh
    A[0::2, 8:12] = -q[:, :1] * Xh
    A[1::2, 4:8] = Xh
    A[1::2, 8:12] = -q[:, 1:2] * Xh
    P = np.linalg.svd(A)[2][-1].reshape(3, 4)
    return P / np.linalg.norm(P)


def dlt_calibrate__pixels_only(points_3d, points_2d):
    """Only the pixels normalised; the 3-D points left in millimetres."""
    X = np.asarray(points_3d, dtype=float)
    q = np.asarray(points_2d, dtype=float)
    c = q.mean(axis=0)
    s = np.sqrt(2) / np.mean(np.linalg.norm(q - c, axis=1))
    T = np.array([[s, 0, -s * c[0]], [0, s, -s * c[1]], [0, 0, 1.0]])
    qn = s * (q - c)
    Xh = np.hstack([X, np.ones((len(X), 1))])
    A = np.zeros((2 * len(X), 12))
    A[0::2, 0:4] = Xh
    A[0::2, 8:12] = -qn[:, :1] * Xh
    A[1::2, 4:8] = Xh
    A[1::2, 8:12] = -qn[:, 1:2] * Xh
    P = np.linalg.inv(T) @ np.linalg.svd(A)[2][-1].reshape(3, 4)
    return P / np.linalg.norm(P)


def dlt_calibrate__denormalised_backwards(points_3d, points_2d):
    """P = T Pn inv(U): the normalisation undone the wrong way round."""
    X = np.asarray(points_3d, dtype=float)
    q = np.asarray(points_2d, dtype=float)

    def normaliser(x):
        d = x.shape[1]
        c = x.mean(axis=0)
        s = np.sqrt(d) / np.mean(np.linalg.norm(x - c, axis=1))
        T = np.eye(d + 1)
        T[:d, :d] *= s
        T[:d, d] = -s * c
        return T

    T, U = normaliser(q), normaliser(X)
    Xn = (np.hstack([X, np.ones((len(X), 1))]) @ U.T)[:, :3]
    qn = (np.hstack([q, np.ones((len(q), 1))]) @ T.T)[:, :2]
    Xh = np.hstack([Xn, np.ones((len(Xn), 1))])
    A = np.zeros((2 * len(X), 12))
    A[0::2, 0:4] = Xh
    A[0::2, 8:12] = -qn[:, :1] * Xh
    A[1::2, 4:8] = Xh
    A[1::2, 8:12] = -qn[:, 1:2] * Xh
    Pn = np.linalg.svd(A)[2][-1].reshape(3, 4)
    P = T @ Pn @ np.linalg.inv(U)
    return P / np.linalg.norm(P)


def dlt_calibrate__no_unit_norm(points_3d, points_2d):
    """P scaled so that P[2, 3] = 1 instead of ||P|| = 1 (an equivalent answer)."""
    X = np.asarray(points_3d, dtype=float)
    q = np.asarray(points_2d, dtype=float)

    def normaliser(x):
        d = x.shape[1]
        c = x.mean(axis=0)
        s = np.sqrt(d) / np.mean(np.linalg.norm(x - c, axis=1))
        T = np.eye(d + 1)
        T[:d, :d] *= s
        T[:d, d] = -s * c
        return T

    T, U = normaliser(q), normaliser(X)
    Xn = (np.hstack([X, np.ones((len(X), 1))]) @ U.T)[:, :3]
    qn = (np.hstack([q, np.ones((len(q), 1))]) @ T.T)[:, :2]
    Xh = np.hstack([Xn, np.ones((len(Xn), 1))])
    A = np.zeros((2 * len(X), 12))
    A[0::2, 0:4] = Xh
    A[0::2, 8:12] = -qn[:, :1] * Xh
    A[1::2, 4:8] = Xh
    A[1::2, 8:12] = -qn[:, 1:2] * Xh
    P = np.linalg.inv(T) @ np.linalg.svd(A)[2][-1].reshape(3, 4) @ U
    return P / P[2, 3]


def dlt_calibrate__column_major(points_3d, points_2d):
    """Reshape p column by column (order="F"); A was built for p = P.ravel() (row by row)."""
    X = np.asarray(points_3d, dtype=float)
    q = np.asarray(points_2d, dtype=float)

    def normaliser(x):
        d = x.shape[1]
        c = x.mean(axis=0)
        s = np.sqrt(d) / np.mean(np.linalg.norm(x - c, axis=1))
        T = np.eye(d + 1)
        T[:d, :d] *= s
        T[:d, d] = -s * c
        return T

    T, U = normaliser(q), normaliser(X)
    Xn = (np.hstack([X, np.ones((len(X), 1))]) @ U.T)[:, :3]
    qn = (np.hstack([q, np.ones((len(q), 1))]) @ T.T)[:, :2]
    Xh = np.hstack([Xn, np.ones((len(Xn), 1))])
    A = np.zeros((2 * len(X), 12))
    A[0::2, 0:4] = Xh
    A[0::2, 8:12] = -qn[:, :1] * Xh
    A[1::2, 4:8] = Xh
    A[1::2, 8:12] = -qn[:, 1:2] * Xh
    Pn = np.linalg.svd(A)[2][-1].reshape(3, 4, order="F")
    P = np.linalg.inv(T) @ Pn @ U
    return P / np.linalg.norm(P)


# ------------------------------------------------------------ decompose_projection_matrix


def decompose_projection_matrix__no_sign_fix(P):
    """Plain RQ: negative diagonal entries of K (and det R = -1) are left as they come."""
    import scipy.linalg

    P = np.asarray(P, dtype=float)
    if np.linalg.det(P[:, :3]) < 0:
        P = -P
    K, R = scipy.linalg.rq(P[:, :3])
    t = np.linalg.solve(K, P[:, 3])
    return K / K[2, 2], R, t


def decompose_projection_matrix__no_det_fix(P):
    """Signs of K fixed, but P not flipped when det(M) < 0: R is a reflection, t the wrong sign."""
    import scipy.linalg

    P = np.asarray(P, dtype=float)
    K, R = scipy.linalg.rq(P[:, :3])
    D = np.diag(np.sign(np.diag(K)))
    K, R = K @ D, D @ R
    t = np.linalg.solve(K, P[:, 3])
    return K / K[2, 2], R, t


def decompose_projection_matrix__t_after_scaling(P):
    """K divided by K[2, 2] before t = inv(K) P[:, 3]: t carries the scale of P."""
    import scipy.linalg

    P = np.asarray(P, dtype=float)
    if np.linalg.det(P[:, :3]) < 0:
        P = -P
    K, R = scipy.linalg.rq(P[:, :3])
    D = np.diag(np.sign(np.diag(K)))
    K, R = K @ D, D @ R
    K = K / K[2, 2]
    return K, R, np.linalg.solve(K, P[:, 3])


def decompose_projection_matrix__K_unscaled(P):
    """K returned with the scale of P (K[2, 2] != 1)."""
    import scipy.linalg

    P = np.asarray(P, dtype=float)
    if np.linalg.det(P[:, :3]) < 0:
        P = -P
    K, R = scipy.linalg.rq(P[:, :3])
    D = np.diag(np.sign(np.diag(K)))
    K, R = K @ D, D @ R
    return K, R, np.linalg.solve(K, P[:, 3])


def decompose_projection_matrix__R_transposed(P):
    """R.T returned: the camera-to-world rotation instead of world-to-camera."""
    import scipy.linalg

    P = np.asarray(P, dtype=float)
    if np.linalg.det(P[:, :3]) < 0:
        P = -P
    K, R = scipy.linalg.rq(P[:, :3])
    D = np.diag(np.sign(np.diag(K)))
    K, R = K @ D, D @ R
    t = np.linalg.solve(K, P[:, 3])
    return K / K[2, 2], R.T, t


def decompose_projection_matrix__camera_centre(P):
    """Return the camera centre C = -R^T t in place of t."""
    import scipy.linalg

    P = np.asarray(P, dtype=float)
    if np.linalg.det(P[:, :3]) < 0:
        P = -P
    K, R = scipy.linalg.rq(P[:, :3])
    D = np.diag(np.sign(np.diag(K)))
    K, R = K @ D, D @ R
    t = np.linalg.solve(K, P[:, 3])
    return K / K[2, 2], R, -R.T @ t


# --------------------------------------------------------------------- reprojection_error


def reprojection_error__observed_minus_projected(P, points_3d, points_2d):
    """Observed minus projected: labkit's own sign (an accepted equivalent)."""
    X = np.asarray(points_3d, dtype=float)
    q = np.asarray(points_2d, dtype=float)
    x = np.hstack([X, np.ones((len(X), 1))]) @ np.asarray(P, dtype=float).T
    e = q - x[:, :2] / x[:, 2:]
    return e, float(np.sqrt(np.sum(e**2) / len(e)))


def reprojection_error__mean_of_norms(P, points_3d, points_2d):
    """Average the per-point distances instead of taking their RMS."""
    X = np.asarray(points_3d, dtype=float)
    q = np.asarray(points_2d, dtype=float)
    x = np.hstack([X, np.ones((len(X), 1))]) @ np.asarray(P, dtype=float).T
    e = x[:, :2] / x[:, 2:] - q
    return e, float(np.mean(np.linalg.norm(e, axis=1)))


def reprojection_error__per_coordinate(P, points_3d, points_2d):
    """np.sqrt(np.mean(e ** 2)): the RMS per coordinate (sqrt(2) smaller than per point)."""
    X = np.asarray(points_3d, dtype=float)
    q = np.asarray(points_2d, dtype=float)
    x = np.hstack([X, np.ones((len(X), 1))]) @ np.asarray(P, dtype=float).T
    e = x[:, :2] / x[:, 2:] - q
    return e, float(np.sqrt(np.mean(e**2)))


def reprojection_error__no_division(P, points_3d, points_2d):
    """Keep the homogeneous pixels' first two coordinates, not divided by the third."""
    X = np.asarray(points_3d, dtype=float)
    q = np.asarray(points_2d, dtype=float)
    x = np.hstack([X, np.ones((len(X), 1))]) @ np.asarray(P, dtype=float).T
    e = x[:, :2] - q
    return e, float(np.sqrt(np.sum(e**2) / len(e)))


def reprojection_error__no_sqrt(P, points_3d, points_2d):
    """Return the mean squared error, without the square root."""
    X = np.asarray(points_3d, dtype=float)
    q = np.asarray(points_2d, dtype=float)
    x = np.hstack([X, np.ones((len(X), 1))]) @ np.asarray(P, dtype=float).T
    e = x[:, :2] / x[:, 2:] - q
    return e, float(np.sum(e**2) / len(e))


# ----------------------------------------------------------------------------- glsdc_step


def glsdc_step__weights_not_sqrt(H, delta_y, weights):
    """Rows multiplied by w instead of sqrt(w) (that weights the squares by w^2)."""
    H = np.asarray(H, dtype=float)
    w = np.asarray(weights, dtype=float)
    return np.linalg.lstsq(w[:, None] * H, w * np.asarray(delta_y, dtype=float), rcond=None)[0]


def glsdc_step__unweighted(H, delta_y, weights):
    """Forget the weights: an ordinary least-squares step."""
    H = np.asarray(H, dtype=float)
    return np.linalg.lstsq(H, np.asarray(delta_y, dtype=float), rcond=None)[0]


def glsdc_step__negated(H, delta_y, weights):
    """-dx: the correction with the wrong sign (dy taken as simulated minus measured)."""
    H = np.asarray(H, dtype=float)
    sw = np.sqrt(np.asarray(weights, dtype=float))
    return -np.linalg.lstsq(sw[:, None] * H, sw * np.asarray(delta_y, dtype=float), rcond=None)[0]


def glsdc_step__inverse_weights(H, delta_y, weights):
    """Weights divided instead of multiplied (the weights read as sigmas)."""
    H = np.asarray(H, dtype=float)
    sw = 1.0 / np.sqrt(np.asarray(weights, dtype=float))
    return np.linalg.lstsq(sw[:, None] * H, sw * np.asarray(delta_y, dtype=float), rcond=None)[0]


def glsdc_step__normal_equations(H, delta_y, weights):
    """Solve the normal equations directly (np.linalg.solve): the same dx here."""
    H = np.asarray(H, dtype=float)
    w = np.asarray(weights, dtype=float)
    HtW = H.T * w
    return np.linalg.solve(HtW @ H, HtW @ np.asarray(delta_y, dtype=float))


# ----------------------------------------------------------------------------- glsdc_loop


def glsdc_loop__in_place(points_3d, points_2d, x0, tol=1e-10, max_iter=50):
    """``x = x0`` then ``x += dx``: the caller's start vector is overwritten."""
    from labkit.calib.refine import jacobian_from_params, pixels_from_params

    x = x0
    y = np.asarray(points_2d, dtype=float).ravel()
    dy_prev = None
    for _ in range(max_iter):
        dy = y - pixels_from_params(x, points_3d).ravel()
        if dy_prev is not None and np.linalg.norm(dy - dy_prev) <= tol:
            break
        H = jacobian_from_params(x, points_3d)
        x += np.linalg.lstsq(H, dy, rcond=None)[0]
        dy_prev = dy
    return x


def glsdc_loop__subtracts(points_3d, points_2d, x0, tol=1e-10, max_iter=50):
    """Subtract the correction, x = x - dx."""
    from labkit.calib.refine import jacobian_from_params, pixels_from_params

    x = np.array(x0, dtype=float)
    y = np.asarray(points_2d, dtype=float).ravel()
    dy_prev = None
    for _ in range(max_iter):
        dy = y - pixels_from_params(x, points_3d).ravel()
        if not np.all(np.isfinite(dy)) or (
            dy_prev is not None and np.linalg.norm(dy - dy_prev) <= tol
        ):
            break
        H = jacobian_from_params(x, points_3d)
        x = x - np.linalg.lstsq(H, dy, rcond=None)[0]
        dy_prev = dy
    return x


def glsdc_loop__two_iterations(points_3d, points_2d, x0, tol=1e-10, max_iter=50):
    """Make a fixed two corrections, whatever tol says."""
    from labkit.calib.refine import jacobian_from_params, pixels_from_params

    x = np.array(x0, dtype=float)
    y = np.asarray(points_2d, dtype=float).ravel()
    for _ in range(2):
        dy = y - pixels_from_params(x, points_3d).ravel()
        H = jacobian_from_params(x, points_3d)
        x = x + np.linalg.lstsq(H, dy, rcond=None)[0]
    return x


def glsdc_loop__one_extra_step(points_3d, points_2d, x0, tol=1e-10, max_iter=50):
    """Corrects once more after the stopping test (an equivalent answer at convergence)."""
    from labkit.calib.refine import jacobian_from_params, pixels_from_params

    x = np.array(x0, dtype=float)
    y = np.asarray(points_2d, dtype=float).ravel()
    dy_prev = None
    for _ in range(max_iter):
        dy = y - pixels_from_params(x, points_3d).ravel()
        H = jacobian_from_params(x, points_3d)
        x = x + np.linalg.lstsq(H, dy, rcond=None)[0]
        if dy_prev is not None and np.linalg.norm(dy - dy_prev) <= tol:
            break
        dy_prev = dy
    return x


# -------------------------------------------------------------------------- parameter_std


def parameter_std__divide_by_m(H, residuals, weights):
    """sigma2 = r^T W r / m: the n fitted parameters not subtracted."""
    H = np.asarray(H, dtype=float)
    r = np.asarray(residuals, dtype=float)
    w = np.asarray(weights, dtype=float)
    m, n = H.shape
    sigma2 = np.sum(w * r**2) / m
    return np.sqrt(np.diag(sigma2 * np.linalg.inv(H.T @ (w[:, None] * H))))


def parameter_std__variances(H, residuals, weights):
    """Return the diagonal of the covariance (variances), without the square root."""
    H = np.asarray(H, dtype=float)
    r = np.asarray(residuals, dtype=float)
    w = np.asarray(weights, dtype=float)
    m, n = H.shape
    sigma2 = np.sum(w * r**2) / (m - n)
    return np.diag(sigma2 * np.linalg.inv(H.T @ (w[:, None] * H)))


def parameter_std__no_variance_factor(H, residuals, weights):
    """inv(H^T W H) alone: the variance factor sigma2 left out (noise assumed 1)."""
    H = np.asarray(H, dtype=float)
    w = np.asarray(weights, dtype=float)
    return np.sqrt(np.diag(np.linalg.inv(H.T @ (w[:, None] * H))))


def parameter_std__unweighted_sigma2(H, residuals, weights):
    """sigma2 = r^T r / (m - n): the weights left out of the variance factor."""
    H = np.asarray(H, dtype=float)
    r = np.asarray(residuals, dtype=float)
    w = np.asarray(weights, dtype=float)
    m, n = H.shape
    sigma2 = np.sum(r**2) / (m - n)
    return np.sqrt(np.diag(sigma2 * np.linalg.inv(H.T @ (w[:, None] * H))))
