"""Tests of labkit.calib.bundle: the shared sparse Levenberg-Marquardt engine."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import least_squares

from labkit.calib.bundle import (
    BundleProblem,
    local_from_poses,
    poses_from_local,
    retract_poses,
    solve_bundle,
)
from labkit.calib.views import stack_views
from labkit.calib.zhang import planar_problem
from labkit.errors import DegenerateConfigurationError
from labkit.geometry import R_from_rvec, RigidTransform
from labkit.models import KannalaBrandt
from labkit.synthetic import make_board_poses, make_chessboard, synthesize_views


def _lines(rng, n_views=6, n=5, noise=0.0, unequal=False):
    """y = a x + c x^2 + b_v: globals (a, c), one offset per view."""
    counts = rng.integers(3, 9, n_views) if unequal else np.full(n_views, n)
    view = np.repeat(np.arange(n_views), counts)
    x = rng.uniform(-1, 1, view.size)
    b = rng.normal(size=n_views)
    y = 2.5 * x - 0.7 * x**2 + b[view] + noise * rng.normal(size=view.size)

    def evaluate(g, loc, jacobians):
        r = y - (g[0] * x + g[1] * x**2 + loc[view, 0])
        return r, np.column_stack([x, x**2]), np.ones((x.size, 1))

    prob = BundleProblem(evaluate, view, global_names=("a", "c"), local_names=("b",))
    return prob, x, y, view, b


def test_noise_free_recovery_to_machine_precision(rng):
    prob, _, _, _, b = _lines(rng)
    sol = solve_bundle(prob, [0.0, 0.0], np.zeros((6, 1)))
    np.testing.assert_allclose(sol.x_global, [2.5, -0.7], rtol=0, atol=1e-13)
    np.testing.assert_allclose(sol.x_local[:, 0], b, atol=1e-13)
    assert sol.converged and sol.cost < 1e-25
    assert sol.global_names == ("a", "c") and sol.dof == 30 - 2 - 6


@pytest.mark.parametrize("unequal", [False, True], ids=["equal views", "unequal views"])
def test_schur_covariance_equals_the_full_inverse(rng, unequal):
    prob, x, y, view, _ = _lines(rng, noise=0.1, unequal=unequal)
    nv = int(view.max()) + 1
    sol = solve_bundle(prob, [0.0, 0.0], np.zeros((nv, 1)))
    # the dense Jacobian of all unknowns: globals then one offset column per view
    J = np.column_stack([x, x**2, np.eye(nv)[view]])
    full = np.linalg.inv(J.T @ J) * sol.cost / (x.size - 2 - nv)
    np.testing.assert_allclose(sol.covariance, full[:2, :2], rtol=1e-10)
    np.testing.assert_allclose(sol.std, np.sqrt(np.diag(full[:2, :2])), rtol=1e-10)
    # and the optimum is the linear least-squares one, to a tiny fraction of its uncertainty
    ref = np.linalg.lstsq(J, y, rcond=None)[0]
    assert np.all(np.abs(sol.x_global - ref[:2]) < 1e-6 * sol.std)
    per_view = [np.sqrt(np.mean(r**2)) for r in sol.split(sol.residuals)]
    np.testing.assert_allclose(sol.per_view_rms(point_dim=1), per_view)


def test_dense_problem_without_local_parameters_agrees_with_scipy(rng):
    t = np.linspace(0.0, 2.0, 40)
    y = 3.0 * np.exp(-1.3 * t) + 0.5 + 0.01 * rng.normal(size=t.size)

    def model(g):
        return g[0] * np.exp(g[1] * t) + g[2]

    def evaluate(g, _loc, jacobians):
        e = np.exp(g[1] * t)
        return y - model(g), np.column_stack([e, g[0] * t * e, np.ones_like(t)]), None

    prob = BundleProblem(evaluate, np.zeros(t.size, dtype=np.intp))
    sol = solve_bundle(prob, [1.0, -0.5, 0.0])
    ref = least_squares(lambda g: model(g) - y, [1.0, -0.5, 0.0], xtol=1e-15, ftol=1e-15)
    np.testing.assert_allclose(sol.x_global, ref.x, rtol=1e-7)
    assert sol.x_local.shape == (1, 0)


def test_pose_blocks_round_trip_and_retraction(rng):
    poses = [RigidTransform(R_from_rvec(rng.normal(size=3)), rng.normal(size=3)) for _ in range(3)]
    L = local_from_poses(poses)
    R, t = poses_from_local(L)
    for T, Ri, ti in zip(poses, R, t, strict=True):
        np.testing.assert_array_equal(Ri, T.R)
        np.testing.assert_array_equal(ti, T.t)
    d = rng.normal(size=(3, 6)) * 0.1
    R2, t2 = poses_from_local(retract_poses(L, d))
    for k in range(3):
        np.testing.assert_allclose(R2[k], R_from_rvec(d[k, :3]) @ R[k], atol=1e-15)
        np.testing.assert_allclose(t2[k], t[k] + d[k, 3:])


def _kb_scene():
    cam = KannalaBrandt(310.0, 308.0, 322.0, 238.0, k=(-0.02, 0.004, -0.001, 0.0002))
    cam_sized = cam  # KannalaBrandt has no image_size: poses take it explicitly
    board = make_chessboard((9, 6), 25.0)
    poses = make_board_poses(
        np.random.default_rng(4), 8, board_points=board, camera=cam_sized, image_size=(640, 480)
    )
    views = synthesize_views(cam, board, poses)
    return cam, board, poses, views


def test_planar_bundle_calibrates_a_kannala_brandt_fisheye():
    """The same engine and planar problem as Zhang's method, another lens model."""
    cam, board, poses, views = _kb_scene()
    P, Q, view = stack_views([board[:, :2]] * len(views), views)
    names = KannalaBrandt.PARAM_NAMES
    prob = planar_problem(P, Q, view, cam.params, names, model=KannalaBrandt)
    start = cam.params * (1 + 0.01 * np.arange(8) / 8) + np.r_[0, 0, 3, -2, 0, 0, 0, 0]
    L0 = local_from_poses([RigidTransform(R_from_rvec(T.rvec + 0.01), T.t * 1.01) for T in poses])
    sol = solve_bundle(prob, start, L0)
    np.testing.assert_allclose(sol.x_global, cam.params, rtol=1e-9, atol=1e-10)
    assert sol.rms() < 1e-9 and sol.converged


