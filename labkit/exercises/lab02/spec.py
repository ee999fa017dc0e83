"""Lab 02 (Zhang's method): the specification of the six bricks of planar calibration.

1. ``fit_board_homography`` - normalised DLT of board plane -> pixels.
2. ``build_zhang_v`` - the two rows ``v_12`` and ``v_11 - v_22`` per view.
3. ``K_from_conic`` - intrinsics from ``B = lambda K^-T K^-1`` (Zhang's Appendix B).
4. ``pose_from_homography`` - ``R, t`` from ``K^-1 H``, nearest rotation by SVD.
5. ``init_radial_distortion`` - Zhang's linear least squares for ``k1, k2``.
6. ``zhang_residuals`` - the residual vector that Levenberg-Marquardt minimises.

References are the library's functions in :mod:`labkit.calib.zhang` (or thin wrappers that
pick the piece an exercise asks for). The seeded board scenes of the cases are
:mod:`labkit.exercises.lab02.scene`.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from labkit.calib.zhang import (
    K_from_B,
    apply_homography,
    extrinsics_from_homography,
    fit_distortion_linear,
    fit_homography,
    project_points,
    residuals_from_params,
    zhang_v_matrix,
)
from labkit.exercises.lab02 import mistakes as _m
from labkit.exercises.lab02.scene import make_case_scene
from labkit.geometry import R_from_rvec
from labkit.labformat import Case, Exercise, Lab, Mistake, Outcome

__all__ = [
    "LAB",
    "init_radial_distortion_reference",
    "zhang_residuals_reference",
]

_BANNED_CV = (
    "cv2.calibrateCamera",
    "cv2.calibrateCameraExtended",
    "cv2.findHomography",
    "cv2.initCameraMatrix2D",
)


def init_radial_distortion_reference(
    K: ArrayLike, q_ideal: ArrayLike, q_observed: ArrayLike
) -> NDArray[np.float64]:
    """Solve ``init_radial_distortion`` (reference): Zhang's ``(k1, k2)`` by linear least squares.

    Examples
    --------
    >>> K = np.array([[500.0, 0, 320], [0, 500, 240], [0, 0, 1]])
    >>> x = np.array([[-0.3, -0.2], [0.2, 0.3], [0.4, -0.1]])
    >>> r2 = (x ** 2).sum(1, keepdims=True)
    >>> q_obs = x * (1 + 0.1 * r2) * 500 + [320, 240]
    >>> np.round(init_radial_distortion_reference(K, x * 500 + [320, 240], q_obs), 10)
    array([0.1, 0. ])
    """
    return fit_distortion_linear(K, q_ideal, q_observed, distortion="radial2")[:2]


def zhang_residuals_reference(
    params: ArrayLike, board: ArrayLike, image_points: Sequence[ArrayLike]
) -> NDArray[np.float64]:
    """Compute ``zhang_residuals`` (reference): observed minus predicted pixels, radial2 model.

    ``params = [fx, fy, cx, cy, k1, k2, rvec_1, tvec_1, ..., rvec_V, tvec_V]``.

    Examples
    --------
    >>> p = [500.0, 500.0, 320.0, 240.0, 0.0, 0.0, 0, 0, 0, 0, 0, 1.0]
    >>> zhang_residuals_reference(p, [[0.0, 0.0, 0.0]], [[[320.0, 242.0]]])
    array([0., 2.])
    """
    return residuals_from_params(
        params, [board] * len(image_points), image_points, distortion="radial2"
    )


# ------------------------------------------------------------------------------- scenes


def _homography_of(K, rvec, t):
    R = R_from_rvec(rvec)
    return K @ np.column_stack([R[:, 0], R[:, 1], t])


# ------------------------------------------------------------------------------- 1 homography


#: How far (px) the student's H may map a board point from the reference H's image of it.
_H_TRANSFER_TOL_PX = 0.005


def _compare_homography(got, expected, case: Case) -> Outcome:
    """Pass if the student's H fits the corners as well as the reference (transfer RMS)."""
    g = np.asarray(got, dtype=float)
    if g.shape != (3, 3):
        return Outcome(False, f"expected a (3, 3) homography, got shape {g.shape}")
    if not np.all(np.isfinite(g)) or abs(g[2, 2]) < 1e-300:
        return Outcome(
            False,
            "your H has NaN/inf or H[2, 2] = 0; scale H so that H[2, 2] = 1",
            diagnosis="Your H has NaN/inf or H[2, 2] = 0.",
            kind="nan",
        )
    src = np.asarray(case.args[0], dtype=float)[:, :2]
    dst = np.asarray(case.args[1], dtype=float)
    err_got = float(
        np.sqrt(np.mean(np.sum((apply_homography(g / g[2, 2], src) - dst) ** 2, axis=1)))
    )
    err_ref = float(
        np.sqrt(np.mean(np.sum((apply_homography(np.asarray(expected), src) - dst) ** 2, axis=1)))
    )
    tol = 1.05 * err_ref + 1e-6
    if err_got > tol:
        return Outcome(
            False,
            f"your H maps the board points {err_got:.3g} px (RMS) from the detected "
            f"corners, the reference {err_ref:.3g} px (tolerance {tol:.3g} px); check "
            f"the two rows per point and the de-normalisation inv(Td) @ Hn @ Ts",
            diagnosis="Your H maps the board points far from the detected corners: check the "
            "two rows per point, the reshape (row by row) and the de-normalisation "
            "inv(Td) @ Hn @ Ts.",
            kind="values",
        )
    # The exercise asks for the normalised DLT: with noise, a DLT without (isotropic)
    # Hartley normalisation fits the corners about as well but gives another H, so the
    # student's H must also map the board like the reference's (variants of the isotropic
    # normalisation, e.g. the RMS instead of the mean distance, differ by < 1e-3 px).
    moved = float(
        np.max(
            np.linalg.norm(
                apply_homography(g / g[2, 2], src) - apply_homography(np.asarray(expected), src),
                axis=1,
            )
        )
    )
    # Only unscored cases (added after the 2026 hand-in) hold the H to this: the 2026
    # grades accepted any H that fits the corners, and those grades must not change.
    if not case.scored and moved > _H_TRANSFER_TOL_PX:
        return Outcome(
            False,
            f"your H fits the corners ({err_got:.3g} px RMS, the reference {err_ref:.3g} px) "
            f"but maps the board up to {moved:.2g} px away from the normalised DLT's H "
            f"(tolerance {_H_TRANSFER_TOL_PX} px): this exercise asks for the DLT with "
            "Hartley normalisation (centroid to 0, mean distance sqrt(2), the same scale for "
            "both axes, for board points and pixels)",
            diagnosis="Your H fits the corners but is not the normalised DLT's solution: "
            "normalise both point sets (centroid to 0, mean distance sqrt(2)) before the SVD.",
            kind="values",
        )
    if abs(g[2, 2] - 1.0) > 1e-9:
        return Outcome(
            False,
            f"right up to scale, but return H scaled so that H[2, 2] == 1 (yours is {g[2, 2]:.4g})",
            diagnosis="Your H is right up to scale: return it scaled so that H[2, 2] == 1.",
            kind="values",
        )
    return Outcome(True)


