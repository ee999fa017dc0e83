"""Lab 07's mistake catalogue: the wrong implementations students really write.

One function per mistake, named ``<exercise>__<mistake>``, with the exercise's signature.
Each is self-contained (NumPy as ``np`` and imports in its body, no other exercise):
``tests/test_mistakes.py`` pastes its source into the master notebook, renamed to the
exercise, to check that the grader takes points off and that its feedback names the mistake.
The catalogue itself (what the message must name, the sentence that recognises each
mistake) is in :mod:`.spec`.
"""

from __future__ import annotations

import numpy as np


# --------------------------------------------------------------- 1 cylinder_to_fisheye
def cylinder_to_fisheye__atan_quotient(q_cyl, f, cx, cy):
    """Eq. 3 as printed: ``arctan(rho / cos)`` loses the quadrant beyond 90 degrees."""
    q = np.asarray(q_cyl, dtype=float)
    a = q[:, 0] / f
    rho = np.sqrt((q[:, 1] / f) ** 2 + np.sin(a) ** 2)
    with np.errstate(invalid="ignore", divide="ignore"):
        theta = np.arctan(rho / np.cos(a))  # Eq. 3 as printed
        lam = np.where(rho > 0, theta / np.where(rho > 0, rho, 1.0), 1.0)
    return np.column_stack([cx + f * lam * np.sin(a), cy + lam * q[:, 1]])


def cylinder_to_fisheye__no_principal_point(q_cyl, f, cx, cy):
    """Forget to add the principal point."""
    q = np.asarray(q_cyl, dtype=float)
    a = q[:, 0] / f
    rho = np.sqrt((q[:, 1] / f) ** 2 + np.sin(a) ** 2)
    theta = np.arctan2(rho, np.cos(a))
    lam = np.where(rho > 0, theta / np.where(rho > 0, rho, 1.0), 1.0)
    return np.column_stack([f * lam * np.sin(a), lam * q[:, 1]])


def cylinder_to_fisheye__nan_on_the_axis(q_cyl, f, cx, cy):
    """Divide by rho without its limit: NaN on the optical axis."""
    q = np.asarray(q_cyl, dtype=float)
    a = q[:, 0] / f
    rho = np.sqrt((q[:, 1] / f) ** 2 + np.sin(a) ** 2)
    with np.errstate(invalid="ignore", divide="ignore"):
        lam = np.arctan2(rho, np.cos(a)) / rho  # 0 / 0 on the optical axis
    return np.column_stack([cx + f * lam * np.sin(a), cy + lam * q[:, 1]])


def cylinder_to_fisheye__pinhole_instead_of_fisheye(q_cyl, f, cx, cy):
    """Project the ray with a pinhole, ``r = f tan(theta)``."""
    q = np.asarray(q_cyl, dtype=float)
    a = q[:, 0] / f
    X, Y, Z = np.sin(a), q[:, 1] / f, np.cos(a)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.column_stack([cx + f * X / Z, cy + f * Y / Z])  # a pinhole, not a fisheye


# --------------------------------------------------------------- 2 equidistant_cylinder_map
def equidistant_cylinder_map__rotation_transposed(width, height, f, cx, cy, R_cam_level):
    """Apply ``R_cam_level.T`` instead of ``R_cam_level``."""
    import numpy as np

    R = np.asarray(R_cam_level, dtype=float).T  # level <- camera instead of camera <- level
    jj, ii = np.meshgrid(np.arange(width, dtype=float), np.arange(height, dtype=float))
    a = (jj - (width - 1) / 2) / f
    d = np.stack([np.sin(a), (ii - (height - 1) / 2) / f, np.cos(a)], axis=-1)
    v = d @ R.T
    theta = np.arctan2(np.hypot(v[..., 0], v[..., 1]), v[..., 2])
    phi = np.arctan2(v[..., 1], v[..., 0])
    return cx + f * theta * np.cos(phi), cy + f * theta * np.sin(phi)


