"""A virtual camera: renders a scene through a known camera model, with ground truth.

:class:`VirtualCamera` is a :class:`~labkit.capture.Camera` (same ``read``/``frames``/context
manager) whose frames are rendered, so every lab and test runs without hardware and knows the
truth behind each frame (:attr:`VirtualCamera.last_truth`). A *scene* turns a *pose* into an
image:

- :class:`BoardScene` — a chessboard at ``T_cam_board`` (``labkit.synthetic.render_board_image``
  when available, else a ray-cast renderer here);
- :class:`StarFieldScene` — stars (unit directions in the sky frame) seen at ``R_cam_sky``;
- :class:`~labkit.capture.laser.StripeScene` — a laser stripe on a flat target.

Poses are *scripted* (a sequence, ending the stream when exhausted), *live* (a callable
``f(i)`` asked at every frame, e.g. reading a widget or a simulated galvo) or *interactive*
(``poses=None``; assign :attr:`VirtualCamera.pose` between reads).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from labkit._validate import check_image_size, check_pattern_size, check_positive, check_rng
from labkit.capture.camera import Camera, CameraError, EndOfStream
from labkit.geometry import R_from_euler, RigidTransform

__all__ = [
    "VirtualCamera",
    "BoardScene",
    "StarFieldScene",
    "RayCache",
    "coverage_poses",
    "default_camera",
]


def default_camera(
    image_size: tuple[int, int] = (640, 480), fov_deg: float = 60.0, distortion: Any = None
) -> Any:
    """Make a square-pixel pinhole camera with the given horizontal field of view.

    Examples
    --------
    >>> round(default_camera().fx, 1)
    554.3
    """
    from labkit.models import BrownConrady, PinholeCamera

    w, h = check_image_size(image_size)
    f = (w / 2) / math.tan(math.radians(fov_deg) / 2)
    if distortion == "mild":
        distortion = BrownConrady(k1=-0.12, k2=0.03, p1=0.0005, p2=-0.0003, k3=0.0)
    return PinholeCamera(f, f, (w - 1) / 2, (h - 1) / 2, distortion=distortion, image_size=(w, h))


class RayCache:
    """Unit rays of every (sub)pixel of a camera, computed once.

    ``rays`` has shape ``(H * ss, W * ss, 3)``; sub-sample ``(i, j)`` of pixel ``(u, v)`` sits
    at ``(u + (j + 0.5)/ss - 0.5, v + (i + 0.5)/ss - 0.5)`` (pixel centres at integers).
    Pixels the model cannot unproject (outside a fisheye's image circle) are NaN.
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
    xy: NDArray[np.float64],
    pattern_size: tuple[int, int],
    square_size: float,
    *,
    white: float = 1.0,
    black: float = 0.1,
    background: float = 0.35,
) -> NDArray[np.float64]:
    """Albedo of a chessboard whose inner corners are at ``(i s, j s)``, ``i < cols, j < rows``.

    The squares cover ``[-s, cols s] x [-s, rows s]`` with a white margin of one square.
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


def _to_uint8(
    img: NDArray[np.float64], noise_std: float, rng: np.random.Generator | None
) -> NDArray[np.uint8]:
    if noise_std > 0:
        if rng is None:
            raise ValueError("noise_std > 0 needs an `rng` (np.random.default_rng(seed))")
        img = img + rng.normal(0.0, noise_std, img.shape)
    return np.clip(np.rint(img), 0, 255).astype(np.uint8)


@dataclass
class BoardScene:
    """A chessboard at pose ``T_cam_board`` (inner corners in OpenCV order, z = 0).

    Parameters
    ----------
    pattern_size : (cols, rows)
        Inner corners.
    square_size : float
        Square side in world units (mm, say).
    blur_px, noise_std : float
        Gaussian blur (pixels) and image noise (grey levels).
    supersample : int
        Sub-samples per pixel side (anti-aliasing).
    use_synthetic : bool
        Render with ``labkit.synthetic.render_board_image`` (the kit's reference renderer,
        used when importable) or with the built-in ray caster here, which caches each
        pixel's ray per camera: with ``supersample=1`` it renders a 640x480 frame in about
        25 ms (live previews, the demo); both are exact for any model with ``unproject``.
    """

    pattern_size: tuple[int, int] = (9, 6)
    square_size: float = 25.0
    blur_px: float = 0.0
    noise_std: float = 0.0
    supersample: int = 2
    use_synthetic: bool = True
    _rays: RayCache | None = field(default=None, repr=False)

    def __post_init__(self) -> None:
        self.pattern_size = check_pattern_size(self.pattern_size)
        self.square_size = check_positive(self.square_size, name="square_size")

    @property
    def board_points(self) -> NDArray[np.float64]:
        """``(N, 3)`` inner corners in the board frame, OpenCV order (x fastest)."""
        cols, rows = self.pattern_size
        jj, ii = np.mgrid[0:rows, 0:cols]
        return np.column_stack([ii.ravel(), jj.ravel(), np.zeros(ii.size)]) * self.square_size

    def render(
        self, camera: Any, pose: Any, image_size: tuple[int, int], rng: np.random.Generator | None
    ) -> tuple[NDArray[np.uint8], dict[str, Any]]:
        """Render one frame; the truth holds ``T_cam_board`` and the true corner pixels."""
        if not isinstance(pose, RigidTransform):
            raise TypeError(
                f"a BoardScene pose is a RigidTransform T_cam_board, got {type(pose).__name__}"
            )
        corners = camera.project(pose.apply(self.board_points), invalid="nan")
        image = None
        if self.use_synthetic:
            try:
                from labkit.synthetic import render_board_image
            except ImportError:
                render_board_image = None
            if render_board_image is not None:
                image, corners = render_board_image(
                    camera,
                    pose,
                    self.pattern_size,
                    self.square_size,
                    image_size=image_size,
                    supersample=max(1, self.supersample),
                    blur_px=self.blur_px,
                    noise_std=self.noise_std,
                    rng=rng,
                )
        if image is None:
            if self._rays is None or self._rays.image_size != image_size:
                self._rays = RayCache(camera, image_size, self.supersample)
            xy, hit, _ = self._rays.hit_plane(pose)
            albedo = np.where(hit, checker_albedo(xy, self.pattern_size, self.square_size), 0.2)
            img = self._rays.downsample(albedo) * 230.0 + 10.0
            if self.blur_px > 0:
                import cv2

                img = cv2.GaussianBlur(img, (0, 0), self.blur_px)
            image = _to_uint8(img, self.noise_std, rng)
        truth = {
            "T_cam_board": pose.as_matrix().tolist(),
            "corners_px": np.asarray(corners, dtype=np.float64),
        }
        return image, truth


@dataclass
class StarFieldScene:
    """Stars (unit directions in the sky frame) seen at ``R_cam_sky``; brightness from magnitude.

    A star of magnitude ``m`` gets peak ``peak * 10 ** (-0.4 (m - mag_ref))`` grey levels in a
    Gaussian spot of ``psf_sigma_px``; stars fainter than ``mag_limit`` are not drawn.
    """

    directions: ArrayLike
    magnitudes: ArrayLike
    psf_sigma_px: float = 1.2
    peak: float = 250.0
    mag_ref: float = 1.0
    mag_limit: float = 6.0
    background: float = 8.0
    noise_std: float = 0.0

    def __post_init__(self) -> None:
        from labkit._validate import check_points, check_vector

        d = check_points(self.directions, 3, name="directions")
        self.directions = d / np.linalg.norm(d, axis=1, keepdims=True)
        self.magnitudes = check_vector(self.magnitudes, d.shape[0], name="magnitudes")

    def render(
        self, camera: Any, pose: Any, image_size: tuple[int, int], rng: np.random.Generator | None
    ) -> tuple[NDArray[np.uint8], dict[str, Any]]:
        """Render the visible stars; the truth holds their indices and true pixels."""
        R = pose.R if isinstance(pose, RigidTransform) else np.asarray(pose, dtype=np.float64)
        w, h = image_size
        v_cam = self.directions @ R.T
        bright = self.magnitudes <= self.mag_limit
        q = camera.project(v_cam, invalid="nan")
        inside = bright & np.all(np.isfinite(q), axis=1)
        inside &= (q[:, 0] > -0.5) & (q[:, 0] < w - 0.5) & (q[:, 1] > -0.5) & (q[:, 1] < h - 0.5)
        img = np.full((h, w), float(self.background))
        r = int(math.ceil(4 * self.psf_sigma_px))
        idx = np.flatnonzero(inside)
        for i in idx:
            u, v = q[i]
            u0, v0 = int(round(u)), int(round(v))
            xs = np.arange(max(0, u0 - r), min(w, u0 + r + 1))
            ys = np.arange(max(0, v0 - r), min(h, v0 + r + 1))
            amp = self.peak * 10 ** (-0.4 * (self.magnitudes[i] - self.mag_ref))
            r2 = (xs[None, :] - u) ** 2 + (ys[:, None] - v) ** 2
            g = np.exp(-r2 / (2 * self.psf_sigma_px**2))
            img[ys[0] : ys[-1] + 1, xs[0] : xs[-1] + 1] += amp * g
        truth = {"R_cam_sky": R.tolist(), "star_index": idx, "stars_px": q[idx]}
        return _to_uint8(img, self.noise_std, rng), truth


class VirtualCamera(Camera):
    """A camera whose frames are rendered from a scene through a known camera model.

    Parameters
    ----------
    camera : camera model
        Anything with ``project``/``unproject`` (``PinholeCamera``, a fisheye model).
    scene : BoardScene, StarFieldScene, StripeScene, ...
        Has ``render(camera, pose, image_size, rng) -> (image, truth)``.
    poses : sequence, callable or None
        Scripted poses (the stream ends after the last, unless ``loop``), a callable
        ``f(frame_index) -> pose`` (returning None ends the stream), or None: the current
        :attr:`pose` is rendered at every read.
    image_size : (width, height), optional
        Defaults to ``camera.image_size``.
    rng : Generator or int, optional
        For image noise.
    fps : float, optional
        Pace reads like a real camera (None: as fast as rendering goes).
    fail_after : int, optional
        Fault injection: after this many frames, reads raise `CameraError` as if the camera
        were unplugged.

    Examples
    --------
    >>> from labkit.geometry import RigidTransform
    >>> cam = default_camera((160, 120))
    >>> pose = RigidTransform.from_rvec_tvec([0.1, -0.2, 0.0], [-40.0, -30.0, 400.0])
    >>> with VirtualCamera(cam, BoardScene((4, 3), 20.0), [pose]) as vc:
    ...     img = vc.read()
    ...     print(img.shape, img.dtype, vc.last_truth["corners_px"].shape)
    (120, 160) uint8 (12, 2)
    """

    kind = "virtual"

    def __init__(
        self,
        camera: Any,
        scene: Any,
        poses: Sequence[Any] | Callable[[int], Any] | None = None,
        *,
        image_size: tuple[int, int] | None = None,
        rng: np.random.Generator | int | None = None,
        loop: bool = False,
        fps: float | None = None,
        fail_after: int | None = None,
        timeout_s: float = 5.0,
    ) -> None:
        super().__init__(f"virtual:{type(scene).__name__}", timeout_s=timeout_s)
        if not (hasattr(camera, "project") and hasattr(camera, "unproject")):
            raise TypeError(
                f"expected a camera model with project/unproject, got {type(camera).__name__}"
            )
        if not hasattr(scene, "render"):
            raise TypeError(f"expected a scene with a render() method, got {type(scene).__name__}")
        size = image_size if image_size is not None else getattr(camera, "image_size", None)
        if size is None:
            raise ValueError("give `image_size=(width, height)`: the camera model has none")
        self.camera = camera
        self.scene = scene
        self._size = check_image_size(size)
        self._poses = poses if callable(poses) or poses is None else list(poses)
        self.pose: Any = None
        self.rng = None if rng is None else check_rng(rng)
        self.loop = bool(loop)
        self.fps = None if fps is None else check_positive(fps, name="fps")
        self.fail_after = fail_after
        self.last_truth: dict[str, Any] | None = None
        self._last_time = 0.0

    @classmethod
    def demo(cls, what: str = "board", *, rng: int = 0) -> VirtualCamera:
        """Make a ready-made virtual camera: ``"board"`` (a 9x6 board at coaching poses).

        A 640x480 distortion-free pinhole camera (60 degree field of view) and the fast
        built-in renderer (no supersampling), so it runs at video rate; build a
        :class:`VirtualCamera` yourself for distortion, noise or blur.

        Examples
        --------
        >>> VirtualCamera.demo().read().shape
        (480, 640)
        """
        if what != "board":
            raise ValueError(f"unknown demo {what!r}; try 'board' (stripes: labkit.capture.laser)")
        cam = default_camera((640, 480))
        scene = BoardScene((9, 6), 25.0, supersample=1, use_synthetic=False)
        poses = coverage_poses(cam, scene.pattern_size, scene.square_size)
        return cls(cam, scene, poses, rng=rng)

    @property
    def size(self) -> tuple[int, int]:
        """``(width, height)`` of the rendered frames."""
        return self._size

    def _next_pose(self) -> Any:
        i = self.frame_index + 1
        if self._poses is None:
            if self.pose is None:
                raise CameraError("VirtualCamera has no pose: set `camera.pose = ...` first")
            return self.pose
        if callable(self._poses):
            pose = self._poses(i)
            if pose is None:
                raise EndOfStream(f"the pose source of {self.source} ended after {i} frame(s)")
            return pose
        if i >= len(self._poses):
            if not self.loop or not self._poses:
                raise EndOfStream(f"{self.source}: all {len(self._poses)} scripted poses shown")
            i %= len(self._poses)
        return self._poses[i]

    def _read(self) -> NDArray[np.uint8]:
        n = self.frame_index + 1
        if self.fail_after is not None and n >= self.fail_after:
            raise CameraError(
                f"{self.source} stopped delivering frames after {n} frame(s) "
                "(simulated unplug: fail_after)"
            )
        pose = self._next_pose()
        self.pose = pose
        if self.fps is not None:
            wait = self._last_time + 1.0 / self.fps - time.monotonic()
            if wait > 0:
                time.sleep(wait)
        self._last_time = time.monotonic()
        image, truth = self.scene.render(self.camera, pose, self._size, self.rng)
        self.last_truth = truth
        return image

    def info(self) -> dict[str, Any]:
        """Manifest entry, with the camera model (the ground truth intrinsics)."""
        return {
            **super().info(),
            "model": camera_model_dict(self.camera),
            "scene": type(self.scene).__name__,
        }


def camera_model_dict(camera: Any) -> dict[str, Any]:
    """Describe a camera model as JSON-ready data (for manifests)."""
    out: dict[str, Any] = {"type": type(camera).__name__}
    for name in ("fx", "fy", "cx", "cy", "skew", "f", "image_size"):
        if hasattr(camera, name):
            v = getattr(camera, name)
            out[name] = list(v) if isinstance(v, tuple) else v
    if hasattr(camera, "dist_coeffs"):
        out["dist_coeffs"] = [float(c) for c in camera.dist_coeffs]
    if hasattr(camera, "k") and not callable(camera.k):
        out["k"] = [float(c) for c in np.ravel(camera.k)]
    return out


def _pose_looking_at(
    camera: Any,
    board_pts: NDArray[np.float64],
    fit_pts: NDArray[np.float64],
    R: NDArray[np.float64],
    pixel: tuple[float, float],
    image_size: tuple[int, int],
    margin: float,
    z0: float,
) -> RigidTransform:
    """Place the board (rotation R) so its centre projects on ``pixel`` and ``fit_pts`` fit."""
    w, h = image_size
    centre = board_pts.mean(axis=0)
    board_pts = fit_pts
    ray = camera.unproject([pixel])[0]
    for z in z0 * 1.08 ** np.arange(60):
        t = z * ray / ray[2] - R @ centre
        T = RigidTransform(R, t)
        p = T.apply(board_pts)
        if np.any(p[:, 2] <= 0):
            continue
        q = camera.project(p, invalid="nan")
        if (
            np.all(np.isfinite(q))
            and q[:, 0].min() >= margin
            and q[:, 0].max() <= w - 1 - margin
            and q[:, 1].min() >= margin
            and q[:, 1].max() <= h - 1 - margin
        ):
            return T
    raise ValueError("cannot fit the board in the image at this tilt; use a smaller board")


def coverage_poses(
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
        ``T_cam_board`` for each frame; every board is fully inside the image.
    """
    size = check_image_size(image_size or camera.image_size)
    w, h = size
    cols, rows = check_pattern_size(pattern_size)
    jj, ii = np.mgrid[0:rows, 0:cols]
    sq = float(square_size)
    pts = np.column_stack([ii.ravel(), jj.ravel(), np.zeros(ii.size)]) * sq
    # fit the whole board, white border included: [-2s, (cols+1)s] x [-2s, (rows+1)s]
    xs = np.linspace(-2 * sq, (cols + 1) * sq, 12)
    ys = np.linspace(-2 * sq, (rows + 1) * sq, 12)
    outline = np.array(
        [(x, y, 0.0) for x in xs for y in (ys[0], ys[-1])]
        + [(x, y, 0.0) for y in ys for x in (xs[0], xs[-1])]
    )
    f = float(getattr(camera, "fx", getattr(camera, "f", w)))
    z0 = 0.5 * f * (cols + 3) * sq / w
    spots = [(0.5, 0.5), (0.2, 0.2), (0.8, 0.2), (0.2, 0.8), (0.8, 0.8)]
    tilts = [
        (0, 0, 0),
        (0, 0, 0),
        (0, 0, 0),
        (0, 0, 0),
        (0, 0, 0),
        (0, tilt_deg, 0),
        (0, -tilt_deg, 0),
        (tilt_deg, 0, 0),
        (-tilt_deg, 0, 0),
    ]
    centres = spots + [(0.5, 0.5)] * 4
    out = []
    for (ax, ay, az), (sx, sy) in zip(tilts, centres, strict=False):
        R = R_from_euler("xyz", [ax, ay, az], degrees=True)
        T = _pose_looking_at(
            camera, pts, outline, R, (sx * (w - 1), sy * (h - 1)), size, margin_px, z0
        )
        out.extend([T] * repeat)
    return out
