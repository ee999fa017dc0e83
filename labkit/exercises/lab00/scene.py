"""Lab 00's scene: the cube and the random camera poses its cases are made of.

Shared by the specification (:mod:`labkit.exercises.lab00.spec`) and anything else that
wants lab 00's data (a widget, a figure in the notebook).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from labkit.geometry import R_from_rvec

__all__ = ["cube_corners", "make_pose"]


def cube_corners(size: float = 1.0) -> NDArray[np.float64]:
    """Return the 8 corners of an axis-aligned cube centred on the origin.

    Parameters
    ----------
    size : float, optional
        Edge length.

    Returns
    -------
    (8, 3) ndarray of float64
        One corner per row, x varying slowest and z fastest.

    Examples
    --------
    >>> cube_corners(2.0)[:2]
    array([[-1., -1., -1.],
           [-1., -1.,  1.]])
    """
    s = size / 2.0
    return np.array([[x, y, z] for x in (-s, s) for y in (-s, s) for z in (-s, s)])


def make_pose(rng: np.random.Generator) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Return a random camera pose ``R (3, 3), t (3,)`` a few metres from the origin.

    The rotation vector has a 0.3 rad spread per axis; the origin lies 4 to 8 m in front
    of the camera.

    Examples
    --------
    >>> R, t = make_pose(np.random.default_rng(0))
    >>> R.shape, bool(4.0 <= t[2] <= 8.0)
    ((3, 3), True)
    """
    R = R_from_rvec(rng.normal(scale=0.3, size=3))
    t = np.array([rng.normal(scale=0.3), rng.normal(scale=0.3), rng.uniform(4.0, 8.0)])
    return R, t
