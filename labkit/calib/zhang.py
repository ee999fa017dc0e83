"""Zhang's planar calibration: homographies, closed-form K, extrinsics, distortion, refinement.

The method (Zhang 2000, https://doi.org/10.1109/34.888718) in five steps, each a public
function importable from here so lab 02 can build it up one piece at a time:

1. :func:`fit_homography` for each view: board plane (X, Y) -> pixels, normalised DLT
   (:mod:`labkit.calib.homography`).
2. :func:`zhang_v_matrix` stacks two rows ``v_12`` and ``v_11 - v_22`` per view; the null
   vector of ``V b = 0`` is the image of the absolute conic ``B = K^-T K^-1``
   (:func:`intrinsics_from_homographies`, :func:`K_from_B`; :mod:`labkit.calib.closed_form`).
3. :func:`extrinsics_from_homography` recovers each view's ``R, t`` from ``K^-1 H``.
4. :func:`fit_distortion_linear` initialises the distortion coefficients by linear least
   squares (Zhang 2000, section 3.3).
5. :func:`calibrate_zhang` refines every intrinsic and every view's pose by
   Levenberg-Marquardt on the reprojection error with the shared engine
   (:mod:`labkit.calib.bundle`: the intrinsics are its global block, each board pose a
   local one, reduced by the Schur complement as in bundle adjustment).

The lens is :class:`labkit.models.PinholeCamera` with :class:`labkit.models.BrownConrady`
distortion (their docstrings hold the equations), projected through
:meth:`~labkit.models.PinholeCamera.project_params`; the optimum matches
``cv2.calibrateCamera`` with the flags of :data:`DISTORTION_MODELS`
(:mod:`labkit.calib.closed_form` has the table).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from labkit._validate import as_float_array, check_image_size, check_matrix, check_points
from labkit.calib.bundle import (
    BundleProblem,
    BundleSolution,
    local_from_poses,
    poses_from_local,
    retract_poses,
    solve_bundle,
)
from labkit.calib.closed_form import (
    DISTORTION_MODELS,
    K_from_B,
    check_not_parallel,
    extrinsics_from_homographies,
    extrinsics_from_homography,
    fit_distortion_linear,
    intrinsic_names,
    intrinsics_from_homographies,
    min_views,
    pixel_conditioning,
    v_ij,
    zhang_v_matrix,
)
from labkit.calib.homography import apply_homography, fit_homographies, fit_homography, plane_points
from labkit.calib.result import CalibrationResult, format_array
from labkit.calib.views import check_inside, check_views, rotate_by_view, stack_views
from labkit.errors import ConvergenceError, DegenerateConfigurationError
from labkit.geometry import RigidTransform, pose_jacobian
from labkit.models import PinholeCamera
from labkit.models.pinhole import pinhole_pixels

__all__ = [
    "DISTORTION_MODELS",
    "fit_homography",
    "apply_homography",
    "v_ij",
    "zhang_v_matrix",
    "K_from_B",
    "intrinsics_from_homographies",
    "extrinsics_from_homography",
    "fit_distortion_linear",
    "project_points",
    "residuals_from_params",
    "planar_problem",
    "ZhangCalibration",
    "calibrate_zhang",
    "min_views",
    "pixel_conditioning",
]

_PARAM_NAMES = PinholeCamera.PARAM_NAMES


# --------------------------------------------------------------------------- projection


def project_points(
    object_points: ArrayLike, K: ArrayLike, dist: ArrayLike | None, rvec: ArrayLike, tvec: ArrayLike
) -> NDArray[np.float64]:
    """Project board (or any) points with OpenCV's pinhole + Brown-Conrady model.

    Parameters
    ----------
    object_points : (N, 3) or (N, 2) array_like
        Points in the board frame ((N, 2) means z = 0).
    K : (3, 3) array_like
    dist : (5,) array_like or None
        ``k1 k2 p1 p2 k3`` (fewer entries are padded with zeros).
    rvec, tvec : (3,) array_like
        ``T_cam_board``.

    Returns
    -------
    (N, 2) ndarray of float64
        The same numbers as ``cv2.projectPoints`` (through
        :meth:`labkit.models.PinholeCamera.project_params`).

    Examples
    --------
    >>> K = np.array([[500.0, 0, 320], [0, 500, 240], [0, 0, 1]])
    >>> project_points([[0.0, 0.0, 0.0]], K, None, [0, 0, 0], [0.1, 0, 1.0])
    array([[370., 240.]])
    """
    arr = as_float_array(object_points, "object_points")
    P = (
        np.column_stack([plane_points(arr, "object_points"), np.zeros(len(arr))])
        if (arr.ndim == 2 and arr.shape[1] == 2)
        else check_points(arr, 3, name="object_points")
    )
    K = check_matrix(K, (3, 3), name="K")
    d = np.zeros(5)
    if dist is not None:
        dv = as_float_array(dist, "dist").reshape(-1)
        if dv.size > 5:
            raise ValueError(
                f"expected at most 5 distortion coefficients k1 k2 p1 p2 k3, got {dv.size}"
            )
        d[: dv.size] = dv
    T = RigidTransform.from_rvec_tvec(as_float_array(rvec, "rvec").reshape(3), tvec)
    full = PinholeCamera.from_K(K, dist_coeffs=d).params
    return pinhole_pixels(full, T.apply(P), invalid="raise")[0]


def residuals_from_params(
    params: ArrayLike,
    object_points: Sequence[ArrayLike],
    image_points: Sequence[ArrayLike],
    *,
    distortion: str = "radial2",
    skew: bool = False,
) -> NDArray[np.float64]:
    """Return the refinement's residuals: observed minus predicted pixels of every corner.

    Parameters
    ----------
    params : (n_intr + 6 V,) array_like
        ``[fx, fy, cx, cy, (skew), <free coefficients of the model>, rvec_1, tvec_1, ...,
        rvec_V, tvec_V]``, e.g. ``[fx fy cx cy k1 k2 r t ...]`` for ``"radial2"``.
    object_points : sequence of V (N_v, 3) or (N_v, 2) array_like
    image_points : sequence of V (N_v, 2) array_like
    distortion : str
        See :data:`DISTORTION_MODELS`.
    skew : bool

    Returns
    -------
    (2 sum N_v,) ndarray of float64
        ``[du_1, dv_1, du_2, dv_2, ...]`` view by view, ``d = q_observed - q_predicted``.
        The RMS reprojection error is ``sqrt(sum(r**2) / sum(N_v))`` (per point, OpenCV's
        definition).

    Examples
    --------
    >>> K = [500.0, 500.0, 320.0, 240.0, 0.0, 0.0]
    >>> r = residuals_from_params(K + [0, 0, 0, 0, 0, 1.0], [[[0, 0, 0]]], [[[321.0, 240.0]]])
    >>> r
    array([1., 0.])
    """
    names = intrinsic_names(distortion, skew)
    p = as_float_array(params, "params").reshape(-1)
    obj, img = check_views(object_points, image_points, min_points=1)
    nv = len(obj)
    want = len(names) + 6 * nv
    if p.size != want:
        raise ValueError(
            f"expected `params` with {want} entries ({len(names)} intrinsics {names} + 6 per "
            f"view for {nv} views), got {p.size}"
        )
    full = np.zeros(10)
    full[[_PARAM_NAMES.index(n) for n in names]] = p[: len(names)]
    P, Q, view = stack_views(obj, img)
    problem = planar_problem(P, Q, view, full, names)
    rt = p[len(names) :].reshape(nv, 6)
    L = local_from_poses([RigidTransform.from_rvec_tvec(v[:3], v[3:]) for v in rt])
    r, _, _ = problem.evaluate(p[: len(names)], L, False)
    return r


def planar_problem(
    board_points: NDArray[np.float64],
    pixels: NDArray[np.float64],
    view: NDArray[np.intp],
    full_params: NDArray[np.float64],
    free: Sequence[str],
    *,
    model: type = PinholeCamera,
) -> BundleProblem:
    """Build the planar bundle: free intrinsics (global), one board pose per view (local).

    Parameters
    ----------
    board_points : (M, 3) ndarray
        Stacked board points (:func:`labkit.calib.views.stack_views`).
    pixels : (M, 2) ndarray
        Their observed pixels.
    view : (M,) ndarray of int
        View of each point, non-decreasing.
    full_params : (n,) ndarray
        All parameters of the lens ``model`` (its ``PARAM_NAMES``); the ``free`` ones are
        overwritten by the global parameters, the others stay fixed.
    free : sequence of str
        The free intrinsics.
    model : labkit.models class, keyword-only
        The lens model: :class:`~labkit.models.PinholeCamera` (Zhang's method) or any
        :class:`~labkit.models.ParametricModel` (a fisheye calibration), projected through
        its ``project_params`` kernel.

    Returns
    -------
    BundleProblem
        Residuals observed minus predicted (``u, v`` interleaved per point), local blocks
        ``[R.ravel(), t]`` of ``T_cam_board`` (:func:`labkit.calib.bundle.local_from_poses`),
        moved by 6-dimensional steps (:func:`labkit.calib.bundle.retract_poses`).

    Examples
    --------
    >>> P = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]])
    >>> full = np.array([500.0, 500.0, 320.0, 240.0, 0, 0, 0, 0, 0, 0])
    >>> prob = planar_problem(P, np.zeros((4, 2)), np.zeros(4, dtype=int), full, ("fx",))
    >>> prob.global_names, prob.local_names
    (('fx',), ('rx', 'ry', 'rz', 'tx', 'ty', 'tz'))
    """
    names = model.PARAM_NAMES  # type: ignore[attr-defined]
    free_idx = np.array([names.index(n) for n in free], dtype=np.intp)
    nf = free_idx.size
    P, Q = board_points, pixels
    full0 = np.asarray(full_params, dtype=np.float64)

    def generic_kernel(
        params: NDArray[np.float64], p: NDArray[np.float64], *, invalid: str, jacobians: bool
    ) -> tuple[NDArray[np.float64], ...]:
        out = model.project_params(params, p, jacobians=jacobians, invalid=invalid)  # type: ignore[attr-defined]
        return tuple(out) if jacobians else (out,)

    # PinholeCamera's unvalidated fast path of its project_params, or the model's own
    kernel = pinhole_pixels if model is PinholeCamera else generic_kernel

    def evaluate(
        g: NDArray[np.float64], L: NDArray[np.float64], jacobians: bool
    ) -> tuple[NDArray[np.float64], NDArray[np.float64] | None, NDArray[np.float64] | None]:
        full = full0.copy()
        full[free_idx] = g
        Rp = rotate_by_view(L[:, :9].reshape(-1, 3, 3), P, view)
        out = kernel(full, Rp + L[view, 9:12], invalid="nan", jacobians=jacobians)
        r = (Q - out[0]).ravel()
        if not jacobians:
            return r, None, None
        Hg = out[2][:, :, free_idx].reshape(-1, nf)
        Hl = pose_jacobian(Rp, chain=out[1]).reshape(-1, 6)
        return r, Hg, Hl

    return BundleProblem(
        evaluate,
        np.repeat(view, 2),
        retract=lambda g, L, dg, dL: (g + dg, retract_poses(L, dL)),
        global_names=tuple(free),
        local_names=("rx", "ry", "rz", "tx", "ty", "tz"),
        local_dim=6,
    )


# --------------------------------------------------------------------------- result


@dataclass(frozen=True, repr=False, kw_only=True)
class ZhangCalibration(CalibrationResult):
    """Result of :func:`calibrate_zhang` (frozen; the contract of :mod:`labkit.calib.result`).

    Attributes
    ----------
    camera : PinholeCamera
        The calibrated camera (``camera.K``, ``camera.dist_coeffs`` in OpenCV order, zeros
        where the model fixes them), with ``image_size``.
    residuals : tuple of (N_v, 2) ndarray
        Observed minus predicted pixels per view.
    rms : float
        ``sqrt(sum of squared residuals / number of points)`` in pixels, OpenCV's definition
        (the value ``cv2.calibrateCamera`` returns).
    param_names : tuple of str
        The free intrinsics, e.g. ``("fx", "fy", "cx", "cy", "k1", "k2")``.
    params : (n,) ndarray
        Their values.
    covariance : (n, n) ndarray
        Covariance of ``params``: ``sigma^2 (J^T J)^-1`` restricted to the intrinsics (Schur
        complement), ``sigma^2 = sum r^2 / (2 N - n_params)``. This is OpenCV's
        ``stdDeviationsIntrinsics`` squared on its diagonal.
    std : dict
        1 sigma of each of ``params`` by name (Bouguet's toolbox prints about 3 sigma).
    poses : tuple of RigidTransform
        ``T_cam_board`` of every view (OpenCV's ``rvecs, tvecs``).
    per_view_rms : (V,) ndarray
        The RMS per view (OpenCV's ``perViewErrors``).
    image_size : (width, height)
    distortion : str
    skew : bool
    object_points, image_points : tuple of (N_v, 2) ndarray
        The observations (board points in the plane z = 0, and pixels).
    iterations : int
        Levenberg-Marquardt linear solves used.
    converged : bool
        False if ``max_iter`` was reached before the cost stopped decreasing.
    """

    per_view_rms: NDArray[np.float64]
    image_size: tuple[int, int]
    distortion: str
    skew: bool
    object_points: tuple[NDArray[np.float64], ...] = field(default=())
    image_points: tuple[NDArray[np.float64], ...] = field(default=())
    iterations: int = 0
    converged: bool = True

    @property
    def K(self) -> NDArray[np.float64]:
        """``(3, 3)`` intrinsic matrix (``camera.K``)."""
        return np.asarray(self.camera.K)

    @property
    def dist_coeffs(self) -> NDArray[np.float64]:
        """``(5,)`` ``k1 k2 p1 p2 k3`` (``camera.dist_coeffs``)."""
        return np.asarray(self.camera.dist_coeffs)

    @property
    def rvecs(self) -> NDArray[np.float64]:
        """``(V, 3)`` rotation vectors of ``poses`` (OpenCV's ``rvecs``)."""
        return np.array([T.rvec for T in self.poses]).reshape(-1, 3)

    @property
    def tvecs(self) -> NDArray[np.float64]:
        """``(V, 3)`` translations of ``poses`` (OpenCV's ``tvecs``)."""
        return np.array([T.t for T in self.poses]).reshape(-1, 3)

    @property
    def n_views(self) -> int:
        """Number of views."""
        return len(self.poses)

    def summary(self) -> str:
        """Return a short table: each free intrinsic with its 1 sigma, then the RMS."""
        std = self.std
        lines = [
            f"{n:>5} = {v:12.6f} +- {std[n]:.6f} (1 sigma)"
            for n, v in zip(self.param_names, self.params, strict=True)
        ]
        lines.append(f"  rms = {self.rms:.6f} px over {self.n_views} views")
        return "\n".join(lines)

    def __repr__(self) -> str:
        K = self.K
        return (
            f"ZhangCalibration(distortion={self.distortion!r}, views={self.n_views}, "
            f"rms={self.rms:.4f} px, fx={K[0, 0]:.3f}, fy={K[1, 1]:.3f}, "
            f"cx={K[0, 2]:.3f}, cy={K[1, 2]:.3f}, dist={format_array(self.dist_coeffs)})"
        )


# --------------------------------------------------------------------------- the pipeline


def _check_counts(
    obj: list[NDArray[np.float64]],
    img: list[NDArray[np.float64]],
    names: tuple[str, ...],
    skew: bool,
) -> None:
    nv = len(obj)
    need = min_views(skew=skew)
    if nv < need:
        raise DegenerateConfigurationError(
            f"got {nv} view(s) but Zhang's method needs at least {need} "
            f"({'free skew' if skew else 'zero skew'}: {5 if skew else 4} intrinsics, 2 "
            f"constraints per view); 10-20 views at varied tilts give a reliable calibration"
        )
    n_points = sum(len(q) for q in img)
    n_params = len(names) + 6 * nv
    if 2 * n_points <= n_params:
        raise DegenerateConfigurationError(
            f"{n_points} points give {2 * n_points} equations for {n_params} unknowns; add "
            f"views or use a board with more corners"
        )


def _closed_form(
    obj: list[NDArray[np.float64]],
    img: list[NDArray[np.float64]],
    size: tuple[int, int],
    distortion: str,
    skew: bool,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Run steps 1-4: full intrinsics ``(10,)`` and the ``(V, 12)`` pose blocks to start."""
    Hs = fit_homographies(obj, img)
    check_not_parallel(Hs, size)
    K0 = intrinsics_from_homographies(Hs, skew=skew, image_size=size)
    Rs, ts = extrinsics_from_homographies(K0, Hs)
    full = np.array([K0[0, 0], K0[1, 1], K0[0, 2], K0[1, 2], K0[0, 1], 0, 0, 0, 0, 0])
    if DISTORTION_MODELS[distortion]:
        P, Q, view = stack_views(obj, img)
        Rp = rotate_by_view(Rs, P, view)
        q_ideal = pinhole_pixels(full, Rp + ts[view], invalid="nan")[0]
        d0 = fit_distortion_linear(K0, q_ideal, Q, distortion=distortion)
        if np.all(np.abs(d0) < 10):
            full[5:] = d0
    return full, np.column_stack([Rs.reshape(-1, 9), ts])


def _result(
    sol: BundleSolution,
    full: NDArray[np.float64],
    obj: list[NDArray[np.float64]],
    img: list[NDArray[np.float64]],
    size: tuple[int, int],
    distortion: str,
    skew: bool,
) -> ZhangCalibration:
    resid = sol.residuals.reshape(-1, 2)
    Rs, ts = poses_from_local(sol.x_local)
    counts = [len(q) for q in img]
    return ZhangCalibration(
        camera=PinholeCamera.from_params(full, image_size=size),
        residuals=tuple(np.split(resid, np.cumsum(counts)[:-1])),
        rms=sol.rms(),
        param_names=sol.global_names,
        params=sol.x_global.copy(),
        covariance=sol.covariance,
        poses=tuple(RigidTransform(R, t) for R, t in zip(Rs, ts, strict=True)),
        per_view_rms=sol.per_view_rms(),
        image_size=size,
        distortion=distortion,
        skew=skew,
        object_points=tuple(o.copy() for o in obj),
        image_points=tuple(q.copy() for q in img),
        iterations=sol.iterations,
        converged=sol.converged,
    )


def calibrate_zhang(
    object_points: Sequence[ArrayLike] | ArrayLike,
    image_points: Sequence[ArrayLike],
    image_size: tuple[int, int],
    *,
    distortion: str = "radial2",
    skew: bool = False,
    max_iter: int = 200,
) -> ZhangCalibration:
    """Calibrate a camera from V views of a planar board: Zhang's closed form, then LM.

    Parameters
    ----------
    object_points : sequence of V (N_v, 3) array_like, or one (N, 3) array
        Board points in the board frame, z = 0 (an (N, 2) array is read as (X, Y)). One
        array means the same board (all corners found) in every view.
    image_points : sequence of V (N_v, 2) array_like
        Their pixels (pixel (0, 0) is the centre of the top-left pixel).
    image_size : (width, height)
    distortion : {"none", "radial2", "radial3", "brown4", "brown5"}, optional
        Lens model (see :mod:`labkit.calib.closed_form` for the matching OpenCV flags).
    skew : bool, optional
        Free skew ``K[0, 1]`` (OpenCV always fixes it to zero).
    max_iter : int, optional
        Levenberg-Marquardt linear solves.

    Returns
    -------
    ZhangCalibration

    Raises
    ------
    ValueError
        Mismatched counts, points outside the image, unknown model.
    DegenerateConfigurationError
        Fewer than :func:`min_views` views, fewer than 4 points in a view, all boards
        parallel, or a closed form with no real solution.
    ConvergenceError
        The refinement diverged.

    Notes
    -----
    Minimises ``sum_v sum_i ||q_vi - pi(K, d, R_v, t_v, P_i)||^2`` over the free intrinsics
    and all poses with :func:`labkit.calib.bundle.solve_bundle`: each step solves the
    normal equations in the sparse block structure ``[[U, W], [W^T, diag(V_v)]]`` by the
    Schur complement onto the intrinsics; rotations are updated multiplicatively,
    ``R_v <- exp([delta]x) R_v``. The RMS is ``sqrt(sum r^2 / N_points)`` as in
    ``cv2.calibrateCamera`` (not per coordinate).

    Examples
    --------
    >>> from labkit.geometry import R_from_rvec
    >>> K = np.array([[800.0, 0, 320], [0, 780, 240], [0, 0, 1]])
    >>> X, Y = np.meshgrid(np.arange(7.0), np.arange(5.0))
    >>> board = np.column_stack([X.ravel(), Y.ravel(), np.zeros(35)]) * 30 - [90, 60, 0]
    >>> views = []
    >>> for r in ([0.4, 0, 0], [0, 0.4, 0], [0.3, -0.3, 0.1], [-0.2, 0.3, 0]):
    ...     pc = board @ R_from_rvec(r).T + [0, 0, 800]
    ...     views.append(pc[:, :2] / pc[:, 2:] @ K[:2, :2].T + K[:2, 2])
    >>> cal = calibrate_zhang(board, views, (640, 480), distortion="none")
    >>> np.round(cal.camera.K, 6)
    array([[800.,   0., 320.],
           [  0., 780., 240.],
           [  0.,   0.,   1.]])
    >>> cal.rms < 1e-9
    True
    """
    size = check_image_size(image_size)
    names = intrinsic_names(distortion, skew)
    obj, img = check_views(object_points, image_points)
    _check_counts(obj, img, names, skew)
    check_inside(img, size)
    full0, poses0 = _closed_form(obj, img, size, distortion, skew)
    P, Q, view = stack_views(obj, img)
    problem = planar_problem(P, Q, view, full0, names)
    free_idx = [_PARAM_NAMES.index(n) for n in names]
    try:
        sol = solve_bundle(problem, full0[free_idx], poses0, max_iter=max_iter)
    except ConvergenceError:
        sol = None
    if sol is None or not np.isfinite(sol.cost):
        raise ConvergenceError(
            "the refinement diverged (non-finite reprojection error); check the "
            "correspondences and try distortion='none' first"
        )
    full = full0.copy()
    full[free_idx] = sol.x_global
    return _result(sol, full, obj, img, size, distortion, skew)
