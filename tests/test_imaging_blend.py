"""labkit.imaging.blend: Eq. 6 feathering, its generalisation, seam measures."""

import numpy as np
import pytest

from labkit.imaging.blend import (
    blend_images,
    feather_blend,
    feather_weights,
    overlap_runs,
    photometric_seam_error,
    seam_step,
)


def _pair(h=6, w=40, s=15, e=24):
    """Left image valid on [0, e], right on [s, w - 1]; constant values 100 and 160."""
    lv = np.zeros((h, w), bool)
    rv = np.zeros((h, w), bool)
    lv[:, : e + 1] = True
    rv[:, s:] = True
    return np.full((h, w), 100.0), np.full((h, w), 160.0), lv, rv


def test_feather_blend_is_eq_6_with_pixel_centres():
    L, R, lv, rv = _pair()
    out = feather_blend(L, R, lv, rv)
    n = 24 - 15 + 1
    w = (np.arange(15, 25) - 15 + 0.5) / n
    np.testing.assert_allclose(out[:, 15:25], np.broadcast_to(100 + 60 * w, (6, 10)))
    np.testing.assert_allclose(out[:, :15], 100.0)
    np.testing.assert_allclose(out[:, 25:], 160.0)
    # symmetric: swapping the images and mirroring the frame gives the mirrored blend
    mirrored = feather_blend(R[:, ::-1], L[:, ::-1], rv[:, ::-1], lv[:, ::-1])
    np.testing.assert_allclose(mirrored[:, ::-1], out)


def test_feathering_removes_the_step_the_wrong_order_doubles_it():
    L, R, lv, rv = _pair()
    right_order = feather_blend(L, R, lv, rv)
    wrong_order = feather_blend(R, L, rv, lv)  # "left" is really the right image
    steps_right = np.abs(np.diff(right_order[0]))
    steps_wrong = np.abs(np.diff(wrong_order[0]))
    assert steps_right.max() <= 60.0 / 10 + 1e-9  # the step spread over the 10-px run
    assert steps_wrong.max() > 50.0  # jumps at both ends of the run


def test_general_feather_weights_reduce_to_eq_6_for_two_images():
    L, R, lv, rv = _pair()
    W = feather_weights(np.stack([lv, rv]))
    np.testing.assert_allclose(W.sum(axis=0), 1.0)
    np.testing.assert_allclose(blend_images([L, R], W), feather_blend(L, R, lv, rv), atol=1e-12)


def test_feather_weights_wrap_around_a_360_strip():
    w = 21  # 20 columns per turn, the last repeats the first
    a = np.zeros((1, w), bool)
    a[0, [18, 19, 20, 0, 1, 2, 3]] = True  # straddles the ends
    b = np.zeros((1, w), bool)
    b[0, 2:10] = True
    W = feather_weights(np.stack([a, b]), wrap=True)
    assert W[0, 0, 0] == W[0, 0, 20] == 1.0  # the same column, the same weight
    assert 0 < W[0, 0, 2] < 1 and 0 < W[1, 0, 3] < 1
    no_wrap = feather_weights(np.stack([a, b]), wrap=False)
    assert no_wrap[0, 0, 0] == 1.0  # only image a there either way


def test_hard_seams_and_colour_images():
    L, R, lv, rv = _pair()
    hard = feather_weights(np.stack([lv, rv]), feather=False)
    assert set(np.unique(hard)) <= {0.0, 1.0}
    np.testing.assert_allclose(hard.sum(axis=0), 1.0)
    Lc = np.stack([L, L + 1, L + 2], axis=-1)
    Rc = np.stack([R, R + 1, R + 2], axis=-1)
    out = feather_blend(Lc, Rc, lv, rv)
    np.testing.assert_allclose(out[..., 2], feather_blend(L + 2, R + 2, lv, rv))


def test_content_outside_an_image_never_leaks_in():
    L, R, lv, rv = _pair()
    L[~lv] = np.nan
    R[~rv] = 1e9
    out = feather_blend(L, R, lv, rv)
    assert np.all(np.isfinite(out)) and out.max() <= 160.0


def test_seam_measures():
    L, R, lv, rv = _pair()
    both = lv & rv
    assert photometric_seam_error(L, R, lv, rv) == 60.0
    W_hard = feather_weights(np.stack([lv, rv]), feather=False)[1]
    W_soft = feather_weights(np.stack([lv, rv]))[1]
    assert seam_step(L, R, W_hard, both) == pytest.approx(60.0)
    assert seam_step(L, R, W_soft, both) == pytest.approx(6.0)
    with pytest.raises(ValueError, match="do not overlap"):
        photometric_seam_error(L, R, lv, np.zeros_like(rv))


def test_overlap_runs():
    assert overlap_runs([[1, 1, 0, 1]]) == [(0, 0, 1), (0, 3, 3)]
    assert overlap_runs(np.zeros((2, 3))) == []
