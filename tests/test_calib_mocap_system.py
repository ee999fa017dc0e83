"""The motion-capture system: rig, Jacobian, gauge null space, initialisation, calibration."""

from __future__ import annotations

import numpy as np
import pytest

from labkit.calib.glsdc import numerical_jacobian
from labkit.calib.mocap_system import (
    CircularRig,
    MocapSystem,
    calibrate_system,
    fit_rigid_transform,
    gauge_names,
    gauge_null_space,
    initialize_system,
    system_from_params,
    system_jacobian,
    system_param_names,
    system_params,
    system_residuals,
)
from labkit.errors import DegenerateConfigurationError
from labkit.exercises.lab06.scene import IDEAL, make_rig_system
from labkit.geometry import R_from_rvec, RigidTransform


@pytest.fixture(scope="module")
def system():
    return make_rig_system(6, n_cameras=3, n_frames=6)


def scaled_svd(J):
    return np.linalg.svd(J / np.linalg.norm(J, axis=0), compute_uv=False)


def null_basis(J, k):
    Js = J / np.linalg.norm(J, axis=0)
    return (np.linalg.svd(Js)[2][-k:] / np.linalg.norm(J, axis=0)).T


def test_rig_and_shapes(system):
    assert CircularRig(10.0, 8).points.shape == (8, 3)
    np.testing.assert_allclose(np.linalg.norm(CircularRig(3.0, 5).points, axis=1), 3.0)
    with pytest.raises(ValueError, match="n_beacons"):
        CircularRig(1.0, 2)
    C, F, K, S = system.shape
    assert (C, F, K, S) == (3, 6, 8, 2)
    names = system_param_names(system)
    assert len(names) == len(set(names)) == 18 * C + 6 * F
    assert system_params(system).shape == (len(names),)


def test_jacobian_matches_finite_differences(system, rng):
    x = system_params(system)
    x = x + np.concatenate(
        [np.r_[np.zeros(12), rng.normal(scale=0.05, size=3), np.zeros(3)] for _ in range(3)]
        + [np.r_[rng.normal(scale=0.05, size=3), np.zeros(3)] for _ in range(6)]
    )
    J = system_jacobian(system, x)
    Jn = numerical_jacobian(lambda v: system_from_params(system, v).measure().ravel(), x)
    np.testing.assert_allclose(J, Jn, rtol=1e-6, atol=1e-9)


def test_gauge_motions_leave_every_reading_unchanged(system, rng):
    y = system.measure()
    T = RigidTransform(R_from_rvec(rng.normal(size=3)), rng.normal(scale=30, size=3))
    np.testing.assert_allclose(system.in_frame_of(T).measure(), y, atol=1e-12)
    # camera 1: move its origin (sensor positions follow) and roll it (alphas follow)
    cam = system.cameras[1]
    v, gamma = rng.normal(size=3), 0.3
    sensors = tuple(
        s.replace(
            p_x=s.p_x - v @ s.axis, s_x=s.s_x - v @ s.axis, p_z=s.p_z - v[2], s_z=s.s_z - v[2]
        )
        for s in cam.sensors
    )
    moved = cam.with_params(np.concatenate([s.params for s in sensors])).with_pose(
        RigidTransform(cam.T_cam_world.R, cam.T_cam_world.t - v)
    )
    Rz = R_from_rvec([0.0, 0.0, -gamma])
    rolled = moved.with_params(
        np.concatenate([s.replace(alpha=s.alpha - np.degrees(gamma)).params for s in moved.sensors])
    ).with_pose(RigidTransform(Rz @ moved.T_cam_world.R, Rz @ moved.T_cam_world.t))
    other = MocapSystem(
        (system.cameras[0], rolled, system.cameras[2]), system.rig_points, system.rig_poses
    )
    np.testing.assert_allclose(other.measure(), y, atol=1e-12)


def test_jacobian_has_exactly_the_predicted_null_space_when_the_gauge_is_free(system):
    J = system_jacobian(system)
    N, labels = gauge_null_space(system)
    C = system.shape[0]
    assert N.shape[1] == len(labels) == 6 + 4 * C
    assert np.abs(J @ N).max() <= 1e-12 * np.abs(J).max() * np.abs(N).max()
    s = scaled_svd(J)
    k = N.shape[1]
    assert s[-k - 1] > 1e-9 * s[0]  # exactly k directions are unobservable ...
    assert s[-k] < 1e-13 * s[0]  # ... and they are these
    # the numerical null space spans the predicted one (principal angles ~ 0)
    Qp = np.linalg.qr(N)[0]
    Qn = np.linalg.qr(null_basis(J, k))[0]
    cosines = np.linalg.svd(Qp.T @ Qn, compute_uv=False)
    np.testing.assert_allclose(cosines, 1.0, atol=1e-6)


