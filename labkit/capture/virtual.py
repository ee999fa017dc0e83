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

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from labkit._validate import check_image_size, check_pattern_size, check_positive, check_rng
from labkit.capture.camera import Camera, CameraError, EndOfStream
from labkit.geometry import RigidTransform
from labkit.synthetic import RayCache, make_camera, make_chessboard, render_board_image
from labkit.synthetic import make_coverage_poses as coverage_poses
from labkit.synthetic.images import render_board_raycast
from labkit.synthetic.sky import render_sky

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

    :func:`labkit.synthetic.make_camera` without jitter: ``distortion`` is None, a preset
    name of :data:`labkit.synthetic.DISTORTION_PRESETS` (``"mild"``, ``"strong"``) or a
    :class:`~labkit.models.BrownConrady`.

    Examples
    --------
    >>> round(default_camera().fx, 1)
    554.3
    """
    return make_camera(None, image_size=image_size, fov_deg=fov_deg, distortion=distortion)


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
        Render with :func:`labkit.synthetic.render_board_image` (the kit's reference
        renderer) or with :func:`labkit.synthetic.images.render_board_raycast`, which caches
        each pixel's ray per camera: with ``supersample=1`` it renders a 640x480 frame in
        about 25 ms (live previews, the demo); both are exact for any model with
        ``unproject``.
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
        return make_chessboard(self.pattern_size, self.square_size)

    def render(
        self, camera: Any, pose: Any, image_size: tuple[int, int], rng: np.random.Generator | None
    ) -> tuple[NDArray[np.uint8], dict[str, Any]]:
        """Render one frame; the truth holds ``T_cam_board`` and the true corner pixels."""
        if not isinstance(pose, RigidTransform):
            raise TypeError(
                f"a BoardScene pose is a RigidTransform T_cam_board, got {type(pose).__name__}"
            )
        if self.use_synthetic:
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
        else:
            if self._rays is None or self._rays.image_size != image_size:
                self._rays = RayCache(camera, image_size, self.supersample)
            image = render_board_raycast(
                self._rays,
                pose,
                self.pattern_size,
                self.square_size,
                blur_px=self.blur_px,
                noise_std=self.noise_std,
                rng=rng,
            )
            corners = camera.project(pose.apply(self.board_points), invalid="nan")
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
        """Render the visible stars; the truth holds their indices and true pixels.

        Through :func:`labkit.synthetic.sky.render_sky` with Gaussian spots sampled at the
        pixel centres (peak ``peak 10^(-0.4 (m - mag_ref))`` grey levels), no photon noise
        and 8-bit output.
        """
        R = pose.R if isinstance(pose, RigidTransform) else np.asarray(pose, dtype=np.float64)
        sky = render_sky(
            camera,
            self.directions,
            self.magnitudes,
            R,
            image_size,
            rng=rng if self.noise_std > 0 else None,
            psf_sigma_px=self.psf_sigma_px,
            psf="sampled",
            flux_mag0=self.peak * 10 ** (0.4 * self.mag_ref) * 2 * np.pi * self.psf_sigma_px**2,
            background=self.background,
            read_noise=self.noise_std,
            photon_noise=False,
            saturation=255,
            min_altitude_deg=None,
            max_theta_deg=None,
            max_magnitude=self.mag_limit,
            horizon_mask=False,
            noise=self.noise_std > 0,
        )
        truth = {"R_cam_sky": R.tolist(), "star_index": sky.star_index, "stars_px": sky.pixels}
        return sky.image.astype(np.uint8), truth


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
