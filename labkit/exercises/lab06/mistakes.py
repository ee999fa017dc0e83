"""Lab 06's mistake catalogue: the wrong implementations students really write, as code.

One function per mistake, named ``<exercise>__<mistake>``, with the exercise's signature.
Each is self-contained (NumPy as ``np`` and imports inside its body, nothing else of this
module): ``tests/test_mistakes.py`` pastes its source into the master notebook, renamed to
the exercise, to check that the grader takes points off and that its feedback names the
mistake. What the feedback must name, and the sentence that explains each mistake, are in
:mod:`.spec` (``Exercise(mistakes=...)``). A sensor is ``[alpha, beta, s_x, s_z, p_x, p_z]``
(degrees, inches).
"""

# ruff: noqa: D401, D403 - each docstring says what the wrong implementation does

from __future__ import annotations

import numpy as np

# ---------------------------------------------------------------------- sensor_reading


def sensor_reading__wrong_sign(sensor, points_cam):
    """The image through the slit not inverted: every reading has the wrong sign."""
    a, beta, s_x, s_z, p_x, p_z = (float(v) for v in sensor)
    a, beta = np.radians(a), np.radians(beta)
    b = np.asarray(points_cam, dtype=float)
    e = np.array([np.cos(a), np.sin(a), 0.0])
    f, delta = p_z - s_z, p_x - s_x
    g_x, g_z = b @ e - p_x, b[:, 2] - p_z
    return -(delta * g_z - f * g_x) / (g_z * np.cos(beta) - g_x * np.sin(beta))


def sensor_reading__degrees(sensor, points_cam):
    """np.cos(alpha) with alpha in degrees."""
    a, beta, s_x, s_z, p_x, p_z = (float(v) for v in sensor)
    b = np.asarray(points_cam, dtype=float)
    e = np.array([np.cos(a), np.sin(a), 0.0])
    f, delta = p_z - s_z, p_x - s_x
    g_x, g_z = b @ e - p_x, b[:, 2] - p_z
    return (delta * g_z - f * g_x) / (g_z * np.cos(beta) - g_x * np.sin(beta))


def sensor_reading__ignored_beta(sensor, points_cam):
    """The tilt beta left out: the denominator is g_z."""
    a, beta, s_x, s_z, p_x, p_z = (float(v) for v in sensor)
    a, beta = np.radians(a), np.radians(beta)
    b = np.asarray(points_cam, dtype=float)
    e = np.array([np.cos(a), np.sin(a), 0.0])
    f, delta = p_z - s_z, p_x - s_x
    g_x, g_z = b @ e - p_x, b[:, 2] - p_z
    return (delta * g_z - f * g_x) / (g_z)


def sensor_reading__f_is_p_z(sensor, points_cam):
    """f = p_z: the focal length measured from the mount, not from the sensor."""
    a, beta, s_x, s_z, p_x, p_z = (float(v) for v in sensor)
    a, beta = np.radians(a), np.radians(beta)
    b = np.asarray(points_cam, dtype=float)
    e = np.array([np.cos(a), np.sin(a), 0.0])
    f, delta = p_z, p_x - s_x
    g_x, g_z = b @ e - p_x, b[:, 2] - p_z
    return (delta * g_z - f * g_x) / (g_z * np.cos(beta) - g_x * np.sin(beta))


def sensor_reading__not_relative(sensor, points_cam):
    """The beacon projected from the camera origin, not from the slit."""
    a, beta, s_x, s_z, p_x, p_z = (float(v) for v in sensor)
    a, beta = np.radians(a), np.radians(beta)
    b = np.asarray(points_cam, dtype=float)
    e = np.array([np.cos(a), np.sin(a), 0.0])
    f, delta = p_z - s_z, p_x - s_x
    g_x, g_z = b @ e, b[:, 2]
    return (delta * g_z - f * g_x) / (g_z * np.cos(beta) - g_x * np.sin(beta))


def sensor_reading__delta_sign(sensor, points_cam):
    """delta = s_x - p_x (sensor minus slit)."""
    a, beta, s_x, s_z, p_x, p_z = (float(v) for v in sensor)
    a, beta = np.radians(a), np.radians(beta)
    b = np.asarray(points_cam, dtype=float)
    e = np.array([np.cos(a), np.sin(a), 0.0])
    f, delta = p_z - s_z, s_x - p_x
    g_x, g_z = b @ e - p_x, b[:, 2] - p_z
    return (delta * g_z - f * g_x) / (g_z * np.cos(beta) - g_x * np.sin(beta))


