"""Lab 03's mistake catalogue: the wrong implementations students really write.

One function per mistake, named ``<exercise>__<mistake>``, with the exercise's signature.
Each is self-contained (NumPy as ``np`` and imports in its own body only, no other exercise):
``tests/test_mistakes.py`` pastes its source into the master notebook, renamed to the
exercise, to check that the grader takes points off and that its feedback names the mistake.
The catalogue itself (what the message must name, the concepts each mistake lacks) is in
:mod:`.spec`.
"""

from __future__ import annotations

import numpy as np

# ---------------------------------------------------------------------- distort_normalized


def distort_normalized__p1_p2_swapped(x_n, dist):
    """Tangential terms with p1 and p2 exchanged."""
    x_n = np.asarray(x_n, dtype=float)
    k1, k2, p1, p2, k3 = np.asarray(dist, dtype=float)
    x, y = x_n[:, 0], x_n[:, 1]
    r2 = x**2 + y**2
    radial = 1 + k1 * r2 + k2 * r2**2 + k3 * r2**3
    xd = x * radial + 2 * p2 * x * y + p1 * (r2 + 2 * x**2)
    yd = y * radial + p2 * (r2 + 2 * y**2) + 2 * p1 * x * y
    return np.column_stack([xd, yd])


def distort_normalized__no_tangential(x_n, dist):
    """Keep the radial part only: p1 and p2 forgotten."""
    x_n = np.asarray(x_n, dtype=float)
    k1, k2, _p1, _p2, k3 = np.asarray(dist, dtype=float)
    r2 = np.sum(x_n**2, axis=1, keepdims=True)
    return x_n * (1 + k1 * r2 + k2 * r2**2 + k3 * r2**3)


def distort_normalized__r_not_squared(x_n, dist):
    """Powers of r instead of r^2: 1 + k1 r + k2 r^2 + k3 r^3."""
    x_n = np.asarray(x_n, dtype=float)
    k1, k2, p1, p2, k3 = np.asarray(dist, dtype=float)
    x, y = x_n[:, 0], x_n[:, 1]
    r = np.sqrt(x**2 + y**2)
    r2 = r**2
    radial = 1 + k1 * r + k2 * r**2 + k3 * r**3
    xd = x * radial + 2 * p1 * x * y + p2 * (r2 + 2 * x**2)
    yd = y * radial + p1 * (r2 + 2 * y**2) + 2 * p2 * x * y
    return np.column_stack([xd, yd])


def distort_normalized__k3_third(x_n, dist):
    """Coefficients read in the order k1, k2, k3, p1, p2 (not OpenCV's k1, k2, p1, p2, k3)."""
    x_n = np.asarray(x_n, dtype=float)
    k1, k2, k3, p1, p2 = np.asarray(dist, dtype=float)
    x, y = x_n[:, 0], x_n[:, 1]
    r2 = x**2 + y**2
    radial = 1 + k1 * r2 + k2 * r2**2 + k3 * r2**3
    xd = x * radial + 2 * p1 * x * y + p2 * (r2 + 2 * x**2)
    yd = y * radial + p1 * (r2 + 2 * y**2) + 2 * p2 * x * y
    return np.column_stack([xd, yd])


def distort_normalized__transposed(x_n, dist):
    """``np.vstack`` instead of ``np.column_stack``: a (2, N) result."""
    x_n = np.asarray(x_n, dtype=float)
    k1, k2, p1, p2, k3 = np.asarray(dist, dtype=float)
    x, y = x_n[:, 0], x_n[:, 1]
    r2 = x**2 + y**2
    radial = 1 + k1 * r2 + k2 * r2**2 + k3 * r2**3
    xd = x * radial + 2 * p1 * x * y + p2 * (r2 + 2 * x**2)
    yd = y * radial + p1 * (r2 + 2 * y**2) + 2 * p2 * x * y
    return np.vstack([xd, yd])


