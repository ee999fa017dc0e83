"""Direct linear transform (DLT): a 3x4 camera matrix from 3-D/2-D correspondences.

Lab 01, part 1. Each correspondence ``X_i <-> q_i = (u_i, v_i)`` of a *non-planar* rig
gives two linear equations in the twelve entries of ``P``; stacked they form
``A p = 0``, solved with ``||p|| = 1`` by the SVD (the right singular vector of the
smallest singular value). Hartley normalisation makes the problem well conditioned.

Conventions of this module
--------------------------
- ``P`` is scaled to unit Frobenius norm, ``||P||_F = 1``, with the sign that gives the
  observed points positive depth, ``P[2] @ [X, 1] > 0`` (points in front of the camera).
- Rows of the design matrix come in pairs, the ``u`` row of point *i* at ``2 i`` and its
  ``v`` row at ``2 i + 1``; ``p = P.ravel()`` (row-major).
- Residuals (:attr:`DLTResult.residuals`, :func:`reprojection_errors`) are *observed
  minus predicted* pixels, labkit's one sign (``docs/conventions.md``). The RMS is
  ``sqrt(sum_i ||e_i||^2 / N)`` (per point, not per coordinate).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from labkit._validate import as_float_array, check_matrix
from labkit.calib.result import CalibrationResult
from labkit.errors import DegenerateConfigurationError
from labkit.geometry import RigidTransform, from_homogeneous, to_homogeneous
from labkit.models import PinholeCamera

__all__ = [
    "P_NAMES",
    "DLTResult",
    "calibrate_dlt",
    "decompose_projection",
    "dlt_design_matrix",
    "normalization_transform",
    "solve_homogeneous",
    "project_with_P",
    "reprojection_errors",
    "rms_error",
    "check_correspondences",
]

#: Relative singular-value threshold below which a point set counts as coplanar/collinear.
DEGENERACY_TOL = 1e-9


# ---------------------------------------------------------------------------- validation
def _points(x: ArrayLike, dim: int, name: str) -> NDArray[np.float64]:
    arr = as_float_array(x, name)
    if arr.ndim != 2 or arr.shape[1] != dim:
        raise ValueError(f"expected `{name}` with shape (N, {dim}), got {arr.shape}")
    return arr


def check_correspondences(
    points_3d: ArrayLike, points_2d: ArrayLike, *, min_n: int = 6
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Validate DLT input and return ``(X, q)`` as new float64 arrays.

    Parameters
    ----------
    points_3d : (N, 3) array_like
        Known rig points (world frame).
    points_2d : (N, 2) array_like
        Their observed pixels.
    min_n : int, optional
        Minimum number of correspondences (6 for the DLT: 11 unknowns, 2 equations each).

    Returns
    -------
    X : (N, 3) ndarray of float64
    q : (N, 2) ndarray of float64

    Raises
    ------
    ValueError
        Wrong shapes.
    DegenerateConfigurationError
        Mismatched counts, too few points, NaN or inf, collinear or coplanar 3-D points,
        collinear image points. The message names the cause and the fix.

    Examples
    --------
    >>> X = [[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0], [0, 0, 1], [1, 1, 1]]
    >>> q = [[0, 0]] * 5
    >>> check_correspondences(X, q)
    Traceback (most recent call last):
    ...
    labkit.errors.DegenerateConfigurationError: got 6 3-D points but 5 pixels: ...
    """
    X = _points(points_3d, 3, "points_3d")
    q = _points(points_2d, 2, "points_2d")
    if X.shape[0] != q.shape[0]:
        raise DegenerateConfigurationError(
            f"got {X.shape[0]} 3-D points but {q.shape[0]} pixels: each 3-D point needs "
            f"exactly one observed pixel; pass matching rows (same order) in both arrays"
        )
    n = X.shape[0]
    if n < min_n:
        raise DegenerateConfigurationError(
            f"got {n} correspondences, the DLT needs at least {min_n}: P has 11 unknowns and "
            f"each point gives 2 equations; add more rig points (20 or more spread over the "
            f"volume is better)"
        )
    for arr, name in ((X, "points_3d"), (q, "points_2d")):
        bad = ~np.isfinite(arr)
        if bad.any():
            row = int(np.argwhere(bad)[0][0])
            raise DegenerateConfigurationError(
                f"`{name}` contains {int(bad.any(axis=1).sum())} row(s) with NaN or inf, first "
                f"at row {row}; drop those correspondences (e.g. undetected corners) first"
            )
    s3 = np.linalg.svd(X - X.mean(axis=0), compute_uv=False)
    scale = s3[0] if s3[0] > 0 else 1.0
    if s3[0] == 0 or s3[1] <= DEGENERACY_TOL * scale:
        raise DegenerateConfigurationError(
            "all 3-D points are collinear (or coincide): they cannot determine a camera; "
            "use a rig with points spread in all three dimensions"
        )
    if s3[2] <= DEGENERACY_TOL * scale:
        raise DegenerateConfigurationError(
            "all 3-D points are coplanar: the DLT needs a non-planar rig (e.g. the board at "
            "several known heights); for a planar target use Zhang's method (lab 02)"
        )
    s2 = np.linalg.svd(q - q.mean(axis=0), compute_uv=False)
    if s2[0] == 0 or s2[1] <= DEGENERACY_TOL * s2[0]:
        raise DegenerateConfigurationError(
            "all image points are collinear: the rig is seen edge-on (its points lie on a "
            "plane through the camera centre); move the camera or the rig so the points "
            "spread over the image"
        )
    return X, q


