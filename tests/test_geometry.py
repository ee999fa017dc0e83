import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from labkit.geometry import (
    R_from_euler,
    R_from_rvec,
    RigidTransform,
    check_rotation,
    from_homogeneous,
    nearest_rotation,
    rotation_angle_deg,
    rvec_from_R,
    skew,
    to_homogeneous,
)


def random_rotation(rng):
    return Rotation.random(random_state=rng.integers(1 << 31)).as_matrix()


def test_homogeneous_round_trip(rng):
    x = rng.normal(size=(20, 3))
    xh = to_homogeneous(x)
    assert xh.shape == (20, 4)
    np.testing.assert_array_equal(xh[:, 3], 1.0)
    np.testing.assert_allclose(from_homogeneous(xh * 3.7), x, rtol=1e-15, atol=1e-15)


def test_homogeneous_does_not_mutate_input():
    x = np.array([[2.0, 4.0, 2.0]])
    before = x.copy()
    from_homogeneous(x)
    to_homogeneous(x)
    np.testing.assert_array_equal(x, before)


def test_from_homogeneous_rejects_points_at_infinity():
    with pytest.raises(ValueError, match="at infinity"):
        from_homogeneous([[1.0, 2.0, 0.0], [1.0, 1.0, 1.0]])


def test_homogeneous_rejects_bad_shapes():
    with pytest.raises(ValueError, match=r"shape \(N, d \+ 1\)"):
        from_homogeneous([[[1.0, 2.0]]])
    with pytest.raises(TypeError, match="numeric"):
        to_homogeneous("abc")


def test_rvec_round_trip_and_scipy_agreement(rng):
    for _ in range(50):
        R = random_rotation(rng)
        r = rvec_from_R(R)
        np.testing.assert_allclose(R_from_rvec(r), R, atol=1e-14)
        assert np.linalg.norm(r) <= np.pi + 1e-12


def test_rvec_matches_opencv_rodrigues(rng):
    cv2 = pytest.importorskip("cv2")
    r = rng.normal(size=3)
    R_cv, _ = cv2.Rodrigues(r.reshape(3, 1))
    np.testing.assert_allclose(R_from_rvec(r), R_cv, atol=1e-14)


def test_check_rotation_errors():
    with pytest.raises(ValueError, match="reflection"):
        check_rotation(np.diag([1.0, 1.0, -1.0]))
    with pytest.raises(ValueError, match="not orthonormal"):
        check_rotation(np.diag([1.0, 2.0, 1.0]))
    with pytest.raises(ValueError, match=r"shape \(3, 3\)"):
        check_rotation(np.eye(4))


def test_nearest_rotation_recovers_and_fixes_reflection(rng):
    R = random_rotation(rng)
    noisy = R + 1e-3 * rng.normal(size=(3, 3))
    Rn = nearest_rotation(noisy)
    check_rotation(Rn, tol=1e-12)
    assert rotation_angle_deg(Rn, R) < 0.2
    reflected = R @ np.diag([1.0, 1.0, -1.0])
    assert np.linalg.det(nearest_rotation(reflected)) == pytest.approx(1.0)


def test_skew_is_cross_product(rng):
    v, u = rng.normal(size=(2, 3))
    np.testing.assert_allclose(skew(v) @ u, np.cross(v, u), atol=1e-15)


def test_euler_matches_scipy():
    np.testing.assert_allclose(
        R_from_euler("xyz", [10, 20, 30], degrees=True),
        Rotation.from_euler("xyz", [10, 20, 30], degrees=True).as_matrix(),
    )


def test_rigid_transform_composition_and_inverse(rng):
    T_a_b = RigidTransform(random_rotation(rng), rng.normal(size=3))
    T_b_c = RigidTransform(random_rotation(rng), rng.normal(size=3))
    p_c = rng.normal(size=(10, 3))
    T_a_c = T_a_b @ T_b_c
    np.testing.assert_allclose(T_a_c.apply(p_c), T_a_b.apply(T_b_c.apply(p_c)), atol=1e-13)
    np.testing.assert_allclose((T_a_b.inverse @ T_a_b).as_matrix(), np.eye(4), atol=1e-14)
    np.testing.assert_allclose(T_a_b @ p_c, T_a_b.apply(p_c))
    np.testing.assert_allclose(
        RigidTransform.from_matrix(T_a_b.as_matrix()).as_matrix(), T_a_b.as_matrix()
    )
    again = RigidTransform.from_rvec_tvec(T_a_b.rvec, T_a_b.t)
    np.testing.assert_allclose(again.R, T_a_b.R, atol=1e-14)


def test_rigid_transform_is_immutable_and_copies(rng):
    R = random_rotation(rng)
    t = np.array([1.0, 2.0, 3.0])
    T = RigidTransform(R, t)
    t[0] = 99.0  # the caller's array changes; the transform must not
    assert T.t[0] == 1.0
    with pytest.raises(ValueError):
        T.t[0] = 5.0
    with pytest.raises(AttributeError):
        T.R = np.eye(3)


