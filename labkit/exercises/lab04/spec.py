"""Lab 04 (fisheye star posture): the specification of the graded exercises and their cases.

Six functions a student writes on the way from a star image to a posture and a depth
error: pixel -> direction (equisolid), RA/Dec -> local direction (sidereal time), Wahba
by SVD (with the determinant fix), the angular error, the residual of the joint
refinement, and the depth error of a two-station triangulation. The random star
directions of the cases are :mod:`labkit.exercises.lab04.scene`.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from labkit.calib.posture import (
    angular_errors_deg,
    equisolid_direction_from_pixel,
    equisolid_star_residuals,
    solve_wahba,
)
from labkit.diagnostics.depth import depth_error
from labkit.exercises.lab04 import mistakes as m
from labkit.exercises.lab04.scene import make_sky_directions, make_unit_vectors
from labkit.geometry import R_from_rvec
from labkit.labformat import Case, Exercise, Lab, Mistake
from labkit.labformat.answers import accept_either_sign
from labkit.sky.directions import enu_from_radec_simple

__all__ = [
    "LAB",
    "wahba_svd_reference",
    "star_residuals_reference",
    "depth_error_linear_reference",
]


def wahba_svd_reference(
    v_cam: ArrayLike, v_ref: ArrayLike, weights: ArrayLike
) -> NDArray[np.float64]:
    """Solve ``wahba_svd`` (reference): :func:`~labkit.calib.posture.solve_wahba`, method "svd".

    Examples
    --------
    >>> bool(np.allclose(wahba_svd_reference(np.eye(3), np.eye(3), np.ones(3)), np.eye(3)))
    True
    """
    return solve_wahba(v_cam, v_ref, weights, method="svd")


def star_residuals_reference(
    params: ArrayLike, pixels: ArrayLike, directions: ArrayLike
) -> NDArray[np.float64]:
    """Compute ``star_residuals`` (reference): *predicted minus measured* pixels, flattened.

    The exercise keeps its 2026 sign and argument order; the library's
    :func:`~labkit.calib.posture.equisolid_star_residuals` takes the directions first and
    returns observed minus predicted.

    Examples
    --------
    >>> m = np.array([[0.0, 0.0, 1.0]])
    >>> star_residuals_reference([0, 0, 0, 300.0, 400.0, 300.0], [[401.0, 299.0]], m)
    array([-1.,  1.])
    """
    return -equisolid_star_residuals(params, directions, pixels)


def depth_error_linear_reference(
    range_km: float, baseline_km: float, angular_error_deg: float
) -> float:
    """Solve ``stereo_depth_error`` (reference): first order, ``(R^2 + b^2) / b * delta``.

    Examples
    --------
    >>> round(depth_error_linear_reference(100.0, 3.0, 0.84), 2)
    48.91
    """
    return depth_error(range_km, baseline_km, angular_error_deg, kind="linear")


# ------------------------------------------------------------------- 1: pixel -> direction


def _pix_public() -> Sequence[Case]:
    f, cx, cy = 280.0, 399.5, 399.5
    q = np.array(
        [
            [399.5, 399.5],
            [399.5 + 2 * f * np.sin(np.pi / 4), 399.5],
            [399.5, 399.5 - 2 * f * np.sin(np.pi / 8)],
            [500.0, 300.0],
        ]
    )
    return (Case(args=(q, f, cx, cy), label="centre, horizon east, 45 deg up the image, one more"),)


def _pix_hidden(rng: np.random.Generator) -> Sequence[Case]:
    cases = []
    for _ in range(3):
        f = float(rng.uniform(150, 600))
        cx, cy = (float(v) for v in rng.uniform(200, 1000, 2))
        n = int(rng.integers(5, 40))
        v = make_sky_directions(rng, n, 95.0)
        th = np.arctan2(np.hypot(v[:, 0], v[:, 1]), v[:, 2])
        r = 2 * f * np.sin(th / 2)
        ph = np.arctan2(v[:, 1], v[:, 0])
        q = np.column_stack([cx + r * np.cos(ph), cy + r * np.sin(ph)])
        cases.append(
            Case(
                args=(q, f, cx, cy),
                category="a random fisheye (f, centre), rays down to 5 deg below the horizon",
            )
        )
    return cases


# ------------------------------------------------------------------- 2: RA/Dec -> ENU


def _radec_public() -> Sequence[Case]:
    ra = np.array([279.2347, 37.9546, 101.2872, 213.9153])  # Vega, Polaris, Sirius, Arcturus
    dec = np.array([38.7837, 89.2641, -16.7161, 19.1824])
    return (
        Case(
            args=(ra, dec, 65.126, -147.479, 2455958.9166667),
            label="four bright stars over Poker Flat, 2012-02-01 10:00 UT",
        ),
        Case(
            args=(np.array([0.0, 90.0]), np.array([0.0, 45.0]), 0.0, 0.0, 2451545.0),
            label="J2000.0 from (0, 0)",
        ),
    )


def _radec_hidden(rng: np.random.Generator) -> Sequence[Case]:
    cases = []
    for _ in range(3):
        n = int(rng.integers(3, 30))
        cases.append(
            Case(
                args=(
                    rng.uniform(0, 360, n),
                    np.degrees(np.arcsin(rng.uniform(-1, 1, n))),
                    float(rng.uniform(-80, 80)),
                    float(rng.uniform(-180, 180)),
                    float(rng.uniform(2440000.0, 2470000.0)),
                ),
                category="random stars, site and date (1968-2050)",
            )
        )
    return cases


# ------------------------------------------------------------------- 3: Wahba by SVD


def _coplanar_case() -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    ang = np.radians([0.0, 50.0, 130.0, 200.0])
    v_ref = np.column_stack([np.cos(ang), np.sin(ang), np.zeros(4)])
    return v_ref @ R_from_rvec([0.4, -0.2, 0.9]).T, v_ref


def _mirrored_case(
    rng: np.random.Generator, n: int
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Directions measured through a mirrored image (a flipped axis): U V^T is a reflection."""
    v_ref = make_unit_vectors(rng, n)
    M = np.diag([1.0, -1.0, 1.0]) @ R_from_rvec(rng.normal(size=3))
    return v_ref @ M.T, v_ref


