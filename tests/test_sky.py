"""Tests for labkit.sky: catalogue, star directions (astropy, offline), projection, rendering."""

from __future__ import annotations

import datetime as dt
import warnings

import numpy as np
import pytest

from labkit.sky import (
    POKER_FLAT,
    R_rect_enu_from_baseline,
    ReducedAccuracyWarning,
    Site,
    altaz_from_enu,
    baseline_enu,
    enu_from_altaz,
    enu_from_radec_simple,
    gmst_deg_from_jd,
    j2000_from_radec,
    jd_from_datetime,
    load_bright_stars,
    refraction_bennett_deg,
    star_directions,
)
from labkit.sky.projection import project_directions
from labkit.sky.render import render_sky

UTC = dt.timezone.utc
T_2012 = dt.datetime(2012, 2, 1, 10, 0, tzinfo=UTC)


@pytest.fixture(scope="module")
def bright():
    return load_bright_stars(3.5)


def _angle_deg(a, b):
    return np.degrees(np.arctan2(np.linalg.norm(np.cross(a, b), axis=1), (a * b).sum(axis=1)))


# ----------------------------------------------------------------------------- catalogue


def test_catalogue_loads_and_filters():
    allstars = load_bright_stars(6.5)
    assert 8000 < len(allstars) <= 9110
    assert np.all(np.diff(allstars.hr) > 0) or np.all(np.diff(allstars.hr) >= 0)
    bright = load_bright_stars(2.0)
    assert np.all(bright.vmag <= 2.0) and 40 < len(bright) < 60
    i = allstars.index_of("vega")
    assert allstars.ra_deg[i] == pytest.approx(279.2347, abs=1e-3)
    assert allstars.dec_deg[i] == pytest.approx(38.7837, abs=1e-3)
    assert allstars.vmag[i] == pytest.approx(0.03, abs=0.01)
    assert allstars.label(i) == "Vega"
    sub = allstars.subset(allstars.vmag < 1.0)
    assert len(sub) == int(np.sum(allstars.vmag < 1.0)) and "stars" in repr(sub)
    v = sub.unit_vectors_j2000()
    assert np.allclose(np.linalg.norm(v, axis=1), 1.0)
    with pytest.raises(KeyError, match="no star named"):
        allstars.index_of("Krypton")
    with pytest.raises(TypeError, match="max_magnitude"):
        load_bright_stars("bright")
    with pytest.raises(FileNotFoundError, match="pass `path=`"):
        load_bright_stars(3.0, path="no/such/bsc5.csv")


# ----------------------------------------------------------------------------- conversions


def test_unit_vector_conversions_round_trip(rng):
    alt = rng.uniform(-89, 89, 50)
    az = rng.uniform(0, 360, 50)
    a2, z2 = altaz_from_enu(enu_from_altaz(alt, az))
    assert np.allclose(a2, alt, atol=1e-10) and np.allclose(z2, az, atol=1e-9)
    v = j2000_from_radec([0.0, 90.0, 10.0], [0.0, 0.0, 90.0])
    assert np.allclose(v, [[1, 0, 0], [0, 1, 0], [0, 0, 1]], atol=1e-15)
    with pytest.raises(ValueError, match="same shape"):
        j2000_from_radec([1.0, 2.0], [1.0])


def test_gmst_simple_formula():
    # Meeus, Astronomical Algorithms, example 12.a: 1987 April 10, 0h UT -> 13h10m46.3668s
    jd = jd_from_datetime(dt.datetime(1987, 4, 10, tzinfo=UTC))
    assert jd == 2446895.5
    assert gmst_deg_from_jd(jd) == pytest.approx(15 * (13 + 10 / 60 + 46.3668 / 3600), abs=2e-4)


def test_simple_formula_geometry():
    # the celestial pole stands at altitude = latitude, due north
    v = enu_from_radec_simple([123.0], [90.0], 65.0, -147.0, 2455000.0)
    alt, az = altaz_from_enu(v)
    assert alt[0] == pytest.approx(65.0)
    assert min(az[0], 360.0 - az[0]) == pytest.approx(0.0, abs=1e-9)
    assert np.allclose(
        np.linalg.norm(
            enu_from_radec_simple([1, 50, 300], [-20, 0, 70], 40, 10, 2451545.3), axis=1
        ),
        1,
    )


