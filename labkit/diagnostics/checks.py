"""Input checks shared by the diagnostics (camera, pose, one view, residual views, grids).

Validation happens once at each public function's boundary with these; the messages say
what was expected and how to get it.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from labkit._validate import check_points

__all__ = [
    "check_camera",
    "check_pose",
    "check_view",
    "check_residual_views",
    "per_view_objects",
    "pixel_grid",
]


def check_camera(camera: Any) -> Any:
    """Return the :mod:`labkit.models` camera of ``camera`` (a camera or a calibration result).

    Raises `TypeError` for anything without the pinhole camera's methods.

    Examples
    --------
    >>> from labkit.models import PinholeCamera
    >>> check_camera(PinholeCamera(500.0, 500.0, 320.0, 240.0)).fx
    500.0
    """
    if hasattr(camera, "camera") and not hasattr(camera, "project"):  # a calibration result
        camera = camera.camera
    for attr in ("project", "normalized_from_pixels", "pixels_from_normalized", "unproject"):
        if not hasattr(camera, attr):
            raise TypeError(
                f"expected `camera` to be a labkit.models.PinholeCamera (or a calibration "
                f"result with .camera), got {type(camera).__name__}"
            )
    return camera


def check_pose(T_cam_board: Any) -> Any:
    """Return ``T_cam_board`` if it is a rigid transform; `TypeError` otherwise.

    Examples
    --------
    >>> check_pose((np.eye(3), np.zeros(3)))
    Traceback (most recent call last):
    ...
    TypeError: expected `T_cam_board` to be a labkit.geometry.RigidTransform, got tuple; ...
    """
    if not (
        hasattr(T_cam_board, "R") and hasattr(T_cam_board, "t") and hasattr(T_cam_board, "apply")
    ):
        raise TypeError(
            "expected `T_cam_board` to be a labkit.geometry.RigidTransform, got "
            f"{type(T_cam_board).__name__}; build one with "
            "RigidTransform.from_rvec_tvec(rvec, tvec)"
        )
    return T_cam_board


def check_view(
    board_points: ArrayLike, q: ArrayLike
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Validate one view: ``(N, 3)`` board points and their ``(N, 2)`` pixels, same ``N``.

    Examples
    --------
    >>> P, q = check_view([[0.0, 0.0, 0.0]], [[1.0, 2.0]])
    >>> P.shape, q.shape
    ((1, 3), (1, 2))
    """
    P = check_points(board_points, 3, name="board_points")
    qq = check_points(q, 2, name="q")
    if P.shape[0] != qq.shape[0]:
        raise ValueError(
            f"`board_points` has {P.shape[0]} points but `q` has {qq.shape[0]}; pass the "
            f"corners of one view in the board's corner order"
        )
    return P, qq


def check_residual_views(residuals: Any) -> list[NDArray[np.float64]]:
    """Residuals as a list of ``(N_v, 2)`` arrays (one ``(N, 2)`` array is one view).

    Examples
    --------
    >>> [r.shape for r in check_residual_views(np.zeros((3, 2)))]
    [(3, 2)]
    """
    if isinstance(residuals, np.ndarray) and residuals.ndim == 2:
        residuals = [residuals]
    views = [check_points(r, 2, name=f"residuals[{i}]") for i, r in enumerate(residuals)]
    if not views:
        raise ValueError("expected at least one view of residuals, got none")
    return views


def per_view_objects(object_points: Any, n_views: int) -> list[Any]:
    """One board for every view, or a list of per-view boards, as a list of length ``n_views``.

    Examples
    --------
    >>> len(per_view_objects(np.zeros((4, 3)), 3))
    3
    """
    if isinstance(object_points, np.ndarray) or (
        len(object_points) and np.ndim(object_points[0]) == 1
    ):
        return [object_points] * n_views
    objs = list(object_points)
    if len(objs) != n_views:
        raise ValueError(
            f"got {len(objs)} boards for {n_views} views; pass one board, or one per view"
        )
    return objs


def pixel_grid(
    image_size: tuple[int, int], step: float
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Grid pixel coordinates ``u`` (columns) and ``v`` (rows) every ``step`` px from 0.

    Examples
    --------
    >>> u, v = pixel_grid((640, 480), 320.0)
    >>> u, v
    (array([  0., 320.]), array([  0., 320.]))
    """
    w, h = image_size
    return np.arange(0.0, w - 0.5, step), np.arange(0.0, h - 0.5, step)
