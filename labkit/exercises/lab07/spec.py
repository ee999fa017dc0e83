"""Lab 07's specification: eight exercises from the fisheye pixel to the circular view.

1. ``cylinder_to_fisheye`` Eqs. 1-4 with ``atan2`` (2 points)
2. ``equidistant_cylinder_map`` the remap tables of a pitched equidistant camera (2)
3. ``fit_affine_lstsq`` Eq. 5 by least squares (2)
4. ``ransac_affine_samples`` RANSAC with given candidate samples, so grading is
   deterministic (3)
5. ``ring_residuals`` the ring alignment's residuals with the zero-drift closure (3)
6. ``feather_blend`` Eq. 6, row by row (2)
7. ``polar_map`` the circular view's table, Eqs. 7-8 with ``atan2`` (2)
8. ``compose_maps`` two lookup tables into one, bilinearly (2)

References are the library's own functions (:mod:`labkit.imaging`, :mod:`labkit.calib`);
the mistake catalogue is :mod:`labkit.exercises.lab07.mistakes`. A failing answer that
matches a catalogued mistake's output on the case is told which mistake it is.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from labkit.calib.affine import apply_affine, fit_affine, ransac_affine
from labkit.calib.ring import ring_residuals as _ring_residuals_lib
from labkit.exercises.lab07 import mistakes as _m
from labkit.imaging.blend import feather_blend as _feather_blend_lib
from labkit.imaging.cylinder import (
    cylinder_map,
    directions_from_cylinder,
    fisheye_from_cylinder,
    levelling_rotation,
)
from labkit.imaging.lut import Lut, compose_luts
from labkit.imaging.polar import polar_map as _polar_map_lib
from labkit.labformat import Case, Exercise, Lab, Mistake, Outcome, compare_outputs
from labkit.models import Equidistant

__all__ = [
    "LAB",
    "cylinder_to_fisheye_reference",
    "equidistant_cylinder_map_reference",
    "fit_affine_lstsq_reference",
    "ransac_affine_samples_reference",
    "ring_residuals_reference",
    "feather_blend_reference",
    "polar_map_reference",
    "compose_maps_reference",
]


# ------------------------------------------------------------------------ references
def cylinder_to_fisheye_reference(
    q_cyl: ArrayLike, f: float, cx: float, cy: float
) -> NDArray[np.float64]:
    """Solve ``cylinder_to_fisheye``: :func:`~labkit.imaging.cylinder.fisheye_from_cylinder`.

    Examples
    --------
    >>> cylinder_to_fisheye_reference([[0.0, 0.0]], 300.0, 479.5, 319.5)
    array([[479.5, 319.5]])
    """
    return fisheye_from_cylinder(q_cyl, f, cx, cy)


def equidistant_cylinder_map_reference(
    width: int, height: int, f: float, cx: float, cy: float, R_cam_level: ArrayLike
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Solve ``equidistant_cylinder_map``: :func:`~labkit.imaging.cylinder.cylinder_map`.

    Examples
    --------
    >>> mx, my = equidistant_cylinder_map_reference(3, 1, 100.0, 50.0, 40.0, np.eye(3))
    >>> mx.round(9).tolist(), my.tolist()
    ([[49.0, 50.0, 51.0]], [[40.0, 40.0, 40.0]])
    """
    lut = cylinder_map(
        Equidistant(f, cx, cy), (int(width), int(height)), f, R_cam_level=R_cam_level
    )
    return np.array(lut.map_x), np.array(lut.map_y)


def fit_affine_lstsq_reference(src: ArrayLike, dst: ArrayLike) -> NDArray[np.float64]:
    """Solve ``fit_affine_lstsq``: the ``A`` of :func:`~labkit.calib.affine.fit_affine`.

    Examples
    --------
    >>> src = [[0, 0], [1, 0], [0, 1]]
    >>> fit_affine_lstsq_reference(src, np.add(src, [5.0, 0.0])).round(12) + 0.0
    array([[1., 0., 5.],
           [0., 1., 0.]])
    """
    return fit_affine(src, dst).A


def ransac_affine_samples_reference(
    src: ArrayLike, dst: ArrayLike, samples: ArrayLike, threshold: float
) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
    """Solve ``ransac_affine_samples``: :func:`~labkit.calib.affine.ransac_affine`.

    Examples
    --------
    >>> src = np.array([[0.0, 0], [9, 0], [0, 9], [9, 9], [4, 5]])
    >>> dst = src + 2.0
    >>> dst[4] += 30.0
    >>> A, inl = ransac_affine_samples_reference(src, dst, [[0, 1, 4], [0, 1, 2]], 1.0)
    >>> inl.tolist()
    [True, True, True, True, False]
    """
    fit = ransac_affine(src, dst, threshold=threshold, samples=np.asarray(samples))
    return fit.A, np.array(fit.inliers)


def ring_residuals_reference(params: ArrayLike, matches: Any) -> NDArray[np.float64]:
    """Solve ``ring_residuals``: :func:`~labkit.calib.ring.ring_residuals`.

    Examples
    --------
    >>> p = np.array([[10.0, 0.0]])
    >>> ring_residuals_reference([1, 0, 5, 0, 1, 0, 10.0], [(p, p - [5.0, 0.0])] * 2)
    array([[0., 0.],
           [0., 0.]])
    """
    return _ring_residuals_lib(params, [(p, q) for p, q in matches])


def feather_blend_reference(
    left: ArrayLike, right: ArrayLike, left_valid: ArrayLike, right_valid: ArrayLike
) -> NDArray[np.float64]:
    """Solve ``feather_blend``: :func:`~labkit.imaging.blend.feather_blend`.

    Examples
    --------
    >>> feather_blend_reference([[1.0, 1.0]], [[3.0, 3.0]], [[1, 1]], [[0, 1]])
    array([[1., 2.]])
    """
    return _feather_blend_lib(left, right, left_valid, right_valid)