def _h_cases(rng: np.random.Generator, noise: float) -> Case:
    K, board, poses, views = make_case_scene(rng, 1, noise_px=noise)
    return Case(
        args=(board[:, :2].copy(), views[0]),
        category=f"a 7x5 board, {noise:g} px noise",
    )


def _h_public() -> Sequence[Case]:
    rng = np.random.default_rng(2021)
    a = _h_cases(rng, 0.0)
    b = _h_cases(rng, 0.5)
    return (
        Case(a.args, label="7x5 board corners, no noise"),
        Case(b.args, label="7x5 board corners, 0.5 px noise"),
        Case(
            b.args,
            label="the same noisy corners: is it the normalised DLT's H? (a check, no points)",
            requires=("normalisation",),
            scored=False,  # added after the 2026 hand-in: checked, named, no points
        ),
    )


def _h_hidden(rng: np.random.Generator) -> Sequence[Case]:
    return [_h_cases(rng, 0.0), _h_cases(rng, 0.3), _h_cases(rng, 1.0)]


# ------------------------------------------------------------------------------- 2 V matrix


def _hs(rng: np.random.Generator, n: int) -> list:
    K, board, poses, _ = make_case_scene(rng, n)
    return [_homography_of(K, r, t) / _homography_of(K, r, t)[2, 2] for r, t in poses]


def _v_public() -> Sequence[Case]:
    rng = np.random.default_rng(2022)
    return (
        Case(args=([np.eye(3)],), label="one view, H = I"),
        Case(args=(_hs(rng, 3),), label="three views of a virtual camera (each H used as given)"),
    )


