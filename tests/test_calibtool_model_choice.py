from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

from labkit.calibtool.model_choice import (
    DEFAULT_MODELS,
    ModelChoice,
    calibrate_model,
    compare_models,
    model_names,
)
from labkit.models import Equisolid
from labkit.synthetic import make_board_poses, make_camera, make_chessboard, synthesize_views

sys.path.insert(0, str(Path(__file__).parent))
from test_calib_fisheye import CASES, fisheye_scene  # noqa: E402

BOARD = make_chessboard((9, 6), 30.0)


def test_pinhole_lens_chooses_the_simplest_model_that_holds_out():
    rng = np.random.default_rng(2)
    cam = make_camera(rng, distortion="mild")
    poses = make_board_poses(rng, 10, board_points=BOARD, camera=cam)
    views = synthesize_views(cam, BOARD, poses, noise_px=0.2, rng=rng)
    mc = compare_models(BOARD, views, (640, 480), models=("none", "radial2", "brown5", "kb4"))
    assert isinstance(mc, ModelChoice) and mc.best == "radial2"
    i = mc.models.index("none")
    assert mc.heldout_rms[i] > 1.3 * mc.heldout_rms[mc.models.index("radial2")]
    assert np.all(mc.heldout_rms >= mc.train_rms * 0.99)  # held-out never flatters
    assert (
        mc.reason.startswith("chose radial2: ") and "px on views it was not fitted to" in mc.reason
    )
    assert "<- chosen" in mc.table() and mc.folds == 5
    assert "ModelChoice(best='radial2'" in repr(mc)


def test_fisheye_lens_chooses_a_fisheye_model_and_says_why():
    cam = CASES[0][1]
    _, views = fisheye_scene(cam, 12, 80, np.random.default_rng(0))
    views = [q + np.random.default_rng(1).normal(0, 0.2, q.shape) for q in views]
    mc = compare_models(
        BOARD, views, (1280, 960), models=("radial2", "brown5", "kb2", "kb4", "equisolid")
    )
    assert mc.best in ("kb2", "kb4")
    best = mc.heldout_rms[mc.models.index(mc.best)]
    for m in ("radial2", "brown5", "equisolid"):
        if m in mc.models:
            assert mc.heldout_rms[mc.models.index(m)] > 3 * best
    assert f"chose {mc.best}" in mc.reason


def test_lens_wider_than_180_degrees_reports_the_pinhole_failures():
    cam = Equisolid(300.0, 642.0, 482.0)
    _, views = fisheye_scene(cam, 10, 105, np.random.default_rng(1))
    mc = compare_models(BOARD, views, (1280, 960), models=("radial2", "equisolid"), folds=3)
    assert mc.best == "equisolid"
    assert "radial2" in mc.failed and "could not be fitted" in mc.table()


def test_names_and_errors():
    assert set(DEFAULT_MODELS) <= set(model_names())
    with pytest.raises(ValueError, match="unknown model 'pinhole9'"):
        calibrate_model("pinhole9", BOARD, [], (640, 480))
    with pytest.raises(ValueError, match="at least 3 views"):
        compare_models(BOARD, [BOARD[:, :2]] * 2, (640, 480))