def polar_map_reference(
    strip_width: int, strip_height: int, size: int, r_inner: float, r_outer: float
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Solve ``polar_map``: :func:`~labkit.imaging.polar.polar_map`, ``-1`` outside the ring.

    Examples
    --------
    >>> mx, my = polar_map_reference(9, 3, 5, 0.5, 2.5)
    >>> mx[2].tolist()
    [4.0, 4.0, -1.0, 0.0, 0.0]
    """
    lut = _polar_map_lib(
        (int(strip_width), int(strip_height)),
        (int(size), int(size)),
        r_inner=r_inner,
        r_outer=r_outer,
    )
    return np.where(lut.valid, lut.map_x, -1.0), np.where(lut.valid, lut.map_y, -1.0)


def compose_maps_reference(
    outer_x: ArrayLike, outer_y: ArrayLike, inner_x: ArrayLike, inner_y: ArrayLike
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Solve ``compose_maps``: :func:`~labkit.imaging.lut.compose_luts`, ``-1`` for none.

    Examples
    --------
    >>> ix, iy = np.meshgrid(2.0 * np.arange(3.0), np.arange(2.0))
    >>> cx, cy = compose_maps_reference([[0.5, 9.0]], [[0.0, 0.0]], ix, iy)
    >>> cx.tolist(), cy.tolist()
    ([[1.0, -1.0]], [[0.0, -1.0]])
    """
    ox = np.asarray(outer_x, dtype=float)
    oy = np.asarray(outer_y, dtype=float)
    none = (ox == -1.0) & (oy == -1.0)
    lut = compose_luts(
        Lut(np.where(none, np.nan, ox), np.where(none, np.nan, oy)),
        Lut(np.asarray(inner_x, dtype=float), np.asarray(inner_y, dtype=float)),
    )
    return np.where(lut.valid, lut.map_x, -1.0), np.where(lut.valid, lut.map_y, -1.0)


# ------------------------------------------------------------------------ catalogue
_CATALOGUE: dict[str, tuple[Mistake, ...]] = {
    "cylinder_to_fisheye": (
        Mistake(
            "atan_quotient",
            _m.cylinder_to_fisheye__atan_quotient,
            names=("arctan2", "90"),
            explain=(
                "Right up to 90 degrees from the optical axis, wrong beyond: tan^-1(rho / cos(x_q /"
                " f)) (Eq. 3 as printed) loses the quadrant when cos < 0; use np.arctan2(rho, "
                "np.cos(x_q / f))."
            ),
        ),
        Mistake(
            "no_principal_point",
            _m.cylinder_to_fisheye__no_principal_point,
            names=("principal point",),
            explain=(
                "The shape of the answer is right but it is centred on (0, 0): add the principal "
                "point (cx, cy) to (x_f, y_f)."
            ),
        ),
        Mistake(
            "nan_on_the_axis",
            _m.cylinder_to_fisheye__nan_on_the_axis,
            names=("optical axis",),
            explain=(
                "On the optical axis rho = 0 and lambda = theta / rho is 0 / 0; its limit is 1 "
                "(theta ~ rho there). Divide only where rho > 0: lam = np.ones_like(rho); "
                "nz = rho > 0; lam[nz] = theta[nz] / rho[nz]."
            ),
        ),
        Mistake(
            "pinhole_instead_of_fisheye",
            _m.cylinder_to_fisheye__pinhole_instead_of_fisheye,
            names=("pinhole",),
            explain=(
                "This is a pinhole projection, r = f tan(theta); the fisheye of Eqs. 1-4 is "
                "equidistant, r = f theta (x_f = f lambda sin(x_q / f) with lambda = theta / rho)."
            ),
        ),
    ),
    "equidistant_cylinder_map": (
        Mistake(
            "rotation_transposed",
            _m.equidistant_cylinder_map__rotation_transposed,
            names=("R_cam_level",),
            explain=(
                "The map is right for R = I and wrong when the camera is pitched: R_cam_level takes"
                " level-frame rays into the camera, v_cam = R_cam_level @ d (row-stacked: d @ "
                "R_cam_level.T); you applied its transpose."
            ),
        ),
        Mistake(
            "half_pixel_centre",
            _m.equidistant_cylinder_map__half_pixel_centre,
            names=("(W - 1) / 2",),
            explain=(
                "Off by half a pixel: the middle of a W-pixel row is (W - 1) / 2 (pixel 0's centre "
                "is at 0), not W / 2."
            ),
        ),
        Mistake(
            "rotation_ignored",
            _m.equidistant_cylinder_map__rotation_ignored,
            names=("R_cam_level",),
            explain=(
                "Right only for a level camera: rotate each cylinder ray into the camera, v_cam = "
                "R_cam_level @ d, before projecting it."
            ),
        ),
        Mistake(
            "meshgrid_swapped",
            _m.equidistant_cylinder_map__meshgrid_swapped,
            names=("meshgrid",),
            explain=(
                "Columns and rows swapped: np.meshgrid(np.arange(width), np.arange(height)) gives "
                "(column, row) grids of shape (height, width); x_q comes from the columns."
            ),
        ),
    ),
    "fit_affine_lstsq": (
        Mistake(
            "inverse_direction",
            _m.fit_affine_lstsq__inverse_direction,
            names=("src", "dst"),
            explain=(
                "This maps dst onto src: fit dst ~ A [src, 1] (the design matrix is built from src,"
                " the right-hand side is dst)."
            ),
        ),
        Mistake(
            "three_points_only",
            _m.fit_affine_lstsq__three_points_only,
            names=("least squares",),
            explain=(
                "Exact through the first three correspondences and blind to the rest: solve the "
                "least squares problem over all of them (np.linalg.lstsq)."
            ),
        ),
        Mistake(
            "lstsq_layout",
            _m.fit_affine_lstsq__lstsq_layout,
            names=("transpose",),
            explain=(
                "lstsq returns a (3, 2) solution, one column per output coordinate: A is its "
                "transpose, (2, 3)."
            ),
        ),
        Mistake(
            "no_translation",
            _m.fit_affine_lstsq__no_translation,
            names=("column of ones",),
            explain=(
                "No translation: the design matrix needs a column of ones, [u, v, 1], for a13 and "
                "a23."
            ),
        ),
    ),
    "ransac_affine_samples": (
        Mistake(
            "no_refit",
            _m.ransac_affine_samples__no_refit,
            names=("least squares", "inliers"),
            explain=(
                "The inlier set is right but the map is the winning sample's exact fit: refit by "
                "least squares on all its inliers."
            ),
        ),
        Mistake(
            "squared_distance",
            _m.ransac_affine_samples__squared_distance,
            names=("threshold", "distance"),
            explain=(
                "The inliers differ: compare the distance ||dst - A src|| (pixels) with the "
                "threshold, not its square."
            ),
        ),
        Mistake(
            "last_of_equals",
            _m.ransac_affine_samples__last_of_equals,
            names=("first",),
            explain=(
                "Among samples with equally many inliers keep the first one (count > best, not >=):"
                " a later sample with as many inliers must not replace it."
            ),
        ),
        Mistake(
            "collinear_lstsq",
            _m.ransac_affine_samples__collinear_lstsq,
            names=("collinear",),
            explain=(
                "A sample of three collinear source points was not skipped: lstsq returns some "
                "map through them, right along their line only, and it won. Skip a sample when "
                "the determinant of [src[idx], 1] is ~0."
            ),
        ),
        Mistake(
            "indices",
            _m.ransac_affine_samples__indices,
            names=("boolean mask",),
            explain=(
                "The inliers came back as indices: return a boolean mask of length N, one "
                "True/False per correspondence (mask, not np.flatnonzero(mask))."
            ),
        ),
        Mistake(
            "mask_after_refit",
            _m.ransac_affine_samples__mask_after_refit,
            names=("consensus",),
            explain=(
                "Return the winning sample's consensus set (the inliers the refit used), not a mask"
                " recomputed with the refitted map."
            ),
        ),
    ),
    "ring_residuals": (
        Mistake(
            "no_full_turn",
            _m.ring_residuals__no_full_turn,
            names=("W", "turn"),
            explain=(
                "Every pair but the last is right: the last pair closes the ring on camera 0 one "
                "full turn further on, A_n = [[1, 0, W], [0, 1, 0]], not on A_0 = I."
            ),
        ),
        Mistake(
            "sign_flipped",
            _m.ring_residuals__sign_flipped,
            names=("camera k + 1",),
            explain=(
                "The sign is flipped: the residual is camera k + 1's position minus camera k's, "
                "A_{k+1}(q) - A_k(p)."
            ),
        ),
        Mistake(
            "column_major",
            _m.ring_residuals__column_major,
            names=("row by row",),
            explain=(
                "The six numbers of each map are a11 a12 a13 a21 a22 a23, row by row: A_k is "
                "params[6(k - 1):6k].reshape(2, 3) (k = 1 .. n - 1)."
            ),
        ),
        Mistake(
            "closing_minus_W",
            _m.ring_residuals__closing_minus_W,
            names=("+W",),
            explain=(
                "The closing map goes the wrong way: camera 0 comes back one full turn to the "
                "RIGHT, A_n = [[1, 0, +W], [0, 1, 0]], not -W."
            ),
        ),
        Mistake(
            "closing_pair_dropped",
            _m.ring_residuals__closing_pair_dropped,
            names=("last pair",),
            explain=(
                "The last pair (camera n - 1 back to camera 0) is missing: without it nothing ties "
                "the ring together and the drift is free."
            ),
        ),
    ),
    "feather_blend": (
        Mistake(
            "image_order",
            _m.feather_blend__image_order,
            names=("order",),
            explain=(
                "The weights ramp the wrong way: at the start of the overlap (d = 0) the output "
                "must still be the LEFT image (Eq. 6's I_2), so the right image's weight is d / l; "
                "with the order swapped the blend jumps at both ends of the overlap."
            ),
        ),
        Mistake(
            "no_half_pixel",
            _m.feather_blend__no_half_pixel,
            names=("half",),
            explain=(
                "Off by half a pixel: measure d from the overlap's border to the pixel's centre, d "
                "= x - s + 1/2, so the n weights are symmetric, (x - s + 1/2) / n."
            ),
        ),
        Mistake(
            "ramp_zero_to_one",
            _m.feather_blend__ramp_zero_to_one,
            names=("pixel centres",),
            explain=(
                "Your ramp reaches exactly 0 and 1 at the overlap's end pixels, (x - s) / (n - 1):"
                " take the weights at the pixel centres, w = (x - s + 1/2) / n, so no pixel of "
                "the overlap is only one image."
            ),
        ),
        Mistake(
            "one_run_for_all_rows",
            _m.feather_blend__one_run_for_all_rows,
            names=("each row",),
            explain=(
                "The overlap's start and length change from row to row: find them in each row (Eq. "
                "6 loops over the rows)."
            ),
        ),
        Mistake(
            "plain_average",
            _m.feather_blend__plain_average,
            names=("ramp",),
            explain=(
                "A plain average in the overlap leaves a step at both of its ends: the weights must"
                " ramp linearly across it."
            ),
        ),
    ),
    "polar_map": (
        Mistake(
            "atan_quotient",
            _m.polar_map__atan_quotient,
            names=("arctan2",),
            explain=(
                "Half of the view is mirrored: atan(y / x) (Eq. 8 as printed) cannot tell (x, y) "
                "from (-x, -y); use np.arctan2(y, x)."
            ),
        ),
        Mistake(
            "negative_angles",
            _m.polar_map__negative_angles,
            names=("2 pi",),
            explain=(
                "Columns are negative for the upper half: np.arctan2 returns angles in (-pi, pi]; "
                "wrap them into [0, 2 pi) with np.mod(theta, 2 * np.pi)."
            ),
        ),
        Mistake(
            "radius_not_flipped",
            _m.polar_map__radius_not_flipped,
            names=("outer circle",),
            explain=(
                "The sky is in the middle: the strip's top row (row 0) lies on the outer circle, "
                "row = (r_outer - r) / (r_outer - r_inner) (H - 1)."
            ),
        ),
        Mistake(
            "full_width",
            _m.polar_map__full_width,
            names=("W - 1",),
            explain=(
                "One column too many per turn: the strip's last column repeats its first, so a full"
                " turn is W - 1 column steps, column = theta / (2 pi) (W - 1)."
            ),
        ),
        Mistake(
            "half_pixel_centre",
            _m.polar_map__half_pixel_centre,
            names=("(S - 1) / 2",),
            explain=(
                "The centre is off by half a pixel: the middle of an S-pixel image is (S - 1) / 2."
            ),
        ),
    ),
    "compose_maps": (
        Mistake(
            "nearest_neighbour",
            _m.compose_maps__nearest_neighbour,
            names=("bilinear",),
            explain=(
                "Rounded to the nearest pixel: interpolate the inner maps bilinearly between the "
                "four neighbours of each outer position."
            ),
        ),
        Mistake(
            "rows_and_columns",
            _m.compose_maps__rows_and_columns,
            names=("map_y",),
            explain=(
                "Indexed [x, y]: numpy arrays are [row, column], and the row is the y position "
                "(outer map_y)."
            ),
        ),
        Mistake(
            "strict_bounds",
            _m.compose_maps__strict_bounds,
            names=("<=",),
            explain=(
                "Positions exactly on the last column or row (x = w - 1, y = h - 1) are inside "
                "the inner maps: test 0 <= x <= w - 1 and 0 <= y <= h - 1 (<=, not <)."
            ),
        ),
        Mistake(
            "shape_swapped",
            _m.compose_maps__shape_swapped,
            names=("h, w = inner_x.shape",),
            explain=(
                "Width and height swapped: an array's shape is (rows, columns), so "
                "h, w = inner_x.shape; right only for square inner maps."
            ),
        ),
        Mistake(
            "no_outside",
            _m.compose_maps__no_outside,
            names=("-1",),
            explain=(
                "Positions outside the inner maps were clamped to the edge: they have no source; "
                "write -1 in both maps there."
            ),
        ),
        Mistake(
            "wrong_order",
            _m.compose_maps__wrong_order,
            names=("outer",),
            explain=(
                "Composed the wrong way round: the result is inner(outer(p)), the inner maps "
                "sampled at the outer maps' positions."
            ),
        ),
    ),
}


def _on_axis_sentence(got: Any, case: Case) -> str:
    """Name NaN rows that are exactly the optical-axis rows of the case (rho = 0)."""
    try:
        g = np.asarray(got, dtype=float)
        q = np.asarray(case.args[0], dtype=float)
        nan = ~np.all(np.isfinite(g), axis=1)
    except (TypeError, ValueError, IndexError):
        return ""
    f = float(case.args[1])
    axis = (q[:, 1] == 0) & (np.sin(q[:, 0] / f) == 0)
    if nan.any() and np.array_equal(nan, axis):
        return (
            "NaN exactly on the optical axis (rho = 0): lambda = theta / rho is 0 / 0 there; "
            "its limit is 1. Divide only where rho > 0 (no warning): lam = np.ones_like(rho); "
            "nz = rho > 0; lam[nz] = theta[nz] / rho[nz]."
        )
    return ""


def _compare_c2f(got: Any, expected: Any, case: Case) -> Outcome:
    """Compare as usual; name NaN on the optical axis."""
    out = compare_outputs(got, expected, rtol=1e-9, atol=1e-7)
    extra = "" if out.passed else _on_axis_sentence(got, case)
    if not extra:
        return out
    return Outcome(
        False,
        f"{out.message} {extra}".strip(),
        diagnosis=f"{extra} {out.diagnosis}".strip(),
        kind=out.kind or "nan",
    )


# ------------------------------------------------------------------------ 1 cylinder
def _rays_within(
    rng: np.random.Generator, n: int, f: float, lo: float, hi: float
) -> NDArray[np.float64]:
    """``n`` cylinder points whose rays are ``lo``..``hi`` degrees from the optical axis."""
    out: list[NDArray[np.float64]] = []
    while sum(len(o) for o in out) < n:
        q = np.column_stack(
            [rng.uniform(-np.pi, np.pi, 8 * n) * f, rng.uniform(-2.5, 2.5, 8 * n) * f]
        )
        th = np.degrees(np.arccos(np.clip(directions_from_cylinder(q, f)[:, 2], -1, 1)))
        out.append(q[(th >= lo) & (th <= hi)])
    return np.vstack(out)[:n]


def _c2f_public() -> Sequence[Case]:
    f = 300.0
    rng = np.random.default_rng(70)
    basic = np.array(
        [[0.0, 0.0], [f * np.pi / 4, 0.0], [f * np.pi / 2, 0.0], [0.0, -f * np.tan(np.radians(30))]]
    )
    return (
        Case(args=(basic, f, 479.5, 319.5), label="on the axis, 45 and 90 deg right, 30 deg up"),
        Case(
            args=(_rays_within(rng, 25, 302.45, 1.0, 80.0), 302.45, 496.64, 331.2),
            label="25 rays up to 80 deg from the axis",
        ),
        Case(
            args=(_rays_within(rng, 12, 250.0, 95.0, 170.0), 250.0, 480.0, 320.0),
            label="12 rays 95 to 170 deg from the axis (a 190 deg lens sees them)",
        ),
    )


def _c2f_hidden(rng: np.random.Generator) -> Sequence[Case]:
    cases = []
    kinds = {
        0.5: "rays up to 80 deg from the optical axis",
        92.0: "rays 92 to 175 deg from the optical axis",
        0.0: "the optical axis itself and rays up to 175 deg",
    }
    for lo, hi in ((0.5, 80.0), (92.0, 175.0), (0.0, 175.0)):
        f = float(rng.uniform(150, 600))
        cx, cy = (float(v) for v in rng.uniform(200, 800, 2))
        q = _rays_within(rng, int(rng.integers(5, 40)), f, lo, hi)
        if lo == 0.0:
            q = np.vstack([[0.0, 0.0], q])
        cases.append(Case(args=(q, f, cx, cy), category=kinds[lo]))
    return cases


# ------------------------------------------------------------------------ 2 cylinder map
def _ecm_public() -> Sequence[Case]:
    return (
        Case(args=(9, 5, 100.0, 319.5, 239.5, np.eye(3)), label="9 x 5 cylinder, level camera"),
        Case(
            args=(12, 8, 5.0, 40.0, 30.0, levelling_rotation(30.0)),
            label="12 x 8, 126 deg wide, camera pitched 30 deg down",
        ),
        Case(
            args=(16, 10, 6.0, 47.5, 31.5, levelling_rotation(40.0, -5.0)),
            label="16 x 10, 143 deg wide, pitched 40 deg, rolled -5 deg",
        ),
    )


def _ecm_hidden(rng: np.random.Generator) -> Sequence[Case]:
    cases = []
    for _ in range(3):
        w, h = (int(v) for v in rng.integers(4, 24, 2))
        f = float((w - 1) / 2 / np.radians(rng.uniform(40, 120)))
        R = levelling_rotation(float(rng.uniform(-20, 60)), float(rng.uniform(-10, 10)))
        args = (w, h, f, float(rng.uniform(0, 900)), float(rng.uniform(0, 600)), R)
        cases.append(Case(args=args, category="a random size, width, pitch and roll"))
    return cases


# ------------------------------------------------------------------------ 3 affine
def _affine_pair(
    rng: np.random.Generator, n: int, noise: float, scale: float = 200.0
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    A = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]) + rng.normal(0, 0.05, (2, 3))
    A[:, 2] = rng.uniform(-2 * scale, 2 * scale, 2)
    src = rng.uniform(-scale, scale, (n, 2))
    return src, apply_affine(A, src) + noise * rng.normal(size=(n, 2))