def sensor_reading__denominator_sign(sensor, points_cam):
    """The denominator g_z cos(beta) + g_x sin(beta): the sign of the tilt term."""
    a, beta, s_x, s_z, p_x, p_z = (float(v) for v in sensor)
    a, beta = np.radians(a), np.radians(beta)
    b = np.asarray(points_cam, dtype=float)
    e = np.array([np.cos(a), np.sin(a), 0.0])
    f, delta = p_z - s_z, p_x - s_x
    g_x, g_z = b @ e - p_x, b[:, 2] - p_z
    return (delta * g_z - f * g_x) / (g_z * np.cos(beta) + g_x * np.sin(beta))


def sensor_reading__e_perp(sensor, points_cam):
    """The beacon measured along e_perp = (-sin alpha, cos alpha, 0) instead of e."""
    a, beta, s_x, s_z, p_x, p_z = (float(v) for v in sensor)
    a, beta = np.radians(a), np.radians(beta)
    b = np.asarray(points_cam, dtype=float)
    e = np.array([np.cos(a), np.sin(a), 0.0])
    e = np.array([-np.sin(a), np.cos(a), 0.0])
    f, delta = p_z - s_z, p_x - s_x
    g_x, g_z = b @ e - p_x, b[:, 2] - p_z
    return (delta * g_z - f * g_x) / (g_z * np.cos(beta) - g_x * np.sin(beta))


# --------------------------------------------------------------- true_value_candidates


def true_value_candidates__relative_to_ideal(ideal, percent):
    """The percentage taken of the ideal value: ideal (1 -+ e)."""
    x, e = np.asarray(ideal, dtype=float), np.asarray(percent, dtype=float) / 100
    return np.column_stack([x * (1 - e), x * (1 + e)])


def true_value_candidates__percent_not_divided(ideal, percent):
    """The percentage used as a fraction (no division by 100)."""
    x, p = np.asarray(ideal, dtype=float), np.asarray(percent, dtype=float)
    return np.column_stack([x / (1 + p), x / (1 - p)])


def true_value_candidates__one_candidate(ideal, percent):
    """One candidate per value instead of both."""
    x, e = np.asarray(ideal, dtype=float), np.asarray(percent, dtype=float) / 100
    return x / (1 + e)


def true_value_candidates__other_order(ideal, percent):
    """The two candidates in the other column order (accepted)."""
    x, e = np.asarray(ideal, dtype=float), np.asarray(percent, dtype=float) / 100
    return np.column_stack([x / (1 - e), x / (1 + e)])


# -------------------------------------------------------------------- reading_jacobian


def reading_jacobian__per_radian(sensor, points_cam):
    """The alpha and beta columns per radian (the parameters are in degrees)."""
    a, beta, s_x, s_z, p_x, p_z = (float(v) for v in sensor)
    a, beta = np.radians(a), np.radians(beta)
    b = np.asarray(points_cam, dtype=float)
    e = np.array([np.cos(a), np.sin(a), 0.0])
    e_perp = np.array([-np.sin(a), np.cos(a), 0.0])
    f, delta = p_z - s_z, p_x - s_x
    g_x, g_z = b @ e - p_x, b[:, 2] - p_z
    cb, sb = np.cos(beta), np.sin(beta)
    D = g_z * cb - g_x * sb
    xi = (delta * g_z - f * g_x) / D
    k, scale = 1.0, 1.0
    return np.column_stack(
        [
            (k * xi * sb - f) * (b @ e_perp) / D * scale,
            k * xi * (g_z * sb + g_x * cb) / D * scale,
            -g_z / D,
            g_x / D,
            (g_z + f - k * xi * sb) / D,
            (k * xi * cb - delta - g_x) / D,
        ]
    )


