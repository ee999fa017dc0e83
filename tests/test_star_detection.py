"""Tests for labkit.sky.detect and the identify -> calibrate loop on rendered skies."""

from __future__ import annotations

import datetime as dt

import numpy as np
import pytest
from scipy.special import erf

from labkit.geometry import R_from_euler, rotation_angle_deg
from labkit.models import Equisolid
from labkit.sky import POKER_FLAT, load_bright_stars, star_directions
from labkit.sky.detect import detect_stars, identify_stars, match_catalog
from labkit.sky.identify import identify_and_calibrate
from labkit.sky.render import render_sky


def _spot(shape, x0, y0, flux, sigma=1.0, background=10.0):
    """Pixel-integrated Gaussian (pixel centres at integers)."""
    h, w = shape
    s2 = np.sqrt(2) * sigma
    ex = np.diff(0.5 * erf((np.arange(w + 1) - 0.5 - x0) / s2))
    ey = np.diff(0.5 * erf((np.arange(h + 1) - 0.5 - y0) / s2))
    return background + flux * np.outer(ey, ex)


@pytest.fixture(scope="module")
def night():
    stars = load_bright_stars(5.0)
    d = star_directions(stars, dt.datetime(2012, 2, 1, 10, 0, tzinfo=dt.timezone.utc), POKER_FLAT)
    R = R_from_euler("xyz", [1.0, -2.0, 30.0], degrees=True)
    cam = Equisolid(f=277.0, cx=299.3, cy=300.6)
    sky = render_sky(
        cam,
        d,
        stars.vmag,
        R,
        (600, 600),
        rng=np.random.default_rng(7),
        hr=stars.hr,
        n_hot_pixels=15,
        psf_sigma_px=1.0,
    )
    return stars, d, R, cam, sky


def test_centroid_subpixel_noise_free():
    for x0, y0 in [(20.0, 15.0), (20.3, 15.6), (20.5, 15.5), (19.81, 16.27)]:
        img = _spot((40, 40), x0, y0, 5000.0)
        det = detect_stars(img.astype(np.float32), background_tile=40)
        assert len(det) == 1
        assert np.abs(det.pixels[0] - [x0, y0]).max() < 5e-3  # 7x7 window truncation only


def test_centroid_noise_matches_theory(rng):
    sigma_psf, flux, noise = 1.2, 3000.0, 5.0
    errs = []
    for _ in range(200):
        x0, y0 = rng.uniform(18, 22, 2)
        img = _spot((40, 40), x0, y0, flux, sigma_psf, 100.0) + rng.normal(0, noise, (40, 40))
        det = detect_stars(img, background_tile=40, window=4)
        errs.append(det.pixels[0] - [x0, y0])
    rms = np.sqrt(np.mean(np.square(errs)))
    # background-limited first moment over a 9x9 window: sigma_x^2 = noise^2 sum(x^2) / F^2
    x = np.arange(-4, 5)
    expected = noise * np.sqrt(9 * np.sum(x**2)) / flux
    assert rms == pytest.approx(expected, rel=0.35)


def test_hot_pixels_rejected_stars_kept(rng):
    img = _spot((60, 60), 30.2, 30.7, 3000.0, background=100.0) + rng.normal(0, 3, (60, 60))
    img[10, 12] = 3000.0  # an isolated spike as bright as the star's peak
    img[50, 45] = 900.0
    det = detect_stars(img, background_tile=60)
    assert len(det) == 1 and det.n_hot_rejected == 2
    assert sorted(map(tuple, det.hot_pixels.astype(int).tolist())) == [(12, 10), (45, 50)]
    assert np.abs(det.pixels[0] - [30.2, 30.7]).max() < 0.05
    # a hot pixel on the star's wing is repaired, so it does not drag the centroid
    on_star = img.copy()
    on_star[31, 32] += 20000.0
    det2 = detect_stars(on_star, background_tile=60)
    assert len(det2) == 1 and det2.n_hot_rejected == 3
    assert np.abs(det2.pixels[0] - [30.2, 30.7]).max() < 0.05
    undone = detect_stars(on_star, background_tile=60, hot_pixel_ratio=0.0)
    assert np.abs(undone.pixels[0] - [30.2, 30.7]).max() > 0.3  # what the repair prevents


