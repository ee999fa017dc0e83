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
from labkit.exercises.lab01.scene import look_at, make_scene, rig_points, true_params
from labkit.labformat import Case, Exercise, Lab, Outcome, compare_outputs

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
    for n in (1, int(rng.integers(6, 12)), int(rng.integers(20, 60))):
        X, q, _ = _random_camera_case(rng, noise_px=0.3)
        out.append(Case(args=_subset(X, q, rng, n)))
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
            )
        ),
        Case(
            args=(
                rng.normal(size=(int(rng.integers(6, 50)), 3)) * rng.uniform(10, 300)
                + rng.uniform(-500, 900, 3),
            )
        ),
        Case(args=(_random_camera_case(rng)[0],)),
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
        out.append(Case(args=(_normalized_A(X, q),)))
    B = rng.normal(size=(9, 5))
    out.append(Case(args=(B,), label="a random (9, 5) matrix"))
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
        ),
    )


def _cal_hidden(rng: np.random.Generator) -> Sequence[Case]:
    out = []
    for noise, dist in ((0.0, False), (0.5, False), (1.0, True)):
        X, q, _ = _random_camera_case(rng, noise_px=noise, distortion=dist)
        out.append(Case(args=(X, q)))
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
        out.append(Case(args=(rng.choice([-1.0, 1.0]) * rng.uniform(1e-4, 10.0) * _P_from(x),)))
    out.extend(Case(args=(_P_any_rotation(rng),)) for _ in range(2))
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
        out.append(Case(args=(_dlt.calibrate_dlt(X, q).P, X, q)))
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
            Case(args=(_well_posed_H(rng, m, n), rng.normal(size=m), rng.uniform(0.1, 5.0, size=m)))
        )
    # a real one: the camera Jacobian at the DLT start (columns scaled to similar size)
    X, q, x = _random_camera_case(rng, noise_px=0.5, distortion=True)
    X, q = _subset(X, q, rng, 40)
    x0 = _refine.params_from_dlt(_dlt.calibrate_dlt(X, q))
    H = _refine.jacobian_from_params(x0, X)[:, [0, 1, 2, 3, 5, 6]]
    dy = q.ravel() - _refine.pixels_from_params(x0, X).ravel()
    out.append(Case(args=(H, dy, np.full(dy.shape[0], 4.0))))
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
        return Outcome(False, "output contains NaN or inf: did a step diverge?")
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
        return Outcome(
            False,
            f"parameter {j} ({name}): expected {exp[j]:.10g}, got {g[j]:.10g}; "
            f"keep iterating until the change in dy is below tol (and add dx, not subtract)",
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
            Case(args=(_well_posed_H(rng, m, n), rng.normal(size=m), rng.uniform(0.2, 3.0, size=m)))
        )
    return out


# --------------------------------------------------------------------------------- LAB
LAB = Lab(
    number="01",
    name="least_squares_calibration",
    title="Least-squares camera calibration: the DLT and GLSDC with uncertainty",
    exercises=(
        Exercise(
            name="build_dlt_matrix",
            title="Build the DLT matrix A",
            points=2.0,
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
                "np.ones_like(dy)), x = x + dx.",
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
