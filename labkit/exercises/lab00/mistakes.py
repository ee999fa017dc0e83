"""Lab 00's mistake catalogue: the wrong implementations students really write.

One function per mistake, named ``<exercise>__<mistake>``, with the exercise's signature.
Each is self-contained (NumPy as ``np`` only, no other exercise): ``tests/test_mistakes.py``
pastes its source into the master notebook, renamed to the exercise, to check that the
grader takes points off and that its feedback names the mistake. The catalogue itself (what
the message must name, the concepts each mistake lacks) is in :mod:`.spec`.
"""

from __future__ import annotations

import numpy as np

# ------------------------------------------------------------------- to_homogeneous_points


def to_homogeneous_points__zeros(p):
    """Append a 0 instead of a 1 (a point at infinity)."""
    p = np.asarray(p, dtype=float)
    return np.hstack([p, np.zeros((p.shape[0], 1))])


def to_homogeneous_points__ones_first(p):
    """Put the 1 in front of each row instead of at the end."""
    p = np.asarray(p, dtype=float)
    return np.hstack([np.ones((p.shape[0], 1)), p])


def to_homogeneous_points__flattened(p):
    """``np.append`` without ``axis=``: the result is flattened."""
    p = np.asarray(p, dtype=float)
    return np.append(p, np.ones((p.shape[0], 1)))


def to_homogeneous_points__transposed(p):
    """Column-stacked output, (d + 1, N), as in a textbook's formulas."""
    p = np.asarray(p, dtype=float)
    return np.vstack([p.T, np.ones((1, p.shape[0]))])


def to_homogeneous_points__no_asarray(p):
    """Use ``p.shape`` without converting ``p``: fails on a Python list."""
    return np.hstack([p, np.ones((p.shape[0], 1))])


def to_homogeneous_points__int_output(p):
    """Convert the result to integers (``.astype(int)``): the fractions are lost."""
    p = np.asarray(p, dtype=float)
    return np.hstack([p, np.ones((p.shape[0], 1))]).astype(int)


# ----------------------------------------------------------------- from_homogeneous_points


def from_homogeneous_points__in_place(ph):
    """Divide the caller's array in place, then drop the last column."""
    ph /= ph[:, -1:]
    return ph[:, :-1]


def from_homogeneous_points__flat_w(ph):
    """Divide by ``ph[:, -1]`` (shape (N,)), which broadcasts along the columns, not the rows."""
    ph = np.asarray(ph, dtype=float)
    return ph[:, :-1] / ph[:, -1]


def from_homogeneous_points__abs_w(ph):
    """Divide by |w|: rows with a negative last coordinate keep the wrong sign."""
    ph = np.asarray(ph, dtype=float)
    return ph[:, :-1] / np.abs(ph[:, -1:])


def from_homogeneous_points__no_division(ph):
    """Drop the last coordinate without dividing by it."""
    ph = np.asarray(ph, dtype=float)
    return ph[:, :-1]


def from_homogeneous_points__keeps_w(ph):
    """Divide every coordinate, but keep the column of ones."""
    ph = np.asarray(ph, dtype=float)
    return ph / ph[:, -1:]


def from_homogeneous_points__floor_division(ph):
    """Integer division ``//``: right only when every answer is a whole number."""
    ph = np.asarray(ph, dtype=float)
    return ph[:, :-1] // ph[:, -1:]


def from_homogeneous_points__rounded(ph):
    """Round the result (``np.round``), e.g. to get "pixels"."""
    ph = np.asarray(ph, dtype=float)
    return np.round(ph[:, :-1] / ph[:, -1:])


def from_homogeneous_points__int_buffer(ph):
    """Fill a buffer made by ``np.zeros_like`` of the input: integers for an integer input."""
    ph = np.asarray(ph)
    out = np.zeros_like(ph[:, :-1])
    for i in range(ph.shape[0]):
        out[i] = ph[i, :-1] / ph[i, -1]
    return out


def from_homogeneous_points__no_asarray(ph):
    """Index ``ph[:, :-1]`` without converting ``ph``: fails on a Python list."""
    return ph[:, :-1] / ph[:, -1:]


# ------------------------------------------------------------------------ intrinsic_matrix


def intrinsic_matrix__transposed(fx, fy, cx, cy):
    """Put the principal point in the bottom row: K transposed."""
    return np.array([[fx, 0.0, 0.0], [0.0, fy, 0.0], [cx, cy, 1.0]], dtype=float)


def intrinsic_matrix__focals_swapped(fx, fy, cx, cy):
    """Put fy in K[0, 0] and fx in K[1, 1]."""
    return np.array([[fy, 0.0, cx], [0.0, fx, cy], [0.0, 0.0, 1.0]], dtype=float)


