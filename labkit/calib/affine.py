r"""Affine registration of two images: least squares and RANSAC (Yebes et al., Eq. 5).

Two overlapping cylinder images of neighbouring cameras are related, near the depth of a
calibration object, by an affine map :math:`x_2 = A x_1`,

.. math::

    \begin{pmatrix} u_2 \\ v_2 \end{pmatrix} =
    \begin{pmatrix} a_{11} & a_{12} & a_{13} \\ a_{21} & a_{22} & a_{23} \end{pmatrix}
    \begin{pmatrix} u_1 \\ v_1 \\ 1 \end{pmatrix} \qquad (5)

(the paper's "3x3 affine matrix" with last row ``0 0 1``). Six unknowns: three point
correspondences determine it; more are fitted by least squares. The paper calls the model
a "planar perspective motion model", which is a *homography* (8 unknowns, a projective last
row); it fits the affine. :func:`labkit.calib.zhang.fit_homography` is the extension; neither
is exact between cylinder images, which are related by a shift only for cameras that
rotate about a common vertical axis.

- :func:`fit_affine` least squares, after Hartley's normalisation, by SVD;
- :func:`ransac_affine` RANSAC (Fischler & Bolles, 1981): exact fits to minimal samples, the
  one with the largest consensus set wins, refitted by least squares on it. Given the
  candidate ``samples`` it is deterministic (the lab grades it that way); otherwise it
  draws them from ``rng`` with OpenCV's adaptive stopping rule. On the same inlier set its
  result is ``cv2.estimateAffine2D``'s refined one.
- :func:`apply_affine`, :func:`invert_affine`, :func:`compose_affines` small helpers on
  ``(2, 3)`` matrices.

Results follow labkit's estimator contract: ``residuals`` are observed minus predicted,
``dst - A src``, in pixels.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from labkit._validate import check_matrix, check_points, check_positive, check_rng
from labkit.errors import DegenerateConfigurationError

__all__ = [
    "AFFINE_PARAM_NAMES",
    "MOTION_MODELS",
    "check_model",
    "model_basis",
    "affine_from_model_params",
    "model_params_from_affine",
    "AffineFit",
    "fit_affine",
    "ransac_affine",
    "apply_affine",
    "invert_affine",
    "compose_affines",
    "affine_from_params",
    "minimal_samples",
]

#: Names of the six affine parameters, row by row (:attr:`AffineFit.params` order).
AFFINE_PARAM_NAMES: tuple[str, ...] = ("a11", "a12", "a13", "a21", "a22", "a23")

#: The motion models: parameter names and the minimal number of correspondences.
#: ``affine`` is Eq. 5 (6 parameters); ``similarity`` is ``[[a, -b, tx], [b, a, ty]]``
#: (rotation, uniform scale, shift); ``translation`` is ``[[1, 0, tx], [0, 1, ty]]``.
MOTION_MODELS: dict[str, tuple[tuple[str, ...], int]] = {
    "affine": (AFFINE_PARAM_NAMES, 3),
    "similarity": (("a", "b", "tx", "ty"), 2),
    "translation": (("tx", "ty"), 1),
}


def check_model(model: str) -> str:
    """Validate a motion model name (:data:`MOTION_MODELS`).

    Examples
    --------
    >>> check_model("translation")
    'translation'
    """
    if model not in MOTION_MODELS:
        raise ValueError(f"expected `model` in {sorted(MOTION_MODELS)}, got {model!r}")
    return model


def model_basis(model: str = "affine") -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    r"""Write the model as :math:`A(\theta) = A_0 + \sum_i \theta_i B_i`: ``(A_0, B)``.

    Returns
    -------
    A0 : (2, 3) ndarray
    B : (k, 2, 3) ndarray

    Examples
    --------
    >>> A0, B = model_basis("translation")
    >>> A0.tolist(), B.shape
    ([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]], (2, 2, 3))
    """
    check_model(model)
    if model == "affine":
        return np.zeros((2, 3)), np.eye(6).reshape(6, 2, 3)
    if model == "similarity":
        B = np.zeros((4, 2, 3))
        B[0] = [[1, 0, 0], [0, 1, 0]]
        B[1] = [[0, -1, 0], [1, 0, 0]]
        B[2, 0, 2] = B[3, 1, 2] = 1.0
        return np.zeros((2, 3)), B
    B = np.zeros((2, 2, 3))
    B[0, 0, 2] = B[1, 1, 2] = 1.0
    return np.eye(2, 3), B


def affine_from_model_params(theta: ArrayLike, model: str = "affine") -> NDArray[np.float64]:
    """``(2, 3)`` matrix of a model's parameters (:data:`MOTION_MODELS` order).

    Examples
    --------
    >>> affine_from_model_params([0.0, 1.0, 5.0, 0.0], "similarity")   # 90 degrees, shift 5
    array([[ 0., -1.,  5.],
           [ 1.,  0.,  0.]])
    """
    A0, B = model_basis(model)
    t = check_matrix(np.reshape(np.asarray(theta, dtype=float), -1), (B.shape[0],), name="theta")
    return A0 + np.tensordot(t, B, axes=1)


def model_params_from_affine(A: ArrayLike, model: str = "affine") -> NDArray[np.float64]:
    """Return the model's parameters closest to ``A`` (exact when ``A`` is of that model).

    Examples
    --------
    >>> model_params_from_affine([[1.0, 0.0, 7.0], [0.0, 1.0, -2.0]], "translation")
    array([ 7., -2.])
    """
    M = _affine(A)
    check_model(model)
    if model == "affine":
        return M.reshape(-1).copy()
    if model == "similarity":
        return np.array([(M[0, 0] + M[1, 1]) / 2, (M[1, 0] - M[0, 1]) / 2, M[0, 2], M[1, 2]])
    return M[:, 2].copy()


def _affine(A: ArrayLike, name: str = "A") -> NDArray[np.float64]:
    M = np.asarray(A, dtype=float)
    if M.shape == (3, 3):
        if not np.allclose(M[2], [0.0, 0.0, 1.0]):
            raise ValueError(
                f"`{name}` is 3x3 but its last row is {M[2].tolist()}, not [0, 0, 1]: that is "
                "a homography, not an affine map"
            )
        M = M[:2]
    return check_matrix(M, (2, 3), name=name)


def apply_affine(A: ArrayLike, points: ArrayLike) -> NDArray[np.float64]:
    """Map ``(N, 2)`` points through a ``(2, 3)`` (or ``(3, 3)`` affine) matrix.

    Examples
    --------
    >>> apply_affine([[1.0, 0.0, 5.0], [0.0, 2.0, 0.0]], [[1.0, 1.0]])
    array([[6., 2.]])
    """
    M = _affine(A)
    p = check_points(points, 2, name="points", min_n=0)
    return p[:, :1] * M[:, 0] + p[:, 1:2] * M[:, 1] + M[:, 2]  # no BLAS for tall arrays


def invert_affine(A: ArrayLike) -> NDArray[np.float64]:
    """Return the inverse map, ``(2, 3)``.

    Raises
    ------
    DegenerateConfigurationError
        If the linear part is singular.

    Examples
    --------
    >>> invert_affine([[2.0, 0.0, 4.0], [0.0, 1.0, -1.0]])
    array([[ 0.5,  0. , -2. ],
           [ 0. ,  1. ,  1. ]])
    """
    M = _affine(A)
    L = M[:, :2]
    if abs(np.linalg.det(L)) < 1e-14 * max(1.0, np.abs(L).max() ** 2):
        raise DegenerateConfigurationError(
            "the affine map collapses the plane onto a line (singular 2x2 part): it has no "
            "inverse; check the correspondences it was fitted to"
        )
    Li = np.linalg.inv(L)
    return np.column_stack([Li, -Li @ M[:, 2]])


def compose_affines(A: ArrayLike, B: ArrayLike) -> NDArray[np.float64]:
    """Return ``A o B`` (first ``B``, then ``A``) as ``(2, 3)``.

    Examples
    --------
    >>> compose_affines([[1, 0, 1], [0, 1, 0]], [[2, 0, 0], [0, 2, 0]])
    array([[2., 0., 1.],
           [0., 2., 0.]])
    """
    Ma, Mb = _affine(A, "A"), _affine(B, "B")
    return np.column_stack([Ma[:, :2] @ Mb[:, :2], Ma[:, :2] @ Mb[:, 2] + Ma[:, 2]])


def affine_from_params(params: ArrayLike) -> NDArray[np.float64]:
    """``(2, 3)`` matrix from the six parameters in :data:`AFFINE_PARAM_NAMES` order.

    Examples
    --------
    >>> affine_from_params([1, 0, 3, 0, 1, 4])
    array([[1., 0., 3.],
           [0., 1., 4.]])
    """
    return check_matrix(
        np.reshape(np.asarray(params, dtype=float), -1), (6,), name="params"
    ).reshape(2, 3)


@dataclass(frozen=True, repr=False, kw_only=True)
class AffineFit:
    """Result of :func:`fit_affine` and :func:`ransac_affine` (labkit's estimator contract).

    Attributes
    ----------
    A : (2, 3) ndarray
        ``dst ~ A @ [src, 1]``.
    residuals : (N, 2) ndarray
        Observed minus predicted, ``dst - A src``, for every correspondence (inliers and
        outliers), pixels.
    rms : float
        ``sqrt(mean ||e_i||^2)`` over the inliers, pixels.
    inliers : (N,) ndarray of bool
        The correspondences the fit used (all of them for :func:`fit_affine`; RANSAC's
        consensus set).
    param_names, params, covariance
        The model's parameters (for ``affine`` the six entries of ``A`` row by row) and
        their covariance from the least-squares fit on the inliers (``sigma^2 (D^T D)^{-1}``,
        ``sigma^2`` from the residuals; NaN without redundant correspondences).
    std : dict
        1 sigma per parameter.
    camera, poses
        ``None`` and ``()``: an image registration estimates no camera and no pose.
    best_sample : (3,) ndarray of int or None
        RANSAC's winning minimal sample (indices into the correspondences).
    n_samples : int
        Minimal samples tried (0 for :func:`fit_affine`).
    threshold : float or None
        RANSAC's inlier threshold (pixels).
    model : str
        The motion model (:data:`MOTION_MODELS`).
    """

    A: NDArray[np.float64]
    residuals: NDArray[np.float64]
    rms: float
    inliers: NDArray[np.bool_]
    params: NDArray[np.float64]
    covariance: NDArray[np.float64]
    param_names: tuple[str, ...] = AFFINE_PARAM_NAMES
    camera: Any = None
    poses: tuple[Any, ...] = ()
    best_sample: NDArray[np.intp] | None = None
    n_samples: int = 0
    threshold: float | None = field(default=None)
    model: str = "affine"

    @property
    def std(self) -> dict[str, float]:
        """``{name: 1 sigma}`` of the six parameters."""
        s = np.sqrt(np.abs(np.diag(self.covariance)))
        return {n: float(v) for n, v in zip(self.param_names, s, strict=True)}

    @property
    def n_inliers(self) -> int:
        """Number of correspondences in :attr:`inliers`."""
        return int(self.inliers.sum())

    def __call__(self, points: ArrayLike) -> NDArray[np.float64]:
        """Map points through :attr:`A`."""
        return apply_affine(self.A, points)

    def __repr__(self) -> str:
        a = np.array2string(self.A, precision=4, suppress_small=True, separator=", ")
        a = " ".join(a.split())
        return (
            f"AffineFit(A={a}, rms={self.rms:.4g} px, inliers={self.n_inliers}/{self.inliers.size})"
        )


def _pairs(
    src: ArrayLike, dst: ArrayLike, min_n: int
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    s = check_points(src, 2, name="src")
    d = check_points(dst, 2, name="dst")
    if s.shape[0] != d.shape[0]:
        raise ValueError(
            f"`src` has {s.shape[0]} points but `dst` has {d.shape[0]}; they must correspond "
            "one to one (row i of each is the same scene point)"
        )
    if s.shape[0] < min_n:
        raise ValueError(f"an affine map needs at least {min_n} correspondences, got {s.shape[0]}")
    return s, d


def _normaliser(p: NDArray[np.float64]) -> NDArray[np.float64]:
    """Hartley's similarity: centroid to 0, mean distance sqrt(2)."""
    c = p.mean(axis=0)
    d = np.sqrt(((p - c) ** 2).sum(axis=1)).mean()
    s = np.sqrt(2.0) / d if d > 0 else 1.0
    return np.array([[s, 0.0, -s * c[0]], [0.0, s, -s * c[1]], [0.0, 0.0, 1.0]])


def _solve(
    s: NDArray[np.float64], d: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64]] | None:
    """Normalised least-squares affine; ``None`` if the source points are collinear."""
    Ts, Td = _normaliser(s), _normaliser(d)
    sn = s @ Ts[:2, :2].T + Ts[:2, 2]
    dn = d @ Td[:2, :2].T + Td[:2, 2]
    X = np.column_stack([sn, np.ones(sn.shape[0])])
    U, S, Vt = np.linalg.svd(X, full_matrices=False)
    if S[-1] < 1e-10 * S[0]:
        return None
    An = (Vt.T / S) @ (U.T @ dn)  # (3, 2): the pseudo-inverse solution, both rows at once
    M = np.vstack([An.T, [0.0, 0.0, 1.0]])
    A = np.asarray(np.linalg.solve(Td, M @ Ts)[:2], dtype=np.float64)
    X1 = np.column_stack([s, np.ones(s.shape[0])])
    XtX_inv: NDArray[np.float64] = np.linalg.pinv(X1.T @ X1)
    return A, XtX_inv