def _wahba_public() -> Sequence[Case]:
    rng = np.random.default_rng(4)
    v_ref = make_unit_vectors(rng, 10)
    v_cam = v_ref @ R_from_rvec([0.1, 0.5, -1.2]).T + 0.01 * rng.normal(size=(10, 3))
    v_cam /= np.linalg.norm(v_cam, axis=1, keepdims=True)
    vm, vr = _mirrored_case(rng, 6)
    return (
        Case(args=(v_cam, v_ref, np.ones(10)), label="10 noisy pairs, equal weights"),
        Case(
            args=(vm, vr, np.ones(6)),
            label="a mirrored image (the reflection trap)",
            requires=("determinant fix",),
        ),
        Case(
            args=(v_cam, v_ref, np.linspace(0.2, 2.0, 10)),
            label="the same pairs, unequal weights",
            requires=("weights",),
        ),
    )


def _wahba_hidden(rng: np.random.Generator) -> Sequence[Case]:
    cases = []
    for noise, category in ((0.0, "noise-free pairs"), (0.02, "noisy pairs")):
        n = int(rng.integers(4, 40))
        v_ref = make_unit_vectors(rng, n)
        v_cam = v_ref @ R_from_rvec(rng.normal(size=3)).T + noise * rng.normal(size=(n, 3))
        v_cam /= np.linalg.norm(v_cam, axis=1, keepdims=True)
        cases.append(
            Case(
                args=(v_cam, v_ref, rng.uniform(0.1, 3.0, n)),
                category=f"{category}, unequal weights",
            )
        )
    vm, vr = _mirrored_case(rng, int(rng.integers(4, 20)))
    cases.append(
        Case(
            args=(vm, vr, rng.uniform(0.5, 2.0, vr.shape[0])),
            category="a mirrored image (the reflection trap)",
            requires=("determinant fix",),
        )
    )
    vc, vr = _coplanar_case()
    cases.append(
        Case(
            args=(vc @ R_from_rvec(rng.normal(size=3)).T, vr, np.ones(4)),
            category="four directions on one great circle",
        )
    )
    return cases


# ------------------------------------------------------------------- 4: angular error


