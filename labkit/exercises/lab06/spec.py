"""Lab 06 (a motion-capture camera with linear sensors): the exercises' specification.

References (the library's own functions), public and hidden cases, comparisons that name
the catalogued mistakes (:mod:`labkit.exercises.lab06.mistakes`), hints and banned calls.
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
from labkit.exercises.lab06.mistakes import mistakes_for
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
from labkit.labformat import Case, Exercise, Lab, Outcome, compare_outputs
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
def _diagnosed(exercise: str, base: Compare) -> Compare:
    """Wrap ``base``: on failure, name the catalogued mistake the answer matches."""
    catalogue = mistakes_for(exercise)

    def compare(got: Any, expected: Any, case: Case) -> Outcome:
        out = base(got, expected, case)
        if out.passed:
            return out
        for m in catalogue:
            try:
                with np.errstate(all="ignore"):
                    wrong = m.fn(*case.args, **dict(case.kwargs))
                if base(got, wrong, case).passed:
                    return Outcome(False, f"{out.message}. Likely cause: {m.says}")
            except Exception:  # noqa: BLE001, S112 - a mistake that cannot run says nothing
                continue
        return out

    return compare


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
    return compare_outputs(g, exp, rtol=1e-10, atol=1e-12)


def _planes_compare(got: Any, expected: Any, case: Case) -> Outcome:
    """Planes ``[n, c]`` row by row, up to the sign of each row; normals must be unit."""
    exp = np.asarray(expected, dtype=float)
    g, msg = _as_array(got, exp.shape)
    if g is None:
        return Outcome(False, msg)
    flip = np.sign(np.sum(g * exp, axis=1))
    flip[flip == 0] = 1.0
    out = compare_outputs(g * flip[:, None], exp, rtol=1e-9, atol=1e-11)
    if out.passed:
        return out
    return Outcome(False, out.message + " (compared after matching each plane's sign)")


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
    out = [Case(args=(make_sensor(rng, bias=2.0), make_beacons_cam(rng, n))) for n in (1, 12)]
    tilted = make_sensor(rng)
    tilted[1] = rng.choice([-1.0, 1.0]) * rng.uniform(3.0, 8.0)
    out.append(Case(args=(tilted, make_beacons_cam(rng, 9)), label="strongly tilted sensor"))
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
        out.append(Case(args=(ideal, rng.uniform(0.1, 40.0, size=n))))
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
        Case(args=(make_sensor(rng), make_beacons_cam(rng, 5))),
        Case(args=(tilted, make_beacons_cam(rng, 10))),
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
    return Case(args=(pts, y, start))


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
        Case(args=(J, rng.uniform(0.5, 2.0, size=12))),
        Case(args=(H, rng.uniform(0.1, 5.0, size=m))),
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
        out.append(Case(args=(s, rng.uniform(-0.6, 0.6, size=n))))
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
            args=(_planes_of(system, int(rng.integers(3)), int(rng.integers(8)), 0.0, None, False),)
        ),
        Case(
            args=(
                _planes_of(
                    system, int(rng.integers(3)), int(rng.integers(8)), 10 * NOISE_SIGMA, rng, True
                ),
            )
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
    return [Case(args=_rig_args(system, y + rng.normal(scale=NOISE_SIGMA, size=y.shape)))]


# --------------------------------------------------------------------------------- LAB
LAB = Lab(
    number="06",
    name="linear_sensor_camera",
    title="A motion-capture camera with linear sensors: the model, GLSDC, identifiability",
    exercises=(
        Exercise(
            name="sensor_reading",
            title="The reading of a linear sensor",
            points=3.0,
            reference=sensor_reading_reference,
            public_cases=_reading_public,
            hidden_cases=_reading_hidden,
            compare=_diagnosed("sensor_reading", _tolerance(1e-10, 1e-12)),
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
        ),
        Exercise(
            name="true_value_candidates",
            title="Read the true values out of a table of percent errors",
            points=1.0,
            reference=true_value_candidates,
            public_cases=_cand_public,
            hidden_cases=_cand_hidden,
            compare=_diagnosed("true_value_candidates", _candidates_compare),
            hints=(
                "The talk's % error is |ideal - true| / |true| * 100: relative to the truth.",
                "With e = percent / 100, |ideal - true| = e |true| gives ideal = true (1 + e) "
                "or true (1 - e).",
                "Return np.column_stack([ideal / (1 + e), ideal / (1 - e)]).",
            ),
            why="Published tables often hide the numbers you need in plain sight.",
        ),
        Exercise(
            name="reading_jacobian",
            title="The Jacobian of a reading by the six intrinsics",
            points=2.0,
            reference=reading_jacobian_reference,
            public_cases=_jac_public,
            hidden_cases=_jac_hidden,
            compare=_diagnosed("reading_jacobian", _tolerance(1e-6, 1e-9)),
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
        ),
        Exercise(
            name="calibrate_sensor",
            title="Calibrate one sensor by GLSDC",
            points=3.0,
            reference=calibrate_sensor_reference,
            public_cases=_cal_public,
            hidden_cases=_cal_hidden,
            compare=_diagnosed("calibrate_sensor", _calibration_compare),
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
        ),
        Exercise(
            name="parameter_correlation",
            title="Correlations of the estimated parameters",
            points=1.0,
            reference=parameter_correlation_reference,
            public_cases=_corr_public,
            hidden_cases=_corr_hidden,
            compare=_diagnosed("parameter_correlation", _tolerance(1e-7, 1e-9)),
            banned=("numpy.corrcoef", "labkit.diagnostics.uncertainty.correlation_from_covariance"),
            hints=(
                "The covariance of the estimate is C = (H^T W H)^-1 with W = diag(weights).",
                "The correlation divides by the standard deviations: rho_ij = C_ij / "
                "(sigma_i sigma_j), sigma_i = sqrt(C_ii).",
                "C = np.linalg.inv(H.T @ (weights[:, None] * H)); s = np.sqrt(np.diag(C)); "
                "return C / np.outer(s, s).",
            ),
            why="A correlation near 1 means the data see only a combination of two parameters.",
        ),
        Exercise(
            name="reading_plane",
            title="The plane of all beacons that give one reading",
            points=2.0,
            reference=reading_plane_reference,
            public_cases=_plane_public,
            hidden_cases=_plane_hidden,
            compare=_diagnosed("reading_plane", _planes_compare),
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
        ),
        Exercise(
            name="triangulate_from_planes",
            title="Locate a beacon where its planes meet",
            points=2.0,
            reference=triangulate_planes,
            public_cases=_tri_public,
            hidden_cases=_tri_hidden,
            compare=_diagnosed("triangulate_from_planes", _tolerance(1e-9, 1e-9)),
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
        ),
        Exercise(
            name="rig_residuals",
            title="Residuals of a whole motion-capture system",
            points=2.0,
            reference=rig_residuals_reference,
            public_cases=_rig_public,
            hidden_cases=_rig_hidden,
            compare=_diagnosed("rig_residuals", _tolerance(1e-8, 1e-12)),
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
        ),
    ),
)
