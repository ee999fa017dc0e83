r"""The surround-view chain: strip and circular view as one lookup table per camera.

Offline (Yebes et al., 2011, Fig. 2), for every camera ``k``:

1. level it and unroll it onto a cylinder of radius :math:`f` (:mod:`labkit.imaging.cylinder`);
2. register it to its neighbours and close the ring: an affine map :math:`A_k` from its
   cylinder image to the strip (:mod:`labkit.calib.affine`, :mod:`labkit.calib.ring`);
3. blend: feathering weights in the strip (:mod:`labkit.imaging.blend`);
4. optionally wrap the strip into the circular view (:mod:`labkit.imaging.polar`).

All of it folds into one lookup table per camera, output pixel -> fisheye pixel, and one
weight map per camera: online, a frame is ``sum_k w_k remap(image_k, lut_k)``, a handful of
``cv2.remap`` calls (:class:`SurroundView`). Here the chain is composed *analytically*:
every output pixel's strip position, then camera ``k``'s cylinder position
:math:`A_k^{-1}(X + mW, Y)` (the turn ``m`` that puts it in front of the camera), then its
ray and the lens model's ``project``: no intermediate raster is interpolated.
:func:`labkit.imaging.lut.compose_luts` composes rasters instead, to within a small
fraction of a pixel.

The strip (:class:`StripGeometry`) spans one full turn, :math:`W` pixels (the ring's
period), from azimuth -180 degrees (behind camera 0) to +180 degrees; its last column
repeats the first. Rows run from ``y_top`` to ``y_bottom`` in cylinder coordinates
(:math:`y = f\tan(\text{depression})`, negative above the horizon).

Overlap geometry (:func:`overlap_deg`, :func:`coverage`): far away, neighbours 360/n degrees
apart with a field of view :math:`\phi` overlap by :math:`\phi - 360/n` degrees. With the
paper's numbers: 135 degrees and four cameras give the 45 degrees it asks for, but the four
123 degree lenses of its robot give only 33 degrees. Near the vehicle the cameras'
separation shrinks the overlaps, and close enough leaves blind spots.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from labkit._validate import check_image_size, check_positive
from labkit.calib.affine import apply_affine, invert_affine
from labkit.geometry import check_rotation
from labkit.imaging.blend import feather_weights
from labkit.imaging.cylinder import cylinder_from_pixels, transform_rows
from labkit.imaging.lut import Lut, bilinear_sample
from labkit.imaging.polar import polar_coordinates

__all__ = [
    "StripGeometry",
    "strip_geometry",
    "SurroundView",
    "camera_sources",
    "build_strip_view",
    "build_circular_view",
    "strip_from_pixels",
    "overlap_deg",
    "coverage",
    "overlap_at_distance",
    "OpenCVChain",
]


# --------------------------------------------------------------------------- geometry
def overlap_deg(fov_deg: float | ArrayLike, yaws_deg: ArrayLike) -> NDArray[np.float64]:
    r"""Overlap (degrees) of each camera with the next, for distant objects.

    Camera ``k`` with field of view :math:`\phi_k` overlaps camera ``k + 1`` (yaw gap
    :math:`g_k`) by :math:`(\phi_k + \phi_{k+1})/2 - g_k`; negative: a blind wedge.

    Parameters
    ----------
    fov_deg : float or (n,) array_like
        Horizontal field of view of every camera (full angle).
    yaws_deg : (n,) array_like
        Yaw of each camera, in ring order.

    Returns
    -------
    (n,) ndarray of float64

    Examples
    --------
    >>> overlap_deg(123.0, [0, 90, 180, 270]), overlap_deg(135.0, [0, 90, 180, 270])[0]
    (array([33., 33., 33., 33.]), np.float64(45.0))
    """
    yaws = np.asarray(yaws_deg, dtype=float).reshape(-1)
    fov = np.broadcast_to(np.asarray(fov_deg, dtype=float), yaws.shape)
    gap = np.mod(np.roll(yaws, -1) - yaws, 360.0)
    gap = np.where(gap == 0, 360.0, gap)
    return (fov + np.roll(fov, -1)) / 2 - gap


def coverage(
    positions: ArrayLike,
    yaws_deg: ArrayLike,
    fov_deg: float | ArrayLike,
    *,
    distance: float,
    azimuths_deg: ArrayLike,
) -> NDArray[np.bool_]:
    """Which cameras see a point at ``distance`` from the rig's centre, per azimuth.

    The points lie on the horizontal circle of radius ``distance`` at camera height; a
    camera sees a point when its direction is within half the field of view of the optical
    axis (horizontal plane only).

    Parameters
    ----------
    positions : (n, 2) or (n, 3) array_like
        Camera centres: ``(x, z)`` or rig-frame ``(x, y, z)``, metres.
    yaws_deg : (n,) array_like
    fov_deg : float or (n,) array_like
    distance : float, keyword-only
    azimuths_deg : (A,) array_like, keyword-only

    Returns
    -------
    (A, n) ndarray of bool

    Examples
    --------
    >>> cov = coverage([[0, 0], [0, 0]], [0, 180], 190.0, distance=5.0, azimuths_deg=[0, 90])
    >>> cov.tolist()
    [[True, False], [True, True]]
    """
    P = np.asarray(positions, dtype=float)
    if P.ndim != 2 or P.shape[1] not in (2, 3):
        raise ValueError(f"expected `positions` with shape (n, 2) or (n, 3), got {P.shape}")
    xz = P[:, [0, 2]] if P.shape[1] == 3 else P
    yaws = np.radians(np.asarray(yaws_deg, dtype=float).reshape(-1))
    half = np.radians(np.broadcast_to(np.asarray(fov_deg, dtype=float), yaws.shape)) / 2
    D = check_positive(distance, name="distance")
    az = np.radians(np.asarray(azimuths_deg, dtype=float).reshape(-1))
    pts = D * np.column_stack([np.sin(az), np.cos(az)])
    rel = pts[:, None, :] - xz[None, :, :]
    ang = np.arctan2(rel[..., 0], rel[..., 1]) - yaws[None, :]
    ang = np.mod(ang + np.pi, 2 * np.pi) - np.pi
    return np.abs(ang) <= half[None, :] + 1e-12


def overlap_at_distance(
    positions: ArrayLike,
    yaws_deg: ArrayLike,
    fov_deg: float | ArrayLike,
    *,
    distance: float,
    step_deg: float = 0.05,
) -> tuple[NDArray[np.float64], float]:
    """Azimuth range (seen from the centre) each neighbour pair shares at ``distance``.

    Returns
    -------
    overlaps : (n,) ndarray
        Degrees of azimuth seen by camera ``k`` and camera ``k + 1``.
    blind : float
        Degrees of azimuth no camera sees.

    Examples
    --------
    >>> ov, blind = overlap_at_distance([[0, 0]] * 4, [0, 90, 180, 270], 123.0, distance=9.0)
    >>> ov.round(1).tolist(), blind
    ([33.0, 33.0, 33.0, 33.0], 0.0)
    """
    az = (np.arange(int(round(360.0 / step_deg))) + 0.5) * step_deg  # bin centres
    cov = coverage(positions, yaws_deg, fov_deg, distance=distance, azimuths_deg=az)
    n = cov.shape[1]
    both = np.stack([cov[:, k] & cov[:, (k + 1) % n] for k in range(n)], axis=1)
    return both.sum(axis=0) * step_deg, float((~cov.any(axis=1)).sum() * step_deg)


@dataclass(frozen=True)
class StripGeometry:
    """Where the strip's pixels are in strip coordinates ``(X, Y)`` (see the module docs).

    Attributes
    ----------
    f : float
        Cylinder radius (pixels per radian).
    period : float
        :math:`W`, strip pixels per full turn.
    y_top, y_bottom : float
        Cylinder heights of the first and last rows.
    width, height : int
        Pixels; ``width = round(period) + 1`` (the last column repeats the first).
    """

    f: float
    period: float
    y_top: float
    y_bottom: float
    height: int

    @property
    def width(self) -> int:
        """Columns of the strip (one turn plus the repeated column)."""
        return int(round(self.period)) + 1

    @property
    def size(self) -> tuple[int, int]:
        """``(width, height)``."""
        return (self.width, self.height)

    def X_of_column(self, u: ArrayLike) -> NDArray[np.float64]:
        """Strip X (camera 0's cylinder x, azimuth -180 at column 0) of column ``u``."""
        return -self.period / 2 + np.asarray(u, dtype=float) * self.period / (self.width - 1)

    def Y_of_row(self, v: ArrayLike) -> NDArray[np.float64]:
        """Strip Y of row ``v``."""
        return self.y_top + np.asarray(v, dtype=float) * (self.y_bottom - self.y_top) / (
            self.height - 1
        )

    def column_of_X(self, X: ArrayLike) -> NDArray[np.float64]:
        """Column (fractional) of strip X, wrapped into one turn."""
        x = np.mod(np.asarray(X, dtype=float) + self.period / 2, self.period)
        return x * (self.width - 1) / self.period

    def row_of_Y(self, Y: ArrayLike) -> NDArray[np.float64]:
        """Row (fractional) of strip Y."""
        return (
            (np.asarray(Y, dtype=float) - self.y_top)
            * (self.height - 1)
            / (self.y_bottom - self.y_top)
        )

    def grid(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """``(X, Y)`` of every strip pixel, ``(height, width)`` each."""
        X = self.X_of_column(np.arange(self.width))
        Y = self.Y_of_row(np.arange(self.height))
        return np.broadcast_to(X[None, :], (self.height, self.width)), np.broadcast_to(
            Y[:, None], (self.height, self.width)
        )


def strip_geometry(
    f: float,
    period: float | None = None,
    *,
    elevation_deg: tuple[float, float] = (30.0, -60.0),
    height: int | None = None,
) -> StripGeometry:
    r"""Make a strip for cylinder radius ``f``: one turn wide, between two elevations.

    Parameters
    ----------
    f : float
    period : float, optional
        One turn in strip pixels; :math:`2\pi f` (cameras that only turn) by default, or
        the ring alignment's :attr:`~labkit.calib.ring.RingAlignment.period`.
    elevation_deg : (top, bottom), keyword-only
        Elevation of the first and last rows (degrees, positive above the horizon).
    height : int, keyword-only, optional
        Rows; default one per cylinder pixel.

    Examples
    --------
    >>> g = strip_geometry(100.0, elevation_deg=(45.0, -45.0))
    >>> g.size, round(g.y_top, 6), round(g.y_bottom, 6)
    ((629, 201), -100.0, 100.0)
    """
    f = check_positive(f, name="f")
    W = 2 * np.pi * f if period is None else check_positive(period, name="period")
    top, bottom = (float(e) for e in elevation_deg)
    if not (-90 < bottom < top < 90):
        raise ValueError(
            f"expected elevation_deg = (top, bottom) with -90 < bottom < top < 90, got "
            f"{elevation_deg!r}"
        )
    y_top, y_bottom = -f * np.tan(np.radians(top)), -f * np.tan(np.radians(bottom))
    h = int(round(y_bottom - y_top)) + 1 if height is None else int(height)
    if h < 2:
        raise ValueError(f"expected a strip of at least 2 rows, got {h}")
    return StripGeometry(
        f=f, period=float(W), y_top=float(y_top), y_bottom=float(y_bottom), height=h
    )


# --------------------------------------------------------------------------- the chain
def camera_sources(
    camera: Any,
    R_cam_level: ArrayLike,
    A: ArrayLike,
    X: ArrayLike,
    Y: ArrayLike,
    *,
    f: float,
    period: float,
    image_size: tuple[int, int] | None = None,
    max_theta_deg: float | None = None,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    r"""Camera pixels of strip positions, through :math:`A^{-1}`, the cylinder and the lens.

    Parameters
    ----------
    camera : CameraModel
    R_cam_level : (3, 3) array_like
    A : (2, 3) array_like
        The camera's cylinder coordinates -> strip coordinates.
    X, Y : array_like, same shape
        Strip positions.
    f : float, keyword-only
        Cylinder radius.
    period : float, keyword-only
        One turn in strip pixels: :math:`X` and :math:`X + mW` are the same direction.
    image_size : (width, height), keyword-only, optional
    max_theta_deg : float, keyword-only, optional
        Field stop.

    Returns
    -------
    map_x, map_y : ndarray, shape of ``X``
        NaN where the camera does not see that position.
    """
    Xa, Ya = np.broadcast_arrays(np.asarray(X, dtype=float), np.asarray(Y, dtype=float))
    shape = Xa.shape
    Ainv = invert_affine(A)
    R = check_rotation(R_cam_level, name="R_cam_level")
    Xf, Yf = Xa.ravel(), Ya.ravel()
    idx = np.flatnonzero(np.isfinite(Xf) & np.isfinite(Yf))
    Xf, Yf = Xf[idx], Yf[idx]
    (l00, l01, t0), (l10, l11, t1) = Ainv
    x = l00 * Xf + l01 * Yf + t0
    y = l10 * Xf + l11 * Yf + t1
    # the turn m that puts the position in front of the camera: X + m W, |x| smallest
    step = period * l00
    if step != 0:
        m = -np.rint(x / step)
        x = x + m * step
        y = y + m * (period * l10)
    front = np.abs(x) <= np.pi * f  # within half a turn of the camera's forward
    idx, x, y = idx[front], x[front], y[front]
    a = x / f
    sa, ca, h = np.sin(a), np.cos(a), y / f
    norm = 1.0 / np.sqrt(1.0 + h * h)
    d = np.column_stack([sa * norm, h * norm, ca * norm])
    v_cam = transform_rows(d, R)
    if max_theta_deg is not None:
        keep = v_cam[:, 2] >= np.cos(np.radians(max_theta_deg))  # unit rays: cos(theta) = z
        idx, v_cam = idx[keep], v_cam[keep]
    q = np.full((Xa.size, 2), np.nan)
    qs = camera.project(v_cam, invalid="nan")
    if image_size is None:
        image_size = getattr(camera, "image_size", None)
    if image_size is not None:
        w, h = check_image_size(image_size)
        with np.errstate(invalid="ignore"):
            ok = (qs[:, 0] >= 0) & (qs[:, 0] <= w - 1) & (qs[:, 1] >= 0) & (qs[:, 1] <= h - 1)
        qs[~ok] = np.nan
    q[idx] = qs
    return q[:, 0].reshape(shape), q[:, 1].reshape(shape)


def strip_from_pixels(
    camera: Any, q: ArrayLike, R_cam_level: ArrayLike, A: ArrayLike, *, f: float
) -> NDArray[np.float64]:
    """Strip positions of camera pixels: level, cylinder, then ``A``.

    Examples
    --------
    >>> from labkit.models import Equidistant
    >>> cam = Equidistant(100.0, 50.0, 50.0)
    >>> strip_from_pixels(cam, [[50.0, 50.0]], np.eye(3), [[1, 0, 20], [0, 1, 0]], f=100.0)
    array([[20.,  0.]])
    """
    c = cylinder_from_pixels(camera, q, f, R_cam_level=R_cam_level, invalid="nan")
    return apply_affine(A, c)


#: Rows per tile of :class:`SurroundView`'s prepared maps: each band of rows is cropped to
#: the columns where the camera's weight is positive, so a wedge-shaped region costs about
#: its own area, not its bounding box's.
_BAND = 24


def _prepare(lut: Lut, weight: NDArray[np.float64]) -> list[tuple[Any, ...]]:
    """Tiles of a camera's table where its weight is positive, with OpenCV maps."""
    tiles = []
    for r0 in range(0, weight.shape[0], _BAND):
        band = weight[r0 : r0 + _BAND]
        cols = np.flatnonzero(band.max(axis=0) > 0)
        if cols.size == 0:
            continue
        r1, c0, c1 = r0 + band.shape[0], cols[0], cols[-1] + 1
        sub = Lut(lut.map_x[r0:r1, c0:c1], lut.map_y[r0:r1, c0:c1])
        m1, m2 = sub.to_opencv(fixed_point=True)
        w = np.ascontiguousarray(weight[r0:r1, c0:c1], dtype=np.float32)
        tiles.append((slice(r0, r1), slice(c0, c1), m1, m2, w, w[..., None]))
    return tiles


@dataclass(frozen=True, eq=False, repr=False)
class SurroundView:
    """Precomputed tables of a surround view: one lookup table and one weight map per camera.

    Attributes
    ----------
    luts : tuple of Lut
        Output pixel -> camera ``k``'s image pixel (NaN: camera ``k`` does not see it).
    weights : (K, H, W) ndarray of float32
        Blending weights, summing to 1 wherever some camera sees the output pixel.

    Notes
    -----
    :meth:`render` is the whole online stage: for each camera, one ``cv2.remap`` with
    fixed-point maps over the box where its weight is positive, times the weight, summed.
    """

    luts: tuple[Lut, ...]
    weights: NDArray[np.float32]

    def __post_init__(self) -> None:
        W = np.asarray(self.weights, dtype=np.float32)
        if W.ndim != 3 or W.shape[0] != len(self.luts):
            raise ValueError(f"expected {len(self.luts)} weight maps, got shape {W.shape}")
        for lut in self.luts:
            if lut.shape != W.shape[1:]:
                raise ValueError(f"a table of shape {lut.shape} does not match {W.shape[1:]}")
        W.setflags(write=False)
        object.__setattr__(self, "weights", W)
        object.__setattr__(
            self, "_prepared", tuple(_prepare(l, w) for l, w in zip(self.luts, W, strict=True))
        )

    @property
    def shape(self) -> tuple[int, int]:
        """``(H, W)`` of the output."""
        return (int(self.weights.shape[1]), int(self.weights.shape[2]))

    @property
    def covered(self) -> NDArray[np.bool_]:
        """``(H, W)``: output pixels some camera sees."""
        return self.weights.sum(axis=0) > 0

    def layers(self, images: Sequence[ArrayLike]) -> list[NDArray[np.float32]]:
        """Each camera's image remapped to the full output (float32, 0 where unseen)."""
        import cv2

        out = []
        for img, lut in zip(images, self.luts, strict=True):
            m1, m2 = lut.to_opencv(fixed_point=True)
            out.append(
                cv2.remap(
                    np.asarray(img), m1, m2, cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT
                ).astype(np.float32)
            )
        return out

    def render(self, images: Sequence[ArrayLike]) -> NDArray[np.uint8]:
        """Compose one output frame from the cameras' frames (8-bit, 1 or 3 channels).

        Examples
        --------
        >>> lut = Lut([[0.0, 1.0]], [[0.0, 0.0]], source_size=(2, 1))
        >>> view = SurroundView((lut, lut), np.array([[[1.0, 0.25]], [[0.0, 0.75]]]))
        >>> view.render([np.array([[10, 20]], np.uint8), np.array([[0, 100]], np.uint8)])
        array([[10, 80]], dtype=uint8)
        """
        import cv2

        imgs = [np.asarray(im) for im in images]
        if len(imgs) != len(self.luts):
            raise ValueError(f"expected {len(self.luts)} images, got {len(imgs)}")
        colour = imgs[0].ndim == 3
        acc = np.zeros(self.shape + ((imgs[0].shape[2],) if colour else ()), dtype=np.float32)
        for img, tiles in zip(imgs, self._prepared, strict=True):  # type: ignore[attr-defined]
            for rs, cs, m1, m2, w2, w3 in tiles:
                patch = cv2.remap(img, m1, m2, cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT)
                region = acc[rs, cs]
                region += patch * (w3 if colour else w2)
        return np.asarray(cv2.convertScaleAbs(acc), dtype=np.uint8)  # rounds, saturates

    def __repr__(self) -> str:
        return f"SurroundView(cameras={len(self.luts)}, size={self.shape[::-1]})"


def _check_chain(
    cameras: Sequence[Any], R_cam_level: Sequence[ArrayLike], affines: Sequence[ArrayLike]
) -> int:
    n = len(cameras)
    if n < 1 or len(R_cam_level) != n or len(affines) != n:
        raise ValueError(
            f"expected one levelling rotation and one affine map per camera; got {n} cameras, "
            f"{len(R_cam_level)} rotations and {len(affines)} maps"
        )
    return n


def _masks_and_luts(
    cameras: Sequence[Any],
    R_cam_level: Sequence[ArrayLike],
    affines: Sequence[ArrayLike],
    X: NDArray[np.float64],
    Y: NDArray[np.float64],
    geometry: StripGeometry,
    image_sizes: Sequence[tuple[int, int] | None] | None,
    max_theta_deg: float | None,
) -> list[Lut]:
    n = len(cameras)
    sizes = list(image_sizes) if image_sizes is not None else [None] * n
    luts = []
    for k in range(n):
        mx, my = camera_sources(
            cameras[k],
            R_cam_level[k],
            affines[k],
            X,
            Y,
            f=geometry.f,
            period=geometry.period,
            image_size=sizes[k],
            max_theta_deg=max_theta_deg,
        )
        luts.append(Lut(mx, my))
    return luts


def build_strip_view(
    cameras: Sequence[Any],
    R_cam_level: Sequence[ArrayLike],
    affines: Sequence[ArrayLike],
    geometry: StripGeometry,
    *,
    image_sizes: Sequence[tuple[int, int] | None] | None = None,
    max_theta_deg: float | None = None,
    feather: bool = True,
) -> SurroundView:
    """Build the 360 degree strip of a camera ring.

    Parameters
    ----------
    cameras : sequence of CameraModel
    R_cam_level : sequence of (3, 3) array_like
        Each camera's levelling rotation.
    affines : sequence of (2, 3) array_like
        Each camera's cylinder -> strip map (:attr:`~labkit.calib.ring.RingAlignment.affines`).
    geometry : StripGeometry
        Use the ring's period.
    image_sizes : sequence of (width, height), keyword-only, optional
    max_theta_deg : float, keyword-only, optional
        The lenses' field stop.
    feather : bool, keyword-only
        Feathering weights (Eq. 6 generalised); False: hard seams mid-overlap.

    Returns
    -------
    SurroundView
    """
    _check_chain(cameras, R_cam_level, affines)
    X, Y = geometry.grid()
    luts = _masks_and_luts(
        cameras, R_cam_level, affines, X, Y, geometry, image_sizes, max_theta_deg
    )
    W = feather_weights(np.stack([lut.valid for lut in luts]), wrap=True, feather=feather)
    return SurroundView(tuple(luts), W.astype(np.float32))


def build_circular_view(
    cameras: Sequence[Any],
    R_cam_level: Sequence[ArrayLike],
    affines: Sequence[ArrayLike],
    geometry: StripGeometry,
    *,
    size: tuple[int, int] = (800, 800),
    r_inner: float = 80.0,
    r_outer: float | None = None,
    theta0_deg: float = 90.0,
    image_sizes: Sequence[tuple[int, int] | None] | None = None,
    max_theta_deg: float | None = None,
    feather: bool = True,
    strip_weights: NDArray[np.floating[Any]] | None = None,
) -> SurroundView:
    """Build the circular view (Eqs. 7-8) of the strip, composed down to the fisheye images.

    The strip's top row lies on ``r_outer`` (default: the view's inscribed circle), its
    bottom row on ``r_inner``; ``theta0_deg = 90`` puts azimuth -180 (behind camera 0)
    straight down, so camera 0 looks up. Weights are the strip's feathering weights,
    sampled at each output pixel's strip position (pass ``strip_weights``, the
    :attr:`SurroundView.weights` of the same chain's :func:`build_strip_view`, to reuse
    them; ``feather`` is then ignored).

    Returns
    -------
    SurroundView
    """
    _check_chain(cameras, R_cam_level, affines)
    w, h = check_image_size(size, name="size")
    ro = min(w, h) / 2 - 0.5 if r_outer is None else check_positive(r_outer, name="r_outer")
    ri = check_positive(r_inner, name="r_inner", allow_zero=True)
    if not ri < ro:
        raise ValueError(f"expected r_inner < r_outer, got {ri} and {ro}")
    r, theta = polar_coordinates((w, h))
    inside = (r >= ri) & (r <= ro)
    u = np.mod(theta - np.radians(theta0_deg), 2 * np.pi) / (2 * np.pi) * (geometry.width - 1)
    v = (ro - r) / (ro - ri) * (geometry.height - 1)
    X = np.where(inside, geometry.X_of_column(u), np.nan)
    Y = np.where(inside, geometry.Y_of_row(v), np.nan)
    luts = _masks_and_luts(
        cameras, R_cam_level, affines, X, Y, geometry, image_sizes, max_theta_deg
    )
    # feathering weights live on the strip: sample them at the output's strip positions
    if strip_weights is None:
        Xs, Ys = geometry.grid()
        strip_luts = _masks_and_luts(
            cameras, R_cam_level, affines, Xs, Ys, geometry, image_sizes, max_theta_deg
        )
        Ws = feather_weights(
            np.stack([lut.valid for lut in strip_luts]), wrap=True, feather=feather
        )
    else:
        Ws = np.asarray(strip_weights, dtype=np.float64)
        if Ws.shape != (len(cameras), geometry.height, geometry.width):
            raise ValueError(
                f"expected `strip_weights` of shape {(len(cameras), *geometry.size[::-1])}, "
                f"got {Ws.shape}"
            )
    Wc = []
    for k, lut in enumerate(luts):
        wk, ok = bilinear_sample(Ws[k], np.where(inside, u, np.nan), np.where(inside, v, np.nan))
        Wc.append(np.where(ok & lut.valid, wk, 0.0))
    Wc_arr = np.stack(Wc)
    total = Wc_arr.sum(axis=0)
    with np.errstate(invalid="ignore", divide="ignore"):
        Wc_arr = np.where(total > 0, Wc_arr / np.where(total > 0, total, 1.0), 0.0)
    return SurroundView(tuple(luts), Wc_arr.astype(np.float32))


class OpenCVChain:
    """The same surround view as a chain of OpenCV calls, frame by frame (for comparison).

    Per frame and camera: ``cv2.remap`` onto the camera's cylinder image, ``cv2.warpAffine``
    into the strip (twice for the camera that straddles the strip's ends), the feathering
    weights by ``cv2.multiply`` and ``cv2.add``; then ``cv2.warpPolar`` (inverse map) wraps the
    strip into the circular view. It is how the chain reads before its lookup tables are
    composed; :class:`SurroundView` does the same work in one remap per camera.

    Parameters
    ----------
    cameras, R_cam_level, affines, geometry
        As for :func:`build_strip_view`; ``affines`` are the cameras' cylinder -> strip maps.
    size : (width, height)
        The circular view (square).
    r_inner : float
        Radius of the strip's bottom row (the top row lies on the inscribed circle). Unlike
        :func:`build_circular_view`, ``warpPolar`` has no inner radius: the strip is padded
        with black rows down to the centre.
    image_sizes, max_theta_deg, feather
        As for :func:`build_strip_view`.
    strip_weights : (K, H, W) array_like, keyword-only, optional
        The strip's blending weights (:attr:`SurroundView.weights` of the same chain's
        :func:`build_strip_view`), to reuse them.
    half_width_deg : float, keyword-only
        Each camera's cylinder image covers this many degrees of azimuth either side of its
        forward direction.
    """

    def __init__(
        self,
        cameras: Sequence[Any],
        R_cam_level: Sequence[ArrayLike],
        affines: Sequence[ArrayLike],
        geometry: StripGeometry,
        *,
        size: tuple[int, int] = (800, 800),
        r_inner: float = 80.0,
        image_sizes: Sequence[tuple[int, int] | None] | None = None,
        max_theta_deg: float | None = None,
        feather: bool = True,
        strip_weights: NDArray[np.floating[Any]] | None = None,
        half_width_deg: float = 180.0,
    ) -> None:
        from labkit.imaging.cylinder import cylinder_map

        n = _check_chain(cameras, R_cam_level, affines)
        self.geometry = geometry
        self.size = check_image_size(size, name="size")
        W, H = geometry.size
        sizes = list(image_sizes) if image_sizes is not None else [None] * n
        if strip_weights is None:
            strip_weights = build_strip_view(
                cameras,
                R_cam_level,
                affines,
                geometry,
                image_sizes=image_sizes,
                max_theta_deg=max_theta_deg,
                feather=feather,
            ).weights
        self.weights = [np.asarray(w, dtype=np.float32) for w in strip_weights]
        self.weights3 = [np.repeat(w[..., None], 3, axis=2) for w in self.weights]
        # each camera's own cylinder image: +-half_width_deg of azimuth, the strip's rows
        half_rad = np.radians(check_positive(half_width_deg, name="half_width_deg"))
        half = int(np.ceil(half_rad * geometry.f))
        self._cyl = []
        self._warps = []
        dy = (geometry.y_bottom - geometry.y_top) / (H - 1)
        for k in range(n):
            cw = 2 * half + 1
            centre = (half, -geometry.y_top / dy)
            lut = cylinder_map(
                cameras[k],
                (cw, H),
                geometry.f,
                R_cam_level=R_cam_level[k],
                centre=centre,
                image_size=sizes[k],
                max_theta_deg=max_theta_deg,
            )
            if dy != 1.0:  # rows of the strip are dy cylinder pixels apart
                from labkit.imaging.cylinder import directions_from_cylinder, pixel_grid

                q = pixel_grid((cw, H), centre) * [1.0, dy]
                v = directions_from_cylinder(q, geometry.f)
                v = transform_rows(v, np.asarray(R_cam_level[k], dtype=float))
                p = cameras[k].project(v, invalid="nan")
                lut = Lut(p[:, 0].reshape(H, cw), p[:, 1].reshape(H, cw), source_size=sizes[k])
            self._cyl.append(lut.to_opencv())
            # cylinder pixel (j, i) -> cylinder (x, y) -> strip (X, Y) -> strip pixel (u, v)
            C = np.array([[1.0, 0.0, -half], [0.0, dy, geometry.y_top], [0.0, 0.0, 1.0]])
            A = np.vstack([np.asarray(affines[k], dtype=float).reshape(2, 3), [0, 0, 1]])
            sx = (W - 1) / geometry.period
            S = np.array(
                [
                    [sx, 0.0, geometry.period / 2 * sx],
                    [0.0, 1.0 / dy, -geometry.y_top / dy],
                    [0, 0, 1],
                ]
            )
            M = S @ A @ C
            shifts = [0.0]
            cols = M[0, 0] * np.array([0, cw - 1]) + M[0, 2]
            if cols.min() < 0:
                shifts.append(W - 1.0)
            if cols.max() > W - 1:
                shifts.append(-(W - 1.0))
            self._warps.append(
                [(M[:2] + [[0, 0, s], [0, 0, 0]]).astype(np.float64) for s in shifts]
            )
        # warpPolar's layout: rows = angle (one turn), columns = radius (0 at the centre)
        self.r_outer = min(self.size) / 2 - 0.5
        self.r_inner = float(r_inner)
        self._pad = int(round(self.r_inner / (self.r_outer - self.r_inner) * (H - 1)))
        self._n = n
        self._W, self._H = W, H

    def render(self, images: Sequence[ArrayLike]) -> NDArray[np.uint8]:
        """Compose one circular-view frame from the cameras' frames (8-bit RGB)."""
        import cv2

        W, H = self._W, self._H
        acc: Any = np.zeros((H, W, 3), dtype=np.float32)
        for img, (m1, m2), warps, w3 in zip(
            images, self._cyl, self._warps, self.weights3, strict=True
        ):
            cyl = cv2.remap(
                np.asarray(img), m1, m2, cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT
            )
            layer: Any = np.zeros((H, W, 3), dtype=np.float32)
            for M in warps:
                part = cv2.warpAffine(
                    cyl, M, (W, H), flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT
                )
                layer = cv2.max(layer, part.astype(np.float32))
            acc = cv2.add(acc, cv2.multiply(layer, w3))
        strip = np.clip(acc + 0.5, 0, 255).astype(np.uint8)
        # strip (rows: outer -> inner radius, columns: angle) -> polar layout
        polar = np.ascontiguousarray(strip[::-1].transpose(1, 0, 2)[: W - 1])
        if self._pad:
            polar = cv2.copyMakeBorder(polar, 0, 0, self._pad, 0, cv2.BORDER_CONSTANT, value=0)
        c = ((self.size[0] - 1) / 2, (self.size[1] - 1) / 2)
        r_max = self.r_outer * polar.shape[1] / (polar.shape[1] - 1)
        # theta0 = 90 deg: the strip's first column straight down
        polar = np.roll(polar, int(round(polar.shape[0] / 4)), axis=0)
        flags = cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP | cv2.WARP_FILL_OUTLIERS
        return np.asarray(cv2.warpPolar(polar, self.size, c, r_max, flags), dtype=np.uint8)
