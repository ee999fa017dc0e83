"""Tests of labkit.calib.stereo: exact recovery, uncertainty, degeneracies, OpenCV."""

from __future__ import annotations

import numpy as np
import pytest

from labkit.calib.stereo import align_corner_order, calibrate_stereo
from labkit.errors import DegenerateConfigurationError
from labkit.geometry import R_from_rvec, RigidTransform, rotation_angle_deg
from labkit.models import BrownConrady, PinholeCamera
from labkit.synthetic import make_board_poses, make_chessboard, synthesize_views

IMAGE_SIZE = (640, 480)
T_RIGHT_LEFT = RigidTransform(R_from_rvec([0.004, 0.02, -0.003]), np.array([-60.0, 1.0, 0.5]))


def _inside(q):
    return q.min() > 2 and q[:, 0].max() < IMAGE_SIZE[0] - 3 and q[:, 1].max() < IMAGE_SIZE[1] - 3


def _stereo_scene(n_views=10, noise_px=0.0, seed=5):
    left = PinholeCamera(
        540.0, 538.0, 330.0, 238.0, distortion=BrownConrady(k1=-0.28, k2=0.1), image_size=IMAGE_SIZE
    )
    right = PinholeCamera(
        545.0,
        544.0,
        318.0,
        245.0,
        distortion=BrownConrady(k1=-0.29, k2=0.11),
        image_size=IMAGE_SIZE,
    )
    board = make_chessboard((9, 6), 30.0)
    rng = np.random.default_rng(seed)
    poses = make_board_poses(rng, 3 * n_views, board_points=board, camera=left, margin_px=40)
    L, R, used = [], [], []
    for T in poses:
        qr = right.project(board, T_cam_world=T_RIGHT_LEFT @ T)
        if _inside(qr):
            used.append(T)
        if len(used) == n_views:
            break
    L = synthesize_views(left, board, used, noise_px=noise_px, rng=np.random.default_rng(seed + 1))
    R = synthesize_views(
        right,
        board,
        [T_RIGHT_LEFT @ T for T in used],
        noise_px=noise_px,
        rng=np.random.default_rng(seed + 2),
    )
    return left, right, board, used, L, R


@pytest.mark.parametrize("fix", [False, True])
def test_noise_free_recovers_relative_pose(fix):
    left, right, board, poses, L, R = _stereo_scene()
    assert len(L) == 10
    st = calibrate_stereo(board, L, R, IMAGE_SIZE, distortion="radial2", fix_intrinsics=fix)
    np.testing.assert_allclose(st.T_right_left.R, T_RIGHT_LEFT.R, atol=1e-10)
    np.testing.assert_allclose(st.T_right_left.t, T_RIGHT_LEFT.t, atol=1e-8)
    np.testing.assert_allclose(st.camera.K, left.K, rtol=1e-10)
    np.testing.assert_allclose(st.camera_right.K, right.K, rtol=1e-10)
    np.testing.assert_allclose(st.camera_right.dist_coeffs, right.dist_coeffs, atol=1e-10)
    assert st.rms < 1e-8
    assert np.isclose(st.baseline, np.linalg.norm(T_RIGHT_LEFT.t))
    for T, tv in zip(poses, [T.t for T in st.poses], strict=False):
        np.testing.assert_allclose(tv, T.t, rtol=1e-9)
    # epipolar constraint with E and F on noise-free normalised / undistorted points
    xl = left.normalized_from_pixels(left.project(board, T_cam_world=poses[0]))
    xr = right.normalized_from_pixels(right.project(board, T_cam_world=T_RIGHT_LEFT @ poses[0]))
    xl_d = np.column_stack([left.distortion.undistort(xl), np.ones(len(xl))])
    xr_d = np.column_stack([right.distortion.undistort(xr), np.ones(len(xr))])
    assert np.abs(np.einsum("ni,ij,nj->n", xr_d, st.E, xl_d)).max() < 1e-9


def test_noisy_within_uncertainty_and_repr():
    _, _, board, _, L, R = _stereo_scene(n_views=12, noise_px=0.3)
    st = calibrate_stereo(board, L, R, IMAGE_SIZE, distortion="radial2")
    z_t = (st.T_right_left.t - T_RIGHT_LEFT.t) / np.array([st.std[n] for n in ("tx", "ty", "tz")])
    assert np.all(np.abs(z_t) < 5), z_t
    angle = np.radians(rotation_angle_deg(st.T_right_left.R, T_RIGHT_LEFT.R))
    assert angle < 5 * np.linalg.norm([st.std[n] for n in ("rx", "ry", "rz")])
    assert 0.3 < st.rms < 0.5  # sqrt(2) * 0.3 = 0.42 per point
    assert st.per_view_rms.shape == (12, 2)
    assert repr(st).startswith("StereoCalibration(") and len(repr(st)) < 250
    assert st.param_names[-6:] == ("rx", "ry", "rz", "tx", "ty", "tz")
    assert st.T_right_left.t.shape == (3,)