def distort_normalized__in_place(x_n, dist):
    """Write the distorted coordinates into the caller's array and return it."""
    k1, k2, p1, p2, k3 = np.asarray(dist, dtype=float)
    x, y = x_n[:, 0].copy(), x_n[:, 1].copy()
    r2 = x**2 + y**2
    radial = 1 + k1 * r2 + k2 * r2**2 + k3 * r2**3
    x_n[:, 0] = x * radial + 2 * p1 * x * y + p2 * (r2 + 2 * x**2)
    x_n[:, 1] = y * radial + p1 * (r2 + 2 * y**2) + 2 * p2 * x * y
    return x_n


# -------------------------------------------------------------------- undistort_normalized


def undistort_normalized__five_iterations(x_d, dist):
    """Stop after a fixed 5 iterations, as ``cv2.undistortPoints`` does by default."""
    x_d = np.asarray(x_d, dtype=float)
    k1, k2, p1, p2, k3 = np.asarray(dist, dtype=float)
    x = x_d.copy()
    for _ in range(5):
        xx, yy = x[:, 0], x[:, 1]
        r2 = xx**2 + yy**2
        radial = 1 + k1 * r2 + k2 * r2**2 + k3 * r2**3
        dx = 2 * p1 * xx * yy + p2 * (r2 + 2 * xx**2)
        dy = p1 * (r2 + 2 * yy**2) + 2 * p2 * xx * yy
        x = np.column_stack([(x_d[:, 0] - dx) / radial, (x_d[:, 1] - dy) / radial])
    return x


def undistort_normalized__one_step(x_d, dist):
    """Divide once by the radial factor evaluated at the distorted point."""
    x_d = np.asarray(x_d, dtype=float)
    k1, k2, _p1, _p2, k3 = np.asarray(dist, dtype=float)
    r2 = np.sum(x_d**2, axis=1, keepdims=True)
    return x_d / (1 + k1 * r2 + k2 * r2**2 + k3 * r2**3)


def undistort_normalized__negated_coefficients(x_d, dist):
    """Distort again with every coefficient negated (a first-order approximation)."""
    x_d = np.asarray(x_d, dtype=float)
    k1, k2, p1, p2, k3 = -np.asarray(dist, dtype=float)
    x, y = x_d[:, 0], x_d[:, 1]
    r2 = x**2 + y**2
    radial = 1 + k1 * r2 + k2 * r2**2 + k3 * r2**3
    xu = x * radial + 2 * p1 * x * y + p2 * (r2 + 2 * x**2)
    yu = y * radial + p1 * (r2 + 2 * y**2) + 2 * p2 * x * y
    return np.column_stack([xu, yu])


def undistort_normalized__no_tangential(x_d, dist):
    """Iterate the radial part only: the tangential term is never subtracted."""
    x_d = np.asarray(x_d, dtype=float)
    k1, k2, _p1, _p2, k3 = np.asarray(dist, dtype=float)
    x = x_d.copy()
    for _ in range(200):
        r2 = np.sum(x**2, axis=1, keepdims=True)
        x = x_d / (1 + k1 * r2 + k2 * r2**2 + k3 * r2**3)
    return x


def undistort_normalized__in_place(x_d, dist):
    """Iterate in the caller's array (``x = x_d`` is not a copy)."""
    k1, k2, p1, p2, k3 = np.asarray(dist, dtype=float)
    target = np.array(x_d, dtype=float)
    x = x_d
    for _ in range(200):
        xx, yy = x[:, 0].copy(), x[:, 1].copy()
        r2 = xx**2 + yy**2
        radial = 1 + k1 * r2 + k2 * r2**2 + k3 * r2**3
        dx = 2 * p1 * xx * yy + p2 * (r2 + 2 * xx**2)
        dy = p1 * (r2 + 2 * yy**2) + 2 * p2 * xx * yy
        x[:, 0] = (target[:, 0] - dx) / radial
        x[:, 1] = (target[:, 1] - dy) / radial
    return x


# ----------------------------------------------------------------- distorted_pixel_errors


