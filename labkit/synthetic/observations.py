"""Observations: the pixels a camera sees of a target in each pose, optionally noisy."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from labkit._validate import check_points, check_positive, check_rng
from labkit.geometry import RigidTransform

__all__ = ["synthesize_views"]


def synthesize_views(
    camera: Any,
    board_points: ArrayLike,
    poses: Sequence[RigidTransform],
    *,
    noise_px: float = 0.0,
    rng: np.random.Generator | int | None = None,
) -> list[NDArray[np.float64]]:
    """Return the pixels a camera sees of a target in each pose, optionally noisy.

    Parameters
    ----------
    camera : labkit camera model
    board_points : (N, 3) array_like
        Target points in the board frame.
    poses : sequence of RigidTransform
        ``T_cam_board`` per view.
    noise_px : float, keyword-only
        Standard deviation of independent Gaussian noise added to each pixel coordinate.
    rng : numpy.random.Generator or int, keyword-only
        Required when ``noise_px > 0``.

    Returns
    -------
    list of (N, 2) ndarray of float64
        One array per view, rows in the order of ``board_points``.

    Raises
    ------
    ValueError
        If a point is behind the camera (from the model), or noise is requested without
        ``rng``.

    Examples
    --------
    >>> from labkit.synthetic import make_camera
    >>> cam = make_camera()
    >>> T = RigidTransform(np.eye(3), [0.0, 0.0, 10.0])
    >>> synthesize_views(cam, [[0.0, 0.0, 0.0]], [T])[0]
    array([[319.5, 239.5]])
    """
    pts = check_points(board_points, 3, name="board_points")
    sigma = check_positive(noise_px, name="noise_px", allow_zero=True)
    gen = None
    if sigma > 0:
        if rng is None:
            raise ValueError("`noise_px` > 0 needs `rng`, e.g. rng=np.random.default_rng(0)")
        gen = check_rng(rng)
    if isinstance(poses, RigidTransform):
        poses = [poses]
    out = []
    for i, T in enumerate(poses):
        if not isinstance(T, RigidTransform):
            raise TypeError(
                f"expected `poses[{i}]` to be a labkit.geometry.RigidTransform, got "
                f"{type(T).__name__}"
            )
        q = np.asarray(camera.project(T.apply(pts)), dtype=np.float64)
        if gen is not None:
            q = q + gen.normal(0.0, sigma, q.shape)
        out.append(q)
    return out
