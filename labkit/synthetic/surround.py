r"""A virtual surround-view rig: wide-angle cameras on a ring or a car body, with ground truth.

The rig frame has y along gravity (down), z forward, x to the right, its origin at the rig's
centre at camera height (so the ground is the plane :math:`y = h`). Camera ``k`` sits at
``positions[k]``, turned by the yaw :math:`\psi_k` about the vertical (towards +x) and pitched
down by :math:`\beta_k`:

.. math::

    R_{cam\,rig} = R_{cam\,level}(\beta_k, \text{roll}_k)\; R_y(\psi_k)^T, \qquad
    p_{cam} = R_{cam\,rig}\,(p_{rig} - c_k).

- :func:`make_ring_rig` ``n`` cameras evenly spaced on a ring (radius 0: a common centre,
  the paper's "pure rotation" case), equidistant or Kannala-Brandt lenses with a field stop;
- :func:`make_car_rig` four pitched cameras on a car body (front bumper, mirrors, tailgate),
  like the real frames of lab 07;
- :func:`make_surround_scene` a textured ground, a ring of walls at ``wall_distance`` and a
  checkerboard in the middle of every overlap at ``board_distance`` (the "planar calibration
  object" of Yebes et al., sec. III.B);
- :func:`render_surround` every camera's image (ray casting through the lens model,
  supersampled), with a per-camera gain;
- truth for every map: :meth:`SurroundRig.project` (pixels of rig points),
  :meth:`SurroundRig.level_rotations` (the levelling rotations, optionally wrong by a pitch
  error), :func:`board_corners` (the calibration points), :func:`overlap_matches` (exact or
  noisy correspondences between neighbouring cameras, with injected outliers).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from labkit._validate import check_image_size, check_positive, check_rng
from labkit.geometry import R_from_euler, RigidTransform
from labkit.models import Equidistant, KannalaBrandt

__all__ = [
    "SurroundRig",
    "SurroundScene",
    "make_ring_rig",
    "make_car_rig",
    "make_surround_scene",
    "render_surround",
    "board_corners",
    "overlap_matches",
    "shade_rays",
    "R_y",
    "level_from_pitch_roll",
    "KB_WIDE",
]

#: Kannala-Brandt coefficients of a typical 190 degree automotive fisheye (close to the
#: real cameras of lab 07's data set).
KB_WIDE: tuple[float, float, float, float] = (-0.04, 0.01, -0.006, 0.001)


def level_from_pitch_roll(pitch_deg: float, roll_deg: float = 0.0) -> NDArray[np.float64]:
    """``R_cam_level`` of a camera pitched down and rolled: ``R_z(roll) R_x(pitch)``.

    The same rotation as :func:`labkit.imaging.cylinder.levelling_rotation` (which the
    stitching uses); here it builds the rig's truth.

    Examples
    --------
    >>> (level_from_pitch_roll(30.0) @ [0.0, 0.0, 1.0]).round(6)   # the horizon, in the camera
    array([ 0.      , -0.5     ,  0.866025])
    """
    return R_from_euler("xz", [float(pitch_deg), float(roll_deg)], degrees=True)


def _times_T(v: NDArray[np.float64], M: NDArray[np.float64]) -> NDArray[np.float64]:
    """``v @ M.T`` by columns (no BLAS, whose threads stall on tall products under load)."""
    return v[:, :1] * M[:, 0] + v[:, 1:2] * M[:, 1] + v[:, 2:3] * M[:, 2]


def R_y(yaw_deg: float) -> NDArray[np.float64]:
    """Rotation about the vertical (y, down) axis turning +z towards +x by ``yaw_deg``.

    Examples
    --------
    >>> (R_y(90.0) @ [0.0, 0.0, 1.0]).round(12) + 0.0
    array([1., 0., 0.])
    """
    return R_from_euler("y", [float(yaw_deg)], degrees=True)


@dataclass(frozen=True, eq=False)
class SurroundRig:
    """Cameras around a vehicle, with their mounting (the truth).

    Attributes
    ----------
    cameras : tuple of CameraModel
    positions : (n, 3) ndarray
        Camera centres in the rig frame (metres).
    yaws_deg, pitches_deg, rolls_deg : (n,) ndarray
        Mounting angles: yaw about the vertical (towards +x), pitch down, roll.
    image_size : (width, height)
    fov_deg : float
        Field stop of the lenses (full angle): rays farther than ``fov_deg / 2`` from the
        optical axis are black.
    names : tuple of str
    """

    cameras: tuple[Any, ...]
    positions: NDArray[np.float64]
    yaws_deg: NDArray[np.float64]
    pitches_deg: NDArray[np.float64]
    rolls_deg: NDArray[np.float64]
    image_size: tuple[int, int]
    fov_deg: float
    names: tuple[str, ...] = field(default=())

    def __post_init__(self) -> None:
        n = len(self.cameras)
        for attr in ("yaws_deg", "pitches_deg", "rolls_deg"):
            a = np.asarray(getattr(self, attr), dtype=float).reshape(-1)
            if a.shape != (n,):
                raise ValueError(f"expected `{attr}` with shape ({n},), got {a.shape}")
            a.setflags(write=False)
            object.__setattr__(self, attr, a)
        pos = np.asarray(self.positions, dtype=float).reshape(n, 3)
        pos.setflags(write=False)
        object.__setattr__(self, "positions", pos)
        if not self.names:
            object.__setattr__(self, "names", tuple(f"cam{k}" for k in range(n)))

    @property
    def n(self) -> int:
        """Number of cameras."""
        return len(self.cameras)

    @property
    def max_theta_deg(self) -> float:
        """Half the field stop (degrees)."""
        return self.fov_deg / 2.0

    def R_cam_rig(self, k: int) -> NDArray[np.float64]:
        """``(3, 3)`` rotation of camera ``k`` from the rig frame."""
        return (
            level_from_pitch_roll(self.pitches_deg[k], self.rolls_deg[k]) @ R_y(self.yaws_deg[k]).T
        )

    def T_cam_rig(self, k: int) -> RigidTransform:
        """Pose of camera ``k``: ``p_cam = T_cam_rig.apply(p_rig)``."""
        R = self.R_cam_rig(k)
        return RigidTransform(R, -R @ self.positions[k])

    def level_rotations(
        self, *, pitch_error_deg: float = 0.0, roll_error_deg: float = 0.0
    ) -> list[NDArray[np.float64]]:
        """Return the levelling rotations ``R_cam_level`` a calibration would give each camera.

        The level frame of camera ``k`` is the rig frame turned by its yaw. With
        ``pitch_error_deg`` every camera's pitch is believed off by that angle (the
        principal axes are then *not* where the levelling puts them: Yebes et al.'s
        "principal axes in the same horizontal plane" assumption is broken).

        Examples
        --------
        >>> rig = make_ring_rig(4, pitch_deg=10.0)
        >>> np.allclose(rig.level_rotations()[1], level_from_pitch_roll(10.0))
        True
        """
        return [
            level_from_pitch_roll(
                self.pitches_deg[k] + pitch_error_deg, self.rolls_deg[k] + roll_error_deg
            )
            for k in range(self.n)
        ]

    def project(self, k: int, p_rig: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
        """Pixels of rig points in camera ``k`` and whether the camera sees them.

        Visible: in front of the lens within the field stop and inside the image.

        Examples
        --------
        >>> rig = make_ring_rig(4)
        >>> q, seen = rig.project(0, [[0.0, 0.0, 5.0], [0.0, 0.0, -5.0]])
        >>> q[0].round(6), seen.tolist()
        (array([239.5, 159.5]), [True, False])
        """
        p = self.T_cam_rig(k).apply(p_rig)
        q = self.cameras[k].project(p, invalid="nan")
        theta = np.degrees(np.arctan2(np.hypot(p[:, 0], p[:, 1]), p[:, 2]))
        w, h = self.image_size
        with np.errstate(invalid="ignore"):
            seen = (
                (theta <= self.max_theta_deg)
                & np.all(np.isfinite(q), axis=1)
                & (q[:, 0] >= 0)
                & (q[:, 0] <= w - 1)
                & (q[:, 1] >= 0)
                & (q[:, 1] <= h - 1)
            )
        return q, seen


def _lens(model: str, f: float, cx: float, cy: float, k: Sequence[float] | None) -> Any:
    key = model.strip().lower().replace("-", "_")
    if key == "equidistant":
        return Equidistant(f, cx, cy)
    if key in ("kannala_brandt", "kb4"):
        kk = KB_WIDE if k is None else tuple(float(v) for v in k)
        return KannalaBrandt(f, f, cx, cy, kk)  # type: ignore[arg-type]
    raise ValueError(f"expected `model` 'equidistant' or 'kannala_brandt', got {model!r}")


def _focal_for_fov(
    model: str, fov_deg: float, radius_px: float, k: Sequence[float] | None
) -> float:
    theta = np.radians(fov_deg / 2.0)
    if model.strip().lower().replace("-", "_") == "equidistant":
        return radius_px / theta
    kk = KB_WIDE if k is None else tuple(k)
    td = theta * (1 + kk[0] * theta**2 + kk[1] * theta**4 + kk[2] * theta**6 + kk[3] * theta**8)
    return radius_px / td


def make_ring_rig(
    n: int,
    *,
    fov_deg: float = 190.0,
    image_size: tuple[int, int] = (480, 320),
    radius: float = 0.0,
    pitch_deg: float = 0.0,
    model: str = "equidistant",
    k: Sequence[float] | None = None,
    yaw0_deg: float = 0.0,
    circle_fill: float = 1.0,
) -> SurroundRig:
    """``n`` identical cameras evenly spaced in yaw on a ring of ``radius`` metres.

    Parameters
    ----------
    n : int
        Number of cameras (2 to 12).
    fov_deg : float, keyword-only
        Field of view (full angle) of every lens; the focal length puts the edge of that
        field at ``circle_fill`` times half the image width.
    image_size : (width, height), keyword-only
    radius : float, keyword-only
        Distance of the cameras from the rig's centre (0: one common centre, the cameras
        only turn: cylinder images of neighbours differ by a pure shift).
    pitch_deg : float, keyword-only
        Every camera pitched down by this angle.
    model : {'equidistant', 'kannala_brandt'}, keyword-only
    k : 4 floats, keyword-only, optional
        Kannala-Brandt coefficients (default :data:`KB_WIDE`).
    yaw0_deg : float, keyword-only
        Yaw of camera 0 (the others follow at ``360 / n`` degree steps, turning right).
    circle_fill : float, keyword-only

    Examples
    --------
    >>> rig = make_ring_rig(4, fov_deg=123.0)
    >>> rig.n, rig.yaws_deg.tolist(), round(rig.cameras[0].f, 3)
    (4, [0.0, 90.0, 180.0, 270.0], 223.593)
    """
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or not 2 <= n <= 12:
        raise ValueError(f"expected `n` cameras as an int from 2 to 12, got {n!r}")
    fov = check_positive(fov_deg, name="fov_deg")
    if fov > 240:
        raise ValueError(f"expected `fov_deg` <= 240, got {fov}")
    w, h = check_image_size(image_size)
    r = check_positive(radius, name="radius", allow_zero=True)
    f = _focal_for_fov(model, fov, circle_fill * w / 2.0, k)
    cx, cy = (w - 1) / 2.0, (h - 1) / 2.0
    yaws: NDArray[np.float64] = float(yaw0_deg) + 360.0 / n * np.arange(n, dtype=float)
    pos = np.column_stack([r * np.sin(np.radians(yaws)), np.zeros(n), r * np.cos(np.radians(yaws))])
    cams = tuple(_lens(model, f, cx, cy, k) for _ in range(n))
    return SurroundRig(
        cameras=cams,
        positions=pos,
        yaws_deg=yaws,
        pitches_deg=np.full(n, float(pitch_deg)),
        rolls_deg=np.zeros(n),
        image_size=(w, h),
        fov_deg=fov,
    )


def make_car_rig(
    *,
    length: float = 4.2,
    width: float = 1.8,
    fov_deg: float = 190.0,
    image_size: tuple[int, int] = (480, 320),
    pitch_deg: Sequence[float] = (15.0, 40.0, 30.0, 40.0),
    model: str = "kannala_brandt",
    k: Sequence[float] | None = None,
) -> SurroundRig:
    """Four pitched cameras on a car body: front bumper, right mirror, tailgate, left mirror.

    The rig's centre is the car's centre at camera height; the side cameras sit 0.9 m
    ahead of it (on the mirrors). Names ``front, right, back, left``; yaws 0, 90, 180, 270.

    Examples
    --------
    >>> rig = make_car_rig()
    >>> rig.names, rig.positions[1].round(2).tolist()
    (('front', 'right', 'back', 'left'), [0.9, 0.0, 0.9])
    """
    w, h = check_image_size(image_size)
    L, W = check_positive(length, name="length"), check_positive(width, name="width")
    f = _focal_for_fov(model, check_positive(fov_deg, name="fov_deg"), w / 2.0, k)
    cx, cy = (w - 1) / 2.0, (h - 1) / 2.0
    pos = np.array([[0.0, 0.0, L / 2], [W / 2, 0.0, 0.9], [0.0, 0.0, -L / 2], [-W / 2, 0.0, 0.9]])
    pitch = np.asarray(pitch_deg, dtype=float).reshape(-1)
    if pitch.shape != (4,):
        raise ValueError(f"expected 4 pitch angles (front, right, back, left), got {pitch.shape}")
    return SurroundRig(
        cameras=tuple(_lens(model, f, cx, cy, k) for _ in range(4)),
        positions=pos,
        yaws_deg=np.array([0.0, 90.0, 180.0, 270.0]),
        pitches_deg=pitch,
        rolls_deg=np.zeros(4),
        image_size=(w, h),
        fov_deg=float(fov_deg),
        names=("front", "right", "back", "left"),
    )


@dataclass(frozen=True)
class SurroundScene:
    """What the rig sees (metres, rig frame; see :func:`make_surround_scene`)."""

    camera_height: float
    wall_distance: float
    wall_height: float
    board_distance: float
    board_azimuths_deg: tuple[float, ...]
    board_squares: tuple[int, int] = (8, 6)
    square_size: float = 0.15


def make_surround_scene(
    rig: SurroundRig,
    *,
    camera_height: float = 1.0,
    wall_distance: float = 6.0,
    wall_height: float = 2.5,
    board_distance: float = 3.0,
    square_size: float | None = None,
) -> SurroundScene:
    """Ground, walls and one checkerboard in the middle of every overlap.

    Parameters
    ----------
    rig : SurroundRig
        The boards stand at the azimuths halfway between neighbouring cameras' yaws.
    camera_height : float, keyword-only
        Height of the cameras above the ground (the ground is ``y = camera_height``).
    wall_distance : float, keyword-only
        Radius of the ring of walls around the rig's centre (the "object distance").
    wall_height : float, keyword-only
    board_distance : float, keyword-only
        Distance of the boards' centres from the rig's centre (the "calibration plane");
        their centres are at camera height, facing the centre.
    square_size : float, keyword-only, optional
        Default: boards about as wide as 15 degrees seen from the centre.

    Examples
    --------
    >>> scene = make_surround_scene(make_ring_rig(4))
    >>> scene.board_azimuths_deg
    (45.0, 135.0, 225.0, 315.0)
    """
    yaws = np.asarray(rig.yaws_deg)
    nxt = np.roll(yaws, -1)
    gap = np.mod(nxt - yaws, 360.0)
    az = tuple(float(np.mod(y + g / 2, 360.0)) for y, g in zip(yaws, gap, strict=True))
    d = check_positive(board_distance, name="board_distance")
    sq = square_size if square_size is not None else 2 * d * np.tan(np.radians(7.5)) / 8
    return SurroundScene(
        camera_height=check_positive(camera_height, name="camera_height"),
        wall_distance=check_positive(wall_distance, name="wall_distance"),
        wall_height=check_positive(wall_height, name="wall_height"),
        board_distance=d,
        board_azimuths_deg=az,
        square_size=float(sq),
    )


def _board_frame(
    scene: SurroundScene, i: int
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Centre, right and down unit vectors of board ``i`` (facing the rig's centre)."""
    a = np.radians(scene.board_azimuths_deg[i])
    out = np.array([np.sin(a), 0.0, np.cos(a)])
    centre = scene.board_distance * out
    right = np.array([np.cos(a), 0.0, -np.sin(a)])  # seen from the centre: to the right
    down = np.array([0.0, 1.0, 0.0])
    return centre, right, down