def equidistant_cylinder_map__half_pixel_centre(width, height, f, cx, cy, R_cam_level):
    """Centre the grid at ``W / 2`` instead of ``(W - 1) / 2``."""
    import numpy as np

    R = np.asarray(R_cam_level, dtype=float)
    jj, ii = np.meshgrid(np.arange(width, dtype=float), np.arange(height, dtype=float))
    a = (jj - width / 2) / f  # the middle of a W-pixel image is (W - 1) / 2
    d = np.stack([np.sin(a), (ii - height / 2) / f, np.cos(a)], axis=-1)
    v = d @ R.T
    theta = np.arctan2(np.hypot(v[..., 0], v[..., 1]), v[..., 2])
    phi = np.arctan2(v[..., 1], v[..., 0])
    return cx + f * theta * np.cos(phi), cy + f * theta * np.sin(phi)


def equidistant_cylinder_map__rotation_ignored(width, height, f, cx, cy, R_cam_level):
    """Forget the levelling rotation."""
    import numpy as np

    jj, ii = np.meshgrid(np.arange(width, dtype=float), np.arange(height, dtype=float))
    a = (jj - (width - 1) / 2) / f
    X, Y, Z = np.sin(a), (ii - (height - 1) / 2) / f, np.cos(a)  # R_cam_level forgotten
    theta = np.arctan2(np.hypot(X, Y), Z)
    phi = np.arctan2(Y, X)
    return cx + f * theta * np.cos(phi), cy + f * theta * np.sin(phi)


def equidistant_cylinder_map__meshgrid_swapped(width, height, f, cx, cy, R_cam_level):
    """Swap meshgrid's outputs (columns for rows)."""
    import numpy as np

    R = np.asarray(R_cam_level, dtype=float)
    ii, jj = np.meshgrid(np.arange(width, dtype=float), np.arange(height, dtype=float))
    a = (ii - (width - 1) / 2) / f  # meshgrid's outputs swapped: maps of shape (H, W) but
    d = np.stack([np.sin(a), (jj - (height - 1) / 2) / f, np.cos(a)], axis=-1)
    v = d @ R.T
    theta = np.arctan2(np.hypot(v[..., 0], v[..., 1]), v[..., 2])
    phi = np.arctan2(v[..., 1], v[..., 0])
    return (cx + f * theta * np.cos(phi)).T, (cy + f * theta * np.sin(phi)).T


# --------------------------------------------------------------- 3 fit_affine_lstsq
def fit_affine_lstsq__inverse_direction(src, dst):
    """Fit the map from dst to src."""
    import numpy as np

    s, d = np.asarray(dst, dtype=float), np.asarray(src, dtype=float)  # the wrong way round
    X = np.column_stack([s, np.ones(len(s))])
    sol, *_ = np.linalg.lstsq(X, d, rcond=None)
    return sol.T


def fit_affine_lstsq__three_points_only(src, dst):
    """Solve exactly through the first three correspondences."""
    import numpy as np

    s, d = np.asarray(src, dtype=float)[:3], np.asarray(dst, dtype=float)[:3]
    X = np.column_stack([s, np.ones(3)])
    return np.linalg.solve(X, d).T  # exact through three points, the rest ignored


def fit_affine_lstsq__lstsq_layout(src, dst):
    """Return lstsq's (3, 2) solution instead of its transpose."""
    import numpy as np

    s, d = np.asarray(src, dtype=float), np.asarray(dst, dtype=float)
    X = np.column_stack([s, np.ones(len(s))])
    sol, *_ = np.linalg.lstsq(X, d, rcond=None)
    return sol  # (3, 2): lstsq's layout, not A


def fit_affine_lstsq__no_translation(src, dst):
    """Leave out the column of ones: no translation."""
    import numpy as np

    s, d = np.asarray(src, dtype=float), np.asarray(dst, dtype=float)
    sol, *_ = np.linalg.lstsq(s, d, rcond=None)  # no column of ones: no translation
    return np.column_stack([sol.T, np.zeros(2)])