# ---------------------------------------------------------------------- building blocks
def normalization_transform(points: ArrayLike) -> NDArray[np.float64]:
    """Hartley's similarity ``T`` moving points to zero mean and mean distance ``sqrt(d)``.

    Parameters
    ----------
    points : (N, d) array_like
        2-D pixels (``d = 2``) or 3-D points (``d = 3``).

    Returns
    -------
    (d + 1, d + 1) ndarray of float64
        ``T = [[s I, -s c], [0, 1]]`` with ``c`` the centroid and
        ``s = sqrt(d) / mean_i ||x_i - c||``, so that ``T @ [x, 1]`` has centroid 0 and
        mean distance ``sqrt(d)`` from the origin.

    Notes
    -----
    Hartley, "In defense of the eight-point algorithm", PAMI 1997; Hartley & Zisserman,
    *Multiple View Geometry*, 2nd ed., sec. 4.4.4 (2-D) and 7.1 (3-D).

    Examples
    --------
    >>> T = normalization_transform([[0.0, 0.0], [2.0, 0.0]])
    >>> np.round(T, 4)
    array([[ 1.4142,  0.    , -1.4142],
           [ 0.    ,  1.4142,  0.    ],
           [ 0.    ,  0.    ,  1.    ]])
    """
    x = as_float_array(points, "points")
    if x.ndim != 2 or x.shape[1] not in (2, 3):
        raise ValueError(f"expected `points` with shape (N, 2) or (N, 3), got {x.shape}")
    if x.shape[0] < 1 or not np.all(np.isfinite(x)):
        raise ValueError("`points` must hold at least one point and only finite values")
    d = x.shape[1]
    c = x.mean(axis=0)
    mean_dist = float(np.mean(np.linalg.norm(x - c, axis=1)))
    if mean_dist == 0.0:
        raise DegenerateConfigurationError(
            "all points coincide: they cannot be normalised (mean distance 0); use distinct points"
        )
    s = np.sqrt(d) / mean_dist
    T = np.eye(d + 1)
    T[:d, :d] *= s
    T[:d, d] = -s * c
    return T


def dlt_design_matrix(points_3d: ArrayLike, points_2d: ArrayLike) -> NDArray[np.float64]:
    """Build the DLT's ``(2N, 12)`` matrix ``A``, with ``A @ P.ravel() = 0`` for exact data.

    Parameters
    ----------
    points_3d : (N, 3) array_like
    points_2d : (N, 2) array_like

    Returns
    -------
    (2N, 12) ndarray of float64
        Rows ``2i`` and ``2i + 1`` for point ``i``::

            [X Y Z 1  0 0 0 0  -uX -uY -uZ -u]
            [0 0 0 0  X Y Z 1  -vX -vY -vZ -v]

    Notes
    -----
    From ``u = (p1 . X~) / (p3 . X~)`` and ``v = (p2 . X~) / (p3 . X~)`` with ``X~ = [X, 1]``
    and ``p_k`` the rows of ``P``: ``p1 . X~ - u p3 . X~ = 0`` and ``p2 . X~ - v p3 . X~ = 0``
    (Hartley & Zisserman, eq. 7.2; the seed's ``A q = 0``, ``||q|| = 1``).

    Examples
    --------
    >>> dlt_design_matrix([[1.0, 2.0, 3.0]], [[10.0, 20.0]]).astype(int)
    array([[  1,   2,   3,   1,   0,   0,   0,   0, -10, -20, -30, -10],
           [  0,   0,   0,   0,   1,   2,   3,   1, -20, -40, -60, -20]])
    """
    X = _points(points_3d, 3, "points_3d")
    q = _points(points_2d, 2, "points_2d")
    if X.shape[0] != q.shape[0]:
        raise DegenerateConfigurationError(
            f"got {X.shape[0]} 3-D points but {q.shape[0]} pixels; pass matching rows"
        )
    n = X.shape[0]
    Xh = np.hstack([X, np.ones((n, 1))])
    A = np.zeros((2 * n, 12))
    A[0::2, 0:4] = Xh
    A[0::2, 8:12] = -q[:, :1] * Xh
    A[1::2, 4:8] = Xh
    A[1::2, 8:12] = -q[:, 1:2] * Xh
    return A


