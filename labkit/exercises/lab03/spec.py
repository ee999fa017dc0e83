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
from labkit.exercises.lab03.scene import (
    camera_from_arrays,
    make_distortion,
    make_error_case,
    make_intrinsics,
)
from labkit.geometry import RigidTransform
from labkit.labformat import Case, Exercise, Lab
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
    "labkit.models.pinhole.PinholeCamera.project",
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
    return [Case(args=(_points(rng, 30, 0.6), make_distortion(rng))) for _ in range(3)]


def _undist_case(rng: np.random.Generator, dist: NDArray[np.float64], r: float) -> Case:
    return Case(args=(BrownConrady.from_coeffs(dist).distort(_points(rng, 25, r)), dist))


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
    return [_undist_case(rng, make_distortion(rng), 0.55) for _ in range(3)]


def _err_public():
    g = np.random.default_rng(3033)
    return (
        Case(make_error_case(g, noise_px=0.0), label="no noise: all zero"),
        Case(make_error_case(g, noise_px=0.3), label="0.3 px noise"),
    )


def _err_hidden(rng: np.random.Generator):
    return [
        Case(make_error_case(rng, noise_px=float(rng.choice([0.1, 0.5, 1.0])))) for _ in range(3)
    ]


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
    return [Case(args=(_res_views(rng, int(rng.integers(3, 15))),)) for _ in range(3)]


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
        Case(args=(_OPENCV_PER_VIEW,), kwargs={"threshold": 2.0}, label="a lower threshold"),
        Case(args=(np.array([1.0, 1.0, 1.0, 1.0, 3.0]),), label="MAD = 0 (over half equal)"),
    )


def _flag_hidden(rng: np.random.Generator):
    out = []
    for _ in range(3):
        v = rng.normal(0.2, 0.02, int(rng.integers(6, 20)))
        k = rng.integers(0, 3)
        v[rng.choice(v.size, k, replace=False)] += rng.uniform(0.3, 1.0, k)
        out.append(Case(args=(v,)))
    return out


def _cv_case(rng: np.random.Generator, scale: float) -> Case:
    K_a, d_a = make_intrinsics(rng), make_distortion(rng, 0.8)
    K_b = K_a + np.array([[1, 0, 1], [0, 1, 1], [0, 0, 0]]) * rng.normal(scale=scale, size=(3, 3))
    d_b = d_a + rng.normal(scale=[5e-3, 2e-2, 1e-4, 1e-4, 2e-2]) * scale
    q = np.column_stack([rng.uniform(0, 639, 30), rng.uniform(0, 479, 30)])
    return Case(args=(K_a, d_a, K_b, d_b, q))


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
    return [_cv_case(rng, float(s)) for s in (0.3, 1.0, 2.0)]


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
        ),
        Exercise(
            name="flag_outlier_views",
            title="Flag outlier views with the median and the MAD",
            points=1.0,
            reference=flag_outlier_views_reference,
            public_cases=_flag_public,
            hidden_cases=_flag_hidden,
            banned=("labkit.diagnostics.views.robust_outlier_flags",),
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
        ),
    ),
)
