"""Lab 03 (distortion and calibration error): the specification of the measuring tools.

1. ``distort_normalized`` - the Brown-Conrady model, forwards.
2. ``undistort_normalized`` - its inverse, by fixed-point iteration.
3. ``distorted_pixel_errors`` - residuals in (distorted) pixels.
4. ``undistorted_pixel_errors`` - residuals in ideal (undistorted) pixels.
5. ``object_space_errors`` - residuals on the board, in board units.
6. ``per_view_rms`` - one RMS per view.
7. ``cross_validation_difference`` - how far two calibrations disagree at given pixels.
8. ``flag_outlier_views`` - the median/MAD outlier test.

References are thin wrappers around :mod:`labkit.diagnostics` and :mod:`labkit.models`
taking plain arrays (``K``, ``dist`` = ``k1 k2 p1 p2 k3``, ``rvec``, ``tvec``). The seeded
cameras and views of the cases are :mod:`labkit.exercises.lab03.scene`.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from labkit.diagnostics.crossval import projection_difference_map  # noqa: F401 - banned below
from labkit.diagnostics.errors import (
    distorted_pixel_residuals,
    object_space_residuals,
    undistorted_pixel_residuals,
)
from labkit.diagnostics.views import per_view_stats, robust_outlier_flags
from labkit.exercises.lab03 import mistakes as m
from labkit.exercises.lab03.scene import (
    camera_from_arrays,
    make_distortion,
    make_error_case,
    make_intrinsics,
)
from labkit.geometry import RigidTransform
from labkit.labformat import Case, Exercise, Lab, Mistake
from labkit.models import BrownConrady

__all__ = [
    "LAB",
    "distort_normalized_reference",
    "undistort_normalized_reference",
    "distorted_pixel_errors_reference",
    "undistorted_pixel_errors_reference",
    "object_space_errors_reference",
    "per_view_rms_reference",
    "flag_outlier_views_reference",
    "cross_validation_difference_reference",
]

_NO_DISTORT = (
    "labkit.models.distortion.BrownConrady.distort",
    "labkit.models.distortion.BrownConrady._distort",
    "labkit.models.distortion.BrownConrady.distort_params",
    "labkit.models.distortion.distort_coeffs",
    "labkit.models.distortion.distort_xy",
    "labkit.models.pinhole.PinholeCamera.project",
    "labkit.models.pinhole.PinholeCamera.project_params",
    "labkit.models.pinhole.pinhole_pixels",
    "cv2.projectPoints",
)
_NO_UNDISTORT = (
    "labkit.models.distortion.BrownConrady.undistort",
    "labkit.models.distortion.BrownConrady._undistort",
    "labkit.models.pinhole.PinholeCamera.unproject",
    "cv2.undistortPoints",
    "cv2.undistortPointsIter",
    "cv2.undistortImagePoints",
)


# ------------------------------------------------------------------------------- references


def distort_normalized_reference(x_n: ArrayLike, dist: ArrayLike) -> NDArray[np.float64]:
    """Compute ``distort_normalized`` (reference): undistorted -> distorted, ``(N, 2)``.

    Examples
    --------
    >>> distort_normalized_reference([[0.5, 0.0]], [-0.2, 0, 0, 0, 0])
    array([[0.475, 0.   ]])
    """
    return BrownConrady.from_coeffs(dist).distort(x_n)


def undistort_normalized_reference(x_d: ArrayLike, dist: ArrayLike) -> NDArray[np.float64]:
    """Compute ``undistort_normalized`` (reference): the inverse of the above.

    Examples
    --------
    >>> undistort_normalized_reference([[0.475, 0.0]], [-0.2, 0, 0, 0, 0]).round(12)
    array([[0.5, 0. ]])
    """
    return BrownConrady.from_coeffs(dist).undistort(x_d)


def distorted_pixel_errors_reference(K, dist, rvec, tvec, board, q) -> NDArray[np.float64]:
    """Compute ``distorted_pixel_errors`` (reference): observed minus projected, ``(N, 2)``."""
    return distorted_pixel_residuals(
        camera_from_arrays(K, dist), board, q, RigidTransform.from_rvec_tvec(rvec, tvec)
    )


def undistorted_pixel_errors_reference(K, dist, rvec, tvec, board, q) -> NDArray[np.float64]:
    """Compute ``undistorted_pixel_errors`` (reference): ideal observed minus ideal projected."""
    return undistorted_pixel_residuals(
        camera_from_arrays(K, dist), board, q, RigidTransform.from_rvec_tvec(rvec, tvec)
    )


def object_space_errors_reference(K, dist, rvec, tvec, board, q) -> NDArray[np.float64]:
    """Compute ``object_space_errors`` (reference): back-projected minus true board (X, Y)."""
    return object_space_residuals(
        camera_from_arrays(K, dist), board, q, RigidTransform.from_rvec_tvec(rvec, tvec)
    )


def per_view_rms_reference(residuals: Sequence[ArrayLike]) -> NDArray[np.float64]:
    """Compute ``per_view_rms`` (reference): ``sqrt(mean ||e||^2)`` of each view.

    Examples
    --------
    >>> per_view_rms_reference([[[3.0, 4.0]], [[1.0, 0.0], [0.0, 1.0]]])
    array([5., 1.])
    """
    return per_view_stats(list(residuals)).rms


def flag_outlier_views_reference(values: ArrayLike, threshold: float = 3.5) -> NDArray[np.bool_]:
    """Compute ``flag_outlier_views`` (reference): robust z-score above ``threshold``.

    Examples
    --------
    >>> flag_outlier_views_reference([0.2, 0.21, 0.19, 0.2, 1.2])
    array([False, False, False, False,  True])
    """
    return robust_outlier_flags(values, threshold=threshold)[0]


def cross_validation_difference_reference(K_a, dist_a, K_b, dist_b, q) -> NDArray[np.float64]:
    """Compute ``cross_validation_difference`` (reference): ``project_B(unproject_A(q)) - q``."""
    a, b = camera_from_arrays(K_a, dist_a), camera_from_arrays(K_b, dist_b)
    qq = np.asarray(q, dtype=float)
    return b.project(a.unproject(qq)) - qq


def _points(rng: np.random.Generator, n: int, r: float) -> NDArray[np.float64]:
    return rng.uniform(-r, r, size=(n, 2))


def _dist_public():
    g = np.random.default_rng(3031)
    return (
        Case(
            args=(
                np.array([[0.0, 0.0], [0.3, 0.0], [0.0, -0.4], [0.3, 0.2]]),
                np.array([-0.25, 0.0, 0.0, 0.0, 0.0]),
            ),
            label="k1 only (barrel), four points",
        ),
        Case(
            args=(_points(g, 20, 0.6), np.array([-0.29, 0.10, 0.0011, -0.0003, 0.0])),
            label="Bouguet's left camera",
        ),
        Case(
            args=(_points(g, 20, 0.5), np.array([0.05, -0.02, -0.002, 0.003, 0.01])),
            label="pincushion with k3",
        ),
    )


def _dist_hidden(rng: np.random.Generator):
    return [
        Case(
            args=(_points(rng, 30, 0.6), make_distortion(rng)),
            category="a random lens (k1, k2, p1, p2, k3), points across a wide image",
        )
        for _ in range(3)
    ]


def _undist_case(
    rng: np.random.Generator, dist: NDArray[np.float64], r: float, category: str = ""
) -> Case:
    return Case(
        args=(BrownConrady.from_coeffs(dist).distort(_points(rng, 25, r)), dist),
        category=category,
    )


def _undist_public():
    g = np.random.default_rng(3032)
    return (
        Case(
            args=(np.array([[0.0, 0.0], [0.29325, 0.0]]), np.array([-0.25, 0.0, 0.0, 0.0, 0.0])),
            label="k1 only: 0.29325 is where 0.3 lands",
        ),
        Case(
            _undist_case(g, np.array([-0.29, 0.10, 0.0011, -0.0003, 0.0]), 0.6).args,
            label="Bouguet's left camera",
        ),
        Case(
            _undist_case(g, np.array([0.05, -0.02, -0.002, 0.003, 0.01]), 0.5).args,
            label="pincushion with k3",
        ),
    )


def _undist_hidden(rng: np.random.Generator):
    return [
        _undist_case(
            rng,
            make_distortion(rng),
            0.55,
            "a random lens (k1, k2, p1, p2, k3), points out to the image corners",
        )
        for _ in range(3)
    ]


def _err_public():
    g = np.random.default_rng(3033)
    return (
        Case(make_error_case(g, noise_px=0.0), label="no noise: all zero"),
        Case(
            make_error_case(g, noise_px=0.3),
            label="0.3 px noise (the residuals' sign shows)",
            requires=("residual sign",),
        ),
    )


def _err_hidden(rng: np.random.Generator):
    cases = []
    for _ in range(3):
        noise = float(rng.choice([0.1, 0.5, 1.0]))
        cases.append(
            Case(
                make_error_case(rng, noise_px=noise),
                category=f"a random distorted camera and board pose, noise {noise:g} px",
            )
        )
    return cases


def _res_views(rng: np.random.Generator, nv: int) -> list[NDArray[np.float64]]:
    return [
        rng.normal(scale=rng.uniform(0.1, 0.5), size=(int(rng.integers(10, 60)), 2))
        for _ in range(nv)
    ]


def _rms_public():
    g = np.random.default_rng(3034)
    return (
        Case(
            args=([np.array([[3.0, 4.0]]), np.array([[1.0, 0.0], [0.0, 1.0]])],),
            label="two tiny views",
        ),
        Case(args=(_res_views(g, 6),), label="six views of different sizes"),
    )


def _rms_hidden(rng: np.random.Generator):
    return [
        Case(
            args=(_res_views(rng, int(rng.integers(3, 15))),),
            category="3 to 14 views with different numbers of corners",
        )
        for _ in range(3)
    ]


_OPENCV_PER_VIEW = np.array(
    [
        0.1930,
        1.1820,
        0.1732,
        0.1934,
        0.1596,
        0.1797,
        0.2310,
        0.2420,
        0.2963,
        0.1672,
        0.2020,
        0.3810,
        0.1744,
    ]
)


def _flag_public():
    g = np.random.default_rng(3035)
    clean = g.normal(0.25, 0.02, 10)
    return (
        Case(args=(_OPENCV_PER_VIEW,), label="OpenCV's per-view errors of its left sample"),
        Case(args=(clean,), label="ten similar views: nothing to flag"),
        Case(
            args=(_OPENCV_PER_VIEW,),
            kwargs={"threshold": 2.0},
            label="a lower threshold (uses the argument)",
            requires=("threshold argument",),
        ),
        Case(
            args=(np.array([1.0, 1.0, 1.0, 1.0, 3.0]),),
            label="MAD = 0 (over half equal: needs the fallback)",
            requires=("MAD = 0 fallback",),
        ),
    )


def _flag_hidden(rng: np.random.Generator):
    out = []
    for _ in range(3):
        v = rng.normal(0.2, 0.02, int(rng.integers(6, 20)))
        k = rng.integers(0, 3)
        v[rng.choice(v.size, k, replace=False)] += rng.uniform(0.3, 1.0, k)
        out.append(Case(args=(v,), category="6 to 19 similar views, none to two of them outliers"))
    return out


def _cv_case(rng: np.random.Generator, scale: float, category: str = "") -> Case:
    K_a, d_a = make_intrinsics(rng), make_distortion(rng, 0.8)
    K_b = K_a + np.array([[1, 0, 1], [0, 1, 1], [0, 0, 0]]) * rng.normal(scale=scale, size=(3, 3))
    d_b = d_a + rng.normal(scale=[5e-3, 2e-2, 1e-4, 1e-4, 2e-2]) * scale
    q = np.column_stack([rng.uniform(0, 639, 30), rng.uniform(0, 479, 30)])
    return Case(args=(K_a, d_a, K_b, d_b, q), category=category)


def _cv_public():
    g = np.random.default_rng(3036)
    K = np.array([[530.0, 0, 320], [0, 530.0, 240], [0, 0, 1]])
    d = np.array([-0.28, 0.09, 0.0, 0.0, 0.0])
    K2 = K + [[0, 0, 0.5], [0, 0, -0.3], [0, 0, 0]]
    q = np.array([[320.0, 240.0], [10.0, 10.0], [600.0, 450.0]])
    return (
        Case(
            args=(K, d, K2, d, q), label="only the principal point differs: (0.5, -0.3) everywhere"
        ),
        Case(_cv_case(g, 1.0).args, label="two calibrations from different views"),
    )


def _cv_hidden(rng: np.random.Generator):
    how = {0.3: "slightly", 1.0: "moderately", 2.0: "strongly"}
    return [
        _cv_case(rng, float(s), f"two calibrations of a distorted camera that differ {how[s]}")
        for s in (0.3, 1.0, 2.0)
    ]


_ERR_BANNED = (
    "labkit.diagnostics.errors.distorted_pixel_residuals",
    "labkit.diagnostics.errors.undistorted_pixel_residuals",
    "labkit.diagnostics.errors.object_space_residuals",
    "labkit.diagnostics.errors.board_points_from_pixels",
)

LAB = Lab(
    number="03",
    name="distortion_error",
    title="Distortion and calibration error: distorted, undistorted and object space",
    summary="Lens distortion forwards and backwards, reprojection errors in three spaces, "
    "per-view outliers, uncertainty maps and cross-validation, on synthetic and OpenCV data.",
    minutes=90,
    prerequisites=("Lab 00", "Lab 01", "Lab 02"),
    objectives=(
        "apply the Brown-Conrady distortion model and invert it by fixed-point iteration",
        "measure reprojection errors in distorted pixels, ideal pixels and millimetres",
        "judge a calibration on a held-out view, per view, and by cross-validation",
        "say which formula an 'RMS reprojection error' is",
    ),
    exercises=(
        Exercise(
            name="distort_normalized",
            title="Apply Brown-Conrady distortion to normalised points",
            points=1.0,
            reference=distort_normalized_reference,
            public_cases=_dist_public,
            hidden_cases=_dist_hidden,
            rtol=1e-10,
            atol=1e-12,
            banned=_NO_DISTORT,
            hints=(
                "x, y = x_n[:, 0], x_n[:, 1]; r2 = x**2 + y**2; radial = 1 + k1 r2 + k2 r2^2 + k3 "
                "r2^3.",
                "x_d = x radial + 2 p1 x y + p2 (r2 + 2 x^2);  y_d = y radial + p1 (r2 + 2 y^2) + "
                "2 p2 x y.",
                "The order of dist is OpenCV's: k1, k2, p1, p2, k3 = dist. Return "
                "np.column_stack([x_d, y_d]).",
            ),
            why=(
                "Every tool (OpenCV, Bouguet, MATLAB) uses this model; you cannot judge errors "
                "without it."
            ),
            mistakes=(
                Mistake(
                    "p1_p2_swapped",
                    m.distort_normalized__p1_p2_swapped,
                    names=("p1 and p2",),
                    explain="This is the tangential term with p1 and p2 exchanged: x_d gets "
                    "2 p1 x y + p2 (r^2 + 2 x^2), y_d gets p1 (r^2 + 2 y^2) + 2 p2 x y.",
                ),
                Mistake(
                    "no_tangential",
                    m.distort_normalized__no_tangential,
                    names=("tangential",),
                    explain="This is the radial part alone: the tangential terms (p1, p2) "
                    "are missing.",
                ),
                Mistake(
                    "r_not_squared",
                    m.distort_normalized__r_not_squared,
                    names=("r^2",),
                    explain="This uses powers of r where the model has powers of r^2: the "
                    "radial factor is 1 + k1 r^2 + k2 r^4 + k3 r^6.",
                ),
                Mistake(
                    "k3_third",
                    m.distort_normalized__k3_third,
                    names=("order",),
                    explain="This reads the coefficients in the order k1, k2, k3, p1, p2; "
                    "OpenCV's (and this lab's) order is k1, k2, p1, p2, k3.",
                ),
                Mistake("transposed", m.distort_normalized__transposed, names=("transpose",)),
                Mistake(
                    "in_place",
                    m.distort_normalized__in_place,
                    names=("in place", "`x_n`"),
                    note="writing x_d into x_n corrupts the caller's points (issue 14).",
                ),
            ),
        ),
        Exercise(
            name="undistort_normalized",
            title="Undo the distortion by fixed-point iteration",
            points=2.0,
            reference=undistort_normalized_reference,
            public_cases=_undist_public,
            hidden_cases=_undist_hidden,
            rtol=1e-8,
            atol=1e-9,
            banned=_NO_UNDISTORT + ("labkit.diagnostics.undistort_maps.undistort_pixels",),
            hints=(
                "There is no closed form. Start with x = x_d and improve it: distortion is small, "
                "so x is close to x_d.",
                "Write x_d = x radial(x) + tangential(x). Solve for x: x = (x_d - tangential(x)) "
                "/ radial(x), evaluated at the current x.",
                "Repeat that update 50-100 times (or until the change is below 1e-14); this is "
                "what cv2.undistortPoints does, with only 5 iterations by default.",
            ),
            why=(
                "Undistorted (ideal) coordinates are where a perfect pinhole camera would have "
                "seen the point."
            ),
            mistakes=(
                Mistake(
                    "five_iterations",
                    m.undistort_normalized__five_iterations,
                    names=("iterations",),
                    explain="This is what 5 fixed-point iterations give (cv2.undistortPoints' "
                    "default): iterate until the update is below about 1e-14.",
                ),
                Mistake(
                    "one_step",
                    m.undistort_normalized__one_step,
                    names=("one division",),
                    explain="This is one division by the radial factor evaluated at the "
                    "distorted point: that factor must be re-evaluated at the improved "
                    "estimate, again and again, and the tangential term subtracted.",
                ),
                Mistake(
                    "negated_coefficients",
                    m.undistort_normalized__negated_coefficients,
                    names=("negated coefficients",),
                    explain="This is the distortion applied again with negated coefficients, "
                    "only a first-order approximation of the inverse: iterate instead.",
                ),
                Mistake(
                    "no_tangential",
                    m.undistort_normalized__no_tangential,
                    names=("tangential",),
                    explain="This iterates the radial part only: subtract the tangential term "
                    "(at the current estimate) before dividing by the radial factor.",
                ),
                Mistake(
                    "in_place",
                    m.undistort_normalized__in_place,
                    names=("in place", "`x_d`"),
                    note="x = x_d is not a copy; the iteration then overwrites the caller's "
                    "points.",
                ),
            ),
        ),
        Exercise(
            name="distorted_pixel_errors",
            title="Reprojection error in distorted pixels",
            points=1.0,
            reference=distorted_pixel_errors_reference,
            public_cases=_err_public,
            hidden_cases=_err_hidden,
            rtol=1e-7,
            atol=1e-7,
            banned=_ERR_BANNED,
            hints=(
                "Board to camera: p = board @ R.T + tvec with R = "
                "labkit.geometry.R_from_rvec(rvec).",
                "x_n = p[:, :2] / p[:, 2:]; x_d = distort_normalized(x_n, dist); pixels = x_d @ "
                "K[:2, :2].T + K[:2, 2].",
                "Return q - pixels (observed minus predicted), shape (N, 2).",
            ),
            why="This is the error every tool reports; the next two show what it hides.",
            mistakes=(
                Mistake(
                    "predicted_minus_observed",
                    m.distorted_pixel_errors__predicted_minus_observed,
                    names=("sign",),
                    lacks=("residual sign",),
                    note="this exercise has graded observed - predicted since 2026.",
                ),
                Mistake(
                    "no_distortion",
                    m.distorted_pixel_errors__no_distortion,
                    names=("distortion",),
                    explain="This is the error of a prediction without the distortion: apply "
                    "distort_normalized to the normalised point before K.",
                ),
                Mistake(
                    "R_not_transposed",
                    m.distorted_pixel_errors__R_not_transposed,
                    names=("board @ R.T",),
                    explain="This is what board @ R + tvec gives: with one point per row, "
                    "R X for every row is board @ R.T.",
                ),
                Mistake(
                    "corner_origin",
                    m.distorted_pixel_errors__corner_origin,
                    names=("pixel-origin",),
                ),
            ),
        ),
        Exercise(
            name="undistorted_pixel_errors",
            title="Reprojection error in undistorted (ideal) pixels",
            points=1.0,
            reference=undistorted_pixel_errors_reference,
            public_cases=_err_public,
            hidden_cases=_err_hidden,
            rtol=1e-6,
            atol=1e-7,
            banned=_ERR_BANNED,
            hints=(
                "Observed side: x_d = (q - [cx, cy]) / [fx, fy] (zero skew), x = "
                "undistort_normalized(x_d, dist), ideal observed pixels = K applied to x.",
                "Predicted side: the pinhole projection without distortion, K applied to p[:, :2] "
                "/ p[:, 2:].",
                "Return ideal observed - ideal predicted, shape (N, 2).",
            ),
            why="Weng's and Zhang's way of comparing: both sides moved to the ideal pinhole image.",
            mistakes=(
                Mistake(
                    "observation_not_undistorted",
                    m.undistorted_pixel_errors__observation_not_undistorted,
                    names=("undistort",),
                    explain="This compares the raw (distorted) observation with the ideal "
                    "prediction: undistort the observation first (K^-1, exercise 2, K).",
                ),
                Mistake(
                    "normalised_units",
                    m.undistorted_pixel_errors__normalised_units,
                    names=("normalised",),
                    explain="This is the difference in normalised coordinates: multiply by "
                    "fx and fy (K's 2x2 block) to get pixels.",
                ),
                Mistake(
                    "predicted_minus_observed",
                    m.undistorted_pixel_errors__predicted_minus_observed,
                    names=("sign",),
                    lacks=("residual sign",),
                ),
                Mistake(
                    "distort_the_prediction",
                    m.undistorted_pixel_errors__distort_the_prediction,
                    names=("ideal",),
                    explain="This compares the undistorted observation with a distorted "
                    "prediction: in the ideal image the prediction is the plain pinhole "
                    "projection, without distortion.",
                ),
            ),
        ),
        Exercise(
            name="object_space_errors",
            title="Reprojection error on the board (object space)",
            points=2.0,
            reference=object_space_errors_reference,
            public_cases=_err_public,
            hidden_cases=_err_hidden,
            rtol=1e-6,
            atol=1e-7,
            banned=_ERR_BANNED,
            hints=(
                "Ray of each observed pixel in the camera frame: d = (x, 1) with x the "
                "undistorted normalised point.",
                "The board plane in the camera frame has normal n = R[:, 2] and contains tvec: s "
                "= (n @ tvec) / (d @ n), the ray meets it at s d.",
                "Back to the board frame: (s d - tvec) @ R; return its first two columns minus "
                "board[:, :2].",
            ),
            why=(
                "An error in millimetres on the target is what a robot or a measurement cares "
                "about."
            ),
            mistakes=(
                Mistake(
                    "distortion_ignored",
                    m.object_space_errors__distortion_ignored,
                    names=("undistort",),
                    explain="This back-projects the distorted point: undistort it first "
                    "(exercise 2), the ray goes through the ideal point.",
                ),
                Mistake(
                    "wrong_inverse",
                    m.object_space_errors__wrong_inverse,
                    names=("R.T",),
                    explain="This is (s d - t) @ R.T: back to the board frame is R.T (p - t), "
                    "which with one point per row is (p - t) @ R.",
                ),
                Mistake(
                    "normal_is_a_row",
                    m.object_space_errors__normal_is_a_row,
                    names=("normal",),
                    explain="This takes the plane's normal as the third row of R: the board's "
                    "z axis in the camera frame is R's third column, R[:, 2].",
                ),
                Mistake(
                    "true_minus_measured",
                    m.object_space_errors__true_minus_measured,
                    names=("sign",),
                    lacks=("residual sign",),
                ),
            ),
        ),
        Exercise(
            name="per_view_rms",
            title="RMS error of each view",
            points=1.0,
            reference=per_view_rms_reference,
            public_cases=_rms_public,
            hidden_cases=_rms_hidden,
            rtol=1e-10,
            atol=1e-12,
            banned=("labkit.diagnostics.views.per_view_stats",),
            hints=(
                "For one view e of shape (N, 2): sqrt(mean(e[:, 0]**2 + e[:, 1]**2)).",
                "Not per coordinate: divide the sum of squared lengths by N, not by 2N (OpenCV's "
                "definition).",
                "Return np.array([... for e in residuals]).",
            ),
            why="One overall RMS hides a bad view; per-view errors show it.",
            mistakes=(
                Mistake(
                    "per_coordinate",
                    m.per_view_rms__per_coordinate,
                    names=("2N",),
                    explain="This is the RMS per coordinate (the sum of squares divided by "
                    "2N): OpenCV's per-view error divides the sum of squared lengths by N.",
                ),
                Mistake(
                    "mean_of_norms",
                    m.per_view_rms__mean_of_norms,
                    names=("mean of the lengths",),
                    explain="This is the mean of the lengths ||e||, not the root of the mean "
                    "of the squared lengths.",
                ),
                Mistake(
                    "tutorial",
                    m.per_view_rms__tutorial,
                    names=("tutorial",),
                    explain="This is OpenCV's old tutorial formula, the L2 norm divided by N "
                    "instead of sqrt(N): it shrinks with the number of corners.",
                ),
                Mistake("no_sqrt", m.per_view_rms__no_sqrt, names=("square",)),
            ),
        ),
        Exercise(
            name="cross_validation_difference",
            title="Where two calibrations disagree",
            points=2.0,
            reference=cross_validation_difference_reference,
            public_cases=_cv_public,
            hidden_cases=_cv_hidden,
            rtol=1e-6,
            atol=1e-7,
            banned=("labkit.diagnostics.crossval.projection_difference_map",),
            hints=(
                "Camera A's ray at pixel q: x_d = K_a^-1 q, then x = undistort_normalized(x_d, "
                "dist_a).",
                "Camera B images that ray at K_b distort_normalized(x, dist_b).",
                "Return (that pixel) - q, shape (N, 2).",
            ),
            why=(
                "Two calibrations from different views should agree within their uncertainty; "
                "where they do not, neither can be trusted."
            ),
            mistakes=(
                Mistake(
                    "sign_flipped",
                    m.cross_validation_difference__sign_flipped,
                    names=("sign",),
                    note="the exercise asks for B's pixel minus q.",
                ),
                Mistake(
                    "no_undistortion",
                    m.cross_validation_difference__no_undistortion,
                    names=("undistort",),
                    explain="This takes A's distorted normalised point as the ray: undistort "
                    "it with dist_a first.",
                ),
                Mistake(
                    "intrinsics_only",
                    m.cross_validation_difference__intrinsics_only,
                    names=("dist_b",),
                    explain="This projects the ray through K_b without camera B's "
                    "distortion: apply distort_normalized with dist_b before K_b.",
                ),
            ),
        ),
        Exercise(
            name="flag_outlier_views",
            title="Flag outlier views with the median and the MAD",
            points=1.0,
            reference=flag_outlier_views_reference,
            public_cases=_flag_public,
            hidden_cases=_flag_hidden,
            banned=("labkit.diagnostics.views.robust_outlier_flags", "labkit.robust.robust_z"),
            hints=(
                "med = np.median(values); mad = np.median(np.abs(values - med)).",
                "Robust z-score z = 0.6745 (values - med) / mad; flag z > threshold (one-sided: "
                "only too-large errors).",
                "If mad == 0 use the mean absolute deviation times sqrt(pi / 2) instead of mad / "
                "0.6745 (z = (values - med) / (mean|values - med| sqrt(pi/2))); if that is 0 too, "
                "flag nothing.",
            ),
            why=(
                "Mean and standard deviation are dragged by the outlier itself; the median and MAD "
                "are not."
            ),
            mistakes=(
                Mistake(
                    "mean_std",
                    m.flag_outlier_views__mean_std,
                    names=("median",),
                    explain="This is the classic z-score (mean and standard deviation), which "
                    "the outlier inflates itself: use the median and the MAD.",
                ),
                Mistake(
                    "no_consistency_constant",
                    m.flag_outlier_views__no_consistency_constant,
                    names=("0.6745",),
                    explain="This divides by the MAD without the factor 0.6745 that makes it "
                    "comparable to a standard deviation: z = 0.6745 (value - median) / MAD.",
                ),
                Mistake(
                    "threshold_ignored",
                    m.flag_outlier_views__threshold_ignored,
                    names=("threshold",),
                    lacks=("threshold argument",),
                    explain="This uses 3.5 whatever the threshold argument says.",
                ),
                Mistake(
                    "mad_zero_flags_nothing",
                    m.flag_outlier_views__mad_zero_flags_nothing,
                    names=("MAD = 0",),
                    lacks=("MAD = 0 fallback",),
                    explain="When MAD = 0 (over half the values equal), fall back to the mean "
                    "absolute deviation times sqrt(pi / 2) instead of flagging nothing.",
                ),
                Mistake(
                    "in_place",
                    m.flag_outlier_views__in_place,
                    names=("in place", "`values`"),
                ),
            ),
        ),
    ),
)
