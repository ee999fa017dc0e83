from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from labkit.errors import DegenerateConfigurationError
from labkit.geometry import RigidTransform
from labkit.models import BrownConrady, Equisolid, KannalaBrandt, PinholeCamera
from labkit.synthetic import (
    BACKGROUND,
    BLACK,
    WHITE,
    make_board_poses,
    make_camera,
    make_chessboard,
    make_rig_points,
    render_board_image,
    synthesize_views,
)

BOARD = make_chessboard((9, 6), 25.0)


# ----------------------------------------------------------------------------- boards
def test_chessboard_opencv_order():
    b = make_chessboard((9, 6), 2.0)
    assert b.shape == (54, 3) and b.dtype == np.float64
    np.testing.assert_array_equal(b[:9, 1], 0.0)  # first row: y = 0, x = 0, 2, ..., 16
    np.testing.assert_array_equal(b[:9, 0], np.arange(9) * 2.0)
    np.testing.assert_array_equal(b[9], [0.0, 2.0, 0.0])  # second row starts at x = 0
    np.testing.assert_array_equal(b[:, 2], 0.0)
    np.testing.assert_array_equal(make_chessboard("9x6", 2.0), b)


@pytest.mark.parametrize("bad", [(1, 6), (9,), "nine by six"])
def test_chessboard_bad_pattern(bad):
    with pytest.raises((TypeError, ValueError), match="pattern_size"):
        make_chessboard(bad)


def test_chessboard_bad_square():
    with pytest.raises(ValueError, match="square_size"):
        make_chessboard((9, 6), -1.0)


def test_rig_points_non_planar():
    p = make_rig_points((9, 6), 25.0, heights=(0, 50, 100))
    assert p.shape == (3 * 54, 3)
    np.testing.assert_array_equal(np.unique(p[:, 2]), [0.0, 50.0, 100.0])
    np.testing.assert_array_equal(p[54:108, :2], BOARD[:, :2])
    s = np.linalg.svd(p - p.mean(axis=0), compute_uv=False)
    assert s[-1] > 0.1 * s[0]  # genuinely 3-D


@pytest.mark.parametrize("heights", [(10, 10), (5,)])
def test_rig_points_planar_raises(heights):
    with pytest.raises(DegenerateConfigurationError, match="planar.*two different heights"):
        make_rig_points((9, 6), 25.0, heights=heights)


# ----------------------------------------------------------------------------- cameras
def test_make_camera_nominal():
    cam = make_camera(image_size=(800, 600), fov_deg=90)
    assert isinstance(cam, PinholeCamera)
    assert cam.fx == pytest.approx(400.0) and cam.fy == cam.fx
    assert (cam.cx, cam.cy) == (399.5, 299.5) and cam.image_size == (800, 600)
    assert cam.distortion is None


def test_make_camera_seeded_and_presets():
    a = make_camera(np.random.default_rng(5), distortion="strong")
    b = make_camera(np.random.default_rng(5), distortion="strong")
    c = make_camera(np.random.default_rng(6), distortion="strong")
    assert a == b and a != c
    assert a.distortion.k1 == pytest.approx(-0.30, rel=0.11)
    assert make_camera(distortion="mild").distortion.k1 == pytest.approx(-0.08)
    own = BrownConrady(k1=-0.2)
    assert make_camera(distortion=own).distortion is own


def test_make_camera_bad_inputs():
    with pytest.raises(ValueError, match="distortion"):
        make_camera(distortion="wobbly")
    with pytest.raises(ValueError, match="fisheye"):
        make_camera(fov_deg=190)
    with pytest.raises(TypeError, match="rng"):
        make_camera(rng="seed")


# ----------------------------------------------------------------------------- poses
def _tilt_deg(T):
    return np.degrees(np.arccos(np.clip(T.R[2, 2], -1, 1)))