def distorted_pixel_errors__predicted_minus_observed(K, dist, rvec, tvec, board, q):
    """Predicted minus observed: every sign flipped."""
    from labkit.geometry import R_from_rvec

    K = np.asarray(K, dtype=float)
    p = np.asarray(board, dtype=float) @ R_from_rvec(rvec).T + np.asarray(tvec, dtype=float)
    x, y = p[:, 0] / p[:, 2], p[:, 1] / p[:, 2]
    k1, k2, p1, p2, k3 = np.asarray(dist, dtype=float)
    r2 = x**2 + y**2
    radial = 1 + k1 * r2 + k2 * r2**2 + k3 * r2**3
    xd = x * radial + 2 * p1 * x * y + p2 * (r2 + 2 * x**2)
    yd = y * radial + p1 * (r2 + 2 * y**2) + 2 * p2 * x * y
    pred = np.column_stack([K[0, 0] * xd + K[0, 2], K[1, 1] * yd + K[1, 2]])
    return pred - np.asarray(q, dtype=float)


def distorted_pixel_errors__no_distortion(K, dist, rvec, tvec, board, q):
    """Predict with the pinhole alone: the distortion coefficients are never used."""
    from labkit.geometry import R_from_rvec

    K = np.asarray(K, dtype=float)
    p = np.asarray(board, dtype=float) @ R_from_rvec(rvec).T + np.asarray(tvec, dtype=float)
    x_n = p[:, :2] / p[:, 2:]
    return np.asarray(q, dtype=float) - (x_n @ K[:2, :2].T + K[:2, 2])


def distorted_pixel_errors__R_not_transposed(K, dist, rvec, tvec, board, q):
    """``board @ R + tvec``: with one point per row, R X is ``board @ R.T``."""
    from labkit.geometry import R_from_rvec

    K = np.asarray(K, dtype=float)
    p = np.asarray(board, dtype=float) @ R_from_rvec(rvec) + np.asarray(tvec, dtype=float)
    x, y = p[:, 0] / p[:, 2], p[:, 1] / p[:, 2]
    k1, k2, p1, p2, k3 = np.asarray(dist, dtype=float)
    r2 = x**2 + y**2
    radial = 1 + k1 * r2 + k2 * r2**2 + k3 * r2**3
    xd = x * radial + 2 * p1 * x * y + p2 * (r2 + 2 * x**2)
    yd = y * radial + p1 * (r2 + 2 * y**2) + 2 * p2 * x * y
    pred = np.column_stack([K[0, 0] * xd + K[0, 2], K[1, 1] * yd + K[1, 2]])
    return np.asarray(q, dtype=float) - pred


def distorted_pixel_errors__corner_origin(K, dist, rvec, tvec, board, q):
    """Predicted pixels shifted by half a pixel (pixel (0, 0) taken as a corner)."""
    from labkit.geometry import R_from_rvec

    K = np.asarray(K, dtype=float)
    p = np.asarray(board, dtype=float) @ R_from_rvec(rvec).T + np.asarray(tvec, dtype=float)
    x, y = p[:, 0] / p[:, 2], p[:, 1] / p[:, 2]
    k1, k2, p1, p2, k3 = np.asarray(dist, dtype=float)
    r2 = x**2 + y**2
    radial = 1 + k1 * r2 + k2 * r2**2 + k3 * r2**3
    xd = x * radial + 2 * p1 * x * y + p2 * (r2 + 2 * x**2)
    yd = y * radial + p1 * (r2 + 2 * y**2) + 2 * p2 * x * y
    pred = np.column_stack([K[0, 0] * xd + K[0, 2], K[1, 1] * yd + K[1, 2]]) + 0.5
    return np.asarray(q, dtype=float) - pred


# --------------------------------------------------------------- undistorted_pixel_errors


def undistorted_pixel_errors__observation_not_undistorted(K, dist, rvec, tvec, board, q):
    """Compare the raw (distorted) observation with the ideal pinhole projection."""
    from labkit.geometry import R_from_rvec

    K = np.asarray(K, dtype=float)
    p = np.asarray(board, dtype=float) @ R_from_rvec(rvec).T + np.asarray(tvec, dtype=float)
    ideal = (p[:, :2] / p[:, 2:]) @ K[:2, :2].T + K[:2, 2]
    return np.asarray(q, dtype=float) - ideal


