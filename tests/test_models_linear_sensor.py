"""The linear-sensor model: projection, Jacobians, reading planes, the two-sensor camera."""

from __future__ import annotations

import numpy as np
import pytest

from labkit.calib.glsdc import numerical_jacobian
from labkit.geometry import RigidTransform
from labkit.models.linear_sensor import (
    SENSOR_PARAM_NAMES,
    LinearSensor,
    LinearSensorCamera,
    planes_to_world,
)


def random_sensor(rng, *, beta=None):
    alpha = rng.uniform(-180.0, 180.0)
    b = rng.uniform(-10.0, 10.0) if beta is None else beta
    s_z = rng.uniform(-0.2, 0.3)
    return LinearSensor(
        alpha, b, rng.uniform(0.5, 2.5), s_z, rng.uniform(0.5, 2.5), s_z + rng.uniform(1.0, 2.5)
    )


def beacons(rng, n, sensor):
    z = rng.uniform(20.0, 100.0, n)
    xy = rng.uniform(-0.3, 0.3, (n, 2)) * z[:, None]
    return np.column_stack([xy, z]) + [0.0, 0.0, sensor.p_z]


def ray_line_intersection(sensor, b):
    """Where the plane through beacon b and the slit line meets the sensor line (3-D)."""
    P, S, d, slit = sensor.pinhole, sensor.centre, sensor.direction, sensor.slit
    out = []
    for bi in b:
        m = np.cross(slit, bi - P)  # normal of the plane of rays from bi through the slit
        out.append(m @ (P - S) / (m @ d))
    return np.array(out)


def section_intersection(sensor, b):
    """The same in the section: solve S + xi d = P - t g for (xi, t) with numpy."""
    sec = sensor.section(b)
    P = np.array([sensor.p_x, sensor.p_z])
    S = np.array([sensor.s_x, sensor.s_z])
    d = np.array([np.cos(np.radians(sensor.beta)), np.sin(np.radians(sensor.beta))])
    out = []
    for g in sec - P:
        xi, t = np.linalg.solve(np.column_stack([d, g]), P - S)
        assert t > 0  # the ray goes from the beacon through the slit to the sensor
        out.append(xi)
    return np.array(out)


def test_projection_equals_direct_ray_line_intersection(rng):
    for _ in range(20):
        s = random_sensor(rng)
        b = beacons(rng, 15, s)
        xi = s.measure(b)
        np.testing.assert_allclose(xi, ray_line_intersection(s, b), rtol=0, atol=1e-12)
        np.testing.assert_allclose(xi, section_intersection(s, b), rtol=0, atol=1e-12)
        # the sensor point of the reading, the slit line and the beacon are coplanar
        Q = s.sensor_point(xi)
        for bi, qi in zip(b, Q, strict=True):
            vol = np.dot(np.cross(s.slit, bi - s.pinhole), qi - s.pinhole)
            assert abs(vol) < 1e-9 * np.linalg.norm(bi - s.pinhole)


@pytest.mark.opencv
def test_beta_zero_is_cv2_project_points_along_the_sensor_axis(rng):
    from labkit.models._cv import project_points

    for _ in range(10):
        s = random_sensor(rng, beta=0.0)
        b = beacons(rng, 12, s)
        K = np.array([[s.f, 0.0, 0.0], [0.0, s.f, 0.0], [0.0, 0.0, 1.0]])
        # a pinhole camera at the slit, axes of the camera frame: image at +f, inverted here
        q = project_points(b, K, np.zeros(5), np.zeros(3), -s.pinhole)
        xi_cv = s.delta - q @ s.axis[:2]
        np.testing.assert_allclose(s.measure(b), xi_cv, rtol=0, atol=1e-12)


def test_pinhole_law_for_beta_zero(rng):
    s = random_sensor(rng, beta=0.0)
    b = beacons(rng, 10, s)
    g = s.section(b) - [s.p_x, s.p_z]
    np.testing.assert_allclose(s.measure(b), s.delta - s.f * g[:, 0] / g[:, 1], atol=1e-14)


def test_moving_along_the_slit_changes_nothing(rng):
    s = random_sensor(rng)
    b = beacons(rng, 10, s)
    moved = b + rng.normal(scale=20.0, size=(10, 1)) * s.slit
    np.testing.assert_allclose(s.measure(moved), s.measure(b), atol=1e-12)


def test_params_round_trip_and_replace(rng):
    s = random_sensor(rng)
    assert LinearSensor.from_params(s.params) == s
    assert s.replace(beta=0.0).beta == 0.0 and s.replace(beta=0.0).alpha == s.alpha
    assert SENSOR_PARAM_NAMES == ("alpha", "beta", "s_x", "s_z", "p_x", "p_z")


def test_params_jacobian_matches_finite_differences(rng):
    for _ in range(10):
        s = random_sensor(rng)
        b = beacons(rng, 8, s)
        J = s.params_jacobian(b)
        Jn = numerical_jacobian(lambda x, b=b: LinearSensor.from_params(x).measure(b), s.params)
        np.testing.assert_allclose(J, Jn, rtol=1e-6, atol=1e-9)


def test_measure_jacobian_matches_finite_differences_and_is_the_plane_normal(rng):
    s = random_sensor(rng)
    b = beacons(rng, 6, s)
    J = s.measure_jacobian(b)
    for i in range(6):
        Jn = numerical_jacobian(lambda p, i=i: s.measure(p[None, :]), b[i])
        np.testing.assert_allclose(J[i], Jn[0], rtol=1e-6, atol=1e-12)
    planes = s.reading_plane(s.measure(b))
    unit = J / np.linalg.norm(J, axis=1, keepdims=True)
    np.testing.assert_allclose(planes[:, :3], unit, atol=1e-12)


