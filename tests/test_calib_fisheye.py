from __future__ import annotations

import numpy as np
import pytest

from labkit.calib.fisheye import (
    FISHEYE_CALIBRATION_MODELS,
    calibrate_fisheye,
    calibrate_fisheye_stereo,
    fit_fisheye_pose,
    initial_fisheye,
    pose_from_rays,
    ray_polynomial_from_views,
)
from labkit.calib.result import CONTRACT_FIELDS
from labkit.errors import DegenerateConfigurationError
from labkit.geometry import R_from_rvec, RigidTransform
from labkit.models import Equidistant, Equisolid, KannalaBrandt, Orthographic, Stereographic
from labkit.synthetic import make_chessboard

SIZE = (1280, 960)
BOARD = make_chessboard((9, 6), 30.0)


def board_facing(direction, distance, tilt_rvec):
    """Pose of BOARD centred on a ray, facing the camera, then tilted by ``tilt_rvec``."""
    z = np.asarray(direction, float) / np.linalg.norm(direction)
    up = np.array([0.0, 1.0, 0.0]) if abs(z[1]) < 0.9 else np.array([1.0, 0.0, 0.0])
    x = np.cross(up, z)
    x /= np.linalg.norm(x)
    R = np.column_stack([x, np.cross(z, x), z]) @ R_from_rvec(tilt_rvec)
    return RigidTransform(R, z * distance - R @ BOARD.mean(axis=0))


def inside(q, size, margin=5.0):
    w, h = size
    return bool(
        np.all(np.isfinite(q))
        and q.min() >= margin
        and q[:, 0].max() <= w - 1 - margin
        and q[:, 1].max() <= h - 1 - margin
    )


def fisheye_scene(cam, n, max_theta_deg, rng, size=SIZE, board=BOARD):
    """``n`` views of the board all inside the image, centred up to ``max_theta_deg`` off-axis."""
    poses, views = [], []
    while len(poses) < n:
        th = np.radians(rng.uniform(0.0, max_theta_deg))
        ph = rng.uniform(0.0, 2 * np.pi)
        d = [np.sin(th) * np.cos(ph), np.sin(th) * np.sin(ph), np.cos(th)]
        axis = rng.normal(size=3) * [1.0, 1.0, 0.3]
        tilt = np.radians(rng.uniform(5.0, 40.0)) * axis / np.linalg.norm(axis)
        T = board_facing(d, rng.uniform(250.0, 500.0), tilt)
        q = cam.project(T.apply(board), invalid="nan")
        if not inside(q, size):
            continue
        poses.append(T)
        views.append(q)
    return poses, views


CASES = [
    ("kb4", KannalaBrandt(380.0, 382.0, 645.0, 478.0, k=(0.02, -0.01, 0.003, -0.0005)), 85),
    ("kb4", KannalaBrandt(300.0, 300.5, 641.0, 481.0, k=(-0.03, 0.004, -0.0005, 0.0)), 105),
    ("equisolid", Equisolid(300.0, 642.0, 482.0), 105),
    ("equidistant", Equidistant(400.0, 640.0, 480.0), 75),
    ("stereographic", Stereographic(250.0, 636.0, 483.0), 95),
    ("orthographic", Orthographic(450.0, 640.0, 478.0), 75),
]


def truth_of(cal, cam):
    return np.array([cam.params[type(cam).PARAM_NAMES.index(n)] for n in cal.param_names])


@pytest.mark.parametrize(("model", "cam", "max_theta"), CASES)
def test_noise_free_recovery_without_a_guess(model, cam, max_theta):
    poses, views = fisheye_scene(cam, 12, max_theta, np.random.default_rng(4))
    cal = calibrate_fisheye(BOARD, views, SIZE, model=model)
    np.testing.assert_allclose(cal.params, truth_of(cal, cam), rtol=1e-9, atol=1e-9)
    assert cal.rms < 1e-9 and cal.converged
    for T, Te in zip(poses, cal.poses, strict=True):
        np.testing.assert_allclose(Te.t, T.t, atol=1e-7)


def test_lens_wider_than_180_degrees():
    cam = Equisolid(300.0, 642.0, 482.0)
    _, views = fisheye_scene(cam, 12, 110, np.random.default_rng(1))
    for model in ("equisolid", "kb4"):
        cal = calibrate_fisheye(BOARD, views, SIZE, model=model)
        assert cal.max_incidence_deg > 100  # boards seen behind the image plane
        if model == "equisolid":
            np.testing.assert_allclose(cal.params, cam.params, rtol=1e-9)
        else:  # Kannala-Brandt approximates the equisolid mapping closely
            assert cal.rms < 0.5