def test_board_poses_visible_varied_and_reproducible():
    cam = make_camera(distortion="mild")
    poses = make_board_poses(np.random.default_rng(1), 12, board_points=BOARD, camera=cam)
    again = make_board_poses(np.random.default_rng(1), 12, board_points=BOARD, camera=cam)
    assert all(a == b for a, b in zip(poses, again, strict=True))
    assert len(poses) == 12 and all(isinstance(T, RigidTransform) for T in poses)
    tilts = np.array([_tilt_deg(T) for T in poses])
    assert np.all((tilts >= 10 - 1e-9) & (tilts <= 45 + 1e-9))
    assert np.ptp(tilts) > 10
    # the board normals point in clearly different directions (not all parallel)
    normals = np.array([T.R[:, 2] for T in poses])
    tilt_dirs = normals[:, :2] / np.linalg.norm(normals[:, :2], axis=1, keepdims=True)
    angles = np.degrees(np.arctan2(tilt_dirs[:, 1], tilt_dirs[:, 0]))
    assert np.ptp(np.sort(angles)) > 180
    dist = np.array([np.linalg.norm(T.t) for T in poses])
    assert np.ptp(dist) > 0.1 * dist.mean()
    for T in poses:  # the whole board, outer squares and margin inside the image
        assert np.all(T.apply(BOARD)[:, 2] > 0)
        rim = np.array([[-37.5, -37.5, 0], [237.5, -37.5, 0], [-37.5, 162.5, 0], [237.5, 162.5, 0]])
        q = cam.project(T.apply(np.vstack([BOARD, rim])))
        assert q.min() >= 8 and q[:, 0].max() <= 639 - 8 and q[:, 1].max() <= 479 - 8


def test_board_poses_rig_and_fisheye():
    rig = make_rig_points((9, 6), 25.0, heights=(0, 50, 100))
    cam = make_camera()
    poses = make_board_poses(0, 4, board_points=rig, camera=cam, tilt_deg=(5, 20))
    for q in synthesize_views(cam, rig, poses):
        assert q.min() >= 8 and q[:, 0].max() <= 631 and q[:, 1].max() <= 471
    fish = Equisolid(f=200.0, cx=319.5, cy=239.5)
    fposes = make_board_poses(0, 3, board_points=BOARD, camera=fish, image_size=(640, 480))
    for q in synthesize_views(fish, BOARD, fposes):
        assert np.all(np.isfinite(q)) and q[:, 0].max() < 640


def test_board_poses_inputs_unchanged():
    board = BOARD.copy()
    make_board_poses(0, 2, board_points=board, camera=make_camera())
    np.testing.assert_array_equal(board, BOARD)


def test_board_poses_impossible_raises():
    with pytest.raises(DegenerateConfigurationError, match="could not place.*larger distance"):
        make_board_poses(
            0, 1, board_points=BOARD, camera=make_camera(), distance=(10, 20), max_tries=50
        )


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"tilt_deg": (40, 10)}, "tilt_deg"),
        ({"roll_deg": (-100, 0)}, "roll_deg"),
        ({"distance": (-1, 5)}, "distance"),
    ],
)
def test_board_poses_bad_ranges(kwargs, match):
    with pytest.raises(ValueError, match=match):
        make_board_poses(0, 1, board_points=BOARD, camera=make_camera(), **kwargs)


def test_board_poses_needs_image_size():
    with pytest.raises(ValueError, match="image_size"):
        make_board_poses(0, 1, board_points=BOARD, camera=Equisolid(f=200, cx=320, cy=240))


# ----------------------------------------------------------------------------- views
def test_views_exact_without_noise():
    cam = make_camera(distortion="mild")
    poses = make_board_poses(2, 3, board_points=BOARD, camera=cam)
    views = synthesize_views(cam, BOARD, poses)
    for T, q in zip(poses, views, strict=True):
        np.testing.assert_array_equal(q, cam.project(T.apply(BOARD)))


