r"""Reprojection errors in three spaces, and the error-formula trap.

A calibrated camera and a board pose predict where each board corner should appear. The
mismatch with where it was observed can be measured in three places:

==================  =========================================================  ==========
space               residual                                                   unit
==================  =========================================================  ==========
distorted pixels    observed pixel - ``project(board point)``                  px
undistorted pixels  ``undistort(observed)`` - ideal (distortion-free) pixel    px
object space        ray through observed pixel meets the board plane at        board units
                    ``(X', Y', 0)``; residual ``(X' - X, Y' - Y)``             (mm, ...)
==================  =========================================================  ==========

"Undistorted pixels" are ideal pinhole pixels ``K x_n`` of the undistorted normalised point
``x_n`` (Weng et al. 1992 and Zhang 2000 call them *ideal* image coordinates). Near the
image centre the first two agree; at the edges they differ by the local magnification of
the lens distortion. Object-space errors do not depend on the image resolution or on the
distance at which the error would matter (Weng, Cohen & Herniou, "Camera calibration with
distortion models and accuracy evaluation", IEEE TPAMI 14(10), 1992).

How one summarises the residuals matters as much (:func:`error_formulas`): the RMS that
``cv2.calibrateCamera`` returns, the mean of the per-point norms, and the formula of
OpenCV's old Python tutorial (which divides an L2 norm by ``N`` instead of ``sqrt(N)`` and
so shrinks with the number of corners) give different numbers for the same fit.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from labkit._validate import check_points
from labkit.diagnostics.checks import check_camera, check_pose, check_residual_views, check_view
from labkit.errors import DegenerateConfigurationError

__all__ = [
    "ThreeSpaceErrors",
    "ErrorFormulas",
    "distorted_pixel_residuals",
    "undistorted_pixel_residuals",
    "board_points_from_pixels",
    "object_space_residuals",
    "errors_in_three_spaces",
    "error_formulas",
]


def distorted_pixel_residuals(
    camera: Any, board_points: ArrayLike, q: ArrayLike, T_cam_board: Any
) -> NDArray[np.float64]:
    """Observed minus predicted pixels, distortion included (the usual reprojection error).

    Parameters
    ----------
    camera : PinholeCamera
    board_points : (N, 3) array_like
        Points in the board frame.
    q : (N, 2) array_like
        Observed (distorted) pixels.
    T_cam_board : RigidTransform
        Pose of the board in the camera.

    Returns
    -------
    (N, 2) ndarray
        ``q - project(T_cam_board board_points)``.

    Examples
    --------
    >>> from labkit.models import PinholeCamera
    >>> from labkit.geometry import RigidTransform
    >>> cam = PinholeCamera(500.0, 500.0, 320.0, 240.0)
    >>> T = RigidTransform(np.eye(3), [0.0, 0.0, 10.0])
    >>> distorted_pixel_residuals(cam, [[1.0, 0.0, 0.0]], [[371.0, 240.0]], T)
    array([[1., 0.]])
    """
    cam = check_camera(camera)
    P, qq = check_view(board_points, q)
    T = check_pose(T_cam_board)
    return qq - cam.project(P, T_cam_world=T)


def _ideal_pixels(cam: Any, q: NDArray[np.float64]) -> NDArray[np.float64]:
    x = cam.normalized_from_pixels(q)
    if cam.distortion is not None:
        x = cam.distortion.undistort(x)
    return cam.pixels_from_normalized(x)


def undistorted_pixel_residuals(
    camera: Any, board_points: ArrayLike, q: ArrayLike, T_cam_board: Any
) -> NDArray[np.float64]:
    r"""Residuals in ideal (undistorted) pixels: ``K undistort(K^-1 q) - K x_n``.

    Parameters
    ----------
    camera, board_points, q, T_cam_board
        As in :func:`distorted_pixel_residuals`.

    Returns
    -------
    (N, 2) ndarray
        Observed pixels moved to where a distortion-free lens would have put them, minus
        the pinhole projection :math:`K (X/Z, Y/Z, 1)` of the board points.

    Notes
    -----
    Undistortion is iterative (:meth:`labkit.models.BrownConrady.undistort`); Zhang (2000,
    sec. 3.3) and Weng et al. (1992) call these *ideal* image coordinates. To first order
    the residual is the distorted residual times the inverse of the distortion Jacobian.

    Examples
    --------
    >>> from labkit.models import PinholeCamera
    >>> from labkit.geometry import RigidTransform
    >>> cam = PinholeCamera(500.0, 500.0, 320.0, 240.0)
    >>> T = RigidTransform(np.eye(3), [0.0, 0.0, 10.0])
    >>> undistorted_pixel_residuals(cam, [[1.0, 0.0, 0.0]], [[371.0, 240.0]], T)
    array([[1., 0.]])
    """
    cam = check_camera(camera)
    P, qq = check_view(board_points, q)
    T = check_pose(T_cam_board)
    p = T.apply(P)
    if np.any(p[:, 2] <= 0):
        raise ValueError("some board points are behind the camera (Z <= 0): check T_cam_board")
    return _ideal_pixels(cam, qq) - cam.pixels_from_normalized(p[:, :2] / p[:, 2:3])


def board_points_from_pixels(camera: Any, q: ArrayLike, T_cam_board: Any) -> NDArray[np.float64]:
    r"""Back-project pixels onto the board plane ``z = 0``: ``(N, 2)`` -> ``(N, 3)`` board frame.

    Parameters
    ----------
    camera : PinholeCamera
    q : (N, 2) array_like
        Pixels (distorted, as observed).
    T_cam_board : RigidTransform

    Returns
    -------
    (N, 3) ndarray
        Intersections in the board frame (third column zero up to rounding).

    Raises
    ------
    DegenerateConfigurationError
        If a ray is parallel to the board plane or meets it behind the camera.

    Notes
    -----
    With the unit ray :math:`d` (camera frame), the plane normal :math:`n = R e_3` and a
    point :math:`t` on it, :math:`s = n^T t / n^T d` and :math:`p = R^T (s d - t)`.

    Examples
    --------
    >>> from labkit.models import PinholeCamera
    >>> from labkit.geometry import RigidTransform
    >>> cam = PinholeCamera(500.0, 500.0, 320.0, 240.0)
    >>> T = RigidTransform(np.eye(3), [0.0, 0.0, 10.0])
    >>> board_points_from_pixels(cam, [[370.0, 240.0]], T).round(12)
    array([[1., 0., 0.]])
    """
    cam = check_camera(camera)
    qq = check_points(q, 2, name="q")
    T = check_pose(T_cam_board)
    R, t = np.asarray(T.R, float), np.asarray(T.t, float)
    d = cam.unproject(qq)
    n = R[:, 2]
    nd = d @ n
    nt = float(n @ t)
    bad = np.abs(nd) < 1e-12 * max(1.0, abs(nt))
    s = np.where(bad, np.nan, nt / np.where(bad, 1.0, nd))
    if np.any(bad) or np.any(~(s > 0)):
        k = int(np.flatnonzero(bad | ~(s > 0))[0])
        raise DegenerateConfigurationError(
            f"the ray of pixel {k} is parallel to the board plane or meets it behind the camera; "
            f"check that T_cam_board is the pose of this board in this camera (not its inverse)"
        )
    p_cam = s[:, None] * d
    return (p_cam - t) @ R


def _planar(P: NDArray[np.float64]) -> None:
    scale = max(1.0, float(np.abs(P[:, :2]).max()))
    if np.abs(P[:, 2]).max() > 1e-9 * scale:
        raise ValueError(
            "object-space errors need a planar board with z = 0 in its own frame; got points "
            f"with |z| up to {np.abs(P[:, 2]).max():.3g}: pass one board (e.g. "
            "make_chessboard) and its pose"
        )


def object_space_residuals(
    camera: Any, board_points: ArrayLike, q: ArrayLike, T_cam_board: Any
) -> NDArray[np.float64]:
    """Where the observed pixel's ray meets the board, minus the true board point.

    Parameters
    ----------
    camera, q, T_cam_board
        As in :func:`distorted_pixel_residuals`.
    board_points : (N, 3) array_like
        Board points with ``z = 0`` in the board frame.

    Returns
    -------
    (N, 2) ndarray
        ``(X' - X, Y' - Y)`` in board units (the units of ``board_points``, e.g. mm).

    Examples
    --------
    >>> from labkit.models import PinholeCamera
    >>> from labkit.geometry import RigidTransform
    >>> cam = PinholeCamera(500.0, 500.0, 320.0, 240.0)
    >>> T = RigidTransform(np.eye(3), [0.0, 0.0, 10.0])
    >>> object_space_residuals(cam, [[1.0, 0.0, 0.0]], [[375.0, 240.0]], T).round(12)
    array([[0.1, 0. ]])
    """
    P, qq = check_view(board_points, q)
    _planar(P)
    return board_points_from_pixels(camera, qq, T_cam_board)[:, :2] - P[:, :2]


def _rms(e: NDArray[np.float64]) -> float:
    return float(np.sqrt(np.mean(np.sum(e**2, axis=1)))) if e.size else float("nan")


@dataclass(frozen=True, repr=False)
class ThreeSpaceErrors:
    """Residuals of one view in the three spaces (each ``(N, 2)``, observed minus predicted).

    Attributes
    ----------
    distorted_px, undistorted_px : (N, 2) ndarray
        Pixels.
    object : (N, 2) ndarray
        Board units.
    """

    distorted_px: NDArray[np.float64]
    undistorted_px: NDArray[np.float64]
    object: NDArray[np.float64]

    @property
    def rms(self) -> dict[str, float]:
        """RMS of the point-error norms in each space."""
        return {
            "distorted_px": _rms(self.distorted_px),
            "undistorted_px": _rms(self.undistorted_px),
            "object": _rms(self.object),
        }

    @property
    def residuals(self) -> NDArray[np.float64]:
        """The distorted-pixel residuals (the usual ones)."""
        return self.distorted_px

    def __repr__(self) -> str:
        r = self.rms
        return (
            f"ThreeSpaceErrors(n={self.distorted_px.shape[0]}, "
            f"rms distorted={r['distorted_px']:.4g} px, "
            f"undistorted={r['undistorted_px']:.4g} px, object={r['object']:.4g} board units)"
        )


def errors_in_three_spaces(
    camera: Any, board_points: ArrayLike, q: ArrayLike, T_cam_board: Any
) -> ThreeSpaceErrors:
    """All three residuals of one view (see the module table).

    Examples
    --------
    >>> from labkit.models import PinholeCamera
    >>> from labkit.geometry import RigidTransform
    >>> cam = PinholeCamera(500.0, 500.0, 320.0, 240.0)
    >>> T = RigidTransform(np.eye(3), [0.0, 0.0, 10.0])
    >>> errors_in_three_spaces(cam, [[1.0, 0.0, 0.0]], [[375.0, 240.0]], T)
    ThreeSpaceErrors(n=1, rms distorted=5 px, undistorted=5 px, object=0.1 board units)
    """
    return ThreeSpaceErrors(
        distorted_pixel_residuals(camera, board_points, q, T_cam_board),
        undistorted_pixel_residuals(camera, board_points, q, T_cam_board),
        object_space_residuals(camera, board_points, q, T_cam_board),
    )


@dataclass(frozen=True, repr=False)
class ErrorFormulas:
    """One set of residuals summarised five ways (all in the residuals' unit).

    Attributes
    ----------
    rms : float
        ``sqrt(sum_i ||e_i||^2 / N)`` - what ``cv2.calibrateCamera`` returns.
    rms_per_coordinate : float
        ``sqrt(sum_i ||e_i||^2 / 2N) = rms / sqrt(2)`` - the standard deviation per axis
        (Bouguet's ``err`` is of this kind).
    mean_norm : float
        ``mean_i ||e_i||`` - about ``0.886 rms`` for Gaussian errors (Rayleigh).
    mean_view_rms : float
        The mean of the per-view RMS values (equal to ``rms`` only when every view has the
        same error and number of points).
    opencv_tutorial : float
        ``mean_v ||e_v||_2 / N_v`` from OpenCV's old calibration tutorial: an L2 norm over the
        view divided by ``N_v``, i.e. the view's RMS divided by ``sqrt(N_v)``.
    n_points, n_views : int
    """

    rms: float
    rms_per_coordinate: float
    mean_norm: float
    mean_view_rms: float
    opencv_tutorial: float
    n_points: int
    n_views: int

    def table(self) -> str:
        """Return the five numbers, one per line, with their formulas."""
        rows = [
            ("rms", self.rms, "sqrt(sum |e|^2 / N)        cv2.calibrateCamera"),
            ("rms_per_coordinate", self.rms_per_coordinate, "sqrt(sum |e|^2 / 2N)       per axis"),
            ("mean_norm", self.mean_norm, "mean |e|"),
            ("mean_view_rms", self.mean_view_rms, "mean over views of view RMS"),
            (
                "opencv_tutorial",
                self.opencv_tutorial,
                "mean_v ||e_v|| / N_v       old OpenCV tutorial",
            ),
        ]
        return "\n".join(f"{n:>18} = {v:.4f}   {f}" for n, v, f in rows)

    def __repr__(self) -> str:
        return (
            f"ErrorFormulas(rms={self.rms:.4g}, rms_per_coordinate={self.rms_per_coordinate:.4g}, "
            f"mean_norm={self.mean_norm:.4g}, mean_view_rms={self.mean_view_rms:.4g}, "
            f"opencv_tutorial={self.opencv_tutorial:.4g}, n_points={self.n_points}, "
            f"n_views={self.n_views})"
        )


def error_formulas(residuals: Sequence[ArrayLike] | ArrayLike) -> ErrorFormulas:
    r"""Summarise residuals by the formulas in use, side by side (the error-formula trap).

    Parameters
    ----------
    residuals : sequence of V (N_v, 2) array_like, or one (N, 2) array
        Residual vectors per view (one array = one view).

    Returns
    -------
    ErrorFormulas

    Notes
    -----
    With :math:`e_{vi}` the residual of point :math:`i` in view :math:`v`, :math:`N_v` points
    per view and :math:`N = \sum N_v`:
    RMS :math:`= \sqrt{\sum \|e\|^2 / N}`; the old OpenCV tutorial computed
    :math:`\frac1V \sum_v \sqrt{\sum_i \|e_{vi}\|^2} / N_v`, which is
    :math:`\mathrm{RMS}_v / \sqrt{N_v}` averaged: 54 corners make it 7.3 times too small.
    (The tutorial was corrected later; copies of the old formula are everywhere.)

    Examples
    --------
    >>> e = np.tile([[0.3, 0.4]], (25, 1))   # every point 0.5 px off
    >>> f = error_formulas([e, e])
    >>> round(f.rms, 6), round(f.mean_norm, 6), round(f.opencv_tutorial, 6)
    (0.5, 0.5, 0.1)
    """
    views = check_residual_views(residuals)
    sq = [np.sum(r**2, axis=1) for r in views]
    allsq = np.concatenate(sq)
    n = int(allsq.size)
    rms = float(np.sqrt(allsq.mean()))
    view_rms = np.array([np.sqrt(s.mean()) for s in sq])
    tutorial = float(np.mean([np.sqrt(s.sum()) / s.size for s in sq]))
    return ErrorFormulas(
        rms=rms,
        rms_per_coordinate=rms / np.sqrt(2.0),
        mean_norm=float(np.sqrt(allsq).mean()),
        mean_view_rms=float(view_rms.mean()),
        opencv_tutorial=tutorial,
        n_points=n,
        n_views=len(views),
    )
