"""Galvo laser scanner calibration (labkit.calib.galvo) against the synthetic bench's truth."""

from __future__ import annotations

import numpy as np
import pytest

from labkit.calib.galvo import (
    backproject_to_plane,
    calibrate_galvo_scanner,
    fit_scale_factor,
    galvo_frame,
    galvo_origin,
    laser_plane_world,
    plane_angles_deg,
    shaft_direction,
    stage_sign,
    triangulate_galvo,
)
from labkit.errors import DegenerateConfigurationError
from labkit.geometry import R_from_euler, RigidTransform
from labkit.synthetic.galvo import SEED_POSITIONS, SEED_VOLTS, make_galvo_bench

GRID_U, GRID_S = (a.ravel() for a in np.meshgrid(SEED_VOLTS, SEED_POSITIONS))


def _exact(bench, volts=GRID_U, positions=GRID_S, **kwargs):
    px = [bench.stripe_pixels(u, s) for u, s in zip(volts, positions, strict=True)]
    return calibrate_galvo_scanner(
        bench.camera, px, volts, positions, bench.T_cam_world, **kwargs
    ), px


def _rel(a, b):
    return abs(a / b - 1)


# ----------------------------------------------------------------------- back-projection
@pytest.mark.opencv
def test_backprojection_equals_opencv_undistort_and_ray_plane_intersection(rng):
    from labkit.models._cv import undistort_points

    bench = make_galvo_bench("seed", k1=-0.25)
    cam, T = bench.camera, bench.T_cam_world
    q = rng.uniform([0, 0], [639, 479], (200, 2))
    got = backproject_to_plane(cam, q, T, z_world=12.5)
    x = undistort_points(q, cam.K, cam.dist_coeffs, max_iter=200, eps=1e-15)  # cv2
    v = np.column_stack([x, np.ones(len(x))]) @ T.R  # world directions
    C = -T.R.T @ T.t
    lam = (12.5 - C[2]) / v[:, 2]
    np.testing.assert_allclose(got, C + lam[:, None] * v, rtol=0, atol=1e-9)


def test_backprojection_round_trips_through_the_projection(rng):
    bench = make_galvo_bench("seed")
    P = np.column_stack([rng.uniform(-20, 220, 50), rng.uniform(-20, 140, 50), np.full(50, -7.0)])
    q = bench.camera.project(P, T_cam_world=bench.T_cam_world)
    np.testing.assert_allclose(
        backproject_to_plane(bench.camera, q, bench.T_cam_world, z_world=-7.0), P, atol=1e-9
    )


def test_backprojection_refuses_rays_that_miss_the_plane():
    from labkit.models import PinholeCamera

    cam = PinholeCamera(500.0, 500.0, 320.0, 240.0)
    T = RigidTransform(np.eye(3), [0.0, 0.0, -100.0])  # the plane is behind the camera
    with pytest.raises(ValueError, match="miss the plane"):
        backproject_to_plane(cam, [[320.0, 100.0]], T)
    with pytest.raises(TypeError, match="RigidTransform"):
        backproject_to_plane(cam, [[320.0, 100.0]], np.eye(4))


def test_stage_sign_comes_from_the_extrinsics():
    T = RigidTransform(np.eye(3), [0.0, 0.0, 400.0])
    assert stage_sign(T) == 1.0 and stage_sign(T, moves="toward") == -1.0
    flipped = RigidTransform(R_from_euler("x", [180.0], degrees=True), [0.0, 0.0, 400.0])
    assert stage_sign(flipped) == -1.0
    with pytest.raises(ValueError, match="away"):
        stage_sign(T, moves="up")
    edge_on = RigidTransform(R_from_euler("y", [90.0], degrees=True), [0.0, 0.0, 0.0])
    with pytest.raises(DegenerateConfigurationError, match="plane"):
        stage_sign(edge_on)


# ----------------------------------------------------------------------- the frame
def _normals(deg, shaft_tilt=(7.0, -4.0)):
    R = R_from_euler("xz", shaft_tilt, degrees=True)
    th = np.radians(deg)
    return np.column_stack([np.cos(th), np.zeros_like(th), np.sin(th)]) @ R.T, R


