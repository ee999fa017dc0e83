from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

from labkit.calib.fisheye import fit_poses
from labkit.calib.zhang import calibrate_zhang
from labkit.calibtool.advice import (
    Advice,
    advise,
    check_coverage,
    check_determined,
    check_image_sizes,
    check_model,
    check_one_camera,
    check_views,
    name_groups,
    neighbour_correlation,
    radial_structure,
)
from labkit.calibtool.model_choice import calibrate_model
from labkit.geometry import RigidTransform
from labkit.models import PinholeCamera
from labkit.synthetic import (
    make_board_poses,
    make_camera,
    make_chessboard,
    make_coverage_poses,
    synthesize_views,
)

sys.path.insert(0, str(Path(__file__).parent))
from test_calib_fisheye import CASES, fisheye_scene  # noqa: E402

BOARD = make_chessboard((9, 6), 25.0)
SIZE = (640, 480)


def views_of(cam, n, seed, noise=0.15, **kw):
    rng = np.random.default_rng(seed)
    poses = make_board_poses(rng, n, board_points=BOARD, camera=cam, **kw)
    return synthesize_views(cam, BOARD, poses, noise_px=noise, rng=rng)


def zhang(model="radial2"):
    return lambda o, q: calibrate_zhang(o, q, SIZE, distortion=model)


# ----------------------------------------------------------------------------- the model
def test_pinhole_on_a_fisheye_lens_is_too_weak_and_beyond_its_field_of_view():
    cam = CASES[0][1]
    b30 = make_chessboard((9, 6), 30.0)
    _, views = fisheye_scene(cam, 12, 80, np.random.default_rng(0))
    views = [q + np.random.default_rng(1).normal(0, 0.2, q.shape) for q in views]

    def refit(m):
        return calibrate_model(m, b30, views, (1280, 960))

    weak = refit("radial2")
    adv = {a.code: a for a in check_model(weak, refit=refit)}
    assert set(adv) == {"model-too-weak", "fov-beyond-model"}
    assert "kb4 fits the same corners with an RMS of" in adv["model-too-weak"].message
    assert "--model kb4" in adv["model-too-weak"].fix
    assert "degrees off the optical axis" in adv["fov-beyond-model"].message
    assert check_model(refit("kb4"), refit=refit) == []


def test_a_strong_enough_model_gets_no_warning():
    cam = make_camera(0, distortion="mild")
    views = views_of(cam, 12, 0)

    def refit(m):
        return calibrate_zhang(BOARD, views, SIZE, distortion=m)

    assert check_model(refit("radial2"), refit=refit) == []
    assert check_model(refit("radial2")) == []  # structure only: no neighbour agreement


def test_structure_alone_flags_a_missing_distortion():
    cam = make_camera(0, fov_deg=90.0, distortion="strong")
    views = views_of(cam, 12, 1, noise=0.1)
    res = calibrate_zhang(BOARD, views, SIZE, distortion="none")
    assert neighbour_correlation(res) > 0.6
    radius, rms, mean, z = radial_structure(res)
    assert rms[-1] > 1.5 * rms[0] and radius[0] < radius[-1]
    assert [a.code for a in check_model(res)] == ["model-too-weak"]


def test_folding_distortion_is_reported():
    cam = PinholeCamera(500.0, 500.0, 320.0, 240.0, image_size=SIZE)
    views = views_of(cam, 10, 2)
    res = calibrate_zhang(BOARD, views, SIZE, distortion="radial2")
    from labkit.models import BrownConrady

    folded = PinholeCamera(
        500.0, 500.0, 320.0, 240.0, distortion=BrownConrady(k1=-1.5), image_size=SIZE
    )
    fake = type(res)(**{**res.__dict__, "camera": folded})
    assert "model-folds" in [a.code for a in check_model(fake)]


# ----------------------------------------------------------------------------- one camera?
def two_cameras(seed=3):
    a = PinholeCamera(540.0, 540.0, 330.0, 236.0, image_size=SIZE)
    b = PinholeCamera(545.0, 544.0, 312.0, 252.0, image_size=SIZE)
    va, vb = views_of(a, 10, seed), views_of(b, 10, seed + 1)
    return va, vb


def test_two_cameras_by_image_names():
    va, vb = two_cameras()
    views = va + vb
    names = [f"left{i:02d}.png" for i in range(10)] + [f"right{i:02d}.png" for i in range(10)]
    res = calibrate_zhang(BOARD, views, SIZE)
    adv = check_one_camera(res, zhang(), fit_poses, names=names)
    assert [a.code for a in adv] == ["several-cameras"]
    assert "left* (10 views) and right* (10 views)" in adv[0].message
    assert "sigma apart" in adv[0].message and "--images 'left*'" in adv[0].fix


def test_two_cameras_without_names_to_go_by():
    va, vb = two_cameras()
    order = np.random.default_rng(0).permutation(20)
    views = [(va + vb)[i] for i in order]
    names = [f"frame_{i:05d}.png" for i in range(20)]
    res = calibrate_zhang(BOARD, views, SIZE)
    adv = check_one_camera(res, zhang(), fit_poses, names=names)
    assert [a.code for a in adv] == ["several-cameras"]
    assert "two groups that look like two cameras" in adv[0].message


