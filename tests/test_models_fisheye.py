"""Tests for labkit.models.fisheye: radial fisheye models, Kannala–Brandt, registry."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from labkit.geometry import R_from_euler, RigidTransform
from labkit.models import (
    FISHEYE_MODELS,
    BrownConrady,
    Equidistant,
    Equisolid,
    KannalaBrandt,
    Orthographic,
    PinholeCamera,
    Stereographic,
    fisheye_model,
)

F, CX, CY = 250.0, 321.5, 238.25
KB = KannalaBrandt(252.0, 249.0, CX, CY, k=(-0.012, 0.004, -0.0011, 0.0002))
RADIAL = {
    "equidistant": (Equidistant(F, CX, CY), lambda t: F * t, np.pi),
    "equisolid": (Equisolid(F, CX, CY), lambda t: 2 * F * np.sin(t / 2), np.pi),
    "stereographic": (Stereographic(F, CX, CY), lambda t: 2 * F * np.tan(t / 2), np.pi),
    "orthographic": (Orthographic(F, CX, CY), lambda t: F * np.sin(t), np.pi / 2),
}
ALL = [m for m, _, _ in RADIAL.values()] + [
    KB,
    PinholeCamera(F, F + 3, CX, CY, skew=0.5, distortion=BrownConrady(-0.1, 0.02, 1e-3, -1e-3)),
]
IDS = [type(m).__name__ for m in ALL]


def _directions(rng: np.random.Generator, n: int, max_theta: float) -> np.ndarray:
    """Random unit directions with incidence angle in [0, max_theta]."""
    theta = np.arccos(rng.uniform(np.cos(max_theta), 1.0, n))
    phi = rng.uniform(-np.pi, np.pi, n)
    return np.column_stack(
        [np.sin(theta) * np.cos(phi), np.sin(theta) * np.sin(phi), np.cos(theta)]
    )


def _angle(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    a = a / np.linalg.norm(a, axis=1, keepdims=True)
    b = b / np.linalg.norm(b, axis=1, keepdims=True)
    return np.arctan2(np.linalg.norm(np.cross(a, b), axis=1), np.sum(a * b, axis=1))


def _usable_theta(m) -> float:
    if isinstance(m, PinholeCamera):
        return np.radians(40.0)
    return min(m.max_theta, np.pi - 1e-3) * (1 - 1e-9)


# --------------------------------------------------------------------------- equations
@pytest.mark.parametrize("name", list(RADIAL))
def test_radial_equation_and_inverse(name: str) -> None:
    m, r_true, max_theta = RADIAL[name]
    assert m.max_theta == max_theta
    theta = np.linspace(0, max_theta * 0.999, 50).reshape(5, 10)  # any shape
    r = m.r_from_theta(theta)
    assert r.shape == (5, 10)
    np.testing.assert_allclose(r, r_true(theta), rtol=1e-14, atol=1e-12)
    np.testing.assert_allclose(m.theta_from_r(r), theta, rtol=0, atol=1e-9)
    # the pixel lands r from the principal point along the azimuth
    t, phi = 0.8, 2.1
    q = m.project([np.sin(t) * np.cos(phi), np.sin(t) * np.sin(phi), np.cos(t)])[0]
    np.testing.assert_allclose(
        q, [CX + r_true(t) * np.cos(phi), CY + r_true(t) * np.sin(phi)], atol=1e-11
    )


def test_image_circle_radii() -> None:
    assert Equisolid(F, 0, 0).max_r == pytest.approx(2 * F)
    assert Orthographic(F, 0, 0).max_r == pytest.approx(F)
    assert Equidistant(F, 0, 0).max_r == pytest.approx(np.pi * F)
    assert Stereographic(F, 0, 0).max_r == np.inf


def test_equidistant_is_kannala_brandt_with_zero_k(rng) -> None:
    v = _directions(rng, 500, np.pi * 0.99)
    kb0 = KannalaBrandt(F, F, CX, CY)
    np.testing.assert_allclose(kb0.project(v), Equidistant(F, CX, CY).project(v), atol=1e-12)


def test_kannala_brandt_theta_d_and_max_theta() -> None:
    k1, k2, k3, k4 = KB.k
    t = np.linspace(0, 1.5, 31)
    np.testing.assert_allclose(
        KB.r_from_theta(t), t * (1 + k1 * t**2 + k2 * t**4 + k3 * t**6 + k4 * t**8), rtol=1e-15
    )
    np.testing.assert_allclose(KB.theta_from_r(KB.r_from_theta(t)), t, atol=1e-14)
    folding = KannalaBrandt(300, 300, 0, 0, k=(-0.2, 0.0, 0.0, 0.0))
    tm = folding.max_theta
    assert tm == pytest.approx(1 / np.sqrt(0.6), rel=1e-12)  # 1 - 0.6 t^2 = 0
    assert KannalaBrandt(300, 300, 0, 0).max_theta == np.pi
    np.testing.assert_array_equal(KB.coeffs, KB.k)


# --------------------------------------------------------------------------- round trips
@pytest.mark.parametrize("m", ALL, ids=IDS)
def test_project_unproject_parallel(m, rng) -> None:
    v = _directions(rng, 3000, _usable_theta(m))
    p = v * rng.uniform(0.1, 50.0, (len(v), 1))
    u = m.unproject(m.project(p))
    np.testing.assert_allclose(np.linalg.norm(u, axis=1), 1.0, atol=1e-15)
    assert _angle(u, p).max() < 1e-11


@pytest.mark.parametrize("m", ALL, ids=IDS)
def test_unproject_project_pixels(m, rng) -> None:
    if isinstance(m, PinholeCamera):
        rmax = 200.0
    else:
        rmax = min(0.999 * m._gmax() * min(m._scale()), 400.0)
    r = rmax * np.sqrt(rng.uniform(0, 1, 2000))
    phi = rng.uniform(-np.pi, np.pi, 2000)
    q = np.column_stack([CX + r * np.cos(phi), CY + r * np.sin(phi)])
    np.testing.assert_allclose(m.project(m.unproject(q)), q, rtol=0, atol=1e-9)


@pytest.mark.parametrize("m", ALL, ids=IDS)
def test_invariances(m, rng) -> None:
    v = _directions(rng, 200, _usable_theta(m) * 0.9)
    q = m.project(v)
    # scaling a point along its ray does not move its pixel
    np.testing.assert_allclose(m.project(v * 7.5), q, rtol=0, atol=1e-9)
    # the optical axis lands on the principal point
    np.testing.assert_allclose(m.project([[0.0, 0.0, 3.0]]), [[CX, CY]], atol=1e-12)
    # T_cam_world is applied first
    T = RigidTransform(R_from_euler("z", [0.3]), [0.0, 0.0, 0.0])
    np.testing.assert_allclose(m.project(T.inverse.apply(v), T_cam_world=T), q, atol=1e-9)


@pytest.mark.parametrize("m", [RADIAL[k][0] for k in RADIAL], ids=list(RADIAL))
def test_radial_models_are_rotation_equivariant(m, rng) -> None:
    v = _directions(rng, 100, _usable_theta(m) * 0.9)
    a = 0.7
    Rz = R_from_euler("z", [a])
    c, s = np.cos(a), np.sin(a)
    d = m.project(v) - [CX, CY]
    rotated = d @ np.array([[c, -s], [s, c]]).T + [CX, CY]
    np.testing.assert_allclose(m.project(v @ Rz.T), rotated, atol=1e-9)


# --------------------------------------------------------------------------- degeneracies
def test_points_beyond_max_theta_raise_or_nan() -> None:
    m = Orthographic(F, CX, CY)
    p = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, -0.1], [1.0, 0.0, 0.0], [0.0, 1.0, -1.0]])
    with pytest.raises(ValueError, match=r"2 point\(s\) have no image .*first at index 1"):
        m.project(p)
    q = m.project(p, invalid="nan")
    assert np.isnan(q[[1, 3]]).all() and np.isfinite(q[[0, 2]]).all()
    np.testing.assert_allclose(q[2], [CX + F, CY])  # 90 deg: on the image circle
    folding = KannalaBrandt(300, 300, 0, 0, k=(-0.2, 0.0, 0.0, 0.0))
    t = folding.max_theta + 0.01
    with pytest.raises(ValueError, match=r"max_theta = 73\.9685 deg"):
        folding.project([[np.sin(t), 0.0, np.cos(t)]])


@pytest.mark.parametrize("m", [RADIAL[k][0] for k in RADIAL] + [KB], ids=list(RADIAL) + ["kb"])
def test_centre_and_straight_behind_raise(m) -> None:
    with pytest.raises(ValueError, match=r"1 point\(s\) have no image.*first at index 0"):
        m.project([[0.0, 0.0, 0.0]])
    with pytest.raises(ValueError, match="no image"):
        m.project([[0.0, 0.0, -2.0]])


def test_unproject_outside_image_circle() -> None:
    m = Equisolid(F, CX, CY)
    q = np.array([[CX, CY], [CX + 2 * F + 1.0, CY], [CX, CY - 2 * F]])
    with pytest.raises(ValueError, match=r"1 point\(s\) lie outside the equisolid image circle"):
        m.unproject(q)
    v = m.unproject(q, invalid="nan")
    np.testing.assert_allclose(v[0], [0, 0, 1])
    assert np.isnan(v[1]).all()
    np.testing.assert_allclose(v[2], [0, 0, -1], atol=1e-7)  # the rim is straight behind
    with pytest.raises(ValueError, match=r"`r` outside \[0, 250\]"):
        Orthographic(F, 0, 0).theta_from_r([100.0, 251.0])
    with pytest.raises(ValueError, match=r"`theta` outside \[0, max_theta"):
        Orthographic(F, 0, 0).r_from_theta([-0.1])
    with pytest.raises(ValueError, match=r"first at index \(1,\)"):
        KB.r_from_theta([0.1, 4.0])


@pytest.mark.parametrize(
    ("cls", "kwargs", "exc", "match"),
    [
        (Equisolid, {"f": -1.0, "cx": 0, "cy": 0}, ValueError, "expected `f` > 0"),
        (Equisolid, {"f": 1.0, "cx": None, "cy": 0}, TypeError, "`cx` to be a real number"),
        (
            KannalaBrandt,
            {"fx": 1, "fy": 1, "cx": 0, "cy": 0, "k": (0, 0, 0)},
            ValueError,
            r"expected `k` with shape \(4,\)",
        ),
        (KannalaBrandt, {"fx": 1, "fy": 0, "cx": 0, "cy": 0}, ValueError, "`fy` > 0"),
    ],
)
def test_constructor_validation(cls, kwargs, exc, match) -> None:
    with pytest.raises(exc, match=match):
        cls(**kwargs)


def test_frozen_repr_inputs_unchanged(rng) -> None:
    m = Equisolid(np.float64(300), 320, 240)
    assert repr(m) == "Equisolid(f=300.0, cx=320.0, cy=240.0)"
    assert repr(KannalaBrandt(1, 2, 3, 4, k=np.array([0.1, 0, 0, 0]))) == (
        "KannalaBrandt(fx=1.0, fy=2.0, cx=3.0, cy=4.0, k=(0.1, 0.0, 0.0, 0.0))"
    )
    with pytest.raises(dataclasses.FrozenInstanceError):
        m.f = 1.0  # type: ignore[misc]
    assert dataclasses.replace(m, f=200.0).f == 200.0 and m.f == 300.0
    for model in (m, KB):
        p = _directions(rng, 10, 1.0)
        p0 = p.copy()
        q = model.project(p)
        q0 = q.copy()
        model.unproject(q)
        np.testing.assert_array_equal(p, p0)
        np.testing.assert_array_equal(q, q0)
    with pytest.raises(ValueError, match=r"expected `p_cam` with shape \(N, 3\)"):
        m.project(np.zeros((3, 2)))
    with pytest.raises(TypeError, match="RigidTransform"):
        m.project(np.ones((3, 3)), T_cam_world="identity")


def test_registry() -> None:
    assert fisheye_model("Equisolid", f=300.0, cx=1.0, cy=2.0) == Equisolid(300.0, 1.0, 2.0)
    assert fisheye_model("kannala-brandt", fx=1, fy=1, cx=0, cy=0) == KannalaBrandt(1, 1, 0, 0)
    assert fisheye_model("KB4", fx=1, fy=1, cx=0, cy=0, k=KB.k).k == KB.k
    for name in ("equidistant", "equisolid", "stereographic", "orthographic"):
        assert fisheye_model(name, f=1.0, cx=0.0, cy=0.0).name == name
    assert set(FISHEYE_MODELS) >= {"equidistant", "equisolid", "stereographic", "orthographic"}
    with pytest.raises(ValueError, match=r"unknown fisheye model 'fisheye'; choose one of"):
        fisheye_model("fisheye", f=1.0, cx=0.0, cy=0.0)
    with pytest.raises(TypeError, match="`name` to be a str"):
        fisheye_model(3)  # type: ignore[arg-type]


def test_kb_from_K() -> None:
    assert KannalaBrandt.from_K(KB.K, KB.coeffs.reshape(4, 1)) == KB
    K = KB.K
    K[0, 1] = 0.5
    with pytest.raises(ValueError, match="no skew"):
        KannalaBrandt.from_K(K, KB.coeffs)


# --------------------------------------------------------------------------- OpenCV
@pytest.mark.opencv
def test_kannala_brandt_agrees_with_cv2_fisheye_projectPoints(rng) -> None:
    from labkit.geometry import rvec_from_R
    from labkit.models import _cv

    T = RigidTransform(R_from_euler("xyz", [0.1, 0.2, -0.3]), [0.1, -0.05, 0.2])
    v = _directions(rng, 2000, np.radians(85.0)) * rng.uniform(1, 10, (2000, 1))
    p_world = T.inverse.apply(v)
    ours = KB.project(p_world, T_cam_world=T)
    theirs = _cv.fisheye_project_points(p_world, KB.K, KB.coeffs, rvec_from_R(T.R), T.t)
    assert np.abs(ours - theirs).max() < 1e-9


@pytest.mark.opencv
def test_kannala_brandt_unproject_agrees_with_cv2_fisheye_undistortPoints(rng) -> None:
    from labkit.models import _cv

    v = _directions(rng, 2000, np.radians(80.0))
    q = KB.project(v)
    ours = KB.unproject(q)
    theirs = _cv.fisheye_undistort_points(q, KB.K, KB.coeffs, max_iter=100, eps=1e-15)
    # compare as pinhole-normalised pixels at focal length fx
    assert np.abs(ours[:, :2] / ours[:, 2:] - theirs).max() * KB.fx < 1e-9


# --------------------------------------------------------------------------- Jacobians
def _fd(fun, x0: np.ndarray, h: float) -> np.ndarray:
    cols = []
    for j in range(x0.size):
        e = np.zeros_like(x0)
        e[j] = h
        cols.append((fun(x0 + e) - fun(x0 - e)) / (2 * h))
    return np.stack(cols, axis=-1)


FISHEYES = [m for m, _, _ in RADIAL.values()] + [KB]
FISH_IDS = list(RADIAL) + ["kb"]


@pytest.mark.parametrize("m", FISHEYES, ids=FISH_IDS)
def test_project_jacobian_matches_finite_differences(m, rng) -> None:
    v = _directions(rng, 20, min(m.max_theta, 2.5) * 0.95) * rng.uniform(1, 5, (20, 1))
    v = np.vstack([v, [[0.0, 0.0, 2.0]]])  # on the optical axis: the limit is used
    J = m.project_jacobian(v)
    assert J.shape == (21, 2, 3)
    for i in range(len(v)):
        Jn = _fd(lambda x: m.project(x)[0], v[i], 1e-6)
        np.testing.assert_allclose(J[i], Jn, rtol=1e-6, atol=1e-5)
    with pytest.raises(ValueError, match="no derivative"):
        m.project_jacobian([[0.0, 0.0, 0.0]])


@pytest.mark.parametrize("m", FISHEYES, ids=FISH_IDS)
def test_params_round_trip_and_jacobian(m, rng) -> None:
    assert type(m).from_params(m.params) == m
    assert len(m.PARAM_NAMES) == m.params.size
    v = _directions(rng, 30, min(m.max_theta, 2.5) * 0.95)
    J = m.params_jacobian(v)
    assert J.shape == (30, 2, m.params.size)
    Jn = _fd(lambda th: type(m).from_params(th).project(v), m.params, 1e-7)
    np.testing.assert_allclose(J, Jn, rtol=1e-6, atol=1e-6)


def test_all_models_satisfy_camera_model_protocol() -> None:
    from labkit.models import CameraModel, ParametricModel

    assert all(isinstance(m, ParametricModel) for m in ALL)

    for m in ALL:
        assert isinstance(m, CameraModel)
    assert not isinstance(BrownConrady(), CameraModel)


@pytest.mark.parametrize("m", ALL, ids=IDS)
def test_empty_inputs_give_empty_outputs(m) -> None:
    assert m.project(np.zeros((0, 3))).shape == (0, 2)
    assert m.unproject(np.zeros((0, 2))).shape == (0, 3)
    assert m.project_jacobian(np.zeros((0, 3))).shape == (0, 2, 3)
    assert m.params_jacobian(np.zeros((0, 3))).shape == (0, 2, m.params.size)
    # e.g. projecting the visible subset when nothing is visible
    visible = np.zeros(4, dtype=bool)
    assert m.project(np.ones((4, 3))[visible], invalid="nan").shape == (0, 2)


@pytest.mark.parametrize("m", FISHEYES, ids=FISH_IDS)
def test_project_params_is_project_and_both_jacobians(m, rng) -> None:
    p = _directions(rng, 40, 0.8 * min(m.max_theta, np.pi / 2))
    q, J_p, J_t = type(m).project_params(m.params, p, jacobians=True)
    np.testing.assert_array_equal(q, m.project(p))
    np.testing.assert_array_equal(J_p, m.project_jacobian(p))
    np.testing.assert_array_equal(J_t, m.params_jacobian(p))
    bad = np.array([[0.0, 0.0, -1.0]])
    q2, J2, T2 = type(m).project_params(m.params, bad, jacobians=True, invalid="nan")
    assert np.all(np.isnan(q2)) and np.all(np.isnan(J2)) and np.all(np.isnan(T2))