def reading_jacobian__deg_factor_inverted(sensor, points_cam):
    """The alpha and beta columns multiplied by 180 / pi instead of pi / 180."""
    a, beta, s_x, s_z, p_x, p_z = (float(v) for v in sensor)
    a, beta = np.radians(a), np.radians(beta)
    b = np.asarray(points_cam, dtype=float)
    e = np.array([np.cos(a), np.sin(a), 0.0])
    e_perp = np.array([-np.sin(a), np.cos(a), 0.0])
    f, delta = p_z - s_z, p_x - s_x
    g_x, g_z = b @ e - p_x, b[:, 2] - p_z
    cb, sb = np.cos(beta), np.sin(beta)
    D = g_z * cb - g_x * sb
    xi = (delta * g_z - f * g_x) / D
    k, scale = 1.0, 180 / np.pi
    return np.column_stack(
        [
            (k * xi * sb - f) * (b @ e_perp) / D * scale,
            k * xi * (g_z * sb + g_x * cb) / D * scale,
            -g_z / D,
            g_x / D,
            (g_z + f - k * xi * sb) / D,
            (k * xi * cb - delta - g_x) / D,
        ]
    )


def reading_jacobian__held_denominator(sensor, points_cam):
    """Only the numerator differentiated: D treated as a constant."""
    a, beta, s_x, s_z, p_x, p_z = (float(v) for v in sensor)
    a, beta = np.radians(a), np.radians(beta)
    b = np.asarray(points_cam, dtype=float)
    e = np.array([np.cos(a), np.sin(a), 0.0])
    e_perp = np.array([-np.sin(a), np.cos(a), 0.0])
    f, delta = p_z - s_z, p_x - s_x
    g_x, g_z = b @ e - p_x, b[:, 2] - p_z
    cb, sb = np.cos(beta), np.sin(beta)
    D = g_z * cb - g_x * sb
    xi = (delta * g_z - f * g_x) / D
    k, scale = 0.0, np.pi / 180
    return np.column_stack(
        [
            (k * xi * sb - f) * (b @ e_perp) / D * scale,
            k * xi * (g_z * sb + g_x * cb) / D * scale,
            -g_z / D,
            g_x / D,
            (g_z + f - k * xi * sb) / D,
            (k * xi * cb - delta - g_x) / D,
        ]
    )


def reading_jacobian__s_sign(sensor, points_cam):
    """The s_x and s_z columns with the wrong sign."""
    a, beta, s_x, s_z, p_x, p_z = (float(v) for v in sensor)
    a, beta = np.radians(a), np.radians(beta)
    b = np.asarray(points_cam, dtype=float)
    e = np.array([np.cos(a), np.sin(a), 0.0])
    e_perp = np.array([-np.sin(a), np.cos(a), 0.0])
    f, delta = p_z - s_z, p_x - s_x
    g_x, g_z = b @ e - p_x, b[:, 2] - p_z
    cb, sb = np.cos(beta), np.sin(beta)
    D = g_z * cb - g_x * sb
    xi = (delta * g_z - f * g_x) / D
    k, scale = 1.0, np.pi / 180
    return np.column_stack(
        [
            (k * xi * sb - f) * (b @ e_perp) / D * scale,
            k * xi * (g_z * sb + g_x * cb) / D * scale,
            g_z / D,
            -g_x / D,
            (g_z + f - k * xi * sb) / D,
            (k * xi * cb - delta - g_x) / D,
        ]
    )


def reading_jacobian__sx_sign(sensor, points_cam):
    """The s_x column with the wrong sign."""
    a, beta, s_x, s_z, p_x, p_z = (float(v) for v in sensor)
    a, beta = np.radians(a), np.radians(beta)
    b = np.asarray(points_cam, dtype=float)
    e = np.array([np.cos(a), np.sin(a), 0.0])
    e_perp = np.array([-np.sin(a), np.cos(a), 0.0])
    f, delta = p_z - s_z, p_x - s_x
    g_x, g_z = b @ e - p_x, b[:, 2] - p_z
    cb, sb = np.cos(beta), np.sin(beta)
    D = g_z * cb - g_x * sb
    xi = (delta * g_z - f * g_x) / D
    k, scale = 1.0, np.pi / 180
    return np.column_stack(
        [
            (k * xi * sb - f) * (b @ e_perp) / D * scale,
            k * xi * (g_z * sb + g_x * cb) / D * scale,
            g_z / D,
            g_x / D,
            (g_z + f - k * xi * sb) / D,
            (k * xi * cb - delta - g_x) / D,
        ]
    )


