"""Lab 06 (a motion-capture camera with linear sensors): the exercises' specification.

References (the library's own functions), public and hidden cases, comparisons, hints,
banned calls and the catalogue of typical mistakes (:mod:`labkit.exercises.lab06.mistakes`),
which the feedback recognises and names.
The scene is :mod:`labkit.exercises.lab06.scene`. A sensor is passed as its ``(6,)``
parameters ``[alpha, beta, s_x, s_z, p_x, p_z]`` (degrees, inches).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from labkit.calib.glsdc import covariance_from_jacobian, parameter_std
from labkit.calib.linear_sensor import calibrate_linear_camera, triangulate_planes
from labkit.calib.mocap_system import MocapSystem, initialize_system, system_residuals
from labkit.diagnostics.percent import true_value_candidates
from labkit.exercises.lab06 import mistakes as m
from labkit.exercises.lab06.scene import (
    BEACONS_CAM,
    IDEAL,
    NOISE_SIGMA,
    SLIDE10_PERCENT,
    TRUE,
    make_beacons_cam,
    make_rig_system,
    make_sensor,
)
from labkit.geometry import RigidTransform
from labkit.labformat import Case, Exercise, Lab, Mistake, Outcome, compare_outputs
from labkit.models.linear_sensor import LinearSensor, LinearSensorCamera

__all__ = [
    "LAB",
    "sensor_reading_reference",
    "reading_jacobian_reference",
    "calibrate_sensor_reference",
    "parameter_correlation_reference",
    "reading_plane_reference",
    "rig_residuals_reference",
]

Compare = Callable[[Any, Any, Case], Outcome]


# ------------------------------------------------------------------- reference wrappers
def sensor_reading_reference(sensor: ArrayLike, points_cam: ArrayLike) -> NDArray[np.float64]:
    """``sensor_reading``'s reference: :meth:`LinearSensor.measure` of ``(6,)`` parameters.

    Examples
    --------
    >>> sensor_reading_reference([90, 0, 0, 0, 0, 1.0], [[0.0, 2.0, 11.0]])
    array([-0.2])
    """
    return LinearSensor.from_params(sensor).measure(points_cam)


def reading_jacobian_reference(sensor: ArrayLike, points_cam: ArrayLike) -> NDArray[np.float64]:
    """``reading_jacobian``'s reference: :meth:`LinearSensor.params_jacobian`."""
    return LinearSensor.from_params(sensor).params_jacobian(points_cam)


def calibrate_sensor_reference(
    points_cam: ArrayLike, readings: ArrayLike, start: ArrayLike
) -> NDArray[np.float64]:
    """``calibrate_sensor``'s reference: GLSDC on one sensor, pose known (camera frame)."""
    cam = LinearSensorCamera((LinearSensor.from_params(start),))
    y = np.asarray(readings, dtype=float).reshape(-1, 1)
    return calibrate_linear_camera(cam, points_cam, y, tol=1e-13, max_iter=100).camera.params


def parameter_correlation_reference(H: ArrayLike, weights: ArrayLike) -> NDArray[np.float64]:
    """``parameter_correlation``'s reference: the correlation matrix of ``(H^T W H)^-1``.

    Examples
    --------
    >>> H = [[1.0, 0.0], [1.0, 1.0], [1.0, 2.0]]
    >>> parameter_correlation_reference(H, [1.0, 1.0, 1.0]).round(4)
    array([[ 1.    , -0.7746],
           [-0.7746,  1.    ]])
    """
    C, _ = covariance_from_jacobian(H, weights, absolute_sigma=True)
    s = np.sqrt(np.diag(C))
    R = C / np.outer(s, s)
    np.fill_diagonal(R, 1.0)
    return R


def reading_plane_reference(sensor: ArrayLike, xi: ArrayLike) -> NDArray[np.float64]:
    """``reading_plane``'s reference: :meth:`LinearSensor.reading_plane`."""
    return LinearSensor.from_params(sensor).reading_plane(xi)


def rig_residuals_reference(
    camera_params: ArrayLike,
    T_cam_world: ArrayLike,
    rig_points: ArrayLike,
    T_world_rig: ArrayLike,
    readings: ArrayLike,
) -> NDArray[np.float64]:
    """``rig_residuals``'s reference: :func:`labkit.calib.mocap_system.system_residuals`."""
    cams = tuple(
        LinearSensorCamera(
            (LinearSensor.from_params(p[:6]), LinearSensor.from_params(p[6:12])),
            RigidTransform.from_matrix(T),
        )
        for p, T in zip(
            np.asarray(camera_params, float), np.asarray(T_cam_world, float), strict=True
        )
    )
    poses = tuple(RigidTransform.from_matrix(T) for T in np.asarray(T_world_rig, float))
    return system_residuals(MocapSystem(cams, np.asarray(rig_points, float), poses), readings)


# ------------------------------------------------------------------------- comparisons
def _tolerance(rtol: float, atol: float) -> Compare:
    def compare(got: Any, expected: Any, case: Case) -> Outcome:
        return compare_outputs(got, expected, rtol=rtol, atol=atol)

    return compare