def undistorted_pixel_errors__normalised_units(K, dist, rvec, tvec, board, q):
    """Return the difference of normalised coordinates, never multiplied back by K."""
    from labkit.geometry import R_from_rvec

    K = np.asarray(K, dtype=float)
    q = np.asarray(q, dtype=float)
    xd = np.column_stack([(q[:, 0] - K[0, 2]) / K[0, 0], (q[:, 1] - K[1, 2]) / K[1, 1]])
    k1, k2, p1, p2, k3 = np.asarray(dist, dtype=float)
    x = xd.copy()
    for _ in range(200):
        xx, yy = x[:, 0], x[:, 1]
        r2 = xx**2 + yy**2
        radial = 1 + k1 * r2 + k2 * r2**2 + k3 * r2**3
        dx = 2 * p1 * xx * yy + p2 * (r2 + 2 * xx**2)
        dy = p1 * (r2 + 2 * yy**2) + 2 * p2 * xx * yy
        x = np.column_stack([(xd[:, 0] - dx) / radial, (xd[:, 1] - dy) / radial])
    p = np.asarray(board, dtype=float) @ R_from_rvec(rvec).T + np.asarray(tvec, dtype=float)
    return x - p[:, :2] / p[:, 2:]


def undistorted_pixel_errors__predicted_minus_observed(K, dist, rvec, tvec, board, q):
    """Ideal predicted minus ideal observed: every sign flipped."""
    from labkit.geometry import R_from_rvec

    K = np.asarray(K, dtype=float)
    q = np.asarray(q, dtype=float)
    xd = np.column_stack([(q[:, 0] - K[0, 2]) / K[0, 0], (q[:, 1] - K[1, 2]) / K[1, 1]])
    k1, k2, p1, p2, k3 = np.asarray(dist, dtype=float)
    x = xd.copy()
    for _ in range(200):
        xx, yy = x[:, 0], x[:, 1]
        r2 = xx**2 + yy**2
        radial = 1 + k1 * r2 + k2 * r2**2 + k3 * r2**3
        dx = 2 * p1 * xx * yy + p2 * (r2 + 2 * xx**2)
        dy = p1 * (r2 + 2 * yy**2) + 2 * p2 * xx * yy
        x = np.column_stack([(xd[:, 0] - dx) / radial, (xd[:, 1] - dy) / radial])
    p = np.asarray(board, dtype=float) @ R_from_rvec(rvec).T + np.asarray(tvec, dtype=float)
    return (p[:, :2] / p[:, 2:] - x) @ K[:2, :2].T


def undistorted_pixel_errors__distort_the_prediction(K, dist, rvec, tvec, board, q):
    """Undistort the observation but distort the prediction: two different images compared."""
    from labkit.geometry import R_from_rvec

    K = np.asarray(K, dtype=float)
    q = np.asarray(q, dtype=float)
    k1, k2, p1, p2, k3 = np.asarray(dist, dtype=float)
    xd = np.column_stack([(q[:, 0] - K[0, 2]) / K[0, 0], (q[:, 1] - K[1, 2]) / K[1, 1]])
    x = xd.copy()
    for _ in range(200):
        xx, yy = x[:, 0], x[:, 1]
        r2 = xx**2 + yy**2
        radial = 1 + k1 * r2 + k2 * r2**2 + k3 * r2**3
        dx = 2 * p1 * xx * yy + p2 * (r2 + 2 * xx**2)
        dy = p1 * (r2 + 2 * yy**2) + 2 * p2 * xx * yy
        x = np.column_stack([(xd[:, 0] - dx) / radial, (xd[:, 1] - dy) / radial])
    p = np.asarray(board, dtype=float) @ R_from_rvec(rvec).T + np.asarray(tvec, dtype=float)
    u, v = p[:, 0] / p[:, 2], p[:, 1] / p[:, 2]
    r2 = u**2 + v**2
    radial = 1 + k1 * r2 + k2 * r2**2 + k3 * r2**3
    ud = u * radial + 2 * p1 * u * v + p2 * (r2 + 2 * u**2)
    vd = v * radial + p1 * (r2 + 2 * v**2) + 2 * p2 * u * v
    return (x - np.column_stack([ud, vd])) @ K[:2, :2].T


# -------------------------------------------------------------------- object_space_errors


