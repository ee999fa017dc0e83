"""One result contract, one residual sign, one argument order (docs/conventions.md, sec. 5).

Introspects the public estimators' signatures and result classes, then runs every estimator
on a small noisy scene and checks that its residuals are observed minus predicted, through
its own camera and poses.
"""

from __future__ import annotations

import dataclasses
import importlib
import inspect
import pkgutil

import numpy as np
import pytest

import labkit
from labkit.calib.result import CONTRACT_FIELDS, CalibrationResult
from labkit.geometry import R_from_rvec, RigidTransform

ESTIMATOR_RESULTS = {
    "labkit.calib.dlt": "DLTResult",
    "labkit.calib.refine": "CameraRefinement",
    "labkit.calib.zhang": "ZhangCalibration",
    "labkit.calib.stereo": "StereoCalibration",
    "labkit.calib.board_pose": "BoardPoseFit",
    "labkit.calib.posture": "StarPostureResult",
    "labkit.calib.galvo": "GalvoCalibration",
    "labkit.calib.surfaces": "SphereFit",
}

#: Argument names that hold 3-D data, 2-D data and a camera model.
THREE_D = {"points_3d", "object_points", "board_points", "directions", "p_cam", "v_ref"}
TWO_D = {"points_2d", "image_points", "pixels", "q", "detected", "image_points_left"}
CAMERA = {"camera", "camera_a"}
#: Parameters with a default that are data, not options (they may stay positional).
DATA_DEFAULTS = {
    "weights",
    "x_local",
    "covariance",
    "param_names",
    "dist",
    "up",
    "pattern_size",
    "square_size",
    "heights",
    "rng",
    "poses",
    "image_size",
    "tol",
    "max_iter",
    "ax",
    "result",
    "labels",
}


def _public_functions():
    for pkg in (labkit.calib, labkit.diagnostics, labkit.sky, labkit.models, labkit.synthetic):
        for info in pkgutil.iter_modules(pkg.__path__, pkg.__name__ + "."):
            if info.name.rsplit(".", 1)[-1].startswith("_") or info.name.endswith(".cli"):
                continue
            mod = importlib.import_module(info.name)
            for name in getattr(mod, "__all__", ()):
                obj = getattr(mod, name)
                if inspect.isfunction(obj) and obj.__module__ == mod.__name__:
                    yield f"{mod.__name__}.{name}", obj


FUNCTIONS = dict(_public_functions())


@pytest.mark.parametrize(("module", "name"), ESTIMATOR_RESULTS.items())
def test_result_classes_follow_the_contract(module, name):
    cls = getattr(importlib.import_module(module), name)
    assert issubclass(cls, CalibrationResult)
    assert dataclasses.is_dataclass(cls) and cls.__dataclass_params__.frozen
    fields = {f.name for f in dataclasses.fields(cls)}
    for attr in CONTRACT_FIELDS:
        assert attr in fields or isinstance(getattr(cls, attr, None), property), (name, attr)
    assert "__repr__" in cls.__dict__  # a readable repr of its own


def test_no_vector_named_like_a_transform():
    """``T_*`` names a RigidTransform everywhere; StereoCalibration has no ``T`` vector."""
    from labkit.calib.stereo import StereoCalibration

    names = {f.name for f in dataclasses.fields(StereoCalibration)}
    assert "T" not in names and "R" not in names
    hints = {f.name: f.type for f in dataclasses.fields(StereoCalibration)}
    assert all("RigidTransform" in str(hints[n]) for n in names if n.startswith("T_"))


@pytest.mark.parametrize("qualname", sorted(FUNCTIONS))
def test_argument_order_and_keyword_only_options(qualname):
    sig = inspect.signature(FUNCTIONS[qualname])
    positional = [
        p.name
        for p in sig.parameters.values()
        if p.kind in (p.POSITIONAL_ONLY, p.POSITIONAL_OR_KEYWORD)
    ]
    if any(n in CAMERA for n in positional):
        assert positional[0] in CAMERA, f"{qualname}: the camera comes first ({positional})"
    three = [i for i, n in enumerate(positional) if n in THREE_D]
    two = [i for i, n in enumerate(positional) if n in TWO_D]
    if three and two:
        assert max(three) < min(two), f"{qualname}: 3-D before 2-D ({positional})"
    options = [
        p.name
        for p in sig.parameters.values()
        if p.kind == p.POSITIONAL_OR_KEYWORD
        and p.default is not p.empty
        and p.name not in DATA_DEFAULTS
    ]
    estimator = qualname.rsplit(".", 1)[-1].startswith(("fit_", "calibrate_", "refine_"))
    if estimator:
        assert not options, f"{qualname}: options must be keyword-only: {options}"


def test_generators_take_an_explicit_rng():
    gens = [q for q in FUNCTIONS if q.rsplit(".", 1)[-1].startswith("synthesize_")]
    assert gens
    for q in gens + ["labkit.synthetic.poses.make_board_poses"]:
        assert "rng" in inspect.signature(FUNCTIONS[q]).parameters, q


# --------------------------------------------------------------- the sign, run for real