def _as_array(got: Any, shape: tuple[int, ...]) -> tuple[NDArray[np.float64] | None, str]:
    try:
        g = np.asarray(got, dtype=float)
    except (TypeError, ValueError):
        return None, f"expected an array of shape {shape}, got {type(got).__name__}"
    if g.shape != shape:
        return None, f"expected shape {shape}, got shape {g.shape}"
    if not np.all(np.isfinite(g)):
        return None, "output contains NaN or inf"
    return g, ""


def _candidates_compare(got: Any, expected: Any, case: Case) -> Outcome:
    """Both candidates per row, in either order."""
    exp = np.asarray(expected, dtype=float)
    g, msg = _as_array(got, exp.shape)
    if g is None:
        return Outcome(False, msg)
    if exp.ndim == 2:
        exp, g = np.sort(exp, axis=1), np.sort(g, axis=1)
    out = compare_outputs(g, exp, rtol=1e-10, atol=1e-12, explain=False)  # sorted rows:
    if out.passed:  # the generic diagnosis (transposed, row factors...) would mislead
        return out
    return Outcome(
        False,
        out.message + " (either column order is accepted: both were sorted row by row "
        "before comparing, so the elements quoted are the smaller and the larger candidate)",
        diagnosis=out.diagnosis,
        kind=out.kind,
    )


def _planes_compare(got: Any, expected: Any, case: Case) -> Outcome:
    """Planes ``[n, c]`` row by row, up to the sign of each row; normals must be unit."""
    exp = np.asarray(expected, dtype=float)
    g, msg = _as_array(got, exp.shape)
    if g is None:
        return Outcome(False, msg)
    flip = np.sign(np.sum(g[:, :3] * exp[:, :3], axis=1))
    flip[flip == 0] = 1.0
    out = compare_outputs(g * flip[:, None], exp, rtol=1e-9, atol=1e-11)
    if out.passed:
        return out
    return Outcome(
        False,
        out.message + " (either sign of a plane is accepted: each row was compared after "
        "turning its normal towards the expected one; columns 0-2 are n, column 3 is c)",
        diagnosis=out.diagnosis,
        kind=out.kind,
    )


def _calibration_compare(got: Any, expected: Any, case: Case) -> Outcome:
    """Parameters agree to 1e-6 relative, or to 1e-3 of their predicted sigma."""
    exp = np.asarray(expected, dtype=float)
    g, msg = _as_array(got, exp.shape)
    if g is None:
        return Outcome(False, msg + " (the six parameters alpha, beta, s_x, s_z, p_x, p_z)")
    pts, y = case.args[0], np.asarray(case.args[1], dtype=float)
    s = LinearSensor.from_params(exp)
    H = s.params_jacobian(pts)
    r = s.measure(pts) - y
    try:
        sd = parameter_std(H, r)
    except ValueError:
        sd = np.zeros(6)
    sd = np.maximum(sd, 1e-9 * (1.0 + np.abs(exp)))
    bad = np.abs(g - exp) > 1e-6 * np.abs(exp) + 1e-3 * sd
    if np.any(bad):
        j = int(np.argmax(bad))
        name = ("alpha", "beta", "s_x", "s_z", "p_x", "p_z")[j]
        return Outcome(
            False,
            f"parameter {j} ({name}): expected {exp[j]:.10g}, got {g[j]:.10g} "
            f"(its standard deviation from these data: {sd[j]:.2g})",
            diagnosis=f"parameter {name} is not at the least-squares minimum",
            kind="values",
        )
    return Outcome(True)


# ------------------------------------------------------------------------------- cases
def _sensor_array(cam: LinearSensorCamera, k: int) -> NDArray[np.float64]:
    return cam.sensors[k].params


def _pub_rng() -> np.random.Generator:
    return np.random.default_rng(606)


# 1. sensor_reading
def _reading_public() -> Sequence[Case]:
    return (
        Case(
            args=(np.array([90.0, 0.0, 0.0, 0.0, 0.0, 1.0]), np.array([[0.0, 2.0, 11.0]])),
            label="by hand: alpha = 90, f = 1, a beacon 10 in beyond the slit and 2 in along y",
        ),
        Case(
            args=(_sensor_array(IDEAL, 0), BEACONS_CAM),
            label="ideal sensor 1 (slide 9) and the 8 beacons, camera frame",
        ),
        Case(
            args=(_sensor_array(TRUE, 1), BEACONS_CAM),
            label="true sensor 2 (tilted, beta = 1.5 deg) and the 8 beacons",
        ),
    )


def _reading_hidden(rng: np.random.Generator) -> Sequence[Case]:
    out = [
        Case(
            args=(make_sensor(rng, bias=2.0), make_beacons_cam(rng, n)),
            category="a random sensor, one beacon" if n == 1 else "a random sensor, many beacons",
        )
        for n in (1, 12)
    ]
    tilted = make_sensor(rng)
    tilted[1] = rng.choice([-1.0, 1.0]) * rng.uniform(3.0, 8.0)
    out.append(Case(args=(tilted, make_beacons_cam(rng, 9)), category="a strongly tilted sensor"))
    return out


