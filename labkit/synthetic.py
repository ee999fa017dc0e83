r"""Seeded virtual cameras, calibration targets, poses, observations and rendered images.

Every lab first shows its estimator recovering a known truth to machine precision on
noise-free data made here, then adds noise. All randomness comes from an explicit
``rng: np.random.Generator`` so a seed reproduces a scene bit for bit.

- :func:`make_chessboard` planar board corners (OpenCV's order), :func:`make_rig_points`
  the same board at several known heights (a non-planar rig for the DLT).
- :func:`make_camera` a plausible pinhole camera, optionally with distortion.
- :func:`make_board_poses` random but well-conditioned board poses ``T_cam_board``.
- :func:`synthesize_views` the pixels a camera sees, with optional Gaussian noise.
- :func:`render_board_image` an anti-aliased chessboard image through any labkit
  camera model (pinhole + Brown–Conrady or a fisheye), with the true corner pixels.

Conventions: pixel (0, 0) is the centre of the top-left pixel; camera x right, y down,
z forward; the board's z axis points away from the camera that faces it.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from labkit._validate import (
    check_image_size,
    check_pattern_size,
    check_points,
    check_positive,
    check_rng,
)
from labkit.errors import DegenerateConfigurationError
from labkit.geometry import R_from_rvec, RigidTransform
from labkit.models import BrownConrady, PinholeCamera

__all__ = [
    "make_chessboard",
    "make_rig_points",
    "make_camera",
    "make_board_poses",
    "synthesize_views",
    "render_board_image",
]

#: Grey levels of the rendered board (0..1 before the 8-bit conversion).
BLACK, WHITE, BACKGROUND = 0.08, 0.92, 0.45

_DISTORTION_PRESETS = {
    # mild barrel, like a good webcam lens
    "mild": (-0.08, 0.012, 0.0, 0.0, 0.0),
    # strong barrel, like a cheap wide-angle lens (monotonic over the whole 60 deg image)
    "strong": (-0.30, 0.10, 0.0, 0.0, 0.0),
}


# ----------------------------------------------------------------------------- targets
def make_chessboard(pattern_size: Any = (9, 6), square_size: float = 1.0) -> NDArray[np.float64]:
    """Return the inner corners of a planar chessboard in its own frame.

    Parameters
    ----------
    pattern_size : (columns, rows) or str
        Inner corners per row and per column, like OpenCV (``(9, 6)`` or ``"9x6"``).
    square_size : float
        Side of one square, in the unit you want the calibration in (e.g. mm).

    Returns
    -------
    (N, 3) ndarray of float64
        ``N = columns * rows`` points with ``z = 0``, in OpenCV's order: row-major, ``x``
        varies fastest along a row of ``columns`` corners, then ``y`` row by row.

    Notes
    -----
    Corner ``(i, j)`` (column ``i``, row ``j``) is at ``(i s, j s, 0)``; the board's squares
    extend one square beyond the inner corners on every side.

    Examples
    --------
    >>> b = make_chessboard((3, 2), square_size=10)
    >>> b.shape
    (6, 3)
    >>> b[:4]
    array([[ 0.,  0.,  0.],
           [10.,  0.,  0.],
           [20.,  0.,  0.],
           [ 0., 10.,  0.]])
    """
    cols, rows = check_pattern_size(pattern_size)
    s = check_positive(square_size, name="square_size")
    jj, ii = np.mgrid[0:rows, 0:cols]
    return np.column_stack([ii.ravel() * s, jj.ravel() * s, np.zeros(cols * rows)]).astype(
        np.float64
    )


def make_rig_points(
    pattern_size: Any = (9, 6),
    square_size: float = 25.0,
    heights: Sequence[float] = (0.0, 50.0, 100.0),
) -> NDArray[np.float64]:
    """Return a non-planar calibration rig: one board at several known heights.

    Like a teaching lab's target: a printed grid moved along its normal on a stage to
    known heights, so the 3-D points are known and not coplanar (the DLT needs that).

    Parameters
    ----------
    pattern_size : (columns, rows) or str
        Inner corners of the board.
    square_size : float
        Grid spacing (e.g. mm).
    heights : sequence of float
        Heights along the board normal (rig ``z``), in the same unit; at least two
        distinct values.

    Returns
    -------
    (len(heights) * columns * rows, 3) ndarray of float64
        The board's corners (OpenCV order) at each height in turn, ``z = height``.

    Raises
    ------
    DegenerateConfigurationError
        If fewer than two distinct heights are given (the rig would be planar).

    Examples
    --------
    >>> p = make_rig_points((3, 2), square_size=1.0, heights=(0, 2))
    >>> p.shape, np.unique(p[:, 2]).tolist()
    ((12, 3), [0.0, 2.0])
    """
    board = make_chessboard(pattern_size, square_size)
    h = np.asarray(heights, dtype=np.float64).ravel()
    if h.size == 0 or not np.all(np.isfinite(h)):
        raise ValueError(f"expected `heights` as a sequence of finite numbers, got {heights!r}")
    if np.unique(h).size < 2:
        raise DegenerateConfigurationError(
            f"`heights` has {np.unique(h).size} distinct value(s): the rig would be planar; "
            "give at least two different heights, e.g. heights=(0, 50, 100)"
        )
    return np.concatenate([board + [0.0, 0.0, z] for z in h])


# ----------------------------------------------------------------------------- cameras
def make_camera(
    rng: np.random.Generator | int | None = None,
    *,
    image_size: Any = (640, 480),
    fov_deg: float = 60.0,
    distortion: None | str | BrownConrady = None,
) -> PinholeCamera:
    """Return a plausible pinhole camera, jittered by ``rng`` if given.

    Parameters
    ----------
    rng : numpy.random.Generator, int or None
        ``None`` gives the nominal camera (square pixels, centred principal point);
        a generator (or seed) jitters focal length (±5 %), aspect (±1 %), principal
        point (±3 % of the size) and the distortion preset (±10 %, small tangential terms).
    image_size : (width, height), keyword-only
    fov_deg : float, keyword-only
        Horizontal field of view in degrees (``fx = (w / 2) / tan(fov / 2)``).
    distortion : None, 'mild', 'strong' or BrownConrady, keyword-only
        ``'mild'`` is ``k1 = -0.08, k2 = 0.012``; ``'strong'`` is ``k1 = -0.3, k2 = 0.1``
        (barrel, still monotonic over the whole image at 60 degrees).

    Returns
    -------
    PinholeCamera
        With ``image_size`` set.

    Examples
    --------
    >>> cam = make_camera()
    >>> round(cam.fx, 3), cam.cx, cam.cy, cam.image_size
    (554.256, 319.5, 239.5, (640, 480))
    >>> make_camera(0, distortion="mild").distortion is not None
    True
    """
    w, h = check_image_size(image_size)
    fov = check_positive(fov_deg, name="fov_deg")
    if fov >= 180.0:
        raise ValueError(
            f"expected `fov_deg` < 180 for a pinhole camera, got {fov}; for wider views use a "
            "fisheye model from labkit.models"
        )
    f = (w / 2.0) / np.tan(np.radians(fov) / 2.0)
    fx, fy, cx, cy = f, f, (w - 1) / 2.0, (h - 1) / 2.0
    gen = None if rng is None else check_rng(rng)
    if gen is not None:
        fx = f * (1.0 + gen.uniform(-0.05, 0.05))
        fy = fx * (1.0 + gen.uniform(-0.01, 0.01))
        cx += gen.uniform(-0.03, 0.03) * w
        cy += gen.uniform(-0.03, 0.03) * h
    dist: BrownConrady | None
    if distortion is None:
        dist = None
    elif isinstance(distortion, BrownConrady):
        dist = distortion
    elif isinstance(distortion, str) and distortion in _DISTORTION_PRESETS:
        c = np.array(_DISTORTION_PRESETS[distortion])
        if gen is not None:
            c = c * (1.0 + gen.uniform(-0.1, 0.1, 5))
            c[2:4] = gen.uniform(-1e-3, 1e-3, 2)
        dist = BrownConrady.from_coeffs(c)
    else:
        raise ValueError(
            f"expected `distortion` None, 'mild', 'strong' or a BrownConrady, got {distortion!r}"
        )
    return PinholeCamera(
        float(fx), float(fy), float(cx), float(cy), distortion=dist, image_size=(w, h)
    )


def _focal(camera: Any) -> float:
    for attr in ("fx", "f"):
        v = getattr(camera, attr, None)
        if v is not None:
            return float(v)
    raise TypeError(f"expected a labkit camera model, got {type(camera).__name__}")


def _image_size(camera: Any, image_size: Any) -> tuple[int, int]:
    if image_size is None:
        image_size = getattr(camera, "image_size", None)
    if image_size is None:
        raise ValueError(
            f"the {type(camera).__name__} has no image_size; pass image_size=(width, height)"
        )
    return check_image_size(image_size)


def _project(camera: Any, p_cam: NDArray[np.float64]) -> NDArray[np.float64]:
    return camera.project(p_cam, invalid="nan")


def _unproject(camera: Any, q: NDArray[np.float64]) -> NDArray[np.float64]:
    return camera.unproject(q, invalid="nan")


# ----------------------------------------------------------------------------- poses
def _axis_angle(axis: NDArray[np.float64], angle: float) -> NDArray[np.float64]:
    return R_from_rvec(axis / np.linalg.norm(axis) * angle)


def _outline(board_points: NDArray[np.float64]) -> NDArray[np.float64]:
    """Return the points that must be visible.

    The board corners, plus, for a planar board, its outer squares and a quiet zone (1.5
    grid spacings beyond the inner corners).
    """
    if np.ptp(board_points[:, 2]) > 0 or board_points.shape[0] < 2:
        return board_points
    d = np.linalg.norm(board_points[1:, :2] - board_points[0, :2], axis=1)
    spacing = float(np.min(d[d > 0])) if np.any(d > 0) else 0.0
    lo = board_points[:, :2].min(axis=0) - 1.5 * spacing
    hi = board_points[:, :2].max(axis=0) + 1.5 * spacing
    s = np.linspace(0.0, 1.0, 9)
    edges = [
        np.column_stack([lo[0] + s * (hi[0] - lo[0]), np.full_like(s, lo[1])]),
        np.column_stack([lo[0] + s * (hi[0] - lo[0]), np.full_like(s, hi[1])]),
        np.column_stack([np.full_like(s, lo[0]), lo[1] + s * (hi[1] - lo[1])]),
        np.column_stack([np.full_like(s, hi[0]), lo[1] + s * (hi[1] - lo[1])]),
    ]
    rim = np.column_stack([np.concatenate(edges), np.zeros(4 * s.size)])
    return np.concatenate([board_points, rim])


def make_board_poses(
    rng: np.random.Generator | int,
    n_views: int,
    *,
    board_points: ArrayLike,
    camera: Any,
    tilt_deg: tuple[float, float] = (10.0, 45.0),
    roll_deg: tuple[float, float] = (-30.0, 30.0),
    distance: tuple[float, float] | None = None,
    image_size: Any = None,
    margin_px: float = 8.0,
    max_tries: int = 2000,
) -> list[RigidTransform]:
    """Return random but well-conditioned board poses ``T_cam_board``, all fully visible.

    Parameters
    ----------
    rng : numpy.random.Generator or int
    n_views : int
        Number of poses (>= 1).
    board_points : (N, 3) array_like, keyword-only
        The target in its own frame (e.g. :func:`make_chessboard`, :func:`make_rig_points`).
    camera : labkit camera model, keyword-only
        Pinhole (``fx``) or fisheye (``f``/``fx``) model from :mod:`labkit.models`.
    tilt_deg : (low, high), keyword-only
        Angle between the board normal and the optical axis. The tilt *axes* are spread
        evenly around the circle (with jitter) so no two views are parallel, which Zhang's
        method needs.
    roll_deg : (low, high), keyword-only
        Rotation about the optical axis (kept within ±90° so the board's first corner stays
        near the image's top left, as :func:`labkit.targets.detect_board` orders corners).
    distance : (low, high) or None, keyword-only
        Range of the board centre's distance from the camera, in board units. ``None``
        picks it so the board spans about 40–85 % of the smaller image side.
    image_size : (width, height) or None, keyword-only
        Defaults to ``camera.image_size``.
    margin_px : float, keyword-only
        Every corner, and for a planar board its outer squares and a white quiet zone,
        stays this far inside the image.
    max_tries : int, keyword-only
        Rejection-sampling budget per view.

    Returns
    -------
    list of RigidTransform
        ``n_views`` poses mapping board coordinates to the camera frame.

    Raises
    ------
    DegenerateConfigurationError
        If no pose fits in the image (board too large for the distance range or field of
        view); the message says what to change.

    Examples
    --------
    >>> cam = make_camera()
    >>> board = make_chessboard((9, 6), 25.0)
    >>> poses = make_board_poses(np.random.default_rng(0), 5, board_points=board, camera=cam)
    >>> len(poses)
    5
    >>> q = synthesize_views(cam, board, poses)
    >>> bool(all((v.min() > 0) and (v[:, 0].max() < 640) and (v[:, 1].max() < 480) for v in q))
    True
    """
    gen = check_rng(rng)
    if isinstance(n_views, bool) or not isinstance(n_views, (int, np.integer)) or n_views < 1:
        raise ValueError(f"expected `n_views` as a positive int, got {n_views!r}")
    pts = check_points(board_points, 3, name="board_points", min_n=1)
    w, h = _image_size(camera, image_size)
    margin = check_positive(margin_px, name="margin_px", allow_zero=True)
    t_lo, t_hi = (float(v) for v in tilt_deg)
    r_lo, r_hi = (float(v) for v in roll_deg)
    if not (0 <= t_lo <= t_hi < 90):
        raise ValueError(
            f"expected `tilt_deg` as (low, high) with 0 <= low <= high < 90, got {tilt_deg}"
        )
    if not (-90 < r_lo <= r_hi < 90):
        raise ValueError(f"expected `roll_deg` as (low, high) within (-90, 90), got {roll_deg}")
    centre = pts.mean(axis=0)
    check = _outline(pts) - centre
    extent = float(np.ptp(pts[:, :2], axis=0).max()) or 1.0
    f = _focal(camera)
    if distance is None:
        span = min(w, h)
        d_lo, d_hi = f * extent / (0.85 * span), f * extent / (0.40 * span)
    else:
        d_lo, d_hi = (float(v) for v in distance)
        if not (0 < d_lo <= d_hi):
            raise ValueError(
                f"expected `distance` as (low, high) with 0 < low <= high, got {distance}"
            )
    # tilt axes spread around the circle; shuffled so consecutive views differ
    phases = gen.permutation(n_views) * (2 * np.pi / n_views)
    poses: list[RigidTransform] = []
    for k in range(n_views):
        for _ in range(max_tries):
            phi = phases[k] + gen.uniform(-0.4, 0.4) * (np.pi / n_views)
            tilt = np.radians(gen.uniform(t_lo, t_hi))
            roll = np.radians(gen.uniform(r_lo, r_hi))
            R_tilt = _axis_angle(np.array([np.cos(phi), np.sin(phi), 0.0]), tilt)
            R = _axis_angle(np.array([0.0, 0.0, 1.0]), roll) @ R_tilt
            d = gen.uniform(d_lo, d_hi)
            target = np.array([[gen.uniform(0.3, 0.7) * (w - 1), gen.uniform(0.3, 0.7) * (h - 1)]])
            ray = _unproject(camera, target)[0]
            if not np.all(np.isfinite(ray)):
                continue
            c_cam = ray * d
            p_cam = check @ R.T + c_cam
            if np.any(p_cam[:, 2] <= 0):
                continue
            q = _project(camera, p_cam)
            if not np.all(np.isfinite(q)):
                continue
            if (
                (q.min(axis=0) >= margin).all()
                and (q[:, 0].max() <= w - 1 - margin)
                and (q[:, 1].max() <= h - 1 - margin)
            ):
                poses.append(RigidTransform(R, c_cam - R @ centre))
                break
        else:
            raise DegenerateConfigurationError(
                f"could not place view {k} of the board fully inside the {w}x{h} image in "
                f"{max_tries} tries (distance {d_lo:.4g}..{d_hi:.4g}, tilt {t_lo}..{t_hi} deg): "
                "use a larger distance, smaller tilts, a smaller margin_px or a wider field of view"
            )
    return poses


# ----------------------------------------------------------------------------- observations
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


# ----------------------------------------------------------------------------- rendering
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
    rays = _unproject(camera, np.column_stack([gu.ravel(), gv.ravel()]))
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
    >>> cam = make_camera()
    >>> T = RigidTransform(np.eye(3), [-100.0, -60.0, 500.0])
    >>> img, corners = render_board_image(cam, T, (9, 6), 25.0)
    >>> img.shape, img.dtype, corners.shape
    ((480, 640), dtype('uint8'), (54, 2))
    """
    from scipy import ndimage  # local: keep `import labkit.synthetic` light

    cols, rows = check_pattern_size(pattern_size)
    s = check_positive(square_size, name="square_size")
    w, h = _image_size(camera, image_size)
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

    X, Y, miss = _board_coords(camera, T_cam_board, w, h, s)
    label = _cell(X, Y, cols, rows, s, border)
    # a pixel whose four corners lie in one region is uniform; only the others (edges)
    # are supersampled (unless squares are so small that one could hide inside a pixel)
    l00, l10, l01, l11 = label[:-1, :-1], label[:-1, 1:], label[1:, :-1], label[1:, 1:]
    mixed = (l00 != l10) | (l00 != l01) | (l00 != l11)
    anymiss = miss[:-1, :-1] | miss[:-1, 1:] | miss[1:, :-1] | miss[1:, 1:]
    q_grid = _project(camera, T_cam_board.apply(make_chessboard((2, 2), s)))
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
    image = np.clip(np.rint(img), 0, 255).astype(np.uint8)

    corners = _project(camera, T_cam_board.apply(make_chessboard((cols, rows), s)))
    return image, np.asarray(corners, dtype=np.float64)
