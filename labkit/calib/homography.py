"""Plane-to-image homographies: the normalised DLT and its geometric refinement.

The first step of Zhang's method (:mod:`labkit.calib.zhang`) and of every planar-target
calibration: :func:`fit_homography` for one view, :func:`fit_homographies` for many views
at once (the same numbers, batched).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from labkit._validate import as_float_array, check_matrix, check_points
from labkit.calib.dlt import normalization_transform
from labkit.errors import DegenerateConfigurationError

__all__ = [
    "fit_homography",
    "fit_homographies",
    "apply_homography",
    "normalising_similarity",
    "plane_points",
]


def normalising_similarity(p: NDArray[np.float64]) -> NDArray[np.float64]:
    """Hartley's similarity for 2-D points: centroid to the origin, mean distance sqrt(2).

    :func:`labkit.calib.dlt.normalization_transform`, with the homography's message when
    all points coincide.

    Examples
    --------
    >>> normalising_similarity(np.array([[0.0, 0.0], [2.0, 0.0]]))[0, 0].round(4)
    np.float64(1.4142)
    """
    try:
        return normalization_transform(p)
    except DegenerateConfigurationError as exc:
        raise DegenerateConfigurationError(
            "all points coincide: a homography needs at least 4 distinct points, no 3 "
            "collinear; check the corner detection"
        ) from exc


def apply_homography(H: ArrayLike, p: ArrayLike) -> NDArray[np.float64]:
    """Map ``(N, 2)`` points through a homography: ``dehom(H @ [x, y, 1])``.

    Parameters
    ----------
    H : (3, 3) array_like
    p : (N, 2) array_like

    Returns
    -------
    (N, 2) ndarray of float64

    Examples
    --------
    >>> apply_homography(np.diag([2.0, 2.0, 1.0]), [[1.0, 2.0]])
    array([[2., 4.]])
    """
    return _apply_h(check_matrix(H, (3, 3), name="H"), check_points(p, 2, name="p", min_n=0))


def _apply_h(H: NDArray[np.float64], p: NDArray[np.float64]) -> NDArray[np.float64]:
    w = H[2, 0] * p[:, 0] + H[2, 1] * p[:, 1] + H[2, 2]
    return np.stack(
        [
            (H[0, 0] * p[:, 0] + H[0, 1] * p[:, 1] + H[0, 2]) / w,
            (H[1, 0] * p[:, 0] + H[1, 1] * p[:, 1] + H[1, 2]) / w,
        ],
        axis=1,
    )


def plane_points(p: ArrayLike, name: str) -> NDArray[np.float64]:
    """Board points as ``(N, 2)``: accept ``(N, 2)`` or ``(N, 3)`` with ``z = 0``.

    Raises `ValueError` naming the fix if the points are not on the plane ``z = 0``.

    Examples
    --------
    >>> plane_points([[1.0, 2.0, 0.0]], "board")
    array([[1., 2.]])
    """
    arr = as_float_array(p, name)
    if arr.ndim == 2 and arr.shape[1] == 3:
        arr = check_points(arr, 3, name=name)
        scale = max(float(np.abs(arr[:, :2]).max()), 1.0)
        if np.abs(arr[:, 2]).max() > 1e-9 * scale:
            raise ValueError(
                f"`{name}` must lie on the board plane z = 0 (max |z| = "
                f"{np.abs(arr[:, 2]).max():.3g}); Zhang's method needs a planar target "
                f"expressed in the board frame, for a 3-D rig use the DLT (lab 01)"
            )
        return arr[:, :2].copy()
    return check_points(arr, 2, name=name)


def fit_homography(src: ArrayLike, dst: ArrayLike, *, refine: bool = False) -> NDArray[np.float64]:
    """Fit the homography ``dst ~ H @ src`` by the normalised DLT.

    Parameters
    ----------
    src : (N, 2) or (N, 3) array_like
        Board points (X, Y), or (X, Y, 0). N >= 4, no three collinear.
    dst : (N, 2) array_like
        Their pixels.
    refine : bool, optional
        Polish the DLT by minimising the geometric error in ``dst`` (Levenberg-Marquardt,
        analytic Jacobian). Zhang (2000, Appendix A) refines; the final calibration
        refinement makes it unnecessary there.

    Returns
    -------
    (3, 3) ndarray of float64
        ``H`` scaled so that ``H[2, 2] == 1``.

    Raises
    ------
    ValueError
        Wrong shapes, mismatched counts, fewer than 4 points.
    DegenerateConfigurationError
        Collinear points (the homography is not determined).

    Notes
    -----
    Each correspondence ``(X, Y) -> (u, v)`` gives two rows of ``A h = 0``::

        [X Y 1 0 0 0 -uX -uY -u]
        [0 0 0 X Y 1 -vX -vY -v]

    solved by SVD (``h`` = last right singular vector, ``||h|| = 1``) after Hartley's
    normalisation of both point sets, then de-normalised: ``H = T_dst^-1 H_n T_src``
    (Hartley & Zisserman 2004, Algorithm 4.2).

    Examples
    --------
    >>> H_true = np.array([[2.0, 0.1, 5.0], [0.0, 1.5, 3.0], [1e-3, 0.0, 1.0]])
    >>> src = np.array([[0, 0], [1, 0], [0, 1], [1, 1], [2, 1.0]])
    >>> dst = src @ H_true[:2, :2].T + H_true[:2, 2]
    >>> dst = dst / (src @ H_true[2, :2] + 1.0)[:, None]
    >>> bool(np.allclose(fit_homography(src, dst), H_true))
    True
    """
    s = plane_points(src, "src")
    d = check_points(dst, 2, name="dst")
    if s.shape[0] != d.shape[0]:
        raise ValueError(
            f"`src` has {s.shape[0]} points but `dst` has {d.shape[0]}; they must correspond "
            f"one to one"
        )
    if s.shape[0] < 4:
        raise ValueError(
            f"a homography needs at least 4 point correspondences, got {s.shape[0]}; use a "
            f"board with more corners"
        )
    H = _normalised_dlt(s[None], d[None])[0]
    if refine:
        H = _refine_homography(H, s, d)
    return H


def _refine_homography(
    H0: NDArray[np.float64], s: NDArray[np.float64], d: NDArray[np.float64]
) -> NDArray[np.float64]:
    from scipy.optimize import least_squares

    def fun(h: NDArray[np.float64]) -> NDArray[np.float64]:
        H = np.append(h, 1.0).reshape(3, 3)
        return (_apply_h(H, s) - d).ravel()

    def jac(h: NDArray[np.float64]) -> NDArray[np.float64]:
        H = np.append(h, 1.0).reshape(3, 3)
        X, Y = s[:, 0], s[:, 1]
        w = H[2, 0] * X + H[2, 1] * Y + 1.0
        u = (H[0, 0] * X + H[0, 1] * Y + H[0, 2]) / w
        v = (H[1, 0] * X + H[1, 1] * Y + H[1, 2]) / w
        J = np.zeros((2 * len(X), 8))
        J[0::2, 0], J[0::2, 1], J[0::2, 2] = X / w, Y / w, 1.0 / w
        J[1::2, 3], J[1::2, 4], J[1::2, 5] = X / w, Y / w, 1.0 / w
        J[0::2, 6], J[0::2, 7] = -u * X / w, -u * Y / w
        J[1::2, 6], J[1::2, 7] = -v * X / w, -v * Y / w
        return J

    sol = least_squares(
        fun, H0.ravel()[:8], jac=jac, method="lm", xtol=1e-15, ftol=1e-15, gtol=1e-15
    )
    return np.append(sol.x, 1.0).reshape(3, 3)


def fit_homographies(
    src_views: Sequence[NDArray[np.float64]], dst_views: Sequence[NDArray[np.float64]]
) -> NDArray[np.float64]:
    """:func:`fit_homography` of many views at once: ``(V, 3, 3)``, each ``H[2, 2] == 1``.

    Parameters
    ----------
    src_views : sequence of V (N_v, 2) ndarray
        Board points of each view (already validated, e.g. by
        :func:`labkit.calib.views.check_views`).
    dst_views : sequence of V (N_v, 2) ndarray
        Their pixels.

    Returns
    -------
    (V, 3, 3) ndarray of float64
        The same homographies as :func:`fit_homography` per view (views with equal numbers
        of points are solved in one batched SVD).

    Examples
    --------
    >>> src = np.array([[0, 0], [1, 0], [0, 1], [1, 1], [2, 1.0]])
    >>> Hs = fit_homographies([src, src], [2 * src + 1, src + 3])
    >>> Hs[1].round(12) + 0.0
    array([[1., 0., 3.],
           [0., 1., 3.],
           [0., 0., 1.]])
    """
    nv = len(src_views)
    sizes = {len(s) for s in src_views}
    if nv == 0 or len(sizes) != 1:
        return np.array([fit_homography(s, d) for s, d in zip(src_views, dst_views, strict=True)])
    n = sizes.pop()
    if n < 4:
        return np.array([fit_homography(s, d) for s, d in zip(src_views, dst_views, strict=True)])
    return _normalised_dlt(
        np.asarray(src_views, dtype=np.float64), np.asarray(dst_views, dtype=np.float64)
    )


def _normalised_dlt(S: NDArray[np.float64], D: NDArray[np.float64]) -> NDArray[np.float64]:
    """Solve the normalised DLT of ``(V, N, 2)`` board points and pixels: ``(V, 3, 3)``.

    One batched SVD for all views (each view's numbers are those of a single-view solve).
    """
    nv, n = S.shape[0], S.shape[1]
    Ts, Td = _similarities(S), _similarities(D)
    sn = S @ Ts[:, :2, :2].transpose(0, 2, 1) + Ts[:, None, :2, 2]
    dn = D @ Td[:, :2, :2].transpose(0, 2, 1) + Td[:, None, :2, 2]
    sv = np.linalg.svd(sn - sn.mean(axis=1, keepdims=True), compute_uv=False)
    if np.any(sv[:, 1] < 1e-9 * sv[:, 0]):
        raise DegenerateConfigurationError(
            "the board points are collinear: a homography needs points spanning the plane; "
            "use the full grid of corners, not one row"
        )
    A = np.zeros((nv, 2 * n, 9))
    X, Y = sn[:, :, 0], sn[:, :, 1]
    u, v = dn[:, :, 0], dn[:, :, 1]
    A[:, 0::2, 0], A[:, 0::2, 1], A[:, 0::2, 2] = X, Y, 1.0
    A[:, 0::2, 6], A[:, 0::2, 7], A[:, 0::2, 8] = -u * X, -u * Y, -u
    A[:, 1::2, 3], A[:, 1::2, 4], A[:, 1::2, 5] = X, Y, 1.0
    A[:, 1::2, 6], A[:, 1::2, 7], A[:, 1::2, 8] = -v * X, -v * Y, -v
    _, _, Vt = np.linalg.svd(A, full_matrices=False)
    H = np.linalg.solve(Td, Vt[:, -1].reshape(nv, 3, 3) @ Ts)
    h22 = H[:, 2, 2]
    if np.any(np.abs(h22) < 1e-12 * np.abs(H).max(axis=(1, 2))):
        raise DegenerateConfigurationError(
            "the homography maps the board origin to infinity; the board must be in front of "
            "the camera with its origin visible"
        )
    return H / h22[:, None, None]


def _similarities(P: NDArray[np.float64]) -> NDArray[np.float64]:
    """Batched :func:`normalising_similarity` of ``(V, N, 2)`` points: ``(V, 3, 3)``."""
    c = P.mean(axis=1)
    d = np.linalg.norm(P - c[:, None, :], axis=2).mean(axis=1)
    if np.any(d == 0):
        k = int(np.argmax(d == 0))
        normalising_similarity(P[k])  # raises
    s = np.sqrt(2.0) / d
    T = np.zeros((P.shape[0], 3, 3))
    T[:, 0, 0] = T[:, 1, 1] = s
    T[:, :2, 2] = -s[:, None] * c
    T[:, 2, 2] = 1.0
    return T
