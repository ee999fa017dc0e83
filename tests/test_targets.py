from __future__ import annotations

import dataclasses
import time

import numpy as np
import pytest

cv2 = pytest.importorskip("cv2")

from labkit import targets  # noqa: E402
from labkit.data import dataset_path  # noqa: E402
from labkit.geometry import RigidTransform  # noqa: E402
from labkit.models import Equisolid  # noqa: E402
from labkit.synthetic import (  # noqa: E402
    make_board_poses,
    make_camera,
    make_chessboard,
    render_board_image,
)
from labkit.targets import BoardDetection, detect_board, estimate_edge_width  # noqa: E402

pytestmark = pytest.mark.opencv

BOARD = make_chessboard((9, 6), 25.0)
FRONT = RigidTransform(np.eye(3), [-100.0, -62.5, 500.0])  # centred, ~28 px squares


def rms(a, b):
    return float(np.sqrt(np.mean(np.sum((a - b) ** 2, axis=1))))


def test_opencv_functions_exist():
    # OpenCV 5 moved calib3d into modules but still exposes these under cv2
    for name in (
        "findChessboardCornersSB",
        "findChessboardCorners",
        "cornerSubPix",
        "estimateChessboardSharpness",
        "CALIB_CB_EXHAUSTIVE",
        "CALIB_CB_FAST_CHECK",
    ):
        assert hasattr(cv2, name), name


@pytest.mark.parametrize(
    "distortion, blur, noise", [(None, 0.0, 0.0), ("mild", 1.0, 2.0), ("strong", 0.7, 1.0)]
)
def test_rendered_corners_within_a_tenth_of_a_pixel(distortion, blur, noise):
    cam = make_camera(np.random.default_rng(7), distortion=distortion)
    poses = make_board_poses(np.random.default_rng(8), 3, board_points=BOARD, camera=cam)
    for k, T in enumerate(poses):
        img, truth = render_board_image(
            cam, T, (9, 6), 25.0, blur_px=blur, noise_std=noise, rng=np.random.default_rng(k)
        )
        det = detect_board(img, (9, 6))
        assert det.found, det.reason
        assert det.corners.shape == (54, 2) and det.corners.dtype == np.float64
        assert rms(det.corners, truth) < 0.1  # same order as the board points, no flip
        assert det.method in ("classic", "sb") and det.reason == ""
        assert 1.0 < det.sharpness < 3.0 + 3 * blur


def test_fisheye_render_detected():
    cam = Equisolid(f=260.0, cx=320.0, cy=240.0)
    T = make_board_poses(
        3, 1, board_points=BOARD, camera=cam, image_size=(640, 480), tilt_deg=(10, 25)
    )[0]
    img, truth = render_board_image(cam, T, (9, 6), 25.0, image_size=(640, 480))
    det = detect_board(img, (9, 6))
    assert det.found, det.reason
    assert rms(det.corners, truth) < 0.1


def test_classic_fallback(monkeypatch):
    img, truth = render_board_image(make_camera(), FRONT, (9, 6), 25.0)
    monkeypatch.setattr(targets, "_sb", lambda *a, **k: (None, None, None))
    det = detect_board(img, (9, 6))
    assert det.found and det.method == "classic"
    assert rms(det.corners, truth) < 0.1


def test_color_and_string_pattern():
    img, truth = render_board_image(make_camera(), FRONT, (9, 6), 25.0)
    bgr = np.dstack([img, img, img])
    det = detect_board(bgr, "9x6")
    assert det.found and rms(det.corners, truth) < 0.1


def test_inputs_unchanged():
    img, _ = render_board_image(make_camera(), FRONT, (9, 6), 25.0)
    before = img.copy()
    detect_board(img, (9, 6))
    np.testing.assert_array_equal(img, before)


