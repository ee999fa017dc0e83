"""Lab 02's mistake catalogue: the wrong implementations students really write.

One function per mistake, named ``<exercise>__<mistake>``, with the exercise's signature.
Each is self-contained (NumPy as ``np`` and imports inside the body only, no other
exercise): ``tests/test_mistakes.py`` pastes its source into the master notebook, renamed
to the exercise, to check that the grader takes points off and that its feedback names the
mistake. The catalogue itself (what the message must name, the concepts each mistake
lacks) is in :mod:`.spec`.
"""

from __future__ import annotations

import numpy as np

# -------------------------------------------------------------------- fit_board_homography


def fit_board_homography__no_normalisation(src, dst):
    """Run the DLT on the raw coordinates (millimetres and pixels)."""
    src = np.asarray(src, dtype=float)[:, :2]
    dst = np.asarray(dst, dtype=float)
    rows = []
    for (X, Y), (u, v) in zip(src, dst, strict=True):
        rows.append([X, Y, 1, 0, 0, 0, -u * X, -u * Y, -u])
        rows.append([0, 0, 0, X, Y, 1, -v * X, -v * Y, -v])
    H = np.linalg.svd(np.array(rows))[2][-1].reshape(3, 3)
    return H / H[2, 2]


def fit_board_homography__denormalised_backwards(src, dst):
    """Undo the normalisation the wrong way round: H = Td @ Hn @ inv(Ts)."""
    src = np.asarray(src, dtype=float)[:, :2]
    dst = np.asarray(dst, dtype=float)

    def normaliser(p):
        c = p.mean(axis=0)
        s = np.sqrt(2) / np.sqrt(((p - c) ** 2).sum(axis=1)).mean()
        return np.array([[s, 0, -s * c[0]], [0, s, -s * c[1]], [0, 0, 1.0]])

    Ts, Td = normaliser(src), normaliser(dst)
    sn = src @ Ts[:2, :2].T + Ts[:2, 2]
    dn = dst @ Td[:2, :2].T + Td[:2, 2]
    rows = []
    for (X, Y), (u, v) in zip(sn, dn, strict=True):
        rows.append([X, Y, 1, 0, 0, 0, -u * X, -u * Y, -u])
        rows.append([0, 0, 0, X, Y, 1, -v * X, -v * Y, -v])
    Hn = np.linalg.svd(np.array(rows))[2][-1].reshape(3, 3)
    H = Td @ Hn @ np.linalg.inv(Ts)
    return H / H[2, 2]


def fit_board_homography__not_scaled(src, dst):
    """Return the unit-norm H of the SVD, not scaled so that H[2, 2] = 1."""
    src = np.asarray(src, dtype=float)[:, :2]
    dst = np.asarray(dst, dtype=float)

    def normaliser(p):
        c = p.mean(axis=0)
        s = np.sqrt(2) / np.sqrt(((p - c) ** 2).sum(axis=1)).mean()
        return np.array([[s, 0, -s * c[0]], [0, s, -s * c[1]], [0, 0, 1.0]])

    Ts, Td = normaliser(src), normaliser(dst)
    sn = src @ Ts[:2, :2].T + Ts[:2, 2]
    dn = dst @ Td[:2, :2].T + Td[:2, 2]
    rows = []
    for (X, Y), (u, v) in zip(sn, dn, strict=True):
        rows.append([X, Y, 1, 0, 0, 0, -u * X, -u * Y, -u])
        rows.append([0, 0, 0, X, Y, 1, -v * X, -v * Y, -v])
    Hn = np.linalg.svd(np.array(rows))[2][-1].reshape(3, 3)
    H = np.linalg.inv(Td) @ Hn @ Ts
    return H / np.linalg.norm(H)


def fit_board_homography__transposed(src, dst):
    """Reshape h column by column (h.reshape(3, 3).T): H transposed."""
    src = np.asarray(src, dtype=float)[:, :2]
    dst = np.asarray(dst, dtype=float)

    def normaliser(p):
        c = p.mean(axis=0)
        s = np.sqrt(2) / np.sqrt(((p - c) ** 2).sum(axis=1)).mean()
        return np.array([[s, 0, -s * c[0]], [0, s, -s * c[1]], [0, 0, 1.0]])

    Ts, Td = normaliser(src), normaliser(dst)
    sn = src @ Ts[:2, :2].T + Ts[:2, 2]
    dn = dst @ Td[:2, :2].T + Td[:2, 2]
    rows = []
    for (X, Y), (u, v) in zip(sn, dn, strict=True):
        rows.append([X, Y, 1, 0, 0, 0, -u * X, -u * Y, -u])
        rows.append([0, 0, 0, X, Y, 1, -v * X, -v * Y, -v])
    Hn = np.linalg.svd(np.array(rows))[2][-1].reshape(3, 3)
    H = (np.linalg.inv(Td) @ Hn @ Ts).T
    return H / H[2, 2]