def test_shaft_direction_is_the_least_squares_normal_of_all_normals(rng):
    N, R = _normals([-6.0, -2.0, 1.0, 4.0, 9.0])
    np.testing.assert_allclose(shaft_direction(N, up=[0, 1, 0]), R[:, 1], atol=1e-13)
    np.testing.assert_allclose(shaft_direction(-N * 3, up=[0, -1, 0]), -R[:, 1], atol=1e-13)
    two = shaft_direction(N[:2], up=[0, 1, 0])
    cross = np.cross(N[0], N[1])
    np.testing.assert_allclose(two, cross / np.linalg.norm(cross) * np.sign(cross[1]), atol=1e-12)
    noisy = N + 1e-3 * rng.normal(size=N.shape)
    u, s, vt = np.linalg.svd(noisy / np.linalg.norm(noisy, axis=1, keepdims=True))
    n_y = shaft_direction(noisy, up=[0, 1, 0])
    assert abs(abs(n_y @ vt[-1]) - 1) < 1e-12
    with pytest.raises(DegenerateConfigurationError, match="parallel"):
        shaft_direction([N[0], 2 * N[0]], up=[0, 1, 0])
    with pytest.raises(DegenerateConfigurationError, match="perpendicular"):
        shaft_direction(N, up=R[:, 0])


def test_galvo_origin_is_where_the_shaft_crosses_y_w_zero():
    N, R = _normals([-6.0, 0.0, 5.0, 11.0])
    O = np.array([250.0, 0.0, -440.0])
    P_shaft = O + 37.0 * R[:, 1]  # any point of the shaft defines the planes
    np.testing.assert_allclose(galvo_origin(N, N @ P_shaft), O, atol=1e-9)
    with pytest.raises(DegenerateConfigurationError, match="Y_W = 0"):
        galvo_origin([N[0], N[0]], [1.0, 1.0])


def test_galvo_frame_is_a_rotation_even_for_a_skewed_first_normal(rng):
    N, R = _normals([0.0, 5.0])
    n1 = N[0] + 0.01 * R[:, 1]  # noise along the shaft
    F = galvo_frame(n1, R[:, 1])
    np.testing.assert_allclose(F.T @ F, np.eye(3), atol=1e-15)
    assert np.linalg.det(F) == pytest.approx(1.0)
    np.testing.assert_allclose(F, R, atol=1e-13)
    with pytest.raises(DegenerateConfigurationError, match="parallel"):
        galvo_frame(R[:, 1], R[:, 1])


def test_signed_plane_angles_and_the_arccos_they_replace():
    deg = np.array([-7.5, -1e-5, 0.0, 3.0, 12.0])
    N, R = _normals(deg)
    np.testing.assert_allclose(plane_angles_deg(N, R), deg, rtol=1e-13, atol=1e-15)
    arccos = np.degrees(np.arccos(np.clip(N @ N[2], -1, 1)))
    assert np.all(arccos >= 0)  # no sign: -7.5 comes out as +7.5
    # near 0 the arccos loses half the digits: 1e-5 deg is off by ~1e-4 relative or worse
    assert abs(arccos[1] - 1e-5) > 1e-9


def test_scale_factor_fit_and_its_sigma(rng):
    U = np.array(SEED_VOLTS)
    th = (U - U[0]) / 0.958 + 0.01 * rng.normal(size=U.size)
    fit = fit_scale_factor(U, th)
    p, cov = np.polyfit(U, th, 1, cov="unscaled")
    resid = th - np.polyval(p, U)
    s2 = resid @ resid / (U.size - 2)
    assert fit.deg_per_volt == pytest.approx(p[0], rel=1e-12)
    assert fit.volts_per_deg == pytest.approx(1 / p[0], rel=1e-12)
    assert fit.sigma_slope == pytest.approx(np.sqrt(s2 * cov[0, 0]), rel=1e-9)
    assert fit.sigma == pytest.approx(fit.sigma_slope / p[0] ** 2, rel=1e-12)
    assert fit.intercept_deg == pytest.approx(np.polyval(p, U[0]), abs=1e-12)
    assert "V/deg" in repr(fit)
    assert np.isnan(fit_scale_factor([0.0, 1.0], [0.0, 1.0]).sigma)
    with pytest.raises(DegenerateConfigurationError, match="two different"):
        fit_scale_factor([1.0, 1.0, 1.0], [0.0, 0.1, 0.2])


# ----------------------------------------------------------------------- the calibration
@pytest.mark.parametrize("case", ["ideal", "seed"])
@pytest.mark.parametrize("refine", [False, True])
def test_noise_free_recovery_of_shaft_origin_and_scale_factor(case, refine):
    bench = make_galvo_bench(case)
    cal, _ = _exact(bench, refine=refine)
    T = bench.T_world_galvo
    assert np.linalg.norm(cal.shaft - T.R[:, 1]) <= 1e-9
    assert np.linalg.norm(cal.origin - T.t) <= 1e-9 * np.linalg.norm(T.t)
    assert _rel(cal.volts_per_deg, bench.volts_per_deg) <= 1e-9
    np.testing.assert_allclose(cal.T_world_galvo.R, T.R, atol=1e-9)
    assert cal.rms < 1e-9 and cal.u0 == SEED_VOLTS[0]
    np.testing.assert_allclose(cal.plane_angles_deg, bench.angle_deg(cal.plane_volts), atol=1e-9)