def reading_jacobian__forward_difference(sensor, points_cam):
    """A forward difference with a large step (1e-3) instead of the derivative."""

    def reading(x):
        a, beta, s_x, s_z, p_x, p_z = x
        a, beta = np.radians(a), np.radians(beta)
        b = np.asarray(points_cam, dtype=float)
        e = np.array([np.cos(a), np.sin(a), 0.0])
        g_x, g_z = b @ e - p_x, b[:, 2] - p_z
        return ((p_x - s_x) * g_z - (p_z - s_z) * g_x) / (g_z * np.cos(beta) - g_x * np.sin(beta))

    x = np.array(sensor, dtype=float)
    y0 = reading(x)
    J = np.empty((y0.shape[0], 6))
    for j in range(6):
        xp = x.copy()
        xp[j] += 1e-3
        J[:, j] = (reading(xp) - y0) / 1e-3
    return J


# -------------------------------------------------------------------- calibrate_sensor


def calibrate_sensor__one_step(points_cam, readings, start):
    """One correction only: no iteration."""
    from labkit.calib.glsdc import glsdc_step
    from labkit.models.linear_sensor import LinearSensor

    x = np.array(start, dtype=float)
    for _ in range(1):
        y_hat = LinearSensor.from_params(x).measure(points_cam)
        dy = readings - y_hat
        H = LinearSensor.from_params(x).params_jacobian(points_cam)
        dx = glsdc_step(H, dy)
        x = x + dx
        if np.linalg.norm(dx) < 1e-13:
            break
    return x


def calibrate_sensor__frozen_jacobian(points_cam, readings, start):
    """The Jacobian computed once, at the start, and never again."""
    from labkit.calib.glsdc import glsdc_step
    from labkit.models.linear_sensor import LinearSensor

    x = np.array(start, dtype=float)
    H = LinearSensor.from_params(x).params_jacobian(points_cam)
    for _ in range(200):
        y_hat = LinearSensor.from_params(x).measure(points_cam)
        dy = readings - y_hat
        dx = glsdc_step(H, dy)
        x = x + dx
        if np.linalg.norm(dx) < 1e-13:
            break
    return x


def calibrate_sensor__wrong_sign(points_cam, readings, start):
    """dy = simulated - measured with x = x + dx: every step goes the wrong way."""
    from labkit.calib.glsdc import glsdc_step
    from labkit.models.linear_sensor import LinearSensor

    x = np.array(start, dtype=float)
    for _ in range(50):
        y_hat = LinearSensor.from_params(x).measure(points_cam)
        dy = y_hat - readings
        H = LinearSensor.from_params(x).params_jacobian(points_cam)
        dx = glsdc_step(H, dy)
        x = x + dx
        if np.linalg.norm(dx) < 1e-13:
            break
    return x


def calibrate_sensor__in_place_start(points_cam, readings, start):
    """x = start, then x += dx: the caller's start array is changed."""
    from labkit.calib.glsdc import glsdc_step
    from labkit.models.linear_sensor import LinearSensor

    x = start
    for _ in range(50):
        y_hat = LinearSensor.from_params(x).measure(points_cam)
        dy = readings - y_hat
        H = LinearSensor.from_params(x).params_jacobian(points_cam)
        dx = glsdc_step(H, dy)
        x += dx
        if np.linalg.norm(dx) < 1e-13:
            break
    return x


# --------------------------------------------------------------- parameter_correlation


def parameter_correlation__information_matrix(H, weights):
    """The correlation of H^T W H instead of its inverse."""
    H, w = np.asarray(H, dtype=float), np.asarray(weights, dtype=float)
    C = H.T @ (w[:, None] * H)
    s = np.sqrt(np.diag(C))
    return C / np.outer(s, s)


def parameter_correlation__unweighted(H, weights):
    """The weights left out: (H^T H)^-1."""
    H = np.asarray(H, dtype=float)
    C = np.linalg.inv(H.T @ H)
    s = np.sqrt(np.diag(C))
    return C / np.outer(s, s)


def parameter_correlation__sqrt_weights(H, weights):
    """W = diag(sqrt(weights)) instead of diag(weights)."""
    H, w = np.asarray(H, dtype=float), np.sqrt(np.asarray(weights, dtype=float))
    C = np.linalg.inv(H.T @ (w[:, None] * H))
    s = np.sqrt(np.diag(C))
    return C / np.outer(s, s)


def parameter_correlation__covariance(H, weights):
    """The covariance returned instead of the correlation."""
    H, w = np.asarray(H, dtype=float), np.asarray(weights, dtype=float)
    return np.linalg.inv(H.T @ (w[:, None] * H))


