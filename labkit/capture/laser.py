r"""A virtual galvo laser scanner with ground truth.

The laser-plane model is :class:`labkit.models.laser.LaserPlaneModel` (re-exported here);
the stripes are drawn by :mod:`labkit.synthetic.laser`.

:class:`VirtualScanner` puts that model together with a :class:`~labkit.capture.SimulatedGalvo`
(the real protocol over a pty), a flat target on a simulated linear stage, and a
:class:`~labkit.capture.VirtualCamera` that renders the stripe where the laser plane meets
the target, so :func:`~labkit.capture.scan` records the paper's experiment with ground truth.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from labkit._validate import check_positive, check_vector
from labkit.capture.virtual import VirtualCamera, camera_model_dict, default_camera
from labkit.geometry import R_from_euler, RigidTransform
from labkit.models.laser import LaserPlaneModel
from labkit.synthetic import RayCache
from labkit.synthetic.laser import render_stripe_image, stripe_truth

__all__ = [
    "LaserPlaneModel",
    "StripeScene",
    "BenchStripeScene",
    "SimulatedStage",
    "VirtualScanner",
]


class SimulatedStage:
    """A linear stage that moves instantly; :attr:`position` in mm along its axis."""

    def __init__(self, position: float = 0.0, *, limits: tuple[float, float] = (-1e3, 1e3)) -> None:
        self.position = float(position)
        self.limits = (float(limits[0]), float(limits[1]))
        self.moves: list[float] = []

    def move_to(self, position: float) -> float:
        """Move to ``position`` (mm); return where the stage is."""
        p = float(position)
        if not self.limits[0] <= p <= self.limits[1]:
            raise ValueError(f"stage position {p} outside its limits {self.limits}")
        self.position = p
        self.moves.append(p)
        return p

    def info(self) -> dict[str, Any]:
        """JSON-ready description for a manifest."""
        return {"kind": "simulated-stage", "limits": list(self.limits)}


@dataclass
class StripeScene:
    """A laser stripe on a flat target (a chessboard texture dimmed to ``ambient``).

    The pose is ``(volts, position)``: the control voltage and the stage position. The target
    plane is ``T_cam_target0`` moved by ``position * stage_axis`` (camera frame, unit vector).
    Each pixel ray meets the target at ``p``; the laser adds
    ``peak * exp(-(n . p - d)^2 / (2 sigma^2))`` with ``sigma = sheet_sigma``.
    """

    laser: LaserPlaneModel
    T_cam_target0: RigidTransform
    stage_axis: ArrayLike = (0.0, 0.0, 1.0)
    pattern_size: tuple[int, int] = (9, 6)
    square_size: float = 25.0
    sheet_sigma: float = 1.0
    peak: float = 220.0
    ambient: float = 0.25
    noise_std: float = 0.0
    supersample: int = 2
    n_truth: int = 50
    _rays: RayCache | None = field(default=None, repr=False)

    def __post_init__(self) -> None:
        a = check_vector(self.stage_axis, 3, name="stage_axis")
        self.stage_axis = a / np.linalg.norm(a)
        check_positive(self.sheet_sigma, name="sheet_sigma")

    def T_cam_target(self, position: float) -> RigidTransform:
        """Target pose at a stage position."""
        T0 = self.T_cam_target0
        return RigidTransform(T0.R, T0.t + position * np.asarray(self.stage_axis, dtype=float))

    def stripe_truth(self, volts: float, position: float) -> dict[str, Any]:
        """Sample the true 3-D line where the laser plane meets the target."""
        truth = stripe_truth(
            self.laser,
            self.T_cam_target(position),
            volts,
            self.pattern_size,
            self.square_size,
            n=self.n_truth,
        )
        truth["position"] = float(position)
        return truth

    def render(
        self, camera: Any, pose: Any, image_size: tuple[int, int], rng: np.random.Generator | None
    ) -> tuple[NDArray[np.uint8], dict[str, Any]]:
        """Render the stripe at ``pose = (volts, position)``; truth includes the stripe line."""
        volts, position = (float(v) for v in pose)
        if self._rays is None or self._rays.image_size != tuple(image_size):
            self._rays = RayCache(camera, image_size, self.supersample)
        image = render_stripe_image(
            self._rays,
            self.laser,
            self.T_cam_target(position),
            volts,
            self.pattern_size,
            self.square_size,
            sheet_sigma=self.sheet_sigma,
            peak=self.peak,
            ambient=self.ambient,
            noise_std=self.noise_std,
            rng=rng,
        )
        truth = self.stripe_truth(volts, position)
        pts = truth["stripe_points_cam"]
        truth["stripe_px"] = camera.project(pts, invalid="nan") if len(pts) else np.empty((0, 2))
        return image, truth


class BenchStripeScene:
    """The stripes of a :class:`labkit.synthetic.galvo.GalvoBench` as a VirtualCamera scene.

    The pose is ``(volts, position)``: the voltage the galvo applies and the stage reading.
    Frames come from :meth:`~labkit.synthetic.galvo.GalvoBench.render_stripe` (the mirror's
    physics, the D/A gain, the stage's real direction); the truth holds the true sheet.
    """

    def __init__(self, bench: Any, *, noise_std: float = 0.0) -> None:
        self.bench = bench
        self.noise_std = float(noise_std)

    def render(
        self, camera: Any, pose: Any, image_size: tuple[int, int], rng: np.random.Generator | None
    ) -> tuple[NDArray[np.uint8], dict[str, Any]]:
        """Render the stripe at ``pose = (volts, position)``."""
        volts, position = (float(v) for v in pose)
        if tuple(image_size) != tuple(self.bench.image_size):
            raise ValueError(
                f"this bench renders {self.bench.image_size} frames, asked for {image_size}"
            )
        image = self.bench.render_stripe(volts, position, noise_std=self.noise_std, rng=rng)
        n, d = self.bench.plane_world(volts)
        truth = {
            "volts": volts,
            "position": position,
            "angle_deg": float(self.bench.angle_deg(volts)[0]),
            "plane_world": [*np.asarray(n).tolist(), float(d)],
            "stripe_px": self.bench.stripe_pixels(volts, position),
        }
        return image, truth


class VirtualScanner:
    """The seed's bench in software: camera, galvo (on a real pty), laser plane, stage, target.

    Use :attr:`port` with a :class:`~labkit.capture.GalvoController`, :attr:`camera` as the
    camera and :attr:`stage` as the stage of :func:`~labkit.capture.scan`; each frame shows the
    stripe at the voltage the simulated galvo is *actually* applying and the stage position,
    and ``camera.last_truth`` holds the true plane and stripe.

    Examples
    --------
    >>> from labkit.capture import GalvoController
    >>> with VirtualScanner(image_size=(160, 120)) as bench:
    ...     with GalvoController(bench.port, timeout_s=1.0) as galvo:
    ...         _ = galvo.set_voltage(2.0)
    ...         img = bench.camera.read()
    ...     print(img.shape, round(bench.camera.last_truth["angle_deg"], 2))
    (120, 160) 2.09
    """

    def __init__(
        self,
        *,
        camera_model: Any = None,
        image_size: tuple[int, int] = (640, 480),
        laser: LaserPlaneModel | None = None,
        T_cam_target0: RigidTransform | None = None,
        stage_axis: ArrayLike = (0.0, 0.0, 1.0),
        latency_s: float = 0.0,
        noise_std: float = 0.0,
        rng: np.random.Generator | int | None = None,
        bench: Any = None,
        **scene_options: Any,
    ) -> None:
        from labkit.capture.simulated_galvo import SimulatedGalvo

        if bench is not None:  # a labkit.synthetic.galvo bench (or the name of one)
            if isinstance(bench, str):
                from labkit.synthetic.galvo import make_galvo_bench

                bench = make_galvo_bench(bench)
            self.bench: Any = bench
            self.camera_model = bench.camera
            self.scene: Any = BenchStripeScene(bench, noise_std=noise_std)
            self.galvo = SimulatedGalvo(latency_s=latency_s)
            self.stage = SimulatedStage()
            self.camera = VirtualCamera(
                self.camera_model, self.scene, self._state, image_size=bench.image_size, rng=rng
            )
            return
        self.bench = None
        self.camera_model = camera_model or default_camera(image_size, fov_deg=50.0)
        if laser is None:
            # galvo 150 mm to the right of the camera, shaft vertical, plane facing the camera's x
            R = R_from_euler("y", [-20.0], degrees=True)
            laser = LaserPlaneModel(
                RigidTransform(R, np.array([150.0, 0.0, 0.0])), volts_per_deg=0.958
            )
        if T_cam_target0 is None:
            s = scene_options.get("square_size", 25.0)
            cols, rows = scene_options.get("pattern_size", (9, 6))
            centre = np.array([(cols - 1) * s / 2, (rows - 1) * s / 2, 0.0])
            R = R_from_euler("x", [10.0], degrees=True)
            T_cam_target0 = RigidTransform(R, np.array([0.0, 0.0, 450.0]) - R @ centre)
        self.scene = StripeScene(
            laser, T_cam_target0, stage_axis, noise_std=noise_std, **scene_options
        )
        self.galvo = SimulatedGalvo(latency_s=latency_s)
        self.stage = SimulatedStage()
        self.camera = VirtualCamera(
            self.camera_model, self.scene, self._state, image_size=image_size, rng=rng
        )

    def _state(self, i: int) -> tuple[float, float]:
        return (self.galvo.voltage, self.stage.position)

    @property
    def port(self) -> str:
        """The simulated galvo's pty path."""
        return self.galvo.port

    @property
    def laser(self) -> LaserPlaneModel:
        """The true laser-plane model (the default bench; a galvo bench has :attr:`bench`)."""
        return self.scene.laser

    def truth(self) -> dict[str, Any]:
        """JSON-ready ground truth of the bench (for a manifest)."""
        if self.bench is not None:
            return {"galvo_bench": self.bench.truth()}
        return {
            "laser": self.laser.as_dict(),
            "T_cam_target0": self.scene.T_cam_target0.as_matrix().tolist(),
            "stage_axis_cam": np.asarray(self.scene.stage_axis, dtype=float).tolist(),
            "camera": camera_model_dict(self.camera_model),
        }

    def close(self) -> None:
        """Stop the simulated galvo and close the camera."""
        self.camera.close()
        self.galvo.close()

    def __enter__(self) -> VirtualScanner:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
