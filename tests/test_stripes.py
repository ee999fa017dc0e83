"""Laser stripe centres (labkit.stripes): the grey-level barycentre with background and window."""

from __future__ import annotations

import numpy as np
import pytest

from labkit.stripes import stripe_centres


def _stripe_image(centres, sigma=1.5, peak=200.0, background=10.0, width=64):
    u = np.arange(width, dtype=float)
    rows = [background + peak * np.exp(-0.5 * ((u - c) / sigma) ** 2) for c in centres]
    return np.vstack(rows)


def test_sub_pixel_centres_of_sampled_gaussians(rng):
    centres = rng.uniform(10, 50, 40)
    img = _stripe_image(centres)
    out = stripe_centres(img, background=10.0, half_window=8)
    assert out.shape == (40, 2)
    np.testing.assert_array_equal(out[:, 1], np.arange(40.0))
    # the sampled barycentre of a Gaussian of 1.5 px is exact to ~1e-6 px
    assert np.abs(out[:, 0] - centres).max() < 1e-5


def test_rows_without_a_stripe_are_dropped():
    img = _stripe_image([20.0, 30.0, 40.0])
    img[1] = 10.0  # no laser in row 1
    out = stripe_centres(img, background=10.0, half_window=6)
    np.testing.assert_array_equal(out[:, 1], [0.0, 2.0])


def test_background_left_in_pulls_the_centre_to_the_bright_side():
    img = _stripe_image([30.25])
    bg = np.full(img.shape, 10.0)
    bg[0, 31:] += 40.0  # a brighter square of the target right of the stripe
    img = img - 10.0 + bg
    left_in = stripe_centres(img, background=0.0, half_window=6)[0, 0]
    laser_off = stripe_centres(img, background=bg, half_window=6)[0, 0]
    assert left_in > 30.25 + 0.5
    assert abs(laser_off - 30.25) < 1e-3


def test_window_ignores_a_reflection_elsewhere_in_the_row():
    img = _stripe_image([20.5])
    img[0, 55] = 150.0  # a glint, dimmer than the stripe
    assert abs(stripe_centres(img, background=10.0, half_window=5)[0, 0] - 20.5) < 5e-3
    whole_row = stripe_centres(img, background=10.0, half_window=64)[0, 0]
    assert whole_row > 21.5


def test_window_is_clipped_at_the_border():
    img = _stripe_image([1.0], sigma=0.8)
    out = stripe_centres(img, background=10.0, half_window=5)
    assert 0.9 < out[0, 0] < 1.1


def test_columns_axis_is_the_transpose():
    img = _stripe_image([12.3, 40.7, 33.3])
    rows = stripe_centres(img, background=10.0, half_window=6)
    cols = stripe_centres(img.T, background=10.0, half_window=6, axis="columns")
    np.testing.assert_allclose(cols, rows[:, ::-1] * [1, 1][::-1], rtol=0, atol=0)
    np.testing.assert_allclose(cols[:, 1], rows[:, 0])


def test_background_image_and_mask(rng):
    bg = rng.uniform(0, 60, (5, 64))
    img = _stripe_image([30.0] * 5, background=0.0) + bg
    out = stripe_centres(img, background=bg, half_window=8)
    assert np.abs(out[:, 0] - 30.0).max() < 1e-5
    mask = np.zeros(img.shape, bool)
    mask[:, :20] = True  # the peak is searched and weighted inside the mask only
    inside = stripe_centres(img, background=bg, half_window=8, mask=mask)
    assert np.all(inside[:, 0] < 20)


def test_rendered_bench_stripe_matches_the_true_line():
    from labkit.synthetic.galvo import make_galvo_bench

    bench = make_galvo_bench("seed")
    img = bench.render_stripe(1.0, 10.0)
    px = stripe_centres(img, background=100.0, half_window=5)
    truth = bench.stripe_pixels(1.0, 10.0, n=2000)
    order = np.argsort(truth[:, 1])
    u_true = np.interp(px[:, 1], truth[order, 1], truth[order, 0])
    err = px[:, 0] - u_true
    assert px.shape[0] > 250
    assert abs(err.mean()) < 0.01 and err.std() < 0.05


@pytest.mark.parametrize(
    ("kwargs", "exc", "match"),
    [
        ({"image": np.zeros((4, 4, 3))}, ValueError, "grey"),
        ({"image": np.zeros(4)}, ValueError, "grey"),
        ({"half_window": -1}, ValueError, "half_window"),
        ({"axis": "diagonal"}, ValueError, "axis"),
        ({"background": np.zeros((2, 2))}, ValueError, "background"),
        ({"mask": np.zeros((2, 2), bool)}, ValueError, "mask"),
        ({"image": np.full((3, 3), np.nan)}, ValueError, "NaN"),
        ({"image": np.array([["a"]])}, TypeError, "numbers"),
    ],
)
def test_bad_input_is_refused_with_a_reason(kwargs, exc, match):
    args = {"image": np.zeros((3, 3)), "background": 1.0, "half_window": 2, **kwargs}
    with pytest.raises(exc, match=match):
        stripe_centres(args.pop("image"), **args)


def test_input_is_not_modified():
    img = _stripe_image([20.0, 21.0])
    before = img.copy()
    stripe_centres(img, background=10.0, half_window=4)
    np.testing.assert_array_equal(img, before)
