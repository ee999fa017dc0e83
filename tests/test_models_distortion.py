"""Tests for labkit.models.distortion (Brown–Conrady, OpenCV order)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from labkit.models import BrownConrady, PinholeCamera

# A strong barrel lens on a 640x480 sensor with f = 300 px (~94 deg horizontal field):
# the corners move by ~170 px, yet the radial profile is monotonic over the whole image.
STRONG = BrownConrady(k1=-0.45, k2=0.15, p1=0.002, p2=-0.001, k3=-0.01)
STRONG_CAM = PinholeCamera(300.0, 300.0, 319.5, 239.5, distortion=STRONG, image_size=(640, 480))


def _grid(w: int = 640, h: int = 480, step: int = 1) -> np.ndarray:
    u, v = np.meshgrid(np.arange(0, w, step, dtype=float), np.arange(0, h, step, dtype=float))
    return np.column_stack([u.ravel(), v.ravel()])


# --------------------------------------------------------------------------- construction
def test_coeffs_order_and_from_coeffs() -> None:
    d = BrownConrady(k1=1.0, k2=2.0, p1=3.0, p2=4.0, k3=5.0)
    np.testing.assert_array_equal(d.coeffs, [1, 2, 3, 4, 5])
    assert BrownConrady.COEFF_NAMES == ("k1", "k2", "p1", "p2", "k3")
    assert BrownConrady.from_coeffs([1, 2, 3, 4, 5]) == d
    assert BrownConrady.from_coeffs(np.array([[1, 2, 3, 4, 5]])) == d  # OpenCV (1, 5)
    assert BrownConrady.from_coeffs(np.array([1, 2, 3, 4, 5.0]).reshape(5, 1)) == d
    assert BrownConrady.from_coeffs([1, 2, 3, 4]) == dataclasses.replace(d, k3=0.0)
    assert BrownConrady.from_coeffs([1, 2, 3, 4, 5, 0, 0, 0]) == d
    with pytest.raises(ValueError, match="nonzero k4.. terms"):
        BrownConrady.from_coeffs([1, 2, 3, 4, 5, 0.1, 0, 0])
    with pytest.raises(ValueError, match=r"expected `coeffs` with shape \(4,\) or \(5,\)"):
        BrownConrady.from_coeffs([1, 2, 3])


def test_validation_frozen_repr() -> None:
    with pytest.raises(TypeError, match="expected `k1` to be a real number"):
        BrownConrady(k1="big")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="expected `p2` finite"):
        BrownConrady(p2=np.nan)
    d = BrownConrady(k1=np.float64(-0.3), k2=np.int64(0))
    assert repr(d) == "BrownConrady(k1=-0.3, k2=0.0, p1=0.0, p2=0.0, k3=0.0)"
    with pytest.raises(dataclasses.FrozenInstanceError):
        d.k1 = 0.0  # type: ignore[misc]
    assert BrownConrady().is_zero and not d.is_zero


def test_distort_by_hand() -> None:
    d = BrownConrady(k1=-0.3, k2=0.1, p1=0.01, p2=-0.02, k3=0.05)
    x, y = 0.4, -0.3
    r2 = x * x + y * y
    rad = 1 - 0.3 * r2 + 0.1 * r2**2 + 0.05 * r2**3
    xd = x * rad + 2 * 0.01 * x * y - 0.02 * (r2 + 2 * x * x)
    yd = y * rad + 0.01 * (r2 + 2 * y * y) - 2 * 0.02 * x * y
    np.testing.assert_allclose(d.distort([[x, y]]), [[xd, yd]], rtol=0, atol=1e-15)
    np.testing.assert_array_equal(d.distort([[0.0, 0.0]]), [[0.0, 0.0]])


def test_max_radius() -> None:
    assert BrownConrady(k1=-0.4).max_radius == pytest.approx(1 / np.sqrt(1.2), rel=1e-12)
    d = BrownConrady(k1=-0.4)
    r = d.max_radius
    assert d.max_distorted_radius == pytest.approx(r * (1 - 0.4 * r * r), rel=1e-12)
    assert BrownConrady(k1=0.2, k2=0.01).max_radius == np.inf
    assert BrownConrady().max_distorted_radius == np.inf
    # the profile's derivative really vanishes there
    d = BrownConrady(k1=-0.5, k2=0.2, k3=-0.03)
    s = d.max_radius**2
    assert abs(1 - 1.5 * s + 1.0 * s**2 - 0.21 * s**3) < 1e-12


# --------------------------------------------------------------------------- Jacobians
def test_jacobians_match_finite_differences(rng) -> None:
    d = BrownConrady(k1=-0.3, k2=0.1, p1=0.01, p2=-0.02, k3=0.05)
    x = rng.uniform(-1, 1, (30, 2))
    J_x, J_c = d.jacobian(x)
    assert J_x.shape == (30, 2, 2) and J_c.shape == (30, 2, 5)
    h = 1e-6
    for j in range(2):
        e = np.zeros(2)
        e[j] = h
        fd = (d.distort(x + e) - d.distort(x - e)) / (2 * h)
        np.testing.assert_allclose(J_x[:, :, j], fd, rtol=1e-8, atol=1e-9)
    for j in range(5):
        c = d.coeffs
        cp, cm = c.copy(), c.copy()
        cp[j] += h
        cm[j] -= h
        fd = BrownConrady.from_coeffs(cp).distort(x) - BrownConrady.from_coeffs(cm).distort(x)
        np.testing.assert_allclose(J_c[:, :, j], fd / (2 * h), rtol=1e-8, atol=1e-9)


# --------------------------------------------------------------------------- inverse
@pytest.mark.parametrize(
    "d",
    [
        BrownConrady(k1=-0.12, k2=0.03, p1=0.0008, p2=-0.0004, k3=-0.002),
        STRONG,
        BrownConrady(k1=0.25, k2=0.05, p1=-0.003, p2=0.002),  # pincushion
        BrownConrady(p1=0.01, p2=-0.015),  # decentring only
    ],
    ids=["mild", "strong", "pincushion", "tangential"],
)
def test_distort_undistort_round_trip(d: BrownConrady, rng) -> None:
    x = rng.uniform(-1.2, 1.2, (2000, 2))
    np.testing.assert_allclose(d.undistort(d.distort(x)), x, rtol=0, atol=1e-13)
    xd = rng.uniform(-1.0, 1.0, (2000, 2))
    np.testing.assert_allclose(d.distort(d.undistort(xd)), xd, rtol=0, atol=1e-13)


def test_strong_barrel_whole_640x480_grid_to_1e9_px() -> None:
    q = _grid()
    xd = STRONG_CAM.normalized_from_pixels(q)
    x = STRONG.undistort(xd)  # invalid='raise': every pixel must be invertible
    back = STRONG_CAM.pixels_from_normalized(STRONG.distort(x))
    assert np.abs(back - q).max() < 1e-9
    # it really is strong: corners move by more than 100 px
    moved = np.hypot(*(STRONG_CAM.pixels_from_normalized(x) - q).T)
    assert moved.max() > 100
    # and the solution is on the principal branch (inside the monotone radius)
    assert np.hypot(x[:, 0], x[:, 1]).max() < STRONG.max_radius


def test_undistort_range_is_max_distorted_radius() -> None:
    # purely radial, folds inside the image: invertible exactly for r_d < max_distorted_radius
    d = BrownConrady(k1=-0.5, k2=0.2, k3=-0.03)
    cam = PinholeCamera(300.0, 300.0, 319.5, 239.5, distortion=d)
    xd = cam.normalized_from_pixels(_grid(step=2))
    rd = np.hypot(xd[:, 0], xd[:, 1])
    x = d.undistort(xd, invalid="nan")
    ok = ~np.isnan(x[:, 0])
    assert ok.mean() > 0.5 and (~ok).sum() > 1000
    rmax = d.max_distorted_radius
    assert np.all(ok[rd < rmax * (1 - 1e-6)])
    assert not np.any(ok[rd > rmax * (1 + 1e-6)])
    np.testing.assert_allclose(d.distort(x[ok]), xd[ok], rtol=0, atol=1e-14)
    with pytest.raises(ValueError, match=r"point\(s\) lie outside the region .*first at index 0"):
        d.undistort(xd)


def test_undistort_options_and_inputs_unchanged() -> None:
    xd = np.array([[0.3, 0.2], [0.9, 0.0]])
    xd0 = xd.copy()
    d = BrownConrady(k1=-0.6)
    out = d.undistort(xd, invalid="nan")
    np.testing.assert_array_equal(xd, xd0)
    assert np.isfinite(out[0]).all() and np.isnan(out[1]).all()
    with pytest.raises(ValueError, match="'raise' or 'nan'"):
        d.undistort(xd, invalid="clip")
    z = BrownConrady().undistort(xd)
    np.testing.assert_array_equal(z, xd)
    assert z is not xd
    x = np.array([[0.1, 0.2]])
    d.distort(x)
    d.jacobian(x)
    np.testing.assert_array_equal(x, [[0.1, 0.2]])
    with pytest.raises(ValueError, match=r"expected `x_d` with shape \(N, 2\)"):
        d.undistort(np.zeros((2, 3)))
    with pytest.raises(ValueError, match="NaN or infinite"):
        d.distort([[np.nan, 0.0]])
    with pytest.raises(ValueError, match="expected `tol` > 0"):
        d.undistort(xd, tol=0.0)
    with pytest.raises(ValueError, match="`max_iter` to be a positive int"):
        d.undistort(xd, max_iter=0)
    assert d.undistort(np.zeros((0, 2))).shape == (0, 2)
    assert d.distort(np.zeros((0, 2))).shape == (0, 2)
    J_x, J_c = d.jacobian(np.zeros((0, 2)))
    assert J_x.shape == (0, 2, 2) and J_c.shape == (0, 2, 5)


@pytest.mark.opencv
def test_undistort_agrees_with_cv2_where_it_converges(rng) -> None:
    """OpenCV's fixed-point iteration, run to convergence, matches to 1e-9 px."""
    from labkit.models import _cv

    d = BrownConrady(k1=-0.25, k2=0.06, p1=0.001, p2=-0.0008, k3=-0.004)
    cam = PinholeCamera(400.0, 400.0, 319.5, 239.5, distortion=d)
    q = _grid(step=8)
    ours = d.undistort(cam.normalized_from_pixels(q))
    theirs = _cv.undistort_points(q, cam.K, cam.dist_coeffs, max_iter=1000, eps=1e-14)
    assert np.abs(ours - theirs).max() * cam.fx < 1e-9


