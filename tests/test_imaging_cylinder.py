"""labkit.imaging.cylinder: Eqs. 1-4, cylinder maps for any model, levelling."""

import cv2
import numpy as np
import pytest

from labkit.errors import DegenerateConfigurationError
from labkit.imaging.cylinder import (
    cylinder_from_directions,
    cylinder_from_pixels,
    cylinder_map,
    directions_from_cylinder,
    fisheye_from_cylinder,
    fisheye_from_cylinder_as_printed,
    levelling_rotation,
    levelling_rotation_from_down,
    pinhole_map,
    pixel_grid,
    transform_rows,
)
from labkit.models import Equidistant, KannalaBrandt, PinholeCamera

#: Eqs. 1-4 against the projection of the same ray: both are a few float64 operations on
#: pixel-sized numbers, so they agree to rounding (1e-9 px is 1e-12 relative).
EXACT_PX = 1e-9


def _cyl_points(rng, f, max_angle_deg, n=400):
    """Cylinder coordinates whose rays are at most ``max_angle_deg`` off the optical axis."""
    out = []
    while sum(len(o) for o in out) < n:
        q = np.column_stack(
            [rng.uniform(-np.pi, np.pi, 4 * n) * f, rng.uniform(-3.0, 3.0, 4 * n) * f]
        )
        v = directions_from_cylinder(q, f)
        th = np.degrees(np.arccos(np.clip(v[:, 2], -1, 1)))
        out.append(q[th <= max_angle_deg])
    q = np.vstack(out)[:n]
    return np.vstack([[0.0, 0.0], q])


@pytest.mark.parametrize("f", [80.0, 302.45, 1200.0])
def test_eqs_1_to_4_equal_the_equidistant_projection_up_to_80_degrees(rng, f):
    q = _cyl_points(rng, f, 80.0)
    cam = Equidistant(f, 480.5, 321.25)
    want = cam.project(directions_from_cylinder(q, f))
    np.testing.assert_allclose(
        fisheye_from_cylinder(q, f, 480.5, 321.25), want, rtol=0, atol=EXACT_PX
    )
    # the printed form (atan of a quotient) is right in this range too
    np.testing.assert_allclose(
        fisheye_from_cylinder_as_printed(q, f, 480.5, 321.25), want, rtol=0, atol=EXACT_PX
    )


@pytest.mark.opencv
def test_eqs_1_to_4_equal_cv2_fisheye_projectpoints_with_D_zero(rng):
    f, cx, cy = 302.45, 496.64, 331.2
    q = _cyl_points(rng, f, 80.0)
    v = directions_from_cylinder(q, f)
    K = np.array([[f, 0, cx], [0, f, cy], [0, 0, 1]])
    pts, _ = cv2.fisheye.projectPoints(
        v.reshape(-1, 1, 3), np.zeros(3), np.zeros(3), K, np.zeros(4)
    )
    np.testing.assert_allclose(
        fisheye_from_cylinder(q, f, cx, cy), pts.reshape(-1, 2), atol=EXACT_PX
    )


def test_atan2_form_stays_right_beyond_90_degrees_where_the_printed_form_fails(rng):
    f = 250.0
    q = _cyl_points(rng, f, 178.0, n=2000)
    v = directions_from_cylinder(q, f)
    beyond = v[:, 2] < -1e-3  # more than 90 degrees from the axis
    assert beyond.sum() > 200
    want = Equidistant(f, 0.0, 0.0).project(v)
    got = fisheye_from_cylinder(q, f)
    np.testing.assert_allclose(got, want, atol=1e-8)
    printed = fisheye_from_cylinder_as_printed(q, f)
    r_printed, r_true = np.hypot(*printed[beyond].T), np.hypot(*want[beyond].T)
    # atan(rho / cos) = theta - pi: mirrored through the centre, at radius f (pi - theta)
    np.testing.assert_allclose(r_printed, 2 * np.pi * f / 2 - r_true, rtol=1e-9)
    assert np.all(np.sum(printed[beyond] * want[beyond], axis=1) < 0)  # the opposite side
    front = v[:, 2] > 0
    np.testing.assert_allclose(printed[front], want[front], atol=1e-8)


def test_directions_and_cylinder_coordinates_round_trip(rng):
    f = 123.0
    q = np.column_stack([rng.uniform(-np.pi, np.pi, 100) * f * 0.999, rng.normal(0, f, 100)])
    v = directions_from_cylinder(q, f)
    np.testing.assert_allclose(np.linalg.norm(v, axis=1), 1.0)
    np.testing.assert_allclose(cylinder_from_directions(v, f), q, atol=1e-9)
    np.testing.assert_allclose(cylinder_from_directions(3.0 * v, f), q, atol=1e-9)
    with pytest.raises(ValueError, match="straight up or down"):
        cylinder_from_directions([[0.0, 1.0, 0.0]], f)
    assert np.all(np.isnan(cylinder_from_directions([[0.0, -1.0, 0.0]], f, invalid="nan")))


def test_a_turn_of_the_camera_is_a_shift_of_the_cylinder_image(rng):
    f, psi = 200.0, np.radians(37.0)
    q = np.column_stack([rng.uniform(-300, 300, 50), rng.uniform(-200, 200, 50)])
    v = directions_from_cylinder(q, f)
    c, s = np.cos(psi), np.sin(psi)
    R_y = np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])
    np.testing.assert_allclose(
        cylinder_from_directions(v @ R_y.T, f), q + [f * psi, 0.0], atol=1e-9
    )