# ----------------------------------------------------------------------------- astropy


def test_star_directions_basic(bright):
    d = star_directions(bright, T_2012, POKER_FLAT)
    assert d.enu.shape == (len(bright), 3) and d.j2000.shape == (len(bright), 3)
    assert np.allclose(np.linalg.norm(d.enu, axis=1), 1.0)
    assert np.allclose(d.j2000, bright.unit_vectors_j2000())
    assert d.notes == () and not d.reduced_accuracy and "full accuracy" in repr(d)
    # Polaris stands ~0.7 deg from the pole: altitude within 1 deg of the latitude
    i = bright.index_of("Polaris")
    assert abs(d.alt_deg[i] - POKER_FLAT.lat_deg) < 1.0
    # rows are the stars: an (N, 2) RA/Dec array gives the same directions
    d2 = star_directions(np.column_stack([bright.ra_deg, bright.dec_deg]), T_2012, POKER_FLAT)
    assert np.array_equal(d2.enu, d.enu)


def test_astropy_vs_simple_formula(bright):
    # at J2000 the simple formula differs only by nutation, aberration, UT1-UTC, polar motion
    t = dt.datetime(2000, 1, 1, 12, 0, tzinfo=UTC)
    d = star_directions(bright, t, POKER_FLAT, refraction=False)
    s = enu_from_radec_simple(
        bright.ra_deg, bright.dec_deg, POKER_FLAT.lat_deg, POKER_FLAT.lon_deg, jd_from_datetime(t)
    )
    assert _angle_deg(d.enu, s).max() < 0.02
    # twelve years later precession (50 arcsec/yr) dominates: ~0.17 deg
    d12 = star_directions(bright, T_2012, POKER_FLAT, refraction=False)
    s12 = enu_from_radec_simple(
        bright.ra_deg,
        bright.dec_deg,
        POKER_FLAT.lat_deg,
        POKER_FLAT.lon_deg,
        jd_from_datetime(T_2012),
    )
    err = _angle_deg(d12.enu, s12)
    assert 0.1 < np.median(err) < 0.25


def test_refraction_size_and_direction(bright):
    d0 = star_directions(bright, T_2012, POKER_FLAT, refraction=False)
    d1 = star_directions(bright, T_2012, POKER_FLAT, pressure_hpa=1000.0, temperature_c=0.0)
    up = d0.alt_deg > 8.0
    lift = d1.alt_deg[up] - d0.alt_deg[up]
    assert np.all(lift > 0)
    assert np.allclose(d1.az_deg[up], d0.az_deg[up], atol=1e-6)
    # close to Saemundsson's formula (a few percent above 8 deg)
    ref = refraction_bennett_deg(d0.alt_deg[up], pressure_hpa=1000.0, temperature_c=0.0)
    assert np.allclose(lift, ref, rtol=0.06, atol=2e-4)
    # zero pressure == no refraction
    dz = star_directions(bright, T_2012, POKER_FLAT, pressure_hpa=0.0)
    assert np.allclose(dz.enu, d0.enu, atol=1e-12)


def test_times_must_be_timezone_aware(bright):
    with pytest.raises(ValueError, match="naive datetime"):
        star_directions(bright, dt.datetime(2012, 2, 1, 10), POKER_FLAT)
    with pytest.raises(ValueError, match="naive datetime"):
        star_directions(bright, "2012-02-01T10:00:00", POKER_FLAT)
    with pytest.raises(ValueError, match="time zone"):
        star_directions(bright, np.datetime64("2012-02-01T10:00"), POKER_FLAT)
    with pytest.raises(TypeError, match="timezone-aware"):
        star_directions(bright, 2455958.9, POKER_FLAT)
    # the same instant in Alaska time gives the same directions
    akst = dt.timezone(dt.timedelta(hours=-9))
    a = star_directions(bright, T_2012.astimezone(akst), POKER_FLAT)
    b = star_directions(bright, "2012-02-01T10:00:00Z", POKER_FLAT)
    c = star_directions(bright, T_2012, POKER_FLAT)
    assert np.array_equal(a.enu, c.enu) and np.array_equal(b.enu, c.enu)
    from astropy.time import Time

    assert np.allclose(
        star_directions(bright, Time("2012-02-01T10:00:00", scale="utc"), POKER_FLAT).enu, c.enu
    )


