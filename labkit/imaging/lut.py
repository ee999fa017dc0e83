r"""Lookup tables: for every output pixel, the source pixel to sample.

A :class:`Lut` holds two ``(H, W)`` float64 arrays ``map_x``, ``map_y``: output pixel
``(row i, column j)`` takes its value from the source image at ``(map_x[i, j], map_y[i, j])``
(pixel ``(0, 0)`` is the centre of the top-left pixel), the layout of ``cv2.remap``. A NaN
marks an output pixel with no source (outside the lens' field of view, outside the ring of a
circular view...). A source position is usable when it lies inside the hull of the pixel
centres, ``0 <= x <= w - 1`` and ``0 <= y <= h - 1``; the same rule as
``scipy.ndimage.map_coordinates(..., mode="constant")``.

Lookup tables chain: the strip of a surround view samples each camera's cylinder image,
which samples the fisheye image; the circular view samples the strip.
:func:`compose_luts` turns the chain into one table per camera, computed once (offline), so
that the online stage is a single ``cv2.remap`` per camera (Yebes et al., 2011, sec. III.B
and IV.B: "the LUTs that transform every image into the final panoramic representation").

- :func:`compose_luts` ``outer`` then ``inner``: ``inner`` sampled bilinearly at ``outer``'s
  positions;
- :func:`remap_bilinear` the float64 reference (numpy), equal to
  ``scipy.ndimage.map_coordinates(order=1)`` to rounding;
- :func:`remap` the fast path through ``cv2.remap`` (OpenCV quantises the bilinear weights
  to 1/32 pixel, so 8-bit results differ from the reference by about one grey level).

Examples
--------
>>> shift = Lut(*np.meshgrid(np.arange(4.0) + 0.5, np.arange(2.0)), source_size=(4, 2))
>>> image = np.array([[0.0, 10.0, 20.0, 30.0], [40.0, 50.0, 60.0, 70.0]])
>>> remap_bilinear(image, shift)
array([[ 5., 15., 25.,  0.],
       [45., 55., 65.,  0.]])
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from labkit._validate import as_float_array, check_image_size

__all__ = ["Lut", "OUTSIDE", "compose_luts", "remap", "remap_bilinear", "bilinear_sample"]

#: Source coordinate written for "no source" in maps handed to OpenCV (far outside any image,
#: so ``cv2.remap`` returns the border value; representable by ``cv2.convertMaps``' int16).
OUTSIDE = -1000.0


def _check_map(a: ArrayLike, name: str) -> NDArray[np.float64]:
    arr = as_float_array(a, name)
    if arr.ndim != 2:
        raise ValueError(f"expected `{name}` with shape (H, W), got {arr.shape}")
    return arr


@dataclass(frozen=True, eq=False, repr=False)
class Lut:
    """A lookup table ``output pixel -> source pixel`` (NaN: no source).

    Parameters
    ----------
    map_x, map_y : (H, W) array_like
        Source column and row of every output pixel (``cv2.remap``'s layout). Copied.
    source_size : (width, height), optional
        Size of the images the table samples. When given, positions outside the hull of the
        source's pixel centres become NaN, so :attr:`valid` says which output pixels have a
        source.

    Examples
    --------
    >>> lut = Lut([[0.0, 5.0]], [[0.0, 0.0]], source_size=(4, 3))
    >>> lut.size, lut.valid.tolist()
    ((2, 1), [[True, False]])
    """

    map_x: NDArray[np.float64]
    map_y: NDArray[np.float64]
    source_size: tuple[int, int] | None = None

    def __post_init__(self) -> None:
        mx = _check_map(self.map_x, "map_x")
        my = _check_map(self.map_y, "map_y")
        if mx.shape != my.shape:
            raise ValueError(
                f"`map_x` and `map_y` must have the same shape, got {mx.shape} and {my.shape}"
            )
        bad = ~(np.isfinite(mx) & np.isfinite(my))
        if self.source_size is not None:
            w, h = check_image_size(self.source_size)
            object.__setattr__(self, "source_size", (w, h))
            with np.errstate(invalid="ignore"):
                bad |= ~((mx >= 0) & (mx <= w - 1) & (my >= 0) & (my <= h - 1))
        mx[bad] = np.nan
        my[bad] = np.nan
        mx.setflags(write=False)
        my.setflags(write=False)
        object.__setattr__(self, "map_x", mx)
        object.__setattr__(self, "map_y", my)

    @classmethod
    def from_opencv(cls, map_x: ArrayLike, map_y: ArrayLike, source_size: tuple[int, int]) -> Lut:
        """Build from ``cv2.remap``-style maps where "no source" is any position outside.

        Examples
        --------
        >>> Lut.from_opencv([[-1.0, 2.0]], [[-1.0, 1.0]], (3, 3)).valid.tolist()
        [[False, True]]
        """
        return cls(np.asarray(map_x, float), np.asarray(map_y, float), source_size=source_size)

    @property
    def shape(self) -> tuple[int, int]:
        """``(H, W)`` of the output."""
        return (int(self.map_x.shape[0]), int(self.map_x.shape[1]))

    @property
    def size(self) -> tuple[int, int]:
        """``(width, height)`` of the output (OpenCV's order)."""
        return (int(self.map_x.shape[1]), int(self.map_x.shape[0]))

    @property
    def valid(self) -> NDArray[np.bool_]:
        """``(H, W)`` bool: output pixels that have a source."""
        return np.isfinite(self.map_x)

    def to_opencv(self, *, fixed_point: bool = False) -> tuple[NDArray[Any], NDArray[Any]]:
        """Return maps for ``cv2.remap``: float32 with "no source" at :data:`OUTSIDE`.

        Parameters
        ----------
        fixed_point : bool, keyword-only
            Convert with ``cv2.convertMaps`` to OpenCV's fixed-point ``CV_16SC2`` form
            (an int16 position and a 1/32-pixel fraction index): the fastest form for
            repeated remapping of 8-bit images, with the same result as the float maps.

        Examples
        --------
        >>> m1, m2 = Lut([[0.5, np.nan]], [[0.0, 0.0]]).to_opencv()
        >>> m1.dtype.name, m1.tolist()
        ('float32', [[0.5, -1000.0]])
        """
        mx = np.where(self.valid, self.map_x, OUTSIDE).astype(np.float32)
        my = np.where(self.valid, self.map_y, OUTSIDE).astype(np.float32)
        if not fixed_point:
            return mx, my
        import cv2

        m1, m2 = cv2.convertMaps(mx, my, cv2.CV_16SC2)
        return m1, m2

    def __repr__(self) -> str:
        frac = float(self.valid.mean()) if self.valid.size else 0.0
        return f"Lut(size={self.size}, source_size={self.source_size}, valid={100 * frac:.1f}%)"


def bilinear_sample(
    values: ArrayLike, x: ArrayLike, y: ArrayLike
) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
    r"""Sample an ``(h, w)`` or ``(h, w, c)`` array bilinearly at positions ``(x, y)``.

    Parameters
    ----------
    values : (h, w) or (h, w, c) array_like
        The sampled raster. NaN entries are "no value": a sample that gives one of them a
        non-zero weight has no value either.
    x, y : array_like, same shape
        Column and row positions (pixel centres at integers).

    Returns
    -------
    samples : ndarray of float64, shape ``x.shape`` (+ ``(c,)``)
        Interpolated values; 0 where there is none.
    ok : ndarray of bool, shape ``x.shape``
        Whether the sample has a value: ``(x, y)`` finite, inside
        ``[0, w - 1] x [0, h - 1]``, and no NaN among the weighted neighbours.

    Notes
    -----
    With :math:`x_0 = \lfloor x \rfloor`, :math:`a = x - x_0` (and the same in y),
    :math:`v = (1-a)(1-b) v_{00} + a(1-b) v_{01} + (1-a) b\, v_{10} + a b\, v_{11}`.

    Examples
    --------
    >>> v, ok = bilinear_sample([[0.0, 1.0], [2.0, 3.0]], [0.5, 1.0, 2.0], [0.5, 1.0, 0.0])
    >>> v.tolist(), ok.tolist()
    ([1.5, 3.0, 0.0], [True, True, False])
    """
    V = as_float_array(values, "values")
    if V.ndim not in (2, 3):
        raise ValueError(f"expected `values` with shape (h, w) or (h, w, c), got {V.shape}")
    xs = as_float_array(x, "x")
    ys = as_float_array(y, "y")
    if xs.shape != ys.shape:
        raise ValueError(f"`x` and `y` must have the same shape, got {xs.shape} and {ys.shape}")
    h, w = V.shape[:2]
    with np.errstate(invalid="ignore"):
        ok = np.isfinite(xs) & np.isfinite(ys) & (xs >= 0) & (xs <= w - 1) & (ys >= 0)
        ok &= ys <= h - 1
    xc = np.where(ok, xs, 0.0)
    yc = np.where(ok, ys, 0.0)
    x0 = np.minimum(np.floor(xc).astype(np.intp), w - 1)
    y0 = np.minimum(np.floor(yc).astype(np.intp), h - 1)
    a = xc - x0
    b = yc - y0
    x1 = np.minimum(x0 + 1, w - 1)
    y1 = np.minimum(y0 + 1, h - 1)
    out = np.zeros(xs.shape + V.shape[2:])
    for yy, xx, wgt in (
        (y0, x0, (1 - a) * (1 - b)),
        (y0, x1, a * (1 - b)),
        (y1, x0, (1 - a) * b),
        (y1, x1, a * b),
    ):
        v = V[yy, xx]
        used = wgt > 0
        finite = np.isfinite(v) if V.ndim == 2 else np.all(np.isfinite(v), axis=-1)
        ok &= ~used | finite
        wv = np.where(used, wgt, 0.0)
        vv = np.where(np.isfinite(v), v, 0.0)
        out += (wv[..., None] * vv) if V.ndim == 3 else wv * vv
    out[~ok] = 0.0
    return out, ok


def compose_luts(outer: Lut, inner: Lut) -> Lut:
    r"""Chain two lookup tables: ``outer`` samples ``inner``'s output, ``inner`` its source.

    The result maps ``outer``'s output pixels straight to ``inner``'s source:
    :math:`m(p) = m_{inner}(m_{outer}(p))`, with ``inner``'s maps interpolated bilinearly
    at ``outer``'s (fractional) positions.

    Parameters
    ----------
    outer : Lut
        Output pixel -> position in ``inner``'s output raster.
    inner : Lut
        ``inner``'s output pixel -> source pixel.

    Returns
    -------
    Lut
        Of ``outer``'s size, with ``inner``'s ``source_size``. An output pixel has no source
        when ``outer`` gives none, when its position leaves ``inner``'s raster, or when one
        of the inner pixels weighted in the interpolation has none.

    Notes
    -----
    Interpolating the maps instead of the images is exact where ``inner`` is affine and
    accurate to second order elsewhere (the error is about a quarter of the maps' second
    derivative times the squared pixel fraction); the composed table is computed once.

    Examples
    --------
    >>> inner = Lut(*np.meshgrid(2.0 * np.arange(3.0), np.arange(2.0)))   # x -> 2 x
    >>> outer = Lut([[0.5, 1.25, 3.0]], [[0.0, 1.0, 0.0]])
    >>> compose_luts(outer, inner).map_x
    array([[1. , 2.5, nan]])
    """
    if not isinstance(outer, Lut) or not isinstance(inner, Lut):
        raise TypeError(
            f"expected two Lut objects, got {type(outer).__name__} and {type(inner).__name__}"
        )
    stacked = np.stack([inner.map_x, inner.map_y], axis=-1)
    v, ok = bilinear_sample(stacked, outer.map_x, outer.map_y)
    mx = np.where(ok, v[..., 0], np.nan)
    my = np.where(ok, v[..., 1], np.nan)
    return Lut(mx, my, source_size=inner.source_size)


def _check_image(image: ArrayLike) -> NDArray[Any]:
    img = np.asarray(image)
    if img.ndim not in (2, 3) or img.dtype.kind not in "uif":
        raise ValueError(
            f"expected an image of shape (h, w) or (h, w, c) with numbers, got {img.shape} "
            f"{img.dtype}"
        )
    return img


def remap_bilinear(image: ArrayLike, lut: Lut, *, fill: float = 0.0) -> NDArray[np.float64]:
    """Resample ``image`` through ``lut`` by bilinear interpolation in float64 (numpy).

    The reference for :func:`remap`: equal to ``scipy.ndimage.map_coordinates(image,
    [map_y, map_x], order=1, mode="constant", cval=fill)`` to rounding.

    Parameters
    ----------
    image : (h, w) or (h, w, c) array_like
    lut : Lut
    fill : float, keyword-only
        Value of output pixels without a source.

    Returns
    -------
    (H, W) or (H, W, c) ndarray of float64

    Examples
    --------
    >>> remap_bilinear([[0.0, 2.0]], Lut([[0.25, 2.0]], [[0.0, 0.0]]), fill=-1.0)
    array([[ 0.5, -1. ]])
    """
    if not isinstance(lut, Lut):
        raise TypeError(f"expected `lut` to be a Lut, got {type(lut).__name__}")
    img = _check_image(image).astype(np.float64)
    out, ok = bilinear_sample(img, lut.map_x, lut.map_y)
    out[~ok] = fill
    return out


def remap(
    image: ArrayLike,
    lut: Lut | tuple[NDArray[Any], NDArray[Any]],
    *,
    fill: float = 0.0,
    interpolation: str = "linear",
) -> NDArray[Any]:
    """Resample ``image`` through ``lut`` with ``cv2.remap`` (fast; keeps the dtype).

    Parameters
    ----------
    image : (h, w) or (h, w, c) array_like
        8-bit, 16-bit or float32 images (OpenCV's types).
    lut : Lut or (map1, map2)
        A :class:`Lut`, or maps already prepared by :meth:`Lut.to_opencv` (prepare them
        once when the same table is applied to many frames).
    fill : float, keyword-only
        Border value for output pixels without a source.
    interpolation : {'linear', 'nearest', 'cubic'}, keyword-only

    Returns
    -------
    ndarray
        Of the table's size, with the image's channels and dtype.

    Examples
    --------
    >>> out = remap(np.array([[0, 100]], np.uint8), Lut([[0.5, 7.0]], [[0.0, 0.0]]))
    >>> out.tolist()
    [[50, 0]]
    """
    import cv2

    flags = {"linear": cv2.INTER_LINEAR, "nearest": cv2.INTER_NEAREST, "cubic": cv2.INTER_CUBIC}
    if interpolation not in flags:
        raise ValueError(f"expected `interpolation` in {sorted(flags)}, got {interpolation!r}")
    img = _check_image(image)
    if img.dtype == np.float64:
        img = img.astype(np.float32)
    m1, m2 = lut.to_opencv() if isinstance(lut, Lut) else lut
    return cv2.remap(
        img,
        m1,
        m2,
        flags[interpolation],
        borderMode=cv2.BORDER_CONSTANT,
        borderValue=(fill, fill, fill, fill),
    )
