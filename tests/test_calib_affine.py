"""labkit.calib.affine: least-squares and RANSAC affine registration."""

import cv2
import numpy as np
import pytest

from labkit.calib.affine import (
    AFFINE_PARAM_NAMES,
    affine_from_params,
    apply_affine,
    compose_affines,
    fit_affine,
    invert_affine,
    minimal_samples,
    ransac_affine,
)
from labkit.errors import DegenerateConfigurationError

A_TRUE = np.array([[1.03, 0.04, 612.5], [-0.02, 0.97, -6.25]])


def _matches(rng, n=60, noise=0.0, outliers=0):
    src = rng.uniform([0, -150], [400, 150], (n, 2))
    dst = apply_affine(A_TRUE, src) + noise * rng.normal(size=(n, 2))
    bad = rng.choice(n, size=outliers, replace=False)
    dst[bad] += rng.choice([-1, 1], (outliers, 2)) * rng.uniform(30, 120, (outliers, 2))
    return src, dst, bad


def test_noise_free_recovery_to_machine_precision(rng):
    src, dst, _ = _matches(rng)
    fit = fit_affine(src, dst)
    np.testing.assert_allclose(fit.A, A_TRUE, rtol=0, atol=1e-9)
    assert fit.rms < 1e-9 and fit.n_inliers == 60
    np.testing.assert_allclose(fit.residuals, dst - apply_affine(fit.A, src))  # O - C
    assert fit.param_names == AFFINE_PARAM_NAMES and fit.camera is None and fit.poses == ()
    np.testing.assert_array_equal(fit.params, fit.A.ravel())
    exact = fit_affine(src[:3], dst[:3])  # the minimal set
    np.testing.assert_allclose(exact.A, A_TRUE, atol=1e-9)
    assert np.all(np.isnan(exact.covariance))  # no degrees of freedom left


def test_least_squares_optimality_by_perturbation(rng):
    src, dst, _ = _matches(rng, noise=0.7)
    fit = fit_affine(src, dst)
    cost = (fit.residuals**2).sum()
    for i in range(6):
        for step in (-1e-4, 1e-4):
            p = fit.params.copy()
            p[i] += step * (100.0 if i in (2, 5) else 1.0)
            e = dst - apply_affine(affine_from_params(p), src)
            assert (e**2).sum() > cost


def test_covariance_scales_with_the_noise(rng):
    stds = []
    for noise in (0.5, 1.0):
        src, dst, _ = _matches(np.random.default_rng(3), n=400, noise=noise)
        stds.append(fit_affine(src, dst).std["a13"])
    assert stds[1] / stds[0] == pytest.approx(2.0, rel=0.1)
    # predicted sigma of the translation vs Monte Carlo
    est = []
    for seed in range(200):
        src, dst, _ = _matches(np.random.default_rng(seed), n=50, noise=1.0)
        est.append(fit_affine(src, dst).A[0, 2])
    src, dst, _ = _matches(np.random.default_rng(0), n=50, noise=1.0)
    assert np.std(est) == pytest.approx(fit_affine(src, dst).std["a13"], rel=0.3)


def test_degenerate_and_bad_inputs():
    with pytest.raises(DegenerateConfigurationError, match="collinear"):
        fit_affine([[0, 0], [1, 1], [2, 2], [3, 3]], [[0, 0], [1, 2], [2, 4], [3, 6]])
    with pytest.raises(ValueError, match="at least 3"):
        fit_affine([[0, 0], [1, 0]], [[0, 0], [1, 0]])
    with pytest.raises(ValueError, match="one to one"):
        fit_affine(np.zeros((4, 2)), np.zeros((5, 2)))
    with pytest.raises(ValueError, match="homography"):
        apply_affine([[1, 0, 0], [0, 1, 0], [0.1, 0, 1]], [[0, 0]])


def test_helpers_compose_and_invert(rng):
    B = np.array([[0.9, -0.1, 3.0], [0.2, 1.1, -4.0]])
    p = rng.normal(size=(5, 2))
    np.testing.assert_allclose(
        apply_affine(compose_affines(A_TRUE, B), p), apply_affine(A_TRUE, apply_affine(B, p))
    )
    np.testing.assert_allclose(apply_affine(invert_affine(B), apply_affine(B, p)), p, atol=1e-12)
    with pytest.raises(DegenerateConfigurationError, match="singular"):
        invert_affine([[1, 2, 0], [2, 4, 0]])


def test_ransac_rejects_injected_outliers_with_given_samples(rng):
    src, dst, bad = _matches(rng, n=60, noise=0.2, outliers=15)
    samples = minimal_samples(60, 200, rng)
    fit = ransac_affine(src, dst, threshold=3.0, samples=samples)
    assert not fit.inliers[bad].any()
    assert fit.n_inliers == 45
    np.testing.assert_allclose(fit.A, fit_affine(src[fit.inliers], dst[fit.inliers]).A, atol=1e-12)
    # deterministic: the same samples give the same answer
    again = ransac_affine(src, dst, threshold=3.0, samples=samples)
    np.testing.assert_array_equal(fit.A, again.A)
    np.testing.assert_array_equal(fit.best_sample, again.best_sample)
    assert fit.n_samples == 200
    raw = ransac_affine(src, dst, threshold=3.0, samples=samples, refine=False)
    exact = fit_affine(src[raw.best_sample], dst[raw.best_sample]).A
    np.testing.assert_allclose(raw.A, exact, atol=1e-9)


