"""Lab 01 (least-squares calibration): the specification of the DLT and GLSDC exercises.

References, public and hidden cases, comparisons, hints and banned calls. The scene (the
virtual stereo rig looking at a raised chessboard) is :mod:`labkit.exercises.lab01.scene`.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from labkit.calib import dlt as _dlt
from labkit.calib import glsdc as _glsdc
from labkit.calib import refine as _refine
from labkit.exercises.lab01 import mistakes as _m
from labkit.exercises.lab01.scene import look_at, make_scene, rig_points, true_params
from labkit.labformat import Case, Exercise, Lab, Mistake, Outcome, compare_outputs
from labkit.labformat.answers import accept_either_sign

__all__ = [
    "LAB",
    "reprojection_error_reference",
    "dlt_calibrate_reference",
    "glsdc_loop_reference",
]


# ------------------------------------------------------------------- reference wrappers
def reprojection_error_reference(
    P: ArrayLike, points_3d: ArrayLike, points_2d: ArrayLike
) -> tuple[NDArray[np.float64], float]:
    """Compute ``reprojection_error``'s reference: ``(residuals (N, 2), rms)``.

    The exercise's residuals are *projected minus observed* (its 2026 sign), the opposite
    of the library's :func:`labkit.calib.dlt.reprojection_errors`.

    Examples
    --------
    >>> P = np.hstack([np.eye(3), [[0.0], [0.0], [1.0]]])
    >>> e, rms = reprojection_error_reference(P, [[1.0, 2.0, 1.0], [0, 0, 1]], [[0.5, 0.0], [0, 0]])
    >>> e.tolist(), round(rms, 6)
    ([[0.0, 1.0], [0.0, 0.0]], 0.707107)
    """
    e = -_dlt.reprojection_errors(P, points_3d, points_2d)
    return e, _dlt.rms_error(e)


def dlt_calibrate_reference(points_3d: ArrayLike, points_2d: ArrayLike) -> NDArray[np.float64]:
    """Compute ``dlt_calibrate``'s reference: the normalised DLT's ``P`` (``||P|| = 1``)."""
    return _dlt.calibrate_dlt(points_3d, points_2d, normalize=True).P


def glsdc_loop_reference(
    points_3d: ArrayLike,
    points_2d: ArrayLike,
    x0: ArrayLike,
    tol: float = 1e-10,
    max_iter: int = 50,
) -> NDArray[np.float64]:
    """Compute ``glsdc_loop``'s reference: all 16 camera parameters refined from ``x0``."""
    return _refine.refine_params(points_3d, points_2d, x0, tol=tol, max_iter=max_iter).x


# ------------------------------------------------------------------------- comparisons
def _up_to_scale_and_sign(got: Any, expected: Any, case: Case) -> Outcome:
    """Compare homogeneous quantities: equal after scaling both to unit norm, sign aligned."""
    exp = np.asarray(expected, dtype=float)
    try:
        g = np.asarray(got, dtype=float)
    except (TypeError, ValueError):
        return Outcome(False, f"expected an array of shape {exp.shape}, got {type(got).__name__}")
    if g.shape != exp.shape:
        return Outcome(False, f"expected shape {exp.shape}, got shape {g.shape}")
    if not np.all(np.isfinite(g)):
        return Outcome(False, "output contains NaN or inf")
    ng = np.linalg.norm(g)
    if ng == 0:
        return Outcome(
            False, "your answer is all zeros: the trivial solution is excluded by ||q|| = 1"
        )
    g = g / ng
    exp = exp / np.linalg.norm(exp)
    if np.dot(g.ravel(), exp.ravel()) < 0:
        g = -g
    out = compare_outputs(g, exp, rtol=1e-7, atol=1e-9)
    if not out.passed:
        return Outcome(
            False,
            out.message + " (compared after scaling both to unit norm and "
            "aligning the sign, since only the direction of the solution is defined)",
        )
    return out


def _rows_up_to_sign(got: Any, expected: Any, case: Case) -> Outcome:
    """Compare the DLT matrix row by row, each row up to its sign (the same equations).

    Multiplying an equation by -1 changes neither its solutions nor the SVD's answer, so
    ``-A`` (the u-row written as ``[-Xh, 0, u Xh]``) is accepted; everything else is compared
    as it is (row order included: row ``2i`` is point ``i``'s u-equation).
    """
    out = compare_outputs(got, expected, rtol=1e-12, atol=1e-9)
    if out.passed:
        return out
    try:
        g = np.asarray(got, dtype=float)
        e = np.asarray(expected, dtype=float)
    except (TypeError, ValueError):
        return out
    if g.shape != e.shape or g.ndim != 2:
        return out
    flip = np.where(np.sum(g * e, axis=1) < 0, -1.0, 1.0)
    if (
        not np.any(flip < 0)
        or not compare_outputs(g * flip[:, None], e, rtol=1e-12, atol=1e-9).passed
    ):
        return out
    return Outcome(
        True,
        "some rows have the opposite sign to the reference's (an equation times -1): "
        "the same equations, the same null space, accepted",
    )


