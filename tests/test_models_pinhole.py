"""Tests for labkit.models.pinhole: K, projection, unprojection, Jacobians, OpenCV agreement."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from labkit.geometry import R_from_euler, RigidTransform
from labkit.models import BrownConrady, PinholeCamera

STRONG = BrownConrady(k1=-0.45, k2=0.15, p1=0.002, p2=-0.001, k3=-0.01)
MILD = BrownConrady(k1=-0.12, k2=0.03, p1=0.0008, p2=-0.0004, k3=-0.002)


@pytest.fixture
def cam() -> PinholeCamera:
    return PinholeCamera(520.0, 515.0, 318.2, 241.7, distortion=MILD, image_size=(640, 480))


def _points(rng: np.random.Generator, n: int = 200, half: float = 0.6) -> np.ndarray:
    """Points in front of the camera inside a +-half normalised field."""
    z = rng.uniform(1.0, 5.0, n)
    xy = rng.uniform(-half, half, (n, 2)) * z[:, None]
    return np.column_stack([xy, z])


def _angle(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    a = a / np.linalg.norm(a, axis=1, keepdims=True)
    b = b / np.linalg.norm(b, axis=1, keepdims=True)
    return np.arctan2(np.linalg.norm(np.cross(a, b), axis=1), np.sum(a * b, axis=1))


# --------------------------------------------------------------------------- construction
def test_K_layout_and_dist_coeffs() -> None:
    cam = PinholeCamera(500, 510, 320, 240, skew=1.5, distortion=MILD)
    np.testing.assert_array_equal(cam.K, [[500, 1.5, 320], [0, 510, 240], [0, 0, 1]])
    np.testing.assert_array_equal(cam.dist_coeffs, MILD.coeffs)
    np.testing.assert_array_equal(PinholeCamera(1, 1, 0, 0).dist_coeffs, np.zeros(5))
    assert cam.params.shape == (10,)
    assert len(PinholeCamera.PARAM_NAMES) == 10


def test_from_K_round_trip_and_scale() -> None:
    cam = PinholeCamera(500.0, 510.0, 320.0, 240.0, skew=0.7, distortion=MILD)
    assert PinholeCamera.from_K(cam.K, cam.dist_coeffs) == cam
    assert PinholeCamera.from_K(4.0 * cam.K, MILD) == cam  # a DLT K is up to scale
    assert PinholeCamera.from_K(cam.K, np.zeros((1, 5))).distortion is None
    assert PinholeCamera.from_K(cam.K, cam.dist_coeffs.reshape(5, 1)).distortion == MILD


def test_from_K_rejects_bad_matrices() -> None:
    K = np.array([[500.0, 0, 320], [0, 500, 240], [0, 0, 1]])
    with pytest.raises(ValueError, match=r"K\[2, 2\]` > 0"):
        PinholeCamera.from_K(-K)
    L = K.copy()
    L[1, 0] = 3.0
    with pytest.raises(ValueError, match="upper triangular"):
        PinholeCamera.from_K(L)
    with pytest.raises(ValueError, match=r"expected `K` with shape \(3, 3\), got \(3, 4\)"):
        PinholeCamera.from_K(np.zeros((3, 4)))
    F = K.copy()
    F[1, 1] = -500.0
    with pytest.raises(ValueError, match="expected `fy` > 0"):
        PinholeCamera.from_K(F)


@pytest.mark.parametrize(
    ("kwargs", "exc", "match"),
    [
        ({"fx": 0.0}, ValueError, "expected `fx` > 0"),
        ({"fy": np.nan}, ValueError, "expected `fy` > 0 and finite"),
        ({"cx": "320"}, TypeError, "expected `cx` to be a real number"),
        ({"skew": np.inf}, ValueError, "expected `skew` finite"),
        ({"distortion": [0.1, 0, 0, 0, 0]}, TypeError, "BrownConrady.from_coeffs"),
        ({"image_size": (640,)}, TypeError, "width, height"),
        ({"image_size": (640, -480)}, ValueError, "positive integers"),
    ],
)
def test_constructor_validation(kwargs: dict, exc: type, match: str) -> None:
    base = {"fx": 500.0, "fy": 500.0, "cx": 320.0, "cy": 240.0}
    with pytest.raises(exc, match=match):
        PinholeCamera(**{**base, **kwargs})


def test_frozen_repr_and_replace(cam: PinholeCamera) -> None:
    with pytest.raises(dataclasses.FrozenInstanceError):
        cam.fx = 1.0  # type: ignore[misc]
    r = repr(PinholeCamera(np.float64(500), 500, 320, 240, image_size=(640, 480)))
    assert r == (
        "PinholeCamera(fx=500.0, fy=500.0, cx=320.0, cy=240.0, skew=0.0, "
        "distortion=None, image_size=(640, 480))"
    )
    cam2 = dataclasses.replace(cam, fx=600.0)
    assert cam2.fx == 600.0 and cam.fx == 520.0
    assert cam2 != cam and dataclasses.replace(cam2, fx=520.0) == cam


# --------------------------------------------------------------------------- projection
def test_project_by_hand_with_skew_and_distortion() -> None:
    d = BrownConrady(k1=-0.2, p1=0.01)
    cam = PinholeCamera(400.0, 410.0, 300.0, 200.0, skew=2.0, distortion=d)
    X, Y, Z = 0.3, -0.2, 1.5
    x, y = X / Z, Y / Z
    r2 = x * x + y * y
    xd = x * (1 - 0.2 * r2) + 2 * 0.01 * x * y
    yd = y * (1 - 0.2 * r2) + 0.01 * (r2 + 2 * y * y)
    expected = [400 * xd + 2 * yd + 300, 410 * yd + 200]
    np.testing.assert_allclose(cam.project([X, Y, Z])[0], expected, rtol=0, atol=1e-12)


def test_project_with_pose_equals_transform_first(cam: PinholeCamera, rng) -> None:
    T = RigidTransform(R_from_euler("xyz", [0.1, -0.2, 0.3]), [0.1, 0.2, 3.0])
    p_world = rng.uniform(-0.5, 0.5, (50, 3))
    np.testing.assert_allclose(
        cam.project(p_world, T_cam_world=T), cam.project(T.apply(p_world)), atol=1e-12
    )
    with pytest.raises(TypeError, match="RigidTransform"):
        cam.project(p_world, T_cam_world=np.eye(4))


def test_scaling_along_ray_keeps_pixel(cam: PinholeCamera, rng) -> None:
    p = _points(rng)
    for s in (0.01, 3.0, 1e4):
        np.testing.assert_allclose(cam.project(s * p), cam.project(p), rtol=0, atol=1e-9)


def test_project_unproject_round_trips(rng) -> None:
    for dist in (None, MILD, STRONG):
        cam = PinholeCamera(300.0, 305.0, 319.5, 239.5, skew=0.4, distortion=dist)
        p = _points(rng, half=1.0)
        v = cam.unproject(cam.project(p))
        np.testing.assert_allclose(np.linalg.norm(v, axis=1), 1.0, atol=1e-15)
        assert np.all(v[:, 2] > 0)
        assert _angle(v, p).max() < 1e-12
        q = rng.uniform([0, 0], [640, 480], (300, 2))
        np.testing.assert_allclose(cam.project(cam.unproject(q)), q, rtol=0, atol=1e-9)


def test_pixels_normalized_inverse_with_skew(rng) -> None:
    cam = PinholeCamera(400.0, 410.0, 300.0, 200.0, skew=3.0)
    x = rng.normal(size=(20, 2))
    q = cam.pixels_from_normalized(x)
    np.testing.assert_allclose(q, (cam.K @ np.column_stack([x, np.ones(20)]).T).T[:, :2])
    np.testing.assert_allclose(cam.normalized_from_pixels(q), x, atol=1e-14)


def test_points_behind_camera_raise_or_nan(cam: PinholeCamera) -> None:
    p = np.array([[0.0, 0.0, 1.0], [0.1, 0.0, -1.0], [0.0, 0.0, 0.0], [0.0, 0.1, 2.0]])
    with pytest.raises(ValueError, match=r"2 point\(s\) are behind .*first at index 1"):
        cam.project(p)
    q = cam.project(p, invalid="nan")
    assert np.isnan(q[1:3]).all() and np.isfinite(q[[0, 3]]).all()
    with pytest.raises(ValueError, match="'raise' or 'nan'"):
        cam.project(p, invalid="ignore")
    with pytest.raises(ValueError, match="behind"):
        cam.project_jacobian(p)


def test_unproject_outside_invertible_region() -> None:
    d = BrownConrady(k1=-0.5)  # folds at r_d = 0.544
    cam = PinholeCamera(300.0, 300.0, 320.0, 240.0, distortion=d)
    q = np.array([[320.0, 240.0], [320.0 + 300.0, 240.0]])  # r_d = 0, 1
    with pytest.raises(ValueError, match=r"1 point\(s\) lie outside .* first at index 1"):
        cam.unproject(q)
    v = cam.unproject(q, invalid="nan")
    np.testing.assert_array_equal(v[0], [0, 0, 1])
    assert np.isnan(v[1]).all()


def test_shapes_and_inputs_not_mutated(cam: PinholeCamera, rng) -> None:
    p = _points(rng, 10)
    p0 = p.copy()
    q = cam.project(p)
    q0 = q.copy()
    cam.unproject(q)
    cam.project_jacobian(p)
    cam.params_jacobian(p)
    np.testing.assert_array_equal(p, p0)
    np.testing.assert_array_equal(q, q0)
    assert cam.project(p.tolist()).dtype == np.float64
    assert cam.project([0.0, 0.0, 1.0]).shape == (1, 2)
    with pytest.raises(ValueError, match=r"expected `p_cam` with shape \(N, 3\), got \(4, 2\)"):
        cam.project(np.zeros((4, 2)))
    with pytest.raises(ValueError, match=r"expected `q` with shape \(N, 2\), got \(3, 5\)"):
        cam.unproject(np.zeros((3, 5)))
    with pytest.raises(TypeError, match="numeric array"):
        cam.unproject("pixels")


# --------------------------------------------------------------------------- Jacobians
def _fd(fun, x0: np.ndarray, h: float) -> np.ndarray:
    cols = []
    for j in range(x0.size):
        e = np.zeros_like(x0)
        e[j] = h
        cols.append((fun(x0 + e) - fun(x0 - e)) / (2 * h))
    return np.stack(cols, axis=-1)


def test_project_jacobian_matches_finite_differences(rng) -> None:
    cam = PinholeCamera(300.0, 305.0, 319.5, 239.5, skew=0.8, distortion=STRONG)
    p = _points(rng, 25, half=0.9)
    J = cam.project_jacobian(p)
    assert J.shape == (25, 2, 3)
    for i in range(25):
        Jn = _fd(lambda x: cam.project(x)[0], p[i], 1e-6)
        np.testing.assert_allclose(J[i], Jn, rtol=1e-7, atol=1e-5)


def test_params_jacobian_matches_finite_differences(rng) -> None:
    cam = PinholeCamera(300.0, 305.0, 319.5, 239.5, skew=0.8, distortion=STRONG)
    p = _points(rng, 15, half=0.9)
    J = cam.params_jacobian(p)
    assert J.shape == (15, 2, 10)

    def proj(theta: np.ndarray) -> np.ndarray:
        c = PinholeCamera(*theta[:5], distortion=BrownConrady.from_coeffs(theta[5:]))
        return c.project(p)

    Jn = _fd(proj, cam.params, 1e-7)
    np.testing.assert_allclose(J, Jn, rtol=1e-6, atol=1e-5)
    # distortion columns exist without distortion too (estimators may free them)
    J0 = PinholeCamera(300.0, 305.0, 319.5, 239.5).params_jacobian(p)
    assert np.abs(J0[:, :, 5]).max() > 1.0


# --------------------------------------------------------------------------- OpenCV
@pytest.mark.opencv
@pytest.mark.parametrize("dist", [None, MILD, STRONG], ids=["none", "mild", "strong"])
def test_project_agrees_with_cv2_projectPoints(dist, rng) -> None:
    from labkit.geometry import rvec_from_R
    from labkit.models import _cv

    cam = PinholeCamera(300.0, 305.0, 319.5, 239.5, distortion=dist)
    T = RigidTransform(R_from_euler("xyz", [0.2, -0.1, 0.4]), [0.05, -0.1, 2.5])
    p_world = rng.uniform(-1.0, 1.0, (500, 3))
    ours = cam.project(p_world, T_cam_world=T)
    theirs = _cv.project_points(p_world, cam.K, cam.dist_coeffs, rvec_from_R(T.R), T.t)
    assert np.abs(ours - theirs).max() < 1e-9


@pytest.mark.opencv
def test_unproject_agrees_with_cv2_undistortPoints(rng) -> None:
    from labkit.models import _cv

    cam = PinholeCamera(520.0, 515.0, 318.2, 241.7, distortion=MILD)
    q = rng.uniform([0, 0], [640, 480], (2000, 2))
    ours = cam.distortion.undistort(cam.normalized_from_pixels(q))
    theirs = _cv.undistort_points(q, cam.K, cam.dist_coeffs, max_iter=1000, eps=1e-14)
    assert np.abs(ours - theirs).max() * cam.fx < 1e-9


def test_from_params_round_trip() -> None:
    cam = PinholeCamera(300.0, 305.0, 319.5, 239.5, skew=0.8, distortion=STRONG)
    assert PinholeCamera.from_params(cam.params) == cam
    bare = PinholeCamera.from_params([300.0, 305.0, 319.5, 239.5, 0.0], image_size=(640, 480))
    assert bare.distortion is None and bare.image_size == (640, 480)
    assert PinholeCamera.from_params(bare.params).distortion is None
    with pytest.raises(ValueError, match=r"expected `params` with shape \(5,\) or \(10,\)"):
        PinholeCamera.from_params(np.zeros(4))


# --------------------------------------------------------------------------- the kernel
def test_project_params_is_project_and_both_jacobians(cam: PinholeCamera, rng) -> None:
    p = _points(rng, 50)
    q, J_p, J_t = PinholeCamera.project_params(cam.params, p, jacobians=True)
    np.testing.assert_array_equal(q, cam.project(p))
    np.testing.assert_array_equal(J_p, cam.project_jacobian(p))
    np.testing.assert_array_equal(J_t, cam.params_jacobian(p))
    np.testing.assert_array_equal(PinholeCamera.project_params(cam.params, p), q)
    q5 = PinholeCamera.project_params(cam.params[:5], p)  # 5 entries: no distortion
    np.testing.assert_array_equal(q5, dataclasses.replace(cam, distortion=None).project(p))


def test_project_params_marks_points_behind_with_nan(cam: PinholeCamera) -> None:
    p = np.array([[0.1, 0.0, 2.0], [0.0, 0.0, -1.0]])
    q, J_p, J_t = PinholeCamera.project_params(cam.params, p, jacobians=True, invalid="nan")
    assert np.all(np.isfinite(q[0])) and np.all(np.isnan(q[1]))
    assert np.all(np.isnan(J_p[1])) and np.all(np.isnan(J_t[1]))
    with pytest.raises(ValueError, match="1 point\\(s\\) are behind"):
        PinholeCamera.project_params(cam.params, p)


@pytest.mark.opencv
def test_jacobians_agree_with_cv2_projectPoints(rng) -> None:
    """OpenCV's projectPoints Jacobian: d/d(rvec, tvec, fx fy, cx cy, k1 k2 p1 p2 k3)."""
    import cv2

    from labkit.geometry import RigidTransform, pose_jacobian

    cam = PinholeCamera(520.0, 515.0, 318.2, 241.7, distortion=STRONG)
    P = rng.uniform(-0.5, 0.5, (30, 3))
    T = RigidTransform.from_rvec_tvec([0.2, -0.3, 0.1], [0.1, -0.05, 3.0])
    _, J_cv = cv2.projectPoints(P, T.rvec, T.t, cam.K, cam.dist_coeffs)
    Rp = P @ T.R.T
    _, J_p, J_t = PinholeCamera.project_params(cam.params, Rp + T.t, jacobians=True)
    J_pose = pose_jacobian(Rp, rvec=T.rvec, chain=J_p).reshape(-1, 6)
    J_t = J_t.reshape(-1, 10)
    np.testing.assert_allclose(J_pose, J_cv[:, :6], rtol=1e-6, atol=1e-6)
    np.testing.assert_allclose(J_t[:, [0, 1]], J_cv[:, 6:8], rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(J_t[:, [2, 3]], J_cv[:, 8:10], rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(J_t[:, 5:], J_cv[:, 10:15], rtol=1e-7, atol=1e-6)