# --------------------------------------------------------------- 4 ransac_affine_samples
def ransac_affine_samples__no_refit(src, dst, samples, threshold):
    """Return the winning sample's exact map, not refitted."""
    import numpy as np

    s, d = np.asarray(src, dtype=float), np.asarray(dst, dtype=float)
    best, best_A, best_mask = -1, None, None
    for idx in np.asarray(samples):
        X = np.column_stack([s[idx], np.ones(3)])
        if abs(np.linalg.det(X)) < 1e-9:
            continue
        A = np.linalg.solve(X, d[idx]).T
        mask = np.linalg.norm(d - (s @ A[:, :2].T + A[:, 2]), axis=1) <= threshold
        if mask.sum() > best:
            best, best_A, best_mask = int(mask.sum()), A, mask
    return best_A, best_mask  # the winning sample's exact map, never refitted


def ransac_affine_samples__squared_distance(src, dst, samples, threshold):
    """Compare the squared distance with the threshold."""
    import numpy as np

    s, d = np.asarray(src, dtype=float), np.asarray(dst, dtype=float)
    best, best_mask = -1, None
    for idx in np.asarray(samples):
        X = np.column_stack([s[idx], np.ones(3)])
        if abs(np.linalg.det(X)) < 1e-9:
            continue
        A = np.linalg.solve(X, d[idx]).T
        err2 = ((d - (s @ A[:, :2].T + A[:, 2])) ** 2).sum(axis=1)
        mask = err2 <= threshold  # squared distance against a threshold in pixels
        if mask.sum() > best:
            best, best_mask = int(mask.sum()), mask
    X = np.column_stack([s[best_mask], np.ones(best)])
    sol, *_ = np.linalg.lstsq(X, d[best_mask], rcond=None)
    return sol.T, best_mask


def ransac_affine_samples__last_of_equals(src, dst, samples, threshold):
    """Keep the last of equally good samples (``>=``)."""
    import numpy as np

    s, d = np.asarray(src, dtype=float), np.asarray(dst, dtype=float)
    best, best_mask = -1, None
    for idx in np.asarray(samples):
        X = np.column_stack([s[idx], np.ones(3)])
        if abs(np.linalg.det(X)) < 1e-9:
            continue
        A = np.linalg.solve(X, d[idx]).T
        mask = np.linalg.norm(d - (s @ A[:, :2].T + A[:, 2]), axis=1) <= threshold
        if mask.sum() >= best:  # ">=": a later sample with as many inliers wins
            best, best_mask = int(mask.sum()), mask
    X = np.column_stack([s[best_mask], np.ones(best)])
    sol, *_ = np.linalg.lstsq(X, d[best_mask], rcond=None)
    return sol.T, best_mask


def ransac_affine_samples__mask_after_refit(src, dst, samples, threshold):
    """Recompute the inlier mask with the refitted map."""
    import numpy as np

    s, d = np.asarray(src, dtype=float), np.asarray(dst, dtype=float)
    best, best_mask = -1, None
    for idx in np.asarray(samples):
        X = np.column_stack([s[idx], np.ones(3)])
        if abs(np.linalg.det(X)) < 1e-9:
            continue
        A = np.linalg.solve(X, d[idx]).T
        mask = np.linalg.norm(d - (s @ A[:, :2].T + A[:, 2]), axis=1) <= threshold
        if mask.sum() > best:
            best, best_mask = int(mask.sum()), mask
    X = np.column_stack([s[best_mask], np.ones(best)])
    sol, *_ = np.linalg.lstsq(X, d[best_mask], rcond=None)
    A = sol.T
    mask = np.linalg.norm(d - (s @ A[:, :2].T + A[:, 2]), axis=1) <= threshold
    return A, mask  # the mask recomputed with the refitted map, not the consensus set