def _ang_public() -> Sequence[Case]:
    a = np.array([[1.0, 0.0, 0.0], [0.0, 2.0, 0.0], [0.0, 0.0, 1.0], [1.0, 1.0, 0.0]])
    b = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 3.0], [0.0, 0.0, -1.0], [1.0, 1.0, 0.01]])
    return (
        Case(
            args=(a, b),
            label="0, 90, 180 deg and a small angle; not all unit length",
            requires=("unit length", "obtuse angles"),
        ),
    )


def _ang_hidden(rng: np.random.Generator) -> Sequence[Case]:
    cases = []
    for scale, category in (
        (1.0, "random pairs of directions, not unit length"),
        (1e-3, "nearly parallel directions (tiny angles), not unit length"),
    ):
        n = int(rng.integers(5, 40))
        a = make_unit_vectors(rng, n) * rng.uniform(0.5, 3.0, (n, 1))
        b = a + scale * rng.normal(size=(n, 3))
        cases.append(Case(args=(a, b), category=category))
    return cases


# ------------------------------------------------------------------- 5: joint residual


def _res_case(rng: np.random.Generator, n: int, noise: float):
    rvec = np.array([0.02, -0.03, 0.0]) + np.array([0, 0, rng.uniform(-3, 3)])
    R = R_from_rvec(rvec)
    f, cx, cy = rng.uniform(200, 320), rng.uniform(380, 420), rng.uniform(380, 420)
    v_cam = make_sky_directions(rng, n)
    m = v_cam @ R
    th = np.arctan2(np.hypot(v_cam[:, 0], v_cam[:, 1]), v_cam[:, 2])
    ph = np.arctan2(v_cam[:, 1], v_cam[:, 0])
    r = 2 * f * np.sin(th / 2)
    q = np.column_stack([cx + r * np.cos(ph), cy + r * np.sin(ph)]) + noise * rng.normal(
        size=(n, 2)
    )
    params = np.array([*(rvec + 0.01 * rng.normal(size=3)), f + 2.0, cx - 1.0, cy + 1.5])
    return params, q, m


def _res_public() -> Sequence[Case]:
    m = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 0.6, 0.8]])
    q = np.array([[400.0, 400.0], [796.0, 400.0], [400.0, 489.0]])
    params, q2, m2 = _res_case(np.random.default_rng(11), 12, 0.2)
    return (
        Case(
            args=(np.array([0.0, 0.0, 0.0, 280.0, 400.0, 400.0]), q, m),
            label="R = I: zenith, horizon, 37 deg",
        ),
        Case(args=(params, q2, m2), label="12 stars, slightly wrong parameters"),
    )


def _res_hidden(rng: np.random.Generator) -> Sequence[Case]:
    return [
        Case(
            args=_res_case(rng, int(rng.integers(5, 60)), 0.3),
            category="a random posture and lens, slightly wrong parameters, 0.3 px noise",
        )
        for _ in range(3)
    ]


# ------------------------------------------------------------------- 6: depth error


def _depth_public() -> Sequence[Case]:
    return (
        Case(args=(100.0, 3.0, 0.84), label="the paper's camera A"),
        Case(args=(100.0, 3.0, 0.57), label="the paper's camera B"),
        Case(args=(110.0, 3.0, 0.01), label="after joint refinement"),
    )


def _depth_hidden(rng: np.random.Generator) -> Sequence[Case]:
    return [
        Case(
            args=(
                float(rng.uniform(80, 300)),
                float(rng.uniform(1, 20)),
                float(rng.uniform(0.001, 1.0)),
            ),
            category="a random range, baseline and angular error",
        )
        for _ in range(3)
    ]