def board_corners(scene: SurroundScene) -> list[NDArray[np.float64]]:
    """Inner corners of every board, ``(cols - 1) * (rows - 1)`` rig points each.

    Examples
    --------
    >>> c = board_corners(make_surround_scene(make_ring_rig(4)))
    >>> len(c), c[0].shape
    (4, (35, 3))
    """
    cols, rows = scene.board_squares
    s = scene.square_size
    out = []
    for i in range(len(scene.board_azimuths_deg)):
        c, r, d = _board_frame(scene, i)
        u = (np.arange(1, cols) - cols / 2) * s
        v = (np.arange(1, rows) - rows / 2) * s
        uu, vv = np.meshgrid(u, v)
        out.append(c + uu.reshape(-1, 1) * r + vv.reshape(-1, 1) * d)
    return out


# ------------------------------------------------------------------------------- rendering
def _dot(v: NDArray[np.float64], n: NDArray[np.float64]) -> NDArray[np.float64]:
    """Row-wise ``v @ n`` without BLAS."""
    return v[:, 0] * n[0] + v[:, 1] * n[1] + v[:, 2] * n[2]


_SKY = np.array([0.62, 0.78, 0.95], dtype=np.float32)
_GROUND_TINT = np.array([0.80, 0.78, 0.70], dtype=np.float32)
_WALL_TINT = np.array([0.85, 0.55, 0.45], dtype=np.float32)