def solve_homogeneous(A: ArrayLike) -> NDArray[np.float64]:
    """Return the unit ``x`` minimising ``||A x||``: the last right singular vector of ``A``.

    Parameters
    ----------
    A : (m, n) array_like, m >= n - 1

    Returns
    -------
    (n,) ndarray of float64
        ``||x|| = 1``. The sign is arbitrary in the maths; here the entry of largest
        magnitude is made positive so the answer is reproducible.

    Notes
    -----
    With ``A = U S V^T``, ``min ||A x|| s.t. ||x|| = 1`` is ``V[:, -1]`` and the minimum is
    the smallest singular value (Hartley & Zisserman, A5.3). Never form ``A^T A``: it
    squares the condition number.

    Examples
    --------
    >>> np.round(solve_homogeneous([[1.0, 1.0], [2.0, 2.0]]), 6)
    array([ 0.707107, -0.707107])
    """
    A = as_float_array(A, "A")
    if A.ndim != 2 or A.shape[0] < A.shape[1] - 1 or A.shape[1] < 2:
        raise ValueError(f"expected `A` with shape (m, n), m >= n - 1, got {A.shape}")
    if not np.all(np.isfinite(A)):
        raise ValueError("`A` contains NaN or inf")
    _, _, Vt = np.linalg.svd(A, full_matrices=A.shape[0] < A.shape[1])
    x = Vt[-1].copy()
    k = int(np.argmax(np.abs(x)))
    if x[k] < 0:
        x = -x
    return x


def project_with_P(P: ArrayLike, points_3d: ArrayLike) -> NDArray[np.float64]:
    """Pixels ``q = dehom(P @ [X, 1])`` of ``(N, 3)`` points through a 3x4 matrix.

    Examples
    --------
    >>> P = np.hstack([np.eye(3), [[0.0], [0.0], [1.0]]])
    >>> project_with_P(P, [[1.0, 2.0, 1.0]])
    array([[0.5, 1. ]])
    """
    P = check_matrix(P, (3, 4), name="P")
    X = _points(points_3d, 3, "points_3d")
    x = to_homogeneous(X) @ P.T
    if np.any(np.abs(x[:, 2]) < 1e-300):
        raise ValueError("a point lies on the camera's principal plane (depth 0): no finite pixel")
    return x[:, :2] / x[:, 2:3]


def reprojection_errors(
    P: ArrayLike, points_3d: ArrayLike, points_2d: ArrayLike
) -> NDArray[np.float64]:
    """Per-point reprojection errors ``q - project(P, X)``, ``(N, 2)`` in pixels.

    Observed minus predicted, labkit's one residual sign (``docs/conventions.md``).

    Examples
    --------
    >>> P = np.hstack([np.eye(3), [[0.0], [0.0], [1.0]]])
    >>> reprojection_errors(P, [[1.0, 2.0, 1.0]], [[0.5, 0.0]])
    array([[ 0., -1.]])
    """
    q = _points(points_2d, 2, "points_2d")
    return q - project_with_P(P, points_3d)


def rms_error(residuals: ArrayLike) -> float:
    """RMS reprojection error ``sqrt(sum_i ||e_i||^2 / N)`` of ``(N, 2)`` residuals.

    This is the per-point RMS that OpenCV's ``calibrateCamera`` returns (not the mean of
    the norms, and not the per-coordinate RMS, which is smaller by ``sqrt(2)``).

    Examples
    --------
    >>> rms_error([[3.0, 4.0], [0.0, 0.0]])
    3.5355339059327378
    """
    e = _points(residuals, 2, "residuals")
    return float(np.sqrt(np.sum(e**2) / e.shape[0]))