@pytest.mark.parametrize("name", ["left01.jpg", "right01.jpg", "left12.jpg"])
def test_real_opencv_images(name):
    img = cv2.imread(str(dataset_path("opencv_stereo_chessboard") / name), cv2.IMREAD_GRAYSCALE)
    det = detect_board(img, (9, 6))
    assert det.found, det.reason
    # agrees with OpenCV's classic detector refined with a window that fits the squares
    ok, ref = cv2.findChessboardCorners(img, (9, 6))
    assert ok
    ref = cv2.cornerSubPix(
        img, ref, (5, 5), (-1, -1), (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 100, 1e-4)
    )
    ref = ref.reshape(-1, 2).astype(np.float64)
    if ref[0].sum() > ref[-1].sum():
        ref = ref[::-1]
    assert rms(det.corners, ref) < 0.3
    assert 1.5 < det.sharpness < 4.0


@pytest.mark.slow
def test_all_real_opencv_images():
    folder = dataset_path("opencv_stereo_chessboard")
    names = sorted(folder.glob("*.jpg"))
    assert len(names) == 26
    for p in names:
        det = detect_board(cv2.imread(str(p), cv2.IMREAD_GRAYSCALE), (9, 6))
        assert det.found, (p.name, det.reason)


def test_reason_wrong_pattern_size():
    img, _ = render_board_image(make_camera(), FRONT, (9, 6), 25.0)
    det = detect_board(img, (7, 6))
    assert not det.found and det.corners.shape == (0, 2)
    assert "wrong pattern size" in det.reason and "(9, 6)" in det.reason


def test_reason_board_cut_off():
    T = RigidTransform(np.eye(3), [-300.0, -62.5, 500.0])  # left columns outside the image
    img, truth = render_board_image(make_camera(), T, (9, 6), 25.0)
    assert truth[:, 0].min() < 0 < truth[:, 0].max()
    det = detect_board(img, (9, 6))
    assert not det.found
    assert "cut off" in det.reason and "left" in det.reason


def test_reason_blurred():
    T = RigidTransform(np.eye(3), [-100.0, -62.5, 900.0])
    img, _ = render_board_image(make_camera(), T, (9, 6), 25.0, blur_px=12.0)
    det = detect_board(img, (9, 6))
    assert not det.found
    assert det.reason.startswith("too blurred") and det.sharpness > 3.0