def test_saturation_flag_and_dtypes():
    img = _spot((60, 60), 30.4, 29.6, 2e5, 1.0, 100.0)
    sat = np.clip(img, 0, 4095).astype(np.uint16)
    det = detect_stars(sat, saturation=4095, background_tile=60)
    assert det.saturated.tolist() == [True]
    assert np.abs(det.pixels[0] - [30.4, 29.6]).max() < 0.3  # plateau still roughly centred
    u16 = np.clip(img, 0, 65535).astype(np.uint16)
    det16 = detect_stars(u16, background_tile=60)  # default saturation = dtype max
    assert det16.saturated.tolist() == [False]
    rgb8 = np.clip(img / 100 + 19.0 + np.random.default_rng(1).normal(0, 1.5, img.shape), 0, 255)
    rgb = np.repeat(rgb8.astype(np.uint8)[..., None], 3, axis=2)
    det_rgb = detect_stars(rgb, background_tile=60)
    assert len(det_rgb) == 1 and det_rgb.saturated.tolist() == [True]
    before = u16.copy()
    detect_stars(u16)
    assert np.array_equal(u16, before)
    with pytest.raises(TypeError, match="numpy array"):
        detect_stars([[1, 2], [3, 4]])
    with pytest.raises(ValueError, match="mask"):
        detect_stars(u16, mask=np.ones((5, 5), bool))


def test_detect_rendered_sky(night):
    stars, d, R, cam, sky = night
    det = detect_stars(sky.image)
    assert det.n_hot_rejected == len(sky.hot_pixels)  # also those landing on stars
    m = identify_stars(det.pixels, sky.pixels, max_distance_px=1.5)
    from scipy.spatial import cKDTree

    gap, _ = cKDTree(sky.pixels).query(sky.pixels, k=2)
    isolated = np.flatnonzero(
        (sky.vmag < 3.5) & (gap[:, 1] > 6.0)
    )  # close pairs merge into one spot
    found = np.isin(isolated, m.catalog_index)
    assert found.mean() > 0.99
    err = det.pixels[m.detection_index] - sky.pixels[m.catalog_index]
    assert np.sqrt(np.mean(np.sum(err**2, axis=1))) < 0.3
    assert np.median(np.hypot(*err.T)) < 0.1
    assert "StarDetections" in repr(det)


def test_identify_stars_rules():
    det = np.array([[10.0, 10.0], [50.0, 50.0], [90.0, 90.0], [130.0, 130.0], [132.0, 130.0]])
    pred = np.array(
        [
            [11.0, 10.0],
            [49.0, 50.5],
            [300.0, 300.0],
            [np.nan, np.nan],
            [95.0, 90.0],
            [96.0, 90.0],
            [131.0, 130.2],
        ]
    )
    m = identify_stars(det, pred, max_distance_px=8.0)
    pairs = dict(zip(m.detection_index.tolist(), m.catalog_index.tolist(), strict=False))
    assert pairs[0] == 0 and pairs[1] == 1
    assert 2 not in pairs  # 95 and 96 are both within reach: ambiguous
    assert m.n_ambiguous == 1
    assert (3 in pairs) != (4 in pairs)  # two detections, one prediction: only the mutual one
    assert len(identify_stars(det, pred, max_distance_px=0.5)) == 0
    none = identify_stars(np.zeros((0, 2)), pred)
    assert len(none) == 0


def test_match_and_calibrate_from_rough_posture(night):
    stars, d, R, cam, sky = night
    det = detect_stars(sky.image)
    R0 = R_from_euler("z", [28.0], degrees=True)  # "camera level, roughly this azimuth"
    cam0 = Equisolid(f=280.0, cx=300.0, cy=300.0)
    rough = match_catalog(cam0, d, det, R0, image_size=(600, 600), max_distance_px=15.0)
    assert rough.directions.shape == (len(rough), 3)
    res, mm = identify_and_calibrate(
        d, stars.vmag, det, camera_initial=cam0, R_initial=R0, image_size=(600, 600)
    )
    m_true = identify_stars(det.pixels, sky.pixels, max_distance_px=1.5)
    truth = dict(
        zip(m_true.detection_index.tolist(), sky.hr[m_true.catalog_index].tolist(), strict=True)
    )
    pairs = zip(mm.detection_index, mm.catalog_index, strict=True)
    ok = [truth.get(i) == stars.hr[c] for i, c in pairs]
    assert np.mean(ok) > 0.995 and len(ok) > 250
    assert rotation_angle_deg(res.R, R) < 0.01
    assert res.f == pytest.approx(277.0, abs=0.1)
    assert np.abs(res.center - [299.3, 300.6]).max() < 0.1
    assert res.rms < 0.3


def test_roll_search_finds_unknown_azimuth(night):
    stars, d, R, cam, sky = night
    det = detect_stars(sky.image)
    cam0 = Equisolid(f=280.0, cx=300.0, cy=300.0)
    R_far = R_from_euler("z", [30.0 + 137.0], degrees=True)  # turned the wrong way round
    with pytest.raises(Exception):  # noqa: B017 - without the search it fails one way or another
        res_bad, _ = identify_and_calibrate(
            d, stars.vmag, det, camera_initial=cam0, R_initial=R_far, image_size=(600, 600)
        )
        assert rotation_angle_deg(res_bad.R, R) < 0.01
    res, _ = identify_and_calibrate(
        d,
        stars.vmag,
        det,
        camera_initial=cam0,
        R_initial=R_far,
        image_size=(600, 600),
        roll_search_deg=180,
    )
    assert rotation_angle_deg(res.R, R) < 0.01