def _fa_public() -> Sequence[Case]:
    sq = np.array([[0.0, 0.0], [40.0, 0.0], [0.0, 40.0], [40.0, 40.0]])
    rng = np.random.default_rng(73)
    return (
        Case(args=(sq, sq + [471.2, -3.0]), label="4 corners shifted by (471.2, -3): a pure shift"),
        Case(args=_affine_pair(rng, 12, 0.5), label="12 points (the paper's number), 0.5 px noise"),
        Case(args=_affine_pair(rng, 40, 1.0, scale=900.0), label="40 points, large coordinates"),
    )


def _fa_hidden(rng: np.random.Generator) -> Sequence[Case]:
    kinds = {0.0: "no noise", 0.3: "0.3 px noise", 2.0: "2 px noise, 30 or more points"}
    return [
        Case(args=_affine_pair(rng, int(rng.integers(n0, n0 + 30)), noise), category=kinds[noise])
        for n0, noise in ((4, 0.0), (8, 0.3), (30, 2.0))
    ]


# ------------------------------------------------------------------------ 4 RANSAC
def _ransac_case(
    rng: np.random.Generator,
    n: int,
    n_out: int,
    noise: float,
    k: int,
    threshold: float,
    collinear_first: bool = False,
) -> tuple[Any, ...]:
    src, dst = _affine_pair(rng, n, noise)
    if collinear_first:  # sample 0 will be these three collinear source points
        A = fit_affine(src[3:], dst[3:]).A
        src[:3] = [[-50.0, -50.0], [0.0, 0.0], [50.0, 50.0]]
        dst[:3] = apply_affine(A, src[:3])
    bad = rng.choice(np.arange(3, n) if collinear_first else n, size=n_out, replace=False)
    dst[bad] += rng.choice([-1, 1], (n_out, 2)) * rng.uniform(15, 60, (n_out, 2))
    samples = np.array([rng.choice(n, 3, replace=False) for _ in range(k)], dtype=np.int64)
    if collinear_first:
        samples[0] = [0, 1, 2]
    return src, dst, samples, threshold