def _v_hidden(rng: np.random.Generator) -> Sequence[Case]:
    return [
        Case(
            args=(_hs(rng, int(rng.integers(2, 8))),), category="2 to 7 views of a virtual camera"
        ),
        Case(
            args=([rng.normal(size=(3, 3)) for _ in range(3)],),
            category="three random matrices (not scaled to H[2, 2] = 1)",
        ),
    ]


# ------------------------------------------------------------------------------- 3 B -> K


def _b_of(K: NDArray[np.float64], scale: float) -> NDArray[np.float64]:
    Ki = np.linalg.inv(K)
    return scale * Ki.T @ Ki


def _b_public() -> Sequence[Case]:
    K1 = np.array([[800.0, 0.0, 320.0], [0.0, 780.0, 240.0], [0.0, 0.0, 1.0]])
    K2 = np.array([[535.9, 1.5, 342.3], [0.0, 536.2, 235.6], [0.0, 0.0, 1.0]])
    return (
        Case(args=(_b_of(K1, 1.0),), label="B = K^-T K^-1 exactly (lambda = 1), no skew"),
        Case(
            args=(_b_of(K2, -3e-6),),
            label="B up to a negative scale (as an SVD returns it), with skew",
        ),
    )


def _b_hidden(rng: np.random.Generator) -> Sequence[Case]:
    out = []
    for _ in range(3):
        f = rng.uniform(300, 3000)
        K = np.array(
            [
                [f, rng.uniform(-3, 3), rng.uniform(200, 1000)],
                [0, f * rng.uniform(0.9, 1.1), rng.uniform(150, 700)],
                [0, 0, 1.0],
            ]
        )
        out.append(
            Case(
                args=(_b_of(K, float(rng.choice([-1, 1]) * 10 ** rng.uniform(-8, 2))),),
                category="B of a random camera with skew, any scale and sign",
            )
        )
    return out


# ------------------------------------------------------------------------------- 4 extrinsics


def _pose_case(rng: np.random.Generator, perturb: float) -> Case:
    K, _, poses, _ = make_case_scene(rng, 1)
    rvec, t = poses[0]
    H = _homography_of(K, rvec, t) * rng.choice([-1.0, 1.0]) * rng.uniform(0.001, 10)
    if perturb:
        H = H * (1 + rng.normal(scale=perturb, size=(3, 3)))
    noise = f"perturbed by {perturb:g} (relative)" if perturb else "exact"
    return Case(args=(K, H), category=f"H of any scale and sign, {noise}")


def _pose_public() -> Sequence[Case]:
    rng = np.random.default_rng(2024)
    a, b = _pose_case(rng, 0.0), _pose_case(rng, 2e-3)
    return (
        Case(a.args, label="exact H (any scale and sign)"),
        Case(
            b.args,
            label="H from noisy corners: [r1 r2 r1 x r2] is not quite a rotation",
            requires=("nearest rotation",),
        ),
    )


def _pose_hidden(rng: np.random.Generator) -> Sequence[Case]:
    return [_pose_case(rng, 0.0), _pose_case(rng, 1e-3), _pose_case(rng, 5e-3)]


# ------------------------------------------------------------------------------- 5 distortion


def _dist_case(rng: np.random.Generator, k: tuple[float, float], noise: float) -> Case:
    K, board, poses, views = make_case_scene(rng, 3, noise_px=noise, dist=k)
    ideal = np.vstack([project_points(board, K, None, r, t) for r, t in poses])
    return Case(
        args=(K, ideal, np.vstack(views)),
        category=f"three views, random k1 and k2, {noise:g} px noise",
    )


def _dist_public() -> Sequence[Case]:
    rng = np.random.default_rng(2025)
    a = _dist_case(rng, (-0.25, 0.08), 0.0)
    b = _dist_case(rng, (0.1, -0.02), 0.2)
    return (
        Case(a.args, label="barrel distortion k1=-0.25, k2=0.08, no noise"),
        Case(b.args, label="pincushion, 0.2 px noise"),
    )


def _dist_hidden(rng: np.random.Generator) -> Sequence[Case]:
    return [
        _dist_case(rng, (float(rng.uniform(-0.4, 0.2)), float(rng.uniform(-0.1, 0.15))), n)
        for n in (0.0, 0.3)
    ]


