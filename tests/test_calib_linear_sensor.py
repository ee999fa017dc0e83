"""Calibrating a linear-sensor camera by GLSDC, its pose, and triangulation from planes."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import least_squares

from labkit.calib.glsdc import numerical_jacobian
from labkit.calib.linear_sensor import (
    POSE_PARAM_NAMES,
    calibrate_linear_camera,
    camera_jacobian,
    camera_param_names,
    camera_with_params,
    estimate_linear_camera_pose,
    left_jacobian_so3,
    simulation_study,
    triangulate_beacons,
    triangulate_planes,
)
from labkit.errors import DegenerateConfigurationError
from labkit.exercises.lab06.scene import (
    BEACONS_WORLD,
    IDEAL,
    NOISE_SIGMA,
    TRUE,
    look_at,
    make_beacons_cam,
)
from labkit.geometry import R_from_rvec, RigidTransform
from labkit.models.linear_sensor import LinearSensorCamera


def test_noise_free_glsdc_recovers_every_parameter():
    y = TRUE.measure(BEACONS_WORLD)
    res = calibrate_linear_camera(IDEAL, BEACONS_WORLD, y)
    rel = np.abs(res.camera.params / TRUE.params - 1)
    assert rel.max() <= 1e-9
    assert res.converged and res.rms < 1e-12
    assert res.param_names == IDEAL.param_names
    assert res.residuals.shape == (8, 2) and res.poses[0] == TRUE.T_cam_world
    assert set(res.std) == set(res.param_names)


def test_glsdc_equals_scipy_least_squares_at_the_minimum(rng):
    y = TRUE.measure(BEACONS_WORLD) + rng.normal(scale=NOISE_SIGMA, size=(8, 2))
    res = calibrate_linear_camera(IDEAL, BEACONS_WORLD, y, tol=1e-14, max_iter=100)

    def fun(x):  # in units of the noise, so that scipy's tolerances mean something
        return (IDEAL.with_params(x).measure(BEACONS_WORLD).ravel() - y.ravel()) / NOISE_SIGMA

    def jac(x):
        return IDEAL.with_params(x).params_jacobian(BEACONS_WORLD).reshape(-1, 12) / NOISE_SIGMA

    # p_z and s_z are 0.9999 correlated: the valley is flat, and scipy's first stop can be
    # 1e-8 short of the minimum; a second run from there polishes it.
    x = IDEAL.params
    for _ in range(2):
        x = least_squares(fun, x, jac=jac, method="dogbox", xtol=1e-15, ftol=1e-15, gtol=1e-15).x
    np.testing.assert_allclose(res.params, x, rtol=1e-8, atol=0)
    assert res.fit.cost / NOISE_SIGMA**2 <= np.sum(fun(x) ** 2) * (1 + 1e-12)


def test_sigma_and_correlations_explain_depth_less_accurate(rng):
    y = TRUE.measure(BEACONS_WORLD)
    res = calibrate_linear_camera(IDEAL, BEACONS_WORLD, y + 0.0, sigma=NOISE_SIGMA)
    assert res.sigma2 == 1.0
    for k in (1, 2):
        assert res.corr(f"s{k}.s_z", f"s{k}.p_z") > 0.999
        assert res.corr(f"s{k}.s_x", f"s{k}.p_x") > 0.999
        # the slit and sensor depths are uncertain, their difference f is not
        i, j = res.param_names.index(f"s{k}.s_z"), res.param_names.index(f"s{k}.p_z")
        C = res.covariance
        sd_f = np.sqrt(C[i, i] + C[j, j] - 2 * C[i, j])
        assert sd_f < 0.05 * res.std[f"s{k}.p_z"]
    np.testing.assert_allclose(np.diag(res.correlation), 1.0)


def test_pose_free_with_all_intrinsics_is_degenerate_and_says_so(rng):
    U = TRUE.T_cam_world.inverse.apply(make_beacons_cam(rng, 20))
    with pytest.raises(DegenerateConfigurationError, match="null space"):
        calibrate_linear_camera(IDEAL, U, TRUE.measure(U), free=camera_param_names(IDEAL))
    y = TRUE.measure(BEACONS_WORLD)
    with pytest.raises(DegenerateConfigurationError, match="readings for"):
        calibrate_linear_camera(IDEAL, BEACONS_WORLD[:5], y[:5])
    with pytest.raises(ValueError, match="unknown"):
        calibrate_linear_camera(IDEAL, BEACONS_WORLD, y, free=("s1.gamma",))
    with pytest.raises(ValueError, match=r"shape \(8, 2\)"):
        calibrate_linear_camera(IDEAL, BEACONS_WORLD, y[:, :1])


def test_pose_and_some_intrinsics_recovered_together(rng):
    cam = TRUE.with_pose(
        RigidTransform(
            R_from_rvec([0.02, -0.01, 0.03]) @ TRUE.T_cam_world.R, TRUE.T_cam_world.t + 0.5
        )
    )
    U = cam.T_cam_world.inverse.apply(make_beacons_cam(rng, 20))
    free = ("s1.beta", "s1.s_z", "s2.alpha", "s2.s_x", *POSE_PARAM_NAMES)
    start = cam.with_params(TRUE.params).with_pose(TRUE.T_cam_world)
    start = start.with_params(np.where(np.isin(start.param_names, free), IDEAL.params, cam.params))
    res = calibrate_linear_camera(start, U, cam.measure(U), free=free)
    np.testing.assert_allclose(res.camera.params, cam.params, rtol=1e-9)
    np.testing.assert_allclose(
        res.camera.T_cam_world.as_matrix(), cam.T_cam_world.as_matrix(), atol=1e-9
    )


def test_camera_pose_jacobian_matches_finite_differences(rng):
    start = TRUE
    U = start.T_cam_world.inverse.apply(make_beacons_cam(rng, 6))
    x = np.concatenate([start.params, [0.1, -0.2, 0.15], start.mount + 1.0])
    J = camera_jacobian(camera_with_params(start, x), x[12:15], U)
    Jn = numerical_jacobian(lambda v: camera_with_params(start, v).measure(U).ravel(), x)
    np.testing.assert_allclose(J, Jn, rtol=1e-6, atol=1e-9)


def test_left_jacobian_of_so3(rng):
    w = rng.normal(size=3)
    dw = 1e-7 * rng.normal(size=3)
    lhs = R_from_rvec(w + dw)
    rhs = R_from_rvec(left_jacobian_so3(w) @ dw) @ R_from_rvec(w)
    np.testing.assert_allclose(lhs, rhs, atol=1e-13)


def test_linear_pose_from_planes_exact_for_planar_and_spread_beacons(rng):
    for planar in (True, False):
        T = look_at(rng.uniform(-80, 80, 3) + [0, 0, 100.0], rng.normal(size=3))
        cam = TRUE.with_pose(T)
        if planar:
            th = np.linspace(0, 2 * np.pi, 8, endpoint=False)
            U = np.column_stack([10 * np.cos(th), 10 * np.sin(th), np.zeros(8)])
        else:
            U = rng.uniform(-12, 12, (10, 3))
        est = estimate_linear_camera_pose(TRUE, U, cam.measure(U))
        np.testing.assert_allclose(est.as_matrix(), T.as_matrix(), atol=1e-8)
    with pytest.raises(DegenerateConfigurationError, match="collinear"):
        estimate_linear_camera_pose(TRUE, [[0, 0, 0], [1, 1, 1], [2, 2, 2.0]], np.zeros((3, 2)))


def test_triangulation_exact_and_degenerate(rng):
    c1 = TRUE.with_pose(look_at(np.array([-60.0, -80, 30]), np.zeros(3)))
    c2 = IDEAL.with_pose(look_at(np.array([70.0, -70, 40]), np.zeros(3)))
    u = rng.uniform(-10, 10, (5, 3))
    np.testing.assert_allclose(
        triangulate_beacons([c1, c2], [c1.measure(u), c2.measure(u)]), u, atol=1e-9
    )
    y2 = c2.measure(u)
    y2[:, 1] = np.nan  # camera 2 sees with one sensor only: three planes remain
    np.testing.assert_allclose(triangulate_beacons([c1, c2], [c1.measure(u), y2]), u, atol=1e-9)
    one_camera = c1.reading_planes(c1.measure(u))[0]
    with pytest.raises(DegenerateConfigurationError, match="two cameras"):
        triangulate_planes(one_camera)
    parallel = np.array([[1, 0, 0, 0.0], [1, 0, 0, -1.0], [0, 1, 0, 0.0]])
    with pytest.raises(DegenerateConfigurationError, match="line"):
        triangulate_planes(parallel)
    scaled = np.array([[2, 0, 0, -2.0], [0, 3, 0, -6.0], [0, 0, 0.5, -1.5]])
    np.testing.assert_allclose(triangulate_planes(scaled), [1, 2, 3])


def test_simulation_study_is_seeded_and_shaped():
    a = simulation_study(TRUE, IDEAL, BEACONS_WORLD, sigma=NOISE_SIGMA, trials=3, rng=4)
    b = simulation_study(TRUE, IDEAL, BEACONS_WORLD, sigma=NOISE_SIGMA, trials=3, rng=4)
    assert a.shape == (3, 2, 6)
    np.testing.assert_array_equal(a, b)
    z = simulation_study(TRUE, IDEAL, BEACONS_WORLD, sigma=0.0, trials=1, rng=0)
    assert z.max() < 1e-7
    with pytest.raises(ValueError, match="trials"):
        simulation_study(TRUE, IDEAL, BEACONS_WORLD, sigma=NOISE_SIGMA, trials=0, rng=0)


def test_inputs_are_not_mutated():
    y = TRUE.measure(BEACONS_WORLD)
    U = BEACONS_WORLD.copy()
    y0 = y.copy()
    calibrate_linear_camera(IDEAL, U, y)
    np.testing.assert_array_equal(U, BEACONS_WORLD)
    np.testing.assert_array_equal(y, y0)
    assert isinstance(IDEAL, LinearSensorCamera)