def _ties_case(rng: np.random.Generator) -> tuple[Any, ...]:
    """Two motions with equally many points: the first sample's motion must win."""
    a_src, a_dst = _affine_pair(rng, 10, 0.0)
    b_src, b_dst = _affine_pair(rng, 10, 0.0)
    src, dst = np.vstack([a_src, b_src]), np.vstack([a_dst, b_dst])
    samples = np.array([[0, 1, 2], [10, 11, 12], [3, 4, 5], [13, 14, 15]], dtype=np.int64)
    return src, dst, samples, 1.0


def _collinear_wins_case() -> tuple[Any, ...]:
    """Eight matches on one line and six off it, moved differently.

    The first sample holds three of the line's points: lstsq "fits" it (right along the
    line only) and all eight line points agree with that map, more than the six of the
    real motion. Skipped as it must be, the six win.
    """
    t = np.arange(8.0)
    line = np.column_stack([10.0 * t - 30.0, 10.0 * t - 30.0])
    rng = np.random.default_rng(79)
    general = rng.uniform(-60.0, 60.0, (6, 2))
    A_line = np.array([[1.02, 0.05, 40.0], [-0.03, 0.98, -7.0]])
    A_true = np.array([[0.97, -0.04, 12.0], [0.06, 1.01, 25.0]])
    src = np.vstack([line, general])
    dst = np.vstack([apply_affine(A_line, line), apply_affine(A_true, general)])
    samples = np.array([[0, 3, 7], [8, 9, 10], [11, 12, 13], [1, 8, 12]], dtype=np.int64)
    return src, dst, samples, 1.0