def test_views_noise_level(rng):
    cam = make_camera()
    poses = make_board_poses(3, 20, board_points=BOARD, camera=cam)
    clean = np.array(synthesize_views(cam, BOARD, poses))
    noisy = np.array(synthesize_views(cam, BOARD, poses, noise_px=0.5, rng=rng))
    err = (noisy - clean).ravel()
    n = err.size  # 2160 samples: the std estimate is within 5 sigma of 0.5
    assert abs(err.std() - 0.5) < 5 * 0.5 / np.sqrt(2 * n)
    assert abs(err.mean()) < 5 * 0.5 / np.sqrt(n)


def test_views_bad_inputs():
    cam = make_camera()
    T = RigidTransform(np.eye(3), [0, 0, 500.0])
    with pytest.raises(ValueError, match="needs `rng`"):
        synthesize_views(cam, BOARD, [T], noise_px=1.0)
    with pytest.raises(TypeError, match=r"poses\[0\]"):
        synthesize_views(cam, BOARD, [np.eye(4)])
    with pytest.raises(ValueError, match=r"board_points.*\(N, 3\)"):
        synthesize_views(cam, BOARD[:, :2], [T])


# ----------------------------------------------------------------------------- rendering
def _checker_at_truth(img, corners, pattern=(9, 6)):
    """At every true corner, the diagonals of the four squares have opposite shades."""
    c, r = pattern
    G = corners.reshape(r, c, 2)
    u = np.gradient(G, axis=1).reshape(-1, 2)
    v = np.gradient(G, axis=0).reshape(-1, 2)
    p = corners

    def sample(q):
        x, y = np.rint(q).astype(int).T
        return img[y, x].astype(float)

    a, b = sample(p + 0.3 * (u + v)), sample(p - 0.3 * (u + v))
    cc, d = sample(p + 0.3 * (u - v)), sample(p - 0.3 * (u - v))
    return np.abs((a + b) - (cc + d)) / 2, np.abs(a - b), np.abs(cc - d)


@pytest.mark.parametrize(
    "camera, size",
    [
        (make_camera(distortion="strong"), None),
        (Equisolid(f=220.0, cx=320.0, cy=240.0), (640, 480)),
        (KannalaBrandt(300.0, 300.0, 320.0, 240.0, k=(0.05, -0.01, 0.0, 0.0)), (640, 480)),
    ],
)
def test_render_any_model(camera, size):
    poses = make_board_poses(4, 2, board_points=BOARD, camera=camera, image_size=size)
    for T in poses:
        img, corners = render_board_image(camera, T, (9, 6), 25.0, image_size=size)
        assert img.shape == (480, 640) and img.dtype == np.uint8
        np.testing.assert_array_equal(corners, camera.project(T.apply(BOARD)))
        contrast, s1, s2 = _checker_at_truth(img, corners)
        span = 255 * (WHITE - BLACK)
        assert np.all(contrast > 0.8 * span) and np.all(s1 < 0.1 * span) and np.all(s2 < 0.1 * span)
        # the quiet zone is white, beyond it the background
        assert round(BACKGROUND * 255) in np.unique(img)


def test_render_pixel_centre_convention():
    # fronto-parallel board with inner corner (0, 0) exactly on the centre of pixel (100, 80)
    cam = PinholeCamera(500.0, 500.0, 319.5, 239.5, image_size=(640, 480))
    z = 1000.0
    X0, Y0 = (100 - 319.5) * z / 500.0, (80 - 239.5) * z / 500.0
    T = RigidTransform(np.eye(3), [X0, Y0, z])  # square = 40 board units = 20 px
    img, corners = render_board_image(cam, T, (9, 6), 40.0)
    np.testing.assert_allclose(corners[0], [100.0, 80.0], atol=1e-9)
    mid = 255 * (BLACK + WHITE) / 2
    for y, x in [(80, 100), (79, 100), (80, 99), (85, 100), (80, 105)]:
        assert abs(int(img[y, x]) - mid) <= 2, (y, x, img[y, x])  # split in half by an edge
    # pixels fully inside a square are uniform; the square up-left of corner 0 is black
    assert abs(int(img[79, 99]) - 255 * BLACK) <= 1
    assert abs(int(img[79, 101]) - 255 * WHITE) <= 1
    assert abs(int(img[81, 99]) - 255 * WHITE) <= 1
    assert abs(int(img[81, 101]) - 255 * BLACK) <= 1