def object_space_errors__distortion_ignored(K, dist, rvec, tvec, board, q):
    """Back-project the observed pixel without undistorting it."""
    from labkit.geometry import R_from_rvec

    K = np.asarray(K, dtype=float)
    q = np.asarray(q, dtype=float)
    R, t = R_from_rvec(rvec), np.asarray(tvec, dtype=float)
    x = np.column_stack([(q[:, 0] - K[0, 2]) / K[0, 0], (q[:, 1] - K[1, 2]) / K[1, 1]])
    d = np.column_stack([x, np.ones(len(x))])
    n = R[:, 2]
    s = (n @ t) / (d @ n)
    on_board = (s[:, None] * d - t) @ R
    return on_board[:, :2] - np.asarray(board, dtype=float)[:, :2]


def object_space_errors__wrong_inverse(K, dist, rvec, tvec, board, q):
    """Back to the board frame with ``(s d - t) @ R.T`` (R applied again, not undone)."""
    from labkit.geometry import R_from_rvec

    K = np.asarray(K, dtype=float)
    q = np.asarray(q, dtype=float)
    R, t = R_from_rvec(rvec), np.asarray(tvec, dtype=float)
    k1, k2, p1, p2, k3 = np.asarray(dist, dtype=float)
    xd = np.column_stack([(q[:, 0] - K[0, 2]) / K[0, 0], (q[:, 1] - K[1, 2]) / K[1, 1]])
    x = xd.copy()
    for _ in range(200):
        xx, yy = x[:, 0], x[:, 1]
        r2 = xx**2 + yy**2
        radial = 1 + k1 * r2 + k2 * r2**2 + k3 * r2**3
        dx = 2 * p1 * xx * yy + p2 * (r2 + 2 * xx**2)
        dy = p1 * (r2 + 2 * yy**2) + 2 * p2 * xx * yy
        x = np.column_stack([(xd[:, 0] - dx) / radial, (xd[:, 1] - dy) / radial])
    d = np.column_stack([x, np.ones(len(x))])
    n = R[:, 2]
    s = (n @ t) / (d @ n)
    on_board = (s[:, None] * d - t) @ R.T
    return on_board[:, :2] - np.asarray(board, dtype=float)[:, :2]


def object_space_errors__normal_is_a_row(K, dist, rvec, tvec, board, q):
    """Take the plane normal as the third row of R instead of its third column."""
    from labkit.geometry import R_from_rvec

    K = np.asarray(K, dtype=float)
    q = np.asarray(q, dtype=float)
    R, t = R_from_rvec(rvec), np.asarray(tvec, dtype=float)
    k1, k2, p1, p2, k3 = np.asarray(dist, dtype=float)
    xd = np.column_stack([(q[:, 0] - K[0, 2]) / K[0, 0], (q[:, 1] - K[1, 2]) / K[1, 1]])
    x = xd.copy()
    for _ in range(200):
        xx, yy = x[:, 0], x[:, 1]
        r2 = xx**2 + yy**2
        radial = 1 + k1 * r2 + k2 * r2**2 + k3 * r2**3
        dx = 2 * p1 * xx * yy + p2 * (r2 + 2 * xx**2)
        dy = p1 * (r2 + 2 * yy**2) + 2 * p2 * xx * yy
        x = np.column_stack([(xd[:, 0] - dx) / radial, (xd[:, 1] - dy) / radial])
    d = np.column_stack([x, np.ones(len(x))])
    n = R[2, :]
    s = (n @ t) / (d @ n)
    on_board = (s[:, None] * d - t) @ R
    return on_board[:, :2] - np.asarray(board, dtype=float)[:, :2]


