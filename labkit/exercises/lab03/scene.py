"""Lab 03's scene: seeded cameras with lens distortion and noisy views of a board.

:func:`make_error_case` is one view (camera, pose, board and noisy distorted pixels); the
cases of :mod:`labkit.exercises.lab03.spec` and its tests are made of these.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from labkit.geometry import R_from_euler, RigidTransform
from labkit.models import PinholeCamera

__all__ = ["make_error_case", "make_distortion", "make_intrinsics", "camera_from_arrays"]


def camera_from_arrays(K: ArrayLike, dist: ArrayLike) -> PinholeCamera:
    """Return the :class:`~labkit.models.PinholeCamera` of plain arrays ``K (3, 3)``, ``dist (5,)``.

    ``dist`` is OpenCV's ``k1, k2, p1, p2, k3``.

    Examples
    --------
    >>> cam = camera_from_arrays(np.diag([500.0, 500.0, 1.0]), np.zeros(5))
    >>> cam.project(np.array([[0.1, 0.2, 1.0]]))
    array([[ 50., 100.]])
    """
    return PinholeCamera.from_K(
        np.asarray(K, dtype=float), dist_coeffs=np.asarray(dist, dtype=float)
    )


def make_distortion(rng: np.random.Generator, strength: float = 1.0) -> NDArray[np.float64]:
    """Return random Brown-Conrady coefficients ``(k1, k2, p1, p2, k3)``, scaled by ``strength``.

    Examples
    --------
    >>> make_distortion(np.random.default_rng(0)).shape
    (5,)
    """
    return (
        np.array(
            [
                rng.uniform(-0.35, 0.1),
                rng.uniform(-0.05, 0.12),
                rng.normal(scale=1e-3),
                rng.normal(scale=1e-3),
                rng.uniform(-0.02, 0.02),
            ]
        )
        * strength
    )


def make_intrinsics(rng: np.random.Generator) -> NDArray[np.float64]:
    """Return a random ``K (3, 3)`` of a 640x480 camera (f between 450 and 900 px).

    Examples
    --------
    >>> K = make_intrinsics(np.random.default_rng(0))
    >>> K.shape, float(K[2, 2])
    ((3, 3), 1.0)
    """
    f = rng.uniform(450, 900)
    return np.array(
        [
            [f, 0.0, rng.uniform(300, 340)],
            [0.0, f * rng.uniform(0.98, 1.02), rng.uniform(220, 260)],
            [0.0, 0.0, 1.0],
        ]
    )


def make_error_case(
    rng: np.random.Generator, *, noise_px: float = 0.3, n: tuple[int, int] = (7, 5)
):
    """Make a seeded view: ``K, dist, rvec, tvec, board (N, 3), q (N, 2)``, noisy distorted pixels.

    Examples
    --------
    >>> K, dist, rvec, tvec, board, q = make_error_case(np.random.default_rng(0))
    >>> board.shape, q.shape
    ((35, 3), (35, 2))
    """
    K, dist = make_intrinsics(rng), make_distortion(rng)
    cols, rows = n
    X, Y = np.meshgrid(np.arange(cols, dtype=float), np.arange(rows, dtype=float))
    s = 30.0
    board = np.column_stack([X.ravel() * s, Y.ravel() * s, np.zeros(cols * rows)])
    R = R_from_euler("xyz", rng.uniform(-30, 30, 3), degrees=True)
    centre = board.mean(axis=0)
    t = -R @ centre + np.array(
        [rng.uniform(-20, 20), rng.uniform(-20, 20), K[0, 0] * 0.45 + rng.uniform(0, 80)]
    )
    T = RigidTransform(R, t)
    q = camera_from_arrays(K, dist).project(board, T_cam_world=T)
    if noise_px:
        q = q + rng.normal(scale=noise_px, size=q.shape)
    return K, dist, T.rvec, T.t, board, q