def test_render_supersampling_antialiases():
    cam = make_camera()
    T = make_board_poses(5, 1, board_points=BOARD, camera=cam)[0]
    aliased, _ = render_board_image(cam, T, (9, 6), 25.0, supersample=1)
    smooth, _ = render_board_image(cam, T, (9, 6), 25.0, supersample=4)
    levels = {round(255 * v) for v in (BLACK, WHITE, BACKGROUND)}
    assert set(np.unique(aliased)) <= levels
    assert len(set(np.unique(smooth)) - levels) > 10


def test_render_blur_noise_vignetting(rng):
    cam = make_camera()
    T = RigidTransform(np.eye(3), [-100.0, -60.0, 500.0])
    sharp, _ = render_board_image(cam, T, (9, 6), 25.0)
    blurred, _ = render_board_image(cam, T, (9, 6), 25.0, blur_px=2.0)

    def grad(im):
        return np.abs(np.diff(im.astype(float), axis=1)).max()

    assert grad(blurred) < 0.5 * grad(sharp)
    noisy, _ = render_board_image(cam, T, (9, 6), 25.0, noise_std=4.0, rng=rng)
    flat = noisy[:40, :40].astype(float)  # background corner: flat before the noise
    assert 3.0 < flat.std() < 5.0
    same_seed = np.random.default_rng(20261212)
    again, _ = render_board_image(cam, T, (9, 6), 25.0, noise_std=4.0, rng=same_seed)
    np.testing.assert_array_equal(noisy, again)
    vig, _ = render_board_image(cam, T, (9, 6), 25.0, vignetting=0.4)
    r2max = 319.5**2 + 239.5**2
    for y, x in [(0, 0), (479, 639), (240, 600), (20, 320)]:  # background pixels
        expected = sharp[y, x] * (1 - 0.4 * ((x - 319.5) ** 2 + (y - 239.5) ** 2) / r2max)
        assert abs(int(vig[y, x]) - expected) <= 1


def test_render_repeatable_and_inputs_unchanged():
    cam = make_camera(distortion="mild")
    T = make_board_poses(6, 1, board_points=BOARD, camera=cam)[0]
    R0, t0 = T.R.copy(), T.t.copy()
    a, ca = render_board_image(cam, T, (9, 6), 25.0)
    b, cb = render_board_image(dataclasses.replace(cam), T, (9, 6), 25.0)  # cache hit
    np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(ca, cb)
    np.testing.assert_array_equal(T.R, R0)
    np.testing.assert_array_equal(T.t, t0)


def test_render_board_behind_camera_is_background():
    cam = make_camera()
    img, corners = render_board_image(cam, RigidTransform(np.eye(3), [0, 0, -500.0]), (9, 6), 25.0)
    assert np.all(img == round(255 * BACKGROUND))
    assert np.all(np.isnan(corners))


@pytest.mark.parametrize(
    "kwargs, exc, match",
    [
        ({"supersample": 0}, ValueError, "supersample"),
        ({"noise_std": 2.0}, ValueError, "needs `rng`"),
        ({"vignetting": 1.0}, ValueError, "vignetting"),
        ({"blur_px": -1.0}, ValueError, "blur_px"),
    ],
)
def test_render_bad_options(kwargs, exc, match):
    cam = make_camera()
    with pytest.raises(exc, match=match):
        render_board_image(cam, RigidTransform(np.eye(3), [0, 0, 500.0]), (9, 6), 25.0, **kwargs)