def object_space_errors__true_minus_measured(K, dist, rvec, tvec, board, q):
    """Subtract the other way: true corner minus where the ray meets the board."""
    from labkit.geometry import R_from_rvec

    K = np.asarray(K, dtype=float)
    q = np.asarray(q, dtype=float)
    R, t = R_from_rvec(rvec), np.asarray(tvec, dtype=float)
    k1, k2, p1, p2, k3 = np.asarray(dist, dtype=float)
    xd = np.column_stack([(q[:, 0] - K[0, 2]) / K[0, 0], (q[:, 1] - K[1, 2]) / K[1, 1]])
    x = xd.copy()
    for _ in range(200):
        xx, yy = x[:, 0], x[:, 1]
        r2 = xx**2 + yy**2
        radial = 1 + k1 * r2 + k2 * r2**2 + k3 * r2**3
        dx = 2 * p1 * xx * yy + p2 * (r2 + 2 * xx**2)
        dy = p1 * (r2 + 2 * yy**2) + 2 * p2 * xx * yy
        x = np.column_stack([(xd[:, 0] - dx) / radial, (xd[:, 1] - dy) / radial])
    d = np.column_stack([x, np.ones(len(x))])
    n = R[:, 2]
    s = (n @ t) / (d @ n)
    on_board = (s[:, None] * d - t) @ R
    return np.asarray(board, dtype=float)[:, :2] - on_board[:, :2]


# --------------------------------------------------------------------------- per_view_rms


def per_view_rms__per_coordinate(residuals):
    """Divide by 2N (the RMS per coordinate) instead of N."""
    return np.array([np.sqrt(np.mean(np.asarray(e, dtype=float) ** 2)) for e in residuals])


def per_view_rms__mean_of_norms(residuals):
    """Average the lengths of the residuals instead of taking the root mean square."""
    return np.array(
        [np.mean(np.linalg.norm(np.asarray(e, dtype=float), axis=1)) for e in residuals]
    )


def per_view_rms__tutorial(residuals):
    """OpenCV's old tutorial: the L2 norm of all residuals divided by N instead of sqrt(N)."""
    return np.array([np.linalg.norm(np.asarray(e, dtype=float)) / len(e) for e in residuals])


def per_view_rms__no_sqrt(residuals):
    """Return the mean square, without the square root."""
    return np.array([np.mean(np.sum(np.asarray(e, dtype=float) ** 2, axis=1)) for e in residuals])


# ------------------------------------------------------------ cross_validation_difference


def cross_validation_difference__sign_flipped(K_a, dist_a, K_b, dist_b, q):
    """``q`` minus camera B's pixel: every sign flipped."""
    K_a, K_b, q = (np.asarray(a, dtype=float) for a in (K_a, K_b, q))

    def coeffs(d):
        return np.asarray(d, dtype=float)

    k1, k2, p1, p2, k3 = coeffs(dist_a)
    xd = np.column_stack([(q[:, 0] - K_a[0, 2]) / K_a[0, 0], (q[:, 1] - K_a[1, 2]) / K_a[1, 1]])
    x = xd.copy()
    for _ in range(200):
        xx, yy = x[:, 0], x[:, 1]
        r2 = xx**2 + yy**2
        radial = 1 + k1 * r2 + k2 * r2**2 + k3 * r2**3
        dx = 2 * p1 * xx * yy + p2 * (r2 + 2 * xx**2)
        dy = p1 * (r2 + 2 * yy**2) + 2 * p2 * xx * yy
        x = np.column_stack([(xd[:, 0] - dx) / radial, (xd[:, 1] - dy) / radial])
    k1, k2, p1, p2, k3 = coeffs(dist_b)
    u, v = x[:, 0], x[:, 1]
    r2 = u**2 + v**2
    radial = 1 + k1 * r2 + k2 * r2**2 + k3 * r2**3
    ud = u * radial + 2 * p1 * u * v + p2 * (r2 + 2 * u**2)
    vd = v * radial + p1 * (r2 + 2 * v**2) + 2 * p2 * u * v
    qb = np.column_stack([K_b[0, 0] * ud + K_b[0, 2], K_b[1, 1] * vd + K_b[1, 2]])
    return q - qb


