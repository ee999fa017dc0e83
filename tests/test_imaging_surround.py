"""labkit.imaging.surround and labkit.synthetic.surround: the chain against its truth."""

import numpy as np
import pytest

from labkit.calib.ring import align_ring
from labkit.imaging.blend import feather_weights
from labkit.imaging.cylinder import cylinder_from_pixels
from labkit.imaging.lut import Lut, compose_luts, remap_bilinear
from labkit.imaging.polar import polar_map
from labkit.imaging.surround import (
    OpenCVChain,
    SurroundView,
    build_circular_view,
    build_strip_view,
    camera_sources,
    coverage,
    overlap_at_distance,
    overlap_deg,
    strip_geometry,
)
from labkit.synthetic.surround import (
    board_corners,
    make_car_rig,
    make_ring_rig,
    make_surround_scene,
    overlap_matches,
    render_surround,
    shade_rays,
)
from labkit.widgets.surround_view import draw_surround, simulate_surround


def _ring_setup(n=4, model="equidistant", radius=0.0, size=(240, 160)):
    rig = make_ring_rig(n, radius=radius, model=model, image_size=size)
    scene = make_surround_scene(rig)
    f = 60.0
    R = rig.level_rotations()
    px = overlap_matches(rig, board_corners(scene))
    cyl = [
        (
            cylinder_from_pixels(rig.cameras[k], p, f, R_cam_level=R[k]),
            cylinder_from_pixels(rig.cameras[(k + 1) % n], q, f, R_cam_level=R[(k + 1) % n]),
        )
        for k, (p, q) in enumerate(px)
    ]
    return rig, scene, f, R, align_ring(cyl)


def test_overlap_arithmetic_of_the_seed():
    yaws = [0, 90, 180, 270]
    np.testing.assert_allclose(overlap_deg(123.0, yaws), 33.0)  # the robot's four lenses
    np.testing.assert_allclose(overlap_deg(135.0, yaws), 45.0)  # the 45 degrees asked for
    np.testing.assert_allclose(overlap_deg([190, 190, 123, 123], yaws), [100, 66.5, 33, 66.5])


def test_overlaps_shrink_near_a_vehicle_and_leave_blind_spots():
    rig = make_car_rig(fov_deg=123.0)
    far, blind_far = overlap_at_distance(rig.positions, rig.yaws_deg, 123.0, distance=200.0)
    near, blind_near = overlap_at_distance(rig.positions, rig.yaws_deg, 123.0, distance=2.5)
    assert blind_far == 0.0 and np.all(far > 30.0)
    assert blind_near > 0.0 and np.all(near < far)
    cov = coverage(rig.positions, rig.yaws_deg, 123.0, distance=2.5, azimuths_deg=[0.0])
    assert cov.tolist() == [[True, False, False, False]]


def test_strip_of_a_pure_yaw_rig_matches_the_scene_rendered_on_the_cylinder():
    rig, scene, f, R, ring = _ring_setup()
    geom = strip_geometry(f, ring.period, elevation_deg=(30.0, -40.0))
    view = build_strip_view(
        rig.cameras,
        R,
        ring.affines,
        geom,
        image_sizes=[rig.image_size] * 4,
        max_theta_deg=rig.max_theta_deg,
    )
    assert view.covered.all()
    np.testing.assert_allclose(view.weights.sum(axis=0), 1.0, atol=1e-6)
    images = render_surround(rig, scene, supersample=2)
    strip = view.render(images).astype(float)
    # the truth: the strip's own rays, cast from the common centre
    X, Y = geom.grid()
    d = np.stack([np.sin(X / f), Y / f, np.cos(X / f)], axis=-1).reshape(-1, 3)
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    truth = 255.0 * shade_rays(scene, np.zeros(3), d).reshape(strip.shape)
    err = np.abs(strip - truth).mean(axis=2)
    # two interpolations (render, remap) of a textured scene: small on average
    assert np.median(err) < 4.0 and err.mean() < 8.0