def test_offline_and_reduced_accuracy_reported(bright, monkeypatch):
    from astropy.utils import data as astropy_data
    from astropy.utils import iers

    def no_network(*args, **kwargs):
        raise AssertionError("star_directions tried to download something")

    monkeypatch.setattr(astropy_data, "download_file", no_network)
    before = (iers.conf.auto_download, iers.conf.auto_max_age)
    far = dt.datetime(2045, 6, 1, tzinfo=UTC)
    with pytest.warns(ReducedAccuracyWarning, match="reduced accuracy"):
        d = star_directions(bright, far, POKER_FLAT)
    assert d.reduced_accuracy and any("IERS" in n for n in d.notes)
    assert np.allclose(np.linalg.norm(d.enu, axis=1), 1.0)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        quiet = star_directions(bright, far, POKER_FLAT, warn=False)
    assert quiet.notes == d.notes
    # global astropy configuration untouched
    assert (iers.conf.auto_download, iers.conf.auto_max_age) == before


def test_sites_and_rectified_frame():
    a = Site(65.126, -147.479, 500.0)
    b = Site(65.126, -147.479 + 0.0635, 510.0)
    base = baseline_enu(a, b)
    assert base[0] == pytest.approx(2981.5, abs=1.0) and abs(base[1]) < 5.0
    R = R_rect_enu_from_baseline(base)
    assert np.allclose(R @ R.T, np.eye(3)) and np.linalg.det(R) == pytest.approx(1.0)
    assert np.allclose(R @ (base / np.linalg.norm(base)), [1, 0, 0])
    assert R[1, 2] == pytest.approx(0.0, abs=1e-15)  # Y horizontal
    assert R[2, 2] > 0.99  # Z up
    from labkit.errors import DegenerateConfigurationError

    with pytest.raises(DegenerateConfigurationError, match="vertical"):
        R_rect_enu_from_baseline([0.0, 0.0, 10.0])
    with pytest.raises(ValueError, match="lat_deg"):
        Site(95.0, 0.0)
    assert np.allclose(baseline_enu((65.126, -147.479), a), [0, 0, 500.0], atol=1e-6)


# ----------------------------------------------------------------------------- projection, render


def _zenith_camera():
    from labkit.models import Equisolid

    return Equisolid(f=140.0, cx=199.5, cy=199.5)


def test_project_directions_visibility():
    cam = _zenith_camera()
    v = enu_from_altaz([90.0, 30.0, -5.0, 1.0], [0.0, 90.0, 0.0, 180.0])
    q, ok = project_directions(cam, v, np.eye(3), image_size=(400, 400), min_altitude_deg=0.0)
    assert ok.tolist() == [True, True, False, True]
    assert np.allclose(q[0], [199.5, 199.5]) and np.isnan(q[2]).all()
    # east (x) at altitude 30: theta = 60 deg, r = 2 f sin 30 = f
    assert np.allclose(q[1], [199.5 + 140.0, 199.5])
    q2, ok2 = project_directions(cam, v, np.eye(3), image_size=(300, 300))
    assert not ok2[1]


