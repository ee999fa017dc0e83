"""labkit.imaging.lut: lookup tables, composition, the float64 and OpenCV remaps."""

import numpy as np
import pytest
from scipy import ndimage

from labkit.imaging.lut import OUTSIDE, Lut, bilinear_sample, compose_luts, remap, remap_bilinear


def _smooth_image(h, w, rng, channels=None):
    yy, xx = np.mgrid[0:h, 0:w].astype(float)
    base = 120 + 60 * np.sin(xx / 7.0) * np.cos(yy / 5.0) + 20 * np.sin((xx + yy) / 13.0)
    if channels:
        return np.stack([base + 10 * c for c in range(channels)], axis=-1)
    return base + rng.normal(0, 1, base.shape)


def test_remap_bilinear_equals_scipy_map_coordinates(rng):
    img = _smooth_image(40, 60, rng)
    mx = rng.uniform(-3, 63, (30, 50))
    my = rng.uniform(-3, 43, (30, 50))
    mx[0, :5] = [0.0, 59.0, 59.0 + 1e-12, 30.0, np.nan]  # edges, just outside, no source
    lut = Lut(mx, my)
    got = remap_bilinear(img, lut, fill=-7.0)
    want = ndimage.map_coordinates(
        img,
        [np.nan_to_num(my, nan=-10), np.nan_to_num(mx, nan=-10)],
        order=1,
        mode="constant",
        cval=-7.0,
    )
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-9)


def test_remap_bilinear_colour_matches_per_channel(rng):
    img = _smooth_image(20, 30, rng, channels=3)
    lut = Lut(rng.uniform(0, 29, (10, 12)), rng.uniform(0, 19, (10, 12)))
    got = remap_bilinear(img, lut)
    for c in range(3):
        np.testing.assert_allclose(got[..., c], remap_bilinear(img[..., c], lut), atol=1e-12)


@pytest.mark.opencv
def test_opencv_remap_agrees_with_the_reference_within_its_fixed_point_rounding(rng):
    img = np.clip(_smooth_image(120, 160, rng), 0, 255).astype(np.uint8)
    lut = Lut(rng.uniform(0, 159, (80, 100)), rng.uniform(0, 119, (80, 100)))
    ref = remap_bilinear(img.astype(float), lut)
    for fixed in (False, True):
        got = remap(img, lut.to_opencv(fixed_point=fixed))
        # weights quantised to 1/32 px, result rounded to 8 bits: about one grey level
        assert np.abs(got.astype(float) - ref).max() <= 1.0 + 1e-9
    assert remap(img, Lut([[np.nan]], [[np.nan]]), fill=9).item() == 9


def test_lut_source_size_marks_outside_and_to_opencv_uses_outside():
    lut = Lut([[0.0, 3.0, -0.1]], [[0.0, 2.0, 0.0]], source_size=(4, 3))
    assert lut.valid.tolist() == [[True, True, False]]
    m1, m2 = lut.to_opencv()
    assert m1.dtype == np.float32 and m1[0, 2] == OUTSIDE and m2[0, 2] == OUTSIDE
    a, b = lut.to_opencv(fixed_point=True)
    assert a.dtype == np.int16 and a.shape == (1, 3, 2)
    assert "valid=66.7%" in repr(lut)
    with pytest.raises(ValueError, match="same shape"):
        Lut(np.zeros((2, 2)), np.zeros((2, 3)))
    with pytest.raises(ValueError, match=r"\(H, W\)"):
        Lut(np.zeros(3), np.zeros(3))


def test_compose_is_exact_for_affine_inner_maps(rng):
    # inner: an affine map of the pixel grid; composing is then exact
    h, w = 40, 50
    jj, ii = np.meshgrid(np.arange(w, dtype=float), np.arange(h, dtype=float))
    A = np.array([[1.3, 0.2, 5.0], [-0.1, 0.9, 2.0]])
    inner = Lut(A[0, 0] * jj + A[0, 1] * ii + A[0, 2], A[1, 0] * jj + A[1, 1] * ii + A[1, 2])
    ox, oy = rng.uniform(0, w - 1, (20, 30)), rng.uniform(0, h - 1, (20, 30))
    comp = compose_luts(Lut(ox, oy), inner)
    np.testing.assert_allclose(comp.map_x, A[0, 0] * ox + A[0, 1] * oy + A[0, 2], atol=1e-9)
    np.testing.assert_allclose(comp.map_y, A[1, 0] * ox + A[1, 1] * oy + A[1, 2], atol=1e-9)


def test_composed_table_resamples_like_the_chain(rng):
    img = _smooth_image(80, 100, rng, channels=1)[..., 0]  # smooth, no noise
    inner = Lut(*np.meshgrid(np.linspace(2, 95, 70), np.linspace(1, 75, 60)))
    outer = Lut(rng.uniform(0, 69, (30, 40)), rng.uniform(0, 59, (30, 40)))
    two_steps = remap_bilinear(remap_bilinear(img, inner), outer)
    one_step = remap_bilinear(img, compose_luts(outer, inner))
    # both interpolate; they differ by the image's curvature over a fraction of a pixel
    assert np.abs(two_steps - one_step).max() < 1.0


def test_compose_propagates_missing_sources():
    inner = Lut([[0.0, 1.0, np.nan], [0.0, 1.0, 2.0]], [[0.0, 0.0, np.nan], [1.0, 1.0, 1.0]])
    outer = Lut([[0.5, 1.5, 1.0, 2.0, 0.0]], [[0.0, 0.0, 1.0, 0.5, 1.5]])
    comp = compose_luts(outer, inner)
    # x = 1.5 on row 0 touches the missing (0, 2); (1, 1) does not; (2, 0.5) touches it;
    # row 1.5 is outside
    assert comp.valid.tolist() == [[True, False, True, False, False]]
    np.testing.assert_allclose(comp.map_x[0, [0, 2]], [0.5, 1.0])
    with pytest.raises(TypeError, match="Lut"):
        compose_luts(outer, np.zeros((2, 2)))


def test_bilinear_sample_validity():
    v, ok = bilinear_sample(np.arange(6.0).reshape(2, 3), [2.0, 2.0000001, np.nan], [1.0, 0.0, 0.0])
    assert ok.tolist() == [True, False, False] and v[0] == 5.0