def _rs_public() -> Sequence[Case]:
    rng = np.random.default_rng(74)
    return (
        Case(
            args=_ransac_case(rng, 30, 8, 0.9, 40, 2.0, collinear_first=True),
            label="30 matches, 8 wrong, 0.9 px noise, threshold 2 px, 40 samples (the first "
            "is collinear: skip it)",
        ),
        Case(args=_ransac_case(rng, 60, 25, 0.3, 80, 3.0), label="60 matches, 25 wrong"),
        Case(
            args=_ties_case(np.random.default_rng(78)),
            label="two motions of 10 matches each: samples 0 and 1 tie (keep the first)",
        ),
        Case(
            args=_collinear_wins_case(),
            label="8 matches on a line, 6 off it; sample 0 is collinear (lstsq would 'fit' "
            "it and win: skip it)",
        ),
    )


def _rs_hidden(rng: np.random.Generator) -> Sequence[Case]:
    return [
        Case(
            args=_ransac_case(
                rng, int(rng.integers(20, 70)), int(rng.integers(3, 15)), 0.4, 60, 2.0
            ),
            category="a random number of matches and of wrong ones",
        ),
        Case(
            args=_ransac_case(rng, 40, 10, 0.7, 80, 1.2),
            category="noise close to the threshold",
        ),
        Case(args=_ties_case(rng), category="two samples with equally many inliers"),
    ]