def test_render_noise_free_truth_and_flux():
    cam = _zenith_camera()
    v = enu_from_altaz([90.0, 60.0, 45.0, -3.0], [0.0, 10.0, 200.0, 0.0])
    sky = render_sky(
        cam,
        v,
        [1.0, 2.0, 3.0, 0.0],
        np.eye(3),
        (400, 400),
        noise=False,
        background=0.0,
        read_noise=0.0,
        horizon_mask=False,
        psf_sigma_px=1.2,
    )
    assert sky.pixels.shape == (3, 2) and sky.star_index.tolist() == [0, 1, 2]
    img = sky.image.astype(float)
    for (x, y), F in zip(sky.pixels, sky.flux, strict=False):
        ix, iy = int(round(x)), int(round(y))
        box = img[iy - 8 : iy + 9, ix - 8 : ix + 9]
        assert box.sum() == pytest.approx(F, rel=2e-3)
        gy, gx = np.mgrid[iy - 8 : iy + 9, ix - 8 : ix + 9]
        assert (box * gx).sum() / box.sum() == pytest.approx(x, abs=0.02)
        assert (box * gy).sum() / box.sum() == pytest.approx(y, abs=0.02)
    assert sky.flux[0] / sky.flux[1] == pytest.approx(10**0.4)


def test_render_mask_noise_hot_pixels(rng):
    cam = _zenith_camera()
    v = enu_from_altaz([80.0], [0.0])
    sky = render_sky(cam, v, [2.0], np.eye(3), (400, 400), rng=rng, n_hot_pixels=5)
    assert sky.hot_pixels.shape == (5, 2)
    assert sky.image[0, 0] == 0 and not sky.mask[0, 0] and sky.mask[200, 200]
    r = np.hypot(*(np.argwhere(sky.mask)[:, ::-1] - 199.5).T).max()
    assert r == pytest.approx(140 * 2 * np.sin(np.pi / 4), abs=1.5)  # the horizon circle
    bg = sky.image[150:170, 150:170].astype(float)
    assert bg.mean() == pytest.approx(100.0, abs=3.0)
    assert bg.std() == pytest.approx(np.sqrt(100 + 25), rel=0.25)
    with pytest.raises(TypeError, match="needs `rng`"):
        render_sky(cam, v, [2.0], np.eye(3), (400, 400))
    with pytest.raises(ValueError, match="vmag"):
        render_sky(cam, v, [2.0, 3.0], np.eye(3), (400, 400), noise=False)


def test_sky_chart_widget(monkeypatch):
    import ipywidgets as widgets

    from labkit.widgets import MAIN_WIDGET_CLASS
    from labkit.widgets.sky_chart import SkyChartView, sky_chart

    calls = []
    real = SkyChartView.render

    def spy(self, R, camera, **kwargs):
        calls.append((camera, kwargs.get("title_prefix", "")))  # the camera drawn
        return real(self, R, camera, **kwargs)

    monkeypatch.setattr(SkyChartView, "render", spy)

    cam = _zenith_camera()
    v = enu_from_altaz([90.0, 60.0, 45.0, 30.0], [0.0, 10.0, 200.0, 300.0])
    q, _ = project_directions(cam, v, np.eye(3))
    box = sky_chart(
        q, v, [1.0, 2.0, 3.0, 0.5], np.eye(3), cam, image_size=(400, 400), names={0: "zenith star"}
    )
    assert isinstance(box, widgets.VBox) and MAIN_WIDGET_CLASS in box._dom_classes
    sliders = [c for c in box.children if isinstance(c, widgets.FloatSlider)]
    (reset,) = [c for c in box.children if isinstance(c, widgets.Button)]
    chart = box.children[-1]
    # an Image widget, not an Output: nothing flows back to the kernel (see sky_chart's Notes)
    assert len(sliders) == 6 and isinstance(chart, widgets.Image)
    assert len(calls) == 1 and chart.value[:2] == b"\xff\xd8"  # a JPEG
    assert calls[0][1].startswith("starting guess")  # the first chart says what it shows
    first = chart.value
    sliders[3].value = 150.0  # focal length: the chart redraws with the new lens
    assert len(calls) == 2 and calls[-1][0].f == 150.0 and calls[-1][0].cx == cam.cx
    assert calls[-1][1] == "" and chart.value != first
    reset.click()  # back to the starting guess, drawn once
    assert len(calls) == 3 and calls[-1][0].f == cam.f and sliders[3].value == cam.f
    assert calls[-1][1].startswith("starting guess")