def test_circular_view_is_the_polar_remap_of_the_strip():
    rig, scene, f, R, ring = _ring_setup()
    geom = strip_geometry(f, ring.period, elevation_deg=(30.0, -40.0))
    sizes = [rig.image_size] * 4
    strip = build_strip_view(rig.cameras, R, ring.affines, geom, image_sizes=sizes)
    circ = build_circular_view(
        rig.cameras,
        R,
        ring.affines,
        geom,
        size=(161, 161),
        r_inner=20.0,
        image_sizes=sizes,
        strip_weights=strip.weights,
    )
    polar = polar_map(geom.size, (161, 161), r_inner=20.0, r_outer=80.0, theta0_deg=90.0)
    for k in range(4):
        raster = compose_luts(polar, strip.luts[k])
        both = raster.valid & circ.luts[k].valid
        assert both.sum() > 100
        # analytic composition vs interpolating the strip's tables: a small fraction of a px
        dx = np.abs(raster.map_x - circ.luts[k].map_x)[both]
        assert np.percentile(dx, 99) < 0.05
    images = render_surround(rig, scene, supersample=1)
    a = circ.render(images).astype(float)
    b = remap_bilinear(strip.render(images).astype(float), polar)
    inside = polar.valid
    assert np.median(np.abs(a - b).mean(axis=2)[inside]) < 4.0


def test_render_equals_the_float_reference_weighted_sum(rng):
    lut_a = Lut(rng.uniform(0, 19, (12, 15)), rng.uniform(0, 9, (12, 15)), source_size=(20, 10))
    lut_b = Lut(rng.uniform(0, 19, (12, 15)), rng.uniform(0, 9, (12, 15)), source_size=(20, 10))
    W = feather_weights(np.stack([np.ones((12, 15), bool), np.tri(12, 15, 4, dtype=bool)]))
    view = SurroundView((lut_a, lut_b), W)
    yy, xx = np.mgrid[0:10, 0:20]
    smooth = 120 + 50 * np.sin(xx / 3.0)[..., None] * np.cos(yy / 2.0)[..., None] * [1, 0.5, -1]
    imgs = [smooth.astype(np.uint8), (255 - smooth).astype(np.uint8)]
    ref = sum(
        W[k][..., None] * remap_bilinear(imgs[k].astype(float), lut)
        for k, lut in enumerate((lut_a, lut_b))
    )
    assert np.abs(view.render(imgs).astype(float) - ref).max() <= 1.5


def test_camera_sources_of_a_turned_strip_and_validation():
    cam = make_ring_rig(2).cameras[0]
    A = [[1.0, 0, 0], [0, 1.0, 0]]
    X, Y = [[0.0, 1000.0, 100.0 + 2 * np.pi * 100.0]], [[0.0, 0.0, 0.0]]
    mx, my = camera_sources(
        cam, np.eye(3), A, X, Y, f=100.0, period=2 * np.pi * 100.0, max_theta_deg=95.0
    )
    np.testing.assert_allclose([mx[0, 0], my[0, 0]], [cam.cx, cam.cy])
    assert np.isnan(mx[0, 1])  # 1000 px = 573 deg = -147 deg: behind the field stop
    np.testing.assert_allclose(mx[0, 2], cam.cx + cam.f * 1.0)  # one turn later: 57.3 deg
    with pytest.raises(ValueError, match="one levelling rotation"):
        build_strip_view([cam], [], [], strip_geometry(100.0))
    with pytest.raises(ValueError, match="elevation_deg"):
        strip_geometry(100.0, elevation_deg=(-10.0, 10.0))


