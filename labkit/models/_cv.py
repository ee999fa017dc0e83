"""Tiny adapter over the OpenCV functions the model tests and benchmarks compare against.

Works on OpenCV 4.x and 5.x: converts labkit ``(N, 2)``/``(N, 3)`` float64 rows to
OpenCV's ``(N, 1, C)`` layout and back, and hides that 4.x spells the convergent
undistortion ``cv2.undistortPointsIter`` while 5.x gives ``cv2.undistortPoints`` a
``criteria`` argument. OpenCV is imported on first use, never at ``import labkit``.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "cv2_module",
    "project_points",
    "fisheye_project_points",
    "undistort_points",
    "fisheye_undistort_points",
]


def cv2_module() -> Any:
    """Import and return ``cv2``."""
    import cv2

    return cv2


def _col(x: ArrayLike, dim: int) -> NDArray[np.float64]:
    return np.ascontiguousarray(np.asarray(x, dtype=np.float64).reshape(-1, 1, dim))


def _rt(rvec: ArrayLike | None, tvec: ArrayLike | None) -> tuple[np.ndarray, np.ndarray]:
    r = np.zeros(3) if rvec is None else np.asarray(rvec, dtype=np.float64).reshape(3)
    t = np.zeros(3) if tvec is None else np.asarray(tvec, dtype=np.float64).reshape(3)
    return r.reshape(3, 1), t.reshape(3, 1)


def project_points(
    p: ArrayLike,
    K: ArrayLike,
    dist: ArrayLike,
    rvec: ArrayLike | None = None,
    tvec: ArrayLike | None = None,
) -> NDArray[np.float64]:
    """``cv2.projectPoints`` -> ``(N, 2)`` float64."""
    cv2 = cv2_module()
    r, t = _rt(rvec, tvec)
    q, _ = cv2.projectPoints(
        _col(p, 3), r, t, np.asarray(K, np.float64), np.asarray(dist, np.float64).reshape(-1, 1)
    )
    return np.asarray(q, dtype=np.float64).reshape(-1, 2)


def fisheye_project_points(
    p: ArrayLike,
    K: ArrayLike,
    D: ArrayLike,
    rvec: ArrayLike | None = None,
    tvec: ArrayLike | None = None,
) -> NDArray[np.float64]:
    """``cv2.fisheye.projectPoints`` -> ``(N, 2)`` float64."""
    cv2 = cv2_module()
    r, t = _rt(rvec, tvec)
    q, _ = cv2.fisheye.projectPoints(
        _col(p, 3), r, t, np.asarray(K, np.float64), np.asarray(D, np.float64).reshape(4, 1)
    )
    return np.asarray(q, dtype=np.float64).reshape(-1, 2)


def undistort_points(
    q: ArrayLike,
    K: ArrayLike,
    dist: ArrayLike,
    *,
    max_iter: int = 5,
    eps: float | None = None,
) -> NDArray[np.float64]:
    """OpenCV's point undistortion -> ``(N, 2)`` normalised undistorted coordinates.

    ``max_iter`` fixed-point iterations (OpenCV's default is 5); with ``eps`` (pixels)
    it also stops once the reprojection error is below ``eps``.
    """
    cv2 = cv2_module()
    kind = cv2.TERM_CRITERIA_COUNT | (cv2.TERM_CRITERIA_EPS if eps is not None else 0)
    criteria = (kind, int(max_iter), float(eps or 0.0))
    src = _col(q, 2)
    Km = np.asarray(K, np.float64)
    d = np.asarray(dist, np.float64).reshape(-1, 1)
    if hasattr(cv2, "undistortPointsIter"):  # OpenCV 4.x
        out = cv2.undistortPointsIter(src, Km, d, np.eye(3), np.eye(3), criteria)
    else:  # OpenCV 5.x: undistortPoints takes criteria
        out = cv2.undistortPoints(src, Km, d, R=np.eye(3), P=np.eye(3), criteria=criteria)
    return np.asarray(out, dtype=np.float64).reshape(-1, 2)


def fisheye_undistort_points(
    q: ArrayLike, K: ArrayLike, D: ArrayLike, *, max_iter: int = 10, eps: float = 1e-8
) -> NDArray[np.float64]:
    """``cv2.fisheye.undistortPoints`` -> ``(N, 2)`` normalised pinhole coordinates.

    ``eps`` is OpenCV's threshold on the angle theta (radians), not pixels.
    """
    cv2 = cv2_module()
    criteria = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, int(max_iter), float(eps))
    out = cv2.fisheye.undistortPoints(
        _col(q, 2),
        np.asarray(K, np.float64),
        np.asarray(D, np.float64).reshape(4, 1),
        R=np.eye(3),
        P=np.eye(3),
        criteria=criteria,
    )
    return np.asarray(out, dtype=np.float64).reshape(-1, 2)