def _check_common(res, n_expected=None):
    assert isinstance(res, CalibrationResult)
    assert res.params.shape == (len(res.param_names),)
    assert res.covariance.shape == (len(res.param_names),) * 2
    assert set(res.std) == set(res.param_names)
    assert all(isinstance(T, RigidTransform) for T in res.poses)
    views = [res.residuals] if isinstance(res.residuals, np.ndarray) else list(res.residuals)
    e = np.vstack(views)
    assert res.rms == pytest.approx(np.sqrt(np.mean(np.sum(e**2, axis=1))), rel=1e-12)
    if n_expected is not None:
        assert e.shape == (n_expected, 2)


@pytest.fixture(scope="module")
def planar():
    from labkit.models import BrownConrady, PinholeCamera
    from labkit.synthetic import make_board_poses, make_chessboard, synthesize_views

    cam = PinholeCamera(
        540.0, 535.0, 321.0, 239.0, distortion=BrownConrady(-0.2, 0.05), image_size=(640, 480)
    )
    board = make_chessboard((7, 5), 30.0)
    poses = make_board_poses(np.random.default_rng(1), 5, board_points=board, camera=cam)
    views = synthesize_views(cam, board, poses, noise_px=0.3, rng=np.random.default_rng(2))
    return cam, board, poses, views


def test_dlt_and_refine_residuals_are_observed_minus_predicted():
    from labkit.calib.dlt import calibrate_dlt, project_with_P
    from labkit.calib.refine import refine_camera
    from labkit.synthetic import make_rig_points

    X = make_rig_points((6, 4), 25.0, heights=(0.0, 50.0, 100.0))
    T = RigidTransform(R_from_rvec([2.6, 0.1, 0.0]), [-60.0, 40.0, 600.0])
    from labkit.models import BrownConrady, PinholeCamera

    cam = PinholeCamera(800.0, 790.0, 320.0, 240.0, distortion=BrownConrady(-0.1))
    q = cam.project(X, T_cam_world=T) + np.random.default_rng(0).normal(scale=0.2, size=(72, 2))
    dlt = calibrate_dlt(X, q)
    _check_common(dlt, 72)
    np.testing.assert_allclose(dlt.residuals, q - project_with_P(dlt.P, X), atol=1e-12)
    ref = refine_camera(X, q, fixed={"skew": 0.0, "k3": 0.0})
    _check_common(ref, 72)
    pred = ref.camera.project(X, T_cam_world=ref.poses[0])
    np.testing.assert_allclose(ref.residuals, q - pred, atol=1e-9)


def test_zhang_stereo_and_board_pose_residuals_are_observed_minus_predicted(planar):
    from labkit.calib.board_pose import fit_board_pose
    from labkit.calib.stereo import calibrate_stereo
    from labkit.calib.zhang import calibrate_zhang

    cam, board, poses, views = planar
    cal = calibrate_zhang(board, views, (640, 480), distortion="radial2")
    _check_common(cal, 5 * 35)
    for q, T, e in zip(views, cal.poses, cal.residuals, strict=True):
        np.testing.assert_allclose(e, q - cal.camera.project(board, T_cam_world=T), atol=1e-9)
    fit = fit_board_pose(cal.camera, board, views[0])
    _check_common(fit, 35)
    pred = cal.camera.project(board, T_cam_world=fit.poses[0])
    np.testing.assert_allclose(fit.residuals, views[0] - pred, atol=1e-9)
    T_rl = RigidTransform(R_from_rvec([0.0, 0.03, 0.0]), [-80.0, 0.0, 0.0])
    right = [
        q + cam.project(board, T_cam_world=T_rl @ T) - cam.project(board, T_cam_world=T)
        for q, T in zip(views, poses, strict=True)
    ]
    st = calibrate_stereo(board, views, right, (640, 480), distortion="radial2")
    _check_common(st, 5 * 70)
    for k, T in enumerate(st.poses):
        pl = st.camera.project(board, T_cam_world=T)
        pr = st.camera_right.project(board, T_cam_world=st.T_right_left @ T)
        np.testing.assert_allclose(st.residuals_left[k], views[k] - pl, atol=1e-9)
        np.testing.assert_allclose(st.residuals_right[k], right[k] - pr, atol=1e-9)
        np.testing.assert_array_equal(
            st.residuals[k], np.vstack([st.residuals_left[k], st.residuals_right[k]])
        )


def test_star_posture_residuals_are_observed_minus_predicted():
    from labkit.calib.posture import calibrate_star_posture
    from labkit.models import Equisolid

    rng = np.random.default_rng(4)
    m = rng.normal(size=(40, 3))
    m[:, 2] = np.abs(m[:, 2]) + 0.2
    m /= np.linalg.norm(m, axis=1, keepdims=True)
    cam = Equisolid(250.0, 401.0, 398.0)
    R = R_from_rvec([0.02, -0.03, 1.0])
    q = cam.project(m @ R.T) + rng.normal(scale=0.3, size=(40, 2))
    res = calibrate_star_posture(m, q, image_size=(800, 800))
    _check_common(res, 40)
    assert res.param_names == ("rx", "ry", "rz", "f", "cx", "cy")
    np.testing.assert_allclose(res.residuals, q - res.camera.project(m @ res.R.T), atol=1e-9)
