"""Camera and board poses: look-at, random well-conditioned views, a coverage session.

One pose toolbox for the whole kit: the labs' scenes (:func:`look_at`), Zhang's synthetic
views (:func:`make_board_poses`) and the virtual capture session
(:func:`make_coverage_poses`, which :mod:`labkit.capture.virtual` scripts) all place
cameras and boards with these.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from labkit._validate import (
    check_image_size,
    check_pattern_size,
    check_points,
    check_positive,
    check_rng,
    check_vector,
)
from labkit.errors import DegenerateConfigurationError
from labkit.geometry import R_from_euler, R_from_rvec, RigidTransform
from labkit.synthetic.boards import make_chessboard
from labkit.synthetic.cameras import camera_image_size, focal_length

__all__ = [
    "look_at",
    "board_outline",
    "fits_in_image",
    "place_board",
    "make_board_poses",
    "make_coverage_poses",
]


def R_from_axis_angle(axis: NDArray[np.float64], angle: float) -> NDArray[np.float64]:
    """Rotation by ``angle`` (radians) about ``axis`` (any length).

    Examples
    --------
    >>> np.round(R_from_axis_angle(np.array([0.0, 0.0, 2.0]), np.pi), 12) + 0.0
    array([[-1.,  0.,  0.],
           [ 0., -1.,  0.],
           [ 0.,  0.,  1.]])
    """
    return R_from_rvec(axis / np.linalg.norm(axis) * angle)


def look_at(
    center: ArrayLike, target: ArrayLike, up: ArrayLike = (0.0, 0.0, 1.0)
) -> RigidTransform:
    """``T_cam_world`` of a camera at ``center`` looking at ``target``.

    Camera z points at the target, x is horizontal (``z x up``), y completes a right-handed
    frame pointing "down" in the image.

    Parameters
    ----------
    center, target : (3,) array_like
        In the world frame.
    up : (3,) array_like
        The world's up direction (not parallel to the viewing direction).

    Returns
    -------
    RigidTransform

    Examples
    --------
    >>> T = look_at([0, 0, 10], [0, 0, 0], up=[0, 1, 0])
    >>> T.apply([[0.0, 0.0, 0.0]]).round(9) + 0.0
    array([[ 0.,  0., 10.]])
    """
    c = check_vector(center, 3, name="center")
    z = check_vector(target, 3, name="target") - c
    z = z / np.linalg.norm(z)
    x = np.cross(z, check_vector(up, 3, name="up"))
    n = np.linalg.norm(x)
    if n < 1e-12:
        raise DegenerateConfigurationError(
            "the viewing direction is parallel to `up`: the camera's roll is undetermined; "
            "pass another `up`"
        )
    x = x / n
    y = np.cross(z, x)
    R = np.vstack([x, y, z])
    return RigidTransform(R, -R @ c)


def board_outline(board_points: ArrayLike) -> NDArray[np.float64]:
    """Return the points of a target that must be visible for a usable view.

    The board corners, plus, for a planar board, its outer squares and a quiet zone (1.5
    grid spacings beyond the inner corners).

    Examples
    --------
    >>> board_outline(make_chessboard((3, 2), 1.0)).shape
    (42, 3)
    """
    pts = check_points(board_points, 3, name="board_points")
    if np.ptp(pts[:, 2]) > 0 or pts.shape[0] < 2:
        return pts
    d = np.linalg.norm(pts[1:, :2] - pts[0, :2], axis=1)
    spacing = float(np.min(d[d > 0])) if np.any(d > 0) else 0.0
    lo = pts[:, :2].min(axis=0) - 1.5 * spacing
    hi = pts[:, :2].max(axis=0) + 1.5 * spacing
    s = np.linspace(0.0, 1.0, 9)
    edges = [
        np.column_stack([lo[0] + s * (hi[0] - lo[0]), np.full_like(s, lo[1])]),
        np.column_stack([lo[0] + s * (hi[0] - lo[0]), np.full_like(s, hi[1])]),
        np.column_stack([np.full_like(s, lo[0]), lo[1] + s * (hi[1] - lo[1])]),
        np.column_stack([np.full_like(s, hi[0]), lo[1] + s * (hi[1] - lo[1])]),
    ]
    rim = np.column_stack([np.concatenate(edges), np.zeros(4 * s.size)])
    return np.concatenate([pts, rim])


def fits_in_image(
    camera: Any, p_cam: NDArray[np.float64], image_size: tuple[int, int], margin: float
) -> bool:
    """Tell whether every camera-frame point is in front and projects ``margin`` px inside.

    Examples
    --------
    >>> from labkit.synthetic.cameras import make_camera
    >>> fits_in_image(make_camera(), np.array([[0.0, 0.0, 1.0]]), (640, 480), 8.0)
    True
    """
    w, h = image_size
    if np.any(p_cam[:, 2] <= 0):
        return False
    q = camera.project(p_cam, invalid="nan")
    return bool(
        np.all(np.isfinite(q))
        and (q.min(axis=0) >= margin).all()
        and q[:, 0].max() <= w - 1 - margin
        and q[:, 1].max() <= h - 1 - margin
    )


def place_board(
    camera: Any,
    R_cam_board: NDArray[np.float64],
    pixel: tuple[float, float],
    fit_points: NDArray[np.float64],
    centre: NDArray[np.float64],
    *,
    image_size: tuple[int, int],
    margin_px: float,
    z0: float,
) -> RigidTransform:
    """Place a board (orientation fixed) with its centre on ``pixel``, as close as it fits.

    Starting at depth ``z0`` the board is moved away along the ray through ``pixel`` in 8 %
    steps until every ``fit_points`` (board frame) is ``margin_px`` inside the image.

    Raises
    ------
    ValueError
        If it does not fit within 60 steps.

    Examples
    --------
    >>> from labkit.synthetic.cameras import make_camera
    >>> b = make_chessboard((9, 6), 25.0)
    >>> T = place_board(make_camera(), np.eye(3), (319.5, 239.5), b, b.mean(axis=0),
    ...                 image_size=(640, 480), margin_px=8.0, z0=100.0)
    >>> bool(T.t[2] > 100.0)
    True
    """
    ray = camera.unproject([pixel])[0]
    for z in z0 * 1.08 ** np.arange(60):
        T = RigidTransform(R_cam_board, z * ray / ray[2] - R_cam_board @ centre)
        if fits_in_image(camera, T.apply(fit_points), image_size, margin_px):
            return T
    raise ValueError("cannot fit the board in the image at this tilt; use a smaller board")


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
    >>> from labkit.synthetic import make_camera, synthesize_views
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
    w, h = camera_image_size(camera, image_size)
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
    check = board_outline(pts) - centre
    extent = float(np.ptp(pts[:, :2], axis=0).max()) or 1.0
    f = focal_length(camera)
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
            R_tilt = R_from_axis_angle(np.array([np.cos(phi), np.sin(phi), 0.0]), tilt)
            R = R_from_axis_angle(np.array([0.0, 0.0, 1.0]), roll) @ R_tilt
            d = gen.uniform(d_lo, d_hi)
            target = np.array([[gen.uniform(0.3, 0.7) * (w - 1), gen.uniform(0.3, 0.7) * (h - 1)]])
            ray = camera.unproject(target, invalid="nan")[0]
            if not np.all(np.isfinite(ray)):
                continue
            c_cam = ray * d
            if fits_in_image(camera, check @ R.T + c_cam, (w, h), margin):
                poses.append(RigidTransform(R, c_cam - R @ centre))
                break
        else:
            raise DegenerateConfigurationError(
                f"could not place view {k} of the board fully inside the {w}x{h} image in "
                f"{max_tries} tries (distance {d_lo:.4g}..{d_hi:.4g}, tilt {t_lo}..{t_hi} deg): "
                "use a larger distance, smaller tilts, a smaller margin_px or a wider field of view"
            )
    return poses


def make_coverage_poses(
    camera: Any,
    pattern_size: tuple[int, int] = (9, 6),
    square_size: float = 25.0,
    *,
    image_size: tuple[int, int] | None = None,
    tilt_deg: float = 40.0,
    margin_px: float = 12.0,
    repeat: int = 2,
) -> list[RigidTransform]:
    """Script a "good calibration session": the poses a careful user would show.

    Fronto-parallel views near the image corners and centre (as close as they fit), then
    views tilted by ``tilt_deg`` left, right, up and down. Each pose is repeated ``repeat``
    times in a row (a still board, as the capture coach waits for).

    Returns
    -------
    list of RigidTransform
        ``T_cam_board`` for each frame; every board, white border included, is fully inside
        the image.

    Examples
    --------
    >>> from labkit.synthetic.cameras import make_camera
    >>> len(make_coverage_poses(make_camera(), repeat=1))
    9
    """
    size = check_image_size(image_size or camera.image_size)
    w, h = size
    cols, rows = check_pattern_size(pattern_size)
    sq = float(square_size)
    pts = make_chessboard((cols, rows), sq)
    # fit the whole board, white border included: [-2s, (cols+1)s] x [-2s, (rows+1)s]
    xs = np.linspace(-2 * sq, (cols + 1) * sq, 12)
    ys = np.linspace(-2 * sq, (rows + 1) * sq, 12)
    outline = np.array(
        [(x, y, 0.0) for x in xs for y in (ys[0], ys[-1])]
        + [(x, y, 0.0) for y in ys for x in (xs[0], xs[-1])]
    )
    z0 = 0.5 * focal_length(camera) * (cols + 3) * sq / w
    spots = [(0.5, 0.5), (0.2, 0.2), (0.8, 0.2), (0.2, 0.8), (0.8, 0.8)]
    tilts = [(0, 0, 0)] * 5 + [
        (0, tilt_deg, 0),
        (0, -tilt_deg, 0),
        (tilt_deg, 0, 0),
        (-tilt_deg, 0, 0),
    ]
    centres = spots + [(0.5, 0.5)] * 4
    out = []
    for angles, (sx, sy) in zip(tilts, centres, strict=True):
        R = R_from_euler("xyz", list(angles), degrees=True)
        T = place_board(
            camera,
            R,
            (sx * (w - 1), sy * (h - 1)),
            outline,
            pts.mean(axis=0),
            image_size=size,
            margin_px=margin_px,
            z0=z0,
        )
        out.extend([T] * repeat)
    return out