# ------------------------------------------------------------------------ decomposition
def decompose_projection(
    P: ArrayLike,
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Split ``P ~ K [R | t]`` into intrinsics ``K``, rotation ``R`` and translation ``t``.

    Parameters
    ----------
    P : (3, 4) array_like
        Any scale and sign.

    Returns
    -------
    K : (3, 3) ndarray of float64
        Upper triangular, positive diagonal (positive focal lengths), ``K[2, 2] = 1``.
    R : (3, 3) ndarray of float64
        ``R_cam_world``, a rotation (``det R = +1``).
    t : (3,) ndarray of float64
        ``t_cam_world``: ``p_cam = R @ p_world + t``. The camera centre is ``-R.T @ t``.

    Raises
    ------
    DegenerateConfigurationError
        If the left 3x3 block of ``P`` is singular (a camera at infinity).

    Notes
    -----
    With ``M = P[:, :3]``, the sign of ``P`` is chosen so that ``det M > 0`` (``P`` is only
    defined up to scale, sign included). RQ gives ``M = K' R'``; with
    ``D = diag(sign(diag K'))``, ``K = K' D`` and ``R = D R'`` keep ``K R = M`` and make the
    diagonal of ``K`` positive, hence ``det R = +1``. Finally ``t = K'^{-1} P[:, 3]`` and
    ``K = K' / K'[2, 2]`` (Hartley & Zisserman, sec. 6.2.4).

    Examples
    --------
    >>> K0 = np.array([[800.0, 0.0, 320.0], [0.0, 780.0, 240.0], [0.0, 0.0, 1.0]])
    >>> P = -3.0 * K0 @ np.hstack([np.eye(3), [[0.1], [0.2], [5.0]]])
    >>> K, R, t = decompose_projection(P)
    >>> np.allclose(K, K0), np.allclose(R, np.eye(3)), np.round(t, 6)
    (True, True, array([0.1, 0.2, 5. ]))
    """
    P = check_matrix(P, (3, 4), name="P")
    M = P[:, :3]
    det = np.linalg.det(M)
    scale = np.linalg.norm(M) ** 3
    if scale == 0 or abs(det) <= 1e-12 * scale:
        raise DegenerateConfigurationError(
            "the left 3x3 block of P is singular: P describes a camera at infinity (affine) "
            "or is not a camera matrix; check the data or use an affine camera model"
        )
    if det < 0:
        P = -P
        M = -M
    import scipy.linalg  # here: the estimators that import this module stay free of scipy

    Kp, Rp = scipy.linalg.rq(M)
    D = np.diag(np.sign(np.diag(Kp)))
    Kp = Kp @ D
    R = D @ Rp
    t = np.linalg.solve(Kp, P[:, 3])
    K = Kp / Kp[2, 2]
    K[2, 0] = K[2, 1] = K[1, 0] = 0.0
    return K, R, t


# ------------------------------------------------------------------------------- result
#: Names of the entries of ``P.ravel()`` (row-major, 1-based as in Hartley & Zisserman).
P_NAMES: tuple[str, ...] = tuple(f"p{r}{c}" for r in (1, 2, 3) for c in (1, 2, 3, 4))


@dataclass(frozen=True, repr=False, kw_only=True)
class DLTResult(CalibrationResult):
    """Result of :func:`calibrate_dlt` (frozen; the contract of :mod:`labkit.calib.result`).

    Attributes
    ----------
    camera : PinholeCamera
        ``K`` of the decomposition (no distortion: the DLT cannot model it).
    residuals : (N, 2) ndarray
        Observed minus predicted (through ``P``) pixels.
    rms : float
        ``sqrt(sum ||e_i||^2 / N)`` in pixels.
    param_names, params : tuple of str, (12,) ndarray
        ``p11 .. p34``, the entries of ``P`` (``||P||_F = 1``).
    covariance : (12, 12) ndarray
        NaN: the DLT minimises an algebraic error, so it gives no parameter covariance;
        :func:`labkit.calib.refine.refine_camera` does.
    poses : tuple of one RigidTransform
        ``T_cam_world`` (``R``, ``t`` of ``P ~ K [R | t]``).
    P : (3, 4) ndarray
        ``||P||_F = 1``, sign giving the observed points positive depth.
    condition_number : float
        ``s_1 / s_11`` of the design matrix that was solved (the normalised one when
        ``normalized``): how strongly noise in ``A`` is amplified in the null vector.
    singular_values : (12,) ndarray
        All singular values of that design matrix.
    normalized : bool
        Whether Hartley normalisation was used.
    """

    P: NDArray[np.float64]
    condition_number: float
    singular_values: NDArray[np.float64]
    normalized: bool

    @property
    def K(self) -> NDArray[np.float64]:
        """``(3, 3)`` intrinsics of ``P ~ K [R | t]`` (``camera.K``)."""
        return np.asarray(self.camera.K)

    @property
    def R(self) -> NDArray[np.float64]:
        """``R_cam_world`` (``poses[0].R``)."""
        return np.asarray(self.poses[0].R)

    @property
    def t(self) -> NDArray[np.float64]:
        """``t_cam_world``: ``p_cam = R @ p_world + t`` (``poses[0].t``)."""
        return np.asarray(self.poses[0].t)

    @property
    def camera_center(self) -> NDArray[np.float64]:
        """Camera centre in world coordinates, ``-R.T @ t``."""
        return -self.R.T @ self.t

    def __repr__(self) -> str:
        K = self.K
        return (
            f"DLTResult(fx={K[0, 0]:.3f}, fy={K[1, 1]:.3f}, cx={K[0, 2]:.3f}, cy={K[1, 2]:.3f}, "
            f"skew={K[0, 1]:.3g}, n={self.residuals.shape[0]}, rms={self.rms:.4g} px, "
            f"cond={self.condition_number:.3g}, normalized={self.normalized})"
        )


def calibrate_dlt(
    points_3d: ArrayLike, points_2d: ArrayLike, *, normalize: bool = True
) -> DLTResult:
    """Calibrate a pinhole camera from a non-planar rig by the direct linear transform.

    Parameters
    ----------
    points_3d : (N, 3) array_like
        Rig points in the world frame, not coplanar, ``N >= 6``.
    points_2d : (N, 2) array_like
        Observed pixels (pixel (0, 0) is the centre of the top-left pixel).
    normalize : bool, optional
        Hartley normalisation of both point sets (default). Switch it off only to see
        why it matters: the condition number grows by orders of magnitude.

    Returns
    -------
    DLTResult

    Raises
    ------
    DegenerateConfigurationError
        Coplanar, collinear or too few points, mismatched counts, NaN or inf.

    Notes
    -----
    With ``T`` (2-D) and ``U`` (3-D) from :func:`normalization_transform`, the normalised
    problem ``A~ p~ = 0`` is solved by SVD and de-normalised, ``P = T^{-1} P~ U``
    (Hartley & Zisserman, Algorithm 7.1). The DLT minimises an algebraic error, not the
    reprojection error, and cannot model lens distortion: refine with
    :func:`labkit.calib.refine.refine_camera`.

    Examples
    --------
    >>> K = np.array([[800.0, 0.0, 320.0], [0.0, 800.0, 240.0], [0.0, 0.0, 1.0]])
    >>> g = np.arange(4.0)
    >>> X = np.array([[x, y, z] for x in g for y in g for z in (0.0, 1.0, 2.0)])
    >>> p_cam = X + [-1.5, -1.5, 10.0]
    >>> q = p_cam[:, :2] / p_cam[:, 2:] @ K[:2, :2].T + K[:2, 2]
    >>> res = calibrate_dlt(X, q)
    >>> np.allclose(res.K, K), res.rms < 1e-9
    (True, True)
    """
    X, q = check_correspondences(points_3d, points_2d)
    if normalize:
        T = normalization_transform(q)
        U = normalization_transform(X)
        A = dlt_design_matrix(
            from_homogeneous(to_homogeneous(X) @ U.T), from_homogeneous(to_homogeneous(q) @ T.T)
        )
    else:
        A = dlt_design_matrix(X, q)
    s = np.asarray(np.linalg.svd(A, compute_uv=False), dtype=np.float64)
    if s[10] <= 1e-12 * s[0]:
        raise DegenerateConfigurationError(
            "the DLT system has more than one solution (rank < 11): the points lie on a "
            "critical configuration (e.g. a twisted cubic through the camera centre); add "
            "points at other positions and heights"
        )
    p = solve_homogeneous(A)
    P: NDArray[np.float64] = p.reshape(3, 4)
    if normalize:
        P = np.asarray(np.linalg.solve(T, P @ U), dtype=np.float64)
    P = P / np.linalg.norm(P)
    depth = np.hstack([X, np.ones((X.shape[0], 1))]) @ P[2]
    if np.sum(depth) < 0:
        P = -P
    K, R, t = decompose_projection(P)
    residuals = reprojection_errors(P, X, q)
    return DLTResult(
        camera=PinholeCamera.from_K(K),
        residuals=residuals,
        rms=rms_error(residuals),
        param_names=P_NAMES,
        params=P.ravel().copy(),
        covariance=np.full((12, 12), np.nan),
        poses=(RigidTransform(R, t),),
        P=P,
        condition_number=float(s[0] / s[10]),
        singular_values=s,
        normalized=bool(normalize),
    )