def test_one_camera_is_not_split():
    cam = make_camera(5, distortion="mild")
    for seed in (0, 1):
        views = views_of(cam, 20, 10 + seed, noise=0.2)
        res = calibrate_zhang(BOARD, views, SIZE)
        names = [f"img{i}.png" for i in range(20)]
        assert check_one_camera(res, zhang(), fit_poses, names=names) == []


def test_name_groups():
    assert name_groups(["a/left_1.png", "a/left_2.png", "b/right-1.png"], min_views=1) == {
        "left": [0, 1],
        "right": [2],
    }
    assert name_groups(["IMG_0001.JPG", "IMG_0002.JPG"], min_views=2) == {"IMG": [0, 1]}


def test_image_sizes():
    assert check_image_sizes({(640, 480): ["a"]}) == []
    adv = check_image_sizes({(640, 480): ["a", "b", "c", "d"], (1280, 720): ["e"]})
    assert adv[0].code == "image-sizes" and "1280x720 (1 image: e)" in adv[0].message
    assert "calibrated the 4 images of 640x480" in adv[0].fix


# ----------------------------------------------------------------------------- collection
def test_coverage_and_tilt_from_the_coaching_rules():
    cam = make_camera()
    # boards facing the camera in the middle only
    poses = [
        RigidTransform.from_rvec_tvec([0.05 * i, -0.04 * i, 0.0], [-100.0 + 5 * i, -60.0, 600.0])
        for i in range(8)
    ]
    views = synthesize_views(cam, BOARD, poses)
    res = calibrate_zhang(BOARD, views, SIZE, distortion="none")
    codes = [a.code for a in check_coverage(res, views, (9, 6), square_size=25.0)]
    assert codes == ["coverage", "tilt", "close-up"]
    good = make_coverage_poses(cam, (9, 6), 25.0, repeat=1)
    gv = synthesize_views(cam, BOARD, good)
    res = calibrate_zhang(BOARD, gv, SIZE, distortion="none")
    assert [a.code for a in check_coverage(res, gv, (9, 6), square_size=25.0)] == []


def test_few_views_and_undetermined():
    assert check_views(15) == [] and check_views(4)[0].code == "few-views"
    cam = make_camera()
    poses = [
        RigidTransform.from_rvec_tvec([0.03, 0.02 * i, 0.0], [-100.0, -60.0, 600.0 + 20 * i])
        for i in range(4)
    ]
    views = synthesize_views(cam, BOARD, poses, noise_px=0.3, rng=0)
    res = calibrate_zhang(BOARD, views, SIZE, distortion="none")
    adv = check_determined(res)
    assert (
        adv
        and adv[0].code == "undetermined"
        and "focal length is determined only" in adv[0].message
    )


def test_advise_runs_everything_and_advice_prints_its_fix():
    cam = make_camera(0, distortion="mild")
    views = views_of(cam, 12, 0)
    res = calibrate_zhang(BOARD, views, SIZE)
    out = advise(
        res,
        refit=lambda m: calibrate_zhang(BOARD, views, SIZE, distortion=m),
        corners=views,
        pattern_size=(9, 6),
        square_size=25.0,
        names=[f"v{i}.png" for i in range(12)],
        calibrate=zhang(),
        fit_poses=fit_poses,
        sizes={SIZE: [f"v{i}.png" for i in range(12)]},
    )
    assert all(isinstance(a, Advice) for a in out)
    assert "several-cameras" not in [a.code for a in out]
    a = Advice("x", "what is wrong", "what to do")
    assert str(a) == "what is wrong\n    fix: what to do"


@pytest.mark.slow
@pytest.mark.opencv
def test_real_opencv_left_and_right_are_two_cameras():
    cv2 = pytest.importorskip("cv2")
    from labkit.data import dataset_path
    from labkit.targets import detect_board

    folder = dataset_path("opencv_stereo_chessboard")
    names = sorted(p.name for p in folder.glob("*.jpg"))
    views = [detect_board(cv2.imread(str(folder / n), 0), (9, 6)).corners for n in names]
    board = make_chessboard((9, 6), 30.0)
    res = calibrate_zhang(board, views, SIZE, distortion="brown5")

    def cal(o, q):
        return calibrate_zhang(o, q, SIZE, distortion="brown5")

    adv = check_one_camera(res, cal, fit_poses, names=names)
    assert [a.code for a in adv] == ["several-cameras"] and "left* (13 views)" in adv[0].message
    anon = check_one_camera(res, cal, fit_poses, names=[f"f{i:03d}" for i in range(26)])
    assert [a.code for a in anon] == ["several-cameras"]
    left = [v for n, v in zip(names, views, strict=True) if n.startswith("left")]
    lres = calibrate_zhang(board, left, SIZE, distortion="brown5")
    assert check_one_camera(lres, cal, fit_poses, names=[n for n in names if "left" in n]) == []