def test_rigid_transform_validates():
    with pytest.raises(ValueError, match="reflection"):
        RigidTransform(np.diag([1.0, -1.0, 1.0]), np.zeros(3))
    with pytest.raises(ValueError, match=r"shape \(3,\)"):
        RigidTransform(np.eye(3), np.zeros(4))
    with pytest.raises(ValueError, match="last row"):
        RigidTransform.from_matrix(np.ones((4, 4)))


def test_rigid_transform_repr_is_compact():
    r = repr(RigidTransform.from_rvec_tvec([0, 0, 0.5], [0, 0, 2]))
    assert r.startswith("RigidTransform(rvec=") and "\n" not in r


# ------------------------------------------------------------------ the pose Jacobian


def _fd(f, x, h=1e-6):
    return np.column_stack([(f(x + h * e) - f(x - h * e)) / (2 * h) for e in np.eye(x.size)])


@pytest.mark.parametrize("scheme", ["left", "rvec"])
def test_pose_jacobian_matches_finite_differences(rng, scheme):
    from labkit.geometry import pose_jacobian, rotate_left

    r, t, p = rng.normal(size=3), rng.normal(size=3), rng.normal(size=(7, 3))
    R = R_from_rvec(r)
    if scheme == "left":
        J = pose_jacobian(p @ R.T)

        def f(x):
            return (p @ rotate_left(R, x[:3]).T + t + x[3:]).ravel()

        num = _fd(f, np.zeros(6))
    else:
        J = pose_jacobian(p @ R.T, rvec=r)

        def f(x):
            return (p @ R_from_rvec(x[:3]).T + x[3:]).ravel()

        num = _fd(f, np.r_[r, t])
    np.testing.assert_allclose(J.reshape(-1, 6), num, atol=1e-8)


def test_pose_jacobian_chain_is_the_product(rng):
    from labkit.geometry import pose_jacobian

    p, A, r = rng.normal(size=(5, 3)), rng.normal(size=(5, 2, 3)), rng.normal(size=3)
    np.testing.assert_allclose(pose_jacobian(p, chain=A), A @ pose_jacobian(p), atol=1e-15)
    np.testing.assert_allclose(
        pose_jacobian(p, chain=A, rvec=r), A @ pose_jacobian(p, rvec=r), atol=1e-14
    )


def test_so3_left_jacobian_small_and_large_angles(rng):
    from labkit.geometry import so3_left_jacobian

    axis = rng.normal(size=3)
    axis /= np.linalg.norm(axis)
    # R(r + dr) = exp([J dr]x) R(r) to second order, on both sides of the series switch
    # (theta = 1e-4) and at a large angle
    for r in (0.5e-4 * axis, 2e-4 * axis, 2.5 * axis):
        dr = 1e-7 * rng.normal(size=3)
        lhs = R_from_rvec(r + dr)
        rhs = R_from_rvec(so3_left_jacobian(r) @ dr) @ R_from_rvec(r)
        np.testing.assert_allclose(lhs, rhs, atol=1e-13)
    np.testing.assert_allclose(so3_left_jacobian(1e-9 * axis), np.eye(3), atol=1e-9)


def test_rotate_left_batches_and_validates(rng):
    from labkit.geometry import rotate_left

    R = np.stack([R_from_rvec(rng.normal(size=3)) for _ in range(4)])
    d = rng.normal(size=(4, 3))
    out = rotate_left(R, d)
    for k in range(4):
        np.testing.assert_allclose(out[k], R_from_rvec(d[k]) @ R[k], atol=1e-15)
    with pytest.raises(ValueError, match=r"expected `R` \(V, 3, 3\)"):
        rotate_left(R, d[:3])


def test_rotation_conversions_agree_with_scipy():
    from scipy.spatial.transform import Rotation

    from labkit.geometry import R_from_rvec, rotate_left, rvec_from_R

    rng = np.random.default_rng(3)
    for angle in (0.0, 1e-9, 1e-4, 9e-4, 1.1e-3, 0.5, 2.0, np.pi - 1e-7):
        for _ in range(20):
            axis = rng.normal(size=3)
            r = axis / np.linalg.norm(axis) * angle
            R = Rotation.from_rotvec(r).as_matrix()
            np.testing.assert_allclose(R_from_rvec(r), R, rtol=0, atol=2e-15)
            np.testing.assert_allclose(
                rvec_from_R(R), Rotation.from_matrix(R).as_rotvec(), atol=1e-15
            )
    Rs = Rotation.from_rotvec(rng.normal(size=(4, 3))).as_matrix()
    d = 0.01 * rng.normal(size=(4, 3))
    np.testing.assert_allclose(
        rotate_left(Rs, d), Rotation.from_rotvec(d).as_matrix() @ Rs, rtol=0, atol=2e-15
    )