def test_reason_dark_never_reaches_a_detector(monkeypatch):
    def boom(*a, **k):
        raise AssertionError("a detector was called on a black image")

    monkeypatch.setattr(cv2, "findChessboardCornersSB", boom)
    monkeypatch.setattr(cv2, "findChessboardCorners", boom)
    det = detect_board(np.zeros((480, 640), np.uint8), (9, 6))
    assert not det.found and det.reason.startswith("too dark")
    dim = (render_board_image(make_camera(), FRONT, (9, 6), 25.0)[0] // 10).astype(np.uint8)
    assert detect_board(dim, (9, 6)).reason.startswith("too dark")


def test_reason_overexposed_and_flat():
    assert detect_board(np.full((480, 640), 255, np.uint8), (9, 6)).reason.startswith("overexposed")
    flat = np.full((480, 640), 120, np.uint8)
    assert "contrast" in detect_board(flat, (9, 6)).reason


def test_reason_not_8bit():
    img, _ = render_board_image(make_camera(), FRONT, (9, 6), 25.0)
    det = detect_board(img.astype(np.uint16) * 257, (9, 6))
    assert not det.found and "not 8-bit" in det.reason and "257" in det.reason
    det = detect_board(img / 255.0, (9, 6))
    assert "not 8-bit" in det.reason


def test_classic_timeout_returns(monkeypatch):
    def slow(*a, **k):
        time.sleep(1.5)
        return False, None

    monkeypatch.setattr(targets, "_sb", lambda *a, **k: (None, None, None))
    monkeypatch.setattr(cv2, "findChessboardCorners", slow)
    img, _ = render_board_image(make_camera(), FRONT, (9, 6), 25.0)
    t0 = time.perf_counter()
    det = detect_board(img, (9, 6), timeout_s=0.2, diagnose=False)
    assert time.perf_counter() - t0 < 1.2
    assert not det.found and "ran out of time" in det.reason


def test_bad_arguments():
    with pytest.raises(TypeError, match="image"):
        detect_board([[0, 1], [2, 3]], (9, 6))
    with pytest.raises(ValueError, match="pattern_size"):
        detect_board(np.zeros((10, 10), np.uint8), (1, 6))
    with pytest.raises(ValueError, match="timeout_s"):
        detect_board(np.zeros((10, 10), np.uint8), (9, 6), timeout_s=0)


def test_result_is_frozen_and_compact():
    img, _ = render_board_image(make_camera(), FRONT, (9, 6), 25.0)
    det = detect_board(img, (9, 6))
    assert isinstance(det, BoardDetection)
    with pytest.raises(dataclasses.FrozenInstanceError):
        det.found = False
    text = repr(det)
    assert "found=True" in text and "9x6" in text and len(text) < 120


@pytest.mark.parametrize("sigma", [1.5, 3.0])
def test_edge_width_tracks_blur(sigma):
    img, _ = render_board_image(make_camera(), FRONT, (9, 6), 25.0, blur_px=sigma)
    width = estimate_edge_width(img)
    # a Gaussian edge is 2.563 sigma wide (10-90 %), plus about 1 px from the pixel grid
    assert 2.563 * sigma < width < 2.563 * sigma + 1.5
    assert np.isnan(estimate_edge_width(np.full((20, 20), 7, np.uint8)))


@pytest.mark.parametrize("roll_deg", [0.0, 100.0, 180.0, 260.0])
def test_corner_order_follows_the_board_at_any_roll(roll_deg):
    # 9x6 inner corners: the two outer corner squares differ in colour, so the order is the
    # board's own (first corner next to the dark one), whatever the camera's roll
    cam = make_camera(np.random.default_rng(7))
    centre = BOARD.mean(axis=0)
    R = RigidTransform.from_rvec_tvec([0.0, 0.0, np.radians(roll_deg)], [0.0, 0.0, 0.0]).R
    T = RigidTransform(R, R @ -centre + [0.0, 0.0, 520.0])
    img, truth = render_board_image(cam, T, (9, 6), 25.0)
    det = detect_board(img, (9, 6))
    assert det.found, det.reason
    assert rms(det.corners, truth) < 0.1


def test_symmetric_board_falls_back_to_the_top_left_corner():
    board = make_chessboard((8, 6), 25.0)
    cam = make_camera(np.random.default_rng(7))
    centre = board.mean(axis=0)
    R = RigidTransform.from_rvec_tvec([0.0, 0.0, np.pi], [0.0, 0.0, 0.0]).R
    img, truth = render_board_image(
        cam, RigidTransform(R, R @ -centre + [0, 0, 520.0]), (8, 6), 25.0
    )
    det = detect_board(img, (8, 6))
    assert det.found, det.reason
    assert det.corners[0].sum() < det.corners[-1].sum()
    assert rms(det.corners, truth[::-1]) < 0.1  # turned by 180 degrees: reported reversed


# ------------------------------------------------------------- a piece is never a board
BIG = make_chessboard((13, 12), 20.0)


def _big_board_images(n, seed=0):
    rng = np.random.default_rng(seed)
    cam = make_camera(rng, distortion="mild")
    poses = make_board_poses(rng, n, board_points=BIG, camera=cam, tilt_deg=(5, 40))
    return [render_board_image(cam, T, (13, 12), 20.0) for T in poses]


def test_bigger_board_is_refused_with_its_size():
    for img, _ in _big_board_images(4):
        det = detect_board(img, (9, 6))
        assert not det.found and det.corners.shape == (0, 2)
        assert det.board_size == (13, 12)
        assert "this board has 13x12 inner corners, not 9x6" in det.reason
        assert "pattern_size=(13, 12)" in det.reason


def test_bigger_board_size_follows_the_asked_orientation():
    img, _ = _big_board_images(1, seed=3)[0]
    det = detect_board(img, (6, 9))
    assert not det.found and det.board_size == (12, 13)
    assert "12x13 inner corners, not 6x9" in det.reason


def test_bigger_board_found_with_its_true_size():
    for img, truth in _big_board_images(3, seed=1):
        det = detect_board(img, (13, 12))
        assert det.found, det.reason
        assert det.board_size is None
        assert rms(det.corners, truth) < 0.1


def test_bigger_board_cut_off_says_at_least():
    cam = make_camera()
    T = RigidTransform(np.eye(3), [-320.0, -110.0, 420.0])  # left part outside the image
    img, truth = render_board_image(cam, T, (13, 12), 20.0)
    assert truth[:, 0].min() < 0
    det = detect_board(img, (9, 6))
    assert not det.found
    assert "continues beyond the left edge" in det.reason and "at least" in det.reason


def test_spurious_lines_of_larger_are_trimmed():
    # OpenCV's left11.jpg: CALIB_CB_LARGER reports 7x9 where the board meets the background
    img = cv2.imread(str(dataset_path("opencv_stereo_chessboard") / "left11.jpg"), 0)
    flags = cv2.CALIB_CB_NORMALIZE_IMAGE | cv2.CALIB_CB_EXHAUSTIVE
    corners, bigger, _ = targets._sb(img, (9, 6), flags)
    assert bigger is None and corners is not None and corners.shape == (54, 2)
    det = detect_board(img, (9, 6))
    assert det.found, det.reason
    ok, ref = cv2.findChessboardCorners(img, (9, 6))
    assert ok
    ref = ref.reshape(-1, 2).astype(np.float64)
    d = min(rms(det.corners, ref), rms(det.corners, ref[::-1]))
    assert d < 1.0
    d = min(rms(corners, ref), rms(corners, ref[::-1]))
    assert d < 1.0  # the trimmed SB grid is the board


def test_corner_order_is_right_handed():
    rng = np.random.default_rng(5)
    cam = make_camera(rng)
    for T in make_board_poses(rng, 4, board_points=BOARD, camera=cam, tilt_deg=(20, 50)):
        img, truth = render_board_image(cam, T, (9, 6), 25.0)
        det = detect_board(img, (9, 6))
        g = det.corners.reshape(6, 9, 2)
        du = np.diff(g, axis=1).mean(axis=(0, 1))
        dv = np.diff(g, axis=0).mean(axis=(0, 1))
        assert du[0] * dv[1] - du[1] * dv[0] > 0
        assert rms(det.corners, truth) < 0.1


def test_classic_first_is_as_accurate_and_still_refuses_pieces():
    rng = np.random.default_rng(9)
    cam = make_camera(rng, distortion="mild")
    for T in make_board_poses(rng, 3, board_points=BOARD, camera=cam):
        img, truth = render_board_image(cam, T, (9, 6), 25.0)
        det = detect_board(img, (9, 6), first="classic")
        assert det.found and det.method == "classic" and rms(det.corners, truth) < 0.1
        assert rms(det.corners, detect_board(img, (9, 6)).corners) < 0.02
    img, _ = _big_board_images(1, seed=2)[0]
    det = detect_board(img, (9, 6), first="classic")
    assert not det.found and det.board_size == (13, 12)
    with pytest.raises(ValueError, match="expected `first` to be 'sb' or 'classic'"):
        detect_board(img, (9, 6), first="fast")


def test_exposure_percentiles_from_histogram_equal_numpy():
    from labkit.targets import _percentiles_u8

    rng = np.random.default_rng(7)
    for _ in range(300):
        lo = int(rng.integers(0, 200))
        a = rng.integers(lo, lo + int(rng.integers(1, 56)), size=int(rng.integers(1, 3000)))
        a = a.astype(np.uint8)
        hist = np.bincount(a, minlength=256)
        for qs in ((1, 99), (0, 100), (37.3, 2.5)):
            assert _percentiles_u8(hist, qs) == [float(v) for v in np.percentile(a, qs)]


@pytest.mark.opencv
def test_classic_without_fast_check_finds_the_same_corners():
    a_n = cv2.CALIB_CB_ADAPTIVE_THRESH | cv2.CALIB_CB_NORMALIZE_IMAGE
    for f in sorted(dataset_path("opencv_stereo_chessboard").glob("*.jpg"))[:8]:
        g = cv2.imread(str(f), cv2.IMREAD_GRAYSCALE)
        for size in ((9, 6), (8, 6)):
            ok1, c1 = cv2.findChessboardCorners(g, size, flags=a_n | cv2.CALIB_CB_FAST_CHECK)
            ok2, c2 = cv2.findChessboardCorners(g, size, flags=a_n)
            assert ok1 == ok2
            if ok1:
                np.testing.assert_array_equal(c1, c2)
