"""Tests for labkit.calib.posture: Wahba solvers, star posture, depth error."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from labkit.calib.posture import (
    WAHBA_METHODS,
    angular_errors_deg,
    calibrate_star_posture,
    equisolid_direction_from_pixel,
    equisolid_star_residuals,
    solve_wahba,
    wahba_loss,
)
from labkit.diagnostics.depth import depth_error
from labkit.errors import DegenerateConfigurationError
from labkit.geometry import R_from_rvec, rotation_angle_deg
from labkit.models import Equidistant, Equisolid, Orthographic, Stereographic, fisheye_model


def _unit(rng, n):
    v = rng.normal(size=(n, 3))
    return v / np.linalg.norm(v, axis=1, keepdims=True)


def _random_R(rng):
    return R_from_rvec(rng.normal(size=3) * 1.5)


def _noisy(v, sigma, rng):
    w = v + sigma * rng.normal(size=v.shape)
    return w / np.linalg.norm(w, axis=1, keepdims=True)


# ----------------------------------------------------------------------------- Wahba


@pytest.mark.parametrize("method", WAHBA_METHODS)
def test_wahba_exact_recovery_noise_free(method, rng):
    for _ in range(20):
        R = _random_R(rng)
        v_ref = _unit(rng, 12)
        R_est = solve_wahba(v_ref @ R.T, v_ref, method=method)
        assert np.abs(R_est - R).max() < 1e-12
        assert np.linalg.det(R_est) == pytest.approx(1.0, abs=1e-14)
        assert np.abs(R_est.T @ R_est - np.eye(3)).max() < 1e-14


@pytest.mark.parametrize("method", ["svd", "davenport", "quest"])
@pytest.mark.parametrize("axis", [[1, 0, 0], [0, 1, 0], [0, 0, 1], [1, 1, 1]])
def test_wahba_half_turn(method, axis, rng):
    # QUEST's closed-form quaternion is singular at 180 deg: sequential rotations handle it
    a = np.asarray(axis, float) / np.linalg.norm(axis)
    R = R_from_rvec(np.pi * a)
    v_ref = _unit(rng, 8)
    R_est = solve_wahba(v_ref @ R.T, v_ref, method=method)
    assert np.abs(R_est - R).max() < 1e-10


def test_wahba_methods_agree_with_noise(rng):
    R = _random_R(rng)
    v_ref = _unit(rng, 40)
    v_cam = _noisy(v_ref @ R.T, 1e-3, rng)
    w = rng.uniform(0.5, 2.0, size=40)
    sols = {m: solve_wahba(v_cam, v_ref, w, method=m) for m in ("svd", "davenport", "quest")}
    for m in ("davenport", "quest"):
        assert np.abs(sols[m] - sols["svd"]).max() < 1e-10, m
    # and they minimise the loss: any small perturbation increases it
    best = wahba_loss(sols["svd"], v_cam, v_ref, w)
    for _ in range(10):
        dR = R_from_rvec(rng.normal(size=3) * 1e-4)
        assert wahba_loss(dR @ sols["svd"], v_cam, v_ref, w) > best
    # noisy accuracy: ~ sigma / sqrt(N) rad per axis, far below 1e-3 rad
    assert np.radians(rotation_angle_deg(sols["svd"], R)) < 5 * 1e-3 * np.sqrt(3 / 40)


def test_wahba_triad_uses_first_two_exactly(rng):
    R = _random_R(rng)
    v_ref = _unit(rng, 6)
    v_cam = _noisy(v_ref @ R.T, 1e-2, rng)
    R_t = solve_wahba(v_cam, v_ref, method="triad")
    assert np.allclose(R_t @ v_ref[0], v_cam[0], atol=1e-14)  # first vector exact
    # the second lies in the plane of the first two measured vectors
    n = np.cross(v_cam[0], v_cam[1])
    assert abs(n @ (R_t @ v_ref[1])) < 1e-14


def test_wahba_reflection_trap_coplanar():
    # all directions in one plane: B has rank 2 and U V^T may be a reflection
    ang = np.radians([0.0, 40.0, 100.0, 160.0, 250.0])
    v_ref = np.column_stack([np.cos(ang), np.sin(ang), np.zeros_like(ang)])
    R = R_from_rvec([0.3, -0.5, 0.7])
    v_cam = v_ref @ R.T
    U, _, Vt = np.linalg.svd(v_cam.T @ v_ref)
    for method in WAHBA_METHODS:
        R_est = solve_wahba(v_cam, v_ref, method=method)
        assert np.linalg.det(R_est) == pytest.approx(1.0)
        assert np.abs(R_est - R).max() < 1e-12, method
    # reflected data (v_cam = M v_ref with det M = -1): still a rotation comes out
    M = np.diag([1.0, 1.0, -1.0]) @ R
    v_ref3 = np.vstack([v_ref, [[0.0, 0.0, 1.0]]])
    for method in ("svd", "davenport", "quest"):
        assert np.linalg.det(solve_wahba(v_ref3 @ M.T, v_ref3, method=method)) == pytest.approx(1.0)
    assert np.isfinite(U).all() and np.isfinite(Vt).all()


def test_wahba_weights(rng):
    R = _random_R(rng)
    v_ref = _unit(rng, 10)
    v_cam = v_ref @ R.T
    v_cam_bad = v_cam.copy()
    v_cam_bad[3] = _unit(rng, 1)[0]  # a wrong identification ...
    w = np.ones(10)
    w[3] = 0.0  # ... with zero weight is ignored
    for method in ("svd", "davenport", "quest"):
        assert np.abs(solve_wahba(v_cam_bad, v_ref, w, method=method) - R).max() < 1e-12
    # integer weights == repeated rows
    v_noisy = _noisy(v_cam, 1e-2, rng)
    wi = rng.integers(1, 4, size=10)
    rep = np.repeat(np.arange(10), wi)
    assert np.allclose(
        solve_wahba(v_noisy, v_ref, wi), solve_wahba(v_noisy[rep], v_ref[rep]), atol=1e-12
    )
    # scale invariance of weights and of vector lengths
    assert np.allclose(
        solve_wahba(3.0 * v_noisy, v_ref, 7.0 * wi), solve_wahba(v_noisy, v_ref, wi), atol=1e-12
    )


def test_wahba_degenerate_inputs(rng):
    v = np.array([[0.0, 0.0, 1.0]])
    for method in WAHBA_METHODS:
        with pytest.raises(DegenerateConfigurationError, match="non-parallel"):
            solve_wahba(v, v, method=method)
    par = np.array([[0.0, 0.0, 1.0], [0.0, 0.0, 2.0], [0.0, 0.0, -1.0]])
    with pytest.raises(DegenerateConfigurationError, match="add a star"):
        solve_wahba(par, par)
    good = _unit(rng, 3)
    with pytest.raises(DegenerateConfigurationError, match="non-parallel"):
        solve_wahba(good, good, [1.0, 0.0, 0.0])
    with pytest.raises(ValueError, match="all `weights` are zero"):
        solve_wahba(good, good, [0.0, 0.0, 0.0])
    with pytest.raises(ValueError, match=">= 0"):
        solve_wahba(good, good, [1.0, -1.0, 1.0])
    first_two_parallel = np.array([[1.0, 0, 0], [2.0, 0, 0], [0, 1.0, 0]])
    with pytest.raises(DegenerateConfigurationError, match="TRIAD"):
        solve_wahba(first_two_parallel, first_two_parallel, method="triad")
    assert np.allclose(solve_wahba(first_two_parallel, first_two_parallel), np.eye(3))
    with pytest.raises(ValueError, match="unknown Wahba method"):
        solve_wahba(good, good, method="foam")
    with pytest.raises(ValueError, match="same shape"):
        solve_wahba(good, good[:2])
    with pytest.raises(ValueError, match=r"shape \(N, 3\)"):
        solve_wahba(good[:, :2], good[:, :2])
    with pytest.raises(ValueError, match="zero vector"):
        solve_wahba(np.vstack([good, [[0, 0, 0]]]), np.vstack([good, [[1, 0, 0]]]))


def test_wahba_inputs_unchanged(rng):
    v_ref = _unit(rng, 5) * 2.0
    v_cam = v_ref.copy()
    w = np.ones(5)
    before = (v_cam.copy(), v_ref.copy(), w.copy())
    for method in WAHBA_METHODS:
        solve_wahba(v_cam, v_ref, w, method=method)
    for a, b in zip((v_cam, v_ref, w), before, strict=False):
        assert np.array_equal(a, b)


def test_angular_errors_precise_small_angles():
    a = np.array([[1.0, 0.0, 0.0]] * 3)
    b = np.array([[1.0, 1e-10, 0.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]])
    got = angular_errors_deg(a, b)
    assert got[0] == pytest.approx(np.degrees(1e-10), rel=1e-9)
    assert got[1] == pytest.approx(90.0)
    assert got[2] == pytest.approx(180.0)


# ----------------------------------------------------------------------------- equisolid


def test_equisolid_direction_matches_model(rng):
    cam = Equisolid(f=280.0, cx=401.2, cy=398.7)
    v = _unit(rng, 50)
    v[:, 2] = np.abs(v[:, 2])
    q = cam.project(v)
    got = equisolid_direction_from_pixel(q, cam.f, cam.cx, cam.cy)
    assert np.abs(got - v).max() < 1e-12
    assert np.abs(got - cam.unproject(q)).max() < 1e-12
    with pytest.raises(ValueError, match="beyond the equisolid limit"):
        equisolid_direction_from_pixel([[cam.cx + 2.1 * cam.f, cam.cy]], cam.f, cam.cx, cam.cy)


def test_equisolid_residuals_match_model(rng):
    cam = Equisolid(f=250.0, cx=399.0, cy=402.0)
    rvec = np.array([0.02, -0.03, 1.1])
    R = R_from_rvec(rvec)
    m = _unit(rng, 20)
    m[:, 2] = np.abs(m[:, 2])
    m = m @ R  # so that R m is in the upper hemisphere of the camera
    q = cam.project(m @ R.T)
    assert np.abs(equisolid_star_residuals([*rvec, 250.0, 399.0, 402.0], m, q)).max() < 1e-10
    r = equisolid_star_residuals([*rvec, 251.0, 399.0, 402.0], m, q)
    assert r.shape == (40,)
    # a focal error moves every predicted star radially outward by r(theta)/f: the
    # residuals (observed minus predicted) point inward
    rad = q - [399.0, 402.0]
    assert np.allclose(r.reshape(-1, 2), -rad / 250.0, atol=1e-9)


# ----------------------------------------------------------------------------- calibration


def _sky_case(rng, cam, n=60, noise=0.0, max_theta_deg=85.0):
    R = R_from_rvec([0.03, -0.02, rng.uniform(-np.pi, np.pi)])
    th = np.radians(rng.uniform(0.0, max_theta_deg, n))
    th = np.arccos(rng.uniform(np.cos(np.radians(max_theta_deg)), 1.0, n))
    ph = rng.uniform(-np.pi, np.pi, n)
    v_cam = np.column_stack([np.sin(th) * np.cos(ph), np.sin(th) * np.sin(ph), np.cos(th)])
    m = v_cam @ R  # reference directions: v_cam = R m
    q = cam.project(v_cam) + noise * rng.normal(size=(n, 2))
    return R, m, q


@pytest.mark.parametrize("cls", [Equisolid, Equidistant, Stereographic, Orthographic])
def test_star_posture_exact_recovery_without_prior(cls, rng):
    cam = cls(f=260.0, cx=402.5, cy=397.25)
    R, m, q = _sky_case(rng, cam, max_theta_deg=80.0)
    name = cls.__name__.lower()
    for image_size in (None, (800, 800)):
        res = calibrate_star_posture(m, q, model=name, image_size=image_size)
        assert rotation_angle_deg(res.R, R) < 1e-9
        assert res.f == pytest.approx(260.0, abs=1e-7)
        assert np.abs(res.center - [402.5, 397.25]).max() < 1e-7
        assert res.rms < 1e-7 and res.rms_deg < 1e-8
        assert isinstance(res.camera, cls)


def test_star_posture_noise_level_accuracy(rng):
    cam = Equisolid(f=282.0, cx=399.5, cy=400.5)
    sigma = 0.3
    errs_f, errs_rot = [], []
    for _ in range(8):
        R, m, q = _sky_case(rng, cam, n=80, noise=sigma)
        res = calibrate_star_posture(m, q, image_size=(800, 800))
        errs_f.append(res.f - 282.0)
        errs_rot.append(rotation_angle_deg(res.R, R))
        # residual RMS ~ sigma * sqrt((2N - 6) / 2N) per axis -> sqrt(2) sigma in the norm
        assert res.rms == pytest.approx(np.sqrt(2) * sigma * np.sqrt(1 - 6 / 160), rel=0.25)
    # parameter errors: a few sigma / sqrt(N) (in pixels, then over f for the angle)
    assert np.sqrt(np.mean(np.square(errs_f))) < 3 * sigma * 3 / np.sqrt(80)
    assert np.max(errs_rot) < np.degrees(5 * sigma / 282.0 / np.sqrt(80) * 3)


def test_star_posture_rotation_only_keeps_intrinsics(rng):
    cam = Equisolid(f=280.0, cx=400.0, cy=400.0)
    R, m, q = _sky_case(rng, cam)
    tentative = {"f": 270.0, "center": (404.0, 397.0)}
    res = calibrate_star_posture(m, q, fit=("rotation",), initial=tentative)
    assert res.f == 270.0 and np.array_equal(res.center, [404.0, 397.0])
    assert res.fit == ("rotation",)
    # wrong intrinsics leave radially growing errors a rotation cannot absorb
    assert res.mean_pixel_error > 1.0
    full = calibrate_star_posture(m, q, initial=tentative)
    assert full.rms < 1e-6
    # a model instance supplies the initial intrinsics too
    res2 = calibrate_star_posture(m, q, model=Equisolid(270.0, 404.0, 397.0), fit="rotation")
    res3 = calibrate_star_posture(
        m, q, model=Equisolid(270.0, 404.0, 397.0), fit="rotation", initial={"R": res.R}
    )
    assert res3.f == 270.0 and np.allclose(res3.R, res.R, atol=1e-10) and res3.converged
    assert np.allclose(res2.R, res.R, atol=1e-10)
    assert np.array_equal(res2.R, res2.R) and res2.f == 270.0


def test_star_posture_errors_consistent(rng):
    cam = Equisolid(f=280.0, cx=400.0, cy=400.0)
    R, m, q = _sky_case(rng, cam, noise=0.5)
    res = calibrate_star_posture(m, q, image_size=(800, 800))
    assert np.allclose(res.pixel_errors, np.hypot(*res.residuals.T))
    v_meas = res.camera.unproject(q)
    assert np.allclose(res.angular_errors_deg, angular_errors_deg(v_meas, m @ res.R.T))
    assert res.rms_deg == pytest.approx(np.sqrt(np.mean(res.angular_errors_deg**2)))
    # near the zenith 1 px ~ 1/f rad for the equisolid model
    assert np.median(res.angular_errors_deg) == pytest.approx(
        np.degrees(np.median(res.pixel_errors) / 280.0), rel=0.5
    )
    text = repr(res)
    assert "StarPostureResult(Equisolid" in text and len(text) < 200
    with pytest.raises(dataclasses.FrozenInstanceError):
        res.f = 1.0  # type: ignore[misc]


def test_star_posture_invalid_inputs(rng):
    cam = Equisolid(f=280.0, cx=400.0, cy=400.0)
    R, m, q = _sky_case(rng, cam, n=10)
    q0, m0 = q.copy(), m.copy()
    calibrate_star_posture(m, q)
    assert np.array_equal(q, q0) and np.array_equal(m, m0)
    with pytest.raises(DegenerateConfigurationError, match="residuals for 6 unknowns"):
        calibrate_star_posture(m[:2], q[:2])
    with pytest.raises(DegenerateConfigurationError, match="non-parallel"):
        calibrate_star_posture(
            np.tile(m[:1], (4, 1)),
            q[:4],
            fit=("rotation",),
            initial={"f": 280.0, "center": (400, 400)},
        )
    with pytest.raises(ValueError, match="same length"):
        calibrate_star_posture(m[:5], q)
    with pytest.raises(ValueError, match="subset"):
        calibrate_star_posture(m, q, fit=("rotation", "k1"))
    with pytest.raises(ValueError, match="unknown fisheye model"):
        calibrate_star_posture(m, q, model="fisheye")
    with pytest.raises(ValueError, match="unknown keys"):
        calibrate_star_posture(m, q, initial={"focal": 3.0})
    res = calibrate_star_posture(
        m, q, model=fisheye_model("equisolid", f=250.0, cx=390.0, cy=410.0)
    )
    assert res.rms < 1e-6


# ----------------------------------------------------------------------------- depth error


def _triangulate_height(b, alpha):
    """Height where B's ray (elevation alpha, from x = b towards A) meets A's vertical ray."""
    return b * np.tan(alpha)


def test_depth_error_reproduces_paper_table_iv():
    assert depth_error(100.0, 3.0, 0.84, kind="near") == pytest.approx(33.0, abs=0.5)
    assert depth_error(100.0, 3.0, 0.57, kind="near") == pytest.approx(25.0, abs=0.5)
    assert depth_error(100.0, 3.0, 0.84) == pytest.approx(
        1e4 / 3 * np.radians(0.84) * 1.0009, rel=1e-3
    )


def test_depth_error_geometry_and_limits():
    R, b = 100.0, 3.0
    alpha = np.arctan2(R, b)
    d = np.radians(0.3)
    assert depth_error(R, b, 0.3, kind="near") == pytest.approx(
        R - _triangulate_height(b, alpha - d)
    )
    assert depth_error(R, b, 0.3, kind="far") == pytest.approx(
        _triangulate_height(b, alpha + d) - R
    )
    # linear = derivative of the exact triangulation (finite difference)
    h = 1e-7
    deriv = (_triangulate_height(b, alpha + h) - _triangulate_height(b, alpha - h)) / (2 * h)
    assert depth_error(R, b, 1e-3) == pytest.approx(deriv * np.radians(1e-3), rel=1e-6)
    # small errors: the three agree; the far one blows up at the parallax angle
    for kind in ("near", "far"):
        assert depth_error(R, b, 1e-4, kind=kind) == pytest.approx(
            depth_error(R, b, 1e-4), rel=1e-3
        )
    parallax = np.degrees(np.arctan2(b, R))
    assert depth_error(R, b, parallax * 1.01, kind="far") == np.inf
    assert depth_error(R, b, 0.0) == 0.0
    # scales as R^2 / b
    assert depth_error(200.0, 3.0, 0.01) / depth_error(100.0, 3.0, 0.01) == pytest.approx(
        4.0, rel=1e-3
    )
    with pytest.raises(ValueError, match="kind"):
        depth_error(R, b, 0.1, kind="mid")
    with pytest.raises(ValueError, match="baseline"):
        depth_error(R, 0.0, 0.1)