@pytest.mark.parametrize(("model", "cam", "max_theta"), [CASES[0], CASES[2], CASES[4]])
def test_noisy_recovery_within_reported_sigma(model, cam, max_theta):
    rng = np.random.default_rng(11)
    z_all = []
    for _ in range(6):
        _, views = fisheye_scene(cam, 15, max_theta, rng)
        noisy = [q + rng.normal(0.0, 0.3, q.shape) for q in views]
        cal = calibrate_fisheye(BOARD, noisy, SIZE, model=model)
        sigma = np.array([cal.std[n] for n in cal.param_names])
        z_all.append((cal.params - truth_of(cal, cam)) / sigma)
        assert 0.25 < cal.rms / (0.3 * np.sqrt(2)) < 1.1  # rms per point of N(0, 0.3) per axis
    z = np.array(z_all)
    assert np.abs(z).max() < 4.5  # 6 trials x n parameters of N(0, 1)
    assert 0.4 < np.sqrt(np.mean(z**2)) < 1.8  # the reported sigma is the scatter


def test_result_contract_and_repr():
    cam = CASES[0][1]
    _, views = fisheye_scene(cam, 8, 80, np.random.default_rng(2))
    cal = calibrate_fisheye(BOARD, views, SIZE)
    for name in CONTRACT_FIELDS:
        getattr(cal, name)
    assert cal.param_names == KannalaBrandt.PARAM_NAMES and cal.model == "kb4"
    assert set(cal.std) == set(cal.param_names)
    assert cal.covariance.shape == (8, 8) and len(cal.residuals) == 8
    assert cal.per_view_rms.shape == (8,) and cal.K.shape == (3, 3) and cal.D.shape == (4,)
    assert cal.rvecs.shape == (8, 3) and cal.tvecs.shape == (8, 3)
    assert "FisheyeCalibration(model='kb4'" in repr(cal)
    assert "fx =" in cal.summary() and "deg off the axis" in cal.summary()


def test_lower_order_and_fixed_parameters():
    cam = KannalaBrandt(380.0, 382.0, 645.0, 478.0, k=(0.02, -0.01, 0.0, 0.0))
    _, views = fisheye_scene(cam, 10, 80, np.random.default_rng(3))
    cal = calibrate_fisheye(BOARD, views, SIZE, model="kb2")
    assert cal.param_names == ("fx", "fy", "cx", "cy", "k1", "k2")
    np.testing.assert_allclose(cal.camera.params, cam.params, rtol=1e-9, atol=1e-12)
    start = KannalaBrandt(370.0, 370.0, 645.0, 478.0)
    fixed = calibrate_fisheye(BOARD, views, SIZE, model="kb2", fix=("cx", "cy"), initial=start)
    assert fixed.param_names == ("fx", "fy", "k1", "k2")
    np.testing.assert_allclose(fixed.params, [380.0, 382.0, 0.02, -0.01], rtol=1e-9)


def test_closed_form_start_is_close():
    cam = Equisolid(300.0, 639.5, 479.5)
    poses, views = fisheye_scene(cam, 8, 100, np.random.default_rng(5))
    rp = ray_polynomial_from_views(BOARD, views, SIZE)
    rho = np.linspace(5.0, rp.max_radius, 20)
    # a quartic a(rho) is not exactly the equisolid mapping: a start within a couple of degrees
    assert np.abs(np.degrees(rp.theta(rho) - cam.theta_from_r(rho))).max() < 2.0
    for T, Te in zip(poses, rp.poses, strict=True):
        assert np.linalg.norm(Te.t - T.t) < 0.05 * np.linalg.norm(T.t)
    start, poses0 = initial_fisheye("equisolid", BOARD, views, SIZE)
    assert abs(start.f - 300.0) < 3.0 and len(poses0) == 8
    assert "RayPolynomial(" in repr(rp)


def test_pose_from_rays_any_incidence():
    rng = np.random.default_rng(6)
    for _ in range(20):
        T = RigidTransform.from_rvec_tvec(rng.normal(size=3), rng.normal(size=3) * 100.0)
        p = T.apply(BOARD)
        est = pose_from_rays(BOARD, p * rng.uniform(0.5, 2.0, (len(p), 1)))
        np.testing.assert_allclose(est.R, T.R, atol=1e-9)
        np.testing.assert_allclose(est.t, T.t, atol=1e-7)


def test_fit_fisheye_pose_beyond_90_degrees():
    cam = Equisolid(300.0, 640.0, 480.0)
    T = board_facing([1.0, 0.2, -0.25], 300.0, [0.1, -0.2, 0.0])
    q = cam.project(T.apply(BOARD))
    est = fit_fisheye_pose(cam, BOARD, q)
    np.testing.assert_allclose(est.t, T.t, atol=1e-7)