def test_render_bad_pose_and_size():
    with pytest.raises(TypeError, match="T_cam_board"):
        render_board_image(make_camera(), np.eye(4), (9, 6), 25.0)
    with pytest.raises(ValueError, match="image_size"):
        render_board_image(Equisolid(f=200, cx=320, cy=240), RigidTransform(), (9, 6), 25.0)


# ----------------------------------------------------------------- poses, sky, laser
def test_look_at_points_the_camera_at_the_target(rng):
    from labkit.errors import DegenerateConfigurationError
    from labkit.synthetic import look_at

    c, target = rng.normal(size=3) * 100, rng.normal(size=3)
    T = look_at(c, target)
    p = T.apply([target])[0]
    assert abs(p[0]) < 1e-9 and abs(p[1]) < 1e-9 and p[2] > 0
    np.testing.assert_allclose(T.inverse.t, c, atol=1e-9)  # the camera centre
    # x is horizontal (z x up), y points "down" in the image
    assert abs(T.R[0] @ [0, 0, 1.0]) < 1e-12 and T.R[1] @ [0, 0, 1.0] <= 0
    with pytest.raises(DegenerateConfigurationError, match="parallel to `up`"):
        look_at([0, 0, 10.0], [0, 0, 0], up=[0, 0, 1.0])


def test_coverage_poses_fit_the_image_with_the_border():
    from labkit.synthetic import make_coverage_poses

    cam = make_camera()
    poses = make_coverage_poses(cam, (9, 6), 25.0, repeat=2)
    assert len(poses) == 18 and poses[0] == poses[1]
    board = make_chessboard((9, 6), 25.0)
    for T in poses[::2]:
        q = cam.project(board, T_cam_world=T)
        assert q.min() > 0 and q[:, 0].max() < 639 and q[:, 1].max() < 479


def test_sky_render_sampled_and_integrated_psf_carry_the_same_flux():
    from labkit.models import Equisolid
    from labkit.synthetic.sky import render_sky

    cam = Equisolid(60.0, 99.5, 99.5)
    v = [[0.0, 0.0, 1.0], [0.3, 0.1, 0.95]]
    kw = dict(noise=False, background=0.0, horizon_mask=False, psf_sigma_px=1.3)
    a = render_sky(cam, v, [1.0, 2.0], np.eye(3), (200, 200), psf="integrated", **kw)
    b = render_sky(cam, v, [1.0, 2.0], np.eye(3), (200, 200), psf="sampled", **kw)
    np.testing.assert_array_equal(a.pixels, b.pixels)
    # both put the star's flux into the image (rounding to integer DN aside)
    assert abs(a.image.sum() - a.flux.sum()) < 0.01 * a.flux.sum()
    assert abs(b.image.sum() - b.flux.sum()) < 0.01 * b.flux.sum()
    with pytest.raises(ValueError, match="psf"):
        render_sky(cam, v, [1.0, 2.0], np.eye(3), (200, 200), psf="box", **kw)


def test_stripe_truth_lies_on_the_laser_plane_and_the_target(rng):
    from labkit.geometry import R_from_euler, RigidTransform
    from labkit.models.laser import LaserPlaneModel
    from labkit.synthetic.laser import stripe_truth

    laser = LaserPlaneModel(
        RigidTransform(R_from_euler("y", [-20.0], degrees=True), [150.0, 0, 0]), 0.958
    )
    T = RigidTransform(R_from_euler("x", [10.0], degrees=True), [-100.0, -60.0, 450.0])
    for volts in (-3.0, 0.0, 2.0):
        truth = stripe_truth(laser, T, volts, (9, 6), 25.0, n=20)
        pts = truth["stripe_points_cam"]
        n, d = laser.plane_cam(volts)
        np.testing.assert_allclose(pts @ n, d, atol=1e-9)
        np.testing.assert_allclose(T.inverse.apply(pts)[:, 2], 0.0, atol=1e-9)
        assert truth["angle_deg"] == pytest.approx(volts / 0.958)