def fit_board_homography__inverse(src, dst):
    """Fit the map from the pixels to the board (src and dst swapped)."""
    src, dst = np.asarray(dst, dtype=float), np.asarray(src, dtype=float)[:, :2]

    def normaliser(p):
        c = p.mean(axis=0)
        s = np.sqrt(2) / np.sqrt(((p - c) ** 2).sum(axis=1)).mean()
        return np.array([[s, 0, -s * c[0]], [0, s, -s * c[1]], [0, 0, 1.0]])

    Ts, Td = normaliser(src), normaliser(dst)
    sn = src @ Ts[:2, :2].T + Ts[:2, 2]
    dn = dst @ Td[:2, :2].T + Td[:2, 2]
    rows = []
    for (X, Y), (u, v) in zip(sn, dn, strict=True):
        rows.append([X, Y, 1, 0, 0, 0, -u * X, -u * Y, -u])
        rows.append([0, 0, 0, X, Y, 1, -v * X, -v * Y, -v])
    Hn = np.linalg.svd(np.array(rows))[2][-1].reshape(3, 3)
    H = np.linalg.inv(Td) @ Hn @ Ts
    return H / H[2, 2]


def fit_board_homography__in_place(src, dst):
    """Normalise the caller's arrays in place (``dst -= c; dst *= s``)."""
    src = np.asarray(src, dtype=float)[:, :2]
    dst = np.asarray(dst, dtype=float)

    def normaliser(p):
        c = p.mean(axis=0)
        s = np.sqrt(2) / np.sqrt(((p - c) ** 2).sum(axis=1)).mean()
        return np.array([[s, 0, -s * c[0]], [0, s, -s * c[1]], [0, 0, 1.0]])

    Ts, Td = normaliser(src), normaliser(dst)
    dst -= dst.mean(axis=0)
    dst *= Td[0, 0]
    sn = src @ Ts[:2, :2].T + Ts[:2, 2]
    rows = []
    for (X, Y), (u, v) in zip(sn, dst, strict=True):
        rows.append([X, Y, 1, 0, 0, 0, -u * X, -u * Y, -u])
        rows.append([0, 0, 0, X, Y, 1, -v * X, -v * Y, -v])
    Hn = np.linalg.svd(np.array(rows))[2][-1].reshape(3, 3)
    H = np.linalg.inv(Td) @ Hn @ Ts
    return H / H[2, 2]


# --------------------------------------------------------------------------- build_zhang_v


def build_zhang_v__rows_of_H(Hs):
    """Use the rows H[i, :] where Zhang's h_i are the columns H[:, i]."""

    def v(H, i, j):
        a, b = H[i, :], H[j, :]
        return np.array(
            [
                a[0] * b[0],
                a[0] * b[1] + a[1] * b[0],
                a[1] * b[1],
                a[2] * b[0] + a[0] * b[2],
                a[2] * b[1] + a[1] * b[2],
                a[2] * b[2],
            ]
        )

    rows = []
    for H in Hs:
        H = np.asarray(H, dtype=float)
        rows.append(v(H, 0, 1))
        rows.append(v(H, 0, 0) - v(H, 1, 1))
    return np.array(rows)


def build_zhang_v__rows_swapped(Hs):
    """Put v11 - v22 before v12 in each view's pair of rows."""

    def v(H, i, j):
        a, b = H[:, i], H[:, j]
        return np.array(
            [
                a[0] * b[0],
                a[0] * b[1] + a[1] * b[0],
                a[1] * b[1],
                a[2] * b[0] + a[0] * b[2],
                a[2] * b[1] + a[1] * b[2],
                a[2] * b[2],
            ]
        )

    rows = []
    for H in Hs:
        H = np.asarray(H, dtype=float)
        rows.append(v(H, 0, 0) - v(H, 1, 1))
        rows.append(v(H, 0, 1))
    return np.array(rows)