def ransac_affine_samples__collinear_lstsq(src, dst, samples, threshold):
    """Fit every sample with lstsq, collinear ones included (no skip)."""
    import numpy as np

    s, d = np.asarray(src, dtype=float), np.asarray(dst, dtype=float)
    best, best_mask = -1, None
    for idx in np.asarray(samples):
        X = np.column_stack([s[idx], np.ones(3)])
        sol, *_ = np.linalg.lstsq(X, d[idx], rcond=None)  # "fits" collinear samples too
        A = sol.T
        mask = np.linalg.norm(d - (s @ A[:, :2].T + A[:, 2]), axis=1) <= threshold
        if mask.sum() > best:
            best, best_mask = int(mask.sum()), mask
    X = np.column_stack([s[best_mask], np.ones(best)])
    sol, *_ = np.linalg.lstsq(X, d[best_mask], rcond=None)
    return sol.T, best_mask


def ransac_affine_samples__indices(src, dst, samples, threshold):
    """Return the inliers' indices instead of a boolean mask."""
    import numpy as np

    s, d = np.asarray(src, dtype=float), np.asarray(dst, dtype=float)
    best, best_mask = -1, None
    for idx in np.asarray(samples):
        X = np.column_stack([s[idx], np.ones(3)])
        if abs(np.linalg.det(X)) < 1e-9:
            continue
        A = np.linalg.solve(X, d[idx]).T
        mask = np.linalg.norm(d - (s @ A[:, :2].T + A[:, 2]), axis=1) <= threshold
        if mask.sum() > best:
            best, best_mask = int(mask.sum()), mask
    X = np.column_stack([s[best_mask], np.ones(best)])
    sol, *_ = np.linalg.lstsq(X, d[best_mask], rcond=None)
    inliers = np.flatnonzero(np.asarray(best_mask))  # indices, not a bool mask
    return sol.T, inliers


# --------------------------------------------------------------- 5 ring_residuals
def ring_residuals__no_full_turn(params, matches):
    """Close the ring on ``A_0`` without the full turn ``W``."""
    import numpy as np

    x = np.asarray(params, dtype=float)
    n = len(matches)
    A = [np.eye(2, 3)] + [x[6 * k : 6 * k + 6].reshape(2, 3) for k in range(n - 1)]
    A.append(np.eye(2, 3))  # camera 0 again, but not one turn (W) further on
    out = []
    for k, (p, q) in enumerate(matches):
        p, q = np.asarray(p, dtype=float), np.asarray(q, dtype=float)
        out.append((q @ A[k + 1][:, :2].T + A[k + 1][:, 2]) - (p @ A[k][:, :2].T + A[k][:, 2]))
    return np.vstack(out)


def ring_residuals__sign_flipped(params, matches):
    """Camera k minus camera k + 1."""
    import numpy as np

    x = np.asarray(params, dtype=float)
    n = len(matches)
    A = [np.eye(2, 3)] + [x[6 * k : 6 * k + 6].reshape(2, 3) for k in range(n - 1)]
    A.append(np.array([[1.0, 0.0, x[-1]], [0.0, 1.0, 0.0]]))
    out = []
    for k, (p, q) in enumerate(matches):
        p, q = np.asarray(p, dtype=float), np.asarray(q, dtype=float)
        out.append((p @ A[k][:, :2].T + A[k][:, 2]) - (q @ A[k + 1][:, :2].T + A[k + 1][:, 2]))
    return np.vstack(out)


def ring_residuals__column_major(params, matches):
    """Unpack each map's six numbers column by column."""
    import numpy as np

    x = np.asarray(params, dtype=float)
    n = len(matches)
    A = [np.eye(2, 3)] + [x[6 * k : 6 * k + 6].reshape(3, 2).T for k in range(n - 1)]
    A.append(np.array([[1.0, 0.0, x[-1]], [0.0, 1.0, 0.0]]))
    out = []
    for k, (p, q) in enumerate(matches):
        p, q = np.asarray(p, dtype=float), np.asarray(q, dtype=float)
        out.append((q @ A[k + 1][:, :2].T + A[k + 1][:, 2]) - (p @ A[k][:, :2].T + A[k][:, 2]))
    return np.vstack(out)