# ------------------------------------------------------------------------------- 6 residuals


def _res_case(rng: np.random.Generator, n_views: int) -> Case:
    k = (float(rng.uniform(-0.3, 0.0)), float(rng.uniform(0.0, 0.1)))
    K, board, poses, views = make_case_scene(rng, n_views, noise_px=0.5, dist=k)
    params = [K[0, 0], K[1, 1], K[0, 2], K[1, 2], k[0], k[1]]
    for r, t in poses:  # a slightly wrong estimate, as in the middle of the refinement
        params += list(r + rng.normal(scale=1e-3, size=3)) + list(t + rng.normal(scale=0.5, size=3))
    params = np.array(params) * np.r_[1 + rng.normal(scale=1e-3, size=6), np.ones(6 * n_views)]
    return Case(
        args=(params, board, views),
        category=f"{n_views} views, distorted lens, parameters near the optimum",
    )


def _res_public() -> Sequence[Case]:
    rng = np.random.default_rng(2026)
    return (
        Case(_res_case(rng, 1).args, label="one view (observed minus predicted, du dv per corner)"),
        Case(
            _res_case(rng, 3).args,
            label="three views, concatenated view after view",
            requires=("several views",),
        ),
    )


def _res_hidden(rng: np.random.Generator) -> Sequence[Case]:
    return [_res_case(rng, 2), _res_case(rng, 4)]