def test_dac_gain_error_puts_the_scale_factor_below_the_specification():
    bench = make_galvo_bench("seed")
    cal, _ = _exact(bench)
    assert bench.ideal_volts_per_deg == 1.0
    assert cal.volts_per_deg == pytest.approx(0.958, rel=1e-9)
    assert cal.volts_per_deg < bench.ideal_volts_per_deg


def test_arccos_angles_lose_the_sign_when_u0_is_inside_the_scan():
    bench = make_galvo_bench("seed")
    cal, _ = _exact(bench, u0=1.0, refine=False)
    assert _rel(cal.volts_per_deg, bench.volts_per_deg) <= 1e-9  # signed angles
    N = cal.plane_normals
    j = int(np.argmin(np.abs(cal.plane_volts - 1.0)))
    unsigned = np.degrees(np.arccos(np.clip(N @ N[j], -1.0, 1.0)))
    wrong = fit_scale_factor(cal.plane_volts, unsigned).volts_per_deg
    assert _rel(wrong, bench.volts_per_deg) > 0.5


def test_misaligned_stage_bias_is_deterministic_and_comes_from_the_stage_geometry():
    bench = make_galvo_bench("misaligned_stage")
    a1, _ = _exact(bench, refine=False)
    a2, _ = _exact(bench, refine=False)
    assert a1.volts_per_deg == a2.volts_per_deg  # bit for bit
    bias = a1.volts_per_deg / bench.volts_per_deg - 1
    assert -0.005 < bias < -0.001  # planes squeezed along Z_W: the angles come out too large
    refined, _ = _exact(bench)
    assert refined.volts_per_deg / bench.volts_per_deg - 1 < -0.005
    # told where the stage really goes, the same stripes give the truth back
    right, _ = _exact(bench, stage_axis_world=bench.stage_axis_world)
    assert _rel(right.volts_per_deg, bench.volts_per_deg) <= 1e-9
    assert np.linalg.norm(right.origin - bench.T_world_galvo.t) <= 1e-9 * 600


def test_mirror_offset_keeps_the_angles_but_moves_the_planes_off_the_shaft():
    bench = make_galvo_bench("mirror_offset")
    closed, _ = _exact(bench, refine=False)
    # each plane still turns by twice the mirror angle: the straight-line fit is exact
    assert _rel(closed.volts_per_deg, bench.volts_per_deg) <= 1e-9
    # but no line lies in all planes: the origin (and the refined model) are off
    assert np.linalg.norm(closed.origin - bench.T_world_galvo.t) > 1.0
    refined, _ = _exact(bench)
    assert refined.rms > 1e-3


def test_refinement_finds_the_least_squares_optimum_of_all_stripe_points(rng):
    from scipy.optimize import least_squares

    from labkit.geometry import R_from_rvec

    bench = make_galvo_bench("seed")
    px = [
        bench.stripe_pixels(u, s, noise_px=0.1, rng=rng)
        for u, s in zip(GRID_U, GRID_S, strict=True)
    ]
    cal = calibrate_galvo_scanner(bench.camera, px, GRID_U, GRID_S, bench.T_cam_world)
    P = np.vstack(cal.stripe_points)
    U = np.concatenate([np.full(len(p), u) for p, u in zip(cal.stripe_points, GRID_U, strict=True)])

    def resid(x):
        T = RigidTransform(R_from_rvec(x[:3]), [x[3], 0.0, x[4]])
        n, d = laser_plane_world(T, U, volts_per_deg=x[5], u0=cal.u0)
        return np.sum(n * P, axis=1) - d

    ref = least_squares(
        resid,
        cal.params + [1e-3, -1e-3, 1e-3, 0.2, -0.2, 1e-3],
        method="lm",
        xtol=1e-15,
        ftol=1e-15,
        gtol=1e-15,
    )
    np.testing.assert_allclose(cal.params, ref.x, rtol=1e-8, atol=1e-8)
    np.testing.assert_allclose(np.concatenate(cal.residuals), resid(cal.params), atol=1e-10)
    # the covariance matches sigma^2 (J^T J)^-1 for the (a, origin) block
    J = ref.jac
    s2 = ref.fun @ ref.fun / (len(P) - 6)
    cov = s2 * np.linalg.inv(J.T @ J)
    np.testing.assert_allclose(
        np.sqrt(np.diag(cal.covariance))[3:], np.sqrt(np.diag(cov))[3:], rtol=2e-2
    )
    assert cal.std["a"] < 5e-3 and cal.converged