@pytest.mark.parametrize("model", ["equidistant", "kannala_brandt"])
def test_rendered_images_put_the_board_corners_where_the_model_projects_them(model):
    rig = make_ring_rig(4, model=model, image_size=(480, 320))
    scene = make_surround_scene(rig, board_distance=2.5)
    img = render_surround(rig, scene, supersample=2)[0].mean(axis=2)
    q, seen = rig.project(0, board_corners(scene)[0])
    assert seen.all()
    # at an inner corner the four neighbouring squares alternate dark and light
    u, v = np.rint(q[12]).astype(int)
    patch = img[v - 3 : v + 4, u - 3 : u + 4]
    assert patch.max() - patch.min() > 120


def test_gains_noise_and_validation():
    rig = make_ring_rig(3, image_size=(60, 40))
    scene = make_surround_scene(rig)
    a = render_surround(rig, scene, supersample=1)
    b = render_surround(rig, scene, supersample=1, gains=[1.0, 0.5, 1.0])
    assert b[1].mean() < 0.6 * a[1].mean() and np.array_equal(a[0], b[0])
    with pytest.raises(ValueError, match="gains"):
        render_surround(rig, scene, gains=[1.0, 1.0])
    with pytest.raises(ValueError, match="rng"):
        render_surround(rig, scene, noise_std=2.0)
    with pytest.raises(ValueError, match="from 2 to 12"):
        make_ring_rig(1)
    m = overlap_matches(rig, board_corners(scene), noise_px=0.5, outliers=3, rng=0)
    exact = overlap_matches(rig, board_corners(scene))
    d = np.linalg.norm(m[0][1] - exact[0][1], axis=1)
    assert (d > 5).sum() >= 2 and np.median(d) < 2


def test_explorer_simulation_readouts_follow_the_physics():
    base = simulate_surround(image_size=(96, 64), f_strip=24.0, circular_size=90)
    assert base.registered and base.seam_boards_px < 0.5
    concentric = simulate_surround(
        image_size=(96, 64), f_strip=24.0, circular_size=90, radius=0.0, wall_distance=15.0
    )
    assert concentric.seam_walls_px < 0.2 < base.seam_walls_px  # no baseline: no parallax
    tilted = simulate_surround(
        image_size=(96, 64),
        f_strip=24.0,
        circular_size=90,
        pitch_error_deg=2.0,
        global_adjustment=False,
    )
    assert abs(tilted.drift_px) > 5 * abs(base.drift_px)
    assert tilted.seam_boards_px > 2.0  # the chain puts the whole loop error on one seam
    narrow = simulate_surround(image_size=(96, 64), f_strip=24.0, circular_size=90, fov_deg=100.0)
    assert narrow.overlap_far_deg == pytest.approx(10.0) and not narrow.registered
    assert len(draw_surround(base).axes) == 2


@pytest.mark.opencv
def test_opencv_chain_gives_the_same_circular_view_as_the_composed_tables():
    rig, scene, f, R, ring = _ring_setup(size=(160, 108))
    f = 60.0
    geom = strip_geometry(f, ring.period, elevation_deg=(30.0, -40.0))
    sizes = [rig.image_size] * 4
    args = (rig.cameras, R, ring.affines, geom)
    strip = build_strip_view(*args, image_sizes=sizes, max_theta_deg=rig.max_theta_deg)
    composed = build_circular_view(
        *args,
        size=(161, 161),
        r_inner=20.0,
        image_sizes=sizes,
        strip_weights=strip.weights,
        max_theta_deg=rig.max_theta_deg,
    )
    chain = OpenCVChain(
        *args,
        size=(161, 161),
        r_inner=20.0,
        image_sizes=sizes,
        strip_weights=strip.weights,
        max_theta_deg=rig.max_theta_deg,
        half_width_deg=110.0,
    )
    images = render_surround(rig, scene, supersample=1)
    a = composed.render(images).astype(float)
    b = chain.render(images).astype(float)
    ring_px = composed.covered
    r = np.hypot(*np.mgrid[-80:81, -80:81])
    inner = ring_px & (r > 24) & (r < 76)  # away from the rims, which round differently
    # the chain interpolates three times (cylinder, strip, polar), the tables once
    assert np.median(np.abs(a - b).mean(axis=2)[inner]) < 6.0
