"""Lab 01's scene: a virtual stereo rig looking down at a chessboard raised to known heights.

The scene is the seed's part 1: a stereo rig (left and right camera, with lens
distortion) looks down at a chessboard placed at a known XY position and raised to
several known heights. :func:`make_scene` builds it; the notebook, the cases of
:mod:`labkit.exercises.lab01.spec` and the DLT noise explorer
(:mod:`labkit.widgets.dlt_noise`) all use it.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from labkit.calib import refine as _refine

__all__ = [
    "BOARD",
    "SCENE_CAMERAS",
    "IMAGE_SIZE",
    "make_scene",
    "rig_points",
    "look_at",
    "true_params",
]

#: Board of the virtual rig: inner corners (columns, rows), square size (mm), heights (mm).
BOARD: dict[str, Any] = {
    "pattern_size": (11, 8),
    "square_size": 25.0,
    "heights": (0.0, 50.0, 100.0),
}

#: The two virtual cameras of the stereo rig (ground truth): intrinsics, distortion
#: (k1, k2, p1, p2, k3) and camera centre in the rig frame (mm). Both look at the board's
#: centre at mid height; 640x480 images.
SCENE_CAMERAS: dict[str, dict[str, Any]] = {
    "left": {
        "fx": 810.0,
        "fy": 805.0,
        "cx": 322.0,
        "cy": 236.0,
        "dist": (-0.28, 0.09, 0.0012, -0.0007, 0.0),
        "center": (65.0, -160.0, 390.0),
    },
    "right": {
        "fx": 798.0,
        "fy": 795.0,
        "cx": 317.0,
        "cy": 243.0,
        "dist": (-0.22, 0.05, -0.0009, 0.0006, 0.0),
        "center": (185.0, -160.0, 390.0),
    },
}
IMAGE_SIZE = (640, 480)


def rig_points(
    pattern_size: tuple[int, int] = BOARD["pattern_size"],
    square_size: float = BOARD["square_size"],
    heights: Sequence[float] = BOARD["heights"],
) -> NDArray[np.float64]:
    """Return the rig's 3-D points (corners at each height), ``(len(heights) * N, 3)`` mm."""
    try:
        from labkit.synthetic import make_rig_points
    except ImportError:  # pragma: no cover - synthetic ships with labkit
        cols, rows = pattern_size
        g = np.array(
            [[c * square_size, r * square_size, 0.0] for r in range(rows) for c in range(cols)]
        )
        return np.vstack([g + [0.0, 0.0, h] for h in heights])
    return make_rig_points(pattern_size, square_size=square_size, heights=heights)


def look_at(
    center: ArrayLike, target: ArrayLike, up: ArrayLike = (0.0, 0.0, 1.0)
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """``R_cam_world, t_cam_world`` of a camera at ``center`` looking at ``target``.

    Camera z points at the target, x is horizontal (``z x up``), y completes a right-handed
    frame pointing "down" in the image.

    Examples
    --------
    >>> R, t = look_at([0, 0, 10], [0, 0, 0], up=[0, 1, 0])
    >>> np.round(R @ [0, 0, 0] + t, 9)
    array([ 0.,  0., 10.])
    """
    c = np.asarray(center, dtype=float)
    z = np.asarray(target, dtype=float) - c
    z = z / np.linalg.norm(z)
    x = np.cross(z, np.asarray(up, dtype=float))
    x = x / np.linalg.norm(x)
    y = np.cross(z, x)
    R = np.vstack([x, y, z])
    return R, -R @ c


def _board_center(X: NDArray[np.float64]) -> NDArray[np.float64]:
    return X.mean(axis=0)


def true_params(camera: str = "left", points_3d: ArrayLike | None = None) -> NDArray[np.float64]:
    """Return the true 16-vector (:data:`labkit.calib.refine.PARAM_NAMES`) of a camera."""
    if camera not in SCENE_CAMERAS:
        raise ValueError(f"`camera` must be one of {sorted(SCENE_CAMERAS)}, got {camera!r}")
    c = SCENE_CAMERAS[camera]
    X = rig_points() if points_3d is None else np.asarray(points_3d, dtype=float)
    R, t = look_at(c["center"], _board_center(X))
    K = np.array([[c["fx"], 0.0, c["cx"]], [0.0, c["fy"], c["cy"]], [0.0, 0.0, 1.0]])
    return _refine.params_from_camera(K, c["dist"], R, t)


def make_scene(
    camera: str = "left",
    *,
    noise_px: float = 0.0,
    rng: np.random.Generator | int | None = None,
    distortion: bool = True,
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Observations of the rig by one camera of the stereo pair.

    Parameters
    ----------
    camera : {"left", "right"}
    noise_px : float, optional
        Standard deviation of Gaussian pixel noise (per coordinate).
    rng : numpy.random.Generator or int, optional
        Needed when ``noise_px > 0``.
    distortion : bool, optional
        ``False`` gives the same camera with an ideal (distortion-free) lens.

    Returns
    -------
    points_3d : (N, 3) ndarray
        Rig points (mm).
    points_2d : (N, 2) ndarray
        Their pixels.
    x_true : (16,) ndarray
        True parameters, :data:`labkit.calib.refine.PARAM_NAMES` order.

    Examples
    --------
    >>> X, q, x_true = make_scene("right")
    >>> X.shape, q.shape, bool(q.min() > 0 and q[:, 0].max() < 640 and q[:, 1].max() < 480)
    ((264, 3), (264, 2), True)
    """
    X = rig_points()
    x_true = true_params(camera, X)
    if not distortion:
        x_true[5:10] = 0.0
    q = _refine.pixels_from_params(x_true, X)
    if noise_px:
        if rng is None:
            raise ValueError("pass `rng` (a numpy Generator or an int seed) when noise_px > 0")
        gen = rng if isinstance(rng, np.random.Generator) else np.random.default_rng(rng)
        q = q + gen.normal(scale=noise_px, size=q.shape)
    return X, q, x_true