@pytest.mark.opencv
def test_distort_agrees_with_cv2_projectPoints(rng) -> None:
    from labkit.models import _cv

    x = rng.uniform(-1, 1, (500, 2))
    p = np.column_stack([x, np.ones(len(x))])
    q = _cv.project_points(p, np.eye(3), STRONG.coeffs)
    np.testing.assert_allclose(STRONG.distort(x), q, rtol=0, atol=1e-14)


def test_radial_distortion_commutes_with_rotation_about_axis(rng) -> None:
    d = BrownConrady(k1=-0.3, k2=0.08, k3=-0.01)  # no tangential terms
    x = rng.uniform(-1, 1, (200, 2))
    a = 0.9
    R = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
    np.testing.assert_allclose(d.distort(x @ R.T), d.distort(x) @ R.T, atol=1e-14)
    np.testing.assert_allclose(d.distort(-x), -d.distort(x), atol=1e-15)
    # tangential terms break the symmetry (so the test above can fail)
    t = BrownConrady(k1=-0.3, p1=0.01)
    assert np.abs(t.distort(x @ R.T) - t.distort(x) @ R.T).max() > 1e-4


def test_fold_and_rise_profile_never_returns_the_outer_branch(rng) -> None:
    # f(r) = r (1 - 0.8 r^2 + 0.26 r^4) rises to 0.476 at r = 0.797, dips, and rises
    # again past r = 1.1: distorted radii just above 0.476 have pre-images only there
    d = BrownConrady(k1=-0.8, k2=0.26)
    rmax, fmax = d.max_radius, d.max_distorted_radius
    assert fmax == pytest.approx(0.476, abs=1e-3)
    outer = d.distort([[1.3, 0.0]])  # a point on the outer rising branch
    assert fmax < outer[0, 0] < 0.6
    assert np.isnan(d.undistort(outer, invalid="nan")).all()
    # with tangential terms Newton can be pulled onto the outer branch; it must be refused
    for dd, f, angles in [
        (BrownConrady(k1=-0.7765, k2=0.2712, p1=-0.0008, p2=0.0015, k3=-0.0065), 1.05, (0, 1)),
        (BrownConrady(k1=-0.8, k2=0.26, p1=0.001, p2=0.0015), 1.1, (2,)),
    ]:
        xo = dd.max_distorted_radius * f * np.array([[np.cos(t), np.sin(t)] for t in angles])
        assert np.isnan(dd.undistort(xo, invalid="nan")).all()
    r = np.sqrt(rng.uniform(0, 1, 3000)) * fmax * 0.999
    a = rng.uniform(-np.pi, np.pi, 3000)
    xd = np.column_stack([r * np.cos(a), r * np.sin(a)])
    x = d.undistort(xd)
    assert np.hypot(x[:, 0], x[:, 1]).max() <= rmax
    np.testing.assert_allclose(d.distort(x), xd, rtol=0, atol=1e-14)


@pytest.mark.parametrize("seed", range(2))
def test_random_coefficients_invert_over_whole_disc(seed: int) -> None:
    rng = np.random.default_rng(seed)
    for _ in range(25):
        d = BrownConrady(
            rng.uniform(-0.8, 0.5),
            rng.uniform(-0.3, 0.4),
            *rng.uniform(-0.003, 0.003, 2),
            rng.uniform(-0.1, 0.1),
        )
        rd_max = min(d.max_distorted_radius, 2.0) * 0.97
        r = np.sqrt(rng.uniform(0, 1, 1000)) * rd_max
        a = rng.uniform(-np.pi, np.pi, 1000)
        xd = np.column_stack([r * np.cos(a), r * np.sin(a)])
        x = d.undistort(xd)  # raises if any point fails
        np.testing.assert_allclose(d.distort(x), xd, rtol=0, atol=1e-13)
        assert np.hypot(x[:, 0], x[:, 1]).max() <= d.max_radius * 1.01
