r"""Undistort whole images with labkit's own lens model, and score how straight lines are.

:func:`undistort_maps` builds, for every pixel ``(u, v)`` of the *output* (undistorted)
image, the position in the *input* (distorted) image to sample::

    x = K'^-1 (u, v, 1)        the ideal normalised point of the output pixel
    x_d = distort(x)           Brown-Conrady, labkit.models.BrownConrady
    (u_s, v_s) = K x_d         where that point was imaged

- the same computation as ``cv2.initUndistortRectifyMap(K, dist, None, K', size, CV_32FC1)``
(with no rectification), but kept in float64; OpenCV stores its maps in float32, so the
two agree to float32 rounding (about 3e-5 px at u = 640) and, computed in double, to 1e-9 px.
:func:`undistort_image` samples the image there with ``cv2.remap``.

:func:`line_straightness` scores the RMS distance of points from their best-fitting
straight line (total least squares), e.g. for each row and column of a chessboard
(:func:`board_lines`): a few px on a strongly distorted image, ~0.1 px after a correct
undistortion (the corner detector's noise).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from labkit._validate import (
    check_image,
    check_image_size,
    check_matrix,
    check_pattern_size,
    check_points,
)
from labkit.diagnostics.checks import check_camera

__all__ = [
    "undistort_maps",
    "undistort_image",
    "undistort_pixels",
    "board_lines",
    "line_straightness",
]


def _new_K(cam: Any, new_K: ArrayLike | None) -> NDArray[np.float64]:
    if new_K is None:
        return cam.K
    K2 = check_matrix(new_K, (3, 3), name="new_K")
    if (
        abs(K2[0, 0]) < 1e-12
        or abs(K2[1, 1]) < 1e-12
        or K2[1, 0] != 0
        or np.any(K2[2] != [0, 0, 1])
    ):
        raise ValueError(
            "expected `new_K` as [[fx, s, cx], [0, fy, cy], [0, 0, 1]] with fx, fy != 0"
        )
    return K2


def undistort_maps(
    camera: Any, *, new_K: ArrayLike | None = None, image_size: tuple[int, int] | None = None
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Return sampling maps ``(map_u, map_v)``, each ``(H, W)`` float64, undistorting an image.

    Parameters
    ----------
    camera : PinholeCamera
        The calibrated camera (with its distortion).
    new_K : (3, 3) array_like, keyword-only
        Intrinsics of the undistorted output image (default: the camera's ``K``).
    image_size : (width, height), keyword-only
        Output size (default: the camera's).

    Returns
    -------
    map_u, map_v : (H, W) ndarray of float64
        Input pixel to sample for each output pixel (pixel (0, 0) = centre of the top-left
        pixel, as in ``cv2.remap``).

    Examples
    --------
    >>> from labkit.models import PinholeCamera, BrownConrady
    >>> cam = PinholeCamera(100.0, 100.0, 1.5, 1.0, distortion=BrownConrady(k1=-0.5),
    ...                     image_size=(4, 3))
    >>> mu, mv = undistort_maps(cam)
    >>> mu.shape, float(mu[1, 1].round(6)), float(mu[0, 0].round(6))
    ((3, 4), 1.000006, 0.000244)
    """
    cam = check_camera(camera)
    size = image_size if image_size is not None else cam.image_size
    if size is None:
        raise ValueError("pass `image_size`: the camera has none")
    w, h = check_image_size(size)
    K2 = _new_K(cam, new_K)
    U, V = np.meshgrid(np.arange(w, dtype=float), np.arange(h, dtype=float))
    y = (V - K2[1, 2]) / K2[1, 1]
    x = (U - K2[0, 2] - K2[0, 1] * y) / K2[0, 0]
    xn = np.column_stack([x.ravel(), y.ravel()])
    if cam.distortion is not None:
        xn = cam.distortion.distort(xn)
    q = cam.pixels_from_normalized(xn)
    return q[:, 0].reshape(h, w), q[:, 1].reshape(h, w)


