"""Reference-frame directions through a camera with a known posture, into pixels.

Stars, the sky and any other "point at infinity" are directions, not points: a posture
``R_cam_ref`` rotates them into the camera, then the lens model projects them.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from labkit._validate import check_image_size, check_points
from labkit.geometry import check_rotation

__all__ = ["project_directions"]


def project_directions(
    camera: Any,
    directions: ArrayLike,
    R_cam_ref: ArrayLike,
    *,
    image_size: tuple[int, int] | None = None,
    min_altitude_deg: float | None = None,
    max_theta_deg: float | None = None,
) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
    """Project unit directions (reference frame, e.g. ENU) into a camera's image.

    Parameters
    ----------
    camera : labkit.models fisheye (or pinhole) model
        Anything with ``project(p, invalid="nan")`` and, for fisheye models, ``max_theta``.
    directions : (N, 3) array_like
        Unit directions in the reference frame.
    R_cam_ref : (3, 3) array_like
        Posture, ``v_cam = R_cam_ref @ v_ref``.
    image_size : (width, height), optional
        Mark pixels outside ``[-0.5, w - 0.5] x [-0.5, h - 0.5]`` as not visible.
    min_altitude_deg : float, optional
        Treat the reference frame as ENU and drop directions below this altitude.
    max_theta_deg : float, optional
        Drop directions more than this far from the optical axis (the lens field).

    Returns
    -------
    pixels : (N, 2) ndarray of float64
        NaN rows where not visible.
    visible : (N,) ndarray of bool

    Examples
    --------
    >>> from labkit.models import Equisolid
    >>> cam = Equisolid(300.0, 400.0, 400.0)
    >>> q, ok = project_directions(cam, [[0, 0, 1.0], [0, 0, -1.0]], np.eye(3))
    >>> q[0], ok
    (array([400., 400.]), array([ True, False]))
    """
    v = check_points(directions, 3, name="directions")
    R = check_rotation(R_cam_ref, name="R_cam_ref")
    p = v @ R.T
    theta = np.arctan2(np.hypot(p[:, 0], p[:, 1]), p[:, 2])
    visible = np.ones(v.shape[0], dtype=bool)
    tmax = getattr(camera, "max_theta", np.pi / 2)
    if max_theta_deg is not None:
        tmax = min(tmax, np.radians(float(max_theta_deg)))
    visible &= theta < tmax
    if not hasattr(camera, "max_theta"):  # pinhole: in front only
        visible &= p[:, 2] > 0
    if min_altitude_deg is not None:
        n = np.linalg.norm(v, axis=1)
        visible &= v[:, 2] / n >= np.sin(np.radians(float(min_altitude_deg)))
    q = np.full((v.shape[0], 2), np.nan)
    if np.any(visible):
        q[visible] = camera.project(p[visible], invalid="nan")
    visible &= np.all(np.isfinite(q), axis=1)
    if image_size is not None:
        w, h = check_image_size(image_size)
        inside = (q[:, 0] >= -0.5) & (q[:, 0] <= w - 0.5) & (q[:, 1] >= -0.5) & (q[:, 1] <= h - 0.5)
        visible &= inside
    q[~visible] = np.nan
    return q, visible
