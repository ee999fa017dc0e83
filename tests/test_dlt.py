"""Tests of labkit.calib.dlt: DLT calibration from a non-planar rig and P -> K, R, t."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from labkit.calib.dlt import (
    DLTResult,
    calibrate_dlt,
    check_correspondences,
    decompose_projection,
    dlt_design_matrix,
    normalization_transform,
    project_with_P,
    reprojection_errors,
    rms_error,
    solve_homogeneous,
)
from labkit.errors import DegenerateConfigurationError

EPS = np.finfo(float).eps


def rig_points(heights=(0.0, 50.0, 100.0), cols=9, rows=6, square=30.0):
    g = np.array([[c * square, r * square, 0.0] for r in range(rows) for c in range(cols)])
    return np.vstack([g + [0.0, 0.0, h] for h in heights])


def look_at(center, target, up=(0.0, 0.0, 1.0)):
    """R_cam_world, t_cam_world of a camera at `center` looking at `target` (z forward, y down)."""
    c = np.asarray(center, float)
    z = np.asarray(target, float) - c
    z /= np.linalg.norm(z)
    x = np.cross(z, up)
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    R = np.vstack([x, y, z])
    return R, -R @ c


def scene(skew=0.0):
    K = np.array([[820.0, skew, 330.0], [0.0, 800.0, 235.0], [0.0, 0.0, 1.0]])
    X = rig_points()
    R, t = look_at([120.0, -350.0, 600.0], [120.0, 75.0, 50.0])
    p = X @ R.T + t
    q = p[:, :2] / p[:, 2:] @ K[:2, :2].T + K[:2, 2]
    return K, R, t, X, q


def P_of(K, R, t):
    return K @ np.hstack([R, t[:, None]])


# ------------------------------------------------------------------------ building blocks
def test_design_matrix_rows_and_null_vector():
    K, R, t, X, q = scene()
    A = dlt_design_matrix(X, q)
    assert A.shape == (2 * len(X), 12)
    np.testing.assert_array_equal(A[0, :4], [*X[0], 1.0])
    np.testing.assert_array_equal(A[1, 4:8], [*X[0], 1.0])
    np.testing.assert_allclose(A[0, 8:], -q[0, 0] * np.r_[X[0], 1.0])
    P = P_of(K, R, t)
    assert np.linalg.norm(A @ P.ravel()) <= 1e-12 * np.linalg.norm(A) * np.linalg.norm(P)


def test_normalization_transform_properties(rng):
    for d in (2, 3):
        x = rng.normal(size=(40, d)) * [5.0, 300.0, 1.0][:d] + 1000.0
        T = normalization_transform(x)
        xh = np.hstack([x, np.ones((40, 1))]) @ T.T
        y = xh[:, :d]
        np.testing.assert_allclose(y.mean(axis=0), 0.0, atol=1e-12)
        assert np.mean(np.linalg.norm(y, axis=1)) == pytest.approx(np.sqrt(d), rel=1e-13)
        np.testing.assert_allclose(xh[:, d], 1.0)


def test_normalization_transform_rejects_coincident():
    with pytest.raises(DegenerateConfigurationError, match="coincide"):
        normalization_transform([[1.0, 2.0]] * 4)


def test_solve_homogeneous_unit_null_vector(rng):
    A = rng.normal(size=(20, 6))
    x_true = rng.normal(size=6)
    x_true /= np.linalg.norm(x_true)
    A -= np.outer(A @ x_true, x_true)  # make x_true the exact null vector
    x = solve_homogeneous(A)
    assert np.linalg.norm(x) == pytest.approx(1.0, abs=1e-15)
    assert abs(abs(x @ x_true) - 1.0) < 1e-14
    assert np.max(np.abs(x)) == np.max(x)  # sign convention: largest entry positive


def test_project_and_reprojection_errors():
    K, R, t, X, q = scene()
    P = P_of(K, R, t)
    np.testing.assert_allclose(project_with_P(P, X), q, rtol=0, atol=1e-10)
    e = reprojection_errors(P, X, q + [0.3, -0.4])  # observed minus predicted
    np.testing.assert_allclose(e, np.tile([0.3, -0.4], (len(X), 1)), atol=1e-10)
    assert rms_error(e) == pytest.approx(0.5, rel=1e-10)


# -------------------------------------------------------------------------- decomposition
@pytest.mark.parametrize("scale", [1.0, -1.0, 1e-4, -3e5])
def test_decompose_projection_recovers_KRt_for_any_scale_and_sign(scale, rng):
    for _ in range(5):
        K = np.array(
            [
                [rng.uniform(300, 2000), rng.uniform(-5, 5), rng.uniform(0, 700)],
                [0.0, rng.uniform(300, 2000), rng.uniform(0, 500)],
                [0, 0, 1.0],
            ]
        )
        R = Rotation.random(random_state=rng).as_matrix()
        t = rng.normal(size=3) * 100
        K2, R2, t2 = decompose_projection(scale * P_of(K, R, t))
        np.testing.assert_allclose(K2, K, rtol=1e-11, atol=1e-9)
        np.testing.assert_allclose(R2, R, atol=1e-12)
        np.testing.assert_allclose(t2, t, rtol=1e-10, atol=1e-9)
        assert np.linalg.det(R2) == pytest.approx(1.0, abs=1e-12)
        assert K2[0, 0] > 0 and K2[1, 1] > 0 and K2[2, 2] == 1.0


def test_decompose_projection_singular_raises():
    P = np.zeros((3, 4))
    P[0, 0] = P[1, 1] = 1.0
    P[2, 3] = 1.0  # affine camera: left block singular
    with pytest.raises(DegenerateConfigurationError, match="camera at infinity"):
        decompose_projection(P)


def test_decompose_does_not_mutate_input():
    K, R, t, X, q = scene()
    P = -P_of(K, R, t)
    P0 = P.copy()
    decompose_projection(P)
    np.testing.assert_array_equal(P, P0)


# -------------------------------------------------------------------------- calibrate_dlt
@pytest.mark.parametrize("normalize", [True, False])
@pytest.mark.parametrize("skew", [0.0, 2.5])
def test_exact_recovery_noise_free(normalize, skew):
    K, R, t, X, q = scene(skew)
    res = calibrate_dlt(X, q, normalize=normalize)
    assert isinstance(res, DLTResult)
    # normalised: machine precision; raw: the condition number costs digits (still tight)
    tol = 1e-12 if normalize else 1e-8
    np.testing.assert_allclose(res.K, K, rtol=tol, atol=tol * 1000)
    np.testing.assert_allclose(res.R, R, atol=tol)
    np.testing.assert_allclose(res.t, t, rtol=tol, atol=tol * 1000)
    assert res.rms < (1e-9 if normalize else 1e-5)
    assert np.linalg.norm(res.P) == pytest.approx(1.0, abs=1e-14)
    depth = np.hstack([X, np.ones((len(X), 1))]) @ res.P[2]
    assert np.all(depth > 0)
    np.testing.assert_allclose(res.camera_center, [120.0, -350.0, 600.0], rtol=1e-6)
    assert res.residuals.shape == (len(X), 2)


def test_normalization_improves_condition_number():
    K, R, t, X, q = scene()
    with_n = calibrate_dlt(X, q, normalize=True)
    without = calibrate_dlt(X, q, normalize=False)
    assert with_n.condition_number < 1e3
    assert without.condition_number > 1e3 * with_n.condition_number


def test_invariant_to_point_order(rng):
    K, R, t, X, q = scene()
    q = q + rng.normal(scale=0.5, size=q.shape)
    perm = rng.permutation(len(X))
    a = calibrate_dlt(X, q)
    b = calibrate_dlt(X[perm], q[perm])
    np.testing.assert_allclose(a.P, b.P, rtol=1e-9, atol=1e-12)


def test_noisy_tolerance_from_noise_level(rng):
    """Focal length error ~ sigma / sqrt(N) scaled by the geometry; check against MC spread."""
    K, R, t, X, q = scene()
    sigma = 0.5
    fx = []
    for _ in range(40):
        res = calibrate_dlt(X, q + rng.normal(scale=sigma, size=q.shape))
        fx.append(res.K[0, 0])
        # RMS per point of 2-D noise is sigma*sqrt(2), reduced by the 11 fitted dof
        expected_rms = sigma * np.sqrt(2 * (2 * len(X) - 11) / (2 * len(X)))
        assert res.rms == pytest.approx(expected_rms, rel=0.25)
    fx = np.array(fx)
    # unbiased to within 4 standard errors of the mean
    assert abs(fx.mean() - K[0, 0]) < 4 * fx.std(ddof=1) / np.sqrt(len(fx)) + 1e-6
    # the spread scales with sigma: a fraction of a percent at 0.5 px
    assert fx.std(ddof=1) < 0.01 * K[0, 0]


def test_does_not_mutate_inputs():
    K, R, t, X, q = scene()
    X0, q0 = X.copy(), q.copy()
    calibrate_dlt(X, q)
    np.testing.assert_array_equal(X, X0)
    np.testing.assert_array_equal(q, q0)


def test_accepts_lists_and_repr_compact():
    K, R, t, X, q = scene()
    res = calibrate_dlt(X.tolist(), q.tolist())
    r = repr(res)
    assert r.startswith("DLTResult(fx=820.000") and len(r) < 200 and "\n" not in r


# ---------------------------------------------------------------------------- degeneracy
def test_coplanar_points_raise():
    K, R, t, X, q = scene()
    planar = X[X[:, 2] == 0]
    with pytest.raises(
        DegenerateConfigurationError, match="coplanar.*non-planar rig.*Zhang.*lab 02"
    ):
        calibrate_dlt(planar, q[: len(planar)])


def test_tilted_coplanar_points_raise():
    K, R, t, X, q = scene()
    planar = X[X[:, 2] == 0] @ Rotation.from_rotvec([0.3, -0.2, 0.1]).as_matrix().T + 7.0
    with pytest.raises(DegenerateConfigurationError, match="coplanar"):
        calibrate_dlt(planar, q[: len(planar)])


def test_too_few_points_raise():
    K, R, t, X, q = scene()
    idx = [0, 10, 60, 70, 115, 130]
    calibrate_dlt(X[idx], q[idx])  # six general points are enough
    with pytest.raises(DegenerateConfigurationError, match="at least 6"):
        calibrate_dlt(X[idx[:5]], q[idx[:5]])


def test_collinear_points_raise():
    X = np.column_stack([np.arange(10.0), 2 * np.arange(10.0), 3 * np.arange(10.0)])
    q = np.column_stack([np.arange(10.0), np.arange(10.0) ** 2])
    with pytest.raises(DegenerateConfigurationError, match="collinear"):
        calibrate_dlt(X, q)


def test_collinear_image_points_raise():
    K, R, t, X, q = scene()
    q_line = np.column_stack([q[:, 0], np.full(len(q), 100.0)])
    with pytest.raises(DegenerateConfigurationError, match="image points are collinear"):
        calibrate_dlt(X, q_line)


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_nan_inf_raise(bad):
    K, R, t, X, q = scene()
    q = q.copy()
    q[7, 1] = bad
    with pytest.raises(DegenerateConfigurationError, match="NaN or inf.*row 7"):
        calibrate_dlt(X, q)
    X = X.copy()
    X[3, 0] = bad
    with pytest.raises(DegenerateConfigurationError, match="points_3d.*NaN or inf.*row 3"):
        calibrate_dlt(X, scene()[4])


def test_mismatched_counts_raise():
    K, R, t, X, q = scene()
    with pytest.raises(DegenerateConfigurationError, match="162 3-D points but 161 pixels"):
        calibrate_dlt(X, q[:-1])


def test_wrong_shapes_raise_valueerror():
    K, R, t, X, q = scene()
    with pytest.raises(ValueError, match=r"expected `points_2d` with shape \(N, 2\)"):
        calibrate_dlt(X, q.T)
    with pytest.raises(TypeError, match="numeric"):
        calibrate_dlt("abc", q)


def test_check_correspondences_returns_copies():
    K, R, t, X, q = scene()
    X2, q2 = check_correspondences(X, q)
    assert X2 is not X and not np.shares_memory(X2, X)


@pytest.mark.opencv
def test_agrees_with_opencv_decomposition():
    cv2 = pytest.importorskip("cv2")
    K, R, t, X, q = scene(skew=1.5)
    res = calibrate_dlt(X, q)
    Kc, Rc, c_h = cv2.decomposeProjectionMatrix(res.P)[:3]
    Kc = Kc / Kc[2, 2]
    np.testing.assert_allclose(res.K, Kc, rtol=1e-9, atol=1e-8)
    np.testing.assert_allclose(res.R, Rc, atol=1e-10)
    c = (c_h[:3] / c_h[3]).ravel()
    np.testing.assert_allclose(res.camera_center, c, rtol=1e-9)


# ------------------------------------------------------------------ lab 01 spec and widget
def test_lab01_references_pass_their_own_cases():
    from labkit.exercises.lab01 import LAB

    assert len(LAB.exercises) >= 6 and LAB.notebook == "01_least_squares_calibration.ipynb"
    rng = np.random.default_rng(3)
    for ex in LAB.exercises:
        cases = list(ex.public_cases()) + list(ex.hidden_cases(rng))
        assert len(ex.public_cases()) >= 1 and len(ex.hidden_cases(rng)) >= 1, ex.name
        for case in cases:
            out = ex.reference(*case.args, **dict(case.kwargs))
            assert ex.judge(out, out, case).passed, ex.name


def test_lab01_wrong_answers_fail():
    from labkit.exercises.lab01 import LAB

    solve = LAB.exercise("solve_dlt")
    case = solve.public_cases()[1]
    q = solve.reference(*case.args)
    assert solve.judge(-3.0 * q, q, case).passed  # scale and sign are free
    assert not solve.judge(q + 1e-3, q, case).passed
    loop = LAB.exercise("glsdc_loop")
    case = loop.public_cases()[1]
    x = loop.reference(*case.args, **dict(case.kwargs))
    assert not loop.judge(case.args[2], x, case).passed  # the DLT start is not the optimum
    assert "fx" in loop.judge(x * (1 + 1e-4), x, case).message


def test_lab01_scene_is_inside_both_images():
    from labkit.exercises.lab01.scene import make_scene

    for cam in ("left", "right"):
        X, q, x = make_scene(cam)
        assert X.shape == (264, 3)
        assert q.min() >= 0 and q[:, 0].max() < 640 and q[:, 1].max() < 480
    a = make_scene("left", noise_px=0.5, rng=1)[1]
    b = make_scene("left", noise_px=0.5, rng=1)[1]
    np.testing.assert_array_equal(a, b)
    with pytest.raises(ValueError, match="rng"):
        make_scene("left", noise_px=0.5)


def test_dlt_noise_widget_builds_and_updates():
    pytest.importorskip("ipywidgets")
    import matplotlib

    matplotlib.use("Agg")
    from labkit.widgets import MAIN_WIDGET_CLASS
    from labkit.widgets.dlt_noise import dlt_noise_explorer

    box = dlt_noise_explorer(trials=2, offset_mm=0)
    assert MAIN_WIDGET_CLASS in box._dom_classes
    assert "normalised" in box.readout.value and "3.9" in box.readout.value
    box.normalize.value = False
    assert "raw" in box.readout.value and "e+05" in box.readout.value
    box.offset.value = 2000
    assert "e+07" in box.readout.value
    box.reset.click()  # the explorer's own start: normalised, origin 0 mm here
    assert box.normalize.value and box.offset.value == 0 and "3.9" in box.readout.value
