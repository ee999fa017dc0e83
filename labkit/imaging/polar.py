r"""The circular view: a 360 degree strip wrapped around the vehicle (Yebes et al., Eqs. 7-8).

A strip (panorama) of ``W x H`` pixels covers one full turn: its first and last columns are
the same azimuth (the last column repeats the first, so interpolation never has to wrap).
The circular view puts the vehicle in the middle: for an output pixel at
:math:`(x, y)` from the view's centre,

.. math::

    r = \sqrt{x^2 + y^2} \;(7), \qquad \theta = \operatorname{atan2}(y, x) \;(8)

picks the strip's column from the angle and its row from the radius: the strip's top row
(the sky) lies on the outer circle :math:`r_{out}`, its bottom row (the ground next to the
vehicle) on the inner circle :math:`r_{in}`:

.. math::

    u = \frac{(\theta - \theta_0) \bmod 2\pi}{2\pi}\,(W - 1), \qquad
    v = \frac{r_{out} - r}{r_{out} - r_{in}}\,(H - 1).

The paper writes Eq. 8 as :math:`\theta = \operatorname{atan}(y/x)`, which returns the
same angle for :math:`(x, y)` and :math:`(-x, -y)`: the left half of the view would repeat
the right half mirrored through the centre. ``atan2`` resolves the quadrant.

The map is a :class:`~labkit.imaging.lut.Lut`, computed once; with bilinear interpolation it
is ``cv2.warpPolar(..., WARP_INVERSE_MAP)`` on the transposed strip (the tests check both
that and ``scipy.ndimage.map_coordinates(order=1)``).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from labkit._validate import check_image_size, check_matrix
from labkit.imaging.lut import Lut

__all__ = ["polar_map", "polar_coordinates"]


def _real(x: float, name: str) -> float:
    v = float(x)
    if not np.isfinite(v):
        raise ValueError(f"expected `{name}` finite, got {x!r}")
    return v


def polar_coordinates(
    size: tuple[int, int], centre: ArrayLike | None = None
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    r"""Radius and angle ``(r, theta)`` of every pixel of an image, Eqs. 7-8 with ``atan2``.

    Parameters
    ----------
    size : (width, height)
    centre : (2,) array_like, optional
        Default: the image's middle ``((W - 1) / 2, (H - 1) / 2)``.

    Returns
    -------
    r, theta : (H, W) ndarray of float64
        ``theta`` in ``[0, 2 pi)``, measured from +x (right) towards +y (down): clockwise on
        the screen.

    Examples
    --------
    >>> r, th = polar_coordinates((3, 3))
    >>> float(r[0, 1]), float(np.degrees(th[0, 1])), float(np.degrees(th[1, 0]))
    (1.0, 270.0, 180.0)
    """
    w, h = check_image_size(size, name="size")
    c = (
        np.array([(w - 1) / 2, (h - 1) / 2])
        if centre is None
        else check_matrix(np.reshape(np.asarray(centre, dtype=float), -1), (2,), name="centre")
    )
    x = np.arange(w, dtype=float)[None, :] - c[0]
    y = np.arange(h, dtype=float)[:, None] - c[1]
    x, y = np.broadcast_arrays(x, y)
    return np.hypot(x, y), np.mod(np.arctan2(y, x), 2 * np.pi)


def polar_map(
    strip_size: tuple[int, int],
    size: tuple[int, int],
    *,
    r_inner: float,
    r_outer: float,
    theta0_deg: float = 0.0,
    centre: ArrayLike | None = None,
) -> Lut:
    r"""Lookup table from the circular view to the 360 degree strip.

    Parameters
    ----------
    strip_size : (width, height)
        The strip; its last column repeats the first (one full turn over ``width - 1``
        column steps).
    size : (width, height)
        The circular view.
    r_inner, r_outer : float, keyword-only
        Radii (pixels) of the strip's bottom and top rows; ``0 <= r_inner < r_outer``.
        Pixels outside the ring have no source.
    theta0_deg : float, keyword-only
        Screen angle of the strip's first column (degrees, clockwise from +x): 90 puts the
        first column straight down, so a strip that starts behind the vehicle shows the
        front at the top.
    centre : (2,) array_like, keyword-only, optional
        The vehicle's pixel; default the view's middle.

    Returns
    -------
    Lut
        ``size`` maps into the strip (``source_size=strip_size``).

    Examples
    --------
    >>> lut = polar_map((9, 3), (5, 5), r_inner=0.5, r_outer=2.5)
    >>> float(lut.map_x[2, 4]), float(lut.map_y[2, 4])   # 2 px right of the centre: angle 0
    (0.0, 0.5)
    >>> float(lut.map_x[4, 2]), float(lut.map_x[2, 0])   # straight down (90 deg), left (180)
    (2.0, 4.0)
    >>> bool(lut.valid[2, 2]), bool(lut.valid[0, 0])   # centre and corner: outside the ring
    (False, False)
    """
    ws, hs = check_image_size(strip_size, name="strip_size")
    if ws < 2 or hs < 2:
        raise ValueError(f"expected a strip of at least 2 x 2 pixels, got {strip_size!r}")
    ri, ro = _real(r_inner, "r_inner"), _real(r_outer, "r_outer")
    if not 0 <= ri < ro:
        raise ValueError(f"expected 0 <= r_inner < r_outer, got r_inner={ri}, r_outer={ro}")
    t0 = np.radians(_real(theta0_deg, "theta0_deg"))
    r, theta = polar_coordinates(size, centre)
    u = np.mod(theta - t0, 2 * np.pi) / (2 * np.pi) * (ws - 1)
    v = (ro - r) / (ro - ri) * (hs - 1)
    inside = (r >= ri) & (r <= ro)
    return Lut(np.where(inside, u, np.nan), np.where(inside, v, np.nan), source_size=(ws, hs))