def ring_residuals__closing_pair_dropped(params, matches):
    """Leave the closing pair out."""
    import numpy as np

    x = np.asarray(params, dtype=float)
    n = len(matches)
    A = [np.eye(2, 3)] + [x[6 * k : 6 * k + 6].reshape(2, 3) for k in range(n - 1)]
    out = []
    for k, (p, q) in enumerate(matches[:-1]):  # the closing pair left out: no constraint
        p, q = np.asarray(p, dtype=float), np.asarray(q, dtype=float)
        out.append((q @ A[k + 1][:, :2].T + A[k + 1][:, 2]) - (p @ A[k][:, :2].T + A[k][:, 2]))
    return np.vstack(out)


def ring_residuals__closing_minus_W(params, matches):
    """Close the ring one turn to the left, ``[[1, 0, -W], [0, 1, 0]]``."""
    import numpy as np

    x = np.asarray(params, dtype=float)
    n = len(matches)
    A = [np.eye(2, 3)] + [x[6 * k : 6 * k + 6].reshape(2, 3) for k in range(n - 1)]
    A.append(np.array([[1.0, 0.0, -x[-1]], [0.0, 1.0, 0.0]]))  # -W: one turn to the left
    out = []
    for k, (p, q) in enumerate(matches):
        p, q = np.asarray(p, dtype=float), np.asarray(q, dtype=float)
        out.append((q @ A[k + 1][:, :2].T + A[k + 1][:, 2]) - (p @ A[k][:, :2].T + A[k][:, 2]))
    return np.vstack(out)


# --------------------------------------------------------------- 6 feather_blend
def feather_blend__image_order(left, right, left_valid, right_valid):
    """Ramp the weights the wrong way (Eq. 6's images swapped)."""
    import numpy as np

    L, R = np.asarray(left, dtype=float), np.asarray(right, dtype=float)
    lv, rv = np.asarray(left_valid, bool), np.asarray(right_valid, bool)
    out = np.where(lv, L, 0.0) + np.where(rv & ~lv, R, 0.0)
    for r in range(L.shape[0]):
        cols = np.flatnonzero(lv[r] & rv[r])
        if cols.size:
            s, e = cols[0], cols[-1]
            w = (np.arange(s, e + 1) - s + 0.5) / (e - s + 1)
            out[r, s : e + 1] = w * L[r, s : e + 1] + (1 - w) * R[r, s : e + 1]  # I1 = left
    return out


def feather_blend__no_half_pixel(left, right, left_valid, right_valid):
    """Measure d from the first pixel's centre (weights not symmetric)."""
    import numpy as np

    L, R = np.asarray(left, dtype=float), np.asarray(right, dtype=float)
    lv, rv = np.asarray(left_valid, bool), np.asarray(right_valid, bool)
    out = np.where(lv, L, 0.0) + np.where(rv & ~lv, R, 0.0)
    for r in range(L.shape[0]):
        cols = np.flatnonzero(lv[r] & rv[r])
        if cols.size:
            s, e = cols[0], cols[-1]
            w = (np.arange(s, e + 1) - s) / (e - s + 1)  # d_i from the first pixel's centre
            out[r, s : e + 1] = w * R[r, s : e + 1] + (1 - w) * L[r, s : e + 1]
    return out


def feather_blend__ramp_zero_to_one(left, right, left_valid, right_valid):
    """Ramp from exactly 0 to exactly 1 across the overlap, ``(x - s) / (n - 1)``."""
    import numpy as np

    L, R = np.asarray(left, dtype=float), np.asarray(right, dtype=float)
    lv, rv = np.asarray(left_valid, bool), np.asarray(right_valid, bool)
    out = np.where(lv, L, 0.0) + np.where(rv & ~lv, R, 0.0)
    for r in range(L.shape[0]):
        cols = np.flatnonzero(lv[r] & rv[r])
        if cols.size:
            s, e = cols[0], cols[-1]
            w = (np.arange(s, e + 1) - s) / (e - s)  # 0 at the first pixel, 1 at the last
            out[r, s : e + 1] = w * R[r, s : e + 1] + (1 - w) * L[r, s : e + 1]
    return out