def cross_validation_difference__no_undistortion(K_a, dist_a, K_b, dist_b, q):
    """Take A's distorted normalised point as the ray (dist_a never used)."""
    K_a, K_b, q = (np.asarray(a, dtype=float) for a in (K_a, K_b, q))
    x = np.column_stack([(q[:, 0] - K_a[0, 2]) / K_a[0, 0], (q[:, 1] - K_a[1, 2]) / K_a[1, 1]])
    k1, k2, p1, p2, k3 = np.asarray(dist_b, dtype=float)
    u, v = x[:, 0], x[:, 1]
    r2 = u**2 + v**2
    radial = 1 + k1 * r2 + k2 * r2**2 + k3 * r2**3
    ud = u * radial + 2 * p1 * u * v + p2 * (r2 + 2 * u**2)
    vd = v * radial + p1 * (r2 + 2 * v**2) + 2 * p2 * u * v
    qb = np.column_stack([K_b[0, 0] * ud + K_b[0, 2], K_b[1, 1] * vd + K_b[1, 2]])
    return qb - q


def cross_validation_difference__intrinsics_only(K_a, dist_a, K_b, dist_b, q):
    """Compare the two K only: B projects the ray without its distortion."""
    K_a, K_b, q = (np.asarray(a, dtype=float) for a in (K_a, K_b, q))
    k1, k2, p1, p2, k3 = np.asarray(dist_a, dtype=float)
    xd = np.column_stack([(q[:, 0] - K_a[0, 2]) / K_a[0, 0], (q[:, 1] - K_a[1, 2]) / K_a[1, 1]])
    x = xd.copy()
    for _ in range(200):
        xx, yy = x[:, 0], x[:, 1]
        r2 = xx**2 + yy**2
        radial = 1 + k1 * r2 + k2 * r2**2 + k3 * r2**3
        dx = 2 * p1 * xx * yy + p2 * (r2 + 2 * xx**2)
        dy = p1 * (r2 + 2 * yy**2) + 2 * p2 * xx * yy
        x = np.column_stack([(xd[:, 0] - dx) / radial, (xd[:, 1] - dy) / radial])
    qb = np.column_stack([K_b[0, 0] * x[:, 0] + K_b[0, 2], K_b[1, 1] * x[:, 1] + K_b[1, 2]])
    return qb - q


# --------------------------------------------------------------------- flag_outlier_views


def flag_outlier_views__mean_std(values, threshold=3.5):
    """Use the classic z-score, (values - mean) / std: the outlier inflates its yardstick."""
    values = np.asarray(values, dtype=float)
    sd = values.std()
    if sd == 0:
        return np.zeros(values.shape, dtype=bool)
    return (values - values.mean()) / sd > threshold


def flag_outlier_views__no_consistency_constant(values, threshold=3.5):
    """(values - med) / MAD without the 0.6745 that makes the MAD comparable to a sigma."""
    values = np.asarray(values, dtype=float)
    med = np.median(values)
    mad = np.median(np.abs(values - med))
    if mad == 0:
        return np.zeros(values.shape, dtype=bool)
    return (values - med) / mad > threshold


def flag_outlier_views__threshold_ignored(values, threshold=3.5):
    """Compare with a hard-coded 3.5 instead of the ``threshold`` argument."""
    values = np.asarray(values, dtype=float)
    med = np.median(values)
    dev = values - med
    mad = np.median(np.abs(dev))
    if mad > 0:
        z = 0.6744897501960817 * dev / mad
    else:
        spread = np.mean(np.abs(dev)) * np.sqrt(np.pi / 2)
        z = dev / spread if spread > 0 else np.zeros_like(values)
    return z > 3.5


def flag_outlier_views__mad_zero_flags_nothing(values, threshold=3.5):
    """Give up when the MAD is 0 (more than half the values equal) instead of falling back."""
    values = np.asarray(values, dtype=float)
    med = np.median(values)
    mad = np.median(np.abs(values - med))
    if mad == 0:
        return np.zeros(values.shape, dtype=bool)
    return 0.6744897501960817 * (values - med) / mad > threshold


def flag_outlier_views__in_place(values, threshold=3.5):
    """Subtract the median from the caller's array (``values -= med``)."""
    med = np.median(values)
    values -= med
    mad = np.median(np.abs(values))
    if mad > 0:
        z = 0.6744897501960817 * values / mad
    else:
        spread = np.mean(np.abs(values)) * np.sqrt(np.pi / 2)
        z = values / spread if spread > 0 else np.zeros_like(values)
    return z > threshold