def parameter_correlation__variances(H, weights):
    """Divided by the variances C_ii C_jj instead of the standard deviations."""
    H, w = np.asarray(H, dtype=float), np.asarray(weights, dtype=float)
    C = np.linalg.inv(H.T @ (w[:, None] * H))
    return C / np.outer(np.diag(C), np.diag(C))


def parameter_correlation__rows_only(H, weights):
    """Each row divided by its own variance C_ii only."""
    H, w = np.asarray(H, dtype=float), np.asarray(weights, dtype=float)
    C = np.linalg.inv(H.T @ (w[:, None] * H))
    return C / np.diag(C)[:, None]


def parameter_correlation__absolute(H, weights):
    """The absolute values of the correlations (their sign dropped)."""
    H, w = np.asarray(H, dtype=float), np.asarray(weights, dtype=float)
    C = np.linalg.inv(H.T @ (w[:, None] * H))
    s = np.sqrt(np.diag(C))
    return np.abs(C / np.outer(s, s))


# ----------------------------------------------------------------------- reading_plane


def reading_plane__not_unit(sensor, xi):
    """Normals not scaled to length 1."""
    a, beta, s_x, s_z, p_x, p_z = (float(v) for v in sensor)
    a, beta = np.radians(a), np.radians(beta)
    e = np.array([np.cos(a), np.sin(a), 0.0])
    e_z = np.array([0.0, 0.0, 1.0])
    e_perp = np.array([-np.sin(a), np.cos(a), 0.0])
    P = p_x * e + p_z * e_z
    xi = np.asarray(xi, dtype=float)
    d = np.cos(beta) * e + np.sin(beta) * e_z
    Q = (s_x * e + s_z * e_z)[None, :] + xi[:, None] * d
    n = np.cross(e_perp, Q - P)
    return np.column_stack([n, -(n @ P)])


def reading_plane__through_centre(sensor, xi):
    """Every plane through the sensor centre S (the reading ignored)."""
    a, beta, s_x, s_z, p_x, p_z = (float(v) for v in sensor)
    a, beta = np.radians(a), np.radians(beta)
    e = np.array([np.cos(a), np.sin(a), 0.0])
    e_z = np.array([0.0, 0.0, 1.0])
    e_perp = np.array([-np.sin(a), np.cos(a), 0.0])
    P = p_x * e + p_z * e_z
    xi = np.zeros(np.shape(xi))
    d = np.cos(beta) * e + np.sin(beta) * e_z
    Q = (s_x * e + s_z * e_z)[None, :] + xi[:, None] * d
    n = np.cross(e_perp, Q - P)
    n = n / np.linalg.norm(n, axis=1, keepdims=True)
    return np.column_stack([n, -(n @ P)])


def reading_plane__ignored_beta(sensor, xi):
    """The sensor point without the tilt beta."""
    a, beta, s_x, s_z, p_x, p_z = (float(v) for v in sensor)
    a, beta = np.radians(a), np.radians(0.0)
    e = np.array([np.cos(a), np.sin(a), 0.0])
    e_z = np.array([0.0, 0.0, 1.0])
    e_perp = np.array([-np.sin(a), np.cos(a), 0.0])
    P = p_x * e + p_z * e_z
    xi = np.asarray(xi, dtype=float)
    d = np.cos(beta) * e + np.sin(beta) * e_z
    Q = (s_x * e + s_z * e_z)[None, :] + xi[:, None] * d
    n = np.cross(e_perp, Q - P)
    n = n / np.linalg.norm(n, axis=1, keepdims=True)
    return np.column_stack([n, -(n @ P)])


def reading_plane__normal_along_slit(sensor, xi):
    """The plane through the sensor axis e instead of the slit e_perp."""
    a, beta, s_x, s_z, p_x, p_z = (float(v) for v in sensor)
    a, beta = np.radians(a), np.radians(beta)
    e = np.array([np.cos(a), np.sin(a), 0.0])
    e_z = np.array([0.0, 0.0, 1.0])
    P = p_x * e + p_z * e_z
    xi = np.asarray(xi, dtype=float)
    d = np.cos(beta) * e + np.sin(beta) * e_z
    Q = (s_x * e + s_z * e_z)[None, :] + xi[:, None] * d
    n = np.cross(e, Q - P)
    n = n / np.linalg.norm(n, axis=1, keepdims=True)
    return np.column_stack([n, -(n @ P)])


