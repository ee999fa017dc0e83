"""Rendered images of a chessboard through any labkit camera model, with the true corners.

Two renderers with the same geometry (every pixel's ray meets the board plane):

- :func:`render_board_image` anti-aliases the edges adaptively (n-rooks supersampling of
  the pixels an edge crosses): the reference renderer, corners detected to ~0.05 px;
- :class:`RayCache` + :func:`checker_albedo` keep every sub-pixel's ray of a camera, so a
  frame is one matrix product (live previews, the virtual capture camera and the laser
  scanner's stripe images, :mod:`labkit.synthetic.laser`).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from labkit._validate import check_image_size, check_pattern_size, check_positive, check_rng
from labkit.geometry import RigidTransform
from labkit.synthetic.boards import make_chessboard
from labkit.synthetic.cameras import camera_image_size

__all__ = [
    "BLACK",
    "WHITE",
    "BACKGROUND",
    "render_board_image",
    "RayCache",
    "checker_albedo",
    "render_board_raycast",
    "clear_ray_cache",
    "project_nan",
]

#: Grey levels of the rendered board (0..1 before the 8-bit conversion).
BLACK, WHITE, BACKGROUND = 0.08, 0.92, 0.45


def project_nan(camera: Any, p_cam: NDArray[np.float64]) -> NDArray[np.float64]:
    """``camera.project(p_cam, invalid="nan")``: NaN rows for points without an image."""
    return np.asarray(camera.project(p_cam, invalid="nan"))


def _cell(
    X: NDArray[Any], Y: NDArray[Any], cols: int, rows: int, s: float, border: float
) -> NDArray[np.int32]:
    """Label the board region at board coordinates (X, Y).

    -2 background, -1 quiet zone, otherwise the square's index ``iy * (cols + 1) + ix``
    (``ix, iy`` from 0 at the top left).
    """
    u = np.floor(X * (1.0 / s)) + 1.0
    v = np.floor(Y * (1.0 / s)) + 1.0
    on_board = (u >= 0) & (u <= cols) & (v >= 0) & (v <= rows)
    quiet = (
        (X >= -s - border)
        & (X <= cols * s + border)
        & (Y >= -s - border)
        & (Y <= rows * s + border)
    )
    label = np.where(quiet, -1, -2).astype(np.int32)
    label[on_board] = (v[on_board] * (cols + 1) + u[on_board]).astype(np.int32)
    return label


def _grey(label: NDArray[np.int32], cols: int) -> NDArray[np.float32]:
    """Grey level of a region label (squares alternate; the top-left one is black)."""
    ix = label % (cols + 1)
    iy = label // (cols + 1)
    val = np.where(label == -2, np.float32(BACKGROUND), np.float32(WHITE)).astype(np.float32)
    black = (label >= 0) & (((ix + iy) % 2) == 0)
    val[black] = BLACK
    return val


def _sample_offsets(n: int) -> list[tuple[float, float]]:
    """Return ``n * n`` sub-pixel sample positions in [0, 1)^2.

    One per cell of an n x n grid, and all ``n * n`` x (and y) values distinct ("n-rooks"),
    so an edge parallel to a pixel axis is resolved to 1 / n^2 of a pixel rather than 1 / n.
    """
    return [
        ((i * n + j + 0.5) / (n * n), (j * n + i + 0.5) / (n * n))
        for i in range(n)
        for j in range(n)
    ]


_RAY_CACHE: dict[Any, NDArray[np.float64]] = {}
_RAY_CACHE_SIZE = 4


def clear_ray_cache() -> None:
    """Forget the cached pixel-corner rays of :func:`render_board_image` (e.g. to time it cold).

    Examples
    --------
    >>> clear_ray_cache()
    """
    _RAY_CACHE.clear()


def _corner_rays(camera: Any, w: int, h: int) -> NDArray[np.float64]:
    """Return unit rays through the (h + 1) x (w + 1) pixel corners, cached per camera.

    Models are frozen (hashable) dataclasses, so a camera rendered many times (the usual
    case: one camera, many poses) is unprojected once; iterative undistortion dominates
    the cost of a render otherwise.
    """
    try:
        key = (camera, w, h)
        cached = _RAY_CACHE.get(key)
    except TypeError:  # an unhashable model: no cache
        key, cached = None, None
    if cached is not None:
        return cached
    gu, gv = np.meshgrid(np.arange(w + 1) - 0.5, np.arange(h + 1) - 0.5)
    rays = camera.unproject(np.column_stack([gu.ravel(), gv.ravel()]), invalid="nan")
    if key is not None:
        rays.setflags(write=False)
        if len(_RAY_CACHE) >= _RAY_CACHE_SIZE:
            _RAY_CACHE.pop(next(iter(_RAY_CACHE)))
        _RAY_CACHE[key] = rays
    return rays


def _board_coords(
    camera: Any, T: RigidTransform, w: int, h: int, s: float
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.bool_]]:
    """Board (X, Y) at the (h + 1, w + 1) pixel-corner grid, and where rays miss the board."""
    rays = _corner_rays(camera, w, h)
    R, t = T.R, T.t
    n = R[:, 2]
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        lam = float(n @ t) / (rays @ n)
        hit = np.isfinite(lam) & (lam > 0)
        # board coordinates R^T (lam v - t): X = lam (v . r1) - t . r1, Y likewise with r2
        X = lam * (rays @ R[:, 0]) - float(t @ R[:, 0])
        Y = lam * (rays @ R[:, 1]) - float(t @ R[:, 1])
    far = 1e6 * s  # misses: far off the board
    X[~hit] = far
    Y[~hit] = far
    return X.reshape(h + 1, w + 1), Y.reshape(h + 1, w + 1), ~hit.reshape(h + 1, w + 1)


def render_board_image(
    camera: Any,
    T_cam_board: RigidTransform,
    pattern_size: Any = (9, 6),
    square_size: float = 1.0,
    *,
    image_size: Any = None,
    supersample: int = 4,
    border_squares: float = 1.0,
    blur_px: float = 0.0,
    noise_std: float = 0.0,
    vignetting: float = 0.0,
    rng: np.random.Generator | int | None = None,
) -> tuple[NDArray[np.uint8], NDArray[np.float64]]:
    r"""Render an anti-aliased chessboard seen through any labkit camera model.

    Parameters
    ----------
    camera : labkit camera model
        :class:`~labkit.models.PinholeCamera` (with or without distortion) or a fisheye model.
    T_cam_board : RigidTransform
        Board pose; the board is :func:`make_chessboard(pattern_size, square_size)
        <make_chessboard>` with one more row/column of squares on every side.
    pattern_size : (columns, rows) or str
        Inner corners, like OpenCV.
    square_size : float
    image_size : (width, height), keyword-only
        Defaults to ``camera.image_size``.
    supersample : int, keyword-only
        ``supersample x supersample`` samples per pixel are averaged (1 = aliased).
    border_squares : float, keyword-only
        Width of the white quiet zone around the board, in squares (detectors need it).
    blur_px : float, keyword-only
        Standard deviation (pixels) of a Gaussian blur, as from defocus.
    noise_std : float, keyword-only
        Standard deviation of Gaussian noise in 8-bit grey levels (needs ``rng``).
    vignetting : float, keyword-only
        Relative darkening at the image corners, ``I *= 1 - vignetting (r / r_corner)^2``.
    rng : numpy.random.Generator or int, keyword-only
        Required when ``noise_std > 0``.

    Returns
    -------
    image : (H, W) ndarray of uint8
        Black squares ~20, white ~235, background ~115 grey levels.
    corners : (columns * rows, 2) ndarray of float64
        True inner-corner pixels from the model's projection, OpenCV order.

    Notes
    -----
    Inverse mapping: every pixel corner of the ``(W + 1) x (H + 1)`` grid is unprojected to a
    ray :math:`v` and intersected with the board plane :math:`n \cdot p = n \cdot t`
    (:math:`n = R e_3`), :math:`\lambda = (n \cdot t) / (n \cdot v)`, board coordinates
    :math:`R^T(\lambda v - t)`. A pixel whose four corners fall in the same square is
    uniform. The others (on an edge) are supersampled: ``supersample**2`` samples, one per
    cell of a regular grid but with all x (and y) offsets distinct (n-rooks), interpolate the
    board coordinates bilinearly inside the pixel (the map is smooth, so the error is second
    order in the pixel size), the checker pattern is evaluated and the samples averaged.
    Pixel (0, 0) is the centre of the top-left pixel, so pixel ``(u, v)`` covers
    ``[u - 1/2, u + 1/2]``. With the default ``supersample=4``, corners detected by
    :func:`labkit.targets.detect_board` match the true ones to about 0.05 px RMS (see
    ``benchmarks/bench_targets.py``).
    Rays that miss the plane (behind the camera, outside a fisheye's image circle or
    distortion's invertible range) show the background.

    Examples
    --------
    >>> from labkit.synthetic import make_camera
    >>> cam = make_camera()
    >>> T = RigidTransform(np.eye(3), [-100.0, -60.0, 500.0])
    >>> img, corners = render_board_image(cam, T, (9, 6), 25.0)
    >>> img.shape, img.dtype, corners.shape
    ((480, 640), dtype('uint8'), (54, 2))
    """
    cols, rows = check_pattern_size(pattern_size)
    s = check_positive(square_size, name="square_size")
    w, h = camera_image_size(camera, image_size)
    if (
        isinstance(supersample, bool)
        or not isinstance(supersample, (int, np.integer))
        or not (1 <= supersample <= 16)
    ):
        raise ValueError(f"expected `supersample` as an int in 1..16, got {supersample!r}")
    if not isinstance(T_cam_board, RigidTransform):
        raise TypeError(
            f"expected `T_cam_board` to be a labkit.geometry.RigidTransform, got "
            f"{type(T_cam_board).__name__}"
        )
    border = check_positive(border_squares, name="border_squares", allow_zero=True) * s
    blur = check_positive(blur_px, name="blur_px", allow_zero=True)
    noise = check_positive(noise_std, name="noise_std", allow_zero=True)
    vig = check_positive(vignetting, name="vignetting", allow_zero=True)
    if vig >= 1:
        raise ValueError(f"expected `vignetting` in [0, 1), got {vig}")
    gen = None
    if noise > 0:
        if rng is None:
            raise ValueError("`noise_std` > 0 needs `rng`, e.g. rng=np.random.default_rng(0)")
        gen = check_rng(rng)
    img = _board_levels(camera, T_cam_board, w, h, cols, rows, s, border, int(supersample))
    image = _finish_image(img, camera, blur, vig, noise, gen)
    corners = project_nan(camera, T_cam_board.apply(make_chessboard((cols, rows), s)))
    return image, np.asarray(corners, dtype=np.float64)


def _board_levels(
    camera: Any,
    T: RigidTransform,
    w: int,
    h: int,
    cols: int,
    rows: int,
    s: float,
    border: float,
    supersample: int,
) -> NDArray[np.float32]:
    """Grey levels 0..1 of every pixel, the pixels an edge crosses supersampled."""
    X, Y, miss = _board_coords(camera, T, w, h, s)
    label = _cell(X, Y, cols, rows, s, border)
    # a pixel whose four corners lie in one region is uniform; only the others (edges)
    # are supersampled (unless squares are so small that one could hide inside a pixel)
    l00, l10, l01, l11 = label[:-1, :-1], label[:-1, 1:], label[1:, :-1], label[1:, 1:]
    mixed = (l00 != l10) | (l00 != l01) | (l00 != l11)
    anymiss = miss[:-1, :-1] | miss[:-1, 1:] | miss[1:, :-1] | miss[1:, 1:]
    q_grid = project_nan(camera, T.apply(make_chessboard((2, 2), s)))
    side = np.linalg.norm(q_grid[[1, 2, 3]] - q_grid[[0, 0, 1]], axis=1)
    if not np.all(np.isfinite(side)) or side.min() < 3.0:
        mixed[:] = True
    img = _grey(l00, cols)
    iv, iu = np.nonzero(mixed & ~anymiss)
    if iv.size:
        X00, X10, X01, X11 = X[iv, iu], X[iv, iu + 1], X[iv + 1, iu], X[iv + 1, iu + 1]
        Y00, Y10, Y01, Y11 = Y[iv, iu], Y[iv, iu + 1], Y[iv + 1, iu], Y[iv + 1, iu + 1]
        acc = np.zeros(iv.size, dtype=np.float32)
        dXu, dXv, dXuv = X10 - X00, X01 - X00, X11 - X10 - X01 + X00
        dYu, dYv, dYuv = Y10 - Y00, Y01 - Y00, Y11 - Y10 - Y01 + Y00
        for a, b in _sample_offsets(supersample):
            Xs = X00 + a * dXu + b * dXv + (a * b) * dXuv
            Ys = Y00 + a * dYu + b * dYv + (a * b) * dYuv
            acc += _grey(_cell(Xs, Ys, cols, rows, s, border), cols)
        img[iv, iu] = acc / np.float32(supersample * supersample)
    # pixels touching a missed ray: background (no interpolation across the horizon)
    img[anymiss] = BACKGROUND
    return img


def _finish_image(
    img: NDArray[np.float32],
    camera: Any,
    blur: float,
    vig: float,
    noise: float,
    gen: np.random.Generator | None,
) -> NDArray[np.uint8]:
    """Blur, vignetting, 8-bit conversion and noise."""
    from scipy import ndimage  # local: keep `import labkit.synthetic` light

    h, w = img.shape
    if blur > 0:
        img = ndimage.gaussian_filter(img, blur, mode="nearest")
    if vig > 0:
        cx = getattr(camera, "cx", (w - 1) / 2.0)
        cy = getattr(camera, "cy", (h - 1) / 2.0)
        yy, xx = np.mgrid[0:h, 0:w]
        r2 = (xx - cx) ** 2 + (yy - cy) ** 2
        img = img * (1.0 - vig * r2 / r2.max()).astype(np.float32)
    img = img * 255.0
    if gen is not None:
        img = img + gen.normal(0.0, noise, img.shape).astype(np.float32)
    return np.clip(np.rint(img), 0, 255).astype(np.uint8)


class RayCache:
    """Unit rays of every (sub)pixel of a camera, computed once.

    ``rays`` has shape ``(H * ss, W * ss, 3)``; sub-sample ``(i, j)`` of pixel ``(u, v)`` sits
    at ``(u + (j + 0.5)/ss - 0.5, v + (i + 0.5)/ss - 0.5)`` (pixel centres at integers).
    Pixels the model cannot unproject (outside a fisheye's image circle) are NaN.

    Examples
    --------
    >>> from labkit.synthetic import make_camera
    >>> rc = RayCache(make_camera(image_size=(64, 48)), (64, 48), supersample=2)
    >>> rc.rays.shape
    (96, 128, 3)
    """

    def __init__(self, camera: Any, image_size: tuple[int, int], supersample: int = 2) -> None:
        w, h = check_image_size(image_size)
        ss = int(supersample)
        if ss < 1:
            raise ValueError(f"expected `supersample` >= 1, got {supersample!r}")
        off = (np.arange(ss) + 0.5) / ss - 0.5
        u = (np.arange(w)[:, None] + off[None, :]).reshape(-1)
        v = (np.arange(h)[:, None] + off[None, :]).reshape(-1)
        uu, vv = np.meshgrid(u, v)
        q = np.column_stack([uu.ravel(), vv.ravel()])
        rays = camera.unproject(q, invalid="nan")
        self.rays = rays.reshape(h * ss, w * ss, 3).astype(np.float32)
        self.supersample = ss
        self.image_size = (w, h)

    def downsample(self, hi: NDArray[np.float64]) -> NDArray[np.float64]:
        """Average each ``ss x ss`` block of a supersampled image."""
        ss = self.supersample
        if ss == 1:
            return hi
        h, w = hi.shape[0] // ss, hi.shape[1] // ss
        return hi.reshape(h, ss, w, ss).mean(axis=(1, 3))

    def hit_plane(
        self, T_cam_plane: RigidTransform, extra: NDArray[np.float64] | None = None
    ) -> tuple[NDArray[np.float32], NDArray[np.bool_], NDArray[np.float32] | None]:
        """Intersect every ray with the plane ``z = 0`` of ``T_cam_plane``.

        Returns the hit points' ``(x, y)`` in the plane's frame ``(H', W', 2)``, a mask of
        rays that hit it in front of the camera and, if ``extra`` (a unit vector ``m`` in the
        camera frame) is given, ``m . p_cam`` at each hit (e.g. the offset from another plane).

        Notes
        -----
        With ``n = R e_z`` the ray ``v`` meets the plane at ``p = lam v``,
        ``lam = (n . t) / (n . v)``; the plane coordinates are ``x = lam (r_1 . v) - r_1 . t``
        and ``y = lam (r_2 . v) - r_2 . t``. One ``(M, 3) @ (3, 4)`` product does it all.
        """
        R, t = T_cam_plane.R, T_cam_plane.t
        cols = [R[:, 2], R[:, 0], R[:, 1]] + ([] if extra is None else [np.asarray(extra)])
        D = self.rays @ np.column_stack(cols).astype(np.float32)
        with np.errstate(divide="ignore", invalid="ignore"):
            lam = np.float32(R[:, 2] @ t) / D[..., 0]
        hit = np.isfinite(lam) & (lam > 0)
        lam = np.where(hit, lam, np.float32(0.0))
        xy = np.stack(
            [lam * D[..., 1] - np.float32(R[:, 0] @ t), lam * D[..., 2] - np.float32(R[:, 1] @ t)],
            axis=-1,
        )
        offset = None if extra is None else lam * D[..., 3]
        return xy, hit, offset


def checker_albedo(
    xy: NDArray[Any],
    pattern_size: tuple[int, int],
    square_size: float,
    *,
    white: float = 1.0,
    black: float = 0.1,
    background: float = 0.35,
) -> NDArray[np.float32]:
    """Albedo of a chessboard whose inner corners are at ``(i s, j s)``, ``i < cols, j < rows``.

    The squares cover ``[-s, cols s] x [-s, rows s]`` with a white margin of one square.

    Examples
    --------
    >>> checker_albedo(np.array([[-0.5, -0.5], [0.5, -0.5]]), (3, 2), 1.0)
    array([0.1, 1. ], dtype=float32)
    """
    cols, rows = pattern_size
    s = square_size
    x, y = xy[..., 0], xy[..., 1]
    parity = (np.floor(x / s) + np.floor(y / s)) % 2 == 0
    inside_sq = (x >= -s) & (x < cols * s) & (y >= -s) & (y < rows * s)
    inside_board = (x >= -2 * s) & (x < (cols + 1) * s) & (y >= -2 * s) & (y < (rows + 1) * s)
    out = np.full(x.shape, background, dtype=np.float32)
    out[inside_board] = white
    out[inside_sq & parity] = black
    return out


def render_board_raycast(
    rays: RayCache,
    T_cam_board: RigidTransform,
    pattern_size: tuple[int, int],
    square_size: float,
    *,
    blur_px: float = 0.0,
    noise_std: float = 0.0,
    rng: np.random.Generator | None = None,
) -> NDArray[np.uint8]:
    """Fast chessboard frame from cached rays: box-filtered sub-pixels, 8-bit.

    White ~240, black ~33, background (rays that miss the board) ~56 grey levels; optional
    Gaussian blur (``blur_px``, OpenCV) and noise (``noise_std`` grey levels, needs ``rng``).

    Examples
    --------
    >>> from labkit.synthetic import make_camera
    >>> cam = make_camera(image_size=(64, 48), fov_deg=90.0)
    >>> T = RigidTransform(np.eye(3), [-50.0, -25.0, 120.0])
    >>> render_board_raycast(RayCache(cam, (64, 48)), T, (5, 3), 20.0).shape
    (48, 64)
    """
    xy, hit, _ = rays.hit_plane(T_cam_board)
    albedo = np.where(hit, checker_albedo(xy, pattern_size, square_size), 0.2)
    img: NDArray[Any] = rays.downsample(albedo) * 230.0 + 10.0
    if blur_px > 0:
        import cv2

        img = cv2.GaussianBlur(img, (0, 0), blur_px)
    if noise_std > 0:
        if rng is None:
            raise ValueError("noise_std > 0 needs an `rng` (np.random.default_rng(seed))")
        img = img + rng.normal(0.0, noise_std, img.shape)
    return np.clip(np.rint(img), 0, 255).astype(np.uint8)
