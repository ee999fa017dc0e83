"""Planes and spheres through points (labkit.calib.surfaces)."""

from __future__ import annotations

import numpy as np
import pytest

from labkit.calib.surfaces import (
    fit_plane,
    fit_sphere,
    fit_sphere_algebraic,
    gauge_thickness,
    point_plane_distances,
)
from labkit.errors import DegenerateConfigurationError


def _plane_points(rng, n, normal, d, spread=50.0):
    n_hat = np.asarray(normal, float) / np.linalg.norm(normal)
    a = np.cross(n_hat, [1.0, 0.0, 0.0] if abs(n_hat[0]) < 0.9 else [0.0, 1.0, 0.0])
    a /= np.linalg.norm(a)
    b = np.cross(n_hat, a)
    uv = rng.uniform(-spread, spread, (n, 2))
    return d * n_hat + uv[:, :1] * a + uv[:, 1:] * b, n_hat


def _cap(rng, n, centre, radius, max_deg=60.0, noise=0.0):
    """Points on a spherical cap facing -z (what a scanner sees of a ball), optionally noisy."""
    ct = rng.uniform(np.cos(np.radians(max_deg)), 1.0, n)
    ph = rng.uniform(-np.pi, np.pi, n)
    st = np.sqrt(1 - ct**2)
    u = np.column_stack([st * np.cos(ph), st * np.sin(ph), -ct])
    return centre + radius * u + noise * rng.normal(size=(n, 3))


def test_plane_fit_recovers_a_noise_free_plane(rng):
    P, n_true = _plane_points(rng, 30, [0.3, -0.2, 0.9], 412.5)
    n, d = fit_plane(P)
    np.testing.assert_allclose(n, n_true, atol=1e-12)
    assert d == pytest.approx(412.5, rel=1e-12)
    assert np.abs(point_plane_distances(P, n, d)).max() < 1e-9


def test_plane_fit_is_total_least_squares_and_agrees_with_the_covariance_eigenvector(rng):
    P, _ = _plane_points(rng, 200, [1.0, 0.02, 0.05], 100.0)  # a steep (laser-like) plane
    P = P + 0.05 * rng.normal(size=P.shape)
    n, d = fit_plane(P)
    w, V = np.linalg.eigh(np.cov(P.T))
    e = V[:, 0] if V[np.argmax(np.abs(V[:, 0])), 0] > 0 else -V[:, 0]
    np.testing.assert_allclose(n, e, atol=1e-10)
    assert d == pytest.approx(n @ P.mean(axis=0))


def test_plane_orientation(rng):
    P, n_true = _plane_points(rng, 10, [0.0, -1.0, 0.1], 5.0)
    n, d = fit_plane(P)
    assert n[np.argmax(np.abs(n))] > 0 and d == pytest.approx(-5.0)
    n2, d2 = fit_plane(P, orient=n_true)
    np.testing.assert_allclose(n2, n_true, atol=1e-12)
    assert d2 == pytest.approx(5.0)


def test_collinear_points_do_not_define_a_plane():
    t = np.linspace(0, 1, 5)[:, None]
    with pytest.raises(DegenerateConfigurationError, match="one line"):
        fit_plane(t * [1.0, 2.0, 3.0])
    with pytest.raises(ValueError, match="points"):
        fit_plane([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]])


def test_point_plane_distances():
    d = point_plane_distances([[1.0, 1.0, 4.0]], [0.0, 0.0, 2.0], 2.0)
    np.testing.assert_allclose(d, [3.0])
    np.testing.assert_allclose(
        point_plane_distances([[0.0, 0.0, -2.0]], [0, 0, 1.0], 0.0, signed=False), [2.0]
    )
    with pytest.raises(ValueError, match="non-zero"):
        point_plane_distances([[0.0, 0.0, 0.0]], [0.0, 0.0, 0.0], 1.0)


def test_sphere_fits_recover_a_noise_free_ball(rng):
    c, r = np.array([12.0, -30.0, 470.0]), 12.7
    P = _cap(rng, 80, c, r)
    ca, ra = fit_sphere_algebraic(P)
    np.testing.assert_allclose(ca, c, atol=1e-9)
    assert ra == pytest.approx(r, rel=1e-12)
    fit = fit_sphere(P)
    np.testing.assert_allclose(fit.centre, c, atol=1e-10)
    assert fit.radius == pytest.approx(r, rel=1e-13) and fit.diameter == pytest.approx(2 * r)
    assert fit.converged and fit.rms < 1e-10


def test_geometric_fit_equals_scipy_least_squares(rng):
    from scipy.optimize import least_squares

    P = _cap(rng, 150, np.array([5.0, 2.0, 400.0]), 12.7, noise=0.03)
    fit = fit_sphere(P)

    def resid(x):
        return np.linalg.norm(P - x[:3], axis=1) - x[3]

    ref = least_squares(
        resid,
        np.r_[fit.algebraic[0], fit.algebraic[1]],
        xtol=1e-15,
        ftol=1e-15,
        gtol=1e-15,
        method="lm",
    )
    np.testing.assert_allclose(fit.params, ref.x, rtol=0, atol=1e-9)
    # the algebraic fit on a noisy cap is not the geometric one
    assert abs(fit.algebraic[1] - fit.radius) > 1e-4
    # covariance: sigma^2 (J^T J)^-1 at the optimum, from scipy's Jacobian
    J = ref.jac
    s2 = (ref.fun @ ref.fun) / (len(P) - 4)
    np.testing.assert_allclose(fit.covariance, s2 * np.linalg.inv(J.T @ J), rtol=1e-6)
    np.testing.assert_allclose(fit.residuals, resid(fit.params), atol=1e-12)
    assert set(fit.std) == {"cx", "cy", "cz", "r"} and "SphereFit" in repr(fit)


def test_sphere_degeneracies():
    ang = np.linspace(0, 2 * np.pi, 12, endpoint=False)
    circle = np.column_stack([np.cos(ang), np.sin(ang), np.zeros(12)])
    with pytest.raises(DegenerateConfigurationError, match="one plane"):
        fit_sphere_algebraic(circle)
    with pytest.raises(DegenerateConfigurationError, match="coincide"):
        fit_sphere_algebraic(np.ones((6, 3)))
    with pytest.raises(ValueError, match="points"):
        fit_sphere(circle[:4] + [[0, 0, 1.0]])


def test_gauge_thickness_is_the_mean_distance_to_the_fitted_face(rng):
    face, n = _plane_points(rng, 100, [0.1, 0.0, -1.0], 300.0)
    step, _ = _plane_points(rng, 40, n, 300.0 - 9.0)
    t, dist = gauge_thickness(face, step)
    assert t == pytest.approx(9.0, rel=1e-10) and dist.shape == (40,)
    with pytest.raises(ValueError, match="parallel face"):
        gauge_thickness(face, np.empty((0, 3)))