LAB = Lab(
    number="02",
    name="zhang_method",
    title="Zhang's method: calibrating a camera from a flat board",
    summary="Calibrate from views of a flat board: homographies, Zhang's closed form for K, "
    "board poses, a linear distortion start and the refinement's residuals; then a real stereo "
    "camera.",
    minutes=180,
    prerequisites=("Lab 01",),
    objectives=(
        "fit a board-to-image homography by the normalised DLT",
        "derive K in closed form from two constraints per view on B = K^-T K^-1",
        "recover each board's pose from K and H, with the nearest rotation",
        "initialise k1, k2 linearly and write the residuals that Levenberg-Marquardt minimises",
        "judge a calibration: per-view errors, residual patterns, pose variety, sigmas",
    ),
    exercises=(
        Exercise(
            name="fit_board_homography",
            title="Fit the board-to-image homography (normalised DLT)",
            points=2.0,
            mistakes=(
                Mistake(
                    "no_normalisation",
                    _m.fit_board_homography__no_normalisation,
                    names=("normalis",),
                    lacks=("normalisation",),
                    explain="This is what the DLT gives without Hartley normalisation: with "
                    "noise its H differs from the normalised DLT's. Normalise both point sets "
                    "first, then H = inv(Td) @ Hn @ Ts.",
                    note="It fits the corners within 0.05 % of the reference's error, so the "
                    "2026 cases (which fix this year's grades) accept it; the unscored case "
                    "names it.",
                    costs_points=False,
                ),
                Mistake(
                    "denormalised_backwards",
                    _m.fit_board_homography__denormalised_backwards,
                    names=("inv(Td) @ Hn @ Ts",),
                    explain="The normalisation is undone the wrong way round: from "
                    "Td q ~ Hn Ts X, H = inv(Td) @ Hn @ Ts (not Td @ Hn @ inv(Ts)).",
                ),
                Mistake("not_scaled", _m.fit_board_homography__not_scaled, names=("H[2, 2]",)),
                Mistake(
                    "transposed",
                    _m.fit_board_homography__transposed,
                    names=("transpose",),
                    explain="This is H transposed: h lists H row by row, so H = "
                    "h.reshape(3, 3), without .T.",
                ),
                Mistake(
                    "inverse",
                    _m.fit_board_homography__inverse,
                    names=("pixels to the board",),
                    explain="This H maps the pixels to the board: src (the board points) and "
                    "dst (the pixels) are swapped.",
                ),
                Mistake("in_place", _m.fit_board_homography__in_place, names=("in place", "`dst`")),
            ),
            reference=fit_homography,
            public_cases=_h_public,
            hidden_cases=_h_hidden,
            compare=_compare_homography,
            banned=_BANNED_CV
            + (
                "cv2.getPerspectiveTransform",
                "labkit.calib.homography.fit_homographies",
                "labkit.calib.homography._normalised_dlt",
            ),
            hints=(
                "Each correspondence (X, Y) -> (u, v) gives two rows of A h = 0, with h the 9 "
                "entries of H row by row.",
                "Rows: [X, Y, 1, 0, 0, 0, -uX, -uY, -u] and [0, 0, 0, X, Y, 1, -vX, -vY, -v]. h "
                "is the last row "
                "of Vt from np.linalg.svd(A).",
                "First normalise both point sets (centroid to 0, mean distance sqrt(2)) with 3x3 "
                "matrices Ts, Td; "
                "fit Hn on normalised points; then H = inv(Td) @ Hn @ Ts and divide by H[2, 2].",
            ),
            why=(
                "A flat board's image is a homography; Zhang's method reads K out of several of "
                "them."
            ),
        ),
        Exercise(
            name="build_zhang_v",
            title="Stack Zhang's constraints V b = 0",
            points=2.0,
            mistakes=(
                Mistake(
                    "rows_of_H",
                    _m.build_zhang_v__rows_of_H,
                    names=("columns",),
                    explain="This uses the rows of H: Zhang's h_i are the COLUMNS, h_i = H[:, i].",
                ),
                Mistake(
                    "rows_swapped",
                    _m.build_zhang_v__rows_swapped,
                    names=("v_12 first",),
                    explain="Each view's two rows are in the other order: the exercise wants "
                    "v_12 first, then v_11 - v_22 (Zhang's equation 8), so that row 2k is view "
                    "k's orthogonality constraint.",
                ),
                Mistake(
                    "rescaled",
                    _m.build_zhang_v__rescaled,
                    public=False,
                    note="The public homographies already have H[2, 2] = 1; the hidden "
                    "random matrices do not.",
                    names=("as given",),
                    explain="Each H was rescaled (H / H[2, 2]) first: use each H as given; "
                    "the scale of a view's rows does not change b, and the exercise compares "
                    "the rows as they are.",
                ),
                Mistake(
                    "no_symmetric_terms",
                    _m.build_zhang_v__no_symmetric_terms,
                    names=("hi1 hj0",),
                    explain="The mixed terms are missing their mirror halves: B is symmetric, "
                    "so v_ij has hi0 hj1 + hi1 hj0 (and the same for 2-0 and 2-1).",
                ),
            ),
            reference=zhang_v_matrix,
            public_cases=_v_public,
            hidden_cases=_v_hidden,
            rtol=1e-9,
            atol=1e-12,
            hints=(
                "For each H write a helper v(i, j) with columns h_i = H[:, i], returning a "
                "length-6 vector.",
                "v(i, j) = [hi0 hj0, hi0 hj1 + hi1 hj0, hi1 hj1, hi2 hj0 + hi0 hj2, hi2 hj1 + hi1 "
                "hj2, hi2 hj2] "
                "where hik = H[k, i].",
                "Per view append v(0, 1) and v(0, 0) - v(1, 1); return np.array(rows) of shape "
                "(2V, 6).",
            ),
            why=(
                "Each view gives two linear equations on the image of the absolute conic B; V b = "
                "0 collects them."
            ),
        ),
        Exercise(
            name="K_from_conic",
            title="Intrinsics from the absolute conic B",
            points=2.0,
            mistakes=(
                Mistake("in_place_sign", _m.K_from_conic__in_place_sign, names=("in place", "`B`")),
                Mistake("transposed", _m.K_from_conic__transposed, names=("transpose",)),
                Mistake(
                    "no_skew_term",
                    _m.K_from_conic__no_skew_term,
                    names=("gamma v0 / beta",),
                    explain="u0 is missing its skew term: u0 = gamma v0 / beta - B13 alpha^2 / "
                    "lambda (the formula without gamma is right only with zero skew).",
                ),
                Mistake(
                    "focals_swapped",
                    _m.K_from_conic__focals_swapped,
                    names=("alpha and beta",),
                    explain="alpha and beta are swapped: K[0, 0] = alpha = sqrt(lambda / B11), "
                    "K[1, 1] = beta.",
                ),
                Mistake("cholesky", _m.K_from_conic__cholesky, loses_points=False),
            ),
            reference=K_from_B,
            public_cases=_b_public,
            hidden_cases=_b_hidden,
            rtol=1e-7,
            atol=1e-7,
            hints=(
                "B is only known up to scale and sign (the SVD may return -B). Zhang's formulas "
                "give the same K for any non-zero multiple of B (the computed lambda absorbs it), "
                "so use them as they are; B11 = B[0, 0], B12 = B[0, 1], B22 = B[1, 1], "
                "B13 = B[0, 2], B23 = B[1, 2], B33 = B[2, 2].",
                "Zhang's Appendix B: v0 = (B12 B13 - B11 B23) / (B11 B22 - B12^2), "
                "lambda = B33 - (B13^2 + v0 (B12 B13 - B11 B23)) / B11.",
                "alpha = sqrt(lambda / B11), beta = sqrt(lambda B11 / (B11 B22 - B12^2)), "
                "gamma = -B12 alpha^2 beta / lambda, u0 = gamma v0 / beta - B13 alpha^2 / lambda.",
            ),
            why=(
                "B = K^-T K^-1 holds all five intrinsics; this closed form is what makes Zhang's "
                "method need no initial guess."
            ),
        ),
        Exercise(
            name="pose_from_homography",
            title="Board pose from K and H",
            points=2.0,
            mistakes=(
                Mistake(
                    "no_sign_fix",
                    _m.pose_from_homography__no_sign_fix,
                    names=("in front of the camera",),
                    explain="With -H this puts the board behind the camera: flip the sign of "
                    "lambda when lambda * M[2, 2] < 0, so that t[2] > 0 (the board in front of "
                    "the camera).",
                ),
                Mistake(
                    "no_orthogonalisation",
                    _m.pose_from_homography__no_orthogonalisation,
                    names=("nearest rotation",),
                    lacks=("nearest rotation",),
                    explain="This is [r1 r2 r1 x r2] as it is, right only without noise: "
                    "replace it by the nearest rotation, U diag(1, 1, det(U Wt)) Wt from its "
                    "SVD.",
                ),
                Mistake(
                    "R_transposed", _m.pose_from_homography__R_transposed, names=("transpose",)
                ),
                Mistake(
                    "H_not_K_inverse",
                    _m.pose_from_homography__H_not_K_inverse,
                    names=("inv(K) @ H",),
                    explain="This uses H itself: [r1 r2 t] is proportional to M = inv(K) @ H.",
                ),
                Mistake(
                    "unnormalised_t",
                    _m.pose_from_homography__unnormalised_t,
                    names=("t = lam M[:, 2]",),
                    explain="t is not scaled like r1 and r2: t = lam M[:, 2] with the same "
                    "lam = 1 / ||M[:, 0]||.",
                ),
            ),
            reference=extrinsics_from_homography,
            public_cases=_pose_public,
            hidden_cases=_pose_hidden,
            rtol=1e-7,
            atol=1e-9,
            banned=_BANNED_CV
            + (
                "cv2.solvePnP",
                "cv2.decomposeHomographyMat",
                "labkit.geometry.nearest_rotation",
                "labkit.calib.closed_form.extrinsics_from_homographies",
            ),
            hints=(
                "M = inv(K) @ H is [r1 r2 t] up to scale: r1 = lam M[:, 0], r2 = lam M[:, 1], "
                "t = lam M[:, 2] with lam = 1 / ||M[:, 0]|| (so that ||r1|| = 1).",
                "H may have either sign: if lam * M[2, 2] < 0, flip lam, so that t[2] > 0 (the "
                "board is in front of the camera); r3 = np.cross(r1, r2).",
                "[r1 r2 r3] is not exactly a rotation with noisy H: U, S, Wt = np.linalg.svd of "
                "it, R = U @ np.diag([1, 1, np.linalg.det(U @ Wt)]) @ Wt (det R = +1); return "
                "(R, t) with t = lam M[:, 2] (not re-normalised).",
            ),
            why=(
                "The poses start the refinement and tell you where the board was - and where the "
                "camera was."
            ),
        ),
        Exercise(
            name="init_radial_distortion",
            title="Initialise k1, k2 by linear least squares",
            points=2.0,
            mistakes=(
                Mistake(
                    "r_from_observed",
                    _m.init_radial_distortion__r_from_observed,
                    names=("ideal",),
                    explain="r was computed from the observed (distorted) pixels: Zhang's "
                    "equations use r of the IDEAL point, x = (u - u0) / fx with q_ideal.",
                ),
                Mistake("rhs_reversed", _m.init_radial_distortion__rhs_reversed, names=("sign",)),
                Mistake(
                    "r_in_pixels",
                    _m.init_radial_distortion__r_in_pixels,
                    names=("normalised",),
                    explain="r^2 was computed in pixels: r^2 = x^2 + y^2 with the normalised "
                    "x = (u - u0) / fx, y = (v - v0) / fy.",
                ),
                Mistake(
                    "centre_swapped",
                    _m.init_radial_distortion__centre_swapped,
                    names=("u0 = K[0, 2]",),
                    explain="u0 and v0 are swapped: u0 = K[0, 2], v0 = K[1, 2].",
                ),
            ),
            reference=init_radial_distortion_reference,
            public_cases=_dist_public,
            hidden_cases=_dist_hidden,
            rtol=1e-6,
            atol=1e-9,
            banned=("labkit.calib.zhang.fit_distortion_linear",),
            hints=(
                "Normalised ideal points: x = (u - u0) / fx, y = (v - v0) / fy for the IDEAL "
                "pixels (zero skew here; fx = K[0, 0], u0 = K[0, 2], ...); r^2 = x^2 + y^2.",
                "Each point gives two rows: [(u - u0) r^2, (u - u0) r^4] and [(v - v0) r^2, (v - "
                "v0) r^4]; "
                "the right-hand side is observed - ideal.",
                "Stack D (2N, 2) and d (2N,), then np.linalg.lstsq(D, d, rcond=None)[0] is (k1, "
                "k2).",
            ),
            why=(
                "Distortion is linear in k1, k2 once K and the poses are known, so a linear solve "
                "gives a good start."
            ),
        ),
        Exercise(
            name="zhang_residuals",
            title="The residual vector of the refinement",
            points=3.0,
            mistakes=(
                Mistake(
                    "predicted_minus_observed",
                    _m.zhang_residuals__predicted_minus_observed,
                    names=("observed - predicted",),
                ),
                Mistake(
                    "no_distortion",
                    _m.zhang_residuals__no_distortion,
                    names=("ideal lens",),
                    explain="This is the prediction without distortion, right only for an "
                    "ideal lens: multiply x and y by s = 1 + k1 r^2 + k2 r^4.",
                ),
                Mistake(
                    "u_then_v",
                    _m.zhang_residuals__u_then_v,
                    names=("du dv per corner",),
                    explain="Each view's residuals are ordered all du, then all dv: the "
                    "exercise wants du dv per corner, (q - q_hat).ravel().",
                ),
                Mistake(
                    "R_not_transposed",
                    _m.zhang_residuals__R_not_transposed,
                    names=("board @ R.T",),
                    explain="This is what board @ R + t gives: with one point per row, R X for "
                    "every row is board @ R.T.",
                ),
                Mistake(
                    "first_pose_only",
                    _m.zhang_residuals__first_pose_only,
                    names=("own rvec",),
                    lacks=("several views",),
                    explain="Every view uses the first view's pose: view j has its own rvec "
                    "params[6+6j : 9+6j] and tvec params[9+6j : 12+6j].",
                ),
                Mistake(
                    "r_not_squared",
                    _m.zhang_residuals__r_not_squared,
                    names=("r^2",),
                    explain="The distortion factor uses r and r^2: it is s = 1 + k1 r^2 + "
                    "k2 r^4, with r^2 = x^2 + y^2.",
                ),
            ),
            reference=zhang_residuals_reference,
            public_cases=_res_public,
            hidden_cases=_res_hidden,
            rtol=1e-7,
            atol=1e-7,
            banned=(
                "cv2.projectPoints",
                "labkit.calib.zhang.residuals_from_params",
                "labkit.calib.zhang.project_points",
                "labkit.calib.zhang.planar_problem",
            ),
            hints=(
                "Split params: fx, fy, cx, cy, k1, k2 = params[:6]; view j (from 0) has "
                "rvec = params[6+6j : 9+6j] and tvec = params[9+6j : 12+6j].",
                "Per view: p = board @ R.T + t (R from the rvec with labkit.geometry.R_from_rvec), "
                "x = p[:,0]/p[:,2], y = p[:,1]/p[:,2], r2 = x^2 + y^2, s = 1 + k1 r2 + k2 r2^2.",
                "Predicted pixels: q_hat = np.column_stack([fx x s + cx, fy y s + cy]); the "
                "residual of view j is (image_points[j] - q_hat).ravel() (observed minus "
                "predicted, du dv per corner); np.concatenate the views in order.",
            ),
            why=(
                "Levenberg-Marquardt only needs this function (and its Jacobian): it is the whole "
                "model being fitted."
            ),
        ),
    ),
)