def feather_blend__one_run_for_all_rows(left, right, left_valid, right_valid):
    """One overlap for the whole image instead of one per row."""
    import numpy as np

    L, R = np.asarray(left, dtype=float), np.asarray(right, dtype=float)
    lv, rv = np.asarray(left_valid, bool), np.asarray(right_valid, bool)
    both = lv & rv
    out = np.where(lv, L, 0.0) + np.where(rv & ~lv, R, 0.0)
    cols = np.flatnonzero(both.any(axis=0))  # one run for the whole image, not per row
    s, e = cols[0], cols[-1]
    w = (np.arange(s, e + 1) - s + 0.5) / (e - s + 1)
    blend = w * R[:, s : e + 1] + (1 - w) * L[:, s : e + 1]
    out[:, s : e + 1] = np.where(both[:, s : e + 1], blend, out[:, s : e + 1])
    return out


def feather_blend__plain_average(left, right, left_valid, right_valid):
    """Average the two images in the overlap."""
    import numpy as np

    L, R = np.asarray(left, dtype=float), np.asarray(right, dtype=float)
    lv, rv = np.asarray(left_valid, bool), np.asarray(right_valid, bool)
    out = np.where(lv, L, 0.0) + np.where(rv & ~lv, R, 0.0)
    both = lv & rv
    return np.where(both, 0.5 * (L + R), out)  # a plain average: a step at both ends


# --------------------------------------------------------------- 7 polar_map
def polar_map__atan_quotient(strip_width, strip_height, size, r_inner, r_outer):
    """Eq. 8 as printed: ``arctan(y / x)``."""
    import numpy as np

    y, x = np.mgrid[0:size, 0:size].astype(float) - (size - 1) / 2
    r = np.hypot(x, y)
    with np.errstate(invalid="ignore", divide="ignore"):
        th = np.mod(np.arctan(y / x), 2 * np.pi)  # Eq. 8 as printed: atan(y / x)
    u = th / (2 * np.pi) * (strip_width - 1)
    v = (r_outer - r) / (r_outer - r_inner) * (strip_height - 1)
    inside = (r >= r_inner) & (r <= r_outer)
    return np.where(inside, np.nan_to_num(u), -1.0), np.where(inside, v, -1.0)


def polar_map__negative_angles(strip_width, strip_height, size, r_inner, r_outer):
    """Keep arctan2's negative angles."""
    import numpy as np

    y, x = np.mgrid[0:size, 0:size].astype(float) - (size - 1) / 2
    r = np.hypot(x, y)
    th = np.arctan2(y, x)  # in (-pi, pi]: negative columns for the upper half
    u = th / (2 * np.pi) * (strip_width - 1)
    v = (r_outer - r) / (r_outer - r_inner) * (strip_height - 1)
    inside = (r >= r_inner) & (r <= r_outer)
    return np.where(inside, u, -1.0), np.where(inside, v, -1.0)


def polar_map__radius_not_flipped(strip_width, strip_height, size, r_inner, r_outer):
    """Put the strip's top row on the inner circle."""
    import numpy as np

    y, x = np.mgrid[0:size, 0:size].astype(float) - (size - 1) / 2
    r = np.hypot(x, y)
    th = np.mod(np.arctan2(y, x), 2 * np.pi)
    u = th / (2 * np.pi) * (strip_width - 1)
    v = (r - r_inner) / (r_outer - r_inner) * (strip_height - 1)  # sky at the centre
    inside = (r >= r_inner) & (r <= r_outer)
    return np.where(inside, u, -1.0), np.where(inside, v, -1.0)


def polar_map__full_width(strip_width, strip_height, size, r_inner, r_outer):
    """Scale the angle by W instead of W - 1."""
    import numpy as np

    y, x = np.mgrid[0:size, 0:size].astype(float) - (size - 1) / 2
    r = np.hypot(x, y)
    th = np.mod(np.arctan2(y, x), 2 * np.pi)
    u = th / (2 * np.pi) * strip_width  # the last column repeats the first: W - 1 steps
    v = (r_outer - r) / (r_outer - r_inner) * (strip_height - 1)
    inside = (r >= r_inner) & (r <= r_outer)
    return np.where(inside, u, -1.0), np.where(inside, v, -1.0)