def _ground_albedo(X: NDArray[np.float64], Z: NDArray[np.float64]) -> NDArray[np.float64]:
    chk = (np.floor(X / 0.5) + np.floor(Z / 0.5)) % 2
    ripple = np.sin(2 * np.pi * X / 1.3) * np.sin(2 * np.pi * Z / 0.9)
    return 0.35 + 0.3 * chk + 0.12 * ripple


def _wall_albedo(s: NDArray[np.float64], height: NDArray[np.float64]) -> NDArray[np.float64]:
    row = np.floor(height / 0.25)
    shift = 0.25 * (row % 2)
    brick_u = np.mod(s + shift, 0.5)
    brick_v = np.mod(height, 0.25)
    mortar = (brick_u < 0.04) | (brick_v < 0.03)
    tone = 0.55 + 0.25 * np.sin(3.1 * row + 1.7 * np.floor((s + shift) / 0.5))
    return np.where(mortar, 0.9, tone) * (0.85 + 0.15 * np.sin(2 * np.pi * s / 3.7))


def shade_rays(scene: SurroundScene, origin: ArrayLike, d: ArrayLike) -> NDArray[np.float32]:
    """Colour (RGB in [0, 1]) the scene gives rays ``origin + t d``: the truth of any view.

    Parameters
    ----------
    scene : SurroundScene
    origin : (3,) array_like
        Where the rays start (rig frame, metres).
    d : (N, 3) array_like
        Unit ray directions (rig frame); NaN rows are black.

    Returns
    -------
    (N, 3) ndarray of float32

    Examples
    --------
    >>> scene = make_surround_scene(make_ring_rig(4))
    >>> shade_rays(scene, [0.0, 0.0, 0.0], [[0.0, -1.0, 0.0], [0.0, 1.0, 0.0]]).shape
    (2, 3)
    """
    origin = np.asarray(origin, dtype=float).reshape(3)
    d = np.asarray(d, dtype=float).reshape(-1, 3)
    N = d.shape[0]
    colour = np.zeros((N, 3), dtype=np.float32)
    live = np.flatnonzero(np.all(np.isfinite(d), axis=1))
    dd = d[live]
    h = scene.camera_height
    ox, oy, oz = origin
    dx, dy, dz = dd[:, 0], dd[:, 1], dd[:, 2]
    # ground y = h
    with np.errstate(divide="ignore", invalid="ignore"):
        t_best = np.where(dy > 1e-12, (h - oy) / dy, np.inf)
    kind = np.where(np.isfinite(t_best), 1, 0).astype(np.int8)  # 0 sky 1 ground 2 wall 3 board
    # wall: |o_xz + t d_xz| = D, the far root (the rig is inside the ring)
    a = dx * dx + dz * dz
    b = 2 * (ox * dx + oz * dz)
    c = ox * ox + oz * oz - scene.wall_distance**2
    disc = np.maximum(b * b - 4 * a * c, 0.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        tw = (-b + np.sqrt(disc)) / (2 * a)
    yw = oy + tw * dy
    wall = (a > 1e-15) & (tw > 0) & (yw <= h) & (yw >= h - scene.wall_height) & (tw < t_best)
    t_best = np.where(wall, tw, t_best)
    kind[wall] = 2
    cols, rows = scene.board_squares
    sq = scene.square_size
    board_val = np.zeros(dd.shape[0], dtype=np.float32)
    half = 0.5 * np.hypot(cols + 1, rows + 1) * sq
    for i in range(len(scene.board_azimuths_deg)):
        cen, right, down = _board_frame(scene, i)
        normal = np.cross(right, down)  # points away from the rig's centre
        to_c = cen - origin
        dist = float(np.linalg.norm(to_c))
        cos_lim = np.cos(min(np.pi / 2, np.arcsin(min(1.0, half / max(dist, 1e-9))) + 0.05))
        cand = np.flatnonzero(_dot(dd, to_c / max(dist, 1e-9)) > cos_lim)
        if cand.size == 0:
            continue
        dc = dd[cand]
        denom = _dot(dc, normal)
        with np.errstate(divide="ignore", invalid="ignore"):
            tb = np.where(np.abs(denom) > 1e-12, (to_c @ normal) / denom, np.inf)
        hit = dc * tb[:, None] - to_c
        u = _dot(hit, right) / sq + cols / 2
        v = _dot(hit, down) / sq + rows / 2
        inside = (tb > 0) & (u >= -0.5) & (u <= cols + 0.5) & (v >= -0.5) & (v <= rows + 0.5)
        closer = inside & (tb < t_best[cand])
        idx = cand[closer]
        t_best[idx] = tb[closer]
        kind[idx] = 3
        uu, vv = u[closer], v[closer]
        inner = (uu >= 0) & (uu < cols) & (vv >= 0) & (vv < rows)
        dark = inner & ((np.floor(uu) + np.floor(vv)) % 2 == 0)
        board_val[idx] = np.where(dark, 0.08, 0.92)
    col = np.empty((dd.shape[0], 3), dtype=np.float32)
    g = kind == 1
    X, Z = ox + t_best[g] * dx[g], oz + t_best[g] * dz[g]
    col[g] = _ground_albedo(X, Z).astype(np.float32)[:, None] * _GROUND_TINT
    wl = kind == 2
    s_arc = scene.wall_distance * np.arctan2(ox + tw[wl] * dx[wl], oz + tw[wl] * dz[wl])
    col[wl] = _wall_albedo(s_arc, h - yw[wl]).astype(np.float32)[:, None] * _WALL_TINT
    bd = kind == 3
    col[bd] = board_val[bd, None]
    sky = kind == 0
    col[sky] = _SKY * (0.85 + 0.15 * np.clip(-dy[sky], 0, 1)).astype(np.float32)[:, None]
    colour[live] = col
    return colour


def render_surround(
    rig: SurroundRig,
    scene: SurroundScene,
    *,
    gains: Sequence[float] | None = None,
    supersample: int = 2,
    noise_std: float = 0.0,
    rng: np.random.Generator | int | None = None,
) -> list[NDArray[np.uint8]]:
    r"""Render every camera's image of the scene (RGB, uint8).

    Parameters
    ----------
    rig : SurroundRig
    scene : SurroundScene
    gains : sequence of n floats, keyword-only, optional
        Per-camera exposure gain (1 = nominal): the brightness mismatch feathering hides.
    supersample : int, keyword-only
        ``supersample x supersample`` rays per pixel, averaged (anti-aliasing).
    noise_std : float, keyword-only
        Gaussian noise in grey levels (needs ``rng``).
    rng : Generator or int, keyword-only, optional

    Returns
    -------
    list of n (height, width, 3) ndarray of uint8
        Outside the field stop the image is black.

    Notes
    -----
    Each ray (the lens model's ``unproject`` of a sub-pixel position) is intersected with
    the ground plane, the wall cylinder and the boards; the nearest hit's texture is taken.
    Pixel (0, 0) is the centre of the top-left pixel.

    Examples
    --------
    >>> rig = make_ring_rig(3, image_size=(60, 40))
    >>> imgs = render_surround(rig, make_surround_scene(rig), supersample=1)
    >>> len(imgs), imgs[0].shape, imgs[0].dtype
    (3, (40, 60, 3), dtype('uint8'))
    """
    if (
        isinstance(supersample, bool)
        or not isinstance(supersample, (int, np.integer))
        or not 1 <= supersample <= 8
    ):
        raise ValueError(f"expected `supersample` as an int in 1..8, got {supersample!r}")
    g = np.ones(rig.n) if gains is None else np.asarray(gains, dtype=float).reshape(-1)
    if g.shape != (rig.n,) or np.any(g <= 0):
        raise ValueError(f"expected {rig.n} positive `gains`, got {gains!r}")
    noise = check_positive(noise_std, name="noise_std", allow_zero=True)
    if noise > 0 and rng is None:
        raise ValueError("`noise_std` > 0 needs `rng`")
    gen = check_rng(rng) if noise > 0 else None
    w, h = rig.image_size
    offs = (np.arange(supersample) + 0.5) / supersample - 0.5
    jj, ii = np.meshgrid(np.arange(w, dtype=float), np.arange(h, dtype=float))
    out = []
    for k in range(rig.n):
        acc = np.zeros((h * w, 3), dtype=np.float32)
        R_rig_cam = rig.R_cam_rig(k).T
        for dy in offs:
            for dx in offs:
                q = np.column_stack([(jj + dx).ravel(), (ii + dy).ravel()])
                v = rig.cameras[k].unproject(q, invalid="nan")
                theta = np.degrees(np.arccos(np.clip(v[:, 2], -1.0, 1.0)))
                v[~(theta <= rig.max_theta_deg)] = np.nan
                acc += shade_rays(scene, rig.positions[k], _times_T(v, R_rig_cam))
        img = acc.reshape(h, w, 3) / np.float32(supersample**2) * np.float32(255.0 * g[k])
        if gen is not None:
            img = img + gen.normal(0.0, noise, img.shape).astype(np.float32)
        out.append(np.clip(np.rint(img), 0, 255).astype(np.uint8))
    return out


def overlap_matches(
    rig: SurroundRig,
    points: Sequence[ArrayLike],
    *,
    noise_px: float = 0.0,
    outliers: int = 0,
    rng: np.random.Generator | int | None = None,
) -> list[tuple[NDArray[np.float64], NDArray[np.float64]]]:
    """Pixels of rig points seen by both neighbours: one ``(q_k, q_{k+1})`` pair per overlap.

    Parameters
    ----------
    rig : SurroundRig
    points : list of n (M_k, 3) array_like
        Candidate points of overlap ``k`` (e.g. :func:`board_corners`); only those both
        camera ``k`` and camera ``(k + 1) mod n`` see are kept.
    noise_px : float, keyword-only
        Gaussian noise added to every pixel (needs ``rng``).
    outliers : int, keyword-only
        Wrong matches per overlap: that many rows of the second camera's pixels are replaced
        by random positions inside its image (needs ``rng``).
    rng : Generator or int, keyword-only, optional

    Returns
    -------
    list of n (q_k, q_next) pairs of (N_k, 2) fisheye pixels

    Examples
    --------
    >>> rig = make_ring_rig(4)
    >>> m = overlap_matches(rig, board_corners(make_surround_scene(rig)))
    >>> len(m), m[0][0].shape
    (4, (35, 2))
    """
    if len(points) != rig.n:
        raise ValueError(f"expected one point set per overlap ({rig.n}), got {len(points)}")
    noise = check_positive(noise_px, name="noise_px", allow_zero=True)
    gen = check_rng(rng) if (noise > 0 or outliers) else None
    if gen is None and (noise > 0 or outliers):
        raise ValueError("noise or outliers need `rng`")
    w, h = rig.image_size
    out = []
    for k in range(rig.n):
        nxt = (k + 1) % rig.n
        qa, sa = rig.project(k, points[k])
        qb, sb = rig.project(nxt, points[k])
        both = sa & sb
        qa, qb = qa[both].copy(), qb[both].copy()
        if gen is not None:
            if noise > 0:
                qa += gen.normal(0.0, noise, qa.shape)
                qb += gen.normal(0.0, noise, qb.shape)
            m = min(int(outliers), qa.shape[0])
            if m:
                rows = gen.choice(qa.shape[0], size=m, replace=False)
                qb[rows] = gen.uniform([0.0, 0.0], [w - 1.0, h - 1.0], (m, 2))
        out.append((qa, qb))
    return out