def test_degeneracies_and_bad_input():
    cam = CASES[0][1]
    _, views = fisheye_scene(cam, 3, 80, np.random.default_rng(7))
    with pytest.raises(DegenerateConfigurationError, match="at least 2 views"):
        calibrate_fisheye(BOARD, views[:1], SIZE)
    with pytest.raises(ValueError, match="unknown fisheye model 'kb9'"):
        calibrate_fisheye(BOARD, views, SIZE, model="kb9")
    with pytest.raises(ValueError, match="cannot fix \\['k4'\\]"):
        calibrate_fisheye(BOARD, views, SIZE, model="kb2", fix=("k4",))
    with pytest.raises(ValueError, match="outside the 640x480 image"):
        calibrate_fisheye(BOARD, views, (640, 480))
    flat = [
        cam.project(RigidTransform(np.eye(3), [dx, dy, 400.0]).apply(BOARD - [120, 75, 0]))
        for dx, dy in [(0, 0), (150, 0), (0, 150), (-150, -100)]
    ]
    with pytest.raises(DegenerateConfigurationError, match="all 4 boards are parallel"):
        calibrate_fisheye(BOARD, flat, SIZE)
    with pytest.raises(TypeError, match="expected `initial` to be a KannalaBrandt"):
        calibrate_fisheye(BOARD, views, SIZE, initial=Equisolid(300.0, 640.0, 480.0))
    assert set(FISHEYE_CALIBRATION_MODELS) >= {"kb4", "equisolid", "equidistant"}


def test_inputs_not_mutated():
    cam = CASES[0][1]
    _, views = fisheye_scene(cam, 6, 80, np.random.default_rng(8))
    before = [v.copy() for v in views]
    board = BOARD.copy()
    calibrate_fisheye(board, views, SIZE)
    for a, b in zip(views, before, strict=True):
        np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(board, BOARD)


# ----------------------------------------------------------------------------- stereo
def stereo_scene(rng, n=10):
    camL = KannalaBrandt(380.0, 382.0, 645.0, 478.0, k=(0.02, -0.01, 0.003, -0.0005))
    camR = KannalaBrandt(376.0, 377.0, 638.0, 484.0, k=(0.018, -0.008, 0.002, -0.0004))
    T_rl = RigidTransform.from_rvec_tvec([0.01, -0.3, 0.02], [-120.0, 3.0, 10.0])
    left, right, poses = [], [], []
    while len(poses) < n:
        P, q = fisheye_scene(camL, 1, 70, rng)
        qr = camR.project((T_rl @ P[0]).apply(BOARD), invalid="nan")
        if not inside(qr, SIZE):
            continue
        poses.append(P[0])
        left.append(q[0])
        right.append(qr)
    return camL, camR, T_rl, left, right


def test_stereo_noise_free_and_contract():
    camL, camR, T_rl, left, right = stereo_scene(np.random.default_rng(9))
    st = calibrate_fisheye_stereo(BOARD, left, right, SIZE)
    np.testing.assert_allclose(st.T_right_left.t, T_rl.t, atol=1e-7)
    np.testing.assert_allclose(st.T_right_left.R, T_rl.R, atol=1e-10)
    np.testing.assert_allclose(st.camera.params, camL.params, rtol=1e-9)
    np.testing.assert_allclose(st.camera_right.params, camR.params, rtol=1e-9)
    assert st.rms < 1e-9 and st.per_view_rms.shape == (10, 2)
    assert st.param_names[:2] == ("left.fx", "left.fy") and st.param_names[-1] == "tz"
    assert "FisheyeStereoCalibration(model='kb4'" in repr(st)
    assert abs(st.baseline - np.linalg.norm(T_rl.t)) < 1e-6
    fixed = calibrate_fisheye_stereo(BOARD, left, right, SIZE, fix_intrinsics=True)
    assert fixed.param_names == ("rx", "ry", "rz", "tx", "ty", "tz")
    with pytest.raises(ValueError, match="left camera has 10 views but the right has 9"):
        calibrate_fisheye_stereo(BOARD, left, right[:9], SIZE)