# ------------------------------------------------------------------------------- cases
def _random_camera_case(
    rng: np.random.Generator,
    *,
    noise_px: float = 0.0,
    distortion: bool = False,
    n_heights: int | None = None,
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    cols, rows = int(rng.integers(5, 10)), int(rng.integers(4, 8))
    nh = int(rng.integers(3, 5)) if n_heights is None else n_heights
    heights = np.sort(rng.choice(np.arange(0.0, 160.0, 20.0), size=nh, replace=False))
    X = rig_points((cols, rows), float(rng.uniform(15.0, 30.0)), tuple(heights))
    c = X.mean(axis=0)
    span = float(np.ptp(X[:, :2], axis=0).max())
    center = c + [
        rng.uniform(-0.3, 0.3) * span,
        -rng.uniform(0.4, 0.9) * span,
        rng.uniform(1.1, 1.6) * span,
    ]
    R, t = look_at(center, c + rng.normal(scale=0.05 * span, size=3))
    f = rng.uniform(600.0, 1000.0)
    K = np.array(
        [
            [f, 0.0, rng.uniform(300, 340)],
            [0.0, f * rng.uniform(0.98, 1.02), rng.uniform(220, 260)],
            [0.0, 0.0, 1.0],
        ]
    )
    dist = (
        (
            rng.uniform(-0.3, -0.1),
            rng.uniform(0.0, 0.1),
            rng.normal(scale=1e-3),
            rng.normal(scale=1e-3),
            0.0,
        )
        if distortion
        else None
    )
    x = _refine.params_from_camera(K, dist, R, t)
    q = _refine.pixels_from_params(x, X)
    if noise_px:
        q = q + rng.normal(scale=noise_px, size=q.shape)
    return X, q, x


def _subset(
    X: NDArray[np.float64], q: NDArray[np.float64], rng: np.random.Generator, n: int
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    idx = np.sort(rng.choice(X.shape[0], size=min(n, X.shape[0]), replace=False))
    return X[idx], q[idx]


def _pub_rng() -> np.random.Generator:
    return np.random.default_rng(101)


# 1. build_dlt_matrix
def _A_public() -> Sequence[Case]:
    X = np.array([[0.0, 0.0, 0.0], [25.0, 0.0, 0.0], [0.0, 25.0, 50.0]])
    q = np.array([[320.0, 240.0], [350.5, 238.0], [318.0, 280.25]])
    Xs, qs, _ = make_scene("left")
    return (
        Case(args=(X, q), label="3 hand-made points -> a (6, 12) matrix"),
        Case(args=(Xs[::20], qs[::20]), label="14 points of the left camera's rig"),
    )


def _A_hidden(rng: np.random.Generator) -> Sequence[Case]:
    out = []
    categories = (
        "a single point (N=1)",
        "6 to 11 points of a random camera, 0.3 px noise",
        "20 to 59 points of a random camera, 0.3 px noise",
    )
    for n, category in zip(
        (1, int(rng.integers(6, 12)), int(rng.integers(20, 60))), categories, strict=True
    ):
        X, q, _ = _random_camera_case(rng, noise_px=0.3)
        out.append(Case(args=_subset(X, q, rng, n), category=category))
    return out


# 2. hartley_normalization
def _T_public() -> Sequence[Case]:
    Xs, qs, _ = make_scene("left")
    return (
        Case(args=(qs,), label="the left camera's 264 pixels (2-D: mean distance sqrt(2))"),
        Case(args=(Xs,), label="the 264 rig points in mm (3-D: mean distance sqrt(3))"),
    )


def _T_hidden(rng: np.random.Generator) -> Sequence[Case]:
    return [
        Case(
            args=(
                rng.normal(size=(int(rng.integers(6, 50)), 2)) * rng.uniform(10, 300)
                + rng.uniform(-500, 900, 2),
            ),
            category="2-D points with their centroid far from the origin",
        ),
        Case(
            args=(
                rng.normal(size=(int(rng.integers(6, 50)), 3)) * rng.uniform(10, 300)
                + rng.uniform(-500, 900, 3),
            ),
            category="3-D points with their centroid far from the origin",
        ),
        Case(args=(_random_camera_case(rng)[0],), category="a random rig's 3-D points (mm)"),
    ]


# 3. solve_dlt
def _normalized_A(X: NDArray[np.float64], q: NDArray[np.float64]) -> NDArray[np.float64]:
    T = _dlt.normalization_transform(q)
    U = _dlt.normalization_transform(X)
    Xn = (np.hstack([X, np.ones((len(X), 1))]) @ U.T)[:, :3]
    qn = (np.hstack([q, np.ones((len(q), 1))]) @ T.T)[:, :2]
    return _dlt.dlt_design_matrix(Xn, qn)


def _solve_public() -> Sequence[Case]:
    Xs, qs, _ = make_scene("left", distortion=False)
    Xn, qn, _ = make_scene("right", noise_px=0.5, rng=_pub_rng(), distortion=False)
    return (
        Case(
            args=(_normalized_A(Xs, qs),),
            label="normalised A of the left camera, no noise (A p = 0 exactly)",
        ),
        Case(args=(_normalized_A(Xn, qn),), label="normalised A of the right camera, 0.5 px noise"),
    )


def _solve_hidden(rng: np.random.Generator) -> Sequence[Case]:
    out = []
    for noise in (0.0, 0.3, 1.0):
        X, q, _ = _random_camera_case(rng, noise_px=noise)
        out.append(
            Case(
                args=(_normalized_A(X, q),),
                category=f"normalised A of a random camera, {noise:g} px noise",
            )
        )
    B = rng.normal(size=(9, 5))
    out.append(Case(args=(B,), label="a random (9, 5) matrix", category="a random (9, 5) matrix"))
    return out


# 4. dlt_calibrate
def _cal_public() -> Sequence[Case]:
    Xs, qs, _ = make_scene("left", distortion=False)
    Xn, qn, _ = make_scene("right", noise_px=0.5, rng=_pub_rng())
    return (
        Case(args=(Xs, qs), label="left camera, ideal lens, no noise"),
        Case(
            args=(Xn, qn),
            label="right camera, distorted lens, 0.5 px noise (skipping normalisation fails here)",
            requires=("normalisation",),
        ),
    )


def _cal_hidden(rng: np.random.Generator) -> Sequence[Case]:
    out = []
    for noise, dist in ((0.0, False), (0.5, False), (1.0, True)):
        X, q, _ = _random_camera_case(rng, noise_px=noise, distortion=dist)
        lens = "distorted lens" if dist else "ideal lens"
        out.append(
            Case(
                args=(X, q),
                category=f"a random camera, {lens}, {noise:g} px noise",
                requires=("normalisation",) if noise else (),
            )
        )
    return out


# 5. decompose_projection_matrix
def _P_from(x: NDArray[np.float64]) -> NDArray[np.float64]:
    K, _, R, t = _refine.split_params(x)
    return K @ np.hstack([R, t[:, None]])


def _dec_public() -> Sequence[Case]:
    x = true_params("left")
    P = _P_from(x)
    return (
        Case(args=(P / np.linalg.norm(P),), label="the left camera's P, scaled to ||P|| = 1"),
        Case(args=(-2.5 * P / P[2, 3],), label="the same P with a negative scale"),
        Case(
            args=(_P_any_rotation(np.random.default_rng(1)),),
            label="a camera turned upside down and rolled (the RQ signs need fixing)",
            requires=("RQ sign fix",),
        ),
    )


def _P_any_rotation(rng: np.random.Generator) -> NDArray[np.float64]:
    """P of a camera with an arbitrary orientation: plain RQ then gives negative diagonals."""
    from scipy.spatial.transform import Rotation

    f = rng.uniform(500.0, 1200.0)
    K = np.array(
        [
            [f, rng.uniform(-2.0, 2.0), rng.uniform(280, 360)],
            [0.0, f * rng.uniform(0.95, 1.05), rng.uniform(200, 280)],
            [0.0, 0.0, 1.0],
        ]
    )
    R = Rotation.from_rotvec(rng.uniform(2.0, 3.0) * _unit(rng.normal(size=3))).as_matrix()
    t = rng.normal(scale=200.0, size=3)
    P = K @ np.hstack([R, t[:, None]])
    return rng.choice([-1.0, 1.0]) * P / np.linalg.norm(P)


def _unit(v: NDArray[np.float64]) -> NDArray[np.float64]:
    return v / np.linalg.norm(v)


def _dec_hidden(rng: np.random.Generator) -> Sequence[Case]:
    out = []
    for _ in range(3):
        _, _, x = _random_camera_case(rng)
        x[4] = rng.uniform(-3.0, 3.0)
        out.append(
            Case(
                args=(rng.choice([-1.0, 1.0]) * rng.uniform(1e-4, 10.0) * _P_from(x),),
                category="a camera with skew looking at the rig, P of any scale and sign",
            )
        )
    out.extend(
        Case(
            args=(_P_any_rotation(rng),),
            category="an arbitrarily oriented camera (the RQ signs need fixing)",
            requires=("RQ sign fix",),
        )
        for _ in range(2)
    )
    return out


# 6. reprojection_error
def _rep_public() -> Sequence[Case]:
    Xs, qs, _ = make_scene("left")
    P = _dlt.calibrate_dlt(Xs, qs).P
    return (
        Case(args=(P, Xs, qs), label="the DLT's P on the left camera's (distorted) data"),
        Case(
            args=(
                np.hstack([np.eye(3), [[0.0], [0.0], [1.0]]]),
                np.array([[1.0, 2.0, 1.0], [0.0, 0.0, 3.0]]),
                np.array([[0.5, 0.0], [0.0, 0.0]]),
            ),
            label="two points by hand",
        ),
    )


def _rep_hidden(rng: np.random.Generator) -> Sequence[Case]:
    out = []
    for noise in (0.2, 1.0):
        X, q, _ = _random_camera_case(rng, noise_px=noise, distortion=True)
        out.append(
            Case(
                args=(_dlt.calibrate_dlt(X, q).P, X, q),
                category=f"the DLT's P of a random distorted camera, {noise:g} px noise",
            )
        )
    return out


# 7. glsdc_step
def _well_posed_H(rng: np.random.Generator, m: int, n: int) -> NDArray[np.float64]:
    return rng.normal(size=(m, n)) * rng.uniform(0.5, 3.0, size=n)


def _step_public() -> Sequence[Case]:
    H = np.array([[1.0, 0.0], [0.0, 2.0], [1.0, 1.0]])
    g = _pub_rng()
    H2 = _well_posed_H(g, 12, 4)
    return (
        Case(
            args=(H, np.array([1.0, 2.0, 2.0]), np.ones(3)),
            label="3 measurements, 2 parameters, W = I",
        ),
        Case(
            args=(H2, g.normal(size=12), g.uniform(0.2, 4.0, size=12)),
            label="12 measurements, 4 parameters, unequal weights",
        ),
    )


def _step_hidden(rng: np.random.Generator) -> Sequence[Case]:
    out = []
    for m, n in ((int(rng.integers(5, 12)), 3), (int(rng.integers(20, 60)), 6)):
        out.append(
            Case(
                args=(_well_posed_H(rng, m, n), rng.normal(size=m), rng.uniform(0.1, 5.0, size=m)),
                category=f"a random H with {n} parameters, unequal weights",
            )
        )
    # a real one: the camera Jacobian at the DLT start (columns scaled to similar size)
    X, q, x = _random_camera_case(rng, noise_px=0.5, distortion=True)
    X, q = _subset(X, q, rng, 40)
    x0 = _refine.params_from_dlt(_dlt.calibrate_dlt(X, q))
    H = _refine.jacobian_from_params(x0, X)[:, [0, 1, 2, 3, 5, 6]]
    dy = q.ravel() - _refine.pixels_from_params(x0, X).ravel()
    out.append(
        Case(
            args=(H, dy, np.full(dy.shape[0], 4.0)),
            category="a camera Jacobian at the DLT start (6 intrinsics), equal weights",
        )
    )
    return out


# 8. glsdc_loop
def _loop_public() -> Sequence[Case]:
    Xs, qs, _ = make_scene("left")
    Xn, qn, _ = make_scene("right", noise_px=0.5, rng=_pub_rng())
    return (
        Case(
            args=(Xs, qs, _refine.params_from_dlt(_dlt.calibrate_dlt(Xs, qs))),
            kwargs={"tol": 1e-10, "max_iter": 50},
            label="left camera, no noise, start at the DLT",
        ),
        Case(
            args=(Xn, qn, _refine.params_from_dlt(_dlt.calibrate_dlt(Xn, qn))),
            kwargs={"tol": 1e-10, "max_iter": 50},
            label="right camera, 0.5 px noise, start at the DLT",
        ),
    )


def _loop_hidden(rng: np.random.Generator) -> Sequence[Case]:
    out = []
    for noise in (0.0, 0.5):
        X, q, _ = _random_camera_case(rng, noise_px=noise, distortion=True)
        out.append(
            Case(
                args=(X, q, _refine.params_from_dlt(_dlt.calibrate_dlt(X, q))),
                kwargs={"tol": 1e-10, "max_iter": 50},
                category=f"a random distorted camera from its DLT, {noise:g} px noise",
            )
        )
    return out


def _loop_compare(got: Any, expected: Any, case: Case) -> Outcome:
    """Parameters agree to 1e-6 relative, or 1e-6 of a predicted sigma for those near zero."""
    exp = np.asarray(expected, dtype=float)
    try:
        g = np.asarray(got, dtype=float)
    except (TypeError, ValueError):
        return Outcome(False, f"expected an array of shape {exp.shape}, got {type(got).__name__}")
    if g.shape != exp.shape:
        return Outcome(
            False, f"expected shape {exp.shape} (all 16 parameters), got shape {g.shape}"
        )
    if not np.all(np.isfinite(g)):
        return Outcome(
            False,
            "output contains NaN or inf: did a step diverge?",
            diagnosis="Your result contains NaN or inf: a step diverged (add dx, not subtract).",
            kind="nan",
        )
    X, q = case.args[0], case.args[1]
    H = _refine.jacobian_from_params(exp, X)
    r = _refine.pixels_from_params(exp, X).ravel() - np.asarray(q, dtype=float).ravel()
    try:
        sd = _glsdc.parameter_std(H, r)
    except Exception:  # noqa: BLE001 - degenerate sigma estimate: fall back to scale only
        sd = np.zeros_like(exp)
    sd = np.maximum(sd, 1e-9 * (1.0 + np.abs(exp)))
    bad = np.abs(g - exp) > 1e-6 * np.abs(exp) + 1e-3 * sd
    if np.any(bad):
        j = int(np.argmax(bad))
        name = _refine.PARAM_NAMES[j]
        far = float(np.max(np.abs(g - exp) / sd))
        diagnosis = (
            f"{int(np.sum(bad))} of 16 parameters are off by up to {far:.2g} predicted sigmas: "
            "keep iterating until the change in dy is below tol (and add dx, not subtract)."
        )
        return Outcome(
            False,
            f"parameter {j} ({name}): expected {exp[j]:.10g}, got {g[j]:.10g}; "
            f"keep iterating until the change in dy is below tol (and add dx, not subtract)",
            diagnosis=diagnosis,
            kind="values",
        )
    return Outcome(True)


# 9. parameter_std
def _std_public() -> Sequence[Case]:
    H = np.ones((4, 1))
    g = _pub_rng()
    H2 = _well_posed_H(g, 30, 3)
    return (
        Case(
            args=(H, np.array([1.0, -1.0, 1.0, -1.0]), np.ones(4)),
            label="H = a column of ones: the std of the mean of 4 numbers (sample std / sqrt(4))",
        ),
        Case(
            args=(H2, g.normal(scale=0.5, size=30), g.uniform(0.5, 2.0, size=30)),
            label="30 measurements, 3 parameters, unequal weights",
        ),
    )


def _std_hidden(rng: np.random.Generator) -> Sequence[Case]:
    out = []
    for m, n in ((int(rng.integers(8, 15)), 2), (int(rng.integers(30, 80)), 5)):
        out.append(
            Case(
                args=(_well_posed_H(rng, m, n), rng.normal(size=m), rng.uniform(0.2, 3.0, size=m)),
                category=f"a random H with {n} parameters, unequal weights",
            )
        )
    return out


# --------------------------------------------------------------------------------- LAB
LAB = Lab(
    number="01",
    name="least_squares_calibration",
    title="Least-squares camera calibration: the DLT and GLSDC with uncertainty",
    summary="Calibrate a camera from a known 3-D rig: the normalised DLT, P -> K, R, t, and "
    "GLSDC (Gauss-Newton) refinement with lens distortion and standard deviations.",
    minutes=180,
    prerequisites=("Lab 00", "linear least squares and the SVD"),
    objectives=(
        "write the DLT as A p = 0 and solve it with the SVD",
        "explain Hartley normalisation and the condition number",
        "decompose P into K, R and t by RQ, with the signs fixed",
        "compute reprojection residuals and the RMS reprojection error",
        "refine a camera by GLSDC and give each parameter a standard deviation",
    ),
    exercises=(
        Exercise(
            name="build_dlt_matrix",
            title="Build the DLT matrix A",
            points=2.0,
            compare=_rows_up_to_sign,
            mistakes=(
                Mistake(
                    "negated",
                    _m.build_dlt_matrix__negated,
                    loses_points=False,
                    note="-A has the same null space, so the DLT gives the same camera.",
                ),
                Mistake(
                    "blocks",
                    _m.build_dlt_matrix__blocks,
                    names=("interleave",),
                    explain="These are the right equations in another order: all u-rows, then "
                    "all v-rows. The exercise wants them interleaved (row 2i the u-equation of "
                    "point i, row 2i + 1 its v-equation), so that rows 2i and 2i + 1 belong to "
                    "point i.",
                ),
                Mistake(
                    "uv_swapped",
                    _m.build_dlt_matrix__uv_swapped,
                    names=("u and v",),
                    explain="u and v are swapped in the last four columns: the u-row ends with "
                    "-u Xh (u = points_2d[:, 0]) and the v-row with -v Xh.",
                ),
                Mistake(
                    "plus_u",
                    _m.build_dlt_matrix__plus_u,
                    names=("-u",),
                    explain="The last four columns have the wrong sign: p1.X - u p3.X = 0 puts "
                    "-u Xh there (and -v Xh in the v-row).",
                ),
                Mistake("transposed", _m.build_dlt_matrix__transposed, names=("transpose",)),
            ),
            reference=_dlt.dlt_design_matrix,
            public_cases=_A_public,
            hidden_cases=_A_hidden,
            rtol=1e-12,
            atol=1e-9,
            hints=(
                "Each point gives two rows; A has shape (2N, 12). Row 2i is the u-equation of "
                "point i, row 2i + 1 its v-equation.",
                "With Xh = [X, Y, Z, 1]: the u-row is [Xh, 0 0 0 0, -u * Xh] and the v-row is [0 "
                "0 0 0, Xh, -v * Xh].",
                "A = np.zeros((2 * N, 12)); A[0::2, 0:4] = Xh; A[0::2, 8:12] = -u[:, None] * Xh; "
                "A[1::2, 4:8] = Xh; A[1::2, 8:12] = -v[:, None] * Xh.",
            ),
            why=(
                "Writing u = (p1.X)/(p3.X) as p1.X - u p3.X = 0 turns the camera into a linear "
                "system."
            ),
        ),
        Exercise(
            name="solve_dlt",
            title="Solve A p = 0 with ||p|| = 1 by the SVD",
            points=1.0,
            mistakes=(
                Mistake(
                    "first_row",
                    _m.solve_dlt__first_row,
                    names=("largest singular value",),
                    explain="This is Vt[0], the singular vector of the largest singular value "
                    "(np.linalg.svd sorts them in decreasing order): take the last row, Vt[-1].",
                ),
                Mistake(
                    "last_column",
                    _m.solve_dlt__last_column,
                    names=("last column",),
                    explain="This is Vt[:, -1], the last column of Vt: the right singular "
                    "vectors are the ROWS of Vt (the columns of V), so take Vt[-1].",
                ),
                Mistake("negated", _m.solve_dlt__negated, loses_points=False),
                Mistake("last_entry_one", _m.solve_dlt__last_entry_one, loses_points=False),
            ),
            reference=_dlt.solve_homogeneous,
            public_cases=_solve_public,
            hidden_cases=_solve_hidden,
            compare=_up_to_scale_and_sign,
            banned=("labkit.calib.dlt.calibrate_dlt",),
            hints=(
                "Minimising ||A p|| subject to ||p|| = 1 is solved by a singular vector of A.",
                "np.linalg.svd(A) returns U, S, Vt with the singular values S in decreasing order.",
                "The answer is the last row of Vt: p = Vt[-1]. Do not form A.T @ A.",
            ),
            why=(
                "The SVD gives the least-squares null vector stably, with no arbitrary choice of "
                "which entry to fix."
            ),
        ),
        Exercise(
            name="hartley_normalization",
            title="Hartley normalisation",
            points=1.0,
            mistakes=(
                Mistake(
                    "always_sqrt2",
                    _m.hartley_normalization__always_sqrt2,
                    names=("sqrt(d)",),
                    explain="This is sqrt(2) for every point set: the mean distance is sqrt(d), "
                    "sqrt(3) for 3-D points.",
                ),
                Mistake(
                    "rms_distance",
                    _m.hartley_normalization__rms_distance,
                    names=("mean distance",),
                    explain="This scales by the RMS distance from the centroid: Hartley's "
                    "scale uses the mean distance, s = sqrt(d) / mean(||x_i - c||).",
                ),
                Mistake(
                    "inverse_scale",
                    _m.hartley_normalization__inverse_scale,
                    names=("upside down",),
                    explain="The scale is upside down: s = sqrt(d) / (mean distance), not "
                    "(mean distance) / sqrt(d).",
                ),
                Mistake(
                    "unscaled_shift",
                    _m.hartley_normalization__unscaled_shift,
                    names=("-s c",),
                    explain="The translation column is -c: T scales after translating, "
                    "x_n = s (x - c), so the last column is -s c.",
                ),
                Mistake(
                    "plus_shift",
                    _m.hartley_normalization__plus_shift,
                    names=("-s c",),
                    explain="The translation column has the wrong sign: x_n = s (x - c), so "
                    "the last column is -s c.",
                ),
                Mistake(
                    "per_axis",
                    _m.hartley_normalization__per_axis,
                    names=("same scale",),
                    explain="Each coordinate has its own scale here: Hartley's T is a "
                    "similarity, the same scale s for every coordinate.",
                ),
                Mistake(
                    "in_place", _m.hartley_normalization__in_place, names=("in place", "`points`")
                ),
            ),
            reference=_dlt.normalization_transform,
            public_cases=_T_public,
            hidden_cases=_T_hidden,
            rtol=1e-10,
            atol=1e-12,
            hints=(
                "Return a (d+1, d+1) matrix T (d = 2 for pixels, 3 for points) that translates "
                "the centroid to the origin, then scales.",
                "The scale is s = sqrt(d) / mean(||x_i - c||), with c the centroid.",
                "T = np.eye(d + 1); T[:d, :d] *= s; T[:d, d] = -s * c.",
            ),
            why=(
                "Pixels near 500 and ones in the same matrix make A badly conditioned; "
                "normalising fixes it."
            ),
        ),
        Exercise(
            name="dlt_calibrate",
            title="The normalised DLT",
            points=2.0,
            mistakes=(
                Mistake(
                    "no_normalisation",
                    _m.dlt_calibrate__no_normalisation,
                    names=("normalis",),
                    lacks=("normalisation",),
                    explain="This is what the DLT gives without Hartley normalisation: right "
                    "for exact data, off with noise. Normalise both point sets (T, U), solve, "
                    "then P = inv(T) @ Pn @ U.",
                ),
                Mistake(
                    "pixels_only",
                    _m.dlt_calibrate__pixels_only,
                    names=("3-D points",),
                    lacks=("normalisation",),
                    explain="This is what normalising only the pixels gives: normalise the "
                    "3-D points too (U), and undo both, P = inv(T) @ Pn @ U.",
                ),
                Mistake(
                    "denormalised_backwards",
                    _m.dlt_calibrate__denormalised_backwards,
                    names=("inv(T) @ Pn @ U",),
                    explain="The normalisation is undone the wrong way round: from "
                    "T q ~ Pn U X, P = inv(T) @ Pn @ U (not T @ Pn @ inv(U)).",
                ),
                Mistake(
                    "column_major",
                    _m.dlt_calibrate__column_major,
                    names=("row by row",),
                    explain="p was reshaped column by column: A was built for p = P.ravel(), "
                    "the entries row by row, so use p.reshape(3, 4).",
                ),
                Mistake("no_unit_norm", _m.dlt_calibrate__no_unit_norm, loses_points=False),
            ),
            reference=dlt_calibrate_reference,
            public_cases=_cal_public,
            hidden_cases=_cal_hidden,
            compare=_up_to_scale_and_sign,
            banned=(
                "labkit.calib.dlt.calibrate_dlt",
                "cv2.calibrateCamera",
                "cv2.solvePnP",
                "cv2.decomposeProjectionMatrix",
            ),
            hints=(
                "Normalise both point sets (T for pixels, U for 3-D points), build A from the "
                "normalised points, solve, reshape to 3x4.",
                "The normalised solution satisfies q_n ~ P_n X_n with q_n = T q and X_n = U X, "
                "so P = inv(T) @ P_n @ U.",
                "Finally divide by np.linalg.norm(P) so that ||P|| = 1 (any sign passes the "
                "check).",
            ),
            why=(
                "This is Hartley and Zisserman's Algorithm 7.1, the linear start of every "
                "nonlinear calibration."
            ),
        ),
        Exercise(
            name="decompose_projection_matrix",
            title="Decompose P into K, R and t",
            points=2.0,
            mistakes=(
                Mistake(
                    "no_sign_fix",
                    _m.decompose_projection_matrix__no_sign_fix,
                    names=("sign",),
                    lacks=("RQ sign fix",),
                    explain="This is plain RQ without the sign fix: RQ is unique only up to "
                    "signs; with D = diag(sign(diag(K))) take K D and D R, so that the focal "
                    "lengths are positive and det R = +1.",
                ),
                Mistake(
                    "no_det_fix",
                    _m.decompose_projection_matrix__no_det_fix,
                    names=("det",),
                    explain="P was not flipped when det(P[:, :3]) < 0: P has an arbitrary "
                    "sign, and only with det(M) > 0 do positive focal lengths give det R = +1.",
                ),
                Mistake(
                    "t_after_scaling",
                    _m.decompose_projection_matrix__t_after_scaling,
                    names=("before dividing",),
                    explain="t was computed with K already divided by K[2, 2]: compute "
                    "t = inv(K) P[:, 3] with the K of the decomposition, before dividing K.",
                ),
                Mistake(
                    "K_unscaled",
                    _m.decompose_projection_matrix__K_unscaled,
                    names=("K[2, 2]",),
                    explain="K still carries the scale of P: divide it by K[2, 2] at the end.",
                ),
                Mistake(
                    "R_transposed",
                    _m.decompose_projection_matrix__R_transposed,
                    names=("transpose",),
                ),
                Mistake(
                    "camera_centre",
                    _m.decompose_projection_matrix__camera_centre,
                    names=("camera centre",),
                    explain="This t is the camera centre -R^T t: the exercise wants the "
                    "translation t of p_cam = R X + t, t = inv(K) P[:, 3].",
                ),
            ),
            reference=_dlt.decompose_projection,
            public_cases=_dec_public,
            hidden_cases=_dec_hidden,
            rtol=1e-7,
            atol=1e-7,
            banned=("cv2.decomposeProjectionMatrix", "cv2.RQDecomp3x3"),
            hints=(
                "The left 3x3 block is M = K R: upper triangular times orthogonal, an RQ "
                "decomposition (scipy.linalg.rq).",
                "Make det(M) > 0 first by flipping the sign of P if needed; after RQ, flip the "
                "signs of the columns of K "
                "(and rows of R) whose diagonal entry is negative: D = diag(sign(diag(K))), K = "
                "K D, R = D R.",
                "t = np.linalg.solve(K, P[:, 3]) with that K, and only then divide K by K[2, 2].",
            ),
            why=(
                "K, R and t are what you report; P itself mixes intrinsics with the pose and an "
                "unknown scale."
            ),
        ),
        Exercise(
            name="reprojection_error",
            title="Reprojection error",
            points=1.0,
            compare=accept_either_sign(rtol=1e-8, atol=1e-8, part=0),
            mistakes=(
                Mistake(
                    "observed_minus_projected",
                    _m.reprojection_error__observed_minus_projected,
                    loses_points=False,
                    note="The other residual convention, observed - predicted, is labkit's own "
                    "(docs/conventions.md): both signs are accepted here because this exercise "
                    "was graded with projected - observed in 2026.",
                ),
                Mistake(
                    "mean_of_norms",
                    _m.reprojection_error__mean_of_norms,
                    names=("mean of the norms",),
                    explain="Your RMS is the mean of the norms ||e_i||: the RMS is "
                    "sqrt(sum ||e_i||^2 / N), which weights large errors more.",
                ),
                Mistake(
                    "per_coordinate",
                    _m.reprojection_error__per_coordinate,
                    names=("per coordinate",),
                    explain="Your RMS is per coordinate, sqrt(mean(e ** 2)) over the 2N "
                    "numbers: the reprojection RMS is per point, sqrt(sum ||e_i||^2 / N), "
                    "sqrt(2) times larger.",
                ),
                Mistake(
                    "no_division",
                    _m.reprojection_error__no_division,
                    names=("divide",),
                    explain="The projected points were not divided by their third coordinate: "
                    "x = [X, 1] @ P.T is homogeneous; divide x[:, :2] by x[:, 2:].",
                ),
                Mistake(
                    "no_sqrt",
                    _m.reprojection_error__no_sqrt,
                    names=("square root",),
                    explain="Your RMS is the mean squared error: take its square root.",
                ),
            ),
            reference=reprojection_error_reference,
            public_cases=_rep_public,
            hidden_cases=_rep_hidden,
            rtol=1e-8,
            atol=1e-8,
            banned=(
                "labkit.calib.dlt.reprojection_errors",
                "labkit.calib.dlt.project_with_P",
                "cv2.projectPoints",
            ),
            hints=(
                "Project: x = [X, 1] @ P.T, then divide the first two columns by the third.",
                "The residuals are projected minus observed, shape (N, 2).",
                "rms = np.sqrt(np.sum(e ** 2) / N): the per-point RMS (what OpenCV reports), not "
                "the mean of the norms and not per coordinate. Return (e, float(rms)).",
            ),
            why=(
                "The reprojection error is the number everyone quotes; compute it the standard way."
            ),
        ),
        Exercise(
            name="glsdc_step",
            title="One GLSDC correction",
            points=1.0,
            mistakes=(
                Mistake(
                    "weights_not_sqrt",
                    _m.glsdc_step__weights_not_sqrt,
                    names=("sqrt(w)",),
                    explain="This is what rows weighted by w instead of sqrt(w) give: in "
                    "||sqrt(W) (H dx - dy)|| each row is multiplied by sqrt(w_i), so that its "
                    "square is weighted by w_i.",
                ),
                Mistake(
                    "unweighted",
                    _m.glsdc_step__unweighted,
                    names=("weights",),
                    explain="This is the unweighted step: the weights were left out; multiply "
                    "row i of H and entry i of dy by sqrt(w_i).",
                ),
                Mistake("negated", _m.glsdc_step__negated, names=("sign",)),
                Mistake(
                    "inverse_weights",
                    _m.glsdc_step__inverse_weights,
                    names=("1 / sigma^2",),
                    explain="This divides by sqrt(w) instead of multiplying: the weights are "
                    "already 1 / sigma^2, multiply row i by sqrt(w_i).",
                ),
                Mistake("normal_equations", _m.glsdc_step__normal_equations, loses_points=False),
            ),
            reference=_glsdc.glsdc_step,
            public_cases=_step_public,
            hidden_cases=_step_hidden,
            rtol=1e-8,
            atol=1e-10,
            hints=(
                "dx = (H^T W H)^{-1} H^T W dy with W = diag(weights).",
                "Do not invert: the same dx minimises ||sqrt(W) (H dx - dy)||.",
                "sw = np.sqrt(weights); dx = np.linalg.lstsq(sw[:, None] * H, sw * dy, "
                "rcond=None)[0].",
            ),
            why="Each correction is a weighted linear least-squares fit of the remaining misfit.",
        ),
        Exercise(
            name="glsdc_loop",
            title="The GLSDC loop for the camera",
            points=2.0,
            mistakes=(
                Mistake("in_place", _m.glsdc_loop__in_place, names=("in place", "`x0`")),
                Mistake(
                    "subtracts",
                    _m.glsdc_loop__subtracts,
                    names=("ValueError",),
                    note="Subtracting dx walks away from the optimum until the model puts "
                    "the points behind the camera; the library's error says so and the "
                    "hints (add dx) say why.",
                ),
                Mistake(
                    "two_iterations",
                    _m.glsdc_loop__two_iterations,
                    names=("tol",),
                    explain="This stops after a fixed two corrections: iterate until the "
                    "change in dy is below tol (or max_iter).",
                ),
                Mistake("one_extra_step", _m.glsdc_loop__one_extra_step, loses_points=False),
            ),
            reference=glsdc_loop_reference,
            public_cases=_loop_public,
            hidden_cases=_loop_hidden,
            compare=_loop_compare,
            banned=(
                "labkit.calib.refine.refine_params",
                "labkit.calib.refine.refine_camera",
                "labkit.calib.glsdc.glsdc",
                "labkit.calib.bundle.solve_bundle",
                "scipy.optimize.least_squares",
                "cv2.calibrateCamera",
            ),
            hints=(
                "Start with x = np.array(x0, dtype=float) (a copy) and y = points_2d.ravel(); "
                "each iteration simulates, compares, linearises and corrects (the four steps "
                "of section 5), with equal weights.",
                "Keep the previous dy; stop when np.linalg.norm(dy - dy_prev) <= tol, before "
                "correcting again (or after max_iter corrections), and return x.",
                "In each iteration: y_hat = pixels_from_params(x, points_3d).ravel(), "
                "dy = y - y_hat, H = jacobian_from_params(x, points_3d), dx = glsdc_step(H, dy, "
                "np.ones_like(dy)), x = x + dx. A ValueError about points behind the camera means "
                "a step went the wrong way: add dx, do not subtract it.",
            ),
            why=(
                "The loop turns the DLT's algebraic answer into the maximum-likelihood camera, "
                "distortion included."
            ),
        ),
        Exercise(
            name="parameter_std",
            title="From the covariance to standard deviations",
            points=1.0,
            mistakes=(
                Mistake(
                    "divide_by_m",
                    _m.parameter_std__divide_by_m,
                    names=("m - n",),
                    explain="The variance factor was divided by m: the n fitted parameters "
                    "absorb part of the residuals, so divide by m - n.",
                ),
                Mistake("variances", _m.parameter_std__variances, names=("np.sqrt",)),
                Mistake(
                    "no_variance_factor",
                    _m.parameter_std__no_variance_factor,
                    names=("variance factor",),
                    explain="The variance factor sigma2 = r^T W r / (m - n) is missing: "
                    "without it the noise is assumed to be 1.",
                ),
                Mistake(
                    "unweighted_sigma2",
                    _m.parameter_std__unweighted_sigma2,
                    names=("r^T W r",),
                    explain="The variance factor ignores the weights: it is r^T W r / (m - n).",
                ),
            ),
            reference=_glsdc.parameter_std,
            public_cases=_std_public,
            hidden_cases=_std_hidden,
            rtol=1e-8,
            atol=1e-12,
            hints=(
                "The covariance of x is sigma2 * inv(H^T W H), with the variance factor sigma2 = "
                "r^T W r / (m - n).",
                "m = number of residuals, n = number of parameters (H.shape).",
                "std = np.sqrt(np.diag(sigma2 * np.linalg.inv(H.T @ (w[:, None] * H)))).",
            ),
            why="A calibration without uncertainties cannot say whether two cameras really differ.",
        ),
    ),
)