def _solve_model(
    s: NDArray[np.float64], d: NDArray[np.float64], model: str
) -> tuple[NDArray[np.float64], NDArray[np.float64]] | None:
    """Least squares for any model: ``(A, (D^T D)^-1)``; ``None`` if it is not determined."""
    if model == "affine":
        sol = _solve(s, d)
        if sol is None:
            return None
        return sol[0], np.asarray(np.kron(np.eye(2), sol[1]), dtype=np.float64)
    A0, B = model_basis(model)
    c = s.mean(axis=0)
    s1 = np.column_stack([s - c, np.ones(s.shape[0])])  # centred: better conditioned
    D = np.stack([(s1 @ Bi.T).reshape(-1) for Bi in B], axis=1)  # column i: B_i [s - c; 1]
    rhs = (d - apply_affine(A0, s)).reshape(-1)
    norms = np.linalg.norm(D, axis=0)
    if np.any(norms == 0):
        return None
    U, S, Vt = np.linalg.svd(D / norms, full_matrices=False)
    if S[-1] < 1e-10 * S[0]:
        return None
    theta_c = (Vt.T @ ((U.T @ rhs) / S)) / norms
    # the centred basis in the original coordinates: B_i [s - c; 1] = [L_i, t_i - L_i c] [s; 1]
    Bt = np.stack([np.column_stack([Bi[:, :2], Bi[:, 2] - Bi[:, :2] @ c]) for Bi in B])
    A = A0 + np.tensordot(theta_c, Bt, axes=1)
    T = np.stack([model_params_from_affine(b, model) for b in Bt], axis=1)  # theta = T theta_c
    return A, T @ np.linalg.pinv(D.T @ D) @ T.T