# ----------------------------------------------------------------------------- OpenCV
@pytest.mark.opencv
def test_agrees_with_opencv_fisheye_calibrate():
    cv2 = pytest.importorskip("cv2")
    rng = np.random.default_rng(0)
    cam = CASES[0][1]
    _, views = fisheye_scene(cam, 15, 75, rng)  # cv2.fisheye cannot see beyond 90 degrees
    noisy = [q + rng.normal(0.0, 0.3, q.shape) for q in views]
    cal = calibrate_fisheye(BOARD, noisy, SIZE)
    flags = (
        cv2.fisheye.CALIB_RECOMPUTE_EXTRINSIC
        | cv2.fisheye.CALIB_FIX_SKEW
        | cv2.fisheye.CALIB_USE_INTRINSIC_GUESS
    )
    crit = (cv2.TERM_CRITERIA_COUNT + cv2.TERM_CRITERIA_EPS, 300, 1e-12)
    rms, K, D, _, _ = cv2.fisheye.calibrate(
        [BOARD.reshape(-1, 1, 3)] * len(noisy),
        [q.reshape(-1, 1, 2) for q in noisy],
        SIZE,
        cam.K.copy(),  # a good guess: cv2.fisheye fails without one
        np.array(cam.coeffs).reshape(4, 1),
        flags=flags,
        criteria=crit,
    )
    ocv = np.array([K[0, 0], K[1, 1], K[0, 2], K[1, 2], *D.ravel()])
    assert abs(rms - cal.rms) < 1e-9
    np.testing.assert_allclose(cal.params[:4], ocv[:4], rtol=1e-6)
    np.testing.assert_allclose(cal.params[4:], ocv[4:], rtol=1e-6)
    sigma = np.array([cal.std[n] for n in cal.param_names])
    assert np.all(np.abs(cal.params - ocv) < 1e-5 * sigma)


@pytest.mark.opencv
def test_projection_agrees_with_opencv_fisheye():
    cv2 = pytest.importorskip("cv2")
    cam = CASES[0][1]
    poses, views = fisheye_scene(cam, 3, 75, np.random.default_rng(1))
    for T, q in zip(poses, views, strict=True):
        ref, _ = cv2.fisheye.projectPoints(
            BOARD.reshape(-1, 1, 3), T.rvec, T.t, cam.K, np.array(cam.coeffs)
        )
        np.testing.assert_allclose(q, ref.reshape(-1, 2), atol=1e-9)


@pytest.mark.opencv
def test_stereo_agrees_with_opencv_fix_intrinsic():
    cv2 = pytest.importorskip("cv2")
    rng = np.random.default_rng(12)
    camL, camR, T_rl, left, right = stereo_scene(rng)
    left = [q + rng.normal(0.0, 0.2, q.shape) for q in left]
    right = [q + rng.normal(0.0, 0.2, q.shape) for q in right]
    st = calibrate_fisheye_stereo(BOARD, left, right, SIZE, fix_intrinsics=True)
    crit = (cv2.TERM_CRITERIA_COUNT + cv2.TERM_CRITERIA_EPS, 300, 1e-12)
    out = cv2.fisheye.stereoCalibrate(
        [BOARD.reshape(-1, 1, 3)] * len(left),
        [q.reshape(-1, 1, 2) for q in left],
        [q.reshape(-1, 1, 2) for q in right],
        st.camera.K.copy(),
        st.left.D.reshape(4, 1).copy(),
        st.camera_right.K.copy(),
        st.right.D.reshape(4, 1).copy(),
        SIZE,
        flags=cv2.fisheye.CALIB_FIX_INTRINSIC,
        criteria=crit,
    )
    R, T = out[5], out[6]
    np.testing.assert_allclose(st.T_right_left.t, T.ravel(), rtol=1e-5, atol=1e-4)
    np.testing.assert_allclose(st.T_right_left.R, R, atol=1e-6)


# ----------------------------------------------------------------------------- rendered images
@pytest.mark.slow
@pytest.mark.opencv
@pytest.mark.parametrize(
    ("model", "cam", "max_theta"),
    [
        ("kb4", KannalaBrandt(300.0, 300.5, 641.0, 481.0, k=(-0.03, 0.004, -0.0005, 0.0)), 80),
        ("equisolid", Equisolid(290.0, 642.0, 478.0), 100),  # a 200-degree lens
    ],
)
def test_rendered_boards_recover_the_truth_within_sigma(model, cam, max_theta):
    from labkit.synthetic import render_board_image
    from labkit.targets import detect_board

    poses, _ = fisheye_scene(cam, 14, max_theta, np.random.default_rng(101))
    views = []
    for T in poses:
        img, _ = render_board_image(cam, T, (9, 6), 30.0, image_size=SIZE)
        det = detect_board(img, (9, 6))
        if det.found:
            views.append(det.corners)
    assert len(views) >= 12
    cal = calibrate_fisheye(BOARD, views, SIZE, model=model)
    sigma = np.array([cal.std[n] for n in cal.param_names])
    z = (cal.params - truth_of(cal, cam)) / sigma
    assert np.abs(z).max() < 3.5, z
    assert cal.rms < 0.15  # detection error on rendered boards, about 0.06 px
    if model == "equisolid":
        assert cal.max_incidence_deg > 90