def undistort_image(
    camera: Any,
    image: ArrayLike,
    *,
    new_K: ArrayLike | None = None,
    interpolation: str = "linear",
    border_value: float = 0.0,
) -> NDArray[Any]:
    """Undistort a whole image with :func:`undistort_maps` and ``cv2.remap``.

    Parameters
    ----------
    camera : PinholeCamera
    image : (H, W) or (H, W, C) ndarray
    new_K : (3, 3) array_like, keyword-only
    interpolation : {"linear", "cubic", "nearest"}, keyword-only
    border_value : float, keyword-only
        Value of output pixels whose source lies outside the image.

    Returns
    -------
    ndarray
        Same shape and dtype as ``image``.

    Examples
    --------
    >>> from labkit.models import PinholeCamera
    >>> img = np.arange(12, dtype=np.uint8).reshape(3, 4)
    >>> cam = PinholeCamera(100.0, 100.0, 1.5, 1.0)
    >>> bool((undistort_image(cam, img) == img).all())
    True
    """
    import cv2

    img = check_image(image)
    modes = {"linear": cv2.INTER_LINEAR, "cubic": cv2.INTER_CUBIC, "nearest": cv2.INTER_NEAREST}
    if interpolation not in modes:
        raise ValueError(f"expected `interpolation` in {tuple(modes)}, got {interpolation!r}")
    h, w = img.shape[:2]
    mu, mv = undistort_maps(camera, new_K=new_K, image_size=(w, h))
    return cv2.remap(
        img,
        mu.astype(np.float32),
        mv.astype(np.float32),
        modes[interpolation],
        borderMode=cv2.BORDER_CONSTANT,
        borderValue=border_value,
    )


def undistort_pixels(
    camera: Any, q: ArrayLike, *, new_K: ArrayLike | None = None
) -> NDArray[np.float64]:
    """Move observed pixels to where they appear in the undistorted image (``new_K``).

    Examples
    --------
    >>> from labkit.models import PinholeCamera
    >>> undistort_pixels(PinholeCamera(100.0, 100.0, 1.5, 1.0), [[2.0, 3.0]])
    array([[2., 3.]])
    """
    cam = check_camera(camera)
    qq = check_points(q, 2, name="q", min_n=0)
    x = cam.normalized_from_pixels(qq)
    if cam.distortion is not None:
        x = cam.distortion.undistort(x)
    K2 = _new_K(cam, new_K)
    return x @ K2[:2, :2].T + K2[:2, 2]


def board_lines(corners: ArrayLike, pattern_size: Any) -> list[NDArray[np.float64]]:
    """Return the rows and then the columns of a detected chessboard, as point sequences.

    Parameters
    ----------
    corners : (cols*rows, 2) array_like
        In OpenCV order (x fastest along the ``cols`` inner corners of a row).
    pattern_size : (cols, rows)

    Returns
    -------
    list of ndarray
        ``rows`` arrays of shape ``(cols, 2)``, then ``cols`` arrays ``(rows, 2)``.

    Examples
    --------
    >>> lines = board_lines(np.arange(12.0).reshape(6, 2), (3, 2))
    >>> len(lines), lines[0].shape, lines[-1].tolist()
    (5, (3, 2), [[4.0, 5.0], [10.0, 11.0]])
    """
    cols, rows = check_pattern_size(pattern_size)
    c = check_points(corners, 2, name="corners")
    if c.shape[0] != cols * rows:
        raise ValueError(
            f"expected {cols * rows} corners for a {cols}x{rows} pattern, got {c.shape[0]}"
        )
    g = c.reshape(rows, cols, 2)
    return [g[r].copy() for r in range(rows)] + [g[:, k].copy() for k in range(cols)]


def line_straightness(lines: Sequence[ArrayLike], *, per_line: bool = False) -> Any:
    r"""RMS distance (px) of points from their own best straight line, over all lines.

    Parameters
    ----------
    lines : sequence of (n_i, 2) array_like
        Each with at least 3 points.
    per_line : bool, keyword-only
        Also return the RMS of each line.

    Returns
    -------
    float, or (float, (L,) ndarray)

    Notes
    -----
    For each line, the total-least-squares fit: the smallest singular value
    :math:`s_2` of the centred points gives the orthogonal residual sum of squares
    :math:`s_2^2`. The score is :math:`\sqrt{\sum s_2^2 / \sum n_i}` (Devernay & Faugeras,
    "Straight lines have to be straight", Machine Vision and Applications 13, 2001).

    Examples
    --------
    >>> round(line_straightness([[[0, 0], [1, 0], [2, 0]], [[0, 0], [1, 1], [2, 2]]]), 12)
    0.0
    >>> round(line_straightness([[[0, 0], [1, 1], [2, 0]]]), 6)
    0.471405
    """
    ss, n, per = 0.0, 0, []
    if len(lines) == 0:
        raise ValueError("expected at least one line")
    for i, ln in enumerate(lines):
        p = check_points(ln, 2, name=f"lines[{i}]", min_n=3)
        s = np.linalg.svd(p - p.mean(axis=0), compute_uv=False)
        r2 = float(s[-1] ** 2)
        ss += r2
        n += p.shape[0]
        per.append(np.sqrt(r2 / p.shape[0]))
    score = float(np.sqrt(ss / n))
    return (score, np.array(per)) if per_line else score