def test_levelling_rotation_conventions():
    R = levelling_rotation(25.0, 0.0)
    horizon = transform_rows([[0.0, 0.0, 1.0]], R)[0]
    assert horizon[1] < 0  # the horizon lies above the centre of a camera pitched down
    np.testing.assert_allclose(np.degrees(np.arcsin(-horizon[1])), 25.0)
    np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-15)
    Rr = levelling_rotation(0.0, 10.0)
    right = Rr @ [1.0, 0.0, 0.0]
    assert right[1] > 0  # positive roll: the horizon slopes down to the right
    for pitch, roll in [(0.0, 0.0), (30.0, 0.0), (-12.0, 5.0), (48.0, -3.0)]:
        Rl = levelling_rotation(pitch, roll)
        np.testing.assert_allclose(levelling_rotation_from_down(Rl[:, 1] * 7.0), Rl, atol=1e-12)
    with pytest.raises(DegenerateConfigurationError, match="straight up or down"):
        levelling_rotation_from_down([0.0, 0.0, 1.0])
    with pytest.raises(ValueError, match="non-zero"):
        levelling_rotation_from_down([0.0, 0.0, 0.0])


@pytest.mark.opencv
@pytest.mark.parametrize("f", [250.0, 500.0])
def test_pinhole_cylinder_map_equals_opencv_cylindrical_warper(f):
    K = np.array([[f, 0, 319.5], [0, f, 239.5], [0, 0, 1]])
    warper = cv2.PyRotationWarper("cylindrical", f)
    (x0, y0, w, h), xmap, ymap = warper.buildMaps(
        (640, 480), K.astype(np.float32), np.eye(3, dtype=np.float32)
    )
    cam = PinholeCamera(f, f, 319.5, 239.5)
    lut = cylinder_map(cam, (xmap.shape[1], xmap.shape[0]), f, centre=(-x0, -y0))
    ok = lut.valid
    assert ok.mean() > 0.99
    # OpenCV computes in float32 (sinf, cosf, a float32 K R^-1): about 1e-4 px
    np.testing.assert_allclose(lut.map_x[ok], xmap[ok], atol=1e-4)
    np.testing.assert_allclose(lut.map_y[ok], ymap[ok], atol=1e-4)


@pytest.mark.opencv
def test_pinhole_cylinder_map_with_a_levelling_rotation_equals_opencv():
    f = 300.0
    K = np.array([[f, 0, 320.0], [0, 310.0, 240.0], [0, 0, 1]])
    R_cam_level = levelling_rotation(12.0, 4.0)
    R_world_cam = R_cam_level.T.astype(np.float32)  # OpenCV's R maps camera to cylinder frame
    warper = cv2.PyRotationWarper("cylindrical", f)
    (x0, y0, w, h), xmap, ymap = warper.buildMaps((640, 480), K.astype(np.float32), R_world_cam)
    cam = PinholeCamera(f, 310.0, 320.0, 240.0)
    lut = cylinder_map(
        cam,
        (xmap.shape[1], xmap.shape[0]),
        f,
        centre=(-x0, -y0),
        R_cam_level=R_world_cam.astype(np.float64).T,
    )
    ok = lut.valid & (xmap > -0.5)
    # the rotation in float32 adds rounding of its own: about 2e-4 px at the edges
    np.testing.assert_allclose(lut.map_x[ok], xmap[ok], atol=2e-4)
    np.testing.assert_allclose(lut.map_y[ok], ymap[ok], atol=2e-4)


def test_cylinder_map_for_kannala_brandt_round_trips_through_cylinder_from_pixels():
    cam = KannalaBrandt(302.0, 320.0, 480.0, 320.0, (-0.04, 0.02, -0.02, 0.008))
    R = levelling_rotation(30.0, 2.0)
    lut = cylinder_map(cam, (300, 200), 250.0, R_cam_level=R, image_size=(960, 640))
    ok = lut.valid
    q = np.column_stack([lut.map_x[ok], lut.map_y[ok]])
    back = cylinder_from_pixels(cam, q, 250.0, R_cam_level=R)
    want = pixel_grid((300, 200)).reshape(200, 300, 2)[ok]
    np.testing.assert_allclose(back, want, atol=1e-7)


def test_field_stop_and_image_bounds_mark_pixels_without_source():
    cam = Equidistant(100.0, 199.5, 99.5)
    lut = cylinder_map(cam, (700, 3), 100.0, max_theta_deg=90.0, image_size=(400, 200))
    x = pixel_grid((700, 3))[:, 0].reshape(3, 700)[1]
    angle = np.degrees(np.abs(x) / 100.0)
    assert np.all(lut.valid[1][angle < 89.0]) and not np.any(lut.valid[1][angle > 90.5])


def test_pinhole_map_stretches_towards_90_degrees():
    cam = Equidistant(300.0, 479.5, 319.5)
    lut = pinhole_map(cam, (2001, 1), 300.0, image_size=(960, 640))
    x = np.arange(2001) - 1000.0
    theta = np.arctan(np.abs(x) / 300.0)
    np.testing.assert_allclose(np.abs(lut.map_x[0] - 479.5), 300.0 * theta, atol=1e-9)
    # the outer 100 pinhole pixels of a 2000-px-wide view cover 10 times less view than
    # the central 100: the edges are stretched
    assert (theta[1100] - theta[1000]) > 10 * (theta[-1] - theta[-101])


def test_inputs_are_not_mutated_and_validation_messages():
    q = np.array([[1.0, 2.0]])
    q0 = q.copy()
    fisheye_from_cylinder(q, 100.0)
    np.testing.assert_array_equal(q, q0)
    with pytest.raises(ValueError, match=r"shape \(N, 2\)"):
        fisheye_from_cylinder(np.zeros((3, 3)), 100.0)
    with pytest.raises(ValueError, match="f"):
        fisheye_from_cylinder(q, -1.0)
    with pytest.raises(TypeError, match="camera model"):
        cylinder_map(object(), (3, 3), 10.0)
