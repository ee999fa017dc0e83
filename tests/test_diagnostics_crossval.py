"""Tests of labkit.diagnostics.crossval: pose fit, held-out errors, subsets, model comparison."""

from __future__ import annotations

import numpy as np
import pytest

from labkit.diagnostics import (
    compare_models_heldout,
    cross_validate_subsets,
    fit_board_pose,
    heldout_errors,
    projection_difference_map,
    split_views,
)
from labkit.geometry import rotation_angle_deg
from labkit.models import BrownConrady, PinholeCamera
from labkit.synthetic import make_board_poses, make_chessboard, synthesize_views

CAM = PinholeCamera(
    530.0, 528.0, 322.0, 238.0, distortion=BrownConrady(k1=-0.28, k2=0.09), image_size=(640, 480)
)
BOARD = make_chessboard((9, 6), 25.0)


def _scene(seed: int, n: int, noise: float):
    rng = np.random.default_rng(seed)
    poses = make_board_poses(rng, n, board_points=BOARD, camera=CAM)
    return poses, synthesize_views(CAM, BOARD, poses, noise_px=noise, rng=rng)


def test_fit_board_pose_recovers_the_pose_exactly():
    poses, views = _scene(0, 3, 0.0)
    for T, q in zip(poses, views, strict=True):
        est = fit_board_pose(CAM, BOARD, q).pose
        assert rotation_angle_deg(est.R, T.R) < 1e-8
        np.testing.assert_allclose(est.t, T.t, atol=1e-7)


def test_heldout_error_is_zero_without_noise_and_near_noise_level_with_it():
    poses, views = _scene(1, 8, 0.0)
    h = heldout_errors(BOARD, views, (640, 480), train=range(6), test=[6, 7], distortion="radial2")
    assert h.rms < 1e-6
    h_known = heldout_errors(
        BOARD,
        views,
        (640, 480),
        train=range(6),
        test=[6, 7],
        distortion="radial2",
        test_poses=[poses[6], poses[7]],
    )
    assert h_known.rms < 1e-6
    _, noisy = _scene(1, 8, 0.3)
    h = heldout_errors(BOARD, noisy, (640, 480), train=range(6), test=[6, 7], distortion="radial2")
    # rms of 2-D noise with sigma 0.3 is 0.42 px; the held-out error is at least the noise
    assert 0.3 < h.rms < 0.6
    assert h.rms > h.calibration.rms * 0.9


def test_heldout_validates():
    _, views = _scene(2, 5, 0.0)
    with pytest.raises(ValueError, match="share views"):
        heldout_errors(BOARD, views, (640, 480), train=[0, 1, 2], test=[2])
    with pytest.raises(ValueError, match="distinct view indices"):
        heldout_errors(BOARD, views, (640, 480), train=[0, 1, 9], test=[3])
    with pytest.raises(ValueError, match="test poses"):
        heldout_errors(BOARD, views, (640, 480), train=[0, 1, 2], test=[3], test_poses=[])


def test_split_views():
    parts = split_views(13, 3, rng=np.random.default_rng(0))
    allv = np.concatenate(parts)
    assert sorted(allv.tolist()) == list(range(13))
    assert [len(p) for p in parts] == [5, 4, 4]
    with pytest.raises(ValueError, match="n_subsets"):
        split_views(3, 4)


def test_projection_difference_map_of_known_changes():
    u, v, d = projection_difference_map(CAM, CAM, step=40)
    assert np.nanmax(np.abs(d)) < 1e-9
    shifted = PinholeCamera(CAM.fx, CAM.fy, CAM.cx + 0.7, CAM.cy - 0.2, distortion=CAM.distortion)
    _, _, d = projection_difference_map(CAM, shifted, step=40)
    np.testing.assert_allclose(d[..., 0], 0.7, atol=1e-9)
    np.testing.assert_allclose(d[..., 1], -0.2, atol=1e-9)
    assert d.shape == (len(v), len(u), 2)


def test_cross_validation_difference_is_consistent_with_the_predicted_uncertainty():
    _, views = _scene(3, 12, 0.3)
    cv = cross_validate_subsets(BOARD, views, (640, 480), distortion="radial2", step=40)
    assert cv.subsets == (tuple(range(0, 12, 2)), tuple(range(1, 12, 2)))
    assert cv.predicted_sigma.shape == cv.norm.shape
    # honest covariance: observed / predicted around 1 (one draw of a ~7-dof quantity)
    assert 0.2 < cv.ratio < 3.0
    _, exact = _scene(3, 12, 0.0)
    assert (
        np.nanmax(
            cross_validate_subsets(BOARD, exact, (640, 480), distortion="radial2", step=80).norm
        )
        < 1e-6
    )
    with pytest.raises(ValueError, match="disjoint"):
        cross_validate_subsets(BOARD, views, (640, 480), subsets=[[0, 1, 2], [2, 3, 4]])


def test_model_comparison_prefers_the_true_model_over_no_distortion():
    _, views = _scene(4, 6, 0.2)
    mc = compare_models_heldout(BOARD, views, (640, 480), models=("none", "radial2"))
    assert mc.best == "radial2"
    assert mc.heldout_rms[0] > 3 * mc.heldout_rms[1]
    assert np.all(mc.heldout_rms >= mc.train_rms * 0.95)
    assert mc.per_view_heldout.shape == (2, 6) and mc.n_params.tolist() == [4, 6]
    with pytest.raises(ValueError, match="unknown model"):
        compare_models_heldout(BOARD, views, (640, 480), models=("k3",))