def build_zhang_v__rescaled(Hs):
    """Divide each H by H[2, 2] first (the exercise says: use each H as given)."""

    def v(H, i, j):
        a, b = H[:, i], H[:, j]
        return np.array(
            [
                a[0] * b[0],
                a[0] * b[1] + a[1] * b[0],
                a[1] * b[1],
                a[2] * b[0] + a[0] * b[2],
                a[2] * b[1] + a[1] * b[2],
                a[2] * b[2],
            ]
        )

    rows = []
    for H in Hs:
        H = np.asarray(H, dtype=float)
        H = H / H[2, 2]
        rows.append(v(H, 0, 1))
        rows.append(v(H, 0, 0) - v(H, 1, 1))
    return np.array(rows)


def build_zhang_v__no_symmetric_terms(Hs):
    """Write v_ij with the cross terms only once (hi0 hj1, not hi0 hj1 + hi1 hj0)."""

    def v(H, i, j):
        a, b = H[:, i], H[:, j]
        return np.array(
            [a[0] * b[0], a[0] * b[1], a[1] * b[1], a[2] * b[0], a[2] * b[1], a[2] * b[2]]
        )

    rows = []
    for H in Hs:
        H = np.asarray(H, dtype=float)
        rows.append(v(H, 0, 1))
        rows.append(v(H, 0, 0) - v(H, 1, 1))
    return np.array(rows)


# ---------------------------------------------------------------------------- K_from_conic


def K_from_conic__in_place_sign(B):
    """Flip the sign of the caller's B in place (``B *= -1``) when B[0, 0] < 0."""
    if B[0, 0] < 0:
        B *= -1
    B11, B12, B22, B13, B23, B33 = B[0, 0], B[0, 1], B[1, 1], B[0, 2], B[1, 2], B[2, 2]
    v0 = (B12 * B13 - B11 * B23) / (B11 * B22 - B12**2)
    lam = B33 - (B13**2 + v0 * (B12 * B13 - B11 * B23)) / B11
    alpha = np.sqrt(lam / B11)
    beta = np.sqrt(lam * B11 / (B11 * B22 - B12**2))
    gamma = -B12 * alpha**2 * beta / lam
    u0 = gamma * v0 / beta - B13 * alpha**2 / lam
    return np.array([[alpha, gamma, u0], [0, beta, v0], [0, 0, 1.0]])


def K_from_conic__transposed(B):
    """Return K transposed (the principal point in the bottom row)."""
    B = np.asarray(B, dtype=float)
    B11, B12, B22, B13, B23, B33 = B[0, 0], B[0, 1], B[1, 1], B[0, 2], B[1, 2], B[2, 2]
    v0 = (B12 * B13 - B11 * B23) / (B11 * B22 - B12**2)
    lam = B33 - (B13**2 + v0 * (B12 * B13 - B11 * B23)) / B11
    alpha = np.sqrt(lam / B11)
    beta = np.sqrt(lam * B11 / (B11 * B22 - B12**2))
    gamma = -B12 * alpha**2 * beta / lam
    u0 = gamma * v0 / beta - B13 * alpha**2 / lam
    return np.array([[alpha, gamma, u0], [0, beta, v0], [0, 0, 1.0]]).T


def K_from_conic__no_skew_term(B):
    """Drop the gamma v0 / beta term of u0 (right only without skew)."""
    B = np.asarray(B, dtype=float)
    B11, B12, B22, B13, B23, B33 = B[0, 0], B[0, 1], B[1, 1], B[0, 2], B[1, 2], B[2, 2]
    v0 = (B12 * B13 - B11 * B23) / (B11 * B22 - B12**2)
    lam = B33 - (B13**2 + v0 * (B12 * B13 - B11 * B23)) / B11
    alpha = np.sqrt(lam / B11)
    beta = np.sqrt(lam * B11 / (B11 * B22 - B12**2))
    gamma = -B12 * alpha**2 * beta / lam
    u0 = -B13 * alpha**2 / lam
    return np.array([[alpha, gamma, u0], [0, beta, v0], [0, 0, 1.0]])