def test_result_contract_and_triangulation():
    bench = make_galvo_bench("seed")
    cal, px = _exact(bench)
    from labkit.calib.result import CONTRACT_FIELDS

    for name in CONTRACT_FIELDS:
        assert hasattr(cal, name)
    assert cal.param_names == ("rx", "ry", "rz", "ox", "oz", "a")
    assert len(cal.residuals) == len(px) and cal.poses == (bench.T_cam_world,)
    assert "GalvoCalibration" in repr(cal) and set(cal.std) == set(cal.param_names)
    # triangulate the exact stripe pixels back onto the exact stripe line
    pts = bench.stripe_points(3.0, 12.5, n=60)
    q = bench.camera.project(pts, T_cam_world=bench.T_cam_world)
    world = cal.triangulate(q, 3.0, frame="world")
    np.testing.assert_allclose(world, pts, atol=1e-8)
    galvo = cal.triangulate(q, np.full(len(q), 3.0))
    np.testing.assert_allclose(cal.T_world_galvo.apply(galvo), pts, atol=1e-8)
    cam = cal.triangulate(q, 3.0, frame="camera")
    np.testing.assert_allclose(cam, bench.T_cam_world.apply(pts), atol=1e-8)
    np.testing.assert_allclose(cal.T_cam_galvo.apply(galvo), cam, atol=1e-8)
    n, d = cal.plane_world([3.0])
    np.testing.assert_allclose(n[0], bench.plane_world(3.0)[0], atol=1e-10)


def test_triangulation_of_rays_parallel_to_the_plane():
    from labkit.models import PinholeCamera

    cam = PinholeCamera(500.0, 500.0, 320.0, 240.0)
    I = RigidTransform()
    with pytest.raises(ValueError, match="miss their laser plane"):
        triangulate_galvo(cam, [[320.0, 240.0]], 0.0, I, I, volts_per_deg=1.0, u0=90.0)
    out = triangulate_galvo(
        cam, [[320.0, 240.0]], 0.0, I, I, volts_per_deg=1.0, u0=90.0, invalid="nan"
    )
    assert np.isnan(out).all()
    with pytest.raises(ValueError, match="frame"):
        triangulate_galvo(cam, [[1.0, 1.0]], 0.0, I, I, volts_per_deg=1.0, u0=0.0, frame="x")


def test_calibration_degeneracies():
    bench = make_galvo_bench("seed")
    U, S = GRID_U, GRID_S
    px = [bench.stripe_pixels(u, s) for u, s in zip(U, S, strict=True)]
    two = np.isin(U, SEED_VOLTS[:2])
    with pytest.raises(DegenerateConfigurationError, match="3 or more voltages"):
        calibrate_galvo_scanner(
            bench.camera,
            [p for p, k in zip(px, two, strict=True) if k],
            U[two],
            S[two],
            bench.T_cam_world,
        )
    one_pos = S == 0
    with pytest.raises(DegenerateConfigurationError, match="one stage position"):
        calibrate_galvo_scanner(
            bench.camera,
            [p for p, k in zip(px, one_pos, strict=True) if k],
            U[one_pos],
            S[one_pos],
            bench.T_cam_world,
        )
    with pytest.raises(ValueError, match="one voltage per stripe"):
        calibrate_galvo_scanner(bench.camera, px, U[:-1], S, bench.T_cam_world)
    with pytest.raises(ValueError, match="not one of the scanned voltages"):
        calibrate_galvo_scanner(bench.camera, px, U, S, bench.T_cam_world, u0=0.0)


@pytest.mark.slow
def test_seed_protocol_from_rendered_images_recovers_a_within_half_a_percent():
    """Twenty rendered board views -> Zhang -> 36 rendered stripe images -> a within 0.5 %."""
    from labkit.calib.zhang import calibrate_zhang
    from labkit.stripes import stripe_centres
    from labkit.synthetic import make_chessboard
    from labkit.targets import detect_board

    bench = make_galvo_bench("seed")
    rng = np.random.default_rng(7)
    images, _ = bench.board_views(rng, 20, supersample=2)
    corners = [detect_board(im, bench.pattern_size, diagnose=False).corners for im in images]
    zc = calibrate_zhang(
        make_chessboard(bench.pattern_size, bench.square_size),
        corners,
        bench.image_size,
        distortion="radial2",
    )
    px = [
        stripe_centres(
            bench.render_stripe(u, s, noise_std=2.0, rng=rng), background=100.0, half_window=5
        )
        for u, s in zip(GRID_U, GRID_S, strict=True)
    ]
    for refine in (False, True):
        cal = calibrate_galvo_scanner(zc.camera, px, GRID_U, GRID_S, zc.poses[-1], refine=refine)
        assert _rel(cal.volts_per_deg, bench.volts_per_deg) < 0.005
        assert cal.volts_per_deg < bench.ideal_volts_per_deg
        assert np.linalg.norm(cal.origin - bench.T_world_galvo.t) < 2.0