def polar_map__half_pixel_centre(strip_width, strip_height, size, r_inner, r_outer):
    """Centre the view at ``S / 2``."""
    import numpy as np

    y, x = np.mgrid[0:size, 0:size].astype(float) - size / 2  # centre at size / 2
    r = np.hypot(x, y)
    th = np.mod(np.arctan2(y, x), 2 * np.pi)
    u = th / (2 * np.pi) * (strip_width - 1)
    v = (r_outer - r) / (r_outer - r_inner) * (strip_height - 1)
    inside = (r >= r_inner) & (r <= r_outer)
    return np.where(inside, u, -1.0), np.where(inside, v, -1.0)


# --------------------------------------------------------------- 8 compose_maps
def compose_maps__nearest_neighbour(outer_x, outer_y, inner_x, inner_y):
    """Round to the nearest pixel instead of bilinear interpolation."""
    import numpy as np

    ox, oy = np.asarray(outer_x, dtype=float), np.asarray(outer_y, dtype=float)
    ix, iy = np.asarray(inner_x, dtype=float), np.asarray(inner_y, dtype=float)
    h, w = ix.shape
    ok = (ox >= 0) & (ox <= w - 1) & (oy >= 0) & (oy <= h - 1)
    c = np.where(ok, np.rint(ox), 0).astype(int)  # nearest pixel instead of bilinear
    r = np.where(ok, np.rint(oy), 0).astype(int)
    return np.where(ok, ix[r, c], -1.0), np.where(ok, iy[r, c], -1.0)


def compose_maps__rows_and_columns(outer_x, outer_y, inner_x, inner_y):
    """Index the inner maps ``[x, y]`` instead of ``[y, x]``."""
    import numpy as np

    ox, oy = np.asarray(outer_x, dtype=float), np.asarray(outer_y, dtype=float)
    ix, iy = np.asarray(inner_x, dtype=float), np.asarray(inner_y, dtype=float)
    h, w = ix.shape
    ok = (ox >= 0) & (ox <= w - 1) & (oy >= 0) & (oy <= h - 1)
    x, y = np.where(ok, ox, 0.0), np.where(ok, oy, 0.0)
    x0 = np.minimum(np.floor(x).astype(int), w - 1)
    y0 = np.minimum(np.floor(y).astype(int), h - 1)
    x1, y1 = np.minimum(x0 + 1, w - 1), np.minimum(y0 + 1, h - 1)
    a, b = x - x0, y - y0

    def sample(m):
        # m[x, y]: the column position used as the row index (square maps only)
        return (
            (1 - a) * (1 - b) * m[x0, y0]
            + a * (1 - b) * m[x1, y0]
            + (1 - a) * b * m[x0, y1]
            + a * b * m[x1, y1]
        )

    return np.where(ok, sample(ix), -1.0), np.where(ok, sample(iy), -1.0)


def compose_maps__strict_bounds(outer_x, outer_y, inner_x, inner_y):
    """Use ``<`` instead of ``<=``: the last row and column count as outside."""
    import numpy as np

    ox, oy = np.asarray(outer_x, dtype=float), np.asarray(outer_y, dtype=float)
    ix, iy = np.asarray(inner_x, dtype=float), np.asarray(inner_y, dtype=float)
    h, w = ix.shape
    ok = (ox >= 0) & (ox < w - 1) & (oy >= 0) & (oy < h - 1)  # x = w - 1 is inside
    x, y = np.where(ok, ox, 0.0), np.where(ok, oy, 0.0)
    x0 = np.minimum(np.floor(x).astype(int), w - 1)
    y0 = np.minimum(np.floor(y).astype(int), h - 1)
    x1, y1 = np.minimum(x0 + 1, w - 1), np.minimum(y0 + 1, h - 1)
    a, b = x - x0, y - y0

    def sample(m):
        return (
            (1 - a) * (1 - b) * m[y0, x0]
            + a * (1 - b) * m[y0, x1]
            + (1 - a) * b * m[y1, x0]
            + a * b * m[y1, x1]
        )

    return np.where(ok, sample(ix), -1.0), np.where(ok, sample(iy), -1.0)


