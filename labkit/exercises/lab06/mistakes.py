"""Lab 06's catalogue of typical mistakes: wrong implementations students really write.

Each :class:`Mistake` is runnable code with the exercise's signature. The checks of
:mod:`labkit.exercises.lab06.spec` recompute every catalogued mistake on a failing case and,
when the student's answer matches one, say so in the message (``Mistake.says``); the tests
check that every mistake loses points on the public cases and is named there.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = ["Mistake", "MISTAKES", "mistakes_for"]


@dataclass(frozen=True)
class Mistake:
    """One typical wrong answer.

    Parameters
    ----------
    exercise : str
        The exercise's name.
    name : str
        Short identifier (``"wrong_sign"``).
    says : str
        What the check tells a student whose answer matches it.
    fn : callable
        The wrong implementation (same signature as the exercise).
    """

    exercise: str
    name: str
    says: str
    fn: Callable[..., Any]


def _geometry(sensor: Any, b: Any, *, radians: bool = True) -> tuple[Any, ...]:
    a, beta, sx, sz, px, pz = (float(v) for v in sensor)
    if radians:
        a, beta = np.radians(a), np.radians(beta)
    b = np.asarray(b, dtype=float)
    e = np.array([np.cos(a), np.sin(a), 0.0])
    return a, beta, sx, sz, px, pz, b, e


def _reading(
    sensor: Any,
    b: Any,
    *,
    radians: bool = True,
    sign: float = 1.0,
    use_beta: bool = True,
    f_from_mount: bool = False,
    relative: bool = True,
    delta_sign: float = 1.0,
) -> NDArray[np.float64]:
    _, beta, sx, sz, px, pz, b, e = _geometry(sensor, b, radians=radians)
    f = pz if f_from_mount else pz - sz
    d = delta_sign * (px - sx)
    gx = b @ e - (px if relative else 0.0)
    gz = b[:, 2] - (pz if relative else 0.0)
    if not use_beta:
        beta = 0.0
    return sign * (d * gz - f * gx) / (gz * np.cos(beta) - gx * np.sin(beta))


# ------------------------------------------------------------------ 1 sensor_reading
def _reading_sign(sensor: Any, points_cam: Any) -> NDArray[np.float64]:
    return _reading(sensor, points_cam, sign=-1.0)


def _reading_degrees(sensor: Any, points_cam: Any) -> NDArray[np.float64]:
    return _reading(sensor, points_cam, radians=False)


def _reading_no_beta(sensor: Any, points_cam: Any) -> NDArray[np.float64]:
    return _reading(sensor, points_cam, use_beta=False)


def _reading_f_from_mount(sensor: Any, points_cam: Any) -> NDArray[np.float64]:
    return _reading(sensor, points_cam, f_from_mount=True)


def _reading_not_relative(sensor: Any, points_cam: Any) -> NDArray[np.float64]:
    return _reading(sensor, points_cam, relative=False)


def _reading_delta_sign(sensor: Any, points_cam: Any) -> NDArray[np.float64]:
    return _reading(sensor, points_cam, delta_sign=-1.0)


# ------------------------------------------------------------ 2 true_value_candidates
def _cand_relative_to_estimate(ideal: Any, percent: Any) -> NDArray[np.float64]:
    x, e = np.asarray(ideal, float), np.asarray(percent, float) / 100
    return np.column_stack([x * (1 - e), x * (1 + e)])


def _cand_no_hundred(ideal: Any, percent: Any) -> NDArray[np.float64]:
    x, p = np.asarray(ideal, float), np.asarray(percent, float)
    return np.column_stack([x / (1 + p), x / (1 - p)])


def _cand_one_only(ideal: Any, percent: Any) -> NDArray[np.float64]:
    x, e = np.asarray(ideal, float), np.asarray(percent, float) / 100
    return x / (1 + e)


# ------------------------------------------------------------------ 3 reading_jacobian
def _jac_exact(
    sensor: Any, b: Any, *, per_radian: bool = False, hold_D: bool = False, s_sign: float = 1.0
) -> NDArray[np.float64]:
    a, beta, sx, sz, px, pz, b, e = _geometry(sensor, b)
    f, d = pz - sz, px - sx
    ep = np.array([-np.sin(a), np.cos(a), 0.0])
    gx, gz = b @ e - px, b[:, 2] - pz
    cb, sb = np.cos(beta), np.sin(beta)
    D = gz * cb - gx * sb
    xi = (d * gz - f * gx) / D
    k = 0.0 if hold_D else 1.0
    scale = 1.0 if per_radian else np.pi / 180
    J = np.column_stack(
        [
            (k * xi * sb - f) * (b @ ep) / D * scale,
            k * xi * (gz * sb + gx * cb) / D * scale,
            -s_sign * gz / D,
            s_sign * gx / D,
            (gz + f - k * xi * sb) / D,
            (k * xi * cb - d - gx) / D,
        ]
    )
    return J


def _jac_per_radian(sensor: Any, points_cam: Any) -> NDArray[np.float64]:
    return _jac_exact(sensor, points_cam, per_radian=True)


def _jac_hold_denominator(sensor: Any, points_cam: Any) -> NDArray[np.float64]:
    return _jac_exact(sensor, points_cam, hold_D=True)


def _jac_s_sign(sensor: Any, points_cam: Any) -> NDArray[np.float64]:
    return _jac_exact(sensor, points_cam, s_sign=-1.0)


def _jac_forward_difference(sensor: Any, points_cam: Any) -> NDArray[np.float64]:
    x = np.asarray(sensor, dtype=float)
    y0 = _reading(x, points_cam)
    J = np.empty((y0.shape[0], 6))
    for j in range(6):
        xp = x.copy()
        xp[j] += 1e-3
        J[:, j] = (_reading(xp, points_cam) - y0) / 1e-3
    return J


# ------------------------------------------------------------------- 4 calibrate_sensor
def _gn(
    points_cam: Any,
    readings: Any,
    start: Any,
    *,
    iterations: int = 30,
    sign: float = 1.0,
    frozen: bool = False,
) -> NDArray[np.float64]:
    x = np.asarray(start, dtype=float).copy()
    y = np.asarray(readings, dtype=float)
    H0 = _jac_exact(x, points_cam)
    for _ in range(iterations):
        dy = y - _reading(x, points_cam)
        H = H0 if frozen else _jac_exact(x, points_cam)
        dx = np.linalg.lstsq(H, sign * dy, rcond=None)[0]
        x = x + dx
        if not np.all(np.isfinite(x)) or np.abs(x).max() > 1e6:
            break
    return x


def _cal_one_step(points_cam: Any, readings: Any, start: Any) -> NDArray[np.float64]:
    return _gn(points_cam, readings, start, iterations=1)


def _cal_frozen_jacobian(points_cam: Any, readings: Any, start: Any) -> NDArray[np.float64]:
    return _gn(points_cam, readings, start, iterations=200, frozen=True)


def _cal_sign(points_cam: Any, readings: Any, start: Any) -> NDArray[np.float64]:
    return _gn(points_cam, readings, start, iterations=3, sign=-1.0)


# ---------------------------------------------------------------- 5 parameter_correlation
def _corr(C: NDArray[np.float64]) -> NDArray[np.float64]:
    s = np.sqrt(np.diag(C))
    return C / np.outer(s, s)


def _corr_information(H: Any, weights: Any) -> NDArray[np.float64]:
    H, w = np.asarray(H, float), np.asarray(weights, float)
    return _corr(H.T @ (w[:, None] * H))


def _corr_unweighted(H: Any, weights: Any) -> NDArray[np.float64]:
    H = np.asarray(H, float)
    return _corr(np.linalg.inv(H.T @ H))


def _corr_covariance(H: Any, weights: Any) -> NDArray[np.float64]:
    H, w = np.asarray(H, float), np.asarray(weights, float)
    return np.linalg.inv(H.T @ (w[:, None] * H))


def _corr_variances(H: Any, weights: Any) -> NDArray[np.float64]:
    H, w = np.asarray(H, float), np.asarray(weights, float)
    C = np.linalg.inv(H.T @ (w[:, None] * H))
    return C / np.outer(np.diag(C), np.diag(C))


# ------------------------------------------------------------------- 6 reading_plane
def _plane(
    sensor: Any,
    xi: Any,
    *,
    unit: bool = True,
    through_centre: bool = False,
    use_beta: bool = True,
    slit_normal: bool = False,
    c_sign: float = -1.0,
) -> NDArray[np.float64]:
    a, beta, sx, sz, px, pz, _, e = _geometry(sensor, np.zeros((1, 3)))
    if not use_beta:
        beta = 0.0
    ez = np.array([0.0, 0.0, 1.0])
    ep = np.array([-np.sin(a), np.cos(a), 0.0])
    P = px * e + pz * ez
    xi = np.zeros_like(np.asarray(xi, float)) if through_centre else np.asarray(xi, float)
    d = np.cos(beta) * e + np.sin(beta) * ez
    Q = (sx * e + sz * ez)[None, :] + xi[:, None] * d
    v = Q - P
    n = np.cross(e, v) if slit_normal else np.cross(ep, v)
    if unit:
        n = n / np.linalg.norm(n, axis=1, keepdims=True)
    return np.column_stack([n, c_sign * (n @ P)])


def _plane_not_unit(sensor: Any, xi: Any) -> NDArray[np.float64]:
    return _plane(sensor, xi, unit=False)


def _plane_through_centre(sensor: Any, xi: Any) -> NDArray[np.float64]:
    return _plane(sensor, xi, through_centre=True)


def _plane_no_beta(sensor: Any, xi: Any) -> NDArray[np.float64]:
    return _plane(sensor, xi, use_beta=False)


def _plane_slit_normal(sensor: Any, xi: Any) -> NDArray[np.float64]:
    return _plane(sensor, xi, slit_normal=True)


def _plane_c_sign(sensor: Any, xi: Any) -> NDArray[np.float64]:
    return _plane(sensor, xi, c_sign=1.0)


# ------------------------------------------------------------ 7 triangulate_from_planes
def _tri_first_three(planes: Any) -> NDArray[np.float64]:
    P = np.asarray(planes, float)
    return np.linalg.solve(P[:3, :3], -P[:3, 3])


def _tri_not_normalised(planes: Any) -> NDArray[np.float64]:
    P = np.asarray(planes, float)
    return np.linalg.lstsq(P[:, :3], -P[:, 3], rcond=None)[0]


def _tri_c_sign(planes: Any) -> NDArray[np.float64]:
    P = np.asarray(planes, float)
    n = np.linalg.norm(P[:, :3], axis=1, keepdims=True)
    return np.linalg.lstsq(P[:, :3] / n, P[:, 3] / n[:, 0], rcond=None)[0]


# ------------------------------------------------------------------- 8 rig_residuals
def _rig(
    camera_params: Any,
    T_cam_world: Any,
    rig_points: Any,
    T_world_rig: Any,
    readings: Any,
    *,
    sign: float = 1.0,
    invert_rig: bool = False,
    invert_cam: bool = False,
    no_rig: bool = False,
) -> NDArray[np.float64]:
    cp = np.asarray(camera_params, float)
    Tc = np.asarray(T_cam_world, float)
    p = np.asarray(rig_points, float)
    Tr = np.asarray(T_world_rig, float)
    y = np.asarray(readings, float)
    out = np.empty_like(y)
    for f in range(Tr.shape[0]):
        T = np.linalg.inv(Tr[f]) if invert_rig else Tr[f]
        u = p if no_rig else p @ T[:3, :3].T + T[:3, 3]
        for c in range(cp.shape[0]):
            M = np.linalg.inv(Tc[c]) if invert_cam else Tc[c]
            b = u @ M[:3, :3].T + M[:3, 3]
            for k in range(2):
                pred = _reading(cp[c, 6 * k : 6 * k + 6], b)
                out[c, f, :, k] = sign * (y[c, f, :, k] - pred)
    return out


def _rig_sign(*args: Any) -> NDArray[np.float64]:
    return _rig(*args, sign=-1.0)


def _rig_invert_rig(*args: Any) -> NDArray[np.float64]:
    return _rig(*args, invert_rig=True)


def _rig_invert_cam(*args: Any) -> NDArray[np.float64]:
    return _rig(*args, invert_cam=True)


def _rig_no_rig_pose(*args: Any) -> NDArray[np.float64]:
    return _rig(*args, no_rig=True)


# ------------------------------------------------------------------------- catalogue
MISTAKES: tuple[Mistake, ...] = (
    Mistake(
        "sensor_reading",
        "wrong_sign",
        "your readings have the wrong sign: the image through a slit is inverted, so "
        "xi = delta - f g_x / g_z for beta = 0 (a beacon to the right reads to the left)",
        _reading_sign,
    ),
    Mistake(
        "sensor_reading",
        "degrees_as_radians",
        "your answer is what np.cos(alpha) with alpha in degrees gives: convert the "
        "angles with np.radians first",
        _reading_degrees,
    ),
    Mistake(
        "sensor_reading",
        "ignored_beta",
        "your answer ignores the tilt beta: with a tilted sensor the denominator is "
        "g_z cos(beta) - g_x sin(beta), not g_z",
        _reading_no_beta,
    ),
    Mistake(
        "sensor_reading",
        "f_is_p_z",
        "you used f = p_z: the focal length is the slit-to-sensor distance, p_z - s_z",
        _reading_f_from_mount,
    ),
    Mistake(
        "sensor_reading",
        "not_relative_to_slit",
        "you projected the beacon from the camera's origin: the ray goes through the "
        "slit, so use g = (b . e - p_x, b_z - p_z)",
        _reading_not_relative,
    ),
    Mistake(
        "sensor_reading",
        "delta_sign",
        "your delta has the wrong sign: delta = p_x - s_x (slit minus sensor centre)",
        _reading_delta_sign,
    ),
    Mistake(
        "true_value_candidates",
        "relative_to_estimate",
        "you took the percentage of the ideal value (ideal * (1 +- e)): the talk's "
        "% error is relative to the TRUE value, |ideal - true| / |true|, so "
        "true = ideal / (1 +- e)",
        _cand_relative_to_estimate,
    ),
    Mistake(
        "true_value_candidates",
        "percent_not_divided",
        "you used the percentage as a fraction: divide it by 100 first",
        _cand_no_hundred,
    ),
    Mistake(
        "true_value_candidates",
        "one_candidate",
        "you returned one candidate per value: |ideal - true| = e |true| has two "
        "solutions, true above or below the ideal value; return both, shape (N, 2)",
        _cand_one_only,
    ),
    Mistake(
        "reading_jacobian",
        "per_radian",
        "your alpha and beta columns are 57.3 times too large: they are per radian; "
        "the parameters are in degrees, so multiply by pi / 180",
        _jac_per_radian,
    ),
    Mistake(
        "reading_jacobian",
        "held_denominator",
        "you differentiated only the numerator: D = g_z cos(beta) - g_x sin(beta) "
        "depends on beta, p_x and p_z too (quotient rule: (dN - xi dD) / D)",
        _jac_hold_denominator,
    ),
    Mistake(
        "reading_jacobian",
        "s_sign",
        "your s_x and s_z columns have the wrong sign: delta = p_x - s_x and "
        "f = p_z - s_z decrease when the sensor moves",
        _jac_s_sign,
    ),
    Mistake(
        "reading_jacobian",
        "forward_difference",
        "this looks like a forward difference with a large step (1e-3): use the "
        "analytic derivative (or central differences with a step near 1e-6)",
        _jac_forward_difference,
    ),
    Mistake(
        "calibrate_sensor",
        "one_step",
        "you stopped after one correction: GLSDC repeats simulate, compare, "
        "linearise, correct until the readings stop changing",
        _cal_one_step,
    ),
    Mistake(
        "calibrate_sensor",
        "frozen_jacobian",
        "your answer is what a Jacobian computed once at the start gives: "
        "re-linearise, H = d y_hat / dx at the current x, in every iteration",
        _cal_frozen_jacobian,
    ),
    Mistake(
        "calibrate_sensor",
        "wrong_sign",
        "you moved away from the data: dy = y_measured - y_model and x = x + dx "
        "(or, with r = model - measured, x = x - dx)",
        _cal_sign,
    ),
    Mistake(
        "parameter_correlation",
        "information_matrix",
        "you took the correlation of H^T W H: the covariance is its INVERSE, (H^T W H)^-1",
        _corr_information,
    ),
    Mistake(
        "parameter_correlation",
        "unweighted",
        "you left out the weights: the covariance is (H^T W H)^-1 with W = diag(weights)",
        _corr_unweighted,
    ),
    Mistake(
        "parameter_correlation",
        "covariance",
        "you returned the covariance: divide C_ij by sigma_i sigma_j, sigma_i = sqrt(C_ii)",
        _corr_covariance,
    ),
    Mistake(
        "parameter_correlation",
        "variances",
        "you divided by the variances C_ii C_jj: divide by the standard deviations, "
        "sqrt(C_ii C_jj)",
        _corr_variances,
    ),
    Mistake(
        "reading_plane",
        "not_unit",
        "your normals are not unit vectors: divide n (and so c) by |n|",
        _plane_not_unit,
    ),
    Mistake(
        "reading_plane",
        "through_centre",
        "every plane of yours goes through the sensor centre: the plane of reading xi "
        "goes through the sensor point S + xi d",
        _plane_through_centre,
    ),
    Mistake(
        "reading_plane",
        "ignored_beta",
        "your sensor point ignores the tilt: d = cos(beta) e + sin(beta) e_z",
        _plane_no_beta,
    ),
    Mistake(
        "reading_plane",
        "normal_along_slit",
        "your plane contains the sensor axis instead of the slit: the normal is "
        "e_perp x (S + xi d - P), perpendicular to the slit e_perp",
        _plane_slit_normal,
    ),
    Mistake(
        "reading_plane",
        "c_sign",
        "your offset has the wrong sign: the slit point P is on the plane, so "
        "n . P + c = 0, c = -n . P",
        _plane_c_sign,
    ),
    Mistake(
        "triangulate_from_planes",
        "first_three",
        "you used only the first three planes: with more (and noisy) planes solve all "
        "of them in least squares (np.linalg.lstsq)",
        _tri_first_three,
    ),
    Mistake(
        "triangulate_from_planes",
        "not_normalised",
        "you did not scale the planes to unit normals: n . x + c is a distance only "
        "when |n| = 1, otherwise bigger-scaled planes weigh more",
        _tri_not_normalised,
    ),
    Mistake(
        "triangulate_from_planes",
        "c_sign",
        "you solved N x = c: the planes say n . x + c = 0, so N x = -c",
        _tri_c_sign,
    ),
    Mistake(
        "rig_residuals",
        "predicted_minus_observed",
        "your residuals are model minus measurement: this lab (like labkit) uses "
        "measured minus modelled readings, y - y_hat",
        _rig_sign,
    ),
    Mistake(
        "rig_residuals",
        "inverted_rig_pose",
        "you used the inverse of T_world_rig: it maps rig points into the world, u = R p + t",
        _rig_invert_rig,
    ),
    Mistake(
        "rig_residuals",
        "inverted_camera_pose",
        "you used the inverse of T_cam_world: it maps world points into the camera, b = R u + t",
        _rig_invert_cam,
    ),
    Mistake(
        "rig_residuals",
        "no_rig_pose",
        "you used the rig points as world points: move them with the frame's T_world_rig first",
        _rig_no_rig_pose,
    ),
)


def mistakes_for(exercise: str) -> tuple[Mistake, ...]:
    """Return the catalogued mistakes of one exercise.

    Examples
    --------
    >>> [m.name for m in mistakes_for("triangulate_from_planes")]
    ['first_three', 'not_normalised', 'c_sign']
    """
    return tuple(m for m in MISTAKES if m.exercise == exercise)