def intrinsic_matrix__centre_swapped(fx, fy, cx, cy):
    """Put cy in K[0, 2] and cx in K[1, 2]."""
    return np.array([[fx, 0.0, cy], [0.0, fy, cx], [0.0, 0.0, 1.0]], dtype=float)


def intrinsic_matrix__corner_origin(fx, fy, cx, cy):
    """Shift the principal point by half a pixel (pixel (0, 0) taken as a corner)."""
    return np.array([[fx, 0.0, cx + 0.5], [0.0, fy, cy + 0.5], [0.0, 0.0, 1.0]], dtype=float)


def intrinsic_matrix__flat(fx, fy, cx, cy):
    """Return the nine entries as a flat array."""
    return np.array([fx, 0.0, cx, 0.0, fy, cy, 0.0, 0.0, 1.0], dtype=float)


def intrinsic_matrix__bottom_row_zero(fx, fy, cx, cy):
    """Leave K[2, 2] at 0 (a matrix of zeros filled in, the 1 forgotten)."""
    K = np.zeros((3, 3))
    K[0, 0], K[0, 2] = fx, cx
    K[1, 1], K[1, 2] = fy, cy
    return K


# ------------------------------------------------------------------------- project_pinhole


def project_pinhole__no_division(K, R, t, X):
    """Stop at K (R X + t): the homogeneous pixels, not divided by the depth."""
    K, R, t, X = (np.asarray(a, dtype=float) for a in (K, R, t, X))
    return (X @ R.T + t) @ K.T


def project_pinhole__dropped_w(K, R, t, X):
    """Keep the first two homogeneous coordinates without dividing by the third."""
    K, R, t, X = (np.asarray(a, dtype=float) for a in (K, R, t, X))
    return ((X @ R.T + t) @ K.T)[:, :2]


def project_pinhole__R_not_transposed(K, R, t, X):
    """``X @ R + t``: with one point per row, R X is ``X @ R.T``."""
    K, R, t, X = (np.asarray(a, dtype=float) for a in (K, R, t, X))
    q = (X @ R + t) @ K.T
    return q[:, :2] / q[:, 2:]


def project_pinhole__K_not_transposed(K, R, t, X):
    """``p @ K``: with one point per row, K p is ``p @ K.T``."""
    K, R, t, X = (np.asarray(a, dtype=float) for a in (K, R, t, X))
    q = (X @ R.T + t) @ K
    return q[:, :2] / q[:, 2:]


def project_pinhole__no_translation(K, R, t, X):
    """Forget the translation: R X only."""
    K, R, t, X = (np.asarray(a, dtype=float) for a in (K, R, t, X))
    q = (X @ R.T) @ K.T
    return q[:, :2] / q[:, 2:]


def project_pinhole__inverse_pose(K, R, t, X):
    """Use the pose the other way round: R.T (X - t) (camera-to-world taken as world-to-camera)."""
    K, R, t, X = (np.asarray(a, dtype=float) for a in (K, R, t, X))
    q = ((X - t) @ R) @ K.T
    return q[:, :2] / q[:, 2:]


def project_pinhole__uv_swapped(K, R, t, X):
    """Return (v, u) instead of (u, v)."""
    K, R, t, X = (np.asarray(a, dtype=float) for a in (K, R, t, X))
    q = (X @ R.T + t) @ K.T
    return (q[:, :2] / q[:, 2:])[:, ::-1]


def project_pinhole__corner_origin(K, R, t, X):
    """Add half a pixel (pixel (0, 0) taken as the top-left corner of the image)."""
    K, R, t, X = (np.asarray(a, dtype=float) for a in (K, R, t, X))
    q = (X @ R.T + t) @ K.T
    return q[:, :2] / q[:, 2:] + 0.5


def project_pinhole__t_subtracted(K, R, t, X):
    """``X @ R.T - t``: the translation subtracted, the points end up behind the camera."""
    K, R, t, X = (np.asarray(a, dtype=float) for a in (K, R, t, X))
    q = (X @ R.T - t) @ K.T
    return q[:, :2] / q[:, 2:]


def project_pinhole__floor_division(K, R, t, X):
    """Divide with ``//`` at the end (e.g. a helper from_homogeneous_points written with ``//``)."""
    K, R, t, X = (np.asarray(a, dtype=float) for a in (K, R, t, X))
    q = (X @ R.T + t) @ K.T
    return q[:, :2] // q[:, 2:]


def project_pinhole__t_column(K, R, t, X):
    """Reshape t into a (3, 1) column before adding it to the (N, 3) rows: a broadcast error."""
    K, R, t, X = (np.asarray(a, dtype=float) for a in (K, R, t, X))
    q = (X @ R.T + t.reshape(3, 1)) @ K.T
    return q[:, :2] / q[:, 2:]
