"""Stereo calibration: two cameras that saw the same boards.

:func:`calibrate_stereo` first calibrates each camera alone with
:func:`labkit.calib.zhang.calibrate_zhang`, takes the per-view relative poses
``T_right_left = T_right_board @ T_left_board^-1`` for a start, then refines jointly with
the shared engine (:mod:`labkit.calib.bundle`, the same sparse, Schur-reduced solver as the
mono calibration):

- ``fix_intrinsics=False`` (default): both cameras' intrinsics, the relative pose and every
  view's board pose in the left camera (like ``cv2.stereoCalibrate`` with
  ``CALIB_USE_INTRINSIC_GUESS`` and the model flags, and like Bouguet's stereo toolbox);
- ``fix_intrinsics=True``: the relative pose and the board poses only, with the mono
  intrinsics held fixed (``cv2.CALIB_FIX_INTRINSIC``).

Convention: ``p_right = T_right_left.apply(p_left) = R p_left + t`` (OpenCV's ``R, T``;
Bouguet's ``om = rvec(R)``, ``T = t``).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from labkit._validate import check_image_size
from labkit.calib.bundle import (
    BundleProblem,
    BundleSolution,
    local_from_poses,
    poses_from_local,
    retract_poses,
    solve_bundle,
)
from labkit.calib.closed_form import intrinsic_names
from labkit.calib.result import CalibrationResult, format_array
from labkit.calib.views import check_views, rotate_by_view, stack_views
from labkit.calib.zhang import ZhangCalibration, calibrate_zhang
from labkit.errors import ConvergenceError, DegenerateConfigurationError
from labkit.geometry import (
    RigidTransform,
    nearest_rotation,
    pose_jacobian,
    rotate_left,
    rotation_angle_deg,
    rvec_from_R,
    skew,
)
from labkit.models import PinholeCamera
from labkit.models.pinhole import pinhole_pixels

__all__ = ["StereoCalibration", "calibrate_stereo", "align_corner_order", "stereo_problem"]

_PARAM_NAMES = PinholeCamera.PARAM_NAMES
#: Names of the relative pose in ``param_names``: ``rvec`` and ``t`` of ``T_right_left``.
RELATIVE_POSE_NAMES = ("rx", "ry", "rz", "tx", "ty", "tz")


@dataclass(frozen=True, repr=False, kw_only=True)
class StereoCalibration(CalibrationResult):
    """Result of :func:`calibrate_stereo` (frozen; the contract of :mod:`labkit.calib.result`).

    Attributes
    ----------
    camera, camera_right : PinholeCamera
        The left (reference) and the right camera.
    T_right_left : RigidTransform
        ``p_right = T_right_left.apply(p_left)``; its ``t`` is in the board's units.
    residuals : tuple of (2 N_v, 2) ndarray
        Observed minus predicted pixels per view: the left camera's points, then the right's.
    residuals_left, residuals_right : tuple of (N_v, 2) ndarray
        The same, per camera.
    rms : float
        ``sqrt(sum of squared residuals of both cameras / number of points of both)``,
        ``cv2.stereoCalibrate``'s return value.
    param_names : tuple of str
        Free global parameters: ``left.fx ... right.fx ... rx ry rz tx ty tz`` (the last six:
        rotation vector and translation of ``T_right_left``; the rotation's uncertainty is
        that of a small rotation, radians).
    params, covariance, std
        Their values, covariance and 1 sigma by name.
    poses : tuple of RigidTransform
        ``T_left_board`` of every view.
    per_view_rms : (V, 2) ndarray
        Left and right RMS of each view.
    left, right : ZhangCalibration
        The mono calibrations used to start.
    image_size : (width, height)
    distortion : str
    fix_intrinsics : bool
    iterations : int
    converged : bool
    """

    camera_right: PinholeCamera
    T_right_left: RigidTransform
    residuals_left: tuple[NDArray[np.float64], ...]
    residuals_right: tuple[NDArray[np.float64], ...]
    per_view_rms: NDArray[np.float64]
    left: ZhangCalibration
    right: ZhangCalibration
    image_size: tuple[int, int]
    distortion: str
    fix_intrinsics: bool
    iterations: int = 0
    converged: bool = True

    @property
    def baseline(self) -> float:
        """Distance between the optical centres, ``||T_right_left.t||``."""
        return float(np.linalg.norm(self.T_right_left.t))

    @property
    def E(self) -> NDArray[np.float64]:
        """Essential matrix ``[t]x R`` (``x_r^T E x_l = 0`` for normalised points)."""
        return skew(self.T_right_left.t) @ self.T_right_left.R

    @property
    def F(self) -> NDArray[np.float64]:
        """Fundamental matrix ``K_r^-T E K_l^-1`` (for undistorted pixels), ``F[2, 2] = 1``."""
        F = np.linalg.inv(self.camera_right.K).T @ self.E @ np.linalg.inv(self.camera.K)
        return F / F[2, 2]

    def __repr__(self) -> str:
        T = self.T_right_left
        return (
            f"StereoCalibration(views={len(self.poses)}, rms={self.rms:.4f} px, "
            f"om={format_array(T.rvec)}, t={format_array(T.t)}, baseline={self.baseline:.4f}, "
            f"fix_intrinsics={self.fix_intrinsics})"
        )


def align_corner_order(
    image_points_left: Sequence[ArrayLike], image_points_right: Sequence[ArrayLike]
) -> list[NDArray[np.float64]]:
    """Reverse the right view's corners where that makes them match the left's better.

    The corner grid of a chessboard looks the same turned 180 degrees, so a detector that does
    not look at the squares' colours (OpenCV's own, for instance) may list one image's corners
    in reverse order. (:func:`labkit.targets.detect_board` anchors the order to the colours
    when the board allows it, so on its corners this changes nothing.) For a stereo pair
    with roughly parallel cameras, corresponding corners have similar image positions; of
    the two orders ``q`` and ``q[::-1]`` this keeps the one whose corners lie closer, on
    average, to the left image's.

    Parameters
    ----------
    image_points_left, image_points_right : sequence of V (N_v, 2) array_like

    Returns
    -------
    list of V (N_v, 2) ndarray of float64
        The right views, some reversed.

    Examples
    --------
    >>> left = [np.array([[0.0, 0], [10, 0], [0, 10], [10, 10]])]
    >>> align_corner_order(left, [left[0][::-1] + 2])[0][0]
    array([2., 2.])
    """
    out = []
    for i, (a, b) in enumerate(zip(image_points_left, image_points_right, strict=False)):
        qa = np.asarray(a, dtype=np.float64).reshape(-1, 2)
        qb = np.array(b, dtype=np.float64).reshape(-1, 2)
        if qa.shape != qb.shape:
            raise ValueError(f"view {i}: {len(qa)} left points but {len(qb)} right points")
        keep = np.linalg.norm(qa - qb, axis=1).mean()
        flip = np.linalg.norm(qa - qb[::-1], axis=1).mean()
        out.append(qb[::-1].copy() if flip < keep else qb)
    return out


def _relative_pose_start(
    left: ZhangCalibration, right: ZhangCalibration, tol_deg: float = 10.0
) -> RigidTransform:
    """Robust start: the per-view relative rotation closest to all others, median t."""
    Rl = np.array([T.R for T in left.poses])
    Rr = np.array([T.R for T in right.poses])
    R_v = np.einsum("vij,vkj->vik", Rr, Rl)  # per-view Rr Rl^T
    ang = np.array([[rotation_angle_deg(a, b) for b in R_v] for a in R_v])
    best = int(np.argmin(np.median(ang, axis=1)))
    off = ang[best]
    bad = np.flatnonzero(off > tol_deg)
    if bad.size:
        views = ", ".join(str(int(v)) for v in bad)
        raise DegenerateConfigurationError(
            f"view(s) {views}: the right camera's pose relative to the left disagrees with the "
            f"other views by {off[bad].min():.0f}-{off[bad].max():.0f} degrees; the corners are "
            f"probably listed in a different order in the two images (a 9x6 board looks the same "
            f"turned 180 degrees). Reorder them consistently, e.g. with "
            f"labkit.calib.stereo.align_corner_order(left, right)"
        )
    R_rel = nearest_rotation(R_v[off <= tol_deg].sum(axis=0))
    t_l = np.array([T.t for T in left.poses])
    t_r = np.array([T.t for T in right.poses])
    return RigidTransform(R_rel, np.median(t_r - t_l @ R_rel.T, axis=0))


def stereo_problem(
    board_points: NDArray[np.float64],
    pixels_left: NDArray[np.float64],
    pixels_right: NDArray[np.float64],
    view: NDArray[np.intp],
    full_left: NDArray[np.float64],
    full_right: NDArray[np.float64],
    free: Sequence[str],
    *,
    fix_intrinsics: bool = False,
) -> BundleProblem:
    """Build the stereo bundle: intrinsics and ``T_right_left`` global, board poses local.

    Both cameras' free intrinsics and the relative pose are the global block, one
    ``T_left_board`` per view the local blocks.

    Parameters
    ----------
    board_points : (M, 3) ndarray
        Stacked board points (:func:`labkit.calib.views.stack_views`), the same in both
        cameras.
    pixels_left, pixels_right : (M, 2) ndarray
        Their pixels in each camera.
    view : (M,) ndarray of int
    full_left, full_right : (10,) ndarray
        All intrinsics of each camera; the ``free`` ones are global parameters unless
        ``fix_intrinsics``.
    free : sequence of str
    fix_intrinsics : bool, keyword-only

    Returns
    -------
    BundleProblem
        Global vector ``[left free, right free, rvec, t]`` (the relative rotation moves by
        left perturbation), residual rows grouped by view (left points, then right points).

    Examples
    --------
    >>> P = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]])
    >>> full = np.array([500.0, 500.0, 320.0, 240.0, 0, 0, 0, 0, 0, 0])
    >>> prob = stereo_problem(P, np.zeros((4, 2)), np.zeros((4, 2)), np.zeros(4, dtype=int),
    ...                       full, full, ("fx",))
    >>> prob.global_names
    ('left.fx', 'right.fx', 'rx', 'ry', 'rz', 'tx', 'ty', 'tz')
    """
    free_idx = np.array([_PARAM_NAMES.index(n) for n in free], dtype=np.intp)
    ni = 0 if fix_intrinsics else free_idx.size
    k = 2 * ni  # first index of the relative pose in the global vector
    ng = k + 6
    P, QL, QR = board_points, pixels_left, pixels_right
    row_view = np.concatenate([np.repeat(view, 2), np.repeat(view, 2)])
    order = np.argsort(row_view, kind="stable")

    def unpack(
        g: NDArray[np.float64],
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], RigidTransform]:
        fl, fr = full_left.copy(), full_right.copy()
        if ni:
            fl[free_idx] = g[:ni]
            fr[free_idx] = g[ni:k]
        return fl, fr, RigidTransform.from_rvec_tvec(g[k : k + 3], g[k + 3 : k + 6])

    def evaluate(
        g: NDArray[np.float64], L: NDArray[np.float64], jacobians: bool
    ) -> tuple[NDArray[np.float64], NDArray[np.float64] | None, NDArray[np.float64] | None]:
        fl, fr, T_rl = unpack(g)
        Rs, ts = poses_from_local(L)
        RP = rotate_by_view(Rs, P, view)
        p_l = RP + ts[view]
        p_r = p_l @ T_rl.R.T + T_rl.t
        outL = pinhole_pixels(fl, p_l, invalid="nan", jacobians=jacobians)
        outR = pinhole_pixels(fr, p_r, invalid="nan", jacobians=jacobians)
        r = np.concatenate([(QL - outL[0]).ravel(), (QR - outR[0]).ravel()])[order]
        if not jacobians:
            return r, None, None
        n = P.shape[0]
        HgL = np.zeros((n, 2, ng))
        HgR = np.zeros((n, 2, ng))
        if ni:
            HgL[:, :, :ni] = outL[2][:, :, free_idx]
            HgR[:, :, ni:k] = outR[2][:, :, free_idx]
        HgR[:, :, k:] = pose_jacobian(p_r - T_rl.t, chain=outR[1])
        HlL = pose_jacobian(RP, chain=outL[1])
        HlR = pose_jacobian(RP, chain=outR[1] @ T_rl.R)  # dq_R / dp_left = J_R R_rl
        Hg = np.concatenate([HgL.reshape(-1, ng), HgR.reshape(-1, ng)])[order]
        Hl = np.concatenate([HlL.reshape(-1, 6), HlR.reshape(-1, 6)])[order]
        return r, Hg, Hl

    def retract(
        g: NDArray[np.float64],
        L: NDArray[np.float64],
        dg: NDArray[np.float64],
        dL: NDArray[np.float64],
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        out = g + dg
        R_rel = rotate_left(RigidTransform.from_rvec_tvec(g[k : k + 3], [0, 0, 0]).R, dg[k : k + 3])
        out[k : k + 3] = rvec_from_R(R_rel)
        return out, retract_poses(L, dL)

    names = [] if fix_intrinsics else [f"left.{n}" for n in free] + [f"right.{n}" for n in free]
    return BundleProblem(
        evaluate,
        row_view[order],
        retract=retract,
        global_names=tuple(names) + RELATIVE_POSE_NAMES,
        local_names=("rx", "ry", "rz", "tx", "ty", "tz"),
        local_dim=6,
    )


def _check_pair(
    object_points: Sequence[ArrayLike] | ArrayLike,
    image_points_left: Sequence[ArrayLike],
    image_points_right: Sequence[ArrayLike],
) -> tuple[list[NDArray[np.float64]], list[NDArray[np.float64]], list[NDArray[np.float64]]]:
    obj, img_l = check_views(object_points, image_points_left)
    _, img_r = check_views(object_points, image_points_right)
    if len(img_l) != len(img_r):
        raise ValueError(
            f"the left camera has {len(img_l)} views but the right has {len(img_r)}; keep only "
            f"the views where the board was found in both images"
        )
    for i, (a, b) in enumerate(zip(img_l, img_r, strict=True)):
        if len(a) != len(b):
            raise ValueError(
                f"view {i}: {len(a)} left points but {len(b)} right points; the same corners "
                f"must be seen by both cameras"
            )
    return obj, img_l, img_r


def _stereo_result(
    sol: BundleSolution,
    problem_unpack: tuple[NDArray[np.float64], NDArray[np.float64], RigidTransform],
    left: ZhangCalibration,
    right: ZhangCalibration,
    size: tuple[int, int],
    distortion: str,
    fix_intrinsics: bool,
) -> StereoCalibration:
    fl, fr, T_rl = problem_unpack
    per_view = sol.split(
        sol.residuals.reshape(-1, 2), point_dim=2
    )  # rows: left points then right points
    res_l = tuple(r[: len(r) // 2] for r in per_view)
    res_r = tuple(r[len(r) // 2 :] for r in per_view)
    rms_l = np.array([np.sqrt(np.mean(np.sum(r**2, axis=1))) for r in res_l])
    rms_r = np.array([np.sqrt(np.mean(np.sum(r**2, axis=1))) for r in res_r])
    Rs, ts = poses_from_local(sol.x_local)
    return StereoCalibration(
        camera=PinholeCamera.from_params(fl, image_size=size),
        camera_right=PinholeCamera.from_params(fr, image_size=size),
        T_right_left=T_rl,
        residuals=tuple(per_view),
        residuals_left=res_l,
        residuals_right=res_r,
        rms=sol.rms(),
        param_names=sol.global_names,
        params=sol.x_global.copy(),
        covariance=sol.covariance,
        poses=tuple(RigidTransform(R, t) for R, t in zip(Rs, ts, strict=True)),
        per_view_rms=np.column_stack([rms_l, rms_r]),
        left=left,
        right=right,
        image_size=size,
        distortion=distortion,
        fix_intrinsics=fix_intrinsics,
        iterations=sol.iterations,
        converged=sol.converged,
    )


def calibrate_stereo(
    object_points: Sequence[ArrayLike] | ArrayLike,
    image_points_left: Sequence[ArrayLike],
    image_points_right: Sequence[ArrayLike],
    image_size: tuple[int, int],
    *,
    distortion: str = "radial2",
    fix_intrinsics: bool = False,
    max_iter: int = 200,
) -> StereoCalibration:
    """Calibrate a stereo pair from V views of a board seen by both cameras.

    Parameters
    ----------
    object_points : sequence of V (N_v, 3) array_like, or one (N, 3) array
        Board points (z = 0), the same corners in both images of a view.
    image_points_left, image_points_right : sequence of V (N_v, 2) array_like
    image_size : (width, height)
        Both cameras.
    distortion : {"none", "radial2", "radial3", "brown4", "brown5"}
    fix_intrinsics : bool
        Keep the mono intrinsics fixed and refine only the poses (see the module docstring).
    max_iter : int

    Returns
    -------
    StereoCalibration

    Raises
    ------
    ValueError, DegenerateConfigurationError
        As :func:`labkit.calib.zhang.calibrate_zhang`, or if the two cameras saw a
        different number of views or points.

    Notes
    -----
    Minimises ``sum_v ||q^L_v - pi_L(T_v P)||^2 + ||q^R_v - pi_R(T_RL T_v P)||^2`` over the
    free intrinsics of both cameras, ``T_RL`` and the board poses ``T_v`` in the left
    camera (:func:`stereo_problem`, :func:`labkit.calib.bundle.solve_bundle`). ``std`` is
    ``sqrt(diag(sigma^2 (J^T J)^-1))``, ``sigma^2 = sum r^2 / (4N - n)``: 1 sigma (Bouguet
    prints about 3 sigma).

    Examples
    --------
    >>> from labkit.calib.zhang import project_points
    >>> from labkit.geometry import R_from_rvec
    >>> K = np.array([[800.0, 0, 320], [0, 800, 240], [0, 0, 1]])
    >>> X, Y = np.meshgrid(np.arange(7.0), np.arange(5.0))
    >>> board = np.column_stack([X.ravel(), Y.ravel(), np.zeros(35)]) * 30 - [90, 60, 0]
    >>> T_rl = RigidTransform(R_from_rvec([0, 0.05, 0]), [-100.0, 0, 0])
    >>> L, Rt = [], []
    >>> for r in ([0.4, 0, 0], [0, 0.4, 0], [0.3, -0.3, 0.1], [-0.2, 0.3, 0]):
    ...     T = RigidTransform.from_rvec_tvec(r, [50.0, 0, 900])
    ...     L.append(project_points(board, K, None, T.rvec, T.t))
    ...     Rt.append(project_points(board, K, None, (T_rl @ T).rvec, (T_rl @ T).t))
    >>> st = calibrate_stereo(board, L, Rt, (640, 480), distortion="none")
    >>> np.round(st.T_right_left.t, 6) + 0.0
    array([-100.,    0.,    0.])
    """
    size = check_image_size(image_size)
    obj, img_l, img_r = _check_pair(object_points, image_points_left, image_points_right)
    left = calibrate_zhang(obj, img_l, size, distortion=distortion, max_iter=max_iter)
    right = calibrate_zhang(obj, img_r, size, distortion=distortion, max_iter=max_iter)
    T0 = _relative_pose_start(left, right)
    names = intrinsic_names(distortion, False)
    free_idx = [_PARAM_NAMES.index(n) for n in names]
    fl0, fr0 = left.camera.params, right.camera.params
    P, QL, view = stack_views(obj, img_l)
    _, QR, _ = stack_views(obj, img_r)
    problem = stereo_problem(P, QL, QR, view, fl0, fr0, names, fix_intrinsics=fix_intrinsics)
    intr = [] if fix_intrinsics else [fl0[free_idx], fr0[free_idx]]
    g0 = np.concatenate(intr + [T0.rvec, T0.t])
    try:
        sol = solve_bundle(problem, g0, local_from_poses(left.poses), max_iter=max_iter)
    except ConvergenceError:
        sol = None
    if sol is None or not np.isfinite(sol.cost):
        raise ConvergenceError(
            "the stereo refinement diverged; check that the left and right "
            "corners are in the same order"
        )
    k = 0 if fix_intrinsics else 2 * len(names)
    fl, fr = fl0.copy(), fr0.copy()
    if not fix_intrinsics:
        fl[free_idx] = sol.x_global[: len(names)]
        fr[free_idx] = sol.x_global[len(names) : k]
    T_rl = RigidTransform.from_rvec_tvec(sol.x_global[k : k + 3], sol.x_global[k + 3 : k + 6])
    return _stereo_result(sol, (fl, fr, T_rl), left, right, size, distortion, fix_intrinsics)