@pytest.mark.parametrize("anchor", ["rig", "camera"])
def test_no_null_space_once_the_gauge_is_fixed(system, anchor):
    names = system_param_names(system)
    fixed = set(gauge_names(system, anchor=anchor))
    free = [i for i, n in enumerate(names) if n not in fixed]
    J = system_jacobian(system)[:, free]
    s = scaled_svd(J)
    assert s[-1] > 1e-8 * s[0]
    assert len(names) - len(free) == 6 + 4 * system.shape[0]


def test_calibrate_refuses_a_free_gauge_and_names_it(system):
    y = system.measure()
    with pytest.raises(DegenerateConfigurationError, match="world translation"):
        calibrate_system(system, y, anchor=None)
    with pytest.raises(ValueError, match="unknown"):
        calibrate_system(system, y, fixed=("cam9.s1.alpha",))
    with pytest.raises(ValueError, match="shape"):
        calibrate_system(system, y[:, :2])


def test_noise_free_system_recovers_the_truth_with_the_gauge_at_true_values(system, rng):
    y = system.measure()
    names = system_param_names(system)
    gauge = set(gauge_names(system, anchor="camera"))
    x = system_params(system)
    step = np.where([n not in gauge for n in names], 1.0, 0.0)
    scale = np.array(
        [
            0.3 if n.endswith(("alpha", "beta")) else 0.005 if ".s" in n or ".p" in n else 0.01
            for n in names
        ]
    )
    start = system_from_params(system, x + step * scale * rng.normal(size=x.size))
    res = calibrate_system(start, y, anchor="camera")
    assert res.fit.converged and res.rms < 1e-12
    est = np.concatenate([c.params for c in res.cameras])
    true = np.concatenate([c.params for c in system.cameras])
    np.testing.assert_allclose(est, true, rtol=1e-9)
    for a, b in zip(res.rig_poses, system.rig_poses, strict=True):
        np.testing.assert_allclose(a.as_matrix(), b.as_matrix(), atol=1e-9)
    assert len(res.residuals) == 3 and res.residuals[0].shape == (6 * 8, 2)


def test_talks_pipeline_from_typical_intrinsics(system):
    """Initialise from the ideal camera, calibrate in the rig gauge: the readings fit exactly
    and the gauge-invariant quantities come out true."""
    y = system.measure()
    start = initialize_system(IDEAL, system.rig_points, y)
    assert start.rig_poses[0] == RigidTransform()
    res = calibrate_system(start, y)
    assert res.rms < 1e-12 and res.fit.converged
    for est, true in zip(res.cameras, system.cameras, strict=True):
        for se, st in zip(est.sensors, true.sensors, strict=True):
            assert abs(se.f - st.f) < 1e-9 and abs(se.delta - st.delta) < 1e-9
            assert abs(se.beta - st.beta) < 1e-7
        da = est.sensors[1].alpha - est.sensors[0].alpha
        assert abs(da - (true.sensors[1].alpha - true.sensors[0].alpha)) < 1e-7
    # the rig's motion between frames is gauge-invariant too
    T_true = system.rig_poses[0].inverse @ system.rig_poses[3]
    T_est = res.rig_poses[0].inverse @ res.rig_poses[3]
    np.testing.assert_allclose(T_est.as_matrix(), T_true.as_matrix(), atol=1e-8)


def test_noisy_system_residuals_are_at_the_noise_level(system, rng):
    y = system.measure()
    sigma = 2e-5
    yn = y + rng.normal(scale=sigma, size=y.shape)
    res = calibrate_system(initialize_system(IDEAL, system.rig_points, yn), yn, sigma=sigma)
    r = np.concatenate([e.ravel() for e in res.residuals])
    dof = r.size - len(res.param_names)
    assert 0.7 < np.sum(r**2) / sigma**2 / dof < 1.3
    assert set(res.std) == set(res.param_names)
    np.testing.assert_allclose(system_residuals(res.system, yn).ravel(), r, atol=1e-15)


def test_fit_rigid_transform_and_missing_readings(system, rng):
    T = RigidTransform(R_from_rvec(rng.normal(size=3)), rng.normal(size=3))
    p = system.rig_points
    est = fit_rigid_transform(p, T.apply(p))
    np.testing.assert_allclose(est.as_matrix(), T.as_matrix(), atol=1e-12)
    y = system.measure()
    y[1, 2, 3] = np.nan  # camera 1 misses beacon 3 in frame 2
    res = calibrate_system(initialize_system(IDEAL, p, y), y)
    assert np.all(np.isnan(res.residuals[1][2 * 8 + 3])) and res.rms < 1e-12
    y[:, 0, :5] = np.nan
    with pytest.raises(DegenerateConfigurationError, match="frame 0"):
        initialize_system(IDEAL, p, y)
