"""Observations of a planar target in several views: validation and stacking.

Shared by every multi-view planar estimator (:mod:`labkit.calib.zhang`,
:mod:`labkit.calib.stereo`, and the diagnostics that recalibrate subsets of views).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from labkit._validate import check_points
from labkit.calib.homography import plane_points
from labkit.errors import DegenerateConfigurationError

__all__ = ["check_views", "stack_views", "check_inside", "rotate_by_view"]


def check_views(
    object_points: Any, image_points: Any, *, min_points: int = 4
) -> tuple[list[NDArray[np.float64]], list[NDArray[np.float64]]]:
    """Validate the views of a planar target: ``(object (N_v, 2) list, image (N_v, 2) list)``.

    Parameters
    ----------
    object_points : sequence of V (N_v, 3) or (N_v, 2) array_like, or one (N, 3) array
        Board points (``z = 0``); one array means the same board in every view.
    image_points : sequence of V (N_v, 2) array_like
        Their pixels.
    min_points : int, keyword-only
        Fewest points per view (4 for a homography).

    Returns
    -------
    object_views, image_views : lists of V (N_v, 2) ndarray of float64

    Raises
    ------
    TypeError, ValueError
        Wrong types, shapes or counts (the message says how to fix them).
    DegenerateConfigurationError
        A view with fewer than ``min_points`` points.

    Examples
    --------
    >>> board = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]])
    >>> obj, img = check_views(board, [board[:, :2] * 100])
    >>> obj[0].shape, img[0].shape
    ((4, 2), (4, 2))
    """
    if isinstance(image_points, np.ndarray) and image_points.ndim == 2:
        raise ValueError(
            "expected `image_points` as a list of views, each (N, 2); got one (N, 2) array - "
            "wrap it in a list for a single view"
        )
    try:
        n_img = len(image_points)
    except TypeError:
        raise TypeError(
            f"expected `image_points` as a list of (N, 2) arrays, got {type(image_points).__name__}"
        ) from None
    obj_arr = None
    if isinstance(object_points, np.ndarray) and object_points.ndim == 2:
        obj_arr = object_points  # one board for all views
    if obj_arr is not None:
        obj = [plane_points(obj_arr, "object_points")] * n_img
    else:
        try:
            n_obj = len(object_points)
        except TypeError:
            raise TypeError("expected `object_points` as a list of (N, 3) arrays") from None
        if n_obj != n_img:
            raise ValueError(
                f"got {n_obj} views of object points but {n_img} views of image points; pass "
                f"one board-point array per image (or a single (N, 3) array for all views)"
            )
        obj = [plane_points(o, f"object_points[{i}]") for i, o in enumerate(object_points)]
    img = [check_points(q, 2, name=f"image_points[{i}]") for i, q in enumerate(image_points)]
    for i, (o, q) in enumerate(zip(obj, img, strict=False)):
        if len(o) != len(q):
            raise ValueError(
                f"view {i}: {len(o)} object points but {len(q)} image points; every detected "
                f"corner needs its board coordinates (drop views where detection failed)"
            )
        if len(q) < min_points:
            raise DegenerateConfigurationError(
                f"view {i} has {len(q)} point(s): each view needs at least 4 (a homography has "
                f"8 degrees of freedom); drop this view or use a board with more corners"
            )
    return obj, img


def stack_views(
    object_views: Sequence[NDArray[np.float64]], image_views: Sequence[NDArray[np.float64]]
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.intp]]:
    """Stack validated views: board points ``(M, 3)`` (z = 0), pixels ``(M, 2)``, view ``(M,)``.

    Examples
    --------
    >>> P, Q, view = stack_views([np.zeros((2, 2)), np.ones((1, 2))], [np.zeros((2, 2))] * 2)
    >>> P.shape, view
    ((3, 3), array([0, 0, 1]))
    """
    obj, img = object_views, image_views
    P = np.vstack([np.column_stack([o, np.zeros(len(o))]) for o in obj])
    Q = np.vstack(img)
    view = np.repeat(np.arange(len(obj)), [len(o) for o in obj]).astype(np.intp)
    return P, Q, view


def check_inside(image_views: Sequence[NDArray[np.float64]], image_size: tuple[int, int]) -> None:
    """Raise `ValueError` if a pixel lies outside the image (often a swapped image size).

    Examples
    --------
    >>> check_inside([np.array([[700.0, 10.0]])], (640, 480))
    Traceback (most recent call last):
    ...
    ValueError: view 0: point 0 at (700.0, 10.0) lies outside the 640x480 image ...
    """
    img = image_views
    w, h = image_size
    for i, q in enumerate(img):
        bad = (q[:, 0] < -0.5) | (q[:, 0] > w - 0.5) | (q[:, 1] < -0.5) | (q[:, 1] > h - 0.5)
        if bad.any():
            j = int(np.argmax(bad))
            raise ValueError(
                f"view {i}: point {j} at ({q[j, 0]:.1f}, {q[j, 1]:.1f}) lies outside the "
                f"{w}x{h} image ({int(bad.sum())} point(s) outside); check that image_size is "
                f"(width, height), not (height, width), and that the points are in pixels"
            )


def rotate_by_view(
    Rs: NDArray[np.float64], points: NDArray[np.float64], view: NDArray[np.intp]
) -> NDArray[np.float64]:
    """Rotate each stacked point by its view's rotation: ``Rs[view[i]] @ points[i]``.

    Parameters
    ----------
    Rs : (V, 3, 3) ndarray
    points : (M, 3) ndarray
        Stacked points (:func:`stack_views`), rows grouped by view.
    view : (M,) ndarray of int
        Non-decreasing view index of each point.

    Returns
    -------
    (M, 3) ndarray of float64
        One batched product when every view has the same number of points.

    Examples
    --------
    >>> Rs = np.stack([np.eye(3), -np.eye(3)])
    >>> rotate_by_view(Rs, np.ones((4, 3)), np.array([0, 0, 1, 1]))[:, 0]
    array([ 1.,  1., -1., -1.])
    """
    nv = Rs.shape[0]
    m = points.shape[0]
    if nv and m % nv == 0 and _equal(view, nv, m):
        return (points.reshape(nv, m // nv, 3) @ Rs.transpose(0, 2, 1)).reshape(m, 3)
    return np.einsum("nij,nj->ni", Rs[view], points)


def _equal(view: NDArray[np.intp], nv: int, m: int) -> bool:
    """Every view has ``m / nv`` consecutive rows."""
    return bool(np.array_equal(view, np.repeat(np.arange(nv), m // nv)))
