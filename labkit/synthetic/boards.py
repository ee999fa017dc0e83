"""Calibration targets: a planar chessboard's corners, and the same board as a 3-D rig."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from labkit._validate import check_pattern_size, check_positive
from labkit.errors import DegenerateConfigurationError

__all__ = ["make_chessboard", "make_rig_points"]


def make_chessboard(pattern_size: Any = (9, 6), square_size: float = 1.0) -> NDArray[np.float64]:
    """Return the inner corners of a planar chessboard in its own frame.

    Parameters
    ----------
    pattern_size : (columns, rows) or str
        Inner corners per row and per column, like OpenCV (``(9, 6)`` or ``"9x6"``).
    square_size : float
        Side of one square, in the unit you want the calibration in (e.g. mm).

    Returns
    -------
    (N, 3) ndarray of float64
        ``N = columns * rows`` points with ``z = 0``, in OpenCV's order: row-major, ``x``
        varies fastest along a row of ``columns`` corners, then ``y`` row by row.

    Notes
    -----
    Corner ``(i, j)`` (column ``i``, row ``j``) is at ``(i s, j s, 0)``; the board's squares
    extend one square beyond the inner corners on every side.

    Examples
    --------
    >>> b = make_chessboard((3, 2), square_size=10)
    >>> b.shape
    (6, 3)
    >>> b[:4]
    array([[ 0.,  0.,  0.],
           [10.,  0.,  0.],
           [20.,  0.,  0.],
           [ 0., 10.,  0.]])
    """
    cols, rows = check_pattern_size(pattern_size)
    s = check_positive(square_size, name="square_size")
    jj, ii = np.mgrid[0:rows, 0:cols]
    return np.column_stack([ii.ravel() * s, jj.ravel() * s, np.zeros(cols * rows)]).astype(
        np.float64
    )


def make_rig_points(
    pattern_size: Any = (9, 6),
    square_size: float = 25.0,
    heights: Sequence[float] = (0.0, 50.0, 100.0),
) -> NDArray[np.float64]:
    """Return a non-planar calibration rig: one board at several known heights.

    Like a teaching lab's target: a printed grid moved along its normal on a stage to
    known heights, so the 3-D points are known and not coplanar (the DLT needs that).

    Parameters
    ----------
    pattern_size : (columns, rows) or str
        Inner corners of the board.
    square_size : float
        Grid spacing (e.g. mm).
    heights : sequence of float
        Heights along the board normal (rig ``z``), in the same unit; at least two
        distinct values.

    Returns
    -------
    (len(heights) * columns * rows, 3) ndarray of float64
        The board's corners (OpenCV order) at each height in turn, ``z = height``.

    Raises
    ------
    DegenerateConfigurationError
        If fewer than two distinct heights are given (the rig would be planar).

    Examples
    --------
    >>> p = make_rig_points((3, 2), square_size=1.0, heights=(0, 2))
    >>> p.shape, np.unique(p[:, 2]).tolist()
    ((12, 3), [0.0, 2.0])
    """
    board = make_chessboard(pattern_size, square_size)
    h = np.asarray(heights, dtype=np.float64).ravel()
    if h.size == 0 or not np.all(np.isfinite(h)):
        raise ValueError(f"expected `heights` as a sequence of finite numbers, got {heights!r}")
    if np.unique(h).size < 2:
        raise DegenerateConfigurationError(
            f"`heights` has {np.unique(h).size} distinct value(s): the rig would be planar; "
            "give at least two different heights, e.g. heights=(0, 50, 100)"
        )
    return np.concatenate([board + [0.0, 0.0, z] for z in h])
