"""Zhang's closed form: the absolute conic, K, the board poses and linear distortion.

Steps 2-4 of Zhang's method (Zhang 2000, https://doi.org/10.1109/34.888718, sec. 3.1-3.3),
each a public function so lab 02 can build it up one piece at a time (step 1 is
:mod:`labkit.calib.homography`, step 5 the refinement in :mod:`labkit.calib.zhang`):

- :func:`zhang_v_matrix` stacks two rows ``v_12`` and ``v_11 - v_22`` per view; the null
  vector of ``V b = 0`` is the image of the absolute conic ``B = K^-T K^-1``
  (:func:`intrinsics_from_homographies`, :func:`K_from_B`);
- :func:`extrinsics_from_homography` recovers each view's ``R, t`` from ``K^-1 H``;
- :func:`fit_distortion_linear` initialises the Brown-Conrady coefficients by linear least
  squares.

The lens models a planar calibration can free, by name (:data:`DISTORTION_MODELS`):

===============  ==========================  =============================================
``distortion``   free coefficients           OpenCV flags
===============  ==========================  =============================================
``"none"``       --                          ``FIX_K1|FIX_K2|FIX_K3|ZERO_TANGENT_DIST``
``"radial2"``    k1, k2                      ``ZERO_TANGENT_DIST|FIX_K3``
``"radial3"``    k1, k2, k3                  ``ZERO_TANGENT_DIST``
``"brown4"``     k1, k2, p1, p2              ``FIX_K3`` (Bouguet's default, ``kc(5) = 0``)
``"brown5"``     k1, k2, p1, p2, k3          ``0`` (OpenCV's default)
===============  ==========================  =============================================

The coefficients are those of :class:`labkit.models.BrownConrady` (its docstring has the
equation); Bouguet's toolbox calls them ``kc(1:5)`` in the same order.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from labkit._validate import as_float_array, check_matrix, check_points
from labkit.errors import DegenerateConfigurationError
from labkit.models import PinholeCamera

__all__ = [
    "DISTORTION_MODELS",
    "intrinsic_names",
    "v_ij",
    "zhang_v_matrix",
    "K_from_B",
    "min_views",
    "pixel_conditioning",
    "intrinsics_from_homographies",
    "extrinsics_from_homography",
    "extrinsics_from_homographies",
    "fit_distortion_linear",
    "check_not_parallel",
]

#: Free distortion coefficients of each model (OpenCV order k1 k2 p1 p2 k3).
DISTORTION_MODELS: dict[str, tuple[str, ...]] = {
    "none": (),
    "radial2": ("k1", "k2"),
    "radial3": ("k1", "k2", "k3"),
    "brown4": ("k1", "k2", "p1", "p2"),
    "brown5": ("k1", "k2", "p1", "p2", "k3"),
}
_COEFF_INDEX = {"k1": 0, "k2": 1, "p1": 2, "p2": 3, "k3": 4}


def v_ij(H: ArrayLike, i: int, j: int) -> NDArray[np.float64]:
    """Zhang's row ``v_ij`` with ``h_i^T B h_j = v_ij^T b``, ``b = [B11 B12 B22 B13 B23 B33]``.

    Parameters
    ----------
    H : (3, 3) array_like
        A homography; ``h_i`` is its column ``i`` (0-based here, Zhang counts from 1).
    i, j : int
        Column indices in {0, 1, 2}.

    Returns
    -------
    (6,) ndarray of float64

    Notes
    -----
    ``v_ij = [h1i h1j, h1i h2j + h2i h1j, h2i h2j, h3i h1j + h1i h3j, h3i h2j + h2i h3j,
    h3i h3j]`` where ``hki`` is row k of column i (Zhang 2000, eq. 7).

    Examples
    --------
    >>> v_ij(np.eye(3), 0, 0)
    array([1., 0., 0., 0., 0., 0.])
    """
    Hm = check_matrix(H, (3, 3), name="H")
    return _v_rows(Hm[None, :, i], Hm[None, :, j])[0]


def _check_homographies(Hs: Any) -> list[NDArray[np.float64]]:
    arr = as_float_array(Hs, "Hs")
    if arr.ndim == 2 and arr.shape == (3, 3):
        arr = arr[None]
    if arr.ndim != 3 or arr.shape[1:] != (3, 3):
        raise ValueError(f"expected `Hs` with shape (V, 3, 3), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError("`Hs` contains NaN or infinite values")
    return list(arr)


def zhang_v_matrix(Hs: ArrayLike) -> NDArray[np.float64]:
    """Stack Zhang's constraints ``V b = 0``: two rows per view.

    Parameters
    ----------
    Hs : (V, 3, 3) array_like
        One homography per view.

    Returns
    -------
    (2 V, 6) ndarray of float64
        Rows ``v_12`` and ``v_11 - v_22`` of each view in turn.

    Notes
    -----
    ``r1 = K^-1 h1 / lambda`` and ``r2 = K^-1 h2 / lambda`` are orthonormal, so with
    ``B = K^-T K^-1``: ``h1^T B h2 = 0`` and ``h1^T B h1 = h2^T B h2`` (Zhang 2000, eq. 3-4, 8).

    Examples
    --------
    >>> zhang_v_matrix([np.eye(3)]).shape
    (2, 6)
    """
    H = np.array(_check_homographies(Hs))
    V = np.empty((2 * H.shape[0], 6))
    h1, h2 = H[:, :, 0], H[:, :, 1]
    V[0::2] = _v_rows(h1, h2)
    V[1::2] = _v_rows(h1, h1) - _v_rows(h2, h2)
    return V


def _v_rows(a: NDArray[np.float64], b: NDArray[np.float64]) -> NDArray[np.float64]:
    """:func:`v_ij` of columns ``a = h_i``, ``b = h_j`` of many homographies (rows)."""
    return np.stack(
        [
            a[:, 0] * b[:, 0],
            a[:, 0] * b[:, 1] + a[:, 1] * b[:, 0],
            a[:, 1] * b[:, 1],
            a[:, 2] * b[:, 0] + a[:, 0] * b[:, 2],
            a[:, 2] * b[:, 1] + a[:, 1] * b[:, 2],
            a[:, 2] * b[:, 2],
        ],
        axis=1,
    )


def K_from_B(B: ArrayLike) -> NDArray[np.float64]:
    """Intrinsics from the image of the absolute conic ``B = lambda K^-T K^-1`` (any scale).

    Parameters
    ----------
    B : (3, 3) array_like
        Symmetric, definite (either sign: ``b`` from an SVD has an arbitrary sign).

    Returns
    -------
    (3, 3) ndarray of float64
        ``K = [[alpha, gamma, u0], [0, beta, v0], [0, 0, 1]]``.

    Raises
    ------
    DegenerateConfigurationError
        If ``B`` is not definite (the views do not determine K).

    Notes
    -----
    Zhang (2000), Appendix B::

        v0 = (B12 B13 - B11 B23) / (B11 B22 - B12^2)
        lambda = B33 - (B13^2 + v0 (B12 B13 - B11 B23)) / B11
        alpha = sqrt(lambda / B11),  beta = sqrt(lambda B11 / (B11 B22 - B12^2))
        gamma = -B12 alpha^2 beta / lambda,  u0 = gamma v0 / beta - B13 alpha^2 / lambda

    Examples
    --------
    >>> K = np.array([[500.0, 0, 320], [0, 480, 240], [0, 0, 1]])
    >>> Ki = np.linalg.inv(K)
    >>> np.round(K_from_B(3.0 * Ki.T @ Ki), 6)
    array([[500.,   0., 320.],
           [  0., 480., 240.],
           [  0.,   0.,   1.]])
    """
    Bm = check_matrix(B, (3, 3), name="B")
    Bm = 0.5 * (Bm + Bm.T)
    if Bm[0, 0] < 0:
        Bm = -Bm
    B11, B12, B22, B13, B23, B33 = (
        float(Bm[i, j]) for i, j in ((0, 0), (0, 1), (1, 1), (0, 2), (1, 2), (2, 2))
    )
    den = B11 * B22 - B12**2
    if not (B11 > 0 and den > 0):
        raise DegenerateConfigurationError(
            "the closed form gave an absolute conic B that is not positive definite, so no "
            "real K fits it: the views do not constrain the intrinsics (too few views, "
            "boards (nearly) parallel, or wrong correspondences); add views with the board "
            "tilted 20-45 degrees about different axes"
        )
    v0 = (B12 * B13 - B11 * B23) / den
    lam = B33 - (B13**2 + v0 * (B12 * B13 - B11 * B23)) / B11
    if not lam / B11 > 0:
        raise DegenerateConfigurationError(
            "the closed form gave lambda/B11 <= 0 (no real focal length): the views do not "
            "constrain the intrinsics; add views with the board tilted about different axes"
        )
    alpha = np.sqrt(lam / B11)
    beta = np.sqrt(lam * B11 / den)
    gamma = -B12 * alpha**2 * beta / lam
    u0 = gamma * v0 / beta - B13 * alpha**2 / lam
    return np.array([[alpha, gamma, u0], [0.0, beta, v0], [0.0, 0.0, 1.0]])


def pixel_conditioning(
    Hs: Sequence[NDArray[np.float64]], image_size: tuple[int, int] | None
) -> NDArray[np.float64]:
    """Affine ``N`` (pixels -> coordinates of order one) so ``V`` is well conditioned.

    Centre of the image (or of the boards' origins) to 0, half its size to 1; a homography
    ``H`` becomes ``N H`` and the intrinsics ``N K`` (Hartley's remedy), so
    ``K = N^-1 K'`` exactly.

    Examples
    --------
    >>> pixel_conditioning([np.eye(3)], (640, 480)) @ [319.5, 239.5, 1.0]
    array([0., 0., 1.])
    """
    if image_size is not None:
        w, h = image_size
        c = np.array([(w - 1) / 2.0, (h - 1) / 2.0])
        s = (w + h) / 2.0
    else:
        origins = np.array([H[:2, 2] / H[2, 2] for H in Hs])
        c = origins.mean(axis=0)
        s = max(float(np.linalg.norm(c)), 1.0)
    return np.array([[1.0 / s, 0.0, -c[0] / s], [0.0, 1.0 / s, -c[1] / s], [0.0, 0.0, 1.0]])


def min_views(*, skew: bool = False) -> int:
    """Fewest views for the closed form: 2 with zero skew, 3 with free skew (Zhang 2000, 3.1).

    Examples
    --------
    >>> min_views(), min_views(skew=True)
    (2, 3)
    """
    return 3 if skew else 2


def intrinsics_from_homographies(
    Hs: ArrayLike, *, skew: bool = False, image_size: tuple[int, int] | None = None
) -> NDArray[np.float64]:
    """Zhang's closed-form intrinsics from the homographies of V >= 2 (3 with skew) views.

    Parameters
    ----------
    Hs : (V, 3, 3) array_like
        Board-to-pixel homographies (:func:`fit_homography`).
    skew : bool, optional
        Estimate the skew ``gamma``. With ``False`` the constraint ``B12 = 0`` (zero skew,
        Zhang 2000, section 3.1) is appended, so 2 views suffice.
    image_size : (width, height), optional
        Only used to pre-condition the pixel coordinates (otherwise guessed from the Hs).

    Returns
    -------
    (3, 3) ndarray of float64
        Upper-triangular ``K`` with ``K[2, 2] == 1``.

    Raises
    ------
    DegenerateConfigurationError
        Too few views, or views that do not determine ``b`` (e.g. all boards parallel).

    Notes
    -----
    Stacks :func:`zhang_v_matrix` (plus ``[0 1 0 0 0 0]`` if ``skew=False``) and takes
    ``b`` as the right singular vector of the smallest singular value; then
    :func:`K_from_B`. The pixels are first mapped by an affine ``N`` to coordinates of
    order one (Hartley's remedy for conditioning): ``H' = N H`` gives ``K' = N K``, so
    ``K = N^-1 K'`` exactly.

    Examples
    --------
    >>> K = np.array([[500.0, 0, 320], [0, 500, 240], [0, 0, 1]])
    >>> from labkit.geometry import R_from_rvec
    >>> Hs = [K @ np.column_stack([R_from_rvec(r)[:, :2], [0.1, 0.0, 2.0]])
    ...       for r in ([0.4, 0, 0], [0, 0.4, 0], [0.3, 0.3, 0.1])]
    >>> np.round(intrinsics_from_homographies(Hs), 6)
    array([[500.,   0., 320.],
           [  0., 500., 240.],
           [  0.,   0.,   1.]])
    """
    H_list = _check_homographies(Hs)
    need = min_views(skew=skew)
    if len(H_list) < need:
        raise DegenerateConfigurationError(
            f"got {len(H_list)} view(s) but the closed form needs at least {need} "
            f"({'free skew: 5' if skew else 'zero skew: 4'} unknowns, 2 equations per view); "
            f"add views with the board at different tilts"
        )
    N = pixel_conditioning(H_list, image_size)
    Hn = [N @ H for H in H_list]
    Hn = [H / np.linalg.norm(H) for H in Hn]
    V = zhang_v_matrix(Hn)
    if not skew:
        V = np.vstack([V, [0.0, 1.0, 0.0, 0.0, 0.0, 0.0]])
    _, sv, Vt = np.linalg.svd(V)
    if sv[-2] < 1e-10 * sv[0]:
        raise DegenerateConfigurationError(
            "V b = 0 has more than one solution: the views do not determine the intrinsics "
            "(for example all boards are parallel); add views with the board tilted "
            "20-45 degrees about different axes"
        )
    b = Vt[-1]
    B = np.array([[b[0], b[1], b[3]], [b[1], b[2], b[4]], [b[3], b[4], b[5]]])
    Kn = K_from_B(B)
    if not skew:
        Kn[0, 1] = 0.0
    K = np.linalg.solve(N, Kn)
    return K / K[2, 2]


def extrinsics_from_homography(
    K: ArrayLike, H: ArrayLike
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Pose of the board in the camera, ``T_cam_board = (R, t)``, from ``H = lambda K [r1 r2 t]``.

    Parameters
    ----------
    K : (3, 3) array_like
    H : (3, 3) array_like
        Board (X, Y) -> pixels.

    Returns
    -------
    R : (3, 3) ndarray of float64
        The rotation nearest (SVD) to ``[r1 r2 r1 x r2]``.
    t : (3,) ndarray of float64
        With ``t[2] > 0`` (the board is in front of the camera).

    Notes
    -----
    ``lambda = 1 / ||K^-1 h1||``, ``r1 = lambda K^-1 h1``, ``r2 = lambda K^-1 h2``,
    ``r3 = r1 x r2``, ``t = lambda K^-1 h3`` (Zhang 2000, section 3.1 and Appendix C). The
    sign of ``lambda`` is chosen so that ``t_z > 0``.

    Examples
    --------
    >>> K = np.array([[500.0, 0, 320], [0, 500, 240], [0, 0, 1]])
    >>> H = K @ np.array([[1.0, 0, 0.1], [0, 1, 0.2], [0, 0, 2.0]])
    >>> R, t = extrinsics_from_homography(K, -3 * H)
    >>> np.round(t, 6)
    array([0.1, 0.2, 2. ])
    """
    K = check_matrix(K, (3, 3), name="K")
    H = check_matrix(H, (3, 3), name="H")
    R, t = extrinsics_from_homographies(K, H[None])
    return R[0], t[0]


def extrinsics_from_homographies(
    K: NDArray[np.float64], Hs: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """:func:`extrinsics_from_homography` for ``(V, 3, 3)`` homographies at once.

    Returns
    -------
    R : (V, 3, 3) ndarray of float64
    t : (V, 3) ndarray of float64

    Examples
    --------
    >>> K = np.array([[500.0, 0, 320], [0, 500, 240], [0, 0, 1]])
    >>> H = K @ np.array([[1.0, 0, 0.1], [0, 1, 0.2], [0, 0, 2.0]])
    >>> R, t = extrinsics_from_homographies(K, np.array([H, -H]))
    >>> np.round(t, 6)
    array([[0.1, 0.2, 2. ],
           [0.1, 0.2, 2. ]])
    """
    M = np.linalg.solve(K, np.asarray(Hs, dtype=np.float64))
    lam = 1.0 / np.linalg.norm(M[:, :, 0], axis=1)
    lam = np.where(M[:, 2, 2] * lam < 0, -lam, lam)
    r1, r2, t = lam[:, None] * M[:, :, 0], lam[:, None] * M[:, :, 1], lam[:, None] * M[:, :, 2]
    Rn = np.stack([r1, r2, np.cross(r1, r2)], axis=2)
    U, _, Vt = np.linalg.svd(Rn)
    d = np.sign(np.linalg.det(U @ Vt))
    d[d == 0] = 1.0
    U[:, :, 2] *= d[:, None]
    return U @ Vt, t


# --------------------------------------------------------------------------- distortion


def _model_coeffs(distortion: str) -> tuple[str, ...]:
    if distortion not in DISTORTION_MODELS:
        raise ValueError(
            f"unknown distortion model {distortion!r}; choose one of "
            f"{', '.join(repr(k) for k in DISTORTION_MODELS)}"
        )
    return DISTORTION_MODELS[distortion]


def fit_distortion_linear(
    K: ArrayLike, q_ideal: ArrayLike, q_observed: ArrayLike, *, distortion: str = "radial2"
) -> NDArray[np.float64]:
    """Linear least-squares distortion coefficients (Zhang 2000, section 3.3).

    Parameters
    ----------
    K : (3, 3) array_like
        Current intrinsics.
    q_ideal : (N, 2) array_like
        Ideal (distortion-free) pixels predicted by the linear estimate ``K [R | t]``.
    q_observed : (N, 2) array_like
        The observed (distorted) pixels.
    distortion : {"none", "radial2", "radial3", "brown4", "brown5"}

    Returns
    -------
    (5,) ndarray of float64
        ``k1 k2 p1 p2 k3`` (zeros for coefficients the model does not free).

    Notes
    -----
    Given the ideal normalised point ``x = K^-1 q_ideal``, the distorted pixel is linear in
    the coefficients (:class:`labkit.models.BrownConrady`), so each point gives two rows
    of a linear system whose columns are the projection's derivative by the coefficients
    (:meth:`labkit.models.PinholeCamera.project_params`). For Zhang's two radial terms
    (zero skew)::

        [(u - u0) r^2   (u - u0) r^4] [k1]   [u_obs - u]
        [(v - v0) r^2   (v - v0) r^4] [k2] = [v_obs - v]

    solved with ``numpy.linalg.lstsq`` (SVD); the other models add the columns of ``k3`` and
    of the tangential terms.

    Examples
    --------
    >>> K = np.array([[500.0, 0, 320], [0, 500, 240], [0, 0, 1]])
    >>> x = np.array([[-0.3, -0.2], [0.2, 0.3], [0.4, -0.1], [0.0, 0.25]])
    >>> r2 = (x ** 2).sum(1, keepdims=True)
    >>> q_ideal = x * 500 + [320, 240]
    >>> q_obs = x * (1 - 0.2 * r2 + 0.05 * r2 ** 2) * 500 + [320, 240]
    >>> np.round(fit_distortion_linear(K, q_ideal, q_obs), 10)
    array([-0.2 ,  0.05,  0.  ,  0.  ,  0.  ])
    """
    K = check_matrix(K, (3, 3), name="K")
    qi = check_points(q_ideal, 2, name="q_ideal")
    qo = check_points(q_observed, 2, name="q_observed")
    if qi.shape != qo.shape:
        raise ValueError(f"`q_ideal` has shape {qi.shape} but `q_observed` has {qo.shape}")
    names = _model_coeffs(distortion)
    out = np.zeros(5)
    if not names:
        return out
    xn = np.linalg.solve(K, np.vstack([qi.T, np.ones(len(qi))]))
    p = np.column_stack([xn[0] / xn[2], xn[1] / xn[2], np.ones(len(qi))])
    # the distorted pixel is linear in the coefficients: its columns are the model's
    # derivative by them (labkit.models.PinholeCamera.project_params) at zero distortion
    _, _, J = PinholeCamera.project_params(PinholeCamera.from_K(K).params, p, jacobians=True)
    A = np.zeros((2 * len(p), len(names)))
    for c, nm in enumerate(names):
        A[0::2, c] = J[:, 0, 5 + _COEFF_INDEX[nm]]
        A[1::2, c] = J[:, 1, 5 + _COEFF_INDEX[nm]]
    rhs = (qo - qi).ravel()
    coef, *_ = np.linalg.lstsq(A, rhs, rcond=None)
    for nm, v in zip(names, coef, strict=False):
        out[_COEFF_INDEX[nm]] = v
    return out


def intrinsic_names(distortion: str, skew: bool = False) -> tuple[str, ...]:
    """Free intrinsics of a lens model, in :attr:`labkit.models.PinholeCamera.PARAM_NAMES` order.

    Examples
    --------
    >>> intrinsic_names("radial2")
    ('fx', 'fy', 'cx', 'cy', 'k1', 'k2')
    >>> intrinsic_names("none", skew=True)
    ('fx', 'fy', 'cx', 'cy', 'skew')
    """
    coeffs = _model_coeffs(distortion)
    return ("fx", "fy", "cx", "cy") + (("skew",) if skew else ()) + coeffs


def check_not_parallel(
    Hs: Sequence[NDArray[np.float64]] | NDArray[np.float64],
    image_size: tuple[int, int],
    *,
    tol_deg: float = 0.5,
) -> None:
    """Raise if all boards are (nearly) parallel: their vanishing lines ``H^-T e3`` coincide.

    Parallel boards give the same two constraints on ``K``, so the closed form (and the
    refinement) cannot determine the focal length and principal point.

    Raises
    ------
    DegenerateConfigurationError
        Naming the fix (tilt the board about different axes).

    Examples
    --------
    >>> K = np.array([[500.0, 0, 320], [0, 500, 240], [0, 0, 1]])
    >>> H = K @ np.array([[1.0, 0, 0], [0, 1, 0], [0, 0, 2.0]])
    >>> check_not_parallel([H, H @ np.diag([2.0, 2.0, 1.0])], (640, 480))
    Traceback (most recent call last):
    ...
    labkit.errors.DegenerateConfigurationError: all 2 boards are (nearly) parallel ...
    """
    N = pixel_conditioning(list(Hs), image_size)
    NH = np.asarray([N @ H for H in Hs])
    e3 = np.broadcast_to([0.0, 0.0, 1.0], (len(NH), 3))[:, :, None]
    lines = np.linalg.solve(NH.transpose(0, 2, 1), e3)[:, :, 0]
    lines /= np.linalg.norm(lines, axis=1, keepdims=True)
    sv = np.linalg.svd(lines, compute_uv=False)
    if sv[1] < np.sin(np.radians(tol_deg)) * sv[0]:
        raise DegenerateConfigurationError(
            f"all {len(Hs)} boards are (nearly) parallel (their vanishing lines agree within "
            f"~{tol_deg} degrees): parallel boards give the same constraints on K, so the focal "
            f"length and principal point are not determined; retake views with the board "
            f"tilted 20-45 degrees about different axes"
        )