def reading_plane__c_sign(sensor, xi):
    """c = +n . P: the sign of the offset."""
    a, beta, s_x, s_z, p_x, p_z = (float(v) for v in sensor)
    a, beta = np.radians(a), np.radians(beta)
    e = np.array([np.cos(a), np.sin(a), 0.0])
    e_z = np.array([0.0, 0.0, 1.0])
    e_perp = np.array([-np.sin(a), np.cos(a), 0.0])
    P = p_x * e + p_z * e_z
    xi = np.asarray(xi, dtype=float)
    d = np.cos(beta) * e + np.sin(beta) * e_z
    Q = (s_x * e + s_z * e_z)[None, :] + xi[:, None] * d
    n = np.cross(e_perp, Q - P)
    n = n / np.linalg.norm(n, axis=1, keepdims=True)
    return np.column_stack([n, (n @ P)])


# ------------------------------------------------------------- triangulate_from_planes


def triangulate_from_planes__first_three(planes):
    """The first three planes solved exactly; the others ignored."""
    P = np.asarray(planes, dtype=float)
    return np.linalg.solve(P[:3, :3], -P[:3, 3])


def triangulate_from_planes__not_normalised(planes):
    """Least squares on the planes as given: larger-scaled planes weigh more."""
    P = np.asarray(planes, dtype=float)
    return np.linalg.lstsq(P[:, :3], -P[:, 3], rcond=None)[0]


def triangulate_from_planes__c_sign(planes):
    """N x = c instead of N x = -c."""
    P = np.asarray(planes, dtype=float)
    n = np.linalg.norm(P[:, :3], axis=1, keepdims=True)
    return np.linalg.lstsq(P[:, :3] / n, P[:, 3] / n[:, 0], rcond=None)[0]


def triangulate_from_planes__whole_row_normalised(planes):
    """Each whole row (n, c) scaled to length 1 instead of its normal n."""
    P = np.asarray(planes, dtype=float)
    P = P / np.linalg.norm(P, axis=1, keepdims=True)
    return np.linalg.lstsq(P[:, :3], -P[:, 3], rcond=None)[0]


# ----------------------------------------------------------------------- rig_residuals


def rig_residuals__predicted_minus_observed(
    camera_params, T_cam_world, rig_points, T_world_rig, readings
):
    """Residuals as model minus measurement."""
    cp = np.asarray(camera_params, dtype=float)
    T_cw = np.asarray(T_cam_world, dtype=float)
    p = np.asarray(rig_points, dtype=float)
    T_wr = np.asarray(T_world_rig, dtype=float)
    y = np.asarray(readings, dtype=float)
    out = np.empty_like(y)
    for f in range(T_wr.shape[0]):
        T = T_wr[f]
        u = p @ T[:3, :3].T + T[:3, 3]
        for c in range(cp.shape[0]):
            M = T_cw[c]
            b = u @ M[:3, :3].T + M[:3, 3]
            for k in range(2):
                a, beta, s_x, s_z, p_x, p_z = cp[c, 6 * k : 6 * k + 6]
                a, beta = np.radians(a), np.radians(beta)
                e = np.array([np.cos(a), np.sin(a), 0.0])
                g_x, g_z = b @ e - p_x, b[:, 2] - p_z
                xi = ((p_x - s_x) * g_z - (p_z - s_z) * g_x) / (
                    g_z * np.cos(beta) - g_x * np.sin(beta)
                )
                out[c, f, :, k] = -(y[c, f, :, k] - xi)
    return out


def rig_residuals__inverted_rig_pose(camera_params, T_cam_world, rig_points, T_world_rig, readings):
    """The inverse of T_world_rig used to move the rig points."""
    cp = np.asarray(camera_params, dtype=float)
    T_cw = np.asarray(T_cam_world, dtype=float)
    p = np.asarray(rig_points, dtype=float)
    T_wr = np.asarray(T_world_rig, dtype=float)
    y = np.asarray(readings, dtype=float)
    out = np.empty_like(y)
    for f in range(T_wr.shape[0]):
        T = np.linalg.inv(T_wr[f])
        u = p @ T[:3, :3].T + T[:3, 3]
        for c in range(cp.shape[0]):
            M = T_cw[c]
            b = u @ M[:3, :3].T + M[:3, 3]
            for k in range(2):
                a, beta, s_x, s_z, p_x, p_z = cp[c, 6 * k : 6 * k + 6]
                a, beta = np.radians(a), np.radians(beta)
                e = np.array([np.cos(a), np.sin(a), 0.0])
                g_x, g_z = b @ e - p_x, b[:, 2] - p_z
                xi = ((p_x - s_x) * g_z - (p_z - s_z) * g_x) / (
                    g_z * np.cos(beta) - g_x * np.sin(beta)
                )
                out[c, f, :, k] = y[c, f, :, k] - xi
    return out


