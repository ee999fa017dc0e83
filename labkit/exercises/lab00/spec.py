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

from labkit.exercises.lab00.scene import cube_corners, make_pose
from labkit.geometry import R_from_rvec, from_homogeneous, to_homogeneous
from labkit.labformat import Case, Exercise, Lab

__all__ = ["LAB", "intrinsic_matrix_reference", "project_pinhole_reference"]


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
        Case(args=(cube_corners(2.0),), label="8 points in 3-D (N=8, d=3): the result is (8, 4)"),
    )


def _to_h_hidden(rng: np.random.Generator) -> Sequence[Case]:
    cases = []
    for n, d in ((1, 2), (int(rng.integers(5, 40)), 3), (int(rng.integers(2, 10)), 2)):
        cases.append(Case(args=(rng.normal(scale=100.0, size=(n, d)),)))
    return cases


def _from_h_public() -> Sequence[Case]:
    return (
        Case(
            args=(np.array([[2.0, 4.0, 2.0], [3.0, -6.0, -3.0]]),),
            label="2 pixels (N=2, d=2), one with w < 0",
        ),
        Case(
            args=(np.array([[1.0, 2.0, 3.0, 0.5], [0.0, 0.0, 10.0, 10.0]]),),
            label="2 points in 3-D (N=2, d=3)",
        ),
    )


def _from_h_hidden(rng: np.random.Generator) -> Sequence[Case]:
    cases = []
    for n, d in ((int(rng.integers(3, 30)), 3), (int(rng.integers(3, 30)), 4), (1, 3)):
        x = rng.normal(scale=10.0, size=(n, d))
        x[:, -1] = rng.choice([-1.0, 1.0], size=n) * rng.uniform(0.2, 5.0, size=n)
        cases.append(Case(args=(x,)))
    return cases


def _k_public() -> Sequence[Case]:
    return (
        Case(args=(800.0, 800.0, 319.5, 239.5), label="square pixels, 640x480 image"),
        Case(args=(1200.0, 1100.0, 960.0, 540.0), label="fx != fy, 1920x1080 image"),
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
            )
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
        cases.append(Case(args=(K, R, t, X)))
    return cases


LAB = Lab(
    number="00",
    name="orientation",
    title="Orientation: homogeneous coordinates and the pinhole camera",
    exercises=(
        Exercise(
            name="to_homogeneous_points",
            title="Append a 1 to every point",
            points=1.0,
            reference=to_homogeneous,
            public_cases=_to_h_public,
            hidden_cases=_to_h_hidden,
            rtol=0.0,
            atol=1e-12,
            hints=(
                "The input is an (N, d) array, one point per row; the output is an "
                "(N, d + 1) NumPy array of floats: the same rows with a 1 at the end.",
                "Build a column of ones with np.ones((N, 1)) where N = p.shape[0].",
                "np.hstack([p, np.ones((p.shape[0], 1))]) does it; convert p with "
                "np.asarray(p, dtype=float) first.",
            ),
            why="Homogeneous coordinates turn the pinhole projection into a single matrix product.",
        ),
        Exercise(
            name="from_homogeneous_points",
            title="Divide by the last coordinate",
            points=1.0,
            reference=from_homogeneous,
            public_cases=_from_h_public,
            hidden_cases=_from_h_hidden,
            rtol=1e-12,
            atol=1e-12,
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
            banned=("labkit.models.pinhole.PinholeCamera", "cv2.projectPoints"),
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
        ),
    ),
)