# ------------------------------------------------------------------------ 5 ring
def _ring_case(rng: np.random.Generator, n: int, noise: float) -> tuple[Any, ...]:
    f = float(rng.uniform(100, 300))
    step = 2 * np.pi * f / n
    matches = []
    for _ in range(n):
        p = np.column_stack([rng.uniform(0.3, 0.7, 8) * step, rng.uniform(-80, 80, 8)])
        matches.append((p, p - [step, 0.0] + noise * rng.normal(size=p.shape)))
    blocks = []
    for k in range(1, n):
        A = np.array([[1.0, 0.0, k * step], [0.0, 1.0, 0.0]]) + rng.normal(0, 0.01, (2, 3))
        A[:, 2] += rng.normal(0, 2.0, 2)
        blocks.append(A.reshape(-1))
    params = np.concatenate([*blocks, [2 * np.pi * f + rng.normal(0, 3.0)]])
    return params, matches


def _rr_public() -> Sequence[Case]:
    W = 2 * np.pi * 100.0
    p = np.array([[W / 4, 3.0], [W / 4 + 10.0, -20.0], [W / 4 - 5.0, 40.0]])
    exact = (np.array([1, 0, W / 2, 0, 1, 0, W]), [(p, p - [W / 2, 0.0]), (p, p - [W / 2, 0.0])])
    rng = np.random.default_rng(75)
    return (
        Case(args=exact, label="2 cameras back to back, exact maps: all residuals 0"),
        Case(args=_ring_case(rng, 4, 0.5), label="4 cameras, maps slightly off, 0.5 px noise"),
    )


def _rr_hidden(rng: np.random.Generator) -> Sequence[Case]:
    return [
        Case(args=_ring_case(rng, n, 0.3), category=f"{n} cameras")
        for n in (3, int(rng.integers(4, 7)), 2)
    ]


