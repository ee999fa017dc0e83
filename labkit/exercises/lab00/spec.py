"""Lab 00 (orientation): the specification: references, cases, hints, banned calls.

A short lab that teaches the lab format itself: write a function in place of its
``raise NotImplementedError`` stub, run ``labkit.check("name")``, ask
``labkit.hint("name")`` when stuck. The four warm-up exercises are the first bricks of
every later lab.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from labkit.exercises.lab00 import mistakes as m
from labkit.exercises.lab00.scene import cube_corners, make_pose
from labkit.geometry import R_from_rvec
from labkit.labformat import Case, Exercise, Lab, Mistake

__all__ = [
    "LAB",
    "to_homogeneous_points_reference",
    "from_homogeneous_points_reference",
    "intrinsic_matrix_reference",
    "project_pinhole_reference",
]


def to_homogeneous_points_reference(p: ArrayLike) -> NDArray[np.float64]:
    """Append a 1 to every row (reference of ``to_homogeneous_points``).

    The same numbers as :func:`labkit.geometry.to_homogeneous`, written as a student would;
    ``labkit.show_solution`` shows this function.

    Examples
    --------
    >>> to_homogeneous_points_reference([[2, 3], [5, 7]])
    array([[2., 3., 1.],
           [5., 7., 1.]])
    """
    p = np.asarray(p, dtype=float)
    return np.hstack([p, np.ones((p.shape[0], 1))])


def from_homogeneous_points_reference(ph: ArrayLike) -> NDArray[np.float64]:
    """Divide each row by its last coordinate (reference of ``from_homogeneous_points``).

    The same numbers as :func:`labkit.geometry.from_homogeneous` (which also refuses points
    at infinity), written as a student would; ``labkit.show_solution`` shows this function.

    Examples
    --------
    >>> from_homogeneous_points_reference([[4, 6, 2], [3, -6, -3]])
    array([[ 2.,  3.],
           [-1.,  2.]])
    """
    ph = np.asarray(ph, dtype=float)
    return ph[:, :-1] / ph[:, -1:]


def intrinsic_matrix_reference(fx: float, fy: float, cx: float, cy: float) -> NDArray[np.float64]:
    """Return the library camera's ``K`` (reference of ``intrinsic_matrix``).

    Examples
    --------
    >>> intrinsic_matrix_reference(500, 510, 320, 240)
    array([[500.,   0., 320.],
           [  0., 510., 240.],
           [  0.,   0.,   1.]])
    """
    from labkit.models import PinholeCamera

    return PinholeCamera(fx, fy, cx, cy).K


def project_pinhole_reference(
    K: ArrayLike, R: ArrayLike, t: ArrayLike, X: ArrayLike
) -> NDArray[np.float64]:
    """Project world points ``X`` to pixels, ``q ~ K (R X + t)`` (reference of ``project_pinhole``).

    Examples
    --------
    >>> K = [[100, 0, 50], [0, 100, 40], [0, 0, 1]]
    >>> project_pinhole_reference(K, np.eye(3), [0, 0, 2], [[0.2, -0.4, 0.0]])
    array([[60., 20.]])
    """
    from labkit.models import PinholeCamera

    p_cam = np.asarray(X, dtype=np.float64) @ np.asarray(R, dtype=np.float64).T + np.asarray(
        t, dtype=np.float64
    )
    return PinholeCamera.from_K(K).project(p_cam)


# ------------------------------------------------------------------------------- cases


def _to_h_public() -> Sequence[Case]:
    return (
        Case(
            args=(np.array([[0.0, 0.0], [319.5, 239.5], [-2.0, 7.25]]),),
            label="3 pixels (N=3, d=2)",
        ),
        Case(args=(cube_corners(2.0)[:4],), label="4 points in 3-D (N=4, d=3)"),
        Case(args=(cube_corners(2.0),), label="8 cube corners (N=8, d=3)"),
        Case(
            args=([[2, 3], [5, 7]],),
            label="a Python list of ints, [[2, 3], [5, 7]] (the example in the text)",
            scored=False,  # added after the 2026 hand-in: checked, named, no points
            requires=("list input",),
        ),
    )


def _to_h_hidden(rng: np.random.Generator) -> Sequence[Case]:
    cases = []
    categories = ("a single 2-D point (N=1)", "many 3-D points", "a few 2-D points")
    for (n, d), category in zip(
        ((1, 2), (int(rng.integers(5, 40)), 3), (int(rng.integers(2, 10)), 2)),
        categories,
        strict=True,
    ):
        cases.append(Case(args=(rng.normal(scale=100.0, size=(n, d)),), category=category))
    return cases


def _from_h_public() -> Sequence[Case]:
    return (
        Case(
            args=(np.array([[2.0, 4.0, 2.0], [3.0, -6.0, -3.0]]),),
            label="2 pixels (N=2, d=2), one with w < 0",
            requires=("negative w",),
        ),
        Case(
            args=(np.array([[1.0, 2.0, 3.0, 0.5], [0.0, 0.0, 10.0, 10.0]]),),
            label="2 points in 3-D (N=2, d=3)",
        ),
        Case(
            args=(np.array([[3.0, 5.0, 2.0], [1.0, 2.0, 3.0], [7.0, -1.0, -4.0]]),),
            label="3 pixels whose coordinates are not whole numbers (1.5, 1/3, -1.75, ...)",
            scored=False,  # added after the 2026 hand-in: checked, named, no points
            requires=("true division",),
        ),
        Case(
            args=([[4, 6, 2], [1, 3, -2], [7, 2, 3]],),
            label="a Python list of ints, [[4, 6, 2], [1, 3, -2], [7, 2, 3]]",
            scored=False,  # added after the 2026 hand-in: checked, named, no points
            requires=("list input", "true division"),
        ),
    )


def _from_h_hidden(rng: np.random.Generator) -> Sequence[Case]:
    cases = []
    categories = (
        "2-D points, some with w < 0",
        "3-D points, some with w < 0",
        "a single 2-D point (N=1)",
    )
    for (n, d), category in zip(
        ((int(rng.integers(3, 30)), 3), (int(rng.integers(3, 30)), 4), (1, 3)),
        categories,
        strict=True,
    ):
        x = rng.normal(scale=10.0, size=(n, d))
        x[:, -1] = rng.choice([-1.0, 1.0], size=n) * rng.uniform(0.2, 5.0, size=n)
        cases.append(Case(args=(x,), category=category))
    return cases


def _k_public() -> Sequence[Case]:
    return (
        Case(args=(800.0, 800.0, 319.5, 239.5), label="square pixels, 640x480 image"),
        Case(
            args=(1200.0, 1100.0, 960.0, 540.0),
            label="fx != fy, principal point (960, 540)",
            requires=("fx != fy",),
        ),
    )


def _k_hidden(rng: np.random.Generator) -> Sequence[Case]:
    return [
        Case(
            args=tuple(
                float(v)
                for v in (
                    rng.uniform(200, 3000),
                    rng.uniform(200, 3000),
                    rng.uniform(0, 2000),
                    rng.uniform(0, 1500),
                )
            ),
            category="random focal lengths (fx != fy) and principal point",
        )
        for _ in range(3)
    ]


def _proj_public() -> Sequence[Case]:
    K = np.array([[800.0, 0.0, 319.5], [0.0, 800.0, 239.5], [0.0, 0.0, 1.0]])
    return (
        Case(
            args=(K, np.eye(3), np.array([0.0, 0.0, 5.0]), cube_corners(1.0)),
            label="a unit cube 5 m in front of the camera (R = I)",
        ),
        Case(
            args=(K, R_from_rvec([0.0, 0.3, 0.0]), np.array([0.2, -0.1, 4.0]), cube_corners(0.5)),
            label="a half-metre cube, camera turned 17 degrees about y (R != I)",
            requires=("rotation",),
        ),
    )


def _proj_hidden(rng: np.random.Generator) -> Sequence[Case]:
    cases = []
    for _ in range(3):
        f = rng.uniform(300, 1500)
        K = np.array(
            [
                [f, 0.0, rng.uniform(200, 700)],
                [0.0, f * rng.uniform(0.9, 1.1), rng.uniform(150, 500)],
                [0.0, 0.0, 1.0],
            ]
        )
        R, t = make_pose(rng)
        X = rng.uniform(-1.0, 1.0, size=(int(rng.integers(4, 30)), 3))
        cases.append(
            Case(args=(K, R, t, X), category="a random pose 4 to 8 m from the points, fx != fy")
        )
    return cases


LAB = Lab(
    number="00",
    name="orientation",
    title="Orientation: homogeneous coordinates and the pinhole camera",
    summary="How every lab works (write, check, hint, hand in), on homogeneous coordinates, "
    "the intrinsic matrix K and the pinhole projection.",
    minutes=20,
    prerequisites=("Python and a little NumPy",),
    objectives=(
        "write points as homogeneous coordinates and back",
        "build the intrinsic matrix K from fx, fy, cx, cy",
        "project 3-D points to pixels with K, R and t, one point per row",
        "use labkit.check, labkit.hint and `labkit check NOTEBOOK`",
    ),
    exercises=(
        Exercise(
            name="to_homogeneous_points",
            title="Append a 1 to every point",
            points=1.0,
            reference=to_homogeneous_points_reference,
            public_cases=_to_h_public,
            hidden_cases=_to_h_hidden,
            rtol=0.0,
            atol=1e-12,
            banned=("labkit.geometry.to_homogeneous",),
            hints=(
                "The input is an (N, d) array, one point per row; the output is an "
                "(N, d + 1) NumPy array of floats: the same rows with a 1 at the end.",
                "Build a column of ones with np.ones((N, 1)) where N = p.shape[0].",
                "np.hstack([p, np.ones((p.shape[0], 1))]) does it; convert p with "
                "np.asarray(p, dtype=float) first.",
            ),
            why="Homogeneous coordinates turn the pinhole projection into a single matrix product.",
            mistakes=(
                Mistake(
                    "zeros",
                    m.to_homogeneous_points__zeros,
                    names=("ones",),
                    explain="The appended column must hold ones, (x, y, 1): a 0 there makes "
                    "a point at infinity, not the same point.",
                ),
                Mistake("ones_first", m.to_homogeneous_points__ones_first, names=("order",)),
                Mistake("flattened", m.to_homogeneous_points__flattened, names=("flat",)),
                Mistake("transposed", m.to_homogeneous_points__transposed, names=("transposed",)),
                Mistake(
                    "no_asarray",
                    m.to_homogeneous_points__no_asarray,
                    names=("python list", "np.asarray"),
                    lacks=("list input",),
                    note="`p.shape` on a list raises AttributeError; the text says the input "
                    "may be a list. Only the unscored list case catches it: no points.",
                    costs_points=False,
                ),
                Mistake(
                    "int_output", m.to_homogeneous_points__int_output, names=("whole numbers",)
                ),
            ),
        ),
        Exercise(
            name="from_homogeneous_points",
            title="Divide by the last coordinate",
            points=1.0,
            reference=from_homogeneous_points_reference,
            public_cases=_from_h_public,
            hidden_cases=_from_h_hidden,
            rtol=1e-12,
            atol=1e-12,
            banned=("labkit.geometry.from_homogeneous",),
            hints=(
                "(x, y, w) and (2x, 2y, 2w) are the same point: divide the first d "
                "coordinates of each row by its last one (keep the sign of w). "
                "The result has one column fewer than the input.",
                "ph[:, :-1] is every column but the last; ph[:, -1:] keeps the last column "
                "as an (N, 1) array, which broadcasts row by row against ph[:, :-1] "
                "(ph[:, -1], of shape (N,), does not).",
                "ph = np.asarray(ph, dtype=float), then return ph[:, :-1] / ph[:, -1:].",
            ),
            why="Every projection ends with this division: it is where depth disappears.",
            mistakes=(
                Mistake(
                    "in_place",
                    m.from_homogeneous_points__in_place,
                    names=("in place", "`ph`"),
                    note="`ph /= w` changes the caller's array; the task says not to.",
                ),
                Mistake(
                    "flat_w",
                    m.from_homogeneous_points__flat_w,
                    names=("(N, 1)",),
                    explain="You divided by ph[:, -1], of shape (N,), which NumPy broadcasts "
                    "along the columns, not the rows: keep the last column as an (N, 1) "
                    "array with ph[:, -1:].",
                ),
                Mistake(
                    "abs_w",
                    m.from_homogeneous_points__abs_w,
                    names=("negative",),
                    lacks=("negative w",),
                    explain="The rows whose last coordinate is negative come out with the "
                    "wrong sign: divide by w itself, not by |w|.",
                ),
                Mistake("no_division", m.from_homogeneous_points__no_division, names=("division",)),
                Mistake(
                    "keeps_w", m.from_homogeneous_points__keeps_w, names=("one column too many",)
                ),
                Mistake(
                    "floor_division",
                    m.from_homogeneous_points__floor_division,
                    names=("whole numbers", "`//`"),
                    lacks=("true division",),
                ),
                Mistake(
                    "rounded",
                    m.from_homogeneous_points__rounded,
                    names=("whole numbers", "np.round"),
                    lacks=("true division",),
                ),
                Mistake(
                    "int_buffer",
                    m.from_homogeneous_points__int_buffer,
                    names=("whole numbers", "zeros_like"),
                    lacks=("list input",),
                    note="Only an integer input makes the buffer integer: the list case, "
                    "which is unscored (added after the 2026 hand-in): no points.",
                    costs_points=False,
                ),
                Mistake(
                    "no_asarray",
                    m.from_homogeneous_points__no_asarray,
                    names=("python list", "np.asarray"),
                    lacks=("list input",),
                    note="`ph[:, :-1]` on a list raises TypeError; the text says the input "
                    "may be a list. Only the unscored list case catches it: no points.",
                    costs_points=False,
                ),
            ),
        ),
        Exercise(
            name="intrinsic_matrix",
            title="Build the intrinsic matrix K",
            points=1.0,
            reference=intrinsic_matrix_reference,
            public_cases=_k_public,
            hidden_cases=_k_hidden,
            rtol=1e-12,
            atol=1e-12,
            banned=("labkit.models.pinhole.PinholeCamera", "cv2.initCameraMatrix2D"),
            hints=(
                "K is 3x3 and upper triangular: focal lengths on the diagonal, the "
                "principal point in the last column (K[0, 2] = cx, K[1, 2] = cy).",
                "The bottom row is (0, 0, 1); the skew K[0, 1] is 0 here.",
                "np.array([[fx, 0, cx], [0, fy, cy], [0, 0, 1]], dtype=float).",
            ),
            why="K turns camera-frame directions into pixels; calibration estimates it.",
            mistakes=(
                Mistake("transposed", m.intrinsic_matrix__transposed, names=("transpose",)),
                Mistake(
                    "focals_swapped",
                    m.intrinsic_matrix__focals_swapped,
                    names=("fx and fy are swapped",),
                    lacks=("fx != fy",),
                    explain="fx and fy are swapped: K[0, 0] is fx, the focal length along u "
                    "(the image's x axis, across its width); K[1, 1] is fy.",
                ),
                Mistake(
                    "centre_swapped",
                    m.intrinsic_matrix__centre_swapped,
                    names=("cx and cy are swapped",),
                    explain="cx and cy are swapped: K[0, 2] is cx, the u (x, across the "
                    "width) coordinate of the principal point; K[1, 2] is cy.",
                ),
                Mistake(
                    "corner_origin", m.intrinsic_matrix__corner_origin, names=("pixel-origin",)
                ),
                Mistake("flat", m.intrinsic_matrix__flat, names=("flat",)),
                Mistake(
                    "bottom_row_zero",
                    m.intrinsic_matrix__bottom_row_zero,
                    names=("bottom row", "(0, 0, 1)"),
                ),
            ),
        ),
        Exercise(
            name="project_pinhole",
            title="Project world points with K, R and t",
            points=2.0,
            reference=project_pinhole_reference,
            public_cases=_proj_public,
            hidden_cases=_proj_hidden,
            rtol=1e-9,
            atol=1e-9,
            banned=(
                "labkit.models.pinhole.PinholeCamera",
                "labkit.models.pinhole.pinhole_pixels",
                "labkit.calib.dlt.project_with_P",
                "cv2.projectPoints",
            ),
            hints=(
                "Three steps: move the points into the camera frame (R X + t), multiply "
                "by K, divide by the last coordinate. An (N, 3) result means the division "
                "is missing.",
                "With one point per row, R X + t for every row is X @ R.T + t and K p for "
                "every row is p_cam @ K.T; both are (N, 3) arrays.",
                "p_cam = X @ R.T + t; q_h = p_cam @ K.T; return q_h[:, :2] / q_h[:, 2:]  "
                "(your from_homogeneous_points does that last division).",
            ),
            why="This one line is the camera model that every calibration in this course estimates.",  # noqa: E501
            mistakes=(
                Mistake(
                    "no_division", m.project_pinhole__no_division, names=("one column too many",)
                ),
                Mistake("dropped_w", m.project_pinhole__dropped_w, names=("division",)),
                Mistake(
                    "R_not_transposed",
                    m.project_pinhole__R_not_transposed,
                    names=("X @ R.T",),
                    lacks=("rotation",),
                    explain="This is what X @ R + t gives: with one point per row, R X for "
                    "every row is X @ R.T, not X @ R.",
                ),
                Mistake(
                    "K_not_transposed",
                    m.project_pinhole__K_not_transposed,
                    names=("p @ K.T",),
                    explain="This is what p @ K gives: with one point per row, K p for every "
                    "row is p @ K.T, not p @ K.",
                ),
                Mistake(
                    "no_translation",
                    m.project_pinhole__no_translation,
                    names=("translation",),
                    explain="This is what R X gives without the translation: the camera-frame "
                    "point is R X + t.",
                ),
                Mistake(
                    "inverse_pose",
                    m.project_pinhole__inverse_pose,
                    names=("inverse",),
                    explain="This is the inverse pose, R.T (X - t): (R, t) maps world "
                    "coordinates into the camera frame, p = R X + t.",
                ),
                Mistake("uv_swapped", m.project_pinhole__uv_swapped, names=("another order",)),
                Mistake("corner_origin", m.project_pinhole__corner_origin, names=("pixel-origin",)),
                Mistake(
                    "t_subtracted",
                    m.project_pinhole__t_subtracted,
                    names=("behind the camera", "+ t"),
                    explain="This is what X @ R.T - t gives: t subtracted instead of added "
                    "puts the points behind the camera (negative depth), and their pixels "
                    "come out (roughly) mirrored through the principal point. The camera-frame "
                    "point is R X + t: X @ R.T + t.",
                ),
                Mistake(
                    "floor_division",
                    m.project_pinhole__floor_division,
                    names=("whole numbers", "from_homogeneous_points"),
                    explain="Your pixels are whole numbers, the expected ones are not: the "
                    "last division truncates (`//`, np.round, int(), an integer array). If "
                    "you call your from_homogeneous_points here, check that it divides with "
                    "`/`: its own check has a case whose answers are not whole numbers.",
                ),
                Mistake(
                    "t_column",
                    m.project_pinhole__t_column,
                    names=("keeps its shape (d,)",),
                    note="`t.reshape(3, 1)` against (N, 3) rows: the broadcast error's advice "
                    "must say to keep t 1-D, not to make a column.",
                ),
            ),
        ),
    ),
)
