"""The pose of a planar board in one view, with known intrinsics (a PnP for boards).

Used by the held-out and cross-validation diagnostics (:mod:`labkit.diagnostics.crossval`)
to give a test view its own pose, so only the intrinsics are judged.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from labkit._validate import check_points
from labkit.calib.bundle import BundleProblem, solve_bundle
from labkit.calib.closed_form import extrinsics_from_homography
from labkit.calib.homography import fit_homography
from labkit.calib.result import CalibrationResult
from labkit.errors import DegenerateConfigurationError
from labkit.geometry import RigidTransform, pose_jacobian, rotate_left, rvec_from_R

__all__ = ["BoardPoseFit", "fit_board_pose", "POSE_NAMES"]

#: Parameter names of a pose: rotation vector and translation of ``T_cam_board``.
POSE_NAMES = ("rx", "ry", "rz", "tx", "ty", "tz")


@dataclass(frozen=True, repr=False, kw_only=True)
class BoardPoseFit(CalibrationResult):
    """Result of :func:`fit_board_pose` (the contract of :mod:`labkit.calib.result`).

    ``camera`` is the given (fixed) camera; ``params`` the rotation vector and translation
    of ``poses[0] = T_cam_board`` (rotation uncertainty as a small rotation, radians);
    ``residuals`` observed minus predicted pixels ``(N, 2)``.
    """

    iterations: int = 0
    converged: bool = True

    @property
    def pose(self) -> RigidTransform:
        """``T_cam_board``."""
        return self.poses[0]

    def __repr__(self) -> str:
        T = self.pose
        return (
            f"BoardPoseFit(rvec={np.round(T.rvec, 6)}, t={np.round(T.t, 4)}, "
            f"rms={self.rms:.4g} px, n={len(self.residuals)})"
        )


def _board_view(
    camera: Any, board_points: ArrayLike, q: ArrayLike
) -> tuple[Any, NDArray[np.float64], NDArray[np.float64]]:
    if hasattr(camera, "camera") and not hasattr(camera, "project"):  # a calibration result
        camera = camera.camera
    if not (hasattr(camera, "project_params") and hasattr(camera, "unproject")):
        raise TypeError(
            f"expected `camera` to be a labkit.models camera (or a calibration result with "
            f".camera), got {type(camera).__name__}"
        )
    P = check_points(board_points, 3, name="board_points")
    qq = check_points(q, 2, name="q")
    if P.shape[0] != qq.shape[0]:
        raise ValueError(
            f"`board_points` has {P.shape[0]} points but `q` has {qq.shape[0]}; pass the "
            f"corners of one view in the board's corner order"
        )
    if P.shape[0] < 4:
        raise DegenerateConfigurationError(
            f"a board pose needs at least 4 points, got {P.shape[0]}; detect more corners"
        )
    return camera, P, qq


def fit_board_pose(camera: Any, board_points: ArrayLike, q: ArrayLike) -> BoardPoseFit:
    """Pose ``T_cam_board`` of a planar board from one view with known intrinsics.

    Parameters
    ----------
    camera : labkit.models camera (or a calibration result)
        Held fixed.
    board_points : (N, 3) array_like
        ``z = 0`` in the board frame, ``N >= 4``.
    q : (N, 2) array_like
        Observed pixels.

    Returns
    -------
    BoardPoseFit
        ``.pose`` (= ``poses[0]``) minimises the reprojection error.

    Notes
    -----
    Start: homography from the board plane to the rays' normalised coordinates
    (``unproject``, so lens distortion is undone), decomposed with ``K = I``
    (:func:`labkit.calib.closed_form.extrinsics_from_homography`); then Levenberg-Marquardt
    over the pose (:func:`labkit.calib.bundle.solve_bundle`, one global block of 6, the
    rotation moved by left perturbation) with the camera's analytic Jacobian
    (``project_params``) chained with :func:`labkit.geometry.pose_jacobian`.

    Examples
    --------
    >>> from labkit.models import PinholeCamera
    >>> from labkit.synthetic import make_chessboard
    >>> cam = PinholeCamera(500.0, 500.0, 320.0, 240.0)
    >>> board = make_chessboard((5, 4), 10.0)
    >>> T = RigidTransform.from_rvec_tvec([0.2, -0.1, 0.05], [-20.0, -15.0, 200.0])
    >>> fit = fit_board_pose(cam, board, cam.project(board, T_cam_world=T))
    >>> np.round(fit.pose.t, 6)
    array([-20., -15., 200.])
    """
    cam, P, qq = _board_view(camera, board_points, q)
    rays = cam.unproject(qq)
    H = fit_homography(P[:, :2], rays[:, :2] / rays[:, 2:3])
    R0, t0 = extrinsics_from_homography(np.eye(3), H)
    params = np.asarray(cam.params, dtype=np.float64)
    kernel = type(cam).project_params

    def evaluate(
        g: NDArray[np.float64], _loc: NDArray[np.float64], jacobians: bool
    ) -> tuple[NDArray[np.float64], NDArray[np.float64] | None, None]:
        T = RigidTransform.from_rvec_tvec(g[:3], g[3:])
        Rp = P @ T.R.T
        out = kernel(params, Rp + T.t, jacobians=jacobians, invalid="nan")
        if not jacobians:
            return (qq - out).ravel(), None, None
        return (qq - out[0]).ravel(), pose_jacobian(Rp, chain=out[1]).reshape(-1, 6), None

    def retract(
        g: NDArray[np.float64],
        L: NDArray[np.float64],
        dg: NDArray[np.float64],
        dL: NDArray[np.float64],
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        R = rotate_left(RigidTransform.from_rvec_tvec(g[:3], g[3:]).R, dg[:3])
        return np.concatenate([rvec_from_R(R), g[3:] + dg[3:]]), L

    problem = BundleProblem(
        evaluate, np.zeros(2 * P.shape[0], dtype=np.intp), retract=retract, global_names=POSE_NAMES
    )
    sol = solve_bundle(problem, np.concatenate([rvec_from_R(R0), t0]), max_iter=100)
    T = RigidTransform.from_rvec_tvec(sol.x_global[:3], sol.x_global[3:])
    return BoardPoseFit(
        camera=cam,
        residuals=sol.residuals.reshape(-1, 2),
        rms=sol.rms(),
        param_names=POSE_NAMES,
        params=sol.x_global.copy(),
        covariance=sol.covariance,
        poses=(T,),
        iterations=sol.iterations,
        converged=sol.converged,
    )
