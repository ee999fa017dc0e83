"""Camera refinement by GLSDC: pinhole + Brown-Conrady from a non-planar rig.

The DLT (:mod:`labkit.calib.dlt`) is linear and cannot model lens distortion. Starting
from it, :func:`refine_camera` minimises the reprojection error over all (or a chosen
subset) of the 16 parameters in :data:`PARAM_NAMES` with :func:`labkit.calib.glsdc.glsdc`
and an analytic Jacobian, and reports each parameter's standard deviation.

The camera is ``p = R(rvec) X + t`` (``R, t = T_cam_world``) seen by
:class:`labkit.models.PinholeCamera` with :class:`labkit.models.BrownConrady` distortion
(their docstrings hold the equations; an optional skew ``s`` as in the DLT's ``K``):
:func:`pixels_from_params` and :func:`jacobian_from_params` go through
:meth:`~labkit.models.PinholeCamera.project_params` and
:func:`labkit.geometry.pose_jacobian`.

Parameter vector layout (``x``, 16 values): see :data:`PARAM_NAMES`. Pixel vectors are
interleaved ``[u0, v0, u1, v1, ...]`` (``q.ravel()`` of an ``(N, 2)`` array).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial.transform import Rotation

from labkit._validate import as_float_array, check_matrix, check_vector
from labkit.calib.dlt import DLTResult, calibrate_dlt, check_correspondences, rms_error
from labkit.calib.glsdc import GLSDCResult, glsdc
from labkit.calib.result import CalibrationResult
from labkit.errors import DegenerateConfigurationError
from labkit.geometry import R_from_rvec, RigidTransform, pose_jacobian
from labkit.models import PinholeCamera
from labkit.models.pinhole import pinhole_pixels

__all__ = [
    "PARAM_NAMES",
    "INTRINSIC_NAMES",
    "CameraRefinement",
    "params_from_dlt",
    "params_from_camera",
    "split_params",
    "pixels_from_params",
    "jacobian_from_params",
    "refine_params",
    "refine_camera",
]

#: Order of the 16 camera parameters: intrinsics, distortion (OpenCV order), pose.
PARAM_NAMES: tuple[str, ...] = (
    "fx",
    "fy",
    "cx",
    "cy",
    "skew",
    "k1",
    "k2",
    "p1",
    "p2",
    "k3",
    "rx",
    "ry",
    "rz",
    "tx",
    "ty",
    "tz",
)
#: The intrinsic (camera) parameters, without the pose.
INTRINSIC_NAMES: tuple[str, ...] = PARAM_NAMES[:10]
_INDEX = {n: i for i, n in enumerate(PARAM_NAMES)}


def _params(x: ArrayLike) -> NDArray[np.float64]:
    return check_vector(x, 16, name="x")


def _pts3(X: ArrayLike) -> NDArray[np.float64]:
    arr = as_float_array(X, "points_3d")
    if arr.ndim != 2 or arr.shape[1] != 3:
        raise ValueError(f"expected `points_3d` with shape (N, 3), got {arr.shape}")
    return arr


def params_from_camera(
    K: ArrayLike, dist_coeffs: ArrayLike | None, R: ArrayLike, t: ArrayLike
) -> NDArray[np.float64]:
    """Pack ``K``, ``(k1, k2, p1, p2[, k3])``, ``R_cam_world``, ``t_cam_world`` into ``x``.

    Examples
    --------
    >>> x = params_from_camera(np.diag([800.0, 790.0, 1.0]), None, np.eye(3), [0, 0, 5])
    >>> x[:2].tolist(), float(x[-1])
    ([800.0, 790.0], 5.0)
    """
    d = None if dist_coeffs is None else check_vector(dist_coeffs, (4, 5), name="dist_coeffs")
    intrinsics = PinholeCamera.from_K(K, dist_coeffs=d).params
    R = check_matrix(R, (3, 3), name="R")
    rvec = Rotation.from_matrix(R).as_rotvec()
    t = check_vector(t, 3, name="t")
    return np.concatenate([intrinsics, rvec, t])


def params_from_dlt(result: DLTResult) -> NDArray[np.float64]:
    """Return the 16-vector ``x`` of a DLT result (distortion zero): GLSDC's start."""
    return params_from_camera(result.K, None, result.R, result.t)


