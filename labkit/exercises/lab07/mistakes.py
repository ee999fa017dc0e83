"""Lab 07's mistake catalogue: the wrong implementations students really write.

Every exercise of :mod:`labkit.exercises.lab07.spec` lists its typical mistakes here, as
code with the exercise's signature. Each must lose points on the exercise's cases and be
named by the feedback: ``names`` are the words the message must contain, ``explain`` is the
sentence the comparison adds when an answer matches the mistake's output (value-free, so it
is safe to show for hidden cases too). ``tests/test_lab07.py`` checks both for every entry.

The implementations are self-contained (NumPy as ``np``, imports in their bodies), so their
source can be pasted into a notebook to test the grader end to end.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = ["CataloguedMistake", "MISTAKES"]


@dataclass(frozen=True)
class CataloguedMistake:
    """A wrong implementation, what the feedback must name, and the sentence that names it.

    Mirrors the fields of the lab format's mistake entries (name, implementation, names,
    explain, public, note); ``public=False`` marks a mistake only the hidden cases catch.
    """

    name: str
    implementation: Callable[..., Any]
    names: tuple[str, ...]
    explain: str
    public: bool = True
    note: str = ""


# --------------------------------------------------------------- 1 cylinder_to_fisheye
def _c2f_atan(q_cyl, f, cx, cy):
    q = np.asarray(q_cyl, dtype=float)
    a = q[:, 0] / f
    rho = np.sqrt((q[:, 1] / f) ** 2 + np.sin(a) ** 2)
    with np.errstate(invalid="ignore", divide="ignore"):
        theta = np.arctan(rho / np.cos(a))  # Eq. 3 as printed
        lam = np.where(rho > 0, theta / np.where(rho > 0, rho, 1.0), 1.0)
    return np.column_stack([cx + f * lam * np.sin(a), cy + lam * q[:, 1]])


def _c2f_no_centre(q_cyl, f, cx, cy):
    q = np.asarray(q_cyl, dtype=float)
    a = q[:, 0] / f
    rho = np.sqrt((q[:, 1] / f) ** 2 + np.sin(a) ** 2)
    theta = np.arctan2(rho, np.cos(a))
    lam = np.where(rho > 0, theta / np.where(rho > 0, rho, 1.0), 1.0)
    return np.column_stack([f * lam * np.sin(a), lam * q[:, 1]])


def _c2f_nan_axis(q_cyl, f, cx, cy):
    q = np.asarray(q_cyl, dtype=float)
    a = q[:, 0] / f
    rho = np.sqrt((q[:, 1] / f) ** 2 + np.sin(a) ** 2)
    with np.errstate(invalid="ignore", divide="ignore"):
        lam = np.arctan2(rho, np.cos(a)) / rho  # 0 / 0 on the optical axis
    return np.column_stack([cx + f * lam * np.sin(a), cy + lam * q[:, 1]])


def _c2f_pinhole(q_cyl, f, cx, cy):
    q = np.asarray(q_cyl, dtype=float)
    a = q[:, 0] / f
    X, Y, Z = np.sin(a), q[:, 1] / f, np.cos(a)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.column_stack([cx + f * X / Z, cy + f * Y / Z])  # a pinhole, not a fisheye


# --------------------------------------------------------------- 2 equidistant_cylinder_map
def _ecm_transposed_R(width, height, f, cx, cy, R_cam_level):
    import numpy as np

    R = np.asarray(R_cam_level, dtype=float).T  # level <- camera instead of camera <- level
    jj, ii = np.meshgrid(np.arange(width, dtype=float), np.arange(height, dtype=float))
    a = (jj - (width - 1) / 2) / f
    d = np.stack([np.sin(a), (ii - (height - 1) / 2) / f, np.cos(a)], axis=-1)
    v = d @ R.T
    theta = np.arctan2(np.hypot(v[..., 0], v[..., 1]), v[..., 2])
    phi = np.arctan2(v[..., 1], v[..., 0])
    return cx + f * theta * np.cos(phi), cy + f * theta * np.sin(phi)


def _ecm_half_pixel(width, height, f, cx, cy, R_cam_level):
    import numpy as np

    R = np.asarray(R_cam_level, dtype=float)
    jj, ii = np.meshgrid(np.arange(width, dtype=float), np.arange(height, dtype=float))
    a = (jj - width / 2) / f  # the middle of a W-pixel image is (W - 1) / 2
    d = np.stack([np.sin(a), (ii - height / 2) / f, np.cos(a)], axis=-1)
    v = d @ R.T
    theta = np.arctan2(np.hypot(v[..., 0], v[..., 1]), v[..., 2])
    phi = np.arctan2(v[..., 1], v[..., 0])
    return cx + f * theta * np.cos(phi), cy + f * theta * np.sin(phi)


def _ecm_no_rotation(width, height, f, cx, cy, R_cam_level):
    import numpy as np

    jj, ii = np.meshgrid(np.arange(width, dtype=float), np.arange(height, dtype=float))
    a = (jj - (width - 1) / 2) / f
    X, Y, Z = np.sin(a), (ii - (height - 1) / 2) / f, np.cos(a)  # R_cam_level forgotten
    theta = np.arctan2(np.hypot(X, Y), Z)
    phi = np.arctan2(Y, X)
    return cx + f * theta * np.cos(phi), cy + f * theta * np.sin(phi)


def _ecm_swapped_axes(width, height, f, cx, cy, R_cam_level):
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
def _fa_inverse(src, dst):
    import numpy as np

    s, d = np.asarray(dst, dtype=float), np.asarray(src, dtype=float)  # the wrong way round
    X = np.column_stack([s, np.ones(len(s))])
    sol, *_ = np.linalg.lstsq(X, d, rcond=None)
    return sol.T


def _fa_three_points(src, dst):
    import numpy as np

    s, d = np.asarray(src, dtype=float)[:3], np.asarray(dst, dtype=float)[:3]
    X = np.column_stack([s, np.ones(3)])
    return np.linalg.solve(X, d).T  # exact through three points, the rest ignored


def _fa_transposed(src, dst):
    import numpy as np

    s, d = np.asarray(src, dtype=float), np.asarray(dst, dtype=float)
    X = np.column_stack([s, np.ones(len(s))])
    sol, *_ = np.linalg.lstsq(X, d, rcond=None)
    return sol  # (3, 2): lstsq's layout, not A


def _fa_no_offset(src, dst):
    import numpy as np

    s, d = np.asarray(src, dtype=float), np.asarray(dst, dtype=float)
    sol, *_ = np.linalg.lstsq(s, d, rcond=None)  # no column of ones: no translation
    return np.column_stack([sol.T, np.zeros(2)])


# --------------------------------------------------------------- 4 ransac_affine_samples
def _rs_no_refit(src, dst, samples, threshold):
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


def _rs_squared(src, dst, samples, threshold):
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


def _rs_last_tie(src, dst, samples, threshold):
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


def _rs_refit_mask(src, dst, samples, threshold):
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


# --------------------------------------------------------------- 5 ring_residuals
def _rr_no_turn(params, matches):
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


def _rr_sign(params, matches):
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


def _rr_column_major(params, matches):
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


def _rr_drift_free(params, matches):
    import numpy as np

    x = np.asarray(params, dtype=float)
    n = len(matches)
    A = [np.eye(2, 3)] + [x[6 * k : 6 * k + 6].reshape(2, 3) for k in range(n - 1)]
    out = []
    for k, (p, q) in enumerate(matches[:-1]):  # the closing pair left out: no constraint
        p, q = np.asarray(p, dtype=float), np.asarray(q, dtype=float)
        out.append((q @ A[k + 1][:, :2].T + A[k + 1][:, 2]) - (p @ A[k][:, :2].T + A[k][:, 2]))
    return np.vstack(out)


# --------------------------------------------------------------- 6 feather_blend
def _fb_wrong_order(left, right, left_valid, right_valid):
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


def _fb_no_half_pixel(left, right, left_valid, right_valid):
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


def _fb_whole_overlap(left, right, left_valid, right_valid):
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


def _fb_mean(left, right, left_valid, right_valid):
    import numpy as np

    L, R = np.asarray(left, dtype=float), np.asarray(right, dtype=float)
    lv, rv = np.asarray(left_valid, bool), np.asarray(right_valid, bool)
    out = np.where(lv, L, 0.0) + np.where(rv & ~lv, R, 0.0)
    both = lv & rv
    return np.where(both, 0.5 * (L + R), out)  # a plain average: a step at both ends


# --------------------------------------------------------------- 7 polar_map
def _pm_atan(strip_width, strip_height, size, r_inner, r_outer):
    import numpy as np

    y, x = np.mgrid[0:size, 0:size].astype(float) - (size - 1) / 2
    r = np.hypot(x, y)
    with np.errstate(invalid="ignore", divide="ignore"):
        th = np.mod(np.arctan(y / x), 2 * np.pi)  # Eq. 8 as printed: atan(y / x)
    u = th / (2 * np.pi) * (strip_width - 1)
    v = (r_outer - r) / (r_outer - r_inner) * (strip_height - 1)
    inside = (r >= r_inner) & (r <= r_outer)
    return np.where(inside, np.nan_to_num(u), -1.0), np.where(inside, v, -1.0)


def _pm_no_wrap(strip_width, strip_height, size, r_inner, r_outer):
    import numpy as np

    y, x = np.mgrid[0:size, 0:size].astype(float) - (size - 1) / 2
    r = np.hypot(x, y)
    th = np.arctan2(y, x)  # in (-pi, pi]: negative columns for the upper half
    u = th / (2 * np.pi) * (strip_width - 1)
    v = (r_outer - r) / (r_outer - r_inner) * (strip_height - 1)
    inside = (r >= r_inner) & (r <= r_outer)
    return np.where(inside, u, -1.0), np.where(inside, v, -1.0)


def _pm_no_flip(strip_width, strip_height, size, r_inner, r_outer):
    import numpy as np

    y, x = np.mgrid[0:size, 0:size].astype(float) - (size - 1) / 2
    r = np.hypot(x, y)
    th = np.mod(np.arctan2(y, x), 2 * np.pi)
    u = th / (2 * np.pi) * (strip_width - 1)
    v = (r - r_inner) / (r_outer - r_inner) * (strip_height - 1)  # sky at the centre
    inside = (r >= r_inner) & (r <= r_outer)
    return np.where(inside, u, -1.0), np.where(inside, v, -1.0)


def _pm_full_width(strip_width, strip_height, size, r_inner, r_outer):
    import numpy as np

    y, x = np.mgrid[0:size, 0:size].astype(float) - (size - 1) / 2
    r = np.hypot(x, y)
    th = np.mod(np.arctan2(y, x), 2 * np.pi)
    u = th / (2 * np.pi) * strip_width  # the last column repeats the first: W - 1 steps
    v = (r_outer - r) / (r_outer - r_inner) * (strip_height - 1)
    inside = (r >= r_inner) & (r <= r_outer)
    return np.where(inside, u, -1.0), np.where(inside, v, -1.0)


def _pm_half_pixel(strip_width, strip_height, size, r_inner, r_outer):
    import numpy as np

    y, x = np.mgrid[0:size, 0:size].astype(float) - size / 2  # centre at size / 2
    r = np.hypot(x, y)
    th = np.mod(np.arctan2(y, x), 2 * np.pi)
    u = th / (2 * np.pi) * (strip_width - 1)
    v = (r_outer - r) / (r_outer - r_inner) * (strip_height - 1)
    inside = (r >= r_inner) & (r <= r_outer)
    return np.where(inside, u, -1.0), np.where(inside, v, -1.0)


# --------------------------------------------------------------- 8 compose_maps
def _cm_nearest(outer_x, outer_y, inner_x, inner_y):
    import numpy as np

    ox, oy = np.asarray(outer_x, dtype=float), np.asarray(outer_y, dtype=float)
    ix, iy = np.asarray(inner_x, dtype=float), np.asarray(inner_y, dtype=float)
    h, w = ix.shape
    ok = (ox >= 0) & (ox <= w - 1) & (oy >= 0) & (oy <= h - 1)
    c = np.where(ok, np.rint(ox), 0).astype(int)  # nearest pixel instead of bilinear
    r = np.where(ok, np.rint(oy), 0).astype(int)
    return np.where(ok, ix[r, c], -1.0), np.where(ok, iy[r, c], -1.0)


def _cm_swapped_index(outer_x, outer_y, inner_x, inner_y):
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


def _cm_no_invalid(outer_x, outer_y, inner_x, inner_y):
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


def _cm_wrong_order(outer_x, outer_y, inner_x, inner_y):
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


M = CataloguedMistake
#: ``{exercise name: mistakes}``
MISTAKES: dict[str, tuple[CataloguedMistake, ...]] = {
    "cylinder_to_fisheye": (
        M(
            "atan_quotient",
            _c2f_atan,
            ("arctan2", "90"),
            "Right up to 90 degrees from the optical axis, wrong beyond: "
            "tan^-1(rho / cos(x_q / f)) (Eq. 3 as printed) loses the quadrant when cos < 0; "
            "use np.arctan2(rho, np.cos(x_q / f)).",
        ),
        M(
            "no_principal_point",
            _c2f_no_centre,
            ("principal point",),
            "The shape of the answer is right but it is centred on (0, 0): add the principal "
            "point (cx, cy) to (x_f, y_f).",
        ),
        M(
            "nan_on_the_axis",
            _c2f_nan_axis,
            ("optical axis",),
            "On the optical axis rho = 0 and lambda = theta / rho is 0 / 0; its limit is 1 "
            "(theta ~ rho there): np.where(rho > 0, theta / rho, 1.0).",
        ),
        M(
            "pinhole_instead_of_fisheye",
            _c2f_pinhole,
            ("pinhole",),
            "This is a pinhole projection, r = f tan(theta); the fisheye of Eqs. 1-4 is "
            "equidistant, r = f theta (x_f = f lambda sin(x_q / f) with lambda = theta / rho).",
        ),
    ),
    "equidistant_cylinder_map": (
        M(
            "rotation_transposed",
            _ecm_transposed_R,
            ("R_cam_level",),
            "The map is right for R = I and wrong when the camera is pitched: R_cam_level "
            "takes level-frame rays into the camera, v_cam = R_cam_level @ d (row-stacked: "
            "d @ R_cam_level.T); you applied its transpose.",
        ),
        M(
            "half_pixel_centre",
            _ecm_half_pixel,
            ("(W - 1) / 2",),
            "Off by half a pixel: the middle of a W-pixel row is (W - 1) / 2 (pixel 0's "
            "centre is at 0), not W / 2.",
        ),
        M(
            "rotation_ignored",
            _ecm_no_rotation,
            ("R_cam_level",),
            "Right only for a level camera: rotate each cylinder ray into the camera, "
            "v_cam = R_cam_level @ d, before projecting it.",
        ),
        M(
            "meshgrid_swapped",
            _ecm_swapped_axes,
            ("meshgrid",),
            "Columns and rows swapped: np.meshgrid(np.arange(width), np.arange(height)) gives "
            "(column, row) grids of shape (height, width); x_q comes from the columns.",
        ),
    ),
    "fit_affine_lstsq": (
        M(
            "inverse_direction",
            _fa_inverse,
            ("src", "dst"),
            "This maps dst onto src: fit dst ~ A [src, 1] (the design matrix is built from "
            "src, the right-hand side is dst).",
        ),
        M(
            "three_points_only",
            _fa_three_points,
            ("least squares",),
            "Exact through the first three correspondences and blind to the rest: solve the "
            "least squares problem over all of them (np.linalg.lstsq).",
        ),
        M(
            "lstsq_layout",
            _fa_transposed,
            ("transposed",),
            "lstsq returns a (3, 2) solution, one column per output coordinate: A is its "
            "transpose, (2, 3).",
        ),
        M(
            "no_translation",
            _fa_no_offset,
            ("column of ones",),
            "No translation: the design matrix needs a column of ones, [u, v, 1], for a13 and a23.",
        ),
    ),
    "ransac_affine_samples": (
        M(
            "no_refit",
            _rs_no_refit,
            ("least squares", "inliers"),
            "The inlier set is right but the map is the winning sample's exact fit: refit by "
            "least squares on all its inliers.",
        ),
        M(
            "squared_distance",
            _rs_squared,
            ("threshold", "distance"),
            "The inliers differ: compare the distance ||dst - A src|| (pixels) with the "
            "threshold, not its square.",
        ),
        M(
            "last_of_equals",
            _rs_last_tie,
            ("first",),
            "Among samples with equally many inliers keep the first one (count > best, "
            "not >=): the grader's samples have ties.",
            public=False,
            note="only hidden cases hold ties whose consensus sets differ",
        ),
        M(
            "mask_after_refit",
            _rs_refit_mask,
            ("consensus",),
            "Return the winning sample's consensus set (the inliers the refit used), not a "
            "mask recomputed with the refitted map.",
            public=False,
            note="differs only where a point crosses the threshold after the refit",
        ),
    ),
    "ring_residuals": (
        M(
            "no_full_turn",
            _rr_no_turn,
            ("W", "turn"),
            "Every pair but the last is right: the last pair closes the ring on camera 0 one "
            "full turn further on, A_n = [[1, 0, W], [0, 1, 0]], not on A_0 = I.",
        ),
        M(
            "sign_flipped",
            _rr_sign,
            ("camera k + 1",),
            "The sign is flipped: the residual is camera k + 1's position minus camera k's, "
            "A_{k+1}(q) - A_k(p).",
        ),
        M(
            "column_major",
            _rr_column_major,
            ("row by row",),
            "The six numbers of each map are a11 a12 a13 a21 a22 a23, row by row: "
            "params[6k:6k+6].reshape(2, 3).",
        ),
        M(
            "closing_pair_dropped",
            _rr_drift_free,
            ("last pair",),
            "The last pair (camera n - 1 back to camera 0) is missing: without it nothing "
            "ties the ring together and the drift is free.",
        ),
    ),
    "feather_blend": (
        M(
            "image_order",
            _fb_wrong_order,
            ("order",),
            "The weights ramp the wrong way: at the start of the overlap (d = 0) the output "
            "must still be the LEFT image (Eq. 6's I_2), so the right image's weight is d / l; "
            "with the order swapped the blend jumps at both ends of the overlap.",
        ),
        M(
            "no_half_pixel",
            _fb_no_half_pixel,
            ("half",),
            "Off by half a pixel: measure d from the overlap's border to the pixel's centre, "
            "d = x - s + 1/2, so the n weights are symmetric, (x - s + 1/2) / n.",
        ),
        M(
            "one_run_for_all_rows",
            _fb_whole_overlap,
            ("each row",),
            "The overlap's start and length change from row to row: find them in each row "
            "(Eq. 6 loops over the rows).",
        ),
        M(
            "plain_average",
            _fb_mean,
            ("ramp",),
            "A plain average in the overlap leaves a step at both of its ends: the weights "
            "must ramp linearly across it.",
        ),
    ),
    "polar_map": (
        M(
            "atan_quotient",
            _pm_atan,
            ("arctan2",),
            "Half of the view is mirrored: atan(y / x) (Eq. 8 as printed) cannot tell (x, y) "
            "from (-x, -y); use np.arctan2(y, x).",
        ),
        M(
            "negative_angles",
            _pm_no_wrap,
            ("2 pi",),
            "Columns are negative for the upper half: np.arctan2 returns angles in (-pi, pi]; "
            "wrap them into [0, 2 pi) with np.mod(theta, 2 * np.pi).",
        ),
        M(
            "radius_not_flipped",
            _pm_no_flip,
            ("outer circle",),
            "The sky is in the middle: the strip's top row (row 0) lies on the outer circle, "
            "row = (r_outer - r) / (r_outer - r_inner) (H - 1).",
        ),
        M(
            "full_width",
            _pm_full_width,
            ("W - 1",),
            "One column too many per turn: the strip's last column repeats its first, so a "
            "full turn is W - 1 column steps, column = theta / (2 pi) (W - 1).",
        ),
        M(
            "half_pixel_centre",
            _pm_half_pixel,
            ("(S - 1) / 2",),
            "The centre is off by half a pixel: the middle of an S-pixel image is (S - 1) / 2.",
        ),
    ),
    "compose_maps": (
        M(
            "nearest_neighbour",
            _cm_nearest,
            ("bilinear",),
            "Rounded to the nearest pixel: interpolate the inner maps bilinearly between the "
            "four neighbours of each outer position.",
        ),
        M(
            "rows_and_columns",
            _cm_swapped_index,
            ("map_y",),
            "Indexed [x, y]: numpy arrays are [row, column], and the row is the y position "
            "(outer map_y).",
        ),
        M(
            "no_outside",
            _cm_no_invalid,
            ("-1",),
            "Positions outside the inner maps were clamped to the edge: they have no source; "
            "write -1 in both maps there.",
        ),
        M(
            "wrong_order",
            _cm_wrong_order,
            ("outer",),
            "Composed the wrong way round: the result is inner(outer(p)), the inner maps "
            "sampled at the outer maps' positions.",
        ),
    ),
}
del M