def K_from_conic__focals_swapped(B):
    """Put beta in K[0, 0] and alpha in K[1, 1]."""
    B = np.asarray(B, dtype=float)
    B11, B12, B22, B13, B23, B33 = B[0, 0], B[0, 1], B[1, 1], B[0, 2], B[1, 2], B[2, 2]
    v0 = (B12 * B13 - B11 * B23) / (B11 * B22 - B12**2)
    lam = B33 - (B13**2 + v0 * (B12 * B13 - B11 * B23)) / B11
    alpha = np.sqrt(lam / B11)
    beta = np.sqrt(lam * B11 / (B11 * B22 - B12**2))
    gamma = -B12 * alpha**2 * beta / lam
    u0 = gamma * v0 / beta - B13 * alpha**2 / lam
    return np.array([[beta, gamma, u0], [0, alpha, v0], [0, 0, 1.0]])


def K_from_conic__cholesky(B):
    """Use a Cholesky factor of B (sign fixed first): another route to the same K."""
    B = np.asarray(B, dtype=float)
    if B[0, 0] < 0:
        B = -B
    L = np.linalg.cholesky(B)  # B = L L^T, and B ~ K^-T K^-1, so K^-1 ~ L^T
    K = np.linalg.inv(L.T)
    return K / K[2, 2]


# -------------------------------------------------------------------- pose_from_homography


def pose_from_homography__no_sign_fix(K, H):
    """Keep lambda positive: with -H the board lands behind the camera."""
    M = np.linalg.solve(np.asarray(K, dtype=float), np.asarray(H, dtype=float))
    lam = 1.0 / np.linalg.norm(M[:, 0])
    r1, r2, t = lam * M[:, 0], lam * M[:, 1], lam * M[:, 2]
    U, _, Vt = np.linalg.svd(np.column_stack([r1, r2, np.cross(r1, r2)]))
    R = U @ np.diag([1.0, 1.0, np.sign(np.linalg.det(U @ Vt))]) @ Vt
    return R, t


def pose_from_homography__no_orthogonalisation(K, H):
    """Return [r1 r2 r1 x r2] as it is (right only without noise)."""
    M = np.linalg.solve(np.asarray(K, dtype=float), np.asarray(H, dtype=float))
    lam = 1.0 / np.linalg.norm(M[:, 0])
    if lam * M[2, 2] < 0:
        lam = -lam
    r1, r2, t = lam * M[:, 0], lam * M[:, 1], lam * M[:, 2]
    return np.column_stack([r1, r2, np.cross(r1, r2)]), t


def pose_from_homography__R_transposed(K, H):
    """Return R.T (the board-to-camera rotation read the other way)."""
    M = np.linalg.solve(np.asarray(K, dtype=float), np.asarray(H, dtype=float))
    lam = 1.0 / np.linalg.norm(M[:, 0])
    if lam * M[2, 2] < 0:
        lam = -lam
    r1, r2, t = lam * M[:, 0], lam * M[:, 1], lam * M[:, 2]
    U, _, Vt = np.linalg.svd(np.column_stack([r1, r2, np.cross(r1, r2)]))
    R = U @ np.diag([1.0, 1.0, np.sign(np.linalg.det(U @ Vt))]) @ Vt
    return R.T, t


def pose_from_homography__H_not_K_inverse(K, H):
    """Use H itself (not inv(K) @ H) as [r1 r2 t]."""
    M = np.asarray(H, dtype=float)
    lam = 1.0 / np.linalg.norm(M[:, 0])
    if lam * M[2, 2] < 0:
        lam = -lam
    r1, r2, t = lam * M[:, 0], lam * M[:, 1], lam * M[:, 2]
    U, _, Vt = np.linalg.svd(np.column_stack([r1, r2, np.cross(r1, r2)]))
    R = U @ np.diag([1.0, 1.0, np.sign(np.linalg.det(U @ Vt))]) @ Vt
    return R, t


def pose_from_homography__unnormalised_t(K, H):
    """Scale r1, r2 to unit length each, but return t = M[:, 2] unscaled."""
    M = np.linalg.solve(np.asarray(K, dtype=float), np.asarray(H, dtype=float))
    lam = 1.0 / np.linalg.norm(M[:, 0])
    if lam * M[2, 2] < 0:
        lam = -lam
    r1, r2 = lam * M[:, 0], lam * M[:, 1]
    U, _, Vt = np.linalg.svd(np.column_stack([r1, r2, np.cross(r1, r2)]))
    R = U @ np.diag([1.0, 1.0, np.sign(np.linalg.det(U @ Vt))]) @ Vt
    return R, M[:, 2]


# ------------------------------------------------------------------ init_radial_distortion


