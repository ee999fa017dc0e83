"""Laser stripes of a galvo scanner on a flat target: the truth and the rendered image.

The laser plane (:class:`labkit.models.laser.LaserPlaneModel`) meets a flat chessboard
target along a 3-D line; :func:`stripe_truth` samples it, :func:`render_stripe_image`
draws what a camera sees (a Gaussian light sheet on the dimmed board, from cached rays,
:class:`~labkit.synthetic.images.RayCache`). The virtual scanner
(:mod:`labkit.capture.laser`) renders its frames with these.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from labkit.geometry import RigidTransform
from labkit.models.laser import LaserPlaneModel
from labkit.synthetic.images import RayCache, checker_albedo

__all__ = ["stripe_truth", "render_stripe_image"]


def stripe_truth(
    laser: LaserPlaneModel,
    T_cam_target: RigidTransform,
    volts: float,
    pattern_size: tuple[int, int],
    square_size: float,
    *,
    n: int = 50,
) -> dict[str, Any]:
    """Sample the true 3-D line where the laser plane meets the target (camera frame).

    Returns a JSON-ready dict: ``volts``, ``angle_deg``, ``plane_cam`` (``n, d`` of
    ``n . p = d``), ``T_cam_target`` and ``stripe_points_cam`` ``(n, 3)`` on the board
    (border included; empty if the stripe misses it).

    Raises
    ------
    ValueError
        If the laser plane is parallel to the target.

    Examples
    --------
    >>> laser = LaserPlaneModel(RigidTransform(np.eye(3), [10.0, 0.0, 0.0]))
    >>> T = RigidTransform(np.eye(3), [0.0, 0.0, 100.0])
    >>> stripe_truth(laser, T, 0.0, (9, 6), 25.0, n=3)["stripe_points_cam"]
    array([[ 10. , 175. , 100. ],
           [ 10. ,  62.5, 100. ],
           [ 10. , -50. , 100. ]])
    """
    n_vec, d = laser.plane_cam(volts)
    T = T_cam_target
    m = T.R[:, 2]
    direction = np.cross(n_vec, m)
    if np.linalg.norm(direction) < 1e-9:
        raise ValueError("the laser plane is parallel to the target: no stripe")
    direction /= np.linalg.norm(direction)
    # a point on both planes: least-norm solution of [n; m] p = [d; m . t]
    A = np.vstack([n_vec, m])
    p0 = np.linalg.lstsq(A, np.array([d, m @ T.t]), rcond=None)[0]
    cols, rows = pattern_size
    s = square_size
    # parametrise in target coordinates and keep the part on the board
    p0_b = T.R.T @ (p0 - T.t)
    dir_b = T.R.T @ direction
    lo, hi = np.array([-2 * s, -2 * s]), np.array([(cols + 1) * s, (rows + 1) * s])
    ts = []
    for k in range(2):
        if abs(dir_b[k]) > 1e-12:
            ts += [(lo[k] - p0_b[k]) / dir_b[k], (hi[k] - p0_b[k]) / dir_b[k]]
    t_in = [
        t
        for t in np.sort(ts)
        if np.all(p0_b[:2] + t * dir_b[:2] >= lo - 1e-9)
        and np.all(p0_b[:2] + t * dir_b[:2] <= hi + 1e-9)
    ]
    if len(t_in) < 2:
        pts = np.empty((0, 3))
    else:
        t = np.linspace(min(t_in), max(t_in), n)
        pts = T.apply(p0_b + t[:, None] * dir_b)
    return {
        "volts": float(volts),
        "angle_deg": laser.angle_deg(volts),
        "plane_cam": [*n_vec.tolist(), d],
        "T_cam_target": T.as_matrix().tolist(),
        "stripe_points_cam": pts,
    }


def render_stripe_image(
    rays: RayCache,
    laser: LaserPlaneModel,
    T_cam_target: RigidTransform,
    volts: float,
    pattern_size: tuple[int, int],
    square_size: float,
    *,
    sheet_sigma: float = 1.0,
    peak: float = 220.0,
    ambient: float = 0.25,
    noise_std: float = 0.0,
    rng: np.random.Generator | None = None,
) -> NDArray[np.uint8]:
    """Render the stripe: ``255 ambient albedo + peak exp(-(n . p - d)^2 / 2 sigma^2)``.

    Each ray meets the target at ``p``; rays that miss it are black.

    Examples
    --------
    >>> from labkit.synthetic import make_camera
    >>> cam = make_camera(image_size=(64, 48))
    >>> laser = LaserPlaneModel(RigidTransform(np.eye(3), [0.0, 0.0, 0.0]))
    >>> T = RigidTransform(np.eye(3), [-100.0, -60.0, 500.0])
    >>> img = render_stripe_image(RayCache(cam, (64, 48)), laser, T, 0.0, (9, 6), 25.0,
    ...                           sheet_sigma=10.0)
    >>> img.shape, int(img.max()) > 200
    ((48, 64), True)
    """
    n_vec, d = laser.plane_cam(volts)
    xy, hit, n_dot_p = rays.hit_plane(T_cam_target, extra=n_vec)
    albedo = checker_albedo(xy, pattern_size, square_size, background=0.0)
    dist = n_dot_p - np.float32(d)
    on_target = hit & (albedo > 0)
    sheet = np.exp(-0.5 * (dist / np.float32(sheet_sigma)) ** 2)
    light = np.where(on_target, 255.0 * ambient * albedo + peak * sheet, 0.0)
    img = rays.downsample(light)
    if noise_std > 0:
        if rng is None:
            raise ValueError("noise_std > 0 needs an `rng`")
        img = img + rng.normal(0.0, noise_std, img.shape)
    return np.clip(np.rint(img), 0, 255).astype(np.uint8)