def test_ransac_takes_the_first_of_equally_good_samples():
    src = np.array([[0.0, 0], [10, 0], [0, 10], [10, 10], [5, 5], [3, 7]])
    dst = src + [1.0, 2.0]
    fit = ransac_affine(src, dst, threshold=0.5, samples=[[0, 1, 2], [3, 4, 5], [1, 2, 3]])
    np.testing.assert_array_equal(fit.best_sample, [0, 1, 2])


def test_ransac_skips_degenerate_samples_and_needs_samples_or_rng():
    src = np.array([[0.0, 0], [1, 1], [2, 2], [0, 5], [4, 1]])
    dst = src * 2
    fit = ransac_affine(src, dst, threshold=0.1, samples=[[0, 1, 2], [0, 3, 4]])
    np.testing.assert_array_equal(fit.best_sample, [0, 3, 4])
    with pytest.raises(DegenerateConfigurationError, match="collinear"):
        ransac_affine(src, dst, samples=[[0, 1, 2]])
    with pytest.raises(ValueError, match="either the candidate"):
        ransac_affine(src, dst)
    with pytest.raises(ValueError, match=r"\(K, 3\)"):
        ransac_affine(src, dst, samples=[[0, 1]])
    with pytest.raises(ValueError, match="outside"):
        ransac_affine(src, dst, samples=[[0, 1, 9]])


@pytest.mark.opencv
def test_ransac_matches_cv2_estimateaffine2d_refined_result(rng):
    src, dst, bad = _matches(rng, n=80, noise=0.3, outliers=20)
    A_cv, mask = cv2.estimateAffine2D(
        src,
        dst,
        method=cv2.RANSAC,
        ransacReprojThreshold=3.0,
        maxIters=5000,
        confidence=0.999,
        refineIters=10,
    )
    fit = ransac_affine(src, dst, threshold=3.0, rng=rng)
    np.testing.assert_array_equal(mask.ravel().astype(bool), fit.inliers)  # same consensus
    assert not fit.inliers[bad].any()
    np.testing.assert_allclose(fit.A, A_cv, rtol=0, atol=1e-5)
    # noise-free inliers: both reach the exact map
    src0, dst0, bad0 = _matches(np.random.default_rng(5), n=50, outliers=10)
    A0, _ = cv2.estimateAffine2D(src0, dst0, method=cv2.RANSAC, ransacReprojThreshold=1.0)
    fit0 = ransac_affine(src0, dst0, threshold=1.0, rng=0)
    np.testing.assert_allclose(fit0.A, A0, atol=1e-5)
    np.testing.assert_allclose(fit0.A, A_TRUE, atol=1e-9)


def test_inputs_are_not_mutated(rng):
    src, dst, _ = _matches(rng, outliers=5)
    s0, d0 = src.copy(), dst.copy()
    ransac_affine(src, dst, rng=rng)
    np.testing.assert_array_equal(src, s0)
    np.testing.assert_array_equal(dst, d0)
    assert "inliers=" in repr(fit_affine(src[:10], dst[:10]))


@pytest.mark.parametrize(
    ("model", "A"),
    [
        ("similarity", [[0.95, -0.12, 40.0], [0.12, 0.95, -3.0]]),
        ("translation", [[1.0, 0.0, 470.0], [0.0, 1.0, -12.5]]),
    ],
)
def test_constrained_models_recover_their_maps(rng, model, A):
    src = rng.uniform(-200, 200, (30, 2))
    dst = apply_affine(A, src)
    fit = fit_affine(src, dst, model=model)
    np.testing.assert_allclose(fit.A, A, atol=1e-9)
    assert fit.model == model and len(fit.params) == len(fit.param_names)
    noisy = dst + 0.5 * rng.normal(size=dst.shape)
    noisy[:4] += 60.0
    robust = ransac_affine(src, noisy, threshold=2.5, rng=rng, model=model)
    assert not robust.inliers[:4].any()
    with pytest.raises(ValueError, match=r"\(K, "):
        ransac_affine(src, dst, samples=[[0, 1, 2]], model="translation")


def test_constrained_model_covariance_matches_monte_carlo():
    A = [[1.0, 0.0, 5.0], [0.0, 1.0, 2.0]]
    est, pred = [], []
    for seed in range(300):
        g = np.random.default_rng(seed)
        src = g.uniform(0, 100, (20, 2))
        fit = fit_affine(src, apply_affine(A, src) + g.normal(size=(20, 2)), model="translation")
        est.append(fit.params[0])
        pred.append(fit.std["tx"])
    assert np.std(est) == pytest.approx(np.mean(pred), rel=0.15)  # 1 / sqrt(20)
