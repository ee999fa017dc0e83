from __future__ import annotations

import numpy as np
import pytest

from labkit.calib.zhang import calibrate_zhang
from labkit.calibtool.outliers import CornerOutlier, flag_corner_outliers, refit_without_outliers
from labkit.synthetic import make_board_poses, make_camera, make_chessboard, synthesize_views

BOARD = make_chessboard((9, 6), 25.0)


def scene(seed=1, n=10, noise=0.15):
    rng = np.random.default_rng(seed)
    cam = make_camera(rng, distortion="mild")
    poses = make_board_poses(rng, n, board_points=BOARD, camera=cam)
    return cam, synthesize_views(cam, BOARD, poses, noise_px=noise, rng=rng)


def calibrate(o, q):
    return calibrate_zhang(o, q, (640, 480), distortion="radial2")


def test_one_snapped_corner_is_flagged_with_view_index_distance():
    _, views = scene()
    clean = calibrate(BOARD, views)
    bad = [v.copy() for v in views]
    bad[4][8] += [7.6, 0.0]  # a border corner snapped onto the board's outer edge
    cal = calibrate(BOARD, bad)
    names = [f"img{i}.png" for i in range(10)]
    flagged, sigma, k = flag_corner_outliers(cal.residuals, image_points=bad, names=names)
    assert flagged[0].view == 4 and flagged[0].index == 8
    assert flagged[0].image == "img4.png"
    assert 5.0 < flagged[0].distance < 7.6  # the fit gives way a little
    assert flagged[0].pixel == tuple(bad[4][8])
    assert 0.12 < sigma < 0.18 and 4.0 < k < 6.0
    assert "img4.png: corner 8 at" in str(flagged[0]) and "px off the model" in str(flagged[0])
    fit = refit_without_outliers(cal, calibrate, names=names)
    assert [(o.view, o.index) for o in fit.dropped] == [(4, 8)]
    assert fit.after.rms < cal.rms and abs(fit.after.rms - clean.rms) < 0.01
    sigma_clean = np.array([clean.std[n] for n in clean.param_names])
    assert np.all(np.abs(fit.after.params - clean.params) < 0.2 * sigma_clean)  # one corner less
    assert np.any(np.abs(cal.params - clean.params) > 0.5 * sigma_clean)  # the outlier mattered
    assert fit.rounds == 1 and fit.remaining == () and fit.views == tuple(range(10))
    table = fit.table()
    assert "dropped 1 corner(s) in 1 refit(s)" in table and "change/sigma" in table
    assert "OutlierRefit(dropped=1" in repr(fit)


def test_no_flags_on_clean_noise_or_perfect_data():
    for seed in range(3):
        _, views = scene(seed)
        flagged, _, _ = flag_corner_outliers(calibrate(BOARD, views).residuals)
        assert flagged == []
    _, exact = scene(noise=0.0)
    cal = calibrate(BOARD, exact)
    assert flag_corner_outliers(cal.residuals)[0] == []  # 1e-13 px residuals mean nothing
    fit = refit_without_outliers(cal, calibrate)
    assert fit.dropped == () and fit.rounds == 0 and fit.after is cal


def test_swamping_does_not_drop_innocent_corners():
    _, views = scene(seed=3)
    bad = [v.copy() for v in views]
    bad[2][10] += [6.0, 3.0]
    bad[6][40] += [-2.0, 2.5]
    fit = refit_without_outliers(calibrate(BOARD, bad), calibrate)
    assert sorted((o.view, o.index) for o in fit.dropped) == [(2, 10), (6, 40)]


def test_a_view_left_with_too_few_corners_is_dropped():
    _, views = scene(seed=4, n=8)
    bad = [v.copy() for v in views]
    bad[3][:50] += np.random.default_rng(0).normal(0.0, 8.0, (50, 2))
    fit = refit_without_outliers(calibrate(BOARD, bad), calibrate, min_points=6)
    assert 3 not in fit.views and len(fit.after.poses) == 7


def test_threshold_options_and_validation():
    res = [np.zeros((4, 2)) + 0.01 * np.arange(8).reshape(4, 2)]
    res[0][2] = [1.0, 0.0]
    assert flag_corner_outliers(res, threshold=1000.0)[0] == []
    assert flag_corner_outliers([])[0] == []
    o = flag_corner_outliers(res, min_distance_px=0.5)[0]
    assert [x.index for x in o] == [2] and isinstance(o[0], CornerOutlier)
    with pytest.raises(ValueError):
        flag_corner_outliers([np.zeros((3, 3))])