LAB = Lab(
    number="04",
    name="fisheye_star_posture",
    title="Fisheye camera posture from stars",
    summary="An all-sky camera's posture from the stars: equisolid rays, sidereal time, "
    "Wahba's problem, a joint posture and lens fit, and what angles mean in kilometres.",
    minutes=90,
    prerequisites=("Lab 00", "Lab 02"),
    objectives=(
        "turn fisheye pixels and catalogue coordinates into directions",
        "solve Wahba's problem by SVD, with the determinant fix",
        "refine posture and lens together and read the residual field",
        "turn an angular error into a depth error, and say when first order fails",
    ),
    exercises=(
        Exercise(
            name="equisolid_pixel_to_direction",
            title="Pixel -> ray direction for the equisolid fisheye",
            points=2.0,
            reference=equisolid_direction_from_pixel,
            public_cases=_pix_public,
            hidden_cases=_pix_hidden,
            rtol=1e-9,
            atol=1e-10,
            hints=(
                "Work with d = q - (cx, cy): r = |d| is the distance from the centre, phi = "
                "atan2(dv, du).",
                "Invert r = 2 f sin(theta / 2): theta = 2 arcsin(r / (2 f)).",
                "The direction is (sin theta cos phi, sin theta sin phi, cos theta), one row "
                "per pixel: np.column_stack.",
            ),
            banned=("labkit.models.fisheye.Equisolid.unproject",),
            why="Every star measurement becomes a ray through the lens model before any "
            "posture can be solved.",
            mistakes=(
                Mistake(
                    "in_place",
                    m.equisolid_pixel_to_direction__in_place,
                    names=("in place", "`q`"),
                    note="q -= (cx, cy) shifts the caller's pixels (issue 14: the next plot's "
                    "axis ran from -299 to -9).",
                ),
                Mistake(
                    "equidistant",
                    m.equisolid_pixel_to_direction__equidistant,
                    names=("equidistant",),
                    explain="This inverts the equidistant model (theta = r / f); the "
                    "equisolid lens has r = 2 f sin(theta / 2), so theta = 2 arcsin(r / (2 f)).",
                ),
                Mistake(
                    "half_angle",
                    m.equisolid_pixel_to_direction__half_angle,
                    names=("factor 2",),
                    explain="This is theta / 2, not theta: the factor 2 in front of the "
                    "arcsin is missing, theta = 2 arcsin(r / (2 f)).",
                ),
                Mistake(
                    "atan2_swapped",
                    m.equisolid_pixel_to_direction__atan2_swapped,
                    names=("atan2",),
                    explain="This is atan2(du, dv): NumPy's arctan2 takes y first, "
                    "phi = arctan2(dv, du).",
                ),
                Mistake(
                    "y_up",
                    m.equisolid_pixel_to_direction__y_up,
                    names=("v grows downwards",),
                    explain="This takes v as growing upwards: image v grows downwards, like "
                    "the camera's y axis, so dv = v - cy.",
                ),
                Mistake(
                    "transposed", m.equisolid_pixel_to_direction__transposed, names=("transpose",)
                ),
            ),
        ),
        Exercise(
            name="radec_to_enu",
            title="RA/Dec -> east-north-up with the sidereal time",
            points=2.0,
            reference=enu_from_radec_simple,
            public_cases=_radec_public,
            hidden_cases=_radec_hidden,
            rtol=1e-9,
            atol=1e-10,
            hints=(
                "GMST (deg) = 280.46061837 + 360.98564736629 (JD - 2451545); LST = GMST + "
                "longitude.",
                "Hour angle H = LST - RA (all in degrees so far; a GMST of thousands of degrees "
                "is fine). Convert every angle to radians before np.sin / np.cos.",
                "With d = declination and phi = latitude (radians): e = -cos(d) sin(H), "
                "n = cos(phi) sin(d) - sin(phi) cos(d) cos(H), "
                "u = sin(phi) sin(d) + cos(phi) cos(d) cos(H); stack e, n, u as columns.",
            ),
            banned=(
                "labkit.sky.directions.star_directions",
                "astropy.coordinates.SkyCoord.transform_to",
            ),
            why="The reference directions of Wahba's problem come from the catalogue, the site "
            "and the clock.",
            mistakes=(
                Mistake(
                    "degrees",
                    m.radec_to_enu__degrees,
                    names=("radians",),
                    explain="This is what np.sin and np.cos give on angles in degrees: convert "
                    "every angle (hour angle, declination, latitude) with np.radians first.",
                ),
                Mistake(
                    "hour_angle_reversed",
                    m.radec_to_enu__hour_angle_reversed,
                    names=("hour angle",),
                    explain="This uses RA - LST as the hour angle, which exchanges east and "
                    "west: H = LST - RA.",
                ),
                Mistake(
                    "no_longitude",
                    m.radec_to_enu__no_longitude,
                    names=("longitude",),
                    explain="This uses the Greenwich sidereal time as the local one: "
                    "LST = GMST + longitude.",
                ),
                Mistake("neu_order", m.radec_to_enu__neu_order, names=("another order",)),
                Mistake(
                    "gmst_wrapped",
                    m.radec_to_enu__gmst_wrapped,
                    loses_points=False,
                    note="reducing the sidereal time modulo 360 deg changes no sine or cosine.",
                ),
            ),
        ),
        Exercise(
            name="wahba_svd",
            title="Wahba's problem by SVD, with the determinant fix",
            points=3.0,
            reference=wahba_svd_reference,
            public_cases=_wahba_public,
            hidden_cases=_wahba_hidden,
            rtol=1e-8,
            atol=1e-9,
            hints=(
                "Build B = sum_k w_k b_k r_k^T; with row-stacked arrays that is (w[:, None] * "
                "v_cam).T @ v_ref.",
                "With U, S, Vt = np.linalg.svd(B), U @ Vt is the best orthogonal matrix -- but "
                "it may be a reflection.",
                "R = U @ diag(1, 1, det(U) det(Vt)) @ Vt is always a rotation (det +1).",
            ),
            banned=(
                "labkit.calib.posture.solve_wahba",
                "labkit.geometry.nearest_rotation",
                "scipy.spatial.transform.Rotation.align_vectors",
            ),
            why="The posture is the rotation that best maps catalogue directions onto measured "
            "ones.",
            mistakes=(
                Mistake(
                    "no_determinant_fix",
                    m.wahba_svd__no_determinant_fix,
                    names=("reflection",),
                    lacks=("determinant fix",),
                ),
                Mistake("B_transposed", m.wahba_svd__B_transposed, names=("transpose",)),
                Mistake(
                    "weights_ignored",
                    m.wahba_svd__weights_ignored,
                    names=("weights",),
                    lacks=("weights",),
                    explain="This is the rotation with equal weights: multiply each pair by "
                    "its weight when building B.",
                ),
                Mistake(
                    "sqrt_weights",
                    m.wahba_svd__sqrt_weights,
                    names=("sqrt(w)",),
                    explain="This weights each pair by sqrt(w): Wahba's B = sum_k w_k b_k r_k^T "
                    "uses w itself (sqrt(w) is for scaling the rows of a least-squares system).",
                ),
                Mistake(
                    "normalised_weights",
                    m.wahba_svd__normalised_weights,
                    loses_points=False,
                    note="scaling every weight by the same factor does not change R.",
                ),
            ),
        ),
        Exercise(
            name="angular_error_deg",
            title="Angle between directions",
            points=1.0,
            reference=angular_errors_deg,
            public_cases=_ang_public,
            hidden_cases=_ang_hidden,
            rtol=1e-6,
            atol=1e-5,
            hints=(
                "Normalise the rows first, or use a formula that does not need unit vectors.",
                "np.arccos of a dot product slightly above 1 is NaN: clip, or better use "
                "atan2(|a x b|, a . b), accurate at all angles.",
            ),
            why="The paper's Table IV reports the mean angle between measured and predicted "
            "star directions.",
            mistakes=(
                Mistake(
                    "not_normalised",
                    m.angular_error_deg__not_normalised,
                    names=("unit length",),
                    lacks=("unit length",),
                    explain="This is arccos of the plain dot product, right only for vectors "
                    "of unit length: normalise the rows, or use atan2(|a x b|, a . b).",
                ),
                Mistake("radians", m.angular_error_deg__radians, names=("degrees are expected",)),
                Mistake(
                    "abs_dot",
                    m.angular_error_deg__abs_dot,
                    names=("90",),
                    lacks=("obtuse angles",),
                    explain="This folds every angle into 0-90 deg (an absolute value of the "
                    "dot product): directions more than 90 deg apart need the signed dot "
                    "product.",
                ),
                Mistake(
                    "arccos_clipped",
                    m.angular_error_deg__arccos_clipped,
                    loses_points=False,
                    note="arccos of the clipped dot product of normalised rows is within the "
                    "tolerance even for the tiny angles of the hidden cases.",
                ),
            ),
        ),
        Exercise(
            name="star_residuals",
            title="The joint refinement residual",
            points=3.0,
            reference=star_residuals_reference,
            public_cases=_res_public,
            hidden_cases=_res_hidden,
            rtol=1e-8,
            atol=1e-7,
            compare=accept_either_sign(rtol=1e-8, atol=1e-7),
            hints=(
                "params = (rx, ry, rz, f, cx, cy): R from the rotation vector (scipy "
                "Rotation.from_rotvec or "
                "cv2.Rodrigues), then p = directions @ R.T are the stars in the camera frame.",
                "theta = atan2(sqrt(px^2 + py^2), pz), phi = atan2(py, px), r = 2 f sin(theta "
                "/ 2).",
                "Predicted pixel (cx + r cos phi, cy + r sin phi); return (predicted - "
                "pixels).ravel().",
            ),
            banned=(
                "labkit.calib.posture.calibrate_star_posture",
                "labkit.calib.posture.equisolid_star_residuals",
                "labkit.calib.posture.posture_problem",
            ),
            why="Refining f and the centre together with R is what removes the paper's "
            "radially growing errors.",
            mistakes=(
                Mistake(
                    "observed_minus_predicted",
                    m.star_residuals__observed_minus_predicted,
                    loses_points=False,
                    note="labkit's residuals are observed - predicted (docs/conventions.md); "
                    "the 2026 reference is predicted - observed. A least-squares fit does not "
                    "care about the sign, so both are accepted.",
                ),
                Mistake(
                    "not_flattened",
                    m.star_residuals__not_flattened,
                    names=("ravel",),
                    explain="This is the (N, 2) array: least_squares wants one flat vector, "
                    "(predicted - pixels).ravel(), shape (2N,).",
                ),
                Mistake(
                    "column_major",
                    m.star_residuals__column_major,
                    names=("(u0, v0, u1, v1",),
                    explain="This is flattened column by column (all u, then all v): "
                    ".ravel() of the (N, 2) array gives the order (u0, v0, u1, v1, ...).",
                ),
                Mistake(
                    "R_transposed",
                    m.star_residuals__R_transposed,
                    names=("directions @ R.T",),
                    explain="This is what directions @ R gives (R.T m): with one direction per "
                    "row, p = R m for every row is directions @ R.T.",
                ),
                Mistake(
                    "equidistant",
                    m.star_residuals__equidistant,
                    names=("equisolid",),
                    explain="This projects with the equidistant model r = f theta; the "
                    "equisolid lens has r = 2 f sin(theta / 2).",
                ),
            ),
        ),
        Exercise(
            name="stereo_depth_error",
            title="Depth error of a two-station triangulation",
            points=1.0,
            reference=depth_error_linear_reference,
            public_cases=_depth_public,
            hidden_cases=_depth_hidden,
            rtol=1e-9,
            atol=1e-9,
            hints=(
                "angular_error_deg is in degrees; the formula needs radians: np.radians(...). "
                "(A result 57.3 times too large is this mistake.)",
                "Target straight above station A at range R; B at baseline b sees it at "
                "elevation beta = atan(R / b). R = b tan(beta), so dR = b / cos^2(beta) "
                "d(beta) = (R^2 + b^2) / b * d(beta).",
                "Return a plain number: float((R**2 + b**2) / b * delta_rad).",
            ),
            why="An angular error of a few tenths of a degree becomes tens of kilometres at "
            "100 km.",
            mistakes=(
                Mistake("degrees", m.stereo_depth_error__degrees, names=("radians",)),
                Mistake(
                    "no_b_squared",
                    m.stereo_depth_error__no_b_squared,
                    names=("b^2",),
                    explain="This is R^2 / b times the angle: keep the b^2, (R^2 + b^2) / b.",
                ),
                Mistake(
                    "exact_near",
                    m.stereo_depth_error__exact_near,
                    names=("first-order",),
                    explain="This is the exact triangulation error (B's ray tilted towards "
                    "A); the exercise asks for the first-order formula (R^2 + b^2) / b delta.",
                ),
                Mistake(
                    "baseline_over_range",
                    m.stereo_depth_error__baseline_over_range,
                    names=("(R^2 + b^2) / b",),
                    explain="This is b / R times the angle (the parallax): the range error is "
                    "(R^2 + b^2) / b times the angle.",
                ),
            ),
        ),
    ),
)