# ------------------------------------------------------------------------ 6 feathering
def _blend_case(rng: np.random.Generator, h: int, w: int, colour: bool = False) -> tuple[Any, ...]:
    shape = (h, w, 3) if colour else (h, w)
    ripple = 30 * np.sin(np.arange(w) / 3.0)
    L = rng.uniform(40, 120, shape) + (ripple[None, :, None] if colour else ripple[None, :])
    R = L * rng.uniform(1.1, 1.5) + rng.normal(0, 2, shape)  # brighter: a gain mismatch
    s = rng.integers(w // 4, w // 2, h)
    e = s + rng.integers(1, w // 3, h)
    cols = np.arange(w)[None, :]
    lv = cols <= e[:, None]
    rv = cols >= s[:, None]
    return L, R, lv, rv


def _fb_public() -> Sequence[Case]:
    L, R = np.full((1, 12), 100.0), np.full((1, 12), 160.0)
    lv = np.arange(12)[None] <= 7
    rv = np.arange(12)[None] >= 3
    rng = np.random.default_rng(76)
    return (
        Case(args=(L, R, lv, rv), label="one row, grey 100 then 160, overlap of 5 pixels"),
        Case(args=_blend_case(rng, 12, 40), label="12 x 40, the overlap moves from row to row"),
    )


def _fb_hidden(rng: np.random.Generator) -> Sequence[Case]:
    return [
        Case(
            args=_blend_case(rng, int(rng.integers(3, 20)), int(rng.integers(12, 60)), colour=c),
            category="a colour image" if c else "a grey image, the overlap moving row by row",
        )
        for c in (False, True, False)
    ]


# ------------------------------------------------------------------------ 7 polar map
def _pm_public() -> Sequence[Case]:
    return (
        Case(args=(9, 3, 5, 0.55, 2.45), label="strip 9 x 3 into a 5 x 5 view"),
        Case(
            args=(361, 50, 41, 5.3, 19.7), label="strip 361 x 50 (1 column per degree) into 41 x 41"
        ),
    )


def _pm_hidden(rng: np.random.Generator) -> Sequence[Case]:
    cases = []
    for _ in range(3):
        size = int(rng.integers(10, 60))
        ro = float(rng.uniform(0.3, 0.5) * size) + 0.013
        ri = float(rng.uniform(0.0, 0.5) * ro) + 0.017
        args = (int(rng.integers(20, 400)), int(rng.integers(5, 80)), size, ri, ro)
        cases.append(Case(args=args, category="a random strip, view size and ring"))
    return cases


# ------------------------------------------------------------------------ 8 compose
def _compose_case(
    rng: np.random.Generator, h: int, w: int, m: int
) -> tuple[NDArray[np.float64], ...]:
    jj, ii = np.meshgrid(np.arange(w, dtype=float), np.arange(h, dtype=float))
    inner_x = 300.0 + 12.0 * jj + 1.5 * ii + 0.8 * np.sin(ii) * jj  # smooth, not affine
    inner_y = 200.0 - 0.5 * jj + 9.0 * ii + 0.3 * jj * ii
    ox = rng.uniform(-1.5, w + 0.5, (m, m))
    oy = rng.uniform(-1.5, h + 0.5, (m, m))
    none = rng.random((m, m)) < 0.1
    ox[none] = oy[none] = -1.0
    return ox, oy, inner_x, inner_y


def _wide_compose_case() -> tuple[NDArray[np.float64], ...]:
    """Inner maps of 3 rows and 5 columns; outer positions inside only because w = 5."""
    jj, ii = np.meshgrid(np.arange(5.0), np.arange(3.0))
    ox = np.array([[0.5, 3.5, 4.0], [1.25, 2.75, 4.5], [3.0, 0.0, -1.0]])
    oy = np.array([[0.25, 1.5, 2.0], [1.75, 0.5, 1.0], [5.0, 1.0, -1.0]])
    return ox, oy, 7.0 * jj - 2.0 * ii + 0.5 * jj * ii, 50.0 + jj + 11.0 * ii


def _cm_public() -> Sequence[Case]:
    jj, ii = np.meshgrid(np.arange(3.0), np.arange(3.0))
    ox = np.array([[0.5, 1.25, 2.0], [0.0, 2.5, -1.0]])
    oy = np.array([[0.0, 1.75, 2.0], [1.0, 0.5, -1.0]])
    rng = np.random.default_rng(77)
    return (
        Case(
            args=(ox, oy, 10.0 * jj + ii, 100.0 + jj - 2.0 * ii),
            label="affine 3 x 3 inner maps; one position outside, one without source (-1)",
        ),
        Case(args=_compose_case(rng, 8, 8, 7), label="8 x 8 smooth inner maps, 7 x 7 outer"),
        Case(
            args=_wide_compose_case(),
            label="inner maps 3 rows x 5 columns (not square); positions up to x = 4, y = 2",
        ),
    )


def _cm_hidden(rng: np.random.Generator) -> Sequence[Case]:
    return [
        Case(
            args=_compose_case(rng, h, w, int(rng.integers(3, 12))),
            category="square inner maps"
            if h == w
            else "inner maps wider than tall"
            if w > h
            else "inner maps taller than wide",
        )
        for h, w in ((6, 6), (5, 9), (11, 7))
    ]


_FISHEYE_BANS = (
    "cv2.fisheye.projectPoints",
    "cv2.fisheye.distortPoints",
    "cv2.fisheye.undistortPoints",
    "cv2.fisheye.initUndistortRectifyMap",
    "cv2.fisheye.undistortImage",
    "labkit.models.fisheye.Equidistant.project",
    "labkit.models.fisheye.KannalaBrandt.project",
)

LAB = Lab(
    number="07",
    name="surround_view",
    title="Surround view from wide-angle cameras",
    summary="Stitch wide-angle cameras into a 360 degree strip and a circular view: cylinder "
    "projection, robust registration, ring closure, feathering, lookup tables.",
    minutes=150,
    prerequisites=(
        "Lab 04 (fisheye lens models)",
        "Lab 01 (least squares)",
        "Lab 02 (homographies)",
    ),
    objectives=(
        "unroll a fisheye image onto a cylinder (Eqs. 1-4, atan2) for a levelled camera",
        "register neighbouring cameras with an affine map, robustly (RANSAC)",
        "close a camera ring without drift by adjusting all maps together",
        "blend overlaps by feathering and wrap the strip into a circular view",
        "fold the whole chain into one lookup table per camera and time it",
        "say where the affine model breaks: parallax and pitch",
    ),
    exercises=(
        Exercise(
            name="cylinder_to_fisheye",
            title="Cylinder coordinates -> equidistant fisheye pixels (Eqs. 1-4, atan2)",
            points=2.0,
            reference=cylinder_to_fisheye_reference,
            public_cases=_c2f_public,
            hidden_cases=_c2f_hidden,
            rtol=1e-9,
            atol=1e-7,
            compare=_compare_c2f,
            mistakes=_CATALOGUE["cylinder_to_fisheye"],
            hints=(
                "Work with alpha = x_q / f (the azimuth) and rho = sqrt((y_q / f)^2 + "
                "sin(alpha)^2) (Eq. 4): rho is the ray's distance from the optical axis for "
                "the ray (sin alpha, y_q / f, cos alpha).",
                "theta, the angle from the optical axis, is np.arctan2(rho, np.cos(alpha)): "
                "the arctan2 form stays right beyond 90 degrees, Eq. 3's tan^-1(rho / cos) "
                "does not. lambda = theta / rho, with the limit 1 where rho = 0: lam = "
                "np.ones_like(rho); nz = rho > 0; lam[nz] = theta[nz] / rho[nz].",
                "x_f = f lambda sin(alpha), y_f = lambda y_q (Eqs. 1-2); return "
                "np.column_stack([cx + x_f, cy + y_f]).",
            ),
            banned=_FISHEYE_BANS + ("labkit.imaging.cylinder.fisheye_from_cylinder_as_printed",),
            why="Every pixel of the cylinder image looks up its colour in the fisheye image "
            "through this map; a 190 degree lens makes the beyond-90-degree case real.",
        ),
        Exercise(
            name="equidistant_cylinder_map",
            title="The remap tables of a pitched equidistant camera",
            points=2.0,
            reference=equidistant_cylinder_map_reference,
            public_cases=_ecm_public,
            hidden_cases=_ecm_hidden,
            rtol=1e-9,
            atol=1e-7,
            mistakes=_CATALOGUE["equidistant_cylinder_map"],
            hints=(
                "Build the pixel grid with jj, ii = np.meshgrid(np.arange(width), "
                "np.arange(height)) (shape (height, width)); x_q = jj - (width - 1) / 2, "
                "y_q = ii - (height - 1) / 2.",
                "The ray of a cylinder pixel in the level frame is d = (sin(x_q / f), y_q / f, "
                "cos(x_q / f)); in the camera it is R_cam_level @ d; with the rays stacked "
                "on the last axis: v = d @ R_cam_level.T.",
                "Project equidistantly: theta = arctan2(hypot(vx, vy), vz), phi = arctan2(vy, "
                "vx), map_x = cx + f theta cos(phi), map_y = cy + f theta sin(phi).",
            ),
            banned=_FISHEYE_BANS + ("labkit.imaging.cylinder.cylinder_map", "cv2.PyRotationWarper"),
            why="The offline stage of a surround view is exactly this: one table per camera, "
            "computed once, applied to every frame.",
        ),
        Exercise(
            name="fit_affine_lstsq",
            title="The affine map of Eq. 5 by least squares",
            points=2.0,
            reference=fit_affine_lstsq_reference,
            public_cases=_fa_public,
            hidden_cases=_fa_hidden,
            rtol=1e-7,
            atol=1e-7,
            mistakes=_CATALOGUE["fit_affine_lstsq"],
            hints=(
                "Each row of A is an independent least-squares problem with the same design "
                "matrix X = [u, v, 1] (one row per correspondence, built from src).",
                "sol, *_ = np.linalg.lstsq(X, dst, rcond=None) solves both at once: sol has "
                "shape (3, 2), one column per output coordinate.",
                "A = sol.T, shape (2, 3), so that dst ~ src @ A[:, :2].T + A[:, 2].",
            ),
            banned=(
                "cv2.estimateAffine2D",
                "cv2.estimateAffinePartial2D",
                "cv2.getAffineTransform",
                "labkit.calib.affine.fit_affine",
                "labkit.calib.affine.ransac_affine",
            ),
            why="The paper registers neighbouring cameras with 12 hand-picked correspondences "
            "and this fit.",
        ),
        Exercise(
            name="ransac_affine_samples",
            title="RANSAC for the affine map, with given candidate samples",
            points=3.0,
            reference=ransac_affine_samples_reference,
            public_cases=_rs_public,
            hidden_cases=_rs_hidden,
            rtol=1e-7,
            atol=1e-7,
            mistakes=_CATALOGUE["ransac_affine_samples"],
            hints=(
                "For each row idx of samples: skip it if the three src points are collinear "
                "(the determinant of [src[idx], 1] is ~0), else solve A exactly from the three "
                "correspondences.",
                "Its inliers: np.linalg.norm(dst - (src @ A[:, :2].T + A[:, 2]), axis=1) <= "
                "threshold. Keep the sample with the most inliers; on a tie keep the first.",
                "Finally refit A by least squares on the winning inliers (your "
                "fit_affine_lstsq) and return (A, inliers) with inliers the winner's mask.",
            ),
            banned=(
                "cv2.estimateAffine2D",
                "cv2.estimateAffinePartial2D",
                "labkit.calib.affine.ransac_affine",
                "labkit.calib.affine.fit_affine",
            ),
            why="Automatic matches always include wrong ones; one of them is enough to ruin a "
            "least-squares fit.",
        ),
        Exercise(
            name="ring_residuals",
            title="The ring alignment's residuals, with zero drift",
            points=3.0,
            reference=ring_residuals_reference,
            public_cases=_rr_public,
            hidden_cases=_rr_hidden,
            rtol=1e-9,
            atol=1e-8,
            mistakes=_CATALOGUE["ring_residuals"],
            hints=(
                "n = len(matches). A_0 is the identity; A_k (k = 1 .. n - 1) is "
                "params[6(k - 1):6k].reshape(2, 3); W = params[-1].",
                "Camera 0 comes back after a full turn as A_n = [[1, 0, W], [0, 1, 0]]: that "
                "is the zero-drift constraint (no vertical offset after the turn).",
                "For pair k with (p, q) = matches[k]: e = apply(A_{k+1}, q) - apply(A_k, p), "
                "apply(A, x) = x @ A[:, :2].T + A[:, 2]; np.vstack the pairs in order.",
            ),
            banned=("labkit.calib.ring.ring_residuals", "labkit.calib.ring.align_ring"),
            why="Chaining pairwise maps lets their errors add up around the ring; these "
            "residuals let the adjustment share them out instead.",
        ),
        Exercise(
            name="feather_blend",
            title="Row-wise feathering (Eq. 6)",
            points=2.0,
            reference=feather_blend_reference,
            public_cases=_fb_public,
            hidden_cases=_fb_hidden,
            rtol=1e-9,
            atol=1e-8,
            mistakes=_CATALOGUE["feather_blend"],
            hints=(
                "Start from the images where only one has content: np.where(left_valid, "
                "left, 0) + np.where(right_valid & ~left_valid, right, 0).",
                "In each row find the overlap: cols = np.flatnonzero(left_valid[r] & "
                "right_valid[r]); s, e = cols[0], cols[-1]; n = e - s + 1.",
                "There w = (x - s + 0.5) / n is the RIGHT image's weight (d / l, measured "
                "from the overlap's border to the pixel's centre): w * right + (1 - w) * left.",
            ),
            banned=(
                "labkit.imaging.blend.feather_blend",
                "labkit.imaging.blend.feather_weights",
                "cv2.detail.FeatherBlender",
            ),
            why="Neighbouring cameras never expose alike; feathering turns the step into a "
            "gentle ramp.",
        ),
        Exercise(
            name="polar_map",
            title="The circular view's lookup table (Eqs. 7-8, atan2)",
            points=2.0,
            reference=polar_map_reference,
            public_cases=_pm_public,
            hidden_cases=_pm_hidden,
            rtol=1e-9,
            atol=1e-8,
            mistakes=_CATALOGUE["polar_map"],
            hints=(
                "Pixel (row i, column j) of the S x S view is at x = j - (S - 1) / 2, "
                "y = i - (S - 1) / 2 from the centre: np.mgrid[0:S, 0:S].",
                "r = np.hypot(x, y); theta = np.mod(np.arctan2(y, x), 2 * np.pi) (Eq. 8's "
                "atan(y / x) cannot tell opposite quadrants apart).",
                "column = theta / (2 pi) (W - 1), row = (r_outer - r) / (r_outer - r_inner) "
                "(H - 1); -1 in both maps where r < r_inner or r > r_outer.",
            ),
            banned=(
                "cv2.warpPolar",
                "labkit.imaging.polar.polar_map",
                "labkit.imaging.polar.polar_coordinates",
            ),
            why="The circular view fits 360 degrees on an ordinary screen around the vehicle.",
        ),
        Exercise(
            name="compose_maps",
            title="Two lookup tables into one (bilinear)",
            points=2.0,
            reference=compose_maps_reference,
            public_cases=_cm_public,
            hidden_cases=_cm_hidden,
            rtol=1e-9,
            atol=1e-8,
            mistakes=_CATALOGUE["compose_maps"],
            hints=(
                "Valid outer positions: 0 <= x <= w - 1 and 0 <= y <= h - 1 of the inner maps "
                "(h, w = inner_x.shape); everything else (and -1) gives -1.",
                "x0 = floor(x) (at most w - 1), x1 = min(x0 + 1, w - 1), a = x - x0; the same "
                "for y. Arrays are indexed [row, column] = [y, x].",
                "Each inner map at (x, y): (1-a)(1-b) m[y0, x0] + a(1-b) m[y0, x1] + (1-a)b "
                "m[y1, x0] + ab m[y1, x1]; return (composed_x, composed_y).",
            ),
            banned=(
                "cv2.remap",
                "scipy.ndimage.map_coordinates",
                "labkit.imaging.lut.compose_luts",
                "labkit.imaging.lut.bilinear_sample",
                "labkit.imaging.lut.remap_bilinear",
            ),
            why="Composed offline, the whole chain costs one remap per camera per frame online.",
        ),
    ),
)