def test_planar_bundle_jacobian_matches_finite_differences_for_a_fisheye():
    cam, board, poses, views = _kb_scene()
    P, Q, view = stack_views([board[:, :2]] * 2, views[:2])
    prob = planar_problem(P, Q, view, cam.params, KannalaBrandt.PARAM_NAMES, model=KannalaBrandt)
    g = cam.params
    L = local_from_poses(poses[:2])
    _, Hg, Hl = prob.evaluate(g, L, True)
    h = 1e-6
    for k in range(8):
        d = np.zeros(8)
        d[k] = h * max(1.0, abs(g[k]))
        num = -(prob.evaluate(g + d, L, False)[0] - prob.evaluate(g - d, L, False)[0]) / (2 * d[k])
        np.testing.assert_allclose(Hg[:, k], num, rtol=1e-5, atol=1e-5)
    for k in range(6):
        d = np.zeros((2, 6))
        d[:, k] = h
        lp, lm = prob.retract(g, L, 0 * g, d)[1], prob.retract(g, L, 0 * g, -d)[1]
        num = -(prob.evaluate(g, lp, False)[0] - prob.evaluate(g, lm, False)[0]) / (2 * h)
        np.testing.assert_allclose(Hl[:, k], num, rtol=1e-5, atol=1e-4)


def test_degenerate_problems_raise(rng):
    prob, _, _, _, _ = _lines(rng, n_views=3, n=2)
    with pytest.raises(DegenerateConfigurationError, match="4 residuals for 5 unknowns"):
        solve_bundle(
            BundleProblem(prob.evaluate, prob.view_index[:-2].copy(), local_names=("b",)),
            [0.0, 0.0],
            np.zeros((3, 1)),
        )
    x = np.linspace(0, 1, 10)

    def evaluate(g, _loc, jacobians):  # the second parameter does nothing
        return x - g[0] * x, np.column_stack([x, np.zeros_like(x)]), None

    with pytest.raises(DegenerateConfigurationError, match="does not affect any residual"):
        solve_bundle(
            BundleProblem(evaluate, np.zeros(10, dtype=np.intp), global_names=("a", "b")),
            [0.0, 0.0],
        )
    with pytest.raises(ValueError, match="non-decreasing"):
        BundleProblem(evaluate, np.array([1, 0]))
