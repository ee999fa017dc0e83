"""Tests of labkit.calib.glsdc (generic GLSDC) and labkit.calib.refine (camera refinement)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import least_squares

from labkit.calib.dlt import calibrate_dlt
from labkit.calib.glsdc import (
    GLSDCResult,
    covariance_from_jacobian,
    glsdc,
    glsdc_step,
    numerical_jacobian,
    parameter_std,
)
from labkit.calib.refine import (
    PARAM_NAMES,
    jacobian_from_params,
    params_from_camera,
    params_from_dlt,
    pixels_from_params,
    refine_camera,
    refine_params,
    split_params,
)
from labkit.errors import DegenerateConfigurationError


# ------------------------------------------------------------------------------ helpers
def rig_points(heights=(0.0, 50.0, 100.0), cols=9, rows=6, square=30.0):
    g = np.array([[c * square, r * square, 0.0] for r in range(rows) for c in range(cols)])
    return np.vstack([g + [0.0, 0.0, h] for h in heights])


def look_at(center, target, up=(0.0, 0.0, 1.0)):
    c = np.asarray(center, float)
    z = np.asarray(target, float) - c
    z /= np.linalg.norm(z)
    x = np.cross(z, up)
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    R = np.vstack([x, y, z])
    return R, -R @ c


def true_params(dist=(-0.25, 0.08, 0.0012, -0.0008, 0.0)):
    K = np.array([[820.0, 0.0, 330.0], [0.0, 800.0, 235.0], [0.0, 0.0, 1.0]])
    R, t = look_at([120.0, -150.0, 380.0], [120.0, 75.0, 50.0])
    return params_from_camera(K, dist, R, t)


def exp_problem():
    t = np.linspace(0.0, 2.0, 15)
    y = 3.0 * np.exp(-0.7 * t) + 0.5

    def r(x):  # observed minus predicted
        return y - (x[0] * np.exp(x[1] * t) + x[2])

    def J(x):
        e = np.exp(x[1] * t)
        return np.column_stack([e, x[0] * t * e, np.ones_like(t)])

    return t, y, r, J


# --------------------------------------------------------------------------- generic GLSDC
def test_glsdc_step_matches_normal_equations(rng):
    H = rng.normal(size=(30, 4))
    dy = rng.normal(size=30)
    w = rng.uniform(0.5, 2.0, size=30)
    W = np.diag(w)
    expected = np.linalg.solve(H.T @ W @ H, H.T @ W @ dy)
    np.testing.assert_allclose(glsdc_step(H, dy, w), expected, rtol=1e-12)
    np.testing.assert_allclose(glsdc_step(H, dy, W), expected, rtol=1e-12)
    np.testing.assert_allclose(glsdc_step(H, dy), np.linalg.lstsq(H, dy, rcond=None)[0], rtol=1e-12)


def test_glsdc_step_full_weight_matrix(rng):
    H = rng.normal(size=(12, 3))
    dy = rng.normal(size=12)
    B = rng.normal(size=(12, 12))
    W = B @ B.T + 12 * np.eye(12)
    expected = np.linalg.solve(H.T @ W @ H, H.T @ W @ dy)
    np.testing.assert_allclose(glsdc_step(H, dy, W), expected, rtol=1e-11)


def test_glsdc_step_badly_scaled_columns_stay_accurate(rng):
    H = rng.normal(size=(40, 3)) * [1e6, 1.0, 1e-5]
    x = np.array([1e-6, 2.0, 3e5])
    np.testing.assert_allclose(glsdc_step(H, H @ x), x, rtol=1e-9)


def test_glsdc_step_singular_raises(rng):
    H = rng.normal(size=(10, 2))
    H = np.column_stack([H, H[:, 0] + H[:, 1]])
    with pytest.raises(DegenerateConfigurationError, match="singular"):
        glsdc_step(H, rng.normal(size=10))
    with pytest.raises(DegenerateConfigurationError, match="Jacobian column is zero"):
        glsdc_step(np.column_stack([H[:, :2], np.zeros(10)]), rng.normal(size=10))


def test_glsdc_weights_validation(rng):
    H = rng.normal(size=(5, 2))
    with pytest.raises(ValueError, match=r"shape \(5,\)"):
        glsdc_step(H, np.ones(5), np.ones(4))
    with pytest.raises(ValueError, match="positive definite"):
        glsdc_step(H, np.ones(5), -np.eye(5))
    with pytest.raises(ValueError, match=">= 0"):
        glsdc_step(H, np.ones(5), -np.ones(5))


def test_glsdc_noise_free_exact_and_history():
    t, y, r, J = exp_problem()
    res = glsdc(r, [1.0, -0.1, 0.0], jacobian=J)
    assert isinstance(res, GLSDCResult)
    assert res.converged
    np.testing.assert_allclose(res.x, [3.0, -0.7, 0.5], rtol=1e-12)
    assert res.cost < 1e-24
    assert res.history[0].iteration == 0 and len(res.history) == res.iterations + 1
    costs = [h.cost for h in res.history]
    assert all(b <= a * (1 + 1e-12) for a, b in zip(costs[:-1], costs[1:], strict=True))  # monotone
    assert "GLSDCResult(" in repr(res) and len(repr(res)) < 200


def test_glsdc_finite_difference_jacobian_default():
    t, y, r, J = exp_problem()
    a = glsdc(r, [1.0, -0.1, 0.0], jacobian=J)
    b = glsdc(r, [1.0, -0.1, 0.0])
    np.testing.assert_allclose(a.x, b.x, rtol=1e-10)


def test_glsdc_linear_model_is_one_step_and_covariance_formula(rng):
    A = rng.normal(size=(50, 3))
    x_true = np.array([1.0, -2.0, 0.5])
    sigma = 0.1
    y = A @ x_true + rng.normal(scale=sigma, size=50)
    res = glsdc(lambda x: y - A @ x, np.zeros(3), jacobian=lambda x: A)
    x_ls = np.linalg.lstsq(A, y, rcond=None)[0]
    np.testing.assert_allclose(res.x, x_ls, rtol=1e-12)
    assert res.iterations <= 2
    r = y - A @ x_ls
    s2 = r @ r / (50 - 3)
    np.testing.assert_allclose(res.residuals, r, atol=1e-12)  # observed minus predicted
    np.testing.assert_allclose(res.covariance, s2 * np.linalg.inv(A.T @ A), rtol=1e-10)
    assert res.sigma2 == pytest.approx(s2, rel=1e-12)
    np.testing.assert_allclose(res.std, np.sqrt(np.diag(res.covariance)))
    # absolute weights: covariance (A^T W A)^-1 with W = 1/sigma^2
    w = np.full(50, 1 / sigma**2)
    res_abs = glsdc(
        lambda x: y - A @ x, np.zeros(3), jacobian=lambda x: A, weights=w, absolute_sigma=True
    )
    np.testing.assert_allclose(res_abs.covariance, sigma**2 * np.linalg.inv(A.T @ A), rtol=1e-10)
    assert res_abs.sigma2 == 1.0


def test_glsdc_weights_change_estimate_as_weighted_ls(rng):
    A = rng.normal(size=(20, 2))
    y = rng.normal(size=20)
    w = rng.uniform(0.1, 10, size=20)
    res = glsdc(lambda x: y - A @ x, np.zeros(2), jacobian=lambda x: A, weights=w)
    expected = np.linalg.solve(A.T @ (w[:, None] * A), A.T @ (w * y))
    np.testing.assert_allclose(res.x, expected, rtol=1e-11)


def test_glsdc_not_converged_flag():
    t, y, r, J = exp_problem()
    res = glsdc(r, [1.0, -0.1, 0.0], jacobian=J, max_iter=1)
    assert not res.converged and res.iterations == 1 and "max_iter" in res.message


def test_glsdc_agrees_with_scipy_on_noisy_data(rng):
    t, y, r, J = exp_problem()
    y_noisy = y + rng.normal(scale=0.05, size=y.shape)

    def rn(x):  # observed (noisy) minus predicted
        return r(x) - y + y_noisy

    res = glsdc(rn, [1.0, -0.1, 0.0], jacobian=J, tol=1e-14)
    ref = least_squares(  # scipy takes predicted minus observed
        lambda x: -rn(x), [1.0, -0.1, 0.0], jac=J, method="lm", xtol=1e-15, ftol=1e-15, gtol=1e-15
    )
    np.testing.assert_allclose(res.x, ref.x, rtol=1e-8)


def test_covariance_and_std_helpers(rng):
    H = rng.normal(size=(25, 3))
    r = rng.normal(size=25)
    cov, s2 = covariance_from_jacobian(H, residuals=r)
    assert s2 == pytest.approx(r @ r / 22)
    np.testing.assert_allclose(cov, s2 * np.linalg.inv(H.T @ H), rtol=1e-10)
    np.testing.assert_allclose(parameter_std(H, r), np.sqrt(np.diag(cov)), rtol=1e-12)
    with pytest.raises(ValueError, match="residuals"):
        covariance_from_jacobian(H)
    with pytest.raises(DegenerateConfigurationError, match="no redundancy"):
        covariance_from_jacobian(H[:3], residuals=r[:3])


def test_numerical_jacobian_matches_analytic():
    t, y, r, J = exp_problem()
    x = np.array([2.0, -0.4, 0.1])
    np.testing.assert_allclose(numerical_jacobian(r, x), -J(x), rtol=1e-8, atol=1e-9)


def test_glsdc_input_validation():
    with pytest.raises(ValueError, match="x0"):
        glsdc(lambda x: x, [np.nan])
    with pytest.raises(ValueError, match="max_iter"):
        glsdc(lambda x: x, [1.0], max_iter=0)
    with pytest.raises(DegenerateConfigurationError, match="cannot determine"):
        glsdc(lambda x: x[:1], [1.0, 2.0])


# -------------------------------------------------------------------- camera refinement
def test_split_and_pack_round_trip():
    x = true_params()
    K, d, R, t = split_params(x)
    np.testing.assert_allclose(params_from_camera(K, d, R, t), x, rtol=1e-14, atol=1e-14)
    with pytest.raises(ValueError, match=r"expected `K` with shape \(3, 3\), got \(2, 2\)"):
        params_from_camera(np.eye(2), d, R, t)
    with pytest.raises(ValueError, match=r"expected `R` with shape \(3, 3\), got \(4,\)"):
        params_from_camera(K, d, np.ones(4), t)


def test_pixels_agree_with_labkit_models():
    models = pytest.importorskip("labkit.models")
    x = true_params()
    X = rig_points()
    K, d, R, t = split_params(x)
    cam = models.PinholeCamera.from_K(K, dist_coeffs=d)
    np.testing.assert_allclose(
        pixels_from_params(x, X), cam.project(X @ R.T + t), rtol=0, atol=1e-9
    )
    # intrinsic Jacobian columns agree with the shared model's params_jacobian
    J = jacobian_from_params(x, X).reshape(-1, 2, 16)
    Jm = cam.params_jacobian(X @ R.T + t)
    np.testing.assert_allclose(J[:, :, :10], Jm, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("rvec", [None, [1e-9, 0.0, 0.0], [0.0, 0.0, 0.0], [2.5, -1.0, 0.3]])
def test_analytic_jacobian_matches_finite_differences(rvec):
    x = true_params()
    x[4] = 1.7  # skew, so its column and the skew path of the chain rule are exercised
    x[9] = 0.02
    X = rig_points()
    if rvec is not None:
        x[10:13] = rvec
        K, d, R, t = split_params(x)
        x[13:16] = -R @ X.mean(axis=0) + [0.0, 0.0, 900.0]  # keep all points in front
    J = jacobian_from_params(x, X)
    steps = np.array([1e-3] * 5 + [1e-2] * 5 + [1e-7] * 3 + [1e-4] * 3)  # pixels are linear in k, p
    for j in range(16):
        xp, xm = x.copy(), x.copy()
        xp[j] += steps[j]
        xm[j] -= steps[j]
        fd = (pixels_from_params(xp, X) - pixels_from_params(xm, X)).ravel() / (2 * steps[j])
        scale = np.max(np.abs(J[:, j])) + 1e-300
        assert np.max(np.abs(J[:, j] - fd)) <= 1e-6 * scale, PARAM_NAMES[j]


def test_refine_camera_exact_recovery_with_distortion():
    x_true = true_params()
    X = rig_points()
    q = pixels_from_params(x_true, X)
    dlt = calibrate_dlt(X, q)
    assert dlt.rms > 1.0  # the linear model cannot absorb the distortion...
    res = refine_camera(X, q, initial=dlt)
    assert res.fit.converged
    assert res.rms < 1e-9  # ...GLSDC can
    np.testing.assert_allclose(res.x, x_true, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(res.initial, params_from_dlt(dlt))
    assert set(res.std) == set(PARAM_NAMES)
    assert "CameraRefinement(" in repr(res) and len(repr(res)) < 250


def test_refine_camera_subset_keeps_fixed_values():
    x_true = true_params(dist=(-0.2, 0.0, 0.0, 0.0, 0.0))
    X = rig_points()
    q = pixels_from_params(x_true, X)
    free = [n for n in PARAM_NAMES if n not in ("skew", "k3", "p1", "p2", "k2")]
    res = refine_camera(X, q, free=free)
    assert res.param_names == tuple(free)
    assert res.x[PARAM_NAMES.index("skew")] == params_from_dlt(calibrate_dlt(X, q))[4]
    assert res.x[PARAM_NAMES.index("k2")] == 0.0
    assert res.rms < 0.05  # skew held at the DLT's small value
    with pytest.raises(ValueError, match="unknown parameter"):
        refine_camera(X, q, free=["focal"])


def test_refine_agrees_with_scipy_least_squares(rng):
    x_true = true_params()
    X = rig_points()
    q = pixels_from_params(x_true, X) + rng.normal(scale=0.5, size=(len(X), 2))
    res = refine_camera(X, q)
    x0 = res.initial

    def fun(x):
        return pixels_from_params(x, X).ravel() - q.ravel()

    ref = least_squares(
        fun,
        x0,
        jac=lambda x: jacobian_from_params(x, X),
        method="lm",
        x_scale="jac",
        xtol=1e-15,
        ftol=1e-15,
        gtol=1e-15,
    )
    # scipy's LM stops where its own criteria say; finish its descent with plain Gauss-Newton
    # steps (numpy lstsq, not our solver) so both sides are compared at the minimum itself,
    # not at wherever scipy happened to stop
    x_ref = ref.x.copy()
    for _ in range(3):
        x_ref += np.linalg.lstsq(jacobian_from_params(x_ref, X), -fun(x_ref), rcond=None)[0]
    # 1e-8 relative; parameters near zero (p1, p2, rvec) to 1e-7 of their own sigma
    big = np.abs(x_ref) > 100 * res.fit.std
    np.testing.assert_allclose(res.x[big], x_ref[big], rtol=1e-8, atol=0)
    assert np.all(np.abs(res.x - x_ref) <= 1e-8 * np.abs(x_ref) + 1e-7 * res.fit.std)
    assert np.all(np.abs(ref.x - x_ref) <= 1e-6 * res.fit.std)  # scipy was nearly there
    assert res.fit.cost == pytest.approx(2 * ref.cost, rel=1e-13)
    # at the optimum the gradient vanishes
    J = jacobian_from_params(res.x, X)
    g = J.T @ fun(res.x)
    assert np.max(np.abs(g) / (np.linalg.norm(J, axis=0) * np.linalg.norm(fun(res.x)))) < 1e-9


def test_refine_noisy_std_is_consistent_with_noise(rng):
    """Errors in fx over a few trials fall within a few predicted sigmas; sigma2 ~ noise^2."""
    x_true = true_params()
    X = rig_points()
    q0 = pixels_from_params(x_true, X)
    sigma = 0.3
    z = []
    for _ in range(10):
        q = q0 + rng.normal(scale=sigma, size=q0.shape)
        res = refine_camera(X, q)
        z.append((res.x[0] - x_true[0]) / res.std["fx"])
        assert res.fit.sigma2 == pytest.approx(sigma**2, rel=0.35)
    assert np.max(np.abs(z)) < 4.5


def test_refine_sigma_px_gives_absolute_covariance(rng):
    x_true = true_params()
    X = rig_points()
    q = pixels_from_params(x_true, X) + rng.normal(scale=0.5, size=(len(X), 2))
    a = refine_camera(X, q)
    b = refine_camera(X, q, sigma_px=0.5)
    np.testing.assert_allclose(a.x, b.x, rtol=1e-10)
    ratio = b.std["fx"] / a.std["fx"]
    assert ratio == pytest.approx(0.5 / np.sqrt(a.fit.sigma2), rel=1e-8)


@pytest.mark.slow
def test_predicted_std_matches_monte_carlo(rng):
    x_true = true_params()
    X = rig_points()
    q0 = pixels_from_params(x_true, X)
    sigma = 0.5
    xs = []
    for _ in range(200):
        xs.append(refine_camera(X, q0 + rng.normal(scale=sigma, size=q0.shape)).x)
    emp = np.std(xs, axis=0, ddof=1)
    pred = refine_camera(X, q0, sigma_px=sigma).fit.std
    # 200 trials: the sample std is within ~ +-15 % (3 sigma of 1/sqrt(2 n))
    np.testing.assert_allclose(emp / pred, 1.0, atol=0.16)


def test_refine_degenerate_inputs():
    x_true = true_params()
    X = rig_points()
    q = pixels_from_params(x_true, X)
    with pytest.raises(DegenerateConfigurationError, match="coplanar"):
        refine_camera(X[:54], q[:54])
    with pytest.raises(DegenerateConfigurationError, match="equations for 16 free"):
        refine_camera(
            X[[0, 8, 60, 70, 115, 130, 161, 100]],
            q[[0, 8, 60, 70, 115, 130, 161, 100]],
            initial=x_true,
        )
    with pytest.raises(ValueError, match="behind the camera"):
        pixels_from_params(x_true * np.r_[np.ones(13), -1, -1, -1], X)


def test_refine_params_returns_free_only():
    x_true = true_params()
    X = rig_points()
    q = pixels_from_params(x_true, X)
    x0 = params_from_dlt(calibrate_dlt(X, q))
    fit = refine_params(X, q, x0, free=["fx", "fy", "cx", "cy", "k1", "k2"])
    assert fit.x.shape == (6,)


@pytest.mark.opencv
def test_agrees_with_opencv_calibrate_camera_intrinsic_guess(rng):
    cv2 = pytest.importorskip("cv2")
    x_true = true_params(dist=(-0.25, 0.08, 0.0012, -0.0008, 0.01))
    X = rig_points()
    q = pixels_from_params(x_true, X) + rng.normal(scale=0.3, size=(len(X), 2))
    dlt = calibrate_dlt(X, q)
    free = [n for n in PARAM_NAMES if n != "skew"]
    x0 = params_from_dlt(dlt)
    x0[4] = 0.0
    res = refine_camera(X, q, initial=x0, free=free)
    K0 = dlt.K.copy()
    K0[0, 1] = 0.0
    rms, K, d, rv, tv = cv2.calibrateCamera(
        [X.astype(np.float32)],
        [q.reshape(-1, 1, 2).astype(np.float32)],
        (640, 480),
        K0,
        np.zeros(5),
        flags=cv2.CALIB_USE_INTRINSIC_GUESS,
        criteria=(cv2.TERM_CRITERIA_COUNT + cv2.TERM_CRITERIA_EPS, 200, 1e-15),
    )
    # OpenCV works in float32 corners: agree to float32-level relative precision
    np.testing.assert_allclose(
        res.K[[0, 1, 0, 1], [0, 1, 2, 2]], K[[0, 1, 0, 1], [0, 1, 2, 2]], rtol=2e-5
    )
    np.testing.assert_allclose(res.dist_coeffs, d.ravel()[:5], rtol=2e-3, atol=2e-5)
    assert res.rms == pytest.approx(rms, rel=1e-4)


def test_refine_camera_fixed_parameters():
    x_true = true_params()
    X = rig_points()
    q = pixels_from_params(x_true, X)
    res = refine_camera(X, q, fixed={"skew": 0.0, "k3": 0.0})
    assert len(res.param_names) == 14
    assert "skew" not in res.param_names and "k3" not in res.param_names
    assert res.x[4] == 0.0 and res.x[9] == 0.0
    np.testing.assert_allclose(res.x, x_true, rtol=1e-9, atol=1e-9)
    with pytest.raises(ValueError, match="both free and fixed"):
        refine_camera(X, q, free=["fx", "skew"], fixed={"skew": 0.0})
    with pytest.raises(ValueError, match="unknown parameter"):
        refine_camera(X, q, fixed={"focal": 1.0})
