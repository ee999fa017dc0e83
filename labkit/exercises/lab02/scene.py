"""Lab 02's scene: small seeded views of a planar chessboard seen by a pinhole camera.

:func:`make_case_scene` makes the boards, poses and pixels the cases of
:mod:`labkit.exercises.lab02.spec` are built from.
"""

from __future__ import annotations

import numpy as np

from labkit.calib.zhang import project_points
from labkit.geometry import R_from_rvec

__all__ = ["make_case_scene"]


def make_case_scene(
    rng: np.random.Generator,
    n_views: int = 4,
    *,
    noise_px: float = 0.0,
    pattern: tuple[int, int] = (7, 5),
    square: float = 30.0,
    dist: tuple[float, float] = (0.0, 0.0),
):
    """Make a small seeded scene: K, board (N, 3), poses (rvec, tvec) and pixels per view.

    Examples
    --------
    >>> K, board, poses, views = make_case_scene(np.random.default_rng(0), 3)
    >>> board.shape, len(poses), views[0].shape
    ((35, 3), 3, (35, 2))
    """
    f = rng.uniform(500, 900)
    K = np.array(
        [
            [f, 0.0, rng.uniform(300, 340)],
            [0.0, f * rng.uniform(0.97, 1.03), rng.uniform(220, 260)],
            [0.0, 0.0, 1.0],
        ]
    )
    cols, rows = pattern
    X, Y = np.meshgrid(np.arange(cols, dtype=float), np.arange(rows, dtype=float))
    board = np.column_stack([X.ravel(), Y.ravel(), np.zeros(cols * rows)]) * square
    centre = board.mean(axis=0)
    d = np.array([dist[0], dist[1], 0.0, 0.0, 0.0])
    poses, views = [], []
    for v in range(n_views):
        ang = 2 * np.pi * (v + rng.uniform(-0.2, 0.2)) / n_views
        tilt = np.radians(rng.uniform(15, 40))
        rvec = tilt * np.array([np.cos(ang), np.sin(ang), 0.0]) + [0, 0, rng.uniform(-0.2, 0.2)]
        R = R_from_rvec(rvec)
        t = -R @ centre + np.array(
            [rng.uniform(-20, 20), rng.uniform(-20, 20), f * 0.6 + rng.uniform(-30, 30)]
        )
        q = project_points(board, K, d, rvec, t)
        views.append(q + rng.normal(scale=noise_px, size=q.shape) if noise_px else q)
        poses.append((rvec, t))
    return K, board, poses, views