def _result(
    A: NDArray[np.float64],
    cov_unit: NDArray[np.float64],
    s: NDArray[np.float64],
    d: NDArray[np.float64],
    inliers: NDArray[np.bool_],
    model: str,
    **extra: Any,
) -> AffineFit:
    res = d - apply_affine(A, s)
    n = int(inliers.sum())
    sq = (res[inliers] ** 2).sum()
    rms = float(np.sqrt(sq / n))
    names = MOTION_MODELS[model][0]
    dof = 2 * n - len(names)
    sigma2 = sq / dof if dof > 0 else np.nan
    res.setflags(write=False)
    return AffineFit(
        A=A,
        residuals=res,
        rms=rms,
        inliers=inliers,
        params=model_params_from_affine(A, model),
        covariance=cov_unit * sigma2,
        param_names=names,
        model=model,
        **extra,
    )


def fit_affine(src: ArrayLike, dst: ArrayLike, *, model: str = "affine") -> AffineFit:
    r"""Least-squares affine map ``dst ~ A src`` (Eq. 5) from N >= 3 correspondences.

    Parameters
    ----------
    src : (N, 2) array_like
        Points in the first image.
    dst : (N, 2) array_like
        The same scene points in the second image.
    model : {'affine', 'similarity', 'translation'}, keyword-only
        The full affine map of Eq. 5 (default), or a constrained one
        (:data:`MOTION_MODELS`): fewer parameters, fewer correspondences needed (2, 1),
        and no shear or stretch to extrapolate when the correspondences cover only a thin
        band of the overlap.

    Returns
    -------
    AffineFit
        ``A`` minimises :math:`\sum_i \|dst_i - A\,[src_i, 1]\|^2`.

    Raises
    ------
    ValueError
        Mismatched or too few points.
    DegenerateConfigurationError
        Collinear source points (the map is not determined across the line).

    Notes
    -----
    The two rows of ``A`` are two independent linear least-squares problems with the same
    design matrix :math:`X = [u_1\ v_1\ 1]`; both are solved at once by the SVD of ``X``
    after Hartley's normalisation of both point sets (centroid at the origin, mean distance
    :math:`\sqrt2`), never by the normal equations (Hartley & Zisserman, *Multiple View
    Geometry*, 2nd ed., sec. 4.4). The constrained models are linear in their parameters
    too, :math:`A(\theta) = A_0 + \sum_i \theta_i B_i` (:func:`model_basis`), and solved
    the same way after centring the source points.

    Examples
    --------
    >>> src = np.array([[0.0, 0.0], [10.0, 0.0], [0.0, 10.0], [10.0, 10.0]])
    >>> fit = fit_affine(src, src + [300.0, -2.0])
    >>> fit.A.round(12) + 0.0
    array([[  1.,   0., 300.],
           [  0.,   1.,  -2.]])
    >>> fit_affine(src, src + [300.0, -2.0], model="translation").params.round(12) + 0.0
    array([300.,  -2.])
    >>> fit_affine([[0, 0], [1, 1], [2, 2]], [[0, 0], [1, 1], [2, 2]])
    Traceback (most recent call last):
    ...
    labkit.errors.DegenerateConfigurationError: the source points are collinear: the affine map is not determined by them; pick correspondences that span the overlap in both directions
    """  # noqa: E501
    model = check_model(model)
    s, d = _pairs(src, dst, MOTION_MODELS[model][1])
    sol = _solve_model(s, d, model)
    if sol is None:
        what = "collinear" if model == "affine" else "coincident"
        raise DegenerateConfigurationError(
            f"the source points are {what}: the {model} map is not determined by them; pick "
            "correspondences that span the overlap in both directions"
        )
    return _result(*sol, s, d, np.ones(s.shape[0], dtype=bool), model)