def init_radial_distortion__r_from_observed(K, q_ideal, q_observed):
    """Compute r from the observed (distorted) pixels instead of the ideal ones."""
    K = np.asarray(K, dtype=float)
    qi = np.asarray(q_ideal, dtype=float)
    qo = np.asarray(q_observed, dtype=float)
    du, dv = qi[:, 0] - K[0, 2], qi[:, 1] - K[1, 2]
    r2 = ((qo[:, 0] - K[0, 2]) / K[0, 0]) ** 2 + ((qo[:, 1] - K[1, 2]) / K[1, 1]) ** 2
    D = np.zeros((2 * len(qi), 2))
    D[0::2, 0], D[0::2, 1] = du * r2, du * r2**2
    D[1::2, 0], D[1::2, 1] = dv * r2, dv * r2**2
    return np.linalg.lstsq(D, (qo - qi).ravel(), rcond=None)[0]


def init_radial_distortion__rhs_reversed(K, q_ideal, q_observed):
    """Use ideal - observed on the right-hand side."""
    K = np.asarray(K, dtype=float)
    qi = np.asarray(q_ideal, dtype=float)
    qo = np.asarray(q_observed, dtype=float)
    du, dv = qi[:, 0] - K[0, 2], qi[:, 1] - K[1, 2]
    r2 = (du / K[0, 0]) ** 2 + (dv / K[1, 1]) ** 2
    D = np.zeros((2 * len(qi), 2))
    D[0::2, 0], D[0::2, 1] = du * r2, du * r2**2
    D[1::2, 0], D[1::2, 1] = dv * r2, dv * r2**2
    return np.linalg.lstsq(D, (qi - qo).ravel(), rcond=None)[0]


def init_radial_distortion__r_in_pixels(K, q_ideal, q_observed):
    """Compute r^2 in pixels, (u - u0)^2 + (v - v0)^2, not in normalised coordinates."""
    K = np.asarray(K, dtype=float)
    qi = np.asarray(q_ideal, dtype=float)
    qo = np.asarray(q_observed, dtype=float)
    du, dv = qi[:, 0] - K[0, 2], qi[:, 1] - K[1, 2]
    r2 = du**2 + dv**2
    D = np.zeros((2 * len(qi), 2))
    D[0::2, 0], D[0::2, 1] = du * r2, du * r2**2
    D[1::2, 0], D[1::2, 1] = dv * r2, dv * r2**2
    return np.linalg.lstsq(D, (qo - qi).ravel(), rcond=None)[0]


def init_radial_distortion__centre_swapped(K, q_ideal, q_observed):
    """Take u0 from K[1, 2] and v0 from K[0, 2]."""
    K = np.asarray(K, dtype=float)
    qi = np.asarray(q_ideal, dtype=float)
    qo = np.asarray(q_observed, dtype=float)
    du, dv = qi[:, 0] - K[1, 2], qi[:, 1] - K[0, 2]
    r2 = (du / K[0, 0]) ** 2 + (dv / K[1, 1]) ** 2
    D = np.zeros((2 * len(qi), 2))
    D[0::2, 0], D[0::2, 1] = du * r2, du * r2**2
    D[1::2, 0], D[1::2, 1] = dv * r2, dv * r2**2
    return np.linalg.lstsq(D, (qo - qi).ravel(), rcond=None)[0]


# ------------------------------------------------------------------------- zhang_residuals


def zhang_residuals__predicted_minus_observed(params, board, image_points):
    """Return predicted - observed (the other residual convention)."""
    from labkit.geometry import R_from_rvec

    params = np.asarray(params, dtype=float)
    board = np.asarray(board, dtype=float)
    fx, fy, cx, cy, k1, k2 = params[:6]
    out = []
    for v, q in enumerate(image_points):
        rvec, tvec = params[6 + 6 * v : 9 + 6 * v], params[9 + 6 * v : 12 + 6 * v]
        p = board @ R_from_rvec(rvec).T + tvec
        x, y = p[:, 0] / p[:, 2], p[:, 1] / p[:, 2]
        r2 = x**2 + y**2
        s = 1 + k1 * r2 + k2 * r2**2
        pred = np.column_stack([fx * x * s + cx, fy * y * s + cy])
        out.append((pred - np.asarray(q, dtype=float)).ravel())
    return np.concatenate(out)