def rig_residuals__inverted_camera_pose(
    camera_params, T_cam_world, rig_points, T_world_rig, readings
):
    """The inverse of T_cam_world used to move the beacons into the camera."""
    cp = np.asarray(camera_params, dtype=float)
    T_cw = np.asarray(T_cam_world, dtype=float)
    p = np.asarray(rig_points, dtype=float)
    T_wr = np.asarray(T_world_rig, dtype=float)
    y = np.asarray(readings, dtype=float)
    out = np.empty_like(y)
    for f in range(T_wr.shape[0]):
        T = T_wr[f]
        u = p @ T[:3, :3].T + T[:3, 3]
        for c in range(cp.shape[0]):
            M = np.linalg.inv(T_cw[c])
            b = u @ M[:3, :3].T + M[:3, 3]
            for k in range(2):
                a, beta, s_x, s_z, p_x, p_z = cp[c, 6 * k : 6 * k + 6]
                a, beta = np.radians(a), np.radians(beta)
                e = np.array([np.cos(a), np.sin(a), 0.0])
                g_x, g_z = b @ e - p_x, b[:, 2] - p_z
                xi = ((p_x - s_x) * g_z - (p_z - s_z) * g_x) / (
                    g_z * np.cos(beta) - g_x * np.sin(beta)
                )
                out[c, f, :, k] = y[c, f, :, k] - xi
    return out


def rig_residuals__no_rig_pose(camera_params, T_cam_world, rig_points, T_world_rig, readings):
    """The rig points used as world points, without the frame's pose."""
    cp = np.asarray(camera_params, dtype=float)
    T_cw = np.asarray(T_cam_world, dtype=float)
    p = np.asarray(rig_points, dtype=float)
    T_wr = np.asarray(T_world_rig, dtype=float)
    y = np.asarray(readings, dtype=float)
    out = np.empty_like(y)
    for f in range(T_wr.shape[0]):
        u = p
        for c in range(cp.shape[0]):
            M = T_cw[c]
            b = u @ M[:3, :3].T + M[:3, 3]
            for k in range(2):
                a, beta, s_x, s_z, p_x, p_z = cp[c, 6 * k : 6 * k + 6]
                a, beta = np.radians(a), np.radians(beta)
                e = np.array([np.cos(a), np.sin(a), 0.0])
                g_x, g_z = b @ e - p_x, b[:, 2] - p_z
                xi = ((p_x - s_x) * g_z - (p_z - s_z) * g_x) / (
                    g_z * np.cos(beta) - g_x * np.sin(beta)
                )
                out[c, f, :, k] = y[c, f, :, k] - xi
    return out


def rig_residuals__R_not_transposed(camera_params, T_cam_world, rig_points, T_world_rig, readings):
    """The rig points turned with u = p @ R + t instead of p @ R.T + t."""
    cp = np.asarray(camera_params, dtype=float)
    T_cw = np.asarray(T_cam_world, dtype=float)
    p = np.asarray(rig_points, dtype=float)
    T_wr = np.asarray(T_world_rig, dtype=float)
    y = np.asarray(readings, dtype=float)
    out = np.empty_like(y)
    for f in range(T_wr.shape[0]):
        T = T_wr[f]
        u = p @ T[:3, :3] + T[:3, 3]
        for c in range(cp.shape[0]):
            M = T_cw[c]
            b = u @ M[:3, :3].T + M[:3, 3]
            for k in range(2):
                a, beta, s_x, s_z, p_x, p_z = cp[c, 6 * k : 6 * k + 6]
                a, beta = np.radians(a), np.radians(beta)
                e = np.array([np.cos(a), np.sin(a), 0.0])
                g_x, g_z = b @ e - p_x, b[:, 2] - p_z
                xi = ((p_x - s_x) * g_z - (p_z - s_z) * g_x) / (
                    g_z * np.cos(beta) - g_x * np.sin(beta)
                )
                out[c, f, :, k] = y[c, f, :, k] - xi
    return out
