"""Lab 06's scene: the PhaseSpace talk's cameras and numbers, beacons, a beacon-rig system.

Shared by the notebook, the exercise cases and the widget. Lengths in inches (the talk's
unit), angles in degrees.

- :data:`IDEAL` - the "ideal camera" of slide 9 (the start of every calibration).
- :data:`SLIDE10_PERCENT`, :data:`SLIDE11_PERCENT` - the talk's tables as printed.
- :data:`TRUE` - the "true camera", recovered from the slide-10 percentages (the lab's
  section 2 derives it; ``beta`` cannot be recovered, see :data:`ASSUMED_BETA`).
- :data:`BEACONS_WORLD`, :data:`CAMERA_MOUNT`, :data:`CAMERA_EULER_DEG` - eight beacons at
  known positions and the camera's mount (our choice: the talk does not give them).
- :data:`NOISE_SIGMA` - the reading noise of the noise study.
- :func:`make_rig_system` - a system of cameras watching a circular rig (section 5).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from labkit.calib.mocap_system import CircularRig, MocapSystem
from labkit.geometry import R_from_rvec, RigidTransform
from labkit.models.linear_sensor import SENSOR_PARAM_NAMES, LinearSensor, LinearSensorCamera

__all__ = [
    "PARAMS",
    "IDEAL_SENSORS",
    "IDEAL",
    "SLIDE10_PERCENT",
    "SLIDE11_PERCENT",
    "ASSUMED_BETA",
    "TRUE_SENSORS",
    "TRUE",
    "CAMERA_MOUNT",
    "CAMERA_EULER_DEG",
    "BEACONS_CAM",
    "BEACONS_WORLD",
    "NOISE_SIGMA",
    "SENSOR_HALF_LENGTH",
    "ideal_camera",
    "true_camera",
    "make_sensor",
    "make_beacons_cam",
    "look_at",
    "make_rig_system",
]

PARAMS: tuple[str, ...] = SENSOR_PARAM_NAMES

#: Slide 9, "Ideal camera" (alpha, beta in degrees; lengths in inches).
IDEAL_SENSORS: tuple[dict[str, float], dict[str, float]] = (
    {"alpha": -45.0, "beta": 0.0, "s_x": 1.77, "s_z": 0.100, "p_x": 1.77, "p_z": 1.81},
    {"alpha": 45.0, "beta": 0.0, "s_x": 1.77, "s_z": 0.100, "p_x": 1.77, "p_z": 1.81},
)

#: Slide 10, "Error (ideal)" in %, (sensor 1, sensor 2), as printed (beta: one value, 100.0).
SLIDE10_PERCENT: dict[str, tuple[str, str]] = {
    "alpha": ("5.263", "7.143"),
    "beta": ("100.0", "100.0"),
    "s_x": ("2.210", "1.724"),
    "s_z": ("4.762", "5.263"),
    "p_x": ("0.568", "1.667"),
    "p_z": ("0.556", "1.630"),
}

#: Slide 11, "Error (GLSDC)" in %, 5 noisy trials: (average, max), as printed.
SLIDE11_PERCENT: dict[str, tuple[str, str]] = {
    "alpha": ("0.003", "0.010"),
    "beta": ("0.343", "0.443"),
    "s_x": ("0.043", "0.101"),
    "s_z": ("2.896", "4.740"),
    "p_x": ("0.045", "0.100"),
    "p_z": ("0.160", "0.273"),
}

#: beta of the true camera (degrees). Not recoverable: against an ideal 0, any nonzero true
#: value gives "100.0 %". 1.5 degrees, a round number, gives about the talk's 0.34 % mean
#: error in the noise study (section 4).
ASSUMED_BETA: float = 1.5

#: The true camera recovered from slide 10 (the round candidate of each pair).
TRUE_SENSORS: tuple[dict[str, float], dict[str, float]] = (
    {"alpha": -47.5, "beta": ASSUMED_BETA, "s_x": 1.81, "s_z": 0.105, "p_x": 1.76, "p_z": 1.80},
    {"alpha": 42.0, "beta": ASSUMED_BETA, "s_x": 1.74, "s_z": 0.095, "p_x": 1.80, "p_z": 1.84},
)

#: Mounting point u0 (inches, world: x right, y away from the camera, z up).
CAMERA_MOUNT: NDArray[np.float64] = np.array([0.0, 0.0, 40.0])
#: Euler angles (degrees, scipy's extrinsic "xyz") of R = R_cam_world: the camera looks
#: along the world's +y, its x to the world's +x, its y (down) to the world's -z.
CAMERA_EULER_DEG: NDArray[np.float64] = np.array([90.0, 0.0, 0.0])

#: Eight beacons in the camera frame: two depths (40 and 80 in), four corners each,
#: +-0.2 of the depth to the sides (inside the sensors' field of view).
BEACONS_CAM: NDArray[np.float64] = np.array(
    [
        [sx * 0.2 * z, sy * 0.2 * z, z]
        for z in (40.0, 80.0)
        for sx, sy in ((-1, -1), (1, -1), (1, 1), (-1, 1))
    ]
)

#: The same beacons in the world (inches): u = u0 + R^T b.
BEACONS_WORLD: NDArray[np.float64] = np.array(
    [[b[0], b[2], CAMERA_MOUNT[2] - b[1]] for b in BEACONS_CAM]
)

#: Reading noise of the noise study (1 sigma, inches): 0.6 micrometre on the sensor.
NOISE_SIGMA: float = 0.6e-3 / 25.4

#: Half the length of a sensor (inches): readings beyond it miss the sensor.
SENSOR_HALF_LENGTH: float = 0.7


def _sensors(values: tuple[dict[str, float], ...]) -> tuple[LinearSensor, ...]:
    return tuple(LinearSensor(**v) for v in values)


def ideal_camera() -> LinearSensorCamera:
    """Return the slide-9 ideal camera on the scene's mount.

    Examples
    --------
    >>> ideal_camera().sensors[1].alpha
    45.0
    """
    return LinearSensorCamera.from_mount(
        _sensors(IDEAL_SENSORS), mount=CAMERA_MOUNT, euler_deg=CAMERA_EULER_DEG
    )


def true_camera() -> LinearSensorCamera:
    """Return the true camera (recovered values, :data:`ASSUMED_BETA`) on the scene's mount.

    Examples
    --------
    >>> true_camera().sensors[0].p_z
    1.8
    """
    return LinearSensorCamera.from_mount(
        _sensors(TRUE_SENSORS), mount=CAMERA_MOUNT, euler_deg=CAMERA_EULER_DEG
    )


IDEAL: LinearSensorCamera = ideal_camera()
TRUE: LinearSensorCamera = true_camera()


def make_sensor(
    rng: np.random.Generator, *, which: int | None = None, bias: float = 1.0
) -> NDArray[np.float64]:
    """Draw a random sensor's ``(6,)`` parameters near ideal sensor ``which`` (0, 1 or random).

    ``bias`` scales the departures from the ideal (up to 3 degrees in alpha, 2 in beta,
    0.04 in in the positions along the axis and the slit depth, 0.008 in in the sensor's).

    Examples
    --------
    >>> make_sensor(np.random.default_rng(0), which=1).shape
    (6,)
    """
    k = int(rng.integers(2)) if which is None else int(which)
    base = np.array([IDEAL_SENSORS[k][n] for n in PARAMS])
    step = np.array([3.0, 2.0, 0.04, 0.008, 0.04, 0.04]) * bias
    return base + rng.uniform(-1.0, 1.0, size=6) * step


def make_beacons_cam(
    rng: np.random.Generator, n: int, *, depth: tuple[float, float] = (30.0, 90.0)
) -> NDArray[np.float64]:
    """``(n, 3)`` beacons in the camera frame, in the field of view (+-0.2 of the depth).

    Examples
    --------
    >>> b = make_beacons_cam(np.random.default_rng(0), 5)
    >>> b.shape, bool(np.all(b[:, 2] >= 30))
    ((5, 3), True)
    """
    z = rng.uniform(depth[0], depth[1], size=n)
    xy = rng.uniform(-0.2, 0.2, size=(n, 2)) * z[:, None]
    return np.column_stack([xy, z])


def look_at(eye: NDArray[np.float64], target: NDArray[np.float64]) -> RigidTransform:
    """``T_cam_world`` of a camera at ``eye`` looking at ``target`` (world z up, image y down).

    Examples
    --------
    >>> T = look_at(np.array([0.0, -10.0, 0.0]), np.zeros(3))
    >>> T.apply([[0.0, 0.0, 0.0]]).round(12)
    array([[ 0.,  0., 10.]])
    """
    z = np.asarray(target, float) - np.asarray(eye, float)
    z /= np.linalg.norm(z)
    x = np.cross(z, [0.0, 0.0, 1.0])
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    R = np.vstack([x, y, z])
    return RigidTransform(R, -R @ np.asarray(eye, float))


def make_rig_system(
    rng: np.random.Generator | int = 6,
    *,
    n_cameras: int = 3,
    n_frames: int = 8,
    radius: float = 10.0,
    n_beacons: int = 8,
) -> MocapSystem:
    """Cameras on a circle (100 in, 60 in up) watching a circular rig carried around.

    Camera 0 has the :data:`TRUE` intrinsics, the others random biased ones. Frame 0 holds
    the rig flat at the room's centre (it defines the world in the talk's initialisation);
    later frames tilt and move it. Every beacon is read by every sensor, on the sensor.

    Examples
    --------
    >>> system = make_rig_system(0, n_cameras=2, n_frames=3)
    >>> system.measure().shape
    (2, 3, 8, 2)
    """
    g = np.random.default_rng(rng) if not isinstance(rng, np.random.Generator) else rng
    rig = CircularRig(radius, n_beacons)
    for _ in range(100):
        cams = []
        for c in range(n_cameras):
            th = 2 * np.pi * c / n_cameras + g.uniform(-0.2, 0.2)
            eye = np.array([100 * np.cos(th), 100 * np.sin(th), 60.0 + g.uniform(-10, 10)])
            T = look_at(eye, np.array([0.0, 0.0, 20.0]) + g.uniform(-3, 3, 3))
            if c == 0:
                sensors = TRUE.sensors
            else:
                sensors = tuple(LinearSensor.from_params(make_sensor(g, which=k)) for k in (0, 1))
            cams.append(LinearSensorCamera(sensors, T))
        poses = [RigidTransform(np.eye(3), np.array([0.0, 0.0, 20.0]))]
        for _ in range(1, n_frames):
            poses.append(
                RigidTransform(
                    R_from_rvec(g.normal(scale=0.45, size=3)),
                    np.array([0.0, 0.0, 20.0]) + g.uniform(-12, 12, 3),
                )
            )
        system = MocapSystem(tuple(cams), rig.points, tuple(poses))
        y = system.measure(invalid="nan")
        if np.all(np.isfinite(y)) and np.abs(y).max() < SENSOR_HALF_LENGTH:
            return system
    raise RuntimeError("could not place the rig in every camera's view")  # pragma: no cover