def split_params(
    x: ArrayLike,
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Unpack ``x`` into ``(K, dist_coeffs (5,), R, t)``.

    Examples
    --------
    >>> K, d, R, t = split_params(np.r_[800, 800, 320, 240, 0, np.zeros(8), 0, 0, 5.0])
    >>> float(K[0, 2]), d.shape, np.allclose(R, np.eye(3)), float(t[2])
    (320.0, (5,), True, 5.0)
    """
    x = _params(x)
    K = PinholeCamera.from_params(x[:10]).K
    return K, x[5:10].copy(), R_from_rvec(x[10:13]), x[13:16].copy()


def _camera_frame(
    x: NDArray[np.float64], X: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """``(R X, R X + t)`` of the world points for the 16-vector ``x``; raise if behind."""
    Rp = X @ R_from_rvec(x[10:13]).T
    p = Rp + x[13:16]
    z = p[:, 2]
    if np.any(z <= 0):
        raise ValueError(
            f"{int(np.sum(z <= 0))} point(s) are behind the camera for these parameters; "
            f"start from a valid pose (e.g. the DLT's)"
        )
    return Rp, p


def pixels_from_params(x: ArrayLike, points_3d: ArrayLike) -> NDArray[np.float64]:
    """Project ``(N, 3)`` world points with the 16-parameter camera ``x``; ``(N, 2)`` pixels.

    Examples
    --------
    >>> x = np.r_[800, 800, 320, 240, 0, np.zeros(8), 0, 0, 5.0]
    >>> pixels_from_params(x, [[0.5, -0.25, 0.0]])
    array([[400., 200.]])
    """
    x = _params(x)
    _, p = _camera_frame(x, _pts3(points_3d))
    return pinhole_pixels(x[:10], p)[0]


def jacobian_from_params(x: ArrayLike, points_3d: ArrayLike) -> NDArray[np.float64]:
    """Analytic Jacobian ``d pixels / d x`` of :func:`pixels_from_params`, ``(2N, 16)``.

    Rows are interleaved (``u`` of point *i* at ``2 i``, ``v`` at ``2 i + 1``); columns
    follow :data:`PARAM_NAMES`.

    Notes
    -----
    The intrinsic columns are :meth:`labkit.models.PinholeCamera.project_params`'s; the
    pose columns chain its derivative by the point with
    :func:`labkit.geometry.pose_jacobian` for a rotation-vector pose (the SO(3) left
    Jacobian; the same derivative as Gallego & Yezzi, "A compact formula for the
    derivative of a 3-D rotation in exponential coordinates", JMIV 2015).

    Examples
    --------
    >>> x = np.r_[800, 800, 320, 240, 0, np.zeros(8), 0, 0, 5.0]
    >>> J = jacobian_from_params(x, [[0.5, -0.25, 0.0]])
    >>> J.shape, float(J[0, 0]), float(J[0, 13])
    ((2, 16), 0.1, 160.0)
    """
    x = _params(x)
    Rp, p = _camera_frame(x, _pts3(points_3d))
    _, J_point, J_intr = pinhole_pixels(x[:10], p, jacobians=True)
    J_pose = pose_jacobian(Rp, rvec=x[10:13], chain=J_point)
    return np.concatenate([J_intr, J_pose], axis=2).reshape(2 * p.shape[0], 16)


# --------------------------------------------------------------------------- estimation
def _free_index(free: Sequence[str] | str | None) -> NDArray[np.intp]:
    if free is None or free == "all":
        return np.arange(16)
    if isinstance(free, str):
        free = (free,)
    names = list(free)
    unknown = [f for f in names if f not in _INDEX]
    if unknown:
        raise ValueError(f"unknown parameter name(s) {unknown}; choose from {list(PARAM_NAMES)}")
    if len(set(names)) != len(names) or not names:
        raise ValueError("`free` must list each parameter name at most once, and at least one")
    return np.array(sorted(_INDEX[f] for f in names), dtype=np.intp)


def refine_params(
    points_3d: ArrayLike,
    points_2d: ArrayLike,
    x0: ArrayLike,
    *,
    free: Sequence[str] | str | None = None,
    sigma_px: float | None = None,
    tol: float = 1e-10,
    max_iter: int = 50,
) -> GLSDCResult:
    """GLSDC on the reprojection error over the ``free`` entries of ``x`` (the rest fixed).

    Parameters
    ----------
    points_3d : (N, 3) array_like
    points_2d : (N, 2) array_like
    x0 : (16,) array_like
        Start (e.g. :func:`params_from_dlt`); fixed parameters keep their value.
    free : sequence of str or "all", optional
        Names from :data:`PARAM_NAMES` to estimate; all 16 by default.
    sigma_px : float, optional
        Known pixel noise (1 sigma per coordinate): weights ``1 / sigma_px^2`` and an
        absolute covariance. Otherwise unit weights and the a-posteriori variance factor.
    tol, max_iter
        See :func:`labkit.calib.glsdc.glsdc`.

    Returns
    -------
    GLSDCResult
        ``x`` holds the *free* parameters only, in :data:`PARAM_NAMES` order; ``residuals``
        are observed minus predicted pixels, interleaved.
    """
    X, q = check_correspondences(points_3d, points_2d)
    x_full = _params(x0)
    idx = _free_index(free)
    y = q.ravel()

    def full(xf: NDArray[np.float64]) -> NDArray[np.float64]:
        out = x_full.copy()
        out[idx] = xf
        return out

    def residual(xf: NDArray[np.float64]) -> NDArray[np.float64]:
        return y - pixels_from_params(full(xf), X).ravel()

    def jac(xf: NDArray[np.float64]) -> NDArray[np.float64]:
        return jacobian_from_params(full(xf), X)[:, idx]

    weights = None
    if sigma_px is not None:
        if not (np.isfinite(sigma_px) and sigma_px > 0):
            raise ValueError(f"expected `sigma_px` > 0, got {sigma_px!r}")
        weights = np.full(y.shape[0], 1.0 / sigma_px**2)
    return glsdc(
        residual,
        x_full[idx],
        jacobian=jac,
        weights=weights,
        tol=tol,
        max_iter=max_iter,
        absolute_sigma=sigma_px is not None,
    )


@dataclass(frozen=True, repr=False, kw_only=True)
class CameraRefinement(CalibrationResult):
    """Result of :func:`refine_camera` (frozen; the contract of :mod:`labkit.calib.result`).

    Attributes
    ----------
    camera : PinholeCamera
        The refined intrinsics and distortion.
    residuals : (N, 2) ndarray
        Observed minus predicted pixels.
    rms : float
        ``sqrt(sum ||e_i||^2 / N)`` px.
    param_names : tuple of str
        The estimated parameters (the others were held fixed).
    params : (n_free,) ndarray
        Their values.
    covariance : (n_free, n_free) ndarray
    std : dict
        Standard deviation of each estimated parameter (same units as the parameter).
    poses : tuple of one RigidTransform
        ``T_cam_world``.
    x : (16,) ndarray
        All parameters (:data:`PARAM_NAMES` order), fixed ones included.
    initial : (16,) ndarray
        The starting point (DLT).
    fit : GLSDCResult
        The solver's full output (history, Jacobian, convergence).
    """

    x: NDArray[np.float64]
    initial: NDArray[np.float64]
    fit: GLSDCResult

    @property
    def K(self) -> NDArray[np.float64]:
        """``(3, 3)`` intrinsic matrix (``camera.K``)."""
        return split_params(self.x)[0]

    @property
    def dist_coeffs(self) -> NDArray[np.float64]:
        """``(5,)`` ``k1, k2, p1, p2, k3`` (OpenCV order)."""
        return self.x[5:10].copy()

    @property
    def R(self) -> NDArray[np.float64]:
        """``R_cam_world`` (``poses[0].R``)."""
        return np.asarray(self.poses[0].R)

    @property
    def t(self) -> NDArray[np.float64]:
        """``t_cam_world`` (``poses[0].t``)."""
        return np.asarray(self.poses[0].t)

    def __repr__(self) -> str:
        p = dict(zip(PARAM_NAMES, self.x, strict=True))
        return (
            f"CameraRefinement(fx={p['fx']:.3f}, fy={p['fy']:.3f}, cx={p['cx']:.3f}, "
            f"cy={p['cy']:.3f}, k1={p['k1']:.4g}, k2={p['k2']:.4g}, "
            f"n_free={len(self.param_names)}, rms={self.rms:.4g} px, "
            f"iterations={self.fit.iterations}, converged={self.fit.converged})"
        )


def refine_camera(
    points_3d: ArrayLike,
    points_2d: ArrayLike,
    *,
    initial: DLTResult | ArrayLike | None = None,
    free: Sequence[str] | str | None = None,
    fixed: Mapping[str, float] | None = None,
    sigma_px: float | None = None,
    tol: float = 1e-10,
    max_iter: int = 50,
) -> CameraRefinement:
    """Refine a DLT calibration (pinhole + Brown-Conrady) by minimising reprojection error.

    Parameters
    ----------
    points_3d : (N, 3) array_like
        Non-planar rig points (world frame).
    points_2d : (N, 2) array_like
        Observed (distorted) pixels.
    initial : DLTResult or (16,) array_like, optional
        Start; :func:`labkit.calib.dlt.calibrate_dlt` of the same data by default.
    free : sequence of str or "all", optional
        Parameters to estimate (default: all 16 of :data:`PARAM_NAMES` except those in
        ``fixed``). Parameters not free keep their value from ``initial``.
    fixed : mapping of str to float, optional
        Parameters held at given values, e.g. ``{"skew": 0.0, "k3": 0.0}`` for the
        usual 14-parameter model (OpenCV and Bouguet fix the skew; Bouguet also ``k3``).
    sigma_px : float, optional
        Known pixel noise; see :func:`refine_params`.
    tol, max_iter
        See :func:`labkit.calib.glsdc.glsdc`.

    Returns
    -------
    CameraRefinement

    Raises
    ------
    DegenerateConfigurationError
        Degenerate rig (see :func:`labkit.calib.dlt.check_correspondences`), or more free
        parameters than the data can determine.

    Examples
    --------
    >>> intr = [800, 790, 320, 240, 0, -0.2, 0.05, 0.001, -0.001, 0]
    >>> x_true = np.r_[intr, 0.1, -0.1, 0.05, -1, -1, 12.0]
    >>> g = np.arange(5.0) * 0.5
    >>> X = np.array([[a, b, c] for a in g for b in g for c in (0.0, 1.0, 2.0)])
    >>> q = pixels_from_params(x_true, X)
    >>> res = refine_camera(X, q)
    >>> np.allclose(res.x, x_true, rtol=1e-8, atol=1e-8), res.rms < 1e-9
    (True, True)
    """
    X, q = check_correspondences(points_3d, points_2d)
    if initial is None:
        x0 = params_from_dlt(calibrate_dlt(X, q))
    elif isinstance(initial, DLTResult):
        x0 = params_from_dlt(initial)
    else:
        x0 = _params(initial)
    fixed = dict(fixed or {})
    unknown = [k for k in fixed if k not in _INDEX]
    if unknown:
        raise ValueError(
            f"unknown parameter name(s) {unknown} in `fixed`; choose from {list(PARAM_NAMES)}"
        )
    for k, v in fixed.items():
        x0[_INDEX[k]] = float(v)
    if free is None and fixed:
        free = [n for n in PARAM_NAMES if n not in fixed]
    idx = _free_index(free)
    clash = sorted(set(fixed) & {PARAM_NAMES[i] for i in idx})
    if clash:
        raise ValueError(f"parameter(s) {clash} are both free and fixed; list each in one of them")
    if 2 * X.shape[0] <= idx.shape[0]:
        raise DegenerateConfigurationError(
            f"{X.shape[0]} points give {2 * X.shape[0]} equations for {idx.shape[0]} free "
            f"parameters; add points or fix parameters"
        )
    fit = refine_params(
        X, q, x0, free=[PARAM_NAMES[i] for i in idx], sigma_px=sigma_px, tol=tol, max_iter=max_iter
    )
    x = x0.copy()
    x[idx] = fit.x
    K, d, R, t = split_params(x)
    residuals = fit.residuals.reshape(-1, 2)
    return CameraRefinement(
        camera=PinholeCamera.from_K(K, dist_coeffs=d),
        residuals=residuals,
        rms=rms_error(residuals),
        param_names=tuple(PARAM_NAMES[i] for i in idx),
        params=fit.x.copy(),
        covariance=fit.covariance,
        poses=(RigidTransform(R, t),),
        x=x,
        initial=x0,
        fit=fit,
    )
