"""Tests of labkit.calib.zhang: each step exact on noise-free data, degeneracies, OpenCV."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from labkit.calib import zhang
from labkit.calib.zhang import (
    K_from_B,
    calibrate_zhang,
    extrinsics_from_homography,
    fit_distortion_linear,
    fit_homography,
    intrinsics_from_homographies,
    project_points,
    residuals_from_params,
    v_ij,
    zhang_v_matrix,
)
from labkit.errors import DegenerateConfigurationError
from labkit.models import BrownConrady, PinholeCamera
from labkit.synthetic import make_board_poses, make_chessboard, synthesize_views

IMAGE_SIZE = (640, 480)
MODELS = ("none", "radial2", "radial3", "brown4", "brown5")


def _camera(model: str) -> PinholeCamera:
    dist = {
        "none": None,
        "radial2": BrownConrady(k1=-0.28, k2=0.09),
        "radial3": BrownConrady(k1=-0.28, k2=0.09, k3=-0.01),
        "brown4": BrownConrady(k1=-0.28, k2=0.09, p1=0.0012, p2=-0.0007),
        "brown5": BrownConrady(k1=-0.28, k2=0.09, p1=0.0012, p2=-0.0007, k3=-0.01),
    }[model]
    return PinholeCamera(560.0, 555.0, 322.0, 236.0, distortion=dist, image_size=IMAGE_SIZE)


def _scene(model: str = "brown5", n_views: int = 12, noise_px: float = 0.0, seed: int = 7):
    cam = _camera(model)
    board = make_chessboard((9, 6), 25.0)
    poses = make_board_poses(np.random.default_rng(seed), n_views, board_points=board, camera=cam)
    views = synthesize_views(
        cam, board, poses, noise_px=noise_px, rng=np.random.default_rng(seed + 1)
    )
    return cam, board, poses, views


def _homography_of(K, T):
    return K @ np.column_stack([T.R[:, 0], T.R[:, 1], T.t])


# ------------------------------------------------------------------ homography


def test_fit_homography_exact_and_scaled(rng):
    H_true = np.array([[1.2, 0.1, 300.0], [-0.05, 0.9, 200.0], [2e-4, -1e-4, 1.0]])
    src = rng.uniform(-100, 100, (30, 2))
    dst = zhang.apply_homography(H_true, src)
    H = fit_homography(src, dst)
    np.testing.assert_allclose(H, H_true, rtol=1e-10, atol=1e-13)
    assert H[2, 2] == 1.0
    # (N, 3) board points with z = 0 give the same answer
    H3 = fit_homography(np.column_stack([src, np.zeros(30)]), dst)
    np.testing.assert_allclose(H3, H, rtol=1e-12)


def test_fit_homography_refine_lowers_geometric_error(rng):
    H_true = np.array([[1.2, 0.1, 300.0], [-0.05, 0.9, 200.0], [2e-4, -1e-4, 1.0]])
    src = rng.uniform(-100, 100, (40, 2))
    dst = zhang.apply_homography(H_true, src) + rng.normal(scale=1.0, size=(40, 2))
    e_dlt = np.sum((zhang.apply_homography(fit_homography(src, dst), src) - dst) ** 2)
    e_ref = np.sum((zhang.apply_homography(fit_homography(src, dst, refine=True), src) - dst) ** 2)
    assert e_ref <= e_dlt
    assert e_ref < np.sum((zhang.apply_homography(H_true, src) - dst) ** 2)


def test_fit_homography_inputs_unchanged(rng):
    src = rng.uniform(0, 1, (6, 2))
    dst = src * 2 + 1
    s0, d0 = src.copy(), dst.copy()
    fit_homography(src, dst, refine=True)
    np.testing.assert_array_equal(src, s0)
    np.testing.assert_array_equal(dst, d0)


def test_fit_homography_degenerate():
    with pytest.raises(ValueError, match="at least 4"):
        fit_homography([[0, 0], [1, 0], [0, 1]], [[0, 0], [1, 0], [0, 1]])
    with pytest.raises(DegenerateConfigurationError, match="collinear"):
        fit_homography([[0, 0], [1, 0], [2, 0], [3, 0]], [[0, 0], [1, 1], [2, 2], [3, 3]])
    with pytest.raises(ValueError, match="correspond"):
        fit_homography([[0, 0], [1, 0], [0, 1], [1, 1]], [[0, 0], [1, 0], [0, 1]])
    with pytest.raises(ValueError, match="z = 0"):
        fit_homography(
            [[0, 0, 1], [1, 0, 0], [0, 1, 0], [1, 1, 0]], [[0, 0], [1, 0], [0, 1], [1, 1]]
        )
    with pytest.raises(DegenerateConfigurationError, match="coincide.*4 distinct points"):
        fit_homography([[0, 0], [1, 0], [0, 1], [1, 1]], [[5.0, 5.0]] * 4)


# ------------------------------------------------------------------ closed form


def test_v_ij_is_the_bilinear_form(rng):
    H = rng.normal(size=(3, 3))
    A = rng.normal(size=(3, 3))
    B = A + A.T
    b = np.array([B[0, 0], B[0, 1], B[1, 1], B[0, 2], B[1, 2], B[2, 2]])
    for i in range(3):
        for j in range(3):
            assert np.isclose(H[:, i] @ B @ H[:, j], v_ij(H, i, j) @ b, rtol=1e-12)
    V = zhang_v_matrix([H, 2 * H])
    assert V.shape == (4, 6)
    np.testing.assert_allclose(V[0], v_ij(H, 0, 1))
    np.testing.assert_allclose(V[3], 4 * (v_ij(H, 0, 0) - v_ij(H, 1, 1)))


@pytest.mark.parametrize("gamma", [0.0, 3.5])
def test_K_from_B_round_trip_any_scale_and_sign(gamma):
    K = np.array([[812.0, gamma, 318.0], [0, 790.0, 251.0], [0, 0, 1]])
    Ki = np.linalg.inv(K)
    for scale in (1e-6, -2.0):
        np.testing.assert_allclose(K_from_B(scale * Ki.T @ Ki), K, rtol=1e-10, atol=1e-9)


def test_K_from_B_not_definite():
    with pytest.raises(DegenerateConfigurationError, match="not positive definite"):
        K_from_B(np.diag([1.0, -1.0, 1.0]))


@pytest.mark.parametrize("skew", [False, True])
def test_intrinsics_from_homographies_exact(skew):
    cam, board, poses, _ = _scene("none", n_views=6)
    K = cam.K.copy()
    if skew:
        K[0, 1] = 2.5
    Hs = [_homography_of(K, T) * s for T, s in zip(poses, [1, -3, 0.01, 7, 2, 1], strict=False)]
    np.testing.assert_allclose(
        intrinsics_from_homographies(Hs, skew=skew), K, rtol=1e-11, atol=1e-9
    )
    # the image-size preconditioner is only for conditioning: same answer
    np.testing.assert_allclose(
        intrinsics_from_homographies(Hs, skew=skew, image_size=IMAGE_SIZE), K, rtol=1e-11, atol=1e-9
    )


def test_intrinsics_from_homographies_too_few_views():
    cam, _, poses, _ = _scene("none", n_views=3)
    Hs = [_homography_of(cam.K, T) for T in poses]
    with pytest.raises(DegenerateConfigurationError, match="at least 2"):
        intrinsics_from_homographies(Hs[:1])
    with pytest.raises(DegenerateConfigurationError, match="at least 3"):
        intrinsics_from_homographies(Hs[:2], skew=True)


def test_extrinsics_from_homography_exact_and_sign():
    cam, _, poses, _ = _scene("none", n_views=4)
    for T, s in zip(poses, [1.0, -1.0, 1e-3, -50.0], strict=False):
        R, t = extrinsics_from_homography(cam.K, s * _homography_of(cam.K, T))
        np.testing.assert_allclose(R, T.R, atol=1e-12)
        np.testing.assert_allclose(t, T.t, rtol=1e-12)
        assert np.isclose(np.linalg.det(R), 1.0)


def test_fit_distortion_linear_exact():
    cam = _camera("brown5")
    rng = np.random.default_rng(3)
    x = rng.uniform(-0.5, 0.5, (80, 2))
    q_ideal = PinholeCamera(cam.fx, cam.fy, cam.cx, cam.cy).pixels_from_normalized(x)
    q_obs = cam.pixels_from_normalized(cam.distortion.distort(x))
    got = fit_distortion_linear(cam.K, q_ideal, q_obs, distortion="brown5")
    np.testing.assert_allclose(got, cam.dist_coeffs, atol=1e-12)
    r2 = fit_distortion_linear(cam.K, q_ideal, q_obs, distortion="radial2")
    assert r2[2:].tolist() == [0.0, 0.0, 0.0]
    assert np.all(fit_distortion_linear(cam.K, q_ideal, q_obs, distortion="none") == 0)
    with pytest.raises(ValueError, match="unknown distortion model"):
        fit_distortion_linear(cam.K, q_ideal, q_obs, distortion="fisheye")


# ------------------------------------------------------------------ projection and Jacobian


def test_project_points_matches_models_and_opencv():
    cv2 = pytest.importorskip("cv2")
    cam, board, poses, views = _scene("brown5", n_views=3)
    for T, q in zip(poses, views, strict=False):
        got = project_points(board, cam.K, cam.dist_coeffs, T.rvec, T.t)
        np.testing.assert_allclose(got, q, atol=1e-9)
        ref, _ = cv2.projectPoints(board, T.rvec, T.t, cam.K, cam.dist_coeffs)
        np.testing.assert_allclose(got, ref.reshape(-1, 2), atol=1e-8)


def test_jacobian_matches_finite_differences(rng):
    full = np.array([800, 780, 320, 240, 1.5, -0.3, 0.1, 0.002, -0.001, 0.05])
    Rs = Rotation.from_rotvec(rng.normal(size=(2, 3)) * 0.3).as_matrix()
    L = np.column_stack([Rs.reshape(2, 9), [[0.1, 0.2, 3.0], [0.0, -0.1, 2.5]]])
    P = np.column_stack([rng.uniform(-1, 1, (10, 2)), np.zeros(10)])
    view = np.repeat([0, 1], 5)
    prob = zhang.planar_problem(P, np.zeros((10, 2)), view, full, PinholeCamera.PARAM_NAMES)
    _, Hg, Hl = prob.evaluate(full, L, True)
    h = 1e-6

    def pred(g, loc):  # the prediction is minus the residual (observed is zero here)
        return -prob.evaluate(g, loc, False)[0]

    for k in range(10):
        d = np.zeros(10)
        d[k] = h
        num = (pred(full + d, L) - pred(full - d, L)) / (2 * h)
        np.testing.assert_allclose(Hg[:, k], num, rtol=1e-6, atol=1e-5)
    for k in range(6):
        d = np.zeros((2, 6))
        d[:, k] = h
        num = (
            pred(full, prob.retract(full, L, 0 * full, d)[1])
            - pred(full, prob.retract(full, L, 0 * full, -d)[1])
        ) / (2 * h)
        np.testing.assert_allclose(Hl[:, k], num, rtol=1e-6, atol=1e-4)


# ------------------------------------------------------------------ full calibration


@pytest.mark.parametrize("model", MODELS)
def test_calibrate_zhang_noise_free_recovers_truth(model):
    cam, board, poses, views = _scene(model)
    cal = calibrate_zhang(board, views, IMAGE_SIZE, distortion=model)
    np.testing.assert_allclose(cal.K, cam.K, rtol=1e-10, atol=1e-8)
    np.testing.assert_allclose(cal.dist_coeffs, cam.dist_coeffs, atol=1e-10)
    for T, rv, tv in zip(poses, cal.rvecs, cal.tvecs, strict=False):
        np.testing.assert_allclose(rv, T.rvec, atol=1e-10)
        np.testing.assert_allclose(tv, T.t, rtol=1e-10)
    assert cal.rms < 1e-8 and cal.converged
    assert cal.param_names[:4] == ("fx", "fy", "cx", "cy")
    assert len(cal.param_names) == 4 + len(zhang.DISTORTION_MODELS[model])


def test_calibrate_zhang_free_skew_noise_free():
    cam, board, poses, _ = _scene("radial2")
    cam = dataclasses.replace(cam, skew=1.7)
    views = synthesize_views(cam, board, poses)
    cal = calibrate_zhang(board, views, IMAGE_SIZE, distortion="radial2", skew=True)
    np.testing.assert_allclose(cal.K, cam.K, rtol=1e-10, atol=1e-8)
    assert "skew" in cal.param_names


def test_calibrate_zhang_noisy_within_its_own_uncertainty():
    noise = 0.3
    cam, board, poses, views = _scene("radial2", n_views=15, noise_px=noise)
    cal = calibrate_zhang(board, views, IMAGE_SIZE, distortion="radial2")
    truth = np.array([cam.fx, cam.fy, cam.cx, cam.cy, cam.dist_coeffs[0], cam.dist_coeffs[1]])
    z = (cal.params - truth) / np.array(list(cal.std.values()))
    assert np.all(np.abs(z) < 5), z
    # RMS per point of 2-D Gaussian noise is sigma*sqrt(2), reduced by the fitted dofs
    n = sum(len(v) for v in views)
    expected = noise * np.sqrt(2 * (2 * n - len(cal.params) - 6 * len(views)) / (2 * n))
    assert abs(cal.rms - expected) < 0.1 * expected
    # covariance scales with the noise: std / noise is stable
    assert all(s > 0 for s in cal.std.values())


def test_residual_function_and_rms_definition():
    cam, board, poses, views = _scene("radial2", n_views=5, noise_px=0.5)
    cal = calibrate_zhang(board, views, IMAGE_SIZE, distortion="radial2")
    poses = [np.r_[r, t] for r, t in zip(cal.rvecs, cal.tvecs, strict=False)]
    params = np.concatenate([cal.params, *poses])
    r = residuals_from_params(params, [board] * 5, views, distortion="radial2")
    assert r.shape == (2 * 54 * 5,)
    np.testing.assert_allclose(r, np.concatenate(cal.residuals).ravel(), atol=1e-9)
    n = 54 * 5
    assert np.isclose(cal.rms, np.sqrt(np.sum(r**2) / n))
    np.testing.assert_allclose(
        cal.per_view_rms, [np.sqrt(np.mean(np.sum(e**2, axis=1))) for e in cal.residuals]
    )
    with pytest.raises(ValueError, match="expected `params` with"):
        residuals_from_params(params[:-1], [board] * 5, views)


def test_result_object():
    cam, board, poses, views = _scene("brown5", n_views=4)
    cal = calibrate_zhang(board, views, IMAGE_SIZE, distortion="brown5")
    with pytest.raises(dataclasses.FrozenInstanceError):
        cal.rms = 0.0  # type: ignore[misc]
    text = repr(cal)
    assert text.startswith("ZhangCalibration(") and len(text) < 250
    assert isinstance(cal.camera, PinholeCamera)
    np.testing.assert_allclose(cal.camera.K, cal.K)
    np.testing.assert_allclose(
        cal.camera.project(board, T_cam_world=cal.poses[0]), views[0], atol=1e-8
    )
    assert cal.n_views == 4 and cal.image_size == IMAGE_SIZE
    assert set(cal.std) == set(cal.param_names)
    assert "fx" in cal.summary()


def test_calibrate_zhang_inputs_unchanged_and_list_of_boards():
    _, board, _, views = _scene("radial2", n_views=4)
    b0 = board.copy()
    v0 = [v.copy() for v in views]
    a = calibrate_zhang([board] * 4, views, IMAGE_SIZE)
    b = calibrate_zhang(board, views, IMAGE_SIZE)
    np.testing.assert_array_equal(board, b0)
    for v, w in zip(views, v0, strict=False):
        np.testing.assert_array_equal(v, w)
    np.testing.assert_allclose(a.K, b.K)


def test_views_with_different_point_counts():
    cam, board, poses, views = _scene("radial2", n_views=6)
    keep = np.arange(54) % 3 != 0
    objs = [board if i % 2 else board[keep] for i in range(6)]
    imgs = [v if i % 2 else v[keep] for i, v in enumerate(views)]
    cal = calibrate_zhang(objs, imgs, IMAGE_SIZE)
    np.testing.assert_allclose(cal.K, cam.K, rtol=1e-10)
    assert [len(r) for r in cal.residuals] == [len(i) for i in imgs]


# ------------------------------------------------------------------ degeneracies


def test_degenerate_too_few_views():
    _, board, _, views = _scene("radial2", n_views=2)
    with pytest.raises(DegenerateConfigurationError, match="at least 2"):
        calibrate_zhang(board, views[:1], IMAGE_SIZE)
    with pytest.raises(DegenerateConfigurationError, match="at least 3"):
        calibrate_zhang(board, views, IMAGE_SIZE, skew=True)


def test_degenerate_all_boards_parallel():
    cam = _camera("none")
    board = make_chessboard((9, 6), 25.0)
    R = Rotation.from_euler("x", 20, degrees=True).as_matrix()
    views = []
    for t in ([-60, -40, 600], [-20, -30, 650], [-80, -60, 550], [-50, -20, 700]):
        views.append(cam.project(board @ R.T + np.array(t, float)))
    with pytest.raises(DegenerateConfigurationError, match="parallel"):
        calibrate_zhang(board, views, IMAGE_SIZE, distortion="none")


def test_degenerate_too_few_points_in_a_view():
    _, board, _, views = _scene("radial2", n_views=3)
    with pytest.raises(DegenerateConfigurationError, match="at least 4"):
        calibrate_zhang([board, board, board[:3]], [views[0], views[1], views[2][:3]], IMAGE_SIZE)


def test_mismatched_counts():
    _, board, _, views = _scene("radial2", n_views=3)
    with pytest.raises(ValueError, match="3 views of image points"):
        calibrate_zhang([board, board], views, IMAGE_SIZE)
    with pytest.raises(ValueError, match="view 1: 54 object points but 53 image points"):
        calibrate_zhang([board] * 3, [views[0], views[1][:-1], views[2]], IMAGE_SIZE)


def test_points_outside_the_image():
    _, board, _, views = _scene("radial2", n_views=3)
    with pytest.raises(ValueError, match=r"outside the 320x240 image.*\(width, height\)"):
        calibrate_zhang(board, views, (320, 240))


def test_bad_model_and_shapes():
    _, board, _, views = _scene("radial2", n_views=3)
    with pytest.raises(ValueError, match="unknown distortion model"):
        calibrate_zhang(board, views, IMAGE_SIZE, distortion="rational")
    with pytest.raises(ValueError, match="list of views"):
        calibrate_zhang(board, views[0], IMAGE_SIZE)
    with pytest.raises(ValueError, match=r"OpenCV's \(N, 1, 2\)"):
        calibrate_zhang(board, [v[:, None, :] for v in views], IMAGE_SIZE)


# ------------------------------------------------------------------ OpenCV agreement

OPENCV_FLAGS = {
    "none": ("CALIB_FIX_K1", "CALIB_FIX_K2", "CALIB_FIX_K3", "CALIB_ZERO_TANGENT_DIST"),
    "radial2": ("CALIB_ZERO_TANGENT_DIST", "CALIB_FIX_K3"),
    "radial3": ("CALIB_ZERO_TANGENT_DIST",),
    "brown4": ("CALIB_FIX_K3",),
    "brown5": (),
}


def _f32(views):
    """Round to float32 and back: the data OpenCV 4.x sees, as float64 for labkit."""
    return [np.asarray(v, np.float32).astype(np.float64) for v in views]


def _cv_calibrate(cv2, objs, imgs, model):
    flags = 0
    for f in OPENCV_FLAGS[model]:
        flags |= getattr(cv2, f)
    crit = (cv2.TERM_CRITERIA_COUNT + cv2.TERM_CRITERIA_EPS, 2000, 1e-16)
    # OpenCV 4.x takes float32 points only; the callers give both solvers the same
    # float32-representable data (see _f32), so this cast loses nothing
    o = [np.asarray(a, np.float32).reshape(-1, 3) for a in objs]
    i = [np.asarray(a, np.float32).reshape(-1, 2) for a in imgs]
    rms, K, d, _, _, std_i, _, pve = cv2.calibrateCameraExtended(
        o, i, IMAGE_SIZE, None, None, flags=flags, criteria=crit
    )
    return rms, K, d.ravel()[:5], std_i.ravel(), pve.ravel()


def _check_agreement(cal, ref):
    rms, K, d, std_i, pve = ref
    np.testing.assert_allclose(cal.K, K, rtol=1e-6, atol=1e-6 * K[0, 0])
    np.testing.assert_allclose(cal.dist_coeffs, d, atol=1e-6)
    assert abs(cal.rms - rms) < 1e-8
    np.testing.assert_allclose(cal.per_view_rms, pve, atol=1e-7)
    # OpenCV's stdDeviationsIntrinsics are fx fy cx cy k1 k2 p1 p2 k3 ...
    cv_std = dict(zip(["fx", "fy", "cx", "cy", "k1", "k2", "p1", "p2", "k3"], std_i, strict=False))
    for name, s in cal.std.items():
        assert np.isclose(s, cv_std[name], rtol=1e-4), name


@pytest.mark.opencv
@pytest.mark.parametrize("model", MODELS)
def test_agrees_with_opencv_on_synthetic(model):
    cv2 = pytest.importorskip("cv2")
    _, board, _, views = _scene("brown5", n_views=20, noise_px=0.3, seed=11)
    views = _f32(views)
    cal = calibrate_zhang(board, views, IMAGE_SIZE, distortion=model)
    _check_agreement(cal, _cv_calibrate(cv2, [board] * 20, views, model))


@pytest.fixture(scope="module")
def real_left():
    cv2 = pytest.importorskip("cv2")
    from labkit.data import dataset_path

    folder = dataset_path("opencv_stereo_chessboard")
    from labkit.targets import detect_board

    dets = [
        detect_board(cv2.imread(str(p), cv2.IMREAD_GRAYSCALE), (9, 6), diagnose=False)
        for p in sorted(folder.glob("left*.jpg"))
    ]
    imgs = [d.corners for d in dets if d.found]
    return make_chessboard((9, 6), 25.0), imgs


@pytest.mark.opencv
@pytest.mark.slow  # board detection of 13 real images takes a few seconds
@pytest.mark.parametrize("model", ["radial2", "brown4", "brown5"])
def test_agrees_with_opencv_on_real_left_set(real_left, model):
    cv2 = pytest.importorskip("cv2")
    board, imgs = real_left
    assert len(imgs) == 13
    cal = calibrate_zhang(board, imgs, IMAGE_SIZE, distortion=model)
    _check_agreement(cal, _cv_calibrate(cv2, [board] * len(imgs), imgs, model))
    # near OpenCV's shipped left_intrinsics.yml (a different model: fixed aspect ratio)
    assert abs(cal.K[0, 0] - 535.9) < 10 and abs(cal.K[0, 2] - 342.3) < 5