def zhang_residuals__no_distortion(params, board, image_points):
    """Leave k1, k2 out of the prediction (right only for an ideal lens)."""
    from labkit.geometry import R_from_rvec

    params = np.asarray(params, dtype=float)
    board = np.asarray(board, dtype=float)
    fx, fy, cx, cy = params[:4]
    out = []
    for v, q in enumerate(image_points):
        rvec, tvec = params[6 + 6 * v : 9 + 6 * v], params[9 + 6 * v : 12 + 6 * v]
        p = board @ R_from_rvec(rvec).T + tvec
        x, y = p[:, 0] / p[:, 2], p[:, 1] / p[:, 2]
        pred = np.column_stack([fx * x + cx, fy * y + cy])
        out.append((np.asarray(q, dtype=float) - pred).ravel())
    return np.concatenate(out)


def zhang_residuals__u_then_v(params, board, image_points):
    """Stack all du of a view, then all dv (column by column), not du dv per corner."""
    from labkit.geometry import R_from_rvec

    params = np.asarray(params, dtype=float)
    board = np.asarray(board, dtype=float)
    fx, fy, cx, cy, k1, k2 = params[:6]
    out = []
    for v, q in enumerate(image_points):
        rvec, tvec = params[6 + 6 * v : 9 + 6 * v], params[9 + 6 * v : 12 + 6 * v]
        p = board @ R_from_rvec(rvec).T + tvec
        x, y = p[:, 0] / p[:, 2], p[:, 1] / p[:, 2]
        r2 = x**2 + y**2
        s = 1 + k1 * r2 + k2 * r2**2
        pred = np.column_stack([fx * x * s + cx, fy * y * s + cy])
        out.append((np.asarray(q, dtype=float) - pred).T.ravel())
    return np.concatenate(out)


def zhang_residuals__R_not_transposed(params, board, image_points):
    """Write board @ R + t: with one point per row, R X is board @ R.T."""
    from labkit.geometry import R_from_rvec

    params = np.asarray(params, dtype=float)
    board = np.asarray(board, dtype=float)
    fx, fy, cx, cy, k1, k2 = params[:6]
    out = []
    for v, q in enumerate(image_points):
        rvec, tvec = params[6 + 6 * v : 9 + 6 * v], params[9 + 6 * v : 12 + 6 * v]
        p = board @ R_from_rvec(rvec) + tvec
        x, y = p[:, 0] / p[:, 2], p[:, 1] / p[:, 2]
        r2 = x**2 + y**2
        s = 1 + k1 * r2 + k2 * r2**2
        pred = np.column_stack([fx * x * s + cx, fy * y * s + cy])
        out.append((np.asarray(q, dtype=float) - pred).ravel())
    return np.concatenate(out)


def zhang_residuals__first_pose_only(params, board, image_points):
    """Use the first view's pose for every view."""
    from labkit.geometry import R_from_rvec

    params = np.asarray(params, dtype=float)
    board = np.asarray(board, dtype=float)
    fx, fy, cx, cy, k1, k2 = params[:6]
    out = []
    for q in image_points:
        rvec, tvec = params[6:9], params[9:12]
        p = board @ R_from_rvec(rvec).T + tvec
        x, y = p[:, 0] / p[:, 2], p[:, 1] / p[:, 2]
        r2 = x**2 + y**2
        s = 1 + k1 * r2 + k2 * r2**2
        pred = np.column_stack([fx * x * s + cx, fy * y * s + cy])
        out.append((np.asarray(q, dtype=float) - pred).ravel())
    return np.concatenate(out)


def zhang_residuals__r_not_squared(params, board, image_points):
    """Use s = 1 + k1 r + k2 r^2 with r2 = x^2 + y^2 read as r (r^2 where r^4 belongs)."""
    from labkit.geometry import R_from_rvec

    params = np.asarray(params, dtype=float)
    board = np.asarray(board, dtype=float)
    fx, fy, cx, cy, k1, k2 = params[:6]
    out = []
    for v, q in enumerate(image_points):
        rvec, tvec = params[6 + 6 * v : 9 + 6 * v], params[9 + 6 * v : 12 + 6 * v]
        p = board @ R_from_rvec(rvec).T + tvec
        x, y = p[:, 0] / p[:, 2], p[:, 1] / p[:, 2]
        r = np.sqrt(x**2 + y**2)
        s = 1 + k1 * r + k2 * r**2
        pred = np.column_stack([fx * x * s + cx, fy * y * s + cy])
        out.append((np.asarray(q, dtype=float) - pred).ravel())
    return np.concatenate(out)
