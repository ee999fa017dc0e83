r"""Wide-angle images on a cylinder: Yebes et al.'s Eqs. 1-4, for any labkit camera model.

A cylinder of radius :math:`f` (pixels) stands around the camera, its axis vertical
(along the *level* frame's y axis, which points down). The unrolled cylinder image has
coordinates :math:`(x_q, y_q)` relative to its centre: the column is the azimuth
:math:`\alpha = x_q / f` (radians, from the level forward direction towards +x), the row is
the height :math:`y_q` on the cylinder, so the ray of a cylinder pixel is

.. math::

    d = \big(\sin\alpha,\ y_q / f,\ \cos\alpha\big) \quad\text{(level frame, x right,
    y down, z forward)}.

Vertical lines stay vertical and straight, a pure rotation of the camera about the
vertical axis becomes a pure horizontal shift :math:`f\,\Delta\psi`, and the image stays
finite for any azimuth, unlike a pinhole image, whose radius :math:`f\tan\theta` diverges
at 90 degrees.

For the **equidistant** fisheye :math:`r = f\theta` with the same :math:`f` (Yebes et al.,
*Surrounding View for Enhancing Safety on Vehicles*, 2011, sec. III.A):

.. math::

    x_f = f\lambda\sin(x_q/f) \;(1), \quad y_f = \lambda\,y_q \;(2), \quad
    \lambda = \rho^{-1}\,\theta, \quad \theta = \tan^{-1}\!\frac{\rho}{\cos(x_q/f)} \;(3),
    \quad \rho = \sqrt{(y_q/f)^2 + \sin^2(x_q/f)} \;(4),

where :math:`\rho` is the ray's distance from the optical axis and :math:`\theta` its angle
to it. Eq. 3 as printed uses :math:`\tan^{-1}` of a quotient: beyond 90 degrees from the axis
(:math:`\cos(x_q/f) < 0`, which a 190 degree fisheye sees) it returns
:math:`\theta - \pi`, a point mirrored through the image centre.
:func:`fisheye_from_cylinder` uses :math:`\operatorname{atan2}(\rho, \cos(x_q/f))`, right
for every direction; :func:`fisheye_from_cylinder_as_printed` keeps the printed form to show
the failure.

:func:`cylinder_map` builds the same map for any :class:`~labkit.models.CameraModel`
(pinhole, the radial fisheyes, Kannala-Brandt) through its ``project``, with a levelling
rotation :math:`R_{cam\,level}` for pitched cameras (:func:`levelling_rotation`,
:func:`levelling_rotation_from_down`); for a pinhole camera it is OpenCV's
``cv2.PyRotationWarper("cylindrical", f).buildMaps`` (checked in the tests).
:func:`pinhole_map` is the perspective ("undistorted") view of the same camera.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from labkit._validate import check_image_size, check_matrix, check_points, check_positive
from labkit.errors import DegenerateConfigurationError
from labkit.geometry import R_from_euler, check_rotation
from labkit.imaging.lut import Lut
from labkit.models import CameraModel

__all__ = [
    "directions_from_cylinder",
    "cylinder_from_directions",
    "cylinder_from_pixels",
    "fisheye_from_cylinder",
    "fisheye_from_cylinder_as_printed",
    "levelling_rotation",
    "levelling_rotation_from_down",
    "cylinder_map",
    "pinhole_map",
    "pixel_grid",
    "transform_rows",
]


def transform_rows(v: ArrayLike, M: ArrayLike) -> NDArray[np.float64]:
    """``v @ M.T`` for row-stacked vectors ``(N, k)``, computed column by column.

    The same numbers as the matrix product, without BLAS (whose threads stall on tall,
    thin products when the machine is busy).

    Examples
    --------
    >>> transform_rows([[1.0, 2.0]], [[0.0, -1.0], [1.0, 0.0]])
    array([[-2.,  1.]])
    """
    v = np.asarray(v, dtype=float)
    M = np.asarray(M, dtype=float)
    out = v[:, :1] * M[:, 0]
    for j in range(1, v.shape[1]):
        out = out + v[:, j : j + 1] * M[:, j]
    return out


def _real(x: Any, name: str) -> float:
    try:
        v = float(x)
    except (TypeError, ValueError):
        raise TypeError(f"expected `{name}` to be a real number, got {type(x).__name__}") from None
    if isinstance(x, bool) or not np.isfinite(v):
        raise ValueError(f"expected `{name}` to be a finite real number, got {x!r}")
    return v


def directions_from_cylinder(q_cyl: ArrayLike, f: float) -> NDArray[np.float64]:
    r"""Return the unit ray directions (level frame) of cylinder-image coordinates.

    Parameters
    ----------
    q_cyl : (N, 2) array_like
        :math:`(x_q, y_q)` in pixels, relative to the cylinder image's centre.
    f : float
        Cylinder radius in pixels (pixels per radian of azimuth).

    Returns
    -------
    (N, 3) ndarray of float64
        :math:`(\sin\alpha, y_q/f, \cos\alpha)` normalised, :math:`\alpha = x_q/f`.

    Examples
    --------
    >>> directions_from_cylinder([[0.0, 0.0], [np.pi / 2 * 100.0, 0.0]], 100.0).round(12)
    array([[0., 0., 1.],
           [1., 0., 0.]])
    """
    q = check_points(q_cyl, 2, name="q_cyl", min_n=0)
    f = check_positive(f, name="f")
    a = q[:, 0] / f
    d = np.column_stack([np.sin(a), q[:, 1] / f, np.cos(a)])
    return d / np.linalg.norm(d, axis=1, keepdims=True)


def cylinder_from_directions(
    v: ArrayLike, f: float, *, invalid: str = "raise"
) -> NDArray[np.float64]:
    r"""Cylinder-image coordinates of level-frame directions (inverse of the above).

    :math:`x_q = f\,\operatorname{atan2}(X, Z)` in :math:`(-\pi f, \pi f]`,
    :math:`y_q = f\,Y / \sqrt{X^2 + Z^2}`.

    Parameters
    ----------
    v : (N, 3) array_like
        Directions (any length) in the level frame.
    f : float
        Cylinder radius in pixels.
    invalid : {'raise', 'nan'}, keyword-only
        Straight up or down (:math:`X = Z = 0`) has no place on the cylinder.

    Returns
    -------
    (N, 2) ndarray of float64

    Examples
    --------
    >>> cylinder_from_directions([[1.0, 0.5, 1.0]], 100.0).round(6)
    array([[78.539816, 35.355339]])
    """
    p = check_points(v, 3, name="v", min_n=0)
    f = check_positive(f, name="f")
    if invalid not in ("raise", "nan"):
        raise ValueError(f"expected `invalid` to be 'raise' or 'nan', got {invalid!r}")
    h = np.hypot(p[:, 0], p[:, 2])
    bad = h == 0
    if np.any(bad) and invalid == "raise":
        i = int(np.flatnonzero(bad)[0])
        raise ValueError(
            f"{int(bad.sum())} direction(s) point straight up or down (X = Z = 0), first at "
            f"index {i}: they have no place on a vertical cylinder; drop them or pass "
            "invalid='nan'"
        )
    with np.errstate(invalid="ignore", divide="ignore"):
        q = np.column_stack([f * np.arctan2(p[:, 0], p[:, 2]), f * p[:, 1] / h])
    q[bad] = np.nan
    return q


def cylinder_from_pixels(
    camera: CameraModel,
    q: ArrayLike,
    f: float,
    *,
    R_cam_level: ArrayLike | None = None,
    invalid: str = "raise",
) -> NDArray[np.float64]:
    r"""Cylinder coordinates of camera pixels: unproject, level, then onto the cylinder.

    ``v_level = camera.unproject(q) @ R_cam_level`` (the inverse of
    ``v_cam = v_level @ R_cam_level.T``), then :func:`cylinder_from_directions`.

    Parameters
    ----------
    camera : CameraModel
    q : (N, 2) array_like
        Pixels of the camera image.
    f : float
        Cylinder radius in pixels.
    R_cam_level : (3, 3) array_like, keyword-only, optional
        Levelling rotation (identity if omitted).
    invalid : {'raise', 'nan'}, keyword-only
        Pixels the model cannot unproject.

    Returns
    -------
    (N, 2) ndarray of float64

    Examples
    --------
    >>> from labkit.models import Equidistant
    >>> cam = Equidistant(100.0, 320.0, 240.0)
    >>> cylinder_from_pixels(cam, [[320.0 + 100.0 * np.pi / 2, 240.0]], 100.0).round(6)
    array([[157.079633,   0.      ]])
    """
    if not hasattr(camera, "unproject"):
        raise TypeError(
            f"expected a labkit camera model with .unproject, got {type(camera).__name__}"
        )
    R = np.eye(3) if R_cam_level is None else check_rotation(R_cam_level, name="R_cam_level")
    v = camera.unproject(check_points(q, 2, name="q", min_n=0), invalid=invalid)
    return cylinder_from_directions(transform_rows(v, R.T), f, invalid=invalid)


def _cyl_terms(
    q_cyl: ArrayLike, f: float
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], float]:
    q = check_points(q_cyl, 2, name="q_cyl", min_n=0)
    f = check_positive(f, name="f")
    a = q[:, 0] / f
    rho = np.sqrt((q[:, 1] / f) ** 2 + np.sin(a) ** 2)  # Eq. 4
    return q, a, rho, f


def fisheye_from_cylinder(
    q_cyl: ArrayLike, f: float, cx: float = 0.0, cy: float = 0.0
) -> NDArray[np.float64]:
    r"""Equidistant-fisheye pixels of cylinder coordinates: Eqs. 1-4 with ``atan2``.

    Parameters
    ----------
    q_cyl : (N, 2) array_like
        :math:`(x_q, y_q)` relative to the cylinder image's centre, pixels.
    f : float
        Focal length of the fisheye :math:`r = f\theta` and radius of the cylinder (pixels).
    cx, cy : float, optional
        Principal point of the fisheye image.

    Returns
    -------
    (N, 2) ndarray of float64
        :math:`(c_x + x_f, c_y + y_f)`.

    Notes
    -----
    :math:`\theta = \operatorname{atan2}(\rho, \cos(x_q/f))` replaces Eq. 3's
    :math:`\tan^{-1}(\rho / \cos(x_q/f))`, so directions more than 90 degrees from the axis
    land on the correct side (see the module docstring). On the optical axis
    (:math:`\rho = 0`) :math:`\lambda = \theta/\rho` has the limit 1. Equal to
    ``Equidistant(f, cx, cy).project(directions_from_cylinder(q_cyl, f))``.

    Examples
    --------
    >>> fisheye_from_cylinder([[0.0, 0.0], [100.0 * np.pi / 2, 0.0]], 100.0, 320.0, 240.0)
    array([[320.        , 240.        ],
           [477.07963268, 240.        ]])
    """
    q, a, rho, f = _cyl_terms(q_cyl, f)
    cx, cy = _real(cx, "cx"), _real(cy, "cy")
    theta = np.arctan2(rho, np.cos(a))
    with np.errstate(invalid="ignore", divide="ignore"):
        lam = np.where(rho > 0, theta / np.where(rho > 0, rho, 1.0), 1.0)
    return np.column_stack([cx + f * lam * np.sin(a), cy + lam * q[:, 1]])


def fisheye_from_cylinder_as_printed(
    q_cyl: ArrayLike, f: float, cx: float = 0.0, cy: float = 0.0
) -> NDArray[np.float64]:
    r"""Eqs. 1-4 exactly as printed (Eq. 3 with :math:`\tan^{-1}` of a quotient).

    Right within 90 degrees of the optical axis; beyond it (:math:`\cos(x_q/f) < 0`) the
    quotient's arctangent is :math:`\theta - \pi`, and the pixel lands mirrored through the
    image centre. Kept to show the failure; use :func:`fisheye_from_cylinder`.

    Examples
    --------
    >>> q = [[100.0 * np.radians(120.0), 0.0]]          # 120 deg to the right
    >>> fisheye_from_cylinder_as_printed(q, 100.0).round(3)  # lands 60 deg to the LEFT
    array([[-104.72,    0.  ]])
    >>> fisheye_from_cylinder(q, 100.0).round(3)
    array([[209.44,   0.  ]])
    """
    q, a, rho, f = _cyl_terms(q_cyl, f)
    cx, cy = _real(cx, "cx"), _real(cy, "cy")
    with np.errstate(invalid="ignore", divide="ignore"):
        theta = np.arctan(rho / np.cos(a))
        lam = np.where(rho > 0, theta / np.where(rho > 0, rho, 1.0), 1.0 / np.cos(a))
    return np.column_stack([cx + f * lam * np.sin(a), cy + lam * q[:, 1]])


def levelling_rotation(pitch_deg: float = 0.0, roll_deg: float = 0.0) -> NDArray[np.float64]:
    r"""``R_cam_level`` of a camera pitched down by ``pitch_deg`` and rolled by ``roll_deg``.

    The level frame has y along gravity (down) and z horizontal, under the optical axis.
    :math:`R_{cam\,level} = R_z(\text{roll})\,R_x(\text{pitch})` maps level-frame directions
    into the camera frame: ``v_cam = v_level @ R_cam_level.T``.

    Parameters
    ----------
    pitch_deg : float, optional
        Angle of the optical axis below the horizon (degrees; negative: looking up).
    roll_deg : float, optional
        Rotation about the optical axis (degrees); positive roll makes the horizon slope
        down to the right in the image.

    Returns
    -------
    (3, 3) ndarray of float64

    Examples
    --------
    Pitched 30 degrees down, the horizon straight ahead is 30 degrees *above* the optical
    axis (negative y in the camera frame):

    >>> R = levelling_rotation(30.0)
    >>> (np.array([0.0, 0.0, 1.0]) @ R.T).round(6)
    array([ 0.      , -0.5     ,  0.866025])
    """
    p = _real(pitch_deg, "pitch_deg")
    r = _real(roll_deg, "roll_deg")
    return R_from_euler("xz", [p, r], degrees=True)  # extrinsic x then z: R_z(r) R_x(p)


def levelling_rotation_from_down(down_cam: ArrayLike) -> NDArray[np.float64]:
    r"""``R_cam_level`` from the direction of gravity seen in the camera frame.

    The level frame's y axis is ``down_cam`` (normalised); its z axis is the optical axis
    projected onto the horizontal plane; x completes a right-handed frame. For a camera
    that sees the ground, ``down_cam`` is the ground plane's normal pointing away from the
    camera, e.g. the third column of ``R_cam_ground`` from a ground homography.

    Parameters
    ----------
    down_cam : (3,) array_like
        Gravity direction in camera coordinates (any length).

    Returns
    -------
    (3, 3) ndarray of float64
        Columns: the level frame's x, y, z axes in camera coordinates.

    Raises
    ------
    DegenerateConfigurationError
        If the optical axis is vertical (no horizontal forward direction).

    Examples
    --------
    >>> R = levelling_rotation_from_down([0.0, np.cos(0.5), np.sin(0.5)])  # pitched 0.5 rad
    >>> np.allclose(R, levelling_rotation(np.degrees(0.5)))
    True
    """
    d = check_matrix(np.reshape(np.asarray(down_cam, dtype=float), -1), (3,), name="down_cam")
    n = np.linalg.norm(d)
    if n == 0:
        raise ValueError("expected a non-zero `down_cam` (the direction of gravity)")
    y = d / n
    z = np.array([0.0, 0.0, 1.0]) - y[2] * y
    nz = np.linalg.norm(z)
    if nz < 1e-9:
        raise DegenerateConfigurationError(
            "the camera looks straight up or down: its optical axis has no horizontal "
            "direction to call forward; level it with levelling_rotation(pitch, roll) and a "
            "chosen forward direction instead"
        )
    z = z / nz
    x = np.cross(y, z)
    return np.column_stack([x, y, z])


def pixel_grid(size: tuple[int, int], centre: ArrayLike | None = None) -> NDArray[np.float64]:
    """``(H * W, 2)`` pixel coordinates of an image, row by row, relative to ``centre``.

    ``centre`` defaults to the image's middle ``((W - 1) / 2, (H - 1) / 2)``.

    Examples
    --------
    >>> pixel_grid((3, 2))
    array([[-1. , -0.5],
           [ 0. , -0.5],
           [ 1. , -0.5],
           [-1. ,  0.5],
           [ 0. ,  0.5],
           [ 1. ,  0.5]])
    """
    w, h = check_image_size(size, name="size")
    if centre is None:
        c = np.array([(w - 1) / 2, (h - 1) / 2])
    else:
        c = check_matrix(np.reshape(np.asarray(centre, dtype=float), -1), (2,), name="centre")
    jj, ii = np.meshgrid(np.arange(w, dtype=float), np.arange(h, dtype=float))
    return np.column_stack([jj.ravel() - c[0], ii.ravel() - c[1]])


def _camera_lut(
    camera: CameraModel,
    v_level: NDArray[np.float64],
    size: tuple[int, int],
    R_cam_level: ArrayLike | None,
    image_size: tuple[int, int] | None,
    max_theta_deg: float | None,
) -> Lut:
    if not hasattr(camera, "project"):
        raise TypeError(
            f"expected a labkit camera model with .project, got {type(camera).__name__}"
        )
    R = np.eye(3) if R_cam_level is None else check_rotation(R_cam_level, name="R_cam_level")
    v_cam = transform_rows(v_level, R)
    q = camera.project(v_cam, invalid="nan")
    if max_theta_deg is not None:
        t = check_positive(max_theta_deg, name="max_theta_deg")
        theta = np.degrees(np.arctan2(np.hypot(v_cam[:, 0], v_cam[:, 1]), v_cam[:, 2]))
        q[theta > t] = np.nan
    if image_size is None:
        image_size = getattr(camera, "image_size", None)
    w, h = check_image_size(size, name="size")
    return Lut(q[:, 0].reshape(h, w), q[:, 1].reshape(h, w), source_size=image_size)


def cylinder_map(
    camera: CameraModel,
    size: tuple[int, int],
    f: float,
    *,
    R_cam_level: ArrayLike | None = None,
    centre: ArrayLike | None = None,
    image_size: tuple[int, int] | None = None,
    max_theta_deg: float | None = None,
) -> Lut:
    r"""Lookup table from a cylinder image of radius ``f`` to the camera's image.

    Parameters
    ----------
    camera : CameraModel
        Any labkit camera model (its ``project`` is used with ``invalid="nan"``).
    size : (width, height)
        Size of the cylinder image in pixels.
    f : float
        Cylinder radius (pixels per radian of azimuth; often the camera's focal length).
    R_cam_level : (3, 3) array_like, keyword-only, optional
        Levelling rotation (:func:`levelling_rotation`): the cylinder's axis is the level
        frame's vertical. Identity: the camera's own y axis.
    centre : (2,) array_like, keyword-only, optional
        Cylinder pixel of azimuth 0 and height 0; default the image's middle.
    image_size : (width, height), keyword-only, optional
        Camera image size; positions outside it have no source. Defaults to
        ``camera.image_size`` when the model has one.
    max_theta_deg : float, keyword-only, optional
        The lens' field stop: rays more than this from the optical axis have no source.

    Returns
    -------
    Lut
        ``(height, width)`` maps into the camera image.

    Notes
    -----
    For a :class:`~labkit.models.PinholeCamera` and ``R_cam_level = R.T`` this is
    ``cv2.PyRotationWarper("cylindrical", f).buildMaps(src_size, K, R)`` sampled on the same
    pixels (OpenCV computes in float32: the two agree to about 1e-4 px).

    Examples
    --------
    >>> from labkit.models import Equidistant
    >>> lut = cylinder_map(Equidistant(100.0, 320.0, 240.0), (5, 3), 100.0)
    >>> lut.map_x[1].round(3)
    array([318., 319., 320., 321., 322.])
    """
    v = directions_from_cylinder(pixel_grid(size, centre), f)
    return _camera_lut(camera, v, size, R_cam_level, image_size, max_theta_deg)


def pinhole_map(
    camera: CameraModel,
    size: tuple[int, int],
    f: float,
    *,
    R_cam_level: ArrayLike | None = None,
    centre: ArrayLike | None = None,
    image_size: tuple[int, int] | None = None,
    max_theta_deg: float | None = None,
) -> Lut:
    r"""Lookup table from a virtual pinhole ("undistorted") image to the camera's image.

    The virtual camera has focal length ``f`` and principal point ``centre``; its ray for
    pixel :math:`(x, y)` (relative to the centre) is :math:`(x/f, y/f, 1)` in the level
    frame. It can never show 180 degrees: a ray at angle :math:`\theta` lands at
    :math:`f\tan\theta`, so the image's edges stretch without bound near 90 degrees.

    Parameters are those of :func:`cylinder_map`.

    Examples
    --------
    >>> from labkit.models import Equidistant
    >>> lut = pinhole_map(Equidistant(100.0, 320.0, 240.0), (201, 1), 100.0)
    >>> (lut.map_x[0, [0, 100, 200]] - 320.0).round(4)   # 100 px off-centre: 45 deg
    array([-78.5398,   0.    ,  78.5398])
    """
    f = check_positive(f, name="f")
    q = pixel_grid(size, centre)
    v = np.column_stack([q[:, 0] / f, q[:, 1] / f, np.ones(q.shape[0])])
    v /= np.linalg.norm(v, axis=1, keepdims=True)
    return _camera_lut(camera, v, size, R_cam_level, image_size, max_theta_deg)
