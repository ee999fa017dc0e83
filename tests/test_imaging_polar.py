"""labkit.imaging.polar: the circular view, against cv2.warpPolar and scipy."""

import cv2
import numpy as np
import pytest
from scipy import ndimage

from labkit.imaging.lut import remap, remap_bilinear
from labkit.imaging.polar import polar_coordinates, polar_map


def _polar_image(rows=360, cols=200):
    """An image in warpPolar's layout: rows = angle (one turn), columns = radius."""
    yy, xx = np.mgrid[0:rows, 0:cols].astype(float)
    return (
        120 + 60 * np.sin(yy * 2 * np.pi / rows * 5) * np.cos(xx / 9.0) + 30 * np.sin(xx / 4.0)
    ).astype(np.float32)


def _strip_from_polar_layout(Q):
    """Our strip layout: rows = radius (top row = outer), columns = angle, last repeats first."""
    HQ, WQ = Q.shape
    P = np.empty((WQ, HQ + 1), np.float32)
    P[:, :HQ] = Q[:, ::-1].T
    P[:, HQ] = P[:, 0]
    return P


@pytest.mark.opencv
def test_polar_map_equals_cv2_warppolar_inverse_within_interpolation_rounding():
    Q = _polar_image()
    S, max_r = 401, 190.0
    c = (S - 1) / 2
    want = cv2.warpPolar(
        Q, (S, S), (c, c), max_r, cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP | cv2.WARP_FILL_OUTLIERS
    )
    P = _strip_from_polar_layout(Q)
    HQ, WQ = Q.shape
    # warpPolar: column = r * WQ / max_r, row = theta * HQ / (2 pi)
    lut = polar_map(P.shape[::-1], (S, S), r_inner=0.0, r_outer=(WQ - 1) * max_r / WQ)
    ok = lut.valid
    assert ok.mean() > 0.65  # the disc of radius ~189 px in a 401 px square
    ours = remap_bilinear(P, lut)
    # OpenCV quantises bilinear weights to 1/32 px: the difference is bounded by the
    # strip's steepest gradient times 1/32 px
    gy, gx = np.gradient(P.astype(float))
    bound = np.hypot(gx, gy).max() / 32
    assert np.abs(ours - want)[ok].max() <= bound
    # on average far below the bound (OpenCV 4.x: 0.105 of it, 5.x less)
    assert np.abs(ours - want)[ok].mean() < 0.15 * bound
    # through OpenCV's own remap, 8-bit: within one grey level
    Q8 = np.clip(Q, 0, 255).astype(np.uint8)
    flags = cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP | cv2.WARP_FILL_OUTLIERS
    want8 = cv2.warpPolar(Q8, (S, S), (c, c), max_r, flags)
    got8 = remap(_strip_from_polar_layout(Q8).astype(np.uint8), lut)
    assert np.abs(got8.astype(int) - want8.astype(int))[ok].max() <= 1


def test_polar_map_resamples_like_scipy_map_coordinates(rng):
    P = rng.uniform(0, 255, (60, 181))
    lut = polar_map((181, 60), (151, 121), r_inner=10.0, r_outer=60.0, theta0_deg=37.0)
    got = remap_bilinear(P, lut, fill=0.0)
    mx = np.where(lut.valid, lut.map_x, -5.0)
    my = np.where(lut.valid, lut.map_y, -5.0)
    want = ndimage.map_coordinates(P, [my, mx], order=1, mode="constant", cval=0.0)
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-9)


def test_ring_limits_orientation_and_theta0():
    lut = polar_map((361, 11), (101, 101), r_inner=20.0, r_outer=50.0, theta0_deg=90.0)
    r, th = polar_coordinates((101, 101))
    assert not lut.valid[r < 20].any() and not lut.valid[r > 50].any()
    assert lut.valid[(r >= 20) & (r <= 50)].all()
    # straight down is the strip's first column; straight up the middle column
    assert lut.map_x[80, 50] == 0.0 and lut.map_x[20, 50] == pytest.approx(180.0)
    # the outer circle is the strip's top row, the inner one its bottom row
    assert lut.map_y[50, 100] == 0.0 and lut.map_y[50, 70] == pytest.approx(10.0)


def test_atan_of_the_quotient_would_mirror_half_of_the_view():
    r, th = polar_coordinates((101, 101))
    y, x = np.mgrid[0:101, 0:101] - 50.0
    with np.errstate(divide="ignore", invalid="ignore"):
        seed = np.mod(np.arctan(y / x), 2 * np.pi)  # Eq. 8 as printed
    left = x < 0
    # for the left half the printed form is off by exactly 180 degrees
    np.testing.assert_allclose(np.mod(th[left] - seed[left], 2 * np.pi), np.pi, atol=1e-12)
    right = x > 0
    np.testing.assert_allclose(th[right], seed[right], atol=1e-12)


def test_validation():
    with pytest.raises(ValueError, match="r_inner < r_outer"):
        polar_map((10, 10), (5, 5), r_inner=3.0, r_outer=2.0)
    with pytest.raises(ValueError, match="at least 2 x 2"):
        polar_map((1, 10), (5, 5), r_inner=0.0, r_outer=2.0)