def test_mismatched_views():
    _, _, board, _, L, R = _stereo_scene(n_views=4)
    with pytest.raises(ValueError, match="left camera has 4 views but the right has 3"):
        calibrate_stereo(board, L, R[:3], IMAGE_SIZE)
    with pytest.raises(ValueError, match="view 0: 54 object points but 50 image points"):
        calibrate_stereo(board, L, [R[0][:50]] + R[1:], IMAGE_SIZE)


@pytest.fixture(scope="module")
def real_pairs():
    cv2 = pytest.importorskip("cv2")
    from labkit.data import dataset_path

    folder = dataset_path("opencv_stereo_chessboard")
    from labkit.targets import detect_board

    def detect(path):
        return detect_board(cv2.imread(str(path), cv2.IMREAD_GRAYSCALE), (9, 6), diagnose=False)

    L, R = [], []
    for p in sorted(folder.glob("left*.jpg")):
        a, b = detect(p), detect(folder / p.name.replace("left", "right"))
        if a.found and b.found:
            L.append(a.corners)
            R.append(b.corners)
    return make_chessboard((9, 6), 30.0), L, align_corner_order(L, R)


@pytest.mark.opencv
@pytest.mark.slow  # board detection of 26 real images takes a few seconds
@pytest.mark.parametrize("fix", [True, False])
def test_agrees_with_opencv_stereo_calibrate(real_pairs, fix):
    cv2 = pytest.importorskip("cv2")
    board, L, R = real_pairs
    st = calibrate_stereo(board, L, R, IMAGE_SIZE, distortion="brown5", fix_intrinsics=fix)
    flags = cv2.CALIB_FIX_INTRINSIC if fix else cv2.CALIB_USE_INTRINSIC_GUESS
    crit = (cv2.TERM_CRITERIA_COUNT + cv2.TERM_CRITERIA_EPS, 2000, 1e-16)
    f32 = np.float32  # OpenCV 4.x takes float32 points (the detected corners are float32 exact)
    out = cv2.stereoCalibrate(
        [board.astype(f32)] * len(L),
        [q.astype(f32) for q in L],
        [q.astype(f32) for q in R],
        st.left.K.copy(),
        st.left.dist_coeffs.copy(),
        st.right.K.copy(),
        st.right.dist_coeffs.copy(),
        IMAGE_SIZE,
        flags=flags,
        criteria=crit,
    )
    rms, K1, d1, K2, d2, R_cv, T_cv = out[:7]
    if fix:  # same problem, same optimum
        assert abs(st.rms - rms) < 1e-8
        np.testing.assert_allclose(st.T_right_left.R, R_cv, atol=1e-8)
        np.testing.assert_allclose(st.T_right_left.t, T_cv.ravel(), atol=1e-5)
    else:  # OpenCV's joint stereo LM stops early (5.1: ~1e-9 px above our optimum, 4.14:
        # ~1e-5 px even with tight criteria): ours is never worse, and close
        # and OpenCV's stopping point lies well within our 1-sigma uncertainty
        assert st.rms <= rms + 1e-10
        assert abs(st.rms - rms) < 1e-4
        sd = st.std
        for side, K_cv in (("left", K1), ("right", K2)):
            K_ours = st.camera.K if side == "left" else st.camera_right.K
            for name, (i, j) in {"fx": (0, 0), "fy": (1, 1), "cx": (0, 2), "cy": (1, 2)}.items():
                assert abs(K_ours[i, j] - K_cv[i, j]) < sd[f"{side}.{name}"], (side, name)
        assert np.all(
            np.abs(st.T_right_left.t - T_cv.ravel()) < [st.std[n] for n in ("tx", "ty", "tz")]
        )
    # Bouguet's published T = [-99.80, 1.12, 0.05] mm +- ~3 sigma [0.14, 0.11, 0.50]
    assert abs(st.T_right_left.t[0] + 99.8) < 1.5 and abs(st.T_right_left.t[1] - 1.12) < 0.5


def test_corner_order_mismatch_is_detected_and_fixed():
    _, _, board, _, L, R = _stereo_scene(n_views=6)
    bad = [r[::-1].copy() if i in (1, 4) else r for i, r in enumerate(R)]
    with pytest.raises(DegenerateConfigurationError, match=r"view\(s\) 1, 4: .*align_corner_order"):
        calibrate_stereo(board, L, bad, IMAGE_SIZE, distortion="radial2")
    fixed = align_corner_order(L, bad)
    for a, b in zip(fixed, R, strict=False):
        np.testing.assert_array_equal(a, b)
    st = calibrate_stereo(board, L, fixed, IMAGE_SIZE, distortion="radial2")
    np.testing.assert_allclose(st.T_right_left.t, T_RIGHT_LEFT.t, atol=1e-8)