def minimal_samples(
    n: int, k: int, rng: np.random.Generator | int, *, size: int = 3
) -> NDArray[np.intp]:
    """``(k, size)`` random minimal samples of distinct indices in ``range(n)``.

    Handing the same samples to :func:`ransac_affine` twice gives the same result, which is
    how the lab grades RANSAC.

    Examples
    --------
    >>> s = minimal_samples(10, 4, np.random.default_rng(0))
    >>> s.shape, bool(np.all([len(set(row)) == 3 for row in s]))
    ((4, 3), True)
    """
    g = check_rng(rng)
    if n < size:
        raise ValueError(f"need at least {size} correspondences to draw samples, got {n}")
    return np.array(
        [g.choice(n, size=size, replace=False) for _ in range(int(k))], dtype=np.intp
    ).reshape(-1, size)


def ransac_affine(
    src: ArrayLike,
    dst: ArrayLike,
    *,
    threshold: float = 3.0,
    samples: ArrayLike | None = None,
    rng: np.random.Generator | int | None = None,
    max_samples: int = 2000,
    confidence: float = 0.99,
    refine: bool = True,
    model: str = "affine",
) -> AffineFit:
    r"""Robust affine registration: RANSAC, then least squares on the consensus set.

    Parameters
    ----------
    src, dst : (N, 2) array_like
        Putative correspondences (some may be wrong).
    threshold : float, keyword-only
        A correspondence supports a candidate map when
        :math:`\|dst_i - A\,src_i\| \le` ``threshold`` (pixels; OpenCV's
        ``ransacReprojThreshold``).
    samples : (K, m) array_like of int, keyword-only, optional
        The candidate minimal samples (``m = 3`` correspondences for the affine model),
        tried in this order: deterministic. Degenerate samples (three collinear source
        points) are skipped.
    rng : Generator or int, keyword-only, optional
        Draws the samples when ``samples`` is not given (required then), stopping
        adaptively once ``confidence`` is reached (OpenCV's rule
        :math:`k = \log(1 - p) / \log(1 - w^3)` with the best inlier ratio ``w`` so far).
    max_samples : int, keyword-only
        Upper bound on drawn samples.
    confidence : float, keyword-only
    refine : bool, keyword-only
        Refit by least squares on the winning consensus set (default); False returns the
        winning minimal sample's exact map.
    model : str, keyword-only
        Motion model (:data:`MOTION_MODELS`); its minimal sample size ``m``.

    Returns
    -------
    AffineFit
        ``inliers`` is the winning consensus set (the largest; the first one on ties), as
        ``cv2.estimateAffine2D``'s mask; ``best_sample`` its sample.

    Raises
    ------
    ValueError
        Bad inputs, no ``samples`` and no ``rng``.
    DegenerateConfigurationError
        Every sample is degenerate, or the consensus set is collinear.

    Examples
    --------
    >>> g = np.random.default_rng(1)
    >>> src = g.uniform(0, 100, (30, 2))
    >>> dst = src @ np.array([[1.0, 0.02], [-0.02, 1.0]]).T + [250.0, 3.0]
    >>> dst[:5] += 40.0                                        # five wrong matches
    >>> fit = ransac_affine(src, dst, threshold=1.0, rng=g)
    >>> fit.n_inliers, bool(np.all(~fit.inliers[:5])), round(fit.rms, 9)
    (25, True, 0.0)
    """
    model = check_model(model)
    m = MOTION_MODELS[model][1]
    s, d = _pairs(src, dst, m)
    thr = check_positive(threshold, name="threshold")
    n = s.shape[0]
    if samples is not None:
        S = np.asarray(samples)
        if S.ndim != 2 or S.shape[1] != m or S.shape[0] < 1 or S.dtype.kind not in "iu":
            raise ValueError(
                f"expected `samples` as a (K, {m}) array of integer indices ({m} "
                f"correspondences per sample for the {model} model), got shape {S.shape} "
                f"dtype {S.dtype}"
            )
        if S.min() < 0 or S.max() >= n:
            raise ValueError(f"`samples` holds indices outside 0..{n - 1}")
        draws: Any = iter(S.astype(np.intp))
        adaptive = False
    else:
        if rng is None:
            raise ValueError(
                "pass either the candidate `samples` (deterministic) or an `rng` to draw them"
            )
        g = check_rng(rng)
        draws = (g.choice(n, size=m, replace=False) for _ in range(int(max_samples)))
        adaptive = True
    budget = int(max_samples)
    best_count, best_mask, best_A, best_sample = -1, None, None, None
    tried = 0
    for idx in draws:
        if adaptive and tried >= budget:
            break
        tried += 1
        if len(set(idx.tolist())) < m:
            continue
        sol = _solve_model(s[idx], d[idx], model)
        if sol is None:
            continue
        A = sol[0]
        err = np.linalg.norm(d - apply_affine(A, s), axis=1)
        mask = err <= thr
        count = int(mask.sum())
        if count > best_count:
            best_count, best_mask, best_A, best_sample = count, mask, A, idx
            if adaptive:
                w = count / n
                if w >= 1.0:
                    break
                need = np.log(1 - confidence) / np.log(max(1e-12, 1 - w**m))
                budget = min(budget, int(np.ceil(need)))
    if best_mask is None or best_A is None:
        raise DegenerateConfigurationError(
            "every candidate sample is degenerate (three collinear source points): no map "
            "to test; draw samples from correspondences that span the overlap"
        )
    sol = _solve_model(s[best_mask], d[best_mask], model)
    if sol is None:
        raise DegenerateConfigurationError(
            "the consensus set is collinear: the refit is not determined across its line"
        )
    A, cov_unit = sol
    if not refine:
        A = best_A
    return _result(
        A,
        cov_unit,
        s,
        d,
        best_mask,
        model,
        best_sample=np.asarray(best_sample, dtype=np.intp),
        n_samples=tried,
        threshold=thr,
    )