# 2. true_value_candidates
def _slide10_rows(params: Sequence[str]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    ideal = np.array(
        [
            IDEAL.sensors[k].params[i]
            for i, n in enumerate(("alpha", "beta", "s_x", "s_z", "p_x", "p_z"))
            if n in params
            for k in (0, 1)
        ]
    )
    pct = np.array(
        [
            float(SLIDE10_PERCENT[n][k])
            for n in ("alpha", "beta", "s_x", "s_z", "p_x", "p_z")
            if n in params
            for k in (0, 1)
        ]
    )
    return ideal, pct


def _cand_public() -> Sequence[Case]:
    a = _slide10_rows(("alpha",))
    b = _slide10_rows(("s_x", "s_z", "p_x", "p_z"))
    return (
        Case(args=a, label="slide 10, alpha: ideal -45 / 45 deg, 5.263 / 7.143 %"),
        Case(args=b, label="slide 10, the eight length rows (s_x', s_z, p_x', p_z)"),
    )


def _cand_hidden(rng: np.random.Generator) -> Sequence[Case]:
    out = []
    for n in (1, int(rng.integers(3, 9))):
        ideal = rng.choice([-1.0, 1.0], size=n) * rng.uniform(0.05, 100.0, size=n)
        out.append(
            Case(
                args=(ideal, rng.uniform(0.1, 40.0, size=n)),
                category="one value" if n == 1 else "several values of either sign",
            )
        )
    return out


# 3. reading_jacobian
def _jac_public() -> Sequence[Case]:
    return (
        Case(
            args=(_sensor_array(IDEAL, 1), BEACONS_CAM),
            label="ideal sensor 2 (beta = 0), 8 beacons",
        ),
        Case(
            args=(_sensor_array(TRUE, 0), BEACONS_CAM),
            label="true sensor 1 (beta = 1.5 deg), 8 beacons",
        ),
    )


def _jac_hidden(rng: np.random.Generator) -> Sequence[Case]:
    tilted = make_sensor(rng)
    tilted[1] = rng.uniform(2.0, 6.0)
    return [
        Case(args=(make_sensor(rng), make_beacons_cam(rng, 5)), category="a random sensor"),
        Case(args=(tilted, make_beacons_cam(rng, 10)), category="a tilted sensor"),
    ]


# 4. calibrate_sensor
def _cal_case(
    sensor: NDArray[np.float64],
    start: NDArray[np.float64],
    pts: NDArray[np.float64],
    noise: float,
    rng: np.random.Generator | None,
) -> Case:
    y = LinearSensor.from_params(sensor).measure(pts)
    if noise and rng is not None:
        y = y + rng.normal(scale=noise, size=y.shape)
    return Case(args=(pts, y, start), category=f"noise {noise / NOISE_SIGMA:g} x the talk's sigma")


def _cal_public() -> Sequence[Case]:
    g = _pub_rng()
    a = _cal_case(_sensor_array(TRUE, 0), _sensor_array(IDEAL, 0), BEACONS_CAM, 0.0, None)
    b = _cal_case(
        _sensor_array(TRUE, 1), _sensor_array(IDEAL, 1), make_beacons_cam(g, 16), NOISE_SIGMA, g
    )
    return (
        Case(args=a.args, label="sensor 1, the 8 beacons, no noise, start at the ideal sensor"),
        Case(args=b.args, label="sensor 2, 16 beacons, noise 0.6 um, start at the ideal sensor"),
    )


def _cal_hidden(rng: np.random.Generator) -> Sequence[Case]:
    out = []
    for noise in (0.0, NOISE_SIGMA, 3 * NOISE_SIGMA):
        k = int(rng.integers(2))
        true = make_sensor(rng, which=k)
        start = IDEAL.sensors[k].params
        out.append(
            _cal_case(true, start, make_beacons_cam(rng, int(rng.integers(10, 21))), noise, rng)
        )
    return out


# 5. parameter_correlation
def _corr_public() -> Sequence[Case]:
    g = _pub_rng()
    J = LinearSensor.from_params(_sensor_array(TRUE, 0)).params_jacobian(BEACONS_CAM)
    H2 = g.normal(size=(20, 4)) * g.uniform(0.5, 3.0, size=4)
    return (
        Case(
            args=(J, np.full(8, 1.0 / NOISE_SIGMA**2)),
            label="the Jacobian of sensor 1 at the 8 beacons, equal weights 1 / sigma^2",
        ),
        Case(args=(H2, g.uniform(0.2, 5.0, size=20)), label="a random (20, 4) H, unequal weights"),
    )


def _corr_hidden(rng: np.random.Generator) -> Sequence[Case]:
    J = LinearSensor.from_params(make_sensor(rng)).params_jacobian(make_beacons_cam(rng, 12))
    m = int(rng.integers(8, 30))
    H = rng.normal(size=(m, 3)) * rng.uniform(0.5, 3.0, size=3)
    return [
        Case(
            args=(J, rng.uniform(0.5, 2.0, size=12)),
            category="a sensor's Jacobian, unequal weights",
        ),
        Case(args=(H, rng.uniform(0.1, 5.0, size=m)), category="a random H, unequal weights"),
    ]


# 6. reading_plane
def _plane_public() -> Sequence[Case]:
    s1, s2 = _sensor_array(IDEAL, 0), _sensor_array(TRUE, 1)
    return (
        Case(
            args=(s1, sensor_reading_reference(s1, BEACONS_CAM)),
            label="ideal sensor 1, the readings of the 8 beacons",
        ),
        Case(
            args=(s2, sensor_reading_reference(s2, BEACONS_CAM)),
            label="true sensor 2 (beta = 1.5 deg), the readings of the 8 beacons",
        ),
    )


def _plane_hidden(rng: np.random.Generator) -> Sequence[Case]:
    out = []
    for n in (1, 7):
        s = make_sensor(rng, bias=2.0)
        out.append(
            Case(
                args=(s, rng.uniform(-0.6, 0.6, size=n)),
                category="a random sensor, " + ("one reading" if n == 1 else "several readings"),
            )
        )
    return out


# 7. triangulate_from_planes
def _planes_of(
    system: MocapSystem, f: int, k: int, noise: float, rng: np.random.Generator | None, scale: bool
) -> NDArray[np.float64]:
    y = system.measure()[:, f, k]
    if noise and rng is not None:
        y = y + rng.normal(scale=noise, size=y.shape)
    planes = np.concatenate(
        [cam.reading_planes(y[c][None])[0] for c, cam in enumerate(system.cameras)]
    )
    if scale and rng is not None:
        planes = planes * rng.uniform(0.2, 5.0, size=(planes.shape[0], 1))
    return planes


def _tri_public() -> Sequence[Case]:
    system = make_rig_system(6)
    g = _pub_rng()
    two = MocapSystem(system.cameras[:2], system.rig_points, system.rig_poses)
    return (
        Case(
            args=(_planes_of(two, 0, 0, 0.0, None, False),),
            label="4 exact planes: beacon 0 of frame 0 read by cameras 0 and 1",
        ),
        Case(
            args=(_planes_of(system, 3, 5, 20 * NOISE_SIGMA, g, True),),
            label="6 noisy planes from 3 cameras, each plane scaled by a random factor",
        ),
    )


def _tri_hidden(rng: np.random.Generator) -> Sequence[Case]:
    system = make_rig_system(int(rng.integers(0, 1000)), n_frames=3)
    return [
        Case(
            args=(
                _planes_of(system, int(rng.integers(3)), int(rng.integers(8)), 0.0, None, False),
            ),
            category="exact planes of every camera",
        ),
        Case(
            args=(
                _planes_of(
                    system, int(rng.integers(3)), int(rng.integers(8)), 10 * NOISE_SIGMA, rng, True
                ),
            ),
            category="noisy planes, each scaled by a random factor",
        ),
    ]


# 8. rig_residuals
def _rig_args(system: MocapSystem, readings: NDArray[np.float64]) -> tuple[Any, ...]:
    return (
        np.stack([c.params for c in system.cameras]),
        np.stack([c.T_cam_world.as_matrix() for c in system.cameras]),
        np.array(system.rig_points),
        np.stack([T.as_matrix() for T in system.rig_poses]),
        readings,
    )


def _rig_public() -> Sequence[Case]:
    system = make_rig_system(6)
    g = _pub_rng()
    y = system.measure()
    y_noisy = y + g.normal(scale=NOISE_SIGMA, size=y.shape)
    small = make_rig_system(11, n_cameras=2, n_frames=3)
    ys = small.measure()
    start = initialize_system(IDEAL, small.rig_points, ys)
    return (
        Case(
            args=_rig_args(system, y_noisy),
            label="the true system (3 cameras, 8 frames), noisy readings",
        ),
        Case(
            args=_rig_args(start, ys),
            label="2 cameras, 3 frames: the initialised system (typical intrinsics), its readings",
        ),
    )


def _rig_hidden(rng: np.random.Generator) -> Sequence[Case]:
    system = make_rig_system(
        int(rng.integers(0, 1000)),
        n_cameras=int(rng.integers(2, 4)),
        n_frames=int(rng.integers(2, 5)),
    )
    y = system.measure()
    return [
        Case(
            args=_rig_args(system, y + rng.normal(scale=NOISE_SIGMA, size=y.shape)),
            category="a random rig system, noisy readings",
        )
    ]


# --------------------------------------------------------------------------------- LAB
LAB = Lab(
    number="06",
    name="linear_sensor_camera",
    title="A motion-capture camera with linear sensors: the model, GLSDC, identifiability",
    summary="A camera made of two 1-D sensors behind slits: derive its projection, calibrate "
    "it by GLSDC, see why some parameters are poorly determined, then calibrate and use a "
    "multi-camera motion-capture rig.",
    minutes=120,
    prerequisites=("Lab 01 (GLSDC, differential correction)", "Lab 00 (poses, projection)"),
    objectives=(
        "derive and code the reading of a linear sensor from the ray geometry",
        "recover a talk's true values from its table of percent errors",
        "calibrate a sensor by GLSDC with an analytic Jacobian, with sigmas and correlations",
        "explain which parameter combinations the data determine (correlations near 1)",
        "triangulate a beacon from reading planes and compute a rig's residuals",
    ),
    exercises=(
        Exercise(
            name="sensor_reading",
            title="The reading of a linear sensor",
            points=3.0,
            reference=sensor_reading_reference,
            public_cases=_reading_public,
            hidden_cases=_reading_hidden,
            rtol=1e-10,
            atol=1e-12,
            banned=("labkit.models.linear_sensor.LinearSensor.measure",),
            hints=(
                "Work in the sensor's section: a camera-frame point b has coordinates "
                "(b . e, b_z) with e = (cos alpha, sin alpha, 0). Measure them from the slit: "
                "g_x = b . e - p_x, g_z = b_z - p_z.",
                "f = p_z - s_z, delta = p_x - s_x; the ray P - t g meets the sensor S + xi d, "
                "d = (cos beta, sin beta), where xi d + t g = (delta, f): solve the 2 x 2 "
                "system (Cramer's rule).",
                "xi = (delta * gz - f * gx) / (gz * cos(beta) - gx * sin(beta)), with the "
                "angles converted by np.radians.",
            ),
            why=(
                "Every later step - calibration, planes, triangulation - is built on this "
                "one formula, which the talk's slide 8 showed only as an image."
            ),
            mistakes=(
                Mistake(
                    "wrong_sign",
                    m.sensor_reading__wrong_sign,
                    names=("inverted",),
                    explain="Every reading has the wrong sign: the image through a slit is "
                    "inverted, xi = delta - f g_x / g_z for beta = 0 (a beacon to the right "
                    "reads to the left).",
                ),
                Mistake(
                    "degrees",
                    m.sensor_reading__degrees,
                    names=("np.radians",),
                    explain="This is what np.cos(alpha) with alpha in degrees gives: convert "
                    "the angles with np.radians first.",
                ),
                Mistake(
                    "ignored_beta",
                    m.sensor_reading__ignored_beta,
                    names=("tilt",),
                    explain="This ignores the tilt beta: with a tilted sensor the denominator "
                    "is g_z cos(beta) - g_x sin(beta), not g_z.",
                ),
                Mistake(
                    "f_is_p_z",
                    m.sensor_reading__f_is_p_z,
                    names=("p_z - s_z",),
                    explain="This uses f = p_z: the focal length is the slit-to-sensor "
                    "distance, p_z - s_z.",
                ),
                Mistake(
                    "not_relative",
                    m.sensor_reading__not_relative,
                    names=("slit",),
                    explain="This projects the beacon from the camera's origin: the ray goes "
                    "through the slit, g = (b . e - p_x, b_z - p_z).",
                ),
                Mistake(
                    "delta_sign",
                    m.sensor_reading__delta_sign,
                    names=("p_x - s_x",),
                    explain="Your delta has the wrong sign: delta = p_x - s_x (slit minus "
                    "sensor centre).",
                ),
                Mistake(
                    "denominator_sign",
                    m.sensor_reading__denominator_sign,
                    names=("denominator",),
                    explain="The tilt term of your denominator has the wrong sign: it is "
                    "g_z cos(beta) - g_x sin(beta).",
                ),
                Mistake(
                    "e_perp",
                    m.sensor_reading__e_perp,
                    names=("along e",),
                    explain="This measures the beacon along e_perp: the sensor's section "
                    "coordinate is b . e, along e = (cos alpha, sin alpha, 0).",
                ),
            ),
        ),
        Exercise(
            name="true_value_candidates",
            title="Read the true values out of a table of percent errors",
            points=1.0,
            reference=true_value_candidates,
            public_cases=_cand_public,
            hidden_cases=_cand_hidden,
            compare=_candidates_compare,
            hints=(
                "The talk's % error is |ideal - true| / |true| * 100: relative to the truth.",
                "With eps = percent / 100, |ideal - true| = eps |true| gives ideal = "
                "true (1 + eps) or true (1 - eps).",
                "Return np.column_stack([ideal / (1 + eps), ideal / (1 - eps)]) (either "
                "column order is accepted).",
            ),
            why="Published tables often hide the numbers you need in plain sight.",
            mistakes=(
                Mistake(
                    "relative_to_ideal",
                    m.true_value_candidates__relative_to_ideal,
                    names=("relative to the true",),
                    explain="This takes the percentage of the ideal value, ideal (1 -+ eps): "
                    "the talk's % error is relative to the true value, |ideal - true| / "
                    "|true|, so true = ideal / (1 +- eps).",
                ),
                Mistake(
                    "percent_not_divided",
                    m.true_value_candidates__percent_not_divided,
                    names=("100",),
                    explain="This uses the percentage as a fraction: divide it by 100 first.",
                ),
                Mistake(
                    "one_candidate",
                    m.true_value_candidates__one_candidate,
                    names=("both",),
                    explain="This is one candidate per value: |ideal - true| = eps |true| has "
                    "two solutions, true above or below the ideal value; return both, (N, 2).",
                ),
                Mistake("other_order", m.true_value_candidates__other_order, loses_points=False),
            ),
        ),
        Exercise(
            name="reading_jacobian",
            title="The Jacobian of a reading by the six intrinsics",
            points=2.0,
            reference=reading_jacobian_reference,
            public_cases=_jac_public,
            hidden_cases=_jac_hidden,
            rtol=1e-6,
            atol=1e-9,
            banned=(
                "labkit.models.linear_sensor.LinearSensor.params_jacobian",
                "labkit.calib.glsdc.numerical_jacobian",
            ),
            hints=(
                "Write xi = N / D with N = delta g_z - f g_x and D = g_z cos(beta) - "
                "g_x sin(beta); then d xi = (dN - xi dD) / D for each parameter.",
                "delta and f each depend on two parameters (p_x, s_x and p_z, s_z); g_x "
                "depends on alpha (d(b . e)/d alpha = b . e_perp) and p_x; g_z on p_z.",
                "The alpha and beta columns are per degree: multiply the per-radian "
                "derivatives by np.pi / 180. Check against central differences.",
            ),
            why="GLSDC needs H = d y_hat / dx; an exact H converges fast and gives honest sigmas.",
            mistakes=(
                Mistake(
                    "per_radian",
                    m.reading_jacobian__per_radian,
                    names=("per radian",),
                    explain="Your alpha and beta columns are per radian, 57.3 times too "
                    "large: the parameters are in degrees, so multiply by pi / 180.",
                ),
                Mistake(
                    "deg_factor_inverted",
                    m.reading_jacobian__deg_factor_inverted,
                    names=("pi / 180",),
                    explain="Your alpha and beta columns were multiplied by 180 / pi: a "
                    "derivative per degree is the one per radian times pi / 180.",
                ),
                Mistake(
                    "held_denominator",
                    m.reading_jacobian__held_denominator,
                    names=("quotient rule",),
                    explain="This differentiates only the numerator: D = g_z cos(beta) - g_x "
                    "sin(beta) depends on beta, p_x and p_z too (quotient rule: (dN - xi dD) "
                    "/ D).",
                ),
                Mistake(
                    "s_sign",
                    m.reading_jacobian__s_sign,
                    names=("s_x and s_z",),
                    explain="Your s_x and s_z columns have the wrong sign: delta = p_x - s_x "
                    "and f = p_z - s_z decrease when the sensor moves.",
                ),
                Mistake(
                    "sx_sign",
                    m.reading_jacobian__sx_sign,
                    names=("s_x",),
                    explain="Your s_x column has the wrong sign: delta = p_x - s_x, so "
                    "d delta / d s_x = -1.",
                ),
                Mistake(
                    "forward_difference",
                    m.reading_jacobian__forward_difference,
                    names=("forward difference",),
                    explain="This looks like a forward difference with a large step: use the "
                    "analytic derivative (or central differences with a step near 1e-6).",
                ),
            ),
        ),
        Exercise(
            name="calibrate_sensor",
            title="Calibrate one sensor by GLSDC",
            points=3.0,
            reference=calibrate_sensor_reference,
            public_cases=_cal_public,
            hidden_cases=_cal_hidden,
            compare=_calibration_compare,
            banned=(
                "labkit.calib.glsdc.glsdc",
                "labkit.calib.linear_sensor.calibrate_linear_camera",
                "labkit.calib.linear_sensor.simulation_study",
                "scipy.optimize.least_squares",
                "scipy.optimize.leastsq",
                "scipy.optimize.curve_fit",
                "scipy.optimize.minimize",
            ),
            hints=(
                "x = np.array(start, dtype=float); in a loop: y_hat = "
                "LinearSensor.from_params(x).measure(points_cam) (or your sensor_reading), "
                "dy = readings - y_hat, H = LinearSensor.from_params(x).params_jacobian("
                "points_cam) (or your reading_jacobian), dx = glsdc_step(H, dy), x = x + dx.",
                "Stop when the simulated readings stop changing: keep the previous dy and "
                "break when np.linalg.norm(dy - dy_prev) < 1e-13 (or after 50 iterations).",
                "glsdc_step (from labkit.calib.glsdc) solves dx = (H^T W H)^-1 H^T W dy "
                "without inverting anything; with equal weights it is np.linalg.lstsq(H, dy).",
            ),
            why="This is the talk's calibration: from the ideal camera to the true one.",
            mistakes=(
                Mistake(
                    "one_step",
                    m.calibrate_sensor__one_step,
                    names=("one correction",),
                    explain="This stopped after one correction: GLSDC repeats simulate, "
                    "compare, linearise, correct until the readings stop changing.",
                ),
                Mistake(
                    "frozen_jacobian",
                    m.calibrate_sensor__frozen_jacobian,
                    names=("re-linearise",),
                    explain="This is what a Jacobian computed once at the start gives: "
                    "re-linearise, H = d y_hat / dx at the current x, in every iteration.",
                ),
                Mistake(
                    "wrong_sign",
                    m.calibrate_sensor__wrong_sign,
                    names=("dy = measured - modelled",),
                    explain="This moves away from the data: dy = measured - modelled and "
                    "x = x + dx (or, with dy = modelled - measured, x = x - dx).",
                    note="Run to its end, the loop's parameters run away and the library's "
                    "sensor raises: its message names the same fix.",
                ),
                Mistake(
                    "in_place_start",
                    m.calibrate_sensor__in_place_start,
                    names=("in place", "`start`"),
                ),
            ),
        ),
        Exercise(
            name="parameter_correlation",
            title="Correlations of the estimated parameters",
            points=1.0,
            reference=parameter_correlation_reference,
            public_cases=_corr_public,
            hidden_cases=_corr_hidden,
            rtol=1e-7,
            atol=1e-9,
            banned=("numpy.corrcoef", "labkit.diagnostics.uncertainty.correlation_from_covariance"),
            hints=(
                "The covariance of the estimate is C = (H^T W H)^-1 with W = diag(weights).",
                "The correlation divides by the standard deviations: rho_ij = C_ij / "
                "(sigma_i sigma_j), sigma_i = sqrt(C_ii).",
                "C = np.linalg.inv(H.T @ (weights[:, None] * H)); s = np.sqrt(np.diag(C)); "
                "return C / np.outer(s, s).",
            ),
            why="A correlation near 1 means the data see only a combination of two parameters.",
            mistakes=(
                Mistake(
                    "information_matrix",
                    m.parameter_correlation__information_matrix,
                    names=("inverse",),
                    explain="This is the correlation of H^T W H: the covariance is its "
                    "inverse, (H^T W H)^-1.",
                ),
                Mistake(
                    "unweighted",
                    m.parameter_correlation__unweighted,
                    names=("weights",),
                    explain="This leaves out the weights: the covariance is (H^T W H)^-1 with "
                    "W = diag(weights).",
                ),
                Mistake(
                    "sqrt_weights",
                    m.parameter_correlation__sqrt_weights,
                    names=("sqrt",),
                    explain="This uses sqrt(weights) in W: the weights are already 1 / "
                    "sigma^2, W = diag(weights) (the square root belongs to row scaling, "
                    "sqrt(w) H).",
                ),
                Mistake(
                    "covariance",
                    m.parameter_correlation__covariance,
                    names=("standard deviations",),
                    explain="This is the covariance: divide C_ij by the standard deviations "
                    "sigma_i sigma_j, sigma_i = sqrt(C_ii).",
                ),
                Mistake(
                    "variances",
                    m.parameter_correlation__variances,
                    names=("standard deviations",),
                    explain="This divides by the variances C_ii C_jj: divide by the standard "
                    "deviations, sqrt(C_ii C_jj).",
                ),
                Mistake(
                    "rows_only",
                    m.parameter_correlation__rows_only,
                    names=("sigma_i sigma_j",),
                    explain="This divides each row by its own variance only: rho_ij = C_ij / "
                    "(sigma_i sigma_j), symmetric, with ones on the diagonal.",
                ),
                Mistake(
                    "absolute",
                    m.parameter_correlation__absolute,
                    names=("sign",),
                    explain="These are the absolute values: a correlation keeps its sign "
                    "(negative: one parameter up, the other down).",
                ),
            ),
        ),
        Exercise(
            name="reading_plane",
            title="The plane of all beacons that give one reading",
            points=2.0,
            reference=reading_plane_reference,
            public_cases=_plane_public,
            hidden_cases=_plane_hidden,
            compare=_planes_compare,
            banned=("labkit.models.linear_sensor.LinearSensor.reading_plane",),
            hints=(
                "The plane contains the slit line (through P = p_x e + p_z e_z, along "
                "e_perp = (-sin alpha, cos alpha, 0)) and the sensor point Q = S + xi d, "
                "S = s_x e + s_z e_z, d = cos(beta) e + sin(beta) e_z.",
                "Its normal is perpendicular to both e_perp and Q - P: n = np.cross(e_perp, "
                "Q - P), scaled to length 1; then c = -n . P.",
                "Return np.column_stack([n, c]) with one row per reading (either sign of a "
                "row is accepted).",
            ),
            why="A reading does not locate a beacon on a line, as a pixel does, but on a plane.",
            mistakes=(
                Mistake(
                    "not_unit",
                    m.reading_plane__not_unit,
                    names=("unit",),
                    explain="Your normals are not unit vectors: divide n (and so c) by |n|.",
                ),
                Mistake(
                    "through_centre",
                    m.reading_plane__through_centre,
                    names=("S + xi d",),
                    explain="Every plane of yours goes through the sensor centre: the plane "
                    "of reading xi goes through the sensor point S + xi d.",
                ),
                Mistake(
                    "ignored_beta",
                    m.reading_plane__ignored_beta,
                    names=("tilt",),
                    explain="Your sensor point ignores the tilt: d = cos(beta) e + sin(beta) e_z.",
                ),
                Mistake(
                    "normal_along_slit",
                    m.reading_plane__normal_along_slit,
                    names=("e_perp",),
                    explain="Your plane contains the sensor axis instead of the slit: the "
                    "normal is e_perp x (S + xi d - P), perpendicular to the slit e_perp.",
                ),
                Mistake(
                    "c_sign",
                    m.reading_plane__c_sign,
                    names=("c = -n . P",),
                    explain="Your offset has the wrong sign: the slit point P is on the "
                    "plane, so n . P + c = 0, c = -n . P.",
                ),
            ),
        ),
        Exercise(
            name="triangulate_from_planes",
            title="Locate a beacon where its planes meet",
            points=2.0,
            reference=triangulate_planes,
            public_cases=_tri_public,
            hidden_cases=_tri_hidden,
            rtol=1e-9,
            atol=1e-9,
            banned=(
                "labkit.calib.linear_sensor.triangulate_beacons",
                "labkit.calib.linear_sensor.triangulate_planes",
            ),
            hints=(
                "Each plane says n_i . x + c_i = 0; with unit normals n_i . x + c_i is the "
                "signed distance of x from the plane.",
                "Scale every row so that its normal has length 1, then stack: N x = -c, an "
                "(M, 3) system for M >= 3 planes.",
                "x = np.linalg.lstsq(N, -c, rcond=None)[0] minimises the sum of squared distances.",
            ),
            why="This is what the motion-capture system does hundreds of times a second.",
            mistakes=(
                Mistake(
                    "first_three",
                    m.triangulate_from_planes__first_three,
                    names=("first three",),
                    explain="This uses only the first three planes: with more (and noisy) "
                    "planes solve all of them in least squares (np.linalg.lstsq).",
                ),
                Mistake(
                    "not_normalised",
                    m.triangulate_from_planes__not_normalised,
                    names=("unit normals",),
                    explain="The planes were not scaled to unit normals: n . x + c is a "
                    "distance only when |n| = 1, otherwise bigger-scaled planes weigh more.",
                ),
                Mistake(
                    "c_sign",
                    m.triangulate_from_planes__c_sign,
                    names=("N x = -c",),
                    explain="This solves N x = c: the planes say n . x + c = 0, so N x = -c.",
                ),
                Mistake(
                    "whole_row_normalised",
                    m.triangulate_from_planes__whole_row_normalised,
                    names=("normal only",),
                    explain="This scales each whole row (n, c) to length 1: scale by the "
                    "length of the normal only, |n|, so that n . x + c is a distance.",
                ),
            ),
        ),
        Exercise(
            name="rig_residuals",
            title="Residuals of a whole motion-capture system",
            points=2.0,
            reference=rig_residuals_reference,
            public_cases=_rig_public,
            hidden_cases=_rig_hidden,
            rtol=1e-8,
            atol=1e-12,
            banned=(
                "labkit.calib.mocap_system.system_residuals",
                "labkit.calib.mocap_system.MocapSystem.measure",
            ),
            hints=(
                "For frame f the beacons are in the world at u = R_f p + t_f "
                "(T_world_rig[f]); camera c sees them at b = R_c u + t_c (T_cam_world[c]).",
                "Sensor k of camera c has the parameters camera_params[c, 6k:6k+6]: "
                "xi = LinearSensor.from_params(camera_params[c, 6 * k : 6 * k + 6]).measure(b) "
                "(or your sensor_reading).",
                "Return readings - modelled readings (measured minus modelled), shape "
                "(C, F, K, 2).",
            ),
            why="These residuals are the y - y_hat of the talk's system calibration (slide 17).",
            mistakes=(
                Mistake(
                    "predicted_minus_observed",
                    m.rig_residuals__predicted_minus_observed,
                    names=("measured minus modelled",),
                    explain="These residuals are model minus measurement: this lab (like "
                    "labkit) uses measured minus modelled readings, y - y_hat.",
                ),
                Mistake(
                    "inverted_rig_pose",
                    m.rig_residuals__inverted_rig_pose,
                    names=("T_world_rig",),
                    explain="This uses the inverse of T_world_rig: it maps rig points into "
                    "the world, u = R p + t.",
                ),
                Mistake(
                    "inverted_camera_pose",
                    m.rig_residuals__inverted_camera_pose,
                    names=("T_cam_world",),
                    explain="This uses the inverse of T_cam_world: it maps world points into "
                    "the camera, b = R u + t.",
                ),
                Mistake(
                    "no_rig_pose",
                    m.rig_residuals__no_rig_pose,
                    names=("rig points",),
                    explain="This uses the rig points as world points: move them with the "
                    "frame's T_world_rig first.",
                ),
                Mistake(
                    "R_not_transposed",
                    m.rig_residuals__R_not_transposed,
                    names=("p @ R.T",),
                    explain="This is what u = p @ R + t gives: with one point per row, R p for "
                    "every row is p @ R.T, not p @ R.",
                ),
            ),
        ),
    ),
)