def compose_maps__shape_swapped(outer_x, outer_y, inner_x, inner_y):
    """Read the inner maps' shape as ``(w, h)``: right only for square maps."""
    import numpy as np

    ox, oy = np.asarray(outer_x, dtype=float), np.asarray(outer_y, dtype=float)
    ix, iy = np.asarray(inner_x, dtype=float), np.asarray(inner_y, dtype=float)
    w, h = ix.shape  # the shape is (rows, columns) = (h, w)
    ok = (ox >= 0) & (ox <= w - 1) & (oy >= 0) & (oy <= h - 1)
    x, y = np.where(ok, ox, 0.0), np.where(ok, oy, 0.0)
    x0 = np.minimum(np.floor(x).astype(int), w - 1)
    y0 = np.minimum(np.floor(y).astype(int), h - 1)
    x1, y1 = np.minimum(x0 + 1, w - 1), np.minimum(y0 + 1, h - 1)
    a, b = x - x0, y - y0

    def sample(m):
        return (
            (1 - a) * (1 - b) * m[y0, x0]
            + a * (1 - b) * m[y0, x1]
            + (1 - a) * b * m[y1, x0]
            + a * b * m[y1, x1]
        )

    return np.where(ok, sample(ix), -1.0), np.where(ok, sample(iy), -1.0)


def compose_maps__no_outside(outer_x, outer_y, inner_x, inner_y):
    """Clamp positions outside the inner maps instead of marking -1."""
    import numpy as np

    ox, oy = np.asarray(outer_x, dtype=float), np.asarray(outer_y, dtype=float)
    ix, iy = np.asarray(inner_x, dtype=float), np.asarray(inner_y, dtype=float)
    h, w = ix.shape
    x, y = np.clip(ox, 0, w - 1), np.clip(oy, 0, h - 1)  # clamps instead of marking -1
    x0 = np.minimum(np.floor(x).astype(int), w - 1)
    y0 = np.minimum(np.floor(y).astype(int), h - 1)
    x1, y1 = np.minimum(x0 + 1, w - 1), np.minimum(y0 + 1, h - 1)
    a, b = x - x0, y - y0

    def sample(m):
        return (
            (1 - a) * (1 - b) * m[y0, x0]
            + a * (1 - b) * m[y0, x1]
            + (1 - a) * b * m[y1, x0]
            + a * b * m[y1, x1]
        )

    return sample(ix), sample(iy)


def compose_maps__wrong_order(outer_x, outer_y, inner_x, inner_y):
    """Sample the outer maps at the inner maps' positions."""
    import numpy as np

    ox, oy = np.asarray(outer_x, dtype=float), np.asarray(outer_y, dtype=float)
    ix, iy = np.asarray(inner_x, dtype=float), np.asarray(inner_y, dtype=float)
    h, w = ox.shape  # the outer maps sampled at the inner maps' positions
    x, y = ix, iy
    ok = (x >= 0) & (x <= w - 1) & (y >= 0) & (y <= h - 1)
    x, y = np.where(ok, x, 0.0), np.where(ok, y, 0.0)
    x0 = np.minimum(np.floor(x).astype(int), w - 1)
    y0 = np.minimum(np.floor(y).astype(int), h - 1)
    x1, y1 = np.minimum(x0 + 1, w - 1), np.minimum(y0 + 1, h - 1)
    a, b = x - x0, y - y0

    def sample(m):
        return (
            (1 - a) * (1 - b) * m[y0, x0]
            + a * (1 - b) * m[y0, x1]
            + (1 - a) * b * m[y1, x0]
            + a * b * m[y1, x1]
        )

    return np.where(ok, sample(ox), -1.0), np.where(ok, sample(oy), -1.0)