def test_reading_plane_holds_exactly_the_points_of_that_reading(rng):
    s = random_sensor(rng)
    xi = rng.uniform(-0.5, 0.5, 5)
    planes = s.reading_plane(xi)
    np.testing.assert_allclose(np.linalg.norm(planes[:, :3], axis=1), 1.0)
    for plane, x in zip(planes, xi, strict=True):
        n, c = plane[:3], plane[3]
        # random points of the plane in front of the slit
        u = np.cross(n, s.slit)
        pts = (
            s.pinhole
            + rng.uniform(30, 90, (7, 1)) * np.sign(u[2]) * u
            + rng.normal(scale=10, size=(7, 1)) * s.slit
        )
        np.testing.assert_allclose(pts @ n + c, 0.0, atol=1e-10)
        np.testing.assert_allclose(s.measure(pts), x, atol=1e-12)
        # the normal points towards larger readings
        assert s.measure(pts[:1] + 0.1 * n)[0] > x


def test_invalid_points_raise_or_give_nan():
    s = LinearSensor(45.0, 0.0, 1.77, 0.1, 1.77, 1.81)
    behind = np.array([[0.0, 0.0, 1.0], [0.0, 0.0, 50.0]])
    with pytest.raises(ValueError, match="beyond the slit"):
        s.measure(behind)
    out = s.measure(behind, invalid="nan")
    assert np.isnan(out[0]) and np.isfinite(out[1])
    with pytest.raises(ValueError, match=r"shape \(N, 3\)"):
        s.measure([[1.0, 2.0]])


def test_sensor_validation():
    with pytest.raises(ValueError, match="p_z > s_z"):
        LinearSensor(0.0, 0.0, 1.0, 2.0, 1.0, 1.0)
    with pytest.raises(ValueError, match="beta"):
        LinearSensor(0.0, 85.0, 1.0, 0.0, 1.0, 1.0)
    with pytest.raises(TypeError, match="real number"):
        LinearSensor("a", 0.0, 1.0, 0.0, 1.0, 1.0)  # type: ignore[arg-type]


def two_sensor_camera(rng):
    s1, s2 = random_sensor(rng), random_sensor(rng)
    s1 = s1.replace(alpha=-45.0 + rng.normal())
    s2 = s2.replace(alpha=45.0 + rng.normal())
    return LinearSensorCamera.from_mount(
        (s1, s2), mount=rng.normal(scale=10, size=3), euler_deg=rng.uniform(-20, 20, 3)
    )


def test_camera_measures_b0_equal_R_times_u_minus_u0(rng):
    cam = two_sensor_camera(rng)
    u = cam.T_cam_world.inverse.apply(beacons(rng, 9, cam.sensors[0]))
    R, u0 = cam.T_cam_world.R, cam.mount
    b0 = (u - u0) @ R.T
    expected = np.column_stack([s.measure(b0) for s in cam.sensors])
    np.testing.assert_allclose(cam.measure(u), expected, atol=1e-13)
    assert cam.params.shape == (12,) and len(cam.param_names) == 12
    assert cam.with_params(cam.params).params.tolist() == cam.params.tolist()


def test_camera_jacobians_match_finite_differences(rng):
    cam = two_sensor_camera(rng)
    u = cam.T_cam_world.inverse.apply(beacons(rng, 5, cam.sensors[0]))
    J = cam.params_jacobian(u).reshape(-1, 12)
    Jn = numerical_jacobian(lambda x: cam.with_params(x).measure(u).ravel(), cam.params)
    np.testing.assert_allclose(J, Jn, rtol=1e-6, atol=1e-9)
    Jp = cam.points_jacobian(u)
    for i in range(5):
        Jn = numerical_jacobian(lambda p: cam.measure(p[None, :])[0], u[i])
        np.testing.assert_allclose(Jp[i], Jn, rtol=1e-6, atol=1e-12)


def test_world_planes_contain_the_beacon(rng):
    cam = two_sensor_camera(rng)
    u = cam.T_cam_world.inverse.apply(beacons(rng, 6, cam.sensors[0]))
    planes = cam.reading_planes(cam.measure(u))
    assert planes.shape == (6, 2, 4)
    resid = np.einsum("nsk,nk->ns", planes[..., :3], u) + planes[..., 3]
    np.testing.assert_allclose(resid, 0.0, atol=1e-10)
    missing = cam.measure(u)
    missing[0, 1] = np.nan
    assert np.all(np.isnan(cam.reading_planes(missing)[0, 1]))
    T = RigidTransform.from_rvec_tvec([0.1, 0.2, 0.3], [1.0, 2.0, 3.0])
    p = planes_to_world([[0.0, 0.0, 1.0, -5.0]], T)
    x = T.inverse.apply([[0.0, 0.0, 5.0]])[0]
    assert abs(p[0, :3] @ x + p[0, 3]) < 1e-12


def test_camera_validation():
    with pytest.raises(TypeError, match="LinearSensor"):
        LinearSensorCamera(())
    s = LinearSensor(45.0, 0.0, 1.77, 0.1, 1.77, 1.81)
    with pytest.raises(TypeError, match="RigidTransform"):
        LinearSensorCamera((s,), np.eye(4))  # type: ignore[arg-type]
    with pytest.raises(ValueError, match=r"shape \(N, 1\)"):
        LinearSensorCamera((s,)).reading_planes(np.zeros((3, 2)))
