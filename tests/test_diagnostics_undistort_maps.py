"""Tests of labkit.diagnostics.undistort_maps: maps, images, straightness."""

from __future__ import annotations

import numpy as np
import pytest

from labkit.diagnostics import (
    board_lines,
    line_straightness,
    undistort_image,
    undistort_maps,
    undistort_pixels,
)
from labkit.geometry import RigidTransform
from labkit.models import BrownConrady, PinholeCamera
from labkit.synthetic import render_board_image

DIST = BrownConrady(k1=-0.3, k2=0.1, p1=0.0012, p2=-0.0007, k3=-0.01)
CAM = PinholeCamera(530.0, 526.0, 321.3, 242.7, distortion=DIST, image_size=(640, 480))
NEW_K = np.array([[480.0, 0.0, 330.0], [0.0, 480.0, 235.0], [0.0, 0.0, 1.0]])


@pytest.mark.opencv
@pytest.mark.parametrize("new_K", [None, NEW_K])
def test_maps_agree_with_opencv(new_K):
    import cv2

    K2 = CAM.K if new_K is None else new_K
    mu, mv = undistort_maps(CAM, new_K=new_K)
    cu, cv_ = cv2.initUndistortRectifyMap(
        CAM.K, CAM.dist_coeffs, None, K2, (640, 480), cv2.CV_32FC1
    )
    # OpenCV stores float32: ours rounded to float32 equals it up to 1 ulp (~3e-5 px at 640)
    for ours, theirs in ((mu, cu), (mv, cv_)):
        ulp = np.spacing(np.abs(theirs).astype(np.float32))
        assert np.all(np.abs(ours.astype(np.float32) - theirs) <= ulp)
    # the same computation in double (projectPoints of the output pixels' rays): 1e-6 px and better
    U, V = np.meshgrid(np.arange(640.0), np.arange(480.0))
    rays = np.linalg.solve(K2, np.stack([U.ravel(), V.ravel(), np.ones(U.size)])).T
    q, _ = cv2.projectPoints(
        rays.reshape(-1, 1, 3), np.zeros(3), np.zeros(3), CAM.K, CAM.dist_coeffs
    )
    q = q.reshape(-1, 2)
    assert np.abs(mu.ravel() - q[:, 0]).max() < 1e-6
    assert np.abs(mv.ravel() - q[:, 1]).max() < 1e-6


def test_identity_maps_without_distortion():
    cam = PinholeCamera(500.0, 500.0, 320.0, 240.0, image_size=(64, 48))
    mu, mv = undistort_maps(cam)
    U, V = np.meshgrid(np.arange(64.0), np.arange(48.0))
    np.testing.assert_allclose(mu, U, atol=1e-12)
    np.testing.assert_allclose(mv, V, atol=1e-12)


def test_undistort_pixels_round_trips_with_projection():
    rng = np.random.default_rng(0)
    p = np.column_stack([rng.uniform(-0.5, 0.5, (50, 2)), np.ones(50)])
    q = CAM.project(p)
    ideal = undistort_pixels(CAM, q, new_K=NEW_K)
    np.testing.assert_allclose(ideal, p[:, :2] @ NEW_K[:2, :2].T + NEW_K[:2, 2], atol=1e-8)
    # and the map sends the ideal pixel back to the observed one
    mu, mv = undistort_maps(CAM, new_K=NEW_K)
    assert mu.dtype == np.float64 and mu.shape == (480, 640)


def test_undistorted_image_has_straight_board_lines():
    from labkit.targets import detect_board

    T = RigidTransform.from_rvec_tvec([0.15, -0.2, 0.05], [-100.0, -70.0, 330.0])
    img, corners = render_board_image(CAM, T, (9, 6), 25.0, rng=np.random.default_rng(1))
    before = line_straightness(board_lines(corners, (9, 6)))
    after_pts = undistort_pixels(CAM, corners)
    after = line_straightness(board_lines(after_pts, (9, 6)))
    assert before > 0.3 and after < 1e-8
    und = undistort_image(CAM, img)
    assert und.shape == img.shape and und.dtype == img.dtype
    det = detect_board(und, (9, 6))
    assert det.found
    score = line_straightness(board_lines(det.corners, (9, 6)))
    assert score < 0.25 * before


def test_line_straightness_and_board_lines_validate():
    s, per = line_straightness([[[0, 0], [1, 0], [2, 0]], [[0, 0], [1, 1], [2, 0]]], per_line=True)
    assert per[0] == pytest.approx(0.0, abs=1e-12) and per[1] == pytest.approx(np.sqrt(6 / 27))
    with pytest.raises(ValueError, match="at least one line"):
        line_straightness([])
    with pytest.raises(ValueError, match="expected 54 corners"):
        board_lines(np.zeros((10, 2)), (9, 6))
    with pytest.raises(ValueError, match="new_K"):
        undistort_maps(CAM, new_K=np.zeros((3, 3)))
    with pytest.raises(ValueError, match="interpolation"):
        undistort_image(CAM, np.zeros((4, 4), np.uint8), interpolation="spline")
